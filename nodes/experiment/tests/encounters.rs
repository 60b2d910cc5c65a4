//! Hand-built encounters flown closed-loop through the full hierarchical stack
//! ([`hcas_stack::stack::UavStack`]: path planner → conflict detector → DMPC and
//! reactive guard → arbiter) with the parameters of `params/paper.yaml`: head-on
//! pair, 90° crossing, overtaking a slow intruder, a building on the path, three
//! UAVs converging on one point at once, a bird crossing on an erratic course.
//!
//! Each UAV flies its own long straight reference (one edge of a 10 km closed
//! loop, so the encounter happens far from any corner). Intents are exchanged at
//! k − 1 as in the runner, every obstacle within R_d is sensed every cycle
//! (deterministic sensing), and the vehicles move with the RK2 unicycle. Asserted
//! in every encounter: centre distance between UAVs and surface distance to every
//! obstacle > R_s at every step and at ten sub-samples between steps; every applied
//! |u| ≤ ω_max and finite; some avoiding layer engaged (the encounter was a real
//! conflict: tracking alone would have collided, checked by flying it with the
//! `track_only` policy); and every UAV back within 5 m of its path at the end.
//! Frames: planar ENU [m], headings [rad] from +x counter-clockwise.

use std::f64::consts::PI;
use std::path::Path;

use hcas_core::intent::Intent;
use hcas_core::params::ParamFile;
use hcas_core::path::ClosedPath;
use hcas_core::{Layer, ObjectKind, ObjectSnapshot, UavState, VehicleParams};
use hcas_stack::stack::{neighbour_intents, own_intent, StackInputs, UavStack};
use hcas_stack::{FleetParams, Policy};
use nalgebra::{Point2, Vector2};

/// A UAV of an encounter: where it starts and which way it flies (its reference
/// is the straight line through the start along the heading).
struct Flyer {
    id: u32,
    start: Point2<f64>,
    heading_rad: f64,
}

/// A moving obstacle: position at step k from the initial position and a heading
/// law (speed constant).
struct Mover {
    id: u32,
    radius_m: f64,
    start: Point2<f64>,
    speed_m_s: f64,
    /// Heading [rad] as a function of time [s].
    heading: fn(f64) -> f64,
}

struct Encounter {
    flyers: Vec<Flyer>,
    buildings: Vec<(u32, Point2<f64>, f64)>,
    movers: Vec<Mover>,
    steps: u64,
}

struct Outcome {
    /// Smallest UAV–UAV centre distance and UAV–obstacle surface distance [m].
    min_uav_m: f64,
    min_obstacle_m: f64,
    /// Largest |u| applied [rad/s]; false if any command was not finite.
    max_abs_u: f64,
    finite: bool,
    /// Steps on which a layer other than TRACK flew.
    avoiding_steps: u64,
    /// Largest distance of a UAV from its own path at the end [m].
    final_cross_track_m: f64,
}

fn params(policy: Policy, ids: &[u32]) -> FleetParams {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let files = [ParamFile::load(&root.join("params/paper.yaml")).unwrap()];
    let mut p = FleetParams::resolve(&files, &[], ids).unwrap();
    for u in &mut p.uavs {
        u.policy = policy;
    }
    p
}

/// The straight reference through `start` along `heading_rad`: one edge of a
/// 10 km × 2 km closed loop lying to the left.
fn line(start: Point2<f64>, heading_rad: f64, spacing_m: f64) -> ClosedPath {
    let d = Vector2::new(heading_rad.cos(), heading_rad.sin());
    let n = Vector2::new(-d.y, d.x);
    let v = [
        start - 5000.0 * d,
        start + 5000.0 * d,
        start + 5000.0 * d + 2000.0 * n,
        start - 5000.0 * d + 2000.0 * n,
    ];
    ClosedPath::from_polygon(&v, spacing_m).unwrap()
}

fn mover_at(m: &Mover, t_s: f64, dt_s: f64) -> (Point2<f64>, Vector2<f64>) {
    // Integrate the heading law with the sim's period (midpoint rule).
    let steps = (t_s / dt_s).round() as u64;
    let mut p = m.start;
    for k in 0..steps {
        let h = (m.heading)((k as f64 + 0.5) * dt_s);
        p += m.speed_m_s * dt_s * Vector2::new(h.cos(), h.sin());
    }
    let h = (m.heading)(t_s);
    (p, m.speed_m_s * Vector2::new(h.cos(), h.sin()))
}

fn fly(e: &Encounter, policy: Policy) -> Outcome {
    let ids: Vec<u32> = e.flyers.iter().map(|f| f.id).collect();
    let p = params(policy, &ids);
    let v: VehicleParams = p.sim.vehicle;
    let r_s = p.sim.regions.radius_safe_m;
    let r_d = p.sim.regions.radius_detect_m;
    let paths: Vec<ClosedPath> = e
        .flyers
        .iter()
        .map(|f| line(f.start, f.heading_rad, v.step_length_m()))
        .collect();
    let mut stacks: Vec<UavStack> = e
        .flyers
        .iter()
        .zip(&paths)
        .zip(&p.uavs)
        .map(|((f, path), up)| UavStack::new(f.id, path.clone(), up.clone()).unwrap())
        .collect();
    let mut states: Vec<UavState> = e
        .flyers
        .iter()
        .map(|f| UavState::new(f.start.x, f.start.y, f.heading_rad))
        .collect();
    let mut last_u = vec![0.0; states.len()];
    let mut intents: Vec<Intent> = Vec::new();
    let mut out = Outcome {
        min_uav_m: f64::INFINITY,
        min_obstacle_m: f64::INFINITY,
        max_abs_u: 0.0,
        finite: true,
        avoiding_steps: 0,
        final_cross_track_m: 0.0,
    };
    let obstacles = |k: u64| -> Vec<ObjectSnapshot> {
        let t = k as f64 * v.period_s;
        e.buildings
            .iter()
            .map(|&(id, c, r)| ObjectSnapshot {
                id,
                kind: ObjectKind::Static,
                position: c,
                velocity: Vector2::zeros(),
                radius_m: r,
            })
            .chain(e.movers.iter().map(|m| {
                let (position, velocity) = mover_at(m, t, v.period_s);
                ObjectSnapshot {
                    id: m.id,
                    kind: ObjectKind::Dynamic,
                    position,
                    velocity,
                    radius_m: m.radius_m,
                }
            }))
            .collect()
    };
    for k in 0..e.steps {
        let world = obstacles(k);
        let mut commands = Vec::with_capacity(states.len());
        let mut next = Vec::with_capacity(states.len());
        for (i, stack) in stacks.iter_mut().enumerate() {
            let detections: Vec<ObjectSnapshot> = world
                .iter()
                .filter(|o| o.distance_from(&states[i].position()) <= r_d)
                .copied()
                .collect();
            let o = stack.step(&StackInputs {
                step: k,
                state: &states[i],
                last_heading_rate_rad_s: last_u[i],
                detections: &detections,
                own_intent: own_intent(&intents, stack.id, k),
                neighbour_intents: &neighbour_intents(&intents, stack.id),
            });
            let u = o.decision.command.heading_rate_rad_s;
            out.finite &= u.is_finite();
            out.max_abs_u = out.max_abs_u.max(u.abs());
            if o.decision.command.layer != Layer::Track {
                out.avoiding_steps += 1;
            }
            commands.push(u);
            next.push(o.intent);
        }
        intents = next;
        // Advance, checking separation at ten sub-samples of the step.
        let world_next = obstacles(k + 1);
        let new_states: Vec<UavState> = states
            .iter()
            .zip(&commands)
            .map(|(s, &u)| v.step(s, u))
            .collect();
        for sub in 1..=10 {
            let f = sub as f64 / 10.0;
            let at: Vec<Point2<f64>> = states
                .iter()
                .zip(&commands)
                .map(|(s, &u)| {
                    let dt = VehicleParams {
                        period_s: v.period_s * f,
                        ..v
                    };
                    dt.step(s, u).position()
                })
                .collect();
            for i in 0..at.len() {
                for j in (i + 1)..at.len() {
                    out.min_uav_m = out.min_uav_m.min((at[i] - at[j]).norm());
                }
                for (o0, o1) in world.iter().zip(&world_next) {
                    let c = o0.position + (o1.position - o0.position) * f;
                    out.min_obstacle_m = out.min_obstacle_m.min((at[i] - c).norm() - o0.radius_m);
                }
            }
        }
        states = new_states;
        last_u = commands;
    }
    out.final_cross_track_m = states
        .iter()
        .zip(&paths)
        .map(|(s, path)| path.distance(&s.position()))
        .fold(0.0, f64::max);
    assert!(r_s > 0.0);
    out
}

/// Flies the encounter with the hierarchical stack and asserts the outcome; also
/// checks that tracking alone would have violated R_s (the encounter is real).
fn assert_resolved(name: &str, e: &Encounter) -> Outcome {
    let r_s = 30.0;
    let omega = 0.6;
    let blind = fly(e, Policy::TrackOnly);
    assert!(
        blind.min_uav_m.min(blind.min_obstacle_m) <= r_s,
        "{name}: not a conflict without avoidance (min {:.1} / {:.1} m)",
        blind.min_uav_m,
        blind.min_obstacle_m
    );
    let o = fly(e, Policy::Hierarchical);
    println!(
        "{name}: min UAV–UAV {:.2} m, min UAV–obstacle {:.2} m, max |u| {:.3}, avoiding steps {}, final cross-track {:.2} m",
        o.min_uav_m, o.min_obstacle_m, o.max_abs_u, o.avoiding_steps, o.final_cross_track_m
    );
    assert!(o.finite, "{name}: a command was not finite");
    assert!(o.max_abs_u <= omega + 1e-12, "{name}: |u| {}", o.max_abs_u);
    assert!(o.min_uav_m > r_s, "{name}: UAV–UAV {:.2} m", o.min_uav_m);
    assert!(
        o.min_obstacle_m > r_s,
        "{name}: UAV–obstacle {:.2} m",
        o.min_obstacle_m
    );
    assert!(o.avoiding_steps > 0, "{name}: no layer avoided");
    assert!(
        o.final_cross_track_m < 5.0,
        "{name}: not back on the path ({:.1} m)",
        o.final_cross_track_m
    );
    o
}

fn flyer(id: u32, x: f64, y: f64, heading_rad: f64) -> Flyer {
    Flyer {
        id,
        start: Point2::new(x, y),
        heading_rad,
    }
}

#[test]
fn head_on_pair() {
    let e = Encounter {
        flyers: vec![flyer(1, -400.0, 0.0, 0.0), flyer(2, 400.0, 0.0, PI)],
        buildings: vec![],
        movers: vec![],
        steps: 600,
    };
    assert_resolved("head-on", &e);
}

#[test]
fn crossing_at_ninety_degrees() {
    let e = Encounter {
        flyers: vec![flyer(1, -400.0, 0.0, 0.0), flyer(2, 0.0, -400.0, PI / 2.0)],
        buildings: vec![],
        movers: vec![],
        steps: 600,
    };
    assert_resolved("crossing", &e);
}

#[test]
fn overtaking_a_slow_intruder() {
    // An intruder 150 m ahead on the path flying the same way at 7 m/s.
    let e = Encounter {
        flyers: vec![flyer(1, -400.0, 0.0, 0.0)],
        buildings: vec![],
        movers: vec![Mover {
            id: 201,
            radius_m: 5.0,
            start: Point2::new(-250.0, 0.0),
            speed_m_s: 7.0,
            heading: |_| 0.0,
        }],
        steps: 700,
    };
    assert_resolved("overtaking", &e);
}

#[test]
fn building_on_the_path() {
    let e = Encounter {
        flyers: vec![flyer(1, -400.0, 0.0, 0.0)],
        buildings: vec![(101, Point2::new(0.0, 0.0), 15.0)],
        movers: vec![],
        steps: 600,
    };
    let o = assert_resolved("building", &e);
    assert!(o.min_obstacle_m < 80.0, "the detour should stay close");
}

#[test]
fn three_uavs_converging_at_once() {
    // Three UAVs 400 m from the origin, 120° apart, all heading for it: they would
    // meet there at the same instant.
    let flyers = (0..3)
        .map(|i| {
            let a = 2.0 * PI * i as f64 / 3.0;
            flyer(i + 1, 400.0 * a.cos(), 400.0 * a.sin(), a + PI)
        })
        .collect();
    let e = Encounter {
        flyers,
        buildings: vec![],
        movers: vec![],
        steps: 700,
    };
    assert_resolved("three converging", &e);
}

#[test]
fn bird_crossing_on_an_erratic_course() {
    // A bird at 9 m/s crossing the UAV's path from the right, weaving ±0.5 rad with
    // a 4 s period, timed to be on the path when the UAV gets there.
    let e = Encounter {
        flyers: vec![flyer(1, -400.0, 0.0, 0.0)],
        buildings: vec![],
        movers: vec![Mover {
            id: 204,
            radius_m: 2.0,
            start: Point2::new(0.0, -190.0),
            speed_m_s: 9.0,
            heading: |t| PI / 2.0 + 0.5 * (2.0 * PI * t / 4.0).sin(),
        }],
        steps: 700,
    };
    assert_resolved("bird", &e);
}
