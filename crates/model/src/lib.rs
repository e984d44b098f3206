//! The stance model: an inverted pendulum held by two Hill-type muscles (tibialis anterior,
//! soleus) with delayed reflex feedback of muscle length, velocity and force
//! (Verdaasdonk et al., Appendix A). Pure equations: no FMI, no integrator.

pub mod actuator;
pub mod equilibrium;
pub mod elementary;
pub mod input_signal;
pub mod linearization;
pub mod params;
pub mod rhs;
pub mod time_derivatives;

pub use actuator::{AnkleActuator, JointInputs};
pub use equilibrium::{Equilibrium, EquilibriumError, MuscleRest};
pub use input_signal::{InputSet, InputSignal, MAX_INPUT_DERIVATIVE_ORDER};
pub use linearization::Linearization;
pub use params::{parameter, show_number, show_rounded, Constants, ParamError, ParamSpec, Params, Range, PARAMETERS};
pub use rhs::{Inputs, Muscle, MuscleSwitches, Scalar, StanceModel, N_STATES};
