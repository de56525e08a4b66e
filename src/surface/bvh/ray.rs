//! The per-ray constants of the watertight triangle test and the conservative slab test (the
//! module docs of [`super`] give both), computed once per ray and used by every query.

use glam::DVec3;

use super::{Node, slack_up};

/// Per-ray constants of the box and triangle tests.
pub(super) struct Ray {
    o: [f64; 3],
    inv: [f64; 3],
    /// Which components of `dir` are zero (their slabs are tested by containment instead).
    zero: [bool; 3],
    /// Whether any component of `dir` is zero.
    pub(super) any_zero: bool,
    kx: usize,
    ky: usize,
    kz: usize,
    sx: f64,
    sy: f64,
    sz: f64,
}

impl Ray {
    /// `None` when the ray is not finite or `dir` is zero.
    pub(super) fn new(origin: DVec3, dir: DVec3) -> Option<Ray> {
        if !origin.is_finite() || !dir.is_finite() || dir == DVec3::ZERO {
            return None;
        }
        let a = dir.abs();
        let kz = if a.x >= a.y && a.x >= a.z {
            0
        } else if a.y >= a.z {
            1
        } else {
            2
        };
        let mut kx = (kz + 1) % 3;
        let mut ky = (kx + 1) % 3;
        if dir[kz] < 0.0 {
            std::mem::swap(&mut kx, &mut ky);
        }
        let inv = [1.0 / dir.x, 1.0 / dir.y, 1.0 / dir.z];
        // A zero (or subnormal) component has an infinite reciprocal.
        let zero = inv.map(|i| !i.is_finite());
        Some(Ray {
            o: origin.to_array(),
            inv,
            zero,
            any_zero: zero.contains(&true),
            kx,
            ky,
            kz,
            sx: dir[kx] / dir[kz],
            sy: dir[ky] / dir[kz],
            sz: 1.0 / dir[kz],
        })
    }

    /// Entry and (conservatively enlarged) exit distance of the box; `entry > exit` for a miss.
    #[inline(always)]
    /// `PAR` must be `self.any_zero`: rays with a zero `dir` component test that slab by
    /// containment of the origin (`lo <= o <= hi`, boundary included), since `0 * inf` would be
    /// NaN for an origin on the slab's plane.
    fn slab<const PAR: bool>(&self, n: &Node) -> (f64, f64) {
        let mut t0 = f64::NEG_INFINITY;
        let mut t1 = f64::INFINITY;
        for k in 0..3 {
            if PAR && self.zero[k] {
                if self.o[k] < n.lo[k] || self.o[k] > n.hi[k] {
                    return (f64::INFINITY, f64::NEG_INFINITY);
                }
                continue;
            }
            let a = (n.lo[k] - self.o[k]) * self.inv[k];
            let b = (n.hi[k] - self.o[k]) * self.inv[k];
            // No NaN here (finite reciprocals and bounds): plain comparisons, which compile to
            // single min/max instructions.
            let (near, far) = if a < b { (a, b) } else { (b, a) };
            t0 = if near > t0 { near } else { t0 };
            t1 = if far < t1 { far } else { t1 };
        }
        (t0, slack_up(t1))
    }

    /// Whether the box may hold a hit with `t` in `[t_lo, t_hi]` (`t_hi` already moved up by
    /// [`slack_up`]); returns the computed entry distance.
    #[inline(always)]
    pub(super) fn hits_box<const PAR: bool>(&self, n: &Node, t_lo: f64, t_hi: f64) -> Option<f64> {
        let (t0, t1) = self.slab::<PAR>(n);
        (t0 <= t1 && t1 >= t_lo && t0 <= t_hi).then_some(t0)
    }

    /// The watertight test (module docs): `(t, u, v)` when the ray's line crosses the triangle.
    #[inline(always)]
    pub(super) fn triangle(&self, tri: &[DVec3; 3]) -> Option<(f64, f64, f64)> {
        let (kx, ky, kz) = (self.kx, self.ky, self.kz);
        let rel = |p: DVec3| [p.x - self.o[0], p.y - self.o[1], p.z - self.o[2]];
        let a = rel(tri[0]);
        let b = rel(tri[1]);
        let c = rel(tri[2]);
        let ax = a[kx] - self.sx * a[kz];
        let ay = a[ky] - self.sy * a[kz];
        let bx = b[kx] - self.sx * b[kz];
        let by = b[ky] - self.sy * b[kz];
        let cx = c[kx] - self.sx * c[kz];
        let cy = c[ky] - self.sy * c[kz];
        let u = cx * by - cy * bx;
        let v = ax * cy - ay * cx;
        let w = bx * ay - by * ax;
        if (u < 0.0 || v < 0.0 || w < 0.0) && (u > 0.0 || v > 0.0 || w > 0.0) {
            return None;
        }
        let det = u + v + w;
        // A finite `det` means finite edge functions of one sign, so `|u|, |v| <= |det|` and the
        // barycentrics below are finite; an overflowed `t` is rejected by the interval tests.
        if det == 0.0 || !det.is_finite() {
            return None;
        }
        let tt = u * (self.sz * a[kz]) + v * (self.sz * b[kz]) + w * (self.sz * c[kz]);
        let t = tt / det;
        Some((t, v / det, w / det))
    }
}
