//! The command line's errors: what went wrong, typed, printed as `error: ...` with exit
//! status 1 ([`super::main`]). Errors of the analysis, the model and the cycle numerics are
//! carried whole (their messages name the parameter and the reason); the command line's own
//! refusals name the option.

use std::path::PathBuf;

#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// Options that cannot be used together, or a value the command refuses (the message
    /// names the option and what it takes).
    #[error("{0}")]
    Usage(String),
    #[error(transparent)]
    Params(#[from] reflex_model::ParamError),
    #[error(transparent)]
    Analysis(#[from] reflex_analysis::AnalysisError),
    #[error(transparent)]
    Cycle(#[from] reflex_analysis::cycles::CycleError),
    /// A file or directory that cannot be written or created.
    #[error("cannot {action} {}: {source}", path.display())]
    Io { action: &'static str, path: PathBuf, source: std::io::Error },
    /// A chart that cannot be drawn or written.
    #[error("chart {}: {source}", path.display())]
    Chart { path: PathBuf, source: reflex_analysis::AnalysisError },
    #[error("cannot write to stdout: {0}")]
    Stdout(std::io::Error),
    #[error("{0}")]
    Json(#[from] serde_json::Error),
    /// Packing, loading or running the FMU (`pack`, `pulse`): the message says which step
    /// failed and why.
    #[error("{0}")]
    Fmu(String),
}

impl CliError {
    pub(crate) fn usage(message: impl Into<String>) -> Self {
        CliError::Usage(message.into())
    }
}

/// The FMU tooling (packing, importing, zig builds) reports its failures as text.
impl From<String> for CliError {
    fn from(message: String) -> Self {
        CliError::Fmu(message)
    }
}
