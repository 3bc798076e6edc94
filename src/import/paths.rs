//! References from a model to other files (glTF buffers and images, MTL
//! libraries, texture maps): resolved relative to the model's folder, kept
//! inside it unless the user allows otherwise, and re-expressed relative to
//! the folder the scene is written to.

use std::path::{Component, Path, PathBuf};

/// Why a reference cannot be followed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    /// Absolute, or climbing out of the model's folder with `..`.
    Outside,
    /// A URI scheme other than a plain relative path (`http:`, `file:`).
    Scheme,
}

/// Percent-decodes a URI reference (`%20` -> space); malformed escapes are
/// kept literally.
pub fn percent_decode(uri: &str) -> String {
    let bytes = uri.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%'
            && i + 2 < bytes.len()
            && let (Some(h), Some(l)) = (hex(bytes[i + 1]), hex(bytes[i + 2]))
        {
            out.push(h * 16 + l);
            i += 3;
            continue;
        }
        out.push(bytes[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

fn hex(b: u8) -> Option<u8> {
    (b as char).to_digit(16).map(|d| d as u8)
}

/// Lexically normalises `a/./b/../c` to `a/c`; a leading `..` stays.
fn normalize(path: &Path) -> PathBuf {
    let mut out: Vec<Component> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => match out.last() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                Some(Component::RootDir | Component::Prefix(_)) => {}
                _ => out.push(c),
            },
            _ => out.push(c),
        }
    }
    out.iter().collect()
}

/// Resolves `reference` (already decoded, with `/` or `\` separators)
/// against `base_dir`. Unless `allow_outside`, refuses absolute paths and
/// paths that leave `base_dir`.
pub fn resolve(base_dir: &Path, reference: &str, allow_outside: bool) -> Result<PathBuf, Refusal> {
    let cleaned = reference.replace('\\', "/");
    let has_scheme = cleaned
        .split_once(':')
        .is_some_and(|(scheme, _)| scheme.len() > 1 && scheme.chars().all(|c| c.is_ascii_alphanumeric()));
    if has_scheme {
        return Err(Refusal::Scheme);
    }
    let relative = Path::new(&cleaned);
    // A Windows drive letter (`C:/x`) is caught above as a one-letter scheme
    // only when longer than one character, so check it here.
    let drive = cleaned.len() >= 2 && cleaned.as_bytes()[1] == b':';
    if relative.is_absolute() || cleaned.starts_with('/') || drive {
        if allow_outside {
            return Ok(PathBuf::from(cleaned));
        }
        return Err(Refusal::Outside);
    }
    let normal = normalize(relative);
    if normal.components().next() == Some(Component::ParentDir) && !allow_outside {
        return Err(Refusal::Outside);
    }
    Ok(base_dir.join(normal))
}

/// `target` expressed relative to `from_dir` (both made absolute against
/// the current directory first), with `/` separators.
pub fn relative_to(target: &Path, from_dir: &Path) -> String {
    let absolute = |p: &Path| normalize(&std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf()));
    let target = absolute(target);
    let from = absolute(from_dir);
    let t: Vec<Component> = target.components().collect();
    let f: Vec<Component> = from.components().collect();
    let common = t.iter().zip(&f).take_while(|(a, b)| a == b).count();
    // Sharing only the root (or drive) is no better than an absolute path.
    let only_root = t.iter().take(common).all(|c| matches!(c, Component::RootDir | Component::Prefix(_)));
    if only_root {
        return target.to_string_lossy().replace('\\', "/");
    }
    let mut parts: Vec<String> = Vec::new();
    parts.extend(std::iter::repeat_n("..".to_string(), f.len() - common));
    parts.extend(t[common..].iter().map(|c| c.as_os_str().to_string_lossy().into_owned()));
    parts.join("/")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn refuses_escapes_and_schemes() {
        let base = Path::new("/models/duck");
        assert_eq!(resolve(base, "../../etc/passwd", false), Err(Refusal::Outside));
        assert_eq!(resolve(base, "/etc/passwd", false), Err(Refusal::Outside));
        assert_eq!(resolve(base, "C:\\x.bin", false), Err(Refusal::Outside));
        assert_eq!(resolve(base, "http://example.com/a.bin", false), Err(Refusal::Scheme));
        assert_eq!(resolve(base, "a/../b.bin", false), Ok(PathBuf::from("/models/duck/b.bin")));
        assert_eq!(resolve(base, "..\\x.bin", true), Ok(PathBuf::from("/models/duck/../x.bin")));
        assert_eq!(resolve(base, "tex\\a b.png", false), Ok(PathBuf::from("/models/duck/tex/a b.png")));
    }

    #[test]
    fn decodes_and_relativises() {
        assert_eq!(percent_decode("a%20b%2Fc%zz%4"), "a b/c%zz%4");
        assert_eq!(relative_to(Path::new("/a/b/c.png"), Path::new("/a/d")), "../b/c.png");
        assert_eq!(relative_to(Path::new("/a/b/c.png"), Path::new("/a/b")), "c.png");
    }
}
