//! The reflex-controlled ankle muscles without the pendulum: an actuator for another body
//! model (ReflexAnkle.fmu). The body's joint angle and velocity come in; the muscles'
//! moment goes out.
//!
//! # Equations
//! The muscle rows of [`super::rhs`] and nothing else: the same `StanceModel` functions
//! evaluate activation and contraction dynamics and the delayed reflexes, with the ankle
//! angle and velocity taken from the inputs instead of the pendulum states:
//!
//! ```text
//! x      = [a_ta, a_sol, l_ta, l_sol, theta, omega]      (the stance model's state layout)
//! x'[m]  = f_stance[m](x with theta, omega = theta_in(t), omega_in(t),
//!                      x_d with theta, omega = theta_in(t - tau), omega_in(t - tau),
//!                      du_ta(t), du_sol(t))                m = a_ta, a_sol, l_ta, l_sol
//! x'[theta] = x'[omega] = 0
//! M_mus  = n_legs r (F_se,ta - F_se,sol)                   [N.m], positive tilts forward
//! ```
//!
//! The `theta` and `omega` components of the state are not integrated (rate zero): the
//! right-hand side overwrites them with the received inputs, current and delayed, so the
//! solver's 6-state machinery (and its dense history of the muscle states, which the
//! force reflex reads at `t - tau`) serves unchanged. The body's moment of inertia,
//! mass and gravity do not enter: the pendulum row of the stance model is dropped.
//!
//! # Contract of the inputs (what the simulation keeps)
//! `theta_in`, `omega_in`, `du_ta`, `du_sol` are the Taylor polynomials the master set at
//! each communication point ([`super::input_signal`]; held values when it set no
//! derivatives). Their history as received, piece by piece, is what the delayed reflexes
//! see: `theta_in(t - tau)` is the piece in force at `t - tau`, not a reconstruction. Before
//! the start time the inputs are constant at their start values. Each change of a piece at a
//! communication point is a discontinuity of the right-hand side there and, through the
//! delay, at `t_c + k tau`: the simulation declares it to the solver.
//!
//! # Initial state
//! Each muscle at isometric rest at the initial `theta` with zero velocity and a constant
//! history ([`StanceModel::isometric_rest`]); at `theta = 0` this is the stance model's
//! upright equilibrium, bit for bit.

use super::equilibrium::EquilibriumError;
use super::input_signal::InputSet;
use super::linearization::Matrix6;
use super::params::ParamSpec;
use super::rhs::{Muscle, Scalar, StanceModel, A_SOL, A_TA, L_SOL, L_TA, N_STATES, OMEGA, THETA};
use num_dual::Dual64;
use serde::{Deserialize, Serialize};

/// The actuator's inputs at one time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct JointInputs {
    /// Ankle angle of the body model, forward positive, \[rad\] (the stance model's sign).
    pub theta: f64,
    /// Its angular velocity, \[rad/s\].
    pub omega: f64,
    /// Neural input fluctuation added to u of the tibialis anterior, [-].
    pub du_ta: f64,
    /// Neural input fluctuation added to u of the soleus, [-].
    pub du_sol: f64,
}

impl InputSet for JointInputs {
    const FIELDS: [fn(&mut Self) -> &mut f64; 4] = [|i| &mut i.theta, |i| &mut i.omega, |i| &mut i.du_ta, |i| &mut i.du_sol];
}

/// Parameters of the body (pendulum, initial state and fall of the stance model): not the
/// actuator's. Every other entry of [`super::PARAMETERS`] is one of its parameters.
pub const BODY_PARAMETERS: &[&str] = &["theta_0", "omega_0", "theta_fall", "mass", "inertia", "l_com", "g"];

/// Whether a parameter of [`super::PARAMETERS`] is one of the actuator's (the muscle,
/// reflex and switch parameters).
pub fn is_actuator_parameter(spec: &ParamSpec) -> bool {
    !BODY_PARAMETERS.contains(&spec.name)
}

/// The ankle muscles as an actuator: the stance model's muscle equations.
#[derive(Clone, Debug)]
pub struct AnkleActuator {
    pub model: StanceModel,
}

/// `x` with its joint components replaced by `theta`, `omega`.
fn with_joint<T: Scalar>(x: &[T; N_STATES], theta: T, omega: T) -> [T; N_STATES] {
    let mut out = *x;
    out[THETA] = theta;
    out[OMEGA] = omega;
    out
}

impl AnkleActuator {
    pub fn new(model: StanceModel) -> Self {
        AnkleActuator { model }
    }

    /// The initial state: both muscles at isometric rest at `theta` (module text).
    pub fn rest_state(&self, theta: f64, omega: f64) -> Result<[f64; N_STATES], EquilibriumError> {
        let ta = self.model.isometric_rest(Muscle::TibialisAnterior, theta)?;
        let sol = self.model.isometric_rest(Muscle::Soleus, theta)?;
        let mut x = [0.0; N_STATES];
        x[A_TA] = ta.activation;
        x[A_SOL] = sol.activation;
        x[L_TA] = ta.l_ce_normalised;
        x[L_SOL] = sol.l_ce_normalised;
        x[THETA] = theta;
        x[OMEGA] = omega;
        Ok(x)
    }

    /// `x'` (module text): `now` and `delayed` are the inputs at `t` and `t - tau`; the
    /// joint components of `x` and `xd` are ignored.
    pub fn rhs<T: Scalar>(&self, x: &[T; N_STATES], xd: &[T; N_STATES], now: [T; 4], delayed: [T; 2]) -> [T; N_STATES] {
        let [theta, omega, du_ta, du_sol] = now;
        let x = with_joint(x, theta, omega);
        let xd = with_joint(xd, delayed[0], delayed[1]);
        let zero = T::from(0.0);
        let mut dx = self.model.rhs_with_inputs(&x, &xd, [zero, zero, du_ta, du_sol]);
        dx[THETA] = zero;
        dx[OMEGA] = zero;
        dx
    }

    /// `df/dx` for [`Self::rhs`]: the stance model's, with the joint rows and columns zero
    /// (the joint components are inputs, not states).
    pub fn jacobian(&self, x: &[f64; N_STATES], xd: &[f64; N_STATES], now: &JointInputs, delayed: [f64; 2]) -> Matrix6 {
        let x = with_joint(x, now.theta, now.omega);
        let xd = with_joint(xd, delayed[0], delayed[1]);
        let inputs = super::Inputs { du_ta: now.du_ta, du_sol: now.du_sol, ..super::Inputs::default() };
        let mut j = self.model.jacobian_current(&x, &xd, &inputs);
        for k in [THETA, OMEGA] {
            j.row_mut(k).fill(0.0);
            j.column_mut(k).fill(0.0);
        }
        j
    }

    /// `[x', x'']` along a solution, exact: `x` and `xd` with their joint components set to
    /// the inputs (now and delayed), `dx_joint = [theta', omega']` at `t` and `xd_dot` with
    /// its joint components the inputs' derivatives at `t - tau` (module text of
    /// [`super::time_derivatives`]). The joint rows of the result are the inputs' own first
    /// and second derivatives, `joint_dot` and `joint_ddot`.
    #[allow(clippy::too_many_arguments)]
    pub fn state_time_derivatives(
        &self,
        x: &[f64; N_STATES],
        xd: &[f64; N_STATES],
        xd_dot: &[f64; N_STATES],
        now: &JointInputs,
        now_dot: &JointInputs,
        joint_ddot: [f64; 2],
    ) -> [[f64; N_STATES]; 2] {
        let inputs = [now.theta, now.omega, now.du_ta, now.du_sol];
        let delayed = [xd[THETA], xd[OMEGA]];
        let mut dx = self.rhs(x, xd, inputs, delayed);
        dx[THETA] = now_dot.theta;
        dx[OMEGA] = now_dot.omega;
        let dual = |v: f64, d: f64| Dual64::new(v, d);
        let along = |v: &[f64; N_STATES], d: &[f64; N_STATES]| -> [Dual64; N_STATES] { std::array::from_fn(|i| dual(v[i], d[i])) };
        let f = self.rhs(
            &along(x, &dx),
            &along(xd, xd_dot),
            [dual(now.theta, now_dot.theta), dual(now.omega, now_dot.omega), dual(now.du_ta, now_dot.du_ta), dual(now.du_sol, now_dot.du_sol)],
            [dual(xd[THETA], xd_dot[THETA]), dual(xd[OMEGA], xd_dot[OMEGA])],
        );
        let mut ddx: [f64; N_STATES] = std::array::from_fn(|i| f[i].eps);
        ddx[THETA] = joint_ddot[0];
        ddx[OMEGA] = joint_ddot[1];
        [dx, ddx]
    }
}

/// The outputs with direct feedthrough, in the order of [`FeedthroughJacobian`]'s rows.
pub const FEEDTHROUGH_OUTPUTS: [&str; 3] = ["M_mus", "F_ta", "F_sol"];
/// The inputs they depend on at once, in the order of its columns.
pub const FEEDTHROUGH_INPUTS: [&str; 2] = ["theta", "omega"];

/// `d(M_mus, F_ta, F_sol) / d(theta, omega)` at fixed muscle states \[N.m/rad, N/rad;
/// N.m.s/rad, N.s/rad\]: how the outputs move when the master sets another angle or velocity
/// at the same point (fmi2GetDirectionalDerivative). The tendons follow the angle at once;
/// nothing follows the velocity at once (it enters the CE velocity and the reflexes, i.e.
/// the states' rates), so that column is zero. Every other output is a state and every
/// other input (du_ta, du_sol) enters only the rates: their derivatives are zero too.
pub type FeedthroughJacobian = [[f64; 2]; 3];

impl AnkleActuator {
    /// [`FeedthroughJacobian`] at the muscle state `x` (its joint components ignored) and
    /// the inputs `theta`, `omega`: exact, the outputs' own expressions evaluated on dual
    /// numbers (one seed per input). At a kink of the force (a tendon just slack, or the SE
    /// force at its active limit) it is the one-sided derivative of the branch taken there.
    pub fn feedthrough_jacobian(&self, x: &[f64; N_STATES], theta: f64, omega: f64) -> FeedthroughJacobian {
        let mut jacobian = [[0.0; 2]; 3];
        for (column, seed) in [[1.0, 0.0], [0.0, 1.0]].into_iter().enumerate() {
            let mut xs: [Dual64; N_STATES] = std::array::from_fn(|i| Dual64::from(x[i]));
            xs[THETA] = Dual64::new(theta, seed[0]);
            xs[OMEGA] = Dual64::new(omega, seed[1]);
            let f_ta = self.model.se_force(Muscle::TibialisAnterior, &xs);
            let f_sol = self.model.se_force(Muscle::Soleus, &xs);
            let m_mus = (f_ta - f_sol) * (self.model.params.n_legs * self.model.params.r);
            for (row, value) in [m_mus, f_ta, f_sol].into_iter().enumerate() {
                jacobian[row][column] = value.eps;
            }
        }
        jacobian
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Inputs, Params, PARAMETERS};

    #[test]
    fn the_muscle_rows_are_the_stance_models() {
        // Against the stance right-hand side with the pendulum at the same angle and
        // velocity: the muscle rows agree bit for bit, the joint rows are zero.
        let model = StanceModel::new(Params { kf: 1e-5, ..Params::default() });
        let actuator = AnkleActuator::new(model.clone());
        let x: [f64; N_STATES] = [0.11, 0.09, 0.094, 0.093, 0.02, -0.1];
        let xd: [f64; N_STATES] = [0.1, 0.1, 0.0936, 0.0936, -0.01, 0.05];
        let inputs = Inputs { m_p: 3.0, du_ta: 0.01, du_sol: -0.02, ..Inputs::default() };
        let stance = model.rhs(&x, &xd, &inputs);
        let ankle: [f64; N_STATES] = actuator.rhs(&[0.11, 0.09, 0.094, 0.093, 9.0, 9.0], &[0.1, 0.1, 0.0936, 0.0936, 9.0, 9.0], [0.02, -0.1, 0.01, -0.02], [-0.01, 0.05]);
        for m in [A_TA, A_SOL, L_TA, L_SOL] {
            assert_eq!(ankle[m].to_bits(), stance[m].to_bits(), "row {m}");
        }
        assert_eq!([ankle[THETA], ankle[OMEGA]], [0.0, 0.0]);
    }

    #[test]
    fn rest_at_zero_is_the_upright_equilibrium_and_at_an_angle_is_at_rest() {
        let model = StanceModel::new(Params::default());
        let actuator = AnkleActuator::new(model.clone());
        let e = model.equilibrium().unwrap();
        assert_eq!(actuator.rest_state(0.0, 0.0).unwrap(), e.state(0.0, 0.0));
        for theta in [-0.05, 0.01, 0.04] {
            let x = actuator.rest_state(theta, 0.0).unwrap();
            let dx = actuator.rhs(&x, &x, [theta, 0.0, 0.0, 0.0], [theta, 0.0]);
            // Rates relative to the scales of the states (activation 0.1, length 0.09).
            assert!(dx.iter().all(|r| r.abs() < 1e-9), "theta {theta}: {dx:?}");
            // The length reflex raises the stretched muscle's activation.
            let stretched = if theta > 0.0 { A_SOL } else { A_TA };
            assert!(x[stretched] > e.activation, "theta {theta}");
        }
    }

    #[test]
    fn the_actuator_parameters_are_the_table_less_the_body() {
        for name in BODY_PARAMETERS {
            assert!(PARAMETERS.iter().any(|p| p.name == *name), "{name} is a parameter");
        }
        let names: Vec<&str> = PARAMETERS.iter().filter(|p| is_actuator_parameter(p)).map(|p| p.name).collect();
        for expected in ["u", "kp", "kv", "kf", "tau", "SC", "n_legs", "a_min", "r", "l_m0", "l_t", "F_max", "tau_ac", "tau_da", "se_sh", "mv_ml"] {
            assert!(names.contains(&expected), "{expected}");
        }
        assert_eq!(names.len() + BODY_PARAMETERS.len(), PARAMETERS.len());
    }
    #[test]
    fn the_feedthrough_jacobian_is_the_outputs_slope_in_theta() {
        // Against central differences of the reported forces (f64 code path) near the
        // muscles' rest, for the paper's parameters and beyond them.
        for params in [Params::default(), Params { n_legs: 1.0, r: 0.05, se_sh: 2.0, u: 0.2, ..Params::default() }] {
            let actuator = AnkleActuator::new(StanceModel::new(params));
            let x = actuator.rest_state(0.01, 0.0).unwrap();
            for (theta, omega) in [(0.0, 0.0), (0.02, -0.1), (-0.01, 0.3)] {
                let j = actuator.feedthrough_jacobian(&x, theta, omega);
                let outputs = |t: f64| {
                    let mut xs = x;
                    xs[THETA] = t;
                    let m = &actuator.model;
                    let (f_ta, f_sol) = (m.se_force(Muscle::TibialisAnterior, &xs), m.se_force(Muscle::Soleus, &xs));
                    [m.muscle_moment(&xs), f_ta, f_sol]
                };
                let h = 1e-6;
                let (up, down) = (outputs(theta + h), outputs(theta - h));
                for row in 0..3 {
                    let fd = (up[row] - down[row]) / (2.0 * h);
                    assert!((j[row][0] - fd).abs() <= 1e-6 * fd.abs().max(1.0), "row {row}: {} vs {fd}", j[row][0]);
                    assert_eq!(j[row][1], 0.0);
                }
                // Forward lean stretches the soleus: its force rises, the moment falls (the
                // tibialis slackens, or holds at its active cap: slope <= 0).
                assert!(j[2][0] > 0.0 && j[1][0] <= 0.0 && j[0][0] < 0.0, "{j:?}");
            }
        }
    }
}
