//! Loading triangle meshes from Wavefront OBJ and glTF 2.0 (`.gltf`, `.glb`) files into
//! slidecast's world frame (right-handed, **Z up**, metres).
//!
//! [`load_mesh`] picks the reader by the file's extension (case-insensitive) and returns one
//! [`TriangleMesh`]: all triangles of the file merged into one indexed list, `f64` positions,
//! per-vertex unit normals when the file had them for every triangle. [`load_asset`] reads the
//! same file as a [`MeshAsset`]: its parts as the user made them (UVs, index order, names, base
//! colour), for the texture bake.
//!
//! Files: `mod.rs` (types, errors, dispatch, clean-up), `obj.rs` / `gltf.rs` (the readers behind
//! [`load_mesh`]), `obj_asset.rs` / `mtl.rs` / `gltf_asset.rs` (behind [`load_asset`]).
//!
//! # Axes
//! - **OBJ** coordinates are taken as they are: an OBJ point `(x, y, z)` is the slidecast point
//!   `(x, y, z)`, with Z up. OBJ itself has no axis convention, and Blender's OBJ exporter writes
//!   **Y up** by default ("Forward -Z, Up Y"); such a file loads lying on its back. Export from
//!   Blender with "Up: Z, Forward: Y" (or rotate the mesh in the scene file) to keep Blender's own
//!   Z-up orientation. The loader does not guess.
//! - **glTF** is Y up by definition (glTF 2.0 §3.4), so a glTF world point `(X, Y, Z)` becomes the
//!   slidecast point `(X, -Z, Y)`: the inverse of the writer's `(x, y, z) -> (x, z, -y)`, so that a
//!   file slidecast wrote loads back where it was. This is a proper rotation (+90° about X), so
//!   windings and normals keep their sense.
//!
//! # glTF: what is read
//! Every primitive of mode `TRIANGLES`, `TRIANGLE_STRIP` or `TRIANGLE_FAN` of every mesh reachable
//! from the default scene (scene 0 when the file names no default), indexed or not. Each node's
//! world matrix `W = L_root ... L_parent L_node` is composed in `f64` from the node's TRS (the
//! quaternion is renormalised in `f64`) or matrix. Positions map as `p -> W p`, normals as
//! `n -> sign(det W) cof(W) n` (`cof(W) = det(W) W^-T`, the cofactor matrix, which stays defined
//! when `W` is singular), then renormalised. A node with `det W < 0` mirrors its mesh, so its
//! triangles' windings are flipped (`[a, b, c] -> [a, c, b]`) to keep the front faces and the
//! normals on the same side. Skins, morph targets (the base shape is read), points and lines are
//! ignored; images are never decoded. Compressed geometry (Draco, meshopt) is refused.
//!
//! # Clean-up, common to both formats
//! - Non-finite coordinates and out-of-range indices are errors ([`MeshError`]).
//! - Degenerate triangles (zero area at working precision, see [`DEGENERATE_REL_TOL`]) are dropped
//!   and counted in [`TriangleMesh::dropped_degenerate`]; no triangle left is an error.
//! - A normal of zero length (in the file, or collapsed by a singular node matrix) is replaced by
//!   the area-weighted mean of the kept triangles' normals around its vertex, counted in
//!   [`TriangleMesh::repaired_normals`].
//! - Vertices that no kept triangle uses stay in [`TriangleMesh::positions`] (indices are not
//!   renumbered).

mod gltf;
mod gltf_asset;
mod mtl;
mod obj;
mod obj_asset;
#[cfg(test)]
mod tests;
#[cfg(test)]
mod tests_asset;

use std::path::{Path, PathBuf};

use glam::DVec3;

pub use self::gltf::gltf_to_z_up;
pub use self::gltf_asset::percent_decode;
pub use self::gltf_asset::z_up_world;
use crate::surface::asset::MeshAsset;

/// Relative tolerance (dimensionless) below which a triangle counts as degenerate (zero area).
///
/// A triangle `ABC` is dropped when `|(B - A) x (C - A)| <= DEGENERATE_REL_TOL * l_max^2`, with
/// `l_max` its longest edge. Since `|(B - A) x (C - A)| = l_max * h` (`h` the height over the
/// longest edge), this says: its height is at most `1e-12` of its longest edge, i.e. a few hundred
/// f64 ulps; triangles with repeated vertices have exactly zero area. Thin triangles above this
/// are kept: the ray caster handles them.
pub const DEGENERATE_REL_TOL: f64 = 1e-12;

/// Largest mesh file read, in bytes: 2 GiB. [`load_mesh`] and [`load_asset`] refuse a bigger file
/// (and an `.mtl` or external glTF buffer over it) before reading it, as they refuse anything
/// that is not a regular file (a directory, `/dev/zero`, a pipe), so that a hostile path cannot
/// make them read without bound. 2 GiB is about 40 M OBJ triangles, far beyond what a projection
/// screen needs, and within what the loaders can hold in memory.
pub const MAX_MESH_FILE_BYTES: u64 = 2 << 30;

/// Refuses what is not a regular file of at most [`MAX_MESH_FILE_BYTES`] (following symlinks),
/// before any byte is read.
pub(crate) fn check_mesh_file(path: &Path) -> Result<(), MeshError> {
    let meta = std::fs::metadata(path).map_err(|e| MeshError::Unreadable {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })?;
    if !meta.is_file() {
        return Err(MeshError::NotAFile {
            path: path.to_path_buf(),
        });
    }
    if meta.len() > MAX_MESH_FILE_BYTES {
        return Err(MeshError::TooLarge {
            path: path.to_path_buf(),
            bytes: meta.len(),
        });
    }
    Ok(())
}

/// A triangle mesh in slidecast's world frame (Z up, metres), as read by [`load_mesh`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct TriangleMesh {
    /// Vertex positions (finite).
    pub positions: Vec<DVec3>,
    /// Triangles as indices into `positions`, counter-clockwise seen from their front.
    pub triangles: Vec<[u32; 3]>,
    /// Per-vertex unit normals, one per position, when the file gave normals for every triangle;
    /// `None` when any triangle lacked them.
    pub normals: Option<Vec<DVec3>>,
    /// Number of degenerate (zero-area, see [`DEGENERATE_REL_TOL`]) triangles that were dropped.
    pub dropped_degenerate: usize,
    /// Number of vertex normals that could not be normalised (zero length in the file, or
    /// collapsed by a singular glTF node matrix) and were replaced by the area-weighted mean of
    /// the adjacent triangles' normals (or `+Z` for a vertex that no triangle uses).
    pub repaired_normals: usize,
}

impl TriangleMesh {
    /// Axis-aligned bounds `(min, max)` of the vertices that triangles use; `None` when there
    /// are no triangles.
    pub fn bounds(&self) -> Option<(DVec3, DVec3)> {
        let mut it = self
            .triangles
            .iter()
            .flatten()
            .filter_map(|&i| self.positions.get(i as usize));
        let first = *it.next()?;
        Some(it.fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))))
    }

    /// The corners `[A, B, C]` of triangle `index`; `None` when `index` or one of its vertex
    /// indices is out of range.
    pub fn triangle_corners(&self, index: usize) -> Option<[DVec3; 3]> {
        let t = self.triangles.get(index)?;
        Some([
            *self.positions.get(t[0] as usize)?,
            *self.positions.get(t[1] as usize)?,
            *self.positions.get(t[2] as usize)?,
        ])
    }
}

/// Whether triangle `abc` is degenerate in the sense of [`DEGENERATE_REL_TOL`].
pub fn is_degenerate(a: DVec3, b: DVec3, c: DVec3) -> bool {
    let l2 = (b - a)
        .length_squared()
        .max((c - b).length_squared())
        .max((a - c).length_squared());
    let twice_area = (b - a).cross(c - a).length();
    // A NaN (never produced from finite input) counts as degenerate too.
    twice_area.is_nan() || twice_area <= DEGENERATE_REL_TOL * l2
}

/// Why a mesh file could not be loaded. Every variant names the file.
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file, or a buffer file a `.gltf` refers to, could not be opened or read (missing,
    /// no permission, I/O failure).
    #[error("{}: cannot read mesh file: {detail}", path.display())]
    Unreadable {
        /// The mesh file.
        path: PathBuf,
        /// What failed, as the operating system or the glTF reader said it.
        detail: String,
    },
    /// The path (or an `.mtl` or glTF buffer file it refers to) is not a regular file: a
    /// directory, a device such as `/dev/zero`, a pipe.
    #[error("{}: not a regular file (a directory, device or pipe)", path.display())]
    NotAFile {
        /// The path.
        path: PathBuf,
    },
    /// The file (or an `.mtl` or glTF buffer file it refers to) is bigger than
    /// [`MAX_MESH_FILE_BYTES`].
    #[error(
        "{}: {bytes} bytes, over the {} byte limit of a mesh file (MAX_MESH_FILE_BYTES)",
        path.display(),
        MAX_MESH_FILE_BYTES
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size in bytes.
        bytes: u64,
    },
    /// The file's extension is none of `.obj`, `.gltf`, `.glb` (case-insensitive).
    #[error("{}: unsupported mesh file extension (expected .obj, .gltf or .glb)", path.display())]
    UnsupportedExtension {
        /// The mesh file.
        path: PathBuf,
    },
    /// The file is not valid OBJ / glTF: a malformed line or record, non-UTF-8 OBJ text, invalid
    /// JSON, a glTF that fails validation (e.g. POSITION without min/max), a node hierarchy that
    /// is not a tree, a primitive without positions, a required glTF extension that is not
    /// supported (Draco, meshopt, mesh quantization); for [`load_asset`] also a bad `.mtl`
    /// statement, a missing `.mtl` or texture image, a non-finite OBJ number or an OBJ face index
    /// out of range (with its line).
    #[error("{}{}: {detail}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Parse {
        /// The mesh file, or the `.mtl` file the error is in.
        path: PathBuf,
        /// 1-based line of an OBJ or `.mtl` file where the error was found, when it is known.
        line: Option<usize>,
        /// What is wrong.
        detail: String,
    },
    /// The glTF file has no scene to take triangles from.
    #[error("{}: the glTF file has no scene", path.display())]
    NoScene {
        /// The mesh file.
        path: PathBuf,
    },
    /// No triangle is left: the file has none (only points or lines, an empty scene), or all of
    /// them were degenerate.
    #[error("{}: no triangles ({dropped_degenerate} degenerate ones dropped)", path.display())]
    NoTriangles {
        /// The mesh file.
        path: PathBuf,
        /// How many degenerate triangles were dropped.
        dropped_degenerate: usize,
    },
    /// A coordinate (vertex position, normal, or glTF node transform entry) is NaN or infinite,
    /// in the file or after applying the node transforms; also a glTF rotation quaternion of zero
    /// length.
    #[error("{}: non-finite {what} {index}", path.display())]
    NonFinite {
        /// The mesh file.
        path: PathBuf,
        /// `"vertex position"`, `"vertex normal"` or `"node transform of node"`.
        what: &'static str,
        /// Index of the vertex (in the merged mesh) or of the glTF node.
        index: usize,
    },
    /// A triangle refers to a vertex (or an OBJ face to a normal) that does not exist.
    #[error("{}: index out of range: {detail}", path.display())]
    IndexOutOfRange {
        /// The mesh file.
        path: PathBuf,
        /// Which index, and the number of vertices it should be below, when known.
        detail: String,
    },
    /// The merged mesh has more vertices than `u32` indices can address.
    #[error("{}: too many vertices ({count}; at most {} are supported)", path.display(), u32::MAX)]
    TooManyVertices {
        /// The mesh file.
        path: PathBuf,
        /// The number of vertices.
        count: usize,
    },
}

/// Loads all triangles of a mesh file into one [`TriangleMesh`] in slidecast's frame (Z up).
///
/// `.obj` files are read with their coordinates as they are; `.gltf` / `.glb` files take every
/// triangle primitive of the default scene with node transforms applied and glTF's Y up turned to
/// Z up (see the module docs for the details and the clean-up applied).
pub fn load_mesh(path: &Path) -> Result<TriangleMesh, MeshError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if matches!(ext.as_deref(), Some("obj" | "gltf" | "glb")) {
        check_mesh_file(path)?;
    }
    let raw = match ext.as_deref() {
        Some("obj") => obj::read_obj(path)?,
        Some("gltf") | Some("glb") => self::gltf::read_gltf(path)?,
        _ => {
            return Err(MeshError::UnsupportedExtension {
                path: path.to_path_buf(),
            });
        }
    };
    finish(path, raw)
}

/// Loads a mesh file as the user made it: every part with its own vertices, UVs, normals, index
/// order, names and base colour (see [`crate::surface::asset`] for the conventions).
///
/// The extension picks the reader as in [`load_mesh`]. The parts describe the same triangles as
/// [`load_mesh`]: concatenated in order, degenerate ones dropped, their
/// [`world_triangle`](crate::surface::asset::AssetPart::world_triangle)s are `load_mesh`'s
/// triangles, corner for corner, equal as `f64` values. Unlike `load_mesh`, degenerate triangles
/// are kept (and counted in [`MeshAsset::degenerate_triangles`]), and vertices are not welded
/// across parts.
///
/// - **glTF**: one part per `TRIANGLES` / `TRIANGLE_STRIP` / `TRIANGLE_FAN` primitive of every
///   mesh node of the default scene, in the walk order of `load_mesh`. TEXCOORD_0 (float, or
///   normalised `u8` / `u16`) as stored; `baseColorFactor`; `baseColorTexture`'s image as a file
///   (the URI resolved against the glTF's folder, which must exist), a decoded `data:` URI or a
///   buffer view's bytes. A texture on another UV set or with `KHR_texture_transform` is kept and
///   reported in [`MeshAsset::warnings`].
/// - **OBJ**: one part per run of faces under one `o` / `g` name and `usemtl` material; one vertex
///   per distinct `v/vt/vn` triple of the part, in order of first use; polygons fanned in file
///   order; `vt (s, t)` stored as `(s, 1 - t)`. `mtllib` files (relative to the OBJ's folder)
///   give `Kd`, `d` / `Tr` and `map_Kd` (relative to the `.mtl`'s folder). A part's UVs (normals)
///   are `None` unless every one of its vertices has a `vt` (`vn`).
///
/// Errors: as `load_mesh`'s, and a [`MeshError::Parse`] naming the file and line for a bad OBJ
/// or `.mtl` statement, a non-finite OBJ number, a face index out of range, a missing `.mtl` or
/// `map_Kd` image (naming the `.obj` or `.mtl` line that refers to it).
pub fn load_asset(path: &Path) -> Result<MeshAsset, MeshError> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if matches!(ext.as_deref(), Some("obj" | "gltf" | "glb")) {
        check_mesh_file(path)?;
    }
    let mut asset = match ext.as_deref() {
        Some("obj") => obj_asset::read_obj_asset(path)?,
        Some("gltf") | Some("glb") => gltf_asset::read_gltf_asset(path)?,
        _ => {
            return Err(MeshError::UnsupportedExtension {
                path: path.to_path_buf(),
            });
        }
    };
    let mut kept = 0usize;
    for part in &asset.parts {
        if u32::try_from(part.positions.len()).is_err() {
            return Err(MeshError::TooManyVertices {
                path: path.to_path_buf(),
                count: part.positions.len(),
            });
        }
        for t in 0..part.triangles.len() {
            let [a, b, c] = part.world_triangle(t);
            if is_degenerate(a, b, c) {
                asset.degenerate_triangles += 1;
            } else {
                kept += 1;
            }
        }
    }
    if kept == 0 {
        return Err(MeshError::NoTriangles {
            path: path.to_path_buf(),
            dropped_degenerate: asset.degenerate_triangles,
        });
    }
    Ok(asset)
}

/// Merged, not yet checked geometry from one file.
#[derive(Default)]
struct RawMesh {
    positions: Vec<DVec3>,
    /// Indices into `positions`, not yet range-checked (u64 so that nothing wraps).
    triangles: Vec<[u64; 3]>,
    /// Normals, one per position, or `None` when some triangle had none.
    normals: Option<Vec<DVec3>>,
}

/// Checks, drops degenerate triangles and normalises normals (see the module docs).
fn finish(path: &Path, raw: RawMesh) -> Result<TriangleMesh, MeshError> {
    let n = raw.positions.len();
    if u32::try_from(n).is_err() {
        return Err(MeshError::TooManyVertices {
            path: path.to_path_buf(),
            count: n,
        });
    }
    if let Some(i) = raw.positions.iter().position(|p| !p.is_finite()) {
        return Err(MeshError::NonFinite {
            path: path.to_path_buf(),
            what: "vertex position",
            index: i,
        });
    }
    if let Some(normals) = &raw.normals {
        if let Some(i) = normals.iter().position(|p| !p.is_finite()) {
            return Err(MeshError::NonFinite {
                path: path.to_path_buf(),
                what: "vertex normal",
                index: i,
            });
        }
    }
    let mut triangles = Vec::with_capacity(raw.triangles.len());
    let mut dropped_degenerate = 0;
    for (ti, t) in raw.triangles.iter().enumerate() {
        if let Some(&bad) = t.iter().find(|&&i| i >= n as u64) {
            return Err(MeshError::IndexOutOfRange {
                path: path.to_path_buf(),
                detail: format!("triangle {ti} refers to vertex {bad}, but there are {n} vertices"),
            });
        }
        let t = [t[0] as u32, t[1] as u32, t[2] as u32];
        let [a, b, c] = t.map(|i| raw.positions[i as usize]);
        if is_degenerate(a, b, c) {
            dropped_degenerate += 1;
        } else {
            triangles.push(t);
        }
    }
    if triangles.is_empty() {
        return Err(MeshError::NoTriangles {
            path: path.to_path_buf(),
            dropped_degenerate,
        });
    }
    let mut repaired_normals = 0;
    let normals = raw.normals.map(|mut normals| {
        let bad: Vec<usize> = (0..normals.len())
            .filter(|&i| normals[i].try_normalize().is_none())
            .collect();
        for n in normals.iter_mut() {
            *n = n.normalize_or_zero();
        }
        if !bad.is_empty() {
            repaired_normals = bad.len();
            let mut sum = vec![DVec3::ZERO; normals.len()];
            for t in &triangles {
                let [a, b, c] = t.map(|i| raw.positions[i as usize]);
                // |(b-a) x (c-a)| is twice the area: an area-weighted sum.
                let fn_ = (b - a).cross(c - a);
                for &i in t {
                    sum[i as usize] += fn_;
                }
            }
            for i in bad {
                normals[i] = sum[i].try_normalize().unwrap_or(DVec3::Z);
            }
        }
        normals
    });
    Ok(TriangleMesh {
        positions: raw.positions,
        triangles,
        normals,
        dropped_degenerate,
        repaired_normals,
    })
}
