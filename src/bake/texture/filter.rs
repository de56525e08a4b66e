//! Pictures in linear light for the texture bake: sRGB <-> linear conversion, bilinear sampling
//! and a mip chain sampled trilinearly at a level of detail, so that a texel whose footprint
//! covers many slide texels sees their mean instead of one of them (no aliasing).
//!
//! Conventions: texel `(i, j)` of a `w x h` image has its centre at UV `((i + 1/2) / w,
//! (j + 1/2) / h)`, row 0 at the top (glTF's origin). Colours are premultiplied linear RGBA
//! (`[r a, g a, b a, a]`), so filtering never bleeds the colour of transparent texels.

use glam::DVec2;
use image::RgbaImage;

/// The sRGB transfer function's inverse: an 8-bit-coded sRGB value (0..1) to linear light.
pub fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear light (0..1, clamped) to sRGB (0..1).
pub fn linear_to_srgb(c: f64) -> f64 {
    let c = c.clamp(0.0, 1.0);
    if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// Linear light to an 8-bit sRGB code, rounded to nearest.
pub fn linear_to_srgb8(c: f64) -> u8 {
    (linear_to_srgb(c) * 255.0).round() as u8
}

/// [`linear_to_srgb8`] by table: the smallest linear value of each 8-bit code, found once by
/// bisection on the function itself, so a lookup answers exactly what the function does (it is
/// monotone: a clamp, `powf` and rounding), without a `powf` per channel.
#[derive(Clone, Debug)]
pub struct Srgb8Lut {
    /// `start[k]`: the smallest `c` with `linear_to_srgb8(c) >= k` (`start[0]` unused).
    start: [f64; 256],
    /// For each of [`Self::BUCKETS`] equal steps of 0..1, the code of the step's lower end.
    bucket: Vec<u8>,
}

impl Srgb8Lut {
    /// Steps of the bucket index over 0..1.
    const BUCKETS: usize = 4096;

    /// The table (256 bisections over `f64` bit patterns; microseconds).
    pub fn new() -> Srgb8Lut {
        let mut start = [0.0; 256];
        for (k, s) in start.iter_mut().enumerate().skip(1) {
            // positive f64s order like their bit patterns: bisect on the bits in [0, 1]
            let (mut lo, mut hi) = (0u64, 1.0f64.to_bits());
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if usize::from(linear_to_srgb8(f64::from_bits(mid))) >= k {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            *s = f64::from_bits(lo);
        }
        let bucket = (0..Self::BUCKETS)
            .map(|b| {
                let c = b as f64 / Self::BUCKETS as f64;
                start[1..].partition_point(|&t| t <= c) as u8
            })
            .collect();
        Srgb8Lut { start, bucket }
    }

    /// The 8-bit sRGB code of linear `c`: `linear_to_srgb8(c)`.
    #[inline]
    pub fn encode(&self, c: f64) -> u8 {
        if !(c > 0.0) {
            return linear_to_srgb8(c);
        }
        if c >= 1.0 {
            return 255;
        }
        let mut k = self.bucket[(c * Self::BUCKETS as f64) as usize];
        while k < 255 && self.start[k as usize + 1] <= c {
            k += 1;
        }
        k
    }
}

impl Default for Srgb8Lut {
    fn default() -> Srgb8Lut {
        Srgb8Lut::new()
    }
}

/// `x.floor()`, without the library call the baseline x86-64 target makes of it (no SSE4.1
/// rounding instruction): by truncation where that is exact (`|x| < 2^52`), else the library.
#[inline]
fn floor(x: f64) -> f64 {
    if x.abs() < 4.0e15 {
        let t = x as i64 as f64;
        if t > x { t - 1.0 } else { t }
    } else {
        x.floor()
    }
}

/// How sampling outside 0..1 is answered.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Wrap {
    /// The nearest edge texel (slides: the lit test has already kept UVs inside).
    Clamp,
    /// The picture repeats (glTF's default sampler, for a mesh's own base colour texture).
    Repeat,
}

/// A picture in premultiplied linear RGBA, `f32` per channel.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearImage {
    /// Width in texels.
    pub width: usize,
    /// Height in texels.
    pub height: usize,
    /// Premultiplied linear RGBA, row by row from the top.
    pub texels: Vec<[f32; 4]>,
}

impl LinearImage {
    /// Decodes an 8-bit sRGB RGBA picture (alpha linear, as PNG stores it).
    pub fn from_srgb8(rgba: &RgbaImage) -> LinearImage {
        let lut: Vec<f32> = (0..256)
            .map(|i| srgb_to_linear(f64::from(i) / 255.0) as f32)
            .collect();
        let texels = rgba
            .pixels()
            .map(|p| {
                let a = f32::from(p[3]) / 255.0;
                [
                    lut[p[0] as usize] * a,
                    lut[p[1] as usize] * a,
                    lut[p[2] as usize] * a,
                    a,
                ]
            })
            .collect();
        LinearImage {
            width: rgba.width() as usize,
            height: rgba.height() as usize,
            texels,
        }
    }

    fn at(&self, x: i64, y: i64, wrap: Wrap) -> [f32; 4] {
        let (w, h) = (self.width as i64, self.height as i64);
        let (x, y) = match wrap {
            Wrap::Clamp => (x.clamp(0, w - 1), y.clamp(0, h - 1)),
            Wrap::Repeat => (x.rem_euclid(w), y.rem_euclid(h)),
        };
        self.texels[(y * w + x) as usize]
    }

    /// The bilinear interpolation of the four texels around `uv`.
    #[inline]
    pub fn bilinear(&self, uv: DVec2, wrap: Wrap) -> [f64; 4] {
        let x = uv.x * self.width as f64 - 0.5;
        let y = uv.y * self.height as f64 - 0.5;
        let (x0, y0) = (floor(x), floor(y));
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let (w, h) = (self.width as i64, self.height as i64);
        let t = if x0 >= 0 && y0 >= 0 && x0 + 1 < w && y0 + 1 < h {
            // inside: no wrapping to do
            let k = (y0 * w + x0) as usize;
            let (w, t) = (self.width, &self.texels);
            [t[k], t[k + 1], t[k + w], t[k + w + 1]]
        } else {
            [
                self.at(x0, y0, wrap),
                self.at(x0 + 1, y0, wrap),
                self.at(x0, y0 + 1, wrap),
                self.at(x0 + 1, y0 + 1, wrap),
            ]
        };
        let w = [
            (1.0 - fx) * (1.0 - fy),
            fx * (1.0 - fy),
            (1.0 - fx) * fy,
            fx * fy,
        ];
        let mut out = [0.0; 4];
        for (texel, weight) in t.iter().zip(w) {
            for c in 0..4 {
                out[c] += f64::from(texel[c]) * weight;
            }
        }
        out
    }

    /// The next mip level: each texel the mean of the (up to) 2 x 2 texels it covers.
    fn half(&self) -> LinearImage {
        let (w, h) = (self.width.div_ceil(2), self.height.div_ceil(2));
        let mut texels = Vec::with_capacity(w * h);
        for y in 0..h {
            for x in 0..w {
                let xs = [2 * x, (2 * x + 1).min(self.width - 1)];
                let ys = [2 * y, (2 * y + 1).min(self.height - 1)];
                let mut sum = [0.0f32; 4];
                for &yy in &ys {
                    for &xx in &xs {
                        let t = self.texels[yy * self.width + xx];
                        for c in 0..4 {
                            sum[c] += t[c];
                        }
                    }
                }
                texels.push(sum.map(|s| s * 0.25));
            }
        }
        LinearImage {
            width: w,
            height: h,
            texels,
        }
    }
}

/// A picture and its mip levels down to 1 x 1: level `k` is about `2^-k` of the size.
#[derive(Clone, Debug)]
pub struct MipChain {
    /// Level 0 (the picture itself) first, down to 1 x 1.
    pub levels: Vec<LinearImage>,
    /// How UVs outside 0..1 are answered.
    pub wrap: Wrap,
}

impl MipChain {
    /// The chain of a decoded 8-bit sRGB picture.
    pub fn new(rgba: &RgbaImage, wrap: Wrap) -> MipChain {
        let mut levels = vec![LinearImage::from_srgb8(rgba)];
        while let Some(last) = levels.last().filter(|l| l.width > 1 || l.height > 1) {
            let next = last.half();
            levels.push(next);
        }
        MipChain { levels, wrap }
    }

    /// The full-size picture's width and height in texels.
    pub fn size(&self) -> DVec2 {
        DVec2::new(self.levels[0].width as f64, self.levels[0].height as f64)
    }

    /// Trilinear sample at `uv`: `footprint` is how many level-0 texels one sample spans
    /// (below 1: plain bilinear on level 0).
    #[inline]
    pub fn sample(&self, uv: DVec2, footprint: f64) -> [f64; 4] {
        let lod = if footprint > 1.0 {
            footprint.log2()
        } else {
            0.0
        };
        let top = (self.levels.len() - 1) as f64;
        let lod = lod.min(top);
        let k = lod.floor();
        let f = lod - k;
        let a = self.levels[k as usize].bilinear(uv, self.wrap);
        if f == 0.0 {
            return a;
        }
        let b = self.levels[(k as usize + 1).min(self.levels.len() - 1)].bilinear(uv, self.wrap);
        [0, 1, 2, 3].map(|c| a[c] * (1.0 - f) + b[c] * f)
    }

    /// Bilinear on level 0, whatever the footprint (a reference without filtering).
    pub fn sample_unfiltered(&self, uv: DVec2) -> [f64; 4] {
        self.levels[0].bilinear(uv, self.wrap)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgba;

    /// The table answers what the function does: at random values, at every code's boundary
    /// and the floats beside it, and outside 0..1.
    /// The fast floor is the library's at integers, beside them, at random and huge values.
    #[test]
    fn floor_is_the_library_floor() {
        let mut rng = crate::math::rng::SplitMix64::new(11);
        let mut xs = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            4.0e15,
            -4.0e15,
            1e300,
            -1e300,
            f64::NAN,
        ];
        for _ in 0..100_000 {
            let x = (rng.unit() - 0.5) * 2f64.powi((rng.next_u64() % 60) as i32);
            xs.extend([x, x.floor(), x.floor().next_up(), x.floor().next_down()]);
        }
        for x in xs {
            let (a, b) = (floor(x), x.floor());
            assert!(a == b || (a.is_nan() && b.is_nan()), "{x}: {a} {b}");
        }
    }

    #[test]
    fn srgb8_table_equals_the_function() {
        let lut = Srgb8Lut::new();
        let mut rng = crate::math::rng::SplitMix64::new(5);
        for _ in 0..200_000 {
            let c = rng.unit();
            assert_eq!(lut.encode(c), linear_to_srgb8(c), "{c}");
            let small = c * 1e-3;
            assert_eq!(lut.encode(small), linear_to_srgb8(small), "{small}");
        }
        for k in 1..256 {
            let b = lut.start[k].to_bits();
            for bits in b.saturating_sub(3)..=b + 3 {
                let c = f64::from_bits(bits);
                assert_eq!(lut.encode(c), linear_to_srgb8(c), "{c}");
            }
        }
        for c in [-1.0, -0.0, 0.0, 1.0, 1.5, f64::INFINITY, f64::NAN, 1e-300] {
            assert_eq!(lut.encode(c), linear_to_srgb8(c), "{c}");
        }
    }

    #[test]
    fn srgb_round_trips_every_8_bit_code() {
        for i in 0..=255u8 {
            let lin = srgb_to_linear(f64::from(i) / 255.0);
            assert_eq!(linear_to_srgb8(lin), i);
        }
    }

    #[test]
    fn bilinear_hits_texel_centres_and_mips_keep_the_mean() {
        let img = RgbaImage::from_fn(6, 3, |x, y| Rgba([(x * 40) as u8, (y * 100) as u8, 7, 255]));
        let chain = MipChain::new(&img, Wrap::Clamp);
        let lin = &chain.levels[0];
        let c = lin.bilinear(DVec2::new(2.5 / 6.0, 1.5 / 3.0), Wrap::Clamp);
        assert!((c[0] - srgb_to_linear(80.0 / 255.0)).abs() < 1e-6);
        assert!((c[1] - srgb_to_linear(100.0 / 255.0)).abs() < 1e-6);
        // halfway between two texel centres: their mean
        let m = lin.bilinear(DVec2::new(3.0 / 6.0, 1.5 / 3.0), Wrap::Clamp);
        let want = 0.5 * (srgb_to_linear(80.0 / 255.0) + srgb_to_linear(120.0 / 255.0));
        assert!((m[0] - want).abs() < 1e-6);
        // levels 6x3 -> 3x2 -> 2x1 -> 1x1
        let sizes: Vec<(usize, usize)> = chain.levels.iter().map(|l| (l.width, l.height)).collect();
        assert_eq!(sizes, [(6, 3), (3, 2), (2, 1), (1, 1)]);
        // an even-sized picture's top level is its exact mean
        let img = RgbaImage::from_fn(4, 4, |x, y| Rgba([((x + 4 * y) * 16) as u8, 0, 0, 255]));
        let chain = MipChain::new(&img, Wrap::Clamp);
        let mean: f64 = chain.levels[0]
            .texels
            .iter()
            .map(|t| f64::from(t[0]))
            .sum::<f64>()
            / 16.0;
        let top = chain.levels.last().unwrap().texels[0][0];
        assert!((f64::from(top) - mean).abs() < 1e-6);
        assert_eq!(chain.sample(DVec2::splat(0.5), 1e9)[0], f64::from(top));
    }
}
