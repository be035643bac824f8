//! The physical world the part sits in: local gravity, scenarios and motion.
//!
//! The true input is the specific force in the sensor frame, f_b = Rᵀ·(a_n − g_n), with
//! g_n = (0, 0, −g) in east-north-up and R the sensor → local attitude. [`gravity`] gives g
//! at a site (the paper's formula; GRS80/WGS84 normal gravity, Somigliana's closed form
//! with the free-air term, NIMA TR8350.2); [`motion`] and [`scenario`] the motion over
//! time; [`scenario_file`] reads scenario TOML and trajectory CSVs.

pub mod gravity;
pub mod motion;
pub mod scenario;
pub mod scenario_file;
