//! A `[[texture]]` item in a bake: its input built from the scene at a pose
//! ([`texture_input`]), its baked image written as the node `texture:<surface>` (the surface's
//! own mesh with an unlit material showing the image, [`texture_mesh`]) and as a PNG beside the
//! glTF (`<output stem>.<surface>.png`, or the table's `file`).
//!
//! The node is the user's mesh as it came: every part's vertices (placed in the world, written
//! as `f32`), its own UVs, normals and index order, parts one after the other in file order;
//! the extras name each part's node, mesh and material and its vertex and triangle ranges. An
//! analytic surface is written as its tessellation with the texture's UVs.

use std::path::{Path, PathBuf};

use glam::{DMat3, DVec2, DVec3};

use super::{BakeOptions, ItemReport, TextureReport, projection_input};
use crate::bake::BakeStats;
use crate::bake::texture::composite::{Base, PartBase};
use crate::bake::texture::filter::{MipChain, Wrap};
use crate::bake::texture::layout::{Grid, Layout, MeshLayout, ParamLayout, UvTriangle};
use crate::bake::texture::sample::TexProjector;
use crate::bake::texture::{BakedTexture, TextureInput, TextureStats, bake_texture};
use crate::export::ExportScene;
use crate::export::encode::encode_item;
use crate::export::{ExportImage, ExportMaterial, ExportMesh};
use crate::progress::Progress;
use crate::scene::image::encode_png;
use crate::scene::item::Item;
use crate::scene::pose::Pose;
use crate::scene::{Scene, SurfaceKind, TextureBase, TextureDef};
use crate::surface::{PosedSurface, SurfaceParam};

/// The decoded pictures a texture bake reads: each projection's slide, as a mip chain.
pub struct TextureImages {
    slides: Vec<MipChain>,
    base: Base,
}

/// Decodes the slides of texture `i`'s projections and its base colour.
pub fn texture_images(scene: &Scene, i: usize) -> TextureImages {
    let def = &scene.textures[i];
    let slides = def
        .projections
        .iter()
        .map(|&p| {
            let slide = scene.projectors[scene.projections[p].projector].slide;
            MipChain::new(&scene.slides[slide].image.rgba, Wrap::Clamp)
        })
        .collect();
    let base = match (def.base, &def.asset) {
        (TextureBase::White, _) | (TextureBase::Keep, None) => Base::Uniform([1.0; 3]),
        (TextureBase::Black, _) => Base::Uniform([0.0; 3]),
        (TextureBase::Keep, Some(a)) => Base::Parts(
            a.asset
                .parts
                .iter()
                .zip(&a.base_images)
                .map(|(p, img)| PartBase {
                    factor: [0, 1, 2].map(|k| p.base_color_factor[k]),
                    texture: img.as_ref().map(|i| MipChain::new(i, Wrap::Repeat)),
                })
                .collect(),
        ),
    };
    TextureImages { slides, base }
}

/// The posed vertices and unit normals of every part of a mesh asset, in the world.
fn posed_parts(def: &TextureDef, surface: &PosedSurface) -> Vec<(Vec<DVec3>, Vec<DVec3>)> {
    let Some(a) = &def.asset else {
        return Vec::new();
    };
    a.asset
        .parts
        .iter()
        .map(|part| {
            let positions: Vec<DVec3> = (0..part.positions.len())
                .map(|k| surface.transform.point(part.world_position(k)))
                .collect();
            let normals = match &part.normals {
                Some(ns) => {
                    let m = DMat3::from_mat4(part.to_world).inverse().transpose();
                    ns.iter()
                        .map(|&n| surface.transform.normal((m * n).normalize_or(DVec3::Z)))
                        .collect()
                }
                None => area_weighted_normals(&positions, &part.triangles),
            };
            (positions, normals)
        })
        .collect()
}

/// Vertex normals of a part that has none: the sum of the adjacent faces' normals, each
/// weighted by its area (`+z` for a vertex no face uses).
fn area_weighted_normals(positions: &[DVec3], triangles: &[[u32; 3]]) -> Vec<DVec3> {
    let mut sum = vec![DVec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|k| k as usize);
        if [a, b, c].iter().any(|&k| k >= positions.len()) {
            continue;
        }
        let face = (positions[b] - positions[a]).cross(positions[c] - positions[a]);
        for k in [a, b, c] {
            sum[k] += face;
        }
    }
    sum.into_iter().map(|n| n.normalize_or(DVec3::Z)).collect()
}

/// The texture's parameter layout on an analytic surface at `pose` (the check allows graphs,
/// parametric surfaces and planes only).
fn param_layout<'a>(scene: &Scene, pose: &'a Pose, def: &TextureDef) -> ParamLayout<'a> {
    let surface = &pose.surfaces[def.surface];
    let (u, v) = match &scene.surfaces[def.surface].kind {
        SurfaceKind::Graph { x, y, .. } => (*x, *y),
        SurfaceKind::Parametric { u, v, .. } => (*u, *v),
        SurfaceKind::Plane { size, .. } => {
            let [w, h] = size.clone().map(|s| 0.5 * s.expr.eval(&[pose.t]));
            ([-w, w], [-h, h])
        }
        _ => ([0.0, 1.0], [0.0, 1.0]),
    };
    ParamLayout { surface, u, v }
}

/// The bake input of texture `i` at `pose`.
pub fn texture_input<'a>(
    scene: &Scene,
    pose: &'a Pose,
    i: usize,
    images: &'a TextureImages,
    options: &BakeOptions,
    progress: &'a dyn Progress,
) -> TextureInput<'a> {
    let def = &scene.textures[i];
    let grid = Grid {
        width: def.size[0],
        height: def.size[1],
        samples: def.samples,
    };
    let layout = match &def.asset {
        Some(a) => {
            let posed = posed_parts(def, &pose.surfaces[def.surface]);
            let mut triangles = Vec::new();
            for (k, (part, (p, n))) in a.asset.parts.iter().zip(&posed).enumerate() {
                let uvs = part.uvs.as_deref().unwrap_or(&[]);
                for t in &part.triangles {
                    let corners = t.map(|x| x as usize);
                    if corners.iter().any(|&x| x >= uvs.len() || x >= p.len()) {
                        continue;
                    }
                    triangles.push(UvTriangle {
                        uv: corners.map(|x| uvs[x]),
                        p: corners.map(|x| p[x]),
                        n: corners.map(|x| n[x]),
                        part: k as u32,
                    });
                }
            }
            Layout::Mesh(MeshLayout::new(triangles, grid.height))
        }
        None => Layout::Param(param_layout(scene, pose, def)),
    };
    let projectors = def
        .projections
        .iter()
        .zip(&images.slides)
        .map(|(&p, mip)| TexProjector::new(projection_input(scene, pose, p, options), mip))
        .collect();
    TextureInput {
        layout,
        grid,
        projectors,
        base: images.base.clone(),
        blend: def.blend,
        ambient: def.ambient,
        margin: def.margin,
        filter: true,
        progress,
    }
}

/// Where texture `i`'s PNG goes: its `file`, or `<output stem>.<surface>.png` beside `output`.
pub fn texture_png_path(scene: &Scene, i: usize, output: &Path) -> PathBuf {
    let def = &scene.textures[i];
    if let Some(f) = &def.file {
        return f.clone();
    }
    let stem = output
        .file_stem()
        .map_or("scene".into(), |s| s.to_string_lossy().into_owned());
    let name = crate::export::files::sanitize(&scene.surfaces[def.surface].name);
    output.with_file_name(format!("{stem}.{name}.png"))
}

/// The node `texture:<surface>` at `pose`, showing `images[image]`.
pub fn texture_mesh(
    scene: &Scene,
    pose: &Pose,
    i: usize,
    image: usize,
    stats: &TextureStats,
) -> ExportMesh {
    let def = &scene.textures[i];
    let surface = &pose.surfaces[def.surface];
    let node = format!("texture:{}", scene.surfaces[def.surface].name);
    let (mut positions, mut normals, mut uvs, mut triangles) = (vec![], vec![], vec![], vec![]);
    let mut parts = Vec::new();
    match &def.asset {
        Some(a) => {
            for (part, (p, n)) in a.asset.parts.iter().zip(posed_parts(def, surface)) {
                let first = positions.len() as u32;
                let first_triangle = triangles.len();
                positions.extend(p);
                normals.extend(n);
                uvs.extend(part.uvs.iter().flatten().copied());
                triangles.extend(part.triangles.iter().map(|t| t.map(|x| x + first)));
                parts.push(serde_json::json!({
                    "node": part.node_name, "mesh": part.mesh_name, "material": part.material_name,
                    "vertices": [first, positions.len()],
                    "triangles": [first_triangle, triangles.len()],
                }));
            }
        }
        None => {
            let layout = param_layout(scene, pose, def);
            let t = surface.tessellate(scene.surfaces[def.surface].resolution);
            for v in &t.vertices {
                positions.push(v.point);
                normals.push(v.normal);
                uvs.push(match v.param {
                    SurfaceParam::Patch { uv, .. } => layout.uv_of(uv),
                    SurfaceParam::Flat => DVec2::ZERO,
                });
            }
            triangles = t.triangles;
        }
    }
    let file = def
        .asset
        .as_ref()
        .map(|a| a.asset.path.display().to_string());
    let extras = serde_json::json!({"slidecast": {
        "kind": "texture",
        "surface": scene.surfaces[def.surface].name,
        "file": file,
        "parts": parts,
        "size": def.size,
        "samples": def.samples,
        "texels": stats.texels,
        "chart_texels": stats.chart_texels,
        "lit_texels": stats.lit_texels,
        "shadow_rays": stats.shadow_rays,
        "slide_texels_per_texel": stats.slide_texels_per_texel,
        "size_for_one": stats.size_for_one,
    }});
    ExportMesh {
        name: node,
        positions,
        normals,
        uvs: Some(uvs),
        colors: None,
        triangles,
        material: ExportMaterial::Textured { image },
        extras: Some(extras),
        morph_frames: Vec::new(),
        visibility: None,
    }
}

/// The baked image as the glTF's image (PNG bytes) for texture `i`.
pub fn texture_image(scene: &Scene, i: usize, png: Vec<u8>, baked: &BakedTexture) -> ExportImage {
    let def = &scene.textures[i];
    ExportImage {
        name: format!("texture:{}", scene.surfaces[def.surface].name),
        encoded: png,
        mime: crate::scene::image::MIME_PNG,
        width: baked.rgba.width(),
        height: baked.rgba.height(),
    }
}

/// Bakes texture `i` at `pose`.
pub fn bake_texture_at(
    scene: &Scene,
    pose: &Pose,
    i: usize,
    options: &BakeOptions,
    progress: &dyn Progress,
) -> BakedTexture {
    let images = texture_images(scene, i);
    let input = texture_input(scene, pose, i, &images, options, progress);
    bake_texture(&input)
}

/// Bakes texture `i` (at the first pose: the scene check refuses moving textures) and adds its
/// image and node to `export`; `file` is the glTF's path, beside which the PNG goes.
pub(super) fn add_texture(
    export: &mut ExportScene,
    scene: &Scene,
    poses: &[Pose],
    i: usize,
    file: &Path,
    options: &BakeOptions,
    progress: &dyn Progress,
) -> ItemReport {
    let item = Item::texture(scene, i);
    let node = item.node_name().to_owned();
    progress.item(&node, 1);
    let pose = &poses[0];
    let baked = bake_texture_at(scene, pose, i, options, progress);
    // PNG encoding fails only for an empty picture, which a checked size rules out; an empty
    // result is refused by the writer as an internal failure.
    let png = encode_png(&baked.rgba).unwrap_or_default();
    let image = export.images.len();
    export.images.push(texture_image(scene, i, png, &baked));
    let mesh = texture_mesh(scene, pose, i, image, &baked.stats);
    let stats = BakeStats {
        method: "texture",
        triangles: mesh.triangles.len(),
        ..BakeStats::default()
    };
    let times: Vec<f64> = poses.iter().map(|p| p.t).collect();
    let encoding = encode_item(export, &node, vec![mesh], &times[..1]);
    progress.item_done();
    ItemReport {
        node,
        stats,
        tolerance: scene.output.tolerance,
        encoding,
        frames: 1,
        texture: Some(TextureReport {
            stats: baked.stats,
            png: texture_png_path(scene, i, file),
            image,
        }),
    }
}
