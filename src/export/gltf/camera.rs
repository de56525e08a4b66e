//! The eye: a perspective camera (yfov, aspectRatio, znear, zfar or infinite) on a node posed by
//! its look-at (see [`super`]'s doc).

use gltf_json as json;
use json::validation::Checked::Valid;

use super::super::{ExportCamera, ExportError};
use super::buffer::{Builder, f32_of};
use super::{NodeKind, NodeMap, look_at_pose};

/// Adds the camera and its node, when there is one.
pub(super) fn add_camera<'a>(
    b: &mut Builder,
    camera: Option<&'a ExportCamera>,
    node_of: &mut NodeMap<'a>,
) -> Result<(), ExportError> {
    if let Some(c) = camera {
        let cam = camera_json(c)?;
        let (translation, rotation) = look_at_pose(&c.name, None, c.position, c.target, c.up)?;
        let cam = b.root.push(cam);
        let node = b.root.push(json::Node {
            camera: Some(cam),
            name: Some(c.name.clone()),
            translation: Some(translation),
            rotation: Some(json::scene::UnitQuaternion(rotation)),
            ..Default::default()
        });
        node_of.insert(&c.name, (node, NodeKind::Camera));
    }
    Ok(())
}

/// The camera, its parameters checked (see [`ExportError::BadCamera`]).
fn camera_json(c: &ExportCamera) -> Result<json::Camera, ExportError> {
    let bad = |reason: &str| ExportError::BadCamera {
        name: c.name.clone(),
        reason: reason.to_owned(),
    };
    if !(c.yfov_deg > 0.0 && c.yfov_deg < 180.0) {
        return Err(bad("yfov_deg must be in (0, 180)"));
    }
    if f32_of(c.aspect).is_none_or(|a| a <= 0.0) {
        return Err(bad("aspect must be a positive finite number"));
    }
    let znear = f32_of(c.znear)
        .filter(|z| *z > 0.0)
        .ok_or_else(|| bad("znear must be positive and finite"))?;
    let zfar = match c.zfar {
        None => None,
        Some(z) => Some(
            f32_of(z)
                .filter(|z| *z > znear)
                .ok_or_else(|| bad("zfar must be finite and beyond znear"))?,
        ),
    };
    Ok(json::Camera {
        name: Some(c.name.clone()),
        orthographic: None,
        perspective: Some(json::camera::Perspective {
            aspect_ratio: Some(c.aspect as f32),
            yfov: c.yfov_deg.to_radians() as f32,
            zfar,
            znear,
            extensions: None,
            extras: None,
        }),
        type_: Valid(json::camera::Type::Perspective),
        extensions: None,
        extras: None,
    })
}
