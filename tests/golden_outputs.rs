//! Outputs pinned byte for byte: the real binary bakes the built-in demo and every sample scene
//! in `scenes/` (and writes one `.gltf` set and one `render --diff` set), and the SHA-256 of
//! every file written must equal the one recorded in `tests/golden/outputs.sha256`.
//!
//! This is what makes a refactoring safe to land: a commit that only moves code must not change
//! a single byte of any output. A commit that changes output on purpose (a new key default, a
//! fixed bug, a new node) re-records the hashes and says why in its message:
//!
//! ```sh
//! SLIDECAST_BLESS=1 cargo test --release --test golden_outputs
//! git diff tests/golden/outputs.sha256   # which outputs changed
//! ```
//!
//! The bakes are deterministic: the same bytes at any thread count (rayon's results are
//! collected in order; no reduction depends on scheduling) and with or without hardware FMA
//! (`geom::poly` uses it only for error-free products, which are exact either way). The hashes
//! do depend on the platform's libm (`sin`, `cos`, `exp` are not correctly rounded), so they
//! were recorded on the project's machines (x86_64 Linux, glibc); on another platform the test
//! reports what differs so the hashes can be re-recorded there.

mod common;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use common::repo_root;
use sha2::{Digest, Sha256};

fn golden_file() -> PathBuf {
    repo_root().join("tests/golden/outputs.sha256")
}

/// Runs the binary in the repository root (scene paths in the scenes are relative to their file,
/// the outputs are absolute) and fails with its stderr when it does not exit 0.
fn slidecast(args: &[&str]) {
    let out = common::slidecast_in(&repo_root(), args);
    assert!(
        out.status.success(),
        "slidecast {args:?} exited {:?}\n{}",
        out.status.code(),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn sha256_hex(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// Every file the pinned commands write, by its name in the output folder, with its SHA-256.
fn current_hashes(dir: &Path) -> BTreeMap<String, String> {
    let scenes = common::sample_scenes();
    assert!(
        scenes.len() >= 19,
        "expected the sample scenes, found {scenes:?}"
    );

    let out = |name: &str| dir.join(name).to_str().unwrap().to_string();
    slidecast(&["bake", "-o", &out("demo.glb")]);
    for scene in &scenes {
        let stem = scene.file_stem().unwrap().to_str().unwrap();
        // Named relative to the repository root (the working directory), as the commands below
        // name theirs: a bake records the scene path it was given in the file's extras, and an
        // absolute one would tie the hashes to where the checkout lies.
        let scene = scene.strip_prefix(repo_root()).unwrap();
        slidecast(&[
            "bake",
            scene.to_str().unwrap(),
            "-o",
            &out(&format!("{stem}.glb")),
        ]);
    }
    // the multi-file writer: .gltf with its .bin and image beside it
    slidecast(&[
        "bake",
        "scenes/sheet.toml",
        "-o",
        &out("sheet_gltf/sheet.gltf"),
    ]);
    // the rasterizer, the exact reference and the diff heat map
    for (flag, name) in [
        (None, "raster"),
        (Some("--reference"), "reference"),
        (Some("--diff"), "diff"),
    ] {
        let file = out(&format!("sphere_render/{name}.png"));
        let mut args = vec![
            "render",
            "scenes/sphere.toml",
            "--size",
            "192x128",
            "-o",
            &file,
        ];
        args.extend(flag);
        slidecast(&args);
    }

    let mut hashes = BTreeMap::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else {
                let name = path
                    .strip_prefix(dir)
                    .unwrap()
                    .to_str()
                    .unwrap()
                    .to_string();
                hashes.insert(name, sha256_hex(&path));
            }
        }
    }
    hashes
}

fn parse_golden(text: &str) -> BTreeMap<String, String> {
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .map(|l| {
            let (hash, name) = l
                .split_once("  ")
                .unwrap_or_else(|| panic!("bad line in {}: {l:?}", golden_file().display()));
            (name.to_string(), hash.to_string())
        })
        .collect()
}

#[test]
fn every_output_is_byte_identical_to_the_recorded_one() {
    let dir = common::Dir::new();
    let hashes = current_hashes(dir.path());

    if std::env::var_os("SLIDECAST_BLESS").is_some() {
        let mut text = String::from(
            "# SHA-256 of every file tests/golden_outputs.rs writes (sha256sum format).\n\
             # Re-record with SLIDECAST_BLESS=1 cargo test --release --test golden_outputs\n",
        );
        for (name, hash) in &hashes {
            text.push_str(&format!("{hash}  {name}\n"));
        }
        std::fs::create_dir_all(golden_file().parent().unwrap()).unwrap();
        std::fs::write(golden_file(), text).unwrap();
        eprintln!(
            "recorded {} hashes in {}",
            hashes.len(),
            golden_file().display()
        );
        return;
    }

    let recorded = std::fs::read_to_string(golden_file())
        .unwrap_or_else(|e| panic!("{}: {e}", golden_file().display()));
    let recorded = parse_golden(&recorded);
    let mut problems = Vec::new();
    for (name, hash) in &recorded {
        match hashes.get(name) {
            None => problems.push(format!("{name}: recorded but not written any more")),
            Some(h) if h != hash => problems.push(format!("{name}: bytes changed")),
            Some(_) => {}
        }
    }
    for name in hashes.keys().filter(|n| !recorded.contains_key(*n)) {
        problems.push(format!("{name}: written but not recorded"));
    }
    assert!(
        problems.is_empty(),
        "{} of {} outputs differ from tests/golden/outputs.sha256 (a commit that changes output \
         on purpose re-records them: SLIDECAST_BLESS=1 cargo test --release --test \
         golden_outputs):\n  {}",
        problems.len(),
        recorded.len(),
        problems.join("\n  ")
    );
}
