//! Seeded random streams: every random draw of the crate takes a ChaCha8 RNG derived
//! from (seed, stream), never the OS or a global RNG (DESIGN.md section 6).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The independent random streams of the crate.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub(crate) enum Stream {
    /// Shuffle of trajectories in a dataset split.
    Split = 1,
    /// Initial weights.
    Init = 2,
    /// Order of samples in training batches.
    Batches = 3,
    /// Weight noise of Bayes by Backprop during training.
    WeightNoise = 4,
    /// Monte Carlo weight sets drawn for prediction.
    Predictive = 5,
    /// Synthetic trajectories.
    Synthetic = 6,
    /// Label noise of synthetic data.
    SyntheticNoise = 7,
}

/// A ChaCha8 RNG for `(seed, stream)`.
pub(crate) fn rng_for(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut r = ChaCha8Rng::seed_from_u64(seed);
    r.set_stream(stream as u64);
    r
}

/// A standard normal draw (Box-Muller, f64), independent of any distribution crate's
/// algorithm so that the draws stay the same across dependency upgrades.
pub(crate) fn std_normal(rng: &mut impl rand::Rng) -> f64 {
    loop {
        let u1: f64 = rng.random();
        let u2: f64 = rng.random();
        if u1 > f64::MIN_POSITIVE {
            return (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        }
    }
}
