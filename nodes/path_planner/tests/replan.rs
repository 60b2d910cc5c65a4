//! Closed-loop tests of the outer layer: a UAV at V = 19 m/s tracks its reference
//! with PLOS (ω_max = 0.6 rad/s) while the planner replans around static buildings
//! it senses within R_d = 100 m (surface distance). Only the outer layer acts
//! (no DMPC, no reactive guard). Parameters come from `params/paper.yaml`.
//!
//! Each scenario prints its minimum separation and path-length overhead
//! (`cargo test -p hcas_path_planner --test replan -- --nocapture`).

use std::f64::consts::PI;
use std::path::Path;

use hcas_core::kinematics::{UavState, VehicleParams};
use hcas_core::params::{ParamFile, ParamSet};
use hcas_core::path::ClosedPath;
use hcas_core::plos::{self, PlosParams};
use hcas_core::regions::RegionParams;
use hcas_core::{ObjectKind, ObjectSnapshot};
use hcas_path_planner::{Detour, Outcome, PathPlanner, PlannerParams};
use nalgebra::{Point2, Vector2};

struct Setup {
    vehicle: VehicleParams,
    regions: RegionParams,
    plos: PlosParams,
    planner: PlannerParams,
}

fn setup() -> Setup {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/paper.yaml");
    let params = ParamSet::resolve(&[ParamFile::load(&file).unwrap()], "/uav1/path_planner");
    Setup {
        vehicle: VehicleParams::from_params(&params).unwrap(),
        regions: RegionParams::from_params(&params).unwrap(),
        plos: PlosParams::from_params(&params).unwrap(),
        planner: PlannerParams::from_params(&params).unwrap(),
    }
}

fn building(id: u32, x: f64, y: f64, radius_m: f64) -> ObjectSnapshot {
    ObjectSnapshot {
        id,
        kind: ObjectKind::Static,
        position: Point2::new(x, y),
        velocity: Vector2::zeros(),
        radius_m,
    }
}

/// What a closed-loop flight measured.
struct Flight {
    /// Smallest surface distance to any building, sampled 10× per step [m].
    min_separation_m: f64,
    /// Distance flown / original-path arc length progressed − 1, over the flight.
    overhead: f64,
    max_abs_u: f64,
    /// Every detour planned, with the obstacles known when it was planned.
    detours: Vec<(Detour, Vec<ObjectSnapshot>)>,
    outcomes: Vec<Outcome>,
    final_revision: u32,
    /// Largest |cross-track| from the original path over the last `tail_steps` [m].
    tail_cross_track_m: f64,
    /// Step of the last return to the original path.
    rejoined_at: Option<usize>,
}

/// A sensor that sees each object within R_d with `probability` per step
/// (a fixed pseudo-random sequence, so every run is the same).
struct Sensor {
    probability: f64,
    state: u64,
}

impl Sensor {
    fn sees(&mut self) -> bool {
        self.state = self
            .state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.state >> 11) as f64 / (1u64 << 53) as f64) < self.probability
    }
}

/// Flies `steps` of PLOS tracking of the planner's reference.
fn fly(
    s: &Setup,
    path: &ClosedPath,
    start: UavState,
    world: &[ObjectSnapshot],
    (steps, tail_steps): (usize, usize),
    detect_probability: f64,
) -> Flight {
    let mut planner = PathPlanner::new(path.clone(), s.planner, s.vehicle, s.regions.radius_safe_m);
    let mut sensor = Sensor {
        probability: detect_probability,
        state: 7,
    };
    let mut state = start;
    let separation = |p: &Point2<f64>| {
        world
            .iter()
            .map(|o| o.distance_from(p))
            .fold(f64::INFINITY, f64::min)
    };
    let mut f = Flight {
        min_separation_m: separation(&state.position()),
        overhead: 0.0,
        max_abs_u: 0.0,
        detours: Vec::new(),
        outcomes: Vec::new(),
        final_revision: 0,
        tail_cross_track_m: 0.0,
        rejoined_at: None,
    };
    let mut progress = 0.0;
    let mut s_prev = path.project(&state.position()).s_m;
    for k in 0..steps {
        let sensed: Vec<ObjectSnapshot> = world
            .iter()
            .filter(|o| o.distance_from(&state.position()) <= s.regions.radius_detect_m)
            .filter(|_| sensor.sees())
            .copied()
            .collect();
        let outcome = planner.update(&state, &sensed).outcome;
        match outcome {
            Outcome::Clear => {}
            Outcome::Replanned => {
                let known = planner.known_obstacles().copied().collect();
                f.detours.push((planner.detour().unwrap().clone(), known));
            }
            Outcome::Rejoined => f.rejoined_at = Some(k),
            Outcome::Blocked { .. } => {}
        }
        if outcome != Outcome::Clear {
            f.outcomes.push(outcome);
        }
        let u = plos::heading_rate(&state, planner.reference(), &s.plos, &s.vehicle);
        assert!(u.is_finite());
        f.max_abs_u = f.max_abs_u.max(u.abs());
        for j in 1..=10 {
            let p = s
                .vehicle
                .step_for(&state, u, s.vehicle.period_s * j as f64 / 10.0)
                .position();
            f.min_separation_m = f.min_separation_m.min(separation(&p));
        }
        state = s.vehicle.step(&state, u);
        let proj = path.project(&state.position());
        let mut ds = proj.s_m - s_prev;
        if ds < -path.length_m() / 2.0 {
            ds += path.length_m();
        }
        progress += ds;
        s_prev = proj.s_m;
        if k >= steps - tail_steps {
            f.tail_cross_track_m = f.tail_cross_track_m.max(proj.cross_track_m.abs());
        }
    }
    f.final_revision = planner.revision();
    f.overhead = (steps as f64 * s.vehicle.step_length_m()) / progress - 1.0;
    f
}

/// Curvature and clearance on every sampled point of a detour's spline and of the
/// spline part of its resampled reference; the spline starts at the UAV and ends
/// on the original path, tangent to it.
fn check_detour(s: &Setup, original: &ClosedPath, d: &Detour, known: &[ObjectSnapshot]) {
    let kappa_max = s.vehicle.max_heading_rate_rad_s / s.vehicle.speed_m_s;
    let required = s.regions.radius_safe_m + s.planner.clearance_margin_m;
    let clearance = |p: &Point2<f64>| {
        known
            .iter()
            .map(|o| o.distance_from(p))
            .fold(f64::INFINITY, f64::min)
    };
    for u in d.spline.parameters(0.05).unwrap() {
        let k = d.spline.curvature(u).abs();
        assert!(k <= kappa_max, "κ = {k} at u = {u} (limit {kappa_max})");
        let c = clearance(&d.spline.point(u));
        assert!(c >= required - 1e-9, "clearance {c} m at u = {u}");
    }
    let spline_part = d
        .path
        .points()
        .iter()
        .enumerate()
        .take_while(|(k, _)| *k as f64 * d.path.spacing_m() <= d.spline_end_s_m);
    for (k, q) in spline_part {
        let c = clearance(q);
        assert!(c >= required - 1e-9, "clearance {c} m at path sample {k}");
    }
    let (_, u1) = d.spline.domain();
    let end = d.spline.point(u1);
    assert!((end - original.point_at(d.rejoin_s_m)).norm() < 1e-6);
    let dh = d.spline.heading(u1) - original.heading_at(d.rejoin_s_m);
    assert!(dh.sin().abs() < 1e-9 && dh.cos() > 0.0);
    assert!((d.path.point_at(d.spline_end_s_m) - end).norm() < 0.05);
    assert!(d.min_clearance_m >= required && d.max_curvature_per_m <= kappa_max);
}

fn report(name: &str, s: &Setup, f: &Flight, steps: usize) {
    let flown = steps as f64 * s.vehicle.step_length_m();
    let detours: Vec<String> = f
        .detours
        .iter()
        .map(|(d, _)| {
            format!(
                "{:?} of {:?}, spline {:.0} m, clearance {:.1} m, max κ {:.4}/m",
                d.side, d.obstacle_ids, d.spline_end_s_m, d.min_clearance_m, d.max_curvature_per_m
            )
        })
        .collect();
    println!(
        "{name}: min separation {:.2} m; overhead {:+.1} m over {:.0} m flown ({:+.2} %); \
         max |u| {:.3} rad/s; |e| after rejoining < {:.3} m; detours {detours:?}",
        f.min_separation_m,
        f.overhead * flown / (1.0 + f.overhead),
        flown,
        100.0 * f.overhead,
        f.max_abs_u,
        f.tail_cross_track_m,
    );
}

/// Asserts what every scenario with a building on the path must show.
fn assert_resolved(s: &Setup, path: &ClosedPath, f: &Flight, tail_start: usize) {
    assert!(
        f.min_separation_m > s.regions.radius_safe_m,
        "separation {} m",
        f.min_separation_m
    );
    assert!(f.max_abs_u <= s.vehicle.max_heading_rate_rad_s + 1e-12);
    assert!(!f.detours.is_empty(), "no detour planned");
    for (d, known) in &f.detours {
        check_detour(s, path, d, known);
    }
    let rejoined = f.rejoined_at.expect("never rejoined");
    assert!(
        rejoined < tail_start,
        "rejoined at step {rejoined}, the tail starts at {tail_start}"
    );
    assert!(
        f.tail_cross_track_m < 1.0,
        "tail cross-track {} m",
        f.tail_cross_track_m
    );
    let rejoins = f
        .outcomes
        .iter()
        .filter(|o| **o == Outcome::Rejoined)
        .count();
    assert_eq!(f.final_revision as usize, f.detours.len() + rejoins);
}

/// A 10 km × 2 km loop whose bottom edge, the x axis, is flown eastwards.
fn long_straight(s: &Setup) -> ClosedPath {
    let v = [
        [-5000.0, 0.0],
        [5000.0, 0.0],
        [5000.0, 2000.0],
        [-5000.0, 2000.0],
    ];
    ClosedPath::from_polygon(
        &v.map(|p| Point2::new(p[0], p[1])),
        s.vehicle.step_length_m(),
    )
    .unwrap()
}

/// Flies a scenario with a building on the path, prints and asserts the outcome.
fn resolves(
    name: &str,
    path: &ClosedPath,
    start: UavState,
    world: &[ObjectSnapshot],
    (steps, tail_steps): (usize, usize),
    detect_probability: f64,
) -> Flight {
    let s = setup();
    let f = fly(
        &s,
        path,
        start,
        world,
        (steps, tail_steps),
        detect_probability,
    );
    report(name, &s, &f, steps);
    assert_resolved(&s, path, &f, steps - tail_steps);
    f
}

#[test]
fn building_on_a_straight_path() {
    let s = setup();
    let world = [building(101, 0.0, 0.0, 15.0)];
    let f = resolves(
        "straight, one building",
        &long_straight(&s),
        UavState::new(-400.0, 0.0, 0.0),
        &world,
        (600, 150),
        1.0,
    );
    // Sensed at R_d: planned once, at once.
    assert_eq!(f.detours.len(), 1);
    assert!(f.overhead < 0.05);
}

#[test]
fn building_on_a_straight_path_sensed_intermittently() {
    let s = setup();
    let world = [building(101, 0.0, 0.0, 15.0)];
    let f = resolves(
        "straight, one building, seen 30 % of the steps",
        &long_straight(&s),
        UavState::new(-400.0, 0.0, 0.0),
        &world,
        (600, 150),
        0.3,
    );
    // The building is remembered between sightings: still a single detour.
    assert_eq!(f.detours.len(), 1);
}

#[test]
fn two_buildings_close_together() {
    let s = setup();
    // The second is sensed only once the detour round the first is under way.
    let world = [
        building(101, 0.0, 0.0, 15.0),
        building(102, 70.0, 5.0, 15.0),
    ];
    let f = resolves(
        "straight, two buildings 70 m apart",
        &long_straight(&s),
        UavState::new(-400.0, 0.0, 0.0),
        &world,
        (650, 150),
        1.0,
    );
    assert!(f.detours.iter().any(|(d, _)| d.obstacle_ids.contains(&102)));
}

#[test]
fn building_on_a_circle() {
    let s = setup();
    let r = 150.0;
    let v: Vec<_> = (0..2000)
        .map(|i| 2.0 * PI * i as f64 / 2000.0)
        .map(|a| Point2::new(r * a.cos(), r * a.sin()))
        .collect();
    let path = ClosedPath::from_polygon(&v, s.vehicle.step_length_m()).unwrap();
    let a0 = -2.0 * PI / 3.0;
    let start = UavState::new(r * a0.cos(), r * a0.sin(), a0 + PI / 2.0);
    resolves(
        "circle r = 150 m, counter-clockwise",
        &path,
        start,
        &[building(101, r, 0.0, 15.0)],
        (500, 100),
        1.0,
    );
}

#[test]
fn building_on_a_rounded_corner() {
    let s = setup();
    let v = [[0.0, 0.0], [1000.0, 0.0], [1000.0, 1000.0], [0.0, 1000.0]];
    let corner = 60.0;
    let path = ClosedPath::rounded_polygon(
        &v.map(|p| Point2::new(p[0], p[1])),
        corner,
        s.vehicle.step_length_m(),
    )
    .unwrap();
    // On the midpoint of the corner arc at (1000, 0), whose centre is (940, 60).
    let a = -PI / 4.0;
    resolves(
        "rounded 90° corner r = 60 m",
        &path,
        UavState::new(500.0, 0.0, 0.0),
        &[building(
            101,
            940.0 + corner * a.cos(),
            60.0 + corner * a.sin(),
            15.0,
        )],
        (650, 100),
        1.0,
    );
}

#[test]
fn building_beside_the_path_is_left_alone() {
    let s = setup();
    // Surface 45 m from the path: beyond R_s + path margin (35 m), inside R_d.
    let world = [building(101, 0.0, 60.0, 15.0)];
    let steps = 500;
    let f = fly(
        &s,
        &long_straight(&s),
        UavState::new(-400.0, 0.0, 0.0),
        &world,
        (steps, steps),
        1.0,
    );
    report("building beside the path", &s, &f, steps);
    assert!(f.detours.is_empty() && f.outcomes.is_empty() && f.final_revision == 0);
    assert!(f.max_abs_u == 0.0 && f.overhead.abs() < 1e-9 && f.tail_cross_track_m < 1e-9);
    assert!((f.min_separation_m - 45.0).abs() < 1e-3);
}
