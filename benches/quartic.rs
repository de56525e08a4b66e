//! ns per quartic solve: `slidecast::geom::poly::solve_quartic` / `first_root_in` vs
//! `roots::find_roots_quartic` (roots 0.0.8) on the same sets of quartics (`benches/sets.rs`).
//!
//! * `quartic_random_set`: the first `SET_LEN` polynomials of the random-coefficient set of
//!   `tests/quartic_stress.rs` (same generator and seed: half with coefficients uniform in
//!   [−1, 1], half with coefficients ±10^U(−4, 4)); the accuracy of both solvers on that set is
//!   measured there (`random_coefficients_vs_double_double_reference`, run with `--nocapture`).
//! * `quartic_torus_rays`: ray–torus quartics (typical ray-casting input: 0, 2 or 4 real roots),
//!   `first_root_in` on `(1, ∞)` and on the bounded `(1, 6)`.
//! * `first_root_bracketed` (the ray casts' cheap path, `src/geom/poly/bracket.rs`) on the
//!   bounded intervals: `(1, 6)` for the torus rays, `(−1, 1)` for the random set.
//!
//! Run: `cargo bench --bench quartic -- --warm-up-time 1 --measurement-time 3`.
//! Criterion reports the time per iteration over the whole set; divide by `SET_LEN` (the
//! "thrpt" line gives solves per second directly).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use slidecast::geom::poly::{first_root_bracketed, first_root_in, solve_quartic};
use std::hint::black_box;

mod sets;
use sets::SET_LEN;

fn bench_set(c: &mut Criterion, name: &str, set: &[[f64; 5]], intervals: &[(&str, f64, f64)]) {
    let mut group = c.benchmark_group(name);
    group.throughput(Throughput::Elements(SET_LEN as u64));
    group.bench_function("slidecast_solve_quartic", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for q in set {
                let q = black_box(q);
                let r = solve_quartic(q[0], q[1], q[2], q[3], q[4]);
                acc += r.iter().sum::<f64>() + r.len() as f64;
            }
            black_box(acc)
        })
    });
    group.bench_function("roots_find_roots_quartic", |b| {
        b.iter(|| {
            let mut acc = 0.0;
            for q in set {
                let q = black_box(q);
                let r = roots::find_roots_quartic(q[0], q[1], q[2], q[3], q[4]);
                let s = r.as_ref();
                acc += s.iter().sum::<f64>() + s.len() as f64;
            }
            black_box(acc)
        })
    });
    for &(iname, lo, hi) in intervals {
        group.bench_function(format!("slidecast_first_root_in_{iname}"), |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for q in set {
                    let q = black_box(*q);
                    acc += first_root_in(q, lo, hi).unwrap_or(-1.0);
                }
                black_box(acc)
            })
        });
        if !hi.is_finite() {
            continue; // the bracketed solver hands infinite intervals to first_root_in
        }
        group.bench_function(format!("slidecast_first_root_bracketed_{iname}"), |b| {
            b.iter(|| {
                let mut acc = 0.0;
                for q in set {
                    let q = black_box(*q);
                    acc += first_root_bracketed(q, lo, hi).unwrap_or(-1.0);
                }
                black_box(acc)
            })
        });
    }
    group.finish();
}

fn bench_quartic(c: &mut Criterion) {
    bench_set(
        c,
        "quartic_random_set",
        &sets::random_set(),
        &[("0_inf", 0.0, f64::INFINITY), ("m1_1", -1.0, 1.0)],
    );
    bench_set(
        c,
        "quartic_torus_rays",
        &sets::torus_ray_set(),
        &[("1_inf", 1.0, f64::INFINITY), ("1_6", 1.0, 6.0)],
    );
}

criterion_group!(benches, bench_quartic);
criterion_main!(benches);
