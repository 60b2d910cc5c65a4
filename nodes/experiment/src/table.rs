//! Tables of results shaped like the paper's Tables 3 and 4 (failures and mean
//! collision-free distance per test, summation, mean), with the extra metrics,
//! as GitHub-flavoured Markdown so they paste into the README unchanged.

use std::fmt::Write;

use hcas_core::avoidability::Avoidability;
use hcas_core::metrics::{per_thousand, FailureEvent, RunMetrics};
use hcas_core::{Layer, ObjectKind};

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

/// The oracle's count over `metrics`: "3 / 1" avoidable / unavoidable (", 1 undecided"
/// when the search ran out of budget on some), "—" where a failure was not judged.
fn avoidability<'a>(metrics: impl IntoIterator<Item = &'a RunMetrics>) -> String {
    let (mut avoidable, mut unavoidable, mut undecided, mut unjudged) = (0, 0, 0, false);
    for m in metrics {
        unjudged |= m.avoidability.len() < m.failure_events.len();
        avoidable += m.avoidable_failures();
        unavoidable += m.unavoidable_failures();
        undecided +=
            m.avoidability.len() as u64 - m.avoidable_failures() - m.unavoidable_failures();
    }
    match (unjudged, undecided) {
        (true, _) => "—".to_string(),
        (false, 0) => format!("{avoidable} / {unavoidable}"),
        (false, u) => format!("{avoidable} / {unavoidable}, {u} undecided"),
    }
}

/// Layer switches and one-step switches of `results` per 1,000 UAV-steps, pooled
/// (all tests' switches over all their UAV-steps): "12.5 / 3.1".
fn switches(results: &[TestResult]) -> String {
    let steps: u64 = results.iter().map(|r| r.metrics.uav_steps()).sum();
    let pooled = |count: fn(&RunMetrics) -> u64| {
        per_thousand(results.iter().map(|r| count(&r.metrics)).sum(), steps)
    };
    format!(
        "{:.1} / {:.1}",
        pooled(|m| m.layer_switches),
        pooled(|m| m.one_step_switches)
    )
}

/// The experiment table, one row per test, then Summation and Mean rows, then the
/// distribution of failures per test.
pub fn experiment_table(results: &[TestResult]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| Test | Seed | Failures | Mean collision-free distance (m) | UAV–UAV | Static | Dynamic | Min separation (m) | Min UAV–UAV (m) | Cross-track (m) | Path overhead (%) | Effort (rad²/s) | Track / Path / DMPC / Reactive (%) | Switches / one-step per 1,000 UAV-steps | Avoidable / unavoidable |"
    );
    let _ = writeln!(
        s,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for r in results {
        let m = &r.metrics;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {} | {} |",
            r.test,
            r.seed,
            m.failures,
            collision_free(m.mean_collision_free_distance_m),
            m.uav_uav_failures,
            m.static_failures,
            m.dynamic_failures,
            m.min_separation_m,
            m.min_uav_separation_m,
            m.mean_cross_track_m,
            100.0 * m.path_length_overhead,
            m.control_effort_rad2_s,
            layer_share(m),
            switches(std::slice::from_ref(r)),
            avoidability([m]),
        );
    }
    let n = results.len().max(1) as f64;
    let sum = |f: fn(&RunMetrics) -> u64| results.iter().map(|r| f(&r.metrics)).sum::<u64>();
    let mean = |f: fn(&RunMetrics) -> f64| results.iter().map(|r| f(&r.metrics)).sum::<f64>() / n;
    let _ = writeln!(
        s,
        "| Summation | | {} | | {} | {} | {} | | | | | | | | {} |",
        sum(|m| m.failures),
        sum(|m| m.uav_uav_failures),
        sum(|m| m.static_failures),
        sum(|m| m.dynamic_failures),
        avoidability(results.iter().map(|r| &r.metrics)),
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
        "| Mean | | {:.1} | {} | {:.1} | {:.1} | {:.1} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | | {} | |",
        sum(|m| m.failures) as f64 / n,
        collision_free(mean_cfd),
        sum(|m| m.uav_uav_failures) as f64 / n,
        sum(|m| m.static_failures) as f64 / n,
        sum(|m| m.dynamic_failures) as f64 / n,
        smallest(results, |m| m.min_separation_m),
        smallest(results, |m| m.min_uav_separation_m),
        mean(|m| m.mean_cross_track_m),
        100.0 * mean(|m| m.path_length_overhead),
        mean(|m| m.control_effort_rad2_s),
        switches(results),
    );
    let mut failures: Vec<u64> = results.iter().map(|r| r.metrics.failures).collect();
    let distance: f64 = results.iter().map(|r| r.metrics.distance_per_uav_m).sum();
    let total: u64 = failures.iter().sum();
    let _ = writeln!(
        s,
        "\nFailures per test over {} tests: min {}, median {}, max {}. Pooled: {}. (The minimum separations in the Mean row are the minima over tests.)",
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

/// The smallest of a metric over the tests.
fn smallest(results: &[TestResult], f: fn(&RunMetrics) -> f64) -> f64 {
    results
        .iter()
        .map(|r| f(&r.metrics))
        .fold(f64::INFINITY, f64::min)
}

/// "UAV 3", "static 101", "dynamic 203".
fn object(e: &FailureEvent) -> String {
    let kind = match e.object_kind {
        ObjectKind::Uav => "UAV",
        ObjectKind::Static => "static",
        ObjectKind::Dynamic => "dynamic",
    };
    format!("{kind} {}", e.object_id)
}

/// The columns of one failure after its test and seed.
fn failure_row(e: &FailureEvent, verdict: Option<&Avoidability>) -> String {
    format!(
        "{} | {} | {} | {:.2} | ({:.1}, {:.1}) | {} | {}",
        e.step,
        e.uav_id,
        object(e),
        e.distance_m,
        e.position.x,
        e.position.y,
        e.layer.name(),
        verdict.map_or_else(|| "—".to_string(), Avoidability::describe),
    )
}

const FAILURE_COLUMNS: &str =
    "Step | UAV | Object | Distance (m) | UAV position (m) | Layer in command | Avoidability";

/// Each failure of `m` with its verdict (none where the run was not judged).
fn failures_with_verdicts(
    m: &RunMetrics,
) -> impl Iterator<Item = (&FailureEvent, Option<&Avoidability>)> {
    m.failure_events
        .iter()
        .enumerate()
        .map(|(i, e)| (e, m.avoidability.get(i)))
}

/// Every failure of a run, one row each (step, UAV, object, distance at entry, position,
/// the layer that commanded the UAV into it, the oracle's verdict); "No failure."
/// without any.
pub fn run_failures(m: &RunMetrics) -> String {
    if m.failure_events.is_empty() {
        return "No failure.\n".to_string();
    }
    let mut s = format!("| {FAILURE_COLUMNS} |\n|---|---|---|---|---|---|---|\n");
    for (e, v) in failures_with_verdicts(m) {
        let _ = writeln!(s, "| {} |", failure_row(e, v));
    }
    s
}

/// Every failure of an experiment, as [`run_failures`] with each test and seed.
pub fn experiment_failures(results: &[TestResult]) -> String {
    let events = results
        .iter()
        .flat_map(|r| failures_with_verdicts(&r.metrics).map(move |(e, v)| (r, e, v)));
    let mut s =
        format!("| Test | Seed | {FAILURE_COLUMNS} |\n|---|---|---|---|---|---|---|---|---|\n");
    let mut any = false;
    for (r, e, v) in events {
        any = true;
        let _ = writeln!(s, "| {} | {} | {} |", r.test, r.seed, failure_row(e, v));
    }
    if any {
        s
    } else {
        "No failure.\n".to_string()
    }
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
        ("  avoidable / unavoidable (oracle)", avoidability([m])),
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
        (
            "Layer switches / one-step switches per 1,000 UAV-steps",
            format!(
                "{:.1} / {:.1}",
                per_thousand(m.layer_switches, m.uav_steps()),
                per_thousand(m.one_step_switches, m.uav_steps())
            ),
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
        "\n| Policy | UAV–UAV failures | Static | Dynamic | Min separation (m) | Path overhead (%) | Effort (rad²/s) | Track / Path / DMPC / Reactive (%) | Switches / one-step per 1,000 UAV-steps | Fallbacks | Avoidable / unavoidable |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|");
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
            "| {name} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {} | {} | {} | {} |",
            total(|m| m.uav_uav_failures),
            total(|m| m.static_failures),
            total(|m| m.dynamic_failures),
            r.iter()
                .map(|t| t.metrics.min_separation_m)
                .fold(f64::INFINITY, f64::min),
            100.0 * mean(|m| m.path_length_overhead),
            mean(|m| m.control_effort_rad2_s),
            share.join(" / "),
            switches(r),
            r.iter().map(|t| t.stats.fallbacks).sum::<u64>(),
            avoidability(r.iter().map(|t| &t.metrics)),
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use hcas_core::metrics::FailureEvent;
    use nalgebra::Point2;

    use super::*;
    use crate::run::LayerStats;

    fn metrics(events: Vec<FailureEvent>) -> RunMetrics {
        RunMetrics {
            steps: 100,
            uavs: 2,
            failures: events.len() as u64,
            uav_uav_failures: 0,
            static_failures: events.len() as u64,
            dynamic_failures: 0,
            distance_per_uav_m: 190.0,
            mean_collision_free_distance_m: None,
            min_separation_m: 12.5,
            min_uav_separation_m: 80.25,
            mean_cross_track_m: 0.0,
            path_length_overhead: 0.0,
            control_effort_rad2_s: 0.0,
            layer_share: [1.0, 0.0, 0.0, 0.0, 0.0],
            layer_switches: 10,
            one_step_switches: 3,
            failure_events: events,
            avoidability: Vec::new(),
        }
    }

    fn test(n: usize, seed: u64, m: RunMetrics) -> TestResult {
        TestResult {
            test: n,
            seed,
            metrics: m,
            stats: LayerStats::default(),
        }
    }

    #[test]
    fn the_run_table_gives_layer_switches_per_thousand_uav_steps() {
        // 10 and 3 switches over 100 steps of 2 UAVs: 50.0 and 15.0 per 1,000.
        let t = run_table(&metrics(Vec::new()));
        assert!(
            t.contains("| Layer switches / one-step switches per 1,000 UAV-steps | 50.0 / 15.0 |"),
            "{t}"
        );
    }

    #[test]
    fn every_failure_is_listed_with_its_test_object_and_layer() {
        let event = FailureEvent {
            step: 917,
            uav_id: 2,
            object_id: 104,
            object_kind: ObjectKind::Static,
            position: Point2::new(12.34, -5.06),
            distance_m: 29.127,
            layer: Layer::Reactive,
        };
        assert_eq!(run_failures(&metrics(vec![])), "No failure.\n");
        let one = run_failures(&metrics(vec![event]));
        assert_eq!(
            one.lines().nth(2),
            Some("| 917 | 2 | static 104 | 29.13 | (12.3, -5.1) | reactive | — |"),
            "{one}"
        );
        let results = [
            test(1, 1, metrics(vec![])),
            test(2, 7, metrics(vec![event])),
        ];
        let all = experiment_failures(&results);
        assert_eq!(all.lines().count(), 3, "{all}");
        assert!(
            all.ends_with(
                "| 2 | 7 | 917 | 2 | static 104 | 29.13 | (12.3, -5.1) | reactive | — |\n"
            ),
            "{all}"
        );
        // The experiment table's minimum UAV–UAV separation, per test and over tests.
        let table = experiment_table(&results);
        assert!(table.contains("| 12.50 | 80.25 |"), "{table}");
    }

    #[test]
    fn failures_carry_the_oracles_verdict_and_its_counts() {
        let event = |step| FailureEvent {
            step,
            uav_id: 1,
            object_id: 7,
            object_kind: ObjectKind::Dynamic,
            position: Point2::new(0.0, 0.0),
            distance_m: 29.5,
            layer: Layer::Dmpc,
        };
        let mut m = metrics(vec![event(40), event(90)]);
        m.avoidability = vec![
            Avoidability::NoEscape { start_step: 20 },
            Avoidability::NotPerceived,
        ];
        let listed = run_failures(&m);
        assert!(
            listed.contains("| dmpc | unavoidable: no escape from step 20 |"),
            "{listed}"
        );
        assert!(
            listed.contains("| unavoidable: not perceived |"),
            "{listed}"
        );
        let table = run_table(&m);
        assert!(
            table.contains("|   avoidable / unavoidable (oracle) | 0 / 2 |"),
            "{table}"
        );
        // A run whose failures were not judged counts as "—".
        let unjudged = metrics(vec![event(40)]);
        let results = [test(1, 1, m), test(2, 2, unjudged)];
        let all = experiment_table(&results);
        assert!(all.lines().nth(2).unwrap().ends_with("| 0 / 2 |"), "{all}");
        assert!(all.lines().nth(3).unwrap().ends_with("| — |"), "{all}");
    }
}
