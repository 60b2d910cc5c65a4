//! The library behind the `path_planner` node: it owns a UAV's reference path and
//! produces the tracking command, the "normal trajectory tracking" of the paper's
//! Algorithm 2, with its predicted roll-out.

pub mod plos;

pub use plos::{PlosParams, TrackCommand};
