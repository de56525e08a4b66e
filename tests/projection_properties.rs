//! Properties of the projection bake that would be false if the geometry were wrong, on every
//! surface kind and both methods, with fixed scenes.

mod common;

use glam::{DVec2, DVec3};
use slidecast::bake::BakedMesh;
use slidecast::geom::Ray;
use slidecast::run::{BakeOptions, bake_projections};
use slidecast::scene::Scene;
use slidecast::scene::pose::Pose;
use slidecast::surface::IntersectMethod;

use common::scenes::{TILTED_LAMP, WAVY_SHEET};

/// The output and the eye of every scene here (the lamp is [`TILTED_LAMP`]).
const HEADER: &str = r#"
[output]
tolerance = 0.5
[eye]
position = [14, -18, 11]
target = [0, 0, 0]"#;

/// A narrow tall hump on a sheet, whose cast shadow and edge cut the picture.
const HUMP: &str = "kind = \"graph\"\nz = \"3*exp(-((x)^2 + (y + 2)^2))\"\nx = [-5, 5]\ny = [-6, 6]\nresolution = [48, 36]";

/// The scene text: the header, the lamp, `surface` (the keys of the surface table named "s") and
/// its projection by `method` with the further keys `projection`.
fn scene_text(surface: &str, method: &str, projection: &str) -> String {
    format!(
        "{HEADER}{TILTED_LAMP}\n[[surface]]\nname = \"s\"\n{surface}\n[[projection]]\nprojector = \"lamp\"\nsurface = \"s\"\nmethod = \"{method}\"\n{projection}\n"
    )
}

/// The scene of `text`, its pose at frame 0 and its first projection baked with `options`.
fn bake_text(text: &str, options: &BakeOptions) -> (Scene, Pose, BakedMesh) {
    let scene = common::parse(text);
    let pose = scene.pose(0).unwrap();
    let mesh = bake_projections(&scene, &pose, options).remove(0).1;
    (scene, pose, mesh)
}

/// Bakes `surface` (a [[surface]] table named "s") with `method`, returning the scene and pose.
fn bake(surface: &str, method: &str, extra: &str) -> (Scene, Pose, BakedMesh) {
    let projection = format!("resolution = [24, 18]\n{extra}");
    bake_text(
        &scene_text(surface, method, &projection),
        &BakeOptions::default(),
    )
}

/// A surface's signed distance, computed here from its own numbers.
type Distance = Box<dyn Fn(DVec3) -> f64>;

/// Surfaces with an independent implicit distance function to check "on the surface".
fn kinds() -> Vec<(&'static str, String, Distance)> {
    vec![
        (
            "graph",
            WAVY_SHEET.into(),
            Box::new(|p: DVec3| p.z - (0.6 * (0.8 * p.x).sin() + 0.4 * (0.9 * p.y).cos())),
        ),
        (
            "quartic",
            "kind = \"quartic\"\ncx = [0.002, 0, -0.05, 0.1]\ncy = [0.003, 0.01, -0.08, 0]\nd = 0.5\nx = [-8, 8]\ny = [-6, 6]".into(),
            Box::new(|p: DVec3| {
                let f = 0.002 * p.x.powi(4) - 0.05 * p.x * p.x + 0.1 * p.x + 0.003 * p.y.powi(4) + 0.01 * p.y.powi(3) - 0.08 * p.y * p.y + 0.5;
                p.z - f
            }),
        ),
        ("sphere", "kind = \"sphere\"\ncenter = [0, 0, 1]\nradius = 3".into(), Box::new(|p: DVec3| (p - DVec3::new(0.0, 0.0, 1.0)).length() - 3.0)),
        (
            "torus",
            "kind = \"torus\"\ncenter = [0, 0, 0.5]\naxis = [0.2, -0.3, 1]\nmajor = 3\nminor = 1".into(),
            Box::new(|p: DVec3| {
                let a = DVec3::new(0.2, -0.3, 1.0).normalize();
                let q = p - DVec3::new(0.0, 0.0, 0.5);
                let along = q.dot(a);
                let radial = (q - a * along).length();
                ((radial - 3.0).powi(2) + along * along).sqrt() - 1.0
            }),
        ),
        (
            "plane",
            "kind = \"plane\"\ncenter = [0, 0, 0]\nnormal = [0.1, -0.2, 1]\nsize = [30, 30]".into(),
            Box::new(|p: DVec3| p.dot(DVec3::new(0.1, -0.2, 1.0).normalize())),
        ),
        (
            "box",
            "kind = \"box\"\ncenter = [0, 0, 0]\nsize = [5, 4, 3]\ntransform = { rotate = [0, 0, 30] }".into(),
            Box::new(|p: DVec3| {
                let r = glam::DQuat::from_rotation_z(-30f64.to_radians()) * p;
                let q = r.abs() - DVec3::new(2.5, 2.0, 1.5);
                q.max_element().min(0.0) + q.max(DVec3::ZERO).length()
            }),
        ),
        (
            "parametric",
            "kind = \"parametric\"\nx = \"u\"\ny = \"3*cos(v)\"\nz = \"3*sin(v) - 1\"\nu = [-6, 6]\nv = [0, 3.14159]\nresolution = [24, 24]".into(),
            Box::new(|p: DVec3| (DVec2::new(p.y, p.z + 1.0)).length() - 3.0),
        ),
    ]
}

fn check_uv_and_placement(scene: &Scene, pose: &Pose, mesh: &BakedMesh, what: &str) {
    let _ = scene;
    let proj = &pose.projectors[0];
    assert!(!mesh.triangles.is_empty(), "{what}: nothing lit");
    for v in &mesh.vertices {
        let (uv, s) = proj
            .frame
            .project(proj.light, v.at.point)
            .unwrap_or_else(|| panic!("{what}: vertex behind the lamp"));
        // UVs are fractions of the slide, so 1e-9 in UV is 1e-9 of the slide size.
        assert!(
            (uv - v.uv).length() <= 1e-9,
            "{what}: UV {} but the exact projection is {} (off by {:e})",
            v.uv,
            uv,
            (uv - v.uv).length()
        );
        assert!(
            s <= 1.0 + 1e-12,
            "{what}: vertex in front of the slide plane (s = {s})"
        );
        assert!(
            v.uv.x >= -1e-12 && v.uv.x <= 1.0 + 1e-12 && v.uv.y >= -1e-12 && v.uv.y <= 1.0 + 1e-12,
            "{what}: UV {} outside the slide",
            v.uv
        );
    }
}

#[test]
fn every_lit_vertex_has_the_exact_uv_and_lies_on_its_surface() {
    for (name, table, distance) in kinds() {
        for method in ["slide", "surface"] {
            let (scene, pose, mesh) = bake(&table, method, "");
            let what = format!("{name}/{method}");
            check_uv_and_placement(&scene, &pose, &mesh, &what);
            let scale = pose.surfaces[0].scale();
            let worst = mesh
                .vertices
                .iter()
                .map(|v| distance(v.at.point).abs())
                .fold(0.0, f64::max);
            assert!(
                worst <= 1e-9 * scale,
                "{what}: a lit vertex is {worst:e} off the surface (scale {scale})"
            );
        }
    }
}

#[test]
fn a_plane_that_catches_the_whole_slide_receives_exactly_the_slide() {
    for method in ["slide", "surface"] {
        let (_, _, mesh) = bake(
            "kind = \"plane\"\ncenter = [0, 0, 0]\nnormal = [0.1, -0.2, 1]\nsize = [40, 40]\nresolution = [16, 16]",
            method,
            "",
        );
        let area: f64 = mesh
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|k| mesh.vertices[k as usize].uv);
                0.5 * (b - a).perp_dot(c - a).abs()
            })
            .sum();
        assert!(
            (area - 1.0).abs() <= 1e-9,
            "{method}: UV area {area} (off by {:e})",
            area - 1.0
        );
    }
}

#[test]
fn no_vertex_in_cast_shadow_is_lit() {
    // A box standing on a sheet between the lamp and the sheet: its shadow falls on the sheet.
    let table = "kind = \"mesh\"\nfile = \"meshes/icosphere.obj\"\ntransform = { translate = [0, -2, 2.5], scale = 1.5 }";
    let mut checked = 0;
    for (surface, method) in [(table, "surface"), (table, "slide")] {
        let (_, pose, mesh) = bake(surface, method, "");
        let s = &pose.surfaces[0];
        let light = pose.projectors[0].light;
        for v in &mesh.vertices {
            let ray = Ray::through(light, v.at.point);
            let margin = 1e-7;
            if let Some(hit) = s.cast_ray(&ray, (0.0, 1.0 - margin), IntersectMethod::Exact) {
                panic!(
                    "{method}: vertex {} is lit but the surface hides it from the lamp at t = {}",
                    v.at.point, hit.t
                );
            }
            checked += 1;
        }
    }
    assert!(checked > 100);
}

#[test]
fn shadows_on_a_sheet_from_an_occluding_hump_stay_unlit() {
    // A narrow tall hump casts a shadow onto the sheet behind it.
    let table = "kind = \"graph\"\nz = \"3*exp(-((x)^2 + (y + 2)^2))\"\nx = [-8, 8]\ny = [-6, 6]\nresolution = [48, 36]";
    for method in ["slide", "surface"] {
        let (_, pose, mesh) = bake(table, method, "");
        let s = &pose.surfaces[0];
        let light = pose.projectors[0].light;
        let mut hidden_hits = 0;
        for v in &mesh.vertices {
            let ray = Ray::through(light, v.at.point);
            let (_, s_slide) = pose.projectors[0].frame.project(light, v.at.point).unwrap();
            if let Some(hit) = s.cast_ray(&ray, (s_slide, 1.0 - 1e-7), IntersectMethod::Robust) {
                // A border vertex's ray grazes the occluder (the border is where it is tangent);
                // within 0.6 degrees of tangency the re-cast may find the tangent point itself.
                let cos = ray.dir.normalize().dot(hit.at.normal).abs();
                if (hit.at.point - v.at.point).length() > 1e-6 && cos > 1e-2 {
                    eprintln!(
                        "{method}: vertex {} uv {} hidden at t {} cos {cos:e}",
                        v.at.point, v.uv, hit.t
                    );
                    hidden_hits += 1;
                }
            }
        }
        assert_eq!(
            hidden_hits, 0,
            "{method}: {hidden_hits} lit vertices are hidden from the lamp"
        );
        assert!(
            mesh.stats.border_edges > 0,
            "{method}: the hump's shadow border was not found"
        );
    }
}

#[test]
fn measured_error_meets_the_tolerance_and_refinement_is_what_gets_it_there() {
    let table =
        "kind = \"graph\"\nz = \"0.6*sin(0.8*x) + 0.4*cos(0.9*y)\"\nx = [-8, 8]\ny = [-6, 6]";
    for method in ["slide", "surface"] {
        let (_, _, refined) = bake(table, method, "");
        assert!(
            refined.stats.error_max <= 0.5,
            "{method}: error {} above the tolerance",
            refined.stats.error_max
        );
        assert_eq!(refined.stats.unconverged, 0);
        let text = scene_text(
            &format!("{table}\nresolution = [6, 5]"),
            method,
            "resolution = [6, 5]",
        );
        let (_, _, coarse) = bake_text(
            &text,
            &BakeOptions {
                no_refine: true,
                ..Default::default()
            },
        );
        assert!(
            coarse.stats.error_max > 2.0,
            "{method}: a 6 x 5 grid unrefined already meets the tolerance ({}), so the test shows nothing",
            coarse.stats.error_max
        );
    }
}

/// Lit area in UV space (the part of the slide that lands on the surface).
fn uv_area(mesh: &BakedMesh) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|k| mesh.vertices[k as usize].uv);
            0.5 * (b - a).perp_dot(c - a).abs()
        })
        .sum()
}

#[test]
fn the_shadow_border_does_not_depend_on_the_grid() {
    // The hump's cast shadow and the sheet's edge cut the picture; the lit part of the slide must
    // come out the same from a 4 x 3 slide grid as from a 64 x 48 one, because the border is
    // found exactly on every edge and border triangles are split down to a few texels.
    let area = |res: &str, method: &str| {
        let text = scene_text(HUMP, method, &format!("resolution = {res}"));
        let (_, _, mesh) = bake_text(&text, &BakeOptions::default());
        assert!(mesh.stats.border_edges > 0);
        uv_area(&mesh)
    };
    let coarse = area("[4, 3]", "slide");
    let fine = area("[64, 48]", "slide");
    assert!(
        coarse < 0.98,
        "the shadow and the sheet's edge should take part of the slide ({coarse})"
    );
    assert!(
        (coarse - fine).abs() < 2e-4,
        "lit UV area {coarse} on a 4 x 3 grid against {fine} on 64 x 48"
    );
}

#[test]
fn slide_and_surface_methods_light_the_same_part_of_the_slide() {
    // Two independent routes to the lit region (rays from the lamp with break searches, and the
    // surface's triangles clipped and cut at the shadow border) must agree on its UV area.
    let area = |method: &str| {
        uv_area(&bake_text(&scene_text(HUMP, method, ""), &BakeOptions::default()).2)
    };
    let (slide, surface) = (area("slide"), area("surface"));
    assert!(
        (slide - surface).abs() < 1e-3,
        "lit UV area: slide method {slide}, surface method {surface}"
    );
}

#[test]
fn a_clip_of_a_waving_sheet_shares_one_triangulation_with_exact_uvs_in_every_frame() {
    use slidecast::bake::projection::bake_projection_clip;
    use slidecast::run::projection_input;
    // The whole picture lands on the sheet in every frame (no misses, no shadows), so the slide
    // method's shared triangulation gives every frame the same triangles and UVs.
    let text = format!(
        "{HEADER}{TILTED_LAMP}\n[output]\nframes = 8\nfps = 4\n[[surface]]\nname = \"s\"\nkind = \"graph\"\nz = \"0.4*sin(0.8*x + 2*t) + 0.3*cos(0.7*y - 1.5*t)\"\nx = [-14, 14]\ny = [-14, 14]\nresolution = [32, 32]\n[[projection]]\nprojector = \"lamp\"\nsurface = \"s\"\nmethod = \"slide\"\nresolution = [16, 12]\n"
    )
    .replacen("[output]\ntolerance = 0.5\n", "", 1)
    .replacen("[output]\n", "[output]\ntolerance = 0.5\n", 1);
    let scene = common::parse(&text);
    assert_eq!(scene.output.frames, 8);
    let poses: Vec<_> = (0..8).map(|f| scene.pose(f).unwrap()).collect();
    let inputs: Vec<_> = poses
        .iter()
        .map(|p| projection_input(&scene, p, 0, &BakeOptions::default()))
        .collect();
    let clip = bake_projection_clip(&inputs);
    assert_eq!(clip.len(), 8);
    let first = &clip[0];
    assert!(first.stats.rounds > 0, "the clip was not refined");
    for (f, mesh) in clip.iter().enumerate() {
        assert_eq!(
            mesh.triangles, first.triangles,
            "frame {f}: triangles differ"
        );
        assert!(
            mesh.vertices
                .iter()
                .zip(&first.vertices)
                .all(|(a, b)| a.uv == b.uv),
            "frame {f}: UVs differ"
        );
        assert!(
            mesh.stats.error_max <= 0.5,
            "frame {f}: error {}",
            mesh.stats.error_max
        );
        let proj = &poses[f].projectors[0];
        let t = poses[f].t;
        for v in &mesh.vertices {
            let uv = proj.frame.project(proj.light, v.at.point).unwrap().0;
            assert!(
                (uv - v.uv).length() <= 1e-9,
                "frame {f}: UV off by {:e}",
                (uv - v.uv).length()
            );
            let p = v.at.point;
            let z = 0.4 * (0.8 * p.x + 2.0 * t).sin() + 0.3 * (0.7 * p.y - 1.5 * t).cos();
            assert!(
                (p.z - z).abs() <= 1e-9 * 40.0,
                "frame {f}: vertex {:e} off the sheet at t = {t}",
                p.z - z
            );
        }
    }
    // The sheet moves, so the frames' vertices do too.
    assert!(
        clip[3]
            .vertices
            .iter()
            .zip(&first.vertices)
            .any(|(a, b)| (a.at.point - b.at.point).length() > 1e-3)
    );
}
