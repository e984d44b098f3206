//! The paper's figures (Figs. 3-14) as one table: each entry draws one figure from the
//! [`Book`] (the parameters, the reference loop and what earlier figures found) and records
//! what it finds for `figures.json`; [`write_all`] writes each entry's SVG and CSV in table
//! order, then the summary.

use super::{gain_chart, gain_chart_of, rightmost, CurveRequest, GainChartRequest};
use crate::chart::{ChartSpec, Colour, Marker, MarkerShape, Series, Shade};
use crate::hopf::HopfBranch;
use crate::roots::{rightmost_roots, RootOptions};
use crate::stance::ReflexLoop;
use crate::AnalysisError;
use reflex_model::Params;
use serde::Serialize;
use std::path::{Path, PathBuf};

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

/// One figure: its file name (without extension) and how it is drawn.
pub struct Figure {
    pub name: &'static str,
    pub draw: fn(&mut Book) -> Result<ChartSpec, AnalysisError>,
}

/// Every figure in the order they are drawn (Fig. 5 zooms into the chart of Fig. 4, so the
/// reference chart comes first).
pub const FIGURES: [Figure; 12] = [
    Figure { name: "fig04_fold_hopf", draw: fig04 },
    Figure { name: "fig05_bt_zoom", draw: fig05 },
    Figure { name: "fig03_rightmost_real_part", draw: fig03 },
    Figure { name: "fig06_hopf_frequency", draw: fig06 },
    Figure { name: "fig07_delay", draw: fig07 },
    Figure { name: "fig08_delay_bt_zoom", draw: fig08 },
    Figure { name: "fig09_fold_vs_u", draw: fig09 },
    Figure { name: "fig10_cocontraction", draw: fig10 },
    Figure { name: "fig11_fold_vs_kf", draw: fig11 },
    Figure { name: "fig12_force_feedback", draw: fig12 },
    Figure { name: "fig13_stiffness_damping", draw: fig13 },
    Figure { name: "fig14_stiffness_damping_zoom", draw: fig14 },
];

/// What the figures share: the paper's parameters, their reflex loop, and what the figures
/// drawn so far found (the fields of [`FiguresSummary`]).
pub struct Book {
    base: Params,
    reflex_loop: ReflexLoop,
    reference: Option<HopfBranch>,
    fig3_crossings_kp: Vec<f64>,
    delays: Vec<HopfBranch>,
    cocontraction: Vec<HopfBranch>,
    u_kp_min_zero: Option<f64>,
    force_feedback: Vec<ForceFeedbackBranch>,
    stiffness: Option<StiffnessFigures>,
}

impl Book {
    pub fn new(base: Params) -> Result<Self, AnalysisError> {
        Ok(Book {
            reflex_loop: ReflexLoop::new(&base)?,
            base,
            reference: None,
            fig3_crossings_kp: Vec::new(),
            delays: Vec::new(),
            cocontraction: Vec::new(),
            u_kp_min_zero: None,
            force_feedback: Vec::new(),
            stiffness: None,
        })
    }

    /// The reference branch (Fig. 4), computed by the first figure that needs it.
    fn reference(&mut self) -> Result<HopfBranch, AnalysisError> {
        if self.reference.is_none() {
            fig04(self)?;
        }
        Ok(self.reference.clone().expect("fig04 records the reference branch"))
    }

    /// The stiffness band and damping area of Figs. 13 and 14, computed once.
    fn stiffness(&mut self) -> Result<&StiffnessFigures, AnalysisError> {
        if self.stiffness.is_none() {
            let reference = self.reference()?;
            self.stiffness = Some(stiffness_damping_figures(&self.reflex_loop, &reference)?);
        }
        Ok(self.stiffness.as_ref().expect("computed above"))
    }

    /// The summary, once every figure is drawn.
    pub fn summary(mut self) -> Result<FiguresSummary, AnalysisError> {
        let reference = self.reference()?;
        let u_kp_min_zero = match self.u_kp_min_zero {
            Some(u) => u,
            None => {
                fig09(&mut self)?;
                self.u_kp_min_zero.expect("fig09 records it")
            }
        };
        let (band, damping, _, _) = *self.stiffness()?;
        Ok(FiguresSummary {
            reference,
            fig3_crossings_kp: self.fig3_crossings_kp,
            delays: self.delays,
            cocontraction: self.cocontraction,
            u_kp_min_zero,
            force_feedback: self.force_feedback,
            stiffness_band_kp: band,
            damping_band_kv: damping,
        })
    }
}

/// Writes every figure (SVG + CSV) and `figures.json` into `dir`; returns the files written.
pub fn write_all(dir: &Path) -> Result<Vec<PathBuf>, AnalysisError> {
    write_all_reporting(dir, &mut |_, _| {})
}

/// As [`write_all`], calling `done(index, figure)` after each figure is written (progress).
pub fn write_all_reporting(dir: &Path, done: &mut dyn FnMut(usize, &Figure)) -> Result<Vec<PathBuf>, AnalysisError> {
    let mut book = Book::new(Params::default())?;
    let mut written = Vec::new();
    for (index, figure) in FIGURES.iter().enumerate() {
        let spec = (figure.draw)(&mut book)?;
        save(dir, figure.name, &spec, &mut written)?;
        done(index, figure);
    }
    let summary = book.summary()?;
    let json_path = dir.join("figures.json");
    let json = serde_json::to_string_pretty(&summary).map_err(|e| AnalysisError::Chart(e.to_string()))?;
    std::fs::write(&json_path, json).map_err(|e| AnalysisError::Chart(format!("cannot write {}: {e}", json_path.display())))?;
    written.push(json_path);
    Ok(written)
}

/// Fig. 4: the reference chart (tau = 50 ms, u = 0.1, kf = 0) with regions I-IV.
fn fig04(book: &mut Book) -> Result<ChartSpec, AnalysisError> {
    let mut request = GainChartRequest::new(book.base.clone());
    request.title = "Fig. 4: fold and Hopf curves, regions I-IV (τ = 50 ms, u = 0.1)".into();
    let chart = gain_chart(&request)?;
    book.reference = Some(chart.branches[0].clone());
    Ok(chart.spec)
}

/// Fig. 5: the reference chart zoomed at the Bogdanov-Takens point.
fn fig05(book: &mut Book) -> Result<ChartSpec, AnalysisError> {
    let bt = book.reference()?.bogdanov_takens;
    let mut request = GainChartRequest::new(book.base.clone());
    request.title = format!("Fig. 5: zoom at the Bogdanov-Takens point ({:.2}, {:.4})", bt.kp, bt.kv);
    request.window = Some(((0.0, 3.0 * bt.kp), (-0.05, 1.0)));
    Ok(gain_chart(&request)?.spec)
}

/// Fig. 3: real part of the rightmost root against kp at kv = 10 s/m, and where it crosses 0.
fn fig03(book: &mut Book) -> Result<ChartSpec, AnalysisError> {
    let reflex_loop = &book.reflex_loop;
    let kv = 10.0;
    let kp_max = 250.0;
    let mut re_curve = Vec::new();
    for i in 0..=150 {
        let kp = kp_max * i as f64 / 150.0;
        re_curve.push((kp, rightmost(reflex_loop, kp, kv)?.re));
    }
    let mut crossings = Vec::new();
    for w in re_curve.windows(2) {
        if (w[0].1 > 0.0) != (w[1].1 > 0.0) {
            let (mut a, mut b) = (w[0].0, w[1].0);
            let sign_a = w[0].1 > 0.0;
            for _ in 0..44 {
                let m = 0.5 * (a + b);
                if (rightmost(reflex_loop, m, kv)?.re > 0.0) == sign_a { a = m } else { b = m }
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
    fig3.series.push(Series { label: "Re λ_rm".into(), points: re_curve, color: 0, dashed: false });
    fig3.series.push(Series { label: "".into(), points: vec![(0.0, 0.0), (kp_max, 0.0)], color: 6, dashed: true });
    for (i, &kp) in crossings.iter().enumerate() {
        let (legend, shape) = if i == 0 { ("fold (real root through 0)", MarkerShape::Circle) } else { ("Hopf (pair through iω)", MarkerShape::Square) };
        fig3.markers.push(Marker { x: kp, y: 0.0, shape, color: Colour::Palette(1), text: Some(format!(" kp = {kp:.2}")), legend: Some(legend.into()) });
    }
    book.fig3_crossings_kp = crossings;
    Ok(fig3)
}

/// Fig. 6: Im λ along the Hopf branch, to the fold-Hopf point and beyond it.
fn fig06(book: &mut Book) -> Result<ChartSpec, AnalysisError> {
    let reference = book.reference()?;
    let bt = reference.bogdanov_takens;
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
    fig6.markers.push(Marker { x: bt.kv, y: 0.0, shape: MarkerShape::Circle, color: Colour::Palette(1), text: Some(" BT".into()), legend: None });
    if let Some(fh) = reference.fold_hopf {
        fig6.markers.push(Marker {
            x: fh.kv,
            y: fh.omega,
            shape: MarkerShape::Square,
            color: Colour::Palette(1),
            text: Some(format!(" FH: {:.1} rad/s = {:.2} Hz", fh.omega, fh.omega / TWO_PI)),
            legend: None,
        });
    }
    Ok(fig6)
}

/// The delays of Figs. 7 and 8.
fn delay_request(book: &Book) -> GainChartRequest {
    let mut request = GainChartRequest::new(book.base.clone());
    request.taus = vec![0.0, 0.05, 0.1, 0.15];
    request.regions = false;
    request
}

/// Fig. 7: one Hopf curve per reflex delay.
fn fig07(book: &mut Book) -> Result<ChartSpec, AnalysisError> {
    let mut request = delay_request(book);
    request.title = "Fig. 7: influence of the reflex delay τ".into();
    let chart = gain_chart(&request)?;
    book.delays = chart.branches;
    Ok(chart.spec)
}

/// Fig. 8: Fig. 7 zoomed at the Bogdanov-Takens points.
fn fig08(book: &mut Book) -> Result<ChartSpec, AnalysisError> {
    let mut request = delay_request(book);
    request.title = "Fig. 8: zoom at the BT points: kv_min grows with τ".into();
    request.window = Some(((0.0, 60.0), (-1.0, 5.0)));
    Ok(gain_chart(&request)?.spec)
}

/// Fig. 9: the fold gain kp_min against the co-contraction u, and the u where it is 0.
fn fig09(book: &mut Book) -> Result<ChartSpec, AnalysisError> {
    let us: Vec<f64> = (1..=50).map(|i| 0.01 * i as f64).collect();
    let (fold_u, u_zero) = fold_versus_u(&book.base, &us)?;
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
    fig9.markers.push(Marker { x: u_zero, y: 0.0, shape: MarkerShape::Circle, color: Colour::Palette(1), text: Some(format!(" u = {u_zero:.3}")), legend: None });
    book.u_kp_min_zero = Some(u_zero);
    Ok(fig9)
}

/// Fig. 10: one Hopf curve per co-contraction level.
fn fig10(book: &mut Book) -> Result<ChartSpec, AnalysisError> {
    let mut request = GainChartRequest::new(book.base.clone());
    request.us = vec![0.1, 0.2, 0.3, 0.4];
    request.regions = false;
    request.title = "Fig. 10: influence of co-contraction u (τ = 50 ms)".into();
    let chart = gain_chart(&request)?;
    book.cocontraction = chart.branches;
    Ok(chart.spec)
}

/// Fig. 11: the fold gain against force feedback kf, with u fixed (solid) and re-adapted
/// to keep the co-contraction (dashed).
fn fig11(book: &mut Book) -> Result<ChartSpec, AnalysisError> {
    let base = &book.base;
    let kfs: Vec<f64> = (-10..=10).map(|i| 1e-5 * i as f64).collect();
    let mut fixed = Vec::new();
    let mut adapted = Vec::new();
    for &kf in &kfs {
        fixed.push((kf, ReflexLoop::new(&Params { kf, ..base.clone() })?.fold_kp()?));
        let u = u_for_constant_cocontraction(base, kf)?;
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
    Ok(fig11)
}

/// Fig. 12: Hopf curves per kf at constant u (solid) and with u re-adapted (dashed).
fn fig12(book: &mut Book) -> Result<ChartSpec, AnalysisError> {
    let base = &book.base;
    let mut curves = Vec::new();
    for (i, kf) in [-1e-5, 0.0, 1e-5].into_iter().enumerate() {
        curves.push(CurveRequest { params: Params { kf, ..base.clone() }, label: format!("kf = {kf:.0e}"), color: i, dashed: false });
        if kf != 0.0 {
            let u = u_for_constant_cocontraction(base, kf)?;
            curves.push(CurveRequest {
                params: Params { kf, u, ..base.clone() },
                label: format!("kf = {kf:.0e}, u = {u:.4}"),
                color: i,
                dashed: true,
            });
        }
    }
    let chart = gain_chart_of(&curves, false, None, "Fig. 12: influence of force feedback (dashed: u re-adapted)")?;
    book.force_feedback = chart
        .branches
        .iter()
        .zip(&curves)
        .map(|(b, c)| ForceFeedbackBranch { u_adapted: c.dashed, branch: b.clone() })
        .collect();
    Ok(chart.spec)
}

/// Fig. 13: the gains for perturbed stance (stiffness 9-12 N.m/deg, damping ratio 0.6-0.8).
fn fig13(book: &mut Book) -> Result<ChartSpec, AnalysisError> {
    Ok(book.stiffness()?.2.clone())
}

/// Fig. 14: Fig. 13 zoomed on the perturbed-stance gains.
fn fig14(book: &mut Book) -> Result<ChartSpec, AnalysisError> {
    Ok(book.stiffness()?.3.clone())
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


fn save(dir: &Path, name: &str, spec: &ChartSpec, written: &mut Vec<PathBuf>) -> Result<(), AnalysisError> {
    let svg = dir.join(format!("{name}.svg"));
    spec.write_svg(&svg)?;
    let csv = dir.join(format!("{name}.csv"));
    std::fs::write(&csv, spec.to_csv()).map_err(|e| AnalysisError::Chart(format!("cannot write {}: {e}", csv.display())))?;
    written.push(svg);
    written.push(csv);
    Ok(())
}
