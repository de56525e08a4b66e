//! ns per solve of the two P3P depth solvers, side by side in one run, on the P3P benchmark's
//! instance set (benches/p3p.rs: sides 0.1–10, depths 0.1–100, 120° field of view), robust to a
//! loaded machine: each solver sweeps the whole set `ROUNDS` times, interleaved with the other,
//! and the minimum and median sweep are reported (the minimum is the least disturbed).
//!
//! Run: `cargo run --release --example p3p_time`, or for CPU time apart from waiting on a
//! loaded machine: `perf stat -e task-clock target/release/examples/p3p_time lambda_twist` (and
//! `quartic`, `none`): ns/solve = (task-clock − that of `none`) / (ROUNDS · N).

use glam::{DQuat, DVec3};
use slidecast::geom::p3p;
use std::hint::black_box;
use std::time::Instant;

/// Sweeps per solver.
const ROUNDS: usize = 41;

const N: usize = 10_000;

struct Rng(u64);
impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn f(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f()
    }
    fn log_range(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.f()).exp()
    }
}

struct Inst {
    rays: [DVec3; 3],
    sides: [f64; 3],
    depths: [f64; 3],
}

fn instances() -> Vec<Inst> {
    let mut rng = Rng(0xBE4C_0001);
    let cos_max = 60f64.to_radians().cos();
    let mut out = Vec::with_capacity(N);
    while out.len() < N {
        let p = [
            DVec3::new(rng.f(), rng.f(), 0.0),
            DVec3::new(rng.f(), rng.f(), 0.0),
            DVec3::new(rng.f(), rng.f(), 0.0),
        ];
        let l = [
            (p[0] - p[1]).length(),
            (p[1] - p[2]).length(),
            (p[2] - p[0]).length(),
        ];
        let s = rng.log_range(0.1, 10.0) / l[0].max(l[1]).max(l[2]);
        if l[0].min(l[1]).min(l[2]) * s < 0.1 {
            continue;
        }
        let cen = (p[0] + p[1] + p[2]) / 3.0;
        let (u1, u2, u3) = (rng.f(), rng.f(), rng.f());
        let t = core::f64::consts::TAU;
        let rot = DQuat::from_xyzw(
            (1.0 - u1).sqrt() * (t * u2).sin(),
            (1.0 - u1).sqrt() * (t * u2).cos(),
            u1.sqrt() * (t * u3).sin(),
            u1.sqrt() * (t * u3).cos(),
        )
        .normalize();
        let ct = rng.range(cos_max, 1.0);
        let ph = rng.range(0.0, t);
        let dir = DVec3::new(
            (1.0 - ct * ct).sqrt() * ph.cos(),
            (1.0 - ct * ct).sqrt() * ph.sin(),
            ct,
        );
        let dist = rng.log_range(0.1, 100.0);
        let pts = p.map(|q| rot * ((q - cen) * s) + dir * dist);
        let d = pts.map(|q| q.length());
        if !(0..3).all(|i| d[i] >= 0.1 && d[i] <= 100.0 && pts[i].z / d[i] >= cos_max) {
            continue;
        }
        out.push(Inst {
            rays: [pts[0] / d[0], pts[1] / d[1], pts[2] / d[2]],
            sides: [
                (pts[0] - pts[1]).length(),
                (pts[1] - pts[2]).length(),
                (pts[2] - pts[0]).length(),
            ],
            depths: d,
        });
    }
    out
}

type Solver = fn(DVec3, DVec3, DVec3, f64, f64, f64) -> p3p::P3pSolutions;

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
