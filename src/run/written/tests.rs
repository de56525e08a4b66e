//! The rounding bound ([`super::rounding_bound`]) against the probe: on real bakes, every
//! corner moved at random by up to a millimetre (and its UV by up to a tenth of a texel), the
//! increase of every triangle's sample errors measured by the probe stays within the bound; and
//! the probe measures the final triangles of a bake as the bake measured its pieces.

use std::path::Path;

use glam::{DVec2, DVec3};

use super::{PROBE_ACCURACY_TEXELS, oriented, probe, rounding_bound, texels};
use crate::bake::error::UvVertex;
use crate::math::rng::SplitMix64;
use crate::progress::Silent;
use crate::run::{BakeOptions, ClipInputs};
use crate::scene::check::parse_scene;

/// A direction of length up to 1, drawn from `rng`.
fn jitter(rng: &mut SplitMix64) -> DVec3 {
    let d = DVec3::new(
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
    );
    d / d.length().max(1.0)
}

/// For every item of `scene` (a sample file), every triangle of its first frame: the largest
/// increase of a sample's error when each corner moves by up to `metres` and its UV by up to
/// `texels_moved`, and that triangle's bound; returns the largest ratio increase / bound and
/// the number of triangles that moved their error by more than the probe's accuracy.
fn worst_ratio(scene: &str, metres: f64, texels_moved: f64, seed: u64) -> (f64, usize) {
    let text = std::fs::read_to_string(scene).unwrap();
    let scene = parse_scene(&text, Path::new(scene), Path::new(".")).unwrap();
    let poses = vec![scene.pose(0).unwrap()];
    let mut rng = SplitMix64::new(seed);
    let (mut worst, mut measurable) = (0.0_f64, 0);
    for item in scene.items() {
        let Some(inputs) = ClipInputs::new(&scene, &item, &poses, &BakeOptions::default(), &Silent)
        else {
            continue;
        };
        let baked = inputs.bake();
        let mesh = &baked[0];
        let t = texels(&inputs, 0);
        let moved: Vec<UvVertex> = mesh
            .vertices
            .iter()
            .map(|v| {
                let mut w = *v;
                w.at.point += jitter(&mut rng) * metres;
                let d = jitter(&mut rng);
                w.uv += DVec2::new(d.x, d.y) * texels_moved / t;
                w
            })
            .collect();
        let (mut before, mut after) = ([0.0; 7], [0.0; 7]);
        for tri in &mesh.triangles {
            if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                continue;
            }
            let v0 = tri.map(|i| &mesh.vertices[i as usize]);
            let v1 = tri.map(|i| &moved[i as usize]);
            let bound = rounding_bound(v0, v1, t);
            probe(&inputs, 0, v0, &mut before, false);
            let fell_back = probe(&inputs, 0, v1, &mut after, true);
            if fell_back > 0 || !bound.is_finite() {
                continue;
            }
            let increase = before
                .iter()
                .zip(&after)
                .map(|(b, a)| (a - b).abs())
                .fold(0.0, f64::max);
            if increase > PROBE_ACCURACY_TEXELS {
                measurable += 1;
            }
            // the probe's own accuracy is in every increase it measures
            worst = worst.max((increase - PROBE_ACCURACY_TEXELS).max(0.0) / bound);
        }
    }
    (worst, measurable)
}

#[test]
fn the_rounding_bound_holds_on_moved_corners_of_real_bakes() {
    // slide method on a ball, the surface method on a hill with shadows, a mirror, a sheet (an
    // illusion cloud fails it: 17 times the bound; its triangles are always probed)
    for (k, scene) in [
        "scenes/sphere.toml",
        "scenes/hump.toml",
        "scenes/mirror_ball.toml",
        "scenes/sheet.toml",
    ]
    .into_iter()
    .enumerate()
    {
        let (ratio, measurable) = worst_ratio(scene, 1e-3, 0.1, 7 + k as u64);
        eprintln!("{scene}: largest increase / bound {ratio:.3}, {measurable} triangles moved");
        assert!(
            measurable > 100,
            "{scene}: the moves changed too little to test the bound"
        );
        assert!(
            ratio <= 1.0,
            "{scene}: an increase {ratio:.3} times the bound"
        );
    }
}

#[test]
fn the_probe_of_the_final_triangles_agrees_with_the_bake() {
    // the hump's shadow-border vertices carry their normal the other way round: blended as
    // they were, the probe measured 2.35 texels where the bake measured 0.500
    for scene in [
        "scenes/hump.toml",
        "scenes/sphere.toml",
        "scenes/sheet.toml",
    ] {
        let text = std::fs::read_to_string(scene).unwrap();
        let parsed = parse_scene(&text, Path::new(scene), Path::new(".")).unwrap();
        let poses = vec![parsed.pose(0).unwrap()];
        for item in parsed.items() {
            let options = BakeOptions::default();
            let Some(inputs) = ClipInputs::new(&parsed, &item, &poses, &options, &Silent) else {
                continue;
            };
            let baked = inputs.bake();
            let mesh = &baked[0];
            let mut out = [0.0; 7];
            let mut worst: f64 = 0.0;
            for tri in &mesh.triangles {
                if tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2] {
                    continue;
                }
                let v = oriented(tri.map(|i| &mesh.vertices[i as usize]));
                probe(&inputs, 0, [&v[0], &v[1], &v[2]], &mut out, false);
                worst = out.iter().fold(worst, |w, e| w.max(*e));
            }
            let baked_error = mesh.stats.error_max;
            eprintln!("{scene}: the bake {baked_error:.4}, the probe {worst:.4} texels");
            assert!(
                worst <= baked_error + PROBE_ACCURACY_TEXELS,
                "{scene}: the probe measures {worst} on the final triangles, the bake {baked_error}"
            );
        }
    }
}
