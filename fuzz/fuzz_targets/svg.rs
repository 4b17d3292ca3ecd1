//! Fuzz target `svg`: see [`qdconvert_fuzz::svg`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    qdconvert_fuzz::svg(data);
});
