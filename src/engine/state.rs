//! FMU states: the snapshots behind GetFMUstate / GetFMUState and their serialized form.
//!
//! A snapshot is a clone of the instance's data ([`super::instance::InstanceData`], and in
//! FMI 3 the FMI 3 state beside it): lifecycle phase,
//! experiment settings, parameters, inputs and the whole [`reflex_sim::simulation::Simulation`]
//! (solver state with its delay history), plus time, status flags and the cached stability
//! report. The instance name, the importer's logger and the debug-logging settings belong
//! to the instance, not to its state, and are not part of it.
//!
//! # Serialized format (version 1)
//!
//! Pointer-free and little-endian, so a state saved in one process restores in another:
//!
//! | bytes | content |
//! |---|---|
//! | 4 | magic `b"RSTS"` |
//! | 4 | format version, `u32` |
//! | 4 + n | length `u32` and text (UTF-8) of the GUID (FMI 2) or instantiation token (FMI 3): a state only restores into the same FMU |
//! | 8 | payload length, `u64` |
//! | payload | the instance data encoded with `postcard` (serde; every `f64` as its 8 IEEE bytes, so a restored run continues bit-identically) |
//! | 4 | CRC-32 (IEEE 802.3) of everything before it |
//!
//! Truncated, bit-flipped, foreign-magic, foreign-version and foreign-GUID blobs are
//! refused with a [`BlobError`] naming the reason.
//!
//! This module knows the frame, not the instance: [`FmuState`], [`encode_for`] and
//! [`decode_for`] take any serde type and the model's identity.

use super::text::printable;
use serde::de::DeserializeOwned;
use serde::Serialize;

/// First four bytes of every serialized state.
pub const MAGIC: [u8; 4] = *b"RSTS";
/// The format written and the only one read. 2: the solver's method state (DOPRI5 /
/// ROS34PW2), the quartic dense-output term of each history point and the inputs as
/// Taylor polynomials. 3: the solver's per-state error weights.
pub const FORMAT_VERSION: u32 = 3;

/// What an FMU state handed to the importer points to: a snapshot `data` of an instance.
/// `repr(C)`: the tag ([`super::model::Identity::state_tag`]) comes first.
#[repr(C)]
pub struct FmuState<D> {
    tag: u64,
    /// The tag it is live with, and the GUID its serialized form carries: its model's.
    live_tag: u64,
    guid: &'static str,
    pub data: D,
    /// The serialized form, computed once when its size is asked and reused to serialize.
    serialized: std::cell::OnceCell<Vec<u8>>,
}

impl<D: Serialize> FmuState<D> {
    pub fn new(data: D, guid: &'static str, live_tag: u64) -> FmuState<D> {
        FmuState { tag: live_tag, live_tag, guid, data, serialized: std::cell::OnceCell::new() }
    }

    /// Whether this is a live state of the model whose states carry `live_tag`.
    pub fn is_live(&self, live_tag: u64) -> bool {
        self.tag == live_tag && self.live_tag == live_tag
    }

    /// The serialized bytes (cached).
    pub fn serialized(&self) -> Result<&[u8], BlobError> {
        if let Some(bytes) = self.serialized.get() {
            return Ok(bytes);
        }
        let bytes = encode_for(&self.data, self.guid)?;
        Ok(self.serialized.get_or_init(|| bytes))
    }
}

impl<D> Drop for FmuState<D> {
    fn drop(&mut self) {
        // A freed state must not look live if the importer passes its pointer again.
        self.tag = 0;
    }
}

/// Why a serialized state was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BlobError {
    #[error("{len} bytes are too few for a ReflexStance FMU state (truncated?)")]
    Truncated { len: usize },
    #[error("it does not start with the magic bytes \"RSTS\": not a ReflexStance FMU state")]
    BadMagic,
    #[error("it has format version {found}, this FMU reads version {FORMAT_VERSION} only")]
    UnsupportedVersion { found: u32 },
    #[error("its length fields say {declared} bytes but {actual} were given (truncated or padded?)")]
    LengthMismatch { declared: u128, actual: usize },
    #[error("checksum mismatch (stored {stored:#010x}, computed {computed:#010x}): the bytes were changed")]
    ChecksumMismatch { stored: u32, computed: u32 },
    #[error("it was saved by a different FMU (GUID '{}', this FMU is {expected})", printable(.found))]
    ForeignGuid { found: String, expected: &'static str },
    #[error("its payload does not decode: {0}")]
    Payload(String),
    #[error("the state could not be encoded: {0}")]
    Encode(String),
}

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320) of `bytes`, by crc32fast.
pub fn crc32(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

/// Serializes a snapshot of the model with GUID or instantiation token `guid`, in the
/// current format version.
pub fn encode_for<D: Serialize>(data: &D, guid: &str) -> Result<Vec<u8>, BlobError> {
    let payload = postcard::to_allocvec(data).map_err(|e| BlobError::Encode(e.to_string()))?;
    let guid = guid.as_bytes();
    let mut out = Vec::with_capacity(4 + 4 + 4 + guid.len() + 8 + payload.len() + 4);
    out.extend_from_slice(&MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(guid.len() as u32).to_le_bytes());
    out.extend_from_slice(guid);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&payload);
    let crc = crc32(&out);
    out.extend_from_slice(&crc.to_le_bytes());
    Ok(out)
}

/// Reads a blob of the model with GUID or token `expected` written by [`encode_for`],
/// checking every field before trusting it.
pub fn decode_for<D: DeserializeOwned>(bytes: &[u8], expected: &'static str) -> Result<D, BlobError> {
    let truncated = || BlobError::Truncated { len: bytes.len() };
    let take = |at: usize, n: usize| at.checked_add(n).and_then(|end| bytes.get(at..end)).ok_or_else(truncated);
    let u32_at = |at: usize| take(at, 4).map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")));

    if bytes.len() < MAGIC.len() {
        return Err(truncated());
    }
    if bytes[..4] != MAGIC {
        return Err(BlobError::BadMagic);
    }
    let version = u32_at(4)?;
    if version != FORMAT_VERSION {
        return Err(BlobError::UnsupportedVersion { found: version });
    }
    let guid_len = u32_at(8)? as usize;
    let payload_len_at = 12usize.checked_add(guid_len).ok_or_else(truncated)?;
    let payload_len = u64::from_le_bytes(take(payload_len_at, 8)?.try_into().expect("8 bytes"));
    let declared = payload_len_at as u128 + 8 + payload_len as u128 + 4;
    if declared != bytes.len() as u128 {
        return Err(BlobError::LengthMismatch { declared, actual: bytes.len() });
    }
    let body = &bytes[..bytes.len() - 4];
    let stored = u32::from_le_bytes(bytes[bytes.len() - 4..].try_into().expect("4 bytes"));
    let computed = crc32(body);
    if stored != computed {
        return Err(BlobError::ChecksumMismatch { stored, computed });
    }
    let guid = &bytes[12..payload_len_at];
    if guid != expected.as_bytes() {
        return Err(BlobError::ForeignGuid { found: String::from_utf8_lossy(guid).into_owned(), expected });
    }
    let payload = &body[payload_len_at + 8..];
    let (data, rest) = postcard::take_from_bytes::<D>(payload).map_err(|e| BlobError::Payload(e.to_string()))?;
    if !rest.is_empty() {
        return Err(BlobError::Payload(format!("{} bytes left over after the state", rest.len())));
    }
    Ok(data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_of_the_standard_check_string() {
        // The check value of CRC-32/ISO-HDLC for "123456789" (Rothwell's catalogue).
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }
}
