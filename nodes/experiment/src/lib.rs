//! The in-process runner: every layer's library called in the order the nodes run
//! in a lockstep DDS run (sim(k) → path_planner(k) → conflict_detector(k) →
//! dmpc_controller(k), reactive_guard(k) → arbiter(k) → sim(k+1)), without DDS, for
//! Monte-Carlo experiments and tests, and the tables they print. The steps themselves
//! are `hcas_stack`'s, the very code the DDS nodes call.

pub mod experiment;
pub mod grid;
pub mod run;
pub mod table;

pub use experiment::{run_experiment, TestResult};
pub use run::{run, RunConfig, RunError, RunOutput};
