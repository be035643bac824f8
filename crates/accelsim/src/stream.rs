//! Seeded random streams: one independent generator per (seed, part, axis, process).
//!
//! No global RNG. Every stochastic quantity draws from its own stream, so adding a new
//! process, changing the chunk size or the thread count never shifts another process's
//! numbers: the same seed gives the same bits.
//!
//! ```text
//! key  = mix(mix(mix(mix(seed) ⊕ part) ⊕ axis) ⊕ process)      mix = SplitMix64 finaliser
//! rng  = Xoshiro256++ seeded from key (via SplitMix64, rand_xoshiro's seed_from_u64)
//! ```
//!
//! The white noise of a simulation is drawn in segments of [`WHITE_SEGMENT`] samples, each
//! from a stream of its own ([`segment_key`]: the first segment's key is the axis's key
//! itself), so that any segment can be drawn without drawing the ones before it: two
//! threads share the drawing of one run's white noise, segment by segment, and get the
//! same bits as one.
//!
//! SplitMix64: Steele, Lea & Flood, "Fast splittable pseudorandom number generators",
//! OOPSLA 2014; Xoshiro256++: Blackman & Vigna, ACM TOMS 47(4), 2021.

use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// The generator every stream uses.
pub type StreamRng = Xoshiro256PlusPlus;

/// A random process of the model; each has its own stream per axis.
///
/// [`Process::id`] is part of the value-stability contract: changing one is a
/// value-breaking change.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Process {
    /// White measurement noise w(t) (id 1).
    WhiteNoise,
    /// Output-filter state (id 2).
    Filter,
    /// Part instance: zero-g bias (id 16).
    Bias,
    /// Part instance: scale-factor error (id 17).
    ScaleError,
    /// Part instance: misalignment coefficients of the axis's row (id 18).
    Misalignment,
    /// Part instance: cross-axis coefficients of the axis's row (id 19).
    CrossAxis,
    /// Part instance: nonlinearity coefficient (id 20).
    Nonlinearity,
    /// Part instance: bias temperature coefficient (id 21).
    BiasTempco,
    /// Part instance: scale temperature coefficient (id 22).
    ScaleTempco,
    /// Part instance: package alignment, the rotation of the whole triad (id 23).
    PackageAlignment,
    /// Per-run turn-on bias (id 32).
    TurnOnBias,
    /// Single Gauss–Markov bias term (id 33).
    GaussMarkov,
    /// Acceleration random walk (id 34).
    RandomWalk,
    /// Term k of the bias-instability sum (id 64 + k).
    Instability(u8),
    /// The bias-instability terms averaged over the sample interval, drawn together where
    /// a simulation need not match the engine's values (the Allan fit's bootstrap; id 3).
    AveragedInstability,
    /// Scenario randomness: random-vibration phases, tumble yaw (id 48).
    Vibration,
}

impl Process {
    /// The stream coordinate of the process.
    pub fn id(self) -> u64 {
        match self {
            Process::WhiteNoise => 1,
            Process::Filter => 2,
            Process::AveragedInstability => 3,
            Process::Bias => 16,
            Process::ScaleError => 17,
            Process::Misalignment => 18,
            Process::CrossAxis => 19,
            Process::Nonlinearity => 20,
            Process::BiasTempco => 21,
            Process::ScaleTempco => 22,
            Process::PackageAlignment => 23,
            Process::TurnOnBias => 32,
            Process::GaussMarkov => 33,
            Process::RandomWalk => 34,
            Process::Instability(k) => 64 + k as u64,
            Process::Vibration => 48,
        }
    }
}

/// SplitMix64's output function (a bijective 64-bit mixer): the first output of the
/// sequence seeded with `z`.
fn mix(mut z: u64) -> u64 {
    splitmix64(&mut z)
}

/// One step of SplitMix64: advances the state `z` and returns its next output.
pub(crate) fn splitmix64(z: &mut u64) -> u64 {
    *z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut x = *z;
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// The key of the stream of `process` on `axis` (0, 1, 2) of part number `part` under
/// `seed` (the formula in the module's documentation).
pub fn key(seed: u64, part: u64, axis: usize, process: Process) -> u64 {
    mix(mix(mix(mix(seed) ^ part) ^ axis as u64) ^ process.id())
}

/// Samples per segment of a simulation's white noise: samples `k·4096 …` of an axis are
/// drawn from the stream of [`segment_key`]`(key, k)`. Part of the value-stability
/// contract.
pub const WHITE_SEGMENT: u64 = 4096;

/// The key of segment `segment` of a white-noise stream whose key is `key`:
///
/// ```text
/// segment_key(key, 0) = key,   segment_key(key, k) = mix(key ⊕ mix(k))  (k ≥ 1)
/// ```
///
/// The first segment keeps the stream's own key, so a run of at most [`WHITE_SEGMENT`]
/// samples draws what it drew before segments were introduced. Part of the
/// value-stability contract.
pub fn segment_key(key: u64, segment: u64) -> u64 {
    if segment == 0 {
        key
    } else {
        mix(key ^ mix(segment))
    }
}

/// The stream of `process` on `axis` (0, 1, 2) of part number `part` under `seed`.
///
/// A simulation's white noise draws its normals from
/// [`NormalStream`](crate::signal::normals::NormalStream)s instead, one per segment of
/// [`WHITE_SEGMENT`] samples, keyed by [`segment_key`] from the key of the same
/// coordinates.
pub fn stream(seed: u64, part: u64, axis: usize, process: Process) -> StreamRng {
    StreamRng::seed_from_u64(key(seed, part, axis, process))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_differ_in_every_coordinate() {
        let first = |s: u64, p: u64, a: usize, pr: Process| stream(s, p, a, pr).next_u64();
        let base = first(1, 0, 0, Process::WhiteNoise);
        assert_ne!(base, first(2, 0, 0, Process::WhiteNoise));
        assert_ne!(base, first(1, 1, 0, Process::WhiteNoise));
        assert_ne!(base, first(1, 0, 1, Process::WhiteNoise));
        assert_ne!(base, first(1, 0, 0, Process::Bias));
        assert_eq!(base, first(1, 0, 0, Process::WhiteNoise));
    }

    #[test]
    fn segments_keep_the_first_key_and_differ_after_it() {
        let k = key(1, 0, 0, Process::WhiteNoise);
        assert_eq!(segment_key(k, 0), k);
        let keys: std::collections::HashSet<u64> = (0..1000).map(|s| segment_key(k, s)).collect();
        assert_eq!(keys.len(), 1000, "no two segments share a key");
        assert_ne!(
            segment_key(k, 1),
            segment_key(key(1, 0, 1, Process::WhiteNoise), 1)
        );
    }
}
