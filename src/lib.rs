//! slidecast: bakes a slide projector's picture onto curved surfaces, exactly, and writes glTF 2.0.
//!
//! The pipeline (design.md): a scene file is parsed and checked ([`scene`]), posed at an instant
//! ([`scene::pose`]), baked into textured triangles with their measured texture error ([`bake`]),
//! and written as glTF ([`export`]). [`run`] ties these together for the command line and tests.

// Every public item carries a doc comment (what it is, units, frames, invariants). CI runs clippy
// with `-D warnings`, which makes this lint an error there.
#![warn(missing_docs)]
// `!(x > 0.0)` is how the geometry rejects NaN along with the out-of-range values; clippy would
// have it spelled with partial_cmp, which reads worse for this purpose.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bake;
pub mod batch;
pub mod export;
pub mod geom;
pub mod math;
pub mod progress;
pub mod render;
pub mod run;
pub mod scene;
pub mod surface;
pub mod sweep;
