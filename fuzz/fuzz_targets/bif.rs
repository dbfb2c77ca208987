//! The BIF reader: any bytes give a valid network or an error; a network read writes and reads
//! back to itself.
#![no_main]
use latentbn::bn::bif::{parse_bif, to_bif};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(net) = parse_bif(text, "fuzz.bif") {
            let back = parse_bif(&to_bif(&net), "again.bif").expect("written BIF reads back");
            assert_eq!(back, net);
        }
    }
});
