//! What can go wrong: [`SolverError`] for callers (each variant with the times and values
//! that say where and why), and `AttemptFailure` for one step attempt, which the step loop
//! either recovers from (a shorter step) or turns into a `SolverError`.

/// Why the solver stopped.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SolverError {
    #[error("step size {step:e} s fell below the minimum at t = {time} s")]
    StepSizeTooSmall { time: f64, step: f64 },
    #[error("the right-hand side is not finite at t = {time} s")]
    NonFinite { time: f64 },
    #[error("more than {steps} steps without reaching t = {target} s (at t = {time} s)")]
    TooManySteps { time: f64, target: f64, steps: usize },
    #[error("stop time {stop} s lies before the current time {time} s")]
    StopTimeInPast { time: f64, stop: f64 },
    #[error("delay {delay} s exceeds the history span {span} s")]
    DelayTooLarge { delay: f64, span: f64 },
    #[error("t = {t} s is outside the stored history [{oldest}, {newest}] s")]
    OutsideHistory { t: f64, oldest: f64, newest: f64 },
    #[error("solver setting {name} = {value} is invalid: expected {expected}")]
    InvalidSetting { name: &'static str, value: f64, expected: &'static str },
}

/// Why a step attempt produced no result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum AttemptFailure {
    /// A stage value or right-hand side was not finite at this time.
    NonFinite { time: f64 },
    /// The delayed argument was outside the stored history.
    OutsideHistory { t: f64, oldest: f64, newest: f64 },
}

impl From<AttemptFailure> for SolverError {
    fn from(f: AttemptFailure) -> Self {
        match f {
            AttemptFailure::NonFinite { time } => SolverError::NonFinite { time },
            AttemptFailure::OutsideHistory { t, oldest, newest } => SolverError::OutsideHistory { t, oldest, newest },
        }
    }
}
