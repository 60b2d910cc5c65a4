//! `hcas replay --node`: a per-UAV node's step run over its recorded inputs, fed from
//! a bag instead of DDS through the same declaration and [`Inbox`] as the live node
//! (lockstep, every input checked as the live node checks it), each step's outputs
//! compared with the recorded ones.
//!
//! A topic recorded once per change (`reference_path`,
//! [`crate::messages::Stamped::RECORDED_ON_CHANGE`]) is given, and compared, at every
//! step as the live node published it: the newest recorded message of that step or
//! before, restamped ([`crate::messages::Stamped::in_force_at`]); a bag that recorded
//! it every step reads the same. `reference_revision`, which recordings leave out by
//! default, is rebuilt where the bag lacks it: at each step, the revision of the
//! `reference_path` in force ([`crate::messages::revision_in_force`]).
//!
//! Older bags, of planners that published `reference_path` every step, replay as
//! newer ones: a recorded repeat of the revision in force is not an output the
//! replayed planner must publish again.
//!
//! A step of the run that cannot be compared is skipped and named with its reason: an
//! input of it not recorded (or recorded but rejected), or an output of it not
//! recorded. The node then goes on with the next step, as a live node whose input
//! never came would not, so steps after a skip are compared against a node that
//! missed one step.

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
use crate::host::{Inbox, Offer, Outputs, StepNode, Stepping};
use crate::messages::{decode_cdr, recorded_on_change, revision_in_force, Message};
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
    /// The steps the run flew (`hcas_run`): a message stamped later is not of the run.
    pub steps: u64,
    /// The run's intent link (its parameter files and overrides) and seed.
    pub comm: hcas_stack::comm::CommParams,
    pub seed: u64,
}

/// What `replay --node` found.
#[derive(Debug, Clone, Default)]
pub struct NodeReplay {
    /// Steps replayed whose every output was compared with its recorded message.
    pub compared: u64,
    /// `(step, why)` of each step up to the last recorded first output that was not
    /// compared, in step order.
    pub skipped: Vec<(u64, String)>,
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
    let common = UavCommon::of_run(
        run.uav,
        run.fleet.clone(),
        &run.params,
        stepping,
        run.comm,
        run.seed,
    );
    let period_s = common.vehicle.period_s;
    let u = &run.params;
    match kind {
        NodeKind::SensingSim => {
            bail!("sensing_sim drives the run: it has no recorded inputs to replay")
        }
        NodeKind::PathPlanner => {
            let path = run.path.clone().ok_or_else(|| {
                anyhow!("path_planner needs the run's scenario (its reference path)")
            })?;
            let params = PlannerNodeParams::of_run(common, path, u);
            replay::<PathPlannerNode>(&params, run, period_s)
        }
        NodeKind::ConflictDetector => {
            replay::<ConflictDetectorNode>(&DetectorNodeParams::of_run(common, u), run, period_s)
        }
        NodeKind::DmpcController => {
            replay::<DmpcControllerNode>(&DmpcNodeParams::of_run(common, u), run, period_s)
        }
        NodeKind::ReactiveGuard => {
            replay::<ReactiveGuardNode>(&ReactiveNodeParams::of_run(common, u), run, period_s)
        }
        NodeKind::Arbiter => {
            replay::<ArbiterNode>(&ArbiterNodeParams::of_run(common, u), run, period_s)
        }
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

/// The recorded messages of one UAV on `topics` (steps up to the run's last), by topic
/// index and step: of each step the first copy a node would take (that passes
/// [`crate::messages::AnyMessage::check`]), else the first.
fn recorded_by_step(
    run: &RecordedRun<'_>,
    topics: &[String],
) -> Result<Vec<BTreeMap<u64, Message>>> {
    let mut by_step: Vec<BTreeMap<u64, Message>> = vec![BTreeMap::new(); topics.len()];
    // A topic the bag lacks has no messages (a `reference_revision` is rebuilt).
    let names: Vec<&str> = topics
        .iter()
        .map(String::as_str)
        .filter(|t| run.bag.channel(t).is_some())
        .collect();
    for m in run.bag.messages(Some(&names))? {
        let m = m?;
        // A topic may be asked for twice (`reference_path`, and the revisions rebuilt
        // from it).
        let wanted: Vec<usize> = (0..topics.len())
            .filter(|&i| topics[i] == m.channel.topic)
            .collect();
        if wanted.is_empty() {
            continue;
        }
        let msg = decode(
            run.bag.path(),
            &m.channel.topic,
            &m.channel.type_name,
            &m.data,
        )?;
        let Some(key) = msg
            .step_key()
            .filter(|k| k.uav_id == run.uav && k.step <= run.steps)
        else {
            continue;
        };
        for i in wanted {
            match by_step[i].entry(key.step) {
                std::collections::btree_map::Entry::Vacant(e) => {
                    e.insert(msg.clone());
                }
                std::collections::btree_map::Entry::Occupied(mut e) => {
                    if e.get().check().is_err() && msg.check().is_ok() {
                        e.insert(msg.clone());
                    }
                }
            }
        }
    }
    Ok(by_step)
}

/// The message in force at step `k` of a topic recorded once per change: the newest
/// recorded at k or before, as published at k.
fn in_force(recorded: &BTreeMap<u64, Message>, k: u64, period_s: f64) -> Option<Message> {
    let (&step, m) = recorded.range(..=k).next_back()?;
    if step == k {
        Some(m.clone())
    } else {
        m.in_force_at(k, period_s)
    }
}

/// The `reference_revision` of step `k` rebuilt from `paths`, the recorded
/// `reference_path` messages of the UAV by step.
fn derived_revision(paths: &BTreeMap<u64, Message>, k: u64, period_s: f64) -> Option<Message> {
    let (_, m) = paths.range(..=k).next_back()?;
    let path = m.as_any().downcast_ref::<hcas_msgs::msg::ReferencePath>()?;
    Some(std::sync::Arc::new(revision_in_force(path, k, period_s)) as Message)
}

/// Whether the bag lacks `topic`, a `reference_revision` topic the replay then
/// rebuilds ([`derived_revision`]).
fn rebuilt(run: &RecordedRun<'_>, topic: &str, type_name: &str) -> bool {
    type_name == <hcas_msgs::msg::ReferenceRevision as hcas_msgs::RosMessage>::TYPE_NAME
        && run.bag.channel(topic).is_none_or(|c| c.message_count == 0)
}

fn replay<N: StepNode>(
    params: &N::Params,
    run: &RecordedRun<'_>,
    period_s: f64,
) -> Result<NodeReplay> {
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
    let inbox = Inbox::new(spec, stepping, run.uav, run.fleet.clone(), names.clone())?;
    // The recorded outputs of this UAV, by output and step (first copy of each).
    let out_names: Vec<String> = spec
        .outputs
        .iter()
        .map(|o| recorded_topic(run.uav, o.topic))
        .collect();
    let out_on_change: Vec<bool> = spec
        .outputs
        .iter()
        .map(|o| recorded_on_change(o.type_name))
        .collect();
    let out_rebuilt: Vec<bool> = spec
        .outputs
        .iter()
        .zip(&out_names)
        .map(|(o, n)| rebuilt(run, n, o.type_name))
        .collect();
    let recorded = recorded_by_step(run, &out_names)?;
    // The steps to compare: up to the last with a recorded first output published
    // every step.
    let first = (0..out_on_change.len())
        .position(|i| !out_on_change[i] && !out_rebuilt[i])
        .unwrap_or(0);
    let Some(&last) = recorded[first].keys().next_back() else {
        bail!(
            "{}: no {} of UAV {} recorded: nothing to compare",
            bag_path.display(),
            out_names[first],
            run.uav
        );
    };
    // The inputs recorded once per change, all read first: each step gets the one in
    // force. A `reference_revision` the bag lacks is rebuilt from the same UAV's
    // `reference_path`.
    let on_change: Vec<usize> = (0..spec.inputs.len())
        .filter(|&i| {
            let t = spec.inputs[i].type_name;
            recorded_on_change(t) || rebuilt(run, &names[i], t)
        })
        .collect();
    let source = |i: usize| {
        if recorded_on_change(spec.inputs[i].type_name) {
            names[i].clone()
        } else {
            recorded_topic(run.uav, crate::topics::REFERENCE_PATH)
        }
    };
    let on_change_names: Vec<String> = on_change.iter().map(|&i| source(i)).collect();
    let on_change_inputs = recorded_by_step(run, &on_change_names)?
        .into_iter()
        .zip(&on_change)
        .map(|(by_step, &input)| OnChangeInput {
            input,
            rebuilt: !recorded_on_change(spec.inputs[input].type_name),
            by_step,
            next: 0,
        })
        .collect();
    let mut r = Replay {
        node: N::new(params)?,
        inbox,
        now: Instant::now(),
        last,
        bag_path,
        period_s,
        recorded,
        out_on_change,
        out_rebuilt,
        out_names,
        on_change_inputs,
        rejected: BTreeMap::new(),
        out: NodeReplay::default(),
    };
    let topics: Vec<&str> = names
        .iter()
        .enumerate()
        .filter(|(i, _)| !on_change.contains(i))
        .map(|(_, n)| n.as_str())
        .collect();
    // The inputs in recorded order, each step run as soon as its inputs are in, as
    // the live node does (offered all at once, most would be steps far ahead).
    for m in run.bag.messages(Some(&topics))? {
        let m = m?;
        let Some(i) = names.iter().position(|n| *n == m.channel.topic) else {
            continue;
        };
        let msg = decode(bag_path, &m.channel.topic, &m.channel.type_name, &m.data)?;
        let Some(step) = msg.step_key().map(|k| k.step) else {
            continue;
        };
        if step > run.steps {
            r.reject(
                step,
                format!(
                    "{} step {step}: past the run's last step {}",
                    m.channel.topic, run.steps
                ),
            );
            continue;
        }
        r.offer_on_change_until(step)?;
        r.offer(i, msg, step)?;
        r.run_ready()?;
    }
    r.offer_on_change_until(last)?;
    r.run_ready()?;
    // Steps left without an input: skipped, the later ones run.
    while r.inbox.next_step().is_some_and(|k| k <= r.last) {
        r.skip()?;
    }
    Ok(r.out)
}

/// An input recorded once per change, given step by step.
struct OnChangeInput {
    input: usize,
    /// A `reference_revision` rebuilt from `by_step`, the recorded `reference_path`.
    rebuilt: bool,
    by_step: BTreeMap<u64, Message>,
    /// The next step to give it for.
    next: u64,
}

/// The state of one replay.
struct Replay<'a, N: StepNode> {
    node: N,
    inbox: Inbox,
    now: Instant,
    /// The last step to run.
    last: u64,
    bag_path: &'a Path,
    period_s: f64,
    recorded: Vec<BTreeMap<u64, Message>>,
    /// By output: recorded once per change.
    out_on_change: Vec<bool>,
    /// By output: a `reference_revision` the bag lacks, rebuilt.
    out_rebuilt: Vec<bool>,
    out_names: Vec<String>,
    on_change_inputs: Vec<OnChangeInput>,
    /// Recorded inputs the node would not take, by step: the first reason of each.
    rejected: BTreeMap<u64, String>,
    out: NodeReplay,
}

impl<N: StepNode> Replay<'_, N> {
    fn reject(&mut self, step: u64, why: String) {
        self.rejected.entry(step).or_insert(why);
    }

    /// Offers input `i`'s message of `step` (the first copy of each step is kept:
    /// later ones are lockstep resends).
    fn offer(&mut self, i: usize, msg: Message, step: u64) -> Result<()> {
        let offer = loop {
            match self.inbox.offer(i, msg.clone(), self.now) {
                // The step waited for got no input for MAX_STEPS_AHEAD steps: it
                // never will. (Steps are at most run.steps: this ends.)
                Offer::TooFarAhead(_) if self.inbox.next_step().is_some_and(|k| k <= self.last) => {
                    self.skip()?
                }
                offer => break offer,
            }
        };
        if let Some(reason) = offer.rejection() {
            let detail = match &offer {
                Offer::Invalid(e) => e.to_string(),
                _ => reason.to_string(),
            };
            let topic = self.inbox.name(i).to_string();
            self.reject(step, format!("{topic} step {step}: {detail}"));
        }
        Ok(())
    }

    /// Offers each input recorded once per change for every step up to `step`.
    fn offer_on_change_until(&mut self, step: u64) -> Result<()> {
        for j in 0..self.on_change_inputs.len() {
            while self.on_change_inputs[j].next <= step {
                let c = &mut self.on_change_inputs[j];
                let (input, k) = (c.input, c.next);
                c.next += 1;
                let m = if c.rebuilt {
                    derived_revision(&c.by_step, k, self.period_s)
                } else {
                    in_force(&c.by_step, k, self.period_s)
                };
                if let Some(m) = m {
                    self.offer(input, m, k)?;
                }
            }
        }
        Ok(())
    }

    /// Runs every step whose inputs are in, comparing its outputs.
    fn run_ready(&mut self) -> Result<()> {
        while let Some(k) = self.inbox.ready(self.now).filter(|&k| k <= self.last) {
            let outputs = self
                .node
                .step(&self.inbox.inputs(k, None))
                .with_context(|| format!("{}: step {k}", self.bag_path.display()))?;
            self.compare(k, &outputs)?;
            self.inbox.done(k, outputs, self.now);
        }
        Ok(())
    }

    /// Compares step k's outputs with the recorded ones, or skips the step when one
    /// is not recorded.
    fn compare(&mut self, k: u64, outputs: &Outputs) -> Result<()> {
        let spec = N::SPEC;
        let mut pairs = Vec::new();
        let mut unrecorded = Vec::new();
        for (topic, replayed) in outputs.iter() {
            let i = spec
                .output(topic)
                .ok_or_else(|| anyhow!("{}: output {topic} is not declared", spec.name))?;
            let rec = if self.out_on_change[i] {
                in_force(&self.recorded[i], k, self.period_s)
            } else if self.out_rebuilt[i] {
                let paths = (0..spec.outputs.len()).find(|&j| self.out_on_change[j]);
                paths.and_then(|j| derived_revision(&self.recorded[j], k, self.period_s))
            } else {
                self.recorded[i].get(&k).cloned()
            };
            match rec {
                Some(rec) => pairs.push((i, rec, replayed)),
                None => unrecorded.push(self.out_names[i].as_str()),
            }
        }
        if !unrecorded.is_empty() {
            self.out
                .skipped
                .push((k, format!("no {} recorded", unrecorded.join(", "))));
            return Ok(());
        }
        let published: Vec<usize> = pairs.iter().map(|(i, ..)| *i).collect();
        let difference = pairs
            .iter()
            .find_map(|(i, rec, replayed)| {
                diff_value(
                    "",
                    &used_fields(rec.to_json()),
                    &used_fields(replayed.to_json()),
                )
                .map(|d| format!("{} {d}", self.out_names[*i]))
            })
            .or_else(|| {
                (0..self.recorded.len())
                    .find(|&i| !published.contains(&i) && self.recorded_new(i, k))
                    .map(|i| format!("{}: recorded a message, replayed none", self.out_names[i]))
            });
        if let Some(d) = difference {
            self.out.differences.push((k, d));
        }
        self.out.compared += 1;
        Ok(())
    }

    /// Whether output `i` recorded a message of step `k` that the node had to publish:
    /// any, but for a topic recorded once per change only a new revision (older bags
    /// recorded the revision in force every step).
    fn recorded_new(&self, i: usize, k: u64) -> bool {
        let Some(m) = self.recorded[i].get(&k) else {
            return false;
        };
        if !self.out_on_change[i] {
            return true;
        }
        let before = k
            .checked_sub(1)
            .and_then(|b| self.recorded[i].range(..=b).next_back());
        before.is_none_or(|(_, b)| b.revision() != m.revision())
    }

    /// Skips the step waited for (an input of it is missing), then runs what is ready.
    fn skip(&mut self) -> Result<()> {
        let Some(k) = self.inbox.next_step() else {
            return Ok(());
        };
        let why = match self.rejected.get(&k) {
            Some(r) => format!(
                "no {} recorded; rejected: {r}",
                self.inbox.missing(k).join(", ")
            ),
            None => format!("no {} recorded", self.inbox.missing(k).join(", ")),
        };
        self.out.skipped.push((k, why));
        self.inbox.done(k, Outputs::default(), self.now);
        self.run_ready()
    }
}

/// A message as JSON without the fields no node reads: those of a command that is
/// not `valid` (`heading_rate` and the plan, unused by HeadingRateCommand.msg's
/// definition; older bags, the committed sample among them, carry the reactive
/// layer's straight roll-out there, where it now answers an empty plan).
fn used_fields(mut m: serde_json::Value) -> serde_json::Value {
    use serde_json::Value;
    if let Value::Object(fields) = &mut m {
        if fields.get("valid") == Some(&Value::Bool(false)) && fields.contains_key("controls") {
            for unused in ["heading_rate", "predicted", "controls"] {
                fields.remove(unused);
            }
        }
    }
    m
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
