//! Geometry primitives shared by every bake: rays, boxes, similarity transforms and the slide frame.
//!
//! Everything here is f64 in slidecast's world frame (right-handed, Z up, metres). A [`Ray`] is
//! `origin + t * dir` with a direction that need not be unit length: the projection bakes cast
//! `L + s (P - L)` through slide points `P`, so `s = 1` is the slide plane and `s > 1` lies beyond it.

pub mod p3p;
pub mod poly;
mod slide_frame;

pub use slide_frame::{SlideFrame, SlideFrameError};

use glam::{DMat3, DQuat, DVec2, DVec3};

/// A half line `origin + t * dir`, `t` in some caller-given range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ray {
    /// Where `t = 0` is, in world coordinates (metres).
    pub origin: DVec3,
    /// The step per unit of `t`; not normalised, so `t` is in units of its length.
    pub dir: DVec3,
}

impl Ray {
    /// The ray `origin + t * dir`, taken as given (no normalisation).
    pub fn new(origin: DVec3, dir: DVec3) -> Ray {
        Ray { origin, dir }
    }

    /// The ray from `from` through `to`, parametrised so that `t = 1` is `to`.
    pub fn through(from: DVec3, to: DVec3) -> Ray {
        Ray {
            origin: from,
            dir: to - from,
        }
    }

    /// The point `origin + t * dir`.
    #[inline]
    pub fn at(&self, t: f64) -> DVec3 {
        self.origin + self.dir * t
    }
}

/// An axis-aligned box; `min > max` on some axis means empty.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// Least corner, per axis.
    pub min: DVec3,
    /// Greatest corner, per axis.
    pub max: DVec3,
}

impl Aabb {
    /// The box holding nothing (`min = +inf`, `max = -inf`): the identity of [`Aabb::union`] and
    /// [`Aabb::with_point`].
    pub const EMPTY: Aabb = Aabb {
        min: DVec3::INFINITY,
        max: DVec3::NEG_INFINITY,
    };

    /// The box from `min` to `max`, taken as given (empty if `min > max` on an axis).
    pub fn new(min: DVec3, max: DVec3) -> Aabb {
        Aabb { min, max }
    }

    /// The least box holding every point ([`Aabb::EMPTY`] for none).
    pub fn from_points<'a>(points: impl IntoIterator<Item = &'a DVec3>) -> Aabb {
        points
            .into_iter()
            .fold(Aabb::EMPTY, |b, p| b.with_point(*p))
    }

    /// The least box holding this one and `p`.
    pub fn with_point(self, p: DVec3) -> Aabb {
        Aabb {
            min: self.min.min(p),
            max: self.max.max(p),
        }
    }

    /// The least box holding both boxes.
    pub fn union(self, o: Aabb) -> Aabb {
        Aabb {
            min: self.min.min(o.min),
            max: self.max.max(o.max),
        }
    }

    /// Whether the box holds no point (`min > max` on some axis).
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// Grows the box by `margin` on every side.
    pub fn expanded(self, margin: f64) -> Aabb {
        Aabb {
            min: self.min - DVec3::splat(margin),
            max: self.max + DVec3::splat(margin),
        }
    }

    /// Length of the main diagonal `|max - min|`, 0 for an empty box: the scale that relative
    /// tolerances are taken against.
    pub fn diagonal(&self) -> f64 {
        if self.is_empty() {
            0.0
        } else {
            (self.max - self.min).length()
        }
    }

    /// The midpoint `(min + max) / 2` (meaningless for an empty box).
    pub fn center(&self) -> DVec3 {
        (self.min + self.max) * 0.5
    }

    /// The eight corners; bit 0 of the index picks `max.x`, bit 1 `max.y`, bit 2 `max.z`.
    pub fn corners(&self) -> [DVec3; 8] {
        let (a, b) = (self.min, self.max);
        [
            DVec3::new(a.x, a.y, a.z),
            DVec3::new(b.x, a.y, a.z),
            DVec3::new(a.x, b.y, a.z),
            DVec3::new(b.x, b.y, a.z),
            DVec3::new(a.x, a.y, b.z),
            DVec3::new(b.x, a.y, b.z),
            DVec3::new(a.x, b.y, b.z),
            DVec3::new(b.x, b.y, b.z),
        ]
    }

    /// The parameter interval `[t0, t1]` (clamped to `range`) in which `ray` is inside the box,
    /// by the slab method; `None` when the ray misses it in that range.
    pub fn ray_interval(&self, ray: &Ray, range: (f64, f64)) -> Option<(f64, f64)> {
        let (mut t0, mut t1) = range;
        for axis in 0..3 {
            let (o, d) = (ray.origin[axis], ray.dir[axis]);
            let (lo, hi) = (self.min[axis], self.max[axis]);
            if d == 0.0 {
                if o < lo || o > hi {
                    return None;
                }
                continue;
            }
            let inv = 1.0 / d;
            let (mut a, mut b) = ((lo - o) * inv, (hi - o) * inv);
            if a > b {
                std::mem::swap(&mut a, &mut b);
            }
            t0 = t0.max(a);
            t1 = t1.min(b);
            if t0 > t1 {
                return None;
            }
        }
        Some((t0, t1))
    }
}

/// `x -> rotation * (scale * x) + translation`: the `transform` of a surface (uniform scale, so
/// normals transform by the rotation alone and ray parameters are preserved).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    /// The rotation, applied after the scale.
    pub rotation: DQuat,
    /// The uniform scale factor (positive for a checked scene).
    pub scale: f64,
    /// The translation, applied last (metres).
    pub translation: DVec3,
}

impl Similarity {
    /// The map `x -> x`.
    pub const IDENTITY: Similarity = Similarity {
        rotation: DQuat::IDENTITY,
        scale: 1.0,
        translation: DVec3::ZERO,
    };

    /// Rotation from Euler angles in degrees, applied about X, then Y, then Z (extrinsic), as
    /// Blender's default XYZ Euler mode does.
    pub fn from_euler_degrees(translate: DVec3, rotate_deg: DVec3, scale: f64) -> Similarity {
        let r = rotate_deg * (std::f64::consts::PI / 180.0);
        let rotation =
            DQuat::from_rotation_z(r.z) * DQuat::from_rotation_y(r.y) * DQuat::from_rotation_x(r.x);
        Similarity {
            rotation,
            scale,
            translation: translate,
        }
    }

    /// Whether this is exactly [`Similarity::IDENTITY`] (no rounding slack).
    pub fn is_identity(&self) -> bool {
        *self == Similarity::IDENTITY
    }

    /// The image of a point: `rotation * (scale * p) + translation`.
    #[inline]
    pub fn point(&self, p: DVec3) -> DVec3 {
        self.rotation * (p * self.scale) + self.translation
    }
    /// The image of a direction or difference of points: `rotation * (scale * v)` (no translation).
    #[inline]
    pub fn vector(&self, v: DVec3) -> DVec3 {
        self.rotation * (v * self.scale)
    }
    /// Normals turn with the rotation only (uniform scale keeps angles).
    #[inline]
    pub fn normal(&self, n: DVec3) -> DVec3 {
        self.rotation * n
    }
    /// The point that maps to `p`: `rotation^-1 * (p - translation) / scale`.
    #[inline]
    pub fn inverse_point(&self, p: DVec3) -> DVec3 {
        (self.rotation.inverse() * (p - self.translation)) / self.scale
    }
    /// The direction that maps to `v`: `rotation^-1 * v / scale`.
    #[inline]
    pub fn inverse_vector(&self, v: DVec3) -> DVec3 {
        (self.rotation.inverse() * v) / self.scale
    }
    /// The ray in local coordinates; the parameter `t` means the same point in both frames.
    #[inline]
    pub fn inverse_ray(&self, ray: &Ray) -> Ray {
        Ray {
            origin: self.inverse_point(ray.origin),
            dir: self.inverse_vector(ray.dir),
        }
    }
    /// A box holding the image of `local` (the box of its eight transformed corners; not the
    /// tightest for a rotated box), or `local` itself when empty.
    pub fn bounds(&self, local: Aabb) -> Aabb {
        if local.is_empty() {
            return local;
        }
        Aabb::from_points(
            local
                .corners()
                .iter()
                .map(|c| self.point(*c))
                .collect::<Vec<_>>()
                .iter(),
        )
    }
}

/// An orthonormal basis `(e1, e2, n)` with `n` the given unit normal: `e1` is world X made
/// orthogonal to `n` (world Y when `n` is nearly parallel to X), `e2 = n x e1`.
pub fn basis_around(n: DVec3) -> (DVec3, DVec3) {
    let seed = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let e1 = (seed - n * seed.dot(n)).normalize();
    (e1, n.cross(e1))
}

/// Solves the 3x3 system `[c0 c1 c2] x = rhs` by Cramer's rule; `None` when the matrix is
/// singular relative to the size of its columns.
pub fn solve3(c0: DVec3, c1: DVec3, c2: DVec3, rhs: DVec3) -> Option<DVec3> {
    let m = DMat3::from_cols(c0, c1, c2);
    let det = m.determinant();
    let scale = c0.length() * c1.length() * c2.length();
    if !(det.abs() > SINGULAR_RELATIVE * scale) {
        return None;
    }
    let x = m.inverse() * rhs;
    x.is_finite().then_some(x)
}

/// A 3x3 system whose determinant is below this fraction of the product of its column lengths
/// is treated as singular (the columns are within about 1e-12 rad of being coplanar).
pub const SINGULAR_RELATIVE: f64 = 1e-12;

/// Barycentric coordinates `(1 - s - t, s, t)` of `p` in the 2D triangle `a b c`; `None` for a
/// degenerate triangle.
pub fn barycentric2(p: DVec2, a: DVec2, b: DVec2, c: DVec2) -> Option<DVec3> {
    let (v0, v1, v2) = (b - a, c - a, p - a);
    let den = v0.perp_dot(v1);
    if den.abs() <= f64::EPSILON * v0.length() * v1.length() {
        return None;
    }
    let s = v2.perp_dot(v1) / den;
    let t = v0.perp_dot(v2) / den;
    Some(DVec3::new(1.0 - s - t, s, t))
}
