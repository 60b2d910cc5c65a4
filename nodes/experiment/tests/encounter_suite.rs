//! The encounter suite (`params/scenarios/encounters/*.yaml`, staged with
//! `start_arc_m`) flown in-process with `params/paper.yaml`, the scenario's sensing
//! and seed, under the hierarchical policy; each encounter's outcome (failures, how
//! many the oracle found avoidable, the smallest separation overall and UAV–UAV, to
//! 0.01 m) must equal the one recorded in
//! `params/scenarios/encounters/outcomes.txt`. A change that moves an outcome fails
//! here with the whole new table; when the change is meant, rewrite the file with
//! `HCAS_BLESS=1 cargo test -p hcas_experiment --test encounter_suite` and commit it.
//! Also asserted on every encounter: every applied |u| ≤ ω_max and finite.

use std::path::{Path, PathBuf};

use hcas_core::params::ParamFile;
use hcas_core::scenario::{Scenario, ScenarioFile};
use hcas_experiment::{run, RunConfig};
use hcas_stack::{FleetParams, Policy};

fn root() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).to_path_buf()
}

/// One encounter's outcome line: `name | failures | avoidable | min separation | min
/// UAV–UAV`.
fn outcome(path: &Path) -> String {
    let files = [ParamFile::load(&root().join("params/paper.yaml")).unwrap()];
    let spec = ScenarioFile::load(path).unwrap();
    let params = FleetParams::resolve(&files, &[], &spec.uav_ids()).unwrap();
    let scenario = Scenario::build(spec, &path.display().to_string(), &params.sim.vehicle)
        .unwrap_or_else(|e| panic!("{e}"));
    let config = RunConfig {
        policy: Some(Policy::Hierarchical),
        sensing: scenario.spec.sensing,
        steps: scenario.spec.steps,
        seed: scenario.spec.seed,
        keep_frames: true,
    };
    let out = run(&scenario, &params, &config, |_| {}).unwrap();
    let omega = params.sim.vehicle.max_heading_rate_rad_s;
    for f in &out.frames {
        for u in &f.uavs {
            let rate = u.heading_rate_rad_s;
            assert!(
                rate.is_finite() && rate.abs() <= omega + 1e-12,
                "{}: UAV {} at step {}: |u| = {rate}",
                scenario.spec.name,
                u.id,
                f.step
            );
        }
    }
    let m = &out.metrics;
    format!(
        "| {} | {} | {} | {:.2} | {:.2} |",
        scenario.spec.name,
        m.failures,
        m.avoidable_failures(),
        m.min_separation_m,
        m.min_uav_separation_m
    )
}

#[test]
fn every_encounter_has_its_recorded_outcome() {
    let dir = root().join("params/scenarios/encounters");
    let mut scenarios: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    scenarios.sort();
    assert!(scenarios.len() >= 7, "{scenarios:?}");
    let mut table = String::from(
        "| encounter | failures | of which avoidable | min separation (m) | min UAV–UAV separation (m) |\n|---|---|---|---|---|\n",
    );
    for s in &scenarios {
        table.push_str(&outcome(s));
        table.push('\n');
    }
    let recorded_path = dir.join("outcomes.txt");
    if std::env::var_os("HCAS_BLESS").is_some() {
        std::fs::write(&recorded_path, &table).unwrap();
        return;
    }
    let recorded = std::fs::read_to_string(&recorded_path).unwrap_or_default();
    assert_eq!(
        table,
        recorded,
        "the encounters' outcomes changed (new table above, {} below); if meant: \
         HCAS_BLESS=1 cargo test -p hcas_experiment --test encounter_suite",
        recorded_path.display()
    );
}
