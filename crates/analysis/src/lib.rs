//! The paper's analysis beyond what the FMU reports: periodic orbits (ankle clonus) by
//! orthogonal collocation with their Floquet multipliers and continuation ([`cycles`]), the
//! paper's figures ([`figures`]) and their charts ([`chart`]: data always, SVG with the feature `charts`).
//!
//! The linear analysis (characteristic roots, fold and Hopf curves) is `reflex-stability`,
//! re-exported here whole, so that `reflex_analysis::roots`, `reflex_analysis::hopf`, ...
//! name the same items.

pub use reflex_stability::*;

pub mod chart;
pub mod cycles;
pub mod figures;
