//! The FMU-state functions of both standards (Get, Set, Free, SerializedSize, Serialize,
//! Deserialize), generic over the standard: what an FMU state keeps is the standard's
//! ([`Standard::Saved`]), the frame and its serialized form [`super::state`]'s.

use super::error::{FmiError, Status};
use super::args::{slice, slice_mut};
use super::guard::Standard;
use super::model::Hosted;
use super::state::{decode_for, BlobError, FmuState};
use reflex_sim::ankle::AnkleSimulation;
use reflex_sim::simulation::Simulation;
use std::os::raw::c_void;

/// The snapshot behind an FMU state of standard `Std` and model `S`.
pub type Snapshot<Std, S> = FmuState<<Std as Standard>::Saved<S>>;

/// Why a live FMU state of one hosted model is refused by an instance of the other.
const OTHER_MODELS_STATE: &str = "is an FMU state of the other model this library hosts (ReflexStance and ReflexAnkle): a state restores only into an instance of its own model";
const NOT_OURS: &str = "was not made by this FMU or was already freed";

/// The FMU state behind a pointer this FMU handed out.
///
/// # Safety
/// `state` is NULL or a state this FMU handed out and has not freed.
pub unsafe fn state_ref<'a, Std: Standard, S: Hosted>(state: *mut c_void) -> Result<&'a mut Snapshot<Std, S>, FmiError> {
    if state.is_null() {
        return Err(FmiError::NullArgument { argument: Std::STATE_ARGUMENT });
    }
    // The tag is read before the state is taken as one of model S: a state of the other
    // model (another layout) is refused by it, and named.
    let tag = *(state as *const u64);
    let own = Std::identity::<S>().state_tag;
    if tag != own && (tag == Std::identity::<Simulation>().state_tag || tag == Std::identity::<AnkleSimulation>().state_tag) {
        return Err(FmiError::ForeignState(OTHER_MODELS_STATE));
    }
    if tag != own {
        return Err(FmiError::ForeignState(NOT_OURS));
    }
    let state = &mut *(state as *mut Snapshot<Std, S>);
    if !state.is_live(own) {
        return Err(FmiError::ForeignState(NOT_OURS));
    }
    Ok(state)
}

/// Stores a state in `*slot`: a new allocation, or the one already there (the standards let
/// the importer pass a previous state to be overwritten).
///
/// # Safety
/// `*slot` is NULL or a live state of this FMU.
unsafe fn store_state<Std: Standard, S: Hosted>(slot: &mut *mut c_void, state: Snapshot<Std, S>) -> Result<Status, FmiError> {
    if slot.is_null() {
        *slot = Box::into_raw(Box::new(state)) as *mut c_void;
    } else {
        *state_ref::<Std, S>(*slot)? = state;
    }
    Ok(Status::Ok)
}

fn snapshot<Std: Standard, S: Hosted>(saved: Std::Saved<S>) -> Snapshot<Std, S> {
    let identity = Std::identity::<S>();
    FmuState::new(saved, identity.id, identity.state_tag)
}

/// GetFMUstate: the instance's state into `*slot`.
///
/// # Safety
/// `*slot` is NULL or a live state of this FMU.
pub unsafe fn get_state<Std: Standard, S: Hosted>(instance: &Std::Instance<S>, slot: &mut *mut c_void) -> Result<Status, FmiError> {
    store_state::<Std, S>(slot, snapshot::<Std, S>(Std::save(instance)))
}

/// SetFMUstate: the instance back to `state`.
///
/// # Safety
/// As for [`state_ref`].
pub unsafe fn set_state<Std: Standard, S: Hosted>(instance: &mut Std::Instance<S>, state: *mut c_void) -> Result<Status, FmiError> {
    let state = state_ref::<Std, S>(state)?;
    Std::restore(instance, &state.data)
}

/// FreeFMUstate: frees `*slot` (NULL is fine) and sets it to NULL.
///
/// # Safety
/// `*slot` is NULL or a live state of this FMU.
pub unsafe fn free_state<Std: Standard, S: Hosted>(slot: &mut *mut c_void) -> Result<Status, FmiError> {
    if !slot.is_null() {
        state_ref::<Std, S>(*slot)?;
        drop(Box::from_raw(*slot as *mut Snapshot<Std, S>));
        *slot = std::ptr::null_mut();
    }
    Ok(Status::Ok)
}

/// SerializedFMUstateSize.
///
/// # Safety
/// As for [`state_ref`].
pub unsafe fn serialized_size<Std: Standard, S: Hosted>(state: *mut c_void, size: &mut usize) -> Result<Status, FmiError> {
    *size = state_ref::<Std, S>(state)?.serialized().map_err(FmiError::BadSerializedState)?.len();
    Ok(Status::Ok)
}

/// SerializeFMUstate: `buffer` must hold at least the size SerializedFMUstateSize gave.
///
/// # Safety
/// As for [`state_ref`]; `buffer` points to `size` writable bytes.
pub unsafe fn serialize<Std: Standard, S: Hosted>(state: *mut c_void, buffer: *mut u8, size: usize) -> Result<Status, FmiError> {
    let bytes = state_ref::<Std, S>(state)?.serialized().map_err(FmiError::BadSerializedState)?;
    if size < bytes.len() {
        return Err(FmiError::BufferTooSmall { given: size, needed: bytes.len(), size_function: Std::SERIALIZED_SIZE });
    }
    slice_mut(buffer, bytes.len(), "serializedState[]")?.copy_from_slice(bytes);
    Ok(Status::Ok)
}

/// DeSerializeFMUstate: a refused blob leaves `*slot` as it was (a blob of the other model
/// or standard names another GUID or token, and is refused as a foreign one).
///
/// # Safety
/// `bytes` points to `size` bytes; `*slot` is NULL or a live state of this FMU.
pub unsafe fn deserialize<Std: Standard, S: Hosted>(bytes: *const u8, size: usize, slot: &mut *mut c_void) -> Result<Status, FmiError> {
    let bytes = slice(bytes, size, "serializedState[]")?;
    let saved = decode_for::<Std::Saved<S>>(bytes, Std::identity::<S>().id).map_err(FmiError::BadSerializedState)?;
    Std::check_saved::<S>(&saved).map_err(|reason| FmiError::BadSerializedState(BlobError::Payload(reason)))?;
    store_state::<Std, S>(slot, snapshot::<Std, S>(saved))
}
