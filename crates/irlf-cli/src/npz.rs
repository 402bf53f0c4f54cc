//! Reading NumPy `.npy` / `.npz` files (through `npyz`) with every check the
//! formats need, and writing `.npz` outputs (uncompressed, as `numpy.savez`
//! does) atomically.

use std::io::{Cursor, Read, Write};
use std::path::{Path, PathBuf};

use npyz::npz::NpzArchive;

use crate::error::{CliError, Result};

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
    archive: NpzArchive<Cursor<Vec<u8>>>,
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
    /// Reads `path`.
    ///
    /// # Errors
    /// [`CliError::Io`] if it cannot be read, [`CliError::Input`] if it is not
    /// a zip archive (truncated, corrupted, another format).
    pub fn open(path: &Path) -> Result<Self> {
        let bytes = std::fs::read(path)
            .map_err(|e| CliError::input(path, format!("cannot read the file: {e}")))?;
        Npz::from_bytes(bytes, path)
    }

    /// Parses `bytes`; `path` names the source in errors.
    ///
    /// # Errors
    /// [`CliError::Input`] if the bytes are not a zip archive.
    pub fn from_bytes(bytes: Vec<u8>, path: &Path) -> Result<Self> {
        let archive = NpzArchive::new(Cursor::new(bytes)).map_err(|e| {
            CliError::input(
                path,
                format!("not a readable .npz archive ({e}); is the file truncated or corrupted?"),
            )
        })?;
        Ok(Npz {
            path: path.to_path_buf(),
            archive,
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
        // a corrupted header cannot claim more data than the file holds.
        let bytes = match self.archive.zip_archive().by_name(&format!("{name}.npy")) {
            Ok(mut f) => {
                let size = f.size();
                if size > (1u64 << 40) {
                    return Err(bad(format!("array `{name}` claims {size} bytes")));
                }
                let mut v = Vec::new();
                f.read_to_end(&mut v)
                    .map_err(|e| bad(format!("array `{name}`: {e} (truncated or corrupted)")))?;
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
pub fn read_npy_f64(path: &Path) -> Result<Array<f64>> {
    let bytes = std::fs::read(path)
        .map_err(|e| CliError::input(path, format!("cannot read the file: {e}")))?;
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

/// An array to write.
pub struct Out {
    name: String,
    descr: &'static str,
    shape: Vec<usize>,
    bytes: Vec<u8>,
    /// The first entry that is NaN or infinite (float arrays).
    non_finite: Option<(usize, f64)>,
}

impl Out {
    /// A float64 array of `shape`.
    ///
    /// # Panics
    /// If `shape` does not hold `data.len()` values (a caller bug).
    #[track_caller]
    pub fn f64s(name: &str, shape: &[usize], data: &[f64]) -> Self {
        let mut out = Out::little_endian(
            name,
            "<f8",
            shape,
            data.len(),
            data.iter().flat_map(|x| x.to_le_bytes()),
        );
        out.non_finite = data
            .iter()
            .position(|x| !x.is_finite())
            .map(|i| (i, data[i]));
        out
    }

    /// An int64 array of `shape`.
    #[track_caller]
    pub fn i64s(name: &str, shape: &[usize], data: &[i64]) -> Self {
        Out::little_endian(
            name,
            "<i8",
            shape,
            data.len(),
            data.iter().flat_map(|x| x.to_le_bytes()),
        )
    }

    /// An int32 array of `shape`.
    #[track_caller]
    pub fn i32s(name: &str, shape: &[usize], data: &[i32]) -> Self {
        Out::little_endian(
            name,
            "<i4",
            shape,
            data.len(),
            data.iter().flat_map(|x| x.to_le_bytes()),
        )
    }

    #[track_caller]
    fn little_endian(
        name: &str,
        descr: &'static str,
        shape: &[usize],
        n: usize,
        bytes: impl Iterator<Item = u8>,
    ) -> Self {
        assert_eq!(shape.iter().product::<usize>(), n, "shape of `{name}`");
        Out {
            name: name.into(),
            descr,
            shape: shape.to_vec(),
            bytes: bytes.collect(),
            non_finite: None,
        }
    }

    /// Raw bytes with a type string (for tests of wrong dtypes).
    pub fn raw(name: &str, descr: &'static str, shape: &[usize], bytes: Vec<u8>) -> Self {
        Out {
            name: name.into(),
            descr,
            shape: shape.to_vec(),
            bytes,
            non_finite: None,
        }
    }

    /// The `.npy` encoding (format version 1.0).
    pub fn npy(&self) -> Vec<u8> {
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
        let mut out = Vec::with_capacity(10 + header.len() + self.bytes.len());
        out.extend_from_slice(b"\x93NUMPY\x01\x00");
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        out.extend_from_slice(&self.bytes);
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

/// The `.npz` encoding of `arrays` (stored, uncompressed, like `numpy.savez`).
pub fn npz_bytes(arrays: &[Out]) -> Vec<u8> {
    let mut zip = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let options = zip::write::FileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .large_file(true);
    for a in arrays {
        zip.start_file(format!("{}.npy", a.name), options)
            .expect("writing to memory");
        zip.write_all(&a.npy()).expect("writing to memory");
    }
    zip.finish().expect("writing to memory").into_inner()
}

/// Writes `bytes` to `path` atomically ([`mdp_core::write_atomic`]: an
/// exclusively created temporary file with an unpredictable name in the
/// same directory, synced, then renamed).
///
/// # Errors
/// [`CliError::Io`].
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    mdp_core::write_atomic(path, bytes).map_err(|source| CliError::Io {
        path: path.to_path_buf(),
        source,
    })
}
