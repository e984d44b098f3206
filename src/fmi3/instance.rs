//! One FMI 3.0 instance: what fmi3InstantiateCoSimulation returns as `fmi3Instance`, of
//! either hosted model ([`Hosted`]: the stance model or the ankle actuator, picked by the
//! instantiation token, as fmi2Instantiate picks by the GUID).
//!
//! The work is the shared engine's ([`crate::engine::Engine`]: parameters,
//! inputs, the simulation ([`reflex_sim::simulation::Simulation`] or
//! [`reflex_sim::ankle::AnkleSimulation`]), the stability report, the checks of every value),
//! so both interfaces compute the same numbers from the same calls; this layer adds what
//! FMI 3.0 says differently:
//! * its own state machine ([`super::table`]) beside the engine's, which only knows
//!   "initialized or not";
//! * `fmi3EnterInitializationMode` carries the experiment (tolerance, start, stop time);
//! * typed getters and setters with `nValues` (every variable is a Float64 scalar), and the
//!   independent variable `time`;
//! * inputs are held over a step: FMI 3.0 has no fmi3SetInputDerivatives, so the engine's
//!   input polynomials are the values set (the ankle actuator's delayed reflexes see each
//!   held piece as received, as in the FMI 2 FMU without input derivatives);
//! * the fall (stance model only: the ankle actuator has none) ends fmi3DoStep with fmi3OK, `terminateSimulation = true`, `lastSuccessfulTime`
//!   at the fall, and `earlyReturn = true` where the importer allowed early return (FMI 3.0,
//!   4.2.1: the time reached is `lastSuccessfulTime`; terminateSimulation is one of the
//!   reasons for an early return; without earlyReturnAllowed the FMU may still return
//!   fmi3OK with `lastSuccessfulTime` short of the step's end, as the Reference FMUs do when
//!   their model terminates). fmi3Discard is not used for it: it would mean "the FMU is in the
//!   same state as before the call", which it is not;
//! * an fmi3Error of any function moves the instance to Terminated (FMI 3.0, 2.3.1), from
//!   which fmi3SetFMUState, fmi3Reset and fmi3FreeInstance lead on.

use super::ffi::fmi3Status;
use super::table::{Function, State};
use crate::engine::guard::Standard;
use crate::engine::instance::{Engine, InstanceData, Vocabulary};
use crate::engine::model::{Hosted, Identity};
use crate::engine::{FmiError, Status};
use reflex_sim::model_description3::TIME_VALUE_REFERENCE;
use reflex_sim::simulation::Simulation;
use serde::{Deserialize, Serialize};

/// What an FMU state of the FMI 3 glue keeps: its state-machine state and the engine's data.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "S: Hosted")]
pub struct Data<S: Hosted = Simulation> {
    pub state: State,
    pub engine: InstanceData<S>,
}

impl<S: Hosted> Data<S> {
    /// A decoded state's sense, after its checksum proved its bytes.
    pub fn check_consistent(&self) -> Result<(), String> {
        if !matches!(self.state, State::Instantiated | State::InitializationMode | State::StepMode | State::Terminated) {
            return Err(format!("its instance state {} is one this FMU never enters", self.state));
        }
        self.engine.check_consistent()
    }
}

/// `repr(C)`: the tag ([`Identity::instance_tag`]) comes first, where the exports read it
/// to tell the models apart.
#[repr(C)]
pub struct Instance<S: Hosted = Simulation> {
    pub(crate) tag: u64,
    pub engine: Engine<S>,
    pub state: State,
    /// fmi3InstantiateCoSimulation's earlyReturnAllowed.
    pub early_return_allowed: bool,
}

/// The FMI 3.0 names of what the engine's messages refer to.
pub const VOCABULARY: Vocabulary = Vocabulary {
    setup_experiment: "fmi3EnterInitializationMode",
    exit_initialization_mode: "fmi3ExitInitializationMode",
    terminated: "fmi3DoStep returned terminateSimulation = true",
};

/// What fmi3DoStep hands back besides its status.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepOutcome {
    pub terminate_simulation: bool,
    pub early_return: bool,
    pub last_successful_time: f64,
}

fn check_count(n_values: usize, vrs: &[u32]) -> Result<(), FmiError> {
    if n_values != vrs.len() {
        return Err(FmiError::ValueCount { given: n_values, n_vr: vrs.len() });
    }
    Ok(())
}

impl<S: Hosted> Instance<S> {
    pub fn new(engine: Engine<S>, early_return_allowed: bool) -> Instance<S> {
        Instance { tag: S::FMI3.instance_tag, engine, state: State::Instantiated, early_return_allowed }
    }

    pub fn enter_initialization_mode(&mut self, function: &str, tolerance: Option<f64>, start_time: f64, stop_time: Option<f64>) -> Result<Status, FmiError> {
        let status = self.engine.setup_experiment(function, tolerance, start_time, stop_time)?;
        let status = status.rise(self.engine.enter_initialization_mode(function)?);
        self.state = State::InitializationMode;
        Ok(status)
    }

    pub fn exit_initialization_mode(&mut self, function: &str) -> Result<Status, FmiError> {
        let status = self.engine.exit_initialization_mode(function)?;
        // No event mode (hasEventMode = false): straight to Step Mode (FMI 3.0, 4.2).
        self.state = State::StepMode;
        Ok(status)
    }

    pub fn terminate(&mut self, function: &str) -> Result<Status, FmiError> {
        let status = self.engine.terminate(function)?;
        self.state = State::Terminated;
        Ok(status)
    }

    pub fn reset(&mut self, function: &str) -> Result<Status, FmiError> {
        let status = self.engine.reset(function)?;
        self.state = State::Instantiated;
        Ok(status)
    }

    pub fn get_float64(&mut self, function: &str, vrs: &[u32], values: &mut [f64], n_values: usize) -> Result<Status, FmiError> {
        check_count(n_values, vrs)?;
        if !vrs.contains(&TIME_VALUE_REFERENCE) {
            return self.engine.get_real(function, vrs, values);
        }
        let mut status = Status::Ok;
        for (vr, slot) in vrs.iter().zip(values.iter_mut()) {
            if *vr == TIME_VALUE_REFERENCE {
                *slot = self.engine.data.time;
            } else {
                status = status.rise(self.engine.get_real(function, std::slice::from_ref(vr), std::slice::from_mut(slot))?);
            }
        }
        Ok(status)
    }

    pub fn set_float64(&mut self, function: &str, vrs: &[u32], values: &[f64], n_values: usize) -> Result<Status, FmiError> {
        check_count(n_values, vrs)?;
        if vrs.contains(&TIME_VALUE_REFERENCE) {
            return Err(FmiError::TimeNotSettable { vr: TIME_VALUE_REFERENCE });
        }
        self.engine.set_real(function, vrs, values)
    }

    /// Any typed getter or setter but Float64: there are no such variables.
    pub fn wrong_type(&self, vrs: &[u32], n_values: usize, type_name: &'static str) -> Result<Status, FmiError> {
        check_count(n_values, vrs)?;
        match vrs.first() {
            None => Ok(Status::Ok),
            Some(&vr) if vr == TIME_VALUE_REFERENCE => Err(FmiError::WrongType { name: "time", vr, type_name }),
            Some(&vr) => match S::variables().get(vr as usize) {
                Some(variable) => Err(FmiError::WrongType { name: variable.name, vr, type_name }),
                None => Err(FmiError::UnknownValueReference { vr }),
            },
        }
    }

    pub fn get_output_derivatives(&mut self, vrs: &[u32], orders: &[i32], values: &mut [f64], n_values: usize) -> Result<Status, FmiError> {
        check_count(n_values, vrs)?;
        self.engine.get_real_output_derivatives(vrs, orders, values)
    }

    /// fmi3DoStep: the engine's step; the fall is a successful return at the fall time.
    pub fn do_step(&mut self, communication_point: f64, step: f64, outcome: &mut StepOutcome) -> Result<Status, FmiError> {
        if self.engine.data.terminated {
            return Err(FmiError::TerminateRequested { time: self.engine.data.time });
        }
        match self.engine.do_step(communication_point, step) {
            Ok(status) => {
                *outcome = StepOutcome { terminate_simulation: false, early_return: false, last_successful_time: self.engine.data.time };
                Ok(status)
            }
            Err(FmiError::Fell { time, theta_fall, target, .. }) => {
                *outcome = StepOutcome {
                    terminate_simulation: true,
                    early_return: self.early_return_allowed,
                    last_successful_time: time,
                };
                self.engine.logger.event(|| {
                    format!(
                        "fmi3DoStep: the body fell (|theta| reached theta_fall = {} rad) at t = {} s, before the step's end {} s: terminateSimulation = true, earlyReturn = {}",
                        reflex_model::show_number(theta_fall),
                        reflex_model::show_number(time),
                        reflex_model::show_number(target),
                        self.early_return_allowed
                    )
                });
                Ok(Status::Ok)
            }
            Err(other) => Err(other),
        }
    }

    fn restore(&mut self, saved: &Data<S>) -> Result<Status, FmiError> {
        self.engine.restore_data(&saved.engine);
        self.state = saved.state;
        self.engine.logger.event(|| format!("fmi3SetFMUState: restored to t = {} s in {}", self.engine.data.time, self.state));
        Ok(Status::Ok)
    }
}

/// FMI 3.0 around the engine.
pub enum Fmi3 {}

impl Standard for Fmi3 {
    type Status = fmi3Status;
    type Function = Function;
    type Instance<S: Hosted> = Instance<S>;
    type Saved<S: Hosted> = Data<S>;
    const UNUSABLE: fmi3Status = fmi3Status::fmi3Error;
    const FREE_INSTANCE: Function = Function::FreeInstance;
    const STATE_ARGUMENT: &'static str = "FMUState";
    const SERIALIZED_SIZE: &'static str = "fmi3SerializedFMUStateSize";

    #[inline(always)]
    fn to_c(status: Status) -> fmi3Status {
        match status {
            Status::Ok => fmi3Status::fmi3OK,
            Status::Warning => fmi3Status::fmi3Warning,
            Status::Discard => fmi3Status::fmi3Discard,
            Status::Error => fmi3Status::fmi3Error,
            Status::Fatal => fmi3Status::fmi3Fatal,
        }
    }

    #[inline(always)]
    fn identity<S: Hosted>() -> Identity {
        S::FMI3
    }

    #[inline(always)]
    fn state<S: Hosted>(instance: &Instance<S>) -> State {
        instance.state
    }

    fn engine<S: Hosted>(instance: &Instance<S>) -> &Engine<S> {
        &instance.engine
    }

    /// FMI 3.0, 2.3.1: "If any function called in super state FMU State Setable returns
    /// fmi3Error, the FMU enters state Terminated". FMI 3 knows no discarded step that
    /// leaves the FMU where it was before the call: a step the integrator gave up is an
    /// error (the instance is at the time reached).
    fn fail<S: Hosted>(instance: &mut Instance<S>, error: &FmiError) -> Status {
        instance.state = State::Terminated;
        error.status().rise(Status::Error)
    }

    fn save<S: Hosted>(instance: &Instance<S>) -> Data<S> {
        Data { state: instance.state, engine: instance.engine.snapshot_data() }
    }

    fn restore<S: Hosted>(instance: &mut Instance<S>, saved: &Data<S>) -> Result<Status, FmiError> {
        instance.restore(saved)
    }

    fn check_saved<S: Hosted>(saved: &Data<S>) -> Result<(), String> {
        saved.check_consistent()
    }
}
