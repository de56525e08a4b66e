//! Bad input through the real binary: one test per check of scene-format.md. Each asserts exit
//! code 2, a message naming the file, the line and the key, and that an existing output file is
//! left untouched.

mod common;

/// The good scene: one output file, the small sheet. The line numbers the tests below expect
/// count from its first line, `[output]`.
fn good() -> String {
    format!(
        "[output]\nfile = \"out.glb\"\n{}",
        common::scenes::small_sheet("0.5*sin(x)", "[8, 8]")
    )
}

struct Outcome {
    code: i32,
    stderr: String,
}

/// Runs `slidecast bake` on `scene` in a fresh directory holding an existing `out.glb`; checks
/// that file is untouched afterwards.
fn bake(scene: &str, extra_args: &[&str]) -> Outcome {
    let dir = common::Dir::new();
    let path = dir.write("scene.toml", scene);
    let existing = dir.write("out.glb", b"precious");
    let mut args = vec!["bake".as_ref(), path.as_os_str()];
    args.extend(extra_args.iter().map(std::ffi::OsStr::new));
    let out = dir.slidecast(args);
    let code = out.status.code().unwrap_or(-1);
    if code == 0 {
        return Outcome {
            code,
            stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
        };
    }
    assert_eq!(
        std::fs::read(&existing).unwrap(),
        b"precious",
        "a failed bake changed the existing output"
    );
    let leftovers: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .filter(|n| n != "scene.toml" && n != "out.glb")
        .collect();
    assert!(
        leftovers.is_empty(),
        "a failed bake left files behind: {leftovers:?}"
    );
    Outcome {
        code: out.status.code().unwrap_or(-1),
        stderr: String::from_utf8_lossy(&out.stderr).into_owned(),
    }
}

/// Replaces the first occurrence of `from` in the good scene.
fn with(from: &str, to: &str) -> String {
    let good = good();
    assert!(good.contains(from), "test bug: {from:?} not in the scene");
    good.replacen(from, to, 1)
}

fn assert_bad(scene: &str, line: usize, needles: &[&str]) {
    let o = bake(scene, &[]);
    assert_eq!(o.code, 2, "exit code; stderr: {}", o.stderr);
    assert!(
        o.stderr.contains("scene.toml"),
        "message does not name the file: {}",
        o.stderr
    );
    assert!(
        o.stderr.contains(&format!(":{line}")),
        "message does not name line {line}: {}",
        o.stderr
    );
    for n in needles {
        assert!(o.stderr.contains(n), "message lacks {n:?}: {}", o.stderr);
    }
}

#[test]
fn the_good_scene_bakes() {
    let o = bake(&good(), &["-o", "fresh.glb"]);
    // The output goes to fresh.glb, which the helper reports as a leftover; so check by hand.
    assert_eq!(o.code, 0, "{}", o.stderr);
}

#[test]
fn unknown_key_is_named_with_its_line() {
    assert_bad(
        &with(
            "resolution = [8, 8]\n[[projection]]",
            "resoluton = [8, 8]\n[[projection]]",
        ),
        17,
        &["resoluton"],
    );
}

#[test]
fn unknown_top_level_table_is_named() {
    assert_bad(
        &format!("{}[[projektor]]\nname = \"x\"\n", good()),
        22,
        &["projektor"],
    );
}

#[test]
fn bad_reference_lists_the_names_there_are() {
    assert_bad(
        &with("surface = \"sheet\"", "surface = \"shet\""),
        20,
        &["projection[0].surface", "shet", "\"sheet\""],
    );
    assert_bad(
        &with("slide = \"card\"", "slide = \"crad\""),
        10,
        &["projector[0].slide", "\"card\""],
    );
}

#[test]
fn expression_error_gives_the_position() {
    assert_bad(
        &with("z = \"0.5*sin(x)\"", "z = \"0.5*sin(q)\""),
        14,
        &["surface[0].z", "position 8", "q"],
    );
    assert_bad(
        &with("z = \"0.5*sin(x)\"", "z = \"0.5*sin(x\""),
        14,
        &["surface[0].z", "position"],
    );
}

#[test]
fn up_parallel_to_the_viewing_direction_is_an_error() {
    // L -> M is (0, 5, -4.5); an up along it is parallel.
    assert_bad(
        &with(
            "center = [0, -6, 5.5]",
            "center = [0, -6, 5.5]\nup = [0, 5, -4.5]",
        ),
        7,
        &["slide[0].up", "parallel"],
    );
}

#[test]
fn non_positive_sizes_are_errors() {
    assert_bad(
        &with("size = [4, 3]", "size = [4, 0]"),
        5,
        &["slide[0].size[1]", "positive"],
    );
    assert_bad(
        &format!(
            "{}[[surface]]\nname = \"ball\"\nkind = \"sphere\"\ncenter = [0, 0, 0]\nradius = -1\n",
            good()
        ),
        26,
        &["surface[1].radius", "positive"],
    );
}

#[test]
fn empty_ranges_are_errors() {
    assert_bad(
        &with("x = [-8, 8]", "x = [8, -8]"),
        15,
        &["surface[0].x", "empty"],
    );
}

#[test]
fn missing_keys_say_what_is_expected() {
    assert_bad(
        &with("light = [0, -11, 10]\n", ""),
        7,
        &["projector[0].light", "missing"],
    );
}

#[test]
fn keys_of_another_kind_are_rejected() {
    assert_bad(
        &with(
            "resolution = [8, 8]\n[[projection]]",
            "radius = 3\nresolution = [8, 8]\n[[projection]]",
        ),
        17,
        &["surface[0].radius", "graph"],
    );
}

#[test]
fn bad_choices_list_the_allowed_values() {
    assert_bad(
        &format!("{}method = \"rays\"\n", good()),
        22,
        &["projection[0].method", "slide | surface"],
    );
    assert_bad(
        &format!("{}intersect = \"exact\"\n", good()),
        22,
        &["projection[0].intersect", "exact", "robust"],
    );
}

#[test]
fn duplicate_names_are_errors() {
    assert_bad(
        &format!(
            "{}[[surface]]\nname = \"sheet\"\nkind = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n",
            good()
        ),
        23,
        &["surface[1].name", "sheet"],
    );
}

#[test]
fn missing_image_and_mesh_files_are_named() {
    assert_bad(
        &with("name = \"card\"", "name = \"card\"\nimage = \"nope.png\""),
        5,
        &["slide[0].image", "nope.png"],
    );
    assert_bad(
        &format!(
            "{}[[surface]]\nname = \"m\"\nkind = \"mesh\"\nfile = \"missing.obj\"\n",
            good()
        ),
        25,
        &["surface[1].file", "missing.obj"],
    );
}

#[test]
fn wrong_types_are_syntax_errors_with_the_line() {
    assert_bad(
        &with(
            "resolution = [8, 8]\n[[projection]]",
            "resolution = \"fine\"\n[[projection]]",
        ),
        17,
        &["resolution"],
    );
}

#[test]
fn a_scene_that_bakes_nothing_is_an_error() {
    let good = good();
    let text = good.split("[[projection]]").next().unwrap();
    let o = bake(text, &[]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(o.stderr.contains("[[projection]]"), "{}", o.stderr);
}

#[test]
fn a_bad_output_extension_is_bad_input() {
    let o = bake(&good(), &["-o", "out.png"]);
    assert_eq!(o.code, 2, "{}", o.stderr);
    assert!(
        o.stderr.contains("out.png") && o.stderr.contains(".glb"),
        "{}",
        o.stderr
    );
    assert_bad(
        &with("file = \"out.glb\"", "file = \"out.obj\""),
        2,
        &["output.file", ".glb"],
    );
}

#[test]
fn a_missing_scene_file_is_bad_input() {
    let out = common::slidecast(["bake", "/nonexistent/scene.toml"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/scene.toml"));
}

#[test]
fn unknown_flags_are_bad_input() {
    let out = common::slidecast(["bake", "--fast"]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn zero_frames_and_non_positive_fps_are_named_with_their_line() {
    let head = "[output]\nfile = \"out.glb\"";
    assert_bad(
        &with(head, &format!("{head}\nframes = 0")),
        3,
        &["output.frames", "is 0", "whole number from 1"],
    );
    assert_bad(
        &with(head, &format!("{head}\nframes = 2.5")),
        3,
        &["output.frames", "whole number"],
    );
    for fps in ["0", "-24"] {
        assert_bad(
            &with(head, &format!("{head}\nframes = 10\nfps = {fps}")),
            4,
            &["output.fps", "expected a positive number"],
        );
    }
    // Positive but beyond what float32 keys can tell apart (issue 14 item 4): refused at load
    // with the key, not found when the keys are written.
    for fps in ["1e300", "1e-300", "1e6", "0.0001"] {
        assert_bad(
            &with(head, &format!("{head}\nframes = 10\nfps = {fps}")),
            4,
            &["output.fps", "from 0.001 to 100000"],
        );
    }
    for fps in ["0.001", "100000"] {
        let o = bake(
            &with(head, &format!("{head}\nframes = 2\nfps = {fps}")),
            &["-o", "fresh.glb"],
        );
        assert_eq!(o.code, 0, "fps = {fps}: {}", o.stderr);
    }
}

#[test]
fn two_items_written_as_one_node_are_bad_input_before_baking() {
    // The same projector on the same surface twice: both would be "projection:lamp:sheet".
    let twice = format!(
        "{}[[projection]]\nprojector = \"lamp\"\nsurface = \"sheet\"\n",
        good()
    );
    assert_bad(
        &twice,
        22,
        &[
            "projection[1]",
            "projection[0]",
            "(line 18)",
            "projection:lamp:sheet",
        ],
    );
    // Names joined with ':' run together: lamp "a:b" on "c" and lamp "a" on "b:c".
    let colons = format!(
        "{}[[projector]]\nname = \"a:b\"\nlight = [0, -11, 10]\nslide = \"card\"\n\
         [[projector]]\nname = \"a\"\nlight = [0, -11, 9]\nslide = \"card\"\n\
         [[surface]]\nname = \"c\"\nkind = \"sphere\"\ncenter = [0, 0, 0]\nradius = 1\n\
         [[surface]]\nname = \"b:c\"\nkind = \"sphere\"\ncenter = [0, 0, 4]\nradius = 1\n\
         [[projection]]\nprojector = \"a:b\"\nsurface = \"c\"\n\
         [[projection]]\nprojector = \"a\"\nsurface = \"b:c\"\n",
        good()
    );
    assert_bad(
        &colons,
        43,
        &[
            "projection[2]",
            "projection[1]",
            "(line 40)",
            "projection:a:b:c",
            "run together",
        ],
    );
}
