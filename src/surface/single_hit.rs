//! Proofs that a lamp's rays meet a surface at most once, so the bakes can skip what cannot
//! happen: shadow rays (nothing shadows anything) and break searches between neighbouring
//! slide rays (the hit moves continuously).
//!
//! For a graph `z = f(x, y)` and a lamp `L`, let `g(s) = L_z + s d_z - f(L_xy + s d_xy)` be the
//! height of the ray `L + s d` over the graph. At a crossing (`g = 0`, the ray point on the
//! graph at `p = (x, y, f)`, `d = (p - L) / s`), `s g'(s) = -(L_z - f + grad f . ((x, y) - L_xy))`,
//! so where
//!
//! ```text
//!     phi(x, y) = L_z - f(x, y) + f_x (x - L_x) + f_y (y - L_y) > 0   over the whole domain
//! ```
//!
//! (`L` strictly above every tangent plane: the lamp sees every point from its front) every
//! crossing goes downward, so a ray crosses at most once, transversally, and no point shadows
//! another. `phi` and `L_z - f` are bounded below by interval arithmetic
//! ([`crate::math::interval`]) on cells of the domain, bisected where the bound is not yet
//! positive ([`prove_graph`]). The same cells bound the heights: `floor <= f <= ceiling`.
//!
//! A ray from `L` whose points at the ceiling's and the floor's height both lie over the
//! (convex) domain enters the slab above the graph and leaves it below, inside the domain's
//! prism all the way: it crosses exactly once. For two such rays, every ray between them (their
//! plane's sector) does too, since its ceiling and floor points lie on the segments between
//! theirs, so the hit moves continuously from one to the other: no break on that slide edge.

use glam::DVec3;

use crate::geom::{Ray, Similarity};
use crate::math::interval::Interval;

/// Cells of the first proof grid per axis.
pub const PROOF_GRID: u32 = 8;
/// Bisections of a proof cell at most (a cell is then 1/256 of the domain per axis).
pub const PROOF_MAX_DEPTH: u32 = 5;
/// Cells evaluated at most before the proof gives up (a few milliseconds).
pub const PROOF_MAX_CELLS: usize = 4096;
/// `phi` and `L_z - f` must exceed this fraction of the domain's size, so that rounding in the
/// bakes (a hit found to 1e-13) cannot turn a proven crossing into a doubtful one.
pub const PROOF_MARGIN_RELATIVE: f64 = 1e-9;

/// Proven for one lamp (local coordinates of the surface kind): every ray from `lamp` meets the
/// graph over `x` x `y` (the domain, or the part of it under the window the proof was asked
/// for) at most once; `floor <= f <= ceiling` there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingleHit {
    /// The lamp the proof is for (the graph's local frame), strictly above the graph over the
    /// proven domain (`L_z > f` there).
    pub lamp: DVec3,
    /// A lower bound of the height `f` over the proven domain.
    pub floor: f64,
    /// An upper bound of the height `f` over the proven domain.
    pub ceiling: f64,
    /// The proven domain's `x` range (within the graph's own).
    pub x: [f64; 2],
    /// The proven domain's `y` range (within the graph's own).
    pub y: [f64; 2],
}

impl SingleHit {
    /// Whether the ray from the lamp along `dir` (local) surely meets the graph exactly once at
    /// a ray parameter of at least `from` (the slide's side): it descends, and its points at the
    /// ceiling's and floor's heights lie over the domain, the ceiling's at parameter >= `from`.
    pub fn surely_hits(&self, dir: DVec3, from: f64) -> bool {
        if !(dir.z < 0.0) {
            return false;
        }
        let over_domain = |z: f64| {
            let s = (z - self.lamp.z) / dir.z;
            let p = self.lamp + dir * s;
            (s >= from
                && p.x >= self.x[0]
                && p.x <= self.x[1]
                && p.y >= self.y[0]
                && p.y <= self.y[1])
                .then_some(())
        };
        over_domain(self.ceiling).is_some() && over_domain(self.floor).is_some()
    }
}

/// A [`SingleHit`] proof placed in the world by the surface's transform.
#[derive(Clone, Copy, Debug)]
pub struct PosedSingleHit {
    /// The proof, in the graph's local frame.
    pub local: SingleHit,
    /// The surface's transform at the instant the proof was made (local to world).
    pub transform: Similarity,
}

impl PosedSingleHit {
    /// [`SingleHit::surely_hits`] for a world ray from the lamp (`ray.origin` is the lamp)
    /// through the window the proof was made for.
    pub fn surely_hits(&self, ray: &Ray, from: f64) -> bool {
        let local = self.transform.inverse_ray(ray);
        self.local.surely_hits(local.dir, from)
    }
}

/// The part of the domain `x` x `y` that rays from `lamp` through the convex `window` can
/// reach between the graph's lowest and highest heights (bounded over the whole domain);
/// the whole domain where the window's rays do not all descend; `None` where it is empty.
fn under_window(
    lamp: DVec3,
    window: &[DVec3],
    x: [f64; 2],
    y: [f64; 2],
    bounds: &impl Fn(Interval, Interval) -> [Interval; 3],
) -> Option<([f64; 2], [f64; 2])> {
    let heights = bounds(Interval::new(x[0], x[1]), Interval::new(y[0], y[1]))[0];
    let descending = window.iter().all(|c| c.z < lamp.z);
    if window.is_empty() || !descending || !heights.lo.is_finite() || !heights.hi.is_finite() {
        return Some((x, y));
    }
    let (mut lo, mut hi) = (DVec3::INFINITY, DVec3::NEG_INFINITY);
    for c in window {
        let d = *c - lamp;
        for z in [heights.lo, heights.hi] {
            let p = lamp + d * ((z - lamp.z) / d.z);
            lo = lo.min(p);
            hi = hi.max(p);
        }
    }
    let rx = [x[0].max(lo.x), x[1].min(hi.x)];
    let ry = [y[0].max(lo.y), y[1].min(hi.y)];
    (rx[0] < rx[1] && ry[0] < ry[1]).then_some((rx, ry))
}

/// Tries to prove [`SingleHit`] for the graph with interval bounds `bounds(x, y) = [f, f_x,
/// f_y]` over a cell, by bisecting cells where `phi` or `L_z - f` is not yet bounded above the
/// margin. `None` when a cell at [`PROOF_MAX_DEPTH`] still fails, or after [`PROOF_MAX_CELLS`].
///
/// Only rays through `window` (local points, e.g. the slide's corners; empty: all rays) matter:
/// the proof covers the part of the domain under the window's pyramid between the graph's
/// lowest and highest possible heights (an occluder of such a ray lies on it, in the pyramid).
pub fn prove_graph(
    lamp: DVec3,
    window: &[DVec3],
    x: [f64; 2],
    y: [f64; 2],
    bounds: impl Fn(Interval, Interval) -> [Interval; 3],
) -> Option<SingleHit> {
    if !(x[0] < x[1] && y[0] < y[1] && lamp.is_finite()) {
        return None;
    }
    let (x, y) = under_window(lamp, window, x, y, &bounds)?;
    let (lx, ly, lz) = (
        Interval::point(lamp.x),
        Interval::point(lamp.y),
        Interval::point(lamp.z),
    );
    let (mut floor, mut ceiling) = (f64::INFINITY, f64::NEG_INFINITY);
    let n = PROOF_GRID as f64;
    let (wx, wy) = ((x[1] - x[0]) / n, (y[1] - y[0]) / n);
    let mut stack: Vec<(Interval, Interval, u32)> = Vec::new();
    for j in 0..PROOF_GRID {
        for i in 0..PROOF_GRID {
            let x0 = x[0] + wx * i as f64;
            let y0 = y[0] + wy * j as f64;
            let x1 = if i + 1 == PROOF_GRID { x[1] } else { x0 + wx };
            let y1 = if j + 1 == PROOF_GRID { y[1] } else { y0 + wy };
            stack.push((Interval::new(x0, x1), Interval::new(y0, y1), 0));
        }
    }
    let mut cells = 0;
    let mut margin = f64::NAN;
    while let Some((cx, cy, depth)) = stack.pop() {
        cells += 1;
        if cells > PROOF_MAX_CELLS {
            return None;
        }
        let [f, fx, fy] = bounds(cx, cy);
        if margin.is_nan() {
            // the domain's size with the first cell's height range, for a scale-aware margin
            let size = (x[1] - x[0]).hypot(y[1] - y[0]) + f.width().min(1e300);
            margin = PROOF_MARGIN_RELATIVE * size;
        }
        let above = lz - f;
        let phi = above + fx * (cx - lx) + fy * (cy - ly);
        if above.lo > margin && phi.lo > margin {
            floor = floor.min(f.lo);
            ceiling = ceiling.max(f.hi);
            continue;
        }
        if depth >= PROOF_MAX_DEPTH {
            return None;
        }
        let (mx, my) = (0.5 * (cx.lo + cx.hi), 0.5 * (cy.lo + cy.hi));
        for (hx, hy) in [
            (Interval::new(cx.lo, mx), Interval::new(cy.lo, my)),
            (Interval::new(mx, cx.hi), Interval::new(cy.lo, my)),
            (Interval::new(cx.lo, mx), Interval::new(my, cy.hi)),
            (Interval::new(mx, cx.hi), Interval::new(my, cy.hi)),
        ] {
            stack.push((hx, hy, depth + 1));
        }
    }
    (floor.is_finite() && ceiling.is_finite()).then_some(SingleHit {
        lamp,
        floor,
        ceiling,
        x,
        y,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane_tilted(slope: f64) -> impl Fn(Interval, Interval) -> [Interval; 3] {
        move |x: Interval, _y: Interval| {
            [
                Interval::point(slope) * x,
                Interval::point(slope),
                Interval::point(0.0),
            ]
        }
    }

    #[test]
    fn a_lamp_above_a_plane_sees_it_all_and_one_below_does_not() {
        let p = prove_graph(
            DVec3::new(0.0, 0.0, 5.0),
            &[],
            [-4.0, 4.0],
            [-4.0, 4.0],
            plane_tilted(0.0),
        )
        .expect("lamp above a flat plane");
        assert!(p.floor <= 0.0 && p.ceiling >= 0.0 && p.ceiling - p.floor < 1e-12);
        assert!(
            prove_graph(
                DVec3::new(0.0, 0.0, -5.0),
                &[],
                [-4.0, 4.0],
                [-4.0, 4.0],
                plane_tilted(0.0)
            )
            .is_none()
        );
        // z = 2x is its own tangent plane, and the lamp at (0, 0, 5) is 5 above it: phi = 5
        // everywhere (with the slope term's sign flipped, phi = 5 - 4x < 0 at x = 2)
        let tilted = [-2.0, 2.0];
        assert!(
            prove_graph(
                DVec3::new(0.0, 0.0, 5.0),
                &[],
                tilted,
                tilted,
                plane_tilted(2.0)
            )
            .is_some()
        );
        // where the plane rises above the lamp (x > 2.5) the lamp is not above it
        let wide = [-4.0, 4.0];
        assert!(
            prove_graph(
                DVec3::new(0.0, 0.0, 5.0),
                &[],
                wide,
                wide,
                plane_tilted(2.0)
            )
            .is_none()
        );
        // a lamp under the plane: (3, 0, 5) is below z = 2x = 6
        assert!(
            prove_graph(
                DVec3::new(3.0, 0.0, 5.0),
                &[],
                tilted,
                tilted,
                plane_tilted(2.0)
            )
            .is_none()
        );
    }

    #[test]
    fn sure_hits_need_both_slab_points_over_the_domain() {
        let p = SingleHit {
            lamp: DVec3::new(0.0, 0.0, 10.0),
            floor: -1.0,
            ceiling: 1.0,
            x: [-5.0, 5.0],
            y: [-5.0, 5.0],
        };
        assert!(p.surely_hits(DVec3::new(0.0, 0.0, -1.0), 0.0));
        // reaches the floor at x = 5.5: outside
        assert!(!p.surely_hits(DVec3::new(0.5, 0.0, -1.0), 0.0));
        // going up
        assert!(!p.surely_hits(DVec3::new(0.0, 0.0, 1.0), 0.0));
        // the ceiling is reached at s = 9, before `from` = 10
        assert!(!p.surely_hits(DVec3::new(0.0, 0.0, -1.0), 10.0));
    }
}
