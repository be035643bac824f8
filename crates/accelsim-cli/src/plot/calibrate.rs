//! The calibration figure of a [`CalibrationReport`]: the gravity-norm error |ā_w| − g
//! of every still window before and after, and the leave-one-out predictions.

use std::path::Path;

use accelsim::analysis::calibrate::spread;
use accelsim::analysis::calibrate_report::{no_neg_zero, CalibrationReport, WindowRow};
use accelsim::spec::units::STANDARD_GRAVITY_MPS2;
use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::plot;

/// mg per m/s².
const MG: f64 = 1e3 / STANDARD_GRAVITY_MPS2;

/// Renders the figure in memory (PNG or SVG bytes by `path`'s extension); the caller
/// stages the bytes with the command's other outputs.
pub fn render_plot(path: &Path, report: &CalibrationReport) -> Result<Vec<u8>> {
    let (before, after, loo) = report.norm_errors_mps2();
    let (file, windows, method) = (
        report.source.path.as_str(),
        report.windows.as_slice(),
        report.method.name(),
    );
    let (before, after, loo) = (&before[..], &after[..], &loo[..]);
    plot::encode(
        path,
        (1100, 800),
        |root| draw(root, file, windows, before, after, loo, method),
        |root| draw(root, file, windows, before, after, loo, method),
    )
    .map_err(|e| e.context(format!("cannot plot to {}", path.display())))
}

/// Points (window number, mg), colour, legend.
type PointSeries<'a> = (&'a Vec<(f64, f64)>, RGBColor, String);

/// A panel: area, caption, series (points, colour, legend).
type Panel<'a, DB> = (
    &'a DrawingArea<DB, Shift>,
    &'static str,
    Vec<(&'a Vec<(f64, f64)>, RGBColor, String)>,
);

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    file: &str,
    windows: &[WindowRow],
    before: &[f64],
    after: &[f64],
    loo: &[Option<f64>],
    method: &str,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e}");
    root.fill(&WHITE).map_err(err)?;
    let name = Path::new(file)
        .file_name()
        .map_or(file.to_string(), |n| n.to_string_lossy().into_owned());
    let title = format!(
        "Gravity-norm error per still window — {name} ({} calibration, {} windows)",
        if method == "six" {
            "six-position"
        } else {
            "multi-position"
        },
        windows.len()
    );
    let root = root
        .titled(
            &title,
            ("sans-serif", 22).into_font().style(FontStyle::Bold),
        )
        .map_err(err)?;
    let (top, bottom) = root.split_vertically(size_half(&root));
    let sb = spread(before);
    let sa = spread(after);
    let to_mg = |v: &[f64]| -> Vec<(f64, f64)> {
        v.iter()
            .enumerate()
            .map(|(k, e)| ((k + 1) as f64, e * MG))
            .collect()
    };
    let (pb, pa) = (to_mg(before), to_mg(after));
    let pl: Vec<(f64, f64)> = loo
        .iter()
        .enumerate()
        .filter_map(|(k, e)| e.map(|e| ((k + 1) as f64, e * MG)))
        .collect();
    let sl = spread(&pl.iter().map(|p| p.1 / MG).collect::<Vec<_>>());
    let mut after = vec![(
        &pa,
        plot::BLUE,
        format!(
            "after (fitted): mean {} mg, std {:.3} mg",
            no_neg_zero(format!("{:+.3}", sa.mean_mps2 * MG)),
            sa.std_mps2 * MG
        ),
    )];
    if pl.len() >= 2 {
        after.push((
            &pl,
            plot::GREEN,
            format!(
                "leave-one-out prediction ({} windows): std {:.3} mg",
                pl.len(),
                sl.std_mps2 * MG
            ),
        ));
    }
    // The fitted windows alone are a zoom on the top panel's "after"; with the
    // leave-one-out predictions (each window predicted by the fit of the others: larger,
    // the honest out-of-sample error) the scale is theirs, so the caption says what it is.
    let caption = if after.len() > 1 {
        "after calibration: fitted, and each window predicted by the others"
    } else {
        "after calibration (zoomed)"
    };
    let panels: [Panel<'_, DB>; 2] = [
        (
            &top,
            "before and after",
            vec![
                (
                    &pb,
                    plot::ORANGE,
                    format!(
                        "before: std {:.2} mg, max |error| {:.2} mg",
                        sb.std_mps2 * MG,
                        sb.max_abs_mps2 * MG
                    ),
                ),
                (
                    &pa,
                    plot::BLUE,
                    format!(
                        "after: std {:.3} mg, max |error| {:.3} mg",
                        sa.std_mps2 * MG,
                        sa.max_abs_mps2 * MG
                    ),
                ),
            ],
        ),
        (&bottom, caption, after),
    ];
    for (area, caption, series) in panels {
        draw_panel(area, caption, series, windows.len())?;
    }
    Ok(())
}

/// One panel: window numbers on x, |ā| − g (mg) on y, the zero line, each series as
/// points (joined when complete), the legend in a band kept free above the data.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    series: Vec<PointSeries<'_>>,
    windows: usize,
) -> Result<()>
where
    DB::ErrorType: 'static,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| anyhow!("{e}");
    let n = windows.max(1) as f64;
    let (lo, hi) = series
        .iter()
        .flat_map(|(pts, _, _)| pts.iter().map(|p| p.1))
        .chain(std::iter::once(0.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    let span = (hi - lo).max(1e-3);
    // Room above for the legend.
    let (y0, y1) = (lo - 0.1 * span, hi + 0.45 * span);
    let mut chart = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 18))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(80)
        .build_cartesian_2d(0.5..n + 0.5, y0..y1)
        .map_err(err)?;
    let y_dec = if span < 1.0 {
        3
    } else if span < 10.0 {
        2
    } else if span < 100.0 {
        1
    } else {
        0
    };
    chart
        .configure_mesh()
        .x_desc("still window (number, in time order)")
        .y_desc("|ā| − g (mg)")
        .x_labels(windows.clamp(2, 30))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| no_neg_zero(format!("{v:.y_dec$}")))
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(238, 238, 238))
        .bold_line_style(RGBColor(210, 210, 210))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(std::iter::once(PathElement::new(
            vec![(0.5, 0.0), (n + 0.5, 0.0)],
            ShapeStyle::from(&plot::GREY).stroke_width(1),
        )))
        .map_err(err)?;
    for (pts, color, label) in series {
        // Lines only join complete series (a gap is not interpolated).
        if pts.len() == windows {
            let line = ShapeStyle::from(&color.mix(0.5)).stroke_width(1);
            chart
                .draw_series(std::iter::once(PathElement::new(pts.clone(), line)))
                .map_err(err)?;
        }
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 5, color.filled())))
            .map_err(err)?
            .label(label)
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, color.filled()));
    }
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

fn size_half<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>) -> i32 {
    (area.dim_in_pixel().1 / 2) as i32
}
