//! The built-in demo's bake (`cargo bench --bench demo_bake`): compute against writing.
//!
//! - `demo/compute`: `run::bake_projections` of pose 0 (the projection bake alone: the sheet's
//!   graph under the lamp, slide method, tolerance 0.5 texels).
//! - `demo/write_glb`: `export::write_scene` of the baked projection mesh and the test card into a
//!   `.glb` in a temporary folder (the part of `bake_scene` after the compute, less the untextured
//!   surface mesh).
//! - `demo/bake_scene`: the whole `run::bake_scene` (pose, surface tessellation, bake, write).
//! - `demo/pose`: `Scene::pose` of one frame of the clip (the sheet's height bounds for ray
//!   casting, sampled on the lattice by `math::expr::grid`; the clip poses 120 of these).
//!
//! Threads: rayon's default (all cores); set `RAYON_NUM_THREADS=1` for one core.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use slidecast::export::{ExportImage, ExportMaterial, ExportMesh, ExportScene, write_scene};
use slidecast::run::{BakeOptions, bake_projections, bake_scene, item_extras, load};

fn demo(c: &mut Criterion) {
    // The demo's first frame as a still (the 120-frame clip is measured by `slidecast bake`,
    // README "Animation: the 120-frame demo").
    let mut scene = load(None).expect("built-in demo");
    scene.output.frames = 1;
    let pose = scene.pose(0).expect("pose 0");
    let options = BakeOptions::default();
    let dir = tempfile::tempdir().expect("temp dir");

    let baked = bake_projections(&scene, &pose, &options);
    let mut export = ExportScene::default();
    for s in &scene.slides {
        export.images.push(ExportImage {
            name: s.name.clone(),
            encoded: s.image.encoded.clone(),
            mime: s.image.mime,
            width: s.image.rgba.width(),
            height: s.image.rgba.height(),
        });
    }
    for (node, mesh, slide) in &baked {
        export.meshes.push(ExportMesh {
            name: node.clone(),
            positions: mesh.vertices.iter().map(|v| v.at.point).collect(),
            normals: mesh.vertices.iter().map(|v| v.at.normal).collect(),
            uvs: Some(mesh.vertices.iter().map(|v| v.uv).collect()),
            colors: Some(mesh.shade.clone()),
            triangles: mesh.triangles.clone(),
            material: ExportMaterial::Textured { image: *slide },
            extras: Some(item_extras("projection", &mesh.stats)),
            morph_frames: Vec::new(),
            visibility: None,
        });
    }
    let triangles: usize = baked.iter().map(|b| b.1.triangles.len()).sum();
    let vertices: usize = baked.iter().map(|b| b.1.vertices.len()).sum();
    let probe = dir.path().join("probe.glb");
    let bytes = write_scene(&probe, &export).expect("write").bytes;
    eprintln!(
        "demo: {triangles} baked triangles, {vertices} vertices, {bytes} bytes written (baked mesh + card), {} rayon threads",
        rayon::current_num_threads()
    );

    let mut group = c.benchmark_group("demo");
    group.sample_size(20);
    group.warm_up_time(Duration::from_secs(1));
    group.measurement_time(Duration::from_secs(5));
    group.bench_function("compute", |b| {
        b.iter(|| black_box(bake_projections(&scene, &pose, &options)))
    });
    let out = dir.path().join("demo.glb");
    group.bench_function("write_glb", |b| {
        b.iter(|| black_box(write_scene(&out, &export).expect("write")))
    });
    let full = BakeOptions {
        output: Some(dir.path().join("full.glb")),
        ..BakeOptions::default()
    };
    group.bench_function("bake_scene", |b| {
        b.iter(|| black_box(bake_scene(&scene, &full).expect("bake")))
    });
    group.bench_function("pose", |b| {
        b.iter(|| black_box(scene.pose(black_box(7)).expect("pose 7")))
    });
    group.finish();
}

criterion_group!(benches, demo);
criterion_main!(benches);
