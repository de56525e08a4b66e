//! The texture bake (`[[texture]]`): the projections that land on a surface, baked into the
//! surface's own UV texture.
//!
//! For every texel, `n x n` samples ([`layout::Grid`]): the exact surface point each stands for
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
    pub layout: Layout<'a>,
    pub grid: Grid,
    /// The projectors, in the order they composite.
    pub projectors: Vec<TexProjector<'a>>,
    pub base: Base,
    pub blend: TextureBlend,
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
    pub stats: TextureStats,
}

/// One texel row's result.
struct Row {
    /// Linear RGB mean over the covered samples.
    colour: Vec<[f64; 3]>,
    covered: Vec<u16>,
    lit: Vec<u16>,
    rays: u64,
    footprint: f64,
}

/// Bakes the texture.
pub fn bake_texture(input: &TextureInput) -> BakedTexture {
    let started = Instant::now();
    let grid = input.grid;
    let (w, h) = (grid.width as usize, grid.height as usize);
    let band_len = grid.row_samples() * grid.samples as usize;
    let done = AtomicUsize::new(0);
    let rows: Vec<Row> = (0..grid.height)
        .into_par_iter()
        .map_init(
            || vec![None; band_len],
            |hits, row| {
                input.layout.band(row, grid, hits);
                let r = bake_row(input, hits);
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                input.progress.rows(d, h);
                r
            },
        )
        .collect();
    let mut colour = Vec::with_capacity(w * h);
    let mut covered = Vec::with_capacity(w * h);
    let mut lit = Vec::with_capacity(w * h);
    let mut stats = TextureStats {
        texels: (w * h) as u64,
        ..TextureStats::default()
    };
    for r in rows {
        colour.extend(r.colour);
        covered.extend(r.covered);
        lit.extend(r.lit);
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
        stats,
    }
}

/// One texel row from its samples' hits (`n` sample rows of `w n`).
fn bake_row(input: &TextureInput, hits: &[Option<SampleHit>]) -> Row {
    let grid = input.grid;
    let n = grid.samples as usize;
    let width = grid.row_samples();
    let w = grid.width as usize;
    let mut row = Row {
        colour: vec![[0.0; 3]; w],
        covered: vec![0; w],
        lit: vec![0; w],
        rays: 0,
        footprint: 0.0,
    };
    let step = DVec2::new(1.0 / width as f64, 1.0 / (grid.height as usize * n) as f64);
    let mut lights = Vec::with_capacity(input.projectors.len());
    for (k, hit) in hits.iter().enumerate() {
        let Some(hit) = hit else { continue };
        let texel = (k % width) / n;
        lights.clear();
        for p in &input.projectors {
            lights.push(p.light(hit, input.filter, &mut row.rays));
        }
        let base = input.base.at(hit.part, hit.uv, step);
        let c = composite(input.blend, input.ambient, base, &lights);
        let sum = &mut row.colour[texel];
        for (s, ck) in sum.iter_mut().zip(c) {
            *s += ck;
        }
        row.covered[texel] += 1;
        if lights.iter().any(Option::is_some) {
            row.lit[texel] += 1;
            for l in lights.iter().flatten() {
                row.footprint = row.footprint.max(l.footprint * n as f64);
            }
        }
    }
    for (c, &k) in row.colour.iter_mut().zip(&row.covered) {
        if k > 0 {
            *c = c.map(|x| x / f64::from(k));
        }
    }
    row
}
