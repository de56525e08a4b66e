//! Building a [`HeightBounds`] (the module docs of [`super`] give the bounds): sample the lattice,
//! estimate the curvature of each fine cell, bound each fine cell's residual by a band, stack
//! the coarser levels on top, and move every plane's reference point to the domain's corner.

use std::collections::TryReserveError;

use glam::DVec2;

use super::{Band, CELL_MARGIN_RELATIVE, HeightBounds, KAPPA_SAFETY, Level, MIP_FACTOR, Sample3};

impl HeightBounds {
    /// Samples `height(x, y) -> [f, f_x, f_y]` on `samples_per_cell` subdivisions of each of the
    /// `cells` grid cells over `x` x `y`. A lattice square with a non-finite sample gets the
    /// range of its finite heights widened by their largest slope times its diagonal, and is
    /// searched by sampling.
    ///
    /// The large vectors (the lattice, the curvatures, the fine bands, whose sizes come from
    /// the scene's `resolution`) are reserved first: when memory for them cannot be had, the
    /// error is returned before any work ([`HeightBounds::estimated_bytes`] says how much).
    pub fn try_build(
        x: [f64; 2],
        y: [f64; 2],
        cells: [u32; 2],
        samples_per_cell: u32,
        height: impl Fn(f64, f64) -> Sample3,
    ) -> Result<HeightBounds, TryReserveError> {
        Self::try_build_lattice(x, y, cells, samples_per_cell, |xs, ys, samples| {
            for &py in ys {
                for &px in xs {
                    samples.push(height(px, py));
                }
            }
        })
    }

    /// [`HeightBounds::try_build`] with the whole lattice sampled by `fill(xs, ys, samples)`:
    /// it must append `[f, f_x, f_y]` at every `(xs[i], ys[j])`, row after row (`j` outer), to
    /// the empty `samples` (which has room for them), as a lattice evaluator does
    /// ([`crate::math::expr::ExprSet::eval_grid`]). The same bounds as `try_build` with the same
    /// values.
    pub fn try_build_lattice(
        x: [f64; 2],
        y: [f64; 2],
        cells: [u32; 2],
        samples_per_cell: u32,
        fill: impl FnOnce(&[f64], &[f64], &mut Vec<Sample3>),
    ) -> Result<HeightBounds, TryReserveError> {
        let n = [cells[0].max(1) as usize, cells[1].max(1) as usize];
        let k = samples_per_cell.max(1) as usize;
        let nf = [n[0] * k, n[1] * k];
        let cell = DVec2::new((x[1] - x[0]) / n[0] as f64, (y[1] - y[0]) / n[1] as f64);
        let fine = cell / k as f64;
        let fine_cells = nf[0] * nf[1];
        let samples = reserved((nf[0] + 1) * (nf[1] + 1))?;
        let curv = reserved(fine_cells)?;
        let bands = reserved(fine_cells)?;
        let across = reserved(fine_cells)?;
        let lattice = Lattice::sample(x, y, nf, fill, samples);
        let margin = CELL_MARGIN_RELATIVE * (x[1] - x[0]).abs().max((y[1] - y[0]).abs());
        let curv = lattice.curvature(fine, curv);
        let bands = lattice.fine_bands(&curv, across, fine, margin, bands);
        let mut levels = mip_levels(
            Level {
                n: nf,
                cell: fine,
                inv_cell: fine.recip(),
                factor: 1,
                bands,
            },
            k,
        );
        let [zlo, zhi] = z_bounds(&levels[0]);
        let origin = DVec2::new(x[0], y[0]);
        let extent = cell * DVec2::new(n[0] as f64, n[1] as f64);
        let size = extent.extend(zhi - zlo).length();
        rebase_planes(&mut levels);
        Ok(HeightBounds {
            origin,
            extent,
            levels,
            z: [zlo, zhi],
            size: if size.is_finite() && size > 0.0 {
                size
            } else {
                1.0
            },
        })
    }

    /// [`HeightBounds::try_build`] for sizes known to fit (the tests'); panics when memory
    /// cannot be had.
    pub fn build(
        x: [f64; 2],
        y: [f64; 2],
        cells: [u32; 2],
        samples_per_cell: u32,
        height: impl Fn(f64, f64) -> Sample3,
    ) -> HeightBounds {
        Self::try_build(x, y, cells, samples_per_cell, height)
            .unwrap_or_else(|e| panic!("height bounds of {cells:?} cells: {e}"))
    }
}

/// An empty vector with room for `n` elements, or the allocation's failure.
fn reserved<T>(n: usize) -> Result<Vec<T>, TryReserveError> {
    let mut v = Vec::new();
    v.try_reserve_exact(n)?;
    Ok(v)
}

/// `[f, f_x, f_y]` at the `(nf[0] + 1) x (nf[1] + 1)` corners of the fine cells, row by row.
struct Lattice {
    samples: Vec<Sample3>,
    /// Fine cells per axis.
    nf: [usize; 2],
}

/// Whether all of a sample is finite.
fn finite(s: &Sample3) -> bool {
    s.iter().all(|v| v.is_finite())
}

impl Lattice {
    /// The lattice points' coordinates, then `fill` (see [`HeightBounds::try_build_lattice`]).
    fn sample(
        x: [f64; 2],
        y: [f64; 2],
        nf: [usize; 2],
        fill: impl FnOnce(&[f64], &[f64], &mut Vec<Sample3>),
        mut samples: Vec<Sample3>,
    ) -> Lattice {
        let (sx, sy) = (nf[0] + 1, nf[1] + 1);
        let xs: Vec<f64> = (0..sx)
            .map(|i| x[0] + (x[1] - x[0]) * i as f64 / (sx - 1) as f64)
            .collect();
        let ys: Vec<f64> = (0..sy)
            .map(|j| y[0] + (y[1] - y[0]) * j as f64 / (sy - 1) as f64)
            .collect();
        fill(&xs, &ys, &mut samples);
        assert_eq!(samples.len(), sx * sy, "one sample per lattice point");
        Lattice { samples, nf }
    }

    /// The corners of fine cell `(i, j)`: `(i, j)`, `(i + 1, j)`, `(i, j + 1)`, `(i + 1, j + 1)`.
    fn corners(&self, i: usize, j: usize) -> [Sample3; 4] {
        let sx = self.nf[0] + 1;
        let at = |i: usize, j: usize| self.samples[j * sx + i];
        [at(i, j), at(i + 1, j), at(i, j + 1), at(i + 1, j + 1)]
    }

    /// The largest gradient difference quotient between the corners of each fine cell (`fine`
    /// its sides), row by row; infinite where a corner is not finite.
    /// `curv` is empty, with room for them.
    fn curvature(&self, fine: DVec2, mut curv: Vec<f64>) -> Vec<f64> {
        let nf = self.nf;
        let diag = fine.length();
        curv.resize(nf[0] * nf[1], 0.0);
        for j in 0..nf[1] {
            for i in 0..nf[0] {
                let c = self.corners(i, j);
                if !c.iter().all(finite) {
                    curv[j * nf[0] + i] = f64::INFINITY;
                    continue;
                }
                let gr = |s: &Sample3| DVec2::new(s[1], s[2]);
                let q = |p: usize, r: usize, len: f64| (gr(&c[p]) - gr(&c[r])).length() / len;
                curv[j * nf[0] + i] = q(1, 0, fine.x)
                    .max(q(3, 2, fine.x))
                    .max(q(2, 0, fine.y))
                    .max(q(3, 1, fine.y))
                    .max(q(3, 0, diag))
                    .max(q(2, 1, diag));
            }
        }
        curv
    }

    /// The band of every fine cell, row by row, with its Hessian bound `kappa` taken from the
    /// curvature `curv` of the cell and its eight neighbours, times [`KAPPA_SAFETY`].
    /// `bands` and `across` (the curvatures' maxima along rows) are empty, with room for them.
    fn fine_bands(
        &self,
        curv: &[f64],
        mut across: Vec<f64>,
        fine: DVec2,
        margin: f64,
        mut bands: Vec<Band>,
    ) -> Vec<Band> {
        let nf = self.nf;
        let diag = fine.length();
        // the largest curvature of each cell and its left and right neighbours, then of three
        // such rows: the 3 x 3 neighbourhood's (`max` passes over NaN and the curvatures are
        // never negative zero, so grouping the maxima does not change them)
        across.extend((0..nf[0] * nf[1]).map(|at| {
            let (i, row) = (at % nf[0], at - at % nf[0]);
            (i.saturating_sub(1)..(i + 2).min(nf[0])).fold(0.0f64, |m, ii| m.max(curv[row + ii]))
        }));
        for j in 0..nf[1] {
            for i in 0..nf[0] {
                let c = self.corners(i, j);
                let mut kappa = 0.0f64;
                for jj in j.saturating_sub(1)..(j + 2).min(nf[1]) {
                    kappa = kappa.max(across[jj * nf[0] + i]);
                }
                kappa *= KAPPA_SAFETY;
                if !c.iter().all(finite) || !kappa.is_finite() {
                    bands.push(fallback_band(&c, diag, margin));
                } else {
                    bands.push(fine_band(&c, kappa, fine, margin));
                }
            }
        }
        bands
    }
}

/// The band of a fine cell with finite corners `c` and Hessian bound `kappa` (module docs of
/// [`super`]): the plane of the mean corner height and gradient, its plane height at the cell's
/// centre.
fn fine_band(c: &[Sample3; 4], kappa: f64, fine: DVec2, margin: f64) -> Band {
    let diag = fine.length();
    // corner offsets from the centre
    let off = [
        DVec2::new(-0.5, -0.5) * fine,
        DVec2::new(0.5, -0.5) * fine,
        DVec2::new(-0.5, 0.5) * fine,
        DVec2::new(0.5, 0.5) * fine,
    ];
    let z0 = c.iter().map(|s| s[0]).sum::<f64>() / 4.0;
    let a = c.iter().map(|s| s[1]).sum::<f64>() / 4.0;
    let b = c.iter().map(|s| s[2]).sum::<f64>() / 4.0;
    let second = kappa * (fine.x * fine.x + fine.y * fine.y) / 8.0 + margin;
    let (mut lo, mut hi, mut slope) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for (s, o) in c.iter().zip(off) {
        let r = s[0] - z0 - a * o.x - b * o.y;
        let (rx, ry) = (s[1] - a, s[2] - b);
        let first = rx.abs() * 0.5 * fine.x + ry.abs() * 0.5 * fine.y;
        lo = lo.min(r - first);
        hi = hi.max(r + first);
        slope = slope.max((rx * rx + ry * ry).sqrt());
    }
    Band {
        z0,
        a,
        b,
        lo: lo - second,
        hi: hi + second,
        slope: slope + kappa * 0.5 * diag,
        kappa,
    }
}

/// Level 0 and the levels above it up to one cell: level 1 groups `k x k` fine cells (the
/// `cells` grid), each further level [`MIP_FACTOR`] x [`MIP_FACTOR`] cells of the one below.
fn mip_levels(level0: Level, k: usize) -> Vec<Level> {
    let mut levels = vec![level0];
    let mut factor = k;
    loop {
        let child = levels.last().expect("level 0");
        let up = [child.n[0].div_ceil(factor), child.n[1].div_ceil(factor)];
        let level = parent_level(child, factor, up);
        let done = up == [1, 1];
        levels.push(level);
        if done {
            break;
        }
        factor = MIP_FACTOR;
    }
    levels
}

/// Least and greatest height over the fine cells' bands (planes still about the cells' centres).
fn z_bounds(level0: &Level) -> [f64; 2] {
    let (mut zlo, mut zhi) = (f64::INFINITY, f64::NEG_INFINITY);
    for band in &level0.bands {
        for (sx, sy) in [(-0.5, -0.5), (0.5, -0.5), (-0.5, 0.5), (0.5, 0.5)] {
            let z = band.z0 + (band.a * sx * level0.cell.x + band.b * sy * level0.cell.y);
            zlo = zlo.min(z + band.lo);
            zhi = zhi.max(z + band.hi);
        }
    }
    [zlo, zhi]
}

/// Moves every plane's reference point from its cell's centre to the domain's corner.
fn rebase_planes(levels: &mut [Level]) {
    for level in levels {
        for j in 0..level.n[1] {
            for i in 0..level.n[0] {
                let band = &mut level.bands[j * level.n[0] + i];
                let c = DVec2::new(i as f64 + 0.5, j as f64 + 0.5) * level.cell;
                band.z0 -= band.a * c.x + band.b * c.y;
            }
        }
    }
}

/// The level above `child`, each cell holding `factor x factor` of its cells: the mean slope of
/// its children, the least band containing all of theirs (the difference of two planes is
/// largest at a corner).
fn parent_level(child: &Level, factor: usize, n: [usize; 2]) -> Level {
    let cell = child.cell * factor as f64;
    let mut bands = Vec::with_capacity(n[0] * n[1]);
    for cj in 0..n[1] {
        for ci in 0..n[0] {
            let center = DVec2::new(ci as f64 + 0.5, cj as f64 + 0.5) * cell;
            let (jr, ir) = (
                cj * factor..((cj + 1) * factor).min(child.n[1]),
                ci * factor..((ci + 1) * factor).min(child.n[0]),
            );
            let (mut a, mut b, mut count) = (0.0, 0.0, 0.0);
            for j in jr.clone() {
                for i in ir.clone() {
                    let f = &child.bands[j * child.n[0] + i];
                    a += f.a;
                    b += f.b;
                    count += 1.0;
                }
            }
            a /= count;
            b /= count;
            // the band for the mean slope and for a flat plane; keep the narrower
            let band_for = |a: f64, b: f64| {
                let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                for j in jr.clone() {
                    for i in ir.clone() {
                        let f = &child.bands[j * child.n[0] + i];
                        let fc = DVec2::new(i as f64 + 0.5, j as f64 + 0.5) * child.cell;
                        for (sx, sy) in [(-0.5, -0.5), (0.5, -0.5), (-0.5, 0.5), (0.5, 0.5)] {
                            let o = DVec2::new(sx, sy) * child.cell;
                            let q = fc + o - center;
                            let diff = f.z0 + f.a * o.x + f.b * o.y - a * q.x - b * q.y;
                            lo = lo.min(diff + f.lo);
                            hi = hi.max(diff + f.hi);
                        }
                    }
                }
                (lo, hi)
            };
            let (sloped, flat) = (band_for(a, b), band_for(0.0, 0.0));
            let ((lo, hi), a, b) = if flat.1 - flat.0 <= sloped.1 - sloped.0 {
                (flat, 0.0, 0.0)
            } else {
                (sloped, a, b)
            };
            bands.push(Band {
                z0: 0.0,
                a,
                b,
                lo,
                hi,
                slope: f64::INFINITY,
                kappa: f64::INFINITY,
            });
        }
    }
    Level {
        n,
        cell,
        inv_cell: cell.recip(),
        factor,
        bands,
    }
}

/// A band for a lattice square with a non-finite sample: the range of its finite heights
/// widened by their largest slope times the diagonal; flagged for the sampled search.
fn fallback_band(c: &[Sample3; 4], diag: f64, margin: f64) -> Band {
    let (mut lo, mut hi, mut slope) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for s in c {
        if s[0].is_finite() {
            lo = lo.min(s[0]);
            hi = hi.max(s[0]);
        }
        let g = (s[1] * s[1] + s[2] * s[2]).sqrt();
        if g.is_finite() {
            slope = slope.max(g);
        }
    }
    if !(lo <= hi) {
        (lo, hi) = (0.0, 0.0);
    }
    let widen = slope * diag + margin;
    Band {
        z0: 0.0,
        a: 0.0,
        b: 0.0,
        lo: lo - widen,
        hi: hi + widen,
        slope: f64::INFINITY,
        kappa: f64::INFINITY,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_is_the_bands_built() {
        for (cells, k) in [([8, 6], 4), ([1, 1], 1), ([64, 3], 4), ([37, 90], 2)] {
            let h = HeightBounds::build([0.0, 1.0], [0.0, 2.0], cells, k, |x, y| [x * y, y, x]);
            let built: u64 = h
                .levels
                .iter()
                .map(|l| (l.bands.len() * std::mem::size_of::<Band>()) as u64)
                .sum();
            let (kept, peak) = HeightBounds::estimated_bytes(cells, k);
            assert_eq!(kept, built, "{cells:?} x {k}");
            assert!(peak >= kept);
        }
    }
}
