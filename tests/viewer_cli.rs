//! Command-line conventions through the real binary: a scene read from stdin (`-`), `--set`
//! overrides (a typo is exit 2 naming the key), the `--json` report's schema, `-j`.

mod common;

use std::io::Write;
use std::process::Stdio;

/// The small sheet with an output file, as scene text.
fn scene() -> String {
    format!(
        "[output]\nfile = \"out.glb\"\n{}",
        common::scenes::small_sheet("0.5*sin(x)", "[8, 8]")
    )
}

#[test]
fn a_scene_from_stdin_bakes_like_a_file() {
    let dir = common::Dir::new();
    let out = dir.join("piped.glb");
    let mut child = common::command()
        .args(["bake", "-", "-o"])
        .arg(&out)
        .current_dir(dir.path())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child
        .stdin
        .take()
        .unwrap()
        .write_all(scene().as_bytes())
        .unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let doc = gltf::Gltf::open(&out).unwrap();
    let names: Vec<&str> = doc.nodes().filter_map(|n| n.name()).collect();
    assert!(names.contains(&"projection:lamp:sheet"), "{names:?}");
    let asset = doc.document.into_json().asset;
    assert!(asset.extras.unwrap().get().contains("stdin.toml"));
}

#[test]
fn bake_json_reports_every_item_with_its_schema_and_set_overrides_apply() {
    let dir = common::Dir::new();
    let path = dir.write("s.toml", scene());
    let out = dir.join("j.glb");
    let o = dir.slidecast([
        "bake".as_ref(),
        path.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
        "--json".as_ref(),
        "-q".as_ref(),
        "--set".as_ref(),
        "output.tolerance=0.25".as_ref(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8(o.stdout).unwrap();
    let v: serde_json::Value = serde_json::from_str(stdout.trim())
        .unwrap_or_else(|e| panic!("stdout is not one JSON object ({e}): {stdout}"));
    assert_eq!(v["output"], out.display().to_string());
    assert_eq!(v["bytes"], std::fs::metadata(&out).unwrap().len());
    for k in ["total", "pose", "compute", "encode", "write"] {
        assert!(
            v["time_s"][k].as_f64().is_some_and(|t| t >= 0.0),
            "time_s.{k}: {v}"
        );
    }
    let items = v["items"].as_array().unwrap();
    assert_eq!(items.len(), 1, "{v}");
    let i = &items[0];
    assert_eq!(i["node"], "projection:lamp:sheet");
    assert_eq!(i["kind"], "projection");
    assert!(i["triangles"].as_u64().is_some_and(|t| t > 0), "{i}");
    assert_eq!(i["frames"], 1);
    assert_eq!(i["encoding"], "still");
    assert!(i["method"].is_string());
    // the override is in force: the bake aimed at 0.25 texels
    assert_eq!(i["tolerance"], 0.25);
    let max = i["error_texels"]["max"].as_f64().unwrap();
    assert!(i["error_texels"]["p99"].as_f64().unwrap() <= max);
    assert_eq!(i["within_tolerance"], max <= 0.25);
}

#[test]
fn a_set_with_a_typo_is_exit_2_naming_the_key() {
    let dir = common::Dir::new();
    let path = dir.write("s.toml", scene());
    for (set, named) in [
        ("output.tolerence=0.25", "tolerence"),
        ("projector.0.intensty=5", "intensty"),
        ("output.tolerance", "KEY=VALUE"),
    ] {
        let o = dir.slidecast([
            "bake".as_ref(),
            path.as_os_str(),
            "--set".as_ref(),
            set.as_ref(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{set}: {err}");
        assert!(err.contains(named) && err.contains("--set"), "{set}: {err}");
        assert!(!dir.join("out.glb").exists(), "{set}: wrote an output");
    }
    // a good key with a bad value is the scene check's message
    let o = dir.slidecast([
        "bake".as_ref(),
        path.as_os_str(),
        "--set".as_ref(),
        "output.tolerance=-1".as_ref(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("output.tolerance") && err.contains("positive"),
        "{err}"
    );
}

#[test]
fn batch_takes_j_for_jobs() {
    let dir = common::Dir::new();
    let path = dir.write("s.toml", scene());
    let o = dir.slidecast([
        "batch".as_ref(),
        "-j".as_ref(),
        "1".as_ref(),
        path.as_os_str(),
        "-o".as_ref(),
        dir.join("batch").as_os_str(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.join("batch").join("s.glb").is_file());
}
