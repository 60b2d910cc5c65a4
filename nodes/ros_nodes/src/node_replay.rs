//! `hcas replay --node`: a per-UAV node's step run over its recorded inputs, fed from
//! a bag instead of DDS through the same declaration and [`Inbox`] as the live node
//! (lockstep), each step's outputs compared with the recorded ones.

use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{anyhow, bail, Context, Result};
use hcas_bag::{uav_topic, Bag};
use hcas_core::path::ClosedPath;
use hcas_stack::fleet_params::{SteppingMode, SteppingParams, UavParams};

use crate::arbiter::ArbiterNode;
use crate::conflict_detector::ConflictDetectorNode;
use crate::dmpc_controller::DmpcControllerNode;
use crate::host::{Inbox, StepNode, Stepping};
use crate::messages::{decode_cdr, Message};
use crate::params::{
    ArbiterNodeParams, DetectorNodeParams, DmpcNodeParams, PlannerNodeParams, ReactiveNodeParams,
    UavCommon,
};
use crate::path_planner::PathPlannerNode;
use crate::reactive_guard::ReactiveGuardNode;
use crate::NodeKind;

/// The run a bag holds, as a replayed node needs it.
pub struct RecordedRun<'a> {
    pub bag: &'a Bag,
    /// The UAV whose node is replayed.
    pub uav: u32,
    /// The run's UAV ids, in scenario order.
    pub fleet: Vec<u32>,
    /// That UAV's parameters (the run's files and overrides).
    pub params: UavParams,
    /// Its original reference path (needed by `path_planner` only).
    pub path: Option<ClosedPath>,
}

/// What `replay --node` found.
#[derive(Debug, Clone, Default)]
pub struct NodeReplay {
    /// Steps replayed and compared.
    pub steps: u64,
    /// `(step, "topic field: recorded …, replayed …")` of each differing step.
    pub differences: Vec<(u64, String)>,
}

/// Replays node `kind` of `run.uav` over the bag (see the module docs).
pub fn replay_node(kind: NodeKind, run: &RecordedRun<'_>) -> Result<NodeReplay> {
    let stepping = SteppingParams {
        mode: SteppingMode::Lockstep,
        timeout_s: 1.0,
        deadline_s: 1.0,
        wait_for_recorder: false,
    };
    let common = UavCommon::of_run(run.uav, run.fleet.clone(), &run.params, stepping);
    let u = &run.params;
    match kind {
        NodeKind::SensingSim => {
            bail!("sensing_sim drives the run: it has no recorded inputs to replay")
        }
        NodeKind::PathPlanner => {
            let path = run.path.clone().ok_or_else(|| {
                anyhow!("path_planner needs the run's scenario (its reference path)")
            })?;
            replay::<PathPlannerNode>(&PlannerNodeParams::of_run(common, path, u), run)
        }
        NodeKind::ConflictDetector => {
            replay::<ConflictDetectorNode>(&DetectorNodeParams::of_run(common, u), run)
        }
        NodeKind::DmpcController => {
            replay::<DmpcControllerNode>(&DmpcNodeParams::of_run(common, u), run)
        }
        NodeKind::ReactiveGuard => {
            replay::<ReactiveGuardNode>(&ReactiveNodeParams::of_run(common, u), run)
        }
        NodeKind::Arbiter => replay::<ArbiterNode>(&ArbiterNodeParams::of_run(common, u), run),
    }
}

/// A node's topic as recorded: absolute, or in its UAV's namespace.
fn recorded_topic(uav: u32, topic: &str) -> String {
    if topic.starts_with('/') {
        topic.to_string()
    } else {
        uav_topic(uav, topic)
    }
}

fn decode(bag_path: &Path, topic: &str, type_name: &str, data: &[u8]) -> Result<Message> {
    decode_cdr(type_name, data)
        .ok_or_else(|| {
            anyhow!(
                "{}: {topic} has type {type_name}, which hcas does not read",
                bag_path.display()
            )
        })?
        .map_err(|e| {
            anyhow!(
                "{}: a {type_name} message on {topic}: {e}",
                bag_path.display()
            )
        })
}

fn replay<N: StepNode>(params: &N::Params, run: &RecordedRun<'_>) -> Result<NodeReplay> {
    let spec = N::SPEC;
    let bag_path = run.bag.path();
    let names: Vec<String> = spec
        .inputs
        .iter()
        .map(|i| recorded_topic(run.uav, i.topic))
        .collect();
    let stepping = Stepping {
        lockstep: true,
        timeout: Duration::from_secs(1),
        deadline: Duration::from_secs(1),
    };
    let mut inbox = Inbox::new(spec, stepping, run.uav, run.fleet.clone(), names.clone())?;
    let now = Instant::now();
    // The recorded outputs of this UAV, by output and step (first copy of each).
    let mut recorded: Vec<BTreeMap<u64, Message>> = vec![BTreeMap::new(); spec.outputs.len()];
    let out_names: Vec<String> = spec
        .outputs
        .iter()
        .map(|o| recorded_topic(run.uav, o.topic))
        .collect();
    let out_topics: Vec<&str> = out_names.iter().map(String::as_str).collect();
    for m in run.bag.messages(Some(&out_topics))? {
        let m = m?;
        let Some(i) = out_names.iter().position(|n| *n == m.channel.topic) else {
            continue;
        };
        let msg = decode(bag_path, &m.channel.topic, &m.channel.type_name, &m.data)?;
        if let Some(key) = msg.step_key().filter(|k| k.uav_id == run.uav) {
            recorded[i].entry(key.step).or_insert(msg);
        }
    }
    // Steps the node ran: those with a recorded first output.
    let ran = &recorded[0];
    let Some(&last) = ran.keys().next_back() else {
        bail!(
            "{}: no {} of UAV {} recorded: nothing to compare",
            bag_path.display(),
            out_names[0],
            run.uav
        );
    };
    let mut node = N::new(params)?;
    let mut out = NodeReplay::default();
    // Recorded inputs the node would not take, by step: the first reason of each.
    let mut rejected: BTreeMap<u64, String> = BTreeMap::new();
    let topics: Vec<&str> = names.iter().map(String::as_str).collect();
    // The inputs in recorded order, each step run as soon as its inputs are in, as
    // the live node does (offered all at once, most would be steps far ahead).
    for m in run.bag.messages(Some(&topics))? {
        let m = m?;
        let Some(i) = names.iter().position(|n| *n == m.channel.topic) else {
            continue;
        };
        let msg = decode(bag_path, &m.channel.topic, &m.channel.type_name, &m.data)?;
        let step = msg.step_key().map(|k| k.step);
        // The first copy of each step is kept: later ones are lockstep resends.
        let offer = inbox.offer(i, msg, now);
        if let (Some(reason), Some(step)) = (offer.rejection(), step) {
            let detail = match &offer {
                crate::host::Offer::Invalid(e) => e.to_string(),
                _ => reason.to_string(),
            };
            rejected
                .entry(step)
                .or_insert_with(|| format!("{} step {step}: {detail}", m.channel.topic));
        }
        while let Some(k) = inbox.ready(now).filter(|&k| k <= last) {
            let outputs = node
                .step(&inbox.inputs(k, None))
                .with_context(|| format!("{}: step {k}", bag_path.display()))?;
            if ran.contains_key(&k) {
                for (topic, replayed) in outputs.iter() {
                    let i = spec
                        .output(topic)
                        .ok_or_else(|| anyhow!("{}: output {topic} is not declared", spec.name))?;
                    let rec = recorded[i].get(&k).ok_or_else(|| {
                        anyhow!(
                            "{}: {} has no message of UAV {} step {k}",
                            bag_path.display(),
                            out_names[i],
                            run.uav
                        )
                    })?;
                    if let Some(d) = diff_value("", &rec.to_json(), &replayed.to_json()) {
                        out.differences.push((k, format!("{} {d}", out_names[i])));
                        break;
                    }
                }
                out.steps += 1;
            }
            inbox.done(k, outputs, now);
        }
    }
    if let Some(k) = inbox
        .next_step()
        .filter(|&k| ran.range(k..).next().is_some())
    {
        let why = rejected
            .get(&k)
            .map_or(String::new(), |r| format!(" (rejected: {r})"));
        bail!(
            "{}: step {k} cannot be replayed: no message on {} for it{why}",
            bag_path.display(),
            inbox.missing(k).join(", ")
        );
    }
    Ok(out)
}

/// The first field where two messages (as JSON) differ, as `field: recorded X,
/// replayed Y`; `solve_time`, the wall-clock solve duration, is left out.
fn diff_value(at: &str, a: &serde_json::Value, b: &serde_json::Value) -> Option<String> {
    use serde_json::Value;
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (k, va) in x {
                if k == "solve_time" {
                    continue;
                }
                let field = if at.is_empty() {
                    k.clone()
                } else {
                    format!("{at}.{k}")
                };
                match y.get(k) {
                    Some(vb) => {
                        if let Some(d) = diff_value(&field, va, vb) {
                            return Some(d);
                        }
                    }
                    None => return Some(format!("{field}: recorded {va}, replayed nothing")),
                }
            }
            None
        }
        (Value::Array(x), Value::Array(y)) => {
            for (i, (va, vb)) in x.iter().zip(y).enumerate() {
                if let Some(d) = diff_value(&format!("{at}[{i}]"), va, vb) {
                    return Some(d);
                }
            }
            (x.len() != y.len())
                .then(|| format!("{at}: recorded {} elements, replayed {}", x.len(), y.len()))
        }
        _ => (a != b).then(|| format!("{at}: recorded {a}, replayed {b}")),
    }
}
