//! FMI 2.0 Co-Simulation C ABI: its C types, its call table and its 34 exports, thin over
//! the engine both standards share ([`crate::engine`]), as the Reference FMUs'
//! `fmi2Functions.c` over `cosimulation.c`.
//!
//! * [`exports`]: the 34 `extern "C"` functions, one line each into the engine's guard.
//! * [`table`]: the one table of the states in which each function is legal.
//! * [`instance`]: the FMI 2 instance (the engine with its tag) and [`instance::Fmi2`], the
//!   guard's picture of FMI 2.0: status type, which state an error leads to, the logger.
//! * [`instantiate`]: fmi2Instantiate's checks, the model picked by the GUID.
//! * [`ffi`]: the C types.
//! * [`host`]: the importer's side of the logger, for Rust callers of the exports (tests,
//!   fuzz targets, examples).
//!
//! The C header `ReflexStance.h` (in [`C_HEADER`]) is written by cbindgen from
//! [`exports`] at build time; it includes the official `fmi2TypesPlatform.h` and
//! `fmi2FunctionTypes.h`.
//!
//! # Two models, one library
//! The same binary is packed as ReflexStance.fmu and as ReflexAnkle.fmu (the muscles and
//! reflexes alone, an actuator for another body model): fmi2Instantiate picks the model by
//! the GUID it is given ([`GUID`], [`ANKLE_GUID`]), each instance and FMU state carries its
//! model's tag in its first word, and every export reads it to run its (one) body for that
//! model ([`crate::engine::model`]). A component or state of one model handed to the
//! other's functions is refused with the reason; a serialized state names its model's GUID.

pub mod exports;
pub mod ffi;
pub mod host;
pub mod instance;
pub mod instantiate;
pub mod table;

pub use crate::engine::logger::LOG_CATEGORIES;
pub use crate::engine::model::{ANKLE_GUID, GUID};
pub use crate::engine::{FmiError, Status};
pub use exports::*;
pub use table::{Function, State};

/// The C header cbindgen generated from [`exports`] for this build.
pub const C_HEADER: &str = include_str!(concat!(env!("OUT_DIR"), "/ReflexStance.h"));
