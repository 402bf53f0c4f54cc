//! [`Par`]: parallelism as an explicit argument.
//!
//! Every parallel kernel of irlf-rs splits its work into blocks whose
//! boundaries depend only on the problem size, never on the number of
//! threads, and combines partial results in a fixed order. Results are
//! therefore bit-identical for [`Par::Seq`] and for [`Par::Rayon`] with any
//! number of threads (`RAYON_NUM_THREADS`, or a pool installed by the caller).

/// How a kernel may use threads.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Par {
    /// On the calling thread.
    Seq,
    /// On the current rayon pool.
    #[default]
    Rayon,
}

impl Par {
    /// Calls `f(block_index, a_block, b_block)` for the blocks of two slices
    /// split into `a_block`- and `b_block`-sized pieces (the last may be
    /// shorter), in parallel if `self` is [`Par::Rayon`].
    ///
    /// # Panics
    /// If the two slices do not have the same number of blocks (a caller bug).
    #[track_caller]
    pub fn for_each_block2<A: Send, B: Send>(
        self,
        a: &mut [A],
        a_block: usize,
        b: &mut [B],
        b_block: usize,
        f: impl Fn(usize, &mut [A], &mut [B]) + Sync + Send,
    ) {
        assert_eq!(
            a.len().div_ceil(a_block),
            b.len().div_ceil(b_block),
            "slices split into different numbers of blocks"
        );
        match self {
            Par::Seq => a
                .chunks_mut(a_block)
                .zip(b.chunks_mut(b_block))
                .enumerate()
                .for_each(|(i, (x, y))| f(i, x, y)),
            Par::Rayon => {
                use rayon::prelude::*;
                a.par_chunks_mut(a_block)
                    .zip(b.par_chunks_mut(b_block))
                    .enumerate()
                    .for_each(|(i, (x, y))| f(i, x, y))
            }
        }
    }

    /// Calls `f(block_index, block)` for the `block`-sized pieces of `a`.
    pub fn for_each_block<A: Send>(
        self,
        a: &mut [A],
        block: usize,
        f: impl Fn(usize, &mut [A]) + Sync + Send,
    ) {
        match self {
            Par::Seq => a.chunks_mut(block).enumerate().for_each(|(i, x)| f(i, x)),
            Par::Rayon => {
                use rayon::prelude::*;
                a.par_chunks_mut(block)
                    .enumerate()
                    .for_each(|(i, x)| f(i, x))
            }
        }
    }
}
