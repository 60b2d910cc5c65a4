//! Closed loop, in process: every UAV runs its own DMPC at every step from step
//! 1 on, using the others' intents of step k − 1, and the separation is sampled
//! ten times per step along the flown RK2 arcs.

mod common;

use std::f64::consts::{FRAC_PI_2, PI};

use common::{fly, Agent, Flight, Setup};
use hcas_core::kinematics::UavState;
use hcas_test_support::straight_path;
use nalgebra::Point2;

const SUBSTEPS: usize = 10;

fn agent(setup: &Setup, id: u32, x: f64, y: f64, heading: f64) -> Agent {
    Agent {
        id,
        state: UavState::new(x, y, heading),
        path: straight_path(Point2::new(x, y), heading, setup.vehicle.step_length_m()),
        controller: setup.controller(),
        applied_rad_s: 0.0,
    }
}

fn check(name: &str, flight: &Flight, setup: &Setup) {
    println!("{name}: {flight:?}");
    assert_eq!(flight.invalid_outputs, 0, "{name}: invalid outputs");
    assert!(
        flight.min_separation_m > setup.regions.radius_safe_m,
        "{name}: min separation {:.2} m ≤ R_s",
        flight.min_separation_m
    );
    assert!(flight.max_abs_input_rad_s <= setup.vehicle.max_heading_rate_rad_s);
    // Every UAV is back on its path once the encounter is over.
    for (i, e) in flight.final_cross_track_m.iter().enumerate() {
        assert!(*e < 2.0, "{name}: UAV {i} ends {e:.2} m off its path");
    }
}

#[test]
fn head_on_exactly_collinear_both_turn_right() {
    let setup = Setup::paper();
    let mut agents = vec![
        agent(&setup, 1, -200.0, 0.0, 0.0),
        agent(&setup, 2, 200.0, 0.0, PI),
    ];
    let flight = fly(&mut agents, &[], 300, SUBSTEPS, &setup);
    check("head-on collinear", &flight, &setup);
    // The symmetry is broken deterministically: each passes the other on its
    // left, i.e. both swerve to their right (UAV 1 flies +x: right is −y); to the
    // left only the overshoot of the way back (2.0 m measured with the 20 m
    // neighbour margin).
    assert!(
        flight.min_cross_track_m[0] < -5.0 && flight.max_cross_track_m[0] < 3.0,
        "{flight:?}"
    );
    assert!(
        flight.min_cross_track_m[1] < -5.0 && flight.max_cross_track_m[1] < 3.0,
        "{flight:?}"
    );
}

#[test]
fn head_on_with_a_lateral_offset() {
    let setup = Setup::paper();
    for offset in [-3.0, 0.5, 8.0] {
        let mut agents = vec![
            agent(&setup, 1, -200.0, 0.0, 0.0),
            agent(&setup, 2, 200.0, offset, PI),
        ];
        let flight = fly(&mut agents, &[], 300, SUBSTEPS, &setup);
        check(&format!("head-on offset {offset} m"), &flight, &setup);
    }
}

#[test]
fn crossing_at_ninety_degrees() {
    let setup = Setup::paper();
    let mut agents = vec![
        agent(&setup, 1, -200.0, 0.0, 0.0),
        agent(&setup, 2, 0.0, -200.0, FRAC_PI_2),
    ];
    let flight = fly(&mut agents, &[], 300, SUBSTEPS, &setup);
    check("90° crossing", &flight, &setup);
}

#[test]
fn four_uavs_swap_across_a_300_m_circle() {
    let setup = Setup::paper();
    let mut agents: Vec<Agent> = (0..4)
        .map(|i| {
            let a = FRAC_PI_2 * i as f64;
            agent(&setup, i + 1, 300.0 * a.cos(), 300.0 * a.sin(), a + PI)
        })
        .collect();
    let flight = fly(&mut agents, &[], 400, SUBSTEPS, &setup);
    check("four-way swap", &flight, &setup);
}

#[test]
fn building_dead_ahead_is_passed_on_the_right() {
    let setup = Setup::paper();
    let mut agents = vec![agent(&setup, 1, -300.0, 0.0, 0.0)];
    let building = [hcas_core::ObjectSnapshot {
        id: 50,
        kind: hcas_core::ObjectKind::Static,
        position: Point2::new(0.0, 0.0),
        velocity: nalgebra::Vector2::zeros(),
        radius_m: 15.0,
    }];
    let flight = fly(&mut agents, &building, 300, SUBSTEPS, &setup);
    println!("building dead ahead: {flight:?}");
    assert_eq!(flight.invalid_outputs, 0);
    assert!(
        flight.min_obstacle_distance_m > setup.regions.radius_safe_m,
        "surface distance {:.2} m ≤ R_s",
        flight.min_obstacle_distance_m
    );
    // Exactly on the line through its centre: the tilted normal picks the right
    // (≥ 30 m right of the path; on the left at most the few metres of overshoot
    // when the 3 s horizon (N = 30) steers back onto the path: 4.0 m measured).
    assert!(
        flight.min_cross_track_m[0] < -30.0 && flight.max_cross_track_m[0] < 5.0,
        "{flight:?}"
    );
    assert!(flight.final_cross_track_m[0] < 2.0);
}
