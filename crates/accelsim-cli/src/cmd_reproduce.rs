//! `accelsim reproduce`: the source paper's experiment, end to end.

use std::path::PathBuf;

use accelsim::model::params::{trim, Params};
use accelsim::paper::{reproduce, ReproduceConfig, Reproduction};
use accelsim::spec::catalog;
use accelsim::spec::units::{Dimension, STANDARD_GRAVITY_MPS2};
use anyhow::{Context, Result};

use crate::args::{load_spec, quantity};

/// Reproduce the source paper (Gurynenko, ADXL335 at Kyiv) from the ADXL335 spec file.
///
/// Prints the coefficient derivation under both conventions, gravity at Kyiv, each axis's
/// simulated mean and standard deviation, the raw Arduino readings decoded with
/// equation (4), and Tables 1 and 2 with the paper's model, ours and the experiment.
/// Writes one plot per axis (PNG and SVG), like the paper's Fig. 4.
#[derive(clap::Args)]
pub struct Args {
    /// Folder for the plots.
    #[arg(long, default_value = "reproduce-out", allow_hyphen_values = true)]
    out: PathBuf,
    /// Part to use (the paper's is the ADXL335).
    #[arg(long, default_value = "ADXL335", allow_hyphen_values = true)]
    part: String,
    /// Sample rate of the simulated traces (the paper does not state its own).
    #[arg(long, default_value = "100Hz", allow_hyphen_values = true)]
    rate: String,
    /// Duration of the simulated traces.
    #[arg(long, default_value = "10s", allow_hyphen_values = true)]
    duration: String,
    /// Seed of the noise streams.
    #[arg(long, default_value_t = 1, allow_hyphen_values = true)]
    seed: u64,
    /// Skip the plots.
    #[arg(long)]
    no_plots: bool,
    /// Print the results as JSON (the library's `Reproduction`, traces left out) instead
    /// of text.
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> Result<()> {
    // [outputs] The plot folder checked before any work: a folder, or a name in one.
    if !a.no_plots {
        if a.out.exists() && !a.out.is_dir() {
            anyhow::bail!("--out {}: not a folder", a.out.display());
        }
        let parent = a.out.parent().filter(|p| !p.as_os_str().is_empty());
        if !a.out.exists() && parent.is_some_and(|p| !p.is_dir()) {
            anyhow::bail!(
                "--out {}: the folder {} does not exist (create it first)",
                a.out.display(),
                parent.map_or(String::new(), |p| p.display().to_string())
            );
        }
    }
    let spec = if a.part.eq_ignore_ascii_case("adxl335") {
        catalog::get("ADXL335").expect("built in")?
    } else {
        load_spec(&a.part)?
    };
    let rate_hz = quantity(&a.rate, Dimension::Frequency, "Hz", "--rate")?;
    let duration_s = quantity(&a.duration, Dimension::Time, "s", "--duration")?;
    crate::args::check_samples(duration_s, rate_hz, Some(&a.duration))?;
    let cfg = ReproduceConfig {
        rate_hz,
        duration_s,
        seed: a.seed,
        ..ReproduceConfig::default()
    };
    let r = reproduce(&spec, cfg)?;
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print_report(&r, &spec);
    }
    if !a.no_plots {
        std::fs::create_dir_all(&a.out)
            .with_context(|| format!("cannot create {}", a.out.display()))?;
        // [outputs] All six plots staged, then put in place together.
        let mut outs = crate::outputs::Outputs::new();
        for axis in 0..3 {
            for ext in ["png", "svg"] {
                let path = a.out.join(format!("fig4-{}.{ext}", ['x', 'y', 'z'][axis]));
                let bytes = crate::plot::reproduce::plot_axis(&r, axis, &path)?;
                outs.put(&path, &bytes, String::new())?;
            }
        }
        outs.commit()?;
        let note = format!(
            "plots (like the paper's Fig. 4): {}/fig4-{{x,y,z}}.{{png,svg}}",
            a.out.display()
        );
        if a.json {
            eprintln!("{note}");
        } else {
            outln!("\n{note}");
        }
    }
    Ok(())
}

/// `x` with `decimals` digits, without the sign of a value that rounds to zero.
fn fixed(x: f64, decimals: usize) -> String {
    let s = format!("{x:.decimals$}");
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

fn g(x_mps2: f64) -> f64 {
    x_mps2 / STANDARD_GRAVITY_MPS2
}

fn print_steps(p: &Params) {
    for s in &p.steps {
        let unit = match s.unit.as_str() {
            "ug/rtHz" => "µg/√Hz",
            "" => "",
            u => u,
        };
        outln!(
            "   {:<9} = {:>10} {:<7} {}",
            s.symbol,
            trim(s.value),
            unit,
            s.formula
        );
    }
}

fn print_report(r: &Reproduction, spec: &accelsim::spec::Spec) {
    let datasheet = &spec.datasheet;
    let name = &spec.name;
    let paper_part = name.eq_ignore_ascii_case("ADXL335");
    outln!("accelsim reproduce — S. Gurynenko, mathematical and simulation model of an accelerometer (ADXL335)");
    outln!("spec: {datasheet}\n");
    outln!("1. Coefficients, paper convention (the paper's own rules):");
    print_steps(&r.paper_params);
    outln!("\n   Coefficients, datasheet convention (accelsim's default, physically consistent):");
    print_steps(&r.datasheet_params);

    let site = r.config.site;
    outln!(
        "\n2. Gravity at Kyiv (φ = {}°, λ = {}°, H = {} m), paper formula g₀(1 + β₁sin²φ − β₂sin²2φ) − K_h·H:\n   g = {:.4} m/s² = {:.6} g₀ (paper: 9.8106 m/s²). Still, X and Y level, Z up → f = (0, 0, {:.4}) m/s².",
        site.lat_deg, site.lon_deg, site.height_m, r.gravity_mps2, g(r.gravity_mps2), r.specific_force_mps2[2]
    );

    outln!("\n3. Equation (3) with the paper's listed coefficients, no noise:");
    outln!(
        "   literally (all in one unit):                X = {:.4} g, Y = {:.4} g, Z = {:.4} g",
        r.literal_eq3_g[0],
        r.literal_eq3_g[1],
        r.literal_eq3_g[2]
    );
    outln!(
        "   inputs in m/s², B and k as bare numbers:     X = {:.4} g, Y = {:.4} g, Z = {:.4} g",
        r.unit_mixup_eq3_g[0],
        r.unit_mixup_eq3_g[1],
        r.unit_mixup_eq3_g[2]
    );
    outln!(
        "   the paper reports (Fig. 4, Table 1):         X = 0.22 g,   Y = 0.22 g,   Z = 1.415 g"
    );

    outln!(
        "\n4. Simulated still traces, {} Hz for {} s, seed {} (σ expected = ν·√(f_s/2)·(1 + ΔK/K)):",
        trim(r.config.rate_hz),
        trim(r.config.duration_s),
        r.config.seed
    );
    for run in &r.runs {
        outln!("   {}:", run.label);
        for i in 0..3 {
            outln!(
                "     {}: mean {:>9} g, std {:>8.3} mg (expected {:.3} mg)",
                ['X', 'Y', 'Z'][i],
                fixed(run.mean_g[i], 5),
                run.std_g[i] * 1e3,
                run.expected_sigma_g[i] * 1e3
            );
        }
    }

    outln!("\n5. Experiment: Arduino UNO (10 bit, V_ref = 5 V) raw counts 328, 327, 406, equation (4) with V_sup = 3 V.");
    if !paper_part {
        outln!("   (The counts and the sensitivities of eq. (4) are the paper's, read from an ADXL335; \"our model\" is the {name}.)");
    }
    for (t, table) in r.tables.iter().enumerate() {
        outln!(
            "\n   Table {} — Sensitivity = {:.2} V/g{}",
            t + 1,
            table.sensitivity_v_per_g,
            if t == 0 {
                " (typical)"
            } else {
                " (datasheet maximum)"
            }
        );
        outln!(
            "   {:<4} {:>11} {:>11} {:>19} {:>11} {:>8} | {:>9} {:>9} | {:>9}",
            "axis",
            "paper model",
            "our model",
            "our envelope",
            "experiment",
            "(paper)",
            "err paper",
            "(printed)",
            "exp − ours"
        );
        for row in &table.rows {
            outln!(
                "   {:<4} {:>9.3} g {:>9} g {:>7.3} … {:>6.3} g {:>9.3} g {:>8} | {:>8.1} % {:>8} % | {:>8.3} g{}",
                row.axis,
                row.paper_model_g,
                fixed(row.our_model_g, 4),
                row.our_envelope_g.0,
                row.our_envelope_g.1,
                row.experiment_g,
                trim(row.paper_experiment_g),
                row.paper_error_pct,
                trim(row.paper_printed_error_pct),
                row.our_deviation_g,
                if row.inside_envelope { "  inside envelope" } else { "  OUTSIDE envelope" }
            );
        }
    }
    outln!("\n   err paper = |experiment − paper model| / paper model; exp − ours = the error the real part showed.");
    outln!(
        "   our envelope: every datasheet error at its bound (all −, all +), datasheet convention."
    );

    // The part's own figures: its typical sensitivity at its reference supply.
    let s_mv_per_g = spec.sensitivity[0]
        .nominal()
        .map_or(f64::NAN, |s| s * STANDARD_GRAVITY_MPS2 * 1e3);
    let vref = spec
        .analog
        .as_ref()
        .map_or(f64::NAN, |a| a.reference_supply_v);
    outln!(
        "\n6. The same counts decoded with the {name}'s ratiometric model (V0 = Vs/2, S = {} mV/g · Vs/{} V):",
        trim(s_mv_per_g),
        trim(vref)
    );
    for d in &r.ratiometric {
        outln!(
            "   Vs = {:.1} V: X = {:>7.3} g, Y = {:>7.3} g, Z = {:>6.3} g, |a| = {:.3} g",
            d.supply_v,
            d.accel_g[0],
            d.accel_g[1],
            d.accel_g[2],
            d.norm_g
        );
    }
    // Said only where it holds: a still sensor reads 1 g (to 5 %) at one of the supplies.
    match r.ratiometric.iter().find(|d| (d.norm_g - 1.0).abs() <= 0.05) {
        Some(d) => outln!(
            "   (see docs/PAPER-REPRODUCTION.md: at {:.1} V supply the readings are a ~1 g vector, as a still sensor must give.)",
            d.supply_v
        ),
        None => outln!(
            "   (At neither supply are the readings a 1 g vector, as a still sensor's must be: the counts were not read from a {name}.)"
        ),
    }
}
