//! Conforming refinement of a triangle mesh by longest-edge bisection, and the one refinement
//! driver every bake runs ([`refine`]).
//!
//! # Bisection
//!
//! Each marked triangle has its longest edge split; a triangle with any split edge must also
//! have its own longest edge split (the closure, iterated to a fixed point), so every split edge
//! is split in both triangles that share it and no T-junction (crack) appears. A triangle then
//! splits into 2, 3 or 4 children depending on which of its edges are split (Rivara's
//! longest-edge bisection with the 1-2-3 split), all with the parent's orientation.
//!
//! # The driver
//!
//! A bake describes its working mesh by the [`Refinable`] trait: the edge length that
//! bisection compares (texels of the slide or picture image, or the mirror's own length),
//! how one working triangle is measured (its pieces' texture error, borders, folds, visibility:
//! whatever the bake needs to decide, kept as [`Refinable::Measured`]), which measured triangles
//! are marked for splitting, and how the midpoint of a split edge becomes a new working vertex.
//! [`refine`] then runs the rounds, the same for every bake:
//!
//! 1. [`Refinable::prepare`] sees the round's triangles (per-edge work such as break searches);
//! 2. every triangle not measured before is measured, in parallel. Results are kept per
//!    triangle, addressed by its index in the round's triangle list, and a triangle that a
//!    round leaves unsplit keeps its result, so a round measures only what it made;
//! 3. **the stop test**: refinement stops when it is off, when [`RefineLimits::max_rounds`]
//!    rounds have run, when the mesh has [`RefineLimits::max_triangles`] working triangles or
//!    more, or when no triangle is marked. The triangles still above the tolerance then are
//!    counted in [`BakeStats::unconverged`]. It also stops, setting [`BakeStats::over_budget`],
//!    when the tolerance cannot be reached within the memory budget
//!    ([`crate::scene::budget::max_memory`]): when the round's working triangles already need
//!    more than the budget ([`Refinable::bytes_per_triangle`] each), or when the triangles the
//!    round's errors project ([`Refinable::growth`]: an error `e` above the tolerance `tol`
//!    falls as the square of the edge length, so a triangle becomes about `e / tol` triangles,
//!    at most as many as fit at the smallest edge refinement splits) would need more than
//!    [`GROWTH_MARGIN`] times the budget. So a tolerance that refinement could only meet with
//!    unbounded memory is refused in the first round, not after minutes of growth;
//! 4. otherwise the marked triangles' [`closure`] is taken, its edges sorted (so midpoints are
//!    numbered in edge order, whatever the hash order), their midpoints added
//!    ([`Refinable::add_midpoints`]) and the mesh [`split`].
//!
//! A triangle's measurement may stop early when the round is sure to split it (the driver tells
//! [`Refinable::measure`] whether this round may split at all); [`Refinable::complete`]
//! measures in full whatever is kept at the end.
//!
//! **Conformity.** Every round splits a closed set of edges, each in all the triangles that have
//! it, so a conforming starting mesh stays conforming after any number of rounds: no
//! T-junctions, hence no cracks between neighbouring triangles in the baked mesh. Each working
//! triangle also remembers its root, the starting triangle it descends from, so a bake whose
//! starting triangles carry their own charts (a mirror's patches and faces) can evaluate its
//! descendants there.

use rayon::prelude::*;
use rustc_hash::{FxHashMap as HashMap, FxHashSet as HashSet};

use super::BakeStats;
use crate::progress::Progress;

/// Refinement stops (over budget) when the triangles its errors project would need more than
/// this many times the memory budget: the projection ([`Refinable::growth`]) is an estimate,
/// so only a clear excess refuses; the working triangles themselves never pass the budget.
pub const GROWTH_MARGIN: f64 = 2.0;

/// Bytes a working triangle costs per frame it is measured in, with what the bake and the run
/// then make of it (its share of its vertices' ray hits, its samples' errors, the frame's
/// written mesh, the encoders' copies): measured on the 120-frame demo at tolerance 0.05, whose
/// peak of 6.2 GB for 247 811 triangles is 208 bytes per triangle and frame.
pub const WORKING_TRIANGLE_FRAME_BYTES: u64 = 200;

/// Why refinement stopped short of the tolerance for memory ([`BakeStats::over_budget`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverBudget {
    /// Working triangles when it stopped.
    pub triangles: usize,
    /// The triangles the round's errors project for the tolerance.
    pub projected: f64,
    /// Bytes per working triangle ([`Refinable::bytes_per_triangle`]).
    pub bytes_per_triangle: u64,
    /// The memory budget, bytes.
    pub budget: u64,
}

impl OverBudget {
    /// The bytes the projected triangles would need.
    pub fn projected_bytes(&self) -> f64 {
        self.projected * self.bytes_per_triangle as f64
    }
}

/// What stops refinement, and the sizes below which the bakes stop splitting. The defaults
/// ([`RefineLimits::DEFAULT`]) are those every bake uses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RefineLimits {
    /// Refinement rounds at most (24).
    pub max_rounds: u32,
    /// Refinement stops adding triangles past this many working triangles (4 000 000).
    pub max_triangles: usize,
    /// A triangle is not split for its error once its longest edge (or its pieces' span) is
    /// below this many texels (0.25); its error then counts as unconverged if still above the
    /// tolerance.
    pub min_edge_texels: f64,
    /// Triangles crossed by a border (shadow, silhouette, the surface's edge, where a
    /// reflection stops being real) are split until their longest edge (or their pieces' span)
    /// is at most this many texels (8), so the straight border pieces between exact border
    /// points stay well under a texel from the true border curve.
    pub border_edge_texels: f64,
}

impl RefineLimits {
    /// The limits every bake uses.
    pub const DEFAULT: RefineLimits = RefineLimits {
        max_rounds: 24,
        max_triangles: 4_000_000,
        min_edge_texels: 0.25,
        border_edge_texels: 8.0,
    };
}

impl Default for RefineLimits {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// A working mesh that [`refine`] can measure and split: what differs between the bakes.
pub trait Refinable: Sync {
    /// What measuring one working triangle yields, kept until the triangle is split.
    type Measured: Send;

    /// The limits this bake refines under.
    fn limits(&self) -> &RefineLimits;

    /// Length of edge `(a, b)`, the measure longest-edge bisection compares (texels of the
    /// image for the projection and illusion, the mirror's length for the reflection).
    fn edge_length(&self, a: u32, b: u32) -> f64;

    /// The longest of a triangle's three [`Refinable::edge_length`]s.
    fn longest_edge_length(&self, t: [u32; 3]) -> f64 {
        edges(t)
            .iter()
            .map(|e| self.edge_length(e.0, e.1))
            .fold(0.0, f64::max)
    }

    /// Work done once per round before measuring, on the round's triangles (per-edge break
    /// searches); nothing by default.
    fn prepare(&mut self, triangles: &[[u32; 3]], stats: &mut BakeStats) {
        let _ = (triangles, stats);
    }

    /// Measures working triangle `t`, descended from starting triangle `root`. `may_split`:
    /// this round splits what is marked (refinement is on and no limit has been reached), so
    /// the measurement may stop once it is sure the triangle will be marked.
    fn measure(&self, t: [u32; 3], root: u32, may_split: bool) -> Self::Measured;

    /// Whether a measured triangle is above the tolerance (counted as unconverged when
    /// refinement stops).
    fn above_tolerance(&self, measured: &Self::Measured) -> bool;

    /// Whether a measured triangle is to be split this round.
    fn marked(&self, t: [u32; 3], measured: &Self::Measured) -> bool;

    /// About how many triangles measured triangle `t` becomes once refined to the tolerance
    /// (see the module docs' stop test); 1 by default (no projection).
    fn growth(&self, t: [u32; 3], measured: &Self::Measured) -> f64 {
        let _ = (t, measured);
        1.0
    }

    /// Bytes one working triangle holds, with its results, at least
    /// ([`WORKING_TRIANGLE_FRAME_BYTES`] for one frame by default).
    fn bytes_per_triangle(&self) -> u64 {
        WORKING_TRIANGLE_FRAME_BYTES
    }

    /// Adds the midpoints of `edges` (sorted) as new working vertices, returning their indices
    /// in the same order. `triangles` and `roots` are the round's mesh, before the split.
    fn add_midpoints(
        &mut self,
        edges: &[EdgeKey],
        triangles: &[[u32; 3]],
        roots: &[u32],
        stats: &mut BakeStats,
    ) -> Vec<u32>;

    /// A kept triangle's measurement made complete (where [`Refinable::measure`] stopped
    /// early); unchanged by default.
    fn complete(&self, t: [u32; 3], root: u32, measured: Self::Measured) -> Self::Measured {
        let _ = (t, root);
        measured
    }
}

/// The outcome of [`refine`]: the final working triangles, aligned with their roots and their
/// complete measurements.
#[derive(Clone, Debug)]
pub struct Refined<M> {
    /// The final working triangles (indices into the [`Refinable`]'s vertices).
    pub triangles: Vec<[u32; 3]>,
    /// Per triangle, the index of the starting triangle it descends from.
    pub roots: Vec<u32>,
    /// Per triangle, what [`Refinable::measure`] (and [`Refinable::complete`]) made of it.
    pub measured: Vec<M>,
}

/// Refines `triangles` until nothing is marked or a limit stops it (the module docs give the
/// rounds and the stop test); `enabled: false` measures the starting mesh only. Counts the
/// rounds run and the unconverged triangles in `stats`; tells `progress` of each round.
pub fn refine<W: Refinable>(
    work: &mut W,
    triangles: Vec<[u32; 3]>,
    enabled: bool,
    progress: &dyn Progress,
    stats: &mut BakeStats,
) -> Refined<W::Measured> {
    let limits = *work.limits();
    let mut roots: Vec<u32> = (0..triangles.len() as u32).collect();
    let mut tris = triangles;
    // One slot per triangle, measured in place: a round allocates no second list of results.
    let mut measured: Vec<Option<W::Measured>> = (0..tris.len()).map(|_| None).collect();
    loop {
        work.prepare(&tris, stats);
        let may_split =
            enabled && stats.rounds < limits.max_rounds && tris.len() < limits.max_triangles;
        measure_new(&*work, &tris, &roots, &mut measured, may_split);
        progress.round(stats.rounds, tris.len());
        let marked: Vec<bool> = tris
            .iter()
            .zip(&measured)
            .map(|(t, m)| work.marked(*t, measured_now(m)))
            .collect();
        let over = (may_split && marked.iter().any(|m| *m))
            .then(|| over_budget(&*work, &tris, &measured))
            .flatten();
        if over.is_some() {
            stats.over_budget = over;
        }
        if !may_split || !marked.iter().any(|m| *m) || over.is_some() {
            stats.unconverged = measured
                .iter()
                .filter(|m| work.above_tolerance(measured_now(m)))
                .count();
            measured
                .par_iter_mut()
                .zip(&tris)
                .zip(&roots)
                .for_each(|((m, t), &root)| {
                    let done = work.complete(*t, root, m.take().expect("measured this round"));
                    *m = Some(done);
                });
            // `Option<M>` has `M`'s layout where `M` has a niche; the collect then reuses the list.
            let measured = measured
                .into_iter()
                .map(|m| m.expect("measured this round"))
                .collect();
            return Refined {
                triangles: tris,
                roots,
                measured,
            };
        }
        stats.rounds += 1;
        let (next, parent) = split_marked(work, &tris, &roots, &marked, stats);
        roots = parent.iter().map(|&p| roots[p]).collect();
        // a triangle that was not split keeps its result
        measured = next
            .iter()
            .zip(&parent)
            .map(|(t, &p)| {
                if *t == tris[p] {
                    measured[p].take()
                } else {
                    None
                }
            })
            .collect();
        tris = next;
    }
}

/// The stop for memory (module docs): `Some` when the round's triangles, or those their errors
/// project, would not fit the memory budget.
fn over_budget<W: Refinable>(
    work: &W,
    tris: &[[u32; 3]],
    measured: &[Option<W::Measured>],
) -> Option<OverBudget> {
    let budget = crate::scene::budget::max_memory();
    let bytes_per_triangle = work.bytes_per_triangle().max(1);
    let projected: f64 = tris
        .iter()
        .zip(measured)
        .map(|(t, m)| work.growth(*t, measured_now(m)).max(1.0))
        .sum();
    let held = tris.len() as f64 * bytes_per_triangle as f64;
    let over = OverBudget {
        triangles: tris.len(),
        projected,
        bytes_per_triangle,
        budget,
    };
    (held > budget as f64 || over.projected_bytes() > GROWTH_MARGIN * budget as f64).then_some(over)
}

/// A result [`measure_new`] has filled in.
fn measured_now<M>(m: &Option<M>) -> &M {
    m.as_ref().expect("measured this round")
}

/// Measures, in parallel, every triangle of the round not measured before (the others keep the
/// result of the round that made them).
fn measure_new<W: Refinable>(
    work: &W,
    tris: &[[u32; 3]],
    roots: &[u32],
    measured: &mut [Option<W::Measured>],
    may_split: bool,
) {
    measured
        .par_iter_mut()
        .zip(tris)
        .zip(roots)
        .for_each(|((m, t), &root)| {
            if m.is_none() {
                *m = Some(work.measure(*t, root, may_split));
            }
        });
}

/// One round's split: the marked triangles' closure, its midpoints added in edge order, the
/// mesh split. Returns the new triangles and each one's parent.
fn split_marked<W: Refinable>(
    work: &mut W,
    tris: &[[u32; 3]],
    roots: &[u32],
    marked: &[bool],
    stats: &mut BakeStats,
) -> (Vec<[u32; 3]>, Vec<usize>) {
    let mut split_edges: Vec<EdgeKey> = {
        let w: &W = work;
        closure(tris, marked, &|a, b| w.edge_length(a, b))
            .into_iter()
            .collect()
    };
    split_edges.sort_unstable();
    let ids = work.add_midpoints(&split_edges, tris, roots, stats);
    let midpoints: HashMap<EdgeKey, u32> = split_edges.into_iter().zip(ids).collect();
    let w: &W = work;
    split(tris, &midpoints, &|a, b| w.edge_length(a, b))
}

/// An undirected edge, smaller index first.
pub type EdgeKey = (u32, u32);

/// The [`EdgeKey`] of the edge between `a` and `b`, whichever way it is walked.
#[inline]
pub fn edge_key(a: u32, b: u32) -> EdgeKey {
    if a < b { (a, b) } else { (b, a) }
}

/// The edges of a triangle, opposite corners 2, 0, 1: `(a, b)`, `(b, c)`, `(c, a)`.
#[inline]
pub fn edges(t: [u32; 3]) -> [EdgeKey; 3] {
    [
        edge_key(t[0], t[1]),
        edge_key(t[1], t[2]),
        edge_key(t[2], t[0]),
    ]
}

/// Index (0, 1 or 2, as in [`edges`]) of a triangle's longest edge, ties broken by the edge's
/// key so that the choice never depends on the triangle's orientation.
pub fn longest_edge(t: [u32; 3], length: &impl Fn(u32, u32) -> f64) -> usize {
    let e = edges(t);
    let mut best = 0;
    for i in 1..3 {
        let (li, lb) = (length(e[i].0, e[i].1), length(e[best].0, e[best].1));
        if li > lb || (li == lb && e[i] < e[best]) {
            best = i;
        }
    }
    best
}

/// The edges to split so that the marked triangles' longest edges are split and the result is
/// conforming.
pub fn closure(
    triangles: &[[u32; 3]],
    marked: &[bool],
    length: &impl Fn(u32, u32) -> f64,
) -> HashSet<EdgeKey> {
    let longest: Vec<usize> = triangles.iter().map(|t| longest_edge(*t, length)).collect();
    let mut split: HashSet<EdgeKey> = HashSet::default();
    for (i, t) in triangles.iter().enumerate() {
        if marked[i] {
            split.insert(edges(*t)[longest[i]]);
        }
    }
    loop {
        let mut added = false;
        for (i, t) in triangles.iter().enumerate() {
            let e = edges(*t);
            if !split.contains(&e[longest[i]]) && e.iter().any(|k| split.contains(k)) {
                split.insert(e[longest[i]]);
                added = true;
            }
        }
        if !added {
            return split;
        }
    }
}

/// Splits `triangles` along the edges in `midpoints` (edge -> index of its new midpoint vertex),
/// which must be closed under [`closure`]. Returns the new triangle list and, for each new
/// triangle, the index of its parent.
pub fn split(
    triangles: &[[u32; 3]],
    midpoints: &HashMap<EdgeKey, u32>,
    length: &impl Fn(u32, u32) -> f64,
) -> (Vec<[u32; 3]>, Vec<usize>) {
    let mut out = Vec::with_capacity(triangles.len() * 2);
    let mut parent = Vec::with_capacity(triangles.len() * 2);
    for (i, &t) in triangles.iter().enumerate() {
        let e = edges(t);
        if !e.iter().any(|k| midpoints.contains_key(k)) {
            out.push(t);
            parent.push(i);
            continue;
        }
        // Rotate so the longest edge is (a, b), opposite c.
        let l = longest_edge(t, length);
        let [a, b, c] = [t[l], t[(l + 1) % 3], t[(l + 2) % 3]];
        let m = midpoints[&edge_key(a, b)];
        let bc = midpoints.get(&edge_key(b, c)).copied();
        let ca = midpoints.get(&edge_key(c, a)).copied();
        match ca {
            Some(mca) => {
                out.push([a, m, mca]);
                out.push([m, c, mca]);
                parent.extend([i, i]);
            }
            None => {
                out.push([a, m, c]);
                parent.push(i);
            }
        }
        match bc {
            Some(mbc) => {
                out.push([m, b, mbc]);
                out.push([m, mbc, c]);
                parent.extend([i, i]);
            }
            None => {
                out.push([m, b, c]);
                parent.push(i);
            }
        }
    }
    (out, parent)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    /// Every interior edge of a conforming mesh is shared by exactly two triangles with opposite
    /// orientations; boundary edges by one.
    fn assert_conforming(tris: &[[u32; 3]], boundary_len: usize) {
        let mut directed: HashMap<(u32, u32), usize> = HashMap::default();
        for t in tris {
            for k in 0..3 {
                *directed.entry((t[k], t[(k + 1) % 3])).or_default() += 1;
            }
        }
        let mut boundary = 0;
        for (&(a, b), &n) in &directed {
            assert_eq!(n, 1, "edge ({a}, {b}) used twice in the same direction");
            if !directed.contains_key(&(b, a)) {
                boundary += 1;
            }
        }
        assert_eq!(
            boundary, boundary_len,
            "boundary edges (a T-junction adds some)"
        );
    }

    #[test]
    fn random_marking_stays_conforming_and_area_is_kept() {
        let n = 6u32;
        let mut pts: Vec<DVec2> = Vec::new();
        for j in 0..=n {
            for i in 0..=n {
                pts.push(DVec2::new(i as f64, j as f64));
            }
        }
        let id = |i: u32, j: u32| j * (n + 1) + i;
        let mut tris = Vec::new();
        for j in 0..n {
            for i in 0..n {
                tris.push([id(i, j), id(i + 1, j), id(i + 1, j + 1)]);
                tris.push([id(i, j), id(i + 1, j + 1), id(i, j + 1)]);
            }
        }
        let mut seed = 12345u64;
        for round in 0..6 {
            let marked: Vec<bool> = tris
                .iter()
                .map(|_| {
                    seed = seed
                        .wrapping_mul(6364136223846793005)
                        .wrapping_add(1442695040888963407);
                    (seed >> 60) < 5
                })
                .collect();
            let p = pts.clone();
            let len = |a: u32, b: u32| (p[a as usize] - p[b as usize]).length();
            let edges = closure(&tris, &marked, &len);
            let mut mids = HashMap::default();
            let mut sorted: Vec<_> = edges.into_iter().collect();
            sorted.sort();
            for e in sorted {
                pts.push((pts[e.0 as usize] + pts[e.1 as usize]) * 0.5);
                mids.insert(e, pts.len() as u32 - 1);
            }
            let (next, parent) = split(&tris, &mids, &len);
            assert_eq!(next.len(), parent.len());
            // boundary: the square's perimeter edges, each split some number of times
            let on_boundary = |a: u32, b: u32| {
                let (p, q) = (pts[a as usize], pts[b as usize]);
                (p.x == 0.0 && q.x == 0.0)
                    || (p.y == 0.0 && q.y == 0.0)
                    || (p.x == n as f64 && q.x == n as f64)
                    || (p.y == n as f64 && q.y == n as f64)
            };
            let boundary = next
                .iter()
                .flat_map(|t| (0..3).map(move |k| (t[k], t[(k + 1) % 3])))
                .filter(|&(a, b)| on_boundary(a, b))
                .count();
            assert_conforming(&next, boundary);
            let area: f64 = next
                .iter()
                .map(|t| {
                    let [a, b, c] = t.map(|k| pts[k as usize]);
                    0.5 * (b - a).perp_dot(c - a)
                })
                .sum();
            assert!(
                (area - (n * n) as f64).abs() < 1e-9,
                "round {round}: area {area}"
            );
            assert!(
                next.iter().all(|t| {
                    let [a, b, c] = t.map(|k| pts[k as usize]);
                    (b - a).perp_dot(c - a) > 0.0
                }),
                "orientation flipped"
            );
            tris = next;
        }
    }
}

/// The driver on a synthetic mesh: a square grid whose "error" is a triangle's size weighted
/// towards one spot, so refinement gathers there over several rounds.
#[cfg(test)]
mod driver_tests {
    use std::sync::Mutex;

    use super::*;
    use crate::progress::Silent;
    use glam::DVec2;

    /// What the synthetic bake measures of a triangle.
    #[derive(Clone, Copy, Debug)]
    struct Spot {
        error: f64,
        may_split: bool,
        complete: bool,
    }

    struct SpotMesh {
        pts: Vec<DVec2>,
        spot: DVec2,
        tolerance: f64,
        limits: RefineLimits,
        /// Every triangle measured, in any order.
        measured: Mutex<Vec<[u32; 3]>>,
    }

    impl Refinable for SpotMesh {
        type Measured = Spot;

        fn limits(&self) -> &RefineLimits {
            &self.limits
        }

        fn edge_length(&self, a: u32, b: u32) -> f64 {
            (self.pts[a as usize] - self.pts[b as usize]).length()
        }

        fn measure(&self, t: [u32; 3], _root: u32, may_split: bool) -> Spot {
            self.measured.lock().unwrap().push(t);
            let c = t.iter().map(|&k| self.pts[k as usize]).sum::<DVec2>() / 3.0;
            let weight = 1.0 / (1.0 + 4.0 * (c - self.spot).length_squared());
            Spot {
                error: self.longest_edge_length(t) * weight,
                may_split,
                complete: false,
            }
        }

        fn above_tolerance(&self, m: &Spot) -> bool {
            m.error > self.tolerance
        }

        fn marked(&self, t: [u32; 3], m: &Spot) -> bool {
            self.above_tolerance(m) && self.longest_edge_length(t) > self.limits.min_edge_texels
        }

        fn add_midpoints(
            &mut self,
            edges: &[EdgeKey],
            triangles: &[[u32; 3]],
            roots: &[u32],
            _stats: &mut BakeStats,
        ) -> Vec<u32> {
            assert!(edges.windows(2).all(|w| w[0] < w[1]), "edges sorted");
            assert_eq!(triangles.len(), roots.len());
            edges
                .iter()
                .map(|e| {
                    let m = (self.pts[e.0 as usize] + self.pts[e.1 as usize]) * 0.5;
                    self.pts.push(m);
                    self.pts.len() as u32 - 1
                })
                .collect()
        }

        fn complete(&self, _t: [u32; 3], _root: u32, m: Spot) -> Spot {
            Spot {
                complete: true,
                ..m
            }
        }
    }

    /// An `n x n` square of unit cells, two triangles each, counter-clockwise.
    fn square(n: u32, limits: RefineLimits) -> (SpotMesh, Vec<[u32; 3]>) {
        let pts: Vec<DVec2> = (0..=n)
            .flat_map(|j| (0..=n).map(move |i| DVec2::new(i as f64, j as f64)))
            .collect();
        let id = |i: u32, j: u32| j * (n + 1) + i;
        let tris = (0..n)
            .flat_map(|j| (0..n).map(move |i| (i, j)))
            .flat_map(|(i, j)| {
                [
                    [id(i, j), id(i + 1, j), id(i + 1, j + 1)],
                    [id(i, j), id(i + 1, j + 1), id(i, j + 1)],
                ]
            })
            .collect();
        let mesh = SpotMesh {
            pts,
            spot: DVec2::new(n as f64 * 0.3, n as f64 * 0.6),
            tolerance: 0.1,
            limits,
            measured: Mutex::new(Vec::new()),
        };
        (mesh, tris)
    }

    fn area(pts: &[DVec2], t: [u32; 3]) -> f64 {
        let [a, b, c] = t.map(|k| pts[k as usize]);
        0.5 * (b - a).perp_dot(c - a)
    }

    /// Directed edges seen once each; an edge without its reverse lies on the square's boundary
    /// (a T-junction inside would leave an unpaired edge off it).
    fn assert_no_t_junctions(pts: &[DVec2], tris: &[[u32; 3]], n: f64) {
        let mut directed: HashSet<(u32, u32)> = HashSet::default();
        for t in tris {
            for k in 0..3 {
                assert!(directed.insert((t[k], t[(k + 1) % 3])), "edge used twice");
            }
        }
        for &(a, b) in &directed {
            if !directed.contains(&(b, a)) {
                let (p, q) = (pts[a as usize], pts[b as usize]);
                let on_side = |x: f64, y: f64| (x == 0.0 && y == 0.0) || (x == n && y == n);
                assert!(
                    on_side(p.x, q.x) || on_side(p.y, q.y),
                    "unpaired edge {p} - {q} inside the square: a T-junction"
                );
            }
        }
    }

    #[test]
    fn driver_refines_to_the_tolerance_conforming_measuring_each_triangle_once() {
        let n = 6;
        let (mut mesh, start) = square(n, RefineLimits::DEFAULT);
        let mut stats = BakeStats::default();
        let refined = refine(&mut mesh, start.clone(), true, &Silent, &mut stats);
        assert!(
            stats.rounds >= 3,
            "refinement should take several rounds, took {}",
            stats.rounds
        );
        assert!(stats.rounds < RefineLimits::DEFAULT.max_rounds);
        // it stopped because nothing was marked
        for (t, m) in refined.triangles.iter().zip(&refined.measured) {
            assert!(!mesh.marked(*t, m), "{t:?} still marked: {m:?}");
            assert!(m.complete, "complete() not applied to {t:?}");
        }
        assert_eq!(
            stats.unconverged,
            refined
                .measured
                .iter()
                .filter(|m| mesh.above_tolerance(m))
                .count()
        );
        assert_no_t_junctions(&mesh.pts, &refined.triangles, n as f64);
        // each triangle measured once, and every final one measured
        let measured = mesh.measured.lock().unwrap().clone();
        let once: HashSet<[u32; 3]> = measured.iter().copied().collect();
        assert_eq!(once.len(), measured.len(), "a triangle was measured twice");
        assert!(refined.triangles.iter().all(|t| once.contains(t)));
        // each final triangle lies in its root, and the roots' areas are kept
        let mut root_area = vec![0.0; start.len()];
        for (t, &r) in refined.triangles.iter().zip(&refined.roots) {
            let a = area(&mesh.pts, *t);
            assert!(a > 0.0, "orientation flipped");
            root_area[r as usize] += a;
            let c = t.iter().map(|&k| mesh.pts[k as usize]).sum::<DVec2>() / 3.0;
            let [p, q, s] = start[r as usize].map(|k| mesh.pts[k as usize]);
            let inside = [(p, q), (q, s), (s, p)]
                .iter()
                .all(|(u, v)| (*v - *u).perp_dot(c - *u) > 0.0);
            assert!(inside, "{t:?} not inside its root {r}");
        }
        for (r, a) in root_area.iter().enumerate() {
            assert!((a - 0.5).abs() < 1e-12, "root {r}: area {a}");
        }
    }

    #[test]
    fn driver_stops_at_each_limit_and_counts_what_is_left() {
        let tiny = RefineLimits {
            max_rounds: 2,
            ..RefineLimits::DEFAULT
        };
        let (mut mesh, start) = square(6, tiny);
        let mut stats = BakeStats::default();
        let refined = refine(&mut mesh, start.clone(), true, &Silent, &mut stats);
        assert_eq!(stats.rounds, 2);
        let left = refined
            .measured
            .iter()
            .filter(|m| mesh.above_tolerance(m))
            .count();
        assert!(left > 0, "two rounds should not reach the tolerance");
        assert_eq!(stats.unconverged, left);
        // the round after the last split may not split: its new triangles were told so
        assert!(refined.measured.iter().any(|m| !m.may_split));

        let few = RefineLimits {
            max_triangles: start.len() + 1,
            ..RefineLimits::DEFAULT
        };
        let (mut mesh, start) = square(6, few);
        let mut stats = BakeStats::default();
        let refined = refine(&mut mesh, start.clone(), true, &Silent, &mut stats);
        assert_eq!(
            stats.rounds, 1,
            "one round from under the budget, then over it"
        );
        assert!(refined.triangles.len() > few.max_triangles);

        let (mut mesh, start) = square(6, RefineLimits::DEFAULT);
        let mut stats = BakeStats::default();
        let refined = refine(&mut mesh, start.clone(), false, &Silent, &mut stats);
        assert_eq!(stats.rounds, 0);
        assert_eq!(refined.triangles, start);
        assert!(refined.measured.iter().all(|m| !m.may_split));
        assert_eq!(mesh.measured.lock().unwrap().len(), start.len());
    }
}
