//! The right-hand side of the stance DDE, x'(t) = f(x(t), x(t - tau), inputs, params).
//!
//! # Equations (Appendix A, read as docs/model.md says)
//!
//! State `x = [a_ta, a_sol, l_ta, l_sol, theta, omega]` (the paper's order), CE lengths
//! normalised on `l_m0`. For each muscle `m` with stretch sign `s_ta = -1`, `s_sol = +1`
//! (`dl_mus = s r theta`, `v_mus = s r omega`):
//!
//! ```text
//! Fl   = exp(-(c2 l - c3)^2)                                      force-length
//! F_se = max(0, min(c10 a Fl, c7 (exp(c8 (1 - c1 - l) + s c9 theta) - 1)))   SE spring (docs/model.md §3, §7)
//! Fv   = F_se / (c5 a Fl)                                         force-velocity value
//! vmax = c14 (1 - c15 (1 - a Fl))
//! v_con = c4 vmax (Fv - 1)/(Fv + c4),  v_len = -c6 vmax (Fv - 1)/(Fv - c17)
//! l'   = (1 - w(Fv - 1)) v_con + w(Fv - 1) v_len                  (docs/model.md §6)
//! e    = clamp(u + du + s (kp r theta_d + kv r omega_d) + kf F_se,d, a_min, 1)   excitation
//! a'   = (e - a) / (w(e - a) tau_ac + (1 - w(e - a)) tau_da)      (docs/model.md §6)
//! theta' = omega
//! omega' = c11 (M_p + M_ext) + n_legs c12 (F_se,ta - F_se,sol) + c13 sin theta   (docs/model.md §2)
//! ```
//! with `w(x) = (1 + tanh(SC x))/2` (Appendix B) and `_d` marking values at `t - tau`.
//!
//! # Singularities and guards
//! * `a Fl -> 0` (a muscle switched off, or a CE far from its optimum length): `Fv` divides
//!   by it. The product is floored at `a_min * FL_FLOOR` and the active-force cap
//!   `c10 a Fl` uses the same floored value, so `0 <= Fv <= mv_ml < c17` always holds and
//!   `v_len`'s pole at `Fv = c17` is never reached.
//! * `l = 0`: no further CE shortening (docs/model.md §7): `l' = max(l', 0)` there.
//! * The excitation is clipped to `[a_min, 1]`, so `a` stays in that interval.

use super::params::{Constants, Params};
use num_dual::DualNum;

/// The number types the equations are written for: `f64`, and dual numbers for exact
/// Jacobians (num-dual).
pub trait Scalar: DualNum<Primitive = f64> + Copy + 'static {}
impl<T: DualNum<Primitive = f64> + Copy + 'static> Scalar for T {}

/// `fast(x)` for `f64`, `dual(x)` for dual numbers: the inlined functions of
/// [`super::elementary`] where the right-hand side is evaluated in `f64` (its eight
/// exponentials through libm were a large share of a simulation's instructions: BENCHMARKS.md,
/// 'Figures behind code comments'), the dual numbers'
/// own where derivatives are carried. The type test is resolved at compile time.
#[inline(always)]
fn elementary<T: Scalar>(x: T, fast: fn(f64) -> f64, dual: fn(&T) -> T) -> T {
    if std::any::TypeId::of::<T>() == std::any::TypeId::of::<f64>() {
        T::from(fast(x.re()))
    } else {
        dual(&x)
    }
}

/// `e^x` (within 1 ulp of libm in `f64`).
#[inline(always)]
fn exp<T: Scalar>(x: T) -> T {
    elementary(x, super::elementary::exp, T::exp)
}

/// `e^x` for `x` within +-708 (the clipped switches): no range test in `f64`.
#[inline(always)]
fn exp_in_range<T: Scalar>(x: T) -> T {
    elementary(x, super::elementary::exp_in_range, T::exp)
}

/// `e^x - 1` without cancellation near 0.
#[inline(always)]
fn exp_m1<T: Scalar>(x: T) -> T {
    elementary(x, super::elementary::exp_m1, T::exp_m1)
}

/// `sin x`.
#[inline(always)]
fn sin<T: Scalar>(x: T) -> T {
    elementary(x, super::elementary::sin, T::sin)
}

pub const N_STATES: usize = 6;
pub const A_TA: usize = 0;
pub const A_SOL: usize = 1;
pub const L_TA: usize = 2;
pub const L_SOL: usize = 3;
pub const THETA: usize = 4;
pub const OMEGA: usize = 5;

/// Smallest value of `Fl` used in the floor of `a Fl` (relative to `a_min`).
const FL_FLOOR: f64 = 1e-6;

/// Exogenous inputs at one time (their course in time: [`super::input_signal::InputSignal`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Inputs {
    /// Perturbation moment about the ankle, [N.m] (Eq. 1). Positive tilts forward.
    pub m_p: f64,
    /// External moment about the ankle from a coupled model (an exoskeleton, a platform
    /// controller), [N.m], added to `m_p` in Eq. 1. Positive tilts forward. A separate
    /// input so that it can be continuous (interpolated with input derivatives) while
    /// `m_p` stays a held, discrete input (see the variable table of reflex-sim).
    #[serde(default)]
    pub m_ext: f64,
    /// Neural input fluctuation added to u of the tibialis anterior, [-].
    pub du_ta: f64,
    /// Neural input fluctuation added to u of the soleus, [-].
    pub du_sol: f64,
}

/// Which muscle; its sign is that of its stretch for a positive (forward) angle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Muscle {
    TibialisAnterior,
    Soleus,
}

impl Muscle {
    pub fn stretch_sign(self) -> f64 {
        match self {
            Muscle::TibialisAnterior => -1.0,
            Muscle::Soleus => 1.0,
        }
    }
    fn indices(self) -> (usize, usize) {
        match self {
            Muscle::TibialisAnterior => (A_TA, L_TA),
            Muscle::Soleus => (A_SOL, L_SOL),
        }
    }
}

/// The switching surfaces of one muscle's equations ([`StanceModel::switching_surfaces`]),
/// each zero where its branch changes. The first six are kinks (the right-hand side is
/// continuous, its derivative jumps); the last two are the centres of the steep `tanh`
/// switches (smooth, with slope `SC`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MuscleSwitches {
    /// Excitation before its clip, minus `a_min` (lower clip of `e`), [-].
    pub excitation_minus_floor: f64,
    /// Excitation before its clip, minus 1 (upper clip of `e`), [-].
    pub excitation_minus_one: f64,
    /// SE spring force minus the active-force cap `c10 a Fl` (`F_se = min(cap, spring)`), \[N\].
    pub spring_minus_cap: f64,
    /// SE spring force: negative where the tendon is slack (`F_se = max(0, ..)`), \[N\].
    pub spring: f64,
    /// `a Fl` minus its floor `a_min FL_FLOOR`, [-].
    pub active_fraction_minus_floor: f64,
    /// Normalised CE length: no further shortening at 0, [-].
    pub ce_length: f64,
    /// `Fv - 1`: the argument of the force-velocity switch `w(Fv - 1)`, [-].
    pub force_velocity_switch: f64,
    /// `e - a`: the argument of the activation switch `w(e - a)`, [-].
    pub activation_switch: f64,
}

impl MuscleSwitches {
    /// The kinks, in the order of the fields.
    pub fn kinks(&self) -> [f64; 6] {
        [
            self.excitation_minus_floor,
            self.excitation_minus_one,
            self.spring_minus_cap,
            self.spring,
            self.active_fraction_minus_floor,
            self.ce_length,
        ]
    }
}

/// The model: parameters plus their derived constants, evaluated many times.
#[derive(Clone, Debug)]
pub struct StanceModel {
    pub params: Params,
    pub c: Constants,
}

/// Beyond this |SC x| the smoothed step equals 0 or 1 to within 1e-34.
const SMOOTH_STEP_SATURATION: f64 = 40.0;

/// Smoothed Heaviside step `w(x) = (1 + tanh(SC x)) / 2` (Appendix B), the paper's form as
/// the right-hand side uses it: the logistic `1 / (1 + E)` of [`smooth_step_odds`] (the tests
/// compare the blends written with `E` against it).
#[cfg(test)]
fn smooth_step<T: Scalar>(x: T, sc: f64) -> T {
    (smooth_step_odds(x, sc) + 1.0).recip()
}

/// `E = exp(-2 SC x)`, the odds against the smoothed step `w(x) = (1 + tanh(SC x)) / 2`
/// (Appendix B): `w = 1 / (1 + E)` (equal to the tanh form to rounding, a few ulps, with one
/// `exp` instead of libm's `tanh`, which goes through `expm1`; the four switches' share of a
/// simulation's time: BENCHMARKS.md, 'Figures behind code comments') and `1 - w = E / (1 + E)`,
/// so that a weighted mean `w p + (1 - w) q` is `(p + E q) / (1 + E)`, one division.
///
/// The argument is clipped at +-40 first: past it the slope of `w` is below 1e-34, and the
/// clip keeps `exp` (and dual-number derivatives, which once went through cosh and
/// overflowed for |SC x| > 710) finite.
fn smooth_step_odds<T: Scalar>(x: T, sc: f64) -> T {
    // Clipped, the value is a constant (no derivative): skip the exp. The constants are
    // exp(-+80) (checked bit for bit by a test).
    let z = x * sc;
    if z.re() >= SMOOTH_STEP_SATURATION {
        return T::from(ODDS_AT_HIGH_CLIP);
    }
    if z.re() <= -SMOOTH_STEP_SATURATION {
        return T::from(ODDS_AT_LOW_CLIP);
    }
    exp_in_range(z * -2.0)
}

/// `exp(-80)` and `exp(80)`: the odds at `SC x = +40` and `-40`.
const ODDS_AT_HIGH_CLIP: f64 = 1.804_851_387_845_415_3e-35;
const ODDS_AT_LOW_CLIP: f64 = 5.540_622_384_393_51e34;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ce_velocity_is_the_blend_of_the_two_hyperbolas() {
        // The paper's form, (1 - w) v_con + w v_len, against the one-denominator form of
        // `ce_velocity`, across both branches, the switch and its clips, and the guards.
        let model = StanceModel::new(Params::default());
        let c = &model.c;
        for afl in [1e-11, 1e-3, 0.05, 0.4, 1.0] {
            for fv in [0.0, 0.3, 0.9, 0.96, 0.999, 1.0, 1.0004, 1.03, 1.05, 1.2, 1.5, c.c17 - 0.3] {
                let f_se = fv * afl * c.c5;
                let fv_used = f_se / (afl * c.c5);
                let vmax = ((1.0 - afl) * (-c.c15) + 1.0) * c.c14;
                let v_con = vmax * c.c4 * (fv_used - 1.0) / (fv_used + c.c4);
                let v_len = -vmax * c.c6 * (fv_used - 1.0) / (fv_used - c.c17);
                let w = smooth_step(fv_used - 1.0, model.params.sc);
                let paper = (1.0 - w) * v_con + w * v_len;
                let v = model.ce_velocity(0.5, afl, f_se);
                assert!((v - paper).abs() <= 1e-14 * (1.0 + paper.abs()), "afl {afl}, Fv {fv}: {v} vs {paper}");
                // At l = 0 the CE does not shorten further (docs/model.md §7).
                assert_eq!(model.ce_velocity(0.0, afl, f_se), v.max(0.0));
            }
        }
    }

    #[test]
    fn activation_rate_is_the_paper_form() {
        // (e - a) / (w tau_ac + (1 - w) tau_da) against the odds form, through the switch
        // and past both clips.
        let model = StanceModel::new(Params::default());
        let p = &model.params;
        for a in [1e-5, 0.02, 0.5, 1.0] {
            for d in [-0.9, -0.05, -0.04, -0.01, -1e-4, 0.0, 3e-5, 0.002, 0.039, 0.041, 0.5] {
                let e = a + d;
                let w = smooth_step(e - a, p.sc);
                let paper = (e - a) / (w * p.tau_ac + (1.0 - w) * p.tau_da);
                let rate = model.activation_rate(e, a);
                assert!((rate - paper).abs() <= 1e-14 * (1e-3 + paper.abs()), "a {a}, e - a {d}: {rate} vs {paper}");
            }
        }
    }

    #[test]
    fn saturated_smooth_step_constants_are_the_logistic_at_the_clip() {
        let exp = crate::elementary::exp;
        assert_eq!(ODDS_AT_HIGH_CLIP.to_bits(), exp(-2.0 * SMOOTH_STEP_SATURATION).to_bits());
        assert_eq!(ODDS_AT_LOW_CLIP.to_bits(), exp(2.0 * SMOOTH_STEP_SATURATION).to_bits());
        // Clipped, the step is exactly 1 above and the logistic at the clip below.
        assert_eq!(smooth_step(1.0_f64, 1e3), 1.0);
        assert_eq!(smooth_step(-1.0_f64, 1e3).to_bits(), (1.0 / (1.0 + exp(80.0))).to_bits());
        // And the logistic is (1 + tanh)/2, the paper's form.
        for z in [-39.0, -3.0, -0.1, 0.0, 0.2, 5.0, 39.0] {
            let paper = 0.5 * (1.0 + f64::tanh(z));
            // (1 + tanh) cancels for z << 0: compare relatively, to 1e-12.
            assert!((smooth_step(z, 1.0) - paper).abs() <= 1e-12 * paper.max(1e-16), "{z}");
        }
    }
}

fn max_re<T: Scalar>(a: T, b: T) -> T {
    if a.re() >= b.re() { a } else { b }
}

fn min_re<T: Scalar>(a: T, b: T) -> T {
    if a.re() <= b.re() { a } else { b }
}

impl StanceModel {
    pub fn new(params: Params) -> Self {
        let c = params.constants();
        StanceModel { params, c }
    }

    /// CE force-length value `Fl` for the normalised CE length `l`, [-].
    pub fn force_length<T: Scalar>(&self, l: T) -> T {
        let z = l * self.c.c2 - self.c.c3;
        exp(-(z * z))
    }

    /// `a Fl`, floored so that a switched-off muscle keeps a finite CE equation.
    fn active_fraction<T: Scalar>(&self, a: T, l: T) -> T {
        let afl = a * self.force_length(l);
        max_re(afl, T::from(self.active_fraction_floor()))
    }

    /// The floor of `a Fl`, [-].
    fn active_fraction_floor(&self) -> f64 {
        self.params.a_min * FL_FLOOR
    }

    /// Passive SE spring force for normalised CE length `l` and ankle angle `theta`, \[N\].
    /// Negative when the tendon is slack (the caller clips).
    pub fn se_spring<T: Scalar>(&self, muscle: Muscle, l: T, theta: T) -> T {
        let c = &self.c;
        let stretch = (-l + (1.0 - c.c1)) * c.c8 + theta * (muscle.stretch_sign() * c.c9);
        // exp(x) - 1 cancels for small x: with a nearly linear tendon (se_sh -> 0, so c7 ~
        // F_max / se_sh is huge while x stays small) the force lost F_max eps / se_sh N,
        // and at se_sh = 1e-9 the equilibrium was not found. (libm's exp_m1 was a visible
        // cost, the inlined one costs what exp does: BENCHMARKS.md, 'Figures behind code
        // comments'.)
        exp_m1(stretch) * c.c7
    }

    /// Series-elastic (= muscle) force of one muscle of one leg, \[N\].
    pub fn se_force<T: Scalar>(&self, muscle: Muscle, x: &[T; N_STATES]) -> T {
        let (ia, il) = muscle.indices();
        self.se_force_with(muscle, x, self.active_fraction(x[ia], x[il]))
    }

    /// [`Self::se_force`] given the floored `a Fl` of that muscle (computed once per muscle
    /// and right-hand side: it is also the CE velocity's, and its `exp` is a large part of
    /// the cost of an evaluation).
    fn se_force_with<T: Scalar>(&self, muscle: Muscle, x: &[T; N_STATES], afl: T) -> T {
        let (_, il) = muscle.indices();
        let spring = self.se_spring(muscle, x[il], x[THETA]);
        max_re(min_re(afl * self.c.c10, spring), T::from(0.0))
    }

    /// CE shortening/lengthening velocity, [l_m0/s], given the SE force and the floored
    /// `a Fl` of the muscle.
    fn ce_velocity<T: Scalar>(&self, l: T, afl: T, f_se: T) -> T {
        let c = &self.c;
        let fv = f_se / (afl * c.c5);
        let vmax = ((-afl + 1.0) * (-c.c15) + 1.0) * c.c14;
        // v = (1 - w) v_con + w v_len with v_con = vmax c4 (Fv - 1)/(Fv + c4),
        // v_len = -vmax c6 (Fv - 1)/(Fv - c17) and w = w(Fv - 1) = 1/(1 + E)
        // (`smooth_step_odds`), over one denominator: one division instead of three.
        let odds = smooth_step_odds(fv - 1.0, self.params.sc);
        let (con, len) = (fv + c.c4, fv - c.c17);
        let v = vmax * (fv - 1.0) * (odds * c.c4 * len - con * c.c6) / ((odds + 1.0) * con * len);
        if l.re() <= 0.0 { max_re(v, T::from(0.0)) } else { v }
    }

    /// Reflex-driven excitation of one muscle, clipped to `[a_min, 1]`.
    fn excitation<T: Scalar>(
        &self,
        muscle: Muscle,
        xd: &[T; N_STATES],
        du: T,
    ) -> T {
        let p = &self.params;
        min_re(max_re(self.excitation_unclipped(muscle, xd, du), T::from(p.a_min)), T::from(1.0))
    }

    /// The excitation before its clip to `[a_min, 1]`.
    fn excitation_unclipped<T: Scalar>(&self, muscle: Muscle, xd: &[T; N_STATES], du: T) -> T {
        let p = &self.params;
        let s = muscle.stretch_sign();
        let reflex = (xd[THETA] * p.kp + xd[OMEGA] * p.kv) * (s * self.c.c16);
        // With kf = 0 (the paper's default) the delayed force feedback vanishes: skipping
        // its evaluation (two exp) gives the same bits, since it is finite.
        let force_feedback = if p.kf == 0.0 { T::from(0.0) } else { self.se_force(muscle, xd) * p.kf };
        reflex + force_feedback + (du + p.u)
    }

    /// Where the right-hand side of `muscle` switches, from the same terms as
    /// [`Self::rhs`]: each field is the signed argument of one `min`, `max`, guard or `tanh`
    /// switch of the equations, zero on its switching surface. The periodic-orbit mesh puts
    /// points there (reflex-analysis); a test ties each surface to a kink of `rhs`.
    pub fn switching_surfaces(&self, muscle: Muscle, x: &[f64; N_STATES], xd: &[f64; N_STATES], inputs: &Inputs) -> MuscleSwitches {
        let (ia, il) = muscle.indices();
        let du = match muscle {
            Muscle::TibialisAnterior => inputs.du_ta,
            Muscle::Soleus => inputs.du_sol,
        };
        let raw = self.excitation_unclipped(muscle, xd, du);
        let e = raw.clamp(self.params.a_min, 1.0);
        let afl_unfloored = x[ia] * self.force_length(x[il]);
        let afl = self.active_fraction(x[ia], x[il]);
        let spring = self.se_spring(muscle, x[il], x[THETA]);
        let f_se = self.se_force_with(muscle, x, afl);
        MuscleSwitches {
            excitation_minus_floor: raw - self.params.a_min,
            excitation_minus_one: raw - 1.0,
            spring_minus_cap: spring - self.c.c10 * afl,
            spring,
            active_fraction_minus_floor: afl_unfloored - self.active_fraction_floor(),
            ce_length: x[il],
            force_velocity_switch: f_se / (afl * self.c.c5) - 1.0,
            activation_switch: e - x[ia],
        }
    }

    /// `a' = (e - a) / tau_act` with `tau_act = w(e - a) tau_ac + (1 - w(e - a)) tau_da`,
    /// written with the odds `E` of the switch (`smooth_step_odds`) as
    /// `a' = (e - a) (1 + E) / (tau_ac + E tau_da)`: one division instead of two.
    fn activation_rate<T: Scalar>(&self, e: T, a: T) -> T {
        let p = &self.params;
        let odds = smooth_step_odds(e - a, p.sc);
        (e - a) * (odds + 1.0) / (odds * p.tau_da + p.tau_ac)
    }

    /// Net muscle moment about the ankle of both legs, [N.m] (positive tilts forward).
    pub fn muscle_moment<T: Scalar>(&self, x: &[T; N_STATES]) -> T {
        let f_ta = self.se_force(Muscle::TibialisAnterior, x);
        let f_sol = self.se_force(Muscle::Soleus, x);
        (f_ta - f_sol) * (self.params.n_legs * self.params.r)
    }

    /// `x'(t)` from the current state `x`, the delayed state `xd = x(t - tau)` and inputs.
    pub fn rhs<T: Scalar>(
        &self,
        x: &[T; N_STATES],
        xd: &[T; N_STATES],
        inputs: &Inputs,
    ) -> [T; N_STATES] {
        let u = |v: f64| T::from(v);
        self.rhs_with_inputs(x, xd, [u(inputs.m_p), u(inputs.m_ext), u(inputs.du_ta), u(inputs.du_sol)])
    }

    /// [`Self::rhs`] with the inputs `[M_p, M_ext, du_ta, du_sol]` as numbers of the same type as
    /// the state, so that dual numbers can carry their time derivatives too (the time
    /// derivatives of the outputs, [`super::time_derivatives`]). For `f64` it gives the
    /// same bits as `rhs`.
    pub fn rhs_with_inputs<T: Scalar>(
        &self,
        x: &[T; N_STATES],
        xd: &[T; N_STATES],
        [m_p, m_ext, du_ta, du_sol]: [T; 4],
    ) -> [T; N_STATES] {
        let c = &self.c;
        let afl_ta = self.active_fraction(x[A_TA], x[L_TA]);
        let afl_sol = self.active_fraction(x[A_SOL], x[L_SOL]);
        let f_ta = self.se_force_with(Muscle::TibialisAnterior, x, afl_ta);
        let f_sol = self.se_force_with(Muscle::Soleus, x, afl_sol);
        let e_ta = self.excitation(Muscle::TibialisAnterior, xd, du_ta);
        let e_sol = self.excitation(Muscle::Soleus, xd, du_sol);
        let mut dx = [T::from(0.0); N_STATES];
        dx[A_TA] = self.activation_rate(e_ta, x[A_TA]);
        dx[A_SOL] = self.activation_rate(e_sol, x[A_SOL]);
        dx[L_TA] = self.ce_velocity(x[L_TA], afl_ta, f_ta);
        dx[L_SOL] = self.ce_velocity(x[L_SOL], afl_sol, f_sol);
        dx[THETA] = x[OMEGA];
        dx[OMEGA] = (f_ta - f_sol) * (self.params.n_legs * c.c12)
            + sin(x[THETA]) * c.c13
            + (m_p + m_ext) * c.c11;
        dx
    }
}
