//! The scene format's expression language: numbers that may vary with time `t` and, per context,
//! with graph coordinates `x`, `y` or parametric coordinates `u`, `v`
//! (scene-format.md, "Numbers and expressions").
//!
//! An [`Expr`] is parsed once into a syntax tree, simplified (constant folding, elimination of
//! `0` and `1` operands, constant factors gathered), and compiled to a compact accumulator/stack
//! bytecode that [`Expr::eval`] runs without allocating. Ray casting against a graph
//! `z = f(x, y, t)` evaluates an expression and its partial derivatives many times per ray, so
//! the evaluator is the hot part of this module:
//!
//! * the compiler hash-conses the tree into a DAG, so a subexpression that occurs several times
//!   (typical of derivatives: `d/dx exp(g) = exp(g) g'`) is computed once and kept in a
//!   register;
//! * `sin(a)` and `cos(a)` of one argument share a single `sin_cos` call;
//! * operations with a constant or register operand are fused (`k*x + r` is one instruction);
//! * [`ExprSet`] compiles several expressions over the same variables into one program, e.g. a
//!   height and its gradient ([`ExprSet::with_derivatives`]), sharing their common work.
//!
//! [`Expr::derivative`] differentiates symbolically on the syntax tree and compiles the result
//! the same way.
//!
//! Measured on the project machine (2 shared cores; `benches/expr.rs`): 15-30 ns per value of
//! the thesis' graph heights (hand-written Rust: 10-20 ns), 2-5x faster than `exmex` 0.21 for
//! values and 3-7x for derivatives,
//! which in addition reports no error positions, reads `-x^2` as `(-x)^2`, `2^3^2` as `(2^3)^2`
//! and `pi` as a variable, rejects `1e-3`, and cannot differentiate `abs`, `atan2`, `min`, `max`.
//!
//! # Syntax
//!
//! ```text
//! expr    := term   (('+' | '-') term)*
//! term    := unary  (('*' | '/') unary)*
//! unary   := ('-' | '+') unary | power
//! power   := primary ('^' unary)?            right-associative: 2^3^2 = 2^(3^2)
//! primary := number | name | name '(' expr (',' expr)* ')' | '(' expr ')'
//! number  := digits ['.' digits] [('e'|'E') ['+'|'-'] digits]  |  '.' digits [...]
//! ```
//!
//! `^` binds tighter than unary minus: `-x^2 = -(x^2)`, while `2^-x` is `2^(-x)`.
//! Functions: `sin cos tan asin acos atan atan2(y, x) sinh cosh tanh exp ln log10 sqrt abs
//! min(a, b) max(a, b)`; constants `pi` and `e` (a variable of the same name shadows them).
//! Whitespace is allowed between tokens. Positions in [`ExprError`] are 0-based offsets in
//! characters (not bytes) into the source.
//!
//! # Numerics
//!
//! * A power with a constant integer exponent `a^n` is evaluated by multiplications
//!   (`a*a` for `n = 2`, `a*a*a` for `n = 3`, [`f64::powi`] otherwise), which is faster than
//!   `powf` and exact for `x^2`; it is also defined for negative `a`.
//! * Simplification assumes finite operands: `0 * f` folds to `0` even though `0 * inf` is NaN.
//! * Derivatives follow the usual rules; where a function has no derivative the value chosen is
//!   the one-sided limit used by the code: `d|a| = sign(a) da` with `sign(0) = 0`, and
//!   `d min(a, b) = da` where `a <= b`, else `db` (likewise `max`).
//!   For a general power `d(a^b) = a^b (db ln a + b da / a)`; with constant `b` this reduces to
//!   `b a^(b-1) da`, with constant `a` to `a^b ln(a) db`.
//! * [`Expr::eval`] returns whatever IEEE arithmetic gives (possibly NaN or infinite);
//!   [`Expr::eval_checked`] returns `None` for non-finite results.

use super::interval::Interval;
use std::fmt;
use std::sync::Arc;

/// Deepest nesting of parentheses, unary operators and operator chains an expression may have.
/// Bounds the recursion of the parser, the differentiator and the compiler, so a pathological
/// input gives an [`ExprError`] instead of a stack overflow. Scene expressions are far smaller.
pub const MAX_DEPTH: usize = 256;

/// Register and operand-stack sizes that [`Expr::eval`] keeps on the machine stack (powers of
/// two). Typical scene expressions need at most 4 of each: an operand stack depth of 2-3 and a
/// register per variable and per common subexpression. Larger expressions use a heap buffer.
const SMALL: usize = 4;
const INLINE: usize = 16;

/// What went wrong while parsing; see [`ExprError::kind`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ExprErrorKind {
    /// The source, a pair of parentheses or a function argument holds nothing (`""`, `"()"`).
    Empty,
    /// A name that is neither an allowed variable nor a constant (`"z"` where only `t` is
    /// allowed).
    UnknownVariable,
    /// A name followed by `(` that is not one of the functions (`"foo(1)"`).
    UnknownFunction,
    /// A function called with the wrong number of arguments (`"sin(1, 2)"`, `"atan2(1)"`).
    ArgumentCount,
    /// A `(` that is never closed (`"(1 + 2"`) or a `)` without a matching `(` (`"1 + 2)"`).
    UnbalancedParentheses,
    /// A complete expression followed by more input that is not an operator (`"1 2"`, `"2x"`).
    TrailingInput,
    /// A malformed or out-of-range number literal (`"1.2.3"`, `"1e"`, `"1e999"`, `"."`).
    BadNumber,
    /// Any other token where it cannot stand: a missing operand (`"1 +"`, `"1 + * 2"`), a
    /// character that is not part of the language (`"#"`), a function name without
    /// parentheses (`"sin x"`), or a missing `,`/`)` in an argument list.
    Unexpected,
    /// Nesting deeper than [`MAX_DEPTH`].
    TooDeep,
}

/// A parse error with the 0-based character offset into the source where it was detected.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("at position {position}: {message}")]
pub struct ExprError {
    /// 0-based offset in characters (not bytes) into the source.
    pub position: usize,
    /// What is wrong, for people.
    pub message: String,
    /// What is wrong, for code and tests.
    pub kind: ExprErrorKind,
}

impl ExprError {
    fn new(kind: ExprErrorKind, position: usize, message: impl Into<String>) -> Self {
        ExprError {
            position,
            message: message.into(),
            kind,
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Syntax tree
// ---------------------------------------------------------------------------------------------

/// Functions of one argument. `Sign` and `Step` only arise in derivatives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum Func1 {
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
enum Func2 {
    Atan2,
    Min,
    Max,
}

/// The functions a source may call, with their arity.
const FUNCTIONS: &[(&str, Func)] = &[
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
enum Func {
    One(Func1),
    Two(Func2),
}

impl Func1 {
    #[inline(always)]
    fn apply(self, a: f64) -> f64 {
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
    fn apply(self, a: f64, b: f64) -> f64 {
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
fn sign(a: f64) -> f64 {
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
fn step(a: f64) -> f64 {
    if a >= 0.0 {
        1.0
    } else if a < 0.0 {
        0.0
    } else {
        f64::NAN
    }
}

/// Largest integer exponent turned into multiplications ([`f64::powi`]).
const MAX_POWI: f64 = 1024.0;

#[derive(Clone, Debug, PartialEq)]
enum Node {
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

use Node::*;

impl Node {
    fn is_const(&self, value: f64) -> bool {
        matches!(self, Const(c) if *c == value)
    }

    fn depends_on(&self, var: usize) -> bool {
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

// Simplifying constructors: constant folding and elimination of neutral / absorbing operands.

fn c(value: f64) -> Node {
    Const(value)
}

fn neg(a: Node) -> Node {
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

fn add(a: Node, b: Node) -> Node {
    match (a, b) {
        (Const(x), Const(y)) => Const(x + y),
        (a, b) if a.is_const(0.0) => b,
        (a, b) if b.is_const(0.0) => a,
        (a, Neg(b)) => sub(a, *b),
        (Neg(a), b) => sub(b, *a),
        (a, b) => Add(Box::new(a), Box::new(b)),
    }
}

fn sub(a: Node, b: Node) -> Node {
    match (a, b) {
        (Const(x), Const(y)) => Const(x - y),
        (a, b) if b.is_const(0.0) => a,
        (a, b) if a.is_const(0.0) => neg(b),
        (a, Neg(b)) => add(a, *b),
        (a, b) if a == b => Const(0.0),
        (a, b) => Sub(Box::new(a), Box::new(b)),
    }
}

fn mul(a: Node, b: Node) -> Node {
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

fn div(a: Node, b: Node) -> Node {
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

fn pow(a: Node, b: Node) -> Node {
    match (a, b) {
        (Const(x), Const(y)) => Const(x.powf(y)),
        (a, Const(y)) if y.fract() == 0.0 && y.abs() <= MAX_POWI => powi(a, y as i32),
        (a, _) if a.is_const(1.0) => Const(1.0),
        (a, b) => Pow(Box::new(a), Box::new(b)),
    }
}

fn powi(a: Node, n: i32) -> Node {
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

fn f1(f: Func1, a: Node) -> Node {
    match a {
        Const(x) => Const(f.apply(x)),
        a => F1(f, Box::new(a)),
    }
}

fn f2(f: Func2, a: Node, b: Node) -> Node {
    match (a, b) {
        (Const(x), Const(y)) => Const(f.apply(x, y)),
        (a, b) => F2(f, Box::new(a), Box::new(b)),
    }
}

/// Symbolic partial derivative of `n` with respect to variable `v`, simplified.
fn diff(n: &Node, v: usize) -> Node {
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

struct Show<'a> {
    node: &'a Node,
    vars: &'a [Box<str>],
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

// ---------------------------------------------------------------------------------------------
// Parser
// ---------------------------------------------------------------------------------------------

struct Parser<'a> {
    chars: Vec<char>,
    pos: usize,
    vars: &'a [&'a str],
    depth: usize,
}

fn is_name_start(ch: char) -> bool {
    ch.is_ascii_alphabetic() || ch == '_'
}

fn is_name_char(ch: char) -> bool {
    ch.is_ascii_alphanumeric() || ch == '_'
}

impl Parser<'_> {
    fn peek(&self) -> Option<char> {
        self.chars.get(self.pos).copied()
    }

    fn skip_ws(&mut self) {
        while self.peek().is_some_and(char::is_whitespace) {
            self.pos += 1;
        }
    }

    /// Describes the token at `self.pos` for messages.
    fn found(&self) -> String {
        match self.peek() {
            None => "end of expression".to_string(),
            Some(ch) if is_name_char(ch) || ch == '.' => {
                let word: String = self.chars[self.pos..]
                    .iter()
                    .take_while(|&&ch| is_name_char(ch) || ch == '.')
                    .collect();
                format!("`{word}`")
            }
            Some(ch) => format!("`{ch}`"),
        }
    }

    fn enter(&mut self) -> Result<(), ExprError> {
        self.depth += 1;
        if self.depth > MAX_DEPTH {
            return Err(ExprError::new(
                ExprErrorKind::TooDeep,
                self.pos,
                format!("expression nested deeper than {MAX_DEPTH} levels"),
            ));
        }
        Ok(())
    }

    fn parse_all(&mut self) -> Result<Node, ExprError> {
        self.skip_ws();
        if self.peek().is_none() {
            return Err(ExprError::new(ExprErrorKind::Empty, 0, "empty expression"));
        }
        let node = self.expr()?;
        self.skip_ws();
        match self.peek() {
            None => Ok(node),
            Some(')') => Err(ExprError::new(
                ExprErrorKind::UnbalancedParentheses,
                self.pos,
                "`)` without a matching `(`",
            )),
            Some(_) => Err(ExprError::new(
                ExprErrorKind::TrailingInput,
                self.pos,
                format!(
                    "unexpected {} after a complete expression (expected an operator)",
                    self.found()
                ),
            )),
        }
    }

    /// Each link of an operator chain deepens the tree by one, so it counts as a nesting
    /// level until the chain ends.
    fn expr(&mut self) -> Result<Node, ExprError> {
        let outer = self.depth;
        let mut lhs = self.term()?;
        loop {
            self.skip_ws();
            match self.peek() {
                Some('+') => {
                    self.enter()?;
                    self.pos += 1;
                    lhs = add(lhs, self.term()?);
                }
                Some('-') => {
                    self.enter()?;
                    self.pos += 1;
                    lhs = sub(lhs, self.term()?);
                }
                _ => break,
            }
        }
        self.depth = outer;
        Ok(lhs)
    }

    fn term(&mut self) -> Result<Node, ExprError> {
        let outer = self.depth;
        let mut lhs = self.unary()?;
        loop {
            self.skip_ws();
            match self.peek() {
                Some('*') => {
                    self.enter()?;
                    self.pos += 1;
                    lhs = mul(lhs, self.unary()?);
                }
                Some('/') => {
                    self.enter()?;
                    self.pos += 1;
                    lhs = div(lhs, self.unary()?);
                }
                _ => break,
            }
        }
        self.depth = outer;
        Ok(lhs)
    }

    fn unary(&mut self) -> Result<Node, ExprError> {
        self.skip_ws();
        self.enter()?;
        let node = match self.peek() {
            Some('-') => {
                self.pos += 1;
                neg(self.unary()?)
            }
            Some('+') => {
                self.pos += 1;
                self.unary()?
            }
            _ => self.power()?,
        };
        self.depth -= 1;
        Ok(node)
    }

    fn power(&mut self) -> Result<Node, ExprError> {
        let base = self.primary()?;
        self.skip_ws();
        if self.peek() == Some('^') {
            self.pos += 1;
            let exponent = self.unary()?;
            Ok(pow(base, exponent))
        } else {
            Ok(base)
        }
    }

    fn primary(&mut self) -> Result<Node, ExprError> {
        self.skip_ws();
        let start = self.pos;
        match self.peek() {
            Some(ch) if ch.is_ascii_digit() || ch == '.' => self.number(),
            Some(ch) if is_name_start(ch) => {
                while self.peek().is_some_and(is_name_char) {
                    self.pos += 1;
                }
                let name: String = self.chars[start..self.pos].iter().collect();
                self.skip_ws();
                if self.peek() == Some('(') {
                    self.call(&name, start)
                } else {
                    self.name(&name, start)
                }
            }
            Some('(') => {
                self.enter()?;
                self.pos += 1;
                self.skip_ws();
                if self.peek() == Some(')') {
                    return Err(ExprError::new(
                        ExprErrorKind::Empty,
                        start,
                        "empty parentheses",
                    ));
                }
                let inner = self.expr()?;
                self.skip_ws();
                match self.peek() {
                    Some(')') => self.pos += 1,
                    None => {
                        return Err(ExprError::new(
                            ExprErrorKind::UnbalancedParentheses,
                            start,
                            "`(` is never closed",
                        ));
                    }
                    Some(_) => {
                        return Err(ExprError::new(
                            ExprErrorKind::Unexpected,
                            self.pos,
                            format!("expected an operator or `)`, found {}", self.found()),
                        ));
                    }
                }
                self.depth -= 1;
                Ok(inner)
            }
            _ => Err(ExprError::new(
                ExprErrorKind::Unexpected,
                start,
                format!(
                    "expected a number, variable, function or `(`, found {}",
                    self.found()
                ),
            )),
        }
    }

    fn number(&mut self) -> Result<Node, ExprError> {
        let start = self.pos;
        let digits = |p: &mut Self| {
            let s = p.pos;
            while p.peek().is_some_and(|ch| ch.is_ascii_digit()) {
                p.pos += 1;
            }
            p.pos - s
        };
        let mut mantissa_digits = digits(self);
        if self.peek() == Some('.') {
            self.pos += 1;
            mantissa_digits += digits(self);
        }
        let mut ok = mantissa_digits > 0;
        if matches!(self.peek(), Some('e' | 'E')) {
            // An exponent marker directly after a number always belongs to it ("2e" is no
            // product in this language).
            self.pos += 1;
            if matches!(self.peek(), Some('+' | '-')) {
                self.pos += 1;
            }
            ok &= digits(self) > 0;
        }
        // Glued-on digits or dots make the whole word a bad number ("1.2.3", "1e5.5"); a glued
        // letter ends the number ("2x" is then trailing input).
        if self
            .peek()
            .is_some_and(|ch| ch.is_ascii_digit() || ch == '.')
        {
            ok = false;
            while self
                .peek()
                .is_some_and(|ch| ch.is_ascii_digit() || ch == '.')
            {
                self.pos += 1;
            }
        }
        let text: String = self.chars[start..self.pos].iter().collect();
        let value = if ok { text.parse::<f64>().ok() } else { None };
        match value {
            Some(v) if v.is_finite() => Ok(Const(v)),
            Some(_) => Err(ExprError::new(
                ExprErrorKind::BadNumber,
                start,
                format!("number `{text}` is out of range"),
            )),
            None => Err(ExprError::new(
                ExprErrorKind::BadNumber,
                start,
                format!("bad number `{text}`"),
            )),
        }
    }

    fn name(&mut self, name: &str, start: usize) -> Result<Node, ExprError> {
        if let Some(i) = self.vars.iter().position(|v| *v == name) {
            return Ok(Var(i));
        }
        match name {
            "pi" => return Ok(Const(std::f64::consts::PI)),
            "e" => return Ok(Const(std::f64::consts::E)),
            _ => {}
        }
        if FUNCTIONS.iter().any(|(n, _)| *n == name) {
            return Err(ExprError::new(
                ExprErrorKind::Unexpected,
                start,
                format!("function `{name}` must be followed by its arguments in parentheses"),
            ));
        }
        let message = if self.vars.is_empty() {
            format!("unknown variable `{name}`; no variables are allowed here")
        } else {
            format!(
                "unknown variable `{name}`; expected one of {}",
                self.vars.join(", ")
            )
        };
        Err(ExprError::new(
            ExprErrorKind::UnknownVariable,
            start,
            message,
        ))
    }

    /// Parses `( args )` after the function name `name` that starts at `start`.
    fn call(&mut self, name: &str, start: usize) -> Result<Node, ExprError> {
        let Some(&(_, func)) = FUNCTIONS.iter().find(|(n, _)| *n == name) else {
            let names: Vec<&str> = FUNCTIONS.iter().map(|(n, _)| *n).collect();
            return Err(ExprError::new(
                ExprErrorKind::UnknownFunction,
                start,
                format!(
                    "unknown function `{name}`; expected one of {}",
                    names.join(", ")
                ),
            ));
        };
        self.enter()?;
        let open = self.pos;
        self.pos += 1; // '('
        let mut args = Vec::new();
        self.skip_ws();
        if self.peek() == Some(')') {
            self.pos += 1;
        } else {
            loop {
                args.push(self.expr()?);
                self.skip_ws();
                match self.peek() {
                    Some(',') => self.pos += 1,
                    Some(')') => {
                        self.pos += 1;
                        break;
                    }
                    None => {
                        return Err(ExprError::new(
                            ExprErrorKind::UnbalancedParentheses,
                            open,
                            format!("`(` of `{name}(` is never closed"),
                        ));
                    }
                    Some(_) => {
                        return Err(ExprError::new(
                            ExprErrorKind::Unexpected,
                            self.pos,
                            format!("expected `,` or `)`, found {}", self.found()),
                        ));
                    }
                }
            }
        }
        self.depth -= 1;
        let expected = match func {
            Func::One(_) => 1,
            Func::Two(_) => 2,
        };
        if args.len() != expected {
            return Err(ExprError::new(
                ExprErrorKind::ArgumentCount,
                start,
                format!(
                    "function `{name}` takes {expected} argument{}, found {}",
                    if expected == 1 { "" } else { "s" },
                    args.len()
                ),
            ));
        }
        let mut args = args.into_iter();
        let a = args.next().unwrap_or(Const(f64::NAN));
        Ok(match func {
            Func::One(f) => f1(f, a),
            Func::Two(f) => f2(f, a, args.next().unwrap_or(Const(f64::NAN))),
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Bytecode
// ---------------------------------------------------------------------------------------------

/// One instruction of the accumulator machine.
///
/// The accumulator `acc` holds the top of the operand stack; `Push*` move it onto the stack and
/// load a new value; two-operand instructions without an immediate pop their left operand.
/// Registers `r[0..n_vars]` hold the variables, the registers after them values of common
/// subexpressions (`Save`). Suffix `C` = constant operand, `R` = register operand; a leading
/// `C`/`R` means that operand is on the left (`CSub(k)`: `acc = k - acc`).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Op {
    PushC(f64),
    PushR(u32),
    /// `push; acc = k * r[i]`
    PushRMulC(u32, f64),
    /// `r[i] = acc`
    Save(u32),
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    AddC(f64),
    MulC(f64),
    CSub(f64),
    DivC(f64),
    CDiv(f64),
    PowC(f64),
    CPow(f64),
    AddR(u32),
    SubR(u32),
    RSub(u32),
    MulR(u32),
    DivR(u32),
    RDiv(u32),
    /// `acc = acc * k + r[i]`
    MulCAddR(f64, u32),
    /// `acc = acc + k * r[i]`
    AddRMulC(u32, f64),
    Neg,
    Square,
    Cube,
    PowI(i32),
    Sin,
    Cos,
    /// `r[i] = cos(acc); acc = sin(acc)`
    SinSaveCos(u32),
    /// `r[i] = sin(acc); acc = cos(acc)`
    CosSaveSin(u32),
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
    Sign,
    Step,
    Atan2,
    Min,
    Max,
    /// `out[k] = acc; acc = pop` (ends one output of an [`ExprSet`])
    Out(u32),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum UnOp {
    Neg,
    PowI(i32),
    F(Func1),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum BinOp {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
    F(Func2),
}

/// A node of the expression DAG: structurally equal subtrees share one id.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
enum DNode {
    /// The constant's bits (so that the node can be a hash key).
    Const(u64),
    Var(usize),
    Un(UnOp, usize),
    Bin(BinOp, usize, usize),
}

/// Hash-consing of a [`Node`] tree into a DAG, then code generation in which every node used
/// more than once is computed once and kept in a register.
struct Compiler {
    nodes: Vec<DNode>,
    ids: std::collections::HashMap<DNode, usize>,
    /// How many references from distinct DAG nodes (or the root) each node has.
    uses: Vec<u32>,
    /// Register holding a shared node's value once it has been computed.
    reg: Vec<Option<u32>>,
    next_reg: u32,
    code: Vec<Op>,
    depth: usize,
    max_depth: usize,
}

impl Compiler {
    fn new(n_vars: usize) -> Compiler {
        Compiler {
            nodes: Vec::new(),
            ids: std::collections::HashMap::new(),
            uses: Vec::new(),
            reg: Vec::new(),
            next_reg: u32::try_from(n_vars).unwrap_or(u32::MAX),
            code: Vec::new(),
            depth: 0,
            max_depth: 0,
        }
    }

    fn intern(&mut self, n: &Node) -> usize {
        let d = match n {
            Const(x) => DNode::Const(x.to_bits()),
            Var(i) => DNode::Var(*i),
            Neg(a) => DNode::Un(UnOp::Neg, self.intern(a)),
            PowI(a, k) => DNode::Un(UnOp::PowI(*k), self.intern(a)),
            F1(f, a) => DNode::Un(UnOp::F(*f), self.intern(a)),
            Add(a, b) => DNode::Bin(BinOp::Add, self.intern(a), self.intern(b)),
            Sub(a, b) => DNode::Bin(BinOp::Sub, self.intern(a), self.intern(b)),
            Mul(a, b) => DNode::Bin(BinOp::Mul, self.intern(a), self.intern(b)),
            Div(a, b) => DNode::Bin(BinOp::Div, self.intern(a), self.intern(b)),
            Pow(a, b) => DNode::Bin(BinOp::Pow, self.intern(a), self.intern(b)),
            F2(f, a, b) => DNode::Bin(BinOp::F(*f), self.intern(a), self.intern(b)),
        };
        if let Some(&id) = self.ids.get(&d) {
            return id;
        }
        let id = self.nodes.len();
        self.nodes.push(d);
        self.ids.insert(d, id);
        match d {
            DNode::Un(_, a) => self.uses[a] += 1,
            DNode::Bin(_, a, b) => {
                self.uses[a] += 1;
                self.uses[b] += 1;
            }
            DNode::Const(_) | DNode::Var(_) => {}
        }
        self.uses.push(0);
        self.reg.push(None);
        id
    }

    fn push(&mut self, op: Op) {
        self.depth += 1;
        self.max_depth = self.max_depth.max(self.depth);
        self.code.push(op);
    }

    fn pop(&mut self, op: Op) {
        self.depth -= 1;
        self.code.push(op);
    }

    fn op(&mut self, op: Op) {
        self.code.push(op);
    }

    fn constant(&self, id: usize) -> Option<f64> {
        match self.nodes[id] {
            DNode::Const(bits) => Some(f64::from_bits(bits)),
            _ => None,
        }
    }

    /// The register already holding node `id`'s value: a variable or a computed shared node.
    fn register(&self, id: usize) -> Option<u32> {
        match self.nodes[id] {
            DNode::Var(i) => Some(u32::try_from(i).unwrap_or(u32::MAX)),
            _ => self.reg[id],
        }
    }

    /// The node `cos(a)` for `f = sin` (and `sin(a)` for `f = cos`), if the DAG has it.
    fn partner(&self, f: Func1, a: usize) -> Option<usize> {
        let other = if f == Func1::Sin {
            Func1::Cos
        } else {
            Func1::Sin
        };
        self.ids.get(&DNode::Un(UnOp::F(other), a)).copied()
    }

    /// `Some((k, x))` where node `id` is `k * x` with a constant `k`, and is not shared (so its
    /// value need not be saved and may be fused into the instruction that uses it).
    fn scaled(&self, id: usize) -> Option<(f64, usize)> {
        match self.nodes[id] {
            DNode::Bin(BinOp::Mul, k, x) if self.uses[id] < 2 => Some((self.constant(k)?, x)),
            _ => None,
        }
    }

    /// Emits code leaving node `id`'s value in the accumulator (the previous accumulator is
    /// pushed).
    fn emit(&mut self, id: usize) {
        if let Some(r) = self.register(id) {
            self.push(Op::PushR(r));
            return;
        }
        match self.nodes[id] {
            DNode::Const(bits) => self.push(Op::PushC(f64::from_bits(bits))),
            DNode::Var(_) => unreachable!("variables are registers"),
            DNode::Un(UnOp::F(f @ (Func1::Sin | Func1::Cos)), a)
                if self.partner(f, a).is_some_and(|p| self.reg[p].is_none()) =>
            {
                // sin(a) and cos(a) both needed: compute them together, keep the other one.
                let partner = self.partner(f, a).unwrap_or(id);
                self.emit(a);
                let r = self.next_reg;
                self.next_reg += 1;
                self.reg[partner] = Some(r);
                self.op(if f == Func1::Sin {
                    Op::SinSaveCos(r)
                } else {
                    Op::CosSaveSin(r)
                });
            }
            DNode::Un(op, a) => {
                self.emit(a);
                self.op(match op {
                    UnOp::Neg => Op::Neg,
                    UnOp::PowI(2) => Op::Square,
                    UnOp::PowI(3) => Op::Cube,
                    UnOp::PowI(k) => Op::PowI(k),
                    UnOp::F(f) => match f {
                        Func1::Sin => Op::Sin,
                        Func1::Cos => Op::Cos,
                        Func1::Tan => Op::Tan,
                        Func1::Asin => Op::Asin,
                        Func1::Acos => Op::Acos,
                        Func1::Atan => Op::Atan,
                        Func1::Sinh => Op::Sinh,
                        Func1::Cosh => Op::Cosh,
                        Func1::Tanh => Op::Tanh,
                        Func1::Exp => Op::Exp,
                        Func1::Ln => Op::Ln,
                        Func1::Log10 => Op::Log10,
                        Func1::Sqrt => Op::Sqrt,
                        Func1::Abs => Op::Abs,
                        Func1::Sign => Op::Sign,
                        Func1::Step => Op::Step,
                    },
                });
            }
            DNode::Bin(op, a, b) => self.binary(op, a, b),
        }
        if self.uses[id] >= 2 {
            let r = self.next_reg;
            self.next_reg += 1;
            self.reg[id] = Some(r);
            self.op(Op::Save(r));
        }
    }

    fn binary(&mut self, op: BinOp, a: usize, b: usize) {
        let (ka, kb) = (self.constant(a), self.constant(b));
        match op {
            BinOp::Add => {
                if let Some(k) = kb.or(ka) {
                    self.emit(if kb.is_some() { a } else { b });
                    self.op(Op::AddC(k));
                    return;
                }
                // k * x + r (either order; IEEE addition is commutative)
                for (s, r) in [(a, b), (b, a)] {
                    if let (Some((k, x)), Some(r)) = (self.scaled(s), self.register(r)) {
                        if let Some(rx) = self.register(x) {
                            self.push(Op::PushRMulC(rx, k));
                            self.op(Op::AddR(r));
                        } else {
                            self.emit(x);
                            self.op(Op::MulCAddR(k, r));
                        }
                        return;
                    }
                }
                if let Some(r) = self.register(b) {
                    self.emit(a);
                    self.op(Op::AddR(r));
                    return;
                } else if let Some(r) = self.register(a) {
                    self.emit(b);
                    self.op(Op::AddR(r));
                    return;
                }
                // e + k * r (either order)
                for (e, s) in [(a, b), (b, a)] {
                    if let Some((k, x)) = self.scaled(s)
                        && let Some(rx) = self.register(x)
                    {
                        self.emit(e);
                        self.op(Op::AddRMulC(rx, k));
                        return;
                    }
                }
                self.emit(a);
                self.emit(b);
                self.pop(Op::Add);
            }
            BinOp::Sub => {
                if let Some(k) = kb {
                    // a - k == a + (-k) exactly in IEEE arithmetic
                    self.emit(a);
                    self.op(Op::AddC(-k));
                } else if let Some(k) = ka {
                    self.emit(b);
                    self.op(Op::CSub(k));
                } else if let Some(r) = self.register(b) {
                    self.emit(a);
                    self.op(Op::SubR(r));
                } else if let Some(r) = self.register(a) {
                    self.emit(b);
                    self.op(Op::RSub(r));
                } else {
                    self.emit(a);
                    self.emit(b);
                    self.pop(Op::Sub);
                }
            }
            BinOp::Mul => {
                if let Some(k) = ka.or(kb) {
                    let x = if ka.is_some() { b } else { a };
                    if let Some(r) = self.register(x) {
                        self.push(Op::PushRMulC(r, k));
                    } else {
                        self.emit(x);
                        self.op(Op::MulC(k));
                    }
                } else if let Some(r) = self.register(b) {
                    self.emit(a);
                    self.op(Op::MulR(r));
                } else if let Some(r) = self.register(a) {
                    self.emit(b);
                    self.op(Op::MulR(r));
                } else {
                    self.emit(a);
                    self.emit(b);
                    self.pop(Op::Mul);
                }
            }
            BinOp::Div => {
                if let Some(k) = kb {
                    self.emit(a);
                    self.op(Op::DivC(k));
                } else if let Some(k) = ka {
                    self.emit(b);
                    self.op(Op::CDiv(k));
                } else if let Some(r) = self.register(b) {
                    self.emit(a);
                    self.op(Op::DivR(r));
                } else if let Some(r) = self.register(a) {
                    self.emit(b);
                    self.op(Op::RDiv(r));
                } else {
                    self.emit(a);
                    self.emit(b);
                    self.pop(Op::Div);
                }
            }
            BinOp::Pow => {
                if let Some(k) = kb {
                    self.emit(a);
                    self.op(Op::PowC(k));
                } else if let Some(k) = ka {
                    self.emit(b);
                    self.op(Op::CPow(k));
                } else {
                    self.emit(a);
                    self.emit(b);
                    self.pop(Op::Pow);
                }
            }
            BinOp::F(f) => {
                self.emit(a);
                self.emit(b);
                self.pop(match f {
                    Func2::Atan2 => Op::Atan2,
                    Func2::Min => Op::Min,
                    Func2::Max => Op::Max,
                });
            }
        }
    }
}

/// Compiled code and the buffer sizes it needs.
#[derive(Clone, Debug)]
struct Program {
    code: Arc<[Op]>,
    /// Registers: variables first, then saved common subexpressions.
    regs: usize,
    /// Operand stack slots.
    stack: usize,
    /// Length required of the values (largest variable index used + 1).
    needs: usize,
}

/// Compiles `roots` into one program. With one root its value is the program's result; with
/// several, root `k`'s value is written to output `k` (common subexpressions are shared across
/// roots).
fn compile(roots: &[&Node]) -> Program {
    let needs = roots
        .iter()
        .filter_map(|n| max_var(n))
        .max()
        .map_or(0, |i| i + 1);
    let mut c = Compiler::new(needs);
    let ids: Vec<usize> = roots.iter().map(|n| c.intern(n)).collect();
    for &id in &ids {
        c.uses[id] += 1;
    }
    for (k, &id) in ids.iter().enumerate() {
        c.emit(id);
        if roots.len() > 1 {
            // Outputs are few (a value and its gradient), far below u32::MAX.
            c.pop(Op::Out(u32::try_from(k).unwrap_or(u32::MAX)));
        }
    }
    Program {
        code: c.code.into(),
        regs: c.next_reg as usize,
        stack: c.max_depth,
        needs,
    }
}

impl Program {
    /// Runs the program; `values.len() >= self.needs` and `out.len()` >= the number of
    /// outputs must hold (callers check).
    #[inline(always)]
    fn exec(&self, values: &[f64], out: &mut [f64]) -> f64 {
        let n = self.needs;
        // (element-wise copies: `copy_from_slice` of 1-3 values would call memcpy)
        if self.stack <= SMALL && self.regs <= SMALL {
            let mut regs = [0.0; SMALL];
            let mut stack = [0.0; SMALL];
            for (r, v) in regs.iter_mut().zip(&values[..n]) {
                *r = *v;
            }
            run(&self.code, &mut regs, &mut stack, out)
        } else if self.stack <= INLINE && self.regs <= INLINE {
            let mut regs = [0.0; INLINE];
            let mut stack = [0.0; INLINE];
            for (r, v) in regs.iter_mut().zip(&values[..n]) {
                *r = *v;
            }
            run(&self.code, &mut regs, &mut stack, out)
        } else {
            let mut regs = vec![0.0; self.regs.max(n)];
            let mut stack = vec![0.0; self.stack];
            regs[..n].copy_from_slice(&values[..n]);
            run(&self.code, &mut regs[..], &mut stack[..], out)
        }
    }
}

/// Storage for registers and the operand stack: a fixed power-of-two sized array on the
/// machine stack (indices are masked, which is exact because the compiler sized the buffers,
/// and spares bounds checks) or a heap slice for unusually large expressions.
trait Slots {
    fn get(&self, i: usize) -> f64;
    fn set(&mut self, i: usize, value: f64);
}

impl<const N: usize> Slots for [f64; N] {
    #[inline(always)]
    fn get(&self, i: usize) -> f64 {
        const { assert!(N.is_power_of_two()) };
        self[i & (N - 1)]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, value: f64) {
        const { assert!(N.is_power_of_two()) };
        self[i & (N - 1)] = value;
    }
}

impl Slots for [f64] {
    #[inline(always)]
    fn get(&self, i: usize) -> f64 {
        self[i]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, value: f64) {
        self[i] = value;
    }
}

/// Runs `code` with registers `r` (variables already loaded) and operand stack `stack`, both at
/// least as long as [`Program`] says (guaranteed by [`Expr::eval`]).
#[inline(always)]
fn run<S: Slots + ?Sized>(code: &[Op], r: &mut S, stack: &mut S, out: &mut [f64]) -> f64 {
    let mut acc = 0.0_f64;
    let mut sp = 0_usize;
    macro_rules! pop {
        () => {{
            sp -= 1;
            stack.get(sp)
        }};
    }
    for op in code {
        match *op {
            Op::PushC(k) => {
                stack.set(sp, acc);
                sp += 1;
                acc = k;
            }
            Op::PushR(i) => {
                stack.set(sp, acc);
                sp += 1;
                acc = r.get(i as usize);
            }
            Op::PushRMulC(i, k) => {
                stack.set(sp, acc);
                sp += 1;
                acc = k * r.get(i as usize);
            }
            Op::Save(i) => r.set(i as usize, acc),
            Op::Add => acc += pop!(),
            Op::Sub => acc = pop!() - acc,
            Op::Mul => acc *= pop!(),
            Op::Div => acc = pop!() / acc,
            Op::Pow => acc = pop!().powf(acc),
            Op::AddC(k) => acc += k,
            Op::MulC(k) => acc *= k,
            Op::CSub(k) => acc = k - acc,
            Op::DivC(k) => acc /= k,
            Op::CDiv(k) => acc = k / acc,
            Op::PowC(k) => acc = acc.powf(k),
            Op::CPow(k) => acc = k.powf(acc),
            Op::AddR(i) => acc += r.get(i as usize),
            Op::SubR(i) => acc -= r.get(i as usize),
            Op::RSub(i) => acc = r.get(i as usize) - acc,
            Op::MulR(i) => acc *= r.get(i as usize),
            Op::DivR(i) => acc /= r.get(i as usize),
            Op::RDiv(i) => acc = r.get(i as usize) / acc,
            Op::MulCAddR(k, i) => acc = acc * k + r.get(i as usize),
            Op::AddRMulC(i, k) => acc += k * r.get(i as usize),
            Op::Neg => acc = -acc,
            Op::Square => acc *= acc,
            Op::Cube => acc = acc * acc * acc,
            Op::PowI(n) => acc = acc.powi(n),
            Op::Sin => acc = acc.sin(),
            Op::Cos => acc = acc.cos(),
            Op::SinSaveCos(i) => {
                let (sin, cos) = acc.sin_cos();
                r.set(i as usize, cos);
                acc = sin;
            }
            Op::CosSaveSin(i) => {
                let (sin, cos) = acc.sin_cos();
                r.set(i as usize, sin);
                acc = cos;
            }
            Op::Tan => acc = acc.tan(),
            Op::Asin => acc = acc.asin(),
            Op::Acos => acc = acc.acos(),
            Op::Atan => acc = acc.atan(),
            Op::Sinh => acc = acc.sinh(),
            Op::Cosh => acc = acc.cosh(),
            Op::Tanh => acc = acc.tanh(),
            Op::Exp => acc = acc.exp(),
            Op::Ln => acc = acc.ln(),
            Op::Log10 => acc = acc.log10(),
            Op::Sqrt => acc = acc.sqrt(),
            Op::Abs => acc = acc.abs(),
            Op::Sign => acc = sign(acc),
            Op::Step => acc = step(acc),
            Op::Atan2 => acc = pop!().atan2(acc),
            Op::Min => acc = pop!().min(acc),
            Op::Max => acc = pop!().max(acc),
            Op::Out(k) => {
                out[k as usize] = acc;
                acc = pop!();
            }
        }
    }
    acc
}

// ---------------------------------------------------------------------------------------------
// Public type
// ---------------------------------------------------------------------------------------------

/// A compiled expression. Cheap to clone (the syntax tree and the code are shared).
#[derive(Clone, Debug)]
pub struct Expr {
    source: Arc<str>,
    vars: Arc<[Box<str>]>,
    node: Arc<Node>,
    program: Program,
}

/// Interval evaluation of a syntax tree (the inclusion property holds node by node).
fn node_bounds(n: &Node, boxes: &[Interval]) -> Interval {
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

fn max_var(n: &Node) -> Option<usize> {
    match n {
        Const(_) => None,
        Var(i) => Some(*i),
        Neg(a) | PowI(a, _) | F1(_, a) => max_var(a),
        Add(a, b) | Sub(a, b) | Mul(a, b) | Div(a, b) | Pow(a, b) | F2(_, a, b) => {
            max_var(a).max(max_var(b))
        }
    }
}

impl Expr {
    fn from_node(source: Arc<str>, vars: Arc<[Box<str>]>, node: Node) -> Expr {
        let program = compile(&[&node]);
        Expr {
            source,
            vars,
            node: Arc::new(node),
            program,
        }
    }

    /// Parses `source`; `vars` are the allowed variable names in the order [`Expr::eval`]
    /// takes their values. The result is simplified (`"2*pi"` becomes a constant).
    pub fn parse(source: &str, vars: &[&str]) -> Result<Expr, ExprError> {
        let mut parser = Parser {
            chars: source.chars().collect(),
            pos: 0,
            vars,
            depth: 0,
        };
        let node = parser.parse_all()?;
        let vars: Vec<Box<str>> = vars.iter().map(|v| Box::from(*v)).collect();
        Ok(Expr::from_node(source.into(), vars.into(), node))
    }

    /// An expression that always evaluates to `value`, whatever values [`Expr::eval`] gets.
    pub fn constant(value: f64) -> Expr {
        let text = Show {
            node: &Const(value),
            vars: &[],
        }
        .to_string();
        Expr::from_node(text.into(), Arc::from(Vec::new()), Const(value))
    }

    /// Evaluates with `values[i]` for variable `vars[i]` of [`Expr::parse`]
    /// (`values.len() == vars.len()`; extra values are ignored). Returns NaN when `values` is
    /// too short for a variable the expression uses.
    #[inline]
    pub fn eval(&self, values: &[f64]) -> f64 {
        if values.len() < self.program.needs {
            return f64::NAN;
        }
        self.program.exec(values, &mut [])
    }

    /// [`Expr::eval`], or `None` where the result is NaN or infinite.
    #[inline]
    pub fn eval_checked(&self, values: &[f64]) -> Option<f64> {
        let value = self.eval(values);
        value.is_finite().then_some(value)
    }

    /// Symbolic partial derivative with respect to `vars[var]`, simplified. Its
    /// [`Expr::source`] is the printed derivative (which may use the internal functions
    /// `sign` and `step`, so it is for people, not for parsing). A `var` beyond the variables
    /// gives the constant 0.
    pub fn derivative(&self, var: usize) -> Expr {
        let node = diff(&self.node, var);
        let text = Show {
            node: &node,
            vars: &self.vars,
        }
        .to_string();
        Expr::from_node(text.into(), self.vars.clone(), node)
    }

    /// Guaranteed bounds of the expression where each variable `vars[i]` ranges over
    /// `boxes[i]` (see [`crate::scene::interval`]); unbounded where it is undefined somewhere
    /// on the box or `boxes` is too short.
    pub fn bounds(&self, boxes: &[Interval]) -> Interval {
        node_bounds(&self.node, boxes)
    }

    /// Whether the (simplified) expression uses `vars[var]`; `"t*0"` does not depend on `t`.
    pub fn depends_on(&self, var: usize) -> bool {
        self.node.depends_on(var)
    }

    /// Whether the (simplified) expression is a number.
    pub fn is_constant(&self) -> bool {
        matches!(*self.node, Const(_))
    }

    /// The text the expression was parsed from (for a derivative: the printed derivative).
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The simplified expression as text, using the variable names it was parsed with.
    pub fn simplified(&self) -> String {
        Show {
            node: &self.node,
            vars: &self.vars,
        }
        .to_string()
    }
}

/// Several expressions over the same variables (matched by index) compiled into one program,
/// so that subexpressions they share are computed once: a graph height with its partial
/// derivatives, for instance, shares the arguments of its functions and often whole terms.
#[derive(Clone, Debug)]
pub struct ExprSet {
    program: Program,
    len: usize,
}

impl ExprSet {
    /// Compiles `exprs` together; output `k` of [`ExprSet::eval_into`] is `exprs[k]`'s value.
    pub fn new(exprs: &[Expr]) -> ExprSet {
        let roots: Vec<&Node> = exprs.iter().map(|e| &*e.node).collect();
        ExprSet {
            program: compile(&roots),
            len: exprs.len(),
        }
    }

    /// An expression and its partial derivatives with respect to `vars` (indices), in that
    /// order: output 0 is `expr`, output `1 + i` is the derivative with respect to `vars[i]`.
    pub fn with_derivatives(expr: &Expr, vars: &[usize]) -> ExprSet {
        let mut exprs = vec![expr.clone()];
        exprs.extend(vars.iter().map(|&v| expr.derivative(v)));
        ExprSet::new(&exprs)
    }

    /// Number of outputs.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the set has no expressions.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Writes each expression's value at `values` to `out[k]` (with [`Expr::eval`]'s rules).
    /// Where `values` is too short for a variable the set uses, or `out` is shorter than
    /// [`ExprSet::len`], the outputs that fit are set to NaN.
    #[inline]
    pub fn eval_into(&self, values: &[f64], out: &mut [f64]) {
        if values.len() < self.program.needs || out.len() < self.len {
            out.fill(f64::NAN);
            return;
        }
        if self.len == 1 {
            out[0] = self.program.exec(values, &mut []);
        } else if self.len > 1 {
            self.program.exec(values, out);
        }
    }

    /// [`ExprSet::eval_into`] for sets of `N` expressions, returning `None` when any output is
    /// NaN or infinite (or `N` is not [`ExprSet::len`]).
    #[inline]
    pub fn eval_checked<const N: usize>(&self, values: &[f64]) -> Option<[f64; N]> {
        if N != self.len {
            return None;
        }
        let mut out = [0.0; N];
        self.eval_into(values, &mut out);
        out.iter().all(|v| v.is_finite()).then_some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const VARS: [&str; 3] = ["x", "y", "t"];

    /// splitmix64, fixed seed per test.
    struct Rng(u64);
    impl Rng {
        fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        fn uniform(&mut self, (lo, hi): (f64, f64)) -> f64 {
            lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
        }
    }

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
            case("min(x^2, 2)", |x, _, _| (x * x).min(2.0))
                .guard(|x, _, _| (x * x - 2.0).abs() > KINK),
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

    fn points(case: &Case, rng: &mut Rng, n: usize) -> Vec<[f64; 3]> {
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            let p = [
                rng.uniform(case.ranges[0]),
                rng.uniform(case.ranges[1]),
                rng.uniform(case.ranges[2]),
            ];
            if (case.guard)(p[0], p[1], p[2]) {
                out.push(p);
            }
        }
        out
    }

    #[test]
    fn eval_matches_direct_rust() {
        let mut rng = Rng(1);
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
        let mut rng = Rng(2);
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
        let mut rng = Rng(3);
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
        let mut rng = Rng(4);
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
        let mut rng = Rng(5);
        for _ in 0..10_000 {
            let x = rng.uniform((-1e3, 1e3));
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
        let mut rng = Rng(6);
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
}
