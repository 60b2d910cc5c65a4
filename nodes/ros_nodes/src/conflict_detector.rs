//! The `conflict_detector` node: [`hcas_stack::stack::DetectorStage`] over DDS.
//!
//! Subscribes `state`, `detections`, `cmd/track`, `reference_path` (of step k) and
//! `/fleet/intent` (of k−1); publishes `conflicts`.

use anyhow::Result;
use hcas_msgs::msg;
use hcas_ros::RosNode;
use hcas_stack::convert;
use hcas_stack::fleet_params::SteppingMode;
use hcas_stack::stack::DetectorStage;

use crate::inputs::{intents_for, intents_ready, ReferenceCache};
use crate::lockstep::{FleetPending, Pending, StepClock};
use crate::params::DetectorNodeParams;
use crate::topics::{
    intent_depth, CMD_TRACK, CONFLICTS, DEPTH, DETECTIONS, FLEET_INTENT, REFERENCE_PATH, STATE,
};
use crate::{missing_error, NodeLoop};

pub async fn run(mut node: RosNode<DetectorNodeParams>) -> Result<()> {
    let p = node.params();
    let c = &p.common;
    let period = c.vehicle.period_s;
    let state_sub = node.subscription::<msg::UavState>(STATE, DEPTH)?;
    let det_sub = node.subscription::<msg::ObstacleArray>(DETECTIONS, DEPTH)?;
    let track_sub = node.subscription::<msg::HeadingRateCommand>(CMD_TRACK, DEPTH)?;
    let ref_sub = node.subscription::<msg::ReferencePath>(REFERENCE_PATH, DEPTH)?;
    let intent_sub = node.subscription::<msg::Intent>(FLEET_INTENT, intent_depth(c.fleet.len()))?;
    let out_pub = node.publisher::<msg::ConflictStatus>(CONFLICTS, DEPTH)?;
    let mut stage = DetectorStage::new(c.uav_id, p.detector, c.regions, c.vehicle, &p.perception);
    let lockstep = c.stepping.mode == SteppingMode::Lockstep;
    let (mut states, mut dets, mut tracks, mut refs) = (
        Pending::default(),
        Pending::default(),
        Pending::default(),
        Pending::default(),
    );
    let mut intents = FleetPending::new(c.fleet.clone());
    let mut reference = ReferenceCache::default();
    let mut lp = NodeLoop::new(&node, lockstep);
    let mut clock = StepClock::new(c.stepping.timeout_s);
    let mut last: Option<msg::ConflictStatus> = None;
    loop {
        lp.catch_up(states.newest().map(|(k, _)| k));
        while let Some(k) = lp.next {
            let Some(state) = states.get(k) else { break };
            let (det, track, rpath) = if lockstep {
                match (dets.get(k), tracks.get(k), refs.get(k)) {
                    (Some(d), Some(t), Some(r)) if intents_ready(&intents, k) => (d, t, r),
                    _ => break,
                }
            } else {
                match (dets.newest(), tracks.newest(), refs.newest()) {
                    (Some((_, d)), Some((_, t)), Some((_, r))) => (d, t, r),
                    _ => break,
                }
            };
            let state: &msg::UavState = state;
            let own = convert::uav_state(&state.pose);
            let objects = convert::obstacles(det)?;
            let track = convert::command(track)?;
            let path = reference.get(rpath, ref_sub.topic())?;
            let fleet = intents_for(&intents, k, lockstep, intent_sub.topic())?;
            let status = stage.step(k, &own, &track, path, &fleet, &objects);
            let m = convert::conflict_status_msg(c.uav_id, k, period, &status);
            out_pub.publish_async(m.clone()).await?;
            last = Some(m);
            lp.done(k);
            states.prune_before(k + 1);
            if lockstep {
                dets.prune_before(k + 1);
                tracks.prune_before(k + 1);
                refs.prune_before(k + 1);
                intents.prune_before(k);
            }
        }
        tokio::select! {
            _ = lp.shutdown.wait() => break,
            m = state_sub.recv() => {
                let m = m?;
                if lp.is_repeat(m.step) {
                    if let Some(s) = &last { out_pub.publish_async(s.clone()).await?; }
                } else if lp.accepts(m.step) {
                    lp.started(m.step, &mut clock);
                    states.insert(m.step, m);
                }
            }
            m = det_sub.recv() => {
                let m = m?;
                if lp.accepts(m.step) { lp.started(m.step, &mut clock); dets.insert(m.step, m); }
            }
            m = track_sub.recv() => {
                let m = m?;
                if lp.is_repeat(m.step) {
                    if let Some(s) = &last { out_pub.publish_async(s.clone()).await?; }
                } else if lp.accepts(m.step) {
                    lp.started(m.step, &mut clock);
                    tracks.insert(m.step, m);
                }
            }
            m = ref_sub.recv() => {
                let m = m?;
                if lp.accepts(m.step) { lp.started(m.step, &mut clock); refs.insert(m.step, m); }
            }
            m = intent_sub.recv() => {
                let m = m?;
                if lp.accepts(m.step + 1) { intents.insert(m.uav_id, m.step, m); }
            }
            _ = tokio::time::sleep_until(clock.deadline()), if lp.waiting() => {
                let k = lp.next.unwrap_or(0);
                let mut missing = Vec::new();
                if !states.has(k) { missing.push(state_sub.topic().to_string()); }
                if !dets.has(k) { missing.push(det_sub.topic().to_string()); }
                if !tracks.has(k) { missing.push(track_sub.topic().to_string()); }
                if !refs.has(k) { missing.push(ref_sub.topic().to_string()); }
                if !intents_ready(&intents, k) {
                    missing.push(format!("{} (from UAVs {:?}, step {})", intent_sub.topic(), intents.missing(k - 1), k - 1));
                }
                let missing: Vec<&str> = missing.iter().map(String::as_str).collect();
                return Err(missing_error(&lp, &missing, k, clock.timeout_s()));
            }
        }
    }
    hcas_ros::logging::shutting_down();
    drop((state_sub, det_sub, track_sub, ref_sub, intent_sub, out_pub));
    node.shutdown().await;
    Ok(())
}
