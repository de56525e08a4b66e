//! Stress and near-degenerate tests of the P3P depth solvers (`geom::p3p`).
//!
//! Random instances: a triangle with sides in [0.1, 10] of varied shape (random, nearly
//! equilateral/isosceles, slivers, strongly obtuse), placed at a random pose so that every
//! depth is in [0.1, 100] and every ray lies within 60° of the view axis (a 120° field of
//! view). The sides are measured from the placed 3-D points, so the true depths solve the
//! problem up to rounding. Success means: some returned solution matches the true depths to
//! 1e-6 relative (per depth). Independently of success, every returned solution must
//! satisfy the three equations to 1e-8 relative (checked geometrically here, not with the
//! library's `residual`) and be finite and positive.

// `!(x > y)` is deliberate: true for NaN.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod common;

use common::draw::{SplitMix64, log_range, rotation};
use glam::DVec3;
use slidecast::geom::p3p::{self, Depths, P3pSolutions};

/// Required match of the true depths (relative, per depth).
const TRUTH_REL: f64 = 1e-6;
/// Required equation residual of every output (relative to each squared side).
const OUTPUT_RESIDUAL: f64 = 1e-8;

/// One instance: unit rays, sides, true depths.
#[derive(Clone, Copy, Debug)]
struct Instance {
    rays: [DVec3; 3],
    sides: [f64; 3], // |AB|, |BC|, |CA|
    depths: [f64; 3],
    /// Triangle family (0 arbitrary, 1 near-equilateral, 2 sliver, 3 obtuse), for diagnostics.
    kind: u8,
}

/// A random planar triangle (in the xy-plane) with sides in [0.1, 10].
fn random_triangle(rng: &mut SplitMix64) -> ([DVec3; 3], u8) {
    loop {
        let kind = rng.unit();
        let p = if kind < 0.7 {
            // Arbitrary shape.
            [
                DVec3::new(rng.unit(), rng.unit(), 0.0),
                DVec3::new(rng.unit(), rng.unit(), 0.0),
                DVec3::new(rng.unit(), rng.unit(), 0.0),
            ]
        } else if kind < 0.8 {
            // Nearly equilateral / isosceles.
            let h = rng.range(0.3, 1.5) * 3f64.sqrt() / 2.0;
            [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(rng.range(0.4, 0.6), h, 0.0),
            ]
        } else if kind < 0.9 {
            // Sliver: apex near the base line, heights down to 1e-3 of the base.
            let h = log_range(rng, 1e-3, 0.1);
            [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(rng.range(0.0, 1.0), h, 0.0),
            ]
        } else {
            // Strongly obtuse: apex beyond the base's end.
            let h = log_range(rng, 1e-2, 0.5);
            [
                DVec3::new(0.0, 0.0, 0.0),
                DVec3::new(1.0, 0.0, 0.0),
                DVec3::new(rng.range(1.05, 3.0), h, 0.0),
            ]
        };
        let l = [
            (p[0] - p[1]).length(),
            (p[1] - p[2]).length(),
            (p[2] - p[0]).length(),
        ];
        let lmax = l[0].max(l[1]).max(l[2]);
        let lmin = l[0].min(l[1]).min(l[2]);
        if !(lmin > 0.0) {
            continue;
        }
        let target = log_range(rng, 0.1, 10.0);
        let s = target / lmax;
        if lmin * s < 0.1 {
            continue;
        }
        let c = (p[0] + p[1] + p[2]) / 3.0;
        let kind = if kind < 0.7 {
            0
        } else if kind < 0.8 {
            1
        } else if kind < 0.9 {
            2
        } else {
            3
        };
        return ([(p[0] - c) * s, (p[1] - c) * s, (p[2] - c) * s], kind);
    }
}

/// A random instance: eye at the origin, view axis +z, depths in [0.1, 100], rays within 60°.
fn random_instance(rng: &mut SplitMix64) -> Instance {
    let cos_max = 60f64.to_radians().cos();
    let (tri, kind) = random_triangle(rng);
    loop {
        let rot = rotation(rng);
        // Centroid direction within the cone, distance log-uniform.
        let ct = rng.range(cos_max, 1.0);
        let st = (1.0 - ct * ct).sqrt();
        let ph = rng.range(0.0, core::f64::consts::TAU);
        let dir = DVec3::new(st * ph.cos(), st * ph.sin(), ct);
        let dist = log_range(rng, 0.1, 100.0);
        let pts = [
            rot * tri[0] + dir * dist,
            rot * tri[1] + dir * dist,
            rot * tri[2] + dir * dist,
        ];
        let depths = [pts[0].length(), pts[1].length(), pts[2].length()];
        let ok = (0..3)
            .all(|i| depths[i] >= 0.1 && depths[i] <= 100.0 && pts[i].z / depths[i] >= cos_max);
        if !ok {
            continue;
        }
        return Instance {
            rays: [pts[0] / depths[0], pts[1] / depths[1], pts[2] / depths[2]],
            sides: [
                (pts[0] - pts[1]).length(),
                (pts[1] - pts[2]).length(),
                (pts[2] - pts[0]).length(),
            ],
            depths,
            kind,
        };
    }
}

/// Geometric residual: max over sides of | |X−Y|² − side² | / side².
fn geometric_residual(inst: &Instance, d: &Depths) -> f64 {
    let p = [inst.rays[0] * d.x, inst.rays[1] * d.y, inst.rays[2] * d.z];
    let mut r: f64 = 0.0;
    for (e, (i, j)) in [(0, 1), (1, 2), (2, 0)].into_iter().enumerate() {
        let s2 = inst.sides[e] * inst.sides[e];
        r = r.max(((p[i] - p[j]).length_squared() - s2).abs() / s2);
    }
    r
}

fn truth_error(inst: &Instance, d: &Depths) -> f64 {
    let t = inst.depths;
    ((d.x - t[0]) / t[0])
        .abs()
        .max(((d.y - t[1]) / t[1]).abs())
        .max(((d.z - t[2]) / t[2]).abs())
}

fn solve(which: Solver, inst: &Instance) -> P3pSolutions {
    let [a, b, c] = inst.rays;
    let [ab, bc, ca] = inst.sides;
    match which {
        Solver::LambdaTwist => p3p::solve_lambda_twist(a, b, c, ab, bc, ca),
        Solver::Quartic => p3p::solve_quartic(a, b, c, ab, bc, ca),
    }
}

#[derive(Clone, Copy, Debug)]
enum Solver {
    LambdaTwist,
    Quartic,
}

#[derive(Debug, Default)]
struct Stats {
    n: usize,
    found: usize,
    bad_outputs: usize,
    non_finite: usize,
    worst_bad_residual: f64,
    solutions: usize,
    miss_by_kind: [usize; 4],
    miss_by_cond: [usize; 20],
    all_by_cond: [usize; 20],
}

/// Estimated relative depth error caused by relative data perturbations of one ε:
/// ‖J⁻¹‖·ε·max|Q terms| / min depth, J the Jacobian of the equations at the true depths.
fn condition(inst: &Instance) -> f64 {
    let [x, y, z] = inst.depths;
    let cab = inst.rays[0].dot(inst.rays[1]);
    let cbc = inst.rays[1].dot(inst.rays[2]);
    let cca = inst.rays[2].dot(inst.rays[0]);
    let j = glam::DMat3::from_cols(
        DVec3::new(2.0 * (x - cab * y), 0.0, 2.0 * (x - cca * z)),
        DVec3::new(2.0 * (y - cab * x), 2.0 * (y - cbc * z), 0.0),
        DVec3::new(0.0, 2.0 * (z - cbc * y), 2.0 * (z - cca * x)),
    );
    let inv = j.inverse();
    let n = inv
        .x_axis
        .abs()
        .max(inv.y_axis.abs())
        .max(inv.z_axis.abs())
        .max_element()
        * 3.0;
    let m = x.max(y).max(z);
    let r = n * f64::EPSILON * 2.0 * m * m / x.min(y).min(z);
    if r.is_finite() { r } else { 1.0 }
}

fn stress(which: Solver, seed: u64, n: usize) -> Stats {
    let mut rng = SplitMix64::new(seed);
    let mut st = Stats {
        n,
        ..Default::default()
    };
    let mut printed = 0;
    for _ in 0..n {
        let inst = random_instance(&mut rng);
        let sols = solve(which, &inst);
        st.solutions += sols.len();
        let mut best = f64::INFINITY;
        for d in sols.iter() {
            if !(d.x.is_finite()
                && d.y.is_finite()
                && d.z.is_finite()
                && d.x > 0.0
                && d.y > 0.0
                && d.z > 0.0)
            {
                st.non_finite += 1;
                continue;
            }
            let r = geometric_residual(&inst, d);
            if !(r <= OUTPUT_RESIDUAL) {
                st.bad_outputs += 1;
                st.worst_bad_residual = st.worst_bad_residual.max(r);
            }
            best = best.min(truth_error(&inst, d));
        }
        if best <= TRUTH_REL {
            st.found += 1;
        } else {
            st.miss_by_kind[inst.kind as usize] += 1;
            let c = condition(&inst);
            let b = (c.log10().floor().max(-16.0) + 16.0) as usize;
            st.miss_by_cond[b.min(19)] += 1;
        }
        let c = condition(&inst);
        let b = (c.log10().floor().max(-16.0) + 16.0) as usize;
        st.all_by_cond[b.min(19)] += 1;
        if best > TRUTH_REL && printed < 5 && std::env::var_os("P3P_VERBOSE").is_some() {
            printed += 1;
            eprintln!("{which:?} miss (best rel err {best:e}): {inst:?} -> {sols:?}");
        }
    }
    st
}

const N_STRESS: usize = 1_000_000;

#[test]
fn stress_lambda_twist_million() {
    let st = stress(Solver::LambdaTwist, 0x5EED_0001, N_STRESS);
    eprintln!("lambda twist: {st:?}");
    assert_eq!(st.non_finite, 0, "{st:?}");
    assert_eq!(st.bad_outputs, 0, "outputs violating the equations: {st:?}");
    // Measured on this seed: 1 000 000 of 1 000 000 (including the 1 227 instances whose
    // first-order conditioning estimate exceeds 1e-6).
    assert!(
        st.found >= 999_990,
        "true depths found in only {} of {}: {st:?}",
        st.found,
        st.n
    );
}

/// The quartic route works in the raw depth-ratio coordinates (no small-angle
/// preconditioning) and its elimination squares the conditioning: on this seed it finds the
/// true depths in 991 682 of 10⁶ instances (misses concentrate on slivers and strongly
/// obtuse triangles seen from far away, i.e. narrow ray pyramids). Asserted: at least
/// [`QUARTIC_MIN_FOUND`], never a non-solution (outputs pass the same residual filter as the
/// default), never NaN.
#[test]
fn stress_quartic_million() {
    let st = stress(Solver::Quartic, 0x5EED_0001, N_STRESS);
    eprintln!("quartic: {st:?}");
    assert_eq!(st.non_finite, 0, "{st:?}");
    assert_eq!(st.bad_outputs, 0, "outputs violating the equations: {st:?}");
    assert!(
        st.found >= QUARTIC_MIN_FOUND,
        "true depths found in only {} of {}: {st:?}",
        st.found,
        st.n
    );
}

/// Documented lower bound for the quartic route's success count over 10⁶ instances.
const QUARTIC_MIN_FOUND: usize = 991_000;

// ---------------------------------------------------------------------------------------------
// Named near-degenerate configurations
// ---------------------------------------------------------------------------------------------

fn instance_from(eye: DVec3, pts: [DVec3; 3]) -> Instance {
    let v = [pts[0] - eye, pts[1] - eye, pts[2] - eye];
    let depths = [v[0].length(), v[1].length(), v[2].length()];
    Instance {
        rays: [v[0] / depths[0], v[1] / depths[1], v[2] / depths[2]],
        sides: [
            (pts[0] - pts[1]).length(),
            (pts[1] - pts[2]).length(),
            (pts[2] - pts[0]).length(),
        ],
        depths,
        kind: 0,
    }
}

/// Checks every output of both solvers (finite, positive, residual ≤ 1e-8) and returns, per
/// solver, (number of solutions, best relative error against the true depths).
fn check_both(inst: &Instance) -> [(usize, f64); 2] {
    let mut res = [(0, 0.0); 2];
    for (i, which) in [Solver::LambdaTwist, Solver::Quartic]
        .into_iter()
        .enumerate()
    {
        let sols = solve(which, inst);
        let mut best = f64::INFINITY;
        for d in sols.iter() {
            assert!(
                d.x > 0.0
                    && d.y > 0.0
                    && d.z > 0.0
                    && d.x.is_finite()
                    && d.y.is_finite()
                    && d.z.is_finite(),
                "{which:?}: {d:?}"
            );
            let r = geometric_residual(inst, d);
            assert!(
                r <= OUTPUT_RESIDUAL,
                "{which:?}: output residual {r:e} for {d:?} ({inst:?})"
            );
            best = best.min(truth_error(inst, d));
        }
        res[i] = (sols.len(), best);
    }
    res
}

/// Eye close to the plane of the triangle (heights 10⁻²…10⁻⁸ of the triangle's size, eye
/// beside the triangle so the rays span < 120°): the rays are nearly coplanar. Both solvers
/// return two solutions, one of them the true depths (measured error ≤ 5e-16 at every
/// height; asserted ≤ 1e-6 for the default solver).
#[test]
fn eye_close_to_triangle_plane() {
    let tri = [
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(0.3, 0.8, 0.0),
    ];
    for h in [1e-2, 1e-4, 1e-6, 1e-8] {
        let inst = instance_from(DVec3::new(-2.0, 0.4, h), tri);
        let [(n_lt, e_lt), (n_q, e_q)] = check_both(&inst);
        eprintln!(
            "plane height {h:e}: lambda twist {n_lt} sols, err {e_lt:e}; quartic {n_q} sols, err {e_q:e}"
        );
        assert!(
            e_lt <= TRUTH_REL,
            "height {h:e}: lambda twist best error {e_lt:e}"
        );
    }
}

/// Obtuse triangles (apex angles 100°…179°) from several poses: the true depths are found by
/// the default solver in every case.
#[test]
fn obtuse_triangles() {
    let mut rng = SplitMix64::new(0x0B7);
    for apex_deg in [100.0f64, 120.0, 150.0, 170.0, 179.0] {
        let t = apex_deg.to_radians();
        // Apex at the origin, legs 1 and 0.7 (all sides ≥ 0.1).
        let tri = [
            DVec3::ZERO,
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.7 * t.cos(), 0.7 * t.sin(), 0.0),
        ];
        for _ in 0..200 {
            let rot = rotation(&mut rng);
            let dist = log_range(&mut rng, 1.0, 50.0);
            let dir = DVec3::new(rng.range(-0.3, 0.3), rng.range(-0.3, 0.3), 1.0).normalize();
            let pts = [
                rot * tri[0] + dir * dist,
                rot * tri[1] + dir * dist,
                rot * tri[2] + dir * dist,
            ];
            let inst = instance_from(DVec3::ZERO, pts);
            let [(_, e_lt), _] = check_both(&inst);
            assert!(
                e_lt <= TRUTH_REL,
                "apex {apex_deg}°: best error {e_lt:e} ({inst:?})"
            );
        }
    }
}

/// Two rays nearly coincident (angles 1e-4…1e-9 rad between the rays to A and B, the
/// vertices at different depths): `x − y ≈ ±|AB|` is still well determined; both solvers
/// return two solutions, one the true depths (measured error ≤ 2e-16; asserted ≤ 1e-6).
#[test]
fn nearly_coincident_rays() {
    for ang in [1e-4f64, 1e-6, 1e-8, 1e-9] {
        let a = DVec3::new(0.0, 0.0, 1.0);
        let b = DVec3::new(ang.sin(), 0.0, ang.cos());
        let pts = [a * 5.0, b * 5.8, DVec3::new(0.6, 0.4, 5.2)];
        let inst = instance_from(DVec3::ZERO, pts);
        let [(n_lt, e_lt), (n_q, e_q)] = check_both(&inst);
        eprintln!(
            "ray angle {ang:e}: lambda twist {n_lt} sols, err {e_lt:e}; quartic {n_q} sols, err {e_q:e}"
        );
        assert!(e_lt <= TRUTH_REL, "angle {ang:e}: best error {e_lt:e}");
    }
}

/// The danger cylinder: the eye on the cylinder through the triangle's circumcircle,
/// perpendicular to its plane. There the true solution is a double root (two solutions
/// merge; the Jacobian is singular), so it is determined only to about √ε. The default
/// solver returns it (once, deduplicated, with 1 or 2 further solutions) to ≤ 1e-7
/// (measured worst 9e-8); slightly off the cylinder (radius ×(1 ± 1e-6)) it returns both
/// nearby solutions separately (3–4 in all), the true one to ≤ 3e-10. The quartic route
/// loses the true solution in 5 of these 27 cases (errors 1e-2…0.2; reported, not asserted).
#[test]
fn danger_cylinder() {
    let rr = 1.3;
    let ang = [0.3f64, 2.1, 4.0];
    let tri = ang.map(|t| DVec3::new(rr * t.cos(), rr * t.sin(), 0.0));
    for phi in [1.0f64, 3.0, 5.5] {
        for h in [0.5, 2.0, 6.0] {
            for scale in [1.0, 1.0 + 1e-6, 1.0 - 1e-6] {
                let eye = DVec3::new(rr * scale * phi.cos(), rr * scale * phi.sin(), h);
                let inst = instance_from(eye, tri);
                let [(n_lt, e_lt), (n_q, e_q)] = check_both(&inst);
                eprintln!(
                    "cylinder phi {phi} h {h} r×{scale}: lambda twist {n_lt} sols, err {e_lt:e}; quartic {n_q} sols, err {e_q:e}"
                );
                assert!(
                    e_lt <= TRUTH_REL,
                    "phi {phi} h {h} scale {scale}: best error {e_lt:e}"
                );
            }
        }
    }
}

/// Right triangles (3-4-5 and 1-1-√2, scaled) from random poses: always found.
#[test]
fn right_triangles() {
    let mut rng = SplitMix64::new(0x345);
    for tri in [
        [
            DVec3::ZERO,
            DVec3::new(0.3, 0.0, 0.0),
            DVec3::new(0.0, 0.4, 0.0),
        ],
        [
            DVec3::ZERO,
            DVec3::new(2.0, 0.0, 0.0),
            DVec3::new(0.0, 2.0, 0.0),
        ],
    ] {
        for _ in 0..1000 {
            let inst = random_pose(&mut rng, tri);
            let [(_, e_lt), _] = check_both(&inst);
            assert!(e_lt <= TRUTH_REL, "best error {e_lt:e} ({inst:?})");
        }
    }
}

fn random_pose(rng: &mut SplitMix64, tri: [DVec3; 3]) -> Instance {
    let c = (tri[0] + tri[1] + tri[2]) / 3.0;
    let rot = rotation(rng);
    let dist = log_range(rng, 0.5, 80.0);
    let dir = DVec3::new(rng.range(-0.5, 0.5), rng.range(-0.5, 0.5), 1.0).normalize();
    let pts = tri.map(|p| rot * (p - c) + dir * dist);
    instance_from(DVec3::ZERO, pts)
}

/// Equilateral triangle (side 1) seen head-on from distance `d` on its axis. With `c` the
/// cosine between two rays, the solutions are known in closed form: the symmetric one
/// `x = y = z = 1/√(2(1 − c))`, and, when `c > 1/2` (rays closer than 60°), three tilted
/// copies with two depths `y` and one `c y − √(1 − y²(1 − c²))`: 4 solutions, else 1. The
/// default solver returns exactly these (to 1e-12). The quartic route breaks down here (the
/// symmetric root `u = 1` is where its back-substitution for `v` degenerates): it returns
/// none or only two of the four; reported, not asserted.
#[test]
fn equilateral_head_on() {
    let r = 1.0 / 3f64.sqrt(); // circumradius of the unit equilateral triangle
    let tri = [0.0f64, 2.0, 4.0].map(|k| {
        let t = k * core::f64::consts::PI / 3.0;
        DVec3::new(r * t.cos(), r * t.sin(), 0.0)
    });
    for d in [0.05, 0.2, 0.5, 1.0, 3.0, 30.0] {
        let inst = instance_from(DVec3::new(0.0, 0.0, d), tri);
        let [a, b, c] = inst.rays;
        let sols = p3p::solve_lambda_twist(a, b, c, 1.0, 1.0, 1.0);
        let [(n_lt, _), (n_q, e_q)] = check_both(&inst);
        eprintln!(
            "head-on distance {d}: lambda twist {n_lt} sols {sols:?}; quartic {n_q} sols, err {e_q:e}"
        );
        let cs = b.dot(c);
        let y = 1.0 / (2.0 * (1.0 - cs)).sqrt();
        let mut expected = vec![[y, y, y]];
        if cs > 0.5 {
            let t = cs * y - (1.0 - y * y * (1.0 - cs * cs)).sqrt();
            expected.extend([[t, y, y], [y, t, y], [y, y, t]]);
        }
        assert_eq!(sols.len(), expected.len(), "distance {d}: {sols:?}");
        for e in &expected {
            let err = sols
                .iter()
                .map(|s| {
                    ((s.x - e[0]) / e[0])
                        .abs()
                        .max(((s.y - e[1]) / e[1]).abs())
                        .max(((s.z - e[2]) / e[2]).abs())
                })
                .fold(f64::INFINITY, f64::min);
            assert!(
                err <= 1e-12,
                "distance {d}: expected {e:?} missing (best error {err:e}) in {sols:?}"
            );
        }
    }
}

/// Bad input never panics and never yields NaN: non-finite or zero rays, non-positive or
/// non-finite sides give no solutions; `residual` gives +∞.
#[test]
fn bad_input_gives_no_solutions() {
    let (a, b, c) = (
        DVec3::new(0.1, 0.0, 1.0),
        DVec3::new(0.0, 0.1, 1.0),
        DVec3::new(-0.1, 0.0, 1.0),
    );
    let cases: [(DVec3, DVec3, DVec3, f64, f64, f64); 7] = [
        (DVec3::ZERO, b, c, 1.0, 1.0, 1.0),
        (DVec3::splat(f64::NAN), b, c, 1.0, 1.0, 1.0),
        (a, b, c, 0.0, 1.0, 1.0),
        (a, b, c, -1.0, 1.0, 1.0),
        (a, b, c, f64::NAN, 1.0, 1.0),
        (a, b, c, f64::INFINITY, 1.0, 1.0),
        (a, a, a, 1.0, 1.0, 1.0),
    ];
    for (i, &(a, b, c, ab, bc, ca)) in cases.iter().enumerate() {
        assert!(
            p3p::solve_lambda_twist(a, b, c, ab, bc, ca).is_empty(),
            "case {i}"
        );
        assert!(
            p3p::solve_quartic(a, b, c, ab, bc, ca).is_empty(),
            "case {i}"
        );
        let r = p3p::residual(
            &Depths {
                x: 1.0,
                y: 1.0,
                z: 1.0,
            },
            a,
            b,
            c,
            ab,
            bc,
            ca,
        );
        assert!(r == f64::INFINITY || i == 6, "case {i}: residual {r}");
    }
    // An impossible triangle (one side longer than the rays allow at any depth) has no
    // solution rather than a wrong one.
    let s = p3p::solve_lambda_twist(a, b, c, 1.0, 1.0, 100.0);
    for d in s.iter() {
        assert!(p3p::residual(d, a, b, c, 1.0, 1.0, 100.0) <= p3p::ACCEPT_RESIDUAL);
    }
}

/// Scale invariance: multiplying all sides by 2^±300 (exact) multiplies the depths by the same
/// factor (the normalisation makes this exact; asserted to 1e-15) and keeps the count.
#[test]
fn scale_invariance() {
    let mut rng = SplitMix64::new(0x5CA1E);
    for _ in 0..2000 {
        let inst = random_instance(&mut rng);
        let [a, b, c] = inst.rays;
        let [ab, bc, ca] = inst.sides;
        let base = p3p::solve_lambda_twist(a, b, c, ab, bc, ca);
        for k in [2f64.powi(-300), 2f64.powi(300)] {
            let s = p3p::solve_lambda_twist(a, b, c, ab * k, bc * k, ca * k);
            assert_eq!(s.len(), base.len(), "{inst:?}");
            for (p, q) in base.iter().zip(s.iter()) {
                let e = ((q.x / k - p.x) / p.x)
                    .abs()
                    .max(((q.y / k - p.y) / p.y).abs())
                    .max(((q.z / k - p.z) / p.z).abs());
                assert!(e <= 1e-15, "scale {k:e}: {e:e}");
            }
        }
    }
}
