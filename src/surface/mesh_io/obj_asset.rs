//! The OBJ reader behind [`super::load_asset`]: `v`, `vt`, `vn`, `f`, `o` / `g`, `usemtl` and
//! `mtllib` read by hand (tobj drops the `vt` of faces and the line of an `.mtl` error), with the
//! same numbers as the tobj reader behind [`super::load_mesh`]: `v x y z [w]` divided by `w`,
//! `f64` parsed by Rust's `str::parse`, polygons fanned as `(a, b, c), (a, c, d), ...`.
//!
//! Other statements (`l`, `p`, `s`, curves, `vp`) are ignored, as are faces of fewer than three
//! vertices. A face refers to elements defined above it (negative indices count back from the
//! last one); any other reference is an error naming the line.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use glam::{DMat4, DVec2, DVec3};

use super::MeshError;
use super::mtl::{ObjMaterial, read_mtl, split_first_word};
use crate::surface::asset::{AssetPart, MeshAsset};

/// A face vertex: indices (0-based) of its `v`, `vt`, `vn`.
type Corner = (usize, Option<usize>, Option<usize>);

/// A part being read: a run of faces under one `o` / `g` name and one `usemtl`.
struct PartBuilder {
    node_name: Option<String>,
    material_name: Option<String>,
    /// Vertex index of each distinct corner, in order of first use.
    index: HashMap<Corner, u32>,
    corners: Vec<Corner>,
    triangles: Vec<[u32; 3]>,
}

impl PartBuilder {
    fn new(node_name: Option<String>, material_name: Option<String>) -> Self {
        PartBuilder {
            node_name,
            material_name,
            index: HashMap::new(),
            corners: Vec::new(),
            triangles: Vec::new(),
        }
    }

    fn vertex(&mut self, c: Corner) -> u32 {
        *self.index.entry(c).or_insert_with(|| {
            self.corners.push(c);
            (self.corners.len() - 1) as u32
        })
    }
}

/// What the file defined so far.
#[derive(Default)]
struct Elements {
    positions: Vec<DVec3>,
    /// Stored as glTF UVs, `(s, 1 - t)`.
    uvs: Vec<DVec2>,
    normals: Vec<DVec3>,
}

pub(super) fn read_obj_asset(path: &Path) -> Result<MeshAsset, MeshError> {
    let bytes = std::fs::read(path).map_err(|e| MeshError::Unreadable {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })?;
    let folder = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let mut el = Elements::default();
    let mut materials: HashMap<String, ObjMaterial> = HashMap::new();
    let mut warnings = Vec::new();
    let mut done: Vec<PartBuilder> = Vec::new();
    let mut part = PartBuilder::new(None, None);
    for (k, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line_no = k + 1;
        let err = |detail: String| MeshError::Parse {
            path: path.to_path_buf(),
            line: Some(line_no),
            detail,
        };
        let line =
            std::str::from_utf8(raw).map_err(|_| err("the line is not UTF-8 text".into()))?;
        let (key, rest) = split_first_word(line);
        match key {
            "v" => el.positions.push(parse_v(rest).map_err(err)?),
            "vt" => {
                let t = parse_numbers(rest, 2, 3, "vt").map_err(err)?;
                el.uvs.push(DVec2::new(t[0], 1.0 - t[1]));
            }
            "vn" => {
                let n = parse_numbers(rest, 3, 3, "vn").map_err(err)?;
                el.normals.push(DVec3::new(n[0], n[1], n[2]));
            }
            "f" => {
                let corners = rest
                    .split_whitespace()
                    .map(|w| parse_corner(w, &el))
                    .collect::<Result<Vec<_>, _>>()
                    .map_err(err)?;
                if corners.len() >= 3 {
                    let a = part.vertex(corners[0]);
                    let mut b = part.vertex(corners[1]);
                    for &c in &corners[2..] {
                        let c = part.vertex(c);
                        part.triangles.push([a, b, c]);
                        b = c;
                    }
                }
            }
            "o" | "g" | "usemtl" => {
                let name = rest.trim();
                if key == "usemtl" && name.is_empty() {
                    return Err(err("usemtl without a material name".into()));
                }
                let name = (!name.is_empty()).then(|| name.to_owned());
                let (mut node, mut mat) = (part.node_name.clone(), part.material_name.clone());
                if key == "usemtl" {
                    mat = name;
                } else {
                    node = name;
                }
                if (node.as_ref(), mat.as_ref())
                    != (part.node_name.as_ref(), part.material_name.as_ref())
                {
                    let next = PartBuilder::new(node, mat);
                    let prev = std::mem::replace(&mut part, next);
                    if !prev.triangles.is_empty() {
                        done.push(prev);
                    }
                }
            }
            "mtllib" => {
                for lib in find_mtllib(&folder, rest.trim()).map_err(err)? {
                    for m in read_mtl(&lib)? {
                        materials.entry(m.name.clone()).or_insert(m);
                    }
                }
            }
            _ => {}
        }
    }
    if !part.triangles.is_empty() {
        done.push(part);
    }
    let parts = done
        .into_iter()
        .enumerate()
        .map(|(i, p)| finish_part(i, p, &el, &materials, &mut warnings))
        .collect();
    Ok(MeshAsset {
        path: path.to_path_buf(),
        parts,
        degenerate_triangles: 0,
        warnings,
    })
}

/// `v x y z [w]` (divided by `w`, which must not be 0) or `v x y z r g b` (colours ignored), as
/// tobj reads it.
fn parse_v(rest: &str) -> Result<DVec3, String> {
    let words: Vec<&str> = rest.split_whitespace().collect();
    if !matches!(words.len(), 3 | 4 | 6) {
        return Err(format!(
            "v: expected 3 coordinates, then nothing, w, or r g b; found {} numbers",
            words.len()
        ));
    }
    let p = parse_numbers(&words[..3].join(" "), 3, 3, "v")?;
    let mut p = DVec3::new(p[0], p[1], p[2]);
    if words.len() == 4 {
        let w = parse_numbers(words[3], 1, 1, "v's w")?[0];
        if w == 0.0 {
            return Err("v: w = 0".to_owned());
        }
        p /= w;
    }
    if !p.is_finite() {
        return Err("v: the vertex position is not finite".to_owned());
    }
    Ok(p)
}

/// `min..=max` finite numbers.
fn parse_numbers(rest: &str, min: usize, max: usize, what: &str) -> Result<Vec<f64>, String> {
    let mut out = Vec::with_capacity(max);
    for w in rest.split_whitespace() {
        let x: f64 = w
            .parse()
            .map_err(|_| format!("{what}: {w:?} is not a number"))?;
        if !x.is_finite() {
            return Err(format!("{what}: {w} is not finite"));
        }
        out.push(x);
    }
    if out.len() < min || out.len() > max {
        let want = if min == max {
            format!("{min}")
        } else {
            format!("{min} to {max}")
        };
        return Err(format!(
            "{what}: expected {want} numbers, found {}",
            out.len()
        ));
    }
    Ok(out)
}

/// One face vertex `v`, `v/vt`, `v//vn` or `v/vt/vn`, resolved against what is defined so far.
fn parse_corner(word: &str, el: &Elements) -> Result<Corner, String> {
    let fields: Vec<&str> = word.split('/').collect();
    if fields.len() > 3 || fields[0].is_empty() {
        return Err(format!("f: {word:?} is not v, v/vt, v//vn or v/vt/vn"));
    }
    let resolve = |field: &str, count: usize, what: &str| -> Result<Option<usize>, String> {
        if field.is_empty() {
            return Ok(None);
        }
        let i: i64 = field
            .parse()
            .map_err(|_| format!("f: {word:?}: {field:?} is not an index"))?;
        let n = count as i64;
        let at = if i > 0 { i - 1 } else { n + i };
        if i == 0 || at < 0 || at >= n {
            return Err(format!(
                "f: {word:?}: {what} index {i} is out of range ({count} defined above)"
            ));
        }
        Ok(Some(at as usize))
    };
    let v = resolve(fields[0], el.positions.len(), "v")?.unwrap_or_default();
    let vt = match fields.get(1) {
        Some(f) => resolve(f, el.uvs.len(), "vt")?,
        None => None,
    };
    let vn = match fields.get(2) {
        Some(f) => resolve(f, el.normals.len(), "vn")?,
        None => None,
    };
    Ok((v, vt, vn))
}

/// The files an `mtllib` line names, relative to the OBJ's folder: the whole rest of the line as
/// one name (names may contain spaces), else each word (the statement may list several).
fn find_mtllib(folder: &Path, rest: &str) -> Result<Vec<PathBuf>, String> {
    if rest.is_empty() {
        return Err("mtllib without a file name".to_owned());
    }
    let whole = folder.join(rest);
    if whole.is_file() {
        return Ok(vec![whole]);
    }
    let words: Vec<PathBuf> = rest.split_whitespace().map(|w| folder.join(w)).collect();
    if words.len() > 1 && words.iter().all(|p| p.is_file()) {
        return Ok(words);
    }
    Err(format!(
        "mtllib: the material library {} does not exist",
        whole.display()
    ))
}

/// A part's vertex arrays from its corners: UVs (normals) only when every corner has a `vt`
/// (`vn`), else `None` with a warning when some had.
fn finish_part(
    index: usize,
    p: PartBuilder,
    el: &Elements,
    materials: &HashMap<String, ObjMaterial>,
    warnings: &mut Vec<String>,
) -> AssetPart {
    let label = format!(
        "part {index} ({})",
        p.node_name.as_deref().unwrap_or("unnamed")
    );
    let with_uv = p.corners.iter().filter(|c| c.1.is_some()).count();
    let with_n = p.corners.iter().filter(|c| c.2.is_some()).count();
    let n = p.corners.len();
    for (count, what) in [(with_uv, "UVs (vt)"), (with_n, "normals (vn)")] {
        if count > 0 && count < n {
            warnings.push(format!(
                "{label}: only {count} of its {n} vertices have {what}; the part has none"
            ));
        }
    }
    let uvs = (with_uv == n).then(|| p.corners.iter().map(|c| el.uvs[c.1.unwrap_or(0)]).collect());
    let normals = (with_n == n).then(|| {
        p.corners
            .iter()
            .map(|c| el.normals[c.2.unwrap_or(0)])
            .collect()
    });
    let material = p.material_name.as_ref().and_then(|m| {
        let found = materials.get(m);
        if found.is_none() {
            warnings.push(format!(
                "{label}: usemtl {m}: no such material in the mtllib files"
            ));
        }
        found
    });
    if let Some(m) = material {
        warnings.extend(m.warnings.iter().map(|w| format!("{label}: {w}")));
    }
    AssetPart {
        node_name: p.node_name,
        mesh_name: None,
        material_name: p.material_name,
        positions: p.corners.iter().map(|c| el.positions[c.0]).collect(),
        normals,
        uvs,
        triangles: p.triangles,
        to_world: DMat4::IDENTITY,
        base_color_factor: material.map_or([1.0; 4], |m| m.base_color_factor),
        base_color_texture: material.and_then(|m| m.map_kd.clone()),
    }
}
