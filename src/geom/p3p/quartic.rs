//! The comparison solver, [`solve_quartic`]: the thesis's route by Grunert's elimination to a
//! quartic in the depth ratio `u = y/x`, then back-substitution, and the shared polish and
//! acceptance (the math is in the parent module's docs).

// `!(x > y)` is used on purpose: it is true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::DVec3;

use super::problem::{Problem, amax3};
use super::{DOUBLE_ROOT_REL, NEG_DEPTH_REL, P3pSolutions};
use crate::geom::poly;

/// Product of polynomials (ascending coefficients) of degrees < N and < M into degree < N+M−1.
#[inline(always)]
fn pmul<const N: usize, const M: usize, const K: usize>(p: [f64; N], q: [f64; M]) -> [f64; K] {
    let mut r = [0.0; K];
    for i in 0..N {
        for j in 0..M {
            r[i + j] += p[i] * q[j];
        }
    }
    r
}

/// Horner evaluation, ascending coefficients.
#[inline(always)]
fn peval<const N: usize>(p: [f64; N], u: f64) -> f64 {
    let mut acc = 0.0;
    for i in (0..N).rev() {
        acc = acc * u + p[i];
    }
    acc
}

/// All solutions with positive depths by the thesis's route: elimination to a quartic in the
/// depth ratio `u = y/x` (Grunert), solved with [`crate::geom::poly::solve_quartic`], then
/// back-substitution, polish and acceptance as in
/// [`solve_lambda_twist`](super::solve_lambda_twist) (module docs).
/// For comparison; less robust near degenerate configurations.
pub fn solve_quartic(a: DVec3, b: DVec3, c: DVec3, ab: f64, bc: f64, ca: f64) -> P3pSolutions {
    let mut out = P3pSolutions::default();
    let Some(pb) = Problem::new(a, b, c, ab, bc, ca) else {
        return out;
    };
    let [s0, s1, s2] = pb.s;
    // the cosines a·b, b·c, c·a
    let [c0, c1, c2] = [1.0 - pb.k[0], 1.0 - pb.k[1], 1.0 - pb.k[2]];
    // P(v) = s0 v² + p1 v + p0(u),  R(v) = s0 v² + r1(u) v + r0(u).
    let p1 = -2.0 * s0 * c2;
    let p0 = [s0 - s2, 2.0 * s2 * c0, -s2];
    let r1 = [0.0, -2.0 * s0 * c1];
    let r0 = [-s1, 2.0 * s1 * c0, s0 - s1];
    let d0 = [r0[0] - p0[0], r0[1] - p0[1], r0[2] - p0[2]]; // r0 − p0
    let d1 = [r1[0] - p1, r1[1]]; // r1 − p1
    // e = p1 r0 − p0 r1  (degree 3)
    let p0r1: [f64; 4] = pmul(p0, r1);
    let e = [
        p1 * r0[0] - p0r1[0],
        p1 * r0[1] - p0r1[1],
        p1 * r0[2] - p0r1[2],
        -p0r1[3],
    ];
    let d0sq: [f64; 5] = pmul(d0, d0);
    let d1e: [f64; 5] = pmul(d1, e);
    let mut q = [0.0; 5];
    for t in 0..5 {
        q[t] = s0 * d0sq[t] - d1e[t];
    }
    let roots = poly::solve_quartic(q[4], q[3], q[2], q[1], q[0]);
    for &u in roots.iter() {
        if !(u > 0.0) {
            continue;
        }
        let den = (u - 1.0) * (u - 1.0) + 2.0 * pb.k[0] * u;
        let x2 = s0 / den;
        if !(x2 > 0.0 && x2.is_finite()) {
            continue;
        }
        let x = x2.sqrt();
        // (p1 − r1) v = r0 − p0  ⇒  v = d0(u) / (−d1(u)).
        let lin = -peval(d1, u);
        let num = peval(d0, u);
        let lin_scale = p1.abs() + (2.0 * s0 * c1 * u).abs();
        if lin.abs() > DOUBLE_ROOT_REL * lin_scale {
            let v = num / lin;
            accept_scaled(&pb, x, u, v, &mut out);
        } else {
            // P − R gives no v: take both roots of P(v) = 0.
            let pv = poly::solve_quadratic(s0, p1, peval(p0, u));
            for &v in pv.iter() {
                accept_scaled(&pb, x, u, v, &mut out);
            }
        }
    }
    pb.finish(&mut out);
    out
}

/// The candidate `(x, u x, v x)`: dropped if not finite or if `z` is below
/// `−`[`NEG_DEPTH_REL`]` · max`, else polished and accepted.
#[inline(always)]
fn accept_scaled(pb: &Problem, x: f64, u: f64, v: f64, out: &mut P3pSolutions) {
    let l = [x, u * x, v * x];
    let m = amax3(l[0], l[1], l[2]);
    if !(m + l[0] + l[1] + l[2]).is_finite() || l[2] < -NEG_DEPTH_REL * m {
        return;
    }
    if let Some((l, r)) = pb.polish_accept(l, pb.f(&l)) {
        out.insert(l, r);
    }
}
