//! Root polishing (module doc of [`super`], "Root polishing"): guarded Newton steps on the
//! original coefficients with compensated Horner residuals, on an exactly rescaled copy near
//! overflow or underflow.

use super::exact::{HornerEval, exp2i, horner_comp, horner_comp_first, ldexp};
use super::{
    EPS, EVAL_SAFE_MAX, EVAL_SAFE_MIN, HORNER_ERR_REL, POLISH_MAX_ITERS, POLISH_MAX_REL_MOVE,
    POLISH_SKIP_REL_ERR,
};

/// Guarded Newton polish of the root estimate `x0` of `Σ cᵢ x^(N−1−i)` (module docs).
#[inline(always)]
pub(super) fn polish<const F: bool, const N: usize>(c: &[f64; N], x0: f64) -> f64 {
    let ev = horner_comp_first::<F, N>(c, x0);
    if !((EVAL_SAFE_MIN..=EVAL_SAFE_MAX).contains(&ev.pa) && ev.p.is_finite() && ev.dp.is_finite())
    {
        return polish_rescaled::<F, N>(c, x0);
    }
    polish_core::<F, N>(c, x0, ev)
}

/// Polish in safe range; `ev` is the evaluation at `x0` ([`horner_comp_first`]).
#[inline(always)]
fn polish_core<const F: bool, const N: usize>(c: &[f64; N], x0: f64, ev: HornerEval) -> f64 {
    let HornerEval { p, err, dp, pa } = ev;
    // A plain-Horner value of exactly 0 is not conclusive (it may be rounding noise), so only
    // the forward-error estimate decides.
    if dp == 0.0 {
        return x0;
    }
    // forward-error estimate (|p| + γ·Σ|cᵢ||x|ⁱ)/|p'| ≤ POLISH_SKIP_REL_ERR·|x|, cross-multiplied
    if p.abs() + HORNER_ERR_REL * pa <= POLISH_SKIP_REL_ERR * x0.abs() * dp.abs() {
        return x0;
    }
    let cap = POLISH_MAX_REL_MOVE * x0.abs();
    let (mut pv, mut dv) = (p + err, dp);
    let mut x = x0;
    for _ in 0..POLISH_MAX_ITERS {
        if pv == 0.0 || dv == 0.0 {
            break;
        }
        let step = pv / dv;
        if !(step.abs() > 0.5 * EPS * x.abs()) {
            break; // below half an ulp: converged
        }
        let xn = x - step;
        if !((xn - x0).abs() <= cap) {
            break;
        }
        let (pn, dn) = horner_comp::<F, N>(c, xn);
        if !(pn.abs() < pv.abs()) {
            break;
        }
        x = xn;
        pv = pn;
        dv = dn;
    }
    x
}

/// Polish on an exactly rescaled copy `q(y) = 2^(−n)·p(2^m y)` (terms that underflow are below
/// 2⁻¹⁰⁷⁴ of the largest and do not matter).
#[cold]
#[inline(never)]
fn polish_rescaled<const F: bool, const N: usize>(c: &[f64; N], x0: f64) -> f64 {
    if F {
        // SAFETY: `F` is only instantiated after `has_fma()` returned true.
        #[cfg(target_arch = "x86_64")]
        return unsafe { polish_rescaled_fma::<N>(c, x0) };
    }
    polish_rescaled_impl::<false, N>(c, x0)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "fma")]
fn polish_rescaled_fma<const N: usize>(c: &[f64; N], x0: f64) -> f64 {
    polish_rescaled_impl::<true, N>(c, x0)
}

#[inline(always)]
fn polish_rescaled_impl<const F: bool, const N: usize>(c: &[f64; N], x0: f64) -> f64 {
    if !x0.is_finite() {
        return x0;
    }
    let m = if x0 == 0.0 { 0 } else { exp2i(x0) };
    let deg = N as i32 - 1;
    // exponent of each term cᵢ·2^(m·powᵢ), powᵢ = deg − i
    let mut n = i32::MIN;
    for (i, &ci) in c.iter().enumerate() {
        if ci != 0.0 {
            n = n.max(exp2i(ci) + m * (deg - i as i32));
        }
    }
    if n == i32::MIN {
        return x0;
    }
    let mut q = [0.0; N];
    for (i, &ci) in c.iter().enumerate() {
        q[i] = ldexp(ci, m * (deg - i as i32) - n);
    }
    let y0 = ldexp(x0, -m);
    let ev = horner_comp_first::<F, N>(&q, y0);
    if !(ev.p.is_finite() && ev.dp.is_finite() && ev.pa.is_finite()) {
        return x0;
    }
    ldexp(polish_core::<F, N>(&q, y0, ev), m)
}
