//! One FMU instance: what fmi2Instantiate returns as `fmi2Component`.
//!
//! No global state: everything an instance needs is here, so any number of instances run
//! side by side in one process and in parallel threads (each instance used by one thread
//! at a time, as the standard requires).
//!
//! Life of the data:
//! * before fmi2ExitInitializationMode, parameters and inputs are kept as pending
//!   [`Params`] and [`InputSignal`] (values and input derivatives, all describing the start
//!   time); outputs read in initialization mode are those of the initial state computed
//!   from them ([`crate::simulation::initial_outputs`]);
//! * inputs (fmi2SetReal) and input derivatives (fmi2SetRealInputDerivatives) at a
//!   communication point change the input polynomials as [`crate::model::input_signal`]
//!   says; output derivatives (fmi2GetRealOutputDerivatives) are computed on request at
//!   the current time with the inputs as set ([`Simulation::output_derivatives`]);
//! * fmi2ExitInitializationMode builds the [`Simulation`] from them; from then on the
//!   simulation holds parameters, inputs and state, and tunable gains (u, kp, kv, kf) go
//!   through [`Simulation::set_params`];
//! * the calculated parameters (lambda_re, lambda_im, kp_min, K_ankle) come from the
//!   stability analysis, cached for the parameter set it was computed for (so it is
//!   recomputed after a tunable gain changes). If the analysis fails, reading them is an
//!   fmi2Error with the reason; the other variables still work. A NaN is never returned.

use super::error::{FmiError, InstantiateError, Status};
use super::ffi::{fmi2Boolean, fmi2CallbackFunctions, fmi2False, fmi2StatusKind, fmi2True, fmi2Type};
use super::logger::Logger;
use super::state::FmuState;
use super::table::{Function, State};
use crate::analysis::StabilityReport;
use crate::model::{InputSignal, Inputs, ParamError, Params};
use crate::simulation::{
    initial_outputs, Simulation, SimulationError, SimulationSettings, DEFAULT_MAX_DELAY, DEFAULT_RTOL, LOOSEST_TOLERANCE, TIGHTEST_TOLERANCE,
};
use crate::variables::{by_value_reference, Binding, Causality, Reported, Variable};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// What fmi2SetupExperiment said.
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



/// The stability report as cached (a serde mirror of [`StabilityReport`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
struct ReportValues {
    lambda_re: f64,
    lambda_im: f64,
    kp_min: f64,
    k_ankle: f64,
}

impl From<StabilityReport> for ReportValues {
    fn from(r: StabilityReport) -> Self {
        // No fold gain (saturated reflexes) is kept as NaN, so that the state format stays
        // as it is; fmi2GetReal never hands it back (see `get_real_general`).
        ReportValues { lambda_re: r.lambda_re, lambda_im: r.lambda_im, kp_min: r.kp_min.unwrap_or(f64::NAN), k_ankle: r.k_ankle }
    }
}

/// The report for one parameter set, or why there is none.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct CachedReport {
    params: Params,
    result: Result<ReportValues, String>,
}

/// Everything an FMU state captures (see [`super::state`]).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct InstanceData {
    pub state: State,
    pub experiment: Experiment,
    /// Parameters before initialization (afterwards the simulation holds them).
    pending_params: Params,
    /// Inputs (values and derivatives) before initialization.
    pending_inputs: InputSignal,
    simulation: Option<Simulation>,
    /// Largest tau this instance allocates history for, \[s\].
    max_delay: f64,
    /// Time of the instance: start time, then the end of the last successful step, \[s\].
    pub time: f64,
    /// fmi2GetRealStatus(fmi2LastSuccessfulTime), \[s\].
    pub last_successful_time: f64,
    /// fmi2GetBooleanStatus(fmi2Terminated): the body fell, the run cannot go on.
    pub terminated: bool,
    report: Option<CachedReport>,
}

impl InstanceData {
    fn new() -> InstanceData {
        InstanceData {
            state: State::Instantiated,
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
        // Only states an instance can be in: a restored stepInProgress, stepCanceled or
        // fatal would leave an instance on which even fmi2FreeFMUstate is illegal (found
        // by fuzzing fmi2DeSerializeFMUstate).
        if matches!(self.state, State::StepInProgress | State::StepCanceled | State::Fatal) {
            return Err(format!("its instance state {} is one this FMU never enters", self.state));
        }
        if !(self.time.is_finite() && self.last_successful_time.is_finite()) {
            return Err("its time is not finite".into());
        }
        if let Some(sim) = &self.simulation {
            sim.params().validate().map_err(|e| e.to_string())?;
            // A NaN solver time or state would pass on to fmi2LastSuccessfulTime and the
            // outputs after the next step (found by fuzzing fmi2DeSerializeFMUstate).
            if !sim.is_finite() {
                return Err("its solver time or state is not finite".into());
            }
        }
        Ok(())
    }
}

/// Marks a live instance (best effort against a stale or foreign `fmi2Component`).
pub(crate) const LIVE_TAG: u64 = 0x5253_5449_6e73_7421;

pub struct Instance {
    pub(crate) tag: u64,
    pub name: String,
    pub logger: Logger,
    /// The directory fmuResourceLocation names (the model needs no resources).
    pub resource_dir: Option<PathBuf>,
    pub data: InstanceData,
}

impl Drop for Instance {
    fn drop(&mut self) {
        self.tag = 0;
    }
}

/// Reads `fmuResourceLocation`: `file:///abs`, `file:/abs` and `file://localhost/abs`
/// (percent-escapes decoded); NULL or "" mean no resources.
pub fn parse_resource_location(location: &str) -> Result<Option<PathBuf>, &'static str> {
    if location.is_empty() {
        return Ok(None);
    }
    let path = if let Some(rest) = location.strip_prefix("file://localhost/") {
        format!("/{rest}")
    } else if let Some(rest) = location.strip_prefix("file:///") {
        format!("/{rest}")
    } else if let Some(rest) = location.strip_prefix("file://") {
        let _ = rest;
        return Err("a file URI naming a host other than localhost is not supported");
    } else if let Some(rest) = location.strip_prefix("file:/") {
        format!("/{rest}")
    } else {
        return Err("expected a file URI with an absolute path: file:///abs/path, file:/abs/path or file://localhost/abs/path");
    };
    let mut bytes = Vec::with_capacity(path.len());
    let mut rest = path.as_bytes();
    while let Some((&b, tail)) = rest.split_first() {
        if b == b'%' {
            let hex = tail.get(..2).ok_or("a % escape is cut short")?;
            let text = std::str::from_utf8(hex).map_err(|_| "a % escape is not two hex digits")?;
            bytes.push(u8::from_str_radix(text, 16).map_err(|_| "a % escape is not two hex digits")?);
            rest = &tail[2..];
        } else {
            bytes.push(b);
            rest = tail;
        }
    }
    let decoded = String::from_utf8(bytes).map_err(|_| "the decoded path is not UTF-8")?;
    Ok(Some(PathBuf::from(decoded)))
}

/// The checks of fmi2Instantiate and the new instance.
pub fn instantiate(
    name: Option<String>,
    fmu_type: fmi2Type,
    guid: Option<String>,
    resource_location: Option<String>,
    callbacks: &fmi2CallbackFunctions,
    logging_on: bool,
) -> Result<Box<Instance>, (Logger, InstantiateError)> {
    let logger = Logger::new(callbacks.logger, callbacks.componentEnvironment, name.as_deref().unwrap_or("?"), logging_on);
    let Some(name) = name.filter(|n| !n.is_empty()) else {
        return Err((logger, InstantiateError::MissingInstanceName));
    };
    if fmu_type != fmi2Type::fmi2CoSimulation {
        return Err((logger, InstantiateError::UnsupportedFmuType(fmu_type.0)));
    }
    let Some(guid) = guid else {
        return Err((logger, InstantiateError::MissingGuid));
    };
    if guid != crate::model_description::GUID {
        return Err((logger, InstantiateError::GuidMismatch { given: guid, expected: crate::model_description::GUID }));
    }
    let resource_dir = match resource_location.as_deref().map(parse_resource_location).transpose() {
        Ok(dir) => dir.flatten(),
        Err(reason) => {
            let location = resource_location.unwrap_or_default();
            return Err((logger, InstantiateError::BadResourceLocation { location, reason }));
        }
    };
    let instance = Box::new(Instance { tag: LIVE_TAG, name, logger, resource_dir, data: InstanceData::new() });
    instance.logger.event(|| format!("fmi2Instantiate: instance {:?} of GUID {guid} created", instance.name));
    Ok(instance)
}

/// Whether `variable` is an output computed from the muscle forces (`Simulation::outputs`)
/// rather than a state component (`Simulation::state_outputs`).
fn is_force_output(variable: &Variable) -> bool {
    variable.causality == Causality::Output && variable.state_component.is_none()
}

fn lookup(vr: u32) -> Result<&'static Variable, FmiError> {
    by_value_reference(vr).ok_or(FmiError::UnknownValueReference { vr })
}

fn param_error_name(error: &ParamError) -> &'static str {
    match error {
        ParamError::NotFinite { name, .. } | ParamError::OutOfRange { name, .. } => name,
    }
}

fn report_as_reported(values: ReportValues) -> Reported {
    Reported {
        lambda_re: values.lambda_re,
        lambda_im: values.lambda_im,
        kp_min: values.kp_min,
        k_ankle: values.k_ankle,
        ..Reported::default()
    }
}

/// Whether a communication point equals the instance time up to floating-point jitter:
/// the master may sum its steps (0.1 + 0.2 = 0.30000000000000004) while we do not.
pub fn same_time(given: f64, expected: f64) -> bool {
    let tolerance = 1e-9 * expected.abs().max(1.0) + 4.0 * f64::EPSILON * expected.abs();
    (given - expected).abs() <= tolerance
}

impl Instance {
    /// Parameters in force: the simulation's once it exists, the pending ones before.
    fn params(&self) -> &Params {
        self.data.simulation.as_ref().map(Simulation::params).unwrap_or(&self.data.pending_params)
    }

    /// The inputs as functions of time: the simulation's, or the pending ones.
    fn input_signal(&self) -> InputSignal {
        self.data.simulation.as_ref().map(|s| *s.input_signal()).unwrap_or(self.data.pending_inputs)
    }

    /// The inputs now (before initialization: as given for the start).
    fn inputs(&self) -> Inputs {
        match &self.data.simulation {
            Some(simulation) => simulation.inputs(),
            None => self.data.pending_inputs.at(self.data.pending_inputs.anchor()),
        }
    }

    /// The communication point at which inputs and their derivatives are set now: the
    /// instance time once simulating; before, "the start", whatever fmi2SetupExperiment
    /// says later (the pending signal's own anchor, relabelled to the start time by
    /// fmi2ExitInitializationMode).
    fn input_time(&self, signal: &InputSignal, after_init: bool) -> f64 {
        if after_init && self.data.simulation.is_some() { self.data.time } else { signal.anchor() }
    }

    /// Hands a new input signal to the simulation (after initialization) or keeps it as
    /// pending.
    fn replace_inputs(&mut self, signal: InputSignal, after_init: bool) -> Result<(), FmiError> {
        match self.data.simulation.as_mut().filter(|_| after_init) {
            Some(simulation) => simulation.set_input_signal(signal).map_err(|e| FmiError::InvalidExperiment(e.to_string())),
            None => {
                self.data.pending_inputs = signal;
                Ok(())
            }
        }
    }

    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Result<Status, FmiError> {
        self.logger.set_debug_logging(on, categories)?;
        self.logger.event(|| format!("fmi2SetDebugLogging: logging {} for {categories:?}", if on { "on" } else { "off" }));
        Ok(Status::Ok)
    }

    pub fn setup_experiment(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Result<Status, FmiError> {
        if !start_time.is_finite() {
            return Err(FmiError::InvalidExperiment(format!("startTime = {start_time} is not finite")));
        }
        if let Some(tol) = tolerance {
            if !(tol.is_finite() && tol > 0.0) {
                return Err(FmiError::InvalidExperiment(format!("tolerance = {tol} is not a positive finite number")));
            }
        }
        // Outside [TIGHTEST_TOLERANCE, LOOSEST_TOLERANCE] the error no longer follows the
        // tolerance (src/simulation.rs has the measurements); the integrator is held at the bound.
        let mut status = Status::Ok;
        let tolerance = match tolerance {
            Some(tol) if tol > LOOSEST_TOLERANCE => {
                status = Status::Warning;
                self.logger.log(
                    Status::Warning,
                    &format!("fmi2SetupExperiment: tolerance {tol} is looser than this model's integrator can honour (above {LOOSEST_TOLERANCE:e} its steps are set by the delay, not by the tolerance); the integrator runs at {LOOSEST_TOLERANCE:e}, errors about 1 % of the motion"),
                );
                Some(LOOSEST_TOLERANCE)
            }
            Some(tol) if tol < TIGHTEST_TOLERANCE => {
                status = Status::Warning;
                self.logger.log(
                    Status::Warning,
                    &format!("fmi2SetupExperiment: tolerance {tol:e} is tighter than double precision resolves for this model (its rounding floor is about 2e-13 of the motion); the integrator runs at {TIGHTEST_TOLERANCE:e}"),
                );
                Some(TIGHTEST_TOLERANCE)
            }
            other => other,
        };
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
        self.logger.event(|| format!("fmi2SetupExperiment: {:?}", self.data.experiment));
        Ok(status)
    }

    pub fn enter_initialization_mode(&mut self) -> Result<Status, FmiError> {
        self.data.state = State::InitializationMode;
        self.logger.event(|| "fmi2EnterInitializationMode: initialization mode".into());
        Ok(Status::Ok)
    }

    pub fn exit_initialization_mode(&mut self) -> Result<Status, FmiError> {
        let experiment = self.data.experiment;
        let settings = SimulationSettings {
            start_time: experiment.start_time,
            rtol: experiment.tolerance.unwrap_or(DEFAULT_RTOL),
            max_delay: self.data.max_delay,
        };
        let mut simulation =
            Simulation::new(self.data.pending_params.clone(), settings).map_err(FmiError::Initialization)?;
        simulation.set_input_signal(self.data.pending_inputs.started_at(experiment.start_time)).map_err(FmiError::Initialization)?;
        self.data.simulation = Some(simulation);
        self.data.time = experiment.start_time;
        self.data.last_successful_time = experiment.start_time;
        self.data.terminated = false;
        self.data.state = State::StepComplete;
        self.logger.event(|| format!("fmi2ExitInitializationMode: simulation starts at t = {} s", experiment.start_time));
        Ok(Status::Ok)
    }

    pub fn terminate(&mut self) -> Result<Status, FmiError> {
        self.data.state = State::Terminated;
        self.logger.event(|| format!("fmi2Terminate: terminated at t = {} s", self.data.time));
        Ok(Status::Ok)
    }

    pub fn reset(&mut self) -> Result<Status, FmiError> {
        self.data = InstanceData::new();
        self.logger.event(|| "fmi2Reset: back to instantiated, parameters at their start values".into());
        Ok(Status::Ok)
    }

    /// Outputs now: from the simulation, or in initialization mode from the initial state.
    /// Reading only state outputs (theta, omega, ...) skips the muscle forces.
    fn outputs(&mut self, name: &'static str, forces: bool) -> Result<Reported, FmiError> {
        match self.data.simulation.as_mut() {
            Some(simulation) if !forces => Ok(simulation.state_outputs()),
            Some(simulation) => Ok(simulation.outputs()),
            None => initial_outputs(&self.data.pending_params)
                .map_err(|e| FmiError::OutputUnavailable { name, reason: e.to_string() }),
        }
    }

    /// The calculated parameters for the parameters in force (cached per parameter set).
    fn calculated_parameters(&mut self, name: &'static str) -> Result<Reported, FmiError> {
        let params = self.params().clone();
        let cached = self.data.report.as_ref().filter(|r| r.params == params);
        let result = match cached {
            Some(report) => report.result.clone(),
            None => {
                let computed = match &self.data.simulation {
                    Some(simulation) => simulation.stability(),
                    None => crate::analysis::stability_report(&params),
                };
                let result = computed.map(ReportValues::from).map_err(|e| e.to_string());
                self.data.report = Some(CachedReport { params, result: result.clone() });
                result
            }
        };
        result.map(report_as_reported).map_err(|reason| FmiError::Analysis { name, reason })
    }

    #[inline]
    pub fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<Status, FmiError> {
        // The common case, a master reading state outputs of a running simulation every
        // step: straight from the state, nothing copied. Anything else (or a value that is
        // not finite, to be reported) takes the general path, which sets every value again.
        // Each output read alone: one component of the dense output where the last
        // communication step ended inside a solver step.
        if let Some(simulation) = self.data.simulation.as_ref() {
            let l_m0 = simulation.params().l_m0;
            let all_read = vrs.iter().zip(values.iter_mut()).all(|(&vr, slot)| match by_value_reference(vr) {
                Some(Variable { state_component: Some(component), .. }) => {
                    let value = component.in_si(simulation.state_component(component.index), l_m0);
                    *slot = value;
                    value.is_finite()
                }
                _ => false,
            });
            if all_read {
                return Ok(Status::Ok);
            }
        }
        self.get_real_general(vrs, values)
    }

    /// The error for a value that is not a finite number: for kp_min where the reflexes
    /// cannot act (NaN) the analysis's reason, else the output's name and value.
    fn not_finite(&self, variable: &Variable, value: f64) -> FmiError {
        if variable.causality == Causality::CalculatedParameter && value.is_nan() {
            let reason = crate::analysis::ReflexLoop::new(self.params())
                .and_then(|l| l.fold_kp())
                .err()
                .map_or_else(String::new, |e| e.to_string());
            return FmiError::NoFoldGain { reason };
        }
        FmiError::OutputNotFinite { name: variable.name, value }
    }

    // Inlined (measured, alternating builds): out of line it cost 0.24M fewer instructions
    // on the 60 s benchmark but 0.5 ms more time, and fmi2GetReal(F_ta) 34 instead of 30 ns.
    // set_real_general stays out of line: inlined, the benchmark took 12.2-12.8 ms against
    // 11.1-11.3 ms.
    #[inline]
    fn get_real_general(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<Status, FmiError> {
        // Copied on first use: a master reading outputs every step needs no parameters.
        let mut params: Option<Params> = None;
        let mut inputs = self.inputs();
        let mut outputs: Option<Reported> = None;
        // Whether `outputs` holds the forces too (see [`Self::outputs`]).
        let mut outputs_with_forces = false;
        let mut calculated: Option<Reported> = None;
        for (&vr, slot) in vrs.iter().zip(values.iter_mut()) {
            let variable = lookup(vr)?;
            let value = match variable.binding {
                Binding::Param(field) => *field(params.get_or_insert_with(|| self.params().clone())),
                Binding::Input(field) => *field(&mut inputs),
                Binding::Reported(field) => {
                    let calculated_parameter = variable.causality == Causality::CalculatedParameter;
                    if !calculated_parameter && !outputs_with_forces && is_force_output(variable) {
                        outputs = None;
                        outputs_with_forces = true;
                    }
                    let source = if calculated_parameter { &mut calculated } else { &mut outputs };
                    if source.is_none() {
                        *source = Some(if variable.causality == Causality::CalculatedParameter {
                            self.calculated_parameters(variable.name)?
                        } else {
                            self.outputs(variable.name, outputs_with_forces)?
                        });
                    }
                    field(source.as_ref().expect("just computed"))
                }
            };
            if !value.is_finite() {
                return Err(self.not_finite(variable, value));
            }
            *slot = value;
        }
        Ok(Status::Ok)
    }

    /// Sets all values or none: every value is checked, then the parameter set as a whole
    /// (before initialization only constraints of the variables being set are enforced
    /// here, since a constraint between two parameters, such as l_t < l_m0, may be met by
    /// a later call; fmi2ExitInitializationMode checks the whole set).
    #[inline]
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> Result<Status, FmiError> {
        // The common case, a master setting inputs of a running simulation every step,
        // mostly to the values they already have: checked and compared here, nothing else
        // done when nothing changes. Everything else takes the general path.
        if self.data.state == State::StepComplete {
            // Only for held inputs: setting an input whose derivatives were set earlier
            // resets them (fmi2SetRealInputDerivatives), a change even at the same value.
            if let Some(held) = self.data.simulation.as_ref().and_then(|s| s.held_inputs()) {
                let mut current = held;
                // Each value compared where it is read (writing it into a copy and comparing
                // the copies made the CPU wait for the store: a quarter of the call's time).
                let unchanged = vrs.iter().zip(values).all(|(&vr, &value)| match by_value_reference(vr) {
                    Some(Variable { binding: Binding::Input(field), .. }) => *field(&mut current) == value,
                    _ => false,
                });
                if unchanged {
                    let names = || vrs.iter().filter_map(|&vr| by_value_reference(vr).map(|v| v.name));
                    self.logger.event(|| format!("fmi2SetReal: {:?} = {:?}", names().collect::<Vec<_>>(), &values[..vrs.len().min(values.len())]));
                    return Ok(Status::Ok);
                }
            }
        }
        self.set_real_general(vrs, values)
    }

    #[inline(never)]
    fn set_real_general(&mut self, vrs: &[u32], values: &[f64]) -> Result<Status, FmiError> {
        let after_init = self.data.state == State::StepComplete;
        // Parameters copied on first use: setting an input every step needs no copy.
        let mut params: Option<Params> = None;
        let mut inputs = self.input_signal();
        let now = self.input_time(&inputs, after_init);
        let (mut params_changed, mut inputs_changed) = (false, false);
        // The names of the variables set, looked up again only for messages and checks
        // (no allocation per call).
        let names = || vrs.iter().filter_map(|&vr| by_value_reference(vr).map(|v| v.name));
        for (&vr, &value) in vrs.iter().zip(values) {
            let variable = lookup(vr)?;
            if !value.is_finite() {
                return Err(FmiError::NotFinite { name: variable.name, value });
            }
            match variable.binding {
                Binding::Param(field) => {
                    if after_init && !variable.settable_after_init() {
                        return Err(FmiError::NotTunable { name: variable.name });
                    }
                    *field(params.get_or_insert_with(|| self.params().clone())) = value;
                    params_changed = true;
                }
                Binding::Input(field) => {
                    // A new value at a communication point without derivatives for the
                    // step resets them: see crate::model::input_signal.
                    inputs.set_value(field, now, value);
                    inputs_changed = true;
                }
                Binding::Reported(_) => {
                    let what = match variable.causality {
                        Causality::CalculatedParameter => "a calculated parameter",
                        _ => "an output",
                    };
                    return Err(FmiError::NotSettable { name: variable.name, what });
                }
            }
        }
        if let (true, Some(params)) = (params_changed, params) {
            if params.tau > self.data.max_delay {
                return Err(FmiError::DelayTooLarge { tau: params.tau, max_delay: self.data.max_delay });
            }
            match self.data.simulation.as_mut().filter(|_| after_init) {
                Some(simulation) => simulation.set_params(params).map_err(|e| match e {
                    SimulationError::Params(p) => FmiError::InvalidParameter(p),
                    other => FmiError::InvalidExperiment(other.to_string()),
                })?,
                None => {
                    if let Err(e) = params.validate() {
                        if names().any(|name| name == param_error_name(&e)) {
                            return Err(FmiError::InvalidParameter(e));
                        }
                    }
                    self.data.pending_params = params;
                }
            }
        }
        if inputs_changed {
            self.replace_inputs(inputs, after_init)?;
        }
        self.logger.event(|| format!("fmi2SetReal: {:?} = {:?}", names().collect::<Vec<_>>(), &values[..vrs.len().min(values.len())]));
        Ok(Status::Ok)
    }

    /// fmi2SetRealInputDerivatives: the `order[k]`-th time derivative of input `vr[k]` at
    /// the current communication point, for the step that starts there (FMI 2.0.4, 4.2.1;
    /// the rules: [`crate::model::input_signal`]). All or nothing: every entry is checked
    /// (an input, an order from 1 to its `derivative_order`, a finite value) before
    /// anything changes.
    pub fn set_real_input_derivatives(&mut self, vrs: &[u32], orders: &[i32], values: &[f64]) -> Result<Status, FmiError> {
        let after_init = self.data.state == State::StepComplete;
        let mut inputs = self.input_signal();
        let now = self.input_time(&inputs, after_init);
        for ((&vr, &order), &value) in vrs.iter().zip(orders).zip(values) {
            let variable = lookup(vr)?;
            let Binding::Input(field) = variable.binding else {
                return Err(FmiError::NoDerivatives { name: variable.name, vr, what: "is not an input: only inputs take derivatives" });
            };
            let max = variable.derivative_order;
            if max == 0 {
                return Err(FmiError::NoDerivatives {
                    name: variable.name,
                    vr,
                    what: "is a discrete input, held between communication points: it takes no derivatives (M_ext is the continuous moment input)",
                });
            }
            if !(order >= 1 && order as usize <= max) {
                return Err(FmiError::DerivativeOrder { name: variable.name, order, max });
            }
            if !value.is_finite() {
                return Err(FmiError::NotFinite { name: variable.name, value });
            }
            inputs.set_derivative(field, now, order as usize, value);
        }
        self.replace_inputs(inputs, after_init)?;
        self.logger.event(|| {
            let names: Vec<_> = vrs.iter().filter_map(|&vr| by_value_reference(vr).map(|v| v.name)).collect();
            format!("fmi2SetRealInputDerivatives: {names:?} of orders {:?} = {values:?} at t = {now} s", orders)
        });
        Ok(Status::Ok)
    }

    /// fmi2GetRealOutputDerivatives: the `order[k]`-th time derivative of output `vr[k]` at
    /// the current time (after fmi2DoStep: the end of the step), exact for the model as
    /// integrated ([`Simulation::output_derivatives`]). Checked like fmi2GetReal: an
    /// output, an order from 1 to its `derivative_order`, and never a NaN handed back.
    pub fn get_real_output_derivatives(&mut self, vrs: &[u32], orders: &[i32], values: &mut [f64]) -> Result<Status, FmiError> {
        let mut derivatives = None;
        for ((&vr, &order), slot) in vrs.iter().zip(orders).zip(values.iter_mut()) {
            let variable = lookup(vr)?;
            let (Causality::Output, Binding::Reported(field)) = (variable.causality, variable.binding) else {
                return Err(FmiError::NoDerivatives { name: variable.name, vr, what: "is not an output: only outputs have derivatives to get" });
            };
            let max = variable.derivative_order;
            if !(order >= 1 && order as usize <= max) {
                return Err(FmiError::DerivativeOrder { name: variable.name, order, max });
            }
            if derivatives.is_none() {
                let simulation = self.data.simulation.as_mut().ok_or(FmiError::OutputUnavailable {
                    name: variable.name,
                    reason: "there is no simulation (fmi2ExitInitializationMode did not succeed)".into(),
                })?;
                let computed = simulation
                    .output_derivatives()
                    .map_err(|e| FmiError::OutputUnavailable { name: variable.name, reason: e.to_string() })?;
                derivatives = Some(computed);
            }
            let value = field(&derivatives.as_ref().expect("just computed")[order as usize - 1]);
            if !value.is_finite() {
                return Err(self.not_finite(variable, value));
            }
            *slot = value;
        }
        Ok(Status::Ok)
    }

    /// fmi2Get/SetInteger, Boolean, String: there are no such variables.
    pub fn no_variables_of_type<T>(&self, vrs: &[u32], _values: &[T]) -> Result<Status, FmiError> {
        match vrs.first() {
            Some(&vr) => Err(FmiError::UnknownValueReference { vr }),
            None => Ok(Status::Ok),
        }
    }

    // Inlined into fmi2DoStep, like Simulation::advance's no-step branch into it: at 1 ms
    // communication steps most calls are checks and a few assignments.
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
                return Err(FmiError::BeyondStopTime { target, stop });
            }
        }
        // ok_or_else: an error built eagerly was dropped on every call (8 instructions).
        let simulation = self.data.simulation.as_mut().ok_or_else(|| FmiError::IllegalCall {
            state: self.data.state,
            hint: " (no simulation: fmi2ExitInitializationMode did not succeed)",
        })?;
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
                        FmiError::Fell { time, theta_fall, target }
                    }
                    SimulationError::Solver(reason) => FmiError::StepDiscarded { time, target, reason },
                    reason => FmiError::StepFailed { time, target, reason },
                })
            }
        }
    }

    pub fn snapshot(&self) -> FmuState {
        let mut data = self.data.clone();
        // A snapshot may be serialized, which keeps the state, not where to read it.
        if let Some(simulation) = data.simulation.as_mut() {
            simulation.settle_state();
        }
        FmuState::new(data)
    }

    pub fn restore(&mut self, state: &FmuState) -> Result<Status, FmiError> {
        self.data = state.data.clone();
        self.logger.event(|| format!("fmi2SetFMUstate: restored to t = {} s in state {}", self.data.time, self.data.state));
        Ok(Status::Ok)
    }

    /// fmi2GetRealStatus: only fmi2LastSuccessfulTime is answered.
    pub fn real_status(&self, kind: fmi2StatusKind, value: &mut f64) -> Result<Status, FmiError> {
        if kind != fmi2StatusKind::fmi2LastSuccessfulTime {
            return Err(status_not_available(Function::GetRealStatus, kind));
        }
        *value = self.data.last_successful_time;
        Ok(Status::Ok)
    }

    /// fmi2GetBooleanStatus: only fmi2Terminated (true once the body fell) is answered.
    pub fn boolean_status(&self, kind: fmi2StatusKind, value: &mut fmi2Boolean) -> Result<Status, FmiError> {
        if kind != fmi2StatusKind::fmi2Terminated {
            return Err(status_not_available(Function::GetBooleanStatus, kind));
        }
        *value = if self.data.terminated { fmi2True } else { fmi2False };
        Ok(Status::Ok)
    }
}

/// fmi2Discard for a status the FMU does not provide (as the Reference FMUs answer).
pub fn status_not_available(function: Function, kind: fmi2StatusKind) -> FmiError {
    let name = match kind {
        fmi2StatusKind::fmi2DoStepStatus => "fmi2DoStepStatus",
        fmi2StatusKind::fmi2PendingStatus => "fmi2PendingStatus",
        fmi2StatusKind::fmi2LastSuccessfulTime => "fmi2LastSuccessfulTime",
        fmi2StatusKind::fmi2Terminated => "fmi2Terminated",
        _ => "an unknown status kind",
    };
    let why = match kind {
        fmi2StatusKind::fmi2DoStepStatus | fmi2StatusKind::fmi2PendingStatus => {
            "it is only defined after fmi2DoStep returned fmi2Pending, which this FMU never does"
        }
        fmi2StatusKind::fmi2LastSuccessfulTime => "ask fmi2GetRealStatus",
        fmi2StatusKind::fmi2Terminated => "ask fmi2GetBooleanStatus",
        _ => "the standard defines kinds 0 to 3",
    };
    FmiError::StatusNotAvailable(format!("{name} (kind {}) is not provided by {}: {why}", kind.0, function.name()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::variables::VARIABLES;

    /// The table's state components are what the outputs report (from the state-only
    /// outputs, the full ones and one component alone, bit for bit), at a communication
    /// point inside a solver step and at one it landed on; the other outputs are the
    /// computed forces and moment.
    #[test]
    fn state_outputs_cover_all_outputs_but_the_forces() {
        let mut simulation = Simulation::new(Params::default(), SimulationSettings::default()).unwrap();
        simulation.set_inputs(Inputs { m_p: 10.0, ..Inputs::default() }).unwrap();
        let l_m0 = simulation.params().l_m0;
        for t_end in [0.3, 0.3005, 0.301] {
            simulation.advance(t_end).unwrap();
            let (cheap, full, x) = (simulation.state_outputs(), simulation.outputs(), simulation.state());
            for variable in VARIABLES.iter().filter(|v| v.causality == Causality::Output) {
                let Binding::Reported(field) = variable.binding else { panic!("{} is reported", variable.name) };
                match variable.state_component {
                    Some(component) => {
                        let alone = component.in_si(simulation.state_component(component.index), l_m0);
                        assert_eq!(field(&cheap).to_bits(), field(&full).to_bits(), "{}", variable.name);
                        assert_eq!(alone.to_bits(), field(&full).to_bits(), "{}", variable.name);
                        assert_eq!(component.in_si(x[component.index], l_m0).to_bits(), alone.to_bits(), "{}", variable.name);
                    }
                    None => {
                        assert!(field(&full) != 0.0, "{} is computed", variable.name);
                        assert!(is_force_output(variable));
                    }
                }
            }
        }
        let force_outputs: Vec<&str> = VARIABLES.iter().filter(|v| is_force_output(v)).map(|v| v.name).collect();
        assert_eq!(force_outputs, ["F_ta", "F_sol", "M_mus"]);
        assert!(VARIABLES.iter().filter(|v| v.causality != Causality::Output).all(|v| v.state_component.is_none() && !is_force_output(v)));
    }
}
