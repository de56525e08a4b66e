//! The document under construction and its binary buffer: bufferViews and accessors appended as
//! the phases go, the numbers they hold converted to `f32` (checked finite), and the sharing of
//! identical animation inputs and morph deltas (see the buffer layout in [`super`]'s doc).

use std::collections::HashMap;

use glam::DVec3;
use gltf_json as json;
use json::validation::{Checked::Valid, USize64};
use json::{Index, accessor, buffer};

use super::super::ExportError;
use super::super::files;

/// The glTF root and binary buffer being filled, phase after phase.
pub(super) struct Builder {
    pub(super) root: json::Root,
    pub(super) bin: Vec<u8>,
    /// Deduplicates identical animation inputs and morph deltas (key: kind tag + f32 bits).
    shared: HashMap<(u8, Vec<u32>), Index<json::Accessor>>,
    /// The extensions the document uses, in the order `extensionsUsed` lists them.
    pub(super) extensions_used: Vec<String>,
}

/// [`Builder::shared_floats`] kind of animation key times.
pub(super) const SHARE_TIMES: u8 = 0;
/// [`Builder::shared_floats`] kind of morph target deltas.
pub(super) const SHARE_MORPH: u8 = 1;

/// [`ExportError::NonFinite`] for value `index` of `what` in `item`.
pub(super) fn non_finite(item: &str, what: &str, index: usize) -> ExportError {
    ExportError::NonFinite {
        item: item.to_owned(),
        what: what.to_owned(),
        index,
    }
}

/// `v` as a finite `f32`, or `None` (NaN, infinite, or out of f32's range).
pub(super) fn f32_of(v: f64) -> Option<f32> {
    let x = v as f32;
    x.is_finite().then_some(x)
}

/// `v` as three finite `f32`s, or `None` (see [`f32_of`]).
pub(super) fn vec3_f32(v: DVec3) -> Option<[f32; 3]> {
    Some([f32_of(v.x)?, f32_of(v.y)?, f32_of(v.z)?])
}

/// `value` as the raw JSON of an `extras` field.
pub(super) fn raw(
    value: &serde_json::Value,
) -> Result<Box<serde_json::value::RawValue>, ExportError> {
    serde_json::value::to_raw_value(value).map_err(|e| ExportError::Internal(e.to_string()))
}

/// Key times as `f32`, checked: finite, >= 0, strictly increasing after rounding.
pub(super) fn times_f32(item: &str, times: &[f64]) -> Result<Vec<f32>, ExportError> {
    let mut out = Vec::with_capacity(times.len());
    for (i, &t) in times.iter().enumerate() {
        let bad = || ExportError::BadTimes {
            item: item.to_owned(),
            index: i,
        };
        let x = f32_of(t).filter(|x| *x >= 0.0).ok_or_else(bad)?;
        let x = if x == 0.0 { 0.0 } else { x }; // no -0
        if out.last().is_some_and(|&p: &f32| x <= p) {
            return Err(bad());
        }
        out.push(x);
    }
    Ok(out)
}

impl Builder {
    /// An empty document.
    pub(super) fn new() -> Builder {
        Builder {
            root: json::Root::default(),
            bin: Vec::new(),
            shared: HashMap::new(),
            extensions_used: Vec::new(),
        }
    }

    /// Appends `bytes` as a new bufferView starting at a multiple of 4.
    pub(super) fn view(
        &mut self,
        bytes: &[u8],
        target: Option<buffer::Target>,
    ) -> Index<buffer::View> {
        files::pad4(&mut self.bin, 0);
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.root.push(buffer::View {
            buffer: Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: None,
        })
    }

    /// A float accessor of `N`-component elements in a view of its own; `bounds` adds min/max.
    pub(super) fn floats<const N: usize>(
        &mut self,
        data: &[[f32; N]],
        target: Option<buffer::Target>,
        bounds: bool,
    ) -> Index<json::Accessor> {
        let mut bytes = Vec::with_capacity(data.len() * N * 4);
        for e in data {
            for c in e {
                bytes.extend_from_slice(&c.to_le_bytes());
            }
        }
        let (min, max) = if bounds && !data.is_empty() {
            let mut lo = data[0];
            let mut hi = data[0];
            for e in data {
                for k in 0..N {
                    lo[k] = lo[k].min(e[k]);
                    hi[k] = hi[k].max(e[k]);
                }
            }
            (
                Some(serde_json::json!(lo.to_vec())),
                Some(serde_json::json!(hi.to_vec())),
            )
        } else {
            (None, None)
        };
        let type_ = match N {
            1 => accessor::Type::Scalar,
            2 => accessor::Type::Vec2,
            3 => accessor::Type::Vec3,
            _ => accessor::Type::Vec4,
        };
        let view = self.view(&bytes, target);
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(data.len()),
            component_type: Valid(accessor::GenericComponentType(accessor::ComponentType::F32)),
            extensions: None,
            extras: None,
            type_: Valid(type_),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    /// Like [`Builder::floats`], but identical data of the same `kind` shares one accessor.
    pub(super) fn shared_floats<const N: usize>(
        &mut self,
        kind: u8,
        data: &[[f32; N]],
        target: Option<buffer::Target>,
        bounds: bool,
    ) -> Index<json::Accessor> {
        let key = (
            kind,
            data.iter()
                .flatten()
                .map(|x| x.to_bits())
                .collect::<Vec<u32>>(),
        );
        if let Some(&a) = self.shared.get(&key) {
            return a;
        }
        let a = self.floats(data, target, bounds);
        self.shared.insert(key, a);
        a
    }

    /// Triangle indices, u16 when every index fits below u16's primitive-restart value, else u32.
    pub(super) fn indices(
        &mut self,
        triangles: &[[u32; 3]],
        vertex_count: usize,
    ) -> Index<json::Accessor> {
        let small = vertex_count <= u16::MAX as usize; // max index vertex_count - 1 < 65535
        let mut bytes = Vec::with_capacity(triangles.len() * 3 * if small { 2 } else { 4 });
        for &i in triangles.iter().flatten() {
            if small {
                bytes.extend_from_slice(&(i as u16).to_le_bytes());
            } else {
                bytes.extend_from_slice(&i.to_le_bytes());
            }
        }
        let ct = if small {
            accessor::ComponentType::U16
        } else {
            accessor::ComponentType::U32
        };
        let view = self.view(&bytes, Some(buffer::Target::ElementArrayBuffer));
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(triangles.len() * 3),
            component_type: Valid(accessor::GenericComponentType(ct)),
            extensions: None,
            extras: None,
            type_: Valid(accessor::Type::Scalar),
            min: None,
            max: None,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    /// Key times (checked by [`times_f32`]) as an animation input with min/max; tracks with the
    /// same keys share one accessor.
    pub(super) fn times(
        &mut self,
        item: &str,
        times: &[f64],
    ) -> Result<Index<json::Accessor>, ExportError> {
        let t: Vec<[f32; 1]> = times_f32(item, times)?.into_iter().map(|x| [x]).collect();
        Ok(self.shared_floats(SHARE_TIMES, &t, None, true))
    }
}
