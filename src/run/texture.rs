//! A `[[texture]]` item in a bake: its input built from the scene at a pose
//! ([`texture_input`]), its baked image written as the node `texture:<surface>` (the surface's
//! own mesh with an unlit material showing the image, [`texture_mesh`]) and as a PNG beside the
//! glTF (`<output stem>.<surface>.png`, or the table's `file`).
//!
//! The node is the user's mesh as it came: every part's vertices (placed in the world by its
//! node transform, written as `f32`), its own UVs, normals and index order, parts one after the
//! other in file order; the extras name each part's node, mesh and material and its vertex and
//! triangle ranges. "As it came" keeps the index order but for one case: a part under a
//! mirroring node transform (negative determinant) has its windings turned over in the world,
//! and the written node does not mirror, so its triangles are written `[a, c, b]` (extras
//! `winding_flipped`) and a viewer culling or lighting by winding shows their front. An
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
use crate::export::encode::encode_material_flipbook;
use crate::export::{ExportImage, ExportMaterial, ExportMesh};
use crate::geom::Similarity;
use crate::progress::Progress;
use crate::scene::image::encode_png;
use crate::scene::item::Item;
use crate::scene::pose::{Pose, ProjectorPose};
use crate::scene::{Scalar, Scene, SurfaceKind, TextureBase, TextureDef};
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
/// quartics, parametric surfaces, planes, spheres and tori): the parameter rectangle of the
/// surface's patch 0, which its tessellation spans too. A graph or quartic: its `x`, `y`
/// ranges; a plane: `[-w/2, w/2] x [-h/2, h/2]`; a sphere: longitude `[0, 2 pi]` (from `+x`
/// towards `+y`) by latitude `[-pi/2, pi/2]`, so texture `v = 0` is the north pole (`+z`); a
/// torus: the angle around its axis by the angle around the tube, both `[0, 2 pi]`. The seam
/// (`u = 0` and `1`, for the torus `v = 0` and `1` too) is where the tessellation's first and
/// last grid columns (rows) meet: separate vertices at the same point, so the written UVs never
/// wrap across; a pole is a texture row whose texels all stand for one point.
fn param_layout<'a>(scene: &Scene, pose: &'a Pose, def: &TextureDef) -> ParamLayout<'a> {
    use std::f64::consts::{FRAC_PI_2, TAU};
    let surface = &pose.surfaces[def.surface];
    let (u, v) = match &scene.surfaces[def.surface].kind {
        SurfaceKind::Graph { x, y, .. } | SurfaceKind::Quartic { x, y, .. } => (*x, *y),
        SurfaceKind::Parametric { u, v, .. } => (*u, *v),
        SurfaceKind::Plane { size, .. } => {
            let [w, h] = size.clone().map(|s| 0.5 * s.expr.eval(&[pose.t]));
            ([-w, w], [-h, h])
        }
        SurfaceKind::Sphere { .. } => ([0.0, TAU], [-FRAC_PI_2, FRAC_PI_2]),
        SurfaceKind::Torus { .. } => ([0.0, TAU], [0.0, TAU]),
        _ => ([0.0, 1.0], [0.0, 1.0]),
    };
    ParamLayout { surface, u, v }
}

/// The parameter layout of texture `i` at `pose` when its surface is analytic (`None`: a mesh,
/// whose own UVs the texture uses), for `slidecast render --diff`'s exact UVs.
pub fn texture_param_layout<'a>(
    scene: &Scene,
    pose: &'a Pose,
    i: usize,
) -> Option<ParamLayout<'a>> {
    let def = &scene.textures[i];
    def.asset.is_none().then(|| param_layout(scene, pose, def))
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

/// Where texture `i`'s PNG goes: its `file`, or `<output stem>.<surface>.png` beside `output`;
/// with `frame` (a texture that moves), that path with the frame number before `.png`, zero
/// padded to four digits: `<output stem>.<surface>.0007.png`, `<file stem>.0007.png` (frame `i`
/// of the clip, `t = i / fps`, as Blender's image-sequence texture numbers it).
pub fn texture_png_path(scene: &Scene, i: usize, output: &Path, frame: Option<u32>) -> PathBuf {
    let def = &scene.textures[i];
    let still = match &def.file {
        Some(f) => f.clone(),
        None => {
            let stem = output
                .file_stem()
                .map_or("scene".into(), |s| s.to_string_lossy().into_owned());
            let name = crate::export::files::sanitize(&scene.surfaces[def.surface].name);
            output.with_file_name(format!("{stem}.{name}.png"))
        }
    };
    match frame {
        None => still,
        Some(f) => {
            let stem = still
                .file_stem()
                .map_or("texture".into(), |s| s.to_string_lossy().into_owned());
            let ext = still
                .extension()
                .map_or("png".into(), |e| e.to_string_lossy().into_owned());
            still.with_file_name(format!("{stem}.{f:04}.{ext}"))
        }
    }
}

/// What texture `i` reads at `pose` that may change from frame to frame: the surface's placement
/// and shape values (or `t` itself for a graph or parametric surface whose expressions use
/// it), each projection's lamp, slide frame and brightness. Two frames with equal keys bake to
/// the same image. Values are compared bit for bit.
#[derive(Debug, PartialEq)]
struct FrameKey {
    placement: Similarity,
    shape: Vec<u64>,
    projectors: Vec<(ProjectorPose, u64)>,
}

fn frame_key(scene: &Scene, pose: &Pose, i: usize) -> FrameKey {
    let def = &scene.textures[i];
    let t = pose.t;
    let mut shape = Vec::new();
    let mut put = |s: &Scalar| shape.push(s.expr.eval(&[t]).to_bits());
    match &scene.surfaces[def.surface].kind {
        SurfaceKind::Graph { z, .. } => {
            if z.depends_on(2) {
                shape.push(t.to_bits());
            }
        }
        SurfaceKind::Parametric { xyz, .. } => {
            if xyz.iter().any(|e| e.depends_on(2)) {
                shape.push(t.to_bits());
            }
        }
        SurfaceKind::Sphere { center, radius } => {
            center.xyz.iter().chain([radius]).for_each(&mut put);
        }
        SurfaceKind::Torus {
            center,
            axis,
            major,
            minor,
        } => {
            center
                .xyz
                .iter()
                .chain(&axis.xyz)
                .chain([major, minor])
                .for_each(&mut put);
        }
        SurfaceKind::Plane {
            center,
            normal,
            size,
        } => center
            .xyz
            .iter()
            .chain(&normal.xyz)
            .chain(size)
            .for_each(&mut put),
        SurfaceKind::Box { center, size } => center.xyz.iter().chain(size).for_each(&mut put),
        SurfaceKind::Quartic { cx, cy, d, .. } => cx.iter().chain(cy).chain([d]).for_each(&mut put),
        SurfaceKind::Mesh { .. } => {}
    }
    let projectors = def
        .projections
        .iter()
        .map(|&p| {
            let proj = &scene.projections[p];
            (
                pose.projectors[proj.projector],
                proj.brightness.expr.eval(&[t]).to_bits(),
            )
        })
        .collect();
    FrameKey {
        placement: pose.surfaces[def.surface].transform,
        shape,
        projectors,
    }
}

/// The node `texture:<surface>` at `pose`, showing `images[image]`.
/// `counts`: frames baked, reused (the previous frame's inputs) and baked to an earlier frame's
/// image, for the extras.
pub fn texture_mesh(
    scene: &Scene,
    pose: &Pose,
    i: usize,
    image: usize,
    stats: &TextureStats,
    counts: (usize, usize, usize),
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
                // a mirroring node turns the file's windings over: written as [a, c, b], so
                // that the (unmirrored) written node shows each triangle's front
                let flip = part.mirrored();
                triangles.extend(part.triangles.iter().map(|t| {
                    let [a, b, c] = t.map(|x| x + first);
                    if flip { [a, c, b] } else { [a, b, c] }
                }));
                parts.push(serde_json::json!({
                    "node": part.node_name, "mesh": part.mesh_name, "material": part.material_name,
                    "vertices": [first, positions.len()],
                    "triangles": [first_triangle, triangles.len()],
                    "winding_flipped": flip,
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
        "frames_baked": counts.0,
        "frames_reused": counts.1,
        "frames_identical": counts.2,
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

/// The baked image as the glTF's image (PNG bytes) for texture `i`, named `texture:<surface>`
/// (a still) or `texture:<surface>/<frame>` (frame `frame` of a texture that moves).
pub fn texture_image(
    scene: &Scene,
    i: usize,
    frame: Option<u32>,
    png: Vec<u8>,
    baked: &BakedTexture,
) -> ExportImage {
    let def = &scene.textures[i];
    let name = format!("texture:{}", scene.surfaces[def.surface].name);
    ExportImage {
        name: match frame {
            Some(f) => format!("{name}/{f}"),
            None => name,
        },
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

/// The stats of a clip's bakes: counts, shadow rays and times added up over the baked frames,
/// the largest slide texels per texel (and the size that brings it to 1) of any of them.
fn add_stats(sum: &mut TextureStats, s: &TextureStats) {
    sum.texels += s.texels;
    sum.chart_texels += s.chart_texels;
    sum.lit_texels += s.lit_texels;
    sum.margin_texels += s.margin_texels;
    sum.shadow_rays += s.shadow_rays;
    sum.supersampled_texels += s.supersampled_texels;
    sum.time += s.time;
    sum.slide_texels_per_texel = sum.slide_texels_per_texel.max(s.slide_texels_per_texel);
    for k in 0..2 {
        sum.size_for_one[k] = sum.size_for_one[k].max(s.size_for_one[k]);
    }
}

/// Bakes texture `i` at each frame it needs and adds its images and nodes to `export`; `file`
/// is the glTF's path, beside which the PNGs go. A texture whose inputs do not move is baked
/// once, at the first pose. One that moves is baked frame by frame, one frame's working
/// texels at a time, except where a frame reads what the previous one read ([`FrameKey`]: it
/// takes that frame's image); a baked image equal byte for byte to an earlier frame's is held
/// once. Its nodes are a flipbook of one node per run of frames showing one image, over the
/// surface's own encoding (one mesh, or POSITION morph targets when the surface moves)
/// ([`encode_material_flipbook`]), and its PNGs a sequence, one file per frame.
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
    let which: &[Pose] = if item.moves() { poses } else { &poses[..1] };
    progress.item(&node, which.len());
    let images = texture_images(scene, i);
    let first_image = export.images.len();
    let mut frame_images: Vec<usize> = Vec::with_capacity(which.len());
    let mut stats = TextureStats::default();
    let (mut baked_frames, mut identical) = (0, 0);
    let mut last: Option<FrameKey> = None;
    for pose in which {
        let key = frame_key(scene, pose, i);
        if let (Some(k), Some(&image)) = (&last, frame_images.last()) {
            if *k == key {
                frame_images.push(image);
                continue;
            }
        }
        let input = texture_input(scene, pose, i, &images, options, progress);
        let baked = bake_texture(&input);
        drop(input);
        baked_frames += 1;
        add_stats(&mut stats, &baked.stats);
        // PNG encoding fails only for an empty picture, which a checked size rules out; an
        // empty result is refused by the writer as an internal failure.
        let png = encode_png(&baked.rgba).unwrap_or_default();
        let image =
            match (first_image..export.images.len()).find(|&k| export.images[k].encoded == png) {
                Some(k) => {
                    identical += 1;
                    k
                }
                None => {
                    let frame = item.moves().then_some(pose.frame);
                    export
                        .images
                        .push(texture_image(scene, i, frame, png, &baked));
                    export.images.len() - 1
                }
            };
        frame_images.push(image);
        last = Some(key);
    }
    let reused = which.len() - baked_frames;
    let geometry: &[Pose] = if scene.surfaces[scene.textures[i].surface].moves() {
        which
    } else {
        &which[..1]
    };
    let counts = (baked_frames, reused, identical);
    let meshes: Vec<ExportMesh> = geometry
        .iter()
        .map(|p| texture_mesh(scene, p, i, frame_images[0], &stats, counts))
        .collect();
    let triangles = meshes[0].triangles.len();
    let materials: Vec<ExportMaterial> = frame_images
        .iter()
        .map(|&image| ExportMaterial::Textured { image })
        .collect();
    let times: Vec<f64> = which.iter().map(|p| p.t).collect();
    let encoding = encode_material_flipbook(export, &node, meshes, &materials, &times);
    progress.item_done();
    let pngs = if item.moves() {
        which
            .iter()
            .zip(&frame_images)
            .map(|(p, &image)| (texture_png_path(scene, i, file, Some(p.frame)), image))
            .collect()
    } else {
        vec![(texture_png_path(scene, i, file, None), frame_images[0])]
    };
    ItemReport {
        node,
        stats: BakeStats {
            method: "texture",
            triangles,
            ..BakeStats::default()
        },
        tolerance: scene.output.tolerance,
        encoding,
        frames: which.len(),
        texture: Some(TextureReport {
            stats,
            pngs,
            frames_baked: baked_frames,
            frames_reused: reused,
            frames_identical: identical,
        }),
        written: None,
    }
}
