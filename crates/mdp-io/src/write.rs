//! Writing `.npy` / `.npz` files as NumPy does (`numpy.savez`: stored,
//! uncompressed, version-1.0 headers padded to 64 bytes), streaming each
//! array's values through a small buffer.

use std::borrow::Cow;
use std::io::{Cursor, Write};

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

    /// The array's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The first entry that is NaN or infinite, with its index (float
    /// arrays; `None` for the others).
    pub fn first_non_finite(&self) -> Option<(usize, f64)> {
        self.non_finite
    }

    /// The `.npy` encoding (format version 1.0).
    pub fn npy(&self) -> Vec<u8> {
        let mut out = Vec::new();
        self.write_npy(&mut out).expect("writing to memory");
        out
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
