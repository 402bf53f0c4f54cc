//! Reading `.npz` archives and `.npy` files headers first.
//!
//! [`Npz::header`] reads one entry's `.npy` header and nothing more (at most
//! [`crate::npy::MAX_HEADER_BYTES`] of it), so a format can check every
//! shape and dtype against every other before it decodes a single value.
//! Decoding ([`Npz::f64s_of`], [`Npz::ints_of`], [`Npz::indices_of`]) then
//! reserves exactly the declared array, fallibly, converts the values
//! straight into their target type and refuses an entry that inflates past
//! the declared bytes at that point. The arrays decoded from one archive
//! may declare at most [`Limits::max_decoded_bytes`] in all.

use std::collections::HashMap;
use std::io::{BufReader, Cursor, Read, Seek};
use std::path::{Path, PathBuf};

use crate::error::{InputError, Result};
use crate::limits::{open_regular, Limits};
use crate::npy::{self, shape_string, DecodeError, Header, Kind, Raw};

/// An array read from a file: its shape and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Array<T> {
    /// Shape (`[]` for a scalar).
    pub shape: Vec<usize>,
    /// Values in C order.
    pub data: Vec<T>,
}

/// Where an archive's bytes come from.
enum Source {
    Memory(Cursor<Vec<u8>>),
    File(BufReader<std::fs::File>),
}

impl Read for Source {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        match self {
            Source::Memory(c) => c.read(buf),
            Source::File(f) => f.read(buf),
        }
    }
}

impl Seek for Source {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        match self {
            Source::Memory(c) => c.seek(pos),
            Source::File(f) => f.seek(pos),
        }
    }
}

/// What a typed read accepts.
#[derive(Clone, Copy)]
enum Want {
    Float,
    Int,
}

impl Want {
    fn accepts(self, k: Kind) -> bool {
        match self {
            Want::Float => k == Kind::Float,
            Want::Int => k != Kind::Float,
        }
    }

    fn what(self) -> &'static str {
        match self {
            Want::Float => "float64",
            Want::Int => "an integer type (int32 or int64)",
        }
    }
}

/// The checks every header gets before its values are decoded: a dtype of
/// the kind wanted, C order, each dimension and the whole within the limit.
fn check_header(path: &Path, name: &str, h: &Header, want: Want, limits: &Limits) -> Result<u64> {
    let bad = |m: String| InputError::new(path, m);
    match h.dtype {
        Some(d) if want.accepts(d.kind) => {}
        _ => {
            return Err(bad(format!(
                "array `{name}` has dtype {}; expected {}",
                h.descr,
                want.what()
            )))
        }
    }
    if h.fortran_order && h.shape.len() > 1 {
        return Err(bad(format!(
            "array `{name}` is in Fortran order; save it C-contiguous (numpy.ascontiguousarray)"
        )));
    }
    // Every dimension within the limit too: an empty array of shape
    // (2^40, 0) holds no bytes but would still be walked row by row.
    if let Some(d) = h.shape.iter().find(|&&d| d > limits.max_decoded_bytes) {
        return Err(bad(
            limits.exceeded(format!("array `{name}` declares a dimension of {d},"))
        ));
    }
    match h.data_bytes() {
        Some(b) if b <= limits.max_decoded_bytes => Ok(b),
        _ => Err(bad(limits.exceeded(format!(
            "array `{name}` of shape {} and dtype {} declares more bytes than fit",
            h.shape_string(),
            h.descr
        )))),
    }
}

fn usize_shape(h: &Header) -> Vec<usize> {
    // Each dimension is within the limit (checked), so it fits in `usize`.
    h.shape.iter().map(|&d| d as usize).collect()
}

/// The message of a [`DecodeError`] for array `name`.
fn decode_message(name: &str, h: &Header, bytes: u64, e: DecodeError) -> String {
    match e {
        DecodeError::Alloc { bytes } => {
            format!("array `{name}`: cannot allocate {bytes} bytes for its values")
        }
        DecodeError::Truncated { read, io } => {
            let why = io.map(|e| format!(": {e}")).unwrap_or_default();
            format!(
                "array `{name}` declares shape {} but its entry ends after {read} values{why} (truncated or corrupted)",
                h.shape_string()
            )
        }
        DecodeError::Trailing => format!(
            "array `{name}`: its entry holds more than the {bytes} bytes its shape {} declares; refused at the declared size",
            h.shape_string()
        ),
        DecodeError::End(e) => format!("array `{name}`: {e} (truncated or corrupted)"),
        DecodeError::Value { index, message } => {
            format!("`{name}`[{}] {message}", position(&h.shape, index))
        }
    }
}

/// The C-order position of flat `index` in `shape`: `7` in a 1-D array,
/// `1, 3` in a `(2, 4)` one.
fn position(shape: &[u64], mut index: u64) -> String {
    if shape.len() < 2 || shape.contains(&0) {
        return index.to_string();
    }
    let mut at = vec![0u64; shape.len()];
    for (slot, &d) in at.iter_mut().zip(shape).rev() {
        *slot = index % d;
        index /= d;
    }
    at.iter().map(u64::to_string).collect::<Vec<_>>().join(", ")
}

/// An integer value, or why not.
fn int_of(x: Raw) -> std::result::Result<i64, String> {
    match x {
        Raw::I64(i) => Ok(i),
        Raw::Big(b) => Err(format!("= {b} is a uint64 value above 2^63")),
        Raw::F64(_) => Err("is not an integer".into()),
    }
}

/// An `.npz` archive read entry by entry from a file (or from memory).
pub struct Npz {
    path: PathBuf,
    archive: zip::ZipArchive<Source>,
    limits: Limits,
    /// Bytes the arrays decoded so far declared.
    decoded: u64,
    headers: HashMap<String, Header>,
}

impl Npz {
    /// Opens `path`, reading its entries from the file as they are asked
    /// for (the archive is never held in memory whole).
    ///
    /// # Errors
    /// [`InputError`] if it cannot be read, is not a regular file, is
    /// over the limit or is not a zip archive (truncated, corrupted, another
    /// format).
    pub fn open(path: &Path, limits: &Limits) -> Result<Self> {
        let (file, _) = open_regular(path, limits)?;
        Npz::from_source(Source::File(BufReader::new(file)), path, limits)
    }

    /// Parses `bytes`; `path` names the source in errors; its entries are
    /// read against `limits`.
    ///
    /// # Errors
    /// [`InputError`] if the bytes are not a zip archive.
    pub fn from_bytes(bytes: Vec<u8>, path: &Path, limits: &Limits) -> Result<Self> {
        Npz::from_source(Source::Memory(Cursor::new(bytes)), path, limits)
    }

    fn from_source(source: Source, path: &Path, limits: &Limits) -> Result<Self> {
        let archive = zip::ZipArchive::new(source).map_err(|e| {
            InputError::new(
                path,
                format!("not a readable .npz archive ({e}); is the file truncated or corrupted?"),
            )
        })?;
        Ok(Npz {
            path: path.to_path_buf(),
            archive,
            limits: *limits,
            decoded: 0,
            headers: HashMap::new(),
        })
    }

    /// The path the archive came from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The limits its entries are read against.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// Names of the arrays (the entries `NAME.npy`).
    pub fn names(&self) -> Vec<String> {
        self.archive
            .file_names()
            .filter_map(|n| n.strip_suffix(".npy"))
            .map(str::to_string)
            .collect()
    }

    /// Whether the archive holds `name`.
    pub fn has(&self, name: &str) -> bool {
        self.archive
            .file_names()
            .any(|n| n.strip_suffix(".npy") == Some(name))
    }

    fn bad(&self, m: String) -> InputError {
        InputError::new(&self.path, m)
    }

    /// Opens entry `name`, or `None` if absent.
    fn entry(&mut self, name: &str) -> Result<Option<zip::read::ZipFile<'_>>> {
        match self.archive.by_name(&format!("{name}.npy")) {
            Ok(f) => Ok(Some(f)),
            Err(zip::result::ZipError::FileNotFound) => Ok(None),
            Err(e) => Err(InputError::new(
                &self.path,
                format!("array `{name}`: {e} (truncated or corrupted)"),
            )),
        }
    }

    /// The `.npy` header of array `name` (its dtype, order and shape),
    /// reading no more of the entry than the header; `None` if absent.
    ///
    /// # Errors
    /// [`InputError`] for an unreadable entry or header, or a stored
    /// (uncompressed) entry too short for the bytes its header declares.
    pub fn header(&mut self, name: &str) -> Result<Option<Header>> {
        if let Some(h) = self.headers.get(name) {
            return Ok(Some(h.clone()));
        }
        let path = self.path.clone();
        let Some(mut f) = self.entry(name)? else {
            return Ok(None);
        };
        let stored =
            (f.compression() == zip::CompressionMethod::Stored).then(|| f.compressed_size());
        let h = npy::read_header(&mut f)
            .map_err(|e| InputError::new(&path, format!("array `{name}`: {e}")))?;
        drop(f);
        // A stored entry holds its bytes as they are: one that cannot hold
        // the declared array is truncated, whatever else it declares.
        if let (Some(held), Some(data)) = (stored, h.data_bytes()) {
            if data.checked_add(h.prefix_bytes).is_none_or(|b| b > held) {
                return Err(InputError::new(&path, format!(
                    "array `{name}` declares shape {} ({data} bytes) but its entry holds only {} bytes for it (truncated or corrupted)",
                    h.shape_string(),
                    held.saturating_sub(h.prefix_bytes)
                )));
            }
        }
        self.headers.insert(name.to_string(), h.clone());
        Ok(Some(h))
    }

    /// The header of a required array `name`.
    ///
    /// # Errors
    /// As [`Npz::header`], and [`InputError`] naming the missing array.
    pub fn require_header(&mut self, name: &str) -> Result<Header> {
        let h = self.header(name)?;
        self.require(name, h)
    }

    /// The header of a required float64 array `name`, its dtype, order and
    /// size checked (see [`Npz::header`]).
    ///
    /// # Errors
    /// [`InputError`] for a missing array, another dtype, Fortran order or
    /// a size beyond the limit.
    pub fn float_header(&mut self, name: &str) -> Result<Header> {
        let h = self.require_header(name)?;
        check_header(&self.path, name, &h, Want::Float, &self.limits)?;
        Ok(h)
    }

    /// The header of a required integer array `name`, checked as
    /// [`Npz::float_header`] does.
    ///
    /// # Errors
    /// As [`Npz::float_header`].
    pub fn int_header(&mut self, name: &str) -> Result<Header> {
        let h = self.require_header(name)?;
        check_header(&self.path, name, &h, Want::Int, &self.limits)?;
        Ok(h)
    }

    /// Checks that the arrays `names` (each present) declare at most what
    /// is left of the decoded-size limit, together; call it before decoding
    /// the first of them.
    ///
    /// # Errors
    /// [`InputError`] naming the total and the limit.
    pub fn check_total(&mut self, names: &[&str]) -> Result<()> {
        let mut total = self.decoded;
        for name in names {
            if let Some(h) = self.header(name)? {
                total = total.saturating_add(h.data_bytes().unwrap_or(u64::MAX));
            }
        }
        if total > self.limits.max_decoded_bytes {
            return Err(self.bad(self.limits.exceeded(format!(
                "the arrays {} declare {total} bytes in all,",
                names.join(", ")
            ))));
        }
        Ok(())
    }

    /// Decodes array `name` (whose header is `h`, already checked to be of
    /// the kind `want`) through `convert`.
    fn decode<T>(
        &mut self,
        name: &str,
        want: Want,
        convert: impl FnMut(Raw) -> std::result::Result<T, String>,
    ) -> Result<Option<Array<T>>> {
        let Some(h) = self.header(name)? else {
            return Ok(None);
        };
        let bytes = check_header(&self.path, name, &h, want, &self.limits)?;
        if self.decoded.saturating_add(bytes) > self.limits.max_decoded_bytes {
            return Err(self.bad(self.limits.exceeded(format!(
                "array `{name}` declares {bytes} bytes, with {} read before it,",
                self.decoded
            ))));
        }
        let path = self.path.clone();
        let mut f = self.entry(name)?.expect("the entry whose header was read");
        // The header again (bounded as before), then exactly the values.
        let again = npy::read_header(&mut f)
            .map_err(|e| InputError::new(&path, format!("array `{name}`: {e}")))?;
        if again != h {
            return Err(InputError::new(
                &path,
                format!("array `{name}`: its header changed between two reads"),
            ));
        }
        let data = npy::decode(&mut f, &h, convert)
            .map_err(|e| InputError::new(&path, decode_message(name, &h, bytes, e)))?;
        drop(f);
        self.decoded += bytes;
        Ok(Some(Array {
            shape: usize_shape(&h),
            data,
        }))
    }

    /// A float64 array, or `None` if absent.
    ///
    /// # Errors
    /// [`InputError`] for another dtype or a corrupted entry.
    pub fn f64s(&mut self, name: &str) -> Result<Option<Array<f64>>> {
        self.decode(name, Want::Float, |x| match x {
            Raw::F64(v) => Ok(v),
            _ => Err("is not a float".into()),
        })
    }

    /// A float64 array that must be present (see [`Npz::f64s`]).
    ///
    /// # Errors
    /// As [`Npz::f64s`], and [`InputError`] naming the missing array.
    pub fn f64s_of(&mut self, name: &str) -> Result<Array<f64>> {
        let a = self.f64s(name)?;
        self.require(name, a)
    }

    /// An integer array (any width, signed or not) as `i64`, or `None`.
    ///
    /// # Errors
    /// [`InputError`] for another dtype, a uint64 value above
    /// `i64::MAX`, or a corrupted entry.
    pub fn ints(&mut self, name: &str) -> Result<Option<Array<i64>>> {
        self.decode(name, Want::Int, int_of)
    }

    /// An integer array that must be present (see [`Npz::ints`]).
    ///
    /// # Errors
    /// As [`Npz::ints`], and [`InputError`] naming the missing array.
    pub fn ints_of(&mut self, name: &str) -> Result<Array<i64>> {
        let a = self.ints(name)?;
        self.require(name, a)
    }

    /// An integer array that must be present, each value an index of
    /// type `T` (`u32`, `usize`) at most `max`, converted as it is decoded
    /// (no second copy).
    ///
    /// # Errors
    /// As [`Npz::ints_of`], and [`InputError`] naming the first negative
    /// value or the first above `max`.
    pub fn indices_of<T: TryFrom<u64>>(&mut self, name: &str, max: u64) -> Result<Array<T>> {
        let a = self.decode(name, Want::Int, |x| {
            let i = int_of(x)?;
            u64::try_from(i)
                .ok()
                .filter(|&u| u <= max)
                .and_then(|u| T::try_from(u).ok())
                .ok_or_else(|| {
                    if i < 0 {
                        format!("= {i} is negative")
                    } else {
                        format!("= {i} is not a valid index (at most {max})")
                    }
                })
        })?;
        self.require(name, a)
    }

    /// A required array: `found` must be present.
    ///
    /// # Errors
    /// [`InputError`] naming the missing array.
    pub fn require<T>(&self, name: &str, found: Option<T>) -> Result<T> {
        found.ok_or_else(|| {
            self.bad(format!(
                "missing array `{name}` (the archive has: {})",
                self.names().join(", ")
            ))
        })
    }

    /// A required integer scalar (shape `()` or `(1,)`), its shape checked
    /// before its value is read.
    ///
    /// # Errors
    /// [`InputError`] if missing, not an integer or not a scalar.
    pub fn scalar(&mut self, name: &str) -> Result<i64> {
        let h = self.require_header(name)?;
        if !(h.shape.is_empty() || h.shape == [1]) {
            return Err(self.bad(format!(
                "`{name}` must be an integer scalar, got shape {}",
                h.shape_string()
            )));
        }
        Ok(self.ints_of(name)?.data[0])
    }

    /// Checks that the header of `name` has shape `want`.
    ///
    /// # Errors
    /// [`InputError`] naming the array and both shapes.
    pub fn check_shape(&self, name: &str, h: &Header, want: &[u64], meaning: &str) -> Result<()> {
        if h.shape != want {
            return Err(self.bad(format!(
                "`{name}` has shape {}, expected {} ({meaning})",
                h.shape_string(),
                shape_string(want)
            )));
        }
        Ok(())
    }
}

/// A single `.npy` file, its header read and the values not yet.
pub struct Npy {
    path: PathBuf,
    file: BufReader<std::fs::File>,
    header: Header,
    limits: Limits,
}

impl Npy {
    /// Opens `path` (a regular file within the limits) and reads its header.
    ///
    /// # Errors
    /// [`InputError`] for an unreadable file, a bad header, or a file too
    /// short for the bytes the header declares.
    pub fn open(path: &Path, limits: &Limits) -> Result<Self> {
        let (file, len) = open_regular(path, limits)?;
        let mut file = BufReader::new(file);
        let header = npy::read_header(&mut file)
            .map_err(|e| InputError::new(path, format!("not a readable .npy file: {e}")))?;
        if let Some(data) = header.data_bytes() {
            if data
                .checked_add(header.prefix_bytes)
                .is_none_or(|b| b > len)
            {
                return Err(InputError::new(
                    path,
                    format!(
                        "declares shape {} but holds only {} bytes for it (truncated?)",
                        header.shape_string(),
                        len.saturating_sub(header.prefix_bytes)
                    ),
                ));
            }
        }
        Ok(Npy {
            path: path.to_path_buf(),
            file,
            header,
            limits: *limits,
        })
    }

    /// The header: check the shape here, before [`Npy::f64s`].
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// The values, which must be float64.
    ///
    /// # Errors
    /// [`InputError`] for another dtype or a truncated file.
    pub fn f64s(mut self) -> Result<Array<f64>> {
        let stem = self
            .path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned());
        let name = stem.as_deref().unwrap_or("the array");
        let h = self.header.clone();
        let bytes = check_header(&self.path, name, &h, Want::Float, &self.limits)?;
        let data = npy::decode(&mut self.file, &h, |x| match x {
            Raw::F64(v) => Ok(v),
            _ => Err("is not a float".into()),
        })
        .map_err(|e| InputError::new(&self.path, decode_message(name, &h, bytes, e)))?;
        Ok(Array {
            shape: usize_shape(&h),
            data,
        })
    }
}
