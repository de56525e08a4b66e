//! The texture error in texels (design.md, "Error"): what a viewer shows against the truth.
//!
//! A viewer interpolates UVs linearly over each flat triangle. At sample points of a baked
//! triangle (barycentric `w`), the shown UV is `sum w_i uv_i`; the true UV is that of the true
//! surface point `Q` on the eye's ray through the sample `P = sum w_i p_i` (found by Newton on
//! the surface from the interpolated parameter), mapped by the bake's exact map (central
//! projection from the lamp into the slide). The error is `|(du W, dv H)|` for a `W x H` image.
//! On the eye's silhouettes (see [`GRAZING_COSINE`]) the true point is found along the normal.

use glam::{DVec2, DVec3};

use crate::geom::Ray;
use crate::surface::{
    IntersectMethod, PIN_RELATIVE_TOLERANCE, PinRequest, PosedSurface, SurfaceParam, SurfacePoint,
};

/// Barycentric sample points per triangle: the three edge midpoints, the centroid and the three
/// points halfway between the centroid and the corners (the error of linear interpolation of a
/// smooth map peaks at edge midpoints and inside).
pub const SAMPLES: [[f64; 3]; 7] = [
    [0.5, 0.5, 0.0],
    [0.0, 0.5, 0.5],
    [0.5, 0.0, 0.5],
    [1.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0],
    [2.0 / 3.0, 1.0 / 6.0, 1.0 / 6.0],
    [1.0 / 6.0, 2.0 / 3.0, 1.0 / 6.0],
    [1.0 / 6.0, 1.0 / 6.0, 2.0 / 3.0],
];

/// Where the eye's ray meets the surface at a smaller cosine than this (under about 14.5 degrees,
/// on a silhouette as the eye sees it), the true point along that ray is ill-conditioned: a
/// triangle a micrometre off the surface would shift it by metres. There the true point is taken
/// along the surface normal instead, which is what the eye sees of it at any other angle.
pub const GRAZING_COSINE: f64 = 0.25;

/// The true point of a sample is pinned to the eye's ray to this many texels (converted to world
/// length by the triangle's own world-per-texel ratio). Off the ray by that much, the measured
/// UV moves by at most this over the grazing cosine, 0.004 texels: far below any tolerance.
pub const PROBE_PIN_TEXELS: f64 = 1e-3;

/// How far two measures of one sample by [`ErrorProbe`] may differ by the probe's own accuracy
/// alone, texels: the pinning's [`PROBE_PIN_TEXELS`] over the [`GRAZING_COSINE`] (0.004).
pub const PROBE_ACCURACY_TEXELS: f64 = PROBE_PIN_TEXELS / GRAZING_COSINE;

/// A baked vertex: a point of the surface and the UV the bake gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvVertex {
    /// The point on the true surface, with its normal and parameter.
    pub at: SurfacePoint,
    /// The texture coordinate the bake gives it (glTF convention, origin top-left).
    pub uv: DVec2,
}

/// Measures texel errors of triangles on one surface for one exact map.
pub struct ErrorProbe<'a, F: Fn(DVec3) -> Option<DVec2>> {
    /// Pieces on a mesh lie inside one face each (surface method), so their flat points are the
    /// true points; otherwise (slide method) the mesh is searched along the eye's ray.
    pub flat_pieces_exact: bool,
    /// The surface the triangles lie on.
    pub surface: &'a PosedSurface,
    /// Where the viewer looks from.
    pub eye: DVec3,
    /// The exact UV of a true surface point.
    pub exact_uv: F,
    /// Image size in texels (W, H).
    pub texels: DVec2,
}

/// Per-triangle measurement.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TriangleError {
    /// Largest sample error, texels.
    pub max: f64,
    /// Samples whose true point could not be found by Newton and took the flat point instead.
    pub fallbacks: u32,
}

impl<F: Fn(DVec3) -> Option<DVec2>> ErrorProbe<'_, F> {
    /// The errors at the [`SAMPLES`] of a triangle, written into `out` (texels), and the summary.
    pub fn triangle(&self, v: [&UvVertex; 3], out: &mut [f64; 7]) -> TriangleError {
        self.measure(v, out, false, |q| (self.exact_uv)(q.point))
    }

    /// [`ErrorProbe::triangle`] with the exact UV taken from the whole true point (its normal
    /// too, as a mirror's reflection needs) by `exact` instead of `exact_uv`.
    pub fn triangle_with(
        &self,
        v: [&UvVertex; 3],
        out: &mut [f64; 7],
        exact: impl Fn(&SurfacePoint) -> Option<DVec2>,
    ) -> TriangleError {
        self.measure(v, out, true, exact)
    }

    /// The two above: `normals` says whether `exact` reads the true points' normals (pinned
    /// points then get the surface's own normal at their parameter; else the blend of the
    /// corners' normals, which `exact` ignores).
    fn measure(
        &self,
        v: [&UvVertex; 3],
        out: &mut [f64; 7],
        normals: bool,
        exact: impl Fn(&SurfacePoint) -> Option<DVec2>,
    ) -> TriangleError {
        let mut result = TriangleError::default();
        let all_flat = v.iter().all(|p| p.at.param == SurfaceParam::Flat);
        // the true point of each sample (`None`: not found, a fallback measured as no error)
        let mut truth: [Option<SurfacePoint>; 7] = [None; 7];
        if all_flat {
            for (k, w) in SAMPLES.iter().enumerate() {
                let flat = v[0].at.point * w[0] + v[1].at.point * w[1] + v[2].at.point * w[2];
                truth[k] = if self.flat_pieces_exact {
                    let normal =
                        (v[0].at.normal * w[0] + v[1].at.normal * w[1] + v[2].at.normal * w[2])
                            .normalize_or(v[0].at.normal);
                    Some(SurfacePoint {
                        point: flat,
                        normal,
                        param: SurfaceParam::Flat,
                    })
                } else {
                    self.mesh_point_near(flat, &v)
                };
            }
        } else {
            self.true_points(v, normals, &mut truth, &mut result);
        }
        for (k, w) in SAMPLES.iter().enumerate() {
            let shown = v[0].uv * w[0] + v[1].uv * w[1] + v[2].uv * w[2];
            let e = match truth[k].as_ref().and_then(&exact) {
                Some(uv) => ((uv - shown) * self.texels).length(),
                None => {
                    result.fallbacks += 1;
                    0.0
                }
            };
            out[k] = e;
            result.max = result.max.max(e);
        }
        result
    }

    /// The true surface points of the samples of a triangle with a corner on a patch (see the
    /// module docs), counting the samples that fall back in `result`. The pins to a thousandth
    /// of a texel are run together ([`PosedSurface::pin_patches_to_lines`]); with `normals`, each
    /// pinned point's normal is the surface's at its parameter.
    fn true_points(
        &self,
        v: [&UvVertex; 3],
        normals: bool,
        truth: &mut [Option<SurfacePoint>; 7],
        result: &mut TriangleError,
    ) {
        // World length of one texel across this triangle, to set the pinning's accuracy (only
        // samples that are pinned need it).
        let world_per_texel = || {
            let (world, texel) = (0..3).fold((0.0, 0.0), |(w, t), i| {
                let (a, b) = (v[i], v[(i + 1) % 3]);
                (
                    w + (a.at.point - b.at.point).length(),
                    t + ((a.uv - b.uv) * self.texels).length(),
                )
            });
            (texel > 0.0 && world > 0.0).then(|| world / texel)
        };
        let mut per_texel: Option<Option<f64>> = None;
        let mut requests = [PinRequest {
            origin: DVec3::ZERO,
            dir: DVec3::ZERO,
            patch: 0,
            uv: DVec2::ZERO,
            near: DVec3::ZERO,
            tolerance: 0.0,
        }; 7];
        // per request: its sample, and the flat point and normal to fall back on
        let mut pinned_of = [(0usize, DVec3::ZERO, DVec3::ZERO); 7];
        let mut n = 0;
        for (k, w) in SAMPLES.iter().enumerate() {
            let flat = v[0].at.point * w[0] + v[1].at.point * w[1] + v[2].at.point * w[2];
            let weighted = [(&v[0].at, w[0]), (&v[1].at, w[1]), (&v[2].at, w[2])];
            let view = flat - self.eye;
            match self.surface.blend_param(&weighted) {
                // The common case: Newton from the blended parameter, to a thousandth of a texel.
                Some(param) => {
                    let normal =
                        (v[0].at.normal * w[0] + v[1].at.normal * w[1] + v[2].at.normal * w[2])
                            .normalize_or(v[0].at.normal);
                    let grazing = view.normalize_or_zero().dot(normal).abs() < GRAZING_COSINE;
                    let (origin, dir) = if grazing {
                        (flat, normal)
                    } else {
                        (self.eye, view)
                    };
                    let tolerance = match *per_texel.get_or_insert_with(world_per_texel) {
                        Some(r) => PROBE_PIN_TEXELS * r,
                        None => PIN_RELATIVE_TOLERANCE * self.surface.scale(),
                    };
                    requests[n] = PinRequest {
                        origin,
                        dir,
                        patch: param.0,
                        uv: param.1,
                        near: flat,
                        tolerance,
                    };
                    pinned_of[n] = (k, flat, normal);
                    n += 1;
                }
                None => {
                    let guess = self.surface.blend(&weighted);
                    let grazing = view.normalize_or_zero().dot(guess.normal).abs() < GRAZING_COSINE;
                    let (origin, dir) = if grazing {
                        (flat, guess.normal)
                    } else {
                        (self.eye, view)
                    };
                    truth[k] = Some(match self.surface.pin_to_line(origin, dir, &guess) {
                        Some((_, q)) => q,
                        None => {
                            result.fallbacks += 1;
                            guess
                        }
                    });
                }
            }
        }
        let mut pinned = [None; 7];
        self.surface
            .pin_patches_to_lines(&requests[..n], &mut pinned[..n]);
        for (i, q) in pinned[..n].iter().enumerate() {
            let (k, flat, normal) = pinned_of[i];
            let r = &requests[i];
            let (point, uv) = match *q {
                Some(pinned) => pinned,
                None => {
                    result.fallbacks += 1;
                    (flat, r.uv)
                }
            };
            let at = SurfaceParam::Patch { patch: r.patch, uv };
            let blended = SurfacePoint {
                point,
                normal,
                param: at,
            };
            truth[k] = Some(if q.is_none() {
                // not pinned: the patch point at the blended parameter, else the flat point
                self.surface.eval(at, flat, normal).unwrap_or(SurfacePoint {
                    point: flat,
                    normal,
                    param: SurfaceParam::Flat,
                })
            } else if normals {
                self.surface
                    .eval(at, point, normal)
                    .map_or(blended, |e| SurfacePoint { point, ..e })
            } else {
                blended
            });
        }
    }

    /// The mesh point on the eye's ray through `flat` nearest to it (a flat triangle whose
    /// corners lie on different faces cuts across the mesh), searched within the triangle's size.
    fn mesh_point_near(&self, flat: DVec3, v: &[&UvVertex; 3]) -> Option<SurfacePoint> {
        let size = (v[0].at.point - v[1].at.point)
            .length()
            .max((v[1].at.point - v[2].at.point).length())
            .max((v[2].at.point - v[0].at.point).length());
        let window = 2.0 * size / (flat - self.eye).length().max(f64::MIN_POSITIVE);
        let ray = Ray::through(self.eye, flat);
        let ahead = self
            .surface
            .cast_ray(&ray, (1.0, 1.0 + window), IntersectMethod::Exact);
        let behind = self.surface.cast_ray(
            &Ray::through(flat, self.eye),
            (0.0, window),
            IntersectMethod::Exact,
        );
        match (ahead, behind) {
            (Some(a), Some(b)) => Some(if (a.t - 1.0) < b.t * 1.0 { a.at } else { b.at }),
            (Some(a), None) => Some(a.at),
            (None, Some(b)) => Some(b.at),
            (None, None) => None,
        }
    }
}

/// The texture error at the [`SAMPLES`] of a triangle that does not lie on the surface (an
/// illusion cloud's), seen from `eye`: the shown UV against the exact UV (`exact_uv`) of the
/// first point of `surface` on the eye's ray through the sample, `|(du W, dv H)|` for
/// `texels = (W, H)`. Written into `out`; a ray that meets no surface, or a point with no exact
/// UV, counts as a fallback with error 0 (as in the illusion bake's own measure); a sample
/// whose ray meets the surface at a cosine below [`GRAZING_COSINE`] (a silhouette, where the
/// point is ill-conditioned) is left out with error 0.
pub fn cloud_triangle(
    surface: &PosedSurface,
    method: IntersectMethod,
    eye: DVec3,
    exact_uv: impl Fn(DVec3) -> Option<DVec2>,
    texels: DVec2,
    corners: [(DVec3, DVec2); 3],
    out: &mut [f64; 7],
) -> TriangleError {
    let mut result = TriangleError::default();
    for (k, w) in SAMPLES.iter().enumerate() {
        let p = corners[0].0 * w[0] + corners[1].0 * w[1] + corners[2].0 * w[2];
        let shown = corners[0].1 * w[0] + corners[1].1 * w[1] + corners[2].1 * w[2];
        let dir = p - eye;
        let hit = surface.cast_ray(&Ray::new(eye, dir), (0.0, f64::INFINITY), method);
        // on a silhouette the first point along the ray is ill-conditioned: left out
        let seen = hit.filter(|h| {
            dir.normalize_or_zero().dot(h.at.normal).abs() >= GRAZING_COSINE || {
                out[k] = 0.0;
                false
            }
        });
        if hit.is_some() && seen.is_none() {
            continue;
        }
        let e = match seen.and_then(|h| exact_uv(h.at.point)) {
            Some(uv) => ((uv - shown) * texels).length(),
            None => {
                result.fallbacks += 1;
                0.0
            }
        };
        let e = if e.is_finite() { e } else { 0.0 };
        out[k] = e;
        result.max = result.max.max(e);
    }
    result
}

/// [`summarize`] of samples kept as f32: the same two values as summarizing them widened to f64
/// (widening keeps their order), without a widened copy.
pub fn summarize_f32(samples: &mut [f32]) -> (f64, f64) {
    if samples.is_empty() {
        return (0.0, 0.0);
    }
    let max = samples.iter().fold(0.0, |m: f64, &x| m.max(x as f64));
    let rank = ((0.99 * samples.len() as f64).ceil() as usize).clamp(1, samples.len());
    let (_, p99, _) = samples.select_nth_unstable_by(rank - 1, |a, b| a.total_cmp(b));
    (max, *p99 as f64)
}

/// Max and 99th percentile of a set of sample errors (nearest-rank percentile).
pub fn summarize(samples: &mut [f64]) -> (f64, f64) {
    if samples.is_empty() {
        return (0.0, 0.0);
    }
    let max = samples.iter().copied().fold(0.0, f64::max);
    let rank = ((0.99 * samples.len() as f64).ceil() as usize).clamp(1, samples.len());
    let (_, p99, _) = samples.select_nth_unstable_by(rank - 1, |a, b| a.total_cmp(b));
    (max, *p99)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::SplitMix64;

    /// The f32 summary equals the summary of the same samples widened, at every size from one
    /// sample up, with ties and zeros among them.
    #[test]
    fn summarize_f32_matches_summarize_of_the_widened_samples() {
        let mut rng = SplitMix64::new(11);
        for n in [1usize, 2, 3, 7, 99, 100, 101, 1000, 4321] {
            let narrow: Vec<f32> = (0..n)
                .map(|k| match k % 5 {
                    0 => 0.0,
                    1 => 0.25,
                    _ => rng.range(0.0, 3.0) as f32,
                })
                .collect();
            let mut wide: Vec<f64> = narrow.iter().map(|&x| x as f64).collect();
            let mut narrow = narrow;
            assert_eq!(summarize_f32(&mut narrow), summarize(&mut wide), "n = {n}");
        }
        assert_eq!(summarize_f32(&mut []), (0.0, 0.0));
    }
}
