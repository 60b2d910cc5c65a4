//! Seeded multi-test experiments: test t runs with seed `scenario.seed + t`, every
//! test in parallel across the machine's cores.

use std::sync::atomic::{AtomicU64, Ordering};

use hcas_core::metrics::RunMetrics;
use hcas_core::scenario::Scenario;
use rayon::prelude::*;

use crate::run::{run, LayerStats, RunConfig, RunError};
use hcas_stack::fleet_params::FleetParams;

/// One test of an experiment.
#[derive(Debug, Clone)]
pub struct TestResult {
    /// 1-based test number.
    pub test: usize,
    pub seed: u64,
    pub metrics: RunMetrics,
    pub stats: LayerStats,
}

/// Most tests of an experiment: every test's metrics are kept for the tables (a few
/// kB each), and 10⁵ tests of the paper's 5,000 steps take days already.
pub const MAX_TESTS: usize = 100_000;

/// Runs `tests` seeded tests of `base` (its seed is replaced per test);
/// `progress(steps_done_total)` may be called from several threads. No test, more
/// than [`MAX_TESTS`], or seeds past `u64::MAX`, is an error.
pub fn run_experiment(
    scenario: &Scenario,
    params: &FleetParams,
    base: &RunConfig,
    tests: usize,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<Vec<TestResult>, RunError> {
    let first = scenario.spec.seed;
    if tests == 0 {
        return Err(RunError::NoTests);
    }
    if tests > MAX_TESTS {
        return Err(RunError::TooManyTests { tests });
    }
    if u64::try_from(tests - 1)
        .ok()
        .and_then(|n| first.checked_add(n))
        .is_none()
    {
        return Err(RunError::SeedOverflow { first, tests });
    }
    let done = AtomicU64::new(0);
    (0..tests)
        .into_par_iter()
        .map(|t| {
            // Checked above: first + tests − 1 fits.
            let seed = first + t as u64;
            let config = RunConfig {
                seed,
                keep_frames: false,
                ..*base
            };
            let out = run(scenario, params, &config, |_| {
                progress(done.fetch_add(1, Ordering::Relaxed) + 1)
            })?;
            Ok(TestResult {
                test: t + 1,
                seed,
                metrics: out.metrics,
                stats: out.stats,
            })
        })
        .collect()
}
