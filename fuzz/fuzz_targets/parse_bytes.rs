//! `rewardc_fuzzgen::targets::parse_bytes` under libFuzzer.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| rewardc_fuzzgen::targets::parse_bytes(data));
