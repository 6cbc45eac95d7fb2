//! `rewardc_fuzzgen::targets::jit_vs_interp` under libFuzzer.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| rewardc_fuzzgen::targets::jit_vs_interp(data));
