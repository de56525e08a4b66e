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
use filter::linear_to_srgb8;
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
    /// Which texels took every sample.
    need: Vec<bool>,
    supersampled: usize,
    rays: u64,
    footprint: f64,
}

/// The texel-centre pass over row `row`: each texel's centre as one sample of a texture with
/// one sample per texel (so its footprint is the texel's).
fn centre_row(
    input: &TextureInput,
    row: u32,
    hits: &mut [Option<SampleHit>],
    rays: &mut u64,
) -> Vec<Centre> {
    let grid = Grid {
        samples: 1,
        ..input.grid
    };
    input.layout.band(row, grid, &[], hits);
    let step = DVec2::new(1.0 / f64::from(grid.width), 1.0 / f64::from(grid.height));
    let mut lights = Vec::with_capacity(input.projectors.len());
    hits.iter()
        .map(|hit| {
            let Some(hit) = hit else {
                return Centre::default();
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
            Centre {
                on: true,
                part: hit.part,
                lit,
                colour: composite(input.blend, input.ambient, base, &lights).map(|c| c as f32),
                footprint: lights
                    .iter()
                    .flatten()
                    .fold(0.0f64, |f, l| f.max(l.footprint)) as f32,
            }
        })
        .collect()
}

/// Whether texel `(x, y)` must be supersampled: it and its eight neighbours (inside the
/// texture) do not all agree on the chart, the part and which projectors light their centres.
fn needs_samples(centres: &[Centre], w: usize, h: usize, x: usize, y: usize) -> bool {
    let c = centres[y * w + x];
    for ny in y.saturating_sub(1)..=(y + 1).min(h - 1) {
        for nx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
            let o = centres[ny * w + nx];
            if o.on != c.on || (c.on && (o.part != c.part || o.lit != c.lit)) {
                return true;
            }
        }
    }
    // at the texture's edge a chart may run on beyond it
    c.on && (x == 0 || y == 0 || x + 1 == w || y + 1 == h)
}

/// Bakes the texture.
pub fn bake_texture(input: &TextureInput) -> BakedTexture {
    let started = Instant::now();
    let grid = input.grid;
    let (w, h) = (grid.width as usize, grid.height as usize);
    let band_len = grid.row_samples() * grid.samples as usize;
    let done = AtomicUsize::new(0);
    // pass 1: every texel's centre (not needed when every texel is supersampled)
    let adaptive = input.filter && grid.samples > 1;
    let centre_rows: Vec<(Vec<Centre>, u64)> = (0..if adaptive { grid.height } else { 0 })
        .into_par_iter()
        .map_init(
            || vec![None; w],
            |hits, row| {
                let mut rays = 0;
                let c = centre_row(input, row, hits, &mut rays);
                (c, rays)
            },
        )
        .collect();
    let mut stats = TextureStats {
        texels: (w * h) as u64,
        ..TextureStats::default()
    };
    let mut centres = Vec::with_capacity(w * h);
    for (c, rays) in centre_rows {
        centres.extend(c);
        stats.shadow_rays += rays;
    }
    if !adaptive {
        centres = vec![Centre::default(); w * h];
    }
    // pass 2: texels where something changes near them get every sample; the others (inside
    // one chart, lit alike) keep their centre, filtered over the texel. Without filtering (a
    // reference) every texel is supersampled.
    let rows: Vec<Row> = (0..grid.height)
        .into_par_iter()
        .map_init(
            || vec![None; band_len],
            |hits, row| {
                let y = row as usize;
                let need: Vec<bool> = (0..w)
                    .map(|x| !adaptive || needs_samples(&centres, w, h, x, y))
                    .collect();
                let r = bake_row(input, row, &need, &centres[y * w..(y + 1) * w], hits);
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                input.progress.rows(d, h);
                r
            },
        )
        .collect();
    drop(centres);
    let mut colour = Vec::with_capacity(w * h);
    let mut covered = Vec::with_capacity(w * h);
    let mut lit = Vec::with_capacity(w * h);
    let mut supersampled = Vec::with_capacity(w * h);
    for r in rows {
        colour.extend(r.colour);
        supersampled.extend(r.need);
        covered.extend(r.covered);
        lit.extend(r.lit);
        stats.supersampled_texels += r.supersampled as u64;
        stats.shadow_rays += r.rays;
        stats.slide_texels_per_texel = stats.slide_texels_per_texel.max(r.footprint);
    }
    let chart: Vec<bool> = covered.iter().map(|&c| c > 0).collect();
    let nearest = margin::nearest_within(&chart, w, h, input.margin);
    let mut rgba = RgbaImage::new(grid.width, grid.height);
    for (i, px) in rgba.pixels_mut().enumerate() {
        if let Some(j) = nearest[i] {
            let c = colour[j as usize];
            *px = Rgba([
                linear_to_srgb8(c[0]),
                linear_to_srgb8(c[1]),
                linear_to_srgb8(c[2]),
                255,
            ]);
            stats.margin_texels += u64::from(!chart[i]);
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
        need: need.to_vec(),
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
    for (k, hit) in hits.iter().enumerate() {
        let Some(hit) = hit else { continue };
        let texel = (k % width) / n;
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
    for (x, c) in row_out.colour.iter_mut().enumerate() {
        let k = row_out.covered[x];
        if need[x] && k > 0 {
            *c = c.map(|v| v / f64::from(k));
        }
    }
    row_out
}
