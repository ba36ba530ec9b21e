//! Errors and warnings of the engine.

/// Input the engine refuses (nothing is computed).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A reflectance outside [0, 1) or not a number.
    #[error("patch {patch}: reflectance {value:?} must be finite and in [0, 1)")]
    Reflectance {
        /// Input patch index.
        patch: usize,
        /// The offending value.
        value: [f32; 3],
    },
    /// An exitance that is negative or not finite.
    #[error("patch {patch}: exitance {value:?} must be finite and non-negative (lm/m²)")]
    Exitance {
        /// Input patch index.
        patch: usize,
        /// The offending value.
        value: [f32; 3],
    },
    /// A vertex that is not finite, or a vertex count other than 3 or 4.
    #[error("patch {patch}: {what}")]
    Geometry {
        /// Input patch index.
        patch: usize,
        /// What is wrong.
        what: &'static str,
    },
    /// A point or spot light with a non-finite or negative flux or position.
    #[error("light {light}: {what}")]
    Light {
        /// Light index.
        light: usize,
        /// What is wrong.
        what: &'static str,
    },
    /// A setting out of range.
    #[error("setting {name}: {what}")]
    Settings {
        /// Setting name.
        name: &'static str,
        /// What is wrong.
        what: &'static str,
    },
    /// [`crate::Solver::update`] was given an input whose polygons differ in number,
    /// order, vertex count or object from the solver's (objects added or removed): build
    /// a new solver and warm-start it instead.
    #[error("the scene's structure changed ({what}): solve it anew")]
    Structural {
        /// What differs.
        what: &'static str,
    },
    /// A solution file that cannot be read or does not belong to this input.
    #[error("solution file: {0}")]
    Solution(SolutionError),
}

/// Something the engine tolerated but the user should know about.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[non_exhaustive]
pub enum Warning {
    /// Nothing emits light: the solution is zero.
    NoEmitter,
    /// Patches of (near) zero area were skipped (input indices).
    DegeneratePatches(Vec<usize>),
    /// Quads whose vertices are not coplanar within 1 % of their size (input indices).
    NonPlanarQuads(Vec<usize>),
    /// Refinement stopped at the link budget.
    LinkBudget(usize),
    /// Leaves whose reflected form-factor row sum `ρ ΣK` exceeded
    /// [`crate::ROW_SUM_LIMIT`] (some area seen twice: interpenetrating geometry) had
    /// their irradiance capped, in the last iteration.
    RowSumClamped {
        /// Leaves normalised.
        leaves: usize,
        /// The largest row sum `ΣK` among them.
        worst: f32,
    },
    /// The iteration limit was reached before convergence.
    NotConverged {
        /// Iterations done.
        iterations: usize,
        /// Last residual.
        residual: f32,
    },
}

/// Why a solution file was refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum SolutionError {
    /// Reading or writing failed.
    #[error("I/O error ({kind:?}): {message}")]
    Io {
        /// The I/O error kind.
        kind: std::io::ErrorKind,
        /// Its message.
        message: String,
    },
    /// The data does not start with [`crate::SOLUTION_MAGIC`].
    #[error("not a Provis solution file (bad magic number)")]
    NotASolution,
    /// Written by another version of the format.
    #[error("format version {found}, this build reads version {expected}")]
    Version {
        /// Version in the file.
        found: u32,
        /// Version this build reads and writes.
        expected: u32,
    },
    /// The solution belongs to another scene (or the scene changed since).
    #[error(
        "it was computed for another scene (input hash {found:016x}, this scene {expected:016x})"
    )]
    ForeignInput {
        /// Hash in the file.
        found: u64,
        /// Hash of the given input.
        expected: u64,
    },
    /// The file ends early.
    #[error("truncated: {0}")]
    Truncated(&'static str),
    /// The payload is damaged or inconsistent.
    #[error("corrupt: {0}")]
    Corrupt(String),
}

impl From<std::io::Error> for SolutionError {
    fn from(e: std::io::Error) -> SolutionError {
        SolutionError::Io {
            kind: e.kind(),
            message: e.to_string(),
        }
    }
}

impl From<SolutionError> for Error {
    fn from(e: SolutionError) -> Error {
        Error::Solution(e)
    }
}
