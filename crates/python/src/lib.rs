//! `reflexstance._native`: the stance simulation stepped as fmpy's `simulate_fmu` steps the
//! FMU (same communication points, same input rules, same rows), without a Python call per
//! step, and the stability analysis. The Python wrapper (python/reflexstance/native.py)
//! turns numpy arrays into the plain lists taken here and the bytes returned into a
//! structured array.

mod experiment;
mod identify;

mod sweep;

use experiment::{Experiment, ExperimentError, InputTable, Run, Stepping};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use reflex_analysis::figures::{gain_chart, GainChartRequest};
use reflex_model::Params;
use reflex_sim::push_summary::Push;
use reflex_sim::model_description::{causality_name, variability_name};
use reflex_stability::{rightmost_roots, ReflexLoop, RootOptions};

fn to_py_err(error: ExperimentError) -> PyErr {
    match error {
        ExperimentError::BadInput(reason) => PyValueError::new_err(reason),
        ExperimentError::Failed(reason) => PyRuntimeError::new_err(reason),
    }
}

type RunResult<'py> = (Bound<'py, PyBytes>, usize, Option<f64>);

fn as_python<'py>(py: Python<'py>, run: Run) -> RunResult<'py> {
    let bytes: Vec<u8> = run.values.iter().flat_map(|v| v.to_ne_bytes()).collect();
    (PyBytes::new(py, &bytes), run.rows, run.fell_at)
}

/// The experiment of the keyword arguments of `simulate`, checked.
#[allow(clippy::too_many_arguments)]
fn experiment_of(
    start_values: &[(String, f64)],
    stop_time: f64,
    output_interval: f64,
    input_time: Option<Vec<f64>>,
    input_columns: Vec<(String, Vec<f64>)>,
    output: &[String],
    relative_tolerance: Option<f64>,
    start_time: f64,
    held_steps: bool,
) -> Result<(Experiment, Vec<String>), ExperimentError> {
    let input = match input_time {
        Some(time) => Some(InputTable::new(time, input_columns)?),
        None => None,
    };
    let stepping = if held_steps { Stepping::HeldSteps } else { Stepping::Fmpy };
    Experiment::new(start_values, stop_time, output_interval, input, output, relative_tolerance, start_time, stepping)
}

/// One experiment: (rows as native-endian f64 bytes, number of rows, fall time or None),
/// and the warnings (tolerances clamped) in a list. `held_steps`: `Stepping::HeldSteps`
/// (reflexstance.fmu.run's master loop) instead of fmpy's.
#[pyfunction]
#[pyo3(signature = (start_values, stop_time, output_interval, input_time, input_columns, output, relative_tolerance, start_time, held_steps=false))]
#[allow(clippy::too_many_arguments)]
fn simulate<'py>(
    py: Python<'py>,
    start_values: Vec<(String, f64)>,
    stop_time: f64,
    output_interval: f64,
    input_time: Option<Vec<f64>>,
    input_columns: Vec<(String, Vec<f64>)>,
    output: Vec<String>,
    relative_tolerance: Option<f64>,
    start_time: f64,
    held_steps: bool,
) -> PyResult<(RunResult<'py>, Vec<String>)> {
    let (experiment, warnings) =
        experiment_of(&start_values, stop_time, output_interval, input_time, input_columns, &output, relative_tolerance, start_time, held_steps)
            .map_err(to_py_err)?;
    let run = py.detach(|| experiment.run()).map_err(to_py_err)?;
    Ok((as_python(py, run), warnings))
}

/// Independent experiments differing in their start values, on `threads` threads (all
/// cores when None), results in the order given. Every experiment is checked before any
/// runs; the first failure (in list order) is raised, with its index.
#[pyfunction]
#[pyo3(signature = (list_of_start_values, stop_time, output_interval, input_time, input_columns, output, relative_tolerance, start_time, threads, held_steps=false))]
#[allow(clippy::too_many_arguments)]
fn simulate_many<'py>(
    py: Python<'py>,
    list_of_start_values: Vec<Vec<(String, f64)>>,
    stop_time: f64,
    output_interval: f64,
    input_time: Option<Vec<f64>>,
    input_columns: Vec<(String, Vec<f64>)>,
    output: Vec<String>,
    relative_tolerance: Option<f64>,
    start_time: f64,
    threads: Option<usize>,
    held_steps: bool,
) -> PyResult<(Vec<RunResult<'py>>, Vec<String>)> {
    let mut experiments = Vec::with_capacity(list_of_start_values.len());
    let mut warnings = Vec::new();
    for (index, start_values) in list_of_start_values.iter().enumerate() {
        let (experiment, w) = experiment_of(
            start_values,
            stop_time,
            output_interval,
            input_time.clone(),
            input_columns.clone(),
            &output,
            relative_tolerance,
            start_time,
            held_steps,
        )
        .map_err(|e| to_py_err(e.in_experiment(index)))?;
        if index == 0 {
            warnings = w;
        }
        experiments.push(experiment);
    }
    let threads = threads
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    let runs = py.detach(|| experiment::run_all(&experiments, threads));
    let mut results = Vec::with_capacity(runs.len());
    for (index, run) in runs.into_iter().enumerate() {
        results.push(as_python(py, run.map_err(|e| to_py_err(e.in_experiment(index)))?));
    }
    Ok((results, warnings))
}

/// The calculated parameters: (lambda_re, lambda_im, kp_min, K_ankle, warning). Where the
/// FMU reports NaN with a warning, the values are NaN and the warning is the FMU's reason.
#[pyfunction]
fn stability(py: Python<'_>, start_values: Vec<(String, f64)>) -> PyResult<(f64, f64, f64, f64, Option<String>)> {
    let params = experiment::params_of(&start_values).map_err(to_py_err)?;
    Ok(py.detach(|| match reflex_stability::stability_report(&params) {
        Ok(report) => {
            let warning = match report.kp_min {
                Some(_) => None,
                None => {
                    let reason = ReflexLoop::new(&params)
                        .and_then(|l| l.fold_kp())
                        .err()
                        .map_or_else(|| "the fold gain is not a finite number".to_string(), |e| e.to_string());
                    Some(format!("kp_min is NaN: {reason}; lambda_re, lambda_im and K_ankle are available."))
                }
            };
            (report.lambda_re, report.lambda_im, report.kp_min.unwrap_or(f64::NAN), report.k_ankle, warning)
        }
        Err(reason) => (
            f64::NAN,
            f64::NAN,
            f64::NAN,
            f64::NAN,
            Some(format!(
                "lambda_re, lambda_im, kp_min and K_ankle are NaN: the stability analysis has no answer for this parameter set, because {reason}."
            )),
        ),
    }))
}

/// The `count` rightmost characteristic roots of the linearised DDE (one per conjugate
/// pair, im >= 0, by decreasing real part) as (re, im) pairs.
#[pyfunction]
fn roots(py: Python<'_>, start_values: Vec<(String, f64)>, count: usize) -> PyResult<Vec<(f64, f64)>> {
    if count == 0 {
        return Err(PyValueError::new_err("count = 0: ask for at least one root"));
    }
    let params: Params = experiment::params_of(&start_values).map_err(to_py_err)?;
    py.detach(|| {
        let dde = ReflexLoop::new(&params)?.dde_at_params()?;
        rightmost_roots(&dde, count, &RootOptions::default())
    })
    .map(|roots| roots.iter().map(|r| (r.re, r.im)).collect())
    .map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The fold and Hopf curves in the (kp, kv) plane for each combination of `taus`, `us` and
/// `kfs` with the other parameters from `start_values`: the JSON of `reflex-stance chart
/// --json` (schema in docs/analysis.md). Refused with the command line's reasons.
#[pyfunction]
#[pyo3(signature = (start_values, taus, us, kfs, regions))]
fn chart(py: Python<'_>, start_values: Vec<(String, f64)>, taus: Option<Vec<f64>>, us: Option<Vec<f64>>, kfs: Option<Vec<f64>>, regions: bool) -> PyResult<String> {
    if start_values.iter().any(|(name, _)| name == "kp" || name == "kv") {
        return Err(PyValueError::new_err("kp and kv are the chart's axes: give the other parameters only"));
    }
    let base = experiment::params_of(&start_values).map_err(to_py_err)?;
    let mut request = GainChartRequest::new(base);
    request.taus = taus.unwrap_or(request.taus);
    request.us = us.unwrap_or(request.us);
    request.kfs = kfs.unwrap_or(request.kfs);
    request.regions = regions;
    request.check().map_err(|e| PyValueError::new_err(e.to_string()))?;
    request.title = request.default_title();
    let chart = py.detach(|| gain_chart(&request)).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    serde_json::to_string(&chart).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Every variable of the model in value-reference order: (name, causality, variability,
/// unit, start value or None, description), as modelDescription.xml declares them.
#[pyfunction]
fn variables() -> Vec<(&'static str, &'static str, &'static str, &'static str, Option<f64>, &'static str)> {
    reflex_sim::variables::VARIABLES
        .iter()
        .map(|v| (v.name, causality_name(v.causality), variability_name(v.variability), v.unit, v.start(), v.description))
        .collect()
}

/// The model's variable names in value-reference order (the order of modelDescription.xml,
/// in which fmpy records the outputs asked for).
#[pyfunction]
fn variable_names() -> Vec<&'static str> {
    reflex_sim::variables::VARIABLES.iter().map(|v| v.name).collect()
}

fn push_of(amplitude: f64, duration: f64, onset: f64, t_end: f64) -> Push {
    Push { amplitude, duration, onset, t_end }
}

/// The sweep rows of pulse experiments that differ in their start values: `n` held steps of
/// `h` with the per-step input `columns` (M_p), theta recorded at `tolerance`, each
/// simulated and summarised (`reflex_sim::push_summary`) on one of `threads` threads with
/// the GIL released. Per experiment ((status, the floats of `row_fields()`), None) or, where
/// it is refused or fails, (None, the reason).
#[pyfunction]
#[pyo3(signature = (list_of_start_values, n, h, columns, amplitude, duration, onset, t_end, tolerance, threads))]
#[allow(clippy::too_many_arguments)]
fn pulse_rows(
    py: Python<'_>,
    list_of_start_values: Vec<Vec<(String, f64)>>,
    n: usize,
    h: f64,
    columns: Vec<(String, Vec<f64>)>,
    amplitude: f64,
    duration: f64,
    onset: f64,
    t_end: f64,
    tolerance: Option<f64>,
    threads: Option<usize>,
) -> Vec<(Option<sweep::Row>, Option<String>)> {
    let push = push_of(amplitude, duration, onset, t_end);
    let threads = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1);
    py.detach(|| {
        experiment::map_all(&list_of_start_values, threads, |start_values| {
            sweep::PulseExperiment::new(start_values, n, h, &columns, tolerance)
                .and_then(|e| e.row(n, h, &push))
                .map_or_else(
                    |e| match e {
                        ExperimentError::BadInput(r) | ExperimentError::Failed(r) => (None, Some(r)),
                    },
                    |row| (Some(row), None),
                )
        })
    })
}

/// The sweep row of a recorded theta at t_k = k h (`fell_at`: the start of the step in which
/// it fell), for the calculated values (lambda_re, lambda_im, kp_min, K_ankle) of its run.
#[pyfunction]
#[pyo3(signature = (theta, h, fell_at, amplitude, duration, onset, t_end, kp, kv, tau, calculated))]
#[allow(clippy::too_many_arguments)]
fn pulse_row(theta: Vec<f64>, h: f64, fell_at: Option<f64>, amplitude: f64, duration: f64, onset: f64, t_end: f64, kp: f64, kv: f64, tau: f64, calculated: (f64, f64, f64, f64)) -> sweep::Row {
    let (lambda_re, lambda_im, kp_min, k_ankle) = calculated;
    let calc = reflex_sim::push_summary::Calculated { lambda_re, lambda_im, kp_min, k_ankle };
    let response = reflex_sim::push_summary::Response { theta: &theta, h, fell_at };
    let reflexes = reflex_sim::push_summary::Reflexes { kp, kv, tau };
    sweep::row_of(&response, &push_of(amplitude, duration, onset, t_end), &reflexes, &calc)
}

/// The names of the floats of a row of `pulse_rows` and `pulse_row`, in order.
#[pyfunction]
fn row_fields() -> Vec<&'static str> {
    sweep::ROW_FIELDS.to_vec()
}

/// The decay fit of the free oscillation y(t_k = t0 + k h) on [t_start, t_stop] (with a
/// fitted offset if `offset`): (sigma_envelope, omega_crossings, sigma, omega, amplitude,
/// offset, rms_residual); ValueError with the reason where there is none.
#[pyfunction]
#[pyo3(signature = (y, t0, h, t_start, t_stop, offset))]
fn fit_decay(y: Vec<f64>, t0: f64, h: f64, t_start: f64, t_stop: f64, offset: bool) -> PyResult<(f64, f64, f64, f64, f64, f64, f64)> {
    let samples = reflex_sim::measures::Samples { t0, h, y: &y };
    let fit = reflex_sim::measures::fit_decay(samples, t_start, t_stop, offset).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok((fit.sigma_envelope, fit.omega_crossings, fit.sigma, fit.omega, fit.amplitude, fit.offset, fit.rms_residual))
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(variable_names, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_many, m)?)?;
    m.add_function(wrap_pyfunction!(stability, m)?)?;
    m.add_function(wrap_pyfunction!(roots, m)?)?;
    m.add_function(wrap_pyfunction!(chart, m)?)?;
    m.add_function(wrap_pyfunction!(variables, m)?)?;
    m.add_function(wrap_pyfunction!(identify::simulate_recording_py, m)?)?;
    m.add_function(wrap_pyfunction!(identify::simulate_recordings, m)?)?;
    m.add_function(wrap_pyfunction!(identify::linearization, m)?)?;
    m.add_function(wrap_pyfunction!(identify::moment_response, m)?)?;

    m.add_function(wrap_pyfunction!(pulse_rows, m)?)?;
    m.add_function(wrap_pyfunction!(pulse_row, m)?)?;
    m.add_function(wrap_pyfunction!(row_fields, m)?)?;
    m.add_function(wrap_pyfunction!(fit_decay, m)?)?;
    Ok(())
}
