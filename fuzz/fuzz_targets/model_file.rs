//! The GP-LVM model-file loader: any bytes give a checked model or an error.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok(m) = latentbn::gplvm::GplvmModel::parse(text, "fuzz.json") {
            m.params.validate().expect("a loaded model is valid");
        }
    }
});
