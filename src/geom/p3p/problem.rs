//! What both P3P solvers share: the problem in normalised units (input validation, the
//! small-angle terms, the squared sides over a power of two), the three equations and their
//! residual, the Newton polish and the acceptance test of a candidate, and the final scaling
//! back (see the parent module's "Conventions").

// `!(x > y)` is used on purpose: it is true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::DVec3;

use super::{
    ACCEPT_RESIDUAL, MAX_SOLUTIONS, P3pSolutions, POLISH_DONE, POLISH_MAX_ITERS,
    POLISH_MAX_STEP_REL,
};

/// Machine epsilon of `f64`, the unit of the relative tolerances.
pub(super) const EPS: f64 = f64::EPSILON;

/// A ray whose squared length is within this of 1 is taken as unit as it is (a few rounding
/// errors of a normalised vector; dimensionless).
const UNIT_INPUT_REL: f64 = 4.0 * EPS;

/// `max(a, b)` as one `maxsd` (`f64::max` costs five instructions for its NaN rule). A NaN in
/// `a` is dropped; every caller checks finiteness where a NaN could arise (see the module docs'
/// "Output").
#[inline(always)]
pub(super) fn fmax(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// Largest absolute value of three.
#[inline(always)]
pub(super) fn amax3(a: f64, b: f64, c: f64) -> f64 {
    fmax(fmax(a.abs(), b.abs()), c.abs())
}

/// The problem in normalised units (sides divided by a power of two `scale` at most the
/// largest side, so the squared sides are below 4 and the largest is at least 1). Equation `e`
/// of `ab, bc, ca` couples the depths `l[p], l[q]` with `(p, q)` = `(0, 1), (1, 2), (2, 0)`.
#[derive(Clone, Copy)]
pub(super) struct Problem {
    /// `1 − cos` per equation, from `|u − v|²/2`.
    pub k: [f64; 3],
    /// Squared sides in the normalised unit (below 4, the largest at least 1).
    pub s: [f64; 3],
    /// `1/s` per equation.
    pub inv_s: [f64; 3],
    /// The unit of normalised depths: the power of two at or below the largest side (or the
    /// largest side itself when that is subnormal or within a factor 2 of `f64::MAX`), so that
    /// normalising and scaling back are exact.
    pub scale: f64,
    /// The relabelling applied (see [`Self::new_longest_first`]; 0 for [`Self::new`]).
    pub rotation: usize,
}

// Data-dependent choices below index small arrays (a load from a computed address) rather
// than `if`: the compiler may turn a floating-point `if` into a branch, mispredicted about half
// the time on such choices.

/// The index (0, 1 or 2) of the largest of three (the first of equal ones), without a branch.
#[inline(always)]
pub(super) fn argmax3(v: [f64; 3]) -> usize {
    let i01 = (v[1] > v[0]) as usize;
    let m01 = fmax(v[1], v[0]);
    i01 + (v[2] > m01) as usize * (2 - i01)
}

/// `(2^e, 2^−e)` for the power of two `2^e` at or below `m` (finite, `> 0`), or `(m, 1/m)` when
/// `m` is subnormal or `2^−e` would be (`m ≥ 2^1023`).
#[inline(always)]
fn pow2_floor(m: f64) -> (f64, f64) {
    let e = m.to_bits() >> 52; // biased exponent (m > 0: no sign bit)
    if (1..=2045).contains(&e) {
        (f64::from_bits(e << 52), f64::from_bits((2046 - e) << 52))
    } else {
        (m, 1.0 / m)
    }
}

/// A side length is finite and `> 0`.
#[inline(always)]
fn valid_side(s: f64) -> bool {
    (s > 0.0) & (s <= f64::MAX)
}

/// `|v|² = 1` within [`UNIT_INPUT_REL`].
#[inline(always)]
fn near_unit(v: DVec3) -> bool {
    (v.length_squared() - 1.0).abs() <= UNIT_INPUT_REL
}

/// `v / |v|` if that is finite and `v ≠ 0`.
#[inline(always)]
fn unit(v: DVec3) -> Option<DVec3> {
    let l = v.length();
    let u = v * (1.0 / l);
    (l > 0.0 && u.is_finite()).then_some(u)
}

impl Problem {
    /// Validates and normalises the input; `None` for bad input (a ray zero or not finite, a
    /// side not finite and `> 0`, or a side that underflows next to the largest).
    #[inline(always)]
    pub fn new(a: DVec3, b: DVec3, c: DVec3, ab: f64, bc: f64, ca: f64) -> Option<Self> {
        Self::build([a, b, c], [ab, bc, ca], 0)
    }

    /// [`Self::new`] with the vertices relabelled (cyclically) so that the longest side is
    /// `ab`: vertex `v` of the result is vertex `(v + rotation) % 3` of the input, so the
    /// input's depths are `l[(v + rotation) % 3] = l'[v]`.
    #[inline(always)]
    pub fn new_longest_first(
        a: DVec3,
        b: DVec3,
        c: DVec3,
        ab: f64,
        bc: f64,
        ca: f64,
    ) -> Option<Self> {
        let (rays, sides) = ([a, b, c], [ab, bc, ca]);
        // (NaN sides give some rotation; `build` rejects them)
        let r = argmax3(sides);
        let rot = |i: usize| (i + r) % 3;
        Self::build(
            [rays[rot(0)], rays[rot(1)], rays[rot(2)]],
            [sides[rot(0)], sides[rot(1)], sides[rot(2)]],
            r,
        )
    }

    #[inline(always)]
    fn build(rays: [DVec3; 3], sides: [f64; 3], rotation: usize) -> Option<Self> {
        let [a, b, c] = rays;
        let [ab, bc, ca] = sides;
        // `&` rather than `&&`: one branch for the common all-valid case.
        if !(valid_side(ab) & valid_side(bc) & valid_side(ca)) {
            return None;
        }
        // already unit (the usual P3P input): kept as it is, saving three roots and divisions
        let (ua, ub, uc) = if near_unit(a) & near_unit(b) & near_unit(c) {
            (a, b, c)
        } else {
            (unit(a)?, unit(b)?, unit(c)?)
        };
        let k = [
            0.5 * (ua - ub).length_squared(),
            0.5 * (ub - uc).length_squared(),
            0.5 * (uc - ua).length_squared(),
        ];
        let (scale, inv_scale) = pow2_floor(fmax(fmax(ab, bc), ca));
        let r = [ab * inv_scale, bc * inv_scale, ca * inv_scale];
        let s = [r[0] * r[0], r[1] * r[1], r[2] * r[2]];
        if !((s[0] > 0.0) & (s[1] > 0.0) & (s[2] > 0.0)) {
            return None; // a side underflows next to the largest: degenerate input
        }
        Some(Self {
            k,
            s,
            inv_s: [1.0 / s[0], 1.0 / s[1], 1.0 / s[2]],
            scale,
            rotation,
        })
    }

    /// `Q_k(l) − s_k` for the three equations, in the accurate form.
    #[inline(always)]
    pub fn f(&self, l: &[f64; 3]) -> [f64; 3] {
        let (d0, d1, d2) = (l[0] - l[1], l[1] - l[2], l[2] - l[0]);
        [
            d0 * d0 + 2.0 * self.k[0] * l[0] * l[1] - self.s[0],
            d1 * d1 + 2.0 * self.k[1] * l[1] * l[2] - self.s[1],
            d2 * d2 + 2.0 * self.k[2] * l[2] * l[0] - self.s[2],
        ]
    }

    /// Max relative residual `|Q_k − s_k| / s_k` (NaN-safe: non-finite gives ∞).
    #[inline(always)]
    pub fn residual(&self, l: &[f64; 3]) -> f64 {
        self.rel_max(&self.f(l))
    }

    /// [`Self::residual`] from the equations' values `f = Q − s`.
    #[inline(always)]
    pub fn rel_max(&self, f: &[f64; 3]) -> f64 {
        let r = amax3(
            f[0] * self.inv_s[0],
            f[1] * self.inv_s[1],
            f[2] * self.inv_s[2],
        );
        // the sum carries a NaN that `amax3` may drop
        if (r + f[0] + f[1] + f[2]).is_finite() {
            r
        } else {
            f64::INFINITY
        }
    }

    /// One Newton step on the three equations from `l` with values `f = Q(l) − s`, or `None`
    /// when the step is not finite or longer than [`POLISH_MAX_STEP_REL`]` · max(l)` (which
    /// includes a Jacobian singular in rounding: its step is huge or not finite).
    ///
    /// `J/2 = [[x − c₀y, y − c₀x, 0], [0, y − c₁z, z − c₁y], [x − c₂z, 0, z − c₂x]]`, each entry
    /// written `(x − y) + k₀ y` etc. (no cancellation for nearly parallel rays), solved by
    /// Cramer's rule with `det(J/2) = a₀b₁e₂ + a₁b₂e₀`.
    #[inline(always)]
    fn newton_step(&self, l: &[f64; 3], f: &[f64; 3]) -> Option<[f64; 3]> {
        let [x, y, z] = *l;
        let [k0, k1, k2] = self.k;
        let (xy, yz, zx) = (x - y, y - z, z - x);
        let (a0, a1) = (xy + k0 * y, k0 * x - xy);
        let (b1, b2) = (yz + k1 * z, k1 * y - yz);
        let (e0, e2) = (k2 * z - zx, zx + k2 * x);
        let det = a0 * b1 * e2 + a1 * b2 * e0;
        let inv = -0.5 / det;
        let [f0, f1, f2] = *f;
        let dx = (f0 * b1 * e2 - a1 * f1 * e2 + a1 * b2 * f2) * inv;
        let dy = (a0 * f1 * e2 - a0 * b2 * f2 + f0 * b2 * e0) * inv;
        let dz = (a0 * b1 * f2 + a1 * f1 * e0 - f0 * b1 * e0) * inv;
        let m = amax3(x, y, z);
        if !(amax3(dx, dy, dz) <= POLISH_MAX_STEP_REL * m) || !(dx + dy + dz).is_finite() {
            return None;
        }
        Some([x + dx, y + dy, z + dz])
    }

    /// Newton polish from `l` with values `f = Q(l) − s`; returns the polished point and its
    /// residual. A step is kept only if it lowers the residual; polishing stops at
    /// [`POLISH_DONE`] or after [`POLISH_MAX_ITERS`] steps.
    #[inline(always)]
    pub fn polish(&self, mut l: [f64; 3], mut f: [f64; 3]) -> ([f64; 3], f64) {
        let mut r = self.rel_max(&f);
        for _ in 0..POLISH_MAX_ITERS {
            if r <= POLISH_DONE {
                break;
            }
            let Some(n) = self.newton_step(&l, &f) else {
                break;
            };
            let fnew = self.f(&n);
            let rn = self.rel_max(&fnew);
            if !(rn < r) {
                break;
            }
            (l, f, r) = (n, fnew, rn);
        }
        (l, r)
    }

    /// Polishes a candidate (with its equation values `f`); returns it with its residual if it
    /// is acceptable: residual at most [`ACCEPT_RESIDUAL`], depths finite and `> 0`.
    #[inline(always)]
    pub fn polish_accept(&self, l: [f64; 3], f: [f64; 3]) -> Option<([f64; 3], f64)> {
        let (l, r) = self.polish(l, f);
        // `r` is finite here only if `l` is (see `rel_max`)
        ((r <= ACCEPT_RESIDUAL) & (l[0] > 0.0) & (l[1] > 0.0) & (l[2] > 0.0)).then_some((l, r))
    }

    /// Scales the solutions back to the input's unit (in place; scaling can overflow only for
    /// sides near `f64::MAX`: anything non-finite is dropped), merges duplicates and sorts.
    #[inline(always)]
    pub fn finish(&self, out: &mut P3pSolutions) {
        let mut finite = true;
        for i in 0..MAX_SOLUTIONS {
            let d = &mut out.sols[i];
            (d.x, d.y, d.z) = (d.x * self.scale, d.y * self.scale, d.z * self.scale);
            finite &= (i >= out.len) | (d.x + d.y + d.z).is_finite();
        }
        if !finite {
            let mut n = 0;
            for i in 0..out.len {
                let d = out.sols[i];
                if (d.x + d.y + d.z).is_finite() {
                    out.sols[n] = d;
                    out.res[n] = out.res[i];
                    n += 1;
                }
            }
            out.len = n;
        }
        out.dedupe_and_sort();
    }
}
