//! Mathematics below the geometry: what the surfaces, the scene and the bakes compute with but
//! that knows nothing of them. The bottom layer of the house (see the README's Layout): modules
//! here import nothing else of the crate.
//!
//! - [`expr`]: the expression language of scene files (numbers that vary with `t`, graph
//!   heights, parametric patches): parsed, simplified, differentiated symbolically, compiled to
//!   bytecode and evaluated, or bounded over a box with [`interval`].
//! - [`interval`]: interval arithmetic with outward rounding, the guaranteed bounds behind the
//!   proof that a lamp sees a whole graph.
//! - [`rng`]: the small deterministic generator every fixed-seed test, property test and
//!   benchmark draws from.

pub mod expr;
pub mod interval;
pub mod rng;
