//! One UAV's layer stack and the world simulator as step functions, without DDS: the
//! code every hcas ROS 2 node calls for its step and the in-process runner
//! (`hcas_experiment`) calls in the nodes' order. [`stack::UavStack`] is one UAV's
//! five per-UAV nodes; [`sim::SimStage`] is `sensing_sim`; [`convert`] maps the
//! layers' types to and from the `hcas_msgs` messages; [`fleet_params`] resolves the
//! parameter files into every node's typed parameters.

pub mod comm;
pub mod convert;
pub mod fleet_params;
pub mod sim;
pub mod stack;
pub mod validate;

pub use fleet_params::{FleetParams, ParamsError};
pub use hcas_arbiter::Policy;
