//! The intent link of in-process runs (`comm.*`, `hcas_stack::comm`): a link without
//! loss or delay flies the direct run exactly, and loss, delay and range reach the
//! layers.

use std::path::{Path, PathBuf};

use hcas_core::params::{ParamFile, ParamValue};
use hcas_core::scenario::{Scenario, ScenarioFile, SensingMode};
use hcas_experiment::{run, RunConfig, RunOutput};
use hcas_stack::{FleetParams, Policy};

fn root() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).to_path_buf()
}

fn fly(scenario: &str, steps: u64, overrides: &[(&str, f64)]) -> RunOutput {
    let files = [ParamFile::load(&root().join("params/paper.yaml")).unwrap()];
    let path = root().join(scenario);
    let spec = ScenarioFile::load(&path).unwrap();
    let overrides: Vec<(String, ParamValue)> = overrides
        .iter()
        .map(|(k, v)| (k.to_string(), ParamValue::Double(*v)))
        .collect();
    let params = FleetParams::resolve(&files, &overrides, &spec.uav_ids()).unwrap();
    let scenario = Scenario::build(spec, scenario, &params.sim.vehicle).unwrap();
    let config = RunConfig {
        policy: Some(Policy::Hierarchical),
        sensing: SensingMode::Deterministic,
        steps,
        seed: 1,
        keep_frames: true,
    };
    run(&scenario, &params, &config, |_| {}).unwrap()
}

fn largest_difference_m(a: &RunOutput, b: &RunOutput) -> f64 {
    a.frames
        .iter()
        .zip(&b.frames)
        .flat_map(|(f, g)| f.uavs.iter().zip(&g.uavs))
        .map(|(u, v)| (u.state.position() - v.state.position()).norm())
        .fold(0.0, f64::max)
}

#[test]
fn a_link_without_loss_or_delay_flies_the_direct_run() {
    // 0.04 s rounds to no step of delay, but is not the perfect link's 0: the run goes
    // through the links and must not move by a bit.
    let direct = fly("params/scenarios/paper.yaml", 600, &[]);
    let linked = fly(
        "params/scenarios/paper.yaml",
        600,
        &[("comm.delay_s", 0.04)],
    );
    assert_eq!(direct.frames, linked.frames);
    assert_eq!(direct.metrics, linked.metrics);
}

#[test]
fn loss_delay_and_range_reach_the_layers() {
    let direct = fly("params/scenarios/paper.yaml", 600, &[]);
    for overrides in [
        [("comm.loss_probability", 0.3), ("comm.delay_s", 0.0)],
        [("comm.loss_probability", 0.0), ("comm.delay_s", 0.5)],
        [("comm.range_m", 100.0), ("comm.delay_s", 0.0)],
    ] {
        let degraded = fly("params/scenarios/paper.yaml", 600, &overrides);
        assert!(
            largest_difference_m(&direct, &degraded) > 1.0,
            "{overrides:?} changed nothing"
        );
        assert!(degraded.frames.iter().all(|f| f
            .uavs
            .iter()
            .all(|u| u.state.is_finite() && u.heading_rate_rad_s.abs() <= 0.6)));
    }
}

#[test]
fn a_head_on_pair_with_a_lossy_late_link_still_passes() {
    // 30 % of intents lost and every one 0.5 s late: the pair still keeps R_s.
    let out = fly(
        "params/scenarios/encounters/head-on.yaml",
        600,
        &[("comm.loss_probability", 0.3), ("comm.delay_s", 0.5)],
    );
    assert_eq!(
        out.metrics.uav_uav_failures, 0,
        "{:?}",
        out.metrics.failure_events
    );
    assert!(out.metrics.min_uav_separation_m > 30.0);
}
