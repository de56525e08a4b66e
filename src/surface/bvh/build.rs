//! The binned SAH build of [`MeshBvh`] (the module docs of [`super`] give the method): the
//! triangles' boxes, the recursive top-down split, and the flattened depth-first node order.

use glam::DVec3;

use super::{MAX_LEAF_SIZE, MeshBvh, Node, SAH_BINS, SAH_MAX_DEPTH, SAH_TRAVERSAL_COST};
use crate::surface::mesh_io::TriangleMesh;

/// A triangle during the build.
#[derive(Clone, Copy)]
struct Prim {
    lo: DVec3,
    hi: DVec3,
    /// The centre of the box (stored: recomputing it was measured ~10% slower).
    c: DVec3,
    index: u32,
}

#[derive(Clone, Copy)]
struct Aabb {
    lo: DVec3,
    hi: DVec3,
}

impl Aabb {
    const EMPTY: Aabb = Aabb {
        lo: DVec3::INFINITY,
        hi: DVec3::NEG_INFINITY,
    };
    /// Grows the box to hold `[lo, hi]` (finite, or the empty box's infinities).
    #[inline(always)]
    fn grow(&mut self, lo: DVec3, hi: DVec3) {
        // Plain comparisons: no NaN can occur, and they compile to single min/max instructions.
        let min = |a: f64, b: f64| if a < b { a } else { b };
        let max = |a: f64, b: f64| if a > b { a } else { b };
        self.lo = DVec3::new(
            min(self.lo.x, lo.x),
            min(self.lo.y, lo.y),
            min(self.lo.z, lo.z),
        );
        self.hi = DVec3::new(
            max(self.hi.x, hi.x),
            max(self.hi.y, hi.y),
            max(self.hi.z, hi.z),
        );
    }
    /// Half the surface area (the SAH only needs ratios); 0 for an empty box.
    fn half_area(&self) -> f64 {
        let d = self.hi - self.lo;
        if d.x < 0.0 || d.y < 0.0 || d.z < 0.0 {
            return 0.0;
        }
        d.x * d.y + d.y * d.z + d.z * d.x
    }
}

impl MeshBvh {
    /// Builds the BVH over all triangles of `mesh`. Triangles whose indices are out of range or
    /// whose corners are not finite are left out and counted ([`MeshBvh::skipped_triangles`]);
    /// degenerate ones are kept (no ray hits them).
    pub fn build(mesh: &TriangleMesh) -> MeshBvh {
        let mut prims = Vec::with_capacity(mesh.triangles.len());
        let mut skipped = 0;
        for i in 0..mesh.triangles.len() {
            match mesh.triangle_corners(i) {
                Some([a, b, c]) if a.is_finite() && b.is_finite() && c.is_finite() => {
                    let lo = a.min(b).min(c);
                    let hi = a.max(b).max(c);
                    prims.push(Prim {
                        lo,
                        hi,
                        c: (lo + hi) * 0.5,
                        index: i as u32,
                    });
                }
                _ => skipped += 1,
            }
        }
        let mut nodes = Vec::with_capacity(2 * prims.len() / MAX_LEAF_SIZE.max(2) + 1);
        if !prims.is_empty() {
            let (bounds, cbounds) = bounds_of(&prims);
            build_node(&mut prims, 0, 0, bounds, cbounds, &mut nodes);
        }
        let tris = prims
            .iter()
            .map(|p| {
                mesh.triangle_corners(p.index as usize)
                    .expect("checked above")
            })
            .collect();
        let ids = prims.iter().map(|p| p.index).collect();
        MeshBvh {
            nodes,
            tris,
            ids,
            skipped,
        }
    }
}

/// Bounds of the triangles' boxes and of their centroids.
fn bounds_of(prims: &[Prim]) -> (Aabb, Aabb) {
    let mut bounds = Aabb::EMPTY;
    let mut cbounds = Aabb::EMPTY;
    for p in prims {
        bounds.grow(p.lo, p.hi);
        cbounds.grow(p.c, p.c);
    }
    (bounds, cbounds)
}

/// Builds the subtree over `prims` (depth `depth`, box `bounds`, centroid box `cbounds`),
/// appending its nodes depth-first; the triangles of its leaves start at `first` in the final
/// order (`prims` is reordered in place).
fn build_node(
    prims: &mut [Prim],
    first: usize,
    depth: usize,
    bounds: Aabb,
    cbounds: Aabb,
    nodes: &mut Vec<Node>,
) {
    let me = nodes.len();
    nodes.push(Node {
        lo: bounds.lo.to_array(),
        hi: bounds.hi.to_array(),
        offset: first as u32,
        count: prims.len() as u32,
    });
    let n = prims.len();
    if n <= 1 {
        return;
    }
    let sah = if depth < SAH_MAX_DEPTH {
        sah_split(prims, &bounds, &cbounds)
    } else {
        None
    };
    let (mid, lb, rb) = match sah {
        Some(split) => split,
        None if n <= MAX_LEAF_SIZE => return,
        None => {
            let mid = median_split(prims, &cbounds);
            let (l, r) = prims.split_at(mid);
            (mid, bounds_of(l), bounds_of(r))
        }
    };
    let (left, right) = prims.split_at_mut(mid);
    build_node(left, first, depth + 1, lb.0, lb.1, nodes);
    let second = nodes.len();
    build_node(right, first + mid, depth + 1, rb.0, rb.1, nodes);
    nodes[me].offset = second as u32;
    nodes[me].count = 0;
}

/// Splits at the object median along the longest centroid axis; returns the split index.
fn median_split(prims: &mut [Prim], cbounds: &Aabb) -> usize {
    let axis = (cbounds.hi - cbounds.lo).max_position();
    let mid = prims.len() / 2;
    prims.select_nth_unstable_by(mid, |a, b| a.c[axis].total_cmp(&b.c[axis]));
    mid
}

/// Box and centroid box of one side of a split.
type SideBounds = (Aabb, Aabb);

/// The SAH split along the longest axis of the centroids' box: partitions `prims` and returns
/// the index of the first right-hand triangle with the bounds of both sides, or `None` when no
/// split is cheaper than a leaf (or the centroids coincide). Binning the longest axis only
/// (Wald, "On fast construction of SAH-based bounding volume hierarchies", 2007) built 10-40%
/// faster than binning all three, with the same ray throughput on the benchmark meshes.
fn sah_split(
    prims: &mut [Prim],
    bounds: &Aabb,
    cbounds: &Aabb,
) -> Option<(usize, SideBounds, SideBounds)> {
    let n = prims.len();
    let extent = cbounds.hi - cbounds.lo;
    let axis = extent.max_position();
    // Centroids are finite, so the extent is a finite number >= 0.
    if extent[axis] <= 0.0 {
        return None;
    }
    let scale = SAH_BINS as f64 / extent[axis];
    let lo = cbounds.lo[axis];
    let bin_of = |c: DVec3| (((c[axis] - lo) * scale) as usize).min(SAH_BINS - 1);
    let mut bins = [(Aabb::EMPTY, 0usize); SAH_BINS];
    for p in prims.iter() {
        let bin = &mut bins[bin_of(p.c)];
        bin.0.grow(p.lo, p.hi);
        bin.1 += 1;
    }
    // Sweep from the right: area and count of bins [i, SAH_BINS).
    let mut right = [(0.0f64, 0usize); SAH_BINS];
    let mut acc = Aabb::EMPTY;
    let mut cnt = 0;
    for i in (1..SAH_BINS).rev() {
        acc.grow(bins[i].0.lo, bins[i].0.hi);
        cnt += bins[i].1;
        right[i] = (acc.half_area(), cnt);
    }
    // Sweep from the left: the cheapest boundary (first right-hand bin).
    let parent_area = bounds.half_area().max(f64::MIN_POSITIVE);
    let mut best: Option<(f64, usize)> = None;
    let mut acc = Aabb::EMPTY;
    let mut cnt = 0;
    for i in 1..SAH_BINS {
        acc.grow(bins[i - 1].0.lo, bins[i - 1].0.hi);
        cnt += bins[i - 1].1;
        let (ra, rc) = right[i];
        if cnt == 0 || rc == 0 {
            continue;
        }
        let cost =
            SAH_TRAVERSAL_COST + (acc.half_area() * cnt as f64 + ra * rc as f64) / parent_area;
        if best.is_none_or(|(c, _)| cost < c) {
            best = Some((cost, i));
        }
    }
    let (cost, boundary) = best?;
    if n <= MAX_LEAF_SIZE && cost >= n as f64 {
        return None;
    }
    // In-place partition by the same bin computation, gathering both sides' bounds.
    let mut lb = (Aabb::EMPTY, Aabb::EMPTY);
    let mut rb = (Aabb::EMPTY, Aabb::EMPTY);
    let mut i = 0;
    let mut j = n;
    while i < j {
        let p = prims[i];
        if bin_of(p.c) < boundary {
            lb.0.grow(p.lo, p.hi);
            lb.1.grow(p.c, p.c);
            i += 1;
        } else {
            rb.0.grow(p.lo, p.hi);
            rb.1.grow(p.c, p.c);
            j -= 1;
            prims.swap(i, j);
        }
    }
    (i > 0 && i < n).then_some((i, lb, rb))
}
