//! One-step properties of the controller.

mod common;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use common::{circle_path, Setup};
use hcas_core::angle::wrap_angle;
use hcas_core::intent::Intent;
use hcas_core::kinematics::UavState;
use hcas_core::path::ClosedPath;
use hcas_core::{Layer, ObjectKind, ObjectSnapshot};
use hcas_dmpc_controller::{reference_trajectory, DmpcInputs, DmpcOutput, SolveStatus};
use hcas_test_support::straight_path;
use nalgebra::{Point2, Vector2};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn inputs<'a>(
    state: UavState,
    path: &'a ClosedPath,
    neighbours: &'a [Intent],
    obstacles: &'a [ObjectSnapshot],
) -> DmpcInputs<'a> {
    DmpcInputs {
        step: 1,
        state,
        applied_input_rad_s: 0.0,
        reference: path,
        neighbours,
        obstacles,
    }
}

/// A neighbour at `start` flying straight at `heading`, as its intent of step 0.
fn straight_intent(setup: &Setup, id: u32, start: UavState, steps: usize) -> Intent {
    Intent {
        uav_id: id,
        step: 0,
        layer: Layer::Dmpc,
        dt_s: setup.vehicle.period_s,
        speed_m_s: setup.vehicle.speed_m_s,
        state: start,
        predicted: setup.vehicle.rollout(&start, &vec![0.0; steps]),
        controls: vec![0.0; steps],
    }
}

fn assert_sane(out: &DmpcOutput, setup: &Setup) {
    let n = setup.dmpc.horizon_steps;
    let w = setup.vehicle.max_heading_rate_rad_s;
    assert_eq!(out.controls.len(), n);
    assert_eq!(out.heading_rate_rad_s, out.controls[0]);
    assert!(
        out.controls.iter().all(|u| u.is_finite() && u.abs() <= w),
        "{:?}",
        out.controls
    );
    assert!(out.predicted.iter().all(UavState::is_finite));
    assert!(out.solve_time_s.is_finite() && out.max_slack_m.is_finite() && out.max_slack_m >= 0.0);
}

#[test]
fn with_no_conflict_the_plan_is_the_reference() {
    let setup = Setup::paper();
    let mut c = setup.controller();
    let v = setup.vehicle;
    let n = setup.dmpc.horizon_steps;
    // A straight path, the UAV on it: exactly the reference, u = 0.
    let line = straight_path(Point2::new(0.0, 0.0), 0.4, v.step_length_m());
    let start = UavState::new(0.0, 0.0, 0.4);
    // A neighbour 600 m away cannot conflict: it must change nothing.
    let far = [straight_intent(
        &setup,
        9,
        UavState::new(-300.0, 520.0, 0.4),
        40,
    )];
    for neighbours in [&[][..], &far[..]] {
        c.reset();
        let out = c.solve(&inputs(start, &line, neighbours, &[]));
        assert_sane(&out, &setup);
        assert!(out.valid && out.status == SolveStatus::Solved, "{out:?}");
        assert_eq!(out.constrained_neighbours, 0);
        let reference = reference_trajectory(&line, &start, &v, n);
        for (j, x) in out.predicted.iter().enumerate() {
            let r = reference[j + 1].state;
            assert!(
                (x.position() - r.position()).norm() < 1e-6,
                "step {}: {x:?} vs {r:?}",
                j + 1
            );
        }
        assert!(
            out.controls.iter().all(|u| u.abs() < 1e-7),
            "{:?}",
            out.controls
        );
        assert_eq!(out.max_slack_m, 0.0);
    }
    // A 300 m circle: the path's own turn rate V/R, and within centimetres of it.
    let circle = circle_path(300.0, v.step_length_m());
    let start = UavState::new(300.0, 0.0, std::f64::consts::FRAC_PI_2);
    let turn = v.speed_m_s / 300.0;
    // Already turning with the circle (the rate term ties u₀ to the last input).
    let out = c.solve(&DmpcInputs {
        applied_input_rad_s: turn,
        ..inputs(start, &circle, &[], &[])
    });
    assert!(out.valid, "{out:?}");
    let reference = reference_trajectory(&circle, &start, &v, n);
    let mut worst = 0.0f64;
    for (j, x) in out.predicted.iter().enumerate() {
        let r = reference[j + 1].state;
        worst = worst.max((x.position() - r.position()).norm());
        assert!(
            wrap_angle(x.heading - r.heading).abs() < 0.01,
            "step {}: {x:?} vs {r:?}",
            j + 1
        );
    }
    // The RK2 chords and the path's polyline differ by half a segment's turn.
    assert!(worst < 0.1, "worst position error {worst} m");
    println!("300 m circle: worst position error {worst:.4} m");
    // Inputs at the circle's rate, give or take centimetre corrections.
    let mean = out.controls.iter().sum::<f64>() / n as f64;
    assert!((mean - turn).abs() < 0.002, "{:?} vs {turn}", out.controls);
    assert!(
        out.controls.iter().all(|u| (u - turn).abs() < 0.01),
        "{:?} vs {turn}",
        out.controls
    );
}

#[test]
fn inputs_stay_within_bounds_on_every_output() {
    let setup = Setup::paper();
    let mut c = setup.controller();
    let v = setup.vehicle;
    let path = circle_path(250.0, v.step_length_m());
    let mut rng = Pcg64::seed_from_u64(7);
    let mut constrained = 0;
    let mut invalid = 0;
    for k in 0..300 {
        // States anywhere near the path, any heading, often reversed or far off.
        let a = rng.random_range(0.0..std::f64::consts::TAU);
        let r = 250.0 + rng.random_range(-120.0..120.0);
        let state = UavState::new(r * a.cos(), r * a.sin(), rng.random_range(-3.2..3.2));
        let neighbours: Vec<Intent> = (0..rng.random_range(0..=5))
            .map(|i| {
                let p = state.position()
                    + Vector2::new(rng.random_range(-90.0..90.0), rng.random_range(-90.0..90.0));
                let s = UavState::new(p.x, p.y, rng.random_range(-3.2..3.2));
                let u: Vec<f64> = (0..40).map(|_| rng.random_range(-0.6..0.6)).collect();
                Intent {
                    uav_id: 10 + i,
                    step: k,
                    layer: Layer::Dmpc,
                    dt_s: v.period_s,
                    speed_m_s: v.speed_m_s,
                    state: s,
                    predicted: v.rollout(&s, &u),
                    controls: u,
                }
            })
            .collect();
        let obstacles: Vec<ObjectSnapshot> = (0..rng.random_range(0..=4))
            .map(|i| ObjectSnapshot {
                id: 100 + i,
                kind: ObjectKind::Dynamic,
                position: state.position()
                    + Vector2::new(rng.random_range(-80.0..80.0), rng.random_range(-80.0..80.0)),
                velocity: Vector2::new(
                    rng.random_range(-10.0..10.0),
                    rng.random_range(-10.0..10.0),
                ),
                radius_m: rng.random_range(0.0..20.0),
            })
            .collect();
        let out = c.solve(&DmpcInputs {
            step: k + 1,
            state,
            applied_input_rad_s: rng.random_range(-0.6..0.6),
            reference: &path,
            neighbours: &neighbours,
            obstacles: &obstacles,
        });
        assert_sane(&out, &setup);
        invalid += usize::from(!out.valid);
        assert!(out.constrained_neighbours <= setup.dmpc.max_neighbours);
        assert!(out.constrained_obstacles <= setup.dmpc.max_obstacles);
        constrained += out.constrained_neighbours + out.constrained_obstacles;
    }
    assert!(
        constrained > 300,
        "the random encounters constrain the QPs ({constrained} objects)"
    );
    // The half-planes are soft, so every QP is feasible; with the 20 m margins and
    // objects up to 20 m in radius dropped within 80 m, clarabel reports (almost)
    // infeasibility on 1 of these 300 (slack costs ~1e7). Such an answer is
    // invalid (the arbiter falls back and counts it); it must stay rare.
    assert!(
        invalid <= 3,
        "{invalid} of 300 random QPs had no valid answer"
    );
}

#[test]
fn conflicting_constraints_stay_feasible_through_the_slack() {
    let setup = Setup::paper();
    let mut c = setup.controller();
    let v = setup.vehicle;
    let line = straight_path(Point2::new(0.0, 0.0), 0.0, v.step_length_m());
    let start = UavState::new(0.0, 0.0, 0.0);
    // Boxed in: a building 25 m ahead and neighbours 20 m on either side flying
    // along: no input keeps R_s + margin from all of them.
    let obstacles = [ObjectSnapshot {
        id: 50,
        kind: ObjectKind::Static,
        position: Point2::new(25.0, 0.0),
        velocity: Vector2::zeros(),
        radius_m: 10.0,
    }];
    let neighbours = [
        straight_intent(&setup, 2, UavState::new(-1.9, 20.0, 0.0), 40),
        straight_intent(&setup, 3, UavState::new(-1.9, -20.0, 0.0), 40),
    ];
    let out = c.solve(&inputs(start, &line, &neighbours, &obstacles));
    assert_sane(&out, &setup);
    assert!(out.valid, "{out:?}");
    assert!(matches!(
        out.status,
        SolveStatus::Solved | SolveStatus::AlmostSolved
    ));
    assert_eq!(
        (out.constrained_neighbours, out.constrained_obstacles),
        (2, 1)
    );
    assert!(out.max_slack_m > 5.0, "slack {} m", out.max_slack_m);
    println!(
        "boxed in: max slack {:.2} m, status {:?}",
        out.max_slack_m, out.status
    );
}

#[test]
fn the_in_place_qp_equals_a_freshly_built_one() {
    let setup = Setup::paper();
    let mut c = setup.controller();
    c.record_qps(true);
    let v = setup.vehicle;
    let line = straight_path(Point2::new(0.0, 0.0), 0.0, v.step_length_m());
    let neighbours = [straight_intent(
        &setup,
        2,
        UavState::new(80.0, 2.0, std::f64::consts::PI),
        40,
    )];
    let obstacles = [ObjectSnapshot {
        id: 50,
        kind: ObjectKind::Static,
        position: Point2::new(60.0, -20.0),
        velocity: Vector2::zeros(),
        radius_m: 5.0,
    }];
    // A first, unconstrained step, so the one compared reuses a solver that has
    // already solved other data.
    c.solve(&inputs(UavState::new(-400.0, 0.0, 0.0), &line, &[], &[]));
    let out = c.solve(&inputs(
        UavState::new(0.0, 0.0, 0.0),
        &line,
        &neighbours,
        &obstacles,
    ));
    assert!(out.valid && out.max_slack_m > 0.0, "{out:?}");
    let qps = c.recorded_qps();
    assert_eq!(qps.len(), out.scp_iterations as usize);
    for qp in qps {
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .build()
            .unwrap();
        let nonneg = qp.b.len() - qp.zero_rows;
        let cones = [
            SupportedConeT::ZeroConeT(qp.zero_rows),
            SupportedConeT::NonnegativeConeT(nonneg),
        ];
        let p = CscMatrix::new(
            qp.p.m,
            qp.p.n,
            qp.p.colptr.clone(),
            qp.p.rowval.clone(),
            qp.p.nzval.clone(),
        );
        let mut fresh = DefaultSolver::new(&p, &qp.q, &qp.a, &qp.b, &cones, settings).unwrap();
        fresh.solve();
        assert_eq!(fresh.solution.status, SolverStatus::Solved);
        // Both to clarabel's tolerances (the fresh one equilibrated on its own
        // data, with iterative refinement): inputs in rad/s, states and slacks in m.
        let worst = fresh
            .solution
            .x
            .iter()
            .zip(&qp.solution)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(
            worst < 1e-4,
            "in-place and fresh solutions differ by {worst}"
        );
        let objective = |z: &[f64]| {
            let mut pz = vec![0.0; z.len()];
            for col in 0..qp.p.n {
                for k in qp.p.colptr[col]..qp.p.colptr[col + 1] {
                    let row = qp.p.rowval[k];
                    pz[row] += qp.p.nzval[k] * z[col];
                    if row != col {
                        pz[col] += qp.p.nzval[k] * z[row];
                    }
                }
            }
            z.iter().zip(&pz).map(|(a, b)| 0.5 * a * b).sum::<f64>()
                + z.iter().zip(&qp.q).map(|(a, b)| a * b).sum::<f64>()
        };
        let (mine, theirs) = (objective(&qp.solution), objective(&fresh.solution.x));
        assert!(
            (mine - theirs).abs() <= 1e-6 * (1.0 + theirs.abs()),
            "objective {mine} vs {theirs}"
        );
    }
}

#[test]
fn over_budget_or_non_finite_is_invalid_but_still_finite() {
    let mut setup = Setup::paper();
    let v = setup.vehicle;
    let line = straight_path(Point2::new(0.0, 0.0), 0.0, v.step_length_m());
    let neighbours = [straight_intent(
        &setup,
        2,
        UavState::new(80.0, 0.0, std::f64::consts::PI),
        40,
    )];
    setup.dmpc.time_budget_s = 1e-9;
    let mut c = setup.controller();
    let start = UavState::new(0.0, 3.0, 0.1);
    let out = c.solve(&inputs(start, &line, &neighbours, &[]));
    assert!(!out.valid);
    assert!(
        matches!(
            out.status,
            SolveStatus::TimeBudgetExceeded | SolveStatus::MaxTime
        ),
        "{:?}",
        out.status
    );
    assert_sane(&out, &setup);
    // The plan is then the warm start: PLOS tracking.
    let track = hcas_core::plos::track(&start, &line, &setup.plos, &v);
    assert_eq!(out.heading_rate_rad_s, track.heading_rate_rad_s);

    let setup = Setup::paper();
    let mut c = setup.controller();
    let out = c.solve(&inputs(
        UavState {
            x: f64::NAN,
            y: 0.0,
            heading: 0.0,
        },
        &line,
        &neighbours,
        &[],
    ));
    assert!(!out.valid && out.status == SolveStatus::NonFinite);
    assert!(out.predicted.is_empty() && out.controls.iter().all(|u| *u == 0.0));
    // A NaN neighbour is ignored, not propagated.
    let mut bad = neighbours[0].clone();
    bad.predicted[3].y = f64::NAN;
    let out = c.solve(&inputs(UavState::new(0.0, 0.0, 0.0), &line, &[bad], &[]));
    assert!(out.valid && out.constrained_neighbours == 0, "{out:?}");
    assert_sane(&out, &setup);
}

#[test]
fn solutions_are_deterministic() {
    let setup = Setup::paper();
    let v = setup.vehicle;
    let line = straight_path(Point2::new(0.0, 0.0), 0.0, v.step_length_m());
    let neighbours = [straight_intent(
        &setup,
        2,
        UavState::new(90.0, 0.0, std::f64::consts::PI),
        40,
    )];
    let run = || {
        let mut c = setup.controller();
        let mut out = c.solve(&inputs(
            UavState::new(0.0, 0.0, 0.0),
            &line,
            &neighbours,
            &[],
        ));
        (out.solve_time_s, out.qp_time_s) = (0.0, 0.0);
        out
    };
    let first = run();
    // Exactly collinear head-on: the symmetry is broken deterministically, to the right.
    assert!(first.valid && first.heading_rate_rad_s < -0.1, "{first:?}");
    assert_eq!(first, run());
}

#[test]
fn qp_size_and_horizon_checks() {
    let mut setup = Setup::paper();
    let c = setup.controller();
    let n = setup.dmpc.horizon_steps;
    let s = setup.dmpc.slots();
    // N inputs, 3N states, N·S slacks; 3N dynamics, N·S half-planes, 2N bounds.
    let (variables, rows, _) = c.qp_size();
    assert_eq!((variables, rows), (n * (4 + s), n * (5 + s)));
    // τ_w beyond the horizon is refused.
    setup.dmpc.warning_time_s = n as f64 * setup.vehicle.period_s + 1.0;
    let e = hcas_dmpc_controller::DmpcController::new(
        setup.dmpc,
        setup.vehicle,
        &setup.regions,
        setup.plos,
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("dmpc.warning_time_s") && e.contains("horizon"),
        "{e}"
    );
}
