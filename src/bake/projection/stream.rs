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

/// The sample weights, component by component, padded to 8 lanes (the last repeats the
/// centroid) so the per-sample arithmetic of [`lit_errors`] runs as vector lanes.
const WEIGHTS: [[f64; 8]; 3] = {
    let mut w = [[0.0; 8]; 3];
    let mut k = 0;
    while k < 8 {
        let s = if k < K { k } else { 3 };
        w[0][k] = SAMPLES[s][0];
        w[1][k] = SAMPLES[s][1];
        w[2][k] = SAMPLES[s][2];
        k += 1;
    }
    w
};

/// The errors at the [`SAMPLES`] of working triangle `tri` as its own piece (corner UVs snapped
/// to the slide as the piece's are), written into `out`; their max and the samples without an
/// exact UV. The error probe's arithmetic for a piece of flat points (the sample's flat point
/// projected by [`crate::geom::SlideFrame::project`], its UV against the interpolated one),
/// operation for operation in the same order, so the same bits; written lane by lane over the
/// samples (no fused operations), which the compiler turns into vector instructions.
fn lit_errors(work: &SurfaceWork, tri: [u32; 3], out: &mut [f32]) -> (f64, u32) {
    let input = work.input;
    let f = &input.frame;
    let l = input.light;
    let v = tri.map(|k| &work.verts[k as usize]);
    let uv = v.map(|v| snap_to_rectangle(v.uv.unwrap_or(DVec2::ZERO)));
    let p = v.map(|v| v.at.point);
    let num = (f.center - l).dot(f.forward);
    let (mut e, mut valid) = ([0.0f64; 8], [false; 8]);
    for k in 0..8 {
        let w = [WEIGHTS[0][k], WEIGHTS[1][k], WEIGHTS[2][k]];
        let x = p[0].x * w[0] + p[1].x * w[1] + p[2].x * w[2];
        let y = p[0].y * w[0] + p[1].y * w[1] + p[2].y * w[2];
        let z = p[0].z * w[0] + p[1].z * w[1] + p[2].z * w[2];
        let (dx, dy, dz) = (x - l.x, y - l.y, z - l.z);
        let den = dx * f.forward.x + dy * f.forward.y + dz * f.forward.z;
        let s = num / den;
        let (qx, qy, qz) = (l.x + dx * s, l.y + dy * s, l.z + dz * s);
        let (cx, cy, cz) = (qx - f.center.x, qy - f.center.y, qz - f.center.z);
        let u = (cx * f.right.x + cy * f.right.y + cz * f.right.z) / f.width + 0.5;
        let t = 0.5 - (cx * f.up.x + cy * f.up.y + cz * f.up.z) / f.height;
        let su = uv[0].x * w[0] + uv[1].x * w[1] + uv[2].x * w[2];
        let sv = uv[0].y * w[0] + uv[1].y * w[1] + uv[2].y * w[2];
        let (eu, ev) = ((u - su) * input.texels.x, (t - sv) * input.texels.y);
        // `project`'s and `exact_uv`'s conditions: in front of the lamp, beyond the slide
        valid[k] = den > 0.0 && num > 0.0 && s <= 1.0;
        e[k] = if valid[k] {
            (eu * eu + ev * ev).sqrt()
        } else {
            0.0
        };
    }
    let (mut max, mut fallbacks) = (0.0f64, 0);
    for k in 0..K {
        fallbacks += u32::from(!valid[k]);
        out[k] = e[k] as f32;
        max = max.max(e[k]);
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
    /// The lane-wise errors are the error probe's, bit for bit, on every lit triangle of a
    /// wavy mesh under a low lamp (strongly projective UVs), with its fallbacks.
    #[test]
    fn lit_errors_are_the_probes_bit_for_bit() {
        use crate::bake::error::ErrorProbe;
        use crate::bake::projection::ProjectionInput;
        use crate::geom::{Similarity, SlideFrame};
        use crate::scene::ProjectionMethod;
        use crate::surface::{IntersectMethod, MeshSurface, PosedSurface};
        use glam::DVec3;
        let m = crate::bake::projection::surface_method::tests::wavy_grid(50);
        let surface =
            PosedSurface::new("wave", Box::new(MeshSurface::new(m)), Similarity::IDENTITY);
        let light = DVec3::new(-2.5, -0.5, 1.2);
        let center = light + (DVec3::ZERO - light) / 3.0;
        let frame = SlideFrame::new(center, center - light, DVec3::Z, 0.3, 0.9, 0.7).unwrap();
        let input = ProjectionInput {
            surface: &surface,
            light,
            frame,
            eye: DVec3::new(0.5, -3.0, 2.0),
            texels: DVec2::new(2048.0, 1500.0),
            method: ProjectionMethod::Surface,
            intersect: IntersectMethod::Exact,
            resolution: [1, 1],
            shadows: false,
            brightness: 0.3,
            tolerance: 0.5,
            refine: false,
            progress: &crate::progress::Silent,
        };
        let probe = ErrorProbe {
            flat_pieces_exact: true,
            surface: &surface,
            eye: input.eye,
            exact_uv: |p| input.exact_uv(p),
            texels: input.texels,
        };
        let tess = surface.tessellate([1, 1]);
        let work = SurfaceWork::new(&input, tess.vertices);
        let mut checked = 0;
        for &t in &tess.triangles {
            let mut pieces = Vec::new();
            use crate::bake::projection::Working;
            work.pieces(t, 0, &mut pieces);
            if !work.trivial(t) || pieces.len() != 1 {
                continue;
            }
            let piece = &pieces[0];
            let mut want = [0.0; 7];
            let e = probe.triangle([&piece[0].1, &piece[1].1, &piece[2].1], &mut want);
            let mut got = [0.0f32; 7];
            let (max, fallbacks) = lit_errors(&work, t, &mut got);
            assert_eq!(max.to_bits(), e.max.to_bits(), "{t:?}");
            assert_eq!(fallbacks, e.fallbacks, "{t:?}");
            assert_eq!(got, want.map(|x| x as f32), "{t:?}");
            checked += 1;
        }
        assert!(checked > 2000, "{checked} lit triangles checked");
    }
}
