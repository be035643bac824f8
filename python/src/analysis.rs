//! Allan deviation and calibration of arrays: the library's analyses, the GIL released,
//! results as the library's serde values (JSON), the same as `allan --json` and
//! `calibrate --json` give for a recording of the same samples.

use accelsim::analysis::allan::{analyse_with, factors_for_taus, FitOptions};
use accelsim::analysis::allan_report::{AllanColumn, AllanReport};
use accelsim::analysis::calibrate::{StillOptions, DEFAULT_THRESHOLD_FACTOR};
use accelsim::analysis::calibrate_report::{calibrate_recording, Method, Settings, Source};
use numpy::PyReadonlyArray2;
use pyo3::prelude::*;

use crate::value_error;

/// Overlapping Allan deviation of each column of `x` (N, k) sampled at `rate` Hz (unit of
/// `x`, m/s² for accelerations), at averaging times `taus` s (None: octave-spaced τ),
/// χ² intervals at `confidence`, the white / instability / random-walk fit with
/// `replicates` bootstrap replicates. Returns the `AllanReport` as JSON, and its text.
#[pyfunction]
#[pyo3(signature = (x, rate, names, taus=None, confidence=accelsim::analysis::allan::DEFAULT_CONFIDENCE,
    replicates=accelsim::analysis::allan::DEFAULT_REPLICATES))]
pub fn allan_json(
    py: Python<'_>,
    x: PyReadonlyArray2<'_, f64>,
    rate: f64,
    names: Vec<String>,
    taus: Option<Vec<f64>>,
    confidence: f64,
    replicates: usize,
) -> PyResult<(String, String)> {
    let a = x.as_array();
    let cols: Vec<Vec<f64>> = (0..a.ncols()).map(|j| a.column(j).to_vec()).collect();
    if names.len() != cols.len() {
        return Err(value_error(format!(
            "{} names for {} columns",
            names.len(),
            cols.len()
        )));
    }
    let samples = a.nrows();
    py.detach(|| {
        let factors = match &taus {
            Some(t) => Some(
                factors_for_taus(t, rate, samples)
                    .map_err(|e| value_error(format!("taus: {e}")))?,
            ),
            None => None,
        };
        let mut columns = Vec::new();
        for (name, y) in names.iter().zip(&cols) {
            let analysis = analyse_with(
                y,
                rate,
                factors.as_deref(),
                confidence,
                &FitOptions {
                    replicates,
                    ..FitOptions::default()
                },
            )
            .map_err(|e| value_error(format!("column {name}: {e}")))?;
            columns.push(AllanColumn::new(name.clone(), analysis));
        }
        let report = AllanReport {
            path: "<array>".into(),
            samples,
            rate_hz: rate,
            rate_source: "given".into(),
            unit_note: "m/s²".into(),
            confidence,
            columns,
        };
        let json = serde_json::to_string(&report).map_err(value_error)?;
        Ok((json, report.to_text()))
    })
}

/// Still detection and six- or multi-position calibration of `x` (N, 3) m/s² sampled at
/// `rate` Hz under local gravity `gravity` m/s². Returns the `CalibrationReport` as JSON,
/// its text and the parameters file (TOML, as `calibrate -o params.toml` writes it).
#[pyfunction]
#[pyo3(signature = (x, rate, gravity, method="multi", window=1.0, threshold=DEFAULT_THRESHOLD_FACTOR,
    min_still=0.0, max_tilt=accelsim::analysis::calibrate::DEFAULT_MAX_TILT_DEG))]
#[allow(clippy::too_many_arguments)]
pub fn calibrate_json(
    py: Python<'_>,
    x: PyReadonlyArray2<'_, f64>,
    rate: f64,
    gravity: f64,
    method: &str,
    window: f64,
    threshold: f64,
    min_still: f64,
    max_tilt: f64,
) -> PyResult<(String, String, String)> {
    let a = x.as_array();
    if a.ncols() != 3 {
        return Err(value_error(format!(
            "calibrate: x has {} columns: give the x, y, z columns (N, 3)",
            a.ncols()
        )));
    }
    let method = match method {
        "six" => Method::Six,
        "multi" => Method::Multi,
        _ => {
            return Err(value_error(format!(
                "method `{method}`: valid are six, multi"
            )))
        }
    };
    if !(window.is_finite() && window > 0.0) {
        return Err(value_error(format!(
            "window {window}: must be a positive finite time (e.g. 1 s)"
        )));
    }
    if !(threshold.is_finite() && threshold > 1.0) {
        return Err(value_error(format!("threshold {threshold}: must be a finite number > 1 (the default is {DEFAULT_THRESHOLD_FACTOR})")));
    }
    if !(min_still.is_finite() && min_still >= 0.0) {
        return Err(value_error(format!(
            "min_still {min_still}: must be 0 s or a positive finite time"
        )));
    }
    if !(max_tilt.is_finite() && max_tilt > 0.0 && max_tilt < 90.0) {
        return Err(value_error(format!(
            "max_tilt {max_tilt}: must be an angle in degrees between 0 and 90 (default 15)"
        )));
    }
    if !(rate.is_finite() && rate > 0.0) {
        return Err(value_error(format!(
            "rate {rate}: must be a positive finite number of Hz"
        )));
    }
    let samples: Vec<[f64; 3]> = a.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect();
    py.detach(|| {
        let settings = Settings {
            source: Source {
                path: "<array>".into(),
                rate_hz: rate,
                rate_source: "given".into(),
                columns: vec!["x".into(), "y".into(), "z".into()],
                unit_note: "m/s²".into(),
            },
            gravity_mps2: gravity,
            gravity_source: "given".into(),
            still: StillOptions {
                window_s: window,
                threshold_factor: threshold,
                min_length_s: min_still,
                trim_s: None,
            },
            method,
            max_tilt_deg: max_tilt,
        };
        let report = calibrate_recording(&samples[..], &settings)
            .map_err(|e| value_error(format!("{}: {}", e.step, e.source)))?;
        let json = serde_json::to_string(&report).map_err(value_error)?;
        Ok((json, report.to_text(), report.params_file().to_toml()))
    })
}
