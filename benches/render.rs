//! Preview renders of the built-in demo (`cargo bench --bench render`): the exact reference and
//! the rasterizer at 512 x 512 (the bake itself is not timed here; see `demo_bake`).
//!
//! Threads: rayon's default (all cores); set `RAYON_NUM_THREADS=1` for one core.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use slidecast::render::{Camera, raster, reference, textures};
use slidecast::run::{BakeOptions, build_export_for, load};

fn render(c: &mut Criterion) {
    // The demo's first frame as a still (the 120-frame clip is measured by `slidecast bake`,
    // README "Animation: the 120-frame demo").
    let mut scene = load(None).expect("built-in demo");
    scene.output.frames = 1;
    let pose = scene.pose(0).expect("pose 0");
    let camera = Camera::new(&pose.eye, 512, 512).expect("camera");
    let tex = textures(&scene);
    let export = build_export_for(&scene, &BakeOptions::default()).expect("bake");
    let maps = reference::maps(&scene, &pose);
    let mut group = c.benchmark_group("render");
    group.sample_size(20);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(5));
    group.bench_function("reference_512", |b| {
        b.iter(|| {
            black_box(reference::render_reference(
                &scene, &pose, &maps, &camera, &tex,
            ))
        })
    });
    group.bench_function("raster_512", |b| {
        b.iter(|| black_box(raster::rasterize(&export, &camera, pose.t, &tex)))
    });
    group.finish();
}

criterion_group!(benches, render);
criterion_main!(benches);
