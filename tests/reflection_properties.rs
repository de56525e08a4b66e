//! Properties of the reflection bake, checked against geometry computed here from the scene's
//! own numbers (not by the bake's code): on the sample mirror scenes (sphere, torus,
//! cylinder-like parametric, mesh, plane) every vertex lies on its mirror, the angle of
//! incidence equals the angle of reflection about the true normal and the reflected ray meets
//! the picture at the vertex's UV, every UV is inside the picture, and the measured error is
//! within the tolerance; a planar mirror shows exactly the part of the picture the mirrored eye
//! sees through it (fixed-seed random views); where the reflection is not real nothing is baked.

mod common;

use common::draw::SplitMix64;
use glam::{DVec2, DVec3};
use slidecast::bake::BakedMesh;
use slidecast::bake::reflection::{ReflectionInput, bake_reflection};
use slidecast::geom::{Similarity, SlideFrame};
use slidecast::run::{BakeOptions, reflection_input};
use slidecast::scene::pose::Pose;
use slidecast::scene::{Scene, SurfaceKind, Vector, load_scene};
use slidecast::surface::mesh_io::TriangleMesh;
use slidecast::surface::{PlaneSurface, PosedSurface, SurfaceParam};

/// UVs are exact to this fraction of the picture's size (the issue's figure).
const UV_EXACT: f64 = 1e-9;
/// Vertices lie on their mirror within this fraction of its size.
const ON_MIRROR: f64 = 1e-11;
/// UVs are inside the rectangle within this.
const IN_RECTANGLE: f64 = 1e-12;

fn scene(name: &str) -> Scene {
    load_scene(&common::sample(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn vector(v: &Vector) -> DVec3 {
    DVec3::new(
        v.xyz[0].expr.eval(&[0.0]),
        v.xyz[1].expr.eval(&[0.0]),
        v.xyz[2].expr.eval(&[0.0]),
    )
}

/// Angle-weighted vertex normals, computed here.
fn vertex_normals(m: &TriangleMesh) -> Vec<DVec3> {
    let mut acc = vec![DVec3::ZERO; m.positions.len()];
    for t in &m.triangles {
        let p = t.map(|k| m.positions[k as usize]);
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize();
        for c in 0..3 {
            let a = (p[(c + 1) % 3] - p[c]).angle_between(p[(c + 2) % 3] - p[c]);
            acc[t[c] as usize] += n * a;
        }
    }
    acc.into_iter().map(|n| n.normalize()).collect()
}

/// The true mirror: distance of a point from it and the true unit normal there, from the
/// scene's numbers.
struct Truth<'a> {
    kind: &'a SurfaceKind,
    surface: &'a PosedSurface,
    transform: Similarity,
    mesh_normals: Vec<DVec3>,
}

impl Truth<'_> {
    fn new<'a>(scene: &'a Scene, pose: &'a Pose, mirror: usize) -> Truth<'a> {
        let def = &scene.surfaces[mirror];
        let transform = def.transform.as_ref().map_or(Similarity::IDENTITY, |t| {
            Similarity::from_euler_degrees(
                vector(&t.translate),
                vector(&t.rotate),
                t.scale.expr.eval(&[0.0]),
            )
        });
        let mesh_normals = match &def.kind {
            SurfaceKind::Mesh { mesh, .. } => vertex_normals(mesh),
            _ => Vec::new(),
        };
        Truth {
            kind: &def.kind,
            surface: &pose.surfaces[mirror],
            transform,
            mesh_normals,
        }
    }

    /// `(distance from the mirror, true unit normal)` at point `p` with parameter `param`.
    fn at(&self, p: DVec3, param: SurfaceParam) -> (f64, DVec3) {
        match self.kind {
            SurfaceKind::Sphere { center, radius } => {
                let (c, r) = (vector(center), radius.expr.eval(&[0.0]));
                (((p - c).length() - r).abs(), (p - c).normalize())
            }
            SurfaceKind::Torus {
                center,
                axis,
                major,
                minor,
            } => {
                let (c, a) = (vector(center), vector(axis).normalize());
                let (big, small) = (major.expr.eval(&[0.0]), minor.expr.eval(&[0.0]));
                let q = p - c;
                let radial = (q - a * q.dot(a)).normalize();
                let tube = q - radial * big;
                ((tube.length() - small).abs(), tube.normalize())
            }
            SurfaceKind::Mesh { mesh, .. } => {
                // the nearest face, and the Phong normal from its barycentric coordinates
                let mut best = (f64::INFINITY, DVec3::ZERO);
                for t in &mesh.triangles {
                    let [a, b, c] = t.map(|k| self.transform.point(mesh.positions[k as usize]));
                    let n = (b - a).cross(c - a).normalize();
                    let d = (p - a).dot(n).abs();
                    let q = p - n * (p - a).dot(n);
                    let area = (b - a).cross(c - a).dot(n);
                    let w = DVec3::new(
                        (c - b).cross(q - b).dot(n) / area,
                        (a - c).cross(q - c).dot(n) / area,
                        (b - a).cross(q - a).dot(n) / area,
                    );
                    if w.min_element() < -1e-9 || d >= best.0 {
                        continue;
                    }
                    let [na, nb, nc] =
                        t.map(|k| self.transform.normal(self.mesh_normals[k as usize]));
                    best = (d, (na * w.x + nb * w.y + nc * w.z).normalize());
                }
                best
            }
            SurfaceKind::Plane { center, normal, .. } => {
                let n = vector(normal).normalize();
                ((p - vector(center)).dot(n).abs(), n)
            }
            _ => match param {
                // parametric: the patch point and du x dv at the vertex's own parameter
                SurfaceParam::Patch { patch, uv } => {
                    let e = self.surface.eval_patch(patch, uv).expect("in the domain");
                    let n = e.du.cross(e.dv).normalize();
                    ((e.point - p).length(), n)
                }
                SurfaceParam::Flat => panic!("a flat vertex on an analytic mirror"),
            },
        }
    }
}

struct Checked {
    worst_uv: f64,
    worst_angle: f64,
    worst_on: f64,
}

/// The per-vertex properties of a baked reflection.
fn check_vertices(name: &str, input: &ReflectionInput, truth: &Truth, mesh: &BakedMesh) -> Checked {
    let f: &SlideFrame = &input.picture;
    let size = f.width.max(f.height);
    let scale = input.mirror.scale();
    let mut c = Checked {
        worst_uv: 0.0,
        worst_angle: 0.0,
        worst_on: 0.0,
    };
    assert!(!mesh.vertices.is_empty(), "{name}: nothing baked");
    for (k, v) in mesh.vertices.iter().enumerate() {
        let p = v.at.point;
        let (off, n) = truth.at(p, v.at.param);
        assert!(
            off <= ON_MIRROR * scale,
            "{name}: vertex {k} at {p} is {off} off the mirror"
        );
        c.worst_on = c.worst_on.max(off / scale);
        assert!(
            (-IN_RECTANGLE..=1.0 + IN_RECTANGLE).contains(&v.uv.x)
                && (-IN_RECTANGLE..=1.0 + IN_RECTANGLE).contains(&v.uv.y),
            "{name}: vertex {k} has UV {} outside the picture",
            v.uv
        );
        // incidence: from the eye to p; the picture point the UV names
        let incoming = (p - input.eye).normalize();
        assert!(
            incoming.dot(n) < 0.0,
            "{name}: vertex {k} does not face the eye"
        );
        let s_uv = f.point_at(v.uv);
        let outgoing = (s_uv - p).normalize();
        let angle_in = (-incoming).angle_between(n);
        let angle_out = outgoing.angle_between(n);
        let coplanar = (-incoming).cross(n).dot(outgoing).abs();
        let angle_err = (angle_in - angle_out).abs().max(coplanar);
        c.worst_angle = c.worst_angle.max(angle_err);
        // the reflected ray, traced here, meets the picture at the vertex's UV
        let d = incoming - n * (2.0 * incoming.dot(n));
        let s = (f.center - p).dot(f.forward) / d.dot(f.forward);
        assert!(
            s > 0.0,
            "{name}: vertex {k}: the reflected ray runs away from the picture"
        );
        assert!(
            (p - f.center).dot(-f.forward) > 0.0,
            "{name}: vertex {k} is behind the picture"
        );
        let hit = p + d * s;
        let miss = (hit - s_uv).length() / size;
        c.worst_uv = c.worst_uv.max(miss);
        assert!(
            miss <= UV_EXACT,
            "{name}: vertex {k}: reflected ray meets the picture {miss} (of its size) from the UV {}",
            v.uv
        );
    }
    // the angles agree to what the UV's exactness allows (1e-9 of the picture over the distance)
    assert!(
        c.worst_angle <= 1e-8,
        "{name}: incidence and reflection angles differ by {} rad",
        c.worst_angle
    );
    for t in &mesh.triangles {
        assert!(t.iter().all(|&i| (i as usize) < mesh.vertices.len()));
    }
    c
}

fn bake_scene_reflection(file: &str) -> (Scene, Pose) {
    let s = scene(file);
    let pose = s.pose(0).expect("pose 0");
    (s, pose)
}

#[test]
fn sample_mirrors_are_exact_at_every_vertex_and_within_the_tolerance() {
    for file in [
        "mirror_ball.toml",
        "mirror_torus.toml",
        "mirror_vault.toml",
        "mirror_mesh.toml",
        "mirror_plane.toml",
    ] {
        let (scene, pose) = bake_scene_reflection(file);
        let input = reflection_input(&scene, &pose, 0, &BakeOptions::default()).expect("input");
        let mesh = bake_reflection(&input);
        let truth = Truth::new(&scene, &pose, scene.reflections[0].mirror);
        let c = check_vertices(file, &input, &truth, &mesh);
        let s = &mesh.stats;
        eprintln!(
            "{file}: {} triangles, error max {:.3} p99 {:.3} texels, {} rounds; worst UV miss {:.1e} of the picture, angle {:.1e} rad, off mirror {:.1e}",
            s.triangles, s.error_max, s.error_p99, s.rounds, c.worst_uv, c.worst_angle, c.worst_on
        );
        assert!(
            s.error_max <= input.tolerance,
            "{file}: measured error {} above the tolerance {}",
            s.error_max,
            input.tolerance
        );
        assert_eq!(s.unconverged, 0, "{file}: unconverged triangles");
        assert!(s.triangles > 0);
    }
}

/// A random unit vector: points of the cube [-1, 1]^3 drawn until one lies in the shell
/// 0.2 < |v| <= 1, normalised (three draws a try).
fn random_direction(rng: &mut SplitMix64) -> DVec3 {
    loop {
        let v = DVec3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        if v.length() > 0.2 && v.length() <= 1.0 {
            return v.normalize();
        }
    }
}

/// The chrome ball's texture error checked here at random points of every baked triangle: the
/// true point is the eye's ray's hit with the sphere (solved here), its UV by reflecting here.
#[test]
fn ball_error_at_random_points_stays_near_the_tolerance() {
    let (scene, pose) = bake_scene_reflection("mirror_ball.toml");
    let input = reflection_input(&scene, &pose, 0, &BakeOptions::default()).expect("input");
    let mesh = bake_reflection(&input);
    let SurfaceKind::Sphere { center, radius } = &scene.surfaces[0].kind else {
        panic!("a sphere")
    };
    let (c, r) = (vector(center), radius.expr.eval(&[0.0]));
    let f = &input.picture;
    let mut rng = SplitMix64::new(7);
    let mut worst: f64 = 0.0;
    for t in &mesh.triangles {
        let v = t.map(|k| mesh.vertices[k as usize]);
        for _ in 0..8 {
            let (a, b) = (rng.unit(), rng.unit());
            let (a, b) = if a + b > 1.0 {
                (1.0 - a, 1.0 - b)
            } else {
                (a, b)
            };
            let w = [1.0 - a - b, a, b];
            let flat = v[0].at.point * w[0] + v[1].at.point * w[1] + v[2].at.point * w[2];
            let shown = v[0].uv * w[0] + v[1].uv * w[1] + v[2].uv * w[2];
            // nearest hit of the eye's ray with the sphere
            let d = (flat - input.eye).normalize();
            let oc = input.eye - c;
            let bq = oc.dot(d);
            let disc = bq * bq - (oc.length_squared() - r * r);
            let q = input.eye + d * (-bq - disc.sqrt());
            let n = (q - c).normalize();
            let refl = d - n * (2.0 * d.dot(n));
            let s = (f.center - q).dot(f.forward) / refl.dot(f.forward);
            let exact = f.uv_of(q + refl * s);
            worst = worst.max(((exact - shown) * input.texels).length());
        }
    }
    eprintln!(
        "ball: random-point error max {worst:.3} texels (bake's own samples: {:.3})",
        mesh.stats.error_max
    );
    assert!(
        worst <= 1.5 * input.tolerance,
        "random-point error {worst} texels, tolerance {}",
        input.tolerance
    );
}

/// Area of a convex polygon clipped to the unit square (Sutherland-Hodgman, written here).
fn clipped_area(mut poly: Vec<DVec2>) -> f64 {
    for (axis, value, above) in [
        (0, 0.0, true),
        (0, 1.0, false),
        (1, 0.0, true),
        (1, 1.0, false),
    ] {
        let inside = |p: DVec2| {
            if above {
                p[axis] >= value
            } else {
                p[axis] <= value
            }
        };
        let mut out = Vec::new();
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            if inside(a) {
                out.push(a);
            }
            if inside(a) != inside(b) {
                let l = (value - a[axis]) / (b[axis] - a[axis]);
                out.push(a + (b - a) * l);
            }
        }
        poly = out;
        if poly.len() < 3 {
            return 0.0;
        }
    }
    area(&poly).abs()
}

fn area(poly: &[DVec2]) -> f64 {
    (0..poly.len())
        .map(|i| poly[i].perp_dot(poly[(i + 1) % poly.len()]))
        .sum::<f64>()
        * 0.5
}

#[test]
fn a_planar_mirror_shows_exactly_the_mirrored_eyes_view_of_the_picture() {
    let mut rng = SplitMix64::new(2026);
    let mut cases = 0;
    let mut full = 0;
    let mut partial = 0;
    while cases < 24 {
        let normal = random_direction(&mut rng);
        let center = DVec3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
        );
        let (w, h) = (rng.range(1.0, 4.0), rng.range(1.0, 4.0));
        let mirror = PosedSurface::new(
            "glass",
            Box::new(PlaneSurface::new(center, normal, w, h)),
            Similarity::IDENTITY,
        );
        let eye =
            center + (random_direction(&mut rng) + normal * 1.5).normalize() * rng.range(3.0, 8.0);
        let pic_center =
            center + (random_direction(&mut rng) + normal * 1.5).normalize() * rng.range(3.0, 8.0);
        let facing = (center - pic_center).normalize() + random_direction(&mut rng) * 0.3;
        let Ok(picture) = SlideFrame::new(
            pic_center,
            -facing,
            random_direction(&mut rng),
            0.0,
            rng.range(1.0, 5.0),
            rng.range(1.0, 5.0),
        ) else {
            continue;
        };
        // the mirror's corners; keep only views where the whole mirror reflects validly
        let corners = mirror.tessellate([1, 1]).vertices;
        let quad = [corners[0], corners[1], corners[3], corners[2]].map(|v| v.point);
        let mirrored = eye - normal * (2.0 * (eye - center).dot(normal));
        if (eye - center).dot(normal) <= 0.0
            || quad.iter().any(|&q| {
                (picture.center - q).dot(picture.forward) <= 0.0
                    || (q - mirrored).dot(picture.forward) <= 0.0
            })
        {
            continue;
        }
        // the exact visible part: the mirror seen from E' in the picture plane, clipped
        let uv_quad: Vec<DVec2> = quad
            .iter()
            .map(|&q| {
                let d = q - mirrored;
                let s = (picture.center - mirrored).dot(picture.forward) / d.dot(picture.forward);
                picture.uv_of(mirrored + d * s)
            })
            .collect();
        let exact = clipped_area(uv_quad);
        let input = ReflectionInput {
            mirror: &mirror,
            eye,
            picture,
            texels: DVec2::new(512.0, 512.0),
            resolution: [3, 2],
            reflectance: 1.0,
            tolerance: 0.5,
            refine: true,
        };
        let mesh = bake_reflection(&input);
        let baked: f64 = mesh
            .triangles
            .iter()
            .map(|t| area(&t.map(|k| mesh.vertices[k as usize].uv)).abs())
            .sum();
        assert!(
            (baked - exact).abs() <= 1e-9,
            "case {cases}: baked UV area {baked}, exact {exact}, difference {:e}",
            baked - exact
        );
        if exact > 1.0 - 1e-12 {
            full += 1;
        } else if exact > 0.0 {
            partial += 1;
        }
        cases += 1;
    }
    eprintln!("planar: {cases} views, {full} show the whole picture, {partial} part of it");
    assert!(
        partial >= 4,
        "the random views cut the picture in only {partial} cases"
    );
}

#[test]
fn where_the_reflection_is_not_real_nothing_is_baked() {
    let (scene, pose) = bake_scene_reflection("mirror_ball.toml");
    let input = reflection_input(&scene, &pose, 0, &BakeOptions::default()).expect("input");
    // the picture turned away from the ball
    let f = input.picture;
    let away = SlideFrame::new(f.center, -f.forward, DVec3::Z, 0.0, f.width, f.height).unwrap();
    let m = bake_reflection(&ReflectionInput {
        picture: away,
        ..input
    });
    assert_eq!(m.triangles.len(), 0, "a picture facing away is seen");
    // a flat mirror seen from behind
    let glass = PosedSurface::new(
        "glass",
        Box::new(PlaneSurface::new(DVec3::ZERO, DVec3::Y, 4.0, 3.0)),
        Similarity::IDENTITY,
    );
    let input = reflection_input(&scene, &pose, 0, &BakeOptions::default()).expect("input");
    let m = bake_reflection(&ReflectionInput {
        mirror: &glass,
        ..input
    });
    assert_eq!(m.triangles.len(), 0, "a mirror seen from its back reflects");
}

/// A concave cylinder (inner side, normals inward) with the picture's plane through the caustic:
/// the map folds. No baked triangle may straddle a fold: the orientation of every triangle's UVs
/// against its parameters agrees with the map's own orientation (the sign of its Jacobian,
/// computed here by differences of the exact map) at the triangle's centroid.
#[test]
fn a_concave_mirror_folds_are_never_drawn_across() {
    let text = r#"
[eye]
position = [0.3, 1, 1.6]
target = [0, -2, 1.5]
[[slide]]
name = "card"
size = [3, 2]
center = [0, -0.5, 1.5]
normal = [0, -1, 0]
[[surface]]
name = "bowl"
kind = "parametric"
x = "2*cos(v)"
y = "2*sin(v)"
z = "u"
u = [0, 3]
v = [-2.8, -0.34]
[[reflection]]
mirror = "bowl"
slide = "card"
resolution = [12, 24]
"#;
    let scene = common::parse(text);
    let pose = scene.pose(0).expect("pose");
    let input = reflection_input(&scene, &pose, 0, &BakeOptions::default()).expect("input");
    let mesh = bake_reflection(&input);
    let f = &input.picture;
    let exact = |p: DVec2| -> Option<DVec2> {
        // (u, v) -> (2 cos v, 2 sin v, u), inward normal
        let q = DVec3::new(2.0 * p.y.cos(), 2.0 * p.y.sin(), p.x);
        let n = DVec3::new(-p.y.cos(), -p.y.sin(), 0.0);
        let d = (q - input.eye).normalize();
        let r = d - n * (2.0 * d.dot(n));
        let s = (f.center - q).dot(f.forward) / r.dot(f.forward);
        (s > 0.0 && d.dot(n) < 0.0).then(|| f.uv_of(q + r * s))
    };
    let mut signs = [0usize; 2];
    let mut checked = 0;
    for t in &mesh.triangles {
        let v = t.map(|k| mesh.vertices[k as usize]);
        let params = v.map(|x| match x.at.param {
            SurfaceParam::Patch { uv, .. } => uv,
            SurfaceParam::Flat => panic!("flat vertex"),
        });
        let a_param = (params[1] - params[0]).perp_dot(params[2] - params[0]);
        let a_uv = (v[1].uv - v[0].uv).perp_dot(v[2].uv - v[0].uv);
        if a_uv.abs() < 1e-14 || a_param.abs() < 1e-14 {
            continue;
        }
        let c = (params[0] + params[1] + params[2]) / 3.0;
        let h = 1e-6;
        let (Some(xp), Some(xm), Some(yp), Some(ym)) = (
            exact(c + DVec2::X * h),
            exact(c - DVec2::X * h),
            exact(c + DVec2::Y * h),
            exact(c - DVec2::Y * h),
        ) else {
            continue;
        };
        let det = (xp - xm).perp_dot(yp - ym) / (4.0 * h * h);
        // skip the fold's immediate neighbourhood, where the difference quotient is unreliable
        let size = (params[1] - params[0])
            .length()
            .max((params[2] - params[0]).length());
        if det.abs() < 1e-3 * size {
            continue;
        }
        checked += 1;
        signs[(det > 0.0) as usize] += 1;
        assert_eq!(
            a_uv.signum() * a_param.signum(),
            det.signum(),
            "triangle {t:?} drawn across a fold: UV area {a_uv:e}, parameter area {a_param:e}, det J {det:e}"
        );
    }
    eprintln!(
        "concave mirror: {} triangles, {checked} checked, {} on one side of the fold and {} on the other; error max {:.3}, {} unconverged",
        mesh.triangles.len(),
        signs[0],
        signs[1],
        mesh.stats.error_max,
        mesh.stats.unconverged
    );
    assert!(
        signs[0] > 0 && signs[1] > 0,
        "the view has no fold: {signs:?}"
    );
    assert!(mesh.stats.error_max <= input.tolerance);
}

/// Animation: a moving eye makes the reflection a flipbook of per-frame polygons, each frame
/// within the tolerance; a still view over the same frames is baked once.
#[test]
fn a_moving_eye_bakes_a_flipbook_and_a_still_view_bakes_once() {
    use slidecast::run::{Encoding, bake_scene};
    let dir = common::Dir::new();
    for (eye, encoding, frames) in [
        ("[\"0.5*t\", -8, 2.5]", Encoding::Flipbook, 4),
        ("[0, -8, 2.5]", Encoding::Still, 1),
    ] {
        let text = format!(
            r#"
[output]
frames = 4
fps = 4
[eye]
position = {eye}
target = [0, 0, 1.5]
[[slide]]
name = "card"
size = [4, 3]
center = [0, -5, 5.5]
normal = [0, 5, -4]
[[surface]]
name = "ball"
kind = "sphere"
center = [0, 0, 1.5]
radius = 1.5
[[reflection]]
mirror = "ball"
slide = "card"
resolution = [24, 12]
"#
        );
        let scene = common::parse(&text);
        let report = bake_scene(
            &scene,
            &BakeOptions {
                output: Some(dir.path().join("anim.glb")),
                ..BakeOptions::default()
            },
        )
        .unwrap();
        let item = report
            .items
            .iter()
            .find(|i| i.node == "reflection:card:ball")
            .expect("the reflection item");
        assert_eq!(item.encoding, encoding, "eye {eye}");
        assert_eq!(item.frames, frames, "eye {eye}");
        assert!(item.stats.error_max <= scene.output.tolerance);
        let (doc, _, _) = gltf::import(dir.path().join("anim.glb")).unwrap();
        let nodes = doc
            .nodes()
            .filter(|n| {
                n.name()
                    .is_some_and(|s| s.starts_with("reflection:card:ball"))
            })
            .count();
        assert_eq!(nodes, frames, "eye {eye}: reflection nodes");
    }
}
