//! Symbolic differentiation on the syntax tree: [`diff`] applies the sum, product, quotient and
//! chain rules and builds the result through the simplifying constructors, so a derivative is
//! as simplified as a parsed expression. Where a function has no derivative the one-sided
//! limits of the module doc of [`super`] are used (`sign`, `step`).

use super::simplify::{add, c, div, f1, mul, neg, pow, powi, sub};
use super::tree::{Func1, Func2, Node, Node::*};

/// Symbolic partial derivative of `n` with respect to variable `v`, simplified.
pub(super) fn diff(n: &Node, v: usize) -> Node {
    if !n.depends_on(v) {
        return c(0.0);
    }
    match n {
        Const(_) => c(0.0),
        Var(i) => c(if *i == v { 1.0 } else { 0.0 }),
        Neg(a) => neg(diff(a, v)),
        Add(a, b) => add(diff(a, v), diff(b, v)),
        Sub(a, b) => sub(diff(a, v), diff(b, v)),
        Mul(a, b) => {
            let (da, db) = (diff(a, v), diff(b, v));
            add(mul(da, (**b).clone()), mul((**a).clone(), db))
        }
        Div(a, b) => {
            let (da, db) = (diff(a, v), diff(b, v));
            let (a, b) = ((**a).clone(), (**b).clone());
            if db.is_const(0.0) {
                div(da, b)
            } else if da.is_const(0.0) {
                neg(div(mul(a, db), powi(b, 2)))
            } else {
                div(sub(mul(da, b.clone()), mul(a, db)), powi(b, 2))
            }
        }
        Pow(a, b) => {
            let (da, db) = (diff(a, v), diff(b, v));
            let (a, b) = ((**a).clone(), (**b).clone());
            if db.is_const(0.0) {
                // b a^(b-1) da
                mul(mul(b.clone(), pow(a, sub(b, c(1.0)))), da)
            } else if da.is_const(0.0) {
                // a^b ln(a) db
                mul(mul(pow(a.clone(), b), f1(Func1::Ln, a)), db)
            } else {
                // a^b (db ln a + b da / a)
                mul(
                    pow(a.clone(), b.clone()),
                    add(mul(db, f1(Func1::Ln, a.clone())), div(mul(b, da), a)),
                )
            }
        }
        PowI(a, k) => {
            let k = *k;
            mul(mul(c(f64::from(k)), powi((**a).clone(), k - 1)), diff(a, v))
        }
        F1(f, a) => {
            let da = diff(a, v);
            let a = (**a).clone();
            match f {
                Func1::Sin => mul(f1(Func1::Cos, a), da),
                Func1::Cos => neg(mul(f1(Func1::Sin, a), da)),
                Func1::Tan => div(da, powi(f1(Func1::Cos, a), 2)),
                Func1::Asin => div(da, f1(Func1::Sqrt, sub(c(1.0), powi(a, 2)))),
                Func1::Acos => neg(div(da, f1(Func1::Sqrt, sub(c(1.0), powi(a, 2))))),
                Func1::Atan => div(da, add(c(1.0), powi(a, 2))),
                Func1::Sinh => mul(f1(Func1::Cosh, a), da),
                Func1::Cosh => mul(f1(Func1::Sinh, a), da),
                Func1::Tanh => div(da, powi(f1(Func1::Cosh, a), 2)),
                Func1::Exp => mul(f1(Func1::Exp, a), da),
                Func1::Ln => div(da, a),
                Func1::Log10 => div(da, mul(c(std::f64::consts::LN_10), a)),
                Func1::Sqrt => div(da, mul(c(2.0), f1(Func1::Sqrt, a))),
                Func1::Abs => mul(f1(Func1::Sign, a), da),
                Func1::Sign | Func1::Step => c(0.0),
            }
        }
        F2(f, a, b) => {
            let (da, db) = (diff(a, v), diff(b, v));
            let (a, b) = ((**a).clone(), (**b).clone());
            match f {
                // d atan2(y, x) = (x dy - y dx) / (x^2 + y^2)
                Func2::Atan2 => div(
                    sub(mul(b.clone(), da), mul(a.clone(), db)),
                    add(powi(b, 2), powi(a, 2)),
                ),
                Func2::Min | Func2::Max => {
                    // h = 1 where the first argument is selected
                    let h = if *f == Func2::Min {
                        f1(Func1::Step, sub(b, a))
                    } else {
                        f1(Func1::Step, sub(a, b))
                    };
                    add(mul(h.clone(), da), mul(sub(c(1.0), h), db))
                }
            }
        }
    }
}
