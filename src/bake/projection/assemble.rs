//! Turning lit pieces into one indexed mesh: shared vertices merged by key (so neighbouring
//! pieces share their border points bit for bit), normals turned towards the lamp, triangles
//! wound to agree with them, shading, and the error summary.

use rustc_hash::FxHashMap as HashMap;

use glam::DVec3;

use super::super::error::{UvVertex, summarize_f32};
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

/// Builds the output mesh piece by piece (so a frame's pieces need not all be held at once):
/// a vertex is written the first time its key is seen, working vertices looked up by index.
pub struct Assembler {
    /// Output index of each working vertex seen so far (`u32::MAX`: not yet).
    work: Vec<u32>,
    /// Output index of each other key seen so far.
    index: HashMap<VertexKey, u32>,
    mesh: BakedMesh,
    light: DVec3,
    brightness: f64,
}

impl Assembler {
    /// An empty mesh lit from `light` with shading brightness `brightness`, with room for
    /// about `triangles` triangles (reserved, so the lists are not copied as they grow; pages
    /// never written take no memory).
    pub fn new(light: DVec3, brightness: f64, triangles: usize) -> Self {
        let mut mesh = BakedMesh::default();
        mesh.triangles.reserve(triangles);
        mesh.vertices.reserve(triangles / 2 + 3);
        mesh.shade.reserve(triangles / 2 + 3);
        Assembler {
            work: Vec::new(),
            index: HashMap::default(),
            mesh,
            light,
            brightness,
        }
    }

    /// Room for `n` working vertices in the table of those seen (allocated once at its final
    /// size rather than grown as keys arrive; the outcome is the same).
    pub fn reserve_work(&mut self, n: usize) {
        if self.work.len() < n {
            self.work.resize(n, u32::MAX);
        }
    }

    /// Writes `v` (its normal turned towards the lamp) as a new output vertex; its index.
    fn push_vertex(&mut self, v: &UvVertex) -> u32 {
        let mut v = *v;
        if v.at.normal.dot(self.light - v.at.point) < 0.0 {
            v.at.normal = -v.at.normal;
        }
        self.mesh.vertices.push(v);
        self.mesh
            .shade
            .push(shade(self.brightness, self.light, &v.at));
        self.mesh.vertices.len() as u32 - 1
    }

    /// Adds the lit piece made of working triangle `tri` itself, its corners' output vertices
    /// made by `corner` (from the working vertex's index) only when first seen: the same as
    /// [`Assembler::add`] of the piece keyed [`VertexKey::Work`], without building the piece.
    pub fn add_work(&mut self, tri: [u32; 3], corner: impl Fn(u32) -> UvVertex) {
        let ids = tri.map(|k| {
            let slot = k as usize;
            if slot >= self.work.len() {
                self.work
                    .resize((slot + 1).max(2 * self.work.len()), u32::MAX);
            }
            match self.work[slot] {
                u32::MAX => {
                    let id = self.push_vertex(&corner(k));
                    self.work[slot] = id;
                    id
                }
                id => id,
            }
        });
        self.push_triangle(ids);
    }

    /// The output index of `key`, writing `v` (its normal turned towards the lamp) when new.
    fn vertex(&mut self, key: VertexKey, v: &UvVertex) -> u32 {
        let slot = match key {
            VertexKey::Work(k) => {
                let k = k as usize;
                if k >= self.work.len() {
                    self.work.resize((k + 1).max(2 * self.work.len()), u32::MAX);
                }
                if self.work[k] != u32::MAX {
                    return self.work[k];
                }
                None
            }
            _ => match self.index.get(&key) {
                Some(&i) => return i,
                None => Some(key),
            },
        };
        let id = self.push_vertex(v);
        match slot {
            None => {
                if let VertexKey::Work(k) = key {
                    self.work[k as usize] = id;
                }
            }
            Some(key) => {
                self.index.insert(key, id);
            }
        }
        id
    }

    /// Adds one lit piece; degenerate ones (two corners merged, or no area) are left out.
    pub fn add(&mut self, piece: &Piece) {
        let ids = [
            self.vertex(piece[0].0, &piece[0].1),
            self.vertex(piece[1].0, &piece[1].1),
            self.vertex(piece[2].0, &piece[2].1),
        ];
        self.push_triangle(ids);
    }

    /// Writes the triangle of output vertices `ids`, wound to agree with their normals; left
    /// out when degenerate (two corners merged, or no area).
    fn push_triangle(&mut self, ids: [u32; 3]) {
        if ids[0] == ids[1] || ids[1] == ids[2] || ids[2] == ids[0] {
            return;
        }
        let [a, b, c] = ids.map(|i| self.mesh.vertices[i as usize].at);
        let face = (b.point - a.point).cross(c.point - a.point);
        if face.length_squared() == 0.0 {
            return;
        }
        let normals = a.normal + b.normal + c.normal;
        self.mesh.triangles.push(if face.dot(normals) >= 0.0 {
            ids
        } else {
            [ids[0], ids[2], ids[1]]
        });
    }

    /// The mesh, with the error summary of its pieces' `samples` (texels, kept as f32) and
    /// the count of samples that fell back.
    pub fn finish(self, samples: &mut [f32], fallbacks: u64, stats: BakeStats) -> BakedMesh {
        let summary = summarize_f32(samples);
        self.finish_summarized(summary, fallbacks, stats)
    }

    /// [`Assembler::finish`] with the samples' max and p99 already summarized.
    pub fn finish_summarized(
        self,
        (max, p99): (f64, f64),
        fallbacks: u64,
        mut stats: BakeStats,
    ) -> BakedMesh {
        let mut mesh = self.mesh;
        stats.error_fallbacks += fallbacks;
        stats.error_max = max;
        stats.error_p99 = p99;
        stats.triangles = mesh.triangles.len();
        mesh.stats = stats;
        mesh
    }
}
