//! Wavefront `.mtl` material libraries, as far as the base colour goes: `newmtl`, `Kd`, `d`,
//! `Tr` and `map_Kd` (its options skipped, its file name possibly containing spaces, resolved
//! against the `.mtl`'s folder). Other statements are ignored.
//!
//! The MTL spec multiplies `map_Kd` by `Kd`, so `Kd` is the base colour factor; `d` is its alpha
//! (`Tr` = 1 - `d`; the later of the two wins).

use std::path::Path;

use super::MeshError;
use crate::surface::asset::ImageSource;

/// One `newmtl` block.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ObjMaterial {
    /// The `newmtl` name.
    pub(super) name: String,
    /// `Kd` and `d`; `[1, 1, 1, 1]` when not given.
    pub(super) base_color_factor: [f64; 4],
    /// `map_Kd`'s file, which exists.
    pub(super) map_kd: Option<ImageSource>,
    /// Texture options that change the UV mapping (`-o`, `-s`, `-t`), which are not applied.
    pub(super) warnings: Vec<String>,
}

/// `map_Kd` options (MTL spec, "Options for texture map statements") and how many arguments
/// each takes at least and at most.
const MAP_OPTIONS: &[(&str, usize, usize)] = &[
    ("-blendu", 1, 1),
    ("-blendv", 1, 1),
    ("-bm", 1, 1),
    ("-boost", 1, 1),
    ("-cc", 1, 1),
    ("-clamp", 1, 1),
    ("-imfchan", 1, 1),
    ("-mm", 2, 2),
    ("-o", 1, 3),
    ("-s", 1, 3),
    ("-t", 1, 3),
    ("-texres", 1, 1),
    ("-type", 1, 1),
];

/// The first whitespace-separated word of a line and the rest after it (not trimmed at the end).
pub(super) fn split_first_word(line: &str) -> (&str, &str) {
    let line = line.trim_start();
    match line.find(char::is_whitespace) {
        Some(i) => (&line[..i], &line[i..]),
        None => (line, ""),
    }
}

/// Reads the materials of one `.mtl` file; errors name the file and line.
pub(super) fn read_mtl(path: &Path) -> Result<Vec<ObjMaterial>, MeshError> {
    let bytes = std::fs::read(path).map_err(|e| MeshError::Unreadable {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })?;
    let folder = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let mut out: Vec<ObjMaterial> = Vec::new();
    for (k, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let err = |detail: String| MeshError::Parse {
            path: path.to_path_buf(),
            line: Some(k + 1),
            detail,
        };
        let line =
            std::str::from_utf8(raw).map_err(|_| err("the line is not UTF-8 text".into()))?;
        let (key, rest) = split_first_word(line);
        if key == "newmtl" {
            let name = rest.trim();
            if name.is_empty() {
                return Err(err("newmtl without a name".into()));
            }
            out.push(ObjMaterial {
                name: name.to_owned(),
                base_color_factor: [1.0; 4],
                map_kd: None,
                warnings: Vec::new(),
            });
            continue;
        }
        if !matches!(key, "Kd" | "d" | "Tr" | "map_Kd") {
            continue;
        }
        let Some(m) = out.last_mut() else {
            return Err(err(format!("{key} before any newmtl")));
        };
        match key {
            "Kd" => {
                let words: Vec<&str> = rest.split_whitespace().collect();
                let kd = numbers(&words, "Kd").map_err(err)?;
                if kd.len() != 3 {
                    return Err(err(format!(
                        "Kd: expected 3 numbers (r g b), found {}",
                        kd.len()
                    )));
                }
                m.base_color_factor[..3].copy_from_slice(&kd);
            }
            "d" | "Tr" => {
                let mut words: Vec<&str> = rest.split_whitespace().collect();
                if key == "d" && words.first() == Some(&"-halo") {
                    words.remove(0);
                }
                let a = numbers(&words, key).map_err(err)?;
                if a.len() != 1 {
                    return Err(err(format!("{key}: expected 1 number, found {}", a.len())));
                }
                m.base_color_factor[3] = if key == "d" { a[0] } else { 1.0 - a[0] };
            }
            _ => {
                let (file, warning) = map_file(rest).map_err(err)?;
                let mut file_path = folder.join(&file);
                if !file_path.is_file() && file.contains('\\') {
                    // A Windows exporter's separators.
                    file_path = folder.join(file.replace('\\', "/"));
                }
                if !file_path.is_file() {
                    return Err(err(format!(
                        "map_Kd: the image {} does not exist",
                        folder.join(&file).display()
                    )));
                }
                m.warnings
                    .extend(warning.map(|w| format!("material {}: {w}", m.name)));
                m.map_kd = Some(ImageSource::File(file_path));
            }
        }
    }
    Ok(out)
}

/// Finite numbers.
fn numbers(words: &[&str], what: &str) -> Result<Vec<f64>, String> {
    words
        .iter()
        .map(|w| match w.parse::<f64>() {
            Ok(x) if x.is_finite() => Ok(x),
            _ => Err(format!("{what}: {w:?} is not a finite number")),
        })
        .collect()
}

/// A `map_Kd` statement's file name, its options skipped, and a warning when an option changes
/// the UV mapping.
fn map_file(rest: &str) -> Result<(String, Option<String>), String> {
    let mut rest = rest.trim();
    let mut mapping = Vec::new();
    loop {
        let (word, after) = split_first_word(rest);
        let Some(&(opt, min, max)) = MAP_OPTIONS.iter().find(|o| o.0 == word) else {
            break;
        };
        rest = after.trim_start();
        let mut taken = 0;
        while taken < max {
            let (arg, after) = split_first_word(rest);
            let numeric = arg.parse::<f64>().is_ok();
            // Numeric options take numbers; the others (on / off, a channel) one word.
            let is_arg = if matches!(
                opt,
                "-o" | "-s" | "-t" | "-mm" | "-bm" | "-boost" | "-texres"
            ) {
                numeric
            } else {
                !arg.is_empty()
            };
            if !is_arg || (taken >= min && after.trim().is_empty()) {
                break;
            }
            taken += 1;
            rest = after.trim_start();
        }
        if taken < min {
            return Err(format!("map_Kd: option {opt} needs {min} argument(s)"));
        }
        if matches!(opt, "-o" | "-s" | "-t") {
            mapping.push(opt);
        }
    }
    let file = rest.trim_end();
    if file.is_empty() {
        return Err("map_Kd without a file name".to_owned());
    }
    let warning = (!mapping.is_empty()).then(|| {
        format!(
            "map_Kd option(s) {} (texture offset / scale / turbulence) are not applied",
            mapping.join(", ")
        )
    });
    Ok((file.to_owned(), warning))
}
