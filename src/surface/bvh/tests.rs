//! Tests of [`MeshBvh`] against brute force and by invariant, with fixed seeds: random rays agree
//! with a Möller-Trumbore loop over every triangle (icosphere, triangle soup, height field), rays
//! through the vertices and edges of closed meshes never slip through (watertightness), ties go
//! to the lowest triangle index, and bad input gives no hit and no NaN.

use super::*;
use crate::math::rng::SplitMix64;
use crate::surface::mesh_io::load_mesh;
use std::collections::HashMap;
use std::path::Path;

/// The draws these tests need beyond [`SplitMix64`]'s own.
trait Draws {
    /// A point with each coordinate uniform in `[lo, hi)`.
    fn vec(&mut self, lo: f64, hi: f64) -> DVec3;
    /// A direction from the unit ball, not shorter than 0.01 (by rejection).
    fn dir(&mut self) -> DVec3;
}

impl Draws for SplitMix64 {
    fn vec(&mut self, lo: f64, hi: f64) -> DVec3 {
        DVec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }

    fn dir(&mut self) -> DVec3 {
        loop {
            let v = self.vec(-1.0, 1.0);
            if v.length_squared() > 1e-4 && v.length_squared() <= 1.0 {
                return v;
            }
        }
    }
}

fn icosphere() -> TriangleMesh {
    load_mesh(&Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes/icosphere.obj")).unwrap()
}

/// `n x n` quads over [-1, 1]^2, z = 0.1 sin(3x) cos(2y): an open, gently waving sheet.
fn height_field(n: usize) -> TriangleMesh {
    let mut m = TriangleMesh::default();
    for j in 0..=n {
        for i in 0..=n {
            let x = -1.0 + 2.0 * i as f64 / n as f64;
            let y = -1.0 + 2.0 * j as f64 / n as f64;
            m.positions
                .push(DVec3::new(x, y, 0.1 * (3.0 * x).sin() * (2.0 * y).cos()));
        }
    }
    let v = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    for j in 0..n {
        for i in 0..n {
            m.triangles.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
            m.triangles.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
        }
    }
    m
}

/// The surface of the cube [-1, 1]^3, each face an `n x n` grid of axis-aligned quads,
/// welded along the cube's edges, outward windings: node boxes share faces with triangle
/// edges, the hard case for leaks.
fn grid_cube(n: i32) -> TriangleMesh {
    let mut m = TriangleMesh::default();
    let mut index: HashMap<[i32; 3], u32> = HashMap::new();
    let mut vid = |l: [i32; 3], m: &mut TriangleMesh| {
        *index.entry(l).or_insert_with(|| {
            m.positions.push(DVec3::from_array(
                l.map(|c| -1.0 + 2.0 * c as f64 / n as f64),
            ));
            m.positions.len() as u32 - 1
        })
    };
    for a in 0..3 {
        for side in [0, n] {
            let (mut b, mut c) = ((a + 1) % 3, (a + 2) % 3);
            if side == 0 {
                std::mem::swap(&mut b, &mut c);
            }
            for u in 0..n {
                for v in 0..n {
                    let l = |du: i32, dv: i32| {
                        let mut p = [0; 3];
                        p[a] = side;
                        p[b] = u + du;
                        p[c] = v + dv;
                        p
                    };
                    let q = [l(0, 0), l(1, 0), l(1, 1), l(0, 1)].map(|p| vid(p, &mut m));
                    m.triangles.push([q[0], q[1], q[2]]);
                    m.triangles.push([q[0], q[2], q[3]]);
                }
            }
        }
    }
    m
}

/// A soup of random, overlapping triangles of all sizes in [-1, 1]^3.
fn soup(rng: &mut SplitMix64, n: usize) -> TriangleMesh {
    let mut m = TriangleMesh::default();
    for _ in 0..n {
        let c = rng.vec(-1.0, 1.0);
        let s = 0.3 * rng.unit().powi(2);
        let base = m.positions.len() as u32;
        for _ in 0..3 {
            m.positions.push(c + rng.vec(-s, s));
        }
        m.triangles.push([base, base + 1, base + 2]);
    }
    m
}

/// Möller–Trumbore in f64, an independent reference: (t, u, v, |cos| of the ray and the
/// triangle's normal).
fn moller_trumbore(o: DVec3, d: DVec3, [a, b, c]: [DVec3; 3]) -> Option<(f64, f64, f64, f64)> {
    let e1 = b - a;
    let e2 = c - a;
    let p = d.cross(e2);
    let det = e1.dot(p);
    if det == 0.0 {
        return None;
    }
    let s = o - a;
    let u = s.dot(p) / det;
    let q = s.cross(e1);
    let v = d.dot(q) / det;
    let t = e2.dot(q) / det;
    let cos = (e1.cross(e2).normalize().dot(d.normalize())).abs();
    Some((t, u, v, cos))
}

/// Random rays with random intervals: the BVH agrees with brute force exactly (same `t`
/// bits, triangle and barycentrics) and with Möller–Trumbore to 1e-12 relative in `t` and in
/// the triangle, except for rays that are ambiguous for MT (within 1e-9 of an edge, or of
/// another hit, or grazing).
fn check_against_references(mesh: &TriangleMesh, rng: &mut SplitMix64, rays: usize) {
    let bvh = MeshBvh::build(mesh);
    assert_eq!(bvh.triangle_count(), mesh.triangles.len());
    let (mut hits, mut ambiguous) = (0, 0);
    for r in 0..rays {
        let o = rng.vec(-2.0, 2.0);
        let d = rng.dir() * rng.range(0.1, 10.0);
        let (t_min, t_max) = match r % 4 {
            0 => (0.0, f64::INFINITY),
            1 => (rng.range(-1.0, 0.5), rng.range(0.5, 3.0)),
            2 => (f64::NEG_INFINITY, rng.range(-1.0, 0.0)),
            _ => (f64::NEG_INFINITY, f64::INFINITY),
        };
        let got = bvh.cast_ray(o, d, t_min, t_max);
        let brute = cast_ray_brute_force(mesh, o, d, t_min, t_max);
        assert_eq!(got, brute, "ray {r}: BVH {got:?} vs brute force {brute:?}");
        assert_eq!(
            bvh.occluded(o, d, t_min, t_max),
            got.is_some(),
            "ray {r}: occluded"
        );

        // Möller–Trumbore reference.
        let mut mt: Vec<(f64, u32)> = Vec::new();
        let mut amb = false;
        for i in 0..mesh.triangles.len() {
            let tri = mesh.triangle_corners(i).unwrap();
            if let Some((t, u, v, cos)) = moller_trumbore(o, d, tri) {
                let w = 1.0 - u - v;
                let inside = u >= 0.0 && v >= 0.0 && w >= 0.0;
                let near_edge =
                    u.abs().min(v.abs()).min(w.abs()) < 1e-9 && u > -1e-9 && v > -1e-9 && w > -1e-9;
                let in_range = t > t_min && t < t_max;
                let near_bound = (t - t_min).abs() <= 1e-9 * t.abs().max(1.0)
                    || (t - t_max).abs() <= 1e-9 * t.abs().max(1.0);
                if (near_edge && (in_range || near_bound)) || (inside && near_bound) {
                    amb = true;
                }
                if inside && in_range {
                    if cos < 1e-4 {
                        amb = true;
                    }
                    mt.push((t, i as u32));
                }
            }
        }
        mt.sort_by(|a, b| a.0.total_cmp(&b.0));
        if mt.len() >= 2 && (mt[1].0 - mt[0].0).abs() <= 1e-9 * mt[0].0.abs().max(1.0) {
            amb = true;
        }
        if amb {
            ambiguous += 1;
            continue;
        }
        match (got, mt.first()) {
            (None, None) => {}
            (Some(h), Some(&(t, tri))) => {
                hits += 1;
                let rel = (h.t - t).abs() / t.abs().max(f64::MIN_POSITIVE);
                assert!(
                    rel <= 1e-12,
                    "ray {r}: t {} vs MT {t}, relative {rel:e}",
                    h.t
                );
                assert_eq!(h.triangle, tri, "ray {r}: triangle differs from MT");
                // The barycentrics reproduce the hit point.
                let [a, b, c] = mesh.triangle_corners(h.triangle as usize).unwrap();
                let p = (1.0 - h.u - h.v) * a + h.u * b + h.v * c;
                let q = o + h.t * d;
                let err = (p - q).length();
                assert!(
                    err <= 1e-12 * q.length().max(1.0),
                    "ray {r}: point off by {err:e}"
                );
            }
            (g, m) => panic!("ray {r}: BVH {g:?} but Möller–Trumbore {m:?}"),
        }
    }
    assert!(
        hits > rays / 20,
        "too few hits to mean anything: {hits} of {rays}"
    );
    assert!(
        ambiguous * 100 < rays,
        "too many ambiguous rays: {ambiguous} of {rays}"
    );
}

#[test]
fn random_rays_match_brute_force_on_icosphere() {
    check_against_references(&icosphere(), &mut SplitMix64::new(1), 20_000);
}

#[test]
fn random_rays_match_brute_force_on_triangle_soup() {
    let mut rng = SplitMix64::new(2);
    let m = soup(&mut rng, 3000);
    check_against_references(&m, &mut rng, 10_000);
}

#[test]
fn random_rays_match_brute_force_on_height_field() {
    check_against_references(&height_field(40), &mut SplitMix64::new(3), 10_000);
}

/// Points to aim at: every vertex and every edge midpoint of the mesh.
fn targets(m: &TriangleMesh) -> Vec<DVec3> {
    let mut edges = std::collections::HashSet::new();
    for t in &m.triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            edges.insert((a.min(b), a.max(b)));
        }
    }
    let mut out = m.positions.clone();
    out.extend(
        edges
            .iter()
            .map(|&(a, b)| (m.positions[a as usize] + m.positions[b as usize]) * 0.5),
    );
    out
}

/// Rays from inside and from outside a closed convex mesh (centred at the origin), aimed at
/// every vertex and edge midpoint, must hit, and no later than the target. Outside origins lie
/// within 30 degrees of the target's outward direction: a ray grazing the silhouette may
/// touch an edge without crossing the surface, and need not report it.
fn check_watertight_convex(m: &TriangleMesh, rng: &mut SplitMix64, inner: f64) {
    let bvh = MeshBvh::build(m);
    let tg = targets(m);
    let mut checked = 0;
    for (k, &p) in tg.iter().enumerate() {
        let mut origins = vec![DVec3::ZERO, rng.vec(-inner, inner)];
        let out = (p.normalize() + 0.5 * rng.dir()).normalize();
        origins.push(p + out * rng.range(0.5, 6.0));
        for o in origins {
            let hit = bvh.cast_ray(o, p - o, 0.0, f64::INFINITY);
            let Some(h) = hit else {
                panic!("target {k} {p}: ray from {o} slipped through");
            };
            assert!(
                h.t <= 1.0 + 1e-9,
                "target {k}: first hit beyond the target: t = {}",
                h.t
            );
            assert!(
                bvh.occluded(o, p - o, 0.0, 2.0),
                "target {k}: occluded() missed"
            );
            checked += 1;
        }
    }
    assert!(checked > 1000);
}

#[test]
fn rays_through_vertices_and_edges_of_a_closed_mesh_never_slip_through() {
    let mut rng = SplitMix64::new(4);
    let ico = icosphere();
    check_watertight_convex(&ico, &mut rng, 0.5);
    let cube = grid_cube(16);
    assert_eq!(cube.triangles.len(), 6 * 16 * 16 * 2);
    check_watertight_convex(&cube, &mut rng, 0.9);
}

#[test]
fn axis_parallel_rays_through_grid_vertices_and_edges_hit() {
    // Directions with zero components, origins on node boxes' planes: the slab test's
    // infinities and NaNs.
    let n = 16;
    let cube = grid_cube(n);
    let bvh = MeshBvh::build(&cube);
    for i in 0..=2 * n {
        for j in 0..=2 * n {
            let x = -1.0 + i as f64 / n as f64;
            let y = -1.0 + j as f64 / n as f64;
            for (o, d) in [
                (DVec3::new(x, y, 5.0), DVec3::new(0.0, 0.0, -1.0)),
                (DVec3::new(x, y, -5.0), DVec3::new(0.0, 0.0, 2.0)),
                (DVec3::new(x, -5.0, y), DVec3::new(0.0, 0.5, 0.0)),
                (DVec3::new(0.0, x, y), DVec3::new(1.0, 0.0, 0.0)),
            ] {
                let h = bvh.cast_ray(o, d, 0.0, f64::INFINITY);
                let Some(h) = h else {
                    panic!("axis ray from {o} along {d} slipped through");
                };
                let p = o + h.t * d;
                let on_surface = p.abs().max_element();
                assert!((on_surface - 1.0).abs() < 1e-15, "hit {p} not on the cube");
            }
        }
    }
    // The open height field: straight down and slanted rays to each vertex and midpoint.
    let hf = height_field(30);
    let bvh = MeshBvh::build(&hf);
    let light = DVec3::new(0.3, -0.2, 4.0);
    // Interior targets only: a boundary edge has one triangle, and a ray through it exactly
    // may fall on either side.
    let inner = |p: &DVec3| p.x.abs() < 1.0 && p.y.abs() < 1.0;
    for (k, p) in targets(&hf).into_iter().filter(inner).enumerate() {
        for o in [light, DVec3::new(p.x, p.y, 3.0)] {
            let h = bvh.cast_ray(o, p - o, 0.0, f64::INFINITY);
            assert!(
                h.is_some_and(|h| h.t <= 1.0 + 1e-9),
                "target {k} {p}: miss from {o}"
            );
        }
    }
}

#[test]
fn ties_go_to_the_lowest_triangle_index_and_deep_inputs_are_safe() {
    // 600 copies of one triangle (equal centroids: no SAH split possible) and 230 triangles
    // at x = 2 + 20^k (each 20 times the last: SAH peels one off per level until the median
    // fallback takes over).
    let mut m = TriangleMesh {
        positions: vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 1.0, 0.0),
        ],
        ..TriangleMesh::default()
    };
    for _ in 0..600 {
        m.triangles.push([0, 1, 2]);
    }
    for k in 0..230 {
        let x = 2.0 + 20f64.powi(k);
        let b = m.positions.len() as u32;
        m.positions.extend([
            DVec3::new(x, 0.0, 1.0),
            DVec3::new(x, 1.0, 1.0),
            DVec3::new(x, 0.0, 2.0),
        ]);
        m.triangles.push([b, b + 1, b + 2]);
    }
    let bvh = MeshBvh::build(&m);
    let depth = bvh.depth();
    assert!(
        depth > SAH_MAX_DEPTH && depth < STACK_SIZE,
        "depth {depth}: the median fallback should have run and bounded it"
    );
    let h = bvh
        .cast_ray(
            DVec3::new(0.25, 0.25, 1.0),
            DVec3::new(0.0, 0.0, -1.0),
            0.0,
            9.0,
        )
        .unwrap();
    assert_eq!((h.t, h.triangle), (1.0, 0));
    let mut rng = SplitMix64::new(5);
    let mut hits = 0;
    for _ in 0..2000 {
        // Aimed at a random point of a random triangle.
        let i = (rng.next_u64() % m.triangles.len() as u64) as usize;
        let [a, b, c] = m.triangle_corners(i).unwrap();
        let (u, v) = (rng.unit(), rng.unit());
        let (u, v) = if u + v > 1.0 {
            (1.0 - u, 1.0 - v)
        } else {
            (u, v)
        };
        let target = a + u * (b - a) + v * (c - a);
        let o = target + rng.dir() * rng.range(0.5, 5.0);
        let d = target - o;
        let got = bvh.cast_ray(o, d, 0.0, 1e9);
        assert_eq!(got, cast_ray_brute_force(&m, o, d, 0.0, 1e9));
        hits += usize::from(got.is_some());
    }
    assert!(hits > 1000, "only {hits} hits");
}

#[test]
fn bad_input_gives_no_hit_and_no_nan() {
    let mut m = icosphere();
    let bvh = MeshBvh::build(&m);
    let (lo, hi) = bvh.bounds();
    assert!(lo.cmpge(DVec3::splat(-1.0)).all() && hi.cmple(DVec3::splat(1.0)).all());
    assert!(lo.x < -0.99 && hi.z > 0.99, "bounds too small: {lo} {hi}");
    let (o, d) = (DVec3::new(0.0, 0.0, 5.0), DVec3::new(0.0, 0.0, -1.0));
    assert!(bvh.cast_ray(o, d, 0.0, f64::INFINITY).is_some());
    assert_eq!(bvh.cast_ray(o, DVec3::ZERO, 0.0, 1e9), None);
    assert_eq!(bvh.cast_ray(DVec3::NAN, d, 0.0, 1e9), None);
    assert_eq!(
        bvh.cast_ray(o, DVec3::new(f64::INFINITY, 0.0, -1.0), 0.0, 1e9),
        None
    );
    assert_eq!(bvh.cast_ray(o, d, 5.0, 1.0), None);
    assert_eq!(bvh.cast_ray(o, d, f64::NAN, 1.0), None);
    assert_eq!(
        bvh.cast_ray(o, d, 0.0, 3.9),
        None,
        "the hit at t = 4 is outside (0, 3.9)"
    );
    assert!(!bvh.occluded(o, d, 0.0, 3.9));
    assert!(bvh.occluded(o, d, 0.0, 4.1));
    // Out-of-range indices and non-finite corners are skipped and counted.
    m.triangles.push([0, 1, 100_000]);
    m.positions.push(DVec3::new(f64::NAN, 0.0, 0.0));
    let nan = m.positions.len() as u32 - 1;
    m.triangles.push([0, 1, nan]);
    let bvh = MeshBvh::build(&m);
    assert_eq!(bvh.skipped_triangles(), 2);
    assert_eq!(bvh.triangle_count(), 320);
    let empty = MeshBvh::build(&TriangleMesh::default());
    assert_eq!(empty.cast_ray(o, d, 0.0, 1e9), None);
    assert_eq!(empty.bounds(), (DVec3::ZERO, DVec3::ZERO));
}

/// Packets of shadow rays (from a lamp to every vertex, ending just short of it, as the
/// surface method casts them) and of random rays, some axis-parallel, get exactly the answers
/// of [`MeshBvh::occluded`] ray by ray: on the sample screen meshes, the icosphere, a height
/// field like the 1M benchmark grid (smaller) and a triangle soup; packets of every length.
#[test]
fn occluded_packets_answer_as_single_rays() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes");
    let mut rng = SplitMix64::new(17);
    let meshes = [
        load_mesh(&dir.join("screen.obj")).unwrap(),
        load_mesh(&dir.join("screen_uv.obj")).unwrap(),
        icosphere(),
        height_field(60),
        soup(&mut rng, 400),
    ];
    let (mut blocked, mut total) = (0, 0);
    for (m, mesh) in meshes.iter().enumerate() {
        let bvh = MeshBvh::build(mesh);
        let (lo, hi) = mesh
            .positions
            .iter()
            .fold((DVec3::MAX, DVec3::MIN), |(lo, hi), p| {
                (lo.min(*p), hi.max(*p))
            });
        let size = (hi - lo).length();
        let mut rays = Vec::new();
        for lamp in [
            (lo + hi) * 0.5 + DVec3::new(0.3, -0.2, 1.5) * size,
            (lo + hi) * 0.5 + DVec3::new(-0.9, 0.1, 0.2) * size,
            (lo + hi) * 0.5,
        ] {
            for p in &mesh.positions {
                rays.push((lamp, *p - lamp, 0.0, 1.0 - 1e-9));
            }
        }
        for r in 0..4000 {
            let o = rng.vec(-2.0, 2.0) * size;
            let mut d = rng.dir() * rng.range(0.1, 10.0);
            if r % 5 == 0 {
                d = DVec3::ZERO;
                d[r % 3] = 1.0;
            }
            rays.push((o, d, rng.range(-1.0, 0.5), rng.range(0.5, 3.0) * size));
        }
        let mut start = 0;
        let mut len = 1;
        while start < rays.len() {
            let packet = &rays[start..(start + len).min(rays.len())];
            let mut out = vec![true; packet.len()];
            bvh.occluded_packet(packet, &mut out);
            for (k, (&(o, d, t0, t1), &got)) in packet.iter().zip(&out).enumerate() {
                let want = bvh.occluded(o, d, t0, t1);
                assert_eq!(got, want, "mesh {m}, ray {}", start + k);
                blocked += usize::from(want);
                total += 1;
            }
            start += len;
            len = len % PACKET + 1;
        }
    }
    assert!(
        blocked > total / 20 && blocked < total - total / 20,
        "{blocked} of {total} rays blocked"
    );
}
