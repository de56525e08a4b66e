//! Issue 14: what valid scenes write must be valid glTF even at the edges (item 7: a spot's cone
//! within the spec's bounds when the lamp is close to a wide slide).

mod common;

use std::f64::consts::FRAC_PI_2;
use std::path::Path;

/// `scenes/sphere.toml` with `from` replaced by `to`.
fn sphere_with(from: &str, to: &str) -> String {
    let text = std::fs::read_to_string(common::sample("sphere.toml")).unwrap();
    assert!(text.contains(from), "test bug: {from:?} not in sphere.toml");
    text.replacen(from, to, 1)
}

/// Bakes `scene` in `dir` to `name` and returns the written file.
fn bake(dir: &common::Dir, scene: &str, name: &str) -> std::path::PathBuf {
    let path = dir.write("scene.toml", scene);
    let out = dir.join(name);
    let o = dir.slidecast([
        "bake".as_ref(),
        path.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "-q".as_ref(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    out
}

/// Every spot's (inner, outer) cone angle as written (float32 widened exactly to f64).
fn cones(path: &Path) -> Vec<(f64, f64)> {
    let (doc, _, _) = gltf::import(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    doc.lights()
        .into_iter()
        .flatten()
        .map(|l| match l.kind() {
            gltf::khr_lights_punctual::Kind::Spot {
                inner_cone_angle,
                outer_cone_angle,
            } => (inner_cone_angle as f64, outer_cone_angle as f64),
            _ => panic!("a projector is a spot light"),
        })
        .collect()
}

#[test]
fn a_lamp_close_to_a_wide_slide_writes_a_cone_within_the_spec() {
    // The two reproductions: the lamp a hair from the slide's plane, and a slide whose
    // width is tan(pi/2) (1.6e16): both cones are pi/2 in f64, 1.5707964 in float32.
    let cases = [
        sphere_with("light = [0, -11, 10]", "light = [0, -6.05000001, 5.5]"),
        sphere_with("size = [4, 3]", "size = [\"tan(pi/2)\", 3]"),
    ];
    let validator = common::tools::require_validator();
    for (k, scene) in cases.iter().enumerate() {
        let dir = common::Dir::new();
        for name in ["wide.glb", "wide.gltf"] {
            let out = bake(&dir, scene, name);
            let cones = cones(&out);
            assert_eq!(cones.len(), 1);
            let (inner, outer) = cones[0];
            assert!(
                0.0 <= inner && inner < outer && outer <= FRAC_PI_2,
                "case {k} {name}: inner {inner}, outer {outer}"
            );
            // the cone is still (nearly) the half-space the lamp lights
            assert!(outer > FRAC_PI_2 - 1e-6, "case {k}: outer {outer}");
            if let Some(v) = &validator {
                v.validate(&out).assert_clean(&format!("case {k} {name}"));
            }
        }
    }
}
