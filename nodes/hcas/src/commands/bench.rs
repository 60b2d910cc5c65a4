//! `hcas bench scale`: the in-process runner on fleets of growing size at constant
//! density, timed on the wall clock of this machine (a benchmark: it prints, it
//! asserts nothing).

use std::time::Instant;

use anyhow::Result;
use hcas_core::scenario::{Scenario, ScenarioFile, SensingMode};
use hcas_experiment::grid::GridSpec;
use hcas_experiment::{run, RunConfig};
use hcas_stack::{FleetParams, Policy};

use crate::cli::ScaleArgs;
use crate::inputs;

/// One fleet size measured.
struct Row {
    uavs: usize,
    median_s: f64,
    /// Median wall time per UAV and step \[µs\].
    per_uav_step_us: f64,
    steps_per_s: f64,
    /// Peak resident memory of the process after the runs \[MiB\], where known.
    peak_rss_mib: Option<f64>,
    failures: u64,
}

/// The process's peak resident set \[MiB\] (`VmHWM` of /proc/self/status; Linux).
fn peak_rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

pub fn scale(a: ScaleArgs) -> Result<()> {
    let files = [inputs::params_file(&a.params)?];
    let steps = a.steps;
    let threads = rayon::current_num_threads();
    println!(
        "hcas bench scale: grid scenarios 300 m apart, hierarchical, deterministic sensing, \
         {steps} steps, median of {} runs, {threads} threads",
        a.runs
    );
    let mut rows = Vec::new();
    for &n in &a.uavs {
        // clap bounded it by MAX_UAVS.
        let n = n as usize;
        let name = format!("scale-{n}");
        let text = GridSpec {
            steps,
            ..GridSpec::with_uavs(n)
        }
        .yaml(&name)?;
        let spec = ScenarioFile::parse(&text, &name)?;
        let params = FleetParams::resolve(&files, &[], &spec.uav_ids())?;
        let scenario = Scenario::build(spec, &name, &params.sim.vehicle)?;
        let period_s = params.sim.vehicle.period_s;
        let config = RunConfig {
            policy: Some(Policy::Hierarchical),
            sensing: SensingMode::Deterministic,
            steps,
            seed: 1,
            keep_frames: false,
        };
        let mut times = Vec::new();
        let mut failures = 0;
        for _ in 0..a.runs {
            let start = Instant::now();
            failures = run(&scenario, &params, &config, |_| {})?.metrics.failures;
            times.push(start.elapsed().as_secs_f64());
        }
        times.sort_by(f64::total_cmp);
        let median_s = times[times.len() / 2];
        let row = Row {
            uavs: n,
            median_s,
            per_uav_step_us: median_s / (n as f64 * steps as f64) * 1e6,
            steps_per_s: steps as f64 / median_s,
            peak_rss_mib: peak_rss_mib(),
            failures,
        };
        println!(
            "{n} UAVs: {:.2} s per run, {:.1} µs per UAV-step, {:.2}× real time",
            row.median_s,
            row.per_uav_step_us,
            row.steps_per_s * period_s
        );
        rows.push((row, period_s));
    }
    println!();
    println!(
        "| UAVs | median run (s) | per UAV-step (µs) | steps/s | × real time | peak RSS (MiB) | failures |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (r, period_s) in &rows {
        let rss = r
            .peak_rss_mib
            .map_or_else(|| "n/a".to_string(), |m| format!("{m:.0}"));
        println!(
            "| {} | {:.2} | {:.1} | {:.1} | {:.2} | {rss} | {} |",
            r.uavs,
            r.median_s,
            r.per_uav_step_us,
            r.steps_per_s,
            r.steps_per_s * period_s,
            r.failures
        );
    }
    if let (Some((first, _)), Some((last, _))) = (rows.first(), rows.last()) {
        println!(
            "\ncost per UAV-step at {} UAVs / at {} UAVs: {:.2}",
            last.uavs,
            first.uavs,
            last.per_uav_step_us / first.per_uav_step_us
        );
    }
    Ok(())
}
