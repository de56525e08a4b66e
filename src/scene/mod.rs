//! Scene files: parsing, checking, defaults, the built-in demo, and evaluation at an instant.
//!
//! Two stages (ripgrep's low/high arguments): [`raw`] mirrors the TOML as written, with spans;
//! [`check`] turns it into a [`Scene`] whose every reference is resolved, every expression
//! compiled and every constant range checked, so that a bake never meets bad input. A [`Scene`] at
//! time `t` is a [`pose::Pose`]: all expressions evaluated, frames built, surfaces placed.

pub mod budget;
pub mod check;
pub mod image;
pub mod inputs;
pub mod item;
pub mod overrides;
pub mod pose;
pub mod raw;

use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::math::expr::Expr;
use crate::surface::IntersectMethod;
use crate::surface::mesh_io::TriangleMesh;

pub use check::{SceneError, load_scene, parse_scene};

/// The built-in demo scene (a sheet, a projector with the test card, an eye).
pub const DEMO_SCENE: &str = include_str!("demo.toml");

/// A checked scene, ready to be posed and baked.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The scene file (or `<demo>`), for messages.
    pub path: PathBuf,
    /// The `[output]` table, defaults filled in.
    pub output: Output,
    /// The observer.
    pub eye: EyeDef,
    /// The `[[slide]]` tables, in file order (projectors and reflections index them).
    pub slides: Vec<SlideDef>,
    /// The `[[projector]]` tables, in file order.
    pub projectors: Vec<ProjectorDef>,
    /// The `[[surface]]` tables, in file order.
    pub surfaces: Vec<SurfaceDef>,
    /// The `[[projection]]` tables, in file order (illusions index them).
    pub projections: Vec<ProjectionDef>,
    /// The `[[illusion]]` tables, in file order.
    pub illusions: Vec<IllusionDef>,
    /// The `[[reflection]]` tables, in file order.
    pub reflections: Vec<ReflectionDef>,
    /// The `[[texture]]` tables, in file order.
    pub textures: Vec<TextureDef>,
    /// The slide image files read (those of slides with an `image`), in file order; with the
    /// scene file and the mesh files, what [`Scene::input_files`] lists.
    pub image_files: Vec<PathBuf>,
}

/// `[output]`.
#[derive(Clone, Debug)]
pub struct Output {
    /// Where the glTF goes (`.glb` or `.gltf`).
    pub file: PathBuf,
    /// Number of frames, at least 1 (1 is a still).
    pub frames: u32,
    /// The line of `output.frames` (0: not set, one frame).
    pub frames_line: usize,
    /// Frames per second, positive: frame `i` is at `t = i / fps` seconds.
    pub fps: f64,
    /// Largest texture error to aim for, in texels of the slide image.
    pub tolerance: f64,
    /// The line of `output.tolerance` (0: not set).
    pub tolerance_line: usize,
    /// Also write the untextured screen and mirror surfaces.
    pub surfaces: bool,
    /// Write the projectors' spot lights `projector:<name>` (KHR_lights_punctual).
    pub lights: bool,
    /// How vertex data is stored.
    pub compress: Compress,
}

/// `[output] compress`: how vertex data is stored.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Compress {
    /// `none`: `f32` (every viewer).
    #[default]
    None,
    /// `quantize`: KHR_mesh_quantization integers where the texture error stays within the
    /// tolerance (Blender 3.4 and three.js open it).
    Quantize,
    /// `meshopt`: `quantize`, then EXT_meshopt_compression's lossless codecs (three.js with its
    /// MeshoptDecoder opens it; Blender 3.4 does not).
    Meshopt,
}

impl Compress {
    /// The values `compress` takes, as a scene file writes them.
    pub const NAMES: [&'static str; 3] = ["none", "quantize", "meshopt"];

    /// The value for its name in [`Compress::NAMES`].
    pub fn from_name(name: &str) -> Option<Compress> {
        match name {
            "none" => Some(Compress::None),
            "quantize" => Some(Compress::Quantize),
            "meshopt" => Some(Compress::Meshopt),
            _ => None,
        }
    }
}

/// A number that may vary with time: a compiled expression in `t`, with the key it came from.
#[derive(Clone, Debug)]
pub struct Scalar {
    /// The value as an expression in the one variable `t` (seconds); a constant for plain numbers.
    pub expr: Expr,
    /// The key it came from (`eye.fov`, `slide[0].center[2]`), for messages.
    pub key: String,
    /// The 1-based line of the scene file it came from; 0 for a default.
    pub line: usize,
}

/// Three [`Scalar`]s.
#[derive(Clone, Debug)]
pub struct Vector {
    /// The three components, each with its own key (`key[0]`, `key[1]`, `key[2]`).
    pub xyz: [Scalar; 3],
    /// The key it came from (`slide[0].center`), for messages.
    pub key: String,
    /// The 1-based line of the scene file; 0 for a default.
    pub line: usize,
}

/// `[eye]`; `position` and `target` default to a view framing the whole scene.
#[derive(Clone, Debug)]
pub struct EyeDef {
    /// The eye point (world metres); `None`: framed from the scene's bounds.
    pub position: Option<Vector>,
    /// The point looked at; `None`: framed from the scene's bounds.
    pub target: Option<Vector>,
    /// The view's up direction (need not be orthogonal to the viewing direction).
    pub up: Vector,
    /// Vertical field of view, degrees.
    pub fov: Scalar,
    /// Width / height of the view.
    pub aspect: Scalar,
}

/// A `[[slide]]`.
#[derive(Clone, Debug)]
pub struct SlideDef {
    /// The slide's name, unique among slides.
    pub name: String,
    /// The picture: a decoded file, or the built-in test card.
    pub image: self::image::SlideImage,
    /// Frame width `a` and height `b` (world metres).
    pub size: [Scalar; 2],
    /// Frame centre `M` (world).
    pub center: Vector,
    /// The side the picture faces; `None` for a projector's slide (its viewing direction is
    /// `M - L`).
    pub normal: Option<Vector>,
    /// Direction of the image's top edge, projected into the slide plane.
    pub up: Vector,
    /// Degrees, counter-clockwise as the picture is seen.
    pub rotation: Scalar,
    /// The 1-based line of its `[[slide]]` header.
    pub line: usize,
}

/// The default `[[projector]] intensity`, candela: 0, a spot that marks the lamp, its aim and
/// its cone and lights nothing.
///
/// The projected picture is already baked into the unlit `projection:*` meshes, which both
/// viewers show alike. A lit spot cannot add to that in a way both agree on: its cone is round,
/// so it lights a disc around the rectangular picture on the `surface:*` copies; and one value
/// looks different in each, since three.js renders I cd at d m as an irradiance of I / d^2
/// while Blender 3.4's importer turns I cd into 4 pi I / 683 W, 683 / (4 pi) times dimmer
/// (the README gives the values to use for each).
pub const DEFAULT_PROJECTOR_INTENSITY: f64 = 0.0;

/// A `[[projector]]`.
#[derive(Clone, Debug)]
pub struct ProjectorDef {
    /// The projector's name, unique among projectors.
    pub name: String,
    /// The lamp position `L` (world metres).
    pub light: Vector,
    /// Index into [`Scene::slides`].
    pub slide: usize,
    /// The spot light's luminous intensity, candela (>= 0, constant); see
    /// [`DEFAULT_PROJECTOR_INTENSITY`].
    pub intensity: f64,
}

/// A surface's `transform`.
#[derive(Clone, Debug)]
pub struct TransformDef {
    /// Offset in metres, applied last.
    pub translate: Vector,
    /// Euler angles in degrees (X, then Y, then Z).
    pub rotate: Vector,
    /// Uniform scale factor, positive.
    pub scale: Scalar,
}

/// What a `[[surface]]` is.
#[derive(Clone, Debug)]
pub enum SurfaceKind {
    /// `z = f(x, y, t)`; the expression takes `x, y, t`.
    Graph {
        /// The height expression.
        z: Expr,
        /// The `x` domain `[min, max]` (local metres, `min < max`).
        x: [f64; 2],
        /// The `y` domain `[min, max]` (local metres, `min < max`).
        y: [f64; 2],
    },
    /// `(x, y, z)(u, v, t)`.
    Parametric {
        /// The coordinate expressions, each in `u, v, t`.
        xyz: [Expr; 3],
        /// The `u` domain `[min, max]`.
        u: [f64; 2],
        /// The `v` domain `[min, max]`.
        v: [f64; 2],
    },
    /// A sphere (see [`crate::surface::Sphere`]).
    Sphere {
        /// Centre (local metres).
        center: Vector,
        /// Radius, positive.
        radius: Scalar,
    },
    /// A torus (see [`crate::surface::Torus`]).
    Torus {
        /// Centre (local metres).
        center: Vector,
        /// The axis the tube winds around (normalised when posed).
        axis: Vector,
        /// Radius from the axis to the tube's centre line.
        major: Scalar,
        /// Radius of the tube.
        minor: Scalar,
    },
    /// A rectangle (see [`crate::surface::PlaneSurface`]).
    Plane {
        /// Centre (local metres).
        center: Vector,
        /// The front side's normal (normalised when posed).
        normal: Vector,
        /// `[w, h]` (metres).
        size: [Scalar; 2],
    },
    /// An axis-aligned box before its transform (see [`crate::surface::BoxSurface`]).
    Box {
        /// Centre (local metres).
        center: Vector,
        /// Full sizes along X, Y, Z (metres).
        size: [Scalar; 3],
    },
    /// The thesis's quartic graph `z = sum_i cx[i] x^(4-i) + cy[i] y^(4-i) + d` (see
    /// [`crate::surface::QuarticGraph`]).
    Quartic {
        /// `[c4, c3, c2, c1]` of the polynomial in `x`.
        cx: [Scalar; 4],
        /// `[c4, c3, c2, c1]` of the polynomial in `y`.
        cy: [Scalar; 4],
        /// The constant term.
        d: Scalar,
        /// The `x` domain `[min, max]`.
        x: [f64; 2],
        /// The `y` domain `[min, max]`.
        y: [f64; 2],
    },
    /// Triangles loaded at check time (node transforms applied, Z up).
    Mesh {
        /// The file as the scene names it (resolved against the scene's folder).
        file: PathBuf,
        /// The triangles, shared between poses.
        mesh: std::sync::Arc<TriangleMesh>,
    },
}

impl SurfaceKind {
    /// The kind's name as scene files write it (`kind = "graph"`).
    pub fn name(&self) -> &'static str {
        match self {
            SurfaceKind::Graph { .. } => "graph",
            SurfaceKind::Parametric { .. } => "parametric",
            SurfaceKind::Sphere { .. } => "sphere",
            SurfaceKind::Torus { .. } => "torus",
            SurfaceKind::Plane { .. } => "plane",
            SurfaceKind::Box { .. } => "box",
            SurfaceKind::Quartic { .. } => "quartic",
            SurfaceKind::Mesh { .. } => "mesh",
        }
    }

    /// Whether `exact` intersection applies (degree <= 4, or a mesh's flat faces).
    pub fn has_exact(&self) -> bool {
        !matches!(
            self,
            SurfaceKind::Graph { .. } | SurfaceKind::Parametric { .. }
        )
    }

    /// Whether the kind has an implicit equation (needed by `newton` and `march`).
    pub fn has_implicit(&self) -> bool {
        !matches!(
            self,
            SurfaceKind::Parametric { .. } | SurfaceKind::Mesh { .. }
        )
    }
}

/// A `[[surface]]`.
#[derive(Clone, Debug)]
pub struct SurfaceDef {
    /// The surface's name, unique among surfaces.
    pub name: String,
    /// What it is, with its parameters.
    pub kind: SurfaceKind,
    /// Cells per axis of the starting tessellation (analytic kinds; meshes keep their faces).
    pub resolution: [u32; 2],
    /// The `transform` table; `None`: the identity.
    pub transform: Option<TransformDef>,
    /// The 1-based line of its `[[surface]]` header.
    pub line: usize,
}

/// `method` of a projection.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ProjectionMethod {
    /// The thesis's method A: rays from the lamp through a slide grid.
    Slide,
    /// The thesis's method B: the surface's triangles projected into the slide and clipped.
    Surface,
}

/// A `[[projection]]`, with `auto` choices resolved.
#[derive(Clone, Debug)]
pub struct ProjectionDef {
    /// Index into [`Scene::projectors`].
    pub projector: usize,
    /// Index into [`Scene::surfaces`].
    pub surface: usize,
    /// Which bake, `auto` resolved.
    pub method: ProjectionMethod,
    /// The ray-surface intersection method, `auto` resolved (`exact` where the kind has it).
    pub intersect: IntersectMethod,
    /// The slide's starting grid (method A), cells per axis.
    pub resolution: [u32; 2],
    /// Whether parts the lamp cannot see stay unlit.
    pub shadows: bool,
    /// `b` in the shading `g = b + |l . n| (1 - b)`, 0..1.
    pub brightness: Scalar,
    /// The 1-based line of its `[[projection]]` header.
    pub line: usize,
}

/// `solver` of an illusion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum P3pSolver {
    /// `lambda-twist` (also `auto`): the default solver, after Persson & Nordberg 2018
    /// ([`crate::geom::p3p::solve_lambda_twist`]).
    LambdaTwist,
    /// `quartic`: the thesis's quartic route, Grunert's elimination
    /// ([`crate::geom::p3p::solve_quartic`]), kept for comparison.
    Quartic,
}

/// An `[[illusion]]`.
#[derive(Clone, Debug)]
pub struct IllusionDef {
    /// Index into [`Scene::projections`]: the projection imitated.
    pub projection: usize,
    /// The P3P solver that places the triangles.
    pub solver: P3pSolver,
    /// The 1-based line of its `[[illusion]]` header.
    pub line: usize,
}

/// A `[[reflection]]`.
#[derive(Clone, Debug)]
pub struct ReflectionDef {
    /// Index into [`Scene::surfaces`]: the mirror.
    pub mirror: usize,
    /// Index into [`Scene::slides`]: the picture.
    pub slide: usize,
    /// The mirror's starting grid, cells per axis.
    pub resolution: [u32; 2],
    /// The reflection's `COLOR_0`, 0..1.
    pub reflectance: Scalar,
    /// The 1-based line of its `[[reflection]]` header.
    pub line: usize,
}

/// `base` of a texture: what the projected light falls on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextureBase {
    /// The surface's own base colour (texture x factor); white for an analytic surface.
    Keep,
    /// White everywhere.
    White,
    /// Black everywhere (only the light shows).
    Black,
}

/// `blend` of a texture: how the projectors' light is put together.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TextureBlend {
    /// `base x (ambient + sum of g x slide colour)`, clamped.
    Light,
    /// Each lit projector's `g x slide colour` covers what is below, in the listed order.
    Over,
}

/// A mesh surface's own asset as a `[[texture]]` needs it: the file's parts (vertices, UVs,
/// normals, names, index order) and each part's decoded base colour texture.
#[derive(Clone, Debug)]
pub struct TextureAsset {
    /// The mesh file as it was read.
    pub asset: crate::surface::asset::MeshAsset,
    /// Each part's base colour texture, decoded (8-bit sRGB RGBA), when it has one.
    pub base_images: Vec<Option<::image::RgbaImage>>,
}

/// A `[[texture]]`.
#[derive(Clone, Debug)]
pub struct TextureDef {
    /// Index into [`Scene::surfaces`].
    pub surface: usize,
    /// Indices into [`Scene::projections`], each onto `surface`, in the order they composite.
    pub projections: Vec<usize>,
    /// Width and height in texels.
    pub size: [u32; 2],
    /// What the light falls on.
    pub base: TextureBase,
    /// How the projectors' light is put together.
    pub blend: TextureBlend,
    /// Light that reaches every texel (`blend = "light"`), >= 0.
    pub ambient: f64,
    /// Texels outside the charts filled from the nearest chart texel.
    pub margin: u32,
    /// Samples per texel side.
    pub samples: u32,
    /// Where the PNG goes; `None`: `<output stem>.<surface>.png` beside the glTF.
    pub file: Option<PathBuf>,
    /// A mesh surface's own asset; `None` for an analytic surface.
    pub asset: Option<std::sync::Arc<TextureAsset>>,
    /// The line of its table in the scene file.
    pub line: usize,
}

impl Scene {
    /// The time of frame `i`: `i / fps`.
    pub fn frame_time(&self, i: u32) -> f64 {
        i as f64 / self.output.fps
    }

    /// The default output path for a scene file: `out/<stem>.glb`.
    pub fn default_output(path: &Path) -> PathBuf {
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("scene");
        PathBuf::from("out").join(format!("{stem}.glb"))
    }
}

impl Scalar {
    /// A constant for `key`: a key's default when the file does not set it, so its line is 0,
    /// which messages show as "not set in the file: its default value".
    pub fn constant(value: f64, key: &str) -> Scalar {
        Scalar {
            expr: Expr::constant(value),
            key: key.to_string(),
            line: 0,
        }
    }
}

impl Vector {
    /// A constant vector standing for a default, with the key it is the default of (line 0).
    pub fn constant(v: DVec3, key: &str) -> Vector {
        Vector {
            xyz: [0, 1, 2].map(|i| Scalar::constant(v[i], &format!("{key}[{i}]"))),
            key: key.to_string(),
            line: 0,
        }
    }
}

impl Scalar {
    /// Whether the value changes with time.
    pub fn moves(&self) -> bool {
        self.expr.depends_on(0)
    }
}

impl Vector {
    /// Whether any component changes with time.
    pub fn moves(&self) -> bool {
        self.xyz.iter().any(Scalar::moves)
    }
}

impl SurfaceDef {
    /// Whether the surface's shape or placement changes with time.
    pub fn moves(&self) -> bool {
        let transform = self
            .transform
            .as_ref()
            .is_some_and(|t| t.translate.moves() || t.rotate.moves() || t.scale.moves());
        transform
            || match &self.kind {
                // t is the third variable of heights and parametric coordinates
                SurfaceKind::Graph { z, .. } => z.depends_on(2),
                SurfaceKind::Parametric { xyz, .. } => xyz.iter().any(|e| e.depends_on(2)),
                SurfaceKind::Sphere { center, radius } => center.moves() || radius.moves(),
                SurfaceKind::Torus {
                    center,
                    axis,
                    major,
                    minor,
                } => center.moves() || axis.moves() || major.moves() || minor.moves(),
                SurfaceKind::Plane {
                    center,
                    normal,
                    size,
                } => center.moves() || normal.moves() || size.iter().any(Scalar::moves),
                SurfaceKind::Box { center, size } => {
                    center.moves() || size.iter().any(Scalar::moves)
                }
                SurfaceKind::Quartic { cx, cy, d, .. } => {
                    cx.iter().chain(cy).any(Scalar::moves) || d.moves()
                }
                SurfaceKind::Mesh { .. } => false,
            }
    }
}

impl Scene {
    /// Whether projector `i` (its lamp or its slide) changes with time.
    pub fn projector_moves(&self, i: usize) -> bool {
        let p = &self.projectors[i];
        let s = &self.slides[p.slide];
        p.light.moves()
            || s.center.moves()
            || s.up.moves()
            || s.rotation.moves()
            || s.size.iter().any(Scalar::moves)
    }
}
