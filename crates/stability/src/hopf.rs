//! Fold line and Hopf curve in the `(kp, kv)` plane by D-subdivision, their special points,
//! and the regions I-IV of Fig. 4.
//!
//! # Equations
//! With the loop transfer functions of [`ReflexLoop`] (`stance.rs`),
//! `det Delta(lambda; kp, kv) = det M(lambda) (1 - h_theta(lambda) kp - h_omega(lambda) kv)`,
//! `h = exp(-lambda tau) g`. A root crosses the imaginary axis at `lambda = i w` exactly when
//!
//! ```text
//! Re h_theta(iw) kp + Re h_omega(iw) kv = 1
//! Im h_theta(iw) kp + Im h_omega(iw) kv = 0
//! ```
//! a 2x2 linear system (determinant `w |h_theta|^2 > 0` since `g_omega = iw g_theta`). Sweeping
//! `w > 0` traces the whole Hopf curve without continuation; `w -> 0` ends on the fold line
//! `kp_min = 1/g_theta(0)` at the **Bogdanov-Takens** point, where the second equation over
//! `w` gives `kv_BT = kp_min (tau - g_theta'(0) / g_theta(0))` (exact derivative).
//! The **turning point** is the largest kp on the curve (`dkp/dw = 0`, golden section), the
//! **fold-Hopf** point the next `w` where `kp(w) = kp_min` (bisection).
//!
//! # Regions (Fig. 4)
//! Counted from the right-half-plane eigenvalues of the discretised generator:
//! I: a real root and a complex pair unstable (falls; limit cycles unstable), II: only a
//! real root (falls), III: none (stable posture), IV: only complex pairs (oscillates:
//! limit cycles, clonus).

use super::linear_dde::C64;
use super::roots::{generator_eigenvalues, RootOptions};
use super::stance::ReflexLoop;
use super::AnalysisError;
use reflex_model::Params;
use serde::Serialize;

/// A point of the Hopf curve: gains and the crossing frequency.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HopfPoint {
    /// [1/m]
    pub kp: f64,
    /// [s/m]
    pub kv: f64,
    /// Angular frequency of the crossing pair, [rad/s].
    pub omega: f64,
}

/// A point in the gain plane.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct GainPoint {
    /// [1/m]
    pub kp: f64,
    /// [s/m]
    pub kv: f64,
}

/// The Hopf curve of one `(tau, u, kf)` and its special points.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HopfBranch {
    /// \[s\]
    pub tau: f64,
    /// [-]
    pub u: f64,
    /// [1/N]
    pub kf: f64,
    /// Fold line of this `(u, kf)`, [1/m].
    pub fold_kp: f64,
    pub bogdanov_takens: GainPoint,
    pub turning_point: HopfPoint,
    /// Second intersection with the fold line; `None` if the curve does not come back to it
    /// within the sweep.
    pub fold_hopf: Option<HopfPoint>,
    /// The curve from the Bogdanov-Takens point (`omega -> 0`) on, in increasing `omega`,
    /// until it has crossed back beyond the fold line to `kp = min(0, fold_kp)` minus 5 % of
    /// its width (or `omega` reaches [`SweepOptions::omega_max`]).
    pub hopf: Vec<HopfPoint>,
}

/// Options of the frequency sweep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepOptions {
    /// Highest frequency swept, [rad/s].
    pub omega_max: f64,
    /// Largest step between neighbouring points relative to the extent of the curve.
    pub resolution: f64,
}

impl Default for SweepOptions {
    fn default() -> Self {
        SweepOptions { omega_max: 400.0, resolution: 0.01 }
    }
}

/// Stability region of a gain pair (Fig. 4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub enum Region {
    /// Unstable real root and unstable pair(s).
    I,
    /// Unstable real root(s) only.
    II,
    /// Stable.
    III,
    /// Unstable pair(s) only.
    IV,
}

impl Region {
    pub fn label(self) -> &'static str {
        match self {
            Region::I => "I",
            Region::II => "II",
            Region::III => "III",
            Region::IV => "IV",
        }
    }
    pub fn meaning(self) -> &'static str {
        match self {
            Region::I => "falls (unstable real root and pair)",
            Region::II => "falls (unstable real root)",
            Region::III => "stable posture",
            Region::IV => "oscillates (unstable pair: limit cycles)",
        }
    }
}

/// The gains at which a pair crosses at `i omega`, or `None` where the loop is singular.
pub fn hopf_gains(reflex_loop: &ReflexLoop, omega: f64) -> Option<HopfPoint> {
    let lambda = C64::new(0.0, omega);
    let g = reflex_loop.loop_transfer(lambda)?;
    let delay = (-lambda * reflex_loop.tau).exp();
    let (h_theta, h_omega) = (delay * g.theta, delay * g.omega);
    let det = h_theta.re * h_omega.im - h_theta.im * h_omega.re;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    let kp = h_omega.im / det;
    let kv = -h_theta.im / det;
    (kp.is_finite() && kv.is_finite()).then_some(HopfPoint { kp, kv, omega })
}

/// The Bogdanov-Takens point: the `omega -> 0` end of the Hopf curve on the fold line.
pub fn bogdanov_takens(reflex_loop: &ReflexLoop) -> Result<GainPoint, AnalysisError> {
    let g = reflex_loop
        .loop_transfer(C64::new(0.0, 0.0))
        .ok_or_else(|| AnalysisError::Numerical("open loop singular at lambda = 0".into()))?;
    let kp = reflex_loop.fold_kp()?;
    // kp h_theta'(0) + kv h_omega'(0) = 0, h' = g' - tau g, g_omega(0) = 0.
    let dh_theta = g.d_theta.re - reflex_loop.tau * g.theta.re;
    let dh_omega = g.d_omega.re;
    let kv = -kp * dh_theta / dh_omega;
    if !kv.is_finite() {
        return Err(AnalysisError::Numerical("Bogdanov-Takens point: velocity loop has no gain at lambda = 0".into()));
    }
    Ok(GainPoint { kp, kv })
}

fn golden_max(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let ratio = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - ratio * (b - a);
    let mut d = a + ratio * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    for _ in 0..200 {
        if (b - a).abs() <= 1e-12 * b.abs().max(1e-9) {
            break;
        }
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - ratio * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + ratio * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let fa = f(a);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if (b - a).abs() <= 1e-13 * b.abs().max(1e-12) {
            break;
        }
        if (f(m) > 0.0) == (fa > 0.0) {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The Hopf curve and its special points for `params` (its kp and kv are ignored).
pub fn hopf_branch(params: &Params, options: &SweepOptions) -> Result<HopfBranch, AnalysisError> {
    let reflex_loop = ReflexLoop::new(params)?;
    hopf_branch_of(&reflex_loop, options)
}

/// As [`hopf_branch`], for an already linearised model.
pub fn hopf_branch_of(reflex_loop: &ReflexLoop, options: &SweepOptions) -> Result<HopfBranch, AnalysisError> {
    let fold_kp = reflex_loop.fold_kp()?;
    let bt = bogdanov_takens(reflex_loop)?;
    let kp_at = |omega: f64| hopf_gains(reflex_loop, omega).map_or(f64::NAN, |p| p.kp);

    // Coarse geometric scan for the turning point and the return to the fold line.
    let omega_min = 1e-3;
    let scan: Vec<HopfPoint> = (0..=600)
        .filter_map(|i| {
            let omega = omega_min * (options.omega_max / omega_min).powf(i as f64 / 600.0);
            hopf_gains(reflex_loop, omega)
        })
        .collect();
    if scan.len() < 10 {
        return Err(AnalysisError::Numerical("the Hopf curve could not be evaluated".into()));
    }
    // Turning point: the first local maximum of kp (the curve leaves the fold line rightwards).
    let peak = (1..scan.len() - 1)
        .find(|&i| scan[i].kp >= scan[i - 1].kp && scan[i].kp > scan[i + 1].kp)
        .ok_or_else(|| AnalysisError::Numerical("the Hopf curve has no turning point below omega_max".into()))?;
    let omega_turn = golden_max(kp_at, scan[peak - 1].omega, scan[peak + 1].omega);
    let turning_point = hopf_gains(reflex_loop, omega_turn)
        .ok_or_else(|| AnalysisError::Numerical("turning point of the Hopf curve".into()))?;
    let crossing = |level: f64| {
        (peak..scan.len() - 1)
            .find(|&i| scan[i].kp > level && scan[i + 1].kp <= level)
            .map(|i| bisect(|w| kp_at(w) - level, scan[i].omega, scan[i + 1].omega))
    };
    let fold_hopf = crossing(fold_kp).and_then(|w| hopf_gains(reflex_loop, w)).map(|p| HopfPoint { kp: fold_kp, ..p });
    let width = turning_point.kp - fold_kp.min(0.0);
    let kp_stop = fold_kp.min(0.0) - 0.05 * width;
    let omega_end = crossing(kp_stop).unwrap_or(options.omega_max);

    // Adaptive sampling in omega up to omega_end: split intervals whose chord is long
    // relative to the extent of the curve.
    let kv_extent = scan.iter().filter(|p| p.omega <= omega_end).map(|p| p.kv.abs()).fold(bt.kv.abs(), f64::max);
    let scale = (width.max(1e-9), kv_extent.max(1e-9));
    let distance = |a: &HopfPoint, b: &HopfPoint| ((a.kp - b.kp) / scale.0).hypot((a.kv - b.kv) / scale.1);
    let mut hopf = vec![HopfPoint { kp: bt.kp, kv: bt.kv, omega: 0.0 }];
    let coarse = 64;
    let mut previous = hopf[0];
    for i in 1..=coarse {
        let omega = omega_end * (i as f64 / coarse as f64).powi(2);
        let Some(next) = hopf_gains(reflex_loop, omega) else { continue };
        refine_segment(reflex_loop, previous, next, &distance, options.resolution, 12, &mut hopf);
        previous = next;
    }
    Ok(HopfBranch {
        tau: reflex_loop.tau,
        u: reflex_loop.params.u,
        kf: reflex_loop.params.kf,
        fold_kp,
        bogdanov_takens: bt,
        turning_point,
        fold_hopf,
        hopf,
    })
}

/// Appends the points after `a` up to and including `b`, bisecting in omega where the
/// chord is longer than `resolution`.
fn refine_segment(
    reflex_loop: &ReflexLoop,
    a: HopfPoint,
    b: HopfPoint,
    distance: &impl Fn(&HopfPoint, &HopfPoint) -> f64,
    resolution: f64,
    depth: usize,
    out: &mut Vec<HopfPoint>,
) {
    if depth > 0 && distance(&a, &b) > resolution {
        if let Some(mid) = hopf_gains(reflex_loop, 0.5 * (a.omega + b.omega)) {
            refine_segment(reflex_loop, a, mid, distance, resolution, depth - 1, out);
            refine_segment(reflex_loop, mid, b, distance, resolution, depth - 1, out);
            return;
        }
    }
    out.push(b);
}

/// History nodes for counting unstable roots: the unstable roots are the rightmost few,
/// which N = 8 already resolves (see `roots::DEFAULT_NODES`); counting needs no Newton.
pub const CLASSIFY_NODES: usize = 8;

/// Number of characteristic roots in the open right half plane: (real, complex pairs).
pub fn unstable_root_counts(reflex_loop: &ReflexLoop, kp: f64, kv: f64) -> Result<(usize, usize), AnalysisError> {
    let dde = reflex_loop.dde(kp, kv)?;
    if crate::roots::delay_is_short(&dde) {
        // The generator's eigenvalues are unreliable there; the right-half-plane roots are
        // the continuations of the undelayed eigenvalues (roots::SHORT_DELAY_SCALE).
        let roots = crate::roots::roots_from_undelayed(&dde)?;
        let unstable = roots.iter().filter(|r| r.lambda.re > 0.0);
        let real = unstable.clone().filter(|r| r.lambda.im == 0.0).count();
        return Ok((real, unstable.count() - real));
    }
    let values = generator_eigenvalues(&dde, &RootOptions { nodes: CLASSIFY_NODES })?;
    let unstable = values.iter().filter(|l| l.re > 0.0);
    let real = unstable.clone().filter(|l| l.im.abs() <= 1e-9 * (1.0 + l.re.abs())).count();
    let pairs = unstable.filter(|l| l.im > 1e-9 * (1.0 + l.re.abs())).count();
    Ok((real, pairs))
}

/// Region I-IV of a gain pair.
pub fn classify(reflex_loop: &ReflexLoop, kp: f64, kv: f64) -> Result<Region, AnalysisError> {
    let (real, pairs) = unstable_root_counts(reflex_loop, kp, kv)?;
    Ok(match (real > 0, pairs > 0) {
        (true, true) => Region::I,
        (true, false) => Region::II,
        (false, false) => Region::III,
        (false, true) => Region::IV,
    })
}
