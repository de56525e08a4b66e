//! The command line's own parts that are not flags: what the commands print as their result
//! ([`report`]).

pub mod report;
