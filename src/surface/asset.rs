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

use glam::{DMat3, DMat4, DVec2, DVec3};

/// Every triangle part of a mesh file, in file order (glTF: one part per triangle primitive of
/// every mesh node reachable from the default scene; OBJ: one part per run of faces under the
/// same `o` / `g` name and `usemtl` material). Read by
/// [`crate::surface::mesh_io::load_asset`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MeshAsset {
    /// The file the asset was read from.
    pub path: PathBuf,
    /// The parts, in file order.
    pub parts: Vec<AssetPart>,
    /// Number of degenerate triangles in the parts (zero area in the world frame, in the sense
    /// of [`crate::surface::mesh_io::DEGENERATE_REL_TOL`]): kept here, so that the index order
    /// round-trips, but dropped by [`crate::surface::mesh_io::load_mesh`].
    pub degenerate_triangles: usize,
    /// What the file holds that the asset does not carry over, one line each, naming the part or
    /// material: a base colour texture on a UV set other than TEXCOORD_0, a texture transform
    /// (`KHR_texture_transform`, OBJ `map_Kd -o / -s / -t`), an OBJ `usemtl` naming no known
    /// material, a part whose vertices have UVs or normals only in part.
    pub warnings: Vec<String>,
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
    ///
    /// For a glTF part this equals (as `f64` values) the vertex
    /// [`crate::surface::mesh_io::load_mesh`] computes, `gltf_to_z_up(W p)`: `to_world` is `W`
    /// with its rows permuted and negated, which commutes exactly with rounding.
    pub fn world_position(&self, i: usize) -> DVec3 {
        self.to_world.transform_point3(self.positions[i])
    }

    /// Whether `to_world` mirrors (negative determinant): the file's windings then face the
    /// other way in the world, and [`Self::world_triangle`] flips them, as `load_mesh` does.
    /// The determinant is that of the node matrix `W` (recovered exactly from `to_world`), the
    /// same number `load_mesh` tests.
    pub fn mirrored(&self) -> bool {
        let m = self.to_world;
        // to_world rows (x, y, z) are W's rows (x, -z, y): W's rows are (x, z, -y) of to_world.
        let w = DMat3::from_cols(
            DVec3::new(m.x_axis.x, m.x_axis.z, -m.x_axis.y),
            DVec3::new(m.y_axis.x, m.y_axis.z, -m.y_axis.y),
            DVec3::new(m.z_axis.x, m.z_axis.z, -m.z_axis.y),
        );
        w.determinant() < 0.0
    }

    /// Triangle `t`'s corners in the world frame, counter-clockwise seen from its front (the
    /// file's order, or `[a, c, b]` when the part is [`Self::mirrored`]): the corners
    /// `load_mesh` gives the same triangle.
    pub fn world_triangle(&self, t: usize) -> [DVec3; 3] {
        let [a, b, c] = self.triangles[t].map(|i| self.world_position(i as usize));
        if self.mirrored() {
            [a, c, b]
        } else {
            [a, b, c]
        }
    }
}
