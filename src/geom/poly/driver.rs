//! The drivers: [`solve_quartic`] and [`first_root_in`] (validation, degree fall-through,
//! power-of-two scaling, the factorization, polishing), the run-time choice between the FMA and
//! the Dekker build ([`has_fma`]), and the root scale shared with the cubic ([`RootScale`]).

use super::cubic::cubic_dispatch;
use super::exact::{exp2i, ldexp};
use super::polish::polish;
use super::quartic::{factor_roots, quartic_monic_factors};
use super::{POLISH_MAX_REL_MOVE, Roots, SCALE_MAX_RELAX, SCALE_MIN_TRAILING_EXP, lead_vanishes};

/// Real roots of `a x⁴ + b x³ + c x² + d x + e = 0`, ascending, with multiplicity.
///
/// Orellana & De Michele's LDLᵀ algorithm with Newton-refined quadratic factors, followed by
/// a guarded compensated Newton polish on the original coefficients (module docs). Falls
/// through to [`solve_cubic`](super::solve_cubic) when `a` vanishes ([`lead_vanishes`]); a zero `e` gives the
/// exact root 0.
pub fn solve_quartic(a: f64, b: f64, c: f64, d: f64, e: f64) -> Roots {
    if has_fma() {
        // SAFETY: the CPU supports FMA (checked at run time).
        unsafe { quartic_fma(a, b, c, d, e) }
    } else {
        quartic_impl::<false>(a, b, c, d, e)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
pub(super) fn quartic_fma(a: f64, b: f64, c: f64, d: f64, e: f64) -> Roots {
    quartic_impl::<true>(a, b, c, d, e)
}

/// The smallest real root in the open interval `(lo, hi)` of the polynomial of degree ≤ 4
/// with coefficients `coeffs` (highest power first: `coeffs[0] x⁴ + … + coeffs[4]`).
///
/// Returns exactly `solve_quartic(coeffs…)`'s smallest root inside `(lo, hi)` (`lo`/`hi` may
/// be infinite), or `None` when there is none, the interval is empty or NaN, or a coefficient
/// is not finite. It does less work than `solve_quartic`: an interval beyond the a-priori root
/// bound is rejected before solving, and the unpolished roots are polished in ascending order
/// only while they can still end up in the interval and below the best root found so far
/// (polishing moves a root by at most [`POLISH_MAX_REL_MOVE`] relative, and polishing is a
/// deterministic function of the unpolished root, hence the bit-identical result).
pub fn first_root_in(coeffs: [f64; 5], lo: f64, hi: f64) -> Option<f64> {
    if !(lo < hi) {
        return None;
    }
    if has_fma() {
        // SAFETY: the CPU supports FMA (checked at run time).
        unsafe { first_root_in_fma(coeffs, lo, hi) }
    } else {
        first_root_in_impl::<false>(coeffs, lo, hi)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
pub(super) fn first_root_in_fma(coeffs: [f64; 5], lo: f64, hi: f64) -> Option<f64> {
    first_root_in_impl::<true>(coeffs, lo, hi)
}

/// `true` when the CPU executes fused multiply-adds in hardware: the solvers then run a copy
/// compiled with the `fma` target feature, whose error-free products ([`two_prod`](super::exact::two_prod)) are one
/// instruction instead of Dekker's 17 operations. The results are bit-identical either way
/// (both products are exact; no other operation is fused). Detected once (cached by `std`).
#[inline(always)]
pub(super) fn has_fma() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Result of the algebraic stage of the quartic solver.
enum QuarticStage {
    /// Final (polished, sorted) roots: degenerate input or a lower-degree fall-through.
    Done(Roots),
    /// Unpolished roots `x₀` (in the original variable, finite, unsorted) still to be polished
    /// on `coef` and filtered by `|x| ≤ bound`.
    Candidates {
        x0: Roots,
        coef: [f64; 5],
        bound: f64,
    },
}

/// Algebraic stage shared by [`solve_quartic`] and [`first_root_in`]: validation, degree
/// fall-through, scaling and the factorization. With `lo < hi` given, an interval beyond the
/// a-priori root bound gives `Done` with no roots.
#[inline(always)]
fn quartic_stage<const F: bool>(c5: [f64; 5], lo: f64, hi: f64) -> QuarticStage {
    let [a, b, c, d, e] = c5;
    if !(a.is_finite() && b.is_finite() && c.is_finite() && d.is_finite() && e.is_finite()) {
        return QuarticStage::Done(Roots::new());
    }
    if lead_vanishes(a, b.abs().max(c.abs()).max(d.abs()).max(e.abs())) {
        return QuarticStage::Done(cubic_dispatch::<F>(b, c, d, e));
    }
    if e == 0.0 {
        let mut out = cubic_dispatch::<F>(a, b, c, d);
        out.push(0.0);
        out.sort();
        return QuarticStage::Done(out);
    }
    let (mb, mc, md, me) = (b / a, c / a, d / a, e / a);
    let scale = RootScale::of(&[mb, mc, md, me]);
    let bound = scale.root_bound();
    if lo >= bound || hi <= -bound {
        return QuarticStage::Done(Roots::new());
    }
    let k = scale.k;
    let sa = ldexp(mb, -k);
    let sb = ldexp(mc, -2 * k);
    let sc = ldexp(md, -3 * k);
    let sd = ldexp(me, -4 * k);
    let mut tmp = Roots::new();
    if let Some([a1, b1, a2, b2]) = quartic_monic_factors(sa, sb, sc, sd) {
        factor_roots::<F>(a1, b1, (a2, b2), k, &c5, &mut tmp);
        factor_roots::<F>(a2, b2, (a1, b1), k, &c5, &mut tmp);
    }
    let mut x0 = Roots::new();
    for &y in tmp.iter() {
        x0.push(ldexp(y, k));
    }
    QuarticStage::Candidates {
        x0,
        coef: c5,
        bound,
    }
}

/// [`solve_quartic`]: every root polished, filtered by the root bound, sorted.
#[inline(always)]
pub(super) fn quartic_impl<const F: bool>(a: f64, b: f64, c: f64, d: f64, e: f64) -> Roots {
    match quartic_stage::<F>([a, b, c, d, e], f64::NEG_INFINITY, f64::INFINITY) {
        QuarticStage::Done(r) => r,
        QuarticStage::Candidates { x0, coef, bound } => {
            let mut out = Roots::new();
            for &x in x0.iter() {
                out.push(polish::<F, 5>(&coef, x));
            }
            out.retain(|x| x.abs() <= bound);
            out.sort();
            out
        }
    }
}

/// [`first_root_in`] (`lo < hi`): the minimum of the polished roots inside `(lo, hi)`, found
/// by polishing the candidates in ascending order until none can reach below the best one.
#[inline(always)]
pub(super) fn first_root_in_impl<const F: bool>(c5: [f64; 5], lo: f64, hi: f64) -> Option<f64> {
    match quartic_stage::<F>(c5, lo, hi) {
        QuarticStage::Done(r) => r.iter().copied().find(|&x| lo < x && x < hi),
        QuarticStage::Candidates {
            mut x0,
            coef,
            bound,
        } => {
            x0.sort();
            let mut best = f64::INFINITY;
            for &x in x0.iter() {
                // Twice the polish cap, safe against the rounding of the cap test itself;
                // `x − m` increases with `x`, so no later candidate can beat `best` either.
                let m = 2.0 * POLISH_MAX_REL_MOVE * x.abs();
                if x - m >= best {
                    break;
                }
                if !(x + m > lo && x - m < hi) {
                    continue;
                }
                let xp = polish::<F, 5>(&coef, x);
                if xp.is_finite() && xp.abs() <= bound && lo < xp && xp < hi && xp < best {
                    best = xp;
                }
            }
            (best < f64::INFINITY).then_some(best)
        }
    }
}

/// `⌊n / deg⌋` for `deg ∈ 1..=4` (arithmetic shifts for 1, 2, 4; `deg` is a constant after
/// unrolling, so the match folds away).
#[inline(always)]
fn floor_div_deg(n: i32, deg: i32) -> i32 {
    match deg {
        1 => n,
        2 => n >> 1,
        4 => n >> 2,
        _ => n.div_euclid(deg),
    }
}

/// Power-of-two root scale of a monic polynomial `xⁿ + m₁xⁿ⁻¹ + … + mₙ` (`ms = [m₁, …, mₙ]`).
pub(super) struct RootScale {
    /// Binary exponent `k` of the scaling `x = 2ᵏ y` applied before solving.
    pub(super) k: i32,
    /// `M = max ⌈(e_i + 1)/i⌉` over nonzero `mᵢ` with `|mᵢ| < 2^(eᵢ+1)`, so that the Fujiwara
    /// bound `2·max |mᵢ|^(1/i)` on every root is below `2^(M+1)`.
    bound_exp: i32,
}

impl RootScale {
    /// `ms = [m₁, …, mₙ]` with `mₙ ≠ 0`.
    #[inline(always)]
    pub(super) fn of<const N: usize>(ms: &[f64; N]) -> Self {
        const NONE: i32 = i32::MIN / 8;
        let mut kmax = NONE;
        let mut bound_exp = NONE;
        for (i, &m) in ms.iter().enumerate() {
            let deg = i as i32 + 1;
            if m != 0.0 {
                let ex = exp2i(m);
                kmax = kmax.max(floor_div_deg(ex, deg));
                bound_exp = bound_exp.max(floor_div_deg(ex + deg, deg)); // ⌈(ex + 1)/deg⌉
            }
        }
        if kmax == NONE {
            return RootScale { k: 0, bound_exp: 0 };
        }
        let mut k = kmax;
        // Keep the trailing coefficient normal: relax (enlarge the scaled roots) if needed.
        let last = ms[N - 1];
        if last != 0.0 {
            let deg = N as i32;
            let scaled = exp2i(last) - deg * k;
            if scaled < SCALE_MIN_TRAILING_EXP {
                let need = (SCALE_MIN_TRAILING_EXP - scaled + deg - 1) / deg;
                k -= need.min(SCALE_MAX_RELAX);
            }
        }
        RootScale { k, bound_exp }
    }

    /// Bound (twice Fujiwara's, rounded up to a power of two) beyond which a computed root is
    /// not a root of the polynomial at all; `+∞` if it does not fit in `f64`.
    pub(super) fn root_bound(&self) -> f64 {
        let ex = self.bound_exp.saturating_add(2);
        if ex > 1023 {
            f64::INFINITY
        } else {
            ldexp(1.0, ex)
        }
    }
}
