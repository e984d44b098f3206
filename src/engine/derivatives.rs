//! Directional derivatives of the outputs with respect to the inputs
//! (fmi2GetDirectionalDerivative, fmi3GetDirectionalDerivative), exact: the model's own
//! output expressions on dual numbers ([`reflex_sim::cosimulation::CoSimulation::directional_derivative`];
//! for ReflexAnkle `reflex_model::actuator::AnkleActuator::feedthrough_jacobian`).
//!
//! What is differentiated: the outputs at the current point as functions of the inputs set
//! anew at that point, the states held (a co-simulation FMU's unknowns are its outputs,
//! its knowns its inputs). For ReflexAnkle that is the tendons' answer to a new angle,
//! dM_mus/dtheta, the interface stiffness a master can use over a step
//! (docs/bodies.md); everything without direct feedthrough has derivative zero.
//! The call is checked as a whole before anything is written: each unknown must be an
//! output, each known an input, and the seed finite.

use super::error::{FmiError, Status};
use super::instance::Engine;
use super::model::Hosted;
use reflex_model::show_number;
use reflex_sim::variables::{Causality, Variable};

impl<S: Hosted> Engine<S> {
    pub fn directional_derivative(&mut self, unknowns: &[u32], knowns: &[u32], seed: &[f64], sensitivity: &mut [f64]) -> Result<Status, FmiError> {
        if !S::PROVIDES_DIRECTIONAL_DERIVATIVE {
            return Err(FmiError::Unsupported { what: self.words.no_directional_derivatives });
        }
        let variable = |vr: u32| -> Result<&'static Variable<S::Inputs>, FmiError> {
            S::variables().get(vr as usize).ok_or(FmiError::UnknownValueReference { vr })
        };
        let mut unknown_names = Vec::with_capacity(unknowns.len());
        for &vr in unknowns {
            let v = variable(vr)?;
            if v.causality != Causality::Output {
                return Err(FmiError::NoDerivatives { name: v.name, vr, what: "is not an output: the unknowns of a directional derivative are outputs" });
            }
            unknown_names.push(v.name);
        }
        let mut known_names = Vec::with_capacity(knowns.len());
        for &vr in knowns {
            let v = variable(vr)?;
            if v.causality != Causality::Input {
                return Err(FmiError::NoDerivatives { name: v.name, vr, what: "is not an input: the knowns of a directional derivative are inputs" });
            }
            known_names.push(v.name);
        }
        if let Some((name, value)) = known_names.iter().zip(seed).find(|(_, s)| !s.is_finite()) {
            return Err(FmiError::InvalidArguments(format!("the seed of {name}, {}, is not a finite number", show_number(*value))));
        }
        let data = &mut self.data;
        for (slot, unknown) in sensitivity.iter_mut().zip(&unknown_names) {
            *slot = match data.simulation.as_mut() {
                Some(simulation) => simulation.directional_derivative(unknown, &known_names, seed),
                None => S::initial_directional_derivative(&data.pending_params, &data.pending_inputs, unknown, &known_names, seed)
                    .map_err(|e| FmiError::OutputUnavailable { name: unknown, reason: e.to_string() })?,
            };
        }
        Ok(Status::Ok)
    }
}
