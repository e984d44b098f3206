//! One experiment as `fmpy.simulate_fmu(fmu, fmi_type='CoSimulation', ...)` runs it on
//! ReflexStance.fmu (fmpy 0.3.32, fmpy/simulation.py, `simulateCS` and `Input`), on the
//! simulation the FMU wraps: the same communication points (the output grid, cut at the
//! input table's events and at the stop time: the FMU handles variable steps), the inputs
//! set at the start of each step by fmpy's rules (discrete M_p and tunable parameters
//! held, continuous inputs interpolated linearly), one row per communication point, and
//! after a fall the row at the fall, where fmpy stops on fmi2Discard with fmi2Terminated.

use reflex_model::rhs::Inputs;
use reflex_model::Params;
use reflex_sim::simulation::{Reported, Simulation, SimulationError, SimulationSettings};
use reflex_sim::simulation::{honoured_tolerance, DEFAULT_RTOL};
use reflex_sim::variables::{by_name, Binding, Causality, Variability, Variable};

#[derive(Debug)]
pub enum ExperimentError {
    /// What the FMU (or fmpy) would refuse: raised as ValueError.
    BadInput(String),
    /// The integration failed: RuntimeError.
    Failed(String),
}

impl ExperimentError {
    pub fn in_experiment(self, index: usize) -> Self {
        match self {
            ExperimentError::BadInput(r) => ExperimentError::BadInput(format!("experiment {index}: {r}")),
            ExperimentError::Failed(r) => ExperimentError::Failed(format!("experiment {index}: {r}")),
        }
    }
}

fn bad(reason: impl Into<String>) -> ExperimentError {
    ExperimentError::BadInput(reason.into())
}

/// Python's math.isclose with its defaults, which fmpy's stepping uses.
fn isclose(a: f64, b: f64) -> bool {
    a == b || (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// Parameters from start values (inputs and outputs refused), validated as the FMU does.
pub fn params_of(start_values: &[(String, f64)]) -> Result<Params, ExperimentError> {
    let mut params = Params::default();
    let mut inputs = Inputs::default();
    apply_start_values(start_values, &mut params, &mut inputs)?;
    params.validate().map_err(|e| bad(e.to_string()))?;
    Ok(params)
}

fn apply_start_values(start_values: &[(String, f64)], params: &mut Params, inputs: &mut Inputs) -> Result<(), ExperimentError> {
    for (name, value) in start_values {
        let variable = by_name(name).ok_or_else(|| bad(format!("start value for `{name}`: the model has no variable of that name")))?;
        if !value.is_finite() {
            return Err(bad(format!("start value {name} = {value} is not a finite number")));
        }
        match variable.binding {
            Binding::Param(field) => *field(params) = *value,
            Binding::Input(field) => *field(inputs) = *value,
            Binding::Reported(_) => {
                let what = if variable.causality == Causality::CalculatedParameter { "a calculated parameter" } else { "an output" };
                return Err(bad(format!("start value for `{name}`: {name} is {what}, it cannot be set")));
            }
        }
    }
    Ok(())
}

#[derive(Clone, Copy)]
enum Target {
    Input(fn(&mut Inputs) -> &mut f64),
    Param(fn(&mut Params) -> &mut f64),
}

struct InputColumn {
    target: Target,
    /// fmpy's discrete rule (M_p and tunable parameters) or linear interpolation.
    discrete: bool,
    values: Vec<f64>,
}

/// The `input` table: its time column and the columns of inputs or tunable parameters.
pub struct InputTable {
    time: Vec<f64>,
    columns: Vec<InputColumn>,
    /// fmpy's `Input.findEvents`: repeated time points and changes of a discrete column,
    /// sorted, infinity last.
    events: Vec<f64>,
}

impl InputTable {
    pub fn new(time: Vec<f64>, columns: Vec<(String, Vec<f64>)>) -> Result<Self, ExperimentError> {
        if time.is_empty() {
            return Err(bad("input: the table has no rows"));
        }
        if let Some(t) = time.iter().find(|t| !t.is_finite()) {
            return Err(bad(format!("input: time {t} is not finite")));
        }
        if time.windows(2).any(|w| w[1] < w[0]) {
            return Err(bad("input: the time column decreases somewhere; fmpy interpolates a table sorted by time"));
        }
        let mut parsed = Vec::with_capacity(columns.len());
        for (name, values) in columns {
            let variable: &Variable = by_name(&name).ok_or_else(|| bad(format!("input column `{name}`: the model has no variable of that name")))?;
            let target = match variable.binding {
                Binding::Input(field) => Target::Input(field),
                Binding::Param(field) if variable.variability == Variability::Tunable => Target::Param(field),
                _ => return Err(bad(format!("input column `{name}`: only inputs and tunable parameters can be given as functions of time"))),
            };
            if let Some(v) = values.iter().find(|v| !v.is_finite()) {
                return Err(bad(format!("input column `{name}`: value {v} is not a finite number")));
            }
            let discrete = matches!(variable.variability, Variability::Discrete | Variability::Tunable);
            parsed.push(InputColumn { target, discrete, values });
        }
        let mut events = vec![f64::INFINITY];
        if time.len() >= 2 {
            for i in 0..time.len() - 1 {
                if time[i + 1] == time[i] {
                    events.push(time[i]);
                }
                if parsed.iter().any(|c| c.discrete && c.values[i + 1] != c.values[i]) {
                    events.push(time[i + 1]);
                }
            }
        }
        events.sort_by(f64::total_cmp);
        events.dedup();
        Ok(InputTable { time, columns: parsed, events })
    }

    /// fmpy's `Input.nextEvent`.
    fn next_event(&self, time: f64) -> f64 {
        self.events.iter().copied().find(|&t| t > time && !isclose(t, time)).unwrap_or(f64::INFINITY)
    }

    /// fmpy's `Input.interpolate` for one column.
    fn value(&self, column: &InputColumn, time: f64, after_event: bool) -> f64 {
        let (t, v) = (&self.time, &column.values);
        let n = t.len();
        if n < 2 {
            return v[0];
        }
        // numpy.searchsorted (side 'left'): the first index with t[i] >= time.
        let i0 = t.partition_point(|&ti| ti < time);
        if i0 == 0 {
            return v[0];
        }
        if i0 == n {
            return v[n - 1];
        }
        if column.discrete {
            let mut i = i0 - 1;
            if after_event {
                while i + 1 < n && (t[i + 1] < time || isclose(time, t[i + 1])) {
                    i += 1;
                }
            }
            return v[i];
        }
        if isclose(time, t[i0]) && i0 < n - 1 && isclose(t[i0], t[i0 + 1]) {
            let mut i = i0;
            if after_event {
                while i < n - 1 && isclose(t[i], t[i + 1]) {
                    i += 1;
                }
            }
            return v[i];
        }
        let (i0, i1) = (i0 - 1, i0);
        let w0 = (t[i1] - time) / (t[i1] - t[i0]);
        let w1 = 1.0 - w0;
        w0 * v[i0] + w1 * v[i1]
    }

    /// `Input.apply`: the columns' values at `time` into `inputs` and `params`.
    fn apply(&self, time: f64, after_event: bool, inputs: &mut Inputs, params: &mut Params) {
        for column in &self.columns {
            let value = self.value(column, time, after_event);
            match column.target {
                Target::Input(field) => *field(inputs) = value,
                Target::Param(field) => *field(params) = value,
            }
        }
    }

    /// Row `k` as the values held over step `k` (held steps: one row per step).
    fn apply_row(&self, k: usize, inputs: &mut Inputs, params: &mut Params) {
        for column in &self.columns {
            let value = column.values[k];
            match column.target {
                Target::Input(field) => *field(inputs) = value,
                Target::Param(field) => *field(params) = value,
            }
        }
    }

    fn has_params(&self) -> bool {
        self.columns.iter().any(|c| matches!(c.target, Target::Param(_)))
    }
}

#[derive(Clone, Copy)]
enum Column {
    State { index: usize, times_l_m0: bool },
    Reported(fn(&Reported) -> f64),
    Calculated(fn(&Reported) -> f64),
    Param(fn(&mut Params) -> &mut f64),
    Input(fn(&mut Inputs) -> &mut f64),
}

/// Rows of `time` and the outputs, flat.
pub struct Run {
    pub values: Vec<f64>,
    pub rows: usize,
    pub fell_at: Option<f64>,
}

/// How the communication points are laid out and the inputs applied.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stepping {
    /// fmpy's `simulateCS`: points `start + n interval` cut at the input table's events and
    /// at the stop time, each step `next - time`, the table interpolated by fmpy's rules
    /// (and applied in initialization mode).
    Fmpy,
    /// `fmi2DoStep(start + k interval, interval)` for k = 0 .. n-1, n = (stop - start) /
    /// interval, row k of the input table held over step k and none applied before the
    /// first step: the master loop of `reflexstance.fmu.run` (and of most hand-written ones).
    HeldSteps,
}

pub struct Experiment {
    stepping: Stepping,
    params: Params,
    inputs: Inputs,
    settings: SimulationSettings,
    stop_time: f64,
    output_interval: f64,
    input: Option<InputTable>,
    columns: Vec<Column>,
}

impl Experiment {
    /// Checks everything the FMU and fmpy would refuse; the warnings are those the FMU logs
    /// when it holds a tolerance at its bounds.
    pub fn new(
        start_values: &[(String, f64)],
        stop_time: f64,
        output_interval: f64,
        input: Option<InputTable>,
        output: &[String],
        relative_tolerance: Option<f64>,
        start_time: f64,
        stepping: Stepping,
    ) -> Result<(Experiment, Vec<String>), ExperimentError> {
        let mut warnings = Vec::new();
        if !start_time.is_finite() {
            return Err(bad(format!("start_time = {start_time} is not finite")));
        }
        if !(stop_time.is_finite() && stop_time >= start_time) {
            return Err(bad(format!("stop_time = {stop_time} is not a finite time at or after start_time = {start_time}")));
        }
        if !(output_interval.is_finite() && output_interval > 0.0) {
            return Err(bad(format!("output_interval = {output_interval} is not a positive finite time step")));
        }
        let rtol = match relative_tolerance {
            None => DEFAULT_RTOL,
            Some(tol) if !(tol.is_finite() && tol > 0.0) => {
                return Err(bad(format!("relative_tolerance = {tol} is not a positive finite number")));
            }
            Some(tol) => {
                let (used, warning) = honoured_tolerance("relative_tolerance", tol);
                warnings.extend(warning);
                used
            }
        };
        let mut params = Params::default();
        let mut inputs = Inputs::default();
        apply_start_values(start_values, &mut params, &mut inputs)?;
        match (stepping, &input) {
            // fmpy sets the input table's values at the start in initialization mode.
            (Stepping::Fmpy, Some(table)) => table.apply(start_time, false, &mut inputs, &mut params),
            (Stepping::HeldSteps, Some(table)) => {
                let steps = held_step_count(start_time, stop_time, output_interval)?;
                if table.time.len() != steps {
                    return Err(bad(format!("input: {} rows for {steps} held steps (one row per step)", table.time.len())));
                }
            }
            (_, None) => {}
        }
        if stepping == Stepping::HeldSteps {
            held_step_count(start_time, stop_time, output_interval)?;
        }
        params.validate().map_err(|e| bad(e.to_string()))?;
        let mut columns = Vec::with_capacity(output.len());
        for name in output {
            let variable = by_name(name).ok_or_else(|| bad(format!("output `{name}`: the model has no variable of that name")))?;
            columns.push(match (variable.binding, variable.state_component) {
                (_, Some(c)) => Column::State { index: c.index, times_l_m0: c.times_l_m0 },
                (Binding::Reported(get), None) if variable.causality == Causality::CalculatedParameter => Column::Calculated(get),
                (Binding::Reported(get), None) => Column::Reported(get),
                (Binding::Param(field), None) => Column::Param(field),
                (Binding::Input(field), None) => Column::Input(field),
            });
        }
        let settings = SimulationSettings { start_time, rtol, ..SimulationSettings::default() };
        Ok((Experiment { stepping, params, inputs, settings, stop_time, output_interval, input, columns }, warnings))
    }

    fn row(&self, sim: &mut Simulation, time: f64, calculated: &mut Option<(Params, Reported)>, out: &mut Vec<f64>) {
        out.push(time);
        let l_m0 = sim.params().l_m0;
        let needs_forces = self.columns.iter().any(|c| matches!(c, Column::Reported(_)));
        let reported = if needs_forces { sim.outputs() } else { Reported::default() };
        for column in &self.columns {
            let value = match *column {
                Column::State { index, times_l_m0 } => {
                    let x = sim.state_component(index);
                    if times_l_m0 { x * l_m0 } else { x }
                }
                Column::Reported(get) => get(&reported),
                Column::Calculated(get) => {
                    let fresh = matches!(calculated, Some((p, _)) if p == sim.params());
                    if !fresh {
                        *calculated = Some((sim.params().clone(), calculated_values(sim)));
                    }
                    get(&calculated.as_ref().expect("just set").1)
                }
                Column::Param(field) => *field(&mut sim.params().clone()),
                Column::Input(field) => *field(&mut sim.inputs()),
            };
            out.push(value);
        }
    }

    pub fn run(&self) -> Result<Run, ExperimentError> {
        match self.stepping {
            Stepping::Fmpy => self.run_as_fmpy(),
            Stepping::HeldSteps => self.run_held_steps(),
        }
    }

    /// `Stepping::HeldSteps`: the FMU's target of step k is `start + k interval + interval`,
    /// as fmi2DoStep computes it from what this master passes.
    fn run_held_steps(&self) -> Result<Run, ExperimentError> {
        let mut sim = Simulation::new(self.params.clone(), self.settings).map_err(refused)?;
        sim.set_inputs(self.inputs).map_err(refused)?;
        let start_time = self.settings.start_time;
        let steps = held_step_count(start_time, self.stop_time, self.output_interval)?;
        let mut values = Vec::with_capacity((steps + 2) * (self.columns.len() + 1));
        let mut calculated = None;
        self.row(&mut sim, start_time, &mut calculated, &mut values);
        let mut rows = 1;
        let mut fell_at = None;
        let mut inputs = self.inputs;
        let mut params = self.params.clone();
        for k in 0..steps {
            let time = start_time + k as f64 * self.output_interval;
            if let Some(table) = &self.input {
                table.apply_row(k, &mut inputs, &mut params);
                if table.has_params() && &params != sim.params() {
                    sim.set_params(params.clone()).map_err(refused)?;
                }
                sim.set_inputs(inputs).map_err(refused)?;
            }
            let target = time + self.output_interval;
            fell_at = self.advance(&mut sim, target, &mut calculated, &mut values)?;
            rows += 1;
            if fell_at.is_some() {
                break;
            }
            self.row(&mut sim, target, &mut calculated, &mut values);
        }
        Ok(Run { values, rows, fell_at })
    }

    /// Advances to `target`; at a fall records the row at the fall and returns its time, where
    /// the FMU's master ends the run (fmi2Discard with fmi2Terminated).
    fn advance(&self, sim: &mut Simulation, target: f64, calculated: &mut Option<(Params, Reported)>, values: &mut Vec<f64>) -> Result<Option<f64>, ExperimentError> {
        match sim.advance(target) {
            Ok(()) => Ok(None),
            Err(SimulationError::Fell { time: fall, .. }) => {
                let at = sim.time();
                self.row(sim, at, calculated, values);
                Ok(Some(fall))
            }
            Err(other) => Err(ExperimentError::Failed(format!("at t = {} s: {other}", sim.time()))),
        }
    }

    /// fmpy's `simulateCS` loop for an FMU that handles variable communication steps.
    fn run_as_fmpy(&self) -> Result<Run, ExperimentError> {
        let mut sim = Simulation::new(self.params.clone(), self.settings).map_err(refused)?;
        sim.set_inputs(self.inputs).map_err(refused)?;
        let start_time = self.settings.start_time;
        let steps = ((self.stop_time - start_time) / self.output_interval).ceil().max(0.0) as usize;
        let mut values = Vec::with_capacity((steps + 2) * (self.columns.len() + 1));
        let mut calculated = None;
        let mut time = start_time;
        self.row(&mut sim, time, &mut calculated, &mut values);
        let mut rows = 1;
        let mut n_steps: u64 = 0;
        let mut fell_at = None;
        let mut inputs = self.inputs;
        let mut params = self.params.clone();
        while !(time > self.stop_time || isclose(time, self.stop_time)) {
            let next_regular = start_time + (n_steps + 1) as f64 * self.output_interval;
            let mut next = next_regular;
            if let Some(table) = &self.input {
                let next_event = table.next_event(time);
                if next > next_event && !isclose(next, next_event) {
                    next = next_event;
                }
            }
            if next > self.stop_time && !isclose(next, self.stop_time) {
                next = self.stop_time;
            }
            let step = next - time;
            if let Some(table) = &self.input {
                table.apply(time, true, &mut inputs, &mut params);
                if table.has_params() && &params != sim.params() {
                    sim.set_params(params.clone()).map_err(refused)?;
                }
                sim.set_inputs(inputs).map_err(refused)?;
            }
            // The FMU's target: the master's communication point plus its step.
            fell_at = self.advance(&mut sim, time + step, &mut calculated, &mut values)?;
            rows += 1;
            if fell_at.is_some() {
                break;
            }
            time = next;
            self.row(&mut sim, time, &mut calculated, &mut values);
            if isclose(time, next_regular) {
                n_steps += 1;
            }
        }
        Ok(Run { values, rows, fell_at })
    }
}

/// What the FMU refuses (a parameter, the delay, the equilibrium, an input) is bad input
/// (ValueError); the rest a failed integration.
fn refused(e: SimulationError) -> ExperimentError {
    match e {
        SimulationError::Params(_) | SimulationError::DelayTooLarge { .. } | SimulationError::Equilibrium(_) | SimulationError::InputNotFinite { .. } => bad(e.to_string()),
        other => ExperimentError::Failed(other.to_string()),
    }
}

/// The number of held steps of `interval` from `start` to `stop`: refused unless `stop -
/// start` is a whole number of them (to 1e-9 relative, as reflexstance.fmu.run checks).
fn held_step_count(start: f64, stop: f64, interval: f64) -> Result<usize, ExperimentError> {
    let span = stop - start;
    let steps = (span / interval).round();
    if !(steps >= 1.0 && (steps * interval - span).abs() <= 1e-9 * span.abs().max(1.0)) {
        return Err(bad(format!("held steps: stop_time - start_time = {span} s is not a positive multiple of output_interval = {interval} s")));
    }
    Ok(steps as usize)
}

/// The calculated parameters as the FMU reports them: NaN where the analysis has none.
fn calculated_values(sim: &Simulation) -> Reported {
    match sim.stability() {
        Ok(r) => Reported { lambda_re: r.lambda_re, lambda_im: r.lambda_im, kp_min: r.kp_min.unwrap_or(f64::NAN), k_ankle: r.k_ankle, ..Reported::default() },
        Err(_) => Reported { lambda_re: f64::NAN, lambda_im: f64::NAN, kp_min: f64::NAN, k_ankle: f64::NAN, ..Reported::default() },
    }
}

/// The experiments on `threads` threads, each taking the next one not yet taken; results
/// in the order of `experiments`.
pub fn run_all(experiments: &[Experiment], threads: usize) -> Vec<Result<Run, ExperimentError>> {
    map_all(experiments, threads, Experiment::run)
}

/// `work` on every item on `threads` threads, each taking the next one not yet taken;
/// results in the order of `items`.
pub fn map_all<I: Sync, T: Send>(items: &[I], threads: usize, work: impl Fn(&I) -> T + Sync) -> Vec<T> {
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Mutex;
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<T>>> = Mutex::new((0..items.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..threads.min(items.len()) {
            scope.spawn(|| loop {
                let index = next.fetch_add(1, Ordering::Relaxed);
                let Some(item) = items.get(index) else { break };
                let done = work(item);
                results.lock().expect("no thread panics holding it")[index] = Some(done);
            });
        }
    });
    results.into_inner().expect("threads joined").into_iter().map(|r| r.expect("every item done")).collect()
}
