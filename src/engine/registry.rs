//! The live FMU states, so that a pointer the importer hands back is looked up before it
//! is dereferenced: one this FMU never handed out (a wild pointer, a state already freed)
//! or one of the other model or standard is refused with the reason, instead of being read
//! as a state. Importers do get this wrong: fmusim 0.0.39 passes the state itself to
//! fmi2FreeFMUstate / fmi3FreeFMUState, which take a pointer to it (and the Reference FMUs'
//! BouncingBall crashes on that).
//!
//! A state belongs to the FMU, not to the instance that made it (any instance of the same
//! model and standard may restore or free it, as the call-matrix tests read the
//! standards), so the registry is one for the process: keyed by the state's address, the
//! value its tag ([`super::model::Identity::state_tag`]: its standard and model). Behind a
//! lock that only the FMU-state functions take, never a step, get or set call.

use std::collections::BTreeMap;
use std::sync::{Mutex, MutexGuard};

static LIVE: Mutex<BTreeMap<usize, u64>> = Mutex::new(BTreeMap::new());

/// A poisoned lock only means a thread panicked while holding it (the guard caught it);
/// the map was left whole, since no operation on it panics halfway.
fn live() -> MutexGuard<'static, BTreeMap<usize, u64>> {
    LIVE.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// Records `state` as live, with its tag.
pub fn register(state: usize, tag: u64) {
    live().insert(state, tag);
}

/// Forgets `state` (it is being freed).
pub fn unregister(state: usize) {
    let mut live = live();
    live.remove(&state);
    if live.is_empty() {
        // An emptied map keeps its root node; a new one holds no allocation, so that an
        // importer that unloads the library after freeing every state leaks nothing
        // (tests/leaks/run.sh: dlclose under valgrind).
        *live = BTreeMap::new();
    }
}

/// The tag of `state` if it is a live state.
pub fn tag_of(state: usize) -> Option<u64> {
    live().get(&state).copied()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_is_found_until_it_is_freed() {
        // Addresses no allocation has (odd), so that other tests' states cannot collide.
        let (a, b) = (usize::MAX - 1, usize::MAX - 3);
        register(a, 7);
        register(b, 8);
        assert_eq!((tag_of(a), tag_of(b)), (Some(7), Some(8)));
        unregister(a);
        assert_eq!((tag_of(a), tag_of(b)), (None, Some(8)));
        unregister(b);
        assert_eq!(tag_of(b), None);
    }
}
