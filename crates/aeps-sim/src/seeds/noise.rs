//! Counter-based randomness: pure functions of a key, no generator state.
//!
//! Every random quantity in the simulator is a function of *what* it is for, never of
//! how many draws came before it. Two flavours:
//!
//! - [`entity_rng`]: a ChaCha8 generator seeded from `(seed, stream, entity index)`, for
//!   the handful of parameters of one world entity (a building, a vehicle, ...). Adding
//!   a vehicle does not change any other vehicle; two missions in the same world see the
//!   same parameters whatever they do.
//! - [`gaussian`] / [`uniform`]: a value straight from a SplitMix64 hash of
//!   `(seed, stream, a, b)`, for per-sample noise such as lidar range noise keyed by
//!   `(scan index, ray index)`.
//!
//! A [`Stream`] keeps the different uses of one seed apart ([`crate::seeds`]).

use super::Stream;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The SplitMix64 finalizer (Steele, Lea & Flood 2014): a bijective 64-bit mixer with
/// good avalanche, used as the hash behind every counter-based draw.
#[inline]
#[must_use]
pub const fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Hash of a four-part key. Each part goes through the mixer in turn, so
/// `(seed, stream, a, b)` and any permutation of it give unrelated values.
#[inline]
#[must_use]
pub const fn hash4(seed: u64, stream: u64, a: u64, b: u64) -> u64 {
    let h = splitmix64(seed);
    let h = splitmix64(h ^ stream);
    let h = splitmix64(h ^ a);
    splitmix64(h ^ b)
}

/// Maps a hash to a uniform value in `[0, 1)` with 53 random bits.
#[inline]
#[must_use]
pub fn unit_interval(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A uniform draw in `[0, 1)` keyed by `(seed, stream, a, b)`.
#[inline]
#[must_use]
pub fn uniform(seed: u64, stream: Stream, a: u64, b: u64) -> f64 {
    unit_interval(hash4(seed, stream.id(), a, b))
}

/// The hash of the first three parts of a key: `hash4(seed, stream, a, b)` equals
/// `hash_suffix(hash_prefix(seed, stream, a), b)`, so a loop over `b` (rays of one
/// scan) mixes only once per item.
#[inline]
#[must_use]
pub const fn hash_prefix(seed: u64, stream: Stream, a: u64) -> u64 {
    let h = splitmix64(seed);
    let h = splitmix64(h ^ stream.id());
    splitmix64(h ^ a)
}

/// Completes a [`hash_prefix`] with the last part of the key.
#[inline]
#[must_use]
pub const fn hash_suffix(prefix: u64, b: u64) -> u64 {
    splitmix64(prefix ^ b)
}

/// A standard normal draw keyed by `(seed, stream, a, b)`. Pure: the same key always
/// gives the same value.
#[inline]
#[must_use]
pub fn gaussian(seed: u64, stream: Stream, a: u64, b: u64) -> f64 {
    gaussian_from_hash(hash4(seed, stream.id(), a, b))
}

/// A standard normal value from a 64-bit hash: the inverse normal CDF (Acklam's
/// rational approximation, relative error below 1.2e-9) of the hash's uniform in
/// (0, 1). Only the 5 % tails need a logarithm.
#[inline]
#[must_use]
pub fn gaussian_from_hash(h: u64) -> f64 {
    const A: [f64; 6] = [
        -3.969_683_028_665_376e1,
        2.209_460_984_245_205e2,
        -2.759_285_104_469_687e2,
        1.383_577_518_672_69e2,
        -3.066_479_806_614_716e1,
        2.506_628_277_459_239,
    ];
    const B: [f64; 5] = [
        -5.447_609_879_822_406e1,
        1.615_858_368_580_409e2,
        -1.556_989_798_598_866e2,
        6.680_131_188_771_972e1,
        -1.328_068_155_288_572e1,
    ];
    const C: [f64; 6] = [
        -7.784_894_002_430_293e-3,
        -3.223_964_580_411_365e-1,
        -2.400_758_277_161_838,
        -2.549_732_539_343_734,
        4.374_664_141_464_968,
        2.938_163_982_698_783,
    ];
    const D: [f64; 4] = [
        7.784_695_709_041_462e-3,
        3.224_671_290_700_398e-1,
        2.445_134_137_142_996,
        3.754_408_661_907_416,
    ];
    const P_LOW: f64 = 0.02425;
    // Uniform in (0, 1), never 0 or 1: 53 bits plus half an ulp.
    let p = ((h >> 11) as f64 + 0.5) * (1.0 / (1u64 << 53) as f64);
    let tail = |q: f64| {
        (((((C[0] * q + C[1]) * q + C[2]) * q + C[3]) * q + C[4]) * q + C[5])
            / ((((D[0] * q + D[1]) * q + D[2]) * q + D[3]) * q + 1.0)
    };
    if p < P_LOW {
        tail((-2.0 * p.ln()).sqrt())
    } else if p > 1.0 - P_LOW {
        -tail((-2.0 * (1.0 - p).ln()).sqrt())
    } else {
        let q = p - 0.5;
        let r = q * q;
        (((((A[0] * r + A[1]) * r + A[2]) * r + A[3]) * r + A[4]) * r + A[5]) * q
            / (((((B[0] * r + B[1]) * r + B[2]) * r + B[3]) * r + B[4]) * r + 1.0)
    }
}

/// A ChaCha8 generator for one entity, seeded from a hash of `(seed, stream, index)`.
///
/// The 256-bit ChaCha key is four successive SplitMix64 outputs of the hashed key.
#[must_use]
pub fn entity_rng(seed: u64, stream: Stream, index: u64) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    let mut h = hash4(seed, stream.id(), index, 0);
    for chunk in key.chunks_exact_mut(8) {
        h = splitmix64(h);
        chunk.copy_from_slice(&h.to_le_bytes());
    }
    ChaCha8Rng::from_seed(key)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn splitmix_reference_values() {
        // First outputs of the reference SplitMix64 generator seeded with 0: the
        // generator adds the golden gamma before mixing, exactly as `splitmix64(0)`.
        assert_eq!(splitmix64(0), 0xe220_a839_7b1d_cdaf);
        assert_eq!(splitmix64(0x9e37_79b9_7f4a_7c15), 0x6e78_9e6a_a1b9_65f4);
    }

    #[test]
    fn keys_are_order_sensitive_and_pure() {
        assert_eq!(hash4(1, 2, 3, 4), hash4(1, 2, 3, 4));
        assert_ne!(hash4(1, 2, 3, 4), hash4(1, 2, 4, 3));
        assert_ne!(hash4(1, 2, 3, 4), hash4(2, 1, 3, 4));
    }

    #[test]
    fn gaussian_moments() {
        let n = 200_000u64;
        let (mut s1, mut s2) = (0.0, 0.0);
        for i in 0..n {
            let g = gaussian(7, Stream::LidarRange, i / 1000, i % 1000);
            s1 += g;
            s2 += g * g;
        }
        let mean = s1 / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.02, "variance {var}");
    }

    #[test]
    fn inverse_cdf_quantiles() {
        // p -> (1 - p) * 2^53 - 0.5 inverts the hash-to-uniform map.
        let q = |p: f64| gaussian_from_hash((((p * (1u64 << 53) as f64) - 0.5) as u64) << 11);
        for (p, z) in [
            (0.5, 0.0),
            (0.841_344_746_068_542_9, 1.0),
            (0.975, 1.959_963_984_540_054),
            (0.01, -2.326_347_874_040_841),
            (0.001, -3.090_232_306_167_813),
            (0.999_999, 4.753_424_308_822_899),
        ] {
            let g = q(p);
            assert!(
                (g - z).abs() < 1e-6 * z.abs().max(1.0),
                "p = {p}: {g} vs {z}"
            );
        }
        assert_eq!(
            hash4(1, Stream::World.id(), 3, 4),
            hash_suffix(hash_prefix(1, Stream::World, 3), 4),
            "prefix + suffix is the full hash"
        );
    }

    #[test]
    fn uniform_in_unit_interval() {
        for i in 0..10_000 {
            let u = uniform(3, Stream::Lidar, i, 0);
            assert!((0.0..1.0).contains(&u));
        }
    }

    #[test]
    fn entity_rngs_are_independent_of_each_other() {
        let a: u64 = entity_rng(5, Stream::Vehicles, 0).random();
        let b: u64 = entity_rng(5, Stream::Vehicles, 1).random();
        let a2: u64 = entity_rng(5, Stream::Vehicles, 0).random();
        assert_eq!(a, a2);
        assert_ne!(a, b);
    }
}
