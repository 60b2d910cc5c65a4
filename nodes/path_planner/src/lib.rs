//! The library behind the `path_planner` node: it owns a UAV's reference path, which
//! the tracking command of [`hcas_core::plos`] follows (the "normal trajectory
//! tracking" of the paper's Algorithm 2, with its predicted roll-out). It is also the outer layer: when a
//! sensed static obstacle blocks the reference path ahead, [`replan`] fits a cubic
//! B-spline ([`bspline`]) through sub-targets around it and back onto the path.

pub mod bspline;
pub mod replan;

pub use bspline::{CubicBSpline, SplineError};
pub use replan::{Detour, Outcome, PathPlanner, PlannerParams, ReferenceUpdate, Side};
