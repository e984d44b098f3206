//! Reading and writing the variables: values, input derivatives and output derivatives,
//! each checked as a whole before anything changes (all or nothing), and never a NaN
//! handed back without a warning saying why.
//!
//! A calculated parameter that does not exist for valid parameters (no fold gain at u = 0,
//! no linearisation with the excitation on its clip, ...) is read as NaN with status OK, the
//! reason logged under `logStatusWarning` (the first read per parameter set whatever the
//! logging settings, every read with that category enabled). The read succeeds and its
//! values are defined, NaN meaning "does not exist" (FMI 3.0, 2.2.3: fmi3OK "the call was
//! successful, the output argument values are defined"); a warning status would end the run
//! of importers that stop at the first status above OK (fmusim) at t = 0 for these
//! parameter sets, the simulation itself being unaffected.

use super::error::{FmiError, Status};
use super::instance::Engine;
use super::logger::Category;
use super::model::Hosted;
use super::phase::Phase;
use super::report::{calculated_parameters, unavailable_message};
use super::text::{assignments, per_second_to_the};
use reflex_model::{show_number, InputSignal, ParamError, Params};
use reflex_sim::simulation::SimulationError;
use reflex_sim::variables::{Binding, Causality, Reported, Variable};

/// Whether `variable` is an output computed from the muscle forces (`Simulation::outputs`)
/// rather than a state component (`Simulation::state_outputs`).
fn is_force_output<I>(variable: &Variable<I>) -> bool {
    variable.causality == Causality::Output && variable.state_component.is_none()
}

fn lookup<S: Hosted>(vr: u32) -> Result<&'static Variable<S::Inputs>, FmiError> {
    by_value_reference::<S>(vr).ok_or(FmiError::UnknownValueReference { vr })
}

/// The row of model `S`'s table with value reference `vr`.
#[inline]
fn by_value_reference<S: Hosted>(vr: u32) -> Option<&'static Variable<S::Inputs>> {
    S::variables().get(vr as usize)
}

fn param_error_name(error: &ParamError) -> &'static str {
    match error {
        ParamError::NotFinite { name, .. } | ParamError::OutOfRange { name, .. } => name,
    }
}


impl<S: Hosted> Engine<S> {
    /// Parameters in force: the simulation's once it exists, the pending ones before.
    fn params(&self) -> &Params {
        self.data.simulation.as_ref().map(S::params).unwrap_or(&self.data.pending_params)
    }

    /// The inputs as functions of time: the simulation's, or the pending ones.
    fn input_signal(&self) -> InputSignal<S::Inputs> {
        self.data.simulation.as_ref().map(|s| *s.input_signal()).unwrap_or(self.data.pending_inputs)
    }

    /// The inputs now (before initialization: as given for the start).
    fn inputs(&self) -> S::Inputs {
        match &self.data.simulation {
            Some(simulation) => simulation.inputs(),
            None => self.data.pending_inputs.at(self.data.pending_inputs.anchor()),
        }
    }

    /// The communication point at which inputs and their derivatives are set now: the
    /// instance time once simulating; before, "the start", whatever the experiment says
    /// later (the pending signal's own anchor, relabelled to the start time when
    /// initialization ends).
    fn input_time(&self, signal: &InputSignal<S::Inputs>, after_init: bool) -> f64 {
        if after_init && self.data.simulation.is_some() { self.data.time } else { signal.anchor() }
    }

    /// Hands a new input signal to the simulation (after initialization) or keeps it as
    /// pending.
    fn replace_inputs(&mut self, signal: InputSignal<S::Inputs>, after_init: bool) -> Result<(), FmiError> {
        match self.data.simulation.as_mut().filter(|_| after_init) {
            Some(simulation) => simulation.set_input_signal(signal).map_err(|e| FmiError::InvalidExperiment(e.to_string())),
            None => {
                self.data.pending_inputs = signal;
                Ok(())
            }
        }
    }

    /// Outputs now: from the simulation, or in initialization mode from the initial state.
    /// Reading only state outputs (theta, omega, ...) skips the muscle forces.
    fn outputs(&mut self, name: &'static str, forces: bool) -> Result<Reported, FmiError> {
        match self.data.simulation.as_mut() {
            Some(simulation) if !forces => Ok(simulation.state_outputs()),
            Some(simulation) => Ok(simulation.outputs()),
            None => S::initial_outputs(&self.data.pending_params, &self.data.pending_inputs)
                .map_err(|e| FmiError::OutputUnavailable { name, reason: e.to_string() }),
        }
    }

    /// The calculated parameters for the parameters in force (see [`super::report`]).
    fn calculated_parameters(&mut self, name: &'static str) -> Result<Result<Reported, String>, FmiError> {
        let params = self.params().clone();
        let (result, computed) = calculated_parameters(&mut self.data.report, &params, name)?;
        if computed {
            self.unavailable_explained = false;
        }
        Ok(result)
    }

    /// Logs why the calculated parameters in `names` are NaN (see
    /// [`Engine::unavailable_explained`]).
    fn explain_unavailable(&mut self, function: &str, names: &[&'static str], analysis_failure: Option<&str>) {
        if self.unavailable_explained && !self.logger.is_enabled(Category::StatusWarning) {
            return;
        }
        self.unavailable_explained = true;
        if let Some(message) = unavailable_message(function, names, analysis_failure, self.params()) {
            self.logger.log_always(Status::Warning, &message);
        }
    }

    #[inline]
    pub fn get_real(&mut self, function: &str, vrs: &[u32], values: &mut [f64]) -> Result<Status, FmiError> {
        // The common case, a master reading state outputs of a running simulation every
        // step: straight from the state, nothing copied. Anything else (or a value that is
        // not finite, to be reported) takes the general path, which sets every value again.
        // Each output read alone: one component of the dense output where the last
        // communication step ended inside a solver step.
        if let Some(simulation) = self.data.simulation.as_ref() {
            let l_m0 = simulation.params().l_m0;
            let all_read = vrs.iter().zip(values.iter_mut()).all(|(&vr, slot)| match by_value_reference::<S>(vr) {
                Some(Variable { state_component: Some(component), .. }) => {
                    let value = component.in_si(simulation.state_component(component.index), l_m0);
                    *slot = value;
                    value.is_finite()
                }
                _ => false,
            });
            if all_read {
                return Ok(Status::Ok);
            }
        }
        self.get_real_general(function, vrs, values)
    }

    /// The error for an output that is not a finite number.
    fn not_finite(&self, variable: &Variable<S::Inputs>, value: f64) -> FmiError {
        FmiError::OutputNotFinite { name: variable.name, value }
    }

    // Inlined: out of line it cost fewer instructions on the 60 s C-API benchmark but more
    // time, and reading F_ta alone was slower (alternating builds). set_real_general stays out
    // of line: inlined, the same benchmark was slower.
    #[inline]
    fn get_real_general(&mut self, function: &str, vrs: &[u32], values: &mut [f64]) -> Result<Status, FmiError> {
        // Copied on first use: a master reading outputs every step needs no parameters.
        let mut params: Option<Params> = None;
        let mut inputs = self.inputs();
        let mut outputs: Option<Reported> = None;
        // Whether `outputs` holds the forces too (see [`Self::outputs`]).
        let mut outputs_with_forces = false;
        let mut calculated: Option<Result<Reported, String>> = None;
        // Calculated parameters answered NaN (at most four: no allocation on the way).
        let mut unavailable: [&'static str; 4] = [""; 4];
        let mut n_unavailable = 0;
        for (&vr, slot) in vrs.iter().zip(values.iter_mut()) {
            let variable = lookup::<S>(vr)?;
            let value = match variable.binding {
                Binding::Param(field) => *field(params.get_or_insert_with(|| self.params().clone())),
                Binding::Input(field) => *field(&mut inputs),
                Binding::Reported(field) if variable.causality == Causality::CalculatedParameter => {
                    if calculated.is_none() {
                        calculated = Some(self.calculated_parameters(variable.name)?);
                    }
                    match calculated.as_ref().expect("just computed") {
                        Ok(report) => field(report),
                        Err(_) => f64::NAN,
                    }
                }
                Binding::Reported(field) => {
                    if !outputs_with_forces && is_force_output(variable) {
                        outputs = None;
                        outputs_with_forces = true;
                    }
                    if outputs.is_none() {
                        outputs = Some(self.outputs(variable.name, outputs_with_forces)?);
                    }
                    field(outputs.as_ref().expect("just computed"))
                }
            };
            if variable.causality == Causality::CalculatedParameter && value.is_nan() {
                if !unavailable[..n_unavailable].contains(&variable.name) && n_unavailable < unavailable.len() {
                    unavailable[n_unavailable] = variable.name;
                    n_unavailable += 1;
                }
            } else if !value.is_finite() {
                return Err(self.not_finite(variable, value));
            }
            *slot = value;
        }
        if n_unavailable == 0 {
            return Ok(Status::Ok);
        }
        let analysis_failure = match &calculated {
            Some(Err(reason)) => Some(reason.as_str()),
            _ => None,
        };
        self.explain_unavailable(function, &unavailable[..n_unavailable], analysis_failure);
        Ok(Status::Ok)
    }

    /// Sets all values or none: every value is checked, then the parameter set as a whole
    /// (before initialization only constraints of the variables being set are enforced
    /// here, since a constraint between two parameters, such as l_t < l_m0, may be met by
    /// a later call; the end of initialization checks the whole set).
    #[inline]
    pub fn set_real(&mut self, function: &str, vrs: &[u32], values: &[f64]) -> Result<Status, FmiError> {
        // The common case, a master setting inputs of a running simulation every step,
        // mostly to the values they already have: checked and compared here, nothing else
        // done when nothing changes. Everything else takes the general path.
        if self.data.state == Phase::StepComplete {
            // Only for held inputs: setting an input whose derivatives were set earlier
            // resets them, a change even at the same value.
            if let Some(held) = self.data.simulation.as_ref().and_then(|s| s.held_inputs()) {
                let mut current = held;
                // Each value compared where it is read: writing it into a copy and comparing
                // the copies made the CPU wait for the store (the 60 s C-API benchmark's time).
                let unchanged = vrs.iter().zip(values).all(|(&vr, &value)| match by_value_reference::<S>(vr) {
                    Some(Variable { binding: Binding::Input(field), .. }) => *field(&mut current) == value,
                    _ => false,
                });
                if unchanged {
                    self.logger.event(|| format!("{function}: {} (unchanged)", assignments(S::variables(), vrs, values)));
                    return Ok(Status::Ok);
                }
            }
        }
        self.set_real_general(function, vrs, values)
    }

    #[inline(never)]
    fn set_real_general(&mut self, function: &str, vrs: &[u32], values: &[f64]) -> Result<Status, FmiError> {
        let after_init = self.data.state == Phase::StepComplete;
        // Parameters copied on first use: setting an input every step needs no copy.
        let mut params: Option<Params> = None;
        let mut inputs = self.input_signal();
        let now = self.input_time(&inputs, after_init);
        let (mut params_changed, mut inputs_changed) = (false, false);
        // The names of the variables set, looked up again only for messages and checks
        // (no allocation per call).
        let names = || vrs.iter().filter_map(|&vr| by_value_reference::<S>(vr).map(|v| v.name));
        for (&vr, &value) in vrs.iter().zip(values) {
            let variable = lookup::<S>(vr)?;
            if !value.is_finite() {
                return Err(FmiError::NotFinite { name: variable.name, value });
            }
            match variable.binding {
                Binding::Param(field) => {
                    if after_init && !variable.settable_after_init() {
                        return Err(FmiError::NotTunable { name: variable.name });
                    }
                    *field(params.get_or_insert_with(|| self.params().clone())) = value;
                    params_changed = true;
                }
                Binding::Input(field) => {
                    // A new value at a communication point without derivatives for the
                    // step resets them: see reflex_model::input_signal.
                    inputs.set_value(field, now, value);
                    inputs_changed = true;
                }
                Binding::Reported(_) => {
                    let what = match variable.causality {
                        Causality::CalculatedParameter => "a calculated parameter",
                        _ => "an output",
                    };
                    return Err(FmiError::NotSettable { name: variable.name, what });
                }
            }
        }
        if let (true, Some(params)) = (params_changed, params) {
            if params.tau > self.data.max_delay {
                return Err(FmiError::DelayTooLarge { tau: params.tau, max_delay: self.data.max_delay });
            }
            match self.data.simulation.as_mut().filter(|_| after_init) {
                Some(simulation) => simulation.set_params(params).map_err(|e| match e {
                    SimulationError::Params(p) => FmiError::InvalidParameter(p),
                    other => FmiError::InvalidExperiment(other.to_string()),
                })?,
                None => {
                    if let Err(e) = params.validate() {
                        if names().any(|name| name == param_error_name(&e)) {
                            return Err(FmiError::InvalidParameter(e));
                        }
                    }
                    self.data.pending_params = params;
                }
            }
        }
        if inputs_changed {
            self.replace_inputs(inputs, after_init)?;
        }
        self.logger.event(|| format!("{function}: {}", assignments(S::variables(), vrs, values)));
        Ok(Status::Ok)
    }

    /// The `order[k]`-th time derivative of input `vr[k]` at
    /// the current communication point, for the step that starts there (FMI 2.0.4, 4.2.1;
    /// the rules: [`reflex_model::input_signal`]). All or nothing: every entry is checked
    /// (an input, an order from 1 to its `derivative_order`, a finite value) before
    /// anything changes.
    pub fn set_real_input_derivatives(&mut self, function: &str, vrs: &[u32], orders: &[i32], values: &[f64]) -> Result<Status, FmiError> {
        let after_init = self.data.state == Phase::StepComplete;
        let mut inputs = self.input_signal();
        let now = self.input_time(&inputs, after_init);
        for ((&vr, &order), &value) in vrs.iter().zip(orders).zip(values) {
            let variable = lookup::<S>(vr)?;
            let Binding::Input(field) = variable.binding else {
                return Err(FmiError::NoDerivatives { name: variable.name, vr, what: "is not an input: only inputs take derivatives" });
            };
            let max = variable.derivative_order;
            if max == 0 {
                return Err(FmiError::NoDerivatives {
                    name: variable.name,
                    vr,
                    what: "is a discrete input, held between communication points: it takes no derivatives (M_ext is the continuous moment input)",
                });
            }
            if !(order >= 1 && order as usize <= max) {
                return Err(FmiError::DerivativeOrder { name: variable.name, order, max });
            }
            if !value.is_finite() {
                return Err(FmiError::NotFinite { name: variable.name, value });
            }
            inputs.set_derivative(field, now, order as usize, value);
        }
        self.replace_inputs(inputs, after_init)?;
        self.logger.event(|| {
            let set: Vec<String> = vrs
                .iter()
                .zip(orders)
                .zip(values)
                .filter_map(|((&vr, &order), &value)| {
                    let variable = by_value_reference::<S>(vr)?;
                    let unit = per_second_to_the(variable.unit, order as usize);
                    Some(format!("derivative of order {order} of {} = {} {unit}", variable.name, show_number(value)))
                })
                .collect();
            format!("{function}: {} at t = {} s", set.join(", "), show_number(now))
        });
        Ok(Status::Ok)
    }

    /// The `order[k]`-th time derivative of output `vr[k]` at the current time (after a
    /// step: its end), exact for the model as integrated (the simulation's
    /// `output_derivatives`). Checked like [`Self::get_real`]: an
    /// output, an order from 1 to its `derivative_order`, and never a NaN handed back.
    pub fn get_real_output_derivatives(&mut self, vrs: &[u32], orders: &[i32], values: &mut [f64]) -> Result<Status, FmiError> {
        let mut derivatives = None;
        for ((&vr, &order), slot) in vrs.iter().zip(orders).zip(values.iter_mut()) {
            let variable = lookup::<S>(vr)?;
            let (Causality::Output, Binding::Reported(field)) = (variable.causality, variable.binding) else {
                return Err(FmiError::NoDerivatives { name: variable.name, vr, what: "is not an output: only outputs have derivatives to get" });
            };
            let max = variable.derivative_order;
            if !(order >= 1 && order as usize <= max) {
                return Err(FmiError::DerivativeOrder { name: variable.name, order, max });
            }
            if derivatives.is_none() {
                let simulation = self.data.simulation.as_mut().ok_or(FmiError::OutputUnavailable {
                    name: variable.name,
                    reason: format!("there is no simulation ({} did not succeed)", self.words.exit_initialization_mode),
                })?;
                let computed = simulation
                    .output_derivatives()
                    .map_err(|e| FmiError::OutputUnavailable { name: variable.name, reason: e.to_string() })?;
                derivatives = Some(computed);
            }
            let value = field(&derivatives.as_ref().expect("just computed")[order as usize - 1]);
            if !value.is_finite() {
                return Err(self.not_finite(variable, value));
            }
            *slot = value;
        }
        Ok(Status::Ok)
    }

    /// Getters and setters of a type without variables (FMI 2 Integer, Boolean, String).
    pub fn no_variables_of_type<T>(&self, vrs: &[u32], _values: &[T]) -> Result<Status, FmiError> {
        match vrs.first() {
            Some(&vr) => Err(FmiError::UnknownValueReference { vr }),
            None => Ok(Status::Ok),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use reflex_model::Inputs;
    use reflex_sim::simulation::{Simulation, SimulationSettings};
    use reflex_sim::variables::VARIABLES;

    /// The table's state components are what the outputs report (from the state-only
    /// outputs, the full ones and one component alone, bit for bit), at a communication
    /// point inside a solver step and at one it landed on; the other outputs are the
    /// computed forces and moment.
    #[test]
    fn state_outputs_cover_all_outputs_but_the_forces() {
        let mut simulation = Simulation::new(Params::default(), SimulationSettings::default()).unwrap();
        simulation.set_inputs(Inputs { m_p: 10.0, ..Inputs::default() }).unwrap();
        let l_m0 = simulation.params().l_m0;
        for t_end in [0.3, 0.3005, 0.301] {
            simulation.advance(t_end).unwrap();
            let (cheap, full, x) = (simulation.state_outputs(), simulation.outputs(), simulation.state());
            for variable in VARIABLES.iter().filter(|v| v.causality == Causality::Output) {
                let Binding::Reported(field) = variable.binding else { panic!("{} is reported", variable.name) };
                match variable.state_component {
                    Some(component) => {
                        let alone = component.in_si(simulation.state_component(component.index), l_m0);
                        assert_eq!(field(&cheap).to_bits(), field(&full).to_bits(), "{}", variable.name);
                        assert_eq!(alone.to_bits(), field(&full).to_bits(), "{}", variable.name);
                        assert_eq!(component.in_si(x[component.index], l_m0).to_bits(), alone.to_bits(), "{}", variable.name);
                    }
                    None => {
                        assert!(field(&full) != 0.0, "{} is computed", variable.name);
                        assert!(is_force_output(variable));
                    }
                }
            }
        }
        let force_outputs: Vec<&str> = VARIABLES.iter().filter(|v| is_force_output(v)).map(|v| v.name).collect();
        assert_eq!(force_outputs, ["F_ta", "F_sol", "M_mus"]);
        assert!(VARIABLES.iter().filter(|v| v.causality != Causality::Output).all(|v| v.state_component.is_none() && !is_force_output(v)));
    }
}
