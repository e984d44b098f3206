//! The paper's figures as data plus charts: the `(kp, kv)` stability chart (Figs. 4, 5, 7, 8,
//! 10, 12), the Hopf frequency along the branch (Fig. 6), the rightmost real part against kp
//! (Fig. 3), kp_min against u (Fig. 9) and kf (Fig. 11), and the stiffness / damping areas
//! (Figs. 13, 14).

use crate::chart::{ChartSpec, Colour, Marker, MarkerShape, Series, Shade, TextLabel};
use crate::hopf::{classify, hopf_branch_of, HopfBranch, Region, SweepOptions};
use crate::roots::{rightmost_roots, RootOptions};
use crate::stance::ReflexLoop;
use crate::AnalysisError;
use reflex_model::{show_rounded, Params};
use serde::Serialize;

/// Which parameter combinations a gain chart shows.
#[derive(Clone, Debug)]
pub struct GainChartRequest {
    pub base: Params,
    pub taus: Vec<f64>,
    pub us: Vec<f64>,
    pub kfs: Vec<f64>,
    /// Shade regions I-IV of the first combination (classification on a grid).
    pub regions: bool,
    /// Axis window; `None` chooses one that shows every branch.
    pub window: Option<((f64, f64), (f64, f64))>,
    pub title: String,
}

impl GainChartRequest {
    pub fn new(base: Params) -> Self {
        GainChartRequest {
            taus: vec![base.tau],
            us: vec![base.u],
            kfs: vec![base.kf],
            base,
            regions: true,
            window: None,
            title: "Fold and Hopf curves".into(),
        }
    }

    /// The most parameter combinations one chart draws (each is a Hopf sweep).
    pub const MAX_COMBINATIONS: usize = 64;

    /// Refuses a request whose taus, us or kfs make an invalid parameter set with the base,
    /// or that asks for more than [`Self::MAX_COMBINATIONS`]: the command line's `chart` and
    /// the Python module's `chart` refuse the same requests with the same reasons.
    pub fn check(&self) -> Result<(), AnalysisError> {
        for &tau in &self.taus {
            Params { tau, ..self.base.clone() }.validate()?;
        }
        for &u in &self.us {
            Params { u, ..self.base.clone() }.validate()?;
        }
        for &kf in &self.kfs {
            Params { kf, ..self.base.clone() }.validate()?;
        }
        if self.taus.is_empty() || self.us.is_empty() || self.kfs.is_empty() {
            return Err(AnalysisError::InvalidInput("a chart needs at least one tau, u and kf".into()));
        }
        let combos = self.taus.len() * self.us.len() * self.kfs.len();
        if combos > Self::MAX_COMBINATIONS {
            return Err(AnalysisError::InvalidInput(format!("{combos} parameter combinations: at most {}", Self::MAX_COMBINATIONS)));
        }
        Ok(())
    }

    /// The title that says what the chart varies.
    pub fn default_title(&self) -> String {
        match (self.taus.len() > 1, self.us.len() > 1, self.kfs.len() > 1) {
            (true, false, false) => "Influence of the reflex delay on fold and Hopf curves".into(),
            (false, true, false) => "Influence of co-contraction u on fold and Hopf curves".into(),
            (false, false, true) => "Influence of force feedback kf on fold and Hopf curves".into(),
            _ => "Fold and Hopf curves in the reflex gain plane".into(),
        }
    }
}

/// Where a region label was placed and which region it is (checked by classification).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct RegionLabel {
    pub region: Region,
    pub kp: f64,
    pub kv: f64,
}

/// The `--json` of `chart`: the schema documented in docs/analysis.md.
#[derive(Clone, Debug, Serialize)]
pub struct GainChart {
    /// Fold line of the first `(u, kf)`, [1/m] (each branch carries its own).
    pub fold_kp: f64,
    pub branches: Vec<HopfBranch>,
    /// Region labels of the first branch's chart.
    pub regions: Vec<RegionLabel>,
    /// Combinations with no curves to draw: the reflexes cannot act at their equilibrium
    /// (e.g. u = 0), so no gain changes the posture's stability.
    pub without_curves: Vec<CombinationWithoutCurves>,
    #[serde(skip)]
    pub spec: ChartSpec,
}

/// A parameter combination of a chart whose reflexes are saturated at the equilibrium.
#[derive(Clone, Debug, Serialize)]
pub struct CombinationWithoutCurves {
    pub tau: f64,
    pub u: f64,
    pub kf: f64,
    pub reason: String,
    /// The rightmost characteristic root there, the same for every gain, [1/s] and [rad/s].
    pub lambda_re: Option<f64>,
    pub lambda_im: Option<f64>,
}

fn combinations(request: &GainChartRequest) -> Vec<Params> {
    let mut out = Vec::new();
    for &kf in &request.kfs {
        for &u in &request.us {
            for &tau in &request.taus {
                out.push(Params { tau, u, kf, ..request.base.clone() });
            }
        }
    }
    out
}

fn describe(p: &Params, request: &GainChartRequest) -> String {
    let mut parts = Vec::new();
    if request.taus.len() > 1 || (request.us.len() == 1 && request.kfs.len() == 1) {
        parts.push(format!("τ = {} ms", show_rounded(p.tau * 1e3, 4)));
    }
    if request.us.len() > 1 {
        parts.push(format!("u = {}", show_rounded(p.u, 4)));
    }
    if request.kfs.len() > 1 {
        parts.push(format!("kf = {:.1e} 1/N", p.kf));
    }
    parts.join(", ")
}


/// One Hopf curve (and its fold line) of a gain chart.
#[derive(Clone, Debug)]
pub struct CurveRequest {
    pub params: Params,
    pub label: String,
    /// Index into the chart palette.
    pub color: usize,
    pub dashed: bool,
}

/// Fold and Hopf curves for every combination, with special points, regions and a chart.
pub fn gain_chart(request: &GainChartRequest) -> Result<GainChart, AnalysisError> {
    let curves: Vec<CurveRequest> = combinations(request)
        .into_iter()
        .enumerate()
        .map(|(i, params)| CurveRequest { label: describe(&params, request), params, color: i, dashed: false })
        .collect();
    gain_chart_of(&curves, request.regions, request.window, &request.title)
}

/// As [`gain_chart`] for an explicit list of curves (e.g. u re-adapted per kf, Fig. 12).
pub fn gain_chart_of(
    curves: &[CurveRequest],
    shade: bool,
    window: Option<((f64, f64), (f64, f64))>,
    title: &str,
) -> Result<GainChart, AnalysisError> {
    if curves.is_empty() {
        return Err(AnalysisError::InvalidInput("no parameter combination to chart".into()));
    }
    let mut loops = Vec::new();
    let mut branches = Vec::new();
    let mut drawn = Vec::new();
    let mut without_curves = Vec::new();
    for c in curves {
        let curve = ReflexLoop::new(&c.params)
            .and_then(|reflex_loop| Ok((hopf_branch_of(&reflex_loop, &SweepOptions::default())?, reflex_loop)));
        let (branch, reflex_loop) = match curve {
            Ok(curve) => curve,
            // One saturated combination (or one whose excitation sits on its clip) among
            // others: chart the others and say why this one has no curves (alone, it is
            // the error).
            Err(error @ (AnalysisError::ReflexSaturated { .. } | AnalysisError::ExcitationOnClip { .. })) if curves.len() > 1 => {
                let report = super::stability_report(&c.params).ok();
                without_curves.push(CombinationWithoutCurves {
                    tau: c.params.tau,
                    u: c.params.u,
                    kf: c.params.kf,
                    reason: error.to_string(),
                    lambda_re: report.map(|r| r.lambda_re),
                    lambda_im: report.map(|r| r.lambda_im),
                });
                continue;
            }
            Err(error) => return Err(error),
        };
        branches.push(branch);
        loops.push(reflex_loop);
        drawn.push(c.clone());
    }
    if branches.is_empty() {
        let reasons: Vec<String> = without_curves.iter().map(|w| w.reason.clone()).collect();
        return Err(AnalysisError::Chart(format!("no combination has curves to draw: {}", reasons.join("; "))));
    }
    let curves = &drawn[..];
    let ((x0, x1), (y0, y1)) = window.unwrap_or_else(|| auto_window(&branches));
    let mut title = title.to_string();
    for w in &without_curves {
        title.push_str(&format!(" [no curves at u = {}, kf = {:e} 1/N: reflexes saturated]", show_rounded(w.u, 4), w.kf));
    }
    let mut spec = ChartSpec {
        title,
        x_label: "kp, length feedback gain [1/m]".into(),
        y_label: "kv, velocity feedback gain [s/m]".into(),
        x_range: (x0, x1),
        y_range: (y0, y1),
        ..Default::default()
    };
    let mut regions = Vec::new();
    if shade {
        let which = if curves.len() > 1 { format!(" ({})", curves[0].label) } else { String::new() };
        regions = shade_regions(&loops[0], &mut spec, &which)?;
    }
    let single_fold = branches.iter().all(|o| (o.fold_kp - branches[0].fold_kp).abs() < 1e-9 * (1.0 + o.fold_kp.abs()));
    let mut folds_drawn: Vec<f64> = Vec::new();
    for (i, b) in branches.iter().enumerate() {
        let c = &curves[i];
        if !folds_drawn.iter().any(|f| (f - b.fold_kp).abs() < 1e-9 * (1.0 + f.abs())) {
            folds_drawn.push(b.fold_kp);
            spec.series.push(Series {
                label: if single_fold { "fold".to_string() } else { format!("fold, {}", c.label) },
                points: vec![(b.fold_kp, y0), (b.fold_kp, y1)],
                color: c.color,
                dashed: true,
            });
        }
        spec.series.push(Series {
            label: format!("Hopf, {}", c.label),
            points: b.hopf.iter().map(|p| (p.kp, p.kv)).collect(),
            color: c.color,
            dashed: c.dashed,
        });
        spec.markers.push(Marker {
            x: b.bogdanov_takens.kp,
            y: b.bogdanov_takens.kv,
            shape: MarkerShape::Circle,
            color: Colour::Palette(c.color),
            text: None,
            legend: Some("Bogdanov-Takens".into()),
        });
        spec.markers.push(Marker {
            x: b.turning_point.kp,
            y: b.turning_point.kv,
            shape: MarkerShape::Triangle,
            color: Colour::Palette(c.color),
            text: (branches.len() == 1).then(|| format!(" ({:.1}, {:.1})", b.turning_point.kp, b.turning_point.kv)),
            legend: Some("turning point".into()),
        });
        if let Some(fh) = b.fold_hopf {
            spec.markers.push(Marker {
                x: fh.kp,
                y: fh.kv,
                shape: MarkerShape::Square,
                color: Colour::Palette(c.color),
                text: (branches.len() == 1).then(|| format!(" FH, Im = {:.1} rad/s", fh.omega)),
                legend: Some("fold-Hopf".into()),
            });
        }
    }
    Ok(GainChart { fold_kp: branches[0].fold_kp, branches, regions, without_curves, spec })
}

fn auto_window(branches: &[HopfBranch]) -> ((f64, f64), (f64, f64)) {
    let kp_max = branches.iter().map(|b| b.turning_point.kp).fold(f64::MIN, f64::max);
    let kp_min = branches.iter().map(|b| b.fold_kp).fold(f64::MAX, f64::min).min(0.0);
    let kv_top = branches
        .iter()
        .map(|b| b.fold_hopf.map_or(b.turning_point.kv * 1.6, |f| f.kv).max(b.turning_point.kv))
        .fold(f64::MIN, f64::max);
    let kv_low = branches.iter().map(|b| b.bogdanov_takens.kv).fold(0.0, f64::min);
    let width = kp_max - kp_min;
    // Show some of the falling side of the leftmost fold line, not only the line itself.
    let fold_leftmost = branches.iter().map(|b| b.fold_kp).fold(f64::MAX, f64::min);
    let kp_left = kp_min.min(fold_leftmost - 0.08 * width);
    ((kp_left, kp_max + 0.2 * width), (kv_low, 1.3 * kv_top))
}

/// Shades the chart by region (I-IV) on a grid and labels each region once, at the grid
/// cell farthest from any other region.
fn shade_regions(reflex_loop: &ReflexLoop, spec: &mut ChartSpec, which: &str) -> Result<Vec<RegionLabel>, AnalysisError> {
    const NX: usize = 40;
    const NY: usize = 28;
    let (x0, x1) = spec.x_range;
    let (y0, y1) = spec.y_range;
    let (dx, dy) = ((x1 - x0) / NX as f64, (y1 - y0) / NY as f64);
    let fill = |region: Region| match region {
        Region::I => 0,
        Region::II => 1,
        Region::III => 2,
        Region::IV => 3,
    };
    let mut grid = vec![Region::III; NX * NY];
    for j in 0..NY {
        for i in 0..NX {
            grid[j * NX + i] = classify(reflex_loop, x0 + (i as f64 + 0.5) * dx, y0 + (j as f64 + 0.5) * dy)?;
        }
    }
    // Cells next to another region are drawn at SUB x SUB their resolution, so that the
    // shading follows the fold and Hopf curves instead of a staircase of coarse cells.
    const SUB: usize = 3;
    for j in 0..NY {
        for i in 0..NX {
            let region = grid[j * NX + i];
            let on_boundary = [(-1i64, 0i64), (1, 0), (0, -1), (0, 1)].iter().any(|&(di, dj)| {
                let (ii, jj) = (i as i64 + di, j as i64 + dj);
                (0..NX as i64).contains(&ii) && (0..NY as i64).contains(&jj) && grid[jj as usize * NX + ii as usize] != region
            });
            let sub = if on_boundary { SUB } else { 1 };
            let (sx, sy) = (dx / sub as f64, dy / sub as f64);
            for b in 0..sub {
                for a in 0..sub {
                    let (cx, cy) = (x0 + i as f64 * dx + a as f64 * sx, y0 + j as f64 * dy + b as f64 * sy);
                    let here = if sub == 1 { region } else { classify(reflex_loop, cx + 0.5 * sx, cy + 0.5 * sy)? };
                    // Cells overlap by a few percent so that anti-aliasing leaves no seams.
                    spec.shades.push(Shade { x0: cx, x1: cx + 1.04 * sx, y0: cy, y1: cy + 1.04 * sy, fill: fill(here) });
                }
            }
        }
    }
    let mut labels = Vec::new();
    for region in [Region::I, Region::II, Region::III, Region::IV] {
        let mut best: Option<(f64, usize, usize)> = None;
        for j in 0..NY {
            for i in 0..NX {
                // Keep labels out from under the legend (upper right).
                if grid[j * NX + i] != region || (i > NX * 6 / 10 && j > NY * 6 / 10) {
                    continue;
                }
                // Distance (in cells) to the nearest cell of another region or the border.
                let mut d = (i.min(NX - 1 - i).min(j).min(NY - 1 - j) + 1) as f64;
                for jj in 0..NY {
                    for ii in 0..NX {
                        if grid[jj * NX + ii] != region {
                            let dd = ((ii as f64 - i as f64).powi(2) + (jj as f64 - j as f64).powi(2)).sqrt();
                            d = d.min(dd);
                        }
                    }
                }
                if best.map_or(true, |(bd, _, _)| d > bd) {
                    best = Some((d, i, j));
                }
            }
        }
        if let Some((_, i, j)) = best {
            let (kp, kv) = (x0 + (i as f64 + 0.5) * dx, y0 + (j as f64 + 0.5) * dy);
            spec.labels.push(TextLabel { x: kp, y: kv, text: region.label().into() });
            labels.push(RegionLabel { region, kp, kv });
        }
    }
    spec.notes.push(format!("regions{which}: I, II falls; III stable; IV oscillates"));
    Ok(labels)
}

/// Rightmost root of the DDE at the given gains (for figure sweeps).
pub fn rightmost(reflex_loop: &ReflexLoop, kp: f64, kv: f64) -> Result<super::CharacteristicRoot, AnalysisError> {
    let dde = reflex_loop.dde(kp, kv)?;
    rightmost_roots(&dde, 1, &RootOptions::default())?
        .into_iter()
        .next()
        .ok_or_else(|| AnalysisError::Numerical("no root".into()))
}

mod paper;
pub use paper::{
    dominant_damping, fold_versus_u, u_for_constant_cocontraction, write_all, write_all_reporting, Book, Figure, FiguresSummary,
    ForceFeedbackBranch, FIGURES,
};
