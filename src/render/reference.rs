//! The exact reference: per pixel, the eye's ray, its first hit `Q` on the true surfaces, and the
//! true map of the item lying there.
//!
//! Each baked item kind brings a [`ReferenceMap`]: the surface its picture lies on and the exact
//! picture at a point of it. For a projection (lamp `L`, slide frame `M, r', w'`) the point `Q` is
//! lit when it lies beyond the slide plane, its central projection from `L` falls inside the
//! slide (`0 <= u, v <= 1`), and (with shadows) the lamp's ray `L -> Q` meets the surface nowhere
//! between the slide and `Q`; then it shows `uv(Q)` (the bake's exact map) with the shading
//! `g = brightness + |l . n| (1 - brightness)`. A reflection's map ([`ReflectionMap`]) is the
//! mirror with the eye's ray reflected about the true normal into the picture plane, shaded by
//! the reflectance. A texture's map on an analytic surface ([`TextureMap`]) is the texture UV of
//! the true point's parameter (a mesh's texture has none: its written triangles are the
//! surface). An illusion's triangles lie on no surface, so it has no map yet (its
//! pixels are not compared); [`maps`] is where each kind registers, one map per item of
//! [`Scene::items`] and under its node name.
//!
//! Rays are cast by the most exact method each surface supports (`exact` for degree <= 4 and
//! meshes, else `robust`), whatever method the bake used.

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::{Camera, Item, Layer, Seen, Texture, paint, surface_shade, view_cosine};
use crate::bake::projection::SAME_POINT_RELATIVE;
use crate::bake::texture::layout::ParamLayout;
use crate::export::{ExportMaterial, ExportScene};
use crate::geom::{Ray, SlideFrame};
use crate::scene::Scene;
use crate::scene::item::ItemKind;
use crate::scene::pose::Pose;
use crate::surface::{IntersectMethod, PosedSurface, SurfaceParam, SurfacePoint};

/// The smallest ray parameter range of a shadow ray, as a fraction of the lamp-to-point segment,
/// whatever the scene's size (so a point never shadows itself).
pub const MIN_SHADOW_MARGIN: f64 = 1e-12;

/// The exact picture of one baked item kind.
pub trait ReferenceMap: Sync {
    /// Its node name and image, as the raster names it.
    fn item(&self) -> &Item;
    /// Index (in the pose) of the surface the picture lies on.
    fn surface(&self) -> usize;
    /// The exact UV and shading at `hit`, the eye ray's first hit on that surface; `None` where
    /// the item shows nothing there (unlit, outside the picture).
    fn sample(&self, ray: &Ray, hit: &SurfacePoint) -> Option<(DVec2, f64)>;
    /// The exact UV of a point of the surface known to show the item (no lit test), for the
    /// error on silhouettes ([`super::diff`]).
    fn exact_uv(&self, point: DVec3) -> Option<DVec2>;
}

/// The most exact ray cast a surface supports.
pub fn exact_method(s: &PosedSurface) -> IntersectMethod {
    if s.local.supports(IntersectMethod::Exact) {
        IntersectMethod::Exact
    } else {
        IntersectMethod::Robust
    }
}

/// A projection's exact picture.
pub struct ProjectionMap<'a> {
    /// The projection's item in the layers (its node name and slide).
    pub item: Item,
    /// Index of its surface in the scene (and in the pose's surfaces).
    pub surface: usize,
    /// That surface, posed at the frame.
    pub posed: &'a PosedSurface,
    /// The lamp `L` at the frame.
    pub light: DVec3,
    /// The slide's frame at the frame.
    pub frame: SlideFrame,
    /// Whether the lamp's own-surface shadow is tested (as the bake does).
    pub shadows: bool,
    /// `b` of the shading `g = b + |l . n| (1 - b)`.
    pub brightness: f64,
}

impl ProjectionMap<'_> {
    /// Whether the lamp sees `p` past the slide (see the module docs), and its UV.
    pub fn lit_uv(&self, p: DVec3) -> Option<DVec2> {
        let (uv, s) = self.frame.project(self.light, p)?;
        if !(s <= 1.0) || !(0.0..=1.0).contains(&uv.x) || !(0.0..=1.0).contains(&uv.y) {
            return None;
        }
        if self.shadows {
            let len = (p - self.light).length();
            let margin = (SAME_POINT_RELATIVE * self.posed.scale() / len.max(f64::MIN_POSITIVE))
                .max(MIN_SHADOW_MARGIN);
            let ray = Ray::through(self.light, p);
            if self
                .posed
                .cast_ray(&ray, (s, 1.0 - margin), exact_method(self.posed))
                .is_some()
            {
                return None;
            }
        }
        Some(uv)
    }
}

impl ReferenceMap for ProjectionMap<'_> {
    fn item(&self) -> &Item {
        &self.item
    }
    fn surface(&self) -> usize {
        self.surface
    }
    fn sample(&self, _ray: &Ray, hit: &SurfacePoint) -> Option<(DVec2, f64)> {
        let uv = self.lit_uv(hit.point)?;
        Some((uv, crate::bake::shade(self.brightness, self.light, hit)))
    }
    fn exact_uv(&self, point: DVec3) -> Option<DVec2> {
        self.frame.project(self.light, point).map(|(uv, _)| uv)
    }
}

/// A reflection's exact picture: at the eye ray's hit `Q` on the mirror with its true normal,
/// the eye mirrored in the tangent plane, the reflected ray on to the picture plane
/// ([`crate::bake::reflection::reflect`], with the bake's tests of where that is real).
pub struct ReflectionMap<'a> {
    /// The reflection's item in the layers.
    pub item: Item,
    /// Index of the mirror in the scene.
    pub surface: usize,
    /// The mirror, posed at the frame.
    pub posed: &'a PosedSurface,
    /// The eye `E` at the frame.
    pub eye: DVec3,
    /// The picture's frame at the frame.
    pub picture: SlideFrame,
    /// The reflection's brightness factor (`COLOR_0`), 0..1.
    pub reflectance: f64,
}

impl ReflectionMap<'_> {
    fn uv_at(&self, point: DVec3, normal: DVec3) -> Option<DVec2> {
        let r = crate::bake::reflection::reflect(self.eye, &self.picture, point, normal);
        r.uv.filter(|uv| (0.0..=1.0).contains(&uv.x) && (0.0..=1.0).contains(&uv.y))
    }
}

impl ReferenceMap for ReflectionMap<'_> {
    fn item(&self) -> &Item {
        &self.item
    }
    fn surface(&self) -> usize {
        self.surface
    }
    fn sample(&self, _ray: &Ray, hit: &SurfacePoint) -> Option<(DVec2, f64)> {
        Some((self.uv_at(hit.point, hit.normal)?, self.reflectance))
    }
    fn exact_uv(&self, point: DVec3) -> Option<DVec2> {
        // the true normal where the kind can find the surface point from a nearby one
        let near = SurfacePoint {
            point,
            normal: DVec3::Z,
            param: crate::surface::SurfaceParam::Flat,
        };
        let on = self.posed.blend(&[(&near, 1.0)]);
        if on.param == crate::surface::SurfaceParam::Flat {
            return None;
        }
        self.uv_at(on.point, on.normal)
    }
}

/// The reference maps of every baked item of a scene at a pose, in the order of
/// [`Scene::items`] (a texture's map shows no image: see [`maps_with`]).
pub fn maps<'a>(scene: &'a Scene, pose: &'a Pose) -> Vec<Box<dyn ReferenceMap + 'a>> {
    maps_with(scene, pose, None)
}

/// [`maps`], a texture's map showing the image that `export` (the bake's document) shows at
/// the pose's time.
pub fn maps_with<'a>(
    scene: &'a Scene,
    pose: &'a Pose,
    export: Option<&ExportScene>,
) -> Vec<Box<dyn ReferenceMap + 'a>> {
    let mut out: Vec<Box<dyn ReferenceMap + 'a>> = Vec::new();
    for baked in scene.items() {
        let item = Item {
            name: baked.node_name().to_owned(),
            image: Some(baked.slide()),
        };
        match baked.kind() {
            ItemKind::Projection(i) => out.push(Box::new(projection_map(scene, pose, i, item))),
            ItemKind::Reflection(i) => {
                // the scene check makes every reflection's slide a picture
                if let Some(map) = reflection_map(scene, pose, i, item) {
                    out.push(Box::new(map));
                }
            }
            // An illusion's triangles lie off every surface: its reference needs its own map kind.
            ItemKind::Illusion(_) => {}
            // An analytic surface's texture: the exact UV is its parameterization at the true
            // point. A mesh's texture node is the mesh itself with its own UVs, exact by
            // construction: no map (its pixels are not compared, `diff` counts them apart).
            ItemKind::Texture(i) => {
                let image = export.and_then(|e| texture_image_at(e, baked.node_name(), pose.t));
                let t = &scene.textures[i];
                if let Some(layout) = crate::run::texture_param_layout(scene, pose, i) {
                    out.push(Box::new(TextureMap {
                        item: Item {
                            name: baked.node_name().to_owned(),
                            image,
                        },
                        surface: t.surface,
                        posed: &pose.surfaces[t.surface],
                        layout,
                    }));
                }
            }
        }
    }
    out
}

/// The image the bake's document shows for item `name` at time `t`: the material of its mesh
/// (or flipbook node) visible then.
fn texture_image_at(export: &ExportScene, name: &str, t: f64) -> Option<usize> {
    export
        .meshes
        .iter()
        .filter(|m| super::raster::item_name(&m.name) == name && super::raster::visible(m, t))
        .find_map(|m| match m.material {
            ExportMaterial::Textured { image } => Some(image),
            ExportMaterial::Plain { .. } => None,
        })
}

/// A `[[texture]]`'s exact picture on an analytic surface: the baked image at the texture UV of
/// the true point's parameter (the bake computes each texel at its exact point, so the error
/// left is the viewer's linear UV interpolation over the written tessellation), shade 1 (an
/// unlit material). The surface is covered everywhere.
pub struct TextureMap<'a> {
    /// The texture's item (its node name; the image the document shows at the frame, where the
    /// bake was built).
    pub item: Item,
    /// Index of the surface in the scene.
    pub surface: usize,
    /// That surface, posed at the frame.
    pub posed: &'a PosedSurface,
    /// The texture's parameter layout on it.
    pub layout: ParamLayout<'a>,
}

impl ReferenceMap for TextureMap<'_> {
    fn item(&self) -> &Item {
        &self.item
    }
    fn surface(&self) -> usize {
        self.surface
    }
    fn sample(&self, _ray: &Ray, hit: &SurfacePoint) -> Option<(DVec2, f64)> {
        match hit.param {
            SurfaceParam::Patch { uv, .. } => Some((self.layout.uv_of(uv), 1.0)),
            SurfaceParam::Flat => None,
        }
    }
    fn exact_uv(&self, point: DVec3) -> Option<DVec2> {
        let near = SurfacePoint {
            point,
            normal: DVec3::Z,
            param: SurfaceParam::Flat,
        };
        match self.posed.blend(&[(&near, 1.0)]).param {
            SurfaceParam::Patch { uv, .. } => Some(self.layout.uv_of(uv)),
            SurfaceParam::Flat => None,
        }
    }
}

/// The map of projection `i` at `pose`, shown as `item`.
fn projection_map<'a>(scene: &Scene, pose: &'a Pose, i: usize, item: Item) -> ProjectionMap<'a> {
    let p = &scene.projections[i];
    let projector = &pose.projectors[p.projector];
    ProjectionMap {
        item,
        surface: p.surface,
        posed: &pose.surfaces[p.surface],
        light: projector.light,
        frame: projector.frame,
        shadows: p.shadows,
        brightness: p.brightness.expr.eval(&[pose.t]),
    }
}

/// The map of reflection `i` at `pose`, shown as `item`; `None` when its slide is not a picture.
fn reflection_map<'a>(
    scene: &Scene,
    pose: &'a Pose,
    i: usize,
    item: Item,
) -> Option<ReflectionMap<'a>> {
    let r = &scene.reflections[i];
    let picture = (*pose.pictures.get(r.slide)?)?;
    Some(ReflectionMap {
        item,
        surface: r.mirror,
        posed: &pose.surfaces[r.mirror],
        eye: pose.eye.position,
        picture,
        reflectance: r.reflectance.expr.eval(&[pose.t]).clamp(0.0, 1.0),
    })
}

/// Renders the exact reference of `maps` over the pose's true surfaces.
pub fn render_reference(
    scene: &Scene,
    pose: &Pose,
    maps: &[Box<dyn ReferenceMap + '_>],
    camera: &Camera,
    textures: &[Texture],
) -> Layer {
    let mut items: Vec<Item> = maps.iter().map(|m| m.item().clone()).collect();
    let surface_item: Vec<u32> = scene
        .surfaces
        .iter()
        .map(|s| {
            items.push(Item {
                name: format!("surface:{}", s.name),
                image: None,
            });
            items.len() as u32 - 1
        })
        .collect();
    let methods: Vec<IntersectMethod> = pose.surfaces.iter().map(exact_method).collect();
    let (w, h) = (camera.width, camera.height);
    let mut seen: Vec<Option<Seen>> = vec![None; (w * h) as usize];
    seen.par_chunks_mut(w as usize)
        .enumerate()
        .for_each(|(y, row)| {
            for (x, out) in row.iter_mut().enumerate() {
                let ray = camera.ray(x as f64 + 0.5, y as f64 + 0.5);
                let mut best: Option<(usize, f64, SurfacePoint)> = None;
                for (k, s) in pose.surfaces.iter().enumerate() {
                    let far = best.as_ref().map_or(f64::INFINITY, |b| b.1);
                    if let Some(hit) = s.cast_ray(&ray, (camera.znear, far), methods[k]) {
                        best = Some((k, hit.t, hit.at));
                    }
                }
                let Some((k, depth, at)) = best else {
                    continue;
                };
                let cosine = view_cosine(at.normal, ray.dir);
                let mapped = maps.iter().enumerate().find_map(|(m, map)| {
                    (map.surface() == k)
                        .then(|| map.sample(&ray, &at))
                        .flatten()
                        .map(|(uv, shade)| Seen {
                            item: m as u32,
                            uv: Some(uv),
                            shade,
                            depth,
                            cosine,
                            normal: at.normal,
                        })
                });
                *out = mapped.or_else(|| {
                    scene.output.surfaces.then(|| Seen {
                        item: surface_item[k],
                        uv: None,
                        shade: surface_shade(cosine),
                        depth,
                        cosine,
                        normal: at.normal,
                    })
                });
            }
        });
    let image = paint(w, h, &seen, &items, textures);
    Layer {
        width: w,
        height: h,
        items,
        seen,
        image,
    }
}
