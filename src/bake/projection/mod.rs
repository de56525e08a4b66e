//! The projection bake: a projector's picture on a surface.
//!
//! Both methods share the refinement loop: build the lit pieces of every working triangle,
//! measure their texture error ([`super::error`]), bisect the working triangles whose pieces are
//! above the tolerance (conforming, [`super::refine`]), and repeat until all are below it or the
//! size / budget limits stop it. The pieces of each working triangle are cached by its corner
//! indices, so a round only recomputes what it split.

mod assemble;
mod slide_method;
mod surface_method;

use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::error::ErrorProbe;
use super::refine::{EdgeKey, closure, edges, split};
use super::{BakeStats, BakedMesh};
use crate::geom::SlideFrame;
use crate::scene::ProjectionMethod;
use crate::surface::{IntersectMethod, PosedSurface};
use assemble::{Piece, assemble};

/// Refinement stops splitting a triangle whose longest edge is below this many texels (its
/// error is then counted as unconverged if still above the tolerance).
pub const MIN_EDGE_TEXELS: f64 = 0.25;
/// Triangles crossed by a border (shadow, silhouette, the surface's edge) are split until their
/// longest edge is at most this many texels, so the straight border pieces between exact border
/// points stay well under a texel from the true border curve.
pub const BORDER_EDGE_TEXELS: f64 = 8.0;
/// Refinement rounds at most.
pub const MAX_ROUNDS: u32 = 24;
/// Refinement stops adding triangles past this many working triangles.
pub const MAX_TRIANGLES: usize = 4_000_000;
/// Two points count as the same point (shadow rays, border searches) within this fraction of the
/// surface's size.
pub const SAME_POINT_RELATIVE: f64 = 1e-9;

/// Everything a projection bake needs at one instant.
pub struct ProjectionInput<'a> {
    pub surface: &'a PosedSurface,
    /// The lamp `L`.
    pub light: DVec3,
    /// The slide frame (centre `M`, orthogonal to `L -> M`).
    pub frame: SlideFrame,
    /// Where the error is measured from (the scene's eye).
    pub eye: DVec3,
    /// Slide image size in texels.
    pub texels: DVec2,
    pub method: ProjectionMethod,
    pub intersect: IntersectMethod,
    /// Starting grid: slide cells (slide method) or surface cells (surface method).
    pub resolution: [u32; 2],
    pub shadows: bool,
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
/// triangulation across the frames (see [`slide_method::bake_clip`]); the surface method bakes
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

/// A working triangulation the refinement loop can split: the slide grid (slide method) or the
/// surface's own triangles (surface method).
trait Working: Sync {
    /// Frames the working mesh is shared by (one for the surface method).
    fn frames(&self) -> usize {
        1
    }
    /// Keep each probed frame's pieces for assembly (where making them costs rays) rather than
    /// rebuilding them from the working mesh.
    const KEEP_PIECES: bool = false;
    /// Per-edge work for the edges of `tris` not seen before (break searches).
    fn prepare(&mut self, tris: &[[u32; 3]], stats: &mut BakeStats);
    /// The lit pieces of a working triangle in a frame, and whether a border crosses it.
    fn pieces(&self, t: [u32; 3], frame: usize) -> (Vec<Piece>, bool);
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
/// sample errors per probed frame, not its pieces (the slide method rebuilds those from the
/// vertices' hits at assembly, so a long clip does not hold every frame's pieces at once).
#[derive(Clone, Debug, Default)]
struct Probed {
    /// Largest sample error over the frames probed, texels.
    max_error: f64,
    /// A border crosses the triangle in some probed frame.
    border: bool,
    /// Sample errors (texels; f32, they are only summarized), frame after frame in probe order.
    samples: Vec<f32>,
    /// Per probed frame (in probe order): where its samples end, and its fallback count.
    ends: Vec<(u32, u32)>,
    /// Per probed frame, the pieces, where [`Working::KEEP_PIECES`] asks for them.
    kept: Vec<Vec<Piece>>,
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
    for &f in &order[into.frames_probed()..] {
        let (pieces, border) = w.pieces(t, f);
        into.border |= border;
        let mut fallbacks = 0;
        for piece in &pieces {
            let e = probes[f].triangle([&piece[0].1, &piece[1].1, &piece[2].1], &mut buf);
            into.samples.extend(buf.iter().map(|&x| x as f32));
            into.max_error = into.max_error.max(e.max);
            fallbacks += e.fallbacks;
        }
        into.ends.push((into.samples.len() as u32, fallbacks));
        if W::KEEP_PIECES {
            into.kept.push(pieces);
        }
        if stop_above.is_some_and(|tol| into.max_error > tol) {
            break;
        }
    }
}

/// The outcome of [`refine_loop`]: the final working triangles and what was measured of them.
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
        let mut pieces = Vec::with_capacity(self.tris.len());
        let mut samples = Vec::with_capacity(self.tris.len() * 7);
        let mut fallbacks = 0u64;
        for (t, p) in self.tris.iter().zip(&self.probed) {
            let (s, fb) = p.frame(k);
            samples.extend(s.iter().map(|&x| x as f64));
            fallbacks += fb as u64;
            if W::KEEP_PIECES {
                pieces.extend_from_slice(&p.kept[k]);
            } else {
                pieces.extend(w.pieces(*t, f).0);
            }
        }
        assemble(&pieces, &mut samples, fallbacks, light, brightness, stats)
    }

    /// Working triangles crossed by a border in some frame.
    fn border_triangles(&self) -> usize {
        self.probed.iter().filter(|p| p.border).count()
    }
}

/// Refines until every working triangle's pieces are within the tolerance in every frame (or a
/// limit stops it). `inputs` has one entry per frame of the working mesh; refinement settings
/// come from the first. A triangle is probed frame by frame in [`probe_order`] and, once over
/// the tolerance in one frame, not in the others when it is certain to be split this round.
fn refine_loop<W: Working>(
    work: &mut W,
    mut tris: Vec<[u32; 3]>,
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
    let mut cache: HashMap<[u32; 3], Probed> = HashMap::default();
    loop {
        work.prepare(&tris, stats);
        let w: &W = work;
        let len = |a: u32, b: u32| w.length(a, b);
        let longest = |t: &[u32; 3]| edges(*t).iter().map(|e| len(e.0, e.1)).fold(0.0, f64::max);
        // This round will split what is over the tolerance (and long enough) unless a limit
        // ends refinement first.
        let splits = settings.refine && stats.rounds < MAX_ROUNDS && tris.len() < MAX_TRIANGLES;
        let todo: Vec<[u32; 3]> = tris
            .iter()
            .copied()
            .filter(|t| !cache.contains_key(t))
            .collect();
        let made: Vec<([u32; 3], Probed)> = todo
            .par_iter()
            .map(|&t| {
                let stop = (splits && longest(&t) > MIN_EDGE_TEXELS).then_some(settings.tolerance);
                let mut p = Probed::default();
                probe_frames(w, t, &probes, &order, &mut p, stop);
                (t, p)
            })
            .collect();
        cache.extend(made);
        settings.progress.round(stats.rounds, tris.len());

        let over: Vec<bool> = tris
            .iter()
            .map(|t| cache[t].max_error > settings.tolerance)
            .collect();
        let marked: Vec<bool> = tris
            .iter()
            .zip(&over)
            .map(|(t, &over)| {
                let crossed = cache[t].border;
                if !over && !crossed {
                    return false;
                }
                let l = longest(t);
                (over && l > MIN_EDGE_TEXELS) || (crossed && l > BORDER_EDGE_TEXELS)
            })
            .collect();
        if !splits || !marked.iter().any(|m| *m) {
            stats.unconverged = over.iter().filter(|o| **o).count();
            break;
        }
        stats.rounds += 1;
        let mut split_edges: Vec<EdgeKey> = closure(&tris, &marked, &len).into_iter().collect();
        split_edges.sort_unstable();
        let ids = work.add_midpoints(&split_edges, stats);
        let midpoints: HashMap<EdgeKey, u32> = split_edges.into_iter().zip(ids).collect();
        let len = |a: u32, b: u32| work.length(a, b);
        let (next, _) = split(&tris, &midpoints, &len);
        let keep: HashSet<[u32; 3]> = next.iter().copied().collect();
        cache.retain(|t, _| keep.contains(t));
        tris = next;
    }
    let mut probed: Vec<Probed> = tris
        .iter()
        .map(|t| cache.remove(t).unwrap_or_default())
        .collect();
    // Only triangles certain to be split stop early, so the final ones are normally complete;
    // finish any that are not.
    probed
        .par_iter_mut()
        .zip(&tris)
        .filter(|(p, _)| p.frames_probed() < order.len())
        .for_each(|(p, t)| probe_frames(&*work, *t, &probes, &order, p, None));
    let mut position = vec![0; order.len()];
    for (k, &f) in order.iter().enumerate() {
        position[f] = k;
    }
    Refined {
        tris,
        probed,
        position,
    }
}
