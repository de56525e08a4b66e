//! Fuzzing the readers of untrusted input on stable Rust (issue 14): the scene parser
//! ([`parse_scene`]), the OBJ and glTF loaders ([`load_mesh`]) and the image loader
//! ([`load_image`]) get mutated copies of the seed corpus in `tests/fuzz/corpus/` (and, for
//! images, a JPEG encoded at run time) and arbitrary bytes, through proptest. Each must return
//! (a value or an error, never a panic), and an error names the file and stays short.
//!
//! The time is bounded: `FUZZ_CASES` cases per target (default 160; `PROPTEST_CASES` is not
//! read), each input at most a few kilobytes. proptest keeps a failing input's seed in
//! `tests/fuzz_inputs.proptest-regressions`, which is part of the corpus (commit it with the
//! fix). The cases are drawn from a fixed seed, so a run is repeatable and CI does not fail by
//! chance; `FUZZ_SEED=N` draws another set. Run longer with
//! `FUZZ_CASES=20000 FUZZ_SEED=7 cargo test --release --test fuzz_inputs`.

mod common;

use std::path::{Path, PathBuf};

use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngSeed};

use slidecast::scene::image::load_image;
use slidecast::scene::parse_scene;
use slidecast::surface::mesh_io::load_mesh;

/// The longest message any reader may give (file, line, key and a bounded quote).
const MESSAGE_MAX: usize = 2500;

fn config() -> Config {
    let cases = std::env::var("FUZZ_CASES")
        .ok()
        .and_then(|c| c.parse().ok())
        .unwrap_or(160);
    Config {
        cases,
        rng_seed: RngSeed::Fixed(
            std::env::var("FUZZ_SEED")
                .ok()
                .and_then(|c| c.parse().ok())
                .unwrap_or(0x5eed_2026),
        ),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "tests/fuzz_inputs.proptest-regressions",
        ))),
        ..Config::default()
    }
}

/// The seed files of one target, sorted by name.
fn corpus(kind: &str) -> Vec<Vec<u8>> {
    let dir = common::repo_root().join("tests/fuzz/corpus").join(kind);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    files.sort();
    let seeds: Vec<Vec<u8>> = files.iter().map(|f| std::fs::read(f).unwrap()).collect();
    assert!(!seeds.is_empty(), "no seeds in {}", dir.display());
    seeds
}

/// One edit of a seed: at a position (a fraction of its length), overwrite a byte, insert
/// bytes, remove a run, or copy a run elsewhere (which repeats keys and tables).
#[derive(Clone, Debug)]
enum Edit {
    Set(f64, u8),
    Insert(f64, Vec<u8>),
    Remove(f64, usize),
    Copy(f64, f64, usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    // bytes that matter to the formats: digits, signs, quotes, brackets, separators
    let interesting = prop::sample::select(b"0123456789-+.eE\"'[]{}=,:#\n \t/\\fvnt".to_vec());
    let byte = prop_oneof![any::<u8>(), interesting];
    prop_oneof![
        (0.0..1.0, byte.clone()).prop_map(|(p, b)| Edit::Set(p, b)),
        (0.0..1.0, prop::collection::vec(byte, 1..12)).prop_map(|(p, b)| Edit::Insert(p, b)),
        (0.0..1.0, 1usize..40).prop_map(|(p, n)| Edit::Remove(p, n)),
        (0.0..1.0, 0.0..1.0, 1usize..200).prop_map(|(a, b, n)| Edit::Copy(a, b, n)),
    ]
}

fn apply(mut bytes: Vec<u8>, edits: &[Edit]) -> Vec<u8> {
    let at = |len: usize, p: f64| ((len as f64 * p) as usize).min(len);
    for e in edits {
        let len = bytes.len();
        match e {
            Edit::Set(p, b) if len > 0 => {
                let i = at(len - 1, *p);
                bytes[i] = *b;
            }
            Edit::Set(..) => bytes.push(0),
            Edit::Insert(p, b) => {
                let i = at(len, *p);
                bytes.splice(i..i, b.iter().copied());
            }
            Edit::Remove(p, n) => {
                let i = at(len, *p);
                bytes.drain(i..(i + n).min(len));
            }
            Edit::Copy(from, to, n) => {
                let i = at(len, *from);
                let run = bytes[i..(i + n).min(len)].to_vec();
                let j = at(len, *to);
                bytes.splice(j..j, run);
            }
        }
    }
    bytes
}

/// An input: a mutated seed (most cases) or arbitrary bytes.
fn input(seeds: Vec<Vec<u8>>) -> impl Strategy<Value = Vec<u8>> {
    let n = seeds.len();
    prop_oneof![
        8 => (0..n, prop::collection::vec(edit(), 1..8))
            .prop_map(move |(k, edits)| apply(seeds[k].clone(), &edits)),
        1 => prop::collection::vec(any::<u8>(), 0..600),
    ]
}

/// Checks an error message: short, and naming `path`.
fn check_message(message: &str, path: &Path) -> Result<(), TestCaseError> {
    prop_assert!(
        message.len() <= MESSAGE_MAX,
        "{} bytes: {}",
        message.len(),
        &message.chars().take(400).collect::<String>()
    );
    let name = path.file_name().unwrap().to_string_lossy();
    prop_assert!(message.contains(&*name), "does not name {name}: {message}");
    Ok(())
}

#[test]
fn the_scene_parser_returns_on_any_input() {
    // relative image and mesh paths point into an empty folder: their loads fail cleanly
    let dir = common::Dir::new();
    let path = dir.join("fuzz.toml");
    proptest!(config(), |(bytes in input(corpus("scene")))| {
        let text = String::from_utf8_lossy(&bytes);
        if let Err(e) = parse_scene(&text, &path, dir.path()) {
            check_message(&e.to_string(), &path)?;
        }
    });
}

/// Writes `bytes` to a fresh file `name` in `dir` and loads it with `load`.
fn load_written<T, E: std::fmt::Display>(
    dir: &Path,
    name: &str,
    bytes: &[u8],
    load: impl Fn(&Path) -> Result<T, E>,
) -> Result<(), TestCaseError> {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    if let Err(e) = load(&path) {
        check_message(&e.to_string(), &path)?;
    }
    Ok(())
}

#[test]
fn the_obj_loader_returns_on_any_input() {
    let dir = common::Dir::new();
    proptest!(config(), |(bytes in input(corpus("obj")))| {
        load_written(dir.path(), "fuzz.obj", &bytes, load_mesh)?;
    });
}

#[test]
fn the_gltf_loader_returns_on_any_input() {
    let dir = common::Dir::new();
    proptest!(config(), |(bytes in input(corpus("gltf")))| {
        load_written(dir.path(), "fuzz.gltf", &bytes, load_mesh)?;
        // the same bytes as a .glb: the binary container's reader
        load_written(dir.path(), "fuzz.glb", &bytes, load_mesh)?;
    });
}

/// A GLB of the triangle seed: the JSON chunk and no BIN (its buffer is a data URI).
fn glb_seed() -> Vec<u8> {
    let json =
        std::fs::read(common::repo_root().join("tests/fuzz/corpus/gltf/triangle.gltf")).unwrap();
    let mut json = json;
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() as u32;
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out
}

#[test]
fn the_glb_loader_returns_on_any_input() {
    let dir = common::Dir::new();
    proptest!(config(), |(bytes in input(vec![glb_seed()]))| {
        load_written(dir.path(), "fuzz.glb", &bytes, load_mesh)?;
    });
}

/// The image seeds: the corpus's PNGs and a small JPEG encoded now.
fn image_seeds() -> Vec<Vec<u8>> {
    let mut seeds = corpus("image");
    let img = image::RgbImage::from_fn(6, 4, |x, y| image::Rgb([x as u8 * 40, y as u8 * 60, 90]));
    let mut jpeg = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut jpeg, 80)
        .encode_image(&img)
        .unwrap();
    seeds.push(jpeg);
    seeds
}

#[test]
fn the_image_loader_returns_on_any_input() {
    let dir = common::Dir::new();
    proptest!(config(), |(bytes in input(image_seeds()))| {
        load_written(dir.path(), "fuzz.png", &bytes, load_image)?;
    });
}
