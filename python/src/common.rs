//! Parts, specs, quantities and sites: the arguments every other call shares.

use accelsim::model::derivation_report::DerivationReport;
use accelsim::model::params::{derive, Convention, MissingPolicy};
use accelsim::model::part::{Instance, Tolerance};
use accelsim::spec::units::{lookup_unit, parse_quantity, Dimension};
use accelsim::spec::{catalog, parse_spec};
use accelsim::world::gravity::{gravity_mps2, GravityModel, Site, KYIV};
use pyo3::prelude::*;

use crate::value_error;

/// Names of the built-in parts, in catalog order.
#[pyfunction]
pub fn parts() -> Vec<String> {
    catalog::names().map(String::from).collect()
}

/// A quantity in SI: a number is taken as given (already SI), a string such as `"1h"` or
/// `"1 kHz"` is parsed with the spec-file unit parser and must be of dimension `dim`
/// (`time`, `frequency`, `voltage`, `acceleration`, `angle`, `length`); a bare number in a
/// string is taken in `default_unit`. `what` names the argument in the error.
#[pyfunction]
#[pyo3(signature = (value, dim, default_unit, what))]
pub fn quantity(
    value: &Bound<'_, PyAny>,
    dim: &str,
    default_unit: &str,
    what: &str,
) -> PyResult<f64> {
    if let Ok(x) = value.extract::<f64>() {
        return Ok(x);
    }
    let text: String = value.extract().map_err(|_| {
        value_error(format!(
            "{what}: give a number (SI) or a string with a unit"
        ))
    })?;
    let dim = dimension(dim)?;
    parse(&text, dim, default_unit, what).map_err(value_error)
}

fn dimension(name: &str) -> PyResult<Dimension> {
    Ok(match name {
        "time" => Dimension::Time,
        "frequency" => Dimension::Frequency,
        "voltage" => Dimension::Voltage,
        "acceleration" => Dimension::Acceleration,
        "angle" => Dimension::Angle,
        "length" => Dimension::Length,
        _ => return Err(value_error(format!("unknown dimension {name}"))),
    })
}

/// The CLI's quantity rule (`crates/accelsim-cli/src/args.rs`): the same messages.
pub(crate) fn parse(
    text: &str,
    dim: Dimension,
    default_unit: &str,
    what: &str,
) -> Result<f64, String> {
    let q = parse_quantity(text).map_err(|e| format!("{what} `{text}`: {e}"))?;
    if q.dimension == Dimension::Ratio && !text.trim().ends_with('%') && !text.contains("ppm") {
        if lookup_unit(default_unit).is_none() {
            return Err(format!("{what}: unknown unit {default_unit}"));
        }
        return parse_quantity(&format!("{} {default_unit}", text.trim()))
            .map(|q| q.value)
            .map_err(|e| format!("{what} `{text}`: {e}"));
    }
    if q.dimension != dim {
        return Err(format!(
            "{what} `{text}` is {}, but {what} must be {}; valid units: {}",
            q.dimension.describe(),
            dim.describe(),
            dim.units().join(", ")
        ));
    }
    Ok(q.value)
}

/// Local gravity, m/s², at `site` (`"kyiv"` or `(lat_deg, lon_deg[, height_m])`) by
/// `model` (`paper`, `grs80` or `wgs84`; see `accelsim::world::gravity`).
#[pyfunction]
#[pyo3(signature = (site="kyiv".into(), model="paper"))]
pub fn gravity(site: SiteArg, model: &str) -> PyResult<f64> {
    let s = site.site()?;
    gravity_mps2(gravity_model(model)?, s.lat_deg, s.height_m).map_err(value_error)
}

/// `"kyiv"` or a (lat, lon[, height]) tuple.
#[derive(FromPyObject)]
pub enum SiteArg {
    /// A name (only `kyiv`).
    Name(String),
    /// Latitude, longitude (degrees) and height (m).
    Coordinates(Vec<f64>),
}

impl From<&str> for SiteArg {
    fn from(s: &str) -> Self {
        SiteArg::Name(s.to_string())
    }
}

impl SiteArg {
    /// The site, checked as the CLI's `--site` is.
    pub fn site(&self) -> PyResult<Site> {
        let s = match self {
            SiteArg::Name(n) if n.eq_ignore_ascii_case("kyiv") => return Ok(KYIV),
            SiteArg::Name(n) => {
                return Err(value_error(format!(
                    "site `{n}`: valid are `kyiv` or (lat, lon[, height]) in degrees and metres"
                )))
            }
            SiteArg::Coordinates(v) => match v.as_slice() {
                [lat, lon] => Site {
                    lat_deg: *lat,
                    lon_deg: *lon,
                    height_m: 0.0,
                },
                [lat, lon, h] => Site {
                    lat_deg: *lat,
                    lon_deg: *lon,
                    height_m: *h,
                },
                _ => return Err(value_error("site: give (lat, lon) or (lat, lon, height)")),
            },
        };
        if !(-90.0..=90.0).contains(&s.lat_deg) {
            return Err(value_error(format!(
                "site: latitude {} ° is outside −90 … 90 °",
                s.lat_deg
            )));
        }
        if !(-180.0..=360.0).contains(&s.lon_deg) || !s.height_m.is_finite() {
            return Err(value_error(format!(
                "site: longitude {} ° is outside −180 … 360 ° (or the height is not finite)",
                s.lon_deg
            )));
        }
        Ok(s)
    }
}

pub(crate) fn gravity_model(text: &str) -> PyResult<GravityModel> {
    text.parse()
        .map_err(|e: String| value_error(format!("gravity model `{text}`: {e}")))
}

pub(crate) fn convention(text: &str) -> PyResult<Convention> {
    text.parse()
        .map_err(|e: String| value_error(format!("convention `{text}`: {e}")))
}

pub(crate) fn tolerance(text: &str) -> PyResult<Tolerance> {
    text.parse()
        .map_err(|e: String| value_error(format!("tolerance `{text}`: {e}")))
}

pub(crate) fn missing(text: &str) -> PyResult<MissingPolicy> {
    text.parse()
        .map_err(|e: String| value_error(format!("missing `{text}`: {e}")))
}

/// `typical`, `worst`, `worst-low` or `seed:N` (the CLI's `--instance`).
pub(crate) fn instance(text: &str, tolerance: Tolerance) -> PyResult<Instance> {
    Instance::parse(text, tolerance).map_err(value_error)
}

/// A part's datasheet: the validated spec file (TOML, datasheet units, read into SI).
#[pyclass(module = "accelsim", frozen, from_py_object)]
#[derive(Clone)]
pub struct Spec {
    pub(crate) spec: std::sync::Arc<accelsim::Spec>,
    toml: Option<String>,
}

#[pymethods]
impl Spec {
    /// A built-in part by name (case-insensitive) or a spec file path (`.toml`).
    #[staticmethod]
    pub fn load(name_or_path: &str) -> PyResult<Spec> {
        let path = std::path::Path::new(name_or_path);
        if path.exists() || name_or_path.ends_with(".toml") {
            let text = accelsim::files::read_to_string_capped(path, accelsim::files::SPEC_LIMIT)
                .map_err(|e| {
                    value_error(format!("cannot read spec file {}: {e}", path.display()))
                })?;
            let spec = parse_spec(&text, &path.display().to_string()).map_err(value_error)?;
            return Ok(Spec {
                spec: spec.into(),
                toml: Some(text),
            });
        }
        match catalog::get(name_or_path) {
            Some(spec) => Ok(Spec {
                spec: spec.map_err(value_error)?.into(),
                toml: catalog::text(name_or_path).map(String::from),
            }),
            None => {
                let near = catalog::suggest(name_or_path);
                let hint = if near.is_empty() {
                    String::new()
                } else {
                    format!("; did you mean {}?", near.join(" or "))
                };
                Err(value_error(format!("unknown part `{name_or_path}`{hint} (accelsim.parts() lists the built-in parts; a spec file must end in .toml)")))
            }
        }
    }

    /// A spec from TOML text; `path` names it in error messages (file:line:column: field).
    #[staticmethod]
    #[pyo3(signature = (text, path="<string>"))]
    pub fn from_toml(text: &str, path: &str) -> PyResult<Spec> {
        let spec = parse_spec(text, path).map_err(value_error)?;
        Ok(Spec {
            spec: spec.into(),
            toml: Some(text.to_string()),
        })
    }

    /// Part number, e.g. `ADXL335`.
    #[getter]
    fn name(&self) -> String {
        self.spec.name.clone()
    }

    /// Sensed axes, e.g. `xyz`.
    #[getter]
    fn axes(&self) -> String {
        self.spec.axes.letters()
    }

    /// `analog` or `digital`.
    #[getter]
    fn output(&self) -> &'static str {
        match self.spec.output {
            accelsim::spec::OutputKind::Analog => "analog",
            accelsim::spec::OutputKind::Digital => "digital",
        }
    }

    /// The datasheet the figures come from.
    #[getter]
    fn datasheet(&self) -> String {
        self.spec.datasheet.clone()
    }

    /// The TOML text the spec was read from.
    #[getter]
    fn toml(&self) -> Option<String> {
        self.toml.clone()
    }

    /// The coefficient derivation as JSON (`accelsim::model::derivation_report`) and as
    /// the CLI's text: (json, text).
    #[pyo3(signature = (convention="datasheet", instance="typical", tolerance="normal", missing="zero"))]
    fn derive_json(
        &self,
        convention: &str,
        instance: &str,
        tolerance: &str,
        missing: &str,
    ) -> PyResult<(String, String)> {
        let conv = crate::common::convention(convention)?;
        let which = crate::common::instance(instance, crate::common::tolerance(tolerance)?)?;
        let mut p = derive(&self.spec, conv);
        p.apply_missing(crate::common::missing(missing)?);
        let part = accelsim::Part::new(&p, which);
        let report = DerivationReport::new(&self.spec, conv, &p, &part, instance);
        let json = serde_json::to_string(&report).map_err(value_error)?;
        Ok((json, report.to_text()))
    }

    /// The coefficient derivation under `convention` (`datasheet` or `paper`) for
    /// `instance` (`typical`, `worst`, `worst-low`, `seed:N`); `missing`: figures the spec
    /// lacks taken as `zero` (perfect) or `conservative` (the class figure). Returns an
    /// `accelsim.Derivation` (the steps, the coefficients, the CLI's text).
    #[pyo3(signature = (convention="datasheet", instance="typical", tolerance="normal", missing="zero"))]
    fn derive<'py>(
        &self,
        py: Python<'py>,
        convention: &str,
        instance: &str,
        tolerance: &str,
        missing: &str,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (json, text) = self.derive_json(convention, instance, tolerance, missing)?;
        py.import("accelsim")?
            .getattr("_derivation")?
            .call1((json, text))
    }

    fn __repr__(&self) -> String {
        format!(
            "Spec({:?}, axes={:?}, output={:?})",
            self.spec.name,
            self.axes(),
            self.output()
        )
    }
}

/// One physical sensor of a part type: its spec, the coefficient convention and the
/// instance (`typical`, `worst`, `worst-low` or `seed:N`, bounds read as `tolerance`).
#[pyclass(module = "accelsim", frozen, from_py_object)]
#[derive(Clone)]
pub struct Part {
    pub(crate) spec: Spec,
    pub(crate) convention: Convention,
    pub(crate) instance: Instance,
    instance_text: String,
}

#[pymethods]
impl Part {
    #[new]
    #[pyo3(signature = (spec, instance="typical", tolerance="normal", convention="datasheet"))]
    fn new(spec: SpecArg, instance: &str, tolerance: &str, convention: &str) -> PyResult<Part> {
        Ok(Part {
            spec: spec.spec()?,
            convention: crate::common::convention(convention)?,
            instance: crate::common::instance(instance, crate::common::tolerance(tolerance)?)?,
            instance_text: instance.to_string(),
        })
    }

    /// The spec.
    #[getter]
    fn spec(&self) -> Spec {
        self.spec.clone()
    }

    /// The instance, as given.
    #[getter]
    fn instance(&self) -> String {
        self.instance_text.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "Part({:?}, instance={:?}, convention={:?})",
            self.spec.spec.name,
            self.instance_text,
            self.convention.name()
        )
    }
}

/// A `Spec` or a part name / spec path.
#[derive(FromPyObject)]
pub enum SpecArg {
    /// A spec object.
    Spec(Spec),
    /// A built-in name or a `.toml` path.
    Name(String),
}

impl SpecArg {
    /// The spec.
    pub fn spec(self) -> PyResult<Spec> {
        match self {
            SpecArg::Spec(s) => Ok(s),
            SpecArg::Name(n) => Spec::load(&n),
        }
    }
}
