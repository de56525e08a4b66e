//! [`first_root_bracketed`]: the first root of a polynomial of degree ≤ 4 on a finite interval,
//! isolated by the roots of its second derivative instead of solved for every root, for ray
//! casting (the common case costs one square root, a few evaluations and a few Newton steps).
//!
//! # Method
//!
//! The roots of `p''` (a quadratic, closed form) that lie inside `(lo, hi)` split it into at
//! most three pieces on each of which `p` is convex or concave. On a piece `[a, b]`, with the
//! signs of `p(a)` and `p(b)` known (see below) and `σ` the sign of `p''` there:
//!
//! - opposite signs: exactly one root (a convex or concave function crosses zero once between
//!   ends of opposite signs). Newton's iteration started at the end where `σ p > 0` moves
//!   monotonically towards it and never overshoots (Fourier's condition), so no bracketing
//!   safeguard is needed; it stops when `|p|` is within its rounding bound or the step is
//!   below four ulps.
//! - the same sign `s`, and `s σ < 0` (`s p` concave): `s p` lies above its chord, so no root.
//! - the same sign, `s p` convex: a root needs `s p` to dip below zero between decreasing and
//!   increasing ends. Newton from `a` again moves monotonically towards the first root if there
//!   is one; the piece has none once an iterate passes the minimum (`s p' >= 0`) or once the
//!   tangents at the iterate and at `b` meet above zero (their zeros, the two Newton steps,
//!   do not overlap), which excludes a clear miss in a step or two.
//!
//! The signs at `lo`, `hi` and at the split points come from plain Horner values whose rounding
//! error is bounded by `γ Σ|cᵢ||t|ⁱ` ([`HORNER_ERR_REL`]). Where a value is within
//! [`BRACKET_SIGN_MARGIN`] times that bound of zero (a root at the interval's end, or a ray
//! that grazes the surface where it bends; the margin also covers the rounding of the split
//! points themselves), where a Newton iteration does not settle in [`BRACKET_MAX_STEPS`] or
//! leaves its piece, or where the root's error bound (the rounding bound over `|p'|`) exceeds
//! [`BRACKET_ROOT_REL`] of `|t|` (a near-double root), the careful solver
//! [`first_root_in`] answers instead. So does an interval that is not finite, or a
//! polynomial whose terms are outside `[EVAL_SAFE_MIN, EVAL_SAFE_MAX]` at its ends.
//!
//! The roots agree with [`first_root_in`]'s to the error bound above (a few ulps where the
//! root is well conditioned; the unit tests compare them), not bit for bit.

use super::exact::horner;
use super::{EPS, EVAL_SAFE_MAX, EVAL_SAFE_MIN, HORNER_ERR_REL, first_root_in};

/// A sign is trusted where the value exceeds this many times its rounding bound.
pub const BRACKET_SIGN_MARGIN: f64 = 16.0;
/// Newton steps per piece before the careful solver is asked instead.
pub const BRACKET_MAX_STEPS: usize = 48;
/// The careful solver answers where the bracketed root's error bound (rounding bound of `p`
/// over `|p'|`) exceeds this fraction of the root (a near-double root).
pub const BRACKET_ROOT_REL: f64 = 1.0 / 68_719_476_736.0; // 2⁻³⁶ ≈ 1.5e-11

/// `p` at `t`: value, derivative and the rounding bound of the value.
#[derive(Clone, Copy)]
struct Eval {
    t: f64,
    p: f64,
    dp: f64,
    err: f64,
}

#[inline(always)]
fn eval(c: &[f64; 5], t: f64) -> Eval {
    let (p, dp, pa) = horner(c, t);
    Eval {
        t,
        p,
        dp,
        err: HORNER_ERR_REL * pa,
    }
}

/// The sign of `p` there is certain.
#[inline(always)]
fn sure(e: &Eval) -> bool {
    e.p.abs() > BRACKET_SIGN_MARGIN * e.err
}

/// Why a piece gave no answer of its own.
enum Piece {
    Root(f64),
    None,
    /// Ask the careful solver.
    Unsure,
}

/// The smallest root in `(lo, hi)` of `coeffs[0] t⁴ + … + coeffs[4]` (highest power first), or
/// `None`: the same root as [`first_root_in`] to within its error bound (module docs), with a
/// cheaper common path. Falls back to [`first_root_in`] where that path cannot decide.
pub fn first_root_bracketed(coeffs: [f64; 5], lo: f64, hi: f64) -> Option<f64> {
    if !(lo < hi) {
        return None;
    }
    match bracketed(&coeffs, lo, hi) {
        Piece::Root(t) => Some(t),
        Piece::None => None,
        Piece::Unsure => first_root_in(coeffs, lo, hi),
    }
}

/// [`first_root_bracketed`]'s cheap path (`lo < hi`).
#[inline(always)]
fn bracketed(c: &[f64; 5], lo: f64, hi: f64) -> Piece {
    if !(lo.is_finite() && hi.is_finite() && c.iter().all(|v| v.is_finite())) {
        return Piece::Unsure;
    }
    let (ea, eb) = (eval(c, lo), eval(c, hi));
    let safe = |e: &Eval| {
        (HORNER_ERR_REL * EVAL_SAFE_MIN..=HORNER_ERR_REL * EVAL_SAFE_MAX).contains(&e.err)
    };
    if !(safe(&ea) && safe(&eb) && sure(&ea) && sure(&eb)) {
        return Piece::Unsure;
    }
    // p'' = 12 a t² + 6 b t + 2 c: its roots inside (lo, hi), ascending
    let (qa, qb, qc) = (12.0 * c[0], 6.0 * c[1], 2.0 * c[2]);
    let mut splits = [f64::INFINITY; 2];
    if qa != 0.0 {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc > 0.0 {
            let q = -0.5 * (qb + disc.sqrt().copysign(qb));
            let (r1, r2) = (q / qa, if q != 0.0 { qc / q } else { 0.0 });
            splits = if r1 < r2 { [r1, r2] } else { [r2, r1] };
        }
    } else if qb != 0.0 {
        splits[0] = -qc / qb;
    }
    let mut a = ea;
    for s in splits {
        if !(s > lo && s < hi) {
            continue;
        }
        let es = eval(c, s);
        if !sure(&es) {
            return Piece::Unsure;
        }
        match piece(c, a, es) {
            Piece::None => a = es,
            other => return other,
        }
    }
    piece(c, a, eb)
}

/// The first root on `[a, b]`, where `p` is convex or concave and its signs at both ends are
/// certain (module docs).
#[inline(always)]
fn piece(c: &[f64; 5], a: Eval, b: Eval) -> Piece {
    let m = 0.5 * (a.t + b.t);
    // p'' at the midpoint (constant sign on the piece); zero counts as convex (p is then linear)
    let convex = ((12.0 * c[0] * m + 6.0 * c[1]) * m + 2.0 * c[2]) >= 0.0;
    let (pos_a, pos_b) = (a.p > 0.0, b.p > 0.0);
    if pos_a != pos_b {
        // start where σ p > 0
        let start = if pos_a == convex { a } else { b };
        return newton(c, start, a.t, b.t);
    }
    if pos_a != convex {
        return Piece::None; // s p concave: above its chord
    }
    // s p convex, positive at both ends: a dip needs s p' < 0 at a and > 0 at b
    let s = if pos_a { 1.0 } else { -1.0 };
    if !(s * a.dp < 0.0 && s * b.dp > 0.0) {
        return Piece::None;
    }
    let reach_b = b.p / b.dp; // b's Newton step, leftwards (positive)
    let mut x = a;
    for _ in 0..BRACKET_MAX_STEPS {
        let next = x.t - x.p / x.dp; // rightwards
        if !(next < b.t - reach_b) {
            // the tangents at x and b (below s p, which is convex) meet above zero
            return if next.is_nan() {
                Piece::Unsure
            } else {
                Piece::None
            };
        }
        let e = eval(c, next);
        if !(s * e.p > e.err) {
            // at the first root within rounding, or (rounding) just past it
            return if s * e.p < -e.err {
                newton(c, x, x.t, next)
            } else {
                newton(c, e, x.t, b.t)
            };
        }
        if !(s * e.dp < 0.0) {
            // past the minimum and still positive: s p >= the tangent at x before, increasing after
            return Piece::None;
        }
        if !(next > x.t) {
            return Piece::Unsure;
        }
        x = e;
    }
    Piece::Unsure
}

/// Newton's iteration from `x` (where `σ p > 0`: monotone, towards the one root in `(lo, hi)`);
/// the last step is taken without evaluating after it.
#[inline(always)]
fn newton(c: &[f64; 5], mut x: Eval, lo: f64, hi: f64) -> Piece {
    for _ in 0..BRACKET_MAX_STEPS {
        let step = -x.p / x.dp;
        let next = x.t + step;
        if !(next > lo && next < hi) {
            return Piece::Unsure;
        }
        if !(x.p.abs() > x.err && step.abs() > 4.0 * EPS * next.abs()) {
            return accept(next, &x);
        }
        x = eval(c, next);
    }
    Piece::Unsure
}

/// The root `t`, a Newton step from `e`, if its error bound (the rounding bound at `e` over
/// `|p'|`) is small (module docs).
#[inline(always)]
fn accept(t: f64, e: &Eval) -> Piece {
    if e.err <= BRACKET_ROOT_REL * t.abs() * e.dp.abs() {
        Piece::Root(t)
    } else {
        Piece::Unsure
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::SplitMix64;

    /// Coefficients (highest first) of `lead ∏ (t − rᵢ)` over `roots`, times `(t² + p t + q)`
    /// for each pair in `pairs` (complex where `p² < 4q`).
    fn product(lead: f64, roots: &[f64], pairs: &[(f64, f64)]) -> [f64; 5] {
        let mut c = vec![lead];
        let mul = |c: &Vec<f64>, f: &[f64]| {
            let mut out = vec![0.0; c.len() + f.len() - 1];
            for (i, a) in c.iter().enumerate() {
                for (j, b) in f.iter().enumerate() {
                    out[i + j] += a * b;
                }
            }
            out
        };
        for &r in roots {
            c = mul(&c, &[1.0, -r]);
        }
        for &(p, q) in pairs {
            c = mul(&c, &[1.0, p, q]);
        }
        let mut out = [0.0; 5];
        out[5 - c.len()..].copy_from_slice(&c);
        out
    }

    #[test]
    fn agrees_with_the_careful_solver() {
        let mut rng = SplitMix64::new(11);
        let (mut cheap, mut total, mut hits) = (0usize, 0usize, 0usize);
        for i in 0..200_000 {
            let lead = rng.range(0.1, 10.0) * if i % 3 == 0 { -1.0 } else { 1.0 };
            let real = (i % 5) as usize % 3 * 2; // 0, 2 or 4 real roots
            let roots: Vec<f64> = (0..real).map(|_| rng.range(-4.0, 4.0)).collect();
            let pairs: Vec<(f64, f64)> = (0..(4 - real) / 2)
                .map(|_| {
                    let (m, w) = (rng.range(-4.0, 4.0), rng.range(0.01, 2.0));
                    (-2.0 * m, m * m + w * w)
                })
                .collect();
            let c = product(lead, &roots, &pairs);
            let (lo, hi) = {
                let (a, b) = (rng.range(-5.0, 5.0), rng.range(-5.0, 5.0));
                (a.min(b), a.max(b))
            };
            let careful = first_root_in(c, lo, hi);
            let fast = first_root_bracketed(c, lo, hi);
            total += 1;
            hits += careful.is_some() as usize;
            cheap += !matches!(bracketed(&c, lo, hi), Piece::Unsure) as usize;
            match (careful, fast) {
                (None, None) => {}
                (Some(a), Some(b)) => assert!(
                    (a - b).abs() <= 1e-10 * a.abs().max(1.0),
                    "{c:?} on ({lo}, {hi}): {a} against {b}"
                ),
                _ => panic!("{c:?} on ({lo}, {hi}): {careful:?} against {fast:?}"),
            }
        }
        assert!(hits > total / 4, "{hits} of {total} intervals hold a root");
        assert!(
            cheap as f64 >= 0.99 * total as f64,
            "the cheap path answered {cheap} of {total}"
        );
    }

    #[test]
    fn touching_and_end_roots_go_to_the_careful_solver() {
        // a double root at 1 (the graph touches the ray): the cheap path cannot tell a touch
        // from a near miss, the careful solver reports it
        let c = product(1.0, &[1.0, 1.0], &[(0.0, 4.0)]);
        assert!(matches!(bracketed(&c, 0.0, 3.0), Piece::Unsure));
        let t = first_root_bracketed(c, 0.0, 3.0).expect("the double root");
        assert!((t - 1.0).abs() < 1e-7, "{t}");
        // a root at the interval's start is not in the open interval
        let c = product(2.0, &[0.5, 2.0], &[(1.0, 3.0)]);
        assert!(matches!(bracketed(&c, 0.5, 3.0), Piece::Unsure));
        assert_eq!(
            first_root_bracketed(c, 0.5, 3.0),
            first_root_in(c, 0.5, 3.0)
        );
        // a clear miss and a clear hit take the cheap path
        assert!(matches!(bracketed(&c, 2.5, 3.0), Piece::None));
        match bracketed(&c, 1.0, 3.0) {
            Piece::Root(t) => assert!((t - 2.0).abs() <= 4.0 * EPS, "{t}"),
            _ => panic!("no cheap root"),
        }
        // non-finite input and an infinite interval
        assert_eq!(
            first_root_bracketed([f64::NAN, 0.0, 0.0, 0.0, 1.0], 0.0, 1.0),
            None
        );
        assert_eq!(
            first_root_bracketed(c, 1.0, f64::INFINITY),
            first_root_in(c, 1.0, f64::INFINITY)
        );
    }
}
