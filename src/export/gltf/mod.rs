//! The glTF 2.0 writer: [`ExportScene`] -> a gltf-json document plus its binary buffer -> files.
//!
//! Conventions (scene-format.md, "What the glTF holds"):
//!
//! - **Axes.** slidecast's world is Z up, glTF's is Y up. The map
//!   `(x, y, z) -> (x, z, -y)` ([`to_gltf`]) is a proper rotation (a quarter turn about +X,
//!   determinant +1), so it is applied alike to points, normals and directions and keeps the
//!   triangles' winding. Values become `f32` only in the written buffers.
//! - **Look-at.** A camera (and a spot light) looks down its local -Z with local +Y up. With
//!   `f = normalize(target - eye)`, `r = normalize(f x up)`, `u = r x f` (all in glTF's frame)
//!   the node rotation is the quaternion of the matrix with columns `(r, u, -f)`.
//! - **Buffer layout.** One buffer; one tightly packed bufferView per accessor (so every kind of
//!   data, positions, normals, uvs, colours, indices, morph deltas, animation keys, images, has
//!   views of its own), each starting at a multiple of 4 bytes. Vertex and index views carry
//!   `target`; animation and image views do not. POSITION accessors (morph deltas too) and
//!   animation inputs carry `min`/`max`, computed from the `f32` values written.
//! - **Animation.** One animation, `bake`, holding every track; none at all for a still.
//!   Morph weights are LINEAR one-hot keys: at key `i` the weights are exactly `e_i` (so the
//!   vertices are exactly frame `i`), and in between they blend two neighbouring frames, which is
//!   what a viewer playing at another frame rate should show. Visibility is STEP scale 1/0.
//!   Camera and light tracks are LINEAR translation and rotation, consecutive quaternions in
//!   one hemisphere (`q_i . q_{i-1} >= 0`) so the slerp between keys takes the short way.
//!
//! The document is built in phases, one module each, in the order `build` runs them (which is
//! the order of the document's arrays and of the binary buffer, so it is part of the output):
//!
//! 1. check: node names unique; every mesh checked and converted (`meshes::prepare`);
//! 2. `textures`: the images the written meshes use, their textures, one sampler;
//! 3. `materials`: one per distinct material;
//! 4. `camera`: the eye's camera and node;
//! 5. `lights`: the lamps' spot lights and nodes;
//! 6. `meshes`: each mesh and its node (`meshes::add_meshes`);
//! 7. `animation`: the `bake` animation;
//! 8. finish: the buffer, the scene of all nodes, the asset.
//!
//! `buffer` holds the document under construction (`buffer::Builder`): views, accessors, the
//! `f32` conversions every phase uses.

mod animation;
mod buffer;
mod camera;
mod lights;
mod materials;
mod meshes;
mod meshopt;
mod quantize;
mod textures;

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

use glam::{DMat3, DQuat, DVec3};
use gltf_json as json;
use json::Index;
use json::validation::USize64;

use super::files::{self, Staging};
use super::{Compression, ExportError, ExportScene, WriteStats};
use buffer::{Builder, non_finite, raw, vec3_f32};

/// The spot light's inner cone half-angle as a fraction of the outer one: the falloff from full
/// to no light happens in the outer 5 % of the cone's angle.
pub const INNER_CONE_FRACTION: f64 = 0.95;

/// Look-at is degenerate when the sine of the angle between the up direction and the view
/// direction is below this (dimensionless; both are normalized first).
pub const LOOK_AT_MIN_SINE: f64 = 1e-9;

/// Look-at is degenerate when `|target - eye|` is at most this times `max(|eye|, |target|)`
/// (relative, so it works at any scale: below it the direction is rounding noise).
pub const LOOK_AT_MIN_RELATIVE_DISTANCE: f64 = 1e-12;

/// The output container, chosen by the path's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// `.glb`: one binary file, buffer and images in its BIN chunk.
    Glb,
    /// `.gltf`: JSON, with `<stem>.<tag>.bin` and `<stem>_<image>.<tag>.png|jpg` beside it (the
    /// tag names the content, see [`files::resource_name`]).
    Gltf,
}

impl Format {
    /// The format for `path`'s extension (case-insensitive), or
    /// [`ExportError::UnsupportedExtension`].
    pub fn from_path(path: &Path) -> Result<Format, ExportError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("glb") => Ok(Format::Glb),
            Some("gltf") => Ok(Format::Gltf),
            _ => Err(ExportError::UnsupportedExtension {
                path: path.to_path_buf(),
            }),
        }
    }
}

/// slidecast world (Z up) to glTF (Y up): `(x, y, z) -> (x, z, -y)`.
pub fn to_gltf(p: DVec3) -> DVec3 {
    DVec3::new(p.x, p.z, -p.y)
}

pub use meshes::written_frames;
pub use quantize::{quantized_frames, texture_stretch};

/// Where a viewer puts a camera or light node placed at world point `p`: its `f32` translation,
/// back in slidecast's world (`None` when `p` does not fit an `f32`).
pub fn written_point(p: DVec3) -> Option<DVec3> {
    vec3_f32(to_gltf(p)).map(|v| meshes::from_gltf(meshes::v3(v)))
}

/// The rotation (glTF frame) that turns a camera's local -Z toward `target` and its +Y toward
/// `up` (see the module doc), or `None` when degenerate (see [`LOOK_AT_MIN_SINE`],
/// [`LOOK_AT_MIN_RELATIVE_DISTANCE`]).
pub fn try_look_at(eye: DVec3, target: DVec3, up: DVec3) -> Option<DQuat> {
    let d = target - eye;
    let scale = eye.length().max(target.length());
    let dist = d.length();
    if dist.is_nan() || dist <= LOOK_AT_MIN_RELATIVE_DISTANCE * scale {
        return None;
    }
    let f = d.try_normalize()?;
    let up = up.try_normalize()?;
    let side = f.cross(up);
    if side.length().is_nan() || side.length() < LOOK_AT_MIN_SINE {
        return None;
    }
    let r = side.normalize();
    let u = r.cross(f);
    let q = DQuat::from_mat3(&DMat3::from_cols(r, u, -f)).normalize();
    q.is_finite().then_some(q)
}

/// Writes `scene` to `path` (`.glb` or `.gltf`, see [`Format`]), atomically: all files are
/// written to temporaries first and renamed into place, the main file last (see
/// [`files`]). The parent directory is created if missing. Input errors are found before any
/// file is touched.
pub fn write_scene(path: &Path, scene: &ExportScene) -> Result<WriteStats, ExportError> {
    write_scene_with(path, scene, &mut |_| Ok(()))
}

/// [`write_scene`], calling `before_rename(dest)` before each file's rename (see
/// [`Staging::commit_with`]; the tests fail the commit at each rename with it). A `.gltf`'s
/// resources are renamed first, under names taken from their content, the `.gltf` last, and
/// the old `.gltf`'s resources that the new one does not name are removed after (the module doc
/// of [`files`]).
pub fn write_scene_with(
    path: &Path,
    scene: &ExportScene,
    before_rename: &mut dyn FnMut(&Path) -> std::io::Result<()>,
) -> Result<WriteStats, ExportError> {
    let format = Format::from_path(path)?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".to_owned());
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let started = std::time::Instant::now();
    let built = build(scene, format, &stem)?;
    let json_bytes = meshopt::json_bytes(&built.root, built.meshopt.as_ref())?;

    let mut stats = built.stats;
    let encoded = std::time::Instant::now();
    let mut staging = Staging::new();
    let mut aux: Vec<(PathBuf, u64)> = Vec::new();
    let main_bytes = match format {
        Format::Glb => files::glb(&json_bytes, &built.bin)?,
        Format::Gltf => {
            if !built.bin.is_empty() {
                let p = dir.join(&built.bin_file);
                staging.stage(&p, &built.bin)?;
                aux.push((p, built.bin.len() as u64));
            }
            for (file, image) in &built.image_files {
                let p = dir.join(file);
                let bytes = &scene.images[*image].encoded;
                staging.stage(&p, bytes)?;
                aux.push((p, bytes.len() as u64));
            }
            json_bytes
        }
    };
    for (p, image) in &scene.side_files {
        let bytes = &scene
            .images
            .get(*image)
            .ok_or_else(|| ExportError::NoSuchImage {
                mesh: p.display().to_string(),
                image: *image,
                count: scene.images.len(),
            })?
            .encoded;
        staging.stage(p, bytes)?;
        aux.push((p.clone(), bytes.len() as u64));
    }
    staging.stage(path, &main_bytes)?;
    let old = match format {
        Format::Glb => Vec::new(),
        Format::Gltf => files::old_resources(path),
    };
    staging.commit_with(before_rename)?;
    let new: Vec<PathBuf> = aux.iter().map(|(p, _)| p.clone()).collect();
    files::remove_stale(&old, &new);
    stats.encode_time = encoded - started;
    stats.write_time = encoded.elapsed();
    stats.files.push(path.to_path_buf());
    stats.bytes = main_bytes.len() as u64;
    for (p, n) in aux {
        stats.files.push(p);
        stats.bytes += n;
    }
    Ok(stats)
}

/// The document and what goes with it, before any file is written.
struct Built {
    root: json::Root,
    bin: Vec<u8>,
    /// File name of the `.bin` (for [`Format::Gltf`]).
    bin_file: String,
    /// `(file name, index into scene.images)` of the images written beside a `.gltf`.
    image_files: Vec<(String, usize)>,
    stats: WriteStats,
    /// EXT_meshopt_compression's JSON (see the `meshopt` module), for [`Compression::Meshopt`].
    meshopt: Option<meshopt::Patches>,
}

/// What kind of node a name belongs to, for the tracks.
#[derive(Clone, Copy, PartialEq, Eq)]
enum NodeKind {
    Camera,
    Light,
    Mesh { targets: usize },
}

/// Which node a name belongs to, and what it is.
type NodeMap<'a> = HashMap<&'a str, (Index<json::Node>, NodeKind)>;

/// A node's static pose from a look-at, in glTF's frame.
fn look_at_pose(
    node: &str,
    key: Option<usize>,
    eye: DVec3,
    target: DVec3,
    up: DVec3,
) -> Result<([f32; 3], [f32; 4]), ExportError> {
    let (e, t, u) = (to_gltf(eye), to_gltf(target), to_gltf(up));
    let what = |w: &str| match key {
        Some(k) => format!("track {w} key {k}"),
        None => w.to_owned(),
    };
    let translation =
        vec3_f32(e).ok_or_else(|| non_finite(node, &what("position"), key.unwrap_or(0)))?;
    if !t.is_finite() || !u.is_finite() {
        return Err(non_finite(node, &what("target/up"), key.unwrap_or(0)));
    }
    let q = try_look_at(e, t, u).ok_or(ExportError::DegenerateLookAt {
        node: node.to_owned(),
        key,
    })?;
    Ok((
        translation,
        [q.x as f32, q.y as f32, q.z as f32, q.w as f32],
    ))
}

/// Builds the document and its binary buffer, phase by phase (see the module doc); checks all
/// input first-hand (see [`ExportError`]).
fn build(scene: &ExportScene, format: Format, stem: &str) -> Result<Built, ExportError> {
    let mut stats = WriteStats::default();
    check_unique_names(scene)?;
    let mut prepared = Vec::new();
    for m in &scene.meshes {
        if let Some(p) = meshes::prepare(m, scene.images.len(), &mut stats)? {
            prepared.push(p);
        }
    }
    let mut b = Builder::new();
    let (texture_of, image_files) = textures::add_textures(&mut b, scene, &prepared, format, stem)?;
    let material_of = materials::add_materials(&mut b, scene, &prepared, &texture_of);
    let mut node_of: NodeMap<'_> = HashMap::new();
    camera::add_camera(&mut b, scene.camera.as_ref(), &mut node_of)?;
    lights::add_lights(&mut b, &scene.lights, &mut node_of)?;
    let quantized = quantize_meshes(&mut b, scene, &prepared, &mut stats);
    let visibility = meshes::add_meshes(&mut b, &prepared, &quantized, &material_of, &mut node_of)?;
    animation::add_animation(&mut b, scene, &node_of, &visibility, &stats.skipped_meshes)?;
    let meshopt = match scene.compression {
        Compression::Meshopt { .. } => meshopt::compress(&mut b)?,
        _ => None,
    };
    let (root, bin, bin_file) = finish(b, scene, format, stem)?;
    Ok(Built {
        root,
        bin,
        bin_file,
        image_files,
        stats,
        meshopt,
    })
}

/// Each prepared mesh's quantized data (when [`Compression::Quantize`] or
/// [`Compression::Meshopt`] and its error allows) and
/// what was measured, also recorded in `stats.quantized`; KHR_mesh_quantization is then used and
/// required when any mesh is quantized.
fn quantize_meshes(
    b: &mut Builder,
    scene: &ExportScene,
    prepared: &[meshes::Prepared<'_>],
    stats: &mut WriteStats,
) -> Vec<(Option<quantize::Quantized>, Option<super::QuantizedMesh>)> {
    let tolerance = match scene.compression {
        Compression::Quantize { tolerance } | Compression::Meshopt { tolerance } => tolerance,
        Compression::None => return prepared.iter().map(|_| (None, None)).collect(),
    };
    let out: Vec<_> = prepared
        .iter()
        .map(|p| {
            let measured = scene
                .quantization_measured
                .iter()
                .find(|(name, _, _)| *name == p.src.name)
                .map(|m| (m.1, m.2));
            let (q, report) = quantize::quantize(p, scene, tolerance, measured);
            stats.quantized.push(report.clone());
            (q, Some(report))
        })
        .collect();
    if out.iter().any(|(q, _)| q.is_some()) {
        let ext = "KHR_mesh_quantization".to_owned();
        b.extensions_used.push(ext.clone());
        b.root.extensions_required.push(ext);
    }
    out
}

/// Names must be unique: tracks find their nodes by name.
fn check_unique_names(scene: &ExportScene) -> Result<(), ExportError> {
    let mut seen = HashSet::new();
    let names = scene
        .camera
        .iter()
        .map(|c| &c.name)
        .chain(scene.lights.iter().map(|l| &l.name))
        .chain(scene.meshes.iter().map(|m| &m.name));
    for n in names {
        if !seen.insert(n.as_str()) {
            return Err(ExportError::DuplicateName { name: n.clone() });
        }
    }
    Ok(())
}

/// The last phase: the buffer (padded to 4 bytes; a `.gltf`'s named `<stem>.<tag>.bin`), the scene
/// holding every node, the asset; returns the root, the buffer's bytes and the `.bin` file name.
fn finish(
    b: Builder,
    scene: &ExportScene,
    format: Format,
    stem: &str,
) -> Result<(json::Root, Vec<u8>, String), ExportError> {
    let Builder {
        mut root,
        mut bin,
        extensions_used,
        fallback_bytes,
        ..
    } = b;
    files::pad4(&mut bin, 0);
    let bin_file = files::resource_name(stem, &bin, "bin");
    if !bin.is_empty() {
        root.push(json::Buffer {
            byte_length: USize64::from(bin.len()),
            name: None,
            uri: match format {
                Format::Glb => None,
                Format::Gltf => Some(files::uri_encode(&bin_file)),
            },
            extensions: None,
            extras: None,
        });
    }
    if let Some(n) = fallback_bytes {
        // buffer 1, EXT_meshopt_compression's placeholder: no data (the `meshopt` module)
        root.push(json::Buffer {
            byte_length: USize64::from(n),
            name: None,
            uri: None,
            extensions: None,
            extras: None,
        });
    }
    let nodes = (0..root.nodes.len() as u32).map(Index::new).collect();
    let scene_idx = root.push(json::Scene {
        extensions: None,
        extras: None,
        name: Some("slidecast".to_owned()),
        nodes,
    });
    root.scene = Some(scene_idx);
    root.asset = json::Asset {
        copyright: None,
        extensions: None,
        extras: match &scene.generator_extras {
            Some(v) => Some(raw(v)?),
            None => None,
        },
        generator: Some(format!("slidecast {}", env!("CARGO_PKG_VERSION"))),
        min_version: None,
        version: "2.0".to_owned(),
    };
    root.extensions_used = extensions_used;
    Ok((root, bin, bin_file))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::{ExportMaterial, ExportMesh};
    use glam::DVec2;

    fn close(a: DVec3, b: DVec3, tol: f64) {
        let d = (a - b).length();
        assert!(d <= tol, "{a} vs {b}: difference {d:e} > {tol:e}");
    }

    #[test]
    fn axis_map_is_a_proper_rotation() {
        let m = DMat3::from_cols(to_gltf(DVec3::X), to_gltf(DVec3::Y), to_gltf(DVec3::Z));
        let det = m.determinant();
        assert!((det - 1.0).abs() < 1e-15, "det {det}");
        assert_eq!(
            to_gltf(DVec3::new(1.0, 2.0, 3.0)),
            DVec3::new(1.0, 3.0, -2.0)
        );
        // Z up becomes Y up
        assert_eq!(to_gltf(DVec3::Z), DVec3::Y);
    }

    /// Splitmix64, for fixed-seed random tests.
    fn rng(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *seed;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }

    #[test]
    fn look_at_points_minus_z_at_target_and_y_up() {
        let mut s = 7u64;
        for _ in 0..10_000 {
            let scale = 10f64.powf(rng(&mut s) * 6.0);
            let e = DVec3::new(rng(&mut s), rng(&mut s), rng(&mut s)) * scale;
            let t = DVec3::new(rng(&mut s), rng(&mut s), rng(&mut s)) * scale;
            let up = DVec3::new(rng(&mut s), rng(&mut s), rng(&mut s));
            let Some(q) = try_look_at(e, t, up) else {
                continue;
            };
            let f = (t - e).normalize();
            close(q * DVec3::NEG_Z, f, 1e-12);
            let y = q * DVec3::Y;
            assert!(
                y.dot(f).abs() < 1e-12,
                "local +Y not orthogonal to view: {}",
                y.dot(f)
            );
            // +Y lies in the plane of f and up, on up's side
            let up_perp = (up - f * up.dot(f)).normalize();
            close(y, up_perp, 1e-9);
        }
    }

    #[test]
    fn look_at_rejects_degenerate_input() {
        assert!(try_look_at(DVec3::ONE, DVec3::ONE, DVec3::Y).is_none());
        assert!(try_look_at(DVec3::ZERO, DVec3::new(0.0, 5.0, 0.0), DVec3::Y).is_none());
        assert!(try_look_at(DVec3::ZERO, DVec3::X, DVec3::ZERO).is_none());
        assert!(try_look_at(DVec3::ZERO, DVec3::X, DVec3::NAN).is_none());
        // large coordinates, small but real separation: fine
        let e = DVec3::new(1e6, 0.0, 0.0);
        assert!(try_look_at(e, e + DVec3::new(0.0, 0.0, 1e-3), DVec3::Y).is_some());
    }

    fn quad(name: &str) -> ExportMesh {
        ExportMesh {
            name: name.to_owned(),
            positions: vec![DVec3::ZERO, DVec3::X, DVec3::new(1.0, 1.0, 0.0), DVec3::Y],
            normals: vec![DVec3::Z; 4],
            uvs: Some(vec![
                DVec2::new(0.0, 1.0),
                DVec2::new(1.0, 1.0),
                DVec2::new(1.0, 0.0),
                DVec2::ZERO,
            ]),
            colors: Some(vec![0.5, 1.5, -1.0, 0.25]),
            triangles: vec![[0, 1, 2], [0, 2, 3]],
            material: ExportMaterial::Plain {
                base_color: [1.0, 1.0, 1.0, 1.0],
            },
            extras: None,
            morph_frames: vec![],
            visibility: None,
        }
    }

    fn scene_with(meshes: Vec<ExportMesh>) -> ExportScene {
        ExportScene {
            meshes,
            ..Default::default()
        }
    }

    #[test]
    fn unsupported_extension_names_the_path() {
        let e = write_scene(Path::new("/tmp/x.obj"), &scene_with(vec![quad("a")])).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("/tmp/x.obj") && msg.contains(".glb") && msg.contains(".gltf"),
            "{msg}"
        );
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let mut m = quad("a");
        m.normals.pop();
        assert!(matches!(
            build(&scene_with(vec![m]), Format::Glb, "s"),
            Err(ExportError::LengthMismatch { .. })
        ));
        let mut m = quad("a");
        m.triangles.push([0, 1, 9]);
        assert!(matches!(
            build(&scene_with(vec![m]), Format::Glb, "s"),
            Err(ExportError::IndexOutOfRange { index: 9, .. })
        ));
        let mut m = quad("a");
        m.positions[2].y = f64::NAN;
        assert!(matches!(
            build(&scene_with(vec![m]), Format::Glb, "s"),
            Err(ExportError::NonFinite { index: 2, .. })
        ));
        let mut m = quad("a");
        m.positions[1].x = 1e300; // finite f64, not an f32
        assert!(matches!(
            build(&scene_with(vec![m]), Format::Glb, "s"),
            Err(ExportError::NonFinite { index: 1, .. })
        ));
        let mut m = quad("a");
        m.normals[3] = DVec3::ZERO;
        assert!(matches!(
            build(&scene_with(vec![m]), Format::Glb, "s"),
            Err(ExportError::ZeroNormal { index: 3, .. })
        ));
        let mut m = quad("a");
        m.material = ExportMaterial::Textured { image: 0 };
        assert!(matches!(
            build(&scene_with(vec![m]), Format::Glb, "s"),
            Err(ExportError::NoSuchImage { .. })
        ));
        let r = build(&scene_with(vec![quad("a"), quad("a")]), Format::Glb, "s");
        assert!(matches!(r, Err(ExportError::DuplicateName { .. })));
        let mut s = scene_with(vec![quad("a")]);
        s.morph_tracks.push(super::super::MorphTrack {
            mesh_name: "a".into(),
            times: vec![0.0],
        });
        assert!(matches!(
            build(&s, Format::Glb, "s"),
            Err(ExportError::BadTrack { .. })
        ));
        let mut m = quad("a");
        m.morph_frames = vec![m.positions.clone(), m.positions.clone()];
        let mut s = scene_with(vec![m]);
        s.morph_tracks.push(super::super::MorphTrack {
            mesh_name: "a".into(),
            times: vec![0.5, 0.5],
        });
        assert!(matches!(
            build(&s, Format::Glb, "s"),
            Err(ExportError::BadTimes { index: 1, .. })
        ));
    }

    #[test]
    fn empty_and_degenerate_meshes_are_left_out() {
        let mut empty = quad("empty");
        empty.triangles.clear();
        let mut degenerate = quad("degenerate");
        degenerate.triangles = vec![[1, 1, 2]];
        let mut half = quad("half");
        half.triangles.push([2, 3, 3]);
        let built = build(&scene_with(vec![empty, degenerate, half]), Format::Glb, "s").unwrap();
        assert_eq!(
            built.stats.skipped_meshes,
            vec!["empty".to_owned(), "degenerate".to_owned()]
        );
        assert_eq!(built.stats.dropped_triangles, 2);
        assert_eq!(built.root.nodes.len(), 1);
        assert_eq!(built.root.meshes.len(), 1);
        assert_eq!(
            built
                .root
                .accessors
                .iter()
                .filter(|a| a.count.0 == 0)
                .count(),
            0,
            "empty accessor written"
        );
    }

    #[test]
    fn colors_are_clamped_and_views_aligned() {
        let built = build(&scene_with(vec![quad("a")]), Format::Glb, "s").unwrap();
        for v in &built.root.buffer_views {
            assert_eq!(v.byte_offset.map_or(0, |o| o.0) % 4, 0);
        }
        // COLOR_0 is the 4th accessor (POSITION, NORMAL, TEXCOORD_0, COLOR_0)
        let view = &built.root.buffer_views[3];
        let off = view.byte_offset.unwrap().0 as usize;
        let g: Vec<f32> = built.bin[off..off + view.byte_length.0 as usize]
            .chunks(4)
            .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
            .collect();
        assert_eq!(
            g,
            vec![
                0.5, 0.5, 0.5, 1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.25, 0.25, 0.25
            ]
        );
    }

    #[test]
    fn still_scene_has_no_animation_and_no_extensions() {
        let built = build(&scene_with(vec![quad("a")]), Format::Glb, "s").unwrap();
        assert!(built.root.animations.is_empty());
        assert!(built.root.extensions_used.is_empty());
        let v = serde_json::to_value(&built.root).unwrap();
        assert!(v.get("animations").is_none());
        assert!(v.get("extensionsRequired").is_none());
    }

    #[test]
    fn identical_morph_frames_share_an_accessor() {
        let mut m = quad("a");
        let up: Vec<DVec3> = m.positions.iter().map(|p| *p + DVec3::Z).collect();
        m.morph_frames = vec![m.positions.clone(), up.clone(), m.positions.clone(), up];
        let built = build(&scene_with(vec![m]), Format::Glb, "s").unwrap();
        let t = built.root.meshes[0].primitives[0].targets.as_ref().unwrap();
        let ids: Vec<usize> = t.iter().map(|t| t.positions.unwrap().value()).collect();
        assert_eq!(ids[0], ids[2]);
        assert_eq!(ids[1], ids[3]);
        assert_ne!(ids[0], ids[1]);
    }

    #[test]
    fn failing_write_keeps_existing_output() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("keep.glb");
        std::fs::write(&path, b"previous").unwrap();
        let mut m = quad("a");
        m.normals[0] = DVec3::ZERO;
        assert!(write_scene(&path, &scene_with(vec![m])).is_err());
        assert_eq!(std::fs::read(&path).unwrap(), b"previous");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        // the directory is created when missing
        let nested = dir.path().join("a/b/c.gltf");
        let stats = write_scene(&nested, &scene_with(vec![quad("a")])).unwrap();
        // the .gltf, and its buffer under a name tagged with its content (`c.<16 hex>.bin`)
        assert_eq!(stats.files.len(), 2);
        assert_eq!(stats.files[0], nested);
        let bin = &stats.files[1];
        assert_eq!(bin.parent(), Some(dir.path().join("a/b").as_path()));
        let name = bin.file_name().unwrap().to_str().unwrap();
        let tag = name
            .strip_prefix("c.")
            .unwrap()
            .strip_suffix(".bin")
            .unwrap();
        assert!(
            tag.len() == 16 && tag.bytes().all(|b| b.is_ascii_hexdigit()),
            "{name}"
        );
        let total: u64 = stats
            .files
            .iter()
            .map(|f| std::fs::metadata(f).unwrap().len())
            .sum();
        assert_eq!(stats.bytes, total);
    }
}
