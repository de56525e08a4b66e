//! Meshes, in two steps: [`prepare`] checks one [`ExportMesh`] first-hand and converts it to
//! what is written (glTF's Y-up frame, `f32`, degenerate triangles dropped, morph frames as
//! deltas from the base positions); [`add_meshes`] writes each prepared mesh as one mesh of one
//! primitive and one node, and collects the visibility keys the animation will need.
//!
//! **Placement.** Every mesh node is written relative to its own centre ([`place`]): the node's
//! translation `c` is the `f32` nearest to the centre of the box around the vertices of all its
//! frames, and POSITION holds the `f32` offsets `p - c` (computed in `f64` from that `f32`
//! translation, so a viewer's `c + offset` is `p` to the offset's own rounding, whatever
//! rounding `c` took); morph deltas are `f32((frame - c) - offset)`. A mesh far from the origin
//! (1e8 m) thus keeps the precision of its size, not of its distance. A texture node of the
//! user's own mesh near the origin, or one whose vertices are all exactly `f32`, is written with
//! translation 0 and the `f32` of each vertex, so its POSITION holds the asset's values bit for
//! bit ([`at_origin`]). [`written_frames`] gives
//! back what a viewer composes from those numbers, for the error as written.

use std::collections::{BTreeMap, HashMap};
use std::hash::{Hash, Hasher};

use glam::DVec3;
use gltf_json as json;
use json::validation::Checked::Valid;
use json::{Index, buffer, mesh};

use super::super::{ExportError, ExportMaterial, ExportMesh, QuantizedMesh, WriteStats};
use super::buffer::{
    Builder, SHARE_MORPH, SHARE_MORPH_QUANTIZED, f32_of, non_finite, raw, vec3_f32,
};
use super::quantize::Quantized;
use super::{NodeKind, NodeMap, to_gltf};

/// A mesh that passed the checks, converted to what is written.
pub(super) struct Prepared<'a> {
    pub(super) src: &'a ExportMesh,
    /// The node's translation `c` (glTF frame, see the module doc).
    pub(super) translation: [f32; 3],
    /// The offsets from `c`.
    pub(super) positions: Vec<[f32; 3]>,
    pub(super) normals: Vec<[f32; 3]>,
    pub(super) uvs: Option<Vec<[f32; 2]>>,
    pub(super) colors: Option<Vec<[f32; 3]>>,
    pub(super) triangles: Vec<[u32; 3]>,
    pub(super) morph_deltas: Vec<Vec<[f32; 3]>>,
}

/// A mesh node's visibility keys: node, name, keys, and the scale it is shown at (1, or a
/// quantized mesh's scale).
pub(super) type VisibilityKeys<'a> = (Index<json::Node>, &'a str, &'a [(f64, bool)], f32);

/// Checks mesh `m` and converts it; `Ok(None)` when no triangle is left (the mesh is then listed
/// in `stats.skipped_meshes`). Degenerate triangles are counted in `stats.dropped_triangles`.
pub(super) fn prepare<'a>(
    m: &'a ExportMesh,
    image_count: usize,
    stats: &mut WriteStats,
) -> Result<Option<Prepared<'a>>, ExportError> {
    check_lengths(m)?;
    check_material(m, image_count)?;
    let n = m.positions.len();
    if n as u64 >= u32::MAX as u64 {
        return Err(ExportError::TooLarge {
            what: format!("mesh {:?} has {n} vertices", m.name),
        });
    }
    let triangles = kept_triangles(m, stats)?;
    // Numbers are checked even for a mesh that is then skipped: bad input is bad input.
    let name = m.name.as_str();
    let Placement {
        translation,
        positions,
        morph_deltas,
    } = place(m)?;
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
    let uvs = m.uvs.as_ref().map(|uv| uvs_f32(name, uv)).transpose()?;
    let colors = m.colors.as_ref().map(|c| colors_f32(name, c)).transpose()?;
    if triangles.is_empty() {
        stats.skipped_meshes.push(m.name.clone());
        return Ok(None);
    }
    Ok(Some(Prepared {
        src: m,
        translation,
        positions,
        normals,
        uvs,
        colors,
        triangles,
        morph_deltas,
    }))
}

/// Every attribute and morph frame has one entry per position.
fn check_lengths(m: &ExportMesh) -> Result<(), ExportError> {
    let n = m.positions.len();
    let mismatch = |attribute: String, found: usize| ExportError::LengthMismatch {
        mesh: m.name.clone(),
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
    Ok(())
}

/// A textured mesh names an image there is and has UVs; a plain colour is in 0..=1.
fn check_material(m: &ExportMesh, image_count: usize) -> Result<(), ExportError> {
    match m.material {
        ExportMaterial::Textured { image } => {
            if image >= image_count {
                return Err(ExportError::NoSuchImage {
                    mesh: m.name.clone(),
                    image,
                    count: image_count,
                });
            }
            if m.uvs.is_none() {
                return Err(ExportError::MissingUvs {
                    mesh: m.name.clone(),
                });
            }
        }
        ExportMaterial::Plain { base_color } => {
            if !base_color.iter().all(|c| (0.0..=1.0).contains(c)) {
                return Err(ExportError::BadColor {
                    mesh: m.name.clone(),
                    color: base_color,
                });
            }
        }
    }
    Ok(())
}

/// The triangles to write: every index in range (else an error), those that repeat a vertex
/// dropped and counted.
fn kept_triangles(m: &ExportMesh, stats: &mut WriteStats) -> Result<Vec<[u32; 3]>, ExportError> {
    let n = m.positions.len();
    let mut triangles = Vec::with_capacity(m.triangles.len());
    for (t, tri) in m.triangles.iter().enumerate() {
        if let Some(&index) = tri.iter().find(|&&i| i as usize >= n) {
            return Err(ExportError::IndexOutOfRange {
                mesh: m.name.clone(),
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
    Ok(triangles)
}

/// TEXCOORD_0 as `f32`.
fn uvs_f32(name: &str, uv: &[glam::DVec2]) -> Result<Vec<[f32; 2]>, ExportError> {
    uv.iter()
        .enumerate()
        .map(|(i, w)| {
            f32_of(w.x)
                .zip(f32_of(w.y))
                .map(|(a, b)| [a, b])
                .ok_or_else(|| non_finite(name, "uvs", i))
        })
        .collect()
}

/// COLOR_0: the shading g, clamped to 0..=1, as grey RGB.
fn colors_f32(name: &str, c: &[f64]) -> Result<Vec<[f32; 3]>, ExportError> {
    c.iter()
        .enumerate()
        .map(|(i, &g)| {
            if g.is_nan() {
                return Err(non_finite(name, "colors", i));
            }
            let g = g.clamp(0.0, 1.0) as f32;
            Ok([g, g, g])
        })
        .collect()
}

/// A mesh's vertices as written (see the module doc): the node translation, the offsets from
/// it, and the morph deltas, all glTF frame.
pub(super) struct Placement {
    pub(super) translation: [f32; 3],
    pub(super) positions: Vec<[f32; 3]>,
    pub(super) morph_deltas: Vec<Vec<[f32; 3]>>,
}

/// `v` widened to `f64`.
pub(super) fn v3(v: [f32; 3]) -> DVec3 {
    DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]))
}

/// The translation and offsets of mesh `m` (see the module doc); an error names the first value
/// that is not finite or does not fit an `f32`.
pub(super) fn place(m: &ExportMesh) -> Result<Placement, ExportError> {
    let name = m.name.as_str();
    let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
    let frames = std::iter::once(&m.positions).chain(&m.morph_frames);
    for (k, frame) in frames.enumerate() {
        for (i, &p) in frame.iter().enumerate() {
            let g = to_gltf(p);
            if vec3_f32(g).is_none() {
                let what = match k {
                    0 => "positions".to_owned(),
                    k => format!("morph frame {}", k - 1),
                };
                return Err(non_finite(name, &what, i));
            }
            lo = lo.min(g);
            hi = hi.max(g);
        }
    }
    let centre = if lo.x <= hi.x && !at_origin(m, lo, hi) {
        lo * 0.5 + hi * 0.5
    } else {
        DVec3::ZERO
    };
    let translation = vec3_f32(centre).ok_or_else(|| non_finite(name, "positions", 0))?;
    let c = v3(translation);
    let positions = m
        .positions
        .iter()
        .enumerate()
        .map(|(i, &p)| vec3_f32(to_gltf(p) - c).ok_or_else(|| non_finite(name, "positions", i)))
        .collect::<Result<Vec<_>, _>>()?;
    let mut morph_deltas = Vec::with_capacity(m.morph_frames.len());
    for (k, frame) in m.morph_frames.iter().enumerate() {
        let what = format!("morph frame {k}");
        let d = frame
            .iter()
            .zip(&positions)
            .enumerate()
            .map(|(i, (&p, &b))| {
                vec3_f32(to_gltf(p) - c - v3(b)).ok_or_else(|| non_finite(name, &what, i))
            })
            .collect::<Result<Vec<_>, _>>()?;
        morph_deltas.push(d);
    }
    Ok(Placement {
        translation,
        positions,
        morph_deltas,
    })
}

/// Whether mesh `m` is written with translation 0 and its own `f32` values (`lo`, `hi`: its box,
/// glTF frame): a texture node of the user's own mesh (its extras name the asset's `file`)
/// near the origin (the box's centre no farther from it than the box is wide, so the `f32`
/// values keep the precision of the mesh's size), or anywhere when its every value is exactly
/// an `f32` (a glTF asset as loaded). Its POSITION then holds the asset's values bit for bit.
fn at_origin(m: &ExportMesh, lo: DVec3, hi: DVec3) -> bool {
    if !matches!(m.material, ExportMaterial::Textured { .. }) {
        return false;
    }
    let asset = m
        .extras
        .as_ref()
        .is_some_and(|e| e["slidecast"]["file"].is_string());
    let near = (lo * 0.5 + hi * 0.5).abs().max_element() <= (hi - lo).max_element();
    let exact = |p: &DVec3| {
        let g = to_gltf(*p);
        g.to_array().iter().all(|&x| f64::from(x as f32) == x)
    };
    asset
        && (near
            || std::iter::once(&m.positions)
                .chain(&m.morph_frames)
                .all(|f| f.iter().all(exact)))
}

/// glTF (Y up) back to slidecast's world (Z up): the inverse of [`to_gltf`].
pub(super) fn from_gltf(p: DVec3) -> DVec3 {
    DVec3::new(p.x, -p.z, p.y)
}

/// What a viewer composes from the float data of mesh `m` as [`prepare`] writes it, in
/// slidecast's world: per frame (the morph frames, or the one set of positions) the node's
/// translation plus the offset, `c + f32(offset + delta)` (the morph sum is `f32`, as a GPU
/// adds it). An error as [`prepare`]'s.
pub fn written_frames(m: &ExportMesh) -> Result<Vec<Vec<DVec3>>, ExportError> {
    let p = place(m)?;
    let c = v3(p.translation);
    let world = |o: [f32; 3]| from_gltf(c + v3(o));
    if p.morph_deltas.is_empty() {
        return Ok(vec![p.positions.iter().map(|&o| world(o)).collect()]);
    }
    Ok(p.morph_deltas
        .iter()
        .map(|d| {
            p.positions
                .iter()
                .zip(d)
                .map(|(b, d)| world([b[0] + d[0], b[1] + d[1], b[2] + d[2]]))
                .collect()
        })
        .collect())
}

/// Writes every prepared mesh and its node (with the material `material_of` gives it, and
/// `quantized[i]`'s data and node transform where there is one), records the nodes in `node_of`,
/// and returns the visibility keys of those that have them. A mesh whose vertex data (positions,
/// normals, UVs, colours, indices, morph targets, quantization) equals an earlier one's is
/// written as a glTF mesh of its own (its own material) over the earlier one's accessors: a
/// texture flipbook's nodes differ only in their image.
pub(super) fn add_meshes<'a>(
    b: &mut Builder,
    prepared: &[Prepared<'a>],
    quantized: &[(Option<Quantized>, Option<QuantizedMesh>)],
    material_of: &[(ExportMaterial, Index<json::Material>)],
    node_of: &mut NodeMap<'a>,
) -> Result<Vec<VisibilityKeys<'a>>, ExportError> {
    let mut visibility: Vec<VisibilityKeys<'a>> = Vec::new();
    let mut written: HashMap<u64, Vec<(usize, Index<json::Mesh>)>> = HashMap::new();
    for (k, (p, (q, report))) in prepared.iter().zip(quantized).enumerate() {
        let m = p.src;
        let material = material_of
            .iter()
            .find(|(mm, _)| *mm == m.material)
            .map(|(_, i)| *i);
        let key = vertex_hash(p, q.as_ref());
        let earlier = written.get(&key).and_then(|c| {
            c.iter().find(|(j, _)| {
                same_vertices(&prepared[*j], p) && quantized[*j].0.as_ref() == q.as_ref()
            })
        });
        let mesh_idx = match earlier {
            Some(&(_, shared)) => share_mesh(b, shared, &m.name, material),
            None => {
                let idx = add_mesh(b, p, q.as_ref(), material)?;
                written.entry(key).or_default().push((k, idx));
                idx
            }
        };
        let keys = m.visibility.as_deref().filter(|k| !k.is_empty());
        let shown = q.as_ref().map_or(1.0, |q| q.scale);
        let scale = match keys {
            Some(k) if !k[0].1 => Some([0.0, 0.0, 0.0]),
            _ => q.as_ref().map(|_| [shown; 3]),
        };
        let extras = match node_extras(m, report.as_ref()) {
            Some(v) => Some(raw(&v)?),
            None => None,
        };
        let node = b.root.push(json::Node {
            mesh: Some(mesh_idx),
            name: Some(m.name.clone()),
            translation: Some(q.as_ref().map_or(p.translation, |q| q.translation)),
            scale,
            extras,
            ..Default::default()
        });
        let targets = p.morph_deltas.len();
        node_of.insert(&m.name, (node, NodeKind::Mesh { targets }));
        if let Some(k) = keys {
            visibility.push((node, &m.name, k, shown));
        }
    }
    Ok(visibility)
}

/// A hash of what [`same_vertices`] and the quantization compare.
fn vertex_hash(p: &Prepared<'_>, q: Option<&Quantized>) -> u64 {
    let mut h = std::collections::hash_map::DefaultHasher::new();
    let mut put = |v: &[f32]| {
        h.write_usize(v.len());
        v.iter().for_each(|x| h.write_u32(x.to_bits()));
    };
    put(p.positions.as_flattened());
    put(p.normals.as_flattened());
    put(p.uvs.as_deref().map_or(&[], <[_]>::as_flattened));
    put(p.colors.as_deref().map_or(&[], <[_]>::as_flattened));
    for d in &p.morph_deltas {
        put(d.as_flattened());
    }
    p.triangles.hash(&mut h);
    q.map(|q| q.scale.to_bits()).hash(&mut h);
    h.finish()
}

/// Whether two prepared meshes write the same vertex data, bit for bit.
fn same_vertices(a: &Prepared<'_>, b: &Prepared<'_>) -> bool {
    let bits = |x: &[f32], y: &[f32]| {
        x.len() == y.len() && x.iter().zip(y).all(|(p, q)| p.to_bits() == q.to_bits())
    };
    let opt = |x: Option<&[f32]>, y: Option<&[f32]>| match (x, y) {
        (Some(x), Some(y)) => bits(x, y),
        (None, None) => true,
        _ => false,
    };
    bits(a.positions.as_flattened(), b.positions.as_flattened())
        && bits(a.normals.as_flattened(), b.normals.as_flattened())
        && opt(
            a.uvs.as_deref().map(<[_]>::as_flattened),
            b.uvs.as_deref().map(<[_]>::as_flattened),
        )
        && opt(
            a.colors.as_deref().map(<[_]>::as_flattened),
            b.colors.as_deref().map(<[_]>::as_flattened),
        )
        && a.triangles == b.triangles
        && a.morph_deltas.len() == b.morph_deltas.len()
        && a.morph_deltas
            .iter()
            .zip(&b.morph_deltas)
            .all(|(x, y)| bits(x.as_flattened(), y.as_flattened()))
}

/// A glTF mesh named `name` with `material` over the accessors of mesh `shared`.
fn share_mesh(
    b: &mut Builder,
    shared: Index<json::Mesh>,
    name: &str,
    material: Option<Index<json::Material>>,
) -> Index<json::Mesh> {
    let mut mesh = b.root.meshes[shared.value()].clone();
    mesh.name = Some(name.to_owned());
    for prim in &mut mesh.primitives {
        prim.material = material;
    }
    b.root.push(mesh)
}

/// The node's extras: the mesh's own, with `slidecast.quantization` added when quantizing
/// measured it (`{"quantized", "position_step", "uv_quantized", "added_error_texels",
/// "error_texels"}`).
fn node_extras(m: &ExportMesh, report: Option<&QuantizedMesh>) -> Option<serde_json::Value> {
    let Some(r) = report else {
        return m.extras.clone();
    };
    let mut v = m.extras.clone().unwrap_or_else(|| serde_json::json!({}));
    let q = serde_json::json!({
        "quantized": r.quantized,
        "position_step": r.position_step,
        "uv_quantized": r.uv_quantized,
        "added_error_texels": r.added_error_texels,
        "error_texels": r.error_texels,
    });
    if let Some(obj) = v.as_object_mut() {
        let sc = obj
            .entry("slidecast")
            .or_insert_with(|| serde_json::json!({}));
        if let Some(sc) = sc.as_object_mut() {
            sc.insert("quantization".to_owned(), q);
        }
    }
    Some(v)
}

/// A primitive's attributes, by semantic.
type Attributes = BTreeMap<json::validation::Checked<mesh::Semantic>, Index<json::Accessor>>;

/// The attributes as `f32`.
fn float_attributes(b: &mut Builder, p: &Prepared<'_>) -> Attributes {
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
    attributes
}

/// The attributes as normalized integers (UVs `f32` where [`Quantized::uvs`] is `None`).
fn quantized_attributes(b: &mut Builder, p: &Prepared<'_>, q: &Quantized) -> Attributes {
    let mut attributes = BTreeMap::new();
    attributes.insert(
        Valid(mesh::Semantic::Positions),
        b.ints(&q.positions, true, true),
    );
    attributes.insert(
        Valid(mesh::Semantic::Normals),
        b.ints(&q.normals, true, false),
    );
    match (&q.uvs, &p.uvs) {
        (Some(uv), _) => {
            attributes.insert(Valid(mesh::Semantic::TexCoords(0)), b.ints(uv, true, false));
        }
        (None, Some(uv)) => {
            let vb = Some(buffer::Target::ArrayBuffer);
            attributes.insert(Valid(mesh::Semantic::TexCoords(0)), b.floats(uv, vb, false));
        }
        (None, None) => {}
    }
    if let Some(c) = &q.colors {
        attributes.insert(Valid(mesh::Semantic::Colors(0)), b.ints(c, true, false));
    }
    attributes
}

/// The glTF mesh of one prepared mesh: its attributes, indices and morph targets (named
/// `frame <k>` in the mesh's extras, default weights one-hot at frame 0).
fn add_mesh(
    b: &mut Builder,
    p: &Prepared<'_>,
    q: Option<&Quantized>,
    material: Option<Index<json::Material>>,
) -> Result<Index<json::Mesh>, ExportError> {
    let attributes = match q {
        Some(q) => quantized_attributes(b, p, q),
        None => float_attributes(b, p),
    };
    let vb = Some(buffer::Target::ArrayBuffer);
    let indices = b.indices(&p.triangles, p.positions.len());
    let targets = (!p.morph_deltas.is_empty()).then(|| {
        (0..p.morph_deltas.len())
            .map(|k| mesh::MorphTarget {
                positions: Some(match q {
                    Some(q) => b.shared_ints(SHARE_MORPH_QUANTIZED, &q.morph_deltas[k]),
                    None => b.shared_floats(SHARE_MORPH, &p.morph_deltas[k], vb, true),
                }),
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
    Ok(b.root.push(json::Mesh {
        extensions: None,
        extras: mesh_extras,
        name: Some(p.src.name.clone()),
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
    }))
}
