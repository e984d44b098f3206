//! Collocation, Floquet multipliers and continuation on DDEs whose periodic solutions are
//! known independently: a constructed system with an exact circular orbit, and the
//! Hutchinson (delayed logistic) equation near its Hopf point, where period and amplitude
//! are known to leading order from the Hopf normal form.

use nalgebra::DMatrix;
use reflex_analysis::cycles::continuation::{continue_from_hopf, hopf_orbit, ContinuationOptions, HopfStart};
use reflex_analysis::cycles::mesh::mesh_ratio;
use reflex_analysis::cycles::{correct, correct_adaptive, critical_eigenvector, MeshAdaptation, floquet_multipliers, CycleError, DelaySystem, Hutchinson, NewtonOptions, PeriodicOrbit};
use reflex_analysis::linear_dde::C64;
use std::f64::consts::PI;

/// `x' = omega J R(omega tau) x(t - tau) + (1 - |x|^2) x` in the plane: on the unit circle
/// traversed at angular speed `omega`, `R(omega tau) x(t - tau) = x(t)`, so
/// `x = (cos omega t, sin omega t)` is an exact periodic solution of period `2 pi / omega`.
struct Circle {
    omega: f64,
    tau: f64,
}

impl Circle {
    fn delayed_matrix(&self) -> [[f64; 2]; 2] {
        let (c, s) = ((self.omega * self.tau).cos(), (self.omega * self.tau).sin());
        // omega J R, J = [[0, -1], [1, 0]], R = [[c, -s], [s, c]].
        [[-self.omega * s, -self.omega * c], [self.omega * c, -self.omega * s]]
    }
}

impl DelaySystem for Circle {
    fn dim(&self) -> usize {
        2
    }
    fn delay(&self) -> f64 {
        self.tau
    }
    fn rhs(&self, x: &[f64], xd: &[f64], out: &mut [f64]) {
        let m = self.delayed_matrix();
        let g = 1.0 - x[0] * x[0] - x[1] * x[1];
        for i in 0..2 {
            out[i] = m[i][0] * xd[0] + m[i][1] * xd[1] + g * x[i];
        }
    }
    fn jacobians(&self, x: &[f64], _xd: &[f64], a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) {
        let m = self.delayed_matrix();
        let g = 1.0 - x[0] * x[0] - x[1] * x[1];
        for i in 0..2 {
            for j in 0..2 {
                a[(i, j)] = if i == j { g } else { 0.0 } - 2.0 * x[i] * x[j];
                b[(i, j)] = m[i][j];
            }
        }
    }
}

fn uniform(intervals: usize) -> Vec<f64> {
    (0..=intervals).map(|i| i as f64 / intervals as f64).collect()
}

#[test]
fn exact_circular_orbit_is_found_from_a_distorted_guess() {
    let system = Circle { omega: 2.0, tau: 0.5 };
    let degree = 4;
    let mut guess = PeriodicOrbit { dim: 2, degree, mesh: uniform(16), values: vec![], period: 1.2 * PI };
    for k in 0..guess.nodes() {
        let s = guess.node_time(k);
        // Ellipse, off-centre, wrong period.
        guess.values.push(1.3 * (2.0 * PI * s).cos() + 0.1);
        guess.values.push(0.8 * (2.0 * PI * s).sin());
    }
    let corrected = correct(&system, &guess, &NewtonOptions::default()).expect("Newton converges");
    let orbit = &corrected.orbit;
    assert!((orbit.period - PI).abs() < 1e-8, "period {} vs pi", orbit.period);
    let mut v = [0.0; 2];
    let mut d = [0.0; 2];
    let mut worst = 0.0_f64;
    for i in 0..400 {
        orbit.eval(i as f64 / 400.0, &mut v, &mut d);
        worst = worst.max(((v[0] * v[0] + v[1] * v[1]).sqrt() - 1.0).abs());
    }
    assert!(worst < 1e-7, "radius deviates from 1 by {worst:e}");
    let floquet = floquet_multipliers(&system, orbit, 4).expect("multipliers");
    assert!(floquet.trivial_distance < 1e-6, "trivial multiplier {:?}", floquet.trivial);
}

#[test]
fn collocation_error_falls_at_the_order_of_the_method() {
    // Refining the mesh 4x must cut the period error by more than 4^m: the error is
    // O(h^{m+1}) or better (the position of the delayed points relative to the mesh makes the
    // convergence irregular, so no exact ratio is asserted).
    let system = Circle { omega: 2.0, tau: 0.5 };
    for degree in [3, 4] {
        let mut errors = Vec::new();
        for intervals in [8, 32] {
            let mut guess = PeriodicOrbit { dim: 2, degree, mesh: uniform(intervals), values: vec![], period: 3.0 };
            for k in 0..guess.nodes() {
                let s = guess.node_time(k);
                guess.values.push((2.0 * PI * s).cos());
                guess.values.push((2.0 * PI * s).sin());
            }
            let orbit = correct(&system, &guess, &NewtonOptions::default()).expect("converges").orbit;
            errors.push((orbit.period - PI).abs());
        }
        let bound = 4f64.powi(degree as i32);
        assert!(errors[0] > 0.0 && errors[1] < errors[0] / bound, "degree {degree}: period errors {errors:?}");
    }
}

fn hutchinson_hopf() -> HopfStart {
    let r = PI / 2.0;
    let omega = PI / 2.0;
    // Linearisation at x = 1: A0 = r (1 - 1) = 0, A1 = -r.
    let v = critical_eigenvector(&DMatrix::from_element(1, 1, 0.0), &DMatrix::from_element(1, 1, -r), 1.0, omega).expect("null vector");
    HopfStart { param: r, equilibrium: vec![1.0], omega, eigenvector: v }
}

/// Leading-order amplitude of the Hutchinson orbit: `A^2 = 40 eps / (3 pi - 2)`.
fn normal_form_amplitude(eps: f64) -> f64 {
    (40.0 * eps / (3.0 * PI - 2.0)).sqrt()
}

#[test]
fn adaptive_mesh_keeps_the_exact_orbit_exact() {
    // The circle's profile is equally smooth everywhere: the adapted mesh must stay close to
    // uniform and the errors as small as on the uniform mesh.
    let system = Circle { omega: 2.0, tau: 0.5 };
    let mut guess = PeriodicOrbit { dim: 2, degree: 4, mesh: uniform(16), values: vec![], period: 1.2 * PI };
    for k in 0..guess.nodes() {
        let s = guess.node_time(k);
        guess.values.push(1.3 * (2.0 * PI * s).cos() + 0.1);
        guess.values.push(0.8 * (2.0 * PI * s).sin());
    }
    let corrected = correct_adaptive(&system, &guess, &NewtonOptions::default(), &MeshAdaptation::default()).expect("converges");
    let orbit = &corrected.orbit;
    assert!(mesh_ratio(&orbit.mesh) < 1.5, "mesh {:?}", orbit.mesh);
    assert!((orbit.period - PI).abs() < 1e-8, "period {} vs pi", orbit.period);
    let mut v = [0.0; 2];
    let mut d = [0.0; 2];
    let worst = (0..400).fold(0.0_f64, |w, i| {
        orbit.eval(i as f64 / 400.0, &mut v, &mut d);
        w.max(((v[0] * v[0] + v[1] * v[1]).sqrt() - 1.0).abs())
    });
    assert!(worst < 1e-7, "radius deviates from 1 by {worst:e}");
    assert!(floquet_multipliers(&system, orbit, 4).expect("multipliers").trivial_distance < 1e-6);
}

#[test]
fn adaptive_mesh_keeps_the_hutchinson_orbit_on_its_normal_form() {
    let hopf = hutchinson_hopf();
    let eps = 0.02;
    let system = Hutchinson { r: PI / 2.0 + eps };
    let guess = hopf_orbit(&hopf, normal_form_amplitude(eps), 24, 4);
    let uniform_orbit = correct(&system, &guess, &NewtonOptions::default()).expect("converges").orbit;
    let adapted = correct_adaptive(&system, &guess, &NewtonOptions::default(), &MeshAdaptation::default()).expect("converges").orbit;
    let amplitude = |o: &PeriodicOrbit| {
        let (hi, lo) = o.range(0);
        0.5 * (hi - lo)
    };
    assert!((amplitude(&adapted) / normal_form_amplitude(eps) - 1.0).abs() < 0.6 * eps + 1e-4, "amplitude {}", amplitude(&adapted));
    // Both meshes resolve the same orbit (to the collocation error, far below the normal
    // form's own O(eps) error).
    assert!((adapted.period - uniform_orbit.period).abs() < 1e-8, "{} vs {}", adapted.period, uniform_orbit.period);
    assert!((amplitude(&adapted) - amplitude(&uniform_orbit)).abs() < 1e-7);
    let floquet = floquet_multipliers(&system, &adapted, 4).expect("multipliers");
    assert!(floquet.trivial_distance < 1e-6, "{:?}", floquet.trivial);
    assert!(floquet.stable());
}

#[test]
fn hutchinson_branch_matches_the_hopf_normal_form() {
    for remesh_every in [0, 1] {
        hutchinson_branch(remesh_every);
    }
}

fn hutchinson_branch(remesh_every: usize) {
    let hopf = hutchinson_hopf();
    assert!((hopf.eigenvector[0] - C64::new(1.0, 0.0)).norm() < 1e-12);
    let options = ContinuationOptions {
        intervals: 20,
        degree: 4,
        initial_step: 1e-3,
        max_step: 0.05,
        min_step: 1e-8,
        max_points: 40,
        param_min: 1.0,
        param_max: PI / 2.0 + 0.03,
        state_scales: vec![1.0],
        param_scale: 1.0,
        newton: NewtonOptions::default(),
        floquet_keep: 4,
        remesh_every,
        mesh_floor: 0.05,
        remesh_passes: 3,
        easy_iterations: 3,
    };
    let branch = continue_from_hopf(|r| Ok::<_, CycleError>(Hutchinson { r }), &hopf, &options).expect("branch");
    assert!(branch.points.len() >= 5, "only {} orbits: {}", branch.points.len(), branch.stop_reason);
    let mut checked = 0;
    for point in &branch.points {
        let eps = point.param - PI / 2.0;
        // Supercritical: the orbits exist where the equilibrium is unstable (r > pi/2).
        assert!(eps > 0.0, "orbit at r - pi/2 = {eps}");
        let (hi, lo) = point.orbit.range(0);
        let amplitude = 0.5 * (hi - lo);
        let expected = normal_form_amplitude(eps);
        // The next term of the expansion is O(eps^{3/2}): relative O(eps).
        assert!((amplitude / expected - 1.0).abs() < 0.6 * eps + 1e-4, "eps {eps}: amplitude {amplitude} vs {expected}");
        assert!((point.orbit.period - 4.0).abs() < 1.5 * eps + 1e-6, "eps {eps}: period {}", point.orbit.period);
        let floquet = point.floquet.as_ref().expect("multipliers computed");
        assert!(floquet.trivial_distance < 1e-6, "eps {eps}: trivial multiplier {:?}", floquet.trivial);
        assert!(floquet.stable(), "eps {eps}: {:?}", floquet.multipliers);
        checked += 1;
    }
    assert!(checked >= 5);
    assert!(branch.events.is_empty(), "{:?}", branch.events);
}

#[test]
fn hutchinson_orbit_from_the_first_order_guess_at_fixed_r() {
    let hopf = hutchinson_hopf();
    let eps = 0.01;
    let guess = hopf_orbit(&hopf, normal_form_amplitude(eps), 24, 4);
    let corrected = correct(&Hutchinson { r: PI / 2.0 + eps }, &guess, &NewtonOptions::default()).expect("converges");
    let (hi, lo) = corrected.orbit.range(0);
    let amplitude = 0.5 * (hi - lo);
    assert!((amplitude / normal_form_amplitude(eps) - 1.0).abs() < 0.6 * eps + 1e-4, "amplitude {amplitude}");
    // Not the equilibrium: the mean stays near 1 and the swing is finite.
    assert!(amplitude > 0.1);
    let floquet = floquet_multipliers(&Hutchinson { r: PI / 2.0 + eps }, &corrected.orbit, 4).expect("multipliers");
    assert!(floquet.trivial_distance < 1e-6);
    // Near the Hopf point the largest nontrivial multiplier is close to (but inside) the unit circle.
    assert!(floquet.dominant_modulus() < 1.0 && floquet.dominant_modulus() > 0.5, "{:?}", floquet.multipliers);
}


#[test]
fn hutchinson_first_lyapunov_coefficient_matches_its_normal_form() {
    use reflex_analysis::cycles::normal_form::first_lyapunov_coefficient;
    // The normal form z' = (i omega + Re(lambda') eps) z + c1 z |z|^2 with the orbit
    // 1 + 2|z| cos(...) (q = 1) gives A^2 = -4 Re(lambda') eps / Re(c1); with the known
    // A^2 = 40 eps / (3 pi - 2): Re(c1) = -Re(lambda') (3 pi - 2) / 10, where
    // lambda'(r) = -e^{-lambda} / (1 - r e^{-lambda}) at lambda = i pi/2: Re = (pi/2) / (1 + pi^2/4).
    let re_lambda_prime = (PI / 2.0) / (1.0 + PI * PI / 4.0);
    let expected = -re_lambda_prime * (3.0 * PI - 2.0) / 10.0;
    for step in [1e-3, 1e-5] {
        let nf = first_lyapunov_coefficient(&Hutchinson { r: PI / 2.0 }, &[1.0], PI / 2.0, step).expect("normal form");
        assert!(nf.supercritical(), "{nf:?}");
        assert!((nf.c1_re / expected - 1.0).abs() < 1e-6, "Re c1 = {} vs {expected}", nf.c1_re);
        assert!((nf.l1 - expected / (PI / 2.0)).abs() < 1e-6);
    }
    assert!(first_lyapunov_coefficient(&Hutchinson { r: PI / 2.0 }, &[1.0], -1.0, 1e-4).is_err());
    // Not a Hopf point: i omega is no root of Delta.
    assert!(first_lyapunov_coefficient(&Hutchinson { r: PI / 2.0 }, &[1.0], 1.0, 1e-4).is_err());
}

/// `y' = -r y(t - 1) - y^3`: the linear part of Hutchinson's (Hopf at `r = pi/2`), with a
/// cubic instead of a quadratic nonlinearity, so that `c1` comes from the third derivative.
struct CubicDelay {
    r: f64,
}

impl DelaySystem for CubicDelay {
    fn dim(&self) -> usize {
        1
    }
    fn delay(&self) -> f64 {
        1.0
    }
    fn rhs(&self, x: &[f64], xd: &[f64], out: &mut [f64]) {
        out[0] = -self.r * xd[0] - x[0].powi(3);
    }
    fn jacobians(&self, x: &[f64], _xd: &[f64], a: &mut DMatrix<f64>, b: &mut DMatrix<f64>) {
        a[(0, 0)] = -3.0 * x[0] * x[0];
        b[(0, 0)] = -self.r;
    }
}

#[test]
fn cubic_delay_lyapunov_coefficient_predicts_the_collocated_amplitude() {
    use reflex_analysis::cycles::normal_form::first_lyapunov_coefficient;
    let nf = first_lyapunov_coefficient(&CubicDelay { r: PI / 2.0 }, &[0.0], PI / 2.0, 1e-3).expect("normal form");
    assert!(nf.supercritical(), "{nf:?}");
    // Second method: the collocated orbit at r = pi/2 + eps, whose amplitude should be
    // A = 2 sqrt(-Re(lambda') eps / Re(c1)) to leading order.
    let re_lambda_prime = (PI / 2.0) / (1.0 + PI * PI / 4.0);
    let eps = 1e-3;
    let predicted = 2.0 * (-re_lambda_prime * eps / nf.c1_re).sqrt();
    let v = critical_eigenvector(&DMatrix::from_element(1, 1, 0.0), &DMatrix::from_element(1, 1, -PI / 2.0), 1.0, PI / 2.0).expect("null vector");
    let hopf = HopfStart { param: PI / 2.0, equilibrium: vec![0.0], omega: PI / 2.0, eigenvector: v };
    let guess = hopf_orbit(&hopf, predicted, 24, 4);
    let orbit = correct(&CubicDelay { r: PI / 2.0 + eps }, &guess, &NewtonOptions::default()).expect("converges").orbit;
    let (hi, lo) = orbit.range(0);
    let amplitude = 0.5 * (hi - lo);
    eprintln!("cubic: c1 {:?}, amplitude {amplitude} vs {predicted}", (nf.c1_re, nf.c1_im));
    assert!((amplitude / predicted - 1.0).abs() < 2e-3, "collocated amplitude {amplitude} vs normal form {predicted}");
}
