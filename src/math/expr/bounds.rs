//! Interval evaluation of the syntax tree ([`super::Expr::bounds`]): each node's bound follows
//! from its operands' by the interval arithmetic of [`crate::math::interval`], so the inclusion
//! property holds for the whole expression.

use super::tree::{Func1, Func2, Node, Node::*};
use crate::math::interval::Interval;

/// Interval evaluation of a syntax tree (the inclusion property holds node by node).
pub(super) fn node_bounds(n: &Node, boxes: &[Interval]) -> Interval {
    match n {
        Const(x) => Interval::point(*x),
        Var(i) => boxes.get(*i).copied().unwrap_or(Interval::ENTIRE),
        Neg(a) => -node_bounds(a, boxes),
        Add(a, b) => node_bounds(a, boxes) + node_bounds(b, boxes),
        Sub(a, b) => node_bounds(a, boxes) - node_bounds(b, boxes),
        Mul(a, b) if a == b => node_bounds(a, boxes).powi(2),
        Mul(a, b) => node_bounds(a, boxes) * node_bounds(b, boxes),
        Div(a, b) => node_bounds(a, boxes) / node_bounds(b, boxes),
        Pow(a, b) => node_bounds(a, boxes).pow(node_bounds(b, boxes)),
        PowI(a, k) => node_bounds(a, boxes).powi(*k),
        F1(f, a) => {
            let a = node_bounds(a, boxes);
            match f {
                Func1::Sin => a.sin(),
                Func1::Cos => a.cos(),
                Func1::Tan => a.tan(),
                Func1::Asin => a.asin(),
                Func1::Acos => a.acos(),
                Func1::Atan => a.atan(),
                Func1::Sinh => a.sinh(),
                Func1::Cosh => a.cosh(),
                Func1::Tanh => a.tanh(),
                Func1::Exp => a.exp(),
                Func1::Ln => a.ln(),
                Func1::Log10 => a.log10(),
                Func1::Sqrt => a.sqrt(),
                Func1::Abs => a.abs(),
                Func1::Sign => a.sign(),
                Func1::Step => a.step(),
            }
        }
        F2(f, a, b) => {
            let (a, b) = (node_bounds(a, boxes), node_bounds(b, boxes));
            match f {
                Func2::Atan2 => a.atan2(b),
                Func2::Min => a.min(b),
                Func2::Max => a.max(b),
            }
        }
    }
}
