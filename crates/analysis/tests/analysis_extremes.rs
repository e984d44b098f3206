//! Parameter sets far outside the physiological range: the analysis answers or refuses,
//! it never hangs (found by fuzzing the FMU: a delay of 1e-305 s, kp = -7e304 1/m).

use reflex_analysis::stability_report;
use reflex_model::Params;

fn with(tau: f64, kp: f64) -> Params {
    Params { tau, kp, ..Params::default() }
}

#[test]
fn vanishing_delay_gives_the_limit_of_small_delays() {
    // At tau = 1e-12 s the generator is still well scaled; at 1e-305 s the roots come from
    // the tau = 0 eigenvalues refined on the true characteristic equation. Both must agree
    // with each other and with tau = 0 to the size of the delay's effect.
    let small = stability_report(&with(1e-12, 50.0)).unwrap();
    let tiny = stability_report(&with(1.8e-305, 50.0)).unwrap();
    let zero = stability_report(&with(0.0, 50.0)).unwrap();
    for r in [&tiny, &zero] {
        assert!((r.lambda_re - small.lambda_re).abs() < 1e-9, "{r:?} vs {small:?}");
        assert!((r.lambda_im - small.lambda_im).abs() < 1e-9, "{r:?} vs {small:?}");
    }
    assert_eq!(tiny.kp_min, small.kp_min);
}

#[test]
fn absurd_gains_are_refused_with_a_reason() {
    for kp in [-7e304, 1e300] {
        let err = stability_report(&with(0.05, kp)).unwrap_err().to_string();
        assert!(!err.is_empty(), "kp = {kp}");
    }
}

#[test]
fn tiny_delays_keep_the_unstable_pair_of_the_undelayed_system() {
    // Probe: at kv = -10 s/m the undelayed system has the unstable pair 1.8419 +- 3.0344j
    // (eigenvalues of A0 + A1). A delay of 1e-10..3e-10 s moves it by ~1e-9; the
    // generator's eigenvalues, scaled by 2/tau, lost the pair and the report said
    // lambda_re = -33.4 (stable): a wrong verdict.
    for kv in [-10.0, 10.0] {
        let zero = stability_report(&Params { tau: 0.0, kv, ..Params::default() }).unwrap();
        for tau in [1e-11, 3e-11, 1e-10, 3e-10, 1e-9] {
            let r = stability_report(&Params { tau, kv, ..Params::default() }).unwrap();
            assert!(
                (r.lambda_re - zero.lambda_re).abs() < 1e-6 && (r.lambda_im - zero.lambda_im).abs() < 1e-6,
                "kv = {kv}, tau = {tau}: {r:?}, undelayed {zero:?}"
            );
        }
    }
}

#[test]
fn short_delays_give_the_resolvable_roots_instead_of_failing() {
    // Probe: `roots --tau 1e-3` (count 6) failed: the stance model has five roots (one pair
    // per conjugate pair) near the undelayed eigenvalues and the delay's own roots lie near
    // Re ~ ln(tau)/tau, out of reach of the discretisation. The resolvable roots are an
    // answer; each must be a converged root, and the rightmost the undelayed one moved by
    // the delay.
    use reflex_analysis::{rightmost_roots, ReflexLoop, RootOptions};
    for tau in [1e-3, 1e-4, 1e-6] {
        let params = Params { tau, ..Params::default() };
        let dde = ReflexLoop::new(&params).unwrap().dde_at_params().unwrap();
        let roots = rightmost_roots(&dde, 6, &RootOptions { nodes: 24 }).unwrap_or_else(|e| panic!("tau = {tau}: {e}"));
        assert!(roots.len() >= 5, "tau = {tau}: {roots:?}");
        assert!(roots.iter().all(|r| r.residual <= 1e-9), "tau = {tau}: {roots:?}");
        let zero = stability_report(&Params { tau: 0.0, ..Params::default() }).unwrap();
        assert!((roots[0].re - zero.lambda_re).abs() < 0.05 && (roots[0].im - zero.lambda_im).abs() < 0.05, "{roots:?}");
    }
}
