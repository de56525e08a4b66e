//! `slidecast batch`: a broken scene fails alone (the others are baked and readable, the exit code
//! is non-zero and names it); shards split a list into disjoint parts that cover it; scenes that
//! would overwrite each other fail; bad flags exit 2 with a clear message.

mod common;

use std::path::Path;

/// A small scene whose graph is `z = amp sin(x)`.
fn scene(amp: f64) -> String {
    common::scenes::small_sheet(&format!("{amp}*sin(x)"), "[16, 12]")
}

fn write_scenes(dir: &Path, names: &[&str]) -> Vec<String> {
    names
        .iter()
        .enumerate()
        .map(|(k, n)| {
            let text = if n.starts_with("broken") {
                // a typo'd key: bad input at load time
                scene(0.5).replace("resolution = [16, 12]", "resolutoin = [16, 12]")
            } else {
                scene(0.2 + 0.1 * k as f64)
            };
            std::fs::write(dir.join(n), text).unwrap();
            n.to_string()
        })
        .collect()
}

fn batch(args: &[&str], cwd: &Path) -> (Option<i32>, String, String) {
    let out = common::slidecast_in(cwd, ["batch"].iter().chain(args));
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn one_broken_scene_fails_alone_and_is_named() {
    let dir = common::Dir::new();
    let names = write_scenes(
        dir.path(),
        &["a.toml", "b.toml", "broken_c.toml", "d.toml", "e.toml"],
    );
    let mut args: Vec<&str> = names.iter().map(String::as_str).collect();
    args.extend(["-o", "baked", "--jobs", "2"]);
    let (code, stdout, stderr) = batch(&args, dir.path());
    assert_ne!(code, Some(0), "a failed scene must fail the batch");
    assert_eq!(code, Some(2), "bad input exits 2: {stderr}");
    assert!(
        stderr.contains("1 of 5 scenes failed: broken_c.toml"),
        "{stderr}"
    );
    assert!(stderr.contains("resolutoin"), "says why: {stderr}");
    for n in ["a", "b", "d", "e"] {
        let file = dir.path().join("baked").join(format!("{n}.glb"));
        let (doc, _, _) = gltf::import(&file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        assert!(
            doc.nodes()
                .any(|x| x.name() == Some("projection:lamp:sheet")),
            "{n}"
        );
        let line = stdout
            .lines()
            .find(|l| l.starts_with(&format!("{n}.toml")))
            .unwrap_or_else(|| panic!("no summary line for {n}: {stdout}"));
        assert!(line.contains(" ok "), "{line}");
    }
    assert!(!dir.path().join("baked/broken_c.glb").exists());
    assert!(
        stdout.contains("5 scenes, 4 baked, 1 failed"),
        "summary: {stdout}"
    );
}

#[test]
fn shards_bake_disjoint_parts_that_cover_the_list() {
    let dir = common::Dir::new();
    let names = write_scenes(
        dir.path(),
        &["s0.toml", "s1.toml", "s2.toml", "s3.toml", "s4.toml"],
    );
    let mut baked: Vec<Vec<String>> = Vec::new();
    for i in 0..2 {
        let out = format!("shard{i}");
        let shard = format!("{i}/2");
        let mut args: Vec<&str> = names.iter().map(String::as_str).collect();
        args.extend(["-o", &out, "--shard", &shard, "--jobs", "1"]);
        let (code, _, stderr) = batch(&args, dir.path());
        assert_eq!(code, Some(0), "{stderr}");
        let mut files: Vec<String> = std::fs::read_dir(dir.path().join(&out))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        files.sort();
        baked.push(files);
    }
    assert_eq!(baked[0], ["s0.glb", "s2.glb", "s4.glb"]);
    assert_eq!(baked[1], ["s1.glb", "s3.glb"]);
}

#[test]
fn scenes_writing_the_same_file_both_fail() {
    let dir = common::Dir::new();
    std::fs::create_dir(dir.path().join("x")).unwrap();
    std::fs::write(dir.path().join("x/same.toml"), scene(0.3)).unwrap();
    std::fs::write(dir.path().join("same.toml"), scene(0.4)).unwrap();
    std::fs::write(dir.path().join("other.toml"), scene(0.5)).unwrap();
    let (code, _, stderr) = batch(
        &["same.toml", "x/same.toml", "other.toml", "-o", "o"],
        dir.path(),
    );
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("would also be written by"), "{stderr}");
    assert!(stderr.contains("2 of 3 scenes failed"), "{stderr}");
    assert!(dir.path().join("o/other.glb").exists());
}

#[test]
fn bad_batch_flags_exit_2_with_a_clear_message() {
    let dir = common::Dir::new();
    for (args, says) in [
        (&["a.toml", "--shard", "3/2"][..], "must be below the count"),
        (&["a.toml", "--shard", "0/0"][..], "at least 1"),
        (&["a.toml", "--shard", "half"][..], "is not i/n"),
        (&["a.toml", "--jobs", "0"][..], "not in 1..=4096"),
        (&[][..], "required"),
    ] {
        let (code, _, stderr) = batch(args, dir.path());
        assert_eq!(code, Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(says),
            "{args:?} should say {says:?}: {stderr}"
        );
    }
}
