//! Any bytes as a camera and target setup: the contract of `etalon_tests::contract::setup_file`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| etalon_tests::contract::setup_file(data));
