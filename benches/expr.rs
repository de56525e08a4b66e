//! Evaluation speed of `math::expr` on graph-height expressions typical of the thesis:
//! the expression, its partial derivatives, and a hand-written Rust closure as the floor.
//!
//! Run: `cargo bench --bench expr -- --warm-up-time 1 --measurement-time 2`
//!
//! `<case>/set_f_dx_dy_x8`, `<case>/lanes_f_dx_dy`, `<case>/lanes_fast_f_dx_dy`: height and
//! gradient at a group of [`LANES`] points, by the scalar program point by point, by the group
//! evaluator (`ExprSet::eval_lanes`, the same bits), and by the group evaluator with polynomial
//! `sin` and `cos` (`ExprSet::eval_lanes_fast`, what the error probe's pins use).
//!
//! Against exmex 0.21 (the README's Expressions table), the same sources parsed by
//! `exmex::parse` and differentiated by its `partial`: `<case>/exmex_f` evaluates the height,
//! `<case>/exmex_f_dx_dy` the height and both partials (three evaluations; exmex has no joint
//! program), beside our `<case>/eval` and `<case>/set_f_dx_dy`. Before timing, both libraries'
//! values are checked to agree at every point, so the two sides compute the same functions.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use slidecast::math::expr::{Expr, ExprSet, LANES, Lanes};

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
        // a group of LANES points (the error probe's seven samples and one spare), per group:
        // the scalar program at each point, the group evaluator bit for bit, and with its
        // polynomial sin and cos
        let lanes: [Lanes; 3] =
            std::array::from_fn(|v| std::array::from_fn(|k| POINTS[k % 4][v] + 0.1 * k as f64));
        group.bench_function(format!("{name}/set_f_dx_dy_x{LANES}"), |b| {
            b.iter(|| {
                let p = black_box(&lanes);
                let mut out = [[0.0; LANES]; 3];
                for k in 0..LANES {
                    let mut one = [0.0; 3];
                    set.eval_into(&[p[0][k], p[1][k], p[2][k]], &mut one);
                    for j in 0..3 {
                        out[j][k] = one[j];
                    }
                }
                out
            })
        });
        group.bench_function(format!("{name}/lanes_f_dx_dy"), |b| {
            b.iter(|| {
                let mut out = [[0.0; LANES]; 3];
                set.eval_lanes(black_box(&lanes), &mut out);
                out
            })
        });
        group.bench_function(format!("{name}/lanes_fast_f_dx_dy"), |b| {
            b.iter(|| {
                let mut out = [[0.0; LANES]; 3];
                set.eval_lanes_fast(black_box(&lanes), &mut out);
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
        let theirs = exmex_side::Compiled::new(source, &VARS, &POINTS);
        for (i, p) in POINTS.iter().enumerate() {
            let ours = [e.eval(p), dx.eval(p), dy.eval(p)];
            let exmex = theirs.f_dx_dy(i);
            for (a, b) in ours.iter().zip(exmex) {
                assert!(
                    (a - b).abs() <= 1e-12 * (1.0 + a.abs()),
                    "{name} at {p:?}: ours {ours:?}, exmex {exmex:?}"
                );
            }
        }
        group.bench_function(format!("{name}/exmex_f"), |b| {
            b.iter(|| {
                k = (k + 1) & 3;
                theirs.f(black_box(k))
            })
        });
        group.bench_function(format!("{name}/exmex_f_dx_dy"), |b| {
            b.iter(|| {
                k = (k + 1) & 3;
                theirs.f_dx_dy(black_box(k))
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

/// The exmex side of the comparison.
mod exmex_side {
    use exmex::prelude::*;

    /// An expression parsed by exmex with its partial derivatives in `x` and `y`, and the bench's
    /// points as each of them takes its arguments.
    pub struct Compiled {
        f: Ordered,
        dx: Ordered,
        dy: Ordered,
    }

    /// An exmex expression and the points in its own variable order: exmex numbers the variables
    /// that occur alphabetically (`t` before `x`), and a derivative may have fewer of them. The
    /// points are reordered once here, so that timing sees exmex's evaluation alone.
    struct Ordered {
        expr: FlatEx<f64>,
        args: Vec<Vec<f64>>,
    }

    impl Ordered {
        fn new(expr: FlatEx<f64>, vars: &[&str], points: &[[f64; 3]]) -> Ordered {
            let args = points
                .iter()
                .map(|p| {
                    expr.var_names()
                        .iter()
                        .map(|n| {
                            p[vars
                                .iter()
                                .position(|v| v == n)
                                .expect("a variable of ours")]
                        })
                        .collect()
                })
                .collect();
            Ordered { expr, args }
        }

        fn eval(&self, point: usize) -> f64 {
            self.expr.eval(&self.args[point]).expect("exmex evaluates")
        }
    }

    impl Compiled {
        /// `source` in the variables `vars` (ours: `x`, `y`, `t`), to be evaluated at `points`.
        pub fn new(source: &str, vars: &[&str], points: &[[f64; 3]]) -> Compiled {
            let f = exmex::parse::<f64>(source).expect("exmex parses the bench expression");
            let index = |name: &str| {
                f.var_names()
                    .iter()
                    .position(|v| v == name)
                    .expect("the expression uses x and y")
            };
            let dx = f
                .clone()
                .partial(index("x"))
                .expect("exmex differentiates in x");
            let dy = f
                .clone()
                .partial(index("y"))
                .expect("exmex differentiates in y");
            Compiled {
                f: Ordered::new(f, vars, points),
                dx: Ordered::new(dx, vars, points),
                dy: Ordered::new(dy, vars, points),
            }
        }

        /// The height at point number `point`.
        pub fn f(&self, point: usize) -> f64 {
            self.f.eval(point)
        }

        /// The height and its partials in `x` and `y` at point number `point`: three
        /// evaluations.
        pub fn f_dx_dy(&self, point: usize) -> [f64; 3] {
            [self.f.eval(point), self.dx.eval(point), self.dy.eval(point)]
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
