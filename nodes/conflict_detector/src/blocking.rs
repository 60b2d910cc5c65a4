//! The outer flag of a static obstacle that blocks the reference path ahead (see the
//! crate doc), long before it is close.

use hcas_core::conflict::Conflict;
use hcas_core::regions::{Region, RegionParams};
use hcas_core::{ObjectSnapshot, VehicleParams};

use crate::detect::DetectorInputs;
use crate::params::DetectorParams;

/// A static obstacle beyond R_m whose surface comes within R_s + `path_margin_m` of
/// the reference path ahead; reported in region Ω_o (even from up to R_d away).
pub(crate) fn blocking(
    inputs: &DetectorInputs,
    o: &ObjectSnapshot,
    distance: f64,
    params: &DetectorParams,
    regions: &RegionParams,
    vehicle: &VehicleParams,
) -> Option<Conflict> {
    let path = inputs.reference;
    let s0 = path.project(&inputs.own.position()).s_m;
    let (centre, ahead) = path.closest_ahead(s0, params.path_check_length_m, &o.position);
    let best = centre - o.radius_m;
    (best <= regions.radius_safe_m + params.path_margin_m).then(|| Conflict {
        object_id: o.id,
        kind: o.kind,
        region: Region::Outer,
        distance_m: distance,
        predicted_min_distance_m: best,
        time_to_min_s: ahead / vehicle.speed_m_s,
        blocks_path: true,
    })
}

#[cfg(test)]
mod tests {
    use crate::detect::tests::run;
    use hcas_core::{ObjectKind, ObjectSnapshot, UavState};
    use nalgebra::{Point2, Vector2};

    #[test]
    fn static_obstacle_on_the_path_ahead_raises_outer_from_afar() {
        let own = UavState::new(0.0, 0.0, 0.0);
        let building = |x: f64, y: f64| ObjectSnapshot {
            id: 101,
            kind: ObjectKind::Static,
            position: Point2::new(x, y),
            velocity: Vector2::zeros(),
            radius_m: 15.0,
        };
        // Centre 110 m ahead, 20 m off the path: surface 5 m from the path, 96 m from the
        // UAV (beyond R_o): the path is blocked, an outer conflict.
        let s = run(own, &[], &[building(110.0, 20.0)]);
        assert!(s.outer && !s.middle && !s.inner, "{s:?}");
        assert!(s.conflicts[0].blocks_path);
        assert!((s.conflicts[0].predicted_min_distance_m - 5.0).abs() < 0.05);
        // Far from the path: nothing.
        assert!(!run(own, &[], &[building(110.0, 80.0)]).any());
        // Behind the UAV: nothing (only the path ahead is checked).
        assert!(!run(own, &[], &[building(-110.0, 20.0)]).any());
    }
}
