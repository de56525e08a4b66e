//! The memory a bake will need, estimated from the checked scene before any work, and the
//! budget it must fit: a scene whose estimate exceeds the budget is bad input (exit 2), refused
//! in the time it takes to add up the estimate, with the key that drives it.
//!
//! **The estimate** ([`Scene::estimate`]) counts what a bake certainly holds, from the sizes of
//! the structures it fills, so it is a lower bound of the bake's peak (the working meshes of
//! refinement, the allocator's overhead and the rest come on top):
//!
//! - every frame's pose is held for the whole bake: for each frame, each graph or quartic
//!   surface's height bounds ([`HeightBounds::estimated_bytes`]) and each mesh surface's copy of
//!   its triangles;
//! - the largest single build of height bounds (its lattice and curvatures, freed after);
//! - each baked item's starting mesh (its `resolution` grid, or the surface's tessellation for
//!   `method = "surface"`), as written (`f64` positions, normals, UVs, colours and indices), once
//!   per frame for an item that moves, once for a still;
//! - each written untextured surface's tessellation likewise;
//! - each `[[texture]]`'s working texels, once (a texture that moves is baked one frame at a
//!   time), and, for one that moves, every frame's PNG ([`PNG_TEXELS_PER_BYTE`], [`PNG_COPIES`]).
//!
//! What refinement adds is bounded by its own limits (`bake::refine::RefineLimits`: 24 rounds,
//! 4 000 000 working triangles per item and frame; what is still above the tolerance then is
//! reported as unconverged), and by this budget as refinement goes: `bake::refine` stops where
//! the triangles its errors project for the tolerance would not fit, and the run refuses the
//! bake ([`refinement_refusal`], naming `output.tolerance`).
//!
//! **The budget** ([`max_memory`]) is [`DEFAULT_BUDGET_FRACTION`] of the machine's memory
//! (`MemTotal` of `/proc/meminfo`; [`FALLBACK_MEMORY`] where that cannot be read), or what
//! [`set_max_memory`] set (the command line's `--max-memory`).

use std::sync::atomic::{AtomicU64, Ordering};

use super::check::TEXTURE_BYTES_PER_TEXEL;
use super::item::ItemKind;
use super::{ProjectionMethod, Scene, SceneError, SurfaceKind};
use crate::surface::HEIGHT_SAMPLES_PER_CELL;
use crate::surface::heightfield::HeightBounds;

/// The default budget: this fraction of the machine's memory.
pub const DEFAULT_BUDGET_FRACTION: f64 = 0.5;

/// The machine's memory assumed where it cannot be read: 8 GiB.
pub const FALLBACK_MEMORY: u64 = 8 << 30;

/// Bytes of one written vertex before conversion: position, normal (`DVec3` each), UV
/// (`DVec2`) and colour (`[f64; 4]`).
pub const VERTEX_BYTES: u64 = 24 + 24 + 16 + 32;

/// Bytes of one written triangle's indices (`[u32; 3]`).
pub const TRIANGLE_BYTES: u64 = 12;

/// Bytes of one mesh triangle in a pose's copy of the mesh: its indices and, counting each
/// vertex once per two triangles, half of a position and a normal; at least.
pub const MESH_TRIANGLE_BYTES: u64 = 12 + 24;

/// A texture frame's PNG takes at least one byte per this many texels (the sample texture
/// scenes' PNGs: 0.29 to 0.79 bytes per texel).
pub const PNG_TEXELS_PER_BYTE: u64 = 4;

/// A texture frame's PNG is held twice until the bake is written: as the document's image and
/// in the written buffer.
pub const PNG_COPIES: u64 = 2;

/// The refusal of a bake whose refinement stopped because reaching `output.tolerance` would
/// need more memory than the budget (`bake::refine`'s stop for memory): `held` working
/// triangles when it stopped, `projected` the bytes the round's errors project.
pub fn refinement_refusal(
    scene: &Scene,
    node: &str,
    held: usize,
    projected: f64,
    budget: u64,
) -> SceneError {
    SceneError::Invalid {
        path: scene.path.clone(),
        line: scene.output.tolerance_line,
        key: "output.tolerance".into(),
        message: format!(
            "is {} texels: refining {node} to it would need about {} ({held} working \
             triangles so far), above the budget of {} ({}); expected a larger tolerance",
            scene.output.tolerance,
            human_bytes(projected.min(u64::MAX as f64) as u64),
            human_bytes(budget),
            budget_source()
        ),
    }
}

/// Where the budget comes from, for messages.
fn budget_source() -> &'static str {
    if MAX_MEMORY.load(Ordering::Relaxed) == 0 {
        "half the machine's memory; --max-memory sets another"
    } else {
        "set by --max-memory"
    }
}

/// The budget set by [`set_max_memory`]; 0 while none was set.
static MAX_MEMORY: AtomicU64 = AtomicU64::new(0);

/// Sets the memory budget of every bake in this process (the command line's `--max-memory`).
pub fn set_max_memory(bytes: u64) {
    MAX_MEMORY.store(bytes.max(1), Ordering::Relaxed);
}

/// The memory budget of a bake: what [`set_max_memory`] set, else [`DEFAULT_BUDGET_FRACTION`]
/// of [`machine_memory`].
pub fn max_memory() -> u64 {
    match MAX_MEMORY.load(Ordering::Relaxed) {
        0 => (machine_memory() as f64 * DEFAULT_BUDGET_FRACTION) as u64,
        set => set,
    }
}

/// The machine's memory in bytes: `MemTotal` of `/proc/meminfo`, else [`FALLBACK_MEMORY`].
pub fn machine_memory() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| {
            let line = t.lines().find(|l| l.starts_with("MemTotal:"))?;
            let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
            kib.checked_mul(1024)
        })
        .unwrap_or(FALLBACK_MEMORY)
}

/// One part of an estimate: what it is, the key that drives it and its line, and its bytes.
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// The key whose value makes this part large (`surface[0].resolution`, `output.frames`).
    pub key: String,
    /// Its line in the scene file (0: not set in the file).
    pub line: usize,
    /// What it is, for the message.
    pub what: String,
    /// Its bytes (saturating).
    pub bytes: u64,
}

/// What a bake will certainly hold (see the module doc).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Estimate {
    /// The parts, in the order they were counted (surfaces, then items, then written surfaces).
    pub parts: Vec<Part>,
}

impl Estimate {
    /// The sum of the parts (saturating).
    pub fn bytes(&self) -> u64 {
        self.parts
            .iter()
            .fold(0u64, |s, p| s.saturating_add(p.bytes))
    }

    /// The largest part.
    pub fn largest(&self) -> Option<&Part> {
        self.parts.iter().max_by_key(|p| p.bytes)
    }
}

/// `n` bytes for people: `1.5 GB`, `340 MB`, `12 kB` (powers of 1000).
pub fn human_bytes(n: u64) -> String {
    let n = n as f64;
    match n {
        _ if n >= 1e12 => format!("{:.1} TB", n / 1e12),
        _ if n >= 1e9 => format!("{:.2} GB", n / 1e9),
        _ if n >= 1e6 => format!("{:.0} MB", n / 1e6),
        _ if n >= 1e3 => format!("{:.0} kB", n / 1e3),
        _ => format!("{n} bytes"),
    }
}

/// A grid of `r[0] x r[1]` cells: `(vertices, triangles)`.
fn grid(r: [u32; 2]) -> (u64, u64) {
    let (a, b) = (r[0] as u64, r[1] as u64);
    ((a + 1) * (b + 1), 2 * a * b)
}

/// A written mesh of `vertices` and `triangles`, `copies` times.
fn written(vertices: u64, triangles: u64, copies: u64) -> u64 {
    vertices
        .saturating_mul(VERTEX_BYTES)
        .saturating_add(triangles.saturating_mul(TRIANGLE_BYTES))
        .saturating_mul(copies)
}

impl Scene {
    /// The memory a bake of this scene will certainly hold (see the module doc).
    pub fn estimate(&self) -> Estimate {
        let frames = self.output.frames as u64;
        let mut parts = Vec::new();
        let mut peak_build = None::<Part>;
        for (i, s) in self.surfaces.iter().enumerate() {
            let key = format!("surface[{i}].resolution");
            let (held, what) = match &s.kind {
                SurfaceKind::Graph { .. } | SurfaceKind::Quartic { .. } => {
                    let (kept, peak) =
                        HeightBounds::estimated_bytes(s.resolution, HEIGHT_SAMPLES_PER_CELL);
                    if peak_build.as_ref().is_none_or(|p| peak > p.bytes) {
                        peak_build = Some(Part {
                            key: key.clone(),
                            line: s.line,
                            what: format!("building surface \"{}\"'s height bounds", s.name),
                            bytes: peak,
                        });
                    }
                    (kept, "height bounds")
                }
                SurfaceKind::Mesh { mesh, .. } => (
                    (mesh.triangles.len() as u64).saturating_mul(MESH_TRIANGLE_BYTES),
                    "copy of the mesh",
                ),
                _ => (0, ""),
            };
            if held > 0 {
                parts.push(Part {
                    key: if frames > 1 {
                        "output.frames".into()
                    } else {
                        key
                    },
                    line: if frames > 1 {
                        self.output.frames_line
                    } else {
                        s.line
                    },
                    what: format!("surface \"{}\"'s {what} in each of {frames} poses", s.name),
                    bytes: held.saturating_mul(frames),
                });
            }
        }
        parts.extend(peak_build);
        self.item_parts(&mut parts);
        Estimate { parts }
    }

    /// The written meshes' parts of [`Scene::estimate`]: each baked item's starting mesh and
    /// each untextured surface, per frame where they move.
    fn item_parts(&self, parts: &mut Vec<Part>) {
        let frames = self.output.frames as u64;
        let surface_grid = |k: usize| match &self.surfaces[k].kind {
            SurfaceKind::Mesh { mesh, .. } => {
                (mesh.positions.len() as u64, mesh.triangles.len() as u64)
            }
            _ => grid(self.surfaces[k].resolution),
        };
        for item in self.items() {
            let (key, line, (vertices, triangles)) = match item.kind() {
                ItemKind::Projection(i) | ItemKind::Illusion(i) => {
                    let i = match item.kind() {
                        ItemKind::Illusion(_) => self.illusions[i].projection,
                        _ => i,
                    };
                    let p = &self.projections[i];
                    match p.method {
                        ProjectionMethod::Slide => (
                            format!("projection[{i}].resolution"),
                            p.line,
                            grid(p.resolution),
                        ),
                        ProjectionMethod::Surface => (
                            format!("surface[{}].resolution", p.surface),
                            self.surfaces[p.surface].line,
                            surface_grid(p.surface),
                        ),
                    }
                }
                ItemKind::Texture(i) => {
                    let t = &self.textures[i];
                    let texels = u64::from(t.size[0]) * u64::from(t.size[1]);
                    parts.push(Part {
                        key: format!("texture[{i}].size"),
                        line: t.line,
                        what: format!("{}'s working texels", item.node_name()),
                        bytes: texels.saturating_mul(TEXTURE_BYTES_PER_TEXEL),
                    });
                    if item.moves() && frames > 1 {
                        parts.push(Part {
                            key: "output.frames".into(),
                            line: self.output.frames_line,
                            what: format!(
                                "{}'s {frames} frames of {}x{} texels as PNG",
                                item.node_name(),
                                t.size[0],
                                t.size[1]
                            ),
                            bytes: texels.saturating_mul(frames).saturating_mul(PNG_COPIES)
                                / PNG_TEXELS_PER_BYTE,
                        });
                    }
                    (
                        format!("surface[{}].resolution", t.surface),
                        self.surfaces[t.surface].line,
                        surface_grid(t.surface),
                    )
                }
                ItemKind::Reflection(i) => {
                    let r = &self.reflections[i];
                    (
                        format!("reflection[{i}].resolution"),
                        r.line,
                        grid(r.resolution),
                    )
                }
            };
            let copies = if item.moves() { frames } else { 1 };
            parts.push(Part {
                key: if copies > 1 {
                    "output.frames".into()
                } else {
                    key
                },
                line: if copies > 1 {
                    self.output.frames_line
                } else {
                    line
                },
                what: format!("{}'s starting mesh in {copies} frames", item.node_name()),
                bytes: written(vertices, triangles, copies),
            });
        }
        if self.output.surfaces {
            for (k, s) in self.surfaces.iter().enumerate() {
                let (v, t) = surface_grid(k);
                let copies = if s.moves() { frames } else { 1 };
                parts.push(Part {
                    key: format!("surface[{k}].resolution"),
                    line: s.line,
                    what: format!("surface \"{}\" written in {copies} frames", s.name),
                    bytes: written(v, t, copies),
                });
            }
        }
    }

    /// Bad input when [`Scene::estimate`] exceeds `budget` bytes: the error names the key of
    /// the largest part, the estimate and the budget.
    pub fn check_budget(&self, budget: u64) -> Result<(), SceneError> {
        let estimate = self.estimate();
        let total = estimate.bytes();
        let Some(largest) = estimate.largest().filter(|_| total > budget) else {
            return Ok(());
        };
        let mut parts: Vec<&Part> = estimate.parts.iter().collect();
        parts.sort_by_key(|p| std::cmp::Reverse(p.bytes));
        let listed: Vec<String> = parts
            .iter()
            .take(3)
            .map(|p| format!("{} for {}", human_bytes(p.bytes), p.what))
            .collect();
        Err(SceneError::Invalid {
            path: self.path.clone(),
            line: largest.line,
            key: largest.key.clone(),
            message: format!(
                "the bake would need at least {} of memory ({}), above the budget of {} ({}); \
                 expected a smaller value",
                human_bytes(total),
                listed.join(", "),
                human_bytes(budget),
                budget_source()
            ),
        })
    }
}
