//! Any bytes as a robot file: the contract of `etalon_tests::contract::robot_file`.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| etalon_tests::contract::robot_file(data));
