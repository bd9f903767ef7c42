//! Parse, lower and format arbitrary bytes; see `showc_fuzz::parse_lower_fmt`.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Err(e) = showc_fuzz::parse_lower_fmt(data) {
        panic!("{e}");
    }
});
