//! The stance model driven by a recorded, sample-and-hold input, with the exact forward
//! sensitivities of its states to the reflex parameters `u`, `kp`, `kv`, `kf` and the delay
//! `tau`: what an output-error fit of those parameters to a recording needs (its Jacobian).
//!
//! # Equations
//! With `x' = f(x, x_d, v, p)`, `x_d = x(t - tau)`, inputs `v` and a parameter `p`, the
//! sensitivity `S = dx/dp` obeys the linear DDE (forward sensitivity of a DDE)
//!
//! ```text
//! S'(t) = f_x S(t) + f_xd (S(t - tau) - [p = tau] x'(t - tau)) + f_p
//! ```
//!
//! (the delayed argument moves with the delay: `d x(t - tau) / d tau = S(t - tau) - x'(t - tau)`).
//! The whole right-hand side is one evaluation of the model in dual numbers with one
//! direction per parameter (`DualSVec64<P>`): the states carry `S`, the delayed states
//! `S(t - tau) - [p = tau] x'(t - tau)`, and the direct effect `f_p` enters through the
//! neural inputs, since `u`, `kp`, `kv` and `kf` appear only in the excitation
//! `e = u + du + s (kp r theta_d + kv r omega_d) + kf F_se,d` (crates/model/src/rhs.rs):
//! `de/du = 1`, `de/dkp = s r theta_d`, `de/dkv = s r omega_d`, `de/dkf = F_se(x_d)`, each
//! passed as the derivative of `du`. So `S` is exact to the integrator's tolerance (it is
//! integrated with the states, under the same error control), not a finite difference.
//!
//! `x'(t - tau)` for the delay's sensitivity: `theta' = omega`, and `omega'` and the CE
//! velocities `l'` depend on the state at `t - tau` and `M_p(t - tau)` only (no delayed
//! argument), so they are evaluated there. The activations' `a'` would need `x(t - 2 tau)`;
//! it is left out, which is exact wherever `F_se` does not depend on the activation, i.e.
//! wherever the SE force is below its active cap `c10 a Fl` (always near upright stance;
//! `kf = 0` removes the term altogether). Before the start `x' = 0` (constant history).
//!
//! # Initial state
//! The run starts at the upright equilibrium `x*(p)` (docs/model.md §9: also the constant
//! history), which depends on `u` and `kf`: `S(t <= t0) = -(f_x + f_xd)^{-1} f_p` there
//! (implicit function theorem; 0 for the delay).
//!
//! # Inputs and events
//! Input `k` is held on `[t_k, t_{k+1})`, as the FMU holds `M_p` over a communication step.
//! The integrator stops at every sample time (the states are reported there) and restarts
//! where an input changes; with the delay among the parameters also at `t_k + tau`, where
//! `M_p(t - tau)`, and with it the sensitivity's right-hand side, jumps.

use crate::simulation::{error_scales, solver_options, SimulationError, REFERENCE_SWAY};
use nalgebra::{SMatrix, SVector};
use num_dual::{Derivative, DualSVec64};
use reflex_dde::{DdeSystem, ErrorScales, Solver};
use reflex_model::rhs::{L_SOL, L_TA, OMEGA, THETA};
use reflex_model::{Inputs, Muscle, Params, StanceModel, N_STATES};

/// Why a recording cannot be run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RecordingError {
    #[error(transparent)]
    Simulation(#[from] SimulationError),
    #[error("{0}")]
    BadRecording(String),
}

/// A parameter whose sensitivity [`simulate_recording`] integrates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sensitive {
    /// Neural input (co-contraction) `u`, [-].
    U,
    /// Length feedback gain `kp`, [1/m].
    Kp,
    /// Velocity feedback gain `kv`, [s/m].
    Kv,
    /// Force feedback gain `kf`, [1/N].
    Kf,
    /// Reflex delay `tau`, \[s\].
    Tau,
}

impl Sensitive {
    pub const ALL: [Sensitive; 5] = [Sensitive::U, Sensitive::Kp, Sensitive::Kv, Sensitive::Kf, Sensitive::Tau];

    /// The parameter's name (as in crates/model/src/params.rs).
    pub fn name(self) -> &'static str {
        match self {
            Sensitive::U => "u",
            Sensitive::Kp => "kp",
            Sensitive::Kv => "kv",
            Sensitive::Kf => "kf",
            Sensitive::Tau => "tau",
        }
    }

    pub fn from_name(name: &str) -> Option<Sensitive> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// A typical size of the parameter: the error weights of its sensitivities are the
    /// states' weights divided by it (a sensitivity times this is a state change).
    fn scale(self, params: &Params, force: f64) -> f64 {
        match self {
            Sensitive::U => params.u.abs().max(0.01),
            Sensitive::Kp => params.kp.abs().max(1.0),
            Sensitive::Kv => params.kv.abs().max(0.1),
            // kf F_se is an excitation: a tenth of u.
            Sensitive::Kf => params.kf.abs().max(0.1 * params.u.abs().max(0.01) / force.max(1.0)),
            Sensitive::Tau => params.tau.abs().max(0.01),
        }
    }

    /// `de/dp` for `muscle`'s excitation, given the delayed state.
    fn excitation_derivative(self, model: &StanceModel, muscle: Muscle, xd: &[f64; N_STATES]) -> f64 {
        let s = muscle.stretch_sign() * model.params.r;
        match self {
            Sensitive::U => 1.0,
            Sensitive::Kp => s * xd[THETA],
            Sensitive::Kv => s * xd[OMEGA],
            Sensitive::Kf => model.se_force(muscle, xd),
            Sensitive::Tau => 0.0,
        }
    }
}

/// A recording's input: sample times and the inputs held from each until the next.
#[derive(Clone, Debug)]
pub struct HeldInputs {
    /// Sample times, strictly increasing, \[s\]; the run starts at the first.
    pub times: Vec<f64>,
    /// `inputs[k]` acts on `[times[k], times[k + 1])`.
    pub inputs: Vec<Inputs>,
}

/// States and sensitivities at the sample times.
#[derive(Clone, Debug, Default)]
pub struct RecordingRun {
    /// `states[k]` at `times[k]`.
    pub states: Vec<[f64; N_STATES]>,
    /// `sensitivities[(k * P + j) * N_STATES + i] = d x_i(t_k) / d p_j`.
    pub sensitivities: Vec<f64>,
    /// Accepted integrator steps.
    pub steps: u64,
}

/// The augmented DDE `[x, S_1, .., S_P]` on one interval where the inputs at `t` and at
/// `t - tau` are constant.
struct Augmented<'a, const P: usize> {
    model: &'a StanceModel,
    which: [Sensitive; P],
    now: Inputs,
    /// `M_p(t - tau)`, or None while `t - tau` is before the start (constant history, `x' = 0`).
    m_p_delayed: Option<f64>,
    tau_index: Option<usize>,
}

type D<const P: usize> = DualSVec64<P>;

fn dual<const P: usize>(re: f64, eps: [f64; P]) -> D<P> {
    D::new(re, Derivative::some(SVector::from(eps)))
}

impl<const P: usize> Augmented<'_, P> {
    /// `x'(t - tau)` where the sensitivity to the delay needs it (module doc).
    fn delayed_rate(&self, xd: &[f64; N_STATES]) -> [f64; N_STATES] {
        match (self.tau_index, self.m_p_delayed) {
            (Some(_), Some(m_p)) => {
                let inputs = Inputs { m_p, ..Inputs::default() };
                let f = self.model.rhs(xd, xd, &inputs);
                let mut rate = [0.0; N_STATES];
                for i in [L_TA, L_SOL, THETA, OMEGA] {
                    rate[i] = f[i];
                }
                rate
            }
            _ => [0.0; N_STATES],
        }
    }

    fn evaluate<const N: usize>(&self, x: &[f64; N], xd: &[f64; N]) -> [f64; N] {
        let state = |v: &[f64; N]| -> [f64; N_STATES] { std::array::from_fn(|i| v[i]) };
        let (xs, xds) = (state(x), state(xd));
        let rate_d = self.delayed_rate(&xds);
        let xdual: [D<P>; N_STATES] = std::array::from_fn(|i| dual(xs[i], std::array::from_fn(|j| x[N_STATES * (j + 1) + i])));
        let xddual: [D<P>; N_STATES] = std::array::from_fn(|i| {
            dual(
                xds[i],
                std::array::from_fn(|j| xd[N_STATES * (j + 1) + i] - if Some(j) == self.tau_index { rate_d[i] } else { 0.0 }),
            )
        });
        let du = |muscle: Muscle, value: f64| {
            dual(value, std::array::from_fn(|j| self.which[j].excitation_derivative(self.model, muscle, &xds)))
        };
        let inputs = [
            D::from(self.now.m_p),
            D::from(self.now.m_ext),
            du(Muscle::TibialisAnterior, self.now.du_ta),
            du(Muscle::Soleus, self.now.du_sol),
        ];
        let f = self.model.rhs_with_inputs(&xdual, &xddual, inputs);
        let mut out = [0.0; N];
        for (i, fi) in f.iter().enumerate() {
            out[i] = fi.re;
            let eps = fi.eps.unwrap_generic(nalgebra::Const::<P>, nalgebra::U1);
            for j in 0..P {
                out[N_STATES * (j + 1) + i] = eps[j];
            }
        }
        out
    }
}

impl<const P: usize, const N: usize> DdeSystem<N> for Augmented<'_, P> {
    fn delay(&self) -> f64 {
        self.model.params.tau
    }
    fn rhs(&self, _t: f64, x: &[f64; N], xd: &[f64; N]) -> [f64; N] {
        self.evaluate(x, xd)
    }
    /// Block diagonal, `f_x` in every block: the W-method keeps its order with any matrix
    /// (crates/dde), and the sensitivities are exactly as stiff as the states.
    fn jacobian(&self, _t: f64, x: &[f64; N], xd: &[f64; N]) -> SMatrix<f64, N, N> {
        let xs: [f64; N_STATES] = std::array::from_fn(|i| x[i]);
        let xds: [f64; N_STATES] = std::array::from_fn(|i| xd[i]);
        let block = self.model.jacobian_current(&xs, &xds, &self.now);
        let mut w = SMatrix::<f64, N, N>::zeros();
        for b in 0..=P {
            w.fixed_view_mut::<N_STATES, N_STATES>(N_STATES * b, N_STATES * b).copy_from(&block);
        }
        w
    }
}

/// Checks the recording's input, the parameters and the sensitivity list.
fn check(params: &Params, input: &HeldInputs, which: &[Sensitive]) -> Result<(), RecordingError> {
    params.validate().map_err(SimulationError::from)?;
    let bad = |reason: String| Err(RecordingError::BadRecording(reason));
    if input.times.len() < 2 || input.times.len() != input.inputs.len() {
        return bad(format!("{} sample times and {} input rows: need at least two, one input row per time", input.times.len(), input.inputs.len()));
    }
    if let Some(t) = input.times.iter().find(|t| !t.is_finite()) {
        return bad(format!("time {t} is not finite"));
    }
    if let Some(k) = input.times.windows(2).position(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater)) {
        return bad(format!("time is not strictly increasing at row {} ({} then {})", k + 1, input.times[k], input.times[k + 1]));
    }
    for (k, v) in input.inputs.iter().enumerate() {
        for (name, value) in [("M_p", v.m_p), ("M_ext", v.m_ext), ("du_ta", v.du_ta), ("du_sol", v.du_sol)] {
            if !value.is_finite() {
                return bad(format!("input {name} = {value} at row {k} is not a finite number"));
            }
        }
    }
    for (j, s) in which.iter().enumerate() {
        if which[..j].contains(s) {
            return bad(format!("parameter {} asked for twice", s.name()));
        }
    }
    Ok(())
}

/// Runs the recording's input through the model from the upright equilibrium, reporting
/// the states at the sample times and, for each parameter of `which` (at most 5), their
/// sensitivities, with the relative tolerance `rtol` of motions of the size `sway` \[rad\]
/// (the error weights of [`crate::simulation`] scaled from its reference sway of
/// 1e-3 rad: a record in the model's linear range sways by 1e-5 rad, where those weights
/// would let the error reach rtol times a hundred times the motion).
pub fn simulate_recording(params: &Params, input: &HeldInputs, which: &[Sensitive], rtol: f64, sway: f64) -> Result<RecordingRun, RecordingError> {
    check(params, input, which)?;
    if !(sway.is_finite() && sway > 0.0) {
        return Err(RecordingError::BadRecording(format!("sway {sway} rad is not a positive finite number")));
    }
    if !(rtol.is_finite() && rtol > 0.0) {
        return Err(SimulationError::BadTolerance(rtol).into());
    }
    macro_rules! dispatch {
        ($($p:literal => $n:literal),*) => {
            match which.len() {
                $($p => run::<$p, $n>(params, input, which.try_into().expect("length checked"), rtol, sway),)*
                n => Err(RecordingError::BadRecording(format!("{n} sensitivities asked for: at most 5 (u, kp, kv, kf, tau)"))),
            }
        };
    }
    dispatch!(0 => 6, 1 => 12, 2 => 18, 3 => 24, 4 => 30, 5 => 36)
}

fn run<const P: usize, const N: usize>(params: &Params, input: &HeldInputs, which: [Sensitive; P], rtol: f64, sway: f64) -> Result<RecordingRun, RecordingError> {
    debug_assert_eq!(N, N_STATES * (P + 1));
    let model = StanceModel::new(params.clone());
    let equilibrium = model.equilibrium().map_err(SimulationError::from)?;
    let x_eq = equilibrium.state(0.0, 0.0);
    let x0 = equilibrium.state(params.theta_0, params.omega_0);
    let tau = params.tau;
    let tau_index = which.iter().position(|&s| s == Sensitive::Tau);

    // S(t0) from the implicit function theorem at the equilibrium.
    let rest = Inputs::default();
    let jac = model.jacobian_current(&x_eq, &x_eq, &rest) + model.jacobian_delayed(&x_eq, &x_eq, &rest);
    let lu = jac.lu();
    let mut aug0 = [0.0; N];
    aug0[..N_STATES].copy_from_slice(&x0);
    for (j, s) in which.iter().enumerate() {
        let probe = Augmented::<1> { model: &model, which: [*s], now: rest, m_p_delayed: None, tau_index: None };
        let mut z = [0.0; 12];
        z[..N_STATES].copy_from_slice(&x_eq);
        let f = probe.evaluate::<12>(&z, &z);
        let direct = SVector::<f64, N_STATES>::from_fn(|i, _| f[N_STATES + i]);
        let s0 = lu.solve(&(-direct)).ok_or(RecordingError::BadRecording(
            "the equilibrium's Jacobian is singular (a fold of the upright stance): its sensitivities do not exist".into(),
        ))?;
        aug0[N_STATES * (j + 1)..N_STATES * (j + 2)].copy_from_slice(s0.as_slice());
    }

    let t0 = input.times[0];
    let max_delay = tau * 1.01 + 1e-6;
    let mut solver = Solver::<N>::new(t0, aug0, max_delay, solver_options(rtol));
    let scales = error_scales(params, x_eq);
    let force = equilibrium.force;
    let mut nominal = [0.0; N];
    let mut centre = [0.0; N];
    for b in 0..=P {
        let divisor = if b == 0 { 1.0 } else { which[b - 1].scale(params, force) } * (REFERENCE_SWAY / sway);
        for i in 0..N_STATES {
            nominal[N_STATES * b + i] = scales.nominal[i] / divisor;
            centre[N_STATES * b + i] = if b == 0 { scales.centre[i] } else { aug0[N_STATES * b + i] };
        }
    }
    solver.set_error_scales(Some(ErrorScales::new(nominal, centre)));

    // Stops: every sample time, and t_k + tau where M_p changes at t_k (delay sensitivity)
    // unless that is a sample time too.
    let times = &input.times;
    let t_end = *times.last().expect("checked");
    let near = |a: f64, b: f64| (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1.0);
    let mut stops: Vec<(f64, bool)> = times[1..].iter().map(|&t| (t, true)).collect();
    if tau_index.is_some() && tau > 0.0 {
        for k in 0..times.len() - 1 {
            let changed = if k == 0 { input.inputs[0].m_p != 0.0 } else { input.inputs[k].m_p != input.inputs[k - 1].m_p };
            let t = times[k] + tau;
            if changed && t < t_end {
                let j = times.partition_point(|&tk| tk < t);
                let on_sample = (j < times.len() && near(times[j], t)) || (j > 0 && near(times[j - 1], t));
                if !on_sample {
                    stops.push((t, false));
                }
            }
        }
        stops.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    let index_at = |t: f64| times.partition_point(|&tk| tk <= t).saturating_sub(1);

    let mut out = RecordingRun { states: Vec::with_capacity(times.len()), sensitivities: Vec::with_capacity(times.len() * P * N_STATES), steps: 0 };
    let push = |out: &mut RecordingRun, aug: &[f64; N]| {
        out.states.push(std::array::from_fn(|i| aug[i]));
        for j in 0..P {
            out.sensitivities.extend_from_slice(&aug[N_STATES * (j + 1)..N_STATES * (j + 2)]);
        }
    };
    push(&mut out, &aug0);
    let mut start = t0;
    let mut previous: Option<(Inputs, Option<f64>)> = None;
    for &(stop, is_sample) in &stops {
        let mid = 0.5 * (start + stop);
        let now = input.inputs[index_at(mid)];
        let m_p_delayed = if tau_index.is_some() && mid - tau >= t0 { Some(input.inputs[index_at(mid - tau)].m_p) } else { None };
        if previous.is_some_and(|p| p != (now, m_p_delayed)) {
            solver.mark_discontinuity(start);
        }
        previous = Some((now, m_p_delayed));
        let system = Augmented::<P> { model: &model, which, now, m_p_delayed, tau_index };
        solver.solve_to(&system, stop).map_err(SimulationError::from)?;
        let aug = solver.x();
        if aug[THETA].abs() >= params.theta_fall {
            return Err(SimulationError::Fell { time: stop, theta_fall: params.theta_fall }.into());
        }
        if is_sample {
            push(&mut out, &aug);
        }
        start = stop;
    }
    out.steps = solver.stats().steps;
    debug_assert_eq!(out.states.len(), times.len());
    Ok(out)
}
