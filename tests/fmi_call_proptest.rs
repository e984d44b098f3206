//! Property tests of the FMI layer through the exported symbols.
//!
//! 1. Random call sequences with random arguments (NaN, infinities, huge and denormal
//!    values, unknown value references, NULL arrays with length 0, wrong communication
//!    points, random bytes as serialized states): nothing panics (a caught panic would be
//!    logged as "internal error"), the instance is always in one of the six reachable
//!    states, every call that the standard's table (`robust_common::spec`, written
//!    independently of `src/fmi2/table.rs`) forbids in the current state returns fmi2Error
//!    with the logged "illegal call sequence" and leaves the state alone, the legal calls
//!    move the state machine as the standard says, and no value handed back is NaN.
//! 2. Random *legal* sequences of input changes and communication steps of random sizes,
//!    interleaved with calls that must not change the run (reads, setting an input to the
//!    value it has, fmi2GetFMUstate/fmi2SetFMUstate of the current state, a serialize /
//!    deserialize round trip, status queries): the trajectory equals, bit for bit, that of
//!    the straightforward run of `reflex_sim::simulation::Simulation` with the same
//!    inputs and communication points.
//!
//! `CALL_STATS=1 cargo test --release --test fmi_call_proptest -- --nocapture` prints
//! every (state, function, status) the random sequences produced, to see that all six
//! states are visited (the `Push` call makes the body fall, so stepFailed is reached).

mod robust_common;

use proptest::prelude::*;
use reflex_stance::fmi2::ffi::*;
use reflex_stance::fmi2::*;
use reflex_model::{Inputs, Params};
use reflex_sim::simulation::{Simulation, SimulationSettings, DEFAULT_MAX_DELAY};
use reflex_sim::variables::VARIABLES;
use robust_common::spec::*;
use robust_common::*;
use std::ffi::CString;
use std::ptr::{null, null_mut};

fn special_real() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        Just(f64::MAX),
        Just(-1e300),
        Just(1e6),
        Just(-1e3),
        Just(0.0),
        Just(-0.0),
        Just(5e-324),
        Just(1.0),
        -20.0..20.0f64,
        0.0..1.0f64,
        any::<f64>(),
    ]
}

/// A value reference: mostly real ones, sometimes unknown.
fn value_reference() -> impl Strategy<Value = u32> {
    let n = VARIABLES.len() as u32;
    prop_oneof![4 => 0..n, 1 => Just(n), 1 => Just(u32::MAX), 1 => any::<u32>()]
}

#[derive(Clone, Debug)]
enum Call {
    SetDebugLogging { on: bool, category: usize },
    SetupExperiment { tolerance: Option<f64>, start: f64, stop: Option<f64> },
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    Reset,
    GetReal(Vec<u32>),
    SetReal(Vec<(u32, f64)>),
    NoVariablesOfType { kind: u8, vrs: Vec<u32> },
    DoStep { point: u8, h: f64 },
    GetFMUstate,
    SetFMUstate(usize),
    FreeFMUstate(usize),
    Serialize(usize),
    DeSerialize { which: usize, flip: Option<usize>, cut: Option<usize> },
    DeSerializeRandom(Vec<u8>),
    Status { function: u8, kind: i32 },
    CancelStep,
    Unsupported(u8),
    /// A perturbation moment large enough to make the body fall within a few steps.
    Push(f64),
}

fn call_strategy() -> impl Strategy<Value = Call> {
    let step = prop_oneof![
        Just(0.01),
        Just(0.001),
        Just(0.05),
        Just(0.0),
        Just(-0.01),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(1e-300),
        Just(0.2),
        0.0..0.1f64
    ];
    prop_oneof![
        1 => (any::<bool>(), 0..8usize).prop_map(|(on, category)| Call::SetDebugLogging { on, category }),
        1 => (proptest::option::of(special_real()), prop_oneof![Just(0.0), special_real()], proptest::option::of(special_real()))
            .prop_map(|(tolerance, start, stop)| Call::SetupExperiment { tolerance, start, stop }),
        3 => Just(Call::EnterInitializationMode),
        3 => Just(Call::ExitInitializationMode),
        1 => Just(Call::Terminate),
        1 => Just(Call::Reset),
        1 => proptest::collection::vec(value_reference(), 0..4).prop_map(Call::GetReal),
        3 => proptest::collection::vec((value_reference(), special_real()), 0..3).prop_map(Call::SetReal),
        1 => (0..6u8, proptest::collection::vec(any::<u32>(), 0..2)).prop_map(|(kind, vrs)| Call::NoVariablesOfType { kind, vrs }),
        6 => (0..4u8, step).prop_map(|(point, h)| Call::DoStep { point, h }),
        1 => Just(Call::GetFMUstate),
        1 => (0..4usize).prop_map(Call::SetFMUstate),
        1 => (0..4usize).prop_map(Call::FreeFMUstate),
        1 => (0..4usize).prop_map(Call::Serialize),
        1 => (0..4usize, proptest::option::of(any::<usize>()), proptest::option::of(any::<usize>()))
            .prop_map(|(which, flip, cut)| Call::DeSerialize { which, flip, cut }),
        1 => proptest::collection::vec(any::<u8>(), 0..64).prop_map(Call::DeSerializeRandom),
        1 => (0..5u8, -1..5i32).prop_map(|(function, kind)| Call::Status { function, kind }),
        1 => Just(Call::CancelStep),
        1 => (0..3u8).prop_map(Call::Unsupported),
        2 => prop_oneof![Just(-1e5), Just(1e5), -2e5..2e5f64].prop_map(Call::Push),
    ]
}


/// The driver's side: FMU states it holds and blobs it serialized.
struct Driver {
    fmu: Fmu,
    states: Vec<fmi2FMUstate>,
    blobs: Vec<Vec<u8>>,
}

const CATEGORIES: [&str; 8] =
    ["logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal", "logAll", "bogus", ""];

impl Driver {
    fn time(&self) -> f64 {
        unsafe { (*(self.fmu.c as *const reflex_stance::fmi2::instance::Instance)).engine.data.time }
    }

    /// Runs one call; returns the name of the FMI function it exercised and its status.
    fn run(&mut self, call: &Call) -> (&'static str, fmi2Status) {
        let c = self.fmu.c;
        unsafe {
            match call {
                Call::SetDebugLogging { on, category } => {
                    let name = CString::new(CATEGORIES[*category]).unwrap();
                    let names = [name.as_ptr()];
                    ("fmi2SetDebugLogging", fmi2SetDebugLogging(c, *on as fmi2Boolean, (*category % 2) as usize, names.as_ptr()))
                }
                Call::SetupExperiment { tolerance, start, stop } => (
                    "fmi2SetupExperiment",
                    fmi2SetupExperiment(
                        c,
                        tolerance.is_some() as fmi2Boolean,
                        tolerance.unwrap_or(f64::NAN),
                        *start,
                        stop.is_some() as fmi2Boolean,
                        stop.unwrap_or(f64::NAN),
                    ),
                ),
                Call::EnterInitializationMode => ("fmi2EnterInitializationMode", fmi2EnterInitializationMode(c)),
                Call::ExitInitializationMode => ("fmi2ExitInitializationMode", fmi2ExitInitializationMode(c)),
                Call::Terminate => ("fmi2Terminate", fmi2Terminate(c)),
                Call::Reset => ("fmi2Reset", fmi2Reset(c)),
                Call::GetReal(vrs) => {
                    let mut values = vec![f64::NAN; vrs.len()];
                    let (vr_ptr, value_ptr) =
                        if vrs.is_empty() { (null(), null_mut()) } else { (vrs.as_ptr(), values.as_mut_ptr()) };
                    let status = fmi2GetReal(c, vr_ptr, vrs.len(), value_ptr);
                    if status == fmi2Status::fmi2OK {
                        assert!(values.iter().all(|v| v.is_finite()), "fmi2GetReal handed back {values:?}");
                    }
                    ("fmi2GetReal", status)
                }
                Call::SetReal(pairs) => {
                    let (vrs, values): (Vec<u32>, Vec<f64>) = pairs.iter().copied().unzip();
                    let (vr_ptr, value_ptr) = if vrs.is_empty() { (null(), null()) } else { (vrs.as_ptr(), values.as_ptr()) };
                    ("fmi2SetReal", fmi2SetReal(c, vr_ptr, vrs.len(), value_ptr))
                }
                Call::NoVariablesOfType { kind, vrs } => {
                    let n = vrs.len();
                    let vr_ptr = if n == 0 { null() } else { vrs.as_ptr() };
                    let mut ints = vec![0; n.max(1)];
                    let mut strings: Vec<fmi2String> = vec![null(); n.max(1)];
                    match kind {
                        0 => ("fmi2GetInteger", fmi2GetInteger(c, vr_ptr, n, ints.as_mut_ptr())),
                        1 => ("fmi2GetBoolean", fmi2GetBoolean(c, vr_ptr, n, ints.as_mut_ptr())),
                        2 => ("fmi2GetString", fmi2GetString(c, vr_ptr, n, strings.as_mut_ptr())),
                        3 => ("fmi2SetInteger", fmi2SetInteger(c, vr_ptr, n, ints.as_ptr())),
                        4 => ("fmi2SetBoolean", fmi2SetBoolean(c, vr_ptr, n, ints.as_ptr())),
                        _ => ("fmi2SetString", fmi2SetString(c, vr_ptr, n, strings.as_ptr())),
                    }
                }
                Call::DoStep { point, h } => {
                    let time = self.time();
                    let point = match point {
                        0 | 1 => time,
                        2 => time + time.abs() * 2.0 * f64::EPSILON, // jitter a master's sum could give
                        _ => time + 0.5,                            // a real mismatch
                    };
                    ("fmi2DoStep", fmi2DoStep(c, point, *h, fmi2False))
                }
                Call::GetFMUstate => {
                    let mut state = null_mut();
                    let status = fmi2GetFMUstate(c, &mut state);
                    if status == fmi2Status::fmi2OK {
                        self.states.push(state);
                    }
                    ("fmi2GetFMUstate", status)
                }
                Call::SetFMUstate(k) => match self.states.get(*k) {
                    Some(&state) => ("fmi2SetFMUstate", fmi2SetFMUstate(c, state)),
                    None => ("fmi2SetFMUstate", fmi2SetFMUstate(c, null_mut())),
                },
                Call::FreeFMUstate(k) => {
                    if *k < self.states.len() {
                        let mut state = self.states.remove(*k);
                        let status = fmi2FreeFMUstate(c, &mut state);
                        assert!(status != fmi2Status::fmi2OK || state.is_null());
                        if !state.is_null() {
                            self.states.push(state); // not freed: keep track of it
                        }
                        ("fmi2FreeFMUstate", status)
                    } else {
                        let mut state = null_mut();
                        ("fmi2FreeFMUstate", fmi2FreeFMUstate(c, &mut state))
                    }
                }
                Call::Serialize(k) => {
                    let Some(&state) = self.states.get(*k) else {
                        let mut size = 0;
                        return ("fmi2SerializedFMUstateSize", fmi2SerializedFMUstateSize(c, null_mut(), &mut size));
                    };
                    let mut size = 0;
                    let status = fmi2SerializedFMUstateSize(c, state, &mut size);
                    if status != fmi2Status::fmi2OK {
                        return ("fmi2SerializedFMUstateSize", status);
                    }
                    let mut bytes = vec![0u8; size];
                    let status = fmi2SerializeFMUstate(c, state, bytes.as_mut_ptr() as *mut fmi2Byte, size);
                    if status == fmi2Status::fmi2OK {
                        self.blobs.push(bytes);
                    }
                    ("fmi2SerializeFMUstate", status)
                }
                Call::DeSerialize { which, flip, cut } => {
                    let mut bytes = self.blobs.get(*which).cloned().unwrap_or_default();
                    if let (Some(bit), false) = (flip, bytes.is_empty()) {
                        let bit = bit % (bytes.len() * 8);
                        bytes[bit / 8] ^= 1 << (bit % 8);
                    }
                    if let Some(cut) = cut {
                        bytes.truncate(cut % (bytes.len() + 1));
                    }
                    self.deserialize(&bytes)
                }
                Call::DeSerializeRandom(bytes) => self.deserialize(bytes),
                Call::Status { function, kind } => {
                    let kind = fmi2StatusKind(*kind);
                    let (mut status, mut real, mut int, mut flag, mut text) = (fmi2Status::fmi2OK, 0.0, 0, 0, null());
                    match function {
                        0 => ("fmi2GetStatus", fmi2GetStatus(c, kind, &mut status)),
                        1 => {
                            let s = fmi2GetRealStatus(c, kind, &mut real);
                            if s == fmi2Status::fmi2OK {
                                assert!(real.is_finite());
                            }
                            ("fmi2GetRealStatus", s)
                        }
                        2 => ("fmi2GetIntegerStatus", fmi2GetIntegerStatus(c, kind, &mut int)),
                        3 => ("fmi2GetBooleanStatus", fmi2GetBooleanStatus(c, kind, &mut flag)),
                        _ => ("fmi2GetStringStatus", fmi2GetStringStatus(c, kind, &mut text)),
                    }
                }
                Call::CancelStep => ("fmi2CancelStep", fmi2CancelStep(c)),
                Call::Push(moment) => {
                    let m_p = vr("M_p");
                    ("fmi2SetReal", fmi2SetReal(c, &m_p, 1, moment))
                }
                Call::Unsupported(which) => {
                    // Directional derivatives (not provided), and input / output
                    // derivatives of the first order of M_ext and theta.
                    let (vr, order, seed) = (0u32, 1, 1.0);
                    let mut out = 0.0;
                    match which {
                        0 => ("fmi2GetDirectionalDerivative", fmi2GetDirectionalDerivative(c, &vr, 1, &vr, 1, &seed, &mut out)),
                        1 => ("fmi2SetRealInputDerivatives", fmi2SetRealInputDerivatives(c, &robust_common::vr("M_ext"), 1, &order, &seed)),
                        _ => {
                            let s = fmi2GetRealOutputDerivatives(c, &robust_common::vr("theta"), 1, &order, &mut out);
                            if s == fmi2Status::fmi2OK {
                                assert!(out.is_finite());
                            }
                            ("fmi2GetRealOutputDerivatives", s)
                        }
                    }
                }
            }
        }
    }

    fn deserialize(&mut self, bytes: &[u8]) -> (&'static str, fmi2Status) {
        let mut state = null_mut();
        let status = self.fmu.deserialize(bytes, &mut state);
        if status == fmi2Status::fmi2OK {
            self.states.push(state);
        } else {
            assert!(state.is_null(), "a refused blob still gave a state");
        }
        ("fmi2DeSerializeFMUstate", status)
    }
}

impl Driver {
    /// Frees the FMU states still held, then the instance (which must log nothing).
    fn finish(self) {
        for &state in &self.states {
            self.fmu.free_state(state);
        }
        self.fmu.free();
    }
}

/// Where a successful call leaves the instance, by the standard's state machine (`None`
/// where the state stays or depends on the FMU state restored).
fn next_state_after_success(function: &str) -> Option<St> {
    match function {
        "fmi2EnterInitializationMode" => Some(St::InitializationMode),
        "fmi2ExitInitializationMode" => Some(St::StepComplete),
        "fmi2Terminate" => Some(St::Terminated),
        "fmi2Reset" => Some(St::Instantiated),
        "fmi2DoStep" => Some(St::StepComplete),
        _ => None,
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 160, max_shrink_iters: 200, .. ProptestConfig::default() })]

    #[test]
    fn random_call_sequences_are_refused_or_carried_out_by_the_standard(
        initialized in any::<bool>(),
        calls in proptest::collection::vec(call_strategy(), 1..40),
    ) {
        let mut driver = Driver { fmu: Fmu::new("random calls"), states: Vec::new(), blobs: Vec::new() };
        if initialized {
            // Half of the sequences start where most of the functions are legal.
            driver.fmu.initialize();
        }
        for call in &calls {
            let before_name = driver.fmu.state_name();
            let before = St::from_name(before_name).unwrap_or_else(|| panic!("unreachable state {before_name}"));
            driver.fmu.clear_log();
            let (function, status) = driver.run(call);
            if std::env::var_os("CALL_STATS").is_some() {
                eprintln!("STAT {} {} {:?}", before.name(), function, status);
            }
            prop_assert!(is_synchronous_status(status));
            let after_name = driver.fmu.state_name();
            let after = St::from_name(after_name);
            prop_assert!(after.is_some(), "{:?} left the instance in {}", call, after_name);
            let after = after.unwrap();
            let entries = driver.fmu.entries();
            prop_assert!(!entries.iter().any(|e| e.message.contains("panic")), "{:?}: {:?}", call, entries);
            match expected(function, before) {
                None => {
                    prop_assert_eq!(status, fmi2Status::fmi2Error, "{:?} illegal in {}", call, before.name());
                    let needle = format!("{function}: illegal call sequence in state {}", before.name());
                    prop_assert!(driver.fmu.logged(fmi2Status::fmi2Error, &[&needle]), "{:?}", entries);
                    prop_assert_eq!(after, before, "an illegal call changed the state");
                }
                Some(_) => {
                    prop_assert!(!entries.iter().any(|e| e.message.contains("illegal call sequence")), "{:?} in {:?}: {:?}", call, before, entries);
                    if status <= fmi2Status::fmi2Warning {
                        if let Some(next) = next_state_after_success(function) {
                            prop_assert_eq!(after, next, "{:?} from {:?}", call, before);
                        }
                    } else {
                        // Every non-OK status comes with a reason.
                        prop_assert!(!entries.is_empty(), "{:?} returned {:?} without a message", call, status);
                        if function == "fmi2DoStep" && status == fmi2Status::fmi2Discard {
                            prop_assert_eq!(after, St::StepFailed);
                        }
                    }
                }
            }
        }
        driver.finish();
    }
}

/// A step of a legal run: maybe a new input value, then a communication step of `h`, then
/// an extra call that must not change the run.
#[derive(Clone, Debug)]
struct LegalStep {
    input: Option<(usize, f64)>,
    h: f64,
    extra: u8,
}

fn legal_step() -> impl Strategy<Value = LegalStep> {
    (
        proptest::option::of((0..3usize, -20.0..20.0f64)),
        prop_oneof![Just(0.001), Just(0.005), Just(0.01), Just(0.02), Just(0.037), Just(0.1)],
        0..6u8,
    )
        .prop_map(|(input, h, extra)| LegalStep { input, h, extra })
}

const INPUTS: [&str; 3] = ["M_p", "du_ta", "du_sol"];
const OUTPUTS: [&str; 9] = ["theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "F_ta", "F_sol", "M_mus"];

fn set_input(inputs: &mut Inputs, which: usize, value: f64) {
    match which {
        0 => inputs.m_p = value,
        1 => inputs.du_ta = value * 0.005, // du in [-0.1, 0.1]
        _ => inputs.du_sol = value * 0.005,
    }
}

fn input_value(which: usize, value: f64) -> f64 {
    if which == 0 { value } else { value * 0.005 }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, max_shrink_iters: 100, .. ProptestConfig::default() })]

    #[test]
    fn random_legal_runs_equal_the_straightforward_simulation(steps in proptest::collection::vec(legal_step(), 1..30)) {
        let fmu = Fmu::new("legal run");
        fmu.initialize();
        let mut simulation = Simulation::new(
            Params::default(),
            SimulationSettings { start_time: 0.0, rtol: 1e-6, max_delay: DEFAULT_MAX_DELAY },
        ).unwrap();
        let mut inputs = Inputs::default();
        let mut t = 0.0;
        for (k, step) in steps.iter().enumerate() {
            if let Some((which, value)) = step.input {
                prop_assert_eq!(fmu.set(INPUTS[which], input_value(which, value)), fmi2Status::fmi2OK);
                set_input(&mut inputs, which, value);
                simulation.set_inputs(inputs).unwrap();
            }
            let status = fmu.step(t, step.h);
            let reference = simulation.advance(t + step.h);
            prop_assert_eq!(status == fmi2Status::fmi2OK, reference.is_ok(), "step {}: {:?} vs {:?}", k, fmu.entries(), reference);
            if reference.is_err() {
                break;
            }
            t += step.h;
            match step.extra {
                0 => {}
                1 => {
                    // Setting an input to the value it has changes nothing.
                    let m_p = fmu.get("M_p");
                    prop_assert_eq!(fmu.set("M_p", m_p), fmi2Status::fmi2OK);
                }
                2 => {
                    let state = fmu.get_state();
                    prop_assert_eq!(fmu.set_state(state), fmi2Status::fmi2OK);
                    fmu.free_state(state);
                }
                3 => {
                    // Round trip through bytes, restored into the running instance.
                    let bytes = fmu.snapshot_bytes();
                    let mut state = null_mut();
                    prop_assert_eq!(fmu.deserialize(&bytes, &mut state), fmi2Status::fmi2OK);
                    prop_assert_eq!(fmu.set_state(state), fmi2Status::fmi2OK);
                    fmu.free_state(state);
                }
                4 => {
                    prop_assert_eq!(fmu.last_successful_time(), t);
                }
                _ => {
                    let mut value = 0.0;
                    let kp = vr("lambda_re");
                    // A calculated parameter (runs the stability analysis) must not disturb the run.
                    let _ = unsafe { fmi2GetReal(fmu.c, &kp, 1, &mut value) };
                }
            }
            let reported = simulation.outputs();
            let expected = [reported.theta, reported.omega, reported.a_ta, reported.a_sol, reported.l_ce_ta,
                            reported.l_ce_sol, reported.f_ta, reported.f_sol, reported.m_mus];
            for (name, value) in OUTPUTS.iter().zip(expected) {
                prop_assert_eq!(fmu.get(name).to_bits(), value.to_bits(), "{} after step {}", name, k);
            }
        }
        fmu.free();
    }
}
