//! The slide frame: where a picture sits in space and how its UVs are defined.
//!
//! Given the viewing direction `f` (`M - L` for a projector's slide, `-normal` for a picture),
//! the frame's axes are `w = normalize(up - (up . f) f)` and `r = normalize(f x w)` (seen along
//! `f`, `r` points right and `w` up), both turned by the rotation `q` about `f`:
//! `r' = cos q r + sin q w`, `w' = -sin q r + cos q w`. A point `S` of the slide plane has the
//! glTF texture coordinate
//!
//! ```text
//! u = ((S - M) . r') / a + 1/2,        v = 1/2 - ((S - M) . w') / b
//! ```
//!
//! (v grows downwards because glTF's texture origin is the image's top-left corner).

use glam::{DVec2, DVec3};

use super::Ray;

/// A slide of size `a x b` centred at `center`, with unit axes `right`, `up` and unit viewing
/// direction `forward` (pointing from the viewer / lamp through the slide).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlideFrame {
    /// The slide's centre `M`, in world coordinates (metres).
    pub center: DVec3,
    /// Unit axis `r'` along which `u` grows (the picture's right, seen along `forward`).
    pub right: DVec3,
    /// Unit axis `w'` along which `v` shrinks (the picture's up, seen along `forward`).
    pub up: DVec3,
    /// Unit viewing direction `f`, from the lamp or eye through the slide; `right = forward x up`.
    pub forward: DVec3,
    /// Width `a` of the slide along `right`, in metres.
    pub width: f64,
    /// Height `b` of the slide along `up`, in metres.
    pub height: f64,
}

/// Why a slide frame cannot be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SlideFrameError {
    /// The viewing direction has zero length (the lamp sits on the slide's centre).
    #[error("the viewing direction is zero (the lamp is at the slide's centre)")]
    ZeroForward,
    /// `up` is (nearly) parallel to the viewing direction, so it fixes no picture orientation.
    #[error("`up` is parallel to the viewing direction")]
    UpParallel,
}

/// `up` counts as parallel to the viewing direction when the sine of the angle between them is
/// below this (about 0.006 degrees).
pub const UP_PARALLEL_SINE: f64 = 1e-4;

impl SlideFrame {
    /// Builds the frame from the viewing direction `forward`, the `up` hint and the rotation
    /// (radians, counter-clockwise as seen along `forward`).
    pub fn new(
        center: DVec3,
        forward: DVec3,
        up_hint: DVec3,
        rotation: f64,
        width: f64,
        height: f64,
    ) -> Result<SlideFrame, SlideFrameError> {
        let f = forward
            .try_normalize()
            .ok_or(SlideFrameError::ZeroForward)?;
        let up_len = up_hint.length();
        let w0 = up_hint - f * up_hint.dot(f);
        if !(w0.length() > UP_PARALLEL_SINE * up_len) {
            return Err(SlideFrameError::UpParallel);
        }
        let w = w0.normalize();
        let r = f.cross(w).normalize();
        let (s, c) = rotation.sin_cos();
        let right = r * c + w * s;
        let up = -r * s + w * c;
        Ok(SlideFrame {
            center,
            right,
            up,
            forward: f,
            width,
            height,
        })
    }

    /// The glTF UV of a point of the slide plane (see the module docs).
    #[inline]
    pub fn uv_of(&self, p: DVec3) -> DVec2 {
        let d = p - self.center;
        DVec2::new(
            d.dot(self.right) / self.width + 0.5,
            0.5 - d.dot(self.up) / self.height,
        )
    }

    /// The point of the slide plane with glTF UV `uv`.
    #[inline]
    pub fn point_at(&self, uv: DVec2) -> DVec3 {
        self.center
            + self.right * ((uv.x - 0.5) * self.width)
            + self.up * ((0.5 - uv.y) * self.height)
    }

    /// The four corners at UV (0,0), (1,0), (1,1), (0,1): top-left, top-right, bottom-right,
    /// bottom-left of the picture.
    pub fn corners(&self) -> [DVec3; 4] {
        [
            self.point_at(DVec2::new(0.0, 0.0)),
            self.point_at(DVec2::new(1.0, 0.0)),
            self.point_at(DVec2::new(1.0, 1.0)),
            self.point_at(DVec2::new(0.0, 1.0)),
        ]
    }

    /// Central projection from `eye` into the slide plane: the UV where the line from `eye`
    /// through `p` meets the plane, and the line parameter `s` of the plane point
    /// (`eye + s (p - eye)`; `s < 1` means `p` lies beyond the plane as seen from `eye`).
    /// `None` when `p` is not in front of `eye` along `forward`.
    #[inline]
    pub fn project(&self, eye: DVec3, p: DVec3) -> Option<(DVec2, f64)> {
        let d = p - eye;
        let den = d.dot(self.forward);
        let num = (self.center - eye).dot(self.forward);
        if !(den > 0.0) || !(num > 0.0) {
            return None;
        }
        let s = num / den;
        Some((self.uv_of(eye + d * s), s))
    }

    /// Distance from `eye` to the slide plane along `forward` (`|LM|` for a projector).
    pub fn plane_distance(&self, eye: DVec3) -> f64 {
        (self.center - eye).dot(self.forward)
    }

    /// The ray from `eye` through the slide point with UV `uv`, with `t = 1` on the slide.
    pub fn ray_through(&self, eye: DVec3, uv: DVec2) -> Ray {
        Ray::through(eye, self.point_at(uv))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame() -> SlideFrame {
        SlideFrame::new(
            DVec3::new(0.0, -8.0, 6.0),
            DVec3::new(0.0, 4.0, -2.0),
            DVec3::Z,
            0.3,
            4.0,
            3.0,
        )
        .unwrap()
    }

    #[test]
    fn uv_round_trip_and_axes_are_orthonormal() {
        let f = frame();
        assert!((f.right.dot(f.up)).abs() < 1e-15);
        assert!((f.right.dot(f.forward)).abs() < 1e-15);
        assert!(
            (f.right.cross(f.up) + f.forward).length() < 1e-12
                || (f.forward.cross(f.up) - f.right).length() < 1e-12
        );
        for uv in [
            DVec2::new(0.1, 0.9),
            DVec2::new(0.5, 0.5),
            DVec2::new(1.0, 0.0),
        ] {
            let back = f.uv_of(f.point_at(uv));
            assert!((back - uv).length() < 1e-14, "{back} vs {uv}");
        }
    }

    #[test]
    fn picture_reads_right_way_round() {
        // Seen along forward = +Y with up = +Z, "right" must be +X... forward x up = right:
        let f = SlideFrame::new(DVec3::ZERO, DVec3::Y, DVec3::Z, 0.0, 2.0, 1.0).unwrap();
        assert!((f.right - DVec3::X).length() < 1e-15, "right = {}", f.right);
        // Top-left corner is UV (0, 0): left (-X) and up (+Z).
        assert!((f.point_at(DVec2::ZERO) - DVec3::new(-1.0, 0.0, 0.5)).length() < 1e-15);
    }

    #[test]
    fn rotation_turns_counter_clockwise_as_seen() {
        let q = std::f64::consts::FRAC_PI_2;
        let f = SlideFrame::new(DVec3::ZERO, DVec3::Y, DVec3::Z, q, 2.0, 1.0).unwrap();
        // turned 90 degrees counter-clockwise as seen along +Y: right -> up (+Z)
        assert!((f.right - DVec3::Z).length() < 1e-15, "{}", f.right);
    }

    #[test]
    fn up_parallel_to_forward_is_an_error() {
        assert_eq!(
            SlideFrame::new(DVec3::ZERO, DVec3::Z, DVec3::Z * 2.0, 0.0, 1.0, 1.0),
            Err(SlideFrameError::UpParallel)
        );
    }

    #[test]
    fn projection_hits_the_plane_point() {
        let f = frame();
        let eye = DVec3::new(0.0, -12.0, 8.0);
        let uv = DVec2::new(0.3, 0.7);
        let p = eye + (f.point_at(uv) - eye) * 2.5;
        let (got, s) = f.project(eye, p).unwrap();
        assert!((got - uv).length() < 1e-14);
        assert!((s - 0.4).abs() < 1e-14);
    }
}
