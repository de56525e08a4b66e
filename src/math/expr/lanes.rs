//! The evaluator on [`LANES`] points at once: the same bytecode as [`super::eval`], each
//! instruction applied to a group of values (one per point), so the dispatch of an instruction
//! is paid once per group and the arithmetic runs as SIMD where the compiler can.
//!
//! Two flavours of `sin` and `cos` (the only functions a graph's height and gradient need in
//! bulk): [`Libm`] calls the platform's `sin_cos` lane by lane, so every lane is bit for bit the
//! scalar [`super::ExprSet::eval_into`]; [`Poly`] evaluates them for all lanes together with
//! the fdlibm (musl) kernels after a Cody-Waite reduction by `pi/2` (within one unit in the last
//! place of the true value on `|x| < 2^19 pi/2`; other lanes and non-finite ones take libm). Every
//! other function goes lane by lane through the scalar one.

use super::eval::{INLINE, Op, Program, SMALL};
use super::tree::{sign, step};

/// Points per group.
pub const LANES: usize = 8;

/// One value per point of a group.
pub type Lanes = [f64; LANES];

/// How a group's `sin` and `cos` are computed.
pub(super) trait SinCos {
    /// `(sin x, cos x)` of each lane.
    fn sin_cos(x: Lanes) -> (Lanes, Lanes);
}

/// The platform's `sin_cos`, lane by lane (bit for bit the scalar evaluator).
pub(super) struct Libm;

impl SinCos for Libm {
    #[inline(always)]
    fn sin_cos(x: Lanes) -> (Lanes, Lanes) {
        let mut s = [0.0; LANES];
        let mut c = [0.0; LANES];
        for k in 0..LANES {
            (s[k], c[k]) = x[k].sin_cos();
        }
        (s, c)
    }
}

/// All lanes together by polynomials (see the module docs).
pub(super) struct Poly;

impl SinCos for Poly {
    #[inline(always)]
    fn sin_cos(x: Lanes) -> (Lanes, Lanes) {
        sin_cos_poly(x)
    }
}

/// Largest `|x|` the Cody-Waite reduction of [`sin_cos_poly`] takes (`2^19 pi/2`): the multiple
/// of `pi/2` times the first 33 bits of `pi/2` is exact below it.
const POLY_LIMIT: f64 = 823_549.6;

/// `sin` and `cos` of a group of values together (fdlibm's `__rem_pio2` medium case with both
/// correction rounds, and musl's `__sin` / `__cos` kernels), libm for lanes beyond
/// [`POLY_LIMIT`] or not finite.
#[inline(always)]
pub(super) fn sin_cos_poly(x: Lanes) -> (Lanes, Lanes) {
    const INV_PIO2: f64 = f64::from_bits(0x3fe45f306dc9c883); // 6.36619772367581382433e-1
    const PIO2_1: f64 = f64::from_bits(0x3ff921fb54400000); // 1.57079632673412561417e0
    const PIO2_2: f64 = f64::from_bits(0x3dd0b4611a600000); // 6.07710050630396597660e-11
    const PIO2_2T: f64 = f64::from_bits(0x3ba3198a2e037073); // 2.02226624879595063154e-21
    // 1.5 * 2^52: adding it rounds to an integer (ties to even), kept in the low mantissa bits
    const ROUND: f64 = 6_755_399_441_055_744.0;
    const S1: f64 = f64::from_bits(0xbfc5555555555549); // -1.66666666666666324348e-1
    const S2: f64 = f64::from_bits(0x3f8111111110f8a6); // 8.33333333332248946124e-3
    const S3: f64 = f64::from_bits(0xbf2a01a019c161d5); // -1.98412698298579493134e-4
    const S4: f64 = f64::from_bits(0x3ec71de357b1fe7d); // 2.75573137070700676789e-6
    const S5: f64 = f64::from_bits(0xbe5ae5e68a2b9ceb); // -2.50507602534068634195e-8
    const S6: f64 = f64::from_bits(0x3de5d93a5acfd57c); // 1.58969099521155010221e-10
    const C1: f64 = f64::from_bits(0x3fa555555555554c); // 4.16666666666666019037e-2
    const C2: f64 = f64::from_bits(0xbf56c16c16c15177); // -1.38888888888741095749e-3
    const C3: f64 = f64::from_bits(0x3efa01a019cb1590); // 2.48015872894767294178e-5
    const C4: f64 = f64::from_bits(0xbe927e4f809c52ad); // -2.75573143513906633035e-7
    const C5: f64 = f64::from_bits(0x3e21ee9ebdb4b1c4); // 2.08757232129817482790e-9
    const C6: f64 = f64::from_bits(0xbda8fae9be8838d4); // -1.13596475577881948265e-11
    let mut s = [0.0; LANES];
    let mut c = [0.0; LANES];
    let mut wide = false;
    for k in 0..LANES {
        let xk = x[k];
        wide |= !(xk.abs() <= POLY_LIMIT);
        let shifted = xk * INV_PIO2 + ROUND;
        let q = shifted.to_bits();
        let n = shifted - ROUND;
        // x - n pi/2 as y0 + y1, to about 118 bits
        let t = xk - n * PIO2_1;
        let w = n * PIO2_2;
        let r = t - w;
        let w = n * PIO2_2T - ((t - r) - w);
        let y0 = r - w;
        let y1 = (r - y0) - w;
        // the kernels on [-pi/4, pi/4]
        let z = y0 * y0;
        let v = z * y0;
        let rs = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
        let sin = y0 - ((z * (0.5 * y1 - v * rs) - y1) - v * S1);
        let w4 = z * z;
        let rc = z * (C1 + z * (C2 + z * C3)) + w4 * w4 * (C4 + z * (C5 + z * C6));
        let hz = 0.5 * z;
        let one = 1.0 - hz;
        let cos = one + (((1.0 - one) - hz) + (z * rc - y0 * y1));
        // quadrant: swap on odd, sign of sin on 2 and 3, of cos on 1 and 2
        let (a, b) = if q & 1 == 0 { (sin, cos) } else { (cos, sin) };
        let sa = f64::from_bits(((q >> 1) & 1) << 63);
        let sb = f64::from_bits((((q + 1) >> 1) & 1) << 63);
        s[k] = f64::from_bits(a.to_bits() ^ sa.to_bits());
        c[k] = f64::from_bits(b.to_bits() ^ sb.to_bits());
    }
    if wide {
        for k in 0..LANES {
            if !(x[k].abs() <= POLY_LIMIT) {
                (s[k], c[k]) = x[k].sin_cos();
            }
        }
    }
    (s, c)
}

/// Registers and the operand stack of one run, as groups.
trait Slots {
    fn get(&self, i: usize) -> Lanes;
    fn set(&mut self, i: usize, value: Lanes);
}

impl<const N: usize> Slots for [Lanes; N] {
    #[inline(always)]
    fn get(&self, i: usize) -> Lanes {
        const { assert!(N.is_power_of_two()) };
        self[i & (N - 1)]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, value: Lanes) {
        const { assert!(N.is_power_of_two()) };
        self[i & (N - 1)] = value;
    }
}

impl Slots for [Lanes] {
    #[inline(always)]
    fn get(&self, i: usize) -> Lanes {
        self[i]
    }
    #[inline(always)]
    fn set(&mut self, i: usize, value: Lanes) {
        self[i] = value;
    }
}

impl Program {
    /// [`Program::exec`] on groups: `values[i]` holds variable `i` of each lane; output `k` goes
    /// to `out[k]`. `values.len() >= self.needs` and `out` long enough must hold (callers check).
    #[inline(always)]
    pub(super) fn exec_lanes<T: SinCos>(&self, values: &[Lanes], out: &mut [Lanes]) -> Lanes {
        let n = self.needs;
        if self.stack <= SMALL && self.regs <= SMALL {
            let mut regs = [[0.0; LANES]; SMALL];
            let mut stack = [[0.0; LANES]; SMALL];
            regs[..n].copy_from_slice(&values[..n]);
            run::<T, _>(&self.code, &mut regs, &mut stack, out)
        } else if self.stack <= 2 * SMALL && self.regs <= 2 * SMALL {
            let mut regs = [[0.0; LANES]; 2 * SMALL];
            let mut stack = [[0.0; LANES]; 2 * SMALL];
            regs[..n].copy_from_slice(&values[..n]);
            run::<T, _>(&self.code, &mut regs, &mut stack, out)
        } else if self.stack <= INLINE && self.regs <= INLINE {
            let mut regs = [[0.0; LANES]; INLINE];
            let mut stack = [[0.0; LANES]; INLINE];
            regs[..n].copy_from_slice(&values[..n]);
            run::<T, _>(&self.code, &mut regs, &mut stack, out)
        } else {
            let mut regs = vec![[0.0; LANES]; self.regs.max(n)];
            let mut stack = vec![[0.0; LANES]; self.stack];
            regs[..n].copy_from_slice(&values[..n]);
            run::<T, [Lanes]>(&self.code, &mut regs[..], &mut stack[..], out)
        }
    }
}

/// Each lane of `a` and `b` through `f`.
#[inline(always)]
fn zip(a: Lanes, b: Lanes, f: impl Fn(f64, f64) -> f64) -> Lanes {
    let mut o = [0.0; LANES];
    for k in 0..LANES {
        o[k] = f(a[k], b[k]);
    }
    o
}

/// Each lane of `a` through `f`.
#[inline(always)]
fn map(a: Lanes, f: impl Fn(f64) -> f64) -> Lanes {
    let mut o = [0.0; LANES];
    for k in 0..LANES {
        o[k] = f(a[k]);
    }
    o
}

/// The group version of `eval::run`: every instruction does to each lane what the scalar
/// machine does to its one value, in the same order, so each lane's arithmetic is the scalar's.
#[inline(always)]
fn run<T: SinCos, S: Slots + ?Sized>(
    code: &[Op],
    r: &mut S,
    stack: &mut S,
    out: &mut [Lanes],
) -> Lanes {
    let mut acc = [0.0_f64; LANES];
    let mut sp = 0_usize;
    macro_rules! pop {
        () => {{
            sp -= 1;
            stack.get(sp)
        }};
    }
    macro_rules! push {
        ($v:expr) => {{
            stack.set(sp, acc);
            sp += 1;
            acc = $v;
        }};
    }
    for op in code {
        match *op {
            Op::PushC(k) => push!([k; LANES]),
            Op::PushR(i) => push!(r.get(i as usize)),
            Op::PushRMulC(i, k) => push!(map(r.get(i as usize), |v| k * v)),
            Op::Save(i) => r.set(i as usize, acc),
            Op::Add => acc = zip(acc, pop!(), |a, b| a + b),
            Op::Sub => acc = zip(pop!(), acc, |a, b| a - b),
            Op::Mul => acc = zip(acc, pop!(), |a, b| a * b),
            Op::Div => acc = zip(pop!(), acc, |a, b| a / b),
            Op::Pow => acc = zip(pop!(), acc, f64::powf),
            Op::AddC(k) => acc = map(acc, |a| a + k),
            Op::MulC(k) => acc = map(acc, |a| a * k),
            Op::CSub(k) => acc = map(acc, |a| k - a),
            Op::DivC(k) => acc = map(acc, |a| a / k),
            Op::CDiv(k) => acc = map(acc, |a| k / a),
            Op::PowC(k) => acc = map(acc, |a| a.powf(k)),
            Op::CPow(k) => acc = map(acc, |a| k.powf(a)),
            Op::AddR(i) => acc = zip(acc, r.get(i as usize), |a, b| a + b),
            Op::SubR(i) => acc = zip(acc, r.get(i as usize), |a, b| a - b),
            Op::RSub(i) => acc = zip(r.get(i as usize), acc, |a, b| a - b),
            Op::MulR(i) => acc = zip(acc, r.get(i as usize), |a, b| a * b),
            Op::DivR(i) => acc = zip(acc, r.get(i as usize), |a, b| a / b),
            Op::RDiv(i) => acc = zip(r.get(i as usize), acc, |a, b| a / b),
            Op::MulCAddR(k, i) => acc = zip(acc, r.get(i as usize), |a, b| a * k + b),
            Op::AddRMulC(i, k) => acc = zip(acc, r.get(i as usize), |a, b| a + k * b),
            Op::Neg => acc = map(acc, |a| -a),
            Op::Square => acc = map(acc, |a| a * a),
            Op::Cube => acc = map(acc, |a| a * a * a),
            Op::PowI(n) => acc = map(acc, |a| a.powi(n)),
            Op::Sin => acc = T::sin_cos(acc).0,
            Op::Cos => acc = T::sin_cos(acc).1,
            Op::SinSaveCos(i) => {
                let (sin, cos) = T::sin_cos(acc);
                r.set(i as usize, cos);
                acc = sin;
            }
            Op::CosSaveSin(i) => {
                let (sin, cos) = T::sin_cos(acc);
                r.set(i as usize, sin);
                acc = cos;
            }
            Op::Tan => acc = map(acc, f64::tan),
            Op::Asin => acc = map(acc, f64::asin),
            Op::Acos => acc = map(acc, f64::acos),
            Op::Atan => acc = map(acc, f64::atan),
            Op::Sinh => acc = map(acc, f64::sinh),
            Op::Cosh => acc = map(acc, f64::cosh),
            Op::Tanh => acc = map(acc, f64::tanh),
            Op::Exp => acc = map(acc, f64::exp),
            Op::Ln => acc = map(acc, f64::ln),
            Op::Log10 => acc = map(acc, f64::log10),
            Op::Sqrt => acc = map(acc, f64::sqrt),
            Op::Abs => acc = map(acc, f64::abs),
            Op::Sign => acc = map(acc, sign),
            Op::Step => acc = map(acc, step),
            Op::Atan2 => acc = zip(pop!(), acc, f64::atan2),
            Op::Min => acc = zip(pop!(), acc, f64::min),
            Op::Max => acc = zip(pop!(), acc, f64::max),
            Op::Out(k) => {
                out[k as usize] = acc;
                acc = pop!();
            }
        }
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::expr::{Expr, ExprSet};
    use crate::math::rng::SplitMix64;

    /// Every lane of [`ExprSet::eval_lanes`] is bit for bit [`ExprSet::eval_into`] at that
    /// point, for expressions that use every kind of instruction (register and constant
    /// operands, powers, functions of one and two arguments, shared subexpressions, and more
    /// registers than fit the small buffers).
    #[test]
    fn lanes_are_the_scalar_evaluator_bit_for_bit() {
        let sources = [
            "0.5*sin(x + 1.3*t) + 0.2*sin(2*x + 0.9*t) + 0.3*cos(y + 1.1*t) + 0.12*cos(y + 2.3*t)",
            "exp(-(x^2+y^2)/8)*cos(sqrt(x^2+y^2)) - x^3 + y^-2 + 2^x + x^y",
            "atan2(y, x) + min(x, y) * max(x, t) + abs(x - y) + tanh(x) + ln(1 + x^2) / (3 - t)",
            "sin(x)*cos(x) + tan(y/4) + asin(x/9) + acos(y/9) + atan(t) + sinh(x/3) + cosh(y/3) + log10(2 + y^2)",
            "sin(x)+sin(2*x)+sin(3*x)+sin(4*x)+sin(5*x)+cos(y)+cos(2*y)+cos(3*y)+cos(4*y)+cos(5*y)+sin(x*y)*cos(x*y)",
        ];
        let mut rng = SplitMix64::new(41);
        for src in sources {
            let e = Expr::parse(src, &["x", "y", "t"]).unwrap();
            let set = ExprSet::with_derivatives(&e, &[0, 1]);
            for _ in 0..200 {
                let mut values = [[0.0; LANES]; 3];
                for v in values.iter_mut() {
                    *v = std::array::from_fn(|_| rng.range(-8.0, 8.0));
                }
                let mut out = [[0.0; LANES]; 3];
                set.eval_lanes(&values, &mut out);
                for k in 0..LANES {
                    let mut one = [0.0; 3];
                    set.eval_into(&[values[0][k], values[1][k], values[2][k]], &mut one);
                    for j in 0..3 {
                        assert_eq!(
                            out[j][k].to_bits(),
                            one[j].to_bits(),
                            "{src}: output {j} at lane {k}: {} vs {}",
                            out[j][k],
                            one[j]
                        );
                    }
                }
            }
        }
    }

    /// The fast evaluator gives the same bits whichever build runs it (AVX2 or the baseline),
    /// and each lane is within a few units in the last place of the scalar evaluator.
    #[test]
    fn fast_lanes_are_the_same_on_every_build_and_near_the_scalar() {
        let e = Expr::parse(
            "0.5*sin(x + 1.3*t) + 0.2*sin(2*x + 0.9*t) + 0.3*cos(y + 1.1*t) + 0.12*cos(y + 2.3*t)",
            &["x", "y", "t"],
        )
        .unwrap();
        let set = ExprSet::with_derivatives(&e, &[0, 1]);
        let mut rng = SplitMix64::new(3);
        for _ in 0..2000 {
            let mut values = [[0.0; LANES]; 3];
            for v in values.iter_mut() {
                *v = std::array::from_fn(|_| rng.range(-10.0, 10.0));
            }
            let (mut fast, mut base, mut exact) =
                ([[0.0; LANES]; 3], [[0.0; LANES]; 3], [[0.0; LANES]; 3]);
            set.eval_lanes_fast(&values, &mut fast);
            set.eval_lanes_fast_baseline(&values, &mut base);
            set.eval_lanes(&values, &mut exact);
            for j in 0..3 {
                for k in 0..LANES {
                    assert_eq!(fast[j][k].to_bits(), base[j][k].to_bits());
                    assert!(
                        (fast[j][k] - exact[j][k]).abs() <= 1e-15,
                        "{} vs {}",
                        fast[j][k],
                        exact[j][k]
                    );
                }
            }
        }
    }

    /// The polynomial `sin` and `cos` are within one unit in the last place of libm's (both are
    /// within about half a unit of the truth) over small, medium and large arguments, exact at
    /// zero, and libm's beyond the reduction's range and for non-finite lanes.
    #[test]
    fn polynomial_sin_cos_match_libm_to_an_ulp() {
        let ulp = |v: f64| f64::EPSILON * v.abs().max(f64::MIN_POSITIVE);
        let mut rng = SplitMix64::new(7);
        let mut worst = 0.0_f64;
        for scale in [1e-6, 1.0, 10.0, 1e3, 8e5] {
            for _ in 0..20_000 {
                let x: Lanes = std::array::from_fn(|_| rng.range(-scale, scale));
                let (s, c) = sin_cos_poly(x);
                for k in 0..LANES {
                    let (ls, lc) = x[k].sin_cos();
                    worst = worst.max((s[k] - ls).abs() / ulp(ls));
                    worst = worst.max((c[k] - lc).abs() / ulp(lc));
                }
            }
        }
        assert!(worst <= 1.0, "worst difference {worst} ulp");
        // near multiples of pi/2, where the reduction cancels
        for m in 1..2000 {
            let x = m as f64 * std::f64::consts::FRAC_PI_2;
            let near: Lanes = std::array::from_fn(|k| match k % 4 {
                0 => x,
                1 => -x,
                2 => x + 1e-9,
                _ => x.next_up(),
            });
            let (s, c) = sin_cos_poly(near);
            for (k, xk) in near.into_iter().enumerate() {
                let (ls, lc) = xk.sin_cos();
                assert!((s[k] - ls).abs() <= ulp(ls), "sin {xk}: {} vs {ls}", s[k]);
                assert!((c[k] - lc).abs() <= ulp(lc), "cos {xk}: {} vs {lc}", c[k]);
            }
        }
        let mut special = [0.0; LANES];
        special[..4].copy_from_slice(&[0.0, -0.0, f64::NAN, 1e300]);
        let (s, c) = sin_cos_poly(special);
        assert_eq!((s[0].to_bits(), c[0]), (0.0_f64.to_bits(), 1.0));
        assert_eq!((s[1].to_bits(), c[1]), ((-0.0_f64).to_bits(), 1.0));
        assert!(s[2].is_nan() && c[2].is_nan());
        assert_eq!((s[3], c[3]), 1e300_f64.sin_cos());
        let (s, _) = sin_cos_poly([f64::INFINITY; LANES]);
        assert!(s.iter().all(|v| v.is_nan()));
    }
}
