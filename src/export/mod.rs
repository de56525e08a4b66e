//! Export: turning baked geometry into glTF 2.0 files.
//!
//! The bakes hand over an [`ExportScene`]: meshes in slidecast's world (right-handed, Z up,
//! metres, `f64`), an optional camera, spot lights, images, and the animation that encodes what
//! moves (design.md, "Animation encodings"):
//!
//! - moving vertices with fixed triangles and UVs: [`ExportMesh::morph_frames`] (POSITION morph
//!   targets) plus a [`MorphTrack`] with one-hot weights, weight `i` = 1 at `times[i]`;
//! - a flipbook: one mesh per frame (or run of frames) with [`ExportMesh::visibility`] keys, written
//!   as STEP-interpolated node scale 1/0;
//! - a moving eye or lamp: a [`NodeTrack`] of look-at keys, written as node translation and
//!   rotation.
//!
//! [`write_scene`] writes `.glb` (one file) or `.gltf` (JSON, `<stem>.<tag>.bin` and the images beside
//! it), atomically. Everything is converted to glTF's Y-up frame here, and only here:
//! a world point (x, y, z) becomes (x, z, -y), and numbers become `f32`.
//! [`encode`] chooses, per item, how its frames become meshes and tracks (a still, morph targets
//! or a flipbook: [`encode::encode_item`]). The document itself is built in [`gltf`], phase by
//! phase; file handling lives in [`files`].

pub mod encode;
pub mod files;
pub mod gltf;

use std::path::PathBuf;

use glam::{DVec2, DVec3};

pub use gltf::{
    Format, quantized_frames, texture_stretch, write_scene, write_scene_with, written_frames,
    written_point,
};

/// An encoded picture (a slide's image) to embed or write beside the glTF.
#[derive(Clone, Debug)]
pub struct ExportImage {
    /// Name of the glTF image; also part of the image's file name for `.gltf` output.
    pub name: String,
    /// The PNG or JPEG file's bytes, written as they are.
    pub encoded: Vec<u8>,
    /// `"image/png"` or `"image/jpeg"`; must match the bytes' signature.
    pub mime: &'static str,
    /// Width in pixels (informational; the bytes are not decoded).
    pub width: u32,
    /// Height in pixels (informational; the bytes are not decoded).
    pub height: u32,
}

/// How a mesh looks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ExportMaterial {
    /// The baked picture: an unlit (KHR_materials_unlit) double-sided material whose
    /// baseColorTexture is `images[image]`, sampled with TEXCOORD_0.
    Textured {
        /// Index into [`ExportScene::images`].
        image: usize,
    },
    /// An untextured surface: a standard metallic-roughness material (metallic 0, roughness 1),
    /// double-sided, with this linear RGBA base colour (each component in 0..=1); alpha below 1
    /// makes it a BLEND material.
    Plain {
        /// Linear RGBA, each in 0..=1.
        base_color: [f32; 4],
    },
}

/// One triangle mesh, written as one node with one mesh of one primitive.
#[derive(Clone, Debug)]
pub struct ExportMesh {
    /// Node (and mesh) name, e.g. `"projection:p1:sheet"`, `"surface:sheet"`. Unique in the scene.
    pub name: String,
    /// Vertex positions, slidecast world (Z up, metres).
    pub positions: Vec<DVec3>,
    /// Unit vertex normals, slidecast world. Renormalized on write; a zero or non-finite normal
    /// is an error.
    pub normals: Vec<DVec3>,
    /// Texture coordinates in glTF's convention (origin at the image's top-left corner), written
    /// as TEXCOORD_0. Required for [`ExportMaterial::Textured`].
    pub uvs: Option<Vec<DVec2>>,
    /// Shading g per vertex, clamped to 0..=1 on write, written as COLOR_0 (FLOAT VEC3 g, g, g).
    pub colors: Option<Vec<f64>>,
    /// Triangles, counter-clockwise seen from the side the normals point to. Triangles that
    /// repeat a vertex index are dropped (counted in [`WriteStats::dropped_triangles`]); a mesh
    /// left without triangles is not written at all (no node, no mesh).
    pub triangles: Vec<[u32; 3]>,
    /// The material.
    pub material: ExportMaterial,
    /// The node's `extras`, e.g. `{"slidecast": {"kind": ..., "triangles": ..., ...}}`.
    pub extras: Option<serde_json::Value>,
    /// Empty: no morph targets. Otherwise the absolute positions of every frame (each as long as
    /// `positions`); written as POSITION morph targets holding `frame - positions`, named
    /// `"frame 0"`, `"frame 1"`, ... in the mesh's `extras.targetNames`. The mesh's default
    /// weights are one-hot at frame 0, so a viewer that does not play the animation shows
    /// frame 0. Identical delta sets share one accessor.
    pub morph_frames: Vec<Vec<DVec3>>,
    /// STEP keys `(time in s, visible)` of the node's scale (1, 1, 1) / (0, 0, 0), times strictly
    /// increasing. `None` (or an empty list) = always visible. The node's static scale is the
    /// first key's state.
    pub visibility: Option<Vec<(f64, bool)>>,
}

/// The observer: the perspective camera node (`"eye"`).
#[derive(Clone, Debug)]
pub struct ExportCamera {
    /// Node and camera name.
    pub name: String,
    /// Eye point, world.
    pub position: DVec3,
    /// Point looked at, world.
    pub target: DVec3,
    /// Up direction, world; must not be parallel to `target - position`.
    pub up: DVec3,
    /// Vertical field of view in degrees, in (0, 180).
    pub yfov_deg: f64,
    /// Width / height of the view, > 0.
    pub aspect: f64,
    /// Near clipping distance, > 0.
    pub znear: f64,
    /// Far clipping distance, > `znear`; `None` = infinite.
    pub zfar: Option<f64>,
}

/// A projector's lamp: a KHR_lights_punctual spot light.
#[derive(Clone, Debug)]
pub struct ExportLight {
    /// Node and light name, e.g. `"projector:p1"`.
    pub name: String,
    /// The lamp L, world.
    pub position: DVec3,
    /// The point the spot is aimed at (the slide's centre M), world.
    pub aim: DVec3,
    /// Half-angle of the cone in radians, in (0, pi/2]; the inner cone is
    /// [`gltf::INNER_CONE_FRACTION`] of it.
    pub outer_cone_rad: f64,
    /// Luminous intensity in candela, >= 0.
    pub intensity: f64,
}

/// Look-at animation of a camera or light node: at `times[i]` the node sits at `positions[i]`,
/// looks at `targets[i]` with `ups[i]` up. Written as LINEAR translation and rotation samplers
/// (consecutive quaternions kept in the same hemisphere, so the slerp takes the short way).
#[derive(Clone, Debug)]
pub struct NodeTrack {
    /// Name of an [`ExportCamera`] or [`ExportLight`] of the scene.
    pub node_name: String,
    /// Key times in seconds, >= 0, strictly increasing (also after rounding to f32).
    pub times: Vec<f64>,
    /// Node positions, world.
    pub positions: Vec<DVec3>,
    /// Points looked at, world.
    pub targets: Vec<DVec3>,
    /// Up directions, world.
    pub ups: Vec<DVec3>,
}

/// One-hot morph weights for a mesh with morph frames: at `times[i]` weight `i` is 1 and all
/// others 0. Written LINEAR: exact one-hot at every key, and a viewer playing at a higher frame
/// rate blends neighbouring frames (the vertices move in straight lines between keys).
#[derive(Clone, Debug)]
pub struct MorphTrack {
    /// Name of an [`ExportMesh`] with `morph_frames.len() == times.len()`.
    pub mesh_name: String,
    /// Key times in seconds, >= 0, strictly increasing (also after rounding to f32).
    pub times: Vec<f64>,
}

/// Everything one output file holds.
#[derive(Clone, Debug, Default)]
pub struct ExportScene {
    /// The eye, if any.
    pub camera: Option<ExportCamera>,
    /// Projector lamps.
    pub lights: Vec<ExportLight>,
    /// Baked and surface meshes.
    pub meshes: Vec<ExportMesh>,
    /// Images referenced by [`ExportMaterial::Textured`]; images no written mesh uses are left out.
    pub images: Vec<ExportImage>,
    /// Camera / light animation.
    pub tracks: Vec<NodeTrack>,
    /// Morph weight animation.
    pub morph_tracks: Vec<MorphTrack>,
    /// Written to `asset.extras`.
    pub generator_extras: Option<serde_json::Value>,
    /// How vertex data is stored.
    pub compression: Compression,
    /// With [`Compression::Quantize`] or [`Compression::Meshopt`]: what quantizing does to a
    /// mesh's texture error, as the bake's own probe measured it on the dequantized values
    /// ([`quantized_frames`]), by mesh name: `(name, the largest increase of a sample's error,
    /// the error after quantizing, each sample's own error plus its own increase)`, texels. A
    /// mesh listed here is quantized or not by that error; the others by the first-order
    /// measure of the `quantize` module.
    pub quantization_measured: Vec<(String, f64, f64)>,
    /// Images also written as files of their own, `(path, index into images)` (a `[[texture]]`'s
    /// PNG, or its PNG sequence, beside the glTF): staged with the glTF's own files and renamed
    /// before the main file in one all-or-nothing commit ([`files::Staging`]).
    pub side_files: Vec<(PathBuf, usize)>,
}

/// How vertex data is stored (`[output] compress`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Compression {
    /// `f32` everywhere.
    #[default]
    None,
    /// KHR_mesh_quantization integers (see [`gltf`]'s `quantize` module), for each mesh whose
    /// texture error after quantizing stays within `tolerance` texels; the others stay `f32`.
    Quantize {
        /// The scene's `output.tolerance`, texels.
        tolerance: f64,
    },
    /// [`Compression::Quantize`], then EXT_meshopt_compression's lossless codecs over the
    /// vertex, index, morph and animation views (see [`gltf`]'s `meshopt` module).
    Meshopt {
        /// The scene's `output.tolerance`, texels.
        tolerance: f64,
    },
}

/// What quantizing measured for one mesh ([`Compression::Quantize`]).
#[derive(Clone, Debug, PartialEq)]
pub struct QuantizedMesh {
    /// The mesh's name.
    pub mesh: String,
    /// The position step, metres (`s / 32767`).
    pub position_step: f64,
    /// Whether the UVs were quantized (all in 0..=1) or stayed `f32`.
    pub uv_quantized: bool,
    /// The largest texture error quantizing adds, texels (`None`: an untextured mesh).
    pub added_error_texels: Option<f64>,
    /// The bake's error plus the added error, texels (`None`: an untextured mesh).
    pub error_texels: Option<f64>,
    /// Written quantized; `false`: `error_texels` would pass the tolerance, so it stayed `f32`.
    pub quantized: bool,
}

/// What [`write_scene`] wrote.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WriteStats {
    /// Total bytes of all files written.
    pub bytes: u64,
    /// The files written, the main file first.
    pub files: Vec<PathBuf>,
    /// Names of meshes left out because they had no (non-degenerate) triangles.
    pub skipped_meshes: Vec<String>,
    /// Triangles dropped because they repeat a vertex index.
    pub dropped_triangles: usize,
    /// Time spent building the document and its binary buffer (glTF JSON, accessors, GLB).
    pub encode_time: std::time::Duration,
    /// Time spent writing the files (temporary files, then renamed into place).
    pub write_time: std::time::Duration,
    /// What quantizing measured, per mesh (empty for [`Compression::None`]).
    pub quantized: Vec<QuantizedMesh>,
}

/// Why a scene could not be written. Every variant but [`ExportError::Io`] and
/// [`ExportError::Internal`] is caused by the input scene.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The output path ends in neither `.glb` nor `.gltf`.
    #[error("{path}: unsupported output file type, expected a .glb or .gltf file")]
    UnsupportedExtension {
        /// The path given.
        path: PathBuf,
    },
    /// Creating the directory, writing a temporary file or renaming it into place failed.
    #[error("{path}: {source}")]
    Io {
        /// The file or directory concerned.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// Two nodes (camera, lights, meshes) have the same name.
    #[error("two nodes are named {name:?}; node names must be unique")]
    DuplicateName {
        /// The repeated name.
        name: String,
    },
    /// An attribute (normals, uvs, colors, a morph frame) has a different length than `positions`.
    #[error(
        "mesh {mesh:?}: {attribute} has {found} entries, expected {expected} (one per position)"
    )]
    LengthMismatch {
        /// The mesh.
        mesh: String,
        /// Which array, e.g. `"normals"`, `"morph frame 3"`.
        attribute: String,
        /// `positions.len()`.
        expected: usize,
        /// Its length.
        found: usize,
    },
    /// A triangle refers to a vertex index >= `positions.len()`.
    #[error(
        "mesh {mesh:?}: triangle {triangle} uses vertex {index}, but there are {vertex_count} vertices"
    )]
    IndexOutOfRange {
        /// The mesh.
        mesh: String,
        /// Index of the triangle.
        triangle: usize,
        /// The bad vertex index.
        index: u32,
        /// `positions.len()`.
        vertex_count: usize,
    },
    /// A number is NaN or infinite, or too large for f32.
    #[error("{item:?}: {what} [{index}] is not finite or does not fit an f32")]
    NonFinite {
        /// The node or image concerned.
        item: String,
        /// Which value, e.g. `"positions"`, `"yfov_deg"`.
        what: String,
        /// Index within the array (0 for scalars).
        index: usize,
    },
    /// A normal has zero (or non-finite) length.
    #[error("mesh {mesh:?}: normal {index} has zero length")]
    ZeroNormal {
        /// The mesh.
        mesh: String,
        /// The vertex.
        index: usize,
    },
    /// A textured mesh has no `uvs`.
    #[error("mesh {mesh:?} is textured but has no uvs")]
    MissingUvs {
        /// The mesh.
        mesh: String,
    },
    /// A textured mesh refers to an image index that does not exist.
    #[error("mesh {mesh:?} uses image {image}, but the scene has {count} images")]
    NoSuchImage {
        /// The mesh.
        mesh: String,
        /// The index asked for.
        image: usize,
        /// `images.len()`.
        count: usize,
    },
    /// A plain material's colour is outside 0..=1 or not finite.
    #[error("mesh {mesh:?}: base colour {color:?} is not in 0..=1")]
    BadColor {
        /// The mesh.
        mesh: String,
        /// The colour given.
        color: [f32; 4],
    },
    /// An image's MIME type is neither PNG nor JPEG, or its bytes are not of that type.
    #[error("image {image:?}: {reason}")]
    BadImage {
        /// The image's name.
        image: String,
        /// What is wrong.
        reason: String,
    },
    /// A camera parameter is out of range (yfov, aspect, znear, zfar).
    #[error("camera {name:?}: {reason}")]
    BadCamera {
        /// The camera.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// A light parameter is out of range (cone angle, intensity).
    #[error("light {name:?}: {reason}")]
    BadLight {
        /// The light.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// The eye or lamp looks at its own position, or its up direction is parallel to the view
    /// direction, so no orientation follows.
    #[error("node {node:?}{}: look-at is degenerate (target at the position, or up parallel to the view direction)", key.map(|k| format!(", key {k}")).unwrap_or_default())]
    DegenerateLookAt {
        /// The camera or light.
        node: String,
        /// The track key, `None` for the static pose.
        key: Option<usize>,
    },
    /// A track names a node that is not there (tracks may only name cameras and lights, morph
    /// tracks only meshes).
    #[error("track names {node:?}, which is none of: {known:?}")]
    UnknownNode {
        /// The name asked for.
        node: String,
        /// The names that could be used.
        known: Vec<String>,
    },
    /// A track's arrays are empty or of different lengths, or a morph track's key count differs
    /// from its mesh's morph frame count.
    #[error("track of {node:?}: {reason}")]
    BadTrack {
        /// The node.
        node: String,
        /// What is wrong.
        reason: String,
    },
    /// Key times are negative, not finite, or not strictly increasing once rounded to f32.
    #[error(
        "{item:?}: key time {index} is negative, not finite or not after the one before (as f32)"
    )]
    BadTimes {
        /// The node whose keys these are.
        item: String,
        /// The first bad key.
        index: usize,
    },
    /// More data than glTF can address (a GLB over 4 GiB, 2^32 - 1 or more vertices).
    #[error("too large for glTF: {what}")]
    TooLarge {
        /// What overflowed.
        what: String,
    },
    /// Serializing the JSON failed (a bug, not bad input).
    #[error("internal error: {0}")]
    Internal(String),
}
