//! Bad parameter and scenario files make `hcas` exit non-zero with an error that
//! names the file, the key and what was expected.

use std::path::PathBuf;
use std::process::Command;

fn repo(rel: &str) -> PathBuf {
    PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../..")).join(rel)
}

/// Writes `text` to a temporary file named `name` and returns its path.
fn temp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hcas-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// Runs `hcas simulate --steps 10` with extra args; returns (success, stderr).
fn simulate(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hcas"))
        .args(["simulate", "--steps", "10"])
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn paper_params() -> String {
    std::fs::read_to_string(repo("params/paper.yaml")).unwrap()
}

fn paper_scenario() -> String {
    std::fs::read_to_string(repo("params/scenarios/paper.yaml")).unwrap()
}

fn assert_fails(args: &[&str], needles: &[&str]) {
    let (ok, err) = simulate(args);
    assert!(!ok, "expected failure for {args:?}");
    for n in needles {
        assert!(err.contains(n), "stderr for {args:?} lacks {n:?}:\n{err}");
    }
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn good_inputs_run() {
    let (ok, err) = simulate(&[]);
    assert!(ok, "{err}");
}

#[test]
fn params_missing_key() {
    let p = temp(
        "missing.yaml",
        &paper_params().replace("      radius_safe_m: 30.0", ""),
    );
    assert_fails(
        &["--params", p.to_str().unwrap()],
        &[
            "missing.yaml",
            "regions.radius_safe_m",
            "missing",
            "a double > 0",
        ],
    );
}

#[test]
fn params_wrong_type() {
    let p = temp(
        "type.yaml",
        &paper_params().replace("speed_m_s: 19.0", "speed_m_s: fast"),
    );
    assert_fails(
        &["--params", p.to_str().unwrap()],
        &[
            "type.yaml",
            "uav.speed_m_s",
            "string 'fast'",
            "expected a double in [1, 1000]",
        ],
    );
}

#[test]
fn params_negative_speed() {
    let p = temp(
        "negative.yaml",
        &paper_params().replace("speed_m_s: 19.0", "speed_m_s: -19.0"),
    );
    assert_fails(
        &["--params", p.to_str().unwrap()],
        &[
            "negative.yaml",
            "uav.speed_m_s",
            "-19",
            "in [1, 1000] [m/s]",
        ],
    );
}

#[test]
fn params_radii_out_of_order() {
    let p = temp(
        "order.yaml",
        &paper_params().replace("radius_inner_m: 55.0", "radius_inner_m: 25.0"),
    );
    assert_fails(
        &["--params", p.to_str().unwrap()],
        &[
            "order.yaml",
            "regions.radius_inner_m",
            "radius_safe_m < radius_inner_m",
        ],
    );
}

#[test]
fn params_unknown_key_and_bad_override() {
    let p = temp(
        "typo.yaml",
        &paper_params().replace(
            "      lookahead_m:",
            "      look_ahead_m: 38.0\n      lookahead_m:",
        ),
    );
    assert_fails(
        &["--params", p.to_str().unwrap()],
        &["typo.yaml", "plos.look_ahead_m", "not a parameter"],
    );
    assert_fails(&["-p", "uav.speed_m_s=3"], &["NAME:=VALUE"]);
    assert_fails(
        &["-p", "uav.speed_m_s:=true"],
        &["uav.speed_m_s", "bool true", "a double"],
    );
}

#[test]
fn scenario_missing_key() {
    let s = temp("nosteps.yaml", &paper_scenario().replace("steps: 5000", ""));
    assert_fails(
        &["--scenario", s.to_str().unwrap()],
        &["nosteps.yaml", "missing field `steps`"],
    );
}

#[test]
fn scenario_wrong_type_and_negative_speed() {
    let s = temp(
        "type-s.yaml",
        &paper_scenario().replace("seed: 1", "seed: one"),
    );
    assert_fails(
        &["--scenario", s.to_str().unwrap()],
        &["type-s.yaml", "seed", "invalid type"],
    );
    let s = temp(
        "neg-s.yaml",
        &paper_scenario().replace("speed_m_s: 8,", "speed_m_s: -8,"),
    );
    assert_fails(
        &["--scenario", s.to_str().unwrap()],
        &[
            "neg-s.yaml",
            "dynamic_obstacles[3].motion.random_walk.speed_m_s",
            "≥ 0",
        ],
    );
}

#[test]
fn missing_files_are_named() {
    assert_fails(
        &["--scenario", "/nonexistent/s.yaml"],
        &["/nonexistent/s.yaml", "cannot read"],
    );
    assert_fails(
        &["--params", "/nonexistent/p.yaml"],
        &["/nonexistent/p.yaml", "cannot read"],
    );
}

/// Runs `hcas ARGS…`; returns (success, stderr).
fn hcas(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hcas"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn zero_steps_zero_tests_seed_overflow_and_oversized_launches_are_named_errors() {
    let big = repo("params/scenarios/scale-1000.yaml");
    let big = big.to_str().unwrap();
    for (args, needle) in [
        (&["simulate", "--steps", "0"][..], "--steps <STEPS>"),
        (&["experiment", "--tests", "0"][..], "--tests <TESTS>"),
        (&["compare", "--tests", "0"][..], "--tests <TESTS>"),
        (&["compare", "--steps", "0"][..], "--steps <STEPS>"),
        (
            &["launch", "--steps", "0", "--no-bag"][..],
            "--steps <STEPS>",
        ),
        (
            &["launch", "--scenario", big, "--no-bag"][..],
            "`hcas launch` starts at most 100 over DDS",
        ),
        (
            &["launch", "--uavs", "2,9", "--network", "--no-bag"][..],
            "paper.yaml has no UAV 9 (its UAVs: [1, 2, 3, 4, 5])",
        ),
        (&["launch", "--no-simulator", "--no-bag"][..], "--network"),
        (
            &[
                "launch",
                "--no-bag",
                "--steps",
                "1",
                "-p",
                "comm.range_m:=500.0",
            ][..],
            "comm.range_m 500: below the layers' 748.7 m, a range that a DDS launch does not model",
        ),
    ] {
        let (ok, err) = hcas(args);
        assert!(!ok, "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
    // The scenario's seed is the first: the last of two tests from u64::MAX wraps.
    let s = temp(
        "seed_max.yaml",
        &paper_scenario().replace("seed: 1\n", "seed: 18446744073709551615\n"),
    );
    let (ok, err) = hcas(&[
        "experiment",
        "--tests",
        "2",
        "--steps",
        "1",
        "--scenario",
        s.to_str().unwrap(),
    ]);
    assert!(!ok);
    assert!(err.contains("overflow the 64-bit seed"), "{err}");
}

#[test]
fn parameters_beyond_their_physical_bounds_are_named_errors() {
    // Each used to abort (an allocation of hundreds of GB) or hang.
    for (key, value, expected) in [
        (
            "plos.prediction_horizon_s",
            "1e9",
            "a double in (0, 600] [s]",
        ),
        (
            "reactive_guard.lookahead_s",
            "1e9",
            "a double in (0, 600] [s]",
        ),
        ("period_s", "1e-9", "a double in [0.001, 10] [s]"),
        ("uav.speed_m_s", "1e-9", "a double in [1, 1000] [m/s]"),
        (
            "path_planner.sample_step_m",
            "1e-6",
            "a double in [0.01, 100] [m]",
        ),
        (
            "conflict_detector.path_check_length_m",
            "1e12",
            "a double in (0, 100000] [m]",
        ),
        // Durations: a larger value panicked converting to a Duration.
        ("stepping.timeout_s", "1e300", "a double in (0, 3600] [s]"),
        // The oracle's window and the link's delay size a ring of frames, a queue of
        // intents.
        ("oracle.lookback_s", "1e9", "a double in (0, 600] [s]"),
        ("oracle.hold_s", "-1", "a double in [0, 600] [s]"),
        ("comm.delay_s", "1e9", "a double in [0, 60] [s]"),
        ("comm.loss_probability", "1.5", "a probability in [0, 1]"),
        ("stepping.deadline_s", "1e300", "a double in (0, 3600] [s]"),
        // Commands beyond what a node accepts (the DDS run stalled).
        (
            "uav.max_heading_rate_rad_s",
            "1e9",
            "a double in (0, 100] [rad/s]",
        ),
        // A roll-out of τ_w/T steps: an allocation of 10¹⁰ states.
        (
            "conflict_detector.warning_time_s",
            "1e9",
            "a double in (0, 600] [s]",
        ),
        // Samples checked ahead: a walk of 10¹² m.
        (
            "path_planner.check_length_m",
            "1e12",
            "a double in (0, 100000] [m]",
        ),
        // Step counts from a time: 10³⁰³ steps.
        (
            "path_planner.retry_interval_s",
            "1e300",
            "a double in (0, 600] [s]",
        ),
        (
            "reactive_guard.hold_step_s",
            "1e300",
            "a double in (0, 600] [s]",
        ),
    ] {
        let arg = format!("{key}:={value}");
        assert_fails(&["-p", &arg], &[key, expected]);
    }
    let s = temp(
        "attempts.yaml",
        &paper_scenario().replace("max_attempts: 10000", "max_attempts: 4000000000"),
    );
    assert_fails(
        &["--scenario", s.to_str().unwrap()],
        &["placement.max_attempts", "expected 1 to 1000000"],
    );
}

#[test]
fn scenario_values_beyond_their_bounds_are_named_errors() {
    let paper = paper_scenario();
    let mut many = String::from("uavs:\n");
    for id in 100_001..110_097 {
        many.push_str(&format!(
            "  - id: {id}\n    path: {{polygon: {{vertices_m: [[0, 0], [100, 0], [0, 100]]}}}}\n"
        ));
    }
    let cases = [
        (
            "steps.yaml",
            paper.replace("steps: 5000", "steps: 10000000"),
            vec![
                "steps",
                "expected a step count in [1, 1000000], found 10000000",
            ],
        ),
        (
            "uavs.yaml",
            paper.replace("uavs:\n", &many),
            vec!["uavs", "expected 1 to 10000 UAVs, found 10101"],
        ),
        (
            "center.yaml",
            paper.replace("center_m: [164.0, 0.0]", "center_m: [1e300, 0.0]"),
            vec!["static_obstacles[0].center_m", "within ±1e7 m"],
        ),
        (
            "radius.yaml",
            paper.replace("radius_m: 15}      #", "radius_m: 1e300}      #"),
            vec!["static_obstacles[0].radius_m", "≤ 1e7 [m]"],
        ),
        (
            "velocity.yaml",
            paper.replace("velocity_m_s: [6.0, -4.0]", "velocity_m_s: [6.0e9, -4.0]"),
            vec![
                "dynamic_obstacles[0].motion.constant_velocity.velocity_m_s",
                "≤ 1e3",
            ],
        ),
        (
            "walk.yaml",
            paper.replace("speed_m_s: 8,", "speed_m_s: 1e9,"),
            vec!["dynamic_obstacles[3].motion.random_walk.speed_m_s", "≤ 1e3"],
        ),
        (
            "noise.yaml",
            paper.replacen(
                "heading_noise_rad_per_sqrt_s: 0.5",
                "heading_noise_rad_per_sqrt_s: 1e9",
                1,
            ),
            vec![
                "dynamic_obstacles[3].motion.random_walk.heading_noise_rad_per_sqrt_s",
                "≤ 1e2",
            ],
        ),
        // 1.6·10⁷ samples of 1.9 m: hundreds of MB, and a path no node accepts.
        (
            "long_path.yaml",
            paper.replace(
                "vertices_m: [[-220.0, 0.0], [275.0, -285.8], [275.0, 285.8]]",
                "vertices_m: [[-5e6, 0.0], [5e6, -5e6], [5e6, 5e6]]",
            ),
            vec!["uavs[0].path", "more than 100000"],
        ),
    ];
    for (name, text, needles) in cases {
        assert_ne!(text, paper, "{name}: the replacement did not apply");
        let s = temp(name, &text);
        let mut all = vec![name];
        all.extend(needles);
        assert_fails(&["--scenario", s.to_str().unwrap()], &all);
    }
}

#[test]
fn counts_beyond_their_bounds_are_named_errors() {
    let out = std::env::temp_dir().join(format!("hcas-cli-plot-{}.svg", std::process::id()));
    for (args, needle) in [
        (
            &["simulate", "--steps", "1000001"][..],
            "1000001 is not in 1..=1000000",
        ),
        (
            &["compare", "--steps", "1000001"][..],
            "1000001 is not in 1..=1000000",
        ),
        (
            &["plot", "--steps", "1000001", "--out", out.to_str().unwrap()][..],
            "1000001 is not in 0..=1000000",
        ),
        // steps × tests overflowed (the progress bar's length).
        (
            &[
                "experiment",
                "--tests",
                "18446744073709551615",
                "--steps",
                "1",
            ][..],
            "18446744073709551615 tests: an experiment runs at most 100000",
        ),
        (
            &["compare", "--tests", "100001", "--steps", "1"][..],
            "100001 tests: an experiment runs at most 100000",
        ),
    ] {
        let (ok, err) = hcas(args);
        assert!(!ok, "{args:?} succeeded");
        assert!(err.contains(needle), "{args:?}: {err}");
        assert!(!err.contains("panicked"), "{err}");
    }
}

#[test]
fn a_plot_file_of_another_format_is_refused_before_the_run() {
    let dir = std::env::temp_dir();
    let jpg = dir.join(format!("hcas-cli-plot-{}.jpg", std::process::id()));
    let jpg = jpg.to_str().unwrap();
    let sample = repo("bags/paper-sample.mcap");
    for args in [
        &["simulate", "--no-bag", "--plot", jpg][..],
        &["plot", "--out", jpg][..],
        &["report", sample.to_str().unwrap(), "--plot", jpg][..],
    ] {
        let (ok, err) = hcas(args);
        assert!(!ok, "{args:?} succeeded");
        assert!(
            err.contains(&format!(
                "plot file {jpg}: expected a name ending in .svg or .png"
            )),
            "{args:?}: {err}"
        );
        assert!(!std::path::Path::new(jpg).exists(), "{jpg} written");
    }
}

#[test]
fn output_into_a_closed_pipe_ends_by_sigpipe_without_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    // `hcas bag info B | head -1`: the reader has gone before hcas writes.
    let mut child = Command::new(env!("CARGO_BIN_EXE_hcas"))
        .args(["bag", "info"])
        .arg(repo("bags/paper-sample.mcap"))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run hcas");
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(
        out.status.signal(),
        Some(libc::SIGPIPE),
        "{:?}: {err}",
        out.status
    );
}
