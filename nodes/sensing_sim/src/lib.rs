//! The world simulator behind the `sensing_sim` node: it steps every UAV (RK2
//! unicycle, commanded heading rate) and every obstacle, and tells each UAV what its
//! sensors see. Neighbour UAVs are known through communication (`/fleet/intent`),
//! never sensed, so detections hold static and dynamic obstacles only.

pub mod random;
pub mod sensing;
pub mod world;

pub use sensing::{SensingModel, SensingParams};
pub use world::{PlacementError, World};
