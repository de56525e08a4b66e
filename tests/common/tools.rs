//! The external checks of the end-to-end tests: the Khronos glTF-Validator run by node, and
//! Blender's glTF importer run headless; and the policy for when they are missing.
//!
//! A test that needs a tool starts with
//!
//! ```ignore
//! let Some(validator) = common::tools::require_validator() else { return };
//! ```
//!
//! `require_*` returns the tool when it is there. When it is not, it prints
//! `skipped: <tool> not found (...)` and returns `None`, so the test passes without checking,
//! unless the environment says `CI=true`: then a missing tool is a failure (`.ci/run` installs
//! them all).
//!
//! Where the tools are looked for:
//! - glTF-Validator: the npm package `gltf-validator` in `$SLIDECAST_VALIDATOR_DIR/node_modules`
//!   (default `<repo>/.tools/node_modules`, as `npm install --prefix .tools gltf-validator` makes
//!   it), run by `$SLIDECAST_NODE` or `node` on the PATH through `tests/validate.js`.
//! - Blender: `$SLIDECAST_BLENDER` or `blender` on the PATH, running `tests/blender_report.py`.
//! - three.js: the npm package `three` in `$SLIDECAST_THREE_DIR/node_modules` (default the
//!   validator's folder, `<repo>/.tools`), loaded in headless Chromium (`$SLIDECAST_CHROMIUM`, or
//!   `chromium` / `chromium-browser` on the PATH) by `tests/threejs.js` with node.
//!
//! Each tool run is killed after `$SLIDECAST_TOOL_TIMEOUT_S` seconds (default 300).

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde::Deserialize;

use super::repo_root;

/// Default limit for one run of an external tool, seconds.
const DEFAULT_TOOL_TIMEOUT_S: u64 = 300;

/// The line prefix `tests/blender_report.py` prints its JSON after.
const BLENDER_REPORT_MARK: &str = "SLIDECAST_BLENDER_REPORT ";

/// True when the environment says this is CI (`CI=true`, as GitHub Actions and .ci/run set it;
/// `1` is accepted too): missing tools are then failures, not skips.
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| v.eq_ignore_ascii_case("true") || v == "1")
}

/// `$env_var` if set (it must name an existing file), else the first of `names` on the PATH.
fn find_program(env_var: &str, names: &[&str]) -> Option<PathBuf> {
    if let Some(p) = std::env::var_os(env_var).filter(|p| !p.is_empty()) {
        let p = PathBuf::from(p);
        return p.is_file().then_some(p);
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in names {
            let candidate = dir.join(name);
            if candidate.is_file() {
                return Some(candidate);
            }
        }
    }
    None
}

fn tool_timeout() -> Duration {
    let s = std::env::var("SLIDECAST_TOOL_TIMEOUT_S")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(DEFAULT_TOOL_TIMEOUT_S);
    Duration::from_secs(s)
}

/// What a finished tool run gave.
pub struct RunOutput {
    pub status: std::process::ExitStatus,
    pub stdout: String,
    pub stderr: String,
}

/// Runs `cmd` with piped output (read on threads so a chatty tool cannot block), killing it after
/// [`tool_timeout`].
fn run(mut cmd: Command) -> Result<RunOutput, String> {
    let shown = format!("{cmd:?}");
    cmd.stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd
        .spawn()
        .map_err(|e| format!("cannot start {shown}: {e}"))?;
    let mut out = child.stdout.take().expect("piped stdout");
    let mut err = child.stderr.take().expect("piped stderr");
    let t_out = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = out.read_to_end(&mut s);
        s
    });
    let t_err = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = err.read_to_end(&mut s);
        s
    });
    let limit = tool_timeout();
    let start = Instant::now();
    let status = loop {
        match child.try_wait() {
            Ok(Some(status)) => break status,
            Ok(None) if start.elapsed() > limit => {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!(
                    "{shown} ran longer than {} s and was killed",
                    limit.as_secs()
                ));
            }
            Ok(None) => std::thread::sleep(Duration::from_millis(20)),
            Err(e) => return Err(format!("waiting for {shown}: {e}")),
        }
    };
    let stdout = String::from_utf8_lossy(&t_out.join().unwrap_or_default()).into_owned();
    let stderr = String::from_utf8_lossy(&t_err.join().unwrap_or_default()).into_owned();
    Ok(RunOutput {
        status,
        stdout,
        stderr,
    })
}

/// The last `n` characters of `s`, for failure messages.
fn tail(s: &str, n: usize) -> &str {
    let start = s.char_indices().rev().nth(n).map_or(0, |(i, _)| i);
    &s[start..]
}

/// `found`, or (when `None`) a skip message and `None`, or a panic under `CI=true`.
fn required<T>(found: Option<T>, tool: &str, hint: &str) -> Option<T> {
    if found.is_none() {
        if in_ci() {
            panic!("{tool} is required in CI (CI=true) but was not found: {hint}");
        }
        println!("skipped: {tool} not found ({hint})");
    }
    found
}

// ---------------------------------------------------------------------------------------------
// glTF-Validator

/// The Khronos glTF-Validator, run through node and `tests/validate.js`.
#[derive(Clone, Debug)]
pub struct Validator {
    pub node: PathBuf,
    /// The `node_modules` folder holding `gltf-validator`.
    pub modules: PathBuf,
    pub script: PathBuf,
}

/// One message of the validator.
#[derive(Clone, Debug, Deserialize)]
pub struct ValidatorMessage {
    pub code: String,
    /// 0 error, 1 warning, 2 info, 3 hint.
    pub severity: u8,
    pub pointer: Option<String>,
    pub message: String,
}

/// The validator's verdict on one file.
#[derive(Clone, Debug, Deserialize)]
pub struct ValidatorReport {
    pub errors: u64,
    pub warnings: u64,
    pub infos: u64,
    #[serde(default)]
    pub hints: u64,
    pub messages: Vec<ValidatorMessage>,
}

impl ValidatorReport {
    /// The messages of one severity (0 error, 1 warning, 2 info, 3 hint), as
    /// `"CODE at POINTER: message"`.
    pub fn lines(&self, severity: u8) -> Vec<String> {
        self.messages
            .iter()
            .filter(|m| m.severity == severity)
            .map(|m| {
                format!(
                    "{} at {}: {}",
                    m.code,
                    m.pointer.as_deref().unwrap_or("-"),
                    m.message
                )
            })
            .collect()
    }

    /// Panics, listing them, unless there are 0 errors and 0 warnings.
    pub fn assert_clean(&self, what: &str) {
        assert!(
            self.errors == 0 && self.warnings == 0,
            "{what}: glTF-Validator found {} errors, {} warnings:\n{}",
            self.errors,
            self.warnings,
            [self.lines(0), self.lines(1)].concat().join("\n")
        );
    }
}

/// The validator, if node and the `gltf-validator` package are both there (see the module doc).
pub fn validator() -> Option<Validator> {
    let node = find_program("SLIDECAST_NODE", &["node", "nodejs"])?;
    let dir = std::env::var_os("SLIDECAST_VALIDATOR_DIR")
        .filter(|d| !d.is_empty())
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join(".tools"));
    let modules = dir.join("node_modules");
    if !modules
        .join("gltf-validator")
        .join("package.json")
        .is_file()
    {
        return None;
    }
    Some(Validator {
        node,
        modules,
        script: repo_root().join("tests").join("validate.js"),
    })
}

/// [`validator`], or (when missing) a skip message and `None`, or a panic under `CI=true`.
pub fn require_validator() -> Option<Validator> {
    required(
        validator(),
        "glTF-Validator",
        "needs node and `npm install --prefix .tools gltf-validator@2.0.0-dev.3.10`, or SLIDECAST_VALIDATOR_DIR",
    )
}

impl Validator {
    /// Validates one `.glb` / `.gltf` (with its resources); `Err` when the validator could not run.
    pub fn try_validate(&self, path: &Path) -> Result<ValidatorReport, String> {
        let mut cmd = Command::new(&self.node);
        cmd.arg(&self.script).arg(&self.modules).arg(path);
        let out = run(cmd)?;
        if !out.status.success() {
            return Err(format!(
                "validate.js failed ({}) on {}:\n{}\n{}",
                out.status,
                path.display(),
                tail(&out.stdout, 2000),
                tail(&out.stderr, 4000)
            ));
        }
        let line = out
            .stdout
            .lines()
            .rev()
            .find(|l| l.starts_with('{'))
            .unwrap_or("");
        serde_json::from_str(line).map_err(|e| {
            format!(
                "unreadable validator report ({e}): {}",
                tail(&out.stdout, 2000)
            )
        })
    }

    /// Validates one file; panics when the validator could not run.
    pub fn validate(&self, path: &Path) -> ValidatorReport {
        self.try_validate(path).unwrap_or_else(|e| panic!("{e}"))
    }
}

// ---------------------------------------------------------------------------------------------
// Blender

/// Blender, run headless with `tests/blender_report.py`.
#[derive(Clone, Debug)]
pub struct Blender {
    pub program: PathBuf,
    pub script: PathBuf,
}

/// Per-frame samples of an animated object, at every whole frame of the scene's animated range.
#[derive(Clone, Debug, Default, Deserialize)]
pub struct BlenderSamples {
    pub frames: Vec<i64>,
    /// World scale (x component) per frame: 0 = hidden by a visibility key.
    pub scale_x: Vec<f64>,
    /// World location per frame.
    pub location: Vec<[f64; 3]>,
    /// World direction of the local -Z per frame (a camera's or spot light's view direction).
    pub forward: Vec<[f64; 3]>,
    /// Values of the shape keys but the basis, per frame (empty for objects without any).
    pub shape_key_values: Vec<Vec<f64>>,
}

/// One Blender object after the import.
#[derive(Clone, Debug, Deserialize)]
pub struct BlenderObject {
    pub name: String,
    /// `MESH`, `CAMERA`, `LIGHT`, `EMPTY`, ...
    #[serde(rename = "type")]
    pub kind: String,
    /// World location (Blender is Z up, like slidecast).
    pub location: [f64; 3],
    pub scale: [f64; 3],
    /// World direction of the local -Z (where a camera or spot light points), at the frame
    /// current after the import.
    pub forward: [f64; 3],
    pub vertices: usize,
    pub faces: usize,
    pub uv_layers: Vec<String>,
    pub color_attributes: Vec<String>,
    /// Shape keys including the basis (0 when there are none).
    pub shape_keys: usize,
    pub shape_key_names: Vec<String>,
    pub materials: Vec<String>,
    pub action: Option<String>,
    /// The object action's frame range (transform animation).
    pub action_frames: Option<[f64; 2]>,
    pub shape_key_action: Option<String>,
    /// The shape-key action's frame range (morph weight animation).
    pub shape_key_action_frames: Option<[f64; 2]>,
    pub camera_angle_y_deg: Option<f64>,
    /// `SPOT`, `POINT`, `SUN`, ...
    pub light_type: Option<String>,
    /// Present for animated objects when the sample count stays below the script's cap.
    pub samples: Option<BlenderSamples>,
}

/// An image Blender loaded.
#[derive(Clone, Debug, Deserialize)]
pub struct BlenderImage {
    pub name: String,
    pub size: [u32; 2],
    pub packed: bool,
}

/// An action Blender made.
#[derive(Clone, Debug, Deserialize)]
pub struct BlenderAction {
    pub name: String,
    pub frames: [f64; 2],
    pub fcurves: usize,
}

/// What Blender's glTF importer made of a file.
#[derive(Clone, Debug, Deserialize)]
pub struct BlenderReport {
    /// The scene's frame rate (the importer maps key time t to frame t * fps).
    pub fps: f64,
    pub objects: Vec<BlenderObject>,
    pub images: Vec<BlenderImage>,
    pub actions: Vec<BlenderAction>,
}

impl BlenderReport {
    /// The object named `name`; panics listing the names there are.
    pub fn object(&self, name: &str) -> &BlenderObject {
        self.objects
            .iter()
            .find(|o| o.name == name)
            .unwrap_or_else(|| {
                let names: Vec<&str> = self.objects.iter().map(|o| o.name.as_str()).collect();
                panic!("Blender has no object {name:?}; it has {names:?}")
            })
    }
}

/// Blender, if found (see the module doc).
pub fn blender() -> Option<Blender> {
    let program = find_program("SLIDECAST_BLENDER", &["blender"])?;
    Some(Blender {
        program,
        script: repo_root().join("tests").join("blender_report.py"),
    })
}

/// [`blender`], or (when missing) a skip message and `None`, or a panic under `CI=true`.
pub fn require_blender() -> Option<Blender> {
    required(
        blender(),
        "blender",
        "needs `apt-get install -y blender python3-numpy`, or SLIDECAST_BLENDER",
    )
}

impl Blender {
    /// Imports `path` into an empty scene; `Err` with Blender's output when that fails.
    pub fn try_import_report(&self, path: &Path) -> Result<BlenderReport, String> {
        let mut cmd = Command::new(&self.program);
        cmd.args(["-b", "--factory-startup", "--python"])
            .arg(&self.script)
            .arg("--")
            .arg(path);
        let out = run(cmd)?;
        let line = out
            .stdout
            .lines()
            .find_map(|l| l.strip_prefix(BLENDER_REPORT_MARK));
        match line {
            Some(json) if out.status.success() => serde_json::from_str(json)
                .map_err(|e| format!("unreadable Blender report ({e}): {}", tail(json, 2000))),
            _ => Err(format!(
                "Blender could not import {} ({}):\n{}\n{}",
                path.display(),
                out.status,
                tail(&out.stdout, 4000),
                tail(&out.stderr, 4000)
            )),
        }
    }

    /// Runs `blender -b --factory-startup --python SCRIPT -- ARGS` with the extra environment
    /// `env`, and returns the JSON after the first line starting with `mark`; `Err` with
    /// Blender's output when there is none or Blender failed.
    pub fn run_script(
        &self,
        script: &Path,
        args: &[&std::ffi::OsStr],
        env: &[(&str, &std::ffi::OsStr)],
        mark: &str,
    ) -> Result<serde_json::Value, String> {
        let mut cmd = Command::new(&self.program);
        cmd.args(["-b", "--factory-startup", "--python"])
            .arg(script)
            .arg("--")
            .args(args);
        for (k, v) in env {
            cmd.env(k, v);
        }
        let out = run(cmd)?;
        let line = out.stdout.lines().find_map(|l| l.strip_prefix(mark));
        match line {
            Some(json) if out.status.success() => serde_json::from_str(json)
                .map_err(|e| format!("unreadable report ({e}): {}", tail(json, 2000))),
            _ => Err(format!(
                "{} failed ({}):\n{}\n{}",
                script.display(),
                out.status,
                tail(&out.stdout, 4000),
                tail(&out.stderr, 4000)
            )),
        }
    }

    /// Imports `path`; panics with Blender's output when that fails.
    pub fn import_report(&self, path: &Path) -> BlenderReport {
        self.try_import_report(path)
            .unwrap_or_else(|e| panic!("{e}"))
    }
}

// ---------------------------------------------------------------------------------------------
// three.js in headless Chromium

/// three.js's GLTFLoader and AnimationMixer in headless Chromium, driven by `tests/threejs.js`.
#[derive(Clone, Debug)]
pub struct ThreeJs {
    pub node: PathBuf,
    /// The `node_modules` folder holding `three`.
    pub modules: PathBuf,
    pub chromium: PathBuf,
    pub script: PathBuf,
}

/// One file for [`ThreeJs::probe`]: its path, and the frames to seek to (`i / fps`, `i < frames`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct ThreeJsFile {
    pub path: PathBuf,
    pub fps: f64,
    pub frames: usize,
}

/// A node three.js made (see `tests/threejs_probe.js`).
#[derive(Clone, Debug, Deserialize)]
pub struct ThreeJsNode {
    /// three.js's own name (sanitized: no `:`, `/`, `.`, `[`, `]`; made unique).
    pub name: String,
    /// `userData.name`: the glTF node's name.
    pub slidecast: String,
    #[serde(rename = "type")]
    pub kind: String,
    /// `getObjectByName(slidecast name)` returns this node.
    pub by_name: bool,
    /// The README's `objectBySlidecastName` returns this node.
    pub by_slidecast_name: bool,
    pub morph_targets: usize,
}

/// An animation track and the node it animates.
#[derive(Clone, Debug, Deserialize)]
pub struct ThreeJsTrack {
    pub track: String,
    pub property: String,
    /// The slidecast name of the animated node.
    pub node: String,
}

/// A morph mesh at one seek: which target has the largest weight, and how far the morphed
/// vertices are from that target's.
#[derive(Clone, Debug, Deserialize)]
pub struct ThreeJsMorph {
    pub target: usize,
    pub weight: f64,
    /// Largest distance of a morphed vertex coordinate from that target's.
    pub error: f64,
    /// Largest distance between that target's vertex coordinates and its neighbour's.
    pub step: f64,
}

/// The scene at one seek (`mixer.setTime(i / fps)`).
#[derive(Clone, Debug, Deserialize)]
pub struct ThreeJsFrame {
    /// Slidecast names of the meshes with a non-zero world scale.
    pub visible: Vec<String>,
    pub morph: std::collections::BTreeMap<String, ThreeJsMorph>,
}

/// What three.js made of one file.
#[derive(Clone, Debug, Deserialize)]
pub struct ThreeJsFileReport {
    pub nodes: Vec<ThreeJsNode>,
    pub tracks: Vec<ThreeJsTrack>,
    pub duration: Option<f64>,
    pub frames: Vec<ThreeJsFrame>,
    /// Each mesh's vertices by slidecast name ([`ThreeJs::probe_geometry`] only).
    #[serde(default)]
    pub geometry: std::collections::BTreeMap<String, ThreeJsGeometry>,
}

/// One mesh as three.js holds it after loading, before any seek.
#[derive(Clone, Debug, Deserialize)]
pub struct ThreeJsGeometry {
    /// The world matrix, column-major.
    pub matrix: Vec<f64>,
    /// The attributes' values, flat (normalized integers read as floats).
    pub position: Vec<f64>,
    pub uv: Vec<f64>,
    pub index: Vec<u32>,
    /// Each morph target's position deltas, flat.
    pub morph: Vec<Vec<f64>>,
}

/// What three.js made of every file, in order.
#[derive(Clone, Debug, Deserialize)]
pub struct ThreeJsReport {
    /// `THREE.REVISION`.
    pub three: String,
    pub files: Vec<ThreeJsFileReport>,
}

/// three.js, if node, Chromium and the `three` package are all there (see the module doc).
pub fn threejs() -> Option<ThreeJs> {
    let node = find_program("SLIDECAST_NODE", &["node", "nodejs"])?;
    let chromium = find_program("SLIDECAST_CHROMIUM", &["chromium", "chromium-browser"])?;
    let dir = ["SLIDECAST_THREE_DIR", "SLIDECAST_VALIDATOR_DIR"]
        .iter()
        .find_map(|v| std::env::var_os(v).filter(|d| !d.is_empty()))
        .map(PathBuf::from)
        .unwrap_or_else(|| repo_root().join(".tools"));
    let modules = dir.join("node_modules");
    if !modules.join("three").join("package.json").is_file() {
        return None;
    }
    Some(ThreeJs {
        node,
        modules,
        chromium,
        script: repo_root().join("tests").join("threejs.js"),
    })
}

/// [`threejs`], or (when missing) a skip message and `None`, or a panic under `CI=true`.
pub fn require_threejs() -> Option<ThreeJs> {
    required(
        threejs(),
        "three.js",
        "needs node, `apt-get install -y chromium` and `npm install --prefix .tools three@0.187.0`, or SLIDECAST_THREE_DIR / SLIDECAST_CHROMIUM",
    )
}

impl ThreeJs {
    /// Loads every file in one page; panics with the driver's output when that fails.
    pub fn probe(&self, files: &[ThreeJsFile]) -> ThreeJsReport {
        self.run_probe(files, false)
    }

    /// [`ThreeJs::probe`], with each mesh's vertices in [`ThreeJsFileReport::geometry`].
    pub fn probe_geometry(&self, files: &[ThreeJsFile]) -> ThreeJsReport {
        self.run_probe(files, true)
    }

    fn run_probe(&self, files: &[ThreeJsFile], geometry: bool) -> ThreeJsReport {
        let spec_dir = tempfile::tempdir().expect("a temporary folder");
        let spec = spec_dir.path().join("spec.json");
        let text = serde_json::json!({ "files": files, "geometry": geometry }).to_string();
        std::fs::write(&spec, text).expect("spec written");
        let mut cmd = Command::new(&self.node);
        cmd.arg(&self.script)
            .arg(&self.modules)
            .arg(&self.chromium)
            .arg(&spec);
        let out = run(cmd).unwrap_or_else(|e| panic!("{e}"));
        let line = out.stdout.lines().rev().find(|l| l.starts_with('{'));
        match line {
            Some(json) if out.status.success() => serde_json::from_str(json).unwrap_or_else(|e| {
                panic!("unreadable three.js report ({e}): {}", tail(json, 2000))
            }),
            _ => panic!(
                "three.js could not load {files:?} ({}):\n{}\n{}",
                out.status,
                tail(&out.stdout, 4000),
                tail(&out.stderr, 4000)
            ),
        }
    }
}
