//! Issue 14: bad input found at load, before any work (item 4), an output that would replace an
//! input (item 5), messages that quote only a bounded part of an input (item 8), and keys left
//! at their default named as such (item 10). Each case runs the real binary; bad input exits 2.

mod common;

use std::path::Path;
use std::time::{Duration, Instant};

/// The small sheet with its output at `out.glb`.
fn good() -> String {
    format!(
        "[output]\nfile = \"out.glb\"\n{}",
        common::scenes::small_sheet("0.5*sin(x)", "[8, 8]")
    )
}

/// Two `[[projection]]` tables with the same projector and surface.
fn twice_the_same_projection() -> String {
    format!(
        "{}[[projection]]\nprojector = \"lamp\"\nsurface = \"sheet\"\n",
        good()
    )
}

/// Projector `a:b` on surface `c` beside projector `a` on surface `b:c`.
fn colons_run_together() -> String {
    format!(
        "{}[[projector]]\nname = \"a:b\"\nlight = [0, -11, 10]\nslide = \"card\"\n\
         [[projector]]\nname = \"a\"\nlight = [0, -11, 9]\nslide = \"card\"\n\
         [[surface]]\nname = \"c\"\nkind = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n\
         [[surface]]\nname = \"b:c\"\nkind = \"sphere\"\ncenter = [0, 0, 4]\nradius = 1\n\
         [[projection]]\nprojector = \"a:b\"\nsurface = \"c\"\n\
         [[projection]]\nprojector = \"a\"\nsurface = \"b:c\"\n",
        good()
    )
}

fn run(cwd: &Path, args: &[&str]) -> (Option<i32>, String) {
    let out = common::slidecast_in(cwd, args);
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn node_collisions_are_refused_at_load_before_any_work() {
    // A heavy surface makes a bake take seconds; a refusal at load takes a fraction of that.
    let heavy = |s: String| s.replace("resolution = [8, 8]", "resolution = [512, 512]");
    for (scene, needle) in [
        (heavy(twice_the_same_projection()), "projection:lamp:sheet"),
        (heavy(colons_run_together()), "run together"),
    ] {
        let dir = common::Dir::new();
        dir.write("scene.toml", &scene);
        let started = Instant::now();
        let (code, stderr) = run(dir.path(), &["bake", "scene.toml"]);
        assert_eq!(code, Some(2), "{stderr}");
        assert!(
            stderr.contains(needle) && stderr.contains("scene.toml:"),
            "{stderr}"
        );
        assert!(
            started.elapsed() < Duration::from_secs(5),
            "refused only after {:?}",
            started.elapsed()
        );
        assert!(!dir.join("out.glb").exists());
    }
}

#[test]
fn a_batch_holding_a_collision_or_a_bad_fps_exits_2() {
    let dir = common::Dir::new();
    dir.write("twice.toml", twice_the_same_projection());
    dir.write("colons.toml", colons_run_together());
    dir.write(
        "fps.toml",
        good().replace(
            "file = \"out.glb\"",
            "file = \"out.glb\"\nframes = 3\nfps = 1e300",
        ),
    );
    let (code, stderr) = run(
        dir.path(),
        &[
            "batch",
            "twice.toml",
            "colons.toml",
            "fps.toml",
            "-o",
            "baked",
        ],
    );
    assert_eq!(code, Some(2), "all three are bad input: {stderr}");
    assert!(stderr.contains("3 of 3 scenes failed"), "{stderr}");
    for needle in ["projection:lamp:sheet", "run together", "output.fps"] {
        assert!(stderr.contains(needle), "lacks {needle:?}: {stderr}");
    }
    // a good scene beside them is still baked, and the batch still says bad input
    dir.write("good.toml", good());
    let (code, stderr) = run(
        dir.path(),
        &["batch", "good.toml", "twice.toml", "-o", "baked"],
    );
    assert_eq!(code, Some(2), "{stderr}");
    assert!(dir.join("baked/good.glb").exists(), "{stderr}");
}

#[test]
fn a_default_value_at_fault_is_named_as_the_default_not_as_line_0() {
    // An eye straight above its target with the default up (0, 0, 1).
    let dir = common::Dir::new();
    dir.write(
        "scene.toml",
        format!(
            "{}[eye]\nposition = [0, 0, 10]\ntarget = [0, 0, 0]\n",
            good()
        ),
    );
    let (code, stderr) = run(dir.path(), &["bake", "scene.toml"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(!stderr.contains(":0:"), "line 0: {stderr}");
    assert!(
        stderr.contains("scene.toml: `eye.up` (not set in the file: its default value)")
            && stderr.contains("is (0, 0, 1), parallel"),
        "{stderr}"
    );
}

#[test]
fn messages_quote_a_bounded_part_of_a_huge_input() {
    let dir = common::Dir::new();
    // A 5 MB identifier (an unknown variable, named by the parser's message), an expression of
    // 4 MB whose error is at its very end, and a 200 000-character line holding a wrong type.
    let unknown = "x".repeat(5_000_000);
    let long_sum = format!("x{}#", " ".repeat(4_000_000));
    let long_line = format!("\"{}\"", "y".repeat(200_000));
    for (what, from, to, needle) in [
        ("identifier", "0.5*sin(x)", unknown.as_str(), "of 5000000)"),
        (
            "expression",
            "0.5*sin(x)",
            long_sum.as_str(),
            "   #\" (characters 3999843 to 4000002 of 4000002)",
        ),
        (
            "line",
            "file = \"out.glb\"",
            &format!("file = \"out.glb\"\nsurfaces = {long_line}"),
            "scene.toml:3:",
        ),
    ] {
        let scene = good().replacen(from, to, 1);
        dir.write("scene.toml", &scene);
        let (code, stderr) = run(dir.path(), &["bake", "scene.toml"]);
        let head: String = stderr.chars().take(2000).collect();
        assert_eq!(code, Some(2), "{what}: {head}");
        assert!(
            stderr.len() < 3000,
            "{what}: {} bytes on stderr: {head}…",
            stderr.len()
        );
        assert!(stderr.contains(needle), "{what}: {stderr}");
    }
}

#[test]
fn an_output_that_is_an_input_of_the_scene_is_refused() {
    let dir = common::Dir::new();
    let mesh = std::fs::read(common::repo_root().join("meshes/screen.gltf")).unwrap();
    dir.write("screen.gltf", &mesh);
    let scene = std::fs::read_to_string(common::sample("screen_gltf.toml"))
        .unwrap()
        .replace("../out/screen_gltf.gltf", "screen.gltf")
        .replace("../meshes/screen.gltf", "screen.gltf");
    dir.write("scene.toml", &scene);
    // output.file is the mesh
    let (code, stderr) = run(dir.path(), &["bake", "scene.toml"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("output.file") && stderr.contains("screen.gltf"),
        "{stderr}"
    );
    // -o is the mesh, named another way (through a symbolic link on Unix)
    #[cfg(unix)]
    std::os::unix::fs::symlink(dir.join("screen.gltf"), dir.join("alias.gltf")).unwrap();
    #[cfg(unix)]
    {
        let (code, stderr) = run(dir.path(), &["bake", "scene.toml", "-o", "alias.gltf"]);
        assert_eq!(code, Some(2), "{stderr}");
        assert!(stderr.contains("-o"), "{stderr}");
    }
    assert_eq!(
        std::fs::read(dir.join("screen.gltf")).unwrap(),
        mesh,
        "the mesh was replaced"
    );
    // -o is the scene file itself
    let own = dir.write(
        "x.glb",
        good().replace("file = \"out.glb\"", "file = \"y.glb\""),
    );
    let before = std::fs::read(&own).unwrap();
    let (code, stderr) = run(dir.path(), &["bake", "x.glb", "-o", "x.glb"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert_eq!(
        std::fs::read(&own).unwrap(),
        before,
        "the scene was replaced"
    );
    // and a picture: a slide's image as the output of a render
    image::RgbaImage::from_pixel(8, 6, image::Rgba([200, 40, 40, 255]))
        .save(dir.join("card.png"))
        .unwrap();
    let card = std::fs::read(dir.join("card.png")).unwrap();
    dir.write(
        "pic.toml",
        good().replacen(
            "name = \"card\"",
            "name = \"card\"\nimage = \"card.png\"",
            1,
        ),
    );
    let (code, stderr) = run(dir.path(), &["render", "pic.toml", "-o", "card.png"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("card.png"), "{stderr}");
    assert_eq!(std::fs::read(dir.join("card.png")).unwrap(), card);
    // the same scene written elsewhere is fine
    let (code, stderr) = run(
        dir.path(),
        &["bake", "scene.toml", "-o", "other.gltf", "-q"],
    );
    assert_eq!(code, Some(0), "{stderr}");
}
