//! The serialized FMU state, checked from outside: its layout (magic, format version,
//! GUID, length, CRC-32, read here by hand and the checksum recomputed with a bitwise
//! CRC-32 written here, not the crate's table-driven one), and that every truncation, every
//! single-bit flip (all bits of a small blob, a sample of a large one), a foreign format
//! version and a foreign GUID are refused by fmi2DeSerializeFMUstate with a logged reason,
//! leaving the target FMU state and the instance untouched.
//!
//! Restoring a state saved at t = 3 s in a *fresh process* (a second Python process that
//! loads the packed FMU) and continuing bit-identically is tested by
//! `tests/python/test_fmu_state.py::test_serialization_is_deterministic_and_pointer_free`.

mod robust_common;

use reflex_stance::fmi2::ffi::*;
use reflex_stance::fmi2::GUID;
use robust_common::*;
use std::ptr::null_mut;

/// CRC-32/ISO-HDLC bit by bit (reflected polynomial 0xEDB88320, init and xorout all ones).
fn crc32_bitwise(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

struct Layout {
    version: u32,
    guid: String,
    payload_len: usize,
}

/// Reads the header as the format documents it; panics where it does not hold.
fn layout(blob: &[u8]) -> Layout {
    assert_eq!(&blob[..4], b"RSTS", "magic");
    let version = u32::from_le_bytes(blob[4..8].try_into().unwrap());
    let guid_len = u32::from_le_bytes(blob[8..12].try_into().unwrap()) as usize;
    let guid = String::from_utf8(blob[12..12 + guid_len].to_vec()).unwrap();
    let at = 12 + guid_len;
    let payload_len = u64::from_le_bytes(blob[at..at + 8].try_into().unwrap()) as usize;
    assert_eq!(blob.len(), at + 8 + payload_len + 4, "length field");
    let stored = u32::from_le_bytes(blob[blob.len() - 4..].try_into().unwrap());
    assert_eq!(stored, crc32_bitwise(&blob[..blob.len() - 4]), "CRC-32 of everything before it");
    Layout { version, guid, payload_len }
}

/// Rewrites the trailing checksum so that only the intended change remains.
fn reseal(mut blob: Vec<u8>) -> Vec<u8> {
    let body = blob.len() - 4;
    let crc = crc32_bitwise(&blob[..body]);
    blob[body..].copy_from_slice(&crc.to_le_bytes());
    blob
}

/// A small blob (right after fmi2Instantiate, kp changed) and a large one (2 s into a run
/// after a push, tau = 0.2 s: solver state and a full delay history).
fn blobs() -> (Vec<u8>, Vec<u8>) {
    let small = {
        let fmu = Fmu::new("small");
        assert_eq!(fmu.set("kp", 321.0), fmi2Status::fmi2OK);
        fmu.snapshot_bytes()
    };
    let large = {
        let fmu = Fmu::new("large");
        assert_eq!(fmu.set("tau", 0.2), fmi2Status::fmi2OK);
        fmu.initialize();
        for n in 0..200 {
            let t = n as f64 * 0.01;
            assert_eq!(fmu.set("M_p", if n < 10 { 10.0 } else { 0.0 }), fmi2Status::fmi2OK);
            assert_eq!(fmu.step(t, 0.01), fmi2Status::fmi2OK, "{:?}", fmu.entries());
        }
        fmu.snapshot_bytes()
    };
    (small, large)
}

#[test]
fn the_format_has_magic_version_guid_length_and_checksum() {
    let (small, large) = blobs();
    for blob in [&small, &large] {
        let l = layout(blob);
        assert_eq!(l.version, 3, "format 3: format 2 (solver method state, quartic dense output, input polynomials) and the error weights");
        assert_eq!(l.guid, GUID);
        assert!(l.payload_len > 0);
    }
    assert!(large.len() > small.len());
    eprintln!("blob sizes: {} bytes (instantiated), {} bytes (t = 2 s, tau = 0.2 s)", small.len(), large.len());
}

/// An instance holding one good FMU state, against which bad blobs are thrown.
struct Target {
    fmu: Fmu,
    slot: fmi2FMUstate,
    slot_bytes: Vec<u8>,
    instance_bytes: Vec<u8>,
}

impl Target {
    fn new(good: &[u8]) -> Target {
        let fmu = Fmu::new("target");
        assert_eq!(fmu.set("kv", 12.5), fmi2Status::fmi2OK);
        let mut slot = null_mut();
        assert_eq!(fmu.deserialize(good, &mut slot), fmi2Status::fmi2OK);
        let slot_bytes = fmu.serialize(slot);
        let instance_bytes = fmu.snapshot_bytes();
        Target { fmu, slot, slot_bytes, instance_bytes }
    }

    /// The blob must be refused with a logged reason containing `reason`, and nothing
    /// may change: neither the FMU state it was to overwrite nor the instance.
    fn assert_refused(&self, blob: &[u8], reason: &str, what: &str) {
        self.fmu.clear_log();
        let mut slot = self.slot;
        let status = self.fmu.deserialize(blob, &mut slot);
        assert_eq!(status, fmi2Status::fmi2Error, "{what}: accepted");
        assert_eq!(slot, self.slot, "{what}: the state pointer was replaced");
        let entries = self.fmu.entries();
        let message = entries.iter().find(|e| e.message.contains("fmi2DeSerializeFMUstate: serialized FMU state refused: "));
        let message = message.unwrap_or_else(|| panic!("{what}: no reason logged: {entries:?}")).message.clone();
        assert!(message.contains(reason), "{what}: expected {reason:?} in {message:?}");
        assert_eq!(self.fmu.state_name(), "instantiated", "{what}");
    }

    fn assert_untouched(&self) {
        assert_eq!(self.fmu.serialize(self.slot), self.slot_bytes, "the target FMU state changed");
        assert_eq!(self.fmu.snapshot_bytes(), self.instance_bytes, "the instance changed");
    }
}

impl Drop for Target {
    fn drop(&mut self) {
        self.fmu.free_state(self.slot);
    }
}

#[test]
fn every_truncation_is_refused_and_changes_nothing() {
    let (small, large) = blobs();
    for good in [&small, &large] {
        let target = Target::new(good);
        for len in 0..good.len() {
            // Either too short for the header, or its length fields disagree.
            let reason = if len < 12 { "too few" } else { "" };
            target.assert_refused(&good[..len], reason, &format!("prefix of {len} of {} bytes", good.len()));
        }
        target.assert_refused(&[&good[..], &[0u8]].concat(), "length fields", "one byte appended");
        target.assert_untouched();
        eprintln!("{} truncations of a {}-byte blob refused", good.len(), good.len());
    }
}

#[test]
fn every_bit_flip_of_a_small_blob_and_a_sample_of_a_large_one_is_refused() {
    let (small, large) = blobs();
    // All bits of the small blob.
    let target = Target::new(&small);
    for bit in 0..small.len() * 8 {
        let mut flipped = small.clone();
        flipped[bit / 8] ^= 1 << (bit % 8);
        target.assert_refused(&flipped, "", &format!("bit {bit} of the small blob"));
    }
    target.assert_untouched();
    drop(target);
    // 4000 bits of the large blob, drawn by a fixed LCG (reproducible), plus every bit of
    // its header and checksum.
    let target = Target::new(&large);
    let header = 12 + GUID.len() + 8;
    let bits = large.len() * 8;
    let mut x: u64 = 0x2545_F491_4F6C_DD1D;
    let sample = (0..4000).map(|_| {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (x >> 11) as usize % bits
    });
    let mut count = 0;
    for bit in (0..header * 8).chain(bits - 32..bits).chain(sample) {
        let mut flipped = large.clone();
        flipped[bit / 8] ^= 1 << (bit % 8);
        target.assert_refused(&flipped, "", &format!("bit {bit} of the large blob"));
        count += 1;
    }
    target.assert_untouched();
    eprintln!("{} bit flips of the {}-byte blob and {count} of the {}-byte blob refused", small.len() * 8, small.len(), large.len());
}

#[test]
fn foreign_versions_and_guids_are_refused_even_with_a_valid_checksum() {
    let (small, _) = blobs();
    let target = Target::new(&small);
    let current = reflex_stance::engine::state::FORMAT_VERSION;
    assert_eq!(u32::from_le_bytes(small[4..8].try_into().unwrap()), current);
    for version in [0u32, current - 1, current + 1, 7, u32::MAX] {
        let mut blob = small.clone();
        blob[4..8].copy_from_slice(&version.to_le_bytes());
        target.assert_refused(&reseal(blob), &format!("format version {version}, this FMU reads version {current} only"), "version");
    }
    // Another GUID of the same length, and one of another length (fields adjusted).
    let mut same_length = small.clone();
    same_length[13] ^= 0x01;
    target.assert_refused(&reseal(same_length), "saved by a different FMU", "GUID of the same length");
    let other = "{00000000-1111-2222-3333-444444444444}-other";
    let guid_end = 12 + GUID.len();
    let mut blob = small[..8].to_vec();
    blob.extend_from_slice(&(other.len() as u32).to_le_bytes());
    blob.extend_from_slice(other.as_bytes());
    blob.extend_from_slice(&small[guid_end..]);
    target.assert_refused(&reseal(blob), &format!("saved by a different FMU (GUID '{other}'"), "GUID of another length");
    // Not a state at all, and a magic of another format.
    target.assert_refused(b"PK\x03\x04 definitely a zip file, not a state", "magic", "zip");
    let mut magic = small.clone();
    magic[..4].copy_from_slice(b"RSTT");
    target.assert_refused(&reseal(magic), "magic", "magic");
    target.assert_untouched();
}

#[test]
fn a_payload_that_decodes_to_an_inconsistent_state_is_refused() {
    // A valid frame (magic, version, GUID, length, checksum) around a payload that is not a
    // state: the checksum cannot catch it, the decoder must.
    let (small, _) = blobs();
    let target = Target::new(&small);
    let header = 12 + GUID.len();
    for payload in [vec![], vec![0xff; 3], vec![0u8; 64], small[header + 8..small.len() - 4 - 1].to_vec()] {
        let mut blob = small[..header].to_vec();
        blob.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        blob.extend_from_slice(&payload);
        blob.extend_from_slice(&[0; 4]);
        target.assert_refused(&reseal(blob), "payload", &format!("payload of {} bytes", payload.len()));
    }
    target.assert_untouched();
}

/// A state saved at a communication point inside a solver step (whose state the FMU reads
/// from the step's dense output only when asked) restores, through its serialized form,
/// into a fresh instance that reports every output identically before and along the
/// continued run: the blob holds the state itself, not where to read it.
#[test]
fn a_state_saved_between_solver_steps_restores_bit_identically_through_its_blob() {
    let outputs = ["theta", "omega", "a_ta", "a_sol", "l_ce_ta", "l_ce_sol", "F_ta", "F_sol", "M_mus"];
    let original = Fmu::new("between steps");
    original.initialize();
    let h = 1e-3;
    for n in 0..537 {
        assert_eq!(original.set("M_p", if (100..150).contains(&n) { 12.0 } else { 0.0 }), fmi2Status::fmi2OK);
        assert_eq!(original.step(n as f64 * h, h), fmi2Status::fmi2OK, "{:?}", original.entries());
    }
    // Nothing read since the last steps: the saved state is one the FMU had not read yet.
    let bytes = original.snapshot_bytes();
    let copy = Fmu::new("copy");
    copy.initialize();
    let mut slot: fmi2FMUstate = null_mut();
    assert_eq!(copy.deserialize(&bytes, &mut slot), fmi2Status::fmi2OK, "{:?}", copy.entries());
    assert_eq!(copy.set_state(slot), fmi2Status::fmi2OK);
    copy.free_state(slot);
    for n in 537..800 {
        for name in outputs {
            assert_eq!(original.get(name).to_bits(), copy.get(name).to_bits(), "{name} at step {n}");
        }
        for fmu in [&original, &copy] {
            assert_eq!(fmu.set("M_p", if (600..620).contains(&n) { -8.0 } else { 0.0 }), fmi2Status::fmi2OK);
            assert_eq!(fmu.step(n as f64 * h, h), fmi2Status::fmi2OK);
        }
    }
    assert!(original.get("theta").abs() > 1e-6, "the run moved");
    original.free();
    copy.free();
}
