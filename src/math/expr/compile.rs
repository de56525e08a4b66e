//! The compiler: a simplified tree (or several, for an [`super::ExprSet`]) in, a [`Program`]
//! for the evaluator out. The tree is hash-consed into a DAG so that a subexpression occurring
//! several times is computed once and kept in a register; `sin` and `cos` of one argument share
//! a `sin_cos`; operations with a constant or register operand are fused into one instruction.

use super::eval::{Op, Program};
use super::tree::{Func1, Func2, Node, Node::*};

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

    /// Code for the binary node `op(a, b)`, with a constant or register operand taken as the
    /// instruction's immediate where there is one.
    fn binary(&mut self, op: BinOp, a: usize, b: usize) {
        let (ka, kb) = (self.constant(a), self.constant(b));
        match op {
            BinOp::Add => self.emit_add(a, b, ka, kb),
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

    /// Code for `a + b`, where `ka`, `kb` are the operands' values if they are constants: a
    /// constant operand as an immediate, else the fused `k*x + r`, else a register operand,
    /// else the fused `e + k*r`, else both operands on the stack.
    fn emit_add(&mut self, a: usize, b: usize, ka: Option<f64>, kb: Option<f64>) {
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
}

/// Compiles `roots` into one program. With one root its value is the program's result; with
/// several, root `k`'s value is written to output `k` (common subexpressions are shared across
/// roots).
pub(super) fn compile(roots: &[&Node]) -> Program {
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

/// The largest variable index `n` uses, if any.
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
