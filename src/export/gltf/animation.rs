//! The animation `bake`: one channel and sampler per animated property, none at all for a still
//! (see [`super`]'s doc for the interpolations):
//!
//! - look-at tracks of the camera and lights: LINEAR translation and rotation, consecutive
//!   quaternions kept in one hemisphere;
//! - morph weights: LINEAR one-hot keys, weight `i` = 1 at key `i`;
//! - visibility: STEP scale 1/0 of the flipbook's nodes.
//!
//! Key times: LINEAR keys at the `f32` nearest `i / fps`, STEP keys at the largest `f32` not
//! after it (scene-format.md; [`KeyRounding`]): a STEP key just above `i / fps` would keep
//! showing frame `i - 1` to a viewer that seeks to exactly `i / fps`.
//!
//! Tracks are checked here: each names a node of the right kind (a morph track whose mesh was
//! left out for having no triangles is dropped with it), and has as many keys as values.

use std::collections::HashSet;

use gltf_json as json;
use json::validation::Checked::Valid;
use json::{Index, animation};

use super::super::{ExportError, ExportScene, MorphTrack, NodeTrack};
use super::buffer::{Builder, KeyRounding};
use super::meshes::VisibilityKeys;
use super::{NodeKind, NodeMap, look_at_pose};

/// The channels and samplers collected so far, in the order they are written.
#[derive(Default)]
struct Channels {
    channels: Vec<animation::Channel>,
    samplers: Vec<animation::Sampler>,
}

impl Channels {
    /// Animates `path` of `node` by a new sampler from `input` (times) to `output` (values).
    fn add(
        &mut self,
        node: Index<json::Node>,
        path: animation::Property,
        input: Index<json::Accessor>,
        output: Index<json::Accessor>,
        interpolation: animation::Interpolation,
    ) {
        let sampler = Index::push(
            &mut self.samplers,
            animation::Sampler {
                extensions: None,
                extras: None,
                input,
                interpolation: Valid(interpolation),
                output,
            },
        );
        self.channels.push(animation::Channel {
            sampler,
            target: animation::Target {
                extensions: None,
                extras: None,
                node,
                path: Valid(path),
            },
            extensions: None,
            extras: None,
        });
    }
}

/// Adds the animation `bake` holding every track, if there is any (see the module doc).
pub(super) fn add_animation(
    b: &mut Builder,
    scene: &ExportScene,
    node_of: &NodeMap<'_>,
    visibility: &[VisibilityKeys<'_>],
    skipped_meshes: &[String],
) -> Result<(), ExportError> {
    let mut out = Channels::default();
    for tr in &scene.tracks {
        look_at_track(b, &mut out, tr, node_of)?;
    }
    let skipped: HashSet<&str> = skipped_meshes.iter().map(String::as_str).collect();
    for mt in &scene.morph_tracks {
        if let Some((node, targets)) = morph_node(scene, mt, node_of, &skipped)? {
            morph_track(b, &mut out, mt, node, targets)?;
        }
    }
    for &(node, name, keys, shown) in visibility {
        let times: Vec<f64> = keys.iter().map(|k| k.0).collect();
        let input = b.times(name, &times, KeyRounding::Floor)?;
        let scales: Vec<[f32; 3]> = keys
            .iter()
            .map(|k| if k.1 { [shown; 3] } else { [0.0; 3] })
            .collect();
        let output = b.floats(&scales, None, false);
        out.add(
            node,
            animation::Property::Scale,
            input,
            output,
            animation::Interpolation::Step,
        );
    }
    if !out.channels.is_empty() {
        b.root.push(json::Animation {
            extensions: None,
            extras: None,
            channels: out.channels,
            name: Some("bake".to_owned()),
            samplers: out.samplers,
        });
    }
    Ok(())
}

/// The translation and rotation channels of a camera's or light's look-at track.
fn look_at_track(
    b: &mut Builder,
    out: &mut Channels,
    tr: &NodeTrack,
    node_of: &NodeMap<'_>,
) -> Result<(), ExportError> {
    let known = || {
        node_of
            .iter()
            .filter(|(_, (_, k))| matches!(k, NodeKind::Camera | NodeKind::Light))
            .map(|(n, _)| n.to_string())
            .collect::<Vec<_>>()
    };
    let node = match node_of.get(tr.node_name.as_str()) {
        Some(&(node, NodeKind::Camera | NodeKind::Light)) => node,
        _ => {
            return Err(ExportError::UnknownNode {
                node: tr.node_name.clone(),
                known: known(),
            });
        }
    };
    let n = tr.times.len();
    if n == 0 || tr.positions.len() != n || tr.targets.len() != n || tr.ups.len() != n {
        return Err(ExportError::BadTrack {
            node: tr.node_name.clone(),
            reason: format!(
                "needs as many (> 0) positions, targets and ups as times: {} times, {} positions, {} targets, {} ups",
                n,
                tr.positions.len(),
                tr.targets.len(),
                tr.ups.len()
            ),
        });
    }
    let input = b.times(&tr.node_name, &tr.times, KeyRounding::Nearest)?;
    let mut translations = Vec::with_capacity(n);
    let mut rotations: Vec<[f32; 4]> = Vec::with_capacity(n);
    for i in 0..n {
        let (t, mut q) = look_at_pose(
            &tr.node_name,
            Some(i),
            tr.positions[i],
            tr.targets[i],
            tr.ups[i],
        )?;
        if let Some(prev) = rotations.last() {
            let dot: f32 = prev.iter().zip(&q).map(|(a, b)| a * b).sum();
            if dot < 0.0 {
                q = q.map(|c| -c);
            }
        }
        translations.push(t);
        rotations.push(q);
    }
    let out_t = b.floats(&translations, None, false);
    let out_r = b.floats(&rotations, None, false);
    out.add(
        node,
        animation::Property::Translation,
        input,
        out_t,
        animation::Interpolation::Linear,
    );
    out.add(
        node,
        animation::Property::Rotation,
        input,
        out_r,
        animation::Interpolation::Linear,
    );
    Ok(())
}

/// The mesh node a morph track animates and its morph target count; `None` when the mesh was
/// left out (`skipped`), an error when there is no such mesh.
fn morph_node(
    scene: &ExportScene,
    mt: &MorphTrack,
    node_of: &NodeMap<'_>,
    skipped: &HashSet<&str>,
) -> Result<Option<(Index<json::Node>, usize)>, ExportError> {
    match node_of.get(mt.mesh_name.as_str()) {
        Some(&(node, NodeKind::Mesh { targets })) => Ok(Some((node, targets))),
        _ if skipped.contains(mt.mesh_name.as_str()) => Ok(None),
        _ => {
            let known = scene.meshes.iter().map(|m| m.name.clone()).collect();
            Err(ExportError::UnknownNode {
                node: mt.mesh_name.clone(),
                known,
            })
        }
    }
}

/// The one-hot weight channel of a morph track on `node`, whose mesh has `targets` targets.
fn morph_track(
    b: &mut Builder,
    out: &mut Channels,
    mt: &MorphTrack,
    node: Index<json::Node>,
    targets: usize,
) -> Result<(), ExportError> {
    if targets == 0 || targets != mt.times.len() {
        return Err(ExportError::BadTrack {
            node: mt.mesh_name.clone(),
            reason: format!(
                "{} key times for {} morph frames (need one key per frame)",
                mt.times.len(),
                targets
            ),
        });
    }
    let input = b.times(&mt.mesh_name, &mt.times, KeyRounding::Nearest)?;
    let mut w = vec![[0.0f32; 1]; targets * targets];
    for i in 0..targets {
        w[i * targets + i] = [1.0];
    }
    let output = b.floats(&w, None, false);
    out.add(
        node,
        animation::Property::MorphTargetWeights,
        input,
        output,
        animation::Interpolation::Linear,
    );
    Ok(())
}
