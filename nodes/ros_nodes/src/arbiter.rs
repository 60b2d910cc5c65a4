//! The `arbiter` node: [`hcas_stack::stack::ArbiterStage`] over DDS.
//!
//! Subscribes `state`, `conflicts`, `cmd/track`, `cmd/dmpc`, `cmd/reactive`;
//! publishes `cmd` and `/fleet/intent`. Lockstep: step k runs once all five of k
//! are in. Realtime: `stepping.deadline_s` after `state` of k (or as soon as all
//! five are in) it decides with what answered: a missing layer counts as invalid,
//! so the policy falls back to the next (a missing `conflicts` or `cmd/track` is
//! replaced by the newest one received). A resent `state` makes it publish again
//! what neighbours may still lack ([`RecentOutputs`]).

use anyhow::Result;
use hcas_core::{Layer, LayerCommand};
use hcas_msgs::msg;
use hcas_ros::{ros_debug, ros_warn, RosNode};
use hcas_stack::convert;
use hcas_stack::fleet_params::SteppingMode;
use hcas_stack::stack::{ArbiterInputs, ArbiterStage};

use crate::lockstep::{Pending, RecentOutputs, StepClock};
use crate::params::ArbiterNodeParams;
use crate::topics::{
    intent_depth, CMD, CMD_DMPC, CMD_REACTIVE, CMD_TRACK, CONFLICTS, DEPTH, FLEET_INTENT, STATE,
};
use crate::{missing_error, NodeLoop};

pub async fn run(mut node: RosNode<ArbiterNodeParams>) -> Result<()> {
    let p = node.params();
    let c = &p.common;
    let period = c.vehicle.period_s;
    let state_sub = node.subscription::<msg::UavState>(STATE, DEPTH)?;
    let conf_sub = node.subscription::<msg::ConflictStatus>(CONFLICTS, DEPTH)?;
    let track_sub = node.subscription::<msg::HeadingRateCommand>(CMD_TRACK, DEPTH)?;
    let dmpc_sub = node.subscription::<msg::HeadingRateCommand>(CMD_DMPC, DEPTH)?;
    let reactive_sub = node.subscription::<msg::HeadingRateCommand>(CMD_REACTIVE, DEPTH)?;
    let cmd_pub = node.publisher::<msg::HeadingRateCommand>(CMD, DEPTH)?;
    let intent_pub = node.publisher::<msg::Intent>(FLEET_INTENT, intent_depth(c.fleet.len()))?;
    let stage = ArbiterStage::new(c.uav_id, p.policy, c.vehicle);
    let lockstep = c.stepping.mode == SteppingMode::Lockstep;
    let log = node.logger();
    let (mut states, mut confs, mut tracks, mut dmpcs, mut reactives) = (
        Pending::default(),
        Pending::default(),
        Pending::default(),
        Pending::default(),
        Pending::default(),
    );
    let mut lp = NodeLoop::new(&node, lockstep);
    let mut clock = StepClock::new(c.stepping.timeout_s);
    // Realtime: the step being collected and its deadline.
    let mut deadline: Option<(u64, tokio::time::Instant)> = None;
    let mut recent = RecentOutputs::default();
    let mut fallbacks = 0u64;
    loop {
        lp.catch_up(states.newest().map(|(k, _)| k));
        while let Some(k) = lp.next {
            let Some(state) = states.get(k) else { break };
            let all_in = confs.has(k) && tracks.has(k) && dmpcs.has(k) && reactives.has(k);
            if !all_in {
                if lockstep {
                    break;
                }
                match deadline {
                    Some((d, at)) if d == k && tokio::time::Instant::now() >= at => {}
                    Some((d, _)) if d == k => break,
                    _ => {
                        deadline = Some((
                            k,
                            tokio::time::Instant::now()
                                + std::time::Duration::from_secs_f64(c.stepping.deadline_s),
                        ));
                        break;
                    }
                }
            }
            let state: &msg::UavState = state;
            let own = convert::uav_state(&state.pose);
            let status = match confs.get(k).or(confs.newest().map(|(_, m)| m)) {
                Some(m) => convert::conflict_status(m)?,
                None => Default::default(),
            };
            let track = match tracks.get(k).or(tracks.newest().map(|(_, m)| m)) {
                Some(m) => convert::command(m)?,
                None => LayerCommand::idle(Layer::Track),
            };
            let layer = |m: Option<&msg::HeadingRateCommand>, l: Layer| -> Result<LayerCommand> {
                Ok(match m {
                    Some(m) => convert::command(m)?,
                    None => LayerCommand::idle(l),
                })
            };
            let dmpc = layer(dmpcs.get(k), Layer::Dmpc)?;
            let reactive = layer(reactives.get(k), Layer::Reactive)?;
            if !all_in {
                ros_debug!(
                    log,
                    "step {k}: deadline passed, deciding without {}",
                    [
                        (!confs.has(k), "conflicts"),
                        (!tracks.has(k), "cmd/track"),
                        (!dmpcs.has(k), "cmd/dmpc"),
                        (!reactives.has(k), "cmd/reactive")
                    ]
                    .iter()
                    .filter(|(m, _)| *m)
                    .map(|(_, n)| *n)
                    .collect::<Vec<_>>()
                    .join(", ")
                );
            }
            let (decision, intent) = stage.step(
                k,
                &own,
                &ArbiterInputs {
                    status: &status,
                    track: &track,
                    dmpc: &dmpc,
                    reactive: &reactive,
                },
            );
            if decision.fallbacks > 0 {
                fallbacks += 1;
            }
            let cmd = convert::command_msg(c.uav_id, k, period, &decision.command);
            let intent = convert::intent_msg(&intent, decision.command.heading_rate_rad_s);
            // The intent first: neighbours need it at k+1, which starts once the
            // simulator has every cmd of k.
            intent_pub.publish_async(intent.clone()).await?;
            cmd_pub.publish_async(cmd.clone()).await?;
            recent.push(k, cmd, intent);
            lp.done(k);
            deadline = None;
            let keep = if lockstep { k + 1 } else { k };
            confs.prune_before(keep);
            for q in [&mut tracks, &mut dmpcs, &mut reactives] {
                q.prune_before(keep);
            }
            states.prune_before(k + 1);
        }
        let realtime_deadline = deadline.map(|(_, at)| at);
        tokio::select! {
            _ = lp.shutdown.wait() => break,
            m = state_sub.recv() => {
                let m = m?;
                // A resend: of the step done, or of the one waited for (its state in).
                if lp.is_repeat(m.step) || (lockstep && states.has(m.step)) {
                    let (cmd, intents) = recent.for_resend(m.step);
                    for intent in intents {
                        intent_pub.publish_async(intent.clone()).await?;
                    }
                    if let Some(cmd) = cmd {
                        cmd_pub.publish_async(cmd.clone()).await?;
                    }
                } else if lp.accepts(m.step) {
                    lp.started(m.step, &mut clock);
                    states.insert(m.step, m);
                }
            }
            m = conf_sub.recv() => {
                let m = m?;
                if lp.accepts(m.step) { lp.started(m.step, &mut clock); confs.insert(m.step, m); }
            }
            m = track_sub.recv() => {
                let m = m?;
                if lp.accepts(m.step) { lp.started(m.step, &mut clock); tracks.insert(m.step, m); }
            }
            m = dmpc_sub.recv() => {
                let m = m?;
                if lp.accepts(m.step) { lp.started(m.step, &mut clock); dmpcs.insert(m.step, m); }
            }
            m = reactive_sub.recv() => {
                let m = m?;
                if lp.accepts(m.step) { lp.started(m.step, &mut clock); reactives.insert(m.step, m); }
            }
            _ = tokio::time::sleep_until(realtime_deadline.unwrap_or_else(tokio::time::Instant::now)), if realtime_deadline.is_some() => {}
            _ = tokio::time::sleep_until(clock.deadline()), if lp.waiting() => {
                let k = lp.next.unwrap_or(0);
                let mut missing = Vec::new();
                if !states.has(k) { missing.push(state_sub.topic()); }
                if !confs.has(k) { missing.push(conf_sub.topic()); }
                if !tracks.has(k) { missing.push(track_sub.topic()); }
                if !dmpcs.has(k) { missing.push(dmpc_sub.topic()); }
                if !reactives.has(k) { missing.push(reactive_sub.topic()); }
                return Err(missing_error(&lp, &missing, k, clock.timeout_s()));
            }
        }
    }
    if fallbacks > 0 {
        ros_warn!(log, "{fallbacks} steps fell back to a lower-priority layer");
    }
    hcas_ros::logging::shutting_down();
    drop((
        state_sub,
        conf_sub,
        track_sub,
        dmpc_sub,
        reactive_sub,
        cmd_pub,
        intent_pub,
    ));
    node.shutdown().await;
    Ok(())
}
