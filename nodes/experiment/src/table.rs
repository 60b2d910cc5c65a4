//! Tables of results shaped like the paper's Tables 3 and 4 (failures and mean
//! collision-free distance per test, summation, mean), with the extra metrics,
//! as GitHub-flavoured Markdown so they paste into the README unchanged.

use std::fmt::Write;

use hcas_core::metrics::RunMetrics;
use hcas_core::Layer;

use crate::experiment::TestResult;

/// "220.93", or "no failure".
pub fn collision_free(d: Option<f64>) -> String {
    d.map_or_else(|| "no failure".to_string(), |d| format!("{d:.2}"))
}

fn layer_share(m: &RunMetrics) -> String {
    Layer::ALL[..4]
        .iter()
        .map(|l| format!("{:.1}", 100.0 * m.layer_share[l.code() as usize]))
        .collect::<Vec<_>>()
        .join(" / ")
}

fn median(values: &mut [u64]) -> f64 {
    values.sort_unstable();
    let n = values.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        values[n / 2] as f64
    } else {
        (values[n / 2 - 1] as f64 + values[n / 2] as f64) / 2.0
    }
}

/// The experiment table, one row per test, then Summation and Mean rows, then the
/// distribution of failures per test.
pub fn experiment_table(results: &[TestResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| Test | Seed | Failures | Mean collision-free distance (m) | UAV–UAV | Static | Dynamic | Min separation (m) | Cross-track (m) | Path overhead (%) | Effort (rad²/s) | Track / Path / DMPC / Reactive (%) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in results {
        let m = &r.metrics;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {} |",
            r.test,
            r.seed,
            m.failures,
            collision_free(m.mean_collision_free_distance_m),
            m.uav_uav_failures,
            m.static_failures,
            m.dynamic_failures,
            m.min_separation_m,
            m.mean_cross_track_m,
            100.0 * m.path_length_overhead,
            m.control_effort_rad2_s,
            layer_share(m),
        );
    }
    let n = results.len().max(1) as f64;
    let sum = |f: fn(&RunMetrics) -> u64| results.iter().map(|r| f(&r.metrics)).sum::<u64>();
    let mean = |f: fn(&RunMetrics) -> f64| results.iter().map(|r| f(&r.metrics)).sum::<f64>() / n;
    let _ = writeln!(
        s,
        "| Summation | | {} | | {} | {} | {} | | | | | |",
        sum(|m| m.failures),
        sum(|m| m.uav_uav_failures),
        sum(|m| m.static_failures),
        sum(|m| m.dynamic_failures)
    );
    // The paper's Mean row averages the per-test column; a test without failures
    // makes that mean unbounded.
    let cfd: Option<Vec<f64>> = results
        .iter()
        .map(|r| r.metrics.mean_collision_free_distance_m)
        .collect();
    let mean_cfd = cfd.map(|v| v.iter().sum::<f64>() / n);
    let _ = writeln!(
        s,
        "| Mean | | {:.1} | {} | {:.1} | {:.1} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} | |",
        sum(|m| m.failures) as f64 / n,
        collision_free(mean_cfd),
        sum(|m| m.uav_uav_failures) as f64 / n,
        sum(|m| m.static_failures) as f64 / n,
        sum(|m| m.dynamic_failures) as f64 / n,
        results
            .iter()
            .map(|r| r.metrics.min_separation_m)
            .fold(f64::INFINITY, f64::min),
        mean(|m| m.mean_cross_track_m),
        100.0 * mean(|m| m.path_length_overhead),
        mean(|m| m.control_effort_rad2_s),
    );
    let mut failures: Vec<u64> = results.iter().map(|r| r.metrics.failures).collect();
    let distance: f64 = results.iter().map(|r| r.metrics.distance_per_uav_m).sum();
    let total: u64 = failures.iter().sum();
    let _ = writeln!(
        s,
        "\nFailures per test over {} tests: min {}, median {}, max {}. Pooled: {}. (Min separation in the Mean row is the minimum over tests.)",
        results.len(),
        failures.iter().min().copied().unwrap_or(0),
        median(&mut failures),
        failures.iter().max().copied().unwrap_or(0),
        if total == 0 {
            "no failure".to_string()
        } else {
            format!("{:.2} m flown per UAV per failure", distance / total as f64)
        },
    );
    s
}

/// The metrics of one run as a two-column table.
pub fn run_table(m: &RunMetrics) -> String {
    let mut s = String::new();
    let rows = [
        ("Steps", m.steps.to_string()),
        ("UAVs", m.uavs.to_string()),
        ("Failures", m.failures.to_string()),
        (
            "  UAV–UAV / static / dynamic",
            format!(
                "{} / {} / {}",
                m.uav_uav_failures, m.static_failures, m.dynamic_failures
            ),
        ),
        (
            "Distance flown per UAV (m)",
            format!("{:.1}", m.distance_per_uav_m),
        ),
        (
            "Mean collision-free distance (m)",
            collision_free(m.mean_collision_free_distance_m),
        ),
        ("Min separation (m)", format!("{:.2}", m.min_separation_m)),
        (
            "Min UAV–UAV separation (m)",
            format!("{:.2}", m.min_uav_separation_m),
        ),
        (
            "Mean cross-track error (m)",
            format!("{:.2}", m.mean_cross_track_m),
        ),
        (
            "Path-length overhead (%)",
            format!("{:.2}", 100.0 * m.path_length_overhead),
        ),
        (
            "Control effort ∫u² dt per UAV (rad²/s)",
            format!("{:.3}", m.control_effort_rad2_s),
        ),
        (
            "Time share track / path / DMPC / reactive (%)",
            layer_share(m),
        ),
    ];
    let _ = writeln!(s, "| Metric | Value |\n|---|---|");
    for (k, v) in rows {
        let _ = writeln!(s, "| {k} | {v} |");
    }
    s
}

/// The paper's Table 3/4 layout for two policies run on the same seeds: failures
/// and mean collision-free distance per test, Summation and Mean rows; then the
/// extra metrics of each policy.
pub fn compare_table(names: [&str; 2], results: [&[TestResult]; 2]) -> String {
    let mut s = String::new();
    let [a, b] = names;
    let _ = writeln!(
        s,
        "| Test | Seed | Failures: {a} | Failures: {b} | Mean collision-free distance (m): {a} | Mean collision-free distance (m): {b} |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|");
    for (ra, rb) in results[0].iter().zip(results[1]) {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} |",
            ra.test,
            ra.seed,
            ra.metrics.failures,
            rb.metrics.failures,
            collision_free(ra.metrics.mean_collision_free_distance_m),
            collision_free(rb.metrics.mean_collision_free_distance_m),
        );
    }
    let sum = |r: &[TestResult]| r.iter().map(|t| t.metrics.failures).sum::<u64>();
    let mean_cfd = |r: &[TestResult]| {
        let v: Option<Vec<f64>> = r
            .iter()
            .map(|t| t.metrics.mean_collision_free_distance_m)
            .collect();
        v.map(|v| v.iter().sum::<f64>() / v.len().max(1) as f64)
    };
    let _ = writeln!(
        s,
        "| Summation | | {} | {} | | |",
        sum(results[0]),
        sum(results[1])
    );
    let _ = writeln!(
        s,
        "| Mean | | {:.1} | {:.1} | {} | {} |",
        sum(results[0]) as f64 / results[0].len().max(1) as f64,
        sum(results[1]) as f64 / results[1].len().max(1) as f64,
        collision_free(mean_cfd(results[0])),
        collision_free(mean_cfd(results[1])),
    );
    // Distance flown per UAV over all tests / failures over all tests: defined
    // (bounded) even when a test has no failure and the Mean row cannot be.
    let pooled = |r: &[TestResult]| {
        let total = sum(r);
        (total > 0)
            .then(|| r.iter().map(|t| t.metrics.distance_per_uav_m).sum::<f64>() / total as f64)
    };
    let _ = writeln!(
        s,
        "| Pooled | | | | {} | {} |",
        collision_free(pooled(results[0])),
        collision_free(pooled(results[1])),
    );
    let _ = writeln!(
        s,
        "\n| Policy | UAV–UAV failures | Static | Dynamic | Min separation (m) | Path overhead (%) | Effort (rad²/s) | Track / Path / DMPC / Reactive (%) | Fallbacks |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for (name, r) in names.iter().zip(results) {
        let n = r.len().max(1) as f64;
        let total = |f: fn(&RunMetrics) -> u64| r.iter().map(|t| f(&t.metrics)).sum::<u64>();
        let mean = |f: fn(&RunMetrics) -> f64| r.iter().map(|t| f(&t.metrics)).sum::<f64>() / n;
        let share: Vec<String> = Layer::ALL[..4]
            .iter()
            .map(|l| {
                format!(
                    "{:.1}",
                    100.0
                        * r.iter()
                            .map(|t| t.metrics.layer_share[l.code() as usize])
                            .sum::<f64>()
                        / n
                )
            })
            .collect();
        let _ = writeln!(
            s,
            "| {name} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {} | {} |",
            total(|m| m.uav_uav_failures),
            total(|m| m.static_failures),
            total(|m| m.dynamic_failures),
            r.iter()
                .map(|t| t.metrics.min_separation_m)
                .fold(f64::INFINITY, f64::min),
            100.0 * mean(|m| m.path_length_overhead),
            mean(|m| m.control_effort_rad2_s),
            share.join(" / "),
            r.iter().map(|t| t.stats.fallbacks).sum::<u64>(),
        );
    }
    s
}
