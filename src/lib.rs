//! # ReflexStance.fmu
//!
//! Human stance held by delayed stretch reflexes (Verdaasdonk et al., "Bifurcation and
//! stability analysis in musculoskeletal systems: a study in human stance") as an FMI 2.0
//! Co-Simulation FMU: this package is the FMU's library, the C ABI ([`fmi2`], [`fmi3`]) and
//! nothing else. The core lives in the workspace's crates, each knowing only those below it (the
//! compiler holds the direction: a crate cannot name one that depends on it):
//!
//! ```text
//! reflex-cli        the reflex-stance command line: pack, importer, experiments, charts
//!    |          \
//! reflex-stance   reflex-analysis   periodic orbits (clonus), figures, charts
//!  (this: FMI)      |
//!    \             /
//! reflex-sim        simulation between communication points, variable table, modelDescription.xml
//!    |        \
//! reflex-dde   reflex-stability     characteristic roots, fold and Hopf curves
//!  (no model)       |
//!              reflex-model         equations, parameters, equilibrium, Jacobians
//! ```
//!
//! [`fmi3`] is the FMI 3.0 Co-Simulation ABI in the same library; both are thin over one
//! [`engine`] that knows neither standard (as the Reference FMUs' `fmi2Functions.c` and
//! `fmi3Functions.c` over `cosimulation.c`). The same library is also ReflexAnkle.fmu's: the
//! muscles and reflexes without the pendulum, an actuator for another body model
//! (docs/coupling.md; [`engine::model`] says how one binary hosts both).
//!
//! This package is the workspace's one place with `unsafe` at the C boundary (the command
//! line's importer is the other).

pub mod engine;
pub mod fmi2;
pub mod fmi3;
