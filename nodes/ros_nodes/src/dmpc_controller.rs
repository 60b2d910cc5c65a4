//! The `dmpc_controller` node: [`hcas_stack::stack::DmpcStage`] over DDS.
//!
//! Subscribes `state`, `detections`, `conflicts`, `reference_path` (of step k) and
//! `/fleet/intent` (of k−1); publishes `cmd/dmpc` (`valid = false` while no
//! conflict is flagged, so the arbiter never waits for it).

use anyhow::Result;
use hcas_msgs::msg;
use hcas_ros::RosNode;
use hcas_stack::convert;
use hcas_stack::fleet_params::SteppingMode;
use hcas_stack::stack::DmpcStage;

use crate::inputs::{intents_for, intents_ready, ReferenceCache};
use crate::lockstep::{FleetPending, Pending, StepClock};
use crate::params::DmpcNodeParams;
use crate::topics::{
    intent_depth, CMD_DMPC, CONFLICTS, DEPTH, DETECTIONS, FLEET_INTENT, REFERENCE_PATH, STATE,
};
use crate::{missing_error, NodeLoop};

pub async fn run(mut node: RosNode<DmpcNodeParams>) -> Result<()> {
    let p = node.params();
    let c = &p.common;
    let period = c.vehicle.period_s;
    let state_sub = node.subscription::<msg::UavState>(STATE, DEPTH)?;
    let det_sub = node.subscription::<msg::ObstacleArray>(DETECTIONS, DEPTH)?;
    let conf_sub = node.subscription::<msg::ConflictStatus>(CONFLICTS, DEPTH)?;
    let ref_sub = node.subscription::<msg::ReferencePath>(REFERENCE_PATH, DEPTH)?;
    let intent_sub = node.subscription::<msg::Intent>(FLEET_INTENT, intent_depth(c.fleet.len()))?;
    let out_pub = node.publisher::<msg::HeadingRateCommand>(CMD_DMPC, DEPTH)?;
    let mut stage = DmpcStage::new(
        c.uav_id,
        p.dmpc,
        c.vehicle,
        &c.regions,
        p.plos,
        p.policy,
        &p.perception,
    )?;
    let lockstep = c.stepping.mode == SteppingMode::Lockstep;
    let (mut states, mut dets, mut confs, mut refs) = (
        Pending::default(),
        Pending::default(),
        Pending::default(),
        Pending::default(),
    );
    let mut intents = FleetPending::new(c.fleet.clone());
    let mut reference = ReferenceCache::default();
    let mut lp = NodeLoop::new(&node, lockstep);
    let mut clock = StepClock::new(c.stepping.timeout_s);
    let mut last: Option<msg::HeadingRateCommand> = None;
    loop {
        lp.catch_up(confs.newest().map(|(k, _)| k));
        while let Some(k) = lp.next {
            // Realtime: triggered by `conflicts` (it follows `state` of the same step).
            let (state, det, conf, rpath) = if lockstep {
                match (states.get(k), dets.get(k), confs.get(k), refs.get(k)) {
                    (Some(s), Some(d), Some(f), Some(r)) if intents_ready(&intents, k) => {
                        (s, d, f, r)
                    }
                    _ => break,
                }
            } else {
                match (states.newest(), dets.newest(), confs.get(k), refs.newest()) {
                    (Some((_, s)), Some((_, d)), Some(f), Some((_, r))) => (s, d, f, r),
                    _ => break,
                }
            };
            let state: &msg::UavState = state;
            let own = convert::uav_state(&state.pose);
            let objects = convert::obstacles(det)?;
            let status = convert::conflict_status(conf)?;
            let path = reference.get(rpath, ref_sub.topic())?;
            let fleet = intents_for(&intents, k, lockstep, intent_sub.topic())?;
            let cmd = stage.step(k, &own, state.heading_rate, &status, path, &fleet, &objects);
            let m = convert::command_msg(c.uav_id, k, period, &cmd);
            out_pub.publish_async(m.clone()).await?;
            last = Some(m);
            lp.done(k);
            confs.prune_before(k + 1);
            if lockstep {
                states.prune_before(k + 1);
                dets.prune_before(k + 1);
                refs.prune_before(k + 1);
                intents.prune_before(k);
            }
        }
        tokio::select! {
            _ = lp.shutdown.wait() => break,
            m = state_sub.recv() => {
                let m = m?;
                if lp.accepts(m.step) { lp.started(m.step, &mut clock); states.insert(m.step, m); }
            }
            m = det_sub.recv() => {
                let m = m?;
                if lp.accepts(m.step) { lp.started(m.step, &mut clock); dets.insert(m.step, m); }
            }
            m = conf_sub.recv() => {
                let m = m?;
                if lp.is_repeat(m.step) {
                    if let Some(s) = &last { out_pub.publish_async(s.clone()).await?; }
                } else if lp.accepts(m.step) {
                    lp.started(m.step, &mut clock);
                    confs.insert(m.step, m);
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
                if !confs.has(k) { missing.push(conf_sub.topic().to_string()); }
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
    drop((state_sub, det_sub, conf_sub, ref_sub, intent_sub, out_pub));
    node.shutdown().await;
    Ok(())
}
