//! Opening the files septet reads: a folder, a socket or a device named as a file is said in
//! words, and a document read whole (an actor, a calibration, a theme, a bone map, a BVH) is
//! bounded by what such a file can sensibly be, so a wrong path cannot make septet read
//! gigabytes into memory. Streams (clips, takes) are read piece by piece and not bounded here.

use crate::error::{Error, Result};
use std::io::Read;
use std::path::Path;

/// The largest JSON or TOML document read whole (an actor, a calibration, a session, a theme,
/// a bone map): real ones are kilobytes.
pub const DOCUMENT_MAX: u64 = 16 << 20;
/// The largest BVH read whole: a long capture at 120 fps is tens of megabytes.
pub const BVH_MAX: u64 = 2 << 30;

/// Opens `path` for reading: a regular file, or a FIFO (`<(…)`, a pipe).
pub fn open(path: &Path) -> Result<std::fs::File> {
    let file = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let meta = file.metadata().map_err(|e| Error::io(path, e))?;
    if meta.is_dir() {
        return Err(Error::file(path, "it is a folder, not a file"));
    }
    Ok(file)
}

/// The bytes of `path`, at most `max` of them (an error says the file is too big).
pub fn read_bounded(path: &Path, max: u64, what: &str) -> Result<Vec<u8>> {
    let file = open(path)?;
    let hint = file.metadata().map(|m| m.len()).unwrap_or(0).min(max);
    let mut bytes = Vec::with_capacity(hint as usize);
    file.take(max + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| Error::io(path, e))?;
    if bytes.len() as u64 > max {
        return Err(Error::file(
            path,
            format!(
                "more than {} MB: too big for {what} (is it the right file?)",
                max >> 20
            ),
        ));
    }
    Ok(bytes)
}

/// The text of a small document, at most [`DOCUMENT_MAX`] bytes of UTF-8.
pub fn read_document_text(path: &Path, what: &str) -> Result<String> {
    let bytes = read_bounded(path, DOCUMENT_MAX, what)?;
    String::from_utf8(bytes).map_err(|e| {
        Error::file(
            path,
            format!(
                "not text: byte {} is not UTF-8 (is it {what}?)",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folders_and_big_files_are_named() {
        let d = tempfile::tempdir().unwrap();
        let e = open(d.path()).unwrap_err();
        assert!(e.message().contains("it is a folder, not a file"), "{e}");
        let p = d.path().join("big.json");
        std::fs::write(&p, vec![b' '; 2000]).unwrap();
        let e = read_bounded(&p, 1000, "an actor file").unwrap_err();
        assert!(e.message().contains("too big for an actor file"), "{e}");
        std::fs::write(&p, [b'{', 0xff, b'}']).unwrap();
        let e = read_document_text(&p, "an actor file").unwrap_err();
        assert!(e.message().contains("byte 1 is not UTF-8"), "{e}");
    }
}
