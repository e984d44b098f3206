//! The stance model's limit cycles (ankle clonus): the model as a [`DelaySystem`], Hopf
//! points in one parameter, orbits from a simulated trajectory, and the quantities the CLI
//! reports.
//!
//! Units: periods in s, frequencies in Hz, theta amplitudes in degrees (half the
//! peak-to-peak swing), forces in N per muscle of one leg (as `StanceModel::se_force`).

use super::collocation::{Corrected, NewtonOptions, PeriodicOrbit};
use super::mesh::correct_adaptive;
use super::mesh::MeshAdaptation;
use super::continuation::{continue_from_hopf, Branch, ContinuationOptions, HopfStart};
use super::floquet::{floquet_multipliers, Floquet};
use super::system::DelaySystem;
use super::{critical_eigenvector, CycleError};
use crate::linear_dde::LinearDde;
use crate::roots::{rightmost_roots, RootOptions};
use reflex_model::rhs::{Muscle, THETA};
use reflex_model::{Inputs, Params, StanceModel, N_STATES};
use reflex_sim::simulation::{Simulation, SimulationSettings};
use nalgebra::DMatrix;
use serde::Serialize;

/// The stance DDE with zero perturbation inputs.
#[derive(Clone, Debug)]
pub struct StanceCycleSystem {
    pub model: StanceModel,
}

impl StanceCycleSystem {
    pub fn new(params: &Params) -> Result<Self, CycleError> {
        params.validate()?;
        Ok(StanceCycleSystem { model: StanceModel::new(params.clone()) })
    }
}

fn as_state(x: &[f64]) -> [f64; N_STATES] {
    std::array::from_fn(|i| x[i])
}

impl DelaySystem for StanceCycleSystem {
    fn dim(&self) -> usize {
        N_STATES
    }
    fn delay(&self) -> f64 {
        self.model.params.tau
    }
    fn rhs(&self, x: &[f64], xd: &[f64], out: &mut [f64]) {
        out.copy_from_slice(&self.model.rhs(&as_state(x), &as_state(xd), &Inputs::default()));
    }
    fn jacobians(&self, x: &[f64], xd: &[f64], a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) {
        let (x, xd) = (as_state(x), as_state(xd));
        let ja = self.model.jacobian_current(&x, &xd, &Inputs::default());
        let jb = self.model.jacobian_delayed(&x, &xd, &Inputs::default());
        a.copy_from(&ja);
        b.copy_from(&jb);
    }
    /// Where the stance right-hand side is not smooth (`StanceModel::switching_surfaces`), per muscle: the
    /// excitation clip at `a_min` and 1 (a function of the delayed state), the active-force cap
    /// `c10 a Fl` against the SE spring and the slack tendon (`F_se = max(0, min(..))`), the
    /// `a Fl` floor, the steep `tanh` switches of the activation time constant (`e = a`) and of
    /// the force-velocity branch (`Fv = 1`), and the `l = 0` guard.
    fn switching_functions(&self, x: &[f64], xd: &[f64], out: &mut Vec<f64>) {
        let model = &self.model;
        let (x, xd) = (as_state(x), as_state(xd));
        for muscle in [Muscle::TibialisAnterior, Muscle::Soleus] {
            let switches = model.switching_surfaces(muscle, &x, &xd, &Inputs::default());
            out.extend_from_slice(&switches.kinks());
            for level in TANH_LEVELS {
                out.push(switches.force_velocity_switch - level / model.params.sc);
                out.push(switches.activation_switch - level / model.params.sc);
            }
        }
    }
}

/// Where (in units of `1 / SC`) the steep `tanh` switches get mesh points: the centre and
/// both flanks of the transition, whose Jacobian the collocation must resolve. Measured at
/// kp = 300, kv = 20 with 200 intervals: the centre only leaves the trivial multiplier off by
/// 2.6e-3, levels 0, +-3 by 2.5e-4, these five by 2.5e-5 (both switches need them).
const TANH_LEVELS: [f64; 5] = [-3.0, -1.0, 0.0, 1.0, 3.0];

/// The parameter a branch is continued in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum CycleParameter {
    /// Length feedback gain, [1/m].
    Kp,
    /// Velocity feedback gain, [s/m].
    Kv,
    /// Reflex delay, \[s\].
    Tau,
    /// Neural input (co-contraction), [-].
    U,
}

impl CycleParameter {
    pub fn parse(name: &str) -> Result<Self, CycleError> {
        match name {
            "kp" => Ok(CycleParameter::Kp),
            "kv" => Ok(CycleParameter::Kv),
            "tau" => Ok(CycleParameter::Tau),
            "u" => Ok(CycleParameter::U),
            other => Err(CycleError::InvalidInput(format!("unknown continuation parameter `{other}` (kp, kv, tau, u)"))),
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            CycleParameter::Kp => "kp",
            CycleParameter::Kv => "kv",
            CycleParameter::Tau => "tau",
            CycleParameter::U => "u",
        }
    }
    pub fn unit(self) -> &'static str {
        match self {
            CycleParameter::Kp => "1/m",
            CycleParameter::Kv => "s/m",
            CycleParameter::Tau => "s",
            CycleParameter::U => "-",
        }
    }
    pub fn get(self, p: &Params) -> f64 {
        match self {
            CycleParameter::Kp => p.kp,
            CycleParameter::Kv => p.kv,
            CycleParameter::Tau => p.tau,
            CycleParameter::U => p.u,
        }
    }
    pub fn with(self, p: &Params, value: f64) -> Params {
        let mut q = p.clone();
        match self {
            CycleParameter::Kp => q.kp = value,
            CycleParameter::Kv => q.kv = value,
            CycleParameter::Tau => q.tau = value,
            CycleParameter::U => q.u = value,
        }
        q
    }
}

/// The rightmost complex pair of the equilibrium (re, im), if any.
pub fn rightmost_pair(params: &Params) -> Result<Option<(f64, f64)>, CycleError> {
    let lin = StanceModel::new(params.clone()).linearize()?;
    let dde = LinearDde::new(DMatrix::from_iterator(6, 6, lin.a0.iter().copied()), DMatrix::from_iterator(6, 6, lin.a1.iter().copied()), lin.tau)?;
    let roots = rightmost_roots(&dde, 6, &RootOptions { nodes: 16 })?;
    Ok(roots.into_iter().find(|r| r.im > 1e-6).map(|r| (r.re, r.im)))
}

/// The first Hopf point met scanning the parameter from `from` to `to`: where the rightmost
/// complex pair of the upright equilibrium crosses into the right half-plane (or out of it,
/// whichever comes first), refined by bisection to `1e-10` relative.
pub fn find_hopf(params: &Params, parameter: CycleParameter, from: f64, to: f64) -> Result<HopfStart, CycleError> {
    if !(from.is_finite() && to.is_finite() && from != to) {
        return Err(CycleError::InvalidInput(format!("scan interval [{from}, {to}] for {}", parameter.name())));
    }
    let re_at = |v: f64| -> Result<Option<f64>, CycleError> {
        let p = parameter.with(params, v);
        p.validate()?;
        Ok(rightmost_pair(&p)?.map(|(re, _)| re))
    };
    let samples = 60;
    let mut prev: Option<(f64, f64)> = None;
    let mut bracket = None;
    for i in 0..=samples {
        let v = from + (to - from) * i as f64 / samples as f64;
        let Some(re) = re_at(v)? else {
            prev = None;
            continue;
        };
        if let Some((pv, pre)) = prev {
            if pre.signum() != re.signum() {
                bracket = Some((pv, pre, v));
                break;
            }
        }
        prev = Some((v, re));
    }
    let (mut a, mut re_a, mut b) = bracket.ok_or_else(|| {
        CycleError::NoCycle(format!(
            "no complex pair crosses the imaginary axis for {} in [{from}, {to}] {}",
            parameter.name(),
            parameter.unit()
        ))
    })?;
    for _ in 0..200 {
        let mid = 0.5 * (a + b);
        if (b - a).abs() <= 1e-12 * (1.0 + mid.abs()) {
            break;
        }
        let re_mid = re_at(mid)?.ok_or_else(|| CycleError::Numerical(format!("the complex pair vanished at {} = {mid}", parameter.name())))?;
        if re_mid.signum() == re_a.signum() {
            a = mid;
            re_a = re_mid;
        } else {
            b = mid;
        }
    }
    let value = 0.5 * (a + b);
    let p = parameter.with(params, value);
    let model = StanceModel::new(p.clone());
    let lin = model.linearize()?;
    let (_, omega) = rightmost_pair(&p)?.ok_or_else(|| CycleError::Numerical("complex pair lost at the Hopf point".into()))?;
    let a0 = DMatrix::from_iterator(6, 6, lin.a0.iter().copied());
    let a1 = DMatrix::from_iterator(6, 6, lin.a1.iter().copied());
    let eigenvector = critical_eigenvector(&a0, &a1, lin.tau, omega)?;
    let equilibrium = lin.equilibrium.state(0.0, 0.0).to_vec();
    Ok(HopfStart { param: value, equilibrium, omega, eigenvector })
}

/// What a user wants to know about one orbit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CycleSummary {
    /// \[s\]
    pub period: f64,
    /// \[Hz\]
    pub frequency_hz: f64,
    /// Half the peak-to-peak swing of theta, \[deg\].
    pub theta_amplitude_deg: f64,
    /// \[deg\]
    pub theta_max_deg: f64,
    /// \[deg\]
    pub theta_min_deg: f64,
    /// Peak SE force of the tibialis anterior (one leg), \[N\].
    pub peak_force_ta: f64,
    /// Peak SE force of the soleus (one leg), \[N\].
    pub peak_force_sol: f64,
}

/// Period, frequency, theta amplitude and peak forces of `orbit`.
pub fn summarise(model: &StanceModel, orbit: &PeriodicOrbit) -> CycleSummary {
    let (hi, lo) = orbit.range(THETA);
    let count = 16 * orbit.nodes();
    let mut v = vec![0.0; N_STATES];
    let mut d = vec![0.0; N_STATES];
    let (mut f_ta, mut f_sol) = (0.0_f64, 0.0_f64);
    for i in 0..count {
        orbit.eval(i as f64 / count as f64, &mut v, &mut d);
        let x = as_state(&v);
        f_ta = f_ta.max(model.se_force(Muscle::TibialisAnterior, &x));
        f_sol = f_sol.max(model.se_force(Muscle::Soleus, &x));
    }
    CycleSummary {
        period: orbit.period,
        frequency_hz: 1.0 / orbit.period,
        theta_amplitude_deg: 0.5 * (hi - lo).to_degrees(),
        theta_max_deg: hi.to_degrees(),
        theta_min_deg: lo.to_degrees(),
        peak_force_ta: f_ta,
        peak_force_sol: f_sol,
    }
}

/// Options of the simulation that provides an initial orbit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SettleOptions {
    /// Initial push: theta at t = 0, \[rad\].
    pub theta_0: f64,
    /// Simulated time, \[s\].
    pub duration: f64,
    /// Sampling step of the recorded trajectory, \[s\].
    pub sample_step: f64,
    /// Solver tolerance.
    pub rtol: f64,
}

impl Default for SettleOptions {
    fn default() -> Self {
        SettleOptions { theta_0: 0.01, duration: 20.0, sample_step: 1e-3, rtol: 1e-7 }
    }
}

/// A settled oscillation measured on a simulation: period by upward zero crossings of
/// theta (linear interpolation), amplitude from the last period.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SettledOscillation {
    /// Mean of the last three periods, \[s\].
    pub period: f64,
    /// Largest relative difference of the last three periods from their mean.
    pub period_spread: f64,
    /// Half peak-to-peak of theta over the last period, \[deg\].
    pub theta_amplitude_deg: f64,
    /// Relative change of that amplitude over the three periods before.
    pub amplitude_drift: f64,
    /// The last period, resampled at `samples` equidistant phases starting at an upward
    /// zero crossing of theta.
    #[serde(skip)]
    pub samples: Vec<Vec<f64>>,
}

/// Simulates `params` from a push and measures the oscillation it settles on.
pub fn settle(params: &Params, options: &SettleOptions, samples: usize) -> Result<SettledOscillation, CycleError> {
    let mut p = params.clone();
    p.theta_0 = options.theta_0;
    // History for the delay whatever it is (the default span, 1 s, is the FMU's: `cycle
    // --tau 2` was refused for exceeding "the history this instance allocated").
    let max_delay = p.tau.max(reflex_sim::simulation::DEFAULT_MAX_DELAY);
    let mut sim = Simulation::new(p, SimulationSettings { rtol: options.rtol, max_delay, ..SimulationSettings::default() })
        .map_err(|e| CycleError::Simulation(e.to_string()))?;
    let steps = (options.duration / options.sample_step).ceil() as usize;
    let mut times = Vec::with_capacity(steps + 1);
    let mut states = Vec::with_capacity(steps + 1);
    times.push(0.0);
    states.push(sim.state());
    for k in 1..=steps {
        let t = k as f64 * options.sample_step;
        sim.advance(t).map_err(|e| CycleError::NoCycle(format!("the simulation did not oscillate: {e}")))?;
        times.push(t);
        states.push(sim.state());
    }
    let theta: Vec<f64> = states.iter().map(|x| x[THETA]).collect();
    let mut crossings = Vec::new();
    for k in 1..theta.len() {
        if theta[k - 1] < 0.0 && theta[k] >= 0.0 {
            let frac = -theta[k - 1] / (theta[k] - theta[k - 1]);
            crossings.push(times[k - 1] + frac * (times[k] - times[k - 1]));
        }
    }
    if crossings.len() < 8 {
        let peak = theta.iter().skip(theta.len() / 2).fold(0.0_f64, |a, v| a.max(v.abs()));
        return Err(CycleError::NoCycle(format!(
            "theta crossed zero upwards only {} times in {} s (|theta| <= {:.2e} deg over the second half): the push decays or the body drifts",
            crossings.len(),
            options.duration,
            peak.to_degrees()
        )));
    }
    let c = &crossings[crossings.len() - 4..];
    let periods = [c[1] - c[0], c[2] - c[1], c[3] - c[2]];
    let period = periods.iter().sum::<f64>() / 3.0;
    let period_spread = periods.iter().fold(0.0_f64, |a, p| a.max((p - period).abs() / period));
    let swing = |t0: f64, t1: f64| {
        let (mut hi, mut lo) = (f64::NEG_INFINITY, f64::INFINITY);
        for (t, th) in times.iter().zip(&theta) {
            if *t >= t0 && *t <= t1 {
                hi = hi.max(*th);
                lo = lo.min(*th);
            }
        }
        0.5 * (hi - lo)
    };
    let last = swing(c[2], c[3]);
    let before = swing(c[0], c[1]);
    let amplitude_drift = (last - before).abs() / last.max(1e-300);
    if !(last > 1e-9) {
        return Err(CycleError::NoCycle("the oscillation has died out".into()));
    }
    let interpolate = |t: f64| -> Vec<f64> {
        let k = (((t - times[0]) / options.sample_step).floor() as usize).min(times.len() - 2);
        let frac = (t - times[k]) / (times[k + 1] - times[k]);
        (0..N_STATES).map(|i| (1.0 - frac) * states[k][i] + frac * states[k + 1][i]).collect()
    };
    let start = c[2];
    let resampled = (0..samples).map(|i| interpolate(start + (c[3] - start) * i as f64 / samples as f64)).collect();
    Ok(SettledOscillation { period, period_spread, theta_amplitude_deg: last.to_degrees(), amplitude_drift, samples: resampled })
}

/// Mesh and Newton options of a single orbit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitOptions {
    pub intervals: usize,
    pub degree: usize,
    pub newton: NewtonOptions,
    /// Nontrivial multipliers reported.
    pub multipliers: usize,
    /// Mesh adaptation after the first convergence.
    pub adaptation: MeshAdaptation,
}

impl Default for OrbitOptions {
    fn default() -> Self {
        OrbitOptions { intervals: 200, degree: 4, newton: NewtonOptions { max_iterations: 30, step_tolerance: 1e-10 }, multipliers: 6, adaptation: MeshAdaptation::default() }
    }
}

/// A corrected orbit with its multipliers and summary.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Cycle {
    pub summary: CycleSummary,
    pub floquet: Floquet,
    pub newton_iterations: usize,
    /// Max-norm of the collocation residual at the solution.
    pub residual: f64,
    pub orbit: PeriodicOrbit,
}

/// The activation floor at which orbits are first corrected from a simulated guess. With
/// the model default 1e-5 the switched-off CE equation is so stiff (rate ~ 1/a) that Newton's
/// basin on a uniform mesh is smaller than the error of a simulated guess; from the orbit at
/// 1e-3 on its adapted mesh, a homotopy in `a_min` reaches 1e-5 in about eight steps.
pub const START_A_MIN: f64 = 1e-3;

/// Corrects `guess` for `params` and analyses it. Below [`START_A_MIN`] the orbit is corrected
/// at `START_A_MIN` first and followed down to `params.a_min` ([`lower_activation_floor`]).
pub fn analyse_orbit(params: &Params, guess: &PeriodicOrbit, options: &OrbitOptions) -> Result<Cycle, CycleError> {
    let start = Params { a_min: params.a_min.max(START_A_MIN), ..params.clone() };
    let corrected = correct_adaptive(&StanceCycleSystem::new(&start)?, guess, &options.newton, &options.adaptation)?;
    let corrected = if start.a_min > params.a_min { lower_activation_floor(&start, corrected, params.a_min, options)? } else { corrected };
    let system = StanceCycleSystem::new(params)?;
    let amplitude = {
        let (hi, lo) = corrected.orbit.range(THETA);
        0.5 * (hi - lo)
    };
    if !(amplitude > 1e-9) {
        return Err(CycleError::NoCycle("Newton converged to the equilibrium (zero amplitude)".into()));
    }
    let floquet = floquet_multipliers(&system, &corrected.orbit, options.multipliers)?;
    Ok(Cycle {
        summary: summarise(&system.model, &corrected.orbit),
        floquet,
        newton_iterations: corrected.iterations,
        residual: corrected.residual,
        orbit: corrected.orbit,
    })
}

/// Follows the orbit `from` (a solution at `params.a_min`) to the activation floor `target`
/// in geometric steps (halving `a_min`; a failed step is retried at half the ratio, down to
/// 1.05), correcting and re-adapting the mesh at every step.
pub fn lower_activation_floor(params: &Params, from: Corrected, target: f64, options: &OrbitOptions) -> Result<Corrected, CycleError> {
    if !(target.is_finite() && target > 0.0 && target <= params.a_min) {
        return Err(CycleError::InvalidInput(format!("activation floor {target} must be in (0, {}]", params.a_min)));
    }
    let mut current = from;
    let mut a_min = params.a_min;
    let mut ratio: f64 = 2.0;
    let mut iterations = current.iterations;
    while a_min > target {
        let next = (a_min / ratio).max(target);
        let system = StanceCycleSystem::new(&Params { a_min: next, ..params.clone() })?;
        match correct_adaptive(&system, &current.orbit, &options.newton, &options.adaptation) {
            Ok(c) => {
                iterations += c.iterations;
                current = c;
                a_min = next;
                ratio = (ratio * 1.5).min(4.0);
            }
            Err(e) => {
                ratio = ratio.sqrt();
                if ratio < 1.05 {
                    return Err(CycleError::NoConvergence { iterations, detail: format!("following the orbit to a_min = {target} stalled at {a_min}: {e}") });
                }
            }
        }
    }
    Ok(Corrected { iterations, ..current })
}

/// The orbit at `params`, started from a simulated trajectory.
pub fn cycle_from_simulation(params: &Params, settle_options: &SettleOptions, options: &OrbitOptions) -> Result<(Cycle, SettledOscillation), CycleError> {
    let settled = settle(params, settle_options, 2000)?;
    let guess = PeriodicOrbit::from_samples(N_STATES, &settled.samples, settled.period, options.intervals, options.degree);
    let cycle = analyse_orbit(params, &guess, options)?;
    Ok((cycle, settled))
}

/// Mesh intervals of a branch's orbits (adapted to every orbit).
pub const BRANCH_INTERVALS: usize = 150;
/// Most mesh adaptation passes per orbit of a branch.
pub const BRANCH_REMESH_PASSES: usize = 4;

/// Default continuation options for the stance model in `parameter` near `hopf_value`.
pub fn stance_continuation_options(parameter: CycleParameter, hopf_value: f64, to: f64, max_points: usize) -> ContinuationOptions {
    let scale = match parameter {
        CycleParameter::Kp | CycleParameter::Kv => hopf_value.abs().max(1.0),
        CycleParameter::Tau => 0.05,
        CycleParameter::U => 0.1,
    };
    let (lo, hi) = if to >= hopf_value { (hopf_value - 0.5 * (to - hopf_value).abs() - scale, to) } else { (to, hopf_value + 0.5 * (to - hopf_value).abs() + scale) };
    ContinuationOptions {
        intervals: BRANCH_INTERVALS,
        degree: 4,
        initial_step: 1e-3,
        max_step: 4.0,
        min_step: 1e-7,
        max_points,
        param_min: lo,
        param_max: hi,
        state_scales: vec![0.1, 0.1, 0.01, 0.01, 0.01, 0.1],
        param_scale: scale,
        newton: NewtonOptions { max_iterations: 20, step_tolerance: 1e-9 },
        floquet_keep: 6,
        remesh_every: 1,
        mesh_floor: MeshAdaptation::default().floor,
        remesh_passes: BRANCH_REMESH_PASSES,
        // The steep tanh switches (SC = 1000) keep Newton's quadratic basin small: 6-8
        // steps from the secant predictor are normal on the saturating orbits, a few more
        // when cheap chord steps (reused LU) replace Newton steps.
        easy_iterations: 10,
    }
}

/// The branch of orbits born at the Hopf point met scanning `parameter` from `from` to `to`.
pub fn stance_branch(params: &Params, parameter: CycleParameter, from: f64, to: f64, options: Option<ContinuationOptions>) -> Result<(HopfStart, Branch), CycleError> {
    let hopf = find_hopf(params, parameter, from, to)?;
    let options = options.unwrap_or_else(|| stance_continuation_options(parameter, hopf.param, to, 200));
    let build = |value: f64| StanceCycleSystem::new(&parameter.with(params, value));
    let branch = continue_from_hopf(build, &hopf, &options)?;
    Ok((hopf, branch))
}

/// Options of [`cycle_map`].
#[derive(Clone, Debug, PartialEq)]
pub struct MapOptions {
    /// The rows of the map, [s/m].
    pub kv_values: Vec<f64>,
    /// Right edge of the map, [1/m].
    pub kp_to: f64,
    /// Points per row between the Hopf point (excluded) and `kp_to` (included).
    pub kp_steps: usize,
    pub orbit: OrbitOptions,
}

/// One point of the map: the cycle at `(kp, kv)`, or why there is none.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapPoint {
    pub kp: f64,
    pub kv: f64,
    pub summary: Option<CycleSummary>,
    pub floquet: Option<Floquet>,
    /// How the orbit was started: `simulation` or `neighbour` (warm start from the point
    /// to its right in the same row).
    pub start: Option<&'static str>,
    pub failure: Option<String>,
}

/// Limit cycles over region IV of the `(kp, kv)` plane: for each `kv` the Hopf point in kp
/// (scanning from the fold gain to `kp_to`), then `kp_steps` points from `kp_to` down towards
/// the Hopf point. The rightmost point of a row starts from a settled simulation; each next
/// one from its right neighbour's orbit (a warm start: one correction and mesh adaptation
/// instead of a 20 s simulation), falling back to a simulation if that fails. Points outside
/// region IV are left out. Rows without a Hopf point in range are skipped.
pub fn cycle_map(params: &Params, options: &MapOptions) -> Result<Vec<MapPoint>, CycleError> {
    cycle_map_observed(params, options, &mut |_, _| {})
}

/// As [`cycle_map`], calling `on_slot(done, total)` after each of the `kv rows x kp_steps`
/// slots of the map (a point, or one left out) for progress.
pub fn cycle_map_observed(params: &Params, options: &MapOptions, on_slot: &mut dyn FnMut(usize, usize)) -> Result<Vec<MapPoint>, CycleError> {
    let total = options.kv_values.len() * options.kp_steps;
    let mut done = 0;
    if options.kv_values.is_empty() || options.kp_steps == 0 {
        return Err(CycleError::InvalidInput("the map needs at least one kv row and one kp step".into()));
    }
    if !(options.kp_to.is_finite() && options.kp_to > 0.0) {
        return Err(CycleError::InvalidInput(format!("kp_to = {} must be positive", options.kp_to)));
    }
    let mut points = Vec::new();
    for &kv in &options.kv_values {
        let row = Params { kv, ..params.clone() };
        row.validate()?;
        let reflex_loop = crate::ReflexLoop::new(&row)?;
        let kp_min = reflex_loop.fold_kp()?;
        let Ok(hopf) = find_hopf(&row, CycleParameter::Kp, kp_min + 1e-6 * kp_min.abs().max(1.0), options.kp_to) else {
            done += options.kp_steps;
            on_slot(done, total);
            continue;
        };
        let mut neighbour: Option<PeriodicOrbit> = None;
        for j in (1..=options.kp_steps).rev() {
            let kp = hopf.param + (options.kp_to - hopf.param) * j as f64 / options.kp_steps as f64;
            let at = Params { kp, ..row.clone() };
            done += 1;
            if crate::hopf::classify(&reflex_loop, kp, kv)? != crate::hopf::Region::IV {
                on_slot(done, total);
                continue;
            }
            let warm = neighbour.as_ref().map(|orbit| analyse_orbit(&at, orbit, &options.orbit));
            let (result, start) = match warm {
                Some(Ok(cycle)) => (Ok(cycle), "neighbour"),
                _ => (cycle_from_simulation(&at, &SettleOptions::default(), &options.orbit).map(|(c, _)| c), "simulation"),
            };
            match result {
                Ok(cycle) => {
                    neighbour = Some(cycle.orbit.clone());
                    points.push(MapPoint { kp, kv, summary: Some(cycle.summary), floquet: Some(cycle.floquet), start: Some(start), failure: None });
                }
                Err(e) => {
                    neighbour = None;
                    points.push(MapPoint { kp, kv, summary: None, floquet: None, start: None, failure: Some(e.to_string()) });
                }
            }
            on_slot(done, total);
        }
    }
    Ok(points)
}

/// Finite-difference step of [`hopf_normal_form`] (the perturbation's largest entry is 1):
/// at the Hopf points of kv = 10..40 the first Lyapunov coefficient agrees to 5 digits
/// between steps 1e-5 and 1e-7 (the tanh switches, SC = 1000, need steps well below 1/SC).
pub const NORMAL_FORM_STEP: f64 = 1e-6;

/// The first Lyapunov coefficient at a Hopf point of the stance model in `parameter`
/// (`normal_form.rs`). It describes amplitudes within the tanh smoothing scale only
/// (docs/cycles.md): compare the direction of the branch for the physical answer.
pub fn hopf_normal_form(params: &Params, parameter: CycleParameter, hopf: &HopfStart) -> Result<super::normal_form::HopfNormalForm, CycleError> {
    let system = StanceCycleSystem::new(&parameter.with(params, hopf.param))?;
    super::normal_form::first_lyapunov_coefficient(&system, &hopf.equilibrium, hopf.omega, NORMAL_FORM_STEP)
}
