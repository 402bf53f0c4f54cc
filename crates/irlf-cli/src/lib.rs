//! # irlf-cli
//!
//! The `irlf` command: MCE IRL and IRLF on models and data written with
//! NumPy and SciPy (formats in `docs/file-formats.md`), at the top of the
//! crate stack. The file formats are `mdp-io`'s (re-exported here as
//! [`bundle`], [`npz`] and [`write`](mod@write)); the library part adds what the
//! command needs around them:
//!
//! - [`output`]: results are never non-finite, never replace an input
//!   (compared by device and inode) and are written all or none;
//! - [`CliError`]: every malformed input (an [`mdp_io::InputError`] among
//!   them) names the file and what is wrong, exit code 2; never a panic.
//!
//! ## Example
//! ```
//! use irlf_cli::{bundle, npz, write};
//! let mdp = mdp_core::SyntheticMdp::small(50, 3, 4, 7).build()?;
//! let bytes = write::npz_bytes(&bundle::bundle_arrays(&mdp));
//! let back = bundle::bundle_from_bytes(bytes, std::path::Path::new("factory.npz"), &npz::Limits::default())?;
//! assert_eq!(back, mdp);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod error;
pub mod output;

pub use error::{CliError, Result};
pub use mdp_io::{bundle, write};

/// `mdp-io`'s readers with the limits they read against.
pub mod npz {
    pub use mdp_io::npz::{Array, Npy, Npz};
    pub use mdp_io::Limits;
}
