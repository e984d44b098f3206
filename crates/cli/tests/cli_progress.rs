//! Progress and incomplete results: the long commands draw a progress bar on stderr only
//! when it is a terminal (checked under a pseudo-terminal made by util-linux `script`) and
//! not with `--quiet`; piped output stays exactly the CSV/JSON/text the command writes; and
//! a branch that stops before the end asked for says so (stderr, and `target` in --json).

use std::process::{Command, Stdio};

mod cli_common;
use cli_common::run;

/// Runs the binary with `args` under a pseudo-terminal (stdin, stdout and stderr all on it):
/// exit code and everything the terminal received.
fn run_on_terminal(args: &[&str]) -> (i32, String) {
    let command = std::iter::once(env!("CARGO_BIN_EXE_reflex-stance")).chain(args.iter().copied()).collect::<Vec<_>>().join(" ");
    let out = Command::new("script")
        .args(["--quiet", "--return", "--command", &command, "/dev/null"])
        .stdin(Stdio::null())
        .output()
        .expect("util-linux `script` runs (it makes the pseudo-terminal)");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned())
}

fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("reflex_progress_{name}_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// What a progress bar leaves in a stream: carriage returns or terminal escapes.
fn has_terminal_control(text: &str) -> bool {
    text.contains('\r') || text.contains('\u{1b}')
}

#[test]
fn a_branch_that_stops_short_of_its_end_says_so() {
    // Probe: `cycle-branch --kv 20 --kp-from hopf --kp-to 400` ended at kp = 175.8 after its
    // 50 orbits and only the orbit count hinted that kp = 400 was not reached.
    let (code, stdout, stderr) = run(&["cycle-branch", "--kv", "20", "--kp-from", "hopf", "--kp-to", "400", "--points", "3", "--json"]);
    assert_eq!(code, 0, "the orbits computed are valid: {stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("stdout is the JSON alone");
    let orbits = v["orbits"].as_array().expect("orbits");
    assert_eq!(orbits.len(), 3);
    assert_eq!(v["target"]["to"].as_f64(), Some(400.0));
    assert_eq!(v["target"]["reached"], false);
    assert_eq!(v["target"]["last"], orbits[2]["kp"]);
    assert!(v["target"]["last"].as_f64().unwrap() < 400.0);
    assert!(stderr.starts_with("warning: the branch did not reach --kp-to 400"), "{stderr}");
    assert!(stderr.contains("all 3 orbits of --points were used"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(!has_terminal_control(&stderr), "no progress bar on a pipe: {stderr:?}");
}

#[test]
fn a_branch_that_reaches_its_end_says_nothing_more() {
    let (code, stdout, stderr) = run(&["cycle-branch", "--kv", "20", "--kp-from", "hopf", "--kp-to", "165", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.is_empty(), "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("JSON");
    assert_eq!(v["target"]["reached"], true, "{}", v["target"]);
    // The branch stops at the first orbit past the end, which it does not keep.
    let last = v["target"]["last"].as_f64().unwrap();
    assert!(last < 165.0 && last > 160.0, "{last}");
    assert!(v["stop_reason"].as_str().unwrap().starts_with("parameter left"), "{}", v["stop_reason"]);
}

#[test]
fn figures_piped_print_only_the_files_written() {
    let dir = scratch("figures_piped");
    let (code, stdout, stderr) = run(&["figures", "-o", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stderr.is_empty(), "{stderr:?}");
    assert_eq!(stdout.lines().count(), 25, "12 SVG + 12 CSV + figures.json: {stdout}");
    assert!(stdout.lines().all(|l| l.starts_with("wrote ")), "{stdout}");
}

#[test]
fn progress_is_drawn_on_a_terminal_unless_quiet() {
    let dir = scratch("figures_terminal");
    let (code, screen) = run_on_terminal(&["figures", "-o", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{screen}");
    assert!(screen.contains("figures [") && screen.contains("/12"), "no progress bar on the terminal: {screen:?}");
    let (code, screen) = run_on_terminal(&["figures", "--quiet", "-o", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{screen}");
    assert!(!screen.contains("figures ["), "--quiet still drew a bar: {screen:?}");
    assert!(screen.contains("wrote "), "{screen:?}");

    let branch = ["cycle-branch", "--kv", "20", "--kp-from", "hopf", "--kp-to", "400", "--points", "2"];
    let (code, screen) = run_on_terminal(&branch);
    assert_eq!(code, 0, "{screen}");
    assert!(screen.contains("cycle-branch: orbits [") && screen.contains("/2"), "{screen:?}");
    let quiet: Vec<&str> = branch.iter().copied().chain(["--quiet"]).collect();
    let (code, screen) = run_on_terminal(&quiet);
    assert_eq!(code, 0, "{screen}");
    assert!(!screen.contains("cycle-branch: orbits ["), "{screen:?}");
    // --quiet silences progress, not the warning that the result is incomplete.
    assert!(screen.contains("warning: the branch did not reach --kp-to 400"), "{screen:?}");
}

#[test]
fn cycle_map_in_json_names_its_empty_rows() {
    // At tau = 0.2 s the Hopf curve ends below kv = 18.7 s/m: the kv = 20 row has no point.
    let (code, stdout, stderr) = run(&["cycle-map", "--tau", "0.2", "--kv-from", "10", "--kv-to", "20", "--kv-steps", "2", "--kp-steps", "2", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("stdout is the JSON alone");
    assert_eq!(v["empty_rows"], serde_json::json!([20.0]));
    assert!(v["points"].as_array().unwrap().iter().all(|p| p["kv"] == 10.0));
    assert!(stderr.starts_with("warning: no points at kv = 20 s/m"), "{stderr}");
    assert!(!has_terminal_control(&stderr), "{stderr:?}");
}

#[test]
fn roots_in_json_warn_when_fewer_than_asked_are_resolved() {
    // A delay of 1 us: its own roots lie near Re ~ ln(tau)/tau, beyond any discretisation;
    // the text said "(5 of the 20 roots asked for ...)", the JSON gave 5 roots without a word.
    let (code, stdout, stderr) = run(&["roots", "--tau", "1e-6", "--count", "20", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value = serde_json::from_str(&stdout).expect("stdout is the JSON alone");
    let found = v["roots"].as_array().unwrap().len();
    assert!(found > 0 && found < 20, "{found}");
    assert!(stderr.starts_with(&format!("warning: {found} of the 20 roots asked for")), "{stderr}");
    // All resolved: nothing on stderr.
    let (code, _, stderr) = run(&["roots", "--json"]);
    assert_eq!(code, 0);
    assert!(stderr.is_empty(), "{stderr}");
}
