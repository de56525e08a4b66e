//! Properties of the illusion cloud that would be false if its geometry were wrong: congruence
//! with the slide triangles, corners on the eye's rays, what the eye sees through each corner,
//! visibility, and the grazing and near-eye cases (no NaN, no strays, fallbacks counted).

mod common;

use slidecast::bake::illusion::{IllusionFrame, IllusionInput, bake_illusion_frames};
use slidecast::geom::Ray;
use slidecast::run::{BakeOptions, projection_input};
use slidecast::scene::Scene;
use slidecast::scene::pose::Pose;
use slidecast::surface::SurfacePoint;

use common::scenes::{TILTED_LAMP, WAVY_SHEET};

/// Congruence and on-ray tolerances of the issue (relative).
const CONGRUENT_REL: f64 = 1e-9;
const ON_RAY_REL: f64 = 1e-9;
/// An edge computed from two corners is exact only to the rounding of their coordinates: this
/// many units in the last place of the larger corner's distance from the origin.
const ROUNDING_ULPS: f64 = 8.0;
/// The eye ray through a corner meets the surface where the exact UV is the corner's UV, to this
/// many texels (the surface point is found by a fresh ray cast, to its own root tolerance).
const SEEN_UV_TEXELS: f64 = 1e-4;

/// The ball the illusion tests bake (the wavy sheet is [`WAVY_SHEET`]).
const BALL: &str = "kind = \"sphere\"\ncenter = [0, -1, 1.5]\nradius = 2.2\nresolution = [48, 24]";

struct Baked {
    scene: Scene,
    poses: Vec<Pose>,
    frames: Vec<IllusionFrame>,
}

/// Bakes the illusion of the first projection of a scene made of `eye`, the lamp, and `surface`
/// (the keys of the surface table named "s").
fn bake(eye: &str, surface: &str, solver: &str, frames: u32) -> Baked {
    let scene = common::parse(&format!(
        "[output]\ntolerance = 0.5\nframes = {frames}\nfps = 24\n[eye]\n{eye}\n{TILTED_LAMP}\n[[surface]]\nname = \"s\"\n{surface}\n[[projection]]\nprojector = \"lamp\"\nsurface = \"s\"\nresolution = [24, 18]\n[[illusion]]\nprojection = 0\nsolver = \"{solver}\"\n"
    ));
    let poses: Vec<Pose> = (0..frames).map(|f| scene.pose(f).unwrap()).collect();
    let def = scene.illusions[0].clone();
    let inputs: Vec<IllusionInput> = poses
        .iter()
        .map(|p| IllusionInput {
            projection: projection_input(&scene, p, def.projection, &BakeOptions::default()),
            view: p.eye,
            solver: def.solver,
        })
        .collect();
    let frames = bake_illusion_frames(&inputs);
    drop(inputs);
    Baked {
        scene,
        poses,
        frames,
    }
}

/// Checks the four properties of the issue on every shown triangle of every frame; returns the
/// number of shown triangles and of fallbacks.
fn check_properties(b: &Baked, name: &str) -> (usize, usize) {
    let mut shown = 0;
    let mut fallbacks = 0;
    let mut farthest = 0.0f64;
    for (f, (pose, frame)) in b.poses.iter().zip(&b.frames).enumerate() {
        let input = projection_input(&b.scene, pose, 0, &BakeOptions::default());
        let eye = pose.eye.position;
        let slide = &pose.projectors[0].frame;
        let mesh = &frame.mesh;
        assert_eq!(
            mesh.vertices.len(),
            3 * mesh.triangles.len(),
            "{name}: loose"
        );
        for (t, tri) in mesh.triangles.iter().enumerate() {
            assert_eq!(*tri, [3 * t as u32, 3 * t as u32 + 1, 3 * t as u32 + 2]);
            let v = tri.map(|i| mesh.vertices[i as usize]);
            assert!(
                v.iter().all(|v| v.at.point.is_finite() && v.uv.is_finite()),
                "{name} frame {f}: NaN in triangle {t}"
            );
            let Some(on) = frame.surface[t] else { continue };
            shown += 1;
            for k in 0..3 {
                // corner on the eye's ray through its surface point
                let x = v[k].at.point - eye;
                let r = (on[k].point - eye).normalize();
                let off = x.cross(r).length() / x.length();
                assert!(
                    off <= ON_RAY_REL,
                    "{name} frame {f} triangle {t}: corner {k} off its ray by {off:e} (relative)"
                );
                assert!(x.dot(r) > 0.0, "{name}: corner behind the eye");
                // no strays: every corner lies between the eye and its surface point (true of
                // these scenes, where the picture on the surface is larger than the slide)
                let ratio = x.length() / (on[k].point - eye).length();
                farthest = farthest.max(ratio);
                assert!(
                    ratio < 1.0,
                    "{name} frame {f} triangle {t}: corner {k} at {ratio} of its surface point's depth"
                );
                // the eye's ray through the corner meets the surface where the exact UV is the
                // corner's UV
                // (a cast, or Newton along the ray where the point is on the domain's edge
                // and the cast's bracket misses it; `sees` below checks nothing is in front)
                let hit = input
                    .surface
                    .cast_ray(&Ray::new(eye, x), (0.0, f64::INFINITY), input.intersect)
                    .map(|h| h.at)
                    .or_else(|| input.surface.pin_to_line(eye, x, &on[k]).map(|p| p.1))
                    .unwrap_or_else(|| {
                        panic!(
                            "{name} frame {f} triangle {t}: the eye ray through corner {k} at {} misses (surface point {})",
                            v[k].at.point, on[k].point
                        )
                    });
                let uv = input.exact_uv(hit.point).expect("beyond the slide");
                let d = ((uv - v[k].uv) * input.texels).length();
                assert!(
                    d <= SEEN_UV_TEXELS,
                    "{name} frame {f} triangle {t}: the eye sees UV {uv} through corner {k} with UV {} ({d:e} texels)",
                    v[k].uv
                );
                // E sees the surface point
                assert!(
                    sees(pose, &input, &on[k]),
                    "{name} frame {f} triangle {t}: E cannot see surface corner {k} at {}",
                    on[k].point
                );
            }
            let centroid = input.surface.blend(&[
                (&on[0], 1.0 / 3.0),
                (&on[1], 1.0 / 3.0),
                (&on[2], 1.0 / 3.0),
            ]);
            assert!(
                sees(pose, &input, &centroid),
                "{name} frame {f} triangle {t}: E cannot see its surface triangle's centre"
            );
            if frame.fell_back[t] {
                fallbacks += 1;
                continue;
            }
            // congruent to the slide triangle
            for (i, j) in [(0, 1), (1, 2), (2, 0)] {
                let a = (slide.point_at(v[i].uv) - slide.point_at(v[j].uv)).length();
                let c = (v[i].at.point - v[j].at.point).length();
                let rel = (c - a).abs() / a;
                // plus the rounding of the corners' coordinates, which dominates only for the
                // tiny edges of border slivers (micrometres, far below a texel)
                let floor = ROUNDING_ULPS
                    * f64::EPSILON
                    * v[i].at.point.length().max(v[j].at.point.length())
                    / a;
                assert!(
                    rel <= CONGRUENT_REL + floor,
                    "{name} frame {f} triangle {t}: edge {i}{j} is {c}, slide {a} (relative {rel:e})"
                );
            }
        }
    }
    eprintln!(
        "{name}: {shown} shown triangles, {fallbacks} fallbacks, farthest corner at {farthest:.3} of its surface point's depth"
    );
    (shown, fallbacks)
}

/// An independent visibility check: lit side faces E, inside the view, nothing in between.
fn sees(
    pose: &Pose,
    input: &slidecast::bake::projection::ProjectionInput,
    at: &SurfacePoint,
) -> bool {
    let e = &pose.eye;
    let p = at.point;
    let n = if at.normal.dot(input.light - p) >= 0.0 {
        at.normal
    } else {
        -at.normal
    };
    if n.dot(e.position - p) <= 0.0 {
        return false;
    }
    let fwd = (e.target - e.position).normalize();
    let right = fwd.cross(e.up).normalize();
    let up = right.cross(fwd);
    let d = p - e.position;
    let z = d.dot(fwd);
    let ty = (0.5 * e.yfov).tan();
    if !(z > 0.0
        && d.dot(up).abs() <= z * ty * 1.000001
        && d.dot(right).abs() <= z * ty * e.aspect * 1.000001)
    {
        return false;
    }
    let end = 1.0 - 1e-6 * input.surface.scale() / d.length();
    input
        .surface
        .cast_ray(&Ray::through(e.position, p), (0.0, end), input.intersect)
        .is_none()
}

fn summary(b: &Baked, name: &str) {
    for (f, fr) in b.frames.iter().enumerate() {
        let s = &fr.mesh.stats;
        eprintln!(
            "{name} frame {f}: {} triangles, error max {:.3} p99 {:.3}, unconverged {}, p3p fallbacks {}, error fallbacks {}, rounds {}",
            s.triangles,
            s.error_max,
            s.error_p99,
            s.unconverged,
            s.p3p_fallbacks,
            s.error_fallbacks,
            s.rounds
        );
    }
}

#[test]
fn a_sheet_seen_from_the_eye_is_a_cloud_of_congruent_triangles_on_the_eye_rays() {
    let b = bake(
        "position = [14, -18, 11]\ntarget = [0, 0, 0]",
        WAVY_SHEET,
        "lambda-twist",
        1,
    );
    summary(&b, "sheet");
    let (shown, fallbacks) = check_properties(&b, "sheet");
    assert!(shown > 1000, "only {shown} triangles");
    assert_eq!(fallbacks, 0);
}

#[test]
fn a_ball_shows_only_the_part_the_eye_sees() {
    let b = bake(
        "position = [15, -19, 10]\ntarget = [0, 0, 1]",
        BALL,
        "lambda-twist",
        1,
    );
    summary(&b, "ball");
    let (shown, fallbacks) = check_properties(&b, "ball");
    assert!(shown > 1000, "only {shown} triangles");
    assert_eq!(fallbacks, 0);
    let s = &b.frames[0].mesh.stats;
    assert!(s.error_max <= 0.5 + 1e-12 || s.unconverged > 0, "{s:?}");
}

#[test]
fn the_quartic_solver_gives_the_same_properties_and_counts_its_fallbacks() {
    let b = bake(
        "position = [14, -18, 11]\ntarget = [0, 0, 0]",
        WAVY_SHEET,
        "quartic",
        1,
    );
    summary(&b, "sheet/quartic");
    let (shown, fallbacks) = check_properties(&b, "sheet/quartic");
    assert!(shown > 1000, "only {shown} triangles");
    let stats = &b.frames[0].mesh.stats;
    assert_eq!(stats.p3p_fallbacks as usize, fallbacks, "counted as found");
    assert_eq!(stats.method, "quartic");
}

#[test]
fn a_grazing_eye_over_the_sheet_gives_no_nan_no_strays_and_counts_fallbacks() {
    // the eye barely above the sheet's crests: much of it is hidden or seen at grazing angles
    let b = bake(
        "position = [13, -17, 1.6]\ntarget = [0, 0, 0]\nfov = 60",
        WAVY_SHEET,
        "lambda-twist",
        1,
    );
    summary(&b, "grazing");
    let (shown, fallbacks) = check_properties(&b, "grazing");
    assert!(shown > 100, "only {shown} triangles");
    assert_eq!(b.frames[0].mesh.stats.p3p_fallbacks as usize, fallbacks);
}

#[test]
fn a_near_eye_over_the_sheet_gives_no_nan_no_strays_and_counts_fallbacks() {
    // the eye a metre above the sheet, inside the lit area: wide ray pyramids, large angles
    let b = bake(
        "position = [0.5, -1.0, 2.2]\ntarget = [0.5, 1, 0]\nfov = 90",
        WAVY_SHEET,
        "lambda-twist",
        1,
    );
    summary(&b, "near eye");
    let (shown, fallbacks) = check_properties(&b, "near eye");
    assert!(shown > 100, "only {shown} triangles");
    assert_eq!(b.frames[0].mesh.stats.p3p_fallbacks as usize, fallbacks);
}

#[test]
fn a_clip_keeps_one_triangle_list_and_collapses_what_is_hidden() {
    // the eye circles, so parts of the ball come into view and leave it
    let b = bake(
        "position = [\"15*cos(4*t) + 2\", \"-19 + 15*sin(4*t)\", 10]\ntarget = [0, 0, 1]",
        BALL,
        "lambda-twist",
        4,
    );
    summary(&b, "clip");
    check_properties(&b, "clip");
    let first = &b.frames[0].mesh;
    let mut collapsed = 0;
    for fr in &b.frames[1..] {
        assert_eq!(fr.mesh.triangles, first.triangles, "same triangles");
        let uvs =
            |m: &slidecast::bake::BakedMesh| m.vertices.iter().map(|v| v.uv).collect::<Vec<_>>();
        assert_eq!(uvs(&fr.mesh), uvs(first), "same UVs");
    }
    for fr in &b.frames {
        for (t, on) in fr.surface.iter().enumerate() {
            if on.is_none() {
                let p = [0, 1, 2].map(|k| fr.mesh.vertices[3 * t + k].at.point);
                assert!(
                    p[0] == p[1] && p[1] == p[2],
                    "hidden triangle {t} not collapsed"
                );
                collapsed += 1;
            }
        }
    }
    assert!(
        collapsed > 0,
        "the circling eye should hide some triangles in some frame"
    );
    // the cloud moves with the eye, so the frames are morph targets, not a still
    assert!(
        b.frames[1]
            .mesh
            .vertices
            .iter()
            .zip(&first.vertices)
            .any(|(a, b)| a.at.point != b.at.point)
    );
}

/// Largest texture error (texels) of a placement at the bake's seven samples, measured
/// independently: the eye's ray through each sample, its first hit, that point's exact UV.
fn placement_error(
    input: &slidecast::bake::projection::ProjectionInput,
    eye: glam::DVec3,
    x: [glam::DVec3; 3],
    uv: [glam::DVec2; 3],
) -> Option<f64> {
    let mut worst = 0.0f64;
    for w in slidecast::bake::error::SAMPLES {
        let p = x[0] * w[0] + x[1] * w[1] + x[2] * w[2];
        let shown = uv[0] * w[0] + uv[1] * w[1] + uv[2] * w[2];
        let hit = input.surface.cast_ray(
            &Ray::new(eye, p - eye),
            (0.0, f64::INFINITY),
            input.intersect,
        )?;
        let truth = input.exact_uv(hit.at.point)?;
        worst = worst.max(((truth - shown) * input.texels).length());
    }
    Some(worst)
}

#[test]
fn the_chosen_placement_is_the_one_with_the_lower_texture_error() {
    let b = bake(
        "position = [14, -18, 11]\ntarget = [0, 0, 0]",
        WAVY_SHEET,
        "lambda-twist",
        1,
    );
    let pose = &b.poses[0];
    let input = projection_input(&b.scene, pose, 0, &BakeOptions::default());
    let eye = pose.eye.position;
    let slide = &pose.projectors[0].frame;
    let fr = &b.frames[0];
    let (mut compared, mut two) = (0, 0);
    for t in (0..fr.mesh.triangles.len()).step_by(7) {
        let Some(on) = fr.surface[t] else { continue };
        let v = [0, 1, 2].map(|k| fr.mesh.vertices[3 * t + k]);
        // away from the eye's silhouettes, where the bake measures along the normal instead
        if on
            .iter()
            .any(|p| (eye - p.point).normalize().dot(p.normal).abs() < 0.3)
        {
            continue;
        }
        let uv = v.map(|v| v.uv);
        let side = |i: usize, j: usize| (slide.point_at(uv[i]) - slide.point_at(uv[j])).length();
        let rays = on.map(|p| p.point - eye);
        let sols = slidecast::geom::p3p::solve_lambda_twist(
            rays[0],
            rays[1],
            rays[2],
            side(0, 1),
            side(1, 2),
            side(2, 0),
        );
        // (a sample whose ray misses at the domain's edge: not comparable)
        let Some(chosen) = placement_error(&input, eye, v.map(|v| v.at.point), uv) else {
            continue;
        };
        let mut best = f64::INFINITY;
        for s in sols.iter() {
            let d = [s.x, s.y, s.z];
            let x = [0, 1, 2].map(|k| eye + rays[k].normalize() * d[k]);
            if let Some(e) = placement_error(&input, eye, x, uv) {
                best = best.min(e);
            }
        }
        two += (sols.len() > 1) as usize;
        compared += 1;
        assert!(
            chosen <= best + 1e-6,
            "triangle {t}: chosen placement's error {chosen} texels, another's {best}"
        );
    }
    assert!(
        compared > 200 && two > 100,
        "compared {compared}, with two placements {two}"
    );
}
