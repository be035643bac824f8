//! Spec files: a datasheet's specification table, in TOML, in the datasheet's own units.
//!
//! A spec is read in two steps. [`parse_spec`] turns the TOML text into a raw tree that
//! remembers where every value stood in the file; validation then converts each figure
//! to SI (via [`crate::spec::units`]) and checks it, so every error names the **file, line,
//! column and field**, says what was wrong and what is valid. Nothing here panics on
//! bad input.
//!
//! A figure is written in one of these forms (see `docs/SPEC-FORMAT.md`):
//!
//! ```text
//! noise_density = "150 ug/rtHz"                                  typical value, all axes
//! cross_axis    = "±1 %"                                          symmetric bound: min −1 %, max +1 %
//! sensitivity   = { min = "270 mV/g", typ = "300 mV/g", max = "330 mV/g" }
//! range         = { min = "±3 g", typ = "±3.6 g" }                inside a table, ±x is a magnitude
//! zero_g        = { x = { min = "1.35 V", typ = "1.5 V", max = "1.65 V" }, y = …, z = … }
//! ```
//!
//! Figures are stored in SI units; [`Figure`] keeps `min`, `typ` and `max`, any of which
//! the datasheet may leave blank.
//!
//! Besides the figures a file carries where each was read (`[sources]`, keyed by dotted
//! field path, a string or `{ source, confirmed = false, reason }`: [`Spec::citations`],
//! [`Spec::is_confirmed`], [`Spec::confirmed_count`]), what the datasheet does not give
//! (`part.not_given`), the part's grade, long-term figures (`[stability]`), and its
//! output-data-rate and full-scale settings (`[[odr]]`, `[[full_scale]]`).

pub mod catalog;
pub mod compare;
pub mod units;

use std::collections::BTreeMap;
use std::fmt;
use std::ops::Range;

use serde::de::{self, Deserializer, MapAccess, Visitor};
use serde::Deserialize;
use toml::Spanned;

use crate::spec::units::{parse_quantity, Dimension};

/// The three sensor axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Axis {
    /// The x axis.
    X = 0,
    /// The y axis.
    Y = 1,
    /// The z axis.
    Z = 2,
}

impl Axis {
    /// All three axes in order.
    pub const ALL: [Axis; 3] = [Axis::X, Axis::Y, Axis::Z];

    /// Lower-case letter of the axis.
    pub fn letter(self) -> char {
        ['x', 'y', 'z'][self as usize]
    }

    fn from_letter(c: &str) -> Option<Axis> {
        match c {
            "x" => Some(Axis::X),
            "y" => Some(Axis::Y),
            "z" => Some(Axis::Z),
            _ => None,
        }
    }
}

/// Which of the three axes a part has.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AxisSet(pub [bool; 3]);

impl AxisSet {
    /// Whether the part has `axis`.
    pub fn has(self, axis: Axis) -> bool {
        self.0[axis as usize]
    }
    /// The axes present, in order.
    pub fn iter(self) -> impl Iterator<Item = Axis> {
        Axis::ALL.into_iter().filter(move |a| self.has(*a))
    }
    /// Number of axes.
    pub fn count(self) -> usize {
        self.0.iter().filter(|b| **b).count()
    }
    /// E.g. `"xyz"` or `"z"`.
    pub fn letters(self) -> String {
        self.iter().map(Axis::letter).collect()
    }
}

/// One datasheet figure in SI units: any of min, typical, max may be absent.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Figure {
    /// Minimum, SI.
    pub min: Option<f64>,
    /// Typical, SI.
    pub typ: Option<f64>,
    /// Maximum, SI.
    pub max: Option<f64>,
}

impl Figure {
    /// The largest magnitude the figure allows: max(|min|, |typ|, |max|).
    pub fn bound(&self) -> f64 {
        [self.min, self.typ, self.max]
            .into_iter()
            .flatten()
            .fold(0.0, |m, v| m.max(v.abs()))
    }
    /// Typical value, or the midpoint of min and max when no typical is given.
    pub fn nominal(&self) -> Option<f64> {
        self.typ.or(match (self.min, self.max) {
            (Some(a), Some(b)) => Some(0.5 * (a + b)),
            _ => None,
        })
    }
}

/// A figure per axis (axes the part lacks hold [`Figure::default`]).
pub type AxisFigures = [Figure; 3];

/// Output type of a part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputKind {
    /// Analog voltage output (e.g. ADXL335).
    Analog,
    /// Digital register output (e.g. ADXL345).
    Digital,
}

/// The analog output stage of a part.
#[derive(Debug, Clone, PartialEq)]
pub struct AnalogSpec {
    /// Sensitivity and zero-g scale with the supply voltage.
    pub ratiometric: bool,
    /// Supply voltage at which the sensitivity and zero-g figures are specified, V.
    pub reference_supply_v: f64,
    /// Operating supply range, V.
    pub supply_v: Figure,
    /// Output swing (min = lowest, max = highest output voltage) at the reference supply, V.
    pub output_swing_v: Option<Figure>,
    /// Internal filter resistor, Ω (ADXL335: 32 kΩ ± 15 %).
    pub filter_resistor_ohm: Option<Figure>,
    /// Default external filter capacitor, F.
    pub filter_capacitor_f: Option<Figure>,
}

/// A validated spec: a datasheet's figures in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    /// File (or built-in name) it was read from.
    pub source: String,
    /// Part number, e.g. `ADXL335`.
    pub name: String,
    /// Manufacturer.
    pub manufacturer: String,
    /// One-line description.
    pub description: String,
    /// Datasheet title and revision the figures come from.
    pub datasheet: String,
    /// Conditions of the figures (temperature, supply, …).
    pub conditions: String,
    /// The grade the part is sold and used at (the catalog's classification).
    pub grade: Option<Grade>,
    /// Figures the datasheet does not give at all (`part.not_given`).
    pub not_given: Vec<NotGiven>,
    /// Where each figure was read: `[sources]`, keyed by dotted field path (a key may
    /// also name one bound or axis of a figure, e.g. `sensor.sensitivity.min`).
    pub sources: BTreeMap<String, Citation>,
    /// The figures this file gives, as dotted field paths (see [`FIGURE_FIELDS`]).
    pub figures: Vec<String>,
    /// Analog or digital output.
    pub output: OutputKind,
    /// Sensitive axes.
    pub axes: AxisSet,
    /// Measurement range (full-scale magnitude, ±), m/s².
    pub range_mps2: AxisFigures,
    /// Sensitivity: V/(m/s²) for analog, LSB/(m/s²) for digital parts.
    pub sensitivity: AxisFigures,
    /// Nonlinearity, fraction of full scale.
    pub nonlinearity_fs: Option<AxisFigures>,
    /// Package alignment error, rad.
    pub package_alignment_rad: Option<AxisFigures>,
    /// Inter-axis alignment error, rad.
    pub interaxis_alignment_rad: Option<AxisFigures>,
    /// Cross-axis sensitivity, fraction.
    pub cross_axis: Option<AxisFigures>,
    /// Noise density, one-sided, (m/s²)/√Hz.
    pub noise_density_mps2_per_rthz: AxisFigures,
    /// Output bandwidth, Hz.
    pub bandwidth_hz: Option<AxisFigures>,
    /// Sensor resonant frequency, Hz.
    pub resonant_frequency_hz: Option<AxisFigures>,
    /// Sensitivity change with temperature, 1/K.
    pub sensitivity_tempco_per_k: Option<AxisFigures>,
    /// Zero-g output voltage, V (analog parts).
    pub zero_g_v: Option<AxisFigures>,
    /// Zero-g offset, m/s² (digital parts, or analog parts specified that way).
    pub zero_g_offset_mps2: Option<AxisFigures>,
    /// Zero-g drift with temperature, (m/s²)/K.
    pub zero_g_tempco_mps2_per_k: Option<AxisFigures>,
    /// Offset change over the whole operating temperature range, m/s².
    pub zero_g_drift_mps2: Option<AxisFigures>,
    /// Vibration rectification: offset shift per squared vibration level, 1/(m/s²)
    /// (datasheet mg/g²).
    pub vibration_rectification_per_mps2: Option<AxisFigures>,
    /// Analog output stage, for analog parts.
    pub analog: Option<AnalogSpec>,
    /// Temperature the figures refer to, °C (default 25 °C).
    pub reference_temperature_c: f64,
    /// Operating temperature range, °C.
    pub operating_temperature_c: Option<Figure>,
    /// Register width of a digital part.
    pub digital: Option<DigitalSpec>,
    /// Noise beyond the white-noise density.
    pub noise: NoiseSpec,
    /// Long-term and process figures.
    pub stability: StabilitySpec,
    /// Output-data-rate settings of a digital part, by increasing rate.
    pub odr: Vec<OdrSetting>,
    /// Full-scale settings, as listed.
    pub full_scale: Vec<FullScaleSetting>,
}

/// Every figure a spec file can hold, as the dotted field path `[sources]` and
/// `part.not_given` use.
pub const FIGURE_FIELDS: &[&str] = &[
    "sensor.range",
    "sensor.sensitivity",
    "sensor.nonlinearity",
    "sensor.package_alignment",
    "sensor.interaxis_alignment",
    "sensor.cross_axis",
    "sensor.noise_density",
    "sensor.bandwidth",
    "sensor.resonant_frequency",
    "sensor.sensitivity_tempco",
    "sensor.zero_g",
    "sensor.zero_g_offset",
    "sensor.zero_g_tempco",
    "sensor.zero_g_drift",
    "sensor.vibration_rectification",
    "analog.ratiometric",
    "analog.reference_supply",
    "analog.supply",
    "analog.output_swing",
    "analog.filter_resistor",
    "analog.filter_capacitor",
    "digital.bits",
    "noise.bias_instability",
    "noise.gauss_markov_sigma",
    "noise.gauss_markov_tau",
    "noise.random_walk",
    "noise.turn_on_bias",
    "stability.offset_hysteresis",
    "stability.sensitivity_hysteresis",
    "stability.offset_aging",
    "stability.sensitivity_aging",
    "stability.reflow_offset_shift",
    "environment.operating_temperature",
];

/// Settings that are conditions or modelling choices rather than figures: they may be
/// cited in `[sources]` but are not counted.
pub const CONDITION_FIELDS: &[&str] = &[
    "environment.reference_temperature",
    "noise.white_convention",
    "noise.instability_band",
];

impl Spec {
    /// Citations of `field`: its own `[sources]` key and any key of one of its bounds or
    /// axes (`field.min`, `field.x`, …).
    pub fn citations<'a>(
        &'a self,
        field: &'a str,
    ) -> impl Iterator<Item = (&'a str, &'a Citation)> {
        self.sources.iter().filter_map(move |(k, c)| {
            let sub = k
                .strip_prefix(field)
                .is_some_and(|r| r.is_empty() || r.starts_with('.'));
            sub.then_some((k.as_str(), c))
        })
    }

    /// The citation of `field` itself, if `[sources]` has one.
    pub fn citation(&self, field: &str) -> Option<&Citation> {
        self.sources.get(field)
    }

    /// Whether `field` is cited and every citation of it is confirmed.
    pub fn is_confirmed(&self, field: &str) -> bool {
        let mut any = false;
        for (_, c) in self.citations(field) {
            if !c.confirmed {
                return false;
            }
            any = true;
        }
        any
    }

    /// (confirmed, total) figures of the file.
    pub fn confirmed_count(&self) -> (usize, usize) {
        let confirmed = self.figures.iter().filter(|f| self.is_confirmed(f)).count();
        (confirmed, self.figures.len())
    }

    /// Figures given with no source at all.
    pub fn uncited(&self) -> Vec<&str> {
        self.figures
            .iter()
            .filter(|f| self.citations(f).next().is_none())
            .map(String::as_str)
            .collect()
    }

    /// Whether `part.not_given` lists `field`.
    pub fn is_not_given(&self, field: &str) -> bool {
        self.not_given.iter().any(|n| n.field == field)
    }

    /// The ODR setting at exactly `rate_hz` (to 1e-9 relative), if the part has one.
    pub fn odr_at(&self, rate_hz: f64) -> Option<&OdrSetting> {
        self.odr
            .iter()
            .find(|o| (o.rate_hz - rate_hz).abs() <= 1e-9 * rate_hz.abs())
    }
}

/// The grade a part is sold and used at: the catalog's classification, not a datasheet
/// figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Grade {
    /// Phones, wearables, consumer IMUs.
    Consumer,
    /// Industrial, automotive and structural monitoring.
    Industrial,
    /// Tactical-grade MEMS and IMU modules (bias instability ≈ 10–100 µg).
    Tactical,
    /// Navigation grade (bias instability ≲ 10 µg).
    Navigation,
}

impl Grade {
    /// All grades, lowest first.
    pub const ALL: [Grade; 4] = [
        Grade::Consumer,
        Grade::Industrial,
        Grade::Tactical,
        Grade::Navigation,
    ];

    /// Lower-case name as written in `part.grade`.
    pub fn name(self) -> &'static str {
        match self {
            Grade::Consumer => "consumer",
            Grade::Industrial => "industrial",
            Grade::Tactical => "tactical",
            Grade::Navigation => "navigation",
        }
    }
}

impl fmt::Display for Grade {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Where one figure was read (a `[sources]` entry).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Citation {
    /// Document number and revision, table, row and condition column.
    pub source: String,
    /// Read and confirmed from a copy of the datasheet.
    pub confirmed: bool,
    /// Why it is not confirmed (for `confirmed = false`).
    pub reason: Option<String>,
}

/// A figure the datasheet does not give (a `part.not_given` entry).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NotGiven {
    /// Dotted field path, one of [`FIGURE_FIELDS`].
    pub field: String,
    /// Any text written after the path (e.g. "(given only as plots)").
    pub note: String,
}

/// Long-term and process figures of the optional `[stability]` table, SI.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct StabilitySpec {
    /// Temperature hysteresis of the offset, m/s².
    pub offset_hysteresis_mps2: Option<AxisFigures>,
    /// Temperature hysteresis of the sensitivity, fraction.
    pub sensitivity_hysteresis: Option<AxisFigures>,
    /// Long-term (aging, lifetime) offset drift, m/s².
    pub offset_aging_mps2: Option<AxisFigures>,
    /// Long-term sensitivity drift, fraction.
    pub sensitivity_aging: Option<AxisFigures>,
    /// Offset shift after solder reflow, m/s².
    pub reflow_offset_shift_mps2: Option<AxisFigures>,
}

/// One output-data-rate setting of a digital part (an `[[odr]]` entry).
#[derive(Debug, Clone, PartialEq)]
pub struct OdrSetting {
    /// Output data rate, Hz.
    pub rate_hz: f64,
    /// −3 dB bandwidth of the output (decimation) filter at this rate, per axis, Hz
    /// (written `"52 Hz"`, per axis, or `"ODR/2"`).
    pub bandwidth_hz: Option<AxisFigures>,
    /// Noise density at this rate and mode, one-sided, (m/s²)/√Hz.
    pub noise_density_mps2_per_rthz: Option<AxisFigures>,
    /// Power mode the entry belongs to, as the datasheet names it.
    pub mode: Option<String>,
    /// Order of the low-pass filter, where the datasheet states it.
    pub filter_order: Option<u32>,
    /// Where the entry was read, and whether it was confirmed from a copy.
    pub citation: Citation,
}

impl OdrSetting {
    /// The filter bandwidth on `axis`, Hz, if given.
    pub fn bandwidth_on(&self, axis: Axis) -> Option<f64> {
        self.bandwidth_hz.and_then(|b| b[axis as usize].nominal())
    }
}

/// One full-scale setting (a `[[full_scale]]` entry).
#[derive(Debug, Clone, PartialEq)]
pub struct FullScaleSetting {
    /// Full-scale magnitude, m/s².
    pub range_mps2: f64,
    /// Sensitivity at this range (LSB/(m/s²) or V/(m/s²)).
    pub sensitivity: Option<AxisFigures>,
    /// Noise density at this range, where it differs, (m/s²)/√Hz.
    pub noise_density_mps2_per_rthz: Option<AxisFigures>,
    /// Where the entry was read, and whether it was confirmed from a copy.
    pub citation: Citation,
}

/// The register of a digital part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DigitalSpec {
    /// Bits of an output register (two's complement).
    pub bits: u32,
}

/// Noise figures of the optional `[noise]` table, SI.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NoiseSpec {
    /// `sensor.noise_density` is two-sided (ADEV at 1 s); accelsim multiplies it by √2.
    pub white_two_sided: bool,
    /// Bias-instability ADEV floor, m/s².
    pub bias_instability_mps2: Option<AxisFigures>,
    /// τ band of the flat floor, s (default 1 s … 1000 s).
    pub instability_band_s: Option<(f64, f64)>,
    /// Single Gauss–Markov bias: σ per axis, m/s².
    pub gauss_markov_sigma_mps2: Option<AxisFigures>,
    /// Single Gauss–Markov bias: correlation time, s.
    pub gauss_markov_tau_s: Option<f64>,
    /// Acceleration random walk K, m/s²·√Hz.
    pub random_walk_mps2_rthz: Option<AxisFigures>,
    /// Turn-on (run-to-run) bias, 1σ, m/s².
    pub turn_on_bias_mps2: Option<AxisFigures>,
}

/// A bad spec: where, which field, what is wrong and what is valid.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{file}:{line}:{column}: {field}: {message}")]
pub struct SpecError {
    /// File (or built-in name).
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column (characters).
    pub column: usize,
    /// Dotted field path, e.g. `sensor.sensitivity.typ`.
    pub field: String,
    /// What is wrong and what would be valid.
    pub message: String,
}

// ---------------------------------------------------------------------------------------
// Raw tree, with spans.

/// A figure as written: a string, a min/typ/max table or a per-axis table.
#[derive(Debug, Clone)]
enum RawValue {
    Text(String),
    Bounds(Vec<(String, Spanned<String>)>),
    PerAxis(Vec<(String, Spanned<RawValue>)>),
}

impl<'de> Deserialize<'de> for RawValue {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawValue;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(
                    "a quantity string with its unit (e.g. \"300 mV/g\"), a table of min/typ/max, \
                     or a table of x/y/z",
                )
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawValue, E> {
                Ok(RawValue::Text(v.to_string()))
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<RawValue, E> {
                Err(E::custom(format!(
                    "the number {v} has no unit: write it as a string with its unit, e.g. \"{v} mV/g\""
                )))
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<RawValue, E> {
                Err(E::custom(format!(
                    "the number {v} has no unit: write it as a string with its unit, e.g. \"{v} mV/g\""
                )))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<RawValue, A::Error> {
                let mut bounds = Vec::new();
                let mut axes = Vec::new();
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "min" | "typ" | "max" => bounds.push((key, map.next_value()?)),
                        "x" | "y" | "z" => axes.push((key, map.next_value()?)),
                        other => {
                            return Err(de::Error::custom(format!(
                                "unknown key `{other}`: a figure's table takes min, typ, max \
                                 or the axes x, y, z"
                            )))
                        }
                    }
                }
                match (bounds.is_empty(), axes.is_empty()) {
                    (false, true) => Ok(RawValue::Bounds(bounds)),
                    (true, false) => Ok(RawValue::PerAxis(axes)),
                    (true, true) => {
                        Err(de::Error::custom("empty table: give min/typ/max or x/y/z"))
                    }
                    (false, false) => Err(de::Error::custom(
                        "a table mixes min/typ/max with x/y/z: write one table per axis",
                    )),
                }
            }
        }
        d.deserialize_any(V)
    }
}

type Field = Option<Spanned<RawValue>>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    part: Spanned<RawPart>,
    sensor: Spanned<RawSensor>,
    analog: Option<Spanned<RawAnalog>>,
    digital: Option<Spanned<RawDigital>>,
    noise: Option<Spanned<RawNoise>>,
    stability: Option<RawStability>,
    environment: Option<RawEnvironment>,
    odr: Option<Vec<Spanned<RawOdr>>>,
    full_scale: Option<Vec<Spanned<RawFullScale>>>,
    sources: Option<BTreeMap<String, Spanned<RawCitation>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDigital {
    bits: Spanned<i64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawNoise {
    white_convention: Option<Spanned<String>>,
    bias_instability: Field,
    instability_band: Field,
    gauss_markov_sigma: Field,
    gauss_markov_tau: Field,
    random_walk: Field,
    turn_on_bias: Field,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStability {
    offset_hysteresis: Field,
    sensitivity_hysteresis: Field,
    offset_aging: Field,
    sensitivity_aging: Field,
    reflow_offset_shift: Field,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOdr {
    rate: Field,
    bandwidth: Field,
    noise_density: Field,
    mode: Option<String>,
    filter_order: Option<Spanned<i64>>,
    source: Option<String>,
    confirmed: Option<bool>,
    reason: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFullScale {
    range: Field,
    sensitivity: Field,
    noise_density: Field,
    source: Option<String>,
    confirmed: Option<bool>,
    reason: Option<String>,
}

/// A `[sources]` entry: a string, or `{ source, confirmed, reason }`.
#[derive(Debug, Clone)]
struct RawCitation {
    source: String,
    confirmed: Option<bool>,
    reason: Option<String>,
    table: bool,
}

impl<'de> Deserialize<'de> for RawCitation {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = RawCitation;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(
                    "a source string, or { source = \"…\", confirmed = false, reason = \"…\" }",
                )
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<RawCitation, E> {
                Ok(RawCitation {
                    source: v.to_string(),
                    confirmed: None,
                    reason: None,
                    table: false,
                })
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<RawCitation, A::Error> {
                let mut c = RawCitation {
                    source: String::new(),
                    confirmed: None,
                    reason: None,
                    table: true,
                };
                while let Some(key) = map.next_key::<String>()? {
                    match key.as_str() {
                        "source" => c.source = map.next_value()?,
                        "confirmed" => c.confirmed = Some(map.next_value()?),
                        "reason" => c.reason = Some(map.next_value()?),
                        other => {
                            return Err(de::Error::custom(format!(
                                "unknown key `{other}`: a source takes source, confirmed, reason"
                            )))
                        }
                    }
                }
                Ok(c)
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPart {
    name: Spanned<String>,
    manufacturer: Option<String>,
    description: Option<String>,
    output: Spanned<String>,
    axes: Spanned<String>,
    datasheet: Spanned<String>,
    grade: Option<Spanned<String>>,
    conditions: Option<String>,
    not_given: Option<Vec<Spanned<String>>>,
    /// Replaced by `[sources]` entries with `confirmed = false`; refused with that hint.
    unconfirmed: Option<Spanned<toml::Value>>,
    #[allow(dead_code)] // free text for readers of the file
    notes: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSensor {
    range: Field,
    sensitivity: Field,
    nonlinearity: Field,
    package_alignment: Field,
    interaxis_alignment: Field,
    cross_axis: Field,
    noise_density: Field,
    bandwidth: Field,
    resonant_frequency: Field,
    sensitivity_tempco: Field,
    zero_g: Field,
    zero_g_offset: Field,
    zero_g_tempco: Field,
    zero_g_drift: Field,
    vibration_rectification: Field,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAnalog {
    ratiometric: bool,
    reference_supply: Field,
    supply: Field,
    output_swing: Field,
    filter_resistor: Field,
    filter_capacitor: Field,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEnvironment {
    reference_temperature: Field,
    operating_temperature: Field,
}

// ---------------------------------------------------------------------------------------
// Validation.

struct Ctx<'a> {
    file: &'a str,
    text: &'a str,
    axes: AxisSet,
}

impl Ctx<'_> {
    fn err(&self, span: Range<usize>, field: &str, message: impl Into<String>) -> SpecError {
        let (line, column) = line_col(self.text, span.start);
        SpecError {
            file: self.file.to_string(),
            line,
            column,
            field: field.to_string(),
            message: message.into(),
        }
    }

    /// Converts one quantity string, checking its dimension.
    fn quantity(
        &self,
        s: &Spanned<String>,
        field: &str,
        dim: Dimension,
    ) -> Result<(f64, bool), SpecError> {
        let q = parse_quantity(s.get_ref()).map_err(|e| {
            self.err(
                s.span(),
                field,
                format!(
                    "{e}; valid units for {}: {}",
                    dim.describe(),
                    dim.units().join(", ")
                ),
            )
        })?;
        if q.dimension != dim {
            return Err(self.err(
                s.span(),
                field,
                format!(
                    "`{}` is {}, but this field is {}; valid units: {}",
                    s.get_ref(),
                    q.dimension.describe(),
                    dim.describe(),
                    dim.units().join(", ")
                ),
            ));
        }
        Ok((q.value, q.plus_minus))
    }

    /// Converts a string or a min/typ/max table into a [`Figure`].
    fn figure(
        &self,
        v: &Spanned<RawValue>,
        field: &str,
        dim: Dimension,
    ) -> Result<Figure, SpecError> {
        match v.get_ref() {
            RawValue::Text(t) => {
                let s = Spanned::new(v.span(), t.clone());
                let (x, pm) = self.quantity(&s, field, dim)?;
                Ok(if pm {
                    Figure {
                        min: Some(-x),
                        typ: None,
                        max: Some(x),
                    }
                } else {
                    Figure {
                        min: None,
                        typ: Some(x),
                        max: None,
                    }
                })
            }
            RawValue::Bounds(items) => {
                let mut f = Figure::default();
                for (key, s) in items {
                    let name = format!("{field}.{key}");
                    let (x, _) = self.quantity(s, &name, dim)?;
                    match key.as_str() {
                        "min" => f.min = Some(x),
                        "typ" => f.typ = Some(x),
                        _ => f.max = Some(x),
                    }
                }
                let ordered = |a: Option<f64>, b: Option<f64>| match (a, b) {
                    (Some(a), Some(b)) => a <= b,
                    _ => true,
                };
                if !ordered(f.min, f.max) || !ordered(f.min, f.typ) || !ordered(f.typ, f.max) {
                    return Err(self.err(
                        v.span(),
                        field,
                        "min, typ and max are out of order: need min ≤ typ ≤ max",
                    ));
                }
                Ok(f)
            }
            RawValue::PerAxis(_) => Err(self.err(
                v.span(),
                field,
                "a per-axis table is nested too deep: write x/y/z once, at the top",
            )),
        }
    }

    /// Converts a figure that may be given for all axes or per axis.
    fn axis_figures(
        &self,
        v: &Spanned<RawValue>,
        field: &str,
        dim: Dimension,
    ) -> Result<AxisFigures, SpecError> {
        let mut out = AxisFigures::default();
        match v.get_ref() {
            RawValue::PerAxis(items) => {
                let mut seen = [false; 3];
                for (key, value) in items {
                    let name = format!("{field}.{key}");
                    let axis = Axis::from_letter(key).expect("keys filtered to x, y, z");
                    if !self.axes.has(axis) {
                        return Err(self.err(
                            value.span(),
                            &name,
                            format!(
                                "this part has no {key} axis (part.axes = \"{}\")",
                                self.axes.letters()
                            ),
                        ));
                    }
                    out[axis as usize] = self.figure(value, &name, dim)?;
                    seen[axis as usize] = true;
                }
                if let Some(missing) = self.axes.iter().find(|a| !seen[*a as usize]) {
                    return Err(self.err(
                        v.span(),
                        field,
                        format!(
                            "no figure for the {} axis: a per-axis table needs every axis of \"{}\"",
                            missing.letter(),
                            self.axes.letters()
                        ),
                    ));
                }
            }
            _ => {
                let f = self.figure(v, field, dim)?;
                for a in self.axes.iter() {
                    out[a as usize] = f;
                }
            }
        }
        Ok(out)
    }

    fn optional(
        &self,
        v: &Field,
        field: &str,
        dim: Dimension,
        check: Check,
    ) -> Result<Option<AxisFigures>, SpecError> {
        v.as_ref()
            .map(|v| {
                let f = self.axis_figures(v, field, dim)?;
                self.check(v, field, &f, check)?;
                Ok(f)
            })
            .transpose()
    }

    /// A figure that is one value for the whole part (supply, temperature, a rate): the
    /// first axis's figure (a per-axis table is accepted and its first axis used).
    fn scalar(
        &self,
        v: &Field,
        field: &str,
        dim: Dimension,
        check: Check,
    ) -> Result<Option<Figure>, SpecError> {
        let first = self.axes.iter().next().expect("axes") as usize;
        Ok(self.optional(v, field, dim, check)?.map(|f| f[first]))
    }

    fn required(
        &self,
        v: &Field,
        table_span: Range<usize>,
        field: &str,
        dim: Dimension,
        check: Check,
        example: &str,
    ) -> Result<AxisFigures, SpecError> {
        match v {
            None => Err(self.err(
                table_span,
                field,
                format!("missing required field (e.g. {example})"),
            )),
            Some(_) => Ok(self.optional(v, field, dim, check)?.expect("present")),
        }
    }

    fn check(
        &self,
        v: &Spanned<RawValue>,
        field: &str,
        figs: &AxisFigures,
        check: Check,
    ) -> Result<(), SpecError> {
        for a in self.axes.iter() {
            let f = &figs[a as usize];
            let values = [f.min, f.typ, f.max].into_iter().flatten();
            // The value as written where the figure is one text, else in SI.
            let got = |x: f64| match v.get_ref() {
                RawValue::Text(t) => format!("`{t}`"),
                _ => format!("{} in SI units", sig(x)),
            };
            let bad = match check {
                Check::Any => None,
                Check::NonNegative => values
                    .into_iter()
                    .find(|x| *x < 0.0)
                    .map(|x| format!("must not be negative (got {}); valid: ≥ 0", got(x))),
                Check::Positive => values
                    .into_iter()
                    .find(|x| *x <= 0.0)
                    .map(|x| format!("must be positive (got {}); valid: > 0", got(x))),
                Check::Within {
                    lo,
                    hi,
                    show,
                    valid,
                } => values
                    .into_iter()
                    .find(|x| !(lo..=hi).contains(x))
                    .map(|x| format!("{} is beyond the valid range {valid}", show(x))),
            };
            if let Some(msg) = bad {
                return Err(self.err(v.span(), field, msg));
            }
            if matches!(check, Check::Positive | Check::NonNegative) && f.nominal().is_none() {
                // A bound alone (±x) is fine for error terms; for magnitudes we need a value.
                if f.min.is_none() && f.max.is_none() {
                    return Err(self.err(v.span(), field, "no value given"));
                }
            }
        }
        Ok(())
    }
}

#[derive(Clone, Copy)]
enum Check {
    Any,
    NonNegative,
    Positive,
    /// Every value (min, typ, max) within `lo … hi` (SI): past them a figure means no
    /// sensor (a unit or sign mistake). `show` writes an SI value in the field's usual unit;
    /// `valid` states the range in it.
    Within {
        lo: f64,
        hi: f64,
        show: fn(f64) -> String,
        valid: &'static str,
    },
}

/// `x` to 6 significant digits, as a person writes it: `-150`, not `-149.99999999999997`
/// (a value converted to SI and back); `1e300` in exponent form.
fn sig(x: f64) -> String {
    if x == 0.0 || (1e-4..1e9).contains(&x.abs()) {
        compare::sig(x, 6)
    } else {
        format!("{:e}", format!("{x:.5e}").parse::<f64>().unwrap_or(x))
    }
}

/// |cross-axis sensitivity| ≤ 100 %: more, and the other axes would outweigh the axis's own.
const CROSS_AXIS: Check = Check::Within {
    lo: -1.0,
    hi: 1.0,
    show: |x| format!("{} %", sig(x * 100.0)),
    valid: "−100 … 100 %",
};

/// |alignment error| ≤ 45°: past it the axis is nearer another axis than its own.
const ALIGNMENT: Check = Check::Within {
    lo: -std::f64::consts::FRAC_PI_4,
    hi: std::f64::consts::FRAC_PI_4,
    show: |x| format!("{} deg", sig(x.to_degrees())),
    valid: "−45 … 45 deg",
};

/// |nonlinearity| ≤ 100 % of full scale.
const NONLINEARITY: Check = Check::Within {
    lo: -1.0,
    hi: 1.0,
    show: |x| format!("{} %FS", sig(x * 100.0)),
    valid: "−100 … 100 %FS",
};

/// A temperature from absolute zero to 1000 °C.
const TEMPERATURE: Check = Check::Within {
    lo: -273.15,
    hi: 1000.0,
    show: |x| format!("{} degC", sig(x)),
    valid: "−273.15 (absolute zero) … 1000 degC",
};

/// A noise density from 0 to 1 g/√Hz (the noisiest parts in the catalog have
/// 0.0004 g/√Hz).
const NOISE_DENSITY: Check = Check::Within {
    lo: 0.0,
    hi: units::STANDARD_GRAVITY_MPS2,
    show: |x| format!("{} ug/rtHz", sig(x / units::STANDARD_GRAVITY_MPS2 * 1e6)),
    valid: "0 … 1e6 ug/rtHz (1 g/rtHz)",
};

/// 1-based line and column (in characters) of byte `offset` in `text`.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let line_start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[line_start..].chars().count() + 1)
}

/// Reads and validates a spec from TOML text; `file` names it in errors.
///
/// One function per table: `[part]` first (it fixes the axes and the output type the
/// others are checked against), then `[sensor]`, `[analog]`, `[digital]`, `[noise]`,
/// `[stability]`, `[environment]`, `[[odr]]`, `[[full_scale]]` and `[sources]`.
pub fn parse_spec(text: &str, file: &str) -> Result<Spec, SpecError> {
    let raw: RawSpec = toml::from_str(text).map_err(|e| {
        let span = e.span().unwrap_or(0..0);
        let (line, column) = line_col(text, span.start);
        let message = e.message().trim().to_string();
        SpecError {
            file: file.to_string(),
            line,
            column,
            field: field_from_toml_error(text, &span, &message),
            message,
        }
    })?;
    let mut ctx = Ctx {
        file,
        text,
        axes: AxisSet([false; 3]),
    };
    let mut spec = part_table(&ctx, &raw.part)?;
    spec.source = file.to_string();
    ctx.axes = spec.axes;
    sensor_table(&ctx, &raw.sensor, &mut spec)?;
    spec.analog = analog_table(&ctx, &raw, spec.output)?;
    if spec.output == OutputKind::Analog
        && spec.zero_g_v.is_none()
        && spec.zero_g_offset_mps2.is_none()
    {
        return Err(ctx.err(raw.sensor.span(), "sensor.zero_g", "missing: an analog part needs its zero-g voltage (zero_g = { min = \"1.35 V\", typ = \"1.5 V\", max = \"1.65 V\" }) or zero_g_offset"));
    }
    environment_table(&ctx, raw.environment.as_ref(), &mut spec)?;
    spec.digital = digital_table(&ctx, raw.digital.as_ref(), spec.output)?;
    spec.noise = noise_table(&ctx, raw.noise.as_ref())?;
    spec.stability = stability_table(&ctx, raw.stability.as_ref())?;
    spec.odr = odr_table(&ctx, raw.odr.as_deref().unwrap_or(&[]), spec.output)?;
    spec.full_scale =
        full_scale_table(&ctx, raw.full_scale.as_deref().unwrap_or(&[]), spec.output)?;
    spec.sources = sources_table(&ctx, raw.sources.as_ref())?;
    spec.figures = present_figures(&raw);
    Ok(spec)
}

/// `[part]`: names, axes, output type, grade and `not_given`; the rest of the returned
/// spec is empty, for the other tables to fill.
fn part_table(ctx: &Ctx, part: &Spanned<RawPart>) -> Result<Spec, SpecError> {
    let p = part.get_ref();
    let axes_text = p.axes.get_ref();
    let mut axes = [false; 3];
    for ch in axes_text.chars() {
        match Axis::from_letter(&ch.to_string()) {
            Some(a) if !axes[a as usize] => axes[a as usize] = true,
            _ => {
                return Err(ctx.err(
                    p.axes.span(),
                    "part.axes",
                    format!(
                        "`{axes_text}` is not a set of axes: use the letters x, y, z once each, \
                         e.g. \"xyz\" or \"z\""
                    ),
                ))
            }
        }
    }
    if axes_text.is_empty() {
        return Err(ctx.err(
            p.axes.span(),
            "part.axes",
            "no axes: use e.g. \"xyz\" or \"z\"",
        ));
    }
    let output = match p.output.get_ref().as_str() {
        "analog" => OutputKind::Analog,
        "digital" => OutputKind::Digital,
        other => {
            return Err(ctx.err(
                p.output.span(),
                "part.output",
                format!("`{other}` is not an output type: valid are \"analog\", \"digital\""),
            ))
        }
    };
    if p.name.get_ref().trim().is_empty() {
        return Err(ctx.err(p.name.span(), "part.name", "empty name"));
    }
    if p.datasheet.get_ref().trim().is_empty() {
        return Err(ctx.err(
            p.datasheet.span(),
            "part.datasheet",
            "name the datasheet and its revision the figures come from",
        ));
    }
    if let Some(u) = &p.unconfirmed {
        return Err(ctx.err(
            u.span(),
            "part.unconfirmed",
            "`unconfirmed` is replaced by [sources]: give each such figure an entry \
             \"sensor.x\" = { source = \"…\", confirmed = false, reason = \"…\" }",
        ));
    }
    let grade = match &p.grade {
        None => None,
        Some(g) => Some(
            Grade::ALL
                .into_iter()
                .find(|x| x.name() == g.get_ref().as_str())
                .ok_or_else(|| {
                    ctx.err(
                        g.span(),
                        "part.grade",
                        format!(
                            "`{}` is not a grade: valid are consumer, industrial, tactical, navigation",
                            g.get_ref()
                        ),
                    )
                })?,
        ),
    };
    let not_given = not_given_list(ctx, p.not_given.as_deref().unwrap_or(&[]))?;
    Ok(Spec {
        source: String::new(),
        name: p.name.get_ref().clone(),
        manufacturer: p.manufacturer.clone().unwrap_or_default(),
        description: p.description.clone().unwrap_or_default(),
        datasheet: p.datasheet.get_ref().clone(),
        conditions: p.conditions.clone().unwrap_or_default(),
        grade,
        not_given,
        sources: BTreeMap::new(),
        figures: Vec::new(),
        output,
        axes: AxisSet(axes),
        range_mps2: AxisFigures::default(),
        sensitivity: AxisFigures::default(),
        nonlinearity_fs: None,
        package_alignment_rad: None,
        interaxis_alignment_rad: None,
        cross_axis: None,
        noise_density_mps2_per_rthz: AxisFigures::default(),
        bandwidth_hz: None,
        resonant_frequency_hz: None,
        sensitivity_tempco_per_k: None,
        zero_g_v: None,
        zero_g_offset_mps2: None,
        zero_g_tempco_mps2_per_k: None,
        zero_g_drift_mps2: None,
        vibration_rectification_per_mps2: None,
        analog: None,
        reference_temperature_c: 25.0,
        operating_temperature_c: None,
        digital: None,
        noise: NoiseSpec::default(),
        stability: StabilitySpec::default(),
        odr: Vec::new(),
        full_scale: Vec::new(),
    })
}

/// `part.not_given`: each entry a figure's dotted path, optionally followed by a note.
fn not_given_list(ctx: &Ctx, entries: &[Spanned<String>]) -> Result<Vec<NotGiven>, SpecError> {
    let mut not_given = Vec::new();
    for entry in entries {
        let t = entry.get_ref().trim();
        let end = t
            .find(|c: char| c.is_whitespace() || c == '(')
            .unwrap_or(t.len());
        let (field, note) = (&t[..end], t[end..].trim());
        if !FIGURE_FIELDS.contains(&field) {
            return Err(ctx.err(
                entry.span(),
                "part.not_given",
                format!(
                    "`{field}` is not a figure; valid: {}",
                    FIGURE_FIELDS.join(", ")
                ),
            ));
        }
        not_given.push(NotGiven {
            field: field.to_string(),
            note: note.to_string(),
        });
    }
    Ok(not_given)
}

/// The sensitivity's dimension for a part's output type.
fn sensitivity_dimension(output: OutputKind) -> Dimension {
    match output {
        OutputKind::Analog => Dimension::Sensitivity,
        OutputKind::Digital => Dimension::DigitalSensitivity,
    }
}

/// `sensor.range`: a full-scale magnitude per axis ("±3.6 g" and "3.6 g" mean the same).
fn range_figures(ctx: &Ctx, v: &Field, table: Range<usize>) -> Result<AxisFigures, SpecError> {
    let mut range = ctx.required(
        v,
        table,
        "sensor.range",
        Dimension::Acceleration,
        Check::Any,
        "range = \"±3 g\"",
    )?;
    let span = v.as_ref().expect("required").span();
    // "-3.6 g" is not a ± bound: a negative magnitude is a mistake, not a spelling of 3.6 g.
    if let Some(a) = ctx
        .axes
        .iter()
        .find(|a| range[*a as usize].typ.is_some_and(|t| t < 0.0))
    {
        return Err(ctx.err(
            span,
            "sensor.range",
            format!(
                "the {} axis has a negative full-scale range; a range is a magnitude, \
                 valid: e.g. \"±3 g\" or \"3.6 g\"",
                a.letter()
            ),
        ));
    }
    for f in range.iter_mut() {
        let (lo, hi) = (f.min.map(f64::abs), f.max.map(f64::abs));
        *f = match (f.typ, lo, hi) {
            (None, Some(a), Some(b)) if a == b => Figure {
                min: None,
                typ: Some(a),
                max: None,
            },
            (t, lo, hi) => Figure {
                min: lo,
                typ: t.map(f64::abs),
                max: hi,
            },
        };
    }
    if let Some(a) = ctx.axes.iter().find(|a| {
        range[*a as usize]
            .nominal()
            .is_none_or(|r| r.is_nan() || r <= 0.0)
    }) {
        return Err(ctx.err(
            span,
            "sensor.range",
            format!(
                "the {} axis has no positive full-scale range; valid: e.g. \"±3 g\"",
                a.letter()
            ),
        ));
    }
    Ok(range)
}

/// `[sensor]`.
fn sensor_table(ctx: &Ctx, sensor: &Spanned<RawSensor>, out: &mut Spec) -> Result<(), SpecError> {
    let s = sensor.get_ref();
    let ss = sensor.span();
    out.range_mps2 = range_figures(ctx, &s.range, ss.clone())?;
    out.sensitivity = ctx.required(
        &s.sensitivity,
        ss.clone(),
        "sensor.sensitivity",
        sensitivity_dimension(out.output),
        Check::Positive,
        if out.output == OutputKind::Analog {
            "sensitivity = \"300 mV/g\""
        } else {
            "sensitivity = \"16384 LSB/g\""
        },
    )?;
    out.noise_density_mps2_per_rthz = ctx.required(
        &s.noise_density,
        ss,
        "sensor.noise_density",
        Dimension::NoiseDensity,
        NOISE_DENSITY,
        "noise_density = \"150 ug/rtHz\"",
    )?;
    for (name, v, figs) in [
        ("sensor.sensitivity", &s.sensitivity, &out.sensitivity),
        (
            "sensor.noise_density",
            &s.noise_density,
            &out.noise_density_mps2_per_rthz,
        ),
    ] {
        if let Some(a) = ctx
            .axes
            .iter()
            .find(|a| figs[*a as usize].nominal().is_none())
        {
            return Err(ctx.err(
                v.as_ref().expect("required").span(),
                name,
                format!(
                    "no typical value (or min and max) for the {} axis",
                    a.letter()
                ),
            ));
        }
    }
    use Check::{Any, Positive};
    use Dimension as D;
    let opt = |v: &Field, name: &str, dim, check| ctx.optional(v, name, dim, check);
    out.nonlinearity_fs = opt(
        &s.nonlinearity,
        "sensor.nonlinearity",
        D::FullScaleRatio,
        NONLINEARITY,
    )?;
    out.package_alignment_rad = opt(
        &s.package_alignment,
        "sensor.package_alignment",
        D::Angle,
        ALIGNMENT,
    )?;
    out.interaxis_alignment_rad = opt(
        &s.interaxis_alignment,
        "sensor.interaxis_alignment",
        D::Angle,
        ALIGNMENT,
    )?;
    out.cross_axis = opt(&s.cross_axis, "sensor.cross_axis", D::Ratio, CROSS_AXIS)?;
    out.bandwidth_hz = opt(&s.bandwidth, "sensor.bandwidth", D::Frequency, Positive)?;
    out.resonant_frequency_hz = opt(
        &s.resonant_frequency,
        "sensor.resonant_frequency",
        D::Frequency,
        Positive,
    )?;
    out.sensitivity_tempco_per_k = opt(
        &s.sensitivity_tempco,
        "sensor.sensitivity_tempco",
        D::RatioTempco,
        Any,
    )?;
    out.zero_g_v = opt(&s.zero_g, "sensor.zero_g", D::Voltage, Any)?;
    out.zero_g_offset_mps2 = opt(
        &s.zero_g_offset,
        "sensor.zero_g_offset",
        D::Acceleration,
        Any,
    )?;
    out.zero_g_tempco_mps2_per_k = opt(
        &s.zero_g_tempco,
        "sensor.zero_g_tempco",
        D::AccelerationTempco,
        Any,
    )?;
    out.zero_g_drift_mps2 = opt(&s.zero_g_drift, "sensor.zero_g_drift", D::Acceleration, Any)?;
    out.vibration_rectification_per_mps2 = opt(
        &s.vibration_rectification,
        "sensor.vibration_rectification",
        D::VibrationRectification,
        Any,
    )?;
    Ok(())
}

/// `[analog]`: required for analog parts, refused on digital ones.
fn analog_table(
    ctx: &Ctx,
    raw: &RawSpec,
    output: OutputKind,
) -> Result<Option<AnalogSpec>, SpecError> {
    let a = match (&raw.analog, output) {
        (Some(a), OutputKind::Analog) => a,
        (Some(a), OutputKind::Digital) => {
            return Err(ctx.err(
                a.span(),
                "analog",
                "an [analog] table on a digital part (part.output = \"digital\")",
            ))
        }
        (None, OutputKind::Analog) => {
            return Err(ctx.err(
                raw.part.span(),
                "analog",
                "missing [analog] table: an analog part needs ratiometric and reference_supply",
            ))
        }
        (None, OutputKind::Digital) => return Ok(None),
    };
    let r = a.get_ref();
    use Check::{NonNegative, Positive};
    use Dimension as D;
    let reference = ctx
        .scalar(&r.reference_supply, "analog.reference_supply", D::Voltage, Positive)?
        .and_then(|f| f.nominal())
        .ok_or_else(|| ctx.err(a.span(), "analog.reference_supply", "missing required field: the supply at which sensitivity and zero-g are specified, e.g. reference_supply = \"3 V\""))?;
    Ok(Some(AnalogSpec {
        ratiometric: r.ratiometric,
        reference_supply_v: reference,
        supply_v: ctx
            .scalar(&r.supply, "analog.supply", D::Voltage, Positive)?
            .unwrap_or(Figure {
                min: None,
                typ: Some(reference),
                max: None,
            }),
        output_swing_v: ctx.scalar(
            &r.output_swing,
            "analog.output_swing",
            D::Voltage,
            NonNegative,
        )?,
        filter_resistor_ohm: ctx.scalar(
            &r.filter_resistor,
            "analog.filter_resistor",
            D::Resistance,
            Positive,
        )?,
        filter_capacitor_f: ctx.scalar(
            &r.filter_capacitor,
            "analog.filter_capacitor",
            D::Capacitance,
            Positive,
        )?,
    }))
}

/// `[environment]`: reference temperature (default 25 °C) and operating range.
fn environment_table(
    ctx: &Ctx,
    env: Option<&RawEnvironment>,
    out: &mut Spec,
) -> Result<(), SpecError> {
    let Some(env) = env else { return Ok(()) };
    let t = Dimension::Temperature;
    out.reference_temperature_c = ctx
        .scalar(
            &env.reference_temperature,
            "environment.reference_temperature",
            t,
            TEMPERATURE,
        )?
        .and_then(|f| f.nominal())
        .unwrap_or(25.0);
    out.operating_temperature_c = ctx.scalar(
        &env.operating_temperature,
        "environment.operating_temperature",
        t,
        TEMPERATURE,
    )?;
    Ok(())
}

/// `[digital]`: digital parts only.
fn digital_table(
    ctx: &Ctx,
    digital: Option<&Spanned<RawDigital>>,
    output: OutputKind,
) -> Result<Option<DigitalSpec>, SpecError> {
    match (digital, output) {
        (Some(d), OutputKind::Digital) => {
            let b = *d.get_ref().bits.get_ref();
            if !(2..=32).contains(&b) {
                return Err(ctx.err(
                    d.get_ref().bits.span(),
                    "digital.bits",
                    format!("{b} bits: valid are 2 … 32"),
                ));
            }
            Ok(Some(DigitalSpec { bits: b as u32 }))
        }
        (Some(d), OutputKind::Analog) => Err(ctx.err(
            d.span(),
            "digital",
            "a [digital] table on an analog part (part.output = \"analog\")",
        )),
        (None, _) => Ok(None),
    }
}

/// `[noise]`.
fn noise_table(ctx: &Ctx, noise: Option<&Spanned<RawNoise>>) -> Result<NoiseSpec, SpecError> {
    let Some(n) = noise else {
        return Ok(NoiseSpec::default());
    };
    let r = n.get_ref();
    let white_two_sided = match r.white_convention.as_ref().map(|s| s.get_ref().as_str()) {
        None | Some("one-sided") => false,
        Some("two-sided") => true,
        Some(other) => {
            return Err(ctx.err(
                r.white_convention.as_ref().expect("some").span(),
                "noise.white_convention",
                format!("`{other}`: valid are \"one-sided\" (datasheet habit, default) and \"two-sided\" (ADEV at 1 s)"),
            ))
        }
    };
    use Check::{NonNegative, Positive};
    use Dimension as D;
    let band = ctx.scalar(
        &r.instability_band,
        "noise.instability_band",
        D::Time,
        Positive,
    )?;
    let instability_band_s = match band {
        None => None,
        Some(f) => match (f.min, f.max) {
            (Some(lo), Some(hi)) if lo > 0.0 && hi >= 10.0 * lo => Some((lo, hi)),
            _ => {
                return Err(ctx.err(
                    r.instability_band.as_ref().expect("some").span(),
                    "noise.instability_band",
                    "give { min = \"1 s\", max = \"1000 s\" } with max ≥ 10·min > 0",
                ))
            }
        },
    };
    let tau = ctx.scalar(
        &r.gauss_markov_tau,
        "noise.gauss_markov_tau",
        D::Time,
        Positive,
    )?;
    let sigma = ctx.optional(
        &r.gauss_markov_sigma,
        "noise.gauss_markov_sigma",
        D::Acceleration,
        NonNegative,
    )?;
    if sigma.is_some() != tau.is_some() {
        return Err(ctx.err(
            n.span(),
            "noise.gauss_markov_tau",
            "a Gauss–Markov term needs both gauss_markov_sigma and gauss_markov_tau",
        ));
    }
    Ok(NoiseSpec {
        white_two_sided,
        bias_instability_mps2: ctx.optional(
            &r.bias_instability,
            "noise.bias_instability",
            D::Acceleration,
            NonNegative,
        )?,
        instability_band_s,
        gauss_markov_sigma_mps2: sigma,
        gauss_markov_tau_s: tau.and_then(|t| t.nominal()),
        random_walk_mps2_rthz: ctx.optional(
            &r.random_walk,
            "noise.random_walk",
            D::RandomWalk,
            NonNegative,
        )?,
        turn_on_bias_mps2: ctx.optional(
            &r.turn_on_bias,
            "noise.turn_on_bias",
            D::Acceleration,
            NonNegative,
        )?,
    })
}

/// `[stability]`: long-term and process figures, all optional.
fn stability_table(ctx: &Ctx, st: Option<&RawStability>) -> Result<StabilitySpec, SpecError> {
    let Some(r) = st else {
        return Ok(StabilitySpec::default());
    };
    use Dimension::{Acceleration, Ratio};
    let opt = |v: &Field, name: &str, dim| ctx.optional(v, name, dim, Check::Any);
    Ok(StabilitySpec {
        offset_hysteresis_mps2: opt(
            &r.offset_hysteresis,
            "stability.offset_hysteresis",
            Acceleration,
        )?,
        sensitivity_hysteresis: opt(
            &r.sensitivity_hysteresis,
            "stability.sensitivity_hysteresis",
            Ratio,
        )?,
        offset_aging_mps2: opt(&r.offset_aging, "stability.offset_aging", Acceleration)?,
        sensitivity_aging: opt(&r.sensitivity_aging, "stability.sensitivity_aging", Ratio)?,
        reflow_offset_shift_mps2: opt(
            &r.reflow_offset_shift,
            "stability.reflow_offset_shift",
            Acceleration,
        )?,
    })
}

/// `[[odr]]`: a digital part's output-data-rate settings, sorted by rate (entries at
/// the same rate keep their order).
fn odr_table(
    ctx: &Ctx,
    entries: &[Spanned<RawOdr>],
    output: OutputKind,
) -> Result<Vec<OdrSetting>, SpecError> {
    let mut out = Vec::new();
    for (k, e) in entries.iter().enumerate() {
        let name = |f: &str| format!("odr[{k}].{f}");
        if output == OutputKind::Analog {
            return Err(ctx.err(
                e.span(),
                "odr",
                "[[odr]] on an analog part: output data rates belong to digital parts \
                 (an analog part's sampling is the user's ADC)",
            ));
        }
        let r = e.get_ref();
        use Dimension::{Frequency, NoiseDensity};
        let rate = ctx
            .scalar(&r.rate, &name("rate"), Frequency, Check::Positive)?
            .and_then(|f| f.nominal())
            .ok_or_else(|| {
                ctx.err(
                    e.span(),
                    &name("rate"),
                    "missing required field: the output data rate, e.g. rate = \"104 Hz\"",
                )
            })?;
        let bandwidth = odr_bandwidth(ctx, &r.bandwidth, &name("bandwidth"), rate)?;
        let filter_order = match &r.filter_order {
            None => None,
            Some(o) if (1..=8).contains(o.get_ref()) => Some(*o.get_ref() as u32),
            Some(o) => {
                return Err(ctx.err(
                    o.span(),
                    &name("filter_order"),
                    format!("order {}: valid are 1 … 8", o.get_ref()),
                ))
            }
        };
        if filter_order.is_some() && bandwidth.is_none() {
            return Err(ctx.err(
                e.span(),
                &name("filter_order"),
                "a filter order needs the bandwidth it belongs to (bandwidth = \"52 Hz\")",
            ));
        }
        out.push(OdrSetting {
            rate_hz: rate,
            bandwidth_hz: bandwidth,
            noise_density_mps2_per_rthz: ctx.optional(
                &r.noise_density,
                &name("noise_density"),
                NoiseDensity,
                Check::NonNegative,
            )?,
            mode: r.mode.clone(),
            filter_order,
            citation: entry_citation(
                ctx,
                e.span(),
                &name("source"),
                &r.source,
                r.confirmed,
                &r.reason,
            )?,
        });
    }
    out.sort_by(|a, b| a.rate_hz.total_cmp(&b.rate_hz));
    Ok(out)
}

/// An `[[odr]]` entry's bandwidth: a frequency (per axis if need be), or `"ODR/n"` for a
/// fraction of the entry's rate.
fn odr_bandwidth(
    ctx: &Ctx,
    v: &Field,
    field: &str,
    rate_hz: f64,
) -> Result<Option<AxisFigures>, SpecError> {
    if let Some(Spanned { .. }) = v {
        let sv = v.as_ref().expect("some");
        if let RawValue::Text(t) = sv.get_ref() {
            if let Some(rest) = t.trim().strip_prefix("ODR") {
                let n: f64 = rest
                    .trim()
                    .strip_prefix('/')
                    .and_then(|d| d.trim().parse().ok())
                    .filter(|d: &f64| d.is_finite() && *d >= 1.0)
                    .ok_or_else(|| {
                        ctx.err(
                            sv.span(),
                            field,
                            format!("`{t}`: write a fraction of the rate as \"ODR/n\" with n ≥ 1 (e.g. \"ODR/2\"), or a frequency"),
                        )
                    })?;
                let f = Figure {
                    min: None,
                    typ: Some(rate_hz / n),
                    max: None,
                };
                let mut out = AxisFigures::default();
                for a in ctx.axes.iter() {
                    out[a as usize] = f;
                }
                return Ok(Some(out));
            }
        }
    }
    let b = ctx.optional(v, field, Dimension::Frequency, Check::Positive)?;
    if let (Some(figs), Some(sv)) = (&b, v) {
        if let Some(a) = ctx
            .axes
            .iter()
            .find(|a| figs[*a as usize].nominal().is_none())
        {
            return Err(ctx.err(
                sv.span(),
                field,
                format!("no typical value for the {} axis", a.letter()),
            ));
        }
    }
    Ok(b)
}

/// The `source` (with optional `confirmed`, `reason`) of an `[[odr]]` or `[[full_scale]]`
/// entry.
fn entry_citation(
    ctx: &Ctx,
    span: Range<usize>,
    field: &str,
    source: &Option<String>,
    confirmed: Option<bool>,
    reason: &Option<String>,
) -> Result<Citation, SpecError> {
    let confirmed = confirmed.unwrap_or(true);
    if !confirmed && reason.as_deref().is_none_or(|r| r.trim().is_empty()) {
        return Err(ctx.err(
            span,
            field,
            "confirmed = false needs the reason (reason = \"not in the stored copy\")",
        ));
    }
    Ok(Citation {
        source: source.clone().unwrap_or_default(),
        confirmed,
        reason: reason.clone(),
    })
}

/// `[[full_scale]]`: each range setting with its sensitivity (and noise where it differs).
fn full_scale_table(
    ctx: &Ctx,
    entries: &[Spanned<RawFullScale>],
    output: OutputKind,
) -> Result<Vec<FullScaleSetting>, SpecError> {
    let mut out = Vec::new();
    for (k, e) in entries.iter().enumerate() {
        let name = |f: &str| format!("full_scale[{k}].{f}");
        let r = e.get_ref();
        let range = ctx
            .scalar(
                &r.range,
                &name("range"),
                Dimension::Acceleration,
                Check::Any,
            )?
            .map(|f| f.bound())
            .filter(|b| *b > 0.0)
            .ok_or_else(|| {
                ctx.err(
                    e.span(),
                    &name("range"),
                    "missing or zero: the full-scale range, e.g. range = \"±2 g\"",
                )
            })?;
        out.push(FullScaleSetting {
            range_mps2: range,
            sensitivity: ctx.optional(
                &r.sensitivity,
                &name("sensitivity"),
                sensitivity_dimension(output),
                Check::Positive,
            )?,
            noise_density_mps2_per_rthz: ctx.optional(
                &r.noise_density,
                &name("noise_density"),
                Dimension::NoiseDensity,
                Check::NonNegative,
            )?,
            citation: entry_citation(
                ctx,
                e.span(),
                &name("source"),
                &r.source,
                r.confirmed,
                &r.reason,
            )?,
        });
    }
    Ok(out)
}

/// Whether `key` names a citable field, or one bound/axis of one (`sensor.range.min`,
/// `sensor.noise_density.z`, `sensor.zero_g.x.max`).
fn citable(key: &str) -> bool {
    FIGURE_FIELDS.iter().chain(CONDITION_FIELDS).any(|f| {
        key.strip_prefix(f).is_some_and(|rest| {
            rest.split('.')
                .skip(1)
                .all(|p| matches!(p, "min" | "typ" | "max" | "x" | "y" | "z"))
                && (rest.is_empty() || rest.starts_with('.') && rest.len() > 1)
        })
    })
}

/// `[sources]`: where each figure was read.
fn sources_table(
    ctx: &Ctx,
    sources: Option<&BTreeMap<String, Spanned<RawCitation>>>,
) -> Result<BTreeMap<String, Citation>, SpecError> {
    let mut out = BTreeMap::new();
    for (key, v) in sources.into_iter().flatten() {
        let field = format!("sources.\"{key}\"");
        if !citable(key) {
            return Err(ctx.err(
                v.span(),
                &field,
                format!(
                    "`{key}` is not a figure of a spec file (optionally followed by .min/.typ/.max \
                     or .x/.y/.z); valid: {}",
                    FIGURE_FIELDS.join(", ")
                ),
            ));
        }
        let c = v.get_ref();
        if c.source.trim().is_empty() {
            return Err(ctx.err(
                v.span(),
                &field,
                "empty source: name the document and revision, table, row and condition column",
            ));
        }
        let confirmed = c.confirmed.unwrap_or(true);
        if c.table && !confirmed && c.reason.as_deref().is_none_or(|r| r.trim().is_empty()) {
            return Err(ctx.err(
                v.span(),
                &field,
                "confirmed = false needs the reason (reason = \"not in the stored copy\")",
            ));
        }
        out.insert(
            key.clone(),
            Citation {
                source: c.source.clone(),
                confirmed,
                reason: c.reason.clone(),
            },
        );
    }
    Ok(out)
}

/// The figures a file gives, as dotted paths in [`FIGURE_FIELDS`] order.
fn present_figures(raw: &RawSpec) -> Vec<String> {
    let s = raw.sensor.get_ref();
    let mut present: Vec<(&str, bool)> = vec![
        ("sensor.range", s.range.is_some()),
        ("sensor.sensitivity", s.sensitivity.is_some()),
        ("sensor.nonlinearity", s.nonlinearity.is_some()),
        ("sensor.package_alignment", s.package_alignment.is_some()),
        (
            "sensor.interaxis_alignment",
            s.interaxis_alignment.is_some(),
        ),
        ("sensor.cross_axis", s.cross_axis.is_some()),
        ("sensor.noise_density", s.noise_density.is_some()),
        ("sensor.bandwidth", s.bandwidth.is_some()),
        ("sensor.resonant_frequency", s.resonant_frequency.is_some()),
        ("sensor.sensitivity_tempco", s.sensitivity_tempco.is_some()),
        ("sensor.zero_g", s.zero_g.is_some()),
        ("sensor.zero_g_offset", s.zero_g_offset.is_some()),
        ("sensor.zero_g_tempco", s.zero_g_tempco.is_some()),
        ("sensor.zero_g_drift", s.zero_g_drift.is_some()),
        (
            "sensor.vibration_rectification",
            s.vibration_rectification.is_some(),
        ),
    ];
    if let Some(a) = &raw.analog {
        let a = a.get_ref();
        present.extend([
            ("analog.ratiometric", true),
            ("analog.reference_supply", a.reference_supply.is_some()),
            ("analog.supply", a.supply.is_some()),
            ("analog.output_swing", a.output_swing.is_some()),
            ("analog.filter_resistor", a.filter_resistor.is_some()),
            ("analog.filter_capacitor", a.filter_capacitor.is_some()),
        ]);
    }
    present.push(("digital.bits", raw.digital.is_some()));
    if let Some(n) = &raw.noise {
        let n = n.get_ref();
        present.extend([
            ("noise.bias_instability", n.bias_instability.is_some()),
            ("noise.gauss_markov_sigma", n.gauss_markov_sigma.is_some()),
            ("noise.gauss_markov_tau", n.gauss_markov_tau.is_some()),
            ("noise.random_walk", n.random_walk.is_some()),
            ("noise.turn_on_bias", n.turn_on_bias.is_some()),
        ]);
    }
    if let Some(st) = &raw.stability {
        present.extend([
            (
                "stability.offset_hysteresis",
                st.offset_hysteresis.is_some(),
            ),
            (
                "stability.sensitivity_hysteresis",
                st.sensitivity_hysteresis.is_some(),
            ),
            ("stability.offset_aging", st.offset_aging.is_some()),
            (
                "stability.sensitivity_aging",
                st.sensitivity_aging.is_some(),
            ),
            (
                "stability.reflow_offset_shift",
                st.reflow_offset_shift.is_some(),
            ),
        ]);
    }
    let env = raw.environment.as_ref();
    present.push((
        "environment.operating_temperature",
        env.is_some_and(|e| e.operating_temperature.is_some()),
    ));
    present
        .into_iter()
        .filter(|(_, p)| *p)
        .map(|(f, _)| f.to_string())
        .collect()
}

/// Best guess at the dotted field a TOML/serde error is about: the enclosing `[table]`,
/// the key at the start of the error's line, and a backquoted name in the message.
fn field_from_toml_error(text: &str, span: &Range<usize>, message: &str) -> String {
    let named = message.find('`').and_then(|start| {
        let len = message[start + 1..].find('`')?;
        let name = &message[start + 1..start + 1 + len];
        (!name.is_empty() && name.chars().all(|c| c.is_alphanumeric() || c == '_')).then_some(name)
    });
    let before = &text[..span.start.min(text.len())];
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("").trim();
    let header = |l: &str| {
        let l = l.trim();
        (l.starts_with('[') && l.ends_with(']'))
            .then(|| l.trim_matches(|c| c == '[' || c == ']').trim().to_string())
    };
    // The table the error's line belongs to (the line itself if it is a header).
    let table = header(line).or_else(|| text[..start].lines().rev().find_map(header));
    let key = line.split('=').next().unwrap_or("").trim();
    let key = (header(line).is_none()
        && !key.is_empty()
        && key.len() <= 40
        && !key.contains(['{', '"', '[', ']', '#']))
    .then_some(key);
    let mut path: Vec<&str> = table.as_deref().into_iter().collect();
    path.extend(key);
    if let Some(n) = named {
        if path.last() != Some(&n) {
            path.push(n);
        }
    }
    if path.is_empty() {
        "(syntax)".to_string()
    } else {
        path.join(".")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn line_col_counts_characters() {
        let t = "a\nµb = 1\n";
        assert_eq!(line_col(t, 0), (1, 1));
        assert_eq!(line_col(t, 2), (2, 1));
        assert_eq!(line_col(t, 2 + "µb".len()), (2, 3));
    }

    #[test]
    fn figure_bound_and_nominal() {
        let f = Figure {
            min: Some(-2.0),
            typ: None,
            max: Some(1.0),
        };
        assert_eq!(f.bound(), 2.0);
        assert_eq!(f.nominal(), Some(-0.5));
    }
    const FULL: &str = r#"
[part]
name = "P"
output = "digital"
axes = "xyz"
datasheet = "DS1 Rev 2"
grade = "tactical"
not_given = ["sensor.cross_axis (no figure)", "noise.turn_on_bias"]

[sensor]
range = "±2 g"
sensitivity = { min = "15000 LSB/g", typ = "16384 LSB/g", max = "17000 LSB/g" }
noise_density = "70 ug/rtHz"
zero_g_drift = "±125 mg"
vibration_rectification = "±0.1 mg/g^2"

[digital]
bits = 16

[stability]
offset_hysteresis = "±1 mg"
sensitivity_aging = "±0.2 %"

[[odr]]
rate = "208 Hz"
bandwidth = "104 Hz"
filter_order = 2
source = "DS1 Rev 2, Table 3"

[[odr]]
rate = "104 Hz"
bandwidth = "52 Hz"
noise_density = "80 ug/rtHz"
mode = "normal"
source = "DS1 Rev 2, Table 3"

[[full_scale]]
range = "±4 g"
sensitivity = "0.122 mg/LSB"
source = "DS1 Rev 2, Table 2"

[sources]
"sensor.range" = "DS1 Rev 2, Table 2, FS"
"sensor.sensitivity" = "DS1 Rev 2, Table 2, So"
"sensor.sensitivity.min" = { source = "DS1 Rev 2, Table 2", confirmed = false, reason = "cut" }
"sensor.noise_density" = "DS1 Rev 2, Table 2, An"
"sensor.zero_g_drift" = "DS1 Rev 2, Table 2"
"digital.bits" = { source = "DS1 Rev 2, §9", confirmed = true }
"stability.offset_hysteresis" = { source = "memory", confirmed = false, reason = "not read" }
"#;

    #[test]
    fn additions_parse_to_si_with_their_citations() {
        let s = parse_spec(FULL, "full.toml").unwrap_or_else(|e| panic!("{e}"));
        let g = units::STANDARD_GRAVITY_MPS2;
        assert_eq!(s.grade, Some(Grade::Tactical));
        assert_eq!(s.not_given.len(), 2);
        assert_eq!(s.not_given[0].field, "sensor.cross_axis");
        assert_eq!(s.not_given[0].note, "(no figure)");
        assert!(s.is_not_given("noise.turn_on_bias"));
        let vr = s.vibration_rectification_per_mps2.unwrap()[0].max.unwrap();
        assert!((vr - 0.1e-3 / g).abs() < 1e-15, "{vr}");
        assert!((s.zero_g_drift_mps2.unwrap()[2].max.unwrap() - 0.125 * g).abs() < 1e-12);
        assert!(
            (s.stability.offset_hysteresis_mps2.unwrap()[1].max.unwrap() - 1e-3 * g).abs() < 1e-12
        );
        assert!((s.stability.sensitivity_aging.unwrap()[0].max.unwrap() - 0.002).abs() < 1e-15);
        // Sorted by rate; the order only where stated.
        assert_eq!(s.odr.len(), 2);
        assert_eq!(
            (s.odr[0].rate_hz, s.odr[0].bandwidth_on(Axis::Z)),
            (104.0, Some(52.0))
        );
        assert_eq!(s.odr[0].filter_order, None);
        assert_eq!(s.odr[1].filter_order, Some(2));
        assert!(
            (s.odr[0].noise_density_mps2_per_rthz.unwrap()[0]
                .typ
                .unwrap()
                - 80e-6 * g)
                .abs()
                < 1e-15
        );
        assert_eq!(
            s.odr_at(208.0).map(|o| o.bandwidth_on(Axis::X)),
            Some(Some(104.0))
        );
        let t = FULL.replace("bandwidth = \"104 Hz\"", "bandwidth = \"ODR/4\"");
        let q = parse_spec(&t, "f.toml").unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(q.odr[1].bandwidth_on(Axis::Y), Some(52.0));
        let t = FULL.replace("bandwidth = \"104 Hz\"", "bandwidth = \"ODR/0.5\"");
        assert!(parse_spec(&t, "f.toml")
            .unwrap_err()
            .message
            .contains("ODR/n"));
        assert!(s.odr_at(100.0).is_none());
        assert!((s.full_scale[0].range_mps2 - 4.0 * g).abs() < 1e-12);
        // Present figures: range, sensitivity, noise, drift, VRE, bits, two stability.
        assert_eq!(s.figures.len(), 8, "{:?}", s.figures);
        // sensitivity has an unconfirmed bound; offset_hysteresis is unconfirmed;
        // vibration_rectification and sensitivity_aging are uncited.
        assert!(!s.is_confirmed("sensor.sensitivity"));
        assert!(s.is_confirmed("sensor.range"));
        assert!(s.is_confirmed("digital.bits"));
        assert_eq!(s.confirmed_count(), (4, 8));
        assert_eq!(
            s.uncited(),
            vec![
                "sensor.vibration_rectification",
                "stability.sensitivity_aging"
            ]
        );
        assert_eq!(s.citations("sensor.sensitivity").count(), 2);
        // A key is not a prefix match: `sensor.zero_g` does not cite `sensor.zero_g_drift`.
        assert_eq!(s.citations("sensor.zero_g").count(), 0);
    }

    #[test]
    fn odr_filter_order_needs_its_bandwidth_and_a_sane_value() {
        let t = FULL.replace("bandwidth = \"104 Hz\"\n", "");
        let e = parse_spec(&t, "f.toml").unwrap_err();
        assert_eq!(e.field, "odr[0].filter_order");
        let t = FULL.replace("filter_order = 2", "filter_order = 12");
        let e = parse_spec(&t, "f.toml").unwrap_err();
        assert!(e.message.contains("valid are 1 … 8"), "{e}");
    }
}
