//! The outer layer: replanning the reference path around sensed static obstacles
//! with sub-targets and a cubic B-spline (after Shuai et al. 2014, "Real-time
//! obstacle avoidance method for mobile robots based on a sub-targets algorithm and
//! cubic B-spline", extended, as the paper says, to curved reference paths).
//!
//! Frame: planar ENU, metres; headings \[rad\] from +x, counter-clockwise. Distances
//! to obstacles are surface distances (centre distance − radius). "Left" and
//! "right" are relative to the direction of the ORIGINAL reference path.
//!
//! # When it replans
//!
//! A static obstacle **blocks** a reference path when its surface comes within
//! `R_s + path_margin_m` of the path within `check_length_m` of arc ahead of the
//! UAV's closest point ([`ClosedPath::closest_ahead`], the test the conflict
//! detector's outer flag uses). Every step [`PathPlanner::update`] runs that test
//! on the CURRENT reference against every static obstacle known so far (sensed
//! static obstacles are remembered by id: they do not move, and a probabilistic
//! sensor may miss them for a few cycles). Only when the current reference is
//! blocked does it plan; a failed attempt is retried after `retry_interval_s`, or
//! at once when the set of blocking obstacles changes.
//!
//! # Placement rule (the sub-targets)
//!
//! Stations are arc lengths along the original path, measured from the UAV's
//! closest point (a point off the path takes the station of its closest point).
//! Each obstacle to go around (centre `c`, radius `r`, station `s_c` of its closest
//! path point, where `t`, `n` are the path's unit tangent and left normal) gets a
//! **sub-target circle** of radius `D = r + R_s + clearance_margin_m + standoff`
//! around `c`, and up to three sub-targets on it, on the chosen side `σ` (+1 left,
//! −1 right):
//!
//! - **abreast**: `c + σ D n`;
//! - **entry**: the point where the line from the departure point (below) touches
//!   the circle on side σ (dropped if it is not before the abreast one);
//! - **exit**: the point where the line from the rejoin point touches the circle
//!   on side σ (dropped if it is not after the abreast one).
//!
//! The **rejoin point** is the original path point `rejoin_distance_m` beyond the
//! last circle's far end (`max(s_c + D) + rejoin_distance_m`), the **departure
//! point** the one `departure_distance_m` before the first circle's near end
//! (`min(s_c − D) − departure_distance_m`). When the departure point lies ahead
//! (the obstacle was known early), the spline first passes through original path
//! points every `min_subtarget_gap_m` up to it, so it follows the path (round a
//! corner, say) until it leaves; otherwise it leaves at once and the entry tangent
//! is seen from the UAV. Sub-targets inside another obstacle's circle or at a
//! station below `min_subtarget_lead_m` are dropped; the rest are ordered by
//! station, and one closer than `min_subtarget_gap_m` to the previous waypoint is
//! dropped (close pairs force curvature reversals a cubic cannot make).
//!
//! The spline ([`CubicBSpline::interpolate`]) starts at the UAV's position along
//! its heading, passes through these waypoints, and ends at the rejoin point along
//! the path direction there.
//!
//! # Which obstacles, which side, which attempt
//!
//! The obstacles gone around start as those blocking the current reference or the
//! original path ahead. A candidate that comes too close to another known obstacle
//! takes that obstacle in as well (its own circle, same side) and is rebuilt (the
//! recursive sub-target generation of Shuai et al.). Attempts widen the standoff
//! (`subtarget_standoff_m + i·standoff_step_m`, i < `standoff_attempts`) and
//! stretch the detour, moving the departure earlier and the rejoin point later by
//! `j·stretch_step_m` (j < `stretch_attempts`), smallest `i + j` first; the first
//! admissible attempt of each side is that side's detour. Both sides are tried and
//! the one with the smaller [`Detour::cost_m`] (spline length + largest distance
//! from the original path) wins; ties go to the side away from the nearest
//! obstacle's centre (right when the centre is on the path).
//!
//! # Admissibility (checked before a path is returned)
//!
//! On every point of the spline sampled `sample_step_m` apart in its parameter:
//! `|κ| ≤ ω_max / V` (the minimum turn radius V/ω_max); the surface distance of
//! the spline polyline and of the resampled reference's spline part from EVERY
//! known static obstacle `≥ R_s + clearance_margin_m` (parry2d point queries); and
//! the new reference is not blocked within `check_length_m` of its start. A
//! candidate that fails is never returned: with no admissible candidate the
//! current reference is kept and [`Outcome::Blocked`] reports it.
//!
//! # The replanned reference
//!
//! A [`ClosedPath`] sampled at V·T: the spline from the UAV's position to the
//! rejoin point, then the original path from the rejoin point around the lap to the
//! point where the detour left it (the UAV's closest point when it was planned),
//! closing back to the spline's start. When the UAV's closest point on it passes
//! the rejoin point, the planner reverts to the original path. Every change of
//! reference increments the revision.
//!
//! [`ClosedPath`]: hcas_core::path::ClosedPath
//! [`ClosedPath::closest_ahead`]: hcas_core::path::ClosedPath::closest_ahead
//! [`CubicBSpline::interpolate`]: crate::bspline::CubicBSpline::interpolate

mod candidate;
mod detour;
mod params;
mod planner;

pub use detour::{Detour, Side};
pub use params::PlannerParams;
pub use planner::{Outcome, PathPlanner, ReferenceUpdate};
