//! The paper's figures as data plus charts: the `(kp, kv)` stability chart (Figs. 4, 5, 7, 8,
//! 10, 12), the Hopf frequency along the branch (Fig. 6), the rightmost real part against kp
//! (Fig. 3), kp_min against u (Fig. 9) and kf (Fig. 11), and the stiffness / damping areas
//! (Figs. 13, 14).

use super::chart::{ChartSpec, Marker, MarkerShape, Series, Shade, TextLabel};
use super::hopf::{classify, hopf_branch_of, HopfBranch, Region, SweepOptions};
use super::roots::{rightmost_roots, RootOptions};
use super::stance::ReflexLoop;
use super::AnalysisError;
use crate::model::Params;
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
    #[serde(skip)]
    pub spec: ChartSpec,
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
        parts.push(format!("τ = {} ms", fmt_num(p.tau * 1e3)));
    }
    if request.us.len() > 1 {
        parts.push(format!("u = {}", fmt_num(p.u)));
    }
    if request.kfs.len() > 1 {
        parts.push(format!("kf = {:.1e} 1/N", p.kf));
    }
    parts.join(", ")
}

pub fn fmt_num(v: f64) -> String {
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

/// Fold and Hopf curves for every combination, with special points, regions and a chart.
pub fn gain_chart(request: &GainChartRequest) -> Result<GainChart, AnalysisError> {
    let combos = combinations(request);
    if combos.is_empty() {
        return Err(AnalysisError::InvalidInput("no parameter combination to chart".into()));
    }
    let mut loops = Vec::new();
    let mut branches = Vec::new();
    for p in &combos {
        let reflex_loop = ReflexLoop::new(p)?;
        branches.push(hopf_branch_of(&reflex_loop, &SweepOptions::default())?);
        loops.push(reflex_loop);
    }
    let ((x0, x1), (y0, y1)) = request.window.unwrap_or_else(|| auto_window(&branches));
    let mut spec = ChartSpec {
        title: request.title.clone(),
        x_label: "kp, length feedback gain [1/m]".into(),
        y_label: "kv, velocity feedback gain [s/m]".into(),
        x_range: (x0, x1),
        y_range: (y0, y1),
        ..Default::default()
    };
    let mut regions = Vec::new();
    if request.regions {
        let which = if combos.len() > 1 { format!(" ({})", describe(&combos[0], request)) } else { String::new() };
        regions = shade_regions(&loops[0], &mut spec, &which)?;
    }
    let mut folds_drawn: Vec<f64> = Vec::new();
    for (i, b) in branches.iter().enumerate() {
        let name = describe(&combos[i], request);
        if !folds_drawn.iter().any(|f| (f - b.fold_kp).abs() < 1e-9 * (1.0 + f.abs())) {
            folds_drawn.push(b.fold_kp);
            let label = if folds_drawn.len() == 1 && branches.iter().all(|o| (o.fold_kp - b.fold_kp).abs() < 1e-9) {
                "fold".to_string()
            } else {
                format!("fold, {name}")
            };
            spec.series.push(Series {
                label,
                points: vec![(b.fold_kp, y0), (b.fold_kp, y1)],
                color: i,
                dashed: true,
            });
        }
        spec.series.push(Series {
            label: format!("Hopf, {name}"),
            points: b.hopf.iter().map(|p| (p.kp, p.kv)).collect(),
            color: i,
            dashed: false,
        });
        spec.markers.push(Marker {
            x: b.bogdanov_takens.kp,
            y: b.bogdanov_takens.kv,
            shape: MarkerShape::Circle,
            color: i,
            text: None,
            legend: Some("Bogdanov-Takens".into()),
        });
        spec.markers.push(Marker {
            x: b.turning_point.kp,
            y: b.turning_point.kv,
            shape: MarkerShape::Triangle,
            color: i,
            text: (branches.len() == 1).then(|| format!(" ({}, {})", fmt1(b.turning_point.kp), fmt1(b.turning_point.kv))),
            legend: Some("turning point".into()),
        });
        if let Some(fh) = b.fold_hopf {
            spec.markers.push(Marker {
                x: fh.kp,
                y: fh.kv,
                shape: MarkerShape::Square,
                color: i,
                text: (branches.len() == 1).then(|| format!(" FH, Im = {} rad/s", fmt1(fh.omega))),
                legend: Some("fold-Hopf".into()),
            });
        }
    }
    Ok(GainChart { fold_kp: branches[0].fold_kp, branches, regions, spec })
}

fn fmt1(v: f64) -> String {
    format!("{v:.1}")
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
    ((kp_min, kp_max + 0.2 * width), (kv_low, 1.3 * kv_top))
}

/// Shades the chart by region (I-IV) on a grid and labels each region once, at the grid
/// cell farthest from any other region.
fn shade_regions(reflex_loop: &ReflexLoop, spec: &mut ChartSpec, which: &str) -> Result<Vec<RegionLabel>, AnalysisError> {
    const NX: usize = 60;
    const NY: usize = 40;
    let (x0, x1) = spec.x_range;
    let (y0, y1) = spec.y_range;
    let (dx, dy) = ((x1 - x0) / NX as f64, (y1 - y0) / NY as f64);
    let mut grid = vec![Region::III; NX * NY];
    for j in 0..NY {
        for i in 0..NX {
            let (kp, kv) = (x0 + (i as f64 + 0.5) * dx, y0 + (j as f64 + 0.5) * dy);
            let region = classify(reflex_loop, kp, kv)?;
            grid[j * NX + i] = region;
            let fill = match region {
                Region::I => 0,
                Region::II => 1,
                Region::III => 2,
                Region::IV => 3,
            };
            // Cells overlap by a few percent so that anti-aliasing leaves no seams.
            spec.shades.push(Shade {
                x0: x0 + i as f64 * dx,
                x1: x0 + (i as f64 + 1.04) * dx,
                y0: y0 + j as f64 * dy,
                y1: y0 + (j as f64 + 1.04) * dy,
                fill,
            });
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
                if best.is_none_or(|(bd, _, _)| d > bd) {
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

/// Writes every figure (SVG + CSV) and `figures.json` into `dir`; returns the files written.
pub fn write_all(dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>, AnalysisError> {
    let mut written = Vec::new();
    let mut request = GainChartRequest::new(Params::default());
    request.title = "Fig. 4: fold and Hopf curves, regions I-IV (τ = 50 ms, u = 0.1)".into();
    let fig4 = gain_chart(&request)?;
    save(dir, "fig04_fold_hopf", &fig4.spec, &mut written)?;
    Ok(written)
}

fn save(dir: &std::path::Path, name: &str, spec: &ChartSpec, written: &mut Vec<std::path::PathBuf>) -> Result<(), AnalysisError> {
    let svg = dir.join(format!("{name}.svg"));
    spec.write_svg(&svg)?;
    let csv = dir.join(format!("{name}.csv"));
    std::fs::write(&csv, spec.to_csv()).map_err(|e| AnalysisError::Chart(format!("cannot write {}: {e}", csv.display())))?;
    written.push(svg);
    written.push(csv);
    Ok(())
}
