//! The glTF reader behind [`super::load_mesh`]: the default scene's node tree walked in `f64`,
//! every triangle primitive taken to slidecast's frame (Z up).

use std::path::Path;

use glam::{DMat3, DMat4, DQuat, DVec3};

use super::{MeshError, RawMesh};

/// glTF (Y up) to slidecast (Z up): `(X, Y, Z) -> (X, -Z, Y)`, a rotation by +90° about X.
pub fn gltf_to_z_up(p: DVec3) -> DVec3 {
    DVec3::new(p.x, -p.z, p.y)
}

/// Required glTF extensions that change how geometry is stored; files needing them are refused.
const UNSUPPORTED_REQUIRED: &[&str] = &[
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_mesh_quantization",
];

/// A glTF file opened and checked: its document and its buffers' bytes.
pub(super) struct OpenGltf {
    /// The parsed document.
    pub(super) document: gltf::Document,
    /// The buffers' bytes, by buffer index.
    pub(super) buffers: Vec<gltf::buffer::Data>,
}

/// A [`MeshError::Parse`] without a line, for a glTF file.
pub(super) fn parse_error(path: &Path, detail: String) -> MeshError {
    MeshError::Parse {
        path: path.to_path_buf(),
        line: None,
        detail,
    }
}

/// The first primitive whose POSITION accessor index is past the document's accessors:
/// `(mesh, primitive, index)`.
fn position_past_the_accessors(json: &gltf::json::Root) -> Option<(usize, usize, usize)> {
    let position = gltf::json::validation::Checked::Valid(gltf::json::mesh::Semantic::Positions);
    json.meshes.iter().enumerate().find_map(|(m, mesh)| {
        mesh.primitives
            .iter()
            .enumerate()
            .find_map(|(p, primitive)| {
                let index = primitive.attributes.get(&position)?.value();
                (index >= json.accessors.len()).then_some((m, p, index))
            })
    })
}

/// Opens a `.gltf` / `.glb`, refuses the unsupported required extensions and reads its buffers.
pub(super) fn open_gltf(path: &Path) -> Result<OpenGltf, MeshError> {
    let gltf_error = |e: gltf::Error| match e {
        gltf::Error::Io(io) => MeshError::Unreadable {
            path: path.to_path_buf(),
            detail: io.to_string(),
        },
        other => parse_error(path, other.to_string()),
    };
    let bytes = std::fs::read(path).map_err(|e| MeshError::Unreadable {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })?;
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice_without_validation(&bytes).map_err(gltf_error)?;
    let json = document.into_json();
    // gltf-json 1.4's validation indexes the accessors by a primitive's POSITION without a
    // bounds check (it panics on an index past the end): refuse that first.
    if let Some((m, p, index)) = position_past_the_accessors(&json) {
        return Err(parse_error(
            path,
            format!(
                "meshes[{m}].primitives[{p}].attributes.POSITION is accessor {index}, but the \
                 file has {} accessors",
                json.accessors.len()
            ),
        ));
    }
    let document = gltf::Document::from_json(json).map_err(gltf_error)?;
    if let Some(ext) = document
        .extensions_required()
        .find(|e| UNSUPPORTED_REQUIRED.contains(e))
    {
        return Err(parse_error(
            path,
            format!("required glTF extension {ext} is not supported"),
        ));
    }
    // External buffer files are checked like the mesh file before the importer reads them.
    for buffer in document.buffers() {
        if let gltf::buffer::Source::Uri(uri) = buffer.source() {
            // A missing file is left to the importer (Unreadable, as before).
            if let Some(file) = super::gltf_asset::resolve_uri(path, uri) {
                if file.exists() {
                    super::check_mesh_file(&file)?;
                }
            }
        }
    }
    let buffers = gltf::import_buffers(&document, path.parent(), blob).map_err(gltf_error)?;
    Ok(OpenGltf { document, buffers })
}

/// Calls `visit(node, world)` for every node of the default scene (scene 0 when the file names
/// no default), depth first in file order, `world` the node's world matrix in `f64` (glTF's
/// frame, Y up).
pub(super) fn walk_scene<'a>(
    path: &Path,
    document: &'a gltf::Document,
    mut visit: impl FnMut(&gltf::Node<'a>, &DMat4) -> Result<(), MeshError>,
) -> Result<(), MeshError> {
    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or_else(|| MeshError::NoScene {
            path: path.to_path_buf(),
        })?;
    let node_count = document.nodes().count();
    // Depth-first walk. In a valid glTF the nodes form disjoint trees, so a walk that visits
    // more nodes than there are has met a cycle or a node with two parents (which could also
    // multiply the work exponentially): refused.
    // Nodes are pushed in reverse so that they are visited (and their triangles merged) in
    // file order.
    let mut stack: Vec<(gltf::Node, DMat4)> = scene.nodes().map(|n| (n, DMat4::IDENTITY)).collect();
    stack.reverse();
    let mut visited = 0usize;
    while let Some((node, parent)) = stack.pop() {
        visited += 1;
        if visited > node_count {
            return Err(parse_error(
                path,
                "the node hierarchy is not a tree (a cycle, or a node with two parents)".to_owned(),
            ));
        }
        let non_finite = || MeshError::NonFinite {
            path: path.to_path_buf(),
            what: "node transform of node",
            index: node.index(),
        };
        let local = local_matrix(&node).ok_or_else(non_finite)?;
        let world = parent * local;
        if !world.is_finite() {
            return Err(non_finite());
        }
        visit(&node, &world)?;
        let first_child = stack.len();
        stack.extend(node.children().map(|c| (c, world)));
        stack[first_child..].reverse();
    }
    Ok(())
}

pub(super) fn read_gltf(path: &Path) -> Result<RawMesh, MeshError> {
    let OpenGltf { document, buffers } = open_gltf(path)?;
    let mut raw = RawMesh {
        normals: Some(Vec::new()),
        ..RawMesh::default()
    };
    walk_scene(path, &document, |node, world| {
        if let Some(mesh) = node.mesh() {
            for prim in mesh.primitives() {
                read_primitive(path, mesh.index(), &prim, &buffers, world, &mut raw)?;
            }
        }
        Ok(())
    })?;
    Ok(raw)
}

/// A node's local matrix in f64; `None` when an entry is not finite or the rotation quaternion
/// has zero length.
fn local_matrix(node: &gltf::Node) -> Option<DMat4> {
    let m = match node.transform() {
        gltf::scene::Transform::Matrix { matrix } => {
            DMat4::from_cols_array_2d(&matrix.map(|c| c.map(f64::from)))
        }
        gltf::scene::Transform::Decomposed {
            translation: t,
            rotation: r,
            scale: s,
        } => {
            let q = DQuat::from_array(r.map(f64::from));
            let len = q.length();
            if !(len > 0.0 && len.is_finite()) {
                return None;
            }
            DMat4::from_scale_rotation_translation(
                DVec3::from_array(s.map(f64::from)),
                q / len,
                DVec3::from_array(t.map(f64::from)),
            )
        }
    };
    m.is_finite().then_some(m)
}

/// One triangle primitive's geometry in its own frame (glTF's, Y up), checked: finite positions,
/// indices in range, NORMAL (when asked for and present) finite and one per position.
pub(super) struct PrimGeometry {
    /// POSITION, as the file holds it.
    pub(super) positions: Vec<DVec3>,
    /// Triangles in file order (strips and fans expanded to lists), indices into `positions`.
    pub(super) triangles: Vec<[u64; 3]>,
    /// NORMAL, as the file holds it; `None` when absent or not asked for.
    pub(super) normals: Option<Vec<DVec3>>,
}

/// Reads and checks one primitive's geometry; `None` when it is not made of triangles.
/// `base` (the number of vertices read before it) numbers the vertices in the errors.
pub(super) fn read_prim_geometry(
    path: &Path,
    mesh_index: usize,
    prim: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    base: usize,
    want_normals: bool,
) -> Result<Option<PrimGeometry>, MeshError> {
    use gltf::mesh::Mode;
    let mode = prim.mode();
    if !matches!(
        mode,
        Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan
    ) {
        return Ok(None);
    }
    let what = || format!("primitive {} of mesh {}", prim.index(), mesh_index);
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| d.0.as_slice()));
    let positions: Vec<DVec3> = reader
        .read_positions()
        .ok_or_else(|| {
            parse_error(
                path,
                format!("{} has no readable POSITION attribute", what()),
            )
        })?
        .map(|p| DVec3::from_array(p.map(f64::from)))
        .collect();
    if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
        return Err(MeshError::NonFinite {
            path: path.to_path_buf(),
            what: "vertex position",
            index: base + i,
        });
    }
    let count = positions.len() as u64;
    let indices: Vec<u64> = match prim.indices() {
        Some(_) => reader
            .read_indices()
            .ok_or_else(|| parse_error(path, format!("{}: indices cannot be read", what())))?
            .into_u32()
            .map(u64::from)
            .collect(),
        None => (0..count).collect(),
    };
    if let Some(&bad) = indices.iter().find(|&&i| i >= count) {
        return Err(MeshError::IndexOutOfRange {
            path: path.to_path_buf(),
            detail: format!(
                "{} refers to vertex {bad}, but it has {count} vertices",
                what()
            ),
        });
    }
    let triangles = expand_triangles(mode, &indices);
    let normals = match reader.read_normals().filter(|_| want_normals) {
        None => None,
        Some(file_normals) => {
            let mut normals = Vec::with_capacity(positions.len());
            for n in file_normals {
                let n = DVec3::from_array(n.map(f64::from));
                if !n.is_finite() {
                    return Err(MeshError::NonFinite {
                        path: path.to_path_buf(),
                        what: "vertex normal",
                        index: base + normals.len(),
                    });
                }
                normals.push(n);
            }
            if normals.len() != positions.len() {
                return Err(parse_error(
                    path,
                    format!("{}: NORMAL count differs from POSITION count", what()),
                ));
            }
            Some(normals)
        }
    };
    Ok(Some(PrimGeometry {
        positions,
        triangles,
        normals,
    }))
}

/// A primitive's triangles in file order: a list as it is, a strip or fan expanded.
fn expand_triangles(mode: gltf::mesh::Mode, indices: &[u64]) -> Vec<[u64; 3]> {
    use gltf::mesh::Mode;
    let n = indices.len().saturating_sub(2);
    match mode {
        Mode::Triangles => indices
            .chunks_exact(3)
            .map(|t| [t[0], t[1], t[2]])
            .collect(),
        // glTF 2.0 §3.7.2.1: p_i = {v_i, v_{i+(1+i%2)}, v_{i+(2-i%2)}}
        Mode::TriangleStrip => (0..n)
            .map(|i| {
                let odd = i % 2;
                [indices[i], indices[i + 1 + odd], indices[i + 2 - odd]]
            })
            .collect(),
        // p_i = {v_{i+1}, v_{i+2}, v_0}
        _ => (0..n)
            .map(|i| [indices[i + 1], indices[i + 2], indices[0]])
            .collect(),
    }
}

/// Whether the node matrix `world` mirrors (`det < 0`), so that windings must be flipped to keep
/// front faces in front.
pub(super) fn mirrors(world: &DMat4) -> bool {
    DMat3::from_mat4(*world).determinant() < 0.0
}

fn read_primitive(
    path: &Path,
    mesh_index: usize,
    prim: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    world: &DMat4,
    raw: &mut RawMesh,
) -> Result<(), MeshError> {
    let base = raw.positions.len();
    let want_normals = raw.normals.is_some();
    let Some(geo) = read_prim_geometry(path, mesh_index, prim, buffers, base, want_normals)? else {
        return Ok(());
    };
    let m3 = DMat3::from_mat4(*world);
    let flip = mirrors(world);
    // sign(det) * cof(W) = |det| W^-T: the normal matrix up to a positive factor, defined for
    // singular W too.
    let cof = DMat3::from_cols(
        m3.y_axis.cross(m3.z_axis),
        m3.z_axis.cross(m3.x_axis),
        m3.x_axis.cross(m3.y_axis),
    ) * if flip { -1.0 } else { 1.0 };

    raw.positions.extend(
        geo.positions
            .iter()
            .map(|&p| gltf_to_z_up(world.transform_point3(p))),
    );
    let b = base as u64;
    raw.triangles.extend(geo.triangles.iter().map(|t| {
        let t = if flip { [t[0], t[2], t[1]] } else { *t };
        t.map(|i| b + i)
    }));
    match (&mut raw.normals, geo.normals) {
        (Some(normals), Some(file_normals)) => {
            normals.extend(file_normals.iter().map(|&n| gltf_to_z_up(cof * n)))
        }
        (normals, _) => *normals = None,
    }
    Ok(())
}
