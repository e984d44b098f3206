//! The FMU-state functions of both standards (Get, Set, Free, SerializedSize, Serialize,
//! Deserialize), generic over the standard: what an FMU state keeps is the standard's
//! ([`Standard::Saved`]), the frame and its serialized form [`super::state`]'s.
//!
//! Every state pointer the importer hands back is looked up in the [`super::registry`] of
//! live states before it is dereferenced, and must be a state of the same standard and
//! model as the instance it is given to.

use super::args::{out, slice, slice_mut};
use super::error::{FmiError, Status};
use super::guard::Standard;
use super::model::Hosted;
use super::registry;
use super::state::{decode_for, BlobError, FmuState};
use reflex_sim::ankle::AnkleSimulation;
use reflex_sim::simulation::Simulation;
use std::os::raw::c_void;

/// The snapshot behind an FMU state of standard `Std` and model `S`.
pub type Snapshot<Std, S> = FmuState<<Std as Standard>::Saved<S>>;

const NOT_OURS: &str = "was not made by this FMU or was already freed";
const OTHER_MODELS_STATE: &str = "is an FMU state of the other model this library hosts (ReflexStance and ReflexAnkle): a state restores only into an instance of its own model";
const OTHER_STANDARDS_STATE: &str = "is an FMU state of this library's other FMI interface: FMI 2.0 and FMI 3.0 states are not interchangeable";

/// Why `state` is no live state of model `S` under `Std`, or `Ok` where it is one.
fn check_live<Std: Standard, S: Hosted>(state: *mut c_void) -> Result<(), FmiError> {
    match registry::tag_of(state as usize) {
        Some(tag) if tag == Std::identity::<S>().state_tag => Ok(()),
        Some(tag) if [Std::identity::<Simulation>().state_tag, Std::identity::<AnkleSimulation>().state_tag].contains(&tag) => {
            Err(FmiError::ForeignState(OTHER_MODELS_STATE))
        }
        Some(_) => Err(FmiError::ForeignState(OTHER_STANDARDS_STATE)),
        None => Err(FmiError::ForeignState(NOT_OURS)),
    }
}

/// The FMU state behind `state`, a live state of model `S` under `Std`.
///
/// # Safety
/// None beyond the registry's: a pointer that is not such a live state is refused without
/// being read.
pub unsafe fn state_ref<'a, Std: Standard, S: Hosted>(state: *mut c_void) -> Result<&'a mut Snapshot<Std, S>, FmiError> {
    if state.is_null() {
        return Err(FmiError::NullArgument { argument: Std::STATE_ARGUMENT });
    }
    check_live::<Std, S>(state)?;
    let snapshot = &mut *(state as *mut Snapshot<Std, S>);
    debug_assert!(snapshot.is_live(Std::identity::<S>().state_tag), "a registered state carries its tag");
    Ok(snapshot)
}

/// Where a new state is to be stored: `argument` must point to the importer's variable, not
/// be a state itself (writing the new pointer there would overwrite that state's first word).
///
/// # Safety
/// `argument` is NULL, a live state of this FMU, or points to a writable pointer.
unsafe fn slot<'a, Std: Standard>(argument: *mut *mut c_void) -> Result<&'a mut *mut c_void, FmiError> {
    if registry::tag_of(argument as usize).is_some() {
        return Err(FmiError::SlotIsState { argument: Std::STATE_ARGUMENT });
    }
    out(argument, Std::STATE_ARGUMENT)
}

/// Stores a state in `*slot`: a new allocation, or the one already there (the standards let
/// the importer pass a previous state to be overwritten).
///
/// # Safety
/// `*slot` is NULL or, if not a live state of model `S` under `Std`, refused unread.
unsafe fn store_state<Std: Standard, S: Hosted>(slot: &mut *mut c_void, saved: Std::Saved<S>) -> Result<Status, FmiError> {
    let identity = Std::identity::<S>();
    let snapshot = FmuState::new(saved, identity.id, identity.state_tag);
    if slot.is_null() {
        let state = Box::into_raw(Box::new(snapshot)) as *mut c_void;
        registry::register(state as usize, identity.state_tag);
        *slot = state;
    } else {
        *state_ref::<Std, S>(*slot)? = snapshot;
    }
    Ok(Status::Ok)
}

/// Frees a registered state.
///
/// # Safety
/// `state` is a live state of model `S` under `Std`, checked by [`check_live`].
unsafe fn free_registered<Std: Standard, S: Hosted>(state: *mut c_void) {
    registry::unregister(state as usize);
    drop(Box::from_raw(state as *mut Snapshot<Std, S>));
}

/// GetFMUstate: the instance's state into `*argument`.
///
/// # Safety
/// `argument` is NULL, a live state, or points to a writable pointer.
pub unsafe fn get_state<Std: Standard, S: Hosted>(instance: &Std::Instance<S>, argument: *mut *mut c_void) -> Result<Status, FmiError> {
    let slot = slot::<Std>(argument)?;
    store_state::<Std, S>(slot, Std::save(instance))
}

/// SetFMUstate: the instance back to `state`.
///
/// # Safety
/// None beyond the registry's (see [`state_ref`]).
pub unsafe fn set_state<Std: Standard, S: Hosted>(instance: &mut Std::Instance<S>, state: *mut c_void) -> Result<Status, FmiError> {
    let state = state_ref::<Std, S>(state)?;
    Std::restore(instance, &state.data)
}

/// FreeFMUstate: frees `*argument` (NULL is fine) and sets it to NULL. Where `argument` is
/// a live state itself (fmusim 0.0.39 passes the state, not a pointer to
/// it), the state is freed with a warning that names the mistake (`function` is the
/// exported function's name).
///
/// # Safety
/// `argument` is NULL, a live state, or points to a readable and writable pointer.
pub unsafe fn free_state<Std: Standard, S: Hosted>(instance: &Std::Instance<S>, function: &str, argument: *mut *mut c_void) -> Result<Status, FmiError> {
    let argument_itself = argument as *mut c_void;
    if !argument_itself.is_null() && registry::tag_of(argument_itself as usize).is_some() {
        check_live::<Std, S>(argument_itself)?;
        free_registered::<Std, S>(argument_itself);
        // Sent whatever the logging settings: the importer could not otherwise tell why a
        // free returned a warning.
        Std::engine(instance).logger.log_always(
            Status::Warning,
            &format!(
                "{function}: argument {0} is the FMU state itself, not a pointer to it (fmusim 0.0.39 passes it so); the state is freed, but the importer's pointer to it cannot be set to NULL and must not be used again",
                Std::STATE_ARGUMENT
            ),
        );
        return Ok(Status::Warning);
    }
    let slot = out(argument, Std::STATE_ARGUMENT)?;
    if !slot.is_null() {
        state_ref::<Std, S>(*slot)?;
        free_registered::<Std, S>(*slot);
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

/// DeSerializeFMUstate: a refused blob leaves `*argument` as it was (a blob of the other
/// model or standard names another GUID or token, and is refused as a foreign one).
///
/// # Safety
/// `bytes` points to `size` bytes; `argument` as for [`get_state`].
pub unsafe fn deserialize<Std: Standard, S: Hosted>(bytes: *const u8, size: usize, argument: *mut *mut c_void) -> Result<Status, FmiError> {
    let slot = slot::<Std>(argument)?;
    let bytes = slice(bytes, size, "serializedState[]")?;
    let saved = decode_for::<Std::Saved<S>>(bytes, Std::identity::<S>().id).map_err(FmiError::BadSerializedState)?;
    Std::check_saved::<S>(&saved).map_err(|reason| FmiError::BadSerializedState(BlobError::Payload(reason)))?;
    store_state::<Std, S>(slot, saved)
}
