//! Seeing a bake without a viewer: a software rasterizer of the written meshes, an exact
//! per-pixel reference, and the texture error between them, pixel by pixel.
//!
//! - [`raster`]: what a glTF viewer does with the document a bake writes (depth buffer,
//!   perspective-correct interpolation, bilinear texture sampling, COLOR_0 as a factor).
//! - [`reference`](mod@reference): the same view by exact ray casting of the true surfaces and
//!   the true maps, one [`reference::ReferenceMap`] per baked item kind (projections and
//!   reflections; illusions have none yet, their triangles lie on no surface).
//! - [`diff`]: per pixel where both see the same textured item, the texel error
//!   `|(uv_shown - uv_exact) (W, H)|`, its max / p99, and a heat map.
//!
//! Camera: the eye's pose with its vertical field of view `yfov`; the image's own aspect ratio sets
//! the horizontal extent (as viewers do when the viewport's aspect differs from the camera's). The
//! ray through pixel coordinates `(x, y)` (origin top-left, pixel centres at `+ 0.5`) is
//!
//! ```text
//! d = f + r (2 x / W - 1) tan(yfov / 2) W / H + w (1 - 2 y / H) tan(yfov / 2)
//! ```
//!
//! with `f` the unit view direction, `r = normalize(f x up)`, `w = r x f`; its parameter `t` is
//! the view depth (distance along `f`), so one depth scale serves both renderers.

pub mod diff;
pub mod raster;
pub mod reference;

use std::path::PathBuf;

use glam::{DVec2, DVec3};
use image::RgbaImage;

use crate::geom::Ray;
use crate::run::{BakeError, BakeOptions, build_export_for};
use crate::scene::pose::{EyePose, Pose};
use crate::scene::{Scene, SceneError};

/// Largest image side the renderers accept, pixels (keeps a typo from allocating gigabytes).
pub const MAX_SIDE: u32 = 16_384;
/// Near plane of the preview camera, world units: the `znear` the glTF camera is written with.
pub const ZNEAR: f64 = 0.05;
/// Background colour (sRGB) where nothing is seen.
pub const BACKGROUND: [u8; 4] = [24, 24, 28, 255];
/// Base colour of the untextured surfaces (linear), as written in their material.
pub const SURFACE_GREY: f64 = 0.8;
/// The untextured surfaces are shaded by a headlight: `grey (AMBIENT + (1 - AMBIENT) |n . v|)`.
pub const SURFACE_AMBIENT: f64 = 0.3;

/// Why a render failed.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The scene (or something it names) is bad input.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// The bake behind the render failed (see [`BakeError`]).
    #[error(transparent)]
    Bake(#[from] BakeError),
    /// `--frame` is not a frame of the scene: bad input.
    #[error("frame {frame} is not in the scene, which has frames 0..{frames}")]
    Frame {
        /// The frame asked for.
        frame: u32,
        /// The scene's frame count (`output.frames`).
        frames: u32,
    },
    /// `--size` has a zero or too large side: bad input.
    #[error("image size {width}x{height}: each side must be 1..={MAX_SIDE} pixels")]
    Size {
        /// The width asked for, pixels.
        width: u32,
        /// The height asked for, pixels.
        height: u32,
    },
    /// The eye looks along its `up` or has a degenerate field of view: bad input.
    #[error("the eye cannot be used as a camera: {0}")]
    Camera(String),
    /// Writing the PNG failed: an internal failure.
    #[error("{path}: {message}")]
    Write {
        /// The PNG that could not be written.
        path: PathBuf,
        /// What the encoder or the file system said.
        message: String,
    },
}

impl RenderError {
    /// Whether the user's input is at fault (exit code 2) rather than the tool (exit code 1).
    pub fn is_bad_input(&self) -> bool {
        match self {
            RenderError::Write { .. } => false,
            RenderError::Bake(e) => e.is_bad_input(),
            _ => true,
        }
    }
}

/// A pinhole camera at the eye (see the module docs).
#[derive(Clone, Copy, Debug)]
pub struct Camera {
    /// The eye point (world metres).
    pub position: DVec3,
    /// Unit view direction `f`, from the eye to its target.
    pub forward: DVec3,
    /// Unit `r = normalize(f x up)`: the image's right.
    pub right: DVec3,
    /// Unit `w = r x f`: the image's up.
    pub up: DVec3,
    /// `tan(yfov / 2) W / H` and `tan(yfov / 2)`.
    pub tan_half: DVec2,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Near plane depth along `forward`, world units ([`ZNEAR`]).
    pub znear: f64,
}

impl Camera {
    /// The camera of an eye pose for a `width x height` image.
    pub fn new(eye: &EyePose, width: u32, height: u32) -> Result<Camera, RenderError> {
        check_size(width, height)?;
        let forward = (eye.target - eye.position)
            .try_normalize()
            .ok_or_else(|| RenderError::Camera("the target is the eye's position".into()))?;
        let right = forward
            .cross(eye.up)
            .try_normalize()
            .ok_or_else(|| RenderError::Camera("`up` is parallel to the view direction".into()))?;
        let up = right.cross(forward);
        let t = (eye.yfov * 0.5).tan();
        if !(t > 0.0 && t.is_finite()) {
            return Err(RenderError::Camera(format!(
                "field of view {} degrees",
                eye.yfov.to_degrees()
            )));
        }
        Ok(Camera {
            position: eye.position,
            forward,
            right,
            up,
            tan_half: DVec2::new(t * width as f64 / height as f64, t),
            width,
            height,
            znear: ZNEAR,
        })
    }

    /// The eye ray through pixel coordinates `(x, y)`; its `t` is the view depth.
    #[inline]
    pub fn ray(&self, x: f64, y: f64) -> Ray {
        let nx = 2.0 * x / self.width as f64 - 1.0;
        let ny = 1.0 - 2.0 * y / self.height as f64;
        Ray {
            origin: self.position,
            dir: self.forward
                + self.right * (nx * self.tan_half.x)
                + self.up * (ny * self.tan_half.y),
        }
    }

    /// A world point in view coordinates: `(right, up, depth)`.
    #[inline]
    pub fn to_view(&self, p: DVec3) -> DVec3 {
        let d = p - self.position;
        DVec3::new(d.dot(self.right), d.dot(self.up), d.dot(self.forward))
    }

    /// Pixel coordinates of a view-space point in front of the near plane.
    #[inline]
    pub fn to_pixel(&self, v: DVec3) -> DVec2 {
        let nx = v.x / (v.z * self.tan_half.x);
        let ny = v.y / (v.z * self.tan_half.y);
        DVec2::new(
            (nx + 1.0) * 0.5 * self.width as f64,
            (1.0 - ny) * 0.5 * self.height as f64,
        )
    }
}

/// Checks an image size (bad input when a side is 0 or above [`MAX_SIDE`]).
pub fn check_size(width: u32, height: u32) -> Result<(), RenderError> {
    if width == 0 || height == 0 || width > MAX_SIDE || height > MAX_SIDE {
        return Err(RenderError::Size { width, height });
    }
    Ok(())
}

/// What a renderer saw at one pixel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Seen {
    /// Index into [`Layer::items`].
    pub item: u32,
    /// The UV shown (raster) or the exact UV (reference); `None` for untextured surfaces.
    pub uv: Option<DVec2>,
    /// The colour factor (COLOR_0, or the grey surface's shading).
    pub shade: f64,
    /// View depth of the point seen.
    pub depth: f64,
    /// `|cos|` of the angle between the eye's ray and the normal there (the interpolated normal
    /// for the raster, the true one for the reference).
    pub cosine: f64,
    /// The normal there (interpolated for the raster, true for the reference), not oriented.
    pub normal: DVec3,
}

/// A rendered image with what each pixel saw, for comparisons.
#[derive(Clone, Debug)]
pub struct Layer {
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Item names (`projection:<projector>:<surface>`, `surface:<name>`), shared by both
    /// renderers so their pixels can be matched by name.
    pub items: Vec<Item>,
    /// Row by row, `None` where nothing is seen.
    pub seen: Vec<Option<Seen>>,
    /// The picture (sRGB RGBA).
    pub image: RgbaImage,
}

/// A thing a layer's pixels can see.
#[derive(Clone, Debug, PartialEq)]
pub struct Item {
    /// The glTF node name of the item (`projection:<projector>:<surface>`, `surface:<name>`, ...).
    pub name: String,
    /// The slide image it shows (textured items), an index into the scene's slides.
    pub image: Option<usize>,
}

impl Layer {
    /// The texture size of a pixel's item, texels (`None` for untextured items): its slide's
    /// image, or a `texture:<surface>` node's `size`.
    pub fn texels(&self, scene: &Scene, item: u32) -> Option<DVec2> {
        let item = &self.items[item as usize];
        if let Some(t) = texture_of(scene, &item.name) {
            let size = scene.textures[t].size;
            return Some(DVec2::new(f64::from(size[0]), f64::from(size[1])));
        }
        let rgba = &scene.slides.get(item.image?)?.image.rgba;
        Some(DVec2::new(rgba.width() as f64, rgba.height() as f64))
    }
}

/// The `[[texture]]` whose node is `name` (`texture:<surface>`), if any.
pub fn texture_of(scene: &Scene, name: &str) -> Option<usize> {
    let surface = name.strip_prefix("texture:")?;
    scene
        .textures
        .iter()
        .position(|t| scene.surfaces[t.surface].name == surface)
}

/// sRGB byte to linear, `((c + 0.055) / 1.055)^2.4` above the toe.
fn srgb_to_linear(c: u8) -> f64 {
    let c = c as f64 / 255.0;
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear to an sRGB byte.
fn linear_to_srgb(c: f64) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

/// A slide image for sampling: texels decoded to linear RGB once.
pub struct Texture {
    /// Width, texels.
    pub width: u32,
    /// Height, texels.
    pub height: u32,
    texels: Vec<[f32; 3]>,
}

impl Texture {
    /// Decodes the sRGB bytes of `rgba` to linear RGB once (alpha dropped), for bilinear sampling.
    pub fn new(rgba: &RgbaImage) -> Texture {
        let lut: Vec<f32> = (0..=255u8).map(|c| srgb_to_linear(c) as f32).collect();
        Texture {
            width: rgba.width(),
            height: rgba.height(),
            texels: rgba
                .pixels()
                .map(|p| [lut[p[0] as usize], lut[p[1] as usize], lut[p[2] as usize]])
                .collect(),
        }
    }

    /// Bilinear sample at a glTF UV (origin top-left), clamped to the edge as the written sampler
    /// says (texel centres at `(i + 1/2) / W`); linear RGB. A non-finite UV samples texel (0, 0).
    pub fn sample(&self, uv: DVec2) -> DVec3 {
        let (w, h) = (self.width as f64, self.height as f64);
        let fx = (uv.x * w - 0.5).clamp(0.0, w - 1.0);
        let fy = (uv.y * h - 0.5).clamp(0.0, h - 1.0);
        let (fx, fy) = if fx.is_finite() && fy.is_finite() {
            (fx, fy)
        } else {
            (0.0, 0.0)
        };
        let (x0, y0) = (fx.floor() as u32, fy.floor() as u32);
        let (x1, y1) = ((x0 + 1).min(self.width - 1), (y0 + 1).min(self.height - 1));
        let (ax, ay) = (fx - x0 as f64, fy - y0 as f64);
        let at = |x: u32, y: u32| {
            let t = self.texels[(y * self.width + x) as usize];
            DVec3::new(t[0] as f64, t[1] as f64, t[2] as f64)
        };
        let top = at(x0, y0).lerp(at(x1, y0), ax);
        let bottom = at(x0, y1).lerp(at(x1, y1), ax);
        top.lerp(bottom, ay)
    }
}

/// The sRGB colour of a seen pixel.
pub(crate) fn color_of(seen: &Seen, items: &[Item], textures: &[Texture]) -> [u8; 4] {
    let rgb = match (seen.uv, items[seen.item as usize].image) {
        (Some(uv), Some(image)) if image < textures.len() => {
            textures[image].sample(uv) * seen.shade
        }
        _ => DVec3::splat(SURFACE_GREY * seen.shade),
    };
    [
        linear_to_srgb(rgb.x),
        linear_to_srgb(rgb.y),
        linear_to_srgb(rgb.z),
        255,
    ]
}

/// The headlight shading of an untextured surface with unit normal `n` seen along `view`.
pub(crate) fn surface_shade(cosine: f64) -> f64 {
    SURFACE_AMBIENT + (1.0 - SURFACE_AMBIENT) * cosine.clamp(0.0, 1.0)
}

/// `|cos|` of the angle between a view direction and a normal (0 for a zero vector).
pub(crate) fn view_cosine(n: DVec3, view: DVec3) -> f64 {
    n.normalize_or_zero()
        .dot(view.normalize_or_zero())
        .abs()
        .min(1.0)
}

/// Builds the image of a layer's seen pixels.
pub(crate) fn paint(
    width: u32,
    height: u32,
    seen: &[Option<Seen>],
    items: &[Item],
    textures: &[Texture],
) -> RgbaImage {
    let mut image = RgbaImage::new(width, height);
    for (px, s) in image.pixels_mut().zip(seen) {
        px.0 = match s {
            Some(s) => color_of(s, items, textures),
            None => BACKGROUND,
        };
    }
    image
}

/// The textures of a scene's slides.
pub fn textures(scene: &Scene) -> Vec<Texture> {
    scene
        .slides
        .iter()
        .map(|s| Texture::new(&s.image.rgba))
        .collect()
}

/// The textures of a document's images: the scene's slides, then every image the bake added
/// after them (the `[[texture]]` bakes' PNGs, decoded), so that a `texture:*` node shows its
/// baked picture. An image that does not decode shows grey (it cannot happen for the bake's own
/// PNGs).
fn document_textures(scene: &Scene, export: &crate::export::ExportScene) -> Vec<Texture> {
    let mut out = textures(scene);
    for img in export.images.iter().skip(out.len()) {
        let rgba = image::load_from_memory(&img.encoded)
            .map(|d| d.into_rgba8())
            .unwrap_or_else(|_| RgbaImage::from_pixel(1, 1, image::Rgba([204, 204, 204, 255])));
        out.push(Texture::new(&rgba));
    }
    out
}

/// What `slidecast render` renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RenderMode {
    /// The rasterized bake.
    Raster,
    /// The exact per-pixel reference.
    Reference,
    /// The texel-error heat map between the two.
    Diff,
}

/// Options of one render.
#[derive(Clone, Debug)]
pub struct RenderOptions {
    /// The frame to draw (`--frame`), `0..output.frames`.
    pub frame: u32,
    /// Image width, pixels (`--size`).
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Bake without refinement (for the raster and the diff).
    pub no_refine: bool,
}

/// What a render made.
pub struct Rendered {
    /// The image the mode asked for: the raster, the reference or the heat map.
    pub image: RgbaImage,
    /// The error between raster and reference (diff mode only).
    pub diff: Option<diff::DiffStats>,
    /// Seconds spent in the bake (this and the two below are 0 where the step did not run).
    pub bake_seconds: f64,
    /// Seconds spent rasterizing.
    pub raster_seconds: f64,
    /// Seconds spent ray casting the reference.
    pub reference_seconds: f64,
}

/// The pose of a frame, checked to be in the scene.
pub fn frame_pose(scene: &Scene, frame: u32) -> Result<Pose, RenderError> {
    if frame >= scene.output.frames {
        return Err(RenderError::Frame {
            frame,
            frames: scene.output.frames,
        });
    }
    Ok(scene.pose(frame)?)
}

/// The default image size: `width` pixels wide at the eye's aspect ratio.
pub fn default_size(scene: &Scene, width: u32) -> Result<(u32, u32), RenderError> {
    let pose = scene.pose(0)?;
    let h = (width as f64 / pose.eye.aspect).round();
    let h = if h.is_finite() {
        h.clamp(1.0, MAX_SIDE as f64) as u32
    } else {
        width
    };
    Ok((width, h))
}

/// Renders a scene at a frame: the raster of its bake, the exact reference, or the diff.
pub fn render(
    scene: &Scene,
    mode: RenderMode,
    options: &RenderOptions,
) -> Result<Rendered, RenderError> {
    let pose = frame_pose(scene, options.frame)?;
    let camera = Camera::new(&pose.eye, options.width, options.height)?;
    let textures = textures(scene);
    let mut out = Rendered {
        image: RgbaImage::new(1, 1),
        diff: None,
        bake_seconds: 0.0,
        raster_seconds: 0.0,
        reference_seconds: 0.0,
    };
    // the reference shows a `[[texture]]`'s baked image, so it needs the bake too
    let export = if mode == RenderMode::Reference && scene.textures.is_empty() {
        None
    } else {
        let clock = std::time::Instant::now();
        let bake = BakeOptions {
            output: None,
            no_refine: options.no_refine,
        };
        let export = build_export_for(scene, &bake)?;
        out.bake_seconds = clock.elapsed().as_secs_f64();
        Some(export)
    };
    let textures = match &export {
        Some(e) => document_textures(scene, e),
        None => textures,
    };
    let raster = match (&export, mode) {
        (Some(export), RenderMode::Raster | RenderMode::Diff) => {
            let clock = std::time::Instant::now();
            let layer = raster::rasterize(export, &camera, pose.t, &textures);
            out.raster_seconds = clock.elapsed().as_secs_f64();
            Some(layer)
        }
        _ => None,
    };
    let maps = reference::maps_with(scene, &pose, export.as_ref());
    let reference = if mode == RenderMode::Raster {
        None
    } else {
        let clock = std::time::Instant::now();
        let layer = reference::render_reference(scene, &pose, &maps, &camera, &textures);
        out.reference_seconds = clock.elapsed().as_secs_f64();
        Some(layer)
    };
    match (raster, reference) {
        (Some(r), Some(e)) => {
            let d = diff::diff(scene, &pose, &maps, &camera, &r, &e);
            out.image = d.heat;
            out.diff = Some(d.stats);
        }
        (Some(r), None) => out.image = r.image,
        (None, Some(e)) => out.image = e.image,
        (None, None) => {}
    }
    Ok(out)
}

/// Renders both layers (raster of the bake, exact reference) of a frame, for tests and the sweep.
pub fn render_layers(
    scene: &Scene,
    options: &RenderOptions,
) -> Result<(Layer, Layer), RenderError> {
    let pose = frame_pose(scene, options.frame)?;
    let camera = Camera::new(&pose.eye, options.width, options.height)?;
    let export = build_export_for(
        scene,
        &BakeOptions {
            output: None,
            no_refine: options.no_refine,
        },
    )?;
    let textures = document_textures(scene, &export);
    let raster = raster::rasterize(&export, &camera, pose.t, &textures);
    let maps = reference::maps_with(scene, &pose, Some(&export));
    let reference = reference::render_reference(scene, &pose, &maps, &camera, &textures);
    Ok((raster, reference))
}

/// Writes a PNG, creating its folder.
pub fn write_png(path: &std::path::Path, image: &RgbaImage) -> Result<(), RenderError> {
    let err = |m: String| RenderError::Write {
        path: path.to_path_buf(),
        message: m,
    };
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| err(e.to_string()))?;
    }
    image
        .save_with_format(path, image::ImageFormat::Png)
        .map_err(|e| err(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_ray_through_a_projected_point_returns_to_it() {
        let eye = EyePose {
            position: DVec3::new(10.0, -13.0, 8.0),
            target: DVec3::ZERO,
            up: DVec3::Z,
            yfov: 40f64.to_radians(),
            aspect: 1.5,
        };
        let cam = Camera::new(&eye, 300, 200).unwrap();
        let p = DVec3::new(1.5, -2.0, 0.7);
        let v = cam.to_view(p);
        let px = cam.to_pixel(v);
        let ray = cam.ray(px.x, px.y);
        let back = ray.at(v.z);
        assert!(
            (back - p).length() < 1e-12,
            "off by {}",
            (back - p).length()
        );
        // The target is seen at the image centre.
        let c = cam.to_pixel(cam.to_view(eye.target));
        assert!((c - DVec2::new(150.0, 100.0)).length() < 1e-9, "{c}");
    }

    #[test]
    fn bilinear_sampling_hits_texel_centres_and_blends_between() {
        let mut img = RgbaImage::new(2, 1);
        img.put_pixel(0, 0, image::Rgba([0, 0, 0, 255]));
        img.put_pixel(1, 0, image::Rgba([255, 255, 255, 255]));
        let t = Texture::new(&img);
        assert_eq!(t.sample(DVec2::new(0.25, 0.5)).x, 0.0);
        assert_eq!(t.sample(DVec2::new(0.75, 0.5)).x, 1.0);
        assert!((t.sample(DVec2::new(0.5, 0.5)).x - 0.5).abs() < 1e-6);
        // clamped to the edge, NaN safe
        assert_eq!(t.sample(DVec2::new(-3.0, 0.5)).x, 0.0);
        assert_eq!(t.sample(DVec2::new(f64::NAN, 0.5)).x, 0.0);
    }

    #[test]
    fn bad_sizes_are_rejected() {
        assert!(check_size(0, 5).is_err());
        assert!(check_size(5, MAX_SIDE + 1).is_err());
        assert!(check_size(1, 1).is_ok());
    }
}
