//! Ray casting by an implicit equation `F(p) = 0` sampled along the ray: `g(t) = F(origin + t dir)`.
//!
//! - [`IntersectMethod::Robust`]: samples `g` at steps no longer than the surface's feature size
//!   inside its bounds, takes the first sign change, and closes the bracket by the Illinois
//!   variant of regula falsi to full double precision (a bracket is never lost, so the root found
//!   is the first one the sampling can see).
//! - [`IntersectMethod::Newton`]: the thesis's section 3.5.1 as written: Newton from `s = 1` (the
//!   slide), 5 steps, the derivative a forward difference quotient with `eps = 0.001`.
//! - [`IntersectMethod::March`]: the thesis's section 3.5.2 as written: step `s` by `1 / (20 |LM|)`
//!   from `s = 1` until `g` changes sign, at most 200 steps, and take that sample as the hit.
//!
//! The last two are baselines, reproduced so benchmarks can put their error beside ours.

/// How a ray meets a surface (`intersect` in the scene file, after `auto` is resolved).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum IntersectMethod {
    /// Closed form for surfaces of degree <= 4 (the robust quartic solver), BVH for meshes.
    Exact,
    /// First sign change within the bounds, then Illinois to full precision.
    Robust,
    /// The 2003 Newton iteration (5 steps from the slide, difference quotient).
    Newton,
    /// The 2003 interval stepping (`1/(20 |LM|)` steps, at most 200).
    March,
}

impl IntersectMethod {
    /// The method's name as scene files write it (`intersect = "exact"`, ...).
    pub fn name(self) -> &'static str {
        match self {
            IntersectMethod::Exact => "exact",
            IntersectMethod::Robust => "robust",
            IntersectMethod::Newton => "newton",
            IntersectMethod::March => "march",
        }
    }
}

/// The thesis's Newton: number of steps.
pub const NEWTON_2003_STEPS: usize = 5;
/// The thesis's Newton: forward difference step in `s`.
pub const NEWTON_2003_EPS: f64 = 0.001;
/// The thesis's marching: at most this many steps.
pub const MARCH_2003_MAX_STEPS: usize = 200;
/// The thesis's marching: the step is `1 / (MARCH_2003_DIVISOR * |LM|)` in `s`.
pub const MARCH_2003_DIVISOR: f64 = 20.0;
/// The robust method never takes more samples than this along one ray.
pub const ROBUST_MAX_SAMPLES: usize = 1 << 14;
/// Illinois iterations after which the bracket is returned as it is (never reached in practice:
/// the bracket reaches adjacent doubles in well under 100 steps).
const ILLINOIS_MAX_STEPS: usize = 200;

/// The first root of `g` in `[t0, t1]` seen by sampling at steps of at most `step`; `g` is `None`
/// where the surface is not defined (outside a graph's domain), and no bracket spans such a gap.
///
/// Between two samples of one sign, the parabola through them and the previous sample is
/// checked: where it dips through zero (a ray grazing the surface, its chord shorter than a
/// step), the interval is searched again [`ROBUST_GRAZE_SPLITS`] times finer, recursively up to
/// [`ROBUST_GRAZE_DEPTH`] levels.
pub fn robust_first_root(
    g: impl Fn(f64) -> Option<f64>,
    t0: f64,
    t1: f64,
    step: f64,
) -> Option<f64> {
    if !(t1 > t0) || !(step > 0.0) {
        return None;
    }
    let n = (((t1 - t0) / step).ceil() as usize).clamp(1, ROBUST_MAX_SAMPLES);
    scan(&g, t0, t1, n, 0)
}

/// Splits of a grazing interval per level.
pub const ROBUST_GRAZE_SPLITS: usize = 8;
/// Levels of grazing refinement.
pub const ROBUST_GRAZE_DEPTH: u32 = 4;

fn scan(g: &impl Fn(f64) -> Option<f64>, t0: f64, t1: f64, n: usize, depth: u32) -> Option<f64> {
    let mut prev: Option<(f64, f64)> = None;
    let mut before: Option<(f64, f64)> = None;
    for i in 0..=n {
        let t = if i == n {
            t1
        } else {
            t0 + (t1 - t0) * (i as f64 / n as f64)
        };
        let Some(v) = g(t).filter(|v| v.is_finite()) else {
            prev = None;
            before = None;
            continue;
        };
        if v == 0.0 && t > t0 {
            return Some(t);
        }
        if let Some((ta, va)) = prev {
            if (va < 0.0) != (v < 0.0) && va != 0.0 {
                return Some(illinois(g, ta, va, t, v));
            }
            if depth < ROBUST_GRAZE_DEPTH {
                // The third point of the parabola: the previous sample, or (first interval) the
                // midpoint.
                let third = before.or_else(|| {
                    let tm = 0.5 * (ta + t);
                    g(tm).filter(|v| v.is_finite()).map(|vm| (tm, vm))
                });
                let dips = match third {
                    Some(m) if m.0 > ta => {
                        (m.1 < 0.0) != (va < 0.0)
                            || parabola_dips(Some((ta, va)), m, (t, v), (ta, t))
                    }
                    Some(b) => parabola_dips(Some(b), (ta, va), (t, v), (ta, t)),
                    None => false,
                };
                if dips {
                    if let Some(r) = scan(g, ta, t, ROBUST_GRAZE_SPLITS, depth + 1) {
                        return Some(r);
                    }
                }
            }
        }
        before = prev;
        prev = Some((t, v));
    }
    None
}

/// Whether the parabola through three samples `a < b < c` (all of one sign) crosses zero at its
/// vertex, with the vertex inside `within`.
fn parabola_dips(a: Option<(f64, f64)>, b: (f64, f64), c: (f64, f64), within: (f64, f64)) -> bool {
    let Some(a) = a else { return false };
    // Newton form: p(t) = va + d1 (t - ta) + d2 (t - ta)(t - tb)
    let d1 = (b.1 - a.1) / (b.0 - a.0);
    let d12 = (c.1 - b.1) / (c.0 - b.0);
    let d2 = (d12 - d1) / (c.0 - a.0);
    if !(d2.is_finite()) || d2 == 0.0 {
        return false;
    }
    // vertex of the parabola
    let tv = 0.5 * (a.0 + b.0) - d1 / (2.0 * d2);
    if !(tv > within.0 && tv < within.1) {
        return false;
    }
    let pv = a.1 + d1 * (tv - a.0) + d2 * (tv - a.0) * (tv - b.0);
    (pv < 0.0) != (b.1 < 0.0)
}

/// Closes a sign-change bracket `[a, b]` of `g` by the Illinois method to adjacent doubles.
fn illinois(
    g: &impl Fn(f64) -> Option<f64>,
    mut a: f64,
    mut fa: f64,
    mut b: f64,
    mut fb: f64,
) -> f64 {
    let mut side = 0i8;
    for _ in 0..ILLINOIS_MAX_STEPS {
        let mut c = (a * fb - b * fa) / (fb - fa);
        if !(c > a.min(b) && c < a.max(b)) {
            c = 0.5 * (a + b);
        }
        if c == a || c == b {
            break;
        }
        let Some(fc) = g(c).filter(|v| v.is_finite()) else {
            break;
        };
        if fc == 0.0 {
            return c;
        }
        if (fc < 0.0) == (fb < 0.0) {
            b = c;
            fb = fc;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        } else {
            a = c;
            fa = fc;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        }
        if (b - a).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs()) {
            break;
        }
    }
    if fa.abs() < fb.abs() { a } else { b }
}

/// The thesis's Newton iteration from `s0` (see the module docs); the hit is wherever the five
/// steps end, if that is finite and inside `range`.
pub fn newton_2003(g: impl Fn(f64) -> Option<f64>, s0: f64, range: (f64, f64)) -> Option<f64> {
    let mut s = s0;
    for _ in 0..NEWTON_2003_STEPS {
        let fs = g(s)?;
        let dfs = (g(s + NEWTON_2003_EPS)? - fs) / NEWTON_2003_EPS;
        s -= fs / dfs;
        if !s.is_finite() {
            return None;
        }
    }
    (s > range.0 && s < range.1).then_some(s)
}

/// The thesis's marching from `s0` by `1 / (20 |LM|)` (see the module docs).
pub fn march_2003(
    g: impl Fn(f64) -> Option<f64>,
    s0: f64,
    lm_length: f64,
    range: (f64, f64),
) -> Option<f64> {
    let delta = 1.0 / (MARCH_2003_DIVISOR * lm_length);
    let start = g(s0)?;
    let mut s = s0;
    for _ in 0..MARCH_2003_MAX_STEPS {
        s += delta;
        match g(s) {
            Some(v) if (v < 0.0) != (start < 0.0) => return (s < range.1).then_some(s),
            _ => {}
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn robust_finds_the_first_of_several_roots_to_full_precision() {
        // roots at 1.5, 2.25, 3
        let g = |t: f64| Some((t - 1.5) * (t - 2.25) * (t - 3.0));
        let r = robust_first_root(g, 1.0, 4.0, 0.1).unwrap();
        assert!(
            (r - 1.5).abs() <= 4.0 * f64::EPSILON * 1.5,
            "error {}",
            r - 1.5
        );
    }

    #[test]
    fn robust_skips_undefined_gaps() {
        let g = |t: f64| {
            if (1.9..2.1).contains(&t) {
                None
            } else {
                Some(t - 2.0)
            }
        };
        assert_eq!(robust_first_root(g, 1.0, 3.0, 0.05), None);
    }

    #[test]
    fn newton_2003_converges_on_a_simple_crossing_but_not_exactly() {
        let g = |s: f64| Some(s * s - 2.0);
        let s = newton_2003(g, 1.0, (0.0, 10.0)).unwrap();
        assert!((s - 2f64.sqrt()).abs() < 1e-3);
    }

    #[test]
    fn march_2003_overshoots_by_less_than_a_step() {
        let g = |s: f64| Some(1.7 - s);
        let s = march_2003(g, 1.0, 2.0, (0.0, 10.0)).unwrap();
        assert!((1.7..1.7 + 1.0 / 40.0 + 1e-12).contains(&s), "{s}");
    }
}
