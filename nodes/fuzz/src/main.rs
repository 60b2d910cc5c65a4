//! `hcas-fuzz`: runs the fuzz targets of [`hcas_fuzz`] with many cases and prints a
//! table per run: cases, wall time, panics, the slowest case, and the peak bytes one
//! case allocated against the target's bound. Exits 1 when a target fails (a panic, a
//! property violated, the allocation bound exceeded) and 3 when a case runs past the
//! time limit (the watchdog names it).
//!
//! ```text
//! cargo run --release -p hcas_fuzz -- --cases 1000000 [--target NAME] [--seed N] [--jobs J]
//! ```
//!
//! The cases of a target are split over `--jobs` threads (default: the machine's
//! cores), each from its own seed (see [`hcas_fuzz::run_jobs`]).

use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use hcas_fuzz::{run_jobs, target, CountingAlloc, Report, TARGETS};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

#[derive(Parser)]
#[command(about = "Runs hcas's fuzz targets: decoders, parsers, bags and the layer libraries")]
struct Args {
    /// Cases per target.
    #[arg(long, default_value_t = 100_000, value_parser = clap::value_parser!(u32).range(1..))]
    cases: u32,
    /// Run only this target (repeatable); every target when absent.
    #[arg(long = "target", value_name = "NAME")]
    targets: Vec<String>,
    /// Seed of the case generator (a failure or hang names the seed that reproduces it).
    #[arg(long)]
    seed: Option<u64>,
    /// Threads a target's cases are split over (default: the machine's cores). Shard i
    /// runs from seed + i, so a failure names the seed and count that reproduce it with
    /// `--jobs 1`.
    #[arg(long)]
    jobs: Option<std::num::NonZeroUsize>,
    /// A case running longer than this is reported as a hang [s].
    #[arg(long, default_value_t = 60.0)]
    case_limit_s: f64,
    /// List the targets and exit.
    #[arg(long)]
    list: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    if args.list {
        for t in TARGETS {
            println!("{:<18} {}", t.name, t.about);
        }
        return ExitCode::SUCCESS;
    }
    let mut chosen = Vec::new();
    for name in &args.targets {
        match target(name) {
            Some(t) => chosen.push(t),
            None => {
                let names: Vec<&str> = TARGETS.iter().map(|t| t.name).collect();
                eprintln!(
                    "error: no target {name:?}; the targets are {}",
                    names.join(", ")
                );
                return ExitCode::from(2);
            }
        }
    }
    if chosen.is_empty() {
        chosen = TARGETS.iter().collect();
    }
    if !(args.case_limit_s.is_finite() && args.case_limit_s > 0.0) {
        eprintln!("error: --case-limit-s must be a positive number of seconds");
        return ExitCode::from(2);
    }
    let seed = args.seed.unwrap_or_else(|| {
        std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(1, |d| d.as_secs())
    });
    let limit = Duration::from_secs_f64(args.case_limit_s);
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().unwrap_or(std::num::NonZeroUsize::MIN)
    });
    println!(
        "seed {seed}, {} cases per target on {jobs} threads, case limit {} s\n",
        args.cases, args.case_limit_s
    );
    println!("| target | cases | wall (s) | panics | slowest case (ms) | peak per case (MiB) | bound (MiB) | result |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut problems = Vec::new();
    for t in chosen {
        let report = run_jobs(t, args.cases, seed, limit, jobs);
        println!("{}", row(&report));
        problems.extend(report.problems());
    }
    if problems.is_empty() {
        return ExitCode::SUCCESS;
    }
    eprintln!("\n{} problems (seed {seed}):", problems.len());
    for p in &problems {
        eprintln!("- {p}");
    }
    ExitCode::FAILURE
}

fn row(r: &Report) -> String {
    let mib = |b: u64| b as f64 / (1 << 20) as f64;
    format!(
        "| {} | {} | {:.1} | {} | {:.2} | {} | {:.0} | {} |",
        r.target,
        r.cases,
        r.wall.as_secs_f64(),
        r.panics,
        r.slowest.as_secs_f64() * 1e3,
        r.peak_case_bytes
            .map_or("-".into(), |b| format!("{:.2}", mib(b))),
        mib(r.max_case_bytes),
        if r.problems().is_empty() {
            "ok"
        } else {
            "FAILED"
        },
    )
}
