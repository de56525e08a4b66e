//! `--set KEY=VALUE` overrides of a scene's text, applied before the checks (so an override is
//! checked like the file's own keys).
//!
//! `KEY` is a dotted path: `output.tolerance`, `eye.fov`, or `projector.0.intensity` (a table
//! of an array, 0-based, as `[[projector]]` rows are numbered in messages). `VALUE` is a TOML
//! value (`0.25`, `true`, `[0, 0, 1]`, `"0.5*t"`); a bare word that is not one is taken as a
//! string (`output.compress=quantize`). A key the scene format does not have is an error that
//! names it and the keys there are, before anything else is read.

use toml::{Table, Value};

use super::raw::RawScene;

/// Why an override could not be applied.
#[derive(Debug, thiserror::Error)]
pub enum OverrideError {
    /// Not `KEY=VALUE`, or an empty key segment.
    #[error("--set {set:?}: expected KEY=VALUE, e.g. output.tolerance=0.25")]
    Syntax {
        /// The override as given.
        set: String,
    },
    /// The scene format has no such key (or the value has the wrong type for it).
    #[error("--set {set:?}: {message}")]
    Key {
        /// The override as given.
        set: String,
        /// What the scene format says, with the keys there are.
        message: String,
    },
    /// The path runs through a value that is not a table, or an index past the array.
    #[error("--set {set:?}: {message}")]
    Path {
        /// The override as given.
        set: String,
        /// What is in the way.
        message: String,
    },
    /// The scene text itself is not TOML (the checks would say so too, with its line).
    #[error("{0}")]
    Text(String),
}

/// One parsed override: the key's segments and the value.
fn parse_set(set: &str) -> Result<(Vec<String>, Value), OverrideError> {
    let syntax = || OverrideError::Syntax {
        set: set.to_owned(),
    };
    let (key, value) = set.split_once('=').ok_or_else(syntax)?;
    let path: Vec<String> = key.trim().split('.').map(|s| s.trim().to_owned()).collect();
    if path.iter().any(String::is_empty) {
        return Err(syntax());
    }
    let value = value.trim();
    let parsed = toml::from_str::<Table>(&format!("v = {value}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| Value::String(value.to_owned()));
    Ok((path, parsed))
}

/// Checks that `path` = `value` is a key of the scene format, by reading a scene that holds only
/// it (the format's own unknown-key check names the key and the keys there are).
fn check_key(set: &str, path: &[String], value: &Value) -> Result<(), OverrideError> {
    let mut v = value.clone();
    for (i, seg) in path.iter().enumerate().rev() {
        v = match seg.parse::<usize>() {
            Ok(_) if i > 0 => Value::Array(vec![v]),
            _ => Value::Table(Table::from_iter([(seg.clone(), v)])),
        };
    }
    let key = |message: String| OverrideError::Key {
        set: set.to_owned(),
        message,
    };
    let text = toml::to_string(&v).map_err(|e| key(e.to_string()))?;
    toml::from_str::<RawScene>(&text)
        .map(|_| ())
        .map_err(|e| key(e.message().trim().to_owned()))
}

/// Sets `path` to `value` in `table`, making the tables on the way.
fn set_in(
    table: &mut Table,
    set: &str,
    path: &[String],
    value: Value,
) -> Result<(), OverrideError> {
    let err = |message: String| OverrideError::Path {
        set: set.to_owned(),
        message,
    };
    let (last, parents) = path.split_last().expect("a key has a segment");
    let mut at: &mut Value = table
        .entry(parents.first().unwrap_or(last).clone())
        .or_insert_with(|| Value::Table(Table::new()));
    if parents.is_empty() {
        *at = value;
        return Ok(());
    }
    for seg in parents[1..].iter().chain([last]) {
        let here = at;
        at = match (seg.parse::<usize>(), here) {
            (Ok(i), Value::Array(a)) => {
                let n = a.len();
                a.get_mut(i)
                    .ok_or_else(|| err(format!("index {i}, but there are {n}")))?
            }
            (_, Value::Table(t)) => t
                .entry(seg.clone())
                .or_insert_with(|| Value::Table(Table::new())),
            (_, other) => {
                return Err(err(format!(
                    "{seg:?} is inside a {}, not a table",
                    other.type_str()
                )));
            }
        };
    }
    *at = value;
    Ok(())
}

/// The scene text with every override of `sets` applied, in order (see the module doc). With
/// no overrides the text is returned as it is; with some, it is written anew (comments gone, so
/// a later message's line numbers count in that text).
pub fn apply_overrides(text: &str, sets: &[String]) -> Result<String, OverrideError> {
    if sets.is_empty() {
        return Ok(text.to_owned());
    }
    let mut table: Table = toml::from_str(text).map_err(|e| OverrideError::Text(e.to_string()))?;
    for set in sets {
        let (path, value) = parse_set(set)?;
        check_key(set, &path, &value)?;
        set_in(&mut table, set, &path, value)?;
    }
    toml::to_string(&table).map_err(|e| OverrideError::Text(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str =
        "[output]\nframes = 3\n\n[[projector]]\nname = \"a\"\n\n[[projector]]\nname = \"b\"\n";

    #[test]
    fn overrides_set_new_and_existing_keys() {
        let sets = [
            "output.tolerance=0.25".to_owned(),
            "output.frames = 5".to_owned(),
            "projector.1.intensity=20".to_owned(),
            "output.compress=quantize".to_owned(),
            "eye.up=[0, 1, 0]".to_owned(),
        ];
        let t: Table = toml::from_str(&apply_overrides(TEXT, &sets).unwrap()).unwrap();
        assert_eq!(t["output"]["tolerance"].as_float(), Some(0.25));
        assert_eq!(t["output"]["frames"].as_integer(), Some(5));
        assert_eq!(t["output"]["compress"].as_str(), Some("quantize"));
        assert_eq!(t["projector"][1]["intensity"].as_integer(), Some(20));
        assert!(t["projector"][0].get("intensity").is_none());
        assert_eq!(t["eye"]["up"][1].as_integer(), Some(1));
    }

    #[test]
    fn a_typo_names_the_key_and_the_keys_there_are() {
        let e = apply_overrides(TEXT, &["output.tolerence=0.25".to_owned()]).unwrap_err();
        let m = e.to_string();
        assert!(matches!(e, OverrideError::Key { .. }), "{m}");
        assert!(m.contains("tolerence") && m.contains("tolerance"), "{m}");
        let e = apply_overrides(TEXT, &["projector.0.intensty=1".to_owned()]).unwrap_err();
        assert!(e.to_string().contains("intensty"), "{e}");
        for bad in ["output.tolerance", "=3", "output..x=1"] {
            let e = apply_overrides(TEXT, &[bad.to_owned()]).unwrap_err();
            assert!(matches!(e, OverrideError::Syntax { .. }), "{bad}: {e}");
        }
        let e = apply_overrides(TEXT, &["projector.5.intensity=1".to_owned()]).unwrap_err();
        assert!(e.to_string().contains("index 5, but there are 2"), "{e}");
        assert_eq!(apply_overrides(TEXT, &[]).unwrap(), TEXT);
    }
}
