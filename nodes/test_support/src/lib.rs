//! Fixtures that the tests of several hcas crates share: the paper's vehicle and
//! regions, reference paths, intents and obstacles. A dev-dependency only
//! (`[dev-dependencies] hcas_test_support.workspace = true`); it depends on
//! `hcas_core` alone. (`hcas_core`'s own unit tests cannot use it: they would see a
//! second copy of `hcas_core`'s types.)

use hcas_core::intent::Intent;
use hcas_core::path::ClosedPath;
use hcas_core::regions::RegionParams;
use hcas_core::{Layer, ObjectKind, ObjectSnapshot, UavState, VehicleParams};
use nalgebra::{Point2, Vector2};

/// The paper's UAV: 19 m/s, ω_max = 0.6 rad/s, T = 0.1 s.
pub const VEHICLE: VehicleParams = VehicleParams {
    speed_m_s: 19.0,
    max_heading_rate_rad_s: 0.6,
    period_s: 0.1,
};

/// The paper's regions: R_s 30 m, R_i 55 m, R_m 70 m, R_o 80 m, R_d 100 m.
pub const REGIONS: RegionParams = RegionParams {
    radius_safe_m: 30.0,
    radius_inner_m: 55.0,
    radius_middle_m: 70.0,
    radius_outer_m: 80.0,
    radius_detect_m: 100.0,
};

/// A 10 km × 2 km loop whose bottom edge, the x axis, is flown eastwards (sampled
/// at V·T = 1.9 m).
pub fn line() -> ClosedPath {
    let v = [
        [-5000.0, 0.0],
        [5000.0, 0.0],
        [5000.0, 2000.0],
        [-5000.0, 2000.0],
    ];
    ClosedPath::from_polygon(&v.map(|p| Point2::new(p[0], p[1])), 1.9).unwrap()
}

/// A closed path whose first edge is the 6 km straight line through `through`
/// in direction `heading`, the rest of the loop lying to its right.
pub fn straight_path(through: Point2<f64>, heading: f64, spacing_m: f64) -> ClosedPath {
    let d = Vector2::new(heading.cos(), heading.sin());
    let right = Vector2::new(d.y, -d.x);
    let vertices = [
        through - d * 3000.0,
        through + d * 3000.0,
        through + d * 3000.0 + right * 600.0,
        through - d * 3000.0 + right * 600.0,
    ];
    ClosedPath::from_polygon(&vertices, spacing_m).unwrap()
}

/// The intent UAV `id` sends at step k from `state`, flying `controls` (of
/// `layer`), with [`VEHICLE`].
pub fn intent_of(id: u32, k: u64, layer: Layer, state: UavState, controls: Vec<f64>) -> Intent {
    Intent {
        uav_id: id,
        step: k,
        layer,
        dt_s: VEHICLE.period_s,
        speed_m_s: VEHICLE.speed_m_s,
        state,
        predicted: VEHICLE.rollout(&state, &controls),
        controls,
    }
}

/// A sensed object of `kind` at rest at (x, y).
pub fn object(id: u32, kind: ObjectKind, x: f64, y: f64, radius_m: f64) -> ObjectSnapshot {
    ObjectSnapshot {
        id,
        kind,
        position: Point2::new(x, y),
        velocity: Vector2::zeros(),
        radius_m,
    }
}

/// A static obstacle (a building) at (x, y).
pub fn building(id: u32, x: f64, y: f64, radius_m: f64) -> ObjectSnapshot {
    object(id, ObjectKind::Static, x, y, radius_m)
}
