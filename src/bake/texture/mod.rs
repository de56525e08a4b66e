//! The texture bake (`[[texture]]`): the projections that land on a surface, baked into the
//! surface's own UV texture.
//!
//! Each texel is first evaluated at its centre, as one sample whose footprint is the whole
//! texel. A texel whose eight neighbours agree with it (all on the same chart and part, lit by
//! the same projectors at their centres) keeps that value: the picture is filtered over its
//! footprint by the mip chain, and nothing changes across it. Every other texel (a chart border,
//! a slide edge, a shadow border within a texel of it) takes `n x n` samples
//! ([`layout::Grid`]): the exact surface point each stands for
//! ([`layout`]: a mesh's UV triangles rasterised exactly, or an analytic surface's
//! parameterization), each projector's light there by the projection bake's rules
//! ([`sample`]: exact slide UV, inside the slide, shadow ray, shading `g`, the slide filtered
//! over the sample's footprint with its mip chain, [`filter`]), put together in linear light
//! ([`composite`]). A texel is the mean of its samples that lie on a chart; texels on no chart
//! are filled from the nearest chart texel out to `margin` texels ([`margin`]) and left
//! transparent black beyond. The result is 8-bit sRGB.
//!
//! Texel rows are baked in tiles of [`TILE_ROWS`], in parallel (rayon); each tile evaluates its
//! own centres and those of the rows just above and below it, so tiles are independent and the
//! output is the same for any number of threads. On a plane the centres no projector can light
//! are proven so by linear tests ([`sample::TexProjector::maybe_lit`]) and not evaluated, and
//! where no shadow ray is needed the others are lit from the row's linear forms
//! ([`sample::TexProjector::light_affine`]). Colours are encoded by an exact table
//! ([`filter::Srgb8Lut`]).

pub mod composite;
pub mod filter;
pub mod layout;
pub mod margin;
pub mod sample;

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use glam::DVec2;
use image::RgbaImage;
use rayon::prelude::*;

use crate::progress::Progress;
use crate::scene::TextureBlend;
use composite::{Base, composite};
use filter::Srgb8Lut;
use layout::{Grid, Layout, SampleHit};
use sample::{AffineRow, TexProjector};

/// Everything one texture bake needs.
pub struct TextureInput<'a> {
    /// Which surface point each sample stands for.
    pub layout: Layout<'a>,
    /// Texture size and samples per texel side.
    pub grid: Grid,
    /// The projectors, in the order they composite.
    pub projectors: Vec<TexProjector<'a>>,
    /// What the light falls on.
    pub base: Base,
    /// How the projectors' light is put together.
    pub blend: TextureBlend,
    /// Light reaching every texel (`blend = "light"`).
    pub ambient: f64,
    /// Texels outside the charts filled from the nearest chart texel.
    pub margin: u32,
    /// Filter the slides over each sample's footprint (off only for a reference).
    pub filter: bool,
    /// Told of each texel row done.
    pub progress: &'a dyn Progress,
}

/// What a texture bake did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TextureStats {
    /// Texels in the texture.
    pub texels: u64,
    /// Texels with at least one sample on a chart.
    pub chart_texels: u64,
    /// Texels with at least one sample lit by a projector.
    pub lit_texels: u64,
    /// Texels filled by the margin.
    pub margin_texels: u64,
    /// Shadow rays cast.
    pub shadow_rays: u64,
    /// Texels that took every sample (near a chart border, a slide edge or a shadow border);
    /// the others took their centre, filtered over the texel.
    pub supersampled_texels: u64,
    /// Wall time of the bake.
    pub time: Duration,
    /// The largest number of slide texels along one baked texel, over the lit samples.
    pub slide_texels_per_texel: f64,
    /// The texture size that would bring [`Self::slide_texels_per_texel`] to 1.
    pub size_for_one: [u32; 2],
}

/// A baked texture.
#[derive(Clone, Debug)]
pub struct BakedTexture {
    /// 8-bit sRGB RGBA, row 0 at the top (UV v = 0); alpha 255 on the charts and the margin.
    pub rgba: RgbaImage,
    /// Per texel: its samples on a chart.
    pub covered: Vec<u16>,
    /// Per texel: its samples lit by at least one projector.
    pub lit: Vec<u16>,
    /// Per texel: whether it took every sample (else its centre, filtered over the texel).
    pub supersampled: Vec<bool>,
    /// What the bake counted and measured.
    pub stats: TextureStats,
}

/// What the texel-centre pass found at one texel.
#[derive(Clone, Copy, Debug, Default)]
struct Centre {
    /// The centre lies on a chart.
    on: bool,
    part: u32,
    /// Bit `k`: projector `k` lights the centre.
    lit: u64,
    /// The centre's colour (linear RGB), filtered over the whole texel's footprint.
    colour: [f32; 3],
    /// Slide texels along the texel (lit centres).
    footprint: f32,
}

/// One texel row's counts (its linear RGB means over the covered samples are left in the
/// caller's buffer).
struct Row {
    supersampled: usize,
    rays: u64,
    footprint: f64,
}

/// Texel rows per tile: a tile evaluates its rows' centres and one row above and below it, so
/// tiles are independent (and the result the same for any number of threads).
pub const TILE_ROWS: u32 = 64;

/// One tile's counts (its texels are written into the texture's buffers).
#[derive(Default)]
struct Tile {
    supersampled: u64,
    rays: u64,
    footprint: f64,
}

/// A tile's rows of the texture's buffers (row-major, `w` texels a row).
struct TileOut<'a> {
    /// 8-bit sRGB RGBA: written for the texels on a chart (alpha 255), left as they were
    /// elsewhere.
    rgba: &'a mut [u8],
    covered: &'a mut [u16],
    lit: &'a mut [u16],
    supersampled: &'a mut [bool],
}

/// The texels of row `row` whose centres may be lit: those in some projector's
/// [`TexProjector::maybe_lit`] range on a plane (affine rows); all of them elsewhere.
/// On a plane, also each projector's [`AffineRow`] where every projector has one (no shadow
/// rays to cast), so the centres are lit from the rows' linear forms.
fn maybe_lit(input: &TextureInput, row: u32, mask: &mut [bool]) -> Option<Vec<AffineRow>> {
    let grid = input.grid;
    let line = match &input.layout {
        Layout::Param(p) => p.row_line(row, grid.width, grid.height).map(|l| (p, l)),
        Layout::Mesh(_) => None,
    };
    let Some((layout, (origin, step))) = line else {
        mask.fill(true);
        return None;
    };
    mask.fill(false);
    for p in &input.projectors {
        if let Some((lo, hi)) = p.maybe_lit(origin, step, mask.len()) {
            mask[lo..=hi].fill(true);
        }
    }
    let one = Grid { samples: 1, ..grid };
    let hit = layout.hit_at(one, 0, row as usize)?;
    input
        .projectors
        .iter()
        .map(|p| p.affine_row(origin, step, hit.normal, hit.dpdx, hit.dpdy))
        .collect()
}

/// The texel-centre pass over row `row`: each texel's centre as one sample of a texture with
/// one sample per texel (so its footprint is the texel's). On a plane, the texels no projector
/// can light ([`maybe_lit`]) take the unlit value without being evaluated.
fn centre_row(
    input: &TextureInput,
    row: u32,
    hits: &mut [Option<SampleHit>],
    mask: &mut [bool],
    rays: &mut u64,
    out: &mut Vec<Centre>,
) {
    let grid = Grid {
        samples: 1,
        ..input.grid
    };
    let affine = maybe_lit(input, row, mask);
    if affine.is_none() {
        input.layout.band(row, grid, mask, hits);
    }
    let step = DVec2::new(1.0 / f64::from(grid.width), 1.0 / f64::from(grid.height));
    let mut lights = Vec::with_capacity(input.projectors.len());
    let dark = vec![None; input.projectors.len()];
    // a plane's texels lit by none: on the chart (part 0), the base and the ambient light alone
    let unlit = |x: usize| {
        let base = input.base.at(0, grid.uv(x, row as usize), step);
        Centre {
            on: true,
            part: 0,
            lit: 0,
            colour: composite(input.blend, input.ambient, base, &dark).map(|c| c as f32),
            footprint: 0.0,
        }
    };
    let uniform = matches!(input.base, Base::Uniform(_)).then(|| unlit(0));
    out.clear();
    for (x, hit) in hits.iter().enumerate() {
        if !mask[x] {
            out.push(uniform.unwrap_or_else(|| unlit(x)));
            continue;
        }
        lights.clear();
        let (part, uv) = if let Some(rows) = &affine {
            for (p, r) in input.projectors.iter().zip(rows) {
                lights.push(p.light_affine(r, x, input.filter));
            }
            // the texel's UV only for a base that varies with it (a uniform base does not read it)
            let uv = if uniform.is_some() {
                DVec2::ZERO
            } else {
                grid.uv(x, row as usize)
            };
            (0, uv)
        } else {
            let Some(hit) = hit else {
                out.push(Centre::default());
                continue;
            };
            for p in &input.projectors {
                lights.push(p.light(hit, input.filter, rays));
            }
            (hit.part, hit.uv)
        };
        let lit = lights
            .iter()
            .enumerate()
            .fold(0u64, |m, (k, l)| m | (u64::from(l.is_some()) << (k % 64)));
        let base = input.base.at(part, uv, step);
        out.push(Centre {
            on: true,
            part,
            lit,
            colour: composite(input.blend, input.ambient, base, &lights).map(|c| c as f32),
            footprint: lights
                .iter()
                .flatten()
                .fold(0.0f64, |f, l| f.max(l.footprint)) as f32,
        });
    }
}

/// What two centres must agree on for the texels between them to skip their samples: whether
/// on a chart, the part, which projectors light it (off a chart part and lit are 0).
fn key(c: &Centre) -> u128 {
    (u128::from(c.on) << 96) | (u128::from(c.part) << 64) | u128::from(c.lit)
}

/// Which texels of row `cur` must be supersampled (keys of [`key`]): those that do not agree
/// with all eight neighbours (inside the texture; `prev`, `next`: the rows above and below,
/// `None` at the texture's edge), and chart texels on the texture's edge (a chart may run on
/// beyond it).
fn needs_samples(prev: Option<&[u128]>, cur: &[u128], next: Option<&[u128]>, need: &mut [bool]) {
    let w = cur.len();
    let on = 1u128 << 96;
    // column x agrees with the centre row's key there (above and below, inside the texture)
    let column =
        |x: usize| prev.is_none_or(|p| p[x] == cur[x]) && next.is_none_or(|n| n[x] == cur[x]);
    let mut here = column(0);
    let mut right = w > 1 && column(1);
    let mut left = true;
    for (x, slot) in need.iter_mut().enumerate().take(w) {
        let c = cur[x];
        let agree = here
            && (x == 0 || (left && cur[x - 1] == c))
            && (x + 1 == w || (right && cur[x + 1] == c));
        let edge = x == 0 || prev.is_none() || x + 1 == w || next.is_none();
        *slot = !agree || (c & on != 0 && edge);
        left = here;
        here = right;
        right = x + 2 < w && column(x + 2);
    }
}

/// Bakes the texture.
pub fn bake_texture(input: &TextureInput) -> BakedTexture {
    let started = Instant::now();
    let grid = input.grid;
    let (w, h) = (grid.width as usize, grid.height as usize);
    let done = AtomicUsize::new(0);
    let lut = Srgb8Lut::new();
    let mut rgba = RgbaImage::new(grid.width, grid.height);
    let mut covered = vec![0u16; w * h];
    let mut lit = vec![0u16; w * h];
    let mut supersampled = vec![false; w * h];
    let t = TILE_ROWS as usize * w;
    let tiles: Vec<Tile> = rgba
        .par_chunks_mut(4 * t)
        .zip(covered.par_chunks_mut(t))
        .zip(lit.par_chunks_mut(t))
        .zip(supersampled.par_chunks_mut(t))
        .enumerate()
        .map_init(
            || Scratch::new(grid),
            |scratch, (k, (((rgba, covered), lit), supersampled))| {
                let k = k as u32;
                let rows = k * TILE_ROWS..((k + 1) * TILE_ROWS).min(grid.height);
                let out = TileOut {
                    rgba,
                    covered,
                    lit,
                    supersampled,
                };
                bake_tile(input, rows, &done, scratch, &lut, out)
            },
        )
        .collect();
    let mut stats = TextureStats {
        texels: (w * h) as u64,
        ..TextureStats::default()
    };
    for t in tiles {
        stats.supersampled_texels += t.supersampled;
        stats.shadow_rays += t.rays;
        stats.slide_texels_per_texel = stats.slide_texels_per_texel.max(t.footprint);
    }
    if !covered.iter().all(|&c| c > 0) {
        let chart: Vec<bool> = covered.iter().map(|&c| c > 0).collect();
        let nearest = margin::nearest_within(&chart, w, h, input.margin);
        let px = rgba.as_mut();
        for (i, j) in nearest.iter().enumerate() {
            if let Some(j) = *j {
                if !chart[i] {
                    let j = j as usize;
                    px.copy_within(4 * j..4 * j + 4, 4 * i);
                    stats.margin_texels += 1;
                }
            }
        }
    }
    stats.chart_texels = covered.iter().filter(|&&c| c > 0).count() as u64;
    stats.lit_texels = lit.iter().filter(|&&l| l > 0).count() as u64;
    let f = stats.slide_texels_per_texel;
    stats.size_for_one = [grid.width, grid.height]
        .map(|s| (f64::from(s) * f).ceil().max(1.0).min(f64::from(u32::MAX)) as u32);
    stats.time = started.elapsed();
    BakedTexture {
        rgba,
        covered,
        lit,
        supersampled,
        stats,
    }
}

/// A tile's working buffers, kept from tile to tile on a thread.
struct Scratch {
    /// A band of sample hits (`n` sample rows of `w n`).
    hits: Vec<Option<SampleHit>>,
    /// One row of centre hits.
    centre_hits: Vec<Option<SampleHit>>,
    /// Which centres of a row may be lit.
    mask: Vec<bool>,
    /// The centres of the rows above, at and below the row being baked, and their keys.
    centres: [Vec<Centre>; 3],
    keys: [Vec<u128>; 3],
    /// A row's linear colours.
    colour: Vec<[f64; 3]>,
}

impl Scratch {
    fn new(grid: Grid) -> Scratch {
        let w = grid.width as usize;
        Scratch {
            hits: vec![None; grid.row_samples() * grid.samples as usize],
            centre_hits: vec![None; w],
            mask: vec![true; w],
            centres: Default::default(),
            keys: Default::default(),
            colour: vec![[0.0; 3]; w],
        }
    }

    /// The centres and keys of row `y` into window slot `slot`; the rays cast counted in
    /// `rays` when `count`.
    fn centres(&mut self, input: &TextureInput, y: u32, slot: usize, rays: &mut u64, count: bool) {
        let mut r = 0;
        let (hits, mask) = (&mut self.centre_hits, &mut self.mask);
        centre_row(input, y, hits, mask, &mut r, &mut self.centres[slot]);
        let keys = &mut self.keys[slot];
        keys.clear();
        keys.extend(self.centres[slot].iter().map(key));
        if count {
            *rays += r;
        }
    }
}

/// Bakes texel rows `rows`: each row from its centres (pass 1, when sampling is adaptive; a
/// window of the rows above, at and below it, so the rows just outside the tile are evaluated
/// too) and, where they disagree nearby, every sample (pass 2); colours written 8-bit sRGB.
fn bake_tile(
    input: &TextureInput,
    rows: std::ops::Range<u32>,
    done: &AtomicUsize,
    scratch: &mut Scratch,
    lut: &Srgb8Lut,
    out: TileOut,
) -> Tile {
    let grid = input.grid;
    let (w, h) = (grid.width as usize, grid.height);
    let adaptive = input.filter && grid.samples > 1;
    let mut tile = Tile::default();
    // the window: slot 0 the row above, 1 the row, 2 the row below
    if adaptive {
        if rows.start > 0 {
            scratch.centres(input, rows.start - 1, 0, &mut tile.rays, false);
        }
        scratch.centres(input, rows.start, 1, &mut tile.rays, true);
    }
    let none = vec![Centre::default(); if adaptive { 0 } else { w }];
    let first_row = rows.start;
    for y in rows.clone() {
        let span = (y - first_row) as usize * w..(y - first_row + 1) as usize * w;
        let need = &mut out.supersampled[span.clone()];
        if adaptive {
            if y + 1 < h {
                let count = y + 1 < rows.end;
                scratch.centres(input, y + 1, 2, &mut tile.rays, count);
            }
            let k = &scratch.keys;
            let prev = (y > 0).then(|| k[0].as_slice());
            let next = (y + 1 < h).then(|| k[2].as_slice());
            needs_samples(prev, &k[1], next, need);
        } else {
            need.fill(true);
        }
        let cur = if adaptive { &scratch.centres[1] } else { &none };
        let (covered, lit) = (&mut out.covered[span.clone()], &mut out.lit[span.clone()]);
        let bufs = (scratch.hits.as_mut_slice(), &mut scratch.colour);
        let r = bake_row(input, y, need, cur, bufs, covered, lit);
        let rgba = &mut out.rgba[4 * span.start..4 * span.end];
        let mut last = ([f64::NAN; 3], [0u8; 3]);
        for ((c, &k), px) in scratch
            .colour
            .iter()
            .zip(covered.iter())
            .zip(rgba.chunks_exact_mut(4))
        {
            if k == 0 {
                continue;
            }
            if *c != last.0 {
                last = (*c, c.map(|v| lut.encode(v)));
            }
            px.copy_from_slice(&[last.1[0], last.1[1], last.1[2], 255]);
        }
        if adaptive {
            scratch.centres.rotate_left(1);
            scratch.keys.rotate_left(1);
        }
        tile.supersampled += r.supersampled as u64;
        tile.rays += r.rays;
        tile.footprint = tile.footprint.max(r.footprint);
        let d = done.fetch_add(1, Ordering::Relaxed) + 1;
        input.progress.rows(d, h as usize);
    }
    tile
}

/// One texel row: the texels that `need` it from their samples' hits (`n` sample rows of `w n`),
/// the others from their `centres`.
fn bake_row(
    input: &TextureInput,
    row: u32,
    need: &[bool],
    centres: &[Centre],
    (hits, colour): (&mut [Option<SampleHit>], &mut Vec<[f64; 3]>),
    covered: &mut [u16],
    lit: &mut [u16],
) -> Row {
    let grid = input.grid;
    let n = grid.samples as usize;
    let width = grid.row_samples();
    let w = grid.width as usize;
    let full = (n * n) as u16;
    colour.clear();
    colour.resize(w, [0.0; 3]);
    let mut row_out = Row {
        supersampled: need.iter().filter(|&&x| x).count(),
        rays: 0,
        footprint: 0.0,
    };
    for (x, c) in centres.iter().enumerate() {
        if need[x] || !c.on {
            continue;
        }
        colour[x] = c.colour.map(f64::from);
        covered[x] = full;
        if c.lit != 0 {
            lit[x] = full;
            row_out.footprint = row_out.footprint.max(f64::from(c.footprint));
        }
    }
    if row_out.supersampled == 0 {
        return row_out;
    }
    input.layout.band(row, grid, need, hits);
    let step = DVec2::new(1.0 / width as f64, 1.0 / (grid.height as usize * n) as f64);
    let mut lights = Vec::with_capacity(input.projectors.len());
    for texel in (0..w).filter(|&x| need[x]) {
        for j in 0..n {
            for hit in hits[j * width + texel * n..j * width + texel * n + n]
                .iter()
                .flatten()
            {
                lights.clear();
                for p in &input.projectors {
                    lights.push(p.light(hit, input.filter, &mut row_out.rays));
                }
                let base = input.base.at(hit.part, hit.uv, step);
                let c = composite(input.blend, input.ambient, base, &lights);
                let sum = &mut colour[texel];
                for (s, ck) in sum.iter_mut().zip(c) {
                    *s += ck;
                }
                covered[texel] += 1;
                if lights.iter().any(Option::is_some) {
                    lit[texel] += 1;
                    for l in lights.iter().flatten() {
                        row_out.footprint = row_out.footprint.max(l.footprint * n as f64);
                    }
                }
            }
        }
    }
    for (x, c) in colour.iter_mut().enumerate() {
        let k = covered[x];
        if need[x] && k > 0 {
            *c = c.map(|v| v / f64::from(k));
        }
    }
    row_out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::SplitMix64;

    /// Against the definition, on random rows of few distinct keys (on and off the chart), at
    /// the texture's top, bottom and inside.
    #[test]
    fn needs_samples_is_disagreement_with_a_neighbour_or_a_chart_edge() {
        let mut rng = SplitMix64::new(3);
        let on = 1u128 << 96;
        for round in 0..300 {
            let w = 1 + (rng.next_u64() % 12) as usize;
            let mut row = || -> Vec<u128> {
                (0..w)
                    .map(|_| match rng.next_u64() % 4 {
                        0 => 0,
                        1 => on,
                        2 => on | 1,
                        _ => on | (1 << 64),
                    })
                    .collect()
            };
            let (a, b, c) = (row(), row(), row());
            let prev = (round % 3 != 0).then_some(a.as_slice());
            let next = (round % 3 != 1).then_some(c.as_slice());
            let mut need = vec![false; w];
            needs_samples(prev, &b, next, &mut need);
            for x in 0..w {
                let mut differs = false;
                for r in [prev, Some(b.as_slice()), next].into_iter().flatten() {
                    for o in &r[x.saturating_sub(1)..=(x + 1).min(w - 1)] {
                        differs |= *o != b[x];
                    }
                }
                let edge = x == 0 || x + 1 == w || prev.is_none() || next.is_none();
                assert_eq!(
                    need[x],
                    differs || (b[x] & on != 0 && edge),
                    "{x} {prev:?} {b:?} {next:?}"
                );
            }
        }
    }
}
