//! The visible pieces of one working mirror triangle: its picture triangle clipped, exactly,
//! against where the reflection is real and against the picture rectangle.
//!
//! The corners `R_i` of a working triangle have exact picture UVs `uv_i` (the reflection map of
//! [`super::reflect`]). The polygon starts as the triangle and is clipped (Sutherland-Hodgman,
//! which keeps the corners in order, so no sorting by angle is needed) five times: by the
//! validity value `g >= 0` (R faces the eye, the picture faces R, the reflected ray runs towards
//! the picture's front), then by `u >= 0`, `u <= 1`, `v >= 0`, `v <= 1`. A triangle gives a
//! convex polygon of 3 to 7 corners, split into a fan of triangles.
//!
//! New corners are exact points of the map, not of its linear interpolation:
//! - a crossing on a working edge is the root of the constraint along that edge's curve on the
//!   true mirror (`P(l) = S(p_a + l (p_b - p_a))` in the chart), computed in the edge's own fixed
//!   direction, so the two triangles sharing the edge make the same point;
//! - where the polygon's edge runs along one picture edge and crosses another, the new corner is
//!   the picture's corner itself: its place on the mirror starts at the same barycentric
//!   coordinates on the mirror triangle (the affine crossing) and is moved onto the true surface
//!   by Newton on the chart parameter until the reflected ray meets the picture corner;
//! - a planar mirror (one mirrored eye `E'` for all its points: the map is the central
//!   projection from `E'`) uses the closed forms instead: crossings by [`ClipLine::crossing`]
//!   from `E'`, picture corners by intersecting the line `E' S` with the mirror's plane.
//!
//! Roots along a curve: regula falsi with the Anderson-Bjorck modification, falling back to
//! bisection where the map is invalid, to [`ROOT_VALUE_TOLERANCE`].

use glam::{DVec2, DVec3};

use super::mirror::{Chart, sign};
use super::{Ctx, Eval};
use crate::bake::clip::{ClipLine, RECTANGLE};
use crate::bake::error::UvVertex;

/// Clip crossings are solved until the constraint's value (a UV distance, or the cosine of the
/// validity test) is below this (a hundredth of [`UV_SNAP`], so a snapped UV stays exact to far
/// better than 1e-9 of the picture).
pub const ROOT_VALUE_TOLERANCE: f64 = 1e-12;
/// Root searches stop after this many steps (bisection halves 2^-100).
pub const ROOT_MAX_STEPS: usize = 100;
/// Newton steps at most when placing a picture corner on the mirror.
pub const CORNER_NEWTON_STEPS: usize = 16;
pub use crate::bake::clip::UV_SNAP;
/// A picture corner is accepted on the mirror when its reflected UV is within this of the corner.
pub const CORNER_UV_TOLERANCE: f64 = 1e-12;
/// Central differences for the map's Jacobian step this fraction of the triangle's parameter
/// size.
pub const JACOBIAN_STEP_RELATIVE: f64 = 1e-6;

/// One of the five clip constraints.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Constraint {
    Valid,
    Line(usize),
}

const VALID_BIT: u8 = 1 << 4;

impl Constraint {
    fn bit(self) -> u8 {
        match self {
            Constraint::Valid => VALID_BIT,
            Constraint::Line(i) => 1 << i,
        }
    }
    /// Signed value, `>= 0` inside; `None` where the map is invalid (outside for lines).
    fn value(self, e: &Eval) -> Option<f64> {
        match self {
            Constraint::Valid => Some(e.value),
            Constraint::Line(i) => {
                let uv = e.uv?;
                let l: &ClipLine = &RECTANGLE[i];
                Some(if l.keep_above {
                    uv[l.axis] - l.value
                } else {
                    l.value - uv[l.axis]
                })
            }
        }
    }
    fn inside(self, e: &Eval) -> bool {
        e.value > 0.0 && e.uv.is_some() && self.value(e).is_some_and(|v| v >= 0.0)
    }
}

/// A polygon corner: the evaluated point, where it lies (a triangle corner, a working edge at a
/// parameter, or inside), and which clip borders it is on.
#[derive(Clone, Copy, Debug)]
struct PolyVertex {
    e: Eval,
    corner: Option<usize>,
    /// Working edge `k` (corners `k`, `k + 1`) and the parameter along it in its fixed direction.
    edge: Option<(usize, f64)>,
    lines: u8,
}

/// A working triangle's corners in its chart.
pub struct Triangle<'t> {
    /// The chart the triangle and its corners' parameters live in.
    pub chart: Chart,
    /// Global vertex indices (fix each edge's direction).
    pub index: [u32; 3],
    /// The corners evaluated in that chart.
    pub corners: &'t [Eval; 3],
}

/// What clipping one working triangle gave.
#[derive(Clone, Debug, Default)]
pub struct Clipped {
    /// Fan triangles with exact UVs, in the polygon's order.
    pub pieces: Vec<[(DVec2, UvVertex); 3]>,
    /// A clip border crosses the triangle.
    pub border: bool,
    /// The validity border crosses the triangle.
    pub valid_border: bool,
    /// Picture corners whose Newton placement did not converge (kept at the best point found).
    pub fallbacks: u64,
}

impl Triangle<'_> {
    /// Edge `k`'s corners in its fixed direction (smaller global index first).
    fn edge_ends(&self, k: usize) -> (usize, usize) {
        let (a, b) = (k, (k + 1) % 3);
        if self.index[a] <= self.index[b] {
            (a, b)
        } else {
            (b, a)
        }
    }
    /// The parameter of `v` along working edge `k`, if `v` lies on it.
    fn on_edge(&self, v: &PolyVertex, k: usize) -> Option<f64> {
        let (s, e) = self.edge_ends(k);
        match (v.corner, v.edge) {
            (Some(c), _) if c == s => Some(0.0),
            (Some(c), _) if c == e => Some(1.0),
            (_, Some((j, l))) if j == k => Some(l),
            _ => None,
        }
    }
    /// The parameter size of the triangle (for difference steps).
    fn param_size(&self) -> f64 {
        let p = self.corners.map(|c| c.param);
        (p[1] - p[0])
            .length()
            .max((p[2] - p[1]).length())
            .max((p[0] - p[2]).length())
    }
}

impl Ctx<'_, '_> {
    /// Clips a working triangle (see the module docs). Corners must be evaluated in its chart.
    pub fn clip(&self, tri: &Triangle) -> Clipped {
        let mut out = Clipped::default();
        let mut poly: Vec<PolyVertex> = (0..3)
            .map(|c| PolyVertex {
                e: tri.corners[c],
                corner: Some(c),
                edge: None,
                lines: 0,
            })
            .collect();
        let constraints = [
            Constraint::Valid,
            Constraint::Line(0),
            Constraint::Line(1),
            Constraint::Line(2),
            Constraint::Line(3),
        ];
        for c in constraints {
            if poly.len() < 3 {
                return out;
            }
            let ins: Vec<bool> = poly.iter().map(|v| c.inside(&v.e)).collect();
            if ins.iter().all(|i| *i) {
                continue;
            }
            if !ins.iter().any(|i| *i) {
                return Clipped::default();
            }
            out.border = true;
            out.valid_border |= c == Constraint::Valid;
            let n = poly.len();
            let mut next = Vec::with_capacity(n + 2);
            for i in 0..n {
                let j = (i + 1) % n;
                if ins[i] {
                    next.push(poly[i]);
                }
                if ins[i] != ins[j] {
                    let (a, b) = (&poly[i], &poly[j]);
                    let (inside, outside) = if ins[i] { (a, b) } else { (b, a) };
                    next.push(self.crossing(tri, c, inside, outside, &mut out.fallbacks));
                }
            }
            poly = next;
        }
        if poly.len() < 3 {
            return out;
        }
        let vertex = |v: &PolyVertex| {
            let uv = snap(v.e.uv.unwrap_or(DVec2::ZERO));
            (
                v.e.param,
                UvVertex {
                    at: self.mirror.surface_point(tri.chart, v.e.param, &v.e.at),
                    uv,
                },
            )
        };
        for i in 1..poly.len() - 1 {
            out.pieces
                .push([vertex(&poly[0]), vertex(&poly[i]), vertex(&poly[i + 1])]);
        }
        out
    }

    /// The new corner where polygon edge `inside -> outside` leaves constraint `c`.
    fn crossing(
        &self,
        tri: &Triangle,
        c: Constraint,
        inside: &PolyVertex,
        outside: &PolyVertex,
        fallbacks: &mut u64,
    ) -> PolyVertex {
        let common = inside.lines & outside.lines;
        // 1. Both on one working edge: the root along that edge's curve.
        for k in 0..3 {
            let (Some(li), Some(lo)) = (tri.on_edge(inside, k), tri.on_edge(outside, k)) else {
                continue;
            };
            let (s, e) = tri.edge_ends(k);
            let (pa, pb) = (tri.corners[s].param, tri.corners[e].param);
            let (l, ev) = self.root(tri.chart, pa, pb, c, (li, inside.e), (lo, outside.e));
            let ev = snap_to(c, ev);
            return PolyVertex {
                e: ev,
                corner: None,
                edge: Some((k, l)),
                lines: common | c.bit(),
            };
        }
        // 2. Along one picture edge, across another: the picture's corner.
        if let Constraint::Line(i) = c {
            let line = RECTANGLE[i];
            if let Some(j) =
                (0..4).find(|&j| common & (1 << j) != 0 && RECTANGLE[j].axis != line.axis)
            {
                let other = RECTANGLE[j];
                let mut target = DVec2::ZERO;
                target[line.axis] = line.value;
                target[other.axis] = other.value;
                let (ua, ub) = (
                    inside.e.uv.unwrap_or(DVec2::ZERO),
                    outside.e.uv.unwrap_or(DVec2::ZERO),
                );
                let den = ub[line.axis] - ua[line.axis];
                let l = ((line.value - ua[line.axis]) / den).clamp(0.0, 1.0);
                let l = if l.is_finite() { l } else { 0.5 };
                let guess = inside.e.param + (outside.e.param - inside.e.param) * l;
                let ev = match self.picture_corner(tri, guess, target) {
                    Some(ev) => ev,
                    None => {
                        *fallbacks += 1;
                        self.eval(tri.chart, guess).unwrap_or(inside.e)
                    }
                };
                return PolyVertex {
                    e: Eval {
                        uv: Some(target),
                        ..ev
                    },
                    corner: None,
                    edge: None,
                    lines: common | c.bit(),
                };
            }
        }
        // 3. Otherwise (validity borders): the root along the straight parameter segment.
        let (_, ev) = self.root(
            tri.chart,
            inside.e.param,
            outside.e.param,
            c,
            (0.0, inside.e),
            (1.0, outside.e),
        );
        PolyVertex {
            e: snap_to(c, ev),
            corner: None,
            edge: None,
            lines: common | c.bit(),
        }
    }

    /// The boundary of `c` on `P(l) = S(pa + l (pb - pa))` between an inside point at `l_in` and
    /// an outside point at `l_out`: the inside end of the final bracket.
    fn root(
        &self,
        chart: Chart,
        pa: DVec2,
        pb: DVec2,
        c: Constraint,
        (l_in, e_in): (f64, Eval),
        (l_out, e_out): (f64, Eval),
    ) -> (f64, Eval) {
        // Planar mirror: a picture edge is crossed where the central projection from E' says.
        if let (Some(eye), Constraint::Line(i)) = (self.mirrored_eye, c) {
            let (lo, hi) = (l_in.min(l_out), l_in.max(l_out));
            if let Some(ends) = self.eval(chart, pa).zip(self.eval(chart, pb)) {
                let l = RECTANGLE[i].crossing(
                    &self.input.picture,
                    eye,
                    ends.0.at.point,
                    ends.1.at.point,
                );
                if let Some(l) = l.filter(|l| *l >= lo && *l <= hi) {
                    if let Some(ev) = self.eval(chart, pa + (pb - pa) * l) {
                        if ev.value > 0.0 && ev.uv.is_some() {
                            return (l, ev);
                        }
                    }
                }
            }
        }
        let (mut a, mut ea) = (l_in, e_in);
        let mut fa = c.value(&ea).unwrap_or(0.0);
        let (mut b, mut fb) = (l_out, c.value(&e_out));
        let mut side = 0i8;
        for _ in 0..ROOT_MAX_STEPS {
            let true_a = c.value(&ea).unwrap_or(0.0);
            if true_a <= ROOT_VALUE_TOLERANCE || (b - a).abs() <= 4.0 * f64::EPSILON {
                break;
            }
            let mid = 0.5 * (a + b);
            let m = match fb {
                Some(fb) if fa - fb > 0.0 => {
                    let m = a + (b - a) * (fa / (fa - fb));
                    let (lo, hi) = (a.min(b), a.max(b));
                    if m > lo && m < hi { m } else { mid }
                }
                _ => mid,
            };
            let Some(em) = self.eval(chart, pa + (pb - pa) * m) else {
                b = m;
                fb = None;
                continue;
            };
            if c.inside(&em) {
                let fm = c.value(&em).unwrap_or(0.0);
                if side == 1 {
                    // Anderson-Bjorck: scale the kept end's value by 1 - f(m) / f(a)
                    let k = 1.0 - fm / fa;
                    fb = fb.map(|v| v * if k > 0.0 { k } else { 0.5 });
                }
                a = m;
                ea = em;
                fa = fm;
                side = 1;
            } else {
                let fm = c.value(&em).filter(|_| em.value > 0.0);
                if side == -1 {
                    let k = match (fm, fb) {
                        (Some(fm), Some(fb)) => 1.0 - fm / fb,
                        _ => 0.5,
                    };
                    fa *= if k > 0.0 { k } else { 0.5 };
                }
                b = m;
                fb = fm;
                side = -1;
            }
        }
        (a, ea)
    }

    /// The mirror point in `tri`'s chart whose reflected ray meets the picture at `target`.
    fn picture_corner(&self, tri: &Triangle, guess: DVec2, target: DVec2) -> Option<Eval> {
        if let (Some(eye), Some((q, n))) = (self.mirrored_eye, self.mirror.planar) {
            let s = self.input.picture.point_at(target);
            let t = (q - eye).dot(n) / (s - eye).dot(n);
            let x = eye + (s - eye) * t;
            if let Some(param) = self.surface_param(tri.chart, x) {
                if let Some(ev) = self.eval(tri.chart, param) {
                    if ev.uv.is_some_and(|uv| (uv - target).length() <= 1e-9) {
                        return Some(ev);
                    }
                }
            }
        }
        let h = JACOBIAN_STEP_RELATIVE * tri.param_size().max(f64::MIN_POSITIVE);
        let mut p = guess;
        for _ in 0..CORNER_NEWTON_STEPS {
            let ev = self.eval(tri.chart, p)?;
            let r = ev.uv? - target;
            if r.length() <= CORNER_UV_TOLERANCE {
                return Some(ev);
            }
            let (ju, jv) = self.jacobian(tri.chart, p, h)?;
            let det = ju.perp_dot(jv);
            if !(det.abs() > 0.0) {
                return None;
            }
            // solve [ju jv] step = r
            let step = DVec2::new(r.perp_dot(jv), ju.perp_dot(r)) / det;
            if !step.is_finite() {
                return None;
            }
            p -= step;
        }
        let ev = self.eval(tri.chart, p)?;
        (ev.uv? - target)
            .length()
            .le(&(CORNER_UV_TOLERANCE * 1e3))
            .then_some(ev)
    }

    /// The chart parameter of a point on the mirror (planar mirrors).
    fn surface_param(&self, chart: Chart, x: DVec3) -> Option<DVec2> {
        match chart {
            Chart::Patch(_) => {
                let s = self.mirror.surface;
                match s.local.param_of(s.transform.inverse_point(x))? {
                    crate::surface::SurfaceParam::Patch { uv, .. } => Some(uv),
                    crate::surface::SurfaceParam::Flat => None,
                }
            }
            Chart::Face(_) => Some(self.mirror.param_in(
                chart,
                &crate::surface::SurfacePoint {
                    point: x,
                    normal: DVec3::Z,
                    param: crate::surface::SurfaceParam::Flat,
                },
            )),
        }
    }

    /// Columns `dF/dp1`, `dF/dp2` of the reflection map's UV by central differences.
    pub fn jacobian(&self, chart: Chart, p: DVec2, h: f64) -> Option<(DVec2, DVec2)> {
        let f = |q: DVec2| self.eval(chart, q).and_then(|e| e.uv);
        let du = (f(p + DVec2::X * h)? - f(p - DVec2::X * h)?) / (2.0 * h);
        let dv = (f(p + DVec2::Y * h)? - f(p - DVec2::Y * h)?) / (2.0 * h);
        (du.is_finite() && dv.is_finite()).then_some((du, dv))
    }

    /// The map's orientation at `p`: `sign(det J) * chart orientation` (+1, -1, 0 unknown).
    pub fn orientation(&self, chart: Chart, p: DVec2, h: f64) -> f64 {
        match self.jacobian(chart, p, h) {
            Some((du, dv)) => sign(du.perp_dot(dv)) * self.mirror.chart_orientation(chart, p),
            None => 0.0,
        }
    }
}

/// Puts a crossing's UV exactly on the picture edge it was solved for.
fn snap_to(c: Constraint, mut e: Eval) -> Eval {
    if let (Constraint::Line(i), Some(uv)) = (c, e.uv.as_mut()) {
        let l = RECTANGLE[i];
        if (uv[l.axis] - l.value).abs() <= UV_SNAP {
            uv[l.axis] = l.value;
        }
    }
    e
}

pub use crate::bake::clip::snap_to_rectangle as snap;

/// Whether the picture triangle of three evaluated corners folds against the map's orientation
/// at its corners (a caustic crosses it).
pub fn folded(corners: &[Eval; 3], orient: [f64; 3]) -> bool {
    let (Some(a), Some(b), Some(c)) = (corners[0].uv, corners[1].uv, corners[2].uv) else {
        return false;
    };
    let area = (b - a).perp_dot(c - a);
    let [p, q, r] = corners.map(|e| e.at.point);
    let n = corners[0].at.normal + corners[1].at.normal + corners[2].at.normal;
    let s = sign(area) * sign((q - p).cross(r - p).dot(n));
    s != 0.0 && orient.iter().any(|&o| o != 0.0 && o != s)
}
