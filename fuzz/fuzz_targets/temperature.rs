//! The temperature CSV reader on arbitrary text: an error or a table of finite, increasing
//! times and temperatures in the valid range.
#![no_main]
use accelsim::signal::chain::{Temperature, MAX_TEMPERATURE_C, MIN_TEMPERATURE_C};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(t) = Temperature::from_csv(text, "fuzz.csv") {
        let Temperature::Table(p) = &t else {
            panic!("from_csv gave a non-table");
        };
        assert!(!p.is_empty());
        assert!(
            p.windows(2).all(|w| w[1].0 > w[0].0),
            "times not increasing"
        );
        assert!(p
            .iter()
            .all(|x| x.0.is_finite() && (MIN_TEMPERATURE_C..=MAX_TEMPERATURE_C).contains(&x.1)));
        assert!(t.at(p[0].0 + 0.5).is_finite());
    }
});
