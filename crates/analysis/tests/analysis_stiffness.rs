//! Fold gain and static ankle stiffness: the linearisation against the hand-derived static
//! muscle equations of Sect. 2.3 and the paper's printed kp_min.

use reflex_analysis::{stability_report, ReflexLoop};
use reflex_model::Params;

#[test]
fn fold_gain_is_the_papers_and_matches_the_stiffness_formula() {
    let params = Params::default();
    let reflex_loop = ReflexLoop::new(&params).unwrap();
    let kp_min = reflex_loop.fold_kp().unwrap();
    // Sect. 3.1 / Fig. 5: kp_min = 11.7.
    assert!((kp_min - 11.7).abs() < 0.05, "kp_min = {kp_min}");
    // Closed form from K_mus = K_SE (K_CE + K_R)/(K_SE + K_CE) and 2 n r^2 K_mus = m g l.
    let s = reflex_loop.stiffness_breakdown(0.0);
    let fl_fmax_per_kp = reflex_loop.stiffness_breakdown(1.0).k_reflex;
    let k_mus_needed = params.mass * params.g * params.l_com / (2.0 * params.n_legs * params.r * params.r);
    let kp_closed = (k_mus_needed * (s.k_se + s.k_ce) / s.k_se - s.k_ce) / fl_fmax_per_kp;
    assert!((kp_min - kp_closed).abs() < 1e-9 * kp_closed, "{kp_min} vs closed form {kp_closed}");
    // Total stiffness vanishes on the fold line.
    let k_at_fold = reflex_loop.ankle_stiffness(kp_min, 3.0);
    assert!(k_at_fold.abs() < 1e-8 * s.k_gravity.abs(), "K_ankle(kp_min) = {k_at_fold}");
}

#[test]
fn ankle_stiffness_matches_the_breakdown_and_gravity() {
    for kf in [0.0, 2e-5, -2e-5] {
        let params = Params { kf, ..Params::default() };
        let reflex_loop = ReflexLoop::new(&params).unwrap();
        for (kp, kv) in [(0.0, 0.0), (11.7, 1.0), (50.0, 10.0), (300.0, 40.0)] {
            let from_jacobians = reflex_loop.ankle_stiffness(kp, kv);
            let by_hand = reflex_loop.stiffness_breakdown(kp).k_total;
            assert!(
                (from_jacobians - by_hand).abs() < 1e-8 * by_hand.abs().max(1.0),
                "kf={kf} kp={kp}: {from_jacobians} vs {by_hand}"
            );
            // kv does not change a static stiffness.
            assert!((reflex_loop.ankle_stiffness(kp, 0.0) - from_jacobians).abs() < 1e-9 * from_jacobians.abs().max(1.0));
        }
    }
    // Gravity enters as K_g = -m g l_com: switching g off adds exactly m g l_com.
    let with_g = ReflexLoop::new(&Params::default()).unwrap().ankle_stiffness(50.0, 10.0);
    let without_g = ReflexLoop::new(&Params { g: 0.0, ..Params::default() }).unwrap().ankle_stiffness(50.0, 10.0);
    let p = Params::default();
    assert!((without_g - with_g - p.mass * p.g * p.l_com).abs() < 1e-8 * with_g.abs());
}

#[test]
fn reflex_column_is_the_activation_gain() {
    // b = (r / tau_act) (e_sol - e_ta), tau_act = (tau_ac + tau_da)/2 at the equilibrium switch.
    let p = Params::default();
    let reflex_loop = ReflexLoop::new(&p).unwrap();
    let tau_act = 0.5 * (p.tau_ac + p.tau_da);
    let b = reflex_loop.reflex_input;
    let expected = p.r / tau_act;
    assert!((b[1] - expected).abs() < 1e-12 * expected && (b[0] + expected).abs() < 1e-12 * expected, "{b}");
    assert!(b.rows(2, 4).amax() == 0.0);
}

#[test]
fn stability_report_fields_are_consistent() {
    let params = Params { kp: 80.0, kv: 12.0, ..Params::default() };
    let report = stability_report(&params).unwrap();
    let reflex_loop = ReflexLoop::new(&params).unwrap();
    // Against the hand-derived static equations (Sect. 2.3), not the linearisation the
    // report uses: the stiffness at the report's gains, and zero stiffness at its fold gain.
    let by_hand = reflex_loop.stiffness_breakdown(80.0).k_total;
    assert!((report.k_ankle - by_hand).abs() < 1e-8 * by_hand.abs(), "{} vs {by_hand}", report.k_ankle);
    let kp_min = report.kp_min.expect("a fold gain");
    let at_fold = reflex_loop.stiffness_breakdown(kp_min).k_total;
    assert!(at_fold.abs() < 1e-8 * by_hand.abs(), "K({kp_min}) = {at_fold} by hand");
    assert!(report.lambda_im >= 0.0);
    // Below the fold the stiffness is negative and a real root is in the right half plane.
    let below = stability_report(&Params { kp: 5.0, ..Params::default() }).unwrap();
    assert!(below.k_ankle < 0.0 && below.lambda_re > 0.0 && below.lambda_im == 0.0, "{below:?}");
}

#[test]
fn saturated_reflexes_have_no_fold_gain_but_roots_and_stiffness() {
    // u = 0, kf = 0: the excitation is clipped at a_min, the reflexes cannot act: no fold
    // gain (the loop says why), but the passive pendulum still has its roots: a real pair
    // +-sqrt(-K_ankle / I) to the precision of the activation dynamics.
    let params = Params { u: 0.0, ..Params::default() };
    let error = ReflexLoop::new(&params).unwrap().fold_kp().unwrap_err();
    assert!(error.to_string().contains("no effect"), "{error}");
    let report = stability_report(&params).unwrap();
    assert_eq!(report.kp_min, None);
    assert!(report.k_ankle < 0.0, "{report:?}");
    let pendulum = (-report.k_ankle / params.inertia).sqrt();
    assert!((report.lambda_re - pendulum).abs() < 1e-3 && report.lambda_im == 0.0, "{report:?} vs {pendulum}");
}
