//! The mirror as the reflection bake sees it: charts in which its points, true normals and the
//! exact reflection map are smooth functions of two parameters.
//!
//! - Analytic kinds: a chart is one smooth patch `S_k(u, v)` with its analytic normal
//!   ([`PosedSurface::eval_patch`]).
//! - Meshes: a chart is one face of the mesh, parametrised by barycentric coordinates
//!   `(b1, b2)`: `P = p0 + b1 (p1 - p0) + b2 (p2 - p0)`, with the Phong normal
//!   `N = normalize((1 - b1 - b2) n0 + b1 n1 + b2 n2)` from the face's corner normals. Where the
//!   file gives normals they are the corner normals (its split vertices make its creases). Where
//!   it does not, a corner's normal is the angle-weighted average of the normals of the faces
//!   around its vertex that lie within [`CREASE_DEGREES`] of the corner's own face: a smooth mesh
//!   (an icosphere) reflects smoothly, while a cube's faces stay flat mirrors with sharp creases.
//!
//! A working triangle of the bake lies inside one chart, so its corners, the points between them
//! and their normals all come from that chart's parameters.

use glam::{DVec2, DVec3};
use rustc_hash::FxHashMap as HashMap;

use crate::surface::{PosedSurface, SurfaceParam, SurfacePoint, Tessellation};

/// Faces whose normals differ by more than this many degrees meet at a crease (for meshes without
/// normals of their own).
pub const CREASE_DEGREES: f64 = 45.0;
/// Vertex normals within this of the angle-weighted average of their faces' normals were
/// computed by the loader (the file had none), so creases are to be found.
pub const COMPUTED_NORMAL_TOLERANCE: f64 = 1e-9;

/// A planar mirror: every tessellation vertex within this fraction of the mirror's size of one
/// plane, with normals within this (radians) of the plane's normal.
pub const PLANAR_RELATIVE: f64 = 1e-12;

/// Which chart a working triangle lives in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Chart {
    /// Patch `k` of an analytic kind, parameter `(u, v)`.
    Patch(u32),
    /// Face `f` of the mesh (index into the root tessellation's triangles), parameter `(b1, b2)`.
    Face(u32),
}

/// A point of the mirror with its true unit normal (on the mirror's outer side).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MirrorPoint {
    /// The point (world metres).
    pub point: DVec3,
    /// The true unit normal there (interpolated, crease-aware, for meshes).
    pub normal: DVec3,
}

/// The mirror with its root tessellation.
pub struct Mirror<'a> {
    /// The mirror surface, posed at this instant.
    pub surface: &'a PosedSurface,
    /// The root tessellation: its triangles are the starting working triangles, each in one chart.
    pub tess: Tessellation,
    /// Per root triangle of a mesh: the corners' normals (creases kept); empty for patches.
    corner_normals: Vec<[DVec3; 3]>,
    /// `Some((point, unit normal))` when the whole mirror lies in one plane.
    pub planar: Option<(DVec3, DVec3)>,
    /// The mirror's size (bounding-box diagonal), for scale-aware tolerances.
    pub scale: f64,
}

impl<'a> Mirror<'a> {
    /// The mirror with its root tessellation at `resolution` (meshes keep their faces), the
    /// crease-aware corner normals of a mesh, and whether it is planar.
    pub fn new(surface: &'a PosedSurface, resolution: [u32; 2]) -> Mirror<'a> {
        let tess = surface.tessellate(resolution);
        let is_mesh = tess
            .vertices
            .iter()
            .any(|v| matches!(v.param, SurfaceParam::Flat));
        let corner_normals = if is_mesh {
            crease_normals(&tess)
        } else {
            Vec::new()
        };
        let scale = surface.scale();
        let planar = planar_of(&tess, scale);
        Mirror {
            surface,
            tess,
            corner_normals,
            planar,
            scale,
        }
    }

    /// The chart of root triangle `root`.
    pub fn chart(&self, root: u32) -> Chart {
        let t = self.tess.triangles[root as usize];
        match self.tess.vertices[t[0] as usize].param {
            SurfaceParam::Patch { patch, .. } => Chart::Patch(patch),
            SurfaceParam::Flat => Chart::Face(root),
        }
    }

    /// The parameter of a mirror point in `chart` (its patch parameter, or its barycentric
    /// coordinates in the face).
    pub fn param_in(&self, chart: Chart, at: &SurfacePoint) -> DVec2 {
        match (chart, at.param) {
            (Chart::Patch(_), SurfaceParam::Patch { uv, .. }) => uv,
            (Chart::Face(f), _) => {
                let [p0, p1, p2] = self.face_points(f);
                let (e1, e2, d) = (p1 - p0, p2 - p0, at.point - p0);
                let (g11, g12, g22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
                let det = g11 * g22 - g12 * g12;
                let (r1, r2) = (d.dot(e1), d.dot(e2));
                let b = DVec2::new(g22 * r1 - g12 * r2, g11 * r2 - g12 * r1) / det;
                if b.is_finite() { b } else { DVec2::ZERO }
            }
            (Chart::Patch(_), SurfaceParam::Flat) => DVec2::ZERO,
        }
    }

    fn face_points(&self, f: u32) -> [DVec3; 3] {
        self.tess.triangles[f as usize].map(|k| self.tess.vertices[k as usize].point)
    }

    /// The mirror point at parameter `p` of `chart`; `None` outside a patch's domain.
    pub fn eval(&self, chart: Chart, p: DVec2) -> Option<MirrorPoint> {
        match chart {
            Chart::Patch(k) => {
                let e = self.surface.eval_patch(k, p)?;
                Some(MirrorPoint {
                    point: e.point,
                    normal: e.normal,
                })
            }
            Chart::Face(f) => {
                let [p0, p1, p2] = self.face_points(f);
                let [n0, n1, n2] = self.corner_normals[f as usize];
                let w0 = 1.0 - p.x - p.y;
                let normal = (n0 * w0 + n1 * p.x + n2 * p.y).try_normalize()?;
                Some(MirrorPoint {
                    point: p0 + (p1 - p0) * p.x + (p2 - p0) * p.y,
                    normal,
                })
            }
        }
    }

    /// The surface point (with its parameter, as the bake writes it) at `p` of `chart`.
    pub fn surface_point(&self, chart: Chart, p: DVec2, m: &MirrorPoint) -> SurfacePoint {
        SurfacePoint {
            point: m.point,
            normal: m.normal,
            param: match chart {
                Chart::Patch(patch) => SurfaceParam::Patch { patch, uv: p },
                Chart::Face(_) => SurfaceParam::Flat,
            },
        }
    }

    /// `(dP/dp1 x dP/dp2) . n > 0`: whether the chart's parameter orientation agrees with the
    /// normal at `p` (+1, -1, or 0 where degenerate).
    pub fn chart_orientation(&self, chart: Chart, p: DVec2) -> f64 {
        match chart {
            Chart::Patch(k) => self
                .surface
                .eval_patch(k, p)
                .map_or(0.0, |e| sign(e.du.cross(e.dv).dot(e.normal))),
            Chart::Face(f) => {
                let [p0, p1, p2] = self.face_points(f);
                let n = self.eval(chart, p).map_or(DVec3::ZERO, |m| m.normal);
                sign((p1 - p0).cross(p2 - p0).dot(n))
            }
        }
    }
}

/// `-1`, `0` or `1`; `0` for NaN.
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

fn planar_of(t: &Tessellation, scale: f64) -> Option<(DVec3, DVec3)> {
    let first = t.vertices.first()?;
    let n = first.normal.try_normalize()?;
    let flat = t.vertices.iter().all(|v| {
        (v.point - first.point).dot(n).abs() <= PLANAR_RELATIVE * scale
            && (v.normal - n).length() <= PLANAR_RELATIVE.sqrt()
    });
    flat.then_some((first.point, n))
}

/// Corner normals per face, keeping creases (see the module docs).
fn crease_normals(t: &Tessellation) -> Vec<[DVec3; 3]> {
    let p = |k: u32| t.vertices[k as usize].point;
    let face_normal: Vec<DVec3> = t
        .triangles
        .iter()
        .map(|tri| {
            (p(tri[1]) - p(tri[0]))
                .cross(p(tri[2]) - p(tri[0]))
                .normalize_or_zero()
        })
        .collect();
    let mut around: HashMap<u32, Vec<(u32, usize)>> = HashMap::default();
    for (f, tri) in t.triangles.iter().enumerate() {
        for (c, &k) in tri.iter().enumerate() {
            around.entry(k).or_default().push((f as u32, c));
        }
    }
    let cos_crease = CREASE_DEGREES.to_radians().cos();
    let angle = |f: usize, c: usize| {
        let tri = t.triangles[f];
        let (a, b) = (
            p(tri[(c + 1) % 3]) - p(tri[c]),
            p(tri[(c + 2) % 3]) - p(tri[c]),
        );
        let w = a.angle_between(b);
        if w.is_finite() { w } else { 0.0 }
    };
    let weighted = |k: u32, keep: &dyn Fn(DVec3) -> bool| {
        let mut acc = DVec3::ZERO;
        for &(g, gc) in &around[&k] {
            let ng = face_normal[g as usize];
            if keep(ng) {
                acc += ng * angle(g as usize, gc);
            }
        }
        acc
    };
    // the loader's own angle-weighted normals mean the file gave none
    let computed = t.vertices.iter().enumerate().all(|(k, v)| {
        around.get(&(k as u32)).is_none_or(|_| {
            let n = weighted(k as u32, &|_| true).normalize_or_zero();
            (n - v.normal).length() <= COMPUTED_NORMAL_TOLERANCE
        })
    });
    t.triangles
        .iter()
        .enumerate()
        .map(|(f, tri)| {
            let nf = face_normal[f];
            [0, 1, 2].map(|c| {
                let vn = t.vertices[tri[c] as usize].normal;
                if !computed || nf == DVec3::ZERO {
                    return vn;
                }
                weighted(tri[c], &|ng: DVec3| ng.dot(nf) >= cos_crease).normalize_or(nf)
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Similarity;
    use crate::surface::MeshSurface;
    use crate::surface::mesh_io::TriangleMesh;

    #[test]
    fn a_cube_keeps_its_creases_and_a_face_point_is_on_the_face() {
        // A unit cube with shared corners: smoothed vertex normals point along the diagonals.
        let positions: Vec<DVec3> = (0..8)
            .map(|i| DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
            .collect();
        let quads = [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ];
        let triangles: Vec<[u32; 3]> = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        let mesh = TriangleMesh {
            positions,
            normals: None,
            triangles,
            ..TriangleMesh::default()
        };
        let s = PosedSurface::new(
            "cube",
            Box::new(MeshSurface::new(mesh)),
            Similarity::IDENTITY,
        );
        let m = Mirror::new(&s, [1, 1]);
        assert!(m.planar.is_none());
        for f in 0..m.tess.triangles.len() as u32 {
            let [p0, p1, p2] = m.face_points(f);
            let nf = (p1 - p0).cross(p2 - p0).normalize();
            let q = m.eval(Chart::Face(f), DVec2::new(0.3, 0.2)).unwrap();
            assert!(
                (q.normal - nf).length() < 1e-12,
                "face {f}: normal {} vs face {nf}",
                q.normal
            );
            let at = m.surface_point(Chart::Face(f), DVec2::new(0.3, 0.2), &q);
            let back = m.param_in(Chart::Face(f), &at);
            assert!((back - DVec2::new(0.3, 0.2)).length() < 1e-14, "{back}");
        }
    }
}
