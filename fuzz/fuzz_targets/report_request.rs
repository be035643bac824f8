//! The requirements-file reader of `accelsim report` on arbitrary text: an error, or a
//! request within the ranges its module documents, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(r) =
        accelsim::analysis::report_request::parse_request(text, "/nonexistent-accelsim-fuzz/r.toml")
    {
        assert!(
            !r.parts.is_empty()
                && r.parts.len() <= accelsim::analysis::report_request::MAX_CANDIDATES
        );
        assert!((1..=accelsim::analysis::report_request::MAX_MEMBERS).contains(&r.members));
        assert!((1..=r.parts.len()).contains(&r.finalists));
        assert!(r.percentile > 0.0 && r.percentile < 100.0);
        assert!(r.allan_duration_s > 0.0 && r.allan_duration_s.is_finite());
        assert!(r.position_error.is_some() || r.velocity_error.is_some() || r.tilt.is_some());
    }
});
