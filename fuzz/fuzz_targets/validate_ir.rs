//! `rewardc_fuzzgen::targets::validate_ir` under libFuzzer.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| rewardc_fuzzgen::targets::validate_ir(data));
