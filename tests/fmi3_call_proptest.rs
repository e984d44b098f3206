//! Random FMI 3 call sequences with random arguments through the exported symbols (the FMI 3
//! counterpart of `tests/fmi_call_proptest.rs`): NaN, infinities, huge and denormal values,
//! unknown value references and `time`, wrong `nValues`, wrong communication points, pushes
//! that make the body fall, FMU states taken and restored, serialized and mangled.
//!
//! After every call: nothing panicked (a caught panic is logged as "internal error"); the
//! status is fmi3OK, fmi3Warning or fmi3Error (this FMU never discards and is never fatal);
//! an fmi3Error leaves the instance in Terminated (FMI 3.0, 2.3.1), with the reason logged;
//! a call that the standard forbids in the tracked state (written here from the standard,
//! not from `src/fmi3/table.rs`) is such an error, logged as "illegal call sequence"; a
//! successful call moves the state machine as the standard says; a value handed back with
//! fmi3OK is finite; fmi3DoStep's outputs are consistent (lastSuccessfulTime within the step,
//! earlyReturn only with terminateSimulation and only where allowed).

use proptest::prelude::*;
use reflex_sim::variables::{by_name, Causality, VARIABLES};
use reflex_stance::fmi3::ffi::*;
use reflex_stance::fmi3::*;
use std::ffi::{CStr, CString};
use std::os::raw::{c_int, c_void};
use std::ptr::{null, null_mut};
use std::sync::Mutex;

#[derive(Default)]
struct Log(Mutex<Vec<(c_int, String)>>);

unsafe extern "C" fn record(env: *mut c_void, status: c_int, _category: fmi3String, message: fmi3String) {
    (*(env as *const Log)).0.lock().unwrap().push((status, CStr::from_ptr(message).to_string_lossy().into_owned()));
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum St {
    Instantiated,
    InitializationMode,
    StepMode,
    Terminated,
}

fn observed(c: fmi3Instance) -> St {
    match unsafe { (*(c as *mut reflex_stance::fmi3::instance::Instance)).state } {
        State::Instantiated => St::Instantiated,
        State::InitializationMode => St::InitializationMode,
        State::StepMode => St::StepMode,
        State::Terminated => St::Terminated,
        other => panic!("the instance reached {other}, which needs a capability this FMU does not declare"),
    }
}

fn special_real() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(-1e300),
        Just(1e6),
        Just(0.0),
        Just(5e-324),
        -20.0..20.0f64,
        0.0..1.0f64,
        any::<f64>(),
    ]
}

fn value_reference() -> impl Strategy<Value = u32> {
    let n = VARIABLES.len() as u32;
    prop_oneof![6 => 0..n, 1 => Just(reflex_sim::model_description3::TIME_VALUE_REFERENCE), 1 => Just(n), 1 => any::<u32>()]
}

#[derive(Clone, Debug)]
enum Op {
    Set { vr: u32, value: f64, wrong_count: bool },
    Get { vr: u32 },
    GetInt32 { vr: u32 },
    EnterInit { tolerance: Option<f64>, start: f64, stop: Option<f64> },
    ExitInit,
    Step { h: f64, offset: f64 },
    Push,
    Terminate,
    Reset,
    SaveState,
    RestoreState,
    RoundTrip { flip: Option<usize> },
    OutputDerivative { vr: u32, order: i32 },
    EnterEventMode,
    EnterStepMode,
}

/// Inputs and tunable gains, settable in Step Mode.
fn settable_vr() -> impl Strategy<Value = u32> {
    prop::sample::select(["M_p", "du_ta", "M_ext", "kp", "kv", "kf", "u"].map(|n| by_name(n).unwrap().value_reference()).to_vec())
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        4 => (prop_oneof![3 => settable_vr(), 1 => value_reference()], prop_oneof![4 => 0.0..1.0f64, 1 => special_real()], prop::bool::weighted(0.05)).prop_map(|(vr, value, wrong_count)| Op::Set { vr, value, wrong_count }),
        3 => value_reference().prop_map(|vr| Op::Get { vr }),
        1 => value_reference().prop_map(|vr| Op::GetInt32 { vr }),
        2 => (prop::option::of(prop_oneof![Just(1e-6), Just(1e-30), Just(f64::NAN), 1e-9..1e-2f64]), prop_oneof![Just(0.0), Just(1.5), Just(f64::NAN)], prop::option::of(prop_oneof![Just(0.5), Just(10.0), Just(-1.0)]))
            .prop_map(|(tolerance, start, stop)| Op::EnterInit { tolerance, start, stop }),
        2 => Just(Op::ExitInit),
        8 => (prop_oneof![4 => Just(1e-3), 4 => Just(0.01), 2 => Just(0.2), 1 => Just(0.0), 1 => Just(-1.0), 1 => Just(f64::NAN), 1 => Just(1e-300)], prop_oneof![12 => Just(0.0), 1 => Just(0.1), 1 => Just(f64::NAN)])
            .prop_map(|(h, offset)| Op::Step { h, offset }),
        1 => Just(Op::Push),
        1 => Just(Op::Terminate),
        2 => Just(Op::Reset),
        1 => Just(Op::SaveState),
        1 => Just(Op::RestoreState),
        1 => prop::option::of(0usize..4096).prop_map(|flip| Op::RoundTrip { flip }),
        1 => (value_reference(), -1i32..4).prop_map(|(vr, order)| Op::OutputDerivative { vr, order }),
        1 => Just(Op::EnterEventMode),
        1 => Just(Op::EnterStepMode),
    ]
}

/// The standard's legality for the four states (FMI 3.0, 2.3 and 4.2), for the calls used.
fn legal(op: &Op, s: St) -> bool {
    use St::*;
    match op {
        Op::Set { .. } => s != Terminated,
        Op::Get { .. } | Op::GetInt32 { .. } | Op::Reset | Op::SaveState | Op::RestoreState | Op::RoundTrip { .. } => true,
        Op::EnterInit { .. } => s == Instantiated,
        Op::ExitInit => s == InitializationMode,
        Op::Step { .. } | Op::Push | Op::EnterEventMode => s == StepMode,
        Op::Terminate => s == StepMode,
        Op::OutputDerivative { .. } => matches!(s, StepMode | Terminated),
        Op::EnterStepMode => false, // only from Event Mode
    }
}

struct Run {
    c: fmi3Instance,
    log: Box<Log>,
    saved: Option<(fmi3FMUState, St)>,
    time: f64,
    early_return_allowed: bool,
}

impl Run {
    fn new(early_return_allowed: bool) -> Run {
        let log = Box::<Log>::default();
        let token = CString::new(TOKEN).unwrap();
        let c = unsafe {
            fmi3InstantiateCoSimulation(c"prop".as_ptr(), token.as_ptr(), null(), false, true, false, early_return_allowed, null(), 0, &*log as *const Log as *mut c_void, Some(record), None)
        };
        assert!(!c.is_null());
        Run { c, log, saved: None, time: 0.0, early_return_allowed }
    }

    /// Performs `op`; returns the status and the state a success leads to.
    unsafe fn call(&mut self, op: &Op, s: St) -> (fmi3Status, St) {
        let c = self.c;
        match *op {
            Op::Set { vr, value, wrong_count } => (fmi3SetFloat64(c, &vr, 1, &value, if wrong_count { 2 } else { 1 }), s),
            Op::Get { vr } => {
                let mut v = f64::NAN;
                let status = fmi3GetFloat64(c, &vr, 1, &mut v, 1);
                let calculated = reflex_sim::variables::by_value_reference(vr).is_some_and(|v| v.causality == Causality::CalculatedParameter);
                // NaN only for a calculated parameter that does not exist, and then with fmi3OK.
                if status <= fmi3Status::fmi3Warning {
                    assert!(v.is_finite() || (calculated && status == fmi3Status::fmi3OK), "fmi3GetFloat64({vr}) gave {v} with {status:?}");
                }
                (status, s)
            }
            Op::GetInt32 { vr } => {
                let mut v = 0;
                (fmi3GetInt32(c, &vr, 1, &mut v, 1), s)
            }
            Op::EnterInit { tolerance, start, stop } => {
                let status = fmi3EnterInitializationMode(c, tolerance.is_some(), tolerance.unwrap_or(0.0), start, stop.is_some(), stop.unwrap_or(0.0));
                if status <= fmi3Status::fmi3Warning {
                    self.time = start;
                }
                (status, St::InitializationMode)
            }
            Op::ExitInit => (fmi3ExitInitializationMode(c), St::StepMode),
            Op::Step { h, offset } => self.step(self.time + offset, h),
            Op::Push => {
                let m_p = by_name("M_p").unwrap().value_reference();
                let status = fmi3SetFloat64(c, &m_p, 1, &2000.0, 1);
                if status != fmi3Status::fmi3OK {
                    return (status, s);
                }
                self.step(self.time, 0.5)
            }
            Op::Terminate => (fmi3Terminate(c), St::Terminated),
            Op::Reset => {
                let status = fmi3Reset(c);
                self.time = 0.0;
                (status, St::Instantiated)
            }
            Op::SaveState => {
                let mut state = self.saved.take().map_or(null_mut(), |(p, _)| p);
                let status = fmi3GetFMUState(c, &mut state);
                if status == fmi3Status::fmi3OK {
                    self.saved = Some((state, s));
                }
                (status, s)
            }
            Op::RestoreState => match self.saved {
                Some((state, at)) => {
                    let status = fmi3SetFMUState(c, state);
                    if status == fmi3Status::fmi3OK {
                        self.time = (*(c as *mut reflex_stance::fmi3::instance::Instance)).engine.data.time;
                    }
                    (status, at)
                }
                None => (fmi3SetFMUState(c, null_mut()), s),
            },
            Op::RoundTrip { flip } => {
                let mut state = null_mut();
                let status = fmi3GetFMUState(c, &mut state);
                if status != fmi3Status::fmi3OK {
                    return (status, s);
                }
                let mut size = 0;
                assert_eq!(fmi3SerializedFMUStateSize(c, state, &mut size), fmi3Status::fmi3OK);
                let mut bytes = vec![0u8; size];
                assert_eq!(fmi3SerializeFMUState(c, state, bytes.as_mut_ptr(), size), fmi3Status::fmi3OK);
                fmi3FreeFMUState(c, &mut state);
                if let Some(bit) = flip {
                    let i = bit % (size * 8);
                    bytes[i / 8] ^= 1 << (i % 8);
                }
                let mut back = null_mut();
                let status = fmi3DeserializeFMUState(c, bytes.as_ptr(), size, &mut back);
                if flip.is_some() {
                    assert_eq!(status, fmi3Status::fmi3Error, "a flipped bit was accepted (the CRC covers every byte)");
                    assert!(back.is_null());
                } else {
                    assert_eq!(status, fmi3Status::fmi3OK, "a blob this FMU wrote was refused");
                    fmi3FreeFMUState(c, &mut back);
                }
                (status, s)
            }
            Op::OutputDerivative { vr, order } => {
                let mut v = f64::NAN;
                let status = fmi3GetOutputDerivatives(c, &vr, 1, &order, &mut v, 1);
                if status <= fmi3Status::fmi3Warning {
                    assert!(v.is_finite(), "output derivative {v}");
                }
                (status, s)
            }
            Op::EnterEventMode => (fmi3EnterEventMode(c), s),
            Op::EnterStepMode => (fmi3EnterStepMode(c), St::StepMode),
        }
    }

    unsafe fn step(&mut self, t: f64, h: f64) -> (fmi3Status, St) {
        let (mut event, mut terminate, mut early, mut last) = (true, false, true, f64::NAN);
        let status = fmi3DoStep(self.c, t, h, false, &mut event, &mut terminate, &mut early, &mut last);
        if status <= fmi3Status::fmi3Warning {
            assert!(!event, "eventHandlingNeeded without event mode");
            assert!(last.is_finite() && last > t - 1e-9 && last <= t + h + 1e-9 * (1.0 + t.abs()), "lastSuccessfulTime {last} for [{t}, {}]", t + h);
            assert!(!early || (terminate && self.early_return_allowed), "earlyReturn {early}, terminate {terminate}, allowed {}", self.early_return_allowed);
            assert!(terminate || (last - (t + h)).abs() <= 1e-9 * (1.0 + t.abs()), "a short step without terminateSimulation");
            self.time = last;
        }
        (status, St::StepMode)
    }
}

impl Drop for Run {
    fn drop(&mut self) {
        unsafe {
            if let Some((mut state, _)) = self.saved.take() {
                let _ = fmi3FreeFMUState(self.c, &mut state);
            }
            fmi3FreeInstance(self.c);
        }
    }
}

/// Calls made in each state (`CALL_STATS=1 ... -- --nocapture` prints them as they grow).
static VISITS: Mutex<[usize; 4]> = Mutex::new([0; 4]);

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, max_shrink_iters: 200, .. ProptestConfig::default() })]

    #[test]
    fn random_call_sequences_follow_the_standard(prefix in prop_oneof![1 => Just(0usize), 1 => Just(1), 4 => Just(2)], rest in prop::collection::vec(op(), 1..40), early in any::<bool>()) {
        // Most sequences start initialized, so that Step Mode is visited often.
        let start = [Op::EnterInit { tolerance: None, start: 0.0, stop: None }, Op::ExitInit];
        let ops: Vec<Op> = start[..prefix].iter().cloned().chain(rest).collect();
        let mut run = Run::new(early);
        let mut s = St::Instantiated;
        for op in &ops {
            let n = run.log.0.lock().unwrap().len();
            let (status, next) = unsafe { run.call(op, s) };
            let messages: Vec<(c_int, String)> = run.log.0.lock().unwrap()[n..].to_vec();
            for (_, m) in &messages {
                prop_assert!(!m.contains("internal error (a panic"), "{op:?}: {m}");
            }
            prop_assert!(matches!(status, fmi3Status::fmi3OK | fmi3Status::fmi3Warning | fmi3Status::fmi3Error), "{op:?}: {status:?}");
            let now = observed(run.c);
            VISITS.lock().unwrap()[s as usize] += 1;
            if std::env::var_os("CALL_STATS").is_some() {
                eprintln!("visits (Instantiated, Initialization Mode, Step Mode, Terminated): {:?}", VISITS.lock().unwrap());
            }
            if !legal(op, s) {
                prop_assert_eq!(status, fmi3Status::fmi3Error, "{:?} is illegal in {:?}", op, s);
                prop_assert!(messages.iter().any(|(st, m)| *st == 3 && m.contains("illegal call sequence")), "{op:?} in {s:?}: {messages:?}");
            }
            if status == fmi3Status::fmi3Error {
                prop_assert_eq!(now, St::Terminated, "{:?}: fmi3Error must leave the instance terminated", op);
                prop_assert!(messages.iter().any(|(st, _)| *st == 3), "{op:?}: an error without a reason");
                s = St::Terminated;
            } else {
                prop_assert_eq!(now, next, "{:?} in {:?} succeeded", op, s);
                s = next;
            }
        }
    }
}
