//! [`Mdp`]: a transition model with its reward features, and its file format.
//!
//! A model file is an 8-byte magic `IRLFMDP\0`, a little-endian `u32` format
//! version, a little-endian `u64` payload length, a little-endian `u64`
//! FNV-1a checksum of the payload, then the payload: the [`Mdp`] encoded with
//! `postcard` (a compact serde format; `bincode` is deliberately not used, it
//! is unmaintained, RUSTSEC-2025-0141). A truncated or corrupted file is an
//! error, and a decoded model is validated exactly like a constructed one.
//! Reading and writing files needs the `serde` feature.

#[cfg(feature = "serde")]
use std::path::Path;

use crate::error::Result;
use crate::features::Features;
use crate::transition::Transition;
#[cfg(feature = "serde")]
use crate::{error::MdpError, hash::fnv1a_words};

#[cfg(feature = "serde")]
const MAGIC: &[u8; 8] = b"IRLFMDP\0";
/// Version of the model file format this build reads and writes.
pub const FORMAT_VERSION: u32 = 1;
#[cfg(feature = "serde")]
const HEADER: usize = 8 + 4 + 8 + 8;

/// An MDP/R with linear reward features: `<S, A, T, phi>`.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize))]
pub struct Mdp {
    transition: Transition,
    features: Features,
}

#[cfg(feature = "serde")]
#[derive(serde::Deserialize)]
struct RawMdp {
    transition: Transition,
    features: Features,
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for Mdp {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        let raw = <RawMdp as serde::Deserialize>::deserialize(d)?;
        Mdp::new(raw.transition, raw.features).map_err(serde::de::Error::custom)
    }
}

impl Mdp {
    /// Bundles a transition model with a feature map of matching rows.
    ///
    /// # Errors
    /// [`crate::MdpError::FeatureRows`].
    pub fn new(transition: Transition, features: Features) -> Result<Self> {
        features.check_model(transition.n_states(), transition.n_actions())?;
        Ok(Mdp {
            transition,
            features,
        })
    }

    /// The transition model.
    pub fn transition(&self) -> &Transition {
        &self.transition
    }

    /// The feature map.
    pub fn features(&self) -> &Features {
        &self.features
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.transition.n_states()
    }

    /// Number of actions.
    pub fn n_actions(&self) -> usize {
        self.transition.n_actions()
    }

    /// Splits into transition and features.
    pub fn into_parts(self) -> (Transition, Features) {
        (self.transition, self.features)
    }
}

/// The model file (needs the `serde` feature).
#[cfg(feature = "serde")]
impl Mdp {
    /// Encodes the model (header and postcard payload) to bytes.
    pub fn to_bytes(&self) -> Vec<u8> {
        let payload = postcard::to_allocvec(self).expect("serialising to memory cannot fail");
        let mut out = Vec::with_capacity(HEADER + payload.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&fnv1a_words(&payload).to_le_bytes());
        out.extend_from_slice(&payload);
        out
    }

    /// Decodes and validates a model from bytes; `origin` names the source in
    /// errors.
    ///
    /// # Errors
    /// [`MdpError::Decode`] for a bad magic, a truncated or corrupted payload,
    /// [`MdpError::FormatVersion`], or any validation error of the content.
    pub fn from_bytes(bytes: &[u8], origin: &Path) -> Result<Self> {
        let decode = |reason: String| MdpError::Decode {
            path: origin.to_path_buf(),
            reason,
        };
        if bytes.len() < HEADER {
            return Err(decode(format!(
                "{} bytes is shorter than the {HEADER}-byte header",
                bytes.len()
            )));
        }
        if &bytes[..8] != MAGIC {
            return Err(decode("bad magic bytes".to_string()));
        }
        let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
        if version != FORMAT_VERSION {
            return Err(MdpError::FormatVersion {
                path: origin.to_path_buf(),
                expected: FORMAT_VERSION,
                found: version,
            });
        }
        let len = u64::from_le_bytes(bytes[12..20].try_into().expect("8 bytes"));
        let sum = u64::from_le_bytes(bytes[20..28].try_into().expect("8 bytes"));
        let payload = &bytes[HEADER..];
        if payload.len() as u64 != len {
            return Err(decode(format!(
                "payload is {} bytes, header says {len}",
                payload.len()
            )));
        }
        if fnv1a_words(payload) != sum {
            return Err(decode("checksum mismatch".to_string()));
        }
        // Validation errors surface through serde as strings; decode again
        // by parts to return the typed error where possible.
        match postcard::from_bytes::<RawMdpUnchecked>(payload) {
            Ok(raw) => raw.validate(),
            Err(e) => Err(decode(e.to_string())),
        }
    }

    /// Writes the model to `path` atomically ([`crate::write_atomic`]).
    ///
    /// # Errors
    /// [`MdpError::Io`].
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let io = |source| MdpError::Io {
            path: path.to_path_buf(),
            source,
        };
        crate::buffers::write_atomic(path, &self.to_bytes()).map_err(io)
    }

    /// Reads and validates a model written by [`Mdp::save`].
    ///
    /// # Errors
    /// [`MdpError::Io`], or as [`Mdp::from_bytes`].
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| MdpError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Mdp::from_bytes(&bytes, path)
    }
}

/// The same layout as [`Mdp`] without validation inside serde, so that
/// validation returns typed errors.
#[cfg(feature = "serde")]
#[derive(serde::Deserialize)]
struct RawMdpUnchecked {
    transition: crate::transition::RawTransition,
    features: crate::features::RawFeatureParts,
}

#[cfg(feature = "serde")]
impl RawMdpUnchecked {
    fn validate(self) -> Result<Mdp> {
        let transition = self.transition.validate()?;
        let features = self.features.validate()?;
        Mdp::new(transition, features)
    }
}
