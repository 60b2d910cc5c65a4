//! The encounter suite (`params/scenarios/encounters/*.yaml`, staged with
//! `start_arc_m`) flown in-process with `params/paper.yaml`, the scenario's sensing
//! and seed, under the hierarchical policy, over the paper's perfect link and over a
//! lossy, late one (30 % of intents lost, 0.5 s delay: `comm.loss_probability`,
//! `comm.delay_s`); each encounter's outcome on each link (failures, how many the
//! oracle found avoidable, the smallest separation overall and UAV–UAV, to 0.01 m)
//! must equal the one recorded in
//! `params/scenarios/encounters/outcomes.txt`. A change that moves an outcome fails
//! here with the whole new table; when the change is meant, rewrite the file with
//! `HCAS_BLESS=1 cargo test -p hcas_experiment --test encounter_suite` and commit it.
//! Also asserted on every encounter: every applied |u| ≤ ω_max and finite.

use std::path::{Path, PathBuf};

use hcas_core::params::{ParamFile, ParamValue};
use hcas_core::scenario::{Scenario, ScenarioFile};
use hcas_experiment::{run, RunConfig};
use hcas_stack::{FleetParams, Policy};

fn root() -> PathBuf {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).to_path_buf()
}

/// The links every encounter is flown over: a name for the table and the `comm.*`
/// overrides.
const LINKS: [(&str, &[(&str, f64)]); 2] = [
    ("perfect", &[]),
    (
        "30 % loss, 0.5 s delay",
        &[("comm.loss_probability", 0.3), ("comm.delay_s", 0.5)],
    ),
];

/// One encounter's outcome line over one link: `name | link | failures | avoidable |
/// min separation | min UAV–UAV`.
fn outcome(path: &Path, (link, comm): (&str, &[(&str, f64)])) -> String {
    let files = [ParamFile::load(&root().join("params/paper.yaml")).unwrap()];
    let spec = ScenarioFile::load(path).unwrap();
    let overrides: Vec<(String, ParamValue)> = comm
        .iter()
        .map(|&(key, value)| (key.to_string(), ParamValue::Double(value)))
        .collect();
    let params = FleetParams::resolve(&files, &overrides, &spec.uav_ids()).unwrap();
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
                "{} over the {link} link: UAV {} at step {}: |u| = {rate}",
                scenario.spec.name,
                u.id,
                f.step
            );
        }
    }
    let m = &out.metrics;
    format!(
        "| {} | {link} | {} | {} | {:.2} | {:.2} |",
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
    assert!(scenarios.len() >= 9, "{scenarios:?}");
    let mut table = String::from(
        "| encounter | link | failures | of which avoidable | min separation (m) | min UAV–UAV separation (m) |\n|---|---|---|---|---|---|\n",
    );
    for s in &scenarios {
        for link in LINKS {
            table.push_str(&outcome(s, link));
            table.push('\n');
        }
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
