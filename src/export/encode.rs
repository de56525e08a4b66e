//! Animation encodings: how the frames of one item become meshes and tracks (design.md,
//! "Animation encodings"), the cheapest that every viewer plays:
//!
//! - [`Encoding::Still`]: every frame the same (or only one): one mesh, no animation;
//! - [`Encoding::Morph`]: fixed triangles and UVs, moving vertices: POSITION morph targets, one
//!   per frame, with one-hot weights keyed at the frame times ([`MorphTrack`]); at most
//!   [`MAX_MORPH_TARGETS`] per mesh, so a longer clip is cut into chunks, each a node of its own
//!   shown (scale 1) only over its frames;
//! - [`Encoding::Flipbook`]: the triangles or UVs change: one node per run of identical frames,
//!   shown over its run by STEP scale keys;
//! - [`encode_material_flipbook`]: the material changes (a `[[texture]]`'s baked image): a
//!   flipbook of nodes per run of one material, over the geometry's own encoding (still or
//!   morph targets), the nodes of one geometry carrying identical vertex data.
//!
//! Blender and three.js ignore TEXCOORD morph targets and KHR_node_visibility, so neither is used.

use std::ops::Range;

use super::{ExportMaterial, ExportMesh, ExportScene, MorphTrack};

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

/// One node of an item's encoding before it is named: its mesh, the frames `[a, b)` it shows,
/// and whether its mesh holds those frames as morph targets.
struct Segment {
    mesh: ExportMesh,
    frames: (usize, usize),
    morph: bool,
}

/// Whether two frames have the same triangles, UVs and vertex count (their positions may differ).
fn same_topology(a: &ExportMesh, b: &ExportMesh) -> bool {
    a.triangles == b.triangles && a.uvs == b.uvs && a.positions.len() == b.positions.len()
}

/// The STEP visibility keys of a node shown over frames `[a, b)` of `times`.
fn visibility(times: &[f64], a: usize, b: usize) -> Vec<(f64, bool)> {
    let n = times.len();
    let end = times.last().copied().unwrap_or(0.0);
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
}

/// How the geometry of `frames` is written over `n` frame times (one frame alone: a still over
/// all `n`): the encoding and its segments, in frame order.
fn plan(frames: Vec<ExportMesh>, n: usize) -> (Encoding, Vec<Segment>) {
    let still = |mesh| Segment {
        mesh,
        frames: (0, n),
        morph: false,
    };
    if frames.len() == 1
        || frames
            .iter()
            .all(|f| f.positions == frames[0].positions && same_topology(f, &frames[0]))
    {
        let mesh = frames.into_iter().next().expect("one frame at least");
        return (Encoding::Still, vec![still(mesh)]);
    }
    if frames.iter().all(|f| same_topology(f, &frames[0])) {
        let chunks = n.div_ceil(MAX_MORPH_TARGETS);
        let mut frames = frames;
        let mut out = Vec::with_capacity(chunks);
        for c in 0..chunks {
            let (a, b) = (c * MAX_MORPH_TARGETS, ((c + 1) * MAX_MORPH_TARGETS).min(n));
            let mut mesh = frames[a].clone();
            mesh.morph_frames = frames[a..b]
                .iter_mut()
                .map(|f| std::mem::take(&mut f.positions))
                .collect();
            mesh.positions = mesh.morph_frames[0].clone();
            out.push(Segment {
                mesh,
                frames: (a, b),
                morph: true,
            });
        }
        return (Encoding::Morph, out);
    }
    let mut out: Vec<Segment> = Vec::new();
    for (i, mesh) in frames.into_iter().enumerate() {
        match out.last_mut() {
            Some(s) if s.mesh.positions == mesh.positions && same_topology(&s.mesh, &mesh) => {
                s.frames.1 = i + 1;
            }
            _ => out.push(Segment {
                mesh,
                frames: (i, i + 1),
                morph: false,
            }),
        }
    }
    (Encoding::Flipbook, out)
}

/// Names the segments and adds them to `export`: one segment is the node `name`, shown always;
/// more are `name/<first frame>` each, shown over its frames by STEP scale keys. A segment with
/// morph targets gets its one-hot weight track over `morph_frames[k]` (the frames of its chunk,
/// which may be more than it shows).
fn emit(
    export: &mut ExportScene,
    name: &str,
    segments: Vec<(Segment, (usize, usize))>,
    times: &[f64],
) {
    let single = segments.len() == 1;
    for (mut s, (c, d)) in segments {
        let (a, b) = s.frames;
        s.mesh.name = if single {
            name.to_string()
        } else {
            format!("{name}/{a}")
        };
        if !single {
            s.mesh.visibility = Some(visibility(times, a, b));
        }
        if s.morph {
            export.morph_tracks.push(MorphTrack {
                mesh_name: s.mesh.name.clone(),
                times: times[c..d].to_vec(),
            });
        }
        export.meshes.push(s.mesh);
    }
}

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

/// [`encode_item`], also saying which of `frames` each mesh it pushed shows (in the order
/// pushed): all of them for a still, a chunk's for morph targets, a run's for a flipbook node.
pub fn encode_item_ranges(
    export: &mut ExportScene,
    name: &str,
    frames: Vec<ExportMesh>,
    times: &[f64],
) -> (Encoding, Vec<Range<usize>>) {
    let n = frames.len();
    let (encoding, segments) = plan(frames, times.len());
    let ranges = segments
        .iter()
        .map(|s| s.frames.0.min(n)..s.frames.1.min(n))
        .collect();
    let segments = segments
        .into_iter()
        .map(|s| {
            let f = s.frames;
            (s, f)
        })
        .collect();
    emit(export, name, segments, times);
    (encoding, ranges)
}

/// Writes an item whose material changes over the frames (a `[[texture]]` whose baked image
/// changes: `materials[i]` at `times[i]`) and whose geometry is `frames` (one mesh for all
/// frames when the surface holds still, else one per frame, encoded as [`encode_item`] does).
/// Each run of frames with one material becomes a node of its own, `name/<first frame>`, shown
/// over its run by STEP scale keys (a run that crosses a geometry segment is split there); the
/// nodes of one geometry segment carry identical vertex data (positions, morph targets, UVs,
/// normals, indices), which the writer stores once, so only the material differs. One run:
/// exactly [`encode_item`] with that material.
pub fn encode_material_flipbook(
    export: &mut ExportScene,
    name: &str,
    mut frames: Vec<ExportMesh>,
    materials: &[ExportMaterial],
    times: &[f64],
) -> Encoding {
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for (i, m) in materials.iter().enumerate() {
        match runs.last_mut() {
            Some(r) if materials[r.0] == *m => r.1 = i + 1,
            _ => runs.push((i, i + 1)),
        }
    }
    if runs.len() <= 1 {
        if let Some(&m) = materials.first() {
            frames.iter_mut().for_each(|f| f.material = m);
        }
        return encode_item(export, name, frames, times);
    }
    let (_, segments) = plan(frames, times.len());
    let mut pieces = Vec::new();
    for s in segments {
        let chunk = s.frames;
        for &(a, b) in &runs {
            let (lo, hi) = (a.max(chunk.0), b.min(chunk.1));
            if lo < hi {
                let mut mesh = s.mesh.clone();
                mesh.material = materials[lo];
                let piece = Segment {
                    mesh,
                    frames: (lo, hi),
                    morph: s.morph,
                };
                pieces.push((piece, chunk));
            }
        }
    }
    emit(export, name, pieces, times);
    Encoding::Flipbook
}

#[cfg(test)]
mod tests {
    use super::*;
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

    #[test]
    fn changing_materials_become_nodes_that_differ_only_in_material() {
        let still = mesh(vec![[0, 1, 2]], 0.0);
        let image = |k| ExportMaterial::Textured { image: k };
        let materials = [image(0), image(0), image(1), image(1), image(1), image(2)];
        let mut e = ExportScene::default();
        let enc = encode_material_flipbook(&mut e, "t", vec![still.clone()], &materials, &times(6));
        assert_eq!(enc, Encoding::Flipbook);
        let names: Vec<&str> = e.meshes.iter().map(|m| m.name.as_str()).collect();
        assert_eq!(names, ["t/0", "t/2", "t/5"]);
        for (m, k) in e.meshes.iter().zip([0, 1, 2]) {
            assert_eq!(m.material, image(k));
            assert_eq!(m.positions, still.positions);
            assert_eq!(m.triangles, still.triangles);
        }
        assert_eq!(
            e.meshes[1].visibility.as_deref(),
            Some(&[(0.0, false), (2.0 / 24.0, true), (5.0 / 24.0, false)][..])
        );
        assert!(e.morph_tracks.is_empty());
        // one material: the geometry's own encoding, one node
        let mut e = ExportScene::default();
        let enc = encode_material_flipbook(&mut e, "t", vec![still], &[image(3); 4], &times(4));
        assert_eq!(enc, Encoding::Still);
        assert_eq!(e.meshes.len(), 1);
        assert_eq!(
            (e.meshes[0].name.as_str(), e.meshes[0].material),
            ("t", image(3))
        );
    }

    #[test]
    fn a_moving_textured_mesh_keeps_its_morph_targets_in_every_run() {
        let frames: Vec<ExportMesh> = (0..4).map(|i| mesh(vec![[0, 1, 2]], i as f64)).collect();
        let image = |k| ExportMaterial::Textured { image: k };
        let materials = [image(0), image(0), image(1), image(1)];
        let mut e = ExportScene::default();
        encode_material_flipbook(&mut e, "t", frames, &materials, &times(4));
        assert_eq!(e.meshes.len(), 2);
        assert_eq!(e.meshes[0].morph_frames, e.meshes[1].morph_frames);
        assert_eq!(e.meshes[0].morph_frames.len(), 4);
        assert_eq!(e.morph_tracks.len(), 2);
        assert!(e.morph_tracks.iter().all(|t| t.times == times(4)));
        assert_eq!(e.morph_tracks[1].mesh_name, "t/2");
    }
}
