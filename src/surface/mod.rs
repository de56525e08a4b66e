//! Surfaces a picture can land on: the [`LocalSurface`] trait, its kinds, and [`PosedSurface`],
//! a surface placed in the world by its `transform` at one instant.
//!
//! Each kind implements the trait in its own local frame (parry's style: one required local ray
//! cast, world-space calls provided by the wrapper). A hit says the ray parameter `t`, the point,
//! the unit normal and the surface parameter of the point, so callers can move along the surface
//! (refinement midpoints, Newton pinning) without casting again.
//!
//! Parameters: analytic kinds are unions of smooth patches `S_k(u, v)` (a graph's patch is its
//! `(x, y)` domain, a box has six); a mesh is a set of flat triangles ([`SurfaceParam::Flat`]),
//! where the straight line between two points of one face is on the surface.

mod analytic;
pub mod asset;
pub mod bvh;
mod graph;
pub mod heightfield;
mod implicit;
mod mesh;
pub mod mesh_io;
mod parametric;
mod pin;
pub mod single_hit;

pub use analytic::{BoxSurface, PlaneSurface, Sphere, Torus};
pub use graph::{Graph, HEIGHT_SAMPLES_PER_CELL, QuarticGraph};
pub use implicit::IntersectMethod;
pub use mesh::MeshSurface;
pub use parametric::Parametric;
pub use pin::{PatchJet, PinRequest};

use glam::{DVec2, DVec3};
pub use single_hit::{PosedSingleHit, SingleHit};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::geom::{Aabb, Ray, Similarity, solve3};

/// Where on a surface a point is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SurfaceParam {
    /// Parameter `uv` of smooth patch `patch` (see the kind's docs for what `u`, `v` mean).
    Patch {
        /// Index of the patch (0 for one-patch kinds; a box's faces are 0..6).
        patch: u32,
        /// The patch's own parameter `(u, v)`.
        uv: DVec2,
    },
    /// A point on a flat face (meshes): straight lines within the face stay on the surface.
    Flat,
}

/// A point of a surface with its unit normal (the kind's outward or `+z`-ish orientation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfacePoint {
    /// Position (local frame from [`LocalSurface`], world frame from [`PosedSurface`]; metres).
    pub point: DVec3,
    /// Unit normal at the point, on the side the kind calls outside.
    pub normal: DVec3,
    /// Where the point is in the surface's own parameters, to move along the surface from it.
    pub param: SurfaceParam,
}

/// A point of a patch with its partial derivatives, for Newton steps on the surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchPoint {
    /// Position `S(u, v)`.
    pub point: DVec3,
    /// Partial derivative `dS/du` (not normalised).
    pub du: DVec3,
    /// Partial derivative `dS/dv` (not normalised).
    pub dv: DVec3,
    /// Unit normal, on the kind's outside (the direction of `du x dv` unless the kind says
    /// otherwise).
    pub normal: DVec3,
}

/// The first intersection of a ray with a surface.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Ray parameter of the hit: the point is `ray.origin + t * ray.dir`.
    pub t: f64,
    /// The point hit, with its normal and parameter.
    pub at: SurfacePoint,
}

/// A triangulation of a surface: vertices on the true surface, counter-clockwise triangles as
/// seen from the normals' side.
#[derive(Clone, Debug, Default)]
pub struct Tessellation {
    /// Points on the surface, each with normal and parameter.
    pub vertices: Vec<SurfacePoint>,
    /// Vertex indices, counter-clockwise seen from the side the normals point to.
    pub triangles: Vec<[u32; 3]>,
}

/// A surface kind in its own local frame.
pub trait LocalSurface: Send + Sync + std::fmt::Debug {
    /// The kind's name as the scene file writes it (`graph`, `sphere`, ...).
    fn kind(&self) -> &'static str;

    /// A box containing the whole surface.
    fn local_bounds(&self) -> Aabb;

    /// The first hit of `ray` with `t` in the open interval `range`, by `method` (which the
    /// scene check has made sure this kind supports).
    fn cast_local_ray(
        &self,
        ray: &Ray,
        range: (f64, f64),
        method: IntersectMethod,
    ) -> Option<RayHit>;

    /// Whether each of `rays` (local, with its open `t` range) meets the surface: `out[i]` is
    /// `cast_local_ray(rays[i]).is_some()`, which is what the default does ray by ray; a kind
    /// may answer a batch of coherent rays together (a mesh walks its BVH once per packet).
    fn occluded_local(
        &self,
        rays: &[(Ray, (f64, f64))],
        method: IntersectMethod,
        out: &mut [bool],
    ) {
        for ((ray, range), o) in rays.iter().zip(out.iter_mut()) {
            *o = self.cast_local_ray(ray, *range, method).is_some();
        }
    }

    /// The methods this kind can intersect with: `exact` only for degree <= 4 (and meshes),
    /// `newton` and `march` only for kinds with an implicit equation.
    fn supports(&self, method: IntersectMethod) -> bool;

    /// The point of a patch, with derivatives; `None` outside the patch's domain or for flat
    /// kinds.
    fn eval_patch(&self, patch: u32, uv: DVec2) -> Option<PatchPoint>;

    /// [`LocalSurface::eval_patch`] without the normal at [`LANES`](crate::math::expr::LANES)
    /// parameters of one patch at once, for bulk callers that need the points to about a unit
    /// in the last place only (the error probe's pins, [`PosedSurface::pin_patches_to_lines`]).
    /// Point by point unless the kind evaluates groups faster.
    fn eval_patch_lanes(
        &self,
        patch: u32,
        uv: &[DVec2; crate::math::expr::LANES],
    ) -> [Option<PatchJet>; crate::math::expr::LANES] {
        uv.map(|uv| {
            self.eval_patch(patch, uv).map(|p| PatchJet {
                point: p.point,
                du: p.du,
                dv: p.dv,
            })
        })
    }

    /// The surface's own triangulation at `resolution` cells per patch (meshes keep theirs).
    fn tessellate(&self, resolution: [u32; 2]) -> Tessellation;

    /// The parameter of the surface point nearest to (or straight below) a point close to the
    /// surface, for kinds with a closed-form inverse (radial projection on a sphere, vertical on a
    /// graph, ...); `None` for kinds without one. Seams and poles need no care this way.
    fn param_of(&self, point: DVec3) -> Option<SurfaceParam> {
        let _ = point;
        None
    }

    /// A proof that every ray from `lamp` (local) through the convex `window` (local points;
    /// empty: any ray) meets the surface at most once (see [`single_hit`]); `None` where the
    /// kind has no such proof or it does not hold.
    fn single_hit_from(&self, lamp: DVec3, window: &[DVec3]) -> Option<SingleHit> {
        let _ = (lamp, window);
        None
    }
}

/// A surface at one instant: a local kind and the similarity that places it.
#[derive(Debug)]
pub struct PosedSurface {
    /// The surface's name in the scene file (`[[surface]] name`).
    pub name: String,
    /// The kind, in its own local frame.
    pub local: Box<dyn LocalSurface>,
    /// Local frame to world at this instant.
    pub transform: Similarity,
    /// The world box around the surface, computed once.
    world_bounds: Aabb,
    /// That box widened by [`BOUNDS_MARGIN_RELATIVE`] of its size: rays missing it are skipped.
    ray_box: Aabb,
    /// What [`Self::cast_ray`] did, counted from any thread.
    pub rays: RayCounts,
}

/// Counts of a posed surface's ray casts, to show what was skipped.
#[derive(Debug, Default)]
pub struct RayCounts {
    /// Rays asked for.
    pub cast: AtomicU64,
    /// Rays that missed the surface's bounding box over their range and were answered without
    /// being marched or solved.
    pub outside_bounds: AtomicU64,
}

/// The bounding-box test of [`PosedSurface::cast_ray`] widens the box by this fraction of the
/// surface's size, so that rounding never turns a grazing hit into a skipped ray.
pub const BOUNDS_MARGIN_RELATIVE: f64 = 1e-9;

/// Newton pinning stops when the residual is below this fraction of the surface's size.
pub const PIN_RELATIVE_TOLERANCE: f64 = 1e-13;
/// Newton pinning gives up after this many steps.
pub const PIN_MAX_STEPS: usize = 16;

impl PosedSurface {
    /// Places `local` by `transform`, computing the world box once.
    pub fn new(
        name: impl Into<String>,
        local: Box<dyn LocalSurface>,
        transform: Similarity,
    ) -> PosedSurface {
        let world_bounds = transform.bounds(local.local_bounds());
        let size = world_bounds.diagonal().max(f64::MIN_POSITIVE);
        PosedSurface {
            name: name.into(),
            local,
            transform,
            world_bounds,
            ray_box: world_bounds.expanded(BOUNDS_MARGIN_RELATIVE * size),
            rays: RayCounts::default(),
        }
    }

    /// A box containing the whole surface in world coordinates (the transformed local box).
    pub fn bounds(&self) -> Aabb {
        self.world_bounds
    }

    /// A length that stands for the surface's size (its bounding box diagonal), for scale-aware
    /// tolerances.
    pub fn scale(&self) -> f64 {
        self.bounds().diagonal().max(f64::MIN_POSITIVE)
    }

    fn to_world(&self, p: SurfacePoint) -> SurfacePoint {
        SurfacePoint {
            point: self.transform.point(p.point),
            normal: self.transform.normal(p.normal),
            param: p.param,
        }
    }

    /// First hit of a world-space ray in `range` (the parameter means the same in both frames).
    pub fn cast_ray(
        &self,
        ray: &Ray,
        range: (f64, f64),
        method: IntersectMethod,
    ) -> Option<RayHit> {
        self.rays.cast.fetch_add(1, Ordering::Relaxed);
        // A ray that misses the (slightly widened) box cannot hit: no walk, no root finding.
        if self.ray_box.ray_interval(ray, range).is_none() {
            self.rays.outside_bounds.fetch_add(1, Ordering::Relaxed);
            return None;
        }
        let local = self.transform.inverse_ray(ray);
        let hit = self.local.cast_local_ray(&local, range, method)?;
        Some(RayHit {
            t: hit.t,
            at: self.to_world(hit.at),
        })
    }

    /// Whether each of `rays` (world, with its open `t` range) meets the surface: `out[i]` is
    /// `cast_ray(rays[i]).is_some()`, with the same counts, answered as a batch by the kind
    /// ([`LocalSurface::occluded_local`]): the shadow rays of many points at once.
    pub fn occluded_batch(
        &self,
        rays: &[(Ray, (f64, f64))],
        method: IntersectMethod,
        out: &mut [bool],
    ) {
        assert_eq!(rays.len(), out.len());
        let mut local = Vec::with_capacity(rays.len());
        let mut slot = Vec::with_capacity(rays.len());
        for (i, (ray, range)) in rays.iter().enumerate() {
            out[i] = false;
            if self.ray_box.ray_interval(ray, *range).is_none() {
                continue;
            }
            local.push((self.transform.inverse_ray(ray), *range));
            slot.push(i);
        }
        let outside = (rays.len() - local.len()) as u64;
        self.rays
            .cast
            .fetch_add(rays.len() as u64, Ordering::Relaxed);
        self.rays
            .outside_bounds
            .fetch_add(outside, Ordering::Relaxed);
        let mut hit = vec![false; local.len()];
        self.local.occluded_local(&local, method, &mut hit);
        for (i, h) in slot.into_iter().zip(hit) {
            out[i] = h;
        }
    }

    /// World point, derivatives and normal of a patch point.
    pub fn eval_patch(&self, patch: u32, uv: DVec2) -> Option<PatchPoint> {
        let p = self.local.eval_patch(patch, uv)?;
        Some(PatchPoint {
            point: self.transform.point(p.point),
            du: self.transform.vector(p.du),
            dv: self.transform.vector(p.dv),
            normal: self.transform.normal(p.normal),
        })
    }

    /// The surface point at `param` (for `Flat`, `flat_point` is taken as it is).
    pub fn eval(
        &self,
        param: SurfaceParam,
        flat_point: DVec3,
        flat_normal: DVec3,
    ) -> Option<SurfacePoint> {
        match param {
            SurfaceParam::Patch { patch, uv } => {
                let p = self.eval_patch(patch, uv)?;
                Some(SurfacePoint {
                    point: p.point,
                    normal: p.normal,
                    param,
                })
            }
            SurfaceParam::Flat => Some(SurfacePoint {
                point: flat_point,
                normal: flat_normal.normalize_or(DVec3::Z),
                param,
            }),
        }
    }

    /// The surface point between `a` and `b`: the kind's own inverse of the straight midpoint
    /// where it has one, else the patch point at the mean parameter when both lie on one patch,
    /// else the midpoint of the straight line (exact on flat faces).
    pub fn midpoint(&self, a: &SurfacePoint, b: &SurfacePoint) -> SurfacePoint {
        self.blend(&[(a, 0.5), (b, 0.5)])
    }

    /// The surface point at barycentric weights of the given points (see [`Self::midpoint`]).
    pub fn blend(&self, points: &[(&SurfacePoint, f64)]) -> SurfacePoint {
        let flat = points
            .iter()
            .fold(DVec3::ZERO, |acc, (p, w)| acc + p.point * *w);
        let normal = points
            .iter()
            .fold(DVec3::ZERO, |acc, (p, w)| acc + p.normal * *w)
            .normalize_or(points[0].0.normal);
        if let Some(param) = self.local.param_of(self.transform.inverse_point(flat)) {
            if let Some(s) = self.eval(param, flat, normal) {
                return s;
            }
        }
        if let Some(patch) = common_patch(points.iter().map(|(p, _)| *p)) {
            let uv = points
                .iter()
                .fold(DVec2::ZERO, |acc, (p, w)| match p.param {
                    SurfaceParam::Patch { uv, .. } => acc + uv * *w,
                    SurfaceParam::Flat => acc,
                });
            if let Some(s) = self.eval(SurfaceParam::Patch { patch, uv }, flat, normal) {
                return s;
            }
        }
        self.eval(SurfaceParam::Flat, flat, normal)
            .unwrap_or(SurfacePoint {
                point: flat,
                normal,
                param: SurfaceParam::Flat,
            })
    }

    /// A proof that every ray from the world point `lamp` through the convex `window` (world
    /// points, e.g. the slide's corners; empty: any ray) meets the surface at most once, and a
    /// test for rays that surely meet it (see [`single_hit`]).
    pub fn single_hit_from(&self, lamp: DVec3, window: &[DVec3]) -> Option<PosedSingleHit> {
        let window: Vec<DVec3> = window
            .iter()
            .map(|p| self.transform.inverse_point(*p))
            .collect();
        let local = self
            .local
            .single_hit_from(self.transform.inverse_point(lamp), &window)?;
        Some(PosedSingleHit {
            local,
            transform: self.transform,
        })
    }

    /// The patch parameter [`Self::blend`] would evaluate at, without evaluating the surface
    /// there: the kind's own inverse of the straight blend, else the mean parameter of points on
    /// one patch; `None` where neither applies (flat faces, points on different patches).
    pub fn blend_param(&self, points: &[(&SurfacePoint, f64)]) -> Option<(u32, DVec2)> {
        let flat = points
            .iter()
            .fold(DVec3::ZERO, |acc, (p, w)| acc + p.point * *w);
        if let Some(SurfaceParam::Patch { patch, uv }) =
            self.local.param_of(self.transform.inverse_point(flat))
        {
            return Some((patch, uv));
        }
        let patch = common_patch(points.iter().map(|(p, _)| *p))?;
        let uv = points
            .iter()
            .fold(DVec2::ZERO, |acc, (p, w)| match p.param {
                SurfaceParam::Patch { uv, .. } => acc + uv * *w,
                SurfaceParam::Flat => acc,
            });
        Some((patch, uv))
    }

    /// The point where the line `origin + s * dir` meets patch `patch` near parameter `uv`,
    /// by Newton from there, stopping once the point is within `tolerance` (world units) of the
    /// line: [`Self::pin_to_line`] for callers that need a chosen accuracy rather than full
    /// precision (the error probe needs a thousandth of a texel, two evaluations where full
    /// precision takes four or five). `s` starts at the foot of `near` on the line.
    pub fn pin_patch_to_line(
        &self,
        origin: DVec3,
        dir: DVec3,
        (patch, uv): (u32, DVec2),
        near: DVec3,
        tolerance: f64,
    ) -> Option<(f64, SurfacePoint)> {
        let dd = dir.length_squared();
        if !(dd > 0.0 && tolerance > 0.0) {
            return None;
        }
        let s0 = (near - origin).dot(dir) / dd;
        let (s, uv, p) = newton_pin(
            |uv| self.eval_patch(patch, uv),
            origin,
            dir,
            uv,
            s0,
            tolerance,
        )?;
        Some((
            s,
            SurfacePoint {
                point: p.point,
                normal: p.normal,
                param: SurfaceParam::Patch { patch, uv },
            },
        ))
    }

    /// The point where the line `origin + s * dir` meets the surface near `guess`: Newton on
    /// `S(u, v) = origin + s dir` from the guess's parameter, or the exact line-face
    /// intersection for flat faces (`guess` must then be on the face, with its normal).
    /// `None` when Newton does not converge (the caller falls back to a ray cast and counts it).
    pub fn pin_to_line(
        &self,
        origin: DVec3,
        dir: DVec3,
        guess: &SurfacePoint,
    ) -> Option<(f64, SurfacePoint)> {
        let dd = dir.length_squared();
        if !(dd > 0.0) {
            return None;
        }
        match guess.param {
            SurfaceParam::Flat => {
                let den = guess.normal.dot(dir);
                if den == 0.0 {
                    return None;
                }
                let s = guess.normal.dot(guess.point - origin) / den;
                let point = origin + dir * s;
                let at = self.eval(SurfaceParam::Flat, point, guess.normal)?;
                s.is_finite().then_some((s, at))
            }
            SurfaceParam::Patch { patch, uv } => {
                let s0 = (guess.point - origin).dot(dir) / dd;
                let tol = PIN_RELATIVE_TOLERANCE * self.scale();
                let (s, uv, p) =
                    newton_pin(|uv| self.eval_patch(patch, uv), origin, dir, uv, s0, tol)?;
                Some((
                    s,
                    SurfacePoint {
                        point: p.point,
                        normal: p.normal,
                        param: SurfaceParam::Patch { patch, uv },
                    },
                ))
            }
        }
    }

    /// The surface's own triangulation in world space.
    pub fn tessellate(&self, resolution: [u32; 2]) -> Tessellation {
        let mut t = self.local.tessellate(resolution);
        for v in &mut t.vertices {
            *v = self.to_world(*v);
        }
        t
    }
}

/// Newton on `S(u, v) = origin + s dir` for `(u, v, s)` from `(uv, s)`, stopping when the
/// residual is below `tolerance` (a length). `None` when a step is singular or it does not
/// converge in [`PIN_MAX_STEPS`].
pub(crate) fn newton_pin(
    eval: impl Fn(DVec2) -> Option<PatchPoint>,
    origin: DVec3,
    dir: DVec3,
    mut uv: DVec2,
    mut s: f64,
    tolerance: f64,
) -> Option<(f64, DVec2, PatchPoint)> {
    for _ in 0..PIN_MAX_STEPS {
        let p = eval(uv)?;
        let residual = p.point - (origin + dir * s);
        if residual.length() <= tolerance {
            return Some((s, uv, p));
        }
        let step = solve3(p.du, p.dv, -dir, -residual)?;
        uv += DVec2::new(step.x, step.y);
        s += step.z;
    }
    let p = eval(uv)?;
    ((p.point - (origin + dir * s)).length() <= tolerance * PIN_ACCEPT_FACTOR).then_some((s, uv, p))
}

/// After [`PIN_MAX_STEPS`], a residual within this many tolerances is still accepted (Newton
/// stalls at rounding level on badly conditioned patches, e.g. near sphere poles).
pub const PIN_ACCEPT_FACTOR: f64 = 1e3;

/// The patch all points share, if they all lie on one.
fn common_patch<'a>(mut points: impl Iterator<Item = &'a SurfacePoint>) -> Option<u32> {
    let first = match points.next()?.param {
        SurfaceParam::Patch { patch, .. } => patch,
        SurfaceParam::Flat => return None,
    };
    points
        .all(|p| matches!(p.param, SurfaceParam::Patch { patch, .. } if patch == first))
        .then_some(first)
}

/// Triangulates a `nu x nv` cell grid over `[u0, u1] x [v0, v1]` of one patch with `eval`,
/// counter-clockwise as seen from `du x dv`; triangles that collapse (sphere poles) are dropped.
pub(crate) fn grid_patch(
    out: &mut Tessellation,
    patch: u32,
    u: [f64; 2],
    v: [f64; 2],
    resolution: [u32; 2],
    eval: impl Fn(DVec2) -> Option<PatchPoint>,
) {
    let (nu, nv) = (resolution[0].max(1), resolution[1].max(1));
    let base = out.vertices.len() as u32;
    for j in 0..=nv {
        for i in 0..=nu {
            let uv = DVec2::new(
                u[0] + (u[1] - u[0]) * i as f64 / nu as f64,
                v[0] + (v[1] - v[0]) * j as f64 / nv as f64,
            );
            let p = eval(uv).unwrap_or(PatchPoint {
                point: DVec3::ZERO,
                du: DVec3::ZERO,
                dv: DVec3::ZERO,
                normal: DVec3::Z,
            });
            out.vertices.push(SurfacePoint {
                point: p.point,
                normal: p.normal,
                param: SurfaceParam::Patch { patch, uv },
            });
        }
    }
    let id = |i: u32, j: u32| base + j * (nu + 1) + i;
    for j in 0..nv {
        for i in 0..nu {
            let (a, b, c, d) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            for tri in [[a, b, c], [a, c, d]] {
                let [p, q, r] = tri.map(|k| out.vertices[k as usize].point);
                if (q - p).cross(r - p).length_squared() > 0.0 {
                    out.triangles.push(tri);
                }
            }
        }
    }
}
