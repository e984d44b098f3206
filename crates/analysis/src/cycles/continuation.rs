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
//! exact. Newton is damped by the natural monotonicity test. The step `ds` grows by 1.4
//! after easy corrections (at most `easy_iterations` Newton steps), shrinks by 0.6 after hard
//! ones (4 more) and halves on failure.
//!
//! # Detection
//! Between consecutive orbits, a change of the number of nontrivial multipliers outside the
//! unit circle is reported with the multiplier nearest the unit circle: real near +1 a fold
//! of cycles, real near -1 a period doubling, a complex pair a torus (Neimark-Sacker).

use super::collocation::{Collocation, Corrected, NewtonOptions, PeriodicOrbit};
use super::mesh::adapt_mesh;
use super::mesh::MeshAdaptation;
use super::floquet::{floquet_multipliers, Floquet, Multiplier};
use super::sparse::{split_dense_row, BorderedLu, SparseMatrix};
use super::system::DelaySystem;
use super::CycleError;
use crate::linear_dde::C64;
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
    /// The mesh is adapted (`mesh.rs`: kinks on mesh points, equidistribution between them)
    /// after every `remesh_every` accepted orbits (0: the uniform mesh is kept).
    pub remesh_every: usize,
    /// Density floor of the mesh adaptation.
    pub mesh_floor: f64,
    /// Most remesh-and-correct passes per adaptation.
    pub remesh_passes: usize,
    /// The step grows after corrections of at most this many Newton steps and shrinks after
    /// `easy_iterations + 4` or more.
    pub easy_iterations: usize,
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
    /// The parameter of the first orbit outside `[param_min, param_max]`, when that is
    /// what stopped the branch (the orbit itself is not kept).
    pub left_range_at: Option<f64>,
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
    continue_from_hopf_observed(build, hopf, options, &mut |_| {})
}

/// As [`continue_from_hopf`], calling `on_orbit` with each orbit as it is accepted (progress).
pub fn continue_from_hopf_observed<S, F>(build: F, hopf: &HopfStart, options: &ContinuationOptions, on_orbit: &mut dyn FnMut(&BranchPoint)) -> Result<Branch, CycleError>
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
    let mut base = hopf_orbit(hopf, 0.0, options.intervals, options.degree);
    let hopf_period = base.period;
    let mut weights = arclength_weights(&base, &options.state_scales, hopf_period, options.param_scale);
    let norm = |v: &DVector<f64>, weights: &DVector<f64>| v.component_mul(v).dot(weights).sqrt();

    let direction_orbit = hopf_orbit(hopf, 1.0, options.intervals, options.degree);
    let mut tangent = Extended::of(&direction_orbit, hopf.param).vector() - Extended::of(&base, hopf.param).vector();
    let tn = norm(&tangent, &weights);
    if !(tn > 0.0 && tn.is_finite()) {
        return Err(CycleError::Numerical("critical eigenvector is zero".into()));
    }
    tangent /= tn;

    let mut previous = Extended::of(&base, hopf.param).vector();
    let mut ds = options.initial_step;
    let mut points: Vec<BranchPoint> = Vec::new();
    let mut events = Vec::new();
    let stop_reason;
    let mut left_range_at = None;
    loop {
        if points.len() >= options.max_points {
            stop_reason = format!("computed {} orbits", points.len());
            break;
        }
        let predicted = &previous + &tangent * ds;
        let attempt = correct_extended(&build, &base, &predicted, &tangent, &weights, &previous, ds, &options.newton);
        match attempt {
            Ok((z, iterations)) => {
                let (orbit, param) = unpack(&base, &z);
                if !(param >= options.param_min && param <= options.param_max) {
                    stop_reason = format!("parameter left [{}, {}] at {param}", options.param_min, options.param_max);
                    left_range_at = Some(param);
                    break;
                }
                let system = build(param)?;
                // The kinks of the new orbit have moved off the mesh fitted to the last one:
                // at the fixed parameter, adapt the mesh to it (kinks on mesh points,
                // equidistribution) and correct again, so that its multipliers are accurate;
                // the last orbit is interpolated onto the new mesh for the secant.
                let remesh = options.remesh_every > 0 && (points.len() + 1).is_multiple_of(options.remesh_every);
                let smooth = remesh && super::mesh::kink_times(&system, &orbit, 4).is_empty();
                let smooth_mesh = if smooth { Some(super::mesh::adapted_mesh(&orbit, orbit.intervals(), options.mesh_floor, &[])?) } else { None };
                // A smooth orbit keeps its mesh unless the adapted one differs by more than 25 %
                // in some interval: each remesh perturbs the discretisation, and near the Hopf
                // point the amplitude is hypersensitive to that.
                let keep = smooth_mesh.as_ref().is_some_and(|mesh| {
                    mesh.windows(2).zip(orbit.mesh.windows(2)).all(|(a, b)| {
                        let ratio = (a[1] - a[0]) / (b[1] - b[0]);
                        ratio > 0.8 && ratio < 1.25
                    })
                });
                let (orbit, z, z_before) = if remesh && smooth && keep {
                    (orbit, z, previous.clone())
                } else if remesh && smooth {
                    // No kinks: equidistribute and interpolate, without correcting at the fixed
                    // parameter (near the Hopf point that is ill-conditioned: the amplitude
                    // moves by A / (2 eps) per unit of the parameter); the next step corrects.
                    let mesh = smooth_mesh.clone().unwrap_or_else(|| orbit.mesh.clone());
                    let (before, before_param) = unpack(&base, &previous);
                    let before = before.remeshed(mesh.clone(), orbit.degree);
                    base = PeriodicOrbit { values: vec![0.0; orbit.values.len()], ..orbit.remeshed(mesh.clone(), orbit.degree) };
                    weights = arclength_weights(&base, &options.state_scales, hopf_period, options.param_scale);
                    let moved = orbit.remeshed(mesh, orbit.degree);
                    let z_moved = Extended::of(&moved, param).vector();
                    // The orbit reported is the corrected one, on the mesh it was corrected on.
                    (orbit, z_moved, Extended::of(&before, before_param).vector())
                } else if remesh {
                    let adaptation = MeshAdaptation { passes: options.remesh_passes, floor: options.mesh_floor };
                    match adapt_mesh(&system, Corrected { orbit: orbit.clone(), iterations, residual: 0.0 }, &options.newton, &adaptation) {
                        Ok(refined) => {
                            let (before, before_param) = unpack(&base, &previous);
                            let before = before.remeshed(refined.orbit.mesh.clone(), refined.orbit.degree);
                            base = PeriodicOrbit { values: vec![0.0; refined.orbit.values.len()], ..refined.orbit.clone() };
                            weights = arclength_weights(&base, &options.state_scales, hopf_period, options.param_scale);
                            let z = Extended::of(&refined.orbit, param).vector();
                            (refined.orbit, z, Extended::of(&before, before_param).vector())
                        }
                        // Keep the orbit on the old mesh (its trivial multiplier says how good it is).
                        Err(_) => (orbit, z, previous.clone()),
                    }
                } else {
                    (orbit, z, previous.clone())
                };
                let floquet = if options.floquet_keep > 0 {
                    Some(floquet_multipliers(&system, &orbit, options.floquet_keep)?)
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
                let mut secant = &z - &z_before;
                let sn = norm(&secant, &weights);
                if sn > 0.0 {
                    secant /= sn;
                    tangent = secant;
                }
                previous = z;
                points.push(BranchPoint { param, orbit, floquet, newton_iterations: iterations });
                on_orbit(points.last().expect("just pushed"));
                // Newton from the secant predictor needs ~6 steps to 1e-9 even for small ds on
                // the saturating orbits (the kinks, on mesh points, cross nearby Gauss points
                // as the orbit moves, so the Jacobian jumps): growing only after <= 3 kept the
                // step flat and the branch stalled near kp = 160 at kv = 20.
                if iterations <= options.easy_iterations {
                    ds = (ds * 1.4).min(options.max_step);
                } else if iterations >= options.easy_iterations + 4 {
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
    Ok(Branch { hopf_param: hopf.param, hopf_period, points, events, stop_reason, left_range_at })
}

/// Weights of the arclength inner product: per node the share of `[0, 1]` it represents on
/// the mesh (a quadrature of the mean square of the profile, so that crowding points at kinks
/// does not weigh those stretches more), over the state scale squared; the period over
/// `T_hopf^2`, the parameter over its scale squared.
fn arclength_weights(base: &PeriodicOrbit, state_scales: &[f64], hopf_period: f64, param_scale: f64) -> DVector<f64> {
    let (m, intervals) = (base.degree, base.intervals());
    let mut node_share = vec![0.0; base.nodes()];
    for i in 0..intervals {
        let h = base.mesh[i + 1] - base.mesh[i];
        for j in 0..=m {
            node_share[i * m + j] += if j == 0 || j == m { 0.5 * h / m as f64 } else { h / m as f64 };
        }
    }
    let mut weights = Vec::with_capacity(base.dim * base.nodes() + 2);
    for share in node_share {
        for s in state_scales {
            weights.push(share / (s * s));
        }
    }
    weights.push(1.0 / (hopf_period * hopf_period));
    weights.push(1.0 / (param_scale * param_scale));
    DVector::from_vec(weights)
}

fn unpack(base: &PeriodicOrbit, z: &DVector<f64>) -> (PeriodicOrbit, f64) {
    let len = base.values.len();
    let mut orbit = base.clone();
    orbit.values.copy_from_slice(&z.as_slice()[..len]);
    orbit.period = z[len];
    (orbit, z[len + 1])
}

/// Simplified-Newton corrections that shrink at least this fast reuse the last LU.
const CHORD_CONTRACTION: f64 = 0.3;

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
    let weighted = |v: &DVector<f64>| v.component_mul(v).dot(weights).sqrt();
    // The LU of the last Jacobian and the simplified Newton correction it gave at the current
    // point (computed by the damping test of the last step), with its contraction ratio.
    let mut lu: Option<BorderedLu> = None;
    let mut pending: Option<(DVector<f64>, f64)> = None;
    for iteration in 1..=newton.max_iterations {
        // While the simplified (chord) corrections contract fast, reuse the factorisation:
        // the LU is most of the cost (its share of a branch: BENCHMARKS.md, 'Figures
        // behind code comments') and the tanh switches
        // keep Newton near linear convergence anyway.
        let step = match pending.take() {
            Some((simplified, contraction)) if contraction < CHORD_CONTRACTION && lu.is_some() => simplified,
            _ => {
                let (orbit, param) = unpack(base, &z);
                let system = build(param)?;
                let lin = Collocation { system: &system }.linearise(&orbit, &reference, true)?;
                // Central difference: the residual is piecewise smooth in the parameter (the
                // clip of the excitation), where a one-sided difference is off by the kink.
                let h = 1e-6 * (1.0 + param.abs());
                let plus = Collocation { system: &build(param + h)? }.linearise(&orbit, &reference, false)?;
                let minus = Collocation { system: &build(param - h)? }.linearise(&orbit, &reference, false)?;
                let inner = size - 1;
                let mut jac = SparseMatrix { size, entries: lin.jacobian.entries };
                for row in 0..inner {
                    jac.add(row, inner, (plus.residual[row] - minus.residual[row]) / (2.0 * h));
                }
                for col in 0..size {
                    jac.add(inner, col, weighted_tangent[col]);
                }
                let mut negative: Vec<f64> = lin.residual.iter().map(|v| -v).collect();
                negative.push(ds - weighted_tangent.dot(&(&z - previous)));
                let phase_row = split_dense_row(&mut jac, inner - 1);
                let arclength_row = split_dense_row(&mut jac, inner);
                let factored = BorderedLu::new(&jac, vec![phase_row, arclength_row])?;
                let step = DVector::from_vec(factored.solve(&negative)?);
                lu = Some(factored);
                step
            }
        };
        let lu_ref = lu.as_ref().expect("factorised above");
        // Damped as in `collocation::correct` (Deuflhard's natural monotonicity test, in the
        // arclength norm): undamped, the first steps overshoot where the orbit starts to
        // saturate and the basin was a few hundredths of the arclength.
        let step_size = weighted(&step);
        let mut factor = 1.0;
        let mut accepted_simplified = None;
        for _ in 0..8 {
            let trial = &z + &step * factor;
            let (trial_orbit, trial_param) = unpack(base, &trial);
            let simplified = if trial_orbit.period > 0.0 {
                build(trial_param)
                    .and_then(|sys| Collocation { system: &sys }.linearise(&trial_orbit, &reference, false))
                    .and_then(|l| {
                        let mut neg: Vec<f64> = l.residual.iter().map(|v| -v).collect();
                        neg.push(ds - weighted_tangent.dot(&(&trial - previous)));
                        lu_ref.solve(&neg)
                    })
                    .ok()
                    .map(DVector::from_vec)
            } else {
                None
            };
            if let Some(simplified) = simplified {
                let size_simplified = weighted(&simplified);
                if size_simplified <= (1.0 - 0.25 * factor) * step_size || step_size < 1e-9 {
                    accepted_simplified = Some((simplified, size_simplified / step_size.max(1e-300)));
                    break;
                }
            }
            factor *= 0.5;
        }
        let step = step * factor;
        z += &step;
        let scale = z.amax();
        // A damped step is never the last.
        let step_norm = if factor == 1.0 { step.amax() } else { f64::INFINITY };
        if !step.amax().is_finite() || !(z[size - 2] > 0.0) {
            return Err(CycleError::NoConvergence { iterations: iteration, detail: "Newton diverged".into() });
        }
        if step_norm <= newton.step_tolerance * (1.0 + scale) {
            return Ok((z, iteration));
        }
        pending = if factor == 1.0 { accepted_simplified } else { None };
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

