//! Reading a user's file with a size cap, so that a file of a few gigabytes (or a device that never
//! ends, like `/dev/zero`) is refused with a message instead of being read into memory.
//!
//! Every loader of sous reads its input through these functions: tree files and their includes,
//! setup files, URDF, food files, DMP files and demonstration CSVs through [`read_text`] (at most
//! [`MAX_TEXT_BYTES`]), WAV files through [`open_capped`] (at most [`MAX_WAV_BYTES`]). The errors
//! are [`std::io::Error`]s of kind [`std::io::ErrorKind::FileTooLarge`] or
//! [`std::io::ErrorKind::InvalidData`] with a message that names the limit, so a loader maps them
//! like any other read error (`path: cannot read: …`). `docs/inputs.md` documents the limits.

use std::io::{self, Read};
use std::path::Path;

/// The largest text input sous reads: 16 MiB. The largest shipped text file (the Panda URDF) is
/// about 20 KiB; a tree, setup, food or DMP file is a few KiB.
pub const MAX_TEXT_BYTES: u64 = 16 * 1024 * 1024;

/// The largest WAV file sous reads: 64 MiB, about 12 minutes of mono 16-bit audio at 44.1 kHz
/// (each sample becomes an 8-byte float, so reading it takes about eight times its size).
pub const MAX_WAV_BYTES: u64 = 64 * 1024 * 1024;

fn too_large(limit: u64, size: Option<u64>) -> io::Error {
    let size = match size {
        Some(s) => format!("the file is {s} bytes"),
        None => "the file is longer".to_string(),
    };
    io::Error::new(
        io::ErrorKind::FileTooLarge,
        format!("{size}; sous reads files of this kind up to {limit} bytes"),
    )
}

/// Opens `path` for reading at most `limit` bytes: refuses a regular file that is larger, and gives
/// a reader that stops one byte past the limit (a device or pipe has no size to check first), so
/// that [`check_reader_end`] can tell a file that ran over.
pub fn open_capped(path: &Path, limit: u64) -> io::Result<io::Take<std::fs::File>> {
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    if meta.is_dir() {
        return Err(io::Error::new(
            io::ErrorKind::IsADirectory,
            "it is a folder, not a file",
        ));
    }
    if meta.is_file() && meta.len() > limit {
        return Err(too_large(limit, Some(meta.len())));
    }
    Ok(file.take(limit.saturating_add(1)))
}

/// Reads a file of at most `limit` bytes, whatever it is (a device or a pipe is read only that far).
pub fn read_bytes_capped(path: &Path, limit: u64) -> io::Result<Vec<u8>> {
    let mut reader = open_capped(path, limit)?;
    let mut bytes = Vec::new();
    reader.read_to_end(&mut bytes)?;
    check_reader_end(bytes.len() as u64, limit)?;
    Ok(bytes)
}

/// Reads a UTF-8 text file of at most `limit` bytes.
pub fn read_text_capped(path: &Path, limit: u64) -> io::Result<String> {
    String::from_utf8(read_bytes_capped(path, limit)?).map_err(|e| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "the file is not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// Reads a UTF-8 text file of at most [`MAX_TEXT_BYTES`]: what every text loader of sous uses in
/// place of `std::fs::read_to_string`.
pub fn read_text(path: &Path) -> io::Result<String> {
    read_text_capped(path, MAX_TEXT_BYTES)
}

/// After a reader from [`open_capped`] has been read to its end: an error when it gave more than
/// `limit` bytes (`read` is how many it gave).
pub fn check_reader_end(read: u64, limit: u64) -> io::Result<()> {
    if read > limit {
        Err(too_large(limit, None))
    } else {
        Ok(())
    }
}

/// Checks that `value` is finite and within `[min, max]`; the message names the field and the unit
/// (`"control_rate must be within 100..=10000 Hz, got 1e10"`). For the range checks of every loader.
pub fn check_range(field: &str, value: f64, min: f64, max: f64, unit: &str) -> Result<(), String> {
    if value.is_finite() && value >= min && value <= max {
        Ok(())
    } else {
        let unit = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        Err(format!(
            "{field} must be a finite number within {min}..={max}{unit}, got {value}"
        ))
    }
}

/// Reads a RON file of at most [`MAX_TEXT_BYTES`] into `T`. The error is one line for people:
/// `path: cannot read: …`, or `path:line:col: …` where the text does not parse or does not match
/// the schema.
pub fn read_ron<T: for<'de> serde::Deserialize<'de>>(path: &Path) -> Result<T, String> {
    let text = read_text(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    parse_ron(&text, path)
}

/// Parses RON text into `T`; `path` names it in the error (`path:line:col: …`).
pub fn parse_ron<T: for<'de> serde::Deserialize<'de>>(
    text: &str,
    path: &Path,
) -> Result<T, String> {
    ron::Options::default()
        .from_str(text)
        .map_err(|e: ron::error::SpannedError| {
            format!(
                "{}:{}:{}: {}",
                path.display(),
                e.span.start.line,
                e.span.start.col,
                e.code
            )
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("sous-api-input-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("scratch folder");
        dir.join(name)
    }

    #[test]
    fn a_file_over_the_cap_is_refused_before_it_is_read() {
        let path = scratch("big.txt");
        std::fs::write(&path, "x".repeat(101)).expect("write");
        let e = read_text_capped(&path, 100).expect_err("over the cap");
        assert_eq!(e.kind(), io::ErrorKind::FileTooLarge);
        assert!(e.to_string().contains("101 bytes") && e.to_string().contains("100 bytes"));
        assert_eq!(read_text_capped(&path, 101).expect("at the cap").len(), 101);
    }

    #[test]
    fn a_device_without_a_size_is_cut_at_the_cap() {
        let zero = Path::new("/dev/zero");
        if zero.exists() {
            let e = read_text_capped(zero, 1000).expect_err("endless");
            assert_eq!(e.kind(), io::ErrorKind::FileTooLarge);
        }
        let folder = std::env::temp_dir();
        assert!(read_text(&folder).is_err());
    }

    #[test]
    fn binary_is_not_text_and_ranges_name_the_field() {
        let path = scratch("bin.txt");
        std::fs::write(&path, [b'a', 0xff, 0xfe]).expect("write");
        let e = read_text(&path).expect_err("not UTF-8");
        assert!(e.to_string().contains("offset 1"), "{e}");
        assert!(check_range("rate", 50.0, 1.0, 100.0, "Hz").is_ok());
        let e = check_range("rate", f64::NAN, 1.0, 100.0, "Hz").expect_err("NaN");
        assert_eq!(e, "rate must be a finite number within 1..=100 Hz, got NaN");
        assert!(check_range("rate", 101.0, 1.0, 100.0, "").is_err());
    }
}
