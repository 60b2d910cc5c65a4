//! Arbitration policies of the in-process runner.

use std::fmt;
use std::str::FromStr;

/// Which layers may command the UAVs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Policy {
    /// PLOS tracking of the reference path only: the no-avoidance baseline.
    TrackOnly,
}

impl Policy {
    pub const NAMES: [&'static str; 1] = ["track-only"];

    pub fn name(self) -> &'static str {
        match self {
            Policy::TrackOnly => "track-only",
        }
    }
}

impl fmt::Display for Policy {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Policy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "track-only" => Ok(Policy::TrackOnly),
            _ => Err(format!(
                "unknown policy '{s}'; expected one of {}",
                Self::NAMES.join(", ")
            )),
        }
    }
}
