//! Function graphs `z = f(x, y)` over a rectangle: the general [`Graph`] (an expression in
//! `x, y, t`) and the thesis's polynomial [`QuarticGraph`]
//! `z = sum_i cx[i] x^(4-i) + cy[i] y^(4-i) + d`.
//!
//! The patch is the domain itself: `S(x, y) = (x, y, f(x, y))`, `S_x = (1, 0, f_x)`,
//! `S_y = (0, 1, f_y)`, normal `(-f_x, -f_y, 1) / |..|` (pointing up). The implicit equation is
//! `F(p) = p_z - f(p_x, p_y)`, defined over the domain only, so a ray can only hit the graph
//! above (or below) its rectangle.
//!
//! `robust` walks the ray through the tessellation grid's cells and, inside those whose height
//! band it meets, through a lattice `HEIGHT_SAMPLES_PER_CELL` times finer; where a fine cell's
//! band proves `F` monotone along the ray, a safeguarded Newton iteration on `F` and its
//! derivative (from `f`, `f_x`, `f_y` in one program) finds the hit, about two evaluations per
//! ray ([`super::heightfield`] has the method and its limits). The hit's normal comes from the
//! gradient Newton computed last, so no further evaluation is needed.

use std::collections::TryReserveError;

use glam::{DVec2, DVec3};

use super::heightfield::HeightBounds;
use super::implicit::{IntersectMethod, march_2003, newton_2003};
use super::single_hit::{SingleHit, prove_graph};
use super::{
    LocalSurface, PatchJet, PatchPoint, RayHit, SurfaceParam, SurfacePoint, Tessellation,
    grid_patch,
};
use crate::geom::poly::{first_root_bracketed, solve_cubic};
use crate::geom::{Aabb, Ray};
use crate::math::expr::{Expr, ExprSet, LANES};
use crate::math::interval::Interval;

/// Samples per tessellation cell (per axis) when the cells' height bounds are measured.
pub const HEIGHT_SAMPLES_PER_CELL: u32 = 4;

/// `z = f(x, y, t)` over `[x0, x1] x [y0, y1]`, at a fixed time `t`.
#[derive(Clone, Debug)]
pub struct Graph {
    f: Expr,
    /// `f_x` and `f_y`, for interval bounds (the lamp-visibility proof).
    slopes: [Expr; 2],
    /// `f`, `f_x`, `f_y` in one program (shared subexpressions computed once).
    with_gradient: ExprSet,
    t: f64,
    x: [f64; 2],
    y: [f64; 2],
    cells: HeightBounds,
}

impl Graph {
    /// `f` takes the variables `x, y, t` in that order. The height range is sampled on a grid
    /// `HEIGHT_SAMPLES_PER_CELL` times finer than `resolution`.
    pub fn new(f: &Expr, t: f64, x: [f64; 2], y: [f64; 2], resolution: [u32; 2]) -> Graph {
        Self::try_new(f, t, x, y, resolution)
            .unwrap_or_else(|e| panic!("a graph of {resolution:?} cells: {e}"))
    }

    /// [`Graph::new`], or the failure to allocate its height bounds (whose size comes from
    /// `resolution`, [`HeightBounds::estimated_bytes`]).
    pub fn try_new(
        f: &Expr,
        t: f64,
        x: [f64; 2],
        y: [f64; 2],
        resolution: [u32; 2],
    ) -> Result<Graph, TryReserveError> {
        let with_gradient = ExprSet::with_derivatives(f, &[0, 1]);
        // the lattice in one pass (each sine of x or y alone once per column or row), the
        // same values as `height_grad` point by point
        let cells = HeightBounds::try_build_lattice(
            x,
            y,
            resolution,
            HEIGHT_SAMPLES_PER_CELL,
            |xs, ys, samples| {
                samples.resize(xs.len() * ys.len(), [0.0; 3]);
                with_gradient.eval_grid(xs, ys, &[0.0, 0.0, t], samples.as_flattened_mut());
            },
        )?;
        Ok(Graph {
            f: f.clone(),
            slopes: [f.derivative(0), f.derivative(1)],
            with_gradient,
            t,
            x,
            y,
            cells,
        })
    }

    #[inline]
    fn height(&self, x: f64, y: f64) -> f64 {
        self.f.eval(&[x, y, self.t])
    }

    /// `[f, f_x, f_y]` at `(x, y)`.
    #[inline]
    fn height_grad(&self, x: f64, y: f64) -> [f64; 3] {
        let mut o = [0.0; 3];
        self.with_gradient.eval_into(&[x, y, self.t], &mut o);
        o
    }

    #[inline]
    fn in_domain(&self, p: DVec3) -> bool {
        p.x >= self.x[0] && p.x <= self.x[1] && p.y >= self.y[0] && p.y <= self.y[1]
    }

    fn bounds(&self) -> Aabb {
        self.cells.aabb()
    }
}

/// `F(p) = p_z - f(p_x, p_y)` along a ray, undefined outside the domain: the hit's parameter,
/// and for `robust` the height's gradient there. `height_grad` gives `[f, f_x, f_y]`.
fn graph_cast(
    ray: &Ray,
    range: (f64, f64),
    method: IntersectMethod,
    cells: &HeightBounds,
    in_domain: impl Fn(DVec3) -> bool,
    height: impl Fn(f64, f64) -> f64,
    height_grad: impl Fn(f64, f64) -> [f64; 3],
) -> Option<(f64, Option<DVec2>)> {
    let g = |t: f64| {
        let p = ray.at(t);
        in_domain(p).then(|| p.z - height(p.x, p.y))
    };
    match method {
        // Inside the bounds the ray is over the domain (up to rounding at its faces, where the
        // height is evaluated just outside it).
        IntersectMethod::Robust => cells
            .first_hit(ray, range, height_grad)
            .filter(|h| h.t > range.0 && h.t < range.1)
            .map(|h| (h.t, Some(h.grad))),
        IntersectMethod::Newton => newton_2003(g, range.0, range).map(|t| (t, None)),
        IntersectMethod::March => {
            march_2003(g, range.0, ray.dir.length(), range).map(|t| (t, None))
        }
        IntersectMethod::Exact => None,
    }
}

/// The hit at `t` of a graph: the normal from `grad` where the cast gave it (finite), else from
/// `eval_patch`.
fn graph_hit(
    ray: &Ray,
    t: f64,
    grad: Option<DVec2>,
    eval_patch: impl Fn(DVec2) -> Option<PatchPoint>,
) -> Option<RayHit> {
    let point = ray.at(t);
    let uv = point.truncate();
    let normal = match grad.filter(|g| g.is_finite()) {
        Some(g) => DVec3::new(-g.x, -g.y, 1.0).normalize(),
        None => eval_patch(uv)?.normal,
    };
    Some(RayHit {
        t,
        at: SurfacePoint {
            point,
            normal,
            param: SurfaceParam::Patch { patch: 0, uv },
        },
    })
}

impl LocalSurface for Graph {
    fn kind(&self) -> &'static str {
        "graph"
    }
    fn local_bounds(&self) -> Aabb {
        self.bounds()
    }
    fn supports(&self, method: IntersectMethod) -> bool {
        method != IntersectMethod::Exact
    }
    fn cast_local_ray(
        &self,
        ray: &Ray,
        range: (f64, f64),
        method: IntersectMethod,
    ) -> Option<RayHit> {
        let (t, grad) = graph_cast(
            ray,
            range,
            method,
            &self.cells,
            |p| self.in_domain(p),
            |x, y| self.height(x, y),
            |x, y| self.height_grad(x, y),
        )?;
        graph_hit(ray, t, grad, |uv| self.eval_patch(0, uv))
    }
    fn eval_patch(&self, _patch: u32, uv: DVec2) -> Option<PatchPoint> {
        let mut out = [0.0; 3];
        self.with_gradient
            .eval_into(&[uv.x, uv.y, self.t], &mut out);
        let [z, zx, zy] = out;
        (z.is_finite() && zx.is_finite() && zy.is_finite())
            .then(|| graph_point(uv, z, DVec2::new(zx, zy)))
    }
    /// The height and gradient of a group of points in one pass of the program, `sin` and `cos`
    /// by polynomials ([`ExprSet::eval_lanes_fast`]).
    fn eval_patch_lanes(&self, _patch: u32, uv: &[DVec2; LANES]) -> [Option<PatchJet>; LANES] {
        let values = [uv.map(|p| p.x), uv.map(|p| p.y), [self.t; LANES]];
        let mut out = [[0.0; LANES]; 3];
        self.with_gradient.eval_lanes_fast(&values, &mut out);
        std::array::from_fn(|k| {
            let [z, zx, zy] = [out[0][k], out[1][k], out[2][k]];
            (z.is_finite() && zx.is_finite() && zy.is_finite()).then(|| PatchJet {
                point: DVec3::new(uv[k].x, uv[k].y, z),
                du: DVec3::new(1.0, 0.0, zx),
                dv: DVec3::new(0.0, 1.0, zy),
            })
        })
    }
    fn tessellate(&self, resolution: [u32; 2]) -> Tessellation {
        let mut t = Tessellation::default();
        grid_patch(&mut t, 0, self.x, self.y, resolution, |uv| {
            self.eval_patch(0, uv)
        });
        t
    }
    fn param_of(&self, point: DVec3) -> Option<SurfaceParam> {
        // a graph's parameter is the point's (x, y): straight below or above it
        Some(SurfaceParam::Patch {
            patch: 0,
            uv: point.truncate(),
        })
    }
    fn single_hit_from(&self, lamp: DVec3, window: &[DVec3]) -> Option<SingleHit> {
        let t = Interval::point(self.t);
        prove_graph(lamp, window, self.x, self.y, |x, y| {
            let b = [x, y, t];
            [
                self.f.bounds(&b),
                self.slopes[0].bounds(&b),
                self.slopes[1].bounds(&b),
            ]
        })
    }
}

/// The thesis's quartic graph `z = sum_{i=0..3} (cx[i] x^(4-i) + cy[i] y^(4-i)) + d`; a ray meets
/// it where a quartic in the ray parameter vanishes, solved exactly.
#[derive(Clone, Debug)]
pub struct QuarticGraph {
    /// Coefficients `[c4, c3, c2, c1]` of the polynomial in `x` (highest power first; no constant
    /// term).
    pub cx: [f64; 4],
    /// Coefficients `[c4, c3, c2, c1]` of the polynomial in `y` (highest power first; no constant
    /// term).
    pub cy: [f64; 4],
    /// The constant term `d` (metres).
    pub d: f64,
    x: [f64; 2],
    y: [f64; 2],
    /// Least and greatest height over the domain (from the critical points, widened by
    /// [`QUARTIC_Z_MARGIN_RELATIVE`]), the exact cast's clip.
    z: [f64; 2],
    cells: HeightBounds,
}

/// The exact cast clips rays to the quartic graph's height range widened by this fraction of
/// the range and the domain's size (covers the rounding of the extreme values).
pub const QUARTIC_Z_MARGIN_RELATIVE: f64 = 1e-9;

/// Least and greatest value of [`poly4`] over `[s0, s1]`: at the ends and the derivative's
/// real roots between them.
fn poly4_range(c: &[f64; 4], s: [f64; 2]) -> [f64; 2] {
    let roots = solve_cubic(4.0 * c[0], 3.0 * c[1], 2.0 * c[2], c[3]);
    let mut r = [f64::INFINITY, f64::NEG_INFINITY];
    for v in s
        .into_iter()
        .chain(roots.iter().copied().filter(|v| *v > s[0] && *v < s[1]))
    {
        let h = poly4(c, v).0;
        r = [r[0].min(h), r[1].max(h)];
    }
    r
}

/// Interval bounds of [`poly4`] over `s` (each power bounded on its own: valid, if loose).
fn poly4_bounds(c: &[f64; 4], s: Interval) -> (Interval, Interval) {
    let k = |x: f64| Interval::point(x);
    let mut v = Interval::point(0.0);
    let mut d = Interval::point(0.0);
    for (i, &ci) in c.iter().enumerate() {
        let n = (4 - i) as i32;
        v = v + k(ci) * s.powi(n);
        d = d + k(ci * n as f64) * s.powi(n - 1);
    }
    (v, d)
}

/// `sum_i c[i] s^(4-i)` and its derivative.
#[inline]
fn poly4(c: &[f64; 4], s: f64) -> (f64, f64) {
    let v = (((c[0] * s + c[1]) * s + c[2]) * s + c[3]) * s;
    let d = ((4.0 * c[0] * s + 3.0 * c[1]) * s + 2.0 * c[2]) * s + c[3];
    (v, d)
}

/// Coefficients, lowest order first, of `sum_i c[i] (a + b t)^(4-i)` as a polynomial in `t`:
/// the Taylor coefficients `P^(k)(a) b^k / k!` (each a Horner sum in `a`).
fn compose_linear(c: &[f64; 4], a: f64, b: f64) -> [f64; 5] {
    let [c4, c3, c2, c1] = *c;
    let b2 = b * b;
    [
        (((c4 * a + c3) * a + c2) * a + c1) * a,
        (((4.0 * c4 * a + 3.0 * c3) * a + 2.0 * c2) * a + c1) * b,
        ((6.0 * c4 * a + 3.0 * c3) * a + c2) * b2,
        (4.0 * c4 * a + c3) * (b2 * b),
        c4 * (b2 * b2),
    ]
}

impl QuarticGraph {
    /// The quartic graph over the domain `x` x `y` (local metres); its height bounds, for the
    /// robust cast, are sampled `HEIGHT_SAMPLES_PER_CELL` times finer than `resolution`.
    pub fn new(
        cx: [f64; 4],
        cy: [f64; 4],
        d: f64,
        x: [f64; 2],
        y: [f64; 2],
        resolution: [u32; 2],
    ) -> QuarticGraph {
        Self::try_new(cx, cy, d, x, y, resolution)
            .unwrap_or_else(|e| panic!("a quartic of {resolution:?} cells: {e}"))
    }

    /// [`QuarticGraph::new`], or the failure to allocate its height bounds.
    pub fn try_new(
        cx: [f64; 4],
        cy: [f64; 4],
        d: f64,
        x: [f64; 2],
        y: [f64; 2],
        resolution: [u32; 2],
    ) -> Result<QuarticGraph, TryReserveError> {
        let cells =
            HeightBounds::try_build(x, y, resolution, HEIGHT_SAMPLES_PER_CELL, |px, py| {
                let ((hx, dx), (hy, dy)) = (poly4(&cx, px), poly4(&cy, py));
                [hx + hy + d, dx, dy]
            })?;
        let (hx, hy) = (poly4_range(&cx, x), poly4_range(&cy, y));
        let z = [hx[0] + hy[0] + d, hx[1] + hy[1] + d];
        let size = (z[1] - z[0]) + (x[1] - x[0]) + (y[1] - y[0]) + z[0].abs().max(z[1].abs());
        let margin = QUARTIC_Z_MARGIN_RELATIVE * size;
        Ok(QuarticGraph {
            cx,
            cy,
            d,
            x,
            y,
            z: [z[0] - margin, z[1] + margin],
            cells,
        })
    }

    #[inline]
    fn height(&self, x: f64, y: f64) -> f64 {
        poly4(&self.cx, x).0 + poly4(&self.cy, y).0 + self.d
    }

    /// `[f, f_x, f_y]` at `(x, y)`.
    #[inline]
    fn height_grad(&self, x: f64, y: f64) -> [f64; 3] {
        let ((hx, dx), (hy, dy)) = (poly4(&self.cx, x), poly4(&self.cy, y));
        [hx + hy + self.d, dx, dy]
    }

    fn in_domain(&self, p: DVec3) -> bool {
        p.x >= self.x[0] && p.x <= self.x[1] && p.y >= self.y[0] && p.y <= self.y[1]
    }

    fn bounds(&self) -> Aabb {
        self.cells.aabb()
    }

    /// Coefficients (highest first) of `z(t) - f(x(t), y(t))` along the ray.
    fn ray_quartic(&self, ray: &Ray) -> [f64; 5] {
        let px = compose_linear(&self.cx, ray.origin.x, ray.dir.x);
        let py = compose_linear(&self.cy, ray.origin.y, ray.dir.y);
        let mut low = [0.0; 5];
        for j in 0..5 {
            low[j] = -(px[j] + py[j]);
        }
        low[0] += ray.origin.z - self.d;
        low[1] += ray.dir.z;
        [low[4], low[3], low[2], low[1], low[0]]
    }
}

impl LocalSurface for QuarticGraph {
    fn kind(&self) -> &'static str {
        "quartic"
    }
    fn local_bounds(&self) -> Aabb {
        self.bounds()
    }
    fn supports(&self, _method: IntersectMethod) -> bool {
        true
    }
    fn cast_local_ray(
        &self,
        ray: &Ray,
        range: (f64, f64),
        method: IntersectMethod,
    ) -> Option<RayHit> {
        let (t, grad) = if method == IntersectMethod::Exact {
            // The domain's box between the height range is convex: clip the ray to it, then
            // the first root is the first hit (isolated by the second derivative's roots where
            // the clipped interval is finite, by the careful solver behind it otherwise).
            let prism = Aabb::new(
                DVec3::new(self.x[0], self.y[0], self.z[0]),
                DVec3::new(self.x[1], self.y[1], self.z[1]),
            );
            let (t0, t1) = prism.ray_interval(ray, range)?;
            let t = first_root_bracketed(self.ray_quartic(ray), t0, t1)
                .filter(|t| *t > range.0 && *t < range.1)?;
            (t, None)
        } else {
            graph_cast(
                ray,
                range,
                method,
                &self.cells,
                |p| self.in_domain(p),
                |x, y| self.height(x, y),
                |x, y| self.height_grad(x, y),
            )?
        };
        graph_hit(ray, t, grad, |uv| self.eval_patch(0, uv))
    }
    fn eval_patch(&self, _patch: u32, uv: DVec2) -> Option<PatchPoint> {
        let (hx, dx) = poly4(&self.cx, uv.x);
        let (hy, dy) = poly4(&self.cy, uv.y);
        Some(graph_point(uv, hx + hy + self.d, DVec2::new(dx, dy)))
    }
    fn tessellate(&self, resolution: [u32; 2]) -> Tessellation {
        let mut t = Tessellation::default();
        grid_patch(&mut t, 0, self.x, self.y, resolution, |uv| {
            self.eval_patch(0, uv)
        });
        t
    }
    fn param_of(&self, point: DVec3) -> Option<SurfaceParam> {
        // a graph's parameter is the point's (x, y): straight below or above it
        Some(SurfaceParam::Patch {
            patch: 0,
            uv: point.truncate(),
        })
    }
    fn single_hit_from(&self, lamp: DVec3, window: &[DVec3]) -> Option<SingleHit> {
        prove_graph(lamp, window, self.x, self.y, |x, y| {
            let (hx, dx) = poly4_bounds(&self.cx, x);
            let (hy, dy) = poly4_bounds(&self.cy, y);
            [hx + hy + Interval::point(self.d), dx, dy]
        })
    }
}

/// The graph's patch point at `uv = (x, y)` with height `z` and gradient `(f_x, f_y)`.
fn graph_point(uv: DVec2, z: f64, gradient: DVec2) -> PatchPoint {
    PatchPoint {
        point: DVec3::new(uv.x, uv.y, z),
        du: DVec3::new(1.0, 0.0, gradient.x),
        dv: DVec3::new(0.0, 1.0, gradient.y),
        normal: DVec3::new(-gradient.x, -gradient.y, 1.0).normalize(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::poly::first_root_in;

    #[test]
    fn quartic_exact_matches_robust_and_lies_on_the_graph() {
        let q = QuarticGraph::new(
            [0.01, -0.02, -0.1, 0.05],
            [0.005, 0.0, -0.2, 0.1],
            0.5,
            [-5.0, 5.0],
            [-5.0, 5.0],
            [32, 32],
        );
        let light = DVec3::new(1.0, -9.0, 9.0);
        let mut hits = 0;
        for i in 0..40 {
            for j in 0..40 {
                let target = DVec3::new(
                    -6.0 + 12.0 * i as f64 / 39.0,
                    -6.0 + 12.0 * j as f64 / 39.0,
                    0.0,
                );
                let ray = Ray::through(light, target);
                let e = q.cast_local_ray(&ray, (0.0, 10.0), IntersectMethod::Exact);
                let r = q.cast_local_ray(&ray, (0.0, 10.0), IntersectMethod::Robust);
                match (e, r) {
                    (Some(e), Some(r)) => {
                        hits += 1;
                        assert!(
                            (e.t - r.t).abs() <= 1e-10 * e.t,
                            "exact {} robust {}",
                            e.t,
                            r.t
                        );
                        let p = e.at.point;
                        assert!(
                            (p.z - q.height(p.x, p.y)).abs() <= 1e-10 * 10.0,
                            "off the graph by {}",
                            p.z - q.height(p.x, p.y)
                        );
                    }
                    (None, None) => {}
                    (e, r) => panic!("exact {:?} vs robust {:?}", e.map(|h| h.t), r.map(|h| h.t)),
                }
            }
        }
        assert!(hits > 800, "{hits}");
    }

    /// splitmix64, fixed seed per test.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, a: f64, b: f64) -> f64 {
            a + (b - a) * self.next()
        }
    }

    /// Brute force: `g` sampled `n` times over `[t0, t1]` (skipping undefined samples), the
    /// first sign change bisected to adjacent doubles; also the next sign change after it.
    fn reference(g: &dyn Fn(f64) -> Option<f64>, t0: f64, t1: f64, n: usize) -> Option<(f64, f64)> {
        let bisect = |mut a: f64, mut b: f64| {
            let ga = g(a).unwrap_or(0.0);
            loop {
                let m = 0.5 * (a + b);
                if m <= a || m >= b {
                    return m;
                }
                match g(m) {
                    Some(v) if (v < 0.0) == (ga < 0.0) => a = m,
                    _ => b = m,
                }
            }
        };
        let mut prev: Option<(f64, f64)> = None;
        let mut first = None;
        for i in 0..=n {
            let t = t0 + (t1 - t0) * i as f64 / n as f64;
            let Some(v) = g(t) else {
                prev = None;
                continue;
            };
            if let Some((tp, vp)) = prev {
                if (v < 0.0) != (vp < 0.0) {
                    let r = bisect(tp, t);
                    match first {
                        None => first = Some(r),
                        Some(f) => return Some((f, r)),
                    }
                }
            }
            prev = Some((t, v));
        }
        first.map(|f| (f, f64::INFINITY))
    }

    struct Tally {
        hits: usize,
        grazing_misses: usize,
        extra_true_hits: usize,
        worst: f64,
        worst_normal: f64,
    }

    /// Random rays (fixed seed) at `graph`: same first hit as the brute-force reference to
    /// `1e-10` of the box's diagonal, no miss except where the reference's chord (first to second
    /// root) is shorter than `graze` (in length units), no hit off the graph.
    fn check_graph(graph: &Graph, seed: u64, rays: usize, graze: f64) -> Tally {
        let b = graph.local_bounds();
        let size = b.diagonal();
        let mut rng = Rng(seed);
        let mut tally = Tally {
            hits: 0,
            grazing_misses: 0,
            extra_true_hits: 0,
            worst: 0.0,
            worst_normal: 0.0,
        };
        for k in 0..rays {
            // origins above, below, beside and inside the box; directions of every slope,
            // a share nearly horizontal (grazing)
            let lo = b.min - (b.max - b.min) * 0.3;
            let hi = b.max + (b.max - b.min) * 0.3;
            let origin = DVec3::new(
                rng.range(lo.x, hi.x),
                rng.range(lo.y, hi.y),
                rng.range(lo.z, hi.z),
            );
            let target = DVec3::new(
                rng.range(b.min.x, b.max.x),
                rng.range(b.min.y, b.max.y),
                rng.range(b.min.z, b.max.z),
            );
            let mut dir = target - origin;
            if k % 4 == 0 {
                dir.z *= 0.05;
            }
            let ray = Ray { origin, dir };
            let got = graph.cast_local_ray(&ray, (0.0, f64::INFINITY), IntersectMethod::Robust);
            let g = |t: f64| {
                let p = ray.at(t);
                let v = p.z - graph.height(p.x, p.y);
                (graph.in_domain(p) && v.is_finite()).then_some(v)
            };
            let want = b
                .expanded(1e-9 * size)
                .ray_interval(&ray, (0.0, f64::INFINITY))
                .and_then(|(t0, t1)| reference(&g, t0, t1, 40_000));
            let len = ray.dir.length();
            match (got, want) {
                (Some(h), Some((r, second))) => {
                    tally.hits += 1;
                    let err = (h.t - r).abs() * len / size;
                    if err > 1e-10 {
                        // a crossing pair the reference sampling missed before its first root
                        let p = h.at.point;
                        let off = (p.z - graph.height(p.x, p.y)).abs() / size;
                        assert!(
                            h.t < r && off <= 1e-10,
                            "ray {k}: robust {} reference {} (error {err:e}, off {off:e})",
                            h.t,
                            r
                        );
                        tally.extra_true_hits += 1;
                        let _ = second;
                        continue;
                    }
                    tally.worst = tally.worst.max(err);
                    let n = graph.eval_patch(0, h.at.point.truncate()).unwrap().normal;
                    tally.worst_normal = tally.worst_normal.max((n - h.at.normal).length());
                }
                (None, Some((r, second))) => {
                    let chord = (second - r) * len;
                    assert!(
                        chord < graze,
                        "ray {k}: missed the reference hit at {r} (chord {chord}, origin {origin:?} dir {dir:?})"
                    );
                    tally.grazing_misses += 1;
                }
                (Some(h), None) => {
                    let p = h.at.point;
                    let off = (p.z - graph.height(p.x, p.y)).abs() / size;
                    assert!(
                        off <= 1e-10,
                        "ray {k}: hit {} off the graph by {off:e}",
                        h.t
                    );
                    tally.extra_true_hits += 1;
                }
                (None, None) => {}
            }
        }
        tally
    }

    fn graph(src: &str, x: [f64; 2], y: [f64; 2], res: [u32; 2]) -> Graph {
        let f = Expr::parse(src, &["x", "y", "t"]).unwrap();
        Graph::new(&f, 0.0, x, y, res)
    }

    #[test]
    fn robust_graph_matches_brute_force_on_random_rays() {
        let cases = [
            (
                "0.6*sin(0.8*x) + 0.4*cos(0.9*y) + 0.25*sin(1.7*x + 1.3*y)",
                [-12.0, 12.0],
                [64, 64],
                11,
            ),
            // steep and wiggly against its grid: 2 to 3 cells per wave
            ("sin(3*x)*cos(2*y) + 0.3*x", [-4.0, 4.0], [12, 12], 12),
            // a ridge steeper than 45 degrees
            ("2*exp(-4*(x - 0.3*y)^2)", [-2.0, 3.0], [16, 16], 13),
            ("0.1*x*y", [-1.0, 1.0], [4, 4], 14),
        ];
        for (src, range, res, seed) in cases {
            let g = graph(src, range, range, res);
            let step = 0.5 * (range[1] - range[0]) / (res[0] * HEIGHT_SAMPLES_PER_CELL) as f64;
            let t = check_graph(&g, seed, 4000, step);
            println!(
                "{src}: {} hits, worst {:.1e}, normal {:.1e}, grazing misses {}, extra hits {}",
                t.hits, t.worst, t.worst_normal, t.grazing_misses, t.extra_true_hits
            );
            assert!(t.hits > 1000, "{src}: only {} hits", t.hits);
            assert!(t.worst <= 1e-10, "{src}: hit error {:e}", t.worst);
            assert!(
                t.worst_normal <= 1e-6,
                "{src}: normal error {:e}",
                t.worst_normal
            );
            assert!(
                t.grazing_misses + t.extra_true_hits <= t.hits / 100,
                "{src}: {} grazing misses, {} extra hits of {}",
                t.grazing_misses,
                t.extra_true_hits,
                t.hits
            );
        }
    }

    #[test]
    fn robust_graph_handles_undefined_heights() {
        // A dome over the disk of radius 2, NaN outside it (the rectangle's corners). At its rim
        // the slope is unbounded, which no sampled bound sees: rays hitting within radius 1.6
        // must match the reference, any other hit must lie on the dome.
        let g = graph("sqrt(4 - x^2 - y^2)", [-3.0, 3.0], [-3.0, 3.0], [16, 16]);
        let size = g.local_bounds().diagonal();
        let mut rng = Rng(21);
        let mut hits = 0;
        for k in 0..4000 {
            let origin = DVec3::new(
                rng.range(-4.0, 4.0),
                rng.range(-4.0, 4.0),
                rng.range(2.5, 6.0),
            );
            let target = DVec3::new(
                rng.range(-3.0, 3.0),
                rng.range(-3.0, 3.0),
                rng.range(-0.5, 2.0),
            );
            let ray = Ray::through(origin, target);
            let got = g.cast_local_ray(&ray, (0.0, f64::INFINITY), IntersectMethod::Robust);
            let f = |t: f64| {
                let p = ray.at(t);
                let v = p.z - g.height(p.x, p.y);
                (g.in_domain(p) && v.is_finite()).then_some(v)
            };
            let want = reference(&f, 0.0, 2.0, 40_000).map(|w| w.0);
            if let Some(h) = got {
                let p = h.at.point;
                let off = (p.z - g.height(p.x, p.y)).abs() / size;
                assert!(
                    off <= 1e-10 && h.at.normal.is_finite(),
                    "ray {k}: off the dome by {off:e}"
                );
            }
            if let Some(r) = want {
                let p = ray.at(r);
                if p.truncate().length() < 1.6 {
                    let h = got.unwrap_or_else(|| panic!("ray {k}: missed the dome at {p:?}"));
                    let err = (h.t - r).abs() * ray.dir.length() / size;
                    assert!(err <= 1e-10, "ray {k}: error {err:e}");
                    hits += 1;
                }
            }
        }
        assert!(hits > 500, "only {hits} hits");
    }

    #[test]
    fn quartic_robust_matches_exact_on_random_rays() {
        let q = QuarticGraph::new(
            [0.0015, 0.0, -0.04, 0.05],
            [0.002, 0.004, -0.06, 0.0],
            0.4,
            [-12.0, 12.0],
            [-12.0, 12.0],
            [64, 64],
        );
        let b = q.local_bounds();
        let size = b.diagonal();
        let mut rng = Rng(31);
        let (mut hits, mut grazing) = (0, 0);
        for _ in 0..20_000 {
            let origin = DVec3::new(
                rng.range(-15.0, 15.0),
                rng.range(-15.0, 15.0),
                rng.range(-2.0, 30.0),
            );
            let target = DVec3::new(
                rng.range(-12.0, 12.0),
                rng.range(-12.0, 12.0),
                rng.range(-1.0, 3.0),
            );
            let ray = Ray::through(origin, target);
            let e = q.cast_local_ray(&ray, (0.0, 10.0), IntersectMethod::Exact);
            let r = q.cast_local_ray(&ray, (0.0, 10.0), IntersectMethod::Robust);
            match (e, r) {
                (Some(e), Some(r)) => {
                    hits += 1;
                    let err = (e.t - r.t).abs() * ray.dir.length() / size;
                    assert!(err <= 1e-10, "exact {} robust {} error {err:e}", e.t, r.t);
                    let n = (e.at.normal - r.at.normal).length();
                    assert!(n <= 1e-6, "normal differs by {n:e}");
                }
                (None, None) => {}
                (Some(e), None) => {
                    // only a grazing pair of roots within a fine cell's step may be missed
                    let p = e.at.point;
                    let t2 = first_root_in(q.ray_quartic(&ray), e.t + 1e-12, 10.0);
                    let chord = t2.map_or(f64::INFINITY, |t2| (t2 - e.t) * ray.dir.length());
                    assert!(
                        chord < 24.0 / 256.0 / 2.0,
                        "missed exact hit {p:?}, chord {chord}"
                    );
                    grazing += 1;
                }
                (None, Some(r)) => panic!("robust hit {} where exact has none", r.t),
            }
        }
        assert!(hits > 5000, "{hits}");
        assert!(grazing <= hits / 1000, "{grazing} grazing misses");
    }
}
