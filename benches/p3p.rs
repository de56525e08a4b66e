//! ns per solve of the two P3P depth solvers on the benchmark's two instance sets
//! (benches/common/p3p_instances.rs: ours, the stress test's distribution with sides 0.1–10,
//! depths 0.1–100 and a 120° field of view; and Ding et al. 2023's distribution), with the
//! success counts (true depths among the solutions to 1e-6) printed before timing.
//!
//! Run: `cargo bench --bench p3p`.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use slidecast::geom::p3p;
use std::hint::black_box;

#[path = "common/p3p_instances.rs"]
mod p3p_instances;
use p3p_instances::{Inst, N, Solver};

fn count(name: &str, set_name: &str, f: Solver, set: &[Inst]) {
    let (mut ok, mut sols) = (0, 0);
    for i in set {
        let s = f(
            i.rays[0], i.rays[1], i.rays[2], i.sides[0], i.sides[1], i.sides[2],
        );
        sols += s.len();
        ok += p3p_instances::found(i, &s) as usize;
    }
    eprintln!(
        "{name} on {set_name}: true depths found in {ok} of {} (failures {}), {sols} solutions in all",
        set.len(),
        set.len() - ok
    );
}

fn bench(c: &mut Criterion) {
    let solvers = [
        ("lambda_twist", p3p::solve_lambda_twist as Solver),
        ("quartic", p3p::solve_quartic as Solver),
    ];
    for set_name in ["ours", "ding"] {
        let set = p3p_instances::by_name(set_name).expect("a listed set");
        for (name, f) in solvers {
            count(name, set_name, f, &set);
        }
        let mut g = c.benchmark_group(format!("p3p_solve_{set_name}"));
        g.throughput(Throughput::Elements(N as u64));
        for (name, f) in solvers {
            g.bench_function(name, |b| {
                b.iter(|| {
                    let mut n = 0usize;
                    for i in &set {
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
                    black_box(n)
                })
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
