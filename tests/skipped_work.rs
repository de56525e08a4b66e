//! Work a scene does not need is not done: where it is proven that the lamp's rays meet a graph
//! at most once, no shadow rays are traced (surface method) and no break is searched between
//! slide rays that surely hit (slide method): the counters show it, and the result is the same
//! as with the work done.

mod common;

use glam::DVec3;
use slidecast::geom::Ray;
use slidecast::run::{BakeOptions, bake_projections};
use slidecast::surface::IntersectMethod;

/// A gently waving sheet under a steep lamp (the lamp sees all of it) and a hump under a low
/// lamp (it shadows the sheet behind it), with `method`.
fn scene(surface_z: &str, light: &str, method: &str, shadows: bool) -> String {
    // the slide 45 % of the way from the lamp to the origin
    let center = if light == STEEP {
        "[0, -3.3, 6.6]"
    } else {
        "[0, -6.05, 2.2]"
    };
    format!(
        r#"
[eye]
position = [14, -18, 11]
target = [0, 0, 0]
[[slide]]
name = "card"
size = [4, 3]
center = {center}
[[projector]]
name = "lamp"
light = {light}
slide = "card"
[[surface]]
name = "s"
kind = "graph"
z = "{surface_z}"
x = [-9, 9]
y = [-8, 10]
resolution = [48, 48]
[[projection]]
projector = "lamp"
surface = "s"
method = "{method}"
shadows = {shadows}
"#
    )
}

const WAVES: &str = "0.5*sin(x + 1.3*t) + 0.2*sin(2*x + 0.9*t) + 0.3*cos(y + 1.1*t)";
const HUMP: &str = "3*exp(-(x^2 + (y + 2)^2)/2)";
const STEEP: &str = "[0, -6, 12]";
const LOW: &str = "[0, -11, 4]";

fn bake(text: &str) -> slidecast::bake::BakedMesh {
    let scene = common::parse(text);
    let pose = scene.pose(0).unwrap();
    bake_projections(&scene, &pose, &BakeOptions::default())
        .remove(0)
        .1
}

#[test]
fn surface_method_traces_no_shadow_rays_where_the_lamp_sees_the_whole_graph() {
    let proven = bake(&scene(WAVES, STEEP, "surface", true));
    assert_eq!(proven.stats.single_hit_frames, 1);
    assert_eq!(proven.stats.rays, 0, "shadow rays were traced");
    // the same bake with shadows off (no rays either way) lights exactly the same triangles
    let unshadowed = bake(&scene(WAVES, STEEP, "surface", false));
    assert_eq!(proven.triangles, unshadowed.triangles);
    assert_eq!(proven.vertices, unshadowed.vertices);

    let hump = bake(&scene(HUMP, LOW, "surface", true));
    assert_eq!(
        hump.stats.single_hit_frames, 0,
        "a shadow-casting hump was 'proven'"
    );
    assert!(hump.stats.rays > 1000, "{} shadow rays", hump.stats.rays);
}

#[test]
fn slide_method_searches_no_breaks_where_every_ray_surely_hits() {
    let proven = bake(&scene(WAVES, STEEP, "slide", true));
    assert_eq!(proven.stats.single_hit_frames, 1);
    assert_eq!(proven.stats.border_edges, 0);
    assert_eq!(proven.stats.missed_rays, 0);
    // Only the grid and the refinement's midpoints were cast: one ray per slide vertex. The
    // grid is 65 x 49 here (the projection's default resolution is 64 x 48 cells).
    let slide_vertices = proven.vertices.len() as u64;
    assert_eq!(
        proven.stats.rays, slide_vertices,
        "break-search rays were cast"
    );
    let hump = bake(&scene(HUMP, LOW, "slide", true));
    assert_eq!(hump.stats.single_hit_frames, 0);
    assert!(
        hump.stats.border_edges > 0,
        "the hump's shadow border was not found"
    );
}

#[test]
fn a_proven_lamp_ray_crosses_the_graph_exactly_once() {
    // Sample rays from the lamp over the whole slab; where the proof says a ray surely hits,
    // march it finely and count sign changes of height-over-graph: exactly one, at the hit the
    // ray cast finds.
    let text = scene(WAVES, STEEP, "slide", true);
    let scene = common::parse(&text);
    let pose = scene.pose(0).unwrap();
    let surface = &pose.surfaces[0];
    let light = DVec3::new(0.0, -6.0, 12.0);
    let proof = surface
        .single_hit_from(light, &[])
        .expect("the steep lamp sees the sheet");
    let f = |x: f64, y: f64| 0.5 * (x).sin() + 0.2 * (2.0 * x).sin() + 0.3 * (y).cos();
    let mut sure = 0;
    for i in 0..40 {
        for j in 0..40 {
            let target = DVec3::new(
                -12.0 + 24.0 * i as f64 / 39.0,
                -11.0 + 24.0 * j as f64 / 39.0,
                0.0,
            );
            let ray = Ray::through(light, target);
            if !proof.surely_hits(&ray, 0.0) {
                continue;
            }
            sure += 1;
            let steps = 20_000;
            let mut crossings = Vec::new();
            let mut prev: Option<(f64, f64)> = None;
            for k in 0..=steps {
                let s = 2.0 * k as f64 / steps as f64;
                let p = ray.at(s);
                if !(-9.0..=9.0).contains(&p.x) || !(-8.0..=10.0).contains(&p.y) {
                    prev = None;
                    continue;
                }
                let g = p.z - f(p.x, p.y);
                if let Some((s0, g0)) = prev {
                    if (g0 > 0.0) != (g > 0.0) {
                        crossings.push(0.5 * (s0 + s));
                    }
                }
                prev = Some((s, g));
            }
            assert_eq!(
                crossings.len(),
                1,
                "ray to {target}: crossings {crossings:?}"
            );
            let hit = surface
                .cast_ray(&ray, (0.0, f64::INFINITY), IntersectMethod::Robust)
                .expect("a sure hit");
            assert!(
                (hit.t - crossings[0]).abs() < 2.0 / steps as f64,
                "{} vs {}",
                hit.t,
                crossings[0]
            );
        }
    }
    assert!(sure > 600, "only {sure} rays surely hit");
}

fn bake_file(text: &str) -> (slidecast::run::BakeReport, gltf::Document) {
    let dir = common::Dir::new();
    let scene = common::parse(text);
    let out = dir.path().join("t.glb");
    let options = BakeOptions {
        output: Some(out.clone()),
        ..BakeOptions::default()
    };
    let report = slidecast::run::bake_scene(&scene, &options).unwrap();
    let (doc, _, _) = gltf::import(&out).unwrap();
    (report, doc)
}

#[test]
fn a_part_that_does_not_move_is_baked_once_in_a_moving_scene() {
    // Only the eye moves: the sheet and its projection are baked and written once, the camera
    // is animated.
    let text = scene(WAVES, STEEP, "slide", true)
        .replace(WAVES, &WAVES.replace("*t", "*0"))
        .replace(
            "position = [14, -18, 11]",
            "position = [\"14 + t\", -18, 11]",
        )
        .replacen("[eye]", "[output]\nframes = 6\nfps = 24\n[eye]", 1);
    let (report, doc) = bake_file(&text);
    let item = &report.items[0];
    assert_eq!(item.frames, 1, "the static projection was baked per frame");
    assert_eq!(item.encoding, slidecast::run::Encoding::Still);
    let names: Vec<&str> = doc.nodes().filter_map(|n| n.name()).collect();
    assert!(
        names.contains(&"projection:lamp:s") && names.contains(&"surface:s"),
        "{names:?}"
    );
    let anim = doc.animations().next().expect("the eye's animation");
    let animated: Vec<&str> = anim
        .channels()
        .filter_map(|c| c.target().node().name())
        .collect();
    assert!(animated.iter().all(|n| *n == "eye"), "{animated:?}");
}

#[test]
fn surfaces_false_writes_no_surface_meshes() {
    let text = scene(WAVES, STEEP, "slide", true).replacen(
        "[eye]",
        "[output]\nsurfaces = false\n[eye]",
        1,
    );
    let (_, doc) = bake_file(&text);
    let names: Vec<&str> = doc.nodes().filter_map(|n| n.name()).collect();
    assert!(
        names.iter().all(|n| !n.starts_with("surface:")),
        "{names:?}"
    );
    assert_eq!(doc.meshes().count(), 1, "only the projection's mesh");
}

#[test]
fn rays_that_miss_a_surface_s_box_are_not_marched() {
    use std::sync::atomic::Ordering::Relaxed;
    let text = scene(WAVES, STEEP, "slide", true);
    let scene = common::parse(&text);
    let pose = scene.pose(0).unwrap();
    let s = &pose.surfaces[0];
    let b = s.bounds();
    let (cast0, out0) = (
        s.rays.cast.load(Relaxed),
        s.rays.outside_bounds.load(Relaxed),
    );
    // 100 rays passing above the sheet's box, 100 pointing away from it, 100 straight down into it
    let above = DVec3::new(0.0, 0.0, b.max.z + 1.0);
    for k in 0..100 {
        let a = k as f64 * 0.0628;
        let across = Ray::new(
            above + DVec3::new(-20.0, 0.0, 0.0),
            DVec3::new(1.0, a.sin(), 0.0),
        );
        assert!(
            s.cast_ray(&across, (0.0, f64::INFINITY), IntersectMethod::Robust)
                .is_none()
        );
        let away = Ray::new(above, DVec3::new(a.cos(), a.sin(), 1.0));
        assert!(
            s.cast_ray(&away, (0.0, f64::INFINITY), IntersectMethod::Robust)
                .is_none()
        );
        let down = Ray::new(
            above + DVec3::new(a.cos(), a.sin(), 0.0),
            DVec3::new(0.0, 0.0, -1.0),
        );
        assert!(
            s.cast_ray(&down, (0.0, f64::INFINITY), IntersectMethod::Robust)
                .is_some()
        );
    }
    assert_eq!(s.rays.cast.load(Relaxed) - cast0, 300);
    assert_eq!(
        s.rays.outside_bounds.load(Relaxed) - out0,
        200,
        "rays outside the box were marched"
    );
}
