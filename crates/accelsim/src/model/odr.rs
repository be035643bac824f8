//! Output data rates of a digital part: which one a run uses, and the part's figures there.
//!
//! A digital part outputs samples only at the rates of its `[[odr]]` table, each behind its
//! decimation filter (bandwidth as the datasheet gives it, e.g. ODR/2 or ODR/4). The rule:
//!
//! - an explicit ODR (`--odr`) must be one of the table's rates, and an explicit sample
//!   rate, if given too, must equal it;
//! - an explicit sample rate alone must be one of the table's rates (refused with the list);
//! - with neither explicit, the run uses the lowest ODR ≥ the default sample rate (or
//!   the highest ODR if none is that high).
//!
//! At the chosen ODR the output filter is that entry's low-pass (its stated order, first
//! order when none is stated) and the white-noise density the entry's, where it gives one.
//! An entry without a bandwidth leaves the output band-limited at ODR/2 with no further
//! shaping (an ideal decimation filter: no aliasing), which [`OdrPick::note`] says.
//! Parts without an ODR table (analog parts) keep their spec's configuration; sampling an
//! analog output is the user's ADC's business, and so is its anti-alias filter.

use crate::model::params::Params;
use crate::spec::{Axis, OdrSetting};

/// A refused rate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OdrError {
    /// The rate is not one of the part's output data rates.
    #[error("{part} outputs only at its output data rates: {rate} Hz is not one; valid: {valid}")]
    NotAnOdr {
        /// Part.
        part: String,
        /// Requested rate, Hz.
        rate: f64,
        /// The table's rates, e.g. `12.5, 26, 52 Hz`.
        valid: String,
    },
    /// Sample rate and ODR both given and different.
    #[error("sample rate {rate} Hz differs from the output data rate {odr} Hz: a digital part's samples come at its ODR (give one of them, or the same value)")]
    Mismatch {
        /// Sample rate, Hz.
        rate: f64,
        /// ODR, Hz.
        odr: f64,
    },
    /// An ODR asked of a part without an ODR table.
    #[error("{0} has no output-data-rate table ([[odr]] in its spec): leave out the ODR")]
    NoTable(String),
}

/// The ODR a run uses and what it changes.
#[derive(Debug, Clone, PartialEq)]
pub struct OdrPick {
    /// The ODR (= the run's sample rate), Hz.
    pub rate_hz: f64,
    /// The parameters at that ODR.
    pub params: Params,
    /// The table entry used.
    pub setting: OdrSetting,
}

impl OdrPick {
    /// A one-line description: rate, filter, noise density and mode.
    pub fn note(&self) -> String {
        let filter = match self.setting.bandwidth_on(first_axis(&self.params)) {
            Some(b) => format!(
                "{} low-pass at {} Hz{}",
                order_name(self.params.filter_order),
                fmt(b),
                if self.setting.filter_order.is_none() {
                    " (order not stated: first order assumed)"
                } else {
                    ""
                }
            ),
            None => "no bandwidth given: band-limited at ODR/2, not shaped".to_string(),
        };
        let nu = self.params.noise_density_mps2_per_rthz[first_axis(&self.params) as usize];
        let noise = format!(
            "noise density {} µg/√Hz ({})",
            fmt(nu / crate::spec::units::STANDARD_GRAVITY_MPS2 * 1e6),
            if self.setting.noise_density_mps2_per_rthz.is_some() {
                "this ODR's"
            } else {
                "the spec's: its ODR table gives none"
            }
        );
        format!(
            "ODR {} Hz{}: {filter}; {noise}",
            fmt(self.rate_hz),
            self.setting
                .mode
                .as_deref()
                .map(|m| format!(" ({m})"))
                .unwrap_or_default()
        )
    }
}

fn order_name(n: u32) -> String {
    match n {
        1 => "first-order".into(),
        n => format!("{n}-pole Butterworth"),
    }
}

fn fmt(x: f64) -> String {
    let s = format!("{x:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn first_axis(p: &Params) -> Axis {
    p.axes.iter().next().unwrap_or(Axis::X)
}

/// The table's distinct rates, e.g. `"12.5, 26, 52 Hz"`.
pub fn rate_list(params: &Params) -> String {
    let mut r: Vec<f64> = params.odr.iter().map(|o| o.rate_hz).collect();
    r.dedup();
    let s: Vec<String> = r.into_iter().map(fmt).collect();
    format!("{} Hz", s.join(", "))
}

fn same(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs())
}

/// The table entry at `rate_hz`: the first with a bandwidth, else the first.
fn entry(params: &Params, rate_hz: f64) -> Option<&OdrSetting> {
    let at = || params.odr.iter().filter(|o| same(o.rate_hz, rate_hz));
    at().find(|o| o.bandwidth_hz.is_some())
        .or_else(|| at().next())
}

/// Chooses the ODR of a run (see the module docs): `rate_hz` is the sample rate,
/// `rate_explicit` whether the user gave it, `odr_hz` an explicit ODR. `Ok(None)`: the part
/// has no ODR table and no ODR was asked for.
pub fn choose(
    params: &Params,
    rate_hz: f64,
    rate_explicit: bool,
    odr_hz: Option<f64>,
) -> Result<Option<OdrPick>, OdrError> {
    if params.odr.is_empty() {
        return match odr_hz {
            Some(_) => Err(OdrError::NoTable(params.name.clone())),
            None => Ok(None),
        };
    }
    let not_an_odr = |rate: f64| OdrError::NotAnOdr {
        part: params.name.clone(),
        rate,
        valid: rate_list(params),
    };
    let rate = match odr_hz {
        Some(o) => {
            if entry(params, o).is_none() {
                return Err(not_an_odr(o));
            }
            if rate_explicit && !same(o, rate_hz) {
                return Err(OdrError::Mismatch {
                    rate: rate_hz,
                    odr: o,
                });
            }
            o
        }
        None if rate_explicit => {
            if entry(params, rate_hz).is_none() {
                return Err(not_an_odr(rate_hz));
            }
            rate_hz
        }
        None => params
            .odr
            .iter()
            .map(|o| o.rate_hz)
            .find(|r| *r >= rate_hz * (1.0 - 1e-9))
            .unwrap_or_else(|| params.odr.last().expect("not empty").rate_hz),
    };
    Ok(Some(
        at_odr(params, rate).expect("rate taken from the table"),
    ))
}

/// The parameters at ODR `rate_hz`: its filter bandwidth and order, its noise density
/// where the entry gives one. `None` if the table has no such rate.
pub fn at_odr(params: &Params, rate_hz: f64) -> Option<OdrPick> {
    let setting = entry(params, rate_hz)?.clone();
    let mut p = params.clone();
    for a in p.axes.iter() {
        let i = a as usize;
        p.bandwidth_hz[i] = setting.bandwidth_on(a);
        if let Some(n) = setting.noise_density_mps2_per_rthz {
            if let Some(v) = n[i].nominal() {
                p.noise_density_mps2_per_rthz[i] = v;
            }
        }
    }
    p.filter_order = setting.filter_order.unwrap_or(1);
    p.odr_hz = Some(setting.rate_hz);
    Some(OdrPick {
        rate_hz: setting.rate_hz,
        params: p,
        setting,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::{derive, Convention};

    fn params(name: &str) -> Params {
        derive(
            &crate::spec::catalog::get(name).unwrap().unwrap(),
            Convention::Datasheet,
        )
    }

    #[test]
    fn explicit_rates_must_be_odrs_and_the_default_takes_the_next_one_up() {
        let p = params("ADXL355");
        let e = choose(&p, 100.0, true, None).unwrap_err();
        assert!(matches!(e, OdrError::NotAnOdr { .. }), "{e}");
        assert!(e.to_string().contains("62.5, 125, 250"), "{e}");
        let pick = choose(&p, 100.0, false, None).unwrap().unwrap();
        assert_eq!(pick.rate_hz, 125.0);
        assert_eq!(pick.params.bandwidth_hz[0], Some(31.25));
        let pick = choose(&p, 4000.0, true, None).unwrap().unwrap();
        assert_eq!(pick.params.bandwidth_hz[2], Some(1000.0));
        assert!(matches!(
            choose(&p, 100.0, true, Some(125.0)),
            Err(OdrError::Mismatch { .. })
        ));
        assert_eq!(
            choose(&p, 125.0, false, Some(125.0))
                .unwrap()
                .unwrap()
                .rate_hz,
            125.0
        );
        // Above the table: the highest ODR.
        assert_eq!(
            choose(&p, 1e5, false, None).unwrap().unwrap().rate_hz,
            4000.0
        );
        // Analog parts have no table.
        let a = params("ADXL335");
        assert_eq!(choose(&a, 100.0, true, None).unwrap(), None);
        assert!(matches!(
            choose(&a, 100.0, true, Some(100.0)),
            Err(OdrError::NoTable(_))
        ));
    }
}
