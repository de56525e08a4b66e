//! The evaluator: an accumulator/stack machine whose instructions ([`Op`]) the compiler emits,
//! and [`Program::exec`], which runs a program on buffers kept on the machine stack for typical
//! expressions (no allocation) or on the heap for unusually large ones. This is the hot part of
//! the expression language.

use std::sync::Arc;

use super::tree::{sign, step};

/// Register and operand-stack sizes that [`Expr::eval`](super::Expr::eval) keeps on the machine stack (powers of
/// two). Typical scene expressions need at most 4 of each: an operand stack depth of 2-3 and a
/// register per variable and per common subexpression. Larger expressions use a heap buffer.
pub(super) const SMALL: usize = 4;
pub(super) const INLINE: usize = 16;

/// One instruction of the accumulator machine.
///
/// The accumulator `acc` holds the top of the operand stack; `Push*` move it onto the stack and
/// load a new value; two-operand instructions without an immediate pop their left operand.
/// Registers `r[0..n_vars]` hold the variables, the registers after them values of common
/// subexpressions (`Save`). Suffix `C` = constant operand, `R` = register operand; a leading
/// `C`/`R` means that operand is on the left (`CSub(k)`: `acc = k - acc`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Op {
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
    /// `out[k] = acc; acc = pop` (ends one output of an [`ExprSet`](super::ExprSet))
    Out(u32),
}

/// Compiled code and the buffer sizes it needs.
#[derive(Clone, Debug)]
pub(super) struct Program {
    pub(super) code: Arc<[Op]>,
    /// Registers: variables first, then saved common subexpressions.
    pub(super) regs: usize,
    /// Operand stack slots.
    pub(super) stack: usize,
    /// Length required of the values (largest variable index used + 1).
    pub(super) needs: usize,
}

impl Program {
    /// Runs the program; `values.len() >= self.needs` and `out.len()` >= the number of
    /// outputs must hold (callers check).
    #[inline(always)]
    pub(super) fn exec(&self, values: &[f64], out: &mut [f64]) -> f64 {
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
/// least as long as [`Program`] says (guaranteed by [`Expr::eval`](super::Expr::eval)).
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
