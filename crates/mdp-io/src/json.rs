//! JSON lists read into vectors that grow fallibly, and fallible copies.
//!
//! `serde_json` grows a `Vec` one element at a time with infallible
//! reservations, so a long list under a tight address space aborts the
//! process. [`TryVec`] deserializes a JSON list the same way but reserves
//! each growth with `try_reserve`, and a failed reservation is a
//! deserialization error ("cannot allocate ... values").

use std::fmt;
use std::marker::PhantomData;

use serde::de::{Deserialize, Deserializer, Error, SeqAccess, Visitor};

/// A vector deserialized from a JSON list, grown fallibly.
#[derive(Debug, Clone, PartialEq)]
pub struct TryVec<T>(pub Vec<T>);

struct SeqVisitor<T>(PhantomData<T>);

impl<'de, T: Deserialize<'de>> Visitor<'de> for SeqVisitor<T> {
    type Value = TryVec<T>;

    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a list")
    }

    fn visit_seq<S: SeqAccess<'de>>(self, mut seq: S) -> Result<TryVec<T>, S::Error> {
        let mut v: Vec<T> = Vec::new();
        while let Some(x) = seq.next_element()? {
            // `try_reserve` grows amortised (doubling), as `push` would.
            v.try_reserve(1).map_err(|_| {
                S::Error::custom(format!(
                    "cannot allocate room for more than {} values",
                    v.len()
                ))
            })?;
            v.push(x);
        }
        Ok(TryVec(v))
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for TryVec<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        d.deserialize_seq(SeqVisitor(PhantomData))
    }
}

/// Maps `src` into a vector reserved fallibly, once, for exactly its
/// length; `None` if it cannot be.
pub(crate) fn try_map<T, U>(src: &[T], f: impl FnMut(&T) -> U) -> Option<Vec<U>> {
    let mut v = Vec::new();
    v.try_reserve_exact(src.len()).ok()?;
    v.extend(src.iter().map(f));
    Some(v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_read_as_serde_json_reads_them() {
        let text = "[1, 2.5, -3e2, 0]";
        let a: TryVec<f64> = serde_json::from_str(text).unwrap();
        let b: Vec<f64> = serde_json::from_str(text).unwrap();
        assert_eq!(a.0, b);
        let e: TryVec<f64> = serde_json::from_str("[]").unwrap();
        assert!(e.0.is_empty());
    }

    #[test]
    fn what_is_not_a_list_of_the_type_is_refused() {
        for bad in ["{\"a\": 1}", "[1, \"x\"]", "[1, 2", "3"] {
            assert!(
                serde_json::from_str::<TryVec<f64>>(bad).is_err(),
                "{bad} accepted"
            );
        }
        assert!(serde_json::from_str::<TryVec<u64>>("[1, -1]").is_err());
    }

    #[test]
    fn maps_are_the_map() {
        assert_eq!(try_map(&[1u32, 2, 3], |&x| 2 * x), Some(vec![2, 4, 6]));
        assert_eq!(try_map(&[] as &[u8], |&x| x), Some(vec![]));
    }
}
