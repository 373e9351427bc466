//! Any bytes as a URDF: the contract of `etalon_tests::contract::urdf_file`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| etalon_tests::contract::urdf_file(data));
