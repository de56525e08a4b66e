//! The P3P benchmark's instance set, shared by `benches/p3p.rs` and `examples/p3p_time.rs`:
//! random triangles with sides 0.1-10, depths 0.1-100, rays within a 120 degree field of view
//! (fixed seed), with their true depths.

use glam::{DQuat, DVec3};
use slidecast::geom::p3p;

pub const N: usize = 10_000;

pub struct Rng(u64);
impl Rng {
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    pub fn f(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.f()
    }
    pub fn log_range(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.f()).exp()
    }
}

pub struct Inst {
    pub rays: [DVec3; 3],
    pub sides: [f64; 3],
    pub depths: [f64; 3],
}

pub fn instances() -> Vec<Inst> {
    let mut rng = Rng(0xBE4C_0001);
    let cos_max = 60f64.to_radians().cos();
    let mut out = Vec::with_capacity(N);
    while out.len() < N {
        let p = [
            DVec3::new(rng.f(), rng.f(), 0.0),
            DVec3::new(rng.f(), rng.f(), 0.0),
            DVec3::new(rng.f(), rng.f(), 0.0),
        ];
        let l = [
            (p[0] - p[1]).length(),
            (p[1] - p[2]).length(),
            (p[2] - p[0]).length(),
        ];
        let s = rng.log_range(0.1, 10.0) / l[0].max(l[1]).max(l[2]);
        if l[0].min(l[1]).min(l[2]) * s < 0.1 {
            continue;
        }
        let cen = (p[0] + p[1] + p[2]) / 3.0;
        let (u1, u2, u3) = (rng.f(), rng.f(), rng.f());
        let t = core::f64::consts::TAU;
        let rot = DQuat::from_xyzw(
            (1.0 - u1).sqrt() * (t * u2).sin(),
            (1.0 - u1).sqrt() * (t * u2).cos(),
            u1.sqrt() * (t * u3).sin(),
            u1.sqrt() * (t * u3).cos(),
        )
        .normalize();
        let ct = rng.range(cos_max, 1.0);
        let ph = rng.range(0.0, t);
        let dir = DVec3::new(
            (1.0 - ct * ct).sqrt() * ph.cos(),
            (1.0 - ct * ct).sqrt() * ph.sin(),
            ct,
        );
        let dist = rng.log_range(0.1, 100.0);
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
