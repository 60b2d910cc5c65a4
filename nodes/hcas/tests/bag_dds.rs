//! `hcas launch` recording, stopped hard and soft: a launcher killed with
//! SIGKILL leaves a bag that `Bag::recover` reads up to its last second, and its
//! nodes stop by themselves (they get SIGINT when it dies); one stopped
//! with SIGINT leaves a complete bag. These open DDS participants, so they are
//! ignored by default and run inside the private network namespace:
//!
//! ```sh
//! bash tests/netns.sh cargo test -p hcas --test bag_dds -- --include-ignored --test-threads=1
//! ```

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use hcas_bag::Bag;
use hcas_msgs::msg::UavState;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hcas-bag-kill-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Starts `hcas launch` (a long run) and waits for its "recording to" line.
fn launch(dir: &Path, domain: u16) -> (Child, PathBuf) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hcas"))
        .args(["launch", "--steps", "3000", "--bag-dir"])
        .arg(dir.join("bags"))
        .arg("--work-dir")
        .arg(dir.join("work"))
        .env("ROS_DOMAIN_ID", domain.to_string())
        .env("RUST_LOG", "warn")
        .stdout(Stdio::piped())
        .stderr(std::fs::File::create(dir.join("stderr.txt")).unwrap())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
    let path = loop {
        let l = lines
            .next()
            .expect("launch ended before recording")
            .unwrap();
        if let Some(p) = l.strip_prefix("recording to ") {
            break PathBuf::from(p.trim());
        }
    };
    // Keep draining stdout so the launcher never blocks on it.
    std::thread::spawn(move || for _ in lines {});
    (child, path)
}

/// The fields of `/proc/<pid>/stat` after `pid (comm)`: state, ppid, … (`None`: no
/// such process).
fn stat_fields(pid: i32) -> Option<Vec<String>> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let rest = stat.rsplit(')').next()?;
    Some(rest.split_whitespace().map(str::to_string).collect())
}

/// The launcher's children (the nodes), from /proc.
fn children(pid: u32) -> Vec<i32> {
    std::fs::read_dir("/proc")
        .unwrap()
        .flatten()
        .filter_map(|e| e.file_name().to_string_lossy().parse::<i32>().ok())
        .filter(|&p| {
            stat_fields(p).and_then(|f| f.get(1).and_then(|s| s.parse::<u32>().ok())) == Some(pid)
        })
        .collect()
}

/// Kills a launcher and its nodes when a test ends early (a failed assertion).
struct Guard(u32);

impl Drop for Guard {
    fn drop(&mut self) {
        let nodes = children(self.0);
        kill(self.0 as i32, libc::SIGKILL);
        for p in nodes {
            kill(p, libc::SIGKILL);
        }
    }
}

/// Whether process `pid` exists and is not a zombie.
fn running(pid: i32) -> bool {
    stat_fields(pid).is_some_and(|f| f.first().is_some_and(|state| state != "Z"))
}

fn kill(pid: i32, sig: i32) {
    // SAFETY: kill(2) on a process this test started.
    unsafe {
        libc::kill(pid, sig);
    }
}

fn wall_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64
}

/// Waits until the bag holds 30 flushed steps of `/uav1/state` (the run is under way).
fn wait_for_data(path: &Path) {
    let t = Instant::now();
    loop {
        let n = Bag::recover(path)
            .ok()
            .and_then(|b| b.decode::<UavState>("/uav1/state").ok())
            .map_or(0, |s| s.len());
        if n >= 30 {
            return;
        }
        if t.elapsed() > Duration::from_secs(180) {
            let log = std::fs::read_to_string(
                path.parent().unwrap().parent().unwrap().join("stderr.txt"),
            )
            .unwrap_or_default();
            let tail: Vec<&str> = log.lines().rev().take(30).collect();
            panic!("{n} steps in {path:?} after 180 s; launcher stderr (last lines, newest first):\n{}", tail.join("\n"));
        }
        std::thread::sleep(Duration::from_millis(500));
    }
}

#[test]
#[ignore = "opens DDS participants: run inside tests/netns.sh"]
fn a_recorder_killed_with_sigkill_leaves_all_but_its_last_second() {
    let dir = tmp("sigkill");
    let (mut child, path) = launch(&dir, 81);
    let _guard = Guard(child.id());
    wait_for_data(&path);
    let nodes = children(child.id());
    assert_eq!(nodes.len(), 26, "5 UAVs × 5 nodes + sensing_sim: {nodes:?}");
    let killed_at = wall_ns();
    kill(child.id() as i32, libc::SIGKILL);
    let _ = child.wait();
    // The nodes get SIGINT when their launcher dies and stop by themselves.
    let t = Instant::now();
    let mut alive = nodes.clone();
    while !alive.is_empty() && t.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(200));
        alive.retain(|&p| running(p));
    }
    for &p in &nodes {
        kill(p, libc::SIGKILL);
    }
    assert!(
        alive.is_empty(),
        "{} of 26 nodes still ran 30 s after their launcher was killed: {alive:?}",
        alive.len()
    );
    assert!(
        Bag::open(&path).is_err(),
        "a killed recording has no summary"
    );
    let bag = Bag::recover(&path).unwrap_or_else(|e| panic!("{e}"));
    let r = bag.recovery().unwrap();
    assert!(!r.finished && r.chunks > 0, "{r:?}");
    let states = bag.decode::<UavState>("/uav1/state").unwrap();
    let last = states.last().unwrap();
    // Messages kept arriving until the kill: all but the last second (plus margin for
    // the 250 ms flush timer and this test's own timing) are in the file.
    let lost_s = (killed_at.saturating_sub(last.log_time_ns)) as f64 * 1e-9;
    assert!(
        lost_s < 1.5,
        "the recovered bag ends {lost_s:.2} s before the kill"
    );
    let steps: Vec<u64> = states.iter().map(|s| s.msg.step).collect();
    assert_eq!(steps[0], 0);
    assert!(*steps.last().unwrap() > 10, "{steps:?}");
    let report = hcas_bag::report(&bag).unwrap_or_else(|e| panic!("{e}"));
    assert!(!report.complete);
    assert!(report.frames >= 10);
}

#[test]
#[ignore = "opens DDS participants: run inside tests/netns.sh"]
fn a_recorder_stopped_with_sigint_leaves_a_complete_bag() {
    let dir = tmp("sigint");
    let (mut child, path) = launch(&dir, 82);
    let guard = Guard(child.id());
    wait_for_data(&path);
    let nodes = children(child.id());
    kill(child.id() as i32, libc::SIGINT);
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            t.elapsed() < Duration::from_secs(30),
            "the launcher did not stop on SIGINT"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    drop(guard);
    assert!(!status.success(), "an interrupted launch is not a success");
    for p in nodes {
        assert!(
            !Path::new(&format!("/proc/{p}")).exists()
                || std::fs::read_to_string(format!("/proc/{p}/stat"))
                    .is_ok_and(|s| s.contains(") Z ")),
            "node {p} still running after the launcher stopped"
        );
    }
    let bag = Bag::open(&path).unwrap_or_else(|e| panic!("{e}"));
    assert!(bag.recovery().is_none());
    let states = bag.decode::<UavState>("/uav1/state").unwrap();
    assert!(states.len() >= 30, "{}", states.len());
    assert!(bag.run_info().unwrap().is_some());
    // An interrupted run: the report covers the steps it holds, read with recover —
    // every one: the simulator stopped first and the nodes lived until the recorder
    // held every topic up to its last step, so no sample is missing, not even of the
    // step it stopped at.
    let r = hcas_bag::report(&Bag::recover(&path).unwrap()).unwrap_or_else(|e| panic!("{e}"));
    assert!(!r.complete && r.frames >= 30, "{} frames", r.frames);
    assert_eq!(
        r.frames as usize,
        states.len(),
        "every recorded state is a complete frame"
    );
}
