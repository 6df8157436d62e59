//! The figure model shared by the run report (`results.rs`) and the sweep
//! report (`sweep_report.rs`).
//!
//! A [`Figure`] is data: panels with axes, series, reference lines
//! ([`HLine`]) and bands. [`Figure::layout`] resolves it to geometry —
//! axis ranges, ticks and their labels, where every rule lies (or that it
//! is off the axis), the legend's boxes — and both writers consume that one
//! layout: [`Figure::svg`] draws it with `plotters` primitives (SVG backend;
//! text is SVG `<text>` laid out by the viewer, so no font files are read),
//! [`Figure::vega_lite`] writes the same series as a Vega-Lite spec. Tests
//! read the layout, so what they check is what is drawn.
//!
//! Rules the drawing keeps:
//! - a rule (a limit, μ) is drawn at its value; a rule outside the axis
//!   range is not drawn as a line but as an arrow at the edge it lies
//!   beyond, labelled with its value;
//! - log axes have gridlines at their labelled ticks only (decades, or
//!   1-2-5 within a decade when the range is narrower), labels distinct;
//! - an integer axis is ticked at integers; named categories (`never`,
//!   `diverged`) are ticks of their own;
//! - legends lie below the plotting area, never over data, and draw each
//!   entry with the series' own line style and marker;
//! - colours come from the Okabe–Ito palette; limits use vermillion, which
//!   no method or unnamed series uses.

use anyhow::Result;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde_json::{json, Value};

/// Largest figure width, px (a figure wider than the report's column
/// would be shrunk and its labels made unreadable).
pub const FIGURE_WIDTH: u32 = 900;

/// Widest figure drawn (three panels side by side), px.
pub const WIDE_FIGURE_WIDTH: u32 = 1200;

/// Height of a panel's plotting area, px.
const PLOT_HEIGHT: f64 = 250.0;
/// Space above the plotting area (panel title), px.
const TOP: f64 = 30.0;
/// Space left of the plotting area (tick labels, axis title), px.
const LEFT: f64 = 66.0;
/// Space right of the plotting area, px.
const RIGHT: f64 = 16.0;
/// Space below the plotting area (tick labels, axis title), px.
const BOTTOM: f64 = 46.0;
/// Height of one legend row, px.
const LEGEND_ROW: f64 = 18.0;
/// Height of the figure's title, px.
const TITLE: f64 = 34.0;
/// Estimated width of one character of 12 px sans-serif text, px (no
/// font metrics are read; this errs wide so entries never collide).
const CHAR_W: f64 = 7.0;

/// Most points of one series written into a Vega-Lite spec (per-sample
/// series are thinned by a constant stride; the SVG keeps every point).
pub const MAX_VEGA_POINTS: usize = 200;

/// The Okabe–Ito colour-blind-safe palette (Okabe & Ito 2008), whole
/// (orange is listed although nothing draws with it: next to vermillion it
/// reads as a limit).
pub mod okabe_ito {
    use plotters::style::RGBColor;
    /// Black.
    pub const BLACK: RGBColor = RGBColor(0x00, 0x00, 0x00);
    /// Orange.
    pub const ORANGE: RGBColor = RGBColor(0xE6, 0x9F, 0x00);
    /// Sky blue.
    pub const SKY_BLUE: RGBColor = RGBColor(0x56, 0xB4, 0xE9);
    /// Bluish green.
    pub const GREEN: RGBColor = RGBColor(0x00, 0x9E, 0x73);
    /// Yellow.
    pub const YELLOW: RGBColor = RGBColor(0xF0, 0xE4, 0x42);
    /// Blue.
    pub const BLUE: RGBColor = RGBColor(0x00, 0x72, 0xB2);
    /// Vermillion: reserved for limits.
    pub const VERMILLION: RGBColor = RGBColor(0xD5, 0x5E, 0x00);
    /// Reddish purple.
    pub const PURPLE: RGBColor = RGBColor(0xCC, 0x79, 0xA7);
    /// The neutral grey used with the palette.
    pub const GREY: RGBColor = RGBColor(0x99, 0x99, 0x99);
}

/// The colour of every limit (link limits, desired-trajectory limits):
/// vermillion, which no method and no unnamed series uses.
pub const LIMIT: RGBColor = okabe_ito::VERMILLION;

/// Black: references (y_d, μ, ratio 1) and markers of stopped or stalled runs.
pub const INK: RGBColor = okabe_ito::BLACK;

/// The colour of a method, by its name (`standard`, `bea`, `coilc`,
/// `coilc_braking`; another name gets sky blue). Orange is left out: next
/// to vermillion (limits) it reads as a limit.
pub fn color(m: &str) -> RGBColor {
    match m {
        "standard" => okabe_ito::GREY,
        "bea" => okabe_ito::BLUE,
        "coilc" => okabe_ito::GREEN,
        "coilc_braking" => okabe_ito::PURPLE,
        _ => okabe_ito::SKY_BLUE,
    }
}

/// Colours of series drawn without one (trials, δ values), in order —
/// never vermillion (limits), orange (too near it) or black (references).
const PALETTE: [RGBColor; 6] = [
    okabe_ito::SKY_BLUE,
    okabe_ito::BLUE,
    okabe_ito::GREEN,
    okabe_ito::PURPLE,
    okabe_ito::GREY,
    okabe_ito::YELLOW,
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
    /// Vertical bars from 0, `width` x units wide, centred at each x.
    Bars,
}

/// A marker's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// A filled disc.
    Disc,
    /// An open ring, larger than a disc (drawn over a point it marks).
    Ring,
    /// A diagonal cross.
    Cross,
}

/// One named series of `(x, y)` points.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend entry (also the series' name in the Vega-Lite spec).
    pub name: String,
    /// The points, in drawing order.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: Style,
    color: Option<RGBColor>,
    /// Drawn dashed (lines only), in the plot and in the legend.
    pub dashed: bool,
    /// The marker of a markers style.
    pub shape: Shape,
    /// A bar's width, x units.
    pub bar_width: f64,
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
            shape: Shape::Disc,
            bar_width: 0.8,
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

    /// The marker shape.
    pub fn shape(mut self, s: Shape) -> Self {
        self.shape = s;
        self
    }

    /// A bar width in x units (bars only).
    pub fn bar_width(mut self, w: f64) -> Self {
        self.bar_width = w;
        self
    }
}

/// A horizontal reference line at `y` (a limit, μ); an empty label has no
/// legend entry.
#[derive(Debug, Clone)]
pub struct HLine {
    /// Its value, y units.
    pub y: f64,
    /// Legend entry and off-axis label.
    pub label: String,
    color: RGBColor,
    /// Drawn dashed.
    pub dashed: bool,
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
    /// Legend entry.
    pub label: String,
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

/// One axis: its title, scale, fixed range and named category ticks.
#[derive(Debug, Clone, Default)]
struct Axis {
    label: String,
    log: bool,
    integer: bool,
    range: Option<(f64, f64)>,
    categories: Vec<(f64, String)>,
    numeric_max: Option<f64>,
}

/// One chart panel: title, axes, series, reference lines, bands.
#[derive(Debug, Clone)]
pub struct Panel {
    title: String,
    x: Axis,
    y: Axis,
    series: Vec<Series>,
    hlines: Vec<HLine>,
    bands: Vec<Band>,
    reach: f64,
}

impl Panel {
    /// An empty panel with linear axes fitted to its data.
    pub fn new(title: impl Into<String>, x: impl Into<String>, y: impl Into<String>) -> Self {
        Self {
            title: title.into(),
            x: Axis {
                label: x.into(),
                ..Axis::default()
            },
            y: Axis {
                label: y.into(),
                ..Axis::default()
            },
            series: Vec::new(),
            hlines: Vec::new(),
            bands: Vec::new(),
            reach: f64::INFINITY,
        }
    }

    /// A log10 y axis (non-positive values are not drawn).
    pub fn log_y(mut self) -> Self {
        self.y.log = true;
        self
    }

    /// Integer ticks on x (trials, scenarios).
    pub fn integer_x(mut self) -> Self {
        self.x.integer = true;
        self
    }

    /// Integer ticks on y (counts, trials).
    pub fn integer_y(mut self) -> Self {
        self.y.integer = true;
        self
    }

    /// A named tick on x at `at` (replaces the numeric ticks near it).
    pub fn x_category(mut self, at: f64, name: impl Into<String>) -> Self {
        self.x.categories.push((at, name.into()));
        self
    }

    /// A named tick on y at `at`.
    pub fn y_category(mut self, at: f64, name: impl Into<String>) -> Self {
        self.y.categories.push((at, name.into()));
        self
    }

    /// Numeric x ticks only up to `v` (beyond it sit the categories).
    pub fn x_ticks_upto(mut self, v: f64) -> Self {
        self.x.numeric_max = Some(v);
        self
    }

    /// Numeric y ticks only up to `v`.
    pub fn y_ticks_upto(mut self, v: f64) -> Self {
        self.y.numeric_max = Some(v);
        self
    }

    /// A fixed x range.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x.range = Some((lo, hi));
        self
    }

    /// A fixed y range (rules outside it are drawn as edge arrows).
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y.range = Some((lo, hi));
        self
    }

    /// Rules farther than `fraction` × the data's y span beyond the data
    /// do not stretch the y axis (they are drawn as edge arrows), so a far
    /// limit does not squash the curves to a line. Default: every rule
    /// stretches it.
    pub fn rule_reach(mut self, fraction: f64) -> Self {
        self.reach = fraction;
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

    /// The series' colours, resolved (unnamed ones from the palette, in order).
    fn colors(&self) -> Vec<RGBColor> {
        let mut next = 0;
        self.series
            .iter()
            .map(|s| {
                s.color.unwrap_or_else(|| {
                    next += 1;
                    PALETTE[(next - 1) % PALETTE.len()]
                })
            })
            .collect()
    }

    /// The data extent on x and y, each `(lo, hi)` (infinite when empty).
    fn extent(&self) -> ((f64, f64), (f64, f64)) {
        let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
        let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
        let log = self.y.log;
        let add = |r: &mut (f64, f64), v: f64, pos: bool| {
            if v.is_finite() && (!pos || v > 0.0) {
                r.0 = r.0.min(v);
                r.1 = r.1.max(v);
            }
        };
        for s in &self.series {
            for &(x, y) in &s.points {
                if s.style == Style::Bars {
                    add(&mut xs, x - s.bar_width / 2.0, false);
                    add(&mut xs, x + s.bar_width / 2.0, false);
                    add(&mut ys, 0.0, log);
                } else {
                    add(&mut xs, x, false);
                }
                add(&mut ys, y, log);
            }
        }
        for b in &self.bands {
            for &(x, y) in &b.center {
                add(&mut xs, x, false);
                add(&mut ys, y - b.half, log);
                add(&mut ys, y + b.half, log);
            }
        }
        for (v, _) in &self.x.categories {
            add(&mut xs, *v, false);
        }
        for (v, _) in &self.y.categories {
            add(&mut ys, *v, log);
        }
        (xs, ys)
    }

    /// The axis ranges: fixed where given, else the data (and the rules
    /// within reach) with a margin (multiplicative on a log axis).
    fn ranges(&self) -> ((f64, f64), (f64, f64)) {
        let (xs, mut ys) = self.extent();
        if self.y.range.is_none() {
            let span = if ys.0.is_finite() {
                if self.y.log {
                    (ys.1 / ys.0).log10()
                } else {
                    ys.1 - ys.0
                }
            } else {
                0.0
            };
            for h in &self.hlines {
                if !h.y.is_finite() || (self.y.log && h.y <= 0.0) {
                    continue;
                }
                if !ys.0.is_finite() {
                    ys = (h.y, h.y);
                    continue;
                }
                let beyond = if self.y.log {
                    (ys.0 / h.y).log10().max((h.y / ys.1).log10())
                } else {
                    (ys.0 - h.y).max(h.y - ys.1)
                };
                if beyond <= self.reach * span || span == 0.0 {
                    ys = (ys.0.min(h.y), ys.1.max(h.y));
                }
            }
        }
        let x = self
            .x
            .range
            .unwrap_or_else(|| pad(xs, false, self.x.integer));
        let y = self.y.range.unwrap_or_else(|| pad(ys, self.y.log, false));
        (x, y)
    }
}

/// `r` with a margin: 3 % of the span (at least ½ on an integer axis), a
/// factor 1.3 on a log axis; a default range when `r` is empty.
fn pad(r: (f64, f64), log: bool, integer: bool) -> (f64, f64) {
    let (a, b) = r;
    if !a.is_finite() {
        return if log { (1e-3, 1.0) } else { (0.0, 1.0) };
    }
    if log {
        return if b > a {
            (a / 1.3, b * 1.3)
        } else {
            (a / 10.0, a * 10.0)
        };
    }
    let d = if b > a {
        0.04 * (b - a)
    } else {
        a.abs().max(1e-3) * 0.1
    };
    let d = if integer { d.max(0.5) } else { d };
    (a - d, b + d)
}

/// An axis tick: its value and label.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// Where, axis units.
    pub value: f64,
    /// What it says.
    pub label: String,
    /// Whether it is a named category (not a number).
    pub category: bool,
}

/// A resolved axis: range, pixel span, ticks.
#[derive(Debug, Clone)]
pub struct AxisLayout {
    /// Axis title.
    pub label: String,
    /// Range shown, axis units.
    pub lo: f64,
    /// Range shown, axis units.
    pub hi: f64,
    /// Log10 scale.
    pub log: bool,
    /// Pixel of `lo` and of `hi`.
    pub px: (f64, f64),
    /// The labelled ticks (gridlines are drawn at these only).
    pub ticks: Vec<Tick>,
}

impl AxisLayout {
    /// The pixel of value `v` (`None` for a non-positive value on a log axis).
    pub fn map(&self, v: f64) -> Option<f64> {
        let f = if self.log {
            if v <= 0.0 || !v.is_finite() {
                return None;
            }
            (v.log10() - self.lo.log10()) / (self.hi.log10() - self.lo.log10())
        } else {
            (v - self.lo) / (self.hi - self.lo)
        };
        f.is_finite()
            .then_some(self.px.0 + f * (self.px.1 - self.px.0))
    }

    /// The value at pixel `p` (the inverse of [`AxisLayout::map`]).
    pub fn unmap(&self, p: f64) -> f64 {
        let f = (p - self.px.0) / (self.px.1 - self.px.0);
        if self.log {
            10f64.powf(self.lo.log10() + f * (self.hi.log10() - self.lo.log10()))
        } else {
            self.lo + f * (self.hi - self.lo)
        }
    }

    /// Whether `v` lies within the range shown.
    pub fn contains(&self, v: f64) -> bool {
        v >= self.lo.min(self.hi) && v <= self.hi.max(self.lo)
    }
}

/// A pixel rectangle, `x0 ≤ x1`, `y0 ≤ y1` (y grows downwards).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rect {
    /// Left.
    pub x0: f64,
    /// Top.
    pub y0: f64,
    /// Right.
    pub x1: f64,
    /// Bottom.
    pub y1: f64,
}

impl Rect {
    /// Whether the two rectangles share interior area.
    pub fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// Whether `(x, y)` lies inside (borders included).
    pub fn contains(&self, x: f64, y: f64) -> bool {
        x >= self.x0 && x <= self.x1 && y >= self.y0 && y <= self.y1
    }
}

/// Where a rule is drawn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Placement {
    /// A line at this pixel row, which maps back to the rule's value.
    At(f64),
    /// Below the axis range: an arrow at the bottom edge with the value.
    Below,
    /// Above the axis range: an arrow at the top edge with the value.
    Above,
}

/// A resolved rule.
#[derive(Debug, Clone)]
pub struct RuleLayout {
    /// Its value, y units.
    pub value: f64,
    /// Its label.
    pub label: String,
    /// Where it is drawn.
    pub place: Placement,
    color: RGBColor,
    dashed: bool,
}

/// A legend entry's glyph.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Glyph {
    /// A line segment (dashed or solid), with the series' marker if any.
    Line {
        /// Dashed, as the line is.
        dashed: bool,
        /// The marker drawn on it.
        marker: Option<Shape>,
    },
    /// A marker alone.
    Marker(Shape),
    /// A filled swatch (bands, bars).
    Swatch,
    /// An arrow: a rule beyond the axis, below it (`down`) or above.
    Arrow {
        /// Points down (the rule lies below the axis).
        down: bool,
    },
}

/// One legend entry and the box it occupies.
#[derive(Debug, Clone)]
pub struct LegendItem {
    /// Its text.
    pub label: String,
    /// Its glyph.
    pub glyph: Glyph,
    /// Where, px.
    pub rect: Rect,
    color: RGBColor,
}

/// One resolved panel.
#[derive(Debug, Clone)]
pub struct PanelLayout {
    /// Panel title.
    pub title: String,
    /// The panel's area, px.
    pub area: Rect,
    /// The plotting area, px.
    pub plot: Rect,
    /// The x axis.
    pub x: AxisLayout,
    /// The y axis.
    pub y: AxisLayout,
    /// Every rule.
    pub rules: Vec<RuleLayout>,
    /// Legend entries.
    pub legend: Vec<LegendItem>,
    /// The legend's box (all entries), when there are any.
    pub legend_box: Option<Rect>,
    /// Every drawn data point (markers, line vertices, bar tops) inside
    /// the plotting area, px.
    pub points: Vec<(f64, f64)>,
}

/// A resolved figure.
#[derive(Debug, Clone)]
pub struct FigureLayout {
    /// Width, px.
    pub width: u32,
    /// Height, px.
    pub height: u32,
    /// The panels, in order.
    pub panels: Vec<PanelLayout>,
}

/// A figure: panels in rows of `columns` under a title, with its file
/// stem and report caption.
#[derive(Debug, Clone)]
pub struct Figure {
    /// File name without extension (`STEM.svg`, `STEM.vl.json`).
    pub stem: String,
    /// Title drawn above the panels.
    pub title: String,
    /// Caption in the report.
    pub caption: String,
    /// The panels.
    pub panels: Vec<Panel>,
    columns: usize,
    width: u32,
}

impl Figure {
    /// A figure of `panels` in rows of `columns`, `width` px wide (at most
    /// [`WIDE_FIGURE_WIDTH`]).
    pub fn new(
        stem: impl Into<String>,
        title: impl Into<String>,
        caption: impl Into<String>,
        panels: Vec<Panel>,
        columns: usize,
        width: u32,
    ) -> Self {
        Self {
            stem: stem.into(),
            title: title.into(),
            caption: caption.into(),
            columns: columns.clamp(1, panels.len().max(1)),
            panels,
            width: width.min(WIDE_FIGURE_WIDTH),
        }
    }

    /// Resolves every panel's geometry.
    pub fn layout(&self) -> FigureLayout {
        let w = self.width as f64 / self.columns as f64;
        let legends: Vec<Vec<(String, Glyph, RGBColor)>> =
            self.panels.iter().map(legend_entries).collect();
        let mut panels = Vec::new();
        let mut top = TITLE;
        for (row, chunk) in legends.chunks(self.columns).enumerate() {
            let rows = chunk.iter().map(|e| flow(e, w - LEFT).1).max().unwrap_or(0);
            let h = TOP + PLOT_HEIGHT + BOTTOM + rows as f64 * LEGEND_ROW + 8.0;
            for (c, entries) in chunk.iter().enumerate() {
                let i = row * self.columns + c;
                let area = Rect {
                    x0: c as f64 * w,
                    y0: top,
                    x1: (c + 1) as f64 * w,
                    y1: top + h,
                };
                panels.push(panel_layout(&self.panels[i], area, entries));
            }
            top += h;
        }
        FigureLayout {
            width: self.width,
            height: top.ceil() as u32,
            panels,
        }
    }

    /// The figure as SVG text.
    pub fn svg(&self) -> Result<String> {
        let l = self.layout();
        let mut s = String::new();
        {
            let root = SVGBackend::with_string(&mut s, (l.width, l.height)).into_drawing_area();
            root.fill(&WHITE).map_err(err)?;
            root.draw(&Text::new(
                self.title.clone(),
                (l.width as i32 / 2, 10),
                font(18, INK).pos(Pos::new(HPos::Center, VPos::Top)),
            ))
            .map_err(err)?;
            for (p, pl) in self.panels.iter().zip(&l.panels) {
                draw_panel(&root, p, pl)?;
            }
            root.present().map_err(err)?;
        }
        Ok(s)
    }

    /// The figure as a Vega-Lite v5 spec: one layered chart per panel
    /// (concatenated in the same columns), data inline, the axis ranges,
    /// ticks and rule placements of [`Figure::layout`].
    pub fn vega_lite(&self) -> Value {
        let l = self.layout();
        let charts: Vec<Value> = self
            .panels
            .iter()
            .zip(&l.panels)
            .map(|(p, pl)| vega_panel(p, pl, self.width as f64 / self.columns as f64))
            .collect();
        json!({
            "$schema": "https://vega.github.io/schema/vega-lite/v5.json",
            "title": self.title,
            "description": self.caption,
            "columns": self.columns,
            "concat": charts,
        })
    }
}

/// The legend entries of a panel: bands, series, labelled rules.
fn legend_entries(p: &Panel) -> Vec<(String, Glyph, RGBColor)> {
    let mut v = Vec::new();
    for b in &p.bands {
        v.push((b.label.clone(), Glyph::Swatch, INK));
    }
    for (s, c) in p.series.iter().zip(p.colors()) {
        let g = match s.style {
            Style::Line => Glyph::Line {
                dashed: s.dashed,
                marker: None,
            },
            Style::LineMarkers => Glyph::Line {
                dashed: s.dashed,
                marker: Some(s.shape),
            },
            Style::Markers => Glyph::Marker(s.shape),
            Style::Bars => Glyph::Swatch,
        };
        v.push((s.name.clone(), g, c));
    }
    // A rule's name is its label, or the last label before it (the
    // second of a pair of limits has none); a line in range is listed
    // once per name, each rule beyond the axis with its value.
    let (_, (lo, hi)) = p.ranges();
    let mut name = String::new();
    let mut listed: Vec<String> = Vec::new();
    for h in &p.hlines {
        if !h.label.is_empty() {
            name = h.label.clone();
        }
        if name.is_empty() {
            continue;
        }
        let off = if p.y.log && h.y <= 0.0 || h.y < lo {
            Some(true)
        } else if h.y > hi {
            Some(false)
        } else {
            None
        };
        match off {
            None if !listed.contains(&name) => {
                listed.push(name.clone());
                v.push((
                    name.clone(),
                    Glyph::Line {
                        dashed: h.dashed,
                        marker: None,
                    },
                    h.color,
                ));
            }
            None => {}
            Some(below) => v.push((
                format!(
                    "{name} at {} ({} the axis)",
                    short(h.y),
                    if below { "below" } else { "above" }
                ),
                Glyph::Arrow { down: below },
                h.color,
            )),
        }
    }
    v
}

/// Entry boxes (relative to the legend's origin) flowed into rows of at
/// most `width` px, and the number of rows.
fn flow(entries: &[(String, Glyph, RGBColor)], width: f64) -> (Vec<Rect>, usize) {
    let mut rects = Vec::new();
    let (mut x, mut row) = (0.0, 0usize);
    for (label, _, _) in entries {
        let w = 30.0 + CHAR_W * label.chars().count() as f64 + 12.0;
        if x > 0.0 && x + w > width {
            x = 0.0;
            row += 1;
        }
        rects.push(Rect {
            x0: x,
            y0: row as f64 * LEGEND_ROW,
            x1: x + w,
            y1: (row + 1) as f64 * LEGEND_ROW,
        });
        x += w;
    }
    let rows = if entries.is_empty() { 0 } else { row + 1 };
    (rects, rows)
}

fn panel_layout(p: &Panel, area: Rect, entries: &[(String, Glyph, RGBColor)]) -> PanelLayout {
    let plot = Rect {
        x0: area.x0 + LEFT,
        y0: area.y0 + TOP,
        x1: area.x1 - RIGHT,
        y1: area.y0 + TOP + PLOT_HEIGHT,
    };
    let ((x0, x1), (y0, y1)) = p.ranges();
    let x = axis_layout(&p.x, x0, x1, (plot.x0, plot.x1));
    let y = axis_layout(&p.y, y0, y1, (plot.y1, plot.y0));
    let rules = p
        .hlines
        .iter()
        .map(|h| {
            let place = if y.contains(h.y) {
                y.map(h.y).map_or(Placement::Below, Placement::At)
            } else if h.y < y.lo {
                Placement::Below
            } else {
                Placement::Above
            };
            RuleLayout {
                value: h.y,
                label: h.label.clone(),
                place,
                color: h.color,
                dashed: h.dashed,
            }
        })
        .collect();
    let (rects, _) = flow(entries, plot.x1 - area.x0 - 8.0);
    let ox = area.x0 + 8.0;
    let oy = plot.y1 + BOTTOM;
    let legend: Vec<LegendItem> = entries
        .iter()
        .zip(rects)
        .map(|((label, glyph, color), r)| LegendItem {
            label: label.clone(),
            glyph: *glyph,
            rect: Rect {
                x0: r.x0 + ox,
                y0: r.y0 + oy,
                x1: r.x1 + ox,
                y1: r.y1 + oy,
            },
            color: *color,
        })
        .collect();
    let legend_box = legend.iter().map(|i| i.rect).reduce(|a, b| Rect {
        x0: a.x0.min(b.x0),
        y0: a.y0.min(b.y0),
        x1: a.x1.max(b.x1),
        y1: a.y1.max(b.y1),
    });
    let mut points = Vec::new();
    for s in &p.series {
        for &(vx, vy) in &s.points {
            if let (Some(px), Some(py)) = (x.map(vx), y.map(vy)) {
                if plot.contains(px, py) {
                    points.push((px, py));
                }
            }
        }
    }
    PanelLayout {
        title: p.title.clone(),
        area,
        plot,
        x,
        y,
        rules,
        legend,
        legend_box,
        points,
    }
}

/// A number as a short label: shortest round-trip text, an exponent for
/// very small or large magnitudes, `0` for ±0.
fn num_label(v: f64, decimals: usize) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let t = format!("{v:e}");
        return t;
    }
    let t = format!("{v:.decimals$}");
    if t.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        "0".into()
    } else {
        t
    }
}

/// The ticks of an axis over `[lo, hi]`, `px` pixels long.
fn ticks(a: &Axis, lo: f64, hi: f64, px: f64) -> Vec<Tick> {
    let mut t: Vec<Tick> = Vec::new();
    if a.log {
        let (k0, k1) = (lo.log10().ceil() as i32, hi.log10().floor() as i32);
        let decades: Vec<i32> = (k0..=k1).collect();
        // Fewer than three decades: 1-2-5 in each; a range inside one
        // decade octave (0.04 … 0.17) gets every digit, so it has labels.
        let within = |ms: &[u32]| {
            (lo.log10().floor() as i32..=hi.log10().ceil() as i32)
                .flat_map(|k| ms.iter().map(move |m| f64::from(*m) * 10f64.powi(k)))
                .filter(|v| *v >= lo && *v <= hi)
                .count()
        };
        let mantissas: &[u32] = if decades.len() >= 3 {
            &[1]
        } else if within(&[1, 2, 5]) >= 3 {
            &[1, 2, 5]
        } else {
            &[1, 2, 3, 4, 5, 6, 7, 8, 9]
        };
        let step = decades.len().div_ceil(8).max(1);
        for k in (lo.log10().floor() as i32)..=(hi.log10().ceil() as i32) {
            if decades.len() >= 3 && (k - k0).rem_euclid(step as i32) != 0 {
                continue;
            }
            for m in mantissas {
                // Parsed from text: the nearest double to m·10^k, so the
                // label is the decimal itself.
                let v: f64 = format!("{m}e{k}").parse().unwrap_or(f64::NAN);
                if v >= lo && v <= hi {
                    // Shortest round-trip text: "0.001", "10", "1e-12".
                    let label = if (1e-4..1e5).contains(&v) {
                        format!("{v}")
                    } else {
                        format!("{v:e}")
                    };
                    t.push(Tick {
                        value: v,
                        label,
                        category: false,
                    });
                }
            }
        }
    } else {
        let span = (hi - lo).abs().max(f64::MIN_POSITIVE);
        // About six labels; an integer axis one per 45 px, at most 12 (its
        // step is rounded up to 1, 2, 5, … so it rarely gets that many).
        let raw = span
            / if a.integer {
                (px / 45.0).clamp(2.0, 12.0)
            } else {
                6.0
            };
        let mag = 10f64.powf(raw.log10().floor());
        let mut step = [1.0, 2.0, 5.0, 10.0]
            .iter()
            .map(|m| m * mag)
            .find(|s| *s >= raw)
            .unwrap_or(10.0 * mag);
        if a.integer {
            step = step.max(1.0).round();
        }
        let decimals = if a.integer {
            0
        } else {
            (-step.log10().floor()).max(0.0) as usize
        };
        let mut k = (lo / step).ceil();
        while k * step <= hi + 1e-9 * step {
            let v = k * step;
            let near_category = a
                .categories
                .iter()
                .any(|(c, _)| (c - v).abs() < 0.6 * step && (c - v).abs() < 1.0);
            if !near_category && a.numeric_max.is_none_or(|m| v <= m) {
                t.push(Tick {
                    value: if v == 0.0 { 0.0 } else { v },
                    label: num_label(v, decimals),
                    category: false,
                });
            }
            k += 1.0;
        }
    }
    for (v, name) in &a.categories {
        if *v >= lo && *v <= hi {
            t.push(Tick {
                value: *v,
                label: name.clone(),
                category: true,
            });
        }
    }
    t.sort_by(|a, b| a.value.total_cmp(&b.value));
    t
}

fn axis_layout(a: &Axis, lo: f64, hi: f64, px: (f64, f64)) -> AxisLayout {
    AxisLayout {
        label: a.label.clone(),
        lo,
        hi,
        log: a.log,
        px,
        ticks: ticks(a, lo, hi, (px.1 - px.0).abs()),
    }
}

fn font(size: u32, c: RGBColor) -> TextStyle<'static> {
    ("sans-serif", size).into_font().color(&c)
}

fn pt(x: f64, y: f64) -> (i32, i32) {
    (x.round() as i32, y.round() as i32)
}

/// The part of segment `a`–`b` inside `r` (Liang–Barsky), if any.
fn clip(a: (f64, f64), b: (f64, f64), r: &Rect) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - r.x0),
        (dx, r.x1 - a.0),
        (-dy, a.1 - r.y0),
        (dy, r.y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

/// A polyline through `pts` (px), clipped to `r`, solid or dashed.
fn polyline(area: &Area, pts: &[(f64, f64)], r: &Rect, st: ShapeStyle, dashed: bool) -> Result<()> {
    // Consecutive clipped segments are joined into runs, so a dashed line
    // keeps its pattern and the SVG stays small.
    let mut run: Vec<(i32, i32)> = Vec::new();
    let flush = |run: &mut Vec<(i32, i32)>| -> Result<()> {
        if run.len() >= 2 {
            if dashed {
                area.draw(&DashedPathElement::new(run.clone(), 6, 4, st))
                    .map_err(err)?;
            } else {
                area.draw(&PathElement::new(run.clone(), st)).map_err(err)?;
            }
        }
        run.clear();
        Ok(())
    };
    for w in pts.windows(2) {
        match clip(w[0], w[1], r) {
            Some((a, b)) => {
                let (pa, pb) = (pt(a.0, a.1), pt(b.0, b.1));
                if run.last() != Some(&pa) {
                    flush(&mut run)?;
                    run.push(pa);
                }
                run.push(pb);
            }
            None => flush(&mut run)?,
        }
    }
    flush(&mut run)
}

fn marker(area: &Area, at: (f64, f64), shape: Shape, c: RGBColor, small: bool) -> Result<()> {
    let p = pt(at.0, at.1);
    match shape {
        Shape::Disc => area
            .draw(&Circle::new(p, if small { 3 } else { 4 }, c.filled()))
            .map_err(err),
        Shape::Ring => area
            .draw(&Circle::new(p, 6, c.stroke_width(2)))
            .map_err(err),
        Shape::Cross => {
            let d = 5;
            area.draw(&PathElement::new(
                vec![(p.0 - d, p.1 - d), (p.0 + d, p.1 + d)],
                c.stroke_width(2),
            ))
            .map_err(err)?;
            area.draw(&PathElement::new(
                vec![(p.0 - d, p.1 + d), (p.0 + d, p.1 - d)],
                c.stroke_width(2),
            ))
            .map_err(err)
        }
    }
}

/// The frame, gridlines at the ticks, tick labels and axis titles.
fn draw_axes(area: &Area, pl: &PanelLayout) -> Result<()> {
    let r = &pl.plot;
    let grid = RGBColor(0xDD, 0xDD, 0xDD).stroke_width(1);
    for t in &pl.y.ticks {
        let Some(y) = pl.y.map(t.value) else { continue };
        area.draw(&PathElement::new(vec![pt(r.x0, y), pt(r.x1, y)], grid))
            .map_err(err)?;
        area.draw(&Text::new(
            t.label.clone(),
            pt(r.x0 - 6.0, y),
            font(12, INK).pos(Pos::new(HPos::Right, VPos::Center)),
        ))
        .map_err(err)?;
    }
    for t in &pl.x.ticks {
        let Some(x) = pl.x.map(t.value) else { continue };
        area.draw(&PathElement::new(vec![pt(x, r.y0), pt(x, r.y1)], grid))
            .map_err(err)?;
        area.draw(&Text::new(
            t.label.clone(),
            pt(x, r.y1 + 5.0),
            font(12, INK).pos(Pos::new(HPos::Center, VPos::Top)),
        ))
        .map_err(err)?;
    }
    area.draw(&Rectangle::new(
        [pt(r.x0, r.y0), pt(r.x1, r.y1)],
        RGBColor(0x66, 0x66, 0x66).stroke_width(1),
    ))
    .map_err(err)?;
    area.draw(&Text::new(
        pl.x.label.clone(),
        pt((r.x0 + r.x1) / 2.0, r.y1 + 24.0),
        font(13, INK).pos(Pos::new(HPos::Center, VPos::Top)),
    ))
    .map_err(err)?;
    area.draw(&Text::new(
        pl.y.label.clone(),
        pt(pl.area.x0 + 12.0, (r.y0 + r.y1) / 2.0),
        font(13, INK)
            .pos(Pos::new(HPos::Center, VPos::Center))
            .transform(FontTransform::Rotate270),
    ))
    .map_err(err)?;
    area.draw(&Text::new(
        pl.title.clone(),
        pt((r.x0 + r.x1) / 2.0, pl.area.y0 + 8.0),
        font(15, INK).pos(Pos::new(HPos::Center, VPos::Top)),
    ))
    .map_err(err)
}

fn draw_panel(area: &Area, p: &Panel, pl: &PanelLayout) -> Result<()> {
    let r = &pl.plot;
    draw_axes(area, pl)?;
    let px = |(x, y): (f64, f64)| Some((pl.x.map(x)?, pl.y.map(y)?));
    for b in &p.bands {
        let mut pts: Vec<(i32, i32)> = Vec::new();
        let up = b.center.iter().map(|&(x, y)| (x, y + b.half));
        let down = b.center.iter().rev().map(|&(x, y)| (x, y - b.half));
        for q in up.chain(down).filter_map(px) {
            pts.push(pt(q.0.clamp(r.x0, r.x1), q.1.clamp(r.y0, r.y1)));
        }
        area.draw(&Polygon::new(pts, INK.mix(0.10).filled()))
            .map_err(err)?;
    }
    for (s, c) in p.series.iter().zip(p.colors()) {
        let pts: Vec<(f64, f64)> = s.points.iter().copied().filter_map(px).collect();
        let st = c.stroke_width(2);
        match s.style {
            Style::Line | Style::LineMarkers => polyline(area, &pts, r, st, s.dashed)?,
            Style::Bars => {
                let base = pl.y.map(0.0).unwrap_or(r.y1).clamp(r.y0, r.y1);
                for &(x, y) in &s.points {
                    let (Some(a), Some(b), Some(top)) = (
                        pl.x.map(x - s.bar_width / 2.0),
                        pl.x.map(x + s.bar_width / 2.0),
                        pl.y.map(y),
                    ) else {
                        continue;
                    };
                    if y > 0.0 {
                        area.draw(&Rectangle::new(
                            [pt(a, top.clamp(r.y0, r.y1)), pt(b, base)],
                            c.filled(),
                        ))
                        .map_err(err)?;
                    }
                }
            }
            Style::Markers => {}
        }
        if matches!(s.style, Style::Markers | Style::LineMarkers) {
            for q in pts.iter().filter(|q| r.contains(q.0, q.1)) {
                marker(area, *q, s.shape, c, s.style == Style::LineMarkers)?;
            }
        }
    }
    for rl in &pl.rules {
        let st = rl.color.stroke_width(2);
        match rl.place {
            Placement::At(y) => polyline(area, &[(r.x0, y), (r.x1, y)], r, st, rl.dashed)?,
            Placement::Below | Placement::Above => off_axis(area, pl, rl)?,
        }
    }
    for it in &pl.legend {
        legend_item(area, it)?;
    }
    Ok(())
}

/// A filled arrow head 12 px tall centred at `(x, y)`.
fn arrow(area: &Area, x: f64, y: f64, down: bool, c: RGBColor) -> Result<()> {
    let (tip, base) = if down {
        (y + 6.0, y - 6.0)
    } else {
        (y - 6.0, y + 6.0)
    };
    area.draw(&Polygon::new(
        vec![pt(x - 5.0, base), pt(x + 5.0, base), pt(x, tip)],
        c.filled(),
    ))
    .map_err(err)
}

/// A rule beyond the axis: an arrow in the margin right of the plot at
/// the edge it lies beyond, pointing away (its value is in the legend).
fn off_axis(area: &Area, pl: &PanelLayout, rl: &RuleLayout) -> Result<()> {
    let r = &pl.plot;
    let below = rl.place == Placement::Below;
    let y = if below { r.y1 - 6.0 } else { r.y0 + 6.0 };
    arrow(area, r.x1 + 8.0, y, below, rl.color)
}

/// A value in at most 4 significant digits.
fn short(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let d = (3 - v.abs().log10().floor() as i32).clamp(0, 10) as usize;
    let t = format!("{v:.d$}");
    if t.contains('.') {
        t.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        t
    }
}

fn legend_item(area: &Area, it: &LegendItem) -> Result<()> {
    let r = &it.rect;
    let y = (r.y0 + r.y1) / 2.0;
    let (a, b) = (r.x0, r.x0 + 24.0);
    let st = it.color.stroke_width(2);
    match it.glyph {
        Glyph::Line { dashed, marker: m } => {
            if dashed {
                area.draw(&DashedPathElement::new(vec![pt(a, y), pt(b, y)], 6, 4, st))
                    .map_err(err)?;
            } else {
                area.draw(&PathElement::new(vec![pt(a, y), pt(b, y)], st))
                    .map_err(err)?;
            }
            if let Some(s) = m {
                marker(area, ((a + b) / 2.0, y), s, it.color, true)?;
            }
        }
        Glyph::Marker(s) => marker(area, ((a + b) / 2.0, y), s, it.color, false)?,
        Glyph::Arrow { down } => arrow(area, (a + b) / 2.0, y, down, it.color)?,
        Glyph::Swatch => {
            let fill = if it.color == INK {
                INK.mix(0.10).filled()
            } else {
                it.color.filled()
            };
            area.draw(&Rectangle::new([pt(a, y - 5.0), pt(b, y + 5.0)], fill))
                .map_err(err)?;
        }
    }
    area.draw(&Text::new(
        it.label.clone(),
        pt(b + 6.0, y),
        font(12, INK).pos(Pos::new(HPos::Left, VPos::Center)),
    ))
    .map_err(err)
}

fn hex(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

/// At most [`MAX_VEGA_POINTS`] of `pts`: every `stride`-th and the last.
fn thin(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    if pts.len() <= MAX_VEGA_POINTS {
        return pts.to_vec();
    }
    let stride = pts.len().div_ceil(MAX_VEGA_POINTS - 1);
    let mut v: Vec<(f64, f64)> = pts.iter().step_by(stride).copied().collect();
    if let Some(l) = pts.last() {
        if v.last() != Some(l) {
            v.push(*l);
        }
    }
    v
}

fn vega_axis(a: &AxisLayout) -> Value {
    let mut scale = json!({ "domain": [a.lo, a.hi], "nice": false, "zero": false });
    if a.log {
        scale["type"] = json!("log");
    }
    let mut axis = json!({
        "title": a.label,
        "values": a.ticks.iter().map(|t| t.value).collect::<Vec<_>>(),
        "grid": true,
    });
    // Named categories keep their names; numbers are labelled as drawn.
    let expr: String = a
        .ticks
        .iter()
        .map(|t| {
            format!(
                "datum.value === {} ? {} : ",
                t.value,
                Value::String(t.label.clone())
            )
        })
        .collect::<String>()
        + "datum.label";
    axis["labelExpr"] = json!(expr);
    json!({ "scale": scale, "axis": axis })
}

fn vega_panel(p: &Panel, pl: &PanelLayout, width: f64) -> Value {
    let ax = vega_axis(&pl.x);
    let ay = vega_axis(&pl.y);
    let enc = |xf: &str, yf: &str| {
        json!({
            "x": { "field": xf, "type": "quantitative", "scale": ax["scale"], "axis": ax["axis"] },
            "y": { "field": yf, "type": "quantitative", "scale": ay["scale"], "axis": ay["axis"] },
        })
    };
    let names: Vec<String> = legend_entries(p).iter().map(|e| e.0.clone()).collect();
    let colors: Vec<String> = legend_entries(p).iter().map(|e| hex(e.2)).collect();
    let legend_color = |name: &str| {
        json!({ "datum": name, "type": "nominal", "title": null,
            "scale": { "domain": names, "range": colors },
            "legend": { "orient": "bottom", "columns": 3 } })
    };
    let mut layers = Vec::new();
    for b in &p.bands {
        let values: Vec<Value> = thin(&b.center)
            .iter()
            .map(|&(x, y)| json!({ "x": x, "lo": y - b.half, "hi": y + b.half }))
            .collect();
        let mut e = enc("x", "lo");
        e["y2"] = json!({ "field": "hi" });
        e["color"] = legend_color(&b.label);
        layers.push(json!({
            "data": { "values": values },
            "mark": { "type": "area", "opacity": 0.12, "clip": true },
            "encoding": e,
        }));
    }
    for s in &p.series {
        let values: Vec<Value> = thin(&s.points)
            .iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .map(|&(x, y)| json!({ "series": s.name, "x": x, "y": y }))
            .collect();
        let mut mark = match s.style {
            Style::Line => json!({ "type": "line" }),
            Style::LineMarkers => json!({ "type": "line", "point": true }),
            Style::Markers => json!({
                "type": "point",
                "shape": match s.shape { Shape::Cross => "cross", _ => "circle" },
                "filled": s.shape == Shape::Disc,
                "size": if s.shape == Shape::Ring { 120 } else { 40 },
            }),
            Style::Bars => json!({ "type": "rect" }),
        };
        mark["clip"] = json!(true);
        if s.dashed {
            mark["strokeDash"] = json!([6, 4]);
        }
        let mut e = enc("x", "y");
        if s.style == Style::Bars {
            // A bar is the rectangle x ± w/2, 0 … y.
            let values: Vec<Value> = s
                .points
                .iter()
                .map(|&(x, y)| json!({ "series": s.name, "x": x - s.bar_width / 2.0, "x2": x + s.bar_width / 2.0, "y": 0.0, "y2": y }))
                .collect();
            e["x2"] = json!({ "field": "x2" });
            e["y2"] = json!({ "field": "y2" });
            e["color"] = legend_color(&s.name);
            layers.push(json!({ "data": { "values": values }, "mark": mark, "encoding": e }));
            continue;
        }
        e["color"] = legend_color(&s.name);
        layers.push(json!({ "data": { "values": values }, "mark": mark, "encoding": e }));
    }
    for rl in &pl.rules {
        match rl.place {
            Placement::At(_) => {
                let mut mark = json!({ "type": "rule", "color": hex(rl.color) });
                if rl.dashed {
                    mark["strokeDash"] = json!([6, 4]);
                }
                let mut e = json!({ "y": { "datum": rl.value, "type": "quantitative", "scale": ay["scale"] } });
                if !rl.label.is_empty() {
                    e["color"] = legend_color(&rl.label);
                }
                layers.push(json!({ "mark": mark, "encoding": e, "description": rl.label }));
            }
            Placement::Below | Placement::Above => {
                let below = rl.place == Placement::Below;
                let edge = if below { pl.y.lo } else { pl.y.hi };
                layers.push(json!({
                    "mark": { "type": "text", "align": "right", "dy": if below { -8 } else { 8 },
                              "color": hex(rl.color) },
                    "encoding": {
                        "x": { "datum": pl.x.hi, "type": "quantitative", "scale": ax["scale"] },
                        "y": { "datum": edge, "type": "quantitative", "scale": ay["scale"] },
                        "text": { "value": format!("{} {} at {} ({} the axis)", if below { "↓" } else { "↑" }, if rl.label.is_empty() { "limit" } else { &rl.label }, short(rl.value), if below { "below" } else { "above" }) },
                    },
                    "description": format!("off-scale rule {} at {}", rl.label, rl.value),
                }));
            }
        }
    }
    json!({
        "title": p.title,
        "width": (width - LEFT - RIGHT).round(),
        "height": PLOT_HEIGHT,
        "layer": layers,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig(panels: Vec<Panel>) -> Figure {
        Figure::new("t", "title", "caption", panels, 2, FIGURE_WIDTH)
    }

    /// The paper run's Fig. 5 case: curves between 0.2 and 0.6 rad, a
    /// limit at −1.5 rad far below, another at 0.7 rad just above.
    fn zoomed() -> Panel {
        let pts: Vec<(f64, f64)> = (0..=100)
            .map(|k| (k as f64 * 0.032, 0.4 + 0.2 * (k as f64 * 0.1).sin()))
            .collect();
        Panel::new("coilc", "t (s)", "q5 (rad)")
            .series(Series::new("trial 0", pts, Style::Line))
            .hline(HLine::new(-1.5, "link limits", LIMIT, false))
            .hline(HLine::new(0.7, "", LIMIT, false))
            .rule_reach(0.5)
    }

    #[test]
    fn every_limit_lies_at_its_value_or_is_flagged_off_axis() {
        for p in [
            zoomed(),
            zoomed().y_range(0.1, 0.65),
            zoomed().rule_reach(f64::INFINITY),
        ] {
            let l = fig(vec![p]).layout();
            let pl = &l.panels[0];
            for r in &pl.rules {
                match r.place {
                    Placement::At(px) => {
                        assert!(pl.y.contains(r.value), "{r:?}");
                        let back = pl.y.unmap(px);
                        assert!((back - r.value).abs() <= 1e-9, "{back} {r:?}");
                    }
                    Placement::Below => assert!(r.value < pl.y.lo, "{r:?} {}", pl.y.lo),
                    Placement::Above => assert!(r.value > pl.y.hi, "{r:?} {}", pl.y.hi),
                }
            }
        }
        // The far limit does not stretch the zoomed axis; the near one does.
        let l = fig(vec![zoomed()]).layout();
        let pl = &l.panels[0];
        assert_eq!(pl.rules[0].place, Placement::Below);
        assert!(matches!(pl.rules[1].place, Placement::At(_)));
        let svg = fig(vec![zoomed()]).svg().unwrap();
        assert!(
            svg.contains("link limits at -1.5 (below the axis)"),
            "{svg}"
        );
        assert!(pl
            .legend
            .iter()
            .any(|i| i.glyph == Glyph::Arrow { down: true }));
    }

    #[test]
    fn log_axes_have_distinct_decimal_labels_at_major_ticks_only() {
        for (lo, hi) in [
            (1e-4, 2.0),
            (0.05, 0.3),
            (0.02, 0.12),
            (0.04, 0.17),
            (1e-12, 10.0),
        ] {
            let p = Panel::new("p", "trial", "e (rad)")
                .log_y()
                .series(Series::new("a", vec![(0.0, lo), (1.0, hi)], Style::Line));
            let l = fig(vec![p]).layout();
            let t = &l.panels[0].y.ticks;
            assert!(t.len() >= 3, "{lo} {hi}: {t:?}");
            let mut labels: Vec<&str> = t.iter().map(|t| t.label.as_str()).collect();
            labels.sort();
            labels.dedup();
            assert_eq!(labels.len(), t.len(), "{t:?}");
            for x in t {
                let v: f64 = x.label.parse().unwrap();
                assert!((v - x.value).abs() <= 1e-12 * x.value, "{x:?}");
                let m = x.value / 10f64.powf(x.value.log10().floor());
                assert!((m - m.round()).abs() < 1e-9, "{x:?}");
            }
        }
    }

    #[test]
    fn integer_axes_are_ticked_at_integers() {
        for n in [3usize, 12, 25, 60, 400] {
            let pts: Vec<(f64, f64)> = (0..n).map(|k| (k as f64, (k % 7) as f64)).collect();
            let p = Panel::new("p", "trial", "count")
                .integer_x()
                .integer_y()
                .x_category(n as f64, "never")
                .series(Series::new("a", pts, Style::Bars));
            let l = fig(vec![p]).layout();
            for t in l.panels[0].x.ticks.iter().chain(&l.panels[0].y.ticks) {
                if t.category {
                    assert_eq!(t.label, "never");
                } else {
                    let v: i64 = t.label.parse().unwrap_or_else(|_| panic!("{t:?}"));
                    assert_eq!(v as f64, t.value, "{t:?}");
                }
            }
            assert!(l.panels[0].x.ticks.iter().any(|t| t.label == "never"));
        }
    }

    #[test]
    fn legends_lie_outside_the_plot_and_cover_no_data_point() {
        let many: Vec<Series> = (0..9)
            .map(|i| {
                Series::new(
                    format!("a rather long series name {i}"),
                    (0..50).map(|k| (k as f64, (k * i) as f64)).collect(),
                    Style::LineMarkers,
                )
            })
            .collect();
        let mut p = Panel::new("p", "x", "y");
        for s in many {
            p = p.series(s);
        }
        let l = fig(vec![p.clone(), p]).layout();
        for pl in &l.panels {
            let b = pl.legend_box.unwrap();
            assert!(!b.overlaps(&pl.plot), "{b:?} {:?}", pl.plot);
            assert!(pl.area.contains(b.x0, b.y0) && pl.area.contains(b.x1, b.y1));
            assert_eq!(pl.legend.len(), 9);
            for it in &pl.legend {
                for q in &pl.points {
                    assert!(!it.rect.contains(q.0, q.1));
                }
                for o in &pl.legend {
                    assert!(std::ptr::eq(it, o) || !it.rect.overlaps(&o.rect));
                }
            }
        }
    }

    #[test]
    fn a_dashed_series_is_dashed_in_the_legend_too() {
        let p = Panel::new("p", "x", "y")
            .series(Series::new("y_d", vec![(0.0, 0.0), (1.0, 1.0)], Style::Line).dashed())
            .hline(HLine::new(0.5, "μ", INK, true));
        let l = fig(vec![p]).layout();
        for it in &l.panels[0].legend {
            assert_eq!(
                it.glyph,
                Glyph::Line {
                    dashed: true,
                    marker: None
                }
            );
        }
    }

    #[test]
    fn the_vega_lite_spec_parses_and_carries_every_series_thinned() {
        let long: Vec<(f64, f64)> = (0..5000)
            .map(|k| (k as f64 * 1e-3, 0.3 + 1e-5 * k as f64))
            .collect();
        let p = zoomed().series(Series::new("long", long, Style::Line).color(color("bea")));
        let f = fig(vec![p.clone(), p]);
        let text = serde_json::to_string(&f.vega_lite()).unwrap();
        let v: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["concat"].as_array().unwrap().len(), 2);
        for (chart, panel) in v["concat"].as_array().unwrap().iter().zip(&f.panels) {
            let mut names: Vec<String> = Vec::new();
            for layer in chart["layer"].as_array().unwrap() {
                for row in layer["data"]["values"].as_array().into_iter().flatten() {
                    if let Some(s) = row["series"].as_str() {
                        if !names.iter().any(|n| n == s) {
                            names.push(s.to_string());
                        }
                    }
                }
                let n = layer["data"]["values"].as_array().map_or(0, |a| a.len());
                assert!(n <= MAX_VEGA_POINTS, "{n}");
            }
            let want: Vec<String> = panel.series.iter().map(|s| s.name.clone()).collect();
            assert_eq!(names, want);
            assert!(text.contains("off-scale rule link limits at -1.5"));
        }
    }

    #[test]
    fn clipping_keeps_segments_inside() {
        let r = Rect {
            x0: 0.0,
            y0: 0.0,
            x1: 10.0,
            y1: 10.0,
        };
        let (a, b) = clip((-5.0, 5.0), (15.0, 5.0), &r).unwrap();
        assert_eq!((a, b), ((0.0, 5.0), (10.0, 5.0)));
        assert!(clip((-5.0, -5.0), (-1.0, 20.0), &r).is_none());
    }
}
