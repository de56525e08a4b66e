//! Quadratics: the public [`solve_quadratic`] (scaled, exact discriminant, polished) and the
//! monic core [`quadratic_roots`] that the cubic's deflation ends in.

use super::driver::has_fma;
use super::exact::{exp2i, ldexp, two_prod};
use super::polish::polish;
use super::{Roots, lead_vanishes};

/// Real roots of `a x² + b x + c = 0`, ascending, with multiplicity.
///
/// Falls through to the linear equation when `a` vanishes ([`lead_vanishes`]). The
/// discriminant is computed with an exact square (Dekker product), the roots with the
/// cancellation-free formula, then polished (see the module docs).
pub fn solve_quadratic(a: f64, b: f64, c: f64) -> Roots {
    if has_fma() {
        // SAFETY: the CPU supports FMA (checked at run time).
        unsafe { quadratic_fma(a, b, c) }
    } else {
        quadratic_impl::<false>(a, b, c)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
fn quadratic_fma(a: f64, b: f64, c: f64) -> Roots {
    quadratic_impl::<true>(a, b, c)
}

/// [`solve_quadratic`] with error-free products by FMA (`F`) or Dekker's algorithm.
#[inline(always)]
fn quadratic_impl<const F: bool>(a: f64, b: f64, c: f64) -> Roots {
    let mut out = Roots::new();
    if !(a.is_finite() && b.is_finite() && c.is_finite()) {
        return out;
    }
    if lead_vanishes(a, b.abs().max(c.abs())) {
        if !lead_vanishes(b, c.abs()) {
            out.push(-c / b);
        }
        return out;
    }
    if c == 0.0 {
        out.push(0.0);
        out.push(-b / a);
        out.sort();
        return out;
    }
    // Scale by a power of two so that b², 4ac cannot overflow (exact).
    let e = exp2i(a.abs().max(b.abs()).max(c.abs()));
    let (sa, sb, sc) = (ldexp(a, -e), ldexp(b, -e), ldexp(c, -e));
    // Δ = b² − 4ac with both products formed exactly (Dekker), then one rounding.
    let (bb, bb_err) = two_prod::<F>(sb, sb);
    let (ac, ac_err) = two_prod::<F>(4.0 * sa, sc);
    let disc = (bb - ac) + (bb_err - ac_err);
    if !(disc >= 0.0) {
        return out;
    }
    let mut tmp = Roots::new();
    let t = -0.5 * (sb + disc.sqrt().copysign(sb));
    if t == 0.0 {
        tmp.push(0.0);
        tmp.push(0.0);
    } else {
        tmp.push(t / sa);
        tmp.push(sc / t);
    }
    let coef = [a, b, c];
    for &x in tmp.iter() {
        out.push(polish::<F, 3>(&coef, x));
    }
    out.sort();
    out
}

/// Real roots of the monic `x² + p x + q` (pushed unsorted). `Δ = p² − 4q` uses an exact
/// square; `Δ < 0` gives no root, `Δ = 0` a double root.
#[inline]
pub(super) fn quadratic_roots<const F: bool>(p: f64, q: f64, out: &mut Roots) {
    let (sq, sq_err) = two_prod::<F>(p, p);
    let disc = (sq - 4.0 * q) + sq_err;
    if !(disc >= 0.0) {
        return;
    }
    let t = -0.5 * (p + disc.sqrt().copysign(p));
    if t == 0.0 {
        out.push(0.0);
        out.push(0.0);
    } else {
        out.push(t);
        out.push(q / t);
    }
}
