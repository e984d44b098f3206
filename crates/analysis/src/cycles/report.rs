//! What is reported about the stance model's limit cycles, as typed records: an orbit of a
//! branch, the criticality of its Hopf point, a point of the region-IV map. The command
//! line's `--json` of `cycle-branch` and `cycle-map` serialises these records, and its text
//! and charts are printed from them.

use super::continuation::{Branch, BranchEvent, BranchPoint, HopfStart};
use super::floquet::{Floquet, Multiplier};
use super::stance::{hopf_normal_form, rightmost_pair, summarise, CycleParameter, CycleSummary, MapPoint};
use super::CycleError;
use reflex_model::{Params, StanceModel};
use serde::ser::{SerializeMap, Serializer};
use serde::Serialize;

/// The trivial multiplier must be this close to 1 for the others to be trusted: beyond it
/// the mesh does not resolve the variational equation (the stance model's saturating
/// reflexes and switched-off muscles make it non-smooth; docs/cycles.md).
pub const MULTIPLIERS_TRUSTED: f64 = 1e-2;

/// Amplitude of theta beyond which an orbit is outside the tanh smoothing scale, [deg]: the
/// first such orbit of a branch gives its effective criticality.
pub const EFFECTIVE_AMPLITUDE_DEG: f64 = 1.0;

/// `Some(stable)` when the multipliers are trusted ([`MULTIPLIERS_TRUSTED`]), else `None`.
pub fn stability_verdict(floquet: &Floquet) -> Option<bool> {
    (floquet.trivial_distance <= MULTIPLIERS_TRUSTED).then(|| floquet.stable())
}

/// On which side of a Hopf point its orbits are born.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Criticality {
    /// Stable orbits on the side where the equilibrium is unstable.
    Supercritical,
    /// Unstable orbits on the side where the equilibrium is stable.
    Subcritical,
}

impl Criticality {
    pub fn name(self) -> &'static str {
        match self {
            Criticality::Supercritical => "supercritical",
            Criticality::Subcritical => "subcritical",
        }
    }
}

/// `c1` of the cubic normal form.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ComplexNumber {
    pub re: f64,
    pub im: f64,
}

/// The first Lyapunov coefficient at the Hopf point (the local answer of the normal form),
/// or why it was not computed.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct LyapunovVerdict {
    pub l1: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub c1: Option<ComplexNumber>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub verdict: Option<Criticality>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

/// Criticality of a Hopf point three ways (docs/cycles.md): `local` from the direction of
/// the first orbits of the branch (amplitudes within the tanh smoothing scale, what the
/// first Lyapunov coefficient describes), `effective` from the first orbit beyond
/// [`EFFECTIVE_AMPLITUDE_DEG`], and the normal form's `lyapunov`. The effective one is the
/// verdict.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HopfCriticality {
    pub local: Option<Criticality>,
    pub effective: Option<Criticality>,
    pub lyapunov: LyapunovVerdict,
}

/// One orbit of a branch, as reported.
#[derive(Clone, Debug, PartialEq)]
pub struct BranchOrbit {
    /// The continuation parameter (the key of `value` in JSON).
    pub parameter: CycleParameter,
    pub value: f64,
    pub summary: CycleSummary,
    pub dominant_multiplier: Option<Multiplier>,
    /// Largest nontrivial multiplier modulus (0 without multipliers).
    pub dominant_modulus: f64,
    pub trivial_distance: Option<f64>,
    pub unstable_multipliers: Option<usize>,
    pub stable: Option<bool>,
}

impl Serialize for BranchOrbit {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let s = &self.summary;
        let mut map = serializer.serialize_map(Some(10))?;
        map.serialize_entry(self.parameter.name(), &self.value)?;
        map.serialize_entry("period_s", &s.period)?;
        map.serialize_entry("frequency_hz", &s.frequency_hz)?;
        map.serialize_entry("theta_amplitude_deg", &s.theta_amplitude_deg)?;
        map.serialize_entry("peak_force_ta_n", &s.peak_force_ta)?;
        map.serialize_entry("peak_force_sol_n", &s.peak_force_sol)?;
        map.serialize_entry("dominant_multiplier", &self.dominant_multiplier)?;
        map.serialize_entry("trivial_distance", &self.trivial_distance)?;
        map.serialize_entry("unstable_multipliers", &self.unstable_multipliers)?;
        map.serialize_entry("stable", &self.stable)?;
        map.end()
    }
}

impl BranchOrbit {
    fn of(model: &StanceModel, parameter: CycleParameter, point: &BranchPoint) -> Self {
        let f = point.floquet.as_ref();
        BranchOrbit {
            parameter,
            value: point.param,
            summary: summarise(model, &point.orbit),
            dominant_multiplier: f.and_then(|f| f.multipliers.first().copied()),
            dominant_modulus: f.map_or(0.0, |f| f.dominant_modulus()),
            trivial_distance: f.map(|f| f.trivial_distance),
            unstable_multipliers: f.map(|f| f.unstable_count),
            stable: f.and_then(stability_verdict),
        }
    }
}

/// The Hopf point a branch starts from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HopfPointReport {
    pub value: f64,
    /// \[rad/s\]
    pub omega: f64,
    pub frequency_hz: f64,
}

/// Where the branch was asked to go and how far it went: a branch stops at its point
/// budget, when a step fails, or when it turns back, each short of `to`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct BranchTarget {
    /// The end asked for.
    pub to: f64,
    /// The parameter of the last orbit computed (`None`: no orbit).
    pub last: Option<f64>,
    /// Whether the branch went past `to` (it stops at the first orbit beyond it).
    pub reached: bool,
}

/// A continued branch of limit cycles, as reported.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct BranchReport {
    pub parameter: &'static str,
    pub hopf: HopfPointReport,
    pub criticality: HopfCriticality,
    pub events: Vec<BranchEvent>,
    pub stop_reason: String,
    pub target: BranchTarget,
    pub orbits: Vec<BranchOrbit>,
}

impl BranchReport {
    /// The report of `branch`, continued in `parameter` from `hopf` towards `to`.
    pub fn new(params: &Params, parameter: CycleParameter, hopf: &HopfStart, branch: &Branch, to: f64) -> Result<Self, CycleError> {
        let model = StanceModel::new(params.clone());
        let orbits: Vec<BranchOrbit> = branch.points.iter().map(|p| BranchOrbit::of(&model, parameter, p)).collect();
        // The side on which the equilibrium is unstable, from its rightmost pair just past
        // the Hopf point towards `to`.
        let hopf_unstable_side = {
            let probe = hopf.param + 1e-3 * hopf.param.abs().max(1e-3) * (to - hopf.param).signum();
            let re = rightmost_pair(&parameter.with(params, probe))?.map_or(0.0, |r| r.0);
            if re > 0.0 { (to - hopf.param).signum() } else { -(to - hopf.param).signum() }
        };
        let side_of = |orbit: &BranchOrbit| {
            let beyond = (orbit.value - hopf.param).signum() == hopf_unstable_side;
            match (beyond, orbit.stable) {
                (true, Some(true)) | (true, None) => Criticality::Supercritical,
                _ => Criticality::Subcritical,
            }
        };
        let lyapunov = match hopf_normal_form(params, parameter, hopf) {
            Ok(nf) => LyapunovVerdict {
                l1: Some(nf.l1),
                c1: Some(ComplexNumber { re: nf.c1_re, im: nf.c1_im }),
                verdict: Some(if nf.l1 < 0.0 { Criticality::Supercritical } else { Criticality::Subcritical }),
                error: None,
            },
            Err(e) => LyapunovVerdict { l1: None, c1: None, verdict: None, error: Some(e.to_string()) },
        };
        let criticality = HopfCriticality {
            local: orbits.first().map(side_of),
            effective: orbits.iter().find(|o| o.summary.theta_amplitude_deg > EFFECTIVE_AMPLITUDE_DEG).map(side_of),
            lyapunov,
        };
        let last = branch.points.last().map(|p| p.param);
        let reached = branch.left_range_at.is_some_and(|at| if to >= hopf.param { at >= to } else { at <= to });
        Ok(BranchReport {
            parameter: parameter.name(),
            hopf: HopfPointReport { value: hopf.param, omega: hopf.omega, frequency_hz: hopf.omega / (2.0 * std::f64::consts::PI) },
            criticality,
            events: branch.events.clone(),
            stop_reason: branch.stop_reason.clone(),
            target: BranchTarget { to, last, reached },
            orbits,
        })
    }
}

/// A point of the Hopf curve drawn over the map.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct HopfCurvePoint {
    pub kp: f64,
    pub kv: f64,
    pub frequency_hz: f64,
}

/// One point of the region-IV map, as reported.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapRow {
    pub kp: f64,
    pub kv: f64,
    pub start: Option<&'static str>,
    pub failure: Option<String>,
    pub period_s: Option<f64>,
    pub frequency_hz: Option<f64>,
    pub theta_amplitude_deg: Option<f64>,
    pub trivial_distance: Option<f64>,
    pub dominant_multiplier: Option<Multiplier>,
    #[serde(skip)]
    pub dominant_modulus: Option<f64>,
    pub stable: Option<bool>,
}

impl From<&MapPoint> for MapRow {
    fn from(p: &MapPoint) -> Self {
        MapRow {
            kp: p.kp,
            kv: p.kv,
            start: p.start,
            failure: p.failure.clone(),
            period_s: p.summary.as_ref().map(|s| s.period),
            frequency_hz: p.summary.as_ref().map(|s| s.frequency_hz),
            theta_amplitude_deg: p.summary.as_ref().map(|s| s.theta_amplitude_deg),
            trivial_distance: p.floquet.as_ref().map(|f| f.trivial_distance),
            dominant_multiplier: p.floquet.as_ref().and_then(|f| f.multipliers.first().copied()),
            dominant_modulus: p.floquet.as_ref().map(|f| f.dominant_modulus()),
            stable: p.floquet.as_ref().and_then(stability_verdict),
        }
    }
}

/// The region-IV map, as reported.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapReport {
    pub fold_kp: f64,
    pub hopf_curve: Vec<HopfCurvePoint>,
    /// The kv rows asked for that have no point (no Hopf point in range, or no region-IV
    /// point on the row), [s/m].
    pub empty_rows: Vec<f64>,
    pub points: Vec<MapRow>,
}
