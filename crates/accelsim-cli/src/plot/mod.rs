//! Plots, all of them: time traces and histograms here, the analysis figures in
//! [`allan`], [`calibrate`] and [`reproduce`] (each drawn from the library's result type);
//! PNG or SVG by file extension, with an embedded font.
//!
//! The font is DejaVu Sans (from the `dejavu` crate), registered with plotters' ab_glyph
//! backend, so no system fonts are needed.

pub mod allan;
pub mod calibrate;
pub mod ranking;
pub mod report;
pub mod reproduce;

use std::path::Path;
use std::sync::Once;

use anyhow::{anyhow, Result};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

static FONT: Once = Once::new();

/// Registers DejaVu Sans (embedded) as plotters' "sans-serif", once.
pub fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// A line series: label, colour, points (x, y).
pub struct Series<'a> {
    pub label: String,
    pub color: RGBColor,
    pub points: &'a [(f64, f64)],
    pub width: u32,
}

/// A min/max envelope: label, colour, (x, lo, hi) per column of pixels.
pub struct Band<'a> {
    pub label: String,
    pub color: RGBColor,
    pub points: &'a [(f64, f64, f64)],
}

/// A horizontal reference line.
pub struct HLine {
    pub label: String,
    pub color: RGBColor,
    pub y: f64,
    pub dashed: bool,
}

/// One panel: title, axis labels, series and reference lines.
pub struct Panel<'a> {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series<'a>>,
    pub hlines: Vec<HLine>,
    /// Min/max envelopes (x, lo, hi), drawn under the series.
    pub bands: Vec<Band<'a>>,
    /// Series drawn first, under everything else (e.g. the truth, thin, under the output).
    pub under: Vec<Series<'a>>,
    /// y range; None → from the data with a margin.
    pub y_range: Option<(f64, f64)>,
}

/// Decimals that show a tick step of a tenth of `range`.
fn decimals_for(range: f64) -> usize {
    if range <= 0.0 || !range.is_finite() {
        return 2;
    }
    (-(range / 10.0).log10().floor()).clamp(0.0, 9.0) as usize
}

/// Tick label with `decimals` digits, never "-0".
fn tick(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

/// Palette with good contrast on white.
pub const BLUE: RGBColor = RGBColor(31, 119, 180);
pub const ORANGE: RGBColor = RGBColor(230, 120, 20);
pub const GREEN: RGBColor = RGBColor(44, 160, 44);
pub const RED: RGBColor = RGBColor(214, 39, 40);
pub const PURPLE: RGBColor = RGBColor(148, 103, 189);
pub const GREY: RGBColor = RGBColor(110, 110, 110);

/// Draws panels stacked vertically: the bytes of a .png or .svg (by `path`'s extension).
pub fn draw(path: &Path, title: &str, panels: &[Panel<'_>], size: (u32, u32)) -> Result<Vec<u8>> {
    render_to(path, size, &PanelPainter { title, panels })
}

struct PanelPainter<'a, 'b> {
    title: &'a str,
    panels: &'a [Panel<'b>],
}

impl Painter for PanelPainter<'_, '_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        render(root, self.title, self.panels)
    }
}

/// Pixel height of a legend of `entries` lines (14 px font, 5 px padding).
fn legend_px(entries: usize) -> f64 {
    if entries == 0 {
        0.0
    } else {
        20.0 * entries as f64 + 16.0
    }
}

/// x extent of a panel's series and bands.
fn x_extent(p: &Panel<'_>) -> (f64, f64) {
    let (x0, x1) = p
        .series
        .iter()
        .chain(&p.under)
        .flat_map(|s| s.points.iter().map(|q| q.0))
        .chain(p.bands.iter().flat_map(|b| b.points.iter().map(|q| q.0)))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if x0.is_finite() && x1 > x0 {
        (x0, x1)
    } else {
        (0.0, 1.0)
    }
}

/// y extent of a panel: the data with an 8 % margin, and above it a band as tall as the
/// legend (for a plot `plot_px` pixels high), so the legend never covers data.
fn y_extent(p: &Panel<'_>, plot_px: f64) -> (f64, f64) {
    if let Some(r) = p.y_range {
        return r;
    }
    let (lo, hi) = p
        .series
        .iter()
        .chain(&p.under)
        .flat_map(|s| s.points.iter().map(|q| q.1))
        .chain(
            p.bands
                .iter()
                .flat_map(|b| b.points.iter().flat_map(|q| [q.1, q.2])),
        )
        .chain(p.hlines.iter().map(|h| h.y))
        .filter(|y| y.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    let (lo, hi) = if lo.is_finite() { (lo, hi) } else { (0.0, 1.0) };
    let span = (hi - lo).max(1e-6);
    let (lo, hi) = (lo - 0.08 * span, hi + 0.08 * span);
    let entries = p
        .series
        .iter()
        .chain(&p.under)
        .filter(|s| !s.label.is_empty())
        .count()
        + p.bands.iter().filter(|b| !b.label.is_empty()).count()
        + p.hlines.iter().filter(|h| !h.label.is_empty()).count();
    // The legend takes this fraction of the plot height at the top.
    let f = (legend_px(entries) / plot_px.max(1.0)).min(0.6);
    (lo, hi + (hi - lo) * f / (1.0 - f))
}

/// A line series with its legend entry.
fn draw_line<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    s: &Series<'_>,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let style = ShapeStyle::from(&s.color).stroke_width(s.width);
    let drawn = chart
        .draw_series(LineSeries::new(s.points.iter().copied(), style))
        .map_err(|e| anyhow!("{e}"))?;
    if !s.label.is_empty() {
        drawn
            .label(s.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
    }
    Ok(())
}

fn render<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    title: &str,
    panels: &[Panel<'_>],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let root = root
        .titled(title, ("sans-serif", 26).into_font().style(FontStyle::Bold))
        .map_err(|e| anyhow!("{e}"))?;
    let areas = root.split_evenly((panels.len(), 1));
    for (area, p) in areas.iter().zip(panels) {
        render_panel(area, p)?;
    }
    Ok(())
}

fn render_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel<'_>) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e}");
    let (x0, x1) = x_extent(p);
    // caption ≈ 30 px, x labels 46 px, margins 2 × 12 px.
    let plot_px = area.dim_in_pixel().1 as f64 - 30.0 - 46.0 - 24.0;
    let (y0, y1) = y_extent(p, plot_px);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(46)
        .y_label_area_size(78)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    let y_decimals = decimals_for(y1 - y0);
    let x_decimals = decimals_for(x1 - x0);
    chart
        .configure_mesh()
        .y_label_formatter(&|v| tick(*v, y_decimals))
        .x_label_formatter(&|v| tick(*v, x_decimals))
        .x_desc(&p.x_label)
        .y_desc(&p.y_label)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()
        .map_err(err)?;
    for s in &p.under {
        draw_line(&mut chart, s)?;
    }
    for b in &p.bands {
        let style = ShapeStyle::from(&b.color.mix(0.6)).stroke_width(1);
        let drawn = chart
            .draw_series(
                b.points
                    .iter()
                    .map(|&(x, lo, hi)| PathElement::new(vec![(x, lo), (x, hi)], style)),
            )
            .map_err(err)?;
        if !b.label.is_empty() {
            let fill = b.color.mix(0.6).filled();
            drawn
                .label(b.label.clone())
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 24, y + 5)], fill));
        }
    }
    for s in &p.series {
        draw_line(&mut chart, s)?;
    }
    for h in &p.hlines {
        let style = ShapeStyle::from(&h.color).stroke_width(2);
        let y = h.y;
        let pts: Vec<(f64, f64)> = if h.dashed {
            let n = 60;
            (0..n)
                .map(|k| x0 + (x1 - x0) * k as f64 / n as f64)
                .map(|x| (x, y))
                .collect()
        } else {
            vec![(x0, y), (x1, y)]
        };
        let series = if h.dashed {
            chart.draw_series(
                pts.chunks(2)
                    .map(move |c| PathElement::new(c.to_vec(), style)),
            )
        } else {
            chart.draw_series(std::iter::once(PathElement::new(pts, style)))
        };
        let drawn = series.map_err(err)?;
        if !h.label.is_empty() {
            drawn
                .label(h.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 14))
        .draw()
        .map_err(err)?;
    Ok(())
}

/// One histogram panel: title, x-axis label (with unit) and the values.
pub struct Histogram<'a> {
    pub title: String,
    pub x_label: String,
    pub values: &'a [f64],
}

/// The drawn range of sorted values: Tukey's far-out fences [Q1 − 3·IQR, Q3 + 3·IQR]
/// clipped to the data, and how many values lie below and above it. (A normal sample
/// reaches the fences at ±4.7σ, so only real outliers are left out.) Returns
/// (lo, hi, count below, count above); a single value gets a unit-wide range.
fn drawn_range(sorted: &[f64]) -> (f64, f64, usize, usize) {
    let q = |p: f64| {
        let x = p * (sorted.len() - 1) as f64;
        let (i, f) = (x.floor() as usize, x - x.floor());
        sorted[i] + f * (sorted[(i + 1).min(sorted.len() - 1)] - sorted[i])
    };
    let (q1, q3) = (q(0.25), q(0.75));
    let iqr = q3 - q1;
    let (mut lo, mut hi) = if iqr > 0.0 {
        (
            (q1 - 3.0 * iqr).max(sorted[0]),
            (q3 + 3.0 * iqr).min(sorted[sorted.len() - 1]),
        )
    } else {
        (sorted[0], sorted[sorted.len() - 1])
    };
    let below = sorted.partition_point(|x| *x < lo);
    let above = sorted.len() - sorted.partition_point(|x| *x <= hi);
    if hi <= lo {
        (lo, hi) = (lo - 0.5, hi + 0.5);
    }
    (lo, hi, below, above)
}

/// Draws histograms in a grid (2 columns): the bytes of a .png or .svg (by `path`).
pub fn draw_histograms(path: &Path, title: &str, panels: &[Histogram<'_>]) -> Result<Vec<u8>> {
    let rows = panels.len().div_ceil(2) as u32;
    render_to(
        path,
        (1100, 330 * rows + 60),
        &HistPainter {
            title,
            panels,
            rows,
        },
    )
}

struct HistPainter<'a, 'b> {
    title: &'a str,
    panels: &'a [Histogram<'b>],
    rows: u32,
}

impl Painter for HistPainter<'_, '_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (title, panels, rows) = (self.title, self.panels, self.rows);
        let root = root
            .titled(title, ("sans-serif", 24).into_font().style(FontStyle::Bold))
            .map_err(|e| anyhow!("{e}"))?;
        let areas = root.split_evenly((rows as usize, 2));
        for (area, h) in areas.iter().zip(panels) {
            let mut v: Vec<f64> = h.values.iter().copied().filter(|x| x.is_finite()).collect();
            if v.is_empty() {
                continue;
            }
            v.sort_by(|a, b| a.total_cmp(b));
            let (lo, hi, below, above) = drawn_range(&v);
            let v = &v[below..v.len() - above];
            let bins = ((v.len() as f64).sqrt().ceil() as usize).clamp(5, 40);
            let width = (hi - lo) / bins as f64;
            let mut counts = vec![0usize; bins];
            for x in v {
                counts[(((x - lo) / width) as usize).min(bins - 1)] += 1;
            }
            let note = if below + above == 0 {
                format!("all {} parts drawn", v.len())
            } else {
                format!(
                    "{} of {} parts drawn; outliers beyond the axis: {below} below, {above} above",
                    v.len(),
                    v.len() + below + above
                )
            };
            // Room above the tallest bar for the note.
            let top = *counts.iter().max().unwrap_or(&1) as f64 * 1.3;
            let mut chart = ChartBuilder::on(area)
                .caption(&h.title, ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(44)
                .y_label_area_size(56)
                .build_cartesian_2d(lo..hi, 0.0..top)
                .map_err(|e| anyhow!("{e}"))?;
            let xd = decimals_for(hi - lo);
            chart
                .configure_mesh()
                .x_desc(&h.x_label)
                .y_desc("parts")
                .x_label_formatter(&|x| tick(*x, xd))
                .y_label_formatter(&|y| format!("{y:.0}"))
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 15))
                .light_line_style(RGBColor(235, 235, 235))
                .draw()
                .map_err(|e| anyhow!("{e}"))?;
            chart
                .draw_series(counts.iter().enumerate().map(|(k, c)| {
                    let x0 = lo + k as f64 * width;
                    Rectangle::new([(x0, 0.0), (x0 + width, *c as f64)], BLUE.mix(0.7).filled())
                }))
                .map_err(|e| anyhow!("{e}"))?;
            chart
                .draw_series(std::iter::once(Text::new(
                    note,
                    (lo + 0.02 * (hi - lo), top * 0.97),
                    ("sans-serif", 14).into_font(),
                )))
                .map_err(|e| anyhow!("{e}"))?;
        }
        Ok(())
    }
}

/// Horizontal bars: (label, value in 0 … 1), e.g. the probability of meeting requirements.
pub fn draw_bars(
    path: &Path,
    title: &str,
    x_label: &str,
    bars: &[(String, f64)],
) -> Result<Vec<u8>> {
    let h = 120 + 34 * bars.len() as u32;
    render_to(
        path,
        (1000, h.max(300)),
        &BarPainter {
            title,
            x_label,
            bars,
        },
    )
}

struct BarPainter<'a> {
    title: &'a str,
    x_label: &'a str,
    bars: &'a [(String, f64)],
}

impl Painter for BarPainter<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let (title, x_label, bars) = (self.title, self.x_label, self.bars);
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(20)
            .build_cartesian_2d(0.0..1.0, 0.0..bars.len() as f64)
            .map_err(|e| anyhow!("{e}"))?;
        let n = bars.len();
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_labels(0)
            .x_label_formatter(&|x| format!("{:.0} %", 100.0 * x))
            .disable_y_mesh()
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 15))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .draw_series(bars.iter().enumerate().map(|(k, (_, v))| {
                let y = (n - 1 - k) as f64;
                let color = if *v >= 0.95 {
                    GREEN
                } else if *v >= 0.5 {
                    ORANGE
                } else {
                    RED
                };
                Rectangle::new(
                    [(0.0, y + 0.15), (v.clamp(0.0, 1.0), y + 0.85)],
                    color.mix(0.55).filled(),
                )
            }))
            .map_err(|e| anyhow!("{e}"))?;
        // Part names and values written on the bars (the chart has no y tick labels).
        chart
            .draw_series(bars.iter().enumerate().map(|(k, (name, v))| {
                let y = (n - 1 - k) as f64 + 0.5;
                Text::new(
                    format!("{name}: {:.1} %", 100.0 * v),
                    (0.01, y + 0.12),
                    ("sans-serif", 15).into_font(),
                )
            }))
            .map_err(|e| anyhow!("{e}"))?;
        Ok(())
    }
}

/// Something that draws itself on any plotters backend.
trait Painter {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static;
}

/// Renders a figure in memory as PNG or SVG bytes, by the extension of `path`: `.svg` paints
/// a vector drawing, anything else a bitmap (PNG). Nothing is written; the caller stages the
/// bytes with the command's other outputs (crate::outputs).
pub fn encode(
    path: &Path,
    size: (u32, u32),
    png: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<()>,
    svg: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<()>,
) -> Result<Vec<u8>> {
    register_font();
    // The name was checked before the run (crate::outputs::Plan); a device such as
    // /dev/null has no extension and gets PNG.
    let svg_ext = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    if svg_ext {
        let mut text = String::new();
        {
            let root = SVGBackend::with_string(&mut text, size).into_drawing_area();
            svg(&root)?;
            root.present().map_err(|e| anyhow!("{e}"))?;
        }
        return Ok(text.into_bytes());
    }
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        png(&root)?;
        root.present().map_err(|e| anyhow!("{e}"))?;
    }
    let mut bytes = Vec::new();
    use image::ImageEncoder as _;
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(&rgb, size.0, size.1, image::ColorType::Rgb8)
        .map_err(|e| anyhow!("PNG encoding: {e}"))?;
    Ok(bytes)
}

fn render_to(path: &Path, size: (u32, u32), p: &impl Painter) -> Result<Vec<u8>> {
    encode(
        path,
        size,
        |root| {
            root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
            p.paint(root)
        },
        |root| {
            root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
            p.paint(root)
        },
    )
    .map_err(|e| e.context(format!("cannot plot to {}", path.display())))
}

// ---------------------------------------------------------------------------------------
// Long traces: the whole run, decimated to a min/max envelope.

/// Columns of a trace figure: a run longer than this many samples is drawn as one min/max
/// envelope per bucket of ⌈N / TRACE_COLUMNS⌉ samples (every sample is in a bucket).
pub const TRACE_COLUMNS: u64 = 2000;

/// Per-bucket (min, max) of one quantity.
#[derive(Clone, Default)]
struct Envelope {
    points: Vec<(f64, f64, f64)>,
    lo: f64,
    hi: f64,
    open: bool,
}

impl Envelope {
    fn push(&mut self, v: f64) {
        if self.open {
            self.lo = self.lo.min(v);
            self.hi = self.hi.max(v);
        } else {
            (self.lo, self.hi, self.open) = (v, v, true);
        }
    }
    fn close(&mut self, t: f64) {
        if self.open {
            self.points.push((t, self.lo, self.hi));
            self.open = false;
        }
    }
}

/// Collects a whole run for a trace figure: output, truth and their difference per axis,
/// and the temperature, each decimated to [`TRACE_COLUMNS`] min/max buckets.
pub struct TraceRecorder {
    bucket: u64,
    rate_hz: f64,
    seen: u64,
    output: [Envelope; 3],
    truth: [Envelope; 3],
    error: [Envelope; 3],
    temperature: Envelope,
}

impl TraceRecorder {
    /// A recorder for a run of `total` samples at `rate_hz`.
    pub fn new(total: u64, rate_hz: f64) -> TraceRecorder {
        TraceRecorder {
            bucket: total.div_ceil(TRACE_COLUMNS).max(1),
            rate_hz,
            seen: 0,
            output: Default::default(),
            truth: Default::default(),
            error: Default::default(),
            temperature: Envelope::default(),
        }
    }

    /// One sample: output y, truth f (same unit as y, or None), temperature (°C, or None).
    pub fn push(&mut self, y: [f64; 3], truth: Option<[f64; 3]>, temp_c: Option<f64>) {
        for i in 0..3 {
            self.output[i].push(y[i]);
            if let Some(f) = truth {
                self.truth[i].push(f[i]);
                self.error[i].push(y[i] - f[i]);
            }
        }
        if let Some(t) = temp_c {
            self.temperature.push(t);
        }
        self.seen += 1;
        if self.seen.is_multiple_of(self.bucket) {
            self.close();
        }
    }

    fn close(&mut self) {
        // A bucket is drawn at its middle.
        let first = (self.seen - 1) / self.bucket * self.bucket;
        let t = (first as f64 + (self.seen - first - 1) as f64 / 2.0) / self.rate_hz;
        for e in self
            .output
            .iter_mut()
            .chain(&mut self.truth)
            .chain(&mut self.error)
        {
            e.close(t);
        }
        self.temperature.close(t);
    }

    /// Ends the last (partial) bucket.
    pub fn finish(&mut self) {
        if !self.seen.is_multiple_of(self.bucket) {
            self.close();
        }
    }
}

/// What a trace figure shows.
pub struct TraceFigure<'a> {
    pub title: String,
    /// Part name (for the legend).
    pub part: &'a str,
    /// Axis letters of the sensed axes, with their index.
    pub axes: Vec<(usize, char)>,
    /// y-axis label of the output, with unit.
    pub y_unit: &'a str,
    /// Draw the truth and the error panel.
    pub truth: bool,
    /// Factor from the output unit to the error panel's unit, and that unit's name.
    pub error_unit: (f64, &'a str),
    /// Draw the temperature panel.
    pub temperature: bool,
}

/// A recorder's envelopes as the lines and bands a figure draws.
struct TraceData {
    out_lines: Vec<Vec<(f64, f64)>>,
    truth_lo: Vec<Vec<(f64, f64)>>,
    truth_hi: Vec<Vec<(f64, f64)>>,
    err: Vec<Vec<(f64, f64, f64)>>,
    err_lines: Vec<Vec<(f64, f64)>>,
    temp_lines: Vec<(f64, f64)>,
}

impl TraceData {
    fn new(rec: &TraceRecorder, error_scale: f64) -> TraceData {
        let lo =
            |e: &Envelope| -> Vec<(f64, f64)> { e.points.iter().map(|p| (p.0, p.1)).collect() };
        let hi =
            |e: &Envelope| -> Vec<(f64, f64)> { e.points.iter().map(|p| (p.0, p.2)).collect() };
        let err: Vec<Vec<(f64, f64, f64)>> = rec
            .error
            .iter()
            .map(|e| {
                e.points
                    .iter()
                    .map(|p| (p.0, p.1 * error_scale, p.2 * error_scale))
                    .collect()
            })
            .collect();
        TraceData {
            out_lines: rec.output.iter().map(lo).collect(),
            truth_lo: rec.truth.iter().map(lo).collect(),
            truth_hi: rec.truth.iter().map(hi).collect(),
            err_lines: err
                .iter()
                .map(|e| e.iter().map(|p| (p.0, p.1)).collect())
                .collect(),
            err,
            temp_lines: lo(&rec.temperature),
        }
    }
}

const TRACE_COLORS: [RGBColor; 3] = [BLUE, ORANGE, GREEN];

/// Output of one axis (line, or min/max band), the truth thin under it.
fn axis_panel<'a>(
    fig: &TraceFigure<'_>,
    rec: &'a TraceRecorder,
    d: &'a TraceData,
    (i, letter): (usize, char),
) -> Panel<'a> {
    let lines = rec.bucket == 1;
    let mut series = Vec::new();
    let mut under = Vec::new();
    let mut bands = Vec::new();
    if lines {
        series.push(Series {
            label: format!("{} output a{letter}", fig.part),
            color: TRACE_COLORS[i],
            points: &d.out_lines[i],
            width: 1,
        });
    } else {
        bands.push(Band {
            label: format!(
                "{} output a{letter}, min…max of every {} samples",
                fig.part, rec.bucket
            ),
            color: TRACE_COLORS[i],
            points: &rec.output[i].points,
        });
    }
    if fig.truth {
        under.push(Series {
            label: format!("true specific force f{letter} (under the output)"),
            color: BLACK,
            points: &d.truth_lo[i],
            width: 1,
        });
        if !lines {
            under.push(Series {
                label: String::new(),
                color: BLACK,
                points: &d.truth_hi[i],
                width: 1,
            });
        }
    }
    Panel {
        title: format!("{letter} axis"),
        x_label: "time (s)".into(),
        y_label: format!("a{letter}: {}", fig.y_unit),
        series,
        hlines: vec![],
        bands,
        under,
        y_range: None,
    }
}

/// Output − truth of every axis.
fn error_panel<'a>(fig: &TraceFigure<'_>, rec: &TraceRecorder, d: &'a TraceData) -> Panel<'a> {
    let lines = rec.bucket == 1;
    let mut series = Vec::new();
    let mut bands = Vec::new();
    for &(i, letter) in &fig.axes {
        if lines {
            series.push(Series {
                label: format!("a{letter} − f{letter}"),
                color: TRACE_COLORS[i],
                points: &d.err_lines[i],
                width: 1,
            });
        } else {
            bands.push(Band {
                label: format!("a{letter} − f{letter}, min…max"),
                color: TRACE_COLORS[i],
                points: &d.err[i],
            });
        }
    }
    let decimated = if lines {
        String::new()
    } else {
        format!(" (min/max of every {} samples)", rec.bucket)
    };
    Panel {
        title: format!("error: output − truth{decimated}"),
        x_label: "time (s)".into(),
        y_label: format!("a − f ({})", fig.error_unit.1),
        series,
        hlines: vec![],
        bands,
        under: vec![],
        y_range: None,
    }
}

/// Draws the whole run: one panel per axis (output, with the truth drawn thin under it),
/// an error panel (output − truth) and a temperature panel when asked.
pub fn draw_trace(path: &Path, fig: &TraceFigure<'_>, rec: &TraceRecorder) -> Result<Vec<u8>> {
    let d = TraceData::new(rec, fig.error_unit.0);
    let mut panels: Vec<Panel> = fig
        .axes
        .iter()
        .map(|&ax| axis_panel(fig, rec, &d, ax))
        .collect();
    if fig.truth {
        panels.push(error_panel(fig, rec, &d));
    }
    if fig.temperature {
        panels.push(Panel {
            title: "temperature".into(),
            x_label: "time (s)".into(),
            y_label: "T (°C)".into(),
            series: vec![Series {
                label: "sensor temperature".into(),
                color: RED,
                points: &d.temp_lines,
                width: 2,
            }],
            hlines: vec![],
            bands: vec![],
            under: vec![],
            y_range: None,
        });
    }
    let height = 300 * panels.len() as u32 + 60;
    draw(path, &fig.title, &panels, (1100, height))
}
