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

use std::collections::{BTreeMap, HashMap, HashSet};
use std::path::{Path, PathBuf};

use glam::{DMat3, DQuat, DVec3};
use gltf_json as json;
use json::validation::{Checked::Valid, USize64};
use json::{Index, accessor, animation, buffer, extensions, mesh, texture};

use super::files::{self, Staging};
use super::{
    ExportCamera, ExportError, ExportLight, ExportMaterial, ExportMesh, ExportScene, WriteStats,
};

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
    /// `.gltf`: JSON, with `<stem>.bin` and `<stem>_<image>.png|jpg` beside it.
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
    let format = Format::from_path(path)?;
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "scene".to_owned());
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let started = std::time::Instant::now();
    let built = build(scene, format, &stem)?;
    let json_bytes =
        serde_json::to_vec(&built.root).map_err(|e| ExportError::Internal(e.to_string()))?;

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
    staging.stage(path, &main_bytes)?;
    staging.commit()?;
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
}

/// A mesh that passed the checks, converted to what is written.
struct Prepared<'a> {
    src: &'a ExportMesh,
    positions: Vec<[f32; 3]>,
    normals: Vec<[f32; 3]>,
    uvs: Option<Vec<[f32; 2]>>,
    colors: Option<Vec<[f32; 3]>>,
    triangles: Vec<[u32; 3]>,
    morph_deltas: Vec<Vec<[f32; 3]>>,
}

/// What kind of node a name belongs to, for the tracks.
#[derive(Clone, Copy, PartialEq, Eq)]
enum NodeKind {
    Camera,
    Light,
    Mesh { targets: usize },
}

struct Builder {
    root: json::Root,
    bin: Vec<u8>,
    /// Deduplicates identical animation inputs and morph deltas (key: kind tag + f32 bits).
    shared: HashMap<(u8, Vec<u32>), Index<json::Accessor>>,
}

const SHARE_TIMES: u8 = 0;
const SHARE_MORPH: u8 = 1;

fn non_finite(item: &str, what: &str, index: usize) -> ExportError {
    ExportError::NonFinite {
        item: item.to_owned(),
        what: what.to_owned(),
        index,
    }
}

/// `v` as a finite `f32`, or `None` (NaN, infinite, or out of f32's range).
fn f32_of(v: f64) -> Option<f32> {
    let x = v as f32;
    x.is_finite().then_some(x)
}

fn vec3_f32(v: DVec3) -> Option<[f32; 3]> {
    Some([f32_of(v.x)?, f32_of(v.y)?, f32_of(v.z)?])
}

fn raw(value: &serde_json::Value) -> Result<Box<serde_json::value::RawValue>, ExportError> {
    serde_json::value::to_raw_value(value).map_err(|e| ExportError::Internal(e.to_string()))
}

/// Key times as `f32`, checked: finite, >= 0, strictly increasing after rounding.
fn times_f32(item: &str, times: &[f64]) -> Result<Vec<f32>, ExportError> {
    let mut out = Vec::with_capacity(times.len());
    for (i, &t) in times.iter().enumerate() {
        let bad = || ExportError::BadTimes {
            item: item.to_owned(),
            index: i,
        };
        let x = f32_of(t).filter(|x| *x >= 0.0).ok_or_else(bad)?;
        let x = if x == 0.0 { 0.0 } else { x }; // no -0
        if out.last().is_some_and(|&p: &f32| x <= p) {
            return Err(bad());
        }
        out.push(x);
    }
    Ok(out)
}

fn prepare<'a>(
    m: &'a ExportMesh,
    image_count: usize,
    stats: &mut WriteStats,
) -> Result<Option<Prepared<'a>>, ExportError> {
    let n = m.positions.len();
    let name = m.name.as_str();
    let mismatch = |attribute: String, found: usize| ExportError::LengthMismatch {
        mesh: name.to_owned(),
        attribute,
        expected: n,
        found,
    };
    if m.normals.len() != n {
        return Err(mismatch("normals".into(), m.normals.len()));
    }
    if let Some(uv) = &m.uvs {
        if uv.len() != n {
            return Err(mismatch("uvs".into(), uv.len()));
        }
    }
    if let Some(c) = &m.colors {
        if c.len() != n {
            return Err(mismatch("colors".into(), c.len()));
        }
    }
    for (k, f) in m.morph_frames.iter().enumerate() {
        if f.len() != n {
            return Err(mismatch(format!("morph frame {k}"), f.len()));
        }
    }
    match m.material {
        ExportMaterial::Textured { image } => {
            if image >= image_count {
                return Err(ExportError::NoSuchImage {
                    mesh: name.to_owned(),
                    image,
                    count: image_count,
                });
            }
            if m.uvs.is_none() {
                return Err(ExportError::MissingUvs {
                    mesh: name.to_owned(),
                });
            }
        }
        ExportMaterial::Plain { base_color } => {
            if !base_color.iter().all(|c| (0.0..=1.0).contains(c)) {
                return Err(ExportError::BadColor {
                    mesh: name.to_owned(),
                    color: base_color,
                });
            }
        }
    }
    if n as u64 >= u32::MAX as u64 {
        return Err(ExportError::TooLarge {
            what: format!("mesh {name:?} has {n} vertices"),
        });
    }
    let mut triangles = Vec::with_capacity(m.triangles.len());
    for (t, tri) in m.triangles.iter().enumerate() {
        if let Some(&index) = tri.iter().find(|&&i| i as usize >= n) {
            return Err(ExportError::IndexOutOfRange {
                mesh: name.to_owned(),
                triangle: t,
                index,
                vertex_count: n,
            });
        }
        if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
            stats.dropped_triangles += 1;
        } else {
            triangles.push(*tri);
        }
    }
    // Numbers are checked even for a mesh that is then skipped: bad input is bad input.
    let base: Vec<DVec3> = m.positions.iter().map(|&p| to_gltf(p)).collect();
    let positions = base
        .iter()
        .enumerate()
        .map(|(i, &p)| vec3_f32(p).ok_or_else(|| non_finite(name, "positions", i)))
        .collect::<Result<Vec<_>, _>>()?;
    let normals = m
        .normals
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            let u = v.try_normalize().ok_or(ExportError::ZeroNormal {
                mesh: name.to_owned(),
                index: i,
            })?;
            vec3_f32(to_gltf(u)).ok_or_else(|| non_finite(name, "normals", i))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let uvs = match &m.uvs {
        None => None,
        Some(uv) => Some(
            uv.iter()
                .enumerate()
                .map(|(i, w)| {
                    f32_of(w.x)
                        .zip(f32_of(w.y))
                        .map(|(a, b)| [a, b])
                        .ok_or_else(|| non_finite(name, "uvs", i))
                })
                .collect::<Result<Vec<_>, _>>()?,
        ),
    };
    let colors = match &m.colors {
        None => None,
        Some(c) => Some(
            c.iter()
                .enumerate()
                .map(|(i, &g)| {
                    if g.is_nan() {
                        return Err(non_finite(name, "colors", i));
                    }
                    let g = g.clamp(0.0, 1.0) as f32;
                    Ok([g, g, g])
                })
                .collect::<Result<Vec<_>, _>>()?,
        ),
    };
    let mut morph_deltas = Vec::with_capacity(m.morph_frames.len());
    for (k, frame) in m.morph_frames.iter().enumerate() {
        let what = format!("morph frame {k}");
        let d = frame
            .iter()
            .zip(&base)
            .enumerate()
            .map(|(i, (&p, &b))| vec3_f32(to_gltf(p) - b).ok_or_else(|| non_finite(name, &what, i)))
            .collect::<Result<Vec<_>, _>>()?;
        morph_deltas.push(d);
    }
    if triangles.is_empty() {
        stats.skipped_meshes.push(m.name.clone());
        return Ok(None);
    }
    Ok(Some(Prepared {
        src: m,
        positions,
        normals,
        uvs,
        colors,
        triangles,
        morph_deltas,
    }))
}

fn check_image(img: &super::ExportImage) -> Result<&'static str, ExportError> {
    const PNG: &[u8] = &[0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];
    const JPEG: &[u8] = &[0xFF, 0xD8, 0xFF];
    let bad = |reason: String| ExportError::BadImage {
        image: img.name.clone(),
        reason,
    };
    let (sig, ext) = match img.mime {
        "image/png" => (PNG, "png"),
        "image/jpeg" => (JPEG, "jpg"),
        other => {
            return Err(bad(format!(
                "MIME type {other:?} is neither image/png nor image/jpeg"
            )));
        }
    };
    if !img.encoded.starts_with(sig) {
        return Err(bad(format!(
            "the bytes are not a {} file",
            ext.to_uppercase()
        )));
    }
    Ok(ext)
}

impl Builder {
    /// Appends `bytes` as a new bufferView starting at a multiple of 4.
    fn view(&mut self, bytes: &[u8], target: Option<buffer::Target>) -> Index<buffer::View> {
        files::pad4(&mut self.bin, 0);
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.root.push(buffer::View {
            buffer: Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: None,
        })
    }

    /// A float accessor of `N`-component elements in a view of its own; `bounds` adds min/max.
    fn floats<const N: usize>(
        &mut self,
        data: &[[f32; N]],
        target: Option<buffer::Target>,
        bounds: bool,
    ) -> Index<json::Accessor> {
        let mut bytes = Vec::with_capacity(data.len() * N * 4);
        for e in data {
            for c in e {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
        let (min, max) = if bounds && !data.is_empty() {
            let mut lo = data[0];
            let mut hi = data[0];
            for e in data {
                for k in 0..N {
                    lo[k] = lo[k].min(e[k]);
                    hi[k] = hi[k].max(e[k]);
                }
            }
            (
                Some(serde_json::json!(lo.to_vec())),
                Some(serde_json::json!(hi.to_vec())),
            )
        } else {
            (None, None)
        };
        let type_ = match N {
            1 => accessor::Type::Scalar,
            2 => accessor::Type::Vec2,
            3 => accessor::Type::Vec3,
            _ => accessor::Type::Vec4,
        };
        let view = self.view(&bytes, target);
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(data.len()),
            component_type: Valid(accessor::GenericComponentType(accessor::ComponentType::F32)),
            extensions: None,
            extras: None,
            type_: Valid(type_),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    /// Like [`Builder::floats`], but identical data of the same `kind` shares one accessor.
    fn shared_floats<const N: usize>(
        &mut self,
        kind: u8,
        data: &[[f32; N]],
        target: Option<buffer::Target>,
        bounds: bool,
    ) -> Index<json::Accessor> {
        let key = (
            kind,
            data.iter()
                .flatten()
                .map(|x| x.to_bits())
                .collect::<Vec<u32>>(),
        );
        if let Some(&a) = self.shared.get(&key) {
            return a;
        }
        let a = self.floats(data, target, bounds);
        self.shared.insert(key, a);
        a
    }

    /// Triangle indices, u16 when every index fits below u16's primitive-restart value, else u32.
    fn indices(&mut self, triangles: &[[u32; 3]], vertex_count: usize) -> Index<json::Accessor> {
        let small = vertex_count <= u16::MAX as usize; // max index vertex_count - 1 < 65535
        let mut bytes = Vec::with_capacity(triangles.len() * 3 * if small { 2 } else { 4 });
        for &i in triangles.iter().flatten() {
            if small {
                bytes.extend_from_slice(&(i as u16).to_le_bytes());
            } else {
                bytes.extend_from_slice(&i.to_le_bytes());
            }
        }
        let ct = if small {
            accessor::ComponentType::U16
        } else {
            accessor::ComponentType::U32
        };
        let view = self.view(&bytes, Some(buffer::Target::ElementArrayBuffer));
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(triangles.len() * 3),
            component_type: Valid(accessor::GenericComponentType(ct)),
            extensions: None,
            extras: None,
            type_: Valid(accessor::Type::Scalar),
            min: None,
            max: None,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    fn times(&mut self, item: &str, times: &[f64]) -> Result<Index<json::Accessor>, ExportError> {
        let t: Vec<[f32; 1]> = times_f32(item, times)?.into_iter().map(|x| [x]).collect();
        Ok(self.shared_floats(SHARE_TIMES, &t, None, true))
    }
}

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

/// An up direction for a spot light (whose roll does not matter): the world axis least parallel
/// to the beam, in slidecast's frame.
fn light_up(l: &ExportLight) -> DVec3 {
    let d = (l.aim - l.position).normalize_or_zero();
    [DVec3::Z, DVec3::X, DVec3::Y]
        .into_iter()
        .min_by(|a, b| a.dot(d).abs().total_cmp(&b.dot(d).abs()))
        .unwrap_or(DVec3::Z)
}

fn camera_json(c: &ExportCamera) -> Result<json::Camera, ExportError> {
    let bad = |reason: &str| ExportError::BadCamera {
        name: c.name.clone(),
        reason: reason.to_owned(),
    };
    if !(c.yfov_deg > 0.0 && c.yfov_deg < 180.0) {
        return Err(bad("yfov_deg must be in (0, 180)"));
    }
    if f32_of(c.aspect).is_none_or(|a| a <= 0.0) {
        return Err(bad("aspect must be a positive finite number"));
    }
    let znear = f32_of(c.znear)
        .filter(|z| *z > 0.0)
        .ok_or_else(|| bad("znear must be positive and finite"))?;
    let zfar = match c.zfar {
        None => None,
        Some(z) => Some(
            f32_of(z)
                .filter(|z| *z > znear)
                .ok_or_else(|| bad("zfar must be finite and beyond znear"))?,
        ),
    };
    Ok(json::Camera {
        name: Some(c.name.clone()),
        orthographic: None,
        perspective: Some(json::camera::Perspective {
            aspect_ratio: Some(c.aspect as f32),
            yfov: c.yfov_deg.to_radians() as f32,
            zfar,
            znear,
            extensions: None,
            extras: None,
        }),
        type_: Valid(json::camera::Type::Perspective),
        extensions: None,
        extras: None,
    })
}

fn light_json(
    l: &ExportLight,
) -> Result<extensions::scene::khr_lights_punctual::Light, ExportError> {
    use extensions::scene::khr_lights_punctual as klp;
    let bad = |reason: &str| ExportError::BadLight {
        name: l.name.clone(),
        reason: reason.to_owned(),
    };
    if !(l.outer_cone_rad > 0.0 && l.outer_cone_rad <= std::f64::consts::FRAC_PI_2) {
        return Err(bad("outer_cone_rad must be in (0, pi/2]"));
    }
    let intensity = f32_of(l.intensity)
        .filter(|i| *i >= 0.0)
        .ok_or_else(|| bad("intensity must be finite and >= 0"))?;
    let outer = l.outer_cone_rad as f32;
    Ok(klp::Light {
        color: [1.0, 1.0, 1.0],
        extensions: None,
        extras: None,
        intensity,
        name: Some(l.name.clone()),
        range: None,
        spot: Some(klp::Spot {
            inner_cone_angle: (l.outer_cone_rad * INNER_CONE_FRACTION) as f32,
            outer_cone_angle: outer,
        }),
        type_: Valid(klp::Type::Spot),
    })
}

/// Which node a name belongs to, and what it is.
type NodeMap<'a> = HashMap<&'a str, (Index<json::Node>, NodeKind)>;

/// A mesh node's visibility keys: node, name, keys.
type VisibilityKeys<'a> = (Index<json::Node>, &'a str, &'a [(f64, bool)]);

/// Adds the animation `bake` holding every track, if there is any (see the module doc).
fn animate(
    b: &mut Builder,
    scene: &ExportScene,
    node_of: &NodeMap<'_>,
    visibility: &[VisibilityKeys<'_>],
    skipped_meshes: &[String],
) -> Result<(), ExportError> {
    let mut channels: Vec<animation::Channel> = Vec::new();
    let mut samplers: Vec<animation::Sampler> = Vec::new();
    let mut add =
        |node: Index<json::Node>, path: animation::Property, input, output, interpolation| {
            let sampler = Index::push(
                &mut samplers,
                animation::Sampler {
                    extensions: None,
                    extras: None,
                    input,
                    interpolation: Valid(interpolation),
                    output,
                },
            );
            channels.push(animation::Channel {
                sampler,
                target: animation::Target {
                    extensions: None,
                    extras: None,
                    node,
                    path: Valid(path),
                },
                extensions: None,
                extras: None,
            });
        };
    let skipped: HashSet<&str> = skipped_meshes.iter().map(String::as_str).collect();

    for tr in &scene.tracks {
        let known = || {
            node_of
                .iter()
                .filter(|(_, (_, k))| matches!(k, NodeKind::Camera | NodeKind::Light))
                .map(|(n, _)| n.to_string())
                .collect::<Vec<_>>()
        };
        let node = match node_of.get(tr.node_name.as_str()) {
            Some(&(node, NodeKind::Camera | NodeKind::Light)) => node,
            _ => {
                return Err(ExportError::UnknownNode {
                    node: tr.node_name.clone(),
                    known: known(),
                });
            }
        };
        let n = tr.times.len();
        if n == 0 || tr.positions.len() != n || tr.targets.len() != n || tr.ups.len() != n {
            return Err(ExportError::BadTrack {
                node: tr.node_name.clone(),
                reason: format!(
                    "needs as many (> 0) positions, targets and ups as times: {} times, {} positions, {} targets, {} ups",
                    n,
                    tr.positions.len(),
                    tr.targets.len(),
                    tr.ups.len()
                ),
            });
        }
        let input = b.times(&tr.node_name, &tr.times)?;
        let mut translations = Vec::with_capacity(n);
        let mut rotations: Vec<[f32; 4]> = Vec::with_capacity(n);
        for i in 0..n {
            let (t, mut q) = look_at_pose(
                &tr.node_name,
                Some(i),
                tr.positions[i],
                tr.targets[i],
                tr.ups[i],
            )?;
            if let Some(prev) = rotations.last() {
                let dot: f32 = prev.iter().zip(&q).map(|(a, b)| a * b).sum();
                if dot < 0.0 {
                    q = q.map(|c| -c);
                }
            }
            translations.push(t);
            rotations.push(q);
        }
        let out_t = b.floats(&translations, None, false);
        let out_r = b.floats(&rotations, None, false);
        add(
            node,
            animation::Property::Translation,
            input,
            out_t,
            animation::Interpolation::Linear,
        );
        add(
            node,
            animation::Property::Rotation,
            input,
            out_r,
            animation::Interpolation::Linear,
        );
    }

    for mt in &scene.morph_tracks {
        let (node, targets) = match node_of.get(mt.mesh_name.as_str()) {
            Some(&(node, NodeKind::Mesh { targets })) => (node, targets),
            _ if skipped.contains(mt.mesh_name.as_str()) => continue, // its mesh was not written
            _ => {
                let known = scene.meshes.iter().map(|m| m.name.clone()).collect();
                return Err(ExportError::UnknownNode {
                    node: mt.mesh_name.clone(),
                    known,
                });
            }
        };
        if targets == 0 || targets != mt.times.len() {
            return Err(ExportError::BadTrack {
                node: mt.mesh_name.clone(),
                reason: format!(
                    "{} key times for {} morph frames (need one key per frame)",
                    mt.times.len(),
                    targets
                ),
            });
        }
        let input = b.times(&mt.mesh_name, &mt.times)?;
        let mut w = vec![[0.0f32; 1]; targets * targets];
        for i in 0..targets {
            w[i * targets + i] = [1.0];
        }
        let output = b.floats(&w, None, false);
        add(
            node,
            animation::Property::MorphTargetWeights,
            input,
            output,
            animation::Interpolation::Linear,
        );
    }

    for &(node, name, keys) in visibility {
        let times: Vec<f64> = keys.iter().map(|k| k.0).collect();
        let input = b.times(name, &times)?;
        let scales: Vec<[f32; 3]> = keys
            .iter()
            .map(|k| if k.1 { [1.0; 3] } else { [0.0; 3] })
            .collect();
        let output = b.floats(&scales, None, false);
        add(
            node,
            animation::Property::Scale,
            input,
            output,
            animation::Interpolation::Step,
        );
    }

    if !channels.is_empty() {
        b.root.push(json::Animation {
            extensions: None,
            extras: None,
            channels,
            name: Some("bake".to_owned()),
            samplers,
        });
    }
    Ok(())
}

/// Builds the document and its binary buffer; checks all input first-hand (see [`ExportError`]).
// The gltf-json extension structs gain fields with the crate's features; `..Default::default()`
// keeps this compiling whichever features another dependency switches on.
#[allow(clippy::needless_update)]
fn build(scene: &ExportScene, format: Format, stem: &str) -> Result<Built, ExportError> {
    let mut stats = WriteStats::default();

    // Names must be unique: tracks find their nodes by name.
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

    let mut prepared = Vec::new();
    for m in &scene.meshes {
        if let Some(p) = prepare(m, scene.images.len(), &mut stats)? {
            prepared.push(p);
        }
    }

    let mut b = Builder {
        root: json::Root::default(),
        bin: Vec::new(),
        shared: HashMap::new(),
    };
    let mut extensions_used: Vec<String> = Vec::new();
    let mut image_files = Vec::new();

    // Images used by written meshes -> image, texture; one shared sampler.
    let mut texture_of: BTreeMap<usize, Index<json::Texture>> = BTreeMap::new();
    let mut used_files = HashSet::new();
    for p in &prepared {
        let ExportMaterial::Textured { image } = p.src.material else {
            continue;
        };
        if texture_of.contains_key(&image) {
            continue;
        }
        let img = &scene.images[image];
        let ext = check_image(img)?;
        if b.root.samplers.is_empty() {
            b.root.push(texture::Sampler {
                mag_filter: Some(Valid(texture::MagFilter::Linear)),
                min_filter: Some(Valid(texture::MinFilter::LinearMipmapLinear)),
                name: None,
                wrap_s: Valid(texture::WrappingMode::ClampToEdge),
                wrap_t: Valid(texture::WrappingMode::ClampToEdge),
                extensions: None,
                extras: None,
            });
        }
        let (buffer_view, mime_type, uri) = match format {
            Format::Glb => (
                Some(b.view(&img.encoded, None)),
                Some(json::image::MimeType(img.mime.to_owned())),
                None,
            ),
            Format::Gltf => {
                let base = format!("{stem}_{}", files::sanitize(&img.name));
                let mut file = format!("{base}.{ext}");
                let mut k = 2;
                while !used_files.insert(file.clone()) {
                    file = format!("{base}_{k}.{ext}");
                    k += 1;
                }
                let uri = files::uri_encode(&file);
                image_files.push((file, image));
                (None, None, Some(uri))
            }
        };
        let source = b.root.push(json::Image {
            buffer_view,
            mime_type,
            name: Some(img.name.clone()),
            uri,
            extensions: None,
            extras: None,
        });
        let tex = b.root.push(json::Texture {
            name: Some(img.name.clone()),
            sampler: Some(Index::new(0)),
            source,
            extensions: None,
            extras: None,
        });
        texture_of.insert(image, tex);
    }

    // Materials, one per distinct ExportMaterial.
    let mut material_of: Vec<(ExportMaterial, Index<json::Material>)> = Vec::new();
    for p in &prepared {
        if material_of.iter().any(|(m, _)| *m == p.src.material) {
            continue;
        }
        let mat = match p.src.material {
            ExportMaterial::Textured { image } => {
                if !extensions_used.iter().any(|e| e == "KHR_materials_unlit") {
                    extensions_used.push("KHR_materials_unlit".to_owned());
                }
                json::Material {
                    name: Some(scene.images[image].name.clone()),
                    double_sided: true,
                    pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                        base_color_texture: Some(texture::Info {
                            index: texture_of[&image],
                            tex_coord: 0,
                            extensions: None,
                            extras: None,
                        }),
                        metallic_factor: json::material::StrengthFactor(0.0),
                        roughness_factor: json::material::StrengthFactor(1.0),
                        ..Default::default()
                    },
                    extensions: Some(extensions::material::Material {
                        unlit: Some(extensions::material::Unlit {}),
                        ..Default::default()
                    }),
                    ..Default::default()
                }
            }
            ExportMaterial::Plain { base_color } => json::Material {
                name: Some(format!(
                    "plain #{}",
                    base_color
                        .iter()
                        .map(|c| format!("{:02x}", (c * 255.0).round() as u8))
                        .collect::<String>()
                )),
                // Alpha below 1 only shows when blended.
                alpha_mode: Valid(if base_color[3] < 1.0 {
                    json::material::AlphaMode::Blend
                } else {
                    json::material::AlphaMode::Opaque
                }),
                double_sided: true,
                pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                    base_color_factor: json::material::PbrBaseColorFactor(base_color),
                    metallic_factor: json::material::StrengthFactor(0.0),
                    roughness_factor: json::material::StrengthFactor(1.0),
                    ..Default::default()
                },
                ..Default::default()
            },
        };
        let idx = b.root.push(mat);
        material_of.push((p.src.material, idx));
    }

    let mut node_of: NodeMap<'_> = HashMap::new();

    if let Some(c) = &scene.camera {
        let cam = camera_json(c)?;
        let (translation, rotation) = look_at_pose(&c.name, None, c.position, c.target, c.up)?;
        let cam = b.root.push(cam);
        let node = b.root.push(json::Node {
            camera: Some(cam),
            name: Some(c.name.clone()),
            translation: Some(translation),
            rotation: Some(json::scene::UnitQuaternion(rotation)),
            ..Default::default()
        });
        node_of.insert(&c.name, (node, NodeKind::Camera));
    }

    if !scene.lights.is_empty() {
        let mut lights = Vec::new();
        for l in &scene.lights {
            lights.push(light_json(l)?);
            let (translation, rotation) =
                look_at_pose(&l.name, None, l.position, l.aim, light_up(l))?;
            let node = b.root.push(json::Node {
                name: Some(l.name.clone()),
                translation: Some(translation),
                rotation: Some(json::scene::UnitQuaternion(rotation)),
                extensions: Some(extensions::scene::Node {
                    khr_lights_punctual: Some(
                        extensions::scene::khr_lights_punctual::KhrLightsPunctual {
                            light: Index::new((lights.len() - 1) as u32),
                        },
                    ),
                    ..Default::default()
                }),
                ..Default::default()
            });
            node_of.insert(&l.name, (node, NodeKind::Light));
        }
        b.root.extensions = Some(extensions::root::Root {
            khr_lights_punctual: Some(extensions::root::KhrLightsPunctual { lights }),
            ..Default::default()
        });
        extensions_used.insert(0, "KHR_lights_punctual".to_owned());
    }

    // Meshes and their nodes; visibility keys collected for the animation.
    let mut visibility: Vec<VisibilityKeys<'_>> = Vec::new();
    for p in &prepared {
        let m = p.src;
        let mut attributes = BTreeMap::new();
        let vb = Some(buffer::Target::ArrayBuffer);
        attributes.insert(
            Valid(mesh::Semantic::Positions),
            b.floats(&p.positions, vb, true),
        );
        attributes.insert(
            Valid(mesh::Semantic::Normals),
            b.floats(&p.normals, vb, false),
        );
        if let Some(uv) = &p.uvs {
            attributes.insert(Valid(mesh::Semantic::TexCoords(0)), b.floats(uv, vb, false));
        }
        if let Some(c) = &p.colors {
            attributes.insert(Valid(mesh::Semantic::Colors(0)), b.floats(c, vb, false));
        }
        let indices = b.indices(&p.triangles, p.positions.len());
        let targets = (!p.morph_deltas.is_empty()).then(|| {
            p.morph_deltas
                .iter()
                .map(|d| mesh::MorphTarget {
                    positions: Some(b.shared_floats(SHARE_MORPH, d, vb, true)),
                    normals: None,
                    tangents: None,
                })
                .collect::<Vec<_>>()
        });
        let n_targets = p.morph_deltas.len();
        let (weights, mesh_extras) = if n_targets > 0 {
            let names: Vec<String> = (0..n_targets).map(|k| format!("frame {k}")).collect();
            let mut w = vec![0.0f32; n_targets];
            w[0] = 1.0;
            (
                Some(w),
                Some(raw(&serde_json::json!({ "targetNames": names }))?),
            )
        } else {
            (None, None)
        };
        let material = material_of
            .iter()
            .find(|(mm, _)| *mm == m.material)
            .map(|(_, i)| *i);
        let mesh_idx = b.root.push(json::Mesh {
            extensions: None,
            extras: mesh_extras,
            name: Some(m.name.clone()),
            primitives: vec![json::mesh::Primitive {
                attributes,
                extensions: None,
                extras: None,
                indices: Some(indices),
                material,
                mode: Valid(mesh::Mode::Triangles),
                targets,
            }],
            weights,
        });
        let keys = m.visibility.as_deref().filter(|k| !k.is_empty());
        let scale = match keys {
            Some(k) if !k[0].1 => Some([0.0, 0.0, 0.0]),
            _ => None,
        };
        let extras = match &m.extras {
            Some(v) => Some(raw(v)?),
            None => None,
        };
        let node = b.root.push(json::Node {
            mesh: Some(mesh_idx),
            name: Some(m.name.clone()),
            scale,
            extras,
            ..Default::default()
        });
        node_of.insert(&m.name, (node, NodeKind::Mesh { targets: n_targets }));
        if let Some(k) = keys {
            visibility.push((node, &m.name, k));
        }
    }

    animate(&mut b, scene, &node_of, &visibility, &stats.skipped_meshes)?;

    // Buffer, scene, asset.
    let Builder {
        mut root, mut bin, ..
    } = b;
    files::pad4(&mut bin, 0);
    let bin_file = format!("{stem}.bin");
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
    Ok(Built {
        root,
        bin,
        bin_file,
        image_files,
        stats,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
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
    fn times_must_increase_as_f32() {
        assert!(times_f32("x", &[0.0, 1.0, 2.0]).is_ok());
        // distinct as f64, equal as f32
        assert!(matches!(
            times_f32("x", &[1.0, 1.0 + 1e-12]),
            Err(ExportError::BadTimes { index: 1, .. })
        ));
        assert!(matches!(
            times_f32("x", &[-1.0]),
            Err(ExportError::BadTimes { index: 0, .. })
        ));
        assert!(matches!(
            times_f32("x", &[0.0, f64::NAN]),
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
        assert_eq!(
            stats.files,
            vec![nested.clone(), dir.path().join("a/b/c.bin")]
        );
        let total: u64 = stats
            .files
            .iter()
            .map(|f| std::fs::metadata(f).unwrap().len())
            .sum();
        assert_eq!(stats.bytes, total);
    }
}
