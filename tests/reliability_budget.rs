//! Issue 14 item 2: a scene whose bake would need more memory than the budget (half the
//! machine's memory, or `--max-memory`) is refused before any work, in well under a second,
//! with exit 2 and the key that drives the estimate.

mod common;

use std::time::{Duration, Instant};

/// The small sheet with the graph's resolution `res` and `frames` frames of a waving height.
fn scene(res: &str, frames: u32) -> String {
    format!(
        "[output]\nfile = \"out.glb\"\nframes = {frames}\n{}",
        common::scenes::small_sheet("0.5*sin(x + t)", "[8, 8]")
    )
    .replace(
        "resolution = [8, 8]\n[[projection]]",
        &format!("resolution = {res}\n[[projection]]"),
    )
}

/// Runs `slidecast ARGS` in a folder holding `scene.toml`; exit code, stderr, wall time.
fn run(scene: &str, args: &[&str]) -> (Option<i32>, String, Duration) {
    let dir = common::Dir::new();
    dir.write("scene.toml", scene);
    let started = Instant::now();
    let out = common::slidecast_in(dir.path(), args);
    let took = started.elapsed();
    assert!(!dir.join("out.glb").exists() || out.status.success());
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        took,
    )
}

#[test]
fn a_scene_over_the_budget_is_refused_in_under_a_second_naming_its_key() {
    // 4096 x 4096 cells of a graph: its height bounds alone are about 20 GB per pose.
    let big = scene("[4096, 4096]", 1);
    let (code, stderr, took) = run(&big, &["bake", "scene.toml", "--max-memory", "4G"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("scene.toml:")
            && stderr.contains(": `surface[0].resolution`")
            && stderr.contains("above the budget of 4.29 GB")
            && stderr.contains("--max-memory"),
        "{stderr}"
    );
    assert!(took < Duration::from_secs(1), "refused after {took:?}");
    // 100 000 frames of a moving 1024 x 1024 graph: over any machine's default budget, and the
    // frames drive it
    let long = scene("[1024, 1024]", 100_000);
    let (code, stderr, took) = run(&long, &["bake", "scene.toml"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("scene.toml:3: `output.frames`")
            && stderr.contains("half the machine's memory"),
        "{stderr}"
    );
    assert!(took < Duration::from_secs(1), "refused after {took:?}");
}

#[test]
fn the_budget_flag_applies_to_every_command_and_a_small_scene_fits_the_default() {
    let small = scene("[8, 8]", 3);
    let (code, stderr, _) = run(&small, &["bake", "scene.toml", "-q"]);
    assert_eq!(code, Some(0), "{stderr}");
    // a budget of 64 KiB refuses even the small sheet, in bake, batch and render alike
    for args in [
        &["bake", "scene.toml", "--max-memory", "64K"][..],
        &["batch", "scene.toml", "--max-memory", "64K"][..],
        &[
            "--max-memory",
            "64KiB",
            "render",
            "scene.toml",
            "-o",
            "x.png",
        ][..],
    ] {
        let (code, stderr, _) = run(&small, args);
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains("above the budget of 66 kB"),
            "{args:?}: {stderr}"
        );
    }
    for bad in ["0", "-3G", "4X", "lots"] {
        let (code, stderr, _) = run(&small, &["bake", "scene.toml", "--max-memory", bad]);
        assert_eq!(code, Some(2), "--max-memory {bad}: {stderr}");
    }
}

#[test]
fn a_tolerance_refinement_cannot_reach_within_the_budget_is_exit_2_naming_it() {
    // A tolerance of 1e-9 texels: every triangle of the sheet would be split down to the
    // smallest edge refinement splits, far more triangles than fit a 64 MB budget.
    let tight = scene("[8, 8]", 4).replace("frames = 4\n", "frames = 4\ntolerance = 1e-9\n");
    let (code, stderr, _) = run(&tight, &["bake", "scene.toml", "--max-memory", "64M"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("scene.toml:4") && stderr.contains("output.tolerance"),
        "names the key and its line: {stderr}"
    );
    assert!(stderr.contains("expected a larger tolerance"), "{stderr}");
    // The same sheet at the default tolerance fits that budget: the stop is for the tolerance.
    let plain = scene("[8, 8]", 4);
    let (code, stderr, _) = run(&plain, &["bake", "scene.toml", "--max-memory", "64M"]);
    assert_eq!(code, Some(0), "{stderr}");
}
