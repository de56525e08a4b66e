//! BVH build time and first-hit / shadow ray throughput (`cargo bench --bench bvh`), ours against
//! the `bvh` crate 0.13 in f64 (the README's BVH table).
//!
//! Meshes: a 1000 x 1000-quad height field (2 000 000 triangles) over [-1, 1]^2,
//! z = 0.1 sin(3x) cos(2y), lit from a point light at (0.3, -0.2, 3); and the sample meshes
//! `meshes/screen.obj` (1600 triangles, lamp on the cylinder's axis) and `meshes/icosphere.obj`
//! (320 triangles, light above). Each iteration casts `RAYS` rays from the light towards points
//! of the true surface, so criterion's throughput is rays per second on one core.
//!
//! - `bvh_build/<mesh>` against `bvh_build/<mesh>_bvh_crate`: our binned-SAH build from the mesh,
//!   and `bvh::bvh::Bvh::build` (one thread, as ours) including making its shapes (a triangle's
//!   corners and box) from the mesh.
//! - `bvh_first_hit/<mesh>` against `bvh_first_hit/<mesh>_bvh_crate`: the nearest hit. The
//!   crate's side walks `nearest_traverse_iterator` (leaves by the entry distance of their box,
//!   nearest first), tests each triangle with the same watertight test and tie rule as ours
//!   (a copy, [`Watertight`]: the library's is private) and stops at the first box that starts
//!   beyond the nearest hit so far. Before timing, both sides' answers are compared on every ray
//!   and the number that differ is printed (`bvh crate: ... differ`).
//! - `bvh_shadow/<mesh>`: our any-hit query for shadow rays (no counterpart timed).

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use bvh::aabb::{Aabb, Bounded};
use bvh::bounding_hierarchy::BHShape;
use bvh::bvh::Bvh;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::DVec3;
use nalgebra::{Point3, Vector3};
use slidecast::math::rng::SplitMix64;
use slidecast::surface::bvh::MeshBvh;
use slidecast::surface::mesh_io::{TriangleMesh, load_mesh};

const RAYS: usize = 10_000;

fn wave(x: f64, y: f64) -> f64 {
    0.1 * (3.0 * x).sin() * (2.0 * y).cos()
}

fn height_field(n: usize) -> TriangleMesh {
    let mut m = TriangleMesh::default();
    for j in 0..=n {
        for i in 0..=n {
            let x = -1.0 + 2.0 * i as f64 / n as f64;
            let y = -1.0 + 2.0 * j as f64 / n as f64;
            m.positions.push(DVec3::new(x, y, wave(x, y)));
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

/// A light and `RAYS` directions from it to points of the true surface.
struct Workload {
    name: &'static str,
    mesh: TriangleMesh,
    light: DVec3,
    dirs: Vec<DVec3>,
}

fn workloads() -> Vec<Workload> {
    let mut rng = SplitMix64::new(7);
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("meshes");
    let mut out = Vec::new();

    let light = DVec3::new(0.3, -0.2, 3.0);
    let dirs = (0..RAYS)
        .map(|_| {
            let (x, y) = (2.0 * rng.unit() - 1.0, 2.0 * rng.unit() - 1.0);
            DVec3::new(x, y, wave(x, y)) - light
        })
        .collect();
    out.push(Workload {
        name: "grid_2M",
        mesh: height_field(1000),
        light,
        dirs,
    });

    // The screen: cylinder r = 4 about Z, phi 60..120 deg, z 0.5..2.75; lamp on the axis.
    let light = DVec3::new(0.0, 0.0, 1.6);
    let dirs = (0..RAYS)
        .map(|_| {
            let phi = (60.0 + 60.0 * rng.unit()).to_radians();
            DVec3::new(4.0 * phi.cos(), 4.0 * phi.sin(), 0.5 + 2.25 * rng.unit()) - light
        })
        .collect();
    let mesh = load_mesh(&root.join("screen.obj")).expect("meshes/screen.obj");
    out.push(Workload {
        name: "screen_obj",
        mesh,
        light,
        dirs,
    });

    let light = DVec3::new(0.2, 0.1, 3.0);
    let dirs = (0..RAYS)
        .map(|_| {
            let (a, z) = (std::f64::consts::TAU * rng.unit(), rng.unit());
            let r = (1.0 - z * z).sqrt();
            // Inside the inscribed mesh, so that every ray hits.
            0.9 * DVec3::new(r * a.cos(), r * a.sin(), z) - light
        })
        .collect();
    let mesh = load_mesh(&root.join("icosphere.obj")).expect("meshes/icosphere.obj");
    out.push(Workload {
        name: "icosphere_obj",
        mesh,
        light,
        dirs,
    });
    out
}

/// One triangle as a shape of the `bvh` crate: its corners, its index in the mesh and its box.
#[derive(Clone)]
struct Shape {
    corners: [DVec3; 3],
    index: u32,
    aabb: Aabb<f64, 3>,
    node: usize,
}

impl Bounded<f64, 3> for Shape {
    fn aabb(&self) -> Aabb<f64, 3> {
        self.aabb
    }
}

impl BHShape<f64, 3> for Shape {
    fn set_bh_node_index(&mut self, index: usize) {
        self.node = index;
    }

    fn bh_node_index(&self) -> usize {
        self.node
    }
}

fn point(p: DVec3) -> Point3<f64> {
    Point3::new(p.x, p.y, p.z)
}

/// The mesh's triangles as the crate's shapes (what a user of the crate makes first).
fn shapes(mesh: &TriangleMesh) -> Vec<Shape> {
    (0..mesh.triangles.len())
        .filter_map(|i| {
            let corners = mesh.triangle_corners(i)?;
            let lo = corners[0].min(corners[1]).min(corners[2]);
            let hi = corners[0].max(corners[1]).max(corners[2]);
            Some(Shape {
                corners,
                index: i as u32,
                aabb: Aabb::with_bounds(point(lo), point(hi)),
                node: 0,
            })
        })
        .collect()
}

/// The watertight ray/triangle test of `slidecast::surface::bvh` (Woop, Benthin & Wald 2013; see
/// that module's doc), copied because the library's is private: the ray made the `+z` axis of a
/// sheared frame, three 2-D edge functions of one sign, `t` in multiples of `dir`.
struct Watertight {
    o: DVec3,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f64,
    sy: f64,
    sz: f64,
}

impl Watertight {
    fn new(origin: DVec3, dir: DVec3) -> Watertight {
        let a = dir.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        Watertight {
            o: origin,
            kx,
            ky,
            kz,
            sx: dir[kx] / dir[kz],
            sy: dir[ky] / dir[kz],
            sz: 1.0 / dir[kz],
        }
    }

    /// `t` where the ray's line crosses the triangle.
    fn t(&self, tri: &[DVec3; 3]) -> Option<f64> {
        let (kx, ky, kz) = (self.kx, self.ky, self.kz);
        let [a, b, c] = tri.map(|p| p - self.o);
        let (ax, ay) = (a[kx] - self.sx * a[kz], a[ky] - self.sy * a[kz]);
        let (bx, by) = (b[kx] - self.sx * b[kz], b[ky] - self.sy * b[kz]);
        let (cx, cy) = (c[kx] - self.sx * c[kz], c[ky] - self.sy * c[kz]);
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        Some((u * (self.sz * a[kz]) + v * (self.sz * b[kz]) + w * (self.sz * c[kz])) / det)
    }
}

/// The nearest hit `(t, triangle)` with `t` in `(0, inf)` through the crate's BVH, by the rule of
/// `MeshBvh::cast_ray` (smaller `t`, then the smaller triangle index).
fn crate_first_hit(
    bvh: &Bvh<f64, 3>,
    shapes: &[Shape],
    origin: DVec3,
    dir: DVec3,
) -> Option<(f64, u32)> {
    // The crate's ray has a unit direction, so its distances are `t * |dir|`.
    let ray = bvh::ray::Ray::new(point(origin), Vector3::new(dir.x, dir.y, dir.z));
    let len = dir.length();
    let test = Watertight::new(origin, dir);
    let mut best: Option<(f64, u32)> = None;
    for shape in bvh.nearest_traverse_iterator(&ray, shapes) {
        if let Some((t, _)) = best {
            // Leaves come by their box's entry distance: once one starts beyond the nearest hit
            // (with room for rounding), no later one holds a nearer hit.
            if ray
                .intersection_slice_for_aabb(&shape.aabb)
                .is_some_and(|(entry, _)| entry > t * len * (1.0 + 1e-9))
            {
                break;
            }
        }
        if let Some(t) = test.t(&shape.corners) {
            let nearer = best.is_none_or(|(bt, bi)| t < bt || (t == bt && shape.index < bi));
            if t > 0.0 && t < f64::INFINITY && nearer {
                best = Some((t, shape.index));
            }
        }
    }
    best
}

/// A group of ray queries: `RAYS` rays an iteration.
fn ray_group<'a>(
    c: &'a mut Criterion,
    name: &str,
) -> criterion::BenchmarkGroup<'a, criterion::measurement::WallTime> {
    let mut g = c.benchmark_group(name);
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
        .throughput(Throughput::Elements(RAYS as u64));
    g
}

fn bench(c: &mut Criterion) {
    let loads = workloads();
    let mut g = c.benchmark_group("bvh_build");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for w in &loads {
        g.throughput(Throughput::Elements(w.mesh.triangles.len() as u64));
        g.bench_function(w.name, |b| b.iter(|| MeshBvh::build(black_box(&w.mesh))));
        g.bench_function(format!("{}_bvh_crate", w.name), |b| {
            b.iter(|| {
                let mut s = shapes(black_box(&w.mesh));
                Bvh::build(&mut s)
            })
        });
    }
    g.finish();

    let mut g = ray_group(c, "bvh_first_hit");
    for w in &loads {
        let bvh = MeshBvh::build(&w.mesh);
        let mut crate_shapes = shapes(&w.mesh);
        let crate_bvh = Bvh::build(&mut crate_shapes);
        let ours: Vec<Option<(f64, u32)>> = w
            .dirs
            .iter()
            .map(|&d| {
                bvh.cast_ray(w.light, d, 0.0, f64::INFINITY)
                    .map(|h| (h.t, h.triangle))
            })
            .collect();
        let hits = ours.iter().flatten().count();
        assert!(
            hits > RAYS * 9 / 10,
            "{}: only {hits} of {RAYS} rays hit",
            w.name
        );
        let differ = w
            .dirs
            .iter()
            .zip(&ours)
            .filter(|&(&d, o)| crate_first_hit(&crate_bvh, &crate_shapes, w.light, d) != *o)
            .count();
        eprintln!(
            "{}: {} triangles, {hits} of {RAYS} rays hit; bvh crate: {differ} of {RAYS} first hits differ from ours",
            w.name,
            w.mesh.triangles.len()
        );
        g.bench_function(w.name, |b| {
            b.iter(|| {
                let mut sum = 0.0;
                for &d in &w.dirs {
                    if let Some(h) = bvh.cast_ray(w.light, d, 0.0, f64::INFINITY) {
                        sum += h.t;
                    }
                }
                black_box(sum)
            })
        });
        g.bench_function(format!("{}_bvh_crate", w.name), |b| {
            b.iter(|| {
                let mut sum = 0.0;
                for &d in &w.dirs {
                    if let Some((t, _)) = crate_first_hit(&crate_bvh, &crate_shapes, w.light, d) {
                        sum += t;
                    }
                }
                black_box(sum)
            })
        });
    }
    g.finish();

    let mut g = ray_group(c, "bvh_shadow");
    for w in &loads {
        let bvh = MeshBvh::build(&w.mesh);
        // Shadow rays stop just short of the target (t < 1 - 1e-9).
        g.bench_function(w.name, |b| {
            b.iter(|| {
                w.dirs
                    .iter()
                    .filter(|&&d| bvh.occluded(w.light, d, 0.0, 1.0 - 1e-9))
                    .count()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
