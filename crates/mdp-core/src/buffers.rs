//! Small helpers shared by every crate above: reusing a workspace buffer
//! and writing a file atomically.

use std::hash::{BuildHasher, Hasher};
use std::io::Write;
use std::path::Path;

/// Makes `v` exactly `n` long for reuse as a workspace: unchanged when it
/// already is (its contents are kept, to be overwritten by the caller),
/// otherwise cleared and refilled with zeros.
pub fn resize_buffer(v: &mut Vec<f64>, n: usize) {
    if v.len() != n {
        v.clear();
        v.resize(n, 0.0);
    }
}

/// Writes `bytes` to `path` atomically: into a new temporary file in the
/// same directory, created exclusively (so an existing file or a planted
/// symbolic link under that name is never opened) under a name no other
/// process can predict (64 bits from the standard library's randomly seeded
/// hasher), synced, then renamed over `path`. On any error the temporary
/// file is removed and `path` is untouched.
///
/// # Errors
/// The I/O error of creating, writing, syncing or renaming.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".to_string());
    for _ in 0..16 {
        let tmp = dir.join(format!(".{name}.{:016x}.tmp", random_tag()));
        let mut file = match std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
        {
            Ok(f) => f,
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        };
        let result = file
            .write_all(bytes)
            .and_then(|()| file.sync_all())
            .and_then(|()| std::fs::rename(&tmp, path));
        if result.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        return result;
    }
    Err(std::io::Error::new(
        std::io::ErrorKind::AlreadyExists,
        format!("no unused temporary name next to {}", path.display()),
    ))
}

/// 64 bits no other process can predict: `RandomState` is seeded from the
/// operating system's random source.
fn random_tag() -> u64 {
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u32(std::process::id());
    if let Ok(t) = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH) {
        h.write_u128(t.as_nanos());
    }
    h.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_writes_replace_the_file_and_leave_no_temporary() {
        let dir = std::env::temp_dir().join(format!("irlf-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("out.txt");
        write_atomic(&path, b"first").unwrap();
        write_atomic(&path, b"second").unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), b"second");
        let names: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names, vec![std::ffi::OsString::from("out.txt")]);
        // A directory that does not exist: an error, nothing written.
        assert!(write_atomic(&dir.join("missing/x"), b"x").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
        assert_ne!(random_tag(), random_tag());
    }

    #[test]
    fn buffers_are_reused_or_zeroed() {
        let mut v = vec![1.0, 2.0];
        resize_buffer(&mut v, 2);
        assert_eq!(v, [1.0, 2.0]);
        resize_buffer(&mut v, 3);
        assert_eq!(v, [0.0; 3]);
    }
}
