//! Height bands per grid cell of a graph `z = f(x, y)`, and a ray cast that evaluates `f` only
//! where the ray can meet the graph: about two evaluations (with the gradient) per ray.
//!
//! # Bands
//!
//! `f`, `f_x`, `f_y` are sampled on a lattice `samples_per_cell` times finer than the `cells`
//! grid. Each lattice square (a *fine cell*, side `h = (h_x, h_y)`, centre `c`) keeps a plane
//! `P(p) = z_0 + a (p_x - c_x) + b (p_y - c_y)` (`z_0` the mean corner height, `(a, b)` the mean
//! corner gradient) and a band `[lo, hi]` such that the residual `r = f - P` lies in it over the
//! whole cell. With `kappa` a bound of the Hessian's norm over the cell, any point `p` lies in
//! the quadrant of a corner `v` (`|p_x - v_x| <= h_x / 2`, `|p_y - v_y| <= h_y / 2`), so
//!
//! `r(p) <= r(v) + |r_x(v)| h_x / 2 + |r_y(v)| h_y / 2 + kappa (h_x^2 + h_y^2) / 8`
//!
//! and likewise from below; `|grad r| <= max_v |grad r(v)| + kappa |h| / 2` (`G`, the residual's
//! slope bound). `kappa` is estimated: [`KAPPA_SAFETY`] times the largest gradient difference
//! quotient `|grad f(v) - grad f(w)| / |v - w|` between corners of the cell and of its eight
//! neighbours. This is a sampled estimate, so features narrower than the lattice spacing may
//! escape it (as any sampled bound does); every band is also widened by
//! [`CELL_MARGIN_RELATIVE`] of the domain's size. A *coarse cell* (one cell of `cells`) keeps a
//! plane with the mean slope of its fine cells and the least band containing all of theirs.
//!
//! # Ray cast
//!
//! Along a ray `p(t) = o + t d`, `g(t) = p_z(t) - f(p_x(t), p_y(t))` and, over one cell,
//! `L(t) = p_z(t) - P(p(t))` is linear in `t` with `g = L - r`. A root needs `lo <= L(t) <= hi`,
//! an interval of `t` found by two divisions. The ray is walked through the coarse cells
//! (Amanatides & Woo's traversal), and inside a coarse cell's interval through its fine cells.
//! Outside every interval the sign of `g` is known (`L > hi` means `g > 0`), so the sign at the
//! start of each interval is known without evaluating (except where the ray enters the bounding
//! box inside a band). In a fine cell:
//!
//! - if `|L'| > G |d_xy|`, `g` is strictly monotone there and has at most one root: a safeguarded
//!   Newton iteration (bisection when a step leaves the bracket) starts at the root of `L`,
//!   whose error is at most the band's width over `|L'|`. It stops once the predicted error of
//!   the last step, `K s^2 / (2 (|g'| - K |s|))` with `K = kappa |d_xy|^2` a bound of `|g''|`,
//!   is below [`NEWTON_TOLERANCE_RELATIVE`] of the bounding box's diagonal (`|s|` the step). The
//!   end of the interval is evaluated only when Newton's steps leave it (the root may then lie
//!   in the next cell).
//! - otherwise (a ray nearly parallel to the cell's plane) the interval is bisected, each part
//!   discarded when `min(|g(u)|, |g(w)|) > K (w - u)^2 / 8` with `g(u), g(w)` of one sign (the
//!   bound of `g` below its chord), until a part has a sign change and `|g'| > K (w - u)` at an
//!   end (monotone), which goes to Newton. Parts shorter than [`GRAZE_MIN_RELATIVE`] of the box
//!   are dropped: a ray that touches the graph without crossing it (or crosses twice within that
//!   length) counts as a miss.
//! - cells with a non-finite sample fall back to `surface::implicit::robust_first_root` with a
//!   step of half a fine cell, which may miss a grazing ray whose chord is shorter than that.
//!
//! The hit carries the height's gradient for the normal: the gradient at the last evaluation,
//! moved along the ray by the last step with the difference quotient of the last two gradients
//! (the error is of the order of the third derivatives times the last step times the previous
//! one, below `1e-7` in the tests). Where Newton converged after one evaluation there is no
//! difference quotient; the gradient is evaluated again at the hit unless the curvature bound
//! shows the one in hand within [`NORMAL_TOLERANCE`].
//!
//! # Layout
//! This file holds the bands, the levels and the constants; `build` samples the lattice and
//! builds the levels, `walk` casts a ray through them.

use glam::DVec2;

use crate::geom::Aabb;

mod build;
mod walk;

/// Margin added to every band, as a fraction of the domain's larger side.
pub const CELL_MARGIN_RELATIVE: f64 = 1e-9;
/// Factor on the sampled curvature (gradient difference quotients) taken as the Hessian bound.
pub const KAPPA_SAFETY: f64 = 2.0;
/// Newton stops when the predicted error of its last step is below this fraction of the bounding
/// box's diagonal (along the ray, in length units).
pub const NEWTON_TOLERANCE_RELATIVE: f64 = 1e-12;
/// The hit's height gradient is evaluated once more at the hit where the one it would be
/// extrapolated from may be off by more than this (an angle of the normal, in radians).
pub const NORMAL_TOLERANCE: f64 = 1e-8;
/// Newton (with bisection fallback) gives up after this many evaluations in one bracket.
pub const NEWTON_MAX_STEPS: usize = 100;
/// The grazing search drops parts of the ray shorter than this fraction of the box's diagonal.
pub const GRAZE_MIN_RELATIVE: f64 = 1e-11;
/// The grazing search evaluates at most this many midpoints in one cell.
pub const ROBUST_GRAZE_EVALUATIONS: usize = 256;

/// A ray's first hit on the graph: its parameter and the height's gradient `(f_x, f_y)` there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeightHit {
    /// Ray parameter of the hit.
    pub t: f64,
    /// The height's gradient `(f_x, f_y)` at the hit (the normal is `(-f_x, -f_y, 1)` normalised).
    pub grad: DVec2,
}

/// Plane and residual band of a cell (see the module docs).
#[derive(Clone, Copy, Debug)]
struct Band {
    /// Plane height at the cell's centre while building, at the domain's corner once built:
    /// `P(p) = z0 + a p_x + b p_y` with `p` relative to the corner.
    z0: f64,
    /// Plane slope.
    a: f64,
    b: f64,
    /// Residual band `f - P` in `[lo, hi]`.
    lo: f64,
    hi: f64,
    /// Bound of `|grad (f - P)|` (infinite: not monotone anywhere; fine cells only).
    slope: f64,
    /// Bound of the Hessian's norm (infinite where a sample is not finite; fine cells only).
    kappa: f64,
}

/// One grid of bands: level 0 the lattice squares, level 1 the `cells` grid, each further
/// level [`MIP_FACTOR`] times coarser, up to one cell.
#[derive(Clone, Debug)]
struct Level {
    n: [usize; 2],
    cell: DVec2,
    inv_cell: DVec2,
    /// Children per cell and axis (level 0: 1).
    factor: usize,
    bands: Vec<Band>,
}

/// Height bands per cell, for ray casting a graph.
#[derive(Clone, Debug)]
pub struct HeightBounds {
    origin: DVec2,
    /// Domain's extent.
    extent: DVec2,
    levels: Vec<Level>,
    z: [f64; 2],
    /// Diagonal of the bounding box (the scale of the tolerances).
    size: f64,
}

/// Cells of a level per cell of the level above (from the `cells` grid up).
pub const MIP_FACTOR: usize = 8;

/// `f`, `f_x`, `f_y` at a lattice point.
type Sample3 = [f64; 3];

impl HeightBounds {
    /// The bytes [`HeightBounds::build`] allocates for `cells` with `samples_per_cell`:
    /// `(kept, peak)`, what the built bounds keep (the bands of every level) and the most held
    /// at once while building (the lattice's samples and curvatures beside the fine bands).
    /// Exact for the vectors' contents, without the allocator's own overhead; saturating, so a resolution too large for memory gives a huge count, not an
    /// overflow. A budget check uses it before building.
    pub fn estimated_bytes(cells: [u32; 2], samples_per_cell: u32) -> (u64, u64) {
        let k = samples_per_cell.max(1) as u64;
        let nf = [cells[0].max(1) as u64 * k, cells[1].max(1) as u64 * k];
        let fine = nf[0].saturating_mul(nf[1]);
        let band = std::mem::size_of::<Band>() as u64;
        // the levels as `build` stacks them: k x k fine cells, then MIP_FACTOR x MIP_FACTOR
        let (mut cells_kept, mut n, mut factor) = (fine, nf, k);
        loop {
            let up = [n[0].div_ceil(factor), n[1].div_ceil(factor)];
            cells_kept = cells_kept.saturating_add(up[0].saturating_mul(up[1]));
            if up == [1, 1] {
                break;
            }
            (n, factor) = (up, MIP_FACTOR as u64);
        }
        let kept = cells_kept.saturating_mul(band);
        let samples = (nf[0] + 1).saturating_mul(nf[1] + 1);
        let lattice = samples.saturating_mul(std::mem::size_of::<Sample3>() as u64);
        // the curvatures and their maxima along rows (`build`'s `fine_bands`)
        let curvature = fine.saturating_mul(16);
        let peak = lattice
            .saturating_add(curvature)
            .saturating_add(fine.saturating_mul(band));
        (kept, peak.max(kept))
    }

    /// Least and greatest height over the domain (conservative).
    pub fn z_range(&self) -> [f64; 2] {
        self.z
    }

    /// The box over the domain between the height bounds.
    pub fn aabb(&self) -> Aabb {
        let o = self.origin;
        let e = o + self.extent;
        Aabb::new(o.extend(self.z[0]), e.extend(self.z[1]))
    }
}
