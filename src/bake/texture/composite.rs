//! Putting one sample's light together, in linear light.
//!
//! - `light`: `base x (ambient + sum over the lit projectors of g x slide colour)`, each channel
//!   clamped to 0..1. A slide's colour is premultiplied by its alpha: a transparent part of a
//!   slide throws no light.
//! - `over`: start from the base; each lit projector, in the listed order, covers what is below
//!   by its alpha: `c = c (1 - a) + g x slide colour`. `ambient` plays no part.
//!
//! The base is the surface's own base colour (`keep`: its texture, sampled at the sample's UV,
//! times its factor; white where it has none), white or black.

use glam::DVec2;

use super::filter::MipChain;
use super::sample::Light;
use crate::scene::TextureBlend;

/// A mesh part's own base colour: its factor (linear RGB) and texture.
#[derive(Clone, Debug)]
pub struct PartBase {
    /// The base colour factor, linear RGB.
    pub factor: [f64; 3],
    /// The base colour texture (its alpha is not used), repeating.
    pub texture: Option<MipChain>,
}

/// What the light falls on.
#[derive(Clone, Debug)]
pub enum Base {
    /// One colour everywhere (linear RGB).
    Uniform([f64; 3]),
    /// Each part's own base colour (`keep` on a mesh), indexed by [`super::layout::SampleHit::part`].
    Parts(Vec<PartBase>),
}

impl Base {
    /// The base colour at texture UV `uv` of part `part`; `footprint` is the number of the
    /// bake's texels along one sample step, for filtering the part's texture.
    #[inline]
    pub fn at(&self, part: u32, uv: DVec2, step: DVec2) -> [f64; 3] {
        match self {
            Base::Uniform(c) => *c,
            Base::Parts(parts) => {
                let Some(p) = parts.get(part as usize) else {
                    return [1.0; 3];
                };
                match &p.texture {
                    None => p.factor,
                    Some(t) => {
                        let footprint = (step * t.size()).max_element();
                        let c = t.sample(uv, footprint);
                        // the base colour's alpha is not the texture's business here
                        let a = if c[3] > 0.0 { c[3] } else { 1.0 };
                        [0, 1, 2].map(|k| p.factor[k] * c[k] / a)
                    }
                }
            }
        }
    }
}

/// One sample's colour (linear RGB, 0..1) from its base and its projectors' lights (`None`
/// where a projector does not light it), in order.
#[inline]
pub fn composite(
    blend: TextureBlend,
    ambient: f64,
    base: [f64; 3],
    lights: &[Option<Light>],
) -> [f64; 3] {
    match blend {
        TextureBlend::Light => {
            let mut sum = [ambient; 3];
            for l in lights.iter().flatten() {
                for (k, s) in sum.iter_mut().enumerate() {
                    *s += l.g * l.colour[k];
                }
            }
            [0, 1, 2].map(|k| (base[k] * sum[k]).clamp(0.0, 1.0))
        }
        TextureBlend::Over => {
            let mut c = base;
            for l in lights.iter().flatten() {
                let a = l.colour[3];
                for (k, ck) in c.iter_mut().enumerate() {
                    *ck = *ck * (1.0 - a) + l.g * l.colour[k];
                }
            }
            c.map(|x| x.clamp(0.0, 1.0))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn light(g: f64, rgb: [f64; 3]) -> Option<Light> {
        Some(Light {
            g,
            colour: [rgb[0], rgb[1], rgb[2], 1.0],
            footprint: 0.0,
        })
    }

    #[test]
    fn light_adds_and_over_stacks_in_order() {
        let a = light(0.5, [0.2, 0.4, 0.0]);
        let b = light(1.0, [0.1, 0.0, 0.3]);
        let base = [0.8, 1.0, 0.5];
        let c = composite(TextureBlend::Light, 0.1, base, &[a, b]);
        let want = [
            0.8 * (0.1 + 0.1 + 0.1),
            1.0 * (0.1 + 0.2),
            0.5 * (0.1 + 0.3),
        ];
        for k in 0..3 {
            assert!((c[k] - want[k]).abs() < 1e-12, "{c:?} {want:?}");
        }
        // light is symmetric in its projectors, over is not: the last one lit wins
        let ab = composite(TextureBlend::Over, 0.1, base, &[a, b]);
        let ba = composite(TextureBlend::Over, 0.1, base, &[b, a]);
        assert_eq!(ab, [0.1, 0.0, 0.3]);
        assert_eq!(ba, [0.1, 0.2, 0.0]);
        // an unlit projector leaves what is below
        assert_eq!(
            composite(TextureBlend::Over, 0.1, base, &[a, None]),
            [0.1, 0.2, 0.0]
        );
        assert_eq!(
            composite(TextureBlend::Over, 0.1, base, &[None, None]),
            base
        );
        // light clamps
        let bright = light(1.0, [5.0, 5.0, 5.0]);
        assert_eq!(
            composite(TextureBlend::Light, 0.0, base, &[bright]),
            [1.0; 3]
        );
    }
}
