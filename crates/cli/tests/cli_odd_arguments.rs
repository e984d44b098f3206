//! The command line on arguments beyond the paper's experiments (second beyond-paper probe):
//! every odd argument gives `error: ...` on stderr and a non-zero exit, never an abort, a
//! panic or a run that does not end; numbers reported are checked against what they must be.

use std::process::Command;

mod cli_common;
use cli_common::run;

fn refused(args: &[&str], needle: &str) -> String {
    let (code, stdout, stderr) = run(args);
    assert_eq!(code, 1, "{args:?} should exit 1; stdout {stdout} stderr {stderr}");
    assert!(stderr.starts_with("error: "), "{args:?}: stderr `{stderr}`");
    assert!(stderr.contains(needle), "{args:?}: stderr `{stderr}` lacks `{needle}`");
    assert!(!stderr.contains("panicked") && !stderr.contains("backtrace"), "{args:?}: {stderr}");
    stderr
}

#[test]
fn a_run_with_more_communication_points_than_memory_holds_is_refused() {
    // Probe: `simulate --stop-time 1e7` (1e10 points of 1 ms) aborted with "memory allocation
    // of 80000000008 bytes failed" and a backtrace; `--step 1e-300` asked for 2^64 points.
    for command in ["simulate", "pulse"] {
        refused(&[command, "--stop-time", "1e7"], "communication points");
        refused(&[command, "--step", "1e-300", "--stop-time", "2"], "communication points");
    }
}

#[test]
fn simulate_refuses_a_tolerance_below_double_precision() {
    // Probe: `simulate --rtol 1e-20` ran 109 s (6.5e6 steps per simulated second): the error
    // estimate is rounding noise no step size reduces. The FMU raises such a tolerance.
    refused(&["simulate", "--rtol", "1e-20"], "--rtol = 1e-20");
    refused(&["simulate", "--rtol", "1e-13"], "--rtol = 1e-13");
    let (code, out, err) = run(&["simulate", "--rtol", "1e-12", "--stop-time", "2"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("rtol 1e-12"), "{out}");
}

#[test]
fn output_into_a_closed_pipe_ends_quietly() {
    // Probe: `reflex-stance simulate | head -1` (and any command piped into a reader that
    // stops early) panicked with "failed printing to stdout: Broken pipe" and a backtrace.
    use std::process::Stdio;
    let mut child = Command::new(env!("CARGO_BIN_EXE_reflex-stance"))
        .args(["simulate", "--stop-time", "20"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("binary runs");
    drop(child.stdout.take()); // the reader is gone before the summary is printed
    let out = child.wait_with_output().expect("binary ends");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked") && !stderr.contains("backtrace"), "{stderr}");
    assert_ne!(out.status.code(), Some(101), "exit code of a panic; stderr {stderr}");
}

#[test]
fn simulate_reports_the_fall_in_the_peak_sway() {
    // Probe: the peak sway was read at the communication points before the fall only:
    // `simulate --amplitude 1e4` said 28.6123 deg for a fall at theta_fall = 0.5 rad =
    // 28.6479 deg, `--amplitude 1e308` (falling within the first step) 0.0000 deg.
    for (amplitude, theta_fall) in [("1e4", 0.5_f64), ("3000", 0.2)] {
        let (code, out, err) = run(&["simulate", "--amplitude", amplitude, "--set", &format!("theta_fall={theta_fall}")]);
        assert_eq!(code, 0, "{err}");
        assert!(out.contains("the body fell"), "{out}");
        let expected = format!("peak sway {:.4} deg", theta_fall.to_degrees());
        assert!(out.contains(&expected), "amplitude {amplitude}: {out} lacks {expected}");
    }
    let (code, out, err) = run(&["simulate", "--amplitude", "1e308"]);
    assert_eq!(code, 0, "{err}");
    let line = out.lines().find(|l| l.starts_with("peak sway")).unwrap();
    let peak: f64 = line.split_whitespace().nth(2).unwrap().parse().unwrap();
    assert!(peak >= 0.5_f64.to_degrees() && line.len() < 40, "{line}");
}

#[test]
fn pulse_reports_the_fall_where_the_fmu_stopped() {
    // Probe: `pulse --amplitude 1e4 --step 0.01` said "the body fell at t = 1.110 s" (the
    // start of the discarded communication step) with a peak sway of 28.1447 deg, while
    // the FMU had stopped at the fall, t = 1.1111 s, theta = theta_fall = 28.6479 deg
    // (the native simulation: "fell at t = 1.111 s").
    let out_dir = std::env::temp_dir().join(format!("reflexstance-probe2-pulse-{}", std::process::id()));
    let out_dir = out_dir.to_str().unwrap();
    let args = ["--amplitude", "1e4", "--stop-time", "3", "--step", "0.01"];
    let (code, pulse, err) = run(&[&["pulse", "--out-dir", out_dir], &args[..]].concat());
    let _ = std::fs::remove_dir_all(out_dir);
    assert_eq!(code, 0, "{err}");
    let (code, simulate, err) = run(&[&["simulate"], &args[..]].concat());
    assert_eq!(code, 0, "{err}");
    let fall = |out: &str| out.lines().find(|l| l.starts_with("the body fell at t = ")).unwrap_or_else(|| panic!("no fall in {out}")).to_string();
    assert_eq!(fall(&pulse), fall(&simulate), "pulse:\n{pulse}\nsimulate:\n{simulate}");
    assert!(pulse.contains("peak sway: 28.6479 deg"), "{pulse}");
}

#[test]
fn the_swept_gains_cannot_be_set_where_the_command_sweeps_them() {
    // Probe: `chart --set kp=100` and `chart --kp 100` (an option not in its usage) were
    // accepted and gave the same chart as without; `cycle-map --set kv=3` the same map.
    refused(&["chart", "--set", "kp=100"], "kp and kv are the chart's axes");
    refused(&["chart", "--set", "kv=3"], "kp and kv are the chart's axes");
    refused(&["chart", "--kp", "100"], "unexpected argument '--kp'");
    refused(&["cycle-map", "--set", "kv=3"], "kp and kv are the map's axes");
    // Other parameters still reach the chart: with a heavier body the fold gain is the
    // library's for that body (and above the default body's 11.7342 1/m: more gravity to hold).
    let (code, out, err) = run(&["chart", "--set", "mass=90", "--no-regions"]);
    assert_eq!(code, 0, "{err}");
    let heavier = reflex_analysis::ReflexLoop::new(&reflex_model::Params { mass: 90.0, ..Default::default() }).unwrap().fold_kp().unwrap();
    assert!(heavier > 11.7342, "{heavier}");
    assert!(out.contains(&format!("fold line kp_min = {heavier:.4} 1/m")), "{out}");
}

#[test]
fn model_description_refuses_arguments_it_does_not_take() {
    // Probe: `model-description extra` printed the XML as if the argument were not there.
    refused(&["model-description", "extra"], "unexpected argument 'extra'");
    let (code, out, _) = run(&["model-description"]);
    assert_eq!(code, 0);
    assert!(out.starts_with("<?xml"), "{out}");
}

#[test]
fn a_chart_with_a_combination_on_the_clip_draws_the_others() {
    // After the clip refusal: `chart --u 0.1,1` failed as a whole on the u = 1 combination.
    let (code, stdout, stderr) = run(&["chart", "--u", "0.1,1", "--json", "--no-regions"]);
    assert_eq!(code, 0, "{stderr}");
    let chart: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(chart["branches"].as_array().unwrap().len(), 1);
    assert_eq!(chart["branches"][0]["u"], 0.1);
    let skipped = &chart["without_curves"][0];
    assert_eq!(skipped["u"], 1.0);
    assert!(skipped["reason"].as_str().unwrap().contains("exactly on its upper clip 1"), "{skipped}");
    refused(&["chart", "--u", "1"], "exactly on its upper clip 1");
}

#[test]
fn a_chart_list_with_a_repeated_value_is_refused() {
    // Probe: `chart --tau 0.05,0.05` charted the same curves twice, `chart --u 0,0` gave the
    // saturation reason twice in one error.
    refused(&["chart", "--tau", "0.05,0.05"], "--tau: 0.05 is listed twice");
    refused(&["chart", "--u", "0,0.1,0"], "--u: 0 is listed twice");
}

#[test]
fn simulate_errors_show_simulates_usage_and_name_a_stray_argument() {
    // Probe: `simulate --kp` printed pulse's usage (no --rtol in it), and `simulate bogus`
    // said "bogus needs a value".
    refused(&["simulate", "--kp"], "a value is required for '--kp <X>'");
    let stderr = refused(&["simulate", "bogus"], "unexpected argument 'bogus'");
    assert!(stderr.contains("Usage: reflex-stance simulate") && !stderr.contains("reflex-stance pulse"), "{stderr}");
    refused(&["pulse", "bogus"], "unexpected argument 'bogus'");
}

#[test]
fn a_refused_pulse_set_up_logs_only_its_reason() {
    // Probe: after `pulse --set tau=2` was refused, the importer's clean-up called
    // fmi2Terminate on the uninitialized instance and the FMU logged a second error,
    // "fmi2Terminate: illegal call sequence in state instantiated".
    let (code, _, stderr) = run(&["pulse", "--set", "tau=2", "--stop-time", "2"]);
    assert_eq!(code, 1, "{stderr}");
    // The FMU's logged reason, then the command's error line.
    assert!(stderr.contains("exceeds the history") && stderr.contains("\nerror: fmi2SetReal(tau)"), "{stderr}");
    assert!(!stderr.contains("fmi2Terminate"), "{stderr}");
}

#[test]
fn the_native_simulation_takes_delays_beyond_the_fmus_history() {
    // Probe: `simulate --tau 1.5` and `cycle --tau 2` were refused: "tau exceeds the history
    // this instance allocated (1 s)", the FMU's allocation, which the native runs need not
    // share. Check: until tau after the push's onset (1 s) the reflexes have not answered
    // it, so up to t = 2 s every tau >= 1 s gives the same sway (the open loop's).
    let peak = |tau: &str| {
        let (code, out, err) = run(&["simulate", "--tau", tau, "--stop-time", "2"]);
        assert_eq!(code, 0, "tau {tau}: {err}");
        out.lines().find(|l| l.starts_with("peak sway")).unwrap().to_string()
    };
    let reference = peak("1");
    for tau in ["1.5", "5", "100"] {
        assert_eq!(peak(tau), reference, "tau {tau}");
    }
    // `cycle` simulates with a history as long as its delay too: with tau = 2 s no reflex
    // acts before t = 2 s, so the open loop falls first, and that is what it reports.
    let (code, _, err) = run(&["cycle", "--tau", "2"]);
    assert_eq!(code, 1, "{err}");
    assert!(!err.contains("exceeds the history"), "{err}");
    let fell_at: f64 = err
        .split("theta_fall = 0.5 rad at t = ")
        .nth(1)
        .and_then(|rest| rest.split(' ').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("no fall time in {err}"));
    assert!(fell_at > 0.0 && fell_at < 2.0, "fell at {fell_at} s, before the first reflex at 2 s");
}

#[test]
fn commands_that_pack_the_fmu_can_run_at_once() {
    // `pulse` packs target/fmu/ReflexStance.fmu before it loads it; run at the same time (two
    // terminals, or these tests in parallel) one could open the archive while another was
    // rewriting it in place, and fail on a truncated zip. The archive is now renamed into
    // place when complete.
    // Staggered starts, so that some read while others write.
    let runs: Vec<_> = (0..8)
        .map(|i| {
            std::thread::spawn(move || {
                std::thread::sleep(std::time::Duration::from_millis(15 * i));
                let dir = std::env::temp_dir().join(format!("reflex_pack_race_{}_{i}", std::process::id()));
                let dir = dir.to_string_lossy().into_owned();
                run(&["pulse", "--stop-time", "1.5", "--out-dir", &dir])
            })
        })
        .collect();
    for handle in runs {
        let (code, out, err) = handle.join().unwrap();
        assert_eq!(code, 0, "{out}{err}");
        assert!(out.contains("peak sway"), "{out}");
    }
}
