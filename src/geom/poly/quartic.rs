//! The quartic's algebraic core (module doc of [`super`], "Quartic algorithm"): the resolvent
//! root, the LDLᵀ form, the real quadratic factors and their Newton refinement
//! ([`quartic_monic_factors`]), and the roots of each factor with the near-double decision made
//! on the original polynomial ([`factor_roots`]).

use super::cubic::{depressed_cubic_dominant_root, refine_depressed_cubic_root};
use super::exact::{horner, horner_comp, ldexp, two_prod};
use super::{
    D2_ZERO_REL, EPS, EVAL_SAFE_MAX, EVAL_SAFE_MIN, NEAR_DOUBLE_REL, NEWTON_MAX_ITERS, Roots,
    SIXTH, THIRD, TWO_NINTHS, TWO_THIRDS,
};

/// Summed relative coefficient error at or below which a factorization is accepted without
/// Newton refinement: the factors then reproduce the quartic to rounding level (componentwise
/// backward error of a few ε), which Newton iteration in `f64` cannot improve.
pub const FACTOR_ERR_GOOD: f64 = 4.0 * EPS;

/// Dominant root `φ₀` of the quartic's depressed resolvent cubic, from the invariants
/// evaluated at the inflection-point shift (module docs), Newton-refined.
#[inline]
fn resolvent_root(a: f64, b: f64, c: f64, d: f64) -> f64 {
    // Inflection point s: 6s² + 3as + b = 0 (root of p''), cancellation-free; else −a/4.
    let disc = 9.0 * a * a - 24.0 * b;
    let s = if disc > 0.0 {
        -2.0 * b / (3.0 * a + disc.sqrt().copysign(a))
    } else {
        -0.25 * a
    };
    // Taylor shift x → x + s.
    let aq = a + 4.0 * s;
    let bq = b + 3.0 * s * (a + 2.0 * s);
    let cq = c + s * (2.0 * b + s * (3.0 * a + 4.0 * s));
    let dq = d + s * (c + s * (b + s * (a + s)));
    let bq2 = bq * bq;
    let acq = aq * cq;
    let g = acq - 4.0 * dq - bq2 * THIRD; // −I/3
    let h = (8.0 * dq + acq - TWO_NINTHS * bq2) * bq * THIRD - cq * cq - dq * aq * aq; // J/27
    let phi = depressed_cubic_dominant_root(g, h);
    refine_depressed_cubic_root(g, h, phi)
}

/// Monic quartic `x⁴ + a x³ + b x² + c x + d` with the reciprocal magnitudes of its
/// coefficients (1 for a zero coefficient, i.e. absolute error there), so that relative
/// reconstruction errors cost multiplications only.
#[derive(Clone, Copy)]
struct Monic4 {
    a: f64,
    b: f64,
    c: f64,
    d: f64,
    ia: f64,
    ib: f64,
    ic: f64,
    id: f64,
}

impl Monic4 {
    #[inline(always)]
    fn new(a: f64, b: f64, c: f64, d: f64) -> Self {
        let inv = |t: f64| if t == 0.0 { 1.0 } else { 1.0 / t.abs() };
        Monic4 {
            a,
            b,
            c,
            d,
            ia: inv(a),
            ib: inv(b),
            ic: inv(c),
            id: inv(d),
        }
    }

    /// Summed relative error with which `(x² + α₁x + β₁)(x² + α₂x + β₂)` reproduces
    /// `a, b, c` (the `x³, x², x¹` coefficients).
    #[inline(always)]
    fn err_abc(&self, f: &[f64; 4]) -> f64 {
        let [a1, b1, a2, b2] = *f;
        (a1 + a2 - self.a).abs() * self.ia
            + (b1 + a1 * a2 + b2 - self.b).abs() * self.ib
            + (a1 * b2 + a2 * b1 - self.c).abs() * self.ic
    }

    /// Same with the constant term `d` included.
    #[inline(always)]
    fn err(&self, f: &[f64; 4]) -> f64 {
        self.err_abc(f) + (f[1] * f[3] - self.d).abs() * self.id
    }

    /// Error of the complex-conjugate factor pair `x² + αx + β`, `α = l₁ + iγ`, `β = m + iγk`
    /// (and conjugates): reproduced coefficients `2l₁`, `2m + l₁² + γ²`, `2(l₁m + γ²k)`,
    /// `m² + γ²k²` (`g2 = γ²`).
    #[inline(always)]
    fn err_complex(&self, l1: f64, m: f64, g2: f64, k: f64) -> f64 {
        (2.0 * l1 - self.a).abs() * self.ia
            + (2.0 * m + l1 * l1 + g2 - self.b).abs() * self.ib
            + (2.0 * (l1 * m + g2 * k) - self.c).abs() * self.ic
            + (m * m + g2 * k * k - self.d).abs() * self.id
    }
}

/// Newton–Raphson on `F(α₁, β₁, α₂, β₂) = 0` (module docs), guarded: stops as soon as the
/// summed relative coefficient error does not decrease (or is at rounding level).
fn refine_factors(m: &Monic4, f: &mut [f64; 4]) {
    let mut err = m.err(f);
    if err <= FACTOR_ERR_GOOD {
        return;
    }
    for _ in 0..NEWTON_MAX_ITERS {
        let [a1, b1, a2, b2] = *f;
        let f1 = a1 + a2 - m.a;
        let f2 = b1 + a1 * a2 + b2 - m.b;
        let f3 = a1 * b2 + a2 * b1 - m.c;
        let f4 = b1 * b2 - m.d;
        // Solve J·(p, q, r, t) = (f1, f2, f3, f4) for (dα₁, dβ₁, dα₂, dβ₂) by elimination:
        //   p + r = f1,  q + t = G2 + u p,  α₂ q + α₁ t = G3 + v p,  β₂ q + β₁ t = f4,
        // with u = α₁ − α₂, v = β₁ − β₂, G2 = f2 − α₁ f1, G3 = f3 − β₁ f1, which gives
        //   det·p = u H4 − v H3,  v t = H4 − β₂ u p,  u t = H3 + (v − α₂ u) p,
        // H4 = f4 − β₂ G2, H3 = G3 − α₂ G2, det = v² − α₂uv + β₂u² (the resultant of the two
        // factors). r comes from the mirrored formula (factors swapped) rather than f1 − p,
        // and t and q each from whichever of their two equations has the smaller rounding
        // error bound (compared cross-multiplied): the factors' coefficients can differ by
        // hundreds of orders of magnitude (paper case 19) and a fixed choice loses the small
        // ones.
        let u = a1 - a2;
        let v = b1 - b2;
        let det = v * v - a2 * u * v + b2 * u * u;
        if det == 0.0 || !det.is_finite() {
            break;
        }
        let idet = 1.0 / det;
        let g2 = f2 - a1 * f1;
        let h4 = f4 - b2 * g2;
        let h3 = (f3 - b1 * f1) - a2 * g2;
        let p = (u * h4 - v * h3) * idet;
        let g2m = f2 - a2 * f1;
        let h4m = f4 - b1 * g2m;
        let h3m = (f3 - b2 * f1) - a1 * g2m;
        let r = (v * h3m - u * h4m) * idet;
        let wu = (v - a2 * u) * p;
        let wv = b2 * u * p;
        let t = if (h3.abs() + wu.abs()) * v.abs() <= (h4.abs() + wv.abs()) * u.abs() {
            (h3 + wu) / u
        } else {
            (h4 - wv) / v
        };
        let up = u * p;
        let b1t = b1 * t;
        let q = if (g2.abs() + up.abs() + t.abs()) * b2.abs() <= f4.abs() + b1t.abs() {
            g2 + up - t
        } else {
            (f4 - b1t) / b2
        };
        let next = [a1 - p, b1 - q, a2 - r, b2 - t];
        let next_err = m.err(&next);
        if !(next_err < err) {
            break;
        }
        *f = next;
        err = next_err;
        if err <= FACTOR_ERR_GOOD {
            break;
        }
    }
}

/// Makes `β₁β₂ = d` exact-ish by recomputing the smaller-magnitude β from the larger.
#[inline(always)]
fn fix_betas(d: f64, b1: &mut f64, b2: &mut f64) {
    if b2.abs() < b1.abs() {
        *b2 = d / *b1;
    } else if b2.abs() > b1.abs() {
        *b1 = d / *b2;
    }
}

/// Real quadratic factors `[α₁, β₁, α₂, β₂]` of the monic quartic `x⁴ + a x³ + b x² + c x + d`
/// (`d ≠ 0`, largest root `O(1)`), Newton-refined; `None` when the factors are a complex
/// conjugate pair (no real root).
///
/// The steps of the module doc: the resolvent root `φ₀`, the LDLᵀ form's `l₁ = a/2`,
/// `l₃ = b/6 + φ₀/2` and `(d₂, l₂)` ([`ldlt_d2_l2`]); the factors from the sign of `d₂`
/// (real for `d₂ < 0`, [`difference_of_squares`]); where `d₂` is zero within rounding, the
/// `d₂ = 0` factorization if it is better ([`with_zero_d2_alternative`]); then Newton
/// refinement of real factors ([`refine_factors`]).
pub(super) fn quartic_monic_factors(a: f64, b: f64, c: f64, d: f64) -> Option<[f64; 4]> {
    let m = Monic4::new(a, b, c, d);
    let phi = resolvent_root(a, b, c, d);
    let l1 = 0.5 * a;
    let l3 = b * SIXTH + 0.5 * phi;
    let (d2, l2) = ldlt_d2_l2(&m, phi, l1, l3);

    // Primary factorization from the sign of d₂: Some(real factors), None = complex pair.
    let mut real = if d2 < 0.0 {
        Some(difference_of_squares(&m, l1, l3, d2, l2))
    } else {
        None
    };

    // d₂ ≈ 0 within rounding: also try p = (x² + l₁x + l₃)² − (l₃² − d).
    let l1sq = l1 * l1;
    if d2 == 0.0 || d2.abs() <= D2_ZERO_REL * (TWO_THIRDS * b).abs().max(phi.abs()).max(l1sq) {
        real = with_zero_d2_alternative(&m, real, l1, l3, d2, l2);
    }

    if let Some(mut f) = real {
        refine_factors(&m, &mut f);
        return Some(f);
    }
    None
}

/// `(d₂, l₂)` of the LDLᵀ form `p = (x² + l₁x + l₃)² + d₂(x + l₂)²` of the monic quartic `m`
/// (module doc), given the resolvent root `phi`: of the three algebraically equivalent ways to
/// compute the pair, the one that reproduces `(b, c, d)` best.
#[inline(always)]
fn ldlt_d2_l2(m: &Monic4, phi: f64, l1: f64, l3: f64) -> (f64, f64) {
    let (a, b, c, d) = (m.a, m.b, m.c, m.d);
    let del2 = c - a * l3;
    let d2_direct = TWO_THIRDS * b - phi - l1 * l1;
    let dml3 = d - l3 * l3;

    // The three ways of computing (d₂, l₂); keep the one reproducing (b, c, d) best.
    let l1sq = l1 * l1;
    let ldlt_err = |d2: f64, l2: f64| {
        (d2 + l1sq + 2.0 * l3 - b).abs() * m.ib
            + (2.0 * (d2 * l2 + l1 * l3) - c).abs() * m.ic
            + (d2 * l2 * l2 + l3 * l3 - d).abs() * m.id
    };
    let (mut d2, mut l2, mut best) = (0.0, 0.0, f64::INFINITY);
    if d2_direct != 0.0 {
        let l2c = del2 / (2.0 * d2_direct);
        best = ldlt_err(d2_direct, l2c);
        d2 = d2_direct;
        l2 = l2c;
    }
    // (the alternatives only matter when the direct pair is not already at rounding level)
    if !(best <= FACTOR_ERR_GOOD) && del2 != 0.0 {
        let l2c = 2.0 * dml3 / del2;
        let mut candidates = [(d2_direct, l2c), (f64::NAN, l2c)];
        if l2c != 0.0 {
            candidates[1].0 = del2 / (2.0 * l2c);
        }
        for (d2c, l2c) in candidates {
            if d2c.is_nan() {
                continue;
            }
            let e = ldlt_err(d2c, l2c);
            if e < best {
                best = e;
                d2 = d2c;
                l2 = l2c;
            }
        }
    }
    (d2, l2)
}

/// The real factors `x² + α₁,₂x + β₁,₂` of the form with `d₂ < 0`, a difference of squares:
/// `γ = √−d₂`, `α₁,₂ = l₁ ± γ`, `β₁,₂ = l₃ ± γ l₂`; the smaller `|β|` is recomputed as
/// `d/β_big` ([`fix_betas`]) and the smaller `|α|` from whichever equation reproduces
/// `(a, b, c)` best ([`better_small_alpha`]).
#[inline(always)]
fn difference_of_squares(m: &Monic4, l1: f64, l3: f64, d2: f64, l2: f64) -> [f64; 4] {
    let (a, b, c, d) = (m.a, m.b, m.c, m.d);
    let gamma = (-d2).sqrt();
    let mut a1 = l1 + gamma;
    let mut b1 = l3 + gamma * l2;
    let mut a2 = l1 - gamma;
    let mut b2 = l3 - gamma * l2;
    fix_betas(d, &mut b1, &mut b2);
    // Recompute the smaller-magnitude α from the equation that reproduces (a, b, c) best.
    if a1.abs() < a2.abs() {
        a1 = better_small_alpha(
            a - a2,
            || {
                [
                    if b2 != 0.0 {
                        (c - b1 * a2) / b2
                    } else {
                        f64::NAN
                    },
                    if a2 != 0.0 {
                        (b - b2 - b1) / a2
                    } else {
                        f64::NAN
                    },
                ]
            },
            |alpha| m.err_abc(&[alpha, b1, a2, b2]),
        );
    } else {
        a2 = better_small_alpha(
            a - a1,
            || {
                [
                    if b1 != 0.0 {
                        (c - a1 * b2) / b1
                    } else {
                        f64::NAN
                    },
                    if a1 != 0.0 {
                        (b - b1 - b2) / a1
                    } else {
                        f64::NAN
                    },
                ]
            },
            |alpha| m.err_abc(&[a1, b1, alpha, b2]),
        );
    }
    [a1, b1, a2, b2]
}

/// The smaller-magnitude `α` of a real factor pair: `from_a` (from `α₁ + α₂ = a`) if its error
/// `err(α)` (the summed relative error of `(a, b, c)` with `α` in its place) is at rounding
/// level, else whichever of `from_a` and the `candidates` (from the `c` and the `b` equation;
/// NaN where the equation's divisor is zero) has the smallest error, the earlier one on a tie.
#[inline(always)]
fn better_small_alpha(
    from_a: f64,
    candidates: impl FnOnce() -> [f64; 2],
    err: impl Fn(f64) -> f64,
) -> f64 {
    let mut best_a = from_a;
    let mut best_e = err(from_a);
    if best_e > FACTOR_ERR_GOOD {
        for cand in candidates() {
            let e = err(cand);
            if e < best_e {
                best_e = e;
                best_a = cand;
            }
        }
    }
    best_a
}

/// Where `d₂` is zero within rounding: the factorization with `d₂ = 0`,
/// `p = (x² + l₁x + l₃)² − (l₃² − d)` (real factors where `l₃² ≥ d`, else a complex pair),
/// replaces the primary one `real` (`None`: a complex pair) if it reproduces all four
/// coefficients of `m` better. The result is the factorization kept.
#[inline(always)]
fn with_zero_d2_alternative(
    m: &Monic4,
    real: Option<[f64; 4]>,
    l1: f64,
    l3: f64,
    d2: f64,
    l2: f64,
) -> Option<[f64; 4]> {
    let (a, b, c, d) = (m.a, m.b, m.c, m.d);
    let mut err_primary = f64::INFINITY;
    if d2 != 0.0 {
        err_primary = match &real {
            Some(f) => m.err(f),
            None => m.err_complex(l1, l3, d2, l2),
        };
    }
    let l1sq = l1 * l1;
    let d3 = d - l3 * l3;
    if d3 <= 0.0 {
        let r = (-d3).sqrt();
        let mut b1 = l3 + r;
        let mut b2 = l3 - r;
        fix_betas(d, &mut b1, &mut b2);
        let f = [l1, b1, l1, b2];
        if m.err(&f) < err_primary {
            return Some(f);
        }
    } else {
        // complex alternative α = l₁, β = l₃ ± i√d₃ (reproduces d as l₃² + d₃)
        let e_alt = (2.0 * l1 - a).abs() * m.ia
            + (2.0 * l3 + l1sq - b).abs() * m.ib
            + (2.0 * l1 * l3 - c).abs() * m.ic
            + (l3 * l3 + d3 - d).abs() * m.id;
        if e_alt < err_primary {
            return None;
        }
    }
    real
}

/// Roots of the real factor `y² + α y + β` of the scaled monic quartic (`x = 2ᵏ y`), whose
/// other factor is `y² + α' y + β'`; `coef` are the original coefficients.
///
/// When the factor's discriminant `Δ = α² − 4β` is within rounding of zero
/// (`|Δ| ≤ NEAR_DOUBLE_REL·(α² + 4|β|)`), its sign — two close real roots or a complex pair —
/// is not determined by the factors' `f64` coefficients. It is then recomputed from the
/// original polynomial at the factor's centre `y_m = −α/2`, evaluated in compensated
/// (twice-working-precision) arithmetic: `p(x_m) = lead·2⁴ᵏ·(−Δ/4)·q'(y_m)`, so
/// `Δ = −4 p(x_m)/(lead·2⁴ᵏ q'(y_m))`, and the roots are `y_m ± √Δ/2`. The recomputed value is
/// only used if `q'(y_m)` is safely nonzero (the other factor's roots are not at `y_m` too) and
/// it stays inside the ambiguity band (it is a refinement, not a change of picture).
#[inline(always)]
pub(super) fn factor_roots<const F: bool>(
    alpha: f64,
    beta: f64,
    other: (f64, f64),
    k: i32,
    coef: &[f64; 5],
    out: &mut Roots,
) {
    let (sq, sq_err) = two_prod::<F>(alpha, alpha);
    let disc = (sq - 4.0 * beta) + sq_err;
    let band = NEAR_DOUBLE_REL * (sq + 4.0 * beta.abs());
    if disc.abs() <= band {
        let ym = -0.5 * alpha;
        let xm = ldexp(ym, k);
        let (ao, bo) = other;
        let qo = (ym + ao) * ym + bo;
        let qo_scale = ym * ym + (ao * ym).abs() + bo.abs();
        let (_, _, pa) = horner(coef, xm);
        if xm.is_finite()
            && qo.abs() > 8.0 * EPS * qo_scale
            && (EVAL_SAFE_MIN..=EVAL_SAFE_MAX).contains(&pa)
        {
            let (pm, _) = horner_comp::<F, 5>(coef, xm);
            let refined = -4.0 * ldexp(pm / coef[0], -4 * k) / qo;
            if refined.abs() <= 2.0 * band {
                if refined >= 0.0 {
                    let h = 0.5 * refined.sqrt();
                    out.push(ym - h);
                    out.push(ym + h);
                }
                return;
            }
        }
    }
    if !(disc >= 0.0) {
        return;
    }
    let t = -0.5 * (alpha + disc.sqrt().copysign(alpha));
    if t == 0.0 {
        out.push(0.0);
        out.push(0.0);
    } else {
        out.push(t);
        out.push(beta / t);
    }
}
