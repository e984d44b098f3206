//! Mesh adaptation for the collocation profiles: equidistribution of an estimate of the
//! `(m+1)`-th derivative (de Boor 1973; Russell and Christiansen 1978; the method of AUTO and
//! of DDE-BIFTOOL's `p_remesh`).
//!
//! # Method
//! The collocation error on an interval of length `h` is `O(h^{m+1} |p^{(m+1)}|)`. On each
//! interval `i` the `m`-th derivative of the degree-`m` piecewise polynomial is constant,
//! `D_i = Delta^m p / (h_i / m)^m` (the `m`-th forward difference of the equidistant nodes).
//! Its jump across mesh point `s_i` divided by the mean width of the two intervals estimates
//! `p^{(m+1)}(s_i)`; per interval the estimate is the mean of its two ends (periodic wrap), each
//! state component divided by its scale (its range over the orbit, so that activations in
//! `[0, 1]`, CE lengths of ~0.01 and angles are weighed alike), the largest component taken.
//! The error is then equidistributed by the density
//!
//! ```text
//! rho_i = min(theta_i^{1/(m+1)} + floor * mean(rho), 100 mean(rho))
//! ```
//!
//! (`h_i rho_i` equal on every interval): the new mesh points are where the cumulative
//! integral of `rho` reaches `k / L` of its total. The floor keeps a fraction of the points
//! spread uniformly, so that smooth stretches where the estimate underestimates the error are
//! not starved; the cap bounds the ratio of interval widths. Applied after Newton has
//! converged; the orbit is interpolated onto the new mesh and corrected again
//! ([`correct_adaptive`], which alternates it with the collocation's Newton).
//!
//! # Kinks
//! Equidistribution alone leaves each kink of a piecewise smooth system (the stance model's
//! excitation clip, force cap, slack tendon, steep tanh switches) inside some interval, where
//! the polynomial (and, worse, the variational equation, whose coefficients jump there)
//! converges at first order only: on the stance clonus orbits this left the trivial Floquet
//! multiplier off by 1.7e-2 with 200 intervals. So the zero crossings of the system's
//! switching functions ([`DelaySystem::switching_functions`], located on the converged profile
//! by bisection) become mesh points, as event location does in a time stepper: they split
//! `[0, 1]` into stretches, each gets at least one interval and otherwise its share of the
//! integral of `rho`, equidistributed inside it. At a mesh point on a kink the jump of the
//! `m`-th derivative is genuine and not counted in the estimate.

use super::collocation::{correct, Corrected, NewtonOptions, PeriodicOrbit};
use super::system::DelaySystem;
use super::CycleError;

/// How the mesh is adapted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshAdaptation {
    /// Remesh-and-correct passes after the first convergence (0: keep the mesh).
    pub passes: usize,
    /// Fraction of the mean density added everywhere (see the module docs).
    pub floor: f64,
}

impl Default for MeshAdaptation {
    fn default() -> Self {
        MeshAdaptation { passes: 8, floor: 0.05 }
    }
}

impl MeshAdaptation {
    /// No adaptation: the mesh of the initial guess is kept.
    pub fn none() -> Self {
        MeshAdaptation { passes: 0, floor: 0.05 }
    }
}

fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// Per-interval estimate of `max_k |p_k^{(m+1)}| / scale_k` on the orbit's mesh. At a mesh
/// point with a kink next to it (closer than half of the narrower adjacent interval) the
/// jump of the `m`-th derivative is not a sign of a large `(m+1)`-th one: the new mesh puts a
/// point on the kink and each side is smooth, so the difference is not taken there and the
/// adjacent intervals use their other end only.
pub fn derivative_estimate(orbit: &PeriodicOrbit, kinks: &[f64]) -> Vec<f64> {
    let (n, m, intervals) = (orbit.dim, orbit.degree, orbit.intervals());
    let coefficients: Vec<f64> = (0..=m).map(|j| if (m - j) % 2 == 0 { 1.0 } else { -1.0 } * binomial(m, j)).collect();
    let scales: Vec<f64> = (0..n)
        .map(|k| {
            let (lo, hi) = (0..orbit.nodes()).map(|node| orbit.node(node)[k]).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
            let range = hi - lo;
            // A component that does not move is weighed by its size instead (or 1).
            if range > 1e-12 * (1.0 + lo.abs().max(hi.abs())) { range } else { lo.abs().max(hi.abs()).max(1.0) }
        })
        .collect();
    let widths: Vec<f64> = (0..intervals).map(|i| orbit.mesh[i + 1] - orbit.mesh[i]).collect();
    // m-th derivative per interval and component.
    let mth: Vec<Vec<f64>> = (0..intervals)
        .map(|i| {
            let spacing = widths[i] / m as f64;
            (0..n)
                .map(|k| {
                    let difference: f64 = (0..=m).map(|j| coefficients[j] * orbit.node(i * m + j)[k]).sum();
                    difference / spacing.powi(m as i32)
                })
                .collect()
        })
        .collect();
    // (m+1)-th derivative at mesh point i (between intervals i-1 and i, periodic); None at kinks.
    let at_points: Vec<Option<f64>> = (0..intervals)
        .map(|i| {
            let before = (i + intervals - 1) % intervals;
            let reach = 0.5 * widths[before].min(widths[i]);
            let s = orbit.mesh[i];
            if kinks.iter().any(|k| (k - s).abs() < reach || (k - s - 1.0).abs() < reach || (k - s + 1.0).abs() < reach) {
                return None;
            }
            let width = 0.5 * (widths[before] + widths[i]);
            Some((0..n).map(|k| ((mth[i][k] - mth[before][k]) / width).abs() / scales[k]).fold(0.0_f64, f64::max))
        })
        .collect();
    (0..intervals)
        .map(|i| match (at_points[i], at_points[(i + 1) % intervals]) {
            (Some(a), Some(b)) => 0.5 * (a + b),
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => 0.0,
        })
        .collect()
}

/// Largest density relative to the mean: bounds the ratio of interval widths (about
/// `DENSITY_CAP / floor`) where an estimate blows up.
const DENSITY_CAP: f64 = 100.0;

/// Kinks closer than this (in `s`) to each other or to `s = 0, 1` are merged.
const KINK_MERGE: f64 = 1e-7;

/// A mesh of `intervals` intervals on `[0, 1]` with a point on every kink (`kinks`, in
/// `(0, 1)`; near-duplicates merged) that, between kinks, equidistributes the error estimate of
/// `orbit` (module docs). Each stretch between consecutive kinks gets at least one interval and
/// otherwise a share proportional to its integral of the density.
pub fn adapted_mesh(orbit: &PeriodicOrbit, intervals: usize, floor: f64, kinks: &[f64]) -> Result<Vec<f64>, CycleError> {
    if intervals < 2 {
        return Err(CycleError::InvalidInput(format!("a mesh needs at least 2 intervals, not {intervals}")));
    }
    if !(floor.is_finite() && floor > 0.0) {
        return Err(CycleError::InvalidInput(format!("mesh density floor {floor} must be positive")));
    }
    let m = orbit.degree;
    let estimate = derivative_estimate(orbit, kinks);
    let mut density: Vec<f64> = estimate.iter().map(|t| t.powf(1.0 / (m as f64 + 1.0))).collect();
    if density.iter().any(|d| !d.is_finite()) {
        return Err(CycleError::Numerical("mesh error estimate is not finite".into()));
    }
    let widths: Vec<f64> = (0..orbit.intervals()).map(|i| orbit.mesh[i + 1] - orbit.mesh[i]).collect();
    let mean: f64 = density.iter().zip(&widths).map(|(d, h)| d * h).sum();
    // A constant profile (the zero-amplitude orbit) has no estimate: keep the points uniform.
    let (lift, cap) = if mean > 0.0 { (floor * mean, DENSITY_CAP * mean) } else { (1.0, f64::INFINITY) };
    density.iter_mut().for_each(|d| *d = (*d + lift).min(cap));
    let mut cumulative = Vec::with_capacity(widths.len() + 1);
    cumulative.push(0.0);
    for (d, h) in density.iter().zip(&widths) {
        let last = *cumulative.last().expect("non-empty");
        cumulative.push(last + d * h);
    }
    // Mass from 0 to s, and its inverse.
    let mass = |s: f64| {
        let (i, xi) = super::collocation::locate(&orbit.mesh, s);
        cumulative[i] + xi * (cumulative[i + 1] - cumulative[i])
    };
    let position = |target: f64| {
        let i = match cumulative.binary_search_by(|c| c.total_cmp(&target)) {
            Ok(i) => i.min(widths.len() - 1),
            Err(i) => i.saturating_sub(1).min(widths.len() - 1),
        };
        let span = cumulative[i + 1] - cumulative[i];
        let frac = if span > 0.0 { ((target - cumulative[i]) / span).clamp(0.0, 1.0) } else { 0.0 };
        orbit.mesh[i] + frac * widths[i]
    };
    let mut breaks = vec![0.0];
    let mut sorted: Vec<f64> = kinks.iter().copied().filter(|k| k.is_finite() && *k > KINK_MERGE && *k < 1.0 - KINK_MERGE).collect();
    sorted.sort_by(f64::total_cmp);
    for k in sorted {
        if k - breaks.last().expect("non-empty") > KINK_MERGE {
            breaks.push(k);
        }
    }
    if 1.0 - breaks.last().expect("non-empty") <= KINK_MERGE {
        breaks.pop();
    }
    breaks.push(1.0);
    let segments = breaks.len() - 1;
    if segments > intervals {
        return Err(CycleError::InvalidInput(format!("{} kinks on the orbit need more than the {intervals} mesh intervals", segments - 1)));
    }
    // Intervals per segment: one each, the rest by largest remainder of the density share.
    let masses: Vec<f64> = (0..segments).map(|j| mass(breaks[j + 1]) - mass(breaks[j])).collect();
    let total: f64 = masses.iter().sum();
    let spare = (intervals - segments) as f64;
    let shares: Vec<f64> = masses.iter().map(|w| spare * w / total).collect();
    let mut counts: Vec<usize> = shares.iter().map(|s| 1 + s.floor() as usize).collect();
    let mut left = intervals - counts.iter().sum::<usize>();
    let mut order: Vec<usize> = (0..segments).collect();
    order.sort_by(|a, b| (shares[*b] - shares[*b].floor()).total_cmp(&(shares[*a] - shares[*a].floor())));
    for &j in order.iter().cycle() {
        if left == 0 {
            break;
        }
        counts[j] += 1;
        left -= 1;
    }
    let mut mesh = Vec::with_capacity(intervals + 1);
    for j in 0..segments {
        let (a, b) = (breaks[j], breaks[j + 1]);
        let (ma, mb) = (mass(a), mass(b));
        mesh.push(a);
        for q in 1..counts[j] {
            let s = position(ma + (mb - ma) * q as f64 / counts[j] as f64);
            mesh.push(s.clamp(a, b));
        }
    }
    mesh.push(1.0);
    // Strictly increasing (equal points would make an empty interval).
    for k in 1..mesh.len() {
        if !(mesh[k] > mesh[k - 1]) {
            return Err(CycleError::Numerical(format!("adapted mesh is not increasing at point {k} ({} after {})", mesh[k], mesh[k - 1])));
        }
    }
    Ok(mesh)
}

/// Whether every kink lies on a mesh point: within `1e-3` of the width of the interval it
/// falls in, or within `1e-10`.
pub fn kinks_on_mesh(mesh: &[f64], kinks: &[f64]) -> bool {
    kinks.iter().all(|&k| {
        let (i, xi) = super::collocation::locate(mesh, k);
        let h = mesh[i + 1] - mesh[i];
        let distance = (xi.min(1.0 - xi)) * h;
        distance <= 1e-3 * h || distance <= 1e-10
    })
}

/// Ratio of the largest to the smallest interval of a mesh.
pub fn mesh_ratio(mesh: &[f64]) -> f64 {
    let widths = mesh.windows(2).map(|w| w[1] - w[0]);
    let (lo, hi) = widths.fold((f64::INFINITY, 0.0_f64), |(lo, hi), h| (lo.min(h), hi.max(h)));
    hi / lo
}

/// Times `s in (0, 1)` where a switching function of `system` changes sign along `orbit`
/// (sampled at `samples_per_interval` points per mesh interval, refined by bisection to 1e-13).
pub fn kink_times<S: DelaySystem>(system: &S, orbit: &PeriodicOrbit, samples_per_interval: usize) -> Vec<f64> {
    let n = orbit.dim;
    let delay_s = system.delay() / orbit.period;
    let mut x = vec![0.0; n];
    let mut xd = vec![0.0; n];
    let mut dx = vec![0.0; n];
    let mut values = Vec::new();
    let mut evaluate = |s: f64, out: &mut Vec<f64>| {
        orbit.eval(s, &mut x, &mut dx);
        orbit.eval(s - delay_s, &mut xd, &mut dx);
        out.clear();
        system.switching_functions(&x, &xd, out);
    };
    evaluate(0.0, &mut values);
    if values.is_empty() {
        return Vec::new();
    }
    let count = values.len();
    let mut times: Vec<f64> = (0..orbit.intervals())
        .flat_map(|i| (0..samples_per_interval.max(1)).map(move |j| (i, j)))
        .map(|(i, j)| orbit.mesh[i] + (orbit.mesh[i + 1] - orbit.mesh[i]) * j as f64 / samples_per_interval.max(1) as f64)
        .collect();
    times.push(1.0);
    let mut samples = Vec::with_capacity(times.len());
    for &t in &times {
        evaluate(t, &mut values);
        samples.push(values.clone());
    }
    let mut kinks = Vec::new();
    let mut probe = Vec::with_capacity(count);
    for w in 0..times.len() - 1 {
        for f in 0..count {
            let (va, vb) = (samples[w][f], samples[w + 1][f]);
            if !(va.is_finite() && vb.is_finite()) || (va < 0.0) == (vb < 0.0) {
                continue;
            }
            let (mut a, mut b, mut fa) = (times[w], times[w + 1], va);
            while b - a > 1e-13 {
                let mid = 0.5 * (a + b);
                evaluate(mid, &mut probe);
                if (probe[f] < 0.0) == (fa < 0.0) {
                    a = mid;
                    fa = probe[f];
                } else {
                    b = mid;
                }
            }
            let kink = 0.5 * (a + b);
            if kink > 0.0 && kink < 1.0 {
                kinks.push(kink);
            }
        }
    }
    kinks.sort_by(f64::total_cmp);
    kinks.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    kinks
}

/// Newton, then up to `adaptation.passes` times: a mesh with points on the kinks of the
/// converged orbit that equidistributes its error estimate between them (`mesh.rs`), the
/// orbit interpolated onto it and corrected again. Stops early once every kink of the
/// corrected orbit lies on the mesh (within `1e-3` of its interval, or `1e-10`) after a first
/// pass: the kinks move as the orbit is corrected, so fitting them is a fixed-point
/// iteration. The number of intervals and the degree are those of `guess`.
pub fn correct_adaptive<S: DelaySystem>(system: &S, guess: &PeriodicOrbit, options: &NewtonOptions, adaptation: &MeshAdaptation) -> Result<Corrected, CycleError> {
    let corrected = correct(system, guess, options)?;
    adapt_mesh(system, corrected, options, adaptation)
}

/// The mesh adaptation of [`correct_adaptive`] for an orbit `corrected` already on its mesh.
pub fn adapt_mesh<S: DelaySystem>(system: &S, mut corrected: Corrected, options: &NewtonOptions, adaptation: &MeshAdaptation) -> Result<Corrected, CycleError> {
    for pass in 0..adaptation.passes {
        let kinks = kink_times(system, &corrected.orbit, 4);
        if pass > 0 && (kinks.is_empty() || kinks_on_mesh(&corrected.orbit.mesh, &kinks)) {
            break;
        }
        // More kinks than 60 % of the intervals would leave too little room to equidistribute:
        // the mesh is then adapted without fitting them (the trivial multiplier shows it).
        let fitted: &[f64] = if 5 * (kinks.len() + 1) <= 3 * corrected.orbit.intervals() { &kinks } else { &[] };
        let mesh = adapted_mesh(&corrected.orbit, corrected.orbit.intervals(), adaptation.floor, fitted)?;
        let remeshed = corrected.orbit.remeshed(mesh, corrected.orbit.degree);
        let again = correct(system, &remeshed, options)?;
        corrected = Corrected { iterations: corrected.iterations + again.iterations, ..again };
    }
    Ok(corrected)
}
