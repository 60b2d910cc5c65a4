//! `hcas_fuzz`: the properties of hcas's input boundaries and layer libraries, and the
//! machinery that runs them — as property tests in CI (`tests/properties.rs`, 10⁴ cases
//! a target) and as the fuzz command `hcas-fuzz` (as many cases as asked).
//!
//! Each [`Target`] is one generator of inputs (a proptest strategy) and one check of
//! what the code under test must do with every input: return `Ok` or a named error,
//! never panic, never hang, allocate within the target's stated bound, and give
//! outputs that keep the layer's invariants. The targets live here, in one crate,
//! rather than in each crate's own `tests/`: the fuzz binary runs exactly the same
//! definitions as the tests (one source of truth), a newcomer finds every property in
//! [`targets`], and no library or the `hcas` command line gains a proptest
//! dependency.
//!
//! [`run`] drives one target through proptest's `TestRunner` (a seeded RNG, so a
//! failure is reproducible from the seed and the case count), each case inside
//! [`measure`]'s guard: its wall time, the peak bytes it allocated (counted by
//! [`measure::CountingAlloc`], which the test and the binary install as their global
//! allocator) and whether it panicked; a watchdog ends the process with a report when
//! one case runs longer than the time limit, instead of waiting for a hang.

pub mod gen;
pub mod measure;
pub mod targets;

use std::time::Duration;

use proptest::strategy::Strategy;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};

pub use measure::{CountingAlloc, Report};
pub use targets::TARGETS;

/// One fuzz target: a generator of inputs and the property each must satisfy.
pub struct Target {
    /// Its name (`--target NAME`).
    pub name: &'static str,
    /// What it feeds to what.
    pub about: &'static str,
    /// The most bytes one case may allocate at once (peak above what was allocated
    /// when the case started), inputs generated before the case not counted.
    pub max_case_bytes: u64,
    /// Runs the cases of `runner`'s configuration, each through `guard`.
    drive: fn(&mut TestRunner, &measure::Guard) -> Result<(), String>,
}

impl std::fmt::Debug for Target {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Target").field("name", &self.name).finish()
    }
}

/// The target named `name`.
pub fn target(name: &str) -> Option<&'static Target> {
    TARGETS.iter().find(|t| t.name == name)
}

/// Runs `cases` cases of `target` from `seed`; a case running longer than
/// `case_limit` ends the process (exit code [`measure::HANG_EXIT_CODE`]) with a
/// report naming the target, the case and the seed.
pub fn run(target: &Target, cases: u32, seed: u64, case_limit: Duration) -> Report {
    let config = Config {
        cases,
        failure_persistence: None,
        // Every generated input is used: nothing is rejected.
        max_global_rejects: 0,
        ..Config::default()
    };
    let mut seed_bytes = [0u8; 32];
    seed_bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let rng = TestRng::from_seed(RngAlgorithm::ChaCha, &seed_bytes);
    let mut runner = TestRunner::new_with_rng(config, rng);
    let guard = measure::Guard::start(target, seed, case_limit);
    let outcome = (target.drive)(&mut runner, &guard);
    guard.finish(target, outcome)
}

/// The seed of shard `shard` of a run from `seed` split over [`run_jobs`]' threads:
/// shard 0 has the run's seed, so one job is [`run`] itself.
pub fn shard_seed(seed: u64, shard: usize) -> u64 {
    seed.wrapping_add(shard as u64)
}

/// Runs `cases` cases of `target` on `jobs` threads: shard i runs its share of the
/// cases from [`shard_seed`]`(seed, i)`, so each is reproducible alone (`--jobs 1
/// --seed` that seed, `--cases` its share). The report adds the shards' cases and
/// panics and keeps the slowest case, the largest peak and the first failure (named
/// with its shard's seed); its wall time is the whole run's.
pub fn run_jobs(
    target: &Target,
    cases: u32,
    seed: u64,
    case_limit: Duration,
    jobs: std::num::NonZeroUsize,
) -> Report {
    let jobs = jobs.get().min(cases.max(1) as usize);
    if jobs == 1 {
        return run(target, cases, seed, case_limit);
    }
    let start = std::time::Instant::now();
    let shares = measure::split(cases, jobs);
    let reports: Vec<Report> = std::thread::scope(|scope| {
        let handles: Vec<_> = shares
            .iter()
            .enumerate()
            .map(|(i, &n)| scope.spawn(move || run(target, n, shard_seed(seed, i), case_limit)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
            .collect()
    });
    Report::merged(seed, &reports, &shares, start.elapsed())
}

/// Runs `check` on `cases` inputs of `strategy` (the body of every target's `drive`).
fn drive<S>(
    runner: &mut TestRunner,
    guard: &measure::Guard,
    strategy: S,
    check: fn(&S::Value) -> Result<(), String>,
) -> Result<(), String>
where
    S: Strategy,
    S::Value: Sync,
{
    runner
        .run(&strategy, |input| {
            guard
                .case(&input, &mut || check(&input))
                .map_err(TestCaseError::fail)
        })
        .map_err(|e| e.to_string())
}
