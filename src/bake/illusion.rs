//! The illusion cloud (the thesis's *Methode der kollinearen Dreiecke*): loose triangles in front
//! of the eye that look, from the eye and only from there, like the projection on the surface.
//!
//! # Construction
//!
//! Start from the projection's lit triangles (its baked mesh, whose UVs are slide coordinates):
//! a slide triangle `ABC` (`A = SlideFrame::point_at(uv_A)`, ...) and its image `A₁B₁C₁` on the
//! surface, vertex for vertex. Place a congruent copy `A₂B₂C₂` of `ABC` with `A₂` on the ray from
//! the eye `E` through `A₁` (and so on): with unit rays `a = (A₁ − E)/|A₁ − E|`, ... the depths
//! `x, y, z > 0` solve the perspective-three-point equations
//!
//! ```text
//! x² − 2(a·b) x y + y² = |AB|²,   y² − 2(b·c) y z + z² = |BC|²,   z² − 2(c·a) z x + x² = |CA|²
//! ```
//!
//! ([`crate::geom::p3p`]), `A₂ = E + x a`. The copy is textured affinely from `ABC` (the UVs of
//! `A, B, C`), so seen from `E` its corners show exactly the right texels.
//!
//! # Choice, fallback
//!
//! P3P usually has two solutions (for a small triangle, the two tilts of its plane that project to
//! the same image). Seen from `E` both are exact at the corners, but inside a triangle the copy
//! maps `ABC` affinely while the true picture is the central projection from the lamp: the
//! placement with the lower texture error at the interior samples ([`SAMPLES`]) is taken. In a
//! clip, among the placements whose error is at most `max(tolerance, best error)`, the one
//! nearest to the previous frame's (sum of corner distances) is taken, so the cloud does not
//! flicker between the two tilts.
//!
//! Where P3P has no solution (large triangles seen at a grazing angle, or close to the eye), the
//! triangle is first subdivided (a smaller triangle is nearly affine and always has the two
//! weak-perspective solutions), while its longest edge is above [`FALLBACK_EDGE_TEXELS`]. Where it
//! still has none, the fallback starts from the surface triangle `A₁B₁C₁` scaled from `E` by
//! `k = √(Σ|AB|² / Σ|A₁B₁|²)` (corners on the rays, the slide triangle's size in the least-squares
//! sense) and takes Newton steps on the three equations while they lower the residual and keep the
//! depths positive ([`FALLBACK_NEWTON_STEPS`]): where the solver missed a real solution nearby this
//! reaches it, elsewhere the copy is only close to congruent. Its corners stay on the eye's rays
//! either way (exact from `E`). Such triangles are counted in [`BakeStats::p3p_fallbacks`] and
//! printed; they are far better than the thesis's `x = y = z = 1`.
//!
//! # Visibility
//!
//! Only surface points the eye sees take part: the point's lit side faces `E` (normal turned
//! towards the lamp, `n · (E − P) > 0`), it lies inside the eye's view frustum (`yfov`, `aspect`),
//! and the segment from `E` to it does not meet the surface before it (a ray cast, ending
//! [`VISIBILITY_MARGIN_RELATIVE`] of the surface's size short of the point). A triangle is shown
//! when its three corners and the surface points at its seven sample weights are all visible,
//! hidden when none is, and otherwise split (conforming longest-edge bisection, [`super::refine`])
//! until its longest edge is at most [`VISIBILITY_EDGE_TEXELS`]; what is still partly hidden then
//! is left out. (In a glTF viewer the cloud's depths are scrambled with respect to the surface, so
//! hidden triangles must not be there at all; the thesis drew in painter's order instead.)
//!
//! # Error and refinement
//!
//! At each sample `w` of a placed triangle, the viewer shows `Σ wᵢ uvᵢ` at `P₂ = Σ wᵢ Xᵢ`; the eye
//! sees through `P₂` the true surface point `Q` on the ray `E → P₂` (Newton on the surface from the
//! blended surface point, or a ray cast on flat faces), whose exact UV is its central projection
//! from the lamp into the slide. The error is `|(Δu W, Δv H)|` texels, as in [`super::error`].
//! Triangles above `output.tolerance` (or without a P3P solution) are bisected in the slide (new
//! corners by the lamp's ray through the slide midpoint, pinned to the surface near the blended
//! corners) until below it or [`RefineLimits::min_edge_texels`] long, by the bakes' refinement
//! driver ([`super::refine`]).
//!
//! # Output, animation
//!
//! Each triangle is written with its own three vertices (the cloud is loose), wound
//! counter-clockwise as seen from `E`, normals facing `E`, shading `g` of its surface points. A
//! clip keeps one working triangulation (that of the first frame's projection, refined for the
//! worst frame), so every frame has the same triangles and UVs: a triangle hidden in a frame is
//! collapsed to a point (the centroid of its nearest shown placement), and the cloud is written as
//! POSITION morph targets. In frames after the first, corners are found by the lamp's ray through
//! their slide point; a triangle whose centroid ray lands farther than [`CONTINUITY_RATIO`] of its
//! longest chord from the blended corners spans a break (shadow edge, silhouette) and is treated as
//! partly hidden.

use std::sync::atomic::{AtomicU64, Ordering};

use glam::{DVec2, DVec3};
use rayon::prelude::*;

use super::error::{GRAZING_COSINE, SAMPLES, UvVertex, summarize};
use super::projection::ProjectionInput;
use super::refine::{EdgeKey, Refinable, RefineLimits, refine};
use super::{BakeStats, BakedMesh, shade};
use crate::geom::Ray;
use crate::geom::p3p::{P3pSolutions, solve_lambda_twist, solve_quartic};
use crate::progress::Silent;
use crate::scene::P3pSolver;
use crate::scene::pose::EyePose;
use crate::surface::{IntersectMethod, PosedSurface, SurfaceParam, SurfacePoint};

/// Triangles partly hidden from the eye are split until their longest edge is at most this many
/// texels of the slide image; what is still partly hidden then is left out.
pub const VISIBILITY_EDGE_TEXELS: f64 = 2.0;

/// The occlusion ray from the eye to a surface point stops this fraction of the surface's size
/// short of the point, so the point's own surface does not count as hiding it.
pub const VISIBILITY_MARGIN_RELATIVE: f64 = 1e-7;

/// In frames after the first, a triangle spans a break (shadow edge, silhouette) when the lamp's
/// ray through its slide centroid lands farther than this fraction of its longest chord from the
/// surface point blended from its corners (a smooth piece puts it within `O(h²)`).
pub const CONTINUITY_RATIO: f64 = 0.25;

/// Everything an illusion bake needs at one instant.
pub struct IllusionInput<'a> {
    /// The projection it imitates (surface, lamp, slide frame, texels, tolerance, refinement);
    /// `projection.eye` is the eye `E`.
    pub projection: ProjectionInput<'a>,
    /// The eye's view (its frustum limits which surface points take part).
    pub view: EyePose,
    /// The P3P solver that fits each slide triangle onto the eye's rays.
    pub solver: P3pSolver,
}

/// One frame of an illusion bake with what the tests need to check it.
#[derive(Clone, Debug, Default)]
pub struct IllusionFrame {
    /// The cloud: three vertices per triangle (`3k, 3k+1, 3k+2`), UVs the slide's.
    pub mesh: BakedMesh,
    /// Per triangle, the surface points its three vertices imitate (in the triangle's vertex
    /// order); `None` where the triangle is collapsed in this frame.
    pub surface: Vec<Option<[SurfacePoint; 3]>>,
    /// Per triangle, whether it was placed by the fallback (no P3P solution) in this frame.
    pub fell_back: Vec<bool>,
    /// Per triangle, its largest sample error in this frame, texels (0 where collapsed).
    pub error: Vec<f64>,
}

/// Bakes one illusion at one instant.
pub fn bake_illusion(input: &IllusionInput) -> BakedMesh {
    bake_illusion_frames(std::slice::from_ref(input))
        .remove(0)
        .mesh
}

/// Bakes one illusion over the frames of a clip: same triangles and UVs in every frame (see the
/// module docs), so the meshes can be written as morph targets.
pub fn bake_illusion_clip(inputs: &[IllusionInput]) -> Vec<BakedMesh> {
    bake_illusion_frames(inputs)
        .into_iter()
        .map(|f| f.mesh)
        .collect()
}

/// The eye's frustum.
#[derive(Clone, Copy, Debug)]
struct View {
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    tan_y: f64,
    tan_x: f64,
}

impl View {
    /// `None` (everything counts as in view) for a degenerate eye.
    fn new(e: &EyePose) -> Option<View> {
        let forward = (e.target - e.position).try_normalize()?;
        let right = forward.cross(e.up).try_normalize()?;
        let up = right.cross(forward);
        let tan_y = (0.5 * e.yfov).tan();
        let tan_x = tan_y * e.aspect;
        (tan_y.is_finite() && tan_y > 0.0 && tan_x.is_finite() && tan_x > 0.0).then_some(View {
            forward,
            right,
            up,
            tan_y,
            tan_x,
        })
    }

    fn contains(&self, eye: DVec3, p: DVec3) -> bool {
        let d = p - eye;
        let z = d.dot(self.forward);
        z > 0.0
            && d.dot(self.right).abs() <= z * self.tan_x
            && d.dot(self.up).abs() <= z * self.tan_y
    }
}

/// One frame's geometry.
struct Frame<'a, 'b> {
    input: &'a IllusionInput<'b>,
    surface: &'a PosedSurface,
    eye: DVec3,
    light: DVec3,
    method: IntersectMethod,
    scale: f64,
    view: Option<View>,
}

/// A corner in one frame: its surface point and whether the eye sees it.
#[derive(Clone, Copy, Debug)]
struct Corner {
    at: SurfacePoint,
    visible: bool,
}

/// A working vertex: its slide UV and its corner in each frame (`None`: the lamp's ray misses).
#[derive(Clone, Debug)]
struct WorkVertex {
    uv: DVec2,
    frames: Vec<Option<Corner>>,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Seen {
    Hidden,
    Partly,
    Shown,
}

/// A placement of a triangle in one frame: its corners `A₂, B₂, C₂`, its largest sample error,
/// the sample errors and the samples that fell back.
type Candidate = ([DVec3; 3], f64, [f64; 7], u32);

/// A working triangle in one frame.
#[derive(Clone, Copy, Debug)]
struct Placed {
    seen: Seen,
    /// `A₂, B₂, C₂` (valid when shown).
    corners: [DVec3; 3],
    surface: [SurfacePoint; 3],
    fallback: bool,
    max_error: f64,
    samples: [f64; 7],
    error_fallbacks: u32,
    rays: u32,
}

impl Placed {
    fn hidden(rays: u32) -> Placed {
        let p = SurfacePoint {
            point: DVec3::ZERO,
            normal: DVec3::Z,
            param: SurfaceParam::Flat,
        };
        Placed {
            seen: Seen::Hidden,
            corners: [DVec3::ZERO; 3],
            surface: [p; 3],
            fallback: false,
            max_error: 0.0,
            samples: [0.0; 7],
            error_fallbacks: 0,
            rays,
        }
    }
}

impl Frame<'_, '_> {
    fn projection(&self) -> &ProjectionInput<'_> {
        &self.input.projection
    }

    /// The surface point the lamp lights at slide UV `uv`: Newton on the lamp's ray from `guess`
    /// (continuity across a refined edge), else the ray's first hit beyond the slide.
    fn lamp_point(&self, uv: DVec2, guess: Option<&SurfacePoint>) -> Option<SurfacePoint> {
        let ray = self.projection().frame.ray_through(self.light, uv);
        if let Some(g) = guess.filter(|g| matches!(g.param, SurfaceParam::Patch { .. })) {
            if let Some((s, at)) = self.surface.pin_to_line(self.light, ray.dir, g) {
                if s > 1.0 && at.point.is_finite() {
                    return Some(at);
                }
            }
        }
        self.surface
            .cast_ray(&ray, (1.0, f64::INFINITY), self.method)
            .map(|h| h.at)
    }

    /// Whether the eye sees surface point `at` (module docs, "Visibility").
    fn visible(&self, at: &SurfacePoint) -> bool {
        let p = at.point;
        let lit_normal = if at.normal.dot(self.light - p) >= 0.0 {
            at.normal
        } else {
            -at.normal
        };
        if !(lit_normal.dot(self.eye - p) > 0.0) {
            return false;
        }
        if let Some(v) = &self.view {
            if !v.contains(self.eye, p) {
                return false;
            }
        }
        let dist = (p - self.eye).length();
        if !(dist > 0.0) {
            return false;
        }
        let end = 1.0 - VISIBILITY_MARGIN_RELATIVE * self.scale / dist;
        if !(end > 0.0) {
            return true;
        }
        self.surface
            .cast_ray(&Ray::through(self.eye, p), (0.0, end), self.method)
            .is_none()
    }

    fn corner(&self, at: SurfacePoint) -> Corner {
        Corner {
            at,
            visible: self.visible(&at),
        }
    }

    /// The true surface point the eye sees through `p` (off the surface), near `guess` (the
    /// surface point blended at the sample's weights, `flat` the same blend of the corners'
    /// points). On the eye's silhouettes (the ray meets the surface at a cosine below
    /// [`GRAZING_COSINE`]) it is taken along the normal through `flat` instead, as in
    /// [`super::error`]. The second value is `true` when Newton failed and a ray cast was used.
    fn truth(&self, p: DVec3, flat: DVec3, guess: &SurfacePoint) -> (Option<SurfacePoint>, bool) {
        let dir = p - self.eye;
        if dir.normalize_or_zero().dot(guess.normal).abs() < GRAZING_COSINE {
            return match self.surface.pin_to_line(flat, guess.normal, guess) {
                Some((_, at)) if at.point.is_finite() => (Some(at), false),
                _ => (Some(*guess), true),
            };
        }
        if matches!(guess.param, SurfaceParam::Patch { .. }) {
            if let Some((s, at)) = self.surface.pin_to_line(self.eye, dir, guess) {
                if s > 0.0 && at.point.is_finite() {
                    return (Some(at), false);
                }
            }
        }
        let hit = self
            .surface
            .cast_ray(&Ray::new(self.eye, dir), (0.0, f64::INFINITY), self.method)
            .map(|h| h.at);
        (hit, matches!(guess.param, SurfaceParam::Patch { .. }))
    }

    /// Texture error at the samples of a placement, texels.
    fn measure(
        &self,
        corners: &[DVec3; 3],
        uvs: &[DVec2; 3],
        at: &[SurfacePoint; 3],
        guesses: &[SurfacePoint; 7],
        out: &mut [f64; 7],
    ) -> (f64, u32) {
        let mut max = 0.0f64;
        let mut fallbacks = 0;
        for (k, w) in SAMPLES.iter().enumerate() {
            let p = corners[0] * w[0] + corners[1] * w[1] + corners[2] * w[2];
            let shown = uvs[0] * w[0] + uvs[1] * w[1] + uvs[2] * w[2];
            let flat = at[0].point * w[0] + at[1].point * w[1] + at[2].point * w[2];
            let (truth, fell) = self.truth(p, flat, &guesses[k]);
            fallbacks += fell as u32;
            let e = match truth.and_then(|q| self.projection().exact_uv(q.point)) {
                Some(uv) => ((uv - shown) * self.projection().texels).length(),
                None => {
                    fallbacks += 1;
                    0.0
                }
            };
            let e = if e.is_finite() { e } else { 0.0 };
            out[k] = e;
            max = max.max(e);
        }
        (max, fallbacks)
    }

    fn solve(&self, rays: &[DVec3; 3], sides: [f64; 3]) -> P3pSolutions {
        let [ab, bc, ca] = sides;
        match self.input.solver {
            P3pSolver::LambdaTwist => solve_lambda_twist(rays[0], rays[1], rays[2], ab, bc, ca),
            P3pSolver::Quartic => solve_quartic(rays[0], rays[1], rays[2], ab, bc, ca),
        }
    }

    /// Places working triangle `v` in this frame (`prev`: its placement in the previous shown
    /// frame, for continuity). `check_break`: test the centroid ray for a break.
    fn place(
        &self,
        v: [&WorkVertex; 3],
        f: usize,
        prev: Option<&[DVec3; 3]>,
        check_break: bool,
    ) -> Placed {
        let mut rays = 0u32;
        let Some(c) = v
            .iter()
            .map(|w| w.frames[f])
            .collect::<Option<Vec<Corner>>>()
        else {
            return Placed::hidden(rays);
        };
        let at = [c[0].at, c[1].at, c[2].at];
        let uvs = [v[0].uv, v[1].uv, v[2].uv];
        let guesses: [SurfacePoint; 7] = SAMPLES.map(|w| {
            self.surface
                .blend(&[(&at[0], w[0]), (&at[1], w[1]), (&at[2], w[2])])
        });
        let mut partly = false;
        if check_break {
            rays += 1;
            partly = self.spans_break(&at, &uvs, &guesses[3]);
        }
        let mut seen = c.iter().filter(|c| c.visible).count();
        for g in &guesses {
            rays += 1;
            seen += self.visible(g) as usize;
        }
        if seen == 0 {
            return Placed::hidden(rays);
        }
        if partly || seen < 3 + SAMPLES.len() {
            return Placed {
                seen: Seen::Partly,
                ..Placed::hidden(rays)
            };
        }
        self.place_seen(&at, &uvs, &guesses, prev, rays)
    }

    /// Whether the lamp's ray through the slide centroid of a triangle (corners `at`, slide UVs
    /// `uvs`) lands farther than [`CONTINUITY_RATIO`] of its longest chord from `blended`, the
    /// surface point blended at the centroid: the triangle spans a break (module docs).
    fn spans_break(
        &self,
        at: &[SurfacePoint; 3],
        uvs: &[DVec2; 3],
        blended: &SurfacePoint,
    ) -> bool {
        let chord = (at[0].point - at[1].point)
            .length()
            .max((at[1].point - at[2].point).length())
            .max((at[2].point - at[0].point).length());
        let centroid = (uvs[0] + uvs[1] + uvs[2]) / 3.0;
        !matches!(
            self.lamp_point(centroid, None),
            Some(h) if (h.point - blended.point).length() <= CONTINUITY_RATIO * chord
        )
    }

    /// Places a triangle the eye sees whole (surface corners `at`, slide UVs `uvs`, `guesses` the
    /// surface points blended at the samples): the P3P placement chosen as the module docs say,
    /// else the fallback. `rays` counts the rays cast for it so far.
    fn place_seen(
        &self,
        at: &[SurfacePoint; 3],
        uvs: &[DVec2; 3],
        guesses: &[SurfacePoint; 7],
        prev: Option<&[DVec3; 3]>,
        mut rays: u32,
    ) -> Placed {
        let frame = &self.projection().frame;
        let slide = uvs.map(|uv| frame.point_at(uv));
        let sides = [
            (slide[0] - slide[1]).length(),
            (slide[1] - slide[2]).length(),
            (slide[2] - slide[0]).length(),
        ];
        let dirs = at.map(|a| a.point - self.eye);
        let units = dirs.map(|d| d.normalize_or_zero());
        let sols = self.solve(&dirs, sides);
        let mut options: Vec<Candidate> = Vec::with_capacity(4);
        for s in sols.iter() {
            let corners = [
                self.eye + units[0] * s.x,
                self.eye + units[1] * s.y,
                self.eye + units[2] * s.z,
            ];
            if !corners.iter().all(|p| p.is_finite()) {
                continue;
            }
            rays += SAMPLES.len() as u32;
            options.push(self.candidate(corners, uvs, at, guesses));
        }
        let best = self.choose(&options, prev);
        let fallback = best.is_none();
        let chosen = best.or_else(|| {
            let corners = self.scaled_surface_triangle(at, &units, &dirs, sides)?;
            rays += SAMPLES.len() as u32;
            Some(self.candidate(corners, uvs, at, guesses))
        });
        match chosen {
            None => Placed::hidden(rays),
            Some((corners, max_error, samples, error_fallbacks)) => Placed {
                seen: Seen::Shown,
                corners,
                surface: *at,
                fallback,
                max_error,
                samples,
                error_fallbacks,
                rays,
            },
        }
    }

    /// A placement `corners` with its measured error ([`Frame::measure`]).
    fn candidate(
        &self,
        corners: [DVec3; 3],
        uvs: &[DVec2; 3],
        at: &[SurfacePoint; 3],
        guesses: &[SurfacePoint; 7],
    ) -> Candidate {
        let mut buf = [0.0; 7];
        let (e, fb) = self.measure(&corners, uvs, at, guesses, &mut buf);
        (corners, e, buf, fb)
    }

    /// The P3P placement to take (module docs, "Choice, fallback"): the lowest error, or in a
    /// clip, among those within `max(tolerance, lowest error)`, the nearest to `prev`.
    fn choose(&self, options: &[Candidate], prev: Option<&[DVec3; 3]>) -> Option<Candidate> {
        let mut best: Option<Candidate> = None;
        for o in options {
            if best.as_ref().is_none_or(|b| o.1 < b.1) {
                best = Some(*o);
            }
        }
        if let (Some(prev), Some(b)) = (prev, best) {
            let limit = b.1.max(self.projection().tolerance);
            let dist = |c: &[DVec3; 3]| (0..3).map(|i| (c[i] - prev[i]).length()).sum::<f64>();
            best = options
                .iter()
                .filter(|o| o.1 <= limit)
                .min_by(|x, y| dist(&x.0).total_cmp(&dist(&y.0)))
                .copied()
                .or(best);
        }
        best
    }

    /// The fallback's corners: the surface triangle scaled from E to the slide triangle's size,
    /// then brought nearer to congruent by [`nearest_depths`] (module docs); `None` where that
    /// is degenerate.
    fn scaled_surface_triangle(
        &self,
        at: &[SurfacePoint; 3],
        units: &[DVec3; 3],
        dirs: &[DVec3; 3],
        sides: [f64; 3],
    ) -> Option<[DVec3; 3]> {
        let s2: f64 = sides.iter().map(|s| s * s).sum();
        let q2 = (at[0].point - at[1].point).length_squared()
            + (at[1].point - at[2].point).length_squared()
            + (at[2].point - at[0].point).length_squared();
        let k = (s2 / q2).sqrt();
        if !(k.is_finite() && k > 0.0) {
            return None;
        }
        let depths = nearest_depths(units, sides, dirs.map(|d| d.length() * k));
        let corners = [0, 1, 2].map(|i| self.eye + units[i] * depths[i]);
        corners.iter().all(|p| p.is_finite()).then_some(corners)
    }
}

/// The fallback's depths: from `start` (the scaled surface triangle), Newton steps on the three
/// P3P equations `Q_k(x, y, z) = s_k`, each taken only if it keeps the depths positive and lowers
/// the largest relative residual; at most [`FALLBACK_NEWTON_STEPS`]. Where the equations have a
/// real solution near the start this reaches it; elsewhere it stops at the start or a nearer
/// placement. Corners stay on their rays either way.
fn nearest_depths(units: &[DVec3; 3], sides: [f64; 3], start: [f64; 3]) -> [f64; 3] {
    let s = sides.map(|x| x * x);
    let cos = [
        units[0].dot(units[1]),
        units[1].dot(units[2]),
        units[2].dot(units[0]),
    ];
    // equation k couples depths (k, k+1)
    let residual = |l: &[f64; 3]| -> (DVec3, f64) {
        let mut f = [0.0; 3];
        let mut worst = 0.0f64;
        for k in 0..3 {
            let (p, q) = (l[k], l[(k + 1) % 3]);
            f[k] = p * p - 2.0 * cos[k] * p * q + q * q - s[k];
            worst = worst.max((f[k] / s[k]).abs());
        }
        (DVec3::from_array(f), worst)
    };
    let mut l = start;
    if !l.iter().all(|x| x.is_finite() && *x > 0.0) {
        return start;
    }
    let (mut f, mut worst) = residual(&l);
    for _ in 0..FALLBACK_NEWTON_STEPS {
        if !(worst > 0.0) {
            break;
        }
        // columns: d/dx, d/dy, d/dz of (f_ab, f_bc, f_ca)
        let mut col = [DVec3::ZERO; 3];
        for k in 0..3 {
            let (i, j) = (k, (k + 1) % 3);
            col[i][k] += 2.0 * l[i] - 2.0 * cos[k] * l[j];
            col[j][k] += 2.0 * l[j] - 2.0 * cos[k] * l[i];
        }
        let Some(step) = crate::geom::solve3(col[0], col[1], col[2], -f) else {
            break;
        };
        let next = [l[0] + step.x, l[1] + step.y, l[2] + step.z];
        if !next.iter().all(|x| x.is_finite() && *x > 0.0) {
            break;
        }
        let (nf, nw) = residual(&next);
        if !(nw < worst) {
            break;
        }
        (l, f, worst) = (next, nf, nw);
    }
    l
}

/// Newton steps the fallback takes at most (module docs, "Choice, fallback").
pub const FALLBACK_NEWTON_STEPS: usize = 12;

/// Triangles without a P3P solution are split (a smaller triangle is closer to affine and has
/// the two weak-perspective solutions) while their longest edge is above this many texels.
pub const FALLBACK_EDGE_TEXELS: f64 = 8.0;

/// Bakes one illusion over the frames of a clip (one frame for a still), with the per-triangle
/// detail the property tests check. Settings (tolerance, refinement) come from the first frame.
pub fn bake_illusion_frames(inputs: &[IllusionInput]) -> Vec<IllusionFrame> {
    let Some(first) = inputs.first() else {
        return Vec::new();
    };
    let frames: Vec<Frame> = inputs.iter().map(Frame::new).collect();
    let settings = &first.projection;
    let mut stats = BakeStats {
        method: match first.solver {
            P3pSolver::LambdaTwist => "lambda-twist",
            P3pSolver::Quartic => "quartic",
        },
        ..BakeStats::default()
    };
    // The working triangulation: the first frame's projection mesh.
    let base = super::projection::bake_projection(settings);
    stats.rays += base.stats.rays;
    let verts = starting_vertices(&base, &frames);
    stats.rays += (verts.len() * frames.len() * 2) as u64;
    let mut work = Cloud {
        frames,
        verts,
        texels: settings.texels,
        tolerance: settings.tolerance,
        rays: AtomicU64::new(0),
        limits: RefineLimits::DEFAULT,
    };
    // the projection bake inside reports its own rounds; these are not reported
    let refined = refine(
        &mut work,
        base.triangles,
        settings.refine,
        &Silent,
        &mut stats,
    );
    stats.rays += work.rays.load(Ordering::Relaxed);
    assemble(
        &work.frames,
        &work.verts,
        &refined.triangles,
        &refined.measured,
        stats,
    )
}

impl<'a, 'b> Frame<'a, 'b> {
    fn new(input: &'a IllusionInput<'b>) -> Self {
        Frame {
            input,
            surface: input.projection.surface,
            eye: input.projection.eye,
            light: input.projection.light,
            method: input.projection.intersect,
            scale: input.projection.surface.scale(),
            view: View::new(&input.view),
        }
    }
}

/// The working vertices of the projection mesh `base` (the first frame's): each one's slide UV
/// and its corner in every frame (the base vertex itself in the first, the lamp's ray through
/// its slide point in the others).
fn starting_vertices(base: &BakedMesh, frames: &[Frame]) -> Vec<WorkVertex> {
    base.vertices
        .par_iter()
        .map(|v| WorkVertex {
            uv: v.uv,
            frames: frames
                .iter()
                .enumerate()
                .map(|(f, fr)| {
                    let at = if f == 0 {
                        Some(v.at)
                    } else {
                        fr.lamp_point(v.uv, None)
                    };
                    at.map(|at| fr.corner(at))
                })
                .collect(),
        })
        .collect()
}

/// The cloud's working mesh as the refinement driver sees it: triangles of the slide, each
/// measured by its placement in every frame. Marked: triangles over the tolerance in a frame
/// where shown (longest slide edge above [`RefineLimits::min_edge_texels`]), placed by the
/// fallback in one (above [`FALLBACK_EDGE_TEXELS`]), or partly hidden in one (above
/// [`VISIBILITY_EDGE_TEXELS`]).
struct Cloud<'a, 'b> {
    frames: Vec<Frame<'a, 'b>>,
    verts: Vec<WorkVertex>,
    /// Slide image size in texels.
    texels: DVec2,
    tolerance: f64,
    /// Rays cast placing triangles (from any thread).
    rays: AtomicU64,
    limits: RefineLimits,
}

impl Cloud<'_, '_> {
    fn over(&self, p: &Placed) -> bool {
        p.seen == Seen::Shown && p.max_error > self.tolerance
    }

    /// The midpoint of working edge `(p, q)`: the lamp's ray through its slide midpoint in every
    /// frame, pinned near the surface midpoint of the corners in the first.
    fn midpoint(&self, p: &WorkVertex, q: &WorkVertex) -> WorkVertex {
        let uv = (p.uv + q.uv) * 0.5;
        WorkVertex {
            uv,
            frames: self
                .frames
                .iter()
                .enumerate()
                .map(|(f, fr)| {
                    let guess = match (f, p.frames[f], q.frames[f]) {
                        (0, Some(a), Some(b)) => Some(fr.surface.midpoint(&a.at, &b.at)),
                        _ => None,
                    };
                    fr.lamp_point(uv, guess.as_ref()).map(|at| fr.corner(at))
                })
                .collect(),
        }
    }
}

impl Refinable for Cloud<'_, '_> {
    /// Per frame, the triangle's placement.
    type Measured = Vec<Placed>;

    fn limits(&self) -> &RefineLimits {
        &self.limits
    }

    fn edge_length(&self, a: u32, b: u32) -> f64 {
        ((self.verts[a as usize].uv - self.verts[b as usize].uv) * self.texels).length()
    }

    fn measure(&self, t: [u32; 3], _root: u32, _may_split: bool) -> Vec<Placed> {
        let v = t.map(|i| &self.verts[i as usize]);
        let mut prev: Option<[DVec3; 3]> = None;
        let placed: Vec<Placed> = self
            .frames
            .iter()
            .enumerate()
            .map(|(f, fr)| {
                let p = fr.place(v, f, prev.as_ref(), f > 0);
                if p.seen == Seen::Shown {
                    prev = Some(p.corners);
                }
                p
            })
            .collect();
        let rays: u64 = placed.iter().map(|p| p.rays as u64).sum();
        self.rays.fetch_add(rays, Ordering::Relaxed);
        placed
    }

    fn above_tolerance(&self, placed: &Vec<Placed>) -> bool {
        placed.iter().any(|p| self.over(p))
    }

    fn marked(&self, t: [u32; 3], placed: &Vec<Placed>) -> bool {
        let l = self.longest_edge_length(t);
        (placed.iter().any(|p| self.over(p)) && l > self.limits.min_edge_texels)
            || (placed.iter().any(|p| p.seen == Seen::Shown && p.fallback)
                && l > FALLBACK_EDGE_TEXELS)
            || (placed.iter().any(|p| p.seen == Seen::Partly) && l > VISIBILITY_EDGE_TEXELS)
    }

    fn add_midpoints(
        &mut self,
        edges: &[EdgeKey],
        _triangles: &[[u32; 3]],
        _roots: &[u32],
        stats: &mut BakeStats,
    ) -> Vec<u32> {
        let mids: Vec<WorkVertex> = edges
            .par_iter()
            .map(|e| self.midpoint(&self.verts[e.0 as usize], &self.verts[e.1 as usize]))
            .collect();
        stats.rays += (mids.len() * self.frames.len() * 2) as u64;
        mids.into_iter()
            .map(|m| {
                self.verts.push(m);
                self.verts.len() as u32 - 1
            })
            .collect()
    }
}

/// Writes the cloud: the triangles shown in some frame, three vertices each, collapsed where
/// hidden.
fn assemble(
    frames: &[Frame],
    verts: &[WorkVertex],
    tris: &[[u32; 3]],
    placements: &[Vec<Placed>],
    stats: BakeStats,
) -> Vec<IllusionFrame> {
    let n = frames.len();
    let mut out: Vec<IllusionFrame> = (0..n).map(|_| IllusionFrame::default()).collect();
    let mut samples: Vec<Vec<f64>> = vec![Vec::new(); n];
    let mut frame_stats: Vec<BakeStats> = vec![stats; n];
    for (f, s) in frame_stats.iter_mut().enumerate() {
        s.missed_rays = verts.iter().filter(|v| v.frames[f].is_none()).count() as u64;
    }
    for (t, placed) in tris.iter().zip(placements) {
        let shown: Vec<usize> = (0..n).filter(|&f| placed[f].seen == Seen::Shown).collect();
        let Some(&first) = shown.first() else {
            continue;
        };
        // Winding: counter-clockwise as seen from the eye in the first shown frame.
        let c = &placed[first].corners;
        let face = (c[1] - c[0]).cross(c[2] - c[0]);
        let order: [usize; 3] = if face.dot(frames[first].eye - c[0]) >= 0.0 {
            [0, 1, 2]
        } else {
            [0, 2, 1]
        };
        let uvs = t.map(|i| verts[i as usize].uv);
        for f in 0..n {
            // the nearest shown frame (earlier preferred) stands in for a hidden one
            let src = if placed[f].seen == Seen::Shown {
                f
            } else {
                *shown
                    .iter()
                    .min_by_key(|&&g| (g.abs_diff(f), g > f))
                    .expect("shown somewhere")
            };
            let p = &placed[src];
            let fr = &frames[f];
            let brightness = fr.projection().brightness;
            let corners = if src == f {
                p.corners
            } else {
                [(p.corners[0] + p.corners[1] + p.corners[2]) / 3.0; 3]
            };
            let face = (p.corners[order[1]] - p.corners[order[0]])
                .cross(p.corners[order[2]] - p.corners[order[0]]);
            let normal = face.normalize_or(DVec3::Z);
            let mesh = &mut out[f].mesh;
            let base = mesh.vertices.len() as u32;
            for &k in &order {
                mesh.vertices.push(UvVertex {
                    at: SurfacePoint {
                        point: corners[k],
                        normal,
                        param: SurfaceParam::Flat,
                    },
                    uv: uvs[k],
                });
                mesh.shade
                    .push(shade(brightness, frames[src].light, &p.surface[k]));
            }
            mesh.triangles.push([base, base + 1, base + 2]);
            out[f].surface.push((src == f).then(|| {
                [
                    p.surface[order[0]],
                    p.surface[order[1]],
                    p.surface[order[2]],
                ]
            }));
            out[f].fell_back.push(src == f && p.fallback);
            out[f].error.push(if src == f { p.max_error } else { 0.0 });
            if src == f {
                samples[f].extend_from_slice(&p.samples);
                frame_stats[f].error_fallbacks += p.error_fallbacks as u64;
                frame_stats[f].p3p_fallbacks += p.fallback as u64;
            }
        }
    }
    for (f, o) in out.iter_mut().enumerate() {
        let (max, p99) = summarize(&mut samples[f]);
        let s = &mut frame_stats[f];
        s.error_max = max;
        s.error_p99 = p99;
        s.triangles = o.mesh.triangles.len();
        o.mesh.stats = s.clone();
    }
    out
}
