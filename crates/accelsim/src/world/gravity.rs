//! Local gravity: the paper's formula, and GRS80 / WGS84 normal gravity.
//!
//! The paper (Gurynenko, section on the input action) uses
//!
//! ```text
//! g = g₀·(1 + β₁·sin²φ − β₂·sin²2φ) − K_h·H
//! g₀ = 9.78 m/s², β₁ = 0.0053024, β₂ = 5.8·10⁻⁶, K_h = 3.086·10⁻⁶ s⁻²
//! ```
//!
//! which at Kyiv (φ = 50.27°, H = 0) gives 9.8106 m/s². (β₁, β₂ are the rounded
//! coefficients of the 1980 International Gravity Formula; 3.086·10⁻⁶ s⁻² is the free-air
//! gradient.)
//!
//! The normal gravity of an ellipsoid in Somigliana's closed form, with the second-order
//! height correction (NIMA TR8350.2, 3rd ed., 2000, eqs. 4-1 and 4-3; Moritz, "Geodetic
//! Reference System 1980", Bull. Géod. 54, 1980):
//!
//! ```text
//! γ(φ)    = γ_e · (1 + k·sin²φ) / √(1 − e²·sin²φ),      k = b·γ_p/(a·γ_e) − 1
//! γ(φ, h) = γ(φ) · [1 − 2/a·(1 + f + m − 2f·sin²φ)·h + 3/a²·h²]
//! ```

/// A gravity model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub enum GravityModel {
    /// The paper's formula (default: it is what the paper's experiment used).
    #[default]
    Paper,
    /// GRS80 normal gravity (Somigliana) with second-order height term.
    Grs80,
    /// WGS84 normal gravity (Somigliana) with second-order height term.
    Wgs84,
}

impl std::str::FromStr for GravityModel {
    type Err = String;
    /// The name used by the CLI and the Python package; the error lists the valid names.
    fn from_str(text: &str) -> Result<Self, String> {
        match text {
            "paper" => Ok(GravityModel::Paper),
            "grs80" => Ok(GravityModel::Grs80),
            "wgs84" => Ok(GravityModel::Wgs84),
            _ => Err("valid are paper, grs80, wgs84".into()),
        }
    }
}

impl GravityModel {
    /// Name as on the command line.
    pub fn name(self) -> &'static str {
        match self {
            GravityModel::Paper => "paper",
            GravityModel::Grs80 => "grs80",
            GravityModel::Wgs84 => "wgs84",
        }
    }
}

/// Constants of the paper's formula.
pub mod paper {
    /// g₀, m/s² (paper: "initial acceleration of gravity").
    pub const G0_MPS2: f64 = 9.78;
    /// β₁ (paper, after GRS 1980 / International Gravity Formula 1980).
    pub const BETA1: f64 = 0.005_302_4;
    /// β₂ (paper).
    pub const BETA2: f64 = 5.8e-6;
    /// K_h, free-air gradient, s⁻² (paper).
    pub const K_H_PER_S2: f64 = 3.086e-6;
}

/// Defining and derived constants of an ellipsoid's normal gravity field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ellipsoid {
    /// Semi-major axis a, m.
    pub a_m: f64,
    /// Flattening f.
    pub f: f64,
    /// Normal gravity at the equator γ_e, m/s².
    pub gamma_e_mps2: f64,
    /// Somigliana constant k = b·γ_p/(a·γ_e) − 1.
    pub k: f64,
    /// First eccentricity squared e² = 2f − f².
    pub e2: f64,
    /// m = ω²a²b/GM.
    pub m: f64,
}

/// GRS80 (Moritz 1980): a = 6378137 m, 1/f = 298.257222101, γ_e = 9.7803267715 m/s²,
/// k = 0.001931851353, e² = 0.00669438002290, m = 0.00344978600308.
pub const GRS80: Ellipsoid = Ellipsoid {
    a_m: 6_378_137.0,
    f: 1.0 / 298.257_222_101,
    gamma_e_mps2: 9.780_326_771_5,
    k: 0.001_931_851_353,
    e2: 0.006_694_380_022_90,
    m: 0.003_449_786_003_08,
};

/// WGS84 (NIMA TR8350.2 tables 3.1–3.3): a = 6378137 m, 1/f = 298.257223563,
/// γ_e = 9.7803253359 m/s², k = 0.00193185265241, e² = 0.00669437999013,
/// m = 0.00344978650684.
pub const WGS84: Ellipsoid = Ellipsoid {
    a_m: 6_378_137.0,
    f: 1.0 / 298.257_223_563,
    gamma_e_mps2: 9.780_325_335_9,
    k: 0.001_931_852_652_41,
    e2: 0.006_694_379_990_13,
    m: 0.003_449_786_506_84,
};

/// Why a gravity query was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GravityError {
    /// Latitude not a number in [−90°, 90°].
    #[error("latitude {0}° is outside −90° … 90°")]
    Latitude(f64),
    /// Height not finite or outside the validity of the normal-gravity series.
    #[error("height {0} m is outside −11000 m … 100000 m (where the height series holds)")]
    Height(f64),
}

/// Local gravity magnitude in m/s² at geodetic latitude `lat_deg` and height `height_m`.
pub fn gravity_mps2(model: GravityModel, lat_deg: f64, height_m: f64) -> Result<f64, GravityError> {
    if !(-90.0..=90.0).contains(&lat_deg) {
        return Err(GravityError::Latitude(lat_deg));
    }
    if !(-11_000.0..=100_000.0).contains(&height_m) {
        return Err(GravityError::Height(height_m));
    }
    let phi = lat_deg.to_radians();
    let s2 = phi.sin().powi(2);
    Ok(match model {
        GravityModel::Paper => {
            let s2_2 = (2.0 * phi).sin().powi(2);
            paper::G0_MPS2 * (1.0 + paper::BETA1 * s2 - paper::BETA2 * s2_2)
                - paper::K_H_PER_S2 * height_m
        }
        GravityModel::Grs80 => somigliana(&GRS80, s2, height_m),
        GravityModel::Wgs84 => somigliana(&WGS84, s2, height_m),
    })
}

fn somigliana(e: &Ellipsoid, s2: f64, h: f64) -> f64 {
    let gamma = e.gamma_e_mps2 * (1.0 + e.k * s2) / (1.0 - e.e2 * s2).sqrt();
    gamma
        * (1.0 - 2.0 / e.a_m * (1.0 + e.f + e.m - 2.0 * e.f * s2) * h
            + 3.0 / (e.a_m * e.a_m) * h * h)
}

/// A named place.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Site {
    /// Geodetic latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees (not used by normal gravity; kept for reports).
    pub lon_deg: f64,
    /// Height, m.
    pub height_m: f64,
}

/// Kyiv as the paper gives it: φ = 50.27°, λ = 30.30°, H = 0 m.
pub const KYIV: Site = Site {
    lat_deg: 50.27,
    lon_deg: 30.30,
    height_m: 0.0,
};

/// The one default site of every command (simulate, montecarlo, compare, calibrate): Kyiv,
/// the source paper's site.
pub const DEFAULT_SITE: Site = KYIV;

/// The default gravity formula with [`DEFAULT_SITE`]: the paper's.
pub const DEFAULT_GRAVITY_MODEL: GravityModel = GravityModel::Paper;

/// How commands name the default site and model.
pub const DEFAULT_SITE_NAME: &str = "Kyiv (50.27° N, 30.30° E, 0 m), paper gravity formula";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_kyiv_is_9_8106() {
        // Paper: 9.8106 m/s² (4 decimals).
        let g = gravity_mps2(GravityModel::Paper, KYIV.lat_deg, 0.0).unwrap();
        assert!((g - 9.8106).abs() < 5e-5, "{g}");
    }

    #[test]
    fn somigliana_equator_and_pole() {
        // At φ = 0 γ = γ_e; at the pole γ_p = γ_e (1 + k)/√(1 − e²) = 9.8321863685 (GRS80).
        assert!(
            (gravity_mps2(GravityModel::Grs80, 0.0, 0.0).unwrap() - 9.780_326_771_5).abs() < 1e-10
        );
        assert!(
            (gravity_mps2(GravityModel::Grs80, 90.0, 0.0).unwrap() - 9.832_186_368_5).abs() < 1e-9
        );
        // WGS84 γ_p = 9.8321849379 (TR8350.2 table 3.3).
        assert!(
            (gravity_mps2(GravityModel::Wgs84, 90.0, 0.0).unwrap() - 9.832_184_937_9).abs() < 1e-9
        );
    }

    #[test]
    fn height_term_is_free_air_gradient() {
        // Near the surface dγ/dh ≈ −3.086e-6 s⁻² at mid latitudes.
        let g0 = gravity_mps2(GravityModel::Wgs84, 45.0, 0.0).unwrap();
        let g1 = gravity_mps2(GravityModel::Wgs84, 45.0, 100.0).unwrap();
        assert!(((g1 - g0) / 100.0 + 3.086e-6).abs() < 0.01e-6);
    }

    #[test]
    fn refuses_bad_inputs() {
        assert!(gravity_mps2(GravityModel::Paper, 91.0, 0.0).is_err());
        assert!(gravity_mps2(GravityModel::Paper, f64::NAN, 0.0).is_err());
        assert!(gravity_mps2(GravityModel::Paper, 0.0, f64::INFINITY).is_err());
    }
}
