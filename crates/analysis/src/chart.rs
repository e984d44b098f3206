//! A small chart description and its SVG rendering (plotters, SVG backend only), plus CSV
//! of the same series, so that every figure is one data structure rendered two ways.

//! The description and its CSV are always built; the SVG rendering only with the `charts`
//! feature (without it `to_svg` says so), so that a door that draws its own plots (the
//! Python module, with matplotlib) takes the figures' data without plotters.

use crate::AnalysisError;
#[cfg(feature = "charts")]
use plotters::prelude::*;
#[cfg(feature = "charts")]
use plotters::series::DashedLineSeries;
#[cfg(feature = "charts")]
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Colours of successive series (colour-blind safe, Okabe-Ito).
#[cfg(feature = "charts")]
pub const PALETTE: [RGBColor; 7] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(86, 180, 233),
    RGBColor(230, 159, 0),
    RGBColor(0, 0, 0),
];

/// Fill colours: regions I-IV (light), then a darker grey for highlighted areas (Fig. 13).
#[cfg(feature = "charts")]
pub const REGION_FILL: [RGBColor; 5] = [
    RGBColor(250, 215, 215),
    RGBColor(250, 235, 215),
    RGBColor(215, 240, 215),
    RGBColor(215, 225, 250),
    RGBColor(160, 160, 160),
];

#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    /// Index into [`PALETTE`].
    pub color: usize,
    pub dashed: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MarkerShape {
    Circle,
    Square,
    Triangle,
    Cross,
    /// A hollow circle.
    Ring,
}

/// The colour of a marker.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Colour {
    /// Index into [`PALETTE`].
    Palette(usize),
    /// A position on a blue (0) to red (1) ramp, e.g. a frequency between the chart's
    /// lowest and highest.
    Ramp(f64),
    /// A light grey for points without a value.
    Grey,
}

#[derive(Clone, Debug)]
pub struct Marker {
    pub x: f64,
    pub y: f64,
    pub shape: MarkerShape,
    pub color: Colour,
    /// Text next to the marker.
    pub text: Option<String>,
    /// Legend entry (once per distinct label).
    pub legend: Option<String>,
}

/// A filled rectangle (region shading), `fill` an index into [`REGION_FILL`].
#[derive(Clone, Copy, Debug)]
pub struct Shade {
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
    pub fill: usize,
}

#[derive(Clone, Debug)]
pub struct TextLabel {
    pub x: f64,
    pub y: f64,
    pub text: String,
}

#[derive(Clone, Debug, Default)]
pub struct ChartSpec {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x_range: (f64, f64),
    pub y_range: (f64, f64),
    pub series: Vec<Series>,
    pub markers: Vec<Marker>,
    pub shades: Vec<Shade>,
    pub labels: Vec<TextLabel>,
    /// Extra legend-only lines (e.g. what the shading means).
    pub notes: Vec<String>,
}

#[cfg(feature = "charts")]
fn chart_error(e: impl std::fmt::Display) -> AnalysisError {
    AnalysisError::Chart(e.to_string())
}

impl ChartSpec {
    /// Drops non-finite points (so a chart never shows a NaN) and checks the ranges.
    fn check(&self) -> Result<(), AnalysisError> {
        let ok = |(a, b): (f64, f64)| a.is_finite() && b.is_finite() && b > a;
        if !ok(self.x_range) || !ok(self.y_range) {
            return Err(AnalysisError::Chart(format!(
                "chart `{}` has an empty or non-finite range x {:?}, y {:?}",
                self.title, self.x_range, self.y_range
            )));
        }
        Ok(())
    }

    /// The SVG document.
    #[cfg(not(feature = "charts"))]
    pub fn to_svg(&self) -> Result<String, AnalysisError> {
        self.check()?;
        Err(AnalysisError::Chart(format!("chart `{}`: reflex-analysis was built without its `charts` feature (plotters), so it draws no SVG; its data is in to_csv", self.title)))
    }

    /// The SVG document.
    #[cfg(feature = "charts")]
    pub fn to_svg(&self) -> Result<String, AnalysisError> {
        self.check()?;
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (900, 640)).into_drawing_area();
            self.draw(&root)?;
            root.present().map_err(chart_error)?;
        }
        Ok(svg)
    }

    /// Several charts stacked in one SVG document, each `panel_height` pixels high.
    #[cfg(feature = "charts")]
    pub fn stacked_svg(panels: &[ChartSpec], panel_height: u32) -> Result<String, AnalysisError> {
        for panel in panels {
            panel.check()?;
        }
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, (900, panel_height * panels.len().max(1) as u32)).into_drawing_area();
            for (panel, area) in panels.iter().zip(root.split_evenly((panels.len().max(1), 1))) {
                panel.draw(&area)?;
            }
            root.present().map_err(chart_error)?;
        }
        Ok(svg)
    }

    /// Several charts stacked in one SVG document.
    #[cfg(not(feature = "charts"))]
    pub fn stacked_svg(panels: &[ChartSpec], _panel_height: u32) -> Result<String, AnalysisError> {
        match panels.first() {
            Some(panel) => panel.to_svg(),
            None => Err(AnalysisError::Chart("no chart to draw".into())),
        }
    }

    /// Writes the SVG to `path`.
    pub fn write_svg(&self, path: &std::path::Path) -> Result<(), AnalysisError> {
        let svg = self.to_svg()?;
        std::fs::write(path, svg).map_err(|e| AnalysisError::Chart(format!("cannot write {}: {e}", path.display())))
    }

    /// Every series as CSV: `series,x,y` with a header naming the axes.
    pub fn to_csv(&self) -> String {
        let mut out = format!("series,{},{}\n", csv_field(&self.x_label), csv_field(&self.y_label));
        for s in &self.series {
            for (x, y) in s.points.iter().filter(|(x, y)| x.is_finite() && y.is_finite()) {
                out.push_str(&format!("{},{x},{y}\n", csv_field(&s.label)));
            }
        }
        for m in &self.markers {
            let name = m.text.clone().or(m.legend.clone()).unwrap_or_else(|| "marker".into());
            out.push_str(&format!("{},{},{}\n", csv_field(&format!("point: {name}")), m.x, m.y));
        }
        out
    }

    #[cfg(feature = "charts")]
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, plotters::coord::Shift>) -> Result<(), AnalysisError>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(chart_error)?;
        let (x0, x1) = self.x_range;
        let (y0, y1) = self.y_range;
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(48)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(chart_error)?;
        for s in &self.shades {
            let fill = REGION_FILL[s.fill % REGION_FILL.len()];
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(s.x0.max(x0), s.y0.max(y0)), (s.x1.min(x1), s.y1.min(y1))],
                    fill.filled(),
                )))
                .map_err(chart_error)?;
        }
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .axis_desc_style(("sans-serif", 16))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(chart_error)?;
        for s in &self.series {
            let color = PALETTE[s.color % PALETTE.len()];
            // Split at non-finite points and clip far outside the window, so that a curve
            // leaving the chart does not draw a line across it.
            let segments = split_segments(&s.points, self.x_range, self.y_range);
            let mut first = true;
            for segment in segments {
                let style = color.stroke_width(2);
                let annotated = if s.dashed {
                    chart.draw_series(DashedLineSeries::new(segment, 8, 5, style)).map_err(chart_error)?
                } else {
                    chart.draw_series(LineSeries::new(segment, style)).map_err(chart_error)?
                };
                if first && !s.label.is_empty() {
                    annotated.label(&s.label).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                }
                first = false;
            }
        }
        let mut legend_seen: Vec<String> = Vec::new();
        for m in &self.markers {
            if !(m.x.is_finite() && m.y.is_finite()) {
                continue;
            }
            let color = marker_colour(m.color);
            let shape = m.shape;
            let at = (m.x, m.y);
            let fill = color.filled();
            let annotated = match shape {
                MarkerShape::Circle => chart.draw_series(std::iter::once(Circle::new(at, 6, fill))),
                MarkerShape::Square => chart.draw_series(std::iter::once(EmptyElement::at(at) + Rectangle::new([(-5, -5), (5, 5)], fill))),
                MarkerShape::Triangle => chart.draw_series(std::iter::once(EmptyElement::at(at) + Polygon::new(vec![(0, -7), (-6, 5), (6, 5)], fill))),
                MarkerShape::Cross => chart.draw_series(std::iter::once(Cross::new(at, 6, color.stroke_width(2)))),
                MarkerShape::Ring => chart.draw_series(std::iter::once(Circle::new(at, 6, color.stroke_width(2)))),
            }
            .map_err(chart_error)?;
            if let Some(legend) = &m.legend {
                if !legend_seen.contains(legend) {
                    legend_seen.push(legend.clone());
                    let black = BLACK.filled();
                    let annotated = annotated.label(legend);
                    match shape {
                        MarkerShape::Circle => annotated.legend(move |(x, y)| Circle::new((x + 10, y), 5, black)),
                        MarkerShape::Square => annotated.legend(move |(x, y)| Rectangle::new([(x + 5, y - 5), (x + 15, y + 5)], black)),
                        MarkerShape::Triangle => annotated.legend(move |(x, y)| Polygon::new(vec![(x + 10, y - 6), (x + 4, y + 5), (x + 16, y + 5)], black)),
                        MarkerShape::Cross => annotated.legend(move |(x, y)| Cross::new((x + 10, y), 5, BLACK.stroke_width(2))),
                        MarkerShape::Ring => annotated.legend(move |(x, y)| Circle::new((x + 10, y), 5, BLACK.stroke_width(2))),
                    };
                }
            }
            if let Some(text) = &m.text {
                // Near the right edge the text goes to the left of its marker, so that it
                // is not cut off by the plotting area.
                let near_right = m.x > self.x_range.0 + 0.7 * (self.x_range.1 - self.x_range.0);
                let (text, anchor) =
                    if near_right { (format!("{} ", text.trim()), HPos::Right) } else { (text.clone(), HPos::Left) };
                chart
                    .draw_series(std::iter::once(Text::new(
                        text,
                        (m.x, m.y),
                        ("sans-serif", 13).into_font().color(&BLACK).pos(Pos::new(anchor, VPos::Bottom)),
                    )))
                    .map_err(chart_error)?;
            }
        }
        for l in &self.labels {
            chart
                .draw_series(std::iter::once(Text::new(
                    l.text.clone(),
                    (l.x, l.y),
                    ("sans-serif", 22).into_font().color(&RGBColor(60, 60, 60)).pos(Pos::new(HPos::Center, VPos::Center)),
                )))
                .map_err(chart_error)?;
        }
        let note_fill = REGION_FILL[self.shades.first().map_or(2, |s| s.fill) % REGION_FILL.len()];
        for note in &self.notes {
            chart
                .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())
                .map_err(chart_error)?
                .label(note)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 20, y + 5)], note_fill.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(chart_error)?;
        Ok(())
    }
}

#[cfg(feature = "charts")]
fn marker_colour(colour: Colour) -> RGBColor {
    match colour {
        Colour::Palette(i) => PALETTE[i % PALETTE.len()],
        Colour::Ramp(x) => {
            let x = if x.is_finite() { x.clamp(0.0, 1.0) } else { 0.5 };
            let rgb = HSLColor(0.66 * (1.0 - x), 0.85, 0.45).to_backend_color().rgb;
            RGBColor(rgb.0, rgb.1, rgb.2)
        }
        Colour::Grey => RGBColor(150, 150, 150),
    }
}

#[cfg(feature = "charts")]
fn split_segments(points: &[(f64, f64)], xr: (f64, f64), yr: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    // Points far outside (more than one window away) break the line; plotters clips the rest.
    let (wx, wy) = (xr.1 - xr.0, yr.1 - yr.0);
    let inside = |&(x, y): &(f64, f64)| {
        x.is_finite() && y.is_finite() && x > xr.0 - wx && x < xr.1 + wx && y > yr.0 - wy && y < yr.1 + wy
    };
    let mut out = Vec::new();
    let mut current = Vec::new();
    for p in points {
        if inside(p) {
            current.push(*p);
        } else if !current.is_empty() {
            out.push(std::mem::take(&mut current));
        }
    }
    if !current.is_empty() {
        out.push(current);
    }
    out
}

fn csv_field(s: &str) -> String {
    if s.contains(',') || s.contains('"') {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}
