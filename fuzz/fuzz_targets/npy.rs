//! The recording reader on arbitrary NPY bytes (the magic is prepended): an error or
//! finite, bounded samples.
#![no_main]
use accelsim::io::recording::{read_bytes, ColumnUnit, RateSpec, ReadOptions};
use accelsim::spec::units::MAX_ABS_ACCEL_MPS2;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let mut bytes = b"\x93NUMPY".to_vec();
    bytes.extend_from_slice(data);
    for (columns, rate) in [
        (vec!["1".to_string()], RateSpec::TimeColumn("0".into())),
        (vec!["0".to_string()], RateSpec::Hz(50.0)),
    ] {
        let opts = ReadOptions {
            columns,
            rate,
            unit: ColumnUnit::G,
        };
        if let Ok(r) = read_bytes(&bytes, "fuzz.npy", &opts) {
            assert!(
                r.rate_hz.is_finite() && r.rate_hz > 0.0,
                "rate {}",
                r.rate_hz
            );
            for c in &r.channels {
                assert!(c.samples_mps2.iter().all(|x| x.abs() <= MAX_ABS_ACCEL_MPS2));
            }
        }
    }
});
