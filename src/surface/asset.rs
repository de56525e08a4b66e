//! A mesh file as the user made it: the vertex arrays, UVs, normals, index order, names and
//! base colour of every part, kept so that the texture bake (`[[texture]]`) can hand the user's
//! own asset back with the projected light baked into its UV texture.
//!
//! [`crate::surface::mesh_io::load_mesh`] merges a file into one welded [`TriangleMesh`] for ray
//! casting; a [`MeshAsset`] keeps what that merge throws away. Both describe the same triangles in
//! the same world frame (Z up, metres).
//!
//! # Conventions
//! - **Positions** are the file's own values (`f32` for glTF, parsed `f64` for OBJ) in the part's
//!   own frame; [`AssetPart::to_world`] takes them to slidecast's world (Z up), applying the glTF
//!   node's world matrix and glTF's Y-up -> Z-up turn `(X, Y, Z) -> (X, -Z, Y)`.
//! - **UVs** follow glTF's TEXCOORD_0 convention: origin at the image's top-left corner, `v`
//!   pointing down. An OBJ `vt (s, t)` (origin bottom-left) is stored as `(s, 1 - t)`.
//! - **Index order** is the file's: glTF indices as they are (strips and fans expanded to lists);
//!   OBJ faces fan-triangulated in file order, one vertex per distinct `v/vt/vn` triple in order of
//!   first use (as Blender's OBJ importer does).
//!
//! [`TriangleMesh`]: crate::surface::mesh_io::TriangleMesh

use std::path::PathBuf;

use glam::{DMat4, DVec2, DVec3};

/// Every triangle part of a mesh file, in file order (glTF: one part per primitive of every mesh
/// node reachable from the default scene; OBJ: one part per `usemtl` run, or one part).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeshAsset {
    /// The file the asset was read from.
    pub path: PathBuf,
    /// The parts, in file order.
    pub parts: Vec<AssetPart>,
}

/// One triangle list with one material: a glTF primitive or an OBJ `usemtl` run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AssetPart {
    /// The glTF node's name, or the OBJ `o` / `g` name in force, when the file gave one.
    pub node_name: Option<String>,
    /// The glTF mesh's name, when the file gave one.
    pub mesh_name: Option<String>,
    /// The material's name (glTF material name, OBJ `usemtl`), when the file gave one.
    pub material_name: Option<String>,
    /// The part's positions in its own frame, as the file holds them (see the module docs).
    pub positions: Vec<DVec3>,
    /// Per-vertex normals in the part's own frame, as the file holds them, when it has them.
    pub normals: Option<Vec<DVec3>>,
    /// Per-vertex TEXCOORD_0 in glTF's convention (origin top-left, `v` down), when it has them.
    pub uvs: Option<Vec<DVec2>>,
    /// Triangles as indices into `positions`, in file order.
    pub triangles: Vec<[u32; 3]>,
    /// The part's frame -> slidecast's world frame (Z up): for glTF, the Y-up -> Z-up turn times
    /// the node's world matrix; for OBJ, the identity.
    pub to_world: DMat4,
    /// The material's base colour factor, linear RGBA (glTF `baseColorFactor`, OBJ `Kd` with
    /// alpha `d`); `[1, 1, 1, 1]` when the file gives none.
    pub base_color_factor: [f64; 4],
    /// The material's base colour texture (glTF `baseColorTexture`, OBJ `map_Kd`), not decoded.
    pub base_color_texture: Option<ImageSource>,
}

/// Where a material's image is: a file beside the mesh, or bytes embedded in a glTF.
#[derive(Debug, Clone, PartialEq)]
pub enum ImageSource {
    /// An image file, its path resolved against the mesh file's folder.
    File(PathBuf),
    /// An image embedded in a `.glb` buffer view or a `data:` URI.
    Embedded {
        /// The glTF `mimeType` (`image/png`, `image/jpeg`), when given.
        mime_type: Option<String>,
        /// The encoded image.
        bytes: Vec<u8>,
    },
}

impl AssetPart {
    /// The part's vertex `i` in slidecast's world frame (Z up).
    pub fn world_position(&self, i: usize) -> DVec3 {
        self.to_world.transform_point3(self.positions[i])
    }
}
