//! ns per solve of the two P3P depth solvers on the benchmark's two instance sets
//! (benches/common/p3p_instances.rs: ours, sides 0.1–10, depths 0.1–100, 120° field of view; and
//! Ding et al. 2023's distribution), with the success counts.
//!
//! * `p3p_time`: wall clock, robust to a loaded machine: each solver sweeps each set `ROUNDS`
//!   times, interleaved with the others, and the minimum and median sweep are reported (the
//!   minimum is the least disturbed); then the success counts (true depths among the solutions
//!   to 1e-6 relative, per depth) and the count of non-finite or non-positive outputs.
//! * `p3p_time <solver> [ours|ding]`, solver `lambda_twist`, `quartic` or `none`: only that
//!   solver's `ROUNDS` sweeps of that set (default `ours`), nothing printed, so that
//!   `perf stat -e task-clock target/release/examples/p3p_time lambda_twist ding` measures its
//!   CPU time apart from waiting on a loaded machine: ns/solve = (task-clock − that of
//!   `none`) / (ROUNDS · N), `none` timing the instance generation alone.
//! * `p3p_time export DIR`: writes both sets to `DIR/ours.f64` and `DIR/ding.f64` (see
//!   `p3p_instances::write_f64`), so a peer solver can be timed on the same instances.

use slidecast::geom::p3p;
use std::hint::black_box;
use std::process::ExitCode;
use std::time::Instant;

/// Sweeps per solver and set.
const ROUNDS: usize = 41;

#[path = "../benches/common/p3p_instances.rs"]
mod p3p_instances;
use p3p_instances::{Inst, N, Solver};

const SOLVERS: [(&str, Solver); 2] = [
    ("lambda_twist", p3p::solve_lambda_twist),
    ("quartic", p3p::solve_quartic),
];

const SETS: [&str; 2] = ["ours", "ding"];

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

/// (true depths found, outputs not finite and positive).
fn success(f: Solver, set: &[Inst]) -> (usize, usize) {
    let (mut ok, mut bad) = (0, 0);
    for i in set {
        let s = f(
            i.rays[0], i.rays[1], i.rays[2], i.sides[0], i.sides[1], i.sides[2],
        );
        ok += p3p_instances::found(i, &s) as usize;
        bad += s
            .iter()
            .filter(|d| ![d.x, d.y, d.z].iter().all(|v| v.is_finite() && *v > 0.0))
            .count();
    }
    (ok, bad)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        None => {}
        Some("export") => {
            let Some(dir) = args.get(1) else {
                eprintln!("usage: p3p_time export DIR");
                return ExitCode::from(2);
            };
            for name in SETS {
                let path = std::path::Path::new(dir).join(format!("{name}.f64"));
                let set = p3p_instances::by_name(name).expect("a listed set");
                if let Err(e) = p3p_instances::write_f64(&set, &path) {
                    eprintln!("p3p_time: cannot write {}: {e}", path.display());
                    return ExitCode::from(1);
                }
            }
            return ExitCode::SUCCESS;
        }
        Some(only) => {
            let set_name = args.get(1).map_or("ours", String::as_str);
            let solver = SOLVERS.iter().find(|(name, _)| *name == only);
            let (Some(set), true) = (
                p3p_instances::by_name(set_name),
                solver.is_some() || only == "none",
            ) else {
                eprintln!("usage: p3p_time [lambda_twist|quartic|none [ours|ding]] | export DIR");
                return ExitCode::from(2);
            };
            let mut n = 0;
            if let Some((_, f)) = solver {
                for _ in 0..ROUNDS {
                    n += sweep(*f, &set).1;
                }
            }
            black_box(n);
            return ExitCode::SUCCESS;
        }
    }
    let sets = SETS.map(|name| p3p_instances::by_name(name).expect("a listed set"));
    let mut times = vec![Vec::new(); SOLVERS.len() * SETS.len()];
    for _ in 0..ROUNDS {
        for (k, (_, f)) in SOLVERS.iter().enumerate() {
            for (j, set) in sets.iter().enumerate() {
                times[k * SETS.len() + j].push(sweep(*f, set).0);
            }
        }
    }
    for (k, (name, f)) in SOLVERS.iter().enumerate() {
        for (j, set) in sets.iter().enumerate() {
            let t = &mut times[k * SETS.len() + j];
            t.sort_by(f64::total_cmp);
            let (ok, bad) = success(*f, set);
            println!(
                "{name:>12} on {:>4}: {:7.1} ns/solve min, {:7.1} median over {ROUNDS} sweeps of {N}; true depths found in {ok} of {N}, {bad} outputs not finite and positive",
                SETS[j],
                t[0],
                t[t.len() / 2]
            );
        }
    }
    ExitCode::SUCCESS
}
