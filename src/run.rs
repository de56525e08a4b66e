//! One whole bake: scene in, glTF file out, with a report of what each item measured.
//!
//! [`bake_scene`] poses every frame and builds the document: the eye and the
//! lamps with their tracks, the slides' images, the untextured surfaces, then one loop over the
//! scene's baked items ([`Scene::items`]): each item is baked at every frame when it moves
//! ([`Item::moves`]), else once, and its frames are written with the cheapest encoding
//! ([`crate::export::encode`]). What differs between the kinds of item is only which bake runs on
//! which inputs (`ClipInputs`).
//!
//! Errors are split the way the command line reports them: bad input (the scene, its images and
//! meshes, the output path) against internal failures (writing the file).

mod texture;
mod written;

use written::{Again, Pass};

pub use written::{ROUNDING_BOUND_SAFETY, WrittenError, rounding_bound};

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use glam::{DVec2, DVec3};

use crate::bake::illusion::{IllusionInput, bake_illusion_clip};
use crate::bake::projection::{ProjectionInput, bake_projection, bake_projection_clip};
use crate::bake::reflection::{ReflectionInput, bake_reflection_clip};
use crate::bake::{BakeStats, BakedMesh};
use crate::export::encode::{encode_item, encode_item_ranges};
use crate::export::{
    Compression, ExportCamera, ExportError, ExportImage, ExportLight, ExportMaterial, ExportMesh,
    ExportScene, NodeTrack, QuantizedMesh, write_scene,
};
use crate::progress::{Progress, Silent};
use crate::scene::item::{Item, ItemKind};
use crate::scene::pose::Pose;
use crate::scene::{Compress, Scene, SceneError};

pub use crate::export::encode::Encoding;
use rayon::prelude::*;
pub use texture::{
    TextureImages, bake_texture_at, texture_images, texture_input, texture_param_layout,
    texture_png_path,
};

/// Why a bake failed.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// The scene (or something it names) is bad input.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The output path is not usable (bad extension): bad input.
    #[error("{path}: {message}")]
    Output {
        /// The output path given.
        path: PathBuf,
        /// What is wrong with it and what was expected.
        message: String,
    },
    /// Writing the file failed (disk, permissions): an internal failure, not the input's fault.
    #[error(transparent)]
    Export(#[from] ExportError),
}

impl BakeError {
    /// Whether the user's input is at fault (exit code 2) rather than the tool (exit code 1).
    pub fn is_bad_input(&self) -> bool {
        !matches!(self, BakeError::Export(_))
    }
}

/// Options of one bake beyond the scene file.
#[derive(Clone, Debug, Default)]
pub struct BakeOptions {
    /// Write here instead of the scene's `output.file`.
    pub output: Option<PathBuf>,
    /// Skip refinement (to see what it buys).
    pub no_refine: bool,
}

/// What one baked item measured.
#[derive(Clone, Debug)]
pub struct ItemReport {
    /// The item's glTF node name (`projection:<projector>:<surface>`, ...).
    pub node: String,
    /// Its stats over the clip: the worst frame's error, the counts summed (see `clip_stats`).
    pub stats: BakeStats,
    /// The scene's tolerance it was baked to, texels.
    pub tolerance: f64,
    /// How it was written.
    pub encoding: Encoding,
    /// Frames baked (1 for an item that does not move).
    pub frames: usize,
    /// A texture item's own figures and the PNG it wrote.
    pub texture: Option<TextureReport>,
    /// What writing `f32` did to a baked item's error ([`WrittenError`]; `None` for a texture).
    pub written: Option<WrittenError>,
}

/// What a `[[texture]]` item measured and where its PNGs went.
#[derive(Clone, Debug)]
pub struct TextureReport {
    /// What the texture bake counted and measured: the first bake's counts, the shadow rays and
    /// times of every bake added up, the largest slide texels per texel of any bake.
    pub stats: crate::bake::texture::TextureStats,
    /// The PNGs written, beside the glTF (or at the table's `file`), with the index of the image
    /// each holds in the document's images: one for a still texture, one per frame (the PNG
    /// sequence, [`texture_png_path`]) for a texture that moves.
    pub pngs: Vec<(PathBuf, usize)>,
    /// Frames whose texture was baked.
    pub frames_baked: usize,
    /// Frames that took the previous frame's image without a bake: their texture inputs (the
    /// surface's pose, the lamps, slides and brightness) equal the previous frame's.
    pub frames_reused: usize,
    /// Of the baked frames, those whose image came out byte for byte an earlier frame's (the
    /// document holds that image once).
    pub frames_identical: usize,
}

/// What a bake wrote and measured.
#[derive(Clone, Debug)]
pub struct BakeReport {
    /// The main file written (`.glb`, or the `.gltf` beside its `.bin` and image).
    pub file: PathBuf,
    /// Total bytes of all files written.
    pub bytes: u64,
    /// One per baked item, in the order the items were baked.
    pub items: Vec<ItemReport>,
    /// Where the time went.
    pub timings: Timings,
    /// What quantizing measured per mesh (`[output] compress = "quantize"`; else empty).
    pub quantized: Vec<QuantizedMesh>,
}

/// Where a bake's time went (wall clock).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timings {
    /// Evaluating every frame's pose (all expressions at t).
    pub pose: Duration,
    /// The bakes and surface tessellations.
    pub compute: Duration,
    /// Choosing encodings and building the glTF document and its buffer.
    pub encode: Duration,
    /// Writing the files.
    pub write: Duration,
}

impl Timings {
    /// The four phases together.
    pub fn total(&self) -> Duration {
        self.pose + self.compute + self.encode + self.write
    }
}

/// The untextured surfaces are written this fraction of the scene's size behind the lit side,
/// so a viewer's depth test never lets them fight with the baked projection lying on them.
pub const SURFACE_BACKOFF_RELATIVE: f64 = 2e-4;

/// How far to move a surface's written triangles back from the lit side: twice the largest sag
/// of its flat triangles off the true surface (so the baked projection, which lies on the true
/// surface, is never behind them), and at least [`SURFACE_BACKOFF_RELATIVE`] of the scene's size.
fn surface_backoff(
    s: &crate::surface::PosedSurface,
    t: &crate::surface::Tessellation,
    scene_size: f64,
) -> f64 {
    let third = 1.0 / 3.0;
    let sag = t
        .triangles
        .iter()
        .map(|tri| {
            let [a, b, c] = tri.map(|k| &t.vertices[k as usize]);
            let flat = (a.point + b.point + c.point) * third;
            (s.blend(&[(a, third), (b, third), (c, third)]).point - flat).length()
        })
        .fold(0.0, f64::max);
    (2.0 * sag).max(SURFACE_BACKOFF_RELATIVE * scene_size)
}

/// Bakes a checked scene and writes its glTF.
pub fn bake_scene(scene: &Scene, options: &BakeOptions) -> Result<BakeReport, BakeError> {
    bake_scene_watched(scene, options, &Silent)
}

/// [`bake_scene`], telling `progress` how it goes.
pub fn bake_scene_watched(
    scene: &Scene,
    options: &BakeOptions,
    progress: &dyn Progress,
) -> Result<BakeReport, BakeError> {
    let file = options
        .output
        .clone()
        .unwrap_or_else(|| scene.output.file.clone());
    match file.extension().and_then(|e| e.to_str()) {
        Some("glb" | "gltf") => {}
        _ => {
            return Err(BakeError::Output {
                path: file,
                message: "the output must end in .glb or .gltf".into(),
            });
        }
    }
    check_output_is_no_input(scene, &file, options.output.is_some())?;
    check_texture_pngs_are_no_input(scene, &file)?;
    scene.check_budget(crate::scene::budget::max_memory())?;
    let started = Instant::now();
    let poses = checked_poses(scene)?;
    let mut timings = Timings {
        pose: started.elapsed(),
        ..Timings::default()
    };
    let (mut export, items) = build_export(scene, &poses, &file, options, progress, &mut timings)?;
    export.compression = match scene.output.compress {
        Compress::None => Compression::None,
        Compress::Quantize => Compression::Quantize {
            tolerance: scene.output.tolerance,
        },
        Compress::Meshopt => Compression::Meshopt {
            tolerance: scene.output.tolerance,
        },
    };
    for t in items.iter().filter_map(|i| i.texture.as_ref()) {
        export.side_files.extend(t.pngs.iter().cloned());
    }
    let stats = write_scene(&file, &export)?;
    timings.encode += stats.encode_time;
    timings.write = stats.write_time;
    Ok(BakeReport {
        file,
        bytes: stats.bytes,
        items,
        timings,
        quantized: stats.quantized,
    })
}

/// Bad input when writing `file` would replace a file the scene reads ([`Scene::input_at`]);
/// `from_flag`: the path came from `-o`, else from `output.file`.
fn check_output_is_no_input(scene: &Scene, file: &Path, from_flag: bool) -> Result<(), BakeError> {
    match scene.input_at(file) {
        None => Ok(()),
        Some(input) => Err(BakeError::Output {
            path: file.to_path_buf(),
            message: format!(
                "the output ({}) is {}, which the scene reads; writing it would replace that \
                 input; expected another output path",
                if from_flag { "-o" } else { "`output.file`" },
                input.display()
            ),
        }),
    }
}

/// Bad input when a `[[texture]]`'s PNG (each frame's, for one that moves) would replace a file
/// the scene reads ([`Scene::input_at`]: e.g. `file` naming the mesh's own base colour
/// picture); `file` is the glTF's path.
fn check_texture_pngs_are_no_input(scene: &Scene, file: &Path) -> Result<(), BakeError> {
    for i in 0..scene.textures.len() {
        let frames: Vec<Option<u32>> = if Item::texture(scene, i).moves() {
            (0..scene.output.frames).map(Some).collect()
        } else {
            vec![None]
        };
        for frame in frames {
            let png = texture_png_path(scene, i, file, frame);
            if let Some(input) = scene.input_at(&png) {
                return Err(BakeError::Output {
                    path: png.clone(),
                    message: format!(
                        "texture[{i}]'s PNG ({}) is {}, which the scene reads; writing it would \
                         replace that input; expected another `texture[{i}].file` or output path",
                        if scene.textures[i].file.is_some() {
                            "its `file`"
                        } else {
                            "named after the output"
                        },
                        input.display()
                    ),
                });
            }
        }
    }
    Ok(())
}

/// The bake input of projection `index` of `scene` at `pose`.
pub fn projection_input<'a>(
    scene: &Scene,
    pose: &'a Pose,
    index: usize,
    options: &BakeOptions,
) -> ProjectionInput<'a> {
    projection_input_watched(scene, pose, index, options, &Silent)
}

/// [`projection_input`] whose refinement rounds are told to `progress`.
pub fn projection_input_watched<'a>(
    scene: &Scene,
    pose: &'a Pose,
    index: usize,
    options: &BakeOptions,
    progress: &'a dyn Progress,
) -> ProjectionInput<'a> {
    let p = &scene.projections[index];
    let projector = &pose.projectors[p.projector];
    let slide = &scene.slides[scene.projectors[p.projector].slide];
    ProjectionInput {
        surface: &pose.surfaces[p.surface],
        light: projector.light,
        frame: projector.frame,
        eye: pose.eye.position,
        texels: DVec2::new(
            slide.image.rgba.width() as f64,
            slide.image.rgba.height() as f64,
        ),
        method: p.method,
        intersect: p.intersect,
        resolution: p.resolution,
        shadows: p.shadows,
        brightness: p.brightness.expr.eval(&[pose.t]),
        tolerance: scene.output.tolerance,
        refine: !options.no_refine,
        progress,
    }
}

/// The node name of projection `index`: `projection:<projector>:<surface>` ([`Item::node_name`]).
pub fn projection_node(scene: &Scene, index: usize) -> String {
    Item::projection(scene, index).node_name().to_owned()
}

/// Bakes every projection of one pose: node name, mesh, and the index of the slide it shows.
pub fn bake_projections(
    scene: &Scene,
    pose: &Pose,
    options: &BakeOptions,
) -> Vec<(String, BakedMesh, usize)> {
    (0..scene.projections.len())
        .map(|i| {
            let mesh = bake_projection(&projection_input(scene, pose, i, options));
            let slide = scene.projectors[scene.projections[i].projector].slide;
            (projection_node(scene, i), mesh, slide)
        })
        .collect()
}

/// A look-at track when the values change over the frames.
fn track(node: &str, times: &[f64], keys: Vec<(DVec3, DVec3, DVec3)>) -> Option<NodeTrack> {
    if keys.iter().all(|k| *k == keys[0]) {
        return None;
    }
    Some(NodeTrack {
        node_name: node.to_string(),
        times: times.to_vec(),
        positions: keys.iter().map(|k| k.0).collect(),
        targets: keys.iter().map(|k| k.1).collect(),
        ups: keys.iter().map(|k| k.2).collect(),
    })
}

/// The untextured surface `i` at a pose, moved back from the lit side (see [`surface_backoff`]).
fn surface_mesh(scene: &Scene, pose: &Pose, i: usize, scene_size: f64) -> ExportMesh {
    let (def, s) = (&scene.surfaces[i], &pose.surfaces[i]);
    let t = s.tessellate(def.resolution);
    let lights: Vec<DVec3> = scene
        .projections
        .iter()
        .filter(|p| p.surface == i)
        .map(|p| pose.projectors[p.projector].light)
        .collect();
    // A mirror nobody projects onto is backed off away from the eye that looks into it.
    let lights = if lights.is_empty() && scene.reflections.iter().any(|r| r.mirror == i) {
        vec![pose.eye.position]
    } else {
        lights
    };
    let backoff = surface_backoff(s, &t, scene_size);
    let positions = t
        .vertices
        .iter()
        .map(|v| match lights.first() {
            Some(l) => {
                let n = if v.normal.dot(*l - v.point) >= 0.0 {
                    v.normal
                } else {
                    -v.normal
                };
                v.point - n * backoff
            }
            None => v.point,
        })
        .collect();
    ExportMesh {
        name: format!("surface:{}", def.name),
        positions,
        normals: t.vertices.iter().map(|v| v.normal).collect(),
        uvs: None,
        colors: None,
        triangles: t.triangles,
        material: ExportMaterial::Plain {
            base_color: [0.8, 0.8, 0.8, 1.0],
        },
        extras: Some(
            serde_json::json!({"slidecast": {"kind": "surface", "surface_kind": def.kind.name()}}),
        ),
        morph_frames: Vec::new(),
        visibility: None,
    }
}

/// The textured mesh of one frame of a baked item (`kind`: projection, illusion, reflection).
fn baked_mesh(
    kind: &str,
    node: &str,
    mesh: &BakedMesh,
    slide: usize,
    stats: &BakeStats,
) -> ExportMesh {
    ExportMesh {
        name: node.to_string(),
        positions: mesh.vertices.iter().map(|v| v.at.point).collect(),
        normals: mesh.vertices.iter().map(|v| v.at.normal).collect(),
        uvs: Some(mesh.vertices.iter().map(|v| v.uv).collect()),
        colors: Some(mesh.shade.clone()),
        triangles: mesh.triangles.clone(),
        material: ExportMaterial::Textured { image: slide },
        extras: Some(item_extras(kind, stats)),
        morph_frames: Vec::new(),
        visibility: None,
    }
}

/// Where a baked item's frames go: the document (cheapest encoding) and the report.
struct ItemSink<'a> {
    export: &'a mut ExportScene,
    items: &'a mut Vec<ItemReport>,
    times: &'a [f64],
    scene: &'a Scene,
    progress: &'a dyn Progress,
}

impl ItemSink<'_> {
    /// Writes the frames `baked` of `item` (baked from `inputs`) and reports it, with its error
    /// measured as written ([`written`]). On the [`Pass::First`] bake, asks for another
    /// ([`Again`]) instead of writing when writing `f32` takes the error past the tolerance
    /// (the scene's, less twice what writing added), or when, with `compress`, the error after
    /// quantizing passes it (the tolerance less 1.25 times the largest increase quantizing
    /// gave a sample). Writing alone adding more than half the tolerance is bad input (`f32` cannot hold
    /// the scene so far out). A [`Pass::Quantize`] bake that still does not fit quantized is not
    /// written (`Some`: write the first bake instead, as `f32`). `baked_at`: the tolerance
    /// `baked` was baked to (in the extras as `slidecast.baked_tolerance` where it is not the
    /// scene's).
    fn add(
        &mut self,
        item: &Item,
        inputs: &ClipInputs<'_>,
        baked: &[BakedMesh],
        (pass, baked_at): (Pass, f64),
    ) -> Result<Option<Again>, BakeError> {
        let (kind, node) = (item.kind().name(), item.node_name());
        let mut stats = BakeStats::over_clip(baked);
        if let Some(o) = stats.over_budget {
            let (held, projected) = (o.triangles, o.projected_bytes());
            return Err(crate::scene::budget::refinement_refusal(
                self.scene, node, held, projected, o.budget,
            )
            .into());
        }
        let frames: Vec<ExportMesh> = baked
            .iter()
            .map(|m| baked_mesh(kind, node, m, item.slide(), &stats))
            .collect();
        let mut encoded = ExportScene::default();
        let (encoding, ranges) = encode_item_ranges(&mut encoded, node, frames, self.times);
        let tolerance = self.scene.output.tolerance;
        let w = written::measure(inputs, baked, &encoded.meshes, &ranges)?;
        let over = stats.error_max + w.added > tolerance && w.added > 0.0;
        if over && pass == Pass::First && w.added < 0.5 * tolerance {
            return Ok(Some(Again::F32(tolerance - 2.0 * w.added)));
        }
        if let Some(e) = written::refusal(self.scene, node, &w, stats.error_max, tolerance) {
            return Err(e.into());
        }
        if matches!(
            self.scene.output.compress,
            Compress::Quantize | Compress::Meshopt
        ) {
            let q = written::measure_quantized(inputs, baked, &encoded.meshes, &ranges)?;
            if let Some(again) = written::quantize_again(&q, tolerance, pass) {
                return Ok(Some(again));
            }
            self.export.quantization_measured.extend(q);
        }
        let unrounded = (stats.error_max, stats.error_p99);
        stats.error_max += w.added;
        stats.error_p99 += w.added;
        for mut m in encoded.meshes {
            let mut extras = item_extras(kind, &stats);
            extras["slidecast"]["error_texels_unrounded"] =
                serde_json::json!({"max": unrounded.0, "p99": unrounded.1});
            if baked_at != tolerance {
                // baked again, tighter, to leave room for writing (f32 or quantized)
                extras["slidecast"]["baked_tolerance"] = serde_json::json!(baked_at);
            }
            m.extras = Some(extras);
            self.export.meshes.push(m);
        }
        self.export.morph_tracks.extend(encoded.morph_tracks);
        self.progress.item_done();
        self.items.push(ItemReport {
            node: node.to_owned(),
            stats,
            tolerance,
            encoding,
            frames: baked.len(),
            texture: None,
            written: Some(w),
        });
        Ok(None)
    }
}

/// The bake inputs of one item's frames, one per frame baked: what differs between the kinds.
enum ClipInputs<'a> {
    /// A projector's slide on a surface ([`bake_projection_clip`]).
    Projection(Vec<ProjectionInput<'a>>),
    /// A picture in a mirror ([`bake_reflection_clip`]).
    Reflection(Vec<ReflectionInput<'a>>),
    /// The cloud imitating a projection from the eye ([`bake_illusion_clip`]).
    Illusion(Vec<IllusionInput<'a>>),
}

impl ClipInputs<'_> {
    /// The inputs of `item` at each of `poses`; `None` for a reflection whose slide is not a
    /// picture, which the scene check rules out. Projections tell `progress` their refinement.
    fn new<'a>(
        scene: &Scene,
        item: &Item,
        poses: &'a [Pose],
        options: &BakeOptions,
        progress: &'a dyn Progress,
    ) -> Option<ClipInputs<'a>> {
        Some(match item.kind() {
            // baked by `texture::add_texture`, not as a clip of meshes
            ItemKind::Texture(_) => return None,
            ItemKind::Projection(i) => ClipInputs::Projection(
                poses
                    .iter()
                    .map(|p| projection_input_watched(scene, p, i, options, progress))
                    .collect(),
            ),
            ItemKind::Reflection(i) => ClipInputs::Reflection(
                poses
                    .iter()
                    .map(|p| reflection_input(scene, p, i, options))
                    .collect::<Option<_>>()?,
            ),
            ItemKind::Illusion(i) => {
                let def = &scene.illusions[i];
                ClipInputs::Illusion(
                    poses
                        .iter()
                        .map(|q| IllusionInput {
                            projection: projection_input(scene, q, def.projection, options),
                            view: q.eye,
                            solver: def.solver,
                        })
                        .collect(),
                )
            }
        })
    }

    /// Bakes the frames.
    fn bake(&self) -> Vec<BakedMesh> {
        match self {
            ClipInputs::Projection(inputs) => bake_projection_clip(inputs),
            ClipInputs::Reflection(inputs) => bake_reflection_clip(inputs),
            ClipInputs::Illusion(inputs) => bake_illusion_clip(inputs),
        }
    }
}

/// Runs `bake`, adding its wall time to `compute`.
fn timed<T>(compute: &mut Duration, bake: impl FnOnce() -> T) -> T {
    let started = Instant::now();
    let out = bake();
    *compute += started.elapsed();
    out
}

/// Builds the document for a scene's poses (one pose: a still; more: an animation); `file` is
/// where it will be written (texture PNGs go beside it).
fn build_export(
    scene: &Scene,
    poses: &[Pose],
    file: &Path,
    options: &BakeOptions,
    progress: &dyn Progress,
    timings: &mut Timings,
) -> Result<(ExportScene, Vec<ItemReport>), BakeError> {
    let encode_started = Instant::now();
    let mut compute = Duration::ZERO;
    let times: Vec<f64> = poses.iter().map(|p| p.t).collect();
    let mut export = ExportScene::default();
    add_eye(&mut export, poses, &times);
    if scene.output.lights {
        add_projectors(&mut export, scene, poses, &times);
    }
    add_images(&mut export, scene);
    let items = scene.items();
    let surfaces = if scene.output.surfaces {
        (0..scene.surfaces.len())
            .filter(|&i| !scene.is_textured(i))
            .count()
    } else {
        0
    };
    progress.start(items.len() + surfaces);
    if scene.output.surfaces {
        add_surfaces(&mut export, scene, poses, &times, progress, &mut compute);
    }
    let mut reports = Vec::new();
    let mut sink = ItemSink {
        export: &mut export,
        items: &mut reports,
        times: &times,
        scene,
        progress,
    };
    for item in &items {
        if let ItemKind::Texture(i) = item.kind() {
            let report = timed(&mut compute, || {
                texture::add_texture(sink.export, scene, poses, i, file, options, progress)
            });
            sink.items.push(report);
            continue;
        }
        // a still item is baked at the first frame only
        let which: &[Pose] = if item.moves() { poses } else { &poses[..1] };
        let Some(inputs) = ClipInputs::new(scene, item, which, options, progress) else {
            continue;
        };
        progress.item(item.node_name(), which.len());
        let baked = timed(&mut compute, || inputs.bake());
        let Some(again) = sink.add(item, &inputs, &baked, (Pass::First, scene.output.tolerance))?
        else {
            continue;
        };
        // writing (f32, or quantized) took it past the tolerance: once more, leaving room
        let (tolerance, pass) = match again {
            Again::F32(t) => (t, Pass::Last),
            Again::Quantize(t) => (t, Pass::Quantize),
        };
        let mut tighter = scene.clone();
        tighter.output.tolerance = tolerance;
        let Some(retry) = ClipInputs::new(&tighter, item, which, options, progress) else {
            continue;
        };
        let rebaked = timed(&mut compute, || retry.bake());
        if sink
            .add(item, &retry, &rebaked, (pass, tolerance))?
            .is_some()
        {
            // the tighter bake does not fit quantized either: the first one, as f32
            sink.add(item, &inputs, &baked, (Pass::Last, scene.output.tolerance))?;
        }
    }
    export.generator_extras = Some(asset_extras(scene, poses));
    timings.compute += compute;
    timings.encode += encode_started.elapsed().saturating_sub(compute);
    Ok((export, reports))
}

/// The asset's extras: `{"slidecast": {"scene", "fps", "frames", "aspect"}}`, what a viewer needs
/// to play the bake as it was made (the Blender add-on sets its scene from them); `aspect` is
/// the eye's at frame 0.
fn asset_extras(scene: &Scene, poses: &[Pose]) -> serde_json::Value {
    serde_json::json!({"slidecast": {
        "scene": scene.path.display().to_string(),
        "fps": scene.output.fps,
        "frames": scene.output.frames,
        "aspect": poses[0].eye.aspect,
    }})
}

/// The camera `eye` at the first pose, and its track when it moves.
fn add_eye(export: &mut ExportScene, poses: &[Pose], times: &[f64]) {
    let pose = &poses[0];
    export.camera = Some(ExportCamera {
        name: "eye".into(),
        position: pose.eye.position,
        target: pose.eye.target,
        up: pose.eye.up,
        yfov_deg: pose.eye.yfov.to_degrees(),
        aspect: pose.eye.aspect,
        znear: 0.05,
        zfar: None,
    });
    export.tracks.extend(track(
        "eye",
        times,
        poses
            .iter()
            .map(|p| (p.eye.position, p.eye.target, p.eye.up))
            .collect(),
    ));
}

/// The spot light `projector:<name>` of each projector at the first pose, aimed at its slide's
/// centre with a cone that covers the slide, of the projector's `intensity`, and its track when
/// it moves (none of it when `[output] lights = false`).
fn add_projectors(export: &mut ExportScene, scene: &Scene, poses: &[Pose], times: &[f64]) {
    let pose = &poses[0];
    for (i, (def, p)) in scene.projectors.iter().zip(&pose.projectors).enumerate() {
        let half_diagonal = 0.5 * DVec2::new(p.frame.width, p.frame.height).length();
        let name = format!("projector:{}", def.name);
        export.lights.push(ExportLight {
            name: name.clone(),
            position: p.light,
            aim: p.frame.center,
            outer_cone_rad: (half_diagonal / p.frame.plane_distance(p.light)).atan(),
            intensity: def.intensity,
        });
        let keys = poses
            .iter()
            .map(|q| {
                (
                    q.projectors[i].light,
                    q.projectors[i].frame.center,
                    q.projectors[i].frame.up,
                )
            })
            .collect();
        export.tracks.extend(track(&name, times, keys));
    }
}

/// Every slide's image, in the scene's order (materials refer to them by slide index).
fn add_images(export: &mut ExportScene, scene: &Scene) {
    for s in &scene.slides {
        export.images.push(ExportImage {
            name: s.name.clone(),
            encoded: s.image.encoded.clone(),
            mime: s.image.mime,
            width: s.image.rgba.width(),
            height: s.image.rgba.height(),
        });
    }
}

/// The untextured surfaces `surface:<name>` (each at every frame when it moves, else once).
fn add_surfaces(
    export: &mut ExportScene,
    scene: &Scene,
    poses: &[Pose],
    times: &[f64],
    progress: &dyn Progress,
    compute: &mut Duration,
) {
    let scene_size = poses[0]
        .surfaces
        .iter()
        .fold(crate::geom::Aabb::EMPTY, |b, s| b.union(s.bounds()))
        .diagonal();
    for (i, def) in scene.surfaces.iter().enumerate() {
        if scene.is_textured(i) {
            // the texture node carries the surface itself
            continue;
        }
        let which: &[Pose] = if def.moves() { poses } else { &poses[..1] };
        progress.item(&format!("surface:{}", def.name), which.len());
        let frames: Vec<ExportMesh> = timed(compute, || {
            which
                .par_iter()
                .map(|p| surface_mesh(scene, p, i, scene_size))
                .collect()
        });
        encode_item(export, &format!("surface:{}", def.name), frames, times);
        progress.item_done();
    }
}

/// The bake input of reflection `index` of `scene` at `pose`; `None` when its slide is not a
/// picture (has no `normal`), which the scene check rules out.
pub fn reflection_input<'a>(
    scene: &Scene,
    pose: &'a Pose,
    index: usize,
    options: &BakeOptions,
) -> Option<ReflectionInput<'a>> {
    let r = &scene.reflections[index];
    let slide = &scene.slides[r.slide];
    Some(ReflectionInput {
        mirror: &pose.surfaces[r.mirror],
        eye: pose.eye.position,
        picture: (*pose.pictures.get(r.slide)?)?,
        texels: DVec2::new(
            slide.image.rgba.width() as f64,
            slide.image.rgba.height() as f64,
        ),
        resolution: r.resolution,
        reflectance: r.reflectance.expr.eval(&[pose.t]).clamp(0.0, 1.0),
        tolerance: scene.output.tolerance,
        refine: !options.no_refine,
    })
}

/// The node extras scene-format.md promises: kind, triangles, measured error, and what else the
/// bake counted.
pub fn item_extras(kind: &str, s: &BakeStats) -> serde_json::Value {
    let mut extras = serde_json::json!({"slidecast": {
        "kind": kind,
        "method": s.method,
        "triangles": s.triangles,
        "error_texels": {"max": s.error_max, "p99": s.error_p99},
        "rays": s.rays,
        "missed_rays": s.missed_rays,
        "refinement_rounds": s.rounds,
        "unconverged_triangles": s.unconverged,
        "error_fallbacks": s.error_fallbacks,
        "border_edges": s.border_edges,
        "single_hit_frames": s.single_hit_frames,
    }});
    if kind == "illusion" {
        extras["slidecast"]["p3p_fallbacks"] = s.p3p_fallbacks.into();
    }
    extras
}

/// Loads a scene file, or the built-in demo when `path` is `None`.
pub fn load(path: Option<&Path>) -> Result<Scene, SceneError> {
    match path {
        Some(p) => crate::scene::load_scene(p),
        None => crate::scene::parse_scene(
            crate::scene::DEMO_SCENE,
            Path::new("demo.toml"),
            Path::new("."),
        ),
    }
}

/// The document a bake of `scene` would write, without writing it (for `slidecast render` and
/// the sweep): the same checks as [`bake_scene`] (the memory budget, `scene::budget`, too),
/// every frame posed, `build_export`'s meshes.
pub fn build_export_for(scene: &Scene, options: &BakeOptions) -> Result<ExportScene, BakeError> {
    scene.check_budget(crate::scene::budget::max_memory())?;
    let poses = checked_poses(scene)?;
    let file = options
        .output
        .clone()
        .unwrap_or_else(|| scene.output.file.clone());
    Ok(build_export(
        scene,
        &poses,
        &file,
        options,
        &Silent,
        &mut Timings::default(),
    )?
    .0)
}

/// Every frame's pose, after checking that every expression is finite at every frame (that no
/// two items share a node is checked when the scene is loaded, [`Scene::check_unique_nodes`]).
/// The eye is put where the camera node's `f32` translation puts it
/// ([`crate::export::written_point`]), so that the bakes that depend on it (an illusion, a
/// reflection) are made for the viewer the file describes: far from the origin that moves it
/// by metres (4 m at 1e8 m), at the origin by about 1e-7 of its distance.
fn checked_poses(scene: &Scene) -> Result<Vec<Pose>, BakeError> {
    scene.check_frames()?;
    written::check_moving_coordinates(scene)?;
    Ok((0..scene.output.frames)
        .into_par_iter()
        .map(|f| {
            let mut pose = scene.pose(f)?;
            if let Some(p) = crate::export::written_point(pose.eye.position) {
                pose.eye.position = p;
            }
            Ok(pose)
        })
        .collect::<Result<_, SceneError>>()?)
}
