//! What the conflict detector reports and the layers act on: the conflicts of one
//! step and Algorithm 2's three flags (the `ConflictStatus` message).

use crate::object::ObjectKind;
use crate::regions::Region;

/// One detected conflict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Conflict {
    pub object_id: u32,
    pub kind: ObjectKind,
    pub region: Region,
    /// Current surface distance \[m\].
    pub distance_m: f64,
    /// Minimum predicted surface distance within τ_w \[m\] (for a path-blocking static
    /// obstacle: the distance from the reference path).
    pub predicted_min_distance_m: f64,
    /// Time from now to that minimum \[s\].
    pub time_to_min_s: f64,
    /// Whether this conflict is a static obstacle blocking the reference path.
    pub blocks_path: bool,
}

/// The detector's answer at one step (the `ConflictStatus` message).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ConflictStatus {
    pub outer: bool,
    pub middle: bool,
    pub inner: bool,
    /// Sorted by time to minimum distance, most imminent first.
    pub conflicts: Vec<Conflict>,
}

impl ConflictStatus {
    pub fn any(&self) -> bool {
        self.outer || self.middle || self.inner
    }
}
