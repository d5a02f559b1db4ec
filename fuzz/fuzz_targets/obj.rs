#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| caricature3d_fuzz::obj(data));
