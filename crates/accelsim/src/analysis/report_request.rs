//! The requirements file of `accelsim report`: requirements, mission, calibration and
//! candidates of a part selection in one TOML file, read strictly (an unknown key, a
//! value of the wrong dimension or out of range is an error naming the file, line, column
//! and field, and what is valid).
//!
//! ```text
//! title = "Free-inertial leg of 10 min"     # optional: the report's heading
//!
//! [requirements]                            # at least one; the vocabulary of `compare`
//! position_error = "200 m @ 10 min"         # --position-error: horizontal, largest up to t
//! velocity_error = "1 m/s @ 10 min"         # --velocity-error (m/s, mm/s or km/h)
//! tilt = "0.5 deg"                          # --tilt --heading-independent
//! percentile = 95                           # --percentile (0 < p < 100)
//!
//! [mission]
//! duration = "10 min"                       # --duration (default: the latest requirement)
//! rate = "100 Hz"                           # --rate (a digital part: its lowest ODR ≥ it)
//! site = "kyiv"                             # --site: kyiv or "LAT,LON[,HEIGHT]"
//! orientation = [0, 0, 0]                   # --orientation: roll, pitch, yaw in degrees
//! alignment = "60 s"                        # --alignment
//! nav_rate = "10 Hz"                        # --nav-rate
//! baro = true                               # --baro
//! operating_temperature = "-20 degC .. 60 degC"   # --operating-temperature
//!
//! [calibration]
//! method = "six"                            # --calibrate: six, multi or none
//! temperature = "25 degC"                   # --calibration-temperature
//!
//! [candidates]
//! parts = ["ADXL355", "BMI088", "my-part.toml"]   # catalog names or spec files (relative
//!                                                 # to this file)
//! members = 20                              # -n, per part
//! seed = 1                                  # --seed
//! tolerance = "normal"                      # --tolerance: normal or uniform
//! missing = "conservative"                  # --missing: zero or conservative (default zero)
//! finalists = 3                             # the best this many get budget, envelope, Allan
//!
//! [allan]
//! duration = "10 min"                       # the simulated still record of each finalist
//! ```
//!
//! Quantities are kept as text with the white space removed (`"200 m @ 10 min"` →
//! `200m@10min`), after they were checked here, so that the command line that reproduces
//! a number uses the very same words.

use std::path::Path;

use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::spec::line_col;
use crate::spec::units::{parse_quantity, Dimension};

/// Largest number of candidates in one report.
pub const MAX_CANDIDATES: usize = 64;
/// Largest number of members per candidate.
pub const MAX_MEMBERS: usize = 100_000;
/// Longest simulated Allan record, s (one day).
pub const MAX_ALLAN_S: f64 = 86_400.0;

/// A bad requirements file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}:{column}: {field}: {message}")]
pub struct RequestError {
    /// File.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
    /// Field (e.g. `requirements.position_error`).
    pub field: String,
    /// What is wrong and what is valid.
    pub message: String,
}

/// A parsed requirements file. Quantities are the file's text without white space, checked.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReportRequest {
    /// The file as given.
    pub file: String,
    /// Heading of the report.
    pub title: String,
    /// Horizontal position error limit, `LIMIT@TIME` (e.g. `200m@10min`).
    pub position_error: Option<String>,
    /// Horizontal velocity error limit, `LIMIT@TIME`.
    pub velocity_error: Option<String>,
    /// Heading-independent tilt limit over the mission (e.g. `0.5deg`).
    pub tilt: Option<String>,
    /// Percentile of the members that must meet each requirement, 0 … 100 exclusive.
    pub percentile: f64,
    /// Mission duration after the alignment (None: the latest requirement time).
    pub duration: Option<String>,
    /// Sample rate.
    pub rate: String,
    /// Site: `kyiv` or `LAT,LON[,HEIGHT]`.
    pub site: String,
    /// Orientation `ROLL,PITCH,YAW`, degrees.
    pub orientation: String,
    /// Alignment window.
    pub alignment: String,
    /// Navigation update rate.
    pub nav_rate: String,
    /// Baro-aided vertical channel.
    pub baro: bool,
    /// Operating temperature range `LOW..HIGH`.
    pub operating_temperature: Option<String>,
    /// Calibration: `six` or `multi` (None: uncalibrated).
    pub calibrate: Option<String>,
    /// Calibration temperature.
    pub calibration_temperature: String,
    /// Candidates: catalog names, or spec file paths resolved against the file's folder.
    pub parts: Vec<String>,
    /// Members per candidate.
    pub members: usize,
    /// Master seed.
    pub seed: u64,
    /// `normal` or `uniform`.
    pub tolerance: String,
    /// What a figure the spec does not give becomes (`--missing`): `zero` or `conservative`.
    pub missing: String,
    /// How many of the best candidates get the budget, envelope and Allan figures.
    pub finalists: usize,
    /// Duration of the simulated still record for the Allan curves.
    pub allan_duration: String,
    /// The same in seconds.
    pub allan_duration_s: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRequest {
    title: Option<String>,
    requirements: Spanned<RawRequirements>,
    mission: Option<RawMission>,
    calibration: Option<RawCalibration>,
    candidates: Spanned<RawCandidates>,
    allan: Option<RawAllan>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRequirements {
    position_error: Option<Spanned<String>>,
    velocity_error: Option<Spanned<String>>,
    tilt: Option<Spanned<String>>,
    percentile: Option<Spanned<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMission {
    duration: Option<Spanned<String>>,
    rate: Option<Spanned<String>>,
    site: Option<Spanned<String>>,
    orientation: Option<Spanned<Vec<f64>>>,
    alignment: Option<Spanned<String>>,
    nav_rate: Option<Spanned<String>>,
    baro: Option<bool>,
    operating_temperature: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCalibration {
    method: Option<Spanned<String>>,
    temperature: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawCandidates {
    parts: Spanned<Vec<Spanned<String>>>,
    members: Option<Spanned<i64>>,
    seed: Option<Spanned<i64>>,
    tolerance: Option<Spanned<String>>,
    missing: Option<Spanned<String>>,
    finalists: Option<Spanned<i64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAllan {
    duration: Option<Spanned<String>>,
}

struct Ctx<'a> {
    file: &'a str,
    text: &'a str,
}

/// `text` without white space.
fn compact(text: &str) -> String {
    text.split_whitespace().collect()
}

impl Ctx<'_> {
    fn err(&self, span: std::ops::Range<usize>, field: &str, message: String) -> RequestError {
        let (line, column) = line_col(self.text, span.start);
        RequestError {
            file: self.file.into(),
            line,
            column,
            field: field.into(),
            message,
        }
    }

    /// A positive quantity of dimension `dim` at most `max` (SI units), e.g. `10 min`.
    fn positive(
        &self,
        s: &Spanned<String>,
        text: &str,
        field: &str,
        dim: Dimension,
        max: f64,
    ) -> Result<f64, RequestError> {
        let bad = |m: String| self.err(s.span(), field, m);
        let q = parse_quantity(text)
            .map_err(|e| bad(format!("{e}; valid units: {}", dim.units().join(", "))))?;
        if q.dimension != dim {
            return Err(bad(format!(
                "`{text}` is {}, but {field} is {}; valid units: {}",
                q.dimension.describe(),
                dim.describe(),
                dim.units().join(", ")
            )));
        }
        if !(q.value > 0.0 && q.value <= max) {
            return Err(bad(format!(
                "`{text}` is out of range: give a value above 0 and at most {max:e} (SI units)"
            )));
        }
        Ok(q.value)
    }

    fn temperature(
        &self,
        s: &Spanned<String>,
        text: &str,
        field: &str,
    ) -> Result<f64, RequestError> {
        let q = parse_quantity(text)
            .ok()
            .filter(|q| q.dimension == Dimension::Temperature);
        match q {
            Some(q) if (-273.15..=1000.0).contains(&q.value) => Ok(q.value),
            _ => Err(self.err(
                s.span(),
                field,
                format!(
                    "`{text}`: give a temperature from -273.15 degC to 1000 degC, e.g. \"25 degC\""
                ),
            )),
        }
    }

    /// `LIMIT @ TIME`: the limit by `limit`, the time positive (at most a day).
    fn limit_at(
        &self,
        s: &Spanned<String>,
        field: &str,
        limit: impl Fn(&str) -> Result<f64, String>,
    ) -> Result<(String, f64), RequestError> {
        let text = compact(s.get_ref());
        let (l, t) = text.split_once('@').ok_or_else(|| {
            self.err(
                s.span(),
                field,
                format!(
                    "`{}`: give LIMIT @ TIME, e.g. \"200 m @ 10 min\"",
                    s.get_ref()
                ),
            )
        })?;
        limit(l).map_err(|m| self.err(s.span(), field, m))?;
        let at = self.positive(s, t, field, Dimension::Time, MAX_ALLAN_S)?;
        Ok((text, at))
    }

    /// A quantity text with a default.
    fn text_or(
        &self,
        s: Option<&Spanned<String>>,
        default: &str,
        field: &str,
        dim: Dimension,
        max: f64,
    ) -> Result<String, RequestError> {
        match s {
            None => Ok(default.to_string()),
            Some(s) => {
                let t = compact(s.get_ref());
                self.positive(s, &t, field, dim, max)?;
                Ok(t)
            }
        }
    }

    fn integer(
        &self,
        v: Option<&Spanned<i64>>,
        default: i64,
        field: &str,
        range: std::ops::RangeInclusive<i64>,
    ) -> Result<i64, RequestError> {
        match v {
            None => Ok(default),
            Some(v) if range.contains(v.get_ref()) => Ok(*v.get_ref()),
            Some(v) => Err(self.err(
                v.span(),
                field,
                format!(
                    "{} is out of range: give a whole number from {} to {}",
                    v.get_ref(),
                    range.start(),
                    range.end()
                ),
            )),
        }
    }
}

/// A length limit such as `200m`.
fn length_limit(l: &str) -> Result<f64, String> {
    match parse_quantity(l) {
        Ok(q) if q.dimension == Dimension::Length && q.value > 0.0 && q.value.is_finite() => {
            Ok(q.value)
        }
        _ => Err(format!(
            "`{l}`: give a positive length, e.g. 200 m or 1.5 km"
        )),
    }
}

/// A velocity limit such as `1m/s` (m/s, mm/s or km/h).
fn velocity_limit(l: &str) -> Result<f64, String> {
    for (unit, f) in [("km/h", 1.0 / 3.6), ("mm/s", 1e-3), ("m/s", 1.0)] {
        if let Some(n) = l.strip_suffix(unit) {
            if let Ok(v) = n.parse::<f64>() {
                if v.is_finite() && v > 0.0 {
                    return Ok(v * f);
                }
            }
        }
    }
    Err(format!(
        "`{l}`: give a positive velocity in m/s, mm/s or km/h, e.g. 1 m/s"
    ))
}

/// Reads a requirements file's text; `file` names it in errors, and spec files among the
/// candidates are resolved against its folder.
pub fn parse_request(text: &str, file: &str) -> Result<ReportRequest, RequestError> {
    let cx = Ctx { file, text };
    let raw: RawRequest = toml::from_str(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        cx.err(span, "(toml)", e.message().trim().to_string())
    })?;
    let mut req = requirements(&cx, &raw.requirements)?;
    req.file = file.to_string();
    req.title = raw
        .title
        .clone()
        .unwrap_or_else(|| "Choosing an accelerometer for a navigation system".to_string());
    mission(&cx, raw.mission.as_ref(), &mut req)?;
    calibration(&cx, raw.calibration.as_ref(), &mut req)?;
    candidates(&cx, &raw.candidates, &mut req)?;
    if let Some(a) = raw.allan.as_ref().and_then(|a| a.duration.as_ref()) {
        let t = compact(a.get_ref());
        req.allan_duration_s =
            cx.positive(a, &t, "allan.duration", Dimension::Time, MAX_ALLAN_S)?;
        req.allan_duration = t;
    }
    Ok(req)
}

fn requirements(cx: &Ctx, r: &Spanned<RawRequirements>) -> Result<ReportRequest, RequestError> {
    let raw = r.get_ref();
    let mut req = ReportRequest {
        file: String::new(),
        title: String::new(),
        position_error: None,
        velocity_error: None,
        tilt: None,
        percentile: 95.0,
        duration: None,
        rate: "100Hz".into(),
        site: "kyiv".into(),
        orientation: "0,0,0".into(),
        alignment: "60s".into(),
        nav_rate: "10Hz".into(),
        baro: false,
        operating_temperature: None,
        calibrate: None,
        calibration_temperature: "25degC".into(),
        parts: Vec::new(),
        members: 20,
        seed: 1,
        tolerance: "normal".into(),
        missing: "zero".into(),
        finalists: 3,
        allan_duration: "10min".into(),
        allan_duration_s: 600.0,
    };
    if let Some(s) = &raw.position_error {
        req.position_error = Some(
            cx.limit_at(s, "requirements.position_error", length_limit)?
                .0,
        );
    }
    if let Some(s) = &raw.velocity_error {
        req.velocity_error = Some(
            cx.limit_at(s, "requirements.velocity_error", velocity_limit)?
                .0,
        );
    }
    if let Some(s) = &raw.tilt {
        let t = compact(s.get_ref());
        cx.positive(
            s,
            &t,
            "requirements.tilt",
            Dimension::Angle,
            std::f64::consts::PI,
        )?;
        req.tilt = Some(t);
    }
    if let Some(p) = &raw.percentile {
        let v = *p.get_ref();
        if !(v > 0.0 && v < 100.0) {
            return Err(cx.err(
                p.span(),
                "requirements.percentile",
                format!("{v}: give a percentile between 0 and 100 (exclusive), e.g. 95"),
            ));
        }
        req.percentile = v;
    }
    if req.position_error.is_none() && req.velocity_error.is_none() && req.tilt.is_none() {
        return Err(cx.err(
            r.span(),
            "requirements",
            "give at least one of position_error, velocity_error or tilt".into(),
        ));
    }
    Ok(req)
}

fn mission(cx: &Ctx, m: Option<&RawMission>, req: &mut ReportRequest) -> Result<(), RequestError> {
    let Some(m) = m else { return Ok(()) };
    if let Some(d) = &m.duration {
        req.duration = Some(cx.text_or(
            Some(d),
            "",
            "mission.duration",
            Dimension::Time,
            MAX_ALLAN_S,
        )?);
    }
    req.rate = cx.text_or(
        m.rate.as_ref(),
        "100Hz",
        "mission.rate",
        Dimension::Frequency,
        1e6,
    )?;
    req.alignment = cx.text_or(
        m.alignment.as_ref(),
        "60s",
        "mission.alignment",
        Dimension::Time,
        3600.0,
    )?;
    req.nav_rate = cx.text_or(
        m.nav_rate.as_ref(),
        "10Hz",
        "mission.nav_rate",
        Dimension::Frequency,
        1e6,
    )?;
    req.baro = m.baro.unwrap_or(false);
    if let Some(s) = &m.site {
        req.site = site(cx, s)?;
    }
    if let Some(o) = &m.orientation {
        match o.get_ref().as_slice() {
            [r, p, y] if [r, p, y].iter().all(|v| v.is_finite() && v.abs() <= 360.0) => {
                req.orientation = format!("{r},{p},{y}");
            }
            _ => {
                return Err(cx.err(
                    o.span(),
                    "mission.orientation",
                    "give [roll, pitch, yaw] in degrees, each within ±360, e.g. [0, 0, 0]".into(),
                ))
            }
        }
    }
    if let Some(s) = &m.operating_temperature {
        let t = compact(s.get_ref());
        let field = "mission.operating_temperature";
        let (a, b) = t.split_once("..").ok_or_else(|| {
            cx.err(
                s.span(),
                field,
                format!(
                    "`{}`: give LOW .. HIGH, e.g. \"-20 degC .. 60 degC\"",
                    s.get_ref()
                ),
            )
        })?;
        let (lo, hi) = (cx.temperature(s, a, field)?, cx.temperature(s, b, field)?);
        if lo > hi {
            return Err(cx.err(
                s.span(),
                field,
                format!("the low end {lo} °C is above the high end {hi} °C"),
            ));
        }
        req.operating_temperature = Some(t);
    }
    Ok(())
}

/// `kyiv` or `LAT,LON[,HEIGHT]` (degrees, degrees, metres).
fn site(cx: &Ctx, s: &Spanned<String>) -> Result<String, RequestError> {
    let t = compact(s.get_ref());
    if t.eq_ignore_ascii_case("kyiv") {
        return Ok("kyiv".into());
    }
    let nums: Option<Vec<f64>> = t
        .split(',')
        .map(|x| x.parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect();
    match nums.as_deref() {
        Some([lat, lon, ..]) if nums.as_ref().is_some_and(|n| n.len() <= 3)
            && lat.abs() <= 90.0
            && lon.abs() <= 360.0 => Ok(t),
        _ => Err(cx.err(
            s.span(),
            "mission.site",
            format!("`{}`: give kyiv or \"LAT,LON[,HEIGHT]\" (latitude −90 … 90°, longitude ±360°, height in m)", s.get_ref()),
        )),
    }
}

fn calibration(
    cx: &Ctx,
    c: Option<&RawCalibration>,
    req: &mut ReportRequest,
) -> Result<(), RequestError> {
    let Some(c) = c else { return Ok(()) };
    if let Some(m) = &c.method {
        req.calibrate = match m.get_ref().as_str() {
            "six" => Some("six".into()),
            "multi" => Some("multi".into()),
            "none" => None,
            other => {
                return Err(cx.err(
                    m.span(),
                    "calibration.method",
                    format!("`{other}`: valid are six (six-position: bias and scale), multi (18-pose: bias, scale, misalignment) and none"),
                ))
            }
        };
    }
    if let Some(t) = &c.temperature {
        let text = compact(t.get_ref());
        cx.temperature(t, &text, "calibration.temperature")?;
        req.calibration_temperature = text;
    }
    Ok(())
}

fn candidates(
    cx: &Ctx,
    c: &Spanned<RawCandidates>,
    req: &mut ReportRequest,
) -> Result<(), RequestError> {
    let raw = c.get_ref();
    let list = raw.parts.get_ref();
    if list.is_empty() || list.len() > MAX_CANDIDATES {
        return Err(cx.err(
            raw.parts.span(),
            "candidates.parts",
            format!("give 1 to {MAX_CANDIDATES} parts (catalog names or spec files), e.g. [\"ADXL355\", \"BMI088\"]"),
        ));
    }
    let dir = Path::new(cx.file)
        .parent()
        .filter(|d| !d.as_os_str().is_empty());
    for p in list {
        let name = p.get_ref().trim();
        let resolved = if name.ends_with(".toml") {
            match dir {
                Some(d) if Path::new(name).is_relative() => d.join(name).display().to_string(),
                _ => name.to_string(),
            }
        } else if crate::spec::catalog::get(name).is_some() {
            name.to_string()
        } else {
            let near = crate::spec::catalog::suggest(name);
            return Err(cx.err(
                p.span(),
                "candidates.parts",
                format!(
                    "unknown part `{name}`{} (`accelsim parts` lists the built-in parts; a spec file must end in .toml)",
                    if near.is_empty() { String::new() } else { format!("; did you mean {}?", near.join(" or ")) }
                ),
            ));
        };
        if req.parts.contains(&resolved) {
            return Err(cx.err(
                p.span(),
                "candidates.parts",
                format!("`{name}` is listed twice"),
            ));
        }
        req.parts.push(resolved);
    }
    req.members = cx.integer(
        raw.members.as_ref(),
        20,
        "candidates.members",
        1..=MAX_MEMBERS as i64,
    )? as usize;
    req.seed = cx.integer(raw.seed.as_ref(), 1, "candidates.seed", 0..=i64::MAX)? as u64;
    let n = req.parts.len() as i64;
    req.finalists = cx.integer(
        raw.finalists.as_ref(),
        3.min(n),
        "candidates.finalists",
        1..=n,
    )? as usize;
    if let Some(t) = &raw.tolerance {
        match t.get_ref().as_str() {
            "normal" | "uniform" => req.tolerance = t.get_ref().clone(),
            other => {
                return Err(cx.err(
                    t.span(),
                    "candidates.tolerance",
                    format!("`{other}`: valid are normal (a bound is 3σ) and uniform"),
                ))
            }
        }
    }
    if let Some(m) = &raw.missing {
        match m.get_ref().as_str() {
            "zero" | "conservative" => req.missing = m.get_ref().clone(),
            other => {
                return Err(cx.err(
                    m.span(),
                    "candidates.missing",
                    format!("`{other}`: valid are zero (a figure the spec lacks is perfect) and conservative (the worst of its class, docs/MODEL.md)"),
                ))
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
title = "t"
[requirements]
position_error = "200 m @ 10 min"
velocity_error = "1 m/s @ 10 min"
percentile = 90
[mission]
rate = "100 Hz"
baro = true
operating_temperature = "-20 degC .. 60 degC"
orientation = [0, 5, 0]
[calibration]
method = "six"
[candidates]
parts = ["ADXL355", "spec.toml"]
members = 5
"#;

    #[test]
    fn a_full_file_parses_with_compact_texts() {
        let r = parse_request(GOOD, "dir/req.toml").unwrap();
        assert_eq!(r.position_error.as_deref(), Some("200m@10min"));
        assert_eq!(r.velocity_error.as_deref(), Some("1m/s@10min"));
        assert_eq!(r.operating_temperature.as_deref(), Some("-20degC..60degC"));
        assert_eq!(r.orientation, "0,5,0");
        assert_eq!(r.parts, ["ADXL355", "dir/spec.toml"]);
        assert_eq!((r.members, r.finalists, r.percentile), (5, 2, 90.0));
        assert_eq!(r.calibrate.as_deref(), Some("six"));
    }

    #[test]
    fn errors_name_line_field_and_range() {
        let bad = GOOD.replace("members = 5", "members = 0");
        let e = parse_request(&bad, "r.toml").unwrap_err();
        assert_eq!((e.line, e.field.as_str()), (16, "candidates.members"));
        assert!(e.message.contains("from 1 to 100000"), "{e}");
        let bad = GOOD.replace("baro = true", "barometer = true");
        let e = parse_request(&bad, "r.toml").unwrap_err();
        assert_eq!(e.line, 9, "{e}");
        assert!(e.message.contains("unknown field `barometer`"), "{e}");
        let bad = GOOD.replace("200 m @", "200 s @");
        let e = parse_request(&bad, "r.toml").unwrap_err();
        assert_eq!(
            (e.line, e.field.as_str()),
            (4, "requirements.position_error")
        );
        let bad = GOOD.replace("\"ADXL355\"", "\"ADXL3555\"");
        let e = parse_request(&bad, "r.toml").unwrap_err();
        assert!(e.message.contains("unknown part"), "{e}");
        let bad = GOOD.replace("-20 degC .. 60 degC", "60 degC .. -20 degC");
        assert!(parse_request(&bad, "r.toml").is_err());
        let bad = GOOD.replace("percentile = 90", "percentile = 100");
        assert_eq!(
            parse_request(&bad, "r.toml").unwrap_err().field,
            "requirements.percentile"
        );
    }

    #[test]
    fn a_file_without_requirements_is_refused() {
        let e = parse_request(
            "[requirements]\n[candidates]\nparts = [\"ADXL355\"]\n",
            "r.toml",
        )
        .unwrap_err();
        assert_eq!(e.field, "requirements");
    }
}
