//! Exact time derivatives along a solution of the stance DDE, for a co-simulation master
//! that extrapolates the FMU's outputs (fmi2GetRealOutputDerivatives).
//!
//! With `x' = f(x(t), x(t - tau), u(t))` (see [`super::rhs`]):
//!
//! ```text
//! x'  = f(x, x_d, u)
//! x'' = df/dx x' + df/dx_d x_d' + df/du u'
//! ```
//!
//! where `x_d = x(t - tau)` and `x_d' = x'(t - tau)`. The second line is one evaluation of
//! `f` on dual numbers (num-dual) seeded with the direction `(x', x_d', u')`: exact, no
//! finite differences. An output `g(x)` (an angle, a force) then has
//! `g' = dg/dx x'` and `g'' = x'^T d2g/dx2 x' + dg/dx x''`, the first and second
//! derivatives of `s -> g(x + s x' + s^2/2 x'')` at `s = 0`: one evaluation on second-order
//! dual numbers ([`curve`]).
//!
//! Only the activations' rates depend on `x_d` (through the reflex excitation), so of
//! the second derivatives only those of the activations (and of a force whose active cap
//! `c10 a Fl` binds) use `x_d'`; the caller takes it from the solver's dense history, the
//! function the integrator itself uses for the delayed state.

use super::rhs::{Inputs, StanceModel, N_STATES};
use num_dual::{Dual2_64, Dual64};

impl StanceModel {
    /// `[x', x'']` at one time, from the state `x`, the delayed state `xd = x(t - tau)`,
    /// its derivative `xd_dot`, the inputs `u` and their first derivatives `u_dot`.
    pub fn state_time_derivatives(
        &self,
        x: &[f64; N_STATES],
        xd: &[f64; N_STATES],
        xd_dot: &[f64; N_STATES],
        u: &Inputs,
        u_dot: &Inputs,
    ) -> [[f64; N_STATES]; 2] {
        let dx = self.rhs(x, xd, u);
        let along = |v: &[f64; N_STATES], d: &[f64; N_STATES]| -> [Dual64; N_STATES] {
            std::array::from_fn(|i| Dual64::new(v[i], d[i]))
        };
        let inputs = [
            Dual64::new(u.m_p, u_dot.m_p),
            Dual64::new(u.m_ext, u_dot.m_ext),
            Dual64::new(u.du_ta, u_dot.du_ta),
            Dual64::new(u.du_sol, u_dot.du_sol),
        ];
        let f = self.rhs_with_inputs(&along(x, &dx), &along(xd, xd_dot), inputs);
        [dx, std::array::from_fn(|i| f[i].eps)]
    }
}

/// The state along its second-order Taylor curve `x + s x' + s^2/2 x''`, as second-order
/// dual numbers in `s`: a function `g` of it carries `g`, `dg/dt` and `d2g/dt2` at `s = 0`.
pub fn curve(x: &[f64; N_STATES], dx: &[f64; N_STATES], ddx: &[f64; N_STATES]) -> [Dual2_64; N_STATES] {
    std::array::from_fn(|i| Dual2_64::new(x[i], dx[i], ddx[i]))
}
