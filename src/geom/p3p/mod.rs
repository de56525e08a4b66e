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
//! # Conventions (both solvers; `problem.rs`)
//!
//! * **Scale.** The sides are divided by the power of two at or below the largest one (so the
//!   squared sides are below 4, the largest at least 1) and the depths multiplied back by it
//!   at the end: both steps are exact, every tolerance below is relative, and scaling the
//!   sides by a power of two scales the depths by exactly that (by any other factor, up to
//!   the rounding of the scaled input).
//! * **Accurate small angles.** `1 − a·b` is computed as `|a − b|²/2` (no cancellation for
//!   nearly parallel rays) and each equation is evaluated as
//!   `Q_ab = (x − y)² + 2(1 − a·b) x y`, which has only non-negative terms for acute ray
//!   angles. [`residual`] uses the same form, and so do the Jacobian's entries
//!   (`x − (a·b) y = (x − y) + (1 − a·b) y`).
//! * **Polish.** Every candidate is refined by Newton's method on the three equations (the
//!   Gauss–Newton step of a square system), at most [`POLISH_MAX_ITERS`] steps, stopping once
//!   the residual is at most [`POLISH_DONE`]; a step is taken only if it is finite, moves the
//!   point by less than [`POLISH_MAX_STEP_REL`] (a Jacobian singular in rounding gives a huge
//!   or non-finite step and so is refused too) and reduces the residual.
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
//! generators well separated). The vertices are relabelled (cyclically) so that the longest
//! side is `ab`, which fixes the generators' pattern in code; the depths are labelled back at
//! the end. A degenerate member `D₀ = D₁ + γ D₂` (`det D₀ = 0`, a cubic in `γ`, written in `γ`
//! or `1/γ`, whichever has the larger leading coefficient) is a pair of planes through the
//! origin, each containing two of the base points.
//!
//! **Which member.** With four real base points all three degenerate members are pairs of
//! real planes; with two real and two complex ones the cubic has a single real root, the
//! member that pairs the two real points. So any real root serves in exact arithmetic, and
//! the solver takes the cubic's *dominant* root in closed form (`cubic.rs`: Cardano in
//! homogeneous form, one square root, a seeded cube root and one division, or a polynomial
//! for `cos(acos(·)/3)` with three real roots; then one Halley step). Only where that member
//! is not clearly a pair of real planes (see [`PLANE_PAIR_REL`] and the split) does it search
//! every real root and take the member that is *most clearly* a pair of real planes: the
//! largest `−tr(adj D₀)/‖D₀‖²` (`tr adj` is the product of the two non-zero eigenvalues,
//! negative exactly when they have opposite signs), Ding et al.'s refinement of Lambda
//! Twist's "any root". 214 of the stress test's 10⁶ inputs take that path, none of the
//! benchmark's 2·10⁴.
//!
//! **Small-angle preconditioning.** The pencil is formed in coordinates `μ` with
//! `Λ = B μ`, `B = [u₀/σ, u₁, u₂]`, `u₀ ∝ (1,1,1)`, `u₁, u₂` spanning depth differences and
//! `σ = √max(1 − cos)` (see `sym3.rs`, `Precond`). For a narrow ray pyramid (a small triangle
//! far away) the raw conic entries are `O(1)` while the information sits in
//! `1 − cos = O(θ²)`; in `μ` every entry and every solution coordinate is `O(1)` and the
//! `O(θ²)` terms enter without cancellation. Without it the solver missed 3 226 of the 10⁶
//! stress instances; with it none.
//!
//! **The split** (Ding et al.'s adjoint form). For a pair of real planes `D₀ = p qᵀ + q pᵀ`,
//! `−adj D₀ = n nᵀ` with `n = p × q`, the planes' common line, and `D₀ + [n]ₓ = 2 q pᵀ` has
//! rank one: its largest row is along `p`, its largest column along `q`. With `k` the largest
//! diagonal entry of `−adj D₀`, `√(n_k²) D₀ + [n n_k]ₓ` is that matrix up to a factor, so one
//! square root gives both planes: no eigen-decomposition, no division. On each plane, with
//! the basis `n, w = p × n`, the pencil generator with the larger restriction gives a binary
//! quadratic form in `(α, β)`, solved with the cancellation-free formula as homogeneous
//! directions (no division by a possibly tiny leading coefficient); a discriminant within
//! [`DOUBLE_ROOT_REL`] below zero counts as a double root (the danger cylinder, where two
//! solutions merge). Each direction `d` is given the sign that makes its depths positive
//! (dropped if it has none) and scaled by `t = √(Σ s_k / Σ Q_k(d))` — the denominator is
//! `|X−Y|² + |Y−Z|² + |Z−X|²` at unit scale, positive definite for distinct rays, its
//! differences formed in `μ` — then polished where its residual is above [`POLISH_DONE`]. On
//! the fallback path a member whose adjugate is below [`RANK1_REL`] is a double plane
//! `p·Λ = 0` (handled as that single plane), and a semidefinite one, possible only when the
//! problem has at most one real solution, contributes just the direction `n`.
//!
//! **Latency.** The solver is one chain of dependent steps, so it is written for few
//! divisions and square roots on that chain (one each in the cubic, one square root in the
//! split, one square root per plane, one division and square root per candidate) and few
//! unpredictable branches: data-dependent choices (the relabelling, the cubic's orientation,
//! the largest row) index small arrays; the four candidates (two planes, two directions each)
//! run as lanes, masked rather than branched around (with two real and two complex
//! solutions, the one plane without real directions is simply masked), which the compiler
//! vectorises; on x86-64 CPUs with AVX2 the same code runs compiled for AVX2 (bit for bit the
//! results of the SSE2 build: no fused multiply-add). See the README's benchmark section for
//! the measured time per solve.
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
//!
//! # Files
//!
//! `problem.rs` (normalised input, equations, polish, acceptance), `lambda_twist.rs` (the
//! default solver: pencil, split, fallback), `cubic.rs` (its cubic's dominant root),
//! `sym3.rs` (symmetric 3×3 algebra, the preconditioned coordinates, binary quadratic forms),
//! `quartic.rs` (the comparison solver), `tests.rs` (unit tests; the stress tests are
//! `tests/p3p_stress.rs`).

use glam::DVec3;

mod cubic;
mod lambda_twist;
mod problem;
mod quartic;
mod sym3;
#[cfg(test)]
mod tests;

pub use lambda_twist::solve_lambda_twist;
pub use quartic::solve_quartic;

use problem::{EPS, Problem, amax3, fmax};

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
/// no smaller than `−DOUBLE_ROOT_REL · max(B², |AC|)` is treated as having a double root
/// (dimensionless; relative to the discriminant's terms, so independent of the scale of the
/// plane's basis vectors). Rounding in the cubic root and the split puts a merged pair of
/// solutions slightly on the complex side; a spurious double root costs one polish and is
/// then rejected by [`ACCEPT_RESIDUAL`].
pub const DOUBLE_ROOT_REL: f64 = 1e-8;

/// The default solver's fast split is taken when the largest diagonal entry of `−adj D₀` (the
/// largest squared component of the planes' common line `n = p × q`) exceeds
/// `PLANE_PAIR_REL · ‖D₀‖²` (Frobenius; dimensionless): the two planes are clearly apart and
/// real. Below it, or when that entry is negative (complex planes), every degenerate member of
/// the pencil is searched.
pub const PLANE_PAIR_REL: f64 = 1e-6;

/// A degenerate conic whose adjugate's diagonal entries are all below `RANK1_REL · ‖D₀‖²`
/// (Frobenius norm) counts as rank one, a double plane (dimensionless; the fallback path's
/// bound, below which no pair of planes is split).
pub const RANK1_REL: f64 = 1e-8;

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
    /// the lower residual is kept). When full, a better solution replaces the worst. For
    /// solvers that may find more than [`MAX_SOLUTIONS`] candidates (the quartic route).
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
            self.push(l, r);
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

    /// Appends a polished solution, duplicates and all, for solvers that find at most
    /// [`MAX_SOLUTIONS`] candidates (the default one); [`Self::dedupe_and_sort`] removes the
    /// duplicates.
    #[inline(always)]
    fn push(&mut self, l: [f64; 3], r: f64) {
        if self.len < MAX_SOLUTIONS {
            self.sols[self.len] = Depths::from_arr(l);
            self.res[self.len] = r;
            self.len += 1;
        }
    }

    /// Merges solutions closer than [`DEDUP_REL`] (keeping the lower residual) and sorts by
    /// ascending `x`, then `y`. Up to two solutions (nearly every problem) take selects rather
    /// than branches; more take pairwise merging and insertion sort.
    #[inline(always)]
    fn dedupe_and_sort(&mut self) {
        let after = |p: &Depths, q: &Depths| (p.x > q.x) | ((p.x == q.x) & (p.y > q.y));
        let same = |p: &Depths, q: &Depths| {
            let m = fmax(fmax(fmax(p.x, p.y), p.z), fmax(fmax(q.x, q.y), q.z));
            amax3(p.x - q.x, p.y - q.y, p.z - q.z) <= DEDUP_REL * m
        };
        if self.len <= 2 {
            let two = self.len == 2;
            let (p, q) = (self.sols[0], self.sols[1]);
            if two & same(&p, &q) {
                if self.res[1] < self.res[0] {
                    self.sols[0] = q;
                    self.res[0] = self.res[1];
                }
                self.len = 1;
                return;
            }
            let swap = two & after(&p, &q);
            let (i, j) = (swap as usize, !swap as usize);
            let (s, r) = ([self.sols[i], self.sols[j]], [self.res[i], self.res[j]]);
            (self.sols[0], self.sols[1]) = (s[0], s[1]);
            (self.res[0], self.res[1]) = (r[0], r[1]);
            return;
        }
        let mut n = 0;
        for i in 0..self.len {
            let (d, r) = (self.sols[i], self.res[i]);
            match (0..n).find(|&k| same(&self.sols[k], &d)) {
                Some(k) if r < self.res[k] => (self.sols[k], self.res[k]) = (d, r),
                Some(_) => {}
                None => {
                    (self.sols[n], self.res[n]) = (d, r);
                    n += 1;
                }
            }
        }
        self.len = n;
        for i in 1..self.len {
            let mut j = i;
            while j > 0 && after(&self.sols[j - 1], &self.sols[j]) {
                self.sols.swap(j - 1, j);
                self.res.swap(j - 1, j);
                j -= 1;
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
