//! The texture bake (`cargo bench --bench texture_bake`): `bake_texture` alone (the pose, the
//! slide's mip chain and the PNG encoding outside the timing), on the README's scenes.
//!
//! - `texture/plane/<size>/shadows_<on|off>`: `scenes/plane.toml`'s lamp and slide onto its
//!   tilted 30 x 24 m plane, a `[[texture]]` of `size x size` texels at the default 4 x 4
//!   samples (about 11 % of the texels lit). A plane casts no shadow rays either way.
//! - `texture/hump/shadows_<on|off>`: `scenes/texture_hump.toml` (a graph whose hump shadows
//!   the sheet behind it; 576 x 448 texels, 4 x 4 samples), where the shadow rays are real.
//!
//! Threads: rayon's default (all cores); set `RAYON_NUM_THREADS=1` for one core, as the README's
//! figures are.

use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use slidecast::bake::texture::bake_texture;
use slidecast::progress::Silent;
use slidecast::run::{BakeOptions, texture_images, texture_input};
use slidecast::scene::{Scene, parse_scene};

/// `scenes/<name>.toml`, its text changed by `edit`.
fn scene(name: &str, edit: impl Fn(String) -> String) -> Scene {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let path = root.join(format!("{name}.toml"));
    let text = edit(std::fs::read_to_string(&path).expect("sample scene"));
    parse_scene(&text, &path, &root).unwrap_or_else(|e| panic!("{e}"))
}

fn bench_scene(c: &mut Criterion, id: &str, scene: &Scene) {
    let pose = scene.pose(0).expect("pose 0");
    let images = texture_images(scene, 0);
    let input = texture_input(scene, &pose, 0, &images, &BakeOptions::default(), &Silent);
    let mut group = c.benchmark_group("texture");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(5));
    group.throughput(Throughput::Elements(u64::from(
        input.grid.width * input.grid.height,
    )));
    group.bench_function(id, |b| b.iter(|| black_box(bake_texture(&input))));
    group.finish();
}

fn texture(c: &mut Criterion) {
    for size in [512u32, 1024, 2048, 4096] {
        for shadows in [false, true] {
            let s = scene("plane", |t| {
                format!(
                    "{t}shadows = {shadows}\n\n[[texture]]\nsurface = \"floor\"\n\
                     size = [{size}, {size}]\n"
                )
            });
            let on = if shadows { "on" } else { "off" };
            bench_scene(c, &format!("plane/{size}/shadows_{on}"), &s);
        }
    }
    for shadows in [false, true] {
        let s = scene("texture_hump", |t| {
            t.replace("shadows = true", &format!("shadows = {shadows}"))
        });
        let on = if shadows { "on" } else { "off" };
        bench_scene(c, &format!("hump/shadows_{on}"), &s);
    }
}

criterion_group!(benches, texture);
criterion_main!(benches);
