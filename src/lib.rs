//! # ReflexStance
//!
//! Human stance held by delayed stretch reflexes (Verdaasdonk et al., "Bifurcation and
//! stability analysis in musculoskeletal systems: a study in human stance") as
//! * an FMI 2.0 Co-Simulation FMU (`fmi2` module, the only place with `unsafe`), and
//! * a native stability and bifurcation analysis of the delay differential equation.
//!
//! Layers: [`model`] holds the equations and knows nothing of FMI; [`dde`] integrates any
//! delay differential equation and knows nothing of muscles; `analysis` uses the model;
//! `fmi2` is a thin C ABI over [`simulation`].

pub mod model;
