//! Error wording through the real binary (issue 12): `batch` names a failed scene once, a write
//! that fails names the output and not its hidden temporary, a scene that is not TOML names its
//! file and line also with `--set`, and a value left at its default is never put at line 0.

mod common;

/// The small sheet with an output file, as scene text.
fn scene() -> String {
    format!(
        "[output]\nfile = \"out.glb\"\n{}",
        common::scenes::small_sheet("0.5*sin(x)", "[8, 8]")
    )
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn batch_names_a_failed_scene_once() {
    let dir = common::Dir::new();
    let good = dir.write("good.toml", scene());
    let bad = dir.write(
        "broken.toml",
        scene().replace("x = [-8, 8]", "x = [-8, 8]\nresolutoin = 3"),
    );
    let o = dir.slidecast([
        "batch".as_ref(),
        good.as_os_str(),
        bad.as_os_str(),
        "-o".as_ref(),
        dir.join("baked").as_os_str(),
    ]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let shown = bad.display().to_string();
    let line = err
        .lines()
        .find(|l| l.contains("resolutoin"))
        .unwrap_or_else(|| panic!("no line names the key: {err}"));
    assert!(
        line.starts_with(&format!("error: {shown}:")),
        "names the scene: {line}"
    );
    assert_eq!(line.matches(&shown).count(), 1, "names it once: {line}");

    // a failure whose message does not name the scene still says which scene it was
    let twin = dir.write("twin/good.toml", scene());
    let o = dir.slidecast([
        "batch".as_ref(),
        good.as_os_str(),
        twin.as_os_str(),
        "-o".as_ref(),
        dir.join("baked").as_os_str(),
    ]);
    let err = stderr(&o);
    let line = err
        .lines()
        .find(|l| l.contains("would also be written by"))
        .unwrap_or_else(|| panic!("no clash: {err}"));
    assert!(
        [&good, &twin]
            .iter()
            .any(|p| line.starts_with(&format!("error: {}: ", p.display()))),
        "{line}"
    );
}

#[cfg(unix)]
#[test]
fn a_failed_write_names_the_output_not_its_temporary() {
    // a file size limit of 1 block: writing the .glb fails with EFBIG (the signal that would
    // end the process instead is ignored, and stays ignored across exec)
    let dir = common::Dir::new();
    let path = dir.write("s.toml", scene());
    let out = dir.join("big.glb");
    let o = std::process::Command::new("sh")
        .arg("-c")
        .arg("trap '' XFSZ; ulimit -f 1 && exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_slidecast"))
        .args([
            "bake".as_ref(),
            path.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ])
        .current_dir(dir.path())
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "an internal failure: {err}");
    assert!(
        err.starts_with(&format!("error: {}: ", out.display())),
        "names the output: {err}"
    );
    // the temporary is `.big.glb.<pid>.<n>.tmp` beside it
    assert!(!err.contains(".big.glb."), "names the temporary: {err}");
    assert!(!out.exists());
    let left: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n != "s.toml")
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn a_scene_that_is_not_toml_names_file_and_line_with_set_too() {
    let dir = common::Dir::new();
    let path = dir.write("bad.toml", "[output]\nfps = 2\nx = [1,\n");
    for extra in [&[][..], &["--set", "output.tolerance=1"][..]] {
        let mut args = vec!["bake".as_ref(), path.as_os_str()];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        let o = dir.slidecast(args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {err}");
        assert!(
            err.starts_with(&format!("error: {}:3:", path.display())),
            "{extra:?}: {err}"
        );
    }
}

#[test]
fn a_default_at_fault_is_not_put_at_line_0() {
    // the default eye.up (0, 0, 1) along a view straight down; an output.frames left unset in
    // a memory estimate
    let dir = common::Dir::new();
    let looking_down = dir.write(
        "down.toml",
        format!(
            "{}[eye]\nposition = [0, 0, 10]\ntarget = [0, 0, 0]\n",
            scene()
        ),
    );
    let o = dir.slidecast(["bake".as_ref(), looking_down.as_os_str()]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("`eye.up` (not set in the file: its default value)"),
        "{err}"
    );
    let plain = dir.write("plain.toml", scene());
    let o = dir.slidecast([
        "bake".as_ref(),
        plain.as_os_str(),
        "--max-memory".as_ref(),
        "1K".as_ref(),
    ]);
    let err2 = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err2}");
    for e in [&err, &err2] {
        assert!(!e.contains(":0:") && !e.contains("line 0"), "{e}");
    }
}
