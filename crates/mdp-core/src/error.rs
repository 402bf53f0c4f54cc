//! The error type of `mdp-core`: every way a model, a feature map, a start
//! distribution or a dataset can be malformed, each naming what and where.

use std::path::PathBuf;

/// Which factor of a [`FactoredTransition`](crate::FactoredTransition) an
/// error is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Factor {
    /// The action-dependent factor `P_C(c' | c, a)` (the robot).
    Controlled,
    /// The action-independent factor `P_P(p' | p)` (the person).
    Passive,
}

impl std::fmt::Display for Factor {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Factor::Controlled => "controlled factor P_C(c' | c, a)",
            Factor::Passive => "passive factor P_P(p' | p)",
        })
    }
}

/// Result alias for this crate.
pub type Result<T, E = MdpError> = std::result::Result<T, E>;

/// What is wrong with a model or with data checked against it.
///
/// Each variant carries the numbers needed to find the fault: the state and
/// action of a transition row, the position of a bad entry, the expected and
/// found sizes.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MdpError {
    /// A model must have at least one state and one action.
    #[error("empty model: {n_states} states and {n_actions} actions (both must be at least 1)")]
    EmptyModel {
        /// Number of states given.
        n_states: usize,
        /// Number of actions given.
        n_actions: usize,
    },
    /// The model is larger than `u32` column indices can address.
    #[error("{n_states} states exceed the u32 index limit of {limit}")]
    TooManyStates {
        /// Number of states given.
        n_states: usize,
        /// Largest supported number of states.
        limit: usize,
    },
    /// The model stores more entries than 32-bit row pointers can address.
    #[error("{nnz} stored transition entries exceed the u32 row-pointer limit of {limit}")]
    TooManyEntries {
        /// Stored entries.
        nnz: usize,
        /// The largest number allowed.
        limit: usize,
    },
    /// The CSR row pointer has the wrong length.
    #[error("indptr has length {found}, expected S*A + 1 = {expected}")]
    IndptrLength {
        /// `n_rows + 1`.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// The CSR row pointer does not start at zero.
    #[error("indptr[0] is {found}, expected 0")]
    IndptrStart {
        /// The first entry.
        found: usize,
    },
    /// The CSR row pointer decreases somewhere.
    #[error(
        "indptr is not monotone at row {row}: indptr[{row}] = {start} > indptr[{row}+1] = {end}"
    )]
    IndptrNotMonotone {
        /// The row whose end lies before its start.
        row: usize,
        /// `indptr[row]`.
        start: usize,
        /// `indptr[row + 1]`.
        end: usize,
    },
    /// The last row pointer is not the number of stored entries.
    #[error("indptr ends at {last} but there are {nnz} stored entries (indices and values)")]
    IndptrEnd {
        /// `indptr[n_rows]`.
        last: usize,
        /// Length of `indices` (and `values`).
        nnz: usize,
    },
    /// `indices` and `values` differ in length.
    #[error("indices has {indices} entries but values has {values}")]
    IndicesValuesLength {
        /// Length of `indices`.
        indices: usize,
        /// Length of `values`.
        values: usize,
    },
    /// A successor index is not a state.
    #[error("transition row (state {state}, action {action}) names successor {successor}, but there are only {n_states} states")]
    SuccessorOutOfRange {
        /// State of the row.
        state: usize,
        /// Action of the row.
        action: usize,
        /// The offending successor.
        successor: u64,
        /// Number of states.
        n_states: usize,
    },
    /// Successors within a row must be strictly increasing (sorted, no repeats).
    #[error("transition row (state {state}, action {action}) has unsorted or repeated successors at entry {position}: {previous} then {next} (sort each row and merge repeats, or use TransitionBuilder)")]
    SuccessorsNotSorted {
        /// State of the row.
        state: usize,
        /// Action of the row.
        action: usize,
        /// Position within the row.
        position: usize,
        /// Successor before.
        previous: u32,
        /// Successor at `position`.
        next: u32,
    },
    /// A transition probability is negative, NaN or infinite.
    #[error("transition P(s'={successor} | s={state}, a={action}) = {value} is not a finite non-negative probability")]
    BadProbability {
        /// State of the row.
        state: usize,
        /// Action of the row.
        action: usize,
        /// Successor.
        successor: usize,
        /// The bad value.
        value: f64,
    },
    /// A transition row does not sum to one.
    #[error("transition row (state {state}, action {action}) sums to {sum}, not 1 (tolerance {tolerance:e}); {hint}", hint = row_sum_hint(*sum))]
    RowNotStochastic {
        /// State of the row.
        state: usize,
        /// Action of the row.
        action: usize,
        /// The row sum.
        sum: f64,
        /// Allowed deviation from one.
        tolerance: f64,
    },
    /// A state index given to the builder, a dataset or a start list is out of range.
    #[error("{context}: state {state} out of range (there are {n_states} states)")]
    StateOutOfRange {
        /// Where the index appeared.
        context: String,
        /// The index.
        state: u64,
        /// Number of states.
        n_states: usize,
    },
    /// A state of the full model that a restricted model does not hold
    /// (it is not reachable from the restriction's seeds).
    #[error("{context}: state {state} is not among the states the restricted model keeps (those reachable from its seeds); widen the seeds")]
    NotInRestriction {
        /// Where the index appeared.
        context: String,
        /// The state, in the full model's numbering.
        state: u64,
    },
    /// A transition whose storage has no exact f64 CSR form (a compact
    /// model's f32 rows).
    #[error("a {kind} transition has no exact f64 CSR form; keep the f64 model it was made from")]
    NoExactCsr {
        /// The storage.
        kind: &'static str,
    },
    /// An action index is out of range.
    #[error("{context}: action {action} out of range (there are {n_actions} actions)")]
    ActionOutOfRange {
        /// Where the index appeared.
        context: String,
        /// The index.
        action: u64,
        /// Number of actions.
        n_actions: usize,
    },
    /// A demonstration takes a transition the model gives probability zero.
    #[error("trajectory {trajectory}, step {step}: state {state} under action {action} cannot reach the next state {successor} (probability 0 in the model); check the trajectory's indices against the model, or build the demonstrations unchecked if the model is known to miss transitions")]
    ImpossibleStep {
        /// The trajectory, from 0.
        trajectory: usize,
        /// The step, from 0: the transition from step `step` to `step + 1`.
        step: usize,
        /// The state at that step.
        state: u32,
        /// The action taken there.
        action: u32,
        /// The state at the next step.
        successor: u32,
    },
    /// A feature matrix has the wrong number of rows for the model.
    #[error("feature matrix has {found} rows, expected {expected} ({support} features for {n_states} states x {n_actions} actions)")]
    FeatureRows {
        /// Rows required by the model and support.
        expected: usize,
        /// Rows given.
        found: usize,
        /// `"per-state"` or `"per-state-action"`.
        support: &'static str,
        /// Number of states.
        n_states: usize,
        /// Number of actions.
        n_actions: usize,
    },
    /// A dense feature matrix's storage does not have `rows * n_features` entries.
    #[error("dense feature storage has {found} values, expected rows x features = {rows} x {n_features} = {expected}")]
    FeatureStorage {
        /// Rows.
        rows: usize,
        /// Columns.
        n_features: usize,
        /// `rows * n_features`.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// A feature value is NaN or infinite.
    #[error("feature value at row {row}, feature {feature} is {value}, not finite")]
    BadFeatureValue {
        /// Row.
        row: usize,
        /// Feature index.
        feature: usize,
        /// The value.
        value: f64,
    },
    /// A sparse feature index is out of range.
    #[error(
        "feature row {row} activates feature {feature}, but there are only {n_features} features"
    )]
    FeatureOutOfRange {
        /// Row.
        row: usize,
        /// Offending feature index.
        feature: u64,
        /// Number of features.
        n_features: usize,
    },
    /// A sparse feature row is not strictly increasing.
    #[error("feature row {row} lists features unsorted or repeated at position {position} ({previous} then {next})")]
    FeaturesNotSorted {
        /// Row.
        row: usize,
        /// Position within the row.
        position: usize,
        /// Feature before.
        previous: u32,
        /// Feature at `position`.
        next: u32,
    },
    /// A vector (weights, expectations) has a length different from the number of features.
    #[error("{what} has {found} entries but the feature map has {expected} features")]
    FeatureCount {
        /// What the vector is.
        what: &'static str,
        /// Number of features.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// A length does not match.
    #[error("{what}: length {found}, expected {expected}")]
    Length {
        /// What was measured.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// A value that must be finite is not.
    #[error("{what}[{index}] = {value} is not finite")]
    NotFinite {
        /// What the vector is.
        what: &'static str,
        /// Position.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A start distribution has a negative or non-finite mass.
    #[error("start distribution has mass {value} at state {state}; masses must be finite and non-negative")]
    BadStartMass {
        /// State.
        state: usize,
        /// Its mass.
        value: f64,
    },
    /// A start distribution does not sum to one.
    #[error("start distribution sums to {sum}, not 1 (tolerance {tolerance:e})")]
    StartNotNormalised {
        /// The sum.
        sum: f64,
        /// Allowed deviation.
        tolerance: f64,
    },
    /// A dataset with no trajectories, or a list of start states that is empty.
    #[error("{what} is empty")]
    Empty {
        /// What is empty.
        what: &'static str,
    },
    /// A trajectory with states and actions of different lengths.
    #[error("trajectory {trajectory}: {states} states but {actions} actions (they must be equal)")]
    TrajectoryLengths {
        /// Index in the dataset.
        trajectory: usize,
        /// Number of states.
        states: usize,
        /// Number of actions.
        actions: usize,
    },
    /// A trajectory of length zero.
    #[error("trajectory {trajectory} has no steps")]
    EmptyTrajectory {
        /// Index in the dataset.
        trajectory: usize,
    },
    /// Trajectories of different lengths where one horizon is required.
    #[error("trajectory {trajectory} has {found} steps but trajectory 0 has {expected}; a horizon-h learner needs every trajectory of length h")]
    RaggedDataset {
        /// Index of the first trajectory that differs.
        trajectory: usize,
        /// Length of trajectory 0.
        expected: usize,
        /// Its length.
        found: usize,
    },
    /// A factor of a [`FactoredTransition`](crate::FactoredTransition) is
    /// malformed; `source` names the row or array as for a [`Transition`](crate::Transition).
    #[error("{factor}: {source}")]
    InFactor {
        /// Which factor.
        factor: Factor,
        /// What is wrong with it.
        source: Box<MdpError>,
    },
    /// The action-independent factor of a factored model was given more than one action.
    #[error("the passive factor P_P(p' | p) ignores the action and must have exactly 1 action column, found {n_actions} (build it with n_actions = 1)")]
    PassiveFactorActions {
        /// Actions the factor was given.
        n_actions: usize,
    },
    /// A buffer a request needs is larger than `usize` can count or than
    /// the allocator can provide (a horizon, a state count or a feature
    /// count too large for memory).
    #[error("{what} needs {size}, more than this machine can allocate; reduce the horizon, the number of states or the number of features")]
    TooLarge {
        /// The buffer.
        what: &'static str,
        /// Its size as requested (`h x S x A = 100000000000 x 3125 x 5 values`, or `2^64 bytes or more`).
        size: String,
    },
    /// A request whose buffers exceed a [`MemoryBudget`](crate::MemoryBudget).
    #[error("{what} would hold about {vectors} vectors of {len} values ({} bytes), more than the {budget} bytes of {origin}; raise it with {knob} or IRLF_MAX_MEMORY", crate::budget::vector_bytes(*vectors, *len))]
    OverBudget {
        /// What the buffers are for.
        what: &'static str,
        /// How many vectors.
        vectors: u64,
        /// Values in each.
        len: usize,
        /// The budget's bytes.
        budget: u64,
        /// Where the budget came from.
        origin: &'static str,
        /// The setting that raises it.
        knob: &'static str,
    },
    /// A memory budget that is not a positive number of bytes.
    #[error("{origin}={value:?} is not a positive number of bytes")]
    BadBudget {
        /// The setting or variable.
        origin: &'static str,
        /// Its value.
        value: String,
    },
    /// A model file could not be read or written.
    #[error("i/o error on {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A model file is not a valid encoding (truncated, corrupted or of another format).
    #[error("cannot decode model file {path}: {reason} (file truncated, corrupted or not an irlf-rs model)")]
    Decode {
        /// The file.
        path: PathBuf,
        /// Decoder message.
        reason: String,
    },
    /// A model file is of a different format version.
    #[error("model file {path} has format version {found}, this build reads version {expected}")]
    FormatVersion {
        /// The file.
        path: PathBuf,
        /// Version this build reads.
        expected: u32,
        /// Version in the file.
        found: u32,
    },
}

/// What a transition row's sum suggests is wrong with it.
fn row_sum_hint(sum: f64) -> &'static str {
    if sum == 0.0 {
        "the row is empty: give an absorbing state a self-loop, P(s | s, a) = 1"
    } else if (sum - 1.0).abs() <= 1e-5 {
        "the row is off by rounding only (values stored in float32, or printed with few digits): normalise each row in float64"
    } else {
        "row s*A + a must be the distribution P(. | s, a) over successors"
    }
}
