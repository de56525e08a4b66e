//! The syntax tree an expression is parsed into: [`Node`] over the variables' indices, the
//! functions a source may call ([`FUNCTIONS`]), their values, and printing ([`Show`], the source
//! text of a derivative and of [`super::Expr::simplified`]).
//!
//! Every other stage works on this tree: [`super::simplify`] builds it, [`super::derivative`]
//! differentiates it, [`super::compile`](mod@super::compile) turns it into bytecode and [`super::bounds`] bounds it.

use std::fmt;

/// Functions of one argument. `Sign` and `Step` only arise in derivatives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) enum Func1 {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Ln,
    Log10,
    Sqrt,
    Abs,
    /// -1, 0, 1 for negative, zero, positive; NaN for NaN.
    Sign,
    /// Heaviside step: 1 for `a >= 0`, 0 for `a < 0`, NaN for NaN.
    Step,
}

/// Functions of two arguments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub(super) enum Func2 {
    Atan2,
    Min,
    Max,
}

/// The functions a source may call, with their arity.
pub(super) const FUNCTIONS: &[(&str, Func)] = &[
    ("sin", Func::One(Func1::Sin)),
    ("cos", Func::One(Func1::Cos)),
    ("tan", Func::One(Func1::Tan)),
    ("asin", Func::One(Func1::Asin)),
    ("acos", Func::One(Func1::Acos)),
    ("atan", Func::One(Func1::Atan)),
    ("atan2", Func::Two(Func2::Atan2)),
    ("sinh", Func::One(Func1::Sinh)),
    ("cosh", Func::One(Func1::Cosh)),
    ("tanh", Func::One(Func1::Tanh)),
    ("exp", Func::One(Func1::Exp)),
    ("ln", Func::One(Func1::Ln)),
    ("log10", Func::One(Func1::Log10)),
    ("sqrt", Func::One(Func1::Sqrt)),
    ("abs", Func::One(Func1::Abs)),
    ("min", Func::Two(Func2::Min)),
    ("max", Func::Two(Func2::Max)),
];

#[derive(Clone, Copy, Debug)]
pub(super) enum Func {
    One(Func1),
    Two(Func2),
}

impl Func1 {
    #[inline(always)]
    pub(super) fn apply(self, a: f64) -> f64 {
        match self {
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
            Func1::Sign => sign(a),
            Func1::Step => step(a),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Func1::Sin => "sin",
            Func1::Cos => "cos",
            Func1::Tan => "tan",
            Func1::Asin => "asin",
            Func1::Acos => "acos",
            Func1::Atan => "atan",
            Func1::Sinh => "sinh",
            Func1::Cosh => "cosh",
            Func1::Tanh => "tanh",
            Func1::Exp => "exp",
            Func1::Ln => "ln",
            Func1::Log10 => "log10",
            Func1::Sqrt => "sqrt",
            Func1::Abs => "abs",
            Func1::Sign => "sign",
            Func1::Step => "step",
        }
    }
}

impl Func2 {
    #[inline(always)]
    pub(super) fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Func2::Atan2 => a.atan2(b),
            Func2::Min => a.min(b),
            Func2::Max => a.max(b),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Func2::Atan2 => "atan2",
            Func2::Min => "min",
            Func2::Max => "max",
        }
    }
}

#[inline(always)]
pub(super) fn sign(a: f64) -> f64 {
    if a > 0.0 {
        1.0
    } else if a < 0.0 {
        -1.0
    } else {
        // +-0 -> 0, NaN -> NaN
        a * 0.0
    }
}

#[inline(always)]
pub(super) fn step(a: f64) -> f64 {
    if a >= 0.0 {
        1.0
    } else if a < 0.0 {
        0.0
    } else {
        f64::NAN
    }
}

/// A node of the syntax tree; variables are indices into the names an expression was parsed
/// with.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Node {
    Const(f64),
    Var(usize),
    Neg(Box<Node>),
    Add(Box<Node>, Box<Node>),
    Sub(Box<Node>, Box<Node>),
    Mul(Box<Node>, Box<Node>),
    Div(Box<Node>, Box<Node>),
    /// `a^b` with `b` not an integer constant.
    Pow(Box<Node>, Box<Node>),
    /// `a^n` with integer `n` (evaluated by multiplications).
    PowI(Box<Node>, i32),
    F1(Func1, Box<Node>),
    F2(Func2, Box<Node>, Box<Node>),
}

pub(super) use Node::*;

impl Node {
    pub(super) fn is_const(&self, value: f64) -> bool {
        matches!(self, Const(c) if *c == value)
    }

    pub(super) fn depends_on(&self, var: usize) -> bool {
        match self {
            Const(_) => false,
            Var(i) => *i == var,
            Neg(a) | PowI(a, _) | F1(_, a) => a.depends_on(var),
            Add(a, b) | Sub(a, b) | Mul(a, b) | Div(a, b) | Pow(a, b) | F2(_, a, b) => {
                a.depends_on(var) || b.depends_on(var)
            }
        }
    }
}

// Printing (used as the source text of derived expressions).

/// Binding strength of a node's top operator when printed.
fn prec(n: &Node) -> u8 {
    match n {
        Add(..) | Sub(..) => 1,
        Mul(..) | Div(..) => 2,
        Neg(_) => 3,
        Const(x) if *x < 0.0 || x.is_sign_negative() => 3,
        Pow(..) | PowI(..) => 4,
        _ => 5,
    }
}

/// A node printed with the variable names `vars` (index `i` beyond them prints as `$i`), with
/// the parentheses its operators' precedences need.
pub(super) struct Show<'a> {
    pub(super) node: &'a Node,
    pub(super) vars: &'a [Box<str>],
}

impl Show<'_> {
    fn sub<'b>(&'b self, node: &'b Node) -> Show<'b> {
        Show {
            node,
            vars: self.vars,
        }
    }

    fn child(&self, f: &mut fmt::Formatter<'_>, node: &Node, min_prec: u8) -> fmt::Result {
        if prec(node) < min_prec {
            write!(f, "({})", self.sub(node))
        } else {
            write!(f, "{}", self.sub(node))
        }
    }
}

fn write_number(f: &mut fmt::Formatter<'_>, x: f64) -> fmt::Result {
    if x.fract() == 0.0 && x.abs() < 1e15 {
        write!(f, "{}", x as i64)
    } else {
        write!(f, "{x:?}")
    }
}

impl fmt::Display for Show<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.node {
            Const(x) => write_number(f, *x),
            Var(i) => match self.vars.get(*i) {
                Some(name) => write!(f, "{name}"),
                None => write!(f, "${i}"),
            },
            Neg(a) => {
                write!(f, "-")?;
                self.child(f, a, 3)
            }
            Add(a, b) => {
                self.child(f, a, 1)?;
                write!(f, " + ")?;
                self.child(f, b, 1)
            }
            Sub(a, b) => {
                self.child(f, a, 1)?;
                write!(f, " - ")?;
                self.child(f, b, 2)
            }
            Mul(a, b) => {
                self.child(f, a, 2)?;
                write!(f, "*")?;
                self.child(f, b, 3)
            }
            Div(a, b) => {
                self.child(f, a, 2)?;
                write!(f, "/")?;
                self.child(f, b, 3)
            }
            Pow(a, b) => {
                self.child(f, a, 5)?;
                write!(f, "^")?;
                self.child(f, b, 3)
            }
            PowI(a, n) => {
                self.child(f, a, 5)?;
                write!(f, "^{n}")
            }
            F1(func, a) => write!(f, "{}({})", func.name(), self.sub(a)),
            F2(func, a, b) => write!(f, "{}({}, {})", func.name(), self.sub(a), self.sub(b)),
        }
    }
}
