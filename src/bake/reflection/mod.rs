//! The reflection bake (the thesis's "Texture Reflection"): a planar picture seen from the eye in
//! a curved mirror, baked as textured triangles lying on the mirror.
//!
//! **The map.** At a mirror point `R` with true unit normal `n` (the kind's analytic normal, or
//! a mesh's Phong normal, see [`mirror`]), the eye `E` mirrored in the tangent plane is
//! `E' = E - 2 ((E - R) . n) n`. The ray from `E'` through `R`, followed on, has direction
//! `d = (R - E) + 2 ((E - R) . n) n` (the eye's ray reflected about `n`: the angle of incidence
//! equals the angle of reflection). With the picture's centre `M` and viewing direction `f`
//! (`-normal`: the picture faces `-f`), it meets the picture plane at
//!
//! ```text
//! S = R + s d,    s = ((M - R) . f) / (d . f)
//! ```
//!
//! and `R` shows the picture's texel at `uv(S)` ([`SlideFrame::uv_of`]). The reflection is real
//! only where all of these hold (the validity value `g` of [`reflect`] is the least of the three
//! cosines, positive inside):
//! - `R` faces `E`: `(E - R) . n > 0` (E on the outer side of the tangent plane);
//! - the picture faces the mirror: `(M - R) . f > 0` (R on the picture's front side);
//! - the reflected ray runs towards the picture's front: `d . f > 0`, so `s > 0` (the ray meets
//!   the plane going away from the mirror). Then `S` is in front of the mirror too:
//!   `(S - R) . n = s (E - R) . n > 0`, the thesis's Orient_Eye / Orient_slide test.
//!
//! **The bake.** The mirror's own triangulation is the starting mesh. Each working triangle's
//! picture triangle (the exact UVs of its corners) is clipped against `g >= 0` and the picture
//! rectangle ([`pieces`]); its pieces are written with exact UVs at every corner, on the true
//! mirror. The texture error (design.md) is measured at [`crate::bake::error::SAMPLES`] of every
//! piece: the UV a viewer interpolates against the exact UV of the true mirror point on the eye's
//! ray through the sample. Working triangles above `tolerance` are bisected (conforming
//! longest-edge bisection, [`crate::bake::refine`]) until all are within it or too small.
//! Reflection maps are far from affine on curved mirrors (a small patch near the silhouette shows
//! a large part of the picture), so refinement goes only where the error needs it.
//!
//! **Folds.** Where a caustic crosses a working triangle the map folds: the picture triangle's
//! orientation disagrees with the map's orientation (`sign det J`, by central differences) at a
//! corner. Such triangles are refined regardless of their error; those still folded and above
//! the tolerance at the size limit are dropped (counted as unconverged), never drawn wrong.
//!
//! **Planar mirrors.** One mirrored eye `E'` serves the whole mirror and the map is the central
//! projection from `E'` into the picture plane: crossings and picture corners are then solved in
//! closed form (straight lines stay straight), so the visible part is exactly the picture's
//! rectangle seen through the mirror. (Inside it, a viewer still interpolates UVs affinely over
//! each triangle while the true map is projective, so the error drives refinement as usual.)

pub mod mirror;
pub mod pieces;

use std::sync::atomic::{AtomicU64, Ordering};

use glam::{DVec2, DVec3};
use rayon::prelude::*;
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use super::error::{GRAZING_COSINE, SAMPLES, UvVertex, summarize};
use super::refine::{EdgeKey, closure, edges, split};
use super::{BakeStats, BakedMesh};
use crate::geom::SlideFrame;
use crate::surface::{PosedSurface, SurfaceParam, SurfacePoint, newton_pin};
use mirror::{Chart, Mirror, MirrorPoint};
use pieces::{Triangle, folded};

/// Refinement stops splitting a working triangle whose pieces span less than this many texels.
pub const MIN_EDGE_TEXELS: f64 = 0.25;
/// Working triangles crossed by the validity border (where the reflection stops being real: the
/// mirror's silhouette as the eye sees it, the picture's plane) are split until their pieces
/// span at most this many texels, so the straight border pieces between exact border points stay
/// close to it. (The picture's edges need no such rule: a border piece's chord off the true edge
/// shows as texture error at its edge midpoint sample, which refinement already bounds.)
pub const BORDER_EDGE_TEXELS: f64 = 8.0;
/// Refinement stops splitting a working triangle whose longest edge is below this fraction of
/// the mirror's size (a fold or a validity border that never gets small in texels).
pub const MIN_EDGE_RELATIVE: f64 = 1e-7;
/// Error samples find their true mirror point to this fraction of the mirror's size: a point
/// that far off moves the exact UV by about this fraction of the picture times the map's
/// magnification, far below the texel fractions measured.
pub const SAMPLE_PIN_RELATIVE: f64 = 1e-10;
/// Refinement rounds at most.
pub const MAX_ROUNDS: u32 = 24;
/// Refinement stops adding triangles past this many working triangles.
pub const MAX_TRIANGLES: usize = 4_000_000;

/// Everything a reflection bake needs at one instant.
pub struct ReflectionInput<'a> {
    pub mirror: &'a PosedSurface,
    /// The eye `E`.
    pub eye: DVec3,
    /// The picture's frame (its plane faces `-picture.forward`).
    pub picture: SlideFrame,
    /// Picture image size in texels.
    pub texels: DVec2,
    /// Starting tessellation of analytic mirrors (meshes keep their triangles).
    pub resolution: [u32; 2],
    /// Shading written to COLOR_0, 0..1.
    pub reflectance: f64,
    /// Largest texture error to aim for, texels.
    pub tolerance: f64,
    /// Refine at all (off only to show what refinement buys).
    pub refine: bool,
}

/// The reflection at one mirror point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reflected {
    /// The validity value: the least of the cosines of the three tests (see the module docs);
    /// the reflection is real where it is positive.
    pub value: f64,
    /// The picture UV the point shows, where the reflection is real.
    pub uv: Option<DVec2>,
    /// The mirrored eye `E'`.
    pub mirrored_eye: DVec3,
    /// Where the reflected ray meets the picture plane (meaningful where `uv` is `Some`).
    pub picture_point: DVec3,
}

/// The exact reflection map at mirror point `point` with unit normal `normal` (module docs).
pub fn reflect(eye: DVec3, picture: &SlideFrame, point: DVec3, normal: DVec3) -> Reflected {
    let to_eye = eye - point;
    let h = to_eye.dot(normal);
    let mirrored_eye = eye - normal * (2.0 * h);
    let d = point - mirrored_eye;
    let f = picture.forward;
    let front = (picture.center - point).dot(f);
    let towards = d.dot(f);
    let cos = |x: f64, len: f64| if len > 0.0 { x / len } else { 0.0 };
    let value = cos(h, to_eye.length())
        .min(cos(front, (picture.center - point).length()))
        .min(cos(towards, d.length()));
    let value = if value.is_nan() { -1.0 } else { value };
    let s = front / towards;
    let picture_point = point + d * s;
    let uv = (value > 0.0)
        .then(|| picture.uv_of(picture_point))
        .filter(|uv| uv.is_finite());
    Reflected {
        value,
        uv,
        mirrored_eye,
        picture_point,
    }
}

/// A mirror point evaluated in a chart: parameter, point and normal, validity and exact UV.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Eval {
    pub param: DVec2,
    pub at: MirrorPoint,
    pub value: f64,
    pub uv: Option<DVec2>,
}

/// One bake's shared state.
struct Ctx<'a, 'b> {
    input: &'a ReflectionInput<'b>,
    mirror: Mirror<'b>,
    /// `E'` of a planar mirror (see the module docs).
    mirrored_eye: Option<DVec3>,
    /// Reflected rays traced (map evaluations), from any thread.
    rays: AtomicU64,
    /// Newton pinning of error samples stops at this residual (a length, see
    /// [`SAMPLE_PIN_RELATIVE`]).
    pin_tolerance: f64,
}

/// A vertex of the working mesh.
#[derive(Clone, Copy, Debug)]
struct WorkVertex {
    at: SurfacePoint,
    /// The map's orientation there (see [`pieces::folded`]).
    orient: f64,
    /// The evaluation in the vertex's own patch (analytic kinds), shared by its triangles.
    eval: Option<Eval>,
}

/// One working triangle's result.
#[derive(Clone, Debug, Default)]
struct TriResult {
    pieces: Vec<[UvVertex; 3]>,
    samples: Vec<f64>,
    max_error: f64,
    fallbacks: u64,
    fold: bool,
    border: bool,
    /// The validity border crosses it.
    valid_border: bool,
    /// Longest piece edge in texels.
    uv_size: f64,
    /// Sampling stopped early (see [`Ctx::triangle`]).
    partial: bool,
}

impl Ctx<'_, '_> {
    fn reflect(&self, at: &MirrorPoint) -> Reflected {
        self.rays.fetch_add(1, Ordering::Relaxed);
        reflect(self.input.eye, &self.input.picture, at.point, at.normal)
    }

    /// The mirror point at `p` of `chart`, evaluated; `None` outside the chart.
    fn eval(&self, chart: Chart, p: DVec2) -> Option<Eval> {
        let at = self.mirror.eval(chart, p)?;
        let r = self.reflect(&at);
        Some(Eval {
            param: p,
            at,
            value: r.value,
            uv: r.uv,
        })
    }

    fn vertex(&self, chart: Chart, p: DVec2, h: f64) -> Option<WorkVertex> {
        let e = self.eval(chart, p)?;
        Some(WorkVertex {
            at: self.mirror.surface_point(chart, p, &e.at),
            orient: if e.uv.is_some() {
                self.orientation(chart, p, h)
            } else {
                0.0
            },
            eval: matches!(chart, Chart::Patch(_)).then_some(e),
        })
    }

    /// A working vertex's evaluation in `chart` (a mesh vertex keeps its exact position).
    fn corner(&self, chart: Chart, v: &WorkVertex) -> Eval {
        if let (Some(e), Chart::Patch(k), SurfaceParam::Patch { patch, .. }) =
            (v.eval, chart, v.at.param)
        {
            if k == patch {
                return e;
            }
        }
        let p = self.mirror.param_in(chart, &v.at);
        let mut e = self.eval(chart, p).unwrap_or(Eval {
            param: p,
            at: MirrorPoint {
                point: v.at.point,
                normal: v.at.normal,
            },
            value: -1.0,
            uv: None,
        });
        if matches!(chart, Chart::Face(_)) && e.at.point != v.at.point {
            e.at.point = v.at.point;
            let r = self.reflect(&e.at);
            e.value = r.value;
            e.uv = r.uv;
        }
        e
    }

    /// Clips working triangle `t` and measures its pieces' error. With `early`, sampling stops at
    /// the first sample above the tolerance when the triangle will be split anyway (its pieces
    /// are then `partial`: a lower bound of its error, re-measured in full if it is kept).
    fn triangle(&self, verts: &[WorkVertex], t: [u32; 3], root: u32, early: bool) -> TriResult {
        let chart = self.mirror.chart(root);
        let corners = t.map(|k| self.corner(chart, &verts[k as usize]));
        let fold = folded(&corners, t.map(|k| verts[k as usize].orient));
        let clipped = self.clip(&Triangle {
            chart,
            index: t,
            corners: &corners,
        });
        let mut r = TriResult {
            fold,
            border: clipped.border,
            valid_border: clipped.valid_border,
            fallbacks: clipped.fallbacks,
            ..TriResult::default()
        };
        for piece in &clipped.pieces {
            for k in 0..3 {
                let d = (piece[k].1.uv - piece[(k + 1) % 3].1.uv) * self.input.texels;
                r.uv_size = r.uv_size.max(d.length());
            }
        }
        let will_split = early && r.uv_size > MIN_EDGE_TEXELS;
        'pieces: for piece in &clipped.pieces {
            for w in &SAMPLES {
                match self.sample_error(chart, piece, w) {
                    Some(e) => {
                        r.samples.push(e);
                        r.max_error = r.max_error.max(e);
                        if will_split && e > self.input.tolerance {
                            r.partial = true;
                            break 'pieces;
                        }
                    }
                    None => r.fallbacks += 1,
                }
            }
        }
        r.pieces = clipped.pieces.iter().map(|p| p.map(|(_, v)| v)).collect();
        r
    }

    /// The texture error at barycentric `w` of a piece (texels); `None` where the true point or
    /// its reflection could not be found.
    fn sample_error(
        &self,
        chart: Chart,
        piece: &[(DVec2, UvVertex); 3],
        w: &[f64; 3],
    ) -> Option<f64> {
        let shown = piece[0].1.uv * w[0] + piece[1].1.uv * w[1] + piece[2].1.uv * w[2];
        let flat =
            piece[0].1.at.point * w[0] + piece[1].1.at.point * w[1] + piece[2].1.at.point * w[2];
        let param = piece[0].0 * w[0] + piece[1].0 * w[1] + piece[2].0 * w[2];
        let truth = match chart {
            // pieces on a mesh lie in one face: the flat point is the true point
            Chart::Face(_) => MirrorPoint {
                point: flat,
                ..self.mirror.eval(chart, param)?
            },
            Chart::Patch(patch) => {
                let normal = (piece[0].1.at.normal * w[0]
                    + piece[1].1.at.normal * w[1]
                    + piece[2].1.at.normal * w[2])
                    .normalize_or_zero();
                let view = flat - self.input.eye;
                let grazing = view.normalize_or_zero().dot(normal).abs() < GRAZING_COSINE;
                let (origin, dir) = if grazing {
                    (flat, normal)
                } else {
                    (self.input.eye, view)
                };
                let s0 = (flat - origin).dot(dir) / dir.length_squared();
                let surface = self.mirror.surface;
                let (_, _, q) = newton_pin(
                    |uv| surface.eval_patch(patch, uv),
                    origin,
                    dir,
                    param,
                    s0,
                    self.pin_tolerance,
                )?;
                MirrorPoint {
                    point: q.point,
                    normal: q.normal,
                }
            }
        };
        let uv = self.reflect(&truth).uv?;
        Some(((uv - shown) * self.input.texels).length())
    }
}

/// Bakes one reflection.
pub fn bake_reflection(input: &ReflectionInput) -> BakedMesh {
    let mut stats = BakeStats {
        method: "reflection",
        ..BakeStats::default()
    };
    let mirror = Mirror::new(input.mirror, input.resolution);
    let mirrored_eye = mirror.planar.map(|(q, n)| {
        let h = (input.eye - q).dot(n);
        input.eye - n * (2.0 * h)
    });
    let ctx = Ctx {
        input,
        mirror,
        mirrored_eye,
        rays: AtomicU64::new(0),
        pin_tolerance: SAMPLE_PIN_RELATIVE * input.mirror.scale(),
    };
    let mirror = &ctx.mirror;
    let tess = &mirror.tess;
    // Each root vertex in the chart of a triangle using it.
    let mut root_of = vec![u32::MAX; tess.vertices.len()];
    for (f, t) in tess.triangles.iter().enumerate() {
        for &k in t {
            if root_of[k as usize] == u32::MAX {
                root_of[k as usize] = f as u32;
            }
        }
    }
    let param_h = |chart: Chart, a: &SurfacePoint, b: &SurfacePoint| {
        pieces::JACOBIAN_STEP_RELATIVE
            * (mirror.param_in(chart, a) - mirror.param_in(chart, b))
                .length()
                .max(f64::MIN_POSITIVE)
    };
    let mut verts: Vec<WorkVertex> = tess
        .vertices
        .par_iter()
        .enumerate()
        .map(|(k, at)| {
            match root_of[k] {
                u32::MAX => WorkVertex {
                    at: *at,
                    orient: 0.0,
                    eval: None,
                },
                f => {
                    let chart = mirror.chart(f);
                    let t = tess.triangles[f as usize];
                    let other = &tess.vertices[t[if t[0] as usize == k { 1 } else { 0 }] as usize];
                    let p = mirror.param_in(chart, at);
                    let eval = ctx.eval(chart, p);
                    // the orientation matters only where the reflection is real
                    let real = eval.is_some_and(|e| e.uv.is_some());
                    WorkVertex {
                        at: *at,
                        orient: if real {
                            ctx.orientation(chart, p, param_h(chart, at, other))
                        } else {
                            0.0
                        },
                        eval: eval.filter(|_| matches!(chart, Chart::Patch(_))),
                    }
                }
            }
        })
        .collect();
    let mut tris = tess.triangles.clone();
    let mut roots: Vec<u32> = (0..tris.len() as u32).collect();
    // per working triangle (aligned with `tris`): its result once computed
    let mut cache: Vec<Option<TriResult>> = vec![None; tris.len()];
    let min_edge = MIN_EDGE_RELATIVE * mirror.scale;
    loop {
        let todo: Vec<usize> = (0..tris.len()).filter(|&i| cache[i].is_none()).collect();
        let made: Vec<TriResult> = todo
            .par_iter()
            .map(|&i| ctx.triangle(&verts, tris[i], roots[i], input.refine))
            .collect();
        for (i, r) in todo.into_iter().zip(made) {
            cache[i] = Some(r);
        }
        let cache_ref: Vec<&TriResult> = cache
            .iter()
            .map(|r| r.as_ref().expect("computed"))
            .collect();
        let len =
            |a: u32, b: u32| (verts[a as usize].at.point - verts[b as usize].at.point).length();
        let longest = |t: &[u32; 3]| edges(*t).iter().map(|e| len(e.0, e.1)).fold(0.0, f64::max);
        let over: Vec<bool> = cache_ref
            .iter()
            .map(|r| r.max_error > input.tolerance)
            .collect();
        let marked: Vec<bool> = tris
            .iter()
            .zip(&over)
            .zip(&cache_ref)
            .map(|((t, &over), r)| {
                if r.pieces.is_empty() || longest(t) <= min_edge {
                    return false;
                }
                ((over || r.fold) && r.uv_size > MIN_EDGE_TEXELS)
                    || (r.valid_border && r.uv_size > BORDER_EDGE_TEXELS)
            })
            .collect();
        if !input.refine
            || stats.rounds >= MAX_ROUNDS
            || tris.len() >= MAX_TRIANGLES
            || !marked.iter().any(|m| *m)
        {
            stats.unconverged = over.iter().filter(|o| **o).count();
            break;
        }
        stats.rounds += 1;
        let mut split_edges: Vec<EdgeKey> = closure(&tris, &marked, &len).into_iter().collect();
        split_edges.sort_unstable();
        // each split edge in the chart of a triangle that has it
        let wanted: HashSet<EdgeKey> = split_edges.iter().copied().collect();
        let mut edge_root: HashMap<EdgeKey, u32> = HashMap::default();
        for (t, r) in tris.iter().zip(&roots) {
            for e in edges(*t) {
                if wanted.contains(&e) {
                    edge_root.entry(e).or_insert(*r);
                }
            }
        }
        let mids: Vec<WorkVertex> = split_edges
            .par_iter()
            .map(|e| {
                let chart = mirror.chart(edge_root[e]);
                let (a, b) = (&verts[e.0 as usize].at, &verts[e.1 as usize].at);
                let p = (mirror.param_in(chart, a) + mirror.param_in(chart, b)) * 0.5;
                ctx.vertex(chart, p, param_h(chart, a, b))
                    .unwrap_or(WorkVertex {
                        at: SurfacePoint {
                            point: (a.point + b.point) * 0.5,
                            ..*a
                        },
                        orient: 0.0,
                        eval: None,
                    })
            })
            .collect();
        let mut midpoints: HashMap<EdgeKey, u32> = HashMap::default();
        for (e, m) in split_edges.into_iter().zip(mids) {
            verts.push(m);
            midpoints.insert(e, verts.len() as u32 - 1);
        }
        let len =
            |a: u32, b: u32| (verts[a as usize].at.point - verts[b as usize].at.point).length();
        let (next, parent) = split(&tris, &midpoints, &len);
        roots = parent.iter().map(|&p| roots[p]).collect();
        // a triangle that was not split keeps its result
        cache = next
            .iter()
            .zip(&parent)
            .map(|(t, &p)| if *t == tris[p] { cache[p].take() } else { None })
            .collect();
        tris = next;
    }
    // kept triangles whose sampling stopped early are measured in full
    let results: Vec<TriResult> = tris
        .par_iter()
        .zip(&roots)
        .zip(cache.par_iter_mut())
        .filter_map(|((t, &root), r)| match r.take() {
            Some(r) if r.partial => Some(ctx.triangle(&verts, *t, root, false)),
            other => other,
        })
        .collect();
    let results: Vec<TriResult> = results
        .into_iter()
        .filter(|r| !(r.fold && r.max_error > input.tolerance))
        .collect();
    stats.border_edges = results.iter().filter(|r| r.border).count();
    stats.rays = ctx.rays.load(Ordering::Relaxed);
    assemble(&results, input.reflectance, stats)
}

/// Bakes one reflection over the frames of a clip, the frames in parallel.
pub fn bake_reflection_clip(inputs: &[ReflectionInput]) -> Vec<BakedMesh> {
    inputs.par_iter().map(bake_reflection).collect()
}

/// One indexed mesh from the pieces: vertices merged where they are bit for bit the same point
/// with the same UV, triangles wound to agree with the normals.
fn assemble(results: &[TriResult], reflectance: f64, mut stats: BakeStats) -> BakedMesh {
    let mut index: HashMap<[u64; 5], u32> = HashMap::default();
    let mut mesh = BakedMesh::default();
    let mut samples = Vec::new();
    for r in results {
        samples.extend_from_slice(&r.samples);
        stats.error_fallbacks += r.fallbacks;
        for piece in &r.pieces {
            let ids = piece.map(|v| {
                let p = v.at.point;
                let key = [p.x, p.y, p.z, v.uv.x, v.uv.y].map(f64::to_bits);
                *index.entry(key).or_insert_with(|| {
                    mesh.vertices.push(v);
                    mesh.shade.push(reflectance.clamp(0.0, 1.0));
                    mesh.vertices.len() as u32 - 1
                })
            });
            if ids[0] == ids[1] || ids[1] == ids[2] || ids[2] == ids[0] {
                continue;
            }
            let [a, b, c] = ids.map(|i| mesh.vertices[i as usize].at);
            let face = (b.point - a.point).cross(c.point - a.point);
            if !(face.length_squared() > 0.0) {
                continue;
            }
            let normals = a.normal + b.normal + c.normal;
            mesh.triangles.push(if face.dot(normals) >= 0.0 {
                ids
            } else {
                [ids[0], ids[2], ids[1]]
            });
        }
    }
    let (max, p99) = summarize(&mut samples);
    stats.error_max = max;
    stats.error_p99 = p99;
    stats.triangles = mesh.triangles.len();
    mesh.stats = stats;
    mesh
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A picture straight above a horizontal mirror, the eye beside it: the mirrored eye is below
    /// the mirror, the reflected ray runs up to the picture, and each failed test of the module
    /// docs makes the reflection not real.
    #[test]
    fn reflect_follows_the_mirrored_eye_and_rejects_what_is_not_real() {
        let picture =
            SlideFrame::new(DVec3::new(0.0, 0.0, 4.0), DVec3::Z, DVec3::Y, 0.0, 2.0, 2.0).unwrap();
        let eye = DVec3::new(-2.0, 0.0, 2.0);
        let r = DVec3::new(-1.0, 0.0, 0.0);
        let got = reflect(eye, &picture, r, DVec3::Z);
        assert_eq!(got.mirrored_eye, DVec3::new(-2.0, 0.0, -2.0));
        // E' -> R continued meets z = 4 at x = -2 + 1 * (6 / 2) = 1
        assert!((got.picture_point - DVec3::new(1.0, 0.0, 4.0)).length() < 1e-15);
        assert!(got.value > 0.0);
        let uv = got.uv.unwrap();
        assert!((picture.point_at(uv) - got.picture_point).length() < 1e-14);
        // the mirror seen from behind
        assert!(reflect(eye, &picture, r, -DVec3::Z).uv.is_none());
        // the picture faces away (its front is up)
        let away = SlideFrame::new(picture.center, -DVec3::Z, DVec3::Y, 0.0, 2.0, 2.0).unwrap();
        assert!(reflect(eye, &away, r, DVec3::Z).uv.is_none());
        // the mirror point behind the picture's plane
        assert!(
            reflect(eye, &picture, DVec3::new(-1.0, 0.0, 5.0), DVec3::Z)
                .uv
                .is_none()
        );
        // the reflected ray runs away from the picture (mirror facing down, eye below)
        let low_eye = DVec3::new(-2.0, 0.0, -2.0);
        assert!(reflect(low_eye, &picture, r, -DVec3::Z).uv.is_none());
    }
}
