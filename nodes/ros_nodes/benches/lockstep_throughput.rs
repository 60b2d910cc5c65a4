//! Lockstep DDS steps per second against in-process steps per second, the paper
//! scenario, measured in one run. Opens DDS participants, so run it inside the
//! private loopback-only network namespace:
//!
//! ```sh
//! bash tests/netns.sh cargo bench -p hcas_ros_nodes
//! ```
//!
//! `HCAS_BENCH_STEPS` (default 500) steps per run, `HCAS_BENCH_RUNS` (default 3)
//! runs of each; medians are printed. The DDS figure counts from step 0 to the last
//! step (the simulator's clock), not process start-up and discovery, which are
//! printed apart.

use std::path::Path;
use std::time::{Duration, Instant};

use hcas_core::params::ParamFile;
use hcas_core::scenario::{Scenario, ScenarioFile};
use hcas_experiment::{run, RunConfig};
use hcas_ros_nodes::launch::{self, LaunchConfig, NodeProgram};
use hcas_stack::FleetParams;

const REPO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let steps = env_u64("HCAS_BENCH_STEPS", 500);
    let runs = env_u64("HCAS_BENCH_RUNS", 3) as usize;
    let repo = Path::new(REPO);
    let scenario_file = repo.join("params/scenarios/paper.yaml");
    let params_file = repo.join("params/paper.yaml");
    let files = [ParamFile::load(&params_file).expect("params/paper.yaml")];
    let spec = ScenarioFile::load(&scenario_file).expect("paper scenario");
    let params = FleetParams::resolve(&files, &[], &spec.uav_ids()).expect("parameters");
    let scenario = Scenario::build(spec, "paper", &params.sim.vehicle).expect("scenario");
    let cfg = RunConfig {
        policy: None,
        sensing: scenario.spec.sensing,
        steps,
        seed: scenario.spec.seed,
        keep_frames: false,
    };
    let mut local = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        run(&scenario, &params, &cfg, |_| {}).expect("in-process run");
        local.push(steps as f64 / t.elapsed().as_secs_f64());
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .enable_all()
        .build()
        .expect("tokio");
    let mut dds = Vec::new();
    let mut startup = Vec::new();
    for r in 0..runs {
        let program = NodeProgram::Binaries {
            dir: Path::new(env!("CARGO_BIN_EXE_sensing_sim"))
                .parent()
                .unwrap()
                .to_path_buf(),
        };
        let lc = LaunchConfig {
            steps: Some(steps),
            domain_id: Some(60 + r as u16),
            ..LaunchConfig::new(
                program,
                scenario_file.clone(),
                vec![params_file.clone()],
                std::env::temp_dir().join(format!("hcas-bench-{}-{r}", std::process::id())),
            )
        };
        let t = Instant::now();
        let summary = rt
            .block_on(async {
                let l = launch::start(&lc)?;
                tokio::time::timeout(Duration::from_secs(900), l.wait(|_| {}))
                    .await
                    .map_err(|_| anyhow::anyhow!("timed out"))?
            })
            .expect("DDS run");
        let total = t.elapsed().as_secs_f64();
        dds.push(steps as f64 / summary.wall_s);
        startup.push(total - summary.wall_s);
    }
    let (l, d) = (median(local), median(dds));
    println!(
        "paper scenario, 5 UAVs (26 node processes over DDS), {steps} steps, median of {runs} runs"
    );
    println!();
    println!(
        "| run | steps/s | × real time (T = {} s) |",
        params.sim.vehicle.period_s
    );
    println!("|---|---|---|");
    let rt_factor = |s: f64| s * params.sim.vehicle.period_s;
    println!("| in-process (one thread) | {l:.0} | {:.1} |", rt_factor(l));
    println!("| lockstep DDS | {d:.0} | {:.1} |", rt_factor(d));
    println!();
    println!(
        "in-process / DDS = {:.1}; DDS start-up and shutdown (median) {:.1} s",
        l / d,
        median(startup)
    );
}
