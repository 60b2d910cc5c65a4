//! The in-process runner: every layer's library called in the order the nodes run
//! in a lockstep DDS run (sim(k) → path_planner(k) → … → arbiter(k) → sim(k+1)),
//! without DDS, for Monte-Carlo experiments and tests.

pub mod experiment;
pub mod fleet_params;
pub mod policy;
pub mod run;
pub mod table;

pub use experiment::{run_experiment, TestResult};
pub use fleet_params::{FleetParams, ParamsError};
pub use policy::Policy;
pub use run::{run, RunConfig, RunError, RunOutput};
