//! Unit tests of the P3P solvers' internals (the stress and near-degenerate tests of the public
//! solvers are `tests/p3p_stress.rs`).

use glam::DVec3;

use super::problem::Problem;
use super::sym3::Sym3;

#[test]
fn sym3_det_adj_consistent() {
    let m = Sym3 {
        d: [1.3, -0.7, 2.1],
        o: [0.4, -1.1, 0.25],
    };
    let adj = m.adj();
    // A adj(A) = det(A) I: check the diagonal via rows.
    let det = m.det();
    for i in 0..3 {
        let v = m.row(i).dot(adj.row(i));
        assert!((v - det).abs() < 1e-12, "row {i}: {v} vs {det}");
    }
    // det(A + tB) cubic coefficients.
    let n = Sym3 {
        d: [0.2, 0.9, -0.4],
        o: [-0.3, 0.6, 0.8],
    };
    let t = 0.37;
    let lhs = m.lin(1.0, &n, t).det();
    let rhs = m.det() + t * m.adj().tr_prod(&n) + t * t * n.adj().tr_prod(&m) + t * t * t * n.det();
    assert!((lhs - rhs).abs() < 1e-12, "{lhs} vs {rhs}");
}

#[test]
fn newton_step_solves_linear_system() {
    // Check the Cramer formulas by one step from a perturbed exact solution: the
    // residual must drop quadratically.
    let a = DVec3::new(0.1, 0.0, 1.0);
    let b = DVec3::new(-0.2, 0.3, 1.0);
    let c = DVec3::new(0.25, -0.15, 1.0);
    let (x, y, z) = (3.0, 4.0, 2.5);
    let (pa, pbp, pc) = (a.normalize() * x, b.normalize() * y, c.normalize() * z);
    let pr = Problem::new(
        a,
        b,
        c,
        (pa - pbp).length(),
        (pbp - pc).length(),
        (pc - pa).length(),
    )
    .unwrap();
    let s = pr.scale;
    let l = [
        x / s * (1.0 + 1e-4),
        y / s * (1.0 - 2e-4),
        z / s * (1.0 + 1e-4),
    ];
    let r0 = pr.residual(&l);
    let (_, r1) = pr.polish(l, pr.f(&l));
    assert!(r0 > 1e-5 && r1 < 1e-14, "r0 {r0:e} r1 {r1:e}");
}
