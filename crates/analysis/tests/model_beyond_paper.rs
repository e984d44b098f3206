//! The model and its analysis on parameters beyond the paper's (second beyond-paper probe),
//! each against an independent computation.

use reflex_analysis::stability_report;
use reflex_model::{Params, StanceModel};

/// The CE length at which the linear tendon of the limit se_sh -> 0 (force
/// F_max (1 - c1 - l) / se_xm, the limit of c7 (exp(c8 x) - 1) with c7 c8 = F_max / se_xm)
/// carries the isometric force u F_max Fl(l): bisection from the slack end.
fn linear_tendon_equilibrium(p: &Params) -> (f64, f64) {
    let l_slack = 1.0 - p.l_t / p.l_m0;
    let spring = |l: f64| p.f_max * (l_slack - l) / p.se_xm;
    let force_length = |l: f64| (-((l - p.l_ce0) / p.l_cesh).powi(2)).exp();
    let g = |l: f64| spring(l) - p.u * p.f_max * force_length(l);
    let (mut lo, mut hi) = (0.0, l_slack); // g(0) > 0 > g(l_slack)
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    (0.5 * (lo + hi), spring(0.5 * (lo + hi)))
}

#[test]
fn a_nearly_linear_tendon_has_the_linear_tendons_equilibrium_and_roots() {
    // Probe: `roots --set se_sh=1e-9` said "no upright equilibrium" and se_sh = 1e-8 gave a
    // root 2e-5 off its limit: the spring c7 (exp(x) - 1) cancelled, c7 ~ F_max / se_sh.
    let (l_linear, force_linear) = linear_tendon_equilibrium(&Params::default());
    let mut previous: Option<(f64, f64)> = None;
    for se_sh in [1e-6, 1e-9, 1e-12, 1e-200] {
        let p = Params { se_sh, ..Params::default() };
        let eq = StanceModel::new(p.clone()).equilibrium().unwrap_or_else(|e| panic!("se_sh = {se_sh:e}: {e}"));
        // The exponential's curvature moves the equilibrium by ~se_sh relative.
        assert!((eq.l_ce_normalised - l_linear).abs() < 1e-9 * l_linear + 2.0 * se_sh, "se_sh = {se_sh:e}: {eq:?} vs {l_linear}");
        assert!((eq.force - force_linear).abs() < 1e-8 * force_linear + 1e4 * se_sh, "se_sh = {se_sh:e}: {eq:?} vs {force_linear}");
        let report = stability_report(&p).unwrap_or_else(|e| panic!("se_sh = {se_sh:e}: {e}"));
        if let Some((re, im)) = previous {
            assert!((report.lambda_re - re).abs() < 1e-6 && (report.lambda_im - im).abs() < 1e-6, "se_sh = {se_sh:e}: {report:?} vs {re} {im}");
        }
        previous = Some((report.lambda_re, report.lambda_im));
    }
}

#[test]
fn no_root_is_reported_where_the_excitation_sits_on_its_clip() {
    // Probe: at u = 1 (kf = 0) the equilibrium excitation is exactly the upper clip, so a
    // reflex can lower it but not raise it. The roots reported, -1.0394 +- 5.9634j at
    // kp = 50, kv = 10 (and -0.2163 +- 9.7818j at kp = 300, kv = 30), were the active
    // side's: the FMU's own simulation at u = 1 decays at -0.78 1/s at 5.36 rad/s (and
    // -0.53 at 7.49 rad/s), measured from a 1e-5 rad start, while at u = 0.999 it decays at
    // the reported root to 1e-4. Now the analysis refuses with the reason there, and
    // keeps answering next to the clip.
    // Each message names its own clip and its own way off it (the one for u = a_min once
    // quoted the numbers of u = 1).
    for (u, kf, clip, way_off) in [(1.0, 0.0, "upper clip 1 ", "u = 0.999"), (1e-5, 0.0, "lower clip a_min = 1e-5 ", "u = 2e-5")] {
        let p = Params { u, kf, ..Params::default() };
        let error = stability_report(&p).expect_err("one-sided linearisation").to_string();
        assert!(error.contains(&format!("exactly on its {clip}")) && error.ends_with(way_off), "u = {u}: {error}");
        assert!(!error.contains("-0.78") && !error.contains("kp = 50"), "u = {u}: a canned example: {error}");
    }
    // Next to the clip the linearisation holds (for perturbations below the distance).
    let report = stability_report(&Params { u: 0.999, ..Params::default() }).unwrap();
    assert!((report.lambda_re + 1.0395).abs() < 1e-3, "{report:?}");
    assert!(stability_report(&Params { u: 2e-5, ..Params::default() }).is_ok());
}

#[test]
fn a_switch_steep_enough_to_amplify_rounding_gives_no_roots() {
    // Probe: the linearisation at rest does not depend on SC (Fv = 1 exactly, where the
    // smoothed switch is 1/2 and both force-velocity branches vanish), yet `roots --set
    // SC=1e12` gave -1.455998 (paper set: -1.455922), SC = 1e15 -1.495255 +- 4.462912j:
    // the solved equilibrium's Fv - 1 ~ 7e-16 of rounding, times SC, moved the switch.
    let paper = stability_report(&Params::default()).unwrap();
    for sc in [1e2, 1e5, 1e8, 1e9] {
        let report = stability_report(&Params { sc, ..Params::default() }).unwrap();
        assert!((report.lambda_re - paper.lambda_re).abs() < 1e-6 * paper.lambda_re.abs(), "SC = {sc:e}: {report:?}");
        assert!((report.lambda_im - paper.lambda_im).abs() < 1e-6 * paper.lambda_im, "SC = {sc:e}: {report:?}");
    }
    for sc in [1e10, 1e12, 1e15, 1e300] {
        let error = stability_report(&Params { sc, ..Params::default() }).expect_err("rounding-driven roots").to_string();
        assert!(error.contains("amplifies the rounding"), "SC = {sc:e}: {error}");
    }
}
