//! Hand-written SVG line charts.
//!
//! A [`Chart`] is a description of one 2-D plot: series of `(x, y)` points,
//! optional filled [`Band`]s (e.g. a ±ε tube around the desired trajectory)
//! and horizontal reference lines ([`HLine`]). [`Chart::render`] turns it
//! into a complete standalone SVG document; [`render_panels`] lays several
//! charts out in a grid in one document, labelled (a), (b), ….
//!
//! All lengths (`width`, `height`, line widths) are SVG user units, which a
//! browser shows as CSS pixels at 100 % zoom. Data values are in whatever
//! unit the caller uses (seconds, radians, …); say which in the axis labels.

use std::error::Error;
use std::fmt::{self, Write as _};

use super::escape;

/// Default colour palette (Okabe–Ito, colour-blind friendly), in the order
/// automatic colours are handed out. Yellow is last because it is the
/// hardest to see on white. When there are more series than colours the
/// palette repeats, and repeated colours get a dotted line to stay distinct.
pub const PALETTE: [&str; 8] = [
    "#0072B2", // blue
    "#D55E00", // vermillion
    "#009E73", // bluish green
    "#CC79A7", // reddish purple
    "#E69F00", // orange
    "#56B4E9", // sky blue
    "#000000", // black
    "#F0E442", // yellow
];

const DEFAULT_WIDTH: f64 = 680.0;
/// Widest figure drawn, px.
pub const MAX_FIGURE_WIDTH: f64 = 1200.0;
const DEFAULT_HEIGHT: f64 = 420.0;
const DEFAULT_LINE_WIDTH: f64 = 1.6;
const TICK_FONT: f64 = 11.0;
const LABEL_FONT: f64 = 12.5;
const TITLE_FONT: f64 = 14.5;
const LEGEND_FONT: f64 = 11.0;
/// Average advance of a sans-serif glyph, in ems (DejaVu Sans digits are
/// ≈0.64 em, Helvetica ≈0.56 em); used to estimate text extents.
const CHAR_EM: f64 = 0.62;
const TICK_LEN: f64 = 5.0;
/// Mapped coordinates are clamped to ±this many user units so far-away
/// points cannot produce absurd numbers in the output.
const COORD_LIMIT: f64 = 1.0e5;

/// Scale of the y axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Scale {
    /// Linear axis with 1-2-5 tick steps.
    #[default]
    Linear,
    /// Base-10 logarithmic axis: ticks at powers of ten, minor ticks at
    /// 2…9 × 10ᵏ. Every plotted y value must be strictly positive.
    Log10,
}

/// How a [`Series`] is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Style {
    /// Straight segments between consecutive points.
    #[default]
    Line,
    /// A dot at each point, no connecting line.
    Markers,
    /// Segments plus a dot at each point.
    LineMarkers,
    /// Staircase: each value is held until the next point's x
    /// (zero-order hold, as for sampled control signals).
    Steps,
}

/// One named data series.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry; an empty name leaves the series out of the legend.
    pub name: String,
    /// `(x, y)` points in data units, drawn in the given order.
    pub points: Vec<(f64, f64)>,
    /// Drawing style.
    pub style: Style,
    /// Any SVG/CSS colour (`"#0072B2"`, `"tomato"`); `None` picks the next
    /// colour from [`PALETTE`].
    pub color: Option<String>,
    /// Draw the line dashed.
    pub dashed: bool,
    /// Stroke width in user units (≈ CSS px); markers are scaled from it.
    pub width: f64,
}

impl Series {
    /// A series with the given style, automatic colour, solid, default width.
    pub fn new(name: impl Into<String>, points: Vec<(f64, f64)>, style: Style) -> Self {
        Series {
            name: name.into(),
            points,
            style,
            color: None,
            dashed: false,
            width: DEFAULT_LINE_WIDTH,
        }
    }

    /// A [`Style::Line`] series.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series::new(name, points, Style::Line)
    }

    /// A [`Style::Markers`] series.
    pub fn markers(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series::new(name, points, Style::Markers)
    }

    /// A [`Style::LineMarkers`] series.
    pub fn line_markers(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series::new(name, points, Style::LineMarkers)
    }

    /// A [`Style::Steps`] series.
    pub fn steps(name: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series::new(name, points, Style::Steps)
    }

    /// A line series from separate x and y slices (zipped; extra values of
    /// the longer slice are ignored).
    pub fn from_xy(name: impl Into<String>, xs: &[f64], ys: &[f64]) -> Self {
        Series::line(name, xs.iter().copied().zip(ys.iter().copied()).collect())
    }

    /// A line series of uniformly sampled values: point `k` is
    /// `(t0 + k·dt, ys[k])`, e.g. a joint signal sampled every `dt` seconds.
    pub fn sampled(name: impl Into<String>, t0: f64, dt: f64, ys: &[f64]) -> Self {
        let pts = ys
            .iter()
            .enumerate()
            .map(|(k, &y)| (t0 + k as f64 * dt, y))
            .collect();
        Series::line(name, pts)
    }

    /// Sets an explicit colour.
    pub fn color(mut self, color: impl Into<String>) -> Self {
        self.color = Some(color.into());
        self
    }

    /// Draws the line dashed.
    pub fn dashed(mut self) -> Self {
        self.dashed = true;
        self
    }

    /// Sets the stroke width (user units).
    pub fn width(mut self, width: f64) -> Self {
        self.width = width;
        self
    }

    /// Changes the drawing style.
    pub fn style(mut self, style: Style) -> Self {
        self.style = style;
        self
    }
}

/// A horizontal reference line across the whole plot (a limit, a
/// tolerance, a converged error level, …).
#[derive(Debug, Clone, PartialEq)]
pub struct HLine {
    /// Height in y data units.
    pub y: f64,
    /// Legend entry; empty leaves it out of the legend.
    pub label: String,
    /// Dashed (`true`) or solid.
    pub dashed: bool,
    /// Colour; `None` is dark grey.
    pub color: Option<String>,
}

impl HLine {
    /// A dashed dark-grey reference line at `y`.
    pub fn new(y: f64, label: impl Into<String>) -> Self {
        HLine {
            y,
            label: label.into(),
            dashed: true,
            color: None,
        }
    }

    /// Draws the line solid instead of dashed.
    pub fn solid(mut self) -> Self {
        self.dashed = false;
        self
    }

    /// Sets an explicit colour.
    pub fn color(mut self, color: impl Into<String>) -> Self {
        self.color = Some(color.into());
        self
    }
}

/// A translucent filled region between a lower curve `y_lo(x)` and an upper
/// curve `y_hi(x)`, each given as `(x, y)` points in data units (normally
/// over the same x values, in increasing x). The region is the polygon
/// `hi` forwards then `lo` backwards.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Legend entry; empty leaves it out of the legend.
    pub label: String,
    /// Lower boundary.
    pub lo: Vec<(f64, f64)>,
    /// Upper boundary.
    pub hi: Vec<(f64, f64)>,
    /// Fill colour (drawn at 20 % opacity); `None` is grey.
    pub color: Option<String>,
}

impl Band {
    /// A band between explicit lower and upper curves.
    pub fn new(label: impl Into<String>, lo: Vec<(f64, f64)>, hi: Vec<(f64, f64)>) -> Self {
        Band {
            label: label.into(),
            lo,
            hi,
            color: None,
        }
    }

    /// A tube of half-width `eps` (y units) around `center`: the band
    /// `y - eps ≤ · ≤ y + eps`, e.g. the ±ε tolerance around a desired
    /// trajectory.
    pub fn tube(label: impl Into<String>, center: &[(f64, f64)], eps: f64) -> Self {
        Band::new(
            label,
            center.iter().map(|&(x, y)| (x, y - eps)).collect(),
            center.iter().map(|&(x, y)| (x, y + eps)).collect(),
        )
    }

    /// Sets an explicit fill colour.
    pub fn color(mut self, color: impl Into<String>) -> Self {
        self.color = Some(color.into());
        self
    }
}

/// Why a chart could not be rendered.
#[derive(Debug, Clone, PartialEq)]
pub enum ChartError {
    /// A coordinate is NaN or infinite. `element` names the offending
    /// series, band edge or reference line, e.g. `series "q1"`; `index` is
    /// the 0-based point index within it.
    NonFinite {
        /// Which element, e.g. `series "tracking error"`.
        element: String,
        /// 0-based point index within the element.
        index: usize,
        /// The point's x value.
        x: f64,
        /// The point's y value.
        y: f64,
    },
    /// A y value ≤ 0 on a [`Scale::Log10`] axis.
    NonPositiveOnLog {
        /// Which element, e.g. `series "‖e‖"`.
        element: String,
        /// 0-based point index within the element.
        index: usize,
        /// The offending y value.
        y: f64,
    },
    /// An explicit axis range is not finite, empty (`lo >= hi`), or not
    /// strictly positive on a log axis.
    InvalidRange {
        /// `"x"` or `"y"`.
        axis: &'static str,
        /// Lower limit given.
        lo: f64,
        /// Upper limit given.
        hi: f64,
    },
    /// The chart size is not finite or too small to hold a plot.
    InvalidSize {
        /// Requested width (user units).
        width: f64,
        /// Requested height (user units).
        height: f64,
    },
    /// A series line width is not finite or not positive.
    InvalidLineWidth {
        /// Which element, e.g. `series "q1"`.
        element: String,
        /// The width given.
        width: f64,
    },
    /// A panel of [`render_panels`] failed; `index` is 0-based.
    Panel {
        /// 0-based panel index (0 is panel "(a)").
        index: usize,
        /// What went wrong in that panel.
        source: Box<ChartError>,
    },
}

impl fmt::Display for ChartError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ChartError::NonFinite {
                element,
                index,
                x,
                y,
            } => write!(
                f,
                "{element}: point {index} is not finite (x = {x}, y = {y})"
            ),
            ChartError::NonPositiveOnLog { element, index, y } => write!(
                f,
                "{element}: point {index} has y = {y}, which a log10 axis cannot show (needs y > 0)"
            ),
            ChartError::InvalidRange { axis, lo, hi } => {
                write!(f, "invalid {axis} axis range [{lo}, {hi}]")
            }
            ChartError::InvalidSize { width, height } => {
                write!(f, "invalid chart size {width} x {height}")
            }
            ChartError::InvalidLineWidth { element, width } => {
                write!(f, "{element}: invalid line width {width}")
            }
            ChartError::Panel { index, source } => {
                write!(f, "panel ({}): {source}", panel_letter(*index))
            }
        }
    }
}

impl Error for ChartError {
    fn source(&self) -> Option<&(dyn Error + 'static)> {
        match self {
            ChartError::Panel { source, .. } => Some(source.as_ref()),
            _ => None,
        }
    }
}

/// A 2-D chart. Build with [`Chart::new`] and the builder methods, then
/// call [`Chart::render`].
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Title above the plot; may be empty.
    pub title: String,
    /// x axis label, including the unit, e.g. `"time t [s]"`.
    pub x_label: String,
    /// y axis label, including the unit, e.g. `"error ‖e‖₂ [rad]"`.
    pub y_label: String,
    /// Scale of the y axis (the x axis is always linear).
    pub y_scale: Scale,
    /// Fixed x range `(lo, hi)` in data units; `None` fits the data and
    /// rounds outwards to nice tick values.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range `(lo, hi)` in data units; `None` fits the data
    /// (series, bands and reference lines) and rounds outwards.
    pub y_range: Option<(f64, f64)>,
    /// Data series, drawn in order (later on top).
    pub series: Vec<Series>,
    /// Horizontal reference lines, drawn below the series.
    pub hlines: Vec<HLine>,
    /// Filled bands, drawn below everything else.
    pub bands: Vec<Band>,
    /// Total width of the SVG in user units (≈ CSS px).
    pub width: f64,
    /// Total height of the SVG in user units (≈ CSS px).
    pub height: f64,
}

impl Chart {
    /// An empty linear chart of the default size (680 × 420).
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        Chart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            y_scale: Scale::Linear,
            x_range: None,
            y_range: None,
            series: Vec::new(),
            hlines: Vec::new(),
            bands: Vec::new(),
            width: DEFAULT_WIDTH,
            height: DEFAULT_HEIGHT,
        }
    }

    /// Uses a base-10 logarithmic y axis.
    pub fn log_y(mut self) -> Self {
        self.y_scale = Scale::Log10;
        self
    }

    /// Fixes the x range (data units).
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    /// Fixes the y range (data units).
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Adds a series.
    pub fn series(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// Adds a horizontal reference line.
    pub fn hline(mut self, hline: HLine) -> Self {
        self.hlines.push(hline);
        self
    }

    /// Adds a filled band.
    pub fn band(mut self, band: Band) -> Self {
        self.bands.push(band);
        self
    }

    /// Sets the total size in user units (≈ CSS px).
    pub fn size(mut self, width: f64, height: f64) -> Self {
        self.width = width;
        self.height = height;
        self
    }

    /// Renders a complete standalone SVG document (with `xmlns`, `width`,
    /// `height` and `viewBox`).
    ///
    /// Errors on non-finite coordinates, y ≤ 0 on a log axis, invalid
    /// ranges, sizes or line widths. A chart without any points renders an
    /// axis frame with a "no data" note.
    pub fn render(&self) -> Result<String, ChartError> {
        let id = format!("c{:08x}", self.fingerprint() as u32);
        let mut out = String::with_capacity(4096 + 16 * self.point_count());
        open_svg(&mut out, self.width, self.height);
        self.render_body(&mut out, &id)?;
        out.push_str("</svg>\n");
        Ok(out)
    }

    fn point_count(&self) -> usize {
        self.series.iter().map(|s| s.points.len()).sum::<usize>()
            + self
                .bands
                .iter()
                .map(|b| b.lo.len() + b.hi.len())
                .sum::<usize>()
    }

    /// A hash of everything that affects the output, used to make element
    /// ids unique when several SVGs are inlined into one HTML page
    /// (identical charts get identical ids, which is harmless).
    fn fingerprint(&self) -> u64 {
        let mut h = Fnv::new();
        h.str(&self.title);
        h.str(&self.x_label);
        h.str(&self.y_label);
        h.f64(self.width);
        h.f64(self.height);
        h.u64(self.y_scale as u64);
        for r in [self.x_range, self.y_range] {
            let (a, b) = r.unwrap_or((f64::NAN, f64::NAN));
            h.f64(a);
            h.f64(b);
        }
        for s in &self.series {
            h.str(&s.name);
            h.u64(s.style as u64);
            h.str(s.color.as_deref().unwrap_or(""));
            h.u64(s.dashed as u64);
            h.f64(s.width);
            h.points(&s.points);
        }
        for l in &self.hlines {
            h.f64(l.y);
            h.str(&l.label);
            h.u64(l.dashed as u64);
            h.str(l.color.as_deref().unwrap_or(""));
        }
        for b in &self.bands {
            h.str(&b.label);
            h.str(b.color.as_deref().unwrap_or(""));
            h.points(&b.lo);
            h.points(&b.hi);
        }
        h.0
    }

    fn validate(&self) -> Result<(), ChartError> {
        let log = self.y_scale == Scale::Log10;
        if !(self.width.is_finite()
            && self.height.is_finite()
            && self.width >= 120.0
            && self.height >= 100.0)
        {
            return Err(ChartError::InvalidSize {
                width: self.width,
                height: self.height,
            });
        }
        if let Some((lo, hi)) = self.x_range {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(ChartError::InvalidRange { axis: "x", lo, hi });
            }
        }
        if let Some((lo, hi)) = self.y_range {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) || (log && lo <= 0.0) {
                return Err(ChartError::InvalidRange { axis: "y", lo, hi });
            }
        }
        let check = |element: &dyn Fn() -> String, pts: &[(f64, f64)]| {
            for (index, &(x, y)) in pts.iter().enumerate() {
                if !x.is_finite() || !y.is_finite() {
                    return Err(ChartError::NonFinite {
                        element: element(),
                        index,
                        x,
                        y,
                    });
                }
                if log && y <= 0.0 {
                    return Err(ChartError::NonPositiveOnLog {
                        element: element(),
                        index,
                        y,
                    });
                }
            }
            Ok(())
        };
        for s in &self.series {
            let name = || format!("series \"{}\"", s.name);
            if !(s.width.is_finite() && s.width > 0.0) {
                return Err(ChartError::InvalidLineWidth {
                    element: name(),
                    width: s.width,
                });
            }
            check(&name, &s.points)?;
        }
        for b in &self.bands {
            check(&|| format!("band \"{}\" (lower edge)", b.label), &b.lo)?;
            check(&|| format!("band \"{}\" (upper edge)", b.label), &b.hi)?;
        }
        for l in &self.hlines {
            check(&|| format!("reference line \"{}\"", l.label), &[(0.0, l.y)])?;
        }
        Ok(())
    }

    /// Data extent `(xmin, xmax, ymin, ymax)` over series and bands (x)
    /// and series, bands and reference lines (y); `None` without points.
    fn extent(&self) -> (Option<Range>, Option<Range>) {
        let mut xr: Option<(f64, f64)> = None;
        let mut yr: Option<(f64, f64)> = None;
        let grow = |r: &mut Option<(f64, f64)>, v: f64| {
            *r = Some(match *r {
                None => (v, v),
                Some((a, b)) => (a.min(v), b.max(v)),
            });
        };
        let pts = self
            .series
            .iter()
            .map(|s| &s.points)
            .chain(self.bands.iter().flat_map(|b| [&b.lo, &b.hi]));
        for p in pts {
            for &(x, y) in p {
                grow(&mut xr, x);
                grow(&mut yr, y);
            }
        }
        let has_points = xr.is_some();
        if has_points {
            for l in &self.hlines {
                grow(&mut yr, l.y);
            }
        }
        (xr, yr)
    }

    /// Writes the chart's elements (no `<svg>` wrapper) with its top-left
    /// corner at the origin. `id` prefixes all element ids.
    fn render_body(&self, out: &mut String, id: &str) -> Result<(), ChartError> {
        self.validate()?;
        let log = self.y_scale == Scale::Log10;
        let (xext, yext) = self.extent();
        let empty = xext.is_none();

        // --- Axis ranges and ticks -------------------------------------
        let x_target = ((self.width - 120.0) / 85.0).clamp(3.0, 10.0) as usize;
        let y_target = ((self.height - 90.0) / 55.0).clamp(3.0, 8.0) as usize;
        let xt = match self.x_range {
            Some((lo, hi)) => linear_ticks_within(lo, hi, x_target),
            None => {
                let (lo, hi) = widen(xext.unwrap_or((0.0, 1.0)));
                linear_ticks_covering(lo, hi, x_target)
            }
        };
        let yt = match (self.y_range, log) {
            (Some((lo, hi)), false) => linear_ticks_within(lo, hi, y_target),
            (Some((lo, hi)), true) => log_ticks_within(lo, hi),
            (None, false) => {
                let (lo, hi) = widen(yext.unwrap_or((0.0, 1.0)));
                linear_ticks_covering(lo, hi, y_target)
            }
            (None, true) => {
                let (lo, hi) = yext.unwrap_or((1.0, 10.0));
                log_ticks_covering(lo, hi)
            }
        };

        // --- Layout -------------------------------------------------------
        let ytick_w = yt
            .labels
            .iter()
            .map(|l| l.width(TICK_FONT))
            .fold(0.0, f64::max);
        let last_xtick_w = xt.labels.last().map_or(0.0, |l| l.width(TICK_FONT));
        let top = if self.title.is_empty() { 12.0 } else { 36.0 };
        let left =
            10.0 + if self.y_label.is_empty() {
                0.0
            } else {
                LABEL_FONT + 8.0
            } + ytick_w
                + TICK_LEN
                + 5.0;
        let bottom = TICK_LEN
            + 6.0
            + TICK_FONT
            + if self.x_label.is_empty() {
                8.0
            } else {
                LABEL_FONT + 16.0
            };
        let right = (last_xtick_w / 2.0 + 6.0).max(16.0);

        let legend = Legend::new(self);
        let mut frame = Rect {
            x: left,
            y: top,
            w: self.width - left - right,
            h: self.height - top - bottom,
        };
        let mut placement = LegendPlacement::None;
        if let Some(lg) = &legend {
            let xa = Axis::new(xt.lo, xt.hi, Scale::Linear, frame.x, frame.x + frame.w);
            let ya = Axis::new(yt.lo, yt.hi, self.y_scale, frame.y + frame.h, frame.y);
            placement = choose_legend_corner(self, &xa, &ya, frame, lg.w, lg.h);
            if placement == LegendPlacement::Outside {
                frame.w -= lg.w + 12.0;
            }
        }
        if frame.w < 40.0 || frame.h < 30.0 {
            return Err(ChartError::InvalidSize {
                width: self.width,
                height: self.height,
            });
        }
        let xa = Axis::new(xt.lo, xt.hi, Scale::Linear, frame.x, frame.x + frame.w);
        let ya = Axis::new(yt.lo, yt.hi, self.y_scale, frame.y + frame.h, frame.y);

        // --- Background, title, grid ---------------------------------------
        let _ = writeln!(
            out,
            "<rect width=\"{}\" height=\"{}\" fill=\"#ffffff\"/>",
            n(self.width),
            n(self.height)
        );
        if !self.title.is_empty() {
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"22\" text-anchor=\"middle\" font-size=\"{TITLE_FONT}\" font-weight=\"bold\" fill=\"#222\">{}</text>",
                n(frame.x + frame.w / 2.0),
                escape(&self.title)
            );
        }
        let _ = writeln!(
            out,
            "<defs><clipPath id=\"{id}-clip\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath></defs>",
            n(frame.x),
            n(frame.y),
            n(frame.w),
            n(frame.h)
        );
        // Gridlines: one path each for minor and major lines.
        let mut minor = String::new();
        for &v in &yt.minor {
            let y = ya.map(v);
            let _ = write!(minor, "M{},{}H{}", n(frame.x), n(y), n(frame.x + frame.w));
        }
        if !minor.is_empty() {
            let _ = writeln!(
                out,
                "<path class=\"grid-minor\" d=\"{minor}\" stroke=\"#f0f0f0\" stroke-width=\"1\" fill=\"none\"/>"
            );
        }
        let mut major = String::new();
        for &v in &xt.major {
            let x = xa.map(v);
            let _ = write!(major, "M{},{}V{}", n(x), n(frame.y), n(frame.y + frame.h));
        }
        for &v in &yt.major {
            let y = ya.map(v);
            let _ = write!(major, "M{},{}H{}", n(frame.x), n(y), n(frame.x + frame.w));
        }
        let _ = writeln!(
            out,
            "<path class=\"grid\" d=\"{major}\" stroke=\"#e3e3e3\" stroke-width=\"1\" fill=\"none\"/>"
        );

        // --- Data (clipped) -----------------------------------------------
        let _ = writeln!(out, "<g clip-path=\"url(#{id}-clip)\">");
        for b in &self.bands {
            let mut d = String::new();
            path_line(
                &mut d,
                b.hi.iter().chain(b.lo.iter().rev()),
                &xa,
                &ya,
                false,
            );
            if !d.is_empty() {
                d.push('Z');
            }
            let _ = writeln!(
                out,
                "<path class=\"band\" d=\"{d}\" fill=\"{}\" fill-opacity=\"0.2\" stroke=\"none\"/>",
                escape(b.color.as_deref().unwrap_or(BAND_GREY))
            );
        }
        for l in &self.hlines {
            let y = ya.map(l.y);
            let _ = writeln!(
                out,
                "<path class=\"hline\" d=\"M{},{}H{}\" stroke=\"{}\" stroke-width=\"1.2\"{} fill=\"none\"/>",
                n(frame.x),
                n(y),
                n(frame.x + frame.w),
                escape(l.color.as_deref().unwrap_or(HLINE_GREY)),
                if l.dashed { " stroke-dasharray=\"5 4\"" } else { "" }
            );
        }
        let looks = series_looks(&self.series);
        for (k, (s, look)) in self.series.iter().zip(&looks).enumerate() {
            let color = escape(&look.color);
            let draws_markers = matches!(s.style, Style::Markers | Style::LineMarkers);
            if draws_markers {
                let r = marker_radius(s.width);
                let _ = writeln!(
                    out,
                    "<defs><marker id=\"{id}-m{k}\" viewBox=\"{} {} {} {}\" refX=\"0\" refY=\"0\" markerWidth=\"{}\" markerHeight=\"{}\" markerUnits=\"userSpaceOnUse\"><circle r=\"{}\" fill=\"{color}\"/></marker></defs>",
                    n(-r), n(-r), n(2.0 * r), n(2.0 * r), n(2.0 * r), n(2.0 * r), n(r)
                );
            }
            let mut d = String::with_capacity(14 * s.points.len());
            match s.style {
                Style::Line => path_line(&mut d, s.points.iter(), &xa, &ya, true),
                Style::Markers | Style::LineMarkers => {
                    path_line(&mut d, s.points.iter(), &xa, &ya, false)
                }
                Style::Steps => path_steps(&mut d, &s.points, &xa, &ya),
            }
            let _ = write!(out, "<path class=\"series\" d=\"{d}\" fill=\"none\"");
            if s.style == Style::Markers {
                out.push_str(" stroke=\"none\"");
            } else {
                let _ = write!(
                    out,
                    " stroke=\"{color}\" stroke-width=\"{}\" stroke-linejoin=\"round\" stroke-linecap=\"round\"",
                    n(s.width)
                );
                if let Some(dash) = look.dash {
                    let _ = write!(out, " stroke-dasharray=\"{dash}\"");
                }
            }
            if draws_markers {
                let _ = write!(
                    out,
                    " marker-start=\"url(#{id}-m{k})\" marker-mid=\"url(#{id}-m{k})\" marker-end=\"url(#{id}-m{k})\""
                );
            }
            out.push_str("/>\n");
        }
        out.push_str("</g>\n");

        // --- Frame, ticks, labels -------------------------------------------
        let _ = writeln!(
            out,
            "<rect class=\"frame\" x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#444\" stroke-width=\"1\"/>",
            n(frame.x),
            n(frame.y),
            n(frame.w),
            n(frame.h)
        );
        let mut ticks = String::new();
        let ybase = frame.y + frame.h;
        for &v in &xt.major {
            let _ = write!(ticks, "M{},{}v{}", n(xa.map(v)), n(ybase), n(TICK_LEN));
        }
        for &v in &yt.major {
            let _ = write!(ticks, "M{},{}h{}", n(frame.x), n(ya.map(v)), n(-TICK_LEN));
        }
        for &v in &yt.minor {
            let _ = write!(
                ticks,
                "M{},{}h{}",
                n(frame.x),
                n(ya.map(v)),
                n(-TICK_LEN * 0.6)
            );
        }
        let _ = writeln!(
            out,
            "<path class=\"ticks\" d=\"{ticks}\" stroke=\"#444\" stroke-width=\"1\" fill=\"none\"/>"
        );
        let _ = writeln!(
            out,
            "<g font-size=\"{TICK_FONT}\" fill=\"#333\" text-anchor=\"middle\">"
        );
        let ty = ybase + TICK_LEN + 3.0 + TICK_FONT;
        for (&v, label) in xt.major.iter().zip(&xt.labels) {
            label.write(out, xa.map(v), ty);
        }
        out.push_str("</g>\n");
        let _ = writeln!(
            out,
            "<g font-size=\"{TICK_FONT}\" fill=\"#333\" text-anchor=\"end\">"
        );
        let tx = frame.x - TICK_LEN - 3.0;
        for (&v, label) in yt.major.iter().zip(&yt.labels) {
            label.write(out, tx, ya.map(v) + TICK_FONT * 0.35);
        }
        out.push_str("</g>\n");
        if !self.x_label.is_empty() {
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"{LABEL_FONT}\" fill=\"#222\">{}</text>",
                n(frame.x + frame.w / 2.0),
                n(ty + 8.0 + LABEL_FONT),
                escape(&self.x_label)
            );
        }
        if !self.y_label.is_empty() {
            let x = 10.0 + LABEL_FONT * 0.8;
            let y = frame.y + frame.h / 2.0;
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\" transform=\"rotate(-90 {} {})\" text-anchor=\"middle\" font-size=\"{LABEL_FONT}\" fill=\"#222\">{}</text>",
                n(x),
                n(y),
                n(x),
                n(y),
                escape(&self.y_label)
            );
        }
        if empty {
            let _ = writeln!(
                out,
                "<text class=\"no-data\" x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"{LABEL_FONT}\" font-style=\"italic\" fill=\"#888\">no data</text>",
                n(frame.x + frame.w / 2.0),
                n(frame.y + frame.h / 2.0)
            );
        }

        // --- Legend ---------------------------------------------------------
        if let Some(lg) = legend {
            let (lx, ly) = match placement {
                LegendPlacement::Corner(c) => c.origin(frame, lg.w, lg.h),
                _ => (frame.x + frame.w + 12.0, frame.y),
            };
            lg.write(out, lx, ly, &looks, self);
        }
        Ok(())
    }
}

/// A `(lo, hi)` pair of data values.
type Range = (f64, f64);

const BAND_GREY: &str = "#7f7f7f";
const HLINE_GREY: &str = "#555555";

/// Renders several charts as panels of one SVG document, `columns` per
/// row (0 is treated as 1), with an optional overall `title` on top. Each
/// panel keeps its own size; grid cells are as large as the largest panel.
/// Panels are labelled (a), (b), … in reading order.
///
/// Errors from a panel are wrapped in [`ChartError::Panel`] with its index.
pub fn render_panels(title: &str, panels: &[Chart], columns: usize) -> Result<String, ChartError> {
    let columns = columns.clamp(1, panels.len().max(1));
    let cell_w = panels
        .iter()
        .map(|c| c.width)
        .fold(DEFAULT_WIDTH / 2.0, f64::max);
    let cell_h = panels
        .iter()
        .map(|c| c.height)
        .fold(DEFAULT_HEIGHT / 2.0, f64::max);
    // At most MAX_FIGURE_WIDTH wide: a wider figure is shrunk by the
    // report's column and its labels become unreadable, so panels that do
    // not fit side by side are stacked.
    let columns = columns.min(((MAX_FIGURE_WIDTH / cell_w).floor() as usize).max(1));
    let rows = panels.len().div_ceil(columns).max(1);
    let title_h = if title.is_empty() { 0.0 } else { 34.0 };
    let total_w = cell_w * columns as f64;
    let total_h = title_h + cell_h * rows as f64;

    let mut h = Fnv::new();
    h.str(title);
    for c in panels {
        h.u64(c.fingerprint());
    }
    let base = format!("f{:08x}", h.0 as u32);

    let mut out = String::with_capacity(8192);
    open_svg(&mut out, total_w, total_h);
    let _ = writeln!(
        out,
        "<rect width=\"{}\" height=\"{}\" fill=\"#ffffff\"/>",
        n(total_w),
        n(total_h)
    );
    if !title.is_empty() {
        let _ = writeln!(
            out,
            "<text x=\"{}\" y=\"23\" text-anchor=\"middle\" font-size=\"16\" font-weight=\"bold\" fill=\"#222\">{}</text>",
            n(total_w / 2.0),
            escape(title)
        );
    }
    if panels.is_empty() {
        let _ = writeln!(
            out,
            "<text class=\"no-data\" x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"{LABEL_FONT}\" font-style=\"italic\" fill=\"#888\">no data</text>",
            n(total_w / 2.0),
            n(title_h + cell_h / 2.0)
        );
    }
    for (i, chart) in panels.iter().enumerate() {
        let x = (i % columns) as f64 * cell_w;
        let y = title_h + (i / columns) as f64 * cell_h;
        let _ = writeln!(
            out,
            "<g class=\"panel\" transform=\"translate({},{})\">",
            n(x),
            n(y)
        );
        chart
            .render_body(&mut out, &format!("{base}p{i}"))
            .map_err(|e| ChartError::Panel {
                index: i,
                source: Box::new(e),
            })?;
        let _ = writeln!(
            out,
            "<text class=\"panel-label\" x=\"8\" y=\"22\" font-size=\"14\" font-weight=\"bold\" fill=\"#222\">({})</text>",
            panel_letter(i)
        );
        out.push_str("</g>\n");
    }
    out.push_str("</svg>\n");
    Ok(out)
}

/// Panel label letters: 0 → "a", 25 → "z", 26 → "aa", …
fn panel_letter(i: usize) -> String {
    let mut s = Vec::new();
    let mut k = i + 1;
    while k > 0 {
        k -= 1;
        s.push(b'a' + (k % 26) as u8);
        k /= 26;
    }
    s.reverse();
    String::from_utf8(s).unwrap_or_default()
}

fn open_svg(out: &mut String, w: f64, h: f64) {
    let _ = writeln!(
        out,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\" font-family=\"sans-serif\">",
        w = n(w),
        h = n(h)
    );
}

// ---------------------------------------------------------------------------
// Number formatting

/// Formats a coordinate with at most 2 decimals, trailing zeros trimmed.
struct N(f64);

impl fmt::Display for N {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = (self.0 * 100.0).round() / 100.0;
        let v = if v == 0.0 { 0.0 } else { v }; // no "-0"
        let mut buf = String::with_capacity(12);
        let _ = write!(buf, "{v:.2}");
        let t = buf.trim_end_matches('0').trim_end_matches('.');
        f.write_str(t)
    }
}

fn n(v: f64) -> N {
    N(v)
}

// ---------------------------------------------------------------------------
// Axes and ticks

/// Maps data values on one axis to SVG coordinates: `lo → p0`, `hi → p1`,
/// linearly in the value (linear scale) or in `log10` of it (log scale).
#[derive(Debug, Clone, Copy)]
struct Axis {
    scale: Scale,
    // Precomputed transform: p = a + b * f(v), f = identity or log10.
    a: f64,
    b: f64,
}

impl Axis {
    fn new(lo: f64, hi: f64, scale: Scale, p0: f64, p1: f64) -> Self {
        let (flo, fhi) = match scale {
            Scale::Linear => (lo, hi),
            Scale::Log10 => (lo.log10(), hi.log10()),
        };
        let b = (p1 - p0) / (fhi - flo);
        Axis {
            scale,
            a: p0 - b * flo,
            b,
        }
    }

    fn map(&self, v: f64) -> f64 {
        let f = match self.scale {
            Scale::Linear => v,
            Scale::Log10 => v.log10(),
        };
        (self.a + self.b * f).clamp(-COORD_LIMIT, COORD_LIMIT)
    }
}

/// A tick label: plain text or `10^k` (drawn with a superscript).
#[derive(Debug, Clone, PartialEq)]
enum Label {
    Plain(String),
    Pow10(i32),
}

impl Label {
    fn width(&self, font: f64) -> f64 {
        match self {
            Label::Plain(s) => s.chars().count() as f64 * font * CHAR_EM,
            Label::Pow10(k) => (2.0 + 0.75 * k.to_string().len() as f64) * font * CHAR_EM,
        }
    }

    fn write(&self, out: &mut String, x: f64, y: f64) {
        match self {
            Label::Plain(s) => {
                let _ = writeln!(
                    out,
                    "<text x=\"{}\" y=\"{}\">{}</text>",
                    n(x),
                    n(y),
                    escape(s)
                );
            }
            Label::Pow10(k) => {
                let _ = writeln!(
                    out,
                    "<text x=\"{}\" y=\"{}\">10<tspan dy=\"-0.45em\" font-size=\"0.75em\">{}</tspan></text>",
                    n(x),
                    n(y),
                    k.to_string().replace('-', "\u{2212}")
                );
            }
        }
    }
}

/// Ticks of one axis: the axis range `lo..hi`, major tick values with
/// their labels, and minor tick values (log axes only).
#[derive(Debug, Clone, PartialEq)]
struct Ticks {
    lo: f64,
    hi: f64,
    major: Vec<f64>,
    labels: Vec<Label>,
    minor: Vec<f64>,
}

/// Widens a degenerate (single-value) range so it can be shown.
fn widen((lo, hi): (f64, f64)) -> (f64, f64) {
    if hi > lo {
        (lo, hi)
    } else {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        (lo - d, hi + d)
    }
}

/// A "nice" tick step `m · 10^e` with `m ∈ {1, 2, 5}` giving about
/// `target` intervals over `span`. Returned as `(m, e)`.
fn nice_step(span: f64, target: usize) -> (i64, i32) {
    let raw = span / target.max(1) as f64;
    let mut e = raw.log10().floor() as i32;
    let norm = raw / pow10(e);
    let m = if norm <= 1.0 + 1e-9 {
        1
    } else if norm <= 2.0 + 1e-9 {
        2
    } else if norm <= 5.0 + 1e-9 {
        5
    } else {
        e += 1;
        1
    };
    (m, e)
}

/// `10^e`, exactly as the decimal literal `1e{e}` would parse.
fn pow10(e: i32) -> f64 {
    format!("1e{e}").parse().unwrap_or(f64::NAN)
}

/// `i · m · 10^e`, computed so that e.g. `3 · 1 · 10^-1` is exactly the
/// double nearest 0.3 (not 0.30000000000000004).
fn tick_value(i: i64, m: i64, e: i32) -> f64 {
    let k = (i * m) as f64;
    if e >= 0 {
        k * pow10(e)
    } else {
        k / pow10(-e)
    }
}

/// Nice 1-2-5 tick values covering `[lo, hi]`: the first tick is ≤ `lo`,
/// the last ≥ `hi`, evenly spaced by `m · 10^e`, about `target` intervals.
/// Requires finite `lo < hi`.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    linear_ticks_covering(lo, hi, target).major
}

fn linear_ticks_covering(lo: f64, hi: f64, target: usize) -> Ticks {
    let span = hi - lo;
    if !span.is_finite() || span <= 0.0 {
        return fallback_ticks(lo, hi);
    }
    let (m, e) = nice_step(span, target);
    let step = m as f64 * pow10(e);
    let i0 = (lo / step + 1e-9).floor() as i64;
    let i1 = (hi / step - 1e-9).ceil() as i64;
    let i0 = i0 - i64::from(tick_value(i0, m, e) > lo);
    let i1 = i1 + i64::from(tick_value(i1, m, e) < hi);
    let major: Vec<f64> = (i0..=i1).map(|i| tick_value(i, m, e)).collect();
    let labels = linear_labels(&major, e);
    Ticks {
        lo: major[0],
        hi: major[major.len() - 1],
        major,
        labels,
        minor: Vec::new(),
    }
}

/// Nice ticks inside a fixed range `[lo, hi]` (the axis keeps the range).
fn linear_ticks_within(lo: f64, hi: f64, target: usize) -> Ticks {
    let span = hi - lo;
    if !span.is_finite() || span <= 0.0 {
        return fallback_ticks(lo, hi);
    }
    let (m, e) = nice_step(span, target);
    let step = m as f64 * pow10(e);
    let i0 = (lo / step - 1e-9).ceil() as i64;
    let i1 = (hi / step + 1e-9).floor() as i64;
    let major: Vec<f64> = (i0..=i1)
        .map(|i| tick_value(i, m, e))
        .filter(|&v| v >= lo - step * 1e-6 && v <= hi + step * 1e-6)
        .collect();
    let labels = linear_labels(&major, e);
    Ticks {
        lo,
        hi,
        major,
        labels,
        minor: Vec::new(),
    }
}

fn fallback_ticks(lo: f64, hi: f64) -> Ticks {
    let major = vec![lo, hi];
    let labels = major
        .iter()
        .map(|v| Label::Plain(format!("{v:e}")))
        .collect();
    Ticks {
        lo,
        hi,
        major,
        labels,
        minor: Vec::new(),
    }
}

/// Labels for linear ticks with step exponent `e`: fixed decimals when
/// readable, otherwise scientific notation (`1.5e-5`).
fn linear_labels(ticks: &[f64], e: i32) -> Vec<Label> {
    let max_abs = ticks.iter().fold(0.0f64, |a, &v| a.max(v.abs()));
    let scientific = max_abs >= 1e6 || e < -4;
    ticks
        .iter()
        .map(|&v| {
            let s = if v.abs() < pow10(e) * 1e-6 {
                "0".to_string()
            } else if scientific {
                let mag = v.abs().log10().floor() as i32;
                let prec = (mag - e).clamp(0, 15) as usize;
                let s = format!("{v:.prec$e}");
                // Trim trailing zeros of the mantissa: 1.50e-5 -> 1.5e-5.
                match s.split_once('e') {
                    Some((mant, exp)) if mant.contains('.') => {
                        format!("{}e{exp}", mant.trim_end_matches('0').trim_end_matches('.'))
                    }
                    _ => s,
                }
            } else {
                let dec = (-e).max(0) as usize;
                format!("{v:.dec$}")
            };
            Label::Plain(s.replace('-', "\u{2212}"))
        })
        .collect()
}

/// Power-of-ten ticks covering `[lo, hi]` (both > 0): the first tick is
/// `10^floor(log10 lo)` ≤ `lo`, the last `10^ceil(log10 hi)` ≥ `hi`, and
/// consecutive ticks differ by a constant factor (10, or 10^k for very
/// wide ranges).
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    log_ticks_covering(lo, hi).major
}

fn log_ticks_covering(lo: f64, hi: f64) -> Ticks {
    let mut e0 = (lo.log10() + 1e-9).floor() as i32;
    let mut e1 = (hi.log10() - 1e-9).ceil() as i32;
    if e1 <= e0 {
        e1 = e0 + 1;
    }
    let every = decade_stride(e1 - e0);
    e0 = e0.div_euclid(every) * every;
    e1 = -((-e1).div_euclid(every)) * every;
    log_ticks_from(pow10(e0), pow10(e1), e0, e1, every)
}

fn log_ticks_within(lo: f64, hi: f64) -> Ticks {
    let e0 = (lo.log10() - 1e-9).ceil() as i32;
    let e1 = (hi.log10() + 1e-9).floor() as i32;
    let every = decade_stride((e1 - e0).max(1));
    let e0 = -((-e0).div_euclid(every)) * every;
    log_ticks_from(lo, hi, e0, e1, every)
}

/// Label every `stride`-th decade so that at most ~8 major ticks show.
fn decade_stride(decades: i32) -> i32 {
    ((decades + 7) / 8).max(1)
}

fn log_ticks_from(lo: f64, hi: f64, e0: i32, e1: i32, every: i32) -> Ticks {
    let exps: Vec<i32> = (e0..=e1).step_by(every as usize).collect();
    let major: Vec<f64> = exps.iter().map(|&k| pow10(k)).collect();
    let labels = exps.iter().map(|&k| Label::Pow10(k)).collect();
    let mut minor = Vec::new();
    let ke0 = (lo.log10() - 1e-9).floor() as i32;
    let ke1 = (hi.log10() + 1e-9).ceil() as i32;
    if every == 1 && ke1 - ke0 <= 8 {
        for k in ke0..ke1 {
            for m in 2..=9 {
                let v = m as f64 * pow10(k);
                if v > lo && v < hi {
                    minor.push(v);
                }
            }
        }
    } else {
        for k in ke0..=ke1 {
            let v = pow10(k);
            if (k - e0).rem_euclid(every) != 0 && v > lo && v < hi {
                minor.push(v);
            }
        }
    }
    Ticks {
        lo,
        hi,
        major,
        labels,
        minor,
    }
}

// ---------------------------------------------------------------------------
// Paths

/// Appends `M x,y L x,y x,y …` for the points. With `decimate`, runs of
/// points that fall into the same half-pixel column are reduced to their
/// first, lowest, highest and last point (visually lossless "M4"
/// decimation), so dense series stay compact. Points that round to the
/// same output coordinates as the previous one are skipped.
fn path_line<'a>(
    d: &mut String,
    pts: impl Iterator<Item = &'a (f64, f64)>,
    xa: &Axis,
    ya: &Axis,
    decimate: bool,
) {
    let mut w = PathWriter::new(d);
    if !decimate {
        for &(x, y) in pts {
            w.point(xa.map(x), ya.map(y));
        }
        return;
    }
    // Current column group: (column, first, min, max, last) with indices
    // to keep the original order of min/max.
    struct Group {
        col: i64,
        first: (f64, f64),
        min: (usize, f64, f64),
        max: (usize, f64, f64),
        last: (usize, f64, f64),
    }
    let flush = |w: &mut PathWriter, g: &Group| {
        w.point(g.first.0, g.first.1);
        let (a, b) = if g.min.0 <= g.max.0 {
            (g.min, g.max)
        } else {
            (g.max, g.min)
        };
        for p in [a, b, g.last] {
            w.point(p.1, p.2);
        }
    };
    let mut g: Option<Group> = None;
    for (i, &(x, y)) in pts.enumerate() {
        let (px, py) = (xa.map(x), ya.map(y));
        let col = (px * 2.0).floor() as i64;
        match &mut g {
            Some(cur) if cur.col == col => {
                if py < cur.min.2 {
                    cur.min = (i, px, py);
                }
                if py > cur.max.2 {
                    cur.max = (i, px, py);
                }
                cur.last = (i, px, py);
            }
            _ => {
                if let Some(prev) = g.take() {
                    flush(&mut w, &prev);
                }
                g = Some(Group {
                    col,
                    first: (px, py),
                    min: (i, px, py),
                    max: (i, px, py),
                    last: (i, px, py),
                });
            }
        }
    }
    if let Some(prev) = g {
        flush(&mut w, &prev);
    }
}

/// Appends a zero-order-hold staircase: `M x0,y0 H x1 V y1 H x2 V y2 …`.
fn path_steps(d: &mut String, pts: &[(f64, f64)], xa: &Axis, ya: &Axis) {
    let mut it = pts.iter();
    if let Some(&(x, y)) = it.next() {
        let _ = write!(d, "M{},{}", n(xa.map(x)), n(ya.map(y)));
    }
    for &(x, y) in it {
        let _ = write!(d, "H{}V{}", n(xa.map(x)), n(ya.map(y)));
    }
}

/// Writes `M` then `L` with implicit repeated line-tos, skipping points
/// identical (after rounding to 0.01) to the previous one.
struct PathWriter<'a> {
    d: &'a mut String,
    last: Option<(i64, i64)>,
    count: usize,
}

impl<'a> PathWriter<'a> {
    fn new(d: &'a mut String) -> Self {
        PathWriter {
            d,
            last: None,
            count: 0,
        }
    }

    fn point(&mut self, x: f64, y: f64) {
        let key = ((x * 100.0).round() as i64, (y * 100.0).round() as i64);
        if self.last == Some(key) {
            return;
        }
        self.last = Some(key);
        match self.count {
            0 => self.d.push('M'),
            1 => self.d.push('L'),
            _ => self.d.push(' '),
        }
        let _ = write!(self.d, "{},{}", n(x), n(y));
        self.count += 1;
    }
}

// ---------------------------------------------------------------------------
// Colours and legend

/// Resolved colour and dash pattern of a series.
#[derive(Debug, Clone)]
struct Look {
    color: String,
    dash: Option<&'static str>,
}

fn series_looks(series: &[Series]) -> Vec<Look> {
    let mut auto = 0usize;
    series
        .iter()
        .map(|s| {
            let (color, cycle) = match &s.color {
                Some(c) => (c.clone(), 0),
                None => {
                    let k = auto;
                    auto += 1;
                    (PALETTE[k % PALETTE.len()].to_string(), k / PALETTE.len())
                }
            };
            let dash = if s.dashed {
                Some("6 4")
            } else if cycle % 2 == 1 {
                Some("1.5 3")
            } else {
                None
            };
            Look { color, dash }
        })
        .collect()
}

fn marker_radius(line_width: f64) -> f64 {
    (line_width * 1.6).max(2.2)
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

impl Rect {
    fn contains(&self, (x, y): (f64, f64)) -> bool {
        x >= self.x && x <= self.x + self.w && y >= self.y && y <= self.y + self.h
    }

    /// Whether the segment `p–q` touches the rectangle.
    fn hits_segment(&self, p: (f64, f64), q: (f64, f64)) -> bool {
        if self.contains(p) || self.contains(q) {
            return true;
        }
        let (x0, x1) = (self.x, self.x + self.w);
        let (y0, y1) = (self.y, self.y + self.h);
        if p.0.max(q.0) < x0 || p.0.min(q.0) > x1 || p.1.max(q.1) < y0 || p.1.min(q.1) > y1 {
            return false;
        }
        // The segment's bounding box overlaps: it crosses the rectangle
        // iff the rectangle's corners are not all on one side of the line.
        let side = |cx: f64, cy: f64| (q.0 - p.0) * (cy - p.1) - (q.1 - p.1) * (cx - p.0);
        let s = [side(x0, y0), side(x1, y0), side(x0, y1), side(x1, y1)];
        !(s.iter().all(|&v| v > 0.0) || s.iter().all(|&v| v < 0.0))
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Corner {
    TopRight,
    TopLeft,
    BottomRight,
    BottomLeft,
}

impl Corner {
    const ALL: [Corner; 4] = [
        Corner::TopRight,
        Corner::TopLeft,
        Corner::BottomRight,
        Corner::BottomLeft,
    ];

    fn origin(self, f: Rect, w: f64, h: f64) -> (f64, f64) {
        const INSET: f64 = 8.0;
        let left = f.x + INSET;
        let right = f.x + f.w - INSET - w;
        let top = f.y + INSET;
        let bottom = f.y + f.h - INSET - h;
        match self {
            Corner::TopRight => (right, top),
            Corner::TopLeft => (left, top),
            Corner::BottomRight => (right, bottom),
            Corner::BottomLeft => (left, bottom),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum LegendPlacement {
    None,
    Corner(Corner),
    Outside,
}

/// Picks the first plot corner (top-right, top-left, bottom-right,
/// bottom-left) where the legend box covers no data; if every corner is
/// covered, or the legend is too big for the plot, places it outside on
/// the right. One pass over the data: O(points).
fn choose_legend_corner(
    chart: &Chart,
    xa: &Axis,
    ya: &Axis,
    frame: Rect,
    w: f64,
    h: f64,
) -> LegendPlacement {
    if w > frame.w * 0.45 || h > frame.h * 0.7 {
        return LegendPlacement::Outside;
    }
    let boxes: Vec<Rect> = Corner::ALL
        .iter()
        .map(|c| {
            let (x, y) = c.origin(frame, w, h);
            // A little slack so lines passing right next to the box count.
            Rect {
                x: x - 3.0,
                y: y - 3.0,
                w: w + 6.0,
                h: h + 6.0,
            }
        })
        .collect();
    let mut hit = [false; 4];
    let mut test_seg = |p: (f64, f64), q: (f64, f64)| {
        for (k, b) in boxes.iter().enumerate() {
            if !hit[k] && b.hits_segment(p, q) {
                hit[k] = true;
            }
        }
    };
    let map = |&(x, y): &(f64, f64)| (xa.map(x), ya.map(y));
    for s in &chart.series {
        let mut prev: Option<(f64, f64)> = None;
        for p in s.points.iter().map(map) {
            match (s.style, prev) {
                (Style::Markers, _) | (_, None) => test_seg(p, p),
                (Style::Steps, Some(q)) => {
                    test_seg(q, (p.0, q.1));
                    test_seg((p.0, q.1), p);
                }
                (_, Some(q)) => test_seg(q, p),
            }
            prev = Some(p);
        }
    }
    for b in &chart.bands {
        for edge in [&b.lo, &b.hi] {
            let mut prev: Option<(f64, f64)> = None;
            for p in edge.iter().map(map) {
                test_seg(prev.unwrap_or(p), p);
                prev = Some(p);
            }
        }
    }
    for l in &chart.hlines {
        let y = ya.map(l.y);
        test_seg((frame.x, y), (frame.x + frame.w, y));
    }
    match hit.iter().position(|&h| !h) {
        Some(k) => LegendPlacement::Corner(Corner::ALL[k]),
        None => LegendPlacement::Outside,
    }
}

/// What a legend entry refers to.
#[derive(Debug, Clone, Copy)]
enum Entry {
    Series(usize),
    Band(usize),
    HLine(usize),
}

struct Legend {
    entries: Vec<(Entry, String)>,
    w: f64,
    h: f64,
}

const LEGEND_PAD: f64 = 7.0;
const LEGEND_ROW: f64 = 17.0;
const LEGEND_SAMPLE: f64 = 24.0;

impl Legend {
    fn new(chart: &Chart) -> Option<Legend> {
        let mut entries = Vec::new();
        for (i, s) in chart.series.iter().enumerate() {
            if !s.name.is_empty() {
                entries.push((Entry::Series(i), s.name.clone()));
            }
        }
        for (i, b) in chart.bands.iter().enumerate() {
            if !b.label.is_empty() {
                entries.push((Entry::Band(i), b.label.clone()));
            }
        }
        for (i, l) in chart.hlines.iter().enumerate() {
            if !l.label.is_empty() {
                entries.push((Entry::HLine(i), l.label.clone()));
            }
        }
        if entries.is_empty() {
            return None;
        }
        let text_w = entries
            .iter()
            .map(|(_, t)| t.chars().count() as f64 * LEGEND_FONT * CHAR_EM)
            .fold(0.0, f64::max);
        Some(Legend {
            w: 2.0 * LEGEND_PAD + LEGEND_SAMPLE + 6.0 + text_w,
            h: 2.0 * LEGEND_PAD + entries.len() as f64 * LEGEND_ROW - 4.0,
            entries,
        })
    }

    fn write(&self, out: &mut String, x: f64, y: f64, looks: &[Look], chart: &Chart) {
        let _ = writeln!(
            out,
            "<g class=\"legend\" font-size=\"{LEGEND_FONT}\">\n<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" rx=\"3\" fill=\"#ffffff\" fill-opacity=\"0.9\" stroke=\"#cccccc\"/>",
            n(x),
            n(y),
            n(self.w),
            n(self.h)
        );
        for (row, (entry, text)) in self.entries.iter().enumerate() {
            let cy = y + LEGEND_PAD + 6.5 + row as f64 * LEGEND_ROW;
            let sx = x + LEGEND_PAD;
            let ex = sx + LEGEND_SAMPLE;
            match *entry {
                Entry::Series(i) => {
                    let s = &chart.series[i];
                    let look = &looks[i];
                    let color = escape(&look.color);
                    let dash = look
                        .dash
                        .map(|d| format!(" stroke-dasharray=\"{d}\""))
                        .unwrap_or_default();
                    match s.style {
                        Style::Line | Style::LineMarkers => {
                            let _ = writeln!(
                                out,
                                "<path d=\"M{},{}H{}\" stroke=\"{color}\" stroke-width=\"{}\"{dash} fill=\"none\"/>",
                                n(sx), n(cy), n(ex), n(s.width)
                            );
                        }
                        Style::Steps => {
                            let _ = writeln!(
                                out,
                                "<path d=\"M{},{}H{}V{}H{}\" stroke=\"{color}\" stroke-width=\"{}\"{dash} fill=\"none\"/>",
                                n(sx), n(cy + 4.0), n(sx + LEGEND_SAMPLE / 2.0), n(cy - 4.0), n(ex), n(s.width)
                            );
                        }
                        Style::Markers => {}
                    }
                    if matches!(s.style, Style::Markers | Style::LineMarkers) {
                        let _ = writeln!(
                            out,
                            "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"{color}\"/>",
                            n((sx + ex) / 2.0),
                            n(cy),
                            n(marker_radius(s.width))
                        );
                    }
                }
                Entry::Band(i) => {
                    let color = escape(chart.bands[i].color.as_deref().unwrap_or(BAND_GREY));
                    let _ = writeln!(
                        out,
                        "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"10\" fill=\"{color}\" fill-opacity=\"0.2\" stroke=\"{color}\" stroke-opacity=\"0.4\"/>",
                        n(sx), n(cy - 5.0), n(LEGEND_SAMPLE)
                    );
                }
                Entry::HLine(i) => {
                    let l = &chart.hlines[i];
                    let color = escape(l.color.as_deref().unwrap_or(HLINE_GREY));
                    let _ = writeln!(
                        out,
                        "<path d=\"M{},{}H{}\" stroke=\"{color}\" stroke-width=\"1.2\"{} fill=\"none\"/>",
                        n(sx),
                        n(cy),
                        n(ex),
                        if l.dashed { " stroke-dasharray=\"5 4\"" } else { "" }
                    );
                }
            }
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\" fill=\"#222\">{}</text>",
                n(ex + 6.0),
                n(cy + LEGEND_FONT * 0.35),
                escape(text)
            );
        }
        out.push_str("</g>\n");
    }
}

/// 64-bit FNV-1a, for deterministic element-id prefixes.
struct Fnv(u64);

impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn str(&mut self, s: &str) {
        self.u64(s.len() as u64);
        self.bytes(s.as_bytes());
    }
    fn points(&mut self, p: &[(f64, f64)]) {
        self.u64(p.len() as u64);
        for &(x, y) in p {
            self.f64(x);
            self.f64(y);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::testutil::check_well_formed;

    fn assert_even(t: &[f64]) -> f64 {
        assert!(t.len() >= 2, "{t:?}");
        let step = t[1] - t[0];
        for w in t.windows(2) {
            assert!(
                ((w[1] - w[0]) - step).abs() <= step.abs() * 1e-9,
                "uneven ticks {t:?}"
            );
        }
        step
    }

    fn is_125(step: f64) -> bool {
        let e = step.log10().floor();
        let m = step / 10f64.powf(e);
        [1.0, 2.0, 5.0, 10.0].iter().any(|&c| (m - c).abs() < 1e-9)
    }

    #[test]
    fn nice_ticks_cover_range_with_even_125_steps() {
        let cases = [
            (0.0, 1.0),
            (-3.7, 12.2),
            (0.3, 0.7),
            (1.0e-6, 3.3e-6),
            (1234.0, 98765.0),
            (-0.004, -0.001),
            (0.0, 4.99),
        ];
        for (lo, hi) in cases {
            let t = nice_ticks(lo, hi, 6);
            let step = assert_even(&t);
            assert!(is_125(step), "step {step} not 1-2-5 for {lo}..{hi}");
            assert!(
                t[0] <= lo && *t.last().unwrap() >= hi,
                "{t:?} vs {lo}..{hi}"
            );
            // Covering, but not wastefully: at most one step beyond each end.
            assert!(t[0] > lo - step && *t.last().unwrap() < hi + step, "{t:?}");
            assert!((3..=13).contains(&t.len()), "{t:?}");
        }
        // Exact decimals: 0.3..0.7 by 0.1 gives 0.3, not 0.30000000000000004.
        assert_eq!(nice_ticks(0.3, 0.7, 4), vec![0.3, 0.4, 0.5, 0.6, 0.7]);
    }

    #[test]
    fn linear_labels_are_clean() {
        let t = linear_ticks_covering(-0.25, 0.25, 5);
        let labels: Vec<String> = t
            .labels
            .iter()
            .map(|l| match l {
                Label::Plain(s) => s.clone(),
                Label::Pow10(_) => panic!("pow10 on linear axis"),
            })
            .collect();
        assert_eq!(
            labels,
            [
                "\u{2212}0.3",
                "\u{2212}0.2",
                "\u{2212}0.1",
                "0",
                "0.1",
                "0.2",
                "0.3"
            ]
        );
        let t = linear_ticks_covering(0.0, 3.0e-6, 4);
        assert!(
            matches!(&t.labels[1], Label::Plain(s) if s == "1e\u{2212}6"),
            "{:?}",
            t.labels
        );
    }

    #[test]
    fn fixed_range_ticks_stay_inside() {
        let t = linear_ticks_within(0.05, 0.95, 5);
        assert_eq!((t.lo, t.hi), (0.05, 0.95));
        assert!(
            t.major.iter().all(|&v| (0.05..=0.95).contains(&v)),
            "{:?}",
            t.major
        );
        assert_even(&t.major);
    }

    #[test]
    fn log_ticks_are_covering_powers_of_ten() {
        let t = log_ticks(0.003, 450.0);
        assert_eq!(t, vec![1e-3, 1e-2, 1e-1, 1.0, 10.0, 100.0, 1000.0]);
        // Exact powers stay as ends; a single value still gets a decade.
        assert_eq!(log_ticks(1.0, 100.0), vec![1.0, 10.0, 100.0]);
        assert_eq!(log_ticks(5.0, 5.0), vec![1.0, 10.0]);
        // Very wide ranges thin out to every k-th decade, still covering.
        let w = log_ticks(1e-15, 3e5);
        assert!(
            w.len() <= 9 && w[0] <= 1e-15 && *w.last().unwrap() >= 3e5,
            "{w:?}"
        );
        let ratio = w[1] / w[0];
        for p in w.windows(2) {
            assert!((p[1] / p[0] / ratio - 1.0).abs() < 1e-9, "{w:?}");
        }
        // Minor ticks at 2..9 x 10^k inside the range.
        let t = log_ticks_covering(1.0, 100.0);
        assert_eq!(t.minor.len(), 16);
        assert!(t.minor.contains(&2.0) && t.minor.contains(&90.0));
    }

    #[test]
    fn axis_maps_ends_to_plot_edges() {
        let xa = Axis::new(-2.0, 6.0, Scale::Linear, 50.0, 650.0);
        assert_eq!(xa.map(-2.0), 50.0);
        assert_eq!(xa.map(6.0), 650.0);
        assert_eq!(xa.map(2.0), 350.0);
        // y axis is inverted: lo at the bottom edge.
        let ya = Axis::new(0.0, 10.0, Scale::Linear, 380.0, 30.0);
        assert_eq!(ya.map(0.0), 380.0);
        assert_eq!(ya.map(10.0), 30.0);
    }

    #[test]
    fn log_axis_is_linear_in_exponent() {
        let ya = Axis::new(1e-4, 1e2, Scale::Log10, 400.0, 100.0);
        assert!((ya.map(1e-4) - 400.0).abs() < 1e-9);
        assert!((ya.map(1e2) - 100.0).abs() < 1e-9);
        // Each decade takes the same 50 units.
        for k in -4..=2 {
            let expected = 400.0 - 50.0 * (k + 4) as f64;
            assert!((ya.map(pow10(k)) - expected).abs() < 1e-9, "10^{k}");
        }
        assert!((ya.map(10f64.powf(-1.5)) - 275.0).abs() < 1e-9);
    }

    #[test]
    fn data_extremes_land_on_frame_edges() {
        // Data range 0..10 is already nice, so min/max land on the frame.
        let svg = Chart::new("", "", "")
            .series(Series::line("", vec![(0.0, 0.0), (10.0, 10.0)]))
            .render()
            .unwrap();
        let frame = attr_of(&svg, "class=\"frame\"", &["x", "y", "width", "height"]);
        let (fx, fy, fw, fh) = (frame[0], frame[1], frame[2], frame[3]);
        let path = path_of(&svg, "class=\"series\"");
        assert_eq!(path, vec![(fx, fy + fh), (fx + fw, fy)]);
    }

    /// Numeric attributes of the first element whose tag contains `marker`.
    fn attr_of(svg: &str, marker: &str, names: &[&str]) -> Vec<f64> {
        let tag = tag_of(svg, marker);
        names
            .iter()
            .map(|a| attr_str(tag, a).parse().unwrap_or(f64::NAN))
            .collect()
    }

    fn tag_of<'a>(svg: &'a str, marker: &str) -> &'a str {
        let at = svg.find(marker).expect(marker);
        let start = svg[..at].rfind('<').unwrap();
        let end = at + svg[at..].find('>').unwrap();
        &svg[start..end]
    }

    fn attr_str<'a>(tag: &'a str, name: &str) -> &'a str {
        let key = format!(" {name}=\"");
        let i = tag.find(&key).expect(name) + key.len();
        &tag[i..i + tag[i..].find('"').unwrap()]
    }

    fn path_of(svg: &str, marker: &str) -> Vec<(f64, f64)> {
        let d = attr_str(tag_of(svg, marker), "d");
        d.split(['M', 'L', ' '])
            .filter(|s| !s.is_empty())
            .map(|p| {
                let (x, y) = p.split_once(',').unwrap();
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    }

    fn demo_chart() -> Chart {
        let t: Vec<f64> = (0..200).map(|k| k as f64 * 0.01).collect();
        let yd: Vec<(f64, f64)> = t.iter().map(|&t| (t, (3.0 * t).sin())).collect();
        Chart::new("Joint 1 <tracking> & more", "time t [s]", "angle q₁ [rad]")
            .band(Band::tube("±ε tube", &yd, 0.1))
            .series(Series::line("desired", yd.clone()).dashed())
            .series(Series::markers(
                "trial 3",
                yd.iter().step_by(20).map(|&(t, y)| (t, y * 0.9)).collect(),
            ))
            .series(Series::steps(
                "u [N·m]",
                yd.iter().step_by(25).map(|&(t, y)| (t, 0.5 * y)).collect(),
            ))
            .hline(HLine::new(0.8, "limit"))
    }

    #[test]
    fn svg_is_well_formed_with_one_path_per_series_and_legend() {
        let svg = demo_chart().render().unwrap();
        check_well_formed(&svg).unwrap_or_else(|e| panic!("{e}\n{svg}"));
        assert!(svg.starts_with("<svg xmlns=\"http://www.w3.org/2000/svg\""));
        assert!(svg.contains("viewBox=\"0 0 680 420\""));
        assert_eq!(svg.matches("class=\"series\"").count(), 3);
        assert_eq!(svg.matches("class=\"band\"").count(), 1);
        assert_eq!(svg.matches("class=\"hline\"").count(), 1);
        for name in ["desired", "trial 3", "u [N·m]", "±ε tube", "limit"] {
            assert!(
                svg.contains(&format!(">{name}</text>")),
                "legend lacks {name}"
            );
        }
        assert!(svg.contains("<clipPath id="));
        assert!(svg.contains("clip-path=\"url(#"));
        // Steps use horizontal/vertical commands; markers use a marker def.
        assert!(path_d(&svg, 2).contains('H') && path_d(&svg, 2).contains('V'));
        assert!(svg.contains("marker-mid=\"url(#"));
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }

    fn path_d(svg: &str, k: usize) -> String {
        let mut rest = svg;
        for _ in 0..k {
            let i = rest.find("class=\"series\"").unwrap();
            rest = &rest[i + 5..];
        }
        attr_str(tag_of(rest, "class=\"series\""), "d").to_string()
    }

    #[test]
    fn text_is_escaped() {
        let svg = Chart::new("a<b&c", "x \"quoted\"", "y")
            .series(Series::line("a<b&c", vec![(0.0, 1.0), (1.0, 2.0)]))
            .render()
            .unwrap();
        assert!(svg.contains(">a&lt;b&amp;c</text>"));
        assert!(!svg.contains("a<b&c"));
        assert!(svg.contains("x &quot;quoted&quot;"));
        check_well_formed(&svg).unwrap();
    }

    #[test]
    fn nan_is_an_error_naming_series_and_index() {
        let mut pts: Vec<(f64, f64)> = (0..10).map(|k| (k as f64, 1.0)).collect();
        pts[7].1 = f64::NAN;
        let err = Chart::new("t", "x", "y")
            .series(Series::line("ok", vec![(0.0, 0.0)]))
            .series(Series::line("q2", pts))
            .render()
            .unwrap_err();
        match &err {
            ChartError::NonFinite { element, index, .. } => {
                assert_eq!(element, "series \"q2\"");
                assert_eq!(*index, 7);
            }
            other => panic!("unexpected {other:?}"),
        }
        let msg = err.to_string();
        assert!(msg.contains("q2") && msg.contains("point 7"), "{msg}");
        // Infinite x in a band edge is caught too.
        let err = Chart::new("", "", "")
            .band(Band::new("tube", vec![(f64::INFINITY, 0.0)], vec![]))
            .render()
            .unwrap_err();
        assert!(
            err.to_string()
                .contains("band \"tube\" (lower edge): point 0"),
            "{err}"
        );
    }

    #[test]
    fn log_scale_rejects_non_positive() {
        let err = Chart::new("", "trial", "‖e‖")
            .log_y()
            .series(Series::line(
                "rms",
                vec![(1.0, 1.0), (2.0, 0.1), (3.0, 0.0)],
            ))
            .render()
            .unwrap_err();
        assert_eq!(
            err,
            ChartError::NonPositiveOnLog {
                element: "series \"rms\"".into(),
                index: 2,
                y: 0.0
            }
        );
        assert!(err.to_string().contains("rms") && err.to_string().contains("point 2"));
        // The same data is fine on a linear axis.
        let ok = Chart::new("", "", "")
            .series(Series::line("rms", vec![(1.0, 1.0), (3.0, 0.0)]))
            .render();
        assert!(ok.is_ok());
        // Log range must be positive.
        let bad = Chart::new("", "", "").log_y().y_range(0.0, 1.0).render();
        assert!(matches!(
            bad,
            Err(ChartError::InvalidRange { axis: "y", .. })
        ));
    }

    #[test]
    fn log_chart_renders_decade_labels() {
        let pts: Vec<(f64, f64)> = (0..30).map(|k| (k as f64, 0.5 * 0.7f64.powi(k))).collect();
        let svg = Chart::new("Convergence", "trial k", "‖e_k‖₂ [rad]")
            .log_y()
            .series(Series::line_markers("P-type", pts))
            .render()
            .unwrap();
        check_well_formed(&svg).unwrap();
        // 0.5 * 0.7^29 ≈ 1.6e-5 .. 0.5 → decades 10^-5 .. 10^0.
        assert!(svg.contains(">10<tspan dy=\"-0.45em\" font-size=\"0.75em\">\u{2212}5</tspan>"));
        assert!(svg.contains(">10<tspan dy=\"-0.45em\" font-size=\"0.75em\">0</tspan>"));
        assert!(!svg.contains("\u{2212}6</tspan>"));
        assert!(svg.contains("class=\"grid-minor\""));
    }

    #[test]
    fn empty_chart_renders_frame_with_note() {
        let svg = Chart::new("Nothing yet", "t [s]", "e [rad]")
            .series(Series::line("e", vec![]))
            .render()
            .unwrap();
        check_well_formed(&svg).unwrap();
        assert!(svg.contains("class=\"frame\""));
        assert!(svg.contains(">no data</text>"));
        let log = Chart::new("", "", "").log_y().render().unwrap();
        assert!(log.contains(">no data</text>"));
        // A chart with data has no such note.
        assert!(!demo_chart().render().unwrap().contains("no data"));
    }

    #[test]
    fn automatic_colours_are_distinct() {
        let mut c = Chart::new("", "", "");
        for k in 0..PALETTE.len() {
            c = c.series(Series::line(
                format!("s{k}"),
                vec![(0.0, k as f64), (1.0, k as f64)],
            ));
        }
        let svg = c.render().unwrap();
        assert_eq!(svg.matches("class=\"series\"").count(), PALETTE.len());
        for color in PALETTE {
            assert!(
                svg.contains(&format!("stroke=\"{color}\"")),
                "{color} unused"
            );
        }
        // An explicit colour is used as given and does not consume a slot.
        let looks = series_looks(&[
            Series::line("a", vec![]).color("tomato"),
            Series::line("b", vec![]),
        ]);
        assert_eq!(looks[0].color, "tomato");
        assert_eq!(looks[1].color, PALETTE[0]);
    }

    #[test]
    fn legend_avoids_data() {
        // Data fill the top-right corner: the legend must go elsewhere.
        let pts: Vec<(f64, f64)> = (0..=100)
            .map(|k| (k as f64 / 100.0, (k as f64 / 100.0).powi(8)))
            .collect();
        let c = Chart::new("", "x", "y")
            .series(Series::line("rising late", pts))
            .series(Series::line("top", vec![(0.5, 1.0), (1.0, 1.0)]));
        let xa = Axis::new(0.0, 1.0, Scale::Linear, 60.0, 660.0);
        let ya = Axis::new(0.0, 1.0, Scale::Linear, 380.0, 40.0);
        let frame = Rect {
            x: 60.0,
            y: 40.0,
            w: 600.0,
            h: 340.0,
        };
        let place = choose_legend_corner(&c, &xa, &ya, frame, 120.0, 40.0);
        assert_eq!(place, LegendPlacement::Corner(Corner::TopLeft));
        // Data everywhere: legend goes outside.
        let busy = Chart::new("", "", "").series(Series::line(
            "zigzag",
            (0..=40)
                .map(|k| (k as f64 / 40.0, (k % 2) as f64))
                .collect(),
        ));
        let place = choose_legend_corner(&busy, &xa, &ya, frame, 120.0, 40.0);
        assert_eq!(place, LegendPlacement::Outside);
    }

    #[test]
    fn large_series_render_fast_and_compact() {
        let mut c = Chart::new("10 x 5000", "t [s]", "q [rad]");
        for j in 0..10 {
            let pts = (0..5000)
                .map(|k| {
                    let t = k as f64 * 1e-3;
                    (
                        t,
                        (t * (j + 1) as f64).sin() + 0.01 * ((k * 7919 % 101) as f64),
                    )
                })
                .collect();
            c = c.series(Series::line(format!("joint {j}"), pts));
        }
        let t0 = std::time::Instant::now();
        let svg = c.render().unwrap();
        let dt = t0.elapsed();
        assert!(dt.as_secs_f64() < 2.0, "took {dt:?}");
        assert_eq!(svg.matches("class=\"series\"").count(), 10);
        // Decimation keeps at most ~4 points per half-pixel column.
        assert!(svg.len() < 1_200_000, "{} bytes", svg.len());
        check_well_formed(&svg).unwrap();
    }

    #[test]
    fn decimation_keeps_extremes() {
        // 1000 points in a 10-unit-wide axis: many per column; the spike
        // must survive.
        let mut pts: Vec<(f64, f64)> = (0..1000).map(|k| (k as f64 / 1000.0, 0.0)).collect();
        pts[500].1 = 1.0;
        let xa = Axis::new(0.0, 1.0, Scale::Linear, 0.0, 10.0);
        let ya = Axis::new(0.0, 1.0, Scale::Linear, 100.0, 0.0);
        let mut d = String::new();
        path_line(&mut d, pts.iter(), &xa, &ya, true);
        assert!(d.contains(",0 ") || d.ends_with(",0"), "{d}");
        assert!(d.split(' ').count() < 100, "{d}");
    }

    #[test]
    fn panels_are_labelled_and_ids_unique() {
        let a = demo_chart();
        let b = Chart::new("Error", "trial", "‖e‖")
            .log_y()
            .series(Series::line("e", vec![(1.0, 1.0), (2.0, 0.1)]));
        let svg = render_panels("Fig. 6", &[a.clone(), b.clone(), a], 2).unwrap();
        check_well_formed(&svg).unwrap_or_else(|e| panic!("{e}"));
        for l in ["(a)", "(b)", "(c)"] {
            assert!(svg.contains(&format!(">{l}</text>")), "{l}");
        }
        // Two 680 px panels side by side would be 1,360 px, over
        // MAX_FIGURE_WIDTH: the three are stacked (34 px title + 3 × 420).
        assert!(svg.contains("viewBox=\"0 0 680 1294\""), "{}", &svg[..200]);
        let mut ids: Vec<&str> = svg
            .match_indices(" id=\"")
            .map(|(i, _)| {
                let s = &svg[i + 5..];
                &s[..s.find('"').unwrap()]
            })
            .collect();
        let count = ids.len();
        ids.sort_unstable();
        ids.dedup();
        assert_eq!(ids.len(), count, "duplicate ids");
        // An error names the panel.
        let bad = Chart::new("", "", "")
            .log_y()
            .series(Series::line("z", vec![(0.0, -1.0)]));
        let err = render_panels("", &[b, bad], 2).unwrap_err();
        assert!(matches!(&err, ChartError::Panel { index: 1, .. }));
        assert!(
            err.to_string().starts_with("panel (b): series \"z\""),
            "{err}"
        );
        assert!(err.source().is_some());
        assert_eq!(panel_letter(0), "a");
        assert_eq!(panel_letter(25), "z");
        assert_eq!(panel_letter(26), "aa");
    }

    #[test]
    fn coordinates_are_compact() {
        assert_eq!(n(1.0).to_string(), "1");
        assert_eq!(n(1.2345).to_string(), "1.23");
        assert_eq!(n(-0.001).to_string(), "0");
        assert_eq!(n(12.5).to_string(), "12.5");
        let far = Axis::new(0.0, 1.0, Scale::Linear, 0.0, 100.0);
        assert_eq!(far.map(1e300), COORD_LIMIT);
    }
}
