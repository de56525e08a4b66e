//! Stress and acceptance tests for `geom::poly` (issue: robust quartic solver).
//!
//! Reference machinery lives in this file: a double-double type (`Dd`, ~106-bit significand)
//! and an independent real-root finder for quartics with `f64` coefficients (critical points
//! isolate monotone pieces; every sign decision and every root is computed in double-double).
//!
//! **Fair "missed root" criterion.** Our coefficients are exact `f64` data, but no `f64`
//! algorithm can decide the existence of a pair of real roots whose separating extremum is
//! within rounding of zero: a relative perturbation of the coefficients of a few ε turns such
//! a pair into a complex pair (or back). A reference root is therefore *fragile* when the
//! polynomial at a finite end of its monotone bracket (a critical point `c` of `p`) satisfies
//! `|p(c)| ≤ FRAGILE_KAPPA·ε·Σ|cᵢ||c|ⁱ`, i.e. a coefficient perturbation of relative size
//! `FRAGILE_KAPPA·ε` (componentwise backward error) can remove the root. Fragile roots may be
//! missed; robust ones may not. Symmetrically, a reported root with no reference partner is
//! allowed only if it is a *pseudo-root* at the same level, `|p(x)| ≤ FRAGILE_KAPPA·ε·Σ|cᵢ||x|ⁱ`
//! (evaluated in double-double).

// `!(x < y)` is used on purpose: NaN must count as a failure.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

// The random-coefficient set and its generator, shared with `benches/quartic.rs`; with it the
// harness's draws (tests/common/draw.rs, loaded once, through it).
#[path = "../benches/sets.rs"]
mod sets;

use sets::draw::{SplitMix64, log_uniform};
use sets::{RANDOM_SET_SEED, random_coeff_quartic};
use slidecast::geom::poly::*;

const EPS: f64 = f64::EPSILON;
/// Componentwise backward-error level (in units of ε) below which a real root pair is
/// numerically indistinguishable from a complex pair (see module docs).
const FRAGILE_KAPPA: f64 = 64.0;
/// A root is "accurate" when its relative error is below this (issue acceptance criterion).
const ACCURATE_REL: f64 = 1e-12;
/// At most this fraction of roots may be less accurate than `ACCURATE_REL`.
const MAX_INACCURATE_FRACTION: f64 = 1e-5;

// =============================================================================================
// Double-double arithmetic
// =============================================================================================

#[derive(Clone, Copy, Debug, PartialEq)]
struct Dd {
    hi: f64,
    lo: f64,
}

fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}
fn quick_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    (s, b - (s - a))
}
fn split(a: f64) -> (f64, f64) {
    let c = 134_217_729.0 * a;
    let hi = c - (c - a);
    (hi, a - hi)
}
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

impl Dd {
    const ZERO: Dd = Dd { hi: 0.0, lo: 0.0 };
    fn from(x: f64) -> Dd {
        Dd { hi: x, lo: 0.0 }
    }
    fn add(self, o: Dd) -> Dd {
        let (s1, s2) = two_sum(self.hi, o.hi);
        let (t1, t2) = two_sum(self.lo, o.lo);
        let (s1, s2) = quick_two_sum(s1, s2 + t1);
        let (hi, lo) = quick_two_sum(s1, s2 + t2);
        Dd { hi, lo }
    }
    fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
    fn sub(self, o: Dd) -> Dd {
        self.add(o.neg())
    }
    fn mul(self, o: Dd) -> Dd {
        let (p1, p2) = two_prod(self.hi, o.hi);
        let p2 = p2 + (self.hi * o.lo + self.lo * o.hi);
        let (hi, lo) = quick_two_sum(p1, p2);
        Dd { hi, lo }
    }
    fn mul_f(self, o: f64) -> Dd {
        self.mul(Dd::from(o))
    }
    fn div(self, o: Dd) -> Dd {
        let q1 = self.hi / o.hi;
        let r = self.sub(o.mul_f(q1));
        let q2 = r.hi / o.hi;
        let r = r.sub(o.mul_f(q2));
        let q3 = r.hi / o.hi;
        let (hi, lo) = quick_two_sum(q1, q2);
        Dd { hi, lo }.add(Dd::from(q3))
    }
    #[allow(dead_code)]
    fn sqrt(self) -> Dd {
        if self.hi <= 0.0 {
            return Dd::ZERO;
        }
        let x = 1.0 / self.hi.sqrt();
        let y = self.hi * x;
        let yd = Dd::from(y);
        let corr = self.sub(yd.mul(yd)).hi * (0.5 * x);
        Dd::from(y).add(Dd::from(corr))
    }
    fn abs(self) -> Dd {
        if self.hi < 0.0 || (self.hi == 0.0 && self.lo < 0.0) {
            self.neg()
        } else {
            self
        }
    }
    fn to_f64(self) -> f64 {
        self.hi + self.lo
    }
    fn signum(self) -> i32 {
        if self.hi > 0.0 {
            1
        } else if self.hi < 0.0 {
            -1
        } else if self.lo > 0.0 {
            1
        } else if self.lo < 0.0 {
            -1
        } else {
            0
        }
    }
    fn lt(self, o: Dd) -> bool {
        self.sub(o).signum() < 0
    }
    /// Parses a decimal string like "-1.25e-3" (digits, optional point, optional exponent).
    fn parse(s: &str) -> Dd {
        let s = s.trim();
        let (neg, s) = match s.strip_prefix('-') {
            Some(r) => (true, r),
            None => (false, s),
        };
        let (mant, exp) = match s.find(['e', 'E']) {
            Some(i) => (&s[..i], s[i + 1..].parse::<i32>().unwrap()),
            None => (s, 0),
        };
        let mut v = Dd::ZERO;
        let mut exp10 = exp;
        let mut after_point = false;
        for ch in mant.chars() {
            if ch == '.' {
                after_point = true;
                continue;
            }
            let d = ch.to_digit(10).unwrap() as f64;
            v = v.mul_f(10.0).add(Dd::from(d));
            if after_point {
                exp10 -= 1;
            }
        }
        let p = pow10(exp10.unsigned_abs());
        let v = if exp10 >= 0 { v.mul(p) } else { v.div(p) };
        if neg { v.neg() } else { v }
    }
}

fn pow10(n: u32) -> Dd {
    let mut result = Dd::from(1.0);
    let mut base = Dd::from(10.0);
    let mut n = n;
    while n > 0 {
        if n & 1 == 1 {
            result = result.mul(base);
        }
        base = base.mul(base);
        n >>= 1;
    }
    result
}

/// Horner in double-double on double-double coefficients (highest first).
fn eval_dd(c: &[Dd], x: Dd) -> Dd {
    let mut p = c[0];
    for &ci in &c[1..] {
        p = p.mul(x).add(ci);
    }
    p
}

/// Σ|cᵢ||x|ⁱ in f64 (for tolerances only).
fn abs_poly(c: &[f64], x: f64) -> f64 {
    let ax = x.abs();
    c.iter().fold(0.0, |acc, &ci| acc * ax + ci.abs())
}

fn eval_f64(c: &[f64], x: f64) -> f64 {
    c.iter().fold(0.0, |acc, &ci| acc * x + ci)
}

// =============================================================================================
// Reference real roots (double-double)
// =============================================================================================

#[derive(Clone, Copy, Debug)]
struct RefRoot {
    x: Dd,
    /// Removable by a componentwise relative coefficient perturbation ≤ FRAGILE_KAPPA·ε.
    fragile: bool,
}

fn derivative(c: &[Dd]) -> Vec<Dd> {
    let n = c.len() - 1;
    (0..n).map(|i| c[i].mul_f((n - i) as f64)).collect()
}

/// Cauchy bound 1 + max|cᵢ/c₀| (slightly enlarged, as a power of two).
fn cauchy_bound(c: &[Dd]) -> f64 {
    let lead = c[0].hi.abs();
    let m = c[1..]
        .iter()
        .fold(0.0f64, |m, ci| m.max(ci.hi.abs() / lead));
    let b = 2.0 * (1.0 + m);
    2f64.powi(b.log2().ceil() as i32)
}

/// Root of `f` (coefficients `c`, monotone on the bracket) in (lo, hi) where `f(lo)` has sign
/// `slo` and `f(hi)` the opposite sign: f64 bisection for a start, then safeguarded Newton in
/// double-double.
fn bracket_root(c: &[Dd], dc: &[Dd], lo: Dd, hi: Dd, slo: i32) -> Dd {
    let cf: Vec<f64> = c.iter().map(|v| v.to_f64()).collect();
    // f64 phase.
    let (mut l, mut h) = (lo.to_f64(), hi.to_f64());
    for _ in 0..200 {
        let m = 0.5 * (l + h);
        if m <= l || m >= h {
            break;
        }
        let s = eval_f64(&cf, m);
        if (s > 0.0) == (slo > 0) && s != 0.0 {
            l = m;
        } else {
            h = m;
        }
    }
    // double-double phase with a double-double bracket.
    let (mut bl, mut bh) = (lo, hi);
    let mut x = Dd::from(0.5 * (l + h));
    if !(bl.lt(x) && x.lt(bh)) {
        x = bl.add(bh).mul_f(0.5);
    }
    for _ in 0..300 {
        let fx = eval_dd(c, x);
        let s = fx.signum();
        if s == 0 {
            return x;
        }
        if s == slo {
            bl = x;
        } else {
            bh = x;
        }
        let dfx = eval_dd(dc, x);
        let mut next = if dfx.signum() != 0 {
            x.sub(fx.div(dfx))
        } else {
            bl.add(bh).mul_f(0.5)
        };
        if !(bl.lt(next) && next.lt(bh)) {
            next = bl.add(bh).mul_f(0.5);
        }
        let step = next.sub(x).abs().to_f64();
        x = next;
        let width = bh.sub(bl).abs().to_f64();
        if step <= 1e-31 * x.abs().to_f64() || width <= 1e-31 * x.abs().to_f64() {
            break;
        }
    }
    x
}

/// Real roots of the polynomial with Dd coefficients `c` (degree ≥ 1), ascending, each with
/// its monotone bracket ends (`None` = unbounded side).
fn real_roots_dd(c: &[Dd]) -> Vec<(Dd, Option<Dd>, Option<Dd>)> {
    let n = c.len() - 1;
    if n == 1 {
        return vec![(c[1].neg().div(c[0]), None, None)];
    }
    let dc = derivative(c);
    let crit: Vec<Dd> = if n == 2 {
        vec![dc[1].neg().div(dc[0])]
    } else {
        let mut v: Vec<Dd> = real_roots_dd(&dc).into_iter().map(|r| r.0).collect();
        v.dedup_by(|a, b| a.sub(*b).signum() == 0);
        v
    };
    let bound = Dd::from(cauchy_bound(c));
    let mut pts: Vec<Option<Dd>> = vec![None];
    pts.extend(crit.iter().map(|&x| Some(x)));
    pts.push(None);
    let sign_at = |p: Option<Dd>, left: bool| -> i32 {
        match p {
            Some(x) => eval_dd(c, x).signum(),
            None => {
                // sign at ∓∞: sign(c0)·(−1)^n on the left
                let s = c[0].signum();
                if left && n % 2 == 1 { -s } else { s }
            }
        }
    };
    let mut out = Vec::new();
    for w in pts.windows(2) {
        let (l, r) = (w[0], w[1]);
        let sl = sign_at(l, true);
        let sr = sign_at(r, false);
        if sl == 0 {
            // exact root at a critical point: count it (double) once per adjacent interval
            if let Some(x) = l {
                out.push((x, l, r));
            }
            continue;
        }
        if sr == 0 || sl == sr {
            continue;
        }
        let lo = l.unwrap_or(bound.neg());
        let hi = r.unwrap_or(bound);
        out.push((bracket_root(c, &dc, lo, hi, sl), l, r));
    }
    out
}

fn reference_roots(coef: &[f64]) -> Vec<RefRoot> {
    let c: Vec<Dd> = coef.iter().map(|&v| Dd::from(v)).collect();
    let fragile_at = |p: Option<Dd>| -> bool {
        match p {
            None => false,
            Some(x) => {
                let v = eval_dd(&c, x).abs().to_f64();
                v <= FRAGILE_KAPPA * EPS * abs_poly(coef, x.to_f64())
            }
        }
    };
    real_roots_dd(&c)
        .into_iter()
        .map(|(x, l, r)| RefRoot {
            x,
            fragile: fragile_at(l) || fragile_at(r),
        })
        .collect()
}

fn is_pseudo_root(coef: &[f64], x: f64) -> bool {
    let c: Vec<Dd> = coef.iter().map(|&v| Dd::from(v)).collect();
    eval_dd(&c, Dd::from(x)).abs().to_f64() <= FRAGILE_KAPPA * EPS * abs_poly(coef, x)
}

fn rel_err_dd(x: f64, r: Dd) -> f64 {
    let d = Dd::from(x).sub(r).abs().to_f64();
    let m = r.abs().to_f64();
    if m == 0.0 { d } else { d / m }
}

// =============================================================================================
// Comparison of a solver's output against the reference
// =============================================================================================

#[derive(Default, Debug)]
struct Stats {
    polys: u64,
    ref_roots: u64,
    fragile_roots: u64,
    matched: u64,
    inaccurate: u64, // rel err >= ACCURATE_REL
    max_rel_err_robust: f64,
    missed_robust: u64,
    missed_fragile: u64,
    spurious: u64,
    extra_pseudo: u64,
    nan: u64,
    worst_case: Option<([f64; 5], Vec<f64>, f64)>,
    inaccurate_examples: Vec<([f64; 5], Vec<f64>, f64, f64)>,
}

impl Stats {
    fn report(&self, name: &str) {
        println!(
            "[{name}] polys={} ref_roots={} (fragile {}) matched={} inaccurate(>= {:e})={} ({:.3e} of matched) \
             max_rel_err(robust)={:.3e} missed_robust={} missed_fragile={} spurious={} extra_pseudo_roots={} nan={}",
            self.polys,
            self.ref_roots,
            self.fragile_roots,
            self.matched,
            ACCURATE_REL,
            self.inaccurate,
            self.inaccurate as f64 / self.matched.max(1) as f64,
            self.max_rel_err_robust,
            self.missed_robust,
            self.missed_fragile,
            self.spurious,
            self.extra_pseudo,
            self.nan
        );
    }
}

/// Compares `out` (any order) with the reference roots of `coef`, updating `st`.
fn compare(coef: [f64; 5], out: &[f64], st: &mut Stats) {
    st.polys += 1;
    if out.iter().any(|x| !x.is_finite()) {
        st.nan += 1;
        return;
    }
    let mut o: Vec<f64> = out.to_vec();
    o.sort_by(f64::total_cmp);
    let r = reference_roots(&coef);
    st.ref_roots += r.len() as u64;
    st.fragile_roots += r.iter().filter(|x| x.fragile).count() as u64;
    // Best order-preserving matching of the shorter list into the longer one.
    let (m, n) = (o.len(), r.len());
    let mut pairs: Vec<(usize, usize)> = Vec::new();
    if m <= n {
        let mut best = f64::INFINITY;
        for sel in combinations(n, m) {
            let cost: f64 = sel
                .iter()
                .enumerate()
                .map(|(i, &j)| rel_err_dd(o[i], r[j].x).min(1e300))
                .sum();
            if cost < best || pairs.is_empty() && m > 0 {
                best = cost;
                pairs = sel.iter().enumerate().map(|(i, &j)| (i, j)).collect();
            }
        }
    } else {
        let mut best = f64::INFINITY;
        for sel in combinations(m, n) {
            let cost: f64 = sel
                .iter()
                .enumerate()
                .map(|(j, &i)| rel_err_dd(o[i], r[j].x).min(1e300))
                .sum();
            if cost < best || pairs.is_empty() && n > 0 {
                best = cost;
                pairs = sel.iter().enumerate().map(|(j, &i)| (i, j)).collect();
            }
        }
    }
    let matched_out: Vec<usize> = pairs.iter().map(|p| p.0).collect();
    let matched_ref: Vec<usize> = pairs.iter().map(|p| p.1).collect();
    for (j, rr) in r.iter().enumerate() {
        if !matched_ref.contains(&j) {
            if rr.fragile {
                st.missed_fragile += 1;
            } else {
                st.missed_robust += 1;
                st.worst_case = Some((coef, o.clone(), f64::INFINITY));
            }
        }
    }
    for (i, &x) in o.iter().enumerate() {
        if !matched_out.contains(&i) {
            let c: Vec<f64> = coef.to_vec();
            if is_pseudo_root(&c, x) {
                st.extra_pseudo += 1;
            } else {
                st.spurious += 1;
                st.worst_case = Some((coef, o.clone(), f64::INFINITY));
            }
        }
    }
    for &(i, j) in &pairs {
        st.matched += 1;
        let e = rel_err_dd(o[i], r[j].x);
        if !(e < ACCURATE_REL) {
            st.inaccurate += 1;
            if st.inaccurate_examples.len() < 8 {
                st.inaccurate_examples
                    .push((coef, o.clone(), r[j].x.to_f64(), e));
            }
        }
        if !r[j].fragile && e > st.max_rel_err_robust {
            st.max_rel_err_robust = e;
            if st
                .worst_case
                .as_ref()
                .map(|w| w.2.is_finite())
                .unwrap_or(true)
            {
                st.worst_case = Some((coef, o.clone(), e));
            }
        }
    }
}

/// All increasing index selections of size k from 0..n.
fn combinations(n: usize, k: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut cur = Vec::new();
    fn rec(start: usize, n: usize, k: usize, cur: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if cur.len() == k {
            out.push(cur.clone());
            return;
        }
        for i in start..n {
            cur.push(i);
            rec(i + 1, n, k, cur, out);
            cur.pop();
        }
    }
    rec(0, n, k, &mut cur, &mut out);
    out
}

fn solve(c: [f64; 5]) -> Roots {
    solve_quartic(c[0], c[1], c[2], c[3], c[4])
}

// =============================================================================================
// 1. Orellana & De Michele's 24 accuracy cases
// =============================================================================================

struct Case {
    id: u32,
    /// Coefficients (highest first) = the exact-root polynomial, expanded in 200-digit
    /// arithmetic and rounded to f64 (for cases 23/24 the paper gives coefficients).
    coeffs: [f64; 5],
    /// Exact roots (re, im) as decimal strings.
    roots: [(&'static str, &'static str); 4],
    /// Max relative error over all four (complex) roots of Orellana & De Michele's solver.
    oqs_all: f64,
    /// Max relative error over the real roots only, same solver.
    oqs_real: f64,
    /// Max relative error of the exact roots of the *rounded* f64 polynomial vs the exact
    /// roots, over real roots: what a solver that is exact for its f64 input attains.
    inherent: f64,
    /// Number of real roots of the rounded f64 polynomial (200-digit arithmetic).
    real_in_f64: usize,
}

// Provenance of the figures. The cases are those of Table 1 of Orellana & De Michele, "Algorithm
// 1010", ACM TOMS 46(2) 2020, as coded in the authors' public driver `accuracytest.cpp`
// (repository cridemichel/quarticpp; cases 23 and 24 are given there by their coefficients).
// The printed table itself was not retrievable here, so the `oqs_*` figures are reproduced by
// running the authors' published double-precision C implementation (`quartic_solver.c`,
// function `oqs_quartic_solver`, as distributed with the paper) on exactly these coefficients
// and measuring its relative error against the exact roots with mpmath at 200 digits (same
// error measure as the driver: best permutation, |z − z_exact|/|z_exact|). `inherent` and
// `real_in_f64` come from mpmath's `polyroots` on the rounded coefficients. All figures are
// rounded *up* to 4 significant digits (so that "at or below the figure" is not decided by
// our own rounding of the table).
#[rustfmt::skip]
const CASES: [Case; 24] = [
    Case { id: 1, coeffs: [1.0, -1001001001.0, 1001002001001000.0, -1.001001001e+18, 1e+18], roots: [("1000000000.0", "0.0"), ("1000000.0", "0.0"), ("1000.0", "0.0"), ("1.0", "0.0")], oqs_all: 0.0, oqs_real: 0.0, inherent: 0.0, real_in_f64: 4 },
    Case { id: 2, coeffs: [1.0, -8.006, 24.036011, -32.072044006, 16.048044012], roots: [("2.003", "0.0"), ("2.002", "0.0"), ("2.001", "0.0"), ("2.0", "0.0")], oqs_all: 8.841e-7, oqs_real: 8.841e-7, inherent: 1.782e-6, real_in_f64: 4 },
    Case { id: 3, coeffs: [1.0, -1.001101e+53, 1.1011011e+103, -1.011001e+152, 1e+199], roots: [("1.0e+53", "0.0"), ("1.0e+50", "0.0"), ("1.0e+49", "0.0"), ("1.0e+47", "0.0")], oqs_all: 7.630e-17, oqs_real: 7.630e-17, inherent: 1.212e-16, real_in_f64: 4 },
    Case { id: 4, coeffs: [1.0, -100000000000002.0, 199999999999999.0, 100000000000002.0, -200000000000000.0], roots: [("100000000000000.0", "0.0"), ("2.0", "0.0"), ("1.0", "0.0"), ("-1.0", "0.0")], oqs_all: 0.0, oqs_real: 0.0, inherent: 0.0, real_in_f64: 4 },
    Case { id: 5, coeffs: [1.0, 10000000.0, -200000000000001.0, -10000000.0, 200000000000000.0], roots: [("-20000000.0", "0.0"), ("10000000.0", "0.0"), ("1.0", "0.0"), ("-1.0", "0.0")], oqs_all: 0.0, oqs_real: 0.0, inherent: 0.0, real_in_f64: 4 },
    Case { id: 6, coeffs: [1.0, -9000002.0, -9999981999998.0, 19999982000000.0, -20000000000000.0], roots: [("10000000.0", "0.0"), ("-1000000.0", "0.0"), ("1.0", "1.0"), ("1.0", "-1.0")], oqs_all: 0.0, oqs_real: 0.0, inherent: 0.0, real_in_f64: 2 },
    Case { id: 7, coeffs: [1.0, 2000011.0, 1010022000028.0, 11110056000000.0, 28280000000000.0], roots: [("-7.0", "0.0"), ("-4.0", "0.0"), ("-1000000.0", "100000.0"), ("-1000000.0", "-100000.0")], oqs_all: 0.0, oqs_real: 0.0, inherent: 0.0, real_in_f64: 2 },
    Case { id: 8, coeffs: [1.0, -100002011.0, 201101022001.0, -102200111000011.0, 1100001100000000.0], roots: [("100000000.0", "0.0"), ("11.0", "0.0"), ("1000.0", "1.0"), ("1000.0", "-1.0")], oqs_all: 0.0, oqs_real: 0.0, inherent: 0.0, real_in_f64: 2 },
    Case { id: 9, coeffs: [1.0, -20000002.0, 101000040000005.0, -202000100000000.0, 505000000000000.0], roots: [("10000000.0", "1000000.0"), ("10000000.0", "-1000000.0"), ("1.0", "2.0"), ("1.0", "-2.0")], oqs_all: 0.0, oqs_real: 0.0, inherent: 0.0, real_in_f64: 0 },
    Case { id: 10, coeffs: [1.0, -19986.0, 100720058.0, -18600979874.0, 100004909000441.0], roots: [("10000.0", "3.0"), ("10000.0", "-3.0"), ("-7.0", "1000.0"), ("-7.0", "-1000.0")], oqs_all: 0.0, oqs_real: 0.0, inherent: 0.0, real_in_f64: 0 },
    Case { id: 11, coeffs: [1.0, -4.002, 55.996006, -104.036032002, 675.791976032005], roots: [("1.001", "4.998"), ("1.001", "-4.998"), ("1.0", "5.001"), ("1.0", "-5.001")], oqs_all: 3.482e-13, oqs_real: 0.0, inherent: 0.0, real_in_f64: 0 },
    Case { id: 12, coeffs: [1.0, -4000.0, 6000010.0, -4000020000.0, 1000010000009.0], roots: [("1000.0", "3.0"), ("1000.0", "-3.0"), ("1000.0", "1.0"), ("1000.0", "-1.0")], oqs_all: 0.0, oqs_real: 0.0, inherent: 0.0, real_in_f64: 0 },
    Case { id: 13, coeffs: [1.0, -6.0, 101000013.0, -204000012.0, 100000104000004.0], roots: [("2.0", "10000.0"), ("2.0", "-10000.0"), ("1.0", "1000.0"), ("1.0", "-1000.0")], oqs_all: 0.0, oqs_real: 0.0, inherent: 0.0, real_in_f64: 0 },
    Case { id: 14, coeffs: [1.0, -4000.0, 6000000.0, -4000000000.0, 1000000000000.0], roots: [("1000.0", "0.0"), ("1000.0", "0.0"), ("1000.0", "0.0"), ("1000.0", "0.0")], oqs_all: 0.0, oqs_real: 0.0, inherent: 0.0, real_in_f64: 4 },
    Case { id: 15, coeffs: [1.0, -3000.0, 3000000.0, -1000000000.0, 3.552713678800501e-06], roots: [("1000.0", "0.0"), ("1000.0", "0.0"), ("1000.0", "0.0"), ("3.552713678800500929355621337890625e-15", "0.0")], oqs_all: 0.0, oqs_real: 0.0, inherent: 1.526e-6, real_in_f64: 2 },
    Case { id: 16, coeffs: [1.0, -2e+16, 1.0000000000000004e+32, -2e+32, 1.01e+32], roots: [("1.0", "0.1"), ("1.0", "-0.1"), ("10000000000000000.0", "10000000.0"), ("10000000000000000.0", "-10000000.0")], oqs_all: 1.000e-9, oqs_real: 0.0, inherent: 0.0, real_in_f64: 0 },
    Case { id: 17, coeffs: [1.0, -40111.0, 603331110.0, -4033322201000.0, 1.011111101e+16], roots: [("10000.0", "0.0"), ("10001.0", "0.0"), ("10010.0", "0.0"), ("10100.0", "0.0")], oqs_all: 2.527e-7, oqs_real: 2.527e-7, inherent: 0.0, real_in_f64: 4 },
    Case { id: 18, coeffs: [1.0, -860000.0, 208949090000.0, -1.03592054e+16, 1.5184008541e+20], roots: [("400000.0", "300.0"), ("400000.0", "-300.0"), ("30000.0", "7000.0"), ("30000.0", "-7000.0")], oqs_all: 2.658e-16, oqs_real: 0.0, inherent: 0.0, real_in_f64: 0 },
    Case { id: 19, coeffs: [1.0, -1.00000000000002e+44, 2.00000000000001e+74, -1e+104, 1e+104], roots: [("1.0e+44", "0.0"), ("1000000000000000000000000000000.0", "0.0"), ("1000000000000000000000000000000.0", "0.0"), ("1.0", "0.0")], oqs_all: 1.336e-8, oqs_real: 1.336e-8, inherent: 1.219e-8, real_in_f64: 2 },
    Case { id: 20, coeffs: [1.0, -100000020000001.0, 2.00000020000002e+21, -1.00000020000001e+28, 1e+28], roots: [("100000000000000.0", "0.0"), ("10000000.0", "0.0"), ("10000000.0", "0.0"), ("1.0", "0.0")], oqs_all: 1.251e-8, oqs_real: 1.251e-8, inherent: 3.698e-9, real_in_f64: 2 },
    Case { id: 21, coeffs: [1.0, -1000000020000001.0, 2.000000110000002e+22, -1.000000200000001e+29, 1e+29], roots: [("1000000000000000.0", "0.0"), ("10000000.0", "0.0"), ("10000000.0", "0.0"), ("1.0", "0.0")], oqs_all: 1.111e-16, oqs_real: 1.111e-16, inherent: 1.267e-8, real_in_f64: 4 },
    Case { id: 22, coeffs: [1.0, -1.01e+154, 1e+306, -1.1e+307, 1e+307], roots: [("1.0e+154", "0.0"), ("1.0e+152", "0.0"), ("10.0", "0.0"), ("1.0", "0.0")], oqs_all: 2.221e-16, oqs_real: 2.221e-16, inherent: 5.406e-17, real_in_f64: 4 },
    Case { id: 23, coeffs: [1.0, 1.0, 1.0, 0.375, 0.001], roots: [("-0.497314148060048510506172263747917708", "0.0"), ("-0.00268585193995148949382773625208229225", "0.0"), ("-0.25", "-0.828350341238939549960008889148880912"), ("-0.25", "0.828350341238939549960008889148880912")], oqs_all: 6.614e-17, oqs_real: 6.614e-17, inherent: 2.097e-17, real_in_f64: 2 },
    Case { id: 24, coeffs: [1.0, -1.0, -1e+60, 1e+60, -1e+30], roots: [("1000000000000000000000000000000.0", "0.0"), ("-1000000000000000000000000000000.0", "0.0"), ("1.0", "0.0"), ("1.0e-30", "0.0")], oqs_all: 1.209e-16, oqs_real: 1.209e-16, inherent: 7.050e-17, real_in_f64: 4 },
];

#[test]
fn orellana_de_michele_24_cases() {
    let mut failures = Vec::new();
    for case in &CASES {
        let r = solve(case.coeffs);
        let exact_real: Vec<Dd> = case
            .roots
            .iter()
            .filter(|(_, im)| Dd::parse(im).signum() == 0)
            .map(|(re, _)| Dd::parse(re))
            .collect();
        // Tolerance: the better of the published solver's figure and what exactness for the
        // rounded input attains, plus 2ε for the final rounding of a result to f64.
        let tol = case.oqs_real.max(case.inherent) + 2.0 * EPS;
        let mut worst = 0.0f64;
        for &x in r.iter() {
            let e = exact_real
                .iter()
                .map(|&ex| rel_err_dd(x, ex))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(e);
        }
        let ok_err = worst <= tol;
        // Root count: all-complex cases must give no root. Otherwise, against the double-double
        // reference on the rounded f64 polynomial: no robust root missed, nothing reported that
        // is not at least a pseudo-root (module docs). Case 22 overflows the reference's
        // evaluation range (x⁴ at 10¹⁵⁴), there the count must equal the f64 polynomial's.
        let ok_count = if exact_real.is_empty() {
            r.is_empty()
        } else if abs_poly(&case.coeffs, cauchy_bound(&case.coeffs.map(Dd::from))).is_finite() {
            let mut st = Stats::default();
            compare(case.coeffs, r.as_slice(), &mut st);
            st.missed_robust == 0 && st.spurious == 0 && st.nan == 0
        } else {
            r.len() == case.real_in_f64
        };
        println!(
            "case {:2}: roots={:?} max_rel_err={:.3e} tol={:.3e} (oqs_real {:.3e}, oqs_all {:.3e}, inherent {:.3e}) count {} (f64 poly has {}) {}",
            case.id,
            r.as_slice(),
            worst,
            tol,
            case.oqs_real,
            case.oqs_all,
            case.inherent,
            r.len(),
            case.real_in_f64,
            if ok_err && ok_count { "ok" } else { "FAIL" }
        );
        if !(ok_err && ok_count) {
            failures.push(case.id);
        }
    }
    assert!(failures.is_empty(), "failing cases: {failures:?}");
}

// =============================================================================================
// 2. Random quartics against the double-double reference
// =============================================================================================

#[test]
fn random_coefficients_vs_double_double_reference() {
    let n: u64 = 1_000_000;
    let mut rng = SplitMix64::new(RANDOM_SET_SEED);
    let mut st = Stats::default();
    let mut st_roots = Stats::default();
    for i in 0..n {
        let c = random_coeff_quartic(&mut rng, (i % 2) as u32);
        let r = solve(c);
        compare(c, r.as_slice(), &mut st);
        // The `roots` crate (0.0.8) on the same polynomials, for the comparison in the report.
        let other = roots::find_roots_quartic(c[0], c[1], c[2], c[3], c[4]);
        compare(c, other.as_ref(), &mut st_roots);
    }
    st.report("slidecast solve_quartic, random coefficients");
    if let Some(w) = &st.worst_case {
        println!("  worst: coeffs={:?} ours={:?} err={:e}", w.0, w.1, w.2);
    }
    st_roots.report("roots 0.0.8 find_roots_quartic, same set");
    assert_eq!(st.nan, 0);
    assert_eq!(st.missed_robust, 0, "robust roots missed");
    assert_eq!(
        st.spurious, 0,
        "reported roots that are not even pseudo-roots"
    );
    assert!(
        (st.inaccurate as f64) <= MAX_INACCURATE_FRACTION * st.matched as f64,
        "{} of {} roots with relative error >= {ACCURATE_REL:e}",
        st.inaccurate,
        st.matched
    );
}

/// Quartic `lead·Π(x − rᵢ)` expanded in double-double and rounded to f64.
fn quartic_from_roots(lead: f64, r: [f64; 4]) -> [f64; 5] {
    let mut c = [Dd::from(lead), Dd::ZERO, Dd::ZERO, Dd::ZERO, Dd::ZERO];
    for (k, &ri) in r.iter().enumerate() {
        // multiply the degree-(k) polynomial c[0..=k] by (x − ri)
        for j in (1..=k + 1).rev() {
            c[j] = c[j].sub(c[j - 1].mul_f(ri));
        }
    }
    c.map(|v| v.to_f64())
}

/// Random real roots: magnitudes ±10^U(−3, 3); with probability 1/4 the second root is a
/// near-copy of the first (relative gap 10^U(−6, −1)); leading coefficient ±10^U(−2, 2).
fn random_root_quartic(rng: &mut SplitMix64) -> ([f64; 5], [f64; 4]) {
    let mut r = [0.0; 4];
    for ri in r.iter_mut() {
        *ri = log_uniform(rng, -3.0, 3.0);
    }
    if rng.next_u64().is_multiple_of(4) {
        r[1] = r[0] * (1.0 + log_uniform(rng, -6.0, -1.0));
    }
    let lead = log_uniform(rng, -2.0, 2.0);
    (quartic_from_roots(lead, r), r)
}

#[test]
fn random_real_roots_vs_known_roots() {
    let n = 200_000;
    let mut rng = SplitMix64::new(0x5EED_0002);
    let mut st = Stats::default();
    let mut checked = 0u64;
    let mut far = 0u64;
    let mut worst = (0.0f64, [0.0; 5], 0.0);
    for _ in 0..n {
        let (c, known) = random_root_quartic(&mut rng);
        let r = solve(c);
        compare(c, r.as_slice(), &mut st);
        // Against the construction roots: rounding the coefficients to f64 moves a simple root
        // by at most ~ ½ε·Σ|cᵢ||r|ⁱ / |p'(r)| (first order), so an accurate solver is within
        // 4× that plus a few ulps. Checked where that bound is small enough (< 1e-8·|r|) for the
        // first-order estimate to be valid.
        let dc = [4.0 * c[0], 3.0 * c[1], 2.0 * c[2], c[3]];
        for &k in &known {
            let dp = eval_f64(&dc, k).abs();
            let tol = 4.0 * 0.5 * EPS * abs_poly(&c, k) / dp + 8.0 * EPS * k.abs();
            if !(tol < 1e-8 * k.abs()) {
                continue;
            }
            checked += 1;
            let dist = r
                .iter()
                .map(|&x| (x - k).abs())
                .fold(f64::INFINITY, f64::min);
            if !(dist <= tol) {
                far += 1;
                if dist / tol > worst.0 {
                    worst = (dist / tol, c, k);
                }
            }
        }
    }
    st.report("slidecast solve_quartic, random real roots");
    for ex in &st.inaccurate_examples {
        println!("  inaccurate: {ex:?}");
    }
    println!(
        "known-root checks: {checked}, outside the rounding-explained tolerance: {far} (worst {:?})",
        worst
    );
    assert_eq!(st.nan, 0);
    assert_eq!(st.missed_robust, 0);
    assert_eq!(st.spurious, 0);
    assert!((st.inaccurate as f64) <= MAX_INACCURATE_FRACTION * st.matched as f64);
    assert_eq!(far, 0);
}

// =============================================================================================
// 3. first_root_in against solve_quartic
// =============================================================================================

#[test]
fn first_root_in_matches_solve_quartic() {
    let n = 1_000_000;
    let mut rng = SplitMix64::new(0x5EED_0003);
    let mut hits = 0u64;
    for i in 0..n {
        let c = match i % 4 {
            0 => random_coeff_quartic(&mut rng, 0),
            1 => random_coeff_quartic(&mut rng, 1),
            2 => random_root_quartic(&mut rng).0,
            _ => {
                // lower-degree or degenerate: zero some leading/trailing coefficients
                let mut c = random_root_quartic(&mut rng).0;
                let z = (rng.next_u64() % 3) as usize;
                if rng.next_u64().is_multiple_of(2) {
                    c[..z].fill(0.0);
                } else {
                    c[5 - z..].fill(0.0);
                }
                c
            }
        };
        let all = solve(c);
        // Interval ends: infinite, random, or exactly at a root (open interval excludes it).
        let pick = |rng: &mut SplitMix64, inf: f64| -> f64 {
            match rng.next_u64() % 4 {
                0 => inf,
                1 if !all.is_empty() => all.as_slice()[(rng.next_u64() as usize) % all.len()],
                _ => log_uniform(rng, -4.0, 4.0),
            }
        };
        let mut lo = pick(&mut rng, f64::NEG_INFINITY);
        let mut hi = pick(&mut rng, f64::INFINITY);
        if !rng.next_u64().is_multiple_of(8) && lo > hi {
            core::mem::swap(&mut lo, &mut hi);
        }
        let expected = all.iter().copied().find(|&x| lo < x && x < hi);
        let got = first_root_in(c, lo, hi);
        assert_eq!(
            got.map(f64::to_bits),
            expected.map(f64::to_bits),
            "coeffs={c:?} lo={lo:e} hi={hi:e} all={:?} got={got:?}",
            all.as_slice()
        );
        hits += got.is_some() as u64;
    }
    println!("first_root_in: {n} cases, {hits} with a root in the interval");
    assert!(hits > n / 10, "test should exercise hits");
}

// =============================================================================================
// 4. Degenerate cases
// =============================================================================================

fn assert_roots(got: &Roots, want: &[f64], rel_tol: f64) {
    assert_eq!(
        got.len(),
        want.len(),
        "got {:?}, want {want:?}",
        got.as_slice()
    );
    for (g, w) in got.iter().zip(want) {
        let err = (g - w).abs() / w.abs().max(f64::MIN_POSITIVE);
        let err = if *w == 0.0 { g.abs() } else { err };
        assert!(
            err <= rel_tol,
            "got {:?}, want {want:?}: |{g} − {w}| rel {err:e} > {rel_tol:e}",
            got.as_slice()
        );
    }
}

#[test]
fn leading_zeros_fall_through() {
    assert_roots(
        &solve_quartic(0.0, 1.0, -6.0, 11.0, -6.0),
        &[1.0, 2.0, 3.0],
        4.0 * EPS,
    );
    assert_roots(
        &solve_quartic(0.0, 0.0, 1.0, -3.0, 2.0),
        &[1.0, 2.0],
        2.0 * EPS,
    );
    assert_roots(&solve_quartic(0.0, 0.0, 0.0, 2.0, -4.0), &[2.0], 0.0);
    assert_roots(&solve_quartic(0.0, 0.0, 0.0, 0.0, 5.0), &[], 0.0);
    assert_roots(&solve_cubic(0.0, 1.0, 0.0, -4.0), &[-2.0, 2.0], 0.0);
    assert_roots(&solve_quadratic(0.0, 3.0, -6.0), &[2.0], 0.0);
    // A leading coefficient whose far root would overflow counts as vanished ...
    assert!(lead_vanishes(1e-300, 1e10));
    assert_eq!(
        solve_quartic(1e-300, 1e10, -6e10, 11e10, -6e10),
        solve_cubic(1e10, -6e10, 11e10, -6e10)
    );
    // ... a tiny but representable one carries a genuine far root (≈ −1/ε_lead).
    let r = solve_quartic(1e-20, 1.0, -3.0, 2.0, 0.0);
    assert_eq!(r.len(), 4, "{:?}", r.as_slice());
    assert_roots(&r, &[-1e20 - 3.0, 0.0, 1.0, 2.0], 1e-14);
}

#[test]
fn all_zero_and_non_finite() {
    assert!(solve_quartic(0.0, 0.0, 0.0, 0.0, 0.0).is_empty());
    assert!(solve_cubic(0.0, 0.0, 0.0, 0.0).is_empty());
    assert!(solve_quadratic(0.0, 0.0, 0.0).is_empty());
    assert!(solve_quartic(f64::NAN, 1.0, 0.0, 0.0, -1.0).is_empty());
    assert!(solve_quartic(1.0, f64::INFINITY, 0.0, 0.0, -1.0).is_empty());
    assert!(solve_cubic(1.0, 0.0, f64::NEG_INFINITY, 0.0).is_empty());
    assert!(solve_quadratic(1.0, 0.0, f64::NAN).is_empty());
    assert_eq!(
        first_root_in([1.0, 0.0, 0.0, 0.0, -1.0], f64::NAN, 2.0),
        None
    );
    assert_eq!(first_root_in([1.0, 0.0, 0.0, 0.0, -1.0], 2.0, 0.0), None);
    assert_eq!(first_root_in([0.0; 5], -1.0, 1.0), None);
}

#[test]
fn multiple_roots() {
    // x⁴ = 0: the exact root 0, four times (multiplicity is kept).
    assert_roots(&solve_quartic(1.0, 0.0, 0.0, 0.0, 0.0), &[0.0; 4], 0.0);
    assert_roots(&solve_quartic(-3.0, 0.0, 0.0, 0.0, 0.0), &[0.0; 4], 0.0);
    assert_roots(&solve_cubic(2.0, 0.0, 0.0, 0.0), &[0.0; 3], 0.0);
    // (x − 1)⁴, (x − 1)³(x − 2), (x − 1)²(x − 2)² with exact coefficients.
    assert_roots(&solve_quartic(1.0, -4.0, 6.0, -4.0, 1.0), &[1.0; 4], 0.0);
    assert_roots(
        &solve_quartic(1.0, -5.0, 9.0, -7.0, 2.0),
        &[1.0, 1.0, 1.0, 2.0],
        0.0,
    );
    // A double root is determined to ~√ε only (the rounding of its own computation can split
    // it into a close pair or a complex pair); each reported value must be a pseudo-root
    // within that distance.
    let c = [1.0, -6.0, 13.0, -12.0, 4.0]; // (x − 1)²(x − 2)²
    let r = solve(c);
    assert!(r.len().is_multiple_of(2), "{:?}", r.as_slice());
    for &x in r.iter() {
        let near = if x < 1.5 { 1.0 } else { 2.0 };
        assert!(
            (x - near).abs() <= 4.0 * EPS.sqrt() * near,
            "{:?}",
            r.as_slice()
        );
        assert!(is_pseudo_root(&c, x), "{x} not a pseudo-root");
    }
    // x²(x − 1)(x + 1): exact zero roots from the trailing zeros.
    assert_roots(
        &solve_quartic(1.0, 0.0, -1.0, 0.0, 0.0),
        &[-1.0, 0.0, 0.0, 1.0],
        0.0,
    );
    // (x² + 1)² has no real root; (x − 3)²(x² + 1) a double one at 3.
    assert!(solve_quartic(1.0, 0.0, 2.0, 0.0, 1.0).is_empty());
    let r = solve_quartic(1.0, -6.0, 10.0, -6.0, 9.0);
    for &x in r.iter() {
        assert!((x - 3.0).abs() <= 1e-7, "{:?}", r.as_slice());
    }
    // Quadratic / cubic double and triple roots.
    assert_roots(&solve_quadratic(1.0, -2.0, 1.0), &[1.0, 1.0], 0.0);
    assert_roots(&solve_cubic(1.0, -3.0, 3.0, -1.0), &[1.0; 3], 0.0);
    assert!(solve_quadratic(1.0, 0.0, 1.0).is_empty());
}

#[test]
fn huge_and_tiny_coefficients() {
    let base = [1.0, -10.0, 35.0, -50.0, 24.0]; // roots 1, 2, 3, 4
    // Power-of-two scales keep the coefficients (even subnormal ones) exact: exact roots.
    for &s in &[
        2f64.powi(1000),
        2f64.powi(-1000),
        2f64.powi(-1060),
        2f64.powi(-1070),
    ] {
        let c = base.map(|v| v * s);
        assert_roots(&solve(c), &[1.0, 2.0, 3.0, 4.0], 0.0);
    }
    // Decimal scales round the coefficients (relative ε/2 each); the roots move by up to
    // ~cond·ε/2 with cond = Σ|cᵢ||r|ⁱ/(|r||p'(r)|) ≤ 90 here.
    for &s in &[1e300, 1e-300, 1e150, 1e-150] {
        let c = base.map(|v| v * s);
        assert_roots(&solve(c), &[1.0, 2.0, 3.0, 4.0], 100.0 * EPS);
    }
    // Roots scaled to 1e70 and 1e-70 (coefficients up to 1e281 / down to 1e-279, rounded, so
    // the same ≤ 90·ε/2 conditioning allowance as above).
    for &t in &[1e70, 1e-70] {
        let c = quartic_from_roots(1.0, [t, 2.0 * t, 3.0 * t, 4.0 * t]);
        assert_roots(&solve(c), &[t, 2.0 * t, 3.0 * t, 4.0 * t], 100.0 * EPS);
    }
    // Widely spread roots (cf. paper case 22) built with different leading coefficients.
    for &lead in &[1e-5, 1.0, 1e5] {
        let c = quartic_from_roots(lead, [1e100, -1e50, 1e-20, 3.0]);
        assert_roots(&solve(c), &[-1e50, 1e-20, 3.0, 1e100], 8.0 * EPS);
    }
    // Quadratic and cubic with extreme scales.
    assert_roots(
        &solve_quadratic(1e300, -3e300, 2e300),
        &[1.0, 2.0],
        2.0 * EPS,
    );
    assert_roots(
        &solve_quadratic(1.0, -1e200, 1.0),
        &[1e-200, 1e200],
        2.0 * EPS,
    );
    let t = 2f64.powi(-1000);
    assert_roots(
        &solve_cubic(t, -6.0 * t, 11.0 * t, -6.0 * t),
        &[1.0, 2.0, 3.0],
        4.0 * EPS,
    );
    assert_roots(
        &solve_cubic(1e-300, -6e-300, 11e-300, -6e-300),
        &[1.0, 2.0, 3.0],
        100.0 * EPS,
    );
    assert_roots(
        &solve_cubic(1e300, -6e300, 11e300, -6e300),
        &[1.0, 2.0, 3.0],
        100.0 * EPS,
    );
}

#[test]
fn never_nan_on_arbitrary_finite_bits() {
    let mut rng = SplitMix64::new(0x5EED_0004);
    for _ in 0..200_000 {
        let mut c = [0.0; 5];
        for ci in c.iter_mut() {
            // random finite bit pattern, sometimes zero
            *ci = loop {
                let v = f64::from_bits(rng.next_u64());
                if v.is_finite() {
                    break if rng.next_u64().is_multiple_of(6) {
                        0.0
                    } else {
                        v
                    };
                }
            };
        }
        let r = solve(c);
        assert!(
            r.iter().all(|x| x.is_finite()),
            "{c:?} -> {:?}",
            r.as_slice()
        );
        assert!(
            r.as_slice().windows(2).all(|w| w[0] <= w[1]),
            "unsorted {:?}",
            r.as_slice()
        );
        let c3 = solve_cubic(c[0], c[1], c[2], c[3]);
        assert!(c3.iter().all(|x| x.is_finite()));
        let c2 = solve_quadratic(c[0], c[1], c[2]);
        assert!(c2.iter().all(|x| x.is_finite()));
        let lo = -f64::from_bits(rng.next_u64() & !(1 << 63)).min(1e300);
        let expected = r.iter().copied().find(|&x| lo < x && x < f64::INFINITY);
        assert_eq!(
            first_root_in(c, lo, f64::INFINITY).map(f64::to_bits),
            expected.map(f64::to_bits)
        );
    }
}

#[test]
fn roots_container_api() {
    let r = solve_quartic(1.0, 0.0, -5.0, 0.0, 4.0); // ±1, ±2
    assert_eq!(r.len(), 4);
    assert!(!r.is_empty());
    assert_eq!(r.as_slice(), &[-2.0, -1.0, 1.0, 2.0]);
    assert_eq!(r.iter().copied().sum::<f64>(), 0.0);
    assert_eq!((&r).into_iter().count(), 4);
    assert_eq!(
        r.into_iter().collect::<Vec<_>>(),
        vec![-2.0, -1.0, 1.0, 2.0]
    );
    assert_eq!(Roots::new().len(), 0);
    assert_eq!(
        first_root_in([1.0, 0.0, -5.0, 0.0, 4.0], -1.0, f64::INFINITY),
        Some(1.0)
    );
    assert_eq!(
        first_root_in([1.0, 0.0, -5.0, 0.0, 4.0], -1.5, 1.0),
        Some(-1.0)
    );
    assert_eq!(first_root_in([1.0, 0.0, -5.0, 0.0, 4.0], 2.0, 10.0), None);
}
