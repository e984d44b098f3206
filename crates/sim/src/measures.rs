//! Measures of a recorded response on a uniform time grid (t_k = t_0 + k h): peak, settling
//! time and the decay fit of a free oscillation. The same measures as
//! python/reflexstance/measures.py (which works on any time column), here so that a sweep
//! summarises each experiment in the thread that simulated it.
//!
//! # Decay fit
//! Late in a push response the rightmost characteristic root lambda = sigma +- i w of the
//! linearised DDE dominates: y ~ e^{sigma dt} (p cos w dt - q sin w dt) + c, dt = t - t_start
//! (p = A cos phi, q = A sin phi; c only for a step response, which settles at a new lean).
//! The least-squares fit is linear in (p, q, c), so one start suffices where the Python
//! version tries six phases: (sigma, w) start from the zero crossings and the log envelope
//! of the extrema, (p, q, c) from the linear least squares at that (sigma, w), then
//! Levenberg-Marquardt on all of them with the exact Jacobian. The basis e^{(sigma + i w) dt}
//! is advanced by one complex multiplication a sample and recomputed exactly every
//! [`REANCHOR`] samples (the rounding of the recurrence stays below 1e-14 relative), which
//! makes an iteration over 3,000 samples cost ~10 us instead of ~120 us of exp and sin_cos.

use thiserror::Error;

/// Why a decay fit has no answer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FitError {
    #[error("fit window [{t_start}, {t_stop}] holds only {samples} samples")]
    TooFewSamples { t_start: f64, t_stop: f64, samples: usize },
    #[error("fewer than 3 zero crossings on [{t_start}, {t_stop}]: no oscillation to fit")]
    NoOscillation { t_start: f64, t_stop: f64 },
    #[error("the decay fit did not converge on [{t_start}, {t_stop}]")]
    NotConverged { t_start: f64, t_stop: f64 },
}

/// A response sampled at t_k = t0 + k h (NaN after a fall).
#[derive(Clone, Copy, Debug)]
pub struct Samples<'a> {
    pub t0: f64,
    /// Sampling interval \[s\].
    pub h: f64,
    pub y: &'a [f64],
}

impl Samples<'_> {
    /// t_k as `numpy.arange(n) * h + t0` computes it (bit for bit when t0 = 0).
    pub fn time(&self, k: usize) -> f64 {
        if self.t0 == 0.0 { k as f64 * self.h } else { k as f64 * self.h + self.t0 }
    }

    fn indices_from(&self, after: f64) -> impl Iterator<Item = usize> + '_ {
        (0..self.y.len()).filter(move |&k| self.time(k) >= after)
    }
}

/// (signed value, time) of the largest |y| at t >= after (NaN samples skipped; the first of
/// equal maxima); None where no finite sample is that late.
pub fn peak(s: Samples<'_>, after: f64) -> Option<(f64, f64)> {
    let mut best: Option<usize> = None;
    for k in s.indices_from(after).filter(|&k| s.y[k].is_finite()) {
        if best.is_none_or(|b| s.y[k].abs() > s.y[b].abs()) {
            best = Some(k);
        }
    }
    best.map(|k| (s.y[k], s.time(k)))
}

/// Time after `onset` \[s\] from which |y - final| stays within `band`: 0 if it never leaves
/// it, NaN if it is still outside at the last sample.
pub fn settling_time(s: Samples<'_>, onset: f64, band: f64, final_value: f64) -> f64 {
    match s.indices_from(onset).filter(|&k| (s.y[k] - final_value).abs() > band).last() {
        None => 0.0,
        Some(last) if last + 1 >= s.y.len() => f64::NAN,
        Some(last) => s.time(last + 1) - onset,
    }
}

/// |theta| \[rad\] below which the excitation swing r (kp + kv |w|) |theta| stays under
/// `fraction` / SC: the tanh activation switch (SC = 1000) is then in its linear range.
pub fn linear_sway_limit(kp: f64, kv: f64, omega: f64, r: f64, sc: f64, fraction: f64) -> f64 {
    fraction / (sc * r * (kp + kv * omega.abs()))
}

/// The decay fit of [`fit_decay`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DecayFit {
    /// \[1/s\] from the log envelope of the extrema.
    pub sigma_envelope: f64,
    /// \[rad/s\] from the zero crossings.
    pub omega_crossings: f64,
    /// \[1/s\] least-squares damped sinusoid.
    pub sigma: f64,
    /// \[rad/s\]
    pub omega: f64,
    pub amplitude: f64,
    /// The offset c (0 unless fitted).
    pub offset: f64,
    pub t_start: f64,
    pub t_stop: f64,
    /// RMS residual relative to the largest |y - c0| in the window.
    pub rms_residual: f64,
}

/// Samples after which the recurrence of the basis is recomputed exactly.
pub const REANCHOR: usize = 64;

/// Decay rate and frequency of the free oscillation on [t_start, t_stop]; `offset` also fits
/// a constant (a step response settling to a new lean).
pub fn fit_decay(s: Samples<'_>, t_start: f64, t_stop: f64, offset: bool) -> Result<DecayFit, FitError> {
    let window: Vec<usize> = (0..s.y.len()).filter(|&k| s.time(k) >= t_start && s.time(k) <= t_stop).collect();
    if window.len() < 20 {
        return Err(FitError::TooFewSamples { t_start, t_stop, samples: window.len() });
    }
    let (first, n) = (window[0], window.len());
    let tt: Vec<f64> = window.iter().map(|&k| s.time(k)).collect();
    let yy = &s.y[first..first + n];
    let c0 = if offset { yy[n - 1] } else { 0.0 };
    let z: Vec<f64> = yy.iter().map(|y| y - c0).collect();
    let crossings: Vec<f64> = (0..n - 1)
        .filter(|&i| z[i].signum() * z[i + 1].signum() < 0.0 && z[i] != 0.0 && z[i + 1] != 0.0)
        .map(|i| tt[i] - z[i] * (tt[i + 1] - tt[i]) / (z[i + 1] - z[i]))
        .collect();
    if crossings.len() < 3 {
        return Err(FitError::NoOscillation { t_start, t_stop });
    }
    let mean_half_period = (crossings[crossings.len() - 1] - crossings[0]) / (crossings.len() - 1) as f64;
    let omega0 = std::f64::consts::PI / mean_half_period;
    let sigma0 = envelope_slope(&tt, &z);
    let scale = z.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let problem = Problem { y: yy, h: s.h, dt0: tt[0] - s.time(first), scale, offset };
    let (x, cost) = problem.solve(sigma0, omega0, c0).ok_or(FitError::NotConverged { t_start, t_stop })?;
    Ok(DecayFit {
        sigma_envelope: sigma0,
        omega_crossings: omega0,
        sigma: x[2],
        omega: x[3].abs(),
        amplitude: x[0].hypot(x[1]),
        offset: if offset { x[4] } else { 0.0 },
        t_start,
        t_stop,
        rms_residual: (2.0 * cost / n as f64).sqrt(),
    })
}

/// Slope of log|extremum| against the extremum's time (parabolic vertices of |z|), the
/// decay rate of the envelope; 0 with fewer than two extrema.
fn envelope_slope(tt: &[f64], z: &[f64]) -> f64 {
    let a: Vec<f64> = z.iter().map(|v| v.abs()).collect();
    let mut points = Vec::new();
    for i in 1..a.len() - 1 {
        if a[i] >= a[i - 1] && a[i] > a[i + 1] {
            let (y0, y1, y2) = (z[i - 1], z[i], z[i + 1]);
            let denom = y0 - 2.0 * y1 + y2;
            let d = if denom != 0.0 { 0.5 * (y0 - y2) / denom } else { 0.0 };
            let h = tt[i + 1] - tt[i];
            points.push((tt[i] + d * h, (y1 - 0.25 * (y0 - y2) * d).abs().ln()));
        }
    }
    if points.len() < 2 {
        return 0.0;
    }
    let m = points.len() as f64;
    let (mt, ml) = points.iter().fold((0.0, 0.0), |(a, b), (t, l)| (a + t / m, b + l / m));
    let (cov, var) = points.iter().fold((0.0, 0.0), |(c, v), (t, l)| (c + (t - mt) * (l - ml), v + (t - mt) * (t - mt)));
    cov / var
}

/// Least squares of (e^{sigma dt} (p cos w dt - q sin w dt) + c - y) / scale over the
/// window, x = [p, q, sigma, w, c].
struct Problem<'a> {
    y: &'a [f64],
    h: f64,
    /// dt of the first sample: 0 (the window starts on a sample).
    dt0: f64,
    scale: f64,
    offset: bool,
}

const MAX_PARAMS: usize = 5;

impl Problem<'_> {
    fn dims(&self) -> usize {
        if self.offset { 5 } else { 4 }
    }

    /// Calls `each(j, dt, e cos, e sin)` for every sample j of the window.
    fn basis(&self, sigma: f64, omega: f64, mut each: impl FnMut(usize, f64, f64, f64)) {
        let (step_re, step_im) = rotation(sigma, omega, self.h);
        let (mut re, mut im) = (0.0, 0.0);
        for j in 0..self.y.len() {
            let dt = self.dt0 + j as f64 * self.h;
            if j % REANCHOR == 0 {
                (re, im) = rotation(sigma, omega, dt);
            } else {
                (re, im) = (re * step_re - im * step_im, re * step_im + im * step_re);
            }
            each(j, dt, re, im);
        }
    }

    fn cost(&self, x: &[f64; MAX_PARAMS]) -> f64 {
        let c = if self.offset { x[4] } else { 0.0 };
        let mut sum = 0.0;
        self.basis(x[2], x[3], |j, _, ec, es| {
            let r = (x[0] * ec - x[1] * es + c - self.y[j]) / self.scale;
            sum += r * r;
        });
        0.5 * sum
    }

    /// J^T J and J^T r of the scaled residuals at x.
    fn normal_equations(&self, x: &[f64; MAX_PARAMS]) -> ([[f64; MAX_PARAMS]; MAX_PARAMS], [f64; MAX_PARAMS]) {
        let d = self.dims();
        let c = if self.offset { x[4] } else { 0.0 };
        let mut jtj = [[0.0; MAX_PARAMS]; MAX_PARAMS];
        let mut jtr = [0.0; MAX_PARAMS];
        self.basis(x[2], x[3], |j, dt, ec, es| {
            let osc = x[0] * ec - x[1] * es;
            let r = (osc + c - self.y[j]) / self.scale;
            let g = [ec, -es, dt * osc, -dt * (x[0] * es + x[1] * ec), 1.0];
            for a in 0..d {
                jtr[a] += g[a] * r / self.scale;
                for b in 0..=a {
                    jtj[a][b] += g[a] * g[b] / (self.scale * self.scale);
                }
            }
        });
        let lower = jtj;
        for (b, row) in jtj.iter_mut().enumerate().take(d) {
            for (a, cell) in row.iter_mut().enumerate().take(d).skip(b + 1) {
                *cell = lower[a][b];
            }
        }
        (jtj, jtr)
    }

    /// The linear coefficients (p, q[, c]) at fixed (sigma, w), then Levenberg-Marquardt on
    /// all of them: (x, cost) or None if it does not converge.
    fn solve(&self, sigma0: f64, omega0: f64, c0: f64) -> Option<([f64; MAX_PARAMS], f64)> {
        let d = self.dims();
        let mut x = [0.0, 0.0, sigma0, omega0, c0];
        let (jtj, jtr) = self.normal_equations(&x);
        // The linear sub-problem: only the (p, q, c) rows and columns.
        let linear: Vec<usize> = if self.offset { vec![0, 1, 4] } else { vec![0, 1] };
        let mut a = [[0.0; MAX_PARAMS]; MAX_PARAMS];
        let mut b = [0.0; MAX_PARAMS];
        for (i, &li) in linear.iter().enumerate() {
            b[i] = -jtr[li];
            for (k, &lk) in linear.iter().enumerate() {
                a[i][k] = jtj[li][lk];
            }
        }
        let step = cholesky_solve(a, b, linear.len())?;
        for (i, &li) in linear.iter().enumerate() {
            x[li] += step[i];
        }
        let mut cost = self.cost(&x);
        let mut mu = 1e-3;
        for _ in 0..200 {
            let (jtj, jtr) = self.normal_equations(&x);
            let mut accepted = false;
            while mu < 1e16 {
                let mut a = jtj;
                for (i, row) in a.iter_mut().enumerate().take(d) {
                    row[i] += mu * jtj[i][i].max(1e-300);
                }
                let mut b = [0.0; MAX_PARAMS];
                for i in 0..d {
                    b[i] = -jtr[i];
                }
                let step = cholesky_solve(a, b, d)?;
                let mut trial = x;
                for i in 0..d {
                    trial[i] += step[i];
                }
                let trial_cost = self.cost(&trial);
                if trial_cost.is_finite() && trial_cost <= cost {
                    let small_step = (0..d).all(|i| step[i].abs() <= 1e-13 * (trial[i].abs() + 1e-13));
                    let small_gain = cost - trial_cost <= 1e-15 * cost;
                    x = trial;
                    cost = trial_cost;
                    mu = (mu / 3.0).max(1e-12);
                    if small_step || small_gain {
                        return Some((x, cost));
                    }
                    accepted = true;
                    break;
                }
                mu *= 4.0;
            }
            if !accepted {
                // No step lowers the cost: x is the minimum to rounding.
                return Some((x, cost));
            }
        }
        None
    }
}

/// e^{(sigma + i w) t} as (re, im).
fn rotation(sigma: f64, omega: f64, t: f64) -> (f64, f64) {
    let e = (sigma * t).exp();
    let (sin, cos) = (omega * t).sin_cos();
    (e * cos, e * sin)
}

/// Solves the symmetric positive definite system a x = b of dimension d (None if a is not
/// positive definite).
fn cholesky_solve(a: [[f64; MAX_PARAMS]; MAX_PARAMS], b: [f64; MAX_PARAMS], d: usize) -> Option<[f64; MAX_PARAMS]> {
    let mut l = [[0.0; MAX_PARAMS]; MAX_PARAMS];
    for i in 0..d {
        for j in 0..=i {
            let sum: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let diagonal = a[i][i] - sum;
                if diagonal.is_nan() || diagonal <= 0.0 {
                    return None;
                }
                l[i][i] = diagonal.sqrt();
            } else {
                l[i][j] = (a[i][j] - sum) / l[j][j];
            }
        }
    }
    let mut y = [0.0; MAX_PARAMS];
    for i in 0..d {
        y[i] = (b[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
    }
    let mut x = [0.0; MAX_PARAMS];
    for i in (0..d).rev() {
        x[i] = (y[i] - (i + 1..d).map(|k| l[k][i] * x[k]).sum::<f64>()) / l[i][i];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn damped(sigma: f64, omega: f64, phase: f64, offset: f64, h: f64, n: usize) -> Vec<f64> {
        (0..n).map(|k| {
            let t = k as f64 * h;
            1e-3 * (sigma * (t - 2.0)).exp() * (omega * (t - 2.0) + phase).cos() + offset
        }).collect()
    }

    #[test]
    fn a_damped_cosine_is_recovered_with_and_without_offset() {
        for &(sigma, omega, phase) in &[(-0.6, 2.8, 0.3), (-2.3, 10.4, 2.9), (-0.05, 1.9, 5.5)] {
            for &offset in &[0.0, 0.01] {
                let y = damped(sigma, omega, phase, offset, 2e-3, 4001);
                let fit = fit_decay(Samples { t0: 0.0, h: 2e-3, y: &y }, 2.0, 8.0, offset != 0.0).unwrap();
                assert!((fit.sigma - sigma).abs() <= 1e-9 * sigma.abs() + 1e-11, "{fit:?}");
                assert!((fit.omega - omega).abs() <= 1e-9 * omega, "{fit:?}");
                assert!((fit.offset - offset).abs() <= 1e-12, "{fit:?}");
                assert!(fit.rms_residual < 1e-9, "{fit:?}");
            }
        }
    }

    #[test]
    fn no_oscillation_and_short_windows_are_errors() {
        let y: Vec<f64> = (0..1000).map(|k| (-(k as f64) * 1e-3).exp()).collect();
        let s = Samples { t0: 0.0, h: 1e-3, y: &y };
        assert!(matches!(fit_decay(s, 0.0, 0.9, false), Err(FitError::NoOscillation { .. })));
        assert!(matches!(fit_decay(s, 0.0, 0.01, false), Err(FitError::TooFewSamples { samples: 11, .. })));
    }

    #[test]
    fn peak_and_settling_time_on_a_grid() {
        let y = [0.0, 1.0, -3.0, f64::NAN, 0.5, 0.01, 0.0];
        let s = Samples { t0: 0.0, h: 0.5, y: &y };
        assert_eq!(peak(s, 0.0), Some((-3.0, 1.0)));
        assert_eq!(peak(s, 1.5), Some((0.5, 2.0)));
        assert_eq!(settling_time(s, 0.5, 0.1, 0.0), 2.5 - 0.5);
        assert_eq!(settling_time(s, 0.0, 10.0, 0.0), 0.0);
        assert!(settling_time(s, 0.0, 1e-3, 0.01).is_nan());
    }
}
