//! The default solver's small linear algebra: symmetric 3×3 matrices ([`Sym3`]), the
//! preconditioned coordinates `μ` the pencil is formed in ([`Precond`]), the roots of a binary
//! quadratic form as homogeneous directions ([`BinaryForm`]) and an orthonormal basis of a
//! plane ([`onb`]).

// `!(x > y)` is used on purpose: it is true for NaN, which must take the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use glam::DVec3;

use super::DOUBLE_ROOT_REL;
use super::problem::{amax3, fmax};

/// Symmetric 3×3 matrix: diagonal `d = (m00, m11, m22)`, off-diagonal `o = (m01, m12, m02)`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Sym3 {
    /// The diagonal `(m00, m11, m22)`.
    pub d: [f64; 3],
    /// The off-diagonal `(m01, m12, m02)`.
    pub o: [f64; 3],
}

impl Sym3 {
    /// `det A`, by its first row and the first column of `adj A`.
    #[inline(always)]
    pub fn det_with_adj(&self, adj: &Sym3) -> f64 {
        self.d[0] * adj.d[0] + self.o[0] * adj.o[0] + self.o[2] * adj.o[2]
    }

    /// `det A` (for tests; the solver uses [`Self::det_with_adj`]).
    #[cfg(test)]
    pub fn det(&self) -> f64 {
        self.det_with_adj(&self.adj())
    }

    /// The adjugate (transposed cofactor matrix), symmetric like `A`.
    #[inline(always)]
    pub fn adj(&self) -> Sym3 {
        let [a, b, c] = self.d;
        let [x, y, z] = self.o;
        Sym3 {
            d: [b * c - y * y, a * c - z * z, a * b - x * x],
            o: [z * y - x * c, x * z - a * y, x * y - b * z],
        }
    }

    /// `tr(A B)` for symmetric `A`, `B`.
    #[inline(always)]
    pub fn tr_prod(&self, o: &Sym3) -> f64 {
        self.d[0] * o.d[0]
            + self.d[1] * o.d[1]
            + self.d[2] * o.d[2]
            + 2.0 * (self.o[0] * o.o[0] + self.o[1] * o.o[1] + self.o[2] * o.o[2])
    }

    /// `s A + t B`.
    #[inline(always)]
    pub fn lin(&self, s: f64, o: &Sym3, t: f64) -> Sym3 {
        Sym3 {
            d: [
                s * self.d[0] + t * o.d[0],
                s * self.d[1] + t * o.d[1],
                s * self.d[2] + t * o.d[2],
            ],
            o: [
                s * self.o[0] + t * o.o[0],
                s * self.o[1] + t * o.o[1],
                s * self.o[2] + t * o.o[2],
            ],
        }
    }

    /// Squared Frobenius norm.
    #[inline(always)]
    pub fn frob2(&self) -> f64 {
        self.tr_prod(self)
    }

    /// Row (= column) `i`.
    #[inline(always)]
    pub fn row(&self, i: usize) -> DVec3 {
        let [a, b, c] = self.d;
        let [x, y, z] = self.o;
        match i {
            0 => DVec3::new(a, x, z),
            1 => DVec3::new(x, b, y),
            _ => DVec3::new(z, y, c),
        }
    }

    /// `A v`.
    #[inline(always)]
    pub fn mul(&self, v: DVec3) -> DVec3 {
        DVec3::new(
            self.d[0] * v.x + self.o[0] * v.y + self.o[2] * v.z,
            self.o[0] * v.x + self.d[1] * v.y + self.o[1] * v.z,
            self.o[2] * v.x + self.o[1] * v.y + self.d[2] * v.z,
        )
    }
}

/// Preconditioned coordinates `μ` with `Λ = B μ`, `B = [u₀/σ, u₁, u₂]`, `u₀ = (1,1,1)/√3`,
/// `u₁ = (1,−1,0)/√2`, `u₂ = (1,1,−2)/√6`, `σ = √max_k(1 − cos)`: for a narrow field of view
/// the depths are nearly equal, the common part `u₀·Λ` is large and the conics' `u₀`
/// entries are `O(1 − cos)`; scaling by `σ` makes every entry and every solution coordinate
/// `O(1)`, so the pencil's degenerate member and its split keep full relative accuracy.
/// (For wide fields of view `σ = O(1)` and this is just a rotation.)
///
/// In code `B = [u₀, σu₁, σu₂] = σ [u₀/σ, u₁, u₂]`: the same directions and a pencil scaled by
/// `σ²`, with no division.
#[derive(Clone, Copy)]
pub(super) struct Precond {
    sigma: f64,
    sigma2: f64,
}

/// `1/√6`.
const S6: f64 = 0.408_248_290_463_863_1;
/// `1/√3`.
pub(super) const S3: f64 = 0.577_350_269_189_625_8;
/// `1/(3√2)`.
const S18: f64 = 0.235_702_260_395_515_84;
/// `√3/2` (`= (1/√2)·(3/√6)`).
const HALF_SQRT3: f64 = 0.866_025_403_784_438_6;

impl Precond {
    /// The coordinates for the largest `1 − cos` of the three ray pairs, `kmax > 0`.
    #[inline(always)]
    pub fn new(kmax: f64) -> Self {
        Self {
            sigma: kmax.sqrt(),
            sigma2: kmax,
        }
    }

    /// `Σ λ_k M_k` in the coordinates `μ`: `Bᵀ (Σ λ_k M_k) B`, with `k` the three `1 − cos`.
    ///
    /// `M_k = d dᵀ + k_k (e_p e_qᵀ + e_q e_pᵀ)` with `d = e_p − e_q`; `d ⊥ (1, 1, 1)`, so the
    /// `d dᵀ` parts have an exactly zero first row and column in the `μ` basis and are formed
    /// only on the difference block; the small-angle terms `k_k` enter without cancellation.
    #[inline(always)]
    pub fn combo(&self, k: &[f64; 3], lam: [f64; 3]) -> Sym3 {
        // Difference part R = Σ λ_k d_k d_kᵀ on the (u1, u2) block: d_ab·u = (√2, 0),
        // d_bc·u = (−1/√2, 3/√6), d_ca·u = (−1/√2, −3/√6).
        let r11 = 2.0 * lam[0] + 0.5 * (lam[1] + lam[2]);
        let r12 = -HALF_SQRT3 * (lam[1] - lam[2]);
        let r22 = 1.5 * (lam[1] + lam[2]);
        // Small-angle part K: zero diagonal, K_pq = λ_k k_k. Its congruence with the
        // orthonormal U = [u0 u1 u2], written out (u_iᵀ K u_j = Σ_{p<q} K_pq (u_ip u_jq + u_iq u_jp)).
        let kab = lam[0] * k[0];
        let kbc = lam[1] * k[1];
        let kca = lam[2] * k[2];
        let k00 = (2.0 / 3.0) * (kab + kbc + kca);
        let k01 = (kca - kbc) * S6;
        let k02 = (2.0 * kab - kbc - kca) * S18;
        let k11 = -kab;
        let k12 = (kbc - kca) * S3;
        let k22 = (kab - 2.0 * (kbc + kca)) * (1.0 / 3.0);
        // B = [u0, σ u1, σ u2] (σ² times the congruence with [u0/σ, u1, u2]: the same pencil)
        let (sg, s2) = (self.sigma, self.sigma2);
        Sym3 {
            d: [k00, s2 * (r11 + k11), s2 * (r22 + k22)],
            o: [k01 * sg, s2 * (r12 + k12), k02 * sg],
        }
    }

    /// `(σ/√2, σ/√6)`: with `c₀ = μ₀/√3`, `u₁ = μ₁ σ/√2`, `u₂ = μ₂ σ/√6`, the depths of the
    /// direction `μ` are `Λ = B μ = (c₀ + u₁ + u₂, c₀ − u₁ + u₂, c₀ − 2u₂)` and their
    /// differences `(Λ₀ − Λ₁, Λ₁ − Λ₂, Λ₂ − Λ₀) = (2u₁, 3u₂ − u₁, −u₁ − 3u₂)`, formed from the
    /// difference part alone (no cancellation for nearly equal depths).
    #[inline(always)]
    pub fn scales(&self) -> (f64, f64) {
        (
            self.sigma * core::f64::consts::FRAC_1_SQRT_2,
            self.sigma * S6,
        )
    }
}

/// Orthonormal basis of `n^⊥` for unit `n` (Duff et al. 2017, branch-free up to the sign).
#[inline(always)]
pub(super) fn onb(n: DVec3) -> (DVec3, DVec3) {
    let sign = 1.0f64.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (
        DVec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x),
        DVec3::new(b, sign + n.y * n.y * a, -n.y),
    )
}

/// [`BinaryForm`] skips normalising its coefficients when their largest magnitude is within
/// these bounds (squares and products then stay far from overflow and underflow).
const BINARY_UNSCALED_MIN: f64 = 1e-100;
/// See [`BINARY_UNSCALED_MIN`].
const BINARY_UNSCALED_MAX: f64 = 1e100;

/// A binary quadratic form `A α² + 2B αβ + C β²` prepared for its roots: the coefficients
/// (normalised by the largest only if their squares could leave the range of `f64`) and the
/// discriminant `B² − AC`.
#[derive(Clone, Copy)]
pub(super) struct BinaryForm {
    a: f64,
    b: f64,
    c: f64,
    disc: f64,
    /// `true` when the form has real root directions: coefficients finite and not all zero, the
    /// discriminant at least `−`[`DOUBLE_ROOT_REL`]` · max(B², |AC|)`.
    pub real: bool,
}

impl BinaryForm {
    /// The form `a α² + 2b αβ + c β²` with its discriminant `b² − ac` and the [`Self::real`]
    /// decision.
    #[inline(always)]
    pub fn new(a: f64, b: f64, c: f64) -> Self {
        let m = amax3(a, b, c);
        // The roots are homogeneous, so the coefficients need no normalising unless their
        // squares could leave the range of f64 (never for the solver's O(1) forms; the branch
        // is for safety and predictable).
        let (a, b, c) = if (BINARY_UNSCALED_MIN..=BINARY_UNSCALED_MAX).contains(&m) {
            (a, b, c)
        } else {
            let inv = 1.0 / m;
            (a * inv, b * inv, c * inv)
        };
        let (bb, ac) = (b * b, a * c);
        let disc = bb - ac;
        // The band is relative to the terms of the discriminant, so it does not depend on the
        // scales of the two basis vectors. (A NaN or ∞ anywhere makes the disc comparison or
        // the range check fail.)
        let real = (disc >= -DOUBLE_ROOT_REL * fmax(bb, ac.abs())) & (m > 0.0) & (m <= f64::MAX);
        Self {
            a,
            b,
            c,
            disc,
            real,
        }
    }

    /// The two root directions `(α, β)` as homogeneous pairs (no division), for a form that
    /// is [`Self::real`]: `(q, A)` and `(C, q)` with `q = −(B + sign(B)√max(B² − AC, 0))`. A
    /// double root (within [`DOUBLE_ROOT_REL`]) comes twice, up to scale. When `q = 0` (then
    /// `B = 0` and `AC = 0` within the band: a double root on an axis) both are that axis.
    #[inline(always)]
    pub fn roots(&self) -> [(f64, f64); 2] {
        let Self { a, b, c, disc, .. } = *self;
        let q = -(b + fmax(disc, 0.0).sqrt().copysign(b));
        if q == 0.0 {
            let axis = if a.abs() >= c.abs() {
                (0.0, 1.0)
            } else {
                (1.0, 0.0)
            };
            return [axis, axis];
        }
        [(q, a), (c, q)]
    }
}
