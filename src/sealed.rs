//! Sealed model files: JSON with a format tag, a layout version and a CRC-32 of the content,
//! written atomically. Loading checks the tag and version before the body (an old or foreign
//! file says so) and the checksum after it (a corrupted file is refused).

use serde::Serialize;
use serde::de::DeserializeOwned;
use std::io::Write;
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
    if !value.checksum().is_empty() {
        let mut blank = value.clone();
        blank.checksum_mut().clear();
        return save(&blank, path);
    }
    crate::fsutil::write_atomic_with(path, |w| {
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
    })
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

/// Reads and checks a sealed file.
pub fn load<T: Sealed>(path: &Path) -> Result<T, LoadError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| LoadError::Io {
        file: file.clone(),
        source,
    })?;
    parse(&text, &file)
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
    #[derive(Clone, Serialize, Deserialize)]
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
    /// of serialising the value with its checksum set, and it loads back; a loaded value (its
    /// checksum set) saves to the same bytes.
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
}
