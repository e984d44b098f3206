//! The paper's figures as data plus charts: the `(kp, kv)` stability chart (Figs. 4, 5, 7, 8,
//! 10, 12), the Hopf frequency along the branch (Fig. 6), the rightmost real part against kp
//! (Fig. 3), kp_min against u (Fig. 9) and kf (Fig. 11), and the stiffness / damping areas
//! (Figs. 13, 14).

use crate::chart::{ChartSpec, Marker, MarkerShape, Series, Shade, TextLabel};
use crate::hopf::{classify, hopf_branch_of, HopfBranch, Region, SweepOptions};
use crate::roots::{rightmost_roots, RootOptions};
use crate::stance::ReflexLoop;
use crate::AnalysisError;
use reflex_model::Params;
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
        title.push_str(&format!(" [no curves at u = {}, kf = {:e} 1/N: reflexes saturated]", fmt_num(w.u), w.kf));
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
            color: c.color,
            text: None,
            legend: Some("Bogdanov-Takens".into()),
        });
        spec.markers.push(Marker {
            x: b.turning_point.kp,
            y: b.turning_point.kv,
            shape: MarkerShape::Triangle,
            color: c.color,
            text: (branches.len() == 1).then(|| format!(" ({}, {})", fmt1(b.turning_point.kp), fmt1(b.turning_point.kv))),
            legend: Some("turning point".into()),
        });
        if let Some(fh) = b.fold_hopf {
            spec.markers.push(Marker {
                x: fh.kp,
                y: fh.kv,
                shape: MarkerShape::Square,
                color: c.color,
                text: (branches.len() == 1).then(|| format!(" FH, Im = {} rad/s", fmt1(fh.omega))),
                legend: Some("fold-Hopf".into()),
            });
        }
    }
    Ok(GainChart { fold_kp: branches[0].fold_kp, branches, regions, without_curves, spec })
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

/// Which figure a file is; the JSON summary of `figures`.
#[derive(Clone, Debug, Serialize)]
pub struct FiguresSummary {
    /// Fig. 4: the reference chart (tau = 50 ms, u = 0.1, kf = 0).
    pub reference: HopfBranch,
    /// Fig. 3: kp where the rightmost root crosses zero at kv = 10 s/m: fold and Hopf.
    pub fig3_crossings_kp: Vec<f64>,
    /// Fig. 7: one branch per delay.
    pub delays: Vec<HopfBranch>,
    /// Fig. 10: one branch per co-contraction level.
    pub cocontraction: Vec<HopfBranch>,
    /// Fig. 9: the u above which no length feedback is needed (kp_min = 0).
    pub u_kp_min_zero: f64,
    /// Fig. 12: branches per kf at constant u (`u_adapted = false`) and with u re-adapted
    /// to keep the co-contraction at its kf = 0 value (`true`).
    pub force_feedback: Vec<ForceFeedbackBranch>,
    /// Fig. 13: kp range giving an effective ankle stiffness of 9-12 N.m/deg, [1/m].
    pub stiffness_band_kp: (f64, f64),
    /// Fig. 13: kv range, over that kp band, with a damping ratio of 0.6-0.8, [s/m].
    pub damping_band_kv: Option<(f64, f64)>,
}

#[derive(Clone, Debug, Serialize)]
pub struct ForceFeedbackBranch {
    pub u_adapted: bool,
    pub branch: HopfBranch,
}

const TWO_PI: f64 = 2.0 * std::f64::consts::PI;

/// Neural input that keeps the co-contraction of `base` (at kf = 0) when force feedback
/// `kf` is added: at the equilibrium `a = u + kf F_se` with `a`, and so `F_se`, unchanged.
pub fn u_for_constant_cocontraction(base: &Params, kf: f64) -> Result<f64, AnalysisError> {
    let eq = reflex_model::StanceModel::new(Params { kf: 0.0, ..base.clone() }).equilibrium()?;
    let u = eq.activation - kf * eq.force;
    if !(0.0..=1.0).contains(&u) {
        return Err(AnalysisError::InvalidInput(format!(
            "kf = {kf} 1/N needs u = {u} to keep the co-contraction at {}: outside [0, 1]",
            eq.activation
        )));
    }
    Ok(u)
}

/// kp_min as a function of u (Fig. 9) and the u where it reaches zero (bisection).
pub fn fold_versus_u(base: &Params, us: &[f64]) -> Result<(Vec<(f64, f64)>, f64), AnalysisError> {
    let fold = |u: f64| ReflexLoop::new(&Params { u, ..base.clone() }).and_then(|l| l.fold_kp());
    let curve: Result<Vec<(f64, f64)>, AnalysisError> = us.iter().map(|&u| fold(u).map(|k| (u, k))).collect();
    let curve = curve?;
    let bracket = curve
        .windows(2)
        .find(|w| (w[0].1 > 0.0) != (w[1].1 > 0.0))
        .ok_or_else(|| AnalysisError::Numerical("kp_min does not reach 0 over the u range".into()))?;
    let (mut a, mut b) = (bracket[0].0, bracket[1].0);
    let positive_at_a = bracket[0].1 > 0.0;
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if (fold(m)? > 0.0) == positive_at_a { a = m } else { b = m }
    }
    Ok((curve, 0.5 * (a + b)))
}

/// Writes every figure (SVG + CSV) and `figures.json` into `dir`; returns the files written.
pub fn write_all(dir: &std::path::Path) -> Result<Vec<std::path::PathBuf>, AnalysisError> {
    let mut written = Vec::new();
    let base = Params::default();

    // Figs. 4 and 5: reference chart and the zoom at the BT point.
    let mut request = GainChartRequest::new(base.clone());
    request.title = "Fig. 4: fold and Hopf curves, regions I-IV (τ = 50 ms, u = 0.1)".into();
    let fig4 = gain_chart(&request)?;
    save(dir, "fig04_fold_hopf", &fig4.spec, &mut written)?;
    let reference = fig4.branches[0].clone();
    let bt = reference.bogdanov_takens;
    request.title = format!("Fig. 5: zoom at the Bogdanov-Takens point ({:.2}, {:.4})", bt.kp, bt.kv);
    request.window = Some(((0.0, 3.0 * bt.kp), (-0.05, 1.0)));
    let fig5 = gain_chart(&request)?;
    save(dir, "fig05_bt_zoom", &fig5.spec, &mut written)?;

    // Fig. 3: real part of the rightmost root against kp at kv = 10.
    let reflex_loop = ReflexLoop::new(&base)?;
    let kv = 10.0;
    let kp_max = 250.0;
    let mut re_curve = Vec::new();
    for i in 0..=150 {
        let kp = kp_max * i as f64 / 150.0;
        re_curve.push((kp, rightmost(&reflex_loop, kp, kv)?.re));
    }
    let mut crossings = Vec::new();
    for w in re_curve.windows(2) {
        if (w[0].1 > 0.0) != (w[1].1 > 0.0) {
            let (mut a, mut b) = (w[0].0, w[1].0);
            let sign_a = w[0].1 > 0.0;
            for _ in 0..44 {
                let m = 0.5 * (a + b);
                if (rightmost(&reflex_loop, m, kv)?.re > 0.0) == sign_a { a = m } else { b = m }
            }
            crossings.push(0.5 * (a + b));
        }
    }
    let mut fig3 = ChartSpec {
        title: "Fig. 3: real part of the rightmost root (kv = 10 s/m, τ = 50 ms)".into(),
        x_label: "kp, length feedback gain [1/m]".into(),
        y_label: "Re λ_rm [1/s]".into(),
        x_range: (0.0, kp_max),
        y_range: range_of(re_curve.iter().map(|p| p.1), 0.08),
        ..Default::default()
    };
    fig3.series.push(Series { label: "Re λ_rm".into(), points: re_curve.clone(), color: 0, dashed: false });
    fig3.series.push(Series { label: "".into(), points: vec![(0.0, 0.0), (kp_max, 0.0)], color: 6, dashed: true });
    for (i, &kp) in crossings.iter().enumerate() {
        let (legend, shape) = if i == 0 { ("fold (real root through 0)", MarkerShape::Circle) } else { ("Hopf (pair through iω)", MarkerShape::Square) };
        fig3.markers.push(Marker { x: kp, y: 0.0, shape, color: 1, text: Some(format!(" kp = {kp:.2}")), legend: Some(legend.into()) });
    }
    save(dir, "fig03_rightmost_real_part", &fig3, &mut written)?;

    // Fig. 6: Im along the Hopf branch.
    let mut fig6 = ChartSpec {
        title: "Fig. 6: Im λ along the Hopf branch (τ = 50 ms); T = 2π/Im".into(),
        x_label: "kv, velocity feedback gain along the branch [s/m]".into(),
        y_label: "Im λ [rad/s]".into(),
        ..Default::default()
    };
    let omega_fh = reference.fold_hopf.map_or(f64::INFINITY, |f| f.omega);
    let to_fh: Vec<(f64, f64)> = reference.hopf.iter().filter(|p| p.omega <= omega_fh).map(|p| (p.kv, p.omega)).collect();
    let beyond: Vec<(f64, f64)> = reference
        .hopf
        .iter()
        .filter(|p| p.omega >= omega_fh && p.kp >= 0.0)
        .map(|p| (p.kv, p.omega))
        .collect();
    fig6.x_range = range_of(to_fh.iter().chain(&beyond).map(|p| p.0), 0.03);
    fig6.y_range = (0.0, 1.15 * to_fh.iter().chain(&beyond).map(|p| p.1).fold(0.0, f64::max));
    fig6.series.push(Series { label: "BT to fold-Hopf (regions III/IV)".into(), points: to_fh, color: 0, dashed: false });
    fig6.series.push(Series { label: "beyond fold-Hopf (region I)".into(), points: beyond, color: 0, dashed: true });
    fig6.markers.push(Marker { x: bt.kv, y: 0.0, shape: MarkerShape::Circle, color: 1, text: Some(" BT".into()), legend: None });
    if let Some(fh) = reference.fold_hopf {
        fig6.markers.push(Marker {
            x: fh.kv,
            y: fh.omega,
            shape: MarkerShape::Square,
            color: 1,
            text: Some(format!(" FH: {:.1} rad/s = {:.2} Hz", fh.omega, fh.omega / TWO_PI)),
            legend: None,
        });
    }
    save(dir, "fig06_hopf_frequency", &fig6, &mut written)?;

    // Figs. 7 and 8: delays.
    let mut request = GainChartRequest::new(base.clone());
    request.taus = vec![0.0, 0.05, 0.1, 0.15];
    request.regions = false;
    request.title = "Fig. 7: influence of the reflex delay τ".into();
    let fig7 = gain_chart(&request)?;
    save(dir, "fig07_delay", &fig7.spec, &mut written)?;
    request.title = "Fig. 8: zoom at the BT points: kv_min grows with τ".into();
    request.window = Some(((0.0, 60.0), (-1.0, 5.0)));
    let fig8 = gain_chart(&request)?;
    save(dir, "fig08_delay_bt_zoom", &fig8.spec, &mut written)?;

    // Fig. 9: kp_min against u.
    let us: Vec<f64> = (1..=50).map(|i| 0.01 * i as f64).collect();
    let (fold_u, u_zero) = fold_versus_u(&base, &us)?;
    let mut fig9 = ChartSpec {
        title: format!("Fig. 9: fold gain against co-contraction; kp_min = 0 at u = {u_zero:.3}"),
        x_label: "u, neural input = co-contraction [-]".into(),
        y_label: "kp_min [1/m]".into(),
        x_range: (0.0, 0.5),
        y_range: range_of(fold_u.iter().map(|p| p.1), 0.05),
        ..Default::default()
    };
    fig9.series.push(Series { label: "kp_min(u) (fold)".into(), points: fold_u, color: 0, dashed: false });
    fig9.series.push(Series { label: "".into(), points: vec![(0.0, 0.0), (0.5, 0.0)], color: 6, dashed: true });
    fig9.markers.push(Marker { x: u_zero, y: 0.0, shape: MarkerShape::Circle, color: 1, text: Some(format!(" u = {u_zero:.3}")), legend: None });
    save(dir, "fig09_fold_vs_u", &fig9, &mut written)?;

    // Fig. 10: co-contraction.
    let mut request = GainChartRequest::new(base.clone());
    request.us = vec![0.1, 0.2, 0.3, 0.4];
    request.regions = false;
    request.title = "Fig. 10: influence of co-contraction u (τ = 50 ms)".into();
    let fig10 = gain_chart(&request)?;
    save(dir, "fig10_cocontraction", &fig10.spec, &mut written)?;

    // Figs. 11 and 12: force feedback, with u fixed (solid) and re-adapted (dashed).
    let kfs: Vec<f64> = (-10..=10).map(|i| 1e-5 * i as f64).collect();
    let mut fixed = Vec::new();
    let mut adapted = Vec::new();
    for &kf in &kfs {
        fixed.push((kf, ReflexLoop::new(&Params { kf, ..base.clone() })?.fold_kp()?));
        let u = u_for_constant_cocontraction(&base, kf)?;
        adapted.push((kf, ReflexLoop::new(&Params { kf, u, ..base.clone() })?.fold_kp()?));
    }
    let mut fig11 = ChartSpec {
        title: "Fig. 11: fold gain against force feedback kf".into(),
        x_label: "kf, force feedback gain [1/N]".into(),
        y_label: "kp_min [1/m]".into(),
        x_range: (kfs[0], kfs[kfs.len() - 1]),
        y_range: range_of(fixed.iter().chain(&adapted).map(|p| p.1), 0.05),
        ..Default::default()
    };
    fig11.series.push(Series { label: "u = 0.1 (co-contraction rises with kf)".into(), points: fixed, color: 0, dashed: false });
    fig11.series.push(Series { label: "u re-adapted (co-contraction 0.1)".into(), points: adapted, color: 1, dashed: true });
    save(dir, "fig11_fold_vs_kf", &fig11, &mut written)?;
    let mut curves = Vec::new();
    for (i, kf) in [-1e-5, 0.0, 1e-5].into_iter().enumerate() {
        curves.push(CurveRequest { params: Params { kf, ..base.clone() }, label: format!("kf = {kf:.0e}"), color: i, dashed: false });
        if kf != 0.0 {
            let u = u_for_constant_cocontraction(&base, kf)?;
            curves.push(CurveRequest {
                params: Params { kf, u, ..base.clone() },
                label: format!("kf = {kf:.0e}, u = {u:.4}"),
                color: i,
                dashed: true,
            });
        }
    }
    let fig12 = gain_chart_of(&curves, false, None, "Fig. 12: influence of force feedback (dashed: u re-adapted)")?;
    save(dir, "fig12_force_feedback", &fig12.spec, &mut written)?;
    let force_feedback = fig12
        .branches
        .iter()
        .zip(&curves)
        .map(|(b, c)| ForceFeedbackBranch { u_adapted: c.dashed, branch: b.clone() })
        .collect();

    // Figs. 13 and 14: effective stiffness 9-12 N.m/deg and damping ratio 0.6-0.8.
    let (band, damping, fig13, fig14) = stiffness_damping_figures(&reflex_loop, &reference)?;
    save(dir, "fig13_stiffness_damping", &fig13, &mut written)?;
    save(dir, "fig14_stiffness_damping_zoom", &fig14, &mut written)?;

    let summary = FiguresSummary {
        reference,
        fig3_crossings_kp: crossings,
        delays: fig7.branches,
        cocontraction: fig10.branches,
        u_kp_min_zero: u_zero,
        force_feedback,
        stiffness_band_kp: band,
        damping_band_kv: damping,
    };
    let json_path = dir.join("figures.json");
    let json = serde_json::to_string_pretty(&summary).map_err(|e| AnalysisError::Chart(e.to_string()))?;
    std::fs::write(&json_path, json).map_err(|e| AnalysisError::Chart(format!("cannot write {}: {e}", json_path.display())))?;
    written.push(json_path);
    Ok(written)
}

fn range_of(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (lo, hi) = values.filter(|v| v.is_finite()).fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
    if lo > hi {
        return (0.0, 1.0);
    }
    let span = (hi - lo).max(1e-9);
    (lo - pad * span, hi + pad * span)
}

/// Damping ratio `-Re / |lambda|` of the rightmost complex pair.
pub fn dominant_damping(reflex_loop: &ReflexLoop, kp: f64, kv: f64) -> Result<Option<f64>, AnalysisError> {
    let dde = reflex_loop.dde(kp, kv)?;
    let roots = rightmost_roots(&dde, 4, &RootOptions::default())?;
    Ok(roots.iter().find(|r| r.im > 0.0).map(|r| -r.re / r.re.hypot(r.im)))
}

/// kp band, kv range of the damping area, and the two charts of Figs. 13/14.
type StiffnessFigures = ((f64, f64), Option<(f64, f64)>, ChartSpec, ChartSpec);

/// Stiffness band and damping area (Sect. 3.5): K in 9-12 N.m/deg fixes a kp band (K is
/// affine in kp); inside it, the area with damping ratio 0.6-0.8 of the dominant pair.
fn stiffness_damping_figures(
    reflex_loop: &ReflexLoop,
    reference: &HopfBranch,
) -> Result<StiffnessFigures, AnalysisError> {
    let per_deg = std::f64::consts::PI / 180.0;
    let k0 = reflex_loop.ankle_stiffness(0.0, 0.0);
    let slope = reflex_loop.ankle_stiffness(1.0, 0.0) - k0;
    let kp_for = |k_deg: f64| (k_deg / per_deg - k0) / slope;
    let band = (kp_for(9.0), kp_for(12.0));
    let (nx, ny) = (16, 32);
    let kv_top = reference.turning_point.kv * 1.2;
    let (dx, dy) = ((band.1 - band.0) / nx as f64, kv_top / ny as f64);
    let mut shades = Vec::new();
    let mut kv_range: Option<(f64, f64)> = None;
    for i in 0..nx {
        for j in 0..ny {
            let (kp, kv) = (band.0 + (i as f64 + 0.5) * dx, (j as f64 + 0.5) * dy);
            if let Some(zeta) = dominant_damping(reflex_loop, kp, kv)? {
                if (0.6..=0.8).contains(&zeta) {
                    shades.push(Shade { x0: band.0 + i as f64 * dx, x1: band.0 + (i as f64 + 1.04) * dx, y0: j as f64 * dy, y1: (j as f64 + 1.04) * dy, fill: 4 });
                    kv_range = Some(kv_range.map_or((kv, kv), |(a, b)| (a.min(kv), b.max(kv))));
                }
            }
        }
    }
    let make = |title: &str, window: ((f64, f64), (f64, f64))| {
        let mut spec = ChartSpec {
            title: title.into(),
            x_label: "kp, length feedback gain [1/m]".into(),
            y_label: "kv, velocity feedback gain [s/m]".into(),
            x_range: window.0,
            y_range: window.1,
            shades: shades.clone(),
            ..Default::default()
        };
        spec.series.push(Series { label: "fold".into(), points: vec![(reference.fold_kp, window.1 .0), (reference.fold_kp, window.1 .1)], color: 0, dashed: true });
        spec.series.push(Series { label: "Hopf, τ = 50 ms".into(), points: reference.hopf.iter().map(|p| (p.kp, p.kv)).collect(), color: 0, dashed: false });
        for (kp, text) in [(band.0, "9 N.m/deg"), (band.1, "12 N.m/deg")] {
            spec.series.push(Series { label: format!("K_ankle = {text}"), points: vec![(kp, window.1 .0), (kp, window.1 .1)], color: 1, dashed: true });
        }
        spec.notes.push("perturbed stance: 9-12 N.m/deg, damping 0.6-0.8".into());
        spec
    };
    let full = make(
        "Fig. 13: gains for perturbed stance (stiffness 9-12 N.m/deg, damping ratio 0.6-0.8)",
        ((0.0, reference.turning_point.kp * 1.2), (0.0, reference.fold_hopf.map_or(kv_top, |f| f.kv) * 1.2)),
    );
    let zoom_kv = kv_range.map_or(kv_top, |r| r.1 * 1.5);
    let zoom = make(
        "Fig. 14: zoom on the perturbed-stance gains",
        ((band.0 - 0.5 * (band.1 - band.0), band.1 + 0.5 * (band.1 - band.0)), (0.0, zoom_kv)),
    );
    Ok((band, kv_range, full, zoom))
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
