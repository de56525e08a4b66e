//! Parametric patches `S(u, v) = (x(u, v, t), y(u, v, t), z(u, v, t))` over `[u0, u1] x [v0, v1]`.
//!
//! There is no implicit equation, so `robust` ray casting finds a candidate on a fine
//! triangulation (a BVH over [`PARAMETRIC_CAST_REFINE`] times the tessellation resolution), then
//! polishes it onto the true patch by Newton on `S(u, v) = o + s d` from the candidate's
//! interpolated parameter. Partial derivatives are the expressions' symbolic derivatives.

use glam::{DVec2, DVec3};

use super::bvh::MeshBvh;
use super::implicit::IntersectMethod;
use super::mesh_io::TriangleMesh;
use super::{
    LocalSurface, PatchPoint, RayHit, SurfaceParam, SurfacePoint, Tessellation, grid_patch,
    newton_pin,
};
use crate::geom::{Aabb, Ray};
use crate::math::expr::{Expr, ExprSet};

/// The ray-casting triangulation is this many times finer (per axis) than the resolution.
pub const PARAMETRIC_CAST_REFINE: u32 = 2;
/// Newton polish of a parametric hit stops at this fraction of the patch's size.
pub const PARAMETRIC_POLISH_RELATIVE: f64 = 1e-13;

/// A polished hit counts as on the patch within this fraction of the parameter ranges.
pub const DOMAIN_SLACK: f64 = 1e-9;

/// A parametric patch at a fixed time `t`; each expression takes `u, v, t`.
#[derive(Debug)]
pub struct Parametric {
    /// `x, y, z`, their `u` derivatives, their `v` derivatives, in one program.
    program: ExprSet,
    t: f64,
    u: [f64; 2],
    v: [f64; 2],
    cast_params: Vec<DVec2>,
    cast_mesh: TriangleMesh,
    bvh: MeshBvh,
    bounds: Aabb,
}

impl Parametric {
    /// The patch `S(u, v) = xyz(u, v, t)` over `u` x `v` at time `t`, with the symbolic `u` and `v`
    /// derivatives compiled into one program; the ray-casting triangulation is
    /// `PARAMETRIC_CAST_REFINE` times finer than `resolution`.
    pub fn new(
        xyz: [&Expr; 3],
        t: f64,
        u: [f64; 2],
        v: [f64; 2],
        resolution: [u32; 2],
    ) -> Parametric {
        let du = xyz.map(|e| e.derivative(0));
        let dv = xyz.map(|e| e.derivative(1));
        let all: Vec<Expr> = xyz
            .iter()
            .map(|e| (*e).clone())
            .chain(du)
            .chain(dv)
            .collect();
        let mut p = Parametric {
            program: ExprSet::new(&all),
            t,
            u,
            v,
            cast_params: Vec::new(),
            cast_mesh: TriangleMesh::default(),
            bvh: MeshBvh::build(&TriangleMesh::default()),
            bounds: Aabb::EMPTY,
        };
        let res = resolution.map(|r| (r * PARAMETRIC_CAST_REFINE).max(8));
        let tess = p.tessellate(res);
        p.cast_params = tess
            .vertices
            .iter()
            .map(|v| match v.param {
                SurfaceParam::Patch { uv, .. } => uv,
                SurfaceParam::Flat => DVec2::ZERO,
            })
            .collect();
        p.cast_mesh = TriangleMesh {
            positions: tess.vertices.iter().map(|v| v.point).collect(),
            triangles: tess.triangles.clone(),
            normals: None,
            ..TriangleMesh::default()
        };
        p.bvh = MeshBvh::build(&p.cast_mesh);
        // The fine triangulation's box, grown by a few per cent for the bulge between vertices.
        let b = Aabb::from_points(p.cast_mesh.positions.iter());
        p.bounds = b.expanded(0.02 * b.diagonal());
        p
    }
}

impl LocalSurface for Parametric {
    fn kind(&self) -> &'static str {
        "parametric"
    }
    fn local_bounds(&self) -> Aabb {
        self.bounds
    }
    fn supports(&self, method: IntersectMethod) -> bool {
        method == IntersectMethod::Robust
    }
    fn cast_local_ray(
        &self,
        ray: &Ray,
        range: (f64, f64),
        _method: IntersectMethod,
    ) -> Option<RayHit> {
        let hit = self.bvh.cast_ray(ray.origin, ray.dir, range.0, range.1)?;
        let [a, b, c] =
            self.cast_mesh.triangles[hit.triangle as usize].map(|k| self.cast_params[k as usize]);
        let guess = a * (1.0 - hit.u - hit.v) + b * hit.u + c * hit.v;
        let tol = PARAMETRIC_POLISH_RELATIVE * self.bounds.diagonal();
        let (t, uv, p) = newton_pin(
            |uv| self.eval_patch(0, uv),
            ray.origin,
            ray.dir,
            guess,
            hit.t,
            tol,
        )?;
        // Newton may run off the patch onto the expressions' continuation beyond it.
        let slack = DOMAIN_SLACK * DVec2::new(self.u[1] - self.u[0], self.v[1] - self.v[0]);
        let inside = uv.x >= self.u[0] - slack.x
            && uv.x <= self.u[1] + slack.x
            && uv.y >= self.v[0] - slack.y
            && uv.y <= self.v[1] + slack.y;
        (inside && t > range.0 && t < range.1).then_some(RayHit {
            t,
            at: SurfacePoint {
                point: p.point,
                normal: p.normal,
                param: SurfaceParam::Patch { patch: 0, uv },
            },
        })
    }
    fn eval_patch(&self, _patch: u32, uv: DVec2) -> Option<PatchPoint> {
        let mut o = [0.0; 9];
        self.program.eval_into(&[uv.x, uv.y, self.t], &mut o);
        let point = DVec3::new(o[0], o[1], o[2]);
        let du = DVec3::new(o[3], o[4], o[5]);
        let dv = DVec3::new(o[6], o[7], o[8]);
        if !(point.is_finite() && du.is_finite() && dv.is_finite()) {
            return None;
        }
        let normal = du.cross(dv).try_normalize().unwrap_or(DVec3::Z);
        Some(PatchPoint {
            point,
            du,
            dv,
            normal,
        })
    }
    fn tessellate(&self, resolution: [u32; 2]) -> Tessellation {
        let mut t = Tessellation::default();
        grid_patch(&mut t, 0, self.u, self.v, resolution, |uv| {
            self.eval_patch(0, uv)
        });
        t
    }
}
