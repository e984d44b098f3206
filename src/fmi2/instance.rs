//! One FMU instance: what fmi2Instantiate returns as `fmi2Component`, of either hosted
//! model ([`Hosted`]: the stance model or the ankle actuator; the code below is the same for
//! both, the model-specific facts come from its simulation and variable table).
//!
//! No global state: everything an instance needs is here, so any number of instances run
//! side by side in one process and in parallel threads (each instance used by one thread
//! at a time, as the standard requires).
//!
//! Life of the data:
//! * before fmi2ExitInitializationMode, parameters and inputs are kept as pending
//!   [`Params`] and [`InputSignal`] (values and input derivatives, all describing the start
//!   time); outputs read in initialization mode are those of the initial state computed
//!   from them ([`reflex_sim::simulation::initial_outputs`]);
//! * inputs (fmi2SetReal) and input derivatives (fmi2SetRealInputDerivatives) at a
//!   communication point change the input polynomials as [`reflex_model::input_signal`]
//!   says; output derivatives (fmi2GetRealOutputDerivatives) are computed on request at
//!   the current time with the inputs as set ([`Simulation::output_derivatives`]);
//! * fmi2ExitInitializationMode builds the [`Simulation`] from them; from then on the
//!   simulation holds parameters, inputs and state, and tunable gains (u, kp, kv, kf) go
//!   through [`Simulation::set_params`];
//! * the calculated parameters (lambda_re, lambda_im, kp_min, K_ankle) come from the
//!   stability analysis, cached for the parameter set it was computed for (so it is
//!   recomputed after a tunable gain changes). Where a value does not exist for a valid
//!   parameter set (no fold gain at u = 0, an excitation on its clip at u = a_min or u = 1,
//!   ...), fmi2GetReal answers NaN with fmi2Warning and the reason in the log: strict
//!   importers read every variable at every output point and stop at fmi2Error, which is
//!   kept for calls that are wrong. Outputs of the simulation state are never NaN.

use super::error::{FmiError, InstantiateError, Status};
use super::ffi::{fmi2Boolean, fmi2CallbackFunctions, fmi2Component, fmi2False, fmi2StatusKind, fmi2True, fmi2Type};
use super::logger::{printable, Category, Logger};
use super::state::FmuState;

/// The snapshot behind an `fmi2FMUstate` of an instance of model `S`.
pub type Snapshot<S = Simulation> = FmuState<InstanceData<S>>;
use super::table::{Function, State};
use reflex_stability::StabilityReport;
use reflex_model::{show_number, InputSignal, ParamError, Params};
use reflex_sim::ankle::AnkleSimulation;
use reflex_sim::cosimulation::CoSimulation;
use reflex_sim::simulation::{Simulation, SimulationError, SimulationSettings, DEFAULT_MAX_DELAY, DEFAULT_RTOL, honoured_tolerance};
use reflex_sim::variables::{Binding, Causality, Reported, Variable};

/// A model this library hosts: the stance model (ReflexStance.fmu) and the ankle actuator
/// (ReflexAnkle.fmu) share every line of the FMI glue, generic over this. One binary
/// serves both FMUs (packed under each modelIdentifier); fmi2Instantiate picks the model
/// by the GUID, and each instance and FMU state carries its model's tag, so a component or
/// state of one model handed to a function expecting the other is refused.
pub trait Hosted: CoSimulation {
    /// The GUID of the model's committed modelDescription.xml.
    const GUID: &'static str;
    /// Marks a live instance of this model (the first field of [`Instance`]).
    const LIVE_TAG: u64;
    /// Marks a live FMU state of this model.
    const STATE_TAG: u64;
}

impl Hosted for Simulation {
    const GUID: &'static str = super::GUID;
    const LIVE_TAG: u64 = LIVE_TAG;
    const STATE_TAG: u64 = super::state::LIVE_TAG;
}

impl Hosted for AnkleSimulation {
    const GUID: &'static str = super::ANKLE_GUID;
    const LIVE_TAG: u64 = 0x5241_4e4b_496e_7374;
    const STATE_TAG: u64 = 0x5241_4e4b_6c69_7665;
}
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
#[serde(bound = "S: Hosted")]
pub struct InstanceData<S: Hosted = Simulation> {
    pub state: State,
    pub experiment: Experiment,
    /// Parameters before initialization (afterwards the simulation holds them).
    pending_params: Params,
    /// Inputs (values and derivatives) before initialization.
    pending_inputs: InputSignal<S::Inputs>,
    simulation: Option<S>,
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

impl<S: Hosted> InstanceData<S> {
    fn new() -> InstanceData<S> {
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

/// `repr(C)`: the tag comes first, where the exports read it to tell the models apart.
#[repr(C)]
pub struct Instance<S: Hosted = Simulation> {
    pub(crate) tag: u64,
    pub name: String,
    pub logger: Logger,
    /// The directory fmuResourceLocation names (the model needs no resources).
    pub resource_dir: Option<PathBuf>,
    pub data: InstanceData<S>,
    /// Whether an unavailable calculated parameter of the cached report was explained in
    /// the log: the first explanation is sent whatever the logging settings (a NaN is never
    /// handed back without a word), later ones only where logStatusWarning is on.
    unavailable_explained: bool,
}

impl<S: Hosted> Drop for Instance<S> {
    fn drop(&mut self) {
        self.tag = 0;
    }
}

/// What `fmuResourceLocation` names. The model reads no resources, so a location is only
/// refused where it cannot be one; where it names no local directory, it is noted.
#[derive(Clone, Debug, PartialEq)]
pub enum ResourceLocation {
    /// NULL or "": the importer gives none (fine, nothing is read).
    NotGiven,
    /// A local directory.
    Directory(PathBuf),
    /// A location this FMU could not read from (another scheme, another host).
    NotLocal,
}

/// The resource directory an instantiation names, for both FMI versions: `argument` is how
/// the importer's user knows the argument (e.g. "fmi2Instantiate: fmuResourceLocation"); a
/// location that names no local directory is accepted with a warning (nothing is read).
pub fn resource_dir_of(location: &str, argument: &str, logger: &Logger) -> Result<Option<PathBuf>, &'static str> {
    Ok(match parse_resource_location(location)? {
        ResourceLocation::Directory(dir) => Some(dir),
        ResourceLocation::NotGiven => None,
        ResourceLocation::NotLocal => {
            logger.log(
                Status::Warning,
                &format!("{argument} '{}' names no local directory; this FMU reads no resources, so it is accepted", printable(location)),
            );
            None
        }
    })
}

/// Reads `fmuResourceLocation` as importers write it: a file URI in any of its forms
/// (`file:///abs`, `file:/abs`, `file://localhost/abs`, the scheme and host in any case,
/// percent-escapes decoded), a plain absolute path (older importers pass one), or NULL / ""
/// when the importer gives none. Refused only what cannot be a location: a relative path
/// (relative to nothing the standard defines), a broken percent-escape.
pub fn parse_resource_location(location: &str) -> Result<ResourceLocation, &'static str> {
    if location.is_empty() {
        return Ok(ResourceLocation::NotGiven);
    }
    let Some((scheme, rest)) = uri_scheme(location) else {
        // A plain path, taken literally (no percent-decoding: '%' may be in a file name).
        return if std::path::Path::new(location).is_absolute() {
            Ok(ResourceLocation::Directory(PathBuf::from(location)))
        } else {
            Err("it is neither a URI (such as file:///abs/path) nor an absolute path, and a relative path has no defined base")
        };
    };
    if !scheme.eq_ignore_ascii_case("file") {
        return Ok(ResourceLocation::NotLocal);
    }
    let path = match rest.strip_prefix("//") {
        Some(authority_and_path) => {
            let (host, path) = authority_and_path.split_at(authority_and_path.find('/').unwrap_or(authority_and_path.len()));
            if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
                return Ok(ResourceLocation::NotLocal);
            }
            if path.is_empty() { "/" } else { path }
        }
        None if rest.starts_with('/') => rest,
        None => return Err("a file URI names an absolute path, but after file: comes a relative one"),
    };
    let mut bytes = Vec::with_capacity(path.len());
    let mut remaining = path.as_bytes();
    while let Some((&b, tail)) = remaining.split_first() {
        if b == b'%' {
            let hex = tail.get(..2).and_then(|h| std::str::from_utf8(h).ok()).ok_or("a percent-escape (%XX) is cut short")?;
            bytes.push(u8::from_str_radix(hex, 16).map_err(|_| "a percent-escape (%XX) is not two hexadecimal digits")?);
            remaining = &tail[2..];
        } else {
            bytes.push(b);
            remaining = tail;
        }
    }
    Ok(ResourceLocation::Directory(local_path(bytes)))
}

/// The scheme of a URI and what follows its colon, or None for a plain path. A single
/// letter before the colon is a Windows drive (C:\...), not a scheme.
fn uri_scheme(location: &str) -> Option<(&str, &str)> {
    let (scheme, rest) = location.split_once(':')?;
    let mut chars = scheme.chars();
    let starts_with_letter = chars.next().is_some_and(|c| c.is_ascii_alphabetic());
    let valid = starts_with_letter && chars.all(|c| c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '.'));
    (valid && scheme.len() > 1).then_some((scheme, rest))
}

/// A decoded file-URI path as a path of this platform: bytes as they are on Unix; on
/// Windows /C:/dir is C:/dir.
fn local_path(bytes: Vec<u8>) -> PathBuf {
    #[cfg(unix)]
    {
        use std::os::unix::ffi::OsStringExt;
        PathBuf::from(std::ffi::OsString::from_vec(bytes))
    }
    #[cfg(not(unix))]
    {
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let is_drive = |t: &str| t.len() >= 3 && t.as_bytes()[0] == b'/' && t.as_bytes()[1].is_ascii_alphabetic() && t.as_bytes()[2] == b':';
        PathBuf::from(if is_drive(&text) { text[1..].to_string() } else { text })
    }
}

/// The checks of fmi2Instantiate and the new instance.
pub fn instantiate(
    name: Option<String>,
    fmu_type: fmi2Type,
    guid: Option<String>,
    resource_location: Option<String>,
    callbacks: &fmi2CallbackFunctions,
    logging_on: bool,
) -> Result<fmi2Component, (Logger, InstantiateError)> {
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
    if guid != super::GUID && guid != super::ANKLE_GUID {
        return Err((logger, InstantiateError::GuidMismatch { given: guid, expected: super::GUID }));
    }
    let location = resource_location.unwrap_or_default();
    let resource_dir = match resource_dir_of(&location, "fmi2Instantiate: fmuResourceLocation", &logger) {
        Ok(dir) => dir,
        Err(reason) => return Err((logger, InstantiateError::BadResourceLocation { location, reason })),
    };
    fn build<S: Hosted>(name: String, logger: Logger, resource_dir: Option<PathBuf>, guid: &str) -> fmi2Component {
        let instance = Box::new(Instance::<S> { tag: S::LIVE_TAG, name, logger, resource_dir, data: InstanceData::new(), unavailable_explained: false });
        instance.logger.event(|| format!("fmi2Instantiate: instance '{}' of {} (GUID {guid}) created", printable(&instance.name), S::MODEL_IDENTIFIER));
        Box::into_raw(instance) as fmi2Component
    }
    Ok(if guid == super::ANKLE_GUID {
        build::<AnkleSimulation>(name, logger, resource_dir, &guid)
    } else {
        build::<Simulation>(name, logger, resource_dir, &guid)
    })
}

/// Whether `variable` is an output computed from the muscle forces (`Simulation::outputs`)
/// rather than a state component (`Simulation::state_outputs`).
fn is_force_output<I>(variable: &Variable<I>) -> bool {
    variable.causality == Causality::Output && variable.state_component.is_none()
}

fn lookup<S: Hosted>(vr: u32) -> Result<&'static Variable<S::Inputs>, FmiError> {
    by_value_reference::<S>(vr).ok_or(FmiError::UnknownValueReference { vr })
}

/// The row of model `S`'s table with value reference `vr`.
#[inline]
fn by_value_reference<S: Hosted>(vr: u32) -> Option<&'static Variable<S::Inputs>> {
    S::variables().get(vr as usize)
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

/// fmi2SetupExperiment's arguments as a sentence.
fn describe_experiment(experiment: &Experiment) -> String {
    let stop = experiment.stop_time.map_or_else(|| "no stop time".to_string(), |t| format!("stop time {} s", show_number(t)));
    let tolerance = experiment
        .tolerance
        .map_or_else(|| format!("default tolerance ({})", show_number(DEFAULT_RTOL)), |t| format!("relative tolerance {}", show_number(t)));
    format!("fmi2SetupExperiment: start time {} s, {stop}, {tolerance}", show_number(experiment.start_time))
}

/// "kp = 50 1/m, kv = 10 s/m" for the values of a fmi2SetReal call.
fn assignments<S: Hosted>(vrs: &[u32], values: &[f64]) -> String {
    let assigned: Vec<String> = vrs
        .iter()
        .zip(values)
        .filter_map(|(&vr, &value)| {
            let variable = by_value_reference::<S>(vr)?;
            let unit = if variable.unit.is_empty() { String::new() } else { format!(" {}", variable.unit) };
            Some(format!("{} = {}{unit}", variable.name, show_number(value)))
        })
        .collect();
    if assigned.is_empty() { "nothing set".to_string() } else { assigned.join(", ") }
}

/// The unit of the `order`-th time derivative of a quantity in `unit`: N.m/s, (rad/s)/s2.
fn per_second_to_the(unit: &str, order: usize) -> String {
    let per = if order == 1 { "s".to_string() } else { format!("s{order}") };
    match unit {
        "" => format!("1/{per}"),
        u if u.contains('/') => format!("({u})/{per}"),
        u => format!("{u}/{per}"),
    }
}

/// Whether a communication point equals the instance time up to floating-point jitter:
/// the master may sum its steps (0.1 + 0.2 = 0.30000000000000004) while we do not.
pub fn same_time(given: f64, expected: f64) -> bool {
    let tolerance = 1e-9 * expected.abs().max(1.0) + 4.0 * f64::EPSILON * expected.abs();
    (given - expected).abs() <= tolerance
}

impl<S: Hosted> Instance<S> {
    /// Parameters in force: the simulation's once it exists, the pending ones before.
    fn params(&self) -> &Params {
        self.data.simulation.as_ref().map(S::params).unwrap_or(&self.data.pending_params)
    }

    /// The inputs as functions of time: the simulation's, or the pending ones.
    fn input_signal(&self) -> InputSignal<S::Inputs> {
        self.data.simulation.as_ref().map(|s| *s.input_signal()).unwrap_or(self.data.pending_inputs)
    }

    /// The inputs now (before initialization: as given for the start).
    fn inputs(&self) -> S::Inputs {
        match &self.data.simulation {
            Some(simulation) => simulation.inputs(),
            None => self.data.pending_inputs.at(self.data.pending_inputs.anchor()),
        }
    }

    /// The communication point at which inputs and their derivatives are set now: the
    /// instance time once simulating; before, "the start", whatever fmi2SetupExperiment
    /// says later (the pending signal's own anchor, relabelled to the start time by
    /// fmi2ExitInitializationMode).
    fn input_time(&self, signal: &InputSignal<S::Inputs>, after_init: bool) -> f64 {
        if after_init && self.data.simulation.is_some() { self.data.time } else { signal.anchor() }
    }

    /// Hands a new input signal to the simulation (after initialization) or keeps it as
    /// pending.
    fn replace_inputs(&mut self, signal: InputSignal<S::Inputs>, after_init: bool) -> Result<(), FmiError> {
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
        self.logger.event(|| {
            let which = if categories.is_empty() { "all categories".to_string() } else { categories.iter().map(|c| printable(c)).collect::<Vec<_>>().join(", ") };
            format!("fmi2SetDebugLogging: debug logging switched {} for {which}", if on { "on" } else { "off" })
        });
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
        // tolerance (crates/sim/src/simulation.rs has the measurements); the integrator is held at the bound.
        let mut status = Status::Ok;
        let tolerance = tolerance.map(|tol| {
            let (used, warning) = honoured_tolerance("fmi2SetupExperiment: tolerance", tol);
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
        self.logger.event(|| describe_experiment(&self.data.experiment));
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
        let simulation = S::start(self.data.pending_params.clone(), settings, self.data.pending_inputs).map_err(FmiError::Initialization)?;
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
        self.unavailable_explained = false;
        self.logger.event(|| "fmi2Reset: back to instantiated, parameters at their start values".into());
        Ok(Status::Ok)
    }

    /// Outputs now: from the simulation, or in initialization mode from the initial state.
    /// Reading only state outputs (theta, omega, ...) skips the muscle forces.
    fn outputs(&mut self, name: &'static str, forces: bool) -> Result<Reported, FmiError> {
        match self.data.simulation.as_mut() {
            Some(simulation) if !forces => Ok(simulation.state_outputs()),
            Some(simulation) => Ok(simulation.outputs()),
            None => S::initial_outputs(&self.data.pending_params, &self.data.pending_inputs)
                .map_err(|e| FmiError::OutputUnavailable { name, reason: e.to_string() }),
        }
    }

    /// The calculated parameters for the parameters in force (cached per parameter set), or
    /// why the analysis has none for them (`Err` inside). Only a parameter set the FMU
    /// would refuse is an error of the call.
    fn calculated_parameters(&mut self, name: &'static str) -> Result<Result<Reported, String>, FmiError> {
        let params = self.params().clone();
        let cached = self.data.report.as_ref().filter(|r| r.params == params);
        let result = match cached {
            Some(report) => report.result.clone(),
            None => {
                params.validate().map_err(|e| FmiError::Analysis { name, reason: e.to_string() })?;
                // Simulation::stability of the stance model: the report of its parameters.
                let computed = reflex_stability::stability_report(&params);
                let result = computed.map(ReportValues::from).map_err(|e| e.to_string());
                self.data.report = Some(CachedReport { params, result: result.clone() });
                self.unavailable_explained = false;
                result
            }
        };
        Ok(result.map(report_as_reported))
    }

    /// Why the calculated parameters in `names` are NaN: the analysis's reason, or for
    /// kp_min alone, why there is no fold gain.
    fn explain_unavailable(&mut self, names: &[&'static str], analysis_failure: Option<&str>) {
        if self.unavailable_explained && !self.logger.is_enabled(Category::StatusWarning) {
            return;
        }
        self.unavailable_explained = true;
        let listed = match names {
            [one] => format!("{one} is"),
            [init @ .., last] => format!("{} and {last} are", init.join(", ")),
            [] => return,
        };
        let message = match analysis_failure {
            Some(reason) => format!(
                "fmi2GetReal: {listed} returned as NaN: the stability analysis has no answer for this parameter set, because {reason}."
            ),
            None => {
                let reason = reflex_stability::ReflexLoop::new(self.params())
                    .and_then(|l| l.fold_kp())
                    .err()
                    .map_or_else(|| "the fold gain is not a finite number".to_string(), |e| e.to_string());
                format!("fmi2GetReal: {listed} returned as NaN: {reason}; lambda_re, lambda_im and K_ankle are available.")
            }
        };
        self.logger.log_always(Status::Warning, &message);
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
            let all_read = vrs.iter().zip(values.iter_mut()).all(|(&vr, slot)| match by_value_reference::<S>(vr) {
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

    /// The error for an output that is not a finite number.
    fn not_finite(&self, variable: &Variable<S::Inputs>, value: f64) -> FmiError {
        FmiError::OutputNotFinite { name: variable.name, value }
    }

    // Inlined (measured, alternating builds): out of line it cost fewer instructions on the
    // 60 s benchmark but more time, and fmi2GetReal(F_ta) was slower (BENCHMARKS.md, 'Fifth
    // round', b5d5105). set_real_general stays out of line: inlined, the benchmark was slower
    // (same round, 'Tried and not kept').
    #[inline]
    fn get_real_general(&mut self, vrs: &[u32], values: &mut [f64]) -> Result<Status, FmiError> {
        // Copied on first use: a master reading outputs every step needs no parameters.
        let mut params: Option<Params> = None;
        let mut inputs = self.inputs();
        let mut outputs: Option<Reported> = None;
        // Whether `outputs` holds the forces too (see [`Self::outputs`]).
        let mut outputs_with_forces = false;
        let mut calculated: Option<Result<Reported, String>> = None;
        // Calculated parameters answered NaN (at most four: no allocation on the way).
        let mut unavailable: [&'static str; 4] = [""; 4];
        let mut n_unavailable = 0;
        for (&vr, slot) in vrs.iter().zip(values.iter_mut()) {
            let variable = lookup::<S>(vr)?;
            let value = match variable.binding {
                Binding::Param(field) => *field(params.get_or_insert_with(|| self.params().clone())),
                Binding::Input(field) => *field(&mut inputs),
                Binding::Reported(field) if variable.causality == Causality::CalculatedParameter => {
                    if calculated.is_none() {
                        calculated = Some(self.calculated_parameters(variable.name)?);
                    }
                    match calculated.as_ref().expect("just computed") {
                        Ok(report) => field(report),
                        Err(_) => f64::NAN,
                    }
                }
                Binding::Reported(field) => {
                    if !outputs_with_forces && is_force_output(variable) {
                        outputs = None;
                        outputs_with_forces = true;
                    }
                    if outputs.is_none() {
                        outputs = Some(self.outputs(variable.name, outputs_with_forces)?);
                    }
                    field(outputs.as_ref().expect("just computed"))
                }
            };
            if variable.causality == Causality::CalculatedParameter && value.is_nan() {
                if !unavailable[..n_unavailable].contains(&variable.name) && n_unavailable < unavailable.len() {
                    unavailable[n_unavailable] = variable.name;
                    n_unavailable += 1;
                }
            } else if !value.is_finite() {
                return Err(self.not_finite(variable, value));
            }
            *slot = value;
        }
        if n_unavailable == 0 {
            return Ok(Status::Ok);
        }
        let analysis_failure = match &calculated {
            Some(Err(reason)) => Some(reason.as_str()),
            _ => None,
        };
        self.explain_unavailable(&unavailable[..n_unavailable], analysis_failure);
        Ok(Status::Warning)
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
                // the copies made the CPU wait for the store: BENCHMARKS.md, 'Third round').
                let unchanged = vrs.iter().zip(values).all(|(&vr, &value)| match by_value_reference::<S>(vr) {
                    Some(Variable { binding: Binding::Input(field), .. }) => *field(&mut current) == value,
                    _ => false,
                });
                if unchanged {
                    self.logger.event(|| format!("fmi2SetReal: {} (unchanged)", assignments::<S>(vrs, values)));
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
        let names = || vrs.iter().filter_map(|&vr| by_value_reference::<S>(vr).map(|v| v.name));
        for (&vr, &value) in vrs.iter().zip(values) {
            let variable = lookup::<S>(vr)?;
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
                    // step resets them: see reflex_model::input_signal.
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
        self.logger.event(|| format!("fmi2SetReal: {}", assignments::<S>(vrs, values)));
        Ok(Status::Ok)
    }

    /// fmi2SetRealInputDerivatives: the `order[k]`-th time derivative of input `vr[k]` at
    /// the current communication point, for the step that starts there (FMI 2.0.4, 4.2.1;
    /// the rules: [`reflex_model::input_signal`]). All or nothing: every entry is checked
    /// (an input, an order from 1 to its `derivative_order`, a finite value) before
    /// anything changes.
    pub fn set_real_input_derivatives(&mut self, vrs: &[u32], orders: &[i32], values: &[f64]) -> Result<Status, FmiError> {
        let after_init = self.data.state == State::StepComplete;
        let mut inputs = self.input_signal();
        let now = self.input_time(&inputs, after_init);
        for ((&vr, &order), &value) in vrs.iter().zip(orders).zip(values) {
            let variable = lookup::<S>(vr)?;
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
            let set: Vec<String> = vrs
                .iter()
                .zip(orders)
                .zip(values)
                .filter_map(|((&vr, &order), &value)| {
                    let variable = by_value_reference::<S>(vr)?;
                    let unit = per_second_to_the(variable.unit, order as usize);
                    Some(format!("derivative of order {order} of {} = {} {unit}", variable.name, show_number(value)))
                })
                .collect();
            format!("fmi2SetRealInputDerivatives: {} at t = {} s", set.join(", "), show_number(now))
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
            let variable = lookup::<S>(vr)?;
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
        // ok_or_else: an error built eagerly was dropped on every call (see
        // BENCHMARKS.md, 'Figures formerly quoted in code comments').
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

    pub fn snapshot(&self) -> Snapshot<S> {
        FmuState::new(self.snapshot_data(), S::GUID, S::STATE_TAG)
    }

    /// The data a snapshot keeps (the FMI 3 glue wraps it with its own state).
    pub fn snapshot_data(&self) -> InstanceData<S> {
        let mut data = self.data.clone();
        // A snapshot may be serialized, which keeps the state, not where to read it.
        if let Some(simulation) = data.simulation.as_mut() {
            simulation.settle_state();
        }
        data
    }

    pub fn restore(&mut self, state: &Snapshot<S>) -> Result<Status, FmiError> {
        self.restore_data(&state.data);
        self.logger.event(|| format!("fmi2SetFMUstate: restored to t = {} s in state {}", self.data.time, self.data.state));
        Ok(Status::Ok)
    }

    /// Puts the data of a snapshot back (the logging stays as the importer set it).
    pub fn restore_data(&mut self, data: &InstanceData<S>) {
        self.data = data.clone();
        self.unavailable_explained = false;
    }

    /// An instance for the FMI 3 glue, which made its own checks of the instantiation
    /// arguments (instantiation token instead of GUID): the same engine, so that both
    /// interfaces compute the same numbers.
    pub fn engine(name: String, logger: Logger, resource_dir: Option<PathBuf>) -> Instance<S> {
        Instance { tag: S::LIVE_TAG, name, logger, resource_dir, data: InstanceData::new(), unavailable_explained: false }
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
    use reflex_model::Inputs;
    use reflex_sim::variables::VARIABLES;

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
