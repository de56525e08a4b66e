//! `slidecast completions SHELL` and `slidecast man` through the real binary: every subcommand
//! and every flag that `--help` lists is in each shell's script and in the man pages; bash's
//! script parses and, sourced in a real bash, completes the subcommands and each one's flags;
//! the man pages render in groff without a warning.

mod common;

use std::path::Path;
use std::process::Command;

fn stdout_of(args: &[&str]) -> String {
    let o = common::slidecast(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout).unwrap()
}

/// The subcommands `slidecast --help` lists (without `help`).
fn subcommands() -> Vec<String> {
    let help = stdout_of(&["--help"]);
    let list: Vec<String> = help
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next().map(str::to_owned))
        .filter(|c| c != "help")
        .collect();
    assert!(
        list.len() >= 6 && list.contains(&"completions".to_owned()),
        "{help}"
    );
    list
}

/// The long flags `slidecast SUB --help` lists (`--help` included).
fn flags(sub: &str) -> Vec<String> {
    let help = stdout_of(&[sub, "--help"]);
    let mut out: Vec<String> = help
        .split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
        .filter(|w| w.starts_with("--") && w.len() > 2 && w.as_bytes()[2].is_ascii_lowercase())
        .map(str::to_owned)
        .collect();
    out.sort();
    out.dedup();
    assert!(out.contains(&"--help".to_owned()), "{sub}: {help}");
    out
}

/// What bash completes for the words `line` (the last one being typed), with the script sourced.
fn bash_complete(script: &Path, words: &[&str]) -> Vec<String> {
    let quoted: Vec<String> = words.iter().map(|w| format!("'{w}'")).collect();
    let program = format!(
        "source '{}'; COMP_WORDS=({}); COMP_CWORD={}; _slidecast slidecast '{}' '{}'; printf '%s\\n' \"${{COMPREPLY[@]}}\"",
        script.display(),
        quoted.join(" "),
        words.len() - 1,
        words[words.len() - 1],
        words[words.len().saturating_sub(2)],
    );
    let o = Command::new("bash")
        .arg("--norc")
        .arg("-c")
        .arg(&program)
        .output()
        .expect("bash");
    assert!(
        o.status.success(),
        "{program}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8(o.stdout)
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect()
}

#[test]
fn every_shell_s_script_names_every_subcommand_and_flag() {
    let subs = subcommands();
    let all: Vec<(String, Vec<String>)> = subs.iter().map(|s| (s.clone(), flags(s))).collect();
    for shell in ["bash", "zsh", "fish", "elvish", "powershell"] {
        let script = stdout_of(&["completions", shell]);
        for (sub, fl) in &all {
            assert!(script.contains(sub.as_str()), "{shell}: no {sub}");
            for f in fl {
                // fish writes a long flag as `-l name`
                let bare = f.trim_start_matches('-');
                assert!(
                    script.contains(f.as_str()) || script.contains(&format!("-l {bare}")),
                    "{shell}: no {f} of {sub}"
                );
            }
        }
    }
    assert_eq!(
        common::slidecast(["completions", "tcsh"]).status.code(),
        Some(2),
        "an unknown shell is a flag error"
    );
}

#[test]
fn bash_completes_subcommands_and_their_flags() {
    let dir = common::Dir::new();
    let script = dir.write("slidecast.bash", stdout_of(&["completions", "bash"]));
    let o = Command::new("bash")
        .arg("-n")
        .arg(&script)
        .output()
        .expect("bash");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let got = bash_complete(&script, &["slidecast", ""]);
    for sub in subcommands() {
        assert!(got.contains(&sub), "`slidecast <TAB>` lacks {sub}: {got:?}");
    }
    for sub in subcommands() {
        let got = bash_complete(&script, &["slidecast", &sub, "--"]);
        for f in flags(&sub) {
            assert!(
                got.contains(&f),
                "`slidecast {sub} --<TAB>` lacks {f}: {got:?}"
            );
        }
    }
    // a value list: --compress offers the three ways
    let got = bash_complete(&script, &["slidecast", "bake", "--compress", ""]);
    for c in ["none", "quantize", "meshopt"] {
        assert!(got.contains(&c.to_owned()), "--compress <TAB>: {got:?}");
    }
}

#[test]
fn man_pages_name_every_subcommand_and_flag_and_render_cleanly() {
    let dir = common::Dir::new();
    let out = dir.join("man");
    let report = stdout_of(&["man", "-o", out.to_str().unwrap()]);
    let subs = subcommands();
    let main = std::fs::read_to_string(out.join("slidecast.1")).unwrap();
    assert!(
        report.starts_with("wrote ") && report.contains("slidecast.1"),
        "{report}"
    );
    assert!(main.contains("\n.TH slidecast 1 "), "{main}");
    for sub in &subs {
        assert!(
            main.contains(&format!("slidecast\\-{sub}")),
            "slidecast.1 lacks {sub}"
        );
        let page = std::fs::read_to_string(out.join(format!("slidecast-{sub}.1")))
            .unwrap_or_else(|e| panic!("slidecast-{sub}.1: {e}"));
        for f in flags(sub) {
            // roff writes `-` as `\-`
            let roff = f.replace('-', "\\-");
            assert!(page.contains(&roff), "slidecast-{sub}.1 lacks {f}");
        }
    }
    let files = std::fs::read_dir(&out).unwrap().count();
    assert_eq!(files, subs.len() + 1, "one page each, no temporaries left");
    // without -o: slidecast.1 on stdout
    assert_eq!(stdout_of(&["man"]), main);
    let groff = ["/usr/bin/groff", "/usr/local/bin/groff"]
        .into_iter()
        .find(|p| Path::new(p).is_file());
    let Some(groff) = groff else {
        println!("skipped: groff not found (apt-get install groff)");
        return;
    };
    for entry in std::fs::read_dir(&out).unwrap() {
        let page = entry.unwrap().path();
        let o = Command::new(groff)
            .args(["-man", "-Tutf8", "-ww", "-z"])
            .arg(&page)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            o.status.success() && err.is_empty(),
            "{}: {err}",
            page.display()
        );
    }
}
