//! The spec reader on arbitrary text: an error or a spec, never a panic; a spec it accepts
//! derives finite coefficients.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(spec) = accelsim::spec::parse_spec(text, "fuzz.toml") {
        let p =
            accelsim::model::params::derive(&spec, accelsim::model::params::Convention::Datasheet);
        for i in spec.axes.iter() {
            let i = i as usize;
            assert!(
                p.noise_density_mps2_per_rthz[i].is_finite(),
                "noise density not finite"
            );
        }
    }
});
