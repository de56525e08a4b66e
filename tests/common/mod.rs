//! The harness every integration test shares, in the manner of ripgrep's `tests/util.rs`: the
//! built binary run in a folder ([`slidecast`], [`slidecast_in`], [`Dir::slidecast`]), temporary
//! folders that hold a test's scene files and outputs ([`Dir`]), the repository's sample scenes,
//! scene text parsed in place ([`parse`]), the scene tables that more than one test bakes
//! ([`scenes`]), the fixed-seed draws on the library's `SplitMix64` ([`draw`]) and the external
//! checkers, the Khronos glTF-Validator and Blender ([`tools`]).
//!
//! A test file starts with `mod common;` and uses what it needs; the rest of this module is then
//! dead code in that test crate, hence the `allow` below.
//!
//! ```ignore
//! let dir = common::Dir::new();
//! let scene = dir.write("scene.toml", common::scenes::small_sheet("0.5*sin(x)", "[8, 8]"));
//! let out = dir.slidecast(["bake".as_ref(), scene.as_os_str()]);
//! assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
//! ```
#![allow(dead_code)]

pub mod draw;
pub mod scenes;
pub mod tools;

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use slidecast::scene::{Scene, parse_scene};

/// The repository root (where Cargo.toml is; also the working directory Cargo runs tests in).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The sample scene `scenes/<name>` of the repository.
pub fn sample(name: &str) -> PathBuf {
    repo_root().join("scenes").join(name)
}

/// Every sample scene, `scenes/*.toml`, sorted by name.
pub fn sample_scenes() -> Vec<PathBuf> {
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(repo_root().join("scenes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    scenes
}

/// Scene text parsed as the file `test.toml` in the repository root (so that relative image and
/// mesh paths name the repository's files); panics with the error and the text when it is bad.
pub fn parse(text: &str) -> Scene {
    parse_scene(text, Path::new("test.toml"), Path::new("."))
        .unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// The `slidecast` binary Cargo built for the integration tests, not yet run.
pub fn command() -> Command {
    Command::new(env!("CARGO_BIN_EXE_slidecast"))
}

/// Runs `slidecast ARGS` in the tests' working directory (the repository root) and returns its
/// exit status and what it printed; panics only when the binary cannot be started.
pub fn slidecast<I, S>(args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    output(command().args(args))
}

/// Runs `slidecast ARGS` in the folder `cwd` (relative outputs such as `out/` land there).
pub fn slidecast_in<I, S>(cwd: &Path, args: I) -> Output
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    output(command().args(args).current_dir(cwd))
}

fn output(cmd: &mut Command) -> Output {
    cmd.output()
        .unwrap_or_else(|e| panic!("cannot run {cmd:?}: {e}"))
}

/// A temporary folder for one test's scene files and outputs, removed when dropped.
pub struct Dir(tempfile::TempDir);

impl Default for Dir {
    fn default() -> Self {
        Self::new()
    }
}

impl Dir {
    /// A fresh empty folder under the system's temporary directory.
    pub fn new() -> Dir {
        Dir(tempfile::tempdir().expect("a temporary folder"))
    }

    pub fn path(&self) -> &Path {
        self.0.path()
    }

    /// `name` inside the folder (not created).
    pub fn join(&self, name: impl AsRef<Path>) -> PathBuf {
        self.path().join(name)
    }

    /// Writes `contents` to `name` inside the folder, making the folders on the way, and returns
    /// the file's path.
    pub fn write(&self, name: impl AsRef<Path>, contents: impl AsRef<[u8]>) -> PathBuf {
        let path = self.join(name);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).unwrap();
        }
        std::fs::write(&path, contents).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        path
    }

    /// Runs `slidecast ARGS` in this folder.
    pub fn slidecast<I, S>(&self, args: I) -> Output
    where
        I: IntoIterator<Item = S>,
        S: AsRef<OsStr>,
    {
        slidecast_in(self.path(), args)
    }
}
