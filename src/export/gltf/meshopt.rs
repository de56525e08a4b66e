//! `[output] compress = "meshopt"`: the bufferViews of vertex data, indices, morph deltas and
//! animation keys stored with EXT_meshopt_compression's codecs (through the `meshopt` crate,
//! meshoptimizer's own encoder), over the data `compress = "quantize"` writes.
//!
//! What is written:
//!
//! - Every bufferView that an accessor reads (images stay as they are) is encoded, and kept
//!   encoded only where that is smaller: vertex attributes, morph deltas and animation inputs
//!   and outputs in mode `ATTRIBUTES` (bitstream version 0, header `0xa0`, the one the extension
//!   specifies), triangle indices in mode `TRIANGLES`, other indices in mode `INDICES`. No
//!   filter is used, so every codec is lossless: a decoder gets back the bytes a `quantize` file
//!   holds, except that `TRIANGLES` may rotate a triangle's three corners (its winding and the
//!   triangles' order stay).
//! - The encoded bytes are in buffer 0 (the GLB's BIN chunk or the `.bin`); each encoded view's
//!   own `buffer` is buffer 1, a placeholder without data (`{"byteLength": n, "extensions":
//!   {"EXT_meshopt_compression": {"fallback": true}}}`, as long as all the views decoded), so
//!   the extension is in `extensionsRequired`: a loader without it (Blender 3.4) refuses the
//!   file rather than showing garbage. three.js loads it with `GLTFLoader.setMeshoptDecoder`.
//!
//! gltf-json has no fields for these extensions (without its `extensions` feature), so the pass
//! returns them as [`Patches`], which [`json_bytes`] writes into the JSON.

use gltf_json as json;
use json::validation::{Checked::Valid, USize64};
use json::{Index, accessor, buffer, mesh};
use serde_json::Value;

use super::super::ExportError;
use super::super::files;
use super::buffer::Builder;

/// The extension's name, in `extensionsUsed` and `extensionsRequired`.
pub(super) const EXTENSION: &str = "EXT_meshopt_compression";

/// Largest `byteStride` mode `ATTRIBUTES` takes (the extension's limit is 256; slidecast writes
/// at most 16: a VEC4 of `f32`).
const MAX_ATTRIBUTE_STRIDE: usize = 64;

/// What the JSON needs beyond gltf-json's fields: each encoded view's extension object and the
/// placeholder buffer's index.
#[derive(Debug, Default)]
pub(super) struct Patches {
    /// `(bufferView index, its EXT_meshopt_compression object)`.
    views: Vec<(usize, Value)>,
    /// The placeholder buffer (1).
    fallback_buffer: usize,
}

/// How a view is encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Attributes,
    Triangles,
    Indices,
}

impl Mode {
    fn name(self) -> &'static str {
        match self {
            Mode::Attributes => "ATTRIBUTES",
            Mode::Triangles => "TRIANGLES",
            Mode::Indices => "INDICES",
        }
    }
}

/// The layout of one view: what reads it and how.
#[derive(Clone, Copy, Debug)]
struct Layout {
    mode: Mode,
    stride: usize,
    count: usize,
}

/// Bytes of one element of accessor `a`.
fn element_size(a: &json::Accessor) -> Option<usize> {
    let Valid(accessor::GenericComponentType(ct)) = a.component_type else {
        return None;
    };
    let Valid(t) = a.type_ else { return None };
    Some(ct.size() * t.multiplicity())
}

/// Each view's layout, `None` for views no accessor reads (images), read by more than one, or
/// whose layout no mode takes.
fn layouts(root: &json::Root) -> Vec<Option<Layout>> {
    let mut triangle_indices = vec![false; root.accessors.len()];
    let mut other_indices = vec![false; root.accessors.len()];
    for p in root.meshes.iter().flat_map(|m| &m.primitives) {
        if let Some(i) = p.indices {
            let triangles = matches!(p.mode, Valid(mesh::Mode::Triangles));
            let marks = if triangles {
                &mut triangle_indices
            } else {
                &mut other_indices
            };
            marks[i.value()] = true;
        }
    }
    let mut readers = vec![0usize; root.buffer_views.len()];
    let mut out: Vec<Option<Layout>> = vec![None; root.buffer_views.len()];
    for (k, a) in root.accessors.iter().enumerate() {
        let Some(v) = a.buffer_view else { continue };
        readers[v.value()] += 1;
        let view = &root.buffer_views[v.value()];
        let Some(element) = element_size(a) else {
            continue;
        };
        let stride = view.byte_stride.map_or(element, |s| s.0);
        let count = a.count.0 as usize;
        let whole = a.byte_offset.is_none_or(|o| o.0 == 0)
            && a.sparse.is_none()
            && (stride * count) as u64 == view.byte_length.0;
        let is_index = matches!(view.target, Some(Valid(buffer::Target::ElementArrayBuffer)));
        let mode =
            if is_index && triangle_indices[k] && !other_indices[k] && count.is_multiple_of(3) {
                Mode::Triangles
            } else if is_index {
                Mode::Indices
            } else {
                Mode::Attributes
            };
        let fits = match mode {
            Mode::Attributes => stride.is_multiple_of(4) && stride <= MAX_ATTRIBUTE_STRIDE,
            Mode::Triangles | Mode::Indices => stride == 2 || stride == 4,
        };
        out[v.value()] = (whole && fits && count > 0).then_some(Layout {
            mode,
            stride,
            count,
        });
    }
    for (o, n) in out.iter_mut().zip(readers) {
        if n != 1 {
            *o = None;
        }
    }
    out
}

/// `bytes` (`count` elements of `S` bytes) through the attribute codec, version 0.
fn encode_attributes_as<const S: usize>(bytes: &[u8]) -> Result<Vec<u8>, ExportError> {
    let elements: Vec<[u8; S]> = bytes
        .chunks_exact(S)
        .map(|c| c.try_into().expect("chunks of S bytes"))
        .collect();
    meshopt::encode_vertex_buffer_level(&elements, 2, Some(0))
        .map_err(|e| ExportError::Internal(format!("meshopt attribute codec: {e}")))
}

/// `bytes` through the attribute codec for `stride` (a multiple of 4 up to
/// [`MAX_ATTRIBUTE_STRIDE`]).
fn encode_attributes(bytes: &[u8], stride: usize) -> Result<Vec<u8>, ExportError> {
    macro_rules! by_stride {
        ($($s:literal)*) => {
            match stride {
                $($s => encode_attributes_as::<$s>(bytes),)*
                _ => Err(ExportError::Internal(format!("meshopt: no attribute stride {stride}"))),
            }
        };
    }
    by_stride!(4 8 12 16 20 24 28 32 36 40 44 48 52 56 60 64)
}

/// Little-endian indices of `stride` bytes each.
fn read_indices(bytes: &[u8], stride: usize) -> Vec<u32> {
    bytes
        .chunks_exact(stride)
        .map(|c| match c {
            [a, b] => u32::from(u16::from_le_bytes([*a, *b])),
            _ => u32::from_le_bytes([c[0], c[1], c[2], c[3]]),
        })
        .collect()
}

/// The encoded bytes of one view.
fn encode(bytes: &[u8], l: Layout) -> Result<Vec<u8>, ExportError> {
    let codec = |e: meshopt::Error| ExportError::Internal(format!("meshopt index codec: {e}"));
    match l.mode {
        Mode::Attributes => encode_attributes(bytes, l.stride),
        Mode::Triangles => {
            let indices = read_indices(bytes, l.stride);
            let vertices = indices.iter().max().map_or(0, |m| *m as usize + 1);
            meshopt::encode_index_buffer(&indices, vertices).map_err(codec)
        }
        Mode::Indices => {
            let indices = read_indices(bytes, l.stride);
            let vertices = indices.iter().max().map_or(0, |m| *m as usize + 1);
            meshopt::encode_index_sequence(&indices, vertices).map_err(codec)
        }
    }
}

/// Encodes the builder's views (see the module doc): rewrites its binary buffer and views, adds
/// the extension to `extensionsUsed` and `extensionsRequired`, and returns what the JSON still
/// needs; `None` when no view got smaller (the document is then left as it was). Call it after
/// every accessor is written and before the buffers are.
pub(super) fn compress(b: &mut Builder) -> Result<Option<Patches>, ExportError> {
    let layouts = layouts(&b.root);
    let old = std::mem::take(&mut b.bin);
    let mut encoded: Vec<Option<Vec<u8>>> = Vec::with_capacity(layouts.len());
    for (view, layout) in b.root.buffer_views.iter().zip(&layouts) {
        let start = view.byte_offset.map_or(0, |o| o.0) as usize;
        let raw = &old[start..start + view.byte_length.0 as usize];
        let e = match layout {
            Some(l) => Some(encode(raw, *l)?).filter(|e| e.len() < raw.len()),
            None => None,
        };
        encoded.push(e);
    }
    if encoded.iter().all(Option::is_none) {
        b.bin = old;
        return Ok(None);
    }
    let fallback_buffer = 1;
    let mut patches = Patches {
        views: Vec::new(),
        fallback_buffer,
    };
    let mut bin = Vec::with_capacity(old.len() / 2);
    let mut fallback_len = 0usize;
    for (k, (view, e)) in b.root.buffer_views.iter_mut().zip(&encoded).enumerate() {
        let start = view.byte_offset.map_or(0, |o| o.0) as usize;
        let len = view.byte_length.0 as usize;
        files::pad4(&mut bin, 0);
        match (e, layouts[k]) {
            (Some(e), Some(l)) => {
                let at = bin.len();
                bin.extend_from_slice(e);
                fallback_len = fallback_len.next_multiple_of(4);
                view.buffer = Index::new(fallback_buffer as u32);
                view.byte_offset = Some(USize64::from(fallback_len));
                fallback_len += len;
                patches.views.push((
                    k,
                    serde_json::json!({
                        "buffer": 0,
                        "byteOffset": at,
                        "byteLength": e.len(),
                        "byteStride": l.stride,
                        "count": l.count,
                        "mode": l.mode.name(),
                    }),
                ));
            }
            _ => {
                view.byte_offset = Some(USize64::from(bin.len()));
                bin.extend_from_slice(&old[start..start + len]);
            }
        }
    }
    b.bin = bin;
    b.fallback_bytes = Some(fallback_len.next_multiple_of(4));
    b.extensions_used.push(EXTENSION.to_owned());
    b.root.extensions_required.push(EXTENSION.to_owned());
    Ok(Some(patches))
}

/// The document's JSON, with `patches` written in where there are any.
pub(super) fn json_bytes(
    root: &json::Root,
    patches: Option<&Patches>,
) -> Result<Vec<u8>, ExportError> {
    let internal = |e: serde_json::Error| ExportError::Internal(e.to_string());
    let bytes = serde_json::to_vec(root).map_err(internal)?;
    let Some(p) = patches else { return Ok(bytes) };
    // through the text, not `to_value`: a value keeps each f32 as the shortest text of its f64
    // (0.800000011920929), the text as the shortest of the f32 (0.8)
    let mut v: Value = serde_json::from_slice(&bytes).map_err(internal)?;
    for (k, ext) in &p.views {
        let view = &mut v["bufferViews"][*k];
        view["extensions"] = serde_json::json!({ EXTENSION: ext });
    }
    v["buffers"][p.fallback_buffer]["extensions"] =
        serde_json::json!({ EXTENSION: { "fallback": true } });
    serde_json::to_vec(&v).map_err(internal)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attributes_round_trip_bit_for_bit_as_version_0() {
        let mut s = 11u64;
        let mut next = || {
            s = s.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z ^ (z >> 27)
        };
        for stride in [4usize, 8, 12, 16] {
            for count in [1usize, 15, 16, 17, 1000] {
                let bytes: Vec<u8> = (0..stride * count).map(|_| next() as u8).collect();
                let e = encode_attributes(&bytes, stride).unwrap();
                assert_eq!(e[0], 0xa0, "EXT_meshopt_compression's header byte");
                macro_rules! check {
                    ($s:literal) => {{
                        let d: Vec<[u8; $s]> = meshopt::decode_vertex_buffer(&e, count).unwrap();
                        assert_eq!(d.concat(), bytes, "stride {stride}, {count} elements");
                    }};
                }
                match stride {
                    4 => check!(4),
                    8 => check!(8),
                    12 => check!(12),
                    _ => check!(16),
                }
            }
        }
        assert!(encode_attributes(&[0; 6], 6).is_err());
    }

    #[test]
    fn triangles_keep_each_triangle_and_its_winding() {
        // a 20 x 20 grid of quads, u16 indices
        let n = 21u32;
        let mut tris = Vec::new();
        for y in 0..n - 1 {
            for x in 0..n - 1 {
                let v = y * n + x;
                tris.extend_from_slice(&[v, v + 1, v + n, v + 1, v + n + 1, v + n]);
            }
        }
        let bytes: Vec<u8> = tris
            .iter()
            .flat_map(|i| (*i as u16).to_le_bytes())
            .collect();
        let l = Layout {
            mode: Mode::Triangles,
            stride: 2,
            count: tris.len(),
        };
        let e = encode(&bytes, l).unwrap();
        assert_eq!(e[0], 0xe1, "EXT_meshopt_compression's triangle header");
        assert!(
            e.len() < bytes.len() / 4,
            "{} of {} bytes",
            e.len(),
            bytes.len()
        );
        let d: Vec<u16> = meshopt::decode_index_buffer(&e, tris.len()).unwrap();
        let canonical = |t: &[u32]| {
            let k = (0..3).min_by_key(|&k| t[k]).unwrap();
            [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
        };
        for (a, b) in tris.chunks(3).zip(d.chunks(3)) {
            let b: Vec<u32> = b.iter().map(|i| u32::from(*i)).collect();
            assert_eq!(canonical(a), canonical(&b));
        }
        // mode INDICES is exact
        let l = Layout {
            mode: Mode::Indices,
            ..l
        };
        let e = encode(&bytes, l).unwrap();
        assert_eq!(e[0], 0xd1);
        let d: Vec<u16> = meshopt::decode_index_sequence(&e, tris.len()).unwrap();
        assert!(d.iter().map(|i| u32::from(*i)).eq(tris.iter().copied()));
    }
}
