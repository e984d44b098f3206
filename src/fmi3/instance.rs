//! One FMI 3.0 instance: what fmi3InstantiateCoSimulation returns as `fmi3Instance`, of
//! either hosted model ([`Hosted3`]: the stance model or the ankle actuator, picked by the
//! instantiation token, as fmi2Instantiate picks by the GUID).
//!
//! The work is the FMI 2 glue's engine ([`crate::fmi2::instance::Instance`]: parameters,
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

use super::table::State;
use crate::fmi2::error::{FmiError, Status};
use crate::fmi2::instance::{resource_dir_of, Instance as Engine, InstanceData};
use crate::fmi2::logger::{printable, Fmi3LogMessage, Logger};
use crate::fmi2::state::FmuState;
use crate::fmi2::instance::Hosted;
use reflex_sim::ankle::AnkleSimulation;
use reflex_sim::model_description3::TIME_VALUE_REFERENCE;
use reflex_sim::simulation::Simulation;
use serde::{Deserialize, Serialize};

/// A model the FMI 3 glue hosts: the FMI 2 glue's [`Hosted`] with its FMI 3 identity.
pub trait Hosted3: Hosted {
    /// The instantiation token of the model's committed FMI 3 modelDescription.
    const TOKEN: &'static str;
    /// Marks a live FMI 3 instance of this model (the first field of [`Instance`]).
    const LIVE_TAG3: u64;
    /// Marks a live FMI 3 FMU state of this model.
    const STATE_TAG3: u64;
}

impl Hosted3 for Simulation {
    const TOKEN: &'static str = super::TOKEN;
    const LIVE_TAG3: u64 = LIVE_TAG;
    const STATE_TAG3: u64 = super::STATE_TAG;
}

impl Hosted3 for AnkleSimulation {
    const TOKEN: &'static str = super::ANKLE_TOKEN;
    const LIVE_TAG3: u64 = 0x5241_4933_496e_7374;
    const STATE_TAG3: u64 = 0x5241_4633_6c69_7665;
}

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

/// The snapshot behind an `fmi3FMUState` of an instance of model `S`.
pub type Snapshot<S = Simulation> = FmuState<Data<S>>;

/// Marks a live FMI 3 instance of the stance model (a different tag from the FMI 2 one: an
/// FMI 2 component passed to an fmi3 function is refused, not misread).
pub(crate) const LIVE_TAG: u64 = 0x5253_4933_496e_7374;

/// `repr(C)`: the tag comes first, where the exports read it to tell the models apart.
#[repr(C)]
pub struct Instance<S: Hosted3 = Simulation> {
    pub(crate) tag: u64,
    pub engine: Engine<S>,
    pub state: State,
    /// fmi3InstantiateCoSimulation's earlyReturnAllowed.
    pub early_return_allowed: bool,
}

impl<S: Hosted3> Drop for Instance<S> {
    fn drop(&mut self) {
        self.tag = 0;
    }
}

/// Why fmi3InstantiateCoSimulation returned NULL.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InstantiateError {
    #[error("argument instanceName is NULL or empty")]
    MissingInstanceName,
    #[error("argument instantiationToken is NULL")]
    MissingToken,
    #[error("instantiationToken '{}' does not match the token of either model this library hosts (ReflexStance {}, ReflexAnkle {}): modelDescription.xml and binary from different builds?", printable(.given), super::TOKEN, super::ANKLE_TOKEN)]
    TokenMismatch { given: String },
    #[error("eventModeUsed = true, but this FMU declares hasEventMode = false (it has no events to handle: the fall ends the run through terminateSimulation)")]
    EventModeNotProvided,
    #[error("{n} required intermediate variables given, but providesIntermediateUpdate is false and no variable has intermediateUpdate = true")]
    IntermediateVariables { n: usize },
    #[error("resourcePath '{}' cannot be a location: {reason}", printable(.location))]
    BadResourceLocation { location: String, reason: &'static str },
    #[error("{what} is not provided: this FMU implements Co-Simulation only")]
    NotCoSimulation { what: &'static str },
    #[error("internal error (a panic, caught): {0}")]
    Panic(String),
}

/// The engine's messages name FMI 2 functions; an FMI 3 importer reads the FMI 3 names.
pub fn reword(message: &str) -> String {
    const RENAMES: [(&str, &str); 12] = [
        ("fmi2SetupExperiment", "fmi3EnterInitializationMode"),
        ("fmi2EnterInitializationMode", "fmi3EnterInitializationMode"),
        ("fmi2ExitInitializationMode", "fmi3ExitInitializationMode"),
        ("fmi2SetRealInputDerivatives", "fmi3SetFloat64"),
        ("fmi2GetRealOutputDerivatives", "fmi3GetOutputDerivatives"),
        ("fmi2SetReal", "fmi3SetFloat64"),
        ("fmi2GetReal", "fmi3GetFloat64"),
        ("fmi2Terminate", "fmi3Terminate"),
        ("fmi2Reset", "fmi3Reset"),
        ("fmi2SetDebugLogging", "fmi3SetDebugLogging"),
        ("fmi2SetFMUstate", "fmi3SetFMUState"),
        ("fmi2Instantiate", "fmi3InstantiateCoSimulation"),
    ];
    if !message.contains("fmi2") {
        return message.to_string();
    }
    RENAMES.iter().fold(message.to_string(), |text, (from, to)| text.replace(from, to))
}

/// The arguments of fmi3InstantiateCoSimulation that this FMU reads.
pub struct Arguments {
    pub name: Option<String>,
    pub token: Option<String>,
    pub resource_path: Option<String>,
    pub logging_on: bool,
    pub event_mode_used: bool,
    pub early_return_allowed: bool,
    pub n_required_intermediate: usize,
    pub environment: *mut std::os::raw::c_void,
    pub log_message: Fmi3LogMessage,
}

/// The checks of fmi3InstantiateCoSimulation and the new instance.
pub fn instantiate(args: Arguments) -> Result<*mut std::os::raw::c_void, (Logger, InstantiateError)> {
    let logger = Logger::new_fmi3(args.log_message, args.environment, args.name.as_deref().unwrap_or("?"), args.logging_on, reword);
    let Some(name) = args.name.filter(|n| !n.trim().is_empty()) else {
        return Err((logger, InstantiateError::MissingInstanceName));
    };
    let Some(token) = args.token else {
        return Err((logger, InstantiateError::MissingToken));
    };
    if token != super::TOKEN && token != super::ANKLE_TOKEN {
        return Err((
            logger,
            InstantiateError::TokenMismatch { given: token },
        ));
    }
    if args.event_mode_used {
        return Err((logger, InstantiateError::EventModeNotProvided));
    }
    if args.n_required_intermediate > 0 {
        return Err((logger, InstantiateError::IntermediateVariables { n: args.n_required_intermediate }));
    }
    let location = args.resource_path.unwrap_or_default();
    let resource_dir = match resource_dir_of(&location, "fmi3InstantiateCoSimulation: resourcePath", &logger) {
        Ok(dir) => dir,
        Err(reason) => return Err((logger, InstantiateError::BadResourceLocation { location, reason })),
    };
    fn build<S: Hosted3>(name: String, logger: Logger, resource_dir: Option<std::path::PathBuf>, early_return_allowed: bool) -> *mut std::os::raw::c_void {
        let engine = Engine::<S>::engine(name, logger, resource_dir);
        engine.logger.event(|| format!("fmi3InstantiateCoSimulation: instance '{}' of {} (token {}) created", printable(&engine.name), S::MODEL_IDENTIFIER, S::TOKEN));
        Box::into_raw(Box::new(Instance::<S> { tag: S::LIVE_TAG3, engine, state: State::Instantiated, early_return_allowed })) as *mut std::os::raw::c_void
    }
    Ok(if token == super::ANKLE_TOKEN {
        build::<AnkleSimulation>(name, logger, resource_dir, args.early_return_allowed)
    } else {
        build::<Simulation>(name, logger, resource_dir, args.early_return_allowed)
    })
}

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

impl<S: Hosted3> Instance<S> {
    pub fn enter_initialization_mode(&mut self, tolerance: Option<f64>, start_time: f64, stop_time: Option<f64>) -> Result<Status, FmiError> {
        let status = self.engine.setup_experiment(tolerance, start_time, stop_time)?;
        let status = status.rise(self.engine.enter_initialization_mode()?);
        self.state = State::InitializationMode;
        Ok(status)
    }

    pub fn exit_initialization_mode(&mut self) -> Result<Status, FmiError> {
        let status = self.engine.exit_initialization_mode()?;
        // No event mode (hasEventMode = false): straight to Step Mode (FMI 3.0, 4.2).
        self.state = State::StepMode;
        Ok(status)
    }

    pub fn terminate(&mut self) -> Result<Status, FmiError> {
        let status = self.engine.terminate()?;
        self.state = State::Terminated;
        Ok(status)
    }

    pub fn reset(&mut self) -> Result<Status, FmiError> {
        let status = self.engine.reset()?;
        self.state = State::Instantiated;
        Ok(status)
    }

    pub fn get_float64(&mut self, vrs: &[u32], values: &mut [f64], n_values: usize) -> Result<Status, FmiError> {
        check_count(n_values, vrs)?;
        if !vrs.contains(&TIME_VALUE_REFERENCE) {
            return self.engine.get_real(vrs, values);
        }
        let mut status = Status::Ok;
        for (vr, slot) in vrs.iter().zip(values.iter_mut()) {
            if *vr == TIME_VALUE_REFERENCE {
                *slot = self.engine.data.time;
            } else {
                status = status.rise(self.engine.get_real(std::slice::from_ref(vr), std::slice::from_mut(slot))?);
            }
        }
        Ok(status)
    }

    pub fn set_float64(&mut self, vrs: &[u32], values: &[f64], n_values: usize) -> Result<Status, FmiError> {
        check_count(n_values, vrs)?;
        if vrs.contains(&TIME_VALUE_REFERENCE) {
            return Err(FmiError::TimeNotSettable { vr: TIME_VALUE_REFERENCE });
        }
        self.engine.set_real(vrs, values)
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
            Err(FmiError::Fell { time, theta_fall, target }) => {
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

    pub fn snapshot(&self) -> Snapshot<S> {
        FmuState::new(Data { state: self.state, engine: self.engine.snapshot_data() }, S::TOKEN, S::STATE_TAG3)
    }

    pub fn restore(&mut self, state: &Snapshot<S>) -> Result<Status, FmiError> {
        self.engine.restore_data(&state.data.engine);
        self.state = state.data.state;
        self.engine.logger.event(|| format!("fmi3SetFMUState: restored to t = {} s in {}", self.engine.data.time, self.state));
        Ok(Status::Ok)
    }
}
