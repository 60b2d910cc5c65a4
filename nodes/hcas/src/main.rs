//! `hcas`: run the hierarchical collision avoidance system in-process, run seeded
//! experiments and plot scenarios and runs.

mod inputs;
mod plot;

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use hcas_core::scenario::SensingMode;
use hcas_runner::{run, run_experiment, table, Policy, RunConfig};
use indicatif::{ProgressBar, ProgressStyle};

#[derive(Parser)]
#[command(
    name = "hcas",
    version,
    about = "Hierarchical collision avoidance for fixed-wing UAV fleets"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run one scenario in-process and print its metrics.
    Simulate {
        #[command(flatten)]
        common: inputs::Common,
        #[command(flatten)]
        run: RunArgs,
        /// Seed of the run [default: the scenario's].
        #[arg(long)]
        seed: Option<u64>,
        /// Write an SVG of the run (paths, tracks coloured by layer, obstacles, failures).
        #[arg(long, value_name = "FILE.svg")]
        plot: Option<PathBuf>,
    },
    /// Run seeded tests (seed, seed+1, …) in parallel and print a table shaped like
    /// the paper's Tables 3 and 4.
    Experiment {
        #[command(flatten)]
        common: inputs::Common,
        #[command(flatten)]
        run: RunArgs,
        /// Number of tests.
        #[arg(long, default_value_t = 5)]
        tests: usize,
    },
    /// Run two policies on the same seeds and print the paper's Tables 3 and 4
    /// side by side (DMPC-only vs hierarchical by default).
    Compare {
        #[command(flatten)]
        common: inputs::Common,
        /// Sensing model [default: the scenario's].
        #[arg(long, value_parser = parse_sensing)]
        sensing: Option<SensingMode>,
        /// Control cycles [default: the scenario's].
        #[arg(long)]
        steps: Option<u64>,
        #[arg(long, default_value_t = 5)]
        tests: usize,
        /// The two policies, baseline first.
        #[arg(long, value_parser = parse_policy, num_args = 2, default_values = ["dmpc_only", "hierarchical"])]
        policies: Vec<Policy>,
    },
    /// Draw a scenario (reference paths, obstacles, initial positions) as SVG; with
    /// `--steps N` also fly it and draw the tracks.
    Plot {
        #[command(flatten)]
        common: inputs::Common,
        #[arg(long, value_parser = parse_policy)]
        policy: Option<Policy>,
        #[arg(long, value_parser = parse_sensing)]
        sensing: Option<SensingMode>,
        /// Steps to fly before drawing [default: 0, the layout only].
        #[arg(long, default_value_t = 0)]
        steps: u64,
        #[arg(long)]
        seed: Option<u64>,
        /// Output file.
        #[arg(long, value_name = "FILE.svg")]
        out: PathBuf,
    },
}

#[derive(Args)]
struct RunArgs {
    /// Arbitration policy (hierarchical, dmpc_only, track_only) [default: the
    /// arbiter's `arbiter.policy` parameter].
    #[arg(long, value_parser = parse_policy)]
    policy: Option<Policy>,
    /// Sensing model [default: the scenario's].
    #[arg(long, value_parser = parse_sensing)]
    sensing: Option<SensingMode>,
    /// Control cycles [default: the scenario's].
    #[arg(long)]
    steps: Option<u64>,
}

/// The policy a run uses: the CLI's, else the arbiters' parameter.
fn policy_name(policy: Option<Policy>, inputs: &inputs::Inputs) -> String {
    match policy {
        Some(p) => p.to_string(),
        None => {
            let mut names: Vec<&str> = inputs.params.uavs.iter().map(|u| u.policy.name()).collect();
            names.dedup();
            names.join("/")
        }
    }
}

fn parse_policy(s: &str) -> Result<Policy, String> {
    s.parse()
}

fn parse_sensing(s: &str) -> Result<SensingMode, String> {
    s.parse()
}

fn progress_bar(total: u64, label: &str) -> ProgressBar {
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{prefix} [{bar:40}] {pos}/{len} steps ({per_sec}, eta {eta})",
        )
        .expect("static template")
        .progress_chars("=> "),
    );
    bar.set_prefix(label.to_string());
    bar.enable_steady_tick(Duration::from_millis(200));
    bar
}

fn main() -> Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    match Cli::parse().command {
        Command::Simulate {
            common,
            run: args,
            seed,
            plot,
        } => {
            let inputs = common.load()?;
            let config = RunConfig {
                policy: args.policy,
                sensing: args.sensing.unwrap_or(inputs.scenario.spec.sensing),
                steps: args.steps.unwrap_or(inputs.scenario.spec.steps),
                seed: seed.unwrap_or(inputs.scenario.spec.seed),
                keep_frames: plot.is_some(),
            };
            let bar = progress_bar(config.steps, "simulate");
            let out = run(&inputs.scenario, &inputs.params, &config, |_| bar.inc(1))?;
            bar.finish_and_clear();
            println!(
                "scenario {} ({}), policy {}, sensing {}, seed {}, {} steps\n",
                inputs.scenario.spec.name,
                inputs.scenario.origin,
                policy_name(config.policy, &inputs),
                config.sensing.name(),
                config.seed,
                config.steps
            );
            print!("{}", table::run_table(&out.metrics));
            if let Some(path) = plot {
                plot::write(&path, &inputs.scenario, &out.frames, &out.metrics)
                    .with_context(|| format!("writing plot {}", path.display()))?;
                println!("\nplot written to {}", path.display());
            }
        }
        Command::Experiment {
            common,
            run: args,
            tests,
        } => {
            let inputs = common.load()?;
            let base = RunConfig {
                policy: args.policy,
                sensing: args.sensing.unwrap_or(inputs.scenario.spec.sensing),
                steps: args.steps.unwrap_or(inputs.scenario.spec.steps),
                seed: inputs.scenario.spec.seed,
                keep_frames: false,
            };
            let bar = progress_bar(base.steps * tests as u64, "experiment");
            let results = run_experiment(&inputs.scenario, &inputs.params, &base, tests, &|_| {
                bar.inc(1)
            })?;
            bar.finish_and_clear();
            println!(
                "scenario {} ({}), policy {}, sensing {}, {} tests × {} steps, seeds {}..={}\n",
                inputs.scenario.spec.name,
                inputs.scenario.origin,
                policy_name(base.policy, &inputs),
                base.sensing.name(),
                tests,
                base.steps,
                inputs.scenario.spec.seed,
                inputs.scenario.spec.seed + tests.saturating_sub(1) as u64
            );
            print!("{}", table::experiment_table(&results));
        }
        Command::Compare {
            common,
            sensing,
            steps,
            tests,
            policies,
        } => {
            let inputs = common.load()?;
            let spec = &inputs.scenario.spec;
            let mut all = Vec::new();
            for &policy in &policies {
                let base = RunConfig {
                    policy: Some(policy),
                    sensing: sensing.unwrap_or(spec.sensing),
                    steps: steps.unwrap_or(spec.steps),
                    seed: spec.seed,
                    keep_frames: false,
                };
                let bar = progress_bar(base.steps * tests as u64, policy.name());
                all.push(run_experiment(
                    &inputs.scenario,
                    &inputs.params,
                    &base,
                    tests,
                    &|_| bar.inc(1),
                )?);
                bar.finish_and_clear();
            }
            println!(
                "scenario {} ({}), sensing {}, {} tests × {} steps, seeds {}..={}\n",
                spec.name,
                inputs.scenario.origin,
                sensing.unwrap_or(spec.sensing).name(),
                tests,
                steps.unwrap_or(spec.steps),
                spec.seed,
                spec.seed + tests.saturating_sub(1) as u64
            );
            print!(
                "{}",
                table::compare_table([policies[0].name(), policies[1].name()], [&all[0], &all[1]])
            );
        }
        Command::Plot {
            common,
            policy,
            sensing,
            steps,
            seed,
            out,
        } => {
            let inputs = common.load()?;
            let config = RunConfig {
                policy,
                sensing: sensing.unwrap_or(inputs.scenario.spec.sensing),
                steps,
                seed: seed.unwrap_or(inputs.scenario.spec.seed),
                keep_frames: true,
            };
            let run_out = run(&inputs.scenario, &inputs.params, &config, |_| {})?;
            plot::write(&out, &inputs.scenario, &run_out.frames, &run_out.metrics)
                .with_context(|| format!("writing plot {}", out.display()))?;
            println!("plot written to {}", out.display());
        }
    }
    Ok(())
}
