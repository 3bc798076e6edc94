//! Small helpers shared by the commands.

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically: a temporary file in the same folder,
/// flushed and then renamed over the target, so a failure or an interrupt
/// never leaves a partial file where a good one was.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    write_atomic_with(path, |file| file.write_all(bytes))
}

/// Like [`write_atomic`], with the content produced by `write` into the
/// temporary file.
pub fn write_atomic_with(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut temp = tempfile::Builder::new().prefix(".scenetool-").suffix(".tmp").tempfile_in(dir)?;
    write(temp.as_file_mut())?;
    temp.as_file_mut().sync_all()?;
    // Temporary files are created private (0600); the result should have
    // the permissions the file had, or those of an ordinary new file.
    match std::fs::metadata(path) {
        Ok(existing) => temp.as_file().set_permissions(existing.permissions())?,
        Err(_) => give_new_file_permissions(temp.as_file())?,
    }
    temp.persist(path).map_err(|e| e.error)?;
    Ok(())
}

#[cfg(unix)]
fn give_new_file_permissions(file: &std::fs::File) -> std::io::Result<()> {
    use std::os::unix::fs::PermissionsExt;
    file.set_permissions(std::fs::Permissions::from_mode(0o644))
}

#[cfg(not(unix))]
fn give_new_file_permissions(_file: &std::fs::File) -> std::io::Result<()> {
    // Elsewhere temporary files already have ordinary permissions.
    Ok(())
}

/// Why bytes are not a scene text.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum TextError {
    #[error("the file is UTF-16 text (it starts with a byte-order mark); save it as UTF-8")]
    Utf16,
    #[error("the file is not UTF-8 text: invalid byte 0x{byte:02x} at line {line}, column {column}")]
    NotUtf8 { byte: u8, line: usize, column: usize },
    #[error("the file contains a NUL byte at line {line}, column {column}: it looks binary, not a text file")]
    Nul { line: usize, column: usize },
}

/// Decodes a text file: UTF-8 (a BOM is dropped); UTF-16, other encodings
/// and NUL bytes are refused with the position of the first bad byte.
pub fn decode_text(bytes: &[u8]) -> Result<String, TextError> {
    if bytes.starts_with(&[0xff, 0xfe]) || bytes.starts_with(&[0xfe, 0xff]) {
        return Err(TextError::Utf16);
    }
    let bytes = bytes.strip_prefix(&[0xef, 0xbb, 0xbf]).unwrap_or(bytes);
    let position = |offset: usize| {
        let before = &bytes[..offset];
        let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
        let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        let column = String::from_utf8_lossy(&before[line_start..]).chars().count() + 1;
        (line, column)
    };
    match std::str::from_utf8(bytes) {
        Ok(text) => {
            if let Some(offset) = text.bytes().position(|b| b == 0) {
                let (line, column) = position(offset);
                return Err(TextError::Nul { line, column });
            }
            Ok(text.to_string())
        }
        Err(e) => {
            let offset = e.valid_up_to();
            let (line, column) = position(offset);
            Err(TextError::NotUtf8 { byte: bytes[offset], line, column })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(unix)]
    #[test]
    fn atomic_writes_keep_or_give_ordinary_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.txt");
        write_atomic(&path, b"one").unwrap();
        assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o644);
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o600)).unwrap();
        write_atomic(&path, b"two").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"two");
        assert_eq!(std::fs::metadata(&path).unwrap().permissions().mode() & 0o777, 0o600);
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1, "no temporary file left behind");
    }

    #[test]
    fn text_decoding_names_the_bad_position() {
        assert_eq!(decode_text(b"1 2\n3").unwrap(), "1 2\n3");
        assert_eq!(decode_text(b"\xef\xbb\xbf1").unwrap(), "1");
        assert_eq!(decode_text(b"\xff\xfe1\x00"), Err(TextError::Utf16));
        assert_eq!(decode_text(b"1\n2 \xc3"), Err(TextError::NotUtf8 { byte: 0xc3, line: 2, column: 3 }));
        assert_eq!(decode_text(b"1\n\x00"), Err(TextError::Nul { line: 2, column: 1 }));
    }
}
