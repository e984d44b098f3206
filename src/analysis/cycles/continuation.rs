//! Pseudo-arclength continuation of a family of periodic orbits in one parameter, started
//! at a Hopf point.
//!
//! # Equations
//! Unknowns `z = (node values, T, p)`. To the collocation equations of `collocation.rs`
//! (with the system built at parameter `p`, the phase condition against the predicted orbit)
//! is added
//!
//! ```text
//! <t, z - z_prev>_W - ds = 0
//! ```
//! with `t` the unit (in `W`) tangent: the secant of the last two points, and at the Hopf
//! point the direction `(Re(v e^{2 pi i s}), 0, 0)` of the critical eigenvector `v` (the
//! zero-amplitude orbit at the Hopf point is the first point of the branch). `W` weighs each
//! state component by `1 / (nodes scale_k^2)` (a discrete mean-square norm of the profile), the
//! period by `1 / T_hopf^2` and the parameter by `1 / param_scale^2`. The Jacobian column for
//! `p` is a forward difference of the residual (step `1e-7 (1 + |p|)`); everything else is
//! exact. The step `ds` grows by 1.5 after easy corrections (<= 3 Newton steps), shrinks by
//! 0.6 after hard ones (>= 7) and halves on failure.
//!
//! # Detection
//! Between consecutive orbits, a change of the number of nontrivial multipliers outside the
//! unit circle is reported with the multiplier nearest the unit circle: real near +1 a fold
//! of cycles, real near -1 a period doubling, a complex pair a torus (Neimark-Sacker).

use super::collocation::{Collocation, NewtonOptions, PeriodicOrbit};
use super::floquet::{floquet_multipliers, Floquet, Multiplier};
use super::sparse::{split_dense_row, BorderedLu, SparseMatrix};
use super::system::DelaySystem;
use super::CycleError;
use crate::analysis::linear_dde::C64;
use nalgebra::DVector;
use serde::Serialize;

/// A Hopf point to start from.
#[derive(Clone, Debug, PartialEq)]
pub struct HopfStart {
    /// Parameter value at the Hopf point.
    pub param: f64,
    /// The equilibrium there.
    pub equilibrium: Vec<f64>,
    /// Crossing angular frequency, [rad per time unit].
    pub omega: f64,
    /// Critical eigenvector, `Delta(i omega) v = 0`.
    pub eigenvector: Vec<C64>,
}

/// Options of [`continue_from_hopf`].
#[derive(Clone, Debug, PartialEq)]
pub struct ContinuationOptions {
    pub intervals: usize,
    pub degree: usize,
    /// First arclength step (in the `W` norm).
    pub initial_step: f64,
    pub max_step: f64,
    pub min_step: f64,
    /// Orbits computed, the Hopf point not counted.
    pub max_points: usize,
    /// The branch stops when the parameter leaves `[param_min, param_max]`.
    pub param_min: f64,
    pub param_max: f64,
    /// Typical size of each state component, for the arclength norm.
    pub state_scales: Vec<f64>,
    /// Typical size of the parameter, for the arclength norm.
    pub param_scale: f64,
    pub newton: NewtonOptions,
    /// Floquet multipliers kept per orbit (0: do not compute them).
    pub floquet_keep: usize,
}

/// One orbit of a branch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BranchPoint {
    pub param: f64,
    pub orbit: PeriodicOrbit,
    pub floquet: Option<Floquet>,
    pub newton_iterations: usize,
}

/// The kind of bifurcation of cycles a multiplier crossing indicates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum CycleBifurcation {
    /// A real multiplier through +1.
    FoldOfCycles,
    /// A real multiplier through -1.
    PeriodDoubling,
    /// A complex pair through the unit circle.
    Torus,
}

/// A change of stability between two consecutive orbits.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BranchEvent {
    pub kind: CycleBifurcation,
    /// Index of the orbit after the change.
    pub index: usize,
    /// Parameter interval containing the crossing.
    pub param_before: f64,
    pub param_after: f64,
    /// The crossing multiplier (on the orbit after the change).
    pub multiplier: Multiplier,
    pub unstable_before: usize,
    pub unstable_after: usize,
}

/// A computed branch.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Branch {
    pub hopf_param: f64,
    pub hopf_period: f64,
    pub points: Vec<BranchPoint>,
    pub events: Vec<BranchEvent>,
    /// Why the continuation stopped.
    pub stop_reason: String,
}

/// Uniform mesh on `[0, 1]`.
pub fn uniform_mesh(intervals: usize) -> Vec<f64> {
    (0..=intervals).map(|i| i as f64 / intervals as f64).collect()
}

/// The first-order orbit at a Hopf point: `x* + amplitude Re(v e^{2 pi i s})` (amplitude 0
/// gives the equilibrium as a constant orbit), `T = 2 pi / omega`.
pub fn hopf_orbit(hopf: &HopfStart, amplitude: f64, intervals: usize, degree: usize) -> PeriodicOrbit {
    let dim = hopf.equilibrium.len();
    let mut orbit = PeriodicOrbit { dim, degree, mesh: uniform_mesh(intervals), values: Vec::new(), period: 2.0 * std::f64::consts::PI / hopf.omega };
    for k in 0..orbit.nodes() {
        let s = orbit.node_time(k);
        let rot = C64::new(0.0, 2.0 * std::f64::consts::PI * s).exp();
        for c in 0..dim {
            orbit.values.push(hopf.equilibrium[c] + amplitude * (hopf.eigenvector[c] * rot).re);
        }
    }
    orbit
}

struct Extended {
    values: Vec<f64>,
    period: f64,
    param: f64,
}

impl Extended {
    fn of(orbit: &PeriodicOrbit, param: f64) -> Self {
        Extended { values: orbit.values.clone(), period: orbit.period, param }
    }
    fn vector(&self) -> DVector<f64> {
        let mut v = DVector::zeros(self.values.len() + 2);
        v.as_mut_slice()[..self.values.len()].copy_from_slice(&self.values);
        v[self.values.len()] = self.period;
        v[self.values.len() + 1] = self.param;
        v
    }
}

/// Continues the orbits born at `hopf` in the parameter `p`, with `build(p)` the system.
pub fn continue_from_hopf<S, F>(build: F, hopf: &HopfStart, options: &ContinuationOptions) -> Result<Branch, CycleError>
where
    S: DelaySystem,
    F: Fn(f64) -> Result<S, CycleError>,
{
    let dim = hopf.equilibrium.len();
    if options.state_scales.len() != dim || hopf.eigenvector.len() != dim {
        return Err(CycleError::InvalidInput(format!("{dim} states but {} scales / {} eigenvector entries", options.state_scales.len(), hopf.eigenvector.len())));
    }
    if !(options.degree >= 2 && options.intervals >= 2) {
        return Err(CycleError::InvalidInput(format!("mesh of {} intervals of degree {} is too coarse", options.intervals, options.degree)));
    }
    let base = hopf_orbit(hopf, 0.0, options.intervals, options.degree);
    let nodes = base.nodes();
    let hopf_period = base.period;
    // Weights of the arclength inner product.
    let mut weights = Vec::with_capacity(dim * nodes + 2);
    for _ in 0..nodes {
        for s in &options.state_scales {
            weights.push(1.0 / (nodes as f64 * s * s));
        }
    }
    weights.push(1.0 / (hopf_period * hopf_period));
    weights.push(1.0 / (options.param_scale * options.param_scale));
    let weights = DVector::from_vec(weights);
    let norm = |v: &DVector<f64>| v.component_mul(v).dot(&weights).sqrt();

    let direction_orbit = hopf_orbit(hopf, 1.0, options.intervals, options.degree);
    let mut tangent = Extended::of(&direction_orbit, hopf.param).vector() - Extended::of(&base, hopf.param).vector();
    let tn = norm(&tangent);
    if !(tn > 0.0 && tn.is_finite()) {
        return Err(CycleError::Numerical("critical eigenvector is zero".into()));
    }
    tangent /= tn;

    let mut previous = Extended::of(&base, hopf.param).vector();
    let mut ds = options.initial_step;
    let mut points: Vec<BranchPoint> = Vec::new();
    let mut events = Vec::new();
    let stop_reason;
    loop {
        if points.len() >= options.max_points {
            stop_reason = format!("computed {} orbits", points.len());
            break;
        }
        let predicted = &previous + &tangent * ds;
        match correct_extended(&build, &base, &predicted, &tangent, &weights, &previous, ds, &options.newton) {
            Ok((z, iterations)) => {
                let (orbit, param) = unpack(&base, &z);
                if !(param >= options.param_min && param <= options.param_max) {
                    stop_reason = format!("parameter left [{}, {}] at {param}", options.param_min, options.param_max);
                    break;
                }
                let floquet = if options.floquet_keep > 0 {
                    Some(floquet_multipliers(&build(param)?, &orbit, options.floquet_keep)?)
                } else {
                    None
                };
                if let (Some(before), Some(after)) = (points.last().and_then(|p: &BranchPoint| p.floquet.as_ref()), floquet.as_ref()) {
                    if before.unstable_count != after.unstable_count {
                        let crossing = nearest_unit_circle(after).unwrap_or(after.trivial);
                        events.push(BranchEvent {
                            kind: classify(crossing),
                            index: points.len(),
                            param_before: points.last().map_or(param, |p| p.param),
                            param_after: param,
                            multiplier: crossing,
                            unstable_before: before.unstable_count,
                            unstable_after: after.unstable_count,
                        });
                    }
                }
                let mut secant = &z - &previous;
                let sn = norm(&secant);
                if sn > 0.0 {
                    secant /= sn;
                    tangent = secant;
                }
                previous = z;
                points.push(BranchPoint { param, orbit, floquet, newton_iterations: iterations });
                if iterations <= 3 {
                    ds = (ds * 1.5).min(options.max_step);
                } else if iterations >= 7 {
                    ds *= 0.6;
                }
            }
            Err(error) => {
                ds *= 0.5;
                if ds < options.min_step {
                    if points.is_empty() {
                        return Err(CycleError::NoConvergence { iterations: 0, detail: format!("no orbit near the Hopf point: {error}") });
                    }
                    stop_reason = format!("step fell below {} ({error})", options.min_step);
                    break;
                }
            }
        }
    }
    Ok(Branch { hopf_param: hopf.param, hopf_period, points, events, stop_reason })
}

fn unpack(base: &PeriodicOrbit, z: &DVector<f64>) -> (PeriodicOrbit, f64) {
    let len = base.values.len();
    let mut orbit = base.clone();
    orbit.values.copy_from_slice(&z.as_slice()[..len]);
    orbit.period = z[len];
    (orbit, z[len + 1])
}

/// Newton on the extended system from `predicted`.
#[allow(clippy::too_many_arguments)]
fn correct_extended<S, F>(
    build: &F,
    base: &PeriodicOrbit,
    predicted: &DVector<f64>,
    tangent: &DVector<f64>,
    weights: &DVector<f64>,
    previous: &DVector<f64>,
    ds: f64,
    newton: &NewtonOptions,
) -> Result<(DVector<f64>, usize), CycleError>
where
    S: DelaySystem,
    F: Fn(f64) -> Result<S, CycleError>,
{
    let (reference, _) = unpack(base, predicted);
    let weighted_tangent = tangent.component_mul(weights);
    let mut z = predicted.clone();
    let size = z.len();
    for iteration in 1..=newton.max_iterations {
        let (orbit, param) = unpack(base, &z);
        let system = build(param)?;
        let lin = Collocation { system: &system }.linearise(&orbit, &reference, true)?;
        let h = 1e-7 * (1.0 + param.abs());
        let shifted = build(param + h)?;
        let lin_h = Collocation { system: &shifted }.linearise(&orbit, &reference, false)?;
        let inner = size - 1;
        let mut jac = SparseMatrix { size, entries: lin.jacobian.entries };
        for row in 0..inner {
            jac.add(row, inner, (lin_h.residual[row] - lin.residual[row]) / h);
        }
        for col in 0..size {
            jac.add(inner, col, weighted_tangent[col]);
        }
        let mut negative: Vec<f64> = lin.residual.iter().map(|v| -v).collect();
        negative.push(ds - weighted_tangent.dot(&(&z - previous)));
        let phase_row = split_dense_row(&mut jac, inner - 1);
        let arclength_row = split_dense_row(&mut jac, inner);
        let step = DVector::from_vec(BorderedLu::new(&jac, vec![phase_row, arclength_row])?.solve(&negative)?);
        z += &step;
        let scale = z.amax();
        let step_norm = step.amax();
        if !step_norm.is_finite() || !(z[size - 2] > 0.0) {
            return Err(CycleError::NoConvergence { iterations: iteration, detail: "Newton diverged".into() });
        }
        if step_norm <= newton.step_tolerance * (1.0 + scale) {
            return Ok((z, iteration));
        }
    }
    Err(CycleError::NoConvergence { iterations: newton.max_iterations, detail: "extended Newton did not converge".into() })
}

fn nearest_unit_circle(f: &Floquet) -> Option<Multiplier> {
    f.multipliers.iter().copied().min_by(|a, b| (a.modulus - 1.0).abs().total_cmp(&(b.modulus - 1.0).abs()))
}

fn classify(m: Multiplier) -> CycleBifurcation {
    if m.im.abs() > 1e-8 * m.modulus.max(1e-300) {
        CycleBifurcation::Torus
    } else if m.re > 0.0 {
        CycleBifurcation::FoldOfCycles
    } else {
        CycleBifurcation::PeriodDoubling
    }
}

