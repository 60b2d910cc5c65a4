//! The fuzz targets, one module per boundary or layer. Each target's doc says what
//! it feeds to what and the property it checks; [`TARGETS`] lists them in the order
//! `hcas-fuzz` runs them.

mod bag;
mod cdr;
mod core;
mod files;
mod layers;
mod msg;

use crate::Target;

/// Every target.
pub static TARGETS: &[Target] = &[
    cdr::TARGET,
    msg::TARGET,
    files::PARAMS,
    files::SCENARIO,
    bag::TARGET,
    core::GEOMETRY,
    core::PLOS,
    layers::CONFLICT_DETECTOR,
    layers::PATH_PLANNER,
    layers::DMPC_CONTROLLER,
    layers::REACTIVE_GUARD,
    layers::ARBITER,
    layers::SENSING_SIM,
];
