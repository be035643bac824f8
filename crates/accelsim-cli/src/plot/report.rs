//! The figures of `accelsim report` that other commands do not draw: the finalists' error
//! budgets as stacked bars, and a navigation error envelope over mission time.

use std::path::Path;

use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::full_palette::{BROWN, GREY, ORANGE, PURPLE};

use super::{render_to, Painter};

/// One stacked bar: the part, a note written above the bar, and (term, share) segments.
pub struct BudgetBar {
    pub part: String,
    pub note: String,
    pub shares: Vec<(String, f64)>,
}

/// Term colours, in the order of the budget's lines.
const TERM_COLORS: [RGBColor; 7] = [BLUE, ORANGE, GREEN, RED, PURPLE, BROWN, GREY];

/// Horizontal stacked bars of the shares (0 … 100 %) of each finalist's mean square, one
/// colour per term, with a legend.
pub fn draw_budget(path: &Path, title: &str, bars: &[BudgetBar]) -> Result<Vec<u8>> {
    let terms = bars.first().map_or(0, |b| b.shares.len()) as u32;
    let h = 110 + 70 * bars.len() as u32 + 22 * terms;
    render_to(path, (1000, h.max(320)), &BudgetPainter { title, bars })
}

struct BudgetPainter<'a> {
    title: &'a str,
    bars: &'a [BudgetBar],
}

impl Painter for BudgetPainter<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e}");
        root.fill(&WHITE).map_err(e)?;
        let titled = root.titled(self.title, ("sans-serif", 18)).map_err(e)?;
        let terms = self.bars.first().map_or(0, |b| b.shares.len());
        let (top, legend) =
            titled.split_vertically(titled.dim_in_pixel().1 - 22 * terms as u32 - 20);
        let n = self.bars.len();
        let mut chart = ChartBuilder::on(&top)
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(160)
            .build_cartesian_2d(0.0..1.0, 0.0..n as f64)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("share of the mean square of the metric")
            .x_label_formatter(&|x| format!("{:.0} %", 100.0 * x))
            .y_labels(0)
            .disable_y_mesh()
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        for (k, bar) in self.bars.iter().enumerate() {
            let y = (n - 1 - k) as f64;
            let mut x = 0.0;
            for (j, (_, share)) in bar.shares.iter().enumerate() {
                let c = TERM_COLORS[j % TERM_COLORS.len()];
                chart
                    .draw_series([Rectangle::new(
                        [(x, y + 0.15), (x + share, y + 0.65)],
                        c.mix(0.75).filled(),
                    )])
                    .map_err(e)?;
                x += share;
            }
            chart
                .draw_series([Text::new(
                    bar.note.clone(),
                    (0.004, y + 0.9),
                    ("sans-serif", 13).into_font(),
                )])
                .map_err(e)?;
            let (px, py) = chart.backend_coord(&(0.0, y + 0.4));
            root.draw(&Text::new(
                bar.part.clone(),
                (px - 150, py - 7),
                ("sans-serif", 14).into_font(),
            ))
            .map_err(e)?;
        }
        // The legend: one swatch per term, under the chart.
        if let Some(first) = self.bars.first() {
            for (j, (term, _)) in first.shares.iter().enumerate() {
                let c = TERM_COLORS[j % TERM_COLORS.len()];
                let y = 4 + 22 * j as i32;
                legend
                    .draw(&Rectangle::new(
                        [(180, y), (200, y + 14)],
                        c.mix(0.75).filled(),
                    ))
                    .map_err(e)?;
                legend
                    .draw(&Text::new(
                        term.clone(),
                        (208, y),
                        ("sans-serif", 14).into_font(),
                    ))
                    .map_err(e)?;
            }
        }
        Ok(())
    }
}

/// A navigation error over time: median and band per time, and an optional limit up to a
/// time (the requirement is on the largest error up to it).
pub struct EnvelopeFigure<'a> {
    pub title: String,
    pub y_label: String,
    pub t_s: &'a [f64],
    pub median: &'a [f64],
    pub low: &'a [f64],
    pub high: &'a [f64],
    pub band_label: String,
    /// (limit, up to time s, label).
    pub limit: Option<(f64, f64, String)>,
}

/// Median (line) and band (shaded) over mission time in minutes, the limit as a red
/// dashed line up to its time.
pub fn draw_envelope(path: &Path, fig: &EnvelopeFigure<'_>) -> Result<Vec<u8>> {
    render_to(path, (1000, 560), fig)
}

impl Painter for EnvelopeFigure<'_> {
    fn paint<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<()>
    where
        DB::ErrorType: 'static,
    {
        let e = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e}");
        root.fill(&WHITE).map_err(e)?;
        let minutes = |t: f64| t / 60.0;
        let t1 = self.t_s.last().copied().map_or(1.0, minutes).max(1e-3);
        let mut y1 = self.high.iter().copied().fold(0.0, f64::max);
        if let Some((l, _, _)) = &self.limit {
            y1 = y1.max(*l);
        }
        let y1 = if y1 > 0.0 { y1 * 1.15 } else { 1.0 };
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 17))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(74)
            .build_cartesian_2d(0.0..t1, 0.0..y1)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("mission time after the alignment (min)")
            .y_desc(&self.y_label)
            .label_style(("sans-serif", 13))
            .axis_desc_style(("sans-serif", 14))
            .draw()
            .map_err(e)?;
        let band: Vec<(f64, f64)> = self
            .t_s
            .iter()
            .zip(self.high)
            .map(|(t, h)| (minutes(*t), *h))
            .chain(
                self.t_s
                    .iter()
                    .zip(self.low)
                    .rev()
                    .map(|(t, l)| (minutes(*t), *l)),
            )
            .collect();
        let band_color = BLUE.mix(0.2);
        chart
            .draw_series([Polygon::new(band, band_color.filled())])
            .map_err(e)?
            .label(self.band_label.clone())
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 6), (x + 18, y + 6)], band_color.filled())
            });
        chart
            .draw_series(LineSeries::new(
                self.t_s
                    .iter()
                    .zip(self.median)
                    .map(|(t, m)| (minutes(*t), *m)),
                BLUE.stroke_width(2),
            ))
            .map_err(e)?
            .label("median over the members")
            .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], BLUE.stroke_width(2)));
        if let Some((l, at, label)) = &self.limit {
            chart
                .draw_series(DashedLineSeries::new(
                    [(0.0, *l), (minutes(*at).min(t1), *l)],
                    8,
                    5,
                    RED.stroke_width(2),
                ))
                .map_err(e)?
                .label(label.clone())
                .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], RED.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(e)?;
        Ok(())
    }
}
