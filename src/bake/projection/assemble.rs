//! Turning lit pieces into one indexed mesh: shared vertices merged by key (so neighbouring
//! pieces share their border points bit for bit), normals turned towards the lamp, triangles
//! wound to agree with them, shading, and the error summary.

use rustc_hash::FxHashMap as HashMap;

use glam::DVec3;

use super::super::error::{UvVertex, summarize};
use super::super::refine::EdgeKey;
use super::super::{BakeStats, BakedMesh, shade};

/// Identity of a piece's vertex, so the same point made by two pieces is written once.
#[derive(Clone, Copy, Debug, Hash, PartialEq, Eq, PartialOrd, Ord)]
pub enum VertexKey {
    /// A vertex of the working triangulation.
    Work(u32),
    /// A border point on a working edge, on the side of the edge's `side` end (0 = smaller index).
    Cut(EdgeKey, u8),
    /// A point made from others (clip and border points of the surface method): a hash of the
    /// keys it was made from, so two triangles making it from the same shared edge agree.
    Derived(u64),
}

/// A lit triangle with its vertices' keys.
pub type Piece = [(VertexKey, UvVertex); 3];

/// Builds the output mesh from all pieces of one frame, with the error summary of their
/// `samples` (texels) and the count of samples that fell back.
pub fn assemble(
    pieces: &[Piece],
    samples: &mut [f64],
    fallbacks: u64,
    light: DVec3,
    brightness: f64,
    mut stats: BakeStats,
) -> BakedMesh {
    let mut index: HashMap<VertexKey, u32> = HashMap::default();
    let mut mesh = BakedMesh::default();
    stats.error_fallbacks += fallbacks;
    for piece in pieces {
        let ids = piece.map(|(key, v)| {
            *index.entry(key).or_insert_with(|| {
                let mut v = v;
                if v.at.normal.dot(light - v.at.point) < 0.0 {
                    v.at.normal = -v.at.normal;
                }
                mesh.vertices.push(v);
                mesh.shade.push(shade(brightness, light, &v.at));
                mesh.vertices.len() as u32 - 1
            })
        });
        if ids[0] == ids[1] || ids[1] == ids[2] || ids[2] == ids[0] {
            continue;
        }
        let [a, b, c] = ids.map(|i| mesh.vertices[i as usize].at);
        let face = (b.point - a.point).cross(c.point - a.point);
        if face.length_squared() == 0.0 {
            continue;
        }
        let normals = a.normal + b.normal + c.normal;
        mesh.triangles.push(if face.dot(normals) >= 0.0 {
            ids
        } else {
            [ids[0], ids[2], ids[1]]
        });
    }
    let (max, p99) = summarize(samples);
    stats.error_max = max;
    stats.error_p99 = p99;
    stats.triangles = mesh.triangles.len();
    mesh.stats = stats;
    mesh
}
