//! The error as written (design.md, "Error"): a viewer gets the `f32` values of the file, not
//! the bake's `f64` ones, so each baked item's texture error is measured again on what it
//! composes from them: every mesh node's translation plus its `f32` offsets (and morph deltas,
//! [`crate::export::written_frames`]), the `f32` UVs, and the eye where the camera node's `f32`
//! translation puts it ([`crate::export::written_point`]) for the bakes that depend on the eye
//! (a reflection, an illusion cloud; a projection lies on its surface whoever looks, so its
//! samples are taken from the scene's eye, as the bake took them). The probe is the bake's own
//! ([`ErrorProbe`]) for projections and reflections; the illusion cloud, which does not lie on
//! the surface, is seen along the written eye's rays ([`cloud_triangle`]).
//!
//! A triangle whose corners writing moves so little that a first-order bound on the change of
//! any of its samples' errors ([`rounding_bound`]: the UVs' move in texels plus the corners'
//! move times the triangle's texels per metre over the grazing cosine, doubled) is within the
//! probe's own accuracy ([`PROBE_ACCURACY_TEXELS`]) is not probed again: nothing measurable
//! can change there (on the 120-frame demo every triangle of every frame, bound 9.1e-4 texels,
//! so the re-measure costs one pass over the written values; `written/tests.rs` checks the bound
//! against the probe on moved corners of real bakes). Each sample of the other triangles is
//! measured twice by the same probe, on the unrounded and on the written values; the largest
//! increase is what writing adds ([`WrittenError::added`]; none where it is within the probe's
//! own accuracy), and the error as written is the bake's own figure plus that. (Measuring both with one probe keeps the difference
//! between a bake's own measure of its pieces and this probe's of the final triangles out of
//! the figure.) Where writing takes the error past the tolerance (so `f32`, not the bake, is at
//! fault), or leaves most samples without a true point, the bake is refused as bad input
//! ([`refusal`]): the scene is too far from the origin for `f32` at its size, and the message
//! names the key that puts it there. With `compress = "quantize"` the same probe measures what
//! the quantized integers decode to ([`measure_quantized`]), sample by sample: the error after
//! quantizing is each sample's own error plus its own increase ([`WrittenError::error_max`]),
//! and that figure decides whether a mesh is written quantized. The probe turns the corners'
//! normals to one side before blending them ([`oriented`]).

use std::ops::Range;

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::ClipInputs;
use crate::bake::BakedMesh;
use crate::bake::error::{
    ErrorProbe, GRAZING_COSINE, PROBE_ACCURACY_TEXELS, UvVertex, cloud_triangle,
};
use crate::bake::reflection::reflect;
use crate::export::{
    ExportError, ExportMesh, quantized_frames, texture_stretch, written_frames, written_point,
};
use crate::scene::check::MAX_COORDINATE;
use crate::scene::{ProjectionMethod, Scene, SceneError, SurfaceKind, Vector};

/// What writing `f32` does to an item's texture error, texels.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WrittenError {
    /// The largest increase of a sample's error, as written against unrounded; 0 when within
    /// the probe's own accuracy ([`PROBE_ACCURACY_TEXELS`]: no change measured).
    pub added: f64,
    /// Samples whose true point could not be found as written (error 0 taken).
    pub fallbacks: u64,
    /// Samples of the triangles measured (probed or bounded).
    pub samples: u64,
    /// Triangles (summed over the frames) whose [`rounding_bound`] was within the probe's
    /// accuracy: not probed, counted as unchanged.
    pub skipped: u64,
    /// Triangles (summed over the frames) probed twice.
    pub probed: u64,
    /// The largest [`rounding_bound`] of a skipped triangle, texels.
    pub bound: f64,
    /// The largest error the probe measured on the probed triangles unrounded, texels.
    pub before_max: f64,
    /// The largest error the probe measured on the probed triangles as written, texels.
    pub after_max: f64,
    /// The error as written, sample by sample: each probed sample's own error (the probe's,
    /// unrounded, capped at its frame's bake error where the probe measures more on the final
    /// triangle than the bake did on its pieces) plus its own increase; a frame with triangles
    /// not probed counts its bake error for them. The largest over the frames, texels.
    pub error_max: f64,
}

/// `uv` as the `f32` a file holds, widened back.
fn uv_f32(uv: DVec2) -> DVec2 {
    DVec2::new(f64::from(uv.x as f32), f64::from(uv.y as f32))
}

/// Written values of one mesh: every frame's world positions, the UVs, the triangles, and the
/// item frames it shows.
type Values<'m> = (Vec<Vec<DVec3>>, Vec<DVec2>, &'m [[u32; 3]], Range<usize>);

/// Measures the item whose frames `baked` (baked from `inputs`) were encoded as `meshes`, mesh
/// `j` showing the frames `ranges[j]`, as a float file holds them.
pub(super) fn measure(
    inputs: &ClipInputs<'_>,
    baked: &[BakedMesh],
    meshes: &[ExportMesh],
    ranges: &[Range<usize>],
) -> Result<WrittenError, ExportError> {
    let mut values = Vec::with_capacity(meshes.len());
    for (m, r) in meshes.iter().zip(ranges) {
        let uvs: Vec<DVec2> = m.uvs.iter().flatten().map(|&w| uv_f32(w)).collect();
        values.push((written_frames(m)?, uvs, m.triangles.as_slice(), r.clone()));
    }
    Ok(measure_values(inputs, baked, &values))
}

/// What quantizing adds to each of `meshes` (as [`measure`] takes them), measured by the same
/// probe on what a viewer decodes ([`quantized_frames`]): `(mesh name, the largest increase of
/// a sample's error, the error after quantizing)`, texels ([`WrittenError::error_max`]).
pub(super) fn measure_quantized(
    inputs: &ClipInputs<'_>,
    baked: &[BakedMesh],
    meshes: &[ExportMesh],
    ranges: &[Range<usize>],
) -> Result<Vec<(String, f64, f64)>, ExportError> {
    let mut out = Vec::with_capacity(meshes.len());
    for (m, r) in meshes.iter().zip(ranges) {
        if let Some((frames, uvs)) = quantized_frames(m)? {
            let values = [(frames, uvs, m.triangles.as_slice(), r.clone())];
            let w = measure_values(inputs, baked, &values);
            out.push((m.name.clone(), w.added, w.error_max));
        }
    }
    Ok(out)
}

/// [`frame_error`] over every frame of `values`, gathered; an increase within the probe's own
/// accuracy counts as none.
fn measure_values(
    inputs: &ClipInputs<'_>,
    baked: &[BakedMesh],
    values: &[Values<'_>],
) -> WrittenError {
    let mut jobs = Vec::new();
    for (frames, uvs, triangles, r) in values {
        for f in r.clone() {
            let k = (f - r.start).min(frames.len() - 1);
            jobs.push((f, &frames[k], uvs, *triangles));
        }
    }
    let per_frame: Vec<WrittenError> = jobs
        .into_par_iter()
        .map(|(f, points, uvs, triangles)| {
            frame_error(
                inputs,
                f,
                &baked[f.min(baked.len() - 1)],
                points,
                uvs,
                triangles,
            )
        })
        .collect();
    let mut w = per_frame
        .iter()
        .fold(WrittenError::default(), |a, w| WrittenError {
            added: a.added.max(w.added),
            fallbacks: a.fallbacks + w.fallbacks,
            samples: a.samples + w.samples,
            skipped: a.skipped + w.skipped,
            probed: a.probed + w.probed,
            bound: a.bound.max(w.bound),
            before_max: a.before_max.max(w.before_max),
            after_max: a.after_max.max(w.after_max),
            error_max: a.error_max.max(w.error_max),
        });
    if w.added <= PROBE_ACCURACY_TEXELS {
        w.added = 0.0;
    }
    w
}

/// How far above its first-order estimate the bound on what rounding does to a sample's error
/// is taken ([`rounding_bound`]): for the exact map's stretch against the triangle's linear one,
/// which refinement keeps within the tolerance over the triangle, and the eye ray's lever
/// between the sample and its true point.
pub const ROUNDING_BOUND_SAFETY: f64 = 2.0;

/// A bound, in texels, on how far writing `written` for the triangle `baked` (the same corners,
/// unrounded) moves the error of any of its samples, by first order: the shown UV moves by at
/// most the farthest a corner's UV moved (times the image size `texels`); the sample moves by at
/// most the farthest a corner moved, its true point (on the eye's ray through it, or along the
/// normal on a silhouette) by at most that over [`GRAZING_COSINE`], and the exact UV there by the
/// triangle's own texels per metre ([`texture_stretch`]), times [`ROUNDING_BOUND_SAFETY`].
/// Infinite for a triangle without area (no stretch to bound it by).
pub fn rounding_bound(baked: [&UvVertex; 3], written: [&UvVertex; 3], texels: DVec2) -> f64 {
    let stretch = texture_stretch(baked.map(|v| v.at.point), baked.map(|v| v.uv), texels);
    if !(stretch > 0.0 && stretch.is_finite()) {
        return f64::INFINITY;
    }
    let (mut du, mut dp) = (0.0_f64, 0.0_f64);
    for (a, b) in baked.iter().zip(&written) {
        du = du.max(((b.uv - a.uv) * texels).length());
        dp = dp.max((b.at.point - a.at.point).length());
    }
    du + ROUNDING_BOUND_SAFETY * stretch * dp / GRAZING_COSINE
}

/// The image size in texels of the item's frame `f`.
fn texels(inputs: &ClipInputs<'_>, f: usize) -> DVec2 {
    match inputs {
        ClipInputs::Projection(inp) => inp[f.min(inp.len() - 1)].texels,
        ClipInputs::Reflection(inp) => inp[f.min(inp.len() - 1)].texels,
        ClipInputs::Illusion(inp) => inp[f.min(inp.len() - 1)].projection.texels,
    }
}

/// Whether every triangle of frame `f` is probed, none bounded: a reflection's frame whose eye
/// writing moves (its exact UVs depend on it; see the module doc), and an illusion cloud, off
/// the surface, for which the bound does not hold (`written/tests.rs`: corners moved by 1 mm
/// change the cloud probe's figure by up to 17 times the bound).
fn probe_all(inputs: &ClipInputs<'_>, f: usize) -> bool {
    let moved = |e: DVec3| written_point(e).is_none_or(|w| w != e);
    match inputs {
        ClipInputs::Projection(_) => false,
        ClipInputs::Reflection(inp) => moved(inp[f.min(inp.len() - 1)].eye),
        ClipInputs::Illusion(_) => true,
    }
}

/// Frame `f` of `mesh` with its vertices moved to `points` and UVs `uvs` (as written), sample
/// by sample: each triangle whose [`rounding_bound`] is within the probe's accuracy is counted
/// as unchanged without probing; the others are measured twice by the same probe, unrounded and
/// as written.
fn frame_error(
    inputs: &ClipInputs<'_>,
    f: usize,
    mesh: &BakedMesh,
    points: &[DVec3],
    uvs: &[DVec2],
    triangles: &[[u32; 3]],
) -> WrittenError {
    let written: Vec<UvVertex> = mesh
        .vertices
        .iter()
        .zip(points)
        .zip(uvs)
        .map(|((v, &p), &uv)| {
            let mut w = *v;
            w.at.point = p;
            w.uv = uv;
            w
        })
        .collect();
    let mut result = WrittenError::default();
    let (texels, probe_all) = (texels(inputs, f), probe_all(inputs, f));
    let (mut before, mut after) = ([0.0; 7], [0.0; 7]);
    let kept = triangles
        .iter()
        .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2]);
    for t in kept {
        let v0 = t.map(|i| &mesh.vertices[i as usize]);
        let v1 = t.map(|i| &written[i as usize]);
        result.samples += 7;
        let bound = rounding_bound(v0, v1, texels);
        if !probe_all && bound <= PROBE_ACCURACY_TEXELS {
            result.skipped += 1;
            result.bound = result.bound.max(bound);
            continue;
        }
        result.probed += 1;
        let (o0, o1) = (oriented(v0), oriented(v1));
        probe(inputs, f, [&o0[0], &o0[1], &o0[2]], &mut before, false);
        let fell_back = probe(inputs, f, [&o1[0], &o1[1], &o1[2]], &mut after, true);
        result.fallbacks += u64::from(fell_back);
        let cap = mesh.stats.error_max;
        for (b, a) in before.iter().zip(&after) {
            result.added = result.added.max(a - b);
            result.before_max = result.before_max.max(*b);
            result.after_max = result.after_max.max(*a);
            result.error_max = result.error_max.max(b.min(cap) + (a - b));
        }
    }
    if result.skipped > 0 {
        result.error_max = result.error_max.max(mesh.stats.error_max);
    }
    result
}

/// The corners of a triangle with their normals turned to the side of the first's: a bake may
/// give a vertex its surface normal the other way round (a graph's border vertex on a shadow's
/// edge, `scenes/hump.toml`), and the probe blends the corners' normals, which then cancel (a
/// sample between them measured along a wrong normal, 2.35 texels where the bake measured its
/// piece at 0.400). The orientation of a normal means nothing to the error: a viewer shows the
/// unlit picture on either side.
fn oriented(v: [&UvVertex; 3]) -> [UvVertex; 3] {
    let n0 = v[0].at.normal;
    v.map(|x| {
        let mut x = *x;
        if x.at.normal.dot(n0) < 0.0 {
            x.at.normal = -x.at.normal;
        }
        x
    })
}

/// The errors at the samples of triangle `v` of frame `f` into `out`, by the probe of the
/// item's kind (see the module doc; `written`: the eye as the camera node puts it, for the
/// bakes that depend on it); returns the fallbacks.
fn probe(
    inputs: &ClipInputs<'_>,
    f: usize,
    v: [&UvVertex; 3],
    out: &mut [f64; 7],
    written: bool,
) -> u32 {
    let eye_of = |e: DVec3| {
        if written {
            written_point(e).unwrap_or(e)
        } else {
            e
        }
    };
    match inputs {
        ClipInputs::Projection(inp) => {
            let input = &inp[f.min(inp.len() - 1)];
            ErrorProbe {
                flat_pieces_exact: input.method == ProjectionMethod::Surface,
                surface: input.surface,
                eye: input.eye,
                exact_uv: |p| input.exact_uv(p),
                texels: input.texels,
            }
            .triangle(v, out)
            .fallbacks
        }
        ClipInputs::Reflection(inp) => {
            let input = &inp[f.min(inp.len() - 1)];
            let eye = eye_of(input.eye);
            ErrorProbe {
                flat_pieces_exact: true,
                surface: input.mirror,
                eye,
                exact_uv: |_| None,
                texels: input.texels,
            }
            .triangle_with(v, out, |q| {
                reflect(eye, &input.picture, q.point, q.normal).uv
            })
            .fallbacks
        }
        ClipInputs::Illusion(inp) => {
            let input = &inp[f.min(inp.len() - 1)].projection;
            cloud_triangle(
                input.surface,
                input.intersect,
                eye_of(input.eye),
                |p| input.exact_uv(p),
                input.texels,
                v.map(|x| (x.at.point, x.uv)),
                out,
            )
            .fallbacks
        }
    }
}

/// The scene's placing keys (eye, slides, lamps, surfaces and their translations).
fn placing_keys(scene: &Scene) -> Vec<&Vector> {
    let mut keys: Vec<&Vector> = Vec::new();
    keys.extend(scene.eye.position.iter());
    keys.extend(scene.eye.target.iter());
    keys.extend(scene.slides.iter().map(|s| &s.center));
    keys.extend(scene.projectors.iter().map(|p| &p.light));
    for s in &scene.surfaces {
        keys.extend(s.transform.iter().map(|t| &t.translate));
        keys.extend(match &s.kind {
            SurfaceKind::Sphere { center, .. }
            | SurfaceKind::Torus { center, .. }
            | SurfaceKind::Plane { center, .. }
            | SurfaceKind::Box { center, .. } => Some(center),
            _ => None,
        });
    }
    keys
}

/// The times of the scene's frames, `i / fps`.
fn frame_times(scene: &Scene) -> Vec<f64> {
    (0..scene.output.frames.max(1))
        .map(|i| f64::from(i) / scene.output.fps)
        .collect()
}

/// The scene's placing key farthest from the origin in any frame (eye, slides, lamps,
/// surfaces): its key, line and distance in metres.
fn farthest_key(scene: &Scene) -> Option<(String, usize, f64)> {
    let times = frame_times(scene);
    placing_keys(scene)
        .into_iter()
        .map(|v| {
            let far = times.iter().fold(0.0_f64, |far, &t| {
                let p = DVec3::from_array(v.xyz.each_ref().map(|s| s.expr.eval(&[t])));
                far.max(p.abs().max_element())
            });
            (v.key.clone(), v.line, far)
        })
        .filter(|k| k.2.is_finite())
        .max_by(|a, b| a.2.total_cmp(&b.2))
}

/// Bad input when a placing coordinate that moves (an expression of `t`) is not finite or passes
/// [`MAX_COORDINATE`] in some frame, as a constant one is refused at load: the component's key
/// and line, the frame and the value. Checked before the poses are built (a pose that far out
/// would make the bake run without bound).
pub(super) fn check_moving_coordinates(scene: &Scene) -> Result<(), SceneError> {
    let times = frame_times(scene);
    for v in placing_keys(scene) {
        for c in &v.xyz {
            if c.expr.is_constant() {
                // checked at load
                continue;
            }
            for (i, &t) in times.iter().enumerate() {
                let x = c.expr.eval(&[t]);
                if !(x.abs() <= MAX_COORDINATE) {
                    return Err(SceneError::Invalid {
                        path: scene.path.clone(),
                        line: c.line,
                        key: c.key.clone(),
                        message: format!(
                            "is {x:e} at frame {i} (t = {t} s); expected a coordinate within \
                             +-{MAX_COORDINATE:e} m in every frame (squares and products of \
                             larger ones overflow, and float32 cannot place anything there)"
                        ),
                    });
                }
            }
        }
    }
    Ok(())
}

/// Which bake of an item `ItemSink::add` is given.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Pass {
    /// The first, at the scene's tolerance: it may ask for a tighter one ([`Again`]).
    First,
    /// A tighter one that quantization asked for: written only where its quantized error fits.
    Quantize,
    /// Written as it is (`f32` where quantizing it would not fit).
    Last,
}

/// Why `ItemSink::add` wrote nothing, with the tolerance to bake the item again at.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Again {
    /// Writing `f32` took the error past the tolerance.
    F32(f64),
    /// Quantizing took the error past the tolerance.
    Quantize(f64),
}

/// Whether the item whose meshes quantizing measured `q` ([`measure_quantized`]) must be baked
/// again (or, on a [`Pass::Quantize`] bake, the first bake written instead): where the error
/// after quantizing passes `tolerance`, on the first bake, at the tolerance less 1.25 times the
/// largest increase quantizing gave a sample (if that is at least half the tolerance).
pub(super) fn quantize_again(
    q: &[(String, f64, f64)],
    tolerance: f64,
    pass: Pass,
) -> Option<Again> {
    let worst = q.iter().map(|m| m.2).fold(0.0, f64::max);
    if worst <= tolerance {
        return None;
    }
    let added = q.iter().map(|m| m.1).fold(0.0, f64::max);
    let tighter = tolerance - 1.25 * added;
    match pass {
        Pass::First if tighter >= 0.5 * tolerance => Some(Again::Quantize(tighter)),
        Pass::Quantize => Some(Again::Quantize(tolerance)),
        _ => None,
    }
}

/// Bad input when the bake's own error `baked` plus what writing measurably added passes
/// `tolerance`, or when most samples as written find no true point: `f32` cannot hold item
/// `node` this far out (the caller has already baked it again to a tighter tolerance where
/// writing added less than half the tolerance).
pub(super) fn refusal(
    scene: &Scene,
    node: &str,
    written: &WrittenError,
    baked: f64,
    tolerance: f64,
) -> Option<SceneError> {
    let unmeasured = written.samples > 0 && 2 * written.fallbacks > written.samples;
    let error = baked + written.added;
    let over = error > tolerance && written.added > 0.0;
    if !(over || unmeasured) {
        return None;
    }
    let (key, line, far) = farthest_key(scene).unwrap_or(("eye.position".into(), 0, 0.0));
    let step = f64::from((far as f32).next_up()) - f64::from(far as f32);
    let what = if unmeasured {
        format!(
            "its texture error cannot be measured: {} of {} samples found no true point",
            written.fallbacks, written.samples
        )
    } else {
        format!(
            "it shows a texture error of {error:.3} texels (the bake's own {baked:.3}), over \
             the tolerance of {tolerance} texels"
        )
    };
    Some(SceneError::Invalid {
        path: scene.path.clone(),
        line,
        key,
        message: format!(
            "places the scene {far:.3e} m from the origin, where float32 (what glTF stores) \
             steps by {step:.3e} m: written, {node} is wrong there ({what}); expected the \
             scene nearer the origin, or a larger tolerance"
        ),
    })
}

#[cfg(test)]
mod tests;
