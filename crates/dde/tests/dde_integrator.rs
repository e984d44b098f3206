//! Accuracy and behaviour of the DDE integrator (`reflex_dde`), each number checked
//! against an independent computation: exact piecewise solutions, a manufactured solution,
//! characteristic roots from the Lambert W function or Newton on the characteristic equation.

use nalgebra::{Complex, SMatrix};
use reflex_dde::test_problems::ClosureDde as Dde;
use reflex_dde::test_problems::NegativeFeedback;
use reflex_dde::{DdeSystem, Solver, SolverError, SolverOptions, StopReason};

const NOMINAL_ORDER: f64 = 3.0;

fn fixed(h: f64) -> SolverOptions {
    SolverOptions { fixed_step: Some(h), ..SolverOptions::default() }
}

fn adaptive(rtol: f64, atol: f64) -> SolverOptions {
    SolverOptions { rtol, atol, ..SolverOptions::default() }
}

fn observed_orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect()
}

fn assert_order(name: &str, errors: &[f64]) {
    let orders = observed_orders(errors);
    let shown: Vec<String> = errors.iter().map(|e| format!("{e:.3e}")).collect();
    eprintln!("{name}: errors {shown:?}, observed orders {orders:.3?}");
    for p in &orders {
        assert!((p - NOMINAL_ORDER).abs() <= 0.5, "{name}: observed order {p} (errors {errors:?})");
    }
}

// ---------------------------------------------------------------------------------------
// (1) y'(t) = -y(t - 1), y = 1 for t <= 0: exact piecewise polynomial solution.
// ---------------------------------------------------------------------------------------

fn exact_negative_feedback(t: f64) -> f64 {
    NegativeFeedback::exact(t)
}

fn negative_feedback() -> impl DdeSystem<1> {
    NegativeFeedback
}

/// On [0, 3] the solution is a polynomial of degree <= 3 that the method and the Hermite
/// history reproduce to rounding, so the order shows on [3, 5] (degrees 4 and 5).
#[test]
fn fixed_step_convergence_order_on_exact_piecewise_solution() {
    let sys = negative_feedback();
    let t_end = 5.0;
    let mut end_errors = Vec::new();
    let mut dense_errors = Vec::new();
    let mut exact_part_error: f64 = 0.0;
    for h in [1.0 / 8.0, 1.0 / 16.0, 1.0 / 32.0, 1.0 / 64.0] {
        let mut s = Solver::new(0.0, [1.0], 5.0, fixed(h));
        s.solve_to(&sys, 3.0).unwrap();
        exact_part_error = exact_part_error.max((s.x()[0] - exact_negative_feedback(3.0)).abs());
        s.solve_to(&sys, t_end).unwrap();
        assert_eq!(s.t(), t_end);
        end_errors.push((s.x()[0] - exact_negative_feedback(t_end)).abs());
        // Dense output between the steps, on [3, 5].
        let mut max_err: f64 = 0.0;
        for i in 0..=2000 {
            let t = 3.0 + i as f64 * 1e-3;
            max_err = max_err.max((s.interpolate(t).unwrap()[0] - exact_negative_feedback(t)).abs());
        }
        dense_errors.push(max_err);
    }
    assert!(exact_part_error < 1e-13, "cubic part not reproduced: {exact_part_error:e}");
    assert_order("y'=-y(t-1), fixed steps, y(5)", &end_errors);
    assert_order("y'=-y(t-1), fixed steps, dense output on [3,5]", &dense_errors);
}

#[test]
fn adaptive_error_falls_with_tolerance() {
    let sys = negative_feedback();
    let mut errors = Vec::new();
    for rtol in [1e-4, 1e-6, 1e-8, 1e-10] {
        let mut s = Solver::new(0.0, [1.0], 5.0, adaptive(rtol, rtol * 1e-2));
        s.solve_to(&sys, 5.0).unwrap();
        let mut max_err: f64 = (s.x()[0] - exact_negative_feedback(5.0)).abs();
        for i in 0..=5000 {
            let t = i as f64 * 1e-3;
            max_err = max_err.max((s.interpolate(t).unwrap()[0] - exact_negative_feedback(t)).abs());
        }
        eprintln!("rtol {rtol:e}: max error {max_err:.3e}, {} steps, {} rejected", s.stats().steps, s.stats().rejected_steps);
        assert!(max_err < 100.0 * rtol, "rtol {rtol:e}: error {max_err:e}");
        errors.push(max_err);
    }
    for e in errors.windows(2) {
        assert!(e[1] < 0.2 * e[0], "error did not fall with rtol: {errors:?}");
    }
}

// ---------------------------------------------------------------------------------------
// Manufactured nonlinear DDE with the exact solution y = sin t (exercises the Jacobian terms).
// ---------------------------------------------------------------------------------------

/// `y' = cos t - lam (y - sin t) - (y^2 - sin^2 t) + mu (sin y(t-1) - sin phi(t-1))` with
/// `phi(s) = sin s` for `s > 0` and `0` (the constant initial function `y0 = sin 0`) before:
/// `y = sin t` solves it exactly; the delayed term vanishes only on the exact solution.
/// `jacobian_scale != 1` hands the solver a wrong Jacobian.
fn manufactured(jacobian_scale: f64) -> impl DdeSystem<1> {
    const LAM: f64 = 2.0;
    const MU: f64 = 0.5;
    let phi = |s: f64| if s > 0.0 { s.sin() } else { 0.0 };
    Dde {
        tau: 1.0,
        f: move |t: f64, x: &[f64; 1], xd: &[f64; 1]| {
            let y = x[0];
            let st = t.sin();
            [t.cos() - LAM * (y - st) - (y * y - st * st) + MU * (xd[0].sin() - phi(t - 1.0).sin())]
        },
        jac: move |_t: f64, x: &[f64; 1], _xd: &[f64; 1]| SMatrix::<f64, 1, 1>::new(jacobian_scale * (-LAM - 2.0 * x[0]) + (jacobian_scale - 1.0)),
    }
}

fn manufactured_errors(jacobian_scale: f64) -> Vec<f64> {
    let sys = manufactured(jacobian_scale);
    [0.05, 0.025, 0.0125, 0.00625]
        .iter()
        .map(|&h| {
            let mut s = Solver::new(0.0, [0.0], 1.0, fixed(h));
            let mut max_err: f64 = 0.0;
            for k in 1..=40 {
                let t = k as f64 * 0.1;
                s.solve_to(&sys, t).unwrap();
                max_err = max_err.max((s.x()[0] - t.sin()).abs());
            }
            max_err
        })
        .collect()
}

#[test]
fn fixed_step_order_on_manufactured_nonlinear_dde() {
    assert_order("manufactured y = sin t, exact Jacobian", &manufactured_errors(1.0));
}

/// The W-method property the integrator relies on (stale Jacobians, `df/dx_delayed` left out):
/// order 3 even with a Jacobian that is wrong by a factor and an offset.
#[test]
fn order_kept_with_a_wrong_jacobian() {
    assert_order("manufactured y = sin t, Jacobian x0.3 + offset", &manufactured_errors(0.3));
    assert_order("manufactured y = sin t, Jacobian x2 + offset", &manufactured_errors(2.0));
}

#[test]
fn zero_delay_is_an_ode() {
    // x' = -2 x(t - 0) + cos t: exact x = (2 cos t + sin t)/5 + (1 - 2/5) e^{-2t} with x(0) = 1.
    let sys = Dde {
        tau: 0.0,
        f: |t: f64, _x: &[f64; 1], xd: &[f64; 1]| [-2.0 * xd[0] + t.cos()],
        // df/dx with the delayed argument fixed is 0 here: the W-method still converges.
        jac: |_t: f64, _x: &[f64; 1], _xd: &[f64; 1]| SMatrix::<f64, 1, 1>::zeros(),
    };
    let exact = |t: f64| (2.0 * t.cos() + t.sin()) / 5.0 + 0.6 * (-2.0 * t).exp();
    let mut s = Solver::new(0.0, [1.0], 0.0, adaptive(1e-9, 1e-12));
    s.solve_to(&sys, 3.0).unwrap();
    assert!((s.x()[0] - exact(3.0)).abs() < 1e-7, "{} vs {}", s.x()[0], exact(3.0));
    let errors: Vec<f64> = [0.1, 0.05, 0.025]
        .iter()
        .map(|&h| {
            let mut s = Solver::new(0.0, [1.0], 0.0, fixed(h));
            s.solve_to(&sys, 3.0).unwrap();
            (s.x()[0] - exact(3.0)).abs()
        })
        .collect();
    assert_order("tau = 0 with W = 0", &errors);
}

// ---------------------------------------------------------------------------------------
// (2) Linear DDEs: decay rate and frequency equal the rightmost characteristic root.
// ---------------------------------------------------------------------------------------

/// Principal branch of the Lambert W function, `w e^w = z`, by Halley's iteration.
fn lambert_w0(z: Complex<f64>) -> Complex<f64> {
    let one = Complex::new(1.0, 0.0);
    let e = std::f64::consts::E;
    // Near the branch point -1/e the series in p = sqrt(2(ez + 1)); elsewhere the asymptotic
    // log z - log log z.
    let p = (Complex::new(2.0 * e, 0.0) * z + 2.0).sqrt();
    let mut w = if p.norm() < 0.5 { -one + p - p * p / 3.0 } else { z.ln() - z.ln().ln() };
    for _ in 0..100 {
        let ew = w.exp();
        let f = w * ew - z;
        let step = f / (ew * (w + 1.0) - (w + 2.0) * f / (w * 2.0 + 2.0));
        w -= step;
        if step.norm() < 1e-15 * (1.0 + w.norm()) {
            break;
        }
    }
    assert!((w * w.exp() - z).norm() < 1e-12 * (1.0 + z.norm()), "Lambert W did not converge");
    assert!(w.im.abs() < std::f64::consts::PI, "not the principal branch");
    w
}

/// Zero crossings of `x(t)` on `[t_a, t_b]`, by sign changes on a grid refined by bisection on
/// the dense output.
fn zero_crossings(x: impl Fn(f64) -> f64, t_a: f64, t_b: f64) -> Vec<f64> {
    let n = ((t_b - t_a) / 0.01) as usize;
    let mut roots = Vec::new();
    for i in 0..n {
        let (mut lo, mut hi) = (t_a + i as f64 * 0.01, t_a + (i + 1) as f64 * 0.01);
        let (xl, xh) = (x(lo), x(hi));
        if xl == 0.0 || xl.signum() == xh.signum() {
            continue;
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if x(mid).signum() == xl.signum() {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        roots.push(0.5 * (lo + hi));
    }
    roots
}

/// Least-squares slope of `y` against `x`.
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = x.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

/// For one damped mode `A e^{sigma t} cos(omega t + phi)` the zeros are `pi/omega` apart and
/// `|x'|` at the zeros is `A omega e^{sigma t}`: fit both.
fn fitted_root(crossings: &[f64], derivative_at: impl Fn(f64) -> f64) -> (f64, f64) {
    let index: Vec<f64> = (0..crossings.len()).map(|i| i as f64).collect();
    let omega = std::f64::consts::PI / slope(&index, crossings);
    let log_amp: Vec<f64> = crossings.iter().map(|&t| derivative_at(t).abs().ln()).collect();
    (slope(crossings, &log_amp), omega)
}

#[test]
fn scalar_linear_dde_follows_its_rightmost_root() {
    let (a, b, tau): (f64, f64, f64) = (-1.0, -3.0, 0.5);
    // lambda = a + W0(b tau e^{-a tau}) / tau is the rightmost root of lambda = a + b e^{-lambda tau}.
    let lambda = Complex::new(a, 0.0) + lambert_w0(Complex::new(b * tau * (-a * tau).exp(), 0.0)) / tau;
    let residual = lambda - a - b * (-lambda * tau).exp();
    assert!(residual.norm() < 1e-12);

    let sys = Dde {
        tau,
        f: move |_t: f64, x: &[f64; 1], xd: &[f64; 1]| [a * x[0] + b * xd[0]],
        jac: move |_t: f64, _x: &[f64; 1], _xd: &[f64; 1]| SMatrix::<f64, 1, 1>::new(a),
    };
    let t_end = 16.0;
    let mut s = Solver::new(0.0, [1.0], t_end + 1.0, adaptive(1e-10, 1e-14));
    s.solve_to(&sys, t_end).unwrap();
    let x = |t: f64| s.interpolate(t).unwrap()[0];
    // From t = 5 on the next root (real part a - 2.95) has decayed by e^{-15} relative.
    let crossings = zero_crossings(x, 5.0, t_end);
    assert!(crossings.len() >= 10, "{} crossings", crossings.len());
    let (sigma, omega) = fitted_root(&crossings, |t| a * x(t) + b * x(t - tau));
    eprintln!("scalar: fitted {sigma:.9} ± {omega:.9}j, root {:.9} ± {:.9}j, {} steps", lambda.re, lambda.im, s.stats().steps);
    assert!((sigma - lambda.re).abs() < 1e-5 * lambda.norm(), "decay {sigma} vs {}", lambda.re);
    assert!((omega - lambda.im).abs() < 1e-6 * lambda.norm(), "frequency {omega} vs {}", lambda.im);
}

/// Rightmost root of `l^2 + c l + k + g e^{-l tau} = 0` by Newton continuation in `g` from the
/// delay-free oscillator's root (the root stays rightmost along the path for these values;
/// the simulation then checks it independently).
fn oscillator_root(k: f64, c: f64, g: f64, tau: f64) -> Complex<f64> {
    let mut l = Complex::new(-c / 2.0, (k - c * c / 4.0).sqrt());
    let steps = 200;
    for i in 1..=steps {
        let gi = g * i as f64 / steps as f64;
        for _ in 0..50 {
            let e = (-l * tau).exp();
            let f = l * l + l * c + k + e * gi;
            let df = l * 2.0 + c - e * (gi * tau);
            let d = f / df;
            l -= d;
            if d.norm() < 1e-15 {
                break;
            }
        }
    }
    l
}

#[test]
fn delayed_oscillator_follows_its_rightmost_root() {
    let (k, c, g, tau) = (4.0, 0.8, 2.0, 0.3);
    let lambda = oscillator_root(k, c, g, tau);
    let sys = Dde {
        tau,
        f: move |_t: f64, x: &[f64; 2], xd: &[f64; 2]| [x[1], -k * x[0] - c * x[1] - g * xd[0]],
        jac: move |_t: f64, _x: &[f64; 2], _xd: &[f64; 2]| SMatrix::<f64, 2, 2>::new(0.0, 1.0, -k, -c),
    };
    let t_end = 30.0;
    let mut s = Solver::new(0.0, [1.0, 0.0], t_end + 1.0, adaptive(1e-10, 1e-14));
    s.solve_to(&sys, t_end).unwrap();
    let x = |t: f64| s.interpolate(t).unwrap();
    // Other roots have real parts below -18: gone after t = 3.
    let crossings = zero_crossings(|t| x(t)[0], 3.0, t_end);
    assert!(crossings.len() >= 15, "{} crossings", crossings.len());
    let (sigma, omega) = fitted_root(&crossings, |t| x(t)[1]);
    eprintln!("oscillator: fitted {sigma:.9} ± {omega:.9}j, root {:.9} ± {:.9}j, {} steps", lambda.re, lambda.im, s.stats().steps);
    assert!((sigma - lambda.re).abs() < 1e-5 * lambda.norm(), "decay {sigma} vs {}", lambda.re);
    assert!((omega - lambda.im).abs() < 1e-6 * lambda.norm(), "frequency {omega} vs {}", lambda.im);
}

// ---------------------------------------------------------------------------------------
// (3) Stiffness: the step count is set by accuracy, not stability.
// ---------------------------------------------------------------------------------------

fn stiff_system(stiffness: f64) -> impl DdeSystem<2> {
    // x1 relaxes to cos t within 1/stiffness; x2 is driven by the delayed x1 and feeds back.
    Dde {
        tau: 0.1,
        f: move |t: f64, x: &[f64; 2], xd: &[f64; 2]| [-stiffness * (x[0] - t.cos()) + xd[1], -x[1] + xd[0]],
        jac: move |_t: f64, _x: &[f64; 2], _xd: &[f64; 2]| SMatrix::<f64, 2, 2>::new(-stiffness, 0.0, 0.0, -1.0),
    }
}

#[test]
fn stiff_problem_takes_few_steps() {
    let t_end = 10.0;
    let mut s = Solver::new(0.0, [0.0, 0.0], 0.1, adaptive(1e-6, 1e-9));
    s.solve_to(&stiff_system(1e4), t_end).unwrap();
    let st = s.stats();
    let per_second = st.steps as f64 / t_end;
    eprintln!("stiff 1e4: {st:?}, {per_second:.1} steps/s");
    // An explicit method would need |h lambda| < ~3, i.e. > 3000 steps/s.
    assert!(per_second < 200.0, "{per_second} steps/s");
    assert!(st.jacobian_evaluations < st.steps / 2, "Jacobian not reused: {st:?}");
    // 100x stiffer: hardly more steps (L-stability).
    let mut s2 = Solver::new(0.0, [0.0, 0.0], 0.1, adaptive(1e-6, 1e-9));
    s2.solve_to(&stiff_system(1e6), t_end).unwrap();
    eprintln!("stiff 1e6: {:?}", s2.stats());
    assert!((s2.stats().steps as f64) < 1.5 * st.steps as f64);
    // After the initial layer x1 is on the slow manifold
    // x1 = cos t + (x2(t - tau) + sin t)/stiffness + O(1/stiffness^2).
    let x = s.x();
    let x2_delayed = s.interpolate(t_end - 0.1).unwrap()[1];
    let slow = t_end.cos() + (x2_delayed + t_end.sin()) / 1e4;
    assert!((x[0] - slow).abs() < 1e-7, "x1 = {} vs slow manifold {slow}", x[0]);
}

// ---------------------------------------------------------------------------------------
// (4) Communication steps, stop times and breaking points.
// ---------------------------------------------------------------------------------------

fn stance_like_oscillator() -> impl DdeSystem<2> {
    Dde {
        tau: 0.05,
        f: |_t: f64, x: &[f64; 2], xd: &[f64; 2]| [x[1], -20.0 * x[0] - 2.0 * x[1] - 10.0 * xd[0] - 3.0 * xd[1]],
        jac: |_t: f64, _x: &[f64; 2], _xd: &[f64; 2]| SMatrix::<f64, 2, 2>::new(0.0, 1.0, -20.0, -2.0),
    }
}

fn run_with_communication_step(h_comm: f64, t0: f64, t_end: f64) -> Solver<2> {
    let sys = stance_like_oscillator();
    let mut s = Solver::new(t0, [0.1, 0.0], 1.0, adaptive(1e-8, 1e-11));
    let mut k = 1u32;
    loop {
        let target = (t0 + k as f64 * h_comm).min(t_end);
        s.solve_to(&sys, target).unwrap();
        assert_eq!(s.t(), target, "stop time not hit exactly");
        if target == t_end {
            return s;
        }
        k += 1;
    }
}

#[test]
fn communication_step_shorter_and_longer_than_the_delay() {
    let tau = 0.05;
    let (t0, t_end) = (0.3, 2.3);
    let short = run_with_communication_step(tau / 7.0, t0, t_end);
    let long = run_with_communication_step(3.0 * tau, t0, t_end);
    let free = run_with_communication_step(t_end - t0, t0, t_end);
    for s in [&short, &long] {
        for i in 0..2 {
            let d = (s.x()[i] - free.x()[i]).abs();
            assert!(d < 1e-8, "state {i} differs by {d:e} ({:?} vs {:?})", s.x(), free.x());
        }
    }
    eprintln!(
        "steps: h_comm = tau/7: {}, 3 tau: {}, one interval: {}",
        short.stats().steps,
        long.stats().steps,
        free.stats().steps
    );
}

#[test]
fn breaking_points_and_stop_times_are_hit_exactly() {
    let sys = stance_like_oscillator();
    let tau = sys.delay();
    let t0 = 0.3;
    let mut s = Solver::new(t0, [0.1, 0.0], 1.0, adaptive(1e-6, 1e-9));
    let mut times = Vec::new();
    s.set_stop_time(0.52).unwrap();
    while s.step(&sys).unwrap() == StopReason::InternalStep {
        times.push(s.t());
    }
    times.push(s.t());
    assert_eq!(s.t(), 0.52);
    let t_mark = s.t();
    s.mark_discontinuity(t_mark);
    s.set_stop_time(0.9).unwrap();
    while s.step(&sys).unwrap() == StopReason::InternalStep {
        times.push(s.t());
    }
    assert_eq!(s.t(), 0.9);
    for k in 1..=4 {
        let b = t0 + k as f64 * tau;
        assert!(times.contains(&b), "t0 + {k} tau = {b} not hit: {times:?}");
        let b = t_mark + k as f64 * tau;
        assert!(times.contains(&b), "mark + {k} tau = {b} not hit: {times:?}");
    }
    // A stop time a few ulps behind the current time counts as reached, not as an error.
    let almost = f64::from_bits(0.9f64.to_bits() - 2);
    s.set_stop_time(almost).unwrap();
    assert_eq!(s.step(&sys).unwrap(), StopReason::StopTime);
    assert_eq!(s.t(), 0.9);
    // Bounded memory: history spans max_delay, not the whole run.
    let mut long = Solver::new(0.0, [0.1, 0.0], 0.06, adaptive(1e-6, 1e-9));
    long.solve_to(&sys, 200.0).unwrap();
    assert!(long.history_len() < 50, "{} history points", long.history_len());
}

// ---------------------------------------------------------------------------------------
// (5) Snapshots continue bit-identically.
// ---------------------------------------------------------------------------------------

fn check_snapshot_continues_identically(internal_steps: usize, mark: bool) {
    let sys = stance_like_oscillator();
    let mut original = Solver::new(0.0, [0.1, 0.0], 0.2, adaptive(1e-7, 1e-10));
    // Internal steps, not a stop time: the snapshot falls mid-way with an LU being reused.
    original.set_stop_time(10.0).unwrap();
    for _ in 0..internal_steps {
        assert_eq!(original.step(&sys).unwrap(), StopReason::InternalStep);
    }
    let t_snap = original.t();
    if mark {
        original.mark_discontinuity(t_snap);
    }
    let json = serde_json::to_string(&original).unwrap();
    let mut restored: Solver<2> = serde_json::from_str(&json).unwrap();
    let mut cloned = original.clone();
    assert_eq!(serde_json::to_string(&restored).unwrap(), json);
    for s in [&mut original, &mut restored, &mut cloned] {
        for k in 1..=300 {
            s.solve_to(&sys, t_snap + k as f64 * 0.01).unwrap();
        }
        s.solve_to(&sys, t_snap + 7.0).unwrap();
    }
    for other in [&restored, &cloned] {
        assert_eq!(other.t().to_bits(), original.t().to_bits());
        for i in 0..2 {
            assert_eq!(other.x()[i].to_bits(), original.x()[i].to_bits(), "snapshot after {internal_steps} steps, mark {mark}");
        }
        assert_eq!(other.stats(), original.stats());
        let t = original.t() - 0.123;
        assert_eq!(other.interpolate(t).unwrap(), original.interpolate(t).unwrap());
    }
    assert_eq!(serde_json::to_string(&restored).unwrap(), serde_json::to_string(&original).unwrap());
}

#[test]
fn clone_and_serde_round_trip_continue_bit_identically() {
    for internal_steps in [3, 17, 40, 101, 250] {
        check_snapshot_continues_identically(internal_steps, false);
    }
    check_snapshot_continues_identically(40, true);
}

// ---------------------------------------------------------------------------------------
// (6) Errors leave the solver at its last accepted step.
// ---------------------------------------------------------------------------------------

#[test]
fn non_finite_rhs_is_reported_and_state_kept() {
    let sys = Dde {
        tau: 0.1,
        f: |t: f64, x: &[f64; 1], xd: &[f64; 1]| if t > 0.5 { [f64::NAN] } else { [-x[0] + 0.5 * xd[0]] },
        jac: |_t: f64, _x: &[f64; 1], _xd: &[f64; 1]| SMatrix::<f64, 1, 1>::new(-1.0),
    };
    let mut s = Solver::new(0.0, [1.0], 0.2, adaptive(1e-6, 1e-9));
    s.set_stop_time(1.0).unwrap();
    let failure = loop {
        let before = s.clone();
        match s.step(&sys) {
            Ok(StopReason::InternalStep) => continue,
            Ok(StopReason::StopTime) => panic!("NaN not detected"),
            Err(e) => break (e, before),
        }
    };
    let (error, before) = failure;
    match error {
        SolverError::NonFinite { time } => assert!(time > 0.5 && time <= 1.0, "reported at {time}"),
        other => panic!("wrong error {other:?}"),
    }
    assert_eq!(s.t(), before.t());
    assert!(s.t() <= 0.5);
    assert_eq!(s.x(), before.x());
    assert!(s.x()[0].is_finite());
    for i in 0..=10 {
        let t = s.t() - 0.01 * i as f64;
        assert_eq!(s.interpolate(t).unwrap(), before.interpolate(t).unwrap());
    }
    // Asking again gives the same error, not a corrupted state.
    assert!(matches!(s.step(&sys), Err(SolverError::NonFinite { .. })));
    assert_eq!(s.x(), before.x());
}

#[test]
fn bad_requests_are_errors() {
    let sys = stance_like_oscillator();
    let mut s = Solver::new(0.0, [0.1, 0.0], 0.2, adaptive(1e-6, 1e-9));
    s.solve_to(&sys, 1.0).unwrap();
    assert!(matches!(s.set_stop_time(0.5), Err(SolverError::StopTimeInPast { .. })));
    assert!(matches!(s.solve_to(&sys, 0.99), Err(SolverError::StopTimeInPast { .. })));
    assert!(matches!(s.set_stop_time(f64::NAN), Err(SolverError::InvalidSetting { .. })));
    assert_eq!(s.t(), 1.0);
    assert!(matches!(s.interpolate(0.5), Err(SolverError::OutsideHistory { .. })));
    assert!(matches!(s.interpolate(1.5), Err(SolverError::OutsideHistory { .. })));
    assert!(s.interpolate(0.85).is_ok());

    let mut small = Solver::new(0.0, [0.1, 0.0], 0.01, adaptive(1e-6, 1e-9));
    assert_eq!(small.solve_to(&sys, 1.0), Err(SolverError::DelayTooLarge { delay: 0.05, span: 0.01 }));
    let mut bad = Solver::new(0.0, [0.1, 0.0], 0.2, adaptive(-1.0, 1e-9));
    assert!(matches!(bad.solve_to(&sys, 1.0), Err(SolverError::InvalidSetting { name: "rtol", .. })));
    let mut few = Solver::new(0.0, [0.1, 0.0], 0.2, SolverOptions { max_steps: 5, ..adaptive(1e-8, 1e-11) });
    assert!(matches!(few.solve_to(&sys, 10.0), Err(SolverError::TooManySteps { .. })));
}

/// A system whose Jacobian is not finite (as a derivative can fail at a saturated switch while
/// the value is fine) still integrates: the solver uses forward differences for `W`.
#[test]
fn non_finite_jacobian_falls_back_to_differences() {
    let sys = Dde {
        tau: 1.0,
        f: |_t: f64, _x: &[f64; 1], xd: &[f64; 1]| [-xd[0]],
        jac: |_t: f64, _x: &[f64; 1], _xd: &[f64; 1]| SMatrix::<f64, 1, 1>::new(f64::NAN),
    };
    let mut s = Solver::new(0.0, [1.0], 1.0, adaptive(1e-8, 1e-10));
    s.solve_to(&sys, 5.0).unwrap();
    assert!(s.stats().finite_difference_jacobians > 0);
    assert!((s.x()[0] - exact_negative_feedback(5.0)).abs() < 1e-6);
}
