//! The expression language's tests: values against the same functions written in Rust,
//! derivatives against central differences, printing, precedence, the compiler's sharing of
//! work, and every kind of parse error with its position. Fixed seeds throughout.

use super::eval::{INLINE, Op};
use super::*;
use crate::math::rng::SplitMix64;

const VARS: [&str; 3] = ["x", "y", "t"];

type F3 = fn(f64, f64, f64) -> f64;

/// An expression, the same function written in Rust, the ranges of x, y, t to sample, and a
/// guard that rejects points too close to a kink or branch cut for finite differences.
struct Case {
    src: &'static str,
    f: F3,
    ranges: [(f64, f64); 3],
    guard: fn(f64, f64, f64) -> bool,
}

const R: (f64, f64) = (-2.0, 2.0);
const POS: (f64, f64) = (0.3, 2.5);

fn case(src: &'static str, f: F3) -> Case {
    Case {
        src,
        f,
        ranges: [R, R, R],
        guard: |_, _, _| true,
    }
}

impl Case {
    fn r(mut self, x: (f64, f64), y: (f64, f64), t: (f64, f64)) -> Case {
        self.ranges = [x, y, t];
        self
    }
    fn guard(mut self, g: fn(f64, f64, f64) -> bool) -> Case {
        self.guard = g;
        self
    }
}

/// Every operator and function, on its own and composed, plus the thesis' graph heights.
fn cases() -> Vec<Case> {
    const KINK: f64 = 1e-3;
    vec![
        case("x + y - t", |x, y, t| x + y - t),
        case("x * y / (t + 3)", |x, y, t| x * y / (t + 3.0)),
        case("-x^2 + 3", |x, _, _| -(x * x) + 3.0),
        case("-(x - t) * y - -(2*x)", |x, y, t| -(x - t) * y + 2.0 * x),
        case("x^2", |x, _, _| x * x),
        case("x^3 - y^4", |x, y, _| x * x * x - y.powi(4)),
        case("x^-2", |x, _, _| 1.0 / (x * x)).r(POS, R, R),
        case("(-x)^5", |x, _, _| (-x).powi(5)),
        case("x^2.5", |x, _, _| x.powf(2.5)).r(POS, R, R),
        case("x^y", |x, y, _| x.powf(y)).r(POS, R, R),
        case("2^(x*t)", |x, _, t| 2f64.powf(x * t)),
        case("x^x", |x, _, _| x.powf(x)).r(POS, R, R),
        case("(x*y)^t", |x, y, t| (x * y).powf(t)).r(POS, POS, R),
        case("2^-x^2", |x, _, _| 2f64.powf(-(x * x))),
        case("e^x * pi", |x, _, _| x.exp() * std::f64::consts::PI),
        case("1/(1 + x^2)", |x, _, _| 1.0 / (1.0 + x * x)),
        case("x/y", |x, y, _| x / y).r(R, POS, R),
        case("(x - t)/(y + 3)", |x, y, t| (x - t) / (y + 3.0)),
        case("sin(x*y + t)", |x, y, t| (x * y + t).sin()),
        case("cos(x - 2*y)", |x, y, _| (x - 2.0 * y).cos()),
        case("tan(x)", |x, _, _| x.tan()).r((-1.2, 1.2), R, R),
        case("asin(x*y)", |x, y, _| (x * y).asin()).r((-0.9, 0.9), (-0.9, 0.9), R),
        case("acos(x/2)", |x, _, _| (x / 2.0).acos()).r((-1.8, 1.8), R, R),
        case("atan(x*y)", |x, y, _| (x * y).atan()),
        case("sinh(x)", |x, _, _| x.sinh()),
        case("cosh(x*y)", |x, y, _| (x * y).cosh()),
        case("tanh(x + y)", |x, y, _| (x + y).tanh()),
        case("exp(x*t)", |x, _, t| (x * t).exp()),
        case("ln(x)", |x, _, _| x.ln()).r(POS, R, R),
        case("ln(x^2 + y)", |x, y, _| (x * x + y).ln()).r(R, POS, R),
        case("log10(x*y)", |x, y, _| (x * y).log10()).r(POS, POS, R),
        case("sqrt(x^2 + y^2 + t)", |x, y, t| (x * x + y * y + t).sqrt()).r(R, R, (0.1, 2.0)),
        case("abs(x - y)", |x, y, _| (x - y).abs()).guard(|x, y, _| (x - y).abs() > KINK),
        case("atan2(y, x)", |x, y, _| y.atan2(x))
            .guard(|x, y, _| x * x + y * y > 0.01 && !(x < 0.0 && y.abs() < KINK)),
        case("min(x, y)", |x, y, _| x.min(y)).guard(|x, y, _| (x - y).abs() > KINK),
        case("max(x*t, y)", |x, y, t| (x * t).max(y)).guard(|x, y, t| (x * t - y).abs() > KINK),
        case("min(x^2, 2)", |x, _, _| (x * x).min(2.0)).guard(|x, _, _| (x * x - 2.0).abs() > KINK),
        case("sin(x)+cos(y)", |x, y, _| x.sin() + y.cos()),
        case(
            "0.8*sin(1.3*x + 2*t) + 0.5*cos(y - t) + 0.3*sin(2*x + 3*t)",
            |x, y, t| {
                0.8 * (1.3 * x + 2.0 * t).sin()
                    + 0.5 * (y - t).cos()
                    + 0.3 * (2.0 * x + 3.0 * t).sin()
            },
        ),
        case("exp(-(x^2+y^2)/8)*cos(sqrt(x^2+y^2))", |x, y, _| {
            (-(x * x + y * y) / 8.0).exp() * (x * x + y * y).sqrt().cos()
        })
        .guard(|x, y, _| x * x + y * y > 0.01),
    ]
}

/// `|got - want| <= rel * (1 + |want|)`, printing the difference otherwise.
fn assert_close(got: f64, want: f64, rel: f64, what: &str) {
    let diff = (got - want).abs();
    assert!(
        diff <= rel * (1.0 + want.abs()),
        "{what}: got {got:e}, want {want:e}, difference {diff:e} > {:e}",
        rel * (1.0 + want.abs())
    );
}

fn points(case: &Case, rng: &mut SplitMix64, n: usize) -> Vec<[f64; 3]> {
    let mut out = Vec::with_capacity(n);
    let mut draw = |(lo, hi): (f64, f64)| rng.range(lo, hi);
    while out.len() < n {
        let p = [
            draw(case.ranges[0]),
            draw(case.ranges[1]),
            draw(case.ranges[2]),
        ];
        if (case.guard)(p[0], p[1], p[2]) {
            out.push(p);
        }
    }
    out
}

#[test]
fn eval_matches_direct_rust() {
    let mut rng = SplitMix64::new(1);
    for case in cases() {
        let e = Expr::parse(case.src, &VARS).unwrap();
        for p in points(&case, &mut rng, 500) {
            let want = (case.f)(p[0], p[1], p[2]);
            // Folding c1*(c2*x) into (c1*c2)*x may change the last bits.
            assert_close(e.eval(&p), want, 1e-13, &format!("{} at {p:?}", case.src));
        }
    }
}

#[test]
fn derivatives_match_central_differences() {
    /// Step of the central difference; its error is ~ H^2 f'''/6 + eps |f| / H ~ 1e-10.
    const H: f64 = 1e-5;
    let mut rng = SplitMix64::new(2);
    let mut checked = 0;
    for case in cases() {
        let e = Expr::parse(case.src, &VARS).unwrap();
        for var in 0..3 {
            let d = e.derivative(var);
            for p in points(&case, &mut rng, 300) {
                let (mut lo, mut hi) = (p, p);
                lo[var] -= H;
                hi[var] += H;
                if !(case.guard)(lo[0], lo[1], lo[2]) || !(case.guard)(hi[0], hi[1], hi[2]) {
                    continue;
                }
                let f = |q: [f64; 3]| (case.f)(q[0], q[1], q[2]);
                let fd = (f(hi) - f(lo)) / (2.0 * H);
                let what = format!("d/d{} {} = {} at {p:?}", VARS[var], case.src, d.source());
                assert_close(d.eval(&p), fd, 1e-6 * (1.0 + f(p).abs()), &what);
                checked += 1;
            }
        }
    }
    assert!(checked > 30_000, "only {checked} points checked");
}

#[test]
fn second_derivatives_match_central_differences_of_first() {
    const H: f64 = 1e-5;
    let mut rng = SplitMix64::new(3);
    for case in cases() {
        let e = Expr::parse(case.src, &VARS).unwrap();
        for (v1, v2) in [(0, 0), (0, 1), (2, 0)] {
            let d1 = e.derivative(v1);
            let d2 = d1.derivative(v2);
            for p in points(&case, &mut rng, 50) {
                let (mut lo, mut hi) = (p, p);
                lo[v2] -= H;
                hi[v2] += H;
                if !(case.guard)(lo[0], lo[1], lo[2]) || !(case.guard)(hi[0], hi[1], hi[2]) {
                    continue;
                }
                let fd = (d1.eval(&hi) - d1.eval(&lo)) / (2.0 * H);
                let scale = 1.0 + d1.eval(&p).abs() + e.eval(&p).abs();
                let what = format!("d2 {} ({v1},{v2}) = {} at {p:?}", case.src, d2.source());
                assert_close(d2.eval(&p), fd, 1e-5 * scale, &what);
            }
        }
    }
}

#[test]
fn printed_form_parses_back_to_the_same_function() {
    let mut rng = SplitMix64::new(4);
    for case in cases() {
        let e = Expr::parse(case.src, &VARS).unwrap();
        let mut forms = vec![e.clone()];
        // Derivatives of abs/min/max print the internal sign/step functions.
        if !["abs", "min", "max"].iter().any(|f| case.src.contains(f)) {
            forms.extend((0..3).map(|v| e.derivative(v)));
        }
        for form in forms {
            let text = form.simplified();
            let again = Expr::parse(&text, &VARS)
                .unwrap_or_else(|err| panic!("`{text}` (from `{}`): {err}", case.src));
            for p in points(&case, &mut rng, 50) {
                assert_close(
                    again.eval(&p),
                    form.eval(&p),
                    1e-12,
                    &format!("`{text}` at {p:?}"),
                );
            }
        }
    }
}

#[test]
fn precedence_and_associativity() {
    let v = |s: &str| Expr::parse(s, &VARS).unwrap().eval(&[3.0, 2.0, 0.5]);
    assert_eq!(v("-x^2"), -9.0);
    assert_eq!(v("(-x)^2"), 9.0);
    assert_eq!(v("-2^2"), -4.0);
    assert_eq!(v("2^3^2"), 512.0);
    assert_eq!(v("2^-1"), 0.5);
    assert_eq!(v("2^-y^2"), 2f64.powi(-4));
    assert_eq!(v("1 - 2 - 3"), -4.0);
    assert_eq!(v("8 / 4 / 2"), 1.0);
    assert_eq!(v("2 * 3^2"), 18.0);
    assert_eq!(v("1 + 2 * 3"), 7.0);
    assert_eq!(v("(1 + 2) * 3"), 9.0);
    assert_eq!(v("x - -y"), 5.0);
    assert_eq!(v("--x"), 3.0);
    assert_eq!(v("+x"), 3.0);
    assert_eq!(v("-x*y"), -6.0);
    assert_eq!(v("x*-y"), -6.0);
    assert_eq!(v(" \t x\n*\ty "), 6.0);
}

#[test]
fn number_formats() {
    let v = |s: &str| Expr::parse(s, &[]).unwrap().eval(&[]);
    assert_eq!(v("1"), 1.0);
    assert_eq!(v("1.5"), 1.5);
    assert_eq!(v(".5"), 0.5);
    assert_eq!(v("5."), 5.0);
    assert_eq!(v("1e-3"), 1e-3);
    assert_eq!(v("2.5E+4"), 2.5e4);
    assert_eq!(v("2.5e4"), 2.5e4);
    assert_eq!(v("pi"), std::f64::consts::PI);
    assert_eq!(v("e"), std::f64::consts::E);
    assert_eq!(v("2*e"), 2.0 * std::f64::consts::E);
}

#[test]
fn integer_powers_are_multiplications() {
    let sq = Expr::parse("x^2", &VARS).unwrap();
    let cube = Expr::parse("x^3", &VARS).unwrap();
    let p7 = Expr::parse("x^7", &VARS).unwrap();
    assert_eq!(&*sq.program.code, &[Op::PushR(0), Op::Square]);
    assert_eq!(&*cube.program.code, &[Op::PushR(0), Op::Cube]);
    assert_eq!(&*p7.program.code, &[Op::PushR(0), Op::PowI(7)]);
    let mut rng = SplitMix64::new(5);
    for _ in 0..10_000 {
        let x = rng.range(-1e3, 1e3);
        let p = [x, 0.0, 0.0];
        assert_eq!(sq.eval(&p).to_bits(), (x * x).to_bits(), "x = {x}");
        assert_eq!(cube.eval(&p).to_bits(), (x * x * x).to_bits(), "x = {x}");
        assert_eq!(p7.eval(&p).to_bits(), x.powi(7).to_bits(), "x = {x}");
    }
    // Defined for negative bases, unlike powf with a non-integer exponent.
    assert_eq!(
        Expr::parse("x^3", &VARS).unwrap().eval(&[-2.0, 0.0, 0.0]),
        -8.0
    );
    assert_eq!(
        Expr::parse("x^-2", &VARS).unwrap().eval(&[-2.0, 0.0, 0.0]),
        0.25
    );
    // (x^2)^3 = x^6; x*x = x^2.
    assert_eq!(Expr::parse("(x^2)^3", &VARS).unwrap().simplified(), "x^6");
    assert_eq!(Expr::parse("x*x", &VARS).unwrap().simplified(), "x^2");
    // A non-integer constant exponent stays powf.
    assert_eq!(
        &*Expr::parse("x^2.5", &VARS).unwrap().program.code,
        &[Op::PushR(0), Op::PowC(2.5)]
    );
}

#[test]
fn constant_folding_and_simplification() {
    let p = |s: &str| Expr::parse(s, &VARS).unwrap();
    let two_pi = p("2*pi");
    assert!(two_pi.is_constant());
    assert_eq!(two_pi.eval(&[]), 2.0 * std::f64::consts::PI);
    assert!(p("sin(pi/2) * 3 + atan2(1, 1)").is_constant());
    assert!(p("t*0 + 1").is_constant());
    assert!(!p("x + 0*t").depends_on(2));
    assert!(p("x + 0*t").depends_on(0));
    assert!(!p("x").is_constant());
    assert_eq!(p("2*x*3").simplified(), "6*x");
    assert_eq!(p("1*x + 0").simplified(), "x");
    assert_eq!(p("x - x").simplified(), "0");
    assert_eq!(p("x^1").simplified(), "x");
    assert_eq!(p("x^0 * y").simplified(), "y");
    assert_eq!(p("-(-x)").simplified(), "x");
    assert_eq!(p("x / 1").simplified(), "x");
    // derivatives are simplified too
    assert_eq!(p("x^2").derivative(0).simplified(), "2*x");
    assert_eq!(p("3*x + t").derivative(0).simplified(), "3");
    assert!(p("3*x + t").derivative(0).is_constant());
    assert_eq!(p("x*y").derivative(0).simplified(), "y");
    assert_eq!(p("sin(x)").derivative(0).simplified(), "cos(x)");
    assert!(p("sin(x)").derivative(2).is_constant());
    assert_eq!(p("sin(x)").derivative(2).eval(&[1.0, 2.0, 3.0]), 0.0);
    assert!(!p("sin(x) + y").derivative(0).depends_on(1));
    // A variable shadows a constant of the same name.
    assert_eq!(Expr::parse("e", &["e"]).unwrap().eval(&[4.0]), 4.0);
}

#[test]
fn source_and_depends_on() {
    let e = Expr::parse("0.8*sin(1.3*x + 2*t)", &VARS).unwrap();
    assert_eq!(e.source(), "0.8*sin(1.3*x + 2*t)");
    assert!(e.depends_on(0) && !e.depends_on(1) && e.depends_on(2));
    assert!(!e.depends_on(7));
    assert!(!e.is_constant());
    let dx = e.derivative(0);
    assert_eq!(dx.source(), dx.simplified());
    assert!(dx.depends_on(2));
}

#[test]
fn constant_constructor() {
    let k = Expr::constant(2.5);
    assert!(k.is_constant());
    assert_eq!(k.eval(&[]), 2.5);
    assert_eq!(k.eval(&[1.0, 2.0, 3.0]), 2.5);
    assert_eq!(k.source(), "2.5");
    assert!(!k.depends_on(0));
    assert_eq!(k.derivative(0).eval(&[]), 0.0);
    assert_eq!(Expr::constant(-3.0).source(), "-3");
    assert_eq!(Expr::constant(f64::NAN).eval_checked(&[]), None);
}

#[test]
fn eval_checked_rejects_non_finite() {
    let p = |s: &str| Expr::parse(s, &VARS).unwrap();
    assert_eq!(p("1/x").eval_checked(&[0.0, 0.0, 0.0]), None);
    assert_eq!(p("sqrt(x)").eval_checked(&[-1.0, 0.0, 0.0]), None);
    assert_eq!(p("ln(x)").eval_checked(&[0.0, 0.0, 0.0]), None);
    assert_eq!(p("exp(x)").eval_checked(&[1000.0, 0.0, 0.0]), None);
    assert_eq!(p("asin(x)").eval_checked(&[2.0, 0.0, 0.0]), None);
    assert_eq!(p("1/x").eval_checked(&[4.0, 0.0, 0.0]), Some(0.25));
    // Too few values is NaN (and so None), not a panic.
    assert!(p("x + y").eval(&[1.0]).is_nan());
    assert_eq!(p("x + y").eval_checked(&[1.0]), None);
    assert_eq!(p("x").eval(&[1.0]), 1.0);
}

#[test]
fn deep_operand_stack_uses_heap_buffer() {
    // Right-nested sums of non-leaf terms keep one pending operand per level.
    let n = INLINE + 8;
    let mut src = String::new();
    for k in 0..n {
        src += &format!("sin({k}*x) + (");
    }
    src += "0";
    src += &")".repeat(n);
    let e = Expr::parse(&src, &VARS).unwrap();
    assert!(e.program.stack > INLINE, "stack {}", e.program.stack);
    let x = 0.37;
    let want: f64 = (0..n).rev().fold(0.0, |acc, k| (k as f64 * x).sin() + acc);
    assert_close(e.eval(&[x, 0.0, 0.0]), want, 1e-14, "deep sum");
}

/// (sin calls, cos calls, sin_cos calls) in `code`.
fn trig_calls(code: &[Op]) -> (usize, usize, usize) {
    let n = |f: fn(&Op) -> bool| code.iter().filter(|o| f(o)).count();
    (
        n(|o| matches!(o, Op::Sin)),
        n(|o| matches!(o, Op::Cos)),
        n(|o| matches!(o, Op::SinSaveCos(_) | Op::CosSaveSin(_))),
    )
}

#[test]
fn sin_and_cos_of_one_argument_share_a_call() {
    let e = Expr::parse("sin(x*y) + cos(x*y)^2", &VARS).unwrap();
    assert_eq!(
        trig_calls(&e.program.code),
        (0, 0, 1),
        "{:?}",
        e.program.code
    );
    let x = [0.7, -1.3, 0.0];
    let a: f64 = 0.7 * -1.3;
    assert_eq!(e.eval(&x), a.sin() + a.cos() * a.cos());
    let e = Expr::parse("cos(2*x) * sin(2*x) - sin(x)", &VARS).unwrap();
    assert_eq!(
        trig_calls(&e.program.code),
        (1, 0, 1),
        "{:?}",
        e.program.code
    );
    let a: f64 = 2.0 * 0.7;
    assert_eq!(e.eval(&x), a.cos() * a.sin() - 0.7f64.sin());
    // the waves' value and gradient: three arguments, three sin_cos calls
    let waves = "0.8*sin(1.3*x + 2*t) + 0.5*cos(y - t) + 0.3*sin(2*x + 3*t)";
    let set = ExprSet::with_derivatives(&Expr::parse(waves, &VARS).unwrap(), &[0, 1]);
    assert_eq!(
        trig_calls(&set.program.code),
        (0, 0, 3),
        "{:?}",
        set.program.code
    );
}

#[test]
fn common_subexpressions_are_computed_once() {
    let e = Expr::parse("exp(-(x^2+y^2)/8)*cos(sqrt(x^2+y^2))", &VARS).unwrap();
    let dx = e.derivative(0);
    let count = |e: &Expr, op: Op| e.program.code.iter().filter(|o| **o == op).count();
    // the printed derivative repeats exp(..) and sqrt(..); the code computes each once
    assert_eq!(dx.source().matches("exp(").count(), 2, "{}", dx.source());
    for op in [Op::Exp, Op::Sqrt] {
        assert_eq!(count(&dx, op), 1, "{op:?} in {:?}", dx.program.code);
    }
    // and sin(r), cos(r) together in one call
    assert_eq!(
        trig_calls(&dx.program.code),
        (0, 0, 1),
        "{:?}",
        dx.program.code
    );
    assert_eq!(
        trig_calls(&e.program.code),
        (0, 1, 0),
        "{:?}",
        e.program.code
    );
    assert_eq!(count(&e, Op::Sqrt), 1);
    assert_eq!(
        count(&e, Op::Square),
        2,
        "x^2 and y^2 once each: {:?}",
        e.program.code
    );
}

#[test]
fn many_registers_use_heap_buffer() {
    // 20 shared subexpressions sin(k*x), each used twice.
    let n = 20;
    let src: Vec<String> = (1..=n)
        .map(|k| format!("cos(sin({k}*x)) * sin({k}*x)"))
        .collect();
    let e = Expr::parse(&src.join(" + "), &VARS).unwrap();
    assert!(e.program.regs > INLINE, "regs {}", e.program.regs);
    let x = 0.61;
    let want: f64 = (1..=n)
        .map(|k| (k as f64 * x).sin().cos() * (k as f64 * x).sin())
        .sum();
    assert_close(e.eval(&[x, 0.0, 0.0]), want, 1e-14, "many registers");
    // and many variables
    let names: Vec<String> = (0..40).map(|i| format!("v{i}")).collect();
    let names: Vec<&str> = names.iter().map(String::as_str).collect();
    let e = Expr::parse(&names.join(" + "), &names).unwrap();
    let values: Vec<f64> = (0..40).map(f64::from).collect();
    assert_eq!(e.eval(&values), 780.0);
}

#[test]
fn expr_set_matches_separate_evaluation_and_shares_work() {
    let mut rng = SplitMix64::new(6);
    for case in cases() {
        let e = Expr::parse(case.src, &VARS).unwrap();
        let set = ExprSet::with_derivatives(&e, &[0, 1, 2]);
        assert_eq!(set.len(), 4);
        let parts = [e.clone(), e.derivative(0), e.derivative(1), e.derivative(2)];
        for p in points(&case, &mut rng, 100) {
            let mut out = [0.0; 4];
            set.eval_into(&p, &mut out);
            for (k, part) in parts.iter().enumerate() {
                let want = part.eval(&p);
                assert!(
                    out[k] == want || (out[k].is_nan() && want.is_nan()),
                    "{} output {k} at {p:?}: {} vs {want}, difference {:e}",
                    case.src,
                    out[k],
                    (out[k] - want).abs()
                );
            }
        }
    }
    // The ripple's value and gradient need one exp, one sqrt, one sin, one cos in all.
    let e = Expr::parse("exp(-(x^2+y^2)/8)*cos(sqrt(x^2+y^2))", &VARS).unwrap();
    let set = ExprSet::with_derivatives(&e, &[0, 1]);
    for op in [Op::Exp, Op::Sqrt] {
        let n = set.program.code.iter().filter(|o| **o == op).count();
        assert_eq!(n, 1, "{op:?} in {:?}", set.program.code);
    }
    assert_eq!(
        trig_calls(&set.program.code),
        (0, 0, 1),
        "{:?}",
        set.program.code
    );
    // Bad calls give NaN, not a panic.
    let mut short = [0.0; 2];
    set.eval_into(&[1.0, 2.0], &mut short);
    assert!(short.iter().all(|v| v.is_nan()));
    let mut out = [0.0; 3];
    set.eval_into(&[1.0], &mut out);
    assert!(out.iter().all(|v| v.is_nan()));
    assert!(set.eval_checked::<3>(&[1.0, 2.0]).is_some());
    assert!(set.eval_checked::<2>(&[1.0, 2.0]).is_none());
    let single = ExprSet::new(&[Expr::parse("1/x", &VARS).unwrap()]);
    assert_eq!(single.eval_checked::<1>(&[4.0]), Some([0.25]));
    assert_eq!(single.eval_checked::<1>(&[0.0]), None);
    let empty = ExprSet::new(&[]);
    assert!(empty.is_empty());
    empty.eval_into(&[], &mut []);
}

#[test]
fn expr_is_send_sync_clone_debug() {
    fn check<T: Send + Sync + Clone + std::fmt::Debug + 'static>() {}
    check::<Expr>();
    check::<ExprSet>();
    check::<ExprError>();
}

// --- errors: one test per kind, asserting the position ---

fn err(src: &str) -> ExprError {
    match Expr::parse(src, &["t", "x", "y"]) {
        Ok(e) => panic!("`{src}` parsed as {}", e.simplified()),
        Err(e) => e,
    }
}

fn assert_err(src: &str, kind: ExprErrorKind, position: usize) {
    let e = err(src);
    assert_eq!((e.kind, e.position), (kind, position), "`{src}`: {e}");
}

#[test]
fn error_unknown_variable() {
    let e = err("x + z");
    assert_eq!(e.kind, ExprErrorKind::UnknownVariable);
    assert_eq!(e.position, 4);
    assert_eq!(e.message, "unknown variable `z`; expected one of t, x, y");
    assert_eq!(
        e.to_string(),
        "at position 4: unknown variable `z`; expected one of t, x, y"
    );
    assert_err("sin(t) * (x + foo)", ExprErrorKind::UnknownVariable, 14);
    // u is only a variable where it is allowed
    assert!(Expr::parse("u*v", &["u", "v"]).is_ok());
    let none = Expr::parse("x", &[]).unwrap_err();
    assert_eq!(
        (none.kind, none.position),
        (ExprErrorKind::UnknownVariable, 0)
    );
    // positions count characters, not bytes (U+00A0 is whitespace, two bytes in UTF-8)
    assert_err("x +\u{a0}\u{a0}z", ExprErrorKind::UnknownVariable, 5);
}

#[test]
fn error_unknown_function() {
    assert_err("1 + foo(2)", ExprErrorKind::UnknownFunction, 4);
    assert_err("x(2)", ExprErrorKind::UnknownFunction, 0);
    assert_err("2 * pi (3)", ExprErrorKind::UnknownFunction, 4);
    assert!(err("log(2)").message.contains("log10"));
}

#[test]
fn error_argument_count() {
    assert_err("2*atan2(1)", ExprErrorKind::ArgumentCount, 2);
    assert_err("sin(1, 2)", ExprErrorKind::ArgumentCount, 0);
    assert_err("x + min()", ExprErrorKind::ArgumentCount, 4);
    assert_err("max(1, 2, 3)", ExprErrorKind::ArgumentCount, 0);
    assert_eq!(
        err("sin(1, 2)").message,
        "function `sin` takes 1 argument, found 2"
    );
}

#[test]
fn error_unbalanced_parentheses() {
    assert_err("(1 + 2", ExprErrorKind::UnbalancedParentheses, 0);
    assert_err("x * (1 + (2)", ExprErrorKind::UnbalancedParentheses, 4);
    assert_err("1 + sin(x", ExprErrorKind::UnbalancedParentheses, 7);
    assert_err("atan2(x, y", ExprErrorKind::UnbalancedParentheses, 5);
    assert_err("1 + 2)", ExprErrorKind::UnbalancedParentheses, 5);
    assert_err("(x))", ExprErrorKind::UnbalancedParentheses, 3);
}

#[test]
fn error_trailing_input() {
    assert_err("1 2", ExprErrorKind::TrailingInput, 2);
    assert_err("2x", ExprErrorKind::TrailingInput, 1);
    assert_err("sin(x) cos(x)", ExprErrorKind::TrailingInput, 7);
    assert_err("x, y", ExprErrorKind::TrailingInput, 1);
    assert_err("1 # 2", ExprErrorKind::TrailingInput, 2);
}

#[test]
fn error_empty() {
    assert_err("", ExprErrorKind::Empty, 0);
    assert_err("   ", ExprErrorKind::Empty, 0);
    assert_err("()", ExprErrorKind::Empty, 0);
    assert_err("1 + ( )", ExprErrorKind::Empty, 4);
}

#[test]
fn error_bad_number() {
    assert_err("1 + 1.2.3", ExprErrorKind::BadNumber, 4);
    assert_err("1e", ExprErrorKind::BadNumber, 0);
    assert_err("x * 2e+", ExprErrorKind::BadNumber, 4);
    assert_err(".", ExprErrorKind::BadNumber, 0);
    assert_err("1e999", ExprErrorKind::BadNumber, 0);
    assert_err("1e5.5", ExprErrorKind::BadNumber, 0);
    assert_eq!(err("1 + 1.2.3").message, "bad number `1.2.3`");
}

#[test]
fn error_unexpected() {
    assert_err("1 +", ExprErrorKind::Unexpected, 3);
    assert_err("1 + * 2", ExprErrorKind::Unexpected, 4);
    assert_err("# 2", ExprErrorKind::Unexpected, 0);
    assert_err("sin x", ExprErrorKind::Unexpected, 0);
    assert_err("atan2(1; 2)", ExprErrorKind::Unexpected, 7);
    assert_err("min(1, )", ExprErrorKind::Unexpected, 7);
    assert_err("(1 2)", ExprErrorKind::Unexpected, 3);
    assert_err("\u{3c0} * 2", ExprErrorKind::Unexpected, 0);
}

#[test]
fn error_too_deep() {
    let deep = format!(
        "{}x{}",
        "(".repeat(MAX_DEPTH + 5),
        ")".repeat(MAX_DEPTH + 5)
    );
    assert_eq!(err(&deep).kind, ExprErrorKind::TooDeep);
    let chain = vec!["x"; 2 * MAX_DEPTH].join(" + ");
    assert_eq!(err(&chain).kind, ExprErrorKind::TooDeep);
    let minus = format!("{}x", "-".repeat(10 * MAX_DEPTH));
    assert_eq!(err(&minus).kind, ExprErrorKind::TooDeep);
    // moderate nesting is fine
    let ok = format!("{}x{}", "(".repeat(100), ")".repeat(100));
    assert!(Expr::parse(&ok, &VARS).is_ok());
}

#[test]
fn deeply_nested_functions_differentiate_without_overflow() {
    // sin(sin(...sin(x)...)), as deep as the parser allows, on a test thread's small stack
    let mut n = 1;
    while Expr::parse(
        &format!("{}x{}", "sin(".repeat(n + 1), ")".repeat(n + 1)),
        &VARS,
    )
    .is_ok()
    {
        n += 1;
    }
    assert!(n > 60, "only {n} nested calls accepted");
    let e = Expr::parse(&format!("{}x{}", "sin(".repeat(n), ")".repeat(n)), &VARS).unwrap();
    let d = e.derivative(0);
    // d/dx = prod_k cos(s_k) with s_0 = x, s_{k+1} = sin(s_k)
    let x: f64 = 0.9;
    let (mut s, mut want) = (x, 1.0);
    for _ in 0..n {
        want *= s.cos();
        s = s.sin();
    }
    assert_close(e.eval(&[x, 0.0, 0.0]), s, 1e-14, "nested value");
    assert_close(d.eval(&[x, 0.0, 0.0]), want, 1e-13, "nested derivative");
    let e = Expr::parse(&format!("{}x{}", "sin(".repeat(30), ")".repeat(30)), &VARS).unwrap();
    let d2 = e.derivative(0).derivative(0);
    assert!(d2.eval(&[x, 0.0, 0.0]).is_finite());
}
