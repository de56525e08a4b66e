//! The test card's drawing primitives, on an opaque [`RgbaImage`] in pixel coordinates (x right,
//! y down, pixel (x, y) covering [x, x + 1] x [y, y + 1]): text in a 5 x 7 pixel font ([`glyph`])
//! drawn as whole pixels at an integer scale, axis-aligned rectangles with their edges
//! anti-aliased by coverage, and shapes given by signed distance functions with one pixel of
//! anti-aliasing, so flat areas keep their exact colours.

use ::image::{Rgba, RgbaImage};
use glam::DVec2;

/// Width of a glyph in font pixels.
pub const GLYPH_WIDTH: u32 = 5;
/// Height of a glyph in font pixels.
pub const GLYPH_HEIGHT: u32 = 7;
/// Horizontal advance from one glyph to the next, in font pixels (one pixel of spacing).
const GLYPH_ADVANCE: u32 = GLYPH_WIDTH + 1;

/// The 5 x 7 font: one byte per row, top row first, bit 4 = leftmost pixel. Covers `A-Z`, `0-9`,
/// `x` (as in "1024x768"), `-`, `.`, `:` and space; `None` for anything else.
pub fn glyph(c: char) -> Option<[u8; 7]> {
    Some(match c {
        'A' => [0x0e, 0x11, 0x11, 0x1f, 0x11, 0x11, 0x11],
        'B' => [0x1e, 0x11, 0x11, 0x1e, 0x11, 0x11, 0x1e],
        'C' => [0x0e, 0x11, 0x10, 0x10, 0x10, 0x11, 0x0e],
        'D' => [0x1e, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1e],
        'E' => [0x1f, 0x10, 0x10, 0x1e, 0x10, 0x10, 0x1f],
        'F' => [0x1f, 0x10, 0x10, 0x1e, 0x10, 0x10, 0x10],
        'G' => [0x0e, 0x11, 0x10, 0x17, 0x11, 0x11, 0x0f],
        'H' => [0x11, 0x11, 0x11, 0x1f, 0x11, 0x11, 0x11],
        'I' => [0x0e, 0x04, 0x04, 0x04, 0x04, 0x04, 0x0e],
        'J' => [0x07, 0x02, 0x02, 0x02, 0x02, 0x12, 0x0c],
        'K' => [0x11, 0x12, 0x14, 0x18, 0x14, 0x12, 0x11],
        'L' => [0x10, 0x10, 0x10, 0x10, 0x10, 0x10, 0x1f],
        'M' => [0x11, 0x1b, 0x15, 0x15, 0x11, 0x11, 0x11],
        'N' => [0x11, 0x11, 0x19, 0x15, 0x13, 0x11, 0x11],
        'O' => [0x0e, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0e],
        'P' => [0x1e, 0x11, 0x11, 0x1e, 0x10, 0x10, 0x10],
        'Q' => [0x0e, 0x11, 0x11, 0x11, 0x15, 0x12, 0x0d],
        'R' => [0x1e, 0x11, 0x11, 0x1e, 0x14, 0x12, 0x11],
        'S' => [0x0f, 0x10, 0x10, 0x0e, 0x01, 0x01, 0x1e],
        'T' => [0x1f, 0x04, 0x04, 0x04, 0x04, 0x04, 0x04],
        'U' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x11, 0x0e],
        'V' => [0x11, 0x11, 0x11, 0x11, 0x11, 0x0a, 0x04],
        'W' => [0x11, 0x11, 0x11, 0x15, 0x15, 0x15, 0x0a],
        'X' => [0x11, 0x11, 0x0a, 0x04, 0x0a, 0x11, 0x11],
        'Y' => [0x11, 0x11, 0x0a, 0x04, 0x04, 0x04, 0x04],
        'Z' => [0x1f, 0x01, 0x02, 0x04, 0x08, 0x10, 0x1f],
        '0' => [0x0e, 0x11, 0x13, 0x15, 0x19, 0x11, 0x0e],
        '1' => [0x04, 0x0c, 0x04, 0x04, 0x04, 0x04, 0x0e],
        '2' => [0x0e, 0x11, 0x01, 0x02, 0x04, 0x08, 0x1f],
        '3' => [0x1f, 0x02, 0x04, 0x02, 0x01, 0x11, 0x0e],
        '4' => [0x02, 0x06, 0x0a, 0x12, 0x1f, 0x02, 0x02],
        '5' => [0x1f, 0x10, 0x1e, 0x01, 0x01, 0x11, 0x0e],
        '6' => [0x06, 0x08, 0x10, 0x1e, 0x11, 0x11, 0x0e],
        '7' => [0x1f, 0x01, 0x02, 0x04, 0x08, 0x08, 0x08],
        '8' => [0x0e, 0x11, 0x11, 0x0e, 0x11, 0x11, 0x0e],
        '9' => [0x0e, 0x11, 0x11, 0x0f, 0x01, 0x02, 0x0c],
        'x' => [0x00, 0x00, 0x11, 0x0a, 0x04, 0x0a, 0x11],
        '-' => [0x00, 0x00, 0x00, 0x1f, 0x00, 0x00, 0x00],
        '.' => [0x00, 0x00, 0x00, 0x00, 0x00, 0x0c, 0x0c],
        ':' => [0x00, 0x0c, 0x0c, 0x00, 0x0c, 0x0c, 0x00],
        ' ' => [0x00; 7],
        _ => return None,
    })
}

/// Width in pixels of `text` in the card font at integer `scale`.
pub(super) fn text_width(text: &str, scale: u32) -> u32 {
    let n = text.chars().count() as u32;
    (n * GLYPH_ADVANCE).saturating_sub(1) * scale
}

/// Draws `text` with its top-left corner at (`left`, `top`), each font pixel a `scale` x `scale`
/// square of exactly `color`. Characters without a glyph are drawn as a hollow box.
pub(super) fn draw_text(
    img: &mut RgbaImage,
    text: &str,
    left: i64,
    top: i64,
    scale: u32,
    color: Rgba<u8>,
) {
    const TOFU: [u8; 7] = [0x1f, 0x11, 0x11, 0x11, 0x11, 0x11, 0x1f];
    let scale = i64::from(scale);
    for (k, c) in text.chars().enumerate() {
        let rows = glyph(c).unwrap_or(TOFU);
        let gx = left + k as i64 * i64::from(GLYPH_ADVANCE) * scale;
        for (j, bits) in rows.iter().enumerate() {
            for i in 0..GLYPH_WIDTH {
                if bits >> (GLYPH_WIDTH - 1 - i) & 1 == 1 {
                    let x = gx + i64::from(i) * scale;
                    let y = top + j as i64 * scale;
                    fill_pixels(img, x, y, x + scale, y + scale, color);
                }
            }
        }
    }
}

/// Sets the pixels x0..x1, y0..y1 (half-open, clipped to the image) to `color`.
fn fill_pixels(img: &mut RgbaImage, x0: i64, y0: i64, x1: i64, y1: i64, color: Rgba<u8>) {
    let (w, h) = (i64::from(img.width()), i64::from(img.height()));
    for y in y0.clamp(0, h)..y1.clamp(0, h) {
        for x in x0.clamp(0, w)..x1.clamp(0, w) {
            img.put_pixel(x as u32, y as u32, color);
        }
    }
}

/// Blends `color` at `opacity` over the axis-aligned rectangle [x0, x1] x [y0, y1] (pixel
/// coordinates, edges anti-aliased by their coverage of each pixel).
pub(super) fn fill_rect(
    img: &mut RgbaImage,
    x0: f64,
    y0: f64,
    x1: f64,
    y1: f64,
    color: Rgba<u8>,
    opacity: f64,
) {
    let (w, h) = (f64::from(img.width()), f64::from(img.height()));
    let (ix0, iy0) = (
        x0.floor().clamp(0.0, w) as u32,
        y0.floor().clamp(0.0, h) as u32,
    );
    let (ix1, iy1) = (
        x1.ceil().clamp(0.0, w) as u32,
        y1.ceil().clamp(0.0, h) as u32,
    );
    for y in iy0..iy1 {
        let cy = (y1.min(f64::from(y + 1)) - y0.max(f64::from(y))).clamp(0.0, 1.0);
        for x in ix0..ix1 {
            let cx = (x1.min(f64::from(x + 1)) - x0.max(f64::from(x))).clamp(0.0, 1.0);
            blend(img, x, y, color, cx * cy * opacity);
        }
    }
}

/// Fills the shape `sdf < 0` within `bbox` = [x0, y0, x1, y1], with coverage
/// clamp(1/2 - sdf(pixel centre), 0, 1): pixels at least half a pixel inside get exactly `color`.
///
/// `sdf` is the signed distance in pixels (negative inside), or at least 1-Lipschitz (|sdf(p) -
/// sdf(q)| <= |p - q|): blocks of [`SDF_BLOCK`]^2 pixels whose centre is farther than the block's
/// half diagonal + 1/2 from the edge are skipped or filled whole without evaluating each pixel.
pub(super) fn draw_shape(
    img: &mut RgbaImage,
    bbox: [f64; 4],
    sdf: impl Fn(DVec2) -> f64,
    color: Rgba<u8>,
) {
    let (w, h) = (f64::from(img.width()), f64::from(img.height()));
    let (x0, y0) = (
        bbox[0].floor().clamp(0.0, w) as u32,
        bbox[1].floor().clamp(0.0, h) as u32,
    );
    let (x1, y1) = (
        bbox[2].ceil().clamp(0.0, w) as u32,
        bbox[3].ceil().clamp(0.0, h) as u32,
    );
    let reach = f64::from(SDF_BLOCK) * std::f64::consts::FRAC_1_SQRT_2 + 0.5;
    for by in (y0..y1).step_by(SDF_BLOCK as usize) {
        let by1 = (by + SDF_BLOCK).min(y1);
        for bx in (x0..x1).step_by(SDF_BLOCK as usize) {
            let bx1 = (bx + SDF_BLOCK).min(x1);
            let mid = DVec2::new(f64::from(bx + bx1), f64::from(by + by1)) / 2.0;
            let d = sdf(mid);
            if d > reach {
                continue;
            }
            for y in by..by1 {
                for x in bx..bx1 {
                    let alpha = if d < -reach {
                        1.0
                    } else {
                        0.5 - sdf(DVec2::new(f64::from(x) + 0.5, f64::from(y) + 0.5))
                    };
                    blend(img, x, y, color, alpha);
                }
            }
        }
    }
}

/// Side in pixels of the blocks [`draw_shape`] tests as a whole.
const SDF_BLOCK: u32 = 8;

/// out = alpha color + (1 - alpha) old, on an opaque image; alpha >= 1 writes `color` exactly.
fn blend(img: &mut RgbaImage, x: u32, y: u32, color: Rgba<u8>, alpha: f64) {
    if alpha <= 0.0 || alpha.is_nan() {
        return;
    }
    if alpha >= 1.0 {
        img.put_pixel(x, y, color);
        return;
    }
    let old = img.get_pixel_mut(x, y);
    for k in 0..3 {
        let v = alpha * f64::from(color.0[k]) + (1.0 - alpha) * f64::from(old.0[k]);
        old.0[k] = (v + 0.5).clamp(0.0, 255.0) as u8; // round half up; v >= 0
    }
}

/// The square [c - r, c + r] as a bbox for [`draw_shape`].
pub(super) fn circle_box(c: DVec2, r: f64) -> [f64; 4] {
    [c.x - r, c.y - r, c.x + r, c.y + r]
}

/// Signed distance from `q` (in the first quadrant, relative to the centre) to the box with
/// half-sizes `half`: |max(q - half, 0)| + min(max component of (q - half), 0).
pub(super) fn sd_box(q: DVec2, half: DVec2) -> f64 {
    let d = q - half;
    d.max(DVec2::ZERO).length() + d.x.max(d.y).min(0.0)
}

/// Signed distance from `p` to the simple polygon `v` (negative inside): the distance to the
/// nearest edge, signed by the even-odd crossing count of a ray from `p`.
pub(super) fn sd_polygon(p: DVec2, v: &[DVec2]) -> f64 {
    let Some(&last) = v.last() else {
        return f64::INFINITY;
    };
    let mut dist2 = f64::INFINITY;
    let mut inside = false;
    let mut a = last;
    for &b in v {
        let e = b - a;
        let wv = p - a;
        let t = if e.length_squared() > 0.0 {
            (wv.dot(e) / e.length_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        dist2 = dist2.min((wv - e * t).length_squared());
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) * e.x / e.y {
            inside = !inside;
        }
        a = b;
    }
    if inside { -dist2.sqrt() } else { dist2.sqrt() }
}
