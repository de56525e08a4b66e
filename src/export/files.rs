//! File handling for the glTF writer: atomic replacement of output files, the GLB container,
//! and safe file names / URIs for the files written beside a `.gltf`.
//!
//! Atomicity: every file is first written in full (and synced) to a hidden temporary file in the
//! destination's own directory, then renamed over the destination; renaming within one
//! directory is atomic on POSIX file systems. [`Staging`] writes all temporaries before the first
//! rename and renames the main file last, so a failure while writing leaves every existing output
//! untouched and no partial file behind (temporaries are removed when `Staging` is dropped).
//!
//! A `.gltf` is several files, which no one rename replaces together. Its resources (the `.bin`
//! and the images) are therefore named after their content ([`resource_name`]: a 64-bit
//! FNV-1a tag of the bytes), so a new bake's resources never replace an old one's (a resource
//! of the same name holds the same bytes): they are renamed into place first, the `.gltf`
//! last, and only then are the resources the old `.gltf` named and the new one does not removed
//! ([`old_resources`], [`remove_stale`]). Until the `.gltf`'s rename the old `.gltf` and its
//! resources are whole; after it the new ones are. A failure at any rename removes the new
//! resources already renamed that were not there before ([`Staging::commit_with`]).
//!
//! Names fit the file-name limit of common file systems, [`NAME_MAX`] bytes: temporaries and
//! resources cut the part of the name taken from the output or the slide ([`fit_name`]).
//!
//! Every temporary that exists is listed ([`remove_temporaries_for_exit`]), so that an
//! interrupted process (SIGINT, SIGTERM) removes them before it exits.

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use super::ExportError;

/// GLB header magic, `"glTF"` little-endian.
const GLB_MAGIC: u32 = 0x4654_6C67;
/// GLB container version.
const GLB_VERSION: u32 = 2;
/// Chunk type of the JSON chunk, `"JSON"`.
const CHUNK_JSON: u32 = 0x4E4F_534A;
/// Chunk type of the binary chunk, `"BIN\0"`.
const CHUNK_BIN: u32 = 0x004E_4942;

/// The most bytes in one file name on common file systems (ext4, XFS, Btrfs, APFS; NTFS counts
/// 255 UTF-16 units, which a name of 255 bytes never exceeds).
pub const NAME_MAX: usize = 255;

/// The largest old `.gltf` read to find the resources it names (a bigger one is left alone, and
/// so are its resources).
pub const OLD_GLTF_MAX_BYTES: u64 = 64 << 20;

/// Distinguishes temporaries made by one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Every temporary that exists now (created and neither renamed nor removed).
static LIVE_TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE_TEMPORARIES.lock().unwrap_or_else(|e| e.into_inner())
}

fn forget_temporary(tmp: &Path) {
    let mut l = live();
    if let Some(i) = l.iter().position(|p| p == tmp) {
        l.swap_remove(i);
    }
}

/// Removes every temporary this process has open, and keeps the list locked so that no new one
/// is made: for a signal handler that then exits the process (without running destructors).
/// Returns how many were removed. Never returns the lock: call it only on the way out.
pub fn remove_temporaries_for_exit() -> usize {
    let mut l = live();
    let n = l.iter().filter(|p| fs::remove_file(p).is_ok()).count();
    l.clear();
    // Held until the process exits: a temporary is created under this lock (`Staging::stage`),
    // so none can appear after the removal.
    std::mem::forget(l);
    n
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ExportError + '_ {
    move |source| ExportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// `base` cut at a character boundary so that `base` and `suffix` together take at most
/// [`NAME_MAX`] bytes (`suffix` itself is kept whole; it is short).
pub fn fit_name(base: &str, suffix: &str) -> String {
    fit_within(base, suffix, NAME_MAX)
}

/// [`fit_name`] within `limit` bytes.
fn fit_within(base: &str, suffix: &str, limit: usize) -> String {
    let mut cut = base.len().min(limit.saturating_sub(suffix.len()));
    while !base.is_char_boundary(cut) {
        cut -= 1;
    }
    format!("{}{suffix}", &base[..cut])
}

/// 64-bit FNV-1a of `bytes` as 16 hex digits: names a resource by its content.
pub fn content_tag(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The file name of a resource written beside a `.gltf`: `<base>.<content tag>.<ext>`, `base`
/// cut to fit [`NAME_MAX`].
pub fn resource_name(base: &str, bytes: &[u8], ext: &str) -> String {
    fit_name(base, &format!(".{}.{ext}", content_tag(bytes)))
}

/// One file written to a temporary, waiting to be renamed to `dest`.
struct Pending {
    tmp: PathBuf,
    dest: PathBuf,
    /// Renamed to `dest`.
    done: bool,
    /// `dest` did not exist before the rename (so a rolled-back commit removes it).
    created: bool,
}

/// Files staged for an atomic replacement; see the module doc.
#[derive(Default)]
pub struct Staging {
    files: Vec<Pending>,
}

/// A temporary's name beside `file_name`: `.<file_name>.<pid>.<n>.tmp`, the file name cut to
/// fit [`NAME_MAX`].
fn temporary_name(file_name: &str, n: u64) -> String {
    let suffix = format!(".{}.{n}.tmp", std::process::id());
    format!(".{}", fit_within(file_name, &suffix, NAME_MAX - 1))
}

impl Staging {
    /// A staging area with nothing in it.
    pub fn new() -> Self {
        Self::default()
    }

    /// Writes `bytes` to a fresh temporary beside `dest` (creating the directory if missing) and
    /// syncs it. Files are renamed in the order they were staged: stage the main file last.
    pub fn stage(&mut self, dest: &Path, bytes: &[u8]) -> Result<(), ExportError> {
        let dir = match dest.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        fs::create_dir_all(&dir).map_err(io_err(&dir))?;
        let file_name = dest
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".to_owned());
        let (tmp, mut file) = loop {
            let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
            let tmp = dir.join(temporary_name(&file_name, n));
            // Created and listed under the list's lock, so that a signal handler removing the
            // listed temporaries (`remove_temporaries_for_exit`) sees every one that exists.
            let mut listed = live();
            match fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&tmp)
            {
                Ok(f) => {
                    listed.push(tmp.clone());
                    break (tmp, f);
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                // named by the output the user asked for, not by the hidden temporary
                Err(e) => {
                    return Err(ExportError::Io {
                        path: dest.to_path_buf(),
                        source: e,
                    });
                }
            }
        };
        // Registered before writing so that Drop removes it if the write fails.
        self.files.push(Pending {
            tmp: tmp.clone(),
            dest: dest.to_path_buf(),
            done: false,
            created: false,
        });
        file.write_all(bytes).map_err(io_err(dest))?;
        file.sync_all().map_err(io_err(dest))?;
        Ok(())
    }

    /// Renames every staged temporary to its destination, in staging order.
    pub fn commit(self) -> Result<(), ExportError> {
        self.commit_with(&mut |_| Ok(()))
    }

    /// [`Staging::commit`], calling `before_rename(dest)` before each rename; an error from it
    /// fails the commit as the rename's own would (the tests inject failures with it). On any
    /// failure the files already renamed that did not exist before are removed again, so the
    /// directory holds what it held before (see the module doc).
    pub fn commit_with(
        mut self,
        before_rename: &mut dyn FnMut(&Path) -> std::io::Result<()>,
    ) -> Result<(), ExportError> {
        for k in 0..self.files.len() {
            let p = &mut self.files[k];
            let existed = fs::symlink_metadata(&p.dest).is_ok();
            let renamed = before_rename(&p.dest).and_then(|()| fs::rename(&p.tmp, &p.dest));
            if let Err(e) = renamed {
                let dest = p.dest.clone();
                for q in &self.files[..k] {
                    if q.created {
                        let _ = fs::remove_file(&q.dest);
                    }
                }
                return Err(ExportError::Io {
                    path: dest,
                    source: e,
                });
            }
            forget_temporary(&p.tmp);
            p.done = true;
            p.created = !existed;
        }
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        for p in &self.files {
            if !p.done {
                let _ = fs::remove_file(&p.tmp);
                forget_temporary(&p.tmp);
            }
        }
    }
}

/// The resources an existing `.gltf` at `path` names that a slidecast bake to `path` would
/// have written: relative URIs of its buffers and images that name a file in the same folder
/// whose name starts with the `.gltf`'s stem and then `.` or `_`. Empty when there is no such
/// `.gltf` or it cannot be read (over [`OLD_GLTF_MAX_BYTES`], not JSON): then nothing is removed.
pub fn old_resources(path: &Path) -> Vec<PathBuf> {
    let Some(stem) = path.file_stem().and_then(|s| s.to_str()) else {
        return Vec::new();
    };
    let dir = path.parent().unwrap_or(Path::new(""));
    let json: serde_json::Value = match fs::metadata(path) {
        Ok(m) if m.is_file() && m.len() <= OLD_GLTF_MAX_BYTES => {
            match fs::read(path).map(|b| serde_json::from_slice(&b)) {
                Ok(Ok(v)) => v,
                _ => return Vec::new(),
            }
        }
        _ => return Vec::new(),
    };
    let uris = ["buffers", "images"].into_iter().flat_map(|k| {
        json.get(k)
            .and_then(|a| a.as_array())
            .into_iter()
            .flatten()
            .filter_map(|e| e.get("uri").and_then(|u| u.as_str()))
    });
    uris.filter_map(uri_decode)
        .filter(|name| {
            !name.contains(['/', '\\'])
                && name
                    .strip_prefix(stem)
                    .is_some_and(|rest| rest.starts_with(['.', '_']))
        })
        .map(|name| dir.join(name))
        .collect()
}

/// Removes the files of `old` that are not in `new` (after a `.gltf`'s rename: its old
/// resources); errors are ignored (the new output is complete either way).
pub fn remove_stale(old: &[PathBuf], new: &[PathBuf]) {
    for p in old {
        if !new.contains(p) {
            let _ = fs::remove_file(p);
        }
    }
}

/// The file name a relative URI reference written by [`uri_encode`] names: percent-decoded;
/// `None` for a `data:` URI, anything with a scheme or a query, or bad escapes or UTF-8.
fn uri_decode(uri: &str) -> Option<String> {
    if uri.contains([':', '?', '#']) {
        return None;
    }
    crate::surface::mesh_io::percent_decode(uri)
}

/// Pads `bytes` with `fill` to a multiple of 4.
pub fn pad4(bytes: &mut Vec<u8>, fill: u8) {
    while !bytes.len().is_multiple_of(4) {
        bytes.push(fill);
    }
}

/// The GLB container: 12-byte header, a JSON chunk (padded with spaces), and a BIN chunk (padded
/// with zeros) when `bin` is not empty.
pub fn glb(json: &[u8], bin: &[u8]) -> Result<Vec<u8>, ExportError> {
    let mut json = json.to_vec();
    pad4(&mut json, b' ');
    let mut bin = bin.to_vec();
    pad4(&mut bin, 0);
    let total = 12
        + 8
        + json.len() as u64
        + if bin.is_empty() {
            0
        } else {
            8 + bin.len() as u64
        };
    let too_large = || ExportError::TooLarge {
        what: format!("a GLB of {total} bytes (the limit is 4 GiB)"),
    };
    let total32 = u32::try_from(total).map_err(|_| too_large())?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(&GLB_MAGIC.to_le_bytes());
    out.extend_from_slice(&GLB_VERSION.to_le_bytes());
    out.extend_from_slice(&total32.to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(&bin);
    }
    Ok(out)
}

/// Percent-encodes everything but RFC 3986's unreserved characters, so that any file name is a
/// valid relative URI reference.
pub fn uri_encode(name: &str) -> String {
    let mut out = String::with_capacity(name.len());
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'-' | b'.' | b'_' | b'~') {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// A file-name-safe version of `name`: ASCII letters, digits, `-` and `_` are kept, everything
/// else becomes `_`; an empty result becomes `"image"`.
pub fn sanitize(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect();
    if s.is_empty() { "image".to_owned() } else { s }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn glb_layout_is_aligned_and_sized() {
        let g = glb(b"{\"a\":1}", &[1, 2, 3, 4, 5]).unwrap();
        assert_eq!(g.len() % 4, 0);
        assert_eq!(
            u32::from_le_bytes(g[8..12].try_into().unwrap()) as usize,
            g.len()
        );
        let json_len = u32::from_le_bytes(g[12..16].try_into().unwrap()) as usize;
        assert_eq!(json_len, 8, "7 bytes of JSON padded to 8");
        assert_eq!(g[20 + 7], b' ');
        let bin_len = u32::from_le_bytes(g[20 + json_len..24 + json_len].try_into().unwrap());
        assert_eq!(bin_len, 8);
        // Without binary data there is no BIN chunk.
        assert_eq!(glb(b"{}", &[]).unwrap().len(), 12 + 8 + 4);
    }

    #[test]
    fn uri_encoding_escapes_reserved_and_non_ascii() {
        assert_eq!(uri_encode("a b:c/ä.bin"), "a%20b%3Ac%2F%C3%A4.bin");
        assert_eq!(uri_encode("wave_sky-1.png"), "wave_sky-1.png");
        assert_eq!(sanitize("p1: sky/ä"), "p1__sky__");
        assert_eq!(sanitize(""), "image");
    }

    #[test]
    fn failed_staging_leaves_old_file_and_no_temporaries() {
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join("a.bin");
        fs::write(&dest, b"old").unwrap();
        {
            let mut s = Staging::new();
            s.stage(&dest, b"new").unwrap();
            // dropped without commit
        }
        assert_eq!(fs::read(&dest).unwrap(), b"old");
        assert_eq!(
            fs::read_dir(dir.path()).unwrap().count(),
            1,
            "temporary left behind"
        );
        let mut s = Staging::new();
        s.stage(&dest, b"new").unwrap();
        s.commit().unwrap();
        assert_eq!(fs::read(&dest).unwrap(), b"new");
        assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
    }

    /// Every file in `dir` with its bytes.
    fn contents(dir: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
        fs::read_dir(dir)
            .unwrap()
            .map(|e| {
                let e = e.unwrap();
                (
                    e.file_name().to_string_lossy().into_owned(),
                    fs::read(e.path()).unwrap(),
                )
            })
            .collect()
    }

    #[test]
    fn a_failure_at_any_rename_leaves_the_folder_as_it_was() {
        let dir = tempfile::tempdir().unwrap();
        fs::write(dir.path().join("a.1.bin"), b"old bin").unwrap();
        fs::write(dir.path().join("a.gltf"), b"old gltf").unwrap();
        let before = contents(dir.path());
        for fail_at in 0..3 {
            let mut s = Staging::new();
            s.stage(&dir.path().join("a.2.bin"), b"new bin").unwrap();
            s.stage(&dir.path().join("a_x.2.png"), b"new png").unwrap();
            s.stage(&dir.path().join("a.gltf"), b"new gltf").unwrap();
            let mut k = 0;
            let e = s.commit_with(&mut |_| {
                k += 1;
                if k - 1 == fail_at {
                    Err(std::io::Error::other("injected"))
                } else {
                    Ok(())
                }
            });
            assert!(e.is_err());
            assert_eq!(contents(dir.path()), before, "failure at rename {fail_at}");
            assert!(
                !live().iter().any(|p| p.starts_with(dir.path())),
                "temporaries still listed"
            );
        }
        // a resource that was there already (same name, same bytes) is not removed on failure
        fs::write(dir.path().join("a.2.bin"), b"new bin").unwrap();
        let before = contents(dir.path());
        let mut s = Staging::new();
        s.stage(&dir.path().join("a.2.bin"), b"new bin").unwrap();
        s.stage(&dir.path().join("a.gltf"), b"new gltf").unwrap();
        let mut k = 0;
        assert!(
            s.commit_with(&mut |_| {
                k += 1;
                if k == 2 {
                    Err(std::io::Error::other("injected"))
                } else {
                    Ok(())
                }
            })
            .is_err()
        );
        assert_eq!(contents(dir.path()), before);
    }

    #[test]
    fn names_fit_the_file_name_limit() {
        let long = "ä".repeat(200); // 400 bytes
        let t = temporary_name(&long, u64::MAX);
        assert!(
            t.len() <= NAME_MAX && t.starts_with(".ä") && t.ends_with(".tmp"),
            "{t}"
        );
        let r = resource_name(&long, b"bytes", "png");
        assert!(r.len() <= NAME_MAX && r.ends_with(".png"), "{r}");
        assert_eq!(resource_name("s", b"", "bin"), "s.cbf29ce484222325.bin");
        assert_ne!(content_tag(b"a"), content_tag(b"b"));
        // short names are kept whole
        assert_eq!(fit_name("abc", ".bin"), "abc.bin");
        let dir = tempfile::tempdir().unwrap();
        let dest = dir.path().join(format!("{}.gltf", "n".repeat(250)));
        let mut s = Staging::new();
        s.stage(&dest, b"x").unwrap();
        s.commit().unwrap();
        assert_eq!(fs::read(&dest).unwrap(), b"x");
    }

    #[test]
    fn old_resources_are_the_relative_ones_named_after_the_stem() {
        let dir = tempfile::tempdir().unwrap();
        let gltf = dir.path().join("my out.gltf");
        fs::write(
            &gltf,
            r#"{"buffers":[{"uri":"my%20out.0123.bin"},{"uri":"data:application/octet-stream;base64,AA=="}],
               "images":[{"uri":"my%20out_card.77.png"},{"uri":"other.png"},{"uri":"../my out_x.png"}]}"#,
        )
        .unwrap();
        let names: Vec<String> = old_resources(&gltf)
            .iter()
            .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["my out.0123.bin", "my out_card.77.png"]);
        fs::write(&gltf, b"not json").unwrap();
        assert!(old_resources(&gltf).is_empty());
        assert!(old_resources(&dir.path().join("missing.gltf")).is_empty());
    }
}
