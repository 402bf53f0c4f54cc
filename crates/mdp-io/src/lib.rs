//! # mdp-io
//!
//! The file formats of irlf-rs, shared by the `irlf` command and the Python
//! package: MDP bundles (`.npz`: a CSR transition with rows `s*A + a`,
//! dense or CSR features), weights and start distributions (`.npy` or
//! JSON), demonstrations (`.npz` or JSON Lines), each read into the
//! `mdp-core` types it describes and validated down to each transition
//! row. The formats are specified in `docs/file-formats.md`.
//!
//! Reading costs memory in proportion to the model an input validly
//! describes:
//!
//! - every `.npy` header is read on its own first ([`npy::read_header`]),
//!   its length refused above [`npy::MAX_HEADER_BYTES`] before it is read;
//! - a format checks every header's dtype and shape against the others
//!   (`transition_indptr` of `S*A + 1`, `transition_indices` and
//!   `transition_data` of one length, the features' rows) and the arrays'
//!   declared total against [`Limits`] before it decodes a value;
//! - each array is then decoded into a vector reserved once, fallibly, for
//!   exactly its declared size, converted straight to its target type (an
//!   `int32` index array becomes `u32` without an `i64` copy), and an entry
//!   that inflates beyond the declared bytes is refused at that point;
//! - JSON lists (weights, start states, JSON Lines demonstrations) grow
//!   fallibly, so a list the machine cannot hold is an [`InputError`],
//!   never an abort.
//!
//! Main items: [`bundle::read_bundle`] / [`bundle::bundle_from_bytes`],
//! [`bundle::read_weights`], [`bundle::read_start`], [`bundle::read_demos`],
//! [`npz::Npz`] and [`npz::Npy`] for other arrays, [`write::Out`] and
//! [`write::write_npz`] for writing as `numpy.savez` does, and
//! [`InputError`], the one error: the file and what is wrong, and where.
//!
//! ## Example
//! ```
//! use mdp_io::{bundle, write, Limits};
//! let mdp = mdp_core::Mdp::new(
//!     mdp_core::Transition::from_csr(1, 1, vec![0, 1], vec![0], vec![1.0])?,
//!     mdp_core::Features::dense(mdp_core::Support::State, 1, 1, vec![1.0])?,
//! )?;
//! let bytes = write::npz_bytes(&bundle::bundle_arrays(&mdp));
//! let path = std::path::Path::new("one-state.npz");
//! let back = bundle::bundle_from_bytes(bytes, path, &Limits::default())?;
//! assert_eq!(back, mdp);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod bundle;
mod error;
mod json;
mod limits;
pub mod npy;
pub mod npz;
pub mod write;

pub use error::{BadLimit, InputError, Result};
pub use limits::{read_file, read_text, Limits};

/// The crate's README, its example compiled and run as a doctest.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
