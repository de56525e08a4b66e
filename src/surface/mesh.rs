//! A triangle mesh as a surface: flat faces, a BVH for ray casts, vertex normals for shading.
//!
//! Points on a face are exactly on the surface, so the flat triangles a bake writes need no
//! pinning; normals are the file's own where it has them, else angle-weighted averages of the
//! adjacent faces' normals (creases then come from the file's split vertices).

use glam::{DVec2, DVec3};

use super::bvh::{MeshBvh, PACKET};
use super::implicit::IntersectMethod;
use super::mesh_io::TriangleMesh;
use super::{LocalSurface, PatchPoint, RayHit, SurfaceParam, SurfacePoint, Tessellation};
use crate::geom::{Aabb, Ray};

/// A loaded triangle mesh as a [`LocalSurface`]: its faces are its patches' flat pieces
/// ([`SurfaceParam::Flat`]), ray casts go through a [`MeshBvh`], and vertex normals are the file's
/// own or angle-weighted.
#[derive(Debug)]
pub struct MeshSurface {
    mesh: TriangleMesh,
    normals: Vec<DVec3>,
    bvh: MeshBvh,
    bounds: Aabb,
}

impl MeshSurface {
    /// Takes the mesh over: keeps the file's normals where there is one per vertex (normalised),
    /// else computes angle-weighted ones, and builds the BVH.
    pub fn new(mesh: TriangleMesh) -> MeshSurface {
        let normals = match &mesh.normals {
            Some(n) if n.len() == mesh.positions.len() => {
                n.iter().map(|v| v.normalize_or(DVec3::Z)).collect()
            }
            _ => angle_weighted_normals(&mesh.positions, &mesh.triangles),
        };
        let bvh = MeshBvh::build(&mesh);
        let bounds = Aabb::from_points(mesh.positions.iter());
        MeshSurface {
            mesh,
            normals,
            bvh,
            bounds,
        }
    }

    /// Number of triangles (faces) of the mesh.
    pub fn triangle_count(&self) -> usize {
        self.mesh.triangles.len()
    }
}

/// Vertex normals as the average of the adjacent faces' normals, each weighted by the face's
/// angle at the vertex (Thürmer & Wüthrich), so the result does not depend on how a face is split.
pub fn angle_weighted_normals(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<DVec3> {
    let mut acc = vec![DVec3::ZERO; positions.len()];
    for tri in triangles {
        let p = tri.map(|k| positions[k as usize]);
        let Some(n) = (p[1] - p[0]).cross(p[2] - p[0]).try_normalize() else {
            continue;
        };
        for c in 0..3 {
            let (a, b) = (p[(c + 1) % 3] - p[c], p[(c + 2) % 3] - p[c]);
            let angle = a.angle_between(b);
            if angle.is_finite() {
                acc[tri[c] as usize] += n * angle;
            }
        }
    }
    acc.into_iter().map(|n| n.normalize_or(DVec3::Z)).collect()
}

impl LocalSurface for MeshSurface {
    fn kind(&self) -> &'static str {
        "mesh"
    }
    fn local_bounds(&self) -> Aabb {
        self.bounds
    }
    fn supports(&self, method: IntersectMethod) -> bool {
        matches!(method, IntersectMethod::Exact | IntersectMethod::Robust)
    }
    fn cast_local_ray(
        &self,
        ray: &Ray,
        range: (f64, f64),
        _method: IntersectMethod,
    ) -> Option<RayHit> {
        let hit = self.bvh.cast_ray(ray.origin, ray.dir, range.0, range.1)?;
        let [a, b, c] = self.mesh.triangles[hit.triangle as usize].map(|k| k as usize);
        let w = DVec3::new(1.0 - hit.u - hit.v, hit.u, hit.v);
        let p = &self.mesh.positions;
        let point = p[a] * w.x + p[b] * w.y + p[c] * w.z;
        let n = &self.normals;
        let face = (p[b] - p[a]).cross(p[c] - p[a]).normalize_or(DVec3::Z);
        let normal = (n[a] * w.x + n[b] * w.y + n[c] * w.z).normalize_or(face);
        Some(RayHit {
            t: hit.t,
            at: SurfacePoint {
                point,
                normal,
                param: SurfaceParam::Flat,
            },
        })
    }
    /// The rays in packets of [`PACKET`] through [`MeshBvh::occluded_packet`] (the answers of
    /// [`MeshBvh::occluded`], which are `cast_ray`'s hit or miss).
    fn occluded_local(
        &self,
        rays: &[(Ray, (f64, f64))],
        _method: IntersectMethod,
        out: &mut [bool],
    ) {
        for (rays, out) in rays.chunks(PACKET).zip(out.chunks_mut(PACKET)) {
            let mut packet = [(DVec3::ZERO, DVec3::ZERO, 0.0, 0.0); PACKET];
            for (p, (ray, range)) in packet.iter_mut().zip(rays) {
                *p = (ray.origin, ray.dir, range.0, range.1);
            }
            self.bvh.occluded_packet(&packet[..rays.len()], out);
        }
    }
    fn eval_patch(&self, _patch: u32, _uv: DVec2) -> Option<PatchPoint> {
        None
    }
    fn tessellate(&self, _resolution: [u32; 2]) -> Tessellation {
        Tessellation {
            vertices: self
                .mesh
                .positions
                .iter()
                .zip(&self.normals)
                .map(|(p, n)| SurfacePoint {
                    point: *p,
                    normal: *n,
                    param: SurfaceParam::Flat,
                })
                .collect(),
            triangles: self.mesh.triangles.clone(),
        }
    }
}
