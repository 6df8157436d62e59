//! Plotting helpers shared by the run report (`results.rs`) and the sweep
//! report (`sweep_report.rs`): the method colours, the error mapping and a
//! small panel description drawn by `plotters` (SVG backend; text is SVG
//! `<text>` laid out by the viewer, so no font files are read).

use anyhow::Result;
use plotters::coord::Shift;
use plotters::prelude::*;

/// Largest figure width, px (a figure wider than the report's column
/// would be shrunk and its labels made unreadable).
pub const FIGURE_WIDTH: u32 = 900;

/// Widest figure drawn (three panels side by side), px.
pub const WIDE_FIGURE_WIDTH: u32 = 1200;

/// Height of one row of panels, px.
const PANEL_HEIGHT: u32 = 380;

/// Red of a violated limit or a stalled run.
pub const STALL: RGBColor = RGBColor(0xCC, 0x00, 0x00);

/// Green of the desired-trajectory limits.
pub const GREEN: RGBColor = RGBColor(0x00, 0x9E, 0x73);

/// The colour of a method, by its name (`standard`, `bea`, `coilc`, other).
pub fn color(m: &str) -> RGBColor {
    match m {
        "standard" => RGBColor(0x7f, 0x7f, 0x7f),
        "bea" => RGBColor(0x00, 0x72, 0xB2),
        "coilc" => RGBColor(0xD5, 0x5E, 0x00),
        _ => GREEN,
    }
}

/// Colours of series drawn without one (trials, δ values), in order.
const PALETTE: [RGBColor; 8] = [
    RGBColor(0x00, 0x72, 0xB2),
    RGBColor(0xD5, 0x5E, 0x00),
    RGBColor(0x00, 0x9E, 0x73),
    RGBColor(0xCC, 0x79, 0xA7),
    RGBColor(0xE6, 0x9F, 0x00),
    RGBColor(0x56, 0xB4, 0xE9),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0xF0, 0xE4, 0x42),
];

/// Maps a `plotters` drawing error to an error that says what failed.
pub fn err<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow::anyhow!("drawing a figure: {e:?}")
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A polyline.
    Line,
    /// Markers only.
    Markers,
    /// A polyline with a marker on every point.
    LineMarkers,
}

/// One named series of `(x, y)` points.
#[derive(Debug, Clone)]
pub struct Series {
    name: String,
    points: Vec<(f64, f64)>,
    style: Style,
    color: Option<RGBColor>,
    dashed: bool,
}

impl Series {
    /// A series drawn in `style`; its name is the legend entry.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Self {
            name: name.into(),
            points,
            style,
            color: None,
            dashed: false,
        }
    }

    /// Its colour (default: the next palette colour).
    pub fn color(mut self, c: RGBColor) -> Self {
        self.color = Some(c);
        self
    }

    /// Drawn dashed (lines only).
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }
}

/// A horizontal reference line at `y`; an empty label has no legend entry.
#[derive(Debug, Clone)]
pub struct HLine {
    y: f64,
    label: String,
    color: RGBColor,
    dashed: bool,
}

impl HLine {
    /// A line at `y` in `color`, dashed or solid.
    pub fn new(y: f64, label: impl Into<String>, color: RGBColor, dashed: bool) -> Self {
        Self {
            y,
            label: label.into(),
            color,
            dashed,
        }
    }
}

/// A shaded band between `center − half` and `center + half`.
#[derive(Debug, Clone)]
pub struct Band {
    label: String,
    center: Vec<(f64, f64)>,
    half: f64,
}

impl Band {
    /// The tube `center ± half` (`half` in the y unit).
    pub fn tube(label: impl Into<String>, center: &[(f64, f64)], half: f64) -> Self {
        Self {
            label: label.into(),
            center: center.to_vec(),
            half,
        }
    }
}

/// One chart panel: title, axis labels, series, reference lines, bands.
#[derive(Debug, Clone)]
pub struct Panel {
    title: String,
    x_label: String,
    y_label: String,
    log_y: bool,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    series: Vec<Series>,
    hlines: Vec<HLine>,
    bands: Vec<Band>,
}

impl Panel {
    /// An empty panel with linear axes fitted to its data.
    pub fn new(title: impl Into<String>, x: impl Into<String>, y: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            x_label: x.into(),
            y_label: y.into(),
            log_y: false,
            x_range: None,
            y_range: None,
            series: Vec::new(),
            hlines: Vec::new(),
            bands: Vec::new(),
        }
    }

    /// A log10 y axis (every y must be positive).
    pub fn log_y(mut self) -> Self {
        self.log_y = true;
        self
    }

    /// A fixed x range.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    /// A fixed y range.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Adds a series.
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Adds a reference line.
    pub fn hline(mut self, h: HLine) -> Self {
        self.hlines.push(h);
        self
    }

    /// Adds a band.
    pub fn band(mut self, b: Band) -> Self {
        self.bands.push(b);
        self
    }

    /// The data extent `(x lo, x hi, y lo, y hi)`, with the fixed ranges
    /// where given and a margin otherwise (multiplicative on a log axis).
    fn ranges(&self) -> (f64, f64, f64, f64) {
        let mut xs: Vec<f64> = Vec::new();
        let mut ys: Vec<f64> = Vec::new();
        for s in &self.series {
            for p in &s.points {
                xs.push(p.0);
                ys.push(p.1);
            }
        }
        for b in &self.bands {
            for p in &b.center {
                xs.push(p.0);
                ys.push(p.1 - b.half);
                ys.push(p.1 + b.half);
            }
        }
        for h in &self.hlines {
            ys.push(h.y);
        }
        let fin = |v: &[f64], pos: bool| {
            v.iter()
                .copied()
                .filter(|x| x.is_finite() && (!pos || *x > 0.0))
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                })
        };
        let (x0, x1) = self.x_range.unwrap_or_else(|| {
            let (a, b) = fin(&xs, false);
            if !a.is_finite() {
                (0.0, 1.0)
            } else if b > a {
                (a - 0.03 * (b - a), b + 0.03 * (b - a))
            } else {
                (a - 0.5, a + 0.5)
            }
        });
        let (y0, y1) = self.y_range.unwrap_or_else(|| {
            let (a, b) = fin(&ys, self.log_y);
            if !a.is_finite() {
                if self.log_y {
                    (1e-3, 1.0)
                } else {
                    (0.0, 1.0)
                }
            } else if self.log_y {
                if b > a {
                    (a / 1.5, b * 1.5)
                } else {
                    (a / 10.0, a * 10.0)
                }
            } else if b > a {
                (a - 0.05 * (b - a), b + 0.05 * (b - a))
            } else {
                let d = a.abs().max(1e-3) * 0.1;
                (a - d, a + d)
            }
        });
        (x0, x1, y0, y1)
    }

    fn draw(&self, area: &DrawingArea<SVGBackend<'_>, Shift>) -> Result<()> {
        let (x0, x1, y0, y1) = self.ranges();
        let mut b = ChartBuilder::on(area);
        b.caption(self.title.as_str(), ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(40)
            .y_label_area_size(60);
        // The two axis kinds have different coordinate types, so the body
        // is written once as a macro and expanded for each.
        macro_rules! body {
            ($ch:expr) => {{
                let mut ch = $ch;
                ch.configure_mesh()
                    .x_desc(self.x_label.as_str())
                    .y_desc(self.y_label.as_str())
                    .draw()
                    .map_err(err)?;
                for band in &self.bands {
                    let c = RGBColor(0x00, 0x72, 0xB2);
                    let mut pts: Vec<(f64, f64)> =
                        band.center.iter().map(|p| (p.0, p.1 + band.half)).collect();
                    pts.extend(band.center.iter().rev().map(|p| (p.0, p.1 - band.half)));
                    ch.draw_series(std::iter::once(Polygon::new(pts, c.mix(0.15).filled())))
                        .map_err(err)?
                        .label(band.label.as_str())
                        .legend(move |(x, y)| {
                            Rectangle::new([(x, y - 5), (x + 20, y + 5)], c.mix(0.15).filled())
                        });
                }
                let mut next = 0;
                for s in &self.series {
                    let c = s.color.unwrap_or_else(|| {
                        next += 1;
                        PALETTE[(next - 1) % PALETTE.len()]
                    });
                    let st = c.stroke_width(2);
                    let line = matches!(s.style, Style::Line | Style::LineMarkers);
                    let marks = matches!(s.style, Style::Markers | Style::LineMarkers);
                    let dashed = s.dashed;
                    if line && dashed {
                        ch.draw_series(DashedLineSeries::new(s.points.clone(), 6, 4, st))
                            .map_err(err)?
                            .label(s.name.as_str())
                            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 8, y)], st));
                    } else if line {
                        ch.draw_series(LineSeries::new(s.points.clone(), st))
                            .map_err(err)?
                            .label(s.name.as_str())
                            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], st));
                    }
                    if marks {
                        let r = if line { 3 } else { 5 };
                        let a = ch
                            .draw_series(s.points.iter().map(|&p| {
                                EmptyElement::at(p)
                                    + Circle::new((0, 0), r, if line { c.filled() } else { st })
                            }))
                            .map_err(err)?;
                        if !line {
                            a.label(s.name.as_str())
                                .legend(move |(x, y)| Circle::new((x + 10, y), r, st));
                        }
                    }
                }
                for h in &self.hlines {
                    let st = h.color.stroke_width(1);
                    let pts = vec![(x0, h.y), (x1, h.y)];
                    let a = if h.dashed {
                        ch.draw_series(DashedLineSeries::new(pts, 6, 4, st))
                            .map_err(err)?
                    } else {
                        ch.draw_series(LineSeries::new(pts, st)).map_err(err)?
                    };
                    if !h.label.is_empty() {
                        a.label(h.label.as_str())
                            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], st));
                    }
                }
                ch.configure_series_labels()
                    .background_style(WHITE.mix(0.9))
                    .border_style(BLACK)
                    .label_font(("sans-serif", 12))
                    .draw()
                    .map_err(err)?;
            }};
        }
        if self.log_y {
            body!(b
                .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                .map_err(err)?);
        } else {
            body!(b.build_cartesian_2d(x0..x1, y0..y1).map_err(err)?);
        }
        Ok(())
    }
}

/// A figure of `panels` in rows of `columns`, under `title`, `width` px
/// wide (at most [`WIDE_FIGURE_WIDTH`]).
pub fn render_panels(title: &str, panels: &[Panel], columns: usize, width: u32) -> Result<String> {
    let columns = columns.clamp(1, panels.len().max(1));
    let rows = panels.len().div_ceil(columns).max(1);
    let width = width.min(WIDE_FIGURE_WIDTH);
    let height = 40 + rows as u32 * PANEL_HEIGHT;
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let root = root.titled(title, ("sans-serif", 18)).map_err(err)?;
        let areas = root.split_evenly((rows, columns));
        for (p, a) in panels.iter().zip(&areas) {
            p.draw(a)?;
        }
        root.present().map_err(err)?;
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_log_axis_range_is_positive_and_holds_the_positive_data() {
        let p = Panel::new("t", "trial", "e (rad)")
            .log_y()
            .series(Series::new(
                "a",
                vec![(0.0, 0.0), (1.0, 1e-3), (2.0, 2.0)],
                Style::Line,
            ))
            .hline(HLine::new(0.065, "μ", BLACK, true));
        let (x0, x1, y0, y1) = p.ranges();
        assert!(x0 < 0.0 && x1 > 2.0, "{x0} {x1}");
        assert!(y0 > 0.0 && y0 < 1e-3 && y1 > 2.0, "{y0} {y1}");
    }

    #[test]
    fn a_figure_is_clamped_to_the_widest_width_and_names_its_labels() {
        let p = Panel::new("panel", "trial", "S_l (s)").series(
            Series::new("coilc", vec![(0.0, 1.0), (1.0, 2.0)], Style::LineMarkers)
                .color(color("coilc")),
        );
        let s = render_panels("Fig.", &[p.clone(), p], 2, 5000).unwrap();
        let head = &s[..s.find('>').unwrap()];
        assert!(
            head.contains(&format!("width=\"{WIDE_FIGURE_WIDTH}\"")),
            "{head}"
        );
        for t in ["trial", "S_l (s)", "coilc", "Fig."] {
            assert!(s.contains(t), "{t}");
        }
    }
}
