//! The stance model against the paper's printed numbers, its own defining equations and
//! finite differences.

use reflex_model::rhs::{A_SOL, A_TA, L_SOL, L_TA, OMEGA, THETA};
use reflex_model::{Inputs, Muscle, ParamError, Params, StanceModel, N_STATES};

fn model_with(edit: impl FnOnce(&mut Params)) -> StanceModel {
    let mut p = Params::default();
    edit(&mut p);
    StanceModel::new(p)
}

#[test]
fn reference_equilibrium_matches_the_paper() {
    let model = StanceModel::new(Params::default());
    let eq = model.equilibrium().unwrap();
    // Paper Sect. 3: a = 0.1 and l_ce / l_ce0 = 0.936; docs/model.md §4: 0.09362 l_m0, 840.4 N.
    assert_eq!(eq.activation, 0.1);
    assert!((eq.l_ce_normalised / 0.1 - 0.936).abs() < 5e-4, "{eq:?}");
    assert!((eq.l_ce_normalised - 0.09362).abs() < 5e-6, "{eq:?}");
    assert!((eq.l_ce - 0.02856).abs() < 5e-6, "{eq:?}");
    assert!((eq.force - 840.4).abs() < 0.05, "{eq:?}");
}

#[test]
fn equilibrium_is_a_rest_point_of_the_full_dde_for_many_parameter_sets() {
    let mut checked = 0;
    for u in [0.0, 0.02, 0.1, 0.23, 0.5, 0.9, 1.0] {
        for kf in [-2e-4, -1e-5, 0.0, 1e-5, 4e-5] {
            for (mass, r, l_t) in [(80.0, 0.04, 0.27), (55.0, 0.05, 0.25), (110.0, 0.035, 0.28)] {
                let model = model_with(|p| {
                    p.u = u;
                    p.kf = kf;
                    p.mass = mass;
                    p.r = r;
                    p.l_t = l_t;
                    p.kp = 80.0;
                    p.kv = 7.0;
                });
                let eq = model.equilibrium().unwrap_or_else(|e| panic!("u={u} kf={kf}: {e}"));
                let x = eq.state(0.0, 0.0);
                let dx = model.rhs(&x, &x, &Inputs::default());
                let scale = [1.0 / model.params.tau_ac, 1.0 / model.params.tau_ac, 1.0, 1.0, 1.0, 1.0];
                for i in 0..N_STATES {
                    assert!(dx[i].abs() < 1e-9 * scale[i], "u={u} kf={kf} mass={mass}: dx[{i}] = {}", dx[i]);
                }
                assert!(eq.activation >= model.params.a_min && eq.activation <= 1.0);
                checked += 1;
            }
        }
    }
    assert_eq!(checked, 105);
}

#[test]
fn equilibrium_depends_on_u_and_kf_only() {
    let base = StanceModel::new(Params::default()).equilibrium().unwrap();
    for (kp, kv, tau) in [(0.0, 0.0, 0.0), (1000.0, 10.0, 0.15), (-5.0, 40.0, 0.3)] {
        let eq = model_with(|p| {
            p.kp = kp;
            p.kv = kv;
            p.tau = tau;
        })
        .equilibrium()
        .unwrap();
        assert_eq!(eq, base);
    }
    let more_drive = model_with(|p| p.u = 0.2).equilibrium().unwrap();
    assert!(more_drive.l_ce_normalised < base.l_ce_normalised, "co-contraction shortens the CE (Sect. 2.3)");
    assert!(more_drive.force > base.force);
    let positive_force_feedback = model_with(|p| p.kf = 1e-5).equilibrium().unwrap();
    assert!(positive_force_feedback.activation > 0.1, "positive force feedback raises co-contraction");
}

fn jacobian_by_central_differences(
    model: &StanceModel,
    x: &[f64; N_STATES],
    xd: &[f64; N_STATES],
    delayed: bool,
) -> [[f64; N_STATES]; N_STATES] {
    let inputs = Inputs { m_p: 3.0, m_ext: 0.0, du_ta: 0.01, du_sol: -0.02 };
    let mut jac = [[0.0; N_STATES]; N_STATES];
    for j in 0..N_STATES {
        let h = 1e-6 * (1.0 + if delayed { xd[j] } else { x[j] }.abs());
        let (mut xp, mut xm, mut xdp, mut xdm) = (*x, *x, *xd, *xd);
        if delayed {
            xdp[j] += h;
            xdm[j] -= h;
        } else {
            xp[j] += h;
            xm[j] -= h;
        }
        let fp = model.rhs(&xp, &xdp, &inputs);
        let fm = model.rhs(&xm, &xdm, &inputs);
        for i in 0..N_STATES {
            jac[i][j] = (fp[i] - fm[i]) / (2.0 * h);
        }
    }
    jac
}

#[test]
fn exact_jacobians_agree_with_finite_differences() {
    // SC = 50 keeps the switches smooth on the finite-difference scale.
    let model = model_with(|p| {
        p.sc = 50.0;
        p.kf = 2e-5;
    });
    let eq = model.equilibrium().unwrap();
    let inputs = Inputs { m_p: 3.0, m_ext: 0.0, du_ta: 0.01, du_sol: -0.02 };
    let mut x = eq.state(0.02, -0.05);
    x[A_TA] = 0.13;
    x[A_SOL] = 0.08;
    x[L_TA] += 0.001;
    x[L_SOL] -= 0.0015;
    let mut xd = eq.state(-0.01, 0.03);
    xd[A_SOL] = 0.12;
    xd[L_TA] -= 0.0007;
    for (exact, delayed) in [
        (model.jacobian_current(&x, &xd, &inputs), false),
        (model.jacobian_delayed(&x, &xd, &inputs), true),
    ] {
        let fd = jacobian_by_central_differences(&model, &x, &xd, delayed);
        for i in 0..N_STATES {
            for j in 0..N_STATES {
                let tol = 1e-5 * (1.0 + exact[(i, j)].abs());
                assert!((exact[(i, j)] - fd[i][j]).abs() < tol, "delayed={delayed} J[{i},{j}] = {} vs fd {}", exact[(i, j)], fd[i][j]);
            }
        }
    }
}

#[test]
fn mirrored_state_gives_mirrored_derivative() {
    // The model is symmetric (both muscles parameterised as soleus): swapping the muscles and
    // negating the angle, velocity and perturbation mirrors the derivative.
    let model = model_with(|p| p.kf = 1e-5);
    let x = [0.12, 0.09, 0.091, 0.096, 0.03, -0.2];
    let xd = [0.11, 0.1, 0.093, 0.094, 0.01, 0.1];
    let mirror = |s: &[f64; N_STATES]| [s[A_SOL], s[A_TA], s[L_SOL], s[L_TA], -s[THETA], -s[OMEGA]];
    let f = model.rhs(&x, &xd, &Inputs { m_p: 2.0, m_ext: 0.0, du_ta: 0.01, du_sol: 0.03 });
    let g = model.rhs(&mirror(&x), &mirror(&xd), &Inputs { m_p: -2.0, m_ext: 0.0, du_ta: 0.03, du_sol: 0.01 });
    let fm = mirror(&f);
    for i in 0..N_STATES {
        assert!((fm[i] - g[i]).abs() < 1e-12 * (1.0 + f[i].abs()), "component {i}: {} vs {}", fm[i], g[i]);
    }
}

#[test]
fn switched_off_and_overstretched_muscles_stay_finite() {
    let model = StanceModel::new(Params::default());
    let a_min = model.params.a_min;
    for a in [a_min, 1e-3, 0.5, 1.0] {
        for l in [0.0, 1e-4, 0.03, 0.0936, 0.11, 0.2, 0.4] {
            for theta in [-0.5, 0.0, 0.5] {
                let x = [a, a, l, l, theta, 0.3];
                let dx = model.rhs(&x, &x, &Inputs::default());
                assert!(dx.iter().all(|v| v.is_finite()), "a={a} l={l} theta={theta}: {dx:?}");
                let f = model.se_force(Muscle::Soleus, &x);
                assert!(f >= 0.0 && f <= model.params.f_max * model.params.mv_ml * a.max(1e-12) + 1e-9);
                if l == 0.0 {
                    assert!(dx[L_TA] >= 0.0 && dx[L_SOL] >= 0.0, "no further shortening at l = 0");
                }
            }
        }
    }
}

#[test]
fn activation_rises_fast_and_falls_slowly() {
    // Appendix A: tau_ac = 11.33 ms when the excitation exceeds the activation, tau_da otherwise.
    let model = StanceModel::new(Params::default());
    let eq = model.equilibrium().unwrap();
    let x = eq.state(0.0, 0.0);
    let up = Inputs { du_ta: 0.05, ..Inputs::default() };
    let down = Inputs { du_ta: -0.05, ..Inputs::default() };
    let rate_up = model.rhs(&x, &x, &up)[A_TA];
    let rate_down = model.rhs(&x, &x, &down)[A_TA];
    assert!((rate_up - 0.05 / 0.01133).abs() < 1e-6 * rate_up.abs(), "{rate_up}");
    assert!((rate_down + 0.05 / 0.03158).abs() < 1e-6 * rate_down.abs(), "{rate_down}");
}

#[test]
fn gravity_and_perturbation_enter_the_pendulum() {
    let model = StanceModel::new(Params::default());
    let eq = model.equilibrium().unwrap();
    let x = eq.state(0.0, 0.0);
    let dx = model.rhs(&x, &x, &Inputs { m_p: 12.16, ..Inputs::default() });
    assert!((dx[OMEGA] - 12.16 / 121.6).abs() < 1e-12);
    // With the muscles frozen, a small tilt accelerates as m g l sin(theta) / I less the
    // passive series stiffness: the net moment of the muscles about the ankle.
    let tilted = eq.state(0.01, 0.0);
    let dx = model.rhs(&tilted, &tilted, &Inputs::default());
    let expected = (80.0 * 9.81 * 0.01f64.sin() + model.muscle_moment(&tilted)) / 121.6;
    assert!((dx[OMEGA] - expected).abs() < 1e-12);
    assert!(model.muscle_moment(&tilted) < 0.0, "a forward lean stretches the soleus SE, pulling back");
}

#[test]
fn bad_parameters_are_refused_with_the_name() {
    let cases: [(fn(&mut Params), &str); 6] = [
        (|p| p.u = 1.5, "u"),
        (|p| p.tau = -0.01, "tau"),
        (|p| p.kp = f64::NAN, "kp"),
        (|p| p.mass = f64::INFINITY, "mass"),
        (|p| p.l_t = 0.4, "l_t"),
        // Probe: e^800 overflows, every spring force became 0 * inf, and the message blamed
        // the equilibrium.
        (|p| p.se_sh = 800.0, "se_sh"),
    ];
    for (edit, name) in cases {
        let mut p = Params::default();
        edit(&mut p);
        match p.validate() {
            Err(ParamError::NotFinite { name: n, .. }) | Err(ParamError::OutOfRange { name: n, .. }) => assert_eq!(n, name),
            Ok(()) => panic!("{name} accepted"),
        }
    }
    assert!(Params::default().validate().is_ok());
}

#[test]
fn jacobian_stays_finite_when_a_switch_is_far_from_its_threshold() {
    // A state met in clonus at kp = 1000: the soleus nearly off with a slack tendon, so
    // SC (Fv - 1) = -1000 and tanh saturates far beyond where cosh overflows.
    let model = model_with(|p| p.kp = 1000.0);
    let x = [0.2584, 4.70e-4, 0.08597, 0.11485, 0.002177, 0.13818];
    let jac = model.jacobian_current(&x, &x, &Inputs::default());
    assert!(jac.iter().all(|v| v.is_finite()), "{jac}");
    let jac = model.jacobian_delayed(&x, &x, &Inputs::default());
    assert!(jac.iter().all(|v| v.is_finite()), "{jac}");
}

#[test]
fn the_external_moment_acts_like_the_perturbation_moment() {
    // Eq. 1 has one external moment; M_ext (coupled models) and M_p (pushes) are its two
    // inputs and add up.
    let model = StanceModel::new(Params::default());
    let x = model.equilibrium().unwrap().state(0.02, -0.1);
    let push = model.rhs(&x, &x, &Inputs { m_p: 3.0, ..Inputs::default() });
    let coupled = model.rhs(&x, &x, &Inputs { m_ext: 3.0, ..Inputs::default() });
    let both = model.rhs(&x, &x, &Inputs { m_p: 1.0, m_ext: 2.0, ..Inputs::default() });
    assert_eq!(push, coupled);
    assert_eq!(push, both);
    let rest = model.rhs(&x, &x, &Inputs::default());
    let c11 = Params::default().constants().c11;
    assert!(((push[5] - rest[5]) - 3.0 * c11).abs() < 1e-12 * (3.0 * c11).abs().max(1.0));
}

#[test]
fn a_fall_threshold_beyond_the_horizontal_is_refused() {
    // Probe: theta_fall = 100 rad was accepted, and a body without reflexes swung through
    // the floor to 6 rad (343 deg) and back, the muscles still pulling. At pi/2 the body
    // lies on the ground: the model ends there.
    for theta_fall in [1.6, 3.5, 100.0] {
        let p = Params { theta_fall, ..Params::default() };
        match p.validate() {
            Err(ParamError::OutOfRange { name, .. }) => assert_eq!(name, "theta_fall"),
            other => panic!("theta_fall = {theta_fall}: {other:?}"),
        }
    }
    assert!(Params { theta_fall: std::f64::consts::FRAC_PI_2, ..Params::default() }.validate().is_ok());
}
