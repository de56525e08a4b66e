//! Interval arithmetic: guaranteed bounds of an expression over a box of its variables.
//!
//! Each operation maps intervals to an interval that contains every value the operation takes
//! on them (the inclusion property). Results are widened outward by [`WIDEN_ULPS`] units in the
//! last place, which covers the rounding of the end points (libm's functions are within an ulp
//! or two of the true value). Anything undefined somewhere on the box (a pole of `tan`, `ln` of
//! a non-positive number, `0 * inf`) gives [`Interval::ENTIRE`], so a bound can be too wide
//! but never wrong; callers prove properties by showing an end point is on the right side.
//!
//! Used to prove, per frame, that a lamp's rays meet a graph at most once (see
//! [`crate::surface::SingleHit`]), so the bakes can skip shadow rays and break searches.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// Outward widening of every computed end point, in units in the last place.
pub const WIDEN_ULPS: u32 = 2;

/// A closed interval `[lo, hi]` of reals (possibly unbounded).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower end (may be `-inf`); never NaN, and `lo <= hi` for every interval built by
    /// [`Interval::new`].
    pub lo: f64,
    /// Upper end (may be `+inf`); never NaN.
    pub hi: f64,
}

fn down(x: f64) -> f64 {
    (0..WIDEN_ULPS).fold(x, |x, _| x.next_down())
}

fn up(x: f64) -> f64 {
    (0..WIDEN_ULPS).fold(x, |x, _| x.next_up())
}

impl Interval {
    /// Every real: the answer where nothing better is known.
    pub const ENTIRE: Interval = Interval {
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
    };

    /// `[lo, hi]`; `ENTIRE` where an end is NaN or `lo > hi`.
    pub fn new(lo: f64, hi: f64) -> Interval {
        if lo <= hi {
            Interval { lo, hi }
        } else {
            Interval::ENTIRE
        }
    }

    /// The single value `x`.
    pub fn point(x: f64) -> Interval {
        Interval::new(x, x)
    }

    /// `[lo, hi]` widened outward (for computed end points).
    fn widened(lo: f64, hi: f64) -> Interval {
        if lo.is_nan() || hi.is_nan() {
            return Interval::ENTIRE;
        }
        Interval::new(down(lo), up(hi))
    }

    /// Whether `lo <= x <= hi` (false for NaN).
    pub fn contains(&self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }

    /// `hi - lo` (infinite for an unbounded interval).
    pub fn width(&self) -> f64 {
        self.hi - self.lo
    }

    fn hull(values: [f64; 4]) -> Interval {
        if values.iter().any(|v| v.is_nan()) {
            return Interval::ENTIRE;
        }
        let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Interval::widened(lo, hi)
    }

    /// `x^n` for an integer `n`.
    pub fn powi(self, n: i32) -> Interval {
        if n == 0 {
            return Interval::point(1.0);
        }
        if n < 0 {
            return Interval::point(1.0) / self.powi(-n);
        }
        let (a, b) = (self.lo.powi(n), self.hi.powi(n));
        if n % 2 == 1 {
            Interval::widened(a, b)
        } else if self.lo >= 0.0 {
            Interval::widened(a, b).clamp_below(0.0)
        } else if self.hi <= 0.0 {
            Interval::widened(b, a).clamp_below(0.0)
        } else {
            Interval::widened(0.0, a.max(b)).clamp_below(0.0)
        }
    }

    /// `x^y` for real `y`: defined (as the expressions evaluate it) for `x > 0` everywhere.
    pub fn pow(self, y: Interval) -> Interval {
        if self.lo > 0.0 {
            (y * self.ln()).exp()
        } else {
            Interval::ENTIRE
        }
    }

    fn increasing(self, f: impl Fn(f64) -> f64) -> Interval {
        Interval::widened(f(self.lo), f(self.hi))
    }

    /// `e^x`: increasing, and never below 0 however far the widening reaches.
    pub fn exp(self) -> Interval {
        Interval::widened(self.lo.exp(), self.hi.exp()).clamp_below(0.0)
    }

    /// Natural logarithm: increasing where `x > 0`; [`Interval::ENTIRE`] if the box reaches 0 or
    /// below.
    pub fn ln(self) -> Interval {
        if self.lo > 0.0 {
            self.increasing(f64::ln)
        } else {
            Interval::ENTIRE
        }
    }

    /// Base-10 logarithm: increasing where `x > 0`; [`Interval::ENTIRE`] if the box reaches 0 or
    /// below.
    pub fn log10(self) -> Interval {
        if self.lo > 0.0 {
            self.increasing(f64::log10)
        } else {
            Interval::ENTIRE
        }
    }

    /// Square root: increasing and `>= 0` where `x >= 0`; [`Interval::ENTIRE`] if any `x < 0`.
    pub fn sqrt(self) -> Interval {
        if self.lo >= 0.0 {
            self.increasing(f64::sqrt).clamp_below(0.0)
        } else {
            Interval::ENTIRE
        }
    }

    /// `|x|`: itself on `x >= 0`, negated on `x <= 0`, else `[0, max(-lo, hi)]` (no widening:
    /// exact).
    pub fn abs(self) -> Interval {
        if self.lo >= 0.0 {
            self
        } else if self.hi <= 0.0 {
            -self
        } else {
            Interval::new(0.0, (-self.lo).max(self.hi))
        }
    }

    /// Values below `floor` are impossible (widening must not push `exp` below 0).
    fn clamp_below(self, floor: f64) -> Interval {
        Interval::new(self.lo.max(floor), self.hi.max(floor))
    }

    fn clamp_unit(self) -> Interval {
        Interval::new(self.lo.max(-1.0), self.hi.min(1.0))
    }

    /// Sine: the hull of the end values, reaching `1` (`-1`) where the interval holds a maximum at
    /// `pi/2 + 2k pi` (minimum at `-pi/2 + 2k pi`), found with a small slack so rounding of the
    /// reduction cannot miss one; `[-1, 1]` for intervals `2 pi` wide or more.
    pub fn sin(self) -> Interval {
        if !(self.width() < TAU) {
            return Interval::new(-1.0, 1.0);
        }
        let (a, b) = (self.lo.sin(), self.hi.sin());
        let mut lo = a.min(b);
        let mut hi = a.max(b);
        // An extremum of sin at pi/2 + 2k pi (max) or -pi/2 + 2k pi (min) inside the interval;
        // the test is widened so that rounding of the reduction cannot miss one.
        let slack = 1e-12 * (1.0 + self.lo.abs().max(self.hi.abs()));
        let contains = |phase: f64| {
            let k = ((self.lo - slack - phase) / TAU).ceil();
            phase + k * TAU <= self.hi + slack
        };
        if contains(FRAC_PI_2) {
            hi = 1.0;
        }
        if contains(-FRAC_PI_2) {
            lo = -1.0;
        }
        Interval::widened(lo, hi).clamp_unit()
    }

    /// Cosine as `sin(x + pi/2)`.
    pub fn cos(self) -> Interval {
        (self + Interval::point(FRAC_PI_2)).sin()
    }

    /// Tangent: increasing between poles; [`Interval::ENTIRE`] where a pole `pi/2 + k pi` lies in
    /// (or within rounding of) the interval, or the interval is `pi` wide or more.
    pub fn tan(self) -> Interval {
        // A pole at pi/2 + k pi inside (or within rounding of) the interval: unbounded.
        let slack = 1e-12 * (1.0 + self.lo.abs().max(self.hi.abs()));
        let k = ((self.lo - slack - FRAC_PI_2) / PI).ceil();
        if !(self.width() < PI) || FRAC_PI_2 + k * PI <= self.hi + slack {
            return Interval::ENTIRE;
        }
        self.increasing(f64::tan)
    }

    /// Arcsine: increasing on `[-1, 1]`; [`Interval::ENTIRE`] where the interval leaves that
    /// domain.
    pub fn asin(self) -> Interval {
        if self.lo >= -1.0 && self.hi <= 1.0 {
            self.increasing(f64::asin)
        } else {
            Interval::ENTIRE
        }
    }

    /// Arccosine: decreasing on `[-1, 1]` (so `[acos hi, acos lo]`); [`Interval::ENTIRE`] outside
    /// it.
    pub fn acos(self) -> Interval {
        if self.lo >= -1.0 && self.hi <= 1.0 {
            Interval::widened(self.hi.acos(), self.lo.acos())
        } else {
            Interval::ENTIRE
        }
    }

    /// Arctangent: increasing everywhere.
    pub fn atan(self) -> Interval {
        self.increasing(f64::atan)
    }

    /// Hyperbolic sine: increasing everywhere.
    pub fn sinh(self) -> Interval {
        self.increasing(f64::sinh)
    }

    /// Hyperbolic cosine: `cosh |x|`, increasing in `|x|`, never below 1.
    pub fn cosh(self) -> Interval {
        let m = self.abs();
        Interval::widened(m.lo.cosh(), m.hi.cosh()).clamp_below(1.0)
    }

    /// Hyperbolic tangent: increasing, within `[-1, 1]`.
    pub fn tanh(self) -> Interval {
        self.increasing(f64::tanh).clamp_unit()
    }

    /// The sign function (`-1`, `0` or `1`) at each end: monotone, so its values lie between them.
    pub fn sign(self) -> Interval {
        let s = |x: f64| {
            if x > 0.0 {
                1.0
            } else if x < 0.0 {
                -1.0
            } else {
                0.0
            }
        };
        Interval::new(s(self.lo), s(self.hi))
    }

    /// The step function (`1` where `x >= 0`, else `0`) at each end: monotone, exact.
    pub fn step(self) -> Interval {
        let s = |x: f64| if x >= 0.0 { 1.0 } else { 0.0 };
        Interval::new(s(self.lo), s(self.hi))
    }

    /// `atan2(self, x)`: through `atan(y / x)` on the right half-plane, else all of `[-pi, pi]`.
    pub fn atan2(self, x: Interval) -> Interval {
        if x.lo > 0.0 {
            (self / x).atan()
        } else {
            Interval::widened(-PI, PI)
        }
    }

    /// `min(x, y)` over the box: the minimum of the lower ends to the minimum of the upper ones.
    pub fn min(self, o: Interval) -> Interval {
        Interval::new(self.lo.min(o.lo), self.hi.min(o.hi))
    }

    /// `max(x, y)` over the box: the maximum of the lower ends to the maximum of the upper ones.
    pub fn max(self, o: Interval) -> Interval {
        Interval::new(self.lo.max(o.lo), self.hi.max(o.hi))
    }
}

impl std::ops::Add for Interval {
    type Output = Interval;
    fn add(self, o: Interval) -> Interval {
        Interval::widened(self.lo + o.lo, self.hi + o.hi)
    }
}

impl std::ops::Sub for Interval {
    type Output = Interval;
    fn sub(self, o: Interval) -> Interval {
        Interval::widened(self.lo - o.hi, self.hi - o.lo)
    }
}

impl std::ops::Mul for Interval {
    type Output = Interval;
    fn mul(self, o: Interval) -> Interval {
        Interval::hull([
            self.lo * o.lo,
            self.lo * o.hi,
            self.hi * o.lo,
            self.hi * o.hi,
        ])
    }
}

impl std::ops::Div for Interval {
    type Output = Interval;
    fn div(self, o: Interval) -> Interval {
        if o.lo <= 0.0 && o.hi >= 0.0 {
            return Interval::ENTIRE;
        }
        self * Interval::widened(1.0 / o.hi, 1.0 / o.lo)
    }
}

impl std::ops::Neg for Interval {
    type Output = Interval;
    fn neg(self) -> Interval {
        Interval::new(-self.hi, -self.lo)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::expr::Expr;
    use crate::math::rng::SplitMix64;

    const SOURCES: &[&str] = &[
        "0.5*sin(x + 1.3*t) + 0.2*sin(2*x + 0.9*t) + 0.3*cos(y + 1.1*t)",
        "x^2 - y^3 + x*y",
        "exp(-(x^2 + y^2)/4) * cos(3*x)",
        "sqrt(x^2 + y^2 + 1) - ln(x^2 + 2)",
        "tan(0.3*x) + atan(y) - tanh(x*y)",
        "abs(x - y) + min(x, y) * max(sin(x), cos(y))",
        "sinh(0.5*x) / cosh(y) + atan2(y, x + 20)",
        "(x^2 + 1)^1.5 - 2^y + asin(0.1*x) * acos(0.1*y)",
        "1/(x^2 + 0.5) - x^(-2)",
    ];

    #[test]
    fn bounds_contain_every_value_on_random_boxes() {
        let mut rng = SplitMix64::new(7);
        let mut checked = 0;
        for src in SOURCES {
            let e = Expr::parse(src, &["x", "y", "t"]).unwrap();
            let derivatives = [e.derivative(0), e.derivative(1)];
            for _ in 0..400 {
                let (x0, y0) = (rng.range(-9.0, 9.0), rng.range(-9.0, 9.0));
                let (wx, wy) = (rng.range(0.0, 2.0).powi(3), rng.range(0.0, 2.0).powi(3));
                let t = rng.range(0.0, 5.0);
                let b = [
                    Interval::new(x0, x0 + wx),
                    Interval::new(y0, y0 + wy),
                    Interval::point(t),
                ];
                for f in std::iter::once(&e).chain(&derivatives) {
                    let bound = f.bounds(&b);
                    for _ in 0..20 {
                        let p = [x0 + wx * rng.unit(), y0 + wy * rng.unit(), t];
                        let v = f.eval(&p);
                        if v.is_finite() {
                            assert!(
                                bound.contains(v),
                                "{}: {v} at {p:?} outside {bound:?}",
                                f.source()
                            );
                            checked += 1;
                        }
                    }
                }
            }
        }
        assert!(checked > 100_000, "{checked}");
    }

    #[test]
    fn bounds_are_tight_on_small_boxes_and_safe_at_poles() {
        let s = Interval::new(0.0, PI).sin();
        assert!(s.lo <= 0.0 && s.lo > -1e-15 && s.hi == 1.0, "{s:?}");
        let c = Interval::new(3.0, 3.3).cos();
        assert!(c.lo == -1.0 && (c.hi - 3.3f64.cos()).abs() < 1e-14, "{c:?}");
        let narrow = Interval::new(0.1, 0.1 + 1e-6).sin();
        assert!(narrow.width() < 2e-6, "{narrow:?}");
        assert_eq!(Interval::new(1.0, 2.0).tan(), Interval::ENTIRE);
        assert_eq!(Interval::new(-1.0, 1.0).ln(), Interval::ENTIRE);
        assert_eq!(
            Interval::new(1.0, 2.0) / Interval::new(-1.0, 1.0),
            Interval::ENTIRE
        );
        let sq = Interval::new(-2.0, 3.0).powi(2);
        assert!(sq.lo == 0.0 && (sq.hi - 9.0).abs() < 1e-14, "{sq:?}");
        assert!(Interval::new(0.0, 1.0).exp().lo >= 0.0);
        // an undefined point inside makes the whole expression's bound useless, never wrong
        let e = Expr::parse("ln(x)", &["x"]).unwrap();
        assert_eq!(e.bounds(&[Interval::new(-1.0, 1.0)]), Interval::ENTIRE);
    }
}
