//! The evaluator on a lattice: one program at every point `(xs[i], ys[j])` of a grid, the other
//! variables fixed, bit for bit what [`super::ExprSet::eval_into`] gives point by point, with
//! each costly instruction (a function, a power) run only as often as its operand varies.
//!
//! Before running, each instruction is classed by the variables its result depends on (an
//! abstract run of the program on dependency masks): a costly one whose result depends on the
//! column variable only (or on neither) is computed in the first row and read back in the
//! others, one that depends on the row variable only is computed at the first point of each row
//! and read back along it. Everything else runs as in the scalar machine, in the same order, so
//! every value is the scalar's: a cached value is the same operation on the same operand bits.
//! A graph `z = sum A sin(n x + a t) + B cos(y + b t)` sampled on an `n x n` lattice then takes
//! `O(n)` sines instead of `O(n^2)`.

use super::eval::{Op, Program};
use super::tree::{sign, step};

/// Depends on the column variable.
const COL: u8 = 1;
/// Depends on the row variable.
const ROW: u8 = 2;

/// How one instruction runs on the lattice.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Plan {
    /// As in the scalar machine, at every point.
    Run,
    /// Computed in the first row, read back from slot `.0` (one value per column) elsewhere.
    PerColumn(usize),
    /// Computed at the first point of a row, filled in along it.
    PerRow,
}

/// Whether an instruction is worth keeping (a function or a power), and whether it pops an
/// operand (two-operand ones) and sets a register (`sin_cos`).
fn costly(op: &Op) -> Option<(bool, Option<u32>)> {
    match *op {
        Op::Pow | Op::Atan2 => Some((true, None)),
        Op::SinSaveCos(i) | Op::CosSaveSin(i) => Some((false, Some(i))),
        Op::PowC(_)
        | Op::CPow(_)
        | Op::PowI(_)
        | Op::Sin
        | Op::Cos
        | Op::Tan
        | Op::Asin
        | Op::Acos
        | Op::Atan
        | Op::Sinh
        | Op::Cosh
        | Op::Tanh
        | Op::Exp
        | Op::Ln
        | Op::Log10
        | Op::Sqrt => Some((false, None)),
        _ => None,
    }
}

/// The dependency mask of the accumulator after each instruction (`COL`, `ROW` bits), the
/// variables `col` and `row` being the lattice's, every other one fixed.
fn dependencies(p: &Program, col: usize, row: usize) -> Vec<u8> {
    let mut regs = vec![0u8; p.regs.max(p.needs)];
    if col < regs.len() {
        regs[col] = COL;
    }
    if row < regs.len() {
        regs[row] |= ROW;
    }
    let mut stack: Vec<u8> = Vec::with_capacity(p.stack);
    let mut acc = 0u8;
    let mut masks = Vec::with_capacity(p.code.len());
    for op in p.code.iter() {
        match *op {
            Op::PushC(_) => {
                stack.push(acc);
                acc = 0;
            }
            Op::PushR(i) | Op::PushRMulC(i, _) => {
                stack.push(acc);
                acc = regs[i as usize];
            }
            Op::Save(i) | Op::SinSaveCos(i) | Op::CosSaveSin(i) => regs[i as usize] = acc,
            Op::Add | Op::Sub | Op::Mul | Op::Div | Op::Pow | Op::Atan2 | Op::Min | Op::Max => {
                acc |= stack.pop().unwrap_or(0)
            }
            Op::AddR(i)
            | Op::SubR(i)
            | Op::RSub(i)
            | Op::MulR(i)
            | Op::DivR(i)
            | Op::RDiv(i)
            | Op::MulCAddR(_, i)
            | Op::AddRMulC(i, _) => acc |= regs[i as usize],
            Op::Out(_) => acc = stack.pop().unwrap_or(0),
            _ => {}
        }
        masks.push(acc);
    }
    masks
}

/// The plan of every instruction and the number of per-column slots it uses.
fn plan(p: &Program, col: usize, row: usize) -> (Vec<Plan>, usize) {
    let masks = dependencies(p, col, row);
    let mut cols = 0;
    let plans = p
        .code
        .iter()
        .zip(masks)
        .map(|(op, mask)| match costly(op) {
            Some(_) if mask & ROW == 0 => {
                cols += 1;
                Plan::PerColumn(cols - 1)
            }
            Some(_) if mask & COL == 0 => Plan::PerRow,
            _ => Plan::Run,
        })
        .collect();
    (plans, cols)
}

impl Program {
    /// Runs the program at every lattice point: variable `col` takes `xs[i]`, variable `row`
    /// takes `ys[j]`, the others their value in `fixed` (as long as [`Program::needs`]);
    /// outputs `outputs` values per point into `out`, row after row (`out[(j * xs.len() + i)
    /// * outputs + k]`). With a single output, the result of the program goes there.
    ///
    /// A row at a time: the accumulator, the stack slots and the registers are rows of values,
    /// each instruction runs along the whole row (see the module docs for the kept ones).
    pub(super) fn exec_grid(
        &self,
        xs: &[f64],
        ys: &[f64],
        (col, row): (usize, usize),
        fixed: &[f64],
        outputs: usize,
        out: &mut [f64],
    ) {
        let nx = xs.len();
        if nx == 0 {
            return;
        }
        let (plans, n_cols) = plan(self, col, row);
        // per kept instruction: the accumulator's row and the register's (sin_cos)
        let mut per_col = vec![0.0; 2 * n_cols * nx];
        let mut m = Machine {
            nx,
            acc: vec![0.0; nx],
            regs: vec![0.0; self.regs.max(self.needs) * nx],
            stack: vec![0.0; self.stack.max(1) * nx],
            sp: 0,
        };
        let mut rows_out = vec![0.0; outputs.max(1) * nx];
        for (j, &y) in ys.iter().enumerate() {
            for (v, &f) in fixed.iter().enumerate().take(self.needs) {
                let value = if v == col {
                    None
                } else {
                    Some(if v == row { y } else { f })
                };
                let r = &mut m.regs[v * nx..(v + 1) * nx];
                match value {
                    None => r.copy_from_slice(xs),
                    Some(value) => r.fill(value),
                }
            }
            m.sp = 0;
            for (op, plan) in self.code.iter().zip(&plans) {
                match *plan {
                    Plan::Run => m.step(op, &mut rows_out),
                    Plan::PerColumn(s) => {
                        let (kept_acc, kept_reg) =
                            per_col[2 * s * nx..2 * (s + 1) * nx].split_at_mut(nx);
                        let (pops, reg) = costly(op).unwrap_or((false, None));
                        if j == 0 {
                            m.step(op, &mut rows_out);
                            kept_acc.copy_from_slice(&m.acc);
                            if let Some(r) = reg {
                                kept_reg.copy_from_slice(m.reg(r));
                            }
                        } else {
                            if pops {
                                m.sp -= 1;
                            }
                            m.acc.copy_from_slice(kept_acc);
                            if let Some(r) = reg {
                                let r = r as usize;
                                m.regs[r * nx..(r + 1) * nx].copy_from_slice(kept_reg);
                            }
                        }
                    }
                    Plan::PerRow => m.step_once(op),
                }
            }
            let block = &mut out[j * nx * outputs..(j + 1) * nx * outputs];
            if outputs == 1 {
                block.copy_from_slice(&m.acc);
            } else {
                for (i, point) in block.chunks_exact_mut(outputs).enumerate() {
                    for (k, v) in point.iter_mut().enumerate() {
                        *v = rows_out[k * nx + i];
                    }
                }
            }
        }
    }
}

/// The scalar machine with a row of values in each slot.
struct Machine {
    nx: usize,
    acc: Vec<f64>,
    /// Register `r` is `regs[r * nx..(r + 1) * nx]`.
    regs: Vec<f64>,
    /// Stack slot `s` is `stack[s * nx..(s + 1) * nx]`.
    stack: Vec<f64>,
    sp: usize,
}

impl Machine {
    fn reg(&self, r: u32) -> &[f64] {
        let r = r as usize;
        &self.regs[r * self.nx..(r + 1) * self.nx]
    }

    /// `acc = f(acc)` along the row.
    #[inline(always)]
    fn un(&mut self, f: impl Fn(f64) -> f64) {
        for a in self.acc.iter_mut() {
            *a = f(*a);
        }
    }

    /// `acc = f(popped, acc)` along the row.
    #[inline(always)]
    fn pop_bin(&mut self, f: impl Fn(f64, f64) -> f64) {
        self.sp -= 1;
        let s = &self.stack[self.sp * self.nx..(self.sp + 1) * self.nx];
        for (a, &l) in self.acc.iter_mut().zip(s) {
            *a = f(l, *a);
        }
    }

    /// `acc = f(acc, r[i])` along the row.
    #[inline(always)]
    fn with_reg(&mut self, i: u32, f: impl Fn(f64, f64) -> f64) {
        let i = i as usize;
        let r = &self.regs[i * self.nx..(i + 1) * self.nx];
        for (a, &v) in self.acc.iter_mut().zip(r) {
            *a = f(*a, v);
        }
    }

    /// Pushes the accumulator; the new one is `f` of register `i` along the row (or `k`).
    #[inline(always)]
    fn push(&mut self, from: Option<u32>, f: impl Fn(f64) -> f64) {
        let nx = self.nx;
        self.stack[self.sp * nx..(self.sp + 1) * nx].copy_from_slice(&self.acc);
        self.sp += 1;
        match from {
            Some(i) => {
                let i = i as usize;
                let r = &self.regs[i * nx..(i + 1) * nx];
                for (a, &v) in self.acc.iter_mut().zip(r) {
                    *a = f(v);
                }
            }
            None => self.acc.fill(f(0.0)),
        }
    }

    /// `r[i] = g(acc); acc = f(acc)` along the row (a `sin_cos`).
    #[inline(always)]
    fn two(&mut self, i: u32, f: impl Fn(f64) -> (f64, f64)) {
        let i = i as usize;
        let r = &mut self.regs[i * self.nx..(i + 1) * self.nx];
        for (a, v) in self.acc.iter_mut().zip(r) {
            (*a, *v) = f(*a);
        }
    }

    /// A costly instruction whose operands are the same along the row: computed at the row's
    /// first point, its result filled in.
    fn step_once(&mut self, op: &Op) {
        let nx = self.nx;
        let a = self.acc[0];
        let (pops, reg) = costly(op).unwrap_or((false, None));
        let l = if pops {
            self.sp -= 1;
            self.stack[self.sp * nx]
        } else {
            0.0
        };
        let (v, other) = match *op {
            Op::Pow => (l.powf(a), 0.0),
            Op::Atan2 => (l.atan2(a), 0.0),
            Op::SinSaveCos(_) => a.sin_cos(),
            Op::CosSaveSin(_) => {
                let (s, c) = a.sin_cos();
                (c, s)
            }
            _ => (scalar_unary(op, a), 0.0),
        };
        self.acc.fill(v);
        if let Some(r) = reg {
            let r = r as usize;
            self.regs[r * nx..(r + 1) * nx].fill(other);
        }
    }

    /// One instruction along the row (`eval::run`'s, the same arithmetic in the same order);
    /// `Out(k)` writes row `k` of `out`.
    fn step(&mut self, op: &Op, out: &mut [f64]) {
        let nx = self.nx;
        match *op {
            Op::PushC(k) => self.push(None, |_| k),
            Op::PushR(i) => self.push(Some(i), |v| v),
            Op::PushRMulC(i, k) => self.push(Some(i), |v| k * v),
            Op::Save(i) => {
                let i = i as usize;
                self.regs[i * nx..(i + 1) * nx].copy_from_slice(&self.acc);
            }
            Op::Add => self.pop_bin(|l, a| a + l),
            Op::Sub => self.pop_bin(|l, a| l - a),
            Op::Mul => self.pop_bin(|l, a| a * l),
            Op::Div => self.pop_bin(|l, a| l / a),
            Op::Pow => self.pop_bin(f64::powf),
            Op::Atan2 => self.pop_bin(f64::atan2),
            Op::Min => self.pop_bin(f64::min),
            Op::Max => self.pop_bin(f64::max),
            Op::AddR(i) => self.with_reg(i, |a, r| a + r),
            Op::SubR(i) => self.with_reg(i, |a, r| a - r),
            Op::RSub(i) => self.with_reg(i, |a, r| r - a),
            Op::MulR(i) => self.with_reg(i, |a, r| a * r),
            Op::DivR(i) => self.with_reg(i, |a, r| a / r),
            Op::RDiv(i) => self.with_reg(i, |a, r| r / a),
            Op::MulCAddR(k, i) => self.with_reg(i, |a, r| a * k + r),
            Op::AddRMulC(i, k) => self.with_reg(i, |a, r| a + k * r),
            Op::SinSaveCos(i) => self.two(i, |a| a.sin_cos()),
            Op::CosSaveSin(i) => self.two(i, |a| {
                let (s, c) = a.sin_cos();
                (c, s)
            }),
            Op::Out(k) => {
                let k = k as usize;
                out[k * nx..(k + 1) * nx].copy_from_slice(&self.acc);
                self.sp -= 1;
                self.acc
                    .copy_from_slice(&self.stack[self.sp * nx..(self.sp + 1) * nx]);
            }
            Op::AddC(k) => self.un(|a| a + k),
            Op::MulC(k) => self.un(|a| a * k),
            Op::CSub(k) => self.un(|a| k - a),
            Op::DivC(k) => self.un(|a| a / k),
            Op::CDiv(k) => self.un(|a| k / a),
            Op::Neg => self.un(|a| -a),
            Op::Square => self.un(|a| a * a),
            Op::Cube => self.un(|a| a * a * a),
            Op::Abs => self.un(f64::abs),
            Op::Sign => self.un(sign),
            Op::Step => self.un(step),
            _ => self.un(|a| scalar_unary(op, a)),
        }
    }
}

/// The functions of one operand (and powers with a constant) of the scalar machine.
#[inline(always)]
fn scalar_unary(op: &Op, a: f64) -> f64 {
    match *op {
        Op::PowC(k) => a.powf(k),
        Op::CPow(k) => k.powf(a),
        Op::PowI(n) => a.powi(n),
        Op::Sin => a.sin(),
        Op::Cos => a.cos(),
        Op::Tan => a.tan(),
        Op::Asin => a.asin(),
        Op::Acos => a.acos(),
        Op::Atan => a.atan(),
        Op::Sinh => a.sinh(),
        Op::Cosh => a.cosh(),
        Op::Tanh => a.tanh(),
        Op::Exp => a.exp(),
        Op::Ln => a.ln(),
        Op::Log10 => a.log10(),
        Op::Sqrt => a.sqrt(),
        Op::Abs => a.abs(),
        Op::Sign => sign(a),
        Op::Step => step(a),
        Op::AddC(k) => a + k,
        Op::MulC(k) => a * k,
        Op::CSub(k) => k - a,
        Op::DivC(k) => a / k,
        Op::CDiv(k) => k / a,
        Op::Neg => -a,
        Op::Square => a * a,
        Op::Cube => a * a * a,
        _ => unreachable!("not an instruction of one operand: {op:?}"),
    }
}

#[cfg(test)]
mod tests {
    use crate::math::expr::{Expr, ExprSet};
    use crate::math::rng::SplitMix64;

    /// Every lattice point of [`ExprSet::eval_grid`] is bit for bit [`ExprSet::eval_into`] at
    /// that point, for expressions using every kind of instruction, functions of the column
    /// variable alone, of the row variable alone, of both and of neither, with one output and
    /// with several, and with the lattice's variables in either order.
    #[test]
    fn grid_is_the_scalar_evaluator_bit_for_bit() {
        let sources = [
            "0.5*sin(x + 1.3*t) + 0.2*sin(2*x + 0.9*t) + 0.3*cos(y + 1.1*t) + 0.12*cos(y + 2.3*t)",
            "exp(-(x^2+y^2)/8)*cos(sqrt(x^2+y^2)) - x^3 + y^-2 + 2^x + x^y + sin(t)",
            "atan2(y, x) + min(x, y) * max(x, t) + abs(x - y) + tanh(x) + ln(1 + x^2) / (3 - t)",
            "sin(x)*cos(x) + tan(y/4) + asin(x/9) + acos(y/9) + atan(t) + sinh(x/3) + cosh(y/3) + log10(2 + y^2)",
            "sin(x)+sin(2*x)+sin(3*x)+cos(y)+cos(2*y)+sin(x*y)*cos(x*y) + x^1.5 + 1.5^y + abs(x) * abs(y - 1) + max(x, 2*y)",
        ];
        let mut rng = SplitMix64::new(17);
        for src in sources {
            let e = Expr::parse(src, &["x", "y", "t"]).unwrap();
            for set in [
                ExprSet::with_derivatives(&e, &[0, 1]),
                ExprSet::new(std::slice::from_ref(&e)),
            ] {
                let n = set.len();
                let xs: Vec<f64> = (0..13).map(|_| rng.range(-8.0, 8.0)).collect();
                let ys: Vec<f64> = (0..7).map(|_| rng.range(-8.0, 8.0)).collect();
                let t = rng.range(-3.0, 3.0);
                let mut grid = vec![0.0; xs.len() * ys.len() * n];
                set.eval_grid(&xs, &ys, &[0.0, 0.0, t], &mut grid);
                // the same lattice with y along the columns
                let mut swapped = vec![0.0; xs.len() * ys.len() * n];
                set.eval_grid_vars(&ys, &xs, (1, 0), &[0.0, 0.0, t], &mut swapped);
                for (j, &y) in ys.iter().enumerate() {
                    for (i, &x) in xs.iter().enumerate() {
                        let mut one = vec![0.0; n];
                        set.eval_into(&[x, y, t], &mut one);
                        for k in 0..n {
                            let got = grid[(j * xs.len() + i) * n + k];
                            assert_eq!(
                                got.to_bits(),
                                one[k].to_bits(),
                                "{src}: {got} vs {}",
                                one[k]
                            );
                            let sw = swapped[(i * ys.len() + j) * n + k];
                            assert_eq!(sw.to_bits(), one[k].to_bits(), "{src} swapped");
                        }
                    }
                }
            }
        }
    }
}
