//! Slide-method ray casting: rays per second on one core and the largest hit error, per surface
//! and intersection method, against a reference converged to adjacent doubles.
//!
//! `cargo run --release --example ray_table` prints the README's table. Timings are the median
//! CPU time of the casting thread (`/proc/thread-self/schedstat`, so waiting on a loaded machine
//! does not count) over 7 runs of the same 256 x 256 slide grid (65 536 rays), one thread.
//! `ray_table rates [ROUNDS] [SURFACE/METHOD ...]` prints only the rates (no reference hits,
//! which take most of the full table's time), medians of `ROUNDS` runs (default 15), of the
//! cases named (all when none is, e.g. `graph/robust torus/exact`): quick enough to interleave
//! with another build's binary.

use std::path::Path;

use glam::DVec2;
use slidecast::geom::Ray;
use slidecast::scene::parse_scene;
use slidecast::surface::{IntersectMethod, PosedSurface};

const SCENE: &str = include_str!("../benches/ray_scene.toml");

/// CPU time this thread has run, in seconds (Linux's schedstat: nanoseconds on the CPU first).
fn thread_cpu_seconds() -> f64 {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").expect("schedstat");
    let ns: u64 = text
        .split_whitespace()
        .next()
        .and_then(|v| v.parse().ok())
        .expect("schedstat's first field");
    ns as f64 * 1e-9
}

/// Median rate, in M rays/s of CPU time, of `rounds` casts of `rays` on `s` by `m`, and the hits
/// of the last one.
fn time_casts(
    s: &PosedSurface,
    rays: &[Ray],
    m: IntersectMethod,
    rounds: usize,
) -> (f64, Vec<Option<glam::DVec3>>) {
    let mut times = Vec::new();
    let mut hits = Vec::new();
    for _ in 0..rounds {
        let start = thread_cpu_seconds();
        hits = rays
            .iter()
            .map(|r| s.cast_ray(r, (1.0, f64::INFINITY), m).map(|h| h.at.point))
            .collect();
        times.push(thread_cpu_seconds() - start);
    }
    times.sort_by(f64::total_cmp);
    (rays.len() as f64 / times[rounds / 2] / 1e6, hits)
}

/// The first root of `g` on the fine bracket `[t0, t1]`, bisected to adjacent doubles.
fn bisect(g: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64) -> f64 {
    let ga = g(a);
    loop {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            return m;
        }
        if (g(m) < 0.0) == (ga < 0.0) {
            a = m
        } else {
            b = m
        }
    }
}

/// Reference hit: sample `g` 64 times finer than the robust method does, then bisect.
fn reference(s: &PosedSurface, ray: &Ray, implicit: &dyn Fn(glam::DVec3) -> f64) -> Option<f64> {
    let b = s.bounds().expanded(1e-6);
    let (t0, t1) = b.ray_interval(ray, (1.0, f64::INFINITY))?;
    let g = |t: f64| implicit(ray.at(t));
    let n = 20_000;
    let mut prev = (t0, g(t0));
    for i in 1..=n {
        let t = t0 + (t1 - t0) * i as f64 / n as f64;
        let v = g(t);
        if (v < 0.0) != (prev.1 < 0.0) {
            return Some(bisect(&g, prev.0, t));
        }
        prev = (t, v);
    }
    None
}

/// One row group of the table: the surface's name, its index in the scene, its implicit
/// function (zero on the surface, for the reference hits) and the methods to time.
type Case<'a> = (
    &'a str,
    usize,
    &'a dyn Fn(glam::DVec3) -> f64,
    &'a [IntersectMethod],
);

fn main() {
    let scene = parse_scene(SCENE, Path::new("rays.toml"), Path::new(".")).expect("scene");
    let pose = scene.pose(0).expect("pose");
    let proj = &pose.projectors[0];
    let n = 256;
    let rays: Vec<Ray> = (0..n * n)
        .map(|k| {
            proj.frame.ray_through(
                proj.light,
                DVec2::new(
                    (k % n) as f64 / (n - 1) as f64,
                    (k / n) as f64 / (n - 1) as f64,
                ),
            )
        })
        .collect();
    let graph = |p: glam::DVec3| {
        p.z - (0.6 * (0.8 * p.x).sin()
            + 0.4 * (0.9 * p.y).cos()
            + 0.25 * (1.7 * p.x + 1.3 * p.y).sin())
    };
    let quartic = |p: glam::DVec3| {
        p.z - (0.0015 * p.x.powi(4) - 0.04 * p.x * p.x
            + 0.05 * p.x
            + 0.002 * p.y.powi(4)
            + 0.004 * p.y.powi(3)
            - 0.06 * p.y * p.y
            + 0.4)
    };
    let torus = |p: glam::DVec3| {
        let a = glam::DVec3::new(0.3, -0.5, 1.0).normalize();
        let q = p - glam::DVec3::new(0.0, 0.0, 0.5);
        let along = q.dot(a);
        let radial = (q - a * along).length();
        (radial - 3.2).powi(2) + along * along - 1.1 * 1.1
    };
    let cases: [Case; 3] = [
        (
            "graph",
            0,
            &graph,
            &[
                IntersectMethod::Robust,
                IntersectMethod::Newton,
                IntersectMethod::March,
            ],
        ),
        (
            "quartic",
            1,
            &quartic,
            &[
                IntersectMethod::Exact,
                IntersectMethod::Robust,
                IntersectMethod::Newton,
                IntersectMethod::March,
            ],
        ),
        (
            "torus",
            2,
            &torus,
            &[
                IntersectMethod::Exact,
                IntersectMethod::Robust,
                IntersectMethod::Newton,
                IntersectMethod::March,
            ],
        ),
    ];
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("rates") {
        let rounds = args
            .get(1)
            .and_then(|v| v.parse().ok())
            .unwrap_or(15usize)
            .max(1);
        let wanted = &args[2.min(args.len())..];
        for (name, index, _, methods) in cases {
            for &m in methods {
                let case = format!("{name}/{}", m.name());
                if !wanted.is_empty() && !wanted.contains(&case) {
                    continue;
                }
                let (rate, _) = time_casts(&pose.surfaces[index], &rays, m, rounds);
                println!("{name} {} {rate:.3}", m.name());
            }
        }
        return;
    }
    println!(
        "| surface | method | M rays/s (1 core) | hits | largest hit error / scene size | misses vs reference |"
    );
    println!("|---|---|---|---|---|---|");
    for (name, index, implicit, methods) in cases {
        let s = &pose.surfaces[index];
        let scale = s.scale();
        let refs: Vec<Option<glam::DVec3>> = rays
            .iter()
            .map(|r| reference(s, r, implicit).map(|t| r.at(t)))
            .collect();
        for &m in methods {
            let (rate, hits) = time_casts(s, &rays, m, 7);
            let mut worst: f64 = 0.0;
            let mut disagree = 0;
            for (h, r) in hits.iter().zip(&refs) {
                match (h, r) {
                    (Some(h), Some(r)) => worst = worst.max((*h - *r).length() / scale),
                    (None, None) => {}
                    _ => disagree += 1,
                }
            }
            let count = hits.iter().filter(|h| h.is_some()).count();
            println!(
                "| {name} | {} | {rate:.2} | {count} | {worst:.1e} | {disagree} |",
                m.name()
            );
        }
    }
}
