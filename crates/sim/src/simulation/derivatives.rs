//! Time derivatives of the outputs at the current communication point
//! (fmi2GetRealOutputDerivatives), exact for the model as integrated:
//! [`StanceModel::state_time_derivatives`] gives `x'` and `x''` from the state, the
//! delayed state and its derivative (both from the solver's dense history, the function
//! the integrator itself uses for `x(t - tau)`) and the inputs' polynomial; the outputs,
//! functions of the state, are then differentiated along the state's Taylor curve on
//! second-order dual numbers (chain rule, [`reflex_model::time_derivatives::curve`]).

use super::{Reported, Simulation, SimulationError};
use reflex_model::rhs::{Muscle, Scalar, A_SOL, A_TA, L_SOL, L_TA, OMEGA, THETA};
use reflex_model::time_derivatives::curve;
use reflex_model::{StanceModel, N_STATES};

/// Highest order of output derivative provided.
pub const MAX_OUTPUT_DERIVATIVE_ORDER: usize = 2;

/// The outputs (not the calculated parameters) of the state `x`, in any number type:
/// `[theta, omega, a_ta, a_sol, l_ce_ta, l_ce_sol, F_ta, F_sol, M_mus]`, the same
/// expressions as the values reported (the muscle moment from the forces just computed:
/// the bits of `StanceModel::muscle_moment`, half the exp).
pub(crate) fn outputs_of<T: Scalar>(model: &StanceModel, x: &[T; N_STATES]) -> [T; 9] {
    let l_m0 = model.params.l_m0;
    let f_ta = model.se_force(Muscle::TibialisAnterior, x);
    let f_sol = model.se_force(Muscle::Soleus, x);
    let m_mus = (f_ta - f_sol) * (model.params.n_legs * model.params.r);
    [x[THETA], x[OMEGA], x[A_TA], x[A_SOL], x[L_TA] * l_m0, x[L_SOL] * l_m0, f_ta, f_sol, m_mus]
}

pub(crate) fn as_reported(v: [f64; 9]) -> Reported {
    let [theta, omega, a_ta, a_sol, l_ce_ta, l_ce_sol, f_ta, f_sol, m_mus] = v;
    Reported { theta, omega, a_ta, a_sol, l_ce_ta, l_ce_sol, f_ta, f_sol, m_mus, ..Reported::default() }
}

impl Simulation {
    /// `[x', x'']` at the current time [`Simulation::time`].
    pub fn state_time_derivatives(&mut self) -> Result<[[f64; N_STATES]; 2], SimulationError> {
        let (t, x, tau) = (self.time, self.state(), self.params.tau);
        let u = self.inputs.at(t);
        let u_dot = self.inputs.derivative_at(1, t);
        self.model();
        let model = self.model.as_ref().expect("model built");
        let derivatives = if tau > 0.0 {
            let xd = self.solver.interpolate(t - tau)?;
            let xd_dot = self.solver.interpolate_derivative(t - tau)?;
            model.state_time_derivatives(&x, &xd, &xd_dot, &u, &u_dot)
        } else {
            // tau = 0: the delayed state is the state, and its derivative x' itself, so
            // x'' = (df/dx + df/dx_d) x' + df/du u'.
            let dx = model.rhs(&x, &x, &u);
            model.state_time_derivatives(&x, &x, &dx, &u, &u_dot)
        };
        if !derivatives.iter().flatten().all(|v| v.is_finite()) {
            return Err(reflex_dde::SolverError::NonFinite { time: t }.into());
        }
        Ok(derivatives)
    }

    /// First and second time derivatives of the outputs at the current time (the
    /// calculated-parameter fields stay zero).
    pub fn output_derivatives(&mut self) -> Result<[Reported; MAX_OUTPUT_DERIVATIVE_ORDER], SimulationError> {
        let [dx, ddx] = self.state_time_derivatives()?;
        let x = self.state();
        let outputs = outputs_of(self.model(), &curve(&x, &dx, &ddx));
        Ok([as_reported(outputs.map(|g| g.v1)), as_reported(outputs.map(|g| g.v2))])
    }
}
