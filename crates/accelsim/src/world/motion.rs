//! Motion scenarios: a sequence of segments (still, rotation, sinusoidal and random
//! vibration, imported trajectory), and generators for calibration tumbles.
//!
//! Frames as in [`crate::world::scenario`]: local level frame east-north-up, gravity
//! g_n = (0, 0, −g); the sensor attitude R(t) maps sensor to local axes. The specific
//! force in the sensor frame is
//!
//! ```text
//! f_b(t) = R(t)ᵀ · (a_n(t) − g_n) = R(t)ᵀ · (a_n(t) + (0, 0, g))
//! ```
//!
//! * **Still**: R constant, a_n = 0.
//! * **Rotation** at rate ω about a unit axis u fixed in the sensor frame, starting from
//!   the attitude the previous segment ended in: R(t) = R₀ · Rot(u, ω·t). A sensor at lever
//!   arm r (sensor frame, from the rotation centre) also feels the centripetal
//!   acceleration ω_b × (ω_b × r), ω_b = ω·u (constant rate: no tangential term).
//! * **Sinusoidal vibration** along a sensor axis: f_b += A·sin(2π·f·t + φ)·u.
//! * **Random vibration** from a one-sided acceleration PSD given as breakpoints (g²/Hz,
//!   log–log interpolated, as vibration specifications are written): a sum of N sinusoids
//!   at log-spaced frequencies f_k with amplitudes √(2·S(f_k)·Δf_k) and phases drawn from
//!   the seed, so its variance is ∫S df (the grms of the profile).
//! * **Trajectory**: specific force in the sensor frame at given times, linearly
//!   interpolated (see [`Trajectory`]).

use nalgebra::{Rotation3, Unit, Vector3};
use rand::Rng;
use rand_distr::{Distribution, Uniform};

use crate::stream::{stream, Process};
use crate::world::scenario::{Orientation, Scenario};

/// A motion segment.
#[derive(Debug, Clone, PartialEq)]
pub enum Segment {
    /// Hold an attitude.
    Still {
        /// Attitude (None: the attitude the previous segment ended in).
        orientation: Option<Orientation>,
        /// Duration, s.
        duration_s: f64,
    },
    /// Rotate at a constant rate about an axis fixed in the sensor frame.
    Rotate {
        /// Unit axis, sensor frame.
        axis: Unit<Vector3<f64>>,
        /// Rate, rad/s.
        rate_rad_s: f64,
        /// Duration, s.
        duration_s: f64,
        /// Lever arm from the rotation centre to the sensor, sensor frame, m.
        lever_arm_m: Vector3<f64>,
    },
    /// Sinusoidal vibration along a sensor-frame axis, on top of the held attitude.
    Sine {
        /// Unit axis, sensor frame.
        axis: Unit<Vector3<f64>>,
        /// Amplitude, m/s².
        amplitude_mps2: f64,
        /// Frequency, Hz.
        frequency_hz: f64,
        /// Phase, rad.
        phase_rad: f64,
        /// Duration, s.
        duration_s: f64,
    },
    /// Random vibration along a sensor-frame axis from a PSD, on top of the held attitude.
    Random {
        /// Unit axis, sensor frame.
        axis: Unit<Vector3<f64>>,
        /// The sinusoids: (frequency Hz, amplitude m/s², phase rad).
        tones: Vec<(f64, f64, f64)>,
        /// Duration, s.
        duration_s: f64,
    },
    /// Imported specific force, sensor frame.
    Trajectory(Trajectory),
}

/// Why a scenario was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MotionError {
    /// A duration not positive and finite.
    #[error("segment {index}: duration {duration_s} s must be a positive finite number")]
    Duration {
        /// Segment number (1-based).
        index: usize,
        /// The duration.
        duration_s: f64,
    },
    /// An axis of zero length or not finite.
    #[error("segment {0}: the axis must be a non-zero finite vector")]
    Axis(usize),
    /// A PSD that cannot be used.
    #[error("random vibration: {0}")]
    Psd(String),
    /// No segments.
    #[error("a scenario needs at least one segment")]
    Empty,
    /// Bad trajectory.
    #[error("{file}:{line}: {message}")]
    Trajectory {
        /// File.
        file: String,
        /// 1-based line.
        line: usize,
        /// What is wrong.
        message: String,
    },
}

/// A random-vibration tone set from PSD breakpoints (Hz, (m/s²)²/Hz), log–log
/// interpolated, `n` log-spaced tones, phases from `seed`.
pub fn random_tones(
    psd: &[(f64, f64)],
    n: usize,
    seed: u64,
) -> Result<Vec<(f64, f64, f64)>, MotionError> {
    if psd.len() < 2 {
        return Err(MotionError::Psd(
            "give at least two breakpoints (frequency, level)".into(),
        ));
    }
    for w in psd.windows(2) {
        if w[1].0 <= w[0].0 || w[1].0.is_nan() {
            return Err(MotionError::Psd(format!(
                "breakpoint frequencies must increase ({} Hz then {} Hz)",
                w[0].0, w[1].0
            )));
        }
    }
    if psd
        .iter()
        .any(|p| !(p.0 > 0.0 && p.0.is_finite() && p.1 > 0.0 && p.1.is_finite()))
    {
        return Err(MotionError::Psd(
            "frequencies and levels must be positive and finite".into(),
        ));
    }
    let (f_lo, f_hi) = (psd[0].0, psd[psd.len() - 1].0);
    let level = |f: f64| {
        let i = psd.partition_point(|p| p.0 <= f).clamp(1, psd.len() - 1);
        let (f0, s0) = psd[i - 1];
        let (f1, s1) = psd[i];
        (s0.ln() + (s1.ln() - s0.ln()) * (f.ln() - f0.ln()) / (f1.ln() - f0.ln())).exp()
    };
    let mut rng = stream(seed, 0, 0, Process::Vibration);
    let phase = Uniform::new(0.0, std::f64::consts::TAU).expect("finite");
    let r = (f_hi / f_lo).powf(1.0 / n as f64);
    Ok((0..n)
        .map(|k| {
            // Tone at the log-centre of its band [f_lo·r^k, f_lo·r^(k+1)].
            let (a, b) = (f_lo * r.powi(k as i32), f_lo * r.powi(k as i32 + 1));
            let f = (a * b).sqrt();
            let amp = (2.0 * level(f) * (b - a)).sqrt();
            let _ = rng.next_u64(); // keep one draw per tone reserved for future use
            (f, amp, phase.sample(&mut rng))
        })
        .collect())
}

/// Specific force samples in the sensor frame at increasing times, linearly interpolated
/// (held beyond the ends).
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// Times, s, strictly increasing, starting at 0.
    pub t_s: Vec<f64>,
    /// Specific force, sensor frame, m/s².
    pub f_mps2: Vec<Vector3<f64>>,
}

impl Trajectory {
    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        self.t_s.last().copied().unwrap_or(0.0)
    }

    fn at(&self, t: f64) -> Vector3<f64> {
        let i = self.t_s.partition_point(|x| *x <= t);
        if i == 0 {
            return self.f_mps2[0];
        }
        if i == self.t_s.len() {
            return self.f_mps2[i - 1];
        }
        let (t0, t1) = (self.t_s[i - 1], self.t_s[i]);
        let w = (t - t0) / (t1 - t0);
        self.f_mps2[i - 1] * (1.0 - w) + self.f_mps2[i] * w
    }
}

#[derive(Debug, Clone, PartialEq)]
struct Placed {
    start_s: f64,
    end_s: f64,
    /// Attitude at the segment start.
    r0: Rotation3<f64>,
    /// Gravity's specific force at the segment start, sensor frame: v₀ = R₀ᵀ·(0, 0, g).
    v0: Vector3<f64>,
    segment: Segment,
}

/// A scenario made of segments, under local gravity g.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    placed: Vec<Placed>,
    gravity_mps2: f64,
    /// The segment the last query fell in (samples come in time order, so the next one
    /// almost always falls in the same segment: no search).
    last: Hint,
}

/// A segment index remembered between queries (atomic so that a `Motion` can be shared
/// between threads; each simulator owns its own clone).
#[derive(Debug, Default)]
struct Hint(std::sync::atomic::AtomicUsize);

impl Hint {
    fn get(&self) -> usize {
        self.0.load(std::sync::atomic::Ordering::Relaxed)
    }
    fn set(&self, v: usize) {
        self.0.store(v, std::sync::atomic::Ordering::Relaxed)
    }
}

impl Clone for Hint {
    fn clone(&self) -> Self {
        Hint(std::sync::atomic::AtomicUsize::new(self.get()))
    }
}

impl PartialEq for Hint {
    fn eq(&self, _: &Self) -> bool {
        true // a cache, not part of the value
    }
}

impl Motion {
    /// Lays the segments end to end from t = 0 under gravity `gravity_mps2`, starting level.
    pub fn new(segments: Vec<Segment>, gravity_mps2: f64) -> Result<Motion, MotionError> {
        if segments.is_empty() {
            return Err(MotionError::Empty);
        }
        let mut placed = Vec::with_capacity(segments.len());
        let mut t = 0.0;
        let mut r = Rotation3::identity();
        for (k, seg) in segments.into_iter().enumerate() {
            let d = match &seg {
                Segment::Still { duration_s, .. }
                | Segment::Rotate { duration_s, .. }
                | Segment::Sine { duration_s, .. }
                | Segment::Random { duration_s, .. } => *duration_s,
                Segment::Trajectory(tr) => tr.duration_s(),
            };
            if !(d.is_finite() && d > 0.0) {
                return Err(MotionError::Duration {
                    index: k + 1,
                    duration_s: d,
                });
            }
            if let Segment::Still {
                orientation: Some(o),
                ..
            } = &seg
            {
                r = o.rotation();
            }
            let r0 = r;
            if let Segment::Rotate {
                axis, rate_rad_s, ..
            } = &seg
            {
                r *= Rotation3::from_axis_angle(axis, rate_rad_s * d);
            }
            placed.push(Placed {
                start_s: t,
                end_s: t + d,
                r0,
                v0: r0.inverse() * Vector3::new(0.0, 0.0, gravity_mps2),
                segment: seg,
            });
            t += d;
        }
        Ok(Motion {
            placed,
            gravity_mps2,
            last: Hint::default(),
        })
    }

    /// Total duration, s.
    pub fn duration_s(&self) -> f64 {
        self.placed.last().map_or(0.0, |p| p.end_s)
    }

    /// The highest frequency of the motion's specific force, Hz (0 for a still sensor): a
    /// sine's frequency, a random segment's highest tone, a rotation's rate/2π (the rate at
    /// which gravity turns through the sensor frame, and its centripetal term is constant),
    /// a trajectory's half rate at its shortest step (what its linear interpolation can
    /// carry). What a sample rate must resolve for the output filter's response to the
    /// motion to be right (the filter sees the force held over each sample interval:
    /// docs/MODEL.md, "Filter").
    pub fn highest_frequency_hz(&self) -> f64 {
        self.placed
            .iter()
            .map(|p| match &p.segment {
                Segment::Still { .. } => 0.0,
                Segment::Rotate { rate_rad_s, .. } => rate_rad_s.abs() / std::f64::consts::TAU,
                Segment::Sine { frequency_hz, .. } => *frequency_hz,
                Segment::Random { tones, .. } => tones.iter().map(|t| t.0).fold(0.0, f64::max),
                Segment::Trajectory(tr) => {
                    let step = tr
                        .t_s
                        .windows(2)
                        .map(|w| w[1] - w[0])
                        .fold(f64::INFINITY, f64::min);
                    if step.is_finite() && step > 0.0 {
                        0.5 / step
                    } else {
                        0.0
                    }
                }
            })
            .fold(0.0, f64::max)
    }

    /// Local gravity, m/s².
    pub fn gravity_mps2(&self) -> f64 {
        self.gravity_mps2
    }

    /// The sensor attitude R(t) (sensor to local level) at `t_s`: the segment's start
    /// attitude, turned by ω·τ in a rotation segment (held beyond the end).
    pub fn attitude(&self, t_s: f64) -> Rotation3<f64> {
        let i = self
            .placed
            .partition_point(|p| p.end_s <= t_s)
            .min(self.placed.len() - 1);
        let p = &self.placed[i];
        match &p.segment {
            Segment::Rotate {
                axis, rate_rad_s, ..
            } => {
                let tau = (t_s.min(p.end_s) - p.start_s).max(0.0);
                p.r0 * Rotation3::from_axis_angle(axis, rate_rad_s * tau)
            }
            _ => p.r0,
        }
    }

    /// (start s, end s) of each segment, and whether it is still (for calibration truth).
    pub fn spans(&self) -> Vec<(f64, f64, bool)> {
        self.placed
            .iter()
            .map(|p| {
                (
                    p.start_s,
                    p.end_s,
                    matches!(p.segment, Segment::Still { .. }),
                )
            })
            .collect()
    }
}

impl Scenario for Motion {
    fn specific_force_mps2(&self, t_s: f64) -> Vector3<f64> {
        let c = self.last.get();
        let i =
            if c < self.placed.len() && self.placed[c].start_s <= t_s && t_s < self.placed[c].end_s
            {
                c
            } else {
                let i = self
                    .placed
                    .partition_point(|p| p.end_s <= t_s)
                    .min(self.placed.len() - 1);
                self.last.set(i);
                i
            };
        let p = &self.placed[i];
        let tau = (t_s - p.start_s).max(0.0);
        match &p.segment {
            Segment::Still { .. } => p.v0,
            Segment::Rotate {
                axis,
                rate_rad_s,
                lever_arm_m,
                ..
            } => {
                // f_b = Rot(u, ωτ)ᵀ·v₀ = Rot(u, −ωτ)·v₀ (Rodrigues).
                let (sin, cos) = (rate_rad_s * tau).sin_cos();
                let u = axis.into_inner();
                let v = p.v0;
                let w = u * *rate_rad_s;
                v * cos - u.cross(&v) * sin
                    + u * (u.dot(&v) * (1.0 - cos))
                    + w.cross(&w.cross(lever_arm_m))
            }
            Segment::Sine {
                axis,
                amplitude_mps2,
                frequency_hz,
                phase_rad,
                ..
            } => {
                p.v0 + axis.into_inner()
                    * (amplitude_mps2
                        * (std::f64::consts::TAU * frequency_hz * tau + phase_rad).sin())
            }
            Segment::Random { axis, tones, .. } => {
                let a: f64 = tones
                    .iter()
                    .map(|(f, amp, ph)| amp * (std::f64::consts::TAU * f * tau + ph).sin())
                    .sum();
                p.v0 + axis.into_inner() * a
            }
            Segment::Trajectory(tr) => tr.at(tau),
        }
    }
}

/// The attitude whose "up" (the direction of +g specific force) is the unit vector `d` in
/// the sensor frame: θ = −asin(d_x), φ = atan2(d_y, d_z), ψ = `yaw_deg`.
pub fn orientation_with_up(d: &Vector3<f64>, yaw_deg: f64) -> Orientation {
    let d = d.normalize();
    Orientation {
        roll_deg: d.y.atan2(d.z).to_degrees(),
        pitch_deg: (-d.x).clamp(-1.0, 1.0).asin().to_degrees(),
        yaw_deg,
    }
}

/// The attitude after `segments` laid end to end from level (as [`Motion::new`] places
/// them: a still with an orientation sets it, a rotation turns it, other kinds keep it).
pub fn attitude_after(segments: &[Segment]) -> Rotation3<f64> {
    let mut r = Rotation3::identity();
    for seg in segments {
        match seg {
            Segment::Still {
                orientation: Some(o),
                ..
            } => r = o.rotation(),
            Segment::Rotate {
                axis,
                rate_rad_s,
                duration_s,
                ..
            } => r *= Rotation3::from_axis_angle(axis, rate_rad_s * duration_s),
            _ => {}
        }
    }
    r
}

/// The constant-rate rotation from attitude `from` to `to` over `move_s` (None if they
/// coincide or `move_s` is 0).
pub fn move_between(from: &Rotation3<f64>, to: &Rotation3<f64>, move_s: f64) -> Option<Segment> {
    if move_s <= 0.0 {
        return None;
    }
    let rel = from.inverse() * to;
    let (axis, angle) = nalgebra::UnitQuaternion::from_rotation_matrix(&rel).axis_angle()?;
    (angle > 1e-12).then_some(Segment::Rotate {
        axis,
        rate_rad_s: angle / move_s,
        duration_s: move_s,
        lever_arm_m: Vector3::zeros(),
    })
}

/// Segments that hold each pose for `hold_s` and move between successive poses by a
/// constant-rate rotation (the shortest rotation between the attitudes) over `move_s`.
pub fn pose_sequence(poses: &[Orientation], hold_s: f64, move_s: f64) -> Vec<Segment> {
    let mut out = Vec::new();
    for (k, pose) in poses.iter().enumerate() {
        out.push(Segment::Still {
            orientation: Some(*pose),
            duration_s: hold_s,
        });
        if let Some(next) = poses.get(k + 1) {
            if move_s > 0.0 {
                let rel = pose.rotation().inverse() * next.rotation();
                // Through a quaternion: a rotation matrix's axis is ill-defined at exactly 180°.
                if let Some((axis, angle)) =
                    nalgebra::UnitQuaternion::from_rotation_matrix(&rel).axis_angle()
                {
                    out.push(Segment::Rotate {
                        axis,
                        rate_rad_s: angle / move_s,
                        duration_s: move_s,
                        lever_arm_m: Vector3::zeros(),
                    });
                }
            }
        }
    }
    out
}

/// The six-position test: +z, −z, +x, −x, +y, −y up, each held `hold_s`, moves of `move_s`.
pub fn six_position(hold_s: f64, move_s: f64, gravity_mps2: f64) -> Result<Motion, MotionError> {
    Motion::new(
        pose_sequence(&six_position_poses(), hold_s, move_s),
        gravity_mps2,
    )
}

/// The six poses of [`six_position`].
pub fn six_position_poses() -> Vec<Orientation> {
    let ups = [
        Vector3::z(),
        -Vector3::z(),
        Vector3::x(),
        -Vector3::x(),
        Vector3::y(),
        -Vector3::y(),
    ];
    ups.iter().map(|u| orientation_with_up(u, 0.0)).collect()
}

/// An N-pose tumble: "up" directions on a Fibonacci sphere (well spread, deterministic),
/// yaw drawn from `seed`, each held `hold_s`, moves of `move_s` between them.
pub fn tumble(
    n_poses: usize,
    hold_s: f64,
    move_s: f64,
    seed: u64,
    gravity_mps2: f64,
) -> Result<Motion, MotionError> {
    Motion::new(
        pose_sequence(&tumble_poses(n_poses, seed), hold_s, move_s),
        gravity_mps2,
    )
}

/// The poses of [`tumble`].
pub fn tumble_poses(n_poses: usize, seed: u64) -> Vec<Orientation> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut rng = stream(seed, 0, 0, Process::Vibration);
    let yaw = Uniform::new(-180.0, 180.0).expect("finite");
    (0..n_poses)
        .map(|k| {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / n_poses as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * k as f64;
            orientation_with_up(
                &Vector3::new(r * a.cos(), r * a.sin(), z),
                yaw.sample(&mut rng),
            )
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const G: f64 = 9.81;

    #[test]
    fn six_position_holds_plus_minus_g_on_each_axis() {
        let m = six_position(2.0, 1.0, G).unwrap();
        let still: Vec<(f64, f64)> = m
            .spans()
            .into_iter()
            .filter(|s| s.2)
            .map(|s| (s.0, s.1))
            .collect();
        assert_eq!(still.len(), 6);
        let want = [
            Vector3::z(),
            -Vector3::z(),
            Vector3::x(),
            -Vector3::x(),
            Vector3::y(),
            -Vector3::y(),
        ];
        for ((a, b), w) in still.iter().zip(want) {
            let f = m.specific_force_mps2(0.5 * (a + b));
            assert!((f - w * G).norm() < 1e-9, "{f:?} vs {w:?}");
        }
    }

    #[test]
    fn attitude_maps_gravity_to_the_specific_force() {
        // f_b = R(t)ᵀ·(0, 0, g) for every segment without vibration.
        let m = six_position(2.0, 1.0, 9.81).unwrap();
        for k in 0..170 {
            let t = k as f64 * 0.1;
            let f = m.attitude(t).inverse() * Vector3::new(0.0, 0.0, 9.81);
            assert!((f - m.specific_force_mps2(t)).norm() < 1e-9, "t = {t}");
        }
    }

    #[test]
    fn rotation_ends_at_the_next_pose_and_keeps_the_norm() {
        let m = tumble(12, 1.0, 2.0, 7, G).unwrap();
        let spans = m.spans();
        for w in spans.windows(3) {
            if !w[1].2 {
                // the end of a move equals the next hold's specific force
                let end = m.specific_force_mps2(w[1].1 - 1e-9);
                let next = m.specific_force_mps2(w[2].0 + 1e-6);
                assert!((end - next).norm() < 1e-6 * G);
            }
        }
        for k in 0..500 {
            let t = m.duration_s() * k as f64 / 500.0;
            assert!((m.specific_force_mps2(t).norm() - G).abs() < 1e-9);
        }
    }

    #[test]
    fn lever_arm_adds_centripetal_acceleration() {
        // 2 rad/s about z, sensor 0.5 m out along x: ω²r = 2 m/s² toward the centre (−x).
        let seg = Segment::Rotate {
            axis: Vector3::z_axis(),
            rate_rad_s: 2.0,
            duration_s: 1.0,
            lever_arm_m: Vector3::new(0.5, 0.0, 0.0),
        };
        let m = Motion::new(vec![seg], G).unwrap();
        let f = m.specific_force_mps2(0.3);
        assert!((f - Vector3::new(-2.0, 0.0, G)).norm() < 1e-12);
    }

    #[test]
    fn random_vibration_has_the_profile_grms() {
        // Flat 0.01 g²/Hz from 20 to 2000 Hz: grms² = 0.01·1980 = 19.8 g².
        let g2 = 9.80665f64.powi(2);
        let tones = random_tones(&[(20.0, 0.01 * g2), (2000.0, 0.01 * g2)], 400, 1).unwrap();
        let var: f64 = tones.iter().map(|t| t.1 * t.1 / 2.0).sum();
        assert!((var / (19.8 * g2) - 1.0).abs() < 1e-9);
        assert!(random_tones(&[(20.0, 1.0)], 10, 1).is_err());
        assert!(random_tones(&[(20.0, 1.0), (10.0, 1.0)], 10, 1).is_err());
    }

    #[test]
    fn bad_durations_are_refused() {
        let seg = Segment::Still {
            orientation: None,
            duration_s: 0.0,
        };
        assert!(matches!(
            Motion::new(vec![seg], G),
            Err(MotionError::Duration { index: 1, .. })
        ));
        assert_eq!(Motion::new(vec![], G), Err(MotionError::Empty));
    }

    proptest! {
        #[test]
        fn up_vector_round_trips(x in -1.0..1.0f64, y in -1.0..1.0f64, z in -1.0..1.0f64, yaw in -180.0..180.0f64) {
            let d = Vector3::new(x, y, z);
            prop_assume!(d.norm() > 0.1);
            let o = orientation_with_up(&d, yaw);
            let f = crate::world::scenario::Still::new(o, 1.0).specific_force_mps2;
            prop_assert!((f - d.normalize()).norm() < 1e-9);
        }
    }
}
