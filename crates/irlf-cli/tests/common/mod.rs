//! Helpers shared by the command's test files.

/// Overwrites every occurrence of `from` in `b` with `to`, as 8-byte and as
/// 4-byte little-endian integers (an entry's size fields: zip64 and classic).
pub fn patch_size(b: &mut [u8], from: u64, to: u64) -> usize {
    let mut n = 0;
    let pairs: [(Vec<u8>, Vec<u8>); 2] = [
        (from.to_le_bytes().to_vec(), to.to_le_bytes().to_vec()),
        (
            (from as u32).to_le_bytes().to_vec(),
            (to as u32).to_le_bytes().to_vec(),
        ),
    ];
    for (f, t) in pairs {
        let w = f.len();
        for i in 0..b.len().saturating_sub(w) {
            if b[i..i + w] == f[..] {
                b[i..i + w].copy_from_slice(&t);
                n += 1;
            }
        }
    }
    n
}
