//! The `.npy` format: a header parsed on its own, before any data, and
//! values decoded against the size the header declares.
//!
//! A `.npy` file is a magic string, a version, a header length (2 bytes in
//! version 1, 4 in versions 2 and 3), a Python dict literal
//! (`{'descr': '<f8', 'fortran_order': False, 'shape': (3, 4), }`) and the
//! values in C or Fortran order. The header length is refused above
//! [`MAX_HEADER_BYTES`] before the header is read, so a corrupted length
//! can never make the reader allocate; the values are decoded straight into
//! their target type through a small buffer, into a vector reserved
//! fallibly, and the source must end exactly where the declared array does.

use std::io::Read;

/// The longest header dictionary accepted, in bytes (NumPy writes about a
/// hundred, pads to 64-byte alignment and itself refuses more than 10,000
/// without being told otherwise).
pub const MAX_HEADER_BYTES: u64 = 64 << 10;

/// The element kinds the formats use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// IEEE float (`f`), 8 bytes only.
    Float,
    /// Signed integer (`i`), 1, 2, 4 or 8 bytes.
    Int,
    /// Unsigned integer (`u`), 1, 2, 4 or 8 bytes.
    Uint,
}

/// A plain (non-structured) dtype.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dtype {
    /// What the bytes are.
    pub kind: Kind,
    /// Bytes per value.
    pub size: u8,
    /// Byte order.
    pub big_endian: bool,
}

impl Dtype {
    /// Parses a NumPy type string such as `<f8`, `|u1` or `>i4` (`=`, the
    /// writer's native order, is read as little-endian).
    fn parse(s: &str) -> Option<Dtype> {
        let b = s.as_bytes();
        if b.len() < 3 {
            return None;
        }
        let big_endian = match b[0] {
            b'<' | b'|' | b'=' => false,
            b'>' => true,
            _ => return None,
        };
        let kind = match b[1] {
            b'f' => Kind::Float,
            b'i' => Kind::Int,
            b'u' => Kind::Uint,
            _ => return None,
        };
        let size: u8 = s[2..].parse().ok()?;
        let ok = match kind {
            Kind::Float => size == 8,
            Kind::Int | Kind::Uint => matches!(size, 1 | 2 | 4 | 8),
        };
        ok.then_some(Dtype {
            kind,
            size,
            big_endian,
        })
    }
}

/// A parsed `.npy` header.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Header {
    /// The type string as written (`<f8`).
    pub descr: String,
    /// The dtype, if it is one the formats read (float64 or an integer).
    pub dtype: Option<Dtype>,
    /// Whether the values are in Fortran order.
    pub fortran_order: bool,
    /// The shape (`[]` for a scalar).
    pub shape: Vec<u64>,
    /// Bytes before the values: magic, version, length and dictionary.
    pub prefix_bytes: u64,
}

impl Header {
    /// The number of values, or `None` if it overflows `u64`.
    pub fn len(&self) -> Option<u64> {
        self.shape.iter().try_fold(1u64, |a, &d| a.checked_mul(d))
    }

    /// Whether the array holds no values.
    pub fn is_empty(&self) -> bool {
        self.len() == Some(0)
    }

    /// The bytes of the values, or `None` if the dtype is not read or the
    /// size overflows `u64`.
    pub fn data_bytes(&self) -> Option<u64> {
        self.len()?.checked_mul(u64::from(self.dtype?.size))
    }

    /// The shape as NumPy prints it: `()`, `(3,)`, `(2, 4)`.
    pub fn shape_string(&self) -> String {
        shape_string(&self.shape)
    }
}

/// A shape as NumPy prints it.
pub fn shape_string<T: std::fmt::Display>(shape: &[T]) -> String {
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

/// Reads and parses the header at the start of `r`, leaving `r` at the
/// first value. Reads at most `12 + MAX_HEADER_BYTES` bytes.
///
/// # Errors
/// A message saying what is wrong: not a `.npy` file, an unknown version,
/// a header length over [`MAX_HEADER_BYTES`], a truncated header, or a
/// dictionary that is not `{'descr': str, 'fortran_order': bool, 'shape':
/// tuple of ints}`.
pub fn read_header<R: Read>(r: &mut R) -> Result<Header, String> {
    let mut start = [0u8; 8];
    read_full(r, &mut start).map_err(|e| format!("no .npy header ({e})"))?;
    if &start[..6] != b"\x93NUMPY" {
        return Err("not a .npy array (no \\x93NUMPY magic string)".into());
    }
    let (major, minor) = (start[6], start[7]);
    let (len, width) = match major {
        1 => {
            let mut b = [0u8; 2];
            read_full(r, &mut b).map_err(|e| format!("truncated .npy header ({e})"))?;
            (u64::from(u16::from_le_bytes(b)), 2)
        }
        2 | 3 => {
            let mut b = [0u8; 4];
            read_full(r, &mut b).map_err(|e| format!("truncated .npy header ({e})"))?;
            (u64::from(u32::from_le_bytes(b)), 4)
        }
        _ => {
            return Err(format!(
                ".npy format version {major}.{minor} is not one of 1.0, 2.0, 3.0"
            ))
        }
    };
    if len > MAX_HEADER_BYTES {
        return Err(format!(
            "the .npy header declares {len} bytes; headers over {MAX_HEADER_BYTES} bytes are refused"
        ));
    }
    let mut text = vec![0u8; len as usize];
    read_full(r, &mut text).map_err(|e| {
        format!("the .npy header declares {len} bytes but the entry ends before them ({e})")
    })?;
    let text = std::str::from_utf8(&text)
        .map_err(|_| "the .npy header is not text (UTF-8)".to_string())?;
    let mut h = parse_dict(text)?;
    h.prefix_bytes = 8 + width + len;
    Ok(h)
}

/// Fills `buf` from `r`; an early end is `UnexpectedEof`.
fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> std::io::Result<()> {
    r.read_exact(buf)
}

/// Reads into `buf` until it is full or `r` ends: the bytes read, and the
/// error that stopped it early, if one did.
fn fill<R: Read>(r: &mut R, buf: &mut [u8]) -> (usize, Option<std::io::Error>) {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => return (n, None),
            Ok(k) => n += k,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return (n, Some(e)),
        }
    }
    (n, None)
}

/// A token of the header's Python literal.
#[derive(Debug, PartialEq)]
enum Tok<'a> {
    Str(&'a str),
    Int(u64),
    Word(&'a str),
    Punct(char),
}

fn tokens(text: &str) -> Result<Vec<Tok<'_>>, String> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        match c {
            b' ' | b'\t' | b'\n' | b'\r' => i += 1,
            b'{' | b'}' | b'(' | b')' | b':' | b',' | b'[' | b']' => {
                out.push(Tok::Punct(c as char));
                i += 1;
            }
            b'\'' | b'"' => {
                let end = text[i + 1..]
                    .find(c as char)
                    .ok_or("an unterminated string in the .npy header")?;
                out.push(Tok::Str(&text[i + 1..i + 1 + end]));
                i += end + 2;
            }
            b'0'..=b'9' => {
                let end = b[i..]
                    .iter()
                    .position(|x| !x.is_ascii_digit())
                    .map_or(b.len(), |p| i + p);
                let n = text[i..end].parse::<u64>().map_err(|_| {
                    format!(
                        "the .npy header's dimension {} does not fit in 64 bits",
                        &text[i..end]
                    )
                })?;
                out.push(Tok::Int(n));
                // NumPy on some platforms writes `3L`.
                i = if b.get(end) == Some(&b'L') {
                    end + 1
                } else {
                    end
                };
            }
            b'A'..=b'Z' | b'a'..=b'z' | b'_' => {
                let end = b[i..]
                    .iter()
                    .position(|x| !(x.is_ascii_alphanumeric() || *x == b'_'))
                    .map_or(b.len(), |p| i + p);
                out.push(Tok::Word(&text[i..end]));
                i = end;
            }
            b'-' => return Err("a negative dimension in the .npy header".into()),
            _ => {
                return Err(format!(
                    "unexpected character {:?} in the .npy header",
                    c as char
                ))
            }
        }
    }
    Ok(out)
}

/// Parses `{'descr': ..., 'fortran_order': ..., 'shape': (...), }`.
fn parse_dict(text: &str) -> Result<Header, String> {
    let bad = |m: &str| format!("the .npy header {m}: {:?}", short(text));
    let t = tokens(text)?;
    let mut i = 0;
    let punct = |t: &[Tok], i: usize, c: char| matches!(t.get(i), Some(Tok::Punct(p)) if *p == c);
    if !punct(&t, 0, '{') {
        return Err(bad("is not a dict"));
    }
    i += 1;
    let (mut descr, mut fortran, mut shape) = (None, None, None);
    let mut structured = false;
    while !punct(&t, i, '}') {
        let Some(Tok::Str(key)) = t.get(i) else {
            return Err(bad("has a key that is not a string"));
        };
        if !punct(&t, i + 1, ':') {
            return Err(bad("has a key without a value"));
        }
        i += 2;
        match *key {
            "descr" => match t.get(i) {
                Some(Tok::Str(s)) => {
                    descr = Some(s.to_string());
                    i += 1;
                }
                Some(Tok::Punct('[')) => {
                    // A structured dtype (a list of fields): skip it.
                    structured = true;
                    let mut depth = 0usize;
                    loop {
                        match t.get(i) {
                            Some(Tok::Punct('[' | '(')) => depth += 1,
                            Some(Tok::Punct(']' | ')')) => depth = depth.saturating_sub(1),
                            None => return Err(bad("ends inside its dtype")),
                            _ => {}
                        }
                        i += 1;
                        if depth == 0 {
                            break;
                        }
                    }
                }
                _ => return Err(bad("has a `descr` that is not a type string")),
            },
            "fortran_order" => match t.get(i) {
                Some(Tok::Word("True")) => {
                    fortran = Some(true);
                    i += 1;
                }
                Some(Tok::Word("False")) => {
                    fortran = Some(false);
                    i += 1;
                }
                _ => return Err(bad("has a `fortran_order` that is not True or False")),
            },
            "shape" => {
                if !punct(&t, i, '(') {
                    return Err(bad("has a `shape` that is not a tuple"));
                }
                i += 1;
                let mut dims = Vec::new();
                loop {
                    match t.get(i) {
                        Some(Tok::Punct(')')) => {
                            i += 1;
                            break;
                        }
                        Some(Tok::Int(n)) => {
                            dims.push(*n);
                            i += 1;
                            if punct(&t, i, ',') {
                                i += 1;
                            } else if !punct(&t, i, ')') {
                                return Err(bad("has a malformed `shape`"));
                            }
                        }
                        _ => return Err(bad("has a `shape` that is not a tuple of integers")),
                    }
                }
                shape = Some(dims);
            }
            other => return Err(bad(&format!("has an unknown key {other:?}"))),
        }
        if punct(&t, i, ',') {
            i += 1;
        } else if !punct(&t, i, '}') {
            return Err(bad("is not a dict"));
        }
    }
    if i + 1 != t.len() {
        return Err(bad("has text after its dict"));
    }
    let (Some(fortran_order), Some(shape)) = (fortran, shape) else {
        return Err(bad("lacks `fortran_order` or `shape`"));
    };
    let descr = match (descr, structured) {
        (Some(d), _) => d,
        (None, true) => "a structured dtype".to_string(),
        (None, false) => return Err(bad("lacks `descr`")),
    };
    Ok(Header {
        dtype: Dtype::parse(&descr),
        descr,
        fortran_order,
        shape,
        prefix_bytes: 0,
    })
}

/// The first 80 characters of `s`, for a message.
fn short(s: &str) -> String {
    let t: String = s.chars().take(80).collect();
    if t.len() < s.len() {
        format!("{t}...")
    } else {
        t
    }
}

/// One raw value as read from the file.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Raw {
    /// A float64.
    F64(f64),
    /// An integer of any width and sign that fits in `i64`.
    I64(i64),
    /// A uint64 above `i64::MAX`.
    Big(u64),
}

fn raw(d: Dtype, b: &[u8]) -> Raw {
    macro_rules! from {
        ($t:ty, $n:literal) => {{
            let mut a = [0u8; $n];
            a.copy_from_slice(b);
            if d.big_endian {
                <$t>::from_be_bytes(a)
            } else {
                <$t>::from_le_bytes(a)
            }
        }};
    }
    match (d.kind, d.size) {
        (Kind::Float, _) => Raw::F64(from!(f64, 8)),
        (Kind::Int, 1) => Raw::I64(i64::from(from!(i8, 1))),
        (Kind::Int, 2) => Raw::I64(i64::from(from!(i16, 2))),
        (Kind::Int, 4) => Raw::I64(i64::from(from!(i32, 4))),
        (Kind::Int, _) => Raw::I64(from!(i64, 8)),
        (Kind::Uint, 1) => Raw::I64(i64::from(from!(u8, 1))),
        (Kind::Uint, 2) => Raw::I64(i64::from(from!(u16, 2))),
        (Kind::Uint, 4) => Raw::I64(i64::from(from!(u32, 4))),
        (Kind::Uint, _) => {
            let x = from!(u64, 8);
            i64::try_from(x).map_or(Raw::Big(x), Raw::I64)
        }
    }
}

/// Why decoding stopped.
#[derive(Debug)]
pub enum DecodeError {
    /// The vector for the values could not be reserved.
    Alloc {
        /// Bytes asked for.
        bytes: u64,
    },
    /// The source ended before the declared values.
    Truncated {
        /// Values read.
        read: u64,
        /// The error reading, or `None` for a clean early end.
        io: Option<std::io::Error>,
    },
    /// The source holds bytes after the declared values (a zip entry
    /// inflating beyond them).
    Trailing,
    /// Reading past the values failed (in a zip entry: its CRC-32).
    End(std::io::Error),
    /// `convert` refused the value at this index.
    Value {
        /// The index in C order.
        index: u64,
        /// Why.
        message: String,
    },
}

/// Decodes the values `h` declares from `r` (positioned after the header),
/// each through `convert`, into a vector reserved once and fallibly; then
/// checks that `r` ends there (reading to its end, which in a zip entry
/// also checks the CRC-32).
///
/// # Errors
/// [`DecodeError`]: the reservation failed, the source is too short or too
/// long, or `convert` refused a value.
///
/// # Panics
/// If `h.dtype` is `None` or its size overflows `usize` (the caller checks
/// both first).
pub fn decode<R: Read, T>(
    r: &mut R,
    h: &Header,
    mut convert: impl FnMut(Raw) -> Result<T, String>,
) -> Result<Vec<T>, DecodeError> {
    let d = h.dtype.expect("a dtype the caller checked");
    let n = h.len().expect("a size the caller checked");
    let bytes = n.saturating_mul(std::mem::size_of::<T>() as u64);
    let mut out: Vec<T> = Vec::new();
    out.try_reserve_exact(usize::try_from(n).map_err(|_| DecodeError::Alloc { bytes })?)
        .map_err(|_| DecodeError::Alloc { bytes })?;
    let w = usize::from(d.size);
    let mut buf = vec![0u8; (64 << 10) / w * w];
    let mut left = n * w as u64;
    let mut index = 0u64;
    while left > 0 {
        let want = buf.len().min(usize::try_from(left).unwrap_or(usize::MAX));
        let chunk = &mut buf[..want];
        let (filled, err) = fill(r, chunk);
        if filled < want {
            return Err(DecodeError::Truncated {
                read: index + (filled / w) as u64,
                io: err,
            });
        }
        for v in chunk.chunks_exact(w) {
            let x = convert(raw(d, v)).map_err(|message| DecodeError::Value { index, message })?;
            out.push(x);
            index += 1;
        }
        left -= want as u64;
    }
    let mut one = [0u8; 1];
    loop {
        match r.read(&mut one) {
            Ok(0) => break,
            Ok(_) => return Err(DecodeError::Trailing),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(DecodeError::End(e)),
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn npy(version: u8, dict: &str, data: &[u8]) -> Vec<u8> {
        let mut v = b"\x93NUMPY".to_vec();
        v.extend_from_slice(&[version, 0]);
        if version == 1 {
            v.extend_from_slice(&(dict.len() as u16).to_le_bytes());
        } else {
            v.extend_from_slice(&(dict.len() as u32).to_le_bytes());
        }
        v.extend_from_slice(dict.as_bytes());
        v.extend_from_slice(data);
        v
    }

    #[test]
    fn headers_numpy_writes_parse() {
        let h = read_header(
            &mut &npy(
                1,
                "{'descr': '<f8', 'fortran_order': False, 'shape': (3, 4), }       \n",
                &[],
            )[..],
        )
        .unwrap();
        assert_eq!(h.shape, [3, 4]);
        assert_eq!(h.data_bytes(), Some(96));
        assert!(!h.fortran_order);
        let h = read_header(
            &mut &npy(
                2,
                "{'descr': '>i4', 'fortran_order': True, 'shape': (), }",
                &[],
            )[..],
        )
        .unwrap();
        assert_eq!(h.shape, Vec::<u64>::new());
        assert_eq!(h.len(), Some(1));
        assert_eq!(
            h.dtype,
            Some(Dtype {
                kind: Kind::Int,
                size: 4,
                big_endian: true
            })
        );
        let h = read_header(
            &mut &npy(
                1,
                "{'descr': [('a', '<f8')], 'fortran_order': False, 'shape': (5,), }",
                &[],
            )[..],
        )
        .unwrap();
        assert_eq!(h.dtype, None);
        let h = read_header(
            &mut &npy(
                1,
                "{'descr': '<c16', 'fortran_order': False, 'shape': (5L,), }",
                &[],
            )[..],
        )
        .unwrap();
        assert_eq!((h.dtype, h.shape.as_slice()), (None, &[5u64][..]));
    }

    #[test]
    fn bad_headers_are_messages_never_allocations() {
        // A version-2 header declaring 4 GiB is refused before any read.
        let mut v = b"\x93NUMPY\x02\x00".to_vec();
        v.extend_from_slice(&u32::MAX.to_le_bytes());
        let e = read_header(&mut &v[..]).unwrap_err();
        assert!(e.contains("declares 4294967295 bytes"), "{e}");
        // One byte over the limit is refused, the limit itself is read.
        let over = "x".repeat(MAX_HEADER_BYTES as usize + 1);
        let e = read_header(&mut &npy(2, &over, &[])[..]).unwrap_err();
        assert!(e.contains("headers over 65536 bytes are refused"), "{e}");
        let dict = "{'descr': '<f8', 'fortran_order': False, 'shape': (1,)}";
        let at = format!(
            "{dict}{}",
            " ".repeat(MAX_HEADER_BYTES as usize - dict.len())
        );
        assert_eq!(at.len() as u64, MAX_HEADER_BYTES);
        assert!(read_header(&mut &npy(2, &at, &[])[..]).is_ok());
        for (dict, why) in [
            ("{'descr': '<f8', 'shape': (1,)}", "lacks"),
            (
                "{'descr': '<f8', 'fortran_order': 0, 'shape': (1,)}",
                "True or False",
            ),
            (
                "{'descr': '<f8', 'fortran_order': False, 'shape': (-1,)}",
                "negative",
            ),
            (
                "{'descr': '<f8', 'fortran_order': False, 'shape': (99999999999999999999,)}",
                "64 bits",
            ),
            (
                "{'descr': '<f8', 'fortran_order': False, 'shape': (1,), 'x': 1}",
                "unknown key",
            ),
            (
                "{'descr': '<f8', 'fortran_order': False, 'shape': (1,)} {",
                "after",
            ),
            ("{'descr': '<f8}", "unterminated"),
            ("[1, 2]", "not a dict"),
        ] {
            let e = read_header(&mut &npy(1, dict, &[])[..]).unwrap_err();
            assert!(e.contains(why), "{dict}: {e}");
        }
        let e = read_header(&mut &b"\x93NUMPY\x01\x00\x40\x00{'de"[..]).unwrap_err();
        assert!(e.contains("ends before them"), "{e}");
        let e = read_header(&mut &b"PK\x03\x04"[..]).unwrap_err();
        assert!(e.contains("no .npy header"), "{e}");
        let e = read_header(&mut &b"\x93NUMPY\x09\x00\x00\x00"[..]).unwrap_err();
        assert!(e.contains("version 9.0"), "{e}");
    }

    #[test]
    fn values_decode_in_either_order_and_the_end_is_exact() {
        let dict = "{'descr': '>i2', 'fortran_order': False, 'shape': (3,), }";
        let file = npy(1, dict, &[0, 1, 255, 254, 0x7f, 0xff]);
        let mut r = &file[..];
        let h = read_header(&mut r).unwrap();
        let v = decode(&mut r, &h, |x| match x {
            Raw::I64(i) => Ok(i),
            _ => Err("not an int".into()),
        })
        .unwrap();
        assert_eq!(v, [1, -2, 32767]);
        // One byte short, one byte over.
        for (data, short) in [
            (&[0u8, 1, 0, 2, 0][..], true),
            (&[0, 1, 0, 2, 0, 3, 9][..], false),
        ] {
            let file = npy(1, dict, data);
            let mut r = &file[..];
            let h = read_header(&mut r).unwrap();
            let e = decode(&mut r, &h, |_| Ok(0)).unwrap_err();
            assert_eq!(
                matches!(e, DecodeError::Truncated { read: 2, io: None }),
                short,
                "{e:?}"
            );
            assert_eq!(matches!(e, DecodeError::Trailing), !short, "{e:?}");
        }
        // The refusing index is named; a uint64 above 2^63 stays exact.
        let dict = "{'descr': '<u8', 'fortran_order': False, 'shape': (2,), }";
        let mut data = 5u64.to_le_bytes().to_vec();
        data.extend_from_slice(&u64::MAX.to_le_bytes());
        let file = npy(1, dict, &data);
        let mut r = &file[..];
        let h = read_header(&mut r).unwrap();
        let e = decode(&mut r, &h, |x| match x {
            Raw::Big(b) => Err(format!("{b} too big")),
            _ => Ok(()),
        })
        .unwrap_err();
        assert!(
            matches!(&e, DecodeError::Value { index: 1, message } if message.starts_with("18446744073709551615")),
            "{e:?}"
        );
    }

    #[test]
    fn an_impossible_reservation_is_an_error() {
        let h = Header {
            descr: "<f8".into(),
            dtype: Dtype::parse("<f8"),
            fortran_order: false,
            shape: vec![1 << 61],
            prefix_bytes: 0,
        };
        let e = decode(&mut &[][..], &h, |_| Ok(0.0f64)).unwrap_err();
        assert!(matches!(e, DecodeError::Alloc { .. }), "{e:?}");
    }
}
