//! Perspective-three-point depths: fitting a triangle of given side lengths into a pyramid of
//! three rays (the thesis's *Methode der kollinearen Dreiecke*, §3.10–3.11).
//!
//! # Problem
//!
//! An eye `E`, three rays from it with directions `a, b, c`, and a triangle with side lengths
//! `|AB|, |BC|, |CA|`. Find depths `x, y, z > 0` such that `X = E + x a`, `Y = E + y b`,
//! `Z = E + z c` form a triangle congruent to the given one:
//!
//! ```text
//! Q_ab = x² − 2(a·b) x y + y² = |AB|²
//! Q_bc = y² − 2(b·c) y z + z² = |BC|²
//! Q_ca = z² − 2(c·a) z x + x² = |CA|²
//! ```
//!
//! There are at most four solutions with all depths positive (eight algebraic ones, in pairs
//! `±(x, y, z)`). Only depths are computed; no pose. The ray directions need not be unit
//! length: they are normalised here and the depths are distances from `E` along the
//! normalised rays.
//!
//! # Conventions (both solvers)
//!
//! * **Scale.** The squared sides are divided by the largest one (`|AB|² : |BC|² : |CA|²`
//!   with maximum 1) and the depths multiplied back by the largest side at the end, so every
//!   tolerance below is relative and the solvers are exactly scale-invariant (up to rounding).
//! * **Accurate small angles.** `1 − a·b` is computed as `|a − b|²/2` (no cancellation for
//!   nearly parallel rays) and each equation is evaluated as
//!   `Q_ab = (x − y)² + 2(1 − a·b) x y`, which has only non-negative terms for acute ray
//!   angles. [`residual`] uses the same form.
//! * **Polish.** Every candidate is refined by Newton's method on the three equations (the
//!   Gauss–Newton step of a square system), at most [`POLISH_MAX_ITERS`] steps, each accepted
//!   only if it reduces the residual and moves the point by less than [`POLISH_MAX_STEP_REL`].
//! * **Output.** A candidate is returned only if all depths are finite and `> 0` and its
//!   [`residual`] is at most [`ACCEPT_RESIDUAL`]. Candidates closer than [`DEDUP_REL`] are
//!   reported once. Solutions are sorted by ascending `x` (then `y`). Bad input (non-finite
//!   or zero rays, sides not finite and `> 0`) gives no solutions; no NaN or ∞ is ever
//!   returned.
//!
//! # Default: [`solve_lambda_twist`] (after Persson & Nordberg 2018, Ding et al. 2023)
//!
//! Write `Q_k(Λ) = Λᵀ M_k Λ` with `Λ = (x, y, z)`. Every combination `D = Σ λ_k M_k` with
//! `Σ λ_k s_k = 0` (`s_k` the squared sides) satisfies `ΛᵀDΛ = 0` at every solution: the
//! solutions (as rays in `Λ`-space) are the base points of a pencil of conics, spanned by
//! `D₁ = s_j M_i − s_i M_j`, `D₂ = s_l M_i − s_i M_l` (`i` the longest side; this keeps the two
//! generators well separated). A degenerate member `D₀ = D₁ + γ D₂` (`det D₀ = 0`, a cubic in
//! `γ`, written in `γ` or `1/γ`, whichever has the larger leading coefficient) is a pair of
//! planes through the origin, each containing two of the base points. All real roots of the
//! cubic are computed and the member that is *most clearly* a pair of real planes is chosen:
//! the largest `−tr(adj D₀)/‖D₀‖²` (`tr adj` is the product of the two non-zero eigenvalues,
//! negative exactly when they have opposite signs). This is Ding et al.'s refinement of
//! Lambda Twist's "any root": with two real solutions only one real root gives real planes,
//! and picking it by this measure also keeps the split well conditioned near transitions.
//!
//! **Small-angle preconditioning.** The pencil is formed in coordinates `μ` with
//! `Λ = B μ`, `B = [u₀/σ, u₁, u₂]`, `u₀ ∝ (1,1,1)`, `u₁, u₂` spanning depth differences and
//! `σ = √max(1 − cos)` (see `Precond`). For a narrow ray pyramid (a small triangle far away)
//! the raw conic entries are `O(1)` while the information sits in `1 − cos = O(θ²)`; in `μ`
//! every entry and every solution coordinate is `O(1)` and the `O(θ²)` terms enter without
//! cancellation. Without it the default solver missed 3 226 of the 10⁶ stress instances;
//! with it none. The cubic is solved in closed form (`cubic_real_roots`, Newton-refined,
//! falling back to [`crate::geom::poly::solve_cubic`] on any non-finite intermediate).
//!
//! The split: the null vector `n` of `D₀` is its largest adjugate column; in an orthonormal
//! basis `e₁, e₂` of `n^⊥` the restriction of `D₀` is a binary quadratic form whose two root
//! directions `w₁, w₂` give the planes `span(n, w_k)`. (A rank-one `D₀` — a double plane —
//! is handled as the single plane `p^⊥`; a semidefinite `D₀`, possible only when the problem
//! has at most one real solution, contributes just the direction `n`.) On each plane
//! `Λ = α n + β w`, the pencil generator with the larger restriction gives a binary
//! quadratic form in `(α, β)`, solved with the cancellation-free formula as homogeneous
//! directions (no division by a possibly tiny leading coefficient); a discriminant within
//! [`DOUBLE_ROOT_REL`] below zero counts as a double root (the danger cylinder, where two
//! solutions merge). Each direction `d` is scaled by `t = √(Σ s_k / Σ Q_k(d))` — the
//! denominator is `|X−Y|² + |Y−Z|² + |Z−X|²` at unit scale, positive definite for distinct
//! rays — and given the sign that makes its depths positive, then polished.
//!
//! # Comparison: [`solve_quartic`] (the thesis's quartic route, Grunert's elimination)
//!
//! With the depth ratios `u = y/x`, `v = z/x`, eliminating `x²` gives two equations that are
//! quadratic in `v` with the same leading coefficient `s_ab`:
//!
//! ```text
//! P(v) = s_ab v² − 2 s_ab (c·a) v + s_ab − s_ca (1 − 2(a·b) u + u²)         = 0
//! R(v) = s_ab v² − 2 s_ab (b·c) u v + s_ab u² − s_bc (1 − 2(a·b) u + u²)    = 0
//! ```
//!
//! Their resultant in `v`, divided by `s_ab`, is a quartic in `u`:
//! `s_ab (r₀ − p₀)² − (r₁ − p₁)(p₁ r₀ − p₀ r₁)` (`p_i, r_i` the coefficients of `vⁱ`). The
//! coefficients are formed in code by polynomial arithmetic from these definitions (the
//! printed Mathematica coefficients of the thesis contain typos and are not used). The
//! quartic is solved with [`crate::geom::poly::solve_quartic`]; for each root `u > 0`,
//! `P − R` is linear in `v` and gives `v`, falling back to both roots of `P(v) = 0` where
//! that linear coefficient vanishes; then `x = √(s_ab / ((u − 1)² + 2(1 − a·b) u))`,
//! `y = u x`, `z = v x`, and the same polish and acceptance as above. The elimination
//! squares the conditioning, so this route is less accurate near degenerate configurations
//! (see the stress test for measured success counts).

// `!(x > y)` is used on purpose: it is true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::DVec3;

use crate::geom::poly;

/// Machine epsilon of `f64`, the unit of the relative tolerances below.
const EPS: f64 = f64::EPSILON;

/// `max(a, b)` as one `maxsd` (`f64::max` costs five instructions for its NaN rule). A NaN in
/// `a` is dropped; every caller checks finiteness where a NaN could arise (see the module docs'
/// "Output").
#[inline(always)]
fn fmax(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// Largest absolute value of three.
#[inline(always)]
fn amax3(a: f64, b: f64, c: f64) -> f64 {
    fmax(fmax(a.abs(), b.abs()), c.abs())
}

/// A ray whose squared length is within this of 1 is taken as unit as it is (a few rounding
/// errors of a normalised vector; dimensionless).
const UNIT_INPUT_REL: f64 = 4.0 * EPS;

/// Most solutions a P3P problem has with all depths positive.
pub const MAX_SOLUTIONS: usize = 4;

/// Largest [`residual`] (dimensionless: `|Q_k − s_k| / s_k`, maximised over the three
/// equations) of a returned solution. Well-conditioned solutions polish to a few `ε`; the
/// margin admits merged (double) solutions on the danger cylinder, where Newton converges
/// only linearly.
pub const ACCEPT_RESIDUAL: f64 = 1e-9;

/// Two solutions whose depths differ by at most `DEDUP_REL · max(x, y, z)` are one solution
/// (dimensionless). Genuinely distinct solutions that close are a merged double solution,
/// and either copy is accurate to this tolerance.
pub const DEDUP_REL: f64 = 1e-8;

/// A binary quadratic form `A α² + 2B αβ + C β²` whose discriminant `B² − AC` is negative but
/// no smaller than `−DOUBLE_ROOT_REL · max(|A|, |B|, |C|)²` is treated as having a double
/// root (dimensionless). Rounding in the cubic root and the split puts a merged pair of
/// solutions slightly on the complex side; a spurious double root costs one polish and is
/// then rejected by [`ACCEPT_RESIDUAL`].
pub const DOUBLE_ROOT_REL: f64 = 1e-8;

/// A degenerate conic whose largest adjugate column has squared norm below
/// `RANK1_REL · ‖D₀‖⁴` (Frobenius norm) counts as rank one, a double plane (dimensionless).
pub const RANK1_REL: f64 = 1e-16;

/// Before polishing, a candidate is dropped when a depth is below
/// `−NEG_DEPTH_REL · max(|x|, |y|, |z|)` (dimensionless); the sign is decided finally after
/// polishing (depths must then be `> 0`).
pub const NEG_DEPTH_REL: f64 = 1e-6;

/// Maximum Newton steps per candidate.
pub const POLISH_MAX_ITERS: usize = 5;

/// A Newton step longer than `POLISH_MAX_STEP_REL · max(x, y, z)` is refused (dimensionless):
/// polishing is local and must not jump to a neighbouring solution.
pub const POLISH_MAX_STEP_REL: f64 = 0.25;

/// Polishing stops once the residual is at most this (dimensionless, a few rounding errors).
pub const POLISH_DONE: f64 = 4.0 * EPS;

/// A Newton step is not taken when `|det J|` is at most `JACOBIAN_SINGULAR_REL` times the
/// product of the Jacobian's row norms (dimensionless): the system is singular in rounding.
pub const JACOBIAN_SINGULAR_REL: f64 = EPS;

/// Depths of the three triangle vertices along the rays `a`, `b`, `c` (distances from the
/// eye, same length unit as the sides).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Depths {
    /// Depth along `a` (vertex A).
    pub x: f64,
    /// Depth along `b` (vertex B).
    pub y: f64,
    /// Depth along `c` (vertex C).
    pub z: f64,
}

impl Depths {
    fn from_arr(l: [f64; 3]) -> Self {
        Self {
            x: l[0],
            y: l[1],
            z: l[2],
        }
    }
}

/// Up to [`MAX_SOLUTIONS`] solutions, stored inline (no heap allocation), sorted by ascending
/// `x` then `y`. Every depth is finite and `> 0`.
#[derive(Clone, Copy, Default)]
pub struct P3pSolutions {
    sols: [Depths; MAX_SOLUTIONS],
    res: [f64; MAX_SOLUTIONS],
    len: usize,
}

impl P3pSolutions {
    /// The solutions.
    pub fn as_slice(&self) -> &[Depths] {
        &self.sols[..self.len]
    }

    /// Number of solutions (0 to 4).
    pub fn len(&self) -> usize {
        self.len
    }

    /// `true` when there is no solution.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Iterates over the solutions.
    pub fn iter(&self) -> core::slice::Iter<'_, Depths> {
        self.as_slice().iter()
    }

    /// The [`residual`] of each solution, in the same order.
    pub fn residuals(&self) -> &[f64] {
        &self.res[..self.len]
    }

    /// Adds a polished solution unless it duplicates one already present (then the one with
    /// the lower residual is kept). When full, a better solution replaces the worst.
    fn insert(&mut self, l: [f64; 3], r: f64) {
        let m = fmax(fmax(l[0], l[1]), l[2]);
        for i in 0..self.len {
            let s = self.sols[i];
            let d = amax3(s.x - l[0], s.y - l[1], s.z - l[2]);
            if d <= DEDUP_REL * m {
                if r < self.res[i] {
                    self.sols[i] = Depths::from_arr(l);
                    self.res[i] = r;
                }
                return;
            }
        }
        if self.len < MAX_SOLUTIONS {
            self.sols[self.len] = Depths::from_arr(l);
            self.res[self.len] = r;
            self.len += 1;
        } else {
            let mut worst = 0;
            for i in 1..MAX_SOLUTIONS {
                if self.res[i] > self.res[worst] {
                    worst = i;
                }
            }
            if r < self.res[worst] {
                self.sols[worst] = Depths::from_arr(l);
                self.res[worst] = r;
            }
        }
    }

    fn sort(&mut self) {
        // Insertion sort of at most four entries.
        for i in 1..self.len {
            let mut j = i;
            while j > 0 {
                let (p, q) = (self.sols[j - 1], self.sols[j]);
                if (p.x, p.y) > (q.x, q.y) {
                    self.sols.swap(j - 1, j);
                    self.res.swap(j - 1, j);
                    j -= 1;
                } else {
                    break;
                }
            }
        }
    }
}

impl core::fmt::Debug for P3pSolutions {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_list().entries(self.as_slice()).finish()
    }
}

impl<'a> IntoIterator for &'a P3pSolutions {
    type Item = &'a Depths;
    type IntoIter = core::slice::Iter<'a, Depths>;
    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

// ---------------------------------------------------------------------------------------------
// Normalised problem
// ---------------------------------------------------------------------------------------------

/// Vertex index pairs of the equations `ab`, `bc`, `ca`.
const PAIRS: [(usize, usize); 3] = [(0, 1), (1, 2), (2, 0)];

/// The problem in normalised units (largest side 1).
#[derive(Clone, Copy)]
struct Problem {
    /// Cosines `a·b, b·c, c·a` (as `1 − k`).
    c: [f64; 3],
    /// `1 − cos` per equation, from `|u − v|²/2`.
    k: [f64; 3],
    /// Squared sides divided by the largest squared side.
    s: [f64; 3],
    /// `1/s` per equation.
    inv_s: [f64; 3],
    /// Largest side (the unit of normalised depths).
    scale: f64,
}

impl Problem {
    fn new(a: DVec3, b: DVec3, c: DVec3, ab: f64, bc: f64, ca: f64) -> Option<Self> {
        let sides = [ab, bc, ca];
        if !sides.iter().all(|s| s.is_finite() && *s > 0.0) {
            return None;
        }
        let unit = |v: DVec3| {
            let l2 = v.length_squared();
            // already unit (the usual P3P input): keep it as it is, saving a root and a division
            if (l2 - 1.0).abs() <= UNIT_INPUT_REL {
                return Some(v);
            }
            let l = l2.sqrt();
            if l.is_finite() && l > 0.0 {
                let u = v * (1.0 / l);
                if u.is_finite() { Some(u) } else { None }
            } else {
                None
            }
        };
        let (ua, ub, uc) = (unit(a)?, unit(b)?, unit(c)?);
        let k = [
            0.5 * (ua - ub).length_squared(),
            0.5 * (ub - uc).length_squared(),
            0.5 * (uc - ua).length_squared(),
        ];
        let scale = fmax(fmax(ab, bc), ca);
        let inv_scale = 1.0 / scale;
        let mut s = [0.0; 3];
        let mut inv_s = [0.0; 3];
        for i in 0..3 {
            let r = sides[i] * inv_scale;
            s[i] = r * r;
            if !(s[i] > 0.0) {
                return None; // a side underflows next to the largest: degenerate input
            }
            inv_s[i] = 1.0 / s[i];
        }
        Some(Self {
            c: [1.0 - k[0], 1.0 - k[1], 1.0 - k[2]],
            k,
            s,
            inv_s,
            scale,
        })
    }

    /// `Q_k(l) − s_k` for the three equations, in the accurate form.
    #[inline(always)]
    fn f(&self, l: &[f64; 3]) -> [f64; 3] {
        let mut out = [0.0; 3];
        for (e, &(p, q)) in PAIRS.iter().enumerate() {
            let d = l[p] - l[q];
            out[e] = d * d + 2.0 * self.k[e] * l[p] * l[q] - self.s[e];
        }
        out
    }

    /// Max relative residual `|Q_k − s_k| / s_k` (NaN-safe: non-finite gives ∞).
    #[inline(always)]
    fn residual(&self, l: &[f64; 3]) -> f64 {
        self.rel_max(&self.f(l))
    }

    /// [`Self::residual`] from the equations' values `f = Q − s`.
    #[inline(always)]
    fn rel_max(&self, f: &[f64; 3]) -> f64 {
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

    /// `Σ_k Q_k(l)`, positive definite for distinct rays.
    #[inline(always)]
    fn q_sum(&self, l: &[f64; 3]) -> f64 {
        let mut t = 0.0;
        for (e, &(p, q)) in PAIRS.iter().enumerate() {
            let d = l[p] - l[q];
            t += d * d + 2.0 * self.k[e] * l[p] * l[q];
        }
        t
    }

    /// `Σ λ_k M_k` in the preconditioned coordinates `μ` of [`Precond`]: `Bᵀ (Σ λ_k M_k) B`.
    ///
    /// `M_k = d dᵀ + k_k (e_p e_qᵀ + e_q e_pᵀ)` with `d = e_p − e_q`; `d ⊥ (1, 1, 1)`, so the
    /// `d dᵀ` parts have an exactly zero first row and column in the `μ` basis and are formed
    /// only on the difference block; the small-angle terms `k_k` enter without cancellation.
    #[inline(always)]
    fn combo_pre(&self, lam: [f64; 3], pre: &Precond) -> Sym3 {
        // Difference part R = Σ λ_k d_k d_kᵀ on the (u1, u2) block. With u1 = (1,−1,0)/√2,
        // u2 = (1,1,−2)/√6: d_ab·u = (√2, 0), d_bc·u = (−1/√2, 3/√6), d_ca·u = (−1/√2, −3/√6).
        const R2: f64 = core::f64::consts::SQRT_2;
        const H: f64 = core::f64::consts::FRAC_1_SQRT_2;
        const T6: f64 = 1.224_744_871_391_589; // 3/√6 = √(3/2)
        let du = [(R2, 0.0), (-H, T6), (-H, -T6)];
        let mut r11 = 0.0;
        let mut r12 = 0.0;
        let mut r22 = 0.0;
        for e in 0..3 {
            let (p, q) = du[e];
            r11 += lam[e] * p * p;
            r12 += lam[e] * p * q;
            r22 += lam[e] * q * q;
        }
        // Small-angle part K: zero diagonal, K_pq = λ_k k_k. Its congruence with the
        // orthonormal U = [u0 u1 u2], written out (u_iᵀ K u_j = Σ_{p<q} K_pq (u_ip u_jq + u_iq u_jp)).
        let kab = lam[0] * self.k[0];
        let kbc = lam[1] * self.k[1];
        let kca = lam[2] * self.k[2];
        const S6: f64 = 0.408_248_290_463_863; // 1/√6
        const S3: f64 = 0.577_350_269_189_625_8; // 1/√3
        const S18: f64 = 0.235_702_260_395_515_84; // 1/(3√2)
        let k00 = (2.0 / 3.0) * (kab + kbc + kca);
        let k01 = (kca - kbc) * S6;
        let k02 = (2.0 * kab - kbc - kca) * S18;
        let k11 = -kab;
        let k12 = (kbc - kca) * S3;
        let k22 = (kab - 2.0 * (kbc + kca)) * (1.0 / 3.0);
        // B = [u0, σ u1, σ u2] (σ² times the congruence with [u0/σ, u1, u2]: the same pencil)
        let (sg, s2) = (pre.sigma, pre.sigma2);
        Sym3 {
            d: [k00, s2 * (r11 + k11), s2 * (r22 + k22)],
            o: [k01 * sg, s2 * (r12 + k12), k02 * sg],
        }
    }

    /// Scales a direction to satisfy `Σ Q_k = Σ s_k` with positive depth sum, then applies
    /// the pre-polish sign filter.
    #[inline(always)]
    fn scale_direction(&self, d: [f64; 3]) -> Option<[f64; 3]> {
        let qs = self.q_sum(&d);
        let t2 = (self.s[0] + self.s[1] + self.s[2]) / qs;
        if !(t2 > 0.0 && t2.is_finite()) {
            return None;
        }
        let t = t2.sqrt().copysign(d[0] + d[1] + d[2]);
        let l = [t * d[0], t * d[1], t * d[2]];
        let m = amax3(l[0], l[1], l[2]);
        let floor = -NEG_DEPTH_REL * m;
        if l[0] < floor || l[1] < floor || l[2] < floor || !(m + l[0] + l[1] + l[2]).is_finite() {
            return None;
        }
        Some(l)
    }

    /// Newton polish; returns the polished point and its residual.
    fn polish(&self, mut l: [f64; 3]) -> ([f64; 3], f64) {
        let mut f = self.f(&l);
        let mut r = self.rel_max(&f);
        let [c0, c1, c2] = self.c;
        for _ in 0..POLISH_MAX_ITERS {
            if r <= POLISH_DONE {
                break;
            }
            let (x, y, z) = (l[0], l[1], l[2]);
            // J = [[a0, a1, 0], [0, b1, b2], [e0, 0, e2]]
            let (a0, a1) = (2.0 * (x - c0 * y), 2.0 * (y - c0 * x));
            let (b1, b2) = (2.0 * (y - c1 * z), 2.0 * (z - c1 * y));
            let (e0, e2) = (2.0 * (x - c2 * z), 2.0 * (z - c2 * x));
            let det = a0 * b1 * e2 + a1 * b2 * e0;
            let norm2 = (a0 * a0 + a1 * a1) * (b1 * b1 + b2 * b2) * (e0 * e0 + e2 * e2);
            if !(det * det > JACOBIAN_SINGULAR_REL * JACOBIAN_SINGULAR_REL * norm2) {
                break;
            }
            let (f0, f1, f2) = (-f[0], -f[1], -f[2]);
            let inv = 1.0 / det;
            let dx = (f0 * b1 * e2 - a1 * f1 * e2 + a1 * b2 * f2) * inv;
            let dy = (a0 * f1 * e2 - a0 * b2 * f2 + f0 * b2 * e0) * inv;
            let dz = (a0 * b1 * f2 + a1 * f1 * e0 - f0 * b1 * e0) * inv;
            let m = amax3(x, y, z);
            if !(amax3(dx, dy, dz) <= POLISH_MAX_STEP_REL * m) || !(dx + dy + dz).is_finite() {
                break;
            }
            let n = [x + dx, y + dy, z + dz];
            let fnew = self.f(&n);
            let rn = self.rel_max(&fnew);
            if !(rn < r) {
                break;
            }
            l = n;
            f = fnew;
            r = rn;
        }
        (l, r)
    }

    /// Polishes a candidate and adds it to `out` if it is acceptable.
    #[inline(always)]
    fn accept(&self, l: [f64; 3], out: &mut P3pSolutions) {
        let (l, r) = self.polish(l);
        if r <= ACCEPT_RESIDUAL
            && l[0] > 0.0
            && l[1] > 0.0
            && l[2] > 0.0
            && l[0].is_finite()
            && l[1].is_finite()
            && l[2].is_finite()
        {
            out.insert(l, r);
        }
    }

    fn finish(&self, mut out: P3pSolutions) -> P3pSolutions {
        // Scale back in place; scaling can overflow only for sides near f64::MAX: drop anything
        // non-finite.
        let mut n = 0;
        for i in 0..out.len {
            let d = out.sols[i];
            let (x, y, z) = (d.x * self.scale, d.y * self.scale, d.z * self.scale);
            if x.is_finite() && y.is_finite() && z.is_finite() && x > 0.0 && y > 0.0 && z > 0.0 {
                out.sols[n] = Depths { x, y, z };
                out.res[n] = out.res[i];
                n += 1;
            }
        }
        out.len = n;
        out.sort();
        out
    }
}

// ---------------------------------------------------------------------------------------------
// Small symmetric 3×3 algebra
// ---------------------------------------------------------------------------------------------

/// Symmetric 3×3 matrix: diagonal `d = (m00, m11, m22)`, off-diagonal `o = (m01, m12, m02)`.
#[derive(Clone, Copy, Debug)]
struct Sym3 {
    d: [f64; 3],
    o: [f64; 3],
}

impl Sym3 {
    #[inline(always)]
    fn det(&self) -> f64 {
        let [a, b, c] = self.d;
        let [x, y, z] = self.o; // m01, m12, m02
        a * (b * c - y * y) - x * (x * c - y * z) + z * (x * y - b * z)
    }

    #[inline(always)]
    fn adj(&self) -> Sym3 {
        let [a, b, c] = self.d;
        let [x, y, z] = self.o;
        Sym3 {
            d: [b * c - y * y, a * c - z * z, a * b - x * x],
            o: [z * y - x * c, x * z - a * y, x * y - b * z],
        }
    }

    /// `tr(A B)` for symmetric `A`, `B`.
    #[inline(always)]
    fn tr_prod(&self, o: &Sym3) -> f64 {
        self.d[0] * o.d[0]
            + self.d[1] * o.d[1]
            + self.d[2] * o.d[2]
            + 2.0 * (self.o[0] * o.o[0] + self.o[1] * o.o[1] + self.o[2] * o.o[2])
    }

    #[inline(always)]
    fn lin(&self, s: f64, o: &Sym3, t: f64) -> Sym3 {
        Sym3 {
            d: [
                s * self.d[0] + t * o.d[0],
                s * self.d[1] + t * o.d[1],
                s * self.d[2] + t * o.d[2],
            ],
            o: [
                s * self.o[0] + t * o.o[0],
                s * self.o[1] + t * o.o[1],
                s * self.o[2] + t * o.o[2],
            ],
        }
    }

    #[inline(always)]
    fn frob2(&self) -> f64 {
        self.tr_prod(self)
    }

    #[inline(always)]
    fn row(&self, i: usize) -> DVec3 {
        let [a, b, c] = self.d;
        let [x, y, z] = self.o;
        match i {
            0 => DVec3::new(a, x, z),
            1 => DVec3::new(x, b, y),
            _ => DVec3::new(z, y, c),
        }
    }

    /// `A v`.
    #[inline(always)]
    fn mul(&self, v: DVec3) -> DVec3 {
        DVec3::new(
            self.d[0] * v.x + self.o[0] * v.y + self.o[2] * v.z,
            self.o[0] * v.x + self.d[1] * v.y + self.o[1] * v.z,
            self.o[2] * v.x + self.o[1] * v.y + self.d[2] * v.z,
        )
    }

    /// The restriction `(uᵀAu, uᵀAw, wᵀAw)` to `span(u, w)`.
    #[inline(always)]
    fn restrict(&self, u: DVec3, w: DVec3) -> (f64, f64, f64) {
        let (au, aw) = (self.mul(u), self.mul(w));
        (u.dot(au), u.dot(aw), w.dot(aw))
    }
}

/// Preconditioned coordinates `μ` with `Λ = B μ`, `B = [u₀/σ, u₁, u₂]`, `u₀ = (1,1,1)/√3`,
/// `u₁ = (1,−1,0)/√2`, `u₂ = (1,1,−2)/√6`, `σ = √max_k(1 − cos)`: for a narrow field of view
/// the depths are nearly equal, the common part `u₀·Λ` is large and the conics' `u₀`
/// entries are `O(1 − cos)`; scaling by `σ` makes every entry and every solution coordinate
/// `O(1)`, so the pencil's degenerate member and its split keep full relative accuracy.
/// (For wide fields of view `σ = O(1)` and this is just a rotation.)
///
/// In code `B = [u₀, σu₁, σu₂] = σ [u₀/σ, u₁, u₂]`: the same directions and a pencil scaled by
/// `σ²`, with no division.
struct Precond {
    sigma: f64,
    sigma2: f64,
}

impl Precond {
    #[inline(always)]
    fn to_depths(&self, m: DVec3) -> [f64; 3] {
        const H: f64 = core::f64::consts::FRAC_1_SQRT_2;
        let c0 = m.x * (1.0 / 3f64.sqrt());
        let u1 = self.sigma * H * m.y;
        let u2 = self.sigma * (1.0 / 6f64.sqrt()) * m.z;
        [c0 + u1 + u2, c0 - u1 + u2, c0 - 2.0 * u2]
    }
}

/// Orthonormal basis of `n^⊥` for unit `n` (Duff et al. 2017, branch-free up to the sign).
#[inline(always)]
fn onb(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1.0f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// [`binary_roots`] skips normalising its coefficients when their largest magnitude is within
/// these bounds (squares and products then stay far from overflow and underflow).
const BINARY_UNSCALED_MIN: f64 = 1e-100;
const BINARY_UNSCALED_MAX: f64 = 1e100;

/// Root directions `(α, β)` of `A α² + 2B αβ + C β² = 0`, as homogeneous pairs (no division).
/// Returns the number found (0, 1 or 2). A discriminant within [`DOUBLE_ROOT_REL`] below zero
/// gives one double root.
#[inline(always)]
fn binary_roots(a: f64, b: f64, c: f64, out: &mut [(f64, f64); 2]) -> usize {
    let m = amax3(a, b, c);
    if !(m > 0.0 && (m + a + b + c).is_finite()) {
        return 0;
    }
    // The roots are homogeneous, so the coefficients need no normalising unless their squares
    // could leave the range of f64 (never for the solver's O(1) forms; the branch is for
    // safety and predictable).
    let (a, b, c, m2) = if (BINARY_UNSCALED_MIN..=BINARY_UNSCALED_MAX).contains(&m) {
        (a, b, c, m * m)
    } else {
        let inv = 1.0 / m;
        (a * inv, b * inv, c * inv, 1.0)
    };
    let disc = b * b - a * c;
    if !(disc >= -DOUBLE_ROOT_REL * m2) {
        return 0;
    }
    let sq = fmax(disc, 0.0).sqrt();
    let q = -(b + sq.copysign(b));
    if q == 0.0 {
        // b = 0 and ac = 0 (within the double-root band): a double root on an axis.
        out[0] = if a.abs() >= c.abs() {
            (0.0, 1.0)
        } else {
            (1.0, 0.0)
        };
        return 1;
    }
    out[0] = (q, a);
    if sq == 0.0 {
        return 1;
    }
    out[1] = (c, q);
    2
}

/// A cube root to about 1e-5 relative: the exponent divided by three in the bit pattern, then
/// one Halley step (cubic convergence). The cubic's roots are Newton-refined after it, so this
/// replaces libm's correctly rounded `cbrt` (a tenth of the solver's time) at no loss.
/// Zero, subnormal and non-finite input take `f64::cbrt`.
#[inline(always)]
fn cbrt_rough(x: f64) -> f64 {
    let a = x.abs();
    if !(f64::MIN_POSITIVE..=f64::MAX).contains(&a) {
        return x.cbrt();
    }
    // bits/3 + (2/3)·bias, with the usual offset that centres the error
    let y = f64::from_bits(a.to_bits() / 3 + 0x2A9F_7893_782D_A1CE);
    let y3 = y * y * y;
    let y = y * (y3 + 2.0 * a) / (2.0 * y3 + a);
    y.copysign(x)
}

/// Real roots of `c₀ γ³ + c₁ γ² + c₂ γ + c₃` by the closed form (Cardano with the
/// cancellation-free choice of cube root when there is one real root; the trigonometric form
/// for the dominant root and deflation to a quadratic when there are three), each refined by
/// Newton steps on the cubic. Cheaper than [`poly::solve_cubic`]; returns `None` (the caller
/// then uses `poly::solve_cubic`) when the leading coefficient vanishes or an intermediate is
/// not finite. Root accuracy only steers the choice of the degenerate conic; the split and
/// the polish do not depend on it beyond that.
#[inline(always)]
fn cubic_real_roots(c: [f64; 4]) -> Option<([f64; 3], usize)> {
    if !(c[0] != 0.0) {
        return None;
    }
    let inv = 1.0 / c[0];
    let (b, cc, d) = (c[1] * inv, c[2] * inv, c[3] * inv);
    let b3 = b * (1.0 / 3.0);
    let p = cc - b * b3;
    let q = (2.0 / 27.0) * b * b * b - b3 * cc + d;
    let disc = 0.25 * q * q + (p * p * p) * (1.0 / 27.0);
    if !disc.is_finite() {
        return None;
    }
    let newton = |mut x: f64| {
        for _ in 0..2 {
            let f = ((x + b) * x + cc) * x + d;
            let df = (3.0 * x + 2.0 * b) * x + cc;
            if df != 0.0 {
                let nx = x - f / df;
                if nx.is_finite() {
                    x = nx;
                }
            }
        }
        x
    };
    let mut out = [0.0; 3];
    if disc > 0.0 {
        // One real root: u³ = −q/2 − sign(q)√disc (no cancellation), t = u − p/(3u).
        let u = cbrt_rough(-0.5 * q - disc.sqrt().copysign(q));
        let t = if u != 0.0 { u - p / (3.0 * u) } else { 0.0 };
        out[0] = newton(t - b3);
        return if out[0].is_finite() {
            Some((out, 1))
        } else {
            None
        };
    }
    // Three real roots (p ≤ 0): dominant t = 2√(−p/3)·cos(θ/3) with the sign of −q.
    let m = fmax(-p * (1.0 / 3.0), 0.0).sqrt();
    let arg = if m > 0.0 {
        (-0.5 * q / (m * m * m)).clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let t = 2.0 * m * (arg.abs().acos() * (1.0 / 3.0)).cos();
    let r = newton(t.copysign(-q) - b3);
    // Deflate: γ² + (b + r) γ + (cc + r (b + r)).
    let e1 = b + r;
    let e0 = cc + r * e1;
    out[0] = r;
    let dq = 0.25 * e1 * e1 - e0;
    let mut n = 1;
    if dq >= 0.0 {
        let w = -0.5 * e1 - dq.sqrt().copysign(e1);
        if w != 0.0 {
            out[1] = newton(w);
            out[2] = newton(e0 / w);
            n = 3;
        } else {
            out[1] = newton(0.0);
            n = 2;
        }
    }
    if out[..n].iter().all(|x| x.is_finite()) {
        Some((out, n))
    } else {
        None
    }
}

// ---------------------------------------------------------------------------------------------
// Default solver
// ---------------------------------------------------------------------------------------------

/// All solutions with positive depths, by the Lambda-Twist-class pencil/conic-split method
/// (see the module docs). The default solver.
///
/// `a, b, c`: ray directions from the eye (any non-zero length; normalised here). `ab, bc, ca`:
/// the triangle's side lengths `|AB|, |BC|, |CA|` (finite, `> 0`). Returns up to four
/// solutions, each polished and satisfying the three equations to [`ACCEPT_RESIDUAL`].
pub fn solve_lambda_twist(a: DVec3, b: DVec3, c: DVec3, ab: f64, bc: f64, ca: f64) -> P3pSolutions {
    let mut out = P3pSolutions::default();
    let Some(pb) = Problem::new(a, b, c, ab, bc, ca) else {
        return out;
    };
    // Generators of the pencil, pivoting on the longest side i (s_i = 1).
    let i = if pb.s[0] >= pb.s[1] && pb.s[0] >= pb.s[2] {
        0
    } else if pb.s[1] >= pb.s[2] {
        1
    } else {
        2
    };
    let (j, l) = ((i + 1) % 3, (i + 2) % 3);
    let mut lam1 = [0.0; 3];
    lam1[i] = pb.s[j];
    lam1[j] = -pb.s[i];
    let mut lam2 = [0.0; 3];
    lam2[i] = pb.s[l];
    lam2[l] = -pb.s[i];
    let kmax = fmax(fmax(pb.k[0], pb.k[1]), pb.k[2]);
    if !(kmax > 0.0) {
        return out; // all three rays coincide: no finite solution
    }
    let pre = Precond {
        sigma: kmax.sqrt(),
        sigma2: kmax,
    };
    let d1 = pb.combo_pre(lam1, &pre);
    let d2 = pb.combo_pre(lam2, &pre);

    // det(D1 + γ D2) = k0 + k1 γ + k2 γ² + k3 γ³.
    let (adj1, adj2) = (d1.adj(), d2.adj());
    let k0 = d1.det();
    let k1 = adj1.tr_prod(&d2);
    let k2 = adj2.tr_prod(&d1);
    let k3 = d2.det();
    let flip = k3.abs() < k0.abs();
    let (mut roots_buf, mut n_roots) = ([0.0; 3], 0);
    let coeffs = if flip {
        [k0, k1, k2, k3]
    } else {
        [k3, k2, k1, k0]
    }; // flip: det(μ D1 + D2)
    if let Some((r, n)) = cubic_real_roots(coeffs) {
        roots_buf = r;
        n_roots = n;
    } else {
        let pr = poly::solve_cubic(coeffs[0], coeffs[1], coeffs[2], coeffs[3]);
        for (t, &v) in pr.iter().take(3).enumerate() {
            roots_buf[t] = v;
            n_roots = t + 1;
        }
    }
    let roots = &roots_buf[..n_roots];

    // Choose the member that is most clearly a pair of real planes.
    // (score = num / f2 with f2 > 0, compared by cross-multiplying: no division)
    let mut best: Option<(Sym3, f64, f64)> = None;
    let mut consider = |m: Sym3| {
        let f2 = m.frob2();
        if !(f2 > 0.0 && f2.is_finite()) {
            return;
        }
        let a = m.adj();
        let num = -(a.d[0] + a.d[1] + a.d[2]);
        if best.is_none_or(|(_, bn, bf)| num * bf > bn * f2) {
            best = Some((m, num, f2));
        }
    };
    let member = |r: f64| {
        if flip {
            d1.lin(r, &d2, 1.0)
        } else {
            d1.lin(1.0, &d2, r)
        }
    };
    for &r in roots {
        consider(member(r));
    }
    if roots.is_empty() {
        // The pencil is degenerate throughout (det vanishes identically): any member is.
        consider(d1);
        consider(d2);
    }
    let Some((d0, _, _)) = best else {
        return out;
    };

    // Split D0 into planes.
    let f2 = d0.frob2();
    let adj0 = d0.adj();
    let cols = [adj0.row(0), adj0.row(1), adj0.row(2)];
    let mut ci = 0;
    for t in 1..3 {
        if cols[t].length_squared() > cols[ci].length_squared() {
            ci = t;
        }
    }
    let nv = cols[ci];
    let mut planes = [(DVec3::ZERO, DVec3::ZERO); 2];
    let mut n_planes = 0;
    let mut point_only: Option<DVec3> = None;
    if !(nv.length_squared() > RANK1_REL * f2 * f2) {
        // Rank one: D0 = ±p pᵀ, the double plane p·Λ = 0.
        let mut ri = 0;
        for t in 1..3 {
            if d0.row(t).length_squared() > d0.row(ri).length_squared() {
                ri = t;
            }
        }
        let p = d0.row(ri).normalize_or_zero();
        if p == DVec3::ZERO {
            return out;
        }
        planes[0] = onb(p);
        n_planes = 1;
    } else {
        let n = nv.normalize();
        // An orthogonal basis of n^⊥ with |e1| = |e2| (so the restriction is the orthonormal
        // one times |e1|², the same roots and relative discriminant), by cross products with
        // the axis along n's smallest component: no division.
        let axis = if n.x.abs() <= n.y.abs() && n.x.abs() <= n.z.abs() {
            DVec3::X
        } else if n.y.abs() <= n.z.abs() {
            DVec3::Y
        } else {
            DVec3::Z
        };
        let e1 = n.cross(axis);
        let e2 = n.cross(e1);
        let (s11, s12, s22) = d0.restrict(e1, e2);
        let mut dirs = [(0.0, 0.0); 2];
        let nd = binary_roots(s11, s12, s22, &mut dirs);
        if nd == 0 {
            point_only = Some(n);
        }
        for &(al, be) in &dirs[..nd] {
            // (w need not be unit: the restrictions below are homogeneous in it)
            let w = al * e1 + be * e2;
            if w != DVec3::ZERO && w.is_finite() {
                planes[n_planes] = (n, w);
                n_planes += 1;
            }
        }
    }

    if let Some(l) = point_only.and_then(|n| pb.scale_direction(pre.to_depths(n))) {
        pb.accept(l, &mut out);
    }
    for &(u, w) in &planes[..n_planes] {
        // Restrictions of the two generators to span(u, w).
        let h1 = d1.restrict(u, w);
        let h2 = d2.restrict(u, w);
        let m1 = amax3(h1.0, h1.1, h1.2);
        let m2 = amax3(h2.0, h2.1, h2.2);
        let h = if m1 >= m2 { h1 } else { h2 };
        let mut dirs = [(0.0, 0.0); 2];
        let nd = binary_roots(h.0, h.1, h.2, &mut dirs);
        for &(al, be) in &dirs[..nd] {
            let d = al * u + be * w;
            if let Some(l) = pb.scale_direction(pre.to_depths(d)) {
                pb.accept(l, &mut out);
            }
        }
    }
    pb.finish(out)
}

// ---------------------------------------------------------------------------------------------
// Quartic route
// ---------------------------------------------------------------------------------------------

/// Product of polynomials (ascending coefficients) of degrees < N and < M into degree < N+M−1.
#[inline(always)]
fn pmul<const N: usize, const M: usize, const K: usize>(p: [f64; N], q: [f64; M]) -> [f64; K] {
    let mut r = [0.0; K];
    for i in 0..N {
        for j in 0..M {
            r[i + j] += p[i] * q[j];
        }
    }
    r
}

/// Horner evaluation, ascending coefficients.
#[inline(always)]
fn peval<const N: usize>(p: [f64; N], u: f64) -> f64 {
    let mut acc = 0.0;
    for i in (0..N).rev() {
        acc = acc * u + p[i];
    }
    acc
}

/// All solutions with positive depths by the thesis's route: elimination to a quartic in the
/// depth ratio `u = y/x` (Grunert), solved with [`crate::geom::poly::solve_quartic`], then
/// back-substitution, polish and acceptance as in [`solve_lambda_twist`] (module docs).
/// For comparison; less robust near degenerate configurations.
pub fn solve_quartic(a: DVec3, b: DVec3, c: DVec3, ab: f64, bc: f64, ca: f64) -> P3pSolutions {
    let mut out = P3pSolutions::default();
    let Some(pb) = Problem::new(a, b, c, ab, bc, ca) else {
        return out;
    };
    let [s0, s1, s2] = pb.s;
    let [c0, c1, c2] = pb.c;
    // P(v) = s0 v² + p1 v + p0(u),  R(v) = s0 v² + r1(u) v + r0(u).
    let p1 = -2.0 * s0 * c2;
    let p0 = [s0 - s2, 2.0 * s2 * c0, -s2];
    let r1 = [0.0, -2.0 * s0 * c1];
    let r0 = [-s1, 2.0 * s1 * c0, s0 - s1];
    let d0 = [r0[0] - p0[0], r0[1] - p0[1], r0[2] - p0[2]]; // r0 − p0
    let d1 = [r1[0] - p1, r1[1]]; // r1 − p1
    // e = p1 r0 − p0 r1  (degree 3)
    let p0r1: [f64; 4] = pmul(p0, r1);
    let e = [
        p1 * r0[0] - p0r1[0],
        p1 * r0[1] - p0r1[1],
        p1 * r0[2] - p0r1[2],
        -p0r1[3],
    ];
    let d0sq: [f64; 5] = pmul(d0, d0);
    let d1e: [f64; 5] = pmul(d1, e);
    let mut q = [0.0; 5];
    for t in 0..5 {
        q[t] = s0 * d0sq[t] - d1e[t];
    }
    let roots = poly::solve_quartic(q[4], q[3], q[2], q[1], q[0]);
    for &u in roots.iter() {
        if !(u > 0.0) {
            continue;
        }
        let den = (u - 1.0) * (u - 1.0) + 2.0 * pb.k[0] * u;
        let x2 = s0 / den;
        if !(x2 > 0.0 && x2.is_finite()) {
            continue;
        }
        let x = x2.sqrt();
        // (p1 − r1) v = r0 − p0  ⇒  v = d0(u) / (−d1(u)).
        let lin = -peval(d1, u);
        let num = peval(d0, u);
        let lin_scale = p1.abs() + (2.0 * s0 * c1 * u).abs();
        if lin.abs() > DOUBLE_ROOT_REL * lin_scale {
            let v = num / lin;
            pb.accept_scaled(x, u, v, &mut out);
        } else {
            // P − R gives no v: take both roots of P(v) = 0.
            let pv = poly::solve_quadratic(s0, p1, peval(p0, u));
            for &v in pv.iter() {
                pb.accept_scaled(x, u, v, &mut out);
            }
        }
    }
    pb.finish(out)
}

impl Problem {
    #[inline(always)]
    fn accept_scaled(&self, x: f64, u: f64, v: f64, out: &mut P3pSolutions) {
        let l = [x, u * x, v * x];
        let m = amax3(l[0], l[1], l[2]);
        if !(m + l[0] + l[1] + l[2]).is_finite() || l[2] < -NEG_DEPTH_REL * m {
            return;
        }
        self.accept(l, out);
    }
}

/// Max relative residual of the three equations at `sol`:
/// `max_k |Q_k(x, y, z) − s_k| / s_k` with `s_k` the squared sides and `Q_k` evaluated in the
/// accurate form of the module docs (rays normalised). Dimensionless. Bad input (see
/// [`solve_lambda_twist`]) or non-finite depths give `+∞`, never NaN.
pub fn residual(sol: &Depths, a: DVec3, b: DVec3, c: DVec3, ab: f64, bc: f64, ca: f64) -> f64 {
    let Some(pb) = Problem::new(a, b, c, ab, bc, ca) else {
        return f64::INFINITY;
    };
    let l = [sol.x / pb.scale, sol.y / pb.scale, sol.z / pb.scale];
    if !(l[0] + l[1] + l[2]).is_finite() {
        return f64::INFINITY;
    }
    pb.residual(&l)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sym3_det_adj_consistent() {
        let m = Sym3 {
            d: [1.3, -0.7, 2.1],
            o: [0.4, -1.1, 0.25],
        };
        let adj = m.adj();
        // A adj(A) = det(A) I: check the diagonal via rows.
        let det = m.det();
        for i in 0..3 {
            let v = m.row(i).dot(adj.row(i));
            assert!((v - det).abs() < 1e-12, "row {i}: {v} vs {det}");
        }
        // det(A + tB) cubic coefficients.
        let n = Sym3 {
            d: [0.2, 0.9, -0.4],
            o: [-0.3, 0.6, 0.8],
        };
        let t = 0.37;
        let lhs = m.lin(1.0, &n, t).det();
        let rhs =
            m.det() + t * m.adj().tr_prod(&n) + t * t * n.adj().tr_prod(&m) + t * t * t * n.det();
        assert!((lhs - rhs).abs() < 1e-12, "{lhs} vs {rhs}");
    }

    #[test]
    fn newton_step_solves_linear_system() {
        // Check the Cramer formulas by one step from a perturbed exact solution: the
        // residual must drop quadratically.
        let a = DVec3::new(0.1, 0.0, 1.0);
        let b = DVec3::new(-0.2, 0.3, 1.0);
        let c = DVec3::new(0.25, -0.15, 1.0);
        let (x, y, z) = (3.0, 4.0, 2.5);
        let (pa, pbp, pc) = (a.normalize() * x, b.normalize() * y, c.normalize() * z);
        let pr = Problem::new(
            a,
            b,
            c,
            (pa - pbp).length(),
            (pbp - pc).length(),
            (pc - pa).length(),
        )
        .unwrap();
        let s = pr.scale;
        let l = [
            x / s * (1.0 + 1e-4),
            y / s * (1.0 - 2e-4),
            z / s * (1.0 + 1e-4),
        ];
        let r0 = pr.residual(&l);
        let (_, r1) = pr.polish(l);
        assert!(r0 > 1e-5 && r1 < 1e-14, "r0 {r0:e} r1 {r1:e}");
    }
}
