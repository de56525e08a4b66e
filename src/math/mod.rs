//! Mathematics below the geometry: what the surfaces, the scene and the bakes compute with but
//! that knows nothing of them. The bottom layer of the house (see the README's Layout): modules
//! here import nothing else of the crate.
//!
//! - [`rng`]: the small deterministic generator every fixed-seed test, property test and
//!   benchmark draws from.

pub mod rng;
