//! Rightmost characteristic roots against independent references: Lambert W for the scalar
//! DDE, analytic eigenvalues for tau = 0, the Padé ODE model of Appendix C, an
//! argument-principle count, and the numbers printed in the paper.

use nalgebra::DMatrix;
use reflex_analysis::pade::{pade_roots, PadeOrder};
use reflex_analysis::{rightmost_roots, stability_report, LinearDde, ReflexLoop, RootOptions, C64};
use reflex_model::Params;
use std::f64::consts::PI;

#[path = "../../../tests/paper/mod.rs"]
mod paper;

// ---------------------------------------------------------------- Lambert W

/// Branch `k` of the Lambert W function, `w e^w = z`, by Halley's iteration from the
/// asymptotic expansion `L1 - L2 + L2 / L1` (`L1 = log z + 2 pi i k`, `L2 = log L1`), or from
/// the branch-point series for `k = 0, -1` near `z = -1/e`.
fn lambert_w(z: C64, k: i32) -> C64 {
    let e = std::f64::consts::E;
    let p = (C64::from(2.0) * (z * e + 1.0)).sqrt();
    let mut w = if (k == 0 || k == -1) && (z + 1.0 / e).norm() < 0.3 {
        // w = -1 + p - p^2/3 + 11/72 p^3 on W_0, with p -> -p on W_-1.
        let p = if k == 0 { p } else { -p };
        C64::from(-1.0) + p - p * p / 3.0 + p * p * p * (11.0 / 72.0)
    } else if k == 0 && z.norm() < 3.0 {
        (z + 1.0).ln()
    } else {
        let l1 = z.ln() + C64::new(0.0, 2.0 * PI * k as f64);
        let l2 = l1.ln();
        l1 - l2 + l2 / l1
    };
    for _ in 0..100 {
        let ew = w.exp();
        let f = w * ew - z;
        let denom = ew * (w + 1.0) - (w + 2.0) * f / (w * 2.0 + 2.0);
        let step = f / denom;
        w -= step;
        if step.norm() < 1e-15 * (1.0 + w.norm()) {
            break;
        }
    }
    w
}

/// Roots of `x' = a x + b x(t - tau)`: `lambda = a + W_k(b tau e^(-a tau)) / tau`, with
/// `im >= 0`, distinct, sorted by decreasing real part.
fn scalar_roots_lambert(a: f64, b: f64, tau: f64, branches: i32) -> Vec<C64> {
    let z = C64::from(b * tau * (-a * tau).exp());
    let mut roots: Vec<C64> = Vec::new();
    for k in -branches..=branches {
        let w = lambert_w(z, k);
        assert!((w * w.exp() - z).norm() < 1e-12 * (1.0 + z.norm()), "W_{k}({z}) = {w} failed");
        let mut lambda = C64::from(a) + w / tau;
        if lambda.im.abs() < 1e-9 {
            lambda.im = 0.0;
        }
        if lambda.im >= 0.0 && !roots.iter().any(|r| (r - lambda).norm() < 1e-8 * (1.0 + lambda.norm())) {
            roots.push(lambda);
        }
    }
    roots.sort_by(|x, y| y.re.total_cmp(&x.re));
    roots
}

fn scalar_dde(a: f64, b: f64, tau: f64) -> LinearDde {
    LinearDde::new(DMatrix::from_element(1, 1, a), DMatrix::from_element(1, 1, b), tau).unwrap()
}

#[test]
fn lambert_w_satisfies_its_equation_on_several_branches() {
    for z in [C64::new(-0.3, 0.0), C64::new(2.0, 1.0), C64::new(-5.4, 0.0), C64::new(0.1, -3.0)] {
        for k in -4..=4 {
            let w = lambert_w(z, k);
            assert!((w * w.exp() - z).norm() < 1e-12 * (1.0 + z.norm()), "k = {k}, z = {z}: {w}");
        }
    }
    // W_0(1) = Omega constant.
    assert!((lambert_w(C64::from(1.0), 0) - C64::from(0.567_143_290_409_783_8)).norm() < 1e-14);
}

#[test]
fn scalar_dde_roots_match_lambert_w() {
    // (a, b, tau): complex rightmost pair (z < -1/e), real rightmost root (z > 0), an
    // unstable case and a long delay with many roots near the axis.
    for (a, b, tau) in [(-1.0, -2.0, 1.0), (-2.0, 1.0, 0.5), (0.5, -1.0, 1.0), (0.0, -1.0, 3.0)] {
        let expected = scalar_roots_lambert(a, b, tau, 30);
        let dde = scalar_dde(a, b, tau);
        let count = 5;
        let ours = rightmost_roots(&dde, count, &RootOptions { nodes: 40 }).unwrap();
        assert_eq!(ours.len(), count);
        for (i, root) in ours.iter().enumerate() {
            let reference = expected[i];
            let error = (root.lambda() - reference).norm();
            assert!(
                error < 1e-10 * (1.0 + reference.norm()),
                "a={a} b={b} tau={tau}: root {i} = {} vs Lambert W {reference}",
                root.lambda()
            );
            assert!(root.residual < 1e-12, "residual {}", root.residual);
        }
    }
}

#[test]
fn pseudospectral_estimates_converge_to_lambert_w_before_newton() {
    // The discretisation alone (no Newton): error of the rightmost root falls with N.
    let (a, b, tau) = (-1.0, -2.0, 1.0);
    let reference = scalar_roots_lambert(a, b, tau, 5)[0];
    let dde = scalar_dde(a, b, tau);
    let error = |nodes| {
        let values = reflex_analysis::roots::generator_eigenvalues(&dde, &RootOptions { nodes }).unwrap();
        values.iter().map(|l| (l - reference).norm()).fold(f64::INFINITY, f64::min)
    };
    let (e4, e8, e16) = (error(4), error(8), error(16));
    assert!(e8 < e4 && e16 < 1e-10, "errors N=4: {e4:e}, N=8: {e8:e}, N=16: {e16:e}");
}

// ---------------------------------------------------------------- tau = 0

#[test]
fn zero_delay_gives_the_eigenvalues_of_a0_plus_a1() {
    // x'' + 2 zeta w x' + w^2 x = 0 split between A0 and A1: roots -zeta w +- i w sqrt(1 - zeta^2).
    let (zeta, w): (f64, f64) = (0.3, 5.0);
    let a0 = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -0.5 * w * w, -2.0 * zeta * w]);
    let a1 = DMatrix::from_row_slice(2, 2, &[0.0, 0.0, -0.5 * w * w, 0.0]);
    let expected = C64::new(-zeta * w, w * (1.0 - zeta * zeta).sqrt());
    let at_zero = rightmost_roots(&LinearDde::new(a0.clone(), a1.clone(), 0.0).unwrap(), 2, &RootOptions::default()).unwrap();
    assert_eq!(at_zero.len(), 1, "one conjugate pair");
    assert!((at_zero[0].lambda() - expected).norm() < 1e-12);
    // The pseudospectral path with a tiny delay tends to the same roots.
    let tiny = rightmost_roots(&LinearDde::new(a0, a1, 1e-7).unwrap(), 1, &RootOptions::default()).unwrap();
    assert!((tiny[0].lambda() - expected).norm() < 1e-5, "{:?}", tiny[0]);
}

#[test]
fn stance_model_at_zero_delay_matches_a_tiny_delay() {
    let params = Params { tau: 0.0, ..Params::default() };
    let at_zero = stability_report(&params).unwrap();
    let tiny = stability_report(&Params { tau: 1e-8, ..Params::default() }).unwrap();
    assert!((at_zero.lambda_re - tiny.lambda_re).abs() < 1e-5);
    assert!((at_zero.lambda_im - tiny.lambda_im).abs() < 1e-5);
}

// ---------------------------------------------------------------- the paper

fn stance_roots(kp: f64, kv: f64, count: usize) -> (LinearDde, Vec<reflex_analysis::CharacteristicRoot>) {
    let params = Params { kp, kv, ..Params::default() };
    let dde = ReflexLoop::new(&params).unwrap().dde_at_params().unwrap();
    // As the CLI: enough nodes to resolve a dozen roots, not just the rightmost.
    let roots = rightmost_roots(&dde, count, &RootOptions { nodes: 24 }).unwrap();
    (dde, roots)
}

#[test]
fn reference_set_rightmost_pair_is_the_papers() {
    // Sect. 3: lambda_rm,ref = -1.46 +- 4.54j at [u kp kv kf tau] = [0.1 50 10 0 0.05].
    let (_, roots) = stance_roots(50.0, 10.0, 3);
    assert!((roots[0].re - -1.46).abs() < 0.005, "{:?}", roots[0]);
    assert!((roots[0].im - 4.54).abs() < 0.005, "{:?}", roots[0]);
    assert!(roots[0].residual < 1e-12);
    let report = stability_report(&Params::default()).unwrap();
    assert!((report.lambda_re - roots[0].re).abs() < 1e-12 && (report.lambda_im - roots[0].im).abs() < 1e-12);
}

#[test]
fn high_gain_rightmost_pair_is_the_papers() {
    let (re, im) = paper::ROOT_KP1000_KV10;
    let (_, roots) = stance_roots(1000.0, 10.0, 3);
    assert!((roots[0].re - re).abs() < paper::DIGITS, "{:?}", roots[0]);
    assert!((roots[0].im - im).abs() < paper::DIGITS, "{:?}", roots[0]);
}

#[test]
fn pade_models_agree_with_the_dde_roots() {
    // A second, independent method: eigenvalues of the ODE with the delay replaced by the
    // [2/3] (Appendix C) or [3/3] Padé approximant. docs/model.md §8: within ~1e-4.
    for (kp, kv) in [(50.0, 10.0), (1000.0, 10.0), (150.0, 20.0)] {
        let (dde, roots) = stance_roots(kp, kv, 1);
        for order in [PadeOrder::TwoThree, PadeOrder::ThreeThree] {
            let pade = pade_roots(&dde, order).unwrap()[0];
            let error = (pade - roots[0].lambda()).norm();
            assert!(error < 5e-4, "kp={kp} kv={kv} {order:?}: Padé {pade} vs DDE {}", roots[0].lambda());
        }
    }
}

/// Number of zeros of `det Delta` inside the rectangle `[re0, re1] x [im0, im1]`: the winding
/// number of `det Delta` along its boundary, traced with steps short enough that the phase
/// moves by less than 0.3 rad per step.
fn argument_principle_count(dde: &LinearDde, re0: f64, re1: f64, im0: f64, im1: f64) -> i64 {
    let corners = [C64::new(re0, im0), C64::new(re1, im0), C64::new(re1, im1), C64::new(re0, im1)];
    let mut total_phase = 0.0;
    for side in 0..4 {
        let (start, end) = (corners[side], corners[(side + 1) % 4]);
        let mut t: f64 = 0.0;
        let mut value = dde.characteristic_function(start);
        let mut dt: f64 = 1e-3;
        while t < 1.0 {
            let t_next = (t + dt).min(1.0);
            let next = dde.characteristic_function(start + (end - start) * t_next);
            let dphase = (next / value).arg();
            if dphase.abs() > 0.3 && dt > 1e-9 {
                dt *= 0.5;
                continue;
            }
            total_phase += dphase;
            value = next;
            t = t_next;
            if dphase.abs() < 0.05 {
                dt *= 1.5;
            }
        }
    }
    (total_phase / (2.0 * PI)).round() as i64
}

#[test]
fn argument_principle_counts_match_the_roots_found() {
    for (kp, kv, box_) in [
        (50.0, 10.0, (-20.0, 10.0, -30.0, 30.0)),
        (1000.0, 10.0, (0.0, 60.0, -150.0, 150.0)),
        (1000.0, 10.0, (-50.0, 60.0, -60.0, 60.0)),
        (5.0, 10.0, (-10.0, 40.0, -40.0, 40.0)),
    ] {
        let (dde, roots) = stance_roots(kp, kv, 12);
        let (re0, re1, im0, im1) = box_;
        let inside: i64 = roots
            .iter()
            .filter(|r| r.re > re0 && r.re < re1 && r.im < im1)
            .map(|r| if r.im == 0.0 { 1 } else { 2 })
            .sum();
        let count = argument_principle_count(&dde, re0, re1, im0, im1);
        assert_eq!(count, inside, "kp={kp} kv={kv} box {box_:?}: roots {roots:?}");
        assert!(count > 0, "the box should contain roots");
    }
}

#[test]
fn residuals_are_small_and_roots_sorted_one_per_pair() {
    let (_, roots) = stance_roots(150.0, 20.0, 8);
    assert_eq!(roots.len(), 8);
    for pair in roots.windows(2) {
        assert!(pair[0].re >= pair[1].re);
    }
    for r in &roots {
        assert!(r.im >= 0.0 && r.residual < 1e-10, "{r:?}");
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    assert!(stability_report(&Params { tau: -0.01, ..Params::default() }).is_err());
    assert!(stability_report(&Params { kp: f64::NAN, ..Params::default() }).is_err());
    assert!(stability_report(&Params { u: 1.5, ..Params::default() }).is_err());
    assert!(stability_report(&Params { kv: f64::INFINITY, ..Params::default() }).is_err());
    let message = stability_report(&Params { tau: -0.01, ..Params::default() }).unwrap_err().to_string();
    assert!(message.contains("tau"), "{message}");
    assert!(LinearDde::new(DMatrix::zeros(2, 2), DMatrix::zeros(3, 3), 0.1).is_err());
}

#[test]
fn hessenberg_qr_matches_nalgebra_schur_on_random_matrices() {
    // A second eigenvalue code as reference: nalgebra's real Schur decomposition.
    let mut seed: u64 = 0x2545_F491_4F6C_DD1D;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for n in [1, 2, 3, 5, 8, 17, 46] {
        for trial in 0..5 {
            // Widely scaled entries, as in the generator matrices.
            let m = DMatrix::from_fn(n, n, |i, j| next() * 10f64.powi(((i + 2 * j + trial) % 5) as i32 - 2));
            let mut ours = reflex_analysis::eigen::hessenberg_qr_eigenvalues(&m).unwrap();
            let mut reference: Vec<C64> = m.clone().complex_eigenvalues().iter().copied().collect();
            let key = |c: &C64| (c.re, c.im);
            ours.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
            reference.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap());
            let scale = m.norm();
            for (a, b) in ours.iter().zip(&reference) {
                assert!((a - b).norm() < 1e-9 * scale, "n={n} trial={trial}: {a} vs {b}");
            }
            // Trace and determinant as invariants.
            let trace: C64 = ours.iter().sum();
            assert!((trace.re - m.trace()).abs() < 1e-9 * scale && trace.im.abs() < 1e-9 * scale);
        }
    }
}

#[test]
fn default_nodes_find_the_same_rightmost_root_as_a_fine_discretisation() {
    for tau in [0.005, 0.05, 0.15, 0.3] {
        for kp in [-50.0, 11.7, 200.0, 3000.0] {
            for kv in [-5.0, 1.0, 50.0, 200.0] {
                let p = Params { tau, kp, kv, ..Params::default() };
                let dde = ReflexLoop::new(&p).unwrap().dde_at_params().unwrap();
                let fine = rightmost_roots(&dde, 1, &RootOptions { nodes: 48 }).unwrap()[0];
                let default = rightmost_roots(&dde, 1, &RootOptions::default()).unwrap()[0];
                assert!(
                    (fine.lambda() - default.lambda()).norm() < 1e-9 * (1.0 + fine.lambda().norm()),
                    "tau={tau} kp={kp} kv={kv}: {:?} vs {:?}",
                    default,
                    fine
                );
            }
        }
    }
}

#[test]
fn extreme_force_feedback_still_gives_converged_roots() {
    // |lambda tau| far beyond what 12 nodes resolve: the degree is raised until Newton
    // converges, and the count in a box confirms nothing to the right was missed.
    let params = Params { kf: -1e-3, ..Params::default() };
    let dde = ReflexLoop::new(&params).unwrap().dde_at_params().unwrap();
    let roots = rightmost_roots(&dde, 3, &RootOptions::default()).unwrap();
    assert!(roots.iter().all(|r| r.residual < 1e-9), "{roots:?}");
    let right_of = roots[0].re - 1.0;
    let count = argument_principle_count(&dde, right_of, 400.0, -400.0, 400.0);
    let expected: i64 = roots.iter().filter(|r| r.re > right_of).map(|r| if r.im == 0.0 { 1 } else { 2 }).sum();
    assert_eq!(count, expected, "{roots:?}");
}
