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
    let (inner, outer) = cone_angles(l.outer_cone_rad);
    Ok(klp::Light {
        color: [1.0, 1.0, 1.0],
        extensions: None,
        extras: None,
        intensity,
        name: Some(l.name.clone()),
        range: None,
        spot: Some(klp::Spot {
            inner_cone_angle: inner,
            outer_cone_angle: outer,
        }),
        type_: Valid(klp::Type::Spot),
    })
}

/// The largest float32 not above `x` (finite, non-negative `x`): `x as f32` rounds to nearest,
/// which may land above a bound the spec states on the written value.
fn f32_at_most(x: f64) -> f32 {
    let f = x as f32;
    if f as f64 > x { f.next_down() } else { f }
}

/// The written `(innerConeAngle, outerConeAngle)` of a spot whose outer half-angle is `outer`
/// (in `(0, pi/2]`), as float32 within the bounds KHR_lights_punctual sets on the written values:
/// `0 <= inner < outer <= pi/2`. Both are the float32 nearest the angle (the inner one
/// [`INNER_CONE_FRACTION`] of the outer), except that the outer one is at most the largest
/// float32 not above pi/2 (pi/2 itself rounds up to 1.5707964, above the bound) and at least the
/// smallest positive float32, and an inner one not below it is 0.
pub(super) fn cone_angles(outer: f64) -> (f32, f32) {
    let bound = f32_at_most(std::f64::consts::FRAC_PI_2);
    let written = (outer as f32).clamp(f32::from_bits(1), bound);
    let inner = (outer * INNER_CONE_FRACTION) as f32;
    let inner = if inner < written { inner } else { 0.0 };
    (inner, written)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn written_cone_angles_keep_the_spec_bounds() {
        // pi/2 itself, and the angles just below it that round up in float32 (issue 14 item 7)
        let mut cases = vec![
            FRAC_PI_2,
            FRAC_PI_2 - 3e-8,
            FRAC_PI_2 - 7e-9,
            1.0,
            0.5,
            1e-7,
            1e-30,
            1e-300,
        ];
        let mut x = FRAC_PI_2;
        for _ in 0..1000 {
            x = x.next_down();
            cases.push(x);
        }
        for outer in cases {
            let (i, o) = cone_angles(outer);
            assert!(
                0.0 <= i && i < o && (o as f64) <= FRAC_PI_2,
                "{outer}: inner {i}, outer {o}"
            );
            // within one float32 step of the angle (or clamped up from below)
            assert!(
                (outer - o as f64).abs() <= (o.next_up() - o) as f64 || o == f32::from_bits(1),
                "{outer} -> {o}"
            );
        }
        let (i, o) = cone_angles(1.0);
        assert_eq!(o, 1.0);
        assert!((i as f64 - INNER_CONE_FRACTION).abs() < 1e-7, "{i}");
    }
}
