//! The in-process runner looks only at the neighbours and objects that can matter
//! (spatial index, bounded query radii) and steps the UAVs in parallel. Neither may
//! change a run: on the paper scenario (600 steps, hierarchical, both sensing
//! modes) its frames equal, to 1e-9 m and rad, those of a brute-force loop kept
//! here (every UAV sees every object of the world and every intent of the fleet,
//! one UAV after the other: the runner as it was before the index), and its
//! metrics equal the figures that loop gave (recorded below). Also: the same run
//! on 1 and on 4 threads is identical bit for bit.

use std::path::Path;

use hcas_core::intent::Intent;
use hcas_core::metrics::{MetricsAccumulator, TruthFrame};
use hcas_core::params::ParamFile;
use hcas_core::scenario::{Scenario, ScenarioFile, SensingMode};
use hcas_core::Layer;
use hcas_experiment::run::stacks;
use hcas_experiment::{run, RunConfig, RunOutput};
use hcas_sensing_sim::SensingModel;
use hcas_stack::sim::SimStage;
use hcas_stack::stack::{neighbour_intents, own_intent, StackInputs};
use hcas_stack::{FleetParams, Policy};

const STEPS: u64 = 600;

fn load() -> (Scenario, FleetParams) {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let files = [ParamFile::load(&root.join("params/paper.yaml")).unwrap()];
    let spec = ScenarioFile::load(&root.join("params/scenarios/paper.yaml")).unwrap();
    let params = FleetParams::resolve(&files, &[], &spec.uav_ids()).unwrap();
    let scenario = Scenario::build(spec, "paper.yaml", &params.sim.vehicle).unwrap();
    (scenario, params)
}

fn config(sensing: SensingMode) -> RunConfig {
    RunConfig {
        policy: Some(Policy::Hierarchical),
        sensing,
        steps: STEPS,
        seed: 1,
        keep_frames: true,
    }
}

/// The reference: every UAV senses every object of the world and reads every
/// intent of the fleet, the UAVs stepped one after the other. Returns the frames
/// k = 0..=steps.
fn brute_force(scenario: &Scenario, params: &FleetParams, config: &RunConfig) -> Vec<TruthFrame> {
    let mut sim = SimStage::new(scenario, &params.sim, config.sensing, config.seed).unwrap();
    let model = SensingModel {
        mode: config.sensing,
        probabilities: params.sim.sensing,
        regions: params.sim.regions,
        seed: config.seed,
    };
    let mut stacks = stacks(scenario, params, config.policy).unwrap();
    let mut layers = vec![Layer::None; stacks.len()];
    let mut intents: Vec<Intent> = Vec::new();
    let mut frames = vec![sim.frame(&layers)];
    for k in 0..config.steps {
        let truth = sim.truth();
        let mut commands = Vec::new();
        let mut next = Vec::new();
        for (i, (stack, uav)) in stacks.iter_mut().zip(sim.world().uavs()).enumerate() {
            let detections = model.sense(k, uav.id, &uav.state, &truth);
            let out = stack.step(&StackInputs {
                step: k,
                state: &uav.state,
                last_heading_rate_rad_s: uav.last_heading_rate_rad_s,
                detections: &detections,
                own_intent: own_intent(&intents, stack.id, k),
                neighbour_intents: &neighbour_intents(&intents, stack.id),
            });
            commands.push(out.decision.command.heading_rate_rad_s);
            layers[i] = out.decision.command.layer;
            next.push(out.intent);
        }
        intents = next;
        sim.advance(&commands);
        frames.push(sim.frame(&layers));
    }
    frames
}

fn assert_same_frames(a: &[TruthFrame], b: &[TruthFrame], tolerance: f64) {
    assert_eq!(a.len(), b.len());
    for (fa, fb) in a.iter().zip(b) {
        assert_eq!(fa.step, fb.step);
        assert_eq!(fa.uavs.len(), fb.uavs.len());
        for (ua, ub) in fa.uavs.iter().zip(&fb.uavs) {
            let (sa, sb) = (ua.state, ub.state);
            let error = [
                sa.x - sb.x,
                sa.y - sb.y,
                sa.heading - sb.heading,
                ua.heading_rate_rad_s - ub.heading_rate_rad_s,
            ]
            .iter()
            .fold(0.0f64, |m, e| m.max(e.abs()));
            assert!(
                error <= tolerance && ua.layer == ub.layer && ua.id == ub.id,
                "step {}, UAV {}: {ua:?} vs {ub:?}",
                fa.step,
                ua.id
            );
        }
        assert_eq!(fa.obstacles, fb.obstacles, "step {}", fa.step);
    }
}

/// The figures of one run that the brute-force loop gave.
struct Expected {
    failures: u64,
    uav_uav: u64,
    static_failures: u64,
    dynamic: u64,
    min_separation_m: f64,
    min_uav_separation_m: f64,
}

fn check(sensing: SensingMode, expected: &Expected) {
    let (s, p) = load();
    let config = config(sensing);
    let reference = brute_force(&s, &p, &config);
    let out: RunOutput = run(&s, &p, &config, |_| {}).unwrap();
    assert_same_frames(&out.frames, &reference, 1e-9);
    // The metrics of the reference frames, and those of the run, are the figures
    // the brute-force loop gave.
    let mut metrics = MetricsAccumulator::new(
        p.sim.regions.radius_safe_m,
        p.sim.vehicle.period_s,
        s.paths.clone(),
    );
    reference.iter().for_each(|f| metrics.add(f));
    for m in [metrics.finish(), out.metrics] {
        let got = (
            m.failures,
            m.uav_uav_failures,
            m.static_failures,
            m.dynamic_failures,
        );
        assert_eq!(
            got,
            (
                expected.failures,
                expected.uav_uav,
                expected.static_failures,
                expected.dynamic
            ),
            "{sensing:?}"
        );
        assert!(
            (m.min_separation_m - expected.min_separation_m).abs() < 1e-9,
            "{sensing:?}: {}",
            m.min_separation_m
        );
        assert!(
            (m.min_uav_separation_m - expected.min_uav_separation_m).abs() < 1e-9,
            "{sensing:?}: {}",
            m.min_uav_separation_m
        );
    }
}

#[test]
fn culling_leaves_the_deterministic_paper_run_unchanged() {
    check(SensingMode::Deterministic, &DETERMINISTIC);
}

#[test]
fn culling_leaves_the_probabilistic_paper_run_unchanged() {
    check(SensingMode::Probabilistic, &PROBABILISTIC);
}

#[test]
fn one_and_four_threads_give_identical_runs() {
    let (s, p) = load();
    let config = RunConfig {
        steps: 300,
        ..config(SensingMode::Probabilistic)
    };
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run(&s, &p, &config, |_| {}).unwrap())
    };
    let (one, four) = (on(1), on(4));
    assert_same_frames(&one.frames, &four.frames, 0.0);
    assert_eq!(one.metrics, four.metrics);
    assert_eq!(one.stats.reference_changes, four.stats.reference_changes);
    assert_eq!(one.stats.dmpc_solves, four.stats.dmpc_solves);
}

/// Recorded from the brute-force loop (the runner before the spatial index), and
/// recorded again whenever a change to a layer moves them.
const DETERMINISTIC: Expected = Expected {
    failures: 0,
    uav_uav: 0,
    static_failures: 0,
    dynamic: 0,
    min_separation_m: 33.70658377014051,
    min_uav_separation_m: 43.7936420728957,
};

const PROBABILISTIC: Expected = Expected {
    failures: 0,
    uav_uav: 0,
    static_failures: 0,
    dynamic: 0,
    min_separation_m: 31.873693415842553,
    min_uav_separation_m: 44.316683728544376,
};
