//! Scene files: parsing, checking, defaults, the built-in demo, and evaluation at an instant.
//!
//! Two stages (ripgrep's low/high arguments): [`raw`] mirrors the TOML as written, with spans;
//! [`check`] turns it into a [`Scene`] whose every reference is resolved, every expression
//! compiled and every constant range checked, so that a bake never meets bad input. A [`Scene`] at
//! time `t` is a [`pose::Pose`]: all expressions evaluated, frames built, surfaces placed.

pub mod check;
pub mod image;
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
    pub output: Output,
    pub eye: EyeDef,
    pub slides: Vec<SlideDef>,
    pub projectors: Vec<ProjectorDef>,
    pub surfaces: Vec<SurfaceDef>,
    pub projections: Vec<ProjectionDef>,
    pub illusions: Vec<IllusionDef>,
    pub reflections: Vec<ReflectionDef>,
}

/// `[output]`.
#[derive(Clone, Debug)]
pub struct Output {
    /// Where the glTF goes (`.glb` or `.gltf`).
    pub file: PathBuf,
    pub frames: u32,
    pub fps: f64,
    /// Largest texture error to aim for, in texels of the slide image.
    pub tolerance: f64,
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
}

impl Compress {
    /// The values `compress` takes, as a scene file writes them.
    pub const NAMES: [&'static str; 2] = ["none", "quantize"];

    /// The value for its name in [`Compress::NAMES`].
    pub fn from_name(name: &str) -> Option<Compress> {
        match name {
            "none" => Some(Compress::None),
            "quantize" => Some(Compress::Quantize),
            _ => None,
        }
    }
}

/// A number that may vary with time: a compiled expression in `t`, with the key it came from.
#[derive(Clone, Debug)]
pub struct Scalar {
    pub expr: Expr,
    pub key: String,
    pub line: usize,
}

/// Three [`Scalar`]s.
#[derive(Clone, Debug)]
pub struct Vector {
    pub xyz: [Scalar; 3],
    pub key: String,
    pub line: usize,
}

/// `[eye]`; `position` and `target` default to a view framing the whole scene.
#[derive(Clone, Debug)]
pub struct EyeDef {
    pub position: Option<Vector>,
    pub target: Option<Vector>,
    pub up: Vector,
    /// Vertical field of view, degrees.
    pub fov: Scalar,
    pub aspect: Scalar,
}

/// A `[[slide]]`.
#[derive(Clone, Debug)]
pub struct SlideDef {
    pub name: String,
    pub image: self::image::SlideImage,
    pub size: [Scalar; 2],
    pub center: Vector,
    pub normal: Option<Vector>,
    pub up: Vector,
    /// Degrees, counter-clockwise as the picture is seen.
    pub rotation: Scalar,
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
    pub name: String,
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
    pub translate: Vector,
    /// Euler angles in degrees (X, then Y, then Z).
    pub rotate: Vector,
    pub scale: Scalar,
}

/// What a `[[surface]]` is.
#[derive(Clone, Debug)]
pub enum SurfaceKind {
    /// `z = f(x, y, t)`; the expression takes `x, y, t`.
    Graph {
        z: Expr,
        x: [f64; 2],
        y: [f64; 2],
    },
    /// `(x, y, z)(u, v, t)`.
    Parametric {
        xyz: [Expr; 3],
        u: [f64; 2],
        v: [f64; 2],
    },
    Sphere {
        center: Vector,
        radius: Scalar,
    },
    Torus {
        center: Vector,
        axis: Vector,
        major: Scalar,
        minor: Scalar,
    },
    Plane {
        center: Vector,
        normal: Vector,
        size: [Scalar; 2],
    },
    Box {
        center: Vector,
        size: [Scalar; 3],
    },
    Quartic {
        cx: [Scalar; 4],
        cy: [Scalar; 4],
        d: Scalar,
        x: [f64; 2],
        y: [f64; 2],
    },
    /// Triangles loaded at check time (node transforms applied, Z up).
    Mesh {
        file: PathBuf,
        mesh: std::sync::Arc<TriangleMesh>,
    },
}

impl SurfaceKind {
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
    pub name: String,
    pub kind: SurfaceKind,
    pub resolution: [u32; 2],
    pub transform: Option<TransformDef>,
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
    pub projector: usize,
    pub surface: usize,
    pub method: ProjectionMethod,
    pub intersect: IntersectMethod,
    pub resolution: [u32; 2],
    pub shadows: bool,
    pub brightness: Scalar,
    pub line: usize,
}

/// `solver` of an illusion.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum P3pSolver {
    LambdaTwist,
    Quartic,
}

/// An `[[illusion]]`.
#[derive(Clone, Debug)]
pub struct IllusionDef {
    pub projection: usize,
    pub solver: P3pSolver,
    pub line: usize,
}

/// A `[[reflection]]`.
#[derive(Clone, Debug)]
pub struct ReflectionDef {
    pub mirror: usize,
    pub slide: usize,
    pub resolution: [u32; 2],
    pub reflectance: Scalar,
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
    pub fn constant(value: f64, key: &str) -> Scalar {
        Scalar {
            expr: Expr::constant(value),
            key: key.to_string(),
            line: 0,
        }
    }
}

impl Vector {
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
