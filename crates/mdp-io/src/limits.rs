//! What reading an input may cost, and reading whole files within it.

use std::io::Read;
use std::path::Path;

use crate::error::{BadLimit, InputError, Result};

/// What reading an input may cost: every file and every archive entry is
/// read against these limits, checked while reading (a compressed entry that
/// expands beyond them is stopped there, whatever size it declares).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Limits {
    /// The most bytes one input file may hold, and the most bytes the
    /// entries of one `.npz` archive may decode to, in all.
    pub max_decoded_bytes: u64,
}

impl Limits {
    /// 4 GiB: a bundle of the benchmark's 837,808-state model (30.2 M
    /// transition entries, 1,401 sparse features) is 509 MB.
    pub const DEFAULT_MAX_DECODED_BYTES: u64 = 4 << 30;
    /// The environment variable that sets [`Limits::max_decoded_bytes`]
    /// (the `--max-decoded-bytes` flag overrides it).
    pub const ENV: &'static str = "IRLF_MAX_DECODED_BYTES";

    /// The limits set by [`Limits::ENV`], or the defaults.
    ///
    /// # Errors
    /// [`BadLimit`] for a value that is not a positive integer.
    pub fn from_env() -> Result<Self, BadLimit> {
        match std::env::var(Self::ENV) {
            Ok(v) => Self::parse(&v).ok_or_else(|| BadLimit {
                source_name: Self::ENV.to_string(),
                value: v,
            }),
            Err(_) => Ok(Self::default()),
        }
    }

    /// A positive number of bytes, as the flag and the variable take it.
    pub fn parse(v: &str) -> Option<Self> {
        v.trim()
            .parse::<u64>()
            .ok()
            .filter(|&b| b > 0)
            .map(|max_decoded_bytes| Limits { max_decoded_bytes })
    }

    pub(crate) fn exceeded(&self, what: String) -> String {
        format!(
            "{what} beyond the decoded-size limit of {} bytes (raise it with --max-decoded-bytes or {})",
            self.max_decoded_bytes,
            Self::ENV
        )
    }
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_decoded_bytes: Self::DEFAULT_MAX_DECODED_BYTES,
        }
    }
}

/// Reads a whole input file: refused if it is not a regular file (a device
/// such as `/dev/zero`, a pipe, a directory) or if it holds more than the
/// limit (checked on the open file and again while reading).
///
/// # Errors
/// [`InputError`] naming the file and the reason.
pub fn read_file(path: &Path, limits: &Limits) -> Result<Vec<u8>> {
    let bad = |m: String| InputError::new(path, m);
    let (file, len) = open_regular(path, limits)?;
    let max = limits.max_decoded_bytes;
    let mut v = Vec::new();
    v.try_reserve_exact(len as usize)
        .map_err(|_| bad(format!("cannot allocate {len} bytes to read it")))?;
    file.take(max + 1)
        .read_to_end(&mut v)
        .map_err(|e| bad(format!("cannot read the file: {e}")))?;
    if v.len() as u64 > max {
        return Err(bad(limits.exceeded("grew while being read".into())));
    }
    Ok(v)
}

/// Opens an input file and gives its length: refused if it is not a
/// regular file or holds more than the limit.
pub(crate) fn open_regular(path: &Path, limits: &Limits) -> Result<(std::fs::File, u64)> {
    let bad = |m: String| InputError::new(path, m);
    let file = std::fs::File::open(path).map_err(|e| bad(format!("cannot read the file: {e}")))?;
    let meta = file
        .metadata()
        .map_err(|e| bad(format!("cannot read the file: {e}")))?;
    if !meta.is_file() {
        return Err(bad(
            "is not a regular file (a device, a pipe or a directory); give a file".into(),
        ));
    }
    if meta.len() > limits.max_decoded_bytes {
        return Err(bad(limits.exceeded(format!("holds {} bytes,", meta.len()))));
    }
    Ok((file, meta.len()))
}

/// Reads a whole input text file, as [`read_file`], and checks it is UTF-8.
///
/// # Errors
/// [`InputError`] naming the file and the reason.
pub fn read_text(path: &Path, limits: &Limits) -> Result<String> {
    String::from_utf8(read_file(path, limits)?).map_err(|e| {
        InputError::new(
            path,
            format!(
                "is not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}
