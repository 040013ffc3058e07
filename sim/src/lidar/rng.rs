//! The per-scan noise stream: xoshiro256++ seeded (through SplitMix64) by one `u64` drawn from
//! the caller's generator.
//!
//! The caller's `StdRng` (ChaCha12) is cryptographic-grade and costs several nanoseconds a draw;
//! a scan needs one to three variates per beam, so drawing them all from it would cost more than
//! casting the scan. Drawing one seed per scan keeps every scan a pure function of the caller's
//! rng state (same state, bit-identical scan) while the per-beam draws take about a nanosecond.

use rand::TryRng;
use std::convert::Infallible;

/// xoshiro256++ (Blackman & Vigna, 2019).
#[derive(Debug, Clone)]
pub(crate) struct NoiseRng {
    s: [u64; 4],
}

impl NoiseRng {
    /// Seeds the four state words from `seed` with SplitMix64 (never all zero).
    pub(crate) fn from_seed(seed: u64) -> Self {
        let mut x = seed;
        let mut next = || {
            x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = x;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        Self { s: [next(), next(), next(), next()] }
    }

    #[inline]
    pub(crate) fn next(&mut self) -> u64 {
        let s = &mut self.s;
        let out = s[0].wrapping_add(s[3]).rotate_left(23).wrapping_add(s[0]);
        let t = s[1] << 17;
        s[2] ^= s[0];
        s[3] ^= s[1];
        s[1] ^= s[2];
        s[0] ^= s[3];
        s[2] ^= t;
        s[3] = s[3].rotate_left(45);
        out
    }

    /// Uniform in [0, 1) with 53 random bits.
    #[inline]
    pub(crate) fn uniform(&mut self) -> f64 {
        (self.next() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

impl TryRng for NoiseRng {
    type Error = Infallible;
    fn try_next_u32(&mut self) -> Result<u32, Infallible> {
        Ok((self.next() >> 32) as u32)
    }
    fn try_next_u64(&mut self) -> Result<u64, Infallible> {
        Ok(self.next())
    }
    fn try_fill_bytes(&mut self, dst: &mut [u8]) -> Result<(), Infallible> {
        for chunk in dst.chunks_mut(8) {
            let v = self.next().to_le_bytes();
            chunk.copy_from_slice(&v[..chunk.len()]);
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_reference_sequence_and_is_uniform() {
        // xoshiro256++ with state [1, 2, 3, 4]: first outputs from the reference C code.
        let mut r = NoiseRng { s: [1, 2, 3, 4] };
        assert_eq!(r.next(), 41_943_041);
        assert_eq!(r.next(), 58_720_359);
        assert_eq!(r.next(), 3_588_806_011_781_223);
        let mut r = NoiseRng::from_seed(7);
        let n = 100_000;
        let mean = (0..n).map(|_| r.uniform()).sum::<f64>() / n as f64;
        assert!((mean - 0.5).abs() < 0.005, "{mean}");
        assert_ne!(NoiseRng::from_seed(7).next(), NoiseRng::from_seed(8).next());
    }
}
