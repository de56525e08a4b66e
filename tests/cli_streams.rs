//! Which stream each command writes what to, through the real binary: the result a user reads
//! (bake's report, `--json`, render's `wrote` and diff figures, sweep's table, batch's summary)
//! on stdout; errors on stderr, and nothing on stderr when all went well (no terminal, so no
//! progress bar).

mod common;

use std::process::Output;

/// The small sheet with an output file, as scene text.
fn scene() -> String {
    format!(
        "[output]\nfile = \"out.glb\"\n{}",
        common::scenes::small_sheet("0.5*sin(x)", "[8, 8]")
    )
}

fn streams(o: &Output) -> (String, String) {
    (
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn bake_reports_on_stdout_and_json_alone_there() {
    let dir = common::Dir::new();
    let path = dir.write("s.toml", scene());
    let o = dir.slidecast(["bake".as_ref(), path.as_os_str()]);
    let (out, err) = streams(&o);
    assert!(o.status.success(), "{err}");
    assert!(err.is_empty(), "stderr: {err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 3, "{out}");
    assert!(
        lines[0].starts_with("projection:lamp:sheet: ") && lines[0].contains("texture error max"),
        "{out}"
    );
    assert!(
        lines[1].starts_with("projection:lamp:sheet: as written (f32): "),
        "{out}"
    );
    assert!(
        lines[2].starts_with("wrote ") && lines[2].contains("out.glb"),
        "{out}"
    );

    // --json: one JSON object, and nothing else, on stdout
    let o = dir.slidecast(["bake".as_ref(), path.as_os_str(), "--json".as_ref()]);
    let (out, err) = streams(&o);
    assert!(o.status.success() && err.is_empty(), "{err}");
    assert_eq!(out.lines().count(), 1, "{out}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["items"][0]["node"], "projection:lamp:sheet");

    // -q: nothing at all
    let o = dir.slidecast(["bake".as_ref(), path.as_os_str(), "-q".as_ref()]);
    let (out, err) = streams(&o);
    assert!(
        o.status.success() && out.is_empty() && err.is_empty(),
        "{out}{err}"
    );

    // an error: on stderr, nothing on stdout
    let bad = dir.write(
        "bad.toml",
        scene().replace(
            "resolution = [8, 8]\n[[projection]]",
            "resolutoin = [8, 8]\n[[projection]]",
        ),
    );
    let o = dir.slidecast(["bake".as_ref(), bad.as_os_str(), "--json".as_ref()]);
    let (out, err) = streams(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(out.is_empty(), "stdout: {out}");
    assert!(
        err.starts_with("error: ") && err.contains("resolutoin"),
        "{err}"
    );
}

#[test]
fn render_sweep_and_batch_report_on_stdout() {
    let dir = common::Dir::new();
    let path = dir.write("s.toml", scene());
    let o = dir.slidecast([
        "render".as_ref(),
        path.as_os_str(),
        "--size".as_ref(),
        "48x32".as_ref(),
        "--diff".as_ref(),
    ]);
    let (out, err) = streams(&o);
    assert!(o.status.success() && err.is_empty(), "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 2, "{out}");
    assert!(lines[0].starts_with("texture error max"), "{out}");
    assert!(
        lines[1].starts_with("wrote ") && lines[1].contains("s.diff.png"),
        "{out}"
    );

    let o = dir.slidecast([
        "sweep".as_ref(),
        path.as_os_str(),
        "--tolerances".as_ref(),
        "2".as_ref(),
        "--own-method-only".as_ref(),
    ]);
    let (out, err) = streams(&o);
    assert!(o.status.success() && err.is_empty(), "{err}");
    let lines: Vec<&str> = out.lines().collect();
    assert_eq!(lines.len(), 3, "{out}");
    assert!(
        lines[2].starts_with("wrote ") && lines[2].ends_with(".sweep.csv"),
        "{out}"
    );

    let o = dir.slidecast([
        "batch".as_ref(),
        path.as_os_str(),
        "-o".as_ref(),
        dir.join("baked").as_os_str(),
    ]);
    let (out, err) = streams(&o);
    assert!(o.status.success() && err.is_empty(), "{err}");
    assert!(
        out.lines().next().is_some_and(|l| l.starts_with("scene")) && out.contains(" ok "),
        "{out}"
    );
}
