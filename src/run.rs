//! One whole bake: scene in, glTF file out, with a report of what each item measured.
//!
//! Errors are split the way the command line reports them: bad input (the scene, its images and
//! meshes, the output path) against internal failures (writing the file).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use glam::{DVec2, DVec3};

use crate::bake::illusion::{IllusionInput, bake_illusion_clip};
use crate::bake::projection::{ProjectionInput, bake_projection, bake_projection_clip};
use crate::bake::reflection::{ReflectionInput, bake_reflection_clip};
use crate::bake::{BakeStats, BakedMesh};
use crate::export::{
    ExportCamera, ExportError, ExportImage, ExportLight, ExportMaterial, ExportMesh, ExportScene,
    MorphTrack, NodeTrack, write_scene,
};
use crate::progress::{Progress, Silent};
use crate::scene::pose::Pose;
use crate::scene::{Scalar, Scene, SceneError};
use rayon::prelude::*;

/// Why a bake failed.
#[derive(Debug, thiserror::Error)]
pub enum BakeError {
    /// The scene (or something it names) is bad input.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The output path is not usable (bad extension): bad input.
    #[error("{path}: {message}")]
    Output { path: PathBuf, message: String },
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
    pub node: String,
    pub stats: BakeStats,
    pub tolerance: f64,
    /// How it was written.
    pub encoding: Encoding,
    /// Frames baked (1 for an item that does not move).
    pub frames: usize,
}

/// What a bake wrote and measured.
#[derive(Clone, Debug)]
pub struct BakeReport {
    pub file: PathBuf,
    pub bytes: u64,
    pub items: Vec<ItemReport>,
    pub timings: Timings,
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
    let started = Instant::now();
    let poses = checked_poses(scene)?;
    let mut timings = Timings {
        pose: started.elapsed(),
        ..Timings::default()
    };
    let (export, items) = build_export(scene, &poses, options, progress, &mut timings);
    let stats = write_scene(&file, &export)?;
    timings.encode += stats.encode_time;
    timings.write = stats.write_time;
    Ok(BakeReport {
        file,
        bytes: stats.bytes,
        items,
        timings,
    })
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

/// The node name of projection `index`: `projection:<projector>:<surface>`.
pub fn projection_node(scene: &Scene, index: usize) -> String {
    let p = &scene.projections[index];
    format!(
        "projection:{}:{}",
        scene.projectors[p.projector].name, scene.surfaces[p.surface].name
    )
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

/// How one baked item is written (design.md, "Animation encodings").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// Nothing changes: written once.
    Still,
    /// Fixed triangles and UVs, moving vertices: POSITION morph targets, one per frame.
    Morph,
    /// Triangles or UVs change: one node per run of identical frames, switched by scale.
    Flipbook,
}

impl Encoding {
    pub fn name(self) -> &'static str {
        match self {
            Encoding::Still => "still",
            Encoding::Morph => "morph targets",
            Encoding::Flipbook => "flipbook",
        }
    }
}

/// Morph targets per mesh at most; longer clips are split into chunks switched by scale.
pub const MAX_MORPH_TARGETS: usize = 200;

/// Writes the frames of one item (`frames[i]` at `times[i]`) with the cheapest encoding that
/// plays everywhere. Nodes are named `name` when one node carries the item, else
/// `name/<first frame>` per node.
fn encode_item(
    export: &mut ExportScene,
    name: &str,
    frames: Vec<ExportMesh>,
    times: &[f64],
) -> Encoding {
    let n = frames.len();
    let same_topology = |a: &ExportMesh, b: &ExportMesh| {
        a.triangles == b.triangles && a.uvs == b.uvs && a.positions.len() == b.positions.len()
    };
    if n == 1
        || frames
            .iter()
            .all(|f| f.positions == frames[0].positions && same_topology(f, &frames[0]))
    {
        let mut mesh = frames.into_iter().next().expect("one frame at least");
        mesh.name = name.to_string();
        export.meshes.push(mesh);
        return Encoding::Still;
    }
    let end = times.last().copied().unwrap_or(0.0);
    let visibility = |a: usize, b: usize| -> Vec<(f64, bool)> {
        let mut keys = Vec::new();
        if a > 0 {
            keys.push((0.0, false));
        }
        keys.push((times[a], true));
        if b < n {
            keys.push((times[b], false));
        } else if end > times[a] && keys.len() == 1 {
            keys.push((end, true));
        }
        keys
    };
    if frames.iter().all(|f| same_topology(f, &frames[0])) {
        let chunks = n.div_ceil(MAX_MORPH_TARGETS);
        let mut frames = frames;
        for c in 0..chunks {
            let (a, b) = (c * MAX_MORPH_TARGETS, ((c + 1) * MAX_MORPH_TARGETS).min(n));
            let mut mesh = frames[a].clone();
            mesh.name = if chunks == 1 {
                name.to_string()
            } else {
                format!("{name}/{a}")
            };
            mesh.morph_frames = frames[a..b]
                .iter_mut()
                .map(|f| std::mem::take(&mut f.positions))
                .collect();
            mesh.positions = mesh.morph_frames[0].clone();
            if chunks > 1 {
                mesh.visibility = Some(visibility(a, b));
            }
            export.morph_tracks.push(MorphTrack {
                mesh_name: mesh.name.clone(),
                times: times[a..b].to_vec(),
            });
            export.meshes.push(mesh);
        }
        return Encoding::Morph;
    }
    let mut a = 0;
    let mut frames = frames.into_iter().enumerate().peekable();
    while let Some((i, mut mesh)) = frames.next() {
        let mut b = i + 1;
        while let Some((_, next)) = frames.peek() {
            if next.positions == mesh.positions && same_topology(next, &mesh) {
                frames.next();
                b += 1;
            } else {
                break;
            }
        }
        debug_assert_eq!(a, i);
        mesh.name = format!("{name}/{i}");
        mesh.visibility = Some(visibility(i, b));
        export.meshes.push(mesh);
        a = b;
    }
    Encoding::Flipbook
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
    tolerance: f64,
    progress: &'a dyn Progress,
}

impl ItemSink<'_> {
    /// Writes the frames of baked item `node` (showing slide `slide`) and reports it.
    fn add(&mut self, kind: &str, node: String, slide: usize, baked: &[BakedMesh]) {
        let stats = clip_stats(baked);
        let frames: Vec<ExportMesh> = baked
            .iter()
            .map(|m| baked_mesh(kind, &node, m, slide, &stats))
            .collect();
        let encoding = encode_item(self.export, &node, frames, self.times);
        self.progress.item_done();
        self.items.push(ItemReport {
            node,
            stats,
            tolerance: self.tolerance,
            encoding,
            frames: baked.len(),
        });
    }
}

/// Runs `bake`, adding its wall time to `compute`.
fn timed<T>(compute: &mut Duration, bake: impl FnOnce() -> T) -> T {
    let started = Instant::now();
    let out = bake();
    *compute += started.elapsed();
    out
}

/// Stats over a clip: the worst frame's error, the sums of the counts. The slide method's frames
/// share one refinement, whose ray count each frame already holds in full; the surface method's
/// frames are baked one by one, so their rays add up.
fn clip_stats(frames: &[BakedMesh]) -> BakeStats {
    let mut s = frames[0].stats.clone();
    let independent = matches!(s.method, "surface" | "reflection");
    for f in &frames[1..] {
        if independent {
            s.rays += f.stats.rays;
            s.single_hit_frames += f.stats.single_hit_frames;
            s.rounds = s.rounds.max(f.stats.rounds);
        }
        s.error_max = s.error_max.max(f.stats.error_max);
        s.error_p99 = s.error_p99.max(f.stats.error_p99);
        s.triangles = s.triangles.max(f.stats.triangles);
        s.unconverged = s.unconverged.max(f.stats.unconverged);
        s.missed_rays += f.stats.missed_rays;
        s.error_fallbacks += f.stats.error_fallbacks;
        s.p3p_fallbacks += f.stats.p3p_fallbacks;
    }
    s
}

/// Builds the document for a scene's poses (one pose: a still; more: an animation).
fn build_export(
    scene: &Scene,
    poses: &[Pose],
    options: &BakeOptions,
    progress: &dyn Progress,
    timings: &mut Timings,
) -> (ExportScene, Vec<ItemReport>) {
    let encode_started = Instant::now();
    let mut compute = Duration::ZERO;
    let pose = &poses[0];
    let times: Vec<f64> = poses.iter().map(|p| p.t).collect();
    let mut export = ExportScene::default();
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
        &times,
        poses
            .iter()
            .map(|p| (p.eye.position, p.eye.target, p.eye.up))
            .collect(),
    ));
    for (i, (def, p)) in scene.projectors.iter().zip(&pose.projectors).enumerate() {
        let half_diagonal = 0.5 * DVec2::new(p.frame.width, p.frame.height).length();
        let name = format!("projector:{}", def.name);
        export.lights.push(ExportLight {
            name: name.clone(),
            position: p.light,
            aim: p.frame.center,
            outer_cone_rad: (half_diagonal / p.frame.plane_distance(p.light)).atan(),
            intensity: 500.0,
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
        export.tracks.extend(track(&name, &times, keys));
    }
    for s in &scene.slides {
        export.images.push(ExportImage {
            name: s.name.clone(),
            encoded: s.image.encoded.clone(),
            mime: s.image.mime,
            width: s.image.rgba.width(),
            height: s.image.rgba.height(),
        });
    }
    let scene_size = pose
        .surfaces
        .iter()
        .fold(crate::geom::Aabb::EMPTY, |b, s| b.union(s.bounds()))
        .diagonal();
    let mut items = Vec::new();
    let surfaces = if scene.output.surfaces {
        scene.surfaces.len()
    } else {
        0
    };
    progress.start(
        scene.projections.len() + scene.illusions.len() + scene.reflections.len() + surfaces,
    );
    if scene.output.surfaces {
        for (i, def) in scene.surfaces.iter().enumerate() {
            let which: &[Pose] = if def.moves() { poses } else { &poses[..1] };
            progress.item(&format!("surface:{}", def.name), which.len());
            let frames: Vec<ExportMesh> = timed(&mut compute, || {
                which
                    .par_iter()
                    .map(|p| surface_mesh(scene, p, i, scene_size))
                    .collect()
            });
            encode_item(
                &mut export,
                &format!("surface:{}", def.name),
                frames,
                &times,
            );
            progress.item_done();
        }
    }
    let mut sink = ItemSink {
        export: &mut export,
        items: &mut items,
        times: &times,
        tolerance: scene.output.tolerance,
        progress,
    };
    for i in 0..scene.projections.len() {
        let def = &scene.projections[i];
        let node = projection_node(scene, i);
        let moves = scene.surfaces[def.surface].moves()
            || scene.projector_moves(def.projector)
            || def.brightness.moves();
        let which: &[Pose] = if moves { poses } else { &poses[..1] };
        progress.item(&node, which.len());
        let inputs: Vec<ProjectionInput> = which
            .iter()
            .map(|p| projection_input_watched(scene, p, i, options, progress))
            .collect();
        let baked = timed(&mut compute, || bake_projection_clip(&inputs));
        let slide = scene.projectors[def.projector].slide;
        sink.add("projection", node, slide, &baked);
    }
    for i in 0..scene.reflections.len() {
        let node = reflection_node(scene, i);
        let which: &[Pose] = if reflection_moves(scene, i) {
            poses
        } else {
            &poses[..1]
        };
        let inputs: Vec<ReflectionInput> = which
            .iter()
            .filter_map(|p| reflection_input(scene, p, i, options))
            .collect();
        if inputs.len() != which.len() {
            continue; // the scene check makes every reflection's slide a picture
        }
        progress.item(&node, which.len());
        let baked = timed(&mut compute, || bake_reflection_clip(&inputs));
        sink.add("reflection", node, scene.reflections[i].slide, &baked);
    }
    // Illusions: the cloud of congruent slide triangles on the eye's rays (bake::illusion).
    for def in &scene.illusions {
        let p = &scene.projections[def.projection];
        let node = format!(
            "illusion:{}:{}",
            scene.projectors[p.projector].name, scene.surfaces[p.surface].name
        );
        let moves = scene.surfaces[p.surface].moves()
            || scene.projector_moves(p.projector)
            || p.brightness.moves()
            || poses.iter().any(|q| q.eye != pose.eye);
        let which: &[Pose] = if moves { poses } else { &poses[..1] };
        let inputs: Vec<IllusionInput> = which
            .iter()
            .map(|q| IllusionInput {
                projection: projection_input(scene, q, def.projection, options),
                view: q.eye,
                solver: def.solver,
            })
            .collect();
        progress.item(&node, which.len());
        let baked = timed(&mut compute, || bake_illusion_clip(&inputs));
        sink.add(
            "illusion",
            node,
            scene.projectors[p.projector].slide,
            &baked,
        );
    }
    export.generator_extras =
        Some(serde_json::json!({"slidecast": {"scene": scene.path.display().to_string()}}));
    timings.compute += compute;
    timings.encode += encode_started.elapsed().saturating_sub(compute);
    (export, items)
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

/// The node name of reflection `index`: `reflection:<slide>:<mirror>`.
pub fn reflection_node(scene: &Scene, index: usize) -> String {
    let r = &scene.reflections[index];
    format!(
        "reflection:{}:{}",
        scene.slides[r.slide].name, scene.surfaces[r.mirror].name
    )
}

/// Whether reflection `index` changes with time: its mirror, the eye's position (which, when not
/// given, frames the surfaces), its picture, or its reflectance.
pub fn reflection_moves(scene: &Scene, index: usize) -> bool {
    let r = &scene.reflections[index];
    let s = &scene.slides[r.slide];
    let eye = match &scene.eye.position {
        Some(p) => p.moves(),
        None => scene.surfaces.iter().any(|s| s.moves()),
    };
    eye || scene.surfaces[r.mirror].moves()
        || s.center.moves()
        || s.normal.as_ref().is_some_and(|n| n.moves())
        || s.up.moves()
        || s.rotation.moves()
        || s.size.iter().any(Scalar::moves)
        || r.reflectance.moves()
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
/// the sweep): the same checks as [`bake_scene`], every frame posed, [`build_export`]'s meshes.
pub fn build_export_for(scene: &Scene, options: &BakeOptions) -> Result<ExportScene, BakeError> {
    let poses = checked_poses(scene)?;
    Ok(build_export(scene, &poses, options, &Silent, &mut Timings::default()).0)
}

/// Every frame's pose, after checking that every expression is finite at every frame.
fn checked_poses(scene: &Scene) -> Result<Vec<Pose>, BakeError> {
    scene.check_frames()?;
    Ok((0..scene.output.frames)
        .into_par_iter()
        .map(|f| scene.pose(f))
        .collect::<Result<_, _>>()?)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mesh(triangles: Vec<[u32; 3]>, shift: f64) -> ExportMesh {
        ExportMesh {
            name: String::new(),
            positions: vec![DVec3::new(shift, 0.0, 0.0), DVec3::X, DVec3::Y],
            normals: vec![DVec3::Z; 3],
            uvs: Some(vec![DVec2::ZERO, DVec2::X, DVec2::Y]),
            colors: None,
            triangles,
            material: ExportMaterial::Plain {
                base_color: [1.0; 4],
            },
            extras: None,
            morph_frames: Vec::new(),
            visibility: None,
        }
    }

    fn times(n: usize) -> Vec<f64> {
        (0..n).map(|i| i as f64 / 24.0).collect()
    }

    #[test]
    fn identical_frames_are_written_once() {
        let mut e = ExportScene::default();
        let enc = encode_item(&mut e, "x", vec![mesh(vec![[0, 1, 2]], 0.0); 5], &times(5));
        assert_eq!(enc, Encoding::Still);
        assert_eq!(e.meshes.len(), 1);
        assert!(e.morph_tracks.is_empty() && e.meshes[0].visibility.is_none());
    }

    #[test]
    fn moving_vertices_become_morph_targets_in_chunks_of_at_most_200() {
        let n = 450;
        let frames: Vec<ExportMesh> = (0..n)
            .map(|i| mesh(vec![[0, 1, 2]], i as f64 * 0.01))
            .collect();
        let mut e = ExportScene::default();
        assert_eq!(encode_item(&mut e, "x", frames, &times(n)), Encoding::Morph);
        let names: Vec<&str> = e.meshes.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["x/0", "x/200", "x/400"]);
        assert_eq!(
            e.meshes
                .iter()
                .map(|m| m.morph_frames.len())
                .collect::<Vec<_>>(),
            [200, 200, 50]
        );
        // chunk 2 is hidden until frame 200, shown until frame 400
        assert_eq!(
            e.meshes[1].visibility.as_deref(),
            Some(&[(0.0, false), (200.0 / 24.0, true), (400.0 / 24.0, false)][..])
        );
        assert!(
            (e.meshes[1].morph_frames[0][0].x - 2.0).abs() < 1e-12,
            "chunk starts at its own frame"
        );
    }

    #[test]
    fn changing_triangles_become_a_flipbook_of_runs() {
        let a = mesh(vec![[0, 1, 2]], 0.0);
        let b = mesh(vec![[0, 2, 1]], 0.0);
        let mut e = ExportScene::default();
        let enc = encode_item(
            &mut e,
            "x",
            vec![a.clone(), a.clone(), b.clone(), b, a],
            &times(5),
        );
        assert_eq!(enc, Encoding::Flipbook);
        let names: Vec<&str> = e.meshes.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["x/0", "x/2", "x/4"]);
        assert_eq!(
            e.meshes[0].visibility.as_deref(),
            Some(&[(0.0, true), (2.0 / 24.0, false)][..])
        );
        assert_eq!(
            e.meshes[2].visibility.as_deref(),
            Some(&[(0.0, false), (4.0 / 24.0, true)][..])
        );
    }
}
