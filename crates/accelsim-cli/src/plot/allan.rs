//! The Allan-deviation figure of an [`AllanReport`]'s columns: log-log ADEV with its
//! confidence band, the fit σ²(τ) = ν²/(2τ) + F² + K²·τ/3 and its terms, slope guides.

use std::path::Path;

use accelsim::analysis::allan_report::{sig, AllanColumn};
use accelsim::spec::units::STANDARD_GRAVITY_MPS2;
use anyhow::{anyhow, bail, Result};
use plotters::coord::combinators::LogCoord;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::plot;

/// µg per m/s².
const UG: f64 = 1e6 / STANDARD_GRAVITY_MPS2;

/// Renders the figure in memory (PNG or SVG bytes by `path`'s extension); the caller
/// stages the bytes with the command's other outputs.
pub fn render_plot(path: &Path, file: &str, results: &[AllanColumn]) -> Result<Vec<u8>> {
    plot::encode(
        path,
        (1100, 760),
        |root| draw(root, file, results),
        |root| draw(root, file, results),
    )
    .map_err(|e| e.context(format!("cannot plot to {}", path.display())))
}

/// Log-axis tick label: plain decimals for 0.001 … 1000, else powers of ten written as
/// such (10⁴, 2×10⁵, 10⁻⁵), so that an axis never mixes `10000` with `1e5`.
fn log_tick(v: f64) -> String {
    if v <= 0.0 || !v.is_finite() {
        return String::new();
    }
    // Two significant digits, without trailing zeros.
    let plain = |v: f64| accelsim::spec::compare::sig(v, 2);
    let e = v.log10();
    if (-3.0..4.0).contains(&e) {
        return plain(v);
    }
    let sup = |c: char| match c {
        '-' => '⁻',
        d => ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'][d as usize - '0' as usize],
    };
    let n = e.floor() as i32;
    let power = format!("10{}", n.to_string().chars().map(sup).collect::<String>());
    let m = v / 10f64.powi(n);
    if (m - m.round()).abs() < 1e-9 && m.round() == 1.0 {
        power
    } else {
        format!("{}×{power}", plain(m))
    }
}

/// A fitted component line: key, colour, σ(τ).
type Part<'a> = (&'static str, RGBColor, Box<dyn Fn(f64) -> f64 + 'a>);

/// Width the legend box takes, pixels (its longest line, the slope guides', and markers).
const LEGEND_PX: f64 = 480.0;

/// The plotted ranges (τ in s, σ in µg) over every point, band and fitted floor, with
/// room at the top right for a legend of `entries` lines on a plot `plot_px` = (width,
/// height) pixels: the top is raised only as far as the data under the legend's corner
/// (the right [`LEGEND_PX`] of the width) needs, not above the highest point anywhere.
fn ranges(
    results: &[AllanColumn],
    entries: usize,
    plot_px: (f64, f64),
) -> Result<(f64, f64, f64, f64)> {
    let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, 0.0f64, f64::INFINITY, 0.0f64);
    for r in results {
        for p in &r.analysis.points {
            x0 = x0.min(p.tau_s);
            x1 = x1.max(p.tau_s);
            if p.adev > 0.0 {
                y0 = y0.min(p.ci_low.max(p.adev * 0.05));
                y1 = y1.max(p.ci_high.min(p.adev * 20.0));
            }
        }
        // Show an identified floor even below the points.
        if let Some(f) = &r.analysis.fit {
            if f.floor.resolved && f.floor.value > 0.0 {
                y0 = y0.min(f.floor.value);
            }
        }
    }
    if !(x1 > 0.0 && y1 > 0.0) {
        bail!("nothing to plot: the ADEV is zero at every τ");
    }
    if x1 <= x0 {
        x0 /= 2.0;
        x1 *= 2.0;
    }
    let (x0, x1) = (x0 / 1.4, x1 * 1.4);
    // Below the data: room for the slope guides.
    let (y0, y1) = (y0 * UG / 4.0, y1 * UG * 1.6);
    // The legend's share of the (log) height and width, in the upper right corner.
    let f = ((20.0 * entries as f64 + 16.0) / plot_px.1).min(0.6);
    let w = (LEGEND_PX / plot_px.0).min(1.0);
    let x_cut = x0 * (x1 / x0).powf(1.0 - w);
    // The highest the data reach under the legend: points, bands and the fits (up to the
    // right edge, where a random walk rises).
    let mut under = 0.0f64;
    for r in results {
        for p in r.analysis.points.iter().filter(|p| p.tau_s >= x_cut) {
            if p.adev > 0.0 {
                under = under.max(p.ci_high.min(p.adev * 20.0));
            }
        }
        if let Some(fit) = &r.analysis.fit {
            for t in r.analysis.points.iter().map(|p| p.tau_s).chain([x1]) {
                if t >= x_cut {
                    under = under.max(fit.adev(t));
                }
            }
        }
    }
    // The top such that the data under the legend stay below its box: in log height,
    // ln y_under ≤ ln y1 − f·(ln y1 − ln y0).
    let under = under * UG * 1.6;
    let needed = if under > 0.0 {
        ((under.ln() - f * y0.ln()) / (1.0 - f)).exp()
    } else {
        y1
    };
    Ok((x0, x1, y0, y1.max(needed)))
}

/// Legend lines: per column band, points and fit; the fit's components for one column;
/// the slope guides.
fn legend_entries(results: &[AllanColumn]) -> usize {
    let single = results.len() == 1;
    let comps = results
        .first()
        .and_then(|r| r.analysis.fit.as_ref())
        .map_or(0, |f| {
            [&f.white, &f.floor, &f.random_walk]
                .iter()
                .filter(|c| c.resolved && c.value > 0.0)
                .count()
        });
    3 * results.len() + if single { comps } else { 0 } + 1
}

type LogChart<'a, DB> = ChartContext<'a, DB, Cartesian2d<LogCoord<f64>, LogCoord<f64>>>;

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    file: &str,
    results: &[AllanColumn],
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e}");
    root.fill(&WHITE).map_err(err)?;
    let name = Path::new(file)
        .file_name()
        .map_or(file.to_string(), |n| n.to_string_lossy().into_owned());
    let first = &results[0].analysis;
    let title = format!(
        "Allan deviation — {name}: {} samples at {} Hz",
        first.samples, first.rate_hz
    );
    let root = root
        .titled(
            &title,
            ("sans-serif", 24).into_font().style(FontStyle::Bold),
        )
        .map_err(err)?;
    let (width, height) = root.dim_in_pixel();
    // Less the label areas (90 px left, 56 px below) and the margins (16 px each side).
    let plot_px = (width as f64 - 90.0 - 32.0, height as f64 - 56.0 - 32.0);
    let (x0, x1, y0, y1) = ranges(results, legend_entries(results), plot_px)?;
    let mut chart = ChartBuilder::on(&root)
        .margin(16)
        .x_label_area_size(56)
        .y_label_area_size(90)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("averaging time τ (s)")
        .y_desc("Allan deviation σ(τ) (µg)")
        .x_label_formatter(&|v| log_tick(*v))
        .y_label_formatter(&|v| log_tick(*v))
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw()
        .map_err(err)?;
    let colors = [
        plot::BLUE,
        plot::ORANGE,
        plot::GREEN,
        plot::PURPLE,
        plot::RED,
    ];
    let range = (x0, x1, y0, y1);
    for (ci, r) in results.iter().enumerate() {
        draw_column(
            &mut chart,
            r,
            colors[ci % colors.len()],
            results.len() == 1,
            range,
        )?;
    }
    draw_slope_guides(&mut chart, range)?;
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .draw()
        .map_err(err)?;
    Ok(())
}

/// Reference slopes −½ (white noise), 0 (bias instability), +½ (random walk), drawn over
/// one decade of τ (or a third of the τ range) in the lower left, below the data.
fn draw_slope_guides<DB: DrawingBackend>(
    chart: &mut LogChart<'_, DB>,
    (x0, x1, y0, _): (f64, f64, f64, f64),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e}");
    let k = (x1 / x0).powf(1.0 / 3.0).min(10.0);
    let gx = x0 * 1.3;
    let gy = y0 * 1.3 * k.sqrt();
    let style = ShapeStyle::from(&plot::GREY).stroke_width(1);
    for (slope, text) in [(-0.5, "−½"), (0.0, "0"), (0.5, "+½")] {
        let pts: Vec<(f64, f64)> = (0..=20)
            .map(|j| gx * k.powf(j as f64 / 20.0))
            .map(|x| (x, gy * (x / gx).powf(slope)))
            .collect();
        let end = pts[pts.len() - 1];
        let drawn = chart
            .draw_series(
                pts.windows(2)
                    .step_by(2)
                    .map(move |w| PathElement::new(w.to_vec(), style)),
            )
            .map_err(err)?;
        if slope == 0.0 {
            drawn
                .label("slope guides −½ (white), 0 (bias instability), +½ (random walk)")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 10, y)], style));
        }
        chart
            .draw_series(std::iter::once(Text::new(
                text,
                (end.0 * 1.08, end.1),
                ("sans-serif", 15).into_font().color(&plot::GREY),
            )))
            .map_err(err)?;
    }
    Ok(())
}

/// One column: confidence band, estimates, fit (and, for a single column, the fit's terms).
fn draw_column<DB: DrawingBackend>(
    chart: &mut LogChart<'_, DB>,
    r: &AllanColumn,
    color: RGBColor,
    single: bool,
    (x0, x1, y0, y1): (f64, f64, f64, f64),
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e}");
    let conf = r.analysis.confidence;
    let pts: Vec<_> = r.analysis.points.iter().filter(|p| p.adev > 0.0).collect();
    // Confidence band.
    let mut band: Vec<(f64, f64)> = pts.iter().map(|p| (p.tau_s, p.ci_high * UG)).collect();
    band.extend(
        pts.iter()
            .rev()
            .map(|p| (p.tau_s, p.ci_low.max(y0 / UG) * UG)),
    );
    let band_label = format!("{} {:.0} % confidence band", r.name, 100.0 * conf);
    chart
        .draw_series(std::iter::once(Polygon::new(
            band,
            color.mix(0.18).filled(),
        )))
        .map_err(err)?
        .label(band_label)
        .legend(move |(x, y)| {
            Rectangle::new([(x, y - 6), (x + 24, y + 6)], color.mix(0.3).filled())
        });
    // Estimates.
    chart
        .draw_series(
            pts.iter()
                .map(|p| Circle::new((p.tau_s, p.adev * UG), 4, color.filled())),
        )
        .map_err(err)?
        .label(format!("{} overlapping ADEV", r.name))
        .legend(move |(x, y)| Circle::new((x + 12, y), 4, color.filled()));
    let Some(f) = &r.analysis.fit else {
        return Ok(());
    };
    let n_line = 120;
    let line = |g: &dyn Fn(f64) -> f64| -> Vec<(f64, f64)> {
        (0..=n_line)
            .map(|k| x0 * (x1 / x0).powf(k as f64 / n_line as f64))
            .map(|t| (t, g(t) * UG))
            .filter(|&(_, v)| v >= y0 && v <= y1)
            .collect()
    };
    let sum_style = ShapeStyle::from(&color).stroke_width(3);
    chart
        .draw_series(std::iter::once(PathElement::new(
            line(&|t| f.adev(t)),
            sum_style,
        )))
        .map_err(err)?
        .label(if single {
            "fit: the noise, ν + F + K".to_string()
        } else {
            format!("{} fit", r.name)
        })
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], sum_style));
    if !single {
        return Ok(());
    }
    // Where a low-pass shapes the record, the noise model sits above the data at the
    // shortest fitted τ; the fit itself, with the low-pass's tail c₃/τ², over its τ range.
    if f.low_pass_term != 0.0 {
        let (lo, hi) = f.tau_range_s;
        let tail_style = ShapeStyle::from(&plot::GREY).stroke_width(1);
        let n = 60;
        let with_tail: Vec<(f64, f64)> = (0..=n)
            .map(|k| lo * (hi / lo).powf(k as f64 / n as f64))
            .filter_map(|t| {
                let v = f.parts(t).iter().sum::<f64>() + f.low_pass_term / (t * t);
                (v > 0.0).then(|| (t, v.sqrt() * UG))
            })
            .filter(|&(t, v)| t >= x0 && t <= x1 && v >= y0 && v <= y1)
            .collect();
        chart
            .draw_series(std::iter::once(PathElement::new(with_tail, tail_style)))
            .map_err(err)?
            .label("fit with the low-pass's tail c₃/τ², over the τ fitted")
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], tail_style));
    }
    let parts: [Part<'_>; 3] = [
        ("white", plot::GREEN, Box::new(|t| f.parts(t)[0].sqrt())),
        ("floor", plot::PURPLE, Box::new(|t| f.parts(t)[1].sqrt())),
        ("rw", plot::RED, Box::new(|t| f.parts(t)[2].sqrt())),
    ];
    let labels = [
        format!(
            "white ν = {} µg/√Hz (one-sided)",
            sig(f.white.value * UG, 3)
        ),
        format!(
            "bias instability floor F = {} µg (B = {} µg)",
            sig(f.floor.value * UG, 3),
            sig(f.flicker_b() * UG, 3)
        ),
        format!(
            "random walk K = {} µg·√Hz",
            sig(f.random_walk.value * UG, 3)
        ),
    ];
    for ((key, c, g), label) in parts.iter().zip(labels) {
        let comp = match *key {
            "white" => &f.white,
            "floor" => &f.floor,
            _ => &f.random_walk,
        };
        // Only identified terms are drawn (a term not identified has only a bound).
        if !comp.resolved || comp.value <= 0.0 {
            continue;
        }
        let style = ShapeStyle::from(c).stroke_width(2);
        let pts = line(g.as_ref());
        // Dashed: every other segment.
        let segs: Vec<Vec<(f64, f64)>> = pts.windows(2).step_by(2).map(|w| w.to_vec()).collect();
        chart
            .draw_series(segs.into_iter().map(move |s| PathElement::new(s, style)))
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 10, y)], style));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use accelsim::analysis::allan::{analyse_owned, FitOptions, DEFAULT_CONFIDENCE};
    use accelsim::analysis::allan_report::AllanColumn;

    /// A record of white noise (σ per sample, m/s²) and, with `walk`, a random walk, at
    /// 100 Hz, analysed at the octaves.
    fn column(walk: f64) -> AllanColumn {
        let mut y = vec![0.0; 200_000];
        accelsim::signal::normals::NormalStream::from_key(3).fill(&mut y);
        let mut b = 0.0;
        for v in &mut y {
            b += walk * *v * 0.3;
            *v = 0.02 * *v + b;
        }
        let options = FitOptions {
            replicates: 0,
            ..FitOptions::default()
        };
        let a = analyse_owned(y, 100.0, None, DEFAULT_CONFIDENCE, &options).unwrap();
        AllanColumn::new("az".into(), a)
    }

    #[test]
    fn the_legend_takes_room_only_where_the_data_reach_under_it() {
        let plot = (978.0, 672.0);
        for (walk, raised) in [(0.0, false), (2e-4, true)] {
            let col = column(walk);
            let entries = super::legend_entries(std::slice::from_ref(&col));
            let (x0, x1, y0, y1) =
                super::ranges(std::slice::from_ref(&col), entries, plot).unwrap();
            let top = col
                .analysis
                .points
                .iter()
                .map(|p| p.ci_high.min(p.adev * 20.0))
                .fold(0.0f64, f64::max)
                * super::UG
                * 1.6;
            // A falling ADEV leaves the upper right free: no room added above the data.
            assert_eq!(
                y1 > top * 1.0001,
                raised,
                "walk {walk}: top {y1} against {top}"
            );
            // Under the legend's box (the right LEGEND_PX, the top f of the log height),
            // no point or band.
            let f = (20.0 * entries as f64 + 16.0) / plot.1;
            let x_cut = x0 * (x1 / x0).powf(1.0 - super::LEGEND_PX / plot.0);
            let floor = (y1.ln() - f * (y1.ln() - y0.ln())).exp();
            for p in col.analysis.points.iter().filter(|p| p.tau_s >= x_cut) {
                assert!(
                    p.ci_high.min(p.adev * 20.0) * super::UG < floor,
                    "walk {walk}, τ {}",
                    p.tau_s
                );
            }
        }
    }

    #[test]
    fn log_ticks_are_plain_or_powers_of_ten_never_both_kinds_of_number() {
        let t = super::log_tick;
        assert_eq!([t(0.01), t(1.0), t(1000.0)], ["0.01", "1", "1000"]);
        assert_eq!(
            [t(1e4), t(1e5), t(2e4), t(1e-5)],
            ["10⁴", "10⁵", "2×10⁴", "10⁻⁵"]
        );
    }
}
