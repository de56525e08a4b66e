//! Animated textures end to end (issue 10's animation part): the real binary bakes a
//! `[[texture]]` whose lamp (or surface) moves. Each frame's image is the still bake of that
//! frame's pose, bit for bit; frames whose inputs repeat the previous frame's are not baked
//! again; the texture nodes are a flipbook that shares one set of vertex accessors (and the
//! moving surface's morph targets), shown frame by frame by STEP keys at exactly `i / fps`; the
//! PNG sequence `<stem>.<surface>.<frame>.png` lies beside the glTF; a clip whose frames would
//! not fit the memory budget is refused before any work.

mod common;

use std::path::{Path, PathBuf};

use gltf::animation::util::ReadOutputs;
use gltf::mesh::Semantic;

/// `scenes/texture_anim.toml` (the lamp travels over frames 0..2 and rests over 3..5), with
/// `replace` pairs applied.
fn anim_scene(dir: &common::Dir, name: &str, replace: &[(&str, &str)]) -> PathBuf {
    let mut text = std::fs::read_to_string(common::sample("texture_anim.toml")).unwrap();
    for (from, to) in replace {
        assert!(text.contains(from), "{from:?} not in the scene");
        text = text.replace(from, to);
    }
    dir.write(name, text)
}

/// The lamp and its slide travel over all six frames (each pair replaces every occurrence).
const TRAVELS: [(&str, &str); 1] = [("min(t, 1/3)", "t")];

/// Bakes `scene` to `out` in `dir`; the report (stdout).
fn bake(dir: &common::Dir, scene: &Path, out: &str) -> String {
    let o = dir.slidecast(["bake", scene.to_str().unwrap(), "-o", out]);
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(o.status.success(), "{stderr}");
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The `texture:<surface>` nodes of a document, by name.
fn texture_nodes<'a>(doc: &'a gltf::Document, surface: &str) -> Vec<gltf::Node<'a>> {
    let prefix = format!("texture:{surface}");
    let mut nodes: Vec<gltf::Node> = doc
        .nodes()
        .filter(|n| n.name().is_some_and(|s| s.starts_with(&prefix)))
        .collect();
    nodes.sort_by_key(|n| {
        n.name()
            .and_then(|s| s.rsplit('/').next())
            .and_then(|f| f.parse::<usize>().ok())
            .unwrap_or(0)
    });
    nodes
}

/// The embedded PNG a node's material shows.
fn node_png(node: &gltf::Node, buffers: &[gltf::buffer::Data]) -> Vec<u8> {
    let prim = node.mesh().unwrap().primitives().next().unwrap();
    let image = prim
        .material()
        .pbr_metallic_roughness()
        .base_color_texture()
        .expect("a base colour texture")
        .texture()
        .source();
    let gltf::image::Source::View { view, .. } = image.source() else {
        panic!("not embedded")
    };
    let b = &buffers[view.buffer().index()];
    b[view.offset()..view.offset() + view.length()].to_vec()
}

/// Whether `node` is shown at time `t` (seconds, f64) by its STEP scale keys: the last key at
/// or before `t` (key times are f32, compared in f64 as a viewer does); no keys: always.
fn shown_at(
    doc: &gltf::Document,
    buffers: &[gltf::buffer::Data],
    node: &gltf::Node,
    t: f64,
) -> bool {
    for anim in doc.animations() {
        for ch in anim.channels() {
            if ch.target().node().index() != node.index()
                || ch.target().property() != gltf::animation::Property::Scale
            {
                continue;
            }
            assert_eq!(
                ch.sampler().interpolation(),
                gltf::animation::Interpolation::Step
            );
            let r = ch.reader(|b| Some(&buffers[b.index()]));
            let times: Vec<f32> = r.read_inputs().unwrap().collect();
            let Some(ReadOutputs::Scales(scales)) = r.read_outputs() else {
                panic!("scale keys expected")
            };
            let scales: Vec<[f32; 3]> = scales.collect();
            let k = times
                .iter()
                .rposition(|&k| f64::from(k) <= t)
                .expect("a key at or before t");
            return scales[k][0] > 0.0;
        }
    }
    node.transform().decomposed().2[0] > 0.0
}

/// The PNG sequence `<stem>.<surface>.<frame>.png` in `dir`, frames `0..n`.
fn sequence(dir: &common::Dir, stem: &str, surface: &str, n: usize) -> Vec<Vec<u8>> {
    (0..n)
        .map(|i| {
            let p = dir.join(format!("out/{stem}.{surface}.{i:04}.png"));
            std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        })
        .collect()
}

#[test]
fn a_travelling_lamp_is_a_flipbook_of_images_over_one_vertex_set() {
    let dir = common::Dir::new();
    let scene = anim_scene(&dir, "travel.toml", &TRAVELS);
    let stderr = bake(&dir, &scene, "out/t.glb");
    assert!(
        stderr.contains("texture:sheet over 6 frames as flipbook (6 baked, 0 reused"),
        "{stderr}"
    );
    if let Some(v) = common::tools::require_validator() {
        v.validate(&dir.join("out/t.glb")).assert_clean("travel");
    }
    let pngs = sequence(&dir, "t", "sheet", 6);
    assert!(
        !dir.join("out/t.sheet.png").exists() && !dir.join("out/t.sheet.0006.png").exists(),
        "a sequence of six frames only"
    );
    let (doc, buffers, _) = gltf::import(dir.join("out/t.glb")).unwrap();
    let nodes = texture_nodes(&doc, "sheet");
    let names: Vec<&str> = nodes.iter().filter_map(|n| n.name()).collect();
    let want: Vec<String> = (0..6).map(|i| format!("texture:sheet/{i}")).collect();
    assert_eq!(names, want);
    // one vertex set: every attribute and the indices are the same accessors
    let accessors = |n: &gltf::Node| {
        let p = n.mesh().unwrap().primitives().next().unwrap();
        let a = [
            Semantic::Positions,
            Semantic::Normals,
            Semantic::TexCoords(0),
        ]
        .map(|s| p.get(&s).expect("attribute").index());
        (a, p.indices().unwrap().index())
    };
    assert!(nodes.iter().all(|n| accessors(n) == accessors(&nodes[0])));
    assert_eq!(doc.accessors().filter(|a| a.count() > 6).count(), 4);
    // node i shows frame i's PNG, and only node i is shown at exactly i / fps
    let fps = 6.0;
    for (i, node) in nodes.iter().enumerate() {
        assert_eq!(node_png(node, &buffers), pngs[i], "frame {i}'s image");
    }
    for i in 0..6 {
        let shown: Vec<usize> = (0..6)
            .filter(|&k| shown_at(&doc, &buffers, &nodes[k], i as f64 / fps))
            .collect();
        assert_eq!(shown, [i], "at t = {i} / {fps}");
    }
    // a moving lamp lights a different part of the sheet in every frame
    for i in 1..6 {
        assert_ne!(pngs[i], pngs[i - 1], "frame {i}");
    }
}

#[test]
fn each_frame_is_the_still_bake_of_its_pose_and_resting_frames_are_not_baked_again() {
    let dir = common::Dir::new();
    let scene = anim_scene(&dir, "rest.toml", &[]);
    let stderr = bake(&dir, &scene, "out/r.glb");
    assert!(
        stderr.contains("over 6 frames as flipbook (3 baked, 3 reused with unchanged inputs"),
        "{stderr}"
    );
    let pngs = sequence(&dir, "r", "sheet", 6);
    let (doc, buffers, _) = gltf::import(dir.join("out/r.glb")).unwrap();
    assert_eq!(doc.images().count(), 3, "frames 2..5 share one image");
    let nodes = texture_nodes(&doc, "sheet");
    let names: Vec<&str> = nodes.iter().filter_map(|n| n.name()).collect();
    assert_eq!(
        names,
        ["texture:sheet/0", "texture:sheet/1", "texture:sheet/2"]
    );
    for (i, png) in pngs.iter().enumerate() {
        let run = i.min(2);
        assert_eq!(node_png(&nodes[run], &buffers), *png, "frame {i}");
        let shown: Vec<usize> = (0..3)
            .filter(|&k| shown_at(&doc, &buffers, &nodes[k], i as f64 / 6.0))
            .collect();
        assert_eq!(shown, [run], "at t = {i} / 6");
    }
    // each frame: a still scene with the lamp and slide where that frame has them
    let parsed = slidecast::scene::load_scene(&scene).unwrap();
    for (i, png) in pngs.iter().enumerate() {
        let pose = parsed.pose(i as u32).unwrap();
        let lamp = format!("{:?}", pose.projectors[0].light.x);
        let centre = format!("{:?}", pose.projectors[0].frame.center.x);
        let still = anim_scene(
            &dir,
            &format!("still{i}.toml"),
            &[
                ("frames = 6", "frames = 1"),
                (
                    "[\"-1.5 + 9 * min(t, 1/3)\", -6.05",
                    &format!("[{centre}, -6.05"),
                ),
                ("[\"-1.5 + 9 * min(t, 1/3)\", -11", &format!("[{lamp}, -11")),
            ],
        );
        let out = format!("out/still{i}.glb");
        let stderr = bake(&dir, &still, &out);
        assert!(!stderr.contains("frames"), "a still: {stderr}");
        let want = std::fs::read(dir.join(format!("out/still{i}.sheet.png"))).unwrap();
        assert!(want == *png, "frame {i} differs from its still bake");
    }
}

#[test]
fn a_moving_surface_keeps_its_morph_targets_under_the_texture_flipbook() {
    let dir = common::Dir::new();
    let scene = anim_scene(
        &dir,
        "lift.toml",
        &[(
            "resolution = [8, 6]",
            "resolution = [8, 6]\ntransform = { translate = [0, 0, \"2 * t\"] }",
        )],
    );
    let stderr = bake(&dir, &scene, "out/m.glb");
    // the lamp rests after frame 2, but the sheet keeps rising: every frame is baked
    assert!(stderr.contains("(6 baked, 0 reused"), "{stderr}");
    if let Some(v) = common::tools::require_validator() {
        v.validate(&dir.join("out/m.glb")).assert_clean("lift");
    }
    let (doc, buffers, _) = gltf::import(dir.join("out/m.glb")).unwrap();
    let nodes = texture_nodes(&doc, "sheet");
    assert_eq!(nodes.len(), 6);
    let targets = |n: &gltf::Node| -> Vec<usize> {
        let p = n.mesh().unwrap().primitives().next().unwrap();
        let mut t = vec![p.get(&Semantic::Positions).unwrap().index()];
        t.extend(p.morph_targets().map(|m| m.positions().unwrap().index()));
        t
    };
    assert_eq!(
        targets(&nodes[0]).len(),
        7,
        "the base and six morph targets"
    );
    assert!(nodes.iter().all(|n| targets(n) == targets(&nodes[0])));
    // each node's weights are keyed over the whole clip; frame i's node is shown at i / fps
    let weights = doc
        .animations()
        .flat_map(|a| a.channels().collect::<Vec<_>>())
        .filter(|c| c.target().property() == gltf::animation::Property::MorphTargetWeights)
        .count();
    assert_eq!(weights, 6);
    for i in 0..6 {
        let shown: Vec<usize> = (0..6)
            .filter(|&k| shown_at(&doc, &buffers, &nodes[k], i as f64 / 6.0))
            .collect();
        assert_eq!(shown, [i]);
    }
    // frame 5's morph target is the sheet raised by 2 * 5/6 (glTF Y up; the node is written
    // around its centre: translation + base + delta)
    let ty = nodes[0].transform().decomposed().0[1];
    let p = nodes[0].mesh().unwrap().primitives().next().unwrap();
    let r = p.reader(|b| Some(&buffers[b.index()]));
    let base: Vec<[f32; 3]> = r.read_positions().unwrap().collect();
    let (delta, _, _) = r.read_morph_targets().nth(5).unwrap();
    let delta: Vec<[f32; 3]> = delta.unwrap().collect();
    for (b, d) in base.iter().zip(&delta) {
        assert!(
            (ty + b[1] + d[1] - 2.0 * 5.0 / 6.0).abs() < 1e-5,
            "{b:?} + {d:?}"
        );
    }
}

#[test]
fn a_clip_of_textures_beyond_the_budget_is_refused_naming_output_frames() {
    let dir = common::Dir::new();
    let scene = anim_scene(
        &dir,
        "long.toml",
        &[
            ("frames = 6", "frames = 2400"),
            ("size = [160, 120]", "size = [4096, 4096]"),
        ],
    );
    let started = std::time::Instant::now();
    let o = dir.slidecast([
        "bake",
        scene.to_str().unwrap(),
        "-o",
        "out/l.glb",
        "--max-memory",
        "8G",
    ]);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("long.toml:") && stderr.contains("`output.frames`"),
        "{stderr}"
    );
    assert!(
        stderr.contains("2400 frames of 4096x4096 texels as PNG"),
        "{stderr}"
    );
    assert!(
        started.elapsed().as_secs_f64() < 5.0,
        "refused before any work"
    );
    assert!(!dir.join("out").exists());
    // the same clip with a still lamp is one texture: within the budget's terms for frames
    let still = anim_scene(
        &dir,
        "long_still.toml",
        &[
            ("frames = 6", "frames = 2400"),
            ("size = [160, 120]", "size = [64, 48]"),
            ("\"-1.5 + 9 * min(t, 1/3)\"", "-1.5"),
        ],
    );
    let stderr = bake(&dir, &still, "out/s.glb");
    assert!(
        stderr.contains("wrote") && dir.join("out/s.sheet.png").exists(),
        "{stderr}"
    );
}

#[test]
fn three_js_shows_the_texture_flipbook_frame_by_frame() {
    let Some(three) = common::tools::require_threejs() else {
        return;
    };
    let dir = common::Dir::new();
    let scene = anim_scene(&dir, "travel.toml", &TRAVELS);
    bake(&dir, &scene, "out/t.glb");
    let report = three.probe(&[common::tools::ThreeJsFile {
        path: dir.join("out/t.glb"),
        fps: 6.0,
        frames: 6,
    }]);
    let r = &report.files[0];
    assert_eq!(r.frames.len(), 6);
    for (i, f) in r.frames.iter().enumerate() {
        let shown: Vec<&String> = f
            .visible
            .iter()
            .filter(|n| n.starts_with("texture:sheet"))
            .collect();
        assert_eq!(
            shown,
            [&format!("texture:sheet/{i}")],
            "three.js at {i} / 6"
        );
    }
}
