//! The software rasterizer: what a glTF viewer draws of a written document at time `t`.
//!
//! Per mesh: hidden when its STEP visibility key at `t` says so; positions of morph-target meshes
//! are the frame's own (one-hot weights at `t_i`). Triangles are clipped in view space against
//! the near plane `z = znear`, projected, and filled where the pixel centre `c` lies inside
//! (edge functions, both windings: the materials are double-sided). With screen barycentrics
//! `b_i` and view depths `z_i`, an attribute `a` is interpolated perspective-correctly as
//!
//! ```text
//! a(c) = (sum b_i a_i / z_i) / (sum b_i / z_i),     depth(c) = 1 / (sum b_i / z_i)
//! ```
//!
//! and the nearest depth wins. Textured meshes show `texture(uv) * COLOR_0` (bilinear, linear
//! light, KHR_materials_unlit); plain meshes a grey headlight shading. Rows are filled in bands
//! of [`BAND_ROWS`] in parallel, each band holding the triangles that reach it.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::{Camera, Item, Layer, Seen, Texture, paint, surface_shade, view_cosine};
use crate::export::{ExportMaterial, ExportMesh, ExportScene};

/// Rows per parallel band.
pub const BAND_ROWS: u32 = 8;
/// Triangles whose screen area is below this many square pixels (times the depth scale) are
/// skipped: they cover no pixel centre reliably and their barycentrics are ill-conditioned.
pub const MIN_SCREEN_AREA: f64 = 1e-12;
/// Two animation key times are the same within this fraction of a frame time scale (seconds).
pub const KEY_TIME_TOLERANCE: f64 = 1e-9;

/// A vertex in view space with its attributes.
#[derive(Clone, Copy, Debug)]
struct ViewVertex {
    v: DVec3,
    uv: DVec2,
    shade: f64,
    normal: DVec3,
}

impl ViewVertex {
    fn lerp(&self, o: &ViewVertex, s: f64) -> ViewVertex {
        ViewVertex {
            v: self.v.lerp(o.v, s),
            uv: self.uv.lerp(o.uv, s),
            shade: self.shade + (o.shade - self.shade) * s,
            normal: self.normal.lerp(o.normal, s),
        }
    }
}

/// A projected triangle ready to fill.
struct ScreenTri {
    p: [DVec2; 3],
    inv_z: [f64; 3],
    v: [ViewVertex; 3],
    item: u32,
    textured: bool,
}

/// Whether a mesh is visible at `t` (its STEP visibility keys; none: always).
pub(crate) fn visible(mesh: &ExportMesh, t: f64) -> bool {
    match &mesh.visibility {
        None => true,
        Some(keys) => {
            let mut on = keys.first().is_none_or(|k| k.1);
            for &(time, v) in keys {
                if time <= t + KEY_TIME_TOLERANCE {
                    on = v;
                }
            }
            on
        }
    }
}

/// The positions a mesh shows at `t`: its morph frame at the key nearest `t`, else its own.
fn positions_at<'a>(export: &'a ExportScene, mesh: &'a ExportMesh, t: f64) -> &'a [DVec3] {
    if mesh.morph_frames.is_empty() {
        return &mesh.positions;
    }
    let Some(track) = export
        .morph_tracks
        .iter()
        .find(|m| m.mesh_name == mesh.name)
    else {
        return &mesh.positions;
    };
    let nearest = track
        .times
        .iter()
        .enumerate()
        .min_by(|a, b| (a.1 - t).abs().total_cmp(&(b.1 - t).abs()))
        .map_or(0, |(i, _)| i);
    mesh.morph_frames
        .get(nearest)
        .map_or(&mesh.positions[..], |p| &p[..])
}

/// The item a written mesh belongs to: its name up to a `/<frame>` suffix.
pub fn item_name(mesh_name: &str) -> &str {
    match mesh_name.rsplit_once('/') {
        Some((head, tail)) if tail.bytes().all(|b| b.is_ascii_digit()) => head,
        _ => mesh_name,
    }
}

/// Clips a view-space polygon to `z >= znear` (Sutherland-Hodgman).
fn clip_near(poly: &[ViewVertex], znear: f64) -> Vec<ViewVertex> {
    let mut out = Vec::with_capacity(poly.len() + 1);
    for i in 0..poly.len() {
        let (a, b) = (&poly[i], &poly[(i + 1) % poly.len()]);
        let (ina, inb) = (a.v.z >= znear, b.v.z >= znear);
        if ina {
            out.push(*a);
        }
        if ina != inb {
            let s = (znear - a.v.z) / (b.v.z - a.v.z);
            out.push(a.lerp(b, s));
        }
    }
    out
}

/// Rasterizes the meshes of `export` seen by `camera` at time `t`.
pub fn rasterize(export: &ExportScene, camera: &Camera, t: f64, textures: &[Texture]) -> Layer {
    let mut items: Vec<Item> = Vec::new();
    let mut tris: Vec<ScreenTri> = Vec::new();
    for mesh in &export.meshes {
        if !visible(mesh, t) {
            continue;
        }
        let image = match mesh.material {
            ExportMaterial::Textured { image } if mesh.uvs.is_some() && image < textures.len() => {
                Some(image)
            }
            _ => None,
        };
        let name = item_name(&mesh.name);
        let item = match items.iter().position(|i| i.name == name) {
            Some(k) => k as u32,
            None => {
                items.push(Item {
                    name: name.to_string(),
                    image,
                });
                items.len() as u32 - 1
            }
        };
        let positions = positions_at(export, mesh, t);
        let verts: Vec<ViewVertex> = (0..positions.len())
            .map(|k| ViewVertex {
                v: camera.to_view(positions[k]),
                uv: mesh
                    .uvs
                    .as_ref()
                    .and_then(|u| u.get(k).copied())
                    .unwrap_or(DVec2::ZERO),
                shade: mesh
                    .colors
                    .as_ref()
                    .and_then(|c| c.get(k).copied())
                    .unwrap_or(1.0),
                normal: mesh.normals.get(k).copied().unwrap_or(DVec3::Z),
            })
            .collect();
        let made: Vec<ScreenTri> = mesh
            .triangles
            .par_iter()
            .flat_map_iter(|tri| {
                let corners = tri.map(|k| verts.get(k as usize).copied());
                let mut out = Vec::new();
                let [Some(a), Some(b), Some(c)] = corners else {
                    return out;
                };
                let poly =
                    if a.v.z >= camera.znear && b.v.z >= camera.znear && c.v.z >= camera.znear {
                        vec![a, b, c]
                    } else {
                        clip_near(&[a, b, c], camera.znear)
                    };
                for k in 1..poly.len().saturating_sub(1) {
                    let v = [poly[0], poly[k], poly[k + 1]];
                    out.push(ScreenTri {
                        p: v.map(|x| camera.to_pixel(x.v)),
                        inv_z: v.map(|x| 1.0 / x.v.z),
                        v,
                        item,
                        textured: image.is_some(),
                    });
                }
                out
            })
            .collect();
        tris.extend(made);
    }

    let (w, h) = (camera.width, camera.height);
    let bands = h.div_ceil(BAND_ROWS) as usize;
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); bands];
    for (i, t) in tris.iter().enumerate() {
        let (ymin, ymax) =
            t.p.iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                    (lo.min(p.y), hi.max(p.y))
                });
        if !(ymax >= 0.0 && ymin < h as f64) {
            continue;
        }
        let b0 = ((ymin.max(0.0) / BAND_ROWS as f64) as usize).min(bands - 1);
        let b1 = ((ymax.min(h as f64 - 1.0) / BAND_ROWS as f64) as usize).min(bands - 1);
        for bin in &mut bins[b0..=b1] {
            bin.push(i as u32);
        }
    }

    let mut seen: Vec<Option<Seen>> = vec![None; (w * h) as usize];
    let band_len = (BAND_ROWS * w) as usize;
    seen.par_chunks_mut(band_len)
        .zip(bins.par_iter())
        .enumerate()
        .for_each(|(band, (out, bin))| {
            let y0 = band as u32 * BAND_ROWS;
            let rows = (out.len() / w as usize) as u32;
            let mut depth = vec![f64::INFINITY; out.len()];
            for &ti in bin {
                fill(&tris[ti as usize], camera, y0, rows, out, &mut depth);
            }
        });
    let image = paint(w, h, &seen, &items, textures);
    Layer {
        width: w,
        height: h,
        items,
        seen,
        image,
    }
}

/// Fills one triangle into the rows `y0 .. y0 + rows` of a band.
fn fill(
    t: &ScreenTri,
    camera: &Camera,
    y0: u32,
    rows: u32,
    out: &mut [Option<Seen>],
    depth: &mut [f64],
) {
    let w = camera.width;
    let [p0, p1, p2] = t.p;
    let area = (p1 - p0).perp_dot(p2 - p0);
    if !(area.abs() > MIN_SCREEN_AREA) {
        return;
    }
    let inv_area = 1.0 / area;
    let xmin = p0.x.min(p1.x).min(p2.x).max(0.0);
    let xmax = p0.x.max(p1.x).max(p2.x).min(w as f64);
    let ymin = p0.y.min(p1.y).min(p2.y).max(y0 as f64);
    let ymax = p0.y.max(p1.y).max(p2.y).min((y0 + rows) as f64);
    if !(xmin < xmax && ymin < ymax) {
        return;
    }
    // Pixel centres x + 1/2 in [xmin, xmax].
    let xa = (xmin - 0.5).ceil().max(0.0) as u32;
    let xb = ((xmax - 0.5).floor() as i64).min(w as i64 - 1);
    let ya = (ymin - 0.5).ceil().max(y0 as f64) as u32;
    let yb = ((ymax - 0.5).floor() as i64).min((y0 + rows) as i64 - 1);
    if xb < xa as i64 || yb < ya as i64 {
        return;
    }
    for y in ya..=yb as u32 {
        let cy = y as f64 + 0.5;
        for x in xa..=xb as u32 {
            let c = DVec2::new(x as f64 + 0.5, cy);
            let b0 = (p2 - p1).perp_dot(c - p1) * inv_area;
            let b1 = (p0 - p2).perp_dot(c - p2) * inv_area;
            let b2 = 1.0 - b0 - b1;
            if b0 < 0.0 || b1 < 0.0 || b2 < 0.0 {
                continue;
            }
            let q = [b0 * t.inv_z[0], b1 * t.inv_z[1], b2 * t.inv_z[2]];
            let s = q[0] + q[1] + q[2];
            if !(s > 0.0) {
                continue;
            }
            let z = 1.0 / s;
            let k = ((y - y0) * w + x) as usize;
            if !(z < depth[k]) {
                continue;
            }
            let wq = [q[0] * z, q[1] * z, q[2] * z];
            let shade = wq[0] * t.v[0].shade + wq[1] * t.v[1].shade + wq[2] * t.v[2].shade;
            let n = t.v[0].normal * wq[0] + t.v[1].normal * wq[1] + t.v[2].normal * wq[2];
            let cosine = view_cosine(n, camera.ray(c.x, c.y).dir);
            let seen = if t.textured {
                let uv = t.v[0].uv * wq[0] + t.v[1].uv * wq[1] + t.v[2].uv * wq[2];
                Seen {
                    item: t.item,
                    uv: Some(uv),
                    shade: shade.clamp(0.0, 1.0),
                    depth: z,
                    cosine,
                    normal: n,
                }
            } else {
                Seen {
                    item: t.item,
                    uv: None,
                    shade: surface_shade(cosine),
                    depth: z,
                    cosine,
                    normal: n,
                }
            };
            depth[k] = z;
            out[k] = Some(seen);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::pose::EyePose;

    fn quad(name: &str, z: f64, image: Option<usize>) -> ExportMesh {
        ExportMesh {
            name: name.into(),
            positions: vec![
                DVec3::new(-1.0, -1.0, z),
                DVec3::new(1.0, -1.0, z),
                DVec3::new(1.0, 1.0, z),
                DVec3::new(-1.0, 1.0, z),
            ],
            normals: vec![DVec3::Z; 4],
            uvs: Some(vec![
                DVec2::new(0.0, 1.0),
                DVec2::new(1.0, 1.0),
                DVec2::new(1.0, 0.0),
                DVec2::new(0.0, 0.0),
            ]),
            colors: Some(vec![1.0; 4]),
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            material: match image {
                Some(image) => ExportMaterial::Textured { image },
                None => ExportMaterial::Plain {
                    base_color: [0.8; 4],
                },
            },
            extras: None,
            morph_frames: Vec::new(),
            visibility: None,
        }
    }

    fn camera(w: u32, h: u32) -> Camera {
        let eye = EyePose {
            position: DVec3::new(0.3, 0.2, 5.0),
            target: DVec3::new(0.3, 0.2, 0.0),
            up: DVec3::Y,
            yfov: 60f64.to_radians(),
            aspect: 1.0,
        };
        Camera::new(&eye, w, h).unwrap()
    }

    #[test]
    fn interpolated_uv_is_the_uv_of_the_plane_point_on_the_pixel_ray() {
        // A tilted quad: perspective-correct UV equals the UV of the ray's plane hit.
        let mut q = quad("q", 0.0, Some(0));
        for (p, dz) in q.positions.iter_mut().zip([0.0, 1.5, 1.5, 0.0]) {
            p.z += dz;
        }
        let mut export = ExportScene::default();
        export.meshes.push(q.clone());
        let cam = camera(64, 64);
        let tex = vec![Texture::new(&image::RgbaImage::new(4, 4))];
        let layer = rasterize(&export, &cam, 0.0, &tex);
        let mut worst: f64 = 0.0;
        let mut count = 0;
        for y in 0..64 {
            for x in 0..64 {
                let Some(s) = layer.seen[(y * 64 + x) as usize] else {
                    continue;
                };
                let ray = cam.ray(x as f64 + 0.5, y as f64 + 0.5);
                // plane through the quad: z = 0.75 (x + 1)
                let n = DVec3::new(-0.75, 0.0, 1.0);
                let tt = (0.75 - n.dot(ray.origin)) / n.dot(ray.dir);
                let p = ray.at(tt);
                let uv = DVec2::new((p.x + 1.0) / 2.0, 1.0 - (p.y + 1.0) / 2.0);
                worst = worst.max((s.uv.unwrap() - uv).length());
                count += 1;
            }
        }
        assert!(count > 500, "quad covers {count} pixels");
        assert!(worst < 1e-9, "perspective-correct UV off by {worst}");
    }

    #[test]
    fn nearer_mesh_wins_and_hidden_mesh_is_not_drawn() {
        let mut export = ExportScene::default();
        export.meshes.push(quad("far", 0.0, None));
        export.meshes.push(quad("near/0", 1.0, Some(0)));
        let mut hidden = quad("hidden/3", 2.0, Some(0));
        hidden.visibility = Some(vec![(0.0, false), (1.0, true)]);
        export.meshes.push(hidden);
        let cam = camera(32, 32);
        let tex = vec![Texture::new(&image::RgbaImage::new(2, 2))];
        let layer = rasterize(&export, &cam, 0.5, &tex);
        let centre = layer.seen[(16 * 32 + 16) as usize].unwrap();
        assert_eq!(layer.items[centre.item as usize].name, "near");
        assert!(layer.items.iter().all(|i| i.name != "hidden"));
        let later = rasterize(&export, &cam, 1.0, &tex);
        let centre = later.seen[(16 * 32 + 16) as usize].unwrap();
        assert_eq!(later.items[centre.item as usize].name, "hidden");
    }

    #[test]
    fn triangles_through_the_near_plane_are_clipped_not_dropped() {
        let mut export = ExportScene::default();
        let mut q = quad("q", 0.0, None);
        // stretch it past the eye (z = 5) so two corners are behind the camera
        q.positions[2].z = 10.0;
        q.positions[3].z = 10.0;
        export.meshes.push(q);
        let cam = camera(32, 32);
        let layer = rasterize(&export, &cam, 0.0, &[]);
        let covered = layer.seen.iter().filter(|s| s.is_some()).count();
        assert!(covered > 100, "only {covered} pixels drawn");
        assert!(layer.seen.iter().flatten().all(|s| s.shade.is_finite()));
    }
}
