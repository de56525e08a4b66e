//! Surface-method throughput on a 1000 x 1000-cell grid mesh (1 002 001 vertices, 2 000 000
//! triangles), the figure the README compares with Blender's UV Project modifier
//! (`benches/blender_uv_project.py` builds the same grid under the same projector).
//!
//! ```text
//! RAYON_NUM_THREADS=1 cargo run --release --example surface_method_1m [-- RUNS [CELLS]]
//! ```
//!
//! The mesh is the grid over `[-1, 1]^2` at `z = 0.05 sin(3x) cos(2y)`, alternating diagonals,
//! as a [`MeshSurface`]. The lamp is at `(0.2, -0.15, 3)` and the slide sits a third of the way
//! to the origin, `0.6 x 0.6`, `1024 x 1024` texels, so its footprint (about `1.8 x 1.8`) covers
//! about 80 % of the grid. The eye for the error measure is at `(2, -3, 2.5)`.
//!
//! Timed (median of `RUNS`, default 5, interleaved so machine noise hits every line alike; wall
//! time, and for the bakes also the process's CPU time, which a loaded machine disturbs less):
//! the whole `bake_projection` (method surface, tolerance 0.5 texels, refinement on) with shadows
//! off and on; and, to split it, the pieces a bake is made of, timed on their own with public
//! API: the tessellation copy, one shadow ray per vertex, and the error probe on every triangle.
//! Setup (building the mesh, its normals and BVH) is reported but not part of the bake's time.
//! `SM_BAKES_ONLY=1` leaves the parts out (to profile the bakes alone); `RUNS = 0` only sets up
//! (so `/usr/bin/time -v` gives the setup's own peak memory).

use std::time::Instant;

use glam::{DVec2, DVec3};
use slidecast::bake::BakedMesh;
use slidecast::bake::error::{ErrorProbe, UvVertex, summarize};
use slidecast::bake::projection::{ProjectionInput, bake_projection};
use slidecast::geom::{Ray, Similarity, SlideFrame};
use slidecast::scene::ProjectionMethod;
use slidecast::surface::mesh_io::TriangleMesh;
use slidecast::surface::{IntersectMethod, MeshSurface, PosedSurface};

/// Grid cells per side.
const CELLS: usize = 1000;
/// Lamp, slide centre and eye (see the module docs); shared with `blender_uv_project.py`.
const LIGHT: DVec3 = DVec3::new(0.2, -0.15, 3.0);
const SLIDE_SIZE: f64 = 0.6;
const TEXELS: f64 = 1024.0;
const EYE: DVec3 = DVec3::new(2.0, -3.0, 2.5);

fn wave(x: f64, y: f64) -> f64 {
    0.05 * (3.0 * x).sin() * (2.0 * y).cos()
}

/// The `n x n`-cell grid over `[-1, 1]^2`, diagonals alternating.
fn grid(n: usize) -> TriangleMesh {
    let mut m = TriangleMesh::default();
    m.positions.reserve((n + 1) * (n + 1));
    for j in 0..=n {
        for i in 0..=n {
            let x = -1.0 + 2.0 * i as f64 / n as f64;
            let y = -1.0 + 2.0 * j as f64 / n as f64;
            m.positions.push(DVec3::new(x, y, wave(x, y)));
        }
    }
    let v = |i: usize, j: usize| (j * (n + 1) + i) as u32;
    m.triangles.reserve(2 * n * n);
    for j in 0..n {
        for i in 0..n {
            if (i + j) % 2 == 0 {
                m.triangles.push([v(i, j), v(i + 1, j), v(i + 1, j + 1)]);
                m.triangles.push([v(i, j), v(i + 1, j + 1), v(i, j + 1)]);
            } else {
                m.triangles.push([v(i, j), v(i + 1, j), v(i, j + 1)]);
                m.triangles
                    .push([v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)]);
            }
        }
    }
    m
}

fn frame() -> SlideFrame {
    let center = LIGHT + (DVec3::ZERO - LIGHT) / 3.0;
    SlideFrame::new(
        center,
        center - LIGHT,
        DVec3::Y,
        0.0,
        SLIDE_SIZE,
        SLIDE_SIZE,
    )
    .expect("slide frame")
}

fn input(surface: &PosedSurface, shadows: bool) -> ProjectionInput<'_> {
    ProjectionInput {
        surface,
        light: LIGHT,
        frame: frame(),
        eye: EYE,
        texels: DVec2::splat(TEXELS),
        method: ProjectionMethod::Surface,
        intersect: IntersectMethod::Exact,
        resolution: [1, 1],
        shadows,
        brightness: 0.3,
        tolerance: 0.5,
        refine: true,
        progress: &slidecast::progress::Silent,
    }
}

/// CPU seconds (user + system) the whole process has used, from `/proc/self/stat` (Linux; its
/// clock ticks are 1/100 s on every Linux ABI); `NaN` elsewhere.
fn cpu_seconds() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // fields after the command name in parentheses: state is field 3, utime 14, stime 15
    let after = stat.rsplit_once(')').map_or("", |(_, rest)| rest);
    let f: Vec<f64> = after
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|x| x.parse().ok())
        .collect();
    if f.len() == 2 {
        (f[0] + f[1]) / 100.0
    } else {
        f64::NAN
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn main() {
    // For profiling (`valgrind --tool=callgrind --toggle-collect='*bake_projection*'`): run the
    // one rayon worker on the main thread, so the bake's parallel loops are on its stack.
    if std::env::var_os("SM_CURRENT_THREAD").is_some() {
        rayon::ThreadPoolBuilder::new()
            .num_threads(1)
            .use_current_thread()
            .build_global()
            .expect("rayon pool");
    }
    // For profiling the bakes alone: skip the parts timed on their own.
    let bakes_only = std::env::var_os("SM_BAKES_ONLY").is_some();
    let mut args = std::env::args().skip(1);
    let runs: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(5);
    let cells: usize = args.next().and_then(|a| a.parse().ok()).unwrap_or(CELLS);
    println!(
        "rayon threads: {}, grid {cells} x {cells} cells, {runs} runs",
        rayon::current_num_threads()
    );

    let t = Instant::now();
    let mesh = grid(cells);
    let grid_s = t.elapsed().as_secs_f64();
    let (nv, nt) = (mesh.positions.len(), mesh.triangles.len());
    let t = Instant::now();
    let surface = PosedSurface::new(
        "grid",
        Box::new(MeshSurface::new(mesh)),
        Similarity::IDENTITY,
    );
    let setup_s = t.elapsed().as_secs_f64();
    println!(
        "{nv} vertices, {nt} triangles; setup (not timed below): grid {grid_s:.3} s, normals + BVH {setup_s:.3} s"
    );

    let off = input(&surface, false);
    let on = input(&surface, true);
    let fr = frame();
    let probe = ErrorProbe {
        flat_pieces_exact: true,
        surface: &surface,
        eye: EYE,
        exact_uv: |p| {
            fr.project(LIGHT, p)
                .and_then(|(uv, s)| (s <= 1.0).then_some(uv))
        },
        texels: DVec2::splat(TEXELS),
    };

    let mut t_off = Vec::new();
    let mut t_on = Vec::new();
    let mut cpu_off = Vec::new();
    let mut cpu_on = Vec::new();
    let mut t_tess = Vec::new();
    let mut t_rays = Vec::new();
    let mut t_probe = Vec::new();
    let mut t_sort = Vec::new();
    let mut last: Option<(BakedMesh, BakedMesh)> = None;
    let mut lit_count = 0usize;
    for run in 0..runs {
        // Alternate the order so a noisy neighbour does not always hit the same line.
        let order: [u8; 2] = if run % 2 == 0 { [0, 1] } else { [1, 0] };
        let mut baked: [Option<BakedMesh>; 2] = [None, None];
        for k in order {
            let (t, c) = (Instant::now(), cpu_seconds());
            let b = bake_projection(if k == 0 { &off } else { &on });
            let (s, c) = (t.elapsed().as_secs_f64(), cpu_seconds() - c);
            if k == 0 {
                t_off.push(s);
                cpu_off.push(c);
            } else {
                t_on.push(s);
                cpu_on.push(c);
            }
            baked[k as usize] = Some(b);
        }

        last = Some((baked[0].take().unwrap(), baked[1].take().unwrap()));
        if bakes_only {
            continue;
        }
        // The pieces, each on its own.
        let t = Instant::now();
        let tess = surface.tessellate([1, 1]);
        t_tess.push(t.elapsed().as_secs_f64());

        let t = Instant::now();
        lit_count = tess
            .vertices
            .iter()
            .filter(|v| {
                let Some((_, s)) = fr.project(LIGHT, v.point) else {
                    return false;
                };
                surface
                    .cast_ray(
                        &Ray::through(LIGHT, v.point),
                        (s, 1.0 - 1e-9),
                        IntersectMethod::Exact,
                    )
                    .is_none()
            })
            .count();
        t_rays.push(t.elapsed().as_secs_f64());

        let t = Instant::now();
        let mut buf = [0.0; 7];
        let mut worst: f64 = 0.0;
        let mut samples = Vec::new();
        for tri in &tess.triangles {
            let v = tri.map(|k| {
                let at = tess.vertices[k as usize];
                UvVertex {
                    at,
                    uv: fr
                        .project(LIGHT, at.point)
                        .map_or(DVec2::ZERO, |(uv, _)| uv),
                }
            });
            worst = worst.max(probe.triangle([&v[0], &v[1], &v[2]], &mut buf).max);
            samples.extend_from_slice(&buf);
        }
        t_probe.push(t.elapsed().as_secs_f64());
        // The bake's error summary sorts all samples (7 per piece) for the 99th percentile.
        let t = Instant::now();
        std::hint::black_box(summarize(&mut samples));
        t_sort.push(t.elapsed().as_secs_f64());
        std::hint::black_box(worst);
    }

    // `RUNS = 0` measures the setup alone (its peak memory, under /usr/bin/time -v).
    let Some((b_off, b_on)) = last else {
        println!("no runs");
        return;
    };
    for (name, b) in [("shadows off", &b_off), ("shadows on", &b_on)] {
        let s = &b.stats;
        println!(
            "{name}: {} out triangles, {} out vertices, error max {:.3e} / p99 {:.3e} texels, {} rays, {} rounds, {} unconverged, {} border",
            s.triangles,
            b.vertices.len(),
            s.error_max,
            s.error_p99,
            s.rays,
            s.rounds,
            s.unconverged,
            s.border_edges
        );
    }
    println!("shadow-ray check: {lit_count} of {nv} vertices lit");
    println!();
    println!("| what (median of {runs}) | seconds | M input vertices/s |");
    println!("|---|---|---|");
    let row = |name: &str, v: &Vec<f64>| {
        if v.is_empty() {
            return; // a part left out (SM_BAKES_ONLY)
        }
        let m = median(v.clone());
        println!("| {name} | {m:.3} | {:.3} |", nv as f64 / m / 1e6);
    };
    row("bake_projection, surface, shadows off", &t_off);
    row(
        "bake_projection, surface, shadows off: CPU s (user + sys)",
        &cpu_off,
    );
    row("bake_projection, surface, shadows on", &t_on);
    row(
        "bake_projection, surface, shadows on: CPU s (user + sys)",
        &cpu_on,
    );
    row("  part: tessellate (copy of the mesh)", &t_tess);
    row("  part: one shadow ray per vertex (BVH)", &t_rays);
    row("  part: error probe, 7 samples x every triangle", &t_probe);
    row("  part: summarize (sort) 7 x 2M error samples", &t_sort);
    println!("all runs, s: off {t_off:.3?}");
    println!("all runs, s: on  {t_on:.3?}");
    println!("all runs, CPU s: off {cpu_off:.2?}, on {cpu_on:.2?}");
}
