//! The bakes: geometry at one instant in, textured triangles (f64, Z up) with their measured
//! error out.
//!
//! - [`projection`]: the projector's picture on a surface, by the slide method (rays from the
//!   lamp through a refined slide grid) or the surface method (the surface's triangles projected
//!   into the slide and clipped exactly), with shadows.
//! - [`reflection`]: a planar picture seen from the eye in a curved mirror (the thesis's texture
//!   reflection), clipped exactly against the picture and where the reflection is real.
//! - [`refine`]: the refinement driver every bake runs ([`refine::Refinable`],
//!   [`refine::RefineLimits`]) and its conforming longest-edge bisection.
//! - [`error`]: the texture error in texels that drives refinement and is reported.
//! - [`illusion`]: the illusion cloud, congruent copies of the slide triangles on the eye's rays
//!   (perspective-three-point per triangle), visible from the eye only.
//! - [`texture`]: the projections onto a surface baked into its own UV texture, per texel.
//! - [`clip`]: exact clipping of triangles against the slide rectangle and the slide plane.

pub mod clip;
pub mod error;
pub mod illusion;
pub mod projection;
pub mod refine;
pub mod reflection;
pub mod texture;

use glam::DVec3;

use crate::surface::SurfacePoint;
pub use error::UvVertex;

/// A baked, textured mesh at one instant.
#[derive(Clone, Debug, Default)]
pub struct BakedMesh {
    /// Vertices on the true surface with their exact UVs (glTF convention, origin top-left).
    pub vertices: Vec<UvVertex>,
    /// Shading `g` per vertex, 0..1.
    pub shade: Vec<f64>,
    /// Counter-clockwise as seen from the side the normals face.
    pub triangles: Vec<[u32; 3]>,
    /// What the bake did and its measured texture error.
    pub stats: BakeStats,
}

/// What a bake did and how accurate it is.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BakeStats {
    /// `slide` or `surface` (projections), `reflection`.
    pub method: &'static str,
    /// Number of triangles in the result.
    pub triangles: usize,
    /// Largest measured texture error, texels.
    pub error_max: f64,
    /// 99th percentile of the sample errors, texels.
    pub error_p99: f64,
    /// Rays cast from the lamp (slide grid, refinement, border search, shadow rays).
    pub rays: u64,
    /// Slide-grid rays that missed the surface (the slide triangles around them are dropped).
    pub missed_rays: u64,
    /// Refinement rounds run.
    pub rounds: u32,
    /// Triangles still above the tolerance when refinement stopped (size or budget limit).
    pub unconverged: usize,
    /// Error samples whose true surface point needed a fallback.
    pub error_fallbacks: u64,
    /// Edges where the picture breaks (shadow border, silhouette, miss) and was split exactly.
    pub border_edges: usize,
    /// Frames in which it was proven that the lamp's rays meet the surface at most once, so no
    /// shadow rays were traced and no break searched between rays that surely hit
    /// ([`crate::surface::single_hit`]).
    pub single_hit_frames: usize,
    /// Illusion triangles (summed over a clip's frames) placed by the fallback because P3P had
    /// no solution (see [`illusion`]).
    pub p3p_fallbacks: u64,
    /// Set when refinement stopped because reaching the tolerance would need more memory than
    /// the budget ([`refine::OverBudget`]); the run refuses such a bake as bad input.
    pub over_budget: Option<refine::OverBudget>,
}

impl BakeStats {
    /// Stats over a clip: the worst frame's error, the sums of the counts. The slide method's
    /// frames share one refinement, whose ray count each frame already holds in full; the
    /// surface method's frames are baked one by one, so their rays add up.
    pub fn over_clip(frames: &[BakedMesh]) -> BakeStats {
        let mut s = frames[0].stats.clone();
        let independent = matches!(s.method, "surface" | "reflection");
        for f in &frames[1..] {
            if independent {
                s.rays += f.stats.rays;
                s.single_hit_frames += f.stats.single_hit_frames;
                s.rounds = s.rounds.max(f.stats.rounds);
            }
            s.error_max = s.error_max.max(f.stats.error_max);
            s.error_p99 = s.error_p99.max(f.stats.error_p99);
            s.triangles = s.triangles.max(f.stats.triangles);
            s.unconverged = s.unconverged.max(f.stats.unconverged);
            s.missed_rays += f.stats.missed_rays;
            s.error_fallbacks += f.stats.error_fallbacks;
            s.p3p_fallbacks += f.stats.p3p_fallbacks;
            s.over_budget = s.over_budget.or(f.stats.over_budget);
        }
        s
    }

    /// Why refinement left triangles above the tolerance, when it did: the limit it stopped at
    /// ([`refine::RefineLimits::DEFAULT`]: its rounds, its working triangles, or the smallest
    /// edge it splits). `None` when every triangle converged.
    pub fn stop_reason(&self) -> Option<String> {
        if self.unconverged == 0 {
            return None;
        }
        let l = refine::RefineLimits::DEFAULT;
        Some(if self.rounds >= l.max_rounds {
            format!("refinement stopped at its limit of {} rounds", l.max_rounds)
        } else if self.triangles >= l.max_triangles {
            format!(
                "refinement stopped at its limit of {} working triangles",
                l.max_triangles
            )
        } else {
            format!(
                "refinement does not split edges shorter than {} texels",
                l.min_edge_texels
            )
        })
    }
}

/// `g = brightness + |l . n| (1 - brightness)`, the thesis's shading, with `l` the unit
/// direction to the lamp.
pub fn shade(brightness: f64, light: DVec3, at: &SurfacePoint) -> f64 {
    let l = (light - at.point).normalize_or_zero();
    (brightness + l.dot(at.normal).abs() * (1.0 - brightness)).clamp(0.0, 1.0)
}
