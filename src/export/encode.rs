//! Animation encodings: how the frames of one item become meshes and tracks (design.md,
//! "Animation encodings"), the cheapest that every viewer plays:
//!
//! - [`Encoding::Still`]: every frame the same (or only one): one mesh, no animation;
//! - [`Encoding::Morph`]: fixed triangles and UVs, moving vertices: POSITION morph targets, one
//!   per frame, with one-hot weights keyed at the frame times ([`MorphTrack`]); at most
//!   [`MAX_MORPH_TARGETS`] per mesh, so a longer clip is cut into chunks, each a node of its own
//!   shown (scale 1) only over its frames;
//! - [`Encoding::Flipbook`]: the triangles or UVs change: one node per run of identical frames,
//!   shown over its run by STEP scale keys.
//!
//! Blender and three.js ignore TEXCOORD morph targets and KHR_node_visibility, so neither is used.

use std::ops::Range;

use super::{ExportMesh, ExportScene, MorphTrack};

/// How one baked item is written (design.md, "Animation encodings").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// Nothing changes: written once.
    Still,
    /// Fixed triangles and UVs, moving vertices: POSITION morph targets, one per frame.
    Morph,
    /// Triangles or UVs change: one node per run of identical frames, switched by scale.
    Flipbook,
}

impl Encoding {
    /// How reports print it.
    pub fn name(self) -> &'static str {
        match self {
            Encoding::Still => "still",
            Encoding::Morph => "morph targets",
            Encoding::Flipbook => "flipbook",
        }
    }
}

/// Morph targets per mesh at most; longer clips are split into chunks switched by scale.
pub const MAX_MORPH_TARGETS: usize = 200;

/// Writes the frames of one item (`frames[i]` at `times[i]`) with the cheapest encoding that
/// plays everywhere. Nodes are named `name` when one node carries the item, else
/// `name/<first frame>` per node.
pub fn encode_item(
    export: &mut ExportScene,
    name: &str,
    frames: Vec<ExportMesh>,
    times: &[f64],
) -> Encoding {
    encode_item_ranges(export, name, frames, times).0
}

/// [`encode_item`], also saying which frames each mesh it pushed shows (in the order pushed):
/// all of them for a still, a chunk's for morph targets, a run's for a flipbook node.
pub fn encode_item_ranges(
    export: &mut ExportScene,
    name: &str,
    frames: Vec<ExportMesh>,
    times: &[f64],
) -> (Encoding, Vec<Range<usize>>) {
    let n = frames.len();
    let same_topology = |a: &ExportMesh, b: &ExportMesh| {
        a.triangles == b.triangles && a.uvs == b.uvs && a.positions.len() == b.positions.len()
    };
    if n == 1
        || frames
            .iter()
            .all(|f| f.positions == frames[0].positions && same_topology(f, &frames[0]))
    {
        let mut mesh = frames.into_iter().next().expect("one frame at least");
        mesh.name = name.to_string();
        export.meshes.push(mesh);
        let all: Range<usize> = 0..n;
        return (Encoding::Still, vec![all]);
    }
    let end = times.last().copied().unwrap_or(0.0);
    let visibility = |a: usize, b: usize| -> Vec<(f64, bool)> {
        let mut keys = Vec::new();
        if a > 0 {
            keys.push((0.0, false));
        }
        keys.push((times[a], true));
        if b < n {
            keys.push((times[b], false));
        } else if end > times[a] && keys.len() == 1 {
            keys.push((end, true));
        }
        keys
    };
    if frames.iter().all(|f| same_topology(f, &frames[0])) {
        let chunks = n.div_ceil(MAX_MORPH_TARGETS);
        let mut ranges = Vec::with_capacity(chunks);
        let mut frames = frames;
        for c in 0..chunks {
            let (a, b) = (c * MAX_MORPH_TARGETS, ((c + 1) * MAX_MORPH_TARGETS).min(n));
            let mut mesh = frames[a].clone();
            mesh.name = if chunks == 1 {
                name.to_string()
            } else {
                format!("{name}/{a}")
            };
            mesh.morph_frames = frames[a..b]
                .iter_mut()
                .map(|f| std::mem::take(&mut f.positions))
                .collect();
            mesh.positions = mesh.morph_frames[0].clone();
            if chunks > 1 {
                mesh.visibility = Some(visibility(a, b));
            }
            export.morph_tracks.push(MorphTrack {
                mesh_name: mesh.name.clone(),
                times: times[a..b].to_vec(),
            });
            export.meshes.push(mesh);
            ranges.push(a..b);
        }
        return (Encoding::Morph, ranges);
    }
    let mut a = 0;
    let mut ranges = Vec::new();
    let mut frames = frames.into_iter().enumerate().peekable();
    while let Some((i, mut mesh)) = frames.next() {
        let mut b = i + 1;
        while let Some((_, next)) = frames.peek() {
            if next.positions == mesh.positions && same_topology(next, &mesh) {
                frames.next();
                b += 1;
            } else {
                break;
            }
        }
        debug_assert_eq!(a, i);
        mesh.name = format!("{name}/{i}");
        mesh.visibility = Some(visibility(i, b));
        export.meshes.push(mesh);
        ranges.push(i..b);
        a = b;
    }
    (Encoding::Flipbook, ranges)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::export::ExportMaterial;
    use glam::{DVec2, DVec3};

    fn mesh(triangles: Vec<[u32; 3]>, shift: f64) -> ExportMesh {
        ExportMesh {
            name: String::new(),
            positions: vec![DVec3::new(shift, 0.0, 0.0), DVec3::X, DVec3::Y],
            normals: vec![DVec3::Z; 3],
            uvs: Some(vec![DVec2::ZERO, DVec2::X, DVec2::Y]),
            colors: None,
            triangles,
            material: ExportMaterial::Plain {
                base_color: [1.0; 4],
            },
            extras: None,
            morph_frames: Vec::new(),
            visibility: None,
        }
    }

    fn times(n: usize) -> Vec<f64> {
        (0..n).map(|i| i as f64 / 24.0).collect()
    }

    #[test]
    fn identical_frames_are_written_once() {
        let mut e = ExportScene::default();
        let enc = encode_item(&mut e, "x", vec![mesh(vec![[0, 1, 2]], 0.0); 5], &times(5));
        assert_eq!(enc, Encoding::Still);
        assert_eq!(e.meshes.len(), 1);
        assert!(e.morph_tracks.is_empty() && e.meshes[0].visibility.is_none());
    }

    #[test]
    fn moving_vertices_become_morph_targets_in_chunks_of_at_most_200() {
        let n = 450;
        let frames: Vec<ExportMesh> = (0..n)
            .map(|i| mesh(vec![[0, 1, 2]], i as f64 * 0.01))
            .collect();
        let mut e = ExportScene::default();
        assert_eq!(encode_item(&mut e, "x", frames, &times(n)), Encoding::Morph);
        let names: Vec<&str> = e.meshes.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["x/0", "x/200", "x/400"]);
        assert_eq!(
            e.meshes
                .iter()
                .map(|m| m.morph_frames.len())
                .collect::<Vec<_>>(),
            [200, 200, 50]
        );
        // chunk 2 is hidden until frame 200, shown until frame 400
        assert_eq!(
            e.meshes[1].visibility.as_deref(),
            Some(&[(0.0, false), (200.0 / 24.0, true), (400.0 / 24.0, false)][..])
        );
        assert!(
            (e.meshes[1].morph_frames[0][0].x - 2.0).abs() < 1e-12,
            "chunk starts at its own frame"
        );
    }

    #[test]
    fn changing_triangles_become_a_flipbook_of_runs() {
        let a = mesh(vec![[0, 1, 2]], 0.0);
        let b = mesh(vec![[0, 2, 1]], 0.0);
        let mut e = ExportScene::default();
        let enc = encode_item(
            &mut e,
            "x",
            vec![a.clone(), a.clone(), b.clone(), b, a],
            &times(5),
        );
        assert_eq!(enc, Encoding::Flipbook);
        let names: Vec<&str> = e.meshes.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["x/0", "x/2", "x/4"]);
        assert_eq!(
            e.meshes[0].visibility.as_deref(),
            Some(&[(0.0, true), (2.0 / 24.0, false)][..])
        );
        assert_eq!(
            e.meshes[2].visibility.as_deref(),
            Some(&[(0.0, false), (4.0 / 24.0, true)][..])
        );
    }
}
