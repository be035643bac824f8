//! Analysis of simulated or recorded samples — the last stage of the data flow.
//!
//! Allan variance σ²(τ) = ⟨(ȳ_{k+1} − ȳ_k)²⟩/2 of τ-averages ȳ, fitted as
//! σ²(τ) = ν²/(2τ) + F² + K²τ/3 (IEEE Std 952-1997 annex C; NIST SP 1065; a low-pass's
//! tail c₃/τ² beside it where one shapes the record) in [`allan`];
//! calibration a_true = T·K·(a_meas − b) fitted from still poses under gravity so that
//! |a_true| = g (Tedaldi, Pretto & Menegatti, ICRA 2014) in [`calibrate`]; the part-to-part
//! Monte Carlo in [`montecarlo`]; strapdown navigation v̇ = C·f_b − (2ω_ie + ω_en)×v + g_n
//! (Titterton & Weston, *Strapdown Inertial Navigation Technology*, 2nd ed., §3.5) in
//! [`strapdown`]; selection against requirements in [`selection`]. Each `*_report` module
//! holds the command's result as one `serde` value with its renderers.

pub mod allan;
pub mod allan_report;
pub mod calibrate;
pub mod calibrate_report;
pub mod montecarlo;
pub mod montecarlo_report;
pub mod report_request;
pub mod selection;
pub mod selection_page;
pub mod selection_report;
pub mod shard;
pub mod strapdown;

use crate::signal::sim::{Sample, Simulator};
use crate::world::scenario::Scenario;

/// Runs `sim` to its end, calling `each(y, f)` for every output sample y (m/s², per axis)
/// with the true specific force f at its time (m/s², sensor frame) — the loop every
/// analysis that compares output with truth shares. Samples are produced in chunks of
/// 1024; the output does not depend on the chunk size (see [`Simulator::fill`]).
pub(crate) fn for_each_with_truth<S: Scenario>(
    sim: &mut Simulator<S>,
    mut each: impl FnMut(&Sample, nalgebra::Vector3<f64>),
) {
    let mut buf = vec![[0.0; 3]; 1024];
    loop {
        let first = sim.position();
        let got = sim.fill(&mut buf);
        if got == 0 {
            return;
        }
        for (j, y) in buf[..got].iter().enumerate() {
            each(
                y,
                sim.scenario()
                    .specific_force_mps2(sim.time_s(first + j as u64)),
            );
        }
    }
}
