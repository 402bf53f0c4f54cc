//! # irlf-py
//!
//! The native part of the Python package `irlf` (`import irlf`), at the top
//! of the crate stack beside `irlf-cli`. It holds no algorithm code: it
//! converts NumPy arrays to the Rust crates' types and back, checks
//! arguments, releases the GIL while Rust computes and turns every Rust error
//! into a Python exception (`irlf.Error`, a `ValueError`, and its
//! subclasses). The Pythonic API (`irlf.Model`, `irlf.MaxEntIRL`,
//! `irlf.IRLF`, SciPy input, dtype conversion) is the pure-Python layer in
//! `python/irlf/__init__.py`, over this module (`irlf._irlf`).
//!
//! Main types: [`PyModel`] (`_irlf.Model`, a CSR or factored transition
//! with its features), [`PyPolicy`] (`_irlf.Policy`, whose `probs` and
//! `values` are NumPy arrays over the policy's own memory, read-only, never
//! copied), [`PyDemos`] (`_irlf.Demonstrations`), `fit` (MCE IRL and IRLF)
//! and [`PySocialNav`] (`_irlf.SocialNav`, the social-navigation domain).
//!
//! Modules: `errors` (the exceptions and which Rust error becomes which),
//! `convert` (NumPy arrays in: contiguous views, checked indices, copies
//! reserved fallibly), `model`, `policy`, `demos`, `fit` (the observer and
//! the learners) and `irlf-domains` (bundles and the built-in domains); this
//! file holds only the `#[pymodule]`.
//!
//! ## Example (Python)
//! ```text
//! import irlf, numpy as np, scipy.sparse as sp
//! model = irlf.Model(P, F, n_actions=A)        # P: CSR (S*A, S); F: (S, K)
//! pol = model.plan(w, horizon=15)
//! mu = model.feature_expectations(pol, start)
//! fit = irlf.MaxEntIRL(horizon=15).fit(model, irlf.Demonstrations(mu, start))
//! ```

mod convert;
mod demos;
mod domains;
mod errors;
mod fit;
mod model;
mod policy;

use pyo3::prelude::*;

pub use demos::PyDemos;
pub use domains::PySocialNav;
use domains::{builtin, read_bundle, socialnav};
use errors::{ConfigError, Error, ModelError};
pub use model::PyModel;
pub use policy::PyPolicy;

/// The module `irlf._irlf`.
#[pymodule]
fn _irlf(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyModel>()?;
    m.add_class::<PyPolicy>()?;
    m.add_class::<PyDemos>()?;
    m.add_function(wrap_pyfunction!(fit::fit, m)?)?;
    m.add_function(wrap_pyfunction!(builtin, m)?)?;
    m.add_function(wrap_pyfunction!(read_bundle, m)?)?;
    m.add_class::<PySocialNav>()?;
    m.add_function(wrap_pyfunction!(socialnav, m)?)?;
    // The learners' defaults, read by the Python layer: the paper's
    // simulated-domain step and fixed lambda.
    m.add(
        "DEFAULT_LEARNING_RATE",
        irlf_experiment::Protocol::AUTHORS_LEARNING_RATE,
    )?;
    m.add(
        "DEFAULT_LAMBDA",
        irlf_experiment::Protocol::AUTHORS_LAMBDA_FIXED,
    )?;
    let py = m.py();
    m.add("Error", py.get_type::<Error>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    Ok(())
}
