//! The exogenous inputs as functions of time: a Taylor polynomial per input, so that a
//! co-simulation master can hand over ramps and parabolas instead of steps.
//!
//! # The polynomial
//! Every input `u` (M_p, M_ext \[N.m\], du_ta, du_sol \[-\]) is
//!
//! ```text
//! u(t) = u_a + u'_a (t - t_a) + u''_a (t - t_a)^2 / 2
//! ```
//!
//! about one anchor time `t_a` common to all inputs (the last communication point at which
//! any input was changed). The coefficients are the values and derivatives at `t_a`;
//! with both derivatives zero the input is held constant (zero-order hold), which is what
//! an importer that only calls fmi2SetReal gets.
//!
//! # How the coefficients change (FMI 2.0.4, section 4.2.1)
//! The standard: "Inputs and their derivatives are set with respect to the beginning of a
//! communication time step", and the derivatives are there so that the FMU can
//! "interpolate the continuous real inputs between communication steps". So values and
//! derivatives given at a communication point `t_c` describe the input over the step that
//! starts at `t_c`:
//! * [`InputSignal::set_value`] (fmi2SetReal) at `t_c`: the input's value at `t_c` becomes
//!   the new one and its derivatives are reset to zero -- a master that gives a new value
//!   but no derivatives for a step is given a held input for it -- unless derivatives of
//!   that input were already set at this same `t_c` (the standard does not order the two
//!   calls within a communication point, and both describe the same step);
//! * [`InputSignal::set_derivative`] (fmi2SetRealInputDerivatives) at `t_c`: the given
//!   derivative of the input at `t_c`, the value being the polynomial's value at `t_c`
//!   unless fmi2SetReal sets it too (in either order);
//! * the other inputs and orders keep their polynomial (re-expanded about `t_c`, the same
//!   function up to rounding).
//!
//! The standard says nothing of a step at whose start the master sets nothing: then the
//! polynomial in force goes on (a held input stays held, a ramp keeps rising). That is the
//! only choice that keeps a continuous input continuous and that lets the solver step past
//! a communication point at which nothing changed.

use super::rhs::Inputs;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// A set of four real inputs that a master sets by value and derivatives: the stance
/// model's [`Inputs`] and the ankle actuator's [`super::actuator::JointInputs`]. The
/// polynomial rules below are the same for both.
pub trait InputSet: Copy + Default + PartialEq + std::fmt::Debug + Serialize + DeserializeOwned + 'static {
    /// The four inputs, in their stored order.
    const FIELDS: [fn(&mut Self) -> &mut f64; 4];
}

impl InputSet for Inputs {
    const FIELDS: [InputField; 4] = INPUT_FIELDS;
}

/// Highest input derivative order the polynomial carries (and fmi2SetRealInputDerivatives
/// accepts).
pub const MAX_INPUT_DERIVATIVE_ORDER: usize = 2;

/// All inputs as Taylor polynomials about a common anchor time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "I: InputSet")]
pub struct InputSignal<I = Inputs> {
    /// The time the coefficients are taken at, \[s\].
    anchor: f64,
    /// `u(t_a)`.
    value: I,
    /// `d^k u / dt^k (t_a)` for `k = 1, 2` (units of the input per s^k).
    derivatives: [I; MAX_INPUT_DERIVATIVE_ORDER],
    /// Per input (in [`INPUT_FIELDS`] order), the communication point at which a
    /// derivative of it was last set, so that fmi2SetReal at that same point keeps them.
    derivatives_set_at: [Option<f64>; 4],
}

impl<I: InputSet> Default for InputSignal<I> {
    fn default() -> Self {
        InputSignal::held(0.0, I::default())
    }
}

const NEVER: [Option<f64>; 4] = [None; 4];

/// Picks one input out of an [`Inputs`] (the accessors of the variable table).
pub type InputField = fn(&mut Inputs) -> &mut f64;

/// The inputs, for loops over them.
pub const INPUT_FIELDS: [InputField; 4] = [|i| &mut i.m_p, |i| &mut i.m_ext, |i| &mut i.du_ta, |i| &mut i.du_sol];

/// The position of the input an accessor picks, in [`InputSet::FIELDS`] order (read off a
/// probe holding each input's position as its value).
fn index_of<I: InputSet>(field: fn(&mut I) -> &mut f64) -> usize {
    let mut probe = I::default();
    for (position, each) in I::FIELDS.iter().enumerate() {
        *each(&mut probe) = position as f64;
    }
    *field(&mut probe) as usize
}

impl<I: InputSet> InputSignal<I> {
    /// Inputs held at `value` from `anchor` on.
    pub fn held(anchor: f64, value: I) -> Self {
        InputSignal { anchor, value, derivatives: [I::default(); MAX_INPUT_DERIVATIVE_ORDER], derivatives_set_at: NEVER }
    }

    pub fn anchor(&self) -> f64 {
        self.anchor
    }

    /// `d^order u / dt^order` at `t`, `order = 0..=2` (higher orders are zero).
    pub fn derivative_at(&self, order: usize, t: f64) -> I {
        let dt = t - self.anchor;
        let (mut u0, [mut d1, mut d2]) = (self.value, self.derivatives);
        let mut out = I::default();
        for field in I::FIELDS {
            let (u, u1, u2) = (*field(&mut u0), *field(&mut d1), *field(&mut d2));
            *field(&mut out) = match order {
                0 => u + dt * (u1 + 0.5 * dt * u2),
                1 => u1 + dt * u2,
                2 => u2,
                _ => 0.0,
            };
        }
        out
    }

    /// The inputs at `t`.
    pub fn at(&self, t: f64) -> I {
        if let Some(value) = self.held_value() {
            return value;
        }
        self.derivative_at(0, t)
    }

    /// Whether every derivative is zero (the inputs are constant).
    #[inline]
    pub fn is_held(&self) -> bool {
        self.derivatives.iter().all(|d| *d == I::default())
    }

    /// The constant value if the inputs are held (every derivative zero).
    #[inline]
    pub fn held_value(&self) -> Option<I> {
        self.is_held().then_some(self.value)
    }

    /// The same polynomials expanded about `t` (exact for polynomials, up to rounding).
    pub fn reanchored(&self, t: f64) -> Self {
        if t == self.anchor {
            return *self;
        }
        InputSignal {
            anchor: t,
            value: self.derivative_at(0, t),
            derivatives: [self.derivative_at(1, t), self.derivative_at(2, t)],
            derivatives_set_at: self.derivatives_set_at,
        }
    }

    /// The same coefficients taken at `t`: inputs given before a simulation starts are
    /// its inputs at the start time `t`, whatever the instance's time was when they were
    /// set (fmi2SetupExperiment may come later); derivatives set then count as set at `t`.
    pub fn started_at(&self, t: f64) -> Self {
        let derivatives_set_at = self.derivatives_set_at.map(|at| at.map(|_| t));
        InputSignal { anchor: t, derivatives_set_at, ..*self }
    }

    /// fmi2SetReal of one input at the communication point `t` (see the module text).
    pub fn set_value(&mut self, field: fn(&mut I) -> &mut f64, t: f64, value: f64) {
        *self = self.reanchored(t);
        *field(&mut self.value) = value;
        if self.derivatives_set_at[index_of(field)] != Some(t) {
            for d in &mut self.derivatives {
                *field(d) = 0.0;
            }
        }
    }

    /// fmi2SetRealInputDerivatives of one input at `t`: `order` must be `1..=2` (checked
    /// by the caller, which reports the error).
    pub fn set_derivative(&mut self, field: fn(&mut I) -> &mut f64, t: f64, order: usize, value: f64) {
        debug_assert!((1..=MAX_INPUT_DERIVATIVE_ORDER).contains(&order));
        *self = self.reanchored(t);
        *field(&mut self.derivatives[order - 1]) = value;
        self.derivatives_set_at[index_of(field)] = Some(t);
    }

    /// Whether `other` is a different function of time from `self` from `t` on, or has
    /// different derivatives there: a change the solver must not step across.
    pub fn differs_at(&self, other: &InputSignal<I>, t: f64) -> bool {
        // Held inputs (the per-step case of a zero-order-hold master) are constants: no
        // polynomials to re-expand.
        if self.is_held() && other.is_held() {
            return self.value != other.value;
        }
        let (a, b) = (self.reanchored(t), other.reanchored(t));
        a.value != b.value || a.derivatives != b.derivatives
    }

    /// Whether every coefficient is finite.
    pub fn is_finite(&self) -> bool {
        let finite = |i: &I| {
            let mut i = *i;
            I::FIELDS.iter().all(|field| field(&mut i).is_finite())
        };
        self.anchor.is_finite() && finite(&self.value) && self.derivatives.iter().all(finite)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const M_P: InputField = INPUT_FIELDS[0];
    const DU_TA: InputField = INPUT_FIELDS[2];

    #[test]
    fn the_accessors_are_told_apart() {
        assert_eq!(INPUT_FIELDS.map(index_of::<Inputs>), [0, 1, 2, 3]);
    }

    #[test]
    fn a_value_without_derivatives_is_held() {
        let mut s = InputSignal::<Inputs>::default();
        s.set_value(M_P, 1.0, 3.0);
        assert_eq!(s.at(1.0).m_p, 3.0);
        assert_eq!(s.at(7.5).m_p, 3.0);
        assert!(s.is_held());
    }

    #[test]
    fn derivatives_give_the_taylor_polynomial_about_the_point_they_were_set() {
        let mut s = InputSignal::<Inputs>::default();
        s.set_value(M_P, 2.0, 1.0);
        s.set_derivative(M_P, 2.0, 1, 0.5);
        s.set_derivative(M_P, 2.0, 2, -4.0);
        let t = 2.3;
        let expected = 1.0 + 0.5 * 0.3 - 4.0 * 0.3 * 0.3 / 2.0;
        assert!((s.at(t).m_p - expected).abs() < 1e-15);
        assert!((s.derivative_at(1, t).m_p - (0.5 - 4.0 * 0.3)).abs() < 1e-15);
        assert_eq!(s.derivative_at(2, t).m_p, -4.0);
        assert_eq!(s.derivative_at(3, t).m_p, 0.0);
        assert_eq!(s.at(t).du_ta, 0.0);
    }

    #[test]
    fn call_order_within_a_point_does_not_matter() {
        let mut a = InputSignal::<Inputs>::default();
        a.set_value(M_P, 1.0, 2.0);
        a.set_derivative(M_P, 1.0, 1, 3.0);
        let mut b = InputSignal::<Inputs>::default();
        b.set_derivative(M_P, 1.0, 1, 3.0);
        b.set_value(M_P, 1.0, 2.0);
        assert!(!a.differs_at(&b, 1.0));
        assert_eq!(b.at(2.0).m_p, 5.0);
    }

    #[test]
    fn a_value_set_at_a_later_point_resets_only_that_inputs_derivatives() {
        let mut s = InputSignal::<Inputs>::default();
        s.set_derivative(M_P, 0.0, 1, 2.0);
        s.set_derivative(DU_TA, 0.0, 1, 0.1);
        s.set_value(M_P, 1.0, 10.0);
        assert_eq!(s.at(3.0).m_p, 10.0);
        assert!((s.at(3.0).du_ta - 0.3).abs() < 1e-15, "du_ta keeps its ramp");
    }

    #[test]
    fn a_derivative_set_alone_keeps_the_value_continuous() {
        let mut s = InputSignal::<Inputs>::default();
        s.set_derivative(M_P, 0.0, 1, 2.0); // 2 t
        s.set_derivative(M_P, 1.0, 1, -1.0); // 2 - (t - 1)
        assert_eq!(s.at(1.0).m_p, 2.0);
        assert_eq!(s.at(3.0).m_p, 0.0);
    }

    #[test]
    fn reanchoring_is_the_same_function_and_a_change_is_seen() {
        let mut s = InputSignal::<Inputs>::default();
        s.set_value(M_P, 0.0, 1.0);
        s.set_derivative(M_P, 0.0, 1, 0.25);
        s.set_derivative(M_P, 0.0, 2, 0.5);
        let r = s.reanchored(1.0);
        for t in [0.0, 0.5, 1.0, 4.0] {
            assert!((r.at(t).m_p - s.at(t).m_p).abs() < 1e-14);
        }
        assert!(!s.differs_at(&r, 1.0));
        let mut kinked = s;
        kinked.set_derivative(M_P, 1.0, 1, 0.0);
        assert!(kinked.differs_at(&s, 1.0), "a new slope at t is a change even with the same value");
    }
}
