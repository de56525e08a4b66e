//! Issue 14 item 1: a `.gltf` output (the `.gltf`, its `.bin`, its images) is replaced all or
//! nothing. A failure injected before each rename of the commit leaves the folder byte for byte
//! as it was; a SIGKILL at random moments of a bake leaves either the old set or the new set
//! whole (and a `.glb` either the old file or the new one), never an old `.gltf` pointing at a
//! new `.bin`. Item 9: names longer than the file-name limit allows still bake.

mod common;

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Stdio;
use std::time::Instant;

use common::draw::SplitMix64;
use slidecast::export::{write_scene, write_scene_with};
use slidecast::run::{BakeOptions, build_export_for};

/// The small sheet (with the test card, so a `.gltf` has an image beside it) at height `z`.
fn scene_text(z: &str, resolution: &str) -> String {
    format!(
        "[output]\nfile = \"out.gltf\"\n{}",
        common::scenes::small_sheet(z, resolution)
    )
}

/// Every file in `dir` (not below it) with its bytes.
fn contents(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| {
            let e = e.unwrap();
            e.file_type().unwrap().is_file().then(|| {
                (
                    e.file_name().to_string_lossy().into_owned(),
                    std::fs::read(e.path()).unwrap(),
                )
            })
        })
        .collect()
}

/// The files a `.gltf` names (its buffers' and images' URIs), percent-decoded.
fn named_by(gltf: &[u8]) -> Vec<String> {
    let json: serde_json::Value = serde_json::from_slice(gltf).unwrap();
    ["buffers", "images"]
        .iter()
        .flat_map(|k| json[k].as_array().cloned().unwrap_or_default())
        .map(|e| e["uri"].as_str().unwrap().replace("%20", " "))
        .collect()
}

#[test]
fn a_failure_at_every_rename_leaves_the_old_gltf_set_whole() {
    let old = build_export_for(
        &common::parse(&scene_text("0.5*sin(x)", "[8, 8]")),
        &BakeOptions::default(),
    )
    .unwrap();
    let new = build_export_for(
        &common::parse(&scene_text("0.3*cos(y)", "[8, 8]")),
        &BakeOptions::default(),
    )
    .unwrap();
    let dir = common::Dir::new();
    let out = dir.join("out scene.gltf");
    write_scene(&out, &old).unwrap();
    let before = contents(dir.path());
    assert_eq!(
        before.len(),
        3,
        "the .gltf, its .bin, the card: {:?}",
        before.keys()
    );
    // How many renames a commit makes: the .bin, the image, the .gltf.
    let mut renames = Vec::new();
    let scratch = common::Dir::new();
    write_scene_with(&scratch.join("out scene.gltf"), &new, &mut |p| {
        renames.push(p.file_name().unwrap().to_string_lossy().into_owned());
        Ok(())
    })
    .unwrap();
    assert_eq!(renames.len(), 3, "{renames:?}");
    assert_eq!(renames[2], "out scene.gltf", "the .gltf is renamed last");
    for (fail_at, renamed) in renames.iter().enumerate() {
        let mut k = 0;
        let result = write_scene_with(&out, &new, &mut |_| {
            k += 1;
            if k - 1 == fail_at {
                Err(std::io::Error::other("injected failure"))
            } else {
                Ok(())
            }
        });
        assert!(result.is_err(), "failure at rename {fail_at} not reported");
        assert_eq!(
            contents(dir.path()),
            before,
            "after a failure at rename {fail_at} ({renamed})"
        );
    }
    // And without a failure: the new set, and nothing of the old one left.
    write_scene(&out, &new).unwrap();
    let after = contents(dir.path());
    let gltf = &after["out scene.gltf"];
    let mut names = named_by(gltf);
    names.push("out scene.gltf".into());
    names.sort();
    assert_eq!(after.keys().cloned().collect::<Vec<_>>(), names);
    // the old .bin (other bytes, so another name) is gone; the card, the same bytes in both,
    // is one file under one name
    let bins = |m: &BTreeMap<String, Vec<u8>>| -> Vec<String> {
        m.keys().filter(|k| k.ends_with(".bin")).cloned().collect()
    };
    assert_eq!(bins(&before).len(), 1);
    assert_eq!(bins(&after).len(), 1);
    assert_ne!(
        bins(&before),
        bins(&after),
        "{:?} then {:?}",
        before.keys(),
        after.keys()
    );
    gltf::import(&out).unwrap();
    if let Some(v) = common::tools::require_validator() {
        v.validate(&out).assert_clean("after the injected failures");
    }
}

/// Bakes `scene.toml` in `dir` to `out` with the binary; panics unless it succeeds.
fn bake(dir: &Path, out: &str) {
    let o = common::slidecast_in(dir, ["bake", "scene.toml", "-o", out, "-q"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// What a folder holds once a bake to `out` was killed: for a `.gltf`, the old or the new `.gltf`
/// with every file it names whole; for a `.glb`, the old or the new file. Temporaries a SIGKILL
/// could not remove, and resources of the new set no `.gltf` names yet, may be left.
fn check_after_kill(
    dir: &Path,
    out: &str,
    old: &BTreeMap<String, Vec<u8>>,
    new: &BTreeMap<String, Vec<u8>>,
) -> bool {
    let now = contents(dir);
    let main = &now[out];
    let set = if *main == old[out] {
        old
    } else if *main == new[out] {
        new
    } else {
        panic!("{out} is neither the old nor the new file after a kill");
    };
    if out.ends_with(".gltf") {
        for name in named_by(main) {
            assert_eq!(
                now.get(&name),
                set.get(&name),
                "{name}, named by the {} .gltf, is not whole",
                if std::ptr::eq(set, old) { "old" } else { "new" }
            );
        }
    }
    std::ptr::eq(set, new)
}

#[test]
fn a_sigkill_at_random_moments_leaves_the_old_or_the_new_output_whole() {
    // A bake of about half a second on this machine, so that kills land in every phase.
    let old_text = scene_text("0.5*sin(x)", "[200, 150]");
    let new_text = scene_text("0.3*cos(y) + 0.1*sin(3*x)", "[200, 150]");
    let mut rng = SplitMix64::new(0x5EED_0014);
    for out in ["out.gltf", "out.glb"] {
        // The reference sets: the old and the new bake, each in its own folder.
        let (old_dir, new_dir) = (common::Dir::new(), common::Dir::new());
        old_dir.write("scene.toml", &old_text);
        new_dir.write("scene.toml", &new_text);
        bake(old_dir.path(), out);
        let started = Instant::now();
        bake(new_dir.path(), out);
        let bake_time = started.elapsed();
        let old = contents(old_dir.path());
        let new = contents(new_dir.path());
        let (mut saw_old, mut saw_new) = (0, 0);
        for _ in 0..10 {
            let dir = common::Dir::new();
            for (name, bytes) in &old {
                dir.write(name, bytes);
            }
            dir.write("scene.toml", &new_text);
            let mut child = common::command()
                .args(["bake", "scene.toml", "-o", out, "-q"])
                .current_dir(dir.path())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            // Most of a bake is computing; lean the kills towards its end, where it writes.
            let delay = bake_time.mul_f64(rng.range(0.3, 1.3));
            std::thread::sleep(delay);
            let _ = child.kill(); // SIGKILL on Unix
            let _ = child.wait();
            if check_after_kill(dir.path(), out, &old, &new) {
                saw_new += 1;
            } else {
                saw_old += 1;
            }
        }
        eprintln!("{out}: bake {bake_time:?}; after 10 kills, {saw_old} old and {saw_new} new");
    }
}

#[test]
fn names_longer_than_the_file_name_limit_allows_still_bake() {
    let dir = common::Dir::new();
    // A 300-character slide name (its image file is named after it) and a 245-character output
    // name (its temporaries are longer than that).
    let long_slide = "s".repeat(300);
    let text = scene_text("0.5*sin(x)", "[8, 8]").replace("\"card\"", &format!("\"{long_slide}\""));
    dir.write("scene.toml", &text);
    for out in [
        format!("{}.gltf", "o".repeat(240)),
        format!("{}.glb", "p".repeat(241)),
    ] {
        bake(dir.path(), &out);
        gltf::import(dir.join(&out)).unwrap();
        for name in contents(dir.path()).keys() {
            assert!(name.len() <= 255, "{name}");
        }
    }
}

/// Sends `signal` (`INT`, `TERM`) to process `pid` with kill(1).
#[cfg(unix)]
fn send(signal: &str, pid: u32) {
    let s = std::process::Command::new("kill")
        .args(["-s", signal, &pid.to_string()])
        .status()
        .unwrap();
    assert!(
        s.success() || s.code() == Some(1),
        "kill -s {signal} {pid}: {s}"
    );
}

#[cfg(unix)]
#[test]
fn sigint_and_sigterm_remove_the_temporaries_and_exit_130_and_143() {
    let old_text = scene_text("0.5*sin(x)", "[200, 150]");
    let new_text = scene_text("0.3*cos(y) + 0.1*sin(3*x)", "[200, 150]");
    let mut rng = SplitMix64::new(0x5EED_0006);
    let out = "out.gltf";
    let (old_dir, new_dir) = (common::Dir::new(), common::Dir::new());
    old_dir.write("scene.toml", &old_text);
    new_dir.write("scene.toml", &new_text);
    bake(old_dir.path(), out);
    let started = Instant::now();
    bake(new_dir.path(), out);
    let bake_time = started.elapsed();
    let old = contents(old_dir.path());
    let new = contents(new_dir.path());
    let mut interrupted = 0;
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        for _ in 0..6 {
            let dir = common::Dir::new();
            for (name, bytes) in &old {
                dir.write(name, bytes);
            }
            dir.write("scene.toml", &new_text);
            let mut child = common::command()
                .args(["bake", "scene.toml", "-o", out, "-q"])
                .current_dir(dir.path())
                .stdout(Stdio::null())
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            std::thread::sleep(bake_time.mul_f64(rng.range(0.1, 1.1)));
            send(signal, child.id());
            let status = child.wait().unwrap();
            match status.code() {
                Some(c) if c == code => interrupted += 1,
                Some(0) => {} // finished before the signal
                other => panic!("SIG{signal}: exit {other:?}, expected {code} or 0"),
            }
            let left: Vec<String> = contents(dir.path())
                .into_keys()
                .filter(|n| n.ends_with(".tmp"))
                .collect();
            assert!(left.is_empty(), "SIG{signal} left temporaries: {left:?}");
            check_after_kill(dir.path(), out, &old, &new);
        }
    }
    assert!(
        interrupted >= 4,
        "only {interrupted} of 12 signals landed during a bake"
    );
}
