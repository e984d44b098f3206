//! The properties the fuzz targets check, as plain functions of a byte string: each panics
//! when the FMU breaks a promise, and returns normally otherwise.
//!
//! One source, three users: the libFuzzer targets in `fuzz/fuzz_targets/` (cargo fuzz,
//! nightly), the stable random driver `examples/fuzz_stable.rs` (what CI runs), and
//! `tests/fuzz_regressions.rs`, which replays every input kept in `fuzz/regressions/`
//! with `cargo test`. It uses nothing but `reflex_stance` and std.
//!
//! * [`deserialize_state`]: fmi2DeSerializeFMUstate on arbitrary bytes, either as they come
//!   or as a payload wrapped in a valid frame (magic, version, GUID, length, CRC-32), so
//!   that the fuzzer gets past the checksum to the decoder; a state that is accepted is
//!   restored, read and stepped, and must behave.
//! * [`instantiate_and_set`]: fmi2Instantiate with arbitrary instance name, GUID and
//!   resource location, then fmi2SetReal / fmi2GetReal with arbitrary value references and
//!   values, before and after initialization, and one step.
//! * [`deserialize_state3`]: the same for fmi3DeserializeFMUState (frame tagged with the
//!   FMI 3 instantiation token), restored, read with fmi3GetFloat64 and stepped.
//! * [`xml_escape`]: the escaping that model-description (and documentation) generation
//!   uses, on arbitrary text: the result must be well-formed XML attribute text that reads
//!   back as the input.

#![allow(dead_code)]

use reflex_stance::fmi2::ffi::*;
use reflex_stance::fmi2::host::RecordingLog as Log;
use reflex_stance::fmi2::*;
use reflex_stance::fmi2::GUID;
use reflex_sim::variables::VARIABLES;
use std::ptr::{null, null_mut};

/// The targets by name (the names of the libFuzzer targets and of `fuzz/regressions/*`).
pub const TARGETS: [(&str, fn(&[u8])); 4] = [
    ("deserialize_state", deserialize_state),
    ("instantiate_and_set", instantiate_and_set),
    ("xml_escape", xml_escape),
    ("deserialize_state3", deserialize_state3),
];

/// What every message must be: no caught panic, and a safe printf format (every `%` doubled).
fn check_log(log: &Log) {
    for entry in log.entries() {
        let (status, message) = (entry.status, entry.message);
        // "<function>: internal error (a panic, caught): ..." (the text may also quote
        // fuzzed strings, so only the start of the message counts).
        let panicked = message.split_once(": ").is_some_and(|(_, rest)| rest.starts_with("internal error (a panic, caught)"));
        assert!(!panicked, "the FMU panicked: {status:?} {message}");
        assert!(!message.replace("%%", "").contains('%'), "an unescaped % reached the logger: {message}");
    }
}

/// A C string from fuzz bytes: up to the first NUL, NUL-terminated.
fn c_bytes(bytes: &[u8]) -> Vec<u8> {
    let end = bytes.iter().position(|&b| b == 0).unwrap_or(bytes.len());
    let mut out = bytes[..end].to_vec();
    out.push(0);
    out
}

/// Splits off a length-prefixed field (one length byte).
fn field<'a>(data: &mut &'a [u8]) -> &'a [u8] {
    let Some((&len, rest)) = data.split_first() else { return &[] };
    let len = (len as usize).min(rest.len());
    let (head, tail) = rest.split_at(len);
    *data = tail;
    head
}

fn instance(log: &Log, name: &str) -> fmi2Component {
    let functions = log.callbacks();
    let name = c_bytes(name.as_bytes());
    let guid = c_bytes(GUID.as_bytes());
    let c = unsafe {
        fmi2Instantiate(name.as_ptr().cast(), fmi2Type::fmi2CoSimulation, guid.as_ptr().cast(), null(), &functions, 0, 1)
    };
    assert!(!c.is_null());
    c
}

/// The calculated parameters run the stability analysis; reading them is fuzzed too (these
/// fuzzers found it hanging for tau ~ 1e-305 s and kp ~ -7e304 1/m: fixed in
/// `analysis::roots`, inputs kept in `fuzz/regressions/`).
const READ_CALCULATED_PARAMETERS: bool = true;

fn is_calculated(vr: u32) -> bool {
    reflex_sim::variables::by_value_reference(vr)
        .is_some_and(|v| v.causality == reflex_sim::variables::Causality::CalculatedParameter)
}

/// Reads every variable; whatever is handed back with fmi2OK or fmi2Warning must be finite,
/// but for a calculated parameter the analysis has no value for: that one is NaN (with
/// fmi2OK and its reason logged, so that importers that stop at the first status above OK run on).
unsafe fn read_all(c: fmi2Component) {
    for variable in VARIABLES {
        if !READ_CALCULATED_PARAMETERS && is_calculated(variable.value_reference()) {
            continue;
        }
        let vr = variable.value_reference();
        let mut value = f64::NAN;
        let status = fmi2GetReal(c, &vr, 1, &mut value);
        let unavailable = value.is_nan() && is_calculated(vr);
        if status <= fmi2Status::fmi2Warning && !unavailable {
            assert!(value.is_finite(), "fmi2GetReal({}) gave {value} with {status:?}", variable.name);
        }
    }
}

/// Wraps `payload` in a valid version-1 frame of this FMU.
pub fn framed(payload: &[u8]) -> Vec<u8> {
    // The current frame, so that the fuzzer's bytes reach the payload decoder.
    let mut blob = reflex_stance::engine::state::MAGIC.to_vec();
    blob.extend_from_slice(&reflex_stance::engine::state::FORMAT_VERSION.to_le_bytes());
    blob.extend_from_slice(&(GUID.len() as u32).to_le_bytes());
    blob.extend_from_slice(GUID.as_bytes());
    blob.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    blob.extend_from_slice(payload);
    let crc = reflex_stance::engine::state::crc32(&blob);
    blob.extend_from_slice(&crc.to_le_bytes());
    blob
}

/// First byte even: the rest is a payload put into a valid frame. Odd: the rest as it is.
pub fn deserialize_state(data: &[u8]) {
    let Some((&mode, rest)) = data.split_first() else { return };
    let blob = if mode % 2 == 0 { framed(rest) } else { rest.to_vec() };
    // The pure decoder first: it must not panic, and what it accepts must re-encode.
    let decoded = reflex_stance::engine::state::decode_for::<reflex_stance::engine::InstanceData>(&blob, reflex_stance::fmi2::GUID);
    let log = Log::default();
    let c = instance(&log, "fuzz");
    unsafe {
        let mut state: fmi2FMUstate = null_mut();
        let ptr = if blob.is_empty() { null() } else { blob.as_ptr().cast() };
        let status = fmi2DeSerializeFMUstate(c, ptr, blob.len(), &mut state);
        let consistent = decoded.as_ref().map(|d| d.check_consistent().is_ok()).unwrap_or(false);
        assert_eq!(status == fmi2Status::fmi2OK, consistent, "fmi2DeSerializeFMUstate and decode disagree: {status:?}");
        if status == fmi2Status::fmi2OK {
            assert!(!state.is_null());
            // Accepted: restore it, read everything, take one short step, serialize again.
            let restore = fmi2SetFMUstate(c, state);
            assert_eq!(restore, fmi2Status::fmi2OK);
            read_all(c);
            let time = (*(c as *const reflex_stance::fmi2::instance::Instance)).engine.data.time;
            let _ = fmi2DoStep(c, time, 1e-3, fmi2False);
            read_all(c);
            let mut again: fmi2FMUstate = null_mut();
            if fmi2GetFMUstate(c, &mut again) == fmi2Status::fmi2OK {
                let mut size = 0usize;
                if fmi2SerializedFMUstateSize(c, again, &mut size) == fmi2Status::fmi2OK {
                    let mut bytes = vec![0u8; size];
                    let status = fmi2SerializeFMUstate(c, again, bytes.as_mut_ptr().cast(), size);
                    assert_eq!(status, fmi2Status::fmi2OK);
                    let mut back: fmi2FMUstate = null_mut();
                    let status = fmi2DeSerializeFMUstate(c, bytes.as_ptr().cast(), size, &mut back);
                    assert_eq!(status, fmi2Status::fmi2OK, "a state this FMU serialized is refused: {:?}", log.entries().last());
                    fmi2FreeFMUstate(c, &mut back);
                }
                fmi2FreeFMUstate(c, &mut again);
            }
            assert_eq!(fmi2FreeFMUstate(c, &mut state), fmi2Status::fmi2OK);
        } else {
            assert!(state.is_null(), "a refused blob gave a state");
            let logged = log.entries().iter().any(|e| e.status == fmi2Status::fmi2Error && e.message.contains("refused"));
            assert!(logged, "refused without a reason: {:?}", log.entries());
        }
        check_log(&log);
        fmi2FreeInstance(c);
    }
}

/// Layout: flags byte (bit 0 the real GUID, bit 1 NULL name, bit 2 NULL resource
/// location, bit 3 initialize, bit 4 logging on), then name, GUID, resource location as
/// length-prefixed fields, then 12-byte (u32 vr, f64 value) pairs, set in groups of up to 3.
pub fn instantiate_and_set(data: &[u8]) {
    let mut data = data;
    let Some((&flags, rest)) = data.split_first() else { return };
    data = rest;
    let name = c_bytes(field(&mut data));
    let guid = if flags & 1 != 0 { c_bytes(GUID.as_bytes()) } else { c_bytes(field(&mut data)) };
    let resource = c_bytes(field(&mut data));
    let log = Log::default();
    let functions = log.callbacks();
    let ptr = |bytes: &Vec<u8>, null_it: bool| if null_it { null() } else { bytes.as_ptr().cast() };
    let c = unsafe {
        fmi2Instantiate(
            ptr(&name, flags & 2 != 0),
            fmi2Type::fmi2CoSimulation,
            guid.as_ptr().cast(),
            ptr(&resource, flags & 4 != 0),
            &functions,
            0,
            (flags & 16 != 0) as fmi2Boolean,
        )
    };
    let name_ok = flags & 2 == 0 && name.len() > 1;
    // Either model's GUID instantiates (ReflexAnkle.fmu is the same library).
    let guid_ok = [GUID, reflex_stance::fmi2::ANKLE_GUID].iter().any(|g| guid[..guid.len() - 1] == *g.as_bytes());
    if !(name_ok && guid_ok) {
        assert!(c.is_null(), "instantiated with name {name:?}, GUID {guid:?}");
    }
    if c.is_null() {
        let logged = log.entries().iter().any(|e| e.status == fmi2Status::fmi2Error && e.message.starts_with("fmi2Instantiate: "));
        assert!(logged, "NULL without a reason: {:?}", log.entries());
        check_log(&log);
        return;
    }
    let pairs: Vec<(u32, f64)> = data
        .chunks_exact(12)
        .map(|chunk| (u32::from_le_bytes(chunk[..4].try_into().unwrap()) % 64, f64::from_le_bytes(chunk[4..].try_into().unwrap())))
        .collect();
    let half = pairs.len() / 2;
    unsafe {
        let set_and_read = |pairs: &[(u32, f64)]| {
            for group in pairs.chunks(3) {
                let (vrs, values): (Vec<u32>, Vec<f64>) = group.iter().copied().unzip();
                let status = fmi2SetReal(c, vrs.as_ptr(), vrs.len(), values.as_ptr());
                if status == fmi2Status::fmi2OK {
                    assert!(values.iter().all(|v| v.is_finite()), "a non-finite value was accepted: {values:?}");
                }
                if !READ_CALCULATED_PARAMETERS && vrs.iter().any(|&vr| is_calculated(vr)) {
                    continue; // the known issue above
                }
                let mut back = vec![f64::NAN; vrs.len()];
                let status = fmi2GetReal(c, vrs.as_ptr(), vrs.len(), back.as_mut_ptr());
                if status <= fmi2Status::fmi2Warning {
                    let unavailable = |(&vr, v): (&u32, &f64)| v.is_nan() && is_calculated(vr);
                    assert!(vrs.iter().zip(&back).all(|pair| pair.1.is_finite() || unavailable(pair)), "fmi2GetReal gave {back:?}");
                }
            }
        };
        set_and_read(&pairs[..half]);
        if flags & 8 != 0 {
            fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0);
            fmi2EnterInitializationMode(c);
            read_all(c);
            if fmi2ExitInitializationMode(c) == fmi2Status::fmi2OK {
                set_and_read(&pairs[half..]);
                let status = fmi2DoStep(c, 0.0, 1e-2, fmi2False);
                if status == fmi2Status::fmi2Discard {
                    let mut time = f64::NAN;
                    assert_eq!(fmi2GetRealStatus(c, fmi2StatusKind::fmi2LastSuccessfulTime, &mut time), fmi2Status::fmi2OK);
                    assert!((0.0..=1e-2).contains(&time), "last successful time {time} outside the step");
                }
                read_all(c);
            }
        }
        check_log(&log);
        fmi2FreeInstance(c);
    }
}

/// The characters XML 1.0 allows in a document (the production `Char`).
fn is_xml_char(c: char) -> bool {
    matches!(c, '\u{9}' | '\u{A}' | '\u{D}' | '\u{20}'..='\u{D7FF}' | '\u{E000}'..='\u{FFFD}' | '\u{10000}'..='\u{10FFFF}')
}

/// Reads escaped attribute text back as an XML processor would: character and entity
/// references resolved, literal tab, newline and carriage return normalized to spaces
/// (XML 1.0, section 3.3.3).
fn read_attribute(text: &str) -> Result<String, String> {
    let mut out = String::new();
    let mut rest = text;
    while let Some(c) = rest.chars().next() {
        if c == '&' {
            let end = rest.find(';').ok_or_else(|| format!("unterminated reference in {text:?}"))?;
            let entity = &rest[1..end];
            let resolved = match entity {
                "amp" => '&',
                "lt" => '<',
                "gt" => '>',
                "quot" => '"',
                "apos" => '\'',
                _ => {
                    let code = if let Some(hex) = entity.strip_prefix("#x") {
                        u32::from_str_radix(hex, 16)
                    } else if let Some(dec) = entity.strip_prefix('#') {
                        dec.parse()
                    } else {
                        return Err(format!("unknown entity &{entity}; in {text:?}"));
                    };
                    let c = code.ok().and_then(char::from_u32).filter(|&c| is_xml_char(c));
                    c.ok_or_else(|| format!("bad character reference &{entity}; in {text:?}"))?
                }
            };
            out.push(resolved);
            rest = &rest[end + 1..];
        } else {
            if matches!(c, '<' | '"') {
                return Err(format!("raw {c:?} in attribute text {text:?}"));
            }
            if !is_xml_char(c) {
                return Err(format!("character U+{:04X} is not allowed in XML 1.0: {text:?}", c as u32));
            }
            out.push(if matches!(c, '\t' | '\n' | '\r') { ' ' } else { c });
            rest = &rest[c.len_utf8()..];
        }
    }
    Ok(out)
}

/// Arbitrary text (bytes as lossy UTF-8) through `model_description::xml_escape`: the
/// result must be well-formed attribute text that reads back as the input, characters
/// XML cannot carry replaced by U+FFFD.
pub fn xml_escape(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let escaped = reflex_sim::model_description::xml_escape(&text);
    let read = read_attribute(&escaped).unwrap_or_else(|e| panic!("xml_escape({text:?}) = {escaped:?}: {e}"));
    let expected: String = text.chars().map(|c| if is_xml_char(c) { c } else { '\u{FFFD}' }).collect();
    assert_eq!(read, expected, "xml_escape({text:?}) = {escaped:?} does not read back");
    // In element content as well (a '>' is allowed there but the escape removes it).
    assert!(!escaped.contains('>') && !escaped.contains('\''), "{escaped:?}");
}

/// The generated modelDescription.xml: well-formed in the sense [`read_attribute`]
/// checks for every attribute value, and every character allowed.
pub fn model_description_attributes_are_well_formed() {
    let xml = reflex_sim::model_description::generate();
    assert!(xml.chars().all(is_xml_char));
    for (i, chunk) in xml.split('"').enumerate() {
        if i % 2 == 1 {
            read_attribute(chunk).unwrap_or_else(|e| panic!("attribute value {chunk:?}: {e}"));
        }
    }
}

/// Wraps `payload` in a valid frame tagged with the FMI 3 instantiation token.
pub fn framed3(payload: &[u8]) -> Vec<u8> {
    use reflex_stance::fmi3::TOKEN;
    let mut blob = reflex_stance::engine::state::MAGIC.to_vec();
    blob.extend_from_slice(&reflex_stance::engine::state::FORMAT_VERSION.to_le_bytes());
    blob.extend_from_slice(&(TOKEN.len() as u32).to_le_bytes());
    blob.extend_from_slice(TOKEN.as_bytes());
    blob.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    blob.extend_from_slice(payload);
    let crc = reflex_stance::engine::state::crc32(&blob);
    blob.extend_from_slice(&crc.to_le_bytes());
    blob
}

#[derive(Default)]
pub struct Log3(std::sync::Mutex<Vec<(i32, String)>>);

unsafe extern "C" fn record3(env: *mut std::os::raw::c_void, status: i32, _category: *const std::os::raw::c_char, message: *const std::os::raw::c_char) {
    let log = &*(env as *const Log3);
    log.0.lock().unwrap().push((status, std::ffi::CStr::from_ptr(message).to_string_lossy().into_owned()));
}

/// An FMI 3 instance logging into `log`.
pub fn instance3(log: &Log3, name: &str) -> reflex_stance::fmi3::ffi::fmi3Instance {
    let name = c_bytes(name.as_bytes());
    let token = c_bytes(reflex_stance::fmi3::TOKEN.as_bytes());
    let env = log as *const Log3 as *mut std::os::raw::c_void;
    let c = unsafe {
        reflex_stance::fmi3::fmi3InstantiateCoSimulation(name.as_ptr().cast(), token.as_ptr().cast(), null(), false, true, false, true, null(), 0, env, Some(record3), None)
    };
    assert!(!c.is_null());
    c
}

/// First byte even: the rest is a payload put into a valid FMI 3 frame. Odd: as it is.
pub fn deserialize_state3(data: &[u8]) {
    use reflex_stance::fmi3::ffi::*;
    use reflex_stance::fmi3::*;
    let Some((&mode, rest)) = data.split_first() else { return };
    let blob = if mode % 2 == 0 { framed3(rest) } else { rest.to_vec() };
    let decoded = reflex_stance::engine::state::decode_for::<reflex_stance::fmi3::instance::Data>(&blob, TOKEN);
    let log = Log3::default();
    let c = instance3(&log, "fuzz3");
    unsafe {
        let mut state: fmi3FMUState = null_mut();
        let status = fmi3DeserializeFMUState(c, if blob.is_empty() { null() } else { blob.as_ptr() }, blob.len(), &mut state);
        let consistent = decoded.as_ref().map(|d| d.check_consistent().is_ok()).unwrap_or(false);
        assert_eq!(status == fmi3Status::fmi3OK, consistent, "fmi3DeserializeFMUState and decode disagree: {status:?}");
        if status == fmi3Status::fmi3OK {
            assert!(!state.is_null());
            assert_eq!(fmi3SetFMUState(c, state), fmi3Status::fmi3OK);
            let read = |c| {
                for variable in VARIABLES {
                    let vr = variable.value_reference();
                    let mut value = f64::NAN;
                    let status = fmi3GetFloat64(c, &vr, 1, &mut value, 1);
                    let unavailable = value.is_nan() && is_calculated(vr);
                    if status <= fmi3Status::fmi3Warning && !unavailable {
                        assert!(value.is_finite(), "fmi3GetFloat64({}) gave {value} with {status:?}", variable.name);
                    }
                }
            };
            read(c);
            let time = (*(c as *const reflex_stance::fmi3::instance::Instance)).engine.data.time;
            let (mut e, mut t, mut r, mut last) = (false, false, false, f64::NAN);
            if fmi3DoStep(c, time, 1e-3, false, &mut e, &mut t, &mut r, &mut last) == fmi3Status::fmi3OK {
                assert!(last.is_finite() && !e, "fmi3DoStep: lastSuccessfulTime {last}, eventHandlingNeeded {e}");
            }
            read(c);
            // Whatever the state now, its serialized form is accepted again.
            let mut again: fmi3FMUState = null_mut();
            if fmi3GetFMUState(c, &mut again) == fmi3Status::fmi3OK {
                let mut size = 0usize;
                if fmi3SerializedFMUStateSize(c, again, &mut size) == fmi3Status::fmi3OK {
                    let mut bytes = vec![0u8; size];
                    assert_eq!(fmi3SerializeFMUState(c, again, bytes.as_mut_ptr(), size), fmi3Status::fmi3OK);
                    let mut back: fmi3FMUState = null_mut();
                    assert_eq!(fmi3DeserializeFMUState(c, bytes.as_ptr(), size, &mut back), fmi3Status::fmi3OK, "a state this FMU serialized is refused");
                    fmi3FreeFMUState(c, &mut back);
                }
                fmi3FreeFMUState(c, &mut again);
            }
            assert_eq!(fmi3FreeFMUState(c, &mut state), fmi3Status::fmi3OK);
        } else {
            assert!(state.is_null(), "a refused blob gave a state");
            let entries = log.0.lock().unwrap().clone();
            assert!(entries.iter().any(|(s, m)| *s == 3 && m.contains("refused")), "refused without a reason: {entries:?}");
        }
        for (status, message) in log.0.lock().unwrap().iter() {
            let panicked = message.split_once(": ").is_some_and(|(_, rest)| rest.starts_with("internal error (a panic, caught)"));
            assert!(!panicked, "the FMU panicked: {status} {message}");
        }
        fmi3FreeInstance(c);
    }
}
