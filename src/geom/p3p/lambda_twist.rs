//! The default solver, [`solve_lambda_twist`]: the pencil of conics in preconditioned
//! coordinates, its dominant degenerate member from the cubic's closed form, the split of
//! that member into two planes by its adjugate, and each plane's intersection with the pencil
//! (the math is in the parent module's docs). The rare inputs where the dominant member is not
//! clearly a pair of real planes take [`Pencil::solve_fallback`]: every real root of the cubic,
//! the best-separated member, and the double-plane and single-line cases.

// `!(x > y)` is used on purpose: it is true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::DVec3;

use super::cubic::dominant_cubic_root;
use super::problem::{Problem, amax3, argmax3, fmax};
use super::sym3::{BinaryForm, Precond, S3, Sym3, onb};
use super::{
    ACCEPT_RESIDUAL, Depths, MAX_SOLUTIONS, NEG_DEPTH_REL, P3pSolutions, PLANE_PAIR_REL,
    POLISH_DONE, RANK1_REL,
};
use crate::geom::poly;

/// All solutions with positive depths, by the Lambda-Twist-class pencil/conic-split method
/// (see the module docs). The default solver.
///
/// `a, b, c`: ray directions from the eye (any non-zero length; normalised here). `ab, bc, ca`:
/// the triangle's side lengths `|AB|, |BC|, |CA|` (finite, `> 0`). Returns up to four
/// solutions, each polished and satisfying the three equations to
/// [`ACCEPT_RESIDUAL`](super::ACCEPT_RESIDUAL), sorted by ascending `x` (then `y`).
///
/// On x86-64 CPUs with AVX2 the same code runs compiled for AVX2 (three-operand instructions,
/// no fused multiply-add): the results are bit for bit those of the SSE2 build.
pub fn solve_lambda_twist(a: DVec3, b: DVec3, c: DVec3, ab: f64, bc: f64, ca: f64) -> P3pSolutions {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        // SAFETY: the CPU supports AVX2 (checked at run time).
        return unsafe { solve_avx2(a, b, c, ab, bc, ca) };
    }
    solve(a, b, c, ab, bc, ca)
}

/// [`solve`] compiled for AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn solve_avx2(a: DVec3, b: DVec3, c: DVec3, ab: f64, bc: f64, ca: f64) -> P3pSolutions {
    solve(a, b, c, ab, bc, ca)
}

/// The solver proper (see [`solve_lambda_twist`]).
#[inline(always)]
fn solve(a: DVec3, b: DVec3, c: DVec3, ab: f64, bc: f64, ca: f64) -> P3pSolutions {
    let mut out = P3pSolutions::default();
    let Some(pb) = Problem::new_longest_first(a, b, c, ab, bc, ca) else {
        return out;
    };
    let Some(pencil) = Pencil::new(&pb) else {
        return out;
    };
    // (no closures here: they would not be inlined into the AVX2 build)
    let mut fast = false;
    if let Some(r) = dominant_cubic_root(pencil.cubic)
        && let Split::Pair { n, normals } = split(&pencil.member(r), PLANE_PAIR_REL)
    {
        pencil.intersect_pair(&pb, n, normals, pencil.generator_for(r), &mut out);
        fast = true;
    }
    if !fast {
        pencil.solve_fallback(&pb, &mut out);
    }
    out.dedupe_and_sort();
    out
}

// ---------------------------------------------------------------------------------------------
// The pencil
// ---------------------------------------------------------------------------------------------

/// The two generators `D₁, D₂` of the pencil (in the coordinates `μ` of [`Precond`]) and the
/// cubic `det(D₁ + γ D₂)`, oriented so that its leading coefficient is the larger of
/// `det D₁`, `det D₂`.
struct Pencil {
    d1: Sym3,
    d2: Sym3,
    pre: Precond,
    /// Coefficients of the cubic, highest degree first: in `γ` for `D₁ + γ D₂`, or (when
    /// `flip`) in `γ` for `γ D₁ + D₂`.
    cubic: [f64; 4],
    flip: bool,
    /// The relabelling of the problem (see [`Problem::new_longest_first`]): outputs are
    /// rotated back by it.
    rotation: usize,
}

impl Pencil {
    /// `None` when all three rays coincide (no finite solution).
    #[inline(always)]
    fn new(pb: &Problem) -> Option<Self> {
        // Generators pivoting on the longest side, `ab` after the relabelling
        // (`Problem::new_longest_first`): D₁ = s_bc M_ab − s_ab M_bc, D₂ = s_ca M_ab − s_ab M_ca.
        let lam1 = [pb.s[1], -pb.s[0], 0.0];
        let lam2 = [pb.s[2], 0.0, -pb.s[0]];
        let kmax = fmax(fmax(pb.k[0], pb.k[1]), pb.k[2]);
        if !(kmax > 0.0) {
            return None;
        }
        let pre = Precond::new(kmax);
        let d1 = pre.combo(&pb.k, lam1);
        let d2 = pre.combo(&pb.k, lam2);
        // det(D₁ + γ D₂) = det D₁ + tr(adj D₁ D₂) γ + tr(adj D₂ D₁) γ² + det D₂ γ³.
        let (adj1, adj2) = (d1.adj(), d2.adj());
        let k0 = d1.det_with_adj(&adj1);
        let k1 = adj1.tr_prod(&d2);
        let k2 = adj2.tr_prod(&d1);
        let k3 = d2.det_with_adj(&adj2);
        let flip = k3.abs() < k0.abs();
        // (indexing, not `if`: see `problem.rs`)
        let cubic = [[k3, k2, k1, k0], [k0, k1, k2, k3]][flip as usize];
        Some(Self {
            d1,
            d2,
            pre,
            cubic,
            flip,
            rotation: pb.rotation,
        })
    }

    /// The member at root `r` of [`Self::cubic`].
    #[inline(always)]
    fn member(&self, r: f64) -> Sym3 {
        let [s, t] = [[1.0, r], [r, 1.0]][self.flip as usize];
        self.d1.lin(s, &self.d2, t)
    }

    /// The generator whose restriction to a plane of the member `s D₁ + t D₂` at root `r` is
    /// the larger (there `s D₁ = −t D₂`): `D₂` when `|s| ≥ |t|`.
    #[inline(always)]
    fn generator_for(&self, r: f64) -> &Sym3 {
        if (r.abs() <= 1.0) != self.flip {
            &self.d2
        } else {
            &self.d1
        }
    }

    /// Candidates on the two planes `normals[k]·μ = 0` through the line `n`, intersected with
    /// the pencil member `g` (one that does not vanish on them): two root directions per plane,
    /// four lanes of [`Self::candidates`]. (With two real and two complex solutions only one
    /// plane has real directions; the other's lanes are masked, not branched around.)
    #[inline(always)]
    fn intersect_pair(
        &self,
        pb: &Problem,
        n: DVec3,
        normals: [DVec3; 2],
        g: &Sym3,
        out: &mut P3pSolutions,
    ) {
        let gn = g.mul(n);
        let nn = n.dot(gn);
        // w ⊥ n in the plane u^⊥; the restriction to span(n, w). Both planes as two lanes.
        let mut w = [[0.0; 2]; 3];
        let (mut bw, mut cw) = ([0.0; 2], [0.0; 2]);
        for k in 0..2 {
            let u = normals[k];
            let (x, y, z) = (
                u.y * n.z - u.z * n.y,
                u.z * n.x - u.x * n.z,
                u.x * n.y - u.y * n.x,
            );
            (w[0][k], w[1][k], w[2][k]) = (x, y, z);
            bw[k] = x * gn.x + y * gn.y + z * gn.z;
            let gx = g.d[0] * x + g.o[0] * y + g.o[2] * z;
            let gy = g.o[0] * x + g.d[1] * y + g.o[1] * z;
            let gz = g.o[2] * x + g.o[1] * y + g.d[2] * z;
            cw[k] = x * gx + y * gy + z * gz;
        }
        let w0 = DVec3::new(w[0][0], w[1][0], w[2][0]);
        let w1 = DVec3::new(w[0][1], w[1][1], w[2][1]);
        let f0 = BinaryForm::new(nn, bw[0], cw[0]);
        let f1 = BinaryForm::new(nn, bw[1], cw[1]);
        let ([a0, b0], [a1, b1]) = (f0.roots(), f1.roots());
        let (al, be) = ([a0.0, b0.0, a1.0, b1.0], [a0.1, b0.1, a1.1, b1.1]);
        let w = [w0, w0, w1, w1];
        let mut m = [[0.0; 4]; 3];
        for i in 0..4 {
            m[0][i] = al[i] * n.x + be[i] * w[i].x;
            m[1][i] = al[i] * n.y + be[i] * w[i].y;
            m[2][i] = al[i] * n.z + be[i] * w[i].z;
        }
        self.candidates(pb, m, [f0.real, f0.real, f1.real, f1.real], out);
    }

    /// The candidates on up to four directions (coordinates `μ`, as lanes `m[axis][i]`; lane
    /// `i` used where `valid[i]`), computed lane by lane without branches (so that the lanes
    /// vectorise): each signed so that its depths are positive (dropped if they are not,
    /// within [`NEG_DEPTH_REL`]), scaled by `t = √(Σ s_k / Σ Q_k)`, polished where its residual
    /// is above [`POLISH_DONE`](super::POLISH_DONE), accepted (residual at most
    /// [`ACCEPT_RESIDUAL`], depths `> 0`), scaled back to the input's unit and appended to
    /// `out`, which must be empty (it runs once per solve).
    #[inline(always)]
    fn candidates(&self, pb: &Problem, m: [[f64; 4]; 3], valid: [bool; 4], out: &mut P3pSolutions) {
        let (mut l, mut f) = ([[0.0; 4]; 3], [[0.0; 4]; 3]);
        let (mut r, mut ok) = ([0.0; 4], valid);
        let ssum = pb.s[0] + pb.s[1] + pb.s[2];
        let [k0, k1, k2] = [2.0 * pb.k[0], 2.0 * pb.k[1], 2.0 * pb.k[2]];
        let (h1, h2) = self.pre.scales();
        for i in 0..4 {
            // Λ = B μ and its differences (see `Precond::scales`)
            let (c0, u1, u2) = (m[0][i] * S3, h1 * m[1][i], h2 * m[2][i]);
            let d = [c0 + u1 + u2, c0 - u1 + u2, c0 - 2.0 * u2];
            let dif = [2.0 * u1, 3.0 * u2 - u1, -u1 - 3.0 * u2];
            // Σ Λ = √3 μ₀: the sign making the depths' sum positive
            let sg = 1.0f64.copysign(m[0][i]);
            let floor = -NEG_DEPTH_REL * amax3(d[0], d[1], d[2]);
            ok[i] &= !((sg * d[0] < floor) | (sg * d[1] < floor) | (sg * d[2] < floor));
            let q = [
                dif[0] * dif[0] + k0 * d[0] * d[1],
                dif[1] * dif[1] + k1 * d[1] * d[2],
                dif[2] * dif[2] + k2 * d[2] * d[0],
            ];
            let t2 = ssum / (q[0] + q[1] + q[2]);
            ok[i] &= (t2 > 0.0) & (t2 <= f64::MAX);
            let t = sg * t2.sqrt();
            for e in 0..3 {
                l[e][i] = t * d[e];
                f[e][i] = t2 * q[e] - pb.s[e];
            }
            r[i] = pb.rel_max(&[f[0][i], f[1][i], f[2][i]]);
        }
        // Newton only where needed (most candidates are at rounding level already)
        let mut needs = [false; 4];
        for i in 0..4 {
            needs[i] = ok[i] & (r[i] > POLISH_DONE);
        }
        if needs[0] | needs[1] | needs[2] | needs[3] {
            for i in 0..4 {
                if needs[i] {
                    let (p, pr) =
                        pb.polish([l[0][i], l[1][i], l[2][i]], [f[0][i], f[1][i], f[2][i]]);
                    (l[0][i], l[1][i], l[2][i], r[i]) = (p[0], p[1], p[2], pr);
                }
            }
        }
        // back to the input's labels and unit
        let back = (3 - self.rotation) % 3;
        let [lx, ly, lz] = rotate_lanes(l, back);
        let mut take = [false; 4];
        let mut sol = [[0.0; 4]; 3];
        for i in 0..4 {
            let (x, y, z) = (lx[i] * pb.scale, ly[i] * pb.scale, lz[i] * pb.scale);
            // `r` is finite only if `l` is (see `rel_max`); scaling overflows only near f64::MAX
            take[i] = ok[i]
                & (r[i] <= ACCEPT_RESIDUAL)
                & (x > 0.0)
                & (y > 0.0)
                & (z > 0.0)
                & (x + y + z <= f64::MAX);
            (sol[0][i], sol[1][i], sol[2][i]) = (x, y, z);
        }
        // (`out` is empty here, it runs once per solve; starting from `out.len` rather than 0
        // keeps the compiler from specialising the loop below into branches)
        debug_assert!(out.is_empty());
        let mut len = out.len;
        for i in 0..4 {
            // written unconditionally, kept by advancing the length (no branch)
            let slot = len.min(MAX_SOLUTIONS - 1); // len ≤ i ≤ 3: the bound is for the compiler
            out.sols[slot] = Depths {
                x: sol[0][i],
                y: sol[1][i],
                z: sol[2][i],
            };
            out.res[slot] = r[i];
            len += take[i] as usize;
        }
        out.len = len.min(MAX_SOLUTIONS);
    }

    /// Every real root of the cubic, the member that is most clearly a pair of real planes
    /// (the largest `−tr(adj D₀)/‖D₀‖²`: the product of its two non-zero eigenvalues over its
    /// squared norm), split with the double-plane and single-line cases: for the inputs the
    /// fast path leaves (a dominant member near a double plane or numerically not a real pair).
    #[cold]
    #[inline(never)]
    fn solve_fallback(&self, pb: &Problem, out: &mut P3pSolutions) {
        let [c0, c1, c2, c3] = self.cubic;
        let roots = poly::solve_cubic(c0, c1, c2, c3);
        let mut best: Option<(Sym3, &Sym3, f64, f64)> = None;
        let mut consider = |m: Sym3, g| {
            let f2 = m.frob2();
            if !(f2 > 0.0 && f2.is_finite()) {
                return;
            }
            let a = m.adj();
            let num = -(a.d[0] + a.d[1] + a.d[2]);
            // score num / f2 with f2 > 0, compared by cross-multiplying
            if best.is_none_or(|(_, _, bn, bf)| num * bf > bn * f2) {
                best = Some((m, g, num, f2));
            }
        };
        for &r in roots.iter() {
            consider(self.member(r), self.generator_for(r));
        }
        if roots.is_empty() {
            // The pencil is degenerate throughout (det vanishes identically): any member is.
            consider(self.d1, &self.d2);
            consider(self.d2, &self.d1);
        }
        let Some((d0, g, _, _)) = best else {
            return;
        };
        match split(&d0, RANK1_REL) {
            Split::Pair { n, normals } => self.intersect_pair(pb, n, normals, g, out),
            Split::Double(p) => {
                let (e1, e2) = onb(p);
                let (ge1, ge2) = (g.mul(e1), g.mul(e2));
                let form = BinaryForm::new(e1.dot(ge1), e1.dot(ge2), e2.dot(ge2));
                let [a, b] = form.roots();
                let dirs = [a.0 * e1 + a.1 * e2, b.0 * e1 + b.1 * e2, e1, e1];
                self.candidates(pb, lanes(dirs), [form.real, form.real, false, false], out);
            }
            Split::Line(n) => self.candidates(pb, lanes([n; 4]), [true, false, false, false], out),
            Split::None => {}
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The split of a degenerate member
// ---------------------------------------------------------------------------------------------

/// A degenerate member of the pencil, split (see [`split`]).
enum Split {
    /// Two real planes `normals[k]·μ = 0` meeting in the line `n`.
    Pair { n: DVec3, normals: [DVec3; 2] },
    /// A double plane `p·μ = 0` (rank one).
    Double(DVec3),
    /// A semidefinite member: two complex planes meeting in the real line `n`.
    Line(DVec3),
    /// Zero or not finite.
    None,
}

/// Splits a degenerate member `D₀` (rank two or less).
///
/// For a pair of real planes, `D₀ = p qᵀ + q pᵀ` and `−adj D₀ = n nᵀ` with `n = p × q` (the
/// planes' common line); since `[n]ₓ = q pᵀ − p qᵀ`, `D₀ + [n]ₓ = 2 q pᵀ` has rank one, its
/// rows along `p` and its columns along `q` (Ding et al. 2023's adjoint split). With `k` the
/// largest diagonal entry of `−adj D₀`, its column `k` is `n n_k` and its entry `n_k²`; so
/// `√(n_k²) D₀ + [n n_k]ₓ = |n_k| (D₀ ± [n]ₓ)` is that rank-one matrix up to a factor, with no
/// division. The normals are its row and its column of largest norm, the line is `n n_k`. It
/// is taken when `n_k²` exceeds `pair_rel · ‖D₀‖²` (Frobenius), i.e. the planes are that
/// clearly apart. Otherwise: `adj D₀` below [`RANK1_REL`]` · ‖D₀‖²` throughout is a double plane
/// (its largest row the normal); else `D₀` is semidefinite and only the line `n` (the largest
/// row of `adj D₀`) can carry a real solution.
#[inline(always)]
fn split(d0: &Sym3, pair_rel: f64) -> Split {
    let adj = d0.adj();
    let f2 = d0.frob2();
    let b = [-adj.d[0], -adj.d[1], -adj.d[2]];
    let k = argmax3(b);
    let bk = b[k];
    if bk > pair_rel * f2 && bk <= f64::MAX {
        // n = −adj row k (= n n_k)
        let n = -[adj.row(0), adj.row(1), adj.row(2)][k];
        let sq = bk.sqrt();
        let [a, bb, c] = [d0.d[0] * sq, d0.d[1] * sq, d0.d[2] * sq];
        let [x, y, z] = [d0.o[0] * sq, d0.o[1] * sq, d0.o[2] * sq]; // m01, m12, m02
        let rows = [
            DVec3::new(a, x - n.z, z + n.y),
            DVec3::new(x + n.z, bb, y - n.x),
            DVec3::new(z - n.y, y + n.x, c),
        ];
        let cols = [
            DVec3::new(rows[0].x, rows[1].x, rows[2].x),
            DVec3::new(rows[0].y, rows[1].y, rows[2].y),
            DVec3::new(rows[0].z, rows[1].z, rows[2].z),
        ];
        return Split::Pair {
            n,
            normals: [largest(rows), largest(cols)],
        };
    }
    if !(f2 > 0.0 && f2.is_finite()) {
        return Split::None;
    }
    let amax = amax3(adj.d[0], adj.d[1], adj.d[2]);
    if !(amax > RANK1_REL * f2) {
        // Rank one: D₀ = ±p pᵀ, the double plane p·μ = 0.
        let rn = [0, 1, 2].map(|t| d0.row(t).length_squared());
        let r = ((rn[1] > rn[0]) & (rn[1] >= rn[2])) as usize
            + 2 * ((rn[2] > rn[0]) & (rn[2] > rn[1])) as usize;
        let p = d0.row(r).normalize_or_zero();
        return if p == DVec3::ZERO {
            Split::None
        } else {
            Split::Double(p)
        };
    }
    let an = [0, 1, 2].map(|t| adj.row(t).length_squared());
    let r = ((an[1] > an[0]) & (an[1] >= an[2])) as usize
        + 2 * ((an[2] > an[0]) & (an[2] > an[1])) as usize;
    Split::Line(adj.row(r).normalize_or_zero())
}

/// The vector of largest norm of three (the first of equal ones), without a branch.
#[inline(always)]
fn largest(v: [DVec3; 3]) -> DVec3 {
    let n = [
        v[0].length_squared(),
        v[1].length_squared(),
        v[2].length_squared(),
    ];
    v[argmax3(n)]
}

/// Four vectors as lanes `[axis][i]`.
#[inline(always)]
fn lanes(v: [DVec3; 4]) -> [[f64; 4]; 3] {
    [
        [v[0].x, v[1].x, v[2].x, v[3].x],
        [v[0].y, v[1].y, v[2].y, v[3].y],
        [v[0].z, v[1].z, v[2].z, v[3].z],
    ]
}

/// The lanes of three depths rotated by `r` places (`r < 3`: lane by lane `v'[e] = v[(e + r) % 3]`).
#[inline(always)]
fn rotate_lanes(l: [[f64; 4]; 3], r: usize) -> [[f64; 4]; 3] {
    [l[r % 3], l[(r + 1) % 3], l[(r + 2) % 3]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::SplitMix64;

    /// A random instance: unit rays within 60° of +z, depths 0.5–50 (log-uniform), the sides
    /// measured from the points; returns (rays, sides, true depths).
    fn instance(rng: &mut SplitMix64) -> ([DVec3; 3], [f64; 3], [f64; 3]) {
        let cos_max = 0.5;
        let mut dir = || loop {
            let v = DVec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(0.0, 1.0),
            );
            let l = v.length();
            if l > 1e-3 && l <= 1.0 && v.z / l >= cos_max {
                return v / l;
            }
        };
        let rays = [dir(), dir(), dir()];
        let depths = [(); 3].map(|_| (0.5f64.ln() + (100f64.ln()) * rng.unit()).exp());
        let p = [0, 1, 2].map(|i| rays[i] * depths[i]);
        let sides = [
            (p[0] - p[1]).length(),
            (p[1] - p[2]).length(),
            (p[2] - p[0]).length(),
        ];
        (rays, sides, depths)
    }

    fn found(sols: &P3pSolutions, depths: [f64; 3]) -> bool {
        sols.iter().any(|d| {
            let e = [d.x, d.y, d.z];
            (0..3).all(|j| ((e[j] - depths[j]) / depths[j]).abs() <= 1e-6)
        })
    }

    /// The AVX2 build (taken on CPUs that have it) returns the portable build's results bit
    /// for bit: the same solutions, residuals and order.
    #[test]
    fn avx2_build_matches_the_portable_one() {
        let mut rng = SplitMix64::new(0xA7C2);
        for _ in 0..20_000 {
            let ([a, b, c], [ab, bc, ca], _) = instance(&mut rng);
            let (x, y) = (
                solve_lambda_twist(a, b, c, ab, bc, ca),
                solve(a, b, c, ab, bc, ca),
            );
            let bits = |s: &P3pSolutions| {
                let mut v: Vec<u64> = s
                    .iter()
                    .flat_map(|d| [d.x, d.y, d.z].map(f64::to_bits))
                    .collect();
                v.extend(s.residuals().iter().map(|r| r.to_bits()));
                v
            };
            assert_eq!(bits(&x), bits(&y), "{x:?} vs {y:?}");
        }
    }

    /// The fallback path alone (every root of the cubic, the best-separated member) finds
    /// the true depths, so the inputs the fast path hands it are in good hands.
    #[test]
    fn fallback_alone_finds_the_true_depths() {
        let mut rng = SplitMix64::new(0xFA11);
        for _ in 0..5_000 {
            let ([a, b, c], [ab, bc, ca], depths) = instance(&mut rng);
            let pb = Problem::new_longest_first(a, b, c, ab, bc, ca).unwrap();
            let pencil = Pencil::new(&pb).unwrap();
            let mut out = P3pSolutions::default();
            pencil.solve_fallback(&pb, &mut out);
            out.dedupe_and_sort();
            assert!(found(&out, depths), "{depths:?} not in {out:?}");
        }
    }

    /// Relabelling the vertices cyclically relabels the solutions (the solver relabels
    /// internally so that the longest side comes first; this checks the way back).
    #[test]
    fn relabelled_vertices_relabel_the_depths() {
        let mut rng = SplitMix64::new(0x2E1A);
        for _ in 0..5_000 {
            let ([a, b, c], [ab, bc, ca], depths) = instance(&mut rng);
            let s0 = solve_lambda_twist(a, b, c, ab, bc, ca);
            let s1 = solve_lambda_twist(b, c, a, bc, ca, ab);
            assert!(found(&s0, depths) && found(&s1, [depths[1], depths[2], depths[0]]));
            assert_eq!(s0.len(), s1.len(), "{s0:?} vs {s1:?}");
            for d in s0.iter() {
                let close = s1.iter().any(|e| {
                    [(d.y, e.x), (d.z, e.y), (d.x, e.z)]
                        .iter()
                        .all(|(p, q)| ((p - q) / p).abs() <= 1e-9)
                });
                assert!(close, "{d:?} missing from {s1:?}");
            }
        }
    }

    /// `split` of a known pair of planes returns their normals (in some order) and their common
    /// line; a double plane and a semidefinite member take their own cases.
    #[test]
    fn split_recovers_planes() {
        let sym = |m: [[f64; 3]; 3]| Sym3 {
            d: [m[0][0], m[1][1], m[2][2]],
            o: [m[0][1], m[1][2], m[0][2]],
        };
        let outer =
            |p: DVec3, q: DVec3| [0, 1, 2].map(|i| [0, 1, 2].map(|j| p[i] * q[j] + q[i] * p[j]));
        let parallel = |u: DVec3, v: DVec3| u.cross(v).length() <= 1e-12 * u.length() * v.length();
        let mut rng = SplitMix64::new(0x5B17);
        for _ in 0..1_000 {
            let mut v = || {
                DVec3::new(
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-1.0, 1.0),
                )
            };
            let (p, q) = (v(), v());
            match split(&sym(outer(p, q)), PLANE_PAIR_REL) {
                Split::Pair { n, normals } => {
                    assert!(parallel(n, p.cross(q)), "line {n} for {p} {q}");
                    let [u, w] = normals;
                    assert!(
                        (parallel(u, p) && parallel(w, q)) || (parallel(u, q) && parallel(w, p)),
                        "{u} {w} for {p} {q}"
                    );
                }
                _ => panic!("no pair for {p} {q}"),
            }
            // p pᵀ (= outer(p, p)/2): the double plane p·μ = 0
            match split(&sym(outer(p, p)), PLANE_PAIR_REL) {
                Split::Double(n) => assert!(parallel(n, p), "{n} for {p}"),
                _ => panic!("no double plane for {p}"),
            }
            // p pᵀ + q qᵀ: semidefinite, real only on the line p × q
            let m = outer(p, p);
            let m2 = outer(q, q);
            let sum = [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[i][j] + m2[i][j]));
            match split(&sym(sum), PLANE_PAIR_REL) {
                Split::Line(n) => assert!(parallel(n, p.cross(q)), "{n} for {p} {q}"),
                _ => panic!("no line for {p} {q}"),
            }
        }
    }
}
