//! Fuzz target `heal_soup`: see [`qdconvert_fuzz::heal_soup`].
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    qdconvert_fuzz::heal_soup(data);
});
