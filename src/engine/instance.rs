//! One instance of the engine, of either hosted model ([`Hosted`]): what both standards'
//! instances hold and drive (the FMI 2 component is this engine with its tag; the FMI 3
//! instance adds its own state machine).
//!
//! Everything an instance needs is here, so any number of instances run side by side in
//! one process and in parallel threads (each instance used by one thread at a time, as the
//! standards require); the one structure they share is the registry of live FMU states
//! ([`super::registry`]), which only the FMU-state functions lock.
//!
//! Life of the data:
//! * before initialization ends, parameters and inputs are kept as pending [`Params`] and
//!   [`InputSignal`] (values and input derivatives, all describing the start time); outputs
//!   read in initialization mode are those of the initial state computed from them;
//! * inputs and input derivatives set at a communication point change the input
//!   polynomials as [`reflex_model::input_signal`] says; output derivatives are computed on
//!   request at the current time with the inputs as set;
//! * the end of initialization builds the simulation from them; from then on the
//!   simulation holds parameters, inputs and state, and tunable gains (u, kp, kv, kf) go
//!   through its `set_params`;
//! * the calculated parameters come from the stability analysis ([`super::report`]).
//!   Outputs of the simulation state are never NaN.
//!
//! Each method that logs takes the name of the exported function that called it
//! (`function`), and names other functions of its standard from the instance's
//! [`Vocabulary`], so that every message speaks its importer's standard.

use super::error::{FmiError, Status};
use super::logger::Logger;
use super::model::Hosted;
use super::phase::Phase;
use super::report::CachedReport;
use super::text::{describe_experiment, printable};
use reflex_model::{InputSignal, Params};
use reflex_sim::simulation::{honoured_tolerance, Simulation, SimulationError, SimulationSettings, DEFAULT_MAX_DELAY, DEFAULT_RTOL};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// What the importer said of the experiment (FMI 2 fmi2SetupExperiment, FMI 3
/// fmi3EnterInitializationMode).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Experiment {
    /// \[s\]
    pub start_time: f64,
    /// \[s\]; a step ending after it is refused.
    pub stop_time: Option<f64>,
    /// Relative tolerance for the integrator; [`DEFAULT_RTOL`] when not given.
    pub tolerance: Option<f64>,
}

impl Default for Experiment {
    fn default() -> Self {
        Experiment { start_time: 0.0, stop_time: None, tolerance: None }
    }
}

/// Everything an FMU state captures (see [`super::state`]). The order of the fields is the
/// serialized format's.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "S: Hosted")]
pub struct InstanceData<S: Hosted = Simulation> {
    pub state: Phase,
    pub experiment: Experiment,
    /// Parameters before initialization (afterwards the simulation holds them).
    pub(super) pending_params: Params,
    /// Inputs (values and derivatives) before initialization.
    pub(super) pending_inputs: InputSignal<S::Inputs>,
    pub(super) simulation: Option<S>,
    /// Largest tau this instance allocates history for, \[s\].
    pub(super) max_delay: f64,
    /// Time of the instance: start time, then the end of the last successful step, \[s\].
    pub time: f64,
    /// The last successful time (FMI 2 fmi2LastSuccessfulTime, FMI 3 lastSuccessfulTime), \[s\].
    pub last_successful_time: f64,
    /// The body fell: the run cannot go on.
    pub terminated: bool,
    pub(super) report: Option<CachedReport>,
}

impl<S: Hosted> InstanceData<S> {
    fn new() -> InstanceData<S> {
        InstanceData {
            state: Phase::Instantiated,
            experiment: Experiment::default(),
            pending_params: Params::default(),
            pending_inputs: InputSignal::default(),
            simulation: None,
            max_delay: DEFAULT_MAX_DELAY,
            time: 0.0,
            last_successful_time: 0.0,
            terminated: false,
            report: None,
        }
    }

    /// Checks a decoded state before it replaces a live one: the checksum proves the bytes
    /// are the ones written, this that they make sense.
    pub fn check_consistent(&self) -> Result<(), String> {
        // Only phases an instance can be in: a restored stepInProgress, stepCanceled or
        // fatal would leave an instance on which even freeing a state is illegal (found by
        // fuzzing the deserialization).
        if !self.state.is_ever_entered() {
            return Err(format!("its instance state {} is one this FMU never enters", self.state));
        }
        if !(self.time.is_finite() && self.last_successful_time.is_finite()) {
            return Err("its time is not finite".into());
        }
        if let Some(sim) = &self.simulation {
            sim.params().validate().map_err(|e| e.to_string())?;
            // A NaN solver time or state would pass on to the last successful time and the
            // outputs after the next step (found by fuzzing the deserialization).
            if !sim.is_finite() {
                return Err("its solver time or state is not finite".into());
            }
        }
        Ok(())
    }
}

/// The names a standard gives to the functions that the engine's messages refer to.
#[derive(Debug)]
pub struct Vocabulary {
    /// Where the experiment (start and stop time, tolerance) is given.
    pub setup_experiment: &'static str,
    /// What ends initialization and builds the simulation.
    pub exit_initialization_mode: &'static str,
    /// How the importer learns, after the body fell, that the run is over.
    pub terminated: &'static str,
}

/// The engine of one instance.
pub struct Engine<S: Hosted = Simulation> {
    pub name: String,
    pub logger: Logger,
    /// The directory the resource location names (the model needs no resources).
    pub resource_dir: Option<PathBuf>,
    pub data: InstanceData<S>,
    /// Whether an unavailable calculated parameter of the cached report was explained in
    /// the log: the first explanation is sent whatever the logging settings (a NaN is never
    /// handed back without a word), later ones only where logStatusWarning is on.
    pub(super) unavailable_explained: bool,
    pub(super) words: &'static Vocabulary,
}

/// Whether a communication point equals the instance time up to floating-point jitter:
/// the master may sum its steps (0.1 + 0.2 = 0.30000000000000004) while we do not.
pub fn same_time(given: f64, expected: f64) -> bool {
    let tolerance = 1e-9 * expected.abs().max(1.0) + 4.0 * f64::EPSILON * expected.abs();
    (given - expected).abs() <= tolerance
}

impl<S: Hosted> Engine<S> {
    /// A new instance; the standard made its own checks of the instantiation arguments.
    pub fn new(name: String, logger: Logger, resource_dir: Option<PathBuf>, words: &'static Vocabulary) -> Engine<S> {
        Engine { name, logger, resource_dir, data: InstanceData::new(), unavailable_explained: false, words }
    }

    pub fn set_debug_logging(&mut self, function: &str, on: bool, categories: &[String]) -> Result<Status, FmiError> {
        self.logger.set_debug_logging(on, categories)?;
        self.logger.event(|| {
            let which = if categories.is_empty() { "all categories".to_string() } else { categories.iter().map(|c| printable(c)).collect::<Vec<_>>().join(", ") };
            format!("{function}: debug logging switched {} for {which}", if on { "on" } else { "off" })
        });
        Ok(Status::Ok)
    }

    pub fn setup_experiment(&mut self, function: &str, tolerance: Option<f64>, start_time: f64, stop_time: Option<f64>) -> Result<Status, FmiError> {
        if !start_time.is_finite() {
            return Err(FmiError::InvalidExperiment(format!("startTime = {start_time} is not finite")));
        }
        if let Some(tol) = tolerance {
            if !(tol.is_finite() && tol > 0.0) {
                return Err(FmiError::InvalidExperiment(format!("tolerance = {tol} is not a positive finite number")));
            }
        }
        // Outside [TIGHTEST_TOLERANCE, LOOSEST_TOLERANCE] the error no longer follows the
        // tolerance (crates/sim/src/simulation.rs has the measurements); the integrator is held at the bound.
        let mut status = Status::Ok;
        let tolerance = tolerance.map(|tol| {
            let (used, warning) = honoured_tolerance(&format!("{function}: tolerance"), tol);
            if let Some(warning) = warning {
                status = Status::Warning;
                self.logger.log(Status::Warning, &warning);
            }
            used
        });
        if let Some(stop) = stop_time {
            if !(stop.is_finite() && stop >= start_time) {
                return Err(FmiError::InvalidExperiment(format!(
                    "stopTime = {stop} is not a finite time at or after startTime = {start_time}"
                )));
            }
        }
        self.data.experiment = Experiment { start_time, stop_time, tolerance };
        self.data.time = start_time;
        self.data.last_successful_time = start_time;
        self.logger.event(|| format!("{function}: {}", describe_experiment(start_time, stop_time, tolerance, DEFAULT_RTOL)));
        Ok(status)
    }

    pub fn enter_initialization_mode(&mut self, function: &str) -> Result<Status, FmiError> {
        self.data.state = Phase::InitializationMode;
        self.logger.event(|| format!("{function}: initialization mode"));
        Ok(Status::Ok)
    }

    pub fn exit_initialization_mode(&mut self, function: &str) -> Result<Status, FmiError> {
        let experiment = self.data.experiment;
        let settings = SimulationSettings {
            start_time: experiment.start_time,
            rtol: experiment.tolerance.unwrap_or(DEFAULT_RTOL),
            max_delay: self.data.max_delay,
        };
        let simulation = S::start(self.data.pending_params.clone(), settings, self.data.pending_inputs).map_err(FmiError::Initialization)?;
        self.data.simulation = Some(simulation);
        self.data.time = experiment.start_time;
        self.data.last_successful_time = experiment.start_time;
        self.data.terminated = false;
        self.data.state = Phase::StepComplete;
        self.logger.event(|| format!("{function}: simulation starts at t = {} s", experiment.start_time));
        Ok(Status::Ok)
    }

    pub fn terminate(&mut self, function: &str) -> Result<Status, FmiError> {
        self.data.state = Phase::Terminated;
        self.logger.event(|| format!("{function}: terminated at t = {} s", self.data.time));
        Ok(Status::Ok)
    }

    pub fn reset(&mut self, function: &str) -> Result<Status, FmiError> {
        self.data = InstanceData::new();
        self.unavailable_explained = false;
        self.logger.event(|| format!("{function}: back to instantiated, parameters at their start values"));
        Ok(Status::Ok)
    }

    // Inlined into the exported step function, like Simulation::advance's no-step branch
    // into it: at 1 ms communication steps most calls are checks and a few assignments.
    #[inline]
    pub fn do_step(&mut self, communication_point: f64, step: f64) -> Result<Status, FmiError> {
        if !(step.is_finite() && step > 0.0) {
            return Err(FmiError::InvalidStepSize { step });
        }
        let expected = self.data.time;
        if !same_time(communication_point, expected) {
            return Err(FmiError::CommunicationPointMismatch { given: communication_point, expected });
        }
        // The target as the master computes it, not our time plus the step: no drift
        // between the master's communication points and ours.
        let target = communication_point + step;
        if target <= expected {
            return Err(FmiError::StepBelowTimeResolution { step, time: expected });
        }
        if let Some(stop) = self.data.experiment.stop_time {
            if target > stop && !same_time(target, stop) {
                return Err(FmiError::BeyondStopTime { target, stop, setup: self.words.setup_experiment });
            }
        }
        // ok_or_else: an error built eagerly is dropped again on every call, which showed in
        // the 60 s benchmark's time.
        let simulation = self
            .data
            .simulation
            .as_mut()
            .ok_or_else(|| FmiError::NoSimulation { state: self.data.state.name(), exit: self.words.exit_initialization_mode })?;
        match simulation.advance(target) {
            Ok(()) => {
                self.data.time = target;
                self.data.last_successful_time = target;
                Ok(Status::Ok)
            }
            Err(error) => {
                let time = simulation.time();
                self.data.time = time;
                self.data.last_successful_time = time;
                Err(match error {
                    SimulationError::Fell { time, theta_fall } => {
                        self.data.terminated = true;
                        FmiError::Fell { time, theta_fall, target, terminated: self.words.terminated }
                    }
                    SimulationError::Solver(reason) => FmiError::StepDiscarded { time, target, reason },
                    reason => FmiError::StepFailed { time, target, reason },
                })
            }
        }
    }

    /// The data an FMU state keeps.
    pub fn snapshot_data(&self) -> InstanceData<S> {
        let mut data = self.data.clone();
        // A snapshot may be serialized, which keeps the state, not where to read it.
        if let Some(simulation) = data.simulation.as_mut() {
            simulation.settle_state();
        }
        data
    }

    /// Puts the data of an FMU state back (the logging stays as the importer set it).
    pub fn restore_data(&mut self, data: &InstanceData<S>) {
        self.data = data.clone();
        self.unavailable_explained = false;
    }
}
