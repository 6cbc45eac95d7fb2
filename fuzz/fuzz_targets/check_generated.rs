//! `rewardc_fuzzgen::targets::check_generated` under libFuzzer.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| rewardc_fuzzgen::targets::check_generated(data));
