//! The surface method's streaming pass over a mesh's own triangles: most of them need no
//! clipping and no split, and those are measured and written straight from their vertices.
//!
//! On a mesh a flat triangle is the true surface, so a triangle that lies inside the slide and
//! is lit throughout ([`SurfaceWork::trivial`]) is its own piece, and its texture error at the
//! probe's samples ([`SAMPLES`]) is the projective UV of the sample's flat point against the
//! linearly interpolated UV: [`lit_errors`] computes exactly the arithmetic the error probe
//! does for such a piece (the same operations in the same order, so the same bits), without
//! building the piece or the probe's per-triangle record. Each triangle gets one byte of class
//! and, when lit, its seven f32 samples in one flat list allocated once; only the rest (clipped
//! by the slide plane or rectangle, crossed by a shadow border, above the tolerance, or not on
//! a mesh) goes to the refinement driver. Assembly then walks the triangles in their order, so
//! the output (vertex numbering included) is the one the driver's path makes.
//!
//! The error summary's 99th percentile is a radix selection ([`summarize_samples`]): a
//! histogram of the samples' top 16 bits finds the bucket holding the rank, and only that
//! bucket is selected in; the value is the one a full selection gives.

use glam::DVec2;
use rayon::prelude::*;

use super::Refined;
use super::assemble::Assembler;
use super::surface_method::SurfaceWork;
use crate::bake::clip::snap_to_rectangle;
use crate::bake::error::{SAMPLES, UvVertex};
use crate::bake::{BakeStats, BakedMesh};
use crate::surface::SurfaceParam;

/// Samples per triangle.
const K: usize = SAMPLES.len();

/// Triangles per parallel task of the streaming pass.
const CHUNK: usize = 4096;

/// The triangle makes no piece (behind the slide plane, outside the slide, or unlit).
pub(super) const EMPTY: u8 = 0;
/// The triangle is its own piece, within the tolerance: its samples are in [`Streamed`].
pub(super) const LIT: u8 = 1;
/// The triangle goes to the refinement driver.
pub(super) const HARD: u8 = 2;

/// What the streaming pass made of every working triangle.
pub(super) struct Streamed {
    /// Per triangle: [`EMPTY`], [`LIT`] or [`HARD`].
    pub class: Vec<u8>,
    /// `K` sample errors (texels) per triangle, written for [`LIT`] ones.
    samples: Vec<f32>,
    /// Samples of [`LIT`] triangles with no exact UV (measured as 0, as the probe does).
    fallbacks: u64,
}

impl Streamed {
    /// Indices of the [`HARD`] triangles, in order.
    pub fn hard(&self) -> Vec<u32> {
        (0..self.class.len() as u32)
            .filter(|&i| self.class[i as usize] == HARD)
            .collect()
    }
}

/// The errors at the [`SAMPLES`] of working triangle `v` as its own piece (corner UVs snapped
/// to the slide as the piece's are), written into `out`; their max and the samples without an
/// exact UV. The error probe's arithmetic for a piece of flat points, operation for operation.
fn lit_errors(work: &SurfaceWork, tri: [u32; 3], out: &mut [f32]) -> (f64, u32) {
    let input = work.input;
    let v = tri.map(|k| &work.verts[k as usize]);
    let uv = v.map(|v| snap_to_rectangle(v.uv.unwrap_or(DVec2::ZERO)));
    let p = v.map(|v| v.at.point);
    let (mut max, mut fallbacks) = (0.0f64, 0);
    for (k, w) in SAMPLES.iter().enumerate() {
        let flat = p[0] * w[0] + p[1] * w[1] + p[2] * w[2];
        let shown = uv[0] * w[0] + uv[1] * w[1] + uv[2] * w[2];
        let e = match input.exact_uv(flat) {
            Some(exact) => ((exact - shown) * input.texels).length(),
            None => {
                fallbacks += 1;
                0.0
            }
        };
        out[k] = e as f32;
        max = max.max(e);
    }
    (max, fallbacks)
}

/// The class of working triangle `tri` (its samples into `out` when [`LIT`]) and its
/// samples' fallbacks.
fn classify_one(work: &SurfaceWork, tri: [u32; 3], tolerance: f64, out: &mut [f32]) -> (u8, u32) {
    if !work.trivial(tri) {
        return (HARD, 0);
    }
    let v = tri.map(|k| &work.verts[k as usize]);
    let inside = v.iter().all(|v| !v.behind && v.outside == 0);
    if !(inside && v.iter().all(|v| v.lit)) {
        return (EMPTY, 0);
    }
    if v.iter().any(|v| v.at.param != SurfaceParam::Flat) {
        return (HARD, 0);
    }
    match lit_errors(work, tri, out) {
        (max, fallbacks) if max <= tolerance => (LIT, fallbacks),
        _ => (HARD, 0),
    }
}

/// The streaming pass over `tris` (module docs), in parallel.
pub(super) fn classify(work: &SurfaceWork, tris: &[[u32; 3]], tolerance: f64) -> Streamed {
    let mut class = vec![EMPTY; tris.len()];
    // zeroed by the allocator (pages untouched until written)
    let mut samples = vec![0.0f32; K * tris.len()];
    let fallbacks = class
        .par_chunks_mut(CHUNK)
        .zip(samples.par_chunks_mut(K * CHUNK))
        .zip(tris.par_chunks(CHUNK))
        .map(|((class, samples), tris)| {
            let mut fallbacks = 0u64;
            for ((c, s), &t) in class.iter_mut().zip(samples.chunks_mut(K)).zip(tris) {
                let (got, fb) = classify_one(work, t, tolerance, s);
                *c = got;
                fallbacks += fb as u64;
            }
            fallbacks
        })
        .sum();
    Streamed {
        class,
        samples,
        fallbacks,
    }
}

/// The output mesh: `tris` walked in order, [`LIT`] triangles written from their vertices and
/// [`HARD`] ones (the `hard` list, in order) from what the driver kept or rebuilt of them;
/// `refined` holds the driver's results for `hard`, which were left unsplit.
pub(super) fn assemble(
    work: &SurfaceWork,
    tris: &[[u32; 3]],
    streamed: Streamed,
    refined: Option<&Refined>,
    stats: BakeStats,
) -> BakedMesh {
    use super::Working;
    let input = work.input;
    let Streamed {
        class,
        mut samples,
        mut fallbacks,
    } = streamed;
    let mut out = Assembler::new(input.light, input.brightness, tris.len());
    out.reserve_work(work.verts.len());
    let corner = |k: u32| {
        let v = &work.verts[k as usize];
        UvVertex {
            at: v.at,
            uv: snap_to_rectangle(v.uv.unwrap_or(DVec2::ZERO)),
        }
    };
    let mut rebuilt = Vec::new();
    let mut extra: Vec<f32> = Vec::new();
    let (mut kept, mut h) = (0usize, 0usize);
    for (i, &t) in tris.iter().enumerate() {
        match class[i] {
            LIT => {
                out.add_work(t, corner);
                samples.copy_within(K * i..K * (i + 1), kept);
                kept += K;
            }
            HARD => {
                let r = refined.expect("hard triangles were refined");
                let p = &r.probed[h];
                h += 1;
                let (s, fb) = p.frame(0);
                extra.extend_from_slice(s);
                fallbacks += fb as u64;
                match p.kept(0) {
                    Some(pieces) => pieces.iter().for_each(|piece| out.add(piece)),
                    None => {
                        rebuilt.clear();
                        work.pieces(t, 0, &mut rebuilt);
                        rebuilt.iter().for_each(|piece| out.add(piece));
                    }
                }
            }
            _ => {}
        }
    }
    samples.truncate(kept);
    samples.extend_from_slice(&extra);
    out.finish_summarized(summarize_samples(&samples), fallbacks, stats)
}

/// A key whose unsigned order is `f32::total_cmp`'s order.
fn order_key(x: f32) -> u32 {
    let b = x.to_bits();
    if b >> 31 == 1 { !b } else { b | 1 << 31 }
}

/// The f32 of an [`order_key`].
fn from_order_key(k: u32) -> f32 {
    f32::from_bits(if k >> 31 == 1 { k & !(1 << 31) } else { !k })
}

/// Max and nearest-rank 99th percentile of `samples`: the same two values as
/// [`crate::bake::error::summarize_f32`], by a radix selection (module docs) that reads the
/// samples twice and sorts nothing but one bucket of them.
pub(super) fn summarize_samples(samples: &[f32]) -> (f64, f64) {
    if samples.is_empty() {
        return (0.0, 0.0);
    }
    let max = samples.iter().fold(0.0, |m: f64, &x| m.max(x as f64));
    let rank = ((0.99 * samples.len() as f64).ceil() as usize).clamp(1, samples.len());
    let mut hist = vec![0usize; 1 << 16];
    for &x in samples {
        hist[(order_key(x) >> 16) as usize] += 1;
    }
    let (mut below, mut bucket) = (0usize, 0usize);
    while below + hist[bucket] < rank {
        below += hist[bucket];
        bucket += 1;
    }
    let mut inside: Vec<u32> = samples
        .iter()
        .map(|&x| order_key(x))
        .filter(|&k| (k >> 16) as usize == bucket)
        .collect();
    let (_, &mut k, _) = inside.select_nth_unstable(rank - 1 - below);
    (max, from_order_key(k) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bake::error::summarize_f32;
    use crate::math::rng::SplitMix64;

    /// The radix selection gives the full selection's max and p99 at every size, with ties,
    /// zeros, values spread over many binades and values packed into one bucket.
    #[test]
    fn radix_summary_equals_the_full_selection() {
        let mut rng = SplitMix64::new(29);
        for n in [1usize, 2, 3, 7, 99, 100, 101, 1000, 4321, 100_000] {
            for spread in [false, true] {
                let samples: Vec<f32> = (0..n)
                    .map(|k| match k % 7 {
                        0 => 0.0,
                        1 => 0.25,
                        _ if spread => (10f64.powf(rng.range(-12.0, 3.0))) as f32,
                        _ => rng.range(1.0, 1.001) as f32,
                    })
                    .collect();
                let mut copy = samples.clone();
                assert_eq!(
                    summarize_samples(&samples),
                    summarize_f32(&mut copy),
                    "n = {n}, spread {spread}"
                );
            }
        }
        assert_eq!(summarize_samples(&[]), (0.0, 0.0));
    }

    /// The order keys sort as `total_cmp` does and decode back to the same bits.
    #[test]
    fn order_keys_keep_the_total_order() {
        let xs = [-1.0f32, -0.0, 0.0, 1e-30, 0.5, 1.0, f32::INFINITY, f32::NAN];
        for w in xs.windows(2) {
            assert!(order_key(w[0]) < order_key(w[1]), "{} {}", w[0], w[1]);
        }
        for x in xs {
            assert_eq!(from_order_key(order_key(x)).to_bits(), x.to_bits());
        }
    }
}
