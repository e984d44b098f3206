//! Parameter families of Sect. 3.3-3.5 against the paper's printed numbers, and the
//! `figures` command's output.

use reflex_analysis::figures::{fold_versus_u, u_for_constant_cocontraction, dominant_damping};
use reflex_analysis::hopf::{hopf_branch, SweepOptions};
use reflex_analysis::ReflexLoop;
use reflex_model::{Params, StanceModel};

#[path = "../../../tests/paper/mod.rs"]
mod paper;

fn fh_hz(params: Params) -> f64 {
    let b = hopf_branch(&params, &SweepOptions::default()).unwrap();
    b.fold_hopf.unwrap().omega / (2.0 * std::f64::consts::PI)
}

#[test]
fn no_length_feedback_needed_above_u_023() {
    // Fig. 9: "for u > 0.23 ... reflexive feedback is no longer necessary".
    let us: Vec<f64> = (1..=40).map(|i| 0.01 * i as f64).collect();
    let (curve, u_zero) = fold_versus_u(&Params::default(), &us).unwrap();
    assert!((u_zero - 0.23).abs() < 0.005, "u_zero = {u_zero}");
    // kp_min falls with co-contraction.
    assert!(curve.windows(2).all(|w| w[1].1 < w[0].1 + 1e-9), "{curve:?}");
    let at_zero = ReflexLoop::new(&Params { u: u_zero, ..Params::default() }).unwrap();
    assert!(at_zero.ankle_stiffness(0.0, 0.0).abs() < 1e-6 * 784.8);
}

#[test]
fn limit_cycle_frequencies_with_cocontraction_and_force_feedback() {
    // Sect. 3.3: up to 2.7 Hz for 20-30 % co-contraction, 2.8 Hz for 40 %.
    for (u, hz) in [(0.2, 2.7), (0.3, 2.7), (0.4, 2.8)] {
        let f = fh_hz(Params { u, ..Params::default() });
        assert!((f - hz).abs() < 0.06, "u = {u}: {f} Hz, paper {hz}");
    }
    // Sect. 3.4: up to 2.6 Hz for kf = -1e-5, 2.5 Hz for kf = 1e-5.
    for (kf, hz) in [(-1e-5, 2.6), (1e-5, 2.5)] {
        let f = fh_hz(Params { kf, ..Params::default() });
        assert!((f - hz).abs() < 0.06, "kf = {kf}: {f} Hz, paper {hz}");
    }
    // Fig. 10: the Hopf branch grows with co-contraction.
    let turn = |u| hopf_branch(&Params { u, ..Params::default() }, &SweepOptions::default()).unwrap().turning_point.kp;
    assert!(turn(0.2) > turn(0.1) && turn(0.4) > turn(0.2));
}

#[test]
fn readapted_u_keeps_the_equilibrium_and_the_fold_is_linear_in_kf() {
    let base = Params::default();
    let reference = StanceModel::new(base.clone()).equilibrium().unwrap();
    let mut folds = Vec::new();
    for i in -4..=4 {
        let kf = 1e-5 * i as f64;
        let u = u_for_constant_cocontraction(&base, kf).unwrap();
        let p = Params { kf, u, ..base.clone() };
        let eq = StanceModel::new(p.clone()).equilibrium().unwrap();
        assert!((eq.activation - reference.activation).abs() < 1e-10 && (eq.force - reference.force).abs() < 1e-6);
        folds.push(ReflexLoop::new(&p).unwrap().fold_kp().unwrap());
    }
    // Fig. 11, dashed: "a linear relation between kp and kf".
    let span = folds[0] - folds[8];
    for w in folds.windows(3) {
        assert!((w[0] - 2.0 * w[1] + w[2]).abs() < 1e-6 * span.abs(), "{folds:?}");
    }
    // Positive force feedback needs less length feedback.
    assert!(folds[8] < folds[4] && folds[4] < folds[0]);
}

#[test]
fn damping_ratio_is_that_of_the_dominant_pair() {
    let reflex_loop = ReflexLoop::new(&Params::default()).unwrap();
    // zeta = -Re / |lambda| of the paper's rightmost pair at the reference gains.
    let (re, im) = paper::ROOT_KP50_KV10;
    let zeta = dominant_damping(&reflex_loop, 50.0, 10.0).unwrap().unwrap();
    assert!((zeta + re / re.hypot(im)).abs() < 1e-4, "{zeta}");
}

#[test]
fn figures_command_writes_every_figure() {
    let dir = std::env::temp_dir().join(format!("reflex-stance-figures-{}", std::process::id()));
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_reflex-stance"))
        .args(["figures", "-o", dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for n in ["03", "04", "05", "06", "07", "08", "09", "10", "11", "12", "13", "14"] {
        let svg = std::fs::read_dir(&dir)
            .unwrap()
            .filter_map(|e| e.ok())
            .find(|e| e.file_name().to_string_lossy().starts_with(&format!("fig{n}_")) && e.file_name().to_string_lossy().ends_with(".svg"));
        let svg = svg.unwrap_or_else(|| panic!("fig{n} missing"));
        let text = std::fs::read_to_string(svg.path()).unwrap();
        assert!(text.contains("<svg") && !text.contains("NaN"), "fig{n}");
        let csv = std::fs::read_to_string(svg.path().with_extension("csv")).unwrap();
        assert!(csv.lines().count() > 2 && !csv.contains("NaN"), "fig{n} csv");
    }
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("figures.json")).unwrap()).unwrap();
    assert!((summary["u_kp_min_zero"].as_f64().unwrap() - 0.23).abs() < 0.005);
    std::fs::remove_dir_all(&dir).ok();
}
