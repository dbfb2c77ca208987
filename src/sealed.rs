//! Sealed model files: JSON with a format tag, a layout version and a CRC-32 of the content,
//! written atomically. Loading checks the tag and version before the body (an old or foreign
//! file says so) and the checksum after it (a corrupted file is refused).

use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::Path;

/// A value stored as a sealed file.
pub trait Sealed: Serialize + DeserializeOwned + Clone {
    /// The `format` tag, e.g. `latentbn-gplvm`.
    const FORMAT: &'static str;
    /// The layout version this build writes and reads.
    const VERSION: u32;
    /// What the file holds, for messages ("GP-LVM model").
    const WHAT: &'static str;
    /// The `checksum` field.
    fn checksum_mut(&mut self) -> &mut String;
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
    (!stored.is_empty() && text.matches(&field).count() == 1).then(|| {
        let blank = text.replacen(&field, "\"checksum\":\"\"", 1);
        format!("crc32:{:08x}", crc32fast::hash(blank.as_bytes()))
    })
}

/// Writes `value` sealed with its checksum, atomically.
pub fn save<T: Sealed>(value: &T, path: &Path) -> std::io::Result<()> {
    let mut sealed = value.clone();
    *sealed.checksum_mut() = content_checksum(&sealed).map_err(std::io::Error::other)?;
    let text = serde_json::to_vec(&sealed).map_err(std::io::Error::other)?;
    crate::fsutil::write_atomic(path, &text)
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
