//! Refinement (`cargo bench --bench refine`): the conforming longest-edge bisection on its own,
//! and what refining costs in the demo's projection bake.
//!
//! - `refine/closure_split_128x128`: one round of [`closure`] + [`split`] on a 128 x 128 grid
//!   (32768 triangles) with a fixed-seed 30 % of them marked.
//! - `refine/driver_spot_128x128`: the refinement driver ([`refine`]) run to convergence on a
//!   128 x 128 grid whose error is a triangle's size weighted towards one spot, with a measure
//!   that costs next to nothing: what the driver's own bookkeeping (per-triangle results,
//!   closure, midpoints, split) costs a bake.
//! - `refine/demo_slide_refined` against `refine/demo_slide_unrefined`: the demo's projection
//!   bake with refinement to 0.5 texels and with none (the grid as it starts).
//!
//! Threads: rayon's default (all cores); set `RAYON_NUM_THREADS=1` for one core.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec2;
use rustc_hash::FxHashMap;
use slidecast::bake::BakeStats;
use slidecast::bake::projection::bake_projection;
use slidecast::bake::refine::{EdgeKey, Refinable, RefineLimits, closure, refine, split};
use slidecast::progress::Silent;
use slidecast::run::{BakeOptions, load, projection_input};

fn grid(n: u32) -> (Vec<DVec2>, Vec<[u32; 3]>) {
    let mut pts = Vec::new();
    for j in 0..=n {
        for i in 0..=n {
            pts.push(DVec2::new(i as f64, j as f64));
        }
    }
    let id = |i: u32, j: u32| j * (n + 1) + i;
    let mut tris = Vec::new();
    for j in 0..n {
        for i in 0..n {
            tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
            tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
        }
    }
    (pts, tris)
}

/// A grid whose error is a triangle's longest edge weighted by `1 / (1 + 0.01 d²)`, `d` the
/// centroid's distance to one spot, refined to 0.25 (from 32 768 to 53 512 triangles in 5
/// rounds).
struct Spot {
    pts: Vec<DVec2>,
    spot: DVec2,
    limits: RefineLimits,
}

impl Refinable for Spot {
    type Measured = f64;

    fn limits(&self) -> &RefineLimits {
        &self.limits
    }

    fn edge_length(&self, a: u32, b: u32) -> f64 {
        (self.pts[a as usize] - self.pts[b as usize]).length()
    }

    fn measure(&self, t: [u32; 3], _root: u32, _may_split: bool) -> f64 {
        let c = t.iter().map(|&k| self.pts[k as usize]).sum::<DVec2>() / 3.0;
        self.longest_edge_length(t) / (1.0 + 0.01 * (c - self.spot).length_squared())
    }

    fn above_tolerance(&self, error: &f64) -> bool {
        *error > 0.25
    }

    fn marked(&self, _t: [u32; 3], error: &f64) -> bool {
        self.above_tolerance(error)
    }

    fn add_midpoints(
        &mut self,
        edges: &[EdgeKey],
        _triangles: &[[u32; 3]],
        _roots: &[u32],
        _stats: &mut BakeStats,
    ) -> Vec<u32> {
        edges
            .iter()
            .map(|e| {
                self.pts
                    .push((self.pts[e.0 as usize] + self.pts[e.1 as usize]) * 0.5);
                self.pts.len() as u32 - 1
            })
            .collect()
    }
}

fn spot_driver(pts: &[DVec2], tris: &[[u32; 3]]) -> (usize, u32) {
    let mut spot = Spot {
        pts: pts.to_vec(),
        spot: DVec2::new(40.0, 80.0),
        limits: RefineLimits::DEFAULT,
    };
    let mut stats = BakeStats::default();
    let refined = refine(&mut spot, tris.to_vec(), true, &Silent, &mut stats);
    (refined.triangles.len(), stats.rounds)
}

fn refine_benches(c: &mut Criterion) {
    let (pts, tris) = grid(128);
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let marked: Vec<bool> = tris
        .iter()
        .map(|_| {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            seed % 10 < 3
        })
        .collect();
    let len = |a: u32, b: u32| (pts[a as usize] - pts[b as usize]).length();
    let mut group = c.benchmark_group("refine");
    group.sample_size(20);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(4));
    group.bench_function("closure_split_128x128", |b| {
        b.iter(|| {
            let mut edges: Vec<EdgeKey> = closure(&tris, &marked, &len).into_iter().collect();
            edges.sort_unstable();
            let next = pts.len() as u32;
            let mids: FxHashMap<EdgeKey, u32> = edges
                .iter()
                .enumerate()
                .map(|(k, e)| (*e, next + k as u32))
                .collect();
            // midpoints are not needed for the split's topology; lengths of new vertices are
            // never asked for in one round
            black_box(split(&tris, &mids, &len))
        })
    });

    let (triangles, rounds) = spot_driver(&pts, &tris);
    eprintln!("driver_spot_128x128: {triangles} triangles after {rounds} rounds");
    group.bench_function("driver_spot_128x128", |b| {
        b.iter(|| black_box(spot_driver(&pts, &tris)))
    });

    // The demo's first frame as a still (the 120-frame clip is measured by `slidecast bake`,
    // README "Animation: the 120-frame demo").
    let mut scene = load(None).expect("built-in demo");
    scene.output.frames = 1;
    let pose = scene.pose(0).expect("pose 0");
    for (name, no_refine) in [
        ("demo_slide_refined", false),
        ("demo_slide_unrefined", true),
    ] {
        let options = BakeOptions {
            output: None,
            no_refine,
        };
        let input = projection_input(&scene, &pose, 0, &options);
        let baked = bake_projection(&input);
        eprintln!(
            "{name}: {} triangles, error max {:.3} / p99 {:.3} texels, {} rounds",
            baked.stats.triangles, baked.stats.error_max, baked.stats.error_p99, baked.stats.rounds
        );
        group.bench_function(name, |b| b.iter(|| black_box(bake_projection(&input))));
    }
    group.finish();
}

criterion_group!(benches, refine_benches);
criterion_main!(benches);
