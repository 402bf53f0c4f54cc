//! Small helpers shared by every crate above: reusing a workspace buffer
//! and writing a file atomically.

use std::hash::{BuildHasher, Hasher};
use std::io::Write;
use std::path::Path;

use crate::error::{MdpError, Result};

/// Makes `v` exactly `n` long for reuse as a workspace: unchanged when it
/// already is (its contents are kept, to be overwritten by the caller),
/// otherwise cleared and refilled with zeros.
pub fn resize_buffer(v: &mut Vec<f64>, n: usize) {
    if v.len() != n {
        v.clear();
        v.resize(n, 0.0);
    }
}

/// The number of elements of a buffer of shape `dims`, checked: a product
/// that overflows `usize` is [`MdpError::TooLarge`] naming `what` and the
/// dimensions.
///
/// # Errors
/// [`MdpError::TooLarge`].
pub fn checked_len(what: &'static str, dims: &[usize]) -> Result<usize> {
    dims.iter()
        .try_fold(1usize, |acc, &d| acc.checked_mul(d))
        .ok_or_else(|| MdpError::TooLarge {
            what,
            size: format!("{} values (overflows usize)", shape_text(dims)),
        })
}

fn shape_text(dims: &[usize]) -> String {
    dims.iter()
        .map(|d| d.to_string())
        .collect::<Vec<_>>()
        .join(" x ")
}

/// As [`resize_buffer`], but a length the allocator cannot provide is
/// [`MdpError::TooLarge`] naming `what`, not an abort.
///
/// # Errors
/// [`MdpError::TooLarge`].
pub fn try_resize_buffer(v: &mut Vec<f64>, n: usize, what: &'static str) -> Result<()> {
    if v.len() == n {
        return Ok(());
    }
    v.clear();
    if v.capacity() >= n {
        v.resize(n, 0.0);
        return Ok(());
    }
    // A new buffer: ask the allocator first (a size it cannot provide is an
    // error here, not an abort), then take the memory zeroed from the
    // system (`vec![0.0; n]` allocates zeroed pages, which the operating
    // system maps lazily, rather than writing n zeros).
    let mut probe: Vec<f64> = Vec::new();
    probe.try_reserve_exact(n).map_err(|_| MdpError::TooLarge {
        what,
        size: format!("{n} f64 values ({} bytes)", (n as u128) * 8),
    })?;
    drop(probe);
    *v = vec![0.0; n];
    Ok(())
}

/// A vector of `n` zeros, or [`MdpError::TooLarge`] naming `what` when the
/// allocator cannot provide it.
///
/// # Errors
/// [`MdpError::TooLarge`].
pub fn try_zeros(n: usize, what: &'static str) -> Result<Vec<f64>> {
    let mut v = Vec::new();
    try_resize_buffer(&mut v, n, what)?;
    Ok(v)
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
    let mut file = AtomicFile::create(path)?;
    file.write_all(bytes)?;
    file.sync()?;
    file.commit()
}

/// A file written in place of `path` all at once: its bytes go to a new
/// temporary file in the same directory, created exclusively (an existing
/// file or a planted symbolic link under that name is never opened) under a
/// name no other process can predict; [`AtomicFile::commit`] renames it over
/// `path`. Dropped without a commit, the temporary is removed and `path` is
/// untouched. It is `Write + Seek`, so an archive can be streamed into it.
#[derive(Debug)]
pub struct AtomicFile {
    file: std::fs::File,
    tmp: std::path::PathBuf,
    target: std::path::PathBuf,
    committed: bool,
}

impl AtomicFile {
    /// Creates the temporary for `path`.
    ///
    /// # Errors
    /// The I/O error of creating it (a missing or unwritable directory).
    pub fn create(path: &Path) -> std::io::Result<Self> {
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
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&tmp)
            {
                Ok(file) => {
                    return Ok(AtomicFile {
                        file,
                        tmp,
                        target: path.to_path_buf(),
                        committed: false,
                    })
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(e),
            }
        }
        Err(std::io::Error::new(
            std::io::ErrorKind::AlreadyExists,
            format!("no unused temporary name next to {}", path.display()),
        ))
    }

    /// Flushes the bytes to the disk.
    ///
    /// # Errors
    /// The I/O error of syncing.
    pub fn sync(&mut self) -> std::io::Result<()> {
        self.file.sync_all()
    }

    /// Renames the temporary over the target.
    ///
    /// # Errors
    /// The I/O error of renaming (the temporary is then removed).
    pub fn commit(mut self) -> std::io::Result<()> {
        std::fs::rename(&self.tmp, &self.target)?;
        self.committed = true;
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.file.write(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

impl std::io::Seek for AtomicFile {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        self.file.seek(pos)
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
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
    fn fallible_buffers_are_reused_zeroed_or_refused() {
        let mut v = vec![1.0, 2.0];
        try_resize_buffer(&mut v, 2, "v").unwrap();
        assert_eq!(v, [1.0, 2.0]);
        try_resize_buffer(&mut v, 1, "v").unwrap();
        assert_eq!(v, [0.0]);
        try_resize_buffer(&mut v, 1000, "v").unwrap();
        assert!(v.len() == 1000 && v.iter().all(|&x| x == 0.0));
        match try_resize_buffer(&mut v, usize::MAX / 4, "the big one") {
            Err(MdpError::TooLarge { what, .. }) => assert_eq!(what, "the big one"),
            other => panic!("{other:?}"),
        }
        assert!(matches!(
            checked_len("x", &[1 << 40, 1 << 40]),
            Err(MdpError::TooLarge { .. })
        ));
        assert_eq!(checked_len("x", &[3, 4, 5]).unwrap(), 60);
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
