//! What `reflexstance.identify` needs from the core: a recorded input run through the model
//! with the sensitivities of the states to the reflex parameters (crates/sim/src/sensitivity.rs),
//! many such runs at once (finite differences for other parameters, replicates), and the
//! linearisation about the upright equilibrium (the frequency-domain fit's `H(i w)`).

use crate::experiment::{params_of, ExperimentError};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use reflex_model::{Inputs, StanceModel};
use reflex_sim::sensitivity::{simulate_recording, HeldInputs, RecordingError, RecordingRun, Sensitive};
use reflex_sim::simulation::SimulationError;

fn to_py_err(error: RecordingError) -> PyErr {
    match error {
        RecordingError::BadRecording(reason) => PyValueError::new_err(reason),
        RecordingError::Simulation(e @ (SimulationError::Params(_) | SimulationError::BadTolerance(_))) => PyValueError::new_err(e.to_string()),
        RecordingError::Simulation(e) => PyRuntimeError::new_err(e.to_string()),
    }
}

fn params(start_values: &[(String, f64)]) -> PyResult<reflex_model::Params> {
    params_of(start_values).map_err(|e| match e {
        ExperimentError::BadInput(r) | ExperimentError::Failed(r) => PyValueError::new_err(r),
    })
}

fn held_inputs(times: Vec<f64>, m_p: Vec<f64>, du_ta: Option<Vec<f64>>, du_sol: Option<Vec<f64>>) -> PyResult<HeldInputs> {
    let n = times.len();
    for (name, column) in [("M_p", Some(&m_p)), ("du_ta", du_ta.as_ref()), ("du_sol", du_sol.as_ref())] {
        if let Some(c) = column {
            if c.len() != n {
                return Err(PyValueError::new_err(format!("{name} has {} values for {n} sample times", c.len())));
            }
        }
    }
    let inputs = (0..n)
        .map(|k| Inputs {
            m_p: m_p[k],
            m_ext: 0.0,
            du_ta: du_ta.as_ref().map_or(0.0, |c| c[k]),
            du_sol: du_sol.as_ref().map_or(0.0, |c| c[k]),
        })
        .collect();
    Ok(HeldInputs { times, inputs })
}

fn sensitive(names: &[String]) -> PyResult<Vec<Sensitive>> {
    names
        .iter()
        .map(|n| Sensitive::from_name(n).ok_or_else(|| PyValueError::new_err(format!("no exact sensitivity for `{n}`: only u, kp, kv, kf, tau"))))
        .collect()
}

type RunBytes<'py> = (Bound<'py, PyBytes>, Bound<'py, PyBytes>, u64);

fn as_python<'py>(py: Python<'py>, run: &RecordingRun) -> RunBytes<'py> {
    let states: Vec<u8> = run.states.iter().flatten().flat_map(|v| v.to_ne_bytes()).collect();
    let sens: Vec<u8> = run.sensitivities.iter().flat_map(|v| v.to_ne_bytes()).collect();
    (PyBytes::new(py, &states), PyBytes::new(py, &sens), run.steps)
}

/// The recording's held input through the model: (states [n, 6] as native-endian f64 bytes,
/// sensitivities [n, P, 6] likewise, accepted steps).
#[pyfunction]
#[pyo3(name = "simulate_recording", signature = (start_values, times, m_p, sensitivities, rtol, sway=1e-3, du_ta=None, du_sol=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_recording_py<'py>(
    py: Python<'py>,
    start_values: Vec<(String, f64)>,
    times: Vec<f64>,
    m_p: Vec<f64>,
    sensitivities: Vec<String>,
    rtol: f64,
    sway: f64,
    du_ta: Option<Vec<f64>>,
    du_sol: Option<Vec<f64>>,
) -> PyResult<RunBytes<'py>> {
    let params = params(&start_values)?;
    let input = held_inputs(times, m_p, du_ta, du_sol)?;
    let which = sensitive(&sensitivities)?;
    let run = py.detach(|| simulate_recording(&params, &input, &which, rtol, sway)).map_err(to_py_err)?;
    Ok(as_python(py, &run))
}

/// [`simulate_recording_py`] for several parameter sets on `threads` threads: per set
/// (run, None) or (None, the error's message), so one failed set does not hide the others.
#[pyfunction]
#[pyo3(signature = (list_of_start_values, times, m_p, sensitivities, rtol, threads, sway=1e-3, du_ta=None, du_sol=None))]
#[allow(clippy::too_many_arguments)]
pub fn simulate_recordings<'py>(
    py: Python<'py>,
    list_of_start_values: Vec<Vec<(String, f64)>>,
    times: Vec<f64>,
    m_p: Vec<f64>,
    sensitivities: Vec<String>,
    rtol: f64,
    threads: usize,
    sway: f64,
    du_ta: Option<Vec<f64>>,
    du_sol: Option<Vec<f64>>,
) -> PyResult<Vec<(Option<RunBytes<'py>>, Option<String>)>> {
    let sets = list_of_start_values
        .iter()
        .map(|s| params(s))
        .collect::<PyResult<Vec<_>>>()?;
    let input = held_inputs(times, m_p, du_ta, du_sol)?;
    let which = sensitive(&sensitivities)?;
    let runs = py.detach(|| {
        use std::sync::atomic::{AtomicUsize, Ordering};
        use std::sync::Mutex;
        let next = AtomicUsize::new(0);
        let results: Mutex<Vec<Option<Result<RecordingRun, RecordingError>>>> = Mutex::new((0..sets.len()).map(|_| None).collect());
        std::thread::scope(|scope| {
            for _ in 0..threads.max(1).min(sets.len()) {
                scope.spawn(|| loop {
                    let index = next.fetch_add(1, Ordering::Relaxed);
                    let Some(params) = sets.get(index) else { break };
                    let run = simulate_recording(params, &input, &which, rtol, sway);
                    results.lock().expect("no thread panics holding it")[index] = Some(run);
                });
            }
        });
        results.into_inner().expect("threads joined").into_iter().map(|r| r.expect("every set ran")).collect::<Vec<_>>()
    });
    Ok(runs
        .into_iter()
        .map(|r| match r {
            Ok(run) => (Some(as_python(py, &run)), None),
            Err(e) => (None, Some(e.to_string())),
        })
        .collect())
}

/// (A0, A1, b_M, tau, SE force) of [`linearization`].
type LinearizationRows = (Vec<f64>, Vec<f64>, Vec<f64>, f64, f64);

/// The linearisation about the upright equilibrium: (A0 row-major 36, A1 row-major 36,
/// b_M 6, tau, equilibrium SE force [N]).
#[pyfunction]
pub fn linearization(py: Python<'_>, start_values: Vec<(String, f64)>) -> PyResult<LinearizationRows> {
    let params = params(&start_values)?;
    py.detach(|| {
        let model = StanceModel::new(params);
        let lin = model.linearize().map_err(|e| PyValueError::new_err(e.to_string()))?;
        let rows = |m: &reflex_model::linearization::Matrix6| (0..6).flat_map(|i| (0..6).map(move |j| m[(i, j)])).collect::<Vec<_>>();
        Ok((rows(&lin.a0), rows(&lin.a1), lin.b_moment.iter().copied().collect(), lin.tau, lin.equilibrium.force))
    })
}

/// `H(i w)` from `M_p` to theta of the linearisation at `start_values`, for each `w`
/// [rad/s]: (real parts, imaginary parts); NaN where `i w` is a characteristic root.
#[pyfunction]
pub fn moment_response(py: Python<'_>, start_values: Vec<(String, f64)>, omegas: Vec<f64>) -> PyResult<(Vec<f64>, Vec<f64>)> {
    let params = params(&start_values)?;
    py.detach(|| {
        let model = StanceModel::new(params);
        let lin = model.linearize().map_err(|e| PyValueError::new_err(e.to_string()))?;
        let h = lin.moment_response(reflex_model::rhs::THETA, &omegas);
        Ok((h.iter().map(|v| v.map_or(f64::NAN, |c| c.re)).collect(), h.iter().map(|v| v.map_or(f64::NAN, |c| c.im)).collect()))
    })
}
