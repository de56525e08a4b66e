//! A bounding volume hierarchy over a [`TriangleMesh`] for first-hit and shadow ray casts, in
//! `f64` throughout.
//!
//! A ray is `r(t) = origin + t * dir` (`dir` need not be unit; `t` is measured in multiples of
//! `dir`). [`MeshBvh::cast_ray`] returns the hit with the smallest `t` in the open interval
//! `(t_min, t_max)`; ties in `t` (a ray through a shared edge or vertex) go to the lowest triangle
//! index, so the answer equals [`cast_ray_brute_force`]'s exactly. [`MeshBvh::occluded`] answers
//! "is there any hit" for shadow rays and stops at the first one.
//!
//! # Triangle test: watertight
//! Triangles are tested with the watertight test of Woop, Benthin and Wald ("Watertight
//! Ray/Triangle Intersection", JCGT 2(1), 2013). The ray is made the `+z` axis of a sheared
//! frame: with `kz` the axis of `dir`'s largest component (and `kx`, `ky` the other two, swapped
//! when `dir[kz] < 0` to keep the winding), a vertex `P` relative to the origin maps to
//! `P' = (P_kx - S_x P_kz, P_ky - S_y P_kz, S_z P_kz)`, `S = (d_kx/d_kz, d_ky/d_kz, 1/d_kz)`. The
//! 2-D edge functions
//! `U = C'_x B'_y - C'_y B'_x`, `V = A'_x C'_y - A'_y C'_x`, `W = B'_x A'_y - B'_y A'_x`
//! are the signed areas the ray's axis makes with each edge. The ray hits when they do not have
//! mixed signs (zero counts as inside) and `det = U + V + W != 0`; then
//! `t = (U A'_z + V B'_z + W C'_z) / det`, and `(u, v) = (V, W) / det` are the barycentric weights
//! of `B` and `C` (the point is `(1 - u - v) A + u B + v C`).
//! Each edge function depends only on the edge's two (transformed) vertices, and evaluating it
//! for the edge reversed gives exactly the negated value in floating point, so two triangles that
//! share an edge (with bit-identical shared vertices, as in an indexed mesh) can never both
//! reject a ray through it: rays through edges and vertices of a closed mesh do not slip through.
//!
//! # Box test: conservative
//! Node boxes are tested with the slab test; following Ize ("Robust BVH Ray Traversal", JCGT
//! 2(2), 2013) the computed exit distance, and the upper end of the searched interval, are moved
//! up by the relative amount [`BOX_SLACK`] `= 2 gamma_3`, which covers the rounding of
//! `(bound - origin) * (1 / dir)`: a box is never missed by a ray that touches it within the
//! interval. For a zero
//! `dir` component the slab distances would be `0 * inf = NaN` when the origin lies on the slab's
//! plane, so such rays (rare; dispatched once per ray to a separate instance of the traversal)
//! test that slab by containment, `lo <= o <= hi`, boundary included.
//!
//! # Build: binned SAH
//! Top-down, splitting each node at the best boundary between [`SAH_BINS`] centroid bins along
//! the longest axis of its centroids' box, by the surface area heuristic (cost
//! `C_trav + (A_L N_L + A_R N_R) / A`, `A` box areas, `N` triangle counts, in units of one
//! triangle test). A node becomes a leaf when splitting does not pay and it holds at most
//! [`MAX_LEAF_SIZE`] triangles. Below depth [`SAH_MAX_DEPTH`] the split is the object median
//! instead, which bounds the tree depth (and the traversal stack) for any input. Nodes are stored
//! flattened depth-first: an interior node's first child follows it, its `offset` names the
//! second. Traversal is iterative, visiting the nearer child first and skipping any node that
//! starts beyond the closest hit so far.
//!
//! # Why not the `bvh` crate
//! `bvh` 0.13 works in f64 (it is generic over nalgebra scalars), but its ray queries return
//! every shape whose box the ray touches, with no closest-hit pruning, and it keeps one triangle
//! per leaf. On the benchmark meshes this BVH cast first-hit rays 1.5-6 times faster (most on
//! overlapping geometry) and built 10-20% faster (benches/bvh.rs; figures in the README).
//!
//! # Layout
//! This file holds the tree, its queries and the reference brute force; `ray` the per-ray
//! constants with the triangle and box tests, `build` the binned SAH build.

use glam::DVec3;

use crate::surface::mesh_io::TriangleMesh;
use ray::Ray;

mod build;
mod ray;
#[cfg(test)]
mod tests;

/// Number of centroid bins (along the longest axis) in the SAH build.
pub const SAH_BINS: usize = 16;
/// Largest number of triangles in a leaf (a larger node is always split).
pub const MAX_LEAF_SIZE: usize = 8;
/// Cost of one node traversal step relative to one triangle test, in the SAH.
pub const SAH_TRAVERSAL_COST: f64 = 1.0;
/// Depth from which the build splits at the object median instead of by the SAH; the tree is
/// then at most `SAH_MAX_DEPTH + 32` levels deep.
pub const SAH_MAX_DEPTH: usize = 48;
/// Traversal stack capacity: more than the deepest tree the build can make.
const STACK_SIZE: usize = SAH_MAX_DEPTH + 40;

/// `gamma_3 = 3 eps / (1 - 3 eps)` with `eps = 2^-53`: the relative rounding bound of three
/// floating-point operations (Pharr, Jakob & Humphreys, PBRT 3rd ed., §3.9).
const GAMMA_3: f64 = 3.0 * (f64::EPSILON * 0.5) / (1.0 - 3.0 * (f64::EPSILON * 0.5));
/// Relative amount (dimensionless) by which a box's computed exit distance and the upper end of
/// the searched interval are moved up, so that rounding never makes a ray miss a box it touches
/// (Ize 2013: the slab distances carry a relative error of at most `gamma_3`).
pub const BOX_SLACK: f64 = 2.0 * GAMMA_3;

/// `t` moved up by the relative amount [`BOX_SLACK`], for either sign (infinities stay).
#[inline(always)]
fn slack_up(t: f64) -> f64 {
    if t >= 0.0 {
        t * (1.0 + BOX_SLACK)
    } else {
        t * (1.0 - BOX_SLACK)
    }
}

/// A ray's first hit on the mesh.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvhHit {
    /// Ray parameter of the hit: the point is `origin + t * dir`.
    pub t: f64,
    /// Index of the triangle in the mesh's `triangles`.
    pub triangle: u32,
    /// Barycentric weight of the triangle's second corner `B`.
    pub u: f64,
    /// Barycentric weight of the triangle's third corner `C`; the hit point is
    /// `(1 - u - v) A + u B + v C`.
    pub v: f64,
}

/// One flattened node: 56 bytes.
#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    /// Leaf: index of its first triangle in `tris`; interior: index of its second child (the
    /// first child is the next node).
    offset: u32,
    /// Leaf: number of triangles (> 0); interior: 0.
    count: u32,
}

/// A BVH over one mesh's triangles (see the module docs). It holds a copy of the triangles'
/// corners in leaf order, so it does not borrow the mesh.
#[derive(Debug, Clone)]
pub struct MeshBvh {
    nodes: Vec<Node>,
    /// Corners of the triangles, in leaf order.
    tris: Vec<[DVec3; 3]>,
    /// Index in the mesh's `triangles` of each entry of `tris`.
    ids: Vec<u32>,
    skipped: usize,
}

impl MeshBvh {
    /// Number of mesh triangles left out of the BVH (out-of-range indices, non-finite corners).
    pub fn skipped_triangles(&self) -> usize {
        self.skipped
    }

    /// Number of triangles in the BVH.
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Number of nodes (interior and leaves).
    pub fn node_count(&self) -> usize {
        self.nodes.len()
    }

    /// Number of levels below the root (0 for a single leaf or an empty BVH); at most
    /// `SAH_MAX_DEPTH + 32`.
    pub fn depth(&self) -> usize {
        let mut deepest = 0;
        let mut stack = vec![(0usize, 0usize)];
        while let Some((i, d)) = stack.pop() {
            let Some(n) = self.nodes.get(i) else { break };
            deepest = deepest.max(d);
            if n.count == 0 {
                stack.push((i + 1, d + 1));
                stack.push((n.offset as usize, d + 1));
            }
        }
        deepest
    }

    /// Axis-aligned bounds `(min, max)` of all triangles; `(0, 0)` for an empty BVH.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        match self.nodes.first() {
            Some(n) => (DVec3::from_array(n.lo), DVec3::from_array(n.hi)),
            None => (DVec3::ZERO, DVec3::ZERO),
        }
    }

    /// First hit with `t` in the open interval `(t_min, t_max)` of `origin + t * dir` (`dir`
    /// need not be unit). Returns `t`, the triangle index and the barycentric `(u, v)` of the hit
    /// (point `= (1 - u - v) A + u B + v C`). `None` for a miss, and for a non-finite origin or
    /// direction, a zero direction, or an empty interval.
    pub fn cast_ray(&self, origin: DVec3, dir: DVec3, t_min: f64, t_max: f64) -> Option<BvhHit> {
        let ray = Ray::new(origin, dir)?;
        if self.nodes.is_empty() || !valid_interval(t_min, t_max) {
            return None;
        }
        if ray.any_zero {
            self.cast::<true>(&ray, t_min, t_max)
        } else {
            self.cast::<false>(&ray, t_min, t_max)
        }
    }

    fn cast<const PAR: bool>(&self, ray: &Ray, t_min: f64, t_max: f64) -> Option<BvhHit> {
        let mut best_t = t_max;
        let mut best: Option<(usize, f64, f64)> = None;
        let mut best_id: Option<u32> = None;
        let mut stack = [(0u32, 0.0f64); STACK_SIZE];
        let mut sp = 0;
        let root = ray.hits_box::<PAR>(&self.nodes[0], t_min, slack_up(t_max))?;
        let mut current = (0u32, root);
        loop {
            let (ni, entry) = current;
            if entry <= slack_up(best_t) {
                let node = &self.nodes[ni as usize];
                if node.count > 0 {
                    let first = node.offset as usize;
                    for k in first..first + node.count as usize {
                        if let Some((t, u, v)) = ray.triangle(&self.tris[k]) {
                            let id = self.ids[k];
                            if better(t, id, t_min, best_t, best_id) {
                                best_t = t;
                                best_id = Some(id);
                                best = Some((k, u, v));
                            }
                        }
                    }
                } else {
                    let limit = slack_up(best_t);
                    let (l, r) = (ni + 1, node.offset);
                    let hl = ray.hits_box::<PAR>(&self.nodes[l as usize], t_min, limit);
                    let hr = ray.hits_box::<PAR>(&self.nodes[r as usize], t_min, limit);
                    match (hl, hr) {
                        (Some(tl), Some(tr)) => {
                            let (near, far) = if tl <= tr {
                                ((l, tl), (r, tr))
                            } else {
                                ((r, tr), (l, tl))
                            };
                            stack[sp] = far;
                            sp += 1;
                            current = near;
                            continue;
                        }
                        (Some(tl), None) => {
                            current = (l, tl);
                            continue;
                        }
                        (None, Some(tr)) => {
                            current = (r, tr);
                            continue;
                        }
                        (None, None) => {}
                    }
                }
            }
            if sp == 0 {
                break;
            }
            sp -= 1;
            current = stack[sp];
        }
        best.map(|(k, u, v)| BvhHit {
            t: best_t,
            triangle: self.ids[k],
            u,
            v,
        })
    }

    /// Whether any triangle is hit with `t` in `(t_min, t_max)`: the shadow-ray query, which
    /// stops at the first hit found. Same `None`-cases as [`MeshBvh::cast_ray`] answer `false`.
    pub fn occluded(&self, origin: DVec3, dir: DVec3, t_min: f64, t_max: f64) -> bool {
        let Some(ray) = Ray::new(origin, dir) else {
            return false;
        };
        if self.nodes.is_empty() || !valid_interval(t_min, t_max) {
            return false;
        }
        if ray.any_zero {
            self.any_hit::<true>(&ray, t_min, t_max)
        } else {
            self.any_hit::<false>(&ray, t_min, t_max)
        }
    }

    fn any_hit<const PAR: bool>(&self, ray: &Ray, t_min: f64, t_max: f64) -> bool {
        let limit = slack_up(t_max);
        let mut stack = [0u32; STACK_SIZE];
        let mut sp = 1;
        while sp > 0 {
            sp -= 1;
            let ni = stack[sp];
            let node = &self.nodes[ni as usize];
            if ray.hits_box::<PAR>(node, t_min, limit).is_none() {
                continue;
            }
            if node.count > 0 {
                let first = node.offset as usize;
                for tri in &self.tris[first..first + node.count as usize] {
                    if let Some((t, _, _)) = ray.triangle(tri) {
                        if t > t_min && t < t_max {
                            return true;
                        }
                    }
                }
            } else {
                stack[sp] = node.offset;
                stack[sp + 1] = ni + 1;
                sp += 2;
            }
        }
        false
    }
}

/// Rays per packet of [`MeshBvh::occluded_packet`].
pub const PACKET: usize = 8;

impl MeshBvh {
    /// [`MeshBvh::occluded`] for up to [`PACKET`] rays at once (`rays[i]`: origin, direction,
    /// `t_min`, `t_max`; answer in `out[i]`): one walk of the tree for the packet, each node
    /// tested for the rays still active there, a ray dropped once it is blocked. Each answer is
    /// the one [`MeshBvh::occluded`] gives: a ray takes part in a node exactly when its own box
    /// test passes there, and accepts the same hits. Rays with a zero direction component are
    /// answered one by one.
    pub fn occluded_packet(&self, rays: &[(DVec3, DVec3, f64, f64)], out: &mut [bool]) {
        assert!(rays.len() <= PACKET && out.len() == rays.len());
        let mut packed: [Option<Ray>; PACKET] = Default::default();
        let mut range = [(0.0, 0.0); PACKET];
        let mut active = 0u32;
        for (i, &(o, d, t_min, t_max)) in rays.iter().enumerate() {
            out[i] = false;
            let Some(ray) = Ray::new(o, d) else { continue };
            if self.nodes.is_empty() || !valid_interval(t_min, t_max) {
                continue;
            }
            if ray.any_zero {
                out[i] = self.any_hit::<true>(&ray, t_min, t_max);
                continue;
            }
            packed[i] = Some(ray);
            range[i] = (t_min, slack_up(t_max));
            active |= 1 << i;
        }
        let mut stack = [(0u32, 0u32); STACK_SIZE];
        let (mut sp, mut blocked) = (0, 0u32);
        if active != 0 {
            stack[0] = (0, active);
            sp = 1;
        }
        while sp > 0 {
            sp -= 1;
            let (ni, mask) = stack[sp];
            let node = &self.nodes[ni as usize];
            let mut here = 0u32;
            let mut m = mask & !blocked;
            while m != 0 {
                let i = m.trailing_zeros() as usize;
                m &= m - 1;
                let ray = packed[i].as_ref().expect("packed ray");
                if ray
                    .hits_box::<false>(node, range[i].0, range[i].1)
                    .is_some()
                {
                    here |= 1 << i;
                }
            }
            if here == 0 {
                continue;
            }
            if node.count > 0 {
                let first = node.offset as usize;
                for tri in &self.tris[first..first + node.count as usize] {
                    let mut m = here & !blocked;
                    while m != 0 {
                        let i = m.trailing_zeros() as usize;
                        m &= m - 1;
                        let t_max = rays[i].3;
                        let ray = packed[i].as_ref().expect("packed ray");
                        if let Some((t, _, _)) = ray.triangle(tri) {
                            if t > rays[i].2 && t < t_max {
                                blocked |= 1 << i;
                            }
                        }
                    }
                }
                if blocked == active {
                    break;
                }
            } else {
                stack[sp] = (node.offset, here);
                stack[sp + 1] = (ni + 1, here);
                sp += 2;
            }
        }
        for (i, o) in out.iter_mut().enumerate() {
            *o |= blocked & (1 << i) != 0;
        }
    }
}

/// Whether `(t, id)` beats the best hit so far (`t` smaller; equal `t`: smaller index).
#[inline(always)]
fn better(t: f64, id: u32, t_min: f64, best_t: f64, best_id: Option<u32>) -> bool {
    t > t_min && (t < best_t || (t == best_t && best_id.is_some_and(|b| id < b)))
}

/// Whether the ray arguments describe a non-empty search.
fn valid_interval(t_min: f64, t_max: f64) -> bool {
    t_min < t_max
}

/// Reference first hit: tests every triangle of `mesh` with the same watertight test and tie
/// rule as [`MeshBvh::cast_ray`], so the answers agree exactly. Linear in the triangle count:
/// for tests and small meshes. Triangles with out-of-range indices are skipped.
pub fn cast_ray_brute_force(
    mesh: &TriangleMesh,
    origin: DVec3,
    dir: DVec3,
    t_min: f64,
    t_max: f64,
) -> Option<BvhHit> {
    let ray = Ray::new(origin, dir)?;
    if !valid_interval(t_min, t_max) {
        return None;
    }
    let mut best: Option<BvhHit> = None;
    let mut best_t = t_max;
    for i in 0..mesh.triangles.len() {
        let Some(tri) = mesh.triangle_corners(i) else {
            continue;
        };
        if let Some((t, u, v)) = ray.triangle(&tri) {
            let id = i as u32;
            if better(t, id, t_min, best_t, best.map(|h| h.triangle)) {
                best_t = t;
                best = Some(BvhHit {
                    t,
                    triangle: id,
                    u,
                    v,
                });
            }
        }
    }
    best
}
