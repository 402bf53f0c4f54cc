//! The exceptions of `irlf._irlf` and the mapping of each Rust error to one.

use irl_maxent::IrlError;

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use soft_planner::PlannerError;

create_exception!(
    _irlf,
    Error,
    PyValueError,
    "Base class of every irlf error (a ValueError)."
);
create_exception!(
    _irlf,
    ModelError,
    Error,
    "A model, feature map, policy or data set that is malformed or does not fit the others."
);
create_exception!(
    _irlf,
    ConfigError,
    Error,
    "A learner or planner setting out of its range."
);

pub(crate) fn model_error(e: impl std::fmt::Display) -> PyErr {
    ModelError::new_err(e.to_string())
}

pub(crate) fn irl_error(e: IrlError) -> PyErr {
    match &e {
        IrlError::InvalidConfig { .. }
        | IrlError::Planner(
            PlannerError::InvalidHorizon { .. }
            | PlannerError::InvalidDiscount { .. }
            | PlannerError::InvalidSweeps { .. },
        ) => ConfigError::new_err(e.to_string()),
        _ => ModelError::new_err(e.to_string()),
    }
}

pub(crate) fn planner_error(e: PlannerError) -> PyErr {
    irl_error(IrlError::Planner(e))
}
