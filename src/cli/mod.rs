//! The command line's own parts that are not flags: what the commands print as their result
//! ([`report`]), and the shell completions and man pages made from the flags ([`docs`]).

pub mod docs;
pub mod report;
