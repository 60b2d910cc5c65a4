//! The `path_planner` node: [`hcas_stack::stack::PlannerStage`] over DDS.
//!
//! Subscribes `state`, `detections`; publishes `reference_path` (the path in force,
//! every step) and `cmd/track`. Lockstep: step k runs once `state` and `detections`
//! of k are in. Realtime: on each `state`, with the newest detections.

use anyhow::Result;
use hcas_msgs::msg;
use hcas_ros::RosNode;
use hcas_stack::convert;
use hcas_stack::fleet_params::SteppingMode;
use hcas_stack::stack::PlannerStage;

use crate::lockstep::{Pending, StepClock};
use crate::params::PlannerNodeParams;
use crate::topics::{CMD_TRACK, DEPTH, DETECTIONS, REFERENCE_PATH, STATE};
use crate::{missing_error, NodeLoop};

pub async fn run(mut node: RosNode<PlannerNodeParams>) -> Result<()> {
    let p = node.params();
    let c = &p.common;
    let period = c.vehicle.period_s;
    let state_sub = node.subscription::<msg::UavState>(STATE, DEPTH)?;
    let det_sub = node.subscription::<msg::ObstacleArray>(DETECTIONS, DEPTH)?;
    let ref_pub = node.publisher::<msg::ReferencePath>(REFERENCE_PATH, DEPTH)?;
    let track_pub = node.publisher::<msg::HeadingRateCommand>(CMD_TRACK, DEPTH)?;
    let mut stage = PlannerStage::new(
        c.path.clone(),
        p.plos,
        p.planner,
        c.vehicle,
        &c.regions,
        p.policy,
    );
    let lockstep = c.stepping.mode == SteppingMode::Lockstep;
    let mut states = Pending::default();
    let mut dets = Pending::default();
    let mut lp = NodeLoop::new(&node, lockstep);
    let mut clock = StepClock::new(c.stepping.timeout_s);
    let mut last: Option<(msg::ReferencePath, msg::HeadingRateCommand)> = None;
    loop {
        lp.catch_up(states.newest().map(|(k, _)| k));
        // Run every step whose inputs are in.
        while let Some(k) = lp.next {
            let Some(state) = states.get(k) else { break };
            let detections = if lockstep {
                match dets.get(k) {
                    Some(d) => d,
                    None => break,
                }
            } else {
                match dets.newest() {
                    Some((_, d)) => d,
                    None => &msg::ObstacleArray::default(),
                }
            };
            let own: &msg::UavState = state;
            let objects = convert::obstacles(detections)?;
            let pose = convert::uav_state(&own.pose);
            let out = stage.step(&pose, &objects);
            let r = convert::reference_path_msg(
                c.uav_id,
                k,
                period,
                out.revision,
                out.replanned,
                stage.reference(),
            );
            let t = convert::command_msg(c.uav_id, k, period, &out.track);
            ref_pub.publish_async(r.clone()).await?;
            track_pub.publish_async(t.clone()).await?;
            last = Some((r, t));
            lp.done(k);
            states.prune_before(k + 1);
            dets.prune_before(if lockstep { k + 1 } else { k });
            clock.restart();
        }
        tokio::select! {
            _ = lp.shutdown.wait() => break,
            m = state_sub.recv() => {
                let m = m?;
                if lp.is_repeat(m.step) {
                    if let Some((r, t)) = &last {
                        ref_pub.publish_async(r.clone()).await?;
                        track_pub.publish_async(t.clone()).await?;
                    }
                } else if lp.accepts(m.step) {
                    lp.started(m.step, &mut clock);
                    states.insert(m.step, m);
                }
            }
            m = det_sub.recv() => {
                let m = m?;
                if lp.accepts(m.step) {
                    lp.started(m.step, &mut clock);
                    dets.insert(m.step, m);
                }
            }
            _ = tokio::time::sleep_until(clock.deadline()), if lp.waiting() => {
                let k = lp.next.unwrap_or(0);
                let mut missing = Vec::new();
                if !states.has(k) { missing.push(state_sub.topic()); }
                if !dets.has(k) { missing.push(det_sub.topic()); }
                return Err(missing_error(&lp, &missing, k, clock.timeout_s()));
            }
        }
    }
    hcas_ros::logging::shutting_down();
    drop((state_sub, det_sub, ref_pub, track_pub));
    node.shutdown().await;
    Ok(())
}
