//! The default solver's cubic: the dominant real root of `det(D₁ + γ D₂) = 0` in closed form
//! ([`dominant_cubic_root`]).
//!
//! For `A x³ + B x² + C x + D` (Cardano in homogeneous form, no division by `A` on the way):
//! `Δ₀ = B² − 3AC`, `Δ₁ = 2B³ − 9ABC + 27A²D`, and every root is `x = −(B + G)/(3A)` with
//!
//! * `Δ₁² − 4Δ₀³ > 0`, one real root: `G = K + Δ₀/K`, `K = ∛W`,
//!   `W = (Δ₁ + sign(Δ₁)√(Δ₁² − 4Δ₀³))/2` (the cube root that avoids cancellation). `K` is
//!   seeded from the bit pattern (the exponent divided by three, a few per cent off) and refined
//!   by one Halley step `K₁ = K₀ (K₀³ + 2W)/(2K₀³ + W) = N/M`, so that
//!   `G = (N² + Δ₀ M²)/(N M)` costs one division for both;
//! * `Δ₁² − 4Δ₀³ ≤ 0`, three real roots: the dominant one (farthest from their mean `−B/(3A)`),
//!   `G = 2√Δ₀ cos(acos(|Δ₁|/(2Δ₀^{3/2}))/3) sign(Δ₁)`; it is simple even where the other two
//!   merge. `cos(acos(a)/3)` is a polynomial to `7e-7` (no `acos`, `cos` calls).
//!
//! `1/(3A)` is formed beside this, off the dependency chain. The coefficients are first scaled
//! by a power of two (exact; the roots do not change) so that `Δ₁²` neither overflows nor
//! underflows. Either root is finished by one Halley step on the cubic,
//! `x ← x − f f′/(f′² − f f″/2)` (cubic convergence: from the seeded cube root's `~1e-5` or
//! the polynomial's `~1e-6` to rounding level). The root's accuracy steers the degenerate conic; the Newton polish of the
//! depths absorbs what is left.

use super::problem::fmax;

/// The dominant real root of `c₀ x³ + c₁ x² + c₂ x + c₃` (coefficients highest first; see the
/// module docs), or `None` when `c₀ = 0` or an intermediate is not finite (the caller then
/// searches every root with [`crate::geom::poly::solve_cubic`]).
#[inline(always)]
pub(super) fn dominant_cubic_root(c: [f64; 4]) -> Option<f64> {
    // exact power-of-two scaling so that max |cᵢ| is in [1, 2)
    let m = fmax(fmax(c[0].abs(), c[1].abs()), fmax(c[2].abs(), c[3].abs()));
    let e = m.to_bits() >> 52;
    if !((1..=2045).contains(&e) & (c[0] != 0.0)) {
        return None; // zero, subnormal, huge or non-finite coefficients (or c₀ = 0)
    }
    let inv = f64::from_bits((2046 - e) << 52);
    let [a, b, cc, d] = [c[0] * inv, c[1] * inv, c[2] * inv, c[3] * inv];
    let inv3a = 1.0 / (3.0 * a);
    let d0 = b * b - 3.0 * a * cc;
    let d1 = b * (2.0 * b * b - 9.0 * a * cc) + 27.0 * a * a * d;
    let disc = d1 * d1 - 4.0 * d0 * d0 * d0;
    let g = if disc > 0.0 {
        let w = 0.5 * (d1 + disc.sqrt().copysign(d1));
        let k0 = cbrt_seed(w);
        let k3 = k0 * k0 * k0;
        let (nn, mm) = (k0 * (k3 + 2.0 * w), 2.0 * k3 + w);
        (nn * nn + d0 * mm * mm) / (nn * mm)
    } else {
        let r = d0.sqrt();
        // `min` also maps the 0/0 of a triple root to 1 (g = 0 then)
        let arg = (d1.abs() / (2.0 * d0 * r)).min(1.0);
        (2.0 * r * cos_third_acos(arg)).copysign(d1)
    };
    let x = -(b + g) * inv3a;
    let f = ((a * x + b) * x + cc) * x + d;
    let f1 = (3.0 * a * x + 2.0 * b) * x + cc;
    let den = f1 * f1 - f * (3.0 * a * x + b);
    let x = if den != 0.0 { x - f * f1 / den } else { x };
    x.is_finite().then_some(x)
}

/// `cos(acos(a)/3)` for `a` in `[0, 1]` to `7e-7` (absolute; the values are in
/// `[cos(π/6), 1]`): the degree-5 polynomial interpolating it at the Chebyshev nodes of
/// `[0, 1]` (the function is analytic there, its nearest singularity at `a = −1`). The Halley
/// step that follows takes the root from there to rounding level.
#[inline(always)]
fn cos_third_acos(a: f64) -> f64 {
    const C: [f64; 6] = [
        0.866_026_061_058_833,
        0.166_618_856_515_037_52,
        -0.047_525_013_932_450_74,
        0.021_899_627_345_188_757,
        -0.008_966_451_200_208_446,
        0.001_947_301_610_437_188,
    ];
    ((((C[5] * a + C[4]) * a + C[3]) * a + C[2]) * a + C[1]) * a + C[0]
}

/// A cube root to a few per cent: the exponent divided by three in the bit pattern (with the
/// usual offset that centres the error). Zero, subnormal and non-finite input take
/// `f64::cbrt`.
#[inline(always)]
fn cbrt_seed(x: f64) -> f64 {
    let a = x.abs();
    if !(f64::MIN_POSITIVE..=f64::MAX).contains(&a) {
        return x.cbrt();
    }
    // bits/3 + (2/3)·bias
    f64::from_bits(a.to_bits() / 3 + 0x2A9F_7893_782D_A1CE).copysign(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The polynomial for `cos(acos(a)/3)` is within its documented bound on `[0, 1]`.
    #[test]
    fn cos_third_acos_bound() {
        let worst = (0..=10_000)
            .map(|i| {
                let a = i as f64 / 10_000.0;
                (cos_third_acos(a) - (a.acos() / 3.0).cos()).abs()
            })
            .fold(0.0, f64::max);
        assert!(worst <= 7e-7, "worst error {worst:e}");
    }

    /// `(x − r₀)(x² + p x + q)`, highest degree first.
    fn expand(r0: f64, p: f64, q: f64) -> [f64; 4] {
        [1.0, p - r0, q - r0 * p, -r0 * q]
    }

    /// One real root and a complex pair (`p² < 4q`): the closed form returns the real root.
    #[test]
    fn single_real_root() {
        for (r0, p, q) in [
            (2.0, 1.0, 3.0),
            (-0.7, -0.2, 5.0),
            (1e-3, 0.0, 1.0),
            (-25.0, 4.0, 13.0),
            (0.3, -0.6, 0.1),
        ] {
            let x = dominant_cubic_root(expand(r0, p, q)).unwrap();
            assert!((x - r0).abs() <= 1e-14 * r0.abs().max(1.0), "{x} vs {r0}");
        }
    }

    /// Three real roots: the one farthest from their mean (the dominant root of the depressed
    /// cubic) is returned, also where the other two nearly merge.
    #[test]
    fn three_real_roots_dominant() {
        for (roots, want) in [
            ([5.0, 1.0, -1.0], 5.0),
            ([-4.0, 0.5, 1.0], -4.0),
            ([3.0, -1.0, -1.0 + 1e-9], 3.0),
            ([0.1, 0.2, 0.9], 0.9),
        ] {
            let [a, b, c] = roots;
            let coeffs = [1.0, -(a + b + c), a * b + b * c + c * a, -a * b * c];
            let x = dominant_cubic_root(coeffs).unwrap();
            assert!(
                (x - want).abs() <= 1e-13 * want.abs().max(1.0),
                "{x} vs {want}"
            );
        }
    }

    /// Scale: the roots of `c · f` are those of `f` for any `c ≠ 0`; a zero leading coefficient
    /// has no closed form here.
    #[test]
    fn leading_coefficient() {
        let f = expand(1.5, 0.4, 2.0);
        for c in [1e-200, -3.0, 1e200] {
            let x = dominant_cubic_root(f.map(|v| v * c)).unwrap();
            assert!((x - 1.5).abs() <= 1e-14, "scale {c:e}: {x}");
        }
        assert!(dominant_cubic_root([0.0, 1.0, 2.0, 3.0]).is_none());
        assert!(dominant_cubic_root([f64::NAN, 1.0, 2.0, 3.0]).is_none());
    }
}
