//! File handling for the glTF writer: atomic replacement of output files, the GLB container,
//! and safe file names / URIs for the files written beside a `.gltf`.
//!
//! Atomicity: every file is first written in full (and synced) to a hidden temporary file in the
//! destination's own directory, then renamed over the destination; renaming within one
//! directory is atomic on POSIX file systems. [`Staging`] writes all temporaries before the first
//! rename and renames the main file last, so a failure while writing leaves every existing output
//! untouched and no partial file behind (temporaries are removed when `Staging` is dropped).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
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

/// Distinguishes temporaries made by one process.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> ExportError + '_ {
    move |source| ExportError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// One file written to a temporary, waiting to be renamed to `dest`.
struct Pending {
    tmp: PathBuf,
    dest: PathBuf,
    done: bool,
}

/// Files staged for an atomic replacement; see the module doc.
#[derive(Default)]
pub struct Staging {
    files: Vec<Pending>,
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
            let tmp = dir.join(format!(".{file_name}.{}.{n}.tmp", std::process::id()));
            match fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&tmp)
            {
                Ok(f) => break (tmp, f),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => {
                    return Err(ExportError::Io {
                        path: tmp,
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
        });
        file.write_all(bytes).map_err(io_err(&tmp))?;
        file.sync_all().map_err(io_err(&tmp))?;
        Ok(())
    }

    /// Renames every staged temporary to its destination, in staging order.
    pub fn commit(mut self) -> Result<(), ExportError> {
        for p in &mut self.files {
            fs::rename(&p.tmp, &p.dest).map_err(io_err(&p.dest))?;
            p.done = true;
        }
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        for p in &self.files {
            if !p.done {
                let _ = fs::remove_file(&p.tmp);
            }
        }
    }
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
}
