//! The discrete-data reader (state names and soft cells): any bytes give data or an error, and
//! counting any family of the data works.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(d) = latentbn::bn::DiscreteData::parse_csv(text, "fuzz.csv") {
            let n = d.vars.len();
            let parents: Vec<usize> = (1..n.min(3)).collect();
            let counts = d.family_counts(0, &parents);
            assert!(counts.iter().all(|c| c.is_finite() && *c >= 0.0));
        }
    }
});
