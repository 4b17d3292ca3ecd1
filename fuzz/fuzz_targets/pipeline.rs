//! Fuzz target `pipeline`: see [`qdconvert_fuzz::pipeline`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    qdconvert_fuzz::pipeline(data);
});
