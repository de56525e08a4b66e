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
use super::refine::{EdgeKey, Refinable, RefineLimits, refine};
use super::{BakeStats, BakedMesh};
use crate::geom::SlideFrame;
use crate::progress::Silent;
use crate::surface::{PosedSurface, SurfaceParam, SurfacePoint, newton_pin};
use mirror::{Chart, Mirror, MirrorPoint};
use pieces::{Triangle, folded};

/// Refinement stops splitting a working triangle whose longest edge is below this fraction of
/// the mirror's size (a fold or a validity border that never gets small in texels).
pub const MIN_EDGE_RELATIVE: f64 = 1e-7;
/// Error samples find their true mirror point to this fraction of the mirror's size: a point
/// that far off moves the exact UV by about this fraction of the picture times the map's
/// magnification, far below the texel fractions measured.
pub const SAMPLE_PIN_RELATIVE: f64 = 1e-10;

/// Everything a reflection bake needs at one instant.
pub struct ReflectionInput<'a> {
    /// The mirror surface, posed at this instant.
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
    /// The chart parameter (`(u, v)` of a patch, `(b1, b2)` of a mesh face).
    pub param: DVec2,
    /// The mirror point and its true normal there.
    pub at: MirrorPoint,
    /// The validity value of [`Reflected::value`]: the reflection is real where it is positive.
    pub value: f64,
    /// The picture UV the point shows, where the reflection is real.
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

    /// Clips working triangle `t` and measures its pieces' error. With `early: Some(min_span)`,
    /// sampling stops at the first sample above the tolerance when the pieces span more than
    /// `min_span` texels, so the triangle will be split anyway (its pieces are then `partial`: a
    /// lower bound of its error, re-measured in full if it is kept).
    fn triangle(
        &self,
        verts: &[WorkVertex],
        t: [u32; 3],
        root: u32,
        early: Option<f64>,
    ) -> TriResult {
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
        let will_split = early.is_some_and(|min_span| r.uv_size > min_span);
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
    let ctx = Ctx::new(input);
    let verts = starting_vertices(&ctx);
    let tris = ctx.mirror.tess.triangles.clone();
    let mut work = MirrorWork {
        min_edge: MIN_EDGE_RELATIVE * ctx.mirror.scale,
        ctx,
        verts,
        limits: RefineLimits::DEFAULT,
    };
    let refined = refine(&mut work, tris, input.refine, &Silent, &mut stats);
    let results: Vec<TriResult> = refined
        .measured
        .into_iter()
        .filter(|r| !(r.fold && r.max_error > input.tolerance))
        .collect();
    stats.border_edges = results.iter().filter(|r| r.border).count();
    stats.rays = work.ctx.rays.load(Ordering::Relaxed);
    assemble(&results, input.reflectance, stats)
}

impl<'a, 'b> Ctx<'a, 'b> {
    fn new(input: &'a ReflectionInput<'b>) -> Self {
        let mirror = Mirror::new(input.mirror, input.resolution);
        let mirrored_eye = mirror.planar.map(|(q, n)| {
            let h = (input.eye - q).dot(n);
            input.eye - n * (2.0 * h)
        });
        Ctx {
            input,
            mirror,
            mirrored_eye,
            rays: AtomicU64::new(0),
            pin_tolerance: SAMPLE_PIN_RELATIVE * input.mirror.scale(),
        }
    }

    /// The central-difference step for the map's orientation between points `a` and `b` in
    /// `chart` ([`pieces::JACOBIAN_STEP_RELATIVE`] of their distance in the chart).
    fn param_step(&self, chart: Chart, a: &SurfacePoint, b: &SurfacePoint) -> f64 {
        pieces::JACOBIAN_STEP_RELATIVE
            * (self.mirror.param_in(chart, a) - self.mirror.param_in(chart, b))
                .length()
                .max(f64::MIN_POSITIVE)
    }
}

/// The working vertices of the mirror's own tessellation, each evaluated in the chart of the
/// first triangle using it.
fn starting_vertices(ctx: &Ctx) -> Vec<WorkVertex> {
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
    tess.vertices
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
                            ctx.orientation(chart, p, ctx.param_step(chart, at, other))
                        } else {
                            0.0
                        },
                        eval: eval.filter(|_| matches!(chart, Chart::Patch(_))),
                    }
                }
            }
        })
        .collect()
}

/// The mirror's working mesh as the refinement driver sees it: its triangles, each evaluated in
/// the chart of its root (the mirror triangle it descends from), measured by [`Ctx::triangle`].
/// Edge lengths are the mirror's own. Marked, where a triangle has pieces and its longest edge
/// is above `min_edge`: triangles above the tolerance or folded whose pieces span more than
/// [`RefineLimits::min_edge_texels`], and triangles crossed by the validity border whose pieces
/// span more than [`RefineLimits::border_edge_texels`]. (The picture's edges need no such rule:
/// a border piece's chord off the true edge shows as texture error at its edge midpoint sample,
/// which refinement already bounds.)
struct MirrorWork<'a, 'b> {
    ctx: Ctx<'a, 'b>,
    verts: Vec<WorkVertex>,
    /// [`MIN_EDGE_RELATIVE`] of the mirror's size.
    min_edge: f64,
    limits: RefineLimits,
}

impl MirrorWork<'_, '_> {
    /// The midpoint of working edge `e` in `chart`: halfway in the chart's parameters (halfway
    /// along the chord where the chart has no point there).
    fn midpoint(&self, chart: Chart, e: EdgeKey) -> WorkVertex {
        let (a, b) = (&self.verts[e.0 as usize].at, &self.verts[e.1 as usize].at);
        let mirror = &self.ctx.mirror;
        let p = (mirror.param_in(chart, a) + mirror.param_in(chart, b)) * 0.5;
        self.ctx
            .vertex(chart, p, self.ctx.param_step(chart, a, b))
            .unwrap_or(WorkVertex {
                at: SurfacePoint {
                    point: (a.point + b.point) * 0.5,
                    ..*a
                },
                orient: 0.0,
                eval: None,
            })
    }
}

impl Refinable for MirrorWork<'_, '_> {
    type Measured = TriResult;

    fn limits(&self) -> &RefineLimits {
        &self.limits
    }

    fn edge_length(&self, a: u32, b: u32) -> f64 {
        (self.verts[a as usize].at.point - self.verts[b as usize].at.point).length()
    }

    /// Sampling stops early whenever refinement is on (see [`Ctx::triangle`]);
    /// [`Refinable::complete`] measures in full what is kept.
    fn measure(&self, t: [u32; 3], root: u32, _may_split: bool) -> TriResult {
        let early = self.ctx.input.refine.then_some(self.limits.min_edge_texels);
        self.ctx.triangle(&self.verts, t, root, early)
    }

    fn above_tolerance(&self, r: &TriResult) -> bool {
        r.max_error > self.ctx.input.tolerance
    }

    fn marked(&self, t: [u32; 3], r: &TriResult) -> bool {
        if r.pieces.is_empty() || self.longest_edge_length(t) <= self.min_edge {
            return false;
        }
        ((self.above_tolerance(r) || r.fold) && r.uv_size > self.limits.min_edge_texels)
            || (r.valid_border && r.uv_size > self.limits.border_edge_texels)
    }

    /// Each split edge is evaluated in the chart of the first triangle that has it.
    fn add_midpoints(
        &mut self,
        edges: &[EdgeKey],
        triangles: &[[u32; 3]],
        roots: &[u32],
        _stats: &mut BakeStats,
    ) -> Vec<u32> {
        let wanted: HashSet<EdgeKey> = edges.iter().copied().collect();
        let mut edge_root: HashMap<EdgeKey, u32> = HashMap::default();
        for (t, r) in triangles.iter().zip(roots) {
            for e in super::refine::edges(*t) {
                if wanted.contains(&e) {
                    edge_root.entry(e).or_insert(*r);
                }
            }
        }
        let mids: Vec<WorkVertex> = edges
            .par_iter()
            .map(|e| self.midpoint(self.ctx.mirror.chart(edge_root[e]), *e))
            .collect();
        mids.into_iter()
            .map(|m| {
                self.verts.push(m);
                self.verts.len() as u32 - 1
            })
            .collect()
    }

    /// Kept triangles whose sampling stopped early are measured in full.
    fn complete(&self, t: [u32; 3], root: u32, r: TriResult) -> TriResult {
        if r.partial {
            self.ctx.triangle(&self.verts, t, root, None)
        } else {
            r
        }
    }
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
