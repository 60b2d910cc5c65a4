//! What each case costs and whether it went wrong: wall time, the peak bytes it
//! allocated, panics, and a watchdog for cases that do not end.
//!
//! Allocation is counted per thread by [`CountingAlloc`], which a binary installs
//! with `#[global_allocator] static A: CountingAlloc = CountingAlloc;` (the fuzz
//! binary and `tests/properties.rs` do); without it the peaks read 0 and the
//! allocation bounds are not checked. Counting per thread keeps the figures of one
//! target apart from those of another running beside it (cargo test's threads).

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::fmt::Debug;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::Target;

/// The exit code of a process ended by the watchdog (a case past its time limit).
pub const HANG_EXIT_CODE: i32 = 3;

thread_local! {
    static CURRENT: Cell<i64> = const { Cell::new(0) };
    static PEAK: Cell<i64> = const { Cell::new(0) };
    static INSTALLED: Cell<bool> = const { Cell::new(false) };
}

/// The system allocator, counting the bytes each thread holds and its peak.
pub struct CountingAlloc;

fn add(bytes: i64) {
    // `try_with`: nothing to count while a thread's locals are being torn down.
    let _ = CURRENT.try_with(|c| {
        let now = c.get() + bytes;
        c.set(now);
        let _ = PEAK.try_with(|p| p.set(p.get().max(now)));
    });
    let _ = INSTALLED.try_with(|i| i.set(true));
}

// SAFETY: every call is forwarded to `System` unchanged; the counters are
// thread-local cells that never allocate.
unsafe impl GlobalAlloc for CountingAlloc {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        add(layout.size() as i64);
        // SAFETY: the caller's contract is `System`'s.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        add(layout.size() as i64);
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        add(-(layout.size() as i64));
        // SAFETY: as above.
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // Counted as a new block before the old one goes: a moving realloc holds both.
        add(new_size as i64);
        add(-(layout.size() as i64));
        // SAFETY: as above.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

/// Whether [`CountingAlloc`] is this thread's allocator (it has counted something).
fn counting() -> bool {
    let _probe = Box::new(0u64);
    INSTALLED.with(Cell::get)
}

/// What one target's run measured.
#[derive(Debug, Clone)]
pub struct Report {
    /// The target.
    pub target: &'static str,
    /// The seed of the run.
    pub seed: u64,
    /// Cases run (those of a failure's shrinking included).
    pub cases: u64,
    /// Wall time of the run, generation and shrinking included.
    pub wall: Duration,
    /// The slowest case.
    pub slowest: Duration,
    /// The most bytes one case allocated at once; `None` without [`CountingAlloc`].
    pub peak_case_bytes: Option<u64>,
    /// The target's bound on that.
    pub max_case_bytes: u64,
    /// Cases that panicked (shrinking included).
    pub panics: u64,
    /// The property's failure, with the minimal failing input proptest found.
    pub failure: Option<String>,
}

impl Report {
    /// What went wrong: a failure (the allocation bound exceeded is one), a panic.
    pub fn problems(&self) -> Vec<String> {
        let mut out = Vec::new();
        if let Some(f) = &self.failure {
            out.push(format!("{}: {f}", self.target));
        }
        if self.panics > 0 && self.failure.is_none() {
            out.push(format!("{}: {} cases panicked", self.target, self.panics));
        }
        out
    }

    /// The report of a run from `seed` split into `shards` (run with `cases[i]` cases
    /// each, from [`crate::shard_seed`]) that took `wall`. `shards` is not empty.
    pub fn merged(seed: u64, shards: &[Report], cases: &[u32], wall: Duration) -> Report {
        let failure = shards.iter().zip(cases).find_map(|(r, n)| {
            r.failure.as_ref().map(|f| {
                format!(
                    "{f} (reproduce with --jobs 1 --seed {} --cases {n})",
                    r.seed
                )
            })
        });
        Report {
            target: shards[0].target,
            seed,
            cases: shards.iter().map(|r| r.cases).sum(),
            wall,
            slowest: shards.iter().map(|r| r.slowest).max().unwrap_or_default(),
            peak_case_bytes: shards.iter().filter_map(|r| r.peak_case_bytes).max(),
            max_case_bytes: shards[0].max_case_bytes,
            panics: shards.iter().map(|r| r.panics).sum(),
            failure,
        }
    }

    /// Panics with every problem of the run (for tests).
    pub fn assert_ok(&self) {
        let problems = self.problems();
        assert!(
            problems.is_empty(),
            "seed {}:\n{}",
            self.seed,
            problems.join("\n")
        );
    }
}

/// `cases` split into `jobs` (≥ 1) shares as even as can be, the larger first.
pub fn split(cases: u32, jobs: usize) -> Vec<u32> {
    let jobs = jobs.max(1) as u32;
    (0..jobs)
        .map(|i| cases / jobs + u32::from(i < cases % jobs))
        .collect()
}

/// The watchdog's view of the case in progress.
struct Watch {
    /// Nanoseconds from `epoch` to the start of the running case, plus 1; 0 when none.
    started: AtomicU64,
    case: AtomicU64,
    done: AtomicBool,
    /// The input of the running case, for the hang report.
    input: Mutex<Option<InputRef>>,
}

/// A pointer to the input of the running case.
struct InputRef(*const (dyn Debug + Sync));

// SAFETY: the pointee is `Sync`; `Guard::case` sets the pointer before the case and
// clears it, under the mutex, before the input can go away, and the watchdog reads
// it only while holding the mutex.
unsafe impl Send for InputRef {}

/// At most this much of an input's `Debug` text is reported.
const MAX_INPUT_TEXT: usize = 4000;

fn describe(input: &dyn Debug) -> String {
    let mut text = format!("{input:?}");
    if text.len() > MAX_INPUT_TEXT {
        let mut cut = MAX_INPUT_TEXT;
        while !text.is_char_boundary(cut) {
            cut -= 1;
        }
        text.truncate(cut);
        text.push_str(" …");
    }
    text
}

/// Measures each case of one target's run and guards it against hangs.
pub struct Guard {
    target: &'static str,
    seed: u64,
    max_case_bytes: u64,
    epoch: Instant,
    watch: Arc<Watch>,
    cases: Cell<u64>,
    slowest: Cell<Duration>,
    peak: Cell<u64>,
    panics: Cell<u64>,
}

impl Guard {
    /// Starts the watchdog: a case running longer than `limit` ends the process.
    pub(crate) fn start(target: &Target, seed: u64, limit: Duration) -> Self {
        let name = target.name;
        let watch = Arc::new(Watch {
            started: AtomicU64::new(0),
            case: AtomicU64::new(0),
            done: AtomicBool::new(false),
            input: Mutex::new(None),
        });
        let epoch = Instant::now();
        let w = Arc::clone(&watch);
        std::thread::spawn(move || {
            let tick = (limit / 20).clamp(Duration::from_millis(1), Duration::from_millis(100));
            while !w.done.load(Ordering::Relaxed) {
                std::thread::sleep(tick);
                let started = w.started.load(Ordering::Relaxed);
                if started == 0 {
                    continue;
                }
                let running = epoch
                    .elapsed()
                    .saturating_sub(Duration::from_nanos(started - 1));
                if running > limit {
                    let input = w.input.lock().unwrap_or_else(|e| e.into_inner());
                    // SAFETY: see `InputRef`; the lock is held until the process exits.
                    let text = input.as_ref().map(|p| describe(unsafe { &*p.0 }));
                    eprintln!(
                        "hang: target {name}, case {} has run {:.1} s (limit {:.1} s); \
                         reproduce with hcas-fuzz --target {name} --jobs 1 --seed {seed} --cases {}\n\
                         input: {}",
                        w.case.load(Ordering::Relaxed),
                        running.as_secs_f64(),
                        limit.as_secs_f64(),
                        w.case.load(Ordering::Relaxed),
                        text.unwrap_or_default(),
                    );
                    std::process::exit(HANG_EXIT_CODE);
                }
            }
        });
        Self {
            target: name,
            seed,
            max_case_bytes: target.max_case_bytes,
            epoch,
            watch,
            cases: Cell::new(0),
            slowest: Cell::new(Duration::ZERO),
            peak: Cell::new(0),
            panics: Cell::new(0),
        }
    }

    /// Runs one case on `input`: timed, its allocation peak taken, a panic or an
    /// allocation over the target's bound turned into an error.
    pub(crate) fn case(
        &self,
        input: &(dyn Debug + Sync),
        check: &mut dyn FnMut() -> Result<(), String>,
    ) -> Result<(), String> {
        let n = self.cases.get() + 1;
        self.cases.set(n);
        self.watch.case.store(n, Ordering::Relaxed);
        let erased: *const (dyn Debug + Sync + '_) = input;
        // SAFETY: only the lifetime is erased; see `InputRef` for why the pointer is
        // never read after the input is gone.
        let erased = unsafe {
            std::mem::transmute::<*const (dyn Debug + Sync + '_), *const (dyn Debug + Sync)>(erased)
        };
        *self.watch.input.lock().unwrap_or_else(|e| e.into_inner()) = Some(InputRef(erased));
        let base = CURRENT.with(Cell::get);
        PEAK.with(|p| p.set(base));
        let t = Instant::now();
        let started = t.duration_since(self.epoch).as_nanos() as u64 + 1;
        self.watch.started.store(started, Ordering::Relaxed);
        let outcome = catch_unwind(AssertUnwindSafe(check));
        self.watch.started.store(0, Ordering::Relaxed);
        *self.watch.input.lock().unwrap_or_else(|e| e.into_inner()) = None;
        let dt = t.elapsed();
        let peak = (PEAK.with(Cell::get) - base).max(0) as u64;
        self.peak.set(self.peak.get().max(peak));
        self.slowest.set(self.slowest.get().max(dt));
        match outcome {
            Ok(Ok(())) if peak > self.max_case_bytes && counting() => Err(format!(
                "allocated {peak} bytes at once, over the bound of {} bytes",
                self.max_case_bytes
            )),
            Ok(result) => result,
            Err(payload) => {
                self.panics.set(self.panics.get() + 1);
                let message = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "(no message)".into());
                Err(format!("panicked: {message}"))
            }
        }
    }

    /// Stops the watchdog and reports.
    pub(crate) fn finish(self, target: &Target, outcome: Result<(), String>) -> Report {
        self.watch.done.store(true, Ordering::Relaxed);
        Report {
            target: self.target,
            seed: self.seed,
            cases: self.cases.get(),
            wall: self.epoch.elapsed(),
            slowest: self.slowest.get(),
            peak_case_bytes: counting().then(|| self.peak.get()),
            max_case_bytes: target.max_case_bytes,
            panics: self.panics.get(),
            failure: outcome.err(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn report(seed: u64, cases: u64, slowest_ms: u64, peak: u64, failure: Option<&str>) -> Report {
        Report {
            target: "t",
            seed,
            cases,
            wall: Duration::from_secs(1),
            slowest: Duration::from_millis(slowest_ms),
            peak_case_bytes: Some(peak),
            max_case_bytes: 1 << 20,
            panics: u64::from(failure.is_some()),
            failure: failure.map(str::to_string),
        }
    }

    #[test]
    fn cases_are_split_evenly_the_larger_shares_first() {
        assert_eq!(split(10, 3), vec![4, 3, 3]);
        assert_eq!(split(9, 3), vec![3, 3, 3]);
        assert_eq!(split(1, 2), vec![1, 0]);
        assert_eq!(split(5, 0), vec![5], "no jobs is one job");
        assert_eq!(
            split(u32::MAX, 2)
                .iter()
                .map(|&n| u64::from(n))
                .sum::<u64>(),
            u64::from(u32::MAX)
        );
    }

    #[test]
    fn a_merged_report_adds_counts_keeps_extremes_and_names_the_failing_shard() {
        let shards = [
            report(7, 4, 30, 100, None),
            report(8, 3, 50, 90, Some("panicked: boom")),
            report(9, 3, 10, 300, None),
        ];
        let m = Report::merged(7, &shards, &[4, 3, 3], Duration::from_secs(2));
        assert_eq!((m.seed, m.cases, m.panics), (7, 10, 1));
        assert_eq!(m.slowest, Duration::from_millis(50));
        assert_eq!(m.peak_case_bytes, Some(300));
        assert_eq!(m.wall, Duration::from_secs(2));
        assert_eq!(
            m.failure.as_deref(),
            Some("panicked: boom (reproduce with --jobs 1 --seed 8 --cases 3)")
        );
        let clean = Report::merged(7, &shards[..1], &[4], Duration::from_secs(1));
        assert!(clean.problems().is_empty());
    }
}
