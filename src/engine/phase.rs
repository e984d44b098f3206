//! Where an instance is in its life: the co-simulation lifecycle the engine keeps. FMI 2.0's
//! co-simulation state machine (FMI 2.0.4, 4.2.4) is this lifecycle itself, so the FMI 2
//! call table reads it directly (`crate::fmi2::State`); FMI 3.0 keeps its own state machine
//! beside it. Every serialized FMU state carries the phase by its number here: the order
//! of the variants is part of the format.

use super::table::state_machine;

state_machine! {
    /// Phase of an instance.
    pub enum Phase {
        /// After instantiation or a reset: parameters and inputs may be set.
        Instantiated => "instantiated",
        /// Between entering and leaving initialization mode.
        InitializationMode => "initializationMode",
        /// After a successful end of initialization or a successful step.
        StepComplete => "stepComplete",
        /// An asynchronous step is running. Never entered: steps are synchronous. Kept so
        /// that FMI 2's table reads like its standard.
        StepInProgress => "stepInProgress",
        /// A step was discarded (the body fell, or the integrator gave up).
        StepFailed => "stepFailed",
        /// An asynchronous step was canceled. Never entered, as `StepInProgress`.
        StepCanceled => "stepCanceled",
        /// After terminate.
        Terminated => "terminated",
        /// A computation failed while working (not for refused arguments, which leave the
        /// phase as it was). Left by restoring an FMU state, a reset or freeing the instance.
        Error => "error",
        /// Nothing here is fatal (a panic is an error of this instance only), so this phase
        /// is unreachable; only freeing the instance would be legal in it.
        Fatal => "fatal",
    }
}

impl Phase {
    /// Whether an instance can be in this phase (a restored state must be in one of these).
    pub fn is_ever_entered(self) -> bool {
        !matches!(self, Phase::StepInProgress | Phase::StepCanceled | Phase::Fatal)
    }
}
