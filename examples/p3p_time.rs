//! ns per solve of the two P3P depth solvers, side by side in one run, on the P3P benchmark's
//! instance set (benches/p3p.rs: sides 0.1–10, depths 0.1–100, 120° field of view), robust to a
//! loaded machine: each solver sweeps the whole set `ROUNDS` times, interleaved with the other,
//! and the minimum and median sweep are reported (the minimum is the least disturbed).
//!
//! Run: `cargo run --release --example p3p_time`, or for CPU time apart from waiting on a
//! loaded machine: `perf stat -e task-clock target/release/examples/p3p_time lambda_twist` (and
//! `quartic`, `none`): ns/solve = (task-clock − that of `none`) / (ROUNDS · N).

use slidecast::geom::p3p;
use std::hint::black_box;
use std::time::Instant;

/// Sweeps per solver.
const ROUNDS: usize = 41;

#[path = "../benches/common/p3p_instances.rs"]
mod p3p_instances;
use p3p_instances::{Inst, N, Solver, instances};

fn sweep(f: Solver, set: &[Inst]) -> (f64, usize) {
    let t0 = Instant::now();
    let mut n = 0usize;
    for i in set {
        let s = f(
            black_box(i.rays[0]),
            black_box(i.rays[1]),
            black_box(i.rays[2]),
            black_box(i.sides[0]),
            black_box(i.sides[1]),
            black_box(i.sides[2]),
        );
        n += s.len();
    }
    (
        t0.elapsed().as_secs_f64() * 1e9 / set.len() as f64,
        black_box(n),
    )
}

fn main() {
    let set = instances();
    let solvers: [(&str, Solver); 2] = [
        ("lambda_twist", p3p::solve_lambda_twist),
        ("quartic", p3p::solve_quartic),
    ];
    // `p3p_time <solver>|none`: only that solver's sweeps (or none), nothing printed, so that
    // `perf stat -e task-clock` measures its CPU time apart from the instance generation.
    if let Some(only) = std::env::args().nth(1) {
        let mut n = 0;
        for (name, f) in &solvers {
            if *name == only {
                for _ in 0..ROUNDS {
                    n += sweep(*f, &set).1;
                }
            }
        }
        black_box(n);
        return;
    }
    let mut times = vec![Vec::new(); solvers.len()];
    for _ in 0..ROUNDS {
        for (k, (_, f)) in solvers.iter().enumerate() {
            times[k].push(sweep(*f, &set).0);
        }
    }
    for (k, (name, f)) in solvers.iter().enumerate() {
        let t = &mut times[k];
        t.sort_by(f64::total_cmp);
        let ok = set
            .iter()
            .filter(|i| {
                f(
                    i.rays[0], i.rays[1], i.rays[2], i.sides[0], i.sides[1], i.sides[2],
                )
                .iter()
                .any(|d| {
                    let e = [d.x, d.y, d.z];
                    (0..3).all(|j| ((e[j] - i.depths[j]) / i.depths[j]).abs() <= 1e-6)
                })
            })
            .count();
        println!(
            "{name:>12}: {:7.1} ns/solve min, {:7.1} median over {ROUNDS} sweeps of {N}; true depths found in {ok} of {N}",
            t[0],
            t[t.len() / 2]
        );
    }
}
