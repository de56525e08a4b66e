//! `[output] compress = "quantize"`: vertex data as KHR_mesh_quantization integers, each mesh
//! only when the texture error it then shows stays within the tolerance.
//!
//! What is written, per mesh (all normalized integers, so a viewer reads `q / q_max`):
//!
//! - POSITION and the morph deltas: SHORT, `p = c + s q / 32767` with the mesh node's
//!   translation `c` (the centre of the box around every frame's vertices) and uniform scale `s`
//!   (the largest distance of a vertex coordinate from `c` or of a delta from 0), so the step is
//!   `s / 32767`; a uniform scale leaves the normals' directions alone. A node shown and hidden
//!   by STEP scale keys is shown at scale `s`.
//! - NORMAL: BYTE, `n = q / 127` (a viewer renormalizes).
//! - TEXCOORD_0: UNSIGNED_SHORT, `uv = q / 65535`, when every UV is in `0..=1` (else float).
//! - COLOR_0: UNSIGNED_BYTE, `g = q / 255` (the 8 bits of the slide image itself).
//!
//! **The error after quantizing** is measured on what is written: at every vertex of every
//! triangle of every frame, the texels its UV moved, `|(du W, dv H)|`, plus the texels its
//! position moved, `|dp|` times the triangle's own texture scale (the largest stretch of its
//! affine map from the triangle's plane to texels, the first-order change of the picture a
//! viewer shows there); a triangle's largest added error bounds the added error inside it, the
//! barycentric mix of its vertices'. The bake's own error (its extras) plus that is the error
//! after quantizing; a mesh for which it would pass the tolerance keeps its float data. Where
//! the run measured the error with the bake's own probe on the dequantized values, sample by
//! sample ([`quantized_frames`], [`super::super::ExportScene::quantization_measured`]), those
//! figures are taken instead of these first-order ones.

use glam::{DMat2, DVec2, DVec3};

use super::super::{
    ExportError, ExportMaterial, ExportMesh, ExportScene, QuantizedMesh, WriteStats,
};
use super::meshes::Prepared;

/// Largest SHORT normalized magnitude.
const Q16: f64 = 32767.0;
/// Largest UNSIGNED_SHORT normalized value.
const QU16: f64 = 65535.0;

/// One mesh's quantized vertex data and the node transform that restores it.
#[derive(PartialEq)]
pub(super) struct Quantized {
    /// The node's translation `c` (glTF frame).
    pub(super) translation: [f32; 3],
    /// The node's uniform scale `s`.
    pub(super) scale: f32,
    pub(super) positions: Vec<[i16; 3]>,
    pub(super) normals: Vec<[i8; 3]>,
    /// `None`: the UVs stay float (some outside 0..=1).
    pub(super) uvs: Option<Vec<[u16; 2]>>,
    pub(super) colors: Option<Vec<[u8; 3]>>,
    pub(super) morph_deltas: Vec<Vec<[i16; 3]>>,
}

/// Quantizes mesh `p` unless that would take its texture error past `tolerance`; says what it
/// measured either way. `measured`: the added error and the error after quantizing as the
/// bake's probe measured them on the dequantized values, sample by sample (run's figures),
/// taken instead of the first-order ones.
pub(super) fn quantize(
    p: &Prepared<'_>,
    scene: &ExportScene,
    tolerance: f64,
    measured: Option<(f64, f64)>,
) -> (Option<Quantized>, QuantizedMesh) {
    let (translation, scale) = frame_box(p);
    let q = encode(p, translation, scale);
    let texels = match p.src.material {
        ExportMaterial::Textured { image } => {
            let img = &scene.images[image];
            Some(DVec2::new(f64::from(img.width), f64::from(img.height)))
        }
        ExportMaterial::Plain { .. } => None,
    };
    let added = texels.map(|t| measured.map_or_else(|| added_error(p, &q, t), |m| m.0));
    let baked = baked_error(p);
    let error = match (measured, baked, added) {
        (Some(m), _, Some(_)) => Some(m.1),
        (None, Some(b), Some(a)) => Some(b + a),
        (_, None, Some(a)) => Some(a),
        _ => None,
    };
    let kept = error.is_none_or(|e| e <= tolerance);
    let report = QuantizedMesh {
        mesh: p.src.name.clone(),
        position_step: f64::from(scale) / Q16,
        uv_quantized: q.uvs.is_some(),
        added_error_texels: added,
        error_texels: error,
        quantized: kept,
    };
    (kept.then_some(q), report)
}

/// The bake's own largest texture error, from the mesh's extras
/// (`slidecast.error_texels.max`), if it has one.
fn baked_error(p: &Prepared<'_>) -> Option<f64> {
    p.src.extras.as_ref()?["slidecast"]["error_texels"]["max"].as_f64()
}

/// Every frame's vertices in the glTF frame, what a float file holds: the node's translation
/// plus the `f32` offsets (and deltas).
fn frame_positions(p: &Prepared<'_>) -> Vec<Vec<DVec3>> {
    let c = v3(p.translation);
    let base: Vec<DVec3> = p.positions.iter().map(|v| c + v3(*v)).collect();
    if p.morph_deltas.is_empty() {
        return vec![base];
    }
    p.morph_deltas
        .iter()
        .map(|d| base.iter().zip(d).map(|(b, d)| *b + v3(*d)).collect())
        .collect()
}

fn v3(v: [f32; 3]) -> DVec3 {
    DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]))
}

/// The node translation `c` (centre of the box around all frames' vertices) and uniform scale
/// `s` (see the module doc); `s` > 0.
fn frame_box(p: &Prepared<'_>) -> ([f32; 3], f32) {
    let frames = frame_positions(p);
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    for v in frames.iter().flatten() {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    let c = ((lo + hi) * 0.5).as_vec3().to_array();
    let cd = v3(c);
    let mut s: f64 = 0.0;
    for v in frames.iter().flatten() {
        s = s.max((*v - cd).abs().max_element());
    }
    for d in p.morph_deltas.iter().flatten() {
        s = s.max(v3(*d).abs().max_element());
    }
    // the f32 scale a viewer multiplies by, rounded up so that no value passes +-1
    let mut sf = if s > 0.0 && s.is_finite() {
        s as f32
    } else {
        1.0
    };
    if f64::from(sf) < s {
        sf = sf.next_up();
    }
    (c, sf)
}

fn q16(x: f64) -> i16 {
    (x * Q16).round().clamp(-Q16, Q16) as i16
}

/// The quantized data for translation `c`, scale `s`.
fn encode(p: &Prepared<'_>, c: [f32; 3], s: f32) -> Quantized {
    let (cd, sd) = (v3(c), f64::from(s));
    let origin = v3(p.translation);
    let pos = |v: [f32; 3]| {
        let r = (origin + v3(v) - cd) / sd;
        [q16(r.x), q16(r.y), q16(r.z)]
    };
    let delta = |v: [f32; 3]| {
        let r = v3(v) / sd;
        [q16(r.x), q16(r.y), q16(r.z)]
    };
    let normals = p
        .normals
        .iter()
        .map(|n| n.map(|x| (f64::from(x) * 127.0).round().clamp(-127.0, 127.0) as i8))
        .collect();
    let uvs = p.uvs.as_ref().and_then(|uv| {
        let inside = uv.iter().flatten().all(|x| (0.0..=1.0).contains(x));
        inside.then(|| {
            uv.iter()
                .map(|w| w.map(|x| (f64::from(x) * QU16).round() as u16))
                .collect()
        })
    });
    let colors = p.colors.as_ref().map(|c| {
        c.iter()
            .map(|g| g.map(|x| (f64::from(x) * 255.0).round().clamp(0.0, 255.0) as u8))
            .collect()
    });
    Quantized {
        translation: c,
        scale: s,
        positions: p.positions.iter().map(|v| pos(*v)).collect(),
        normals,
        uvs,
        colors,
        morph_deltas: p
            .morph_deltas
            .iter()
            .map(|d| d.iter().map(|v| delta(*v)).collect())
            .collect(),
    }
}

/// What a viewer reads back: every frame's vertices and the UVs (see the module doc).
fn decoded(q: &Quantized, p: &Prepared<'_>) -> (Vec<Vec<DVec3>>, Vec<DVec2>) {
    let (c, s) = (v3(q.translation), f64::from(q.scale));
    let read = |v: [i16; 3]| DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])) / Q16;
    let base: Vec<DVec3> = q.positions.iter().map(|v| c + s * read(*v)).collect();
    let frames = if q.morph_deltas.is_empty() {
        vec![base]
    } else {
        q.morph_deltas
            .iter()
            .map(|d| base.iter().zip(d).map(|(b, d)| *b + s * read(*d)).collect())
            .collect()
    };
    let uvs = match (&q.uvs, &p.uvs) {
        (Some(u), _) => u
            .iter()
            .map(|w| DVec2::new(f64::from(w[0]), f64::from(w[1])) / QU16)
            .collect(),
        (None, Some(u)) => u
            .iter()
            .map(|w| DVec2::new(f64::from(w[0]), f64::from(w[1])))
            .collect(),
        (None, None) => Vec::new(),
    };
    (frames, uvs)
}

/// A quantized mesh as a viewer decodes it: every frame's positions (slidecast's world) and
/// the UVs.
pub type Decoded = (Vec<Vec<DVec3>>, Vec<DVec2>);

/// What a viewer decodes from mesh `m` written quantized (the node's translation plus scale
/// times the normalized integers, the UVs as written), in slidecast's world: the positions of
/// every frame and the UVs. `None` for a mesh left without triangles (not written); an error
/// as [`super::meshes::prepare`]'s.
pub fn quantized_frames(m: &ExportMesh) -> Result<Option<Decoded>, ExportError> {
    let mut stats = WriteStats::default();
    let Some(p) = super::meshes::prepare(m, usize::MAX, &mut stats)? else {
        return Ok(None);
    };
    let (translation, scale) = frame_box(&p);
    let q = encode(&p, translation, scale);
    let (frames, uvs) = decoded(&q, &p);
    let world = frames
        .into_iter()
        .map(|f| f.into_iter().map(super::meshes::from_gltf).collect())
        .collect();
    Ok(Some((world, uvs)))
}

/// The largest texture error quantizing adds, texels (see the module doc); `texels` is the
/// image's `(W, H)`.
fn added_error(p: &Prepared<'_>, q: &Quantized, texels: DVec2) -> f64 {
    let Some(uv) = &p.uvs else { return 0.0 };
    let uv: Vec<DVec2> = uv
        .iter()
        .map(|w| DVec2::new(f64::from(w[0]), f64::from(w[1])))
        .collect();
    let (frames_q, uv_q) = decoded(q, p);
    let frames = frame_positions(p);
    let mut worst: f64 = 0.0;
    for (f, fq) in frames.iter().zip(&frames_q) {
        for t in &p.triangles {
            let [a, b, c] = t.map(|i| i as usize);
            let stretch = texture_stretch([f[a], f[b], f[c]], [uv[a], uv[b], uv[c]], texels);
            for i in [a, b, c] {
                let moved_uv = ((uv_q[i] - uv[i]) * texels).length();
                let moved_p = (fq[i] - f[i]).length();
                worst = worst.max(moved_uv + stretch * moved_p);
            }
        }
    }
    worst
}

/// The largest stretch (texels per metre) of the affine map that takes triangle `p` to its UVs
/// `uv` scaled by `texels`: the operator norm of `J` with `J e_k = du_k` on the edges
/// `e_k = p_k - p_0`, `du_k = (uv_k - uv_0) * texels`; 0 for a triangle without area.
pub fn texture_stretch(p: [DVec3; 3], uv: [DVec2; 3], texels: DVec2) -> f64 {
    let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
    let g = DMat2::from_cols_array(&[e1.dot(e1), e1.dot(e2), e1.dot(e2), e2.dot(e2)]);
    let det = g.determinant();
    if !(det > 1e-24 * e1.length_squared().max(e2.length_squared()).powi(2)) {
        return 0.0;
    }
    let m = DMat2::from_cols((uv[1] - uv[0]) * texels, (uv[2] - uv[0]) * texels);
    // J J^T = M G^-1 M^T: its largest eigenvalue is the squared stretch
    let jj = m * g.inverse() * m.transpose();
    let (tr, dt) = (jj.x_axis.x + jj.y_axis.y, jj.determinant());
    let disc = (tr * tr * 0.25 - dt).max(0.0).sqrt();
    (tr * 0.5 + disc).max(0.0).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stretch_of_a_scaled_right_triangle() {
        // 2 m legs mapped to 0.5 of a 1000 x 500 image: 250 texels/m across u, 125 across v
        let p = [DVec3::ZERO, DVec3::X * 2.0, DVec3::Y * 2.0];
        let uv = [DVec2::ZERO, DVec2::new(0.5, 0.0), DVec2::new(0.0, 0.5)];
        let s = texture_stretch(p, uv, DVec2::new(1000.0, 500.0));
        assert!((s - 250.0).abs() < 1e-9, "{s}");
        // no area: no stretch
        let flat = [DVec3::ZERO, DVec3::X, DVec3::X * 2.0];
        assert_eq!(texture_stretch(flat, uv, DVec2::splat(100.0)), 0.0);
    }

    #[test]
    fn stretch_is_the_largest_texel_motion_per_metre_in_the_plane() {
        // a sheared map in a tilted plane: compare with sampling directions
        let p = [
            DVec3::new(0.1, 0.2, 0.3),
            DVec3::new(1.3, 0.5, 0.1),
            DVec3::new(0.4, 1.7, 0.9),
        ];
        let uv = [
            DVec2::new(0.1, 0.1),
            DVec2::new(0.6, 0.3),
            DVec2::new(0.2, 0.9),
        ];
        let t = DVec2::new(640.0, 480.0);
        let s = texture_stretch(p, uv, t);
        let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
        let (d1, d2) = ((uv[1] - uv[0]) * t, (uv[2] - uv[0]) * t);
        let mut best: f64 = 0.0;
        for k in 0..3600 {
            let a = k as f64 / 3600.0 * std::f64::consts::TAU;
            // a direction a e1 + b e2 in the plane, of unit length
            let (x, y) = (a.cos(), a.sin());
            let dir = e1 * x + e2 * y;
            let img = d1 * x + d2 * y;
            best = best.max(img.length() / dir.length());
        }
        assert!(s >= best && s - best < 1e-3 * s, "{s} vs sampled {best}");
    }
}
