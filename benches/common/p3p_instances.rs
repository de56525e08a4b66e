//! The P3P benchmark's instance set, shared by `benches/p3p.rs` and `examples/p3p_time.rs`:
//! random triangles with sides 0.1-10, depths 0.1-100, rays within a 120 degree field of view
//! (fixed seed), with their true depths.

// The fixed-seed draws of the tests (`SplitMix64`, `log_range`, `rotation`).
#[path = "../../tests/common/draw.rs"]
mod draw;

use draw::{SplitMix64, log_range, rotation};
use glam::DVec3;
use slidecast::geom::p3p;

pub const N: usize = 10_000;

pub struct Inst {
    pub rays: [DVec3; 3],
    pub sides: [f64; 3],
    pub depths: [f64; 3],
}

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
        let pts = p.map(|q| rot * ((q - cen) * s) + dir * dist);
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
        });
    }
    out
}

pub type Solver = fn(DVec3, DVec3, DVec3, f64, f64, f64) -> p3p::P3pSolutions;
