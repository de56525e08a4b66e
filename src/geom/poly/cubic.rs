//! Cubics: the public [`solve_cubic`] and its core, the dominant root of the depressed cubic
//! (trigonometric or Cardano form, then guarded Newton) deflated to a quadratic. The depressed
//! cubic's root is also the quartic's resolvent root ([`super::quartic`]).

use core::f64::consts::PI;

use super::driver::{RootScale, has_fma};
use super::exact::ldexp;
use super::polish::polish;
use super::quadratic::{quadratic_roots, solve_quadratic};
use super::{EPS, NEWTON_MAX_ITERS, Roots, THIRD, lead_vanishes};

/// Real roots of `a x³ + b x² + c x + d = 0`, ascending, with multiplicity.
///
/// Falls through to [`solve_quadratic`] when `a` vanishes ([`lead_vanishes`]); a zero `d`
/// gives the exact root 0.
pub fn solve_cubic(a: f64, b: f64, c: f64, d: f64) -> Roots {
    if has_fma() {
        // SAFETY: the CPU supports FMA (checked at run time).
        unsafe { cubic_fma(a, b, c, d) }
    } else {
        cubic_impl::<false>(a, b, c, d)
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
pub(super) fn cubic_fma(a: f64, b: f64, c: f64, d: f64) -> Roots {
    cubic_impl::<true>(a, b, c, d)
}

/// [`solve_cubic`] with error-free products by FMA (`F`) or Dekker's algorithm.
#[inline(always)]
pub(super) fn cubic_impl<const F: bool>(a: f64, b: f64, c: f64, d: f64) -> Roots {
    let mut out = Roots::new();
    if !(a.is_finite() && b.is_finite() && c.is_finite() && d.is_finite()) {
        return out;
    }
    if lead_vanishes(a, b.abs().max(c.abs()).max(d.abs())) {
        return solve_quadratic(b, c, d);
    }
    if d == 0.0 {
        out = solve_quadratic(a, b, c);
        out.push(0.0);
        out.sort();
        return out;
    }
    let (mb, mc, md) = (b / a, c / a, d / a);
    let scale = RootScale::of(&[mb, mc, md]);
    let k = scale.k;
    let (sb, sc, sd) = (ldexp(mb, -k), ldexp(mc, -2 * k), ldexp(md, -3 * k));
    let mut tmp = Roots::new();
    cubic_monic_roots::<F>(sb, sc, sd, &mut tmp);
    let coef = [a, b, c, d];
    let bound = scale.root_bound();
    for &y in tmp.iter() {
        out.push(polish::<F, 4>(&coef, ldexp(y, k)));
    }
    out.retain(|x| x.abs() <= bound);
    out.sort();
    out
}

/// [`solve_cubic`] from inside an `F`-compiled caller.
#[inline(always)]
pub(super) fn cubic_dispatch<const F: bool>(a: f64, b: f64, c: f64, d: f64) -> Roots {
    if F {
        // SAFETY: `F` is only instantiated after `has_fma()` returned true.
        #[cfg(target_arch = "x86_64")]
        return unsafe { cubic_fma(a, b, c, d) };
    }
    cubic_impl::<false>(a, b, c, d)
}

/// Dominant (largest-magnitude) real root of the depressed cubic `x³ + g x + h = 0`, with
/// `Q = −g/3`, `R = h/2`: three real roots when `R² < Q³` (trigonometric form), else
/// Cardano's single real root. Written with `Q√Q` instead of `Q³` and a factored square root
/// so that nothing of degree above 6 in the roots is formed.
#[inline]
pub(super) fn depressed_cubic_dominant_root(g: f64, h: f64) -> f64 {
    let q = -g * THIRD;
    let r = 0.5 * h;
    if r == 0.0 {
        return if q > 0.0 { (3.0 * q).sqrt() } else { 0.0 };
    }
    let ar = r.abs();
    if q > 0.0 {
        let sq = q.sqrt();
        let q3 = q * sq; // = Q^(3/2)
        if ar < q3 {
            let theta = (r / q3).clamp(-1.0, 1.0).acos();
            let ang = if theta < 0.5 * PI {
                theta * THIRD
            } else {
                (theta + 2.0 * PI) * THIRD
            };
            return -2.0 * sq * ang.cos();
        }
        let t = (ar - q3).sqrt() * (ar + q3).sqrt();
        let big = -cbrt_pos(ar + t).copysign(r);
        let small = if big == 0.0 { 0.0 } else { q / big };
        big + small
    } else {
        let aq = -q;
        let q3 = aq * aq.sqrt(); // |Q|^(3/2)
        let m = ar.max(q3);
        let t = m * ((ar / m) * (ar / m) + (q3 / m) * (q3 / m)).sqrt();
        let big = -cbrt_pos(ar + t).copysign(r);
        let small = if big == 0.0 { 0.0 } else { q / big };
        big + small
    }
}

/// Cube root of `x ≥ 0` (within an ulp or two; the caller refines its result by Newton anyway):
/// Kahan's exponent-thirding bit trick (≈ 5 correct bits) and three Halley steps
/// `y ← y (y³ + 2x)/(2y³ + x)` (cubic convergence: 5 → 15 → 45 → full). Faster than the
/// portable `f64::cbrt`, which on targets without hardware FMA emulates `fma` in software.
/// Zero, subnormal, huge and non-finite inputs go to `f64::cbrt`.
#[inline(always)]
pub(super) fn cbrt_pos(x: f64) -> f64 {
    if !((f64::MIN_POSITIVE..=1.0e300).contains(&x)) {
        return x.cbrt();
    }
    let mut y = f64::from_bits(x.to_bits() / 3 + 0x2A9F_7893_0000_0000);
    for _ in 0..3 {
        let y3 = y * y * y;
        y *= (y3 + 2.0 * x) / (2.0 * y3 + x);
    }
    y
}

/// Guarded Newton refinement of a root of `x³ + g x + h`: stops when the residual is at
/// rounding level or stops decreasing.
#[inline]
pub(super) fn refine_depressed_cubic_root(g: f64, h: f64, x0: f64) -> f64 {
    let mut x = x0;
    let mut f = (x * x + g) * x + h;
    let scale = (x * x * x).abs().max((g * x).abs()).max(h.abs());
    if !(f.abs() > EPS * scale) {
        return x;
    }
    for _ in 0..NEWTON_MAX_ITERS {
        let df = 3.0 * x * x + g;
        if df == 0.0 {
            break;
        }
        let xn = x - f / df;
        let fn_ = (xn * xn + g) * xn + h;
        if !(fn_.abs() < f.abs()) {
            break;
        }
        x = xn;
        f = fn_;
        if f == 0.0 {
            break;
        }
    }
    x
}

/// Real roots of the monic cubic `x³ + b x² + c x + d` (`d ≠ 0`, roots `O(1)`), pushed
/// unsorted: dominant root of the depressed form, Newton-refined on the cubic, deflated.
#[inline(always)]
fn cubic_monic_roots<const F: bool>(b: f64, c: f64, d: f64, out: &mut Roots) {
    let shift = b / 3.0;
    // x = t − b/3: t³ + p t + q.
    let p = c - b * shift;
    let q = (2.0 / 27.0 * b * b - c / 3.0) * b + d;
    let t0 = depressed_cubic_dominant_root(p, q);
    let mut x = t0 - shift;
    // Guarded Newton on the (undepressed) monic cubic.
    let eval = |x: f64| ((x + b) * x + c) * x + d;
    let mut f = eval(x);
    for _ in 0..NEWTON_MAX_ITERS {
        if f == 0.0 {
            break;
        }
        let df = (3.0 * x + 2.0 * b) * x + c;
        if df == 0.0 {
            break;
        }
        let xn = x - f / df;
        let fn_ = eval(xn);
        if !(fn_.abs() < f.abs()) {
            break;
        }
        x = xn;
        f = fn_;
    }
    out.push(x);
    // Deflate: x³ + b x² + c x + d = (x − x₀)(x² + e x + f), so b = e − x₀, c = f − x₀e,
    // d = −x₀f. Forward (e = b + x₀, f = c + x₀e) is exact for small x₀, backward
    // (f = −d/x₀, e = (f − c)/x₀) for dominant x₀ next to small roots, where b + x₀ cancels;
    // keep whichever pair (or the mixed one) reproduces (b, c, d) best.
    let err = |e: f64, f: f64| rel_err(b, e - x) + rel_err(c, f - x * e) + rel_err(d, -x * f);
    let e_fwd = b + x;
    let f_fwd = c + x * e_fwd;
    let (mut e, mut f) = (e_fwd, f_fwd);
    if x != 0.0 {
        let f_bwd = -d / x;
        let e_bwd = (f_bwd - c) / x;
        let mut best = err(e, f);
        for (ec, fc) in [(e_fwd, f_bwd), (e_bwd, f_bwd)] {
            let ee = err(ec, fc);
            if ee < best {
                best = ee;
                e = ec;
                f = fc;
            }
        }
    }
    quadratic_roots::<F>(e, f, out);
}

/// `|v − t| / |t|`, or `|v|` when `t = 0`.
#[inline(always)]
pub(super) fn rel_err(t: f64, v: f64) -> f64 {
    if t == 0.0 {
        v.abs()
    } else {
        ((v - t) / t).abs()
    }
}
