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
    /// The size of the placeholder buffer 1 that EXT_meshopt_compression's encoded views name
    /// (see the `meshopt` module), when there is one.
    pub(super) fallback_bytes: Option<usize>,
}

/// [`Builder::shared_floats`] kind of animation key times.
pub(super) const SHARE_TIMES: u8 = 0;
/// [`Builder::shared_floats`] kind of morph target deltas.
pub(super) const SHARE_MORPH: u8 = 1;
/// [`Builder::shared_ints`] kind of quantized morph target deltas.
pub(super) const SHARE_MORPH_QUANTIZED: u8 = 2;

/// An integer component type of a (quantized) vertex attribute.
pub(super) trait IntComponent: Copy + Into<i64> {
    /// The glTF component type.
    const TYPE: accessor::ComponentType;
    /// Its size in bytes.
    const BYTES: usize;
    /// Appends the little-endian bytes.
    fn put(self, out: &mut Vec<u8>);
}

macro_rules! int_component {
    ($t:ty, $c:ident) => {
        impl IntComponent for $t {
            const TYPE: accessor::ComponentType = accessor::ComponentType::$c;
            const BYTES: usize = std::mem::size_of::<$t>();
            fn put(self, out: &mut Vec<u8>) {
                out.extend_from_slice(&self.to_le_bytes());
            }
        }
    };
}
int_component!(i8, I8);
int_component!(u8, U8);
int_component!(i16, I16);
int_component!(u16, U16);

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

/// How a key time becomes an `f32` (scene-format.md, "What the glTF holds").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum KeyRounding {
    /// The `f32` nearest the time: LINEAR keys, whose value at `i / fps` is then off by at most
    /// half an `f32` step of time's worth of motion.
    Nearest,
    /// The largest `f32` not after the time: STEP keys, so that a viewer sampling at exactly
    /// `i / fps` (in `f64`) is already at or past key `i` and shows frame `i`, not frame `i - 1`.
    Floor,
}

/// The largest finite `f32` not above `t`, or `None` when there is none in range (NaN, infinite,
/// or beyond `f32`'s range).
pub(super) fn f32_floor(t: f64) -> Option<f32> {
    let x = f32_of(t)?;
    if f64::from(x) > t {
        let below = x.next_down();
        below.is_finite().then_some(below)
    } else {
        Some(x)
    }
}

/// Key times as `f32` by `rounding`, checked: finite, >= 0, strictly increasing after rounding.
pub(super) fn key_times_f32(
    item: &str,
    times: &[f64],
    rounding: KeyRounding,
) -> Result<Vec<f32>, ExportError> {
    let mut out = Vec::with_capacity(times.len());
    for (i, &t) in times.iter().enumerate() {
        let bad = || ExportError::BadTimes {
            item: item.to_owned(),
            index: i,
        };
        let x = match rounding {
            KeyRounding::Nearest => f32_of(t),
            KeyRounding::Floor => f32_floor(t),
        };
        let x = x.filter(|x| *x >= 0.0).ok_or_else(bad)?;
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
            fallback_bytes: None,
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

    /// An integer vertex attribute accessor (normalized or not) in a view of its own, each
    /// element padded to a multiple of 4 bytes (glTF's vertex attribute alignment, with
    /// `byteStride` when padded); `bounds` adds min/max (the integer values).
    pub(super) fn ints<T: IntComponent, const N: usize>(
        &mut self,
        data: &[[T; N]],
        normalized: bool,
        bounds: bool,
    ) -> Index<json::Accessor> {
        let element = N * T::BYTES;
        let stride = element.next_multiple_of(4);
        let mut bytes = Vec::with_capacity(data.len() * stride);
        for e in data {
            for c in e {
                c.put(&mut bytes);
            }
            bytes.resize(bytes.len() + stride - element, 0);
        }
        let (min, max) = if bounds && !data.is_empty() {
            let mut lo = [i64::MAX; N];
            let mut hi = [i64::MIN; N];
            for e in data {
                for k in 0..N {
                    lo[k] = lo[k].min(e[k].into());
                    hi[k] = hi[k].max(e[k].into());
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
        let view = self.view(&bytes, Some(buffer::Target::ArrayBuffer));
        if stride != element {
            self.root.buffer_views[view.value()].byte_stride = Some(buffer::Stride(stride));
        }
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(data.len()),
            component_type: Valid(accessor::GenericComponentType(T::TYPE)),
            extensions: None,
            extras: None,
            type_: Valid(type_),
            min,
            max,
            name: None,
            normalized,
            sparse: None,
        })
    }

    /// Like [`Builder::ints`] (normalized, with bounds), but identical data of the same `kind`
    /// shares one accessor.
    pub(super) fn shared_ints<const N: usize>(
        &mut self,
        kind: u8,
        data: &[[i16; N]],
    ) -> Index<json::Accessor> {
        let key = (
            kind,
            data.iter()
                .flatten()
                .map(|x| u32::from(*x as u16))
                .collect::<Vec<u32>>(),
        );
        if let Some(&a) = self.shared.get(&key) {
            return a;
        }
        let a = self.ints(data, true, true);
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

    /// Key times (checked and rounded by [`key_times_f32`]) as an animation input with min/max; tracks with the
    /// same keys share one accessor.
    pub(super) fn times(
        &mut self,
        item: &str,
        times: &[f64],
        rounding: KeyRounding,
    ) -> Result<Index<json::Accessor>, ExportError> {
        let t: Vec<[f32; 1]> = key_times_f32(item, times, rounding)?
            .into_iter()
            .map(|x| [x])
            .collect();
        Ok(self.shared_floats(SHARE_TIMES, &t, None, true))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Frame times `i / fps` of a clip, as the bake computes them.
    fn frame_times(fps: f64, n: usize) -> Vec<f64> {
        (0..n).map(|i| i as f64 / fps).collect()
    }

    #[test]
    fn step_keys_are_the_largest_f32_not_after_each_frame_time() {
        // 12 fps is the case (7 of 12 nearest f32s land above i / fps); a long clip so
        // that keys reach times where an f32 step is large.
        for fps in [12.0, 24.0, 25.0, 30.0] {
            let times = frame_times(fps, 100_000);
            let keys = key_times_f32("clip", &times, KeyRounding::Floor).unwrap();
            let mut above_nearest = 0;
            for (i, (&k, &t)) in keys.iter().zip(&times).enumerate() {
                assert!(f64::from(k) <= t, "{fps} fps frame {i}: key {k} after {t}");
                let next = k.next_up();
                assert!(
                    f64::from(next) > t,
                    "{fps} fps frame {i}: {next} is larger and still not after {t}"
                );
                if f64::from(t as f32) > t {
                    above_nearest += 1;
                }
            }
            assert!(
                above_nearest > 0,
                "{fps} fps: nearest never above, test is idle"
            );
        }
    }

    #[test]
    fn linear_keys_are_the_nearest_f32() {
        for fps in [12.0, 24.0, 25.0, 30.0] {
            let times = frame_times(fps, 10_000);
            let keys = key_times_f32("clip", &times, KeyRounding::Nearest).unwrap();
            for (&k, &t) in keys.iter().zip(&times) {
                let d = (f64::from(k) - t).abs();
                assert!(d <= (f64::from(k.next_up()) - t).abs(), "{t}: {k}");
                assert!(d <= (f64::from(k.next_down()) - t).abs(), "{t}: {k}");
            }
        }
    }

    #[test]
    fn step_keys_move_down_exactly_where_the_nearest_f32_is_late() {
        // 12 fps, one second: the nearest f32 of 1/12, 2/12, 4/12, 8/12 and 11/12 lies above
        // the f64 frame time; only those keys move, by one f32 step.
        let times = frame_times(12.0, 12);
        let nearest = key_times_f32("c", &times, KeyRounding::Nearest).unwrap();
        let floor = key_times_f32("c", &times, KeyRounding::Floor).unwrap();
        let late: Vec<usize> = (0..12)
            .filter(|&i| f64::from(nearest[i]) > times[i])
            .collect();
        assert_eq!(late, [1, 2, 4, 8, 11]);
        for i in 0..12 {
            let expected = if late.contains(&i) {
                nearest[i].next_down()
            } else {
                nearest[i]
            };
            assert_eq!(floor[i], expected, "frame {i}");
        }
    }

    #[test]
    fn key_times_reject_bad_input() {
        for r in [KeyRounding::Nearest, KeyRounding::Floor] {
            assert!(key_times_f32("x", &[0.0, 1.0, 2.0], r).is_ok());
            // distinct as f64, equal as f32
            assert!(matches!(
                key_times_f32("x", &[1.0, 1.0 + 1e-12], r),
                Err(ExportError::BadTimes { index: 1, .. })
            ));
            assert!(matches!(
                key_times_f32("x", &[-1.0], r),
                Err(ExportError::BadTimes { index: 0, .. })
            ));
            assert!(matches!(
                key_times_f32("x", &[0.0, f64::NAN], r),
                Err(ExportError::BadTimes { index: 1, .. })
            ));
            assert!(matches!(
                key_times_f32("x", &[1e300], r),
                Err(ExportError::BadTimes { index: 0, .. })
            ));
        }
        assert_eq!(
            key_times_f32("x", &[-0.0], KeyRounding::Floor).unwrap(),
            [0.0]
        );
        assert!(key_times_f32("x", &[-0.0], KeyRounding::Floor).unwrap()[0].is_sign_positive());
    }
}
