//! FMI 3.0 Co-Simulation C ABI, beside [`crate::fmi2`] in the same library (the fmi2* and
//! fmi3* names do not clash), so the core compiles once and both FMUs ship one binary.
//!
//! ```text
//! exports.rs   the fmi3* functions, one line each
//!    |
//! guard.rs     null check -> tag check -> catch_unwind -> legality (table.rs) -> work -> one exit
//!    |
//! instance.rs  FMI 3's state machine, typed access, the fall as terminateSimulation
//!    |
//! fmi2::instance::Instance   the engine both interfaces share (values, checks, Simulation)
//! ```
//!
//! Shared with the FMI 2 glue rather than copied: the engine, the logger (an FMI 3 sink
//! beside the FMI 2 one), the state-blob frame ([`crate::fmi2::state`], tagged here with
//! [`TOKEN`] instead of the GUID), the checked reading of C arrays and the error texts.
//!
//! # Two models, one library
//! As in FMI 2 (`crate::fmi2`, "Two models, one library"), the binary is packed as the FMI 3
//! ReflexStance.fmu and ReflexAnkle.fmu (the ankle actuator, `modelDescription-ReflexAnkle-fmi3.xml`).
//! Everything here is generic over the model ([`instance::Hosted3`]): fmi3InstantiateCoSimulation
//! picks it by the instantiation token ([`TOKEN`], [`ANKLE_TOKEN`]), each instance and FMU
//! state carries its model's tag in its first word, and every export runs its one body for
//! that model (`on_instance3!`). A live state of one model handed to the other's instance is
//! refused naming the reason; a serialized one names its model's token. The ankle's inputs
//! (theta, omega, du_ta, du_sol) are held over a step, like the stance model's: FMI 3 has no
//! input derivatives, so the coupling error of a master falls linearly with the step
//! (the FMI 2 ReflexAnkle follows input derivatives and does better). Output derivatives come
//! from fmi3GetOutputDerivatives as the ankle computes them. The ankle cannot fall: its
//! fmi3DoStep always reaches the step's end (`mightReturnEarlyFromDoStep = false`).
//!
//! # What FMI 3.0 offers and this FMU declines, and why
//! * **Event Mode** (`hasEventMode = false`). FMI 3.0 (4.2.1, fmi3EnterEventMode) has the
//!   importer enter Event Mode to update discrete states and clocks at an event. The only
//!   event of this model is the fall, after which nothing is left to update: the standard's
//!   `terminateSimulation` (with early return at the fall time where allowed) says all an
//!   importer needs; a pushed M_p is a discrete input changed at communication points,
//!   which Step Mode allows (4.2.1, "Set ... discrete-time inputs").
//! * **Intermediate update** (`providesIntermediateUpdate = false`). It lets the importer
//!   set inputs and read outputs between communication points (4.2.2); FMI 3.0 moved there
//!   the input interpolation FMI 2 did with fmi2SetRealInputDerivatives, which has no FMI
//!   3 counterpart. The FMI 2 FMU keeps that; in FMI 3 an input is held over a step.
//!   Intermediate inputs would change the delay-differential equation's right-hand side
//!   inside a solver step, with the solver's step control deciding when the importer is
//!   called: not provided until a master needs it.

pub mod exports;
pub mod ffi;
pub mod guard;
pub mod instance;
pub mod table;

pub use exports::*;
pub use table::{Function, State};

/// The instantiation token of the committed modelDescription-fmi3.xml, read by build.rs:
/// fmi3InstantiateCoSimulation refuses any other, and a serialized FMU state carries it.
pub const TOKEN: &str = env!("REFLEXSTANCE_FMI3_TOKEN");

/// The instantiation token of the committed modelDescription-ReflexAnkle-fmi3.xml (the ankle
/// actuator, which the FMI 3 glue hosts too: [`instance::Hosted3`]).
pub const ANKLE_TOKEN: &str = env!("REFLEXANKLE_FMI3_TOKEN");

/// Marks a live FMI 3 FMU state of the stance model (`fmi3FMUState`), distinct from the FMI 2
/// states' tags and the ankle's ([`instance::Hosted3::STATE_TAG3`]), so
/// that a state of one interface handed to the other is refused, not misread.
pub(crate) const STATE_TAG: u64 = 0x5253_4633_6c69_7665;
