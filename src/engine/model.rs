//! The models this library hosts and every mark by which it recognises its own objects.
//!
//! One binary is packed as ReflexStance.fmu and ReflexAnkle.fmu (the muscles and reflexes
//! alone, an actuator for another body model), each for FMI 2.0 and FMI 3.0. An
//! instantiation picks the model by the GUID (FMI 2) or instantiation token (FMI 3) it is
//! given; every instance and FMU state then carries, in its first word, the tag of its
//! standard and model, so that the exports run the body compiled for that model and refuse
//! a handle of another model or standard as a foreign pointer.

use reflex_sim::ankle::AnkleSimulation;
use reflex_sim::cosimulation::CoSimulation;
use reflex_sim::simulation::Simulation;

/// The GUID of the committed modelDescription.xml, read by build.rs: fmi2Instantiate
/// refuses any other, and a serialized FMU state carries it.
pub const GUID: &str = env!("REFLEXSTANCE_GUID");
/// The GUID of the committed modelDescription-ReflexAnkle.xml.
pub const ANKLE_GUID: &str = env!("REFLEXANKLE_GUID");
/// The instantiation token of the committed modelDescription-fmi3.xml, read by build.rs.
pub const TOKEN: &str = env!("REFLEXSTANCE_FMI3_TOKEN");
/// The instantiation token of the committed modelDescription-ReflexAnkle-fmi3.xml.
pub const ANKLE_TOKEN: &str = env!("REFLEXANKLE_FMI3_TOKEN");

/// How one standard's objects of one model are recognised.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Identity {
    /// The GUID (FMI 2) or instantiation token (FMI 3) of the model description: checked at
    /// instantiation and written into every serialized FMU state.
    pub id: &'static str,
    /// The first word of a live instance.
    pub instance_tag: u64,
    /// The first word of a live FMU state.
    pub state_tag: u64,
}

/// A model this library hosts, with its identity under each standard. Everything of the
/// FMI layers is generic over it; the model's own facts come from its
/// [`CoSimulation`] (simulation and variable table).
pub trait Hosted: CoSimulation {
    const FMI2: Identity;
    const FMI3: Identity;
}

impl Hosted for Simulation {
    const FMI2: Identity = Identity { id: GUID, instance_tag: 0x5253_5449_6e73_7421, state_tag: 0x5253_5453_6c69_7665 };
    const FMI3: Identity = Identity { id: TOKEN, instance_tag: 0x5253_4933_496e_7374, state_tag: 0x5253_4633_6c69_7665 };
}

impl Hosted for AnkleSimulation {
    const FMI2: Identity = Identity { id: ANKLE_GUID, instance_tag: 0x5241_4e4b_496e_7374, state_tag: 0x5241_4e4b_6c69_7665 };
    const FMI3: Identity = Identity { id: ANKLE_TOKEN, instance_tag: 0x5241_4933_496e_7374, state_tag: 0x5241_4633_6c69_7665 };
}

/// Every tag in use, so that a test can check they are distinct.
pub const ALL_TAGS: [u64; 8] = [
    Simulation::FMI2.instance_tag,
    Simulation::FMI2.state_tag,
    Simulation::FMI3.instance_tag,
    Simulation::FMI3.state_tag,
    AnkleSimulation::FMI2.instance_tag,
    AnkleSimulation::FMI2.state_tag,
    AnkleSimulation::FMI3.instance_tag,
    AnkleSimulation::FMI3.state_tag,
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_tag_is_distinct_and_nonzero() {
        for (i, a) in ALL_TAGS.iter().enumerate() {
            assert_ne!(*a, 0, "a freed object's first word is 0");
            assert!(ALL_TAGS[i + 1..].iter().all(|b| b != a), "tag {a:#x} is used twice");
        }
    }
}
