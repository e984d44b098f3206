//! The engine both FMI standards run, knowing neither: what `src/fmi2` and `src/fmi3`
//! share, as the Reference FMUs' `fmi2Functions.c` and `fmi3Functions.c` share
//! `cosimulation.c`.
//!
//! ```text
//! fmi2/exports.rs  fmi3/exports.rs      the extern "C" functions, one line each
//!        \            /
//! guard.rs     null check -> tag check -> catch_unwind -> legality (the standard's table) -> work -> one cold exit
//!        |
//! instance.rs, values.rs, report.rs     the instance: experiment, pending parameters, simulation, report cache
//!        |
//! reflex_sim::simulation, reflex_sim::ankle, reflex_stability   (no FMI types below this line)
//! ```
//!
//! * [`model`]: the hosted models ([`model::Hosted`]) and each one's identity under each
//!   standard: GUID or instantiation token, and the tags of its live instances and states.
//! * [`guard`]: the one guard, generic over the [`guard::Standard`] trait each standard
//!   implements (status mapping, call table, which state an error leads to, what an FMU
//!   state keeps), and `on_instance!`, which picks the model by the handle's tag.
//! * [`table`]: the macros that name each standard's states and functions once.
//! * [`phase`]: the instance's lifecycle (FMI 2's state machine).
//! * [`error`]: [`error::Status`] (only ever rises) and [`error::FmiError`], whose text is
//!   what the importer's logger receives.
//! * [`logger`]: messages through the importer's callback, in the standard categories.
//! * [`state`] and [`states`]: FMU-state snapshots, their versioned, checksummed serialized
//!   form, and the FMU-state functions.
//! * [`resource`]: resource locations as importers write them (pure, unit-tested).
//! * [`args`]: the checked reading of C arguments; [`text`]: log texts.
//!
//! Value references, names and all other facts of the variables come from the models'
//! variable tables ([`reflex_sim::variables`], [`reflex_sim::ankle`]); nothing here repeats
//! them.

pub mod args;
pub mod error;
pub mod guard;
pub mod instance;
pub mod logger;
pub mod model;
pub mod phase;
pub mod registry;
pub mod report;
pub mod resource;
pub mod state;
pub mod states;
pub mod table;
pub mod text;
pub mod values;

pub use error::{FmiError, Status};
pub use instance::{Engine, InstanceData};
pub use model::Hosted;
pub use phase::Phase;
