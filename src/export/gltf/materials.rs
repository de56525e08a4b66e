//! Materials, one per distinct [`ExportMaterial`] of the written meshes, in the order they are
//! first used:
//!
//! - a baked picture: unlit (KHR_materials_unlit, listed in `extensionsUsed` only, so a viewer
//!   without it still shows the texture), double-sided, baseColorTexture the slide's image;
//! - an untextured surface: metallic 0, roughness 1, double-sided, its base colour, BLEND when
//!   its alpha is below 1.

use gltf_json as json;
use json::validation::Checked::Valid;
use json::{Index, extensions, texture};

use super::super::{ExportMaterial, ExportScene};
use super::buffer::Builder;
use super::meshes::Prepared;
use super::textures::TextureMap;

/// The glTF material of each distinct [`ExportMaterial`].
pub(super) type MaterialMap = Vec<(ExportMaterial, Index<json::Material>)>;

/// Adds the materials of the `prepared` meshes, their textures found in `texture_of`.
// The gltf-json extension structs gain fields with the crate's features; `..Default::default()`
// keeps this compiling whichever features another dependency switches on.
#[allow(clippy::needless_update)]
pub(super) fn add_materials(
    b: &mut Builder,
    scene: &ExportScene,
    prepared: &[Prepared<'_>],
    texture_of: &TextureMap,
) -> MaterialMap {
    let mut material_of: MaterialMap = Vec::new();
    for p in prepared {
        if material_of.iter().any(|(m, _)| *m == p.src.material) {
            continue;
        }
        let mat = match p.src.material {
            ExportMaterial::Textured { image } => {
                if !b.extensions_used.iter().any(|e| e == "KHR_materials_unlit") {
                    b.extensions_used.push("KHR_materials_unlit".to_owned());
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
    material_of
}
