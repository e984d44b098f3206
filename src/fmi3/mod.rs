//! FMI 3.0 Co-Simulation C ABI, beside [`crate::fmi2`] in the same library (the fmi2* and
//! fmi3* names do not clash), so the core compiles once and both FMUs ship one binary.
//!
//! ```text
//! exports.rs      the fmi3* functions, one line each
//!    |
//! engine::guard   null check -> tag check -> catch_unwind -> legality (table.rs) -> work -> one exit
//!    |
//! instance.rs     FMI 3's state machine, typed access, the fall as terminateSimulation;
//!    |            Fmi3, the guard's picture of FMI 3.0
//! engine::Engine  the engine both standards share (values, checks, simulation)
//! ```
//!
//! [`instantiate`] holds fmi3InstantiateCoSimulation's checks and the logger through FMI
//! 3's callback. Shared with FMI 2 through [`crate::engine`]: the engine, the guard, the
//! FMU-state functions and their serialized frame (naming [`TOKEN`] instead of the GUID),
//! the checked reading of C arrays and the error texts.
//!
//! # Two models, one library
//! As in FMI 2 (`crate::fmi2`, "Two models, one library"), the binary is packed as the FMI 3
//! ReflexStance.fmu and ReflexAnkle.fmu (the ankle actuator, `modelDescription-ReflexAnkle-fmi3.xml`).
//! Everything here is generic over the model ([`crate::engine::Hosted`]): fmi3InstantiateCoSimulation
//! picks it by the instantiation token ([`TOKEN`], [`ANKLE_TOKEN`]), each instance and FMU
//! state carries its model's tag in its first word, and every export runs its one body for
//! that model (`on_instance!`). A live state of one model handed to the other's instance is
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
pub mod instance;
pub mod instantiate;
pub mod table;

pub use crate::engine::model::{ANKLE_TOKEN, TOKEN};
pub use exports::*;
pub use table::{Function, State};
