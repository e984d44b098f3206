//! Exact Jacobians of the right-hand side by forward-mode automatic differentiation
//! (num-dual), and the linearisation `x'(t) = A0 x(t) + A1 x(t - tau) + B u(t)` about the
//! upright equilibrium.

use super::equilibrium::{Equilibrium, EquilibriumError};
use super::rhs::{Inputs, StanceModel, N_STATES};
use nalgebra::{SMatrix, SVector};
use num_dual::DualSVec64;

pub type Matrix6 = SMatrix<f64, N_STATES, N_STATES>;

type D6 = DualSVec64<N_STATES>;

/// The linear DDE about an equilibrium.
#[derive(Clone, Debug)]
pub struct Linearization {
    pub equilibrium: Equilibrium,
    /// `df/dx(t)`, [1/s] and mixed units.
    pub a0: Matrix6,
    /// `df/dx(t - tau)`.
    pub a1: Matrix6,
    /// `df/dM_p`, response of `x'` to the perturbation moment, [1/(N.m) per unit of x'].
    pub b_moment: SVector<f64, N_STATES>,
    /// Reflex delay, \[s\].
    pub tau: f64,
}

fn seeded(x: &[f64; N_STATES]) -> [D6; N_STATES] {
    std::array::from_fn(|i| D6::from_re(x[i]).derivative(i))
}

fn constant(x: &[f64; N_STATES]) -> [D6; N_STATES] {
    std::array::from_fn(|i| D6::from_re(x[i]))
}

fn jacobian_of(f: [D6; N_STATES]) -> Matrix6 {
    let mut jac = Matrix6::zeros();
    for (i, fi) in f.iter().enumerate() {
        let row = fi.eps.unwrap_generic(nalgebra::Const::<N_STATES>, nalgebra::U1);
        for j in 0..N_STATES {
            jac[(i, j)] = row[j];
        }
    }
    jac
}

impl StanceModel {
    /// `df/dx(t)` at `(x, xd)`, the delayed state held fixed.
    pub fn jacobian_current(&self, x: &[f64; N_STATES], xd: &[f64; N_STATES], inputs: &Inputs) -> Matrix6 {
        jacobian_of(self.rhs(&seeded(x), &constant(xd), inputs))
    }

    /// `df/dx(t - tau)` at `(x, xd)`.
    pub fn jacobian_delayed(&self, x: &[f64; N_STATES], xd: &[f64; N_STATES], inputs: &Inputs) -> Matrix6 {
        jacobian_of(self.rhs(&constant(x), &seeded(xd), inputs))
    }

    /// The linearisation about the upright equilibrium for the current parameters.
    pub fn linearize(&self) -> Result<Linearization, EquilibriumError> {
        let equilibrium = self.equilibrium()?;
        let x = equilibrium.state(0.0, 0.0);
        let inputs = Inputs::default();
        let a0 = self.jacobian_current(&x, &x, &inputs);
        let a1 = self.jacobian_delayed(&x, &x, &inputs);
        let mut b_moment = SVector::zeros();
        b_moment[super::rhs::OMEGA] = self.c.c11;
        Ok(Linearization { equilibrium, a0, a1, b_moment, tau: self.params.tau })
    }
}
