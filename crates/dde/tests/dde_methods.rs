//! The integrator's methods ([`Method::Explicit`] = DOPRI5, [`Method::Auto`] = DOPRI5 while
//! not stiff, ROS34PW2 while stiff), each behaviour checked against an independent number:
//! an exact (manufactured) solution, the slow manifold of a stiff problem, the Rosenbrock
//! method alone at a tight tolerance, and a restored snapshot.

use nalgebra::SMatrix;
use reflex_dde::test_problems::ClosureDde as Dde;
use reflex_dde::{DdeSystem, Method, Solver, SolverOptions, StopReason};

fn options(method: Method, rtol: f64) -> SolverOptions {
    SolverOptions { rtol, atol: rtol * 1e-3, method, ..SolverOptions::default() }
}

/// `y = sin t` solves `y' = cos t - 2 (y - sin t) - (y^2 - sin^2 t) + (sin y(t-1) - sin
/// phi(t-1))/2`, `phi(s) = sin s` for `s > 0`, 0 before (the constant initial function).
fn manufactured() -> impl DdeSystem<1> {
    let phi = |s: f64| if s > 0.0 { s.sin() } else { 0.0 };
    Dde {
        tau: 1.0,
        f: move |t: f64, x: &[f64; 1], xd: &[f64; 1]| {
            let (y, st) = (x[0], t.sin());
            [t.cos() - 2.0 * (y - st) - (y * y - st * st) + 0.5 * (xd[0].sin() - phi(t - 1.0).sin())]
        },
        jac: |_t: f64, x: &[f64; 1], _xd: &[f64; 1]| SMatrix::<f64, 1, 1>::new(-2.0 - 2.0 * x[0]),
    }
}

/// Fixed steps: DOPRI5's global error falls like h^5 -- the delayed values come from its
/// order-4 dense output kept in the history (the Hermite cubic alone would limit it to h^4).
#[test]
fn dopri5_converges_with_order_five_on_a_nonlinear_dde() {
    let sys = manufactured();
    let errors: Vec<f64> = [0.1, 0.05, 0.025, 0.0125]
        .iter()
        .map(|&h| {
            let options = SolverOptions { fixed_step: Some(h), method: Method::Explicit, ..SolverOptions::default() };
            let mut s = Solver::new(0.0, [0.0], 1.0, options);
            let mut worst: f64 = 0.0;
            for k in 1..=40 {
                let t = k as f64 * 0.1;
                s.solve_to(&sys, t).unwrap();
                worst = worst.max((s.x()[0] - t.sin()).abs());
            }
            worst
        })
        .collect();
    let orders: Vec<f64> = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
    eprintln!("DOPRI5 fixed steps: errors {errors:?}, orders {orders:.2?}");
    for p in &orders {
        assert!((4.5..=5.7).contains(p), "observed order {p} (errors {errors:?})");
    }
}

/// The dense output between steps (what a communication point reads) is as accurate as the
/// steps: adaptive DOPRI5 on the manufactured problem, read every 7 ms between steps of
/// ~50 ms.
#[test]
fn dopri5_dense_output_between_steps_is_accurate() {
    let sys = manufactured();
    let mut s = Solver::new(0.0, [0.0], 1.0, options(Method::Explicit, 1e-9));
    let mut worst: f64 = 0.0;
    for k in 1..=570 {
        let t = k as f64 * 0.007;
        s.set_stop_time_passing(t).unwrap();
        while s.step(&sys).unwrap() == StopReason::InternalStep {}
        worst = worst.max((s.interpolate(t).unwrap()[0] - t.sin()).abs());
    }
    eprintln!("DOPRI5 dense output: max error {worst:.2e}, {:?}", s.stats());
    assert!(worst < 1e-8, "{worst}");
    assert!(s.stats().steps < 400, "the dense output, not landing, serves the 570 points: {:?}", s.stats());
    assert_eq!(s.stats().jacobian_evaluations, 0);
}

/// A damped oscillator with delayed feedback (the stance model's structure, not stiff):
/// Auto never needs a Jacobian, takes fewer steps than the Rosenbrock method at the same
/// tolerance, and agrees with the Rosenbrock method run at a much tighter one.
fn oscillator() -> impl DdeSystem<2> {
    Dde {
        tau: 0.05,
        f: |_t: f64, x: &[f64; 2], xd: &[f64; 2]| [x[1], -20.0 * x[0] - 2.0 * x[1] - 10.0 * xd[0] - 3.0 * xd[1]],
        jac: |_t: f64, _x: &[f64; 2], _xd: &[f64; 2]| SMatrix::<f64, 2, 2>::new(0.0, 1.0, -20.0, -2.0),
    }
}

#[test]
fn auto_mode_stays_explicit_on_a_non_stiff_problem() {
    let sys = oscillator();
    let mut reference = Solver::new(0.0, [0.1, 0.0], 0.1, options(Method::Rosenbrock, 1e-12));
    let mut auto = Solver::new(0.0, [0.1, 0.0], 0.1, options(Method::Auto, 1e-7));
    let mut rosenbrock = Solver::new(0.0, [0.1, 0.0], 0.1, options(Method::Rosenbrock, 1e-7));
    let mut worst: f64 = 0.0;
    for k in 1..=100 {
        let t = k as f64 * 0.1;
        for s in [&mut reference, &mut auto, &mut rosenbrock] {
            s.solve_to(&sys, t).unwrap();
        }
        worst = worst.max((auto.x()[0] - reference.x()[0]).abs());
    }
    eprintln!("auto {:?}\nrosenbrock {:?}\nmax error {worst:.2e}", auto.stats(), rosenbrock.stats());
    assert_eq!(auto.stats().jacobian_evaluations, 0);
    assert!(auto.stats().steps * 2 < rosenbrock.stats().steps);
    assert!(worst < 1e-7, "{worst}");
}

/// `x1' = -k(z) (x1 - cos z) + x2(t - tau)`, `x2' = -x2 + x1(t - tau)`, `z' = 1` (a clock,
/// so that the Jacobian sees the time dependence), with `k` rising from 1 to 1e5 around
/// z = 4 and back: stiff only in the middle.
fn stiff_in_the_middle() -> impl DdeSystem<3> {
    let k = |z: f64| 1.0 + 1e5 * (-((z - 4.0) / 0.6).powi(2)).exp();
    let dk = move |z: f64| -2.0 * (z - 4.0) / 0.36 * (k(z) - 1.0);
    Dde {
        tau: 0.1,
        f: move |_t: f64, x: &[f64; 3], xd: &[f64; 3]| [-k(x[2]) * (x[0] - x[2].cos()) + xd[1], -x[1] + xd[0], 1.0],
        jac: move |_t: f64, x: &[f64; 3], _xd: &[f64; 3]| {
            let z = x[2];
            SMatrix::<f64, 3, 3>::new(
                -k(z), 0.0, -dk(z) * (x[0] - z.cos()) - k(z) * z.sin(),
                0.0, -1.0, 0.0,
                0.0, 0.0, 0.0,
            )
        },
    }
}

#[test]
fn auto_mode_hands_stiff_stretches_to_the_rosenbrock_method_and_back() {
    let sys = stiff_in_the_middle();
    let mut auto = Solver::new(0.0, [1.0, 0.0, 0.0], 0.1, options(Method::Auto, 1e-6));
    let mut explicit = Solver::new(0.0, [1.0, 0.0, 0.0], 0.1, options(Method::Explicit, 1e-6));
    let mut reference = Solver::new(0.0, [1.0, 0.0, 0.0], 0.1, options(Method::Rosenbrock, 1e-11));
    let mut counts = Vec::new();
    let mut worst: f64 = 0.0;
    for t in [2.0, 3.5, 4.5, 6.5, 8.0, 10.0] {
        for s in [&mut auto, &mut explicit, &mut reference] {
            s.solve_to(&sys, t).unwrap();
        }
        worst = worst.max((auto.x()[0] - reference.x()[0]).abs()).max((auto.x()[1] - reference.x()[1]).abs());
        counts.push((t, auto.stats().steps, auto.stats().jacobian_evaluations));
    }
    eprintln!("auto (t, steps, Jacobians): {counts:?}\nauto {:?}\nexplicit {:?}", auto.stats(), explicit.stats());
    // Non-stiff start: no Jacobian.
    assert_eq!(counts[0].2, 0, "{counts:?}");
    // Stiff middle: the Rosenbrock method (Jacobians) with far fewer steps than DOPRI5.
    assert!(counts[2].2 > 0, "{counts:?}");
    let stiff_steps = counts[2].1 - counts[0].1;
    assert!(stiff_steps * 10 < explicit.stats().steps as u64, "{counts:?}, explicit {:?}", explicit.stats());
    // Non-stiff again from t ~ 6: back to DOPRI5, no further Jacobians.
    assert_eq!(counts[5].2, counts[4].2, "{counts:?}");
    assert!(worst < 1e-5, "auto vs reference: {worst}");
}

/// A snapshot taken in either mode continues bit-identically (the mode, its votes and
/// the Jacobian's spectral radius estimate are part of the state).
#[test]
fn auto_mode_snapshots_continue_bit_identically() {
    let sys = stiff_in_the_middle();
    for t_snap in [1.0, 4.0] {
        let mut original = Solver::new(0.0, [1.0, 0.0, 0.0], 0.1, options(Method::Auto, 1e-6));
        original.solve_to(&sys, t_snap).unwrap();
        let json = serde_json::to_string(&original).unwrap();
        let mut restored: Solver<3> = serde_json::from_str(&json).unwrap();
        for s in [&mut original, &mut restored] {
            for k in 1..=100 {
                s.solve_to(&sys, t_snap + k as f64 * 0.05).unwrap();
            }
        }
        assert_eq!(restored.stats(), original.stats());
        for i in 0..3 {
            assert_eq!(restored.x()[i].to_bits(), original.x()[i].to_bits(), "snapshot at {t_snap}");
        }
    }
}

/// Rolling back into a DOPRI5 segment keeps the dense output on the part that remains
/// (the quartic correction is cut to the shorter segment, not dropped).
#[test]
fn rollback_inside_a_dopri5_step_keeps_its_dense_output() {
    let sys = manufactured();
    let mut s = Solver::new(0.0, [0.0], 2.0, options(Method::Explicit, 1e-6));
    s.set_stop_time_passing(1.3).unwrap();
    while s.step(&sys).unwrap() == StopReason::InternalStep {}
    assert!(s.t() > 1.3);
    let before: Vec<f64> = (0..=10).map(|k| s.interpolate(1.3 - 0.002 * k as f64).unwrap()[0]).collect();
    s.rollback_to(1.3).unwrap();
    for (k, b) in before.iter().enumerate() {
        let after = s.interpolate(1.3 - 0.002 * k as f64).unwrap()[0];
        assert!((after - b).abs() <= 1e-15 * b.abs().max(1.0), "k = {k}: {after} vs {b}");
    }
    s.solve_to(&sys, 3.0).unwrap();
    assert!((s.x()[0] - 3f64.sin()).abs() < 1e-5, "{}", s.x()[0] - 3f64.sin());
}

/// The manufactured problem above with a short delay and a strong delayed coupling
/// (`k (sin y(t - tau) - sin phi(t - tau))`, exact solution `sin t` for any `tau`; `k < 0`
/// keeps it stable, `k > 0` would amplify every error by up to `e^(k t)`).
fn manufactured_short_delay(tau: f64, k: f64) -> impl DdeSystem<1> {
    let phi = |s: f64| if s > 0.0 { s.sin() } else { 0.0 };
    Dde {
        tau,
        f: move |t: f64, x: &[f64; 1], xd: &[f64; 1]| {
            let (y, st) = (x[0], t.sin());
            [t.cos() - 2.0 * (y - st) - (y * y - st * st) + k * (xd[0].sin() - phi(t - tau).sin())]
        },
        jac: |_t: f64, x: &[f64; 1], _xd: &[f64; 1]| SMatrix::<f64, 1, 1>::new(-2.0 - 2.0 * x[0]),
    }
}

/// Delays far below the step the solution needs: with `overlap_below` above the delay the
/// steps are not capped at tau, and delayed arguments inside a step come from its own dense
/// output, iterated. Each method stays accurate against the exact solution, in a few
/// hundred steps where the method of steps needs 4 / tau.
#[test]
fn steps_longer_than_a_short_delay_stay_accurate() {
    for tau in [1e-7, 1e-5, 3e-4] {
        for method in [Method::Explicit, Method::Rosenbrock, Method::Auto] {
            let sys = manufactured_short_delay(tau, -20.0);
            let options = SolverOptions { overlap_below: 1e-3, ..options(method, 1e-8) };
            let mut s = Solver::new(0.0, [0.0], 1.0, options);
            let mut worst: f64 = 0.0;
            for i in 1..=40 {
                let t = i as f64 * 0.1;
                s.solve_to(&sys, t).unwrap();
                worst = worst.max((s.x()[0] - t.sin()).abs());
            }
            let steps = s.stats().steps;
            eprintln!("tau {tau:e}, {method:?}: error {worst:.2e}, {steps} steps, {} rejected", s.stats().rejected_steps);
            assert!(worst < 1e-6, "tau {tau:e}, {method:?}: error {worst:e}");
            assert!(steps < 3_000, "tau {tau:e}, {method:?}: {steps} steps");
        }
    }
}

/// The same problem integrated by the method of steps (h <= tau) and by overlapping steps
/// agree: two ways to the same solution of y' = -y(t - tau) on [0, 1] with tau = 2e-3
/// (overlap_below above it), against its exact piecewise-polynomial solution.
#[test]
fn overlapping_steps_and_the_method_of_steps_agree_with_the_exact_solution() {
    let tau = 2e-3;
    let exact = |t: f64| {
        // y = sum_k (-1)^k (t - (k - 1) tau)^k / k! over the terms with t > (k - 1) tau.
        let (mut sum, mut factorial, mut k) = (0.0, 1.0, 0);
        while t - (k as f64 - 1.0) * tau > 0.0 {
            if k > 0 {
                factorial *= k as f64;
            }
            sum += (-1f64).powi(k) * (t - (k as f64 - 1.0) * tau).powi(k) / factorial;
            k += 1;
        }
        sum
    };
    let sys = Dde {
        tau,
        f: |_t: f64, _x: &[f64; 1], xd: &[f64; 1]| [-xd[0]],
        jac: |_t: f64, _x: &[f64; 1], _xd: &[f64; 1]| SMatrix::<f64, 1, 1>::zeros(),
    };
    for overlap_below in [0.0, 1e-2] {
        let options = SolverOptions { overlap_below, ..options(Method::Auto, 1e-9) };
        let mut s = Solver::new(0.0, [1.0], 1.0, options);
        let mut worst: f64 = 0.0;
        for i in 1..=20 {
            let t = i as f64 * 0.05;
            s.solve_to(&sys, t).unwrap();
            worst = worst.max((s.x()[0] - exact(t)).abs());
        }
        eprintln!("overlap_below {overlap_below}: error {worst:.2e}, {} steps", s.stats().steps);
        assert!(worst < 1e-7, "overlap_below {overlap_below}: error {worst:e}");
    }
}
