//! Exact arithmetic: error-free sums and products (TwoSum, Dekker's or the FMA's TwoProduct),
//! plain and compensated Horner evaluation, and exact power-of-two scaling (`ldexp`, `exp2i`).

/// Error-free sum: `a + b = s + e` exactly (Knuth's TwoSum).
#[inline(always)]
pub(super) fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// Dekker/Veltkamp split of `a` into two 26-bit halves (`|a|` must be below ~2⁹⁹⁶).
#[inline(always)]
fn split(a: f64) -> (f64, f64) {
    let c = 134_217_729.0 * a; // 2²⁷ + 1
    let hi = c - (c - a);
    (hi, a - hi)
}

/// Error-free product: `a·b = p + e` exactly, by one fused multiply-add when `F` (the caller
/// runs with the `fma` target feature enabled, see [`has_fma`](super::driver::has_fma)) or else by Dekker's algorithm
/// (exact on every target for `|a|, |b|` below ~2⁹⁹⁶ and products that do not underflow, which
/// the callers guarantee). Both give the same exact `e`, so results do not depend on the CPU.
#[inline(always)]
pub(super) fn two_prod<const F: bool>(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    if F {
        return (p, a.mul_add(b, -p));
    }
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

/// Plain Horner: `(p(x), p'(x), Σ|cᵢ||x|ⁱ)`.
#[inline(always)]
pub(super) fn horner<const N: usize>(c: &[f64; N], x: f64) -> (f64, f64, f64) {
    let ax = x.abs();
    let mut p = c[0];
    let mut dp = 0.0;
    let mut pa = c[0].abs();
    for &ci in &c[1..] {
        dp = dp * x + p;
        p = p * x + ci;
        pa = pa * ax + ci.abs();
    }
    (p, dp, pa)
}

/// Compensated Horner (Graillat–Langlois–Louvet): `p(x)` as accurate as if evaluated in
/// twice the working precision, plus `p'(x)` by plain Horner.
#[inline(always)]
pub(super) fn horner_comp<const F: bool, const N: usize>(c: &[f64; N], x: f64) -> (f64, f64) {
    let mut s = c[0];
    let mut err = 0.0;
    let mut dp = 0.0;
    for &ci in &c[1..] {
        dp = dp * x + s;
        let (pr, pe) = two_prod::<F>(s, x);
        let (sn, se) = two_sum(pr, ci);
        s = sn;
        err = err * x + (pe + se);
    }
    (s + err, dp)
}

/// Plain and compensated Horner in one pass (the compensated scheme's running sum is exactly
/// the plain Horner value): `p` = plain `p(x)`, `err` its correction (`p + err` is the
/// compensated value), `dp` = `p'(x)`, `pa` = `Σ|cᵢ||x|ⁱ`. `err` is only meaningful when `pa`
/// is in the safe range (checked by the caller before use).
pub(super) struct HornerEval {
    pub(super) p: f64,
    pub(super) err: f64,
    pub(super) dp: f64,
    pub(super) pa: f64,
}

#[inline(always)]
pub(super) fn horner_comp_first<const F: bool, const N: usize>(c: &[f64; N], x: f64) -> HornerEval {
    let ax = x.abs();
    let mut s = c[0];
    let mut err = 0.0;
    let mut dp = 0.0;
    let mut pa = c[0].abs();
    for &ci in &c[1..] {
        dp = dp * x + s;
        pa = pa * ax + ci.abs();
        let (pr, pe) = two_prod::<F>(s, x);
        let (sn, se) = two_sum(pr, ci);
        s = sn;
        err = err * x + (pe + se);
    }
    HornerEval { p: s, err, dp, pa }
}

/// `⌊log₂|x|⌋` for finite nonzero `x` (subnormals included).
#[inline(always)]
pub(super) fn exp2i(x: f64) -> i32 {
    let bits = x.to_bits();
    let e = ((bits >> 52) & 0x7ff) as i32;
    if e != 0 {
        e - 1023
    } else {
        // subnormal: scale up by 2^64 (exact) and retry
        let y = x * 18_446_744_073_709_551_616.0;
        (((y.to_bits() >> 52) & 0x7ff) as i32) - 1023 - 64
    }
}

/// `2^e` for `−1022 ≤ e ≤ 1023`.
#[inline(always)]
fn pow2(e: i32) -> f64 {
    f64::from_bits(((e + 1023) as u64) << 52)
}

/// `x·2ⁿ`, exact unless the result over/underflows (like C's `ldexp`).
#[inline(always)]
pub(super) fn ldexp(x: f64, n: i32) -> f64 {
    if (-1022..=1023).contains(&n) {
        return x * pow2(n);
    }
    let mut x = x;
    let mut n = n;
    while n > 1023 {
        x *= pow2(1023);
        n -= 1023;
        if !x.is_finite() {
            return x;
        }
    }
    while n < -1022 {
        x *= pow2(-1022);
        n += 1022;
        if x == 0.0 {
            return x;
        }
    }
    x * pow2(n)
}
