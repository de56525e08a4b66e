//! The OBJ reader behind [`super::load_mesh`]: tobj, with its errors given the file's line.

use std::fs::File;
use std::io::{self, BufRead, BufReader, Read};
use std::path::Path;

use glam::DVec3;

use super::{MeshError, RawMesh};

/// A `BufRead` that counts the line ends consumed, so that a line-local tobj error can be given
/// its line: tobj reads the file line by line and stops right after the offending line.
struct LineCounter<R> {
    inner: R,
    newlines: usize,
    /// Whether bytes after the last newline were consumed (a last line without a newline).
    partial: bool,
}

impl<R: BufRead> Read for LineCounter<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        self.count(&buf[..n]);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for LineCounter<R> {
    fn fill_buf(&mut self) -> io::Result<&[u8]> {
        self.inner.fill_buf()
    }
    fn consume(&mut self, amt: usize) {
        if let Ok(buf) = self.inner.fill_buf() {
            let end = amt.min(buf.len());
            let (nl, last) = count_newlines(&buf[..end]);
            self.newlines += nl;
            if end > 0 {
                self.partial = !last;
            }
        }
        self.inner.consume(amt);
    }
}

impl<R> LineCounter<R> {
    fn count(&mut self, bytes: &[u8]) {
        let (nl, last) = count_newlines(bytes);
        self.newlines += nl;
        if !bytes.is_empty() {
            self.partial = !last;
        }
    }
    /// The 1-based number of the line read last.
    fn current_line(&self) -> usize {
        self.newlines + usize::from(self.partial)
    }
}

/// Number of `\n` in `bytes`, and whether its last byte is one.
fn count_newlines(bytes: &[u8]) -> (usize, bool) {
    (
        bytes.iter().filter(|&&b| b == b'\n').count(),
        bytes.last() == Some(&b'\n'),
    )
}

// `f64::from` is a no-op when tobj's `use_f64` feature is on, a widening from f32 when it is off.
#[allow(clippy::useless_conversion)]
pub(super) fn read_obj(path: &Path) -> Result<RawMesh, MeshError> {
    let file = File::open(path).map_err(|e| MeshError::Unreadable {
        path: path.to_path_buf(),
        detail: e.to_string(),
    })?;
    let mut reader = LineCounter {
        inner: BufReader::new(file),
        newlines: 0,
        partial: false,
    };
    // `..Default::default()` covers the fields that tobj's optional features add.
    #[allow(clippy::needless_update)]
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ignore_points: true,
        ignore_lines: true,
        ..Default::default()
    };
    // Materials do not matter here: `mtllib` files are not even opened.
    let loaded = tobj::load_obj_buf(&mut reader, &options, |_| {
        Err(tobj::LoadError::GenericFailure)
    });
    let models = match loaded {
        Ok((models, _materials)) => models,
        Err(e) => return Err(obj_error(path, e, reader.current_line())),
    };
    let mut raw = RawMesh {
        normals: Some(Vec::new()),
        ..RawMesh::default()
    };
    for model in &models {
        let m = &model.mesh;
        let base = raw.positions.len() as u64;
        let count = m.positions.len() / 3;
        raw.positions.extend(
            m.positions
                .chunks_exact(3)
                .map(|p| DVec3::new(f64::from(p[0]), f64::from(p[1]), f64::from(p[2]))),
        );
        raw.triangles.extend(m.indices.chunks_exact(3).map(|t| {
            [
                base + u64::from(t[0]),
                base + u64::from(t[1]),
                base + u64::from(t[2]),
            ]
        }));
        // With `single_index`, normals are per vertex if every face vertex had one.
        let has_normals = m.normals.len() == 3 * count;
        match (&mut raw.normals, has_normals) {
            (Some(normals), true) => normals.extend(
                m.normals
                    .chunks_exact(3)
                    .map(|n| DVec3::new(f64::from(n[0]), f64::from(n[1]), f64::from(n[2]))),
            ),
            (normals, _) => *normals = None,
        }
    }
    Ok(raw)
}

/// Maps a tobj error to a [`MeshError`]; `line` is where the reader stopped.
fn obj_error(path: &Path, e: tobj::LoadError, line: usize) -> MeshError {
    use tobj::LoadError as E;
    let path = path.to_path_buf();
    match e {
        E::OpenFileFailed => MeshError::Unreadable {
            path,
            detail: e.to_string(),
        },
        E::FaceVertexOutOfBounds
        | E::FaceNormalOutOfBounds
        | E::FaceTexCoordOutOfBounds
        | E::FaceColorOutOfBounds => MeshError::IndexOutOfRange {
            path,
            detail: e.to_string(),
        },
        // Errors found while parsing one line: the reader stopped right after it.
        E::PositionParseError
        | E::ScalingByZeroError
        | E::ColorParseError
        | E::NormalParseError
        | E::TexcoordParseError
        | E::FaceParseError
        | E::UnrecognizedCharacter => MeshError::Parse {
            path,
            line: Some(line.max(1)),
            detail: e.to_string(),
        },
        E::ReadError => MeshError::Parse {
            path,
            line: Some(line.max(1)),
            detail: "read error (the file is not UTF-8 text, or reading it failed)".to_owned(),
        },
        _ => MeshError::Parse {
            path,
            line: None,
            detail: e.to_string(),
        },
    }
}
