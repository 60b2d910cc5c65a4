//! The paper scenario is conflict-rich: without avoidance (PLOS tracking only) every
//! one of the 5 tests of the paper protocol (5 UAVs, 5000 cycles) has at least 60
//! failures — the level of the paper's DMPC-only baseline — so it can show what
//! avoidance is worth. Also: runs are reproducible per seed.

use std::path::Path;

use hcas_core::params::ParamFile;
use hcas_core::scenario::{Scenario, ScenarioFile, SensingMode};
use hcas_experiment::{run, run_experiment, RunConfig};
use hcas_stack::{FleetParams, Policy};

fn load() -> (Scenario, FleetParams) {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."));
    let files = [ParamFile::load(&root.join("params/paper.yaml")).unwrap()];
    let path = root.join("params/scenarios/paper.yaml");
    let spec = ScenarioFile::load(&path).unwrap();
    let params = FleetParams::resolve(&files, &[], &spec.uav_ids()).unwrap();
    let scenario = Scenario::build(spec, "paper.yaml", &params.sim.vehicle).unwrap();
    (scenario, params)
}

#[test]
fn paper_scenario_matches_the_papers_setting() {
    let (s, _) = load();
    assert_eq!(s.paths.len(), 5);
    for p in &s.paths {
        assert!(
            (1400.0..1600.0).contains(&p.length_m()),
            "lap {} m",
            p.length_m()
        );
    }
    // Every pair of paths intersects: some sample of one lies within a spacing of the other
    // on both sides (a sign change of the signed cross-track distance).
    for i in 0..5 {
        for j in (i + 1)..5 {
            let signs: Vec<bool> = s.paths[i]
                .points()
                .iter()
                .map(|p| s.paths[j].project(p).cross_track_m > 0.0)
                .collect();
            let changes = signs.windows(2).filter(|w| w[0] != w[1]).count();
            assert!(changes >= 2, "paths {} and {} do not cross", i + 1, j + 1);
        }
    }
    // At least four static obstacles sit on a path (surface within R_s of it).
    let on_path = s
        .spec
        .static_obstacles
        .iter()
        .filter(|o| {
            let c = nalgebra::Point2::new(o.center_m[0], o.center_m[1]);
            s.paths.iter().any(|p| p.distance(&c) - o.radius_m <= 30.0)
        })
        .count();
    assert!(on_path >= 4, "{on_path} static obstacles on the paths");
    assert!(s.spec.dynamic_obstacles.len() >= 3);
}

#[test]
fn track_only_has_at_least_sixty_failures_per_test() {
    let (s, p) = load();
    let base = RunConfig {
        policy: Some(Policy::TrackOnly),
        sensing: SensingMode::Deterministic,
        steps: 5000,
        seed: 0,
        keep_frames: false,
    };
    let results = run_experiment(&s, &p, &base, 5, &|_| {}).unwrap();
    for r in &results {
        assert!(
            r.metrics.failures >= 60,
            "test {} (seed {}): {} failures",
            r.test,
            r.seed,
            r.metrics.failures
        );
        assert!((r.metrics.distance_per_uav_m - 9500.0).abs() < 1e-6);
        // Dynamic obstacles cross the paths: each test sees some of their failures.
        assert!(r.metrics.dynamic_failures > 0);
    }
}

#[test]
fn runs_are_reproducible_per_seed() {
    let (s, p) = load();
    let cfg = |seed| RunConfig {
        policy: Some(Policy::TrackOnly),
        sensing: SensingMode::Probabilistic,
        steps: 600,
        seed,
        keep_frames: true,
    };
    let a = run(&s, &p, &cfg(7), |_| {}).unwrap();
    let b = run(&s, &p, &cfg(7), |_| {}).unwrap();
    let c = run(&s, &p, &cfg(8), |_| {}).unwrap();
    assert_eq!(a.frames, b.frames);
    assert_eq!(a.metrics, b.metrics);
    assert_ne!(a.frames[0].uavs, c.frames[0].uavs);
    for f in &a.frames {
        for u in &f.uavs {
            assert!(u.state.is_finite() && u.heading_rate_rad_s.abs() <= 0.6);
        }
    }
}
