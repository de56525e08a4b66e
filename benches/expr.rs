//! Evaluation speed of `math::expr` on graph-height expressions typical of the thesis:
//! the expression, its partial derivatives, and a hand-written Rust closure as the floor.
//!
//! Run: `cargo bench --bench expr -- --warm-up-time 1 --measurement-time 2`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use slidecast::math::expr::{Expr, ExprSet};

/// Variables in the order graph heights use them.
const VARS: [&str; 3] = ["x", "y", "t"];

type Direct = fn(f64, f64, f64) -> f64;

/// (name, source, direct f, direct df/dx)
const CASES: [(&str, &str, Direct, Direct); 3] = [
    (
        "simple",
        "sin(x)+cos(y)",
        |x, y, _| x.sin() + y.cos(),
        |x, _, _| x.cos(),
    ),
    (
        "waves",
        "0.8*sin(1.3*x + 2*t) + 0.5*cos(y - t) + 0.3*sin(2*x + 3*t)",
        |x, y, t| {
            0.8 * (1.3 * x + 2.0 * t).sin() + 0.5 * (y - t).cos() + 0.3 * (2.0 * x + 3.0 * t).sin()
        },
        |x, _, t| 0.8 * 1.3 * (1.3 * x + 2.0 * t).cos() + 0.3 * 2.0 * (2.0 * x + 3.0 * t).cos(),
    ),
    (
        "ripple",
        "exp(-(x^2+y^2)/8)*cos(sqrt(x^2+y^2))",
        |x, y, _| (-(x * x + y * y) / 8.0).exp() * (x * x + y * y).sqrt().cos(),
        |x, y, _| {
            let r2 = x * x + y * y;
            let r = r2.sqrt();
            let g = (-r2 / 8.0).exp();
            g * (-x / 4.0) * r.cos() - g * r.sin() * x / r
        },
    ),
];

/// A few points cycled through so that nothing is evaluated at one fixed input.
const POINTS: [[f64; 3]; 4] = [
    [0.3, -1.2, 0.5],
    [2.1, 0.7, 1.25],
    [-3.4, 2.2, 0.0],
    [1.0, 1.0, 3.3],
];

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("expr");
    for (name, source, direct, direct_dx) in CASES {
        let e = Expr::parse(source, &VARS).expect("bench expression parses");
        let dx = e.derivative(0);
        let dy = e.derivative(1);
        let mut k = 0usize;
        group.bench_function(format!("{name}/eval"), |b| {
            b.iter(|| {
                k = (k + 1) & 3;
                e.eval(black_box(&POINTS[k]))
            })
        });
        group.bench_function(format!("{name}/eval_dx"), |b| {
            b.iter(|| {
                k = (k + 1) & 3;
                dx.eval(black_box(&POINTS[k]))
            })
        });
        group.bench_function(format!("{name}/eval_f_dx_dy"), |b| {
            b.iter(|| {
                k = (k + 1) & 3;
                let p = black_box(&POINTS[k]);
                (e.eval(p), dx.eval(p), dy.eval(p))
            })
        });
        let set = ExprSet::with_derivatives(&e, &[0, 1]);
        group.bench_function(format!("{name}/set_f_dx_dy"), |b| {
            b.iter(|| {
                k = (k + 1) & 3;
                let mut out = [0.0; 3];
                set.eval_into(black_box(&POINTS[k]), &mut out);
                out
            })
        });
        group.bench_function(format!("{name}/rust_f"), |b| {
            b.iter(|| {
                k = (k + 1) & 3;
                let [x, y, t] = *black_box(&POINTS[k]);
                direct(x, y, t)
            })
        });
        group.bench_function(format!("{name}/rust_dx"), |b| {
            b.iter(|| {
                k = (k + 1) & 3;
                let [x, y, t] = *black_box(&POINTS[k]);
                direct_dx(x, y, t)
            })
        });
        group.bench_function(format!("{name}/parse"), |b| {
            b.iter(|| Expr::parse(black_box(source), &VARS))
        });
        group.bench_function(format!("{name}/derivative"), |b| {
            b.iter(|| black_box(&e).derivative(0))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
