//! The in-process runner: every layer's library called in the order the nodes run
//! in a lockstep DDS run (sim(k) → path_planner(k) → conflict_detector(k) →
//! dmpc_controller(k), reactive_guard(k) → arbiter(k) → sim(k+1)), without DDS, for
//! Monte-Carlo experiments and tests. [`stack::UavStack`] is one UAV's five nodes.

pub mod convert;
pub mod experiment;
pub mod fleet_params;
pub mod run;
pub mod sim;
pub mod stack;
pub mod table;

pub use arbiter::Policy;
pub use experiment::{run_experiment, TestResult};
pub use fleet_params::{FleetParams, ParamsError};
pub use run::{run, RunConfig, RunError, RunOutput};
