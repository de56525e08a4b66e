//! The texture's layout: which surface point each sample of each texel stands for.
//!
//! The sample grid: a `w x h` texture with `n x n` samples per texel has `w n x h n` samples;
//! sample `(sx, sy)` has its centre at `(sx + 1/2, sy + 1/2)` in sample units, that is at the
//! texture UV `((sx + 1/2) / (w n), (sy + 1/2) / (h n))` (glTF convention, origin top-left).
//!
//! - A mesh ([`MeshLayout`]): every triangle's UVs are rasterised over the sample grid with exact
//!   edge functions. Each edge function is evaluated with its two end points in a fixed order
//!   (the lexicographically smaller first), so the two triangles sharing an edge compute exactly
//!   opposite values, and a sample exactly on an edge belongs to the triangle whose inward edge
//!   normal points to `+x` (or, for a horizontal edge, `+y`): every sample of a chart is covered
//!   exactly once. Where charts overlap, the triangle first in file order (parts, then
//!   triangles) keeps the sample. The point is the barycentric blend of the posed vertices; the
//!   normal the blend of the vertex normals (angle-weighted vertex normals where the file has
//!   none).
//! - An analytic surface ([`ParamLayout`]): the texture's UV square is the surface's parameter
//!   rectangle; texture `u` runs along the first parameter from its minimum, texture `v` (down)
//!   along the second from its maximum, so a graph reads upright seen from above.

use glam::{DVec2, DVec3};

use crate::surface::PosedSurface;

/// The texture's size and samples per texel side.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Grid {
    /// Texture width, texels.
    pub width: u32,
    /// Texture height, texels.
    pub height: u32,
    /// Samples per texel side.
    pub samples: u32,
}

impl Grid {
    /// Samples per row of the whole texture (`w n`).
    pub fn row_samples(&self) -> usize {
        (self.width * self.samples) as usize
    }

    /// The texture UV of sample `(sx, sy)`'s centre.
    pub fn uv(&self, sx: usize, sy: usize) -> DVec2 {
        DVec2::new(
            (sx as f64 + 0.5) / f64::from(self.width * self.samples),
            (sy as f64 + 0.5) / f64::from(self.height * self.samples),
        )
    }
}

/// The surface point a sample stands for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SampleHit {
    /// World point (Z up).
    pub point: DVec3,
    /// Unit normal for shading.
    pub normal: DVec3,
    /// World displacement per sample step along the grid's `x` and `y` (the Jacobian of
    /// sample -> surface), for the slide footprint.
    pub dpdx: DVec3,
    /// World displacement per sample step along the grid's `y` (down the texture).
    pub dpdy: DVec3,
    /// The mesh part it lies on (its base colour); 0 for an analytic surface.
    pub part: u32,
    /// The sample's texture UV.
    pub uv: DVec2,
}

/// One triangle of a mesh's UV layout with its posed vertices.
#[derive(Clone, Debug)]
pub struct UvTriangle {
    /// Texture UVs (glTF convention); scaled to sample units by each [`MeshLayout::band`].
    pub uv: [DVec2; 3],
    /// Posed world vertices.
    pub p: [DVec3; 3],
    /// Posed unit vertex normals.
    pub n: [DVec3; 3],
    /// The asset part it belongs to.
    pub part: u32,
}

/// A mesh's UV charts, binned by texel row.
#[derive(Clone, Debug)]
pub struct MeshLayout {
    triangles: Vec<UvTriangle>,
    /// For each texel row, the triangles whose UV box meets it, in file order.
    bins: Vec<Vec<u32>>,
}

/// An analytic surface's parameter rectangle as the texture's UV square.
#[derive(Debug)]
pub struct ParamLayout<'a> {
    /// The posed analytic surface (its patch 0).
    pub surface: &'a PosedSurface,
    /// The parameter range of the first (texture `u`) and second (texture `v`) parameter.
    pub u: [f64; 2],
    /// The second parameter's range (texture `v`, running from its maximum down).
    pub v: [f64; 2],
}

impl ParamLayout<'_> {
    /// The surface parameter of texture UV `uv`.
    pub fn param(&self, uv: DVec2) -> DVec2 {
        DVec2::new(
            self.u[0] + uv.x * (self.u[1] - self.u[0]),
            self.v[1] - uv.y * (self.v[1] - self.v[0]),
        )
    }

    /// The texture UV of surface parameter `p` (the inverse of [`Self::param`]).
    pub fn uv_of(&self, p: DVec2) -> DVec2 {
        DVec2::new(
            (p.x - self.u[0]) / (self.u[1] - self.u[0]),
            (self.v[1] - p.y) / (self.v[1] - self.v[0]),
        )
    }
}

/// Where a texture's samples come from.
#[derive(Debug)]
pub enum Layout<'a> {
    /// A mesh's own UVs.
    Mesh(MeshLayout),
    /// An analytic surface's parameterization.
    Param(ParamLayout<'a>),
}

/// `(b - a) x (p - a)`, computed with `a`, `b` in lexicographic order so that the edge `b -> a`
/// gives exactly the negated value.
fn edge(a: DVec2, b: DVec2, p: DVec2) -> f64 {
    if (a.x, a.y) <= (b.x, b.y) {
        (b.x - a.x) * (p.y - a.y) - (b.y - a.y) * (p.x - a.x)
    } else {
        -((a.x - b.x) * (p.y - b.y) - (a.y - b.y) * (p.x - b.x))
    }
}

/// Whether a sample exactly on edge `a -> b` belongs to the triangle on the side `sign` (+1:
/// left of `a -> b`): the inward normal must point to `+x`, or along a horizontal edge to `+y`.
fn owns_tie(a: DVec2, b: DVec2, sign: f64) -> bool {
    // gradient of (b - a) x (p - a) in p is (-(b.y - a.y), b.x - a.x), times the inward sign
    let (gx, gy) = (-(b.y - a.y) * sign, (b.x - a.x) * sign);
    gx > 0.0 || (gx == 0.0 && gy > 0.0)
}

impl MeshLayout {
    /// The layout of `triangles` on a texture `height` texels high (any samples per texel).
    pub fn new(triangles: Vec<UvTriangle>, height: u32) -> MeshLayout {
        let h = f64::from(height);
        let mut bins = vec![Vec::new(); height as usize];
        for (k, t) in triangles.iter().enumerate() {
            let (lo, hi) =
                t.uv.iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), s| {
                        (lo.min(s.y * h), hi.max(s.y * h))
                    });
            if !(lo.is_finite() && hi.is_finite()) || hi < 0.0 || lo >= h {
                continue;
            }
            let first = lo.floor().max(0.0) as usize;
            let last = (hi.floor() as usize).min(height as usize - 1);
            for bin in &mut bins[first..=last] {
                bin.push(k as u32);
            }
        }
        MeshLayout { triangles, bins }
    }

    /// The hits of texel row `row`'s samples (`n` sample rows of `w n`), `None` outside every
    /// chart, for the texels of the row that `need` (all when it is empty; the others' slots
    /// are left as they were).
    pub fn band(&self, row: u32, grid: Grid, need: &[bool], out: &mut [Option<SampleHit>]) {
        let n = grid.samples as usize;
        let width = grid.row_samples();
        clear_needed(need, n, width, out);
        let (y0, y1) = (row as usize * n, row as usize * n + n - 1);
        let scale = DVec2::new(width as f64, f64::from(grid.height * grid.samples));
        for &k in &self.bins[row as usize] {
            let t = &self.triangles[k as usize];
            let s = t.uv.map(|u| u * scale);
            let [a, b, c] = s;
            let area = edge(a, b, c);
            if area == 0.0 || !area.is_finite() {
                continue;
            }
            let sign = area.signum();
            let ties = [
                owns_tie(b, c, sign),
                owns_tie(c, a, sign),
                owns_tie(a, b, sign),
            ];
            let lo = a.min(b).min(c);
            let hi = a.max(b).max(c);
            let sy0 = ((lo.y - 0.5).ceil().max(y0 as f64)) as usize;
            let sy1 = (hi.y - 0.5).floor().min(y1 as f64);
            let sx0 = (lo.x - 0.5).ceil().max(0.0) as usize;
            let sx1 = (hi.x - 0.5).floor().min((width - 1) as f64);
            if sy1 < sy0 as f64 || sx1 < sx0 as f64 {
                continue;
            }
            let (dpdx, dpdy) = t.jacobian(s);
            for sy in sy0..=sy1 as usize {
                for sx in sx0..=sx1 as usize {
                    if !need.is_empty() && !need[sx / n] {
                        continue;
                    }
                    let slot = &mut out[(sy - y0) * width + sx];
                    if slot.is_some() {
                        continue;
                    }
                    let p = DVec2::new(sx as f64 + 0.5, sy as f64 + 0.5);
                    let e = [
                        edge(b, c, p) * sign,
                        edge(c, a, p) * sign,
                        edge(a, b, p) * sign,
                    ];
                    if (0..3).all(|i| e[i] > 0.0 || (e[i] == 0.0 && ties[i])) {
                        *slot = Some(t.hit(e, dpdx, dpdy, grid.uv(sx, sy)));
                    }
                }
            }
        }
    }
}

/// Sets the slots of the texels that `need` it (all when it is empty) to `None`, in a band of
/// `n` sample rows of `width` samples.
fn clear_needed(need: &[bool], n: usize, width: usize, out: &mut [Option<SampleHit>]) {
    if need.is_empty() {
        out.fill(None);
        return;
    }
    for x in (0..need.len()).filter(|&x| need[x]) {
        for j in 0..n {
            out[j * width + x * n..j * width + x * n + n].fill(None);
        }
    }
}

impl UvTriangle {
    /// World displacement per sample step along `x` and `y` on this triangle, its UVs in
    /// sample units `s`.
    fn jacobian(&self, s: [DVec2; 3]) -> (DVec3, DVec3) {
        let e1 = s[1] - s[0];
        let e2 = s[2] - s[0];
        let d = e1.x * e2.y - e1.y * e2.x;
        let (p1, p2) = (self.p[1] - self.p[0], self.p[2] - self.p[0]);
        let dpdx = p1 * (e2.y / d) + p2 * (-e1.y / d);
        let dpdy = p1 * (-e2.x / d) + p2 * (e1.x / d);
        (dpdx, dpdy)
    }

    /// The hit at edge values `e` (barycentric weights up to their sum).
    fn hit(&self, e: [f64; 3], dpdx: DVec3, dpdy: DVec3, uv: DVec2) -> SampleHit {
        let sum = e[0] + e[1] + e[2];
        let w = e.map(|x| x / sum);
        let point = self.p[0] * w[0] + self.p[1] * w[1] + self.p[2] * w[2];
        let face = (self.p[1] - self.p[0]).cross(self.p[2] - self.p[0]);
        let normal = (self.n[0] * w[0] + self.n[1] * w[1] + self.n[2] * w[2])
            .try_normalize()
            .or_else(|| face.try_normalize())
            .unwrap_or(DVec3::Z);
        SampleHit {
            point,
            normal,
            dpdx,
            dpdy,
            part: self.part,
            uv,
        }
    }
}

impl ParamLayout<'_> {
    /// The hits of texel row `row`'s samples: every sample is on the surface where the patch
    /// evaluates (`None` where it does not, e.g. a non-finite height), for the texels of the row
    /// that `need` (all when it is empty; the others' slots are left as they were).
    pub fn band(&self, row: u32, grid: Grid, need: &[bool], out: &mut [Option<SampleHit>]) {
        let n = grid.samples as usize;
        let width = grid.row_samples();
        let texels = grid.width as usize;
        let needed = (0..texels).filter(|&x| need.is_empty() || need[x]);
        for (x, j, i) in
            needed.flat_map(|x| (0..n).flat_map(move |j| (0..n).map(move |i| (x, j, i))))
        {
            let (sx, sy) = (x * n + i, row as usize * n + j);
            out[j * width + sx] = self.hit_at(grid, sx, sy);
        }
    }

    /// The hit of sample `(sx, sy)` of `grid` (`None` where the patch does not evaluate).
    pub fn hit_at(&self, grid: Grid, sx: usize, sy: usize) -> Option<SampleHit> {
        let n = grid.samples as usize;
        let du = (self.u[1] - self.u[0]) / grid.row_samples() as f64;
        let dv = -(self.v[1] - self.v[0]) / (grid.height as usize * n) as f64;
        let uv = grid.uv(sx, sy);
        self.surface
            .eval_patch(0, self.param(uv))
            .map(|p| SampleHit {
                point: p.point,
                normal: p.normal,
                dpdx: p.du * du,
                dpdy: p.dv * dv,
                part: 0,
                uv,
            })
    }
}

impl ParamLayout<'_> {
    /// On a plane (affine in its parameters), the world points of texel row `row`'s centres
    /// as `origin + x step` for texel `x`; `None` on any other kind.
    pub fn row_line(&self, row: u32, width: u32, height: u32) -> Option<(DVec3, DVec3)> {
        if self.surface.local.kind() != "plane" {
            return None;
        }
        let grid = Grid {
            width,
            height,
            samples: 1,
        };
        let at = |x: u32| {
            let uv = grid.uv(x as usize, row as usize);
            self.surface.eval_patch(0, self.param(uv)).map(|p| p.point)
        };
        let (a, b) = (at(0)?, at(width.saturating_sub(1))?);
        let step = if width > 1 {
            (b - a) / f64::from(width - 1)
        } else {
            DVec3::ZERO
        };
        Some((a, step))
    }
}

impl Layout<'_> {
    /// The hits of texel row `row`'s samples into `out` (`n` sample rows of `w n`), for the
    /// texels that `need` (all when it is empty; the others' slots are left as they were).
    pub fn band(&self, row: u32, grid: Grid, need: &[bool], out: &mut [Option<SampleHit>]) {
        match self {
            Layout::Mesh(m) => m.band(row, grid, need, out),
            Layout::Param(p) => p.band(row, grid, need, out),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::rng::SplitMix64;

    /// A fan of triangles around a point, meeting at shared edges: every sample inside the
    /// polygon is covered exactly once (counted with the rasteriser run per triangle).
    #[test]
    fn shared_edges_and_vertices_cover_each_sample_once() {
        let grid = Grid {
            width: 8,
            height: 8,
            samples: 2,
        };
        let mut rng = SplitMix64::new(7);
        // a 16 x 16 sample square split into a fan around a vertex on a sample centre, plus
        // random inner points on the sample lattice and off it
        let centre = DVec2::new(8.5, 6.5);
        let ring = [
            DVec2::new(0.0, 0.0),
            DVec2::new(16.0, 0.0),
            DVec2::new(16.0, 16.0),
            DVec2::new(0.0, 16.0),
        ];
        for _ in 0..20 {
            let c = if rng.unit() < 0.5 {
                centre
            } else {
                DVec2::new(1.0 + 14.0 * rng.unit(), 1.0 + 14.0 * rng.unit())
            };
            let mut counts = vec![0u32; 256];
            for i in 0..4 {
                let tri = UvTriangle {
                    uv: [ring[i], ring[(i + 1) % 4], c].map(|s| s / 16.0),
                    p: [DVec3::ZERO, DVec3::X, DVec3::Y],
                    n: [DVec3::Z; 3],
                    part: 0,
                };
                let layout = MeshLayout::new(vec![tri], grid.height);
                for row in 0..8 {
                    let mut out = vec![None; 2 * 16];
                    layout.band(row, grid, &[], &mut out);
                    for (k, h) in out.iter().enumerate() {
                        if h.is_some() {
                            counts[row as usize * 32 + k] += 1;
                        }
                    }
                }
            }
            assert!(counts.iter().all(|&c| c == 1), "{counts:?}");
        }
    }
}
