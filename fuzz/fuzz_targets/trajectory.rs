//! The trajectory CSV reader on arbitrary text: an error or finite, bounded samples.
#![no_main]
use accelsim::spec::units::MAX_ABS_ACCEL_MPS2;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(t) = accelsim::world::scenario_file::parse_trajectory(text, "fuzz.csv", 9.81) {
        assert!(t.t_s.len() >= 2 && t.t_s.len() == t.f_mps2.len());
        assert!(
            t.t_s.windows(2).all(|w| w[1] > w[0]),
            "times not increasing"
        );
        assert!(
            t.f_mps2.iter().all(|f| f.norm() <= MAX_ABS_ACCEL_MPS2),
            "unbounded force"
        );
    }
});
