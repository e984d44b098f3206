//! The adaptive mesh on the stance clonus orbits, checked against independent computations:
//! the Floquet multipliers against the decay of a perturbation in the native simulation, the
//! branch continued from the Hopf point against the orbit started from a simulation at the
//! same gains, and the trivial multiplier against its exact value 1.

use reflex_analysis::cycles::stance::{cycle_from_simulation, stance_branch, stance_continuation_options, summarise, CycleParameter, OrbitOptions, SettleOptions};
use reflex_model::rhs::THETA;
use reflex_model::{Inputs, Params, StanceModel};
use reflex_sim::simulation::{Simulation, SimulationSettings};

/// Upward zero crossings of theta (linear interpolation) from a simulation sampled every
/// `step` seconds over `[t0, t1]`.
fn upward_crossings(sim: &mut Simulation, t0: f64, t1: f64, step: f64) -> Vec<f64> {
    let mut crossings = Vec::new();
    let (mut t_prev, mut th_prev) = (sim.time(), sim.state()[THETA]);
    let mut t = t0;
    while t < t1 {
        t += step;
        sim.advance(t).expect("simulation advances");
        let th = sim.state()[THETA];
        if th_prev < 0.0 && th >= 0.0 {
            crossings.push(t_prev + (t - t_prev) * (-th_prev) / (th - th_prev));
        }
        t_prev = t;
        th_prev = th;
    }
    crossings
}

#[test]
fn dominant_multiplier_matches_the_decay_of_a_perturbation_in_simulation() {
    // kp = 200, kv = 20, the model's a_min = 1e-5: a stable clonus of 3.5 deg.
    let params = Params { kp: 200.0, kv: 20.0, ..Params::default() };
    let (cycle, _) = cycle_from_simulation(&params, &SettleOptions::default(), &OrbitOptions::default()).expect("orbit");
    let f = &cycle.floquet;
    assert!(f.trivial_distance < 1e-5, "trivial multiplier {:?}", f.trivial);
    assert!(f.stable(), "{:?}", f.multipliers);
    let mu = f.multipliers[0];
    assert!(mu.im.abs() < 1e-9 && mu.re > 0.0, "dominant multiplier {mu:?}");

    // Independent: settle, kick the ankle with a 20 ms moment pulse, and measure how the
    // period-to-period deviations die out. Differences of successive periods cancel the
    // settled period, and their ratio tends to the dominant multiplier.
    let mut sim = Simulation::new(Params { theta_0: 0.01, ..params.clone() }, SimulationSettings { rtol: 1e-9, ..SimulationSettings::default() }).expect("simulation");
    sim.advance(30.0).expect("settles");
    sim.set_inputs(Inputs { m_p: 20.0, ..Inputs::default() }).expect("input");
    sim.advance(30.02).expect("pulse");
    sim.set_inputs(Inputs::default()).expect("input");
    let crossings = upward_crossings(&mut sim, 30.02, 45.0, 2e-4);
    let periods: Vec<f64> = crossings.windows(2).map(|w| w[1] - w[0]).collect();
    let differences: Vec<f64> = periods.windows(2).map(|w| w[1] - w[0]).collect();
    // Skip the first periods (faster modes still present), use those still well above the
    // simulation's noise.
    let ratios: Vec<f64> = differences.windows(2).skip(2).take(6).map(|w| w[1] / w[0]).collect();
    assert!(differences[2].abs() > 1e-5, "perturbation too small: {differences:?}");
    let measured = ratios.iter().sum::<f64>() / ratios.len() as f64;
    let spread = ratios.iter().fold(0.0_f64, |a, r| a.max((r - measured).abs()));
    assert!(spread < 0.03, "ratios not settled: {ratios:?}");
    eprintln!("kp 200: Floquet {:.5}, simulation ratio {measured:.5} (ratios {ratios:?}), trivial {:.1e}", mu.re, f.trivial_distance);
    assert!((measured - mu.re).abs() < 5e-3, "simulation decay ratio {measured} (ratios {ratios:?}) vs Floquet multiplier {}", mu.re);
}

#[test]
fn large_saturating_orbit_has_a_resolved_trivial_multiplier_and_is_stable() {
    // kp = 300, kv = 20 at the model's a_min: 12 deg, the reflexes saturate for most of
    // each half period. On a uniform mesh the trivial multiplier was off by 0.5.
    let params = Params { kp: 300.0, kv: 20.0, ..Params::default() };
    let (cycle, settled) = cycle_from_simulation(&params, &SettleOptions::default(), &OrbitOptions::default()).expect("orbit");
    let f = &cycle.floquet;
    assert!(f.trivial_distance < 1e-4, "trivial multiplier {:?}", f.trivial);
    assert!(f.stable() && f.dominant_modulus() < 0.9, "{:?}", f.multipliers);
    let s = &cycle.summary;
    eprintln!("kp 300: T {} vs {} simulated, {} vs {} deg, trivial {:.1e}, mu {:?}", s.period, settled.period, s.theta_amplitude_deg, settled.theta_amplitude_deg, f.trivial_distance, f.multipliers[0]);
    assert!((s.period / settled.period - 1.0).abs() < 1e-4, "period: collocation {} s, simulation {} s", s.period, settled.period);
    assert!((s.theta_amplitude_deg / settled.theta_amplitude_deg - 1.0).abs() < 1e-3, "{} vs {} deg", s.theta_amplitude_deg, settled.theta_amplitude_deg);
}

#[test]
fn branch_from_the_hopf_point_reaches_the_orbit_started_from_simulation() {
    let params = Params { kv: 20.0, a_min: 1e-3, ..Params::default() };
    let mut options = stance_continuation_options(CycleParameter::Kp, 151.4, 310.0, 200);
    // The default mesh (150 intervals: the ~84 kinks of the large orbits fit), two remesh
    // passes per orbit and no multipliers (the branch's multipliers are checked near the Hopf
    // point in cycles_stance.rs).
    options.remesh_passes = 2;
    options.floquet_keep = 0;
    let (_, branch) = stance_branch(&params, CycleParameter::Kp, 20.0, 400.0, Some(options)).expect("branch");
    let last = branch.points.last().expect("orbits");
    assert!(last.param > 300.0, "branch stopped at kp = {}: {}", last.param, branch.stop_reason);
    // The branch orbit nearest kp = 300, against the orbit at the same kp started from a
    // settled simulation and corrected on its own.
    let near = branch.points.iter().filter(|p| p.param > 250.0).min_by(|a, b| (a.param - 300.0).abs().total_cmp(&(b.param - 300.0).abs())).expect("orbit near 300");
    let at = Params { kp: near.param, ..params.clone() };
    let (cycle, settled) = cycle_from_simulation(&at, &SettleOptions::default(), &OrbitOptions::default()).expect("orbit from simulation");
    let model = StanceModel::new(at.clone());
    let branch_summary = summarise(&model, &near.orbit);
    eprintln!("branch: {} orbits, kp {} T {} vs {} (collocation from simulation) vs {} simulated; {} vs {} deg", branch.points.len(), near.param, branch_summary.period, cycle.summary.period, settled.period, branch_summary.theta_amplitude_deg, settled.theta_amplitude_deg);
    assert!((branch_summary.period / cycle.summary.period - 1.0).abs() < 1e-5, "kp {}: branch T {} vs {}", near.param, branch_summary.period, cycle.summary.period);
    assert!((branch_summary.period / settled.period - 1.0).abs() < 2e-4, "branch T {} vs simulated {}", branch_summary.period, settled.period);
    assert!((branch_summary.theta_amplitude_deg / settled.theta_amplitude_deg - 1.0).abs() < 2e-3, "{} vs {} deg", branch_summary.theta_amplitude_deg, settled.theta_amplitude_deg);
}
