//! The Blender add-on `blender/slidecast_import.py` in a headless Blender 3.4: it installs and
//! registers from a file as Preferences > Add-ons > Install does, imports a bake and a scene
//! file (baked by the real binary), and leaves the scene at the file's fps, frame range,
//! resolution, camera and the Standard view transform; a flipbook then shows frame i at
//! Blender frame i. The bake's asset extras carry what it sets.

mod common;

use std::ffi::OsStr;
use std::path::Path;

const MARK: &str = "SLIDECAST_ADDON_REPORT ";

/// A moving lamp over a sheet by the surface method (a flipbook: one node per frame) at `fps`,
/// `frames` frames, the eye's aspect 1.25.
fn flipbook(fps: f64, frames: usize) -> String {
    format!(
        r#"[output]
frames = {frames}
fps = {fps}

[eye]
position = [0, -30, 20]
target = [0, 0, 0]
aspect = 1.25

[[slide]]
name = "card"
size = [4, 3]
center = [0, -6, 5.5]
[[projector]]
name = "lamp"
light = ["0.5*t", -11, 10]
slide = "card"
intensity = 100
[[surface]]
name = "sheet"
kind = "graph"
z = "0.3*sin(x)"
x = [-8, 8]
y = [-6, 6]
resolution = [8, 8]
[[projection]]
projector = "lamp"
surface = "sheet"
method = "surface"
"#
    )
}

/// Installs the add-on into a fresh user scripts folder and imports `file` through it.
fn import_with_addon(
    b: &common::tools::Blender,
    dir: &common::Dir,
    file: &Path,
) -> serde_json::Value {
    let scripts = dir.join(format!(
        "scripts-{}",
        file.file_name().unwrap().to_string_lossy()
    ));
    std::fs::create_dir_all(&scripts).unwrap();
    let addon = common::repo_root()
        .join("blender")
        .join("slidecast_import.py");
    let script = common::repo_root().join("tests").join("viewer_blender.py");
    let program = Path::new(env!("CARGO_BIN_EXE_slidecast"));
    b.run_script(
        &script,
        &[addon.as_os_str(), file.as_os_str(), program.as_os_str()],
        &[
            ("BLENDER_USER_SCRIPTS", scripts.as_os_str()),
            ("SLIDECAST_BIN", OsStr::new("")),
        ],
        MARK,
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// The settings every import of [`flipbook`]`(fps, frames)` must leave.
fn check_scene(r: &serde_json::Value, fps: f64, frames: usize, what: &str) {
    assert_eq!(r["registered"], true, "{what}: {r}");
    assert!(
        r["menu"]
            .as_array()
            .unwrap()
            .iter()
            .any(|m| m == "menu_import"),
        "{what}: no File > Import entry: {}",
        r["menu"]
    );
    assert_eq!(r["result"], serde_json::json!(["FINISHED"]), "{what}");
    let blender_fps = r["fps"].as_f64().unwrap() / r["fps_base"].as_f64().unwrap();
    assert!(
        (blender_fps - fps).abs() < 1e-6 * fps,
        "{what}: {blender_fps} fps"
    );
    assert_eq!(r["frame_start"], 0, "{what}");
    assert_eq!(r["frame_end"], frames - 1, "{what}");
    assert_eq!(
        r["resolution"],
        serde_json::json!([1350, 1080]),
        "{what}: aspect 1.25"
    );
    assert_eq!(r["camera"], "eye", "{what}");
    assert_eq!(r["view_transform"], "Standard", "{what}");
    // a light of I cd at 4 pi I W: as bright as three.js renders it
    let energy = r["light_energy"]["projector:lamp"].as_f64().unwrap();
    assert!(
        (energy - 400.0 * std::f64::consts::PI).abs() < 1e-3,
        "{what}: {energy} W"
    );
    let visible = r["visible"].as_array().unwrap();
    assert_eq!(visible.len(), frames, "{what}");
    for (i, v) in visible.iter().enumerate() {
        let flip: Vec<&str> = v
            .as_array()
            .unwrap()
            .iter()
            .filter_map(|n| n.as_str())
            .filter(|n| n.starts_with("projection:lamp:sheet/"))
            .collect();
        assert_eq!(
            flip,
            [format!("projection:lamp:sheet/{i}")],
            "{what}: Blender frame {i} shows the wrong flipbook frame"
        );
    }
}

#[test]
fn the_blender_add_on_imports_bakes_and_scenes_with_their_settings() {
    let Some(b) = common::tools::require_blender() else {
        return;
    };
    let dir = common::Dir::new();
    // 25 fps: not Blender's default 24, so a frame rate left unset shows; 23.976: the importer's
    // whole frame rate would put frame i's key at frame 1.001 i without the add-on's retiming
    for (fps, frames) in [(25.0, 6), (23.976, 5)] {
        let scene = dir.write(format!("flip{fps}.toml"), flipbook(fps, frames));
        let glb = dir.join(format!("flip{fps}.glb"));
        let o = dir.slidecast([
            "bake".as_ref(),
            scene.as_os_str(),
            "-o".as_ref(),
            glb.as_os_str(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let asset = gltf::Gltf::open(&glb).unwrap().document.into_json().asset;
        let extras: serde_json::Value =
            serde_json::from_str(asset.extras.as_ref().expect("asset extras").get()).unwrap();
        assert_eq!(extras["slidecast"]["fps"], fps);
        assert_eq!(extras["slidecast"]["frames"], frames);
        assert_eq!(extras["slidecast"]["aspect"], 1.25);

        check_scene(&import_with_addon(&b, &dir, &glb), fps, frames, "the .glb");
        if fps == 25.0 {
            // File > Import of the scene file bakes it with the slidecast of the preferences
            check_scene(
                &import_with_addon(&b, &dir, &scene),
                fps,
                frames,
                "the .toml",
            );
        }
    }
    // a scene that does not bake: the operator cancels and reports slidecast's message (which
    // a script calling bpy.ops receives as a RuntimeError), and imports nothing
    let bad = dir.write("bad.toml", "[output]\nframes = 0\n");
    let r = import_with_addon(&b, &dir, &bad);
    let result = r["result"].to_string();
    assert!(
        result.contains("slidecast bake failed (exit 2)") && result.contains("output.frames"),
        "{result}"
    );
    assert_eq!(r["objects"], serde_json::json!([]), "{r}");
}
