//! The numeric-table reader of continuous streams: any bytes give a table or an error.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(t) = latentbn::table::parse_numeric(text, "fuzz.csv") {
            assert_eq!(t.values.ncols(), t.columns.len());
            assert!(t.values.nrows() > 0);
        }
    }
});
