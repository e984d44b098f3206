//! What an FMU's glue needs of a simulation, whichever model it runs: the stance model
//! ([`Simulation`]) and the ankle actuator ([`AnkleSimulation`]) behind one interface, so
//! that the FMI 2 glue of the root package is written once, generic over it. No FMI types
//! here: the trait speaks of parameters, input polynomials, steps and reported values.

use crate::ankle::{self, AnkleSimulation};
use crate::simulation::{initial_outputs, Reported, Simulation, SimulationError, SimulationSettings, MAX_OUTPUT_DERIVATIVE_ORDER};
use crate::variables::{Variable, VARIABLES};
use reflex_model::{InputSet, InputSignal, Inputs, JointInputs, Params};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// A model stepped between communication points, as an FMU runs it.
pub trait CoSimulation: Clone + std::fmt::Debug + Serialize + DeserializeOwned + 'static {
    /// The model's input set.
    type Inputs: InputSet;
    /// The modelIdentifier of its FMU.
    const MODEL_IDENTIFIER: &'static str;
    /// Its variable table, in value-reference order.
    fn variables() -> &'static [Variable<Self::Inputs>];
    /// Starts at the model's initial state with these inputs (taken at the start time).
    fn start(params: Params, settings: SimulationSettings, inputs: InputSignal<Self::Inputs>) -> Result<Self, SimulationError>;
    /// The outputs at the initial state `start` would begin from (initialization mode).
    fn initial_outputs(params: &Params, inputs: &InputSignal<Self::Inputs>) -> Result<Reported, SimulationError>;
    fn params(&self) -> &Params;
    fn input_signal(&self) -> &InputSignal<Self::Inputs>;
    /// The inputs at the current time.
    fn inputs(&self) -> Self::Inputs;
    /// The inputs if held constant.
    fn held_inputs(&self) -> Option<Self::Inputs>;
    fn set_input_signal(&mut self, signal: InputSignal<Self::Inputs>) -> Result<(), SimulationError>;
    fn set_params(&mut self, params: Params) -> Result<(), SimulationError>;
    fn advance(&mut self, t_end: f64) -> Result<(), SimulationError>;
    fn time(&self) -> f64;
    /// The outputs that are state components (the others left at zero).
    fn state_outputs(&self) -> Reported;
    fn outputs(&mut self) -> Reported;
    /// Component `index` of the state now.
    fn state_component(&self, index: usize) -> f64;
    fn output_derivatives(&mut self) -> Result<[Reported; MAX_OUTPUT_DERIVATIVE_ORDER], SimulationError>;
    /// Whether the model answers [`Self::directional_derivative`] (its model description's
    /// providesDirectionalDerivative).
    const PROVIDES_DIRECTIONAL_DERIVATIVE: bool = false;
    /// `sum_j d(unknown)/d(known_j) seed_j` now, by variable name, the states held: the
    /// outputs' answer to inputs set anew at this point (zero where there is no direct
    /// feedthrough). Only called where [`Self::PROVIDES_DIRECTIONAL_DERIVATIVE`].
    fn directional_derivative(&mut self, _unknown: &str, _knowns: &[&str], _seed: &[f64]) -> f64 {
        0.0
    }
    /// The same at the initial state `start` would begin from (initialization mode).
    fn initial_directional_derivative(_params: &Params, _inputs: &InputSignal<Self::Inputs>, _unknown: &str, _knowns: &[&str],
                                      _seed: &[f64]) -> Result<f64, SimulationError> {
        Ok(0.0)
    }
    /// Makes a snapshot self-contained (see [`Simulation::settle_state`]).
    fn settle_state(&mut self);
    fn is_finite(&self) -> bool;
}

impl CoSimulation for Simulation {
    type Inputs = Inputs;
    const MODEL_IDENTIFIER: &'static str = crate::model_description::MODEL_IDENTIFIER;
    fn variables() -> &'static [Variable<Inputs>] {
        VARIABLES
    }
    fn start(params: Params, settings: SimulationSettings, inputs: InputSignal<Inputs>) -> Result<Self, SimulationError> {
        let mut simulation = Simulation::new(params, settings)?;
        simulation.set_input_signal(inputs.started_at(settings.start_time))?;
        Ok(simulation)
    }
    fn initial_outputs(params: &Params, _inputs: &InputSignal<Inputs>) -> Result<Reported, SimulationError> {
        initial_outputs(params)
    }
    #[inline]
    fn params(&self) -> &Params {
        Simulation::params(self)
    }
    #[inline]
    fn input_signal(&self) -> &InputSignal<Inputs> {
        Simulation::input_signal(self)
    }
    #[inline]
    fn inputs(&self) -> Inputs {
        Simulation::inputs(self)
    }
    #[inline]
    fn held_inputs(&self) -> Option<Inputs> {
        Simulation::held_inputs(self)
    }
    fn set_input_signal(&mut self, signal: InputSignal<Inputs>) -> Result<(), SimulationError> {
        Simulation::set_input_signal(self, signal)
    }
    fn set_params(&mut self, params: Params) -> Result<(), SimulationError> {
        Simulation::set_params(self, params)
    }
    #[inline]
    fn advance(&mut self, t_end: f64) -> Result<(), SimulationError> {
        Simulation::advance(self, t_end)
    }
    #[inline]
    fn time(&self) -> f64 {
        Simulation::time(self)
    }
    #[inline]
    fn state_outputs(&self) -> Reported {
        Simulation::state_outputs(self)
    }
    #[inline]
    fn outputs(&mut self) -> Reported {
        Simulation::outputs(self)
    }
    #[inline]
    fn state_component(&self, index: usize) -> f64 {
        Simulation::state_component(self, index)
    }
    fn output_derivatives(&mut self) -> Result<[Reported; MAX_OUTPUT_DERIVATIVE_ORDER], SimulationError> {
        Simulation::output_derivatives(self)
    }
    fn settle_state(&mut self) {
        Simulation::settle_state(self)
    }
    const PROVIDES_DIRECTIONAL_DERIVATIVE: bool = crate::model_description::STANCE.provides_directional_derivative;
    fn is_finite(&self) -> bool {
        Simulation::is_finite(self)
    }
}

impl CoSimulation for AnkleSimulation {
    type Inputs = JointInputs;
    const MODEL_IDENTIFIER: &'static str = ankle::MODEL_IDENTIFIER;
    fn variables() -> &'static [Variable<JointInputs>] {
        ankle::VARIABLES
    }
    fn start(params: Params, settings: SimulationSettings, inputs: InputSignal<JointInputs>) -> Result<Self, SimulationError> {
        AnkleSimulation::new(params, settings, inputs)
    }
    fn initial_outputs(params: &Params, inputs: &InputSignal<JointInputs>) -> Result<Reported, SimulationError> {
        ankle::initial_outputs(params, inputs)
    }
    fn params(&self) -> &Params {
        AnkleSimulation::params(self)
    }
    fn input_signal(&self) -> &InputSignal<JointInputs> {
        AnkleSimulation::input_signal(self)
    }
    fn inputs(&self) -> JointInputs {
        AnkleSimulation::inputs(self)
    }
    fn held_inputs(&self) -> Option<JointInputs> {
        self.input_signal().held_value()
    }
    fn set_input_signal(&mut self, signal: InputSignal<JointInputs>) -> Result<(), SimulationError> {
        AnkleSimulation::set_input_signal(self, signal)
    }
    fn set_params(&mut self, params: Params) -> Result<(), SimulationError> {
        AnkleSimulation::set_params(self, params)
    }
    fn advance(&mut self, t_end: f64) -> Result<(), SimulationError> {
        AnkleSimulation::advance(self, t_end)
    }
    fn time(&self) -> f64 {
        AnkleSimulation::time(self)
    }
    fn state_outputs(&self) -> Reported {
        AnkleSimulation::state_outputs(self)
    }
    fn outputs(&mut self) -> Reported {
        AnkleSimulation::outputs(self)
    }
    fn state_component(&self, index: usize) -> f64 {
        self.state()[index]
    }
    fn output_derivatives(&mut self) -> Result<[Reported; MAX_OUTPUT_DERIVATIVE_ORDER], SimulationError> {
        AnkleSimulation::output_derivatives(self)
    }
    fn settle_state(&mut self) {}
    fn is_finite(&self) -> bool {
        AnkleSimulation::is_finite(self)
    }
    const PROVIDES_DIRECTIONAL_DERIVATIVE: bool = ankle::DESCRIPTION.provides_directional_derivative;
    fn directional_derivative(&mut self, unknown: &str, knowns: &[&str], seed: &[f64]) -> f64 {
        ankle::directional_derivative(&self.feedthrough_jacobian(), unknown, knowns, seed)
    }
    fn initial_directional_derivative(params: &Params, inputs: &InputSignal<JointInputs>, unknown: &str, knowns: &[&str],
                                      seed: &[f64]) -> Result<f64, SimulationError> {
        Ok(ankle::directional_derivative(&ankle::initial_feedthrough_jacobian(params, inputs)?, unknown, knowns, seed))
    }
}
