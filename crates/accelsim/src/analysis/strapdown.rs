//! Strapdown inertial navigation from the simulated accelerometer output: a local-level
//! (east-north-up) mechanisation with ideal gyros, coarse-levelling alignment, and the
//! navigation error against the truth.
//!
//! ## Frames and state
//!
//! Navigation frame n: local level, **east-north-up** (ENU), as the scenarios
//! ([`crate::world::scenario`]). State: attitude C = C_bⁿ (sensor to ENU), velocity
//! v = (v_E, v_N, v_U), geodetic latitude φ, longitude λ, height h.
//!
//! ## Mechanisation (Titterton & Weston, *Strapdown Inertial Navigation Technology*, 2nd
//! ed., 2004, §3.5, eqs. 3.28–3.32 and 3.37–3.40; Groves, *Principles of GNSS, Inertial, and
//! Multisensor Integrated Navigation Systems*, 2nd ed., 2013, §5.4, eqs. 5.44–5.56)
//!
//! ```text
//! Ċ   = C·[ω_ib×] − [ω_in×]·C,           ω_in = ω_ie + ω_en
//! v̇   = C·f_b − (2·ω_ie + ω_en) × v + g_n
//! φ̇   = v_N / (R_N + h),   λ̇ = v_E / ((R_E + h)·cos φ),   ḣ = v_U
//!
//! ω_ie = Ω·(0, cos φ, sin φ)                                     Earth rate, Ω = 7.292115·10⁻⁵ rad/s
//! ω_en = (−v_N/(R_N + h), v_E/(R_E + h), v_E·tan φ/(R_E + h))    transport rate
//! g_n  = (0, 0, −g(φ, h))                                         plumb-bob gravity, crate::world::gravity
//! R_N  = a(1 − e²)/(1 − e² sin²φ)^{3/2},  R_E = a/√(1 − e² sin²φ)  (WGS84 a, e²; Groves eqs. 2.105–2.106)
//! ```
//!
//! Discretisation, one navigation step Δt = N samples: the velocity increment
//! Δv_b = Σ y_k/f_s over the step (what a real IMU delivers) is rotated with the mean of
//! the attitudes at the step's ends; the attitude is updated exactly for the step's rotation,
//! C ← Rot(ω_in·Δt)ᵀ · C · ΔB, with ΔB the body's rotation relative to inertial space over
//! the step; velocity by the rectangle rule on the Coriolis and gravity terms; position by
//! the trapezoid rule. Coning and sculling corrections are not applied (they are common to
//! the truth and the sensor run below and vanish for a still sensor).
//!
//! **Ideal gyros.** ΔB is taken from the truth: with A(t) the true sensor attitude in the
//! (Earth-fixed) local frame of the site, ΔB = A(t)ᵀ · Rot(ω_ie·Δt) · A(t + Δt) — exactly
//! what error-free rate-integrating gyros would measure. The computed attitude is still
//! propagated by the navigator with *its* ω_in, so a velocity error tilts the computed
//! frame through the transport rate: this is the Schuler loop.
//!
//! ## Alignment (coarse levelling; T&W §10.2.1, eq. 10.13; Groves §5.6.2, eq. 5.101 in ENU)
//!
//! Over the initial still window (`alignment_s`) the mean output ȳ gives roll and pitch,
//!
//! ```text
//! φ̂ = atan2(ȳ_y, ȳ_z),    θ̂ = atan2(−ȳ_x, √(ȳ_y² + ȳ_z²)),    C₀ = R_z(ψ)·R_y(θ̂)·R_x(φ̂)
//! ```
//!
//! with the heading ψ taken from the truth (accelerometers cannot see heading; an ideal-gyro
//! gyrocompass would find it). Then C₀·ȳ = (0, 0, |ȳ|): a constant horizontal bias is
//! absorbed into the tilt and the horizontal specific-force error is zero at the start of
//! navigation — the classic result that a levelled INS does not see a constant horizontal
//! accelerometer bias until something changes (T&W §12.3.2). What still changes it while
//! still: Earth rotation turns the tilt vector (ψ̇ = −ω_ie × ψ), so the horizontal error
//! grows at most as Ω·|b_h|·t³/6, and a vertical velocity error couples in through Coriolis
//! (2Ω·cos φ·b_U·t³/6) — both far below the b·t²/2 of an unaligned bias.
//!
//! ## Errors against the truth
//!
//! The truth is the same mechanisation fed with the scenario's true specific force (and
//! aligned from it), so the integration scheme's own errors cancel in the difference and
//! what remains is the accelerometer's doing:
//!
//! ```text
//! δx_h = |(Δλ·(R_E + h)·cos φ, Δφ·(R_N + h))|     horizontal position error, m
//! δv_h = |(δv_E, δv_N)|                         horizontal velocity error, m/s
//! ψ    : C_sensor·C_truthᵀ = Rot(−ψ)             attitude error vector (ENU), rad
//! tilt (heading-independent) = √(ψ_E² + ψ_N²)    the angle between computed and true vertical
//! levelling tilt = max(|Δroll|, |Δpitch|)        in the sensor's own Euler angles
//! ```
//!
//! **Schuler.** For a bias step b on a level axis after alignment (no Earth rate):
//! δẍ = b − (g/R)·δx, so δx = (b/ω_s²)·(1 − cos ω_s t), ω_s = √(g/R), period
//! 2π√(R/g) ≈ 84.4 min (T&W §12.3.2, eq. 12.21).
//!
//! **Vertical channel.** Unaided it is unstable: δḧ = δf_U + (2g/R)·δh (here with the
//! gravity model's own ∂g/∂h), growing as cosh(t/τ_v), τ_v = 1/√(−∂g/∂h·…) ≈ 9.5 min
//! (T&W §4.3). With a height aid ([`Vertical::Baro`], an ideal barometer) the classic
//! second-order baro-inertial loop (T&W §4.4, Fig. 4.6 without the third-order term)
//!
//! ```text
//! ḣ = v_U − k₁·(h − h_baro),   v̇_U = … − k₂·(h − h_baro),   k₁ = 2/τ,  k₂ = 1/τ²
//! ```
//!
//! holds it: a vertical bias b leaves δh → b·τ²/(1 − k·τ²), k = −∂g/∂h (critically damped,
//! τ the loop's time constant). Unaided, the height error also enters R + h and g(h): over
//! hours it grows so large (e^{t/τ_v}) that it distorts the horizontal channel too — which
//! is why every long-mission INS aids its vertical channel.

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::world::gravity::{gravity_mps2, GravityError, GravityModel, Site};

/// Earth rotation rate Ω, rad/s (WGS84, NIMA TR8350.2 table 3.1).
pub const EARTH_RATE_RAD_S: f64 = 7.292_115e-5;
/// WGS84 semi-major axis a, m.
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS84 first eccentricity squared e².
pub const WGS84_E2: f64 = 6.694_379_990_14e-3;

/// Meridian (north-south) radius of curvature R_N at latitude `lat_rad`, m (Groves eq. 2.105).
pub fn meridian_radius_m(lat_rad: f64) -> f64 {
    let s2 = lat_rad.sin().powi(2);
    let q = 1.0 - WGS84_E2 * s2;
    WGS84_A_M * (1.0 - WGS84_E2) / (q * q.sqrt())
}

/// Transverse (east-west) radius of curvature R_E at latitude `lat_rad`, m (Groves eq. 2.106).
pub fn transverse_radius_m(lat_rad: f64) -> f64 {
    WGS84_A_M / (1.0 - WGS84_E2 * lat_rad.sin().powi(2)).sqrt()
}

/// Schuler period 2π·√(R/g) for radius `r_m` and gravity `g_mps2`, s.
pub fn schuler_period_s(r_m: f64, g_mps2: f64) -> f64 {
    std::f64::consts::TAU * (r_m / g_mps2).sqrt()
}

/// How the vertical channel is treated.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub enum Vertical {
    /// Pure inertial: unstable (diverges with τ_v ≈ 9.5 min).
    #[default]
    Unaided,
    /// Ideal barometric height aid through a critically damped second-order loop of time
    /// constant `time_constant_s` (k₁ = 2/τ, k₂ = 1/τ²).
    Baro {
        /// Loop time constant τ, s.
        time_constant_s: f64,
    },
}

/// Settings of the navigator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavConfig {
    /// Site: latitude, longitude, height of the start.
    pub site: Site,
    /// Gravity model for g(φ, h) (the scenario's gravity must be g at the site).
    pub gravity: GravityModel,
    /// Earth rate in the mechanisation and in the ideal gyros (off only for textbook checks).
    pub earth_rate: bool,
    /// Vertical channel.
    pub vertical: Vertical,
    /// Initial still window used for coarse levelling, s (≥ one sample).
    pub alignment_s: f64,
    /// Navigation update rate, Hz: samples are summed into velocity increments over
    /// round(f_s / nav_rate) samples.
    pub nav_rate_hz: f64,
    /// Mission times (after alignment), s, at which the running maxima are recorded.
    pub checks_s: [Option<f64>; 4],
    /// Keep a trace point every this many seconds of mission (None: no trace).
    pub trace_every_s: Option<f64>,
}

impl NavConfig {
    /// Defaults at `site`: paper gravity, Earth rate on, unaided vertical, 60 s alignment,
    /// 10 Hz navigation, no checks, no trace.
    pub fn at(site: Site) -> NavConfig {
        NavConfig {
            site,
            gravity: GravityModel::Paper,
            earth_rate: true,
            vertical: Vertical::Unaided,
            alignment_s: 60.0,
            nav_rate_hz: 10.0,
            checks_s: [None; 4],
            trace_every_s: None,
        }
    }
}

/// A refused navigation run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NavError {
    /// Site gravity not available.
    #[error("navigation site: {0}")]
    Gravity(#[from] GravityError),
    /// Alignment window not a positive finite number of seconds.
    #[error(
        "alignment window {0} s: must be a positive finite number of seconds (at least one sample)"
    )]
    Alignment(f64),
    /// Navigation rate not usable.
    #[error("navigation rate {nav_hz} Hz with samples at {rate_hz} Hz: the navigation rate must be positive and at most the sample rate")]
    Rate {
        /// Navigation rate, Hz.
        nav_hz: f64,
        /// Sample rate, Hz.
        rate_hz: f64,
    },
    /// Baro loop time constant not positive.
    #[error("baro loop time constant {0} s: must be a positive finite number of seconds")]
    Baro(f64),
    /// The sensor is not still over the alignment window.
    #[error("the sensor turns by {0:.3}° during the alignment window; coarse levelling needs it still (start the scenario with a still segment at least as long as the alignment)")]
    NotStill(f64),
}

/// One navigation solution.
#[derive(Debug, Clone, Copy, PartialEq)]
struct NavState {
    c: Rotation3<f64>,
    v: Vector3<f64>,
    lat: f64,
    lon: f64,
    h: f64,
}

/// The running maxima of the errors up to a mission time.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct NavCheck {
    /// Mission time (after alignment), s.
    pub t_s: f64,
    /// Largest horizontal position error up to `t_s`, m.
    pub horizontal_position_m: f64,
    /// Largest horizontal velocity error up to `t_s`, m/s.
    pub horizontal_velocity_mps: f64,
    /// Largest heading-independent tilt up to `t_s`, degrees.
    pub tilt_deg: f64,
    /// Largest levelling tilt max(|Δroll|, |Δpitch|) up to `t_s`, degrees.
    pub levelling_deg: f64,
    /// Vertical position error at `t_s`, m (signed, up).
    pub vertical_m: f64,
}

/// One trace point of the errors.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct NavPoint {
    /// Mission time, s.
    pub t_s: f64,
    /// East, north position error, m.
    pub position_en_m: [f64; 2],
    /// East, north, up velocity error, m/s.
    pub velocity_enu_mps: [f64; 3],
    /// Vertical position error, m.
    pub vertical_m: f64,
    /// Attitude error vector ψ (ENU), rad.
    pub attitude_rad: [f64; 3],
}

/// What a navigation run produced.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct NavSummary {
    /// Running maxima at the requested checks (in the order given; checks beyond the
    /// mission hold the maxima over the whole mission and `t_s` of its end).
    pub checks: Vec<NavCheck>,
    /// Maxima over the whole mission.
    pub whole: NavCheck,
    /// Trace (when asked for).
    pub trace: Vec<NavPoint>,
}

/// A streaming navigator: feed it the sensor output and the true specific force sample by
/// sample ([`Navigator::push`]); it aligns over the first `alignment_s`, then mechanises
/// both (sensor and truth) and tracks their difference.
pub struct Navigator<A: Fn(f64) -> Rotation3<f64>> {
    cfg: NavConfig,
    rate_hz: f64,
    attitude: A,
    steps_per_nav: u64,
    align_samples: u64,
    n: u64,
    sum_y: Vector3<f64>,
    sum_f: Vector3<f64>,
    sensor: Option<NavState>,
    truth: Option<NavState>,
    step: u64,
    a_prev: Rotation3<f64>,
    whole: NavCheck,
    checks: Vec<(f64, Option<NavCheck>)>,
    trace: Vec<NavPoint>,
    next_trace_s: f64,
    g0: f64,
}

impl<A: Fn(f64) -> Rotation3<f64>> Navigator<A> {
    /// A navigator for samples at `rate_hz`; `attitude(t)` is the true sensor attitude
    /// (sensor to local ENU at the site) at time t of the run.
    pub fn new(cfg: NavConfig, rate_hz: f64, attitude: A) -> Result<Self, NavError> {
        let g0 = gravity_mps2(cfg.gravity, cfg.site.lat_deg, cfg.site.height_m)?;
        if !(cfg.alignment_s.is_finite() && cfg.alignment_s * rate_hz >= 1.0) {
            return Err(NavError::Alignment(cfg.alignment_s));
        }
        if !(cfg.nav_rate_hz.is_finite() && cfg.nav_rate_hz > 0.0 && cfg.nav_rate_hz <= rate_hz) {
            return Err(NavError::Rate {
                nav_hz: cfg.nav_rate_hz,
                rate_hz,
            });
        }
        if let Vertical::Baro { time_constant_s } = cfg.vertical {
            if !(time_constant_s.is_finite() && time_constant_s > 0.0) {
                return Err(NavError::Baro(time_constant_s));
            }
        }
        let align_samples = (cfg.alignment_s * rate_hz).round() as u64;
        let a0 = attitude(0.0);
        let a1 = attitude(align_samples as f64 / rate_hz);
        let turn = (a0.inverse() * a1).angle().to_degrees();
        if turn > 1e-6 {
            return Err(NavError::NotStill(turn));
        }
        let checks = cfg.checks_s.iter().flatten().map(|t| (*t, None)).collect();
        Ok(Navigator {
            steps_per_nav: ((rate_hz / cfg.nav_rate_hz).round() as u64).max(1),
            align_samples,
            cfg,
            rate_hz,
            attitude,
            n: 0,
            sum_y: Vector3::zeros(),
            sum_f: Vector3::zeros(),
            sensor: None,
            truth: None,
            step: 0,
            a_prev: a1,
            whole: NavCheck::default(),
            checks,
            trace: Vec::new(),
            next_trace_s: 0.0,
            g0,
        })
    }

    /// Local gravity at the site, m/s² (what a still sensor's true specific force must be).
    pub fn site_gravity_mps2(&self) -> f64 {
        self.g0
    }

    /// Feeds one sample: the sensor output `y` and the true specific force `f` (sensor
    /// frame, m/s²).
    pub fn push(&mut self, y: &[f64; 3], f: &Vector3<f64>) {
        self.sum_y += Vector3::new(y[0], y[1], y[2]);
        self.sum_f += f;
        self.n += 1;
        if self.sensor.is_none() {
            if self.n == self.align_samples {
                let heading_from = self.a_prev;
                let m = self.align_samples as f64;
                self.sensor = Some(self.level(&(self.sum_y / m), &heading_from));
                self.truth = Some(self.level(&(self.sum_f / m), &heading_from));
                self.sum_y = Vector3::zeros();
                self.sum_f = Vector3::zeros();
                self.n = 0;
                self.record(0.0);
            }
            return;
        }
        if self.n == self.steps_per_nav {
            self.nav_step();
        }
    }

    fn level(&self, mean: &Vector3<f64>, truth: &Rotation3<f64>) -> NavState {
        let roll = mean.y.atan2(mean.z);
        let pitch = (-mean.x).atan2((mean.y * mean.y + mean.z * mean.z).sqrt());
        let m = truth.matrix();
        let yaw = m[(1, 0)].atan2(m[(0, 0)]);
        NavState {
            c: Rotation3::from_euler_angles(roll, pitch, yaw),
            v: Vector3::zeros(),
            lat: self.cfg.site.lat_deg.to_radians(),
            lon: self.cfg.site.lon_deg.to_radians(),
            h: self.cfg.site.height_m,
        }
    }

    fn earth_rate(&self, lat: f64) -> Vector3<f64> {
        if self.cfg.earth_rate {
            EARTH_RATE_RAD_S * Vector3::new(0.0, lat.cos(), lat.sin())
        } else {
            Vector3::zeros()
        }
    }

    fn nav_step(&mut self) {
        let dt = self.n as f64 / self.rate_hz;
        self.step += 1;
        let t_end = (self.align_samples + self.step * self.steps_per_nav) as f64 / self.rate_hz;
        let a_next = (self.attitude)(t_end);
        // Ideal gyros: the body's rotation relative to inertial space over the step.
        let w_site = self.earth_rate(self.cfg.site.lat_deg.to_radians());
        let d_body = self.a_prev.inverse() * Rotation3::from_scaled_axis(w_site * dt) * a_next;
        self.a_prev = a_next;
        let dv_y = self.sum_y / self.rate_hz;
        let dv_f = self.sum_f / self.rate_hz;
        self.sum_y = Vector3::zeros();
        self.sum_f = Vector3::zeros();
        self.n = 0;
        let s = self.sensor.expect("aligned");
        let t = self.truth.expect("aligned");
        let h_aid = t.h;
        self.sensor = Some(self.propagate(s, &d_body, &dv_y, dt, h_aid));
        self.truth = Some(self.propagate(t, &d_body, &dv_f, dt, h_aid));
        if self.step.is_multiple_of(1000) {
            for st in [self.sensor.as_mut(), self.truth.as_mut()]
                .into_iter()
                .flatten()
            {
                st.c.renormalize();
            }
        }
        let t_mission = (self.step * self.steps_per_nav) as f64 / self.rate_hz;
        self.record(t_mission);
    }

    fn propagate(
        &self,
        s: NavState,
        d_body: &Rotation3<f64>,
        dv_b: &Vector3<f64>,
        dt: f64,
        h_aid: f64,
    ) -> NavState {
        let (rn, re) = (
            meridian_radius_m(s.lat) + s.h,
            transverse_radius_m(s.lat) + s.h,
        );
        let w_ie = self.earth_rate(s.lat);
        let w_en = Vector3::new(-s.v.y / rn, s.v.x / re, s.v.x * s.lat.tan() / re);
        let w_in = w_ie + w_en;
        let c1 = Rotation3::from_scaled_axis(-w_in * dt) * s.c * d_body;
        let c_mid = (s.c.matrix() + c1.matrix()) * 0.5;
        let g = gravity_mps2(
            self.cfg.gravity,
            s.lat.to_degrees().clamp(-90.0, 90.0),
            s.h.clamp(-11_000.0, 100_000.0),
        )
        .unwrap_or(self.g0);
        let g_n = Vector3::new(0.0, 0.0, -g);
        let mut v1 = s.v + c_mid * dv_b + (g_n - (2.0 * w_ie + w_en).cross(&s.v)) * dt;
        let mut h_rate = 0.5 * (s.v.z + v1.z);
        if let Vertical::Baro { time_constant_s } = self.cfg.vertical {
            let e = s.h - h_aid;
            v1.z -= e / (time_constant_s * time_constant_s) * dt;
            h_rate = 0.5 * (s.v.z + v1.z) - 2.0 / time_constant_s * e;
        }
        let v_mean = 0.5 * (s.v + v1);
        NavState {
            c: c1,
            v: v1,
            lat: s.lat + v_mean.y / rn * dt,
            lon: s.lon + v_mean.x / (re * s.lat.cos()) * dt,
            h: s.h + h_rate * dt,
        }
    }

    fn point(&self, t_s: f64) -> NavPoint {
        let s = self.sensor.expect("aligned");
        let t = self.truth.expect("aligned");
        let (rn, re) = (
            meridian_radius_m(t.lat) + t.h,
            transverse_radius_m(t.lat) + t.h,
        );
        let e = s.c * t.c.inverse();
        let psi = -UnitQuaternion::from_rotation_matrix(&e).scaled_axis();
        let dv = s.v - t.v;
        NavPoint {
            t_s,
            position_en_m: [(s.lon - t.lon) * re * t.lat.cos(), (s.lat - t.lat) * rn],
            velocity_enu_mps: [dv.x, dv.y, dv.z],
            vertical_m: s.h - t.h,
            attitude_rad: [psi.x, psi.y, psi.z],
        }
    }

    fn record(&mut self, t_s: f64) {
        let s = self.sensor.expect("aligned");
        let t = self.truth.expect("aligned");
        let (rn, re) = (
            meridian_radius_m(t.lat) + t.h,
            transverse_radius_m(t.lat) + t.h,
        );
        let (de, dn) = ((s.lon - t.lon) * re * t.lat.cos(), (s.lat - t.lat) * rn);
        let dv = s.v - t.v;
        // The third row of C_bⁿ is the local "up" in sensor axes: the tilt is the angle
        // between the computed and true up, and roll = atan2(u_y, u_z), pitch = −asin(u_x).
        let up = |c: &Rotation3<f64>| {
            let m = c.matrix();
            Vector3::new(m[(2, 0)], m[(2, 1)], m[(2, 2)])
        };
        let (us, ut) = (up(&s.c), up(&t.c));
        let tilt = us.cross(&ut).norm().atan2(us.dot(&ut)).to_degrees();
        let wrap = |d: f64| {
            (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI
        };
        let roll = |u: &Vector3<f64>| u.y.atan2(u.z);
        let pitch = |u: &Vector3<f64>| (-u.x).clamp(-1.0, 1.0).asin();
        let levelling = wrap(roll(&us) - roll(&ut))
            .abs()
            .max((pitch(&us) - pitch(&ut)).abs())
            .to_degrees();
        let w = &mut self.whole;
        w.t_s = t_s;
        w.horizontal_position_m = w.horizontal_position_m.max(de.hypot(dn));
        w.horizontal_velocity_mps = w.horizontal_velocity_mps.max(dv.x.hypot(dv.y));
        w.tilt_deg = w.tilt_deg.max(tilt);
        w.levelling_deg = w.levelling_deg.max(levelling);
        w.vertical_m = s.h - t.h;
        let whole = *w;
        let eps = 0.5 / self.rate_hz;
        for (tc, slot) in self.checks.iter_mut() {
            if slot.is_none() && t_s + eps >= *tc {
                *slot = Some(whole);
            }
        }
        if let Some(every) = self.cfg.trace_every_s {
            if t_s + eps >= self.next_trace_s {
                let p = self.point(t_s);
                self.trace.push(p);
                self.next_trace_s += every;
            }
        }
    }

    /// Ends the run: the maxima at each check (a check beyond the mission gets the
    /// whole mission's), the whole mission's, and the trace.
    pub fn finish(self) -> NavSummary {
        let whole = self.whole;
        NavSummary {
            checks: self
                .checks
                .iter()
                .map(|(_, c)| c.unwrap_or(whole))
                .collect(),
            whole,
            trace: self.trace,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::gravity::KYIV;
    use crate::world::scenario::Orientation;

    /// Runs a still sensor at `o` for `align_s + mission_s` at `rate` Hz with sensor output
    /// f + bias(t_mission) (bias as a function of mission time, t < 0 during alignment).
    fn run_still(
        cfg: NavConfig,
        o: Orientation,
        rate: f64,
        mission_s: f64,
        bias: impl Fn(f64) -> Vector3<f64>,
    ) -> NavSummary {
        let r = o.rotation();
        let mut nav = Navigator::new(cfg, rate, move |_| r).unwrap();
        let g = nav.site_gravity_mps2();
        let f = r.inverse() * Vector3::new(0.0, 0.0, g);
        let total = ((cfg.alignment_s + mission_s) * rate).round() as u64;
        for k in 0..total {
            let t = k as f64 / rate - cfg.alignment_s;
            let y = f + bias(t);
            nav.push(&[y.x, y.y, y.z], &f);
        }
        nav.finish()
    }

    fn tilted() -> Orientation {
        Orientation {
            roll_deg: 3.0,
            pitch_deg: -2.0,
            yaw_deg: 30.0,
        }
    }

    #[test]
    fn truth_stays_put_and_an_error_free_sensor_has_no_error() {
        let mut cfg = NavConfig::at(KYIV);
        cfg.trace_every_s = Some(10.0);
        let s = run_still(cfg, tilted(), 10.0, 600.0, |_| Vector3::zeros());
        assert!(s.whole.horizontal_position_m < 1e-9, "{:?}", s.whole);
        assert!(s.whole.tilt_deg < 1e-9);
        assert_eq!(s.trace.len(), 61);
    }

    #[test]
    fn constant_bias_is_cancelled_by_levelling() {
        // b = 1 mg on every axis, tilted sensor, 60 s alignment, 60 s still mission.
        let b = Vector3::new(1.0, -1.0, 1.0) * 9.80665e-3;
        let t = 60.0;
        // Earth rate off: C₀·ȳ = (0, 0, |ȳ|) exactly, so only rounding remains. ~1200
        // steps of sums of terms ≲ 10 m/s² at ε = 2.2·10⁻¹⁶ give ≲ 10⁻¹⁰ m; 10⁻⁶ m leaves
        // a wide margin and is 10⁻⁷ of the unaligned error below.
        let mut cfg = NavConfig::at(KYIV);
        cfg.earth_rate = false;
        let s = run_still(cfg, tilted(), 20.0, t, |_| b);
        assert!(s.whole.horizontal_position_m < 1e-6, "{:?}", s.whole);
        let s0 = s.whole.horizontal_position_m;
        // The bias's horizontal part in the nav frame, for the bounds below.
        let bn = tilted().rotation() * b;
        let bh = bn.x.hypot(bn.y);
        let unaligned = bh * t * t / 2.0;
        // Earth rate on: the tilt turns (ψ̇ = −ω_ie × ψ) and the vertical velocity error
        // b_U·t couples in by Coriolis; first-order bounds (module docs):
        // δx ≤ Ω·(|b_h| + 2·cos φ·|b_U|)·t³/6, with 5 % for the neglected higher orders.
        let cfg = NavConfig::at(KYIV);
        let s = run_still(cfg, tilted(), 20.0, t, |_| b);
        let lat = KYIV.lat_deg.to_radians();
        let bound = EARTH_RATE_RAD_S * (bh + 2.0 * lat.cos() * bn.z.abs()) * t.powi(3) / 6.0 * 1.05;
        assert!(
            s.whole.horizontal_position_m <= bound,
            "{} > {bound}",
            s.whole.horizontal_position_m
        );
        assert!(bound < unaligned / 100.0, "{bound} vs {unaligned}");
        eprintln!(
            "levelling: 1 mg per axis, 60 s still: {:.3e} m without Earth rate, {:.4} m with (bound {bound:.4} m); unaligned b·t²/2 = {unaligned:.2} m",
            s0, s.whole.horizontal_position_m
        );
    }

    #[test]
    fn bias_step_after_alignment_gives_the_schuler_response() {
        // North bias step b after alignment, Earth rate off (the textbook loop), height
        // held by the baro loop (unaided, the vertical channel's divergence would change
        // R + h by percents within two periods); 1 Hz samples and navigation, two periods.
        let mut cfg = NavConfig::at(KYIV);
        cfg.earth_rate = false;
        cfg.vertical = Vertical::Baro {
            time_constant_s: 100.0,
        };
        cfg.nav_rate_hz = 1.0;
        cfg.alignment_s = 10.0;
        cfg.trace_every_s = Some(1.0);
        let b = 1e-3 * 9.80665;
        let lat = KYIV.lat_deg.to_radians();
        let g = gravity_mps2(GravityModel::Paper, KYIV.lat_deg, 0.0).unwrap();
        let r = meridian_radius_m(lat);
        let ws = (g / r).sqrt();
        let period = schuler_period_s(r, g);
        assert!((period / 60.0 - 84.4).abs() < 0.844, "{}", period / 60.0);
        let o = Orientation::default();
        let s = run_still(cfg, o, 1.0, 2.0 * period, |t| {
            if t >= 0.0 {
                Vector3::new(0.0, b, 0.0)
            } else {
                Vector3::zeros()
            }
        });
        let peak = 2.0 * b / (ws * ws);
        let mut worst: f64 = 0.0;
        let mut t_max = 0.0;
        let mut x_max = f64::MIN;
        for p in &s.trace {
            let want = b / (ws * ws) * (1.0 - (ws * p.t_s).cos());
            worst = worst.max((p.position_en_m[1] - want).abs());
            if p.t_s < period && p.position_en_m[1] > x_max {
                x_max = p.position_en_m[1];
                t_max = p.t_s;
            }
        }
        eprintln!(
            "Schuler: period {:.2} min; first peak at {:.2} min, {:.2} m (model {:.2} m); worst deviation {:.3} % of the peak over two periods",
            period / 60.0,
            2.0 * t_max / 60.0,
            x_max,
            peak,
            100.0 * worst / peak
        );
        // Within 1 % of the peak excursion everywhere over two periods.
        assert!(worst < 0.01 * peak, "worst {worst} vs peak {peak}");
        // The first maximum at half a period: the period within 1 % (1 s trace spacing
        // is 0.02 % of it).
        assert!(
            (2.0 * t_max / period - 1.0).abs() < 0.01,
            "{t_max} vs {period}"
        );
        assert!((x_max / peak - 1.0).abs() < 0.01);
    }

    #[test]
    fn a_levelled_bias_leaks_in_through_earth_rate() {
        // A constant east bias b absorbed by levelling into the tilt ψ_N = b/g; Earth rate
        // turns ψ_h at Ω·sin φ, a horizontal force error growing as F = b·Ω·sin φ·t, which
        // the Schuler loop follows: δx ≈ (b·Ω·sin φ/ω_s²)·(t − sin(ω_s t)/ω_s) (the ramp
        // response). Neglected: the Foucault turn of the error (Ω·sin φ·t = 0.2 rad at 1 h,
        // cos = 0.98) and second-order terms — so 5 %.
        let mut cfg = NavConfig::at(KYIV);
        cfg.vertical = Vertical::Baro {
            time_constant_s: 100.0,
        };
        cfg.nav_rate_hz = 1.0;
        cfg.alignment_s = 10.0;
        let b = 1e-3 * 9.80665;
        let t = 3600.0;
        let s = run_still(cfg, Orientation::default(), 1.0, t, |_| {
            Vector3::new(b, 0.0, 0.0)
        });
        let lat = KYIV.lat_deg.to_radians();
        let g = gravity_mps2(GravityModel::Paper, KYIV.lat_deg, 0.0).unwrap();
        let ws = (g / meridian_radius_m(lat)).sqrt();
        let want = b * EARTH_RATE_RAD_S * lat.sin() / (ws * ws) * (t - (ws * t).sin() / ws);
        let got = s.whole.horizontal_position_m;
        eprintln!("Earth-rate leak of a levelled 1 mg bias after 1 h: {got:.1} m (ramp-response model {want:.1} m)");
        assert!((got / want - 1.0).abs() < 0.05, "{got} vs {want}");
    }

    #[test]
    fn vertical_channel_diverges_unaided_and_is_held_by_baro() {
        let b = Vector3::new(0.0, 0.0, 1e-3 * 9.80665);
        let mut cfg = NavConfig::at(KYIV);
        cfg.earth_rate = false;
        cfg.alignment_s = 1.0;
        cfg.nav_rate_hz = 1.0;
        let t = 1800.0;
        // Unaided: δḧ = b + k·δh with k = −∂g/∂h = K_h (paper model), so
        // δh = b/k·(cosh(√k·t) − 1).
        let step = |tm: f64| if tm >= 0.0 { b } else { Vector3::zeros() };
        let s = run_still(cfg, Orientation::default(), 1.0, t, step);
        let k = crate::world::gravity::paper::K_H_PER_S2;
        let want = b.z / k * ((k.sqrt() * t).cosh() - 1.0);
        assert!(
            (s.whole.vertical_m / want - 1.0).abs() < 0.01,
            "{} vs {want}",
            s.whole.vertical_m
        );
        // Baro-aided, τ = 100 s: δh → b·τ²/(1 − k·τ²) (steady state of the loop).
        cfg.vertical = Vertical::Baro {
            time_constant_s: 100.0,
        };
        let s = run_still(cfg, Orientation::default(), 1.0, t, step);
        let tau: f64 = 100.0;
        let want = b.z * tau * tau / (1.0 - k * tau * tau);
        assert!(
            (s.whole.vertical_m / want - 1.0).abs() < 0.01,
            "{} vs {want}",
            s.whole.vertical_m
        );
    }

    #[test]
    fn refuses_motion_during_alignment_and_bad_settings() {
        let cfg = NavConfig::at(KYIV);
        let turning = |t: f64| Rotation3::from_euler_angles(0.0, 0.0, 0.01 * t);
        assert!(matches!(
            Navigator::new(cfg, 100.0, turning),
            Err(NavError::NotStill(_))
        ));
        let mut c = cfg;
        c.nav_rate_hz = 200.0;
        assert!(Navigator::new(c, 100.0, |_| Rotation3::identity()).is_err());
        let mut c = cfg;
        c.alignment_s = 0.0;
        assert!(Navigator::new(c, 100.0, |_| Rotation3::identity()).is_err());
    }
}
