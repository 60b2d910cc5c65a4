//! Domain core of hcas, shared by every layer, the in-process runner and the nodes.
//!
//! Conventions, fixed here once for the whole project:
//! - Frame: planar ENU, metres. `x` east, `y` north.
//! - Heading `heading_rad`: from +x, counter-clockwise positive, wrapped to (−π, π].
//! - Heading rate `u` [rad/s], counter-clockwise (left turn) positive, |u| ≤ ω_max.
//! - Time: discrete steps `k` of period `T` \[s\]; step `k` is time `k·T`.
//! - Distances to circular objects are surface distances (centre distance − radius).

pub mod angle;
pub mod avoidability;
pub mod command;
pub mod conflict;
pub mod geometry;
pub mod intent;
pub mod kinematics;
pub mod metrics;
pub mod object;
pub mod params;
pub mod path;
pub mod perception;
pub mod plos;
pub mod regions;
pub mod scenario;
pub mod spatial;

pub use command::LayerCommand;
pub use intent::Intent;
pub use kinematics::{UavState, VehicleParams};
pub use object::{Layer, ObjectKind, ObjectSnapshot};
