//! Objects of the airspace and the layers that command a UAV.
//!
//! The numeric codes equal the constants of `hcas_msgs/msg/Obstacle` (kind) and
//! `hcas_msgs/msg/HeadingRateCommand` (layer); the conversions live here once.

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

/// What an object is. Codes: `Obstacle.STATIC = 0`, `DYNAMIC = 1`, `UAV = 2`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectKind {
    /// Static non-cooperative object (a new building), circular.
    Static,
    /// Dynamic non-cooperative object (bird, balloon, intruder), circular.
    Dynamic,
    /// A neighbour UAV of the fleet (cooperative, known through communication).
    Uav,
}

impl ObjectKind {
    pub fn code(self) -> u8 {
        match self {
            ObjectKind::Static => 0,
            ObjectKind::Dynamic => 1,
            ObjectKind::Uav => 2,
        }
    }

    pub fn from_code(code: u8) -> Option<Self> {
        match code {
            0 => Some(ObjectKind::Static),
            1 => Some(ObjectKind::Dynamic),
            2 => Some(ObjectKind::Uav),
            _ => None,
        }
    }
}

/// The layer whose command a UAV applies. Codes: `HeadingRateCommand.TRACK = 0`,
/// `PATH = 1`, `DMPC = 2`, `REACTIVE = 3`, `NONE = 4`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Layer {
    /// Normal PLOS tracking of the (original) reference path.
    Track,
    /// Outer layer: tracking a replanned (B-spline) path.
    Path,
    /// Middle layer: distributed MPC.
    Dmpc,
    /// Inner layer: geometric reactive law.
    Reactive,
    /// No layer answered (the vehicle holds u = 0).
    None,
}

impl Layer {
    pub const ALL: [Layer; 5] = [
        Layer::Track,
        Layer::Path,
        Layer::Dmpc,
        Layer::Reactive,
        Layer::None,
    ];

    pub fn code(self) -> u8 {
        match self {
            Layer::Track => 0,
            Layer::Path => 1,
            Layer::Dmpc => 2,
            Layer::Reactive => 3,
            Layer::None => 4,
        }
    }

    pub fn from_code(code: u8) -> Option<Self> {
        Layer::ALL.into_iter().find(|l| l.code() == code)
    }

    pub fn name(self) -> &'static str {
        match self {
            Layer::Track => "track",
            Layer::Path => "path",
            Layer::Dmpc => "dmpc",
            Layer::Reactive => "reactive",
            Layer::None => "none",
        }
    }
}

/// An object at one instant: circle of `radius_m` at `position` \[m\] moving with
/// `velocity` [m/s]. UAVs carry radius 0 (R_s is the separation they keep).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObjectSnapshot {
    /// Unique among every UAV and obstacle of a scenario.
    pub id: u32,
    pub kind: ObjectKind,
    pub position: Point2<f64>,
    pub velocity: Vector2<f64>,
    pub radius_m: f64,
}

impl ObjectSnapshot {
    /// Surface distance \[m\] from a point: centre distance − radius (negative inside).
    pub fn distance_from(&self, p: &Point2<f64>) -> f64 {
        (self.position - p).norm() - self.radius_m
    }

    /// Non-cooperative objects cannot react; neighbour UAVs can.
    pub fn cooperative(&self) -> bool {
        self.kind == ObjectKind::Uav
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn codes_round_trip() {
        for l in Layer::ALL {
            assert_eq!(Layer::from_code(l.code()), Some(l));
        }
        for k in [ObjectKind::Static, ObjectKind::Dynamic, ObjectKind::Uav] {
            assert_eq!(ObjectKind::from_code(k.code()), Some(k));
        }
        assert_eq!(Layer::from_code(9), None);
        assert_eq!(ObjectKind::from_code(3), None);
    }

    #[test]
    fn surface_distance() {
        let o = ObjectSnapshot {
            id: 1,
            kind: ObjectKind::Static,
            position: Point2::new(3.0, 4.0),
            velocity: Vector2::zeros(),
            radius_m: 2.0,
        };
        assert!((o.distance_from(&Point2::origin()) - 3.0).abs() < 1e-12);
    }
}
