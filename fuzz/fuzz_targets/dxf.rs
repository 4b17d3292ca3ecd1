//! Fuzz target `dxf`: see [`qdconvert_fuzz::dxf`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    qdconvert_fuzz::dxf(data);
});
