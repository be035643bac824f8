//! The recording reader on arbitrary CSV text, under each rate and unit option: an error
//! or finite, bounded samples at a positive finite rate.
#![no_main]
use accelsim::io::recording::{read_bytes, ColumnUnit, RateSpec, ReadOptions};
use accelsim::spec::units::MAX_ABS_ACCEL_MPS2;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&sel, body)) = data.split_first() else {
        return;
    };
    // Only text: the NPY layout has its own target.
    if body.starts_with(b"\x93NUMPY") {
        return;
    }
    let rate = match sel % 3 {
        0 => RateSpec::Auto,
        1 => RateSpec::Hz(100.0),
        _ => RateSpec::TimeColumn("t_s".into()),
    };
    let unit = match (sel / 3) % 4 {
        0 => ColumnUnit::FromName,
        1 => ColumnUnit::G,
        2 => ColumnUnit::Mps2,
        _ => ColumnUnit::Counts { per_g: 16384.0 },
    };
    let opts = ReadOptions {
        columns: Vec::new(),
        rate,
        unit,
    };
    if let Ok(r) = read_bytes(body, "fuzz.csv", &opts) {
        assert!(
            r.rate_hz.is_finite() && r.rate_hz > 0.0,
            "rate {}",
            r.rate_hz
        );
        for c in &r.channels {
            assert!(c.samples_mps2.iter().all(|x| x.abs() <= MAX_ABS_ACCEL_MPS2));
        }
    }
});
