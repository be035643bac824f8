//! `accelsim decode`: the paper's equation (4), or the part's ratiometric model.

use accelsim::model::decode::{decode_with_part, eq4_g, in_g, Adc, DecodeError};
use accelsim::model::params::{derive, trim, Convention};
use accelsim::spec::units::{Dimension, STANDARD_GRAVITY_MPS2};
use anyhow::{anyhow, bail, Result};

use crate::args::{load_spec, quantity};

/// Largest --sensitivity accepted, V/g: analog parts give from tens of mV/g to about 1 V/g.
const MAX_SENSITIVITY_V_PER_G: f64 = 20.0;

/// Decode raw ADC counts into acceleration.
///
/// With --sensitivity: the paper's equation (4),
/// A = (ADC·V_ref/(2ⁿ − 1) − V_sup/2) / Sensitivity.
/// With --part: zero-g and sensitivity from the part's ratiometric model at --supply.
#[derive(clap::Args)]
pub struct Args {
    /// Raw readings, comma-separated, one per axis (e.g. 328,327,406).
    #[arg(long, required = true, allow_hyphen_values = true)]
    counts: String,
    /// ADC resolution, bits.
    #[arg(long, default_value_t = 10, allow_hyphen_values = true)]
    adc_bits: u32,
    /// ADC reference voltage (e.g. 5V).
    #[arg(long, default_value = "5V", allow_hyphen_values = true)]
    vref: String,
    /// Accelerometer supply voltage (e.g. 3V).
    #[arg(long, default_value = "3V", allow_hyphen_values = true)]
    supply: String,
    /// Sensitivity for equation (4) (e.g. 300mV/g; a bare number is V/g, at most 20).
    #[arg(long, conflicts_with = "part", allow_hyphen_values = true)]
    sensitivity: Option<String>,
    /// Take zero-g and sensitivity from this part (name or spec file) at --supply.
    #[arg(long, allow_hyphen_values = true)]
    part: Option<String>,
}

/// A decode error prefixed with the option it is about.
fn named(e: DecodeError) -> anyhow::Error {
    let flag = match e {
        DecodeError::Bits(_) => "--adc-bits",
        DecodeError::Reference(_) => "--vref",
        DecodeError::Count { .. } | DecodeError::Fraction { .. } => "--counts",
        DecodeError::Supply { .. } => "--supply",
        _ => "decode",
    };
    anyhow!("{flag}: {e}")
}

pub fn run(a: Args) -> Result<()> {
    let counts: Vec<f64> = a
        .counts
        .split(',')
        .map(|c| {
            c.trim()
                .parse::<f64>()
                .map_err(|_| anyhow!("--counts: `{c}` is not a number; give e.g. 328,327,406"))
        })
        .collect::<Result<_>>()?;
    let adc = Adc {
        bits: a.adc_bits,
        vref_v: quantity(&a.vref, Dimension::Voltage, "V", "--vref")?,
    };
    let supply = quantity(&a.supply, Dimension::Voltage, "V", "--supply")?;
    let axes = ['X', 'Y', 'Z'];
    // Everything is computed before anything is printed, so a failed decode prints nothing.
    let mut lines = Vec::new();
    match (&a.sensitivity, &a.part) {
        (Some(s), None) => {
            let s_v_per_g = quantity(s, Dimension::Sensitivity, "V/g", "--sensitivity")?
                * STANDARD_GRAVITY_MPS2;
            // A bare number is V/g (the paper's 0.30); datasheets print mV/g (300), a
            // thousandfold apart: a sensitivity no analog part has is refused.
            if s_v_per_g > MAX_SENSITIVITY_V_PER_G {
                bail!(
                    "--sensitivity {s}: {} V/g is beyond any analog accelerometer's (valid: up to {MAX_SENSITIVITY_V_PER_G} V/g; a bare number is V/g: did you mean {s}mV/g?)",
                    trim(s_v_per_g)
                );
            }
            lines.push(format!(
                "equation (4): A = (ADC·{}/{} − {}/2) / {} V/g",
                trim(adc.vref_v),
                trim(adc.max_count()),
                trim(supply),
                trim(s_v_per_g)
            ));
            if counts.len() > 3 {
                bail!(
                    "--counts has {} readings: give at most one per axis (3)",
                    counts.len()
                );
            }
            for (i, c) in counts.iter().enumerate() {
                let g = eq4_g(&adc, *c, supply, s_v_per_g).map_err(named)?;
                lines.push(format!(
                    "  {}: {c:>6} → {:.4} V → {g:.3} g",
                    axes[i],
                    adc.volts(*c).map_err(named)?
                ));
            }
        }
        (None, Some(p)) => {
            let spec = load_spec(p)?;
            let params = derive(&spec, Convention::Datasheet);
            let analog = params
                .analog
                .as_ref()
                .ok_or_else(|| anyhow!("{} has no analog output to decode", spec.name))?;
            let present: Vec<usize> = spec.axes.iter().map(|x| x as usize).collect();
            if counts.len() != present.len() {
                bail!(
                    "--counts has {} readings but {} has {} axes ({})",
                    counts.len(),
                    spec.name,
                    present.len(),
                    spec.axes.letters()
                );
            }
            lines.push(format!(
                "{} ratiometric model at Vs = {} V: A = (ADC·V_ref/(2ⁿ − 1) − V0(Vs)) / S(Vs)",
                spec.name,
                trim(supply)
            ));
            for (c, &i) in counts.iter().zip(&present) {
                let (acc, v0, s) = decode_with_part(&adc, *c, supply, analog, i).map_err(named)?;
                // Past the part's full scale no still or moving part reads: the counts, the
                // ADC or the supply do not match it.
                let range = params.range_mps2[i];
                let beyond = if acc.abs() > range {
                    format!(
                        "  (beyond the part's ±{} g: check --adc-bits, --vref and --supply)",
                        trim(in_g(range))
                    )
                } else {
                    String::new()
                };
                lines.push(format!(
                    "  {}: {c:>6} → {:.4} V;  V0 = {v0:.4} V, S = {:.1} mV/g → {:.3} g{beyond}",
                    axes[i],
                    adc.volts(*c).map_err(named)?,
                    s * STANDARD_GRAVITY_MPS2 * 1e3,
                    in_g(acc)
                ));
            }
        }
        _ => {
            for c in &counts {
                adc.volts(*c).map_err(named)?;
            }
            bail!("give --sensitivity (equation (4), e.g. --sensitivity 300mV/g) or --part (the part's ratiometric model)")
        }
    }
    for l in lines {
        outln!("{l}");
    }
    Ok(())
}
