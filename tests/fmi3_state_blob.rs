//! The FMI 3 serialized FMU state: the FMI 2 frame (magic, version, CRC-32), tagged with the
//! instantiation token instead of the GUID, so a blob restores only into the interface that
//! wrote it; refusals name the reason; an accepted blob continues bit for bit.

use reflex_sim::variables::by_name;
use reflex_stance::fmi3::ffi::*;
use reflex_stance::fmi3::*;
use std::ffi::{CStr, CString};
use std::os::raw::{c_int, c_void};
use std::ptr::{null, null_mut};
use std::sync::Mutex;

#[derive(Default)]
struct Log(Mutex<Vec<String>>);

unsafe extern "C" fn record(env: *mut c_void, _status: c_int, _category: fmi3String, message: fmi3String) {
    (*(env as *const Log)).0.lock().unwrap().push(CStr::from_ptr(message).to_string_lossy().into_owned());
}

fn vr(name: &str) -> u32 {
    by_name(name).unwrap().value_reference()
}

unsafe fn instance(log: &Log) -> fmi3Instance {
    let token = CString::new(TOKEN).unwrap();
    let c = fmi3InstantiateCoSimulation(c"blob".as_ptr(), token.as_ptr(), null(), false, false, false, false, null(), 0, log as *const Log as *mut c_void, Some(record), None);
    assert!(!c.is_null());
    c
}

unsafe fn step(c: fmi3Instance, t: f64, h: f64) -> f64 {
    let (mut e, mut term, mut r, mut last) = (false, false, false, 0.0);
    assert_eq!(fmi3DoStep(c, t, h, false, &mut e, &mut term, &mut r, &mut last), fmi3Status::fmi3OK);
    last
}

unsafe fn bytes_of(c: fmi3Instance) -> Vec<u8> {
    let mut s = null_mut();
    assert_eq!(fmi3GetFMUState(c, &mut s), fmi3Status::fmi3OK);
    let mut size = 0;
    assert_eq!(fmi3SerializedFMUStateSize(c, s, &mut size), fmi3Status::fmi3OK);
    let mut bytes = vec![0u8; size];
    assert_eq!(fmi3SerializeFMUState(c, s, bytes.as_mut_ptr(), size - 1), fmi3Status::fmi3Error, "a buffer one byte short");
    // (the refusal moved the instance to Terminated; serializing is legal there too)
    assert_eq!(fmi3SerializeFMUState(c, s, bytes.as_mut_ptr(), size), fmi3Status::fmi3OK);
    assert_eq!(fmi3FreeFMUState(c, &mut s), fmi3Status::fmi3OK);
    bytes
}

#[test]
fn a_blob_continues_bit_for_bit_and_foreign_or_damaged_ones_are_refused() {
    unsafe {
        let log = Log::default();
        let a = instance(&log);
        assert_eq!(fmi3EnterInitializationMode(a, false, 0.0, 0.0, false, 0.0), fmi3Status::fmi3OK);
        assert_eq!(fmi3ExitInitializationMode(a), fmi3Status::fmi3OK);
        assert_eq!(fmi3SetFloat64(a, &vr("M_p"), 1, &10.0, 1), fmi3Status::fmi3OK);
        let mut t = 0.0;
        for _ in 0..30 {
            t = step(a, t, 0.01);
        }
        let mut s = null_mut();
        assert_eq!(fmi3GetFMUState(a, &mut s), fmi3Status::fmi3OK);
        let bytes = {
            let mut size = 0;
            fmi3SerializedFMUStateSize(a, s, &mut size);
            let mut b = vec![0u8; size];
            assert_eq!(fmi3SerializeFMUState(a, s, b.as_mut_ptr(), size), fmi3Status::fmi3OK);
            b
        };
        fmi3FreeFMUState(a, &mut s);
        let theta = vr("theta");
        let mut expected = Vec::new();
        let t0 = t;
        for _ in 0..50 {
            t = step(a, t, 0.01);
            let mut v = 0.0;
            fmi3GetFloat64(a, &theta, 1, &mut v, 1);
            expected.push(v.to_bits());
        }
        // Into a fresh instance: the same numbers, bit for bit.
        let b = instance(&log);
        let mut restored = null_mut();
        assert_eq!(fmi3DeserializeFMUState(b, bytes.as_ptr(), bytes.len(), &mut restored), fmi3Status::fmi3OK);
        assert_eq!(fmi3SetFMUState(b, restored), fmi3Status::fmi3OK);
        let mut t = t0;
        for (k, want) in expected.iter().enumerate() {
            t = step(b, t, 0.01);
            let mut v = 0.0;
            fmi3GetFloat64(b, &theta, 1, &mut v, 1);
            assert_eq!(v.to_bits(), *want, "step {k} after the restore");
        }
        fmi3FreeFMUState(b, &mut restored);

        // Damaged and foreign blobs: refused with the reason, nothing handed out.
        let fmi2_blob = {
            let l2 = reflex_stance::fmi2::host::RecordingLog::default();
            let functions = l2.callbacks();
            let guid = CString::new(reflex_stance::fmi2::GUID).unwrap();
            let c2 = reflex_stance::fmi2::fmi2Instantiate(c"two".as_ptr(), reflex_stance::fmi2::ffi::fmi2Type::fmi2CoSimulation, guid.as_ptr(), null(), &functions, 0, 0);
            let blob = reflex_stance::fmi2::host::current_state_bytes(c2).unwrap();
            // And the FMI 3 blob into the FMI 2 interface: refused the same way.
            let mut s2 = null_mut();
            let status = reflex_stance::fmi2::fmi2DeSerializeFMUstate(c2, bytes.as_ptr().cast(), bytes.len(), &mut s2);
            assert_eq!(status, reflex_stance::fmi2::ffi::fmi2Status::fmi2Error);
            assert!(s2.is_null());
            assert!(l2.entries().iter().any(|e| e.message.contains("saved by a different FMU") && e.message.contains(TOKEN)), "{:?}", l2.entries());
            reflex_stance::fmi2::fmi2FreeInstance(c2);
            blob
        };
        let mut flipped = bytes.clone();
        flipped[bytes.len() / 2] ^= 0x10;
        let mut version = bytes.clone();
        version[4] = 99;
        let cases: [(&str, &[u8], &str); 5] = [
            ("an FMI 2 blob", &fmi2_blob, "saved by a different FMU"),
            ("a truncated blob", &bytes[..bytes.len() - 7], "length fields say"),
            ("a flipped bit", &flipped, "checksum mismatch"),
            ("another format version", &version, "format version 99"),
            ("no magic", b"not a state at all", "magic bytes"),
        ];
        for (what, blob, reason) in cases {
            let c = instance(&log);
            log.0.lock().unwrap().clear();
            let mut out = null_mut();
            assert_eq!(fmi3DeserializeFMUState(c, blob.as_ptr(), blob.len(), &mut out), fmi3Status::fmi3Error, "{what}");
            assert!(out.is_null(), "{what}");
            let messages = log.0.lock().unwrap().clone();
            assert!(messages.iter().any(|m| m.starts_with("fmi3DeserializeFMUState: serialized FMU state refused") && m.contains(reason)), "{what}: {messages:?}");
            fmi3FreeInstance(c);
        }
        let _ = bytes_of(b);
        fmi3FreeInstance(a);
        fmi3FreeInstance(b);
    }
}

/// The ankle actuator through the same exports (picked by its token): its blobs restore into
/// its instances only; a stance state, live or serialized, is refused by an ankle instance
/// with the reason, and the other way round; the FMI 2 ankle's blob too.
#[test]
fn states_of_the_ankle_and_the_stance_model_are_refused_by_each_other() {
    unsafe {
        let log = Log::default();
        let stance = instance(&log);
        let token = CString::new(ANKLE_TOKEN).unwrap();
        let new_ankle = || {
            let c = fmi3InstantiateCoSimulation(c"ankle".as_ptr(), token.as_ptr(), null(), false, false, false, false, null(), 0, &log as *const Log as *mut c_void, Some(record), None);
            assert!(!c.is_null());
            c
        };
        let ankle = new_ankle();
        for c in [stance, ankle] {
            assert_eq!(fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), fmi3Status::fmi3OK);
            assert_eq!(fmi3ExitInitializationMode(c), fmi3Status::fmi3OK);
        }
        // The ankle's theta is an input (its own value reference); lean it and step.
        let theta = reflex_sim::ankle::VARIABLES.iter().position(|v| v.name == "theta").unwrap() as u32;
        assert_eq!(fmi3SetFloat64(ankle, &theta, 1, &0.01, 1), fmi3Status::fmi3OK);
        let mut t = 0.0;
        for _ in 0..10 {
            step(stance, t, 0.01);
            t = step(ankle, t, 0.01);
        }
        let (mut ankle_state, mut stance_state) = (null_mut(), null_mut());
        assert_eq!(fmi3GetFMUState(ankle, &mut ankle_state), fmi3Status::fmi3OK);
        assert_eq!(fmi3GetFMUState(stance, &mut stance_state), fmi3Status::fmi3OK);
        let serialized = |c: fmi3Instance, s: fmi3FMUState| {
            let mut size = 0;
            assert_eq!(fmi3SerializedFMUStateSize(c, s, &mut size), fmi3Status::fmi3OK);
            let mut bytes = vec![0u8; size];
            assert_eq!(fmi3SerializeFMUState(c, s, bytes.as_mut_ptr(), size), fmi3Status::fmi3OK);
            bytes
        };
        let (ankle_blob, stance_blob) = (serialized(ankle, ankle_state), serialized(stance, stance_state));
        let fmi2_ankle_blob = {
            let l2 = reflex_stance::fmi2::host::RecordingLog::default();
            let functions = l2.callbacks();
            let guid = CString::new(reflex_stance::fmi2::ANKLE_GUID).unwrap();
            let c2 = reflex_stance::fmi2::fmi2Instantiate(c"two".as_ptr(), reflex_stance::fmi2::ffi::fmi2Type::fmi2CoSimulation, guid.as_ptr(), null(), &functions, 0, 0);
            let blob = reflex_stance::fmi2::host::current_state_bytes(c2).unwrap();
            reflex_stance::fmi2::fmi2FreeInstance(c2);
            blob
        };
        let refused = |c: fmi3Instance, what: &str, reason: &str, call: &dyn Fn() -> fmi3Status| {
            assert_eq!(fmi3Reset(c), fmi3Status::fmi3OK);
            log.0.lock().unwrap().clear();
            assert_eq!(call(), fmi3Status::fmi3Error, "{what}");
            let messages = log.0.lock().unwrap().clone();
            assert!(messages.iter().any(|m| m.contains(reason)), "{what}: {messages:?}");
        };
        let other = "an FMU state of the other model this library hosts";
        refused(ankle, "a live stance state into the ankle", other, &|| fmi3SetFMUState(ankle, stance_state));
        refused(stance, "a live ankle state into the stance model", other, &|| fmi3SetFMUState(stance, ankle_state));
        refused(ankle, "serializing a stance state with the ankle", other, &|| {
            let mut size = 0;
            fmi3SerializedFMUStateSize(ankle, stance_state, &mut size)
        });
        refused(ankle, "freeing a stance state with the ankle", other, &|| {
            let mut slot = stance_state;
            fmi3FreeFMUState(ankle, &mut slot)
        });
        assert!(!stance_state.is_null(), "a refused free leaves the state as it was");
        for (c, blob, what) in [(ankle, &stance_blob, "a stance blob into the ankle"), (stance, &ankle_blob, "an ankle blob into the stance model"), (ankle, &fmi2_ankle_blob, "an FMI 2 ankle blob")] {
            refused(c, what, "saved by a different FMU", &|| {
                let mut out = null_mut();
                let status = fmi3DeserializeFMUState(c, blob.as_ptr(), blob.len(), &mut out);
                assert!(out.is_null(), "{what}");
                status
            });
        }
        // Its own blob restores into a fresh ankle instance and continues bit for bit.
        let fresh = new_ankle();
        let mut restored = null_mut();
        assert_eq!(fmi3DeserializeFMUState(fresh, ankle_blob.as_ptr(), ankle_blob.len(), &mut restored), fmi3Status::fmi3OK);
        assert_eq!(fmi3SetFMUState(fresh, restored), fmi3Status::fmi3OK);
        assert_eq!(fmi3SetFMUState(ankle, ankle_state), fmi3Status::fmi3OK);
        let m_mus = reflex_sim::ankle::VARIABLES.iter().position(|v| v.name == "M_mus").unwrap() as u32;
        for _ in 0..10 {
            step(ankle, t, 0.01);
            t = step(fresh, t, 0.01);
            let (mut a, mut b) = (0.0, 0.0);
            fmi3GetFloat64(ankle, &m_mus, 1, &mut a, 1);
            fmi3GetFloat64(fresh, &m_mus, 1, &mut b, 1);
            assert_eq!(a.to_bits(), b.to_bits());
            assert!(a < -10.0, "the tendons resist the lean: {a}");
        }
        for (c, s) in [(fresh, &mut restored), (ankle, &mut ankle_state), (stance, &mut stance_state)] {
            assert_eq!(fmi3FreeFMUState(c, s), fmi3Status::fmi3OK);
        }
        for c in [stance, ankle, fresh] {
            fmi3FreeInstance(c);
        }
    }
}
