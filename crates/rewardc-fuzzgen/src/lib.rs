//! Generators and fuzz targets for rewardc.
//!
//! Every target is a function of a byte string that panics when a property
//! fails. The same functions run two ways:
//!
//! - under libFuzzer, from `fuzz/fuzz_targets/*.rs` (`make fuzz`), where
//!   coverage feedback steers the bytes;
//! - as bounded, seeded property tests on stable (`tests/targets.rs`, part
//!   of `cargo test --workspace`), which feed each target [`seeded`] random
//!   bytes and replay every committed crash in `regressions/TARGET/`.
//!
//! The generators read their choices from [`arbitrary::Unstructured`], so
//! the fuzzer's mutations of the bytes become mutations of the program.
//! See `docs/reliability.md`.

pub mod ir;
pub mod source;
pub mod targets;
pub mod values;

pub use arbitrary::{Result, Unstructured};

/// SplitMix64: a small, fast, seedable generator of the stable runs' bytes.
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// `len` random bytes.
    pub fn bytes(&mut self, len: usize) -> Vec<u8> {
        let mut out = Vec::with_capacity(len + 8);
        while out.len() < len {
            out.extend_from_slice(&self.next_u64().to_le_bytes());
        }
        out.truncate(len);
        out
    }
}

/// Runs `target` on `cases` byte strings of up to `max_len` bytes drawn
/// from `seed`. On a failure, prints the seed, the case and the input as
/// hex (save it under `regressions/TARGET/` to keep it) and re-raises.
pub fn seeded(name: &str, target: targets::Target, seed: u64, cases: usize, max_len: usize) {
    let mut rng = SplitMix64::new(seed);
    for case in 0..cases {
        let len = (rng.next_u64() % (max_len as u64 + 1)) as usize;
        let data = rng.bytes(len);
        if let Err(panic) = std::panic::catch_unwind(|| target(&data)) {
            eprintln!(
                "{name}: case {case} of seed {seed:#x} failed; input ({len} bytes, hex):\n{}",
                hex(&data)
            );
            std::panic::resume_unwind(panic);
        }
    }
}

/// Lowercase hex, as the regression files are not text.
pub fn hex(data: &[u8]) -> String {
    data.iter().map(|b| format!("{b:02x}")).collect()
}
