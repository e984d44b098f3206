//! `pulse`: the reference perturbation experiment, run on the packed FMU.
//!
//! Packs `target/fmu/ReflexStance.fmu`, loads it through the C API ([`super::importer`]),
//! pushes the body with a rectangular moment pulse and writes the sway as CSV and SVG.
//! Peak sway is the largest |theta|; the settling time is measured from the pulse onset to
//! the last time |theta| exceeds 5 % of the peak.

use super::importer::{LoadedFmu, DISCARD};
use super::options::{AllParameters, ParameterOptions};
use super::pack::{default_fmu_path, pack_fmu};
use plotters::prelude::*;
use std::io::Write;
use std::path::PathBuf;

/// Settings of the experiment (SI units).
#[derive(Clone, Debug)]
pub struct PulseExperiment {
    pub amplitude: f64,
    pub onset: f64,
    pub duration: f64,
    pub stop_time: f64,
    pub step: f64,
    pub parameters: Vec<(String, f64)>,
    /// The tolerance passed to fmi2SetupExperiment (None: the FMU's default).
    pub tolerance: Option<f64>,
    pub out_dir: PathBuf,
}

impl Default for PulseExperiment {
    fn default() -> Self {
        PulseExperiment {
            amplitude: 10.0,
            onset: 1.0,
            duration: 0.1,
            stop_time: 10.0,
            step: 1e-3,
            parameters: vec![("kp".into(), 50.0), ("kv".into(), 10.0)],
            tolerance: None,
            out_dir: PathBuf::from("out"),
        }
    }
}

pub const OUTPUTS: [&str; 9] = ["theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "F_ta", "F_sol", "M_mus"];

/// Pack the FMU, run the reference pulse experiment on it (the defaults are its settings,
/// with kp = 50 1/m and kv = 10 s/m), write CSV and SVG.
#[derive(clap::Args)]
#[command(allow_negative_numbers = true, args_override_self = true)]
pub struct PulseArgs {
    /// moment of the push [N.m]
    #[arg(long, value_name = "N.m", value_parser = any_number, default_value_t = PulseExperiment::default().amplitude)]
    amplitude: f64,
    /// start of the push [s]
    #[arg(long, value_name = "s", value_parser = any_number, default_value_t = PulseExperiment::default().onset)]
    onset: f64,
    /// length of the push [s]
    #[arg(long, value_name = "s", value_parser = any_number, default_value_t = PulseExperiment::default().duration)]
    duration: f64,
    /// end of the run [s]
    #[arg(long, value_name = "s", value_parser = any_number, default_value_t = PulseExperiment::default().stop_time)]
    stop_time: f64,
    /// communication step [s]
    #[arg(long, value_name = "s", value_parser = any_number, default_value_t = PulseExperiment::default().step)]
    step: f64,
    /// where the CSV and SVG go
    #[arg(long, value_name = "DIR", default_value_os_t = PulseExperiment::default().out_dir)]
    out_dir: PathBuf,
    /// Any model parameter as --NAME X (the last one given counts), e.g. --kp 80 --kv 15
    #[command(flatten)]
    parameters: ParameterOptions<AllParameters>,
}

/// Most communication points a run stores.
const MAX_COMMUNICATION_POINTS: f64 = 1e7;

/// The experiment from pulse's arguments (without the command name), as the command line
/// parses them.
pub fn parse(args: &[String]) -> Result<PulseExperiment, String> {
    use clap::{Args, FromArgMatches};
    let command = PulseArgs::augment_args(clap::Command::new("pulse"));
    let matches = command.try_get_matches_from(std::iter::once("pulse".to_string()).chain(args.iter().cloned())).map_err(|e| e.to_string())?;
    experiment(&PulseArgs::from_arg_matches(&matches).map_err(|e| e.to_string())?)
}

/// A number, finite or not (the experiment's checks say which values it takes and why).
fn any_number(text: &str) -> Result<f64, String> {
    text.parse::<f64>().map_err(|_| format!("`{text}` is not a number"))
}

pub fn experiment(options: &PulseArgs) -> Result<PulseExperiment, String> {
    let mut e = PulseExperiment {
        amplitude: options.amplitude,
        onset: options.onset,
        duration: options.duration,
        stop_time: options.stop_time,
        step: options.step,
        out_dir: options.out_dir.clone(),
        ..PulseExperiment::default()
    };
    // In the order given, the last value of a name counting: the order the run lists them.
    for given in &options.parameters.given {
        e.parameters.retain(|(n, _)| *n != given.name);
        e.parameters.push((given.name.clone(), given.value));
    }
    for (name, v) in [("--amplitude", e.amplitude), ("--onset", e.onset), ("--duration", e.duration)] {
        if !v.is_finite() || (name != "--amplitude" && v < 0.0) {
            return Err(format!("{name} = {v} must be a finite, non-negative number"));
        }
    }
    if !(e.step.is_finite() && e.step > 0.0 && e.stop_time.is_finite() && e.stop_time > e.step) {
        return Err(format!("need 0 < step < stop-time, got step = {} s, stop-time = {} s", e.step, e.stop_time));
    }
    // Every communication point is stored (8 bytes in `simulate`, a CSV row of ~150 bytes
    // in `pulse`): 1e7 of them is 10,000 s at the default 1 ms step and a 1.5 GB CSV;
    // beyond, the allocation failed and the process aborted.
    let points = e.stop_time / e.step;
    if points > MAX_COMMUNICATION_POINTS {
        return Err(format!(
            "--stop-time {} s / --step {} s is {points:.3e} communication points; at most {MAX_COMMUNICATION_POINTS:e} (a longer --step or a shorter --stop-time)",
            reflex_model::show_number(e.stop_time),
            reflex_model::show_number(e.step)
        ));
    }
    if e.duration == 0.0 {
        return Err("--duration = 0 s: a push of no length is no push".into());
    }
    if e.onset >= e.stop_time {
        return Err(format!("--onset = {} s is not before --stop-time = {} s: the push would never be applied", e.onset, e.stop_time));
    }
    Ok(e)
}

impl PulseExperiment {
    /// The communication points from 0 to the stop time: every `step`, plus the push's
    /// onset and end and the stop time when they fall between two of them. M_p is held over
    /// a communication step, so a push whose edges are not communication points would be
    /// shifted, stretched or (a push shorter than the step) lost altogether.
    pub fn communication_times(&self) -> Vec<f64> {
        // Points closer than this merge into one (no sliver steps from rounding).
        let merge = 1e-6 * self.step;
        let regular = (self.stop_time / self.step + 1e-9).floor() as usize;
        let mut times: Vec<f64> = (0..=regular).map(|k| k as f64 * self.step).collect();
        for edge in [self.onset, self.onset + self.duration, self.stop_time] {
            if edge > 0.0 && edge <= self.stop_time && !times.iter().any(|t| (t - edge).abs() <= merge) {
                times.push(edge);
            }
        }
        times.sort_by(f64::total_cmp);
        times.retain(|&t| t <= self.stop_time + merge);
        times
    }

    /// M_p held over the communication step from `t` to `t_next`, [N.m].
    pub fn moment_over(&self, t: f64, t_next: f64) -> f64 {
        let middle = 0.5 * (t + t_next);
        if middle > self.onset && middle < self.onset + self.duration { self.amplitude } else { 0.0 }
    }
}

/// A warning when the communication step is too coarse for the sway's own time scale (the
/// period 2 pi / im of the rightmost root, or 1 / |re| for a real one): the peak and the
/// settling time are read at the communication points and miss the motion between them
/// (`--step 100`: peak 0.0234 deg instead of 0.0953, settling 0.1 s instead of 2.475 s).
pub fn sampling_note(step: f64, root: Option<(f64, f64)>) -> Option<String> {
    let (re, im) = root?;
    let (scale, what) = if im > 0.0 { (2.0 * std::f64::consts::PI / im, "period") } else { (1.0 / re.abs(), "time constant") };
    (scale.is_finite() && step > scale / 20.0).then(|| {
        format!("note: the communication step {step} s is coarse for the sway ({what} {scale:.3} s): the peak and the settling time are read at the communication points and miss the motion between them")
    })
}

/// The recorded run: time and outputs per communication point.
pub struct PulseRun {
    pub time: Vec<f64>,
    pub moment: Vec<f64>,
    pub outputs: Vec<[f64; OUTPUTS.len()]>,
    pub fell_at: Option<f64>,
    pub root: Option<(f64, f64)>,
}

impl PulseRun {
    pub fn peak_sway(&self) -> (f64, f64) {
        self.time
            .iter()
            .zip(&self.outputs)
            .map(|(&t, o)| (t, o[0].abs()))
            .fold((0.0, 0.0), |best, (t, v)| if v > best.1 { (t, v) } else { best })
    }

    pub fn settling_time(&self, onset: f64) -> Option<f64> {
        let (_, peak) = self.peak_sway();
        let last_outside = self.time.iter().zip(&self.outputs).rev().find(|(_, o)| o[0].abs() > 0.05 * peak)?;
        let t_last = *last_outside.0;
        if self.fell_at.is_some() || t_last >= *self.time.last()? {
            None
        } else {
            Some(t_last - onset)
        }
    }
}

/// Runs the experiment on the FMU at `fmu`.
pub fn run_on_fmu(fmu: &std::path::Path, e: &PulseExperiment) -> Result<PulseRun, String> {
    let mut instance = LoadedFmu::open(fmu, "pulse")?;
    for (name, value) in &e.parameters {
        instance.set_real(name, *value)?;
    }
    instance.initialize(0.0, e.tolerance)?;
    let vrs: Vec<u32> = OUTPUTS.iter().map(|n| instance.value_reference(n)).collect::<Result<_, _>>()?;
    let root_vrs = [instance.value_reference("lambda_re")?, instance.value_reference("lambda_im")?];
    let mut root = [0.0; 2];
    let root = instance.get_reals(&root_vrs, &mut root).ok().map(|_| (root[0], root[1]));
    let times = e.communication_times();
    let mut run = PulseRun { time: Vec::with_capacity(times.len()), moment: Vec::new(), outputs: Vec::new(), fell_at: None, root };
    let mut values = [0.0; OUTPUTS.len()];
    for (k, &t) in times.iter().enumerate() {
        let next = times.get(k + 1).copied();
        let moment = next.map_or(0.0, |t_next| e.moment_over(t, t_next));
        instance.get_reals(&vrs, &mut values)?;
        run.time.push(t);
        run.moment.push(moment);
        run.outputs.push(values);
        let Some(t_next) = next else { break };
        instance.set_real("M_p", moment)?;
        if instance.do_step(t, t_next - t)? == DISCARD {
            // The FMU stopped at the fall, inside this communication step: its time and
            // state are the last row (the start of the step was reported as the fall time,
            // and the peak sway missed the fall).
            let t_fall = instance.last_successful_time()?;
            instance.get_reals(&vrs, &mut values)?;
            run.time.push(t_fall);
            run.moment.push(moment);
            run.outputs.push(values);
            run.fell_at = Some(t_fall);
            break;
        }
    }
    Ok(run)
}

fn write_csv(path: &std::path::Path, run: &PulseRun) -> Result<(), String> {
    let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(|e| format!("{}: {e}", path.display()))?);
    let header = format!("time,M_p,{}\n", OUTPUTS.join(","));
    out.write_all(header.as_bytes()).map_err(|e| e.to_string())?;
    for ((t, m), o) in run.time.iter().zip(&run.moment).zip(&run.outputs) {
        let row: Vec<String> = o.iter().map(|v| format!("{v:e}")).collect();
        writeln!(out, "{t},{m},{}", row.join(",")).map_err(|e| e.to_string())?;
    }
    Ok(())
}

fn write_svg(path: &std::path::Path, run: &PulseRun, e: &PulseExperiment) -> Result<(), String> {
    let deg: Vec<(f64, f64)> = run.time.iter().zip(&run.outputs).map(|(&t, o)| (t, o[0].to_degrees())).collect();
    let (_, peak) = run.peak_sway();
    let ymax = (peak.to_degrees() * 1.15).max(1e-3);
    let t_end = *run.time.last().unwrap_or(&e.stop_time);
    let area = SVGBackend::new(path, (900, 500)).into_drawing_area();
    area.fill(&WHITE).map_err(|e| e.to_string())?;
    let title = format!("Sway after a {} N.m push of {} s", e.amplitude, e.duration);
    let mut chart = ChartBuilder::on(&area)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..t_end, -ymax..ymax)
        .map_err(|e| e.to_string())?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc("theta [deg]")
        .draw()
        .map_err(|e| e.to_string())?;
    chart
        .draw_series(std::iter::once(Rectangle::new(
            [(e.onset, -ymax), (e.onset + e.duration, ymax)],
            RGBColor(255, 200, 120).mix(0.4).filled(),
        )))
        .map_err(|e| e.to_string())?
        .label("push M_p")
        .legend(|(x, y)| Rectangle::new([(x, y - 5), (x + 15, y + 5)], RGBColor(255, 200, 120).filled()));
    chart
        .draw_series(LineSeries::new(deg, &BLUE))
        .map_err(|e| e.to_string())?
        .label("theta (forward positive)")
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 15, y)], BLUE));
    chart.configure_series_labels().border_style(BLACK).background_style(WHITE).draw().map_err(|e| e.to_string())?;
    area.present().map_err(|e| e.to_string())?;
    Ok(())
}

pub fn run_pulse(options: &PulseArgs) -> Result<(), String> {
    let experiment = experiment(options)?;
    let fmu = pack_fmu(&default_fmu_path()?)?;
    println!("packed {}", fmu.display());
    let run = run_on_fmu(&fmu, &experiment)?;
    std::fs::create_dir_all(&experiment.out_dir).map_err(|e| format!("{}: {e}", experiment.out_dir.display()))?;
    let csv = experiment.out_dir.join("pulse.csv");
    let svg = experiment.out_dir.join("pulse.svg");
    write_csv(&csv, &run)?;
    write_svg(&svg, &run, &experiment)?;
    let params: Vec<String> = experiment.parameters.iter().map(|(n, v)| format!("{n} = {}", reflex_model::show_number(*v))).collect();
    println!("pulse of {} N.m at {} s for {} s; {}", experiment.amplitude, experiment.onset, experiment.duration, params.join(", "));
    let (t_peak, peak) = run.peak_sway();
    println!("peak sway: {:.4} deg at t = {:.3} s", peak.to_degrees(), t_peak);
    match (run.fell_at, run.settling_time(experiment.onset)) {
        (Some(t), _) => println!("the body fell at t = {t:.3} s"),
        (None, Some(ts)) => println!("settling time (to 5 % of peak, from onset): {ts:.3} s"),
        (None, None) => println!("settling time: not settled within {} s", experiment.stop_time),
    }
    if let Some((re, im)) = run.root {
        println!("rightmost root reported by the FMU: {re:.4} ± {im:.4}j 1/s");
    }
    if let Some(note) = sampling_note(experiment.step, run.root) {
        println!("{note}");
    }
    println!("wrote {} and {}", csv.display(), svg.display());
    Ok(())
}
