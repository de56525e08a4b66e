//! Properties of the texture bake (`[[texture]]`, issue 10), each against an independent
//! computation: the exact surface point of a texel's samples, its exact slide UV by central
//! projection (written out here from scene-format.md's slide frame), a bilinear sample of the
//! slide in linear light (written out here), the shading, the average, sRGB.
//!
//! Mesh screens are made in code (a [`MeshAsset`] with a known UV layout) and given to a scene
//! whose surface is the same plane (the lamp's rays and shadows are cast against it).

mod common;

use std::path::Path;
use std::sync::Arc;

use glam::{DMat4, DVec2, DVec3};
use image::{Rgba, RgbaImage};
use slidecast::bake::texture::{BakedTexture, bake_texture};
use slidecast::math::rng::SplitMix64;
use slidecast::progress::Silent;
use slidecast::run::{BakeOptions, texture_images, texture_input};
use slidecast::scene::{Scene, TextureAsset, parse_scene};
use slidecast::surface::asset::{AssetPart, MeshAsset};

const L: DVec3 = DVec3::new(0.0, -11.0, 10.0);
const M: DVec3 = DVec3::new(0.0, -6.05, 5.5);
const SLIDE: [f64; 2] = [4.0, 3.0];

fn srgb_to_linear(c: f64) -> f64 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

fn linear_to_srgb8(c: f64) -> u8 {
    let c = c.clamp(0.0, 1.0);
    let s = if c <= 0.003_130_8 {
        12.92 * c
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0).round() as u8
}

/// A noise picture of `w x h` (opaque).
fn noise(w: u32, h: u32, seed: u64) -> RgbaImage {
    let mut rng = SplitMix64::new(seed);
    RgbaImage::from_fn(w, h, |_, _| {
        let v = rng.next_u64().to_le_bytes();
        Rgba([v[0], v[1], v[2], 255])
    })
}

/// The slide's exact UV of `p` seen from the lamp, by scene-format.md's slide frame (up = +z, no
/// rotation), or `None` behind the slide plane.
fn slide_uv(light: DVec3, center: DVec3, p: DVec3) -> Option<DVec2> {
    let f = (center - light).normalize();
    let w = (DVec3::Z - f * DVec3::Z.dot(f)).normalize();
    let r = f.cross(w).normalize();
    let d = p - light;
    let s = (center - light).dot(f) / d.dot(f);
    if !(s > 0.0 && s <= 1.0) {
        return None;
    }
    let q = light + d * s - center;
    Some(DVec2::new(
        q.dot(r) / SLIDE[0] + 0.5,
        0.5 - q.dot(w) / SLIDE[1],
    ))
}

/// Bilinear sample of an sRGB picture in linear light, texel centres at (i + 1/2) / w, clamped.
fn bilinear(img: &RgbaImage, uv: DVec2) -> [f64; 3] {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let x = uv.x * w as f64 - 0.5;
    let y = uv.y * h as f64 - 0.5;
    let (fx, fy) = (x - x.floor(), y - y.floor());
    let (x0, y0) = (x.floor() as i64, y.floor() as i64);
    let px = |i: i64, j: i64| {
        let p = img.get_pixel(i.clamp(0, w - 1) as u32, j.clamp(0, h - 1) as u32);
        [0, 1, 2].map(|c| srgb_to_linear(f64::from(p[c]) / 255.0))
    };
    let (a, b, c, d) = (
        px(x0, y0),
        px(x0 + 1, y0),
        px(x0, y0 + 1),
        px(x0 + 1, y0 + 1),
    );
    [0, 1, 2].map(|k| {
        a[k] * (1.0 - fx) * (1.0 - fy)
            + b[k] * fx * (1.0 - fy)
            + c[k] * (1.0 - fx) * fy
            + d[k] * fx * fy
    })
}

/// `g = brightness + |l . n| (1 - brightness)`.
fn shade(brightness: f64, light: DVec3, p: DVec3, n: DVec3) -> f64 {
    brightness + (light - p).normalize().dot(n).abs() * (1.0 - brightness)
}

/// A scene with one lamp (`L`, its slide `slide.png` in `dir`) onto `surface`, and `tables`.
fn scene(dir: &Path, surface: &str, tables: &str) -> Scene {
    let text = format!(
        r#"
[[slide]]
name = "card"
image = "slide.png"
size = [{}, {}]
center = [{}, {}, {}]
[[projector]]
name = "lamp"
light = [{}, {}, {}]
slide = "card"
[[surface]]
name = "screen"
{surface}
{tables}
"#,
        SLIDE[0], SLIDE[1], M.x, M.y, M.z, L.x, L.y, L.z
    );
    parse_scene(&text, &dir.join("test.toml"), dir).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// Bakes texture 0 of `scene`; `filter` false: no mip chain (a reference).
fn bake(scene: &Scene, filter: bool) -> BakedTexture {
    let pose = scene.pose(0).unwrap();
    let images = texture_images(scene, 0);
    let mut input = texture_input(scene, &pose, 0, &images, &BakeOptions::default(), &Silent);
    input.filter = filter;
    bake_texture(&input)
}

/// A grid mesh over `x`, `y` (`nx x ny` quads) at height `z(x, y)` with normal `n(x, y)`, whose
/// UVs are `uv(x, y)`.
fn grid_mesh(
    x: [f64; 2],
    y: [f64; 2],
    cells: [usize; 2],
    z: impl Fn(f64, f64) -> f64,
    n: impl Fn(f64, f64) -> DVec3,
    uv: impl Fn(f64, f64) -> DVec2,
) -> MeshAsset {
    let [nx, ny] = cells;
    let mut part = AssetPart {
        to_world: DMat4::IDENTITY,
        base_color_factor: [1.0; 4],
        ..AssetPart::default()
    };
    let (mut normals, mut uvs) = (Vec::new(), Vec::new());
    for j in 0..=ny {
        for i in 0..=nx {
            let px = x[0] + (x[1] - x[0]) * i as f64 / nx as f64;
            let py = y[0] + (y[1] - y[0]) * j as f64 / ny as f64;
            part.positions.push(DVec3::new(px, py, z(px, py)));
            normals.push(n(px, py));
            uvs.push(uv(px, py));
        }
    }
    for j in 0..ny {
        for i in 0..nx {
            let k = |i: usize, j: usize| (j * (nx + 1) + i) as u32;
            part.triangles.push([k(i, j), k(i + 1, j), k(i + 1, j + 1)]);
            part.triangles.push([k(i, j), k(i + 1, j + 1), k(i, j + 1)]);
        }
    }
    part.normals = Some(normals);
    part.uvs = Some(uvs);
    MeshAsset {
        path: "code.obj".into(),
        parts: vec![part],
        ..MeshAsset::default()
    }
}

/// `scene` with texture 0 baking into `asset` instead of the surface's own parameterization.
fn with_asset(mut scene: Scene, asset: MeshAsset) -> Scene {
    let base_images = vec![None; asset.parts.len()];
    scene.textures[0].asset = Some(Arc::new(TextureAsset { asset, base_images }));
    scene
}

/// The UV layout of the plane screen: an affine map of (x, y), turned and sheared.
fn plane_uv(x: f64, y: f64) -> DVec2 {
    DVec2::new(
        0.5 + 0.06 * x + 0.008 * (y - 1.5),
        0.5 + 0.006 * x - 0.068 * (y - 1.5),
    )
}

/// Its inverse.
fn plane_point(uv: DVec2) -> DVec3 {
    // [u - 0.5, v - 0.5] = A [x, y - 1.5]
    let (a, b, c, d) = (0.06, 0.008, 0.006, -0.068);
    let det = a * d - b * c;
    let (du, dv) = (uv.x - 0.5, uv.y - 0.5);
    DVec3::new((d * du - b * dv) / det, (-c * du + a * dv) / det + 1.5, 0.0)
}

const PLANE_SURFACE: &str =
    "kind = \"plane\"\ncenter = [0, 1.5, 0]\nnormal = [0, 0, 1]\nsize = [14, 13]";

/// The plane screen's bake and its independent per-sample values: lit, and colour if lit.
fn plane_case(dir: &Path, size: u32, samples: u32, ambient: f64) -> (Scene, BakedTexture) {
    // a dim picture: no sample saturates, so the mean of the samples is not clamped
    let mut slide = noise(24, 18, 5);
    slide
        .pixels_mut()
        .for_each(|p| p.0 = [p[0] / 2, p[1] / 2, p[2] / 2, 255]);
    slide.save(dir.join("slide.png")).unwrap();
    let tables = format!(
        "[[projection]]\nprojector = \"lamp\"\nsurface = \"screen\"\nshadows = false\n\
         [[texture]]\nsurface = \"screen\"\nsize = [{size}, {size}]\nsamples = {samples}\n\
         base = \"white\"\nambient = {ambient}\nmargin = 0\n"
    );
    let asset = grid_mesh(
        [-7.0, 7.0],
        [-5.0, 8.0],
        [7, 6],
        |_, _| 0.0,
        |_, _| DVec3::Z,
        plane_uv,
    );
    let s = with_asset(scene(dir, PLANE_SURFACE, &tables), asset);
    let baked = bake(&s, true);
    (s, baked)
}

#[test]
fn a_plane_screen_s_lit_texels_equal_the_exact_value_and_the_lit_area_the_exact_area() {
    let dir = common::Dir::new();
    let (size, n, ambient) = (192u32, 4u32, 0.2);
    let (_, baked) = plane_case(dir.path(), size, n, ambient);
    let slide_cell = |s: DVec2| {
        (
            (s.x * 24.0 - 0.5).floor() as i64,
            (s.y * 18.0 - 0.5).floor() as i64,
        )
    };
    let slide = image::open(dir.join("slide.png")).unwrap().into_rgba8();
    let (mut full, mut dark, mut lit_samples) = (0, 0, 0u64);
    // texels whose lit or chart samples the bake counts otherwise: only where a corner of the
    // slide or of the chart pokes into a texel between the centres of it and its neighbours
    let (mut lit_differs, mut chart_differs) = (0, 0);
    for ty in 0..size {
        for tx in 0..size {
            let mut sum = [0.0; 3];
            let (mut lit, mut on_chart) = (0u32, 0u32);
            let mut cells = std::collections::HashSet::new();
            for j in 0..n {
                for i in 0..n {
                    let uv = DVec2::new(
                        (f64::from(tx * n + i) + 0.5) / f64::from(size * n),
                        (f64::from(ty * n + j) + 0.5) / f64::from(size * n),
                    );
                    let p = plane_point(uv);
                    // the chart is the mesh's rectangle, x in [-7, 7], y in [-5, 8]
                    on_chart += u32::from(p.x.abs() < 7.0 && p.y > -5.0 && p.y < 8.0);
                    let light = match slide_uv(L, M, p) {
                        Some(s) if (0.0..=1.0).contains(&s.x) && (0.0..=1.0).contains(&s.y) => {
                            lit += 1;
                            cells.insert(slide_cell(s));
                            let g = shade(0.6, L, p, DVec3::Z);
                            bilinear(&slide, s).map(|c| g * c)
                        }
                        _ => [0.0; 3],
                    };
                    for k in 0..3 {
                        sum[k] += (ambient + light[k]).clamp(0.0, 1.0);
                    }
                }
            }
            let px = baked.rgba.get_pixel(tx, ty);
            let k = (ty * size + tx) as usize;
            lit_samples += u64::from(baked.lit[k]);
            lit_differs += usize::from(u32::from(baked.lit[k]) != lit);
            chart_differs += usize::from(u32::from(baked.covered[k]) != on_chart);
            if on_chart == n * n && ((lit == n * n && cells.len() == 1) || lit == 0) {
                // a texel that took every sample is their mean; one that kept its centre (all
                // its neighbours alike) is the centre's exact value
                let want = if baked.supersampled[k] {
                    sum.map(|s| linear_to_srgb8(s / f64::from(n * n)))
                } else {
                    let uv = DVec2::new(
                        (f64::from(tx) + 0.5) / f64::from(size),
                        (f64::from(ty) + 0.5) / f64::from(size),
                    );
                    let p = plane_point(uv);
                    let light = match slide_uv(L, M, p) {
                        Some(s) if lit > 0 => {
                            let g = shade(0.6, L, p, DVec3::Z);
                            bilinear(&slide, s).map(|c| g * c)
                        }
                        _ => [0.0; 3],
                    };
                    light.map(|l| linear_to_srgb8((ambient + l).clamp(0.0, 1.0)))
                };
                for c in 0..3 {
                    assert!(
                        (i32::from(px[c]) - i32::from(want[c])).abs() <= 1,
                        "texel ({tx}, {ty}): {px:?} against {want:?}"
                    );
                }
                if lit == 0 {
                    dark += 1;
                } else {
                    full += 1;
                }
            }
        }
    }
    assert!(
        full > 2000 && dark > 1000,
        "{full} fully lit, {dark} dark texels"
    );
    assert!(
        lit_differs <= 8 && chart_differs <= 8,
        "{lit_differs} texels lit otherwise, {chart_differs} covered otherwise"
    );
    // the lit area in UV space: the slide's four corners projected onto the plane, in UV
    let f = (M - L).normalize();
    let w = (DVec3::Z - f * f.z).normalize();
    let r = f.cross(w);
    let corners: Vec<DVec2> = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .iter()
        .map(|&(a, b)| {
            let c = M + r * (a * SLIDE[0] / 2.0) + w * (b * SLIDE[1] / 2.0);
            let s = L.z / (L.z - c.z);
            let p = L + (c - L) * s;
            plane_uv(p.x, p.y)
        })
        .collect();
    let exact: f64 = (0..4)
        .map(|i| {
            let (a, b) = (corners[i], corners[(i + 1) % 4]);
            a.x * b.y - a.y * b.x
        })
        .sum::<f64>()
        .abs()
        / 2.0;
    let perimeter: f64 = (0..4)
        .map(|i| (corners[(i + 1) % 4] - corners[i]).length())
        .sum();
    let samples = f64::from(size * n);
    let baked_area = lit_samples as f64 / (samples * samples);
    // the lit samples counted differ from the area by the boundary's samples at most
    assert!(
        (baked_area - exact).abs() <= perimeter / samples,
        "lit area {baked_area} against the exact {exact} (perimeter {perimeter})"
    );
}

/// The heights of the curved screens, and their normals.
fn wave(x: f64, y: f64) -> f64 {
    0.6 * (0.5 * x).sin() + 0.4 * (0.6 * y).cos()
}

fn wave_normal(x: f64, y: f64) -> DVec3 {
    let (zx, zy) = (0.3 * (0.5 * x).cos(), -0.24 * (0.6 * y).sin());
    DVec3::new(-zx, -zy, 1.0).normalize()
}

const WAVE: &str = "\"0.6*sin(0.5*x) + 0.4*cos(0.6*y)\"";

/// Compares the fully lit texels of `baked` with the independent value from `point` (the
/// exact surface point and normal of a texture UV): the share within `tolerance` levels, and
/// how many were compared.
fn compare_lit(
    baked: &BakedTexture,
    slide: &RgbaImage,
    size: u32,
    n: u32,
    ambient: f64,
    point: impl Fn(DVec2) -> (DVec3, DVec3),
    tolerance: i32,
) -> (f64, usize) {
    let (mut compared, mut within) = (0usize, 0usize);
    for ty in 0..size {
        'texel: for tx in 0..size {
            let mut sum = [0.0; 3];
            let mut cells = std::collections::HashSet::new();
            for j in 0..n {
                for i in 0..n {
                    let uv = DVec2::new(
                        (f64::from(tx * n + i) + 0.5) / f64::from(size * n),
                        (f64::from(ty * n + j) + 0.5) / f64::from(size * n),
                    );
                    let (p, normal) = point(uv);
                    let Some(s) = slide_uv(L, M, p)
                        .filter(|s| (0.0..=1.0).contains(&s.x) && (0.0..=1.0).contains(&s.y))
                    else {
                        continue 'texel;
                    };
                    cells.insert((
                        (s.x * f64::from(slide.width()) - 0.5).floor() as i64,
                        (s.y * f64::from(slide.height()) - 0.5).floor() as i64,
                    ));
                    let g = shade(0.6, L, p, normal);
                    let c = bilinear(slide, s);
                    for k in 0..3 {
                        sum[k] += (ambient + g * c[k]).clamp(0.0, 1.0);
                    }
                }
            }
            if cells.len() > 1 {
                continue;
            }
            let want = sum.map(|s| linear_to_srgb8(s / f64::from(n * n)));
            let px = baked.rgba.get_pixel(tx, ty);
            compared += 1;
            within += usize::from(
                (0..3).all(|c| (i32::from(px[c]) - i32::from(want[c])).abs() <= tolerance),
            );
        }
    }
    (within as f64 / compared.max(1) as f64, compared)
}

#[test]
fn a_graph_and_a_curved_mesh_screen_match_the_exact_values() {
    let dir = common::Dir::new();
    noise(24, 18, 9).save(dir.join("slide.png")).unwrap();
    let slide = image::open(dir.join("slide.png")).unwrap().into_rgba8();
    let (size, n, ambient) = (192u32, 4u32, 0.1);
    let tables = format!(
        "[[projection]]\nprojector = \"lamp\"\nsurface = \"screen\"\nshadows = false\n\
         [[texture]]\nsurface = \"screen\"\nsize = [{size}, {size}]\nsamples = {n}\n\
         base = \"white\"\nambient = {ambient}\n"
    );
    // the graph's own (x, y): u from x = -7, v (down) from y = 8
    let graph = format!("kind = \"graph\"\nz = {WAVE}\nx = [-7, 7]\ny = [-5, 8]");
    let s = scene(dir.path(), &graph, &tables);
    let baked = bake(&s, true);
    let (share, compared) = compare_lit(
        &baked,
        &slide,
        size,
        n,
        ambient,
        |uv| {
            let (x, y) = (-7.0 + 14.0 * uv.x, 8.0 - 13.0 * uv.y);
            (DVec3::new(x, y, wave(x, y)), wave_normal(x, y))
        },
        2,
    );
    assert!(
        compared > 2000 && share >= 0.999,
        "graph: {share} of {compared} within 2/255"
    );
    // the same heights as a mesh of flat triangles, its UVs an affine map of (x, y): the exact
    // point is on the flat triangle, the normal the blend of the vertex normals
    let cells = [28usize, 26usize];
    let asset = grid_mesh([-7.0, 7.0], [-5.0, 8.0], cells, wave, wave_normal, plane_uv);
    let s = with_asset(s, asset);
    let baked = bake(&s, true);
    let (share, compared) = compare_lit(
        &baked,
        &slide,
        size,
        n,
        ambient,
        |uv| {
            let flat = plane_point(uv);
            let (hx, hy) = (14.0 / cells[0] as f64, 13.0 / cells[1] as f64);
            let (fx, fy) = ((flat.x + 7.0) / hx, (flat.y + 5.0) / hy);
            let (i, j) = (fx.floor(), fy.floor());
            let (a, b) = (fx - i, fy - j);
            let corner = |di: f64, dj: f64| {
                let (x, y) = (-7.0 + (i + di) * hx, -5.0 + (j + dj) * hy);
                (wave(x, y), wave_normal(x, y))
            };
            // the cell's triangles: (0,0) (1,0) (1,1) below the diagonal, (0,0) (1,1) (0,1) above
            let (w, c) = if a >= b {
                (
                    [1.0 - a, a - b, b],
                    [corner(0.0, 0.0), corner(1.0, 0.0), corner(1.0, 1.0)],
                )
            } else {
                (
                    [1.0 - b, a, b - a],
                    [corner(0.0, 0.0), corner(1.0, 1.0), corner(0.0, 1.0)],
                )
            };
            let z = w[0] * c[0].0 + w[1] * c[1].0 + w[2] * c[2].0;
            let normal = (c[0].1 * w[0] + c[1].1 * w[1] + c[2].1 * w[2]).normalize();
            (DVec3::new(flat.x, flat.y, z), normal)
        },
        2,
    );
    assert!(
        compared > 2000 && share >= 0.999,
        "mesh: {share} of {compared} within 2/255"
    );
}

/// Two lamps side by side onto a plane (texture UV = the plane's (x, y)), baked with `blend`
/// from `projections`.
fn two_lamps(dir: &Path, blend: &str, projections: &str) -> BakedTexture {
    let text = format!(
        r#"
[[slide]]
name = "left"
image = "a.png"
size = [4, 3]
center = [-1.5, -6.05, 5.5]
[[slide]]
name = "right"
image = "b.png"
size = [4, 3]
center = [1.5, -6.05, 5.5]
[[projector]]
name = "a"
light = [-1.5, -11, 10]
slide = "left"
[[projector]]
name = "b"
light = [1.5, -11, 10]
slide = "right"
[[surface]]
name = "sheet"
kind = "plane"
center = [0, 1.5, 0]
normal = [0, 0, 1]
size = [16, 13]
[[projection]]
projector = "a"
surface = "sheet"
[[projection]]
projector = "b"
surface = "sheet"
[[texture]]
surface = "sheet"
projections = {projections}
size = [80, 64]
samples = 2
base = "white"
blend = "{blend}"
ambient = 0.1
"#
    );
    let s = parse_scene(&text, &dir.join("t.toml"), dir).unwrap_or_else(|e| panic!("{e}"));
    bake(&s, true)
}

#[test]
fn two_projectors_add_with_light_and_stack_in_order_with_over() {
    let dir = common::Dir::new();
    // dim pictures, so that the sum of two never clamps
    let dim = |seed| {
        let mut img = noise(16, 12, seed);
        img.pixels_mut()
            .for_each(|p| p.0 = [p[0] / 3, p[1] / 3, p[2] / 3, 255]);
        img
    };
    dim(1).save(dir.join("a.png")).unwrap();
    dim(2).save(dir.join("b.png")).unwrap();
    let lin = |p: &Rgba<u8>| [0, 1, 2].map(|c| srgb_to_linear(f64::from(p[c]) / 255.0));
    let both = two_lamps(dir.path(), "light", "\"all\"");
    let a = two_lamps(dir.path(), "light", "[0]");
    let b = two_lamps(dir.path(), "light", "[1]");
    let full = 4u16;
    let mut overlap = 0;
    for (k, (pa, pb)) in a.rgba.pixels().zip(b.rgba.pixels()).enumerate() {
        let sampled = [&both, &a, &b].map(|t| t.supersampled[k]);
        if a.lit[k] != full || b.lit[k] != full || sampled.iter().any(|&s| s != sampled[0]) {
            continue;
        }
        overlap += 1;
        let pab = both.rgba.as_raw()[4 * k..4 * k + 4].to_vec();
        let got = lin(&Rgba([pab[0], pab[1], pab[2], 255]));
        let (la, lb) = (lin(pa), lin(pb));
        for c in 0..3 {
            // linear light adds: (0.1 + A) + (0.1 + B) - 0.1, up to 8-bit rounding
            let want = la[c] + lb[c] - 0.1;
            assert!(
                (got[c] - want).abs() < 0.006,
                "texel {k}: {} against {want}",
                got[c]
            );
        }
    }
    assert!(overlap > 300, "{overlap} texels lit by both");
    // over: where b (the later) lights a texel fully it covers a; elsewhere a shows
    let both = two_lamps(dir.path(), "over", "[0, 1]");
    let reversed = two_lamps(dir.path(), "over", "[1, 0]");
    let a = two_lamps(dir.path(), "over", "[0]");
    let b = two_lamps(dir.path(), "over", "[1]");
    let (mut on_b, mut only_a, mut on_a) = (0, 0, 0);
    for k in 0..both.lit.len() {
        let px = |t: &BakedTexture| t.rgba.as_raw()[4 * k..4 * k + 4].to_vec();
        // a texel sampled alike in both bakes (every sample, or the centre in both)
        let alike = |t: &BakedTexture, u: &BakedTexture| t.supersampled[k] == u.supersampled[k];
        if !alike(&both, &b) || !alike(&both, &a) || !alike(&reversed, &a) {
            continue;
        }
        if b.lit[k] == full {
            assert_eq!(px(&both), px(&b), "texel {k}: b is on top");
            on_b += 1;
        } else if b.lit[k] == 0 && a.lit[k] == full {
            assert_eq!(px(&both), px(&a), "texel {k}: only a");
            only_a += 1;
        }
        if a.lit[k] == full {
            assert_eq!(
                px(&reversed),
                px(&a),
                "texel {k}: a is on top when listed last"
            );
            on_a += 1;
        }
    }
    assert!(
        on_b > 300 && only_a > 50 && on_a > 300,
        "{on_b} {only_a} {on_a}"
    );
}

#[test]
fn a_shadowed_region_receives_only_the_ambient_light() {
    let dir = common::Dir::new();
    noise(32, 24, 3).save(dir.join("slide.png")).unwrap();
    let hump = |x: f64, y: f64| 3.0 * (-(x * x + (y + 2.0) * (y + 2.0)) / 2.0).exp();
    let surface = "kind = \"graph\"\nz = \"3*exp(-(x^2 + (y + 2)^2)/2)\"\nx = [-9, 9]\ny = [-7, 7]";
    let (size, ambient) = (90u32, 0.2);
    let tables = format!(
        "[[projection]]\nprojector = \"lamp\"\nsurface = \"screen\"\n\
         [[texture]]\nsurface = \"screen\"\nsize = [{size}, {size}]\nsamples = 2\n\
         base = \"white\"\nambient = {ambient}\n"
    );
    let s = scene(dir.path(), surface, &tables);
    let baked = bake(&s, true);
    // independently: a texel centre is in the cast shadow when the segment from the lamp to it
    // passes below the hump somewhere (marched finely), though it projects inside the slide
    let occluded = |p: DVec3| {
        (1..2000).any(|k| {
            let q = L + (p - L) * (f64::from(k) / 2000.0);
            (q - p).length() > 1e-3 && q.z < hump(q.x, q.y)
        })
    };
    let ambient8 = linear_to_srgb8(ambient);
    let (mut shadowed, mut lit) = (0, 0);
    for ty in 0..size {
        for tx in 0..size {
            let uv = DVec2::new(
                (f64::from(tx) + 0.5) / f64::from(size),
                (f64::from(ty) + 0.5) / f64::from(size),
            );
            let (x, y) = (-9.0 + 18.0 * uv.x, 7.0 - 14.0 * uv.y);
            let p = DVec3::new(x, y, hump(x, y));
            let inside = slide_uv(L, M, p)
                .is_some_and(|s| (0.05..=0.95).contains(&s.x) && (0.05..=0.95).contains(&s.y));
            let k = (ty * size + tx) as usize;
            let px = baked.rgba.get_pixel(tx, ty);
            if inside && baked.lit[k] == 0 {
                assert!(
                    occluded(p),
                    "texel ({tx}, {ty}) unlit inside the slide, not in shadow"
                );
                assert_eq!(&px.0[..3], &[ambient8; 3], "texel ({tx}, {ty}) in shadow");
                shadowed += 1;
            } else if inside && baked.lit[k] == 4 {
                assert!(!occluded(p), "texel ({tx}, {ty}) lit in the shadow");
                lit += 1;
            }
        }
    }
    assert!(
        shadowed > 200 && lit > 1000,
        "{shadowed} shadowed, {lit} lit texels"
    );
}

#[test]
fn the_margin_covers_every_texel_within_it_and_none_beyond() {
    let dir = common::Dir::new();
    let (size, margin) = (48u32, 3u32);
    let tables = format!(
        "[[projection]]\nprojector = \"lamp\"\nsurface = \"screen\"\nshadows = false\n\
         [[texture]]\nsurface = \"screen\"\nsize = [{size}, {size}]\nsamples = 2\nmargin = {margin}\n"
    );
    noise(24, 18, 5).save(dir.join("slide.png")).unwrap();
    // two small charts: a turned square and a thin triangle, apart in UV space
    let mut asset = grid_mesh(
        [-7.0, 7.0],
        [-5.0, 8.0],
        [1, 1],
        |_, _| 0.0,
        |_, _| DVec3::Z,
        |x, y| DVec2::new(0.3 + 0.012 * x - 0.01 * y, 0.3 + 0.01 * x + 0.012 * y),
    );
    let part = &mut asset.parts[0];
    let first = part.positions.len() as u32;
    part.positions.extend([
        DVec3::new(-7.0, -5.0, 0.0),
        DVec3::new(7.0, -5.0, 0.0),
        DVec3::new(0.0, 8.0, 0.0),
    ]);
    part.normals.as_mut().unwrap().extend([DVec3::Z; 3]);
    part.uvs.as_mut().unwrap().extend([
        DVec2::new(0.6, 0.8),
        DVec2::new(0.95, 0.85),
        DVec2::new(0.7, 0.62),
    ]);
    part.triangles.push([first, first + 1, first + 2]);
    let s = with_asset(scene(dir.path(), PLANE_SURFACE, &tables), asset);
    let baked = bake(&s, true);
    let w = size as i64;
    let chart: Vec<bool> = baked.covered.iter().map(|&c| c > 0).collect();
    assert!(chart.iter().filter(|&&c| c).count() > 50);
    for k in 0..chart.len() {
        let (x, y) = (k as i64 % w, k as i64 / w);
        let alpha = baked.rgba.as_raw()[4 * k + 3];
        if chart[k] {
            assert_eq!(alpha, 255);
            continue;
        }
        let best = (0..chart.len())
            .filter(|&i| chart[i])
            .map(|i| ((i as i64 % w - x).pow(2) + (i as i64 / w - y).pow(2), i))
            .min()
            .unwrap();
        let within = best.0 <= i64::from(margin * margin);
        assert_eq!(
            alpha == 255,
            within,
            "texel ({x}, {y}): nearest chart texel at d^2 = {}",
            best.0
        );
        if within {
            // its colour is that of a chart texel at the least distance
            let nearest: Vec<usize> = (0..chart.len())
                .filter(|&i| {
                    chart[i] && (i as i64 % w - x).pow(2) + (i as i64 / w - y).pow(2) == best.0
                })
                .collect();
            let px = &baked.rgba.as_raw()[4 * k..4 * k + 4];
            assert!(
                nearest
                    .iter()
                    .any(|&i| &baked.rgba.as_raw()[4 * i..4 * i + 4] == px),
                "texel ({x}, {y})"
            );
        }
    }
}

/// Mean absolute difference in linear light between two textures over the texels both cover.
fn mean_abs_linear(a: &BakedTexture, b: &BakedTexture) -> f64 {
    let lin = |v: u8| srgb_to_linear(f64::from(v) / 255.0);
    let (mut sum, mut count) = (0.0, 0usize);
    for (k, (pa, pb)) in a.rgba.pixels().zip(b.rgba.pixels()).enumerate() {
        if a.lit[k] == 0 || b.lit[k] == 0 {
            continue;
        }
        for c in 0..3 {
            sum += (lin(pa[c]) - lin(pb[c])).abs();
        }
        count += 3;
    }
    sum / count.max(1) as f64
}

#[test]
fn a_minified_slide_does_not_alias() {
    let dir = common::Dir::new();
    // fine detail: one-texel checks over a slow gradient, 512 x 384
    let picture = RgbaImage::from_fn(512, 384, |x, y| {
        let on = (x + y) % 2 == 0;
        let g = (40 + (x * 200) / 512) as u8;
        if on {
            Rgba([g, 255 - g, 128, 255])
        } else {
            Rgba([10, 20, g / 2, 255])
        }
    });
    picture.save(dir.join("slide.png")).unwrap();
    let texture = |samples: u32| {
        format!(
            "[[projection]]\nprojector = \"lamp\"\nsurface = \"screen\"\nshadows = false\n\
             [[texture]]\nsurface = \"screen\"\nsize = [64, 48]\nsamples = {samples}\n\
             base = \"white\"\nambient = 0\nmargin = 0\n"
        )
    };
    let plane = "kind = \"plane\"\ncenter = [0, 1.5, 0]\nnormal = [0, 0, 1]\nsize = [14, 13]";
    let ours = bake(&scene(dir.path(), plane, &texture(4)), true);
    let reference = bake(&scene(dir.path(), plane, &texture(16)), false);
    let unfiltered = bake(&scene(dir.path(), plane, &texture(4)), false);
    let per_texel = ours.stats.slide_texels_per_texel;
    assert!(per_texel >= 8.0, "the slide is minified {per_texel}x only");
    let ours_err = mean_abs_linear(&ours, &reference);
    let raw_err = mean_abs_linear(&unfiltered, &reference);
    eprintln!(
        "mean abs difference to the 16 x 16 reference: filtered {ours_err:.5}, unfiltered {raw_err:.5} (slide texels per texel up to {per_texel:.1})"
    );
    assert!(ours_err <= 2.0 / 255.0, "filtered: {ours_err}");
    assert!(
        raw_err > 3.0 * ours_err,
        "unfiltered {raw_err} is not worse than filtered {ours_err}"
    );
}

/// A sphere's `uv = "auto"`: texture u is the longitude from `+x` towards `+y` over `[0, 2 pi]`,
/// texture v (down) the latitude from the north pole; every fully lit texel in one slide cell
/// equals the independent value at the exact point of that longitude and latitude.
#[test]
fn a_sphere_s_lit_texels_match_the_exact_values_of_its_angles() {
    let dir = common::Dir::new();
    noise(24, 18, 11).save(dir.join("slide.png")).unwrap();
    let slide = image::open(dir.join("slide.png")).unwrap().into_rgba8();
    let (size, n, ambient) = (192u32, 4u32, 0.1);
    let tables = format!(
        "[[projection]]\nprojector = \"lamp\"\nsurface = \"screen\"\nshadows = false\n\
         [[texture]]\nsurface = \"screen\"\nsize = [{size}, {size}]\nsamples = {n}\n\
         base = \"white\"\nambient = {ambient}\n"
    );
    let (c, r) = (DVec3::new(0.5, 0.0, 0.5), 3.0);
    let sphere = format!(
        "kind = \"sphere\"\ncenter = [{}, {}, {}]\nradius = {r}",
        c.x, c.y, c.z
    );
    let s = scene(dir.path(), &sphere, &tables);
    let baked = bake(&s, true);
    let (share, compared) = compare_lit(
        &baked,
        &slide,
        size,
        n,
        ambient,
        |uv| {
            let (lon, lat) = (
                std::f64::consts::TAU * uv.x,
                (0.5 - uv.y) * std::f64::consts::PI,
            );
            let d = DVec3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin());
            (c + d * r, d)
        },
        2,
    );
    assert!(
        compared > 2000 && share >= 0.999,
        "sphere: {share} of {compared} within 2/255"
    );
}
