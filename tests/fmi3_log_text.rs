//! What an FMI 3 importer reads in its log: a session with every category on (parameters,
//! initialization, steps, a fall, mistakes, FMU states, refused instantiations) names only
//! FMI 3 functions (the shared engine's FMI 2 names are reworded), starts each message with
//! the function, and doubles `#`, the FMI 3.0 escape for value references (2.3.1).

use reflex_sim::variables::by_name;
use reflex_stance::fmi3::ffi::*;
use reflex_stance::fmi3::*;
use std::ffi::{CStr, CString};
use std::os::raw::{c_int, c_void};
use std::ptr::{null, null_mut};
use std::sync::Mutex;

static MESSAGES: Mutex<Vec<(c_int, String, String)>> = Mutex::new(Vec::new());

unsafe extern "C" fn record(_env: *mut c_void, status: c_int, category: fmi3String, message: fmi3String) {
    let text = |p: fmi3String| CStr::from_ptr(p).to_string_lossy().into_owned();
    MESSAGES.lock().unwrap().push((status, text(category), text(message)));
}

fn vr(name: &str) -> u32 {
    by_name(name).unwrap().value_reference()
}

#[test]
fn a_whole_session_speaks_fmi3() {
    unsafe {
        let token = CString::new(TOKEN).unwrap();
        let wrong = CString::new("{not-the-token}").unwrap();
        assert!(fmi3InstantiateCoSimulation(c"a#b".as_ptr(), wrong.as_ptr(), null(), false, true, false, true, null(), 0, null_mut(), Some(record), None).is_null());
        assert!(fmi3InstantiateCoSimulation(c"ev".as_ptr(), token.as_ptr(), null(), false, true, true, true, null(), 0, null_mut(), Some(record), None).is_null());
        let c = fmi3InstantiateCoSimulation(c"session #1".as_ptr(), token.as_ptr(), c"/tmp/res/".as_ptr(), false, true, false, true, null(), 0, null_mut(), Some(record), None);
        assert!(!c.is_null());
        let (kp, u, m_p, theta) = (vr("kp"), vr("u"), vr("M_p"), vr("theta"));
        assert_eq!(fmi3SetFloat64(c, [kp, u].as_ptr(), 2, [0.0, 0.01].as_ptr(), 2), fmi3Status::fmi3OK);
        assert_eq!(fmi3SetFloat64(c, &kp, 1, &f64::NAN, 1), fmi3Status::fmi3Error); // -> Terminated
        assert_eq!(fmi3Reset(c), fmi3Status::fmi3OK);
        assert_eq!(fmi3SetFloat64(c, [kp, u].as_ptr(), 2, [0.0, 0.01].as_ptr(), 2), fmi3Status::fmi3OK);
        assert_eq!(fmi3EnterInitializationMode(c, true, 1e-6, 0.0, false, 0.0), fmi3Status::fmi3OK);
        assert_eq!(fmi3ExitInitializationMode(c), fmi3Status::fmi3OK);
        let mut state = null_mut();
        assert_eq!(fmi3GetFMUState(c, &mut state), fmi3Status::fmi3OK);
        assert_eq!(fmi3SetFloat64(c, &m_p, 1, &50.0, 1), fmi3Status::fmi3OK);
        let (mut e, mut t, mut r, mut last) = (false, false, false, 0.0);
        let mut n = 0;
        while !t {
            assert_eq!(fmi3DoStep(c, last, 0.01, false, &mut e, &mut t, &mut r, &mut last), fmi3Status::fmi3OK);
            n += 1;
            assert!(n < 1000, "no fall");
        }
        let mut value = 0.0;
        assert_eq!(fmi3GetFloat64(c, &theta, 1, &mut value, 1), fmi3Status::fmi3OK);
        assert_eq!(fmi3DoStep(c, last, 0.01, false, &mut e, &mut t, &mut r, &mut last), fmi3Status::fmi3Error);
        assert_eq!(fmi3SetFMUState(c, state), fmi3Status::fmi3OK);
        assert_eq!(fmi3GetInt32(c, &kp, 1, null_mut(), 1), fmi3Status::fmi3Error);
        assert_eq!(fmi3SetFMUState(c, state), fmi3Status::fmi3OK);
        assert_eq!(fmi3FreeFMUState(c, &mut state), fmi3Status::fmi3OK);
        assert_eq!(fmi3Terminate(c), fmi3Status::fmi3OK);
        fmi3FreeInstance(c);
    }
    let messages = MESSAGES.lock().unwrap().clone();
    assert!(messages.len() >= 12, "{messages:#?}");
    for (status, category, message) in &messages {
        assert!(!message.contains("fmi2"), "an FMI 2 name reached an FMI 3 importer: {message}");
        assert!(message.starts_with("fmi3"), "the message does not name its function: {message}");
        assert!(!message.replace("##", "").contains('#'), "an unescaped # (FMI 3's value-reference escape): {message}");
        let expected = match status { 0 => "logEvents", 1 => "logStatusWarning", 3 => "logStatusError", _ => "?" };
        assert_eq!(category, expected, "{message}");
    }
    let has = |needle: &str| messages.iter().any(|(_, _, m)| m.contains(needle));
    assert!(has("fmi3InstantiateCoSimulation: instantiationToken '{not-the-token}' does not match"));
    assert!(has("fmi3InstantiateCoSimulation: eventModeUsed = true, but this FMU declares hasEventMode = false"));
    assert!(has("session ##1"), "the instance name with its # doubled");
    assert!(has("fmi3SetFloat64: kp = NaN is not a finite number") || has("fmi3SetFloat64: kp = nan"), "{messages:#?}");
    assert!(has("fmi3EnterInitializationMode: start time 0 s"));
    assert!(has("fmi3DoStep: the body fell"));
    assert!(has("fmi3DoStep: the body fell at t = ") && has("terminateSimulation = true: the run cannot go on"));
    assert!(has("fmi3GetInt32: kp (value reference 14) is a Float64 variable, not Int32") || has("is a Float64 variable, not Int32"));
    assert!(has("fmi3SetFMUState: restored"));
}
