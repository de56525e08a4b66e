//! The closed-form kinds: sphere, torus, plane rectangle and box.
//!
//! Each has an implicit equation (for the `robust`, `newton` and `march` baselines) and an exact
//! ray cast (quadratic, quartic, linear, slabs). Parameters:
//! - sphere `S(u, v) = c + r (cos v cos u, cos v sin u, sin v)`, `u` in `[0, 2 pi]` (longitude),
//!   `v` in `[-pi/2, pi/2]` (latitude); `F = |p - c|^2 - r^2`.
//! - torus with axis `a` and frame `(e1, e2, a)`: `S(u, v) = c + (R + r cos v)(cos u e1 + sin u e2)
//!   + r sin v a`; `F = (|q|^2 + R^2 - r^2)^2 - 4 R^2 |q - (q.a) a|^2`, `q = p - c`.
//! - plane rectangle: `S(u, v) = c + u e_w + v e_h`, `|u| <= w/2`, `|v| <= h/2`, where `e_h` is
//!   world Z made orthogonal to the normal (world Y when the normal is vertical) and
//!   `e_w = e_h x n`; `F = n . (p - c)` inside the rectangle.
//! - box with half sizes `h`: six face patches (0..6 = +x, -x, +y, -y, +z, -z), each
//!   `S(u, v) = c + sign h_k e_k + u e_i + v e_j` with `e_i x e_j` outward;
//!   `F = max_k (|q_k| - h_k)`.

use std::f64::consts::{FRAC_PI_2, TAU};

use glam::{DVec2, DVec3};

use super::implicit::{IntersectMethod, march_2003, newton_2003, robust_first_root};
use super::{
    LocalSurface, PatchPoint, RayHit, SurfaceParam, SurfacePoint, Tessellation, grid_patch,
};
use crate::geom::poly::{first_root_bracketed, first_root_in};
use crate::geom::{Aabb, Ray, basis_around};

/// Casts by an implicit equation with one of the sampled methods (`Exact` is the caller's).
pub(crate) fn cast_by_implicit(
    ray: &Ray,
    range: (f64, f64),
    method: IntersectMethod,
    bounds: Aabb,
    feature_size: f64,
    f: impl Fn(DVec3) -> Option<f64>,
) -> Option<f64> {
    let g = |t: f64| f(ray.at(t));
    let dir_len = ray.dir.length();
    match method {
        IntersectMethod::Robust => {
            let margin = 1e-9 * bounds.diagonal();
            let (t0, t1) = bounds.expanded(margin).ray_interval(ray, range)?;
            robust_first_root(g, t0, t1, feature_size / dir_len)
                .filter(|t| *t > range.0 && *t < range.1)
        }
        IntersectMethod::Newton => newton_2003(g, range.0, range),
        IntersectMethod::March => march_2003(g, range.0, dir_len, range),
        IntersectMethod::Exact => None,
    }
}

fn hit_at(
    surface: &dyn LocalSurface,
    t: f64,
    point: DVec3,
    patch: u32,
    uv: DVec2,
) -> Option<RayHit> {
    let p = surface.eval_patch(patch, uv)?;
    Some(RayHit {
        t,
        at: SurfacePoint {
            point,
            normal: p.normal,
            param: SurfaceParam::Patch { patch, uv },
        },
    })
}

/// Ray casting by every method except `exact`, for kinds with an implicit equation.
fn supports_implicit(method: IntersectMethod) -> bool {
    matches!(
        method,
        IntersectMethod::Exact
            | IntersectMethod::Robust
            | IntersectMethod::Newton
            | IntersectMethod::March
    )
}

/// A sphere of centre `center` and radius `radius`.
#[derive(Clone, Debug)]
pub struct Sphere {
    /// Centre `c` (local frame, metres).
    pub center: DVec3,
    /// Radius `r` (metres, positive).
    pub radius: f64,
}

impl Sphere {
    fn param_of(&self, p: DVec3) -> DVec2 {
        let q = (p - self.center) / self.radius;
        let u = q.y.atan2(q.x);
        DVec2::new(
            if u < 0.0 { u + TAU } else { u },
            q.z.clamp(-1.0, 1.0).asin(),
        )
    }
}

impl LocalSurface for Sphere {
    fn kind(&self) -> &'static str {
        "sphere"
    }
    fn local_bounds(&self) -> Aabb {
        Aabb::new(
            self.center - DVec3::splat(self.radius),
            self.center + DVec3::splat(self.radius),
        )
    }
    fn supports(&self, method: IntersectMethod) -> bool {
        supports_implicit(method)
    }
    fn cast_local_ray(
        &self,
        ray: &Ray,
        range: (f64, f64),
        method: IntersectMethod,
    ) -> Option<RayHit> {
        let t = if method == IntersectMethod::Exact {
            let o = ray.origin - self.center;
            let (a, b, c) = (
                ray.dir.length_squared(),
                2.0 * o.dot(ray.dir),
                o.length_squared() - self.radius * self.radius,
            );
            first_root_in([0.0, 0.0, a, b, c], range.0, range.1)?
        } else {
            let (c, r2) = (self.center, self.radius * self.radius);
            cast_by_implicit(
                ray,
                range,
                method,
                self.local_bounds(),
                self.radius / 4.0,
                |p| Some((p - c).length_squared() - r2),
            )?
        };
        let point = ray.at(t);
        hit_at(self, t, point, 0, self.param_of(point))
    }
    fn eval_patch(&self, _patch: u32, uv: DVec2) -> Option<PatchPoint> {
        let (su, cu) = uv.x.sin_cos();
        let (sv, cv) = uv.y.sin_cos();
        let n = DVec3::new(cv * cu, cv * su, sv);
        let r = self.radius;
        Some(PatchPoint {
            point: self.center + n * r,
            du: DVec3::new(-cv * su, cv * cu, 0.0) * r,
            dv: DVec3::new(-sv * cu, -sv * su, cv) * r,
            normal: n,
        })
    }
    fn tessellate(&self, resolution: [u32; 2]) -> Tessellation {
        let mut t = Tessellation::default();
        grid_patch(
            &mut t,
            0,
            [0.0, TAU],
            [-FRAC_PI_2, FRAC_PI_2],
            resolution,
            |uv| self.eval_patch(0, uv),
        );
        t
    }
    fn param_of(&self, point: DVec3) -> Option<SurfaceParam> {
        Some(SurfaceParam::Patch {
            patch: 0,
            uv: Sphere::param_of(self, point),
        })
    }
}

/// Newton steps that polish an exact torus hit on the torus's own equation.
pub const TORUS_POLISH_STEPS: usize = 2;

/// A torus about `axis` (unit) through `center`, tube centre radius `major`, tube radius `minor`.
#[derive(Clone, Debug)]
pub struct Torus {
    /// Centre `c` of the torus (local frame).
    pub center: DVec3,
    /// Unit axis `a` the tube winds around.
    pub axis: DVec3,
    /// Radius `R` from the axis to the tube's centre line (metres).
    pub major: f64,
    /// Radius `r` of the tube (metres; `r < R` for a ring torus).
    pub minor: f64,
    e1: DVec3,
    e2: DVec3,
    /// The exact cast's clip: the box widened by `margin` (fixed at construction).
    clip_box: Aabb,
    /// `1e-9` of the box's diagonal.
    margin: f64,
}

impl Torus {
    /// The torus with the given centre, axis (normalised here) and radii; its frame `(e1, e2, a)`
    /// for the parameter `u` comes from [`basis_around`].
    pub fn new(center: DVec3, axis: DVec3, major: f64, minor: f64) -> Torus {
        let axis = axis.normalize();
        let (e1, e2) = basis_around(axis);
        let mut t = Torus {
            center,
            axis,
            major,
            minor,
            e1,
            e2,
            clip_box: Aabb::new(center, center),
            margin: 0.0,
        };
        let b = t.local_bounds();
        t.margin = 1e-9 * b.diagonal();
        t.clip_box = b.expanded(t.margin);
        t
    }
    fn implicit(&self, p: DVec3) -> f64 {
        let q = p - self.center;
        let q2 = q.length_squared();
        let along = q.dot(self.axis);
        let (rr, r) = (self.major * self.major, self.minor * self.minor);
        let k = q2 + rr - r;
        k * k - 4.0 * rr * (q2 - along * along)
    }
    fn param_of(&self, p: DVec3) -> DVec2 {
        let q = p - self.center;
        let (x, y, z) = (q.dot(self.e1), q.dot(self.e2), q.dot(self.axis));
        let u = y.atan2(x);
        let rho = (x * x + y * y).sqrt() - self.major;
        let v = z.atan2(rho);
        DVec2::new(
            if u < 0.0 { u + TAU } else { u },
            if v < 0.0 { v + TAU } else { v },
        )
    }
    /// The parameter of a point on the torus and the normal there: `eval_patch`'s normal
    /// `cos v (cos u e1 + sin u e2) + sin v a` with the cosines and sines taken from the point
    /// itself (the ratios that define `u` and `v`) instead of from the angles.
    fn param_and_normal(&self, p: DVec3) -> (DVec2, DVec3) {
        let uv = Torus::param_of(self, p);
        let q = p - self.center;
        let (x, y, z) = (q.dot(self.e1), q.dot(self.e2), q.dot(self.axis));
        let ring = (x * x + y * y).sqrt();
        let rho = ring - self.major;
        let tube = (rho * rho + z * z).sqrt();
        if !(ring > 0.0 && tube > 0.0) {
            // on the axis or the tube's centre line: the angles' own cosines and sines
            return (uv, self.eval_patch(0, uv).map_or(self.axis, |e| e.normal));
        }
        let radial = (self.e1 * x + self.e2 * y) / ring;
        (uv, radial * (rho / tube) + self.axis * (z / tube))
    }
    /// `F` and its gradient.
    fn implicit_gradient(&self, p: DVec3) -> (f64, DVec3) {
        let q = p - self.center;
        let along = q.dot(self.axis);
        let rr = self.major * self.major;
        let k = q.length_squared() + rr - self.minor * self.minor;
        let value = k * k - 4.0 * rr * (q.length_squared() - along * along);
        (value, q * (4.0 * k) - (q - self.axis * along) * (8.0 * rr))
    }

    /// Newton steps on `F(o + t d)` itself: the quartic's coefficients lose digits to
    /// cancellation when the ray starts far from the torus, its equation at the point does not.
    fn polish(&self, ray: &Ray, mut t: f64) -> f64 {
        let (mut value, mut grad) = self.implicit_gradient(ray.at(t));
        for _ in 0..TORUS_POLISH_STEPS {
            let slope = grad.dot(ray.dir);
            let next = t - value / slope;
            if !next.is_finite() {
                break;
            }
            let (v, g) = self.implicit_gradient(ray.at(next));
            if !(v.abs() < value.abs()) {
                break;
            }
            (t, value, grad) = (next, v, g);
        }
        t
    }

    /// The part of `range` where the ray is inside the torus's box, its slab `|q.a| <= r` and
    /// its sphere `|q| <= R + r`, each widened by `1e-9` of the box's diagonal: finite (for a
    /// ray that moves), and every root of the torus equation in `range` lies in it.
    fn clip(&self, ray: &Ray, range: (f64, f64)) -> Option<(f64, f64)> {
        let margin = self.margin;
        let (mut t0, mut t1) = self.clip_box.ray_interval(ray, range)?;
        let q = ray.origin - self.center;
        let (qa, da) = (q.dot(self.axis), ray.dir.dot(self.axis));
        let h = self.minor + margin;
        if da != 0.0 {
            let inv = 1.0 / da;
            let (s0, s1) = ((-h - qa) * inv, (h - qa) * inv);
            t0 = t0.max(s0.min(s1));
            t1 = t1.min(s0.max(s1));
        }
        // |q + t d|^2 = rho^2: t = (-qd -+ sqrt(qd^2 - dd (qq - rho^2))) / dd
        let rho = self.major + self.minor + margin;
        let (dd, qd) = (ray.dir.length_squared(), q.dot(ray.dir));
        let disc = qd * qd - dd * (q.length_squared() - rho * rho);
        if disc < 0.0 {
            return None;
        }
        let root = disc.sqrt();
        if dd > 0.0 {
            let inv = 1.0 / dd;
            t0 = t0.max((-qd - root) * inv);
            t1 = t1.min((-qd + root) * inv);
        }
        (t0 <= t1).then_some((t0, t1))
    }

    /// Coefficients (highest first) of the torus equation along the ray, `F(o + t d)`.
    fn ray_quartic(&self, ray: &Ray) -> [f64; 5] {
        let o = ray.origin - self.center;
        let d = ray.dir;
        let a = self.axis;
        let (rr, r) = (self.major * self.major, self.minor * self.minor);
        let alpha = d.length_squared();
        let beta = 2.0 * o.dot(d);
        let gamma = o.length_squared() + rr - r;
        let (od, dd) = (o - a * o.dot(a), d - a * d.dot(a));
        let (pa, pb, pc) = (dd.length_squared(), 2.0 * od.dot(dd), od.length_squared());
        [
            alpha * alpha,
            2.0 * alpha * beta,
            beta * beta + 2.0 * alpha * gamma - 4.0 * rr * pa,
            2.0 * beta * gamma - 4.0 * rr * pb,
            gamma * gamma - 4.0 * rr * pc,
        ]
    }
}

impl LocalSurface for Torus {
    fn kind(&self) -> &'static str {
        "torus"
    }
    fn local_bounds(&self) -> Aabb {
        let ext = DVec3::from_array([0, 1, 2].map(|k| {
            let ak = self.axis[k];
            self.major * (1.0 - ak * ak).max(0.0).sqrt() + self.minor
        }));
        Aabb::new(self.center - ext, self.center + ext)
    }
    fn supports(&self, method: IntersectMethod) -> bool {
        supports_implicit(method)
    }
    fn cast_local_ray(
        &self,
        ray: &Ray,
        range: (f64, f64),
        method: IntersectMethod,
    ) -> Option<RayHit> {
        let t = if method == IntersectMethod::Exact {
            let (t0, t1) = self.clip(ray, range)?;
            self.polish(ray, first_root_bracketed(self.ray_quartic(ray), t0, t1)?)
        } else {
            cast_by_implicit(
                ray,
                range,
                method,
                self.local_bounds(),
                self.minor / 2.0,
                |p| Some(self.implicit(p)),
            )?
        };
        let point = ray.at(t);
        let (uv, normal) = self.param_and_normal(point);
        Some(RayHit {
            t,
            at: SurfacePoint {
                point,
                normal,
                param: SurfaceParam::Patch { patch: 0, uv },
            },
        })
    }
    fn eval_patch(&self, _patch: u32, uv: DVec2) -> Option<PatchPoint> {
        let (su, cu) = uv.x.sin_cos();
        let (sv, cv) = uv.y.sin_cos();
        let radial = self.e1 * cu + self.e2 * su;
        let tangent = -self.e1 * su + self.e2 * cu;
        let ring = self.major + self.minor * cv;
        Some(PatchPoint {
            point: self.center + radial * ring + self.axis * (self.minor * sv),
            du: tangent * ring,
            dv: (-radial * sv + self.axis * cv) * self.minor,
            normal: radial * cv + self.axis * sv,
        })
    }
    fn tessellate(&self, resolution: [u32; 2]) -> Tessellation {
        let mut t = Tessellation::default();
        grid_patch(&mut t, 0, [0.0, TAU], [0.0, TAU], resolution, |uv| {
            self.eval_patch(0, uv)
        });
        t
    }
    fn param_of(&self, point: DVec3) -> Option<SurfaceParam> {
        Some(SurfaceParam::Patch {
            patch: 0,
            uv: Torus::param_of(self, point),
        })
    }
}

/// A rectangle of size `width x height` centred at `center` with unit `normal` (axes in the
/// module docs).
#[derive(Clone, Debug)]
pub struct PlaneSurface {
    /// Centre `c` of the rectangle (local frame).
    pub center: DVec3,
    /// Unit normal `n`: the side `F > 0`, and the front the patch's `du x dv` points to.
    pub normal: DVec3,
    /// Width `w` along `e_w` (metres).
    pub width: f64,
    /// Height `h` along `e_h` (metres).
    pub height: f64,
    e_w: DVec3,
    e_h: DVec3,
}

impl PlaneSurface {
    /// The rectangle with the given centre, normal (normalised here) and size; `e_h` is world Z
    /// made orthogonal to the normal (world Y when the normal is within about 2.6 degrees of
    /// vertical) and `e_w = e_h x n`.
    pub fn new(center: DVec3, normal: DVec3, width: f64, height: f64) -> PlaneSurface {
        let n = normal.normalize();
        let seed = if n.z.abs() < 0.999 {
            DVec3::Z
        } else {
            DVec3::Y
        };
        let e_h = (seed - n * seed.dot(n)).normalize();
        let e_w = e_h.cross(n);
        PlaneSurface {
            center,
            normal: n,
            width,
            height,
            e_w,
            e_h,
        }
    }
    fn coords(&self, p: DVec3) -> DVec2 {
        let q = p - self.center;
        DVec2::new(q.dot(self.e_w), q.dot(self.e_h))
    }
    fn inside(&self, uv: DVec2) -> bool {
        uv.x.abs() <= 0.5 * self.width && uv.y.abs() <= 0.5 * self.height
    }
}

impl LocalSurface for PlaneSurface {
    fn kind(&self) -> &'static str {
        "plane"
    }
    fn local_bounds(&self) -> Aabb {
        let (w, h) = (self.e_w * 0.5 * self.width, self.e_h * 0.5 * self.height);
        Aabb::from_points(
            [
                self.center - w - h,
                self.center + w - h,
                self.center + w + h,
                self.center - w + h,
            ]
            .iter(),
        )
    }
    fn supports(&self, method: IntersectMethod) -> bool {
        supports_implicit(method)
    }
    fn cast_local_ray(
        &self,
        ray: &Ray,
        range: (f64, f64),
        method: IntersectMethod,
    ) -> Option<RayHit> {
        let t = if method == IntersectMethod::Exact {
            let den = self.normal.dot(ray.dir);
            let t = self.normal.dot(self.center - ray.origin) / den;
            (t.is_finite() && t > range.0 && t < range.1).then_some(t)?
        } else {
            // The plane's equation holds beyond the rectangle too; the hit is checked below.
            let b = self
                .local_bounds()
                .expanded(1e-9 * self.width.max(self.height));
            cast_by_implicit(
                ray,
                range,
                method,
                b,
                b.diagonal().max(f64::MIN_POSITIVE),
                |p| Some(self.normal.dot(p - self.center)),
            )?
        };
        let point = ray.at(t);
        let uv = self.coords(point);
        if !self.inside(uv) {
            return None;
        }
        hit_at(self, t, point, 0, uv)
    }
    fn eval_patch(&self, _patch: u32, uv: DVec2) -> Option<PatchPoint> {
        Some(PatchPoint {
            point: self.center + self.e_w * uv.x + self.e_h * uv.y,
            du: self.e_w,
            dv: self.e_h,
            normal: self.normal,
        })
    }
    fn tessellate(&self, resolution: [u32; 2]) -> Tessellation {
        let mut t = Tessellation::default();
        let (w, h) = (0.5 * self.width, 0.5 * self.height);
        grid_patch(&mut t, 0, [-w, w], [-h, h], resolution, |uv| {
            self.eval_patch(0, uv)
        });
        t
    }
    fn param_of(&self, point: DVec3) -> Option<SurfaceParam> {
        Some(SurfaceParam::Patch {
            patch: 0,
            uv: self.coords(point),
        })
    }
}

/// The robust method steps a box by this fraction of its smallest half size (its equation is
/// piecewise linear, so grazing a corner needs short steps to be seen).
pub const BOX_ROBUST_STEP: f64 = 0.0625;

/// An axis-aligned box (before its transform) of full size `size` centred at `center`.
#[derive(Clone, Debug)]
pub struct BoxSurface {
    /// Centre `c` of the box (local frame).
    pub center: DVec3,
    /// Half sizes `h` along X, Y, Z (metres, positive).
    pub half: DVec3,
}

/// Face `k`: (normal axis, sign, in-face axes i and j with `e_i x e_j` outward).
const BOX_FACES: [(usize, f64, usize, usize); 6] = [
    (0, 1.0, 1, 2),
    (0, -1.0, 2, 1),
    (1, 1.0, 2, 0),
    (1, -1.0, 0, 2),
    (2, 1.0, 0, 1),
    (2, -1.0, 1, 0),
];

impl BoxSurface {
    /// The box of full size `size` (metres along X, Y, Z) centred at `center`.
    pub fn new(center: DVec3, size: DVec3) -> BoxSurface {
        BoxSurface {
            center,
            half: size * 0.5,
        }
    }
    fn implicit(&self, p: DVec3) -> f64 {
        let q = (p - self.center).abs() - self.half;
        q.max_element()
    }
    /// The face a point on the surface belongs to (the axis where it is farthest out).
    fn face_of(&self, p: DVec3) -> (u32, DVec2) {
        let q = p - self.center;
        let rel = q.abs() / self.half;
        let k = if rel.x >= rel.y && rel.x >= rel.z {
            0
        } else if rel.y >= rel.z {
            1
        } else {
            2
        };
        let face = 2 * k + usize::from(q[k] < 0.0);
        let (_, _, i, j) = BOX_FACES[face];
        (face as u32, DVec2::new(q[i], q[j]))
    }
}

impl LocalSurface for BoxSurface {
    fn kind(&self) -> &'static str {
        "box"
    }
    fn local_bounds(&self) -> Aabb {
        Aabb::new(self.center - self.half, self.center + self.half)
    }
    fn supports(&self, method: IntersectMethod) -> bool {
        supports_implicit(method)
    }
    fn cast_local_ray(
        &self,
        ray: &Ray,
        range: (f64, f64),
        method: IntersectMethod,
    ) -> Option<RayHit> {
        let t = if method == IntersectMethod::Exact {
            let mut best: Option<f64> = None;
            for &(k, sign, i, j) in &BOX_FACES {
                let plane = self.center[k] + sign * self.half[k];
                let t = (plane - ray.origin[k]) / ray.dir[k];
                if !(t.is_finite() && t > range.0 && t < range.1) || best.is_some_and(|b| b <= t) {
                    continue;
                }
                let q = ray.at(t) - self.center;
                if q[i].abs() <= self.half[i] && q[j].abs() <= self.half[j] {
                    best = Some(t);
                }
            }
            best?
        } else {
            let feature = BOX_ROBUST_STEP * self.half.min_element();
            cast_by_implicit(ray, range, method, self.local_bounds(), feature, |p| {
                Some(self.implicit(p))
            })?
        };
        let point = ray.at(t);
        let (face, uv) = self.face_of(point);
        hit_at(self, t, point, face, uv)
    }
    fn eval_patch(&self, patch: u32, uv: DVec2) -> Option<PatchPoint> {
        let (k, sign, i, j) = *BOX_FACES.get(patch as usize)?;
        let (mut p, mut du, mut dv, mut n) = (self.center, DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
        p[k] += sign * self.half[k];
        p[i] += uv.x;
        p[j] += uv.y;
        du[i] = 1.0;
        dv[j] = 1.0;
        n[k] = sign;
        Some(PatchPoint {
            point: p,
            du,
            dv,
            normal: n,
        })
    }
    fn tessellate(&self, resolution: [u32; 2]) -> Tessellation {
        let mut t = Tessellation::default();
        for (face, &(_, _, i, j)) in BOX_FACES.iter().enumerate() {
            let (hi, hj) = (self.half[i], self.half[j]);
            grid_patch(
                &mut t,
                face as u32,
                [-hi, hi],
                [-hj, hj],
                resolution,
                |uv| self.eval_patch(face as u32, uv),
            );
        }
        t
    }
    fn param_of(&self, point: DVec3) -> Option<SurfaceParam> {
        let (patch, uv) = self.face_of(point);
        Some(SurfaceParam::Patch { patch, uv })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rays(seed: u64, n: usize) -> Vec<Ray> {
        let mut s = seed;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        (0..n)
            .map(|_| {
                let o = DVec3::new(next(), next(), next()) * 3.0 + DVec3::new(0.0, 0.0, 8.0);
                let target = DVec3::new(next(), next(), next()) * 1.5;
                Ray::through(o, target)
            })
            .collect()
    }

    /// Every exact hit is on the surface (F ~ 0) and robust agrees with exact.
    fn check_kind(s: &dyn LocalSurface, f: impl Fn(DVec3) -> f64, scale: f64, step: f64) {
        let (mut hits, mut grazing) = (0, 0);
        for ray in rays(7, 2000) {
            let exact = s.cast_local_ray(&ray, (0.0, 10.0), IntersectMethod::Exact);
            let robust = s.cast_local_ray(&ray, (0.0, 10.0), IntersectMethod::Robust);
            match (exact, robust) {
                (Some(e), Some(r)) => {
                    hits += 1;
                    assert!(
                        (e.t - r.t).abs() <= 1e-9 * e.t,
                        "{}: exact {} robust {}",
                        s.kind(),
                        e.t,
                        r.t
                    );
                    let p = s
                        .eval_patch(
                            match e.at.param {
                                SurfaceParam::Patch { patch, .. } => patch,
                                _ => 0,
                            },
                            match e.at.param {
                                SurfaceParam::Patch { uv, .. } => uv,
                                _ => DVec2::ZERO,
                            },
                        )
                        .unwrap();
                    assert!(
                        (p.point - e.at.point).length() <= 1e-9 * scale,
                        "{}: param point off by {}",
                        s.kind(),
                        (p.point - e.at.point).length()
                    );
                    assert!(
                        f(e.at.point).abs() <= 1e-9 * scale,
                        "{}: F = {}",
                        s.kind(),
                        f(e.at.point)
                    );
                }
                (None, None) => {}
                (Some(e), None) => {
                    // Only a ray grazing a solid (its chord inside shorter than the sampling
                    // step) may slip past the sampling.
                    let exit = s
                        .cast_local_ray(&ray, (e.t + 1e-12, 10.0), IntersectMethod::Exact)
                        .map_or(e.t, |x| x.t);
                    let chord = (exit - e.t) * ray.dir.length();
                    assert!(
                        chord < step,
                        "{}: robust missed a chord of {chord} (step {step})",
                        s.kind()
                    );
                    grazing += 1;
                }
                (e, r) => panic!(
                    "{}: exact {:?} robust {:?}",
                    s.kind(),
                    e.map(|h| h.t),
                    r.map(|h| h.t)
                ),
            }
        }
        assert!(hits > 100, "{}: only {hits} hits", s.kind());
        assert!(grazing <= 2, "{}: {grazing} grazing misses", s.kind());
    }

    #[test]
    fn sphere_exact_and_robust_agree() {
        let s = Sphere {
            center: DVec3::new(0.2, -0.1, 0.3),
            radius: 1.3,
        };
        check_kind(
            &s,
            |p| (p - s.center).length() - s.radius,
            2.0,
            s.radius / 4.0,
        );
    }

    #[test]
    fn torus_exact_and_robust_agree() {
        let s = Torus::new(
            DVec3::new(0.1, 0.0, -0.2),
            DVec3::new(0.3, 0.2, 1.0),
            1.2,
            0.4,
        );
        check_kind(
            &s,
            |p| s.implicit(p) / (4.0 * s.major * s.major * s.minor),
            2.0,
            s.minor / 2.0,
        );
    }

    #[test]
    fn box_exact_and_robust_agree() {
        let s = BoxSurface::new(DVec3::new(0.0, 0.1, 0.0), DVec3::new(2.0, 1.5, 1.0));
        check_kind(
            &s,
            |p| s.implicit(p),
            2.0,
            BOX_ROBUST_STEP * s.half.min_element(),
        );
    }

    #[test]
    fn plane_exact_and_robust_agree() {
        let s = PlaneSurface::new(
            DVec3::new(0.0, 0.0, 0.5),
            DVec3::new(0.2, 0.1, 1.0),
            3.0,
            2.0,
        );
        check_kind(&s, |p| s.normal.dot(p - s.center), 2.0, 0.0);
    }

    #[test]
    fn patch_derivatives_match_finite_differences() {
        let kinds: Vec<Box<dyn LocalSurface>> = vec![
            Box::new(Sphere {
                center: DVec3::ONE,
                radius: 2.0,
            }),
            Box::new(Torus::new(DVec3::ZERO, DVec3::new(1.0, 2.0, 3.0), 2.0, 0.5)),
        ];
        for s in &kinds {
            for uv in [
                DVec2::new(0.3, 0.4),
                DVec2::new(2.0, -1.0),
                DVec2::new(5.0, 1.2),
            ] {
                let p = s.eval_patch(0, uv).unwrap();
                let h = 1e-6;
                let du = (s.eval_patch(0, uv + DVec2::X * h).unwrap().point
                    - s.eval_patch(0, uv - DVec2::X * h).unwrap().point)
                    / (2.0 * h);
                let dv = (s.eval_patch(0, uv + DVec2::Y * h).unwrap().point
                    - s.eval_patch(0, uv - DVec2::Y * h).unwrap().point)
                    / (2.0 * h);
                assert!(
                    (du - p.du).length() < 1e-7 && (dv - p.dv).length() < 1e-7,
                    "{}",
                    s.kind()
                );
                assert!(
                    (p.du.cross(p.dv).normalize() - p.normal).length() < 1e-9,
                    "{}: normal is not du x dv",
                    s.kind()
                );
            }
        }
    }
}
