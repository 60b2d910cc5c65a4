//! DMPC step timing over closed-loop encounters, with OSQP solving the same QPs.
//!
//! `cargo bench -p hcas_dmpc_controller` prints Markdown tables. Every configuration
//! (N = 20, 40 × 0, 2, 4 neighbours, always 3 obstacles) flies `DMPC_BENCH_EPISODES`
//! (default 120) seeded encounters, cycling through head-on (a quarter of them
//! exactly collinear), crossing, overtaking (a slow non-cooperative object ahead
//! on the path, neighbours merging from behind) and obstacle ahead (a building on
//! the path). Every UAV of an encounter runs its own DMPC from the paper's
//! parameters (`params/paper.yaml`, only N overridden) with the others' intents of
//! step k − 1, so every step of every UAV is a sample with exactly that many
//! neighbours. Each QP clarabel solved is then solved by OSQP 0.6.3 (one problem
//! per UAV, data updated in place, warm-started from its previous solution; eps
//! 1e-4, polish on, max_iter 4000, adaptive-rho interval 25) and timed around its
//! updates and solve, as clarabel's QP time is.

use std::borrow::Cow;
use std::f64::consts::{FRAC_PI_4, PI};
use std::path::Path;
use std::time::Instant;

use hcas_core::intent::Intent;
use hcas_core::kinematics::{UavState, VehicleParams};
use hcas_core::params::{ParamFile, ParamSet};
use hcas_core::path::ClosedPath;
use hcas_core::plos::{self, PlosParams};
use hcas_core::regions::RegionParams;
use hcas_core::{Layer, ObjectKind, ObjectSnapshot};
use hcas_dmpc_controller::{DmpcController, DmpcInputs, DmpcParams, RecordedQp};
use hcas_test_support::straight_path;
use nalgebra::{Point2, Vector2};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

const STEPS_PER_EPISODE: u64 = 60;
const OSQP_INFINITY: f64 = 1e30;
/// Encounters start with every UAV at least this far from every other UAV
/// (centre distance) [m]: the conflicts lie ahead, not at step 0 …
const MIN_START_SEPARATION_M: f64 = 40.0;
/// … and from every obstacle's surface [m] (an obstacle may close at 29 m/s).
const MIN_START_OBSTACLE_DISTANCE_M: f64 = 70.0;

#[derive(Clone, Copy)]
enum Encounter {
    HeadOn,
    Crossing,
    Overtaking,
    ObstacleAhead,
}

const ENCOUNTERS: [Encounter; 4] = [
    Encounter::HeadOn,
    Encounter::Crossing,
    Encounter::Overtaking,
    Encounter::ObstacleAhead,
];

struct Uav {
    id: u32,
    state: UavState,
    path: ClosedPath,
    controller: DmpcController,
    osqp: Option<osqp::Problem>,
    applied: f64,
}

/// CPU time of the calling thread [s]: unlike wall-clock time, it does not count
/// the time the thread waits while other processes of the shared machine run.
fn thread_cpu_s() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes one timespec through a valid pointer.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID) failed");
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

#[derive(Default)]
struct Samples {
    step_ms: Vec<f64>,
    step_cpu_ms: Vec<f64>,
    osqp_cpu_ms: Vec<f64>,
    qp_ms: Vec<f64>,
    osqp_ms: Vec<f64>,
    ipm_iterations: Vec<f64>,
    osqp_iterations: Vec<f64>,
    osqp_not_solved: usize,
    osqp_qps: usize,
    /// |u₀(OSQP) − u₀(clarabel)| of the first QP of each step [rad/s].
    input_gap: Vec<f64>,
    invalid: usize,
    max_slack_m: f64,
    min_separation_m: f64,
    min_obstacle_distance_m: f64,
    /// Episodes in which some distance fell to R_s or below.
    violated_episodes: usize,
}

struct Setup {
    dmpc: DmpcParams,
    vehicle: VehicleParams,
    regions: RegionParams,
    plos: PlosParams,
}

fn setup() -> Setup {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../params/paper.yaml");
    let file = ParamFile::load(&path).unwrap();
    let node = ParamSet::resolve(std::slice::from_ref(&file), "/uav1/dmpc_controller");
    let planner = ParamSet::resolve(std::slice::from_ref(&file), "/uav1/path_planner");
    Setup {
        dmpc: DmpcParams::from_params(&node).unwrap(),
        vehicle: VehicleParams::from_params(&node).unwrap(),
        regions: RegionParams::from_params(&node).unwrap(),
        plos: PlosParams::from_params(&planner).unwrap(),
    }
}

/// The UAVs (ego first) and the 3 obstacles of one encounter: drawn again until
/// everything starts apart.
fn encounter(
    kind: Encounter,
    neighbours: usize,
    rng: &mut Pcg64,
    s: &Setup,
    params: DmpcParams,
) -> (Vec<Uav>, Vec<ObjectSnapshot>) {
    for _ in 0..10_000 {
        let (poses, obstacles) = draw(kind, neighbours, rng, s);
        let apart = poses.iter().enumerate().all(|(i, a)| {
            poses[i + 1..]
                .iter()
                .all(|b| (a.0 - b.0).norm() >= MIN_START_SEPARATION_M)
                && obstacles
                    .iter()
                    .all(|o| o.distance_from(&a.0) >= MIN_START_OBSTACLE_DISTANCE_M)
        });
        if !apart {
            continue;
        }
        let uavs = poses
            .into_iter()
            .enumerate()
            .map(|(i, (p, h))| {
                let mut controller =
                    DmpcController::new(params, s.vehicle, &s.regions, s.plos).unwrap();
                controller.record_qps(true);
                Uav {
                    id: i as u32 + 1,
                    state: UavState::new(p.x, p.y, h),
                    path: straight_path(p, h, s.vehicle.step_length_m()),
                    controller,
                    osqp: None,
                    applied: 0.0,
                }
            })
            .collect();
        return (uavs, obstacles);
    }
    panic!("no encounter with {neighbours} neighbours starts apart");
}

fn sign(rng: &mut Pcg64) -> f64 {
    if rng.random_bool(0.5) {
        1.0
    } else {
        -1.0
    }
}

/// One draw: the UAVs' start poses (ego first, flying +x to the origin) and the
/// obstacles. Neighbours head for points near the ego's path and reach them
/// within ±1.5 s of the ego reaching the origin.
fn draw(
    kind: Encounter,
    neighbours: usize,
    rng: &mut Pcg64,
    s: &Setup,
) -> (Vec<(Point2<f64>, f64)>, Vec<ObjectSnapshot>) {
    let v = s.vehicle.speed_m_s;
    let t_conflict = rng.random_range(3.5..5.0);
    let mut poses = vec![(Point2::new(-v * t_conflict, 0.0), 0.0)];
    for i in 0..neighbours {
        let heading: f64 = match (kind, i) {
            (Encounter::HeadOn, 0) => {
                PI + if rng.random_bool(0.25) {
                    0.0
                } else {
                    rng.random_range(-0.1..0.1)
                }
            }
            (Encounter::HeadOn, _) => rng.random_range(FRAC_PI_4..7.0 * FRAC_PI_4),
            (Encounter::Crossing | Encounter::ObstacleAhead, _) => {
                rng.random_range(FRAC_PI_4..3.0 * FRAC_PI_4) * sign(rng)
            }
            (Encounter::Overtaking, _) => rng.random_range(0.3..0.7) * sign(rng),
        };
        let collinear = matches!(kind, Encounter::HeadOn) && i == 0 && heading == PI;
        let (meet, t) = if collinear {
            (Point2::new(0.0, 0.0), t_conflict)
        } else {
            let meet = Point2::new(rng.random_range(-30.0..60.0), rng.random_range(-25.0..25.0));
            (meet, t_conflict + rng.random_range(-1.5..1.5))
        };
        poses.push((
            meet - Vector2::new(heading.cos(), heading.sin()) * v * t,
            heading,
        ));
    }
    let ahead = Point2::new(30.0, rng.random_range(-8.0..8.0));
    let first = match kind {
        Encounter::Overtaking => {
            // A balloon or slow bird on the path, caught up about the conflict time.
            let speed = rng.random_range(3.0..8.0);
            ObjectSnapshot {
                id: 100,
                kind: ObjectKind::Dynamic,
                position: ahead - Vector2::new(speed * t_conflict, 0.0),
                velocity: Vector2::new(speed, 0.0),
                radius_m: rng.random_range(1.0..5.0),
            }
        }
        Encounter::ObstacleAhead => ObjectSnapshot {
            id: 100,
            kind: ObjectKind::Static,
            position: ahead,
            velocity: Vector2::zeros(),
            radius_m: rng.random_range(5.0..20.0),
        },
        Encounter::HeadOn | Encounter::Crossing => ObjectSnapshot {
            id: 100,
            kind: ObjectKind::Static,
            position: Point2::new(
                rng.random_range(0.0..80.0),
                rng.random_range(45.0..70.0) * sign(rng),
            ),
            velocity: Vector2::zeros(),
            radius_m: rng.random_range(5.0..15.0),
        },
    };
    let mut obstacles = vec![first];
    for id in 101..103 {
        let a = rng.random_range(-PI..PI);
        let speed = rng.random_range(0.0..10.0);
        obstacles.push(ObjectSnapshot {
            id,
            kind: ObjectKind::Dynamic,
            position: Point2::new(
                rng.random_range(-60.0..120.0),
                rng.random_range(-120.0..120.0),
            ),
            velocity: Vector2::new(a.cos(), a.sin()) * speed,
            radius_m: rng.random_range(1.0..10.0),
        });
    }
    (poses, obstacles)
}

fn osqp_settings() -> osqp::Settings {
    osqp::Settings::default()
        .verbose(false)
        .eps_abs(1e-4)
        .eps_rel(1e-4)
        .polish(true)
        .max_iter(4000)
        .adaptive_rho_interval(Some(25))
}

fn csc(m: &hcas_dmpc_controller::CscMatrix<f64>) -> osqp::CscMatrix<'_> {
    osqp::CscMatrix {
        nrows: m.m,
        ncols: m.n,
        indptr: Cow::Borrowed(&m.colptr),
        indices: Cow::Borrowed(&m.rowval),
        data: Cow::Borrowed(&m.nzval),
    }
}

/// Solves `qp` with this UAV's OSQP problem (built on its first QP); returns the
/// time of the updates and the solve [ms], the iterations, whether it solved,
/// and its δu₀.
fn osqp_solve(problem: &mut Option<osqp::Problem>, qp: &RecordedQp) -> (f64, u32, bool, f64) {
    let lower: Vec<f64> = (0..qp.b.len())
        .map(|r| {
            if r < qp.zero_rows {
                qp.b[r]
            } else {
                -OSQP_INFINITY
            }
        })
        .collect();
    let start = Instant::now();
    let problem = match problem {
        Some(p) => {
            p.update_lin_cost(&qp.q);
            p.update_A(csc(&qp.a));
            p.update_bounds(&lower, &qp.b);
            p
        }
        None => problem.insert(
            osqp::Problem::new(
                csc(&qp.p),
                &qp.q,
                csc(&qp.a),
                &lower,
                &qp.b,
                &osqp_settings(),
            )
            .unwrap(),
        ),
    };
    let status = problem.solve();
    let ms = start.elapsed().as_secs_f64() * 1e3;
    let solved = matches!(status, osqp::Status::Solved(_));
    let du0 = status.x().map_or(f64::NAN, |x| x[0]);
    (ms, status.iter(), solved, du0)
}

fn run(config_n: usize, neighbours: usize, episodes: usize, s: &Setup) -> Samples {
    let mut params = s.dmpc;
    params.horizon_steps = config_n;
    // A horizon shorter than the warning time (N = 20: 2 s against the paper's 3 s)
    // warns of conflicts within the horizon only.
    params.warning_time_s = params
        .warning_time_s
        .min(config_n as f64 * s.vehicle.period_s);
    let v = s.vehicle;
    let mut rng = Pcg64::seed_from_u64(1000 + 10 * config_n as u64 + neighbours as u64);
    let mut out = Samples {
        min_separation_m: f64::INFINITY,
        min_obstacle_distance_m: f64::INFINITY,
        ..Samples::default()
    };
    let r_s = s.regions.radius_safe_m;
    let w = v.max_heading_rate_rad_s;
    for e in 0..episodes {
        let (mut uavs, mut obstacles) =
            encounter(ENCOUNTERS[e % 4], neighbours, &mut rng, s, params);
        let mut intents: Vec<Intent> = Vec::new();
        let mut violated = false;
        for k in 0..STEPS_PER_EPISODE {
            let mut next = Vec::with_capacity(uavs.len());
            let mut inputs = Vec::with_capacity(uavs.len());
            for a in uavs.iter_mut() {
                if k == 0 {
                    let t = plos::track(&a.state, &a.path, &s.plos, &v);
                    inputs.push(t.heading_rate_rad_s);
                    next.push(Intent {
                        uav_id: a.id,
                        step: 0,
                        layer: Layer::Track,
                        dt_s: v.period_s,
                        speed_m_s: v.speed_m_s,
                        state: a.state,
                        predicted: t.predicted,
                        controls: t.controls,
                    });
                    continue;
                }
                let others: Vec<Intent> = intents
                    .iter()
                    .filter(|i| i.uav_id != a.id)
                    .cloned()
                    .collect();
                let cpu = thread_cpu_s();
                let r = a.controller.solve(&DmpcInputs {
                    step: k,
                    state: a.state,
                    applied_input_rad_s: a.applied,
                    reference: &a.path,
                    neighbours: &others,
                    obstacles: &obstacles,
                });
                out.step_cpu_ms.push((thread_cpu_s() - cpu) * 1e3);
                assert!(r.controls.iter().all(|u| u.abs() <= w && u.is_finite()));
                out.step_ms.push(r.solve_time_s * 1e3);
                out.qp_ms.push(r.qp_time_s * 1e3);
                out.ipm_iterations.push(r.qp_iterations as f64);
                out.max_slack_m = out.max_slack_m.max(r.max_slack_m);
                if !r.valid {
                    out.invalid += 1;
                }
                let (mut ms, mut its) = (0.0, 0);
                let cpu = thread_cpu_s();
                for (q, qp) in a.controller.recorded_qps().iter().enumerate() {
                    let (t, i, solved, du0) = osqp_solve(&mut a.osqp, qp);
                    ms += t;
                    its += i;
                    out.osqp_qps += 1;
                    if !solved {
                        out.osqp_not_solved += 1;
                    }
                    if q == 0 {
                        out.input_gap.push((du0 - qp.solution[0]).abs());
                    }
                }
                out.osqp_cpu_ms.push((thread_cpu_s() - cpu) * 1e3);
                out.osqp_ms.push(ms);
                out.osqp_iterations.push(its as f64);
                inputs.push(r.heading_rate_rad_s);
                next.push(r.intent(a.id, k, a.state, v.period_s, v.speed_m_s));
            }
            for (a, &u) in uavs.iter_mut().zip(&inputs) {
                a.state = v.step(&a.state, u);
                a.applied = u;
            }
            for o in obstacles.iter_mut() {
                o.position += o.velocity * v.period_s;
            }
            for (i, a) in uavs.iter().enumerate() {
                let p = a.state.position();
                for b in &uavs[i + 1..] {
                    let d = (p - b.state.position()).norm();
                    out.min_separation_m = out.min_separation_m.min(d);
                    violated |= d <= r_s;
                }
                for o in &obstacles {
                    let d = o.distance_from(&p);
                    out.min_obstacle_distance_m = out.min_obstacle_distance_m.min(d);
                    violated |= d <= r_s;
                }
            }
            intents = next;
        }
        out.violated_episodes += usize::from(violated);
    }
    out
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    let i = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[i]
}

struct Stats {
    median: f64,
    p95: f64,
    p99: f64,
    max: f64,
}

fn stats(values: &[f64]) -> Stats {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    Stats {
        median: percentile(&v, 0.5),
        p95: percentile(&v, 0.95),
        p99: percentile(&v, 0.99),
        max: v[v.len() - 1],
    }
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument is not supported.
    let episodes: usize = std::env::var("DMPC_BENCH_EPISODES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(120);
    let s = setup();
    let started = Instant::now();
    let mut rows = Vec::new();
    for n in [20, 40] {
        for neighbours in [0, 2, 4] {
            rows.push((n, neighbours, run(n, neighbours, episodes, &s)));
        }
    }
    println!(
        "\n### DMPC step (clarabel): {episodes} encounters per row, {} steps each, every UAV sampled\n",
        STEPS_PER_EPISODE - 1
    );
    println!("| N | neighbours | obstacles | steps | wall median / p95 / p99 / max [ms] | thread CPU median / p95 / p99 / max [ms] | IPM iterations median / p99 / max | invalid | max slack [m] | min UAV–UAV [m] | min to obstacle [m] | encounters with d ≤ R_s |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    let fmt = |st: &Stats| {
        format!(
            "{:.3} / {:.3} / {:.3} / {:.3}",
            st.median, st.p95, st.p99, st.max
        )
    };
    let dist = |d: f64| {
        if d.is_finite() {
            format!("{d:.1}")
        } else {
            "—".into()
        }
    };
    for (n, k, r) in &rows {
        let it = stats(&r.ipm_iterations);
        println!(
            "| {n} | {k} | 3 | {} | {} | {} | {:.0} / {:.0} / {:.0} | {} | {:.2} | {} | {} | {} of {episodes} |",
            r.step_ms.len(),
            fmt(&stats(&r.step_ms)),
            fmt(&stats(&r.step_cpu_ms)),
            it.median,
            it.p99,
            it.max,
            r.invalid,
            r.max_slack_m,
            dist(r.min_separation_m),
            dist(r.min_obstacle_distance_m),
            r.violated_episodes,
        );
    }
    println!("\n### The same QPs, clarabel vs OSQP 0.6.3, per step (data updates + solves)\n");
    println!("| N | neighbours | clarabel wall median / p95 / p99 / max [ms] | OSQP wall median / p95 / p99 / max [ms] | wall ratio clarabel/OSQP median / p95 / p99 / max | CPU ratio (clarabel whole step)/OSQP median / p99 | OSQP iterations median / p99 | OSQP not solved | \\|Δu₀\\| OSQP − clarabel median / max [rad/s] |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (n, k, r) in &rows {
        let c = stats(&r.qp_ms);
        let o = stats(&r.osqp_ms);
        let (cc, oc) = (stats(&r.step_cpu_ms), stats(&r.osqp_cpu_ms));
        let oi = stats(&r.osqp_iterations);
        let gap: Vec<f64> = r
            .input_gap
            .iter()
            .copied()
            .filter(|g| g.is_finite())
            .collect();
        let g = stats(&gap);
        println!(
            "| {n} | {k} | {} | {} | {:.2} / {:.2} / {:.2} / {:.2} | {:.2} / {:.2} | {:.0} / {:.0} | {} of {} ({:.2} %) | {:.1e} / {:.1e} |",
            fmt(&c),
            fmt(&o),
            c.median / o.median,
            c.p95 / o.p95,
            c.p99 / o.p99,
            c.max / o.max,
            cc.median / oc.median,
            cc.p99 / oc.p99,
            oi.median,
            oi.p99,
            r.osqp_not_solved,
            r.osqp_qps,
            100.0 * r.osqp_not_solved as f64 / r.osqp_qps as f64,
            g.median,
            g.max
        );
    }
    println!("\n(bench time {:.0} s)", started.elapsed().as_secs_f64());
}
