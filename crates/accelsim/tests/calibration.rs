//! Calibration against reality (the real MPU-6050 tumble) and in closed loop (seeded
//! ADXL335 instances tumbled by the simulator, calibrated, compared with what was injected).

use std::path::Path;

use accelsim::analysis::calibrate::{
    detect_still, leave_one_out, multi_position, norm_errors, six_position, spread, CalibError,
    Calibration, StillOptions, StillWindow, PARAMETERS, PARAMETER_NAMES,
};
use accelsim::io::recording::{read, ColumnUnit, ReadOptions};
use accelsim::model::params::{derive, Convention};
use accelsim::model::part::{Instance, Part, Tolerance};
use accelsim::signal::sim::{white_sigma, SimConfig, Simulator};
use accelsim::world::motion::{six_position as six_position_motion, tumble, tumble_poses};
use nalgebra::Vector3;

const G_KYIV: f64 = 9.8106;

fn mpu_tumble() -> (Vec<[f64; 3]>, f64) {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/mpu6050-tumble-100hz.csv");
    let rec = read(
        &path,
        &ReadOptions {
            unit: ColumnUnit::Counts { per_g: 16384.0 },
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(rec.channels.len(), 3, "ax, ay, az picked by default");
    let s = (0..rec.len())
        .map(|k| std::array::from_fn(|i| rec.channels[i].samples_mps2[k]))
        .collect();
    (s, rec.rate_hz)
}

/// The real record: 36.5 s still, then nine hand-held poses of ~3 s (the file's metadata
/// and a look at the data; see tests/fixtures/mpu6050-tumble-100hz.README.md).
#[test]
fn real_mpu6050_tumble_windows_and_spread() {
    let (s, rate) = mpu_tumble();
    let g = accelsim::spec::units::STANDARD_GRAVITY_MPS2; // the site is not given
    let det = detect_still(&s, rate, &StillOptions::default()).unwrap();
    let w = &det.windows;
    // Plausible windows: the initial still period plus one per pose (9 by inspection),
    // each at least 1 s (held ~3 s, minus the trimmed ends).
    assert!((9..=12).contains(&w.len()), "{} windows", w.len());
    assert!(
        w[0].start < 100 && w[0].count() > 3500,
        "initial 36.5 s: {:?}",
        w[0]
    );
    assert!(w
        .iter()
        .skip(1)
        .all(|x| x.count() >= 100 && x.count() < 1000));
    // Each window's noise is the part's, not motion: per-axis σ below 10 mg (MPU-6050
    // 400 µg/√Hz × √50 Hz = 2.8 mg datasheet; observed 3–8 mg with hand tremor).
    for x in w {
        assert!(x.sigma_mps2.iter().all(|&v| v * 1e3 / g < 10.0), "{x:?}");
    }
    let before = spread(&norm_errors(w, &Calibration::identity(), g));
    // Before: this board's z bias is ~−110 mg, so the norms spread by tens of mg.
    assert!(before.std_mps2 * 1e3 / g > 50.0, "{before:?}");

    let fit = multi_position(w, g).unwrap().require_observable().unwrap();
    let after = spread(&norm_errors(w, &fit.calibration, g));
    // With ~10 windows for 9 parameters the fitted residuals are nearly zero by
    // construction; the honest figure is leave-one-out: each window predicted by a fit
    // to the others. Observed: before 71.5 mg, fitted 0.011 mg, leave-one-out 0.21 mg
    // (6 of 10 windows; the rest leave a parameter unobservable when dropped). Asserted:
    // the leave-one-out spread shrinks at least 50× and is below 1 mg.
    assert!(after.std_mps2 < before.std_mps2 / 1000.0, "{after:?}");
    let loo: Vec<f64> = leave_one_out(w, g).into_iter().flatten().collect();
    assert!(loo.len() >= 4, "{loo:?}");
    let loo = spread(&loo);
    assert!(
        loo.std_mps2 < before.std_mps2 / 50.0,
        "{loo:?} vs {before:?}"
    );
    assert!(loo.max_abs_mps2 * 1e3 / g < 1.0, "{loo:?}");
    // The z bias is large and well determined (σ ≪ value).
    let b = fit.calibration.bias_mps2;
    assert!(
        b[2] * 1e3 / g < -80.0 && fit.sigma[2] < 0.05 * b[2].abs(),
        "{b} {:?}",
        fit.sigma
    );

    // Six-position closed form: only bias and scale, poses tilted up to ~11° by hand, but
    // 6 parameters from 6 of the 10 windows, so the other 4 are a genuine check.
    // Observed: std 71.5 → 0.92 mg. Asserted: ≥ 30×.
    let six = six_position(w, g, 15.0).unwrap();
    let after6 = spread(&norm_errors(w, &six.calibration, g));
    assert!(after6.std_mps2 < before.std_mps2 / 30.0, "{after6:?}");
}

/// Same bits as one full run of `scenario` for `part`.
fn simulate<S: accelsim::world::scenario::Scenario>(
    part: Part,
    scenario: S,
    duration_s: f64,
    seed: u64,
) -> Vec<[f64; 3]> {
    let cfg = SimConfig {
        rate_hz: 100.0,
        duration_s,
        seed,
        noise: true,
        ..Default::default()
    };
    let mut sim = Simulator::new(part, scenario, cfg).unwrap();
    sim.record()
}

fn adxl335(seed: u64) -> Part {
    let spec = accelsim::spec::catalog::get("ADXL335").unwrap().unwrap();
    let params = derive(&spec, Convention::Datasheet);
    let mut part = Part::new(
        &params,
        Instance::Seeded {
            seed,
            index: 0,
            tolerance: Tolerance::Normal3Sigma,
        },
    );
    // The TPM model is linear: a quadratic nonlinearity (±0.3 %FS → n·g² ≈ 0.5 mg at 1σ)
    // is an error it cannot represent, ~10× the window means' noise here. The closed loop
    // checks the model it fits; `nonlinearity_shows_as_excess_scatter` checks that the
    // fit notices the rest.
    part.coefficients.quadratic = Vector3::zeros();
    part
}

/// Closed loop over 20 seeds: a seeded ADXL335 (datasheet convention; ideal chain but white
/// noise) tumbled through 16 poses held 4 s, 2 s turns, 100 Hz; calibrated; compared with
/// the exact TPM image of the injected B, ΔK/K, N + k ([`Calibration::from_model`]).
///
/// Bound. Each window mean has error σ_i/√n_w per axis, σ_i = ν_i·√(f_s/2)·(1 + ΔK_i/K_i)
/// (ν = 150, 150, 300 µg/√Hz → σ = 1.06, 1.06, 2.12 mg before the scale error), n_w ≈ 350
/// samples after trimming; the fit's first-order covariance propagates these (the
/// library's Cov_noise, evaluated with the known σ_i rather than the measured ones). Each of the 9 × 20 = 180 errors must lie
/// within 4σ_param: P(|z| > 4) = 6.3·10⁻⁵, so the chance that any fails by chance is
/// ≤ 180 × 6.3·10⁻⁵ = 1.1 % (Bonferroni). And σ_param must be small against the injected
/// errors: σ_b < 1 % of the bias bound, σ_K < 1 % of the scale bound, σ_T < 10 % of the
/// cross-axis bound.
#[test]
fn closed_loop_recovers_injected_errors_within_noise_bounds() {
    let spec = accelsim::spec::catalog::get("ADXL335").unwrap().unwrap();
    let params = derive(&spec, Convention::Datasheet);
    let n_poses = 16;
    let mut worst_z: f64 = 0.0;
    for seed in 0..20u64 {
        let part = adxl335(seed);
        let truth = Calibration::from_model(&part.coefficients).to_vector();
        // The noise is added before the scale factor, so it leaves the part scaled by
        // 1 + ΔK/K (a 3.3 % spread per axis over seeds at Normal3Sigma).
        let sigma = std::array::from_fn::<f64, 3, _>(|i| {
            white_sigma(part.noise_density_mps2_per_rthz[i], 100.0)
                * (1.0 + part.coefficients.dk_over_k[i])
        });
        let motion = tumble(n_poses, 4.0, 2.0, seed, G_KYIV).unwrap();
        let duration = motion.duration_s();
        let s = simulate(part, motion, duration, 1000 + seed);
        let det = detect_still(&s, 100.0, &StillOptions::default()).unwrap();
        assert_eq!(
            det.windows.len(),
            n_poses,
            "seed {seed}: windows {:?}",
            det.windows
                .iter()
                .map(|w| (w.start, w.end))
                .collect::<Vec<_>>()
        );
        for w in &det.windows {
            assert!(w.count() >= 300 && w.count() <= 400, "seed {seed}: {w:?}");
        }
        // The windows' noise is the white noise injected: the sample σ of n ≈ 350 has
        // relative standard deviation 1/√(2(n−1)) ≈ 3.8 %; ±20 % is > 5 of those.
        for w in &det.windows {
            for (got, want) in w.sigma_mps2.iter().zip(&sigma) {
                assert!((got / want - 1.0).abs() < 0.2, "seed {seed}: {w:?}");
            }
        }
        let known: Vec<StillWindow> = det
            .windows
            .iter()
            .map(|w| StillWindow {
                sigma_mps2: sigma,
                ..w.clone()
            })
            .collect();
        let fit = multi_position(&known, G_KYIV)
            .unwrap()
            .require_observable()
            .unwrap();
        let got = fit.calibration.to_vector();
        for k in 0..PARAMETERS {
            let sd = fit.sigma_noise[k];
            let z = (got[k] - truth[k]) / sd;
            worst_z = worst_z.max(z.abs());
            assert!(
                z.abs() < 4.0,
                "seed {seed}: {} = {} vs injected {} (σ {sd:e}, z = {z:.2})",
                PARAMETER_NAMES[k],
                got[k],
                truth[k]
            );
        }
        for i in 0..3 {
            assert!(
                fit.sigma_noise[i] < 0.01 * params.bias_bound_mps2[i],
                "seed {seed}"
            );
            assert!(
                fit.sigma_noise[3 + i] < 0.01 * params.scale_error_bound[i],
                "seed {seed}"
            );
            assert!(
                fit.sigma_noise[6 + i] < 0.1 * params.cross_axis_bound,
                "seed {seed}"
            );
        }
        // The residuals are what white noise predicts: √(Σr²/E Σr²) with 16 − 9 = 7
        // degrees of freedom lies within √(χ²₇ quantiles 0.0001 … 0.9999 / 7) = 0.22 … 2.1.
        assert!(
            (0.2..2.2).contains(&fit.scatter_over_noise),
            "seed {seed}: {}",
            fit.scatter_over_noise
        );
    }
    eprintln!("closed loop: largest |error|/σ over 20 seeds × 9 parameters: {worst_z:.2}");
}

/// The six-position motion generator and closed form: bias and scale to the noise bound,
/// when the part has no misalignment or cross-axis coupling (the closed form assumes none).
/// σ_b = ½·√(σ²/n⁺ + σ²/n⁻), σ_K = K·√(σ²/n⁺ + σ²/n⁻)/(a⁺ − a⁻); 4σ per parameter.
#[test]
fn six_position_closed_form_recovers_bias_and_scale() {
    for seed in 0..10u64 {
        let mut part = adxl335(seed);
        part.coefficients.n = nalgebra::Matrix3::zeros();
        part.coefficients.k = nalgebra::Matrix3::zeros();
        let truth = Calibration::from_model(&part.coefficients).to_vector();
        let motion = six_position_motion(4.0, 2.0, G_KYIV).unwrap();
        let d = motion.duration_s();
        let s = simulate(part, motion, d, 77 + seed);
        let det = detect_still(&s, 100.0, &StillOptions::default()).unwrap();
        assert_eq!(det.windows.len(), 6, "seed {seed}: {:?}", det.windows);
        let six = six_position(&det.windows, G_KYIV, 15.0).unwrap();
        let got = six.calibration.to_vector();
        for k in 0..6 {
            let z = (got[k] - truth[k]) / six.sigma[k];
            assert!(
                z.abs() < 4.0,
                "seed {seed}: {} z = {z:.2}",
                PARAMETER_NAMES[k]
            );
        }
        // With only the six axis poses the 9-parameter fit cannot see T.
        let fit = multi_position(&det.windows, G_KYIV).unwrap();
        assert_eq!(fit.unobservable.len(), 3, "{:?}", fit.unobservable);
        match fit.require_observable() {
            Err(CalibError::Unobservable { combos, .. }) => {
                for t in ["T_yx", "T_zx", "T_zy"] {
                    assert!(combos.iter().any(|c| c.contains(t)), "{combos:?}");
                }
            }
            other => panic!("{other:?}"),
        }
    }
}

/// Model inadequacy is visible: with the part's quadratic nonlinearity left in (worst
/// case, n at its bound), the residual scatter exceeds the white-noise prediction.
#[test]
fn nonlinearity_shows_as_excess_scatter() {
    let spec = accelsim::spec::catalog::get("ADXL335").unwrap().unwrap();
    let params = derive(&spec, Convention::Datasheet);
    let part = Part::new(&params, Instance::Worst);
    let motion = tumble(16, 4.0, 2.0, 3, G_KYIV).unwrap();
    let d = motion.duration_s();
    let s = simulate(part, motion, d, 5);
    let det = detect_still(&s, 100.0, &StillOptions::default()).unwrap();
    let fit = multi_position(&det.windows, G_KYIV).unwrap();
    // 7 degrees of freedom: above 2.2 is beyond the χ² 0.9999 quantile.
    assert!(fit.scatter_over_noise > 2.2, "{}", fit.scatter_over_noise);
}

/// Too few poses: which parameters are undetermined is named.
#[test]
fn too_few_poses_name_the_unobservable_parameters() {
    let part = adxl335(1);
    let poses = tumble_poses(5, 1);
    let segs = accelsim::world::motion::pose_sequence(&poses, 3.0, 2.0);
    let motion = accelsim::world::motion::Motion::new(segs, G_KYIV).unwrap();
    let d = motion.duration_s();
    let s = simulate(part, motion, d, 9);
    let det = detect_still(&s, 100.0, &StillOptions::default()).unwrap();
    assert_eq!(det.windows.len(), 5);
    let fit = multi_position(&det.windows, G_KYIV).unwrap();
    assert_eq!(
        fit.unobservable.len(),
        4,
        "9 − 5 = 4 directions: {:?}",
        fit.unobservable
    );
    let e = fit.require_observable().unwrap_err().to_string();
    assert!(
        e.contains("5 still window(s)") && e.contains("cannot determine"),
        "{e}"
    );
    // And the six-position method says which pose is missing.
    let e = six_position(&det.windows, G_KYIV, 15.0)
        .unwrap_err()
        .to_string();
    assert!(e.contains("six-position"), "{e}");
}

/// The real record calibrated from rows (a `Vec<[f64; 3]>`, as the Python package passes it)
/// and from the recording's own columns (as `accelsim calibrate` passes it): the same report,
/// to the last bit of every number (Debug prints each f64 in shortest round-trip form).
#[test]
fn rows_and_columns_give_the_same_report() {
    use accelsim::analysis::calibrate::{Columns, Samples};
    use accelsim::analysis::calibrate_report::{calibrate_recording, Method, Settings, Source};
    fn report<S: Samples + ?Sized>(samples: &S, rate_hz: f64, method: Method) -> String {
        let settings = Settings {
            source: Source {
                path: "mpu6050-tumble-100hz.csv".into(),
                rate_hz,
                rate_source: "given".into(),
                columns: vec!["ax".into(), "ay".into(), "az".into()],
                unit_note: "counts / 16384 per g".into(),
            },
            gravity_mps2: accelsim::spec::units::STANDARD_GRAVITY_MPS2,
            gravity_source: "given".into(),
            still: StillOptions::default(),
            method,
            max_tilt_deg: 20.0,
        };
        format!("{:?}", calibrate_recording(samples, &settings))
    }
    let (rows, rate) = mpu_tumble();
    let x: Vec<f64> = rows.iter().map(|a| a[0]).collect();
    let y: Vec<f64> = rows.iter().map(|a| a[1]).collect();
    let z: Vec<f64> = rows.iter().map(|a| a[2]).collect();
    let columns = Columns::new(&x, &y, &z).unwrap();
    for method in [Method::Multi, Method::Six] {
        let a = report(&rows, rate, method);
        assert!(a.starts_with("Ok(") || method == Method::Six, "{a}");
        assert_eq!(a, report(&columns, rate, method), "{method:?}");
        assert_eq!(a, report(rows.as_slice(), rate, method), "{method:?}");
    }
}
