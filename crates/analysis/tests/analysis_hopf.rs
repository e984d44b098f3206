//! Fold and Hopf curves in the (kp, kv) plane against the paper's printed special points,
//! and against the full characteristic equation (no loop decomposition) solved directly.

use reflex_analysis::hopf::{classify, hopf_branch, SweepOptions};
use reflex_analysis::{LinearDde, ReflexLoop, Region, C64};
use reflex_model::Params;

fn branch(tau: f64) -> reflex_analysis::HopfBranch {
    hopf_branch(&Params { tau, ..Params::default() }, &SweepOptions::default()).unwrap()
}

#[test]
fn special_points_at_the_reference_delay_are_the_papers() {
    let b = branch(0.05);
    // Fig. 5: BT at [kp_min, kv_min] = [11.7, 5.5e-2].
    assert!((b.bogdanov_takens.kp - 11.7).abs() < 0.05, "{:?}", b.bogdanov_takens);
    assert!((b.bogdanov_takens.kv - 0.055).abs() < 0.0005, "{:?}", b.bogdanov_takens);
    // Sect. 3.1: turn of the Hopf branch at [165.6, 27.6].
    assert!((b.turning_point.kp - 165.6).abs() < 0.05, "{:?}", b.turning_point);
    assert!((b.turning_point.kv - 27.6).abs() < 0.05, "{:?}", b.turning_point);
    // Fig. 6: Im = 16.0 rad/s at the fold-Hopf point.
    let fh = b.fold_hopf.expect("fold-Hopf point");
    assert!((fh.omega - 16.0).abs() < 0.05, "{fh:?}");
}

#[test]
fn fold_hopf_frequencies_per_delay_are_the_papers() {
    // Sect. 3.2: limit-cycle frequencies up to 6.3, 2.5, 1.7, 1.2 Hz for tau = 0, 50, 100,
    // 150 ms, "in the neighbourhood of the FH". Printed to 0.1 Hz (2.5 for 2.55 rounds down).
    for (tau, hz) in [(0.0, 6.3), (0.05, 2.5), (0.1, 1.7), (0.15, 1.2)] {
        let fh = branch(tau).fold_hopf.expect("fold-Hopf point");
        let f = fh.omega / (2.0 * std::f64::consts::PI);
        assert!((f - hz).abs() < 0.06, "tau = {tau}: FH at {f} Hz, paper {hz}");
    }
    // Fig. 8: kv_min grows with the delay; Fig. 7: the branch shrinks.
    let branches: Vec<_> = [0.0, 0.05, 0.1, 0.15].iter().map(|&t| branch(t)).collect();
    for w in branches.windows(2) {
        assert!(w[1].bogdanov_takens.kv > w[0].bogdanov_takens.kv);
        assert!(w[1].turning_point.kp < w[0].turning_point.kp);
    }
    // No velocity feedback is needed without delay (Sect. 3.2).
    assert!(branches[0].bogdanov_takens.kv <= 0.0);
}

/// Solves det Delta(i w; kp, kv) = 0 for (kp, w) at fixed kv by Newton with a
/// finite-difference Jacobian on the full characteristic matrix of the model's Jacobians.
fn hopf_by_newton(reflex_loop: &ReflexLoop, kv: f64, mut kp: f64, mut omega: f64) -> (f64, f64) {
    let f = |kp: f64, omega: f64| -> C64 {
        let dde: LinearDde = reflex_loop.dde(kp, kv).unwrap();
        let lambda = C64::new(0.0, omega);
        // Normalise by the open-loop determinant's size to keep the scale near 1.
        dde.characteristic_function(lambda) / (1.0 + omega * omega).powi(3)
    };
    for _ in 0..50 {
        let value = f(kp, omega);
        let (hk, hw) = (1e-6 * (1.0 + kp.abs()), 1e-6 * (1.0 + omega));
        let dk = (f(kp + hk, omega) - value) / hk;
        let dw = (f(kp, omega + hw) - value) / hw;
        let det = dk.re * dw.im - dk.im * dw.re;
        let step_kp = (value.re * dw.im - value.im * dw.re) / det;
        let step_w = (dk.re * value.im - dk.im * value.re) / det;
        kp -= step_kp;
        omega -= step_w;
        if step_kp.abs() < 1e-11 * (1.0 + kp.abs()) && step_w.abs() < 1e-11 * (1.0 + omega) {
            break;
        }
    }
    (kp, omega)
}

#[test]
fn d_subdivision_points_solve_the_full_characteristic_equation() {
    let params = Params::default();
    let reflex_loop = ReflexLoop::new(&params).unwrap();
    let b = hopf_branch(&params, &SweepOptions::default()).unwrap();
    let mut checked = 0;
    for p in b.hopf.iter().filter(|p| p.omega > 0.5 && p.omega < 30.0).step_by(7) {
        // Independent solve from a perturbed start.
        let (kp, omega) = hopf_by_newton(&reflex_loop, p.kv, p.kp * 1.02, p.omega * 0.98);
        assert!((kp - p.kp).abs() < 1e-6 * (1.0 + p.kp.abs()), "kv={}: kp {kp} vs {}", p.kv, p.kp);
        assert!((omega - p.omega).abs() < 1e-6 * (1.0 + p.omega), "kv={}: w {omega} vs {}", p.kv, p.omega);
        // And i w is a root of the DDE at those gains (relative backward error).
        let residual = reflex_loop.dde(p.kp, p.kv).unwrap().residual(C64::new(0.0, p.omega));
        assert!(residual < 1e-12, "residual {residual} at {p:?}");
        checked += 1;
    }
    assert!(checked >= 5, "checked {checked} points");
}

#[test]
fn bogdanov_takens_is_a_double_zero() {
    let params = Params::default();
    let reflex_loop = ReflexLoop::new(&params).unwrap();
    let bt = branch(0.05).bogdanov_takens;
    let dde = reflex_loop.dde(bt.kp, bt.kv).unwrap();
    let h = 1e-3;
    let (fp, fm, f0) = (
        dde.characteristic_function(C64::from(h)),
        dde.characteristic_function(C64::from(-h)),
        dde.characteristic_function(C64::from(0.0)),
    );
    // f(0) = 0 and f'(0) = 0: the odd part is O(h^3), the even part O(h^2).
    assert!(f0.norm() < 1e-9 * fp.norm(), "f(0) = {f0}, f(h) = {fp}");
    assert!((fp - fm).norm() < 1e-2 * (fp + fm).norm(), "f(h) = {fp}, f(-h) = {fm}");
    // Off the BT point along the fold line, the zero is simple.
    let off = reflex_loop.dde(bt.kp, bt.kv + 1.0).unwrap();
    let (gp, gm) = (off.characteristic_function(C64::from(h)), off.characteristic_function(C64::from(-h)));
    assert!((gp - gm).norm() > 0.5 * (gp + gm).norm());
}

#[test]
fn regions_are_classified_as_in_fig4() {
    let reflex_loop = ReflexLoop::new(&Params::default()).unwrap();
    let b = branch(0.05);
    let tp = b.turning_point;
    assert_eq!(classify(&reflex_loop, 50.0, 10.0).unwrap(), Region::III);
    assert_eq!(classify(&reflex_loop, 5.0, 2.0).unwrap(), Region::II);
    assert_eq!(classify(&reflex_loop, 300.0, 10.0).unwrap(), Region::IV);
    assert_eq!(classify(&reflex_loop, 5.0, 80.0).unwrap(), Region::I);
    // Just inside and just outside the turning point.
    assert_eq!(classify(&reflex_loop, tp.kp - 0.5, tp.kv).unwrap(), Region::III);
    assert_eq!(classify(&reflex_loop, tp.kp + 0.5, tp.kv).unwrap(), Region::IV);
}

/// The shading of a gain chart comes from counting unstable roots cell by cell; the curves
/// from D-subdivision. Away from the curves (more than one coarse cell) the two must agree:
/// stable (III) exactly between the lower and upper Hopf branch right of the fold line, at
/// parameters beyond the paper's.
#[test]
fn chart_shading_agrees_with_the_fold_and_hopf_curves() {
    use reflex_analysis::figures::{gain_chart, GainChartRequest};
    let base = Params { u: 0.25, kf: 5e-5, tau: 0.08, ..Params::default() };
    let chart = gain_chart(&GainChartRequest::new(base)).unwrap();
    let branch = &chart.branches[0];
    let spec = &chart.spec;
    let cell = ((spec.x_range.1 - spec.x_range.0) / 40.0, (spec.y_range.1 - spec.y_range.0) / 28.0);
    // The Hopf curve from the BT point to the fold-Hopf point, as kv(kp) on its lower
    // (before the turning point) and upper part.
    let fh_omega = branch.fold_hopf.expect("fold-Hopf point").omega;
    let arc: Vec<_> = branch.hopf.iter().filter(|p| p.omega <= fh_omega).collect();
    let turn = arc.iter().position(|p| p.omega >= branch.turning_point.omega).unwrap();
    let kv_on = |part: &[&reflex_analysis::HopfPoint], kp: f64| -> Option<f64> {
        part.windows(2).find_map(|w| {
            let (a, b) = (w[0], w[1]);
            let inside = (a.kp - kp) * (b.kp - kp) <= 0.0 && a.kp != b.kp;
            inside.then(|| a.kv + (b.kv - a.kv) * (kp - a.kp) / (b.kp - a.kp))
        })
    };
    let (lower, upper) = (&arc[..=turn], &arc[turn..]);
    let mut checked = 0;
    for shade in &spec.shades {
        let (kp, kv) = (0.5 * (shade.x0 + shade.x1), 0.5 * (shade.y0 + shade.y1));
        let far_from_fold = (kp - branch.fold_kp).abs() > cell.0;
        let (Some(kv_low), Some(kv_high)) = (kv_on(lower, kp), kv_on(upper, kp)) else { continue };
        if !far_from_fold || (kv - kv_low).abs() < cell.1 || (kv - kv_high).abs() < cell.1 {
            continue;
        }
        let stable_by_curves = kp > branch.fold_kp && kv > kv_low && kv < kv_high;
        let stable_by_roots = shade.fill == 2;
        assert_eq!(stable_by_roots, stable_by_curves, "cell at kp = {kp}, kv = {kv} (Hopf kv {kv_low}..{kv_high})");
        checked += 1;
    }
    assert!(checked > 300, "only {checked} cells checked");
}

#[test]
fn regions_at_tiny_delays_are_those_of_the_undelayed_system() {
    // Probe: below tau ~ 1e-9 s the generator's eigenvalues (scaled by 2/tau) lost accuracy
    // and classify put 46 of 820 (tau, kp, kv) points in the wrong region (kp = 2000, kv = 0,
    // tau = 1e-11: II instead of IV; kp = 5, kv = 10, tau = 1e-10: III although a real root
    // is unstable). For tau (|A0| + |A1|) << 1 every right-half-plane root is a continuation
    // of an eigenvalue of A0 + A1 (|lambda| <= |A0| + |A1| there), so those decide, away from
    // the region boundaries.
    use reflex_analysis::roots::eigenvalues;
    let mut wrong = Vec::new();
    for i in 0..=20 {
        let tau = 10f64.powf(-12.0 + 4.0 * i as f64 / 20.0);
        for kv in [-10.0, -2.0, 0.0, 10.0, 50.0] {
            for kp in [5.0, 50.0, 300.0, 2000.0] {
                let reflex_loop = ReflexLoop::new(&Params { tau, kp, kv, ..Params::default() }).unwrap();
                let dde = reflex_loop.dde(kp, kv).unwrap();
                let undelayed = eigenvalues(&dde.a0 + &dde.a1).unwrap();
                // Only points clearly inside a region: no eigenvalue within 1e-3 of the axis.
                if undelayed.iter().any(|l| l.re.abs() < 1e-3) {
                    continue;
                }
                let real = undelayed.iter().any(|l| l.re > 0.0 && l.im == 0.0);
                let pair = undelayed.iter().any(|l| l.re > 0.0 && l.im != 0.0);
                let expected = match (real, pair) {
                    (true, true) => Region::I,
                    (true, false) => Region::II,
                    (false, false) => Region::III,
                    (false, true) => Region::IV,
                };
                let got = classify(&reflex_loop, kp, kv).unwrap();
                if got != expected {
                    wrong.push(format!("tau {tau:.1e} kp {kp} kv {kv}: {got:?} instead of {expected:?}"));
                }
            }
        }
    }
    assert!(wrong.is_empty(), "{} misclassified: {wrong:#?}", wrong.len());
}
