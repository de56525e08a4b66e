//! The texture error between a raster and the reference, pixel by pixel.
//!
//! At a pixel where both see the same textured item, the error is `|(uv_r - uv_e) (W, H)|` in
//! texels of that item's image (`uv_r` shown by the raster, `uv_e` exact): the design's error
//! measure, sampled at the pixel centres. Two kinds of pixels are counted apart, not mixed into
//! the error:
//! - *mismatched*: the two see different things (one side of a shadow border or an edge of the
//!   picture within the pixel), or different parts of the same item: points farther apart along
//!   the ray than [`SAME_POINT_DEPTH_RELATIVE`] of their depth (the true surface sticks out past
//!   a silhouette of the flat triangles, so the raster sees what lies behind it);
//! - *unresolved*: on a silhouette (the eye's ray meets the true surface or the raster's
//!   triangle at `|cos| <` [`GRAZING_COSINE`]) the true point along the ray is ill-conditioned (a flat triangle a
//!   micrometre off the surface moves it by metres, possibly onto the fold's other side). There,
//!   as in the bake's own measure, the true point is the foot of the raster's point `P` along the
//!   surface normal (Newton from the reference's hit), and its exact UV is compared; pixels where
//!   that Newton fails are counted as unresolved, their ray difference in
//!   [`DiffStats::unresolved_max`].
//!
//! The heat map colours the error by [`heat_color`] on a scale of [`HEAT_SCALE_TOLERANCES`] times
//! the scene's tolerance (blue 0, through green and yellow, red at full scale and above);
//! mismatched pixels are white, unresolved ones magenta, pixels where neither sees a textured item
//! keep a dim grey of the raster, as do pixels on a mesh's `texture:*` node, which are not
//! compared ([`DiffStats::excluded`]). A `texture:*` node compares like any textured item: the
//! raster's UV against the exact UV of the surface's parameterization, in texels of the texture.

use image::RgbaImage;

use glam::DVec2;

use super::reference::ReferenceMap;
use super::{Camera, Layer, Seen};
use crate::bake::error::{GRAZING_COSINE, summarize};
use crate::scene::Scene;
use crate::scene::pose::Pose;
use crate::surface::{SurfaceParam, SurfacePoint};

/// Points seen by the two renderers at depths differing by more than this fraction of the
/// depth are different parts of the scene, not one point with a texture error. A bake's flat
/// triangles sit within their sag of the true surface (far below this for any bake within
/// tolerance), so only a silhouette's other side is this far off.
pub const SAME_POINT_DEPTH_RELATIVE: f64 = 1e-2;

/// The heat map's full scale, in multiples of the scene's tolerance.
pub const HEAT_SCALE_TOLERANCES: f64 = 4.0;

/// The error figures of a comparison.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DiffStats {
    /// Pixels where both see the same textured item.
    pub compared: usize,
    /// Pixels where one sees a textured item and the other something else.
    pub mismatched: usize,
    /// Compared pixels on a silhouette, measured along the normal (included in `max`, `p99`).
    pub grazing: usize,
    /// Silhouette pixels whose true point along the normal was not found (excluded).
    pub unresolved: usize,
    /// Largest UV difference (texels) of the unresolved pixels along the eye's ray.
    pub unresolved_max: f64,
    /// Largest texel error over the compared pixels.
    pub max: f64,
    /// 99th-percentile texel error over the compared pixels.
    pub p99: f64,
    /// Full scale of the heat map, texels.
    pub scale: f64,
    /// Pixels where the raster sees a mesh's `texture:*` node, not compared: its triangles are
    /// the surface and its UVs the mesh's own, so the UV shown is the exact one by construction
    /// (painted dim grey on the heat map). An analytic surface's texture is compared (its
    /// written tessellation against the exact parameterization, in texels of the texture).
    pub excluded: usize,
}

/// A comparison's figures and heat map.
pub struct Diff {
    /// The error figures.
    pub stats: DiffStats,
    /// The heat map (module docs): each compared pixel's texel error by [`heat_color`] up to
    /// `stats.scale`, mismatched pixels white, unresolved magenta, the rest a dim grey.
    pub heat: RgbaImage,
}

/// A blue-green-yellow-red ramp over `s` in 0..1.
pub fn heat_color(s: f64) -> [u8; 4] {
    let s = if s.is_finite() {
        s.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let stops = [
        [20.0, 40.0, 160.0],
        [20.0, 170.0, 90.0],
        [240.0, 220.0, 30.0],
        [220.0, 30.0, 20.0],
    ];
    let f = s * (stops.len() - 1) as f64;
    let i = (f.floor() as usize).min(stops.len() - 2);
    let a = f - i as f64;
    let c = |k: usize| (stops[i][k] + (stops[i + 1][k] - stops[i][k]) * a).round() as u8;
    [c(0), c(1), c(2), 255]
}

/// The item name, UV and item index of a pixel that sees a textured item.
fn textured<'a>(s: &Option<Seen>, l: &'a Layer) -> Option<(&'a str, DVec2, u32)> {
    s.and_then(|s| {
        s.uv.map(|uv| (l.items[s.item as usize].name.as_str(), uv, s.item))
    })
}

/// The exact UV at the foot, along the surface normal, of the raster's point at pixel `k` (see
/// the module docs); `None` when Newton does not converge or the item has no map.
fn along_normal(
    pose: &Pose,
    map: &dyn ReferenceMap,
    camera: &Camera,
    k: usize,
    r: &Seen,
) -> Option<DVec2> {
    let (x, y) = (k as u32 % camera.width, k as u32 / camera.width);
    let ray = camera.ray(x as f64 + 0.5, y as f64 + 0.5);
    let surface = &pose.surfaces[map.surface()];
    let p = ray.at(r.depth);
    // The reference's own hit gives Newton its starting parameter.
    let hit = surface.cast_ray(
        &ray,
        (camera.znear, f64::INFINITY),
        super::reference::exact_method(surface),
    )?;
    let start = SurfacePoint {
        point: p,
        normal: r.normal,
        param: hit.at.param,
    };
    let guess = match hit.at.param {
        SurfaceParam::Flat => hit.at,
        SurfaceParam::Patch { .. } => surface.blend(&[(&start, 1.0)]),
    };
    let (_, q) = surface.pin_to_line(p, guess.normal, &guess)?;
    map.exact_uv(q.point)
}

/// Whether two seen points are the same point up to the bake's sag (see
/// [`SAME_POINT_DEPTH_RELATIVE`]).
fn same_depth(a: Option<&Seen>, b: Option<&Seen>) -> bool {
    match (a, b) {
        (Some(a), Some(b)) => {
            (a.depth - b.depth).abs()
                <= SAME_POINT_DEPTH_RELATIVE * a.depth.abs().max(b.depth.abs())
        }
        _ => false,
    }
}

/// Compares a raster with the reference of the same view (`maps` as the reference used).
pub fn diff(
    scene: &Scene,
    pose: &Pose,
    maps: &[Box<dyn ReferenceMap + '_>],
    camera: &Camera,
    raster: &Layer,
    reference: &Layer,
) -> Diff {
    let scale = HEAT_SCALE_TOLERANCES * scene.output.tolerance;
    let mut heat = RgbaImage::new(raster.width, raster.height);
    let mut errors = Vec::new();
    let mut mismatched = 0;
    let (mut grazing, mut unresolved, mut unresolved_max) = (0, 0, 0.0f64);
    let mesh_texture: Vec<bool> = raster
        .items
        .iter()
        .map(|i| {
            super::texture_of(scene, super::raster::item_name(&i.name))
                .is_some_and(|t| scene.textures[t].asset.is_some())
        })
        .collect();
    let mut excluded = 0;
    for (k, (r, e)) in raster.seen.iter().zip(&reference.seen).enumerate() {
        let on_mesh_texture = r.is_some_and(|r| mesh_texture[r.item as usize]);
        let px = match (textured(r, raster), textured(e, reference)) {
            _ if on_mesh_texture => {
                excluded += 1;
                dim(raster, k)
            }
            (Some((nr, ur, ir)), Some((ne, ue, _)))
                if nr == ne && same_depth(r.as_ref(), e.as_ref()) =>
            {
                let texels = raster.texels(scene, ir).unwrap_or(DVec2::ONE);
                let finite = |e: f64| if e.is_finite() { e } else { f64::MAX };
                let mut err = finite(((ur - ue) * texels).length());
                let on_silhouette = e.is_some_and(|e| e.cosine < GRAZING_COSINE)
                    || r.is_some_and(|r| r.cosine < GRAZING_COSINE);
                let truth = if on_silhouette {
                    grazing += 1;
                    let map = maps.iter().find(|m| m.item().name == nr);
                    map.zip(r.as_ref())
                        .and_then(|(m, r)| along_normal(pose, m.as_ref(), camera, k, r))
                } else {
                    Some(ue)
                };
                match truth {
                    Some(uv) => {
                        err = finite(((ur - uv) * texels).length());
                        errors.push(err);
                        heat_color(err / scale)
                    }
                    None => {
                        unresolved += 1;
                        unresolved_max = unresolved_max.max(err);
                        [200, 40, 200, 255]
                    }
                }
            }
            (None, None) => dim(raster, k),
            _ => {
                mismatched += 1;
                [255, 255, 255, 255]
            }
        };
        heat.as_mut()[4 * k..4 * k + 4].copy_from_slice(&px);
    }
    let compared = errors.len();
    let (max, p99) = summarize(&mut errors);
    Diff {
        stats: DiffStats {
            compared,
            mismatched,
            grazing,
            unresolved,
            unresolved_max,
            max,
            p99,
            scale,
            excluded,
        },
        heat,
    }
}

/// The heat map's dim grey of the raster's pixel `k`.
fn dim(raster: &Layer, k: usize) -> [u8; 4] {
    let g = raster.image.as_raw()[4 * k..4 * k + 3]
        .iter()
        .map(|&c| c as u32)
        .sum::<u32>()
        / 9;
    [g as u8, g as u8, g as u8, 255]
}
