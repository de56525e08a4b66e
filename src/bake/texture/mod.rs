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
//! Texel rows are baked in parallel (rayon), each on its own: the output is the same for any
//! number of threads.

pub mod composite;
pub mod filter;
pub mod layout;
pub mod margin;
pub mod sample;

use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use glam::DVec2;
use image::{Rgba, RgbaImage};
use rayon::prelude::*;

use crate::progress::Progress;
use crate::scene::TextureBlend;
use composite::{Base, composite};
use filter::Srgb8Lut;
use layout::{Grid, Layout, SampleHit};
use sample::TexProjector;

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

/// One texel row's result.
struct Row {
    /// Linear RGB mean over the covered samples.
    colour: Vec<[f64; 3]>,
    covered: Vec<u16>,
    lit: Vec<u16>,
    supersampled: usize,
    rays: u64,
    footprint: f64,
}

/// Texel rows per tile: a tile evaluates its rows' centres and one row above and below it, so
/// tiles are independent (and the result the same for any number of threads).
const TILE_ROWS: u32 = 16;

/// One tile's result: its rows' texels, row by row.
#[derive(Default)]
struct Tile {
    /// 8-bit sRGB of the texels on a chart (black elsewhere).
    rgb: Vec<[u8; 3]>,
    covered: Vec<u16>,
    lit: Vec<u16>,
    need: Vec<bool>,
    supersampled: u64,
    rays: u64,
    footprint: f64,
}

/// The texels of row `row` whose centres may be lit: those in some projector's
/// [`TexProjector::maybe_lit`] range on a plane (affine rows); all of them elsewhere.
fn maybe_lit(input: &TextureInput, row: u32, mask: &mut [bool]) {
    let grid = input.grid;
    let line = match &input.layout {
        Layout::Param(p) => p.row_line(row, grid.width, grid.height),
        Layout::Mesh(_) => None,
    };
    let Some((origin, step)) = line else {
        mask.fill(true);
        return;
    };
    mask.fill(false);
    for p in &input.projectors {
        if let Some((lo, hi)) = p.maybe_lit(origin, step, mask.len()) {
            mask[lo..=hi].fill(true);
        }
    }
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
) -> Vec<Centre> {
    let grid = Grid {
        samples: 1,
        ..input.grid
    };
    maybe_lit(input, row, mask);
    input.layout.band(row, grid, mask, hits);
    let step = DVec2::new(1.0 / f64::from(grid.width), 1.0 / f64::from(grid.height));
    let mut lights = Vec::with_capacity(input.projectors.len());
    let dark = vec![None; input.projectors.len()];
    let mut out = Vec::with_capacity(hits.len());
    for (x, hit) in hits.iter().enumerate() {
        if !mask[x] {
            // a plane: on the chart (part 0), lit by none
            let base = input.base.at(0, grid.uv(x, row as usize), step);
            out.push(Centre {
                on: true,
                part: 0,
                lit: 0,
                colour: composite(input.blend, input.ambient, base, &dark).map(|c| c as f32),
                footprint: 0.0,
            });
            continue;
        }
        let Some(hit) = hit else {
            out.push(Centre::default());
            continue;
        };
        lights.clear();
        for p in &input.projectors {
            lights.push(p.light(hit, input.filter, rays));
        }
        let lit = lights
            .iter()
            .enumerate()
            .fold(0u64, |m, (k, l)| m | (u64::from(l.is_some()) << (k % 64)));
        let base = input.base.at(hit.part, hit.uv, step);
        out.push(Centre {
            on: true,
            part: hit.part,
            lit,
            colour: composite(input.blend, input.ambient, base, &lights).map(|c| c as f32),
            footprint: lights
                .iter()
                .flatten()
                .fold(0.0f64, |f, l| f.max(l.footprint)) as f32,
        });
    }
    out
}

/// Whether texel `x` of row `cur` must be supersampled: it and its eight neighbours (inside the
/// texture; `prev`, `next`: the rows above and below, `None` at the texture's edge) do not all
/// agree on the chart, the part and which projectors light their centres.
fn needs_samples(
    prev: Option<&[Centre]>,
    cur: &[Centre],
    next: Option<&[Centre]>,
    x: usize,
) -> bool {
    let w = cur.len();
    let c = cur[x];
    let (x0, x1) = (x.saturating_sub(1), (x + 1).min(w - 1));
    for r in [prev, Some(cur), next].into_iter().flatten() {
        for o in &r[x0..=x1] {
            if o.on != c.on || (c.on && (o.part != c.part || o.lit != c.lit)) {
                return true;
            }
        }
    }
    // at the texture's edge a chart may run on beyond it
    c.on && (x == 0 || prev.is_none() || x + 1 == w || next.is_none())
}

/// Bakes the texture.
pub fn bake_texture(input: &TextureInput) -> BakedTexture {
    let started = Instant::now();
    let grid = input.grid;
    let (w, h) = (grid.width as usize, grid.height as usize);
    let done = AtomicUsize::new(0);
    let tiles: Vec<Tile> = (0..grid.height.div_ceil(TILE_ROWS))
        .into_par_iter()
        .map(|t| {
            let rows = t * TILE_ROWS..((t + 1) * TILE_ROWS).min(grid.height);
            bake_tile(input, rows, &done)
        })
        .collect();
    let mut stats = TextureStats {
        texels: (w * h) as u64,
        ..TextureStats::default()
    };
    let mut rgb = Vec::with_capacity(w * h);
    let mut covered = Vec::with_capacity(w * h);
    let mut lit = Vec::with_capacity(w * h);
    let mut supersampled = Vec::with_capacity(w * h);
    for t in tiles {
        rgb.extend(t.rgb);
        supersampled.extend(t.need);
        covered.extend(t.covered);
        lit.extend(t.lit);
        stats.supersampled_texels += t.supersampled;
        stats.shadow_rays += t.rays;
        stats.slide_texels_per_texel = stats.slide_texels_per_texel.max(t.footprint);
    }
    let chart: Vec<bool> = covered.iter().map(|&c| c > 0).collect();
    let mut rgba = RgbaImage::new(grid.width, grid.height);
    if chart.iter().all(|&c| c) {
        for (px, c) in rgba.pixels_mut().zip(&rgb) {
            *px = Rgba([c[0], c[1], c[2], 255]);
        }
    } else {
        let nearest = margin::nearest_within(&chart, w, h, input.margin);
        for (i, px) in rgba.pixels_mut().enumerate() {
            if let Some(j) = nearest[i] {
                let c = rgb[j as usize];
                *px = Rgba([c[0], c[1], c[2], 255]);
                stats.margin_texels += u64::from(!chart[i]);
            }
        }
    }
    stats.chart_texels = chart.iter().filter(|&&c| c).count() as u64;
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

/// Bakes texel rows `rows`: their centres and those of the rows beside them (pass 1, when
/// sampling is adaptive), then each row from its centres and, where they disagree nearby,
/// every sample (pass 2); colours written 8-bit sRGB.
fn bake_tile(input: &TextureInput, rows: std::ops::Range<u32>, done: &AtomicUsize) -> Tile {
    let grid = input.grid;
    let (w, h) = (grid.width as usize, grid.height);
    let adaptive = input.filter && grid.samples > 1;
    let mut tile = Tile::default();
    // pass 1: the centres of rows.start - 1 ..= rows.end (inside the texture)
    let first = rows.start.saturating_sub(1);
    let mut centres: Vec<Vec<Centre>> = Vec::new();
    if adaptive {
        let mut hits = vec![None; w];
        let mut mask = vec![true; w];
        for y in first..(rows.end + 1).min(h) {
            let mut rays = 0;
            centres.push(centre_row(input, y, &mut hits, &mut mask, &mut rays));
            if rows.contains(&y) {
                tile.rays += rays;
            }
        }
    }
    let none = vec![Centre::default(); w];
    let lut = Srgb8Lut::new();
    let mut hits = vec![None; grid.row_samples() * grid.samples as usize];
    for y in rows.clone() {
        let k = (y - first) as usize;
        let need: Vec<bool> = if adaptive {
            let prev = (y > 0).then(|| centres[k - 1].as_slice());
            let next = centres.get(k + 1).map(Vec::as_slice);
            (0..w)
                .map(|x| needs_samples(prev, &centres[k], next, x))
                .collect()
        } else {
            vec![true; w]
        };
        let cur = if adaptive { &centres[k] } else { &none };
        let r = bake_row(input, y, &need, cur, &mut hits);
        for (c, &k) in r.colour.iter().zip(&r.covered) {
            tile.rgb.push(if k > 0 {
                c.map(|v| lut.encode(v))
            } else {
                [0; 3]
            });
        }
        tile.covered.extend(r.covered);
        tile.lit.extend(r.lit);
        tile.need.extend(need);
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
    hits: &mut [Option<SampleHit>],
) -> Row {
    let grid = input.grid;
    let n = grid.samples as usize;
    let width = grid.row_samples();
    let w = grid.width as usize;
    let full = (n * n) as u16;
    let mut row_out = Row {
        colour: vec![[0.0; 3]; w],
        covered: vec![0; w],
        lit: vec![0; w],
        supersampled: need.iter().filter(|&&x| x).count(),
        rays: 0,
        footprint: 0.0,
    };
    for (x, c) in centres.iter().enumerate() {
        if need[x] || !c.on {
            continue;
        }
        row_out.colour[x] = c.colour.map(f64::from);
        row_out.covered[x] = full;
        if c.lit != 0 {
            row_out.lit[x] = full;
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
                let sum = &mut row_out.colour[texel];
                for (s, ck) in sum.iter_mut().zip(c) {
                    *s += ck;
                }
                row_out.covered[texel] += 1;
                if lights.iter().any(Option::is_some) {
                    row_out.lit[texel] += 1;
                    for l in lights.iter().flatten() {
                        row_out.footprint = row_out.footprint.max(l.footprint * n as f64);
                    }
                }
            }
        }
    }
    for (x, c) in row_out.colour.iter_mut().enumerate() {
        let k = row_out.covered[x];
        if need[x] && k > 0 {
            *c = c.map(|v| v / f64::from(k));
        }
    }
    row_out
}
