//! The `roots` and `chart` commands as a user runs them: JSON schema, sorting, and bad input
//! giving a message and a non-zero exit (never a panic).

mod cli_common;
use cli_common::run;

#[path = "../../../tests/paper/mod.rs"]
mod paper;

#[test]
fn roots_json_has_the_documented_schema() {
    let (code, stdout, stderr) = run(&["roots", "--kp", "1000", "--kv", "10", "--count", "4", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["params"]["kp"], 1000.0);
    assert_eq!(v["params"]["tau"], 0.05);
    let roots = v["roots"].as_array().unwrap();
    assert_eq!(roots.len(), 4);
    let first = &roots[0];
    let (re, im) = paper::ROOT_KP1000_KV10;
    assert!((first["re"].as_f64().unwrap() - re).abs() < paper::DIGITS);
    assert!((first["im"].as_f64().unwrap() - im).abs() < paper::DIGITS);
    let mut previous = f64::INFINITY;
    for r in roots {
        let (re, im, res) = (r["re"].as_f64().unwrap(), r["im"].as_f64().unwrap(), r["residual"].as_f64().unwrap());
        assert!(re <= previous && im >= 0.0 && res < 1e-10);
        previous = re;
    }
}

#[test]
fn roots_table_is_readable() {
    let (code, stdout, _) = run(&["roots"]);
    assert_eq!(code, 0);
    assert!(stdout.contains("re [1/s]") && stdout.contains("-1.455922"), "{stdout}");
}

#[test]
fn bad_input_exits_non_zero_with_a_message() {
    for (args, needle) in [
        (vec!["roots", "--tau", "-0.1"], "tau"),
        (vec!["roots", "--u", "1.5"], "u"),
        (vec!["roots", "--kp", "nan"], "finite"),
        (vec!["roots", "--kp", "abc"], "not a number"),
        (vec!["roots", "--kp"], "a value is required"),
        (vec!["roots", "--bogus", "1"], "unexpected argument '--bogus'"),
        (vec!["roots", "--count", "0"], "count"),
        (vec!["chart", "--tau", "0.05,-1"], "tau"),
        (vec!["chart", "--u", "0.1,x"], "not a number"),
        (vec!["chart", "--kp-range", "5,1"], "increasing"),
    ] {
        let (code, stdout, stderr) = run(&args);
        assert_ne!(code, 0, "{args:?} should fail; stdout {stdout}");
        assert!(stderr.contains(needle), "{args:?}: stderr `{stderr}` lacks `{needle}`");
        assert!(!stderr.contains("panicked"), "{args:?} panicked: {stderr}");
    }
}

#[test]
fn chart_json_has_the_documented_schema_and_writes_svg() {
    let dir = std::env::temp_dir().join(format!("reflex-stance-chart-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let svg = dir.join("fig7.svg");
    let (code, stdout, stderr) =
        run(&["chart", "--tau", "0,0.05", "--no-regions", "-o", svg.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert!((v["fold_kp"].as_f64().unwrap() - 11.7).abs() < 0.05);
    let branches = v["branches"].as_array().unwrap();
    assert_eq!(branches.len(), 2);
    for (b, tau) in branches.iter().zip([0.0, 0.05]) {
        assert_eq!(b["tau"], tau);
        assert_eq!(b["u"], 0.1);
        assert_eq!(b["kf"], 0.0);
        for key in ["kp", "kv"] {
            assert!(b["bogdanov_takens"][key].is_f64());
        }
        for key in ["kp", "kv", "omega"] {
            assert!(b["turning_point"][key].is_f64() && b["fold_hopf"][key].is_f64());
        }
        let hopf = b["hopf"].as_array().unwrap();
        assert!(hopf.len() > 50);
        assert!(hopf.iter().all(|p| p["kp"].is_f64() && p["kv"].is_f64() && p["omega"].is_f64()));
    }
    assert!((branches[1]["turning_point"]["kp"].as_f64().unwrap() - 165.6).abs() < 0.05);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.contains("kp, length feedback gain [1/m]") && text.contains("fold-Hopf"));
    std::fs::remove_dir_all(&dir).ok();
}

fn rightmost_via_cli(extra: &[&str]) -> (f64, f64) {
    let mut args = vec!["roots", "--count", "1", "--json"];
    args.extend_from_slice(extra);
    let (code, stdout, stderr) = run(&args);
    assert_eq!(code, 0, "{args:?}: {stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    (v["roots"][0]["re"].as_f64().unwrap(), v["roots"][0]["im"].as_f64().unwrap())
}

/// `--set` reaches every model parameter. Checked by invariances of the equations rather
/// than against the code's own numbers: every muscle force is proportional to F_max (the
/// CE sees only force ratios), so one leg with twice the strength is the paper's body; and
/// scaling mass, inertia and strength together leaves every acceleration unchanged.
#[test]
fn set_reaches_the_model_parameters_and_respects_the_models_invariances() {
    let reference = rightmost_via_cli(&[]);
    let one_strong_leg = rightmost_via_cli(&["--set", "n_legs=1", "--set", "F_max=17584"]);
    let heavy_and_strong = rightmost_via_cli(&["--set", "mass=160", "--set=inertia=243.2", "--set", "F_max=17584"]);
    let one_leg = rightmost_via_cli(&["--set", "n_legs=1"]);
    for (name, got) in [("one strong leg", one_strong_leg), ("heavy and strong", heavy_and_strong)] {
        assert!((got.0 - reference.0).abs() < 1e-9 && (got.1 - reference.1).abs() < 1e-9, "{name}: {got:?} vs {reference:?}");
    }
    assert!(one_leg.0 > reference.0 + 0.1, "half the muscle torque must cost damping: {one_leg:?} vs {reference:?}");
    let (_, stdout, _) = run(&["roots", "--set", "mass=90", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["parameters"]["mass"], 90.0);
    assert_eq!(v["parameters"]["F_max"], 8792.0);
    for (args, message) in [
        (&["roots", "--set", "foo=1"][..], "`foo` is not a parameter of the model"),
        (&["roots", "--set", "mass"][..], "--set expects NAME=VALUE"),
        (&["roots", "--set", "mass=nan"][..], "not a finite number"),
        (&["roots", "--set", "mass=1", "--set", "mass=2"][..], "given twice"),
        (&["roots", "--kp", "3", "--set", "kp=4"][..], "given both"),
        (&["chart", "--set", "theta_fall=-1"][..], "theta_fall"),
    ] {
        let (code, _, stderr) = run(args);
        assert_ne!(code, 0, "{args:?} accepted");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}

fn simulate_summary(args: &[&str]) -> (f64, f64) {
    let (code, out, err) = run(&[&["simulate"], args].concat());
    assert_eq!(code, 0, "{err}");
    let number_after = |key: &str| -> f64 {
        let rest = &out[out.find(key).unwrap_or_else(|| panic!("no `{key}` in {out}")) + key.len()..];
        rest.split_whitespace().next().unwrap().parse().unwrap()
    };
    (number_after("simulated "), number_after("peak sway "))
}

#[test]
fn simulate_applies_the_push_and_reaches_the_stop_time_off_the_communication_grid() {
    // Probe: with --step 0.3 the push of 1.0..1.1 s fell between the communication points
    // 0.9 and 1.2 and was never applied (peak sway 0.0000 deg), and the run stopped at
    // 9.9 s instead of 10 s. The push edges and the stop time are communication points.
    let (simulated, reference_peak) = simulate_summary(&["--stop-time", "3"]);
    assert_eq!(simulated, 3.0);
    for step in ["0.3", "0.07", "0.0007"] {
        let (simulated, peak) = simulate_summary(&["--stop-time", "3", "--step", step]);
        assert_eq!(simulated, 3.0, "step {step}");
        // Sampled at coarser points the peak can only be lower, but the push happened.
        assert!(peak > 0.3 * reference_peak && peak <= reference_peak * 1.001, "step {step}: peak {peak} deg, reference {reference_peak}");
    }
    let (code, _, err) = run(&["simulate", "--onset", "20"]);
    assert_ne!(code, 0);
    assert!(err.contains("onset"), "{err}");
    let (code, _, err) = run(&["simulate", "--rtol", "10"]);
    assert_ne!(code, 0);
    assert!(err.contains("rtol"), "{err}");
}

#[test]
fn cycle_below_the_fold_does_not_call_the_falling_posture_stable() {
    // Probe: `cycle --kp 5` (below kp_min = 11.73: a real root 0.58 1/s, the body falls)
    // said "the upright posture is stable: rightmost pair -8.3627 +- 5.0895j": the verdict
    // looked at the rightmost complex pair only.
    let (code, _, err) = run(&["cycle", "--kp", "5"]);
    assert_ne!(code, 0);
    assert!(err.contains("fell"), "{err}");
    assert!(!err.contains("is stable"), "{err}");
    assert!(err.contains("unstable") && err.contains("0.58"), "{err}");
    // Above the Hopf curve: unstable too; at the reference set: stable.
    let (_, _, err) = run(&["cycle", "--kp", "1000"]);
    assert!(err.contains("unstable") && err.contains("6.8791"), "{err}");
    let (_, _, err) = run(&["cycle"]);
    assert!(err.contains("is stable") && err.contains("-1.4559"), "{err}");
}

#[test]
fn help_is_printed_on_stdout_with_success() {
    // Probe: `<command> --help` printed "error: <usage>" on stderr and exited with 1, and
    // `simulate --help` showed the usage of `pulse` without its own --rtol.
    for command in ["pack", "pulse", "simulate", "roots", "chart", "figures", "cycle", "cycle-branch", "cycle-map"] {
        let (code, out, err) = run(&[command, "--help"]);
        assert_eq!(code, 0, "{command}: {err}");
        assert!(out.contains(command) && !out.contains("error"), "{command}: {out}");
        assert!(err.is_empty(), "{command}: {err}");
    }
    let (_, out, _) = run(&["simulate", "--help"]);
    assert!(out.contains("--rtol"), "{out}");
    // An error is still an error.
    let (code, _, err) = run(&["roots", "--kp", "x"]);
    assert_eq!(code, 1);
    assert!(err.starts_with("error: "), "{err}");
}

#[test]
fn cycle_map_names_the_rows_it_has_no_points_for() {
    // Probe: at tau = 0.2 s the Hopf curve ends below kv = 18.7 s/m, and the kv = 20 row
    // of `cycle-map --kv-from 10 --kv-to 20 --kv-steps 2` vanished from the table without a
    // word. (The row kv = 10 has its Hopf point and falls at both kp: quick.)
    let (code, out, err) = run(&["cycle-map", "--tau", "0.2", "--kv-from", "10", "--kv-to", "20", "--kv-steps", "2", "--kp-steps", "2"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("no points at kv = 20 s/m"), "{out}");
    assert!(!out.contains("no points at kv = 10"), "{out}");
}

#[test]
fn pulse_says_when_its_communication_step_is_too_coarse_to_read_the_sway() {
    // Probe: `pulse --stop-time 1e6 --step 100` printed "peak sway: 0.0234 deg" (true peak
    // 0.0953 deg) and "settling time 0.100 s" (true 2.475 s) without a hint that both were
    // read at communication points 100 s apart; and `--duration 0` reported a push that
    // "did not settle" when there was no push at all.
    use reflex_cli::pulse::{parse, sampling_note};
    let args = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let root = Some(paper::ROOT_KP50_KV10); // period 1.384 s
    assert!(sampling_note(1e-3, root).is_none());
    assert!(sampling_note(0.05, root).is_none());
    let note = sampling_note(100.0, root).expect("a note at 100 s steps");
    assert!(note.contains("100") && note.contains("1.38"), "{note}");
    assert!(sampling_note(0.5, Some((-3.0, 0.0))).is_some(), "a real root: time constant 0.33 s");
    assert!(sampling_note(100.0, None).is_none(), "without a root there is no time scale to compare");
    assert!(parse(&args(&["--duration", "0"])).is_err());
    assert!(parse(&args(&["--duration", "0.1"])).is_ok());
}

#[test]
fn cycle_explains_a_failed_collocation_on_a_decaying_oscillation() {
    // Probe: `cycle --kp 300 --kv 20 --tau 0`: the upright posture is stable (-0.768 +-
    // 11.585j) and the push decays (amplitude 1e-8 rad after 20 s, still above the 1e-9 rad
    // "died out" bound), so the collocation started from no cycle at all and the message was
    // only "Newton did not converge". It now says that the oscillation was still decaying
    // and that the posture is stable.
    let (code, _, err) = run(&["cycle", "--kp", "300", "--kv", "20", "--tau", "0"]);
    assert_ne!(code, 0);
    assert!(err.contains("decay") && err.contains("is stable") && err.contains("-0.7682"), "{err}");
}

#[test]
fn headers_write_very_large_and_small_parameters_in_exponent_form() {
    // Probe: `roots --kf 1e-300` printed kf as "0.000...0001" (300 digits) and
    // `--set mass=1e25` as a 26-digit integer.
    let (code, out, err) = run(&["roots", "--kf", "1e-300", "--count", "1", "--set", "mass=1e25", "--set", "inertia=1e26"]);
    assert_eq!(code, 0, "{err}");
    let header: String = out.lines().take(2).collect::<Vec<_>>().join("\n");
    assert!(header.contains("kf = 1e-300 1/N") && header.contains("mass = 1e25"), "{header}");
    assert!(header.len() < 300, "{header}");
    // Ordinary values stay as they were.
    let (_, out, _) = run(&["roots", "--count", "1"]);
    assert!(out.starts_with("rightmost characteristic roots at u = 0.1, kp = 50 1/m, kv = 10 s/m, kf = 0 1/N, tau = 0.05 s"), "{out}");
}

#[test]
fn a_chart_with_a_saturated_combination_draws_the_others_and_says_why() {
    // Probe: `chart --u 0,0.1` failed as a whole because at u = 0 the excitation is clipped
    // and the reflexes cannot act (no fold or Hopf curve exists there).
    let (code, stdout, stderr) = run(&["chart", "--u", "0,0.1", "--json", "--no-regions"]);
    assert_eq!(code, 0, "{stderr}");
    let both: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let (code, stdout, stderr) = run(&["chart", "--u", "0.1", "--json", "--no-regions"]);
    assert_eq!(code, 0, "{stderr}");
    let alone: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(both["branches"].as_array().unwrap().len(), 1);
    assert_eq!(both["branches"][0], alone["branches"][0], "the u = 0.1 curve is the one charted alone");
    let skipped = both["without_curves"].as_array().unwrap();
    assert_eq!(skipped.len(), 1);
    assert_eq!(skipped[0]["u"], 0.0);
    assert!(skipped[0]["reason"].as_str().unwrap().contains("no effect"), "{}", skipped[0]);
    // Its root is the one `roots --u 0` reports: unstable whatever the gains.
    let (code, stdout, _) = run(&["roots", "--u", "0", "--json"]);
    assert_eq!(code, 0);
    let roots: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let re = skipped[0]["lambda_re"].as_f64().unwrap();
    assert!(re > 0.0 && (re - roots["roots"][0]["re"].as_f64().unwrap()).abs() < 1e-9, "{re}");
    // Alone, a saturated combination is still an error with the reason.
    let (code, _, stderr) = run(&["chart", "--u", "0"]);
    assert_ne!(code, 0);
    assert!(stderr.contains("no effect"), "{stderr}");
}
