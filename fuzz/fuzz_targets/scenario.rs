//! The scenario reader on arbitrary text: an error or a motion whose specific force is
//! finite, never a panic.
#![no_main]
use accelsim::world::scenario::Scenario;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // A trajectory segment names a file to read: keep the fuzzer away from devices.
    if text.contains("/dev") || text.contains("/proc") || text.contains("/sys") {
        return;
    }
    if let Ok(m) = accelsim::world::scenario_file::parse_scenario(
        text,
        "/nonexistent-accelsim-fuzz/s.toml",
        9.81,
    ) {
        let d = m.duration_s();
        assert!(d.is_finite() && d > 0.0, "duration {d}");
        for k in 0..=8 {
            let f = m.specific_force_mps2(d * k as f64 / 8.0);
            assert!(
                f.iter().all(|x| x.is_finite()),
                "specific force {f:?} at {k}/8"
            );
        }
    }
});
