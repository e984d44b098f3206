//! FMU-state pointers an importer gets wrong, through both standards' exports: each is
//! looked up among the live states before it is read, so a wild pointer (one no allocation
//! has: reading it would crash the test), a freed state, a state of the other model or
//! standard, and a state passed where a pointer to one belongs are refused with the reason
//! in the log; fmusim 0.0.39's call, the state itself given to fmi2FreeFMUstate /
//! fmi3FreeFMUState instead of a pointer to it, frees it with a warning naming the mistake.
//! A live state of another instance of the same model is a state of this FMU: it restores.

use reflex_sim::variables::by_name;
use reflex_stance::fmi2::host::RecordingLog;
use std::ffi::{CStr, CString};
use std::os::raw::{c_int, c_void};
use std::ptr::{null, null_mut};
use std::sync::Mutex;

/// An address no allocation has: the state functions must refuse it without reading it.
const WILD: *mut c_void = 0x10 as *mut c_void;

fn vr(name: &str) -> u32 {
    by_name(name).unwrap().value_reference()
}

mod fmi2 {
    use super::*;
    use reflex_stance::fmi2::ffi::*;
    use reflex_stance::fmi2::*;

    pub struct Fmu {
        pub c: fmi2Component,
        pub log: Box<RecordingLog>,
    }

    impl Fmu {
        /// An instance in stepComplete after one step, at M_p = `m_p`.
        pub fn started(name: &str, m_p: f64) -> Fmu {
            let log = Box::new(RecordingLog::default());
            let functions = log.callbacks();
            let (name, guid) = (CString::new(name).unwrap(), CString::new(GUID).unwrap());
            let c = unsafe { fmi2Instantiate(name.as_ptr(), fmi2Type::fmi2CoSimulation, guid.as_ptr(), null(), &functions, 0, 1) };
            assert!(!c.is_null());
            unsafe {
                assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2Status::fmi2OK);
                assert_eq!(fmi2EnterInitializationMode(c), fmi2Status::fmi2OK);
                assert_eq!(fmi2ExitInitializationMode(c), fmi2Status::fmi2OK);
                assert_eq!(fmi2SetReal(c, &vr("M_p"), 1, &m_p), fmi2Status::fmi2OK);
                assert_eq!(fmi2DoStep(c, 0.0, 0.01, 0), fmi2Status::fmi2OK);
            }
            Fmu { c, log }
        }

        pub fn state(&self) -> fmi2FMUstate {
            let mut state = null_mut();
            assert_eq!(unsafe { fmi2GetFMUstate(self.c, &mut state) }, fmi2Status::fmi2OK);
            state
        }

        pub fn theta(&self) -> f64 {
            let mut value = f64::NAN;
            assert_eq!(unsafe { fmi2GetReal(self.c, &vr("theta"), 1, &mut value) }, fmi2Status::fmi2OK);
            value
        }

        /// The call's status is `status`, the last message names `reason`, and the instance
        /// is unharmed (FMI 2: a refused call leaves the state as it was).
        pub fn expect(&self, what: &str, status: fmi2Status, reason: &str, call: impl FnOnce() -> fmi2Status) {
            self.log.clear();
            assert_eq!(call(), status, "{what}");
            let messages: Vec<String> = self.log.entries().iter().map(|e| e.text()).collect();
            assert!(messages.iter().any(|m| m.contains(reason)), "{what}: {messages:?}");
            let mut now = f64::NAN;
            assert_eq!(unsafe { fmi2GetRealStatus(self.c, fmi2StatusKind::fmi2LastSuccessfulTime, &mut now) }, fmi2Status::fmi2OK);
            assert_eq!(unsafe { fmi2DoStep(self.c, now, 0.01, 0) }, fmi2Status::fmi2OK, "{what}: the instance steps on");
            let mut back = self.state();
            unsafe { fmi2FreeFMUstate(self.c, &mut back) };
        }
    }

    impl Drop for Fmu {
        fn drop(&mut self) {
            unsafe { fmi2FreeInstance(self.c) }
        }
    }
}

mod fmi3 {
    use super::*;
    use reflex_stance::fmi3::ffi::*;
    use reflex_stance::fmi3::*;

    #[derive(Default)]
    pub struct Log(pub Mutex<Vec<(c_int, String)>>);

    unsafe extern "C" fn record(env: *mut c_void, status: c_int, _category: fmi3String, message: fmi3String) {
        (*(env as *const Log)).0.lock().unwrap().push((status, CStr::from_ptr(message).to_string_lossy().into_owned()));
    }

    pub struct Fmu {
        pub c: fmi3Instance,
        pub log: Box<Log>,
    }

    impl Fmu {
        pub fn started(name: &str) -> Fmu {
            let log = Box::new(Log::default());
            let (name, token) = (CString::new(name).unwrap(), CString::new(TOKEN).unwrap());
            let environment = &*log as *const Log as *mut c_void;
            let c = unsafe { fmi3InstantiateCoSimulation(name.as_ptr(), token.as_ptr(), null(), false, true, false, false, null(), 0, environment, Some(record), None) };
            assert!(!c.is_null());
            let fmu = Fmu { c, log };
            fmu.start();
            fmu
        }

        fn start(&self) {
            unsafe {
                assert_eq!(fmi3EnterInitializationMode(self.c, false, 0.0, 0.0, false, 0.0), fmi3Status::fmi3OK);
                assert_eq!(fmi3ExitInitializationMode(self.c), fmi3Status::fmi3OK);
            }
        }

        pub fn state(&self) -> fmi3FMUState {
            let mut state = null_mut();
            assert_eq!(unsafe { fmi3GetFMUState(self.c, &mut state) }, fmi3Status::fmi3OK);
            state
        }

        /// The call's status is `status` and a message names `reason`; after an fmi3Error
        /// the instance is in Terminated (FMI 3.0, 2.3.1), from which a reset leads on.
        pub fn expect(&self, what: &str, status: fmi3Status, reason: &str, call: impl FnOnce() -> fmi3Status) {
            self.log.0.lock().unwrap().clear();
            assert_eq!(call(), status, "{what}");
            let messages = self.log.0.lock().unwrap().clone();
            assert!(messages.iter().any(|(_, m)| m.contains(reason)), "{what}: {messages:?}");
            assert_eq!(unsafe { fmi3Reset(self.c) }, fmi3Status::fmi3OK, "{what}");
            self.start();
        }
    }

    impl Drop for Fmu {
        fn drop(&mut self) {
            unsafe { fmi3FreeInstance(self.c) }
        }
    }
}

const FREED: &str = "was not made by this FMU or was already freed";
const ITSELF: &str = "is the FMU state itself, not a pointer to it (fmusim 0.0.39 passes it so)";
const SLOT: &str = "is an FMU state itself, not a pointer to where one is to be stored";

#[test]
fn fmi2_state_pointers_are_looked_up_before_they_are_read() {
    use reflex_stance::fmi2::ffi::*;
    use reflex_stance::fmi2::*;
    let fmu = fmi2::Fmu::started("registry", 10.0);
    let c = fmu.c;
    unsafe {
        // A wild pointer, as the state and as what the state pointer points to.
        fmu.expect("set a wild pointer", fmi2Status::fmi2Error, FREED, || fmi2SetFMUstate(c, WILD));
        fmu.expect("size of a wild pointer", fmi2Status::fmi2Error, FREED, || fmi2SerializedFMUstateSize(c, WILD, &mut 0));
        fmu.expect("serialize a wild pointer", fmi2Status::fmi2Error, FREED, || fmi2SerializeFMUstate(c, WILD, null_mut(), 0));
        let mut wild = WILD;
        fmu.expect("free a wild pointer", fmi2Status::fmi2Error, FREED, || fmi2FreeFMUstate(c, &mut wild));
        assert_eq!(wild, WILD, "a refused free leaves the importer's pointer as it was");

        // A freed state: refused, not read, not freed twice.
        let mut state = fmu.state();
        let stale = state;
        assert_eq!(fmi2FreeFMUstate(c, &mut state), fmi2Status::fmi2OK);
        assert!(state.is_null());
        fmu.expect("set a freed state", fmi2Status::fmi2Error, FREED, || fmi2SetFMUstate(c, stale));
        let mut again = stale;
        fmu.expect("free a freed state", fmi2Status::fmi2Error, FREED, || fmi2FreeFMUstate(c, &mut again));

        // fmusim's call: the state itself where a pointer to it belongs. Freed, with a
        // warning sent though no category is enabled; then it is gone.
        assert_eq!(fmi2SetDebugLogging(c, 0, 0, null()), fmi2Status::fmi2OK);
        let state = fmu.state();
        fmu.expect("fmusim's free", fmi2Status::fmi2Warning, ITSELF, || fmi2FreeFMUstate(c, state as *mut fmi2FMUstate));
        assert_eq!(fmu.log.entries().last().unwrap().status, fmi2Status::fmi2Warning);
        fmu.expect("set the state fmusim freed", fmi2Status::fmi2Error, FREED, || fmi2SetFMUstate(c, state));

        // A state where a pointer to one belongs, for a new state: refused, the state intact.
        let mut state = fmu.state();
        fmu.expect("get into a state", fmi2Status::fmi2Error, SLOT, || fmi2GetFMUstate(c, state as *mut fmi2FMUstate));
        fmu.expect("deserialize into a state", fmi2Status::fmi2Error, SLOT, || fmi2DeSerializeFMUstate(c, [0u8; 4].as_ptr().cast(), 4, state as *mut fmi2FMUstate));
        assert_eq!(fmi2SetFMUstate(c, state), fmi2Status::fmi2OK, "the state is unharmed");
        assert_eq!(fmi2FreeFMUstate(c, &mut state), fmi2Status::fmi2OK);

        // Another instance's live state is a state of this FMU: it restores, bit for bit.
        let other = fmi2::Fmu::started("other", -20.0);
        let mut theirs = other.state();
        assert_eq!(fmi2SetFMUstate(c, theirs), fmi2Status::fmi2OK);
        assert_eq!(fmu.theta().to_bits(), other.theta().to_bits());
        assert_eq!(fmi2FreeFMUstate(c, &mut theirs), fmi2Status::fmi2OK);

        // A live FMI 3 state of the same model: refused, naming the other interface.
        let fmu3 = fmi3::Fmu::started("three");
        let mut state3 = fmu3.state();
        fmu.expect("set an FMI 3 state", fmi2Status::fmi2Error, "this library's other FMI interface", || fmi2SetFMUstate(c, state3));
        assert_eq!(reflex_stance::fmi3::fmi3FreeFMUState(fmu3.c, &mut state3), reflex_stance::fmi3::ffi::fmi3Status::fmi3OK);
    }
}

#[test]
fn fmi3_state_pointers_are_looked_up_before_they_are_read() {
    use reflex_stance::fmi3::ffi::*;
    use reflex_stance::fmi3::*;
    let fmu = fmi3::Fmu::started("registry");
    let c = fmu.c;
    unsafe {
        fmu.expect("set a wild pointer", fmi3Status::fmi3Error, FREED, || fmi3SetFMUState(c, WILD));
        fmu.expect("size of a wild pointer", fmi3Status::fmi3Error, FREED, || fmi3SerializedFMUStateSize(c, WILD, &mut 0));
        fmu.expect("serialize a wild pointer", fmi3Status::fmi3Error, FREED, || fmi3SerializeFMUState(c, WILD, null_mut(), 0));
        let mut wild = WILD;
        fmu.expect("free a wild pointer", fmi3Status::fmi3Error, FREED, || fmi3FreeFMUState(c, &mut wild));
        assert_eq!(wild, WILD);

        let mut state = fmu.state();
        let stale = state;
        assert_eq!(fmi3FreeFMUState(c, &mut state), fmi3Status::fmi3OK);
        assert!(state.is_null());
        fmu.expect("set a freed state", fmi3Status::fmi3Error, FREED, || fmi3SetFMUState(c, stale));
        let mut again = stale;
        fmu.expect("free a freed state", fmi3Status::fmi3Error, FREED, || fmi3FreeFMUState(c, &mut again));

        let state = fmu.state();
        fmu.expect("fmusim's free", fmi3Status::fmi3Warning, ITSELF, || fmi3FreeFMUState(c, state as *mut fmi3FMUState));
        fmu.expect("set the state fmusim freed", fmi3Status::fmi3Error, FREED, || fmi3SetFMUState(c, state));

        let mut state = fmu.state();
        fmu.expect("get into a state", fmi3Status::fmi3Error, SLOT, || fmi3GetFMUState(c, state as *mut fmi3FMUState));
        fmu.expect("deserialize into a state", fmi3Status::fmi3Error, SLOT, || fmi3DeserializeFMUState(c, [0u8; 4].as_ptr(), 4, state as *mut fmi3FMUState));
        assert_eq!(fmi3SetFMUState(c, state), fmi3Status::fmi3OK, "the state is unharmed");
        assert_eq!(fmi3FreeFMUState(c, &mut state), fmi3Status::fmi3OK);

        let other = fmi3::Fmu::started("other");
        let mut theirs = other.state();
        assert_eq!(fmi3SetFMUState(c, theirs), fmi3Status::fmi3OK, "another instance's live state restores");
        assert_eq!(fmi3FreeFMUState(c, &mut theirs), fmi3Status::fmi3OK);

        let fmu2 = fmi2::Fmu::started("two", 0.0);
        let mut state2 = fmu2.state();
        fmu.expect("set an FMI 2 state", fmi3Status::fmi3Error, "this library's other FMI interface", || fmi3SetFMUState(c, state2));
        assert_eq!(reflex_stance::fmi2::fmi2FreeFMUstate(fmu2.c, &mut state2), reflex_stance::fmi2::ffi::fmi2Status::fmi2OK);
    }
}
