//! Reading NumPy `.npy` / `.npz` files (through `npyz`) with every check the
//! formats need, and writing `.npz` outputs (uncompressed, as `numpy.savez`
//! does) atomically.

use std::borrow::Cow;
use std::io::{Cursor, Read, Write};
use std::path::{Path, PathBuf};

use npyz::npz::NpzArchive;

use crate::error::{CliError, Result};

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
    /// [`CliError::Usage`] for a value that is not a positive integer.
    pub fn from_env() -> Result<Self> {
        match std::env::var(Self::ENV) {
            Ok(v) => Self::parse(&v).ok_or_else(|| {
                CliError::Usage(format!(
                    "{} = {v:?}: expected a positive number of bytes",
                    Self::ENV
                ))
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

    fn exceeded(&self, what: String) -> String {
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
/// [`CliError::Input`] naming the file and the reason.
pub fn read_file(path: &Path, limits: &Limits) -> Result<Vec<u8>> {
    let bad = |m: String| CliError::input(path, m);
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
fn open_regular(path: &Path, limits: &Limits) -> Result<(std::fs::File, u64)> {
    let bad = |m: String| CliError::input(path, m);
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

/// Where an archive's bytes come from.
enum Source {
    Memory(Cursor<Vec<u8>>),
    File(std::io::BufReader<std::fs::File>),
}

impl Read for Source {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        match self {
            Source::Memory(c) => c.read(buf),
            Source::File(f) => f.read(buf),
        }
    }
}

impl std::io::Seek for Source {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        match self {
            Source::Memory(c) => c.seek(pos),
            Source::File(f) => f.seek(pos),
        }
    }
}

/// Reads a whole input text file, as [`read_file`], and checks it is UTF-8.
///
/// # Errors
/// [`CliError::Input`] naming the file and the reason.
pub fn read_text(path: &Path, limits: &Limits) -> Result<String> {
    String::from_utf8(read_file(path, limits)?).map_err(|e| {
        CliError::input(
            path,
            format!(
                "is not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// An array read from a file: its shape and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct Array<T> {
    /// Shape (`[]` for a scalar).
    pub shape: Vec<usize>,
    /// Values in C order.
    pub data: Vec<T>,
}

/// An `.npz` archive held in memory.
pub struct Npz {
    path: PathBuf,
    archive: NpzArchive<Source>,
    limits: Limits,
    /// Bytes the entries read so far decoded to.
    decoded: u64,
}

fn shape_string(shape: &[usize]) -> String {
    match shape {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

impl Npz {
    /// Opens `path`, reading its entries from the file as they are asked
    /// for (the archive is never held in memory whole).
    ///
    /// # Errors
    /// [`CliError::Input`] if it cannot be read, is not a regular file, is
    /// over the limit or is not a zip archive (truncated, corrupted, another
    /// format).
    pub fn open(path: &Path, limits: &Limits) -> Result<Self> {
        let (file, _) = open_regular(path, limits)?;
        Npz::from_source(Source::File(std::io::BufReader::new(file)), path, limits)
    }

    /// Parses `bytes`; `path` names the source in errors; its entries are
    /// read against `limits`.
    ///
    /// # Errors
    /// [`CliError::Input`] if the bytes are not a zip archive.
    pub fn from_bytes(bytes: Vec<u8>, path: &Path, limits: &Limits) -> Result<Self> {
        Npz::from_source(Source::Memory(Cursor::new(bytes)), path, limits)
    }

    fn from_source(source: Source, path: &Path, limits: &Limits) -> Result<Self> {
        let archive = NpzArchive::new(source).map_err(|e| {
            CliError::input(
                path,
                format!("not a readable .npz archive ({e}); is the file truncated or corrupted?"),
            )
        })?;
        Ok(Npz {
            path: path.to_path_buf(),
            archive,
            limits: *limits,
            decoded: 0,
        })
    }

    /// The path the archive came from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Names of the arrays.
    pub fn names(&self) -> Vec<String> {
        self.archive.array_names().map(|s| s.to_string()).collect()
    }

    /// Whether the archive holds `name`.
    pub fn has(&self, name: &str) -> bool {
        self.archive.array_names().any(|n| n == name)
    }

    /// Reads array `name`, checking its type string is one of `accept` and
    /// that its declared size fits in the stored bytes (a corrupted header
    /// cannot make it allocate more than the file holds). `convert` reads the
    /// values for the type string found.
    fn read<T>(
        &mut self,
        name: &str,
        accept: &[&str],
        what: &str,
        convert: impl FnOnce(&str, npyz::NpyFile<&[u8]>) -> std::io::Result<Vec<T>>,
    ) -> Result<Option<Array<T>>> {
        let path = self.path.clone();
        let bad = |m: String| CliError::input(&path, m);
        // The whole entry is read first, so that the zip CRC-32 is checked
        // (a flipped byte is an error, never a silently different array) and
        // a corrupted header cannot claim more data than the file holds. It
        // is read against what is left of the decoded-size limit, whatever
        // size it declares: a deflate bomb stops at the limit.
        let limits = self.limits;
        let left = limits.max_decoded_bytes.saturating_sub(self.decoded);
        let bytes = match self.archive.zip_archive().by_name(&format!("{name}.npy")) {
            Ok(f) => {
                let size = f.size();
                if size > left {
                    return Err(bad(limits.exceeded(format!(
                        "array `{name}` declares {size} bytes, with {} read before it,",
                        self.decoded
                    ))));
                }
                let mut v = Vec::new();
                v.try_reserve_exact(size as usize).map_err(|_| {
                    bad(format!("array `{name}`: cannot allocate its {size} bytes"))
                })?;
                f.take(left + 1)
                    .read_to_end(&mut v)
                    .map_err(|e| bad(format!("array `{name}`: {e} (truncated or corrupted)")))?;
                if v.len() as u64 > left {
                    return Err(bad(limits.exceeded(format!(
                        "array `{name}` expands (it declares {size} bytes)"
                    ))));
                }
                v
            }
            Err(zip::result::ZipError::FileNotFound) => return Ok(None),
            Err(e) => return Err(bad(format!("array `{name}`: {e} (truncated or corrupted)"))),
        };
        let npy = npyz::NpyFile::new(&bytes[..])
            .map_err(|e| bad(format!("array `{name}`: unreadable .npy header ({e})")))?;
        let type_str = match npy.dtype() {
            npyz::DType::Plain(ts) => ts.to_string(),
            other => {
                return Err(bad(format!(
                    "array `{name}` has a structured dtype {other:?}; expected {what}"
                )))
            }
        };
        let normalised = type_str.replace(['|', '='], "<");
        if !accept.contains(&normalised.as_str()) {
            return Err(bad(format!(
                "array `{name}` has dtype {type_str}; expected {what}"
            )));
        }
        if npy.order() == npyz::Order::Fortran && npy.shape().len() > 1 {
            return Err(bad(format!("array `{name}` is in Fortran order; save it C-contiguous (numpy.ascontiguousarray)")));
        }
        self.decoded += bytes.len() as u64;
        // Every dimension within the limit too: an empty array of shape
        // (2^40, 0) holds no bytes but would still be walked row by row.
        if let Some(d) = npy.shape().iter().find(|&&d| d > limits.max_decoded_bytes) {
            return Err(bad(
                limits.exceeded(format!("array `{name}` declares a dimension of {d},"))
            ));
        }
        let shape: Vec<usize> = npy.shape().iter().map(|&d| d as usize).collect();
        let item = normalised[2..].parse::<u64>().unwrap_or(8);
        let declared = npy
            .shape()
            .iter()
            .try_fold(item, |acc, &d| acc.checked_mul(d));
        if declared.is_none_or(|b| b > bytes.len() as u64) {
            return Err(bad(format!("array `{name}` declares shape {} but the file holds only {} bytes for it (truncated or corrupted)", shape_string(&shape), bytes.len())));
        }
        let data = convert(&normalised, npy).map_err(|e| {
            bad(format!(
                "array `{name}`: cannot read the values ({e}); truncated or corrupted?"
            ))
        })?;
        let n: usize = shape.iter().product();
        if data.len() != n {
            return Err(bad(format!(
                "array `{name}`: shape {} but {} values",
                shape_string(&shape),
                data.len()
            )));
        }
        Ok(Some(Array { shape, data }))
    }

    /// A float64 array, or `None` if absent.
    ///
    /// # Errors
    /// [`CliError::Input`] for another dtype or a corrupted entry.
    pub fn f64s(&mut self, name: &str) -> Result<Option<Array<f64>>> {
        self.read(name, &["<f8", ">f8"], "float64", |_, npy| {
            npy.into_vec::<f64>()
        })
    }

    /// An integer array (int32, int64, uint32 or uint64) as `i64`, or `None`.
    ///
    /// # Errors
    /// [`CliError::Input`] for another dtype, a uint64 value above
    /// `i64::MAX`, or a corrupted entry.
    pub fn ints(&mut self, name: &str) -> Result<Option<Array<i64>>> {
        let accept = [
            "<i4", ">i4", "<i8", ">i8", "<u4", ">u4", "<u8", ">u8", "<i2", "<u2", "<i1", "<u1",
        ];
        let path = self.path.clone();
        let mut overflow = false;
        let out = self.read(
            name,
            &accept,
            "an integer type (int32 or int64)",
            |ts, npy| match &ts[1..] {
                "i4" => npy
                    .into_vec::<i32>()
                    .map(|v| v.into_iter().map(i64::from).collect()),
                "i8" => npy.into_vec::<i64>(),
                "u4" => npy
                    .into_vec::<u32>()
                    .map(|v| v.into_iter().map(i64::from).collect()),
                "i2" => npy
                    .into_vec::<i16>()
                    .map(|v| v.into_iter().map(i64::from).collect()),
                "u2" => npy
                    .into_vec::<u16>()
                    .map(|v| v.into_iter().map(i64::from).collect()),
                "i1" => npy
                    .into_vec::<i8>()
                    .map(|v| v.into_iter().map(i64::from).collect()),
                "u1" => npy
                    .into_vec::<u8>()
                    .map(|v| v.into_iter().map(i64::from).collect()),
                _ => npy.into_vec::<u64>().map(|v| {
                    v.into_iter()
                        .map(|x| {
                            overflow |= x > i64::MAX as u64;
                            x as i64
                        })
                        .collect()
                }),
            },
        )?;
        if overflow {
            return Err(CliError::input(
                &path,
                format!("array `{name}` holds a uint64 value above 2^63"),
            ));
        }
        Ok(out)
    }

    /// A required array: `f64s` or `ints` that must be present.
    ///
    /// # Errors
    /// [`CliError::Input`] naming the missing array.
    pub fn require<T>(&self, name: &str, found: Option<Array<T>>) -> Result<Array<T>> {
        found.ok_or_else(|| {
            CliError::input(
                &self.path,
                format!(
                    "missing array `{name}` (the archive has: {})",
                    self.names().join(", ")
                ),
            )
        })
    }

    /// A required integer scalar (shape `()` or `(1,)`).
    ///
    /// # Errors
    /// [`CliError::Input`] if missing, not an integer or not a scalar.
    pub fn scalar(&mut self, name: &str) -> Result<i64> {
        let a = self.ints(name)?;
        let a = self.require(name, a)?;
        if a.data.len() != 1 || a.shape.len() > 1 {
            return Err(CliError::input(
                &self.path,
                format!(
                    "`{name}` must be an integer scalar, got shape {}",
                    shape_string(&a.shape)
                ),
            ));
        }
        Ok(a.data[0])
    }

    /// Checks `a` has shape `want`.
    ///
    /// # Errors
    /// [`CliError::Input`] naming the array and both shapes.
    pub fn check_shape<T>(
        &self,
        name: &str,
        a: &Array<T>,
        want: &[usize],
        meaning: &str,
    ) -> Result<()> {
        if a.shape != want {
            return Err(CliError::input(
                &self.path,
                format!(
                    "`{name}` has shape {}, expected {} ({meaning})",
                    shape_string(&a.shape),
                    shape_string(want)
                ),
            ));
        }
        Ok(())
    }
}

/// Reads a single `.npy` file of float64.
///
/// # Errors
/// [`CliError::Io`] or [`CliError::Input`].
pub fn read_npy_f64(path: &Path, limits: &Limits) -> Result<Array<f64>> {
    let bytes = read_file(path, limits)?;
    let total = bytes.len() as u64;
    let npy = npyz::NpyFile::new(&bytes[..])
        .map_err(|e| CliError::input(path, format!("not a .npy file ({e})")))?;
    let ts = match npy.dtype() {
        npyz::DType::Plain(ts) => ts.to_string(),
        other => {
            return Err(CliError::input(
                path,
                format!("structured dtype {other:?}; expected float64"),
            ))
        }
    };
    if ts != "<f8" && ts != ">f8" {
        return Err(CliError::input(
            path,
            format!("dtype {ts}; expected float64"),
        ));
    }
    let shape: Vec<usize> = npy.shape().iter().map(|&d| d as usize).collect();
    if npy
        .shape()
        .iter()
        .try_fold(8u64, |a, &d| a.checked_mul(d))
        .is_none_or(|b| b > total)
    {
        return Err(CliError::input(
            path,
            format!(
                "declares shape {} but holds only {total} bytes (truncated?)",
                shape_string(&shape)
            ),
        ));
    }
    let data = npy
        .into_vec::<f64>()
        .map_err(|e| CliError::input(path, format!("cannot read the values ({e}); truncated?")))?;
    Ok(Array { shape, data })
}

/// The values of an [`Out`], borrowed from the result where they can be
/// (a policy of 10^8 entries is streamed into the archive, never copied).
enum Values<'a> {
    F64(Cow<'a, [f64]>),
    I64(Cow<'a, [i64]>),
    I32(Cow<'a, [i32]>),
    Raw(Vec<u8>),
}

/// An array to write.
pub struct Out<'a> {
    name: String,
    descr: &'static str,
    shape: Vec<usize>,
    values: Values<'a>,
    /// The first entry that is NaN or infinite (float arrays).
    non_finite: Option<(usize, f64)>,
}

impl<'a> Out<'a> {
    /// A float64 array of `shape`, borrowing `data`.
    ///
    /// # Panics
    /// If `shape` does not hold `data.len()` values (a caller bug).
    #[track_caller]
    pub fn f64s(name: &str, shape: &[usize], data: &'a [f64]) -> Self {
        Out::new_f64(name, shape, Cow::Borrowed(data))
    }

    /// A float64 array of `shape`, owning `data`.
    #[track_caller]
    pub fn f64s_owned(name: &str, shape: &[usize], data: Vec<f64>) -> Self {
        Out::new_f64(name, shape, Cow::Owned(data))
    }

    #[track_caller]
    fn new_f64(name: &str, shape: &[usize], data: Cow<'a, [f64]>) -> Self {
        let non_finite = data
            .iter()
            .position(|x| !x.is_finite())
            .map(|i| (i, data[i]));
        let mut out = Out::checked(name, "<f8", shape, data.len(), Values::F64(data));
        out.non_finite = non_finite;
        out
    }

    /// An int64 array of `shape`, borrowing `data`.
    #[track_caller]
    pub fn i64s(name: &str, shape: &[usize], data: &'a [i64]) -> Self {
        Out::checked(
            name,
            "<i8",
            shape,
            data.len(),
            Values::I64(Cow::Borrowed(data)),
        )
    }

    /// An int64 array of `shape`, owning `data`.
    #[track_caller]
    pub fn i64s_owned(name: &str, shape: &[usize], data: Vec<i64>) -> Self {
        Out::checked(
            name,
            "<i8",
            shape,
            data.len(),
            Values::I64(Cow::Owned(data)),
        )
    }

    /// An int32 array of `shape`, borrowing `data`.
    #[track_caller]
    pub fn i32s(name: &str, shape: &[usize], data: &'a [i32]) -> Self {
        Out::checked(
            name,
            "<i4",
            shape,
            data.len(),
            Values::I32(Cow::Borrowed(data)),
        )
    }

    /// An int32 array of `shape`, owning `data`.
    #[track_caller]
    pub fn i32s_owned(name: &str, shape: &[usize], data: Vec<i32>) -> Self {
        Out::checked(
            name,
            "<i4",
            shape,
            data.len(),
            Values::I32(Cow::Owned(data)),
        )
    }

    #[track_caller]
    fn checked(
        name: &str,
        descr: &'static str,
        shape: &[usize],
        n: usize,
        values: Values<'a>,
    ) -> Self {
        assert_eq!(shape.iter().product::<usize>(), n, "shape of `{name}`");
        Out {
            name: name.into(),
            descr,
            shape: shape.to_vec(),
            values,
            non_finite: None,
        }
    }

    /// Raw bytes with a type string (for tests of wrong dtypes).
    pub fn raw(name: &str, descr: &'static str, shape: &[usize], bytes: Vec<u8>) -> Self {
        Out {
            name: name.into(),
            descr,
            shape: shape.to_vec(),
            values: Values::Raw(bytes),
            non_finite: None,
        }
    }

    /// The `.npy` header (format version 1.0), padded so that the data
    /// starts on a multiple of 64 bytes.
    fn header(&self) -> Vec<u8> {
        let shape = match self.shape.as_slice() {
            [] => "()".to_string(),
            [n] => format!("({n},)"),
            s => format!(
                "({})",
                s.iter()
                    .map(|x| x.to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        };
        let mut header = format!(
            "{{'descr': '{}', 'fortran_order': False, 'shape': {shape}, }}",
            self.descr
        );
        // Magic (6) + version (2) + length (2) + header + '\n' is a multiple of 64.
        while (10 + header.len() + 1) % 64 != 0 {
            header.push(' ');
        }
        header.push('\n');
        let mut out = Vec::with_capacity(10 + header.len());
        out.extend_from_slice(b"\x93NUMPY\x01\x00");
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out
    }

    /// Writes the `.npy` encoding to `w`, the values through a small
    /// buffer (little-endian, whatever the host).
    fn write_npy<W: Write>(&self, w: &mut W) -> std::io::Result<()> {
        w.write_all(&self.header())?;
        fn chunked<T: Copy, const N: usize, W: Write>(
            w: &mut W,
            data: &[T],
            le: impl Fn(T) -> [u8; N],
        ) -> std::io::Result<()> {
            let mut buf = Vec::with_capacity(8192 * N);
            for c in data.chunks(8192) {
                buf.clear();
                for &x in c {
                    buf.extend_from_slice(&le(x));
                }
                w.write_all(&buf)?;
            }
            Ok(())
        }
        match &self.values {
            Values::F64(d) => chunked(w, d, f64::to_le_bytes),
            Values::I64(d) => chunked(w, d, i64::to_le_bytes),
            Values::I32(d) => chunked(w, d, i32::to_le_bytes),
            Values::Raw(b) => w.write_all(b),
        }
    }

    /// The `.npy` encoding (format version 1.0).
    pub fn npy(&self) -> Vec<u8> {
        let mut out = Vec::new();
        self.write_npy(&mut out).expect("writing to memory");
        out
    }
}

/// [`CliError::NonFinite`] for the first output array holding a NaN or an
/// infinity: no command writes a non-finite result.
///
/// # Errors
/// As above.
pub fn check_finite(arrays: &[Out]) -> Result<()> {
    match arrays
        .iter()
        .find_map(|a| a.non_finite.map(|(i, v)| (a, i, v)))
    {
        Some((a, index, value)) => Err(CliError::NonFinite {
            quantity: a.name.clone(),
            index,
            value,
        }),
        None => Ok(()),
    }
}

/// Writes `arrays` as an `.npz` archive (stored, uncompressed, like
/// `numpy.savez`) to `w`, streaming each array: nothing but a small buffer is
/// held beside the arrays themselves. Returns `w`.
///
/// # Errors
/// The I/O error of writing.
pub fn write_npz<W: Write + std::io::Seek>(w: W, arrays: &[Out<'_>]) -> std::io::Result<W> {
    let mut zip = zip::ZipWriter::new(w);
    let options = zip::write::FileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .large_file(true);
    for a in arrays {
        zip.start_file(format!("{}.npy", a.name), options)?;
        a.write_npy(&mut zip)?;
    }
    Ok(zip.finish()?)
}

/// The `.npz` encoding of `arrays`, in memory (for tests and small files).
pub fn npz_bytes(arrays: &[Out<'_>]) -> Vec<u8> {
    write_npz(Cursor::new(Vec::new()), arrays)
        .expect("writing to memory")
        .into_inner()
}

/// The file-system identity of `path` if it exists: (device, inode) on
/// Unix, the canonical path elsewhere.
fn identity(path: &Path) -> Option<(u64, u64, PathBuf)> {
    let meta = std::fs::metadata(path).ok()?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        Some((meta.dev(), meta.ino(), PathBuf::new()))
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        Some((0, 0, std::fs::canonicalize(path).ok()?))
    }
}

/// Refuses outputs that are the same file as an input (by device and inode,
/// so through any link or spelling of the path) or as each other: writing
/// them would replace the input.
///
/// # Errors
/// [`CliError::Usage`] naming both paths.
pub fn check_outputs(outputs: &[&Path], inputs: &[&Path]) -> Result<()> {
    for (i, out) in outputs.iter().enumerate() {
        for other in &outputs[i + 1..] {
            if out == other {
                return Err(CliError::Usage(format!(
                    "two outputs are the same file {}",
                    out.to_string_lossy()
                )));
            }
        }
        let Some(id) = identity(out) else { continue };
        for input in inputs {
            if identity(input).is_some_and(|i| i == id) {
                return Err(CliError::Usage(format!(
                    "the output {} is the input {} (the same file); write elsewhere",
                    out.to_string_lossy(),
                    input.to_string_lossy()
                )));
            }
        }
    }
    Ok(())
}

/// Writes a command's outputs all or none: every file is written in full
/// and synced to an exclusively created temporary beside its target (an
/// unpredictable name, never a link followed) before any is renamed into
/// place; if a write fails nothing is renamed, and if a rename fails the
/// outputs already renamed are removed again.
///
/// # Errors
/// [`CliError::Io`] naming the file.
pub fn write_outputs(outputs: Vec<(&Path, Output<'_>)>) -> Result<()> {
    let mut staged = Vec::with_capacity(outputs.len());
    for (path, what) in outputs {
        let io = |source| CliError::Io {
            path: path.to_path_buf(),
            source,
        };
        let mut file = mdp_core::AtomicFile::create(path).map_err(io)?;
        match what {
            Output::Npz(arrays) => {
                file = write_npz(file, arrays).map_err(io)?;
            }
            Output::Bytes(b) => file.write_all(b).map_err(io)?,
        }
        file.sync().map_err(io)?;
        staged.push((path, file));
    }
    let mut done: Vec<&Path> = Vec::with_capacity(staged.len());
    for (path, file) in staged {
        if let Err(source) = file.commit() {
            for p in done {
                let _ = std::fs::remove_file(p);
            }
            return Err(CliError::Io {
                path: path.to_path_buf(),
                source,
            });
        }
        done.push(path);
    }
    Ok(())
}

/// One output of a command.
pub enum Output<'a> {
    /// An `.npz` archive of these arrays.
    Npz(&'a [Out<'a>]),
    /// These bytes (a JSON summary).
    Bytes(&'a [u8]),
}
