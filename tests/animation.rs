//! Animated bakes through the real binary, read back: morph targets whose every frame has the
//! exact UVs of its positions at that frame's time, keys exactly at i / fps, one-hot weights,
//! camera and lamp tracks; a still scene has no animation at all.

mod common;

use std::path::Path;

use glam::DVec3;
use gltf::animation::util::ReadOutputs;

fn bake(scene: &Path, out: &Path) {
    let o = common::slidecast([
        "bake".as_ref(),
        scene.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// glTF (x, y, z) back to slidecast's Z up.
fn z_up(p: [f32; 3]) -> DVec3 {
    DVec3::new(p[0] as f64, -(p[2] as f64), p[1] as f64)
}

#[test]
fn morph_targets_carry_every_frame_with_exact_uvs() {
    let scene_path = common::sample("wave.toml");
    let dir = common::Dir::new();
    let out = dir.path().join("wave.glb");
    bake(&scene_path, &out);
    let scene = slidecast::scene::load_scene(&scene_path).unwrap();
    let (n, fps) = (scene.output.frames as usize, scene.output.fps);

    let (doc, buffers, _) = gltf::import(&out).unwrap();
    let get = |b: gltf::Buffer| Some(&buffers[b.index()][..]);
    let node = doc
        .nodes()
        .find(|n| n.name() == Some("projection:lamp:sheet"))
        .expect("morph node");
    let mesh = node.mesh().unwrap();
    let prim = mesh.primitives().next().unwrap();
    let reader = prim.reader(get);
    // POSITION holds offsets from the node's translation (scene-format.md, "What the glTF holds")
    let (t, _, _) = node.transform().decomposed();
    let base: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let uvs: Vec<[f32; 2]> = reader.read_tex_coords(0).unwrap().into_f32().collect();
    let targets: Vec<Vec<[f32; 3]>> = reader
        .read_morph_targets()
        .map(|(p, _, _)| p.unwrap().collect())
        .collect();
    assert_eq!(targets.len(), n, "one morph target per frame");

    let anim = doc
        .animations()
        .find(|a| a.name() == Some("bake"))
        .expect("animation `bake`");
    let mut saw_weights = false;
    let mut tracked = Vec::new();
    for channel in anim.channels() {
        let r = channel.reader(get);
        let times: Vec<f32> = r.read_inputs().unwrap().collect();
        for (i, t) in times.iter().enumerate() {
            assert_eq!(*t, (i as f64 / fps) as f32, "key {i} is not at i / fps");
        }
        tracked.push(channel.target().node().name().unwrap_or("").to_string());
        if let Some(ReadOutputs::MorphTargetWeights(w)) = r.read_outputs() {
            let w: Vec<f32> = w.into_f32().collect();
            assert_eq!(w.len(), n * n);
            for i in 0..n {
                for j in 0..n {
                    assert_eq!(
                        w[i * n + j],
                        if i == j { 1.0 } else { 0.0 },
                        "weights at key {i} are not one-hot"
                    );
                }
            }
            saw_weights = true;
        }
    }
    assert!(saw_weights, "no weights channel");
    assert!(
        tracked.iter().any(|t| t == "eye"),
        "the circling eye has no track: {tracked:?}"
    );

    for (f, target) in targets.iter().enumerate() {
        let pose = scene.pose(f as u32).unwrap();
        let proj = &pose.projectors[0];
        let mut worst: f64 = 0.0;
        for ((b, d), uv) in base.iter().zip(target).zip(&uvs) {
            let o = [b[0] + d[0], b[1] + d[1], b[2] + d[2]];
            let p = z_up(t) + z_up(o);
            let exact = proj.frame.project(proj.light, p).unwrap().0;
            worst = worst.max((exact - glam::DVec2::new(uv[0] as f64, uv[1] as f64)).length());
        }
        // f32 positions: the exact UV of the written point agrees to f32 rounding.
        assert!(
            worst < 2e-5,
            "frame {f}: the written UVs are {worst:e} off the exact projection at t = {}",
            pose.t
        );
    }
    if let Some(v) = common::tools::require_validator() {
        v.validate(&out).assert_clean("wave.glb");
    }
    if let Some(b) = common::tools::require_blender() {
        let r = b.import_report(&out);
        let o = r.object("projection:lamp:sheet");
        assert_eq!(
            o.shape_keys,
            n + 1,
            "Blender shape keys (basis + one per frame)"
        );
        let frames = o.shape_key_action_frames.expect("shape key action");
        assert_eq!(
            frames,
            [0.0, (n - 1) as f64],
            "shape key action over the whole clip"
        );
        assert!(
            r.object("eye").action_frames.is_some(),
            "the eye has no action in Blender"
        );
    }
}

#[test]
fn a_still_scene_writes_no_animation() {
    let dir = common::Dir::new();
    let out = dir.join("plane.glb");
    bake(&common::sample("plane.toml"), &out);
    let (doc, _, _) = gltf::import(&out).unwrap();
    assert_eq!(doc.animations().count(), 0);
    let json: serde_json::Value = serde_json::from_slice(
        &gltf::Glb::from_slice(&std::fs::read(&out).unwrap())
            .unwrap()
            .json,
    )
    .unwrap();
    assert!(
        json.get("animations").is_none(),
        "a still scene has an animations array"
    );
}

#[test]
fn an_expression_that_breaks_at_a_later_frame_names_the_frame() {
    let dir = common::Dir::new();
    let text = std::fs::read_to_string(common::sample("wave.toml"))
        .unwrap()
        .replace("rotation = \"12*t\"", "rotation = \"12*t + sqrt(0.2 - t)\"");
    let path = dir.write("bad.toml", text);
    let o = common::slidecast([
        "bake".as_ref(),
        path.as_os_str(),
        "-o".as_ref(),
        dir.join("x.glb").as_os_str(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    // sqrt(0.2 - t) is NaN from frame 5 (t = 5/24 > 0.2) on
    assert!(
        err.contains("slide[0].rotation") && err.contains("frame 5") && err.contains("bad.toml:"),
        "{err}"
    );
    assert!(!dir.path().join("x.glb").exists());
}

#[test]
fn a_moving_lamp_over_a_shadow_casting_hump_is_a_flipbook_shown_one_frame_at_a_time() {
    // The surface method re-triangulates every frame (the shadow moves with the lamp), so the
    // triangles change and each frame becomes its own node, switched by STEP scale.
    let text = std::fs::read_to_string(common::sample("hump.toml"))
        .unwrap()
        .replace("light = [0, -11, 10]", "light = [\"0.5*t\", -11, 10]")
        .replacen("[eye]", "[output]\nframes = 4\nfps = 24\n\n[eye]", 1);
    let dir = common::Dir::new();
    let (scene, out) = (dir.write("hump_anim.toml", text), dir.join("hump_anim.glb"));
    bake(&scene, &out);
    let (doc, buffers, _) = gltf::import(&out).unwrap();
    let get = |b: gltf::Buffer| Some(&buffers[b.index()][..]);
    let anim = doc.animations().next().expect("an animation");
    for f in 0..4 {
        let name = format!("projection:lamp:hill/{f}");
        let node = doc
            .nodes()
            .find(|n| n.name() == Some(name.as_str()))
            .unwrap_or_else(|| panic!("no node {name}"));
        let channel = anim
            .channels()
            .find(|c| {
                c.target().node().index() == node.index()
                    && c.target().property() == gltf::animation::Property::Scale
            })
            .unwrap_or_else(|| panic!("{name}: no scale channel"));
        assert_eq!(
            channel.sampler().interpolation(),
            gltf::animation::Interpolation::Step
        );
        let r = channel.reader(get);
        let times: Vec<f32> = r.read_inputs().unwrap().collect();
        let scales: Vec<[f32; 3]> = match r.read_outputs().unwrap() {
            ReadOutputs::Scales(s) => s.collect(),
            _ => unreachable!(),
        };
        // the scale in force at each frame's time (STEP: the last key at or before it)
        for g in 0..4 {
            let t = (g as f64 / 24.0) as f32;
            let k = times.iter().rposition(|k| *k <= t).unwrap_or(0);
            let shown = scales[k][0] == 1.0;
            assert_eq!(shown, f == g, "{name} at frame {g}: scale {:?}", scales[k]);
        }
    }
    if let Some(v) = common::tools::require_validator() {
        v.validate(&out).assert_clean("hump_anim.glb");
    }
    if let Some(b) = common::tools::require_blender() {
        // Blender makes one object per flipbook node, each with an action whose constant
        // (STEP) scale keys show it at its own frame only (Blender frame i = t * 24 = frame i).
        let r = b.import_report(&out);
        for f in 0..4 {
            let name = format!("projection:lamp:hill/{f}");
            let o = r.object(&name);
            assert!(o.action_frames.is_some(), "{name}: no action in Blender");
            let s = o.samples.as_ref().expect("sampled frames");
            for g in 0..4i64 {
                let k = s
                    .frames
                    .iter()
                    .position(|x| *x == g)
                    .expect("frame sampled");
                let shown = s.scale_x[k] > 0.5;
                assert_eq!(
                    shown,
                    g == f as i64,
                    "{name} in Blender at frame {g}: scale {}",
                    s.scale_x[k]
                );
            }
        }
    }
}

#[test]
fn frames_1_bakes_the_first_frame_of_the_demo_as_a_still() {
    let dir = common::Dir::new();
    let still = dir.join("still.glb");
    let run = |args: &[&str]| dir.slidecast(args);
    let o = run(&["bake", "--frames", "1", "-o", still.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (doc, _, _) = gltf::import(&still).unwrap();
    assert_eq!(
        doc.animations().count(),
        0,
        "a one-frame bake has no animation"
    );
    assert!(
        doc.nodes()
            .any(|n| n.name() == Some("projection:lamp:sheet")),
        "the still is written under the item's own name"
    );
    // (the full 120-frame demo is baked by tests/e2e_scenes.rs)
    let scene = slidecast::run::load(None).unwrap();
    assert_eq!((scene.output.frames, scene.output.fps), (120, 24.0));
    // --frames 0 is refused as bad input
    let o = run(&["bake", "--frames", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--frames"));
}
