//! From [`raw`] to a checked [`Scene`]: required keys, types, ranges, references,
//! expressions, images and meshes. Every error names the file, the line and the key, and says what
//! was expected.
//!
//! `Ctx::scene` checks the tables in the order they may refer to each other (slides, projectors,
//! surfaces, then the bakes), one step per table: a table's rows are checked one by one by its
//! own function (`Ctx::rows`), and a named table's names are then checked unique and kept for the
//! references of later tables (`Names`). A new table is one more step there and its check
//! function in `tables`; a new surface kind is one entry in `surface`'s table of kinds and its
//! check function.
//!
//! - `values`: numbers, vectors, ranges, names, references and choices, each read from one key;
//! - `tables`: `[output]`, `[eye]` and every table but `[[surface]]` and `[[texture]]`;
//! - `texture`: `[[texture]]`, with a mesh surface's own asset (UVs, base colour);
//! - `surface`: `[[surface]]`, its table of kinds and one check function per kind.

mod quote;
mod surface;
mod tables;
mod texture;
pub use texture::TEXTURE_BYTES_PER_TEXEL;
pub use values::MAX_COORDINATE;
mod values;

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
        /// The scene file as given.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// TOML syntax, a value of the wrong type, or an unknown key.
    #[error(
        "{}:{}:{}: {}",
        path.display(),
        line,
        column,
        quote::clip(message, quote::MESSAGE_CHARS)
    )]
    Syntax {
        /// The scene file.
        path: PathBuf,
        /// 1-based line of the error.
        line: usize,
        /// 1-based column (characters) of the error.
        column: usize,
        /// The TOML parser's message, with the offending line quoted where it names no key.
        message: String,
    },
    /// A value that is not allowed: out of range, a bad reference, an expression that does not
    /// parse, a missing required key, an unreadable image or mesh.
    #[error("{}: {}", place(path, *line, key), quote::clip(message, quote::MESSAGE_CHARS))]
    Invalid {
        /// The scene file.
        path: PathBuf,
        /// 1-based line of the key.
        line: usize,
        /// The key, with its table and row (`surface[1].radius`).
        key: String,
        /// What is wrong and what was expected.
        message: String,
    },
    /// A time-varying value that is not allowed at some frame (non-finite, non-positive, ...).
    #[error(
        "{} at frame {} (t = {}): {}",
        place(path, *line, key),
        frame,
        t,
        quote::clip(message, quote::MESSAGE_CHARS)
    )]
    AtFrame {
        /// The scene file.
        path: PathBuf,
        /// 1-based line of the key.
        line: usize,
        /// The key, with its table and row.
        key: String,
        /// The frame at which the value is not allowed.
        frame: u32,
        /// That frame's time, seconds.
        t: f64,
        /// The value and what was expected.
        message: String,
    },
}

/// Where a value is: `file:line: `key``, or, for a key the file does not set (line 0, see
/// [`Scalar::constant`]), `file: `key` (not set in the file: its default value)`.
fn place(path: &Path, line: usize, key: &str) -> String {
    let key = quote::clip(key, quote::KEY_CHARS);
    if line == 0 {
        format!(
            "{}: `{key}` (not set in the file: its default value)",
            path.display()
        )
    } else {
        format!("{}:{line}: `{key}`", path.display())
    }
}

/// Resolutions above this per axis are refused (a 4096 x 4096 grid is 33 M triangles).
pub const MAX_RESOLUTION: u32 = 4096;
/// Frames above this are refused.
pub const MAX_FRAMES: u32 = 100_000;
/// `output.fps` below this is refused: with [`MAX_FRAMES`] frames the last key is then at most
/// 1e8 s, where float32 keys are 8 s apart, well below the frames' 1000 s.
pub const MIN_FPS: f64 = 1e-3;
/// `output.fps` above this is refused: frames 1e-5 s apart, 80 float32 steps at t = 1 s, the
/// clip's end at [`MAX_FRAMES`] frames; every frame then has a float32 key of its own.
pub const MAX_FPS: f64 = 1e5;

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
        // serde names the key only for unknown fields; quote the line so a wrong type is found
        // (a bounded part of it, around the column: a line may be 200 000 characters long).
        let source = text.lines().nth(line - 1).unwrap_or("");
        let message = e.message().trim();
        let message = if source.trim().is_empty() || message.contains('`') {
            message.to_string()
        } else {
            format!("{message}, in {}", quote::quoted(source, column - 1))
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

/// The file being checked: its text (for line numbers), its path (for messages) and the folder
/// relative paths in it start from.
struct Ctx<'a> {
    text: &'a str,
    path: &'a Path,
    base: &'a Path,
}

type R<T> = Result<T, SceneError>;

/// The variables of a time-varying number: `t` alone.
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

    // ---- the scene, table by table ----------------------------------------------------------

    fn scene(&self, raw: RawScene) -> R<Scene> {
        let output = self.output(raw.output.as_ref())?;
        let eye = self.eye(raw.eye.as_ref())?;
        let slides = self.rows(&raw.slide, |s, i| self.slide(s, i))?;
        let slide_names = self.names("slide", &raw.slide, slides.iter().map(|s| &s.name))?;
        let projectors = self.rows(&raw.projector, |p, i| self.projector(p, i, &slide_names))?;
        let projector_names = self.names(
            "projector",
            &raw.projector,
            projectors.iter().map(|p| &p.name),
        )?;
        let surfaces = self.rows(&raw.surface, |s, i| self.surface(s, i))?;
        let surface_names =
            self.names("surface", &raw.surface, surfaces.iter().map(|s| &s.name))?;
        let projections = self.rows(&raw.projection, |p, i| {
            self.projection(p, i, &projector_names, &surface_names, &surfaces)
        })?;
        let illusions = self.rows(&raw.illusion, |il, i| {
            self.illusion(il, i, projections.len())
        })?;
        let reflections = self.rows(&raw.reflection, |r, i| {
            self.reflection(r, i, &surface_names, &slide_names, &slides)
        })?;
        let textures = self.rows(&raw.texture, |t, i| {
            self.texture(t, i, &surface_names, &surfaces, &projections)
        })?;
        if projections.is_empty() && illusions.is_empty() && reflections.is_empty() {
            return Err(self.err(1, "projection", "the scene bakes nothing; expected at least one [[projection]], [[illusion]], [[reflection]] or [[texture]]"));
        }
        let scene = Scene {
            path: self.path.to_path_buf(),
            output,
            eye,
            slides,
            projectors,
            surfaces,
            projections,
            illusions,
            reflections,
            textures,
            image_files: raw
                .slide
                .iter()
                .filter_map(|s| s.get_ref().image.as_ref())
                .map(|p| self.base.join(p.get_ref()))
                .collect(),
        };
        // Two items written as one node are refused here, at load, before any work.
        scene.check_unique_nodes()?;
        Ok(scene)
    }

    /// Checks a table's rows in order with `check(row, index)`; the first error stops.
    fn rows<Raw, Def>(
        &self,
        rows: &[Spanned<Raw>],
        check: impl Fn(&Spanned<Raw>, usize) -> R<Def>,
    ) -> R<Vec<Def>> {
        rows.iter().enumerate().map(|(i, r)| check(r, i)).collect()
    }

    /// The names of a named table's checked rows (`names`, in row order), each with the line of
    /// its `name` key (or of its table header where the key is missing), refused when two rows
    /// share a name.
    fn names<'n, Raw: NamedRow>(
        &self,
        table: &'static str,
        rows: &[Spanned<Raw>],
        names: impl Iterator<Item = &'n String>,
    ) -> R<Names> {
        let rows = names
            .zip(rows)
            .map(|(name, row)| {
                let line = row
                    .get_ref()
                    .name_key()
                    .as_ref()
                    .map_or(self.line(row), |n| self.line(n));
                (name.clone(), line)
            })
            .collect();
        let names = Names { table, rows };
        self.unique(&names)?;
        Ok(names)
    }
}

/// The names of one named table's rows, each with the line it is written on: what references
/// from later tables are resolved against ([`Ctx::reference`]) and what their messages list.
struct Names {
    /// The table, as written in the file (`"slide"` for `[[slide]]`).
    table: &'static str,
    rows: Vec<(String, usize)>,
}

/// A table whose rows are named: where its `name` key is.
trait NamedRow {
    fn name_key(&self) -> &Option<Spanned<String>>;
}

impl NamedRow for RawSlide {
    fn name_key(&self) -> &Option<Spanned<String>> {
        &self.name
    }
}

impl NamedRow for RawProjector {
    fn name_key(&self) -> &Option<Spanned<String>> {
        &self.name
    }
}

impl NamedRow for RawSurface {
    fn name_key(&self) -> &Option<Spanned<String>> {
        &self.name
    }
}
