//! A stance simulation: the model, its inputs and the DDE solver, stepped from one
//! communication point to the next. This is what the FMU runs; it knows nothing of FMI.

use crate::analysis::{stability_report, AnalysisError, StabilityReport};
use crate::dde::{DdeSystem, Solver, SolverError, SolverOptions, SolverStats};
use crate::model::linearization::Matrix6;
use crate::model::rhs::{Muscle, A_SOL, A_TA, L_SOL, L_TA, OMEGA, THETA};
use crate::model::{EquilibriumError, Inputs, ParamError, Params, StanceModel, N_STATES};
use crate::variables::Reported;
use serde::{Deserialize, Serialize};

/// Default relative tolerance when the importer gives none.
pub const DEFAULT_RTOL: f64 = 1e-6;

/// Largest delay an instance allocates history for unless told otherwise, [s].
pub const DEFAULT_MAX_DELAY: f64 = 1.0;

/// Why a simulation cannot start or continue.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimulationError {
    #[error(transparent)]
    Params(#[from] ParamError),
    #[error(transparent)]
    Equilibrium(#[from] EquilibriumError),
    #[error("tau = {tau} s exceeds the history this instance allocated ({max_delay} s)")]
    DelayTooLarge { tau: f64, max_delay: f64 },
    #[error("input {name} = {value} is not a finite number")]
    InputNotFinite { name: &'static str, value: f64 },
    #[error("the body fell: |theta| reached theta_fall = {theta_fall} rad at t = {time} s")]
    Fell { time: f64, theta_fall: f64 },
    #[error("integration failed: {0}")]
    Solver(#[from] SolverError),
    #[error("tolerance {0} is not a positive finite number")]
    BadTolerance(f64),
}

/// The stance DDE as the solver sees it: model plus the inputs held over the step.
pub struct StanceSystem<'a> {
    pub model: &'a StanceModel,
    pub inputs: Inputs,
}

impl DdeSystem<N_STATES> for StanceSystem<'_> {
    fn delay(&self) -> f64 {
        self.model.params.tau
    }
    fn rhs(&self, _t: f64, x: &[f64; N_STATES], xd: &[f64; N_STATES]) -> [f64; N_STATES] {
        self.model.rhs(x, xd, &self.inputs)
    }
    fn jacobian(&self, _t: f64, x: &[f64; N_STATES], xd: &[f64; N_STATES]) -> Matrix6 {
        self.model.jacobian_current(x, xd, &self.inputs)
    }
}

/// Settings fixed at the start of a simulation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimulationSettings {
    pub start_time: f64,
    pub rtol: f64,
    /// Largest delay the history is sized for, [s].
    pub max_delay: f64,
}

impl Default for SimulationSettings {
    fn default() -> Self {
        SimulationSettings { start_time: 0.0, rtol: DEFAULT_RTOL, max_delay: DEFAULT_MAX_DELAY }
    }
}

/// A running simulation. `Clone` is a full snapshot (FMU state).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Simulation {
    params: Params,
    settings: SimulationSettings,
    inputs: Inputs,
    solver: Solver<N_STATES>,
    #[serde(skip)]
    model: Option<StanceModel>,
    fallen_at: Option<f64>,
}

fn solver_options(rtol: f64) -> SolverOptions {
    SolverOptions { rtol, atol: rtol * 1e-3, ..SolverOptions::default() }
}

impl Simulation {
    /// Starts at the upright equilibrium for `params` (with `theta_0`, `omega_0`), the
    /// initial state also serving as the constant history before the start time.
    pub fn new(params: Params, settings: SimulationSettings) -> Result<Self, SimulationError> {
        params.validate()?;
        if !(settings.rtol.is_finite() && settings.rtol > 0.0) {
            return Err(SimulationError::BadTolerance(settings.rtol));
        }
        if params.tau > settings.max_delay {
            return Err(SimulationError::DelayTooLarge { tau: params.tau, max_delay: settings.max_delay });
        }
        let model = StanceModel::new(params.clone());
        let x0 = model.equilibrium()?.state(params.theta_0, params.omega_0);
        let solver = Solver::new(settings.start_time, x0, settings.max_delay, solver_options(settings.rtol));
        Ok(Simulation { params, settings, inputs: Inputs::default(), solver, model: Some(model), fallen_at: None })
    }

    fn model(&mut self) -> &StanceModel {
        if self.model.is_none() {
            self.model = Some(StanceModel::new(self.params.clone()));
        }
        self.model.as_ref().expect("just set")
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    pub fn settings(&self) -> &SimulationSettings {
        &self.settings
    }

    pub fn inputs(&self) -> &Inputs {
        &self.inputs
    }

    pub fn time(&self) -> f64 {
        self.solver.t()
    }

    pub fn state(&self) -> [f64; N_STATES] {
        self.solver.x()
    }

    pub fn solver_stats(&self) -> SolverStats {
        self.solver.stats()
    }

    /// The time the body fell, if it did.
    pub fn fallen_at(&self) -> Option<f64> {
        self.fallen_at
    }

    /// Replaces the inputs held from now on. Non-finite values are refused, state unchanged.
    pub fn set_inputs(&mut self, inputs: Inputs) -> Result<(), SimulationError> {
        for (name, value) in [("M_p", inputs.m_p), ("du_ta", inputs.du_ta), ("du_sol", inputs.du_sol)] {
            if !value.is_finite() {
                return Err(SimulationError::InputNotFinite { name, value });
            }
        }
        if inputs != self.inputs {
            self.solver.mark_discontinuity(self.solver.t());
            self.inputs = inputs;
        }
        Ok(())
    }

    /// Changes tunable parameters (u, kp, kv, kf) mid-run. Any other change is refused.
    /// On error nothing changes.
    pub fn set_params(&mut self, params: Params) -> Result<(), SimulationError> {
        params.validate()?;
        let mut fixed_part = params.clone();
        fixed_part.u = self.params.u;
        fixed_part.kp = self.params.kp;
        fixed_part.kv = self.params.kv;
        fixed_part.kf = self.params.kf;
        if fixed_part != self.params {
            return Err(SimulationError::Params(ParamError::OutOfRange {
                name: "fixed parameter",
                value: f64::NAN,
                expected: "only u, kp, kv, kf are tunable after initialization",
            }));
        }
        if params != self.params {
            self.solver.mark_discontinuity(self.solver.t());
            self.model = Some(StanceModel::new(params.clone()));
            self.params = params;
        }
        Ok(())
    }

    /// Integrates to `t_end` with the current inputs. On `Fell` or a solver error the
    /// simulation stays at the last accepted step, whose time [`Self::time`] reports.
    pub fn advance(&mut self, t_end: f64) -> Result<(), SimulationError> {
        if let Some(time) = self.fallen_at {
            return Err(SimulationError::Fell { time, theta_fall: self.params.theta_fall });
        }
        let inputs = self.inputs;
        let theta_fall = self.params.theta_fall;
        self.model();
        let system = StanceSystem { model: self.model.as_ref().expect("model built"), inputs };
        self.solver.set_stop_time(t_end)?;
        loop {
            let reason = self.solver.step(&system)?;
            if self.solver.x()[THETA].abs() >= theta_fall {
                let time = self.solver.t();
                self.fallen_at = Some(time);
                return Err(SimulationError::Fell { time, theta_fall });
            }
            if reason == crate::dde::StopReason::StopTime {
                return Ok(());
            }
        }
    }

    /// Outputs at the current time (calculated parameters left at zero: see
    /// [`Self::stability`]).
    pub fn outputs(&mut self) -> Reported {
        let x = self.solver.x();
        reported_at(self.model(), &x)
    }

    /// Stability of the upright equilibrium for the current parameters.
    pub fn stability(&self) -> Result<StabilityReport, AnalysisError> {
        stability_report(&self.params)
    }
}

/// Outputs of the state `x` (calculated parameters left at zero).
fn reported_at(model: &StanceModel, x: &[f64; N_STATES]) -> Reported {
    let l_m0 = model.params.l_m0;
    Reported {
        theta: x[THETA],
        omega: x[OMEGA],
        a_ta: x[A_TA],
        a_sol: x[A_SOL],
        l_ce_ta: x[L_TA] * l_m0,
        l_ce_sol: x[L_SOL] * l_m0,
        f_ta: model.se_force(Muscle::TibialisAnterior, x),
        f_sol: model.se_force(Muscle::Soleus, x),
        m_mus: model.muscle_moment(x),
        ..Reported::default()
    }
}

/// Outputs at the initial state that [`Simulation::new`] would start from, without
/// building a solver: what an FMU reports in initialization mode.
pub fn initial_outputs(params: &Params) -> Result<Reported, SimulationError> {
    params.validate()?;
    let model = StanceModel::new(params.clone());
    let x0 = model.equilibrium()?.state(params.theta_0, params.omega_0);
    Ok(reported_at(&model, &x0))
}
