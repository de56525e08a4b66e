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
//! # Stages
//!
//! One submodule per stage, in the order an expression meets them: `tree` (the syntax tree,
//! the functions, printing), `parse` (the grammar below), `simplify` (the simplifying
//! constructors every tree is built with), `derivative` (symbolic partial derivatives),
//! `compile` (tree to bytecode, sharing common subexpressions), `eval` (the bytecode machine)
//! and `bounds` (interval bounds on the tree). This file holds the public API: [`Expr`],
//! [`ExprSet`], [`ExprError`].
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

mod bounds;
mod compile;
mod derivative;
mod eval;
mod grid;
mod lanes;
mod parse;
mod simplify;
mod tree;

#[cfg(test)]
mod tests;

use std::sync::Arc;

use super::interval::Interval;
use bounds::node_bounds;
use compile::compile;
use derivative::diff;
use eval::Program;
pub use lanes::{LANES, Lanes};
use parse::Parser;
use tree::{Node, Show};

/// Deepest nesting of parentheses, unary operators and operator chains an expression may have.
/// Bounds the recursion of the parser, the differentiator and the compiler, so a pathological
/// input gives an [`ExprError`] instead of a stack overflow. Scene expressions are far smaller.
pub const MAX_DEPTH: usize = 256;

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

/// A compiled expression. Cheap to clone (the syntax tree and the code are shared).
#[derive(Clone, Debug)]
pub struct Expr {
    source: Arc<str>,
    vars: Arc<[Box<str>]>,
    node: Arc<Node>,
    program: Program,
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
        let node = Parser::new(source, vars).parse_all()?;
        let vars: Vec<Box<str>> = vars.iter().map(|v| Box::from(*v)).collect();
        Ok(Expr::from_node(source.into(), vars.into(), node))
    }

    /// An expression that always evaluates to `value`, whatever values [`Expr::eval`] gets.
    pub fn constant(value: f64) -> Expr {
        let text = Show {
            node: &Node::Const(value),
            vars: &[],
        }
        .to_string();
        Expr::from_node(text.into(), Arc::from(Vec::new()), Node::Const(value))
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
    /// `boxes[i]` (see [`crate::math::interval`]); unbounded where it is undefined somewhere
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
        matches!(*self.node, Node::Const(_))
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

    /// [`ExprSet::eval_into`] at [`LANES`] points at once: `values[i][k]` is variable `i` at
    /// point `k`, and `out[j][k]` becomes output `j` there, bit for bit what
    /// [`ExprSet::eval_into`] gives at that point alone. Where `values` or `out` is too short,
    /// the outputs that fit are set to NaN.
    #[inline]
    pub fn eval_lanes(&self, values: &[Lanes], out: &mut [Lanes]) {
        self.exec_lanes::<lanes::Libm>(values, out);
    }

    /// [`ExprSet::eval_lanes`] with `sin` and `cos` evaluated for all points together by
    /// polynomials (the `lanes` module: within about one unit in the last place of the
    /// platform's, not bit for bit): for bulk evaluations whose results only need that accuracy
    /// (the error probe's pins).
    ///
    /// On x86-64 CPUs with AVX2 it runs compiled for AVX2 (no fused multiply-add): bit for bit
    /// the SSE2 build's results.
    #[inline]
    pub fn eval_lanes_fast(&self, values: &[Lanes], out: &mut [Lanes]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked at run time).
            unsafe { self.eval_lanes_fast_avx2(values, out) };
            return;
        }
        self.exec_lanes::<lanes::Poly>(values, out);
    }

    /// [`ExprSet::eval_lanes_fast`] compiled for AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn eval_lanes_fast_avx2(&self, values: &[Lanes], out: &mut [Lanes]) {
        self.exec_lanes::<lanes::Poly>(values, out);
    }

    /// [`ExprSet::eval_lanes_fast`] as the baseline (SSE2) build computes it, whatever the CPU.
    #[cfg(test)]
    fn eval_lanes_fast_baseline(&self, values: &[Lanes], out: &mut [Lanes]) {
        self.exec_lanes::<lanes::Poly>(values, out);
    }

    #[inline(always)]
    fn exec_lanes<T: lanes::SinCos>(&self, values: &[Lanes], out: &mut [Lanes]) {
        if values.len() < self.program.needs || out.len() < self.len {
            out.fill([f64::NAN; LANES]);
            return;
        }
        if self.len == 1 {
            out[0] = self.program.exec_lanes::<T>(values, &mut []);
        } else if self.len > 1 {
            self.program.exec_lanes::<T>(values, out);
        }
    }

    /// [`ExprSet::eval_into`] at every point of a lattice, variable 0 taking `xs` (columns) and
    /// variable 1 `ys` (rows), the others their value in `fixed` (whose first two are ignored):
    /// `out[(j * xs.len() + i) * self.len() + k]` becomes output `k` at `(xs[i], ys[j])`, bit for
    /// bit what [`ExprSet::eval_into`] gives there, with each function of one of the two
    /// variables alone computed once per column or row (the `grid` module). Where `fixed` is
    /// too short for a variable the set uses, or `out` is shorter than the lattice's outputs,
    /// the outputs that fit are set to NaN.
    pub fn eval_grid(&self, xs: &[f64], ys: &[f64], fixed: &[f64], out: &mut [f64]) {
        self.eval_grid_vars(xs, ys, (0, 1), fixed, out);
    }

    /// [`ExprSet::eval_grid`] with the lattice's variables named: `vars.0` takes `xs`, `vars.1`
    /// takes `ys` (two different indices).
    pub fn eval_grid_vars(
        &self,
        xs: &[f64],
        ys: &[f64],
        vars: (usize, usize),
        fixed: &[f64],
        out: &mut [f64],
    ) {
        let needed = xs.len() * ys.len() * self.len;
        if fixed.len() < self.program.needs || out.len() < needed || vars.0 == vars.1 {
            out.fill(f64::NAN);
            return;
        }
        if self.len > 0 {
            self.program
                .exec_grid(xs, ys, vars, fixed, self.len, &mut out[..needed]);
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
