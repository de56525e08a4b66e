//! Robust real roots of real polynomials of degree ≤ 4, for ray casting.
//!
//! Ray casting against a quartic surface (a torus, a quartic graph `z = f(x, y)` along a ray,
//! ...) reduces to the real roots of `p(t) = a t⁴ + b t³ + c t² + d t + e` along the ray
//! parameter `t`; the hit is the smallest root beyond the slide ([`first_root_in`]). This
//! module finds those roots in `f64`, accurately for the given coefficients, without heap
//! allocation and without ever returning NaN or ±∞.
//!
//! # Conventions
//!
//! * Coefficients are **exact data**: a root is accurate when it is close to a root of the
//!   polynomial with exactly the given `f64` coefficients. Roots are real roots only, sorted
//!   ascending, **with multiplicity** (not collapsed): each real root of the computed
//!   quadratic factors is reported, so `(x−1)⁴` gives `[1, 1, 1, 1]` and a double root gives
//!   two (nearly) equal values. Complex pairs are never reported, however small their
//!   imaginary part. A tangent (double) root sits on the boundary between "two real roots"
//!   and "a complex pair": where the computed factor cannot tell (its discriminant is within
//!   rounding of zero), the decision is re-made from the sign of the original polynomial at
//!   the pair's centre, evaluated in twice the working precision ([`NEAR_DOUBLE_REL`]). A pair
//!   whose existence is below even that resolution (an `O(ε)` relative change of the
//!   coefficients creates or removes it) may be reported as two close roots or not at all;
//!   the stress tests define this "fragile root" criterion precisely and judge by it.
//! * The zero polynomial (every `x` is a root) and polynomials with a non-finite coefficient
//!   return no roots.
//! * **Degree fall-through**: the leading coefficient counts as vanished, and the problem drops
//!   to the next lower degree, when it is zero or so small relative to the other coefficients
//!   that the root it carries would lie beyond the `f64` range: `max(|others|) > |lead|·f64::MAX`
//!   ([`lead_vanishes`]). This is deliberately *not* `|lead| < ε·max(|others|)` (lyon's
//!   `cubic_polynomial_roots` rule): a tiny but genuine leading coefficient carries a genuine
//!   far root, e.g. `(x−10¹⁵⁴)(x−10¹⁵²)(x−10)(x−1)` has `|a|/max = 9·10⁻³⁰⁸` and must return
//!   `10¹⁵⁴` (case 22 of Orellana & De Michele). A caller whose leading coefficient is
//!   cancellation noise should zero it itself. Exactly zero trailing coefficients are factored
//!   out as exact roots `x = 0`.
//! * All tolerances are relative (to the coefficient or term magnitudes they compare with)
//!   and are named constants below.
//!
//! # Quartic algorithm (Orellana & De Michele 2020, ACM TOMS 46(2), "Algorithm 1010")
//!
//! Divide by `a` and write the monic quartic `p(x) = x⁴ + a x³ + b x² + c x + d`. First the
//! variable is scaled by a power of two, `x = 2ᵏ y`, so that the largest root is `O(1)`
//! (exact: it only changes exponents), which keeps every intermediate product in range.
//!
//! **LDLᵀ form.** `p(x) = vᵀ M v` with `v = (x², x, 1)` and a symmetric 3×3 `M`; its LDLᵀ
//! factorization with a zero last pivot gives
//!
//! ```text
//! p(x) = (x² + l₁ x + l₃)² + d₂ (x + l₂)²,   l₁ = a/2,
//! b = l₁² + 2 l₃ + d₂,   c = 2 l₁ l₃ + 2 d₂ l₂,   d = l₃² + d₂ l₂².
//! ```
//!
//! Eliminating `d₂, l₂` gives a cubic for `l₃`; with `l₃ = b/6 + φ/2` it is the *depressed*
//! cubic `φ³ + g φ + h = 0`, `g = −I/3`, `h = J/27`, where `I = 12d − 3ac + b²` and
//! `J = 72bd + 9abc − 27c² − 27a²d − 2b³` are the translation invariants of the quartic. They
//! are evaluated on the quartic shifted to its inflection point `s` (a root of `p''`, taken
//! with the cancellation-free quadratic formula; `s = −a/4` when `p''` has no real root), where
//! the `x²` coefficient vanishes and the invariants lose the least to cancellation. The
//! **dominant** (largest-magnitude) real root `φ₀` is taken (trigonometric form when the cubic
//! has three real roots, Cardano otherwise; both written to avoid overflow) and refined by a
//! guarded Newton iteration. `d₂ = 2b/3 − φ₀ − l₁²` and `l₂` follow; of the three algebraically
//! equivalent ways to compute the pair `(d₂, l₂)` the one that best reproduces `(b, c, d)`
//! is kept.
//!
//! * `d₂ < 0`: with `γ = √−d₂` the form is a difference of squares,
//!   `p = (x² + α₁x + β₁)(x² + α₂x + β₂)`, `α₁,₂ = l₁ ± γ`, `β₁,₂ = l₃ ± γ l₂`. The smaller
//!   `|β|` is recomputed as `d/β_big` and the smaller `|α|` from whichever of
//!   `α₁ + α₂ = a`, `β₁ + α₁α₂ + β₂ = b`, `α₁β₂ + α₂β₁ = c` reproduces `(a, b, c)` best.
//! * `d₂ > 0`: `p` is a sum of squares; the factors are complex conjugate and there is no
//!   real root.
//! * `|d₂| ≲ ε·max(|2b/3|, |φ₀|, l₁²)`: the factorization with `d₂ = 0`,
//!   `p = (x² + l₁x + l₃)² − (l₃² − d)`, is also built and the one that reproduces all four
//!   coefficients best wins.
//!
//! Real factors are then refined by **Newton–Raphson on the four equations**
//! `F(α₁, β₁, α₂, β₂) = (α₁+α₂−a, β₁+α₁α₂+β₂−b, α₁β₂+α₂β₁−c, β₁β₂−d) = 0`. The Jacobian's
//! determinant is the resultant of the two quadratic factors,
//! `(β₁−β₂)² − α₂(α₁−α₂)(β₁−β₂) + β₂(α₁−α₂)²`; the 4×4 step is solved in closed form by
//! elimination, taking each unknown from whichever of its two available equations has the
//! smaller rounding-error bound (the two factors' coefficients can differ by hundreds of
//! orders of magnitude, as in the paper's case 19, and a fixed elimination order loses the
//! small ones). Iteration stops as soon as the summed relative coefficient error stops
//! decreasing or reaches rounding level ([`FACTOR_ERR_GOOD`]). This refinement is what makes
//! the method accurate where plain Ferrari-type formulas lose roots (clusters, roots spread
//! over 10¹⁵⁴, …).
//!
//! Each real factor `x² + αx + β` is solved with an accurate discriminant `Δ = α² − 4β` (the
//! square is formed exactly by a Dekker product) and the cancellation-free pair
//! `q = −(α + sign(α)√Δ)/2`, `x = q` and `x = β/q`. When `|Δ|` is within rounding of zero the
//! factor's coefficients cannot decide between a close real pair and a complex pair; then
//! `p(x_m) = a·(−Δ/4)·q'(x_m)` at the pair's centre `x_m = −α/2` (`q'` the other factor) is
//! evaluated on the original coefficients in compensated arithmetic and solved for `Δ`, and
//! the roots are `x_m ± √Δ/2`.
//!
//! # Root polishing
//!
//! Every real root is finally polished on the **original** coefficients (not the rounded monic
//! ones) by Newton's method, evaluating `p` with the compensated Horner scheme (Graillat,
//! Langlois & Louvet 2005: error-free transformations give a residual as accurate as if it
//! were computed in twice the working precision). A step is only accepted if it reduces
//! `|p(x)|`, and the total move is capped at [`POLISH_MAX_REL_MOVE`]·|x| so that polishing
//! can never jump to a neighbouring root. Roots whose plain-Horner forward error estimate
//! `(|p(x)| + γ·Σ|cᵢ||x|ⁱ)/|p'(x)|` is already below [`POLISH_SKIP_REL_ERR`]·|x| are left
//! alone (that is where polishing would not help). Near overflow/underflow the evaluation runs
//! on an exactly rescaled copy of the polynomial.
//!
//! Cubics use the same pieces: the dominant root of the depressed cubic, a guarded Newton step,
//! deflation (choosing the better of `f = C + x₀e` and `f = −D/x₀`), the quadratic formula
//! above, and the same polish.
//!
//! # Layout
//!
//! This file holds the conventions above, the tolerances and [`lead_vanishes`]; the public
//! solvers are re-exported here, so every path is `crate::geom::poly::NAME`. The pieces:
//! `roots` ([`Roots`]), `quadratic` ([`solve_quadratic`] and the monic core), `cubic`
//! ([`solve_cubic`], the depressed cubic's dominant root, deflation), `quartic` (the resolvent
//! root, the LDLᵀ factorization and its Newton refinement, each factor's roots), `driver`
//! ([`solve_quartic`], [`first_root_in`], scaling, the FMA/Dekker choice), `polish` (root
//! polishing), `exact` (error-free sums and products, compensated Horner, exact powers of
//! two) and `bracket` ([`first_root_bracketed`], the ray casts' cheap first root on a finite
//! interval, isolated by the second derivative's roots, with [`first_root_in`] behind it).
//!
//! # Performance notes
//!
//! * On x86_64 CPUs with FMA (detected at run time, no `target-cpu` flag needed) the solvers
//!   run a copy compiled with the `fma` target feature, where each error-free product is one
//!   `vfmadd` instead of Dekker's 17 operations. Only those exact products use FMA (Rust never
//!   contracts `a*b + c` by itself), so both copies return bit-identical roots (unit test
//!   `fma_and_dekker_paths_agree`).
//! * Polishing evaluates plain and compensated Horner in one pass (the compensated running sum
//!   *is* the plain value), so a polished root costs one evaluation less.
//! * [`first_root_in`] polishes the unpolished roots in ascending order and stops as soon as no
//!   remaining one can end below the best root found (typically one polish per ray).
//! * The Cardano branch uses a bit-trick + Halley cube root instead of `f64::cbrt` (whose
//!   portable implementation calls a software `fma`).

// `!(x < y)` is used on purpose throughout: it is true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod bracket;
mod cubic;
mod driver;
mod exact;
mod polish;
mod quadratic;
mod quartic;
mod roots;

#[cfg(test)]
mod tests;

pub use bracket::{BRACKET_MAX_STEPS, BRACKET_ROOT_REL, BRACKET_SIGN_MARGIN, first_root_bracketed};
pub use cubic::solve_cubic;
pub use driver::{first_root_in, solve_quartic};
pub use quadratic::solve_quadratic;
pub use quartic::FACTOR_ERR_GOOD;
pub use roots::Roots;

/// Machine epsilon of `f64` (`2⁻⁵²`), the unit of every relative tolerance here.
const EPS: f64 = f64::EPSILON;

/// Maximum number of real roots a polynomial of degree ≤ 4 has.
pub const MAX_ROOTS: usize = 4;

/// Largest relative distance (`|x − x₀| / |x₀|`) Newton polishing may move a root from the
/// value the closed-form algorithm produced. Errors of the algebraic stage are far below this
/// for every root that is determined to better than ~10⁻⁶ at all; the cap keeps polishing
/// local (it can never jump to a neighbouring root) and lets [`first_root_in`] skip roots that
/// cannot end up in its interval.
pub const POLISH_MAX_REL_MOVE: f64 = 1.0 / 1_048_576.0; // 2⁻²⁰ ≈ 9.5e-7

/// Relative forward-error estimate below which a root is not polished: the plain-Horner
/// estimate `(|p(x)| + γ·Σ|cᵢ||x|ⁱ)/|p'(x)|` is below `POLISH_SKIP_REL_ERR·|x|`, so the root is
/// already accurate to a few units in the last place and a compensated Newton step would not
/// change it materially.
pub const POLISH_SKIP_REL_ERR: f64 = 8.0 * EPS;

/// A real quadratic factor whose discriminant is within `NEAR_DOUBLE_REL·(α² + 4|β|)` of zero
/// has its real-or-complex decision re-made from a compensated evaluation of the original
/// polynomial (see the module docs); the band covers the rounding of `α`, `β` (a few ε each,
/// amplified by the quartic's factorization).
pub const NEAR_DOUBLE_REL: f64 = 64.0 * EPS;

/// Maximum compensated Newton steps per root while polishing (each must reduce `|p|`).
const POLISH_MAX_ITERS: usize = 4;

/// Maximum Newton steps refining the resolvent-cubic root and the quadratic factors
/// (Orellana & De Michele use 8; convergence is quadratic, so 8 is never the binding limit
/// unless the iteration stagnates, which the "error must decrease" guard catches first).
const NEWTON_MAX_ITERS: usize = 8;

/// `|d₂|` at or below `D2_ZERO_REL·max(|2b/3|, |φ₀|, l₁²)` counts as zero within rounding and
/// triggers the `d₂ = 0` alternative factorization (the scale is that of the three terms
/// `d₂` is computed from).
const D2_ZERO_REL: f64 = EPS;

/// Horner's rounding-error factor for degree ≤ 4: `|fl(p(x)) − p(x)| ≤ γ₂ₙ·Σ|cᵢ||x|ⁱ` with
/// `γ₂ₙ = 2nε/(1−2nε)`, `n = 4`, rounded up.
const HORNER_ERR_REL: f64 = 8.5 * EPS;

/// Polynomial evaluation runs on an exactly rescaled copy when `Σ|cᵢ||x|ⁱ` is outside
/// `[EVAL_SAFE_MIN, EVAL_SAFE_MAX]` (Dekker splitting overflows above ~2⁹⁹⁶; error terms
/// underflow below ~2⁻⁹⁶⁹).
const EVAL_SAFE_MAX: f64 = 1.0e290;
/// See [`EVAL_SAFE_MAX`].
const EVAL_SAFE_MIN: f64 = 1.0e-280;

/// The monic, scaled quartic's trailing coefficient should keep this binary exponent or more
/// (stay a normal number with room to spare); if scaling the largest root to `O(1)` would push
/// it lower, the scale is relaxed (roots made larger) by up to [`SCALE_MAX_RELAX`] bits.
const SCALE_MIN_TRAILING_EXP: i32 = -1000;
/// Bits by which the largest root may be placed above 1 to keep the trailing coefficient
/// normal; the resolvent invariants are degree 6 in the roots, so `6·160 < 1023` keeps them
/// finite.
const SCALE_MAX_RELAX: i32 = 160;

/// `1/3`, `1/6`, `2/3`, `2/9` as multipliers (divisions by constants are not folded).
const THIRD: f64 = 1.0 / 3.0;
const SIXTH: f64 = 1.0 / 6.0;
const TWO_THIRDS: f64 = 2.0 / 3.0;
const TWO_NINTHS: f64 = 2.0 / 9.0;

/// `true` when the leading coefficient `lead` counts as vanished next to the other
/// coefficients, whose largest magnitude is `max_others`: it is zero, or the root it carries
/// (of magnitude ≈ `max_others/|lead|` in the units of the others) would overflow `f64`.
/// See the module docs for why the threshold is the `f64` range and not `ε`.
pub fn lead_vanishes(lead: f64, max_others: f64) -> bool {
    lead == 0.0 || max_others > lead.abs() * f64::MAX
}
