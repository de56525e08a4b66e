//! Exact clipping against the slide: where an edge of a surface triangle crosses the slide plane
//! or one of the slide rectangle's lines, in closed form.
//!
//! Central projection from `L` maps a 3D segment `p(l) = p + l (q - p)` to the slide by a
//! linear-fractional map. With `D(l) = p(l) - L`, slide distance `d = (M - L) . f` and slide axis
//! `e` (`r` or `w`), the slide coordinate along `e` is `(L - M) . e + d (D . e) / (D . f)` (the
//! first term is zero for a projector, whose axis is `f`), so with `K` the line's coordinate less
//! `(L - M) . e` it is on the line at
//!
//! ```text
//! l = (K (D_p . f) - d (D_p . e)) / (d (dD . e) - K (dD . f)),      dD = q - p
//! ```
//!
//! and the segment crosses the slide plane (`(D . f) = d`) at `l = (d - D_p . f) / (dD . f)`.

use glam::{DVec2, DVec3};

use crate::geom::SlideFrame;

/// One of the slide rectangle's four lines, as `coordinate(axis) >= or <= value` in UV.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClipLine {
    /// 0: u, 1: v.
    pub axis: usize,
    /// The UV value on the line (0 or 1).
    pub value: f64,
    /// Keep `uv[axis] >= value` (else `<=`).
    pub keep_above: bool,
}

/// The rectangle `0 <= u, v <= 1`.
pub const RECTANGLE: [ClipLine; 4] = [
    ClipLine {
        axis: 0,
        value: 0.0,
        keep_above: true,
    },
    ClipLine {
        axis: 0,
        value: 1.0,
        keep_above: false,
    },
    ClipLine {
        axis: 1,
        value: 0.0,
        keep_above: true,
    },
    ClipLine {
        axis: 1,
        value: 1.0,
        keep_above: false,
    },
];

impl ClipLine {
    /// Whether `uv` is on the kept side of the line (the line itself counts as inside).
    #[inline]
    pub fn inside(&self, uv: DVec2) -> bool {
        if self.keep_above {
            uv[self.axis] >= self.value
        } else {
            uv[self.axis] <= self.value
        }
    }

    /// The parameter `l` in `[0, 1]` where segment `p -> q` projects onto this line, if it does.
    pub fn crossing(&self, frame: &SlideFrame, light: DVec3, p: DVec3, q: DVec3) -> Option<f64> {
        let f = frame.forward;
        let d = frame.plane_distance(light);
        // slide-plane offset along the axis for UV value `value`
        let (e, k) = if self.axis == 0 {
            (frame.right, (self.value - 0.5) * frame.width)
        } else {
            (frame.up, (0.5 - self.value) * frame.height)
        };
        // the lamp may sit off the slide's axis (a picture seen from an eye): shift by its offset
        let k = k - (light - frame.center).dot(e);
        let dp = p - light;
        let dd = q - p;
        let den = d * dd.dot(e) - k * dd.dot(f);
        let l = (k * dp.dot(f) - d * dp.dot(e)) / den;
        (l.is_finite()).then_some(l.clamp(0.0, 1.0))
    }
}

/// Signed distance of `p` beyond the slide plane (positive: farther from `L` than the slide).
#[inline]
pub fn beyond_slide(frame: &SlideFrame, light: DVec3, p: DVec3) -> f64 {
    (p - light).dot(frame.forward) - frame.plane_distance(light)
}

/// The parameter where segment `p -> q` crosses the slide plane.
pub fn plane_crossing(frame: &SlideFrame, light: DVec3, p: DVec3, q: DVec3) -> Option<f64> {
    let (hp, hq) = (beyond_slide(frame, light, p), beyond_slide(frame, light, q));
    let l = hp / (hp - hq);
    l.is_finite().then_some(l.clamp(0.0, 1.0))
}

/// Clip and border points land on the rectangle's edges up to rounding in their pinning; UVs
/// within this of an edge are put exactly on it (and all into the rectangle), far below the 1e-9
/// of the slide's or picture's size the UVs are exact to.
pub const UV_SNAP: f64 = 1e-10;

/// Clamps `uv` into the unit rectangle and snaps coordinates within [`UV_SNAP`] of an edge onto it.
pub fn snap_to_rectangle(uv: DVec2) -> DVec2 {
    let snap = |c: f64| {
        let c = c.clamp(0.0, 1.0);
        if c < UV_SNAP {
            0.0
        } else if c > 1.0 - UV_SNAP {
            1.0
        } else {
            c
        }
    };
    DVec2::new(snap(uv.x), snap(uv.y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_projects_onto_the_line() {
        let frame = SlideFrame::new(
            DVec3::new(0.0, -6.0, 5.5),
            DVec3::new(0.0, 11.0, -10.0),
            DVec3::Z,
            0.2,
            4.0,
            3.0,
        )
        .unwrap();
        let light = DVec3::new(0.0, -11.0, 10.0);
        let p = DVec3::new(-9.0, 1.0, 0.3);
        let q = DVec3::new(3.0, 2.0, -0.5);
        for line in RECTANGLE {
            let (up, uq) = (
                frame.project(light, p).unwrap().0,
                frame.project(light, q).unwrap().0,
            );
            if line.inside(up) == line.inside(uq) {
                continue;
            }
            let l = line.crossing(&frame, light, p, q).unwrap();
            let uv = frame.project(light, p + (q - p) * l).unwrap().0;
            assert!((uv[line.axis] - line.value).abs() < 1e-13, "{line:?}: {uv}");
        }
    }
}
