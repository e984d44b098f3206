//! # ReflexStance
//!
//! Human stance held by delayed stretch reflexes (Verdaasdonk et al., "Bifurcation and
//! stability analysis in musculoskeletal systems: a study in human stance") as
//! * an FMI 2.0 Co-Simulation FMU ([`fmi2`]; it and the command line's FMU importer
//!   `cli::importer` are the only modules with `unsafe`), and
//! * a native stability and bifurcation analysis of the delay differential equation
//!   ([`analysis`]).
//!
//! Layers, each knowing only those below it:
//! * [`model`]: the equations, parameters, equilibrium and Jacobians (no FMI, no solver);
//! * [`dde`]: a DDE integrator for any system (no muscles);
//! * [`analysis`]: characteristic roots, fold and Hopf curves, charts (uses [`model`]);
//! * [`simulation`]: model + solver stepped between communication points;
//! * [`variables`] and [`model_description`]: the one variable table and the XML from it;
//! * [`fmi2`]: thin C ABI over [`simulation`].

pub mod analysis;
pub mod cli;
pub mod dde;
pub mod fmi2;
pub mod model;
pub mod model_description;
pub mod simulation;
pub mod variables;
