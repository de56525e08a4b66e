//! From [`raw`](super::raw) to a checked [`Scene`]: required keys, types, ranges, references,
//! expressions, images and meshes. Every error names the file, the line and the key, and says what
//! was expected.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::DVec3;
use toml::Spanned;

use super::image::{load_image, test_card};
use super::raw::*;
use super::*;
use crate::math::expr::Expr;
use crate::surface::mesh_io::load_mesh;

/// Why a scene cannot be baked. All variants are bad input (exit code 2).
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The scene file cannot be read.
    #[error("{path}: cannot read the scene file: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    /// TOML syntax, a value of the wrong type, or an unknown key.
    #[error("{path}:{line}:{column}: {message}")]
    Syntax {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    /// A value that is not allowed: out of range, a bad reference, an expression that does not
    /// parse, a missing required key, an unreadable image or mesh.
    #[error("{path}:{line}: `{key}`: {message}")]
    Invalid {
        path: PathBuf,
        line: usize,
        key: String,
        message: String,
    },
    /// A time-varying value that is not allowed at some frame (non-finite, non-positive, ...).
    #[error("{path}:{line}: `{key}` at frame {frame} (t = {t}): {message}")]
    AtFrame {
        path: PathBuf,
        line: usize,
        key: String,
        frame: u32,
        t: f64,
        message: String,
    },
}

/// Resolutions above this per axis are refused (a 4096 x 4096 grid is 33 M triangles).
pub const MAX_RESOLUTION: u32 = 4096;
/// Frames above this are refused.
pub const MAX_FRAMES: u32 = 100_000;

/// Reads and checks a scene file; relative paths in it are taken from its directory.
pub fn load_scene(path: &Path) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|source| SceneError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse_scene(&text, path, &base)
}

/// Checks scene text; `path` is used in messages and for the default output name, `base_dir`
/// for relative paths.
pub fn parse_scene(text: &str, path: &Path, base_dir: &Path) -> Result<Scene, SceneError> {
    let cx = Ctx {
        text,
        path,
        base: base_dir,
    };
    let raw: RawScene = toml::from_str(text).map_err(|e| {
        let (line, column) = e.span().map(|s| cx.line_col(s.start)).unwrap_or((1, 1));
        // serde names the key only for unknown fields; quote the line so a wrong type is found.
        let source = text.lines().nth(line - 1).unwrap_or("").trim();
        let message = e.message().trim();
        let message = if source.is_empty() || message.contains('`') {
            message.to_string()
        } else {
            format!("{message}, in `{source}`")
        };
        SceneError::Syntax {
            path: path.to_path_buf(),
            line,
            column,
            message,
        }
    })?;
    cx.scene(raw)
}

struct Ctx<'a> {
    text: &'a str,
    path: &'a Path,
    base: &'a Path,
}

type R<T> = Result<T, SceneError>;

const TIME: &[&str] = &["t"];

impl Ctx<'_> {
    fn line_col(&self, offset: usize) -> (usize, usize) {
        let before = &self.text[..offset.min(self.text.len())];
        let line = before.matches('\n').count() + 1;
        let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        (line, column)
    }

    fn line<T>(&self, s: &Spanned<T>) -> usize {
        self.line_col(s.span().start).0
    }

    fn err(&self, line: usize, key: &str, message: impl Into<String>) -> SceneError {
        SceneError::Invalid {
            path: self.path.to_path_buf(),
            line,
            key: key.to_string(),
            message: message.into(),
        }
    }

    fn require<'v, T>(
        &self,
        value: &'v Option<T>,
        table_line: usize,
        key: &str,
        what: &str,
    ) -> R<&'v T> {
        value
            .as_ref()
            .ok_or_else(|| self.err(table_line, key, format!("missing; expected {what}")))
    }

    // ---- numbers ------------------------------------------------------------------------

    fn expr(&self, n: &Num, key: &str, vars: &[&str]) -> R<Expr> {
        let line = self.line(n);
        match n.get_ref() {
            RawNumber::Int(i) => Ok(Expr::constant(*i as f64)),
            RawNumber::Float(f) if f.is_finite() => Ok(Expr::constant(*f)),
            RawNumber::Float(f) => Err(self.err(line, key, format!("{f} is not a finite number"))),
            RawNumber::Expr(src) => Expr::parse(src, vars).map_err(|e| {
                self.err(
                    line,
                    key,
                    format!(
                        "expression \"{src}\": at position {}: {}",
                        e.position, e.message
                    ),
                )
            }),
        }
    }

    fn scalar(&self, n: &Num, key: &str) -> R<Scalar> {
        Ok(Scalar {
            expr: self.expr(n, key, TIME)?,
            key: key.to_string(),
            line: self.line(n),
        })
    }

    fn scalar_or(&self, n: &Option<Num>, key: &str, default: f64) -> R<Scalar> {
        match n {
            Some(n) => self.scalar(n, key),
            None => Ok(Scalar::constant(default, key)),
        }
    }

    /// A number that must not vary with time.
    fn constant(&self, n: &Num, key: &str) -> R<f64> {
        let e = self.expr(n, key, TIME)?;
        if e.depends_on(0) {
            return Err(self.err(
                self.line(n),
                key,
                "must be a constant (it cannot depend on t)",
            ));
        }
        let v = e.eval(&[0.0]);
        if !v.is_finite() {
            return Err(self.err(
                self.line(n),
                key,
                format!("evaluates to {v}; expected a finite number"),
            ));
        }
        Ok(v)
    }

    fn positive_constant(&self, n: &Num, key: &str) -> R<f64> {
        let v = self.constant(n, key)?;
        if !(v > 0.0) {
            return Err(self.err(
                self.line(n),
                key,
                format!("is {v}; expected a positive number"),
            ));
        }
        Ok(v)
    }

    fn list<'v>(&self, l: &'v NumList, key: &str, len: usize, what: &str) -> R<&'v [Num]> {
        let items = l.get_ref();
        if items.len() != len {
            return Err(self.err(
                self.line(l),
                key,
                format!("has {} entries; expected {what}", items.len()),
            ));
        }
        Ok(items)
    }

    fn vector(&self, l: &NumList, key: &str) -> R<Vector> {
        let items = self.list(l, key, 3, "[x, y, z]")?;
        let xyz = [0, 1, 2].map(|i| self.scalar(&items[i], &format!("{key}[{i}]")));
        let [x, y, z] = xyz;
        Ok(Vector {
            xyz: [x?, y?, z?],
            key: key.to_string(),
            line: self.line(l),
        })
    }

    fn vector_or(&self, l: &Option<NumList>, key: &str, default: DVec3) -> R<Vector> {
        match l {
            Some(l) => self.vector(l, key),
            None => Ok(Vector::constant(default, key)),
        }
    }

    fn scalars<const N: usize>(&self, l: &NumList, key: &str, what: &str) -> R<[Scalar; N]> {
        let items = self.list(l, key, N, what)?;
        let mut out = Vec::with_capacity(N);
        for (i, n) in items.iter().enumerate() {
            out.push(self.scalar(n, &format!("{key}[{i}]"))?);
        }
        Ok(out.try_into().expect("length checked"))
    }

    /// `[min, max]`, constant, `min < max`.
    fn range(&self, l: &NumList, key: &str) -> R<[f64; 2]> {
        let items = self.list(l, key, 2, "[min, max]")?;
        let (a, b) = (
            self.constant(&items[0], key)?,
            self.constant(&items[1], key)?,
        );
        if !(a < b) {
            return Err(self.err(
                self.line(l),
                key,
                format!("[{a}, {b}] is empty; expected [min, max] with min < max"),
            ));
        }
        Ok([a, b])
    }

    fn resolution(&self, l: &Option<NumList>, key: &str) -> R<[u32; 2]> {
        let Some(l) = l else { return Ok([64, 64]) };
        let items = self.list(l, key, 2, "[nu, nv]")?;
        let mut out = [0u32; 2];
        for (i, n) in items.iter().enumerate() {
            let v = self.constant(n, key)?;
            if !(v >= 1.0 && v <= MAX_RESOLUTION as f64 && v.fract() == 0.0) {
                return Err(self.err(
                    self.line(l),
                    key,
                    format!(
                        "{v} is not allowed; expected whole numbers from 1 to {MAX_RESOLUTION}"
                    ),
                ));
            }
            out[i] = v as u32;
        }
        Ok(out)
    }

    fn name(
        &self,
        n: &Option<Spanned<String>>,
        table: &str,
        index: usize,
        table_line: usize,
    ) -> R<String> {
        let key = format!("{table}[{index}].name");
        let n = self.require(n, table_line, &key, "a name")?;
        if n.get_ref().trim().is_empty() {
            return Err(self.err(self.line(n), &key, "is empty; expected a name"));
        }
        Ok(n.get_ref().clone())
    }

    fn unique(&self, names: &[(String, usize)], table: &str) -> R<()> {
        let mut seen: HashMap<&str, usize> = HashMap::with_capacity(names.len());
        for (i, (n, line)) in names.iter().enumerate() {
            if let Some(first) = seen.insert(n, i) {
                return Err(self.err(*line, &format!("{table}[{i}].name"), format!("\"{n}\" is already the name of {table}[{first}]; names are unique within a table")));
            }
        }
        Ok(())
    }

    fn reference(
        &self,
        r: &Spanned<String>,
        key: &str,
        table: &str,
        names: &[(String, usize)],
    ) -> R<usize> {
        names
            .iter()
            .position(|(n, _)| n == r.get_ref())
            .ok_or_else(|| {
                let list: Vec<String> = names.iter().map(|(n, _)| format!("\"{n}\"")).collect();
                let there = if list.is_empty() {
                    format!("there is no [[{table}]]")
                } else {
                    format!("the {table} names are {}", list.join(", "))
                };
                self.err(
                    self.line(r),
                    key,
                    format!("no {table} is named \"{}\"; {there}", r.get_ref()),
                )
            })
    }

    fn choice<'v>(
        &self,
        s: &'v Option<Spanned<String>>,
        key: &str,
        allowed: &[&'v str],
    ) -> R<&'v str> {
        let Some(s) = s else { return Ok(allowed[0]) };
        allowed
            .iter()
            .find(|a| **a == s.get_ref())
            .copied()
            .ok_or_else(|| {
                self.err(
                    self.line(s),
                    key,
                    format!("\"{}\" is not one of {}", s.get_ref(), allowed.join(" | ")),
                )
            })
    }

    // ---- tables ---------------------------------------------------------------------------

    fn scene(&self, raw: RawScene) -> R<Scene> {
        let output = self.output(raw.output.as_ref())?;
        let eye = self.eye(raw.eye.as_ref())?;

        let mut slides = Vec::new();
        for (i, s) in raw.slide.iter().enumerate() {
            slides.push(self.slide(s, i)?);
        }
        let name_line = |n: &Option<Spanned<String>>, table_line: usize| {
            n.as_ref().map_or(table_line, |n| self.line(n))
        };
        let slide_names: Vec<(String, usize)> = slides
            .iter()
            .zip(&raw.slide)
            .map(|(s, r): (&SlideDef, _)| (s.name.clone(), name_line(&r.get_ref().name, s.line)))
            .collect();
        self.unique(&slide_names, "slide")?;

        let mut projectors = Vec::new();
        let mut projector_names = Vec::new();
        for (i, p) in raw.projector.iter().enumerate() {
            let line = self.line(p);
            let p = p.get_ref();
            let name = self.name(&p.name, "projector", i, line)?;
            let light = self.vector(
                self.require(
                    &p.light,
                    line,
                    &format!("projector[{i}].light"),
                    "the lamp position [x, y, z]",
                )?,
                &format!("projector[{i}].light"),
            )?;
            let slide_ref = self.require(
                &p.slide,
                line,
                &format!("projector[{i}].slide"),
                "the name of a [[slide]]",
            )?;
            let slide = self.reference(
                slide_ref,
                &format!("projector[{i}].slide"),
                "slide",
                &slide_names,
            )?;
            projector_names.push((name.clone(), name_line(&p.name, line)));
            projectors.push(ProjectorDef { name, light, slide });
        }
        self.unique(&projector_names, "projector")?;

        let mut surfaces = Vec::new();
        for (i, s) in raw.surface.iter().enumerate() {
            surfaces.push(self.surface(s, i)?);
        }
        let surface_names: Vec<(String, usize)> = surfaces
            .iter()
            .zip(&raw.surface)
            .map(|(s, r): (&SurfaceDef, _)| (s.name.clone(), name_line(&r.get_ref().name, s.line)))
            .collect();
        self.unique(&surface_names, "surface")?;

        let mut projections = Vec::new();
        for (i, p) in raw.projection.iter().enumerate() {
            projections.push(self.projection(p, i, &projector_names, &surface_names, &surfaces)?);
        }

        let mut illusions = Vec::new();
        for (i, il) in raw.illusion.iter().enumerate() {
            let line = self.line(il);
            let il = il.get_ref();
            let key = format!("illusion[{i}].projection");
            let p = self.require(&il.projection, line, &key, "the index of a [[projection]]")?;
            let index = *p.get_ref();
            if index < 0 || index as usize >= projections.len() {
                return Err(self.err(self.line(p), &key, format!("{index} is not a projection index; there are {} [[projection]] tables (0-based)", projections.len())));
            }
            let solver = match self.choice(
                &il.solver,
                &format!("illusion[{i}].solver"),
                &["auto", "lambda-twist", "quartic"],
            )? {
                "quartic" => P3pSolver::Quartic,
                _ => P3pSolver::LambdaTwist,
            };
            illusions.push(IllusionDef {
                projection: index as usize,
                solver,
                line,
            });
        }

        let mut reflections = Vec::new();
        for (i, r) in raw.reflection.iter().enumerate() {
            let line = self.line(r);
            let r = r.get_ref();
            let mkey = format!("reflection[{i}].mirror");
            let mirror = self.reference(
                self.require(&r.mirror, line, &mkey, "the name of a [[surface]]")?,
                &mkey,
                "surface",
                &surface_names,
            )?;
            let skey = format!("reflection[{i}].slide");
            let slide = self.reference(
                self.require(&r.slide, line, &skey, "the name of a [[slide]]")?,
                &skey,
                "slide",
                &slide_names,
            )?;
            if slides[slide].normal.is_none() {
                return Err(self.err(
                    slides[slide].line,
                    &format!("slide[{slide}].normal"),
                    "missing; a picture seen in a mirror needs the side it faces, [x, y, z]",
                ));
            }
            let resolution =
                self.resolution(&r.resolution, &format!("reflection[{i}].resolution"))?;
            let reflectance =
                self.scalar_or(&r.reflectance, &format!("reflection[{i}].reflectance"), 1.0)?;
            reflections.push(ReflectionDef {
                mirror,
                slide,
                resolution,
                reflectance,
                line,
            });
        }

        if projections.is_empty() && illusions.is_empty() && reflections.is_empty() {
            return Err(self.err(1, "projection", "the scene bakes nothing; expected at least one [[projection]], [[illusion]] or [[reflection]]"));
        }

        Ok(Scene {
            path: self.path.to_path_buf(),
            output,
            eye,
            slides,
            projectors,
            surfaces,
            projections,
            illusions,
            reflections,
        })
    }

    fn output(&self, o: Option<&Spanned<RawOutput>>) -> R<Output> {
        let empty = RawOutput::default();
        let raw = o.map_or(&empty, |o| o.get_ref());
        let file = match &raw.file {
            Some(f) => {
                let p = PathBuf::from(f.get_ref());
                match p.extension().and_then(|e| e.to_str()) {
                    Some("glb" | "gltf") => {}
                    _ => {
                        return Err(self.err(
                            self.line(f),
                            "output.file",
                            format!("\"{}\" does not end in .glb or .gltf", f.get_ref()),
                        ));
                    }
                }
                if p.is_absolute() {
                    p
                } else {
                    self.base.join(p)
                }
            }
            None => Scene::default_output(self.path),
        };
        let frames = match &raw.frames {
            Some(n) => {
                let v = self.constant(n, "output.frames")?;
                if !(v >= 1.0 && v <= MAX_FRAMES as f64 && v.fract() == 0.0) {
                    return Err(self.err(
                        self.line(n),
                        "output.frames",
                        format!("is {v}; expected a whole number from 1 to {MAX_FRAMES}"),
                    ));
                }
                v as u32
            }
            None => 1,
        };
        let fps = match &raw.fps {
            Some(n) => self.positive_constant(n, "output.fps")?,
            None => 24.0,
        };
        let tolerance = match &raw.tolerance {
            Some(n) => self.positive_constant(n, "output.tolerance")?,
            None => 0.5,
        };
        let surfaces = raw.surfaces.as_ref().map_or(true, |s| *s.get_ref());
        Ok(Output {
            file,
            frames,
            fps,
            tolerance,
            surfaces,
        })
    }

    fn eye(&self, e: Option<&Spanned<RawEye>>) -> R<EyeDef> {
        let empty = RawEye::default();
        let raw = e.map_or(&empty, |e| e.get_ref());
        let position = raw
            .position
            .as_ref()
            .map(|l| self.vector(l, "eye.position"))
            .transpose()?;
        let target = raw
            .target
            .as_ref()
            .map(|l| self.vector(l, "eye.target"))
            .transpose()?;
        let up = self.vector_or(&raw.up, "eye.up", DVec3::Z)?;
        let fov = self.scalar_or(&raw.fov, "eye.fov", 40.0)?;
        let aspect = self.scalar_or(&raw.aspect, "eye.aspect", 1.5)?;
        Ok(EyeDef {
            position,
            target,
            up,
            fov,
            aspect,
        })
    }

    fn slide(&self, s: &Spanned<RawSlide>, i: usize) -> R<SlideDef> {
        let line = self.line(s);
        let s = s.get_ref();
        let name = self.name(&s.name, "slide", i, line)?;
        let image = match &s.image {
            Some(p) => {
                let path = self.base.join(p.get_ref());
                load_image(&path).map_err(|e| {
                    self.err(self.line(p), &format!("slide[{i}].image"), e.to_string())
                })?
            }
            None => test_card(1024, 768),
        };
        let size_key = format!("slide[{i}].size");
        let size = self.scalars::<2>(
            self.require(&s.size, line, &size_key, "the frame size [width, height]")?,
            &size_key,
            "[width, height]",
        )?;
        let center_key = format!("slide[{i}].center");
        let center = self.vector(
            self.require(&s.center, line, &center_key, "the frame centre [x, y, z]")?,
            &center_key,
        )?;
        let normal = s
            .normal
            .as_ref()
            .map(|l| self.vector(l, &format!("slide[{i}].normal")))
            .transpose()?;
        let up = self.vector_or(&s.up, &format!("slide[{i}].up"), DVec3::Z)?;
        let rotation = self.scalar_or(&s.rotation, &format!("slide[{i}].rotation"), 0.0)?;
        Ok(SlideDef {
            name,
            image,
            size,
            center,
            normal,
            up,
            rotation,
            line,
        })
    }

    fn surface(&self, s: &Spanned<RawSurface>, i: usize) -> R<SurfaceDef> {
        let line = self.line(s);
        let s = s.get_ref();
        let name = self.name(&s.name, "surface", i, line)?;
        let k = |key: &str| format!("surface[{i}].{key}");
        let kind_raw = self.require(
            &s.kind,
            line,
            &k("kind"),
            "graph | parametric | sphere | torus | plane | box | quartic | mesh",
        )?;
        let kind_name = kind_raw.get_ref().as_str();

        // Keys present, with their lines, to reject the ones the kind does not take.
        let present: Vec<(&str, Option<usize>)> = vec![
            ("x", s.x.as_ref().map(|v| self.line(v))),
            ("y", s.y.as_ref().map(|v| self.line(v))),
            ("z", s.z.as_ref().map(|v| self.line(v))),
            ("u", s.u.as_ref().map(|v| self.line(v))),
            ("v", s.v.as_ref().map(|v| self.line(v))),
            ("center", s.center.as_ref().map(|v| self.line(v))),
            ("radius", s.radius.as_ref().map(|v| self.line(v))),
            ("axis", s.axis.as_ref().map(|v| self.line(v))),
            ("major", s.major.as_ref().map(|v| self.line(v))),
            ("minor", s.minor.as_ref().map(|v| self.line(v))),
            ("normal", s.normal.as_ref().map(|v| self.line(v))),
            ("size", s.size.as_ref().map(|v| self.line(v))),
            ("cx", s.cx.as_ref().map(|v| self.line(v))),
            ("cy", s.cy.as_ref().map(|v| self.line(v))),
            ("d", s.d.as_ref().map(|v| self.line(v))),
            ("file", s.file.as_ref().map(|v| self.line(v))),
        ];
        let takes: &[&str] = match kind_name {
            "graph" => &["z", "x", "y"],
            "parametric" => &["x", "y", "z", "u", "v"],
            "sphere" => &["center", "radius"],
            "torus" => &["center", "axis", "major", "minor"],
            "plane" => &["center", "normal", "size"],
            "box" => &["center", "size"],
            "quartic" => &["cx", "cy", "d", "x", "y"],
            "mesh" => &["file"],
            other => {
                return Err(self.err(self.line(kind_raw), &k("kind"), format!("\"{other}\" is not a surface kind; expected graph | parametric | sphere | torus | plane | box | quartic | mesh")));
            }
        };
        for (key, at) in &present {
            if let Some(at) = at {
                if !takes.contains(key) {
                    return Err(self.err(
                        *at,
                        &k(key),
                        format!(
                            "is not a key of kind \"{kind_name}\" (it takes {})",
                            takes.join(", ")
                        ),
                    ));
                }
            }
        }

        let req = |v: &Option<NumList>, key: &str, what: &str| -> R<NumList> {
            self.require(v, line, &k(key), what).cloned()
        };
        let kind = match kind_name {
            "graph" => {
                let z = self.expr_value(
                    self.require(&s.z, line, &k("z"), "the height, an expression in x, y, t")?,
                    &k("z"),
                    &["x", "y", "t"],
                )?;
                let x =
                    self.range_value(self.require(&s.x, line, &k("x"), "[min, max]")?, &k("x"))?;
                let y =
                    self.range_value(self.require(&s.y, line, &k("y"), "[min, max]")?, &k("y"))?;
                SurfaceKind::Graph { z, x, y }
            }
            "parametric" => {
                let uvt = &["u", "v", "t"];
                let x = self.expr_value(
                    self.require(&s.x, line, &k("x"), "an expression in u, v, t")?,
                    &k("x"),
                    uvt,
                )?;
                let y = self.expr_value(
                    self.require(&s.y, line, &k("y"), "an expression in u, v, t")?,
                    &k("y"),
                    uvt,
                )?;
                let z = self.expr_value(
                    self.require(&s.z, line, &k("z"), "an expression in u, v, t")?,
                    &k("z"),
                    uvt,
                )?;
                let u = self.range(&req(&s.u, "u", "[min, max]")?, &k("u"))?;
                let v = self.range(&req(&s.v, "v", "[min, max]")?, &k("v"))?;
                SurfaceKind::Parametric {
                    xyz: [x, y, z],
                    u,
                    v,
                }
            }
            "sphere" => SurfaceKind::Sphere {
                center: self.vector(&req(&s.center, "center", "[x, y, z]")?, &k("center"))?,
                radius: self.scalar(
                    self.require(&s.radius, line, &k("radius"), "a positive number")?,
                    &k("radius"),
                )?,
            },
            "torus" => SurfaceKind::Torus {
                center: self.vector(&req(&s.center, "center", "[x, y, z]")?, &k("center"))?,
                axis: self.vector_or(&s.axis, &k("axis"), DVec3::Z)?,
                major: self.scalar(
                    self.require(
                        &s.major,
                        line,
                        &k("major"),
                        "the radius of the tube's centre circle",
                    )?,
                    &k("major"),
                )?,
                minor: self.scalar(
                    self.require(&s.minor, line, &k("minor"), "the tube radius")?,
                    &k("minor"),
                )?,
            },
            "plane" => SurfaceKind::Plane {
                center: self.vector(&req(&s.center, "center", "[x, y, z]")?, &k("center"))?,
                normal: self.vector(&req(&s.normal, "normal", "[x, y, z]")?, &k("normal"))?,
                size: self.scalars::<2>(
                    &req(&s.size, "size", "[width, height]")?,
                    &k("size"),
                    "[width, height]",
                )?,
            },
            "box" => SurfaceKind::Box {
                center: self.vector(&req(&s.center, "center", "[x, y, z]")?, &k("center"))?,
                size: self.scalars::<3>(
                    &req(&s.size, "size", "[width, depth, height]")?,
                    &k("size"),
                    "[width, depth, height]",
                )?,
            },
            "quartic" => SurfaceKind::Quartic {
                cx: self.scalars::<4>(
                    &req(&s.cx, "cx", "[c4, c3, c2, c1]")?,
                    &k("cx"),
                    "[c4, c3, c2, c1]",
                )?,
                cy: self.scalars::<4>(
                    &req(&s.cy, "cy", "[c4, c3, c2, c1]")?,
                    &k("cy"),
                    "[c4, c3, c2, c1]",
                )?,
                d: self.scalar_or(&s.d, &k("d"), 0.0)?,
                x: self.range_value(self.require(&s.x, line, &k("x"), "[min, max]")?, &k("x"))?,
                y: self.range_value(self.require(&s.y, line, &k("y"), "[min, max]")?, &k("y"))?,
            },
            "mesh" => {
                let f = self.require(
                    &s.file,
                    line,
                    &k("file"),
                    "a mesh file (.obj, .gltf or .glb)",
                )?;
                let path = self.base.join(f.get_ref());
                let mesh = load_mesh(&path)
                    .map_err(|e| self.err(self.line(f), &k("file"), e.to_string()))?;
                SurfaceKind::Mesh {
                    file: path,
                    mesh: Arc::new(mesh),
                }
            }
            _ => unreachable!("kind checked above"),
        };
        let resolution = self.resolution(&s.resolution, &k("resolution"))?;
        let transform = match &s.transform {
            Some(t) => {
                let t = t.get_ref();
                let scale = self.scalar_or(&t.scale, &k("transform.scale"), 1.0)?;
                Some(TransformDef {
                    translate: self.vector_or(
                        &t.translate,
                        &k("transform.translate"),
                        DVec3::ZERO,
                    )?,
                    rotate: self.vector_or(&t.rotate, &k("transform.rotate"), DVec3::ZERO)?,
                    scale,
                })
            }
            None => None,
        };
        Ok(SurfaceDef {
            name,
            kind,
            resolution,
            transform,
            line,
        })
    }

    /// An expression key that holds a string (or a plain number).
    fn expr_value(&self, v: &Spanned<toml::Value>, key: &str, vars: &[&str]) -> R<Expr> {
        let line = self.line(v);
        match v.get_ref() {
            toml::Value::String(src) => Expr::parse(src, vars).map_err(|e| {
                self.err(
                    line,
                    key,
                    format!(
                        "expression \"{src}\": at position {}: {}",
                        e.position, e.message
                    ),
                )
            }),
            toml::Value::Integer(i) => Ok(Expr::constant(*i as f64)),
            toml::Value::Float(f) if f.is_finite() => Ok(Expr::constant(*f)),
            other => Err(self.err(
                line,
                key,
                format!(
                    "is {}; expected an expression in {}",
                    other.type_str(),
                    vars.join(", ")
                ),
            )),
        }
    }

    /// A `[min, max]` key held as a TOML value (graph and quartic domains).
    fn range_value(&self, v: &Spanned<toml::Value>, key: &str) -> R<[f64; 2]> {
        let line = self.line(v);
        let items = match v.get_ref() {
            toml::Value::Array(a) if a.len() == 2 => a,
            other => {
                return Err(self.err(
                    line,
                    key,
                    format!("is {}; expected [min, max]", other.type_str()),
                ));
            }
        };
        let mut out = [0.0; 2];
        for (i, item) in items.iter().enumerate() {
            out[i] = match item {
                toml::Value::Integer(n) => *n as f64,
                toml::Value::Float(f) if f.is_finite() => *f,
                toml::Value::String(src) => {
                    let e = Expr::parse(src, TIME).map_err(|e| {
                        self.err(
                            line,
                            key,
                            format!(
                                "expression \"{src}\": at position {}: {}",
                                e.position, e.message
                            ),
                        )
                    })?;
                    if e.depends_on(0) {
                        return Err(self.err(
                            line,
                            key,
                            "must be constant (a domain cannot depend on t)",
                        ));
                    }
                    e.eval(&[0.0])
                }
                other => {
                    return Err(self.err(
                        line,
                        key,
                        format!("holds {}; expected numbers [min, max]", other.type_str()),
                    ));
                }
            };
        }
        if !(out[0] < out[1]) || !out[0].is_finite() || !out[1].is_finite() {
            return Err(self.err(
                line,
                key,
                format!(
                    "[{}, {}] is empty; expected [min, max] with min < max",
                    out[0], out[1]
                ),
            ));
        }
        Ok(out)
    }

    fn projection(
        &self,
        p: &Spanned<RawProjection>,
        i: usize,
        projectors: &[(String, usize)],
        surfaces: &[(String, usize)],
        defs: &[SurfaceDef],
    ) -> R<ProjectionDef> {
        let line = self.line(p);
        let p = p.get_ref();
        let k = |key: &str| format!("projection[{i}].{key}");
        let projector = self.reference(
            self.require(
                &p.projector,
                line,
                &k("projector"),
                "the name of a [[projector]]",
            )?,
            &k("projector"),
            "projector",
            projectors,
        )?;
        let surface = self.reference(
            self.require(&p.surface, line, &k("surface"), "the name of a [[surface]]")?,
            &k("surface"),
            "surface",
            surfaces,
        )?;
        let kind = &defs[surface].kind;
        let method = match self.choice(&p.method, &k("method"), &["auto", "slide", "surface"])? {
            "slide" => ProjectionMethod::Slide,
            "surface" => ProjectionMethod::Surface,
            _ if matches!(kind, SurfaceKind::Mesh { .. }) => ProjectionMethod::Surface,
            _ => ProjectionMethod::Slide,
        };
        let choice = self.choice(
            &p.intersect,
            &k("intersect"),
            &["auto", "exact", "robust", "newton", "march"],
        )?;
        let at = p.intersect.as_ref().map_or(line, |s| self.line(s));
        let intersect = match choice {
            "exact" if !kind.has_exact() => {
                return Err(self.err(at, &k("intersect"), format!("\"exact\" needs a surface of degree <= 4 (quartic, sphere, torus, plane, box) or a mesh; \"{}\" is a {}; use \"robust\"", defs[surface].name, kind.name())));
            }
            "newton" | "march" if !kind.has_implicit() => {
                return Err(self.err(at, &k("intersect"), format!("\"{choice}\" needs a surface with an implicit equation; \"{}\" is a {}; use \"robust\"", defs[surface].name, kind.name())));
            }
            "exact" => IntersectMethod::Exact,
            "robust" => IntersectMethod::Robust,
            "newton" => IntersectMethod::Newton,
            "march" => IntersectMethod::March,
            _ if kind.has_exact() => IntersectMethod::Exact,
            _ => IntersectMethod::Robust,
        };
        let resolution = self.resolution(&p.resolution, &k("resolution"))?;
        let shadows = p.shadows.as_ref().map_or(true, |s| *s.get_ref());
        let brightness = self.scalar_or(&p.brightness, &k("brightness"), 0.6)?;
        Ok(ProjectionDef {
            projector,
            surface,
            method,
            intersect,
            resolution,
            shadows,
            brightness,
            line,
        })
    }
}
