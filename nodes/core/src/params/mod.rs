//! ROS 2 parameter files (`--params-file` YAML) and typed parameter access.
//!
//! The format is the one rcl reads:
//!
//! ```yaml
//! /**:                     # node pattern: `/**` every node, `/uav1/arbiter` one node,
//!   ros__parameters:       # `/**/arbiter` every arbiter, `*` one name token
//!     period_s: 0.1
//!     uav:                 # nested maps flatten with '.', giving `uav.speed_m_s`
//!       speed_m_s: 19.0
//! ```
//!
//! Sections apply in file order, later ones overriding earlier ones, as rclcpp does.
//! Value types follow the YAML scalar: `true` bool, `3` integer, `3.0` double,
//! `"3"` string, and homogeneous sequences of those. A double parameter also
//! accepts an integer literal (`speed_m_s: 19`); nothing else converts.
//!
//! Defaults have one source: the files in `params/`. Code never invents a value; a
//! parameter a layer needs and no file gives is an error naming the key and files.

mod error;
mod file;
mod set;
mod value;

pub use error::{ParamError, ParamErrorKind};
pub use file::{overrides_file_text, ParamFile, Section};
pub use set::{node_pattern_matches, ParamSet};
pub use value::ParamValue;
