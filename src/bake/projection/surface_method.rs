//! The surface method (the thesis's method B): the surface's own triangles (a mesh's kept as
//! they are) projected from the lamp into the slide and clipped exactly.
//!
//! For each working triangle: clip against the slide plane (only points beyond it can be lit),
//! project, clip against the slide rectangle (Sutherland-Hodgman; crossings in closed form,
//! [`crate::bake::clip`]), and, with shadows, cut the polygon where the lamp's view of the surface
//! is blocked (by bisection along each edge whose ends differ). New points are placed on the
//! flat triangle and then pinned onto the true surface along the lamp's ray, so their UVs stay
//! exactly on the clip lines. Crossings on a working edge are computed from that edge's own
//! endpoints in a fixed order, so the two triangles sharing it make the same point.
//!
//! Each working vertex is projected and classified once. Most triangles need none of this: wholly
//! behind the slide plane, wholly outside a rectangle line, or inside and lit or unlit throughout
//! (`SurfaceWork::trivial`), their pieces (none, or the triangle itself) come straight from their
//! vertices, with no allocation, and are remade at assembly rather than kept.

use std::hash::{Hash, Hasher};
use std::sync::atomic::{AtomicU64, Ordering};

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::assemble::{Piece, VertexKey};
use super::{ProjectionInput, Refined, SAME_POINT_RELATIVE, Working, refine_working, stream};
use crate::bake::clip::{RECTANGLE, beyond_slide, plane_crossing};
use crate::bake::error::UvVertex;
use crate::bake::refine::{EdgeKey, RefineLimits, edge_key};
use crate::bake::{BakeStats, BakedMesh};
use crate::geom::Ray;
use crate::surface::PosedSingleHit;
use crate::surface::SurfacePoint;

/// Bisection steps when searching the light/shadow border along an edge (2^-48 of the edge).
pub const SHADOW_BISECTIONS: u32 = 48;

/// A working vertex, projected once: what every triangle around it reads.
#[derive(Clone, Copy, Debug)]
pub(super) struct WorkVertex {
    pub(super) at: SurfacePoint,
    pub(super) lit: bool,
    /// Its slide UV (`None` where the lamp's ray to it does not meet the slide plane).
    pub(super) uv: Option<DVec2>,
    /// On the lamp's side of the slide plane (cannot be lit).
    pub(super) behind: bool,
    /// The slide rectangle's lines ([`RECTANGLE`], bit `i` for line `i`) its UV (zero without
    /// one) is outside of.
    pub(super) outside: u8,
}

/// Working vertices whose shadow rays are cast as one batch (neighbours in the tessellation's
/// order, so their rays from the lamp are coherent).
const SHADOW_BATCH: usize = 64;

/// What deciding whether the lamp sees a point takes.
enum LitQuery {
    /// Known without a ray (behind the slide plane; or no shadows to trace).
    Known(bool),
    /// Lit exactly when this ray meets the surface nowhere in this `t` range.
    Ray(Ray, (f64, f64)),
}

/// Where a polygon vertex lies, to recognise polygon edges that are part of a working edge.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Support {
    Vertex(u32),
    Edge(EdgeKey),
    Inner,
}

#[derive(Clone, Copy, Debug)]
struct PolyVertex {
    key: VertexKey,
    support: Support,
    at: SurfacePoint,
    uv: DVec2,
    lit: bool,
}

use crate::bake::clip::snap_to_rectangle as snap_to_slide;

/// The working mesh of a surface-method bake: the tessellation's vertices, each projected and
/// classified once, and how to make any working triangle's pieces.
pub(super) struct SurfaceWork<'a, 'b> {
    pub(super) input: &'a ProjectionInput<'b>,
    pub(super) verts: Vec<WorkVertex>,
    scale: f64,
    /// Shadow rays cast (from any thread).
    rays: AtomicU64,
    /// Proven: every ray from the lamp meets the surface at most once (no shadows to trace).
    single_hit: Option<PosedSingleHit>,
}

fn derived(parts: impl Hash) -> VertexKey {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    parts.hash(&mut h);
    VertexKey::Derived(h.finish())
}

impl<'a, 'b> SurfaceWork<'a, 'b> {
    /// The working mesh over the surface's tessellated `vertices`, each lit and projected.
    pub(super) fn new(input: &'a ProjectionInput<'b>, vertices: Vec<SurfacePoint>) -> Self {
        let mut work = SurfaceWork {
            input,
            verts: Vec::new(),
            scale: input.surface.scale(),
            rays: AtomicU64::new(0),
            single_hit: if input.shadows {
                input
                    .surface
                    .single_hit_from(input.light, &input.frame.corners())
            } else {
                None
            },
        };
        if !input.shadows || work.single_hit.is_some() {
            work.verts = vertices
                .into_par_iter()
                .map(|at| work.work_vertex(at))
                .collect();
            return work;
        }
        // the shadow rays in batches of neighbouring vertices (coherent rays from the lamp)
        let mut verts: Vec<WorkVertex> = vertices
            .into_par_iter()
            .map(|at| work.vertex_lit(at, false))
            .collect();
        verts
            .par_chunks_mut(SHADOW_BATCH)
            .for_each(|batch| work.light_batch(batch));
        work.verts = verts;
        work
    }

    /// Sets `lit` of each vertex of `batch`, its shadow rays cast as one batch.
    fn light_batch(&self, batch: &mut [WorkVertex]) {
        let mut rays = Vec::with_capacity(batch.len());
        let mut slot = Vec::with_capacity(batch.len());
        for (i, v) in batch.iter_mut().enumerate() {
            match self.lit_query(v.at.point) {
                LitQuery::Known(lit) => v.lit = lit,
                LitQuery::Ray(ray, range) => {
                    rays.push((ray, range));
                    slot.push(i);
                }
            }
        }
        let mut blocked = vec![false; rays.len()];
        self.input
            .surface
            .occluded_batch(&rays, self.input.intersect, &mut blocked);
        for (i, b) in slot.into_iter().zip(blocked) {
            batch[i].lit = !b;
        }
    }

    /// The working vertex at `at`: lit, projected and classified once.
    fn work_vertex(&self, at: SurfacePoint) -> WorkVertex {
        self.vertex_lit(at, self.lit(at.point))
    }

    /// The working vertex at `at`, projected and classified, lit as `lit` says.
    fn vertex_lit(&self, at: SurfacePoint, lit: bool) -> WorkVertex {
        let input = self.input;
        let uv = input.frame.project(input.light, at.point).map(|(uv, _)| uv);
        let shown = uv.unwrap_or(DVec2::ZERO);
        WorkVertex {
            at,
            lit,
            uv,
            behind: beyond_slide(&input.frame, input.light, at.point) < 0.0,
            outside: RECTANGLE
                .iter()
                .enumerate()
                .filter(|(_, line)| !line.inside(shown))
                .fold(0, |m, (i, _)| m | 1 << i),
        }
    }

    /// Working triangle `tri`'s pieces need no clipping: it lies wholly behind the slide plane;
    /// or wholly beyond it and outside the first rectangle line that any corner is outside of
    /// (clipping would keep nothing); or beyond it inside the rectangle and lit or unlit
    /// throughout. Its pieces (none, or the triangle itself) are then made from its vertices
    /// at no cost.
    pub(super) fn trivial(&self, tri: [u32; 3]) -> bool {
        let v = tri.map(|k| &self.verts[k as usize]);
        if v.iter().all(|v| v.behind) {
            return true;
        }
        if v.iter().any(|v| v.behind) {
            return false;
        }
        let any = v[0].outside | v[1].outside | v[2].outside;
        if any != 0 {
            let first = any & any.wrapping_neg();
            return v.iter().all(|v| v.outside & first != 0);
        }
        v.iter().all(|v| v.lit) || v.iter().all(|v| !v.lit)
    }

    /// Whether the lamp sees `p` (beyond the slide plane, not hidden by the surface).
    fn lit(&self, p: DVec3) -> bool {
        match self.lit_query(p) {
            LitQuery::Known(lit) => lit,
            LitQuery::Ray(ray, range) => self
                .input
                .surface
                .cast_ray(&ray, range, self.input.intersect)
                .is_none(),
        }
    }

    /// What deciding whether the lamp sees `p` takes (a shadow ray is counted when asked for).
    fn lit_query(&self, p: DVec3) -> LitQuery {
        let input = self.input;
        if beyond_slide(&input.frame, input.light, p) < 0.0 {
            return LitQuery::Known(false);
        }
        if !input.shadows || self.single_hit.is_some() {
            // nothing to shadow, or proven that nothing can (the lamp sees the whole surface)
            return LitQuery::Known(true);
        }
        self.rays.fetch_add(1, Ordering::Relaxed);
        let ray = Ray::through(input.light, p);
        let Some((_, s_slide)) = input.frame.project(input.light, p) else {
            return LitQuery::Known(false);
        };
        let len = (p - input.light).length();
        let margin = SAME_POINT_RELATIVE * self.scale / len.max(f64::MIN_POSITIVE);
        LitQuery::Ray(ray, (s_slide, 1.0 - margin.max(1e-12)))
    }

    fn vertex(&self, k: u32) -> PolyVertex {
        let v = self.verts[k as usize];
        PolyVertex {
            key: VertexKey::Work(k),
            support: Support::Vertex(k),
            at: v.at,
            uv: v.uv.unwrap_or(DVec2::ZERO),
            lit: v.lit,
        }
    }

    /// Appends working triangle `tri`'s pieces to `out`; returns whether a border crosses it.
    fn pieces_into(&self, tri: [u32; 3], out: &mut Vec<Piece>) -> bool {
        if !self.trivial(tri) {
            let (pieces, border) = self.pieces_of(tri);
            out.extend(pieces);
            return border;
        }
        let v = tri.map(|k| &self.verts[k as usize]);
        let inside = v.iter().all(|v| !v.behind && v.outside == 0);
        if inside && v.iter().all(|v| v.lit) {
            out.push([0, 1, 2].map(|i| {
                (
                    VertexKey::Work(tri[i]),
                    UvVertex {
                        at: v[i].at,
                        uv: snap_to_slide(v[i].uv.unwrap_or(DVec2::ZERO)),
                    },
                )
            }));
        }
        false
    }

    /// The working edge a polygon edge lies on, if any.
    fn shared_edge(&self, tri: [u32; 3], a: &PolyVertex, b: &PolyVertex) -> Option<EdgeKey> {
        let on = |s: Support, e: EdgeKey| match s {
            Support::Vertex(v) => v == e.0 || v == e.1,
            Support::Edge(k) => k == e,
            Support::Inner => false,
        };
        [
            edge_key(tri[0], tri[1]),
            edge_key(tri[1], tri[2]),
            edge_key(tri[2], tri[0]),
        ]
        .into_iter()
        .find(|&e| on(a.support, e) && on(b.support, e))
    }

    /// The segment a crossing on polygon edge `a -> b` is computed on: the working edge's own
    /// endpoints when the polygon edge is part of one (fixed order), else `a -> b` itself.
    fn segment(
        &self,
        tri: [u32; 3],
        a: &PolyVertex,
        b: &PolyVertex,
    ) -> (SurfacePoint, SurfacePoint, Support, Option<EdgeKey>) {
        match self.shared_edge(tri, a, b) {
            Some(e) => (
                self.verts[e.0 as usize].at,
                self.verts[e.1 as usize].at,
                Support::Edge(e),
                Some(e),
            ),
            None => (a.at, b.at, Support::Inner, None),
        }
    }

    /// A new polygon vertex at parameter `l` of segment `p -> q`, pinned onto the true surface
    /// along the lamp's ray (or along `pin_dir` when given), with its UV.
    fn make(
        &self,
        p: &SurfacePoint,
        q: &SurfacePoint,
        l: f64,
        key: VertexKey,
        support: Support,
        pin_dir: Option<DVec3>,
    ) -> PolyVertex {
        let input = self.input;
        let guess = input.surface.blend(&[(p, 1.0 - l), (q, l)]);
        let flat = p.point + (q.point - p.point) * l;
        let flat_guess = SurfacePoint {
            point: flat,
            ..guess
        };
        let (origin, dir) = match pin_dir {
            Some(d) => (flat, d),
            None => (input.light, flat - input.light),
        };
        let at = input
            .surface
            .pin_to_line(origin, dir, &flat_guess)
            .map(|(_, at)| at)
            .unwrap_or(flat_guess);
        let uv = input
            .frame
            .project(input.light, at.point)
            .map_or(DVec2::ZERO, |(uv, _)| uv);
        PolyVertex {
            key,
            support,
            at,
            uv,
            lit: self.lit(at.point),
        }
    }

    fn pieces_of(&self, tri: [u32; 3]) -> (Vec<Piece>, bool) {
        let input = self.input;
        let mut poly: Vec<PolyVertex> = tri.iter().map(|&k| self.vertex(k)).collect();
        // 1. Beyond the slide plane.
        let h = |v: &PolyVertex| beyond_slide(&input.frame, input.light, v.at.point);
        if poly.iter().all(|v| h(v) < 0.0) {
            return (Vec::new(), false);
        }
        if poly.iter().any(|v| h(v) < 0.0) {
            poly = self.clip(
                tri,
                &poly,
                |v| h(v) >= 0.0,
                |s: &Self, p: &SurfacePoint, q: &SurfacePoint| {
                    let _ = s;
                    plane_crossing(&input.frame, input.light, p.point, q.point)
                },
                4,
                true,
            );
        }
        // 2. The slide rectangle.
        for (i, line) in RECTANGLE.iter().enumerate() {
            if poly.len() < 3 {
                return (Vec::new(), false);
            }
            if poly.iter().all(|v| line.inside(v.uv)) {
                continue;
            }
            poly = self.clip(
                tri,
                &poly,
                |v| line.inside(v.uv),
                |s: &Self, p: &SurfacePoint, q: &SurfacePoint| {
                    line.crossing(&s.input.frame, s.input.light, p.point, q.point)
                },
                i as u8,
                false,
            );
        }
        if poly.len() < 3 {
            return (Vec::new(), false);
        }
        // 3. Light and shadow: walk the boundary, cutting at each change.
        let mut border = false;
        let arcs: Vec<Vec<PolyVertex>> = if poly.iter().all(|v| v.lit) {
            vec![poly]
        } else if poly.iter().all(|v| !v.lit) {
            return (Vec::new(), false);
        } else {
            border = true;
            let mut arcs: Vec<Vec<PolyVertex>> = vec![Vec::new()];
            let n = poly.len();
            for i in 0..n {
                let (a, b) = (&poly[i], &poly[(i + 1) % n]);
                if a.lit {
                    arcs.last_mut().unwrap().push(*a);
                }
                if a.lit != b.lit {
                    let cut = self.shadow_border(tri, a, b);
                    if a.lit {
                        arcs.last_mut().unwrap().push(cut);
                        arcs.push(Vec::new());
                    } else {
                        arcs.last_mut().unwrap().push(cut);
                    }
                }
            }
            let last = arcs.pop().unwrap();
            arcs[0].splice(0..0, last);
            arcs
        };
        let mut out = Vec::new();
        for arc in arcs {
            for i in 1..arc.len().saturating_sub(1) {
                let v = [arc[0], arc[i], arc[i + 1]];
                out.push(v.map(|p| {
                    (
                        p.key,
                        UvVertex {
                            at: p.at,
                            uv: snap_to_slide(p.uv),
                        },
                    )
                }));
            }
        }
        (out, border)
    }

    /// One Sutherland-Hodgman pass keeping the vertices where `inside` holds.
    #[allow(clippy::too_many_arguments)]
    fn clip(
        &self,
        tri: [u32; 3],
        poly: &[PolyVertex],
        inside: impl Fn(&PolyVertex) -> bool,
        crossing: impl Fn(&Self, &SurfacePoint, &SurfacePoint) -> Option<f64>,
        line_id: u8,
        plane: bool,
    ) -> Vec<PolyVertex> {
        let n = poly.len();
        let mut out = Vec::with_capacity(n + 2);
        for i in 0..n {
            let (a, b) = (&poly[i], &poly[(i + 1) % n]);
            let (ia, ib) = (inside(a), inside(b));
            if ia {
                out.push(*a);
            }
            if ia != ib {
                let (p, q, support, shared) = self.segment(tri, a, b);
                let Some(l) = crossing(self, &p, &q) else {
                    continue;
                };
                let key = match shared {
                    Some(e) => derived(("clip", e, line_id)),
                    None => {
                        let (k1, k2) = if a.key <= b.key {
                            (a.key, b.key)
                        } else {
                            (b.key, a.key)
                        };
                        derived(("clip", tri, k1, k2, line_id))
                    }
                };
                let pin_dir = plane.then(|| {
                    let n = self.input.surface.blend(&[(&p, 1.0 - l), (&q, l)]).normal;
                    let f = self.input.frame.forward;
                    n - f * n.dot(f)
                });
                let pin_dir = pin_dir.filter(|d| d.length() > 1e-6);
                let v = if plane && pin_dir.is_none() {
                    let flat = p.point + (q.point - p.point) * l;
                    let at = SurfacePoint {
                        point: flat,
                        ..self.input.surface.blend(&[(&p, 1.0 - l), (&q, l)])
                    };
                    let uv = self
                        .input
                        .frame
                        .project(self.input.light, flat)
                        .map_or(DVec2::ZERO, |(uv, _)| uv);
                    PolyVertex {
                        key,
                        support,
                        at,
                        uv,
                        lit: self.lit(flat),
                    }
                } else {
                    self.make(&p, &q, l, key, support, pin_dir)
                };
                out.push(v);
            }
        }
        out
    }

    /// The last lit point between a lit and an unlit polygon vertex, by bisection (in a fixed
    /// order, so both triangles of a shared edge agree). Candidates lie on the lamp's rays
    /// through the straight edge, pinned onto the true surface, so a border point on an edge
    /// that runs along a clip line keeps its UV on that line.
    fn shadow_border(&self, tri: [u32; 3], a: &PolyVertex, b: &PolyVertex) -> PolyVertex {
        let (first, second) = if a.key <= b.key { (a, b) } else { (b, a) };
        let (mut lo, mut hi) = if first.lit { (0.0, 1.0) } else { (1.0, 0.0) };
        let (p, q) = (first.at, second.at);
        let light = self.input.light;
        let at = |m: f64| {
            let flat = p.point + (q.point - p.point) * m;
            let guess = SurfacePoint {
                point: flat,
                ..self.input.surface.blend(&[(&p, 1.0 - m), (&q, m)])
            };
            self.input
                .surface
                .pin_to_line(light, flat - light, &guess)
                .map_or(guess, |(_, s)| s)
        };
        for _ in 0..SHADOW_BISECTIONS {
            let m = 0.5 * (lo + hi);
            if self.lit(at(m).point) {
                lo = m
            } else {
                hi = m
            }
        }
        let at = at(lo);
        let shared = self.shared_edge(tri, a, b);
        let key = match shared {
            Some(e) => derived(("shadow", e, first.key, second.key)),
            None => derived(("shadow", tri, first.key, second.key)),
        };
        let support = shared.map_or(Support::Inner, Support::Edge);
        let uv = self
            .input
            .frame
            .project(self.input.light, at.point)
            .map_or(DVec2::ZERO, |(uv, _)| uv);
        PolyVertex {
            key,
            support,
            at,
            uv,
            lit: true,
        }
    }
}

impl Working for SurfaceWork<'_, '_> {
    /// Pieces made by clipping cost pinning and rays to rebuild: those are kept.
    fn keeps_pieces(&self, t: [u32; 3], _frame: usize) -> bool {
        !self.trivial(t)
    }

    fn prepare(&mut self, _tris: &[[u32; 3]], _stats: &mut BakeStats) {}

    fn pieces(&self, t: [u32; 3], _frame: usize, out: &mut Vec<Piece>) -> bool {
        self.pieces_into(t, out)
    }

    fn length(&self, a: u32, b: u32) -> f64 {
        match (self.verts[a as usize].uv, self.verts[b as usize].uv) {
            (Some(ua), Some(ub)) => ((ua - ub) * self.input.texels).length(),
            _ => f64::INFINITY,
        }
    }

    fn add_midpoints(&mut self, edges: &[EdgeKey], _stats: &mut BakeStats) -> Vec<u32> {
        let mids: Vec<WorkVertex> = edges
            .par_iter()
            .map(|e| {
                let at = self
                    .input
                    .surface
                    .midpoint(&self.verts[e.0 as usize].at, &self.verts[e.1 as usize].at);
                self.work_vertex(at)
            })
            .collect();
        mids.into_iter()
            .map(|m| {
                self.verts.push(m);
                self.verts.len() as u32 - 1
            })
            .collect()
    }
}

/// Bakes one instant by the surface method (module docs): tessellate, project every vertex
/// once, and stream the triangles that need no clipping and no split ([`super::stream`]); the
/// others are refined against the tolerance, clipped against the slide plane, the rectangle
/// and, with shadows, the lamp's view; then the pieces are assembled in triangle order. Where
/// the refinement would split a triangle, the whole mesh goes through the driver instead
/// ([`bake_driven`]: splits reach neighbours the stream made), with the same outcome.
pub fn bake(input: &ProjectionInput) -> BakedMesh {
    let tess = input.surface.tessellate(input.resolution);
    let mut work = SurfaceWork::new(input, tess.vertices);
    let streamed = stream::classify(&work, &tess.triangles, input.tolerance);
    let hard = streamed.hard();
    if hard.len() == tess.triangles.len() {
        return bake_driven(input, work, tess.triangles);
    }
    let (vertices, rays) = (work.verts.len(), work.rays.load(Ordering::Relaxed));
    let mut stats = new_stats(&work);
    let refined = if hard.is_empty() {
        input.progress.round(0, tess.triangles.len());
        None
    } else {
        let hard_tris: Vec<[u32; 3]> = hard.iter().map(|&i| tess.triangles[i as usize]).collect();
        // measured only; were any to be split, the stream's neighbours would need splitting too
        let measure_only = ProjectionInput {
            refine: false,
            ..*input
        };
        let refined = refine_working(
            &mut work,
            hard_tris,
            std::slice::from_ref(&measure_only),
            &mut stats,
        );
        let may_split = input.refine && tess.triangles.len() < RefineLimits::DEFAULT.max_triangles;
        if may_split && refined.marked_any(&work, input.tolerance) {
            work.verts.truncate(vertices);
            work.rays.store(rays, Ordering::Relaxed);
            return bake_driven(input, work, tess.triangles);
        }
        Some(refined)
    };
    stats.rays = work.rays.load(Ordering::Relaxed);
    stats.border_edges = refined.as_ref().map_or(0, Refined::border_triangles);
    stream::assemble(&work, &tess.triangles, streamed, refined.as_ref(), stats)
}

/// A bake's stats before refinement: the method, and whether shadows were proven absent.
fn new_stats(work: &SurfaceWork) -> BakeStats {
    BakeStats {
        method: "surface",
        single_hit_frames: usize::from(work.single_hit.is_some()),
        ..BakeStats::default()
    }
}

/// The surface method with every working triangle through the refinement driver.
fn bake_driven(input: &ProjectionInput, mut work: SurfaceWork, tris: Vec<[u32; 3]>) -> BakedMesh {
    let mut stats = new_stats(&work);
    let refined = refine_working(&mut work, tris, std::slice::from_ref(input), &mut stats);
    stats.rays = work.rays.load(Ordering::Relaxed);
    stats.border_edges = refined.border_triangles();
    refined.assemble(&work, 0, input.light, input.brightness, stats)
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::geom::{Similarity, SlideFrame};
    use crate::scene::ProjectionMethod;
    use crate::surface::mesh_io::TriangleMesh;
    use crate::surface::{IntersectMethod, MeshSurface, PosedSurface};

    /// A wavy `n x n`-cell grid over `[-1, 1]^2`, high enough that a low lamp shadows it.
    /// An `n` x `n`-quad wavy grid over [-1, 1]^2 (also the stream tests' mesh).
    pub(in crate::bake::projection) fn wavy_grid(n: usize) -> TriangleMesh {
        let mut m = TriangleMesh::default();
        for j in 0..=n {
            for i in 0..=n {
                let (x, y) = (
                    -1.0 + 2.0 * i as f64 / n as f64,
                    -1.0 + 2.0 * j as f64 / n as f64,
                );
                m.positions
                    .push(DVec3::new(x, y, 0.3 * (4.0 * x).sin() * (3.0 * y).cos()));
            }
        }
        let v = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        for j in 0..n {
            for i in 0..n {
                m.triangles.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
                m.triangles.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
            }
        }
        m
    }

    /// The unclipped fast path makes exactly the pieces the clipping path makes, on a mesh with
    /// triangles wholly inside the slide, cut by its border, behind the lamp's view and in shadow.
    #[test]
    fn trivial_triangles_make_the_pieces_clipping_makes() {
        let surface = PosedSurface::new(
            "wave",
            Box::new(MeshSurface::new(wavy_grid(40))),
            Similarity::IDENTITY,
        );
        let light = DVec3::new(-2.5, -0.5, 1.2);
        let center = light + (DVec3::ZERO - light) / 3.0;
        let frame = SlideFrame::new(center, center - light, DVec3::Z, 0.0, 0.5, 0.4).unwrap();
        for shadows in [false, true] {
            let input = ProjectionInput {
                surface: &surface,
                light,
                frame,
                eye: DVec3::new(0.5, -3.0, 2.0),
                texels: DVec2::new(256.0, 200.0),
                method: ProjectionMethod::Surface,
                intersect: IntersectMethod::Exact,
                resolution: [1, 1],
                shadows,
                brightness: 0.3,
                tolerance: 0.5,
                refine: false,
                progress: &crate::progress::Silent,
            };
            let tess = surface.tessellate(input.resolution);
            let work = SurfaceWork::new(&input, tess.vertices);
            let (mut lit, mut empty, mut clipped, mut shadowed) = (0, 0, 0, 0);
            for &t in &tess.triangles {
                let (slow, slow_border) = work.pieces_of(t);
                let mut fast = Vec::new();
                let fast_border = work.pieces_into(t, &mut fast);
                assert_eq!(fast, slow, "triangle {t:?}, shadows {shadows}");
                assert_eq!(fast_border, slow_border, "triangle {t:?}");
                assert_eq!(work.keeps_pieces(t, 0), !work.trivial(t));
                match (work.trivial(t), fast.len()) {
                    (true, 0) => empty += 1,
                    (true, _) => lit += 1,
                    (false, _) => clipped += 1,
                }
                shadowed += usize::from(slow_border);
            }
            assert!(
                lit > 100 && empty > 100 && clipped > 20,
                "{lit} {empty} {clipped}"
            );
            assert!(
                tess.triangles.iter().any(|&t| {
                    let v = t.map(|k| work.verts[k as usize]);
                    work.trivial(t) && v.iter().all(|v| v.outside != 0)
                }),
                "some triangles are left out for lying outside the slide"
            );
            assert_eq!(shadowed > 0, shadows, "shadow borders only with shadows");
        }
    }
    /// The streamed bake makes the mesh the driver makes for every triangle (vertices in the
    /// same order, triangles, shading, stats), with and without shadows and refinement, on a
    /// mesh where the stream carries most triangles and the rest are clipped or shadowed.
    #[test]
    fn streamed_bake_equals_the_driven_bake() {
        let surface = PosedSurface::new(
            "wave",
            Box::new(MeshSurface::new(wavy_grid(60))),
            Similarity::IDENTITY,
        );
        let light = DVec3::new(-2.5, -0.5, 1.2);
        let center = light + (DVec3::ZERO - light) / 3.0;
        let frame = SlideFrame::new(center, center - light, DVec3::Z, 0.0, 0.5, 0.4).unwrap();
        let mut streamed_with_hard = 0;
        for (shadows, refine, tolerance) in [
            (false, false, 0.5),
            (true, false, 0.5),
            (false, true, 0.5),
            (true, true, 0.5),
            (false, true, 1e-4),
            (true, true, 50.0),
        ] {
            let input = ProjectionInput {
                surface: &surface,
                light,
                frame,
                eye: DVec3::new(0.5, -3.0, 2.0),
                texels: DVec2::new(64.0, 50.0),
                method: ProjectionMethod::Surface,
                intersect: IntersectMethod::Exact,
                resolution: [1, 1],
                shadows,
                brightness: 0.3,
                tolerance,
                refine,
                progress: &crate::progress::Silent,
            };
            let tess = surface.tessellate(input.resolution);
            let work = SurfaceWork::new(&input, tess.vertices.clone());
            let streamed = stream::classify(&work, &tess.triangles, tolerance);
            let lit = streamed.class.iter().filter(|&&c| c == stream::LIT).count();
            let hard = streamed.hard().len();
            // a tolerance below every triangle's error sends them all to the driver
            let all_hard = tolerance < 1e-3;
            assert!(
                (lit > 500 || all_hard && lit == 0) && hard > 20,
                "{lit} lit, {hard} hard"
            );
            let fast = bake(&input);
            let slow = bake_driven(&input, work, tess.triangles.clone());
            let case = format!("shadows {shadows}, refine {refine}, tolerance {tolerance}");
            assert_eq!(fast.stats, slow.stats, "{case}");
            assert_eq!(fast.vertices, slow.vertices, "{case}");
            assert_eq!(fast.shade, slow.shade, "{case}");
            assert_eq!(fast.triangles, slow.triangles, "{case}");
            assert!(fast.stats.triangles > 500, "{case}");
            if slow.stats.rounds == 0 && hard > 0 {
                streamed_with_hard += 1;
            }
            if tolerance == 1e-4 {
                assert!(slow.stats.rounds > 0, "a tight tolerance splits: {case}");
            }
        }
        assert!(streamed_with_hard >= 2, "the stream met clipped triangles");
    }
}
