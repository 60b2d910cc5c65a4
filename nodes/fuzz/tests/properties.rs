//! Every fuzz target of `hcas_fuzz` as a property test: 10⁴ cases each from a fixed
//! seed in release builds (`cargo test --release -p hcas_fuzz`), 10³ in debug builds
//! (10⁴ took about 20 minutes there on two cores), with the allocation bound and the
//! panic check of the fuzz command (`hcas-fuzz`, which runs the same targets with as
//! many cases as asked). A failure names the minimal failing input proptest shrank
//! it to.

use std::time::Duration;

use hcas_fuzz::{run, run_jobs, shard_seed, target, CountingAlloc, TARGETS};

#[global_allocator]
static ALLOC: CountingAlloc = CountingAlloc;

const CASES: u32 = if cfg!(debug_assertions) {
    1_000
} else {
    10_000
};
const SEED: u64 = 1;
/// Debug builds are slower: a case past this is a hang.
const CASE_LIMIT: Duration = Duration::from_secs(120);

fn check(name: &str) {
    let t = target(name).expect("a target of that name");
    let report = run(t, CASES, SEED, CASE_LIMIT);
    assert_eq!(report.cases, u64::from(CASES), "{report:?}");
    assert!(report.peak_case_bytes.is_some(), "allocation not counted");
    report.assert_ok();
}

#[test]
fn a_run_split_over_threads_runs_every_case() {
    let t = target("arbiter").expect("the arbiter target");
    let jobs = std::num::NonZeroUsize::new(3).expect("3 > 0");
    let split = run_jobs(t, 301, SEED, CASE_LIMIT, jobs);
    split.assert_ok();
    assert_eq!(split.cases, 301);
    assert_eq!(shard_seed(SEED, 0), SEED, "one job is the plain run");
    let one = run_jobs(t, 50, SEED, CASE_LIMIT, std::num::NonZeroUsize::MIN);
    assert_eq!(one.cases, 50);
}

#[test]
fn every_target_has_a_test_here() {
    let tested = [
        "cdr",
        "msg_parser",
        "params",
        "scenario",
        "bag",
        "geometry",
        "plos",
        "conflict_detector",
        "path_planner",
        "dmpc_controller",
        "reactive_guard",
        "arbiter",
        "sensing_sim",
    ];
    let names: Vec<&str> = TARGETS.iter().map(|t| t.name).collect();
    assert_eq!(names, tested);
}

#[test]
fn cdr() {
    check("cdr");
}

#[test]
fn msg_parser() {
    check("msg_parser");
}

#[test]
fn params() {
    check("params");
}

#[test]
fn scenario() {
    check("scenario");
}

#[test]
fn bag() {
    check("bag");
}

#[test]
fn geometry() {
    check("geometry");
}

#[test]
fn plos() {
    check("plos");
}

#[test]
fn conflict_detector() {
    check("conflict_detector");
}

#[test]
fn path_planner() {
    check("path_planner");
}

#[test]
fn dmpc_controller() {
    check("dmpc_controller");
}

#[test]
fn reactive_guard() {
    check("reactive_guard");
}

#[test]
fn arbiter() {
    check("arbiter");
}

#[test]
fn sensing_sim() {
    check("sensing_sim");
}
