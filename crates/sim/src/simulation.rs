//! A stance simulation: the model, its inputs and the DDE solver, stepped from one
//! communication point to the next. This is what the FMU runs; it knows nothing of FMI.
//! The inputs are functions of time ([`InputSignal`]: held values, or Taylor polynomials
//! from input derivatives), evaluated at each stage time of the solver; the time
//! derivatives of the outputs come from [`Simulation::output_derivatives`].
//!
//! # Communication points and the solver's steps
//! The simulation's time is the last communication point; the solver may be ahead of it.
//! While the inputs and gains stay as they are, a communication step does not force the
//! solver to land on its end: the solver steps past it at the size its error control
//! chose ([`Solver::set_stop_time_passing`]) and the state at the communication point is
//! its dense output. At 1 ms communication steps and ~10 ms solver steps this saves most
//! of the steps (BENCHMARKS.md, 'Cost per call'). When an input or gain does change at a communication
//! point the solver is rolled back to it ([`Solver::rollback_to`]: the history after it
//! is dropped, the dense output there becomes the new point). If it also changed at the
//! previous point (a sampled signal, likely to change again), the next communication step
//! lands exactly on its end instead of passing it and being rolled back; after a single
//! change (a held input such as a pulse or a piecewise-constant torque) it passes, as the
//! first step after a change costs a full step either way (measured: 7,176 -> 6,233 steps
//! for 60 s of the benchmark torque, error 1.6e-8 -> 1.2e-8 rad).
//!
//! A fall (|theta| >= theta_fall) is reported at the crossing on the dense output (found by
//! bisection; the solver is rolled back there), not at the end of the step that found it.

pub(crate) mod derivatives;
mod point;
pub use derivatives::MAX_OUTPUT_DERIVATIVE_ORDER;
use point::{Changes, CommunicationPoint};

use reflex_stability::{stability_report, AnalysisError, StabilityReport};
use reflex_dde::{DdeSystem, ErrorScales, Method, Solver, SolverError, SolverOptions, SolverStats};
use reflex_model::linearization::Matrix6;
use reflex_model::rhs::{A_SOL, A_TA, L_SOL, L_TA, OMEGA, THETA};
use reflex_model::{EquilibriumError, InputSignal, Inputs, ParamError, Params, StanceModel, N_STATES, PARAMETERS};
use serde::{Deserialize, Serialize};


/// Values the simulation computes and the FMU reports (outputs and calculated parameters).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reported {
    pub theta: f64,
    pub omega: f64,
    pub a_ta: f64,
    pub a_sol: f64,
    pub l_ce_ta: f64,
    pub l_ce_sol: f64,
    pub f_ta: f64,
    pub f_sol: f64,
    pub m_mus: f64,
    pub lambda_re: f64,
    pub lambda_im: f64,
    pub kp_min: f64,
    pub k_ankle: f64,
}

/// Delays shorter than this \[s\] are integrated with steps longer than the delay
/// ([`SolverOptions::overlap_below`]).
pub const OVERLAP_BELOW: f64 = 1e-3;

/// Loosest relative tolerance the integrator runs at, [-]. Up to it the error follows the
/// tolerance: the reference push's theta is within 0.8 % of its peak at 1e-2, a 0.01 rad
/// start within 1.8 % (`crates/sim/examples/tolerance_table.rs`). Beyond it the steps are held at the
/// delay tau (method of steps) whatever the tolerance: 205-215 steps per 10 s at 3e-2 to
/// 0.1, with errors of 4-6 % after the 0.01 rad start that the tolerance no longer sets.
pub const LOOSEST_TOLERANCE: f64 = 1e-2;

/// Tightest relative tolerance the integrator runs at, [-]. The reference push's theta
/// reaches its rounding floor, ~2e-13 of the peak, at 1e-11 to 1e-12; tighter tolerances
/// only cost steps (1e-13: 1.3 times the steps of 1e-12 for an error 1.5 times the
/// tolerance; 1e-14: 1.6 times, 15 times the tolerance), and far below it the error
/// estimate is rounding noise that ends in a step-size failure (1e-300).
pub const TIGHTEST_TOLERANCE: f64 = 1e-12;

/// The relative tolerance the integrator runs at for a requested positive finite `tol`:
/// `tol` itself within [`TIGHTEST_TOLERANCE`, `LOOSEST_TOLERANCE`], else the bound, with the
/// warning that says why (`name` is how the caller's user knows the tolerance, e.g.
/// "fmi2SetupExperiment: tolerance"). Every door onto the simulation holds it the same way.
pub fn honoured_tolerance(name: &str, tol: f64) -> (f64, Option<String>) {
    if tol > LOOSEST_TOLERANCE {
        let why = format!("{name} {tol} is looser than this model's integrator can honour (above {LOOSEST_TOLERANCE:e} its steps are set by the delay, not by the tolerance); the integrator runs at {LOOSEST_TOLERANCE:e}, errors about 1 % of the motion");
        (LOOSEST_TOLERANCE, Some(why))
    } else if tol < TIGHTEST_TOLERANCE {
        let why = format!("{name} {tol:e} is tighter than double precision resolves for this model (its rounding floor is about 2e-13 of the motion); the integrator runs at {TIGHTEST_TOLERANCE:e}");
        (TIGHTEST_TOLERANCE, Some(why))
    } else {
        (tol, None)
    }
}

/// Default relative tolerance when the importer gives none. With the error weights of
/// [`error_scales`] it costs what 1e-6 cost with weights relative to the values (60 s
/// benchmark: 40,885 right-hand sides vs 40,585) and is more accurate (7.1e-9 rad vs
/// 1.2e-8; the reference push 5.3e-7 of the peak vs 9.8e-7).
pub const DEFAULT_RTOL: f64 = 1e-5;

/// Largest delay an instance allocates history for unless told otherwise, \[s\].
pub const DEFAULT_MAX_DELAY: f64 = 1.0;

/// Why a simulation cannot start or continue.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulationError {
    #[error(transparent)]
    Params(#[from] ParamError),
    #[error(transparent)]
    Equilibrium(#[from] EquilibriumError),
    #[error("tau = {} s exceeds the history this instance allocated ({max_delay} s)", reflex_model::show_number(*.tau))]
    DelayTooLarge { tau: f64, max_delay: f64 },
    #[error("input {name} = {value} is not a finite number")]
    InputNotFinite { name: &'static str, value: f64 },
    #[error("the body fell: |theta| reached theta_fall = {theta_fall} rad at t = {time} s")]
    Fell { time: f64, theta_fall: f64 },
    #[error("integration failed: {0}")]
    Solver(#[from] SolverError),
    #[error("tolerance {0} is not a positive finite number")]
    BadTolerance(f64),
}

/// The stance DDE as the solver sees it: model plus the inputs as functions of time
/// (held, or the Taylor polynomials a master gave through fmi2SetRealInputDerivatives).
pub struct StanceSystem<'a> {
    model: &'a StanceModel,
    inputs: &'a InputSignal,
    /// The inputs when they are held constant (the common case): no polynomial to
    /// evaluate at each stage.
    held: Option<Inputs>,
}

impl<'a> StanceSystem<'a> {
    pub fn new(model: &'a StanceModel, inputs: &'a InputSignal) -> Self {
        StanceSystem { model, inputs, held: inputs.held_value() }
    }

    fn inputs_at(&self, t: f64) -> Inputs {
        self.held.unwrap_or_else(|| self.inputs.at(t))
    }
}

impl DdeSystem<N_STATES> for StanceSystem<'_> {
    fn delay(&self) -> f64 {
        self.model.params.tau
    }
    fn rhs(&self, t: f64, x: &[f64; N_STATES], xd: &[f64; N_STATES]) -> [f64; N_STATES] {
        // Held inputs by reference: copying the Option<Inputs> out cost instructions in
        // every evaluation (BENCHMARKS.md, 'Figures behind code comments').
        match &self.held {
            Some(inputs) => self.model.rhs(x, xd, inputs),
            None => self.model.rhs(x, xd, &self.inputs.at(t)),
        }
    }
    fn jacobian(&self, t: f64, x: &[f64; N_STATES], xd: &[f64; N_STATES]) -> Matrix6 {
        self.model.jacobian_current(x, xd, &self.inputs_at(t))
    }
}

/// Settings fixed at the start of a simulation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimulationSettings {
    pub start_time: f64,
    pub rtol: f64,
    /// Largest delay the history is sized for, \[s\].
    pub max_delay: f64,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        SimulationSettings { start_time: 0.0, rtol: DEFAULT_RTOL, max_delay: DEFAULT_MAX_DELAY }
    }
}

/// A running simulation. `Clone` is a full snapshot (FMU state).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Simulation {
    params: Params,
    settings: SimulationSettings,
    inputs: InputSignal,
    solver: Solver<N_STATES>,
    #[serde(skip)]
    model: Option<StanceModel>,
    fallen_at: Option<f64>,
    /// The last communication point reached, \[s\] (the solver may be ahead of it).
    time: f64,
    /// The state at `time`, stored or on the solver's dense output ([`Self::state`]).
    /// Snapshots are settled ([`Self::settle_state`]): stored as the state alone.
    point: CommunicationPoint,
    /// Whether an input or gain changed at `time` and at the point before.
    changes: Changes,
    /// Outputs at `time`, computed on the first request after a step.
    #[serde(skip)]
    outputs: Option<Reported>,
}

pub(crate) fn solver_options(rtol: f64) -> SolverOptions {
    // A Jacobian serves up to 20 accepted steps (the solver's default is 8): measured on
    // the 60 s benchmark (BENCHMARKS.md, 'The 60 s perturbed-stance experiment'), 20 halves the Jacobian evaluations at the
    // reference gains and in the clonus case for the same or smaller error; much older
    // Jacobians cost more (rejected and shorter steps during clonus) than they save.
    //
    // Method::Auto: near the upright equilibrium the model is only mildly stiff (Jacobian
    // eigenvalues down to ~-47 1/s at kp=50, h*lambda ~ 0.5 at the steps accuracy asks for),
    // where the explicit order-5 DOPRI5 needs a third of the steps and no linear algebra;
    // in clonus and falls a muscle switches off and the problem becomes stiff, where the
    // L-stable Rosenbrock-W method takes over (faster at kp=50 and in clonus, in-process,
    // at comparable error: BENCHMARKS.md, 'Figures behind code comments').
    //
    // Delays below 1 ms (far below the 30-150 ms of the reflex loop) do not cap the step:
    // with h <= tau a delay of 1e-7 s took 1e7 steps per simulated second; the overlapping
    // steps of the solver take the ~100-300 the dynamics need (crates/sim/tests/simulation.rs).
    SolverOptions {
        rtol,
        atol: rtol * 1e-3,
        jacobian_max_age: 20,
        method: Method::Auto,
        overlap_below: OVERLAP_BELOW,
        ..SolverOptions::default()
    }
}

/// The sway the error weights are scaled on, \[rad\]: the model's motions after a push are
/// of this order (the reference push peaks at 1.7e-3 rad).
pub const REFERENCE_SWAY: f64 = 1e-3;

/// Error weights for the stance states: each component's local error is measured against
/// `rtol` times its motion about the equilibrium `centre` plus the motion a sway of
/// [`REFERENCE_SWAY`] causes in it, so that `rtol` means the same for all six. Measured
/// against their values instead (`atol + rtol |x|`), a CE length of 0.094 l_m0 that moves by
/// 3e-4 and an activation of 0.1 that moves by 7e-3 were held 300 and 15 times more
/// loosely than the sway: at rtol 1e-2 the reference push's peak sway was 31 % off.
/// The motion caused by a sway `s`, to first order: `omega ~ s sqrt(c13)` (the
/// gravitational time scale), CE lengths `~ s r / l_m0` (the tendon takes up the rest),
/// activations `~ s r (kp + kv sqrt(c13))` (the reflex), at least `a_min`.
pub(crate) fn error_scales(params: &Params, centre: [f64; N_STATES]) -> ErrorScales<N_STATES> {
    let sway = REFERENCE_SWAY;
    let rate = params.constants().c13.abs().sqrt();
    let length = sway * params.r / params.l_m0;
    let activation = (sway * params.r * (params.kp.abs() + params.kv.abs() * rate)).max(params.a_min);
    let mut nominal = [0.0; N_STATES];
    nominal[THETA] = sway;
    nominal[OMEGA] = sway * rate;
    nominal[L_TA] = length;
    nominal[L_SOL] = length;
    nominal[A_TA] = activation;
    nominal[A_SOL] = activation;
    let mut centre = centre;
    centre[THETA] = 0.0;
    centre[OMEGA] = 0.0;
    ErrorScales::new(nominal, centre)
}

impl Simulation {
    /// Starts at the upright equilibrium for `params` (with `theta_0`, `omega_0`), the
    /// initial state also serving as the constant history before the start time.
    pub fn new(params: Params, settings: SimulationSettings) -> Result<Self, SimulationError> {
        params.validate()?;
        if !(settings.rtol.is_finite() && settings.rtol > 0.0) {
            return Err(SimulationError::BadTolerance(settings.rtol));
        }
        if params.tau > settings.max_delay {
            return Err(SimulationError::DelayTooLarge { tau: params.tau, max_delay: settings.max_delay });
        }
        let model = StanceModel::new(params.clone());
        let equilibrium = model.equilibrium()?;
        let x0 = equilibrium.state(params.theta_0, params.omega_0);
        let mut solver = Solver::new(settings.start_time, x0, settings.max_delay, solver_options(settings.rtol));
        solver.set_error_scales(Some(error_scales(&params, equilibrium.state(0.0, 0.0))));
        Ok(Simulation {
            params,
            settings,
            inputs: InputSignal::held(settings.start_time, Inputs::default()),
            solver,
            model: Some(model),
            fallen_at: None,
            time: settings.start_time,
            point: CommunicationPoint::Settled { state: x0, in_last_step: false },
            changes: Changes { at_time: true, at_previous: false },
            outputs: None,
        })
    }

    fn model(&mut self) -> &StanceModel {
        if self.model.is_none() {
            self.model = Some(StanceModel::new(self.params.clone()));
        }
        self.model.as_ref().expect("just set")
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    pub fn settings(&self) -> &SimulationSettings {
        &self.settings
    }

    /// The inputs at the current time.
    pub fn inputs(&self) -> Inputs {
        self.inputs.at(self.time)
    }

    /// The inputs if they are held constant (no input derivatives in force).
    #[inline]
    pub fn held_inputs(&self) -> Option<Inputs> {
        self.inputs.held_value()
    }

    /// The inputs as functions of time.
    pub fn input_signal(&self) -> &InputSignal {
        &self.inputs
    }

    /// The last communication point reached (or where a fall or solver failure stopped
    /// the simulation), \[s\].
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The state at [`Self::time`].
    pub fn state(&self) -> [f64; N_STATES] {
        match &self.point {
            CommunicationPoint::Settled { state, .. } => *state,
            // Cannot fail: `time` lies in the solver's last step (see the variant); NaN,
            // which every reader refuses, rather than a stale state if that were ever broken.
            CommunicationPoint::OnDenseOutput => self.solver.interpolate(self.time).unwrap_or([f64::NAN; N_STATES]),
        }
    }

    /// Component `index` of [`Self::state`] (bit for bit), computing only that one.
    #[inline]
    pub fn state_component(&self, index: usize) -> f64 {
        match &self.point {
            CommunicationPoint::Settled { state, .. } => state[index],
            CommunicationPoint::OnDenseOutput => self.solver.interpolate_component(self.time, index).unwrap_or(f64::NAN),
        }
    }

    /// Reads the state at [`Self::time`] from the dense output if it has not been yet:
    /// before the solver is rolled back, and for a snapshot that may be serialized.
    pub fn settle_state(&mut self) {
        if matches!(self.point, CommunicationPoint::OnDenseOutput) {
            self.point = CommunicationPoint::Settled { state: self.state(), in_last_step: true };
        }
    }

    /// Whether the communication-point time and state and the solver's own (possibly
    /// ahead) time and state are all finite, and its stored history too: a restored
    /// snapshot must be.
    pub fn is_finite(&self) -> bool {
        let finite = |x: &[f64; N_STATES]| x.iter().all(|v| v.is_finite());
        self.time.is_finite()
            && finite(&self.state())
            && self.solver.t().is_finite()
            && finite(&self.solver.x())
            && self.solver.history_is_finite()
    }

    /// Brings the solver back to the communication point before the right-hand side
    /// changes there (it may have stepped past it), and marks the change.
    fn change_here(&mut self) -> Result<(), SolverError> {
        // Settled first: the rollback drops the dense output the state may be on.
        self.point = CommunicationPoint::Settled { state: self.state(), in_last_step: false };
        self.solver.rollback_to(self.time)?;
        self.solver.mark_discontinuity(self.solver.t());
        self.changes.at_time = true;
        Ok(())
    }

    pub fn solver_stats(&self) -> SolverStats {
        self.solver.stats()
    }

    /// The time the body fell, if it did.
    pub fn fallen_at(&self) -> Option<f64> {
        self.fallen_at
    }

    /// Replaces the inputs, held constant from now on. Non-finite values are refused,
    /// state unchanged.
    pub fn set_inputs(&mut self, inputs: Inputs) -> Result<(), SimulationError> {
        for (name, value) in [("M_p", inputs.m_p), ("M_ext", inputs.m_ext), ("du_ta", inputs.du_ta), ("du_sol", inputs.du_sol)] {
            if !value.is_finite() {
                return Err(SimulationError::InputNotFinite { name, value });
            }
        }
        if self.held_inputs() == Some(inputs) {
            return Ok(());
        }
        self.set_input_signal(InputSignal::held(self.time, inputs))
    }

    /// Replaces the inputs by functions of time from now on (the values before now are
    /// not used). A change of any value or derivative at the current time is a
    /// discontinuity there: the solver returns to it. Non-finite coefficients are refused,
    /// state unchanged.
    pub fn set_input_signal(&mut self, signal: InputSignal) -> Result<(), SimulationError> {
        if !signal.is_finite() {
            let at = signal.at(self.time);
            let (name, value) = [("M_p", at.m_p), ("M_ext", at.m_ext), ("du_ta", at.du_ta), ("du_sol", at.du_sol)]
                .into_iter()
                .find(|(_, v)| !v.is_finite())
                .unwrap_or(("an input derivative", f64::NAN));
            return Err(SimulationError::InputNotFinite { name, value });
        }
        if signal.differs_at(&self.inputs, self.time) {
            self.change_here()?;
        }
        self.inputs = signal;
        Ok(())
    }

    /// Changes tunable parameters (u, kp, kv, kf) mid-run. Any other change is refused.
    /// On error nothing changes.
    pub fn set_params(&mut self, params: Params) -> Result<(), SimulationError> {
        params.validate()?;
        let tunable = || PARAMETERS.iter().filter(|spec| spec.tunable);
        let mut fixed_part = params.clone();
        for spec in tunable() {
            *(spec.field)(&mut fixed_part) = (spec.value)(&self.params);
        }
        if fixed_part != self.params {
            let names: Vec<&str> = tunable().map(|spec| spec.name).collect();
            return Err(SimulationError::Params(ParamError::OutOfRange {
                name: "fixed parameter",
                value: f64::NAN,
                expected: format!("only {} are tunable after initialization", names.join(", ")),
            }));
        }
        if params != self.params {
            let model = StanceModel::new(params.clone());
            // The error weights follow the motion about the new equilibrium (u and kf move
            // it, kp and kv scale the activations' motion); without one the old ones stay.
            let centre = match self.solver.error_scales() {
                Some(old) if params.u == self.params.u && params.kf == self.params.kf => Some(old.centre.into()),
                _ => model.equilibrium().ok().map(|e| e.state(0.0, 0.0)),
            };
            let scales = centre.map(|c| error_scales(&params, c));
            self.change_here()?;
            if let Some(scales) = scales {
                self.solver.set_error_scales(Some(scales));
            }
            self.model = Some(model);
            self.params = params;
            self.outputs = None;
        }
        Ok(())
    }

    /// Integrates to `t_end` with the current inputs. On `Fell` or a solver error the
    /// simulation stays at the last accepted step, whose time [`Self::time`] reports.
    // Inlined: most communication steps of a 1 ms master are the first branch, a few
    // assignments, which the call and the error result's layout would otherwise outweigh.
    #[inline]
    pub fn advance(&mut self, t_end: f64) -> Result<(), SimulationError> {
        let land = self.changes.lands_next();
        if self.fallen_at.is_none() && !land && self.point.in_last_step() && t_end >= self.time && self.solver.t() > t_end {
            // The solver's last step passed t_end and nothing changed since: the
            // communication point is on its dense output, no step to take. Most of the
            // communication steps of a 1 ms master are this (BENCHMARKS.md, 'Cost per call'). Anywhere else
            // (a restored solver further ahead: found by fuzzing fmi2DeSerializeFMUstate) the
            // stepping path reads and checks the state at once.
            self.time = t_end;
            self.point = CommunicationPoint::OnDenseOutput;
            self.changes.moved_on();
            self.outputs = None;
            return Ok(());
        }
        self.advance_by_steps(t_end)
    }

    #[inline(never)]
    fn advance_by_steps(&mut self, t_end: f64) -> Result<(), SimulationError> {
        if let Some(time) = self.fallen_at {
            return Err(SimulationError::Fell { time, theta_fall: self.params.theta_fall });
        }
        let theta_fall = self.params.theta_fall;
        if t_end < self.time {
            return Err(SolverError::StopTimeInPast { time: self.time, stop: t_end }.into());
        }
        let land = self.changes.lands_next();
        // The state at `time` is not settled before the solver moves: every way out of
        // this loop sets time and state anew (the early returns before it leave the solver
        // where it was).
        self.model();
        let system = StanceSystem::new(self.model.as_ref().expect("model built"), &self.inputs);
        if land {
            self.solver.set_stop_time(t_end)?;
        } else {
            self.solver.set_stop_time_passing(t_end)?;
        }
        loop {
            // A fall found by a step that passed the previous communication point is
            // reported by the communication step that reaches it.
            let t_solver = self.solver.t();
            if self.solver.x()[THETA].abs() >= theta_fall && t_solver <= t_end {
                self.fallen_at = Some(t_solver);
                self.stop_at_solver();
                return Err(SimulationError::Fell { time: t_solver, theta_fall });
            }
            if t_solver >= t_end || self.solver.x()[THETA].abs() >= theta_fall {
                break;
            }
            let t_before = self.solver.t();
            match self.solver.step(&system) {
                Ok(reflex_dde::StopReason::StopTime) if self.solver.x()[THETA].abs() < theta_fall => break,
                Ok(_) if self.solver.x()[THETA].abs() >= theta_fall => {
                    // The fall happened inside this step: go back to where |theta| reaches
                    // theta_fall on the dense output, so that the time reported is the
                    // crossing, not the end of a step of up to tau.
                    let t_fall = self.fall_crossing(t_before, theta_fall);
                    if let Err(e) = self.solver.rollback_to(t_fall) {
                        self.stop_at_solver();
                        return Err(e.into());
                    }
                }
                Ok(_) => {}
                Err(e) => {
                    // The simulation stays where the solver is (its last accepted step).
                    self.stop_at_solver();
                    return Err(e.into());
                }
            }
        }
        // At or past t_end (or within rounding of it: the stop test's tolerance).
        self.reach_on_dense_output(t_end)
    }

    /// Makes the solver's current point (its last accepted step) the communication point:
    /// where a fall or a solver failure stops the simulation.
    fn stop_at_solver(&mut self) {
        self.time = self.solver.t();
        // At the end of the solver's last step, not inside it.
        self.point = CommunicationPoint::Settled { state: self.solver.x(), in_last_step: false };
        self.outputs = None;
    }

    /// Makes `t_end` (at or within rounding before the solver's time) the communication
    /// point, its state from the dense output.
    fn reach_on_dense_output(&mut self, t_end: f64) -> Result<(), SimulationError> {
        let x = self.solver.interpolate(t_end.min(self.solver.t()))?;
        if !x.iter().all(|v| v.is_finite()) {
            // Only a damaged restored history can do this; keep the last good point.
            return Err(SolverError::NonFinite { time: t_end }.into());
        }
        self.time = t_end;
        self.point = CommunicationPoint::Settled { state: x, in_last_step: self.solver.last_step_holds(t_end) };
        self.changes.moved_on();
        self.outputs = None;
        Ok(())
    }

    /// The first time in `(t_a, solver time]` where `|theta|` reaches `theta_fall` on the
    /// dense output, to within a few ulps (bisection; `|theta(t_a)| < theta_fall` and the
    /// solver's current point is at or beyond it). At the returned time `|theta| >=
    /// theta_fall`.
    fn fall_crossing(&self, t_a: f64, theta_fall: f64) -> f64 {
        let (mut a, mut b) = (t_a, self.solver.t());
        for _ in 0..200 {
            let mid = 0.5 * (a + b);
            if !(mid > a && mid < b) {
                break;
            }
            match self.solver.interpolate(mid) {
                Ok(x) if x[THETA].abs() >= theta_fall => b = mid,
                Ok(_) => a = mid,
                Err(_) => break,
            }
        }
        b
    }

    /// The outputs that are state components (theta, omega, activations, CE lengths), the
    /// muscle forces and moment left at zero: what a master reading only those needs,
    /// without the four `exp` of the forces per communication step.
    pub fn state_outputs(&self) -> Reported {
        state_reported(self.params.l_m0, &self.state())
    }

    /// Outputs at the current time (calculated parameters left at zero: see
    /// [`Self::stability`]); computed once per communication step.
    pub fn outputs(&mut self) -> Reported {
        if let Some(outputs) = self.outputs {
            return outputs;
        }
        let x = self.state();
        let outputs = reported_at(self.model(), &x);
        self.outputs = Some(outputs);
        outputs
    }

    /// Stability of the upright equilibrium for the current parameters.
    pub fn stability(&self) -> Result<StabilityReport, AnalysisError> {
        stability_report(&self.params)
    }
}

/// Outputs of the state `x` (calculated parameters left at zero): the same expressions
/// whose time derivatives fmi2GetRealOutputDerivatives reports.
fn reported_at(model: &StanceModel, x: &[f64; N_STATES]) -> Reported {
    derivatives::as_reported(derivatives::outputs_of(model, x))
}

/// The outputs that are state components (forces and moment at zero).
fn state_reported(l_m0: f64, x: &[f64; N_STATES]) -> Reported {
    Reported {
        theta: x[THETA],
        omega: x[OMEGA],
        a_ta: x[A_TA],
        a_sol: x[A_SOL],
        l_ce_ta: x[L_TA] * l_m0,
        l_ce_sol: x[L_SOL] * l_m0,
        ..Reported::default()
    }
}

/// Outputs at the initial state that [`Simulation::new`] would start from, without
/// building a solver: what an FMU reports in initialization mode.
pub fn initial_outputs(params: &Params) -> Result<Reported, SimulationError> {
    params.validate()?;
    let model = StanceModel::new(params.clone());
    let x0 = model.equilibrium()?.state(params.theta_0, params.omega_0);
    Ok(reported_at(&model, &x0))
}
