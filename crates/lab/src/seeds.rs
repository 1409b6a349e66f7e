//! Seeded random streams. Every random number of run `i` of a scenario with seed `s` comes
//! from a PCG-64 generator whose seed is a hash of `(s, i, joint, purpose)` alone, so results
//! never depend on thread count, order, or how a study is split into shards, and the draws of
//! one purpose do not shift when another purpose draws more.

use rand::SeedableRng;
use rand_pcg::Pcg64;

/// What a stream is for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Purpose {
    /// The seed of the joint's random disturbance.
    Disturbance = 1,
    /// Initial RBF weights (shared by every RBF controller of the joint).
    Weights = 2,
    /// Parameter variations of a study.
    Variation = 3,
    /// The optimizer's samples in a tune.
    Tune = 4,
}

/// SplitMix64's finalizer: a bijective mix of 64 bits.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator of `(seed, run, joint, purpose)`.
pub fn stream(seed: u64, run: u64, joint: usize, purpose: Purpose) -> Pcg64 {
    let h = mix(mix(mix(mix(seed) ^ run) ^ joint as u64) ^ purpose as u64);
    Pcg64::seed_from_u64(h)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: u64 = stream(1, 2, 0, Purpose::Weights).random();
        let b: u64 = stream(1, 2, 0, Purpose::Weights).random();
        let c: u64 = stream(1, 3, 0, Purpose::Weights).random();
        let d: u64 = stream(1, 2, 1, Purpose::Weights).random();
        let e: u64 = stream(1, 2, 0, Purpose::Disturbance).random();
        assert_eq!(a, b);
        assert!(a != c && a != d && a != e && c != d);
    }
}
