//! SplitMix64 (Steele, Lea & Flood 2014, as in Vigna's `splitmix64.c`): a 64-bit state advanced
//! by the golden-ratio increment `0x9E37_79B9_7F4A_7C15` and scrambled by two xor-shift-multiply
//! rounds. Not for cryptography; its point is that a seed fixes every sample, on every platform,
//! so a failing property test or a benchmark's workload can be reproduced exactly.
//!
//! [`SplitMix64::unit`] maps the top 53 bits to `[0, 1)` (`k / 2^53`, every value exact), so
//! [`SplitMix64::range`]`(lo, hi)` is `lo + (hi - lo) * unit` in `[lo, hi)` up to its rounding.

/// The generator: `SplitMix64::new(seed)`, then draw. The field is the state, public so a
/// workload can be described by its seed alone.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SplitMix64(pub u64);

impl SplitMix64 {
    /// The generator whose first draw follows `seed`.
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`: the top 53 bits over `2^53`.
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform in `[lo, hi)` (up to the rounding of `lo + (hi - lo) * u`).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first outputs for seed 1234567 of Vigna's reference `splitmix64.c`.
    #[test]
    fn matches_the_reference_sequence() {
        let mut rng = SplitMix64::new(1234567);
        let expected: [u64; 5] = [
            6457827717110365317,
            3203168211198807973,
            9817491932198370423,
            4593380528125082431,
            16408922859458223821,
        ];
        for e in expected {
            assert_eq!(rng.next_u64(), e);
        }
    }

    #[test]
    fn unit_draws_stay_in_the_half_open_interval() {
        let mut rng = SplitMix64::new(7);
        for _ in 0..100_000 {
            let u = rng.unit();
            assert!((0.0..1.0).contains(&u), "{u}");
            let r = rng.range(-3.0, 5.0);
            assert!((-3.0..5.0).contains(&r), "{r}");
        }
    }
}
