//! One module per `hcas` subcommand.

pub mod bag;
pub mod bench;
pub mod compare;
pub mod experiment;
pub mod launch;
pub mod plot;
pub mod replay;
pub mod report;
pub mod scenario;
pub mod simulate;
