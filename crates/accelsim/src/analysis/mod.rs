//! Analysis of simulated or recorded samples.

pub mod allan;
pub mod allan_report;
pub mod calibrate;
pub mod calibrate_report;
pub mod montecarlo;
pub mod montecarlo_report;
pub mod selection;
pub mod selection_report;
pub mod shard;
pub mod strapdown;
