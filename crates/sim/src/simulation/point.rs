//! What the simulation knows at its communication point: where the state there is, and
//! whether the inputs or gains changed there and at the point before.

use reflex_model::N_STATES;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Where the state at the communication point `time` is. It replaces two flags and a state
/// valid only when one of them was clear (three fuzzing finds were bugs in combinations of
/// these and the change flags); each variant carries what its case has.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum CommunicationPoint {
    /// The state at `time` is stored. `in_last_step`: `time` lies inside the solver's last
    /// step (checked when a stepping call ends; false after a rollback and in a restored
    /// simulation), so a later communication point that the step also passed is on its
    /// dense output.
    Settled { state: [f64; N_STATES], in_last_step: bool },
    /// `time` was reached inside the solver's last step, whose dense output holds the
    /// state there: read when asked for, so that a communication step costs no
    /// interpolation of components nobody reads (a 1 ms master reading theta:
    /// BENCHMARKS.md, 'Cost per call'). The solver does not move back while this holds (a rollback settles
    /// the state first); when it steps on, the point is set anew. `time` is then in the
    /// last step, as for `Settled { in_last_step: true }`.
    OnDenseOutput,
}

impl CommunicationPoint {
    /// Whether `time` lies inside the solver's last step.
    #[inline]
    pub fn in_last_step(&self) -> bool {
        match self {
            CommunicationPoint::Settled { in_last_step, .. } => *in_last_step,
            CommunicationPoint::OnDenseOutput => true,
        }
    }
}

/// Stored as the state alone (the layout of the FMU state blob, format 3): snapshots are
/// settled before they are serialized (`Simulation::settle_state`), and a restored point
/// is not known to lie in the restored solver's last step (a restored solver may be
/// further ahead: a fuzzing find). An unsettled point, which no snapshot is, is stored as
/// NaN, which loading refuses, rather than as a state it does not have.
impl Serialize for CommunicationPoint {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        match self {
            CommunicationPoint::Settled { state, .. } => state.serialize(serializer),
            CommunicationPoint::OnDenseOutput => [f64::NAN; N_STATES].serialize(serializer),
        }
    }
}

impl<'de> Deserialize<'de> for CommunicationPoint {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let state = <[f64; N_STATES]>::deserialize(deserializer)?;
        Ok(CommunicationPoint::Settled { state, in_last_step: false })
    }
}

/// Whether an input or gain changed at the communication point and at the one before.
/// Both are stored (in this order, as two fields were before: the FMU state blob).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub(super) struct Changes {
    /// An input or gain changed at `time`: the solver was rolled back there.
    pub at_time: bool,
    /// The communication step that ended at `time` also started with a change.
    #[serde(default)]
    pub at_previous: bool,
}

impl Changes {
    /// Changed at the previous point and again at this one (a sampled signal, likely to
    /// change again): the next communication step lands exactly on its end instead of
    /// passing it and being rolled back.
    #[inline]
    pub fn lands_next(&self) -> bool {
        self.at_time && self.at_previous
    }

    /// A new communication point is reached, with no change there yet.
    #[inline]
    pub fn moved_on(&mut self) {
        self.at_previous = self.at_time;
        self.at_time = false;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_is_stored_as_its_state_and_loads_as_not_in_the_last_step() {
        let state = [0.01, -0.2, 0.03, 0.04, 1.05, 0.96];
        let point = CommunicationPoint::Settled { state, in_last_step: true };
        // The stored form is the array's (the FMU state blob's layout, format 3).
        assert_eq!(serde_json::to_string(&point).unwrap(), serde_json::to_string(&state).unwrap());
        let loaded: CommunicationPoint = serde_json::from_str(&serde_json::to_string(&point).unwrap()).unwrap();
        assert_eq!(loaded, CommunicationPoint::Settled { state, in_last_step: false });
        assert!(!loaded.in_last_step());
        // An unsettled point has no state to store: JSON writes NaN as null, which does not load.
        let stored = serde_json::to_string(&CommunicationPoint::OnDenseOutput).unwrap();
        assert!(serde_json::from_str::<CommunicationPoint>(&stored).is_err(), "{stored}");
        assert!(CommunicationPoint::OnDenseOutput.in_last_step());
    }

    #[test]
    fn a_step_lands_after_two_changes_in_a_row() {
        let mut changes = Changes { at_time: true, at_previous: false };
        assert!(!changes.lands_next());
        changes.moved_on();
        changes.at_time = true;
        assert!(changes.lands_next());
        changes.moved_on();
        assert_eq!(changes, Changes { at_time: false, at_previous: true });
        assert!(!changes.lands_next());
        assert_eq!(serde_json::to_string(&changes).unwrap(), r#"{"at_time":false,"at_previous":true}"#);
    }
}
