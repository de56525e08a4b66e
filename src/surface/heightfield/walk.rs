//! The ray cast through the levels of a [`HeightBounds`] (the module docs of [`super`] give the
//! method): the part of a segment where the ray meets a cell's band, Amanatides & Woo's cell
//! traversal, and the search in one fine cell (Newton where `g` is monotone, the grazing
//! bisection where it may not be, the sampled search where a height is undefined).

use std::ops::ControlFlow;

use glam::DVec2;

use super::super::implicit::robust_first_root;
use super::{
    Band, GRAZE_MIN_RELATIVE, HeightBounds, HeightHit, NEWTON_MAX_STEPS, NEWTON_TOLERANCE_RELATIVE,
    NORMAL_TOLERANCE, ROBUST_GRAZE_EVALUATIONS, Sample3,
};
use crate::geom::Ray;

/// `min` without NaN handling (the second argument when either is NaN): one instruction.
#[inline(always)]
fn fmin(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// `max` without NaN handling (the second argument when either is NaN).
#[inline(always)]
fn fmax(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// `g`, `g'` and the height's gradient at a point of the ray.
#[derive(Clone, Copy, Debug)]
struct RaySample {
    t: f64,
    g: f64,
    dg: f64,
    grad: DVec2,
}

impl HeightBounds {
    /// The first root in `range` of `g(t) = z(t) - f(x(t), y(t))` along `ray`, where
    /// `height(x, y)` gives `[f, f_x, f_y]` (see the module docs for the method and what it
    /// may miss).
    pub fn first_hit(
        &self,
        ray: &Ray,
        range: (f64, f64),
        height: impl Fn(f64, f64) -> Sample3,
    ) -> Option<HeightHit> {
        let (t0, t1) = self.aabb().ray_interval(ray, range)?;
        let dir_len = ray.dir.length();
        let dh = ray.dir.truncate().length();
        let mut walk = Walk {
            hb: self,
            ray,
            local: Ray {
                origin: ray.origin - self.origin.extend(0.0),
                dir: ray.dir,
            },
            height,
            sign: None,
            tol_t: NEWTON_TOLERANCE_RELATIVE * self.size / dir_len,
            min_t: GRAZE_MIN_RELATIVE * self.size / dir_len,
            dh2: dh * dh,
            dh,
            inv_dir: ray.dir.truncate().recip(),
            last: None,
        };
        let top = self.levels.len() - 1;
        match walk.level(top, [0, 0], [0, 0], t0, t1) {
            ControlFlow::Break(hit) => Some(hit),
            ControlFlow::Continue(()) => None,
        }
    }
}

impl Band {
    /// The part of `[ta, tb]` where `lo <= L(t) <= hi`, and whether `g > 0` at `ta` and at `tb`
    /// where the band decides it (`None`: inside the band). `ray` is relative to the domain's
    /// corner and the band in its final form (`z0` at the corner).
    #[inline]
    fn interval(&self, ray: &Ray, ta: f64, tb: f64) -> Clip {
        let o = ray.origin;
        let d = ray.dir;
        let alpha = o.z - self.z0 - self.a * o.x - self.b * o.y;
        let beta = d.z - self.a * d.x - self.b * d.y;
        let l = |t: f64| alpha + beta * t;
        let (la, lb) = (l(ta), l(tb));
        if fmax(la, lb) < self.lo {
            return Clip::Outside(false);
        }
        if fmin(la, lb) > self.hi {
            return Clip::Outside(true);
        }
        if beta == 0.0 {
            let v = l(ta);
            return if v > self.hi {
                Clip::Outside(true)
            } else if v < self.lo {
                Clip::Outside(false)
            } else {
                Clip::Inside {
                    u: ta,
                    w: tb,
                    u_sign: None,
                    w_sign: None,
                    alpha,
                    beta,
                }
            };
        }
        let inv = 1.0 / beta;
        let (s_lo, s_hi) = ((self.lo - alpha) * inv, (self.hi - alpha) * inv);
        // entering the band at s, leaving at e; the sign of g before s is positive iff L
        // decreases (it comes from above hi)
        let (s, e) = if beta > 0.0 {
            (s_lo, s_hi)
        } else {
            (s_hi, s_lo)
        };
        let before = beta < 0.0;
        let (u, u_sign) = if s > ta {
            (fmin(s, tb), Some(before))
        } else {
            (ta, None)
        };
        let (w, w_sign) = if e < tb {
            (fmax(e, u), Some(!before))
        } else {
            (tb, None)
        };
        Clip::Inside {
            u,
            w,
            u_sign,
            w_sign,
            alpha,
            beta,
        }
    }
}

/// Where a ray's segment meets a cell's band.
enum Clip {
    /// Nowhere; `g` has this sign (`true`: positive) over the whole segment.
    Outside(bool),
    /// On `[u, w]`, with the sign of `g` at `u` / `w` where the band decides it; `L(t) = alpha +
    /// beta t`.
    Inside {
        u: f64,
        w: f64,
        u_sign: Option<bool>,
        w_sign: Option<bool>,
        alpha: f64,
        beta: f64,
    },
}

/// Amanatides & Woo's traversal of the cells `[lo, hi]` (inclusive indices) of the grid at
/// `origin` with cell size `cell` that a ray crosses over `[ta, tb]`, in order.
struct Dda {
    i: usize,
    j: usize,
    lo: [usize; 2],
    hi: [usize; 2],
    next: [f64; 2],
    delta: [f64; 2],
    up: [bool; 2],
    t: f64,
    tb: f64,
    done: bool,
}

impl Dda {
    /// `inv_dir` is `1 / ray.dir.xy` per axis (infinite for a zero component), `inv_cell`
    /// `1 / cell`.
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn new(
        origin: DVec2,
        cell: DVec2,
        inv_cell: DVec2,
        lo: [usize; 2],
        hi: [usize; 2],
        ray: &Ray,
        inv_dir: DVec2,
        ta: f64,
        tb: f64,
    ) -> Dda {
        let start = (ray.at(ta).truncate() - origin) * inv_cell;
        // `as` saturates (negative and NaN give 0), so this is floor, clamped
        let clamp = |v: f64, lo: usize, hi: usize| (v as usize).clamp(lo, hi);
        let i = clamp(start.x, lo[0], hi[0]);
        let j = clamp(start.y, lo[1], hi[1]);
        let d = ray.dir.truncate();
        let wall = |pos: usize, dir: f64, inv: f64, cell: f64, origin: f64, o: f64| {
            if dir > 0.0 {
                ((origin + (pos + 1) as f64 * cell - o) * inv, cell * inv)
            } else if dir < 0.0 {
                ((origin + pos as f64 * cell - o) * inv, -cell * inv)
            } else {
                (f64::INFINITY, f64::INFINITY)
            }
        };
        let (nx, dx) = wall(i, d.x, inv_dir.x, cell.x, origin.x, ray.origin.x);
        let (ny, dy) = wall(j, d.y, inv_dir.y, cell.y, origin.y, ray.origin.y);
        Dda {
            i,
            j,
            lo,
            hi,
            next: [nx, ny],
            delta: [dx, dy],
            up: [d.x > 0.0, d.y > 0.0],
            t: ta,
            tb,
            done: !(ta <= tb),
        }
    }

    /// The next cell and the ray's stretch over it.
    #[inline]
    fn next(&mut self) -> Option<(usize, usize, f64, f64)> {
        if self.done {
            return None;
        }
        let (i, j, t) = (self.i, self.j, self.t);
        let t_exit = fmax(fmin(fmin(self.next[0], self.next[1]), self.tb), t);
        if !(t_exit < self.tb) {
            self.done = true;
        } else if self.next[0] <= self.next[1] {
            if (self.up[0] && i >= self.hi[0]) || (!self.up[0] && i <= self.lo[0]) {
                self.done = true;
            } else {
                self.i = if self.up[0] { i + 1 } else { i - 1 };
                self.next[0] += self.delta[0];
            }
        } else if (self.up[1] && j >= self.hi[1]) || (!self.up[1] && j <= self.lo[1]) {
            self.done = true;
        } else {
            self.j = if self.up[1] { j + 1 } else { j - 1 };
            self.next[1] += self.delta[1];
        }
        self.t = t_exit;
        Some((i, j, t, t_exit))
    }
}

/// One ray's walk: the sign of `g` where the walk stands, and the last evaluation (reused when
/// the same point is asked for again).
struct Walk<'a, H> {
    hb: &'a HeightBounds,
    ray: &'a Ray,
    /// The ray with its origin relative to the domain's corner.
    local: Ray,
    height: H,
    /// Sign of `g` (`true`: positive) at the start of the segment being visited, when known.
    sign: Option<bool>,
    /// Newton's tolerance and the grazing search's shortest part, in `t`.
    tol_t: f64,
    min_t: f64,
    /// `|d_xy|` and its square; `1 / d_xy` per axis.
    dh: f64,
    inv_dir: DVec2,
    dh2: f64,
    last: Option<RaySample>,
}

/// Outcome of a search in one fine cell.
enum Cell {
    Hit(HeightHit),
    /// No root; `g` has this sign at the cell segment's end, where known.
    Miss(Option<bool>),
}

impl<H: Fn(f64, f64) -> Sample3> Walk<'_, H> {
    #[inline]
    fn sample(&mut self, t: f64) -> Option<RaySample> {
        if let Some(s) = self.last {
            if s.t == t {
                return Some(s);
            }
        }
        let p = self.ray.at(t);
        let [f, fx, fy] = (self.height)(p.x, p.y);
        let d = self.ray.dir;
        let s = RaySample {
            t,
            g: p.z - f,
            dg: d.z - fx * d.x - fy * d.y,
            grad: DVec2::new(fx, fy),
        };
        if !(s.g.is_finite() && s.dg.is_finite()) {
            return None;
        }
        self.last = Some(s);
        Some(s)
    }

    /// Walks the cells `[lo, hi]` (inclusive) of level `l` that the ray crosses over
    /// `[ta, tb]`, descending into those whose band it meets; `self.sign` is the sign of `g` at
    /// `ta` if known.
    fn level(
        &mut self,
        l: usize,
        lo: [usize; 2],
        hi: [usize; 2],
        ta: f64,
        tb: f64,
    ) -> ControlFlow<HeightHit> {
        let hb = self.hb;
        let level = &hb.levels[l];
        let mut dda = Dda::new(
            DVec2::ZERO,
            level.cell,
            level.inv_cell,
            lo,
            hi,
            &self.local,
            self.inv_dir,
            ta,
            tb,
        );
        while let Some((i, j, ca, cb)) = dda.next() {
            if l == 0 {
                self.fine_cell(i, j, ca, cb)?;
                continue;
            }
            let band = &level.bands[j * level.n[0] + i];
            match band.interval(&self.local, ca, cb) {
                Clip::Outside(s) => self.sign = Some(s),
                Clip::Inside {
                    u,
                    w,
                    u_sign,
                    w_sign,
                    ..
                } => {
                    if u_sign.is_some() {
                        self.sign = u_sign;
                    }
                    let child = &hb.levels[l - 1];
                    let f = level.factor;
                    let clo = [i * f, j * f];
                    let chi = [
                        (clo[0] + f - 1).min(child.n[0] - 1),
                        (clo[1] + f - 1).min(child.n[1] - 1),
                    ];
                    self.level(l - 1, clo, chi, u, w)?;
                    if w_sign.is_some() {
                        self.sign = w_sign;
                    }
                }
            }
        }
        ControlFlow::Continue(())
    }

    /// Visits fine cell `(i, j)` over `[fa, fb]`; `self.sign` is the sign at `fa` if known.
    #[inline]
    fn fine_cell(&mut self, i: usize, j: usize, fa: f64, fb: f64) -> ControlFlow<HeightHit> {
        let hb = self.hb;
        let level = &hb.levels[0];
        let band = level.bands[j * level.n[0] + i];
        match band.interval(&self.local, fa, fb) {
            Clip::Outside(s) => {
                self.sign = Some(s);
                ControlFlow::Continue(())
            }
            Clip::Inside {
                u,
                w,
                u_sign,
                w_sign,
                alpha,
                beta,
            } => {
                let entry = u_sign.or(self.sign);
                let out = if !band.kappa.is_finite() {
                    self.sampled(u, w, hb.levels[0].cell.min_element() * 0.5)
                } else if beta.abs() > band.slope * self.dh {
                    let guess = -alpha / beta;
                    self.monotone(u, entry, w, w_sign, guess, band.kappa * self.dh2)
                } else {
                    self.graze(u, w, band.kappa * self.dh2)
                };
                match out {
                    Cell::Hit(h) => ControlFlow::Break(h),
                    Cell::Miss(s) => {
                        self.sign = w_sign.or(s);
                        ControlFlow::Continue(())
                    }
                }
            }
        }
    }

    /// `g` is strictly monotone on `[u, w]`; `u_sign`, `w_sign` are its signs at the ends where
    /// known. `k2` bounds `|g''|`.
    fn monotone(
        &mut self,
        u: f64,
        u_sign: Option<bool>,
        w: f64,
        w_sign: Option<bool>,
        guess: f64,
        k2: f64,
    ) -> Cell {
        let lo_pos = match u_sign {
            Some(s) => s,
            None => match self.sample(u) {
                Some(s) if s.g == 0.0 => return Cell::Hit(self.hit(u, s, None)),
                Some(s) => s.g > 0.0,
                None => return self.sampled(u, w, self.hb.levels[0].cell.min_element() * 0.5),
            },
        };
        if w_sign == Some(lo_pos) {
            return Cell::Miss(w_sign);
        }
        self.newton(u, lo_pos, w, w_sign, guess, k2)
    }

    /// Safeguarded Newton for the one root of a monotone `g` in `[lo, hi]`, `g(lo)` of sign
    /// `lo_pos`; `hi_sign` is the sign at `hi` where known (where not, the root may lie beyond
    /// `hi`, which is evaluated when a step leaves the bracket).
    fn newton(
        &mut self,
        mut lo: f64,
        lo_pos: bool,
        mut hi: f64,
        mut hi_sign: Option<bool>,
        guess: f64,
        k2: f64,
    ) -> Cell {
        let end = hi;
        let mut t = if guess > lo && guess < hi {
            guess
        } else {
            0.5 * (lo + hi)
        };
        let mut prev: Option<RaySample> = None;
        for _ in 0..NEWTON_MAX_STEPS {
            let Some(s) = self.sample(t) else {
                return self.sampled(lo, end, self.hb.levels[0].cell.min_element() * 0.5);
            };
            if s.g == 0.0 {
                return Cell::Hit(self.hit(t, s, None));
            }
            let pos = s.g > 0.0;
            if pos == lo_pos {
                lo = t;
            } else {
                hi = t;
                hi_sign = Some(pos);
            }
            let step = -s.g / s.dg;
            let mut next = t + step;
            let inside = next > lo && next < hi;
            let m = s.dg.abs() - k2 * step.abs();
            if inside && m > 0.0 && k2 * step * step <= 2.0 * m * self.tol_t {
                // The gradient at `next`: moved by the last two samples' difference, or, after a
                // single sample, evaluated again where moving it unchecked would be off by
                // more than NORMAL_TOLERANCE (|grad f| changes by at most kappa |step d_xy|).
                if prev.is_none() && k2 * step.abs() > NORMAL_TOLERANCE * self.dh {
                    if let Some(e) = self.sample(next) {
                        return Cell::Hit(self.hit(next, e, None));
                    }
                }
                return Cell::Hit(self.hit(next, s, prev));
            }
            if !inside && hi_sign.is_none() && next >= hi {
                // Newton points past the cell: is the root in it at all?
                let Some(e) = self.sample(hi) else {
                    return self.sampled(lo, end, self.hb.levels[0].cell.min_element() * 0.5);
                };
                if e.g == 0.0 {
                    return Cell::Hit(self.hit(hi, e, None));
                }
                if (e.g > 0.0) == lo_pos {
                    return Cell::Miss(Some(lo_pos));
                }
                hi_sign = Some(e.g > 0.0);
                let from_end = hi - e.g / e.dg;
                next = if from_end > lo && from_end < hi {
                    from_end
                } else {
                    0.5 * (lo + hi)
                };
            } else if !inside {
                next = 0.5 * (lo + hi);
            }
            if hi_sign.is_some() && (hi - lo) <= 4.0 * f64::EPSILON * lo.abs().max(hi.abs()) {
                return Cell::Hit(self.hit(t, s, None));
            }
            prev = Some(s);
            t = next;
        }
        match (hi_sign, self.last) {
            (Some(_), Some(s)) => Cell::Hit(self.hit(s.t, s, None)),
            _ => Cell::Miss(None),
        }
    }

    /// The hit at `t`, with the gradient of `s` moved to `t` by the last two samples' difference.
    #[inline]
    fn hit(&self, t: f64, s: RaySample, prev: Option<RaySample>) -> HeightHit {
        let mut grad = s.grad;
        if let Some(p) = prev {
            let dt = s.t - p.t;
            if dt != 0.0 {
                let moved = grad + (s.grad - p.grad) * ((t - s.t) / dt);
                if moved.is_finite() {
                    grad = moved;
                }
            }
        }
        HeightHit { t, grad }
    }

    /// `g` may turn on `[u, w]` (a ray nearly parallel to the cell's plane): bisect, dropping
    /// parts that the curvature bound `k2` proves free of roots (see the module docs).
    fn graze(&mut self, u: f64, w: f64, k2: f64) -> Cell {
        let (Some(a), Some(b)) = (self.sample(u), self.sample(w)) else {
            return self.sampled(u, w, self.hb.levels[0].cell.min_element() * 0.5);
        };
        // depth-first, first part first; a small explicit stack
        let mut stack: Vec<(RaySample, RaySample)> = vec![(a, b)];
        let mut evaluations = 0;
        while let Some((a, b)) = stack.pop() {
            if a.g == 0.0 {
                return Cell::Hit(self.hit(a.t, a, None));
            }
            let len = b.t - a.t;
            let pa = a.g > 0.0;
            let crossing = b.g == 0.0 || (b.g > 0.0) != pa;
            let short = len <= self.min_t || evaluations >= ROBUST_GRAZE_EVALUATIONS;
            if crossing {
                // one root if g' cannot vanish in between (|g''| <= k2), or if we cannot split
                // further
                if a.dg.abs() > k2 * len || b.dg.abs() > k2 * len || short {
                    let guess = a.t - a.g / a.dg;
                    return self.newton(a.t, pa, b.t, Some(!pa), guess, k2);
                }
            } else if short || a.g.abs().min(b.g.abs()) > k2 * len * len / 8.0 {
                // g stays above its chord minus k2 len^2 / 8: no root
                continue;
            }
            let tm = 0.5 * (a.t + b.t);
            let Some(m) = self.sample(tm) else {
                return self.sampled(a.t, b.t, self.hb.levels[0].cell.min_element() * 0.5);
            };
            evaluations += 1;
            stack.push((m, b));
            stack.push((a, m));
        }
        Cell::Miss(Some(b.g > 0.0))
    }

    /// The sampled search of [`robust_first_root`] on `[u, w]` with a horizontal step `step`
    /// (cells with undefined heights), then the gradient at its root.
    fn sampled(&mut self, u: f64, w: f64, step: f64) -> Cell {
        let dt = if self.dh > 0.0 {
            step / self.dh
        } else {
            f64::INFINITY
        };
        let ray = self.ray;
        let g = |t: f64| {
            let p = ray.at(t);
            let v = p.z - (self.height)(p.x, p.y)[0];
            v.is_finite().then_some(v)
        };
        match robust_first_root(g, u, w, dt.min((w - u).max(f64::MIN_POSITIVE))) {
            Some(t) => {
                let p = ray.at(t);
                let [_, fx, fy] = (self.height)(p.x, p.y);
                Cell::Hit(HeightHit {
                    t,
                    grad: DVec2::new(fx, fy),
                })
            }
            None => Cell::Miss(None),
        }
    }
}
