//! Higher-order coupling through the exported C functions: the continuous inputs (M_ext,
//! du_ta, du_sol) given as Taylor polynomials with fmi2SetRealInputDerivatives
//! (canInterpolateInputs="true"), and output derivatives read with
//! fmi2GetRealOutputDerivatives (maxOutputDerivativeOrder="2").
//!
//! References, independent of the FMU's input and output code:
//! * inputs: the DDE solver run directly on the model with the input written as a
//!   function of time in the test (no InputSignal, no Simulation, no FMI);
//! * output derivatives: the model's right-hand side evaluated by the test at the state the
//!   FMU reports (x' exactly), and difference quotients of the reported trajectory (x'',
//!   the forces' derivatives: loose, their error is O(h^2)).

mod robust_common;

use reflex_dde::{DdeSystem, Solver, SolverOptions};
use reflex_model::linearization::Matrix6;
use reflex_model::rhs::THETA;
use reflex_model::{Inputs, Params, StanceModel};
use reflex_stance::fmi2::ffi::*;
use reflex_stance::fmi2::*;
use robust_common::*;

const OUTPUTS: [&str; 9] = ["theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "F_ta", "F_sol", "M_mus"];

/// M_ext = m0 + m1 t + m2 t^2 / 2 and du_ta = d0 + d1 t, written out by the test.
#[derive(Clone, Copy)]
struct Polynomials {
    m: [f64; 3],
    du_ta: [f64; 2],
}

impl Polynomials {
    fn inputs(&self, t: f64) -> Inputs {
        let m_ext = self.m[0] + self.m[1] * t + self.m[2] * t * t / 2.0;
        Inputs { m_ext, du_ta: self.du_ta[0] + self.du_ta[1] * t, ..Inputs::default() }
    }
}

struct Driven<'a> {
    model: &'a StanceModel,
    input: &'a dyn Fn(f64) -> Inputs,
}

impl DdeSystem<6> for Driven<'_> {
    fn delay(&self) -> f64 {
        self.model.params.tau
    }
    fn rhs(&self, t: f64, x: &[f64; 6], xd: &[f64; 6]) -> [f64; 6] {
        self.model.rhs(x, xd, &(self.input)(t))
    }
    fn jacobian(&self, t: f64, x: &[f64; 6], xd: &[f64; 6]) -> Matrix6 {
        self.model.jacobian_current(x, xd, &(self.input)(t))
    }
}

/// theta at `times` from the solver run directly with the inputs as functions of time.
fn reference_theta(input: Polynomials, times: &[f64]) -> Vec<f64> {
    reference_theta_of(&[(f64::INFINITY, &move |t| input.inputs(t))], times)
}

/// The same for inputs given piece by piece: `(end, input)` holds up to `end`; the solver
/// lands on each end and is told of the discontinuity there.
fn reference_theta_of(pieces: &[(f64, &dyn Fn(f64) -> Inputs)], times: &[f64]) -> Vec<f64> {
    let model = StanceModel::new(Params::default());
    let x0 = model.equilibrium().unwrap().state(0.0, 0.0);
    let options = SolverOptions { rtol: 1e-11, atol: 1e-14, ..SolverOptions::default() };
    let mut solver = Solver::new(0.0, x0, 1.0, options);
    let mut piece = 0;
    let mut out = Vec::new();
    for &t in times {
        while pieces[piece].0 < t - 1e-12 {
            let (end, input) = pieces[piece];
            solver.solve_to(&Driven { model: &model, input }, end).unwrap();
            solver.mark_discontinuity(end);
            piece += 1;
        }
        solver.solve_to(&Driven { model: &model, input: pieces[piece].1 }, t).unwrap();
        out.push(solver.x()[THETA]);
    }
    out
}

fn set_derivative(fmu: &Fmu, name: &str, order: i32, value: f64) -> fmi2Status {
    unsafe { fmi2SetRealInputDerivatives(fmu.c, &vr(name), 1, &order, &value) }
}

fn get_derivative(fmu: &Fmu, name: &str, order: i32) -> (fmi2Status, f64) {
    let mut value = f64::NAN;
    let status = unsafe { fmi2GetRealOutputDerivatives(fmu.c, &vr(name), 1, &order, &mut value) };
    (status, value)
}

fn derivative(fmu: &Fmu, name: &str, order: i32) -> f64 {
    let (status, value) = get_derivative(fmu, name, order);
    assert_eq!(status, fmi2Status::fmi2OK, "d^{order} {name}/dt^{order}: {:?}", fmu.entries());
    value
}

fn started(name: &str, tolerance: f64) -> Fmu {
    let fmu = Fmu::new(name);
    assert_eq!(fmu.setup(tolerance, None), fmi2Status::fmi2OK);
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    assert_eq!(fmu.exit(), fmi2Status::fmi2OK);
    fmu
}

const INPUT: Polynomials = Polynomials { m: [2.0, 5.0, -3.0], du_ta: [0.0, 0.02] };
const H: f64 = 0.05;
const N: usize = 40;

fn times() -> Vec<f64> {
    (1..=N).map(|k| k as f64 * H).collect()
}

/// max |theta_fmu - theta_reference| over the communication points.
fn max_error(thetas: &[f64], reference: &[f64]) -> f64 {
    thetas.iter().zip(reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
}

#[test]
fn polynomial_inputs_given_once_are_followed_between_communication_points() {
    // Given before initialization, never touched again: the polynomials go on.
    let fmu = Fmu::new("polynomial once");
    assert_eq!(fmu.set("M_ext", INPUT.m[0]), fmi2Status::fmi2OK);
    assert_eq!(set_derivative(&fmu, "M_ext", 1, INPUT.m[1]), fmi2Status::fmi2OK);
    assert_eq!(set_derivative(&fmu, "M_ext", 2, INPUT.m[2]), fmi2Status::fmi2OK);
    assert_eq!(set_derivative(&fmu, "du_ta", 1, INPUT.du_ta[1]), fmi2Status::fmi2OK);
    assert_eq!(fmu.setup(1e-10, None), fmi2Status::fmi2OK);
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    assert_eq!(fmu.exit(), fmi2Status::fmi2OK);
    let mut thetas = Vec::new();
    for (k, &t) in times().iter().enumerate() {
        assert_eq!(fmu.step(k as f64 * H, H), fmi2Status::fmi2OK, "{:?}", fmu.entries());
        thetas.push(fmu.get("theta"));
        // fmi2GetReal of an input: its value now, on the polynomial.
        let expected = INPUT.inputs(t);
        assert!((fmu.get("M_ext") - expected.m_ext).abs() < 1e-12, "M_ext at {t}");
        assert!((fmu.get("du_ta") - expected.du_ta).abs() < 1e-15, "du_ta at {t}");
    }
    let reference = reference_theta(INPUT, &times());
    let peak = reference.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let error = max_error(&thetas, &reference);
    eprintln!("polynomial inputs given once: max |theta error| = {error:.3e} rad (peak {peak:.3e} rad)");
    assert!(peak > 1e-3, "the input moves the body");
    assert!(error < 1e-8, "{error:e}");

    // The same polynomials sampled and held at the communication points (what an FMU
    // without input derivatives gets) are far off: the test can tell the two apart.
    let held = started("held", 1e-10);
    let mut held_thetas = Vec::new();
    for k in 0..N {
        let t = k as f64 * H;
        let at = INPUT.inputs(t);
        assert_eq!(held.set("M_ext", at.m_ext), fmi2Status::fmi2OK);
        assert_eq!(held.set("du_ta", at.du_ta), fmi2Status::fmi2OK);
        assert_eq!(held.step(t, H), fmi2Status::fmi2OK);
        held_thetas.push(held.get("theta"));
    }
    let held_error = max_error(&held_thetas, &reference);
    eprintln!("the same inputs held over each step: max |theta error| = {held_error:.3e} rad");
    assert!(held_error > 1e4 * error.max(1e-12), "{held_error:e} vs {error:e}");
}

#[test]
fn polynomial_inputs_set_anew_at_every_point_in_either_call_order() {
    // A master that sends value and derivatives at every communication point (each a
    // change at that point for the solver), in the two call orders.
    let reference = reference_theta(INPUT, &times());
    for values_first in [true, false] {
        let fmu = started("polynomial every step", 1e-10);
        let mut thetas = Vec::new();
        for k in 0..N {
            let t = k as f64 * H;
            let (u, m1, m2) = (INPUT.inputs(t), INPUT.m[1] + INPUT.m[2] * t, INPUT.m[2]);
            let set_values = || {
                assert_eq!(fmu.set("M_ext", u.m_ext), fmi2Status::fmi2OK);
                assert_eq!(fmu.set("du_ta", u.du_ta), fmi2Status::fmi2OK);
            };
            if values_first {
                set_values();
            }
            let vrs = [vr("M_ext"), vr("M_ext"), vr("du_ta")];
            let (orders, values) = ([1, 2, 1], [m1, m2, INPUT.du_ta[1]]);
            assert_eq!(unsafe { fmi2SetRealInputDerivatives(fmu.c, vrs.as_ptr(), 3, orders.as_ptr(), values.as_ptr()) }, fmi2Status::fmi2OK);
            if !values_first {
                set_values();
            }
            assert_eq!(fmu.step(t, H), fmi2Status::fmi2OK);
            thetas.push(fmu.get("theta"));
        }
        let error = max_error(&thetas, &reference);
        eprintln!("set at every point (values first: {values_first}): max |theta error| = {error:.3e} rad");
        assert!(error < 1e-8, "values first {values_first}: {error:e}");
    }
}

#[test]
fn a_new_value_and_slope_at_a_point_the_solver_has_passed_is_a_discontinuity_there() {
    // A push on M_p sets the body moving; with the inputs then held the solver steps past
    // the 10 ms communication points. At 0.52 s the master starts M_ext with a value and a
    // slope, a jump and a kink there: the solver must go back to 0.52 s (it would otherwise
    // integrate the stretch it had passed with the old input: an error of ~1e-7 rad).
    let h = 0.01;
    let (t_kink, start, slope) = (0.52, 2.0, 20.0);
    let fmu = started("kink", 1e-10);
    let n = 150;
    let mut thetas = Vec::new();
    for k in 0..n {
        let t = k as f64 * h;
        let push = if (0.1 - 1e-9..0.2 - 1e-9).contains(&t) { 10.0 } else { 0.0 };
        assert_eq!(fmu.set("M_p", push), fmi2Status::fmi2OK);
        if k == 52 {
            assert_eq!(fmu.set("M_ext", start), fmi2Status::fmi2OK);
            assert_eq!(set_derivative(&fmu, "M_ext", 1, slope), fmi2Status::fmi2OK);
        }
        assert_eq!(fmu.step(t, h), fmi2Status::fmi2OK);
        thetas.push(fmu.get("theta"));
    }
    let rest = |_: f64| Inputs::default();
    let push = |_: f64| Inputs { m_p: 10.0, ..Inputs::default() };
    let ramp = move |t: f64| Inputs { m_ext: start + slope * (t - t_kink), ..Inputs::default() };
    let times: Vec<f64> = (1..=n).map(|k| k as f64 * h).collect();
    let pieces: [(f64, &dyn Fn(f64) -> Inputs); 4] = [(0.1, &rest), (0.2, &push), (t_kink, &rest), (f64::INFINITY, &ramp)];
    let reference = reference_theta_of(&pieces, &times);
    let error = max_error(&thetas, &reference);
    eprintln!("value and slope set at a passed point: max |theta error| = {error:.3e} rad (2.8e-7 without the rollback)");
    assert!(error < 1e-8, "{error:e}");
}

#[test]
fn a_value_set_at_a_later_point_holds_the_input_and_state_snapshots_keep_the_polynomial() {
    let fmu = started("reset", 1e-8);
    assert_eq!(set_derivative(&fmu, "M_ext", 1, 4.0), fmi2Status::fmi2OK);
    assert_eq!(fmu.step(0.0, 0.5), fmi2Status::fmi2OK);
    assert!((fmu.get("M_ext") - 2.0).abs() < 1e-12, "4 N.m/s for 0.5 s");
    let snapshot = fmu.get_state();
    // A new value, no derivative: held from here.
    assert_eq!(fmu.set("M_ext", 1.0), fmi2Status::fmi2OK);
    assert_eq!(fmu.step(0.5, 0.5), fmi2Status::fmi2OK);
    assert_eq!(fmu.get("M_ext"), 1.0);
    // Back to the snapshot: the ramp is part of the FMU state.
    assert_eq!(fmu.set_state(snapshot), fmi2Status::fmi2OK);
    assert_eq!(fmu.step(0.5, 0.5), fmi2Status::fmi2OK);
    assert!((fmu.get("M_ext") - 4.0).abs() < 1e-12, "the restored ramp goes on: {}", fmu.get("M_ext"));
    fmu.free_state(snapshot);
    // A derivative alone at a later point keeps the value continuous.
    assert_eq!(set_derivative(&fmu, "M_ext", 1, -2.0), fmi2Status::fmi2OK);
    assert_eq!(fmu.step(1.0, 0.5), fmi2Status::fmi2OK);
    assert!((fmu.get("M_ext") - 3.0).abs() < 1e-12, "{}", fmu.get("M_ext"));
}

/// The state `x` of the model from the FMU's outputs (CE lengths back to l_m0 units).
fn state_of(fmu: &Fmu) -> [f64; 6] {
    let l_m0 = Params::default().l_m0;
    [fmu.get("a_ta"), fmu.get("a_sol"), fmu.get("l_ce_ta") / l_m0, fmu.get("l_ce_sol") / l_m0, fmu.get("theta"), fmu.get("omega")]
}

#[test]
fn output_derivatives_are_the_models_and_agree_with_the_trajectory() {
    // Force feedback so that the delayed argument matters in more ways.
    check_output_derivatives(0.05, 2e-5);
}

#[test]
fn output_derivatives_without_delay_are_the_models_too() {
    // tau = 0: the delayed state is the state, its derivative x' itself.
    check_output_derivatives(0.0, 0.0);
}

/// A 10 N.m push at t = 0.2 s for 0.1 s, then free motion; outputs and their derivatives
/// every millisecond, compared at points of the free motion.
fn check_output_derivatives(tau: f64, kf: f64) {
    let h = 1e-3;
    let fmu = Fmu::new("output derivatives");
    assert_eq!(fmu.set("kf", kf), fmi2Status::fmi2OK);
    assert_eq!(fmu.set("tau", tau), fmi2Status::fmi2OK);
    assert_eq!(fmu.setup(1e-10, None), fmi2Status::fmi2OK);
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    assert_eq!(fmu.exit(), fmi2Status::fmi2OK);
    let mut params = Params::default();
    (params.kf, params.tau) = (kf, tau);
    let model = StanceModel::new(params);
    let tau_steps = (model.params.tau / h).round() as usize;
    let (mut states, mut values, mut firsts, mut seconds) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let n = 600;
    let read = |fmu: &Fmu| -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        (
            OUTPUTS.iter().map(|o| fmu.get(o)).collect(),
            OUTPUTS.iter().map(|o| derivative(fmu, o, 1)).collect(),
            OUTPUTS.iter().map(|o| derivative(fmu, o, 2)).collect(),
        )
    };
    let (v, d1, d2) = read(&fmu);
    // At the upright equilibrium (found by Newton to rounding) every derivative vanishes.
    assert!(d1.iter().chain(&d2).all(|d| d.abs() < 1e-8), "at rest every derivative is zero: {d1:?} {d2:?}");
    states.push(state_of(&fmu));
    (values.push(v), firsts.push(d1), seconds.push(d2));
    for k in 0..n {
        let t = k as f64 * h;
        let push = if (0.2 - 1e-9..0.3 - 1e-9).contains(&t) { 10.0 } else { 0.0 };
        assert_eq!(fmu.set("M_p", push), fmi2Status::fmi2OK);
        assert_eq!(fmu.step(t, h), fmi2Status::fmi2OK);
        states.push(state_of(&fmu));
        let (v, d1, d2) = read(&fmu);
        (values.push(v), firsts.push(d1), seconds.push(d2));
    }
    let mut worst_exact = 0.0f64;
    let (mut worst_first, mut worst_second) = ([0.0f64; 9], [0.0f64; 9]);
    // Points in the free motion after the push, away from the breaking points
    // 0.3 + k tau, where x'' jumps.
    for k in (400..590).step_by(7) {
        let t = k as f64 * h;
        // x' from the model at the reported state and the state reported tau earlier
        // (the FMU's dense output there), the inputs being zero now.
        let dx = model.rhs(&states[k], &states[k - tau_steps], &Inputs::default());
        let l_m0 = model.params.l_m0;
        let exact = [dx[4], dx[5], dx[0], dx[1], dx[2] * l_m0, dx[3] * l_m0];
        for (i, e) in exact.iter().enumerate() {
            let scale = exact[i].abs().max(1e-3 * firsts[k][i].abs()).max(1e-12);
            worst_exact = worst_exact.max((firsts[k][i] - e).abs() / scale);
        }
        // Exact identities: theta' = omega, theta'' = omega'.
        assert_eq!(firsts[k][0], values[k][1], "theta' = omega at {t}");
        assert_eq!(seconds[k][0], firsts[k][1], "theta'' = omega' at {t}");
        // Central differences of the trajectory and of the first derivatives.
        for i in 0..9 {
            let fd1 = (values[k + 1][i] - values[k - 1][i]) / (2.0 * h);
            let fd2 = (firsts[k + 1][i] - firsts[k - 1][i]) / (2.0 * h);
            let s1 = firsts[400..590].iter().fold(0.0f64, |m, d| m.max(d[i].abs()));
            let s2 = seconds[400..590].iter().fold(0.0f64, |m, d| m.max(d[i].abs()));
            worst_first[i] = worst_first[i].max((firsts[k][i] - fd1).abs() / s1);
            worst_second[i] = worst_second[i].max((seconds[k][i] - fd2).abs() / s2);
        }
    }
    eprintln!("tau = {tau}, kf = {kf}: x' vs the model's rhs: worst relative difference {worst_exact:.2e}");
    let show = |w: &[f64; 9]| OUTPUTS.iter().zip(w).map(|(o, e)| format!("{o} {e:.1e}")).collect::<Vec<_>>().join(", ");
    eprintln!("first derivatives vs central differences of the outputs (relative to their range): {}", show(&worst_first));
    eprintln!("second derivatives vs central differences of the first (relative to their range): {}", show(&worst_second));
    assert!(worst_exact < 1e-9, "{worst_exact:e}");
    // A central difference at h = 1 ms is off by h^2/6 times the next derivative: up to
    // ~1e-4 of the range here (measured); a missing term of a derivative is off by O(1)
    // (leaving out the delayed state's derivative makes a'' wrong by 110 %).
    for i in 0..9 {
        assert!(worst_first[i] < 5e-4, "{}: {:e}", OUTPUTS[i], worst_first[i]);
        assert!(worst_second[i] < 2e-3, "{}: {:e}", OUTPUTS[i], worst_second[i]);
    }
    // M_mus' is the forces' combination (chain rule through the same expressions).
    let k = 450;
    let n_r = model.params.n_legs * model.params.r;
    assert!((firsts[k][8] - (firsts[k][6] - firsts[k][7]) * n_r).abs() <= 1e-9 * firsts[k][8].abs());
}

#[test]
fn the_input_moment_enters_the_second_derivative_of_omega() {
    // At rest with M_ext = 0 and M_ext' = b: omega' = c11 M_ext = 0 but omega'' = c11 b.
    let fmu = started("omega''", 1e-8);
    let c11 = Params::default().constants().c11;
    assert_eq!(set_derivative(&fmu, "M_ext", 1, 3.0), fmi2Status::fmi2OK);
    assert_eq!(derivative(&fmu, "omega", 1), 0.0);
    let second = derivative(&fmu, "omega", 2);
    assert!((second - 3.0 * c11).abs() <= 1e-12 * (3.0 * c11).abs(), "{second} vs {}", 3.0 * c11);
}

#[test]
fn a_neural_input_ramp_enters_the_second_derivative_of_the_activation() {
    // At rest e = a, and a' = (e - a) / tau_act(e - a) with tau_act(0) = (tau_ac + tau_da)/2
    // (the smoothed switch is 1/2 at 0): so a'' = du' / tau_act(0), the other muscle's and
    // every other output's second derivative zero.
    let fmu = started("a''", 1e-8);
    assert_eq!(set_derivative(&fmu, "du_ta", 1, 0.1), fmi2Status::fmi2OK);
    let p = Params::default();
    let expected = 0.1 / (0.5 * (p.tau_ac + p.tau_da));
    let second = derivative(&fmu, "a_ta", 2);
    assert!((second - expected).abs() <= 1e-12 * expected, "{second} vs {expected}");
    assert!(derivative(&fmu, "a_ta", 1).abs() < 1e-8);
    for name in ["a_sol", "theta", "omega", "l_ce_ta", "F_ta"] {
        assert!(derivative(&fmu, name, 2).abs() < 1e-8, "{name}");
    }
}

#[test]
fn bad_derivative_calls_are_refused_with_a_reason_and_change_nothing() {
    let fmu = started("bad calls", 1e-8);
    assert_eq!(fmu.step(0.0, 0.1), fmi2Status::fmi2OK);
    let before = fmu.snapshot_bytes();
    let cases: [(&str, i32, f64, &str); 9] = [
        ("M_ext", 0, 1.0, "derivative order 0 of M_ext is out of range: 1 to 2"),
        ("M_ext", 3, 1.0, "derivative order 3 of M_ext is out of range"),
        ("M_p", 1, 1.0, "is a discrete input, held between communication points"),
        ("du_sol", -1, 1.0, "derivative order -1 of du_sol"),
        ("M_ext", 1, f64::NAN, "M_ext = NaN is not a finite number"),
        ("du_ta", 2, f64::INFINITY, "du_ta = inf is not a finite number"),
        ("theta", 1, 1.0, "theta (value reference"),
        ("kp", 1, 1.0, "is not an input"),
        ("lambda_re", 1, 1.0, "is not an input"),
    ];
    for (name, order, value, needle) in cases {
        fmu.clear_log();
        assert_eq!(set_derivative(&fmu, name, order, value), fmi2Status::fmi2Error, "{name} {order} {value}");
        fmu.assert_logged(fmi2Status::fmi2Error, &["fmi2SetRealInputDerivatives", needle]);
    }
    // All or nothing: a good entry before a bad one is not applied.
    let (vrs, orders, values) = ([vr("M_ext"), vr("du_ta")], [1, 5], [2.0, 0.1]);
    assert_eq!(unsafe { fmi2SetRealInputDerivatives(fmu.c, vrs.as_ptr(), 2, orders.as_ptr(), values.as_ptr()) }, fmi2Status::fmi2Error);
    assert_eq!(unsafe { fmi2SetRealInputDerivatives(fmu.c, &9999, 1, &1, &1.0) }, fmi2Status::fmi2Error);
    fmu.assert_logged(fmi2Status::fmi2Error, &["unknown value reference 9999"]);
    for (name, order, needle) in [
        ("theta", 0, "derivative order 0 of theta is out of range: 1 to 2"),
        ("F_ta", 3, "derivative order 3 of F_ta"),
        ("M_ext", 1, "is not an output"),
        ("kp", 1, "is not an output"),
        ("K_ankle", 1, "is not an output"),
    ] {
        fmu.clear_log();
        assert_eq!(get_derivative(&fmu, name, order).0, fmi2Status::fmi2Error, "{name} {order}");
        fmu.assert_logged(fmi2Status::fmi2Error, &["fmi2GetRealOutputDerivatives", needle]);
    }
    assert_eq!(fmu.state_name(), "stepComplete", "refused calls keep the state");
    assert_eq!(fmu.snapshot_bytes(), before, "refused calls change nothing");
    assert_eq!(fmu.step(0.1, 0.1), fmi2Status::fmi2OK);

    // Before the first step there are no output derivatives to read (the standard's table).
    let early = Fmu::new("early");
    assert_eq!(early.setup(1e-6, None), fmi2Status::fmi2OK);
    assert_eq!(early.enter(), fmi2Status::fmi2OK);
    assert_eq!(get_derivative(&early, "theta", 1).0, fmi2Status::fmi2Error);
    early.assert_logged(fmi2Status::fmi2Error, &["fmi2GetRealOutputDerivatives: illegal call sequence in state initializationMode"]);
    // Input derivatives may be set in initialization mode, like fmi2SetReal.
    assert_eq!(set_derivative(&early, "M_ext", 1, 1.0), fmi2Status::fmi2OK);
}

#[test]
fn inputs_given_before_initialization_are_the_inputs_at_the_start_time() {
    // Set before fmi2SetupExperiment names a start time of 5 s, and in initialization
    // mode: all of it describes the start, whatever the order.
    let fmu = Fmu::new("start at 5");
    assert_eq!(set_derivative(&fmu, "M_ext", 1, 2.0), fmi2Status::fmi2OK);
    assert_eq!(unsafe { fmi2SetupExperiment(fmu.c, fmi2True, 1e-8, 5.0, fmi2False, 0.0) }, fmi2Status::fmi2OK);
    assert_eq!(fmu.enter(), fmi2Status::fmi2OK);
    assert_eq!(fmu.get("M_ext"), 0.0, "no ramp before the start");
    assert_eq!(fmu.set("M_ext", 1.0), fmi2Status::fmi2OK);
    assert_eq!(fmu.get("M_ext"), 1.0, "in initialization mode: the value for the start");
    assert_eq!(fmu.exit(), fmi2Status::fmi2OK);
    assert_eq!(fmu.get("M_ext"), 1.0);
    // A value set again at the start point keeps the derivative set for it.
    assert_eq!(fmu.set("M_ext", 1.5), fmi2Status::fmi2OK);
    assert_eq!(fmu.step(5.0, 0.5), fmi2Status::fmi2OK);
    assert!((fmu.get("M_ext") - 2.5).abs() < 1e-12, "{}", fmu.get("M_ext"));
}
