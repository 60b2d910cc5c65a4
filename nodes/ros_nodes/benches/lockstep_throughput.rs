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
use hcas_ros_nodes::launch::{self, LaunchConfig, NodeProgram, Processes};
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
    // Each mode of `--processes`, the modes interleaved run by run (the machine is
    // shared: a slow spell hits every mode alike).
    let modes = Processes::ALL;
    let mut dds: Vec<Vec<f64>> = vec![Vec::new(); modes.len()];
    let mut startup: Vec<Vec<f64>> = vec![Vec::new(); modes.len()];
    let mut process_counts = vec![0usize; modes.len()];
    for r in 0..runs {
        for (m, &processes) in modes.iter().enumerate() {
            let program = NodeProgram::Binaries {
                dir: Path::new(env!("CARGO_BIN_EXE_sensing_sim"))
                    .parent()
                    .unwrap()
                    .to_path_buf(),
            };
            let lc = LaunchConfig {
                steps: Some(steps),
                domain_id: Some(60 + (r * modes.len() + m) as u16 % 100),
                processes,
                ..LaunchConfig::new(
                    program,
                    scenario_file.clone(),
                    vec![params_file.clone()],
                    std::env::temp_dir().join(format!("hcas-bench-{}-{r}-{m}", std::process::id())),
                )
            };
            let t = Instant::now();
            let (summary, count) = rt
                .block_on(async {
                    let l = launch::start(&lc)?;
                    let count = l.nodes.len() + 1;
                    let s = tokio::time::timeout(Duration::from_secs(900), l.wait(|_| {}))
                        .await
                        .map_err(|_| anyhow::anyhow!("timed out"))??;
                    anyhow::Ok((s, count))
                })
                .expect("DDS run");
            process_counts[m] = count;
            let total = t.elapsed().as_secs_f64();
            dds[m].push(steps as f64 / summary.wall_s);
            startup[m].push(total - summary.wall_s);
        }
    }
    let l = median(local);
    println!("paper scenario, 5 UAVs (26 nodes over DDS), {steps} steps, median of {runs} runs");
    println!();
    println!(
        "| run | processes | steps/s | × real time (T = {} s) | in-process / DDS | start-up and shutdown (s) |",
        params.sim.vehicle.period_s
    );
    println!("|---|---|---|---|---|---|");
    let rt_factor = |s: f64| s * params.sim.vehicle.period_s;
    println!(
        "| in-process (one thread) | 1 | {l:.0} | {:.1} | 1 | |",
        rt_factor(l)
    );
    for (m, processes) in modes.iter().enumerate() {
        let d = median(dds[m].clone());
        let count = process_counts[m];
        println!(
            "| lockstep DDS, `--processes {}` | {count} | {d:.0} | {:.1} | {:.1} | {:.1} |",
            processes.name(),
            rt_factor(d),
            l / d,
            median(startup[m].clone())
        );
    }
}
