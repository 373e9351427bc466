//! Any bytes as a measurement file: the contract of `etalon_tests::contract::data_file`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| etalon_tests::contract::data_file(data));
