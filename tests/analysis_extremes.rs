//! Parameter sets far outside the physiological range: the analysis answers or refuses,
//! it never hangs (found by fuzzing the FMU: a delay of 1e-305 s, kp = -7e304 1/m).

use reflex_stance::analysis::stability_report;
use reflex_stance::model::Params;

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
