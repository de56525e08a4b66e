//! Bakes opened in a real three.js (GLTFLoader and AnimationMixer, in headless Chromium): a viewer
//! that seeks to exactly `i / fps` shows frame `i`, for a flipbook and a morph clip at 12, 24, 25
//! and 30 fps; and a node (and an animation's target) is found by its slidecast name the way the
//! README says.

mod common;

use std::path::PathBuf;

use common::scenes::TWO_CLIPS;
use common::tools::{ThreeJsFile, ThreeJsFileReport};

/// Two clips in one scene: a waving sheet under a still lamp, `projection:l1:sheet` by the slide
/// method (a fixed slide grid, moving vertices: morph targets), and a still floor under a moving
/// lamp, `projection:l2:floor` by the surface method (fixed vertices, moving UVs: a flipbook of
/// one node per frame).
fn two_clips(frames: usize, fps: f64) -> String {
    format!(
        r#"[output]
frames = {frames}
fps = {fps}
surfaces = false
{TWO_CLIPS}"#
    )
}

const MORPH: &str = "projection:l1:sheet";
const FLIPBOOK: &str = "projection:l2:floor";

/// The clips: (fps, frames), 12 fps being the issue's case.
const CLIPS: [(f64, usize); 4] = [(12.0, 24), (24.0, 48), (25.0, 50), (30.0, 60)];

/// Bakes every clip of [`CLIPS`] into `dir` and loads them all in one three.js page.
fn bake_and_probe(dir: &common::Dir) -> Option<Vec<ThreeJsFileReport>> {
    let three = common::tools::require_threejs()?;
    let mut files = Vec::new();
    for (fps, frames) in CLIPS {
        let scene = dir.write(format!("clip{fps}.toml"), two_clips(frames, fps));
        let out: PathBuf = dir.join(format!("clip{fps}.glb"));
        let o = dir.slidecast([
            "bake".as_ref(),
            scene.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        files.push(ThreeJsFile {
            path: out,
            fps,
            frames,
        });
    }
    let report = three.probe(&files);
    assert_eq!(report.files.len(), CLIPS.len());
    Some(report.files)
}

/// The frame numbers of the flipbook's nodes (`<item>/<first frame>`), sorted.
fn flipbook_starts(r: &ThreeJsFileReport) -> Vec<usize> {
    let mut starts: Vec<usize> = r
        .nodes
        .iter()
        .filter_map(|n| n.slidecast.strip_prefix(&format!("{FLIPBOOK}/")))
        .map(|s| s.parse().expect("a frame number"))
        .collect();
    starts.sort();
    starts
}

/// One bake of each clip and one page for both checks (Chromium is slow to start).
#[test]
fn three_js_shows_frame_i_at_i_over_fps_and_finds_slidecast_names() {
    let dir = common::Dir::new();
    let Some(files) = bake_and_probe(&dir) else {
        return;
    };
    seeking_to_i_over_fps_shows_frame_i(&files);
    nodes_and_tracks_are_found_by_their_slidecast_names(&files[0]);
}

/// `mixer.setTime(i / fps)` shows the flipbook's node `i` only and the morph mesh at exactly its
/// target `i`.
fn seeking_to_i_over_fps_shows_frame_i(files: &[ThreeJsFileReport]) {
    for ((fps, frames), r) in CLIPS.iter().zip(files) {
        let starts = flipbook_starts(r);
        assert_eq!(
            starts,
            (0..*frames).collect::<Vec<_>>(),
            "{fps} fps: one node per frame"
        );
        // the frames whose nearest f32 lies after i / fps: there a key at the nearest f32 would
        // show frame i - 1 (the issue); the test is idle unless there are some
        let late = (0..*frames)
            .filter(|&i| f64::from((i as f64 / fps) as f32) > i as f64 / fps)
            .count();
        assert!(late > 0, "{fps} fps: no late frame, nothing tested");
        assert_eq!(r.frames.len(), *frames);
        for (i, f) in r.frames.iter().enumerate() {
            let shown: Vec<&String> = f
                .visible
                .iter()
                .filter(|n| n.starts_with(&format!("{FLIPBOOK}/")))
                .collect();
            assert_eq!(
                shown,
                [&format!("{FLIPBOOK}/{i}")],
                "{fps} fps, mixer.setTime({i} / {fps}): the flipbook shows the wrong frame"
            );
            let m = f
                .morph
                .get(MORPH)
                .unwrap_or_else(|| panic!("{fps} fps frame {i}: no morph mesh {MORPH}"));
            assert_eq!(m.target, i, "{fps} fps frame {i}: largest weight {m:?}");
            assert!(
                m.weight > 0.9999 && m.step > 0.0 && m.error <= 1e-3 * m.step,
                "{fps} fps frame {i}: the morphed vertices are not frame {i}'s: {m:?}"
            );
            assert!(f.visible.iter().any(|n| n == MORPH), "{fps} fps frame {i}");
        }
    }
}

/// Every node is found by the README's `objectBySlidecastName`, not by `getObjectByName`; each
/// track names the node it animates.
fn nodes_and_tracks_are_found_by_their_slidecast_names(r: &ThreeJsFileReport) {
    let names: Vec<&str> = r.nodes.iter().map(|n| n.slidecast.as_str()).collect();
    for expected in [
        "eye",
        "projector:l1",
        "projector:l2",
        MORPH,
        "projection:l2:floor/0",
    ] {
        assert!(names.contains(&expected), "no node {expected} in {names:?}");
    }
    for n in &r.nodes {
        assert!(n.by_slidecast_name, "{n:?}: the README's lookup misses it");
        // GLTFLoader strips ':' and '/' (PropertyBinding.sanitizeNodeName): the README says
        // why getObjectByName is not the way
        if n.slidecast.contains(':') || n.slidecast.contains('/') {
            assert!(
                !n.by_name,
                "{n:?}: getObjectByName found it after all: update the README"
            );
            assert!(!n.name.contains(':') && !n.name.contains('/'), "{n:?}");
        }
    }
    let has_track = |node: &str, property: &str| {
        r.tracks
            .iter()
            .any(|t| t.node == node && t.property == property)
    };
    assert!(has_track(MORPH, "morphTargetInfluences"), "{:?}", r.tracks);
    assert!(
        has_track("projection:l2:floor/3", "scale"),
        "{:?}",
        r.tracks
    );
    assert!(has_track("projector:l2", "position"), "{:?}", r.tracks);
    assert!(has_track("projector:l2", "quaternion"), "{:?}", r.tracks);
}
