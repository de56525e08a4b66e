//! `slidecast render`: the rasterized bake agrees with the exact per-pixel reference within the
//! scene's tolerance, and measurably does not without refinement; the binary writes the PNGs
//! and rejects bad flags with exit code 2.

mod common;

use slidecast::render::{RenderOptions, diff, reference, render_layers};
use slidecast::run::load;

fn diff_of(scene: &slidecast::scene::Scene, no_refine: bool) -> diff::DiffStats {
    let options = RenderOptions {
        frame: 0,
        width: 384,
        height: 256,
        no_refine,
    };
    let (raster, exact) = render_layers(scene, &options).expect("render");
    let pose = scene.pose(0).unwrap();
    let camera = slidecast::render::Camera::new(&pose.eye, 384, 256).unwrap();
    let maps = reference::maps(scene, &pose);
    diff::diff(scene, &pose, &maps, &camera, &raster, &exact).stats
}

#[test]
fn raster_agrees_with_reference_within_tolerance_and_not_without_refinement() {
    for scene in [Some("scenes/sheet.toml"), Some("scenes/sphere.toml")] {
        let path = scene.map(|s| common::repo_root().join(s));
        let scene = load(path.as_deref()).unwrap();
        let tol = scene.output.tolerance;
        let refined = diff_of(&scene, false);
        let coarse = diff_of(&scene, true);
        let name = scene.path.display();
        assert!(
            refined.compared > 2000,
            "{name}: only {} pixels compared",
            refined.compared
        );
        assert!(
            refined.p99 <= tol,
            "{name}: refined p99 {} texels above the tolerance {tol}",
            refined.p99
        );
        // Pixel samples see slightly more than the bake's seven samples per triangle, never much.
        assert!(
            refined.max <= 2.0 * tol,
            "{name}: refined max {} texels",
            refined.max
        );
        assert!(
            refined.mismatched * 100 < refined.compared,
            "{name}: {} of {} pixels see different things",
            refined.mismatched,
            refined.compared
        );
        assert_eq!(
            refined.unresolved, 0,
            "{name}: unresolved silhouette pixels"
        );
        assert!(
            coarse.p99 > tol && coarse.p99 > 2.0 * refined.p99,
            "{name}: without refinement p99 {} texels, refined {} (tolerance {tol})",
            coarse.p99,
            refined.p99
        );
    }
}

#[test]
fn binary_writes_raster_reference_and_diff_pngs_of_the_size_asked() {
    let dir = common::Dir::new();
    for (flags, file) in [
        (&[][..], "out/sheet.png"),
        (&["--reference"][..], "out/sheet.reference.png"),
        (&["--diff"][..], "out/sheet.diff.png"),
    ] {
        let sheet = common::sample("sheet.toml");
        let mut args = vec!["render", sheet.to_str().unwrap(), "--size", "96x64"];
        args.extend_from_slice(flags);
        let out = dir.slidecast(&args);
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{flags:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let img = image::open(dir.path().join(file)).unwrap();
        assert_eq!((img.width(), img.height()), (96, 64), "{file}");
        if flags == ["--diff"] {
            assert!(
                stdout.contains("max") && stdout.contains("p99"),
                "diff prints its figures: {stdout}"
            );
        }
    }
    // Reference and raster look alike: mean absolute channel difference is small.
    let a = image::open(dir.path().join("out/sheet.png"))
        .unwrap()
        .to_rgba8();
    let b = image::open(dir.path().join("out/sheet.reference.png"))
        .unwrap()
        .to_rgba8();
    let total: u64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(x, y)| (*x as i64 - *y as i64).unsigned_abs())
        .sum();
    let mean = total as f64 / a.as_raw().len() as f64;
    assert!(mean < 6.0, "mean channel difference {mean}");
}

#[test]
fn bad_render_flags_exit_2_with_a_clear_message() {
    let dir = common::Dir::new();
    for (args, says) in [
        (&["render", "--size", "0x5"][..], "1..=16384"),
        (&["render", "--size", "512"][..], "WxH"),
        (&["render", "--size", "ax5"][..], "whole number"),
        (&["render", "--frame", "120"][..], "frame 120"),
        (
            &["render", "--reference", "--diff"][..],
            "cannot be used with",
        ),
        (&["render", "no/such/scene.toml"][..], "no/such/scene.toml"),
    ] {
        let out = dir.slidecast(args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(says),
            "{args:?} should say {says:?}: {stderr}"
        );
    }
}

#[test]
fn animated_frame_is_drawn_from_its_own_morph_target() {
    // wave.toml: 12 frames, the sheet moves (morph targets) and the eye circles.
    let path = common::sample("wave.toml");
    let scene = load(Some(&path)).unwrap();
    let tol = scene.output.tolerance;
    let export =
        slidecast::run::build_export_for(&scene, &slidecast::run::BakeOptions::default()).unwrap();
    assert!(
        !export.morph_tracks.is_empty(),
        "wave is written as morph targets"
    );
    let tex = slidecast::render::textures(&scene);
    let pose = scene.pose(7).unwrap();
    let camera = slidecast::render::Camera::new(&pose.eye, 256, 192).unwrap();
    let maps = reference::maps(&scene, &pose);
    let exact = reference::render_reference(&scene, &pose, &maps, &camera, &tex);
    let at = |t: f64| {
        let raster = slidecast::render::raster::rasterize(&export, &camera, t, &tex);
        diff::diff(&scene, &pose, &maps, &camera, &raster, &exact).stats
    };
    let own = at(pose.t);
    let first = at(0.0);
    assert!(own.p99 <= tol, "frame 7 p99 {} texels", own.p99);
    assert!(
        first.p99 > 2.0 * tol,
        "frame 0's vertices under frame 7's view should disagree: p99 {}",
        first.p99
    );
}

#[test]
fn reflections_render_like_their_exact_reference() {
    for scene in ["scenes/mirror_ball.toml", "scenes/mirror_torus.toml"] {
        let path = common::repo_root().join(scene);
        let scene = load(Some(&path)).unwrap();
        let tol = scene.output.tolerance;
        let d = diff_of(&scene, false);
        assert!(
            d.compared > 500,
            "{scene:?}: only {} pixels compared",
            d.compared
        );
        assert!(
            d.p99 <= tol,
            "{}: reflection p99 {} texels above the tolerance {tol}",
            path.display(),
            d.p99
        );
        assert!(
            d.mismatched * 50 < d.compared,
            "{}: {} of {} pixels see different things",
            path.display(),
            d.mismatched,
            d.compared
        );
    }
}
