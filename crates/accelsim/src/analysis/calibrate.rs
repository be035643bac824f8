//! Accelerometer calibration from still poses under gravity: still-window detection, the
//! six-position closed form, the Tedaldi–Pretto–Menegatti multi-position fit, and its
//! mapping onto accelsim's forward model.
//!
//! ```text
//! a_true = T·K·(a_meas − b),   min over (b, K, T) of Σ_w (g² − |a_true(ā_w)|²)²
//! ```
//!
//! (Tedaldi, Pretto & Menegatti, "A robust and easy to implement method for IMU
//! calibration without external equipments", ICRA 2014; six-position form: IEEE Std 1293.)
//!
//! ## The idea
//!
//! A still sensor feels only gravity, so whatever its attitude the true specific force has
//! magnitude g (local gravity, [`crate::world::gravity`]). A record is cut into still windows
//! (poses); each window's mean is one measurement of a vector of known length. The
//! calibration is the map that brings every window mean back onto the sphere of radius g.
//!
//! ## Still windows ([`detect_still`])
//!
//! With L = round(window_s·f_s) samples, the moving variance at position k is the sum of
//! the three axes' sample variances over samples k … k+L−1:
//!
//! ```text
//! v_k = Σ_i  1/(L−1) · Σ_{j=k}^{k+L−1} (a_{i,j} − ā_{i,k})²        (m/s²)²
//! ```
//!
//! The per-axis sum, not the variance of the norm, because a slow rotation keeps |a| = g
//! while every axis changes. **Threshold rule**: the record's own quietest level,
//! v_min = min_k v_k, times `threshold_factor` (default 3): a position is still if
//! v_k ≤ 3·v_min. Rationale: for white noise v_k/E v_k has 3(L−1) degrees of freedom,
//! relative standard deviation √(2/(3(L−1))) (8 % for L = 100), so the minimum over a
//! record sits ~20 % below the true level and even 2·v_min ≈ 1.6·E v_k is > 7 standard
//! deviations above a still window's level; the factor 3 also admits poses held by hand,
//! whose tremor raised the per-axis σ of the real MPU-6050 tumble (tests/fixtures) up to
//! ~1.5× its table-top level, while any turn between poses raises v_k by 10²–10⁴. A noise-free record (v_min = 0) uses a floor of (1 µm/s²)².
//! The rule assumes the quietest stretch of the record is still (true of a calibration
//! record; a record with no still part at all gives windows that are not still).
//!
//! A window is a maximal run of still positions k_a … k_b, i.e. samples k_a … k_b+L−1
//! (every L-sample stretch inside it passed the test); overlapping runs are merged. Each
//! is then trimmed by `trim_s` at both ends (default a quarter window): the first samples
//! of a slow move differ from the pose by less than the noise, pass the variance test, and
//! would pull the mean (a 90° turn over 2 s moves 0.8 % of g per 10 ms sample). Windows
//! shorter than `min_length_s` (and than 5 samples) after trimming are dropped. Each window
//! reports start and end (end exclusive) indices, sample count n, the mean vector and each
//! axis's sample standard deviation σ_i (noise).
//!
//! A record too large to hold ([`Reread`]: read again from storage for each pass) gives the
//! same windows bit for bit through [`detect_still_reread`]: the whole record once (v_min,
//! each 4096-position block's range of v_k, the prefix sums at every 4096th sample), the
//! blocks that straddle the threshold again, then the windows twice (means, then σ about
//! them); memory O(L + n/4096 + windows).
//!
//! ## Six-position closed form ([`six_position`])
//!
//! IEEE Std 1293-2018 (linear accelerometers, multipoint tumble test) and Titterton &
//! Weston, *Strapdown Inertial Navigation Technology*, 2nd ed., §8.3: with axis i pointing
//! up (+g on i) and down (−g), the means a_i⁺ and a_i⁻ give
//!
//! ```text
//! b_i = (a_i⁺ + a_i⁻) / 2          bias, m/s² (in the measured output)
//! K_i = 2g / (a_i⁺ − a_i⁻)          scale: true per measured
//! ```
//!
//! It assumes each pose is aligned with gravity: a tilt θ reads g·cos θ, a scale error of
//! ≈ θ²/2 (5·10⁻⁴ at 1.8°). For +i the window with the largest mean on axis i is taken,
//! for −i the smallest (a bias shifts every window alike); its tilt is judged after
//! removing the provisional bias and sensitivity, and one beyond `max_tilt_deg`
//! (default 15°) is an error (a missing pose). No misalignment is estimated (it needs an
//! aligned fixture; T = I).
//!
//! ## Multi-position fit ([`multi_position`])
//!
//! Tedaldi, Pretto & Menegatti, "A robust and easy to implement method for IMU calibration
//! without external equipments", ICRA 2014 (TPM): 9 parameters θ = (b, K, T),
//!
//! ```text
//! a_true = T·K·(a_meas − b),      K = diag(K_x, K_y, K_z)        (true per measured)
//!
//!       ⎡ 1     0     0 ⎤
//! T  =  ⎢ T_yx  1     0 ⎥         T_yx, T_zx, T_zy  misalignment (rad, small angles)
//!       ⎣ T_zx  T_zy  1 ⎦
//!
//! cost(θ) = Σ_w ( g² − |T·K·(ā_w − b)|² )²        over the still windows' means ā_w
//! ```
//!
//! The lower-triangular T fixes the frame: the calibrated x axis is the sensing x axis
//! and the calibrated y axis lies in the plane of sensing x and y (TPM's frame choice; a
//! rotation of the whole triad changes no norm, so gravity cannot see it). The cost is
//! minimised by Gauss–Newton in units where g = 1 (b in g; K, T dimensionless — which
//! balances the Jacobian's columns without data-dependent scaling), with a truncated-SVD
//! step and step halving, from b = 0, K = 1, T = I.
//!
//! **Uncertainties.** With J the Jacobian of the residuals r_w = g² − |u_w|²,
//! u_w = T·K·(ā_w − b), at the solution (m windows, 9 parameters):
//!
//! ```text
//! Cov_res   = s²·(JᵀJ)⁻¹,   s² = Σ r_w² / (m − 9)                 (from the scatter)
//! Cov_noise = (JᵀJ)⁻¹·Jᵀ·Σ·J·(JᵀJ)⁻¹,
//!             Σ_ww = Var r_w = 4·Σ_i ((T·K)ᵀ u_w)_i² · σ_{w,i}² / n_w  (from the windows' noise)
//! ```
//!
//! Cov_noise assumes independent samples (white noise: the window mean has σ_i/√n_w per
//! axis); Cov_res also contains every unmodelled error (pose drift, nonlinearity,
//! temperature). Their ratio, [`MultiFit::scatter_over_noise`] = √(Σr²/E Σr²) with
//! E Σr² = Σ_w Σ_ww·(1 − h_ww) (h the hat matrix), is ≈ 1 when noise explains the
//! residuals; the reported σ is the larger of the two.
//!
//! **Observability.** J in units with g = 1 is decomposed, J_g = U·S·Vᵀ.
//! A singular value below 10⁻³ of the largest is a direction the poses do not determine
//! (it would amplify the noise ≥ 1000× more than the best direction): the step does not
//! move along it, its parameters keep their start values, and the combination is reported
//! in [`MultiFit::unobservable`] (e.g. six poses along ±x, ±y, ±z cannot see T: each
//! misalignment enters |u|² only in second order there). Fewer than 9 windows always
//! leaves 9 − m such directions.
//!
//! ## Mapping to accelsim's forward model
//!
//! accelsim's sensor (docs/MODEL.md, [`crate::model::equations`]; nonlinearity n = 0) is
//!
//! ```text
//! y = (1 + s) ∘ (f + C·f + B) = A·f + D·B,     D = diag(1 + s),  A = D·(I + C)
//! ```
//!
//! so a_true = A⁻¹·(y − D·B). Gravity alone determines the Gram matrix G = A·Aᵀ (lengths of
//! the sensing axes and the angles between them) and b, not A: A·Q for any rotation Q
//! fits as well. [`Calibration::from_model`] maps exactly: b = D·B and, with F the lower
//! Cholesky factor of G (G = F·Fᵀ), T·K = F⁻¹, i.e. K_i = (F⁻¹)_ii and
//! T_ij = (F⁻¹)_ij / K_j. Back ([`Calibration::model_equivalent`]), gauge-free:
//!
//! ```text
//! k_i   = √G_ii = (1 + s_i)·√(1 + Σ_j C_ij²)       effective sensitivity; reported ΔK/K = k_i − 1
//! δ_ij  = asin( G_ij / (k_i·k_j) ) ≈ C_ij + C_ji     non-orthogonality of sensing axes i, j (rad)
//! B_i   = b_i / k_i                                   zero-g bias in accelsim's sense (m/s²)
//! ```
//!
//! Identifiable from gravity alone: the bias (3), the effective sensitivities (3) and the
//! three non-orthogonalities C_ij + C_ji (3) — 9 numbers. Not identifiable: the three
//! antisymmetric parts (C_ij − C_ji)/2 (a rotation of the whole triad, e.g. package
//! alignment) and the split of k_i between 1 + s_i and the second-order row length
//! √(1 + Σ_j C_ij²).

use nalgebra::{DMatrix, DVector, Matrix3, SMatrix, Vector3};
use serde::{Deserialize, Serialize};

use crate::model::equations::Coefficients;

/// Number of parameters of the TPM model.
pub const PARAMETERS: usize = 9;

/// Names of the parameters, in the order of [`Calibration::to_vector`].
pub const PARAMETER_NAMES: [&str; PARAMETERS] = [
    "b_x", "b_y", "b_z", "K_x", "K_y", "K_z", "T_yx", "T_zx", "T_zy",
];

/// Default moving-variance window, s.
pub const DEFAULT_WINDOW_S: f64 = 1.0;

/// Default factor on the quietest moving variance (see the module docs).
pub const DEFAULT_THRESHOLD_FACTOR: f64 = 3.0;

/// Fewest samples in a moving-variance window (4 degrees of freedom per axis).
pub const MIN_WINDOW_SAMPLES: usize = 5;

/// Relative singular value below which a parameter direction is unobservable.
pub const UNOBSERVABLE_RATIO: f64 = 1e-3;

/// Variance floor for noise-free records, (m/s²)²: (1 µm/s²)².
const VARIANCE_FLOOR: f64 = 1e-12;

/// 9×9 matrix (parameter covariances).
pub type Matrix9 = SMatrix<f64, PARAMETERS, PARAMETERS>;

/// A refused calibration.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibError {
    /// Sample rate not a positive finite number.
    #[error("sample rate {0:e} Hz: valid 1e-6 … 1e9 Hz")]
    Rate(f64),
    /// Window too short or longer than the record.
    #[error("still-detection window {window_s} s = {samples} samples at {rate_hz} Hz: must hold at least {MIN_WINDOW_SAMPLES} samples and at most the record's {record} samples")]
    Window {
        /// Window, s.
        window_s: f64,
        /// Window, samples.
        samples: usize,
        /// Rate, Hz.
        rate_hz: f64,
        /// Samples in the record.
        record: usize,
    },
    /// Minimum still length or trim not a finite number ≥ 0.
    #[error("minimum still length or trim {0} s: must be a finite number of seconds ≥ 0")]
    MinLength(f64),
    /// Threshold factor not > 1.
    #[error("threshold factor {0}: must be a finite number > 1 (the default is {d}: still if the moving variance is at most {d} × the record's quietest)", d = DEFAULT_THRESHOLD_FACTOR)]
    ThresholdFactor(f64),
    /// A sample is NaN or infinite.
    #[error(
        "sample {index}, axis {axis}: {value} is not finite; every sample must be a finite number"
    )]
    NotFinite {
        /// Sample index, 0-based.
        index: usize,
        /// Axis letter.
        axis: char,
        /// The value.
        value: f64,
    },
    /// The recording does not have three acceleration columns.
    #[error("{path}: calibration needs exactly 3 acceleration columns (x, y, z); selected: {}", columns.join(", "))]
    Columns {
        /// File.
        path: String,
        /// Selected columns.
        columns: Vec<String>,
    },
    /// Gravity not a positive finite number.
    #[error("gravity {0} m/s²: must be a positive finite number (about 9.78 … 9.83 on the Earth's surface)")]
    Gravity(f64),
    /// No still window (or too few).
    #[error("{found} still window(s) found; the {method} method needs at least {needed}")]
    TooFewWindows {
        /// Windows found.
        found: usize,
        /// Needed.
        needed: usize,
        /// Method name.
        method: &'static str,
    },
    /// A six-position pose is missing.
    #[error("six-position method: no still window with {direction} up within {max_tilt_deg}° (closest: {closest_deg:.1}°); the method needs each axis up and down; record the missing pose or use the multi-position method")]
    MissingPose {
        /// `+x`, `−y`, ….
        direction: &'static str,
        /// Closest angle found, degrees.
        closest_deg: f64,
        /// Tolerance, degrees.
        max_tilt_deg: f64,
    },
    /// The poses leave some parameters undetermined.
    #[error("{windows} still window(s): with these poses the 9-parameter fit cannot determine {}; record more poses, well spread over the sphere (at least 9, tilted between the axes), or use the six-position method for bias and scale", combos.join("; "))]
    Unobservable {
        /// Windows used.
        windows: usize,
        /// Unobservable combinations, e.g. `T_yx`, `0.71·b_x − 0.70·K_x`.
        combos: Vec<String>,
    },
    /// The fit did not converge.
    #[error("the multi-position fit did not converge in {iterations} iterations (cost {cost:e} m⁴/s⁸): the windows may not be still poses of one sensor")]
    NotConverged {
        /// Iterations.
        iterations: usize,
        /// Final cost.
        cost: f64,
    },
    /// A parameters file could not be parsed or is invalid.
    #[error("{path}: {location}{message}")]
    ParamsFile {
        /// File.
        path: String,
        /// `line L, ` or empty.
        location: String,
        /// What is wrong.
        message: String,
    },
}

// ---------------------------------------------------------------------------------------
// still windows

/// A 3-axis record in m/s², read sample by sample in time order: rows (`[[f64; 3]]`, one
/// `[x, y, z]` per sample, as simulated) or three columns ([`Columns`], as a recording is
/// read). Every statistic of the calibration visits the samples in the same order with
/// the same operations whatever the layout, so both give the same bits.
pub trait Samples {
    /// Samples in the record.
    fn len(&self) -> usize;
    /// No samples.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Samples `start..end` in time order, each as `[x, y, z]` (m/s²).
    fn rows(&self, start: usize, end: usize) -> impl Iterator<Item = [f64; 3]> + '_;
}

impl Samples for [[f64; 3]] {
    fn len(&self) -> usize {
        <[[f64; 3]]>::len(self)
    }
    fn rows(&self, start: usize, end: usize) -> impl Iterator<Item = [f64; 3]> + '_ {
        self[start..end].iter().copied()
    }
}

/// So that `&vec` of rows is a record, as `&vec[..]` is.
impl Samples for Vec<[f64; 3]> {
    fn len(&self) -> usize {
        self.as_slice().len()
    }
    fn rows(&self, start: usize, end: usize) -> impl Iterator<Item = [f64; 3]> + '_ {
        self[start..end].iter().copied()
    }
}

/// A 3-axis record as three columns of equal length, m/s² (the layout
/// [`crate::io::recording`] reads a file into): no copy into rows is needed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Columns<'a>([&'a [f64]; 3]);

impl<'a> Columns<'a> {
    /// The x, y and z columns; `None` unless they have the same length.
    pub fn new(x: &'a [f64], y: &'a [f64], z: &'a [f64]) -> Option<Columns<'a>> {
        (x.len() == y.len() && y.len() == z.len()).then_some(Columns([x, y, z]))
    }
}

impl Samples for Columns<'_> {
    fn len(&self) -> usize {
        self.0[0].len()
    }
    fn rows(&self, start: usize, end: usize) -> impl Iterator<Item = [f64; 3]> + '_ {
        let [x, y, z] = self.0;
        x[start..end]
            .iter()
            .zip(&y[start..end])
            .zip(&z[start..end])
            .map(|((x, y), z)| [*x, *y, *z])
    }
}

/// Settings of [`detect_still`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StillOptions {
    /// Moving-variance window, s.
    pub window_s: f64,
    /// Still if the moving variance ≤ this factor × the record's quietest.
    pub threshold_factor: f64,
    /// Drop still windows shorter than this after trimming, s (0: keep every window).
    pub min_length_s: f64,
    /// Samples trimmed from each end of a window, s (None: a quarter of `window_s`).
    pub trim_s: Option<f64>,
}

impl Default for StillOptions {
    fn default() -> Self {
        StillOptions {
            window_s: DEFAULT_WINDOW_S,
            threshold_factor: DEFAULT_THRESHOLD_FACTOR,
            min_length_s: 0.0,
            trim_s: None,
        }
    }
}

/// One still window (pose).
#[derive(Debug, Clone, PartialEq)]
pub struct StillWindow {
    /// First sample, 0-based.
    pub start: usize,
    /// One past the last sample.
    pub end: usize,
    /// Mean specific force per axis, m/s².
    pub mean_mps2: [f64; 3],
    /// Sample standard deviation per axis, m/s² (the noise σ_i).
    pub sigma_mps2: [f64; 3],
}

impl StillWindow {
    /// Samples in the window.
    pub fn count(&self) -> usize {
        self.end - self.start
    }
    /// The mean as a vector, m/s².
    pub fn mean(&self) -> Vector3<f64> {
        Vector3::from(self.mean_mps2)
    }
    /// Statistics of `samples[start..end]`: per axis the mean, then the sample standard
    /// deviation about it (two passes over the window, the three axes together in each;
    /// every axis's sum in time order, as `Iterator::sum` adds).
    pub fn from_samples<S: Samples + ?Sized>(samples: &S, start: usize, end: usize) -> StillWindow {
        // The neutral element `Iterator::sum` starts from (−0.0), so the sums are its bits.
        let zero: f64 = std::iter::empty::<f64>().sum();
        let mut total = [zero; 3];
        for a in samples.rows(start, end) {
            for i in 0..3 {
                total[i] += a[i];
            }
        }
        let mean = window_mean(total, start, end);
        let mut ss = [zero; 3];
        for a in samples.rows(start, end) {
            for i in 0..3 {
                ss[i] += (a[i] - mean[i]).powi(2);
            }
        }
        StillWindow {
            start,
            end,
            mean_mps2: mean,
            sigma_mps2: window_sigma(ss, start, end),
        }
    }
}

/// The mean of samples `start..end` from their sums per axis, m/s².
fn window_mean(total: [f64; 3], start: usize, end: usize) -> [f64; 3] {
    let n = (end - start) as f64;
    total.map(|t| t / n)
}

/// The sample standard deviation of samples `start..end` from their sums of squared
/// deviations per axis, m/s² (0 for one sample).
fn window_sigma(ss: [f64; 3], start: usize, end: usize) -> [f64; 3] {
    let n = (end - start) as f64;
    ss.map(|ss| {
        if end - start > 1 {
            (ss / (n - 1.0)).sqrt()
        } else {
            0.0
        }
    })
}

/// What [`detect_still`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// The still windows, in time order.
    pub windows: Vec<StillWindow>,
    /// Moving-variance window, samples.
    pub window_samples: usize,
    /// Quietest moving variance v_min (sum over axes), (m/s²)².
    pub quietest_variance: f64,
    /// Threshold used, (m/s²)².
    pub threshold_variance: f64,
}

impl Detection {
    /// The quietest level as an equivalent per-axis σ, √(v_min/3), m/s².
    pub fn quietest_sigma_mps2(&self) -> f64 {
        (self.quietest_variance / 3.0).sqrt()
    }
    /// The threshold as an equivalent per-axis σ, √(threshold/3), m/s².
    pub fn threshold_sigma_mps2(&self) -> f64 {
        (self.threshold_variance / 3.0).sqrt()
    }
}

/// Checks every sample is finite.
pub fn check_finite<S: Samples + ?Sized>(samples: &S) -> Result<(), CalibError> {
    for (index, a) in samples.rows(0, samples.len()).enumerate() {
        finite_row(index, &a)?;
    }
    Ok(())
}

#[inline]
fn finite_row(index: usize, a: &[f64; 3]) -> Result<(), CalibError> {
    for (i, &value) in a.iter().enumerate() {
        if !value.is_finite() {
            return Err(CalibError::NotFinite {
                index,
                axis: ['x', 'y', 'z'][i],
                value,
            });
        }
    }
    Ok(())
}

/// Positions per block of the first pass's summary of v_k (see [`detect_still`]).
const BLOCK: usize = 4096;

/// The window length L in samples, after the checks of [`detect_still`] (in its order).
fn still_window(n: usize, rate_hz: f64, opts: &StillOptions) -> Result<usize, CalibError> {
    let (lo, hi) = crate::io::recording::RATE_RANGE_HZ;
    if !(lo..=hi).contains(&rate_hz) {
        return Err(CalibError::Rate(rate_hz));
    }
    if !(opts.threshold_factor.is_finite() && opts.threshold_factor > 1.0) {
        return Err(CalibError::ThresholdFactor(opts.threshold_factor));
    }
    if !(opts.min_length_s.is_finite() && opts.min_length_s >= 0.0) {
        return Err(CalibError::MinLength(opts.min_length_s));
    }
    let lf = (opts.window_s * rate_hz).round();
    let l = if (0.0..1e15).contains(&lf) {
        lf as usize
    } else {
        usize::MAX
    };
    if !(opts.window_s.is_finite() && l >= MIN_WINDOW_SAMPLES && l <= n) {
        return Err(CalibError::Window {
            window_s: opts.window_s,
            samples: if l == usize::MAX { 0 } else { l },
            rate_hz,
            record: n,
        });
    }
    Ok(l)
}

/// The still spans trimmed by `trim_s` at both ends, those at least `min_length_s` long
/// (and [`MIN_WINDOW_SAMPLES`]) kept: the sample ranges of the windows.
fn trimmed(
    spans: Vec<(usize, usize)>,
    rate_hz: f64,
    opts: &StillOptions,
) -> Result<Vec<(usize, usize)>, CalibError> {
    let trim_s = opts.trim_s.unwrap_or(0.25 * opts.window_s);
    if !(trim_s.is_finite() && trim_s >= 0.0) {
        return Err(CalibError::MinLength(trim_s));
    }
    let trim = (trim_s * rate_hz).round() as usize;
    let min_len = ((opts.min_length_s * rate_hz).round() as usize).max(MIN_WINDOW_SAMPLES);
    Ok(spans
        .into_iter()
        .filter_map(|(s, e)| {
            let (s, e) = (s + trim, e.saturating_sub(trim));
            (e > s && e - s >= min_len).then_some((s, e))
        })
        .collect())
}

/// Finds the still windows of a 3-axis record (rule in the module docs).
///
/// The moving variance is streamed twice over the record, holding only the last L + 1
/// prefix sums: the first pass finds v_min (and each block of 4096 positions' least
/// and largest v_k), the second marks the still positions, computing v_k again (the same
/// operations on the same sums: the same bits) only in blocks that straddle the
/// threshold. Memory: O(L + n/4096), not the n-long prefix sums and v_k.
pub fn detect_still<S: Samples + ?Sized>(
    samples: &S,
    rate_hz: f64,
    opts: &StillOptions,
) -> Result<Detection, CalibError> {
    let n = samples.len();
    let l = still_window(n, rate_hz, opts)?;
    // Pass 1: every sample finite, v_min, and each block's range of v_k.
    let mut first = FirstPass::new(n, l);
    if let Some(c) = samples.rows(0, n).next() {
        let mut stream = SumsStream::new(l, c, 0, ([0.0; 3], [0.0; 3]));
        stream.push(samples.rows(0, n), true, None, |_| true, |s| first.visit(s))?;
        stream.finish(|s| first.visit(s));
    }
    let threshold = opts.threshold_factor * first.quietest.max(VARIANCE_FLOOR);
    let spans = still_spans(samples, l, threshold, &first.blocks)?;
    let windows = trimmed(spans, rate_hz, opts)?
        .into_iter()
        .map(|(s, e)| StillWindow::from_samples(samples, s, e))
        .collect();
    Ok(Detection {
        windows,
        window_samples: l,
        quietest_variance: first.quietest,
        threshold_variance: threshold,
    })
}

/// Pass 1 of the detection: v_min and each block's least and largest v_k.
struct FirstPass {
    lf: f64,
    quietest: f64,
    blocks: Vec<(f64, f64)>,
    var: Vec<f64>,
}

impl FirstPass {
    fn new(n: usize, l: usize) -> FirstPass {
        FirstPass {
            lf: l as f64,
            quietest: f64::INFINITY,
            blocks: Vec::with_capacity((n - l) / BLOCK + 1),
            var: vec![0.0; BLOCK],
        }
    }

    fn visit(&mut self, sums: &SumsBlock) {
        let var = &mut self.var[..sums.len];
        sums.variances(self.lf, var);
        self.quietest = var.iter().copied().fold(self.quietest, f64::min);
        self.blocks
            .push(var.iter().fold((f64::INFINITY, 0.0f64), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            }));
    }
}

/// The window sums of up to [`BLOCK`] consecutive positions `first …`, axis by axis (so
/// that v_k of a block is computed in one loop the compiler vectorises).
struct SumsBlock {
    first: usize,
    len: usize,
    /// a_i = Σ (a − c)_i over the window of each position.
    a: [Vec<f64>; 3],
    /// b_i = Σ (a − c)²_i.
    b: [Vec<f64>; 3],
}

impl SumsBlock {
    /// v_k of each position of the block into `out` (`len` values), (m/s²)²:
    /// Σ_i max(0, (b_i − a_i²/L)/(L − 1)), the axes added in order x, y, z to the
    /// neutral element of `Iterator::sum`, as the module docs' formula was first computed.
    fn variances(&self, lf: f64, out: &mut [f64]) {
        let zero: f64 = std::iter::empty::<f64>().sum();
        let [ax, ay, az] = &self.a;
        let [bx, by, bz] = &self.b;
        let n = out.len();
        let t = |a: f64, b: f64| ((b - a * a / lf) / (lf - 1.0)).max(0.0);
        for (j, v) in out.iter_mut().enumerate().take(n) {
            *v = zero + t(ax[j], bx[j]) + t(ay[j], by[j]) + t(az[j], bz[j]);
        }
    }
}

/// Prefix sums (S1, S2) after some number of samples.
type Prefix = ([f64; 3], [f64; 3]);

/// The window sums of every position p = `from` … in order, a [`SumsBlock`] of [`BLOCK`]
/// positions at a time (blocks start at multiples of [`BLOCK`]), as the samples from
/// sample `from` on are pushed: with S1, S2 the prefix sums of (a − c) and (a − c)² (c
/// the record's first sample, for precision), a = S1\[p+L\] − S1\[p\], b = S2\[p+L\] − S2\[p\].
/// Only the prefix sums of the current block and the L after it are kept (per axis, so
/// that a and b of a block are one loop of subtractions). Started at `from` = 0 with zero
/// sums, or again at a multiple of [`BLOCK`] with the prefix sums there (the same
/// additions from there on: the same bits).
struct SumsStream {
    l: usize,
    c: [f64; 3],
    /// S1 and S2 per axis, prefixes `base ..` (`m` of them), room for BLOCK + L.
    p1: [Vec<f64>; 3],
    p2: [Vec<f64>; 3],
    m: usize,
    /// Index of the next sample.
    k: usize,
    sums: SumsBlock,
}

impl SumsStream {
    fn new(l: usize, c: [f64; 3], from: usize, at: Prefix) -> SumsStream {
        let room = BLOCK + l;
        let mut p1: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; room]);
        let mut p2: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; room]);
        for i in 0..3 {
            p1[i][0] = at.0[i];
            p2[i][0] = at.1[i];
        }
        SumsStream {
            l,
            c,
            p1,
            p2,
            m: 1,
            k: from,
            sums: SumsBlock {
                first: from,
                len: 0,
                a: std::array::from_fn(|_| vec![0.0; BLOCK]),
                b: std::array::from_fn(|_| vec![0.0; BLOCK]),
            },
        }
    }

    /// Pushes the next samples. `check`: refuse a non-finite sample (the first in time,
    /// then axis, order). `checkpoints`: gets the prefix sums after every multiple of
    /// [`BLOCK`] samples past the first block. `wanted(block)`: whether the sums of that
    /// block are used (if not, `visit` sees only its `first` and `len`).
    #[inline]
    fn push(
        &mut self,
        rows: impl Iterator<Item = [f64; 3]>,
        check: bool,
        mut checkpoints: Option<&mut Vec<Prefix>>,
        wanted: impl Fn(usize) -> bool,
        mut visit: impl FnMut(&SumsBlock),
    ) -> Result<(), CalibError> {
        let (l, c) = (self.l, self.c);
        let room = BLOCK + l;
        let mut m = self.m;
        let mut s1 = [self.p1[0][m - 1], self.p1[1][m - 1], self.p1[2][m - 1]];
        let mut s2 = [self.p2[0][m - 1], self.p2[1][m - 1], self.p2[2][m - 1]];
        let mut rows = rows;
        loop {
            // Up to the block's end, with the prefixes' slices and the counts held in
            // locals: kept in `self`, every store made the loop load them again (and add
            // one to the count in memory), a chain that cost more than the sums.
            let m0 = m;
            {
                let [x1, y1, z1] = &mut self.p1;
                let [x2, y2, z2] = &mut self.p2;
                let out = [
                    &mut x1[..room],
                    &mut y1[..room],
                    &mut z1[..room],
                    &mut x2[..room],
                    &mut y2[..room],
                    &mut z2[..room],
                ];
                for a in rows.by_ref().take(room - m0) {
                    if check {
                        if let Err(e) = finite_row(self.k + (m - m0), &a) {
                            self.k += m - m0;
                            self.m = m;
                            return Err(e);
                        }
                    }
                    for i in 0..3 {
                        let d = a[i] - c[i];
                        s1[i] += d;
                        s2[i] += d * d;
                        out[i][m] = s1[i];
                        out[3 + i][m] = s2[i];
                    }
                    m += 1;
                }
            }
            self.k += m - m0;
            if m == room {
                // Every position of the block has its two prefixes.
                self.block(BLOCK, &wanted, &mut visit);
                if let Some(cp) = checkpoints.as_deref_mut() {
                    cp.push((
                        std::array::from_fn(|i| self.p1[i][BLOCK]),
                        std::array::from_fn(|i| self.p2[i][BLOCK]),
                    ));
                }
                for i in 0..3 {
                    self.p1[i].copy_within(BLOCK..room, 0);
                    self.p2[i].copy_within(BLOCK..room, 0);
                }
                m = l;
                self.sums.first += BLOCK;
            } else {
                break; // the rows ran out before the block's end
            }
        }
        self.m = m;
        Ok(())
    }

    /// a and b of the first `len` positions of the prefixes held, then `visit`.
    fn block(
        &mut self,
        len: usize,
        wanted: impl Fn(usize) -> bool,
        mut visit: impl FnMut(&SumsBlock),
    ) {
        let l = self.l;
        self.sums.len = len;
        if wanted(self.sums.first / BLOCK) {
            for i in 0..3 {
                let (p1, p2) = (&self.p1[i], &self.p2[i]);
                let (a, b) = (&mut self.sums.a[i][..len], &mut self.sums.b[i][..len]);
                for (j, (a, b)) in a.iter_mut().zip(b.iter_mut()).enumerate() {
                    *a = p1[j + l] - p1[j];
                    *b = p2[j + l] - p2[j];
                }
            }
        }
        visit(&self.sums);
    }

    /// Visits the last, partial block.
    fn finish(&mut self, visit: impl FnMut(&SumsBlock)) {
        if self.m > self.l {
            self.block(self.m - self.l, |_| true, visit);
            self.sums.first += self.m - self.l;
            self.m = self.l;
        }
    }
}

/// Whether a block with this range of v_k is decided (needs no v_k computed again in pass
/// 2): still throughout or nowhere.
fn decided(threshold: f64, (lo, hi): (f64, f64)) -> bool {
    hi <= threshold || lo > threshold
}

/// Pass 2 of the detection: the maximal runs of still positions (v_k ≤ `threshold`) as
/// sample spans, merged when they overlap, built block by block in order. A block whose
/// least v_k is above the threshold has no still position, one whose largest is at most
/// it is still throughout: v_k is computed again only in the other blocks.
struct Spans {
    l: usize,
    threshold: f64,
    spans: Vec<(usize, usize)>,
    /// The current run of still positions: first and last.
    run: Option<(usize, usize)>,
    var: Vec<f64>,
}

impl Spans {
    fn new(l: usize, threshold: f64) -> Spans {
        Spans {
            l,
            threshold,
            spans: Vec::new(),
            run: None,
            var: vec![0.0; BLOCK],
        }
    }

    fn close(&mut self) {
        if let Some((first, last)) = self.run.take() {
            let (s, e) = (first, last + self.l);
            // Merge only overlapping spans: touching ones (a step between two poses, with
            // the last still window ending and the next starting at the step) stay apart.
            match self.spans.last_mut() {
                Some(prev) if s < prev.1 => prev.1 = e,
                _ => self.spans.push((s, e)),
            }
        }
    }

    /// The block of positions `first .. first + len` with v_k range `range`; `sums`, its
    /// window sums, is used only if the block is not decided.
    fn block(&mut self, first: usize, len: usize, (lo, hi): (f64, f64), sums: Option<&SumsBlock>) {
        let threshold = self.threshold;
        if hi <= threshold {
            self.run = Some((self.run.map_or(first, |r| r.0), first + len - 1));
        } else if lo > threshold {
            self.close();
        } else {
            let mut var = std::mem::take(&mut self.var);
            sums.expect("the sums of a block not decided")
                .variances(self.l as f64, &mut var[..len]);
            for (j, &v) in var[..len].iter().enumerate() {
                if v <= threshold {
                    self.run = Some((self.run.map_or(first + j, |r| r.0), first + j));
                } else {
                    self.close();
                }
            }
            self.var = var;
        }
    }

    fn finish(mut self) -> Vec<(usize, usize)> {
        self.close();
        self.spans
    }
}

/// Pass 2 of [`detect_still`] (see [`Spans`]): the record streamed again, v_k's sums kept
/// only for the blocks not decided.
fn still_spans<S: Samples + ?Sized>(
    samples: &S,
    l: usize,
    threshold: f64,
    blocks: &[(f64, f64)],
) -> Result<Vec<(usize, usize)>, CalibError> {
    let n = samples.len();
    let Some(c) = samples.rows(0, n).next() else {
        return Ok(Vec::new());
    };
    let wanted = |block: usize| blocks.get(block).is_some_and(|&b| !decided(threshold, b));
    let mut stream = SumsStream::new(l, c, 0, ([0.0; 3], [0.0; 3]));
    let mut builder = Spans::new(l, threshold);
    let mut visit = |sums: &SumsBlock| {
        builder.block(sums.first, sums.len, blocks[sums.first / BLOCK], Some(sums));
    };
    stream.push(samples.rows(0, n), false, None, wanted, &mut visit)?;
    stream.finish(&mut visit);
    Ok(builder.finish())
}

// ---------------------------------------------------------------------------------------
// a record read again for each pass

/// A 3-axis record read again from storage for each pass of [`detect_still_reread`] (and
/// [`crate::analysis::calibrate_report::calibrate_reread`]) instead of held in memory: a
/// recording too large to keep, e.g. 10⁸ samples, 2.4 GB as three `f64` columns.
///
/// The passes read the record in order: all of it (v_min, each block's range of v_k), the
/// blocks of positions that straddle the threshold (each run of them once, with the
/// L − 1 samples after it), then the still windows twice (their means, then the sums of
/// squares about them). Memory: O(L + n/4096 + windows) besides the source's chunks.
pub trait Reread {
    /// Why a read failed (e.g. a bad value, or the file changed since the last pass).
    type Error;
    /// Samples in the record.
    fn len(&self) -> usize;
    /// No samples.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Reads samples `start..end` (m/s², `start < end ≤ len`) in time order, handing
    /// them to `visit` in consecutive chunks of any lengths ≥ 1, each as three columns
    /// x, y, z; every sample exactly once. The first read [`detect_still_reread`] makes is
    /// the whole record (`0..len`): a source that checks its values as it reads them (as a
    /// file reader does) may check them then, and a bad one fails that read, before any
    /// error of the detection (as when the record is read into memory first).
    fn read(
        &mut self,
        start: usize,
        end: usize,
        visit: &mut dyn FnMut(Columns<'_>),
    ) -> Result<(), Self::Error>;
}

/// Why a calibration of a [`Reread`] record failed: reading it (`E`, the source's error,
/// which comes first), or the detection or calibration (`C`).
#[derive(Debug, Clone, PartialEq)]
pub enum RereadError<E, C = CalibError> {
    /// Reading the record failed.
    Read(E),
    /// The detection or calibration failed.
    Calib(C),
}

impl<E: std::fmt::Display, C: std::fmt::Display> std::fmt::Display for RereadError<E, C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RereadError::Read(e) => e.fmt(f),
            RereadError::Calib(e) => e.fmt(f),
        }
    }
}

impl<E: std::error::Error, C: std::error::Error> std::error::Error for RereadError<E, C> {}

/// Reads `start..end` of `src`, checking that it delivers exactly those samples.
fn read_all<R: Reread + ?Sized>(
    src: &mut R,
    start: usize,
    end: usize,
    visit: &mut dyn FnMut(Columns<'_>),
) -> Result<(), R::Error> {
    let mut got = 0;
    src.read(start, end, &mut |cols| {
        got += cols.len();
        visit(cols)
    })?;
    assert_eq!(
        got,
        end - start,
        "a Reread source delivers every sample it is asked for"
    );
    Ok(())
}

/// [`detect_still`] on a record read again for each pass ([`Reread`]): the same windows,
/// v_min and threshold, bit for bit (the same operations on the same samples in the same
/// order; the pass over the straddling blocks resumes the prefix sums from those the first
/// pass noted at every 4096th sample). If a setting is invalid the record is still read
/// once, so that the source's own errors come first.
pub fn detect_still_reread<R: Reread + ?Sized>(
    src: &mut R,
    rate_hz: f64,
    opts: &StillOptions,
) -> Result<Detection, RereadError<R::Error>> {
    let n = src.len();
    let l = match still_window(n, rate_hz, opts) {
        Ok(l) => l,
        Err(e) => {
            if n > 0 {
                read_all(src, 0, n, &mut |_| {}).map_err(RereadError::Read)?;
            }
            return Err(RereadError::Calib(e));
        }
    };
    // Pass 1: every sample finite, v_min, each block's range of v_k, and the prefix sums
    // at every multiple of the block.
    let mut first = FirstPass::new(n, l);
    let mut checkpoints: Vec<Prefix> = Vec::with_capacity(n / BLOCK + 1);
    checkpoints.push(([0.0; 3], [0.0; 3]));
    let mut stream: Option<SumsStream> = None;
    let mut bad: Option<CalibError> = None;
    read_all(src, 0, n, &mut |cols| {
        if bad.is_some() {
            return;
        }
        let s = stream.get_or_insert_with(|| {
            let c = cols.rows(0, 1).next().expect("a chunk has a sample");
            SumsStream::new(l, c, 0, ([0.0; 3], [0.0; 3]))
        });
        // Every value finite (one test of the chunk), else the first that is not, in
        // time then axis order, found by the stream's check.
        let [x, y, z] = cols.0;
        let finite = |v: &[f64]| v.iter().fold(true, |ok, a| ok & a.is_finite());
        let check = !(finite(x) && finite(y) && finite(z));
        let rows = cols.rows(0, cols.len());
        if let Err(e) = s.push(
            rows,
            check,
            Some(&mut checkpoints),
            |_| true,
            |b| first.visit(b),
        ) {
            bad = Some(e);
        }
    })
    .map_err(RereadError::Read)?;
    if let Some(e) = bad {
        return Err(RereadError::Calib(e));
    }
    let mut stream = stream.expect("a record of at least one window");
    stream.finish(|b| first.visit(b));
    let c = stream.c;
    drop(stream);
    let threshold = opts.threshold_factor * first.quietest.max(VARIANCE_FLOOR);
    // Pass 2, over the blocks that straddle the threshold only.
    let spans = still_spans_reread(src, l, c, threshold, &first.blocks, &checkpoints)
        .map_err(RereadError::Read)?;
    drop(checkpoints);
    let ranges = trimmed(spans, rate_hz, opts).map_err(RereadError::Calib)?;
    // Passes 3 and 4: each window's mean, then its σ about the mean.
    let windows = window_stats_reread(src, &ranges).map_err(RereadError::Read)?;
    Ok(Detection {
        windows,
        window_samples: l,
        quietest_variance: first.quietest,
        threshold_variance: threshold,
    })
}

/// Pass 2 of [`detect_still_reread`] (see [`Spans`]): decided blocks from their range of
/// v_k alone; each run of blocks that are not (joined when at most L positions apart:
/// reading through costs no more than starting again) read again from the prefix sums at
/// its first position, with the L − 1 samples after it.
fn still_spans_reread<R: Reread + ?Sized>(
    src: &mut R,
    l: usize,
    c: [f64; 3],
    threshold: f64,
    blocks: &[(f64, f64)],
    checkpoints: &[Prefix],
) -> Result<Vec<(usize, usize)>, R::Error> {
    let positions = src.len() - l + 1;
    let mut builder = Spans::new(l, threshold);
    let wanted = |block: usize| blocks.get(block).is_some_and(|&r| !decided(threshold, r));
    let mut b = 0;
    while b < blocks.len() {
        let first = b * BLOCK;
        if decided(threshold, blocks[b]) {
            builder.block(first, BLOCK.min(positions - first), blocks[b], None);
            b += 1;
            continue;
        }
        let mut end = b + 1;
        let mut next = end;
        while next < blocks.len() && (next - end) * BLOCK <= l {
            if !decided(threshold, blocks[next]) {
                end = next + 1;
            }
            next += 1;
        }
        let last = (end * BLOCK).min(positions);
        let mut stream = SumsStream::new(l, c, first, checkpoints[b]);
        let mut visit =
            |s: &SumsBlock| builder.block(s.first, s.len, blocks[s.first / BLOCK], Some(s));
        read_all(src, first, last + l - 1, &mut |cols| {
            let rows = cols.rows(0, cols.len());
            stream
                .push(rows, false, None, wanted, &mut visit)
                .expect("no check, no error");
        })?;
        stream.finish(&mut visit);
        b = end;
    }
    Ok(builder.finish())
}

/// Windows at most this many samples apart are read in one read (the samples between
/// them skipped).
const WINDOW_GAP: usize = 1 << 16;

/// Reads the samples of every window (sorted, disjoint sample ranges) in order, handing
/// each window's part of each chunk to `visit(window, x, y, z)`.
fn over_windows<R: Reread + ?Sized>(
    src: &mut R,
    windows: &[(usize, usize)],
    mut visit: impl FnMut(usize, &[f64], &[f64], &[f64]),
) -> Result<(), R::Error> {
    let mut g = 0;
    while g < windows.len() {
        let mut h = g + 1;
        while h < windows.len() && windows[h].0 - windows[h - 1].1 <= WINDOW_GAP {
            h += 1;
        }
        let (start, end) = (windows[g].0, windows[h - 1].1);
        let (mut at, mut w) = (start, g);
        read_all(src, start, end, &mut |cols| {
            let [x, y, z] = cols.0;
            let stop = at + x.len();
            while w < h && windows[w].0 < stop {
                let (s, e) = windows[w];
                let (lo, hi) = (s.max(at) - at, e.min(stop) - at);
                if hi > lo {
                    visit(w, &x[lo..hi], &y[lo..hi], &z[lo..hi]);
                }
                if e > stop {
                    break;
                }
                w += 1;
            }
            at = stop;
        })?;
        g = h;
    }
    Ok(())
}

/// [`StillWindow::from_samples`] of every window, from two reads of each: the sums, then
/// the sums of squared deviations about the means (each axis added in time order).
fn window_stats_reread<R: Reread + ?Sized>(
    src: &mut R,
    windows: &[(usize, usize)],
) -> Result<Vec<StillWindow>, R::Error> {
    let zero: f64 = std::iter::empty::<f64>().sum();
    let mut totals = vec![[zero; 3]; windows.len()];
    over_windows(src, windows, |w, x, y, z| {
        let t = &mut totals[w];
        for ((a, b), c) in x.iter().zip(y).zip(z) {
            t[0] += a;
            t[1] += b;
            t[2] += c;
        }
    })?;
    let means: Vec<[f64; 3]> = totals
        .iter()
        .zip(windows)
        .map(|(&t, &(s, e))| window_mean(t, s, e))
        .collect();
    let mut ss = vec![[zero; 3]; windows.len()];
    over_windows(src, windows, |w, x, y, z| {
        let (m, t) = (means[w], &mut ss[w]);
        for ((a, b), c) in x.iter().zip(y).zip(z) {
            t[0] += (a - m[0]).powi(2);
            t[1] += (b - m[1]).powi(2);
            t[2] += (c - m[2]).powi(2);
        }
    })?;
    Ok(windows
        .iter()
        .zip(means.into_iter().zip(ss))
        .map(|(&(start, end), (mean, ss))| StillWindow {
            start,
            end,
            mean_mps2: mean,
            sigma_mps2: window_sigma(ss, start, end),
        })
        .collect())
}

// ---------------------------------------------------------------------------------------
// the model

/// TPM calibration parameters: a_true = T·K·(a_meas − b).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Calibration {
    /// Bias b in the measured output, m/s².
    pub bias_mps2: Vector3<f64>,
    /// Scale K (true per measured), per axis.
    pub scale: Vector3<f64>,
    /// Misalignment (T_yx, T_zx, T_zy), rad: the below-diagonal entries of T.
    pub misalignment_rad: [f64; 3],
}

impl Default for Calibration {
    fn default() -> Self {
        Calibration::identity()
    }
}

/// accelsim forward-model quantities a calibration determines (module docs, "Mapping").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModelEquivalent {
    /// Zero-g bias B_i = b_i / k_i, m/s².
    pub bias_mps2: Vector3<f64>,
    /// Scale-factor error ΔK/K = k_i − 1 (effective sensitivity k_i = √G_ii).
    pub scale_error: Vector3<f64>,
    /// Non-orthogonality δ_xy, δ_xz, δ_yz, rad (≈ C_ij + C_ji).
    pub nonorthogonality_rad: [f64; 3],
}

/// Names of [`ModelEquivalent::to_vector`].
pub const EQUIVALENT_NAMES: [&str; PARAMETERS] = [
    "B_x", "B_y", "B_z", "dK/K_x", "dK/K_y", "dK/K_z", "delta_xy", "delta_xz", "delta_yz",
];

impl ModelEquivalent {
    /// (B, ΔK/K, δ) as one vector.
    pub fn to_vector(&self) -> [f64; PARAMETERS] {
        let (b, s, d) = (self.bias_mps2, self.scale_error, self.nonorthogonality_rad);
        [b[0], b[1], b[2], s[0], s[1], s[2], d[0], d[1], d[2]]
    }

    /// The gauge-free quantities of accelsim's coefficients `c` (nonlinearity ignored).
    pub fn from_model(c: &Coefficients) -> ModelEquivalent {
        Calibration::from_model(c).model_equivalent()
    }
}

impl Calibration {
    /// No correction: b = 0, K = 1, T = I.
    pub fn identity() -> Calibration {
        Calibration {
            bias_mps2: Vector3::zeros(),
            scale: Vector3::repeat(1.0),
            misalignment_rad: [0.0; 3],
        }
    }

    /// T (unit lower-triangular).
    pub fn t_matrix(&self) -> Matrix3<f64> {
        let [yx, zx, zy] = self.misalignment_rad;
        Matrix3::new(1.0, 0.0, 0.0, yx, 1.0, 0.0, zx, zy, 1.0)
    }

    /// T·K, the matrix applied after removing the bias.
    pub fn matrix(&self) -> Matrix3<f64> {
        self.t_matrix() * Matrix3::from_diagonal(&self.scale)
    }

    /// Corrected specific force T·K·(a − b), m/s².
    pub fn apply(&self, a: &Vector3<f64>) -> Vector3<f64> {
        self.matrix() * (a - self.bias_mps2)
    }

    /// Corrects every sample of a record.
    pub fn apply_record(&self, samples: &[[f64; 3]]) -> Vec<[f64; 3]> {
        let m = self.matrix();
        samples
            .iter()
            .map(|a| (m * (Vector3::from(*a) - self.bias_mps2)).into())
            .collect()
    }

    /// (b, K, T_yx, T_zx, T_zy) in the order of [`PARAMETER_NAMES`].
    pub fn to_vector(&self) -> [f64; PARAMETERS] {
        let (b, k, t) = (self.bias_mps2, self.scale, self.misalignment_rad);
        [b[0], b[1], b[2], k[0], k[1], k[2], t[0], t[1], t[2]]
    }

    /// Inverse of [`Calibration::to_vector`].
    pub fn from_vector(p: &[f64; PARAMETERS]) -> Calibration {
        Calibration {
            bias_mps2: Vector3::new(p[0], p[1], p[2]),
            scale: Vector3::new(p[3], p[4], p[5]),
            misalignment_rad: [p[6], p[7], p[8]],
        }
    }

    /// The exact calibration of accelsim's sensor with coefficients `c` (module docs;
    /// nonlinearity ignored): b = D·B, T·K = F⁻¹ with G = A·Aᵀ = F·Fᵀ, A = D·(I + N + k).
    pub fn from_model(c: &Coefficients) -> Calibration {
        let d = Matrix3::from_diagonal(&c.dk_over_k.map(|s| 1.0 + s));
        let a = d * (Matrix3::identity() + c.n + c.k);
        Calibration::from_gram(&(a * a.transpose()), d * c.b)
    }

    fn from_gram(g: &Matrix3<f64>, b: Vector3<f64>) -> Calibration {
        let f = match g.cholesky() {
            Some(ch) => ch.l(),
            None => return Calibration::identity(),
        };
        let l = f
            .try_inverse()
            .unwrap_or_else(Matrix3::identity)
            .lower_triangle();
        let k = Vector3::new(l[(0, 0)], l[(1, 1)], l[(2, 2)]);
        Calibration {
            bias_mps2: b,
            scale: k,
            misalignment_rad: [l[(1, 0)] / k[0], l[(2, 0)] / k[0], l[(2, 1)] / k[1]],
        }
    }

    /// Gram matrix G = A·Aᵀ of the sensor the calibration inverts (A = (T·K)⁻¹).
    pub fn gram(&self) -> Matrix3<f64> {
        let a = self
            .matrix()
            .try_inverse()
            .unwrap_or_else(Matrix3::identity);
        a * a.transpose()
    }

    /// The accelsim forward-model quantities this calibration determines.
    pub fn model_equivalent(&self) -> ModelEquivalent {
        let g = self.gram();
        let k = Vector3::new(g[(0, 0)].sqrt(), g[(1, 1)].sqrt(), g[(2, 2)].sqrt());
        let delta = |i: usize, j: usize| (g[(i, j)] / (k[i] * k[j])).clamp(-1.0, 1.0).asin();
        ModelEquivalent {
            bias_mps2: self.bias_mps2.component_div(&k),
            scale_error: k.map(|x| x - 1.0),
            nonorthogonality_rad: [delta(0, 1), delta(0, 2), delta(1, 2)],
        }
    }

    /// Covariance of [`Calibration::model_equivalent`] from a parameter covariance
    /// (first-order propagation, central differences).
    pub fn equivalent_covariance(&self, cov: &Matrix9) -> Matrix9 {
        let p0 = self.to_vector();
        let mut jac = Matrix9::zeros();
        for j in 0..PARAMETERS {
            let h = 1e-6 * p0[j].abs().max(1e-3);
            let (mut hi, mut lo) = (p0, p0);
            hi[j] += h;
            lo[j] -= h;
            let e_hi = Calibration::from_vector(&hi).model_equivalent().to_vector();
            let e_lo = Calibration::from_vector(&lo).model_equivalent().to_vector();
            for i in 0..PARAMETERS {
                jac[(i, j)] = (e_hi[i] - e_lo[i]) / (2.0 * h);
            }
        }
        jac * cov * jac.transpose()
    }
}

// ---------------------------------------------------------------------------------------
// gravity-norm spread

/// Spread of |ā_w| − g over windows, m/s².
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spread {
    /// Mean of |ā_w| − g.
    pub mean_mps2: f64,
    /// Standard deviation (n − 1) of |ā_w| − g (0 for one window).
    pub std_mps2: f64,
    /// Largest |(|ā_w| − g)|.
    pub max_abs_mps2: f64,
}

/// |ā_w| − g of every window after `cal` (identity: before), m/s².
pub fn norm_errors(windows: &[StillWindow], cal: &Calibration, gravity_mps2: f64) -> Vec<f64> {
    windows
        .iter()
        .map(|w| cal.apply(&w.mean()).norm() - gravity_mps2)
        .collect()
}

/// Spread of a list of errors.
pub fn spread(errors: &[f64]) -> Spread {
    let n = errors.len() as f64;
    if errors.is_empty() {
        return Spread {
            mean_mps2: 0.0,
            std_mps2: 0.0,
            max_abs_mps2: 0.0,
        };
    }
    let mean = errors.iter().sum::<f64>() / n;
    let std = if errors.len() > 1 {
        (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    Spread {
        mean_mps2: mean,
        std_mps2: std,
        max_abs_mps2: errors.iter().fold(0.0, |m, e| m.max(e.abs())),
    }
}

fn check_gravity(g: f64) -> Result<(), CalibError> {
    if g.is_finite() && g > 0.0 {
        Ok(())
    } else {
        Err(CalibError::Gravity(g))
    }
}

// ---------------------------------------------------------------------------------------
// six-position

/// Default largest tilt of a six-position pose from its axis, degrees.
pub const DEFAULT_MAX_TILT_DEG: f64 = 15.0;

/// Result of [`six_position`].
#[derive(Debug, Clone, PartialEq)]
pub struct SixPosition {
    /// Bias and scale (T = I).
    pub calibration: Calibration,
    /// Window index used for +x, −x, +y, −y, +z, −z.
    pub poses: [usize; 6],
    /// Tilt of each used window from its axis, degrees (same order).
    pub tilt_deg: [f64; 6],
    /// 1σ of (b, K) from the windows' noise (σ_i/√n per mean), order of
    /// [`PARAMETER_NAMES`]; T is not estimated (NaN). Tilt errors are not included.
    pub sigma: [f64; PARAMETERS],
}

/// Six-position closed form (module docs) from the windows closest to ±x, ±y, ±z up.
pub fn six_position(
    windows: &[StillWindow],
    gravity_mps2: f64,
    max_tilt_deg: f64,
) -> Result<SixPosition, CalibError> {
    check_gravity(gravity_mps2)?;
    if windows.len() < 6 {
        return Err(CalibError::TooFewWindows {
            found: windows.len(),
            needed: 6,
            method: "six-position",
        });
    }
    const NAMES: [&str; 6] = ["+x", "−x", "+y", "−y", "+z", "−z"];
    // +i up is the window with the largest mean on axis i, −i the smallest (a bias is
    // common to every window, so it does not change the choice). The tilt is judged after
    // removing the provisional bias ½(max + min) and dividing by the provisional
    // sensitivity, so a large bias does not read as a tilt.
    let mut poses = [0usize; 6];
    for (d, pose) in poses.iter_mut().enumerate() {
        let (axis, sign) = (d / 2, if d % 2 == 0 { 1.0 } else { -1.0 });
        *pose = (0..windows.len())
            .max_by(|&a, &b| {
                (sign * windows[a].mean_mps2[axis]).total_cmp(&(sign * windows[b].mean_mps2[axis]))
            })
            .expect("six windows at least");
    }
    let centre = Vector3::from_fn(|i, _| {
        0.5 * (windows[poses[2 * i]].mean_mps2[i] + windows[poses[2 * i + 1]].mean_mps2[i])
    });
    let half = Vector3::from_fn(|i, _| {
        0.5 * (windows[poses[2 * i]].mean_mps2[i] - windows[poses[2 * i + 1]].mean_mps2[i])
    });
    let mut tilt = [0.0f64; 6];
    for (d, name) in NAMES.iter().enumerate() {
        let (axis, sign) = (d / 2, if d % 2 == 0 { 1.0 } else { -1.0 });
        let v =
            (windows[poses[d]].mean() - centre).component_div(&half.map(|h| h.abs().max(1e-12)));
        let n = v.norm();
        let cos = if n > 0.0 { sign * v[axis] / n } else { -1.0 };
        let angle = cos.clamp(-1.0, 1.0).acos().to_degrees();
        if angle.is_nan() || angle > max_tilt_deg {
            return Err(CalibError::MissingPose {
                direction: name,
                closest_deg: angle,
                max_tilt_deg,
            });
        }
        tilt[d] = angle;
    }
    let mut bias = Vector3::zeros();
    let mut scale = Vector3::zeros();
    let mut sigma = [f64::NAN; PARAMETERS];
    for i in 0..3 {
        let (wu, wd) = (&windows[poses[2 * i]], &windows[poses[2 * i + 1]]);
        let (up, down) = (wu.mean_mps2[i], wd.mean_mps2[i]);
        bias[i] = 0.5 * (up + down);
        scale[i] = 2.0 * gravity_mps2 / (up - down);
        // σ of a⁺ ± a⁻: √(σ⁺²/n⁺ + σ⁻²/n⁻); b = ½(a⁺ + a⁻), K = 2g/(a⁺ − a⁻).
        let s = (wu.sigma_mps2[i].powi(2) / wu.count() as f64
            + wd.sigma_mps2[i].powi(2) / wd.count() as f64)
            .sqrt();
        sigma[i] = 0.5 * s;
        sigma[3 + i] = scale[i] * s / (up - down).abs();
    }
    Ok(SixPosition {
        calibration: Calibration {
            bias_mps2: bias,
            scale,
            misalignment_rad: [0.0; 3],
        },
        poses,
        tilt_deg: tilt,
        sigma,
    })
}

// ---------------------------------------------------------------------------------------
// multi-position

/// Result of [`multi_position`].
#[derive(Debug, Clone, PartialEq)]
pub struct MultiFit {
    /// The fitted parameters.
    pub calibration: Calibration,
    /// Reported 1σ per parameter: the larger of the scatter and noise estimates
    /// (∞ for an unobservable parameter).
    pub sigma: [f64; PARAMETERS],
    /// 1σ from the residual scatter, s²·(JᵀJ)⁻¹ (NaN if m ≤ rank).
    pub sigma_scatter: [f64; PARAMETERS],
    /// 1σ from the windows' noise (σ_i/√n_w per axis), propagated.
    pub sigma_noise: [f64; PARAMETERS],
    /// Covariance from the windows' noise.
    pub covariance_noise: Matrix9,
    /// Covariance from the residual scatter (zero if m ≤ rank).
    pub covariance_scatter: Matrix9,
    /// Residual g² − |u_w|² per window, m²/s⁴.
    pub residuals_m2ps4: Vec<f64>,
    /// √(Σr² / E Σr² under the windows' noise): ≈ 1 if white noise explains the residuals.
    pub scatter_over_noise: f64,
    /// Numerical rank of the column-scaled Jacobian.
    pub rank: usize,
    /// Condition number (largest / smallest singular value) of the column-scaled Jacobian.
    pub condition: f64,
    /// Unobservable combinations (empty: all 9 determined).
    pub unobservable: Vec<String>,
    /// Per parameter: held at its start value because the poses do not determine it.
    pub held: [bool; PARAMETERS],
    /// Gauss–Newton iterations.
    pub iterations: usize,
}

impl MultiFit {
    /// An error naming the unobservable combinations, if any.
    pub fn require_observable(self) -> Result<MultiFit, CalibError> {
        if self.unobservable.is_empty() {
            Ok(self)
        } else {
            Err(CalibError::Unobservable {
                windows: self.residuals_m2ps4.len(),
                combos: self.unobservable,
            })
        }
    }

    /// The reported covariance: whichever of noise and scatter is larger (by trace of the
    /// standardised ratio), i.e. the one [`MultiFit::sigma`] is taken from.
    pub fn covariance(&self) -> Matrix9 {
        if self.scatter_over_noise > 1.0 && self.sigma_scatter.iter().all(|s| s.is_finite()) {
            self.covariance_scatter
        } else {
            self.covariance_noise
        }
    }
}

/// Residuals r_w = g² − |u_w|² and Jacobian rows at `p`.
fn residuals_and_jacobian(
    p: &[f64; PARAMETERS],
    means: &[Vector3<f64>],
    g2: f64,
) -> (DVector<f64>, DMatrix<f64>) {
    let cal = Calibration::from_vector(p);
    let t = cal.t_matrix();
    let k = cal.scale;
    let m = means.len();
    let mut r = DVector::zeros(m);
    let mut j = DMatrix::zeros(m, PARAMETERS);
    for (w, y) in means.iter().enumerate() {
        let d = y - cal.bias_mps2;
        let v = k.component_mul(&d);
        let u = t * v;
        r[w] = g2 - u.norm_squared();
        for c in 0..3 {
            let ut = u.dot(&t.column(c));
            j[(w, c)] = 2.0 * ut * k[c]; // ∂r/∂b_c = −2uᵀ(−T_{:,c}K_c)
            j[(w, 3 + c)] = -2.0 * ut * d[c];
        }
        j[(w, 6)] = -2.0 * u[1] * v[0];
        j[(w, 7)] = -2.0 * u[2] * v[0];
        j[(w, 8)] = -2.0 * u[2] * v[1];
    }
    (r, j)
}

/// A null-space direction as text: `T_yx`, or `0.71·b_x − 0.70·K_x`.
fn combination(v: &[f64]) -> (String, Vec<usize>) {
    let mut idx: Vec<usize> = (0..v.len()).filter(|&i| v[i].abs() >= 0.1).collect();
    idx.sort_by(|&a, &b| v[b].abs().total_cmp(&v[a].abs()));
    if let [only] = idx.as_slice() {
        return (PARAMETER_NAMES[*only].to_string(), idx);
    }
    let sign0 = v[idx[0]].signum();
    let mut s = String::new();
    for (n, &i) in idx.iter().enumerate() {
        let c = v[i] * sign0;
        if n == 0 {
            s.push_str(&format!("{:.2}·{}", c, PARAMETER_NAMES[i]));
        } else {
            s.push_str(&format!(
                " {} {:.2}·{}",
                if c < 0.0 { "−" } else { "+" },
                c.abs(),
                PARAMETER_NAMES[i]
            ));
        }
    }
    (s, idx)
}

/// Maximum Gauss–Newton iterations.
const MAX_ITERATIONS: usize = 200;

/// Gauss–Newton with a truncated-SVD step and step halving, in units with g = 1, moving only
/// the `free` parameters. Returns the parameters and the iterations used.
fn gauss_newton(
    start: [f64; PARAMETERS],
    means_g: &[Vector3<f64>],
    free: &[bool; PARAMETERS],
) -> Result<([f64; PARAMETERS], usize), CalibError> {
    let mut p = start;
    let cost = |p: &[f64; PARAMETERS]| residuals_and_jacobian(p, means_g, 1.0).0.norm_squared();
    let mut c0 = cost(&p);
    for iterations in 1..=MAX_ITERATIONS {
        let (r, mut j) = residuals_and_jacobian(&p, means_g, 1.0);
        for (c, f) in free.iter().enumerate() {
            if !f {
                j.column_mut(c).fill(0.0);
            }
        }
        let svd = j.svd(true, true);
        let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v_t"));
        let smax = svd.singular_values.max();
        let mut step = DVector::zeros(PARAMETERS);
        for (k, &s) in svd.singular_values.iter().enumerate() {
            if s > UNOBSERVABLE_RATIO * smax && s > 0.0 {
                step -= vt.row(k).transpose() * (u.column(k).dot(&r) / s);
            }
        }
        let mut t = 1.0;
        let mut done = true; // no descent along the step: at the minimum (to rounding)
        for _ in 0..40 {
            let mut q = p;
            for i in 0..PARAMETERS {
                q[i] += t * step[i];
            }
            let c1 = cost(&q);
            if c1.is_finite() && c1 <= c0 {
                let small = step.norm() * t < 1e-13;
                let flat = c0 - c1 <= 1e-15 * c0 || c1 < 1e-30;
                p = q;
                c0 = c1;
                done = small || flat;
                break;
            }
            t *= 0.5;
        }
        if done {
            return Ok((p, iterations));
        }
    }
    Err(CalibError::NotConverged {
        iterations: MAX_ITERATIONS,
        cost: c0,
    })
}

/// Null-space directions of `js` (m × 9): singular values ≤ UNOBSERVABLE_RATIO × the
/// largest, and the directions a thin SVD (m < 9) leaves out.
fn null_directions(js: &DMatrix<f64>) -> Vec<DVector<f64>> {
    let svd = js.clone().svd(false, true);
    let vt = svd.v_t.expect("v_t");
    let sv = &svd.singular_values;
    let smax = sv.max();
    let kept: Vec<usize> = (0..sv.len())
        .filter(|&k| sv[k] > UNOBSERVABLE_RATIO * smax && sv[k] > 0.0)
        .collect();
    let basis = DMatrix::from_fn(kept.len(), PARAMETERS, |a, b| vt[(kept[a], b)]);
    let proj = DMatrix::<f64>::identity(PARAMETERS, PARAMETERS) - basis.transpose() * &basis;
    let e = proj.symmetric_eigen();
    let dirs = (0..PARAMETERS)
        .filter(|&k| e.eigenvalues[k] > 0.5)
        .map(|k| e.eigenvectors.column(k).into_owned())
        .collect();
    concentrate(dirs)
}

/// Multi-position TPM fit (module docs) of the windows' means under gravity `gravity_mps2`.
///
/// Needs at least 3 windows (fewer cannot be fitted at all). With fewer than 9, or with
/// poses that leave directions undetermined, the fit still returns: the parameters of
/// those directions are held at b = 0, K = 1, T = 0 (the rest refitted with them fixed),
/// and the combinations are named in [`MultiFit::unobservable`]
/// (see [`MultiFit::require_observable`]).
pub fn multi_position(windows: &[StillWindow], gravity_mps2: f64) -> Result<MultiFit, CalibError> {
    check_gravity(gravity_mps2)?;
    let means = window_means(windows)?;
    let g = gravity_mps2;
    let m = windows.len();
    let means_g: Vec<Vector3<f64>> = means.iter().map(|v| v / g).collect();
    let (p_g, null_dirs, held, total_iterations) = fit_holding_unobservable(&means_g, g)?;
    let unobservable: Vec<String> = null_dirs
        .iter()
        .map(|v| combination(v.as_slice()).0)
        .collect();
    // Back to m/s²: b scales with g, K and T do not; r scales with g².
    let mut p_si = p_g;
    for v in p_si.iter_mut().take(3) {
        *v *= g;
    }
    let (r, j) = residuals_and_jacobian(&p_si, &means, g * g);
    let lin = linearise(&j, &held, g, m);
    // Variance of each residual from the window's noise.
    let cal = Calibration::from_vector(&p_si);
    let var_r = residual_variances(windows, &means, &cal);
    let unscale = |cs: &DMatrix<f64>| -> Matrix9 {
        Matrix9::from_fn(|a, b| cs[(a, b)] / (lin.sc[a] * lin.sc[b]))
    };
    let pinv = &lin.pinv;
    let rank = lin.rank;
    let sig_r = DMatrix::from_diagonal(&DVector::from_vec(var_r.clone()));
    let cov_noise = unscale(&(pinv * sig_r * pinv.transpose()));
    let rss = r.norm_squared();
    let cov_scatter = if m > rank {
        unscale(&(pinv * pinv.transpose() * (rss / (m - rank) as f64)))
    } else {
        Matrix9::zeros()
    };
    let expected: f64 = var_r
        .iter()
        .zip(&lin.hat_diag)
        .map(|(v, h)| v * (1.0 - h).max(0.0))
        .sum();
    let scatter_over_noise = if expected > 0.0 {
        (rss / expected).sqrt()
    } else if rss == 0.0 {
        0.0
    } else {
        f64::INFINITY
    };
    let (sigma, sigma_scatter, sigma_noise) = sigmas(&held, &cov_noise, &cov_scatter, m > rank);
    Ok(MultiFit {
        calibration: cal,
        sigma,
        sigma_scatter,
        sigma_noise,
        covariance_noise: cov_noise,
        covariance_scatter: cov_scatter,
        residuals_m2ps4: r.iter().copied().collect(),
        scatter_over_noise,
        rank,
        condition: lin.condition,
        unobservable,
        held,
        iterations: total_iterations,
    })
}

/// The windows' means, m/s², after checking there are at least 3 and all are finite.
fn window_means(windows: &[StillWindow]) -> Result<Vec<Vector3<f64>>, CalibError> {
    if windows.len() < 3 {
        return Err(CalibError::TooFewWindows {
            found: windows.len(),
            needed: 3,
            method: "multi-position",
        });
    }
    let means: Vec<Vector3<f64>> = windows.iter().map(StillWindow::mean).collect();
    for (index, m) in means.iter().enumerate() {
        for i in 0..3 {
            if !m[i].is_finite() {
                return Err(CalibError::NotFinite {
                    index,
                    axis: ['x', 'y', 'z'][i],
                    value: m[i],
                });
            }
        }
    }
    Ok(means)
}

/// Parameters (b in g), the null directions, the held parameters and the iterations.
type HeldFit = (
    [f64; PARAMETERS],
    Vec<DVector<f64>>,
    [bool; PARAMETERS],
    usize,
);

/// Fit; find the directions the poses do not determine (on the full Jacobian); hold their
/// parameters at the start values and refit, until the held set is stable. (In the
/// nonlinear problem a free walk along a null direction would trade, e.g., T against K in
/// second order.) `means_g` in units of g.
fn fit_holding_unobservable(means_g: &[Vector3<f64>], g: f64) -> Result<HeldFit, CalibError> {
    let start = Calibration::identity().to_vector();
    let mut held = [false; PARAMETERS];
    let mut total_iterations = 0;
    loop {
        let free = held.map(|h| !h);
        let (p, it) = gauss_newton(start, means_g, &free).map_err(|e| match e {
            CalibError::NotConverged { iterations, cost } => CalibError::NotConverged {
                iterations: iterations + total_iterations,
                cost: cost * g.powi(4),
            },
            other => other,
        })?;
        total_iterations += it;
        let (_, j) = residuals_and_jacobian(&p, means_g, 1.0);
        let dirs = null_directions(&j);
        let mut new_held = held;
        for v in &dirs {
            for (i, x) in v.iter().enumerate() {
                if x.abs() >= 0.1 {
                    new_held[i] = true;
                }
            }
        }
        if new_held == held || total_iterations > 4 * MAX_ITERATIONS {
            return Ok((p, dirs, held, total_iterations));
        }
        held = new_held;
    }
}

/// The linearised fit at the solution, in units with g = 1.
struct Linearised {
    /// Column scales sc = g²/conv, conv = (g, g, g, 1, …, 1).
    sc: DVector<f64>,
    /// Condition number of the full Jacobian.
    condition: f64,
    /// Singular values above [`UNOBSERVABLE_RATIO`] of the largest.
    rank: usize,
    /// Pseudo-inverse J_s⁺ = V_r S_r⁻¹ U_rᵀ (held columns zeroed).
    pinv: DMatrix<f64>,
    /// Diagonal of the hat matrix U_r U_rᵀ.
    hat_diag: Vec<f64>,
}

/// The Jacobian in units with g = 1 (b in g, r in g²) is J·diag(1/sc), sc = g²/conv,
/// conv = (g, g, g, 1, …, 1); held parameters' columns are zeroed.
fn linearise(j: &DMatrix<f64>, held: &[bool; PARAMETERS], g: f64, m: usize) -> Linearised {
    let sc = DVector::from_fn(PARAMETERS, |i, _| if i < 3 { g } else { g * g });
    let js = DMatrix::from_fn(
        m,
        PARAMETERS,
        |a, b| {
            if held[b] {
                0.0
            } else {
                j[(a, b)] / sc[b]
            }
        },
    );
    let full = DMatrix::from_fn(m, PARAMETERS, |a, b| j[(a, b)] / sc[b]).svd(false, false);
    let condition = {
        let sv = &full.singular_values;
        if sv.len() == PARAMETERS && sv.min() > 0.0 {
            sv.max() / sv.min()
        } else {
            f64::INFINITY
        }
    };
    let svd = js.svd(true, true);
    let (u, vt) = (svd.u.expect("u"), svd.v_t.expect("v_t"));
    let sv = &svd.singular_values;
    let smax = sv.max();
    let keep: Vec<usize> = (0..sv.len())
        .filter(|&k| sv[k] > UNOBSERVABLE_RATIO * smax && sv[k] > 0.0)
        .collect();
    let mut pinv = DMatrix::zeros(PARAMETERS, m);
    let mut hat_diag = vec![0.0; m];
    for &k in &keep {
        let vk = vt.row(k).transpose();
        let uk = u.column(k);
        pinv += &vk * uk.transpose() / sv[k];
        for (w, h) in hat_diag.iter_mut().enumerate() {
            *h += uk[w] * uk[w];
        }
    }
    Linearised {
        sc,
        condition,
        rank: keep.len(),
        pinv,
        hat_diag,
    }
}

/// Variance of each window's residual g² − |a_true|² from its noise:
/// 4 Σ_i (∂|a|²/∂y_i / 2)² σ_i²/n.
fn residual_variances(
    windows: &[StillWindow],
    means: &[Vector3<f64>],
    cal: &Calibration,
) -> Vec<f64> {
    let tk = cal.matrix();
    windows
        .iter()
        .zip(means)
        .map(|(w, y)| {
            let gvec = tk.transpose() * (tk * (y - cal.bias_mps2));
            let n = w.count().max(1) as f64;
            4.0 * (0..3)
                .map(|i| gvec[i].powi(2) * w.sigma_mps2[i].powi(2) / n)
                .sum::<f64>()
        })
        .collect()
}

type Sigmas9 = [f64; PARAMETERS];

/// 1σ per parameter: (larger of noise and scatter, scatter, noise); ∞ for held ones.
fn sigmas(
    held: &[bool; PARAMETERS],
    cov_noise: &Matrix9,
    cov_scatter: &Matrix9,
    has_scatter: bool,
) -> (Sigmas9, Sigmas9, Sigmas9) {
    let sd = |c: &Matrix9, i: usize| c[(i, i)].max(0.0).sqrt();
    let mut sigma = [0.0; PARAMETERS];
    let mut sigma_scatter = [f64::NAN; PARAMETERS];
    let mut sigma_noise = [0.0; PARAMETERS];
    for i in 0..PARAMETERS {
        if held[i] {
            sigma[i] = f64::INFINITY;
            sigma_noise[i] = f64::INFINITY;
            sigma_scatter[i] = f64::INFINITY;
            continue;
        }
        sigma_noise[i] = sd(cov_noise, i);
        if has_scatter {
            sigma_scatter[i] = sd(cov_scatter, i);
        }
        sigma[i] = if sigma_scatter[i].is_finite() {
            sigma_noise[i].max(sigma_scatter[i])
        } else {
            sigma_noise[i]
        };
    }
    (sigma, sigma_scatter, sigma_noise)
}

/// Leave-one-out check of the multi-position fit: the gravity-norm error |ā_w| − g of each
/// window under a fit to all the *other* windows, m/s² (None where that fit fails or leaves
/// parameters unobservable). Unlike the fitted residuals, which a 9-parameter fit to few
/// windows drives towards zero, these are predictions of data the fit has not seen.
pub fn leave_one_out(windows: &[StillWindow], gravity_mps2: f64) -> Vec<Option<f64>> {
    (0..windows.len())
        .map(|w| {
            let rest: Vec<StillWindow> = windows
                .iter()
                .enumerate()
                .filter(|(k, _)| *k != w)
                .map(|(_, x)| x.clone())
                .collect();
            let fit = multi_position(&rest, gravity_mps2).ok()?;
            if !fit.unobservable.is_empty() {
                return None;
            }
            Some(fit.calibration.apply(&windows[w].mean()).norm() - gravity_mps2)
        })
        .collect()
}

/// Rotates an orthonormal set of vectors so each is as concentrated on few coordinates as
/// possible (a greedy varimax-like pass: project the unit coordinate vectors onto the span
/// and take the best-represented ones first, Gram–Schmidt).
fn concentrate(basis: Vec<DVector<f64>>) -> Vec<DVector<f64>> {
    if basis.len() <= 1 {
        return basis;
    }
    let d = basis[0].len();
    let proj = |x: &DVector<f64>| -> DVector<f64> {
        basis
            .iter()
            .fold(DVector::zeros(d), |acc, b| acc + b * b.dot(x))
    };
    let mut out: Vec<DVector<f64>> = Vec::new();
    let mut candidates: Vec<DVector<f64>> = (0..d)
        .map(|i| proj(&DVector::from_fn(d, |k, _| if k == i { 1.0 } else { 0.0 })))
        .collect();
    while out.len() < basis.len() {
        // Remove the components along the chosen vectors.
        for c in candidates.iter_mut() {
            for o in &out {
                let x = o.dot(c);
                *c -= o * x;
            }
        }
        let best = candidates
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.norm().total_cmp(&b.1.norm()))
            .map(|(i, _)| i)
            .expect("candidates");
        let v = candidates[best].clone();
        let n = v.norm();
        if n < 1e-9 {
            break;
        }
        out.push(v / n);
    }
    out
}

// ---------------------------------------------------------------------------------------
// parameters file

/// Per-axis values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Xyz {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

impl Xyz {
    fn from(v: &[f64]) -> Xyz {
        Xyz {
            x: v[0],
            y: v[1],
            z: v[2],
        }
    }
}

/// The below-diagonal entries of T.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lower {
    /// T_yx.
    pub yx: f64,
    /// T_zx.
    pub zx: f64,
    /// T_zy.
    pub zy: f64,
}

/// Pairs of axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pairs {
    /// x–y.
    pub xy: f64,
    /// x–z.
    pub xz: f64,
    /// y–z.
    pub yz: f64,
}

/// 1σ uncertainties (∞ / `inf` for an unobservable parameter).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sigmas {
    /// Of the bias, m/s².
    pub bias_mps2: Xyz,
    /// Of the scale.
    pub scale: Xyz,
    /// Of the misalignment, rad.
    pub misalignment_rad: Lower,
}

/// accelsim forward-model equivalents (module docs, "Mapping").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Equivalents {
    /// B_i = b_i / k_i, m/s².
    pub bias_mps2: Xyz,
    /// ΔK/K = k_i − 1.
    pub scale_error: Xyz,
    /// δ_ij ≈ C_ij + C_ji, rad.
    pub nonorthogonality_rad: Pairs,
}

/// A calibration as written to (and read from) TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamsFile {
    /// The model, as text.
    pub model: String,
    /// `six` or `multi`.
    pub method: String,
    /// Local gravity used, m/s².
    pub gravity_mps2: f64,
    /// Still windows used.
    pub windows: usize,
    /// b, m/s².
    pub bias_mps2: Xyz,
    /// K (true per measured).
    pub scale: Xyz,
    /// T's below-diagonal entries, rad.
    pub misalignment_rad: Lower,
    /// 1σ (absent for the six-position method).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sigma: Option<Sigmas>,
    /// accelsim equivalents.
    pub accelsim: Equivalents,
    /// Unobservable combinations.
    #[serde(default)]
    pub unobservable: Vec<String>,
}

/// The model line written to parameter files.
pub const MODEL_TEXT: &str = "a_true = T*K*(a_meas - b); T = [[1,0,0],[yx,1,0],[zx,zy,1]], K = diag(scale) (Tedaldi, Pretto & Menegatti, ICRA 2014)";

impl ParamsFile {
    /// A file for `cal` with optional 1σ.
    pub fn new(
        cal: &Calibration,
        method: &str,
        gravity_mps2: f64,
        windows: usize,
        sigma: Option<&[f64; PARAMETERS]>,
        unobservable: Vec<String>,
    ) -> ParamsFile {
        let p = cal.to_vector();
        let e = cal.model_equivalent();
        let n = e.nonorthogonality_rad;
        ParamsFile {
            model: MODEL_TEXT.to_string(),
            method: method.to_string(),
            gravity_mps2,
            windows,
            bias_mps2: Xyz::from(&p[0..3]),
            scale: Xyz::from(&p[3..6]),
            misalignment_rad: Lower {
                yx: p[6],
                zx: p[7],
                zy: p[8],
            },
            sigma: sigma.map(|s| Sigmas {
                bias_mps2: Xyz::from(&s[0..3]),
                scale: Xyz::from(&s[3..6]),
                misalignment_rad: Lower {
                    yx: s[6],
                    zx: s[7],
                    zy: s[8],
                },
            }),
            accelsim: Equivalents {
                bias_mps2: Xyz::from(e.bias_mps2.as_slice()),
                scale_error: Xyz::from(e.scale_error.as_slice()),
                nonorthogonality_rad: Pairs {
                    xy: n[0],
                    xz: n[1],
                    yz: n[2],
                },
            },
            unobservable,
        }
    }

    /// The calibration it holds.
    pub fn calibration(&self) -> Calibration {
        let (b, k, t) = (self.bias_mps2, self.scale, self.misalignment_rad);
        Calibration {
            bias_mps2: Vector3::new(b.x, b.y, b.z),
            scale: Vector3::new(k.x, k.y, k.z),
            misalignment_rad: [t.yx, t.zx, t.zy],
        }
    }

    /// As TOML text.
    pub fn to_toml(&self) -> String {
        let body = toml::to_string(self).expect("plain data serialises");
        format!("# accelsim calibrate: {}\n{body}", self.model)
    }

    /// Parses TOML text (`path` for messages); checks scale > 0 and finite values.
    pub fn from_toml(text: &str, path: &str) -> Result<ParamsFile, CalibError> {
        let f: ParamsFile = toml::from_str(text).map_err(|e| {
            let location = e
                .span()
                .map(|s| {
                    let line = text[..s.start.min(text.len())].matches('\n').count() + 1;
                    format!("line {line}, ")
                })
                .unwrap_or_default();
            CalibError::ParamsFile {
                path: path.to_string(),
                location,
                message: e.message().to_string(),
            }
        })?;
        let bad = |field: &str, v: f64, valid: &str| CalibError::ParamsFile {
            path: path.to_string(),
            location: String::new(),
            message: format!("{field} = {v}: must be {valid}"),
        };
        let c = f.calibration();
        for (i, v) in c.to_vector().iter().enumerate() {
            let field = [
                "bias_mps2.x",
                "bias_mps2.y",
                "bias_mps2.z",
                "scale.x",
                "scale.y",
                "scale.z",
                "misalignment_rad.yx",
                "misalignment_rad.zx",
                "misalignment_rad.zy",
            ][i];
            if !v.is_finite() {
                return Err(bad(field, *v, "a finite number"));
            }
            if (3..6).contains(&i) && *v <= 0.0 {
                return Err(bad(field, *v, "a positive number (about 1)"));
            }
        }
        if !(f.gravity_mps2.is_finite() && f.gravity_mps2 > 0.0) {
            return Err(bad("gravity_mps2", f.gravity_mps2, "a positive number"));
        }
        Ok(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The detection as first written (kept here as the reference): the record's full
    /// prefix-sum arrays and every v_k in memory, window statistics one axis at a time.
    fn detect_still_full(samples: &[[f64; 3]], rate_hz: f64, opts: &StillOptions) -> Detection {
        let n = samples.len();
        let l = (opts.window_s * rate_hz).round() as usize;
        let c = samples[0];
        let mut s1 = vec![[0.0f64; 3]; n + 1];
        let mut s2 = vec![[0.0f64; 3]; n + 1];
        for (k, a) in samples.iter().enumerate() {
            for i in 0..3 {
                let d = a[i] - c[i];
                s1[k + 1][i] = s1[k][i] + d;
                s2[k + 1][i] = s2[k][i] + d * d;
            }
        }
        let lf = l as f64;
        let var: Vec<f64> = (0..=n - l)
            .map(|k| {
                (0..3)
                    .map(|i| {
                        let a = s1[k + l][i] - s1[k][i];
                        let b = s2[k + l][i] - s2[k][i];
                        ((b - a * a / lf) / (lf - 1.0)).max(0.0)
                    })
                    .sum()
            })
            .collect();
        let quietest = var.iter().copied().fold(f64::INFINITY, f64::min);
        let threshold = opts.threshold_factor * quietest.max(VARIANCE_FLOOR);
        let mut spans: Vec<(usize, usize)> = Vec::new();
        let mut k = 0;
        while k < var.len() {
            if var[k] <= threshold {
                let a = k;
                while k + 1 < var.len() && var[k + 1] <= threshold {
                    k += 1;
                }
                let (s, e) = (a, k + l);
                match spans.last_mut() {
                    Some(last) if s < last.1 => last.1 = e,
                    _ => spans.push((s, e)),
                }
            }
            k += 1;
        }
        let trim = (opts.trim_s.unwrap_or(0.25 * opts.window_s) * rate_hz).round() as usize;
        let min_len = ((opts.min_length_s * rate_hz).round() as usize).max(MIN_WINDOW_SAMPLES);
        let window = |start: usize, end: usize| {
            let s = &samples[start..end];
            let n = s.len() as f64;
            let mut mean = [0.0; 3];
            let mut sigma = [0.0; 3];
            for i in 0..3 {
                mean[i] = s.iter().map(|a| a[i]).sum::<f64>() / n;
                let ss: f64 = s.iter().map(|a| (a[i] - mean[i]).powi(2)).sum();
                sigma[i] = if s.len() > 1 {
                    (ss / (n - 1.0)).sqrt()
                } else {
                    0.0
                };
            }
            StillWindow {
                start,
                end,
                mean_mps2: mean,
                sigma_mps2: sigma,
            }
        };
        let windows = spans
            .into_iter()
            .filter_map(|(s, e)| {
                let (s, e) = (s + trim, e.saturating_sub(trim));
                (e > s && e - s >= min_len).then(|| window(s, e))
            })
            .collect();
        Detection {
            windows,
            window_samples: l,
            quietest_variance: quietest,
            threshold_variance: threshold,
        }
    }

    /// Poses of `hold` samples joined by `ramp`-sample linear moves, σ = `sigma` pseudo-noise
    /// scaled by `grow(k)` at sample k of a hold (a hand that starts to shake).
    fn tumble_record(
        hold: usize,
        ramp: usize,
        sigma: f64,
        grow: impl Fn(usize) -> f64,
    ) -> Vec<[f64; 3]> {
        let mut x = 0.123_456_7f64;
        let mut noise = || {
            x = (x * 9301.0 + 0.491_3).fract();
            (x - 0.5) * 2.0 * 3f64.sqrt() * sigma
        };
        let poses = [
            [0.0, 0.0, 9.8],
            [9.8, 0.0, 0.0],
            [0.0, -9.8, 0.0],
            [5.658, 5.658, 5.658],
            [-6.93, 0.0, -6.93],
        ];
        let mut s = Vec::new();
        for (p, pose) in poses.iter().enumerate() {
            for k in 0..hold {
                let g = grow(k);
                s.push([
                    pose[0] + g * noise(),
                    pose[1] + g * noise(),
                    pose[2] + g * noise(),
                ]);
            }
            if let Some(next) = poses.get(p + 1) {
                for k in 0..ramp {
                    let t = k as f64 / ramp as f64;
                    s.push(std::array::from_fn(|i| pose[i] * (1.0 - t) + next[i] * t));
                }
            }
        }
        s
    }

    /// Noise scale at sample k of a hold.
    type Grow = fn(usize) -> f64;

    /// Short windows, a low threshold and no trim: windows from the very first to the very
    /// last sample.
    fn untrimmed() -> StillOptions {
        StillOptions {
            window_s: 0.37,
            threshold_factor: 1.5,
            min_length_s: 2.0,
            trim_s: Some(0.0),
        }
    }

    #[test]
    fn streamed_detection_is_bit_identical_to_the_full_arrays() {
        // Holds shorter and longer than a block of v_k (4096), moves of a few samples to
        // several blocks, a hold whose noise grows past the threshold inside a block, and
        // a noise-free record (the variance floor).
        let cases: [(usize, usize, f64, Grow); 5] = [
            (200, 50, 0.01, |_| 1.0),
            (5000, 300, 0.01, |_| 1.0),
            (9000, 9000, 0.02, |k| 1.0 + (k as f64 / 3000.0).powi(2)),
            (4096, 4096, 0.01, |k| if k % 1500 < 40 { 3.0 } else { 1.0 }),
            (3000, 100, 0.0, |_| 1.0),
        ];
        for (hold, ramp, sigma, grow) in cases {
            let s = tumble_record(hold, ramp, sigma, grow);
            for opts in [StillOptions::default(), untrimmed()] {
                let full = detect_still_full(&s, 100.0, &opts);
                let rows = detect_still(&s, 100.0, &opts).unwrap();
                let (x, y, z): (Vec<f64>, Vec<f64>, Vec<f64>) =
                    s.iter().map(|a| (a[0], a[1], a[2])).fold(
                        (vec![], vec![], vec![]),
                        |(mut x, mut y, mut z), (a, b, c)| {
                            x.push(a);
                            y.push(b);
                            z.push(c);
                            (x, y, z)
                        },
                    );
                let cols = detect_still(&Columns::new(&x, &y, &z).unwrap(), 100.0, &opts).unwrap();
                assert!(!full.windows.is_empty(), "{hold} {ramp}");
                // Debug prints every f64 in shortest round-trip form: equal text, equal bits.
                let text = format!("{full:?}");
                assert_eq!(format!("{rows:?}"), text, "rows, {hold} {ramp} {opts:?}");
                assert_eq!(format!("{cols:?}"), text, "columns, {hold} {ramp} {opts:?}");
            }
        }
        assert!(Columns::new(&[1.0], &[1.0, 2.0], &[1.0]).is_none());
    }

    /// A record read again in chunks whose lengths cycle through `chunks`; counts the
    /// samples read.
    struct Chunked<'a> {
        cols: [&'a [f64]; 3],
        chunks: &'a [usize],
        read: usize,
    }

    impl Reread for Chunked<'_> {
        type Error = String;
        fn len(&self) -> usize {
            self.cols[0].len()
        }
        fn read(
            &mut self,
            start: usize,
            end: usize,
            visit: &mut dyn FnMut(Columns<'_>),
        ) -> Result<(), String> {
            assert!(start < end && end <= self.len(), "{start}..{end}");
            let [x, y, z] = self.cols;
            let (mut at, mut k) = (start, 0);
            while at < end {
                let e = (at + self.chunks[k % self.chunks.len()]).min(end);
                visit(Columns::new(&x[at..e], &y[at..e], &z[at..e]).unwrap());
                at = e;
                k += 1;
            }
            self.read += end - start;
            Ok(())
        }
    }

    fn columns_of(s: &[[f64; 3]]) -> [Vec<f64>; 3] {
        std::array::from_fn(|i| s.iter().map(|a| a[i]).collect())
    }

    #[test]
    fn reread_detection_is_bit_identical_to_the_in_memory_one() {
        let mut records: Vec<(&str, Vec<[f64; 3]>)> = vec![
            ("short holds", tumble_record(200, 50, 0.01, |_| 1.0)),
            ("long holds", tumble_record(5000, 300, 0.01, |_| 1.0)),
            (
                "growing noise",
                tumble_record(9000, 9000, 0.02, |k| 1.0 + (k as f64 / 3000.0).powi(2)),
            ),
            (
                "bursts",
                tumble_record(4096, 4096, 0.01, |k| if k % 1500 < 40 { 3.0 } else { 1.0 }),
            ),
            ("noise-free", tumble_record(3000, 100, 0.0, |_| 1.0)),
        ];
        // Exactly one window long, and shorter than a window (an error either way).
        let one = tumble_record(100, 0, 0.01, |_| 1.0)[..100].to_vec();
        records.push(("one window", one.clone()));
        records.push(("shorter than a window", one[..99].to_vec()));
        // A value that is not finite (the same first one reported).
        let mut nan = tumble_record(500, 50, 0.01, |_| 1.0);
        nan[1234][1] = f64::NAN;
        nan[1300][0] = f64::INFINITY;
        records.push(("not finite", nan));
        let chunkings: [&[usize]; 6] = [
            &[1],
            &[7],
            &[4096],
            &[65536],
            &[4097, 3, 1, 999],
            &[13, 1 << 20],
        ];
        for (name, s) in &records {
            let [x, y, z] = columns_of(s);
            for opts in [
                StillOptions::default(),
                untrimmed(),
                // A window longer than a block of positions.
                StillOptions {
                    window_s: 45.0,
                    threshold_factor: 4.0,
                    min_length_s: 0.0,
                    trim_s: None,
                },
            ] {
                let memory = detect_still(s, 100.0, &opts);
                for &chunks in &chunkings {
                    let mut src = Chunked {
                        cols: [&x, &y, &z],
                        chunks,
                        read: 0,
                    };
                    let reread = detect_still_reread(&mut src, 100.0, &opts);
                    let what = format!("{name}, chunks {chunks:?}, {opts:?}");
                    match (&memory, &reread) {
                        (Ok(m), Ok(r)) => {
                            // Debug prints every f64 in shortest round-trip form (and
                            // −0 as -0.0): equal text, equal bits; v_min and the threshold
                            // also compared as bits.
                            assert_eq!(format!("{m:?}"), format!("{r:?}"), "{what}");
                            assert_eq!(
                                m.quietest_variance.to_bits(),
                                r.quietest_variance.to_bits()
                            );
                            assert_eq!(
                                m.threshold_variance.to_bits(),
                                r.threshold_variance.to_bits()
                            );
                            for (a, b) in m.windows.iter().zip(&r.windows) {
                                for i in 0..3 {
                                    assert_eq!(a.mean_mps2[i].to_bits(), b.mean_mps2[i].to_bits());
                                    assert_eq!(
                                        a.sigma_mps2[i].to_bits(),
                                        b.sigma_mps2[i].to_bits()
                                    );
                                }
                            }
                            // One whole read, the windows twice, and the straddling blocks.
                            let in_windows: usize = r.windows.iter().map(|w| w.count()).sum();
                            assert!(src.read >= s.len() + 2 * in_windows, "{what}");
                        }
                        (Err(m), Err(RereadError::Calib(r))) => {
                            // (Debug: a NaN in the error is not equal to itself.)
                            assert_eq!(format!("{m:?}"), format!("{r:?}"), "{what}");
                            // The record was read once before the error.
                            assert_eq!(src.read, s.len(), "{what}");
                        }
                        _ => panic!("{what}: {memory:?} against {reread:?}"),
                    }
                }
            }
        }
        // Pass 2 reads only the blocks that straddle the threshold (long holds: a few
        // blocks at each move), not the whole record again.
        let s = tumble_record(50_000, 300, 0.01, |_| 1.0);
        let [x, y, z] = columns_of(&s);
        let mut src = Chunked {
            cols: [&x, &y, &z],
            chunks: &[65536],
            read: 0,
        };
        let r = detect_still_reread(&mut src, 100.0, &StillOptions::default()).unwrap();
        let in_windows: usize = r.windows.iter().map(|w| w.count()).sum();
        let pass2 = src.read - s.len() - 2 * in_windows;
        assert!(
            pass2 < s.len() / 4,
            "pass 2 read {pass2} of {} samples",
            s.len()
        );
        assert_eq!(
            format!("{r:?}"),
            format!(
                "{:?}",
                detect_still(&s, 100.0, &StillOptions::default()).unwrap()
            )
        );
    }

    /// A source whose reads fail after `ok` reads.
    struct Failing(usize);

    impl Reread for Failing {
        type Error = &'static str;
        fn len(&self) -> usize {
            1000
        }
        fn read(
            &mut self,
            start: usize,
            end: usize,
            visit: &mut dyn FnMut(Columns<'_>),
        ) -> Result<(), &'static str> {
            if self.0 == 0 {
                return Err("changed");
            }
            self.0 -= 1;
            let v = vec![1.0; end - start];
            visit(Columns::new(&v, &v, &v).unwrap());
            Ok(())
        }
    }

    #[test]
    fn reread_errors_of_the_source_come_first() {
        // A window longer than the record: the read's error, not the detection's.
        let long = StillOptions {
            window_s: 100.0,
            ..StillOptions::default()
        };
        assert_eq!(
            detect_still_reread(&mut Failing(0), 100.0, &long),
            Err(RereadError::Read("changed"))
        );
        assert!(matches!(
            detect_still_reread(&mut Failing(1), 100.0, &long),
            Err(RereadError::Calib(CalibError::Window { .. }))
        ));
        // A read failing in a later pass fails the detection.
        for ok in 0..3 {
            assert_eq!(
                detect_still_reread(&mut Failing(ok), 100.0, &StillOptions::default()),
                Err(RereadError::Read("changed"))
            );
        }
    }

    fn c_example() -> Coefficients {
        Coefficients {
            b: Vector3::new(0.3, -0.2, 0.5),
            dk_over_k: Vector3::new(0.03, -0.02, 0.05),
            n: Matrix3::new(0.0, 0.01, -0.004, 0.006, 0.0, 0.008, -0.003, 0.002, 0.0),
            k: Matrix3::new(0.0, 0.002, 0.001, -0.001, 0.0, 0.003, 0.004, -0.002, 0.0),
            ..Default::default()
        }
    }

    /// The forward model y = D·((I + C)·f + B).
    fn forward(c: &Coefficients, f: &Vector3<f64>) -> Vector3<f64> {
        let u = f + (c.n + c.k) * f + c.b;
        u.component_mul(&c.dk_over_k.map(|s| 1.0 + s))
    }

    #[test]
    fn from_model_inverts_the_forward_model_up_to_a_rotation() {
        let c = c_example();
        let cal = Calibration::from_model(&c);
        // The corrected vectors have the true norms and the true mutual angles.
        let fs = [
            Vector3::new(9.8, 0.0, 0.0),
            Vector3::new(1.0, -3.0, 9.0),
            Vector3::new(-5.0, 6.0, 2.0),
        ];
        let out: Vec<Vector3<f64>> = fs.iter().map(|f| cal.apply(&forward(&c, f))).collect();
        for (f, o) in fs.iter().zip(&out) {
            assert!((f.norm() - o.norm()).abs() < 1e-12, "{f} {o}");
        }
        assert!((out[1].dot(&out[2]) - fs[1].dot(&fs[2])).abs() < 1e-10);
        // Equivalents: bias B/√(1+ΣC²) ≈ B; δ ≈ C + Cᵀ to second order.
        let e = cal.model_equivalent();
        let cc = c.n + c.k;
        let d = [(0, 1), (0, 2), (1, 2)];
        for (k, (i, j)) in d.iter().enumerate() {
            assert!((e.nonorthogonality_rad[k] - (cc[(*i, *j)] + cc[(*j, *i)])).abs() < 2e-4);
        }
        for i in 0..3 {
            assert!((e.scale_error[i] - c.dk_over_k[i]).abs() < 2e-4);
            assert!((e.bias_mps2[i] - c.b[i]).abs() < 1e-4);
        }
    }

    #[test]
    fn noise_free_fit_recovers_the_exact_mapping() {
        let c = c_example();
        let g = 9.81;
        let mut windows = Vec::new();
        let n = 14;
        for k in 0..n {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = 2.399_963 * k as f64;
            let f = Vector3::new(r * a.cos(), r * a.sin(), z) * g;
            let y = forward(&c, &f);
            windows.push(StillWindow {
                start: k * 10,
                end: k * 10 + 10,
                mean_mps2: y.into(),
                sigma_mps2: [1e-3; 3],
            });
        }
        let fit = multi_position(&windows, g).unwrap();
        let want = Calibration::from_model(&c).to_vector();
        let got = fit.calibration.to_vector();
        for i in 0..PARAMETERS {
            assert!((want[i] - got[i]).abs() < 1e-10, "{i}: {want:?} {got:?}");
        }
        assert!(fit.unobservable.is_empty());
        assert_eq!(fit.rank, 9);
    }

    #[test]
    fn six_axis_poses_leave_misalignment_unobservable() {
        let mut c = c_example();
        c.n = Matrix3::zeros();
        c.k = Matrix3::zeros();
        let g = 9.81;
        let dirs = [
            Vector3::x(),
            -Vector3::x(),
            Vector3::y(),
            -Vector3::y(),
            Vector3::z(),
            -Vector3::z(),
        ];
        let windows: Vec<StillWindow> = dirs
            .iter()
            .enumerate()
            .map(|(k, d)| StillWindow {
                start: k,
                end: k + 1,
                mean_mps2: forward(&c, &(d * g)).into(),
                sigma_mps2: [0.0; 3],
            })
            .collect();
        let six = six_position(&windows, g, 15.0).unwrap();
        let want = Calibration::from_model(&c);
        assert!((six.calibration.bias_mps2 - want.bias_mps2).norm() < 1e-12);
        assert!((six.calibration.scale - want.scale).norm() < 1e-12);
        let fit = multi_position(&windows, g).unwrap();
        assert_eq!(fit.unobservable.len(), 3, "{:?}", fit.unobservable);
        for name in ["T_yx", "T_zx", "T_zy"] {
            assert!(
                fit.unobservable.iter().any(|u| u == name),
                "{:?}",
                fit.unobservable
            );
        }
        assert!(fit.held[6] && fit.held[7] && fit.held[8] && !fit.held[0]);
        assert!(
            (fit.calibration.scale - want.scale).norm() < 1e-9,
            "{:?} {:?} {} it",
            fit.calibration,
            want,
            fit.iterations
        );
        assert!(fit.clone().require_observable().is_err());
    }

    #[test]
    fn detection_finds_steps_and_refuses_bad_input() {
        // 3 poses of 200 samples, σ = 0.01, separated by 50-sample ramps.
        let mut s = Vec::new();
        let mut x = 0.123_456_7f64;
        let mut noise = || {
            // Deterministic pseudo-noise, uniform on ±√3·0.01 (σ = 0.01).
            x = (x * 9301.0 + 0.491_3).fract();
            (x - 0.5) * 2.0 * 3f64.sqrt() * 0.01
        };
        let poses = [[0.0, 0.0, 9.8], [9.8, 0.0, 0.0], [0.0, -9.8, 0.0]];
        for (p, pose) in poses.iter().enumerate() {
            for _ in 0..200 {
                s.push([pose[0] + noise(), pose[1] + noise(), pose[2] + noise()]);
            }
            if let Some(next) = poses.get(p + 1) {
                for k in 0..50 {
                    let t = k as f64 / 50.0;
                    s.push(std::array::from_fn(|i| pose[i] * (1.0 - t) + next[i] * t));
                }
            }
        }
        let d = detect_still(&s, 100.0, &StillOptions::default()).unwrap();
        assert_eq!(d.windows.len(), 3, "{:?}", d.windows);
        for (w, pose) in d.windows.iter().zip(&poses) {
            // 200 still samples, less a quarter window (25) trimmed at each inner end.
            assert!(w.count() >= 140 && w.count() <= 200, "{w:?}");
            for (i, p) in pose.iter().enumerate() {
                assert!((w.mean_mps2[i] - p).abs() < 0.005);
                assert!((w.sigma_mps2[i] / 0.01 - 1.0).abs() < 0.3);
            }
        }
        let mut bad = s.clone();
        bad[17][1] = f64::NAN;
        assert!(matches!(
            detect_still(&bad, 100.0, &StillOptions::default()),
            Err(CalibError::NotFinite {
                index: 17,
                axis: 'y',
                ..
            })
        ));
        let short = StillOptions {
            window_s: 0.02,
            ..Default::default()
        };
        assert!(matches!(
            detect_still(&s, 100.0, &short),
            Err(CalibError::Window { .. })
        ));
        assert!(detect_still(&s, f64::NAN, &StillOptions::default()).is_err());
    }

    #[test]
    fn params_file_round_trips_and_names_bad_fields() {
        let cal = Calibration::from_model(&c_example());
        let f = ParamsFile::new(&cal, "multi", 9.81, 20, Some(&[1e-4; 9]), vec![]);
        let text = f.to_toml();
        let back = ParamsFile::from_toml(&text, "p.toml").unwrap();
        assert_eq!(back.calibration(), cal);
        let broken = text.replace("[scale]", "[scalez]");
        let e = ParamsFile::from_toml(&broken, "p.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("p.toml: line"), "{e}");
    }
}
