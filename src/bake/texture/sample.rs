//! One projector's light at one sample: the projection bake's rules, applied to a point.
//!
//! The exact slide UV is [`ProjectionInput::exact_uv`] (central projection from `L`, only for
//! points beyond the slide plane); the point is lit when that UV lies inside the slide and, with
//! `shadows`, when the ray from `L` meets the surface nowhere between the slide plane and the
//! point (the surface method's shadow ray, with its [`SAME_POINT_RELATIVE`] margin, skipped where
//! the lamp is proven to meet the surface at most once). The shading `g` is [`shade`]. The
//! slide's colour is taken from its mip chain at the sample's footprint: the Jacobian of
//! sample -> slide texels, from the surface's Jacobian ([`SampleHit::dpdx`], `dpdy`) and the
//! derivative of the central projection.

use glam::{DVec2, DVec3};

use super::filter::MipChain;
use super::layout::SampleHit;
use crate::bake::projection::{ProjectionInput, SAME_POINT_RELATIVE};
use crate::bake::shade;
use crate::geom::Ray;
use crate::surface::{PosedSingleHit, SurfaceParam, SurfacePoint};

/// A projector as the texture bake uses it.
pub struct TexProjector<'a> {
    /// The projection's input (lamp, slide frame, surface, shadows, brightness).
    pub input: ProjectionInput<'a>,
    /// The slide's picture in linear light.
    pub image: &'a MipChain,
    /// Proven: every ray from the lamp through the slide meets the surface at most once.
    single_hit: Option<PosedSingleHit>,
    /// The surface is a plane: a ray from the lamp meets it once, at the point itself, so no
    /// point of it is shadowed and no ray is cast.
    flat: bool,
    /// Shadow rays are cast from `L` with this margin before the point (a length).
    same_point: f64,
}

/// One projector's linear forms along an affine row of texel centres ([`TexProjector::affine_row`]).
#[derive(Clone, Copy, Debug)]
pub struct AffineRow {
    /// `p - L` at texel 0, and its change per texel.
    d0: DVec3,
    step: DVec3,
    /// Homogeneous slide coordinates `(u W, v W, W)` at texel 0, and their change per texel.
    h0: DVec3,
    dh: DVec3,
    /// Their change per sample step along the grid's `x` and `y`.
    ex: DVec3,
    ey: DVec3,
    /// `|LM|`.
    num: f64,
    /// The surface's unit normal.
    normal: DVec3,
}

/// The light one projector puts on one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Shading `g`.
    pub g: f64,
    /// The slide's premultiplied linear RGBA there, filtered over the footprint.
    pub colour: [f64; 4],
    /// Slide texels along one sample step (the larger of the two grid directions).
    pub footprint: f64,
}

impl<'a> TexProjector<'a> {
    /// The projector of `input`, showing `image`.
    pub fn new(input: ProjectionInput<'a>, image: &'a MipChain) -> TexProjector<'a> {
        let single_hit = if input.shadows {
            input
                .surface
                .single_hit_from(input.light, &input.frame.corners())
        } else {
            None
        };
        let same_point = SAME_POINT_RELATIVE * input.surface.scale();
        let flat = input.surface.local.kind() == "plane";
        TexProjector {
            input,
            image,
            single_hit,
            flat,
            same_point,
        }
    }

    /// Whether the lamp sees `p` past the surface (the shadow test alone); counts the ray.
    fn unshadowed(&self, p: DVec3, rays: &mut u64) -> bool {
        let input = &self.input;
        if !input.shadows || self.single_hit.is_some() || self.flat {
            return true;
        }
        let Some((_, s_slide)) = input.frame.project(input.light, p) else {
            return false;
        };
        *rays += 1;
        let len = (p - input.light).length();
        let margin = self.same_point / len.max(f64::MIN_POSITIVE);
        let ray = Ray::through(input.light, p);
        input
            .surface
            .cast_ray(&ray, (s_slide, 1.0 - margin.max(1e-12)), input.intersect)
            .is_none()
    }

    /// The texels `x` of a row whose centres lie at `origin + x step` (world; an affine row,
    /// `0 <= x < width`) that this projector may light, as an inclusive range; `None`: it lights
    /// none of them. The lit test's parts that need no shadow ray (beyond the slide plane, inside
    /// the slide) are linear in homogeneous slide coordinates `(X, Y, W) = (u W, v W, (p - L) .
    /// forward)`, so along the row each is `a + b x >= 0`: `W >= |LM|`, `0 <= X <= W`,
    /// `0 <= Y <= W`. Each test is widened by `1e-9` of its terms' size, so a texel outside the
    /// range fails the exact test too (its rounding is some `1e-16` of that size), and the range
    /// is widened by one texel.
    pub fn maybe_lit(&self, origin: DVec3, step: DVec3, width: usize) -> Option<(usize, usize)> {
        let f = &self.input.frame;
        let l = self.input.light;
        let all = Some((0, width.saturating_sub(1)));
        let num = f.plane_distance(l);
        if !(num > 0.0) || width == 0 {
            return all;
        }
        let lc = l - f.center;
        let kx = f.forward * (lc.dot(f.right) / f.width + 0.5) + f.right * (num / f.width);
        let ky = f.forward * (0.5 - lc.dot(f.up) / f.height) - f.up * (num / f.height);
        let forms = [
            (f.forward, -num),
            (kx, 0.0),
            (f.forward - kx, 0.0),
            (ky, 0.0),
            (f.forward - ky, 0.0),
        ];
        let d0 = origin - l;
        let last = (width - 1) as f64;
        let size = d0.length().max((d0 + step * last).length()) + lc.length() + num;
        let (mut lo, mut hi) = (0.0f64, last);
        for (k, c) in forms {
            let (a, b) = (k.dot(d0) + c, k.dot(step));
            let eps = 1e-9 * k.length() * size;
            if !(a.is_finite() && b.is_finite() && eps.is_finite()) {
                return all;
            }
            // a + b x >= -eps
            if b > 0.0 {
                lo = lo.max((-eps - a) / b);
            } else if b < 0.0 {
                hi = hi.min((-eps - a) / b);
            } else if a < -eps {
                return None;
            }
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return all;
        }
        let lo = (lo.floor() - 1.0).max(0.0);
        let hi = (hi.ceil() + 1.0).min(last);
        (lo <= hi).then_some((lo as usize, hi as usize))
    }

    /// The slide texels one step `e` (world) at `p` moves the slide point by.
    fn slide_step(&self, p: DVec3, e: DVec3) -> DVec2 {
        let f = &self.input.frame;
        let d = p - self.input.light;
        let den = d.dot(f.forward);
        let s = f.plane_distance(self.input.light) / den;
        let dq = (e - d * (f.forward.dot(e) / den)) * s;
        DVec2::new(dq.dot(f.right) / f.width, -dq.dot(f.up) / f.height) * self.image.size()
    }

    /// This projector's linear forms along an affine row of texel centres (a plane: the centre
    /// of texel `x` at `origin + x step`, one `normal` and sample Jacobian `dpdx`, `dpdy`), for
    /// [`Self::light_affine`]; `None` where a point's light needs more than the forms (a shadow
    /// ray, or a lamp not in front of the slide plane).
    pub fn affine_row(
        &self,
        origin: DVec3,
        step: DVec3,
        normal: DVec3,
        dpdx: DVec3,
        dpdy: DVec3,
    ) -> Option<AffineRow> {
        let unshadowed = !self.input.shadows || self.single_hit.is_some() || self.flat;
        let f = &self.input.frame;
        let l = self.input.light;
        let num = f.plane_distance(l);
        if !unshadowed || !(num > 0.0) {
            return None;
        }
        let lc = l - f.center;
        let kx = f.forward * (lc.dot(f.right) / f.width + 0.5) + f.right * (num / f.width);
        let ky = f.forward * (0.5 - lc.dot(f.up) / f.height) - f.up * (num / f.height);
        let forms = |e: DVec3| DVec3::new(kx.dot(e), ky.dot(e), f.forward.dot(e));
        let d0 = origin - l;
        Some(AffineRow {
            d0,
            step,
            h0: forms(d0),
            dh: forms(step),
            ex: forms(dpdx),
            ey: forms(dpdy),
            num,
            normal,
        })
    }

    /// The light at texel `x` of an affine row ([`Self::affine_row`]): the same rules as
    /// [`Self::light`], from the row's linear forms (the homogeneous slide coordinates
    /// `(u W, v W, W)` of the point, one division each for `u` and `v`), so no surface evaluation
    /// and no central projection per point; the results agree with [`Self::light`]'s to rounding.
    #[inline]
    pub fn light_affine(&self, row: &AffineRow, x: usize, filter: bool) -> Option<Light> {
        let xf = x as f64;
        let w = row.h0.z + row.dh.z * xf;
        if !(w > 0.0) || !(row.num / w <= 1.0) {
            return None;
        }
        let u = (row.h0.x + row.dh.x * xf) / w;
        let v = (row.h0.y + row.dh.y * xf) / w;
        if !(0.0..=1.0).contains(&u) || !(0.0..=1.0).contains(&v) {
            return None;
        }
        let d = row.d0 + row.step * xf;
        let len = d.length();
        let cos = if len > 0.0 {
            (d.dot(row.normal) / len).abs()
        } else {
            0.0
        };
        let b = self.input.brightness;
        let g = (b + cos * (1.0 - b)).clamp(0.0, 1.0);
        let size = self.image.size();
        let fx = DVec2::new(row.ex.x - u * row.ex.z, row.ex.y - v * row.ex.z) / w * size;
        let fy = DVec2::new(row.ey.x - u * row.ey.z, row.ey.y - v * row.ey.z) / w * size;
        // max(sqrt a, sqrt b) = sqrt(max(a, b)) exactly (sqrt is monotonic and rounded once)
        let footprint = fx.length_squared().max(fy.length_squared()).sqrt();
        let uv = DVec2::new(u, v);
        Some(self.light_at(g, uv, footprint, filter))
    }

    /// The light of shading `g` at slide UV `uv` over `footprint` slide texels (filtered over
    /// it unless `filter` is false; a footprint that is not finite counts as 0).
    fn light_at(&self, g: f64, uv: DVec2, footprint: f64, filter: bool) -> Light {
        let colour = if filter {
            self.image.sample(uv, footprint)
        } else {
            self.image.sample_unfiltered(uv)
        };
        let footprint = if footprint.is_finite() {
            footprint
        } else {
            0.0
        };
        Light {
            g,
            colour,
            footprint,
        }
    }

    /// The light at `hit`, or `None` where it is not lit; `filter` false samples the picture
    /// without its mip chain (a reference). Shadow rays cast are added to `rays`.
    pub fn light(&self, hit: &SampleHit, filter: bool, rays: &mut u64) -> Option<Light> {
        let uv = self.input.exact_uv(hit.point)?;
        if !(0.0..=1.0).contains(&uv.x) || !(0.0..=1.0).contains(&uv.y) {
            return None;
        }
        if !self.unshadowed(hit.point, rays) {
            return None;
        }
        let at = SurfacePoint {
            point: hit.point,
            normal: hit.normal,
            param: SurfaceParam::Flat,
        };
        let g = shade(self.input.brightness, self.input.light, &at);
        let footprint = self
            .slide_step(hit.point, hit.dpdx)
            .length()
            .max(self.slide_step(hit.point, hit.dpdy).length());
        Some(self.light_at(g, uv, footprint, filter))
    }
}
