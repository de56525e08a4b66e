//! End-to-end tests of the glTF writer: small scenes (still, morph-animated, flipbook, moving eye
//! and lamp) are written as .glb and .gltf, then
//! - read back with the `gltf` crate (axis conversion, UVs, one-hot weights, key times), and
//! - checked by the Khronos glTF-Validator and imported into Blender (skipped when a tool is
//!   missing, unless CI=true; see tests/common/tools.rs).

mod common;

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec2, DVec3};
use slidecast::export::{
    ExportCamera, ExportImage, ExportLight, ExportMaterial, ExportMesh, ExportScene, MorphTrack,
    NodeTrack, WriteStats, write_scene,
};

const FPS: f64 = 24.0;
const IMAGE_W: u32 = 64;
const IMAGE_H: u32 = 32;

/// Key time of frame `i`: exactly `i / fps`.
fn t(i: usize) -> f64 {
    i as f64 / FPS
}

/// The STEP key of time `t`: the largest f32 not after it.
fn step_key(t: f64) -> f32 {
    let x = t as f32;
    if f64::from(x) > t { x.next_down() } else { x }
}

/// slidecast world (Z up) to glTF (Y up), as the writer does.
fn to_gltf(p: DVec3) -> DVec3 {
    DVec3::new(p.x, p.z, -p.y)
}

fn f32x3(p: DVec3) -> [f32; 3] {
    [p.x as f32, p.y as f32, p.z as f32]
}

fn test_png() -> ExportImage {
    let img = image::RgbImage::from_fn(IMAGE_W, IMAGE_H, |x, y| {
        image::Rgb([
            (x * 4) as u8,
            (y * 8) as u8,
            if (x / 8 + y / 8) % 2 == 0 { 255 } else { 0 },
        ])
    });
    let mut encoded = Vec::new();
    image::DynamicImage::ImageRgb8(img)
        .write_to(
            &mut std::io::Cursor::new(&mut encoded),
            image::ImageFormat::Png,
        )
        .unwrap();
    ExportImage {
        name: "sky".into(),
        encoded,
        mime: "image/png",
        width: IMAGE_W,
        height: IMAGE_H,
    }
}

/// A height field z = h(x, y) over [-2, 2] x [-1.5, 1.5] on an nx x ny grid of quads, with the
/// slide's UVs (u left to right, v top to bottom), normals from the gradient and shading g.
fn grid(
    name: &str,
    nx: usize,
    ny: usize,
    material: ExportMaterial,
    h: impl Fn(f64, f64) -> f64,
) -> ExportMesh {
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut uvs = Vec::new();
    let mut colors = Vec::new();
    let e = 1e-5;
    for j in 0..=ny {
        for i in 0..=nx {
            let x = -2.0 + 4.0 * i as f64 / nx as f64;
            let y = -1.5 + 3.0 * j as f64 / ny as f64;
            positions.push(DVec3::new(x, y, h(x, y)));
            let hx = (h(x + e, y) - h(x - e, y)) / (2.0 * e);
            let hy = (h(x, y + e) - h(x, y - e)) / (2.0 * e);
            let n = DVec3::new(-hx, -hy, 1.0).normalize();
            normals.push(n);
            uvs.push(DVec2::new((x + 2.0) / 4.0, 1.0 - (y + 1.5) / 3.0));
            colors.push(0.6 + 0.4 * n.z);
        }
    }
    let mut triangles = Vec::new();
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
    for j in 0..ny {
        for i in 0..nx {
            triangles.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            triangles.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    ExportMesh {
        name: name.into(),
        positions,
        normals,
        uvs: Some(uvs),
        colors: Some(colors),
        triangles,
        material,
        extras: Some(
            serde_json::json!({"slidecast": {"kind": "projection", "triangles": 2 * nx * ny,
            "error_texels": {"max": 0.4, "p99": 0.2}}}),
        ),
        morph_frames: vec![],
        visibility: None,
    }
}

fn camera() -> ExportCamera {
    ExportCamera {
        name: "eye".into(),
        position: DVec3::new(6.0, -6.0, 4.0),
        target: DVec3::ZERO,
        up: DVec3::Z,
        yfov_deg: 40.0,
        aspect: 1.5,
        znear: 0.1,
        zfar: Some(100.0),
    }
}

fn light() -> ExportLight {
    ExportLight {
        name: "projector:p1".into(),
        position: DVec3::new(0.0, -6.0, 5.0),
        aim: DVec3::ZERO,
        outer_cone_rad: 0.4,
        intensity: 50.0,
    }
}

fn wave(x: f64, y: f64, k: usize) -> f64 {
    0.3 * (2.0 * x + 0.5 * k as f64).sin() * (y * 0.7).cos()
}

/// Eye, lamp, the textured projection and the plain screen; nothing moves.
fn still_scene() -> ExportScene {
    let textured = ExportMaterial::Textured { image: 0 };
    let plain = ExportMaterial::Plain {
        base_color: [0.8, 0.8, 0.8, 1.0],
    };
    let mut surface = grid("surface:sheet", 6, 4, plain, |x, y| wave(x, y, 0) - 0.01);
    surface.uvs = None;
    surface.colors = None;
    surface.extras = None;
    ExportScene {
        camera: Some(camera()),
        lights: vec![light()],
        meshes: vec![
            grid("projection:p1:sheet", 8, 6, textured, |x, y| wave(x, y, 0)),
            surface,
        ],
        images: vec![test_png()],
        generator_extras: Some(serde_json::json!({"scene": "test"})),
        ..Default::default()
    }
}

/// The projection on a moving sheet: `n` morph frames keyed one-hot at i / fps.
fn morph_scene(n: usize) -> ExportScene {
    let mut m = grid(
        "projection:p1:sheet",
        8,
        6,
        ExportMaterial::Textured { image: 0 },
        |x, y| wave(x, y, 0),
    );
    m.morph_frames = (0..n)
        .map(|k| {
            m.positions
                .iter()
                .map(|p| DVec3::new(p.x, p.y, wave(p.x, p.y, k)))
                .collect()
        })
        .collect();
    ExportScene {
        camera: Some(camera()),
        lights: vec![light()],
        meshes: vec![m],
        images: vec![test_png()],
        morph_tracks: vec![MorphTrack {
            mesh_name: "projection:p1:sheet".into(),
            times: (0..n).map(t).collect(),
        }],
        ..Default::default()
    }
}

fn flip_name(k: usize) -> String {
    format!("reflection:poster:ball:{k}")
}

/// A flipbook of `n` nodes, node k visible during frame k only.
fn flipbook_scene(n: usize) -> ExportScene {
    let meshes = (0..n)
        .map(|k| {
            let mut m = grid(
                &flip_name(k),
                3,
                2,
                ExportMaterial::Textured { image: 0 },
                |x, y| wave(x, y, k),
            );
            let mut keys = Vec::new();
            if k > 0 {
                keys.push((0.0, false));
            }
            keys.push((t(k), true));
            if k + 1 < n {
                keys.push((t(k + 1), false));
            }
            m.visibility = Some(keys);
            m
        })
        .collect();
    ExportScene {
        camera: Some(camera()),
        meshes,
        images: vec![test_png()],
        ..Default::default()
    }
}

fn eye_at(i: usize) -> DVec3 {
    let a = i as f64 * 0.2;
    DVec3::new(6.0 * a.cos(), 6.0 * a.sin(), 4.0)
}

fn lamp_at(i: usize) -> DVec3 {
    DVec3::new(i as f64 * 0.25 - 1.0, -6.0, 5.0)
}

/// Eye orbiting, lamp sliding, screen still; `n` keys.
fn track_scene(n: usize) -> ExportScene {
    let plain = ExportMaterial::Plain {
        base_color: [0.5, 0.6, 0.7, 1.0],
    };
    let mut screen = grid("surface:sheet", 4, 3, plain, |_, _| 0.0);
    screen.uvs = None;
    ExportScene {
        camera: Some(camera()),
        lights: vec![light()],
        meshes: vec![screen],
        tracks: vec![
            NodeTrack {
                node_name: "eye".into(),
                times: (0..n).map(t).collect(),
                positions: (0..n).map(eye_at).collect(),
                targets: vec![DVec3::ZERO; n],
                ups: vec![DVec3::Z; n],
            },
            NodeTrack {
                node_name: "projector:p1".into(),
                times: (0..n).map(t).collect(),
                positions: (0..n).map(lamp_at).collect(),
                targets: vec![DVec3::ZERO; n],
                ups: vec![DVec3::Z; n],
            },
        ],
        ..Default::default()
    }
}

/// Writes `scene` to `dir/file`; with `SLIDECAST_KEEP_TEST_OUTPUT=DIR` also to `DIR/file`, to
/// look at.
fn write(dir: &Path, file: &str, scene: &ExportScene) -> (PathBuf, WriteStats) {
    if let Some(keep) = std::env::var_os("SLIDECAST_KEEP_TEST_OUTPUT") {
        write_scene(&Path::new(&keep).join(file), scene).unwrap();
    }
    let path = dir.join(file);
    let stats = write_scene(&path, scene).unwrap_or_else(|e| panic!("writing {file}: {e}"));
    (path, stats)
}

// ---------------------------------------------------------------------------------------------
// Read back with the gltf crate

fn node<'a>(doc: &'a gltf::Document, name: &str) -> gltf::Node<'a> {
    doc.nodes()
        .find(|n| n.name() == Some(name))
        .unwrap_or_else(|| panic!("no node {name:?}"))
}

#[test]
fn still_reads_back_with_axis_conversion_uvs_and_no_animation() {
    let dir = common::Dir::new();
    let scene = still_scene();
    for file in ["still.glb", "still.gltf"] {
        let (path, stats) = write(dir.path(), file, &scene);
        let (doc, buffers, images) = gltf::import(&path).unwrap();
        assert_eq!(
            doc.animations().count(),
            0,
            "{file}: a still has no animation"
        );
        assert_eq!(doc.nodes().count(), 4);
        let src = &scene.meshes[0];
        let n = node(&doc, &src.name);
        let prim = n.mesh().unwrap().primitives().next().unwrap();
        let reader = prim.reader(|b| Some(&buffers[b.index()]));
        let pos: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
        assert_eq!(pos.len(), src.positions.len());
        for (p, q) in pos.iter().zip(&src.positions) {
            // (x, y, z) -> (x, z, -y), exactly as f32
            assert_eq!(*p, [q.x as f32, q.z as f32, -q.y as f32]);
        }
        let uv: Vec<[f32; 2]> = reader.read_tex_coords(0).unwrap().into_f32().collect();
        for (a, b) in uv.iter().zip(src.uvs.as_ref().unwrap()) {
            assert_eq!(*a, [b.x as f32, b.y as f32]);
        }
        let nrm: Vec<[f32; 3]> = reader.read_normals().unwrap().collect();
        for (a, b) in nrm.iter().zip(&src.normals) {
            let d = (DVec3::from(a.map(f64::from)) - to_gltf(*b)).length();
            assert!(d < 1e-6, "normal differs by {d:e}");
        }
        let idx: Vec<u32> = reader.read_indices().unwrap().into_u32().collect();
        assert_eq!(idx.len(), src.triangles.len() * 3);
        assert!(matches!(
            reader.read_indices().unwrap(),
            gltf::mesh::util::ReadIndices::U16(_)
        ));
        assert!(reader.read_colors(0).is_some());
        // the texture's image decodes to the slide's size
        assert_eq!(images.len(), 1);
        assert_eq!((images[0].width, images[0].height), (IMAGE_W, IMAGE_H));
        let mat = prim.material();
        assert!(mat.unlit() && mat.double_sided());
        assert!(mat.pbr_metallic_roughness().base_color_texture().is_some());
        // extras, generator, extensions
        let extras: serde_json::Value =
            serde_json::from_str(n.extras().as_ref().unwrap().get()).unwrap();
        assert_eq!(extras["slidecast"]["triangles"], 96);
        assert!(
            doc.as_json()
                .asset
                .generator
                .as_deref()
                .unwrap()
                .starts_with("slidecast ")
        );
        let used: Vec<&str> = doc.extensions_used().collect();
        assert_eq!(used, vec!["KHR_lights_punctual", "KHR_materials_unlit"]);
        assert_eq!(doc.extensions_required().count(), 0);
        // the camera looks from its position at its target
        let eye = node(&doc, "eye");
        let (tr, rot, _) = eye.transform().decomposed();
        let c = camera();
        assert_eq!(tr, f32x3(to_gltf(c.position)));
        let q = DQuat::from_array(rot.map(f64::from));
        let f = to_gltf(c.target - c.position).normalize();
        let d = (q * DVec3::NEG_Z - f).length();
        assert!(d < 1e-6, "camera -Z off the view direction by {d:e}");
        let up = q * DVec3::Y;
        assert!(
            up.dot(DVec3::Y) > 0.0 && up.dot(f).abs() < 1e-6,
            "camera up {up}"
        );
        let cam = eye.camera().unwrap();
        let gltf::camera::Projection::Perspective(p) = cam.projection() else {
            panic!("not perspective")
        };
        assert!((p.yfov() as f64 - 40f64.to_radians()).abs() < 1e-6);
        // the spot aims at the slide centre
        let lamp = node(&doc, "projector:p1");
        let l = lamp.light().unwrap();
        let gltf::khr_lights_punctual::Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } = l.kind()
        else {
            panic!("not a spot")
        };
        assert!(inner_cone_angle < outer_cone_angle && (outer_cone_angle - 0.4).abs() < 1e-7);
        let (_, rot, _) = lamp.transform().decomposed();
        let q = DQuat::from_array(rot.map(f64::from));
        let f = to_gltf(light().aim - light().position).normalize();
        assert!((q * DVec3::NEG_Z - f).length() < 1e-6);
        // files and sizes
        let total: u64 = stats
            .files
            .iter()
            .map(|f| std::fs::metadata(f).unwrap().len())
            .sum();
        assert_eq!(stats.bytes, total);
        assert_eq!(
            stats.files.len(),
            if file.ends_with(".glb") { 1 } else { 3 }
        );
    }
}

#[test]
fn morph_weights_are_one_hot_at_keys_i_over_fps() {
    let dir = common::Dir::new();
    let n = 12;
    let scene = morph_scene(n);
    let (path, _) = write(dir.path(), "morph.glb", &scene);
    let (doc, buffers, _) = gltf::import(&path).unwrap();
    let src = &scene.meshes[0];
    let sheet = node(&doc, &src.name);
    let mesh = sheet.mesh().unwrap();
    // default weights show frame 0
    let w0 = mesh.weights().unwrap();
    assert_eq!(w0.len(), n);
    assert_eq!(w0[0], 1.0);
    assert!(w0[1..].iter().all(|w| *w == 0.0));
    let prim = mesh.primitives().next().unwrap();
    let reader = prim.reader(|b| Some(&buffers[b.index()]));
    let base: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let targets: Vec<Vec<[f32; 3]>> = reader
        .read_morph_targets()
        .map(|(p, _, _)| p.unwrap().collect())
        .collect();
    assert_eq!(targets.len(), n);
    for (k, (target, frame)) in targets.iter().zip(&src.morph_frames).enumerate() {
        for (v, ((b, d), want)) in base.iter().zip(target).zip(frame).enumerate() {
            let got = DVec3::new(
                (b[0] + d[0]) as f64,
                (b[1] + d[1]) as f64,
                (b[2] + d[2]) as f64,
            );
            let diff = (got - to_gltf(*want)).length();
            assert!(
                diff < 1e-6,
                "frame {k} vertex {v}: base + delta off by {diff:e}"
            );
        }
    }
    let extras: serde_json::Value =
        serde_json::from_str(mesh.extras().as_ref().unwrap().get()).unwrap();
    assert_eq!(extras["targetNames"][3], "frame 3");

    let anim = doc.animations().next().expect("an animation");
    assert_eq!(anim.name(), Some("bake"));
    let ch = anim
        .channels()
        .find(|c| c.target().node().index() == sheet.index())
        .unwrap();
    assert_eq!(
        ch.target().property(),
        gltf::animation::Property::MorphTargetWeights
    );
    assert_eq!(
        ch.sampler().interpolation(),
        gltf::animation::Interpolation::Linear
    );
    let r = ch.reader(|b| Some(&buffers[b.index()]));
    let times: Vec<f32> = r.read_inputs().unwrap().collect();
    assert_eq!(
        times,
        (0..n).map(|i| (i as f64 / FPS) as f32).collect::<Vec<_>>()
    );
    let gltf::animation::util::ReadOutputs::MorphTargetWeights(w) = r.read_outputs().unwrap()
    else {
        panic!("not weights")
    };
    let w: Vec<f32> = w.into_f32().collect();
    assert_eq!(w.len(), n * n);
    for (i, key) in w.chunks(n).enumerate() {
        for (j, &x) in key.iter().enumerate() {
            assert_eq!(x, if i == j { 1.0 } else { 0.0 }, "key {i} weight {j}");
        }
    }
}

#[test]
fn flipbook_visibility_is_step_scale() {
    let dir = common::Dir::new();
    let n = 5;
    let (path, _) = write(dir.path(), "flip.gltf", &flipbook_scene(n));
    let (doc, buffers, _) = gltf::import(&path).unwrap();
    let anim = doc.animations().next().unwrap();
    for k in 0..n {
        let nd = node(&doc, &flip_name(k));
        let (_, _, s) = nd.transform().decomposed();
        assert_eq!(
            s,
            if k == 0 { [1.0; 3] } else { [0.0; 3] },
            "static scale shows frame 0"
        );
        let ch = anim
            .channels()
            .find(|c| c.target().node().index() == nd.index())
            .unwrap();
        assert_eq!(ch.target().property(), gltf::animation::Property::Scale);
        assert_eq!(
            ch.sampler().interpolation(),
            gltf::animation::Interpolation::Step
        );
        let r = ch.reader(|b| Some(&buffers[b.index()]));
        let times: Vec<f32> = r.read_inputs().unwrap().collect();
        let gltf::animation::util::ReadOutputs::Scales(s) = r.read_outputs().unwrap() else {
            panic!()
        };
        let s: Vec<[f32; 3]> = s.collect();
        // visible exactly from t(k) until t(k + 1); each STEP key is the largest f32 not
        // after its frame time, so a viewer at exactly t(k) shows frame k
        for (time, scale) in times.iter().zip(&s) {
            let frame = (0..=n).find(|&j| step_key(t(j)) == *time);
            let frame = frame.unwrap_or_else(|| panic!("node {k}: key {time} is no frame's"));
            assert!(f64::from(*time) <= t(frame) && f64::from(time.next_up()) > t(frame));
            let visible = frame == k;
            assert_eq!(
                *scale,
                if visible { [1.0; 3] } else { [0.0; 3] },
                "node {k} at {time}"
            );
        }
    }
}

#[test]
fn camera_and_lamp_tracks_look_at_their_targets() {
    let dir = common::Dir::new();
    let n = 40;
    let (path, _) = write(dir.path(), "tracks.glb", &track_scene(n));
    let (doc, buffers, _) = gltf::import(&path).unwrap();
    let anim = doc.animations().next().unwrap();
    for (name, at) in [
        ("eye", eye_at as fn(usize) -> DVec3),
        ("projector:p1", lamp_at),
    ] {
        let nd = node(&doc, name);
        let mut prev: Option<DQuat> = None;
        let mut saw = 0;
        for ch in anim
            .channels()
            .filter(|c| c.target().node().index() == nd.index())
        {
            let r = ch.reader(|b| Some(&buffers[b.index()]));
            let times: Vec<f32> = r.read_inputs().unwrap().collect();
            assert_eq!(times, (0..n).map(|i| t(i) as f32).collect::<Vec<_>>());
            match r.read_outputs().unwrap() {
                gltf::animation::util::ReadOutputs::Translations(tr) => {
                    for (i, p) in tr.enumerate() {
                        assert_eq!(p, f32x3(to_gltf(at(i))));
                    }
                    saw += 1;
                }
                gltf::animation::util::ReadOutputs::Rotations(rot) => {
                    for (i, q) in rot.into_f32().enumerate() {
                        let q = DQuat::from_array(q.map(f64::from));
                        let f = to_gltf(-at(i)).normalize();
                        let d = (q * DVec3::NEG_Z - f).length();
                        assert!(d < 1e-6, "{name} key {i}: -Z off by {d:e}");
                        if let Some(p) = prev {
                            assert!(
                                p.dot(q) >= 0.0,
                                "{name} key {i}: quaternion flips hemisphere"
                            );
                        }
                        prev = Some(q);
                    }
                    saw += 1;
                }
                _ => panic!("unexpected channel"),
            }
        }
        assert_eq!(saw, 2, "{name}: translation and rotation");
    }
}

// ---------------------------------------------------------------------------------------------
// External checks: glTF-Validator and Blender

/// Validates `path` and requires 0 errors, 0 warnings and 0 infos.
fn validate_strict(v: &common::tools::Validator, path: &Path) {
    let r = v.validate(path);
    r.assert_clean(&path.display().to_string());
    assert_eq!(
        r.infos,
        0,
        "{}: infos:\n{}",
        path.display(),
        r.lines(2).join("\n")
    );
}

/// Blender maps key time t to frame t * fps (its scene's fps); frames of our keys i / FPS.
fn blender_frame(report: &common::tools::BlenderReport, i: usize) -> f64 {
    t(i) * report.fps
}

fn close3(a: [f64; 3], b: DVec3, tol: f64, what: &str) {
    let d = (DVec3::from(a) - b).length();
    assert!(d <= tol, "{what}: {a:?} vs {b}: off by {d:e}");
}

#[test]
fn external_still_scene_validates_and_imports() {
    let dir = common::Dir::new();
    let scene = still_scene();
    let (glb, _) = write(dir.path(), "still.glb", &scene);
    let (gltf_path, _) = write(dir.path(), "still scene.gltf", &scene); // a space in the URIs
    if let Some(v) = common::tools::require_validator() {
        validate_strict(&v, &glb);
        validate_strict(&v, &gltf_path);
    }
    let Some(b) = common::tools::require_blender() else {
        return;
    };
    for path in [&glb, &gltf_path] {
        let r = b.import_report(path);
        let sheet = r.object("projection:p1:sheet");
        assert_eq!(sheet.kind, "MESH");
        assert_eq!(sheet.vertices, scene.meshes[0].positions.len());
        assert_eq!(sheet.faces, scene.meshes[0].triangles.len());
        assert_eq!(sheet.uv_layers.len(), 1, "UV layer");
        assert!(!sheet.color_attributes.is_empty(), "COLOR_0 imported");
        assert_eq!(sheet.shape_keys, 0);
        assert!(sheet.action_frames.is_none());
        let surface = r.object("surface:sheet");
        assert!(surface.uv_layers.is_empty());
        let eye = r.object("eye");
        assert_eq!(eye.kind, "CAMERA");
        // Blender is Z up like slidecast: the importer undoes our axis conversion
        close3(eye.location, camera().position, 1e-5, "eye location");
        close3(
            eye.forward,
            (camera().target - camera().position).normalize(),
            1e-5,
            "eye forward",
        );
        assert!((eye.camera_angle_y_deg.unwrap() - 40.0).abs() < 1e-3);
        let lamp = r.object("projector:p1");
        assert_eq!(lamp.light_type.as_deref(), Some("SPOT"));
        close3(
            lamp.forward,
            (light().aim - light().position).normalize(),
            1e-5,
            "lamp forward",
        );
        assert!(
            r.images.iter().any(|i| i.size == [IMAGE_W, IMAGE_H]),
            "image: {:?}",
            r.images
        );
        assert!(
            r.actions.is_empty(),
            "a still makes no actions: {:?}",
            r.actions
        );
    }
}

#[test]
fn external_morph_scene_imports_as_shape_keys_with_an_action() {
    let dir = common::Dir::new();
    let n = 12;
    let (glb, _) = write(dir.path(), "morph.glb", &morph_scene(n));
    if let Some(v) = common::tools::require_validator() {
        validate_strict(&v, &glb);
    }
    let Some(b) = common::tools::require_blender() else {
        return;
    };
    let r = b.import_report(&glb);
    let sheet = r.object("projection:p1:sheet");
    assert_eq!(sheet.shape_keys, n + 1, "basis + one per frame");
    assert_eq!(sheet.shape_key_names[1], "frame 0");
    let frames = sheet.shape_key_action_frames.expect("shape key action");
    let (first, last) = (blender_frame(&r, 0), blender_frame(&r, n - 1));
    assert!(
        (frames[0] - first).abs() < 1e-3 && (frames[1] - last).abs() < 1e-3,
        "frames {frames:?}, want {first}..{last}"
    );
    // one-hot at every key (fps 24 = FPS: key i lands on a whole frame)
    let s = sheet.samples.as_ref().expect("samples");
    for i in 0..n {
        let f = blender_frame(&r, i).round() as i64;
        let at = s.frames.iter().position(|&x| x == f).unwrap();
        let values = &s.shape_key_values[at];
        for (j, &w) in values.iter().enumerate() {
            let want = if i == j { 1.0 } else { 0.0 };
            assert!(
                (w - want).abs() < 1e-5,
                "frame {f}: shape key {j} is {w}, want {want}"
            );
        }
    }
}

#[test]
fn external_flipbook_imports_with_scale_actions() {
    let dir = common::Dir::new();
    let n = 5;
    let (path, _) = write(dir.path(), "flip.glb", &flipbook_scene(n));
    if let Some(v) = common::tools::require_validator() {
        validate_strict(&v, &path);
    }
    let Some(b) = common::tools::require_blender() else {
        return;
    };
    let r = b.import_report(&path);
    for k in 0..n {
        let o = r.object(&flip_name(k));
        let frames = o.action_frames.expect("scale action");
        let first = blender_frame(&r, 0); // every node but the first has a hidden key at 0
        let last = blender_frame(&r, (k + 1).min(n - 1));
        assert!(
            (frames[0] - first).abs() < 1e-3 && (frames[1] - last).abs() < 1e-3,
            "node {k}: frames {frames:?}"
        );
        let s = o.samples.as_ref().expect("samples");
        for (f, scale) in s.frames.iter().zip(&s.scale_x) {
            let visible = *f == blender_frame(&r, k).round() as i64;
            assert_eq!(
                *scale > 0.5,
                visible,
                "node {k} at frame {f}: scale {scale}"
            );
        }
    }
}

#[test]
fn external_tracks_import_as_object_actions() {
    let dir = common::Dir::new();
    let n = 40;
    let (path, _) = write(dir.path(), "tracks.gltf", &track_scene(n));
    if let Some(v) = common::tools::require_validator() {
        validate_strict(&v, &path);
    }
    let Some(b) = common::tools::require_blender() else {
        return;
    };
    let r = b.import_report(&path);
    for (name, at) in [
        ("eye", eye_at as fn(usize) -> DVec3),
        ("projector:p1", lamp_at),
    ] {
        let o = r.object(name);
        let frames = o.action_frames.expect("action");
        assert!(
            (frames[0] - blender_frame(&r, 0)).abs() < 1e-3
                && (frames[1] - blender_frame(&r, n - 1)).abs() < 1e-3
        );
        let s = o.samples.as_ref().expect("samples");
        for i in 0..n {
            let f = blender_frame(&r, i).round() as i64;
            let at_f = s.frames.iter().position(|&x| x == f).unwrap();
            close3(
                s.location[at_f],
                at(i),
                1e-4,
                &format!("{name} location at frame {f}"),
            );
            close3(
                s.forward[at_f],
                (-at(i)).normalize(),
                1e-4,
                &format!("{name} forward at frame {f}"),
            );
        }
    }
}

#[test]
fn external_edge_cases_validate() {
    let dir = common::Dir::new();
    // A camera only: no buffer at all.
    let (only_eye, _) = write(
        dir.path(),
        "eye.glb",
        &ExportScene {
            camera: Some(camera()),
            ..Default::default()
        },
    );
    // More than 65535 vertices: u32 indices; and a JPEG slide beside a .gltf.
    let mut big = still_scene();
    big.meshes = vec![grid(
        "projection:p1:sheet",
        300,
        240,
        ExportMaterial::Textured { image: 0 },
        |x, y| wave(x, y, 1),
    )];
    let mut jpeg = Vec::new();
    image::DynamicImage::ImageRgb8(image::RgbImage::from_pixel(
        IMAGE_W,
        IMAGE_H,
        image::Rgb([200, 100, 50]),
    ))
    .write_to(
        &mut std::io::Cursor::new(&mut jpeg),
        image::ImageFormat::Jpeg,
    )
    .unwrap();
    big.images = vec![ExportImage {
        name: "slide: sky".into(),
        encoded: jpeg,
        mime: "image/jpeg",
        width: IMAGE_W,
        height: IMAGE_H,
    }];
    let (big_path, stats) = write(dir.path(), "big.gltf", &big);
    assert!(
        stats.files.iter().any(|f| {
            // `<stem>_<image>.<content tag>.jpg` (files.rs, resource_name)
            let name = f.file_name().unwrap().to_string_lossy();
            name.starts_with("big_slide__sky.") && name.ends_with(".jpg")
        }),
        "{:?}",
        stats.files
    );
    // The longest morph clip the design allows in one mesh: 200 frames.
    let (long_morph, _) = write(dir.path(), "long.glb", &morph_scene(200));
    let (doc, _, _) = gltf::import(&big_path).unwrap();
    let prim = doc.meshes().next().unwrap().primitives().next().unwrap();
    assert_eq!(
        prim.indices().unwrap().data_type(),
        gltf::accessor::DataType::U32
    );
    let Some(v) = common::tools::require_validator() else {
        return;
    };
    for p in [&only_eye, &big_path, &long_morph] {
        validate_strict(&v, p);
    }
    let Some(b) = common::tools::require_blender() else {
        return;
    };
    let r = b.import_report(&long_morph);
    let sheet = r.object("projection:p1:sheet");
    assert_eq!(sheet.shape_keys, 201);
    let frames = sheet.shape_key_action_frames.unwrap();
    assert!(
        (frames[1] - blender_frame(&r, 199)).abs() < 1e-3,
        "{frames:?}"
    );
}

#[test]
fn external_checks_reject_a_broken_file() {
    // The harness must not be vacuous: a GLB cut in half is an error for both tools.
    let dir = common::Dir::new();
    let (path, _) = write(dir.path(), "whole.glb", &still_scene());
    let bytes = std::fs::read(&path).unwrap();
    let broken = dir.path().join("broken.glb");
    std::fs::write(&broken, &bytes[..bytes.len() / 2]).unwrap();
    if let Some(v) = common::tools::require_validator() {
        let r = v.validate(&broken);
        assert!(
            r.errors > 0,
            "validator found no error in a truncated GLB: {r:?}"
        );
    }
    let Some(b) = common::tools::require_blender() else {
        return;
    };
    assert!(
        b.try_import_report(&broken).is_err(),
        "Blender imported a truncated GLB"
    );
}
