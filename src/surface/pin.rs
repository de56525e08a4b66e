//! Many pins at once: [`PosedSurface::pin_patch_to_line`] for a list of lines, run as groups of
//! [`LANES`] Newton iterations in step, so the kind evaluates each group's points together
//! ([`LocalSurface::eval_patch_lanes`]: one pass of a graph's expression for the whole group,
//! with `sin` and `cos` by polynomials for all its points). Each lane follows the scalar iteration's steps
//! and stopping rule exactly; only the evaluation may differ from the scalar one, by about a unit
//! in the last place where the kind uses the polynomial `sin` and `cos`.

use glam::{DVec2, DVec3};

use super::{PIN_ACCEPT_FACTOR, PIN_MAX_STEPS, PosedSurface, SurfaceParam};
use crate::geom::SINGULAR_RELATIVE;
use crate::math::expr::LANES;

/// A patch point with its partial derivatives and no normal: what Newton needs
/// ([`super::LocalSurface::eval_patch_lanes`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PatchJet {
    /// Position `S(u, v)`.
    pub point: DVec3,
    /// `dS/du`.
    pub du: DVec3,
    /// `dS/dv`.
    pub dv: DVec3,
}

/// One pin of [`PosedSurface::pin_patches_to_lines`]: the arguments of
/// [`PosedSurface::pin_patch_to_line`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PinRequest {
    /// A point of the line.
    pub origin: DVec3,
    /// The line's direction (any length but zero).
    pub dir: DVec3,
    /// The patch Newton moves on.
    pub patch: u32,
    /// Where on the patch Newton starts.
    pub uv: DVec2,
    /// A point near the answer: `s` starts at its foot on the line.
    pub near: DVec3,
    /// How close to the line the point must come, world units (positive).
    pub tolerance: f64,
}

/// One lane's Newton state, in the surface's local frame.
#[derive(Clone, Copy)]
struct Lane {
    origin: DVec3,
    dir: DVec3,
    tolerance: f64,
    uv: DVec2,
    s: f64,
    /// Still iterating.
    active: bool,
}

impl PosedSurface {
    /// The point [`PosedSurface::pin_patch_to_line`] pins for each request, with its patch parameter: `out[i]` for
    /// `requests[i]` (`None` where Newton fails). Newton runs in the surface's local frame (the
    /// line and the tolerance mapped there once), with the same steps and stopping rule; the
    /// points may differ from the scalar pin's in the last bits. `out` must be as long as
    /// `requests`.
    pub fn pin_patches_to_lines(
        &self,
        requests: &[PinRequest],
        out: &mut [Option<(DVec3, DVec2)>],
    ) {
        assert_eq!(requests.len(), out.len(), "one answer per request");
        for (group, answers) in requests.chunks(LANES).zip(out.chunks_mut(LANES)) {
            let patch = group[0].patch;
            if group.iter().all(|r| r.patch == patch) {
                self.pin_group(group, answers);
            } else {
                for (r, a) in group.iter().zip(answers.iter_mut()) {
                    *a = self
                        .pin_patch_to_line(r.origin, r.dir, (r.patch, r.uv), r.near, r.tolerance)
                        .map(|(_, q)| match q.param {
                            SurfaceParam::Patch { uv, .. } => (q.point, uv),
                            SurfaceParam::Flat => (q.point, r.uv),
                        });
                }
            }
        }
    }

    /// Up to [`LANES`] requests on one patch, in step (see the module docs).
    fn pin_group(&self, group: &[PinRequest], out: &mut [Option<(DVec3, DVec2)>]) {
        let patch = group[0].patch;
        let t = &self.transform;
        let mut lanes = [Lane {
            origin: DVec3::ZERO,
            dir: DVec3::ZERO,
            tolerance: 0.0,
            uv: group[0].uv,
            s: 0.0,
            active: false,
        }; LANES];
        // most lines of a group start at the eye: its image is computed once
        let mut last_origin: Option<(DVec3, DVec3)> = None;
        for (k, r) in group.iter().enumerate() {
            out[k] = None;
            let dd = r.dir.length_squared();
            let ok = dd > 0.0 && r.tolerance > 0.0;
            let origin = match last_origin {
                Some((world, local))
                    if world.to_array().map(f64::to_bits)
                        == r.origin.to_array().map(f64::to_bits) =>
                {
                    local
                }
                _ => {
                    let local = t.inverse_point(r.origin);
                    last_origin = Some((r.origin, local));
                    local
                }
            };
            lanes[k] = Lane {
                origin,
                dir: t.inverse_vector(r.dir),
                tolerance: r.tolerance / t.scale,
                uv: r.uv,
                s: if ok {
                    (r.near - r.origin).dot(r.dir) / dd
                } else {
                    0.0
                },
                active: ok,
            };
        }
        for step in 0..=PIN_MAX_STEPS {
            let points = self.local.eval_patch_lanes(patch, &lanes.map(|l| l.uv));
            let mut any = false;
            for (k, lane) in lanes.iter_mut().enumerate() {
                if !lane.active {
                    continue;
                }
                let Some(p) = points[k] else {
                    lane.active = false;
                    continue;
                };
                let residual = (p.point - (lane.origin + lane.dir * lane.s)).length();
                if step == PIN_MAX_STEPS || residual <= lane.tolerance {
                    let accept = if step == PIN_MAX_STEPS {
                        lane.tolerance * PIN_ACCEPT_FACTOR
                    } else {
                        lane.tolerance
                    };
                    if residual <= accept {
                        out[k] = Some((t.point(p.point), lane.uv));
                    }
                    lane.active = false;
                } else if let Some(d) = newton_step(
                    p.du,
                    p.dv,
                    -lane.dir,
                    (lane.origin + lane.dir * lane.s) - p.point,
                ) {
                    lane.uv += DVec2::new(d.x, d.y);
                    lane.s += d.z;
                    any = true;
                } else {
                    lane.active = false;
                }
            }
            if !any {
                break;
            }
        }
    }
}

/// [`crate::geom::solve3`] by Cramer's rule, its determinant and singularity test shared
/// (the same answers up to rounding, with one square root and one division instead of four
/// and ten).
#[inline(always)]
fn newton_step(c0: DVec3, c1: DVec3, c2: DVec3, rhs: DVec3) -> Option<DVec3> {
    let c12 = c1.cross(c2);
    let det = c0.dot(c12);
    let scale = (c0.length_squared() * c1.length_squared() * c2.length_squared()).sqrt();
    if !(det.abs() > SINGULAR_RELATIVE * scale) {
        return None;
    }
    let inv = 1.0 / det;
    let x = DVec3::new(rhs.dot(c12), c0.dot(rhs.cross(c2)), c0.dot(c1.cross(rhs))) * inv;
    x.is_finite().then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::Similarity;
    use crate::math::expr::Expr;
    use crate::math::rng::SplitMix64;
    use crate::surface::Graph;
    use glam::DQuat;

    /// On a moved, scaled and turned graph, each grouped pin lies on the surface, within the
    /// tolerance of its line, and within a few tolerances of the scalar pin of the same request
    /// (Newton from the same start to the same root); a group mixing patches, failing and
    /// degenerate requests answers each one as the scalar pin does.
    #[test]
    fn grouped_pins_agree_with_the_scalar_pin() {
        let f = Expr::parse(
            "0.5*sin(x + 1.3*t) + 0.2*sin(2*x + 0.9*t) + 0.3*cos(y + 1.1*t)",
            &["x", "y", "t"],
        )
        .unwrap();
        let graph = Graph::new(&f, 0.7, [-9.0, 9.0], [-8.0, 10.0], [16, 16]);
        let transform = Similarity {
            rotation: DQuat::from_rotation_z(0.3) * DQuat::from_rotation_x(0.2),
            scale: 1.7,
            translation: DVec3::new(1.0, -2.0, 0.5),
        };
        let surface = PosedSurface::new("sheet", Box::new(graph), transform);
        let eye = DVec3::new(3.0, -25.0, 15.0);
        let mut rng = SplitMix64::new(5);
        let mut requests = Vec::new();
        for _ in 0..403 {
            let uv = DVec2::new(rng.range(-8.0, 8.0), rng.range(-7.0, 9.0));
            let on = surface.eval_patch(0, uv).unwrap().point;
            let near = on + DVec3::new(rng.range(-0.05, 0.05), rng.range(-0.05, 0.05), 0.1);
            requests.push(PinRequest {
                origin: eye,
                dir: near - eye,
                patch: 0,
                uv: uv + DVec2::new(0.01, -0.02),
                near,
                tolerance: 10f64.powf(rng.range(-9.0, -3.0)),
            });
        }
        // a degenerate line and a tolerance of zero fail, as in the scalar pin
        requests[7].dir = DVec3::ZERO;
        requests[12].tolerance = 0.0;
        let mut out = vec![None; requests.len()];
        surface.pin_patches_to_lines(&requests, &mut out);
        let mut found = 0;
        for (r, got) in requests.iter().zip(&out) {
            let scalar =
                surface.pin_patch_to_line(r.origin, r.dir, (r.patch, r.uv), r.near, r.tolerance);
            match (got, scalar) {
                (Some((p, _)), Some((_, q))) => {
                    found += 1;
                    assert!(
                        (*p - q.point).length() <= 4.0 * r.tolerance + 1e-12,
                        "{p} vs {}",
                        q.point
                    );
                    let foot =
                        r.origin + r.dir * (*p - r.origin).dot(r.dir) / r.dir.length_squared();
                    assert!(
                        (*p - foot).length() <= r.tolerance * 1.000001,
                        "off the line"
                    );
                    let local = surface.transform.inverse_point(*p);
                    let z = f.eval(&[local.x, local.y, 0.7]);
                    assert!(
                        (local.z - z).abs() <= 1e-12,
                        "off the surface by {}",
                        local.z - z
                    );
                }
                (None, None) => {}
                (a, b) => panic!("grouped {a:?}, scalar {b:?}"),
            }
        }
        assert!(out[7].is_none() && out[12].is_none());
        assert!(found >= 400, "only {found} pinned");
    }
}
