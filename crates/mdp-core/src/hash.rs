//! Stable 64-bit hashes for cache keys and file checksums: the same bytes
//! give the same value on every machine and in every release, which
//! `std`'s `DefaultHasher` does not promise.

const OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const PRIME: u64 = 0x0000_0100_0000_01b3;

/// 64-bit FNV-1a over bytes, the standard definition (a cache key from a
/// short text).
pub fn fnv1a(bytes: &[u8]) -> u64 {
    bytes
        .iter()
        .fold(OFFSET, |h, &b| (h ^ u64::from(b)).wrapping_mul(PRIME))
}

/// FNV-1a's step over little-endian 8-byte words, the tail bytewise: eight
/// times fewer multiplies than [`fnv1a`] for a checksum of megabytes, and
/// a different value from it (it is not the standard hash).
pub fn fnv1a_words(bytes: &[u8]) -> u64 {
    let mut h = OFFSET;
    let mut chunks = bytes.chunks_exact(8);
    for c in &mut chunks {
        h ^= u64::from_le_bytes(c.try_into().expect("8 bytes"));
        h = h.wrapping_mul(PRIME);
    }
    for &b in chunks.remainder() {
        h ^= u64::from(b);
        h = h.wrapping_mul(PRIME);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a_has_the_published_test_values() {
        // From the FNV reference's test suite (64-bit FNV-1a).
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
        assert_eq!(fnv1a(b"foobar"), 0x8594_4171_f739_67e8);
    }

    #[test]
    fn the_word_hash_is_the_byte_hash_below_one_word() {
        for text in [&b""[..], b"a", b"foobar", b"1234567"] {
            assert_eq!(fnv1a_words(text), fnv1a(text));
        }
        assert_ne!(fnv1a_words(b"12345678"), fnv1a(b"12345678"));
        // One word: one step on the whole word.
        let w = u64::from_le_bytes(*b"12345678");
        assert_eq!(fnv1a_words(b"12345678"), (OFFSET ^ w).wrapping_mul(PRIME));
    }
}
