//! `pack --cross-check DIR`: the FMI Cross-Check package of the exporting tool (rules 4.1 of
//! modelica/fmi-cross-check, sections 9.1.4 and 9.1.5):
//! `DIR/fmus/2.0/cs/<platform>/ReflexStance/<version>/<Model>/` with `<Model>.fmu`,
//! `<Model>_in.csv` (the input signals), `<Model>_ref.csv` (the exporting tool's own
//! solution: this FMU run by [`super::importer`], at most 10 variables, under 1 MB),
//! `<Model>_ref.opt` (StartTime, StopTime, StepSize, RelTol) and `README.md`.
//!
//! The rules allow one experiment per model directory and the importers use the FMU's start
//! values, so each experiment is a model directory of its own holding the same FMU under its
//! directory's name (the rules want `<Model>.fmu`; FMI 2.0 names the binary, not the
//! archive, after the modelIdentifier): `ReflexStance`, the reference push, and `ReflexStanceFall`, a push too
//! strong for the reflexes at the same default gains.

use super::pulse::{run_on_fmu, PulseExperiment, PulseRun, OUTPUTS};
use reflex_sim::model_description::MODEL_IDENTIFIER;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The relative tolerance of the reference runs (passed to fmi2SetupExperiment; the FMU's
/// default).
const REL_TOL: f64 = 1e-6;
/// The communication step and the reference's row spacing [s]: 1001 rows over 10 s keep
/// the reference CSV near 250 kB (the rules' limit is 1 MB; the 1 ms of `pulse` gave 2.4 MB).
const STEP_SIZE: f64 = 1e-2;
/// The fall's experiment ends this long before the fall [s] (see [`Experiment::stop_time`]).
const FALL_MARGIN: f64 = 0.05;

/// One cross-check experiment: a rectangular push on the FMU at its start values.
struct Experiment {
    model: &'static str,
    amplitude: f64,
    onset: f64,
    duration: f64,
    /// How long to simulate at most [s].
    horizon: f64,
    description: &'static str,
    /// How the reference was checked beyond this tool, for the README.
    checked: &'static str,
}

const EXPERIMENTS: [Experiment; 2] = [
    Experiment {
        model: MODEL_IDENTIFIER,
        amplitude: 10.0,
        onset: 1.0,
        duration: 0.1,
        horizon: 10.0,
        description: "The reference push of the paper's default gains (kp = 50 1/m, kv = 10 s/m, tau = 0.05 s, u = 0.1): \
                      M_p = 10 N.m from 1.0 s to 1.1 s, then damped sway that settles (rightmost roots -1.456 +- 4.539j 1/s).",
        checked: "It agrees with an independent solution of the same equations (jitcdde, Python; resources/reference/pulse_kp50_kv10.csv \
                  of the ReflexStance repository) to within 1e-3 of each output's peak (tests/python/test_cross_check.py).",
    },
    Experiment {
        model: "ReflexStanceFall",
        amplitude: 400.0,
        onset: 1.0,
        duration: 0.5,
        horizon: 10.0,
        description: "A push too strong for the reflexes at the same default gains: M_p = 400 N.m from 1.0 s to 1.5 s \
                      (350 N.m for as long is caught at 18.4 deg). After the push the body keeps tilting forward \
                      and falls at 1.925 s.",
        checked: "No independent solution of the fall is at hand; the FMU's solution of the same equations is checked against \
                  jitcdde for pushes, gains and clonus in the ReflexStance repository's tests.",
    },
];

impl Experiment {
    fn pulse(&self, stop_time: f64) -> PulseExperiment {
        PulseExperiment {
            amplitude: self.amplitude,
            onset: self.onset,
            duration: self.duration,
            stop_time,
            step: STEP_SIZE,
            // The importers of the cross-check set no parameters: the FMU's start values.
            parameters: Vec::new(),
            tolerance: Some(REL_TOL),
            out_dir: PathBuf::new(),
        }
    }

    /// The end of the experiment: the horizon, or for a fall the last communication point
    /// at least [`FALL_MARGIN`] before it. The rules want every importer's result to reach
    /// StopTime, and an FMU that has fallen ends the run (fmi2Discard, fmi2Terminated): so
    /// the experiment is the motion into the fall, with the margin for importers whose
    /// solution is a little faster.
    fn stop_time(&self, first_run: &PulseRun) -> Result<f64, String> {
        match first_run.fell_at {
            None => Ok(self.horizon),
            Some(t_fall) => {
                let stop = ((t_fall - FALL_MARGIN) / STEP_SIZE).floor() * STEP_SIZE;
                if stop <= self.onset + self.duration {
                    return Err(format!("{}: the body fell at {t_fall} s, during the push: no experiment to cross-check", self.model));
                }
                Ok(stop)
            }
        }
    }
}

/// A C floating-point literal that reads back to the same f64.
fn number(value: f64) -> String {
    format!("{value:e}")
}

fn quoted_header(names: &[&str]) -> String {
    names.iter().map(|n| format!("\"{n}\"")).collect::<Vec<_>>().join(",")
}

/// `<Model>_in.csv`: every input of the FMU; M_p steps at the push's edges (a time given
/// twice is the value before and after the step, rules appendix B).
fn input_csv(e: &Experiment, stop_time: f64) -> String {
    let mut text = quoted_header(&["time", "M_p", "du_ta", "du_sol", "M_ext"]);
    text.push('\n');
    let end = e.onset + e.duration;
    for (t, m_p) in [(0.0, 0.0), (e.onset, 0.0), (e.onset, e.amplitude), (end, e.amplitude), (end, 0.0), (stop_time, 0.0)] {
        let _ = writeln!(text, "{},{},0,0,0", number(t), number(m_p));
    }
    text
}

/// `<Model>_ref.csv`: time and the nine outputs at every communication point.
fn reference_csv(run: &PulseRun, stop_time: f64) -> String {
    let mut names = vec!["time"];
    names.extend(OUTPUTS);
    let mut text = quoted_header(&names);
    text.push('\n');
    for (t, outputs) in run.time.iter().zip(&run.outputs) {
        if *t > stop_time + 1e-9 {
            break;
        }
        let row: Vec<String> = std::iter::once(*t).chain(outputs.iter().copied()).map(number).collect();
        text.push_str(&row.join(","));
        text.push('\n');
    }
    text
}

fn options_file(stop_time: f64) -> String {
    format!("StartTime, 0.0\nStopTime, {}\nStepSize, {}\nRelTol, {}\n", number(stop_time), number(STEP_SIZE), number(REL_TOL))
}

fn readme(e: &Experiment, stop_time: f64, fell_at: Option<f64>, version: &str) -> String {
    let fall = match fell_at {
        Some(t) => format!(
            "\nThe body falls at t = {t:.4} s (|theta| reaches theta_fall = 0.5 rad, where the FMU ends the run: \
             fmi2DoStep returns fmi2Discard, fmi2Terminated is true). The Cross-Check wants every result to reach \
             StopTime, so the experiment stops at StopTime = {stop_time} s, the last communication point at least \
             {FALL_MARGIN} s before the fall: the reference is the motion into the fall.\n"
        ),
        None => String::new(),
    };
    format!(
        "# {model}\n\n\
         Exported by ReflexStance {version} (`reflex-stance pack --cross-check DIR`): human stance with delayed stretch \
         reflexes (Verdaasdonk et al., Biological Cybernetics 2004) as an FMI 2.0 Co-Simulation FMU. \
         `{model}.fmu` is the FMU `{id}.fmu` (modelIdentifier `{id}`).\n\n\
         ## Experiment\n\n{description}\n\
         All parameters at their start values; the input `M_p` [N.m] follows `{model}_in.csv` \
         (a discrete input: held between communication points, stepping at the repeated times), the other inputs are 0.\n\
         {fall}\n\
         ## Reference solution\n\n\
         `{model}_ref.csv` is the FMU's own solution, run through the FMI 2.0 C API by ReflexStance's importer with \
         fmi2SetupExperiment(tolerance = {rel_tol:e}) and a communication step of {step} s (`{model}_ref.opt`). \
         The FMU integrates with its own error control (DOPRI5 / ROS34PW2); the communication step does not change \
         the solution, only where it is sampled. Units: SI (rad, rad/s, m, N, N.m). {checked}\n\n\
         ## Contact\n\nThe ReflexStance repository (issues).\n",
        model = e.model,
        id = MODEL_IDENTIFIER,
        description = e.description,
        checked = e.checked,
        rel_tol = REL_TOL,
        step = STEP_SIZE,
    )
}

/// Writes the package for `fmu` under `dir`; returns one line per model directory.
pub fn write_package(fmu: &Path, dir: &Path) -> Result<Vec<String>, String> {
    let platform = super::platform::host_platform()?;
    let version = env!("CARGO_PKG_VERSION");
    let tool_dir = dir.join("fmus").join("2.0").join("cs").join(platform.folder).join(MODEL_IDENTIFIER).join(version);
    let mut report = Vec::new();
    for e in &EXPERIMENTS {
        let first = run_on_fmu(fmu, &e.pulse(e.horizon))?;
        let stop_time = e.stop_time(&first)?;
        let fell_at = first.fell_at;
        let run = if stop_time == e.horizon { first } else { run_on_fmu(fmu, &e.pulse(stop_time))? };
        if run.fell_at.is_some() {
            return Err(format!("{}: the body fell before StopTime = {stop_time} s in the second run", e.model));
        }
        let model_dir = tool_dir.join(e.model);
        std::fs::create_dir_all(&model_dir).map_err(|err| format!("{}: {err}", model_dir.display()))?;
        let write = |name: String, bytes: &[u8]| {
            let path = model_dir.join(name);
            std::fs::write(&path, bytes).map_err(|err| format!("{}: {err}", path.display()))
        };
        let reference = reference_csv(&run, stop_time);
        if reference.len() > 1_000_000 {
            return Err(format!("{}_ref.csv would be {} bytes, over the rules' 1 MB", e.model, reference.len()));
        }
        write(format!("{}.fmu", e.model), &std::fs::read(fmu).map_err(|err| format!("{}: {err}", fmu.display()))?)?;
        write(format!("{}_in.csv", e.model), input_csv(e, stop_time).as_bytes())?;
        write(format!("{}_ref.csv", e.model), reference.as_bytes())?;
        write(format!("{}_ref.opt", e.model), options_file(stop_time).as_bytes())?;
        write("README.md".into(), readme(e, stop_time, fell_at, version).as_bytes())?;
        let (t_peak, peak) = run.peak_sway();
        report.push(format!(
            "wrote {} (0 to {stop_time} s, peak |theta| {peak:.4e} rad at {t_peak} s{})",
            model_dir.display(),
            fell_at.map(|t| format!(", falls at {t:.4} s")).unwrap_or_default()
        ));
    }
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_input_steps_at_the_push_edges() {
        let csv = input_csv(&EXPERIMENTS[0], 10.0);
        let lines: Vec<&str> = csv.lines().collect();
        assert_eq!(lines[0], "\"time\",\"M_p\",\"du_ta\",\"du_sol\",\"M_ext\"");
        assert_eq!(&lines[1..], ["0e0,0e0,0,0,0", "1e0,0e0,0,0,0", "1e0,1e1,0,0,0", "1.1e0,1e1,0,0,0", "1.1e0,0e0,0,0,0", "1e1,0e0,0,0,0"]);
    }

    #[test]
    fn the_options_name_the_four_required_settings() {
        let text = options_file(2.5);
        for line in ["StartTime, 0.0", "StopTime, 2.5e0", "StepSize, 1e-2", "RelTol, 1e-6"] {
            assert!(text.lines().any(|l| l == line), "{line} in {text}");
        }
    }
}
