//! The `sensing_sim` node: [`hcas_stack::sim::SimStage`] over DDS, for the whole
//! fleet, from namespace `/`.
//!
//! It starts once every UAV's arbiter is matched on `/uav<i>/cmd` (and, with
//! `stepping.wait_for_recorder`, a recorder on `/hcas/recording`): at most
//! `stepping.timeout_s`, then an error naming the topics nobody publishes.
//! Each step k it publishes `/clock` (k·T), `/world/truth`, and per UAV
//! `/uav<i>/state` and `/uav<i>/detections`, then `/viz`; it advances to k+1 once
//! it has every UAV's `/uav<i>/cmd` of k (lockstep; it resends step k every
//! second while some are missing, and errors after `stepping.timeout_s`) or when
//! the period T has passed (realtime: a UAV whose cmd is late keeps its last heading
//! rate). After the last step it publishes the final state (step N, and its `/viz`),
//! writes the run summary (`summary_file`) and exits — with
//! `stepping.wait_for_recorder`, once the recorder has answered that it holds every
//! topic up to step N (the end handshake of [`crate::recorder`]; its writers must live
//! until then to repair lost samples). Stopped (SIGINT, SIGTERM) after step k was
//! published, it announces that end instead, step k's, and waits for the answer at
//! most [`STOP_DRAIN`]: `hcas launch`, stopped, interrupts the simulator first and
//! the other nodes once it has exited, so the bag of an interrupted run holds every
//! topic up to the step it stopped at.

use std::io::Write;
use std::time::{Duration, Instant};

use anyhow::{bail, Result};
use hcas_core::metrics::MetricsAccumulator;
use hcas_core::Layer;
use hcas_msgs::builtin_interfaces::msg::Time;
use hcas_msgs::msg;
use hcas_msgs::rosgraph_msgs::msg::Clock;
use hcas_msgs::std_msgs::msg::Header;
use hcas_msgs::visualization_msgs::msg::MarkerArray;
use hcas_ros::ros2_client::MessageInfo;
use hcas_ros::{ros_info, ros_warn, Publisher, RosNode, Subscription, WriterNames};
use hcas_stack::fleet_params::SteppingMode;
use hcas_stack::sim::SimStage;
use hcas_stack::{convert, validate};
use tokio::time::Instant as TokioInstant;

use crate::boundary::{Admit, Gate, Rejections, UNIDENTIFIED_WRITER};
use crate::diagnostics::Reporter;
use crate::host::{Depth, Output, OutputSpec};
use crate::messages::time_ns;
use crate::params::SimNodeParams;
use crate::summary::RunSummary;
use crate::topics::{
    uav_topic, CLOCK as CLOCK_TOPIC, CMD, DEPTH, DETECTIONS, RECORDED, RECORDING, REFERENCE_PATH,
    STATE, VIZ, WORLD_TRUTH,
};
use crate::viz::{fleet_markers, reference_marker, references_redrawn_at, UavView};
use crate::writers::Writers;

const CLOCK: Output<Clock> = Output::new(CLOCK_TOPIC);
const TRUTH: Output<msg::ObstacleArray> = Output::new(WORLD_TRUTH);
const VIZ_OUT: Output<MarkerArray> = Output::new(VIZ);
const STATE_OUT: Output<msg::UavState> = Output::new(STATE);
const DETECTIONS_OUT: Output<msg::ObstacleArray> = Output::new(DETECTIONS);

/// What the simulator publishes: fleet-wide topics (absolute) and, for each UAV,
/// `/uav<i>/state` and `/uav<i>/detections` (relative names). `/clock` keeps only
/// the newest sample, as `hcas_ros::clock` publishes it.
pub const OUTPUTS: &[OutputSpec] = &[
    TRUTH.spec(Depth::Step, false),
    CLOCK.spec(Depth::Newest, false),
    VIZ_OUT.spec(Depth::Newest, false),
    STATE_OUT.spec(Depth::Step, false),
    DETECTIONS_OUT.spec(Depth::Step, false),
];

/// How often a lockstep step is resent while commands are missing.
const RESEND: Duration = Duration::from_secs(1);

/// How long a simulator stopped mid-run waits for the recorder's answer to the
/// end it announces (see the module docs).
pub const STOP_DRAIN: Duration = Duration::from_secs(5);

struct UavIo {
    id: u32,
    state: Publisher<msg::UavState>,
    detections: Publisher<msg::ObstacleArray>,
    cmd: Subscription<msg::HeadingRateCommand>,
    reference: Subscription<msg::ReferencePath>,
}

pub async fn run(mut node: RosNode<SimNodeParams>) -> Result<()> {
    let p = node.params();
    let v = p.sim.vehicle;
    let period = v.period_s;
    let clock_pub = node.clock_publisher()?;
    let truth_pub = node.publisher::<msg::ObstacleArray>(TRUTH.topic, DEPTH)?;
    let viz_pub = node.publisher::<MarkerArray>(VIZ_OUT.topic, Depth::Newest.of(0))?;
    let mut io = Vec::new();
    for u in &p.scenario.spec.uavs {
        io.push(UavIo {
            id: u.id,
            state: node.publisher(&uav_topic(u.id, STATE_OUT.topic), DEPTH)?,
            detections: node.publisher(&uav_topic(u.id, DETECTIONS_OUT.topic), DEPTH)?,
            cmd: node.subscription(&uav_topic(u.id, CMD), DEPTH)?,
            reference: node.subscription_with_qos(
                &uav_topic(u.id, REFERENCE_PATH),
                hcas_ros::latched(DEPTH),
            )?,
        });
    }
    let cmd_topics: Vec<String> = io.iter().map(|u| u.cmd.topic().to_string()).collect();
    let fleet: Vec<u32> = io.iter().map(|u| u.id).collect();
    let mut gate = Gate::new(Writers::new(&cmd_topics, &fleet, &node.ros_args().remaps)?);
    let mut graph = WriterNames::start(&mut node)?;
    let mut rejections = Rejections::default();
    let mut reporter = Reporter::new(&mut node, period)?;
    // The last step flown.
    let mut k_done: Option<u64> = None;
    let log = node.logger();
    let shutdown = node.shutdown_signal();
    let lockstep = p.stepping.mode == SteppingMode::Lockstep;
    let progress = std::env::var_os("HCAS_PROGRESS").is_some();
    let mut sim = SimStage::new(&p.scenario, &p.sim, p.sensing, p.seed)?;
    let mut metrics = MetricsAccumulator::new(
        p.sim.regions.radius_safe_m,
        period,
        p.scenario.paths.clone(),
    );
    let mut layers = vec![Layer::None; io.len()];
    let mut frames = vec![sim.frame(&layers)];
    metrics.add(&frames[0]);
    let mut applied: Vec<Option<msg::HeadingRateCommand>> = vec![None; io.len()];
    let mut references: Vec<Option<msg::ReferencePath>> = vec![None; io.len()];

    // Start once every arbiter is there: in lockstep a step no one answers would
    // only be resent, in realtime the fleet would fly blind.
    ros_info!(
        log,
        "waiting for the {} arbiters ({})",
        io.len(),
        io.iter()
            .map(|u| u.cmd.topic())
            .collect::<Vec<_>>()
            .join(", ")
    );
    // Bounded like every lockstep input: a node that never shows up (a participant
    // that was not discovered) is an error naming its topic, not a hang.
    let give_up = TokioInstant::now() + Duration::from_secs_f64(p.stepping.timeout_s);
    for u in &io {
        tokio::select! {
            _ = node.wait_for_publishers(&u.cmd, 1) => {}
            _ = tokio::time::sleep_until(give_up) => {
                let missing: Vec<&str> = io.iter().filter(|u| u.cmd.inner().get_publisher_count(node.node()) == 0).map(|u| u.cmd.topic()).collect();
                bail!("{}: no publisher on {} within {} s of start (stepping.timeout_s)", node.fully_qualified_name(), missing.join(", "), p.stepping.timeout_s);
            }
            _ = shutdown.wait() => return finish(node, io, graph, reporter.finish(&rejections, k_done, &log)).await,
        }
    }
    // A recorder subscribes the handshake topic once it hears every topic: step 0 then
    // reaches it too (`stepping.wait_for_recorder`, set by `hcas launch`).
    let handshake = if p.stepping.wait_for_recorder {
        let h = RecorderHandshake {
            recording: node.publisher::<Header>(RECORDING, 1)?,
            recorded: node.subscription::<Header>(RECORDED, 1)?,
        };
        ros_info!(
            log,
            "waiting for a recorder ({} subscriber)",
            h.recording.topic()
        );
        tokio::select! {
            _ = node.wait_for_subscribers(&h.recording, 1) => {}
            _ = tokio::time::sleep(Duration::from_secs_f64(p.stepping.timeout_s)) => {
                bail!("{}: no recorder subscribed {} within {} s (stepping.timeout_s; stepping.wait_for_recorder is set)", node.fully_qualified_name(), h.recording.topic(), p.stepping.timeout_s);
            }
            _ = shutdown.wait() => return finish(node, io, graph, reporter.finish(&rejections, k_done, &log)).await,
        }
        Some(h)
    } else {
        None
    };
    ros_info!(
        log,
        "{} UAVs, {} steps, seed {}, {} sensing, {}",
        io.len(),
        p.steps,
        p.seed,
        p.sensing.name(),
        if lockstep { "lockstep" } else { "realtime" }
    );
    let started = Instant::now();
    let mut tick = TokioInstant::now();
    // Steps 0..N-1 are flown; step N is the final state, for recorders and rviz.
    for k in 0..=p.steps {
        publish_step(&sim, k, &clock_pub, &truth_pub, &io, period, v.speed_m_s).await?;
        publish_viz(
            &viz_pub,
            &io,
            &sim,
            &applied,
            &mut references,
            k,
            period,
            v.speed_m_s,
            &p.sim.regions,
        )
        .await?;
        if k == p.steps {
            break;
        }
        // Collect the commands of step k.
        let mut cmds: Vec<Option<msg::HeadingRateCommand>> = vec![None; io.len()];
        let step_started = TokioInstant::now();
        let mut resend = step_started + RESEND;
        tick += Duration::from_secs_f64(period);
        loop {
            if lockstep && cmds.iter().all(Option::is_some) {
                break;
            }
            let wake = if lockstep { resend } else { tick };
            tokio::select! {
                _ = shutdown.wait() => {
                    if let Some(h) = &handshake {
                        let end = convert::step_time(k, period);
                        if let Err(e) = h.wait_recorded_within(end, STOP_DRAIN, "stopped", &log).await {
                            ros_warn!(log, "stopped: the end handshake failed ({e}): the bag may miss the last samples");
                        }
                    }
                    return finish(node, io, graph, reporter.finish(&rejections, k_done, &log)).await;
                }
                _ = tokio::time::sleep_until(wake) => {
                    if !lockstep {
                        break;
                    }
                    if step_started.elapsed().as_secs_f64() > p.stepping.timeout_s {
                        let missing: Vec<&str> = io.iter().zip(&cmds).filter(|(_, c)| c.is_none()).map(|(u, _)| u.cmd.topic()).collect();
                        bail!("{}: no message on {} for step {k} within {} s (lockstep; stepping.timeout_s){}", node.fully_qualified_name(), missing.join(", "), p.stepping.timeout_s, gate.held_note());
                    }
                    publish_step(&sim, k, &clock_pub, &truth_pub, &io, period, v.speed_m_s).await?;
                    resend += RESEND;
                }
                (i, m) = recv_any(&io) => match m {
                    Ok((m, info)) => {
                        let (admit, pushed_out) = gate.admit(&graph, i, m.uav_id, info.publisher_gid(), m);
                        if let Some(j) = pushed_out {
                            rejections.reject(&log, io[j].cmd.topic(), UNIDENTIFIED_WRITER, "its writer is named by no node of the graph");
                        }
                        take_cmd(&io[i], admit, k, lockstep, &mut cmds[i], &mut rejections, &log);
                    }
                    Err(e) => rejections.reject(&log, io[i].cmd.topic(), "unreadable", &e.to_string()),
                },
                _ = graph.changed() => {
                    for (i, admit) in gate.release(&graph) {
                        take_cmd(&io[i], admit, k, lockstep, &mut cmds[i], &mut rejections, &log);
                    }
                }
            }
        }
        let mut rates = Vec::with_capacity(io.len());
        for (i, c) in cmds.into_iter().enumerate() {
            match c {
                Some(c) => {
                    rates.push(c.heading_rate);
                    layers[i] = Layer::from_code(c.layer).unwrap_or(Layer::None);
                    applied[i] = Some(c);
                }
                // Realtime only: a late UAV keeps its last heading rate.
                None => rates.push(sim.world().uavs()[i].last_heading_rate_rad_s),
            }
        }
        sim.advance(&rates);
        k_done = Some(k);
        reporter.publish_if_due(&rejections, k_done, &log).await;
        let f = sim.frame(&layers);
        metrics.add(&f);
        frames.push(f);
        if progress {
            let mut out = std::io::stdout().lock();
            if writeln!(out, "step {}", k + 1)
                .and_then(|()| out.flush())
                .is_err()
            {
                // The launcher reads this pipe; it is gone, and so is its SIGINT.
                ros_warn!(log, "stdout closed (the launcher is gone): stopping");
                return finish(node, io, graph, reporter.finish(&rejections, k_done, &log)).await;
            }
        }
    }
    let wall_s = started.elapsed().as_secs_f64();
    let m = metrics.finish();
    ros_info!(
        log,
        "done: {} steps in {wall_s:.1} s, {} failures",
        p.steps,
        m.failures
    );
    if let Some(path) = &p.summary_file {
        RunSummary {
            scenario: p.scenario.spec.name.clone(),
            seed: p.seed,
            steps: p.steps,
            sensing: p.sensing.name().to_string(),
            stepping: if lockstep { "lockstep" } else { "realtime" }.to_string(),
            wall_s,
            metrics: m,
            frames,
            lost_nodes: Vec::new(),
        }
        .write(std::path::Path::new(path))?;
    }
    match &handshake {
        Some(h) => {
            let end = convert::step_time(p.steps, period);
            let bound = Duration::from_secs_f64(p.stepping.timeout_s);
            tokio::select! {
                r = h.wait_recorded_within(end, bound, "stepping.timeout_s", &log) => r?,
                _ = shutdown.wait() => {}
            }
        }
        // Let reliable writers deliver the last samples before the participant goes.
        None => tokio::time::sleep(Duration::from_millis(200)).await,
    }
    finish(node, io, graph, reporter.finish(&rejections, k_done, &log)).await
}

/// The simulator's side of the recorder handshake ([`RECORDING`], [`RECORDED`]).
struct RecorderHandshake {
    recording: Publisher<Header>,
    recorded: Subscription<Header>,
}

impl RecorderHandshake {
    /// [`Self::wait_recorded`] for at most `bound` (`why`: what sets it, for the
    /// warning logged when no answer came).
    async fn wait_recorded_within(
        &self,
        end: Time,
        bound: Duration,
        why: &str,
        log: &hcas_ros::Logger,
    ) -> Result<()> {
        match tokio::time::timeout(bound, self.wait_recorded(end)).await {
            Ok(answered) => answered,
            Err(_) => {
                ros_warn!(
                    log,
                    "no answer on {} within {:?} ({why}): the bag may miss the last samples",
                    self.recorded.topic(),
                    bound
                );
                Ok(())
            }
        }
    }

    /// Announces the run's end (the final state's sim time) every [`RESEND`] until the
    /// recorder answers that it holds every topic up to it.
    async fn wait_recorded(&self, end: Time) -> Result<()> {
        let announce = Header {
            stamp: end.clone(),
            frame_id: String::new(),
        };
        let end_ns = time_ns(&end);
        loop {
            self.recording.publish_async(announce.clone()).await?;
            let resend = tokio::time::sleep(RESEND);
            tokio::pin!(resend);
            loop {
                tokio::select! {
                    m = self.recorded.recv() => if time_ns(&m?.stamp) >= end_ns {
                        return Ok(());
                    },
                    _ = &mut resend => break,
                }
            }
        }
    }
}

async fn finish(
    node: RosNode<SimNodeParams>,
    io: Vec<UavIo>,
    graph: WriterNames,
    report: impl std::future::Future<Output = ()>,
) -> Result<()> {
    report.await;
    hcas_ros::logging::shutting_down();
    drop(io);
    graph.close().await;
    node.shutdown().await;
    Ok(())
}

/// The next command from any UAV: (UAV index, message and its DDS metadata).
/// Cancel-safe (each subscription's `recv_with_info` is).
async fn recv_any(
    io: &[UavIo],
) -> (
    usize,
    Result<(msg::HeadingRateCommand, MessageInfo), hcas_ros::RosError>,
) {
    let (m, i, _) =
        futures::future::select_all(io.iter().map(|u| Box::pin(u.cmd.recv_with_info()))).await;
    (i, m)
}

/// Takes an admitted command of UAV `u` as its command of step k (`cmd`), or counts
/// why not: from another node than its arbiter, a field the simulator cannot apply,
/// another UAV's, or of another step (realtime takes the newest not later than k).
fn take_cmd(
    u: &UavIo,
    admit: Admit<msg::HeadingRateCommand>,
    k: u64,
    lockstep: bool,
    cmd: &mut Option<msg::HeadingRateCommand>,
    rejections: &mut Rejections,
    log: &hcas_ros::Logger,
) {
    let topic = u.cmd.topic();
    let Some(m) = admit.into_sample(topic, rejections, log) else {
        return;
    };
    if let Err(e) = validate::command(&m) {
        rejections.reject(log, topic, "invalid field", &e.to_string());
    } else if m.uav_id != u.id {
        rejections.reject(log, topic, "wrong uav", &format!("uav_id {}", m.uav_id));
    } else if m.step == k || (!lockstep && m.step <= k) {
        *cmd = Some(m);
    }
}

async fn publish_step(
    sim: &SimStage,
    k: u64,
    clock: &hcas_ros::ClockPublisher,
    truth: &Publisher<msg::ObstacleArray>,
    io: &[UavIo],
    period: f64,
    speed: f64,
) -> Result<()> {
    clock.publish_async(convert::step_time(k, period)).await?;
    truth
        .publish_async(convert::obstacle_array_msg(0, k, period, &sim.truth()))
        .await?;
    for (u, obs) in io.iter().zip(sim.observe()) {
        debug_assert_eq!(u.id, obs.id);
        u.detections
            .publish_async(convert::obstacle_array_msg(
                u.id,
                k,
                period,
                &obs.detections,
            ))
            .await?;
        u.state
            .publish_async(convert::uav_state_msg(
                u.id,
                k,
                period,
                &obs.state,
                speed,
                obs.last_heading_rate_rad_s,
            ))
            .await?;
    }
    Ok(())
}

#[allow(clippy::too_many_arguments)]
async fn publish_viz(
    viz: &Publisher<hcas_msgs::visualization_msgs::msg::MarkerArray>,
    io: &[UavIo],
    sim: &SimStage,
    applied: &[Option<msg::HeadingRateCommand>],
    references: &mut [Option<msg::ReferencePath>],
    k: u64,
    period: f64,
    speed: f64,
    regions: &hcas_core::regions::RegionParams,
) -> Result<()> {
    let header = convert::header(k, period);
    let views: Vec<UavView> = sim
        .world()
        .uavs()
        .iter()
        .zip(applied)
        .map(|(u, a)| UavView {
            id: u.id,
            state: u.state,
            applied: a.as_ref(),
        })
        .collect();
    let mut array = fleet_markers(&header, speed, regions, &views, &sim.truth());
    // Reference paths: the newest of each UAV, sent when it changed and every
    // REFERENCE_REDRAW_S.
    let redraw = references_redrawn_at(k, period);
    for (u, known) in io.iter().zip(references.iter_mut()) {
        let mut newest = None;
        loop {
            match u.reference.try_recv() {
                Ok(Some(m)) if validate::reference_path(&m).is_ok() && m.uav_id == u.id => {
                    newest = Some(m)
                }
                // Drawn only: a path that a node could not use is not drawn either.
                Ok(Some(_)) | Err(_) => {}
                Ok(None) => break,
            }
        }
        if let Some(m) = newest {
            if known.as_ref().is_none_or(|r| r.revision != m.revision) {
                array.markers.push(reference_marker(&header, &m));
                *known = Some(m);
                continue;
            }
        }
        if let (true, Some(m)) = (redraw, known.as_ref()) {
            array.markers.push(reference_marker(&header, m));
        }
    }
    viz.publish_async(array).await?;
    Ok(())
}
