//! The layer libraries, each on one step of arbitrary input with the paper's
//! parameters: the own state, its roll-out and plan, a reference path (the paper's
//! or a random polygon), neighbours' intents and sensed objects — realistic ones
//! placed within ±150 m of the UAV, where the layers act; extreme and non-finite
//! numbers among them in half the cases.
//!
//! - `conflict_detector` ([`detect`]): conflicts sorted by time to the minimum, the
//!   three flags those of the conflicts' regions, finite distances for realistic
//!   input.
//! - `path_planner` ([`PathPlanner::update`], three steps): the reference is always a
//!   path of finite samples, the revision never goes back, a replanned reference
//!   has a detour.
//! - `dmpc_controller` ([`DmpcController::solve`]): what `DmpcOutput` promises —
//!   every input within ±ω_max and finite, a plan of N inputs, a finite roll-out
//!   from a finite state, valid only with a usable solve.
//! - `reactive_guard` ([`command`], on the detector's conflicts of the same input):
//!   every input within ±ω_max, a valid command finite and its first input.
//! - `arbiter` ([`arbitrate`], arbitrary candidates and conflicts, every policy):
//!   the applied command is a valid candidate or tracking, at most two fallbacks.
//! - `sensing_sim` ([`SensingModel::sense`] and [`World::advance`] of the paper
//!   world under arbitrary heading rates): probabilities in [0, 1], only given
//!   objects sensed, UAVs and obstacles finite, rates within ω_max whatever the
//!   commanded rate.
//!
//! Property of all: no panic, no hang. Bound: 128 MiB a case, almost all of it the
//! random polygon reference: up to 2¹⁸ samples (extreme vertices), about 280 bytes a
//! sample with its bounding volumes; realistic cases take under 10 MiB.

use std::cell::RefCell;

use hcas_arbiter::{arbitrate, intent as arbiter_intent, Candidates, Policy};
use hcas_conflict_detector::{detect, DetectorInputs};
use hcas_core::conflict::{Conflict, ConflictStatus};
use hcas_core::intent::Intent;
use hcas_core::path::ClosedPath;
use hcas_core::plos::track;
use hcas_core::regions::Region;
use hcas_core::scenario::SensingMode;
use hcas_core::{Layer, LayerCommand, ObjectKind, ObjectSnapshot, UavState};
use hcas_dmpc_controller::{DmpcController, DmpcInputs, SolveStatus};
use hcas_path_planner::PathPlanner;
use hcas_reactive_guard::command;
use hcas_sensing_sim::{SensingModel, World};
use proptest::collection::vec;
use proptest::prelude::*;
use proptest::sample::select;

use crate::gen::{
    intent, num, object, paper, path, range, size, state, track as states, PathChoice, Range,
};
use crate::Target;

pub(super) const CONFLICT_DETECTOR: Target = Target {
    name: "conflict_detector",
    about: "one detection step on arbitrary states, intents, objects and paths",
    max_case_bytes: 128 << 20,
    drive: |runner, guard| crate::drive(runner, guard, step_input(), check_detector),
};

pub(super) const PATH_PLANNER: Target = Target {
    name: "path_planner",
    about: "three replanning steps on arbitrary states, objects and paths",
    max_case_bytes: 128 << 20,
    drive: |runner, guard| crate::drive(runner, guard, step_input(), check_planner),
};

pub(super) const DMPC_CONTROLLER: Target = Target {
    name: "dmpc_controller",
    about: "one DMPC step on arbitrary states, intents, objects and paths",
    max_case_bytes: 128 << 20,
    drive: |runner, guard| crate::drive(runner, guard, step_input(), check_dmpc),
};

pub(super) const REACTIVE_GUARD: Target = Target {
    name: "reactive_guard",
    about: "one reactive step on the detector's conflicts of arbitrary input",
    max_case_bytes: 128 << 20,
    drive: |runner, guard| crate::drive(runner, guard, step_input(), check_reactive),
};

pub(super) const ARBITER: Target = Target {
    name: "arbiter",
    about: "arbitration of arbitrary candidates and conflicts, every policy",
    max_case_bytes: 128 << 20,
    drive: |runner, guard| crate::drive(runner, guard, arbiter_input(), check_arbiter),
};

pub(super) const SENSING_SIM: Target = Target {
    name: "sensing_sim",
    about: "sensing and world steps under arbitrary objects and heading rates",
    max_case_bytes: 128 << 20,
    drive: |runner, guard| crate::drive(runner, guard, step_input(), check_sensing),
};

/// What one UAV's layers read at step 100.
#[derive(Debug, Clone)]
pub struct StepInput {
    range: Range,
    own: UavState,
    /// Own states at k+1, …: PLOS's roll-out when `None`.
    own_predicted: Option<Vec<UavState>>,
    own_plan: Vec<UavState>,
    reference: PathChoice,
    intents: Vec<Intent>,
    detections: Vec<ObjectSnapshot>,
    /// The heading rate applied at k−1.
    previous: Option<f64>,
    seed: u64,
}

const STEP: u64 = 100;

/// `p` moved to within ±150 m of `own` when realistic (positions are drawn within
/// ±3 km).
fn near(range: Range, own: &UavState, x: f64, y: f64) -> (f64, f64) {
    match range {
        Range::Realistic => (own.x + x / 20.0, own.y + y / 20.0),
        _ => (x, y),
    }
}

fn step_input() -> impl Strategy<Value = StepInput> {
    range().prop_flat_map(|r| {
        (
            state(r),
            prop_oneof![Just(None), states(r, 40).prop_map(Some)],
            states(r, 40),
            path(r),
            vec(intent(r), 0..5),
            vec(object(r), 0..7),
            prop_oneof![Just(None), num(r, 1.0).prop_map(Some)],
            any::<u64>(),
        )
            .prop_map(
                move |(
                    own,
                    own_predicted,
                    own_plan,
                    reference,
                    mut intents,
                    mut detections,
                    previous,
                    seed,
                )| {
                    for i in &mut intents {
                        let shift = |s: &mut UavState| (s.x, s.y) = near(r, &own, s.x, s.y);
                        shift(&mut i.state);
                        i.predicted.iter_mut().for_each(shift);
                    }
                    for o in &mut detections {
                        (o.position.x, o.position.y) = near(r, &own, o.position.x, o.position.y);
                    }
                    StepInput {
                        range: r,
                        own,
                        own_predicted,
                        own_plan,
                        reference,
                        intents,
                        detections,
                        previous,
                        seed,
                    }
                },
            )
    })
}

impl StepInput {
    fn own_predicted(&self, reference: &ClosedPath) -> Vec<UavState> {
        let p = &paper().uav;
        self.own_predicted
            .clone()
            .unwrap_or_else(|| track(&self.own, reference, &p.plos, &p.vehicle).predicted)
    }

    fn status(&self, reference: &ClosedPath) -> ConflictStatus {
        let p = &paper().uav;
        let own_predicted = self.own_predicted(reference);
        let inputs = DetectorInputs {
            step: STEP,
            own_id: 1,
            own: &self.own,
            own_predicted: &own_predicted,
            own_plan: &self.own_plan,
            reference,
            intents: &self.intents,
            detections: &self.detections,
        };
        detect(&inputs, &p.detector, &p.regions, &p.vehicle)
    }
}

/// Whether `a` and `b` are the same value, NaN fields included (`==` is false on NaN).
fn same<T: std::fmt::Debug>(a: &T, b: &T) -> bool {
    format!("{a:?}") == format!("{b:?}")
}

/// The first input beyond ±ω_max (NaN included), if any.
fn beyond_max<'a>(controls: impl IntoIterator<Item = &'a f64>) -> Option<f64> {
    let max = paper().uav.vehicle.max_heading_rate_rad_s;
    controls
        .into_iter()
        .copied()
        .find(|u| u.is_nan() || u.abs() > max)
}

fn check_detector(input: &StepInput) -> Result<(), String> {
    let status = input.status(&input.reference.build());
    let c = &status.conflicts;
    if c.windows(2)
        .any(|w| w[0].time_to_min_s.total_cmp(&w[1].time_to_min_s).is_gt())
    {
        return Err("conflicts not sorted by time to the minimum".into());
    }
    let has = |r: &[Region]| c.iter().any(|x| r.contains(&x.region));
    if status.inner != has(&[Region::Inner, Region::Collision])
        || status.middle != has(&[Region::Middle])
        || status.outer != has(&[Region::Outer])
    {
        return Err(format!("flags do not match the conflicts: {status:?}"));
    }
    if input.range == Range::Realistic {
        if let Some(x) = c.iter().find(|x| !x.distance_m.is_finite()) {
            return Err(format!("conflict distance not finite: {x:?}"));
        }
    }
    Ok(())
}

fn check_planner(input: &StepInput) -> Result<(), String> {
    let p = &paper().uav;
    let reference = input.reference.build();
    let own_predicted = input.own_predicted(&reference);
    let mut planner = PathPlanner::new(reference, p.planner, p.vehicle, p.regions.radius_safe_m);
    let mut revision = 0;
    let states = std::iter::once(input.own).chain(own_predicted.into_iter().step_by(10));
    for s in states.take(3) {
        let update = planner.update(&s, &input.detections);
        if update.revision < revision {
            return Err(format!(
                "revision went back from {revision} to {}",
                update.revision
            ));
        }
        revision = update.revision;
        if update
            .path
            .points()
            .iter()
            .any(|q| !(q.x.is_finite() && q.y.is_finite()))
        {
            return Err("the reference has a sample that is not finite".into());
        }
        let replanned = update.replanned;
        if replanned != planner.detour().is_some() {
            return Err(format!(
                "replanned {replanned} without a detour, or the reverse"
            ));
        }
    }
    Ok(())
}

fn check_dmpc(input: &StepInput) -> Result<(), String> {
    thread_local! {
        static DMPC: RefCell<DmpcController> = RefCell::new({
            let p = &paper().uav;
            DmpcController::new(p.dmpc, p.vehicle, &p.regions, p.plos).expect("paper DMPC")
        });
    }
    let neighbours: Vec<Intent> = input
        .intents
        .iter()
        .filter(|i| i.uav_id != 1)
        .cloned()
        .collect();
    let obstacles: Vec<ObjectSnapshot> = input
        .detections
        .iter()
        .filter(|o| o.kind != ObjectKind::Uav)
        .copied()
        .collect();
    let reference = input.reference.build();
    let out = DMPC.with(|d| {
        let mut d = d.borrow_mut();
        d.reset();
        d.solve(&DmpcInputs {
            step: STEP,
            state: input.own,
            applied_input_rad_s: input.previous.unwrap_or(f64::NAN),
            reference: &reference,
            neighbours: &neighbours,
            obstacles: &obstacles,
        })
    });
    let n = paper().uav.dmpc.horizon_steps;
    if let Some(u) = beyond_max(std::iter::once(&out.heading_rate_rad_s).chain(&out.controls)) {
        return Err(format!(
            "input {u} beyond ω_max or not finite ({:?})",
            out.status
        ));
    }
    if out.controls.len() != n || out.heading_rate_rad_s != out.controls[0] {
        return Err(format!("a plan of {} inputs, N = {n}", out.controls.len()));
    }
    if input.own.is_finite() && out.predicted.iter().any(|s| !s.is_finite()) {
        return Err(format!(
            "roll-out not finite from a finite state ({:?})",
            out.status
        ));
    }
    if out.valid && !matches!(out.status, SolveStatus::Solved | SolveStatus::AlmostSolved) {
        return Err(format!("valid with status {:?}", out.status));
    }
    Ok(())
}

fn check_reactive(input: &StepInput) -> Result<(), String> {
    let p = &paper().uav;
    let status = input.status(&input.reference.build());
    let cmd = command(
        STEP,
        &input.own,
        input.previous,
        &status,
        &input.intents,
        &input.detections,
        &p.reactive,
        &p.vehicle,
        &p.regions,
    );
    let max = p.vehicle.max_heading_rate_rad_s;
    if cmd.controls.iter().any(|u| u.abs() > max) {
        return Err(format!("an input beyond ω_max: {:?}", cmd.controls));
    }
    if cmd.valid {
        if let Some(u) = beyond_max(std::iter::once(&cmd.heading_rate_rad_s).chain(&cmd.controls)) {
            return Err(format!("valid command with input {u}"));
        }
        if cmd.controls.first() != Some(&cmd.heading_rate_rad_s) {
            return Err("the heading rate is not the plan's first input".into());
        }
    }
    Ok(())
}

/// The input of one arbiter case.
#[derive(Debug, Clone)]
pub struct ArbiterInput {
    policy: Policy,
    status: ConflictStatus,
    track: LayerCommand,
    replanned: bool,
    dmpc: LayerCommand,
    reactive: LayerCommand,
}

fn layer_command(r: Range, layer: Layer) -> impl Strategy<Value = LayerCommand> {
    (
        num(r, 1.0),
        any::<bool>(),
        states(r, 30),
        vec(num(r, 0.6), 0..30),
        size(r, 0.1),
    )
        .prop_map(
            move |(heading_rate_rad_s, valid, predicted, controls, solve_time_s)| LayerCommand {
                layer,
                heading_rate_rad_s,
                valid,
                predicted,
                controls,
                solve_time_s,
            },
        )
}

fn conflict(r: Range) -> impl Strategy<Value = Conflict> {
    let regions = select(vec![
        Region::Collision,
        Region::Inner,
        Region::Middle,
        Region::Outer,
        Region::Perceptible,
        Region::Beyond,
    ]);
    let kinds = select(vec![
        ObjectKind::Static,
        ObjectKind::Dynamic,
        ObjectKind::Uav,
    ]);
    (
        0u32..10,
        kinds,
        regions,
        num(r, 100.0),
        num(r, 100.0),
        num(r, 10.0),
        any::<bool>(),
    )
        .prop_map(
            |(
                object_id,
                kind,
                region,
                distance_m,
                predicted_min_distance_m,
                time_to_min_s,
                blocks_path,
            )| {
                Conflict {
                    object_id,
                    kind,
                    region,
                    distance_m,
                    predicted_min_distance_m,
                    time_to_min_s,
                    blocks_path,
                }
            },
        )
}

fn arbiter_input() -> impl Strategy<Value = ArbiterInput> {
    let policies = select(vec![
        Policy::Hierarchical,
        Policy::DmpcOnly,
        Policy::TrackOnly,
    ]);
    range().prop_flat_map(move |r| {
        (
            policies.clone(),
            (any::<[bool; 3]>(), vec(conflict(r), 0..5)),
            layer_command(r, Layer::Track),
            any::<bool>(),
            layer_command(r, Layer::Dmpc),
            layer_command(r, Layer::Reactive),
        )
            .prop_map(
                |(
                    policy,
                    ([outer, middle, inner], conflicts),
                    track,
                    replanned,
                    dmpc,
                    reactive,
                )| {
                    ArbiterInput {
                        policy,
                        status: ConflictStatus {
                            outer,
                            middle,
                            inner,
                            conflicts,
                        },
                        track: LayerCommand {
                            valid: true,
                            ..track
                        },
                        replanned,
                        dmpc,
                        reactive,
                    }
                },
            )
    })
}

fn check_arbiter(input: &ArbiterInput) -> Result<(), String> {
    let candidates = Candidates {
        track: &input.track,
        replanned: input.replanned,
        dmpc: &input.dmpc,
        reactive: &input.reactive,
    };
    let d = arbitrate(input.policy, &input.status, &candidates);
    let tracking = d.command.layer
        == if input.replanned {
            Layer::Path
        } else {
            Layer::Track
        }
        && same(&d.command.predicted, &input.track.predicted);
    let candidate =
        (same(&d.command, &input.dmpc) || same(&d.command, &input.reactive)) && d.command.valid;
    if !(tracking || candidate) || d.fallbacks > 2 {
        return Err(format!(
            "applied {:?} after {} fallbacks",
            d.command.layer, d.fallbacks
        ));
    }
    let i = arbiter_intent(1, STEP, &UavState::default(), 19.0, 0.1, &d.command);
    if !same(&i.predicted, &d.command.predicted) || i.layer != d.command.layer {
        return Err("the intent is not the applied plan".into());
    }
    Ok(())
}

fn check_sensing(input: &StepInput) -> Result<(), String> {
    let paper = paper();
    for mode in [SensingMode::Deterministic, SensingMode::Probabilistic] {
        let model = SensingModel {
            mode,
            probabilities: paper.sim.sensing,
            regions: paper.sim.regions,
            seed: input.seed,
        };
        for o in &input.detections {
            let p = model.probability(o.distance_from(&input.own.position()));
            if !(0.0..=1.0).contains(&p) {
                return Err(format!("probability {p} for {o:?}"));
            }
        }
        let seen = model.sense(STEP, 1, &input.own, &input.detections);
        if seen
            .iter()
            .any(|s| !input.detections.iter().any(|o| same(o, s)))
        {
            return Err("sensed an object that is not there".into());
        }
    }
    let vehicle = paper.sim.vehicle;
    let Ok(mut world) = World::new(&paper.scenario, vehicle, input.seed) else {
        return Ok(());
    };
    let rates: Vec<f64> = input.own_plan.iter().map(|s| s.heading).collect();
    for k in 0..3 {
        let u: Vec<f64> = (0..world.uavs().len())
            .map(|i| rates.get(k * 5 + i).copied().unwrap_or(0.0))
            .collect();
        world.advance(&u);
        for uav in world.uavs() {
            if !uav.state.is_finite() || beyond_max([&uav.last_heading_rate_rad_s]).is_some() {
                return Err(format!(
                    "UAV {} at {:?} after rate {:?}",
                    uav.id, uav.state, u
                ));
            }
        }
    }
    match world
        .obstacles()
        .iter()
        .find(|o| !(o.position.x.is_finite() && o.position.y.is_finite()))
    {
        Some(o) => Err(format!("obstacle {o:?} is not finite")),
        None => Ok(()),
    }
}
