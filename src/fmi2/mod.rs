//! FMI 2.0 Co-Simulation C ABI: the only module with `unsafe`.
//!
//! Layers, each call passing down once (the shape of rust-fmi's `fmi-export` and of the
//! Reference FMUs' `fmi2Functions.c`):
//!
//! ```text
//! exports.rs   34 `extern "C"` functions, one line each
//!    |
//! guard.rs     null check -> catch_unwind -> legal-call check (table.rs) -> work -> log, state
//!    |
//! instance.rs  the instance: logger, experiment, pending parameters, Simulation, report
//!    |
//! reflex_sim::simulation, reflex_sim::variables, reflex_stability   (no FMI types below this line)
//! ```
//!
//! * [`table`]: the one table of the states in which each function is legal.
//! * [`error`]: [`Status`] (only ever rises) and [`FmiError`], whose text is what the
//!   importer's logger receives, and which state an error leads to.
//! * [`logger`]: messages through the importer's callback, `%` escaped, standard
//!   categories, fmi2SetDebugLogging.
//! * [`state`]: FMU state snapshots and their versioned, checksummed serialized form.
//! * [`ffi`]: the C types.
//! * [`host`]: the importer's side of the logger, for Rust callers of the exports
//!   (tests, fuzz targets, examples).
//!
//! The C header `ReflexStance.h` (in [`C_HEADER`]) is written by cbindgen from
//! [`exports`] at build time; it includes the official `fmi2TypesPlatform.h` and
//! `fmi2FunctionTypes.h`.
//!
//! Value references, names and all other facts of the variables come from
//! [`reflex_sim::variables`] (and the ankle actuator's table, [`reflex_sim::ankle`]); nothing
//! here repeats them.
//!
//! # Two models, one library
//! The same binary is packed as ReflexStance.fmu and as ReflexAnkle.fmu (issue 16: the
//! muscles and reflexes alone, an actuator for another body model). Everything in this module
//! is generic over the model ([`instance::Hosted`], a [`reflex_sim::cosimulation::CoSimulation`]
//! with its GUID and tags): fmi2Instantiate picks the model by the GUID it is given, each
//! instance and FMU state carries its model's tag in its first word, and every export reads
//! it to run its (one) body for that model. A component or state of one model handed to
//! the other's functions is refused like a foreign pointer; a serialized state names its
//! model's GUID. The stance model's numbers and speed are unchanged (BENCHMARKS.md).
//!
//! The FMI 3.0 glue ([`crate::fmi3`]) is built on this one: it drives the same engine
//! ([`instance::Instance`]), logs through [`logger::Logger`] (an FMI 3 sink), frames its FMU
//! states with [`state`] (tagged with its instantiation token) and reads C arrays with
//! [`guard`]'s checks.

pub mod error;
pub mod exports;
pub mod ffi;
pub mod guard;
pub mod instance;
pub mod logger;
pub mod host;
pub mod state;
pub mod table;
pub mod text;

pub use error::{FmiError, Status};
pub use exports::*;
pub use logger::LOG_CATEGORIES;
pub use table::{Function, State};

/// The GUID of the committed modelDescription.xml, read by build.rs: fmi2Instantiate
/// refuses any other, and a serialized FMU state carries it.
pub const GUID: &str = env!("REFLEXSTANCE_GUID");

/// The GUID of the committed modelDescription-ReflexAnkle.xml (the ankle actuator, which
/// this library also hosts: [`instance::Hosted`]).
pub const ANKLE_GUID: &str = env!("REFLEXANKLE_GUID");

/// The C header cbindgen generated from [`exports`] for this build.
pub const C_HEADER: &str = include_str!(concat!(env!("OUT_DIR"), "/ReflexStance.h"));
