//! The P3P benchmark's two instance sets, shared by `benches/p3p.rs` and `examples/p3p_time.rs`,
//! each [`N`] instances from a fixed seed with their true depths:
//!
//! * [`instances`] (ours): random triangles with sides 0.1-10, depths 0.1-100, rays within a
//!   120 degree field of view, unit rays.
//! * [`ding_instances`] (Ding et al. 2023's distribution, as their benchmark `yaqding/P3P`
//!   `p3p_generator.h` draws it): a uniform random rotation and a unit translation (a normalised
//!   Gaussian vector) as the camera pose, and three image points uniform in `[-1, 1]²` at
//!   depths `z` uniform in `[0.1, 100]` along the optical axis. The rays are the camera-frame
//!   points `z (u, v, 1)` themselves (not unit: the solvers normalise them, as that benchmark
//!   passes them), the sides are measured between the world-frame points.
//!
//! Every instance also carries world-frame points (a pose solver's input), so the sets can be
//! exported for a peer solver (`p3p_time export`, [`write_f64`]).

// shared by the bench and the example, each using part of it
#![allow(dead_code)]

// The fixed-seed draws of the tests (`SplitMix64`, `log_range`, `rotation`).
#[path = "../../tests/common/draw.rs"]
mod draw;

use draw::{SplitMix64, log_range, rotation};
use glam::DVec3;
use slidecast::geom::p3p;

pub const N: usize = 10_000;

/// One instance: the rays as passed to the solvers, the sides `|AB|, |BC|, |CA|`, the true
/// depths along the normalised rays, and the triangle's vertices in a world frame.
pub struct Inst {
    pub rays: [DVec3; 3],
    pub sides: [f64; 3],
    pub depths: [f64; 3],
    pub points: [DVec3; 3],
}

/// Our set: sides 0.1-10, depths 0.1-100, 120 degree field of view (the stress test's
/// arbitrary-shape family).
pub fn instances() -> Vec<Inst> {
    let mut rng = SplitMix64::new(0xBE4C_0001);
    let cos_max = 60f64.to_radians().cos();
    let mut out = Vec::with_capacity(N);
    while out.len() < N {
        let p = [
            DVec3::new(rng.unit(), rng.unit(), 0.0),
            DVec3::new(rng.unit(), rng.unit(), 0.0),
            DVec3::new(rng.unit(), rng.unit(), 0.0),
        ];
        let l = [
            (p[0] - p[1]).length(),
            (p[1] - p[2]).length(),
            (p[2] - p[0]).length(),
        ];
        let s = log_range(&mut rng, 0.1, 10.0) / l[0].max(l[1]).max(l[2]);
        if l[0].min(l[1]).min(l[2]) * s < 0.1 {
            continue;
        }
        let cen = (p[0] + p[1] + p[2]) / 3.0;
        let rot = rotation(&mut rng);
        let ct = rng.range(cos_max, 1.0);
        let ph = rng.range(0.0, core::f64::consts::TAU);
        let dir = DVec3::new(
            (1.0 - ct * ct).sqrt() * ph.cos(),
            (1.0 - ct * ct).sqrt() * ph.sin(),
            ct,
        );
        let dist = log_range(&mut rng, 0.1, 100.0);
        let world = p.map(|q| (q - cen) * s);
        let pts = world.map(|q| rot * q + dir * dist);
        let d = pts.map(|q| q.length());
        if !(0..3).all(|i| d[i] >= 0.1 && d[i] <= 100.0 && pts[i].z / d[i] >= cos_max) {
            continue;
        }
        out.push(Inst {
            rays: [pts[0] / d[0], pts[1] / d[1], pts[2] / d[2]],
            sides: [
                (pts[0] - pts[1]).length(),
                (pts[1] - pts[2]).length(),
                (pts[2] - pts[0]).length(),
            ],
            depths: d,
            points: world,
        });
    }
    out
}

/// Ding et al.'s distribution (see the module docs), from our own generator and seed.
pub fn ding_instances() -> Vec<Inst> {
    let mut rng = SplitMix64::new(0xD14C_0001);
    let mut out = Vec::with_capacity(N);
    while out.len() < N {
        let rot = rotation(&mut rng); // world -> camera
        // a Gaussian vector (Box-Muller), normalised: a uniform unit translation
        let mut gauss = || {
            let (u1, u2) = (1.0 - rng.unit(), rng.unit());
            (-2.0 * u1.ln()).sqrt() * (core::f64::consts::TAU * u2).cos()
        };
        let t = DVec3::new(gauss(), gauss(), gauss()).normalize();
        let cam: [DVec3; 3] = core::array::from_fn(|_| {
            let (u, v) = (rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            rng.range(0.1, 100.0) * DVec3::new(u, v, 1.0)
        });
        let inv = rot.inverse();
        let world = cam.map(|q| inv * (q - t));
        if cam[0] == cam[1] || cam[1] == cam[2] || cam[2] == cam[0] {
            continue; // coincident points: degenerate, as that generator rejects them
        }
        out.push(Inst {
            rays: cam,
            sides: [
                (world[0] - world[1]).length(),
                (world[1] - world[2]).length(),
                (world[2] - world[0]).length(),
            ],
            depths: cam.map(|q| q.length()),
            points: world,
        });
    }
    out
}

/// The instance set named `name` (`ours` or `ding`).
pub fn by_name(name: &str) -> Option<Vec<Inst>> {
    match name {
        "ours" => Some(instances()),
        "ding" => Some(ding_instances()),
        _ => None,
    }
}

/// Writes `set` as little-endian `f64`, 24 per instance: the rays (3 x 3), the world points
/// (3 x 3), the sides (3), the true depths (3). For a peer solver's benchmark to read.
pub fn write_f64(set: &[Inst], path: &std::path::Path) -> std::io::Result<()> {
    let mut bytes = Vec::with_capacity(set.len() * 24 * 8);
    for i in set {
        let vals = i
            .rays
            .iter()
            .chain(&i.points)
            .flat_map(|v| v.to_array())
            .chain(i.sides)
            .chain(i.depths);
        for v in vals {
            bytes.extend_from_slice(&v.to_le_bytes());
        }
    }
    std::fs::write(path, bytes)
}

/// `true` when some solution matches the true depths to 1e-6 relative, per depth.
pub fn found(i: &Inst, sols: &p3p::P3pSolutions) -> bool {
    sols.iter().any(|d| {
        let e = [d.x, d.y, d.z];
        (0..3).all(|j| ((e[j] - i.depths[j]) / i.depths[j]).abs() <= 1e-6)
    })
}

pub type Solver = fn(DVec3, DVec3, DVec3, f64, f64, f64) -> p3p::P3pSolutions;
