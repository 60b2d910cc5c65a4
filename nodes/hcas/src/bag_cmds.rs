//! The bag side of the CLI: the in-process recorder of `hcas simulate`, `hcas
//! report`, `hcas replay` (over DDS) and `hcas replay --node` (a layer's recorded
//! inputs through its stage, compared with its recorded outputs).

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{anyhow, bail, Context, Result};
use hcas_bag::{report, run_frames, uav_topic, Bag, BagOptions, BagSummary, BagWriter, RunInfo};
use hcas_core::intent::Intent;
use hcas_core::path::ClosedPath;
use hcas_core::regions::RegionParams;
use hcas_core::scenario::{Scenario, ScenarioFile};
use hcas_core::ObjectSnapshot;
use hcas_experiment::run::{RunObserver, StepRecord};
use hcas_experiment::table;
use hcas_msgs::msg;
use hcas_msgs::RosMessage;
use hcas_ros_nodes::recorder::{fleet_topics, RecordTopic};
use hcas_ros_nodes::topics;
use hcas_ros_nodes::viz::{fleet_markers, reference_marker, UavView};
use hcas_stack::convert;
use hcas_stack::sim::UavObservation;
use hcas_stack::stack::{
    ArbiterInputs, ArbiterStage, DetectorStage, DmpcStage, PlannerStage, ReactiveStage,
};
use hcas_stack::{FleetParams, Policy};

use crate::inputs::InputFiles;

/// Writes what the DDS nodes would publish during an in-process run into a bag: the
/// same topics, schemas, QoS metadata and CDR bytes, log and publish time k·T.
pub struct SimBagRecorder {
    bag: Option<BagWriter>,
    topics: BTreeMap<String, RecordTopic>,
    period_s: f64,
    speed_m_s: f64,
    regions: RegionParams,
    /// Per UAV: the cmd applied at k−1 and the newest reference path (for `/viz`).
    applied: Vec<Option<msg::HeadingRateCommand>>,
    references: Vec<Option<msg::ReferencePath>>,
    pending_references: Vec<Option<msg::ReferencePath>>,
    error: Option<anyhow::Error>,
}

impl SimBagRecorder {
    /// Creates `<dir>/<scenario>-<seed>-<UTC>.mcap` and writes the run info.
    pub fn create(dir: &Path, info: &RunInfo, params: &FleetParams) -> Result<Self> {
        let mut bag = BagWriter::create_in(dir, &info.scenario, info.seed, BagOptions::default())?;
        bag.write_run_info(info)?;
        let list = fleet_topics(&info.uav_ids);
        for t in &list {
            let def = hcas_bag::known_type(t.type_name)
                .ok_or_else(|| anyhow!("no schema for {}", t.type_name))?
                .definition;
            bag.add_channel(&t.topic, t.type_name, def, &t.offered)?;
        }
        let n = info.uav_ids.len();
        Ok(Self {
            bag: Some(bag),
            topics: list.into_iter().map(|t| (t.topic.clone(), t)).collect(),
            period_s: params.sim.vehicle.period_s,
            speed_m_s: params.sim.vehicle.speed_m_s,
            regions: params.sim.regions,
            applied: vec![None; n],
            references: vec![None; n],
            pending_references: vec![None; n],
            error: None,
        })
    }

    fn put<M: RosMessage>(&mut self, topic: &str, step: u64, m: &M) {
        if self.error.is_some() {
            return;
        }
        let t = (step as f64 * self.period_s * 1e9).round() as u64;
        let Some(bag) = self.bag.as_mut() else { return };
        let qos = self
            .topics
            .get(topic)
            .map(|t| t.offered)
            .unwrap_or_default();
        if let Err(e) = bag
            .write(topic, &qos, t, t, m)
            .and_then(|_| bag.flush_if_due())
        {
            self.error = Some(e.into());
        }
    }

    fn sim_outputs(&mut self, k: u64, truth: &[ObjectSnapshot], obs: &[UavObservation]) {
        let t = self.period_s;
        self.put(
            "/clock",
            k,
            &hcas_msgs::rosgraph_msgs::msg::Clock {
                clock: convert::step_time(k, t),
            },
        );
        self.put(
            topics::WORLD_TRUTH,
            k,
            &convert::obstacle_array_msg(0, k, t, truth),
        );
        for o in obs {
            let d = convert::obstacle_array_msg(o.id, k, t, &o.detections);
            self.put(&uav_topic(o.id, topics::DETECTIONS), k, &d);
            let s = convert::uav_state_msg(
                o.id,
                k,
                t,
                &o.state,
                self.speed_m_s,
                o.last_heading_rate_rad_s,
            );
            self.put(&uav_topic(o.id, topics::STATE), k, &s);
        }
    }

    /// Finishes the file (or returns the first error of the run).
    pub fn finish(mut self) -> Result<BagSummary> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        let bag = self
            .bag
            .take()
            .ok_or_else(|| anyhow!("the bag was already finished"))?;
        Ok(bag.finish()?)
    }
}

impl RunObserver for SimBagRecorder {
    fn on_step(&mut self, r: &StepRecord) {
        let (k, t) = (r.step, self.period_s);
        let obs: Vec<UavObservation> = r.uavs.iter().map(|u| u.observation.clone()).collect();
        self.sim_outputs(k, r.truth, &obs);
        // `/viz` as sensing_sim draws it at k: the cmds of k−1, the references it has.
        let header = convert::header(k, t);
        let views: Vec<UavView> = r
            .uavs
            .iter()
            .zip(&self.applied)
            .map(|(u, a)| UavView {
                id: u.id,
                state: u.observation.state,
                applied: a.as_ref(),
            })
            .collect();
        let mut array = fleet_markers(&header, self.speed_m_s, &self.regions, &views, r.truth);
        for (known, newest) in self
            .references
            .iter_mut()
            .zip(self.pending_references.iter_mut())
        {
            if let Some(m) = newest.take() {
                if known.as_ref().is_none_or(|r| r.revision != m.revision) {
                    array.markers.push(reference_marker(&header, &m));
                    *known = Some(m);
                }
            }
        }
        self.put(topics::VIZ, k, &array);
        for (i, u) in r.uavs.iter().enumerate() {
            let o = u.outputs;
            let rp = convert::reference_path_msg(
                u.id,
                k,
                t,
                o.reference_revision,
                o.replanned,
                u.reference,
            );
            self.put(&uav_topic(u.id, topics::REFERENCE_PATH), k, &rp);
            self.put(
                &uav_topic(u.id, topics::CMD_TRACK),
                k,
                &convert::command_msg(u.id, k, t, &o.track),
            );
            self.put(
                &uav_topic(u.id, topics::CONFLICTS),
                k,
                &convert::conflict_status_msg(u.id, k, t, &o.status),
            );
            self.put(
                &uav_topic(u.id, topics::CMD_DMPC),
                k,
                &convert::command_msg(u.id, k, t, &o.dmpc),
            );
            self.put(
                &uav_topic(u.id, topics::CMD_REACTIVE),
                k,
                &convert::command_msg(u.id, k, t, &o.reactive),
            );
            let intent = convert::intent_msg(&o.intent, o.decision.command.heading_rate_rad_s);
            self.put(topics::FLEET_INTENT, k, &intent);
            let cmd = convert::command_msg(u.id, k, t, &o.decision.command);
            self.put(&uav_topic(u.id, topics::CMD), k, &cmd);
            self.applied[i] = Some(cmd);
            self.pending_references[i] = Some(rp);
        }
    }

    fn on_end(&mut self, step: u64, truth: &[ObjectSnapshot], observations: &[UavObservation]) {
        self.sim_outputs(step, truth, observations);
    }
}

/// Opens a bag for reading: finished (`Bag::open`) or, with `recover`, as much of an
/// unfinished one as can be read.
pub fn open_bag(path: &Path, recover: bool) -> Result<Bag> {
    let bag = if recover {
        Bag::recover(path)
    } else {
        Bag::open(path)
    };
    bag.map_err(|e| {
        let hint = if recover {
            ""
        } else {
            "\n(a recording that was killed has no summary: `hcas report --recover` reads its complete chunks)"
        };
        anyhow!("{e}{hint}")
    })
}

/// `hcas report`: the run's metrics table from the bag alone, and optionally its plot.
pub fn report_cmd(path: &Path, plot: Option<&Path>, recover: bool) -> Result<()> {
    let bag = open_bag(path, recover)?;
    let r = report(&bag).map_err(|e| {
        if recover {
            anyhow!("{e}")
        } else {
            anyhow!("{e}\n(an interrupted or killed run: `hcas report --recover` reports the steps it holds)")
        }
    })?;
    let run = &r.run;
    println!(
        "bag {}: scenario {}, policy {}, sensing {}, seed {}, {} steps{}\n",
        path.display(),
        run.scenario,
        run.policy,
        run.sensing,
        run.seed,
        r.frames.saturating_sub(1),
        if r.complete {
            String::new()
        } else {
            format!(
                " (recovered: {} of the run's {} steps{})",
                r.frames.saturating_sub(1),
                run.steps,
                match r.partial_steps {
                    0 => String::new(),
                    n => format!("; {n} later step(s) only partly recorded, left out"),
                }
            )
        }
    );
    print!("{}", table::run_table(&r.metrics));
    if let Some(out) = plot {
        let f = run_frames(&bag).map_err(|e| anyhow!("{e}"))?;
        let paths: Vec<(u32, &ClosedPath)> = f.uav_ids.iter().copied().zip(&f.references).collect();
        crate::plot::write_run(out, &run.scenario, None, &paths, &f.frames, &r.metrics)
            .with_context(|| format!("writing plot {}", out.display()))?;
        println!("\nplot written to {}", out.display());
    }
    Ok(())
}

/// A node `hcas replay --node` can check.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReplayNode {
    PathPlanner,
    ConflictDetector,
    DmpcController,
    ReactiveGuard,
    Arbiter,
}

impl std::str::FromStr for ReplayNode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Ok(match s {
            "path_planner" => Self::PathPlanner,
            "conflict_detector" => Self::ConflictDetector,
            "dmpc_controller" => Self::DmpcController,
            "reactive_guard" => Self::ReactiveGuard,
            "arbiter" => Self::Arbiter,
            _ => {
                return Err(format!(
                    "unknown node {s:?}: expected path_planner, conflict_detector, dmpc_controller, reactive_guard or arbiter"
                ))
            }
        })
    }
}

/// One recorded topic by step (the first message of each step: later ones are
/// lockstep resends of the same message).
struct ByStep<M>(BTreeMap<u64, M>);

impl<M> ByStep<M> {
    fn get(&self, k: u64, topic: &str, path: &Path) -> Result<&M> {
        self.0
            .get(&k)
            .ok_or_else(|| anyhow!("{}: {topic} has no message of step {k}", path.display()))
    }
}

fn by_step<M: RosMessage>(bag: &Bag, topic: &str, step: impl Fn(&M) -> u64) -> Result<ByStep<M>> {
    let mut map = BTreeMap::new();
    for m in bag.decode::<M>(topic).map_err(|e| anyhow!("{e}"))? {
        map.entry(step(&m.msg)).or_insert(m.msg);
    }
    Ok(ByStep(map))
}

/// The first field where two messages differ (`solve_time`, the wall-clock solve
/// duration, is left out), as `field: recorded X, replayed Y`.
fn first_difference<M: RosMessage>(recorded: &M, replayed: &M) -> Option<String> {
    let a = serde_json::to_value(recorded).ok()?;
    let b = serde_json::to_value(replayed).ok()?;
    diff_value("", &a, &b)
}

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

/// What `replay --node` found.
#[derive(Debug, Clone, Default)]
pub struct NodeReplay {
    pub steps: u64,
    /// `(step, "topic field: recorded …, replayed …")` of each differing step.
    pub differences: Vec<(u64, String)>,
}

/// `hcas replay --node NODE --uav I BAG`: runs the node's stage over its recorded
/// inputs and compares each step's outputs with the recorded ones.
pub fn replay_node(
    bag_path: &Path,
    node: ReplayNode,
    uav: u32,
    files: &InputFiles,
) -> Result<NodeReplay> {
    let bag = open_bag(bag_path, false)?;
    let p = bag_path;
    let run = bag.run_info().map_err(|e| anyhow!("{e}"))?.ok_or_else(|| {
        anyhow!(
            "{}: no hcas_run record: the bag does not say its run",
            p.display()
        )
    })?;
    let index = run.uav_ids.iter().position(|&i| i == uav).ok_or_else(|| {
        anyhow!(
            "{}: no UAV {uav} in the run (its UAVs: {:?})",
            p.display(),
            run.uav_ids
        )
    })?;
    let param_files = vec![hcas_core::params::ParamFile::load(&files.params)?];
    let fleet = FleetParams::resolve(&param_files, &files.overrides, &run.uav_ids)?;
    let mut up = fleet.uavs[index].clone();
    if !files.overrides.iter().any(|(k, _)| k == "policy") {
        if let Ok(policy) = run.policy.parse::<Policy>() {
            up.policy = policy;
        }
    }
    let period = up.vehicle.period_s;
    let t = |leaf: &str| uav_topic(uav, leaf);
    let states = by_step::<msg::UavState>(&bag, &t(topics::STATE), |m| m.step)?;
    let steps: Vec<u64> = states.0.keys().copied().collect();
    let mut out = NodeReplay::default();
    let mut check = |k: u64, topic: &str, diff: Option<String>| {
        if let Some(d) = diff {
            if out.differences.last().is_none_or(|(s, _)| *s != k) {
                out.differences.push((k, format!("{topic} {d}")));
            }
        }
    };
    // The fleet's intents of step k−1, in fleet order.
    let intents_of = |all: &BTreeMap<(u64, u32), msg::Intent>, k: u64| -> Result<Vec<Intent>> {
        if k == 0 {
            return Ok(Vec::new());
        }
        run.uav_ids
            .iter()
            .map(|&id| {
                let m = all.get(&(k - 1, id)).ok_or_else(|| {
                    anyhow!(
                        "{}: {} has no intent of UAV {id} step {}",
                        p.display(),
                        topics::FLEET_INTENT,
                        k - 1
                    )
                })?;
                convert::intent(m).with_context(|| {
                    format!("{} from UAV {id} step {}", topics::FLEET_INTENT, k - 1)
                })
            })
            .collect()
    };
    let load_intents = || -> Result<BTreeMap<(u64, u32), msg::Intent>> {
        let mut map = BTreeMap::new();
        for m in bag
            .decode::<msg::Intent>(topics::FLEET_INTENT)
            .map_err(|e| anyhow!("{e}"))?
        {
            map.entry((m.msg.step, m.msg.uav_id)).or_insert(m.msg);
        }
        Ok(map)
    };
    let dets = by_step::<msg::ObstacleArray>(&bag, &t(topics::DETECTIONS), |m| m.step)?;
    // Steps the node ran: those with a recorded output.
    fn ran<M>(steps: &[u64], output: &ByStep<M>) -> Vec<u64> {
        steps
            .iter()
            .copied()
            .filter(|k| output.0.contains_key(k))
            .collect()
    }
    let mut reference_cache: Option<(u32, ClosedPath)> = None;
    let mut reference = |m: &msg::ReferencePath| -> Result<ClosedPath> {
        if reference_cache
            .as_ref()
            .is_none_or(|(r, _)| *r != m.revision)
        {
            let path = convert::reference_path(m).with_context(|| {
                format!(
                    "{} step {} revision {}",
                    t(topics::REFERENCE_PATH),
                    m.step,
                    m.revision
                )
            })?;
            reference_cache = Some((m.revision, path));
        }
        Ok(reference_cache.as_ref().expect("set").1.clone())
    };
    match node {
        ReplayNode::PathPlanner => {
            let spec = ScenarioFile::load(&files.scenario)?;
            if spec.name != run.scenario {
                bail!(
                    "{}: recorded from scenario {:?}, but {} is {:?} (pass the run's --scenario)",
                    p.display(),
                    run.scenario,
                    files.scenario.display(),
                    spec.name
                );
            }
            let scenario = Scenario::build(
                spec,
                &files.scenario.display().to_string(),
                &fleet.sim.vehicle,
            )?;
            let mut stage = PlannerStage::new(
                scenario.paths[index].clone(),
                up.plos,
                up.planner,
                up.vehicle,
                &up.regions,
                up.policy,
            );
            let refs = by_step::<msg::ReferencePath>(&bag, &t(topics::REFERENCE_PATH), |m| m.step)?;
            let tracks =
                by_step::<msg::HeadingRateCommand>(&bag, &t(topics::CMD_TRACK), |m| m.step)?;
            for k in ran(&steps, &tracks) {
                let s = states.get(k, &t(topics::STATE), p)?;
                let objects = convert::obstacles(dets.get(k, &t(topics::DETECTIONS), p)?)?;
                let o = stage.step(&convert::uav_state(&s.pose), &objects);
                let r = convert::reference_path_msg(
                    uav,
                    k,
                    period,
                    o.revision,
                    o.replanned,
                    stage.reference(),
                );
                let tr = convert::command_msg(uav, k, period, &o.track);
                check(
                    k,
                    &t(topics::REFERENCE_PATH),
                    first_difference(refs.get(k, &t(topics::REFERENCE_PATH), p)?, &r),
                );
                check(
                    k,
                    &t(topics::CMD_TRACK),
                    first_difference(tracks.get(k, &t(topics::CMD_TRACK), p)?, &tr),
                );
                out.steps += 1;
            }
        }
        ReplayNode::ConflictDetector => {
            let mut stage =
                DetectorStage::new(uav, up.detector, up.regions, up.vehicle, &up.perception);
            let refs = by_step::<msg::ReferencePath>(&bag, &t(topics::REFERENCE_PATH), |m| m.step)?;
            let tracks =
                by_step::<msg::HeadingRateCommand>(&bag, &t(topics::CMD_TRACK), |m| m.step)?;
            let confs = by_step::<msg::ConflictStatus>(&bag, &t(topics::CONFLICTS), |m| m.step)?;
            let intents = load_intents()?;
            for k in ran(&steps, &confs) {
                let s = states.get(k, &t(topics::STATE), p)?;
                let objects = convert::obstacles(dets.get(k, &t(topics::DETECTIONS), p)?)?;
                let track = convert::command(tracks.get(k, &t(topics::CMD_TRACK), p)?)?;
                let path = reference(refs.get(k, &t(topics::REFERENCE_PATH), p)?)?;
                let fleet_intents = intents_of(&intents, k)?;
                let status = stage.step(
                    k,
                    &convert::uav_state(&s.pose),
                    &track,
                    &path,
                    &fleet_intents,
                    &objects,
                );
                let m = convert::conflict_status_msg(uav, k, period, &status);
                check(
                    k,
                    &t(topics::CONFLICTS),
                    first_difference(confs.get(k, &t(topics::CONFLICTS), p)?, &m),
                );
                out.steps += 1;
            }
        }
        ReplayNode::DmpcController => {
            let mut stage = DmpcStage::new(
                uav,
                up.dmpc,
                up.vehicle,
                &up.regions,
                up.plos,
                up.policy,
                &up.perception,
            )?;
            let refs = by_step::<msg::ReferencePath>(&bag, &t(topics::REFERENCE_PATH), |m| m.step)?;
            let confs = by_step::<msg::ConflictStatus>(&bag, &t(topics::CONFLICTS), |m| m.step)?;
            let dmpcs = by_step::<msg::HeadingRateCommand>(&bag, &t(topics::CMD_DMPC), |m| m.step)?;
            let intents = load_intents()?;
            for k in ran(&steps, &dmpcs) {
                let s = states.get(k, &t(topics::STATE), p)?;
                let objects = convert::obstacles(dets.get(k, &t(topics::DETECTIONS), p)?)?;
                let status = convert::conflict_status(confs.get(k, &t(topics::CONFLICTS), p)?)?;
                let path = reference(refs.get(k, &t(topics::REFERENCE_PATH), p)?)?;
                let fleet_intents = intents_of(&intents, k)?;
                let c = stage.step(
                    k,
                    &convert::uav_state(&s.pose),
                    s.heading_rate,
                    &status,
                    &path,
                    &fleet_intents,
                    &objects,
                );
                let m = convert::command_msg(uav, k, period, &c);
                check(
                    k,
                    &t(topics::CMD_DMPC),
                    first_difference(dmpcs.get(k, &t(topics::CMD_DMPC), p)?, &m),
                );
                out.steps += 1;
            }
        }
        ReplayNode::ReactiveGuard => {
            let mut stage =
                ReactiveStage::new(uav, up.reactive, up.vehicle, up.regions, &up.perception);
            let confs = by_step::<msg::ConflictStatus>(&bag, &t(topics::CONFLICTS), |m| m.step)?;
            let reactives =
                by_step::<msg::HeadingRateCommand>(&bag, &t(topics::CMD_REACTIVE), |m| m.step)?;
            let intents = load_intents()?;
            for k in ran(&steps, &reactives) {
                let s = states.get(k, &t(topics::STATE), p)?;
                let objects = convert::obstacles(dets.get(k, &t(topics::DETECTIONS), p)?)?;
                let status = convert::conflict_status(confs.get(k, &t(topics::CONFLICTS), p)?)?;
                let fleet_intents = intents_of(&intents, k)?;
                let c = stage.step(
                    k,
                    &convert::uav_state(&s.pose),
                    &status,
                    &fleet_intents,
                    &objects,
                );
                let m = convert::command_msg(uav, k, period, &c);
                check(
                    k,
                    &t(topics::CMD_REACTIVE),
                    first_difference(reactives.get(k, &t(topics::CMD_REACTIVE), p)?, &m),
                );
                out.steps += 1;
            }
        }
        ReplayNode::Arbiter => {
            let stage = ArbiterStage::new(uav, up.policy, up.vehicle);
            let confs = by_step::<msg::ConflictStatus>(&bag, &t(topics::CONFLICTS), |m| m.step)?;
            let tracks =
                by_step::<msg::HeadingRateCommand>(&bag, &t(topics::CMD_TRACK), |m| m.step)?;
            let dmpcs = by_step::<msg::HeadingRateCommand>(&bag, &t(topics::CMD_DMPC), |m| m.step)?;
            let reactives =
                by_step::<msg::HeadingRateCommand>(&bag, &t(topics::CMD_REACTIVE), |m| m.step)?;
            let cmds = by_step::<msg::HeadingRateCommand>(&bag, &t(topics::CMD), |m| m.step)?;
            let intents = load_intents()?;
            for k in ran(&steps, &cmds) {
                let s = states.get(k, &t(topics::STATE), p)?;
                let status = convert::conflict_status(confs.get(k, &t(topics::CONFLICTS), p)?)?;
                let track = convert::command(tracks.get(k, &t(topics::CMD_TRACK), p)?)?;
                let dmpc = convert::command(dmpcs.get(k, &t(topics::CMD_DMPC), p)?)?;
                let reactive = convert::command(reactives.get(k, &t(topics::CMD_REACTIVE), p)?)?;
                let (decision, intent) = stage.step(
                    k,
                    &convert::uav_state(&s.pose),
                    &ArbiterInputs {
                        status: &status,
                        track: &track,
                        dmpc: &dmpc,
                        reactive: &reactive,
                    },
                );
                let cmd = convert::command_msg(uav, k, period, &decision.command);
                let im = convert::intent_msg(&intent, decision.command.heading_rate_rad_s);
                check(
                    k,
                    &t(topics::CMD),
                    first_difference(cmds.get(k, &t(topics::CMD), p)?, &cmd),
                );
                let recorded = intents.get(&(k, uav)).ok_or_else(|| {
                    anyhow!(
                        "{}: {} has no intent of UAV {uav} step {k}",
                        p.display(),
                        topics::FLEET_INTENT
                    )
                })?;
                check(k, topics::FLEET_INTENT, first_difference(recorded, &im));
                out.steps += 1;
            }
        }
    }
    Ok(out)
}
