//! The switching surfaces declared beside the right-hand side (`StanceModel::switching_surfaces`)
//! are where the right-hand side is not smooth, and nowhere else: every declared kink is a
//! jump of the exact derivative, and away from them central differences match the exact
//! (dual-number) derivative along random paths through the state space.

use reflex_model::rhs::{A_SOL, A_TA, L_SOL, L_TA, OMEGA, THETA};
use reflex_model::{Inputs, Muscle, Params, StanceModel, N_STATES};

type State = [f64; N_STATES];

/// A model whose tanh switches are gentle (SC = 1), so that only the guards are kinks at
/// the step sizes of the finite differences; kf != 0 puts the delayed force in the excitation.
fn model(kf: f64) -> StanceModel {
    StanceModel::new(Params { sc: 1.0, kf, ..Params::default() })
}

fn along(a: &State, b: &State, s: f64) -> State {
    std::array::from_fn(|i| a[i] + s * (b[i] - a[i]))
}

/// d/ds rhs(x(s), xd(s)) exactly (num-dual Jacobians).
fn exact_slope(m: &StanceModel, x: (&State, &State), xd: (&State, &State), s: f64) -> State {
    let (px, pxd) = (along(x.0, x.1, s), along(xd.0, xd.1, s));
    let jc = m.jacobian_current(&px, &pxd, &Inputs::default());
    let jd = m.jacobian_delayed(&px, &pxd, &Inputs::default());
    std::array::from_fn(|i| (0..N_STATES).map(|j| jc[(i, j)] * (x.1[j] - x.0[j]) + jd[(i, j)] * (xd.1[j] - xd.0[j])).sum())
}

fn kinks(m: &StanceModel, x: &State, xd: &State) -> Vec<f64> {
    [Muscle::TibialisAnterior, Muscle::Soleus]
        .iter()
        .flat_map(|&muscle| m.switching_surfaces(muscle, x, xd, &Inputs::default()).kinks())
        .collect()
}

/// A small deterministic generator (no dependency for one test).
struct Lcg(u64);
impl Lcg {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
    fn state(&mut self) -> State {
        let mut x = [0.0; N_STATES];
        for ia in [A_TA, A_SOL] {
            x[ia] = self.uniform(1e-4, 1.0);
        }
        for il in [L_TA, L_SOL] {
            x[il] = self.uniform(-0.01, 0.16);
        }
        x[THETA] = self.uniform(-0.4, 0.4);
        x[OMEGA] = self.uniform(-2.0, 2.0);
        x
    }
}

#[test]
fn away_from_the_declared_surfaces_the_right_hand_side_is_smooth() {
    let mut rng = Lcg(7);
    let (mut checked, mut skipped) = (0, 0);
    for kf in [0.0, 2e-4] {
        let m = model(kf);
        for _ in 0..60 {
            let (x0, x1, xd0, xd1) = (rng.state(), rng.state(), rng.state(), rng.state());
            let h = 1e-6;
            for k in 1..400 {
                let s = k as f64 / 400.0;
                let at = |s: f64| (along(&x0, &x1, s), along(&xd0, &xd1, s));
                let (xl, xdl) = at(s - h);
                let (xr, xdr) = at(s + h);
                let crossing = kinks(&m, &xl, &xdl).iter().zip(kinks(&m, &xr, &xdr)).any(|(a, b)| a.signum() != b.signum());
                if crossing {
                    skipped += 1;
                    continue;
                }
                let (fl, fr) = (m.rhs(&xl, &xdl, &Inputs::default()), m.rhs(&xr, &xdr, &Inputs::default()));
                let slope = exact_slope(&m, (&x0, &x1), (&xd0, &xd1), s);
                for i in 0..N_STATES {
                    let central = (fr[i] - fl[i]) / (2.0 * h);
                    let scale = slope[i].abs() + 1e-6 * (fl[i].abs() + fr[i].abs()) / h + 1e-9;
                    assert!(
                        (central - slope[i]).abs() <= 1e-4 * scale,
                        "kf {kf}: a kink of rhs[{i}] at s = {s} that no declared surface explains: central {central}, exact {}",
                        slope[i]
                    );
                }
                checked += 1;
            }
        }
    }
    assert!(checked > 40_000 && skipped > 0, "checked {checked}, skipped {skipped}");
}

/// Crosses surface `index` of `muscle` along the segment, and returns whether the exact
/// derivative of the right-hand side jumps there.
fn jumps_at_crossing(m: &StanceModel, muscle: Muscle, index: usize, x: (&State, &State), xd: (&State, &State)) -> bool {
    let surface = |s: f64| m.switching_surfaces(muscle, &along(x.0, x.1, s), &along(xd.0, xd.1, s), &Inputs::default()).kinks()[index];
    let (mut lo, mut hi) = (0.0, 1.0);
    assert!(surface(lo).signum() != surface(hi).signum(), "the path must cross surface {index}");
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if surface(mid).signum() == surface(lo).signum() { lo = mid } else { hi = mid }
    }
    let delta = 1e-9;
    let (left, right) = (exact_slope(m, x, xd, lo - delta), exact_slope(m, x, xd, hi + delta));
    (0..N_STATES).any(|i| (left[i] - right[i]).abs() > 1e-3 * (left[i].abs() + right[i].abs()).max(1e-9))
}

#[test]
fn each_declared_kink_is_a_jump_of_the_derivative() {
    let m = model(0.0);
    let eq = StanceModel::new(Params { sc: 1.0, ..Params::default() }).equilibrium().expect("equilibrium").state(0.0, 0.0);
    let with = |edits: &[(usize, f64)]| {
        let mut x = eq;
        for &(i, v) in edits {
            x[i] = v;
        }
        x
    };
    let sol = Muscle::Soleus;
    // 0, 1: the excitation clips, crossed by the delayed angle (soleus: e = u + kp r theta_d + ...).
    let low = (with(&[(THETA, -0.1)]), with(&[(THETA, 0.0)]));
    assert!(jumps_at_crossing(&m, sol, 0, (&eq, &eq), (&low.0, &low.1)), "excitation floor");
    let high = (with(&[(THETA, 0.0)]), with(&[(THETA, 0.6)]));
    assert!(jumps_at_crossing(&m, sol, 1, (&eq, &eq), (&high.0, &high.1)), "excitation one");
    // 2: the active-force cap c10 a Fl, crossed as the activation falls at the equilibrium
    // length (there F_se = F_max a Fl, 1/mv_ml of the cap).
    let cap = (with(&[(A_SOL, 0.1)]), with(&[(A_SOL, 0.05)]));
    assert!(jumps_at_crossing(&m, sol, 2, (&cap.0, &cap.1), (&eq, &eq)), "active-force cap");
    // 3: the slack tendon, crossed by a long CE.
    let slack = (with(&[(L_SOL, 0.10)]), with(&[(L_SOL, 0.13)]));
    assert!(jumps_at_crossing(&m, sol, 3, (&slack.0, &slack.1), (&eq, &eq)), "slack tendon");
    // 4: the floor of a Fl, crossed by the activation of a muscle with a slack tendon
    // removed: the CE velocity depends on a Fl through Fv and vmax.
    let floor = (with(&[(A_SOL, 1e-12)]), with(&[(A_SOL, 1e-10)]));
    assert!(jumps_at_crossing(&m, sol, 4, (&floor.0, &floor.1), (&eq, &eq)), "a Fl floor");
    // 5: l = 0 while the CE shortens: a slack soleus tendon (the body leaning far back) lets
    // the active CE contract at its maximum velocity.
    let zero = (with(&[(L_SOL, 0.002), (THETA, -0.9)]), with(&[(L_SOL, -0.002), (THETA, -0.9)]));
    assert!(jumps_at_crossing(&m, sol, 5, (&zero.0, &zero.1), (&eq, &eq)), "l = 0");
}

#[test]
fn the_tanh_switches_sit_at_their_centres_where_declared() {
    // At activation_switch = 0 the blended time constant is the mean (tau_ac + tau_da) / 2,
    // and at force_velocity_switch = 0 the CE does not move (both hyperbolas vanish at Fv = 1).
    let m = StanceModel::new(Params::default());
    let p = &m.params;
    let eq = m.equilibrium().expect("equilibrium").state(0.0, 0.0);
    let sw = m.switching_surfaces(Muscle::Soleus, &eq, &eq, &Inputs::default());
    assert!(sw.activation_switch.abs() < 1e-12 && sw.force_velocity_switch.abs() < 1e-9, "{sw:?}");
    let mut x = eq;
    // e - a and the rate come from the same subtraction: their ratio is the time constant.
    x[A_SOL] -= 1e-12;
    let rate = m.rhs(&x, &eq, &Inputs::default())[A_SOL];
    let e_minus_a = m.switching_surfaces(Muscle::Soleus, &x, &eq, &Inputs::default()).activation_switch;
    let tau_act = e_minus_a / rate;
    assert!((tau_act - 0.5 * (p.tau_ac + p.tau_da)).abs() < 1e-10, "{tau_act}");
    assert!(m.rhs(&eq, &eq, &Inputs::default())[L_SOL].abs() < 1e-9);
}
