//! The projection bake: a projector's picture on a surface.
//!
//! Both methods refine the same way, through the bakes' driver ([`super::refine::refine`]): build
//! the lit pieces of every working triangle, measure their texture error ([`super::error`]),
//! bisect the working triangles whose pieces are above the tolerance or crossed by a border
//! (conforming), and repeat until all are below it or the size / budget limits
//! ([`RefineLimits`]) stop it. A working triangle keeps its measurement until it is split, so a
//! round only measures what it made. In a clip (slide method) a triangle is measured frame by
//! frame (`probe_order`) and stops once it is over the tolerance in one frame, where it is
//! sure to be split.

mod assemble;
mod slide_method;
mod stream;
mod surface_method;

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::error::ErrorProbe;
use super::refine::{EdgeKey, Refinable, RefineLimits, WORKING_TRIANGLE_FRAME_BYTES, refine};
use super::{BakeStats, BakedMesh};
use crate::geom::SlideFrame;
use crate::scene::ProjectionMethod;
use crate::surface::{IntersectMethod, PosedSurface};
use assemble::{Assembler, Piece};
use smallvec::SmallVec;

/// Two points count as the same point (shadow rays, border searches) within this fraction of the
/// surface's size.
pub const SAME_POINT_RELATIVE: f64 = 1e-9;

/// Everything a projection bake needs at one instant.
pub struct ProjectionInput<'a> {
    /// The surface the picture lands on, posed at this instant.
    pub surface: &'a PosedSurface,
    /// The lamp `L`.
    pub light: DVec3,
    /// The slide frame (centre `M`, orthogonal to `L -> M`).
    pub frame: SlideFrame,
    /// Where the error is measured from (the scene's eye).
    pub eye: DVec3,
    /// Slide image size in texels.
    pub texels: DVec2,
    /// Which bake: the slide method (A) or the surface method (B).
    pub method: ProjectionMethod,
    /// How lamp rays meet the surface.
    pub intersect: IntersectMethod,
    /// Starting grid: slide cells (slide method) or surface cells (surface method).
    pub resolution: [u32; 2],
    /// Whether parts the lamp cannot see (own and cast shadows) are left out.
    pub shadows: bool,
    /// `b` of the shading `g = b + |l . n| (1 - b)`, 0..1, at this instant.
    pub brightness: f64,
    /// Largest texture error to aim for, texels.
    pub tolerance: f64,
    /// Refine at all (off only to show what refinement buys).
    pub refine: bool,
    /// Told of each refinement round (the first frame's input speaks for a clip).
    pub progress: &'a dyn crate::progress::Progress,
}

impl ProjectionInput<'_> {
    /// The exact UV of a surface point: its central projection from `L` into the slide, if it
    /// lies beyond the slide plane.
    pub fn exact_uv(&self, p: DVec3) -> Option<DVec2> {
        self.frame
            .project(self.light, p)
            .and_then(|(uv, s)| (s <= 1.0).then_some(uv))
    }
}

/// Bakes one projection over the frames of a clip. The slide method shares one refined slide
/// triangulation across the frames (see `slide_method::bake_clip`); the surface method bakes
/// each frame on its own, in parallel.
pub fn bake_projection_clip(inputs: &[ProjectionInput]) -> Vec<BakedMesh> {
    match inputs.first().map(|i| i.method) {
        None => Vec::new(),
        Some(ProjectionMethod::Slide) => slide_method::bake_clip(inputs),
        Some(ProjectionMethod::Surface) => inputs.par_iter().map(surface_method::bake).collect(),
    }
}

/// Bakes one projection.
pub fn bake_projection(input: &ProjectionInput) -> BakedMesh {
    match input.method {
        ProjectionMethod::Slide => slide_method::bake(input),
        ProjectionMethod::Surface => surface_method::bake(input),
    }
}

/// A working triangulation the refinement can split: the slide grid (slide method) or the
/// surface's own triangles (surface method). [`Probing`] makes it [`Refinable`].
trait Working: Sync {
    /// Frames the working mesh is shared by (one for the surface method).
    fn frames(&self) -> usize {
        1
    }
    /// Keep working triangle `t`'s pieces in `frame` for assembly (where making them costs
    /// rays or pinning) rather than rebuilding them from the working mesh. Must give the same
    /// answer every time it is asked of the same triangle and frame.
    fn keeps_pieces(&self, t: [u32; 3], frame: usize) -> bool {
        let _ = (t, frame);
        false
    }
    /// Per-edge work for the edges of `tris` not seen before (break searches).
    fn prepare(&mut self, tris: &[[u32; 3]], stats: &mut BakeStats);
    /// Appends the lit pieces of a working triangle in a frame to `out`; returns whether a
    /// border crosses it.
    fn pieces(&self, t: [u32; 3], frame: usize, out: &mut Vec<Piece>) -> bool;
    /// Edge length in texels of the slide image, the refinement's measure.
    fn length(&self, a: u32, b: u32) -> f64;
    /// Adds the midpoints of `edges` as new vertices, returning their indices.
    fn add_midpoints(&mut self, edges: &[EdgeKey], stats: &mut BakeStats) -> Vec<u32>;
}

/// The `nu x nv` cell grid's triangles over vertices numbered row by row, diagonals alternating
/// so the grid has no preferred direction.
fn grid_triangles(nu: u32, nv: u32) -> Vec<[u32; 3]> {
    let id = |i: u32, j: u32| j * (nu + 1) + i;
    let mut tris = Vec::with_capacity((nu * nv * 2) as usize);
    for j in 0..nv {
        for i in 0..nu {
            if (i + j) % 2 == 0 {
                tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            } else {
                tris.push([id(i, j), id(i + 1, j), id(i, j + 1)]);
                tris.push([id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
    }
    tris
}

/// What the refinement keeps of one working triangle between rounds: its error summary and
/// sample errors per probed frame, and its pieces only where [`Working::keeps_pieces`] asks
/// (the slide method rebuilds them from the vertices' hits at assembly, so a long clip does not
/// hold every frame's pieces at once; the surface method rebuilds its unclipped triangles).
/// The common case (one frame, one piece of seven samples) lives inline, with no allocation.
#[derive(Clone, Debug, Default)]
struct Probed {
    /// Largest sample error over the frames probed, texels.
    max_error: f64,
    /// A border crosses the triangle in some probed frame.
    border: bool,
    /// Sample errors (texels; f32, they are only summarized), frame after frame in probe order.
    samples: SmallVec<[f32; 7]>,
    /// Per probed frame (in probe order): where its samples end, and its fallback count.
    ends: SmallVec<[(u32, u32); 1]>,
    /// The kept pieces, by position in the probe order, of the frames that keep them.
    kept: Vec<(usize, Vec<Piece>)>,
}

impl Probed {
    fn frames_probed(&self) -> usize {
        self.ends.len()
    }

    /// The samples and fallbacks of the `k`-th probed frame.
    fn frame(&self, k: usize) -> (&[f32], u32) {
        let start = if k == 0 { 0 } else { self.ends[k - 1].0 };
        let (end, fallbacks) = self.ends[k];
        (&self.samples[start as usize..end as usize], fallbacks)
    }

    /// The pieces kept of the `k`-th probed frame, if any were.
    fn kept(&self, k: usize) -> Option<&[Piece]> {
        self.kept
            .iter()
            .find(|(at, _)| *at == k)
            .map(|(_, p)| p.as_slice())
    }
}

thread_local! {
    /// Each thread's scratch list of pieces, reused from triangle to triangle.
    static SCRATCH: std::cell::RefCell<Vec<Piece>> = const { std::cell::RefCell::new(Vec::new()) };
}

/// The order frames are probed in: each prefix spread over the clip (0, n/2, n/4, 3n/4, ...,
/// bit-reversed), so a triangle that is over the tolerance somewhere is usually caught within a
/// few frames and split without probing the rest.
fn probe_order(n: usize) -> Vec<usize> {
    let bits = usize::BITS - n.saturating_sub(1).leading_zeros();
    (0..1usize << bits)
        .map(|k| {
            if bits == 0 {
                0
            } else {
                k.reverse_bits() >> (usize::BITS - bits)
            }
        })
        .filter(|&f| f < n)
        .collect()
}

/// Measures the working triangle `t` in the frames `order[from..]`, appending to `into`;
/// stops after a frame that puts it over `stop_above` (it will be split).
fn probe_frames<W: Working, F: Fn(DVec3) -> Option<DVec2>>(
    w: &W,
    t: [u32; 3],
    probes: &[ErrorProbe<F>],
    order: &[usize],
    into: &mut Probed,
    stop_above: Option<f64>,
) {
    let mut buf = [0.0; 7];
    SCRATCH.with_borrow_mut(|pieces| {
        for &f in &order[into.frames_probed()..] {
            pieces.clear();
            into.border |= w.pieces(t, f, pieces);
            let mut fallbacks = 0;
            for piece in pieces.iter() {
                let e = probes[f].triangle([&piece[0].1, &piece[1].1, &piece[2].1], &mut buf);
                into.samples.extend(buf.iter().map(|&x| x as f32));
                into.max_error = into.max_error.max(e.max);
                fallbacks += e.fallbacks;
            }
            into.ends.push((into.samples.len() as u32, fallbacks));
            if w.keeps_pieces(t, f) {
                into.kept.push((into.ends.len() - 1, pieces.clone()));
            }
            if stop_above.is_some_and(|tol| into.max_error > tol) {
                break;
            }
        }
    });
}

/// The outcome of [`refine_working`]: the final working triangles and what was measured of them.
struct Refined {
    tris: Vec<[u32; 3]>,
    probed: Vec<Probed>,
    /// `position[f]`: where frame `f` stands in the probe order.
    position: Vec<usize>,
}

impl Refined {
    /// Frame `f`'s mesh: every working triangle's pieces (kept, or rebuilt by `w`), merged.
    fn assemble<W: Working>(
        &self,
        w: &W,
        f: usize,
        light: DVec3,
        brightness: f64,
        stats: BakeStats,
    ) -> BakedMesh {
        let k = self.position[f];
        let mut out = Assembler::new(light, brightness, self.tris.len());
        let mut samples = Vec::with_capacity(self.tris.len() * 7);
        let mut fallbacks = 0u64;
        let mut rebuilt = Vec::new();
        for (t, p) in self.tris.iter().zip(&self.probed) {
            let (s, fb) = p.frame(k);
            samples.extend_from_slice(s);
            fallbacks += fb as u64;
            match p.kept(k) {
                Some(kept) => kept.iter().for_each(|piece| out.add(piece)),
                None => {
                    rebuilt.clear();
                    w.pieces(*t, f, &mut rebuilt);
                    rebuilt.iter().for_each(|piece| out.add(piece));
                }
            }
        }
        out.finish(&mut samples, fallbacks, stats)
    }

    /// Whether the driver marks any of the triangles for splitting (their longest edges by
    /// `w`): above `tolerance` with an edge over [`RefineLimits::min_edge_texels`], or crossed
    /// by a border with one over [`RefineLimits::border_edge_texels`] ([`Probing`]'s rule).
    fn marked_any<W: Working>(&self, w: &W, tolerance: f64) -> bool {
        let limits = RefineLimits::DEFAULT;
        self.tris.iter().zip(&self.probed).any(|(&t, p)| {
            let (over, crossed) = (p.max_error > tolerance, p.border);
            if !over && !crossed {
                return false;
            }
            let l = super::refine::edges(t)
                .iter()
                .map(|e| w.length(e.0, e.1))
                .fold(0.0, f64::max);
            (over && l > limits.min_edge_texels) || (crossed && l > limits.border_edge_texels)
        })
    }

    /// Working triangles crossed by a border in some frame.
    fn border_triangles(&self) -> usize {
        self.probed.iter().filter(|p| p.border).count()
    }
}

/// A [`Working`] mesh measured by its pieces' texture error in every frame, as the refinement
/// driver sees it. Marked: triangles above the tolerance whose longest edge is above
/// [`RefineLimits::min_edge_texels`], and triangles crossed by a border whose longest edge is
/// above [`RefineLimits::border_edge_texels`] (edge lengths in texels of the slide).
struct Probing<'w, 'i, W, F: Fn(DVec3) -> Option<DVec2>> {
    work: &'w mut W,
    /// One per frame of the working mesh.
    probes: Vec<ErrorProbe<'i, F>>,
    /// [`probe_order`] of the frames.
    order: Vec<usize>,
    tolerance: f64,
    limits: RefineLimits,
}

impl<W: Working, F: Fn(DVec3) -> Option<DVec2> + Sync> Refinable for Probing<'_, '_, W, F> {
    type Measured = Probed;

    fn limits(&self) -> &RefineLimits {
        &self.limits
    }

    fn edge_length(&self, a: u32, b: u32) -> f64 {
        self.work.length(a, b)
    }

    fn prepare(&mut self, triangles: &[[u32; 3]], stats: &mut BakeStats) {
        self.work.prepare(triangles, stats);
    }

    /// Probes the frames in order; once over the tolerance in one, not the others when the
    /// triangle is certain to be split this round.
    fn measure(&self, t: [u32; 3], _root: u32, may_split: bool) -> Probed {
        let stop = (may_split && self.longest_edge_length(t) > self.limits.min_edge_texels)
            .then_some(self.tolerance);
        let mut p = Probed::default();
        probe_frames(&*self.work, t, &self.probes, &self.order, &mut p, stop);
        p
    }

    fn above_tolerance(&self, p: &Probed) -> bool {
        p.max_error > self.tolerance
    }

    /// An error `e` above the tolerance falls as the square of the edge, so the triangle
    /// becomes about `e / tolerance` triangles; at most as many as fit at the smallest edge
    /// refinement splits.
    fn growth(&self, t: [u32; 3], p: &Probed) -> f64 {
        if !self.above_tolerance(p) {
            return 1.0;
        }
        let cells = self.longest_edge_length(t) / self.limits.min_edge_texels;
        (p.max_error / self.tolerance).min(cells * cells).max(1.0)
    }

    /// Every frame's share of the working triangle ([`WORKING_TRIANGLE_FRAME_BYTES`]).
    fn bytes_per_triangle(&self) -> u64 {
        WORKING_TRIANGLE_FRAME_BYTES * self.probes.len().max(1) as u64
    }

    fn marked(&self, t: [u32; 3], p: &Probed) -> bool {
        let (over, crossed) = (self.above_tolerance(p), p.border);
        if !over && !crossed {
            return false;
        }
        let l = self.longest_edge_length(t);
        (over && l > self.limits.min_edge_texels) || (crossed && l > self.limits.border_edge_texels)
    }

    fn add_midpoints(
        &mut self,
        edges: &[EdgeKey],
        _triangles: &[[u32; 3]],
        _roots: &[u32],
        stats: &mut BakeStats,
    ) -> Vec<u32> {
        self.work.add_midpoints(edges, stats)
    }

    /// Only triangles certain to be split stop early, so the final ones are normally complete;
    /// this finishes any that are not.
    fn complete(&self, t: [u32; 3], _root: u32, mut p: Probed) -> Probed {
        if p.frames_probed() < self.order.len() {
            probe_frames(&*self.work, t, &self.probes, &self.order, &mut p, None);
        }
        p
    }
}

/// Refines until every working triangle's pieces are within the tolerance in every frame (or a
/// limit stops it). `inputs` has one entry per frame of the working mesh; refinement settings
/// come from the first.
fn refine_working<W: Working>(
    work: &mut W,
    tris: Vec<[u32; 3]>,
    inputs: &[ProjectionInput],
    stats: &mut BakeStats,
) -> Refined {
    let settings = &inputs[0];
    let probes: Vec<_> = inputs
        .iter()
        .map(|input| ErrorProbe {
            flat_pieces_exact: input.method == ProjectionMethod::Surface,
            surface: input.surface,
            eye: input.eye,
            exact_uv: move |p| input.exact_uv(p),
            texels: input.texels,
        })
        .collect();
    debug_assert_eq!(probes.len(), work.frames());
    let order = probe_order(probes.len());
    let mut probing = Probing {
        work,
        probes,
        order,
        tolerance: settings.tolerance,
        limits: RefineLimits::DEFAULT,
    };
    let refined = refine(
        &mut probing,
        tris,
        settings.refine,
        settings.progress,
        stats,
    );
    let mut position = vec![0; probing.order.len()];
    for (k, &f) in probing.order.iter().enumerate() {
        position[f] = k;
    }
    Refined {
        tris: refined.triangles,
        probed: refined.measured,
        position,
    }
}
