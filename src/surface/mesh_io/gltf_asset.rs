//! The glTF reader behind [`super::load_asset`]: every triangle primitive of the default scene
//! as one [`AssetPart`], with its UVs, normals, names and base colour (see [`crate::surface::asset`]).

use std::path::{Path, PathBuf};

use glam::{DMat4, DVec2, DVec4};

use super::MeshError;
use super::gltf::{OpenGltf, open_gltf, parse_error, read_prim_geometry, walk_scene};
use crate::surface::asset::{AssetPart, ImageSource, MeshAsset};

/// The glTF-to-world matrix of a node: glTF's Y up turned to slidecast's Z up,
/// `(X, Y, Z) -> (X, -Z, Y)`, after the node's world matrix `world`.
///
/// Built by permuting and negating `world`'s rows (not by a matrix product), so that
/// `z_up_world(W).transform_point3(p)` equals `gltf_to_z_up(W.transform_point3(p))` as `f64`
/// values: what [`super::load_mesh`] computes.
pub fn z_up_world(world: &DMat4) -> DMat4 {
    let c = |v: DVec4| DVec4::new(v.x, -v.z, v.y, v.w);
    DMat4::from_cols(
        c(world.x_axis),
        c(world.y_axis),
        c(world.z_axis),
        c(world.w_axis),
    )
}

pub(super) fn read_gltf_asset(path: &Path) -> Result<MeshAsset, MeshError> {
    let OpenGltf { document, buffers } = open_gltf(path)?;
    let transforms = texture_transforms(path, &document)?;
    let mut asset = MeshAsset {
        path: path.to_path_buf(),
        ..MeshAsset::default()
    };
    let mut base = 0usize;
    walk_scene(path, &document, |node, world| {
        let Some(mesh) = node.mesh() else {
            return Ok(());
        };
        for prim in mesh.primitives() {
            let Some(geo) = read_prim_geometry(path, mesh.index(), &prim, &buffers, base, true)?
            else {
                continue;
            };
            let count = geo.positions.len();
            base += count;
            let what = format!("primitive {} of mesh {}", prim.index(), mesh.index());
            let uvs = read_uvs(path, &prim, &buffers, count, &what)?;
            let triangles = geo.triangles.iter().map(|t| t.map(|i| i as u32)).collect();
            let material = prim.material();
            let pbr = material.pbr_metallic_roughness();
            let texture = match pbr.base_color_texture() {
                None => None,
                Some(info) => {
                    let m = material_label(&material);
                    if info.tex_coord() != 0 {
                        asset.warnings.push(format!(
                            "{what}: {m} samples its baseColorTexture with TEXCOORD_{}; only \
                             TEXCOORD_0 is read",
                            info.tex_coord()
                        ));
                    }
                    if material.index().is_some_and(|i| transforms.contains(&i)) {
                        asset.warnings.push(format!(
                            "{what}: {m} has a KHR_texture_transform on its baseColorTexture, \
                             which is not applied"
                        ));
                    }
                    let image = info.texture().source();
                    Some(image_source(path, &image, &buffers)?)
                }
            };
            asset.parts.push(AssetPart {
                node_name: node.name().map(str::to_owned),
                mesh_name: mesh.name().map(str::to_owned),
                material_name: material.name().map(str::to_owned),
                positions: geo.positions,
                normals: geo.normals,
                uvs,
                triangles,
                to_world: z_up_world(world),
                base_color_factor: pbr.base_color_factor().map(f64::from),
                base_color_texture: texture,
            });
        }
        Ok(())
    })?;
    if u32::try_from(base).is_err() {
        return Err(MeshError::TooManyVertices {
            path: path.to_path_buf(),
            count: base,
        });
    }
    Ok(asset)
}

/// How a material is named in a warning.
fn material_label(material: &gltf::Material) -> String {
    match (material.index(), material.name()) {
        (Some(i), Some(name)) => format!("material {i} ({name:?})"),
        (Some(i), None) => format!("material {i}"),
        (None, _) => "the default material".to_owned(),
    }
}

/// TEXCOORD_0 of a primitive, in `f64` (normalised `u8` / `u16` divided by 255 / 65535 in `f64`),
/// checked finite and one per position; `None` when the primitive has none.
fn read_uvs(
    path: &Path,
    prim: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    count: usize,
    what: &str,
) -> Result<Option<Vec<DVec2>>, MeshError> {
    use gltf::mesh::util::ReadTexCoords;
    let reader = prim.reader(|b| buffers.get(b.index()).map(|d| d.0.as_slice()));
    let Some(read) = reader.read_tex_coords(0) else {
        return Ok(None);
    };
    let uvs: Vec<DVec2> = match read {
        ReadTexCoords::F32(it) => it.map(|t| DVec2::from_array(t.map(f64::from))).collect(),
        ReadTexCoords::U16(it) => it
            .map(|t| DVec2::from_array(t.map(|x| f64::from(x) / 65535.0)))
            .collect(),
        ReadTexCoords::U8(it) => it
            .map(|t| DVec2::from_array(t.map(|x| f64::from(x) / 255.0)))
            .collect(),
    };
    if let Some(i) = uvs.iter().position(|t| !t.is_finite()) {
        return Err(parse_error(
            path,
            format!("{what}: TEXCOORD_0 of vertex {i} is not finite"),
        ));
    }
    if uvs.len() != count {
        return Err(parse_error(
            path,
            format!("{what}: TEXCOORD_0 count differs from POSITION count"),
        ));
    }
    Ok(Some(uvs))
}

/// Where a glTF image is: a `data:` URI decoded, a `.glb` buffer view's bytes, or a relative
/// URI (percent-decoded) resolved against the glTF file's folder, which must exist.
fn image_source(
    path: &Path,
    image: &gltf::Image,
    buffers: &[gltf::buffer::Data],
) -> Result<ImageSource, MeshError> {
    let what = format!("image {}", image.index());
    match image.source() {
        gltf::image::Source::View { view, mime_type } => {
            let data = &buffers[view.buffer().index()].0;
            let bytes = data
                .get(view.offset()..view.offset() + view.length())
                .ok_or_else(|| {
                    parse_error(
                        path,
                        format!("{what}: its buffer view is out of its buffer"),
                    )
                })?;
            Ok(ImageSource::Embedded {
                mime_type: Some(mime_type.to_owned()),
                bytes: bytes.to_vec(),
            })
        }
        gltf::image::Source::Uri { uri, mime_type } => {
            if let Some(rest) = uri.strip_prefix("data:") {
                let (media, data) = rest.split_once(";base64,").ok_or_else(|| {
                    parse_error(path, format!("{what}: a data: URI that is not base64"))
                })?;
                let bytes = decode_base64(data).ok_or_else(|| {
                    parse_error(path, format!("{what}: the data: URI is not valid base64"))
                })?;
                let mime_type = mime_type
                    .map(str::to_owned)
                    .or_else(|| (!media.is_empty()).then(|| media.to_owned()));
                return Ok(ImageSource::Embedded { mime_type, bytes });
            }
            let file = resolve_uri(path, uri)
                .ok_or_else(|| parse_error(path, format!("{what}: unsupported URI {uri:?}")))?;
            if !file.is_file() {
                return Err(parse_error(
                    path,
                    format!(
                        "{what}: the baseColorTexture image {} does not exist",
                        file.display()
                    ),
                ));
            }
            Ok(ImageSource::File(file))
        }
    }
}

/// A relative URI reference, percent-decoded, against the folder of `path`; `None` for a `data:`
/// URI or one with another scheme (`http:`, `file:`), an absolute path, or a percent-encoding
/// that is not UTF-8.
pub(super) fn resolve_uri(path: &Path, uri: &str) -> Option<PathBuf> {
    let scheme = uri.split_once(':').is_some_and(|(s, _)| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || "+-.".contains(c))
    });
    if scheme || uri.starts_with('/') {
        return None;
    }
    let rel = percent_decode(uri)?;
    Some(path.parent().unwrap_or(Path::new("")).join(rel))
}

/// Standard base64 (RFC 4648 §4, `=` padding optional); `None` on any other character.
pub(super) fn decode_base64(text: &str) -> Option<Vec<u8>> {
    let text = text.trim_end_matches('=');
    let mut out = Vec::with_capacity(text.len() * 3 / 4);
    let (mut acc, mut bits) = (0u32, 0u32);
    for c in text.bytes() {
        let v = match c {
            b'A'..=b'Z' => c - b'A',
            b'a'..=b'z' => c - b'a' + 26,
            b'0'..=b'9' => c - b'0' + 52,
            b'+' => 62,
            b'/' => 63,
            _ => return None,
        };
        acc = (acc << 6) | u32::from(v);
        bits += 6;
        if bits >= 8 {
            bits -= 8;
            out.push((acc >> bits) as u8);
            acc &= (1 << bits) - 1;
        }
    }
    // A single leftover character (6 bits) cannot end a valid encoding.
    (bits < 6).then_some(out)
}

/// The indices of the materials whose baseColorTexture carries a `KHR_texture_transform`,
/// found in the raw JSON (the `gltf` crate is built without that extension).
fn texture_transforms(path: &Path, document: &gltf::Document) -> Result<Vec<usize>, MeshError> {
    if !document
        .extensions_used()
        .any(|e| e == "KHR_texture_transform")
    {
        return Ok(Vec::new());
    }
    let bytes = std::fs::read(path).map_err(|e| MeshError::Unreadable {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })?;
    let json = if bytes.starts_with(b"glTF") {
        gltf::Glb::from_slice(&bytes)
            .map_err(|e| parse_error(path, e.to_string()))?
            .json
    } else {
        std::borrow::Cow::Borrowed(&bytes[..])
    };
    let root: serde_json::Value =
        serde_json::from_slice(&json).map_err(|e| parse_error(path, e.to_string()))?;
    let materials = root["materials"].as_array().cloned().unwrap_or_default();
    Ok(materials
        .iter()
        .enumerate()
        .filter(|(_, m)| {
            !m["pbrMetallicRoughness"]["baseColorTexture"]["extensions"]["KHR_texture_transform"]
                .is_null()
        })
        .map(|(i, _)| i)
        .collect())
}

/// `text` with its `%XX` escapes (RFC 3986 percent-encoding) decoded; `None` for a bad escape or
/// a result that is not UTF-8. The one decoder of glTF URI references, reading and writing.
pub fn percent_decode(text: &str) -> Option<String> {
    let bytes = text.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = std::str::from_utf8(bytes.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}
