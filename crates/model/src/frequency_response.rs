//! The frequency response of the linearised stance DDE from the perturbation moment to a
//! state: `H(i w) = e_k^T (i w I - A0 - A1 e^{-i w tau})^{-1} b_M` (one 6 x 6 complex solve
//! per frequency), what a frequency-domain fit evaluates many times.

use super::linearization::Linearization;
use super::rhs::N_STATES;
use nalgebra::{Complex, SMatrix, SVector};

impl Linearization {
    /// `H(i w)` from `M_p` [N.m] to state `output` for each `w` [rad/s] (`w` may be negative:
    /// `H(-i w) = conj H(i w)`). None where `i w` is a characteristic root (singular).
    pub fn moment_response(&self, output: usize, omegas: &[f64]) -> Vec<Option<Complex<f64>>> {
        let a0 = self.a0.map(|v| Complex::new(v, 0.0));
        let a1 = self.a1.map(|v| Complex::new(v, 0.0));
        let b: SVector<Complex<f64>, N_STATES> = self.b_moment.map(|v| Complex::new(v, 0.0));
        omegas
            .iter()
            .map(|&w| {
                let s = Complex::new(0.0, w);
                let m: SMatrix<Complex<f64>, N_STATES, N_STATES> =
                    SMatrix::<Complex<f64>, N_STATES, N_STATES>::identity() * s - a0 - a1 * (-s * self.tau).exp();
                m.lu().solve(&b).map(|x| x[output])
            })
            .collect()
    }
}
