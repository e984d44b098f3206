//! The stance model stepped between communication points, as every door onto the core sees it
//! (the FMI 2 FMU, the command line, the analysis' initial orbits):
//! * [`simulation`]: model + DDE solver, inputs held or following Taylor polynomials, output
//!   derivatives, snapshots;
//! * [`variables`]: the one table of variables (name, causality, unit, start, description),
//!   which knows no FMI version;
//! * [`model_description`]: the FMI 2.0 `modelDescription.xml` generated from that table;
//! * [`ankle`]: the ankle actuator (ReflexAnkle.fmu): the muscles driven by a body model's
//!   joint angle and velocity, its simulation and its own table (from the same parameters);
//! * [`model_description3`]: the FMI 3.0 one, from the same table;
//! * [`cosimulation`]: the interface both simulations present to the FMI glue;
//! * [`sensitivity`]: a recorded, held input run through the model with the exact forward
//!   sensitivities of the states to u, kp, kv, kf and tau (what reflexstance.identify fits with).

//! * [`measures`] and [`push_summary`]: peak, settling time, decay fit and outcome of a
//!   recorded push response (what a sweep row holds), computed where the run was made.

pub mod ankle;
pub mod cosimulation;
pub mod measures;
pub mod push_summary;
pub mod model_description;
pub mod model_description3;
pub mod sensitivity;
pub mod simulation;
pub mod variables;
