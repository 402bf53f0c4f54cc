//! # irlf-cli
//!
//! The `irlf` command: MCE IRL and IRLF on models and data written with
//! NumPy and SciPy (formats in `docs/file-formats.md`), at the top of the
//! crate stack. The library part holds the file formats so they can be
//! tested (and fuzzed) in-process:
//!
//! - [`bundle::bundle_from_bytes`] / [`bundle::read_bundle`]: an `.npz` MDP
//!   bundle (CSR transition with rows `s*A + a`, dense or CSR features),
//!   validated down to each transition row;
//! - [`bundle::read_weights`], [`bundle::read_start`], [`bundle::read_demos`];
//! - [`npz`]: `.npy`/`.npz` reading with dtype, shape and size checks, and
//!   atomic `.npz` writing.
//!
//! Every malformed input is a [`CliError`] naming the file and what is wrong
//! (exit code 2); never a panic.
//!
//! ## Example
//! ```
//! use irlf_cli::{bundle, npz};
//! let mdp = domains_factory::build(Default::default())?;
//! let bytes = npz::npz_bytes(&bundle::bundle_arrays(&mdp));
//! let back = bundle::bundle_from_bytes(bytes, std::path::Path::new("factory.npz"), &npz::Limits::default())?;
//! assert_eq!(back, mdp);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod bundle;
mod error;
pub mod npz;

pub use error::{CliError, Result};
