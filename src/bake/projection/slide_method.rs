//! The slide method (the thesis's method A): a grid on the slide, a ray from the lamp through
//! each grid point, the first hit beyond the slide.
//!
//! UVs are the grid points' own, so every vertex's UV is exact by construction. Where the picture
//! breaks (a ray misses, or neighbouring rays land on different parts of the surface: the edge of
//! a cast shadow or a silhouette), the working edge is searched by bisection for the break, which
//! yields a border point on each side of it; the working triangle is then cut along the border
//! into the parts that lie on one sheet each. An edge is taken as continuous when the hit of its
//! midpoint ray lies within [`CONTINUITY_RATIO`] of the chord's length from the chord's midpoint,
//! recursively down to [`CONTINUITY_DEPTH`] halvings.

use rustc_hash::FxHashMap as HashMap;

use glam::DVec2;
use rayon::prelude::*;

use super::assemble::{Piece, VertexKey};
use super::{ProjectionInput, Working, grid_triangles, refine_working};
use crate::bake::error::UvVertex;
use crate::bake::refine::{EdgeKey, edge_key, edges};
use crate::bake::{BakeStats, BakedMesh};
use crate::surface::{PosedSingleHit, SurfacePoint};

/// An edge is smooth where its midpoint hit is within this fraction of the chord from the
/// chord's midpoint (a break puts it about half the chord away).
pub const CONTINUITY_RATIO: f64 = 0.25;
/// Halvings tried before an edge that keeps failing the ratio test is called broken.
pub const CONTINUITY_DEPTH: u32 = 8;
/// The break search stops when the bracket is below this fraction of the slide (in UV).
pub const BREAK_UV_TOLERANCE: f64 = 1e-12;

/// A slide grid point and its hit in each frame of the clip.
#[derive(Clone, Debug)]
struct SlideVertex {
    uv: DVec2,
    hits: Vec<Option<SurfacePoint>>,
    /// Per frame, whether its ray surely hits (see [`Ctx::surely_hits`]), found once with the hit.
    sure: Vec<bool>,
}

impl SlideVertex {
    /// Casts the ray through `uv` in every frame.
    fn cast(uv: DVec2, frames: &[Ctx]) -> SlideVertex {
        SlideVertex {
            uv,
            hits: frames.iter().map(|cx| cx.cast(uv)).collect(),
            sure: frames.iter().map(|cx| cx.surely_hits(uv)).collect(),
        }
    }

    fn at(&self, f: usize) -> FrameVertex {
        FrameVertex {
            uv: self.uv,
            hit: self.hits[f],
            sure: self.sure[f],
        }
    }
}

/// A grid point and its hit in one frame.
#[derive(Clone, Copy, Debug)]
struct FrameVertex {
    uv: DVec2,
    hit: Option<SurfacePoint>,
    /// The ray surely hits (break searches' midpoints leave it false: it is not asked there).
    sure: bool,
}

/// What lies along a working edge, oriented from the smaller index to the larger.
#[derive(Clone, Copy, Debug)]
enum EdgeInfo {
    /// Both ends on one sheet (or both missing).
    Smooth,
    /// A break: the last point on each end's side (`None` where that side misses).
    Break([Option<(DVec2, SurfacePoint)>; 2]),
}

struct Ctx<'a, 'b> {
    input: &'a ProjectionInput<'b>,
    scale: f64,
    /// Proven: every ray from the lamp meets the surface at most once (see
    /// [`crate::surface::single_hit`]); edges whose end rays surely hit need no break search.
    single_hit: Option<PosedSingleHit>,
}

impl Ctx<'_, '_> {
    fn cast(&self, uv: DVec2) -> Option<SurfacePoint> {
        let ray = self.input.frame.ray_through(self.input.light, uv);
        self.input
            .surface
            .cast_ray(&ray, (1.0, f64::INFINITY), self.input.intersect)
            .map(|h| h.at)
    }

    fn texel_length(&self, a: DVec2, b: DVec2) -> f64 {
        ((a - b) * self.input.texels).length()
    }

    /// Whether the surface is continuous between two hits (see the module docs); `rays` counts
    /// the casts.
    fn smooth(
        &self,
        ua: DVec2,
        ha: &SurfacePoint,
        ub: DVec2,
        hb: &SurfacePoint,
        depth: u32,
        rays: &mut u64,
    ) -> bool {
        let chord = (ha.point - hb.point).length();
        if chord <= super::SAME_POINT_RELATIVE * self.scale {
            return true;
        }
        let um = (ua + ub) * 0.5;
        *rays += 1;
        let Some(hm) = self.cast(um) else {
            return false;
        };
        let off = (hm.point - (ha.point + hb.point) * 0.5).length();
        if off <= CONTINUITY_RATIO * chord {
            return true;
        }
        depth < CONTINUITY_DEPTH
            && self.smooth(ua, ha, um, &hm, depth + 1, rays)
            && self.smooth(um, &hm, ub, hb, depth + 1, rays)
    }

    /// Bisection for the break between `a` and `b`.
    fn find_break(
        &self,
        a: FrameVertex,
        b: FrameVertex,
        rays: &mut u64,
    ) -> [Option<(DVec2, SurfacePoint)>; 2] {
        let (mut lo, mut hi) = (a, b);
        let span = (b.uv - a.uv).length();
        while (hi.uv - lo.uv).length() > BREAK_UV_TOLERANCE * span.max(1.0) {
            let uv = (lo.uv + hi.uv) * 0.5;
            if uv == lo.uv || uv == hi.uv {
                break;
            }
            *rays += 1;
            let m = FrameVertex {
                uv,
                hit: self.cast(uv),
                sure: false,
            };
            let to_b = match (m.hit, lo.hit, hi.hit) {
                (None, _, None) => true,
                (None, None, _) => false,
                (None, Some(_), Some(_)) => true,
                (Some(_), None, _) => true,
                (Some(_), _, None) => false,
                (Some(mh), Some(l), Some(h)) => {
                    (mh.point - h.point).length() < (mh.point - l.point).length()
                }
            };
            if to_b { hi = m } else { lo = m }
        }
        [lo.hit.map(|h| (lo.uv, h)), hi.hit.map(|h| (hi.uv, h))]
    }

    /// Whether the ray through slide point `uv` surely meets the surface exactly once.
    fn surely_hits(&self, uv: DVec2) -> bool {
        self.single_hit.is_some_and(|proof| {
            proof.surely_hits(&self.input.frame.ray_through(self.input.light, uv), 1.0)
        })
    }

    fn edge_info(&self, a: FrameVertex, b: FrameVertex, rays: &mut u64) -> EdgeInfo {
        match (a.hit, b.hit) {
            (None, None) => EdgeInfo::Smooth,
            // every ray between surely hits, once, continuously: nothing to search
            (Some(_), Some(_)) if a.sure && b.sure => EdgeInfo::Smooth,
            (Some(ha), Some(hb)) if self.smooth(a.uv, &ha, b.uv, &hb, 0, rays) => EdgeInfo::Smooth,
            _ => EdgeInfo::Break(self.find_break(a, b, rays)),
        }
    }
}

/// What lies along an edge in frame `f` (edges smooth in every frame store nothing).
fn edge_at(info: &HashMap<EdgeKey, Vec<EdgeInfo>>, key: &EdgeKey, f: usize) -> EdgeInfo {
    info[key].get(f).copied().unwrap_or(EdgeInfo::Smooth)
}

/// Appends the lit pieces of one working triangle in frame `f` to `out` (see the module docs
/// for the cases); returns whether a border crosses it.
fn pieces_of(
    tri: [u32; 3],
    f: usize,
    verts: &[SlideVertex],
    info: &HashMap<EdgeKey, Vec<EdgeInfo>>,
    near_break: &[bool],
    out: &mut Vec<Piece>,
) -> bool {
    let vertex = |k: u32| {
        verts[k as usize].hits[f].map(|h| {
            (
                VertexKey::Work(k),
                UvVertex {
                    at: h,
                    uv: verts[k as usize].uv,
                },
            )
        })
    };
    // The border point on edge (x, y) on x's side.
    let cut = |x: u32, y: u32| -> Option<(VertexKey, UvVertex)> {
        let key = edge_key(x, y);
        let side = usize::from(x != key.0);
        match edge_at(info, &key, f) {
            EdgeInfo::Break(ends) => {
                ends[side].map(|(uv, h)| (VertexKey::Cut(key, side as u8), UvVertex { at: h, uv }))
            }
            EdgeInfo::Smooth => None,
        }
    };
    // (no corner on an edge that breaks in any frame: no edge of this triangle breaks)
    let broken = if tri
        .iter()
        .any(|&k| near_break.get(k as usize) == Some(&true))
    {
        edges(tri).map(|e| matches!(edge_at(info, &e, f), EdgeInfo::Break(_)))
    } else {
        [false; 3]
    };
    let count = broken.iter().filter(|b| **b).count();
    match count {
        0 => {
            if let (Some(a), Some(b), Some(c)) = (vertex(tri[0]), vertex(tri[1]), vertex(tri[2])) {
                out.push([a, b, c]);
            }
        }
        1 => {
            // One broken edge (x, y) with the opposite corner z on both sides' sheets (the border
            // ends inside the triangle): each side keeps z.
            let k = broken.iter().position(|b| *b).unwrap();
            let (x, y, z) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
            if let (Some(vx), Some(cx), Some(vz)) = (vertex(x), cut(x, y), vertex(z)) {
                out.push([vx, cx, vz]);
            }
            if let (Some(cy), Some(vy), Some(vz)) = (cut(y, x), vertex(y), vertex(z)) {
                out.push([cy, vy, vz]);
            }
        }
        _ => {
            // Walk the boundary; a break ends one sheet's arc and starts the next; each arc is a
            // convex polygon (a corner of the triangle cut off by straight border pieces).
            let mut arcs: Vec<Vec<(VertexKey, UvVertex)>> = vec![Vec::new()];
            for k in 0..3 {
                let (x, y) = (tri[k], tri[(k + 1) % 3]);
                if let Some(v) = vertex(x) {
                    arcs.last_mut().unwrap().push(v);
                }
                if broken[k] {
                    if let Some(c) = cut(x, y) {
                        arcs.last_mut().unwrap().push(c);
                    }
                    arcs.push(Vec::new());
                    if let Some(c) = cut(y, x) {
                        arcs.last_mut().unwrap().push(c);
                    }
                }
            }
            // The last arc continues into the first (the walk started mid-arc).
            let last = arcs.pop().unwrap();
            arcs[0].splice(0..0, last);
            for arc in arcs {
                for i in 1..arc.len().saturating_sub(1) {
                    out.push([arc[0], arc[i], arc[i + 1]]);
                }
            }
        }
    }
    count > 0
}

/// The slide grid as a working mesh for the refinement loop, over all frames of a clip: one
/// triangulation of the slide, refined wherever any frame needs it, so every frame has the same
/// triangles and UVs wherever the picture does not break.
struct SlideWork<'a, 'b> {
    frames: Vec<Ctx<'a, 'b>>,
    verts: Vec<SlideVertex>,
    /// Per edge, what lies along it in each frame.
    info: HashMap<EdgeKey, Vec<EdgeInfo>>,
    /// Per vertex, whether it ends an edge that breaks in some frame (so the others' triangles
    /// need no look-up in `info`).
    near_break: Vec<bool>,
}

impl Working for SlideWork<'_, '_> {
    fn frames(&self) -> usize {
        self.frames.len()
    }

    fn prepare(&mut self, tris: &[[u32; 3]], stats: &mut BakeStats) {
        let mut new_edges: Vec<EdgeKey> = tris
            .iter()
            .flat_map(|t| edges(*t))
            .filter(|e| !self.info.contains_key(e))
            .collect();
        new_edges.sort_unstable();
        new_edges.dedup();
        let found: Vec<(EdgeKey, Vec<EdgeInfo>, u64)> = new_edges
            .par_iter()
            .map(|&e| {
                let mut rays = 0;
                let (a, b) = (&self.verts[e.0 as usize], &self.verts[e.1 as usize]);
                let per_frame: Vec<EdgeInfo> = self
                    .frames
                    .iter()
                    .enumerate()
                    .map(|(f, cx)| cx.edge_info(a.at(f), b.at(f), &mut rays))
                    .collect();
                // Most edges are smooth in every frame: keep nothing for them.
                let all_smooth = per_frame.iter().all(|i| matches!(i, EdgeInfo::Smooth));
                (e, if all_smooth { Vec::new() } else { per_frame }, rays)
            })
            .collect();
        for (e, i, rays) in found {
            stats.rays += rays;
            if i.iter().any(|i| matches!(i, EdgeInfo::Break(_))) {
                stats.border_edges += 1;
            }
            if !i.is_empty() {
                for k in [e.0, e.1] {
                    if self.near_break.len() <= k as usize {
                        self.near_break
                            .resize(self.verts.len().max(k as usize + 1), false);
                    }
                    self.near_break[k as usize] = true;
                }
            }
            self.info.insert(e, i);
        }
    }

    fn pieces(&self, t: [u32; 3], frame: usize, out: &mut Vec<Piece>) -> bool {
        pieces_of(t, frame, &self.verts, &self.info, &self.near_break, out)
    }

    fn length(&self, a: u32, b: u32) -> f64 {
        self.frames[0].texel_length(self.verts[a as usize].uv, self.verts[b as usize].uv)
    }

    fn add_midpoints(&mut self, edges: &[EdgeKey], stats: &mut BakeStats) -> Vec<u32> {
        let mids: Vec<SlideVertex> = edges
            .par_iter()
            .map(|e| {
                let uv = (self.verts[e.0 as usize].uv + self.verts[e.1 as usize].uv) * 0.5;
                SlideVertex::cast(uv, &self.frames)
            })
            .collect();
        stats.rays += (mids.len() * self.frames.len()) as u64;
        mids.into_iter()
            .map(|m| {
                self.verts.push(m);
                self.verts.len() as u32 - 1
            })
            .collect()
    }
}

/// Bakes one projection at one instant by the slide method.
pub fn bake(input: &ProjectionInput) -> BakedMesh {
    bake_clip(std::slice::from_ref(input)).remove(0)
}

/// Bakes one projection over the frames of a clip (same slide resolution and tolerance) by the
/// slide method with one shared slide triangulation, refined to the worst frame. Where no frame
/// breaks (no silhouette, shadow edge or miss), every frame's mesh has the same triangles and
/// UVs, and only the vertices move: the clip can be written as morph targets.
pub fn bake_clip(inputs: &[ProjectionInput]) -> Vec<BakedMesh> {
    let first = &inputs[0];
    let frames: Vec<Ctx> = inputs
        .iter()
        .map(|input| Ctx {
            input,
            scale: input.surface.scale(),
            single_hit: input
                .surface
                .single_hit_from(input.light, &input.frame.corners()),
        })
        .collect();
    let [nu, nv] = first.resolution.map(|r| r.max(1));
    let mut stats = BakeStats {
        method: "slide",
        single_hit_frames: frames.iter().filter(|cx| cx.single_hit.is_some()).count(),
        ..BakeStats::default()
    };
    let grid: Vec<DVec2> = (0..=nv)
        .flat_map(|j| (0..=nu).map(move |i| DVec2::new(i as f64 / nu as f64, j as f64 / nv as f64)))
        .collect();
    let mut work = SlideWork {
        frames,
        verts: Vec::new(),
        info: HashMap::default(),
        near_break: Vec::new(),
    };
    work.verts = grid
        .par_iter()
        .map(|&uv| SlideVertex::cast(uv, &work.frames))
        .collect();
    stats.rays += (work.verts.len() * inputs.len()) as u64;
    let tris = grid_triangles(nu, nv);
    let refined = refine_working(&mut work, tris, inputs, &mut stats);
    (0..inputs.len())
        .into_par_iter()
        .map(|f| {
            let mut s = stats.clone();
            s.missed_rays = work.verts.iter().filter(|v| v.hits[f].is_none()).count() as u64;
            refined.assemble(&work, f, inputs[f].light, inputs[f].brightness, s)
        })
        .collect()
}
