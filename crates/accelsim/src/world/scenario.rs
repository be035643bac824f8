//! Scenarios: the true specific force in the sensor frame over time.
//!
//! Output is **specific force** f = a − g along the sensor axes: a still sensor with its
//! z axis up reads +1 local g on z (DESIGN.md, conventions).
//!
//! Orientation is given as roll φ, pitch θ, yaw ψ (degrees), the aerospace z-y-x sequence:
//! the sensor-to-local-level rotation is R = R_z(ψ)·R_y(θ)·R_x(φ) with the local frame's
//! z axis up (east-north-up). Still, the specific force in the local frame is (0, 0, +g),
//! so in the sensor frame
//!
//! ```text
//! f_b = Rᵀ · (0, 0, g) = g · (−sin θ, sin φ·cos θ, cos φ·cos θ)
//! ```

use nalgebra::{Rotation3, Vector3};

pub use crate::world::motion::{six_position, tumble, Motion, Segment};

/// Roll, pitch, yaw in degrees (z-y-x sequence).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Orientation {
    /// Roll about x, degrees.
    pub roll_deg: f64,
    /// Pitch about y, degrees.
    pub pitch_deg: f64,
    /// Yaw about z, degrees.
    pub yaw_deg: f64,
}

impl Orientation {
    /// Sensor-to-local-level rotation R = R_z(ψ)·R_y(θ)·R_x(φ).
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_euler_angles(
            self.roll_deg.to_radians(),
            self.pitch_deg.to_radians(),
            self.yaw_deg.to_radians(),
        )
    }
}

/// A source of true specific force in the sensor frame.
pub trait Scenario {
    /// Specific force at time `t_s`, m/s², sensor frame.
    fn specific_force_mps2(&self, t_s: f64) -> Vector3<f64>;

    /// The specific force when it is the same at every instant of the run, m/s² (`None`,
    /// the default, when it may change). The engine then evaluates the force's part of the
    /// sensor equation once per call, not once per sample (the same values: the same
    /// operations in the same order, done once).
    fn constant_specific_force_mps2(&self) -> Option<Vector3<f64>> {
        None
    }
}

/// A sensor lying still at an orientation under local gravity `gravity_mps2`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Still {
    /// Specific force in the sensor frame, m/s² (constant).
    pub specific_force_mps2: Vector3<f64>,
}

impl Still {
    /// Still at `orientation` under local gravity of magnitude `gravity_mps2`.
    pub fn new(orientation: Orientation, gravity_mps2: f64) -> Still {
        let f_level = Vector3::new(0.0, 0.0, gravity_mps2);
        Still {
            specific_force_mps2: orientation.rotation().inverse() * f_level,
        }
    }
}

impl Scenario for Still {
    #[inline]
    fn specific_force_mps2(&self, _t_s: f64) -> Vector3<f64> {
        self.specific_force_mps2
    }

    #[inline]
    fn constant_specific_force_mps2(&self) -> Option<Vector3<f64>> {
        Some(self.specific_force_mps2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn level_reads_plus_g_on_z() {
        let s = Still::new(Orientation::default(), 9.81);
        assert!((s.specific_force_mps2 - Vector3::new(0.0, 0.0, 9.81)).norm() < 1e-12);
    }

    #[test]
    fn closed_form_matches_rotation() {
        let o = Orientation {
            roll_deg: 20.0,
            pitch_deg: -35.0,
            yaw_deg: 110.0,
        };
        let f = Still::new(o, 1.0).specific_force_mps2;
        let (r, p) = (o.roll_deg.to_radians(), o.pitch_deg.to_radians());
        let want = Vector3::new(-p.sin(), r.sin() * p.cos(), r.cos() * p.cos());
        assert!((f - want).norm() < 1e-12);
    }

    proptest! {
        #[test]
        fn norm_is_invariant_under_orientation(r in -180.0..180.0f64, p in -90.0..90.0f64, y in -180.0..180.0f64, g in 9.7..9.9f64) {
            let f = Still::new(Orientation { roll_deg: r, pitch_deg: p, yaw_deg: y }, g).specific_force_mps2;
            prop_assert!((f.norm() - g).abs() < 1e-12);
        }

        #[test]
        fn yaw_does_not_change_still_specific_force(r in -180.0..180.0f64, p in -90.0..90.0f64, y in -180.0..180.0f64) {
            let a = Still::new(Orientation { roll_deg: r, pitch_deg: p, yaw_deg: y }, 1.0).specific_force_mps2;
            let b = Still::new(Orientation { roll_deg: r, pitch_deg: p, yaw_deg: 0.0 }, 1.0).specific_force_mps2;
            prop_assert!((a - b).norm() < 1e-12);
        }
    }
}
