//! The scene file as written: serde structs mirroring the TOML tables one to one, with spans so
//! that every later check can name the line. Unknown keys are rejected here by
//! `deny_unknown_fields`, with the key and its line (the contract: a typo is never ignored).
//!
//! Nothing is checked here beyond TOML types; [`super::check`] turns these into a [`super::Scene`].

use std::ops::Range;

use serde::Deserialize;
use toml::Spanned;

/// A number as a scene file may write it: an integer, a float, or a string expression.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum RawNumber {
    /// An integer literal (`frames = 120`).
    Int(i64),
    /// A float literal (`tolerance = 0.5`).
    Float(f64),
    /// An expression string (`rotation = "90 * t"`), parsed by [`super::check`] with the position
    /// of any error.
    Expr(String),
}

/// A number key's value with its byte span in the file, for messages that name the line.
pub type Num = Spanned<RawNumber>;
/// A list of numbers (`center = [0, 0, "sin(t)"]`) with the span of the list and of each entry.
pub type NumList = Spanned<Vec<Num>>;

/// The whole file: its top-level tables, each optional here (the check says which are required).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScene {
    /// `[output]`: where and how much to write.
    pub output: Option<Spanned<RawOutput>>,
    /// `[eye]`: the observer, written as the camera node `eye`.
    pub eye: Option<Spanned<RawEye>>,
    /// `[[slide]]` tables, in file order: planar pictures.
    #[serde(default)]
    pub slide: Vec<Spanned<RawSlide>>,
    /// `[[projector]]` tables: lamps throwing a slide.
    #[serde(default)]
    pub projector: Vec<Spanned<RawProjector>>,
    /// `[[surface]]` tables: screens and mirrors.
    #[serde(default)]
    pub surface: Vec<Spanned<RawSurface>>,
    /// `[[projection]]` tables: a projector's picture on a surface.
    #[serde(default)]
    pub projection: Vec<Spanned<RawProjection>>,
    /// `[[illusion]]` tables: loose triangles imitating a projection from the eye.
    #[serde(default)]
    pub illusion: Vec<Spanned<RawIllusion>>,
    /// `[[reflection]]` tables: a slide's picture seen in a mirror.
    #[serde(default)]
    pub reflection: Vec<Spanned<RawReflection>>,
    /// `[[texture]]` tables: projections baked into a surface's own UV texture.
    #[serde(default)]
    pub texture: Vec<Spanned<RawTexture>>,
}

/// The `[output]` table (the scene format's Tables section).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOutput {
    /// `file`: the output path, `.glb` or `.gltf`, relative to the scene file.
    pub file: Option<Spanned<String>>,
    /// `frames`: number of frames; 1 is a still.
    pub frames: Option<Num>,
    /// `fps`: frames per second; frame `i` is at `t = i / fps`.
    pub fps: Option<Num>,
    /// `tolerance`: the largest texture error to aim for, in texels of the slide image.
    pub tolerance: Option<Num>,
    /// `surfaces`: whether to write the untextured screens and mirrors too.
    pub surfaces: Option<Spanned<bool>>,
    /// `lights`: whether to write the projectors' spot lights (`projector:<name>`).
    pub lights: Option<Spanned<bool>>,
    /// `compress`: how vertex data is stored, `"none"`, `"quantize"` (KHR_mesh_quantization) or
    /// `"meshopt"` (quantize, then EXT_meshopt_compression).
    pub compress: Option<Spanned<String>>,
}

/// The `[eye]` table: a perspective observer.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEye {
    /// `position`: the eye point (may use `t`).
    pub position: Option<NumList>,
    /// `target`: the point looked at (may use `t`).
    pub target: Option<NumList>,
    /// `up`: the direction that is up in the view.
    pub up: Option<NumList>,
    /// `fov`: vertical field of view, degrees.
    pub fov: Option<Num>,
    /// `aspect`: width / height of the view.
    pub aspect: Option<Num>,
}

/// A `[[slide]]` table: a picture's frame in space (the slide frame of the scene format).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSlide {
    /// `name`: unique among slides; projectors and reflections refer to it.
    pub name: Option<Spanned<String>>,
    /// `image`: a PNG or JPEG path; omitted, the built-in test card.
    pub image: Option<Spanned<String>>,
    /// `size`: frame width `a` and height `b`, world units.
    pub size: Option<NumList>,
    /// `center`: the frame centre `M`.
    pub center: Option<NumList>,
    /// `normal`: the side the picture faces (ignored for a projector's slide, whose normal is
    /// `M - L`).
    pub normal: Option<NumList>,
    /// `up`: the image's top edge direction, projected into the slide plane.
    pub up: Option<NumList>,
    /// `rotation`: degrees counter-clockwise as seen (may use `t`).
    pub rotation: Option<Num>,
}

/// A `[[projector]]` table: a lamp and the slide it throws.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawProjector {
    /// `name`: unique among projectors; projections refer to it.
    pub name: Option<Spanned<String>>,
    /// `light`: the lamp position `L` (may use `t`).
    pub light: Option<NumList>,
    /// `slide`: the `[[slide]]` name it throws.
    pub slide: Option<Spanned<String>>,
    /// `intensity`: the spot light's luminous intensity, candela.
    pub intensity: Option<Num>,
}

/// A surface's `transform = { translate, rotate, scale }`: a similarity, each part optional.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTransform {
    /// `translate`: offset in metres (may use `t`).
    pub translate: Option<NumList>,
    /// `rotate`: Euler angles in degrees about X, then Y, then Z (extrinsic; may use `t`).
    pub rotate: Option<NumList>,
    /// `scale`: uniform scale factor (may use `t`).
    pub scale: Option<Num>,
}

/// Every key any surface kind takes; [`super::check`] rejects the ones the kind does not.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSurface {
    /// `name`: unique among surfaces; projections and reflections refer to it.
    pub name: Option<Spanned<String>>,
    /// `kind`: `graph`, `parametric`, `sphere`, `torus`, `plane`, `box`, `quartic` or `mesh`.
    pub kind: Option<Spanned<String>>,
    /// `resolution`: cells per axis of the starting tessellation of an analytic kind.
    pub resolution: Option<NumList>,
    /// `transform`: places the kind's local frame in the world.
    pub transform: Option<Spanned<RawTransform>>,
    // graph, parametric
    /// graph, quartic: the `x` domain `[min, max]`; parametric: the expression for `x` in
    /// `u, v, t`.
    pub x: Option<Spanned<toml::Value>>,
    /// graph, quartic: the `y` domain `[min, max]`; parametric: the expression for `y`.
    pub y: Option<Spanned<toml::Value>>,
    /// graph: the height expression in `x, y, t`; parametric: the expression for `z`.
    pub z: Option<Spanned<toml::Value>>,
    /// parametric: the `u` domain `[min, max]`.
    pub u: Option<NumList>,
    /// parametric: the `v` domain `[min, max]`.
    pub v: Option<NumList>,
    // sphere, torus, plane, box
    /// sphere, torus, plane, box: the centre.
    pub center: Option<NumList>,
    /// sphere: the radius.
    pub radius: Option<Num>,
    /// torus: the axis the tube winds around.
    pub axis: Option<NumList>,
    /// torus: the radius from the axis to the tube's centre line.
    pub major: Option<Num>,
    /// torus: the tube's radius.
    pub minor: Option<Num>,
    /// plane: the normal (normalised by the check).
    pub normal: Option<NumList>,
    /// plane: `[w, h]`; box: `[w, d, h]` (full sizes along X, Y, Z).
    pub size: Option<NumList>,
    // quartic
    /// quartic: `[c4, c3, c2, c1]` of the polynomial in `x`.
    pub cx: Option<NumList>,
    /// quartic: `[c4, c3, c2, c1]` of the polynomial in `y`.
    pub cy: Option<NumList>,
    /// quartic: the constant term.
    pub d: Option<Num>,
    // mesh
    /// mesh: the OBJ, glTF or GLB path, relative to the scene file.
    pub file: Option<Spanned<String>>,
}

impl RawSurface {
    /// The kind-specific keys (every field but `name`, `kind`, `resolution` and `transform`),
    /// each with its span where the row has it: what [`super::check`] compares with the keys
    /// the kind takes. A new field above is a new entry here.
    pub fn kind_keys(&self) -> [(&'static str, Option<Range<usize>>); 16] {
        fn span<T>(v: &Option<Spanned<T>>) -> Option<Range<usize>> {
            v.as_ref().map(Spanned::span)
        }
        [
            ("x", span(&self.x)),
            ("y", span(&self.y)),
            ("z", span(&self.z)),
            ("u", span(&self.u)),
            ("v", span(&self.v)),
            ("center", span(&self.center)),
            ("radius", span(&self.radius)),
            ("axis", span(&self.axis)),
            ("major", span(&self.major)),
            ("minor", span(&self.minor)),
            ("normal", span(&self.normal)),
            ("size", span(&self.size)),
            ("cx", span(&self.cx)),
            ("cy", span(&self.cy)),
            ("d", span(&self.d)),
            ("file", span(&self.file)),
        ]
    }
}

/// A `[[projection]]` table: a projector's picture baked onto a surface.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawProjection {
    /// `projector`: the `[[projector]]` name.
    pub projector: Option<Spanned<String>>,
    /// `surface`: the `[[surface]]` name.
    pub surface: Option<Spanned<String>>,
    /// `method`: `auto`, `slide` (the thesis's method A) or `surface` (method B).
    pub method: Option<Spanned<String>>,
    /// `intersect`: `auto`, `exact`, `robust`, `newton` or `march`.
    pub intersect: Option<Spanned<String>>,
    /// `resolution`: the slide's starting grid (method A).
    pub resolution: Option<NumList>,
    /// `shadows`: whether parts the lamp cannot see stay unlit.
    pub shadows: Option<Spanned<bool>>,
    /// `brightness`: `b` of the shading `g = b + |l . n| (1 - b)`.
    pub brightness: Option<Num>,
}

/// An `[[illusion]]` table: triangles in front of the eye that look like a projection from there.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawIllusion {
    /// `projection`: the 0-based index, in file order, of the `[[projection]]` imitated.
    pub projection: Option<Spanned<i64>>,
    /// `solver`: `auto`, `lambda-twist` or `quartic` (the P3P solver).
    pub solver: Option<Spanned<String>>,
}

/// A `[[reflection]]` table: a slide's picture in a curved mirror as the eye sees it.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawReflection {
    /// `mirror`: the `[[surface]]` name of the mirror.
    pub mirror: Option<Spanned<String>>,
    /// `slide`: the `[[slide]]` name of the picture.
    pub slide: Option<Spanned<String>>,
    /// `resolution`: the mirror's starting grid.
    pub resolution: Option<NumList>,
    /// `reflectance`: the reflection's `COLOR_0`, 0..1 (may use `t`).
    pub reflectance: Option<Num>,
}

/// `[[texture]]`: the projections onto a surface baked into its own UV texture.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTexture {
    /// The `[[surface]]` it bakes into.
    pub surface: Option<Spanned<String>>,
    /// `"all"` or a list of `[[projection]]` indices.
    pub projections: Option<Spanned<toml::Value>>,
    /// `[width, height]` in texels.
    pub size: Option<NumList>,
    /// `"auto"`: the surface's own UVs or parameterization.
    pub uv: Option<Spanned<String>>,
    /// `keep`, `white` or `black`.
    pub base: Option<Spanned<String>>,
    /// `light` or `over`.
    pub blend: Option<Spanned<String>>,
    /// Light reaching every texel.
    pub ambient: Option<Num>,
    /// Texels bled out beyond the charts.
    pub margin: Option<Num>,
    /// Samples per texel side.
    pub samples: Option<Num>,
    /// Where the PNG goes.
    pub file: Option<Spanned<String>>,
}
