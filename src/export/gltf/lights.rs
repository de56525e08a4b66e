//! The projectors' lamps: KHR_lights_punctual spot lights (white, the inner cone
//! [`INNER_CONE_FRACTION`] of the outer), each on a node at the lamp aimed at the slide's centre.
//! A spot's roll does not matter, so its node's up is the world axis least parallel to the beam.

use glam::DVec3;
use gltf_json as json;
use json::validation::Checked::Valid;
use json::{Index, extensions};

use super::super::{ExportError, ExportLight};
use super::buffer::{Builder, f32_of};
use super::{INNER_CONE_FRACTION, NodeKind, NodeMap, look_at_pose};

/// Adds every light and its node, and the extension that holds them.
// The gltf-json extension structs gain fields with the crate's features; `..Default::default()`
// keeps this compiling whichever features another dependency switches on.
#[allow(clippy::needless_update)]
pub(super) fn add_lights<'a>(
    b: &mut Builder,
    lights: &'a [ExportLight],
    node_of: &mut NodeMap<'a>,
) -> Result<(), ExportError> {
    if !lights.is_empty() {
        let mut punctual = Vec::new();
        for l in lights {
            punctual.push(light_json(l)?);
            let (translation, rotation) =
                look_at_pose(&l.name, None, l.position, l.aim, light_up(l))?;
            let node = b.root.push(json::Node {
                name: Some(l.name.clone()),
                translation: Some(translation),
                rotation: Some(json::scene::UnitQuaternion(rotation)),
                extensions: Some(extensions::scene::Node {
                    khr_lights_punctual: Some(
                        extensions::scene::khr_lights_punctual::KhrLightsPunctual {
                            light: Index::new((punctual.len() - 1) as u32),
                        },
                    ),
                    ..Default::default()
                }),
                ..Default::default()
            });
            node_of.insert(&l.name, (node, NodeKind::Light));
        }
        b.root.extensions = Some(extensions::root::Root {
            khr_lights_punctual: Some(extensions::root::KhrLightsPunctual { lights: punctual }),
            ..Default::default()
        });
        b.extensions_used
            .insert(0, "KHR_lights_punctual".to_owned());
    }
    Ok(())
}

/// An up direction for a spot light (whose roll does not matter): the world axis least parallel
/// to the beam, in slidecast's frame.
fn light_up(l: &ExportLight) -> DVec3 {
    let d = (l.aim - l.position).normalize_or_zero();
    [DVec3::Z, DVec3::X, DVec3::Y]
        .into_iter()
        .min_by(|a, b| a.dot(d).abs().total_cmp(&b.dot(d).abs()))
        .unwrap_or(DVec3::Z)
}

/// The spot light, its parameters checked (see [`ExportError::BadLight`]).
fn light_json(
    l: &ExportLight,
) -> Result<extensions::scene::khr_lights_punctual::Light, ExportError> {
    use extensions::scene::khr_lights_punctual as klp;
    let bad = |reason: &str| ExportError::BadLight {
        name: l.name.clone(),
        reason: reason.to_owned(),
    };
    if !(l.outer_cone_rad > 0.0 && l.outer_cone_rad <= std::f64::consts::FRAC_PI_2) {
        return Err(bad("outer_cone_rad must be in (0, pi/2]"));
    }
    let intensity = f32_of(l.intensity)
        .filter(|i| *i >= 0.0)
        .ok_or_else(|| bad("intensity must be finite and >= 0"))?;
    let outer = l.outer_cone_rad as f32;
    Ok(klp::Light {
        color: [1.0, 1.0, 1.0],
        extensions: None,
        extras: None,
        intensity,
        name: Some(l.name.clone()),
        range: None,
        spot: Some(klp::Spot {
            inner_cone_angle: (l.outer_cone_rad * INNER_CONE_FRACTION) as f32,
            outer_cone_angle: outer,
        }),
        type_: Valid(klp::Type::Spot),
    })
}
