//! Sealed model files: JSON with a format tag, a layout version and a CRC-32 of the content,
//! written atomically. Loading checks the tag and version before the body (an old or foreign
//! file says so) and the checksum after it (a corrupted file is refused).

use serde::Serialize;
use serde::de::DeserializeOwned;
use std::io::{Read, Seek, SeekFrom, Write};
use std::ops::ControlFlow;
use std::path::Path;

/// A value stored as a sealed file.
pub trait Sealed: Serialize + DeserializeOwned + Clone {
    /// The `format` tag, e.g. `latentbn-gplvm`.
    const FORMAT: &'static str;
    /// The layout version this build writes and reads.
    const VERSION: u32;
    /// What the file holds, for messages ("GP-LVM model").
    const WHAT: &'static str;
    /// The `checksum` field, the last field of the layout (a sealed file ends with it).
    fn checksum_mut(&mut self) -> &mut String;
    /// The `checksum` field's value.
    fn checksum(&self) -> &str;
    /// Checks the loaded value's internal consistency.
    fn check(&self) -> Result<(), String>;
}

/// Why a sealed file could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("{file}: cannot read: {source}")]
    Io {
        file: String,
        source: std::io::Error,
    },
    #[error("{file}: not a latentbn {what} file: {detail}")]
    Parse {
        file: String,
        what: &'static str,
        detail: String,
    },
    #[error("{file}: format '{found}' is not '{expected}'")]
    Format {
        file: String,
        found: String,
        expected: &'static str,
    },
    #[error("{file}: {what} file version {found}, but this build reads version {expected}")]
    Version {
        file: String,
        what: &'static str,
        found: u32,
        expected: u32,
    },
    #[error("{file}: invalid {what}: {detail}")]
    Invalid {
        file: String,
        what: &'static str,
        detail: String,
    },
    #[error("{file}: loading cancelled")]
    Cancelled { file: String },
    #[error("{file}: checksum mismatch (stored {stored}, content {actual}): the file is corrupted")]
    Checksum {
        file: String,
        stored: String,
        actual: String,
    },
}

/// The checksum of the value's serialisation with an empty `checksum` field (serde_json writes
/// floats in their shortest round-trip form, so a read value serialises to the bytes it was
/// read from).
fn content_checksum<T: Sealed>(value: &T) -> Result<String, serde_json::Error> {
    let mut blank = value.clone();
    blank.checksum_mut().clear();
    let bytes = serde_json::to_vec(&blank)?;
    Ok(format!("crc32:{:08x}", crc32fast::hash(&bytes)))
}

/// The checksum of sealed-file text as [`save`] computed it: the file's bytes with the stored
/// checksum's value emptied, when that value occurs once. It checks the bytes as written, so a
/// file from a build whose layout had fewer fields (read here with their defaults) still checks,
/// where re-serialising the value read would add the new fields and differ.
fn text_checksum(text: &str, stored: &str) -> Option<String> {
    let field = format!("\"checksum\":\"{stored}\"");
    // The field must occur once: its first occurrence is its last (`rfind` reaches the
    // layout's last field at once from the end, where counting every match read the whole
    // text a second time).
    let at = text
        .find(&field)
        .filter(|&at| !stored.is_empty() && text.rfind(&field) == Some(at))?;
    let mut crc = crc32fast::Hasher::new();
    crc.update(&text.as_bytes()[..at]);
    crc.update(BLANK.as_bytes());
    crc.update(&text.as_bytes()[at + field.len()..]);
    Some(format!("crc32:{:08x}", crc.finalize()))
}

/// How a serialisation with an empty checksum ends: the checksum is the layout's last field.
const BLANK_END: &str = "\"checksum\":\"\"}";
const BLANK: &str = "\"checksum\":\"\"";

/// Writes `value` sealed with its checksum, atomically, streamed to the file: the value is
/// serialised once, with its empty checksum, through a CRC-32 (the serialisation's last bytes
/// held back), and the held-back empty checksum is written as the CRC. A million-row model is
/// never held as text, nor copied (a loaded value still carrying its file's checksum is copied
/// once, blank).
pub fn save<T: Sealed>(value: &T, path: &Path) -> std::io::Result<()> {
    crate::fsutil::write_atomic_with(path, |w| write(value, w))
}

/// The sealed text of `value`, as [`save`] writes it (the Python package pickles models so).
pub fn to_text<T: Sealed>(value: &T) -> std::io::Result<String> {
    let mut bytes = Vec::new();
    write(value, &mut bytes)?;
    String::from_utf8(bytes).map_err(std::io::Error::other)
}

/// Writes `value` sealed with its checksum to `w` ([`save`]).
fn write<T: Sealed>(value: &T, w: &mut dyn Write) -> std::io::Result<()> {
    if !value.checksum().is_empty() {
        let mut blank = value.clone();
        blank.checksum_mut().clear();
        return write(&blank, w);
    }
    let mut sink = HoldBack {
        inner: w,
        crc: crc32fast::Hasher::new(),
        tail: Vec::with_capacity(2 * BLANK_END.len()),
    };
    serde_json::to_writer(&mut sink, value).map_err(std::io::Error::other)?;
    if sink.tail != BLANK_END.as_bytes() {
        return Err(std::io::Error::other(format!(
            "a {} does not end with its checksum field",
            T::WHAT
        )));
    }
    let crc = sink.crc.finalize();
    write!(sink.inner, "\"checksum\":\"crc32:{crc:08x}\"}}")
}

/// A writer that hashes everything and passes all but the last [`BLANK_END`]'s length of
/// bytes on.
struct HoldBack<'w> {
    inner: &'w mut dyn Write,
    crc: crc32fast::Hasher,
    tail: Vec<u8>,
}

impl Write for HoldBack<'_> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.crc.update(buf);
        self.tail.extend_from_slice(buf);
        let keep = BLANK_END.len();
        if self.tail.len() > keep {
            let pass = self.tail.len() - keep;
            self.inner.write_all(&self.tail[..pass])?;
            self.tail.drain(..pass);
        }
        Ok(buf.len())
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Reads and checks a sealed file ([`load_streamed`] without progress).
pub fn load<T: Sealed>(path: &Path) -> Result<T, LoadError> {
    load_streamed(path, &mut |_, _| ControlFlow::Continue(()))
}

/// How often a streamed load reports: every this fraction of the file.
const REPORT_EVERY: u64 = 200;

/// Reads and checks a sealed file as it streams from disk, never holding its text (a
/// million-row model is a gigabyte of JSON), calling `progress(bytes read, file size)` about
/// every half per cent; `Break` stops it ([`LoadError::Cancelled`]). The file's head names its
/// format and version and its tail holds the checksum, as [`save`] writes them; the bytes
/// before the tail are hashed as they pass. A file of another shape (hand-edited, or from a
/// build that wrote the checksum elsewhere) is read whole and checked by [`parse`], which
/// also words every error about a foreign or old file.
pub fn load_streamed<T: Sealed>(
    path: &Path,
    progress: &mut dyn FnMut(u64, u64) -> ControlFlow<()>,
) -> Result<T, LoadError> {
    let file = path.display().to_string();
    let io = |source| LoadError::Io {
        file: file.clone(),
        source,
    };
    let mut f = std::fs::File::open(path).map_err(io)?;
    let total = f.metadata().map_err(io)?.len();
    let ends = read_ends(&mut f, total).map_err(io)?;
    let Some((format, version, stored)) = sealed_ends(&ends.0, &ends.1) else {
        let text = std::fs::read_to_string(path).map_err(io)?;
        return parse(&text, &file);
    };
    if format != T::FORMAT {
        return Err(LoadError::Format {
            file,
            found: format,
            expected: T::FORMAT,
        });
    }
    if version != T::VERSION {
        return Err(LoadError::Version {
            file,
            what: T::WHAT,
            found: version,
            expected: T::VERSION,
        });
    }
    f.seek(SeekFrom::Start(0)).map_err(io)?;
    let tail = format!("\"checksum\":\"{stored}\"}}").len() as u64;
    let mut counted = Counted {
        inner: f,
        read: 0,
        body: total - tail,
        crc: crc32fast::Hasher::new(),
        total,
        next_report: 0,
        progress,
        cancelled: false,
    };
    let parsed: Result<T, _> =
        serde_json::from_reader(std::io::BufReader::with_capacity(1 << 20, &mut counted));
    if counted.cancelled {
        return Err(LoadError::Cancelled { file });
    }
    let value = parsed.map_err(|detail| LoadError::Parse {
        file: file.clone(),
        what: T::WHAT,
        detail: detail.to_string(),
    })?;
    counted.crc.update(BLANK_END.as_bytes());
    let actual = format!("crc32:{:08x}", counted.crc.finalize());
    if value.checksum() != stored || counted.read != total {
        // The tail was not the checksum the value holds: check the text as a whole.
        let text = std::fs::read_to_string(path).map_err(io)?;
        return parse(&text, &file);
    }
    verified(value, file, stored, actual)
}

/// A file's first and last bytes (up to 4 kB and 64 bytes), where [`save`] writes the
/// format, the version and the checksum.
fn read_ends(f: &mut std::fs::File, total: u64) -> std::io::Result<(Vec<u8>, Vec<u8>)> {
    let mut head = Vec::new();
    Read::by_ref(f).take(4096).read_to_end(&mut head)?;
    f.seek(SeekFrom::Start(total.saturating_sub(64)))?;
    let mut tail = Vec::new();
    f.read_to_end(&mut tail)?;
    Ok((head, tail))
}

/// The format, version and stored checksum of a file whose head is
/// `{"format":"F","version":N,` and whose tail is `"checksum":"C"}`, as [`save`] writes them.
fn sealed_ends(head: &[u8], tail: &[u8]) -> Option<(String, u32, String)> {
    let head = std::str::from_utf8(head.get(..head.len().min(512))?).ok()?;
    let rest = head.strip_prefix("{\"format\":\"")?;
    let (format, rest) = rest.split_once('"')?;
    let rest = rest.strip_prefix(",\"version\":")?;
    let digits = rest.find(|c: char| !c.is_ascii_digit())?;
    let version = rest[..digits].parse().ok()?;
    let tail = String::from_utf8_lossy(tail);
    let field = "\"checksum\":\"";
    let at = tail.rfind(field)?;
    let stored = tail[at + field.len()..].strip_suffix("\"}")?;
    (!stored.contains('"') && !format.contains('\\'))
        .then(|| (format.to_string(), version, stored.to_string()))
}

/// A file read through a CRC-32 of its first `body` bytes, reporting how far it is.
struct Counted<'p> {
    inner: std::fs::File,
    read: u64,
    body: u64,
    crc: crc32fast::Hasher,
    total: u64,
    next_report: u64,
    progress: &'p mut dyn FnMut(u64, u64) -> ControlFlow<()>,
    cancelled: bool,
}

impl Read for Counted<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.inner.read(buf)?;
        let hashed = (self.body.saturating_sub(self.read) as usize).min(n);
        self.crc.update(&buf[..hashed]);
        self.read += n as u64;
        if self.read >= self.next_report {
            self.next_report = self.read + (self.total / REPORT_EVERY).max(1);
            if (self.progress)(self.read, self.total).is_break() {
                self.cancelled = true;
                return Err(std::io::Error::other("cancelled"));
            }
        }
        Ok(n)
    }
}

/// Reads and checks sealed-file text; `file` names the source in errors.
pub fn parse<T: Sealed>(text: &str, file: &str) -> Result<T, LoadError> {
    let file = file.to_string();
    #[derive(serde::Deserialize)]
    struct Header {
        format: Option<String>,
        version: Option<u32>,
    }
    let parse = |detail: serde_json::Error| LoadError::Parse {
        file: file.clone(),
        what: T::WHAT,
        detail: detail.to_string(),
    };
    let head: Header = serde_json::from_str(text).map_err(parse)?;
    if head.format.as_deref() != Some(T::FORMAT) {
        return Err(LoadError::Format {
            file,
            found: head.format.unwrap_or_else(|| "(missing)".into()),
            expected: T::FORMAT,
        });
    }
    if head.version != Some(T::VERSION) {
        return Err(LoadError::Version {
            file,
            what: T::WHAT,
            found: head.version.unwrap_or(0),
            expected: T::VERSION,
        });
    }
    let mut value: T = serde_json::from_str(text).map_err(parse)?;
    let stored = value.checksum_mut().clone();
    let actual = match text_checksum(text, &stored) {
        Some(sum) => sum,
        None => content_checksum(&value).map_err(parse)?,
    };
    verified(value, file, stored, actual)
}

/// A loaded value's last checks: the checksum it holds (`stored`, empty when it has none)
/// against the one its file gives (`actual`), then its own [`Sealed::check`].
fn verified<T: Sealed>(
    value: T,
    file: String,
    stored: String,
    actual: String,
) -> Result<T, LoadError> {
    if stored != actual {
        return Err(LoadError::Checksum {
            file,
            stored: if stored.is_empty() {
                "none".into()
            } else {
                stored
            },
            actual,
        });
    }
    value.check().map_err(|detail| LoadError::Invalid {
        file,
        what: T::WHAT,
        detail,
    })?;
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde::Deserialize;

    /// A layout, and the same layout before `added` existed.
    #[derive(Clone, Debug, Serialize, Deserialize)]
    struct Now {
        format: String,
        version: u32,
        x: f64,
        #[serde(default)]
        added: String,
        checksum: String,
    }
    #[derive(Clone, Serialize, Deserialize)]
    struct Before {
        format: String,
        version: u32,
        x: f64,
        checksum: String,
    }
    macro_rules! sealed {
        ($t:ty) => {
            impl Sealed for $t {
                const FORMAT: &'static str = "latentbn-test";
                const VERSION: u32 = 1;
                const WHAT: &'static str = "test";
                fn checksum_mut(&mut self) -> &mut String {
                    &mut self.checksum
                }
                fn checksum(&self) -> &str {
                    &self.checksum
                }
                fn check(&self) -> Result<(), String> {
                    Ok(())
                }
            }
        };
    }
    sealed!(Now);
    sealed!(Before);

    fn sealed_text<T: Sealed>(value: &T) -> String {
        let mut v = value.clone();
        *v.checksum_mut() = content_checksum(&v).unwrap();
        serde_json::to_string(&v).unwrap()
    }

    /// The streamed file is the checksum of the blank serialisation written into it: the bytes
    /// of serialising the value with its checksum set (as `to_text` gives them), and it loads
    /// back; a loaded value (its checksum set) saves to the same bytes.
    #[test]
    fn save_streams_the_sealed_serialisation() {
        let now = Now {
            format: "latentbn-test".into(),
            version: 1,
            x: 0.25,
            added: "a \"quoted\" word".into(),
            checksum: String::new(),
        };
        let path = std::env::temp_dir().join(format!("sealed-{}.json", std::process::id()));
        save(&now, &path).unwrap();
        let written = std::fs::read_to_string(&path).unwrap();
        assert_eq!(written, sealed_text(&now));
        assert_eq!(to_text(&now).unwrap(), written);
        let back: Now = load(&path).unwrap();
        assert!(back.checksum.starts_with("crc32:"));
        save(&back, &path).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), written);
        std::fs::remove_file(&path).unwrap();
    }

    #[test]
    fn a_file_checks_as_written_by_this_or_an_older_layout_and_a_changed_byte_is_refused() {
        let now = Now {
            format: "latentbn-test".into(),
            version: 1,
            x: 0.1,
            added: "yes".into(),
            checksum: String::new(),
        };
        let text = sealed_text(&now);
        assert_eq!(parse::<Now>(&text, "now").unwrap().added, "yes");
        // Written before `added` existed: read with its default, and its checksum holds.
        let before = sealed_text(&Before {
            format: "latentbn-test".into(),
            version: 1,
            x: 0.1,
            checksum: String::new(),
        });
        let read = parse::<Now>(&before, "before").unwrap();
        assert_eq!((read.x, read.added.as_str()), (0.1, ""));
        // One digit changed: refused, in either layout.
        for t in [text, before] {
            let bad = t.replace("0.1", "0.2");
            assert!(matches!(
                parse::<Now>(&bad, "bad"),
                Err(LoadError::Checksum { .. })
            ));
        }
    }

    fn temp(name: &str, text: &str) -> std::path::PathBuf {
        let path = std::env::temp_dir().join(format!("sealed-{name}-{}.json", std::process::id()));
        std::fs::write(&path, text).unwrap();
        path
    }

    fn now(x: f64) -> Now {
        Now {
            format: "latentbn-test".into(),
            version: 1,
            x,
            added: "x".repeat(5000),
            checksum: String::new(),
        }
    }

    /// A streamed load reports its bytes up to the file's size and reads what the text parse
    /// reads; Break cancels it.
    #[test]
    fn a_streamed_load_reports_progress_to_the_end_and_stops_when_told() {
        let text = sealed_text(&now(0.5));
        let path = temp("progress", &text);
        let mut seen = Vec::new();
        let back: Now = load_streamed(&path, &mut |done, total| {
            seen.push((done, total));
            ControlFlow::Continue(())
        })
        .unwrap();
        assert_eq!((back.x, back.added.len()), (0.5, 5000));
        assert_eq!(back.checksum, parse::<Now>(&text, "t").unwrap().checksum);
        let total = text.len() as u64;
        assert!(seen.iter().all(|&(_, t)| t == total));
        assert_eq!(seen.last().map(|s| s.0), Some(total));
        assert!(seen.windows(2).all(|w| w[0].0 < w[1].0));
        let stopped = load_streamed::<Now>(&path, &mut |_, _| ControlFlow::Break(()));
        assert!(matches!(stopped, Err(LoadError::Cancelled { .. })));
        std::fs::remove_file(&path).unwrap();
    }

    /// The streamed path refuses what the text path refuses, with the same errors: a changed
    /// byte, another version, another format; a file of another shape is read whole.
    #[test]
    fn a_streamed_load_refuses_what_the_text_parse_refuses() {
        let text = sealed_text(&now(0.1));
        let cases = [
            ("byte", text.replace("0.1", "0.2")),
            ("version", text.replace("\"version\":1", "\"version\":7")),
            ("format", text.replace("latentbn-test", "latentbn-other")),
        ];
        for (name, bad) in cases {
            let path = temp(name, &bad);
            let streamed = load::<Now>(&path).unwrap_err().to_string();
            let whole = parse::<Now>(&bad, &path.display().to_string())
                .unwrap_err()
                .to_string();
            assert_eq!(streamed, whole, "{name}");
            std::fs::remove_file(&path).unwrap();
        }
        // Pretty-printed (no sealed head): read whole; its checksum is the compact text's, so
        // the content check refuses it as the text parse does.
        let value: serde_json::Value = serde_json::from_str(&text).unwrap();
        let pretty = serde_json::to_string_pretty(&value).unwrap();
        let path = temp("pretty", &pretty);
        let whole = parse::<Now>(&pretty, &path.display().to_string()).map(|v| v.x);
        let streamed = load::<Now>(&path).map(|v| v.x);
        assert_eq!(format!("{streamed:?}"), format!("{whole:?}"));
        std::fs::remove_file(&path).unwrap();
    }
}
