//! The avoidability oracle on whole runs: the encounter suite flown in-process with
//! `params/paper.yaml` under the hierarchical policy and with tracking only (which never
//! avoids anything). Every failure gets a verdict, and every escape the oracle reports is
//! replayed here, independently of the search, against the run's recorded frames: it
//! starts from the UAV's recorded state at its start step, turns at most ω_max, and keeps
//! the UAV more than R_s from the object at every sample of its window.

use std::path::{Path, PathBuf};

use hcas_core::avoidability::Avoidability;
use hcas_core::metrics::{FailureEvent, TruthFrame};
use hcas_core::params::ParamFile;
use hcas_core::scenario::{Scenario, ScenarioFile};
use hcas_core::{ObjectKind, VehicleParams};
use hcas_experiment::{run, RunConfig, RunOutput};
use hcas_stack::{FleetParams, Policy};
use nalgebra::Point2;

fn root() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).to_path_buf()
}

fn fly(name: &str, policy: Policy) -> (RunOutput, FleetParams) {
    let path = root().join("params/scenarios/encounters").join(name);
    let files = [ParamFile::load(&root().join("params/paper.yaml")).unwrap()];
    let spec = ScenarioFile::load(&path).unwrap();
    let params = FleetParams::resolve(&files, &[], &spec.uav_ids()).unwrap();
    let scenario = Scenario::build(spec, name, &params.sim.vehicle).unwrap();
    let config = RunConfig {
        policy: Some(policy),
        sensing: scenario.spec.sensing,
        steps: scenario.spec.steps,
        seed: scenario.spec.seed,
        keep_frames: true,
    };
    (run(&scenario, &params, &config, |_| {}).unwrap(), params)
}

/// The object's centre and radius in a frame.
fn object(frame: &TruthFrame, e: &FailureEvent) -> (Point2<f64>, f64) {
    match e.object_kind {
        ObjectKind::Uav => {
            let u = frame.uavs.iter().find(|u| u.id == e.object_id).unwrap();
            (u.state.position(), 0.0)
        }
        _ => {
            let o = frame
                .obstacles
                .iter()
                .find(|o| o.id == e.object_id)
                .unwrap();
            (o.position, o.radius_m)
        }
    }
}

/// Checks every verdict of the run; returns (avoidable, unavoidable) counts.
fn check_verdicts(out: &RunOutput, params: &FleetParams) -> (usize, usize) {
    let m = &out.metrics;
    assert_eq!(
        m.avoidability.len(),
        m.failure_events.len(),
        "one verdict per failure"
    );
    let radius_safe_m = params.sim.regions.radius_safe_m;
    let hold = (params.sim.oracle.hold_s / params.sim.vehicle.period_s).round() as u64;
    let (mut avoidable, mut unavoidable) = (0, 0);
    for (e, v) in m.failure_events.iter().zip(&m.avoidability) {
        match v {
            Avoidability::Avoidable(escape) => {
                avoidable += 1;
                let k0 = escape.start_step as usize;
                assert!(escape.start_step < e.step, "{e:?}: {escape:?}");
                let i = out.frames[k0]
                    .uavs
                    .iter()
                    .position(|u| u.id == e.uav_id)
                    .unwrap();
                assert_eq!(escape.start, out.frames[k0].uavs[i].state);
                // The simulator flies every UAV with its model.
                let vehicle: VehicleParams = params.sim.vehicle;
                let mut controls = Vec::new();
                for s in &escape.segments {
                    assert!(s.heading_rate_rad_s.abs() <= vehicle.max_heading_rate_rad_s);
                    controls.extend(std::iter::repeat_n(s.heading_rate_rad_s, s.steps as usize));
                }
                let end = (e.step + hold).min(out.frames.len() as u64 - 1) as usize;
                assert_eq!(
                    k0 + controls.len(),
                    end,
                    "{e:?}: the escape covers the window"
                );
                for (j, s) in vehicle.rollout(&escape.start, &controls).iter().enumerate() {
                    let (centre, radius_m) = object(&out.frames[k0 + 1 + j], e);
                    let d = (s.position() - centre).norm() - radius_m;
                    assert!(
                        d > radius_safe_m,
                        "{e:?}: the escape is {d} m off at step {}",
                        k0 + 1 + j
                    );
                }
            }
            v => {
                assert!(v.is_unavoidable(), "{e:?}: {v:?}");
                unavoidable += 1;
            }
        }
    }
    (avoidable, unavoidable)
}

#[test]
fn a_head_on_pair_that_only_tracks_could_have_avoided_each_other() {
    // Tracking only, the two UAVs fly into each other; the detector flagged the
    // conflict seconds before, when either could still turn away.
    let (out, params) = fly("head-on.yaml", Policy::TrackOnly);
    assert_eq!(
        out.metrics.uav_uav_failures, 2,
        "{:?}",
        out.metrics.failure_events
    );
    assert_eq!(check_verdicts(&out, &params), (2, 0));
}

#[test]
fn every_escape_of_the_encounter_suite_replays_clear() {
    for name in [
        "head-on-bird.yaml",
        "head-on-building.yaml",
        "swap-4.yaml",
        "crossing-90.yaml",
    ] {
        for policy in [Policy::TrackOnly, Policy::Hierarchical] {
            let (out, params) = fly(name, policy);
            let counts = check_verdicts(&out, &params);
            if policy == Policy::TrackOnly {
                // Nothing avoids: the encounter ends in failures, each avoidable.
                assert!(counts.0 > 0 && counts.1 == 0, "{name}: {counts:?}");
            }
            eprintln!(
                "{name} {policy:?}: {} failures, avoidable / unavoidable {counts:?}",
                out.metrics.failures
            );
        }
    }
}
