//! The ankle actuator (ReflexAnkle.fmu) stepped between communication points: the muscles
//! of [`reflex_model::actuator`] driven by a body model's joint angle and velocity.
//!
//! # Contract
//! * Inputs `theta` \[rad\], `omega` \[rad/s\] (continuous, with derivatives up to order 2),
//!   `du_ta`, `du_sol` [-] (as in the stance FMU): each a Taylor polynomial about the
//!   communication point it was set at ([`reflex_model::input_signal`]; a value without
//!   derivatives is held over the step).
//! * The received pieces are kept, each with the time it took over, for as long as the
//!   delay reaches back ([`AnkleSimulation`]'s `pieces`, part of the FMU state and of its
//!   serialization): the reflexes at `t` read `theta`, `omega` of the piece in force at
//!   `t - tau`. Before the start time the inputs are constant at their start values.
//! * A change of a piece at a communication point `t_c` is declared to the solver as a
//!   discontinuity there (it adds `t_c + k tau`, where the delayed inputs jump or kink).
//!   Every communication step ends on a solver step (the inputs of a coupled body change
//!   at every point).
//! * The outputs at `t_c` are those of the muscle state at `t_c` with the inputs in force:
//!   `fmi2GetReal` after `fmi2SetReal(theta)` at the same point returns the forces and
//!   moment for the new angle (the tendon lengths depend on it at once; declared in
//!   ModelStructure).
//! * Initial state: each muscle at isometric rest at the start `theta` (omega = 0), the
//!   constant history before the start.

use crate::simulation::derivatives::{as_reported, outputs_of};
use crate::simulation::{error_scales, solver_options, Reported, SimulationError, SimulationSettings, MAX_OUTPUT_DERIVATIVE_ORDER};
use crate::variables::{input, parameter_row, reported, Binding, Causality, StateComponent, Variability, Variable};
use reflex_dde::{DdeSystem, Solver, SolverError};
use reflex_model::linearization::Matrix6;
use reflex_model::rhs::{A_SOL, A_TA, L_SOL, L_TA, OMEGA, THETA};
use reflex_model::time_derivatives::curve;
use reflex_model::{AnkleActuator, InputSignal, JointInputs, ParamError, Params, StanceModel, N_STATES, PARAMETERS};
use reflex_model::actuator::{FeedthroughJacobian, FEEDTHROUGH_INPUTS, FEEDTHROUGH_OUTPUTS};
use serde::{Deserialize, Serialize};

/// The model identifier (and file name) of the ankle actuator FMU.
pub const MODEL_IDENTIFIER: &str = "ReflexAnkle";

/// One received input polynomial and the time it took over, \[s\].
pub type Piece = (f64, InputSignal<JointInputs>);

/// The inputs at `t` from the received pieces (sorted by start): the piece in force at `t`
/// (the last one starting at or before it), or before the first piece its start value.
/// `order` 0 is the value, 1 and 2 the derivatives (zero before the first piece).
pub fn joint_at(pieces: &[Piece], t: f64, order: usize) -> JointInputs {
    let after = pieces.partition_point(|(start, _)| *start <= t);
    match after {
        0 => {
            let (start, first) = &pieces[0];
            if order == 0 { first.at(*start) } else { JointInputs::default() }
        }
        k => pieces[k - 1].1.derivative_at(order, t),
    }
}

/// The actuator DDE as the solver sees it.
struct AnkleSystem<'a> {
    actuator: &'a AnkleActuator,
    pieces: &'a [Piece],
    tau: f64,
}

impl AnkleSystem<'_> {
    fn inputs(&self, t: f64) -> (JointInputs, [f64; 2]) {
        let now = joint_at(self.pieces, t, 0);
        let delayed = joint_at(self.pieces, t - self.tau, 0);
        (now, [delayed.theta, delayed.omega])
    }
}

impl DdeSystem<N_STATES> for AnkleSystem<'_> {
    fn delay(&self) -> f64 {
        self.tau
    }
    fn rhs(&self, t: f64, x: &[f64; N_STATES], xd: &[f64; N_STATES]) -> [f64; N_STATES] {
        let (now, delayed) = self.inputs(t);
        self.actuator.rhs(x, xd, [now.theta, now.omega, now.du_ta, now.du_sol], delayed)
    }
    fn jacobian(&self, t: f64, x: &[f64; N_STATES], xd: &[f64; N_STATES]) -> Matrix6 {
        let (now, delayed) = self.inputs(t);
        self.actuator.jacobian(x, xd, &now, delayed)
    }
}

/// A running actuator simulation. `Clone` is a full snapshot (FMU state).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AnkleSimulation {
    params: Params,
    settings: SimulationSettings,
    /// The inputs received, oldest first; the last is in force now.
    pieces: Vec<Piece>,
    solver: Solver<N_STATES>,
    #[serde(skip)]
    actuator: Option<AnkleActuator>,
    /// The last communication point reached, \[s\] (the solver is there).
    time: f64,
    /// The state at `time` (its joint components: the inputs in force at `time`).
    state: [f64; N_STATES],
}

impl AnkleSimulation {
    /// Starts with the inputs `inputs` (taken at the start time) and both muscles at
    /// isometric rest at their `theta`.
    pub fn new(params: Params, settings: SimulationSettings, inputs: InputSignal<JointInputs>) -> Result<Self, SimulationError> {
        params.validate()?;
        if !(settings.rtol.is_finite() && settings.rtol > 0.0) {
            return Err(SimulationError::BadTolerance(settings.rtol));
        }
        if params.tau > settings.max_delay {
            return Err(SimulationError::DelayTooLarge { tau: params.tau, max_delay: settings.max_delay });
        }
        let inputs = inputs.started_at(settings.start_time);
        check_finite(&inputs)?;
        let start = inputs.at(settings.start_time);
        let actuator = AnkleActuator::new(StanceModel::new(params.clone()));
        let x0 = actuator.rest_state(start.theta, 0.0)?;
        let mut solver = Solver::new(settings.start_time, x0, settings.max_delay, solver_options(settings.rtol));
        solver.set_error_scales(Some(error_scales(&params, actuator.rest_state(0.0, 0.0)?)));
        let mut simulation = AnkleSimulation {
            params,
            settings,
            pieces: vec![(settings.start_time, inputs)],
            solver,
            actuator: Some(actuator),
            time: settings.start_time,
            state: x0,
        };
        simulation.state = simulation.state_with_inputs(x0);
        Ok(simulation)
    }

    fn actuator(&mut self) -> &AnkleActuator {
        if self.actuator.is_none() {
            self.actuator = Some(AnkleActuator::new(StanceModel::new(self.params.clone())));
        }
        self.actuator.as_ref().expect("just set")
    }

    /// `x` with its joint components set to the inputs in force at `time`.
    fn state_with_inputs(&self, mut x: [f64; N_STATES]) -> [f64; N_STATES] {
        let now = self.inputs();
        x[THETA] = now.theta;
        x[OMEGA] = now.omega;
        x
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    pub fn settings(&self) -> &SimulationSettings {
        &self.settings
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// The inputs in force as functions of time.
    pub fn input_signal(&self) -> &InputSignal<JointInputs> {
        &self.pieces.last().expect("there is always a piece").1
    }

    /// The inputs at [`Self::time`].
    pub fn inputs(&self) -> JointInputs {
        self.input_signal().at(self.time)
    }

    /// The received pieces still reached by the delay, oldest first.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// The state at [`Self::time`] (joint components: the inputs).
    pub fn state(&self) -> [f64; N_STATES] {
        self.state
    }

    /// Replaces the inputs by `signal` from now on. A change at the current time is a
    /// discontinuity there. Non-finite coefficients are refused, nothing changed.
    pub fn set_input_signal(&mut self, signal: InputSignal<JointInputs>) -> Result<(), SimulationError> {
        check_finite(&signal)?;
        if !signal.differs_at(self.input_signal(), self.time) {
            return Ok(());
        }
        self.solver.rollback_to(self.time)?;
        self.solver.mark_discontinuity(self.time);
        let last = self.pieces.last_mut().expect("there is always a piece");
        if last.0 == self.time {
            // A second call at the same point (a value, then its derivatives) refines it.
            last.1 = signal;
        } else {
            self.pieces.push((self.time, signal));
        }
        // Pieces that ended before the oldest time the delay can reach are not needed.
        let oldest_needed = self.time - self.params.tau;
        let first_kept = self.pieces.partition_point(|(start, _)| *start <= oldest_needed).saturating_sub(1);
        self.pieces.drain(..first_kept);
        self.state = self.state_with_inputs(self.state);
        Ok(())
    }

    /// Changes tunable parameters (u, kp, kv, kf) mid-run; any other change is refused.
    pub fn set_params(&mut self, params: Params) -> Result<(), SimulationError> {
        params.validate()?;
        let mut fixed_part = params.clone();
        for spec in PARAMETERS.iter().filter(|spec| spec.tunable) {
            *(spec.field)(&mut fixed_part) = (spec.value)(&self.params);
        }
        if fixed_part != self.params {
            let names: Vec<&str> = PARAMETERS.iter().filter(|spec| spec.tunable).map(|spec| spec.name).collect();
            return Err(SimulationError::Params(ParamError::OutOfRange {
                name: "fixed parameter",
                value: f64::NAN,
                expected: format!("only {} are tunable after initialization", names.join(", ")),
            }));
        }
        if params != self.params {
            self.solver.rollback_to(self.time)?;
            self.solver.mark_discontinuity(self.time);
            self.actuator = Some(AnkleActuator::new(StanceModel::new(params.clone())));
            self.params = params;
        }
        Ok(())
    }

    /// Integrates to `t_end`, landing on it. On a solver error the simulation stays at
    /// its last accepted step.
    pub fn advance(&mut self, t_end: f64) -> Result<(), SimulationError> {
        if t_end < self.time {
            return Err(SolverError::StopTimeInPast { time: self.time, stop: t_end }.into());
        }
        self.actuator();
        let system = AnkleSystem { actuator: self.actuator.as_ref().expect("built"), pieces: &self.pieces, tau: self.params.tau };
        self.solver.set_stop_time(t_end)?;
        loop {
            match self.solver.step(&system) {
                Ok(reflex_dde::StopReason::StopTime) => break,
                Ok(_) => {}
                Err(e) => {
                    self.time = self.solver.t();
                    self.state = self.state_with_inputs(self.solver.x());
                    return Err(e.into());
                }
            }
        }
        self.time = t_end;
        self.state = self.state_with_inputs(self.solver.x());
        Ok(())
    }

    /// The outputs now (forces and moment with the inputs in force).
    pub fn outputs(&mut self) -> Reported {
        let x = self.state;
        as_reported(outputs_of(&self.actuator().model, &x))
    }

    /// The outputs that are state components (activations, CE lengths).
    pub fn state_outputs(&self) -> Reported {
        let (x, l_m0) = (self.state, self.params.l_m0);
        Reported { a_ta: x[A_TA], a_sol: x[A_SOL], l_ce_ta: x[L_TA] * l_m0, l_ce_sol: x[L_SOL] * l_m0, ..Reported::default() }
    }

    /// `[x', x'']` now, exact (the joint rows: the inputs' own derivatives).
    pub fn state_time_derivatives(&mut self) -> Result<[[f64; N_STATES]; 2], SimulationError> {
        let (t, tau, x) = (self.time, self.params.tau, self.state);
        let signal = *self.input_signal();
        let (now, now_dot, now_ddot) = (signal.at(t), signal.derivative_at(1, t), signal.derivative_at(2, t));
        let mut xd = self.solver.interpolate(t - tau)?;
        let mut xd_dot = self.solver.interpolate_derivative(t - tau)?;
        let (delayed, delayed_dot) = (joint_at(&self.pieces, t - tau, 0), joint_at(&self.pieces, t - tau, 1));
        xd[THETA] = delayed.theta;
        xd[OMEGA] = delayed.omega;
        xd_dot[THETA] = delayed_dot.theta;
        xd_dot[OMEGA] = delayed_dot.omega;
        let derivatives = self.actuator().state_time_derivatives(&x, &xd, &xd_dot, &now, &now_dot, [now_ddot.theta, now_ddot.omega]);
        if !derivatives.iter().flatten().all(|v| v.is_finite()) {
            return Err(SolverError::NonFinite { time: t }.into());
        }
        Ok(derivatives)
    }

    /// First and second time derivatives of the outputs now.
    pub fn output_derivatives(&mut self) -> Result<[Reported; MAX_OUTPUT_DERIVATIVE_ORDER], SimulationError> {
        let [dx, ddx] = self.state_time_derivatives()?;
        let x = self.state;
        let outputs = outputs_of(&self.actuator().model, &curve(&x, &dx, &ddx));
        Ok([as_reported(outputs.map(|g| g.v1)), as_reported(outputs.map(|g| g.v2))])
    }

    /// The outputs' slopes in `theta` and `omega` now, the muscle states held
    /// ([`FeedthroughJacobian`]: what fmi2/fmi3GetDirectionalDerivative return).
    pub fn feedthrough_jacobian(&mut self) -> FeedthroughJacobian {
        let (x, now) = (self.state, self.inputs());
        self.actuator().feedthrough_jacobian(&x, now.theta, now.omega)
    }

    /// Whether times, state and history are finite (a restored snapshot must be).
    pub fn is_finite(&self) -> bool {
        let finite = |x: &[f64; N_STATES]| x.iter().all(|v| v.is_finite());
        self.time.is_finite()
            && finite(&self.state)
            && self.solver.t().is_finite()
            && finite(&self.solver.x())
            && self.solver.history_is_finite()
            && !self.pieces.is_empty()
            && self.pieces.iter().all(|(start, signal)| start.is_finite() && signal.is_finite())
    }
}

fn check_finite(signal: &InputSignal<JointInputs>) -> Result<(), SimulationError> {
    if signal.is_finite() {
        return Ok(());
    }
    let at = signal.at(signal.anchor());
    let (name, value) = [("theta", at.theta), ("omega", at.omega), ("du_ta", at.du_ta), ("du_sol", at.du_sol)]
        .into_iter()
        .find(|(_, v)| !v.is_finite())
        .unwrap_or(("an input derivative", f64::NAN));
    Err(SimulationError::InputNotFinite { name, value })
}

/// Outputs at the initial state [`AnkleSimulation::new`] would start from (what the FMU
/// reports in initialization mode).
pub fn initial_outputs(params: &Params, inputs: &InputSignal<JointInputs>) -> Result<Reported, SimulationError> {
    params.validate()?;
    let start = inputs.at(inputs.anchor());
    let actuator = AnkleActuator::new(StanceModel::new(params.clone()));
    let x = actuator.rest_state(start.theta, start.omega)?;
    Ok(as_reported(outputs_of(&actuator.model, &x)))
}

/// [`FeedthroughJacobian`] at the initial state [`AnkleSimulation::new`] would start from
/// (initialization mode), the muscle states held at their rest for the angle set.
pub fn initial_feedthrough_jacobian(params: &Params, inputs: &InputSignal<JointInputs>) -> Result<FeedthroughJacobian, SimulationError> {
    params.validate()?;
    let start = inputs.at(inputs.anchor());
    let actuator = AnkleActuator::new(StanceModel::new(params.clone()));
    let x = actuator.rest_state(start.theta, start.omega)?;
    Ok(actuator.feedthrough_jacobian(&x, start.theta, start.omega))
}

/// `sum_j d(unknown)/d(known_j) seed_j` from `jacobian`, by variable name: zero for an
/// unknown without direct feedthrough or a known it does not depend on at once.
pub fn directional_derivative(jacobian: &FeedthroughJacobian, unknown: &str, knowns: &[&str], seed: &[f64]) -> f64 {
    let Some(row) = FEEDTHROUGH_OUTPUTS.iter().position(|n| *n == unknown) else { return 0.0 };
    knowns
        .iter()
        .zip(seed)
        .filter_map(|(known, s)| FEEDTHROUGH_INPUTS.iter().position(|n| n == known).map(|col| jacobian[row][col] * s))
        .sum()
}

/// The rows after the parameters.
const NON_PARAMETER_ROWS: &[Variable<JointInputs>] = &[
    input!("theta", theta, Continuous, "rad", "Ankle angle of the body model, forward positive (the stance model's convention); continuous: held over a communication step, or following the Taylor polynomial of the derivatives a master sets with fmi2SetRealInputDerivatives (FMI 2.0; FMI 3.0 holds it)"),
    input!("omega", omega, Continuous, "rad/s", "Angular velocity of the body about the ankle; continuous: held over a communication step, or following the Taylor polynomial of the derivatives a master sets with fmi2SetRealInputDerivatives (FMI 2.0; FMI 3.0 holds it)"),
    input!("du_ta", du_ta, Continuous, "", "Neural input fluctuation added to u of the tibialis anterior"),
    input!("du_sol", du_sol, Continuous, "", "Neural input fluctuation added to u of the soleus"),
    reported!("M_mus", m_mus, Output, Continuous, "N.m", "", "Net muscle moment of both legs about the ankle, positive tilts forward: apply it to the body", None, &["theta"]),
    reported!("F_ta", f_ta, Output, Continuous, "N", "", "SE force of the tibialis anterior of one leg", None, &["theta"]),
    reported!("F_sol", f_sol, Output, Continuous, "N", "", "SE force of the soleus of one leg", None, &["theta"]),
    reported!("a_ta", a_ta, Output, Continuous, "", "", "Active state of the tibialis anterior", Some(StateComponent { index: A_TA, times_l_m0: false })),
    reported!("a_sol", a_sol, Output, Continuous, "", "", "Active state of the soleus", Some(StateComponent { index: A_SOL, times_l_m0: false })),
    reported!("l_ce_ta", l_ce_ta, Output, Continuous, "m", "mm", "CE length of the tibialis anterior", Some(StateComponent { index: L_TA, times_l_m0: true })),
    reported!("l_ce_sol", l_ce_sol, Output, Continuous, "m", "mm", "CE length of the soleus", Some(StateComponent { index: L_SOL, times_l_m0: true })),
];

const N_PARAMETERS: usize = {
    let mut n = 0;
    let mut i = 0;
    while i < PARAMETERS.len() {
        if is_actuator_parameter_const(PARAMETERS[i].name) {
            n += 1;
        }
        i += 1;
    }
    n
};

const N_VARIABLES: usize = N_PARAMETERS + NON_PARAMETER_ROWS.len();

/// [`reflex_model::actuator::is_actuator_parameter`] in a const context (a test checks
/// that the two agree).
const fn is_actuator_parameter_const(name: &str) -> bool {
    let body = reflex_model::actuator::BODY_PARAMETERS;
    let mut i = 0;
    while i < body.len() {
        if const_str_eq(body[i], name) {
            return false;
        }
        i += 1;
    }
    true
}

const fn const_str_eq(a: &str, b: &str) -> bool {
    let (a, b) = (a.as_bytes(), b.as_bytes());
    if a.len() != b.len() {
        return false;
    }
    let mut i = 0;
    while i < a.len() {
        if a[i] != b[i] {
            return false;
        }
        i += 1;
    }
    true
}

const fn table() -> [Variable<JointInputs>; N_VARIABLES] {
    let mut rows = [NON_PARAMETER_ROWS[0]; N_VARIABLES];
    let (mut i, mut k) = (0, 0);
    while i < PARAMETERS.len() {
        if is_actuator_parameter_const(PARAMETERS[i].name) {
            rows[k] = parameter_row(&PARAMETERS[i]);
            k += 1;
        }
        i += 1;
    }
    let mut j = 0;
    while j < NON_PARAMETER_ROWS.len() {
        rows[k + j] = NON_PARAMETER_ROWS[j];
        j += 1;
    }
    rows
}

/// The actuator's variables in value-reference order: its parameters (those of
/// [`reflex_model::PARAMETERS`] that are not the body's, in their order), then inputs and
/// outputs. Append only: a reordering changes the GUID.
pub const VARIABLES: &[Variable<JointInputs>] = &table();

/// Its modelDescription.xml, from the shared generator.
pub const DESCRIPTION: crate::model_description::Description<JointInputs> = crate::model_description::Description {
    model_identifier: MODEL_IDENTIFIER,
    text: "Reflex-controlled ankle muscles (tibialis anterior and soleus of both legs, Hill-type, with delayed reflex feedback of muscle length, velocity and force; Verdaasdonk et al.) as an actuator: joint angle and velocity in, muscle moment out",
    variables: VARIABLES,
    provides_directional_derivative: true,
};

// Silence "unused" for the imports the macros name.
const _: fn() = || {
    let _ = (Causality::Input, Variability::Fixed);
    let _: Option<Binding<JointInputs>> = None;
};

#[cfg(test)]
mod tests {
    use super::*;
    use reflex_model::actuator::is_actuator_parameter;

    #[test]
    fn the_table_holds_the_actuator_parameters_and_no_body_one() {
        let names: Vec<&str> = VARIABLES.iter().filter(|v| v.causality == Causality::Parameter).map(|v| v.name).collect();
        let expected: Vec<&str> = PARAMETERS.iter().filter(|p| is_actuator_parameter(p)).map(|p| p.name).collect();
        assert_eq!(names, expected);
    }

    #[test]
    fn unperturbed_it_stays_at_rest_bit_for_bit() {
        let mut sim = AnkleSimulation::new(Params::default(), SimulationSettings::default(), InputSignal::default()).unwrap();
        let x0 = sim.state();
        for k in 1..=200 {
            sim.advance(k as f64 * 5e-3).unwrap();
        }
        assert_eq!(sim.state(), x0);
        assert_eq!(sim.outputs().m_mus, 0.0);
    }

    #[test]
    fn the_moment_follows_a_new_angle_at_once_and_resists_it() {
        let mut sim = AnkleSimulation::new(Params::default(), SimulationSettings::default(), InputSignal::default()).unwrap();
        sim.advance(0.01).unwrap();
        let mut signal = *sim.input_signal();
        signal.set_value(|i| &mut i.theta, 0.01, 0.01);
        sim.set_input_signal(signal).unwrap();
        let m = sim.outputs().m_mus;
        // Forward lean stretches the soleus (more force), slackens the tibialis: the
        // moment is backward, about the passive tendon stiffness times the angle.
        assert!(m < -10.0, "{m}");
        // Later the stretch reflex adds to it.
        sim.advance(0.2).unwrap();
        assert!(sim.outputs().m_mus < m, "{} vs {m}", sim.outputs().m_mus);
        // The delayed angle is read from the received piece.
        assert_eq!(joint_at(sim.pieces(), 0.2 - 0.05, 0).theta, 0.01);
        assert_eq!(joint_at(sim.pieces(), 0.005, 0).theta, 0.0);
    }

    #[test]
    fn the_directional_derivative_is_the_moments_answer_to_a_new_angle() {
        // After a run, at one communication point: the slope of M_mus in theta against the
        // moment read at theta +- h set there (the muscle states stay: the same point).
        let mut sim = AnkleSimulation::new(Params::default(), SimulationSettings::default(), InputSignal::default()).unwrap();
        let mut signal = *sim.input_signal();
        signal.set_value(|i| &mut i.theta, 0.0, 0.01);
        sim.set_input_signal(signal).unwrap();
        sim.advance(0.3).unwrap();
        let jacobian = sim.feedthrough_jacobian();
        let moment_at = |sim: &mut AnkleSimulation, theta: f64| {
            let mut signal = *sim.input_signal();
            signal.set_value(|i| &mut i.theta, 0.3, theta);
            sim.set_input_signal(signal).unwrap();
            sim.outputs().m_mus
        };
        let h = 1e-6;
        let fd = (moment_at(&mut sim, 0.01 + h) - moment_at(&mut sim, 0.01 - h)) / (2.0 * h);
        let dd = directional_derivative(&jacobian, "M_mus", &["theta"], &[1.0]);
        assert!((dd - fd).abs() < 1e-6 * fd.abs(), "{dd} vs {fd}");
        // Seeds combine linearly; omega, du_* and the state outputs have no feedthrough.
        assert_eq!(directional_derivative(&jacobian, "M_mus", &["theta", "omega", "du_ta"], &[2.0, 5.0, 7.0]), 2.0 * dd);
        assert_eq!(directional_derivative(&jacobian, "a_ta", &["theta"], &[1.0]), 0.0);
        // At the initial rest (upright) the tendons alone: -n_legs r^2 (k_ta + k_sol), ~ -2040 N.m/rad.
        let initial = initial_feedthrough_jacobian(&Params::default(), &InputSignal::default()).unwrap();
        assert!((initial[0][0] + 2039.6).abs() < 1.0, "{initial:?}");
    }
}
