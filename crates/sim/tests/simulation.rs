//! The stance simulation (model + DDE solver) against independent references: the
//! jitcdde runs in resources/reference/, the characteristic root of the linearisation, and
//! its own invariants (rest stays rest, step-size independence, snapshots).

use nalgebra::{Complex, SMatrix};
use reflex_model::rhs::THETA;
use reflex_model::{Inputs, Params, StanceModel};
use reflex_sim::simulation::{Simulation, SimulationError, SimulationSettings};

fn params(edit: impl FnOnce(&mut Params)) -> Params {
    let mut p = Params::default();
    edit(&mut p);
    p
}

fn settings(rtol: f64) -> SimulationSettings {
    SimulationSettings { rtol, ..SimulationSettings::default() }
}

/// Runs a rectangular moment pulse and returns (time, theta) at every communication point.
fn pulse_run(p: Params, rtol: f64, step: f64, stop: f64, amplitude: f64, onset: f64, duration: f64) -> Vec<(f64, f64)> {
    let mut sim = Simulation::new(p, settings(rtol)).unwrap();
    let n = (stop / step).round() as usize;
    let mut out = vec![(0.0, sim.state()[THETA])];
    for k in 0..n {
        let t = k as f64 * step;
        let m_p = if t >= onset - 1e-12 && t < onset + duration - 1e-12 { amplitude } else { 0.0 };
        sim.set_inputs(Inputs { m_p, ..Inputs::default() }).unwrap();
        sim.advance((k + 1) as f64 * step).unwrap();
        out.push(((k + 1) as f64 * step, sim.state()[THETA]));
    }
    out
}

/// Rightmost root of det(lambda I - A0 - A1 exp(-lambda tau)) by Newton from a guess.
fn characteristic_root(model: &StanceModel, guess: Complex<f64>) -> Complex<f64> {
    let lin = model.linearize().unwrap();
    let det = |l: Complex<f64>| {
        let e = (-l * lin.tau).exp();
        let mut m = SMatrix::<Complex<f64>, 6, 6>::zeros();
        for i in 0..6 {
            for j in 0..6 {
                m[(i, j)] = -(Complex::new(lin.a0[(i, j)], 0.0) + lin.a1[(i, j)] * e);
            }
            m[(i, i)] += l;
        }
        m.determinant()
    };
    let mut l = guess;
    for _ in 0..50 {
        let h = 1e-7 * (1.0 + l.norm());
        let d = (det(l + h) - det(l - h)) / (2.0 * h);
        l -= det(l) / d;
    }
    l
}

#[test]
fn upright_rest_stays_at_rest() {
    let mut sim = Simulation::new(Params::default(), settings(1e-6)).unwrap();
    let x0 = sim.state();
    for k in 1..=1000 {
        sim.advance(k as f64 * 0.01).unwrap();
    }
    let x = sim.state();
    for i in 0..6 {
        assert!((x[i] - x0[i]).abs() < 1e-12, "state {i} drifted: {} -> {}", x0[i], x[i]);
    }
    assert_eq!(sim.time(), 10.0);
}

#[test]
fn free_oscillation_decays_at_the_rightmost_root() {
    for (kp, kv, tau, guess) in [(50.0, 10.0, 0.05, Complex::new(-1.46, 4.54)), (100.0, 20.0, 0.05, Complex::new(-1.0, 7.0))] {
        let p = params(|p| {
            p.kp = kp;
            p.kv = kv;
            p.tau = tau;
        });
        let root = characteristic_root(&StanceModel::new(p.clone()), guess);
        eprintln!("kp={kp} kv={kv}: root {root}");
        assert!(root.re < 0.0 && root.im > 0.0, "{root}");
        // A small push (linear regime), then fit the decay of the peaks and their spacing.
        let run = pulse_run(p, 1e-8, 1e-3, 8.0, 1.0, 0.5, 0.05);
        let tail: Vec<(f64, f64)> = run.into_iter().filter(|(t, _)| *t > 2.0).collect();
        let peaks: Vec<(f64, f64)> = tail
            .windows(3)
            .filter(|w| w[1].1.abs() > w[0].1.abs() && w[1].1.abs() >= w[2].1.abs() && w[1].1.abs() > 1e-12)
            .map(|w| (w[1].0, w[1].1.abs()))
            .collect();
        assert!(peaks.len() >= 4, "kp={kp}: only {} peaks", peaks.len());
        let (t0, a0) = peaks[0];
        let (t1, a1) = *peaks.last().unwrap();
        let decay = (a1 / a0).ln() / (t1 - t0);
        let half_periods = (peaks.len() - 1) as f64;
        let omega = std::f64::consts::PI * half_periods / (t1 - t0);
        assert!((decay - root.re).abs() < 0.03 * root.re.abs(), "kp={kp}: decay {decay} vs root {}", root.re);
        assert!((omega - root.im).abs() < 0.02 * root.im, "kp={kp}: frequency {omega} vs root {}", root.im);
    }
}

/// Reads a reference CSV: header row, then numbers.
fn read_reference(name: &str) -> Option<(Vec<String>, Vec<Vec<f64>>)> {
    let path = format!("{}/../../resources/reference/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines.next()?.split(',').map(|s| s.trim().to_string()).collect();
    let rows = lines.map(|l| l.split(',').map(|v| v.trim().parse().unwrap()).collect()).collect();
    Some((header, rows))
}

/// Largest |theta - theta_ref| over a reference CSV and the reference's peak |theta|.
fn worst_theta_error(name: &str, p: Params, rtol: f64, step: f64, stop: f64, amplitude: f64) -> (f64, f64) {
    let (header, rows) = read_reference(name).unwrap_or_else(|| panic!("resources/reference/{name} is part of the repository"));
    let col = |name: &str| header.iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    let (it, itheta) = (col("time"), col("theta"));
    let run = pulse_run(p, rtol, step, stop, amplitude, 1.0, 0.1);
    let peak = rows.iter().map(|r| r[itheta].abs()).fold(0.0, f64::max);
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for row in &rows {
        let k = (row[it] / step).round() as usize;
        let (t, theta) = run[k];
        assert!((t - row[it]).abs() < 1e-9);
        worst = worst.max((theta - row[itheta]).abs());
        compared += 1;
    }
    assert_eq!(compared, rows.len());
    eprintln!("{name}: max |theta - theta_jitcdde| = {worst:.2e} rad (peak {peak:.3e} rad) at rtol {rtol:e}");
    (worst, peak)
}

#[test]
fn pulse_matches_the_jitcdde_reference() {
    let (worst, peak) = worst_theta_error("pulse_kp50_kv10.csv", Params::default(), 1e-8, 1e-3, 10.0, 10.0);
    assert!(peak > 1e-3, "the reference pulse moves the body");
    assert!(worst < 1e-6 * peak, "max |theta - theta_jitcdde| = {worst:e} rad, peak {peak:e} rad");
}

#[test]
fn harder_cases_match_the_jitcdde_references() {
    // More co-contraction, positive force feedback and a longer delay; then a clonus-like
    // run beyond the Hopf curve where both muscles switch off every cycle.
    let beyond_paper = params(|p| {
        p.u = 0.15;
        p.kp = 60.0;
        p.kv = 16.0;
        p.kf = 2e-5;
        p.tau = 0.08;
    });
    let (worst, peak) = worst_theta_error("pulse_u015_kp60_kv16_kf2e-5_tau008.csv", beyond_paper, 1e-8, 2e-3, 6.0, 20.0);
    assert!(worst < 1e-6 * peak, "u=0.15 kf=2e-5 tau=0.08: max error {worst:e} rad, peak {peak:e} rad");
    let clonus = params(|p| {
        p.kp = 200.0;
        p.kv = 20.0;
    });
    let (worst, peak) = worst_theta_error("clonus_kp200_kv20.csv", clonus, 1e-9, 2e-3, 5.0, 20.0);
    assert!(worst < 1e-5 * peak, "clonus: max error {worst:e} rad, peak {peak:e} rad");
}

#[test]
fn communication_step_does_not_change_the_trajectory() {
    // Steps shorter and longer than tau = 50 ms; the pulse edges are on every grid.
    let fine = pulse_run(Params::default(), 1e-9, 1e-3, 4.0, 10.0, 1.0, 0.2);
    for step in [0.01, 0.1, 0.2] {
        let coarse = pulse_run(Params::default(), 1e-9, step, 4.0, 10.0, 1.0, 0.2);
        for &(t, theta) in &coarse {
            let k = (t / 1e-3).round() as usize;
            assert!((fine[k].1 - theta).abs() < 1e-6 * 0.02 + 1e-9, "step {step}: t={t} {theta} vs {}", fine[k].1);
        }
    }
}

#[test]
fn snapshot_continues_bit_identically() {
    let mut sim = Simulation::new(params(|p| p.kp = 80.0), settings(1e-6)).unwrap();
    sim.set_inputs(Inputs { m_p: 8.0, ..Inputs::default() }).unwrap();
    sim.advance(0.3).unwrap();
    sim.set_inputs(Inputs::default()).unwrap();
    sim.advance(1.234).unwrap();
    let mut copy = sim.clone();
    let json = serde_json::to_string(&sim).unwrap();
    let mut restored: Simulation = serde_json::from_str(&json).unwrap();
    for k in 1..=300 {
        let t = 1.234 + k as f64 * 0.01;
        sim.advance(t).unwrap();
        copy.advance(t).unwrap();
        restored.advance(t).unwrap();
        assert_eq!(sim.state(), copy.state());
        assert_eq!(sim.state(), restored.state());
    }
}

#[test]
fn raising_the_gains_beyond_the_hopf_curve_falls_or_oscillates_and_is_reported() {
    // kp = 1000, kv = 10 lies far beyond the Hopf curve: rightmost root 6.88 +- 12.31j.
    let mut sim = Simulation::new(params(|p| {
        p.kp = 1000.0;
        p.kv = 10.0;
    }), settings(1e-6))
    .unwrap();
    sim.set_inputs(Inputs { m_p: 1.0, ..Inputs::default() }).unwrap();
    sim.advance(0.05).unwrap();
    sim.set_inputs(Inputs::default()).unwrap();
    let mut fell = None;
    for k in 1..=2000 {
        match sim.advance(0.05 + k as f64 * 0.005) {
            Ok(()) => assert!(sim.state().iter().all(|v| v.is_finite())),
            Err(SimulationError::Fell { time, .. }) => {
                fell = Some(time);
                break;
            }
            Err(e) => panic!("{e}"),
        }
    }
    if let Some(time) = fell {
        assert!(sim.state()[THETA].abs() >= 0.5);
        // The time reported is the crossing of theta_fall on the dense output, not the end
        // of the step that passed it (|theta| would then overshoot by ~omega h ~ 1e-2 rad).
        let overshoot = sim.state()[THETA].abs() - 0.5;
        assert!(overshoot < 1e-9, "|theta| - theta_fall = {overshoot:e} rad at the reported fall time {time}");
        assert!(matches!(sim.advance(time + 1.0), Err(SimulationError::Fell { .. })), "a fallen body stays fallen");
    } else {
        // Otherwise it must have settled on a large oscillation, not at rest.
        assert!(sim.state()[THETA].abs() > 1e-3 || sim.state()[5].abs() > 1e-3);
    }
}

#[test]
fn tunable_gain_change_takes_effect_from_that_time_on() {
    let base = Params::default();
    let mut a = Simulation::new(base.clone(), settings(1e-7)).unwrap();
    let mut b = Simulation::new(base.clone(), settings(1e-7)).unwrap();
    for sim in [&mut a, &mut b] {
        sim.set_inputs(Inputs { m_p: 10.0, ..Inputs::default() }).unwrap();
        sim.advance(0.1).unwrap();
        sim.set_inputs(Inputs::default()).unwrap();
        sim.advance(1.0).unwrap();
    }
    assert_eq!(a.state(), b.state());
    b.set_params(params(|p| p.kp = 200.0)).unwrap();
    assert!(b.set_params(params(|p| p.mass = 70.0)).is_err(), "mass is fixed");
    assert!(b.set_params(params(|p| p.u = 1.5)).is_err());
    assert_eq!(b.params().kp, 200.0);
    a.advance(2.0).unwrap();
    b.advance(2.0).unwrap();
    assert!((a.state()[THETA] - b.state()[THETA]).abs() > 1e-6);
}

#[test]
fn bad_settings_and_inputs_are_refused_without_losing_state() {
    assert!(matches!(
        Simulation::new(params(|p| p.tau = 2.0), settings(1e-6)),
        Err(SimulationError::DelayTooLarge { .. })
    ));
    assert!(Simulation::new(Params::default(), settings(0.0)).is_err());
    assert!(Simulation::new(params(|p| p.u = -0.1), settings(1e-6)).is_err());
    let mut sim = Simulation::new(Params::default(), settings(1e-6)).unwrap();
    sim.advance(0.5).unwrap();
    let before = sim.state();
    assert!(sim.set_inputs(Inputs { m_p: f64::NAN, ..Inputs::default() }).is_err());
    assert_eq!(sim.inputs(), Inputs::default());
    assert!(sim.advance(0.4).is_err(), "stop time in the past");
    assert_eq!(sim.state(), before);
    sim.advance(0.6).unwrap();
}

#[test]
fn zero_delay_is_an_ode_and_still_integrates() {
    let run = pulse_run(params(|p| p.tau = 0.0), 1e-7, 1e-3, 3.0, 10.0, 0.5, 0.1);
    assert!(run.iter().all(|(_, th)| th.is_finite()));
    assert!(run.last().unwrap().1.abs() < 0.01);
}

#[test]
fn a_short_delay_costs_no_more_steps_than_the_dynamics_need() {
    // The undelayed model needs a handful of steps for 10 ms at rtol 1e-6 (tau = 0 below);
    // a delay of 1e-7 s changes the solution by ~1e-7 relative and should cost about as much.
    let run = |tau: f64| {
        let p = Params { tau, theta_0: 0.01, ..Params::default() };
        let mut sim = Simulation::new(p, SimulationSettings::default()).unwrap();
        for k in 1..=10 {
            sim.advance(k as f64 * 1e-3).unwrap();
        }
        (sim.solver_stats().steps, sim.state()[THETA])
    };
    let (steps_undelayed, theta_undelayed) = run(0.0);
    let (steps, theta) = run(1e-7);
    assert!((theta - theta_undelayed).abs() < 1e-8, "{theta} vs {theta_undelayed}");
    assert!(steps <= 20 * steps_undelayed.max(10), "{steps} steps at tau = 1e-7 s, {steps_undelayed} at tau = 0");
}
