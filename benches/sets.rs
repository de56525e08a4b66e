//! Input sets shared by `benches/quartic.rs`, `examples/count.rs` and `tests/quartic_stress.rs`
//! (which checks the solvers' accuracy on the same random-coefficient set that the bench times).
#![allow(dead_code)]

// The fixed-seed draws of the tests (`SplitMix64`, `log_uniform`); public for
// tests/quartic_stress.rs, which takes them from here so as not to load the file twice.
#[path = "../tests/common/draw.rs"]
pub mod draw;

use draw::{SplitMix64, log_uniform};

pub const SET_LEN: usize = 4096;
/// Seed of the random-coefficient set (the first `SET_LEN` of the stress test's 10^6).
pub const RANDOM_SET_SEED: u64 = 0x5EED_0001;
pub const RAY_SET_SEED: u64 = 0x5EED_0004;

/// Random coefficient quartic, highest power first. Family 0: coefficients uniform in
/// [−1, 1]; family 1: each coefficient ±10^U(−4, 4) (spread magnitudes).
pub fn random_coeff_quartic(rng: &mut SplitMix64, family: u32) -> [f64; 5] {
    let mut c = [0.0; 5];
    for ci in c.iter_mut() {
        *ci = match family {
            0 => rng.range(-1.0, 1.0),
            _ => log_uniform(rng, -4.0, 4.0),
        };
    }
    if c[0] == 0.0 {
        c[0] = 1.0;
    }
    c
}

/// The first `SET_LEN` polynomials of the random-coefficient set of `tests/quartic_stress.rs`.
pub fn random_set() -> Vec<[f64; 5]> {
    let mut rng = SplitMix64::new(RANDOM_SET_SEED);
    (0..SET_LEN)
        .map(|i| random_coeff_quartic(&mut rng, (i % 2) as u32))
        .collect()
}

/// Ray–torus quartics `|o + t d|` on the torus `(|p|² + R² − r²)² = 4R²(x² + y²)` (`R = 1`,
/// `r = 0.35`), camera at distance 4 from the centre at a random direction, unit ray direction
/// aimed at a random point of the torus' bounding box `[−1.35, 1.35]² × [−0.35, 0.35]`:
/// a mix of misses (0 real roots), 2 and 4 hits, the hits at `t ∈ (2.5, 5.5)`.
pub fn torus_ray_set() -> Vec<[f64; 5]> {
    let (big_r, small_r) = (1.0f64, 0.35f64);
    let mut rng = SplitMix64::new(RAY_SET_SEED);
    (0..SET_LEN)
        .map(|_| {
            let (th, z) = (rng.range(0.0, std::f64::consts::TAU), rng.range(-0.9, 0.9));
            let s = (1.0 - z * z).sqrt();
            let o = [4.0 * s * th.cos(), 4.0 * s * th.sin(), 4.0 * z];
            let tgt = [
                rng.range(-1.35, 1.35),
                rng.range(-1.35, 1.35),
                rng.range(-0.35, 0.35),
            ];
            let mut d = [tgt[0] - o[0], tgt[1] - o[1], tgt[2] - o[2]];
            let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            d.iter_mut().for_each(|v| *v /= n);
            let oo = o[0] * o[0] + o[1] * o[1] + o[2] * o[2];
            let od = o[0] * d[0] + o[1] * d[1] + o[2] * d[2];
            let k = oo + big_r * big_r - small_r * small_r;
            let r4 = 4.0 * big_r * big_r;
            [
                1.0,
                4.0 * od,
                2.0 * k + 4.0 * od * od - r4 * (d[0] * d[0] + d[1] * d[1]),
                4.0 * k * od - 2.0 * r4 * (o[0] * d[0] + o[1] * d[1]),
                k * k - r4 * (o[0] * o[0] + o[1] * o[1]),
            ]
        })
        .collect()
}
