//! BVH build time and first-hit / shadow ray throughput (`cargo bench --bench bvh`).
//!
//! Meshes: a 1000 x 1000-quad height field (2 000 000 triangles) over [-1, 1]^2,
//! z = 0.1 sin(3x) cos(2y), lit from a point light at (0.3, -0.2, 3); and the sample meshes
//! `meshes/screen.obj` (1600 triangles, lamp on the cylinder's axis) and `meshes/icosphere.obj`
//! (320 triangles, light above). Each iteration casts `RAYS` rays from the light towards points
//! of the true surface, so criterion's throughput is rays per second on one core.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::DVec3;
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

fn bench(c: &mut Criterion) {
    let loads = workloads();
    let mut g = c.benchmark_group("bvh_build");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3));
    for w in &loads {
        g.throughput(Throughput::Elements(w.mesh.triangles.len() as u64));
        g.bench_function(w.name, |b| b.iter(|| MeshBvh::build(black_box(&w.mesh))));
    }
    g.finish();

    let mut g = c.benchmark_group("bvh_first_hit");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
        .throughput(Throughput::Elements(RAYS as u64));
    for w in &loads {
        let bvh = MeshBvh::build(&w.mesh);
        let hits = w
            .dirs
            .iter()
            .filter(|&&d| bvh.cast_ray(w.light, d, 0.0, f64::INFINITY).is_some())
            .count();
        assert!(
            hits > RAYS * 9 / 10,
            "{}: only {hits} of {RAYS} rays hit",
            w.name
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
    }
    g.finish();

    let mut g = c.benchmark_group("bvh_shadow");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
        .throughput(Throughput::Elements(RAYS as u64));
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
