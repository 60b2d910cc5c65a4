//! [`neighbour_range_m`]: a neighbour farther than it, whatever its bearing,
//! heading or turn, changes nothing in the controller's answer; a closer one on a
//! collision course gets a half-plane.

mod common;

use std::f64::consts::PI;

use common::Setup;
use hcas_core::intent::Intent;
use hcas_core::kinematics::UavState;
use hcas_core::Layer;
use hcas_dmpc_controller::{neighbour_range_m, DmpcInputs, DmpcOutput};
use hcas_test_support::straight_path;
use nalgebra::Point2;

/// The neighbour's intent of step 0 from `state`, flying `turn_rad_s` throughout.
fn intent(setup: &Setup, id: u32, state: UavState, turn_rad_s: f64) -> Intent {
    let controls = vec![turn_rad_s; 60];
    Intent {
        uav_id: id,
        step: 0,
        layer: Layer::Track,
        dt_s: setup.vehicle.period_s,
        speed_m_s: setup.vehicle.speed_m_s,
        state,
        predicted: setup.vehicle.rollout(&state, &controls),
        controls,
    }
}

fn solve(setup: &Setup, neighbours: &[Intent]) -> DmpcOutput {
    let path = straight_path(Point2::new(0.0, 0.0), 0.0, setup.vehicle.step_length_m());
    setup.controller().solve(&DmpcInputs {
        step: 1,
        state: UavState::new(0.0, 0.0, 0.0),
        applied_input_rad_s: 0.0,
        reference: &path,
        neighbours,
        obstacles: &[],
    })
}

#[test]
fn the_paper_range_follows_from_the_horizon_and_the_tilt() {
    let s = Setup::paper();
    let range = neighbour_range_m(&s.dmpc, &s.regions, &s.vehicle, s.vehicle.speed_m_s);
    // (R_s + 20 m + 2·19 m/s·3 s) / cos 75° + (19 + 19) m/s · 3 s.
    let expected = (30.0 + 20.0 + 114.0) / 1.309f64.cos() + 114.0;
    assert!((range - expected).abs() < 1e-9, "{range}");
}

#[test]
fn neighbours_beyond_the_range_change_nothing() {
    let s = Setup::paper();
    let range = neighbour_range_m(&s.dmpc, &s.regions, &s.vehicle, s.vehicle.speed_m_s);
    let alone = solve(&s, &[]);
    let mut far = Vec::new();
    for b in 0..24u32 {
        let bearing = b as f64 * PI / 12.0;
        let d = range + 2.0;
        for (k, (offset, turn)) in [(0.0, 0.0), (0.3, 0.6), (-0.3, -0.6), (PI, 0.0)]
            .into_iter()
            .enumerate()
        {
            // At step 0 one step short of (d, bearing), heading at the UAV (± a
            // little, or away): at step 1 it is d off.
            let heading = bearing + PI + offset;
            let at_1 = Point2::new(d * bearing.cos(), d * bearing.sin());
            let state = UavState::new(
                at_1.x - s.vehicle.step_length_m() * heading.cos(),
                at_1.y - s.vehicle.step_length_m() * heading.sin(),
                heading,
            );
            let i = intent(&s, 10 + 4 * b + k as u32, state, turn);
            assert!(i.position_at(1).coords.norm() > range);
            far.push(i);
        }
    }
    let with_far = solve(&s, &far);
    assert_eq!(with_far.constrained_neighbours, 0);
    assert_eq!(
        (&with_far.controls, &with_far.predicted, with_far.valid),
        (&alone.controls, &alone.predicted, alone.valid)
    );
    // Head-on 150 m ahead: a half-plane.
    let near = [intent(&s, 99, UavState::new(152.0, 0.0, PI), 0.0)];
    assert_eq!(solve(&s, &near).constrained_neighbours, 1);
}
