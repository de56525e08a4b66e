//! Simplifying constructors: every node of a tree is built by one of these, which fold
//! constants and drop neutral and absorbing operands (`x + 0`, `1 * x`, `0 * x`), gather
//! constant factors to the left (`2*(3*x)` is `6*x`), and turn integer powers into
//! [`Node::PowI`]. The parser and the differentiator build through them, so every tree is
//! simplified as it is made. Simplification assumes finite operands (the module doc of
//! [`super`]).

use super::tree::{Func1, Func2, Node, Node::*};

/// Largest integer exponent turned into multiplications ([`f64::powi`]).
pub(super) const MAX_POWI: f64 = 1024.0;

pub(super) fn c(value: f64) -> Node {
    Const(value)
}

pub(super) fn neg(a: Node) -> Node {
    match a {
        Const(x) => Const(-x),
        Neg(x) => *x,
        Mul(k, x) if matches!(*k, Const(_)) => {
            let Const(k) = *k else { unreachable!() };
            Mul(Box::new(Const(-k)), x)
        }
        Sub(x, y) => Sub(y, x),
        a => Neg(Box::new(a)),
    }
}

pub(super) fn add(a: Node, b: Node) -> Node {
    match (a, b) {
        (Const(x), Const(y)) => Const(x + y),
        (a, b) if a.is_const(0.0) => b,
        (a, b) if b.is_const(0.0) => a,
        (a, Neg(b)) => sub(a, *b),
        (Neg(a), b) => sub(b, *a),
        (a, b) => Add(Box::new(a), Box::new(b)),
    }
}

pub(super) fn sub(a: Node, b: Node) -> Node {
    match (a, b) {
        (Const(x), Const(y)) => Const(x - y),
        (a, b) if b.is_const(0.0) => a,
        (a, b) if a.is_const(0.0) => neg(b),
        (a, Neg(b)) => add(a, *b),
        (a, b) if a == b => Const(0.0),
        (a, b) => Sub(Box::new(a), Box::new(b)),
    }
}

pub(super) fn mul(a: Node, b: Node) -> Node {
    match (a, b) {
        (Const(x), Const(y)) => Const(x * y),
        (a, b) if a.is_const(0.0) || b.is_const(0.0) => Const(0.0),
        (a, b) if a.is_const(1.0) => b,
        (a, b) if b.is_const(1.0) => a,
        (a, b) if a.is_const(-1.0) => neg(b),
        (a, b) if b.is_const(-1.0) => neg(a),
        // Constants to the left, so the next rule sees them.
        (a, Const(y)) => mul(Const(y), a),
        (Const(x), Mul(k, b)) if matches!(*k, Const(_)) => {
            let Const(k) = *k else { unreachable!() };
            mul(Const(x * k), *b)
        }
        (Neg(a), Neg(b)) => mul(*a, *b),
        (Neg(a), b) => neg(mul(*a, b)),
        (a, Neg(b)) => neg(mul(a, *b)),
        (a, b) if a == b => powi(a, 2),
        (a, b) => Mul(Box::new(a), Box::new(b)),
    }
}

pub(super) fn div(a: Node, b: Node) -> Node {
    match (a, b) {
        (Const(x), Const(y)) => Const(x / y),
        (a, _) if a.is_const(0.0) => Const(0.0),
        (a, b) if b.is_const(1.0) => a,
        (a, b) if b.is_const(-1.0) => neg(a),
        (Neg(a), Neg(b)) => div(*a, *b),
        (Neg(a), b) => neg(div(*a, b)),
        (a, Neg(b)) => neg(div(a, *b)),
        // Constant factors move out to the left, where `mul` folds them together.
        (Mul(k, a), b) if matches!(*k, Const(_)) => {
            let Const(k) = *k else { unreachable!() };
            match b {
                Const(y) => mul(Const(k / y), *a),
                b => mul(Const(k), div(*a, b)),
            }
        }
        (a, Mul(k, b)) if matches!(*k, Const(y) if is_power_of_two(y)) => {
            let Const(k) = *k else { unreachable!() };
            // exact: 1/k is a power of two too
            mul(Const(1.0 / k), div(a, *b))
        }
        (a, b) => Div(Box::new(a), Box::new(b)),
    }
}

/// Whether `x` is `±2^k` with `1/x` also a normal number, so that dividing by `x` and
/// multiplying by `1/x` give the same result.
fn is_power_of_two(x: f64) -> bool {
    const MANTISSA: u64 = (1 << 52) - 1;
    let inv = 1.0 / x;
    x.is_normal() && inv.is_normal() && x.to_bits() & MANTISSA == 0
}

pub(super) fn pow(a: Node, b: Node) -> Node {
    match (a, b) {
        (Const(x), Const(y)) => Const(x.powf(y)),
        (a, Const(y)) if y.fract() == 0.0 && y.abs() <= MAX_POWI => powi(a, y as i32),
        (a, _) if a.is_const(1.0) => Const(1.0),
        (a, b) => Pow(Box::new(a), Box::new(b)),
    }
}

pub(super) fn powi(a: Node, n: i32) -> Node {
    match (a, n) {
        (_, 0) => Const(1.0),
        (a, 1) => a,
        (Const(x), n) => Const(x.powi(n)),
        (PowI(x, m), n)
            if m.checked_mul(n)
                .is_some_and(|k| (k as f64).abs() <= MAX_POWI) =>
        {
            powi(*x, m * n)
        }
        (a, n) => PowI(Box::new(a), n),
    }
}

pub(super) fn f1(f: Func1, a: Node) -> Node {
    match a {
        Const(x) => Const(f.apply(x)),
        a => F1(f, Box::new(a)),
    }
}

pub(super) fn f2(f: Func2, a: Node, b: Node) -> Node {
    match (a, b) {
        (Const(x), Const(y)) => Const(f.apply(x, y)),
        (a, b) => F2(f, Box::new(a), Box::new(b)),
    }
}
