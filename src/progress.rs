//! What a long bake tells whoever watches it: which item it is on and how refinement goes.
//!
//! The library only reports; the command line draws (an indicatif bar on stderr when it is a
//! terminal and the bake takes longer than a moment). Calls come from worker threads, hence
//! `Sync`; every method has an empty default so a watcher implements only what it shows.

/// Receives a bake's progress.
pub trait Progress: Sync {
    /// `items` baked items will follow (projections, illusions, reflections, surfaces).
    fn start(&self, items: usize) {
        let _ = items;
    }
    /// Item `node` starts, over `frames` frames.
    fn item(&self, node: &str, frames: usize) {
        let _ = (node, frames);
    }
    /// A refinement round of the current item has measured `triangles` working triangles.
    fn round(&self, round: u32, triangles: usize) {
        let _ = (round, triangles);
    }
    /// A texture bake of the current item has finished `done` of its `total` texel rows.
    fn rows(&self, done: usize, total: usize) {
        let _ = (done, total);
    }
    /// The current item is done.
    fn item_done(&self) {}
}

/// Shows nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct Silent;

impl Progress for Silent {}
