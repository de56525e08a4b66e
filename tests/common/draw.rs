//! Fixed-seed random draws for the property and stress tests and for the benches' workloads, all
//! on the library's [`SplitMix64`] (`unit` = top 53 bits / 2^53, `range(lo, hi)` = `lo + (hi -
//! lo) * unit`), so that a seed names the same samples in a test and in the bench that measures
//! the same set. Each function documents the draws it makes, in order.
//!
//! The benches include this file by path (`benches/sets.rs`, `benches/common/p3p_instances.rs`),
//! so it depends on nothing but the library and glam.
// Each test or bench that includes this file uses some of it.
#![allow(dead_code)]

use glam::DQuat;
pub use slidecast::math::rng::SplitMix64;

/// Log-uniform in `[lo, hi)` (`0 < lo < hi`): `exp(ln lo + (ln hi - ln lo) u)`, one draw.
pub fn log_range(rng: &mut SplitMix64, lo: f64, hi: f64) -> f64 {
    (lo.ln() + (hi.ln() - lo.ln()) * rng.unit()).exp()
}

/// `+1` or `-1`, from the lowest bit of one draw.
pub fn sign(rng: &mut SplitMix64) -> f64 {
    if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 }
}

/// `±10^e` with `e` uniform in `[lo_exp, hi_exp)`: the sign first, then the exponent.
pub fn log_uniform(rng: &mut SplitMix64, lo_exp: f64, hi_exp: f64) -> f64 {
    sign(rng) * 10f64.powf(rng.range(lo_exp, hi_exp))
}

/// A uniformly distributed rotation (Shoemake, "Uniform random rotations", Graphics Gems III):
/// from three draws `u1, u2, u3`, with `a = sqrt(1 - u1)`, `b = sqrt(u1)`, the unit quaternion
/// `(a sin 2 pi u2, a cos 2 pi u2, b sin 2 pi u3, b cos 2 pi u3)` as `(x, y, z, w)`.
pub fn rotation(rng: &mut SplitMix64) -> DQuat {
    let (u1, u2, u3) = (rng.unit(), rng.unit(), rng.unit());
    let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
    let t = core::f64::consts::TAU;
    DQuat::from_xyzw(
        a * (t * u2).sin(),
        a * (t * u2).cos(),
        b * (t * u3).sin(),
        b * (t * u3).cos(),
    )
    .normalize()
}
