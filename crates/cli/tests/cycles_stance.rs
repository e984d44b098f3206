//! Limit cycles of the stance model: collocation against an independent simulation (the
//! DDE integrator), the branch at the Hopf point against the characteristic roots, the CLI.

use reflex_analysis::cycles::normal_form::first_lyapunov_coefficient;
use reflex_analysis::cycles::stance::{analyse_orbit, find_hopf, hopf_normal_form, StanceCycleSystem, settle, stance_continuation_options, stance_branch, summarise, CycleParameter, OrbitOptions, SettleOptions};
use reflex_analysis::cycles::{CycleBifurcation, PeriodicOrbit};
use reflex_model::{Params, StanceModel, N_STATES};
use std::process::Command;

fn clonus_params(a_min: f64) -> Params {
    Params { kp: 300.0, kv: 20.0, a_min, ..Params::default() }
}

#[test]
fn collocation_orbit_agrees_with_the_settled_simulation_in_region_iv() {
    let params = clonus_params(1e-3);
    let settled = settle(&params, &SettleOptions::default(), 2000).expect("oscillates");
    assert!(settled.period_spread < 1e-4 && settled.amplitude_drift < 1e-3, "not settled: {settled:?}");
    // The guess is the simulated period; collocation refines it on its own equations.
    let options = OrbitOptions::default();
    let guess = PeriodicOrbit::from_samples(N_STATES, &settled.samples, settled.period, options.intervals, options.degree);
    let cycle = analyse_orbit(&params, &guess, &options).expect("collocation converges");
    let s = &cycle.summary;
    assert!((s.period / settled.period - 1.0).abs() < 1e-3, "period: collocation {} s, simulation {} s", s.period, settled.period);
    assert!((s.theta_amplitude_deg / settled.theta_amplitude_deg - 1.0).abs() < 1e-2, "amplitude: collocation {} deg, simulation {} deg", s.theta_amplitude_deg, settled.theta_amplitude_deg);
    // Symmetric clonus: the swing is the same forward and backward.
    assert!((s.theta_max_deg + s.theta_min_deg).abs() < 1e-2 * s.theta_amplitude_deg);
    assert!(cycle.residual < 1e-8, "residual {}", cycle.residual);
    assert!(s.peak_force_ta.is_finite() && s.peak_force_ta > 840.0);
}

#[test]
fn activation_floor_used_for_cycles_barely_moves_the_simulated_orbit() {
    // The cycles use a_min = 1e-3 (docs/cycles.md); the model default is 1e-5.
    let coarse = settle(&clonus_params(1e-3), &SettleOptions::default(), 200).expect("oscillates");
    let fine = settle(&clonus_params(1e-5), &SettleOptions::default(), 200).expect("oscillates");
    assert!((coarse.period / fine.period - 1.0).abs() < 2e-3, "{} vs {}", coarse.period, fine.period);
    assert!((coarse.theta_amplitude_deg / fine.theta_amplitude_deg - 1.0).abs() < 1e-2);
}

#[test]
fn branch_starts_at_the_hopf_point_with_an_exact_trivial_multiplier() {
    let params = Params { kv: 20.0, a_min: 1e-3, ..Params::default() };
    let hopf = find_hopf(&params, CycleParameter::Kp, 20.0, 400.0).expect("Hopf point");
    let options = stance_continuation_options(CycleParameter::Kp, hopf.param, 400.0, 16);
    let (hopf, branch) = stance_branch(&params, CycleParameter::Kp, 20.0, 400.0, Some(options)).expect("branch");
    assert!(branch.points.len() == 16, "{}", branch.stop_reason);
    let model = StanceModel::new(params.clone());
    let first = &branch.points[0];
    let hopf_period = 2.0 * std::f64::consts::PI / hopf.omega;
    assert!((first.orbit.period / hopf_period - 1.0).abs() < 1e-3, "first period {} vs 2 pi / omega = {hopf_period}", first.orbit.period);
    assert!((first.param / hopf.param - 1.0).abs() < 1e-2);
    for point in branch.points.iter().take(6) {
        let s = summarise(&model, &point.orbit);
        let f = point.floquet.as_ref().expect("multipliers");
        assert!(s.theta_amplitude_deg < 0.05, "small orbit expected, got {} deg", s.theta_amplitude_deg);
        assert!(f.trivial_distance < 1e-6, "kp {}: trivial multiplier {:?}", point.param, f.trivial);
    }
    // Within the smoothing scale the branch bends back (locally subcritical, unstable orbits)
    // and turns at a fold of cycles, where a real multiplier crosses +1.
    assert!(branch.points[0].param < hopf.param);
    assert!(!branch.points[0].floquet.as_ref().unwrap().stable());
    let fold = branch.events.iter().find(|e| e.kind == CycleBifurcation::FoldOfCycles).expect("fold of cycles detected");
    assert!((fold.multiplier.re - 1.0).abs() < 0.05 && fold.multiplier.im == 0.0, "{fold:?}");
    assert!(fold.unstable_before == 1 && fold.unstable_after == 0);
    // The first Lyapunov coefficient, from the normal form at the Hopf point alone, must
    // agree with the direction of the branch (locally subcritical), and be converged in its
    // finite-difference step.
    let nf = hopf_normal_form(&params, CycleParameter::Kp, &hopf).expect("normal form");
    assert!(nf.l1 > 0.0, "{nf:?}");
    let system = StanceCycleSystem::new(&Params { kp: hopf.param, ..params.clone() }).unwrap();
    let coarse = first_lyapunov_coefficient(&system, &hopf.equilibrium, hopf.omega, 1e-5).unwrap();
    assert!((coarse.l1 / nf.l1 - 1.0).abs() < 1e-2, "{} vs {}", coarse.l1, nf.l1);
}

fn cli(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_reflex-stance")).args(args).output().expect("runs");
    (out.status.success(), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

#[test]
fn cli_cycle_json_reports_a_finite_orbit_matching_its_simulation() {
    let (ok, stdout, stderr) = cli(&["cycle", "--kp", "300", "--kv", "20", "--json"]);
    assert!(ok, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("JSON");
    let period = v["period_s"].as_f64().unwrap();
    let sim = v["simulation"]["period_s"].as_f64().unwrap();
    assert!((period / sim - 1.0).abs() < 1e-3);
    assert!((v["frequency_hz"].as_f64().unwrap() * period - 1.0).abs() < 1e-12);
    for key in ["theta_amplitude_deg", "peak_force_ta_n", "peak_force_sol_n", "trivial_distance", "residual"] {
        assert!(v[key].as_f64().is_some_and(f64::is_finite), "{key}: {}", v[key]);
    }
    assert!(v["multipliers"].as_array().is_some_and(|m| !m.is_empty()));
    assert!(v["stable"].is_boolean() || v["stable"].is_null());
}

#[test]
fn cli_cycle_refuses_a_stable_posture_and_bad_input_with_a_message() {
    let (ok, _, stderr) = cli(&["cycle", "--kp", "50", "--kv", "10", "--duration", "5"]);
    assert!(!ok);
    assert!(stderr.contains("stable"), "{stderr}");
    let (ok, _, stderr) = cli(&["cycle", "--kp", "nan"]);
    assert!(!ok && stderr.contains("--kp"), "{stderr}");
    let (ok, _, stderr) = cli(&["cycle-branch", "--kv", "20"]);
    assert!(!ok && stderr.contains("--kp-to"), "{stderr}");
    let (ok, _, stderr) = cli(&["cycle", "--degree", "9"]);
    assert!(!ok && stderr.contains("--degree"), "{stderr}");
}

#[test]
fn cli_cycle_map_reports_region_iv_cycles_matching_simulation() {
    let dir = std::env::temp_dir().join(format!("cycle_map_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("map.svg");
    let (ok, stdout, stderr) = cli(&["cycle-map", "--kv-from", "20", "--kv-steps", "1", "--kp-to", "300", "--kp-steps", "2", "--json", "-o", svg.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("JSON");
    let points = v["points"].as_array().expect("points");
    assert_eq!(points.len(), 2, "{points:?}");
    assert!(v["hopf_curve"].as_array().is_some_and(|c| c.len() > 10));
    let first = &points[0];
    assert_eq!(first["kp"].as_f64(), Some(300.0));
    assert_eq!(first["start"], "simulation");
    assert!(points[1]["start"] == "neighbour" || points[1]["start"] == "simulation");
    // Independent: the settled simulation at the map's second point.
    let kp = points[1]["kp"].as_f64().unwrap();
    let settled = settle(&Params { kp, kv: 20.0, a_min: 1e-3, ..Params::default() }, &SettleOptions::default(), 200).expect("oscillates");
    let f = points[1]["frequency_hz"].as_f64().unwrap();
    assert!((f * settled.period - 1.0).abs() < 2e-3, "map {f} Hz vs simulated {} Hz", 1.0 / settled.period);
    for p in points {
        assert_eq!(p["stable"], true, "{p}");
        assert!(p["trivial_distance"].as_f64().unwrap() < 1e-4, "{p}");
    }
    let text = std::fs::read_to_string(&svg).expect("svg written");
    assert!(text.contains("<svg") && text.contains("Clonus"));
    let (ok, _, stderr) = cli(&["cycle-map", "--kv-from", "30", "--kv-to", "20"]);
    assert!(!ok && stderr.contains("--kv-from"), "{stderr}");
}
