//! The metrics of a run computed from its bag alone.
//!
//! The frames are rebuilt exactly as the in-process runner builds them
//! (`nodes/experiment/src/run.rs`, `fn frame`), one per step k = 0..=steps:
//! - each UAV's pose and heading rate (the rate applied over the step that ended at k)
//!   from `/uav<i>/state` with `step == k`;
//! - its layer from the arbiter's `/uav<i>/cmd` with `step == k − 1` (the command
//!   applied over the step that ended at k); frame 0 has layer `none`, as in the runner;
//! - the obstacles from `/world/truth` with `step == k`, UAV entries (kind `UAV`)
//!   left out since the UAVs come from their state topics;
//! - the UAVs in the order of the `hcas_run` record's `uav_ids` (the scenario's), or by
//!   id when the record has none;
//! - each UAV's reference for cross-track error and overhead: revision 0 of
//!   `/uav<i>/reference_path` (the original path; later revisions are replans);
//! - R_s, T and the expected step count from the `hcas_run` metadata record;
//! - a message repeated exactly (a lockstep resend: the simulator resends a step whose
//!   commands are slow, a node answers a repeated input with its output again) counts
//!   once; two different messages for one step are an error;
//! - every message is checked as a node checks its inputs ([`hcas_stack::validate`]:
//!   finite values within physical bounds, known codes), and against the run (its UAV's
//!   id on a `/uav<i>/` topic, a step within the run's `0..=steps`): one that fails is an
//!   [`InvalidMessage`], counted and left out, as a node drops it; a step left without
//!   a valid message is then missing like any other.
//!
//! The reference path is rebuilt from its samples and `spacing` with
//! [`ClosedPath::from_uniform_samples`], exactly the runner's path.

use std::collections::BTreeMap;
use std::fmt;

use hcas_core::metrics::{MetricsAccumulator, RunMetrics, TruthFrame, UavSample};
use hcas_core::path::ClosedPath;
use hcas_core::{Layer, ObjectKind, ObjectSnapshot, UavState};
use hcas_msgs::msg::{ConflictStatus, HeadingRateCommand, ObstacleArray, ReferencePath};
use hcas_stack::convert::{self, ConvertError};
use hcas_stack::validate;
use nalgebra::Point2;

use crate::error::{BagError, Result};
use crate::read::Bag;
use crate::run_info::{RunInfo, RUN_METADATA};

/// Ground truth topic (every object, exact, each step).
pub const TRUTH_TOPIC: &str = "/world/truth";

/// `/uav<id>/<leaf>`.
pub fn uav_topic(id: u32, leaf: &str) -> String {
    format!("/uav{id}/{leaf}")
}

/// The frames of a recorded run, with what the metrics need besides.
#[derive(Debug, Clone)]
pub struct RunFrames {
    /// The run parameters (`hcas_run`).
    pub run: RunInfo,
    /// UAV ids in frame order.
    pub uav_ids: Vec<u32>,
    /// Original reference path of each UAV, in frame order.
    pub references: Vec<ClosedPath>,
    /// Frames k = 0..=last, contiguous.
    pub frames: Vec<TruthFrame>,
    /// True when the frames cover every step the run was asked for (0..=steps).
    pub complete: bool,
    /// Steps after the last frame that the bag holds only some samples of: a recovered
    /// bag's cut-off end (see [`run_frames`]); 0 for a complete run.
    pub partial_steps: u64,
    /// The recorded messages left out as invalid, by topic in the order read.
    pub invalid: Vec<InvalidMessage>,
}

/// A recorded message the report leaves out: it fails the checks a node applies to
/// its inputs ([`hcas_stack::validate`]), or it is not of the run (another UAV's id, a
/// step past the run's last).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InvalidMessage {
    /// Its topic.
    pub topic: String,
    /// The step it is stamped with.
    pub step: u64,
    /// The field at fault: `pkg/msg/Type.field`, or `step` / `uav_id` for a message not
    /// of the run.
    pub field: String,
    /// What the field holds and what was expected.
    pub problem: String,
}

impl fmt::Display for InvalidMessage {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} step {}: {}: {}",
            self.topic, self.step, self.field, self.problem
        )
    }
}

/// The report of a bag: the run's parameters and metrics.
#[derive(Debug, Clone, PartialEq)]
pub struct BagReport {
    /// The run parameters (`hcas_run`).
    pub run: RunInfo,
    /// UAV ids in frame order.
    pub uav_ids: Vec<u32>,
    /// The metrics over the frames found.
    pub metrics: RunMetrics,
    /// Frames used (steps + 1 for a complete bag).
    pub frames: u64,
    /// False for a recovered bag that lost its last steps: the metrics then cover
    /// frames 0..frames only.
    pub complete: bool,
    /// Steps after the last frame that a recovered bag holds only some samples of
    /// (left out of the metrics); 0 for a complete run.
    pub partial_steps: u64,
    /// The recorded messages left out as invalid (see [`InvalidMessage`]).
    pub invalid: Vec<InvalidMessage>,
}

/// The run's metrics from the bag alone (see the module docs for how the frames are
/// built). A bag opened with [`Bag::open`] must hold every step 0..=steps; one read
/// with [`Bag::recover`] gives the metrics of the complete steps it holds, with
/// `complete = false` if steps are missing at the end.
pub fn report(bag: &Bag) -> Result<BagReport> {
    let f = run_frames(bag)?;
    let mut acc = MetricsAccumulator::new(f.run.radius_safe_m, f.run.period_s, f.references);
    let mut invalid = f.invalid;
    // Failures are judged where the bag says the model and holds what each UAV perceived.
    let perceptions = match (f.run.judge, f.run.vehicle()) {
        (Some(j), Some(vehicle)) => {
            let mut checks = Checks {
                steps: f.run.steps,
                invalid: Vec::new(),
            };
            let p = perceptions(bag, &f.uav_ids, &mut checks)?;
            invalid.append(&mut checks.invalid);
            if p.is_some() {
                acc = acc.with_oracle(&j.oracle, vehicle);
            }
            p
        }
        _ => None,
    };
    for frame in &f.frames {
        // What was perceived at k − 1 precedes the frame of k, as in the runner.
        if let (Some(p), Some(k)) = (&perceptions, frame.step.checked_sub(1)) {
            for &(uav, object) in p.get(&k).into_iter().flatten() {
                acc.perceived(k, uav, object);
            }
        }
        acc.add(frame);
    }
    Ok(BagReport {
        metrics: acc.finish(),
        frames: f.frames.len() as u64,
        complete: f.complete,
        partial_steps: f.partial_steps,
        invalid,
        uav_ids: f.uav_ids,
        run: f.run,
    })
}

/// (UAV id, object id) pairs perceived, by step.
type Perceptions = BTreeMap<u64, Vec<(u32, u32)>>;

/// What each UAV perceived at each step, as the in-process runner feeds the oracle: the
/// objects of its `/uav<i>/detections` and the neighbour UAVs of its `/uav<i>/conflicts`,
/// (UAV id, object id) by step. `None` where a UAV's topics are not in the bag (a bag
/// recorded with `--topics`): its failures cannot be judged.
fn perceptions(bag: &Bag, uav_ids: &[u32], checks: &mut Checks) -> Result<Option<Perceptions>> {
    let mut seen = Perceptions::new();
    for &id in uav_ids {
        let (detections, conflicts) = (uav_topic(id, "detections"), uav_topic(id, "conflicts"));
        if bag
            .topics_where(|t| t == detections || t == conflicts)
            .len()
            < 2
        {
            return Ok(None);
        }
        for m in bag.decode::<ObstacleArray>(&detections)? {
            let d = m.msg;
            if checks.admit(
                &detections,
                d.step,
                Some((d.uav_id, id)),
                validate::obstacle_array(&d),
            ) {
                let at = seen.entry(d.step).or_default();
                at.extend(d.obstacles.iter().map(|o| (id, o.id)));
            }
        }
        for m in bag.decode::<ConflictStatus>(&conflicts)? {
            let c = m.msg;
            if checks.admit(
                &conflicts,
                c.step,
                Some((c.uav_id, id)),
                validate::conflict_status(&c),
            ) {
                let at = seen.entry(c.step).or_default();
                at.extend(
                    c.conflicts
                        .iter()
                        .filter(|x| ObjectKind::from_code(x.kind) == Some(ObjectKind::Uav))
                        .map(|x| (id, x.object_id)),
                );
            }
        }
    }
    Ok(Some(seen))
}

/// What the messages of a run are checked against besides their own fields.
struct Checks {
    steps: u64,
    invalid: Vec<InvalidMessage>,
}

impl Checks {
    /// Whether a message of `topic`, stamped `step`, about UAV `uav` (`expected` on this
    /// topic, `None` where the topic is not one UAV's) and whose fields passed `check`,
    /// is used; otherwise it is recorded as invalid.
    fn admit(
        &mut self,
        topic: &str,
        step: u64,
        uav: Option<(u32, u32)>,
        check: Result<(), ConvertError>,
    ) -> bool {
        let problem = match check {
            Err(e) => Some((format!("{}.{}", e.message, e.field), e.problem)),
            Ok(()) => match uav {
                Some((found, expected)) if found != expected => Some((
                    "uav_id".to_string(),
                    format!("{found}, expected {expected} (the UAV of the topic)"),
                )),
                _ => (step > self.steps).then(|| {
                    (
                        "step".to_string(),
                        format!("{step} is past the run's last step {}", self.steps),
                    )
                }),
            },
        };
        match problem {
            None => true,
            Some((field, problem)) => {
                self.invalid.push(InvalidMessage {
                    topic: topic.to_string(),
                    step,
                    field,
                    problem,
                });
                false
            }
        }
    }

    /// The first invalid message of `topic` at `step`, for an error about that step.
    fn at(&self, topic: &str, step: u64) -> Option<&InvalidMessage> {
        self.invalid
            .iter()
            .find(|m| m.topic == topic && m.step == step)
    }
}

struct UavTopics {
    states: BTreeMap<u64, UavSample>,
    layers: BTreeMap<u64, Layer>,
    reference: ClosedPath,
}

/// The frames, references and parameters of a recorded run (what [`report`] feeds the
/// metrics; also what a plot of the run needs).
pub fn run_frames(bag: &Bag) -> Result<RunFrames> {
    let err = |problem: String| BagError::Report {
        path: bag.path().to_path_buf(),
        problem,
    };
    let run = bag.run_info()?.ok_or_else(|| BagError::Metadata {
        path: bag.path().to_path_buf(),
        record: RUN_METADATA.into(),
        problem: "no such record: the bag does not say R_s, T and the steps of its run \
                  (BagWriter::write_run_info writes it)"
            .into(),
    })?;
    let uav_ids = if run.uav_ids.is_empty() {
        let mut ids: Vec<u32> = bag
            .topics_where(|t| parse_state_topic(t).is_some())
            .into_iter()
            .filter_map(parse_state_topic)
            .collect();
        ids.sort_unstable();
        ids
    } else {
        run.uav_ids.clone()
    };
    if uav_ids.is_empty() {
        return Err(err("no /uav<i>/state topic: the bag holds no UAV".into()));
    }
    let mut checks = Checks {
        steps: run.steps,
        invalid: Vec::new(),
    };
    let mut uavs = Vec::with_capacity(uav_ids.len());
    for &id in &uav_ids {
        uavs.push(uav_topics(bag, id, &mut checks)?);
    }
    let truth = truth_by_step(bag, &mut checks)?;

    // Frames 0..=last, as long as every input of frame k is there.
    let mut frames = Vec::new();
    for k in 0u64.. {
        let Some(obstacles) = truth.get(&k) else {
            break;
        };
        let mut samples = Vec::with_capacity(uavs.len());
        for u in &uavs {
            let Some(sample) = u.states.get(&k) else {
                break;
            };
            let layer = if k == 0 {
                Some(Layer::None)
            } else {
                u.layers.get(&(k - 1)).copied()
            };
            let Some(layer) = layer else {
                break;
            };
            samples.push(UavSample { layer, ..*sample });
        }
        if samples.len() < uavs.len() {
            break;
        }
        frames.push(TruthFrame {
            step: k,
            uavs: samples,
            obstacles: obstacles.clone(),
        });
    }
    let next = frames.len() as u64;
    let missing_at = |k: u64| -> String {
        let mut what = Vec::new();
        let mut missing = |topic: &str, step: u64| {
            what.push(match checks.at(topic, step) {
                None => format!("{topic} step {step}"),
                Some(m) => format!(
                    "{topic} step {step}: its recorded message is invalid, {}: {}",
                    m.field, m.problem
                ),
            })
        };
        if !truth.contains_key(&k) {
            missing(TRUTH_TOPIC, k);
        }
        for (u, id) in uavs.iter().zip(&uav_ids) {
            if !u.states.contains_key(&k) {
                missing(&uav_topic(*id, "state"), k);
            }
            if let Some(prev) = k.checked_sub(1).filter(|p| !u.layers.contains_key(p)) {
                missing(&uav_topic(*id, "cmd"), prev);
            }
        }
        what.join(", ")
    };
    if frames.is_empty() {
        return Err(err(format!("no frame 0: missing {}", missing_at(0))));
    }
    // Data past the first incomplete step: in a finished bag a gap (the recorder had
    // every sample when it finished, so one is missing); in a recovered bag the cut-off
    // end. Reliable readers deliver each publisher's samples in order, but not one
    // publisher's against another's: a command of step k (a sample re-sent after a
    // loss, a reader served late) can reach the file after the states of k + 2, and a
    // recorder killed then lost it with its unflushed chunk. The frames end before the
    // first incomplete step either way.
    let partial_steps = truth
        .keys()
        .chain(uavs.iter().flat_map(|u| u.states.keys()))
        .filter(|&&s| s >= next)
        .max()
        // Steps are at most run.steps (later ones are invalid): no overflow.
        .map_or(0, |&s| s.saturating_add(1).saturating_sub(next));
    if partial_steps > 1 && bag.recovery().is_none() {
        return Err(err(format!(
            "step {next} is incomplete (missing {}) but later steps are recorded",
            missing_at(next)
        )));
    }
    let last = next - 1;
    let complete = last >= run.steps;
    if last > run.steps {
        return Err(err(format!(
            "the bag holds steps 0..={last}, but {RUN_METADATA} says the run flew {} steps",
            run.steps
        )));
    }
    if !complete && bag.recovery().is_none() {
        return Err(err(format!(
            "the bag holds steps 0..={last} of the run's {} (missing {})",
            run.steps,
            missing_at(next)
        )));
    }
    Ok(RunFrames {
        references: uavs.into_iter().map(|u| u.reference).collect(),
        run,
        uav_ids,
        frames,
        complete,
        partial_steps,
        invalid: checks.invalid,
    })
}

fn parse_state_topic(topic: &str) -> Option<u32> {
    let id = topic.strip_prefix("/uav")?.strip_suffix("/state")?;
    if id.is_empty() || !id.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    id.parse().ok()
}

fn uav_topics(bag: &Bag, id: u32, checks: &mut Checks) -> Result<UavTopics> {
    let err = |problem: String| BagError::Report {
        path: bag.path().to_path_buf(),
        problem,
    };
    let state_topic = uav_topic(id, "state");
    let mut states = BTreeMap::new();
    let mut seen_states = BTreeMap::new();
    for m in bag.decode::<hcas_msgs::msg::UavState>(&state_topic)? {
        let s = m.msg;
        if !checks.admit(
            &state_topic,
            s.step,
            Some((s.uav_id, id)),
            validate::uav_state(&s),
        ) {
            continue;
        }
        let sample = UavSample {
            id,
            state: UavState {
                x: s.pose.x,
                y: s.pose.y,
                heading: s.pose.heading,
            },
            heading_rate_rad_s: s.heading_rate,
            layer: Layer::None,
        };
        // A lockstep resend repeats the message of its step exactly; anything else
        // is two different answers for one step.
        match seen_states.get(&s.step) {
            Some(prev) if *prev == s => continue,
            Some(_) => {
                return Err(err(format!(
                    "{state_topic}: two different messages for step {}",
                    s.step
                )))
            }
            None => {}
        }
        states.insert(s.step, sample);
        seen_states.insert(s.step, s);
    }
    let cmd_topic = uav_topic(id, "cmd");
    let mut layers = BTreeMap::new();
    let mut seen_cmds = BTreeMap::new();
    for m in bag.decode::<HeadingRateCommand>(&cmd_topic)? {
        let c = m.msg;
        if !checks.admit(
            &cmd_topic,
            c.step,
            Some((c.uav_id, id)),
            validate::command(&c),
        ) {
            continue;
        }
        // validate::command checked the code.
        let Some(layer) = Layer::from_code(c.layer) else {
            continue;
        };
        match seen_cmds.get(&c.step) {
            Some(prev) if *prev == c => continue,
            Some(_) => {
                return Err(err(format!(
                    "{cmd_topic}: two different commands for step {}",
                    c.step
                )))
            }
            None => {}
        }
        layers.insert(c.step, layer);
        seen_cmds.insert(c.step, c);
    }
    let path_topic = uav_topic(id, "reference_path");
    let original = bag
        .decode::<ReferencePath>(&path_topic)?
        .into_iter()
        .map(|m| m.msg)
        .filter(|p| p.revision == 0)
        .find(|p| {
            checks.admit(
                &path_topic,
                p.step,
                Some((p.uav_id, id)),
                validate::reference_path(p),
            )
        })
        .ok_or_else(|| {
            let why = checks
                .invalid
                .iter()
                .find(|m| m.topic == path_topic)
                .map_or(String::new(), |m| {
                    format!(" (one is recorded but invalid: {}: {})", m.field, m.problem)
                });
            err(format!(
                "{path_topic} has no revision 0 (the original path the metrics measure against){why}"
            ))
        })?;
    let reference =
        reference_path(&original).map_err(|e| err(format!("{path_topic} revision 0: {e}")))?;
    Ok(UavTopics {
        states,
        layers,
        reference,
    })
}

fn truth_by_step(bag: &Bag, checks: &mut Checks) -> Result<BTreeMap<u64, Vec<ObjectSnapshot>>> {
    let mut truth = BTreeMap::new();
    let mut seen = BTreeMap::new();
    for m in bag.decode::<ObstacleArray>(TRUTH_TOPIC)? {
        let a = m.msg;
        let objects = validate::obstacle_array(&a).and_then(|()| convert::obstacles(&a));
        let objects = match objects {
            Ok(o) => o,
            Err(e) => {
                checks.admit(TRUTH_TOPIC, a.step, None, Err(e));
                continue;
            }
        };
        if !checks.admit(TRUTH_TOPIC, a.step, None, Ok(())) {
            continue;
        }
        match seen.get(&a.step) {
            Some(prev) if *prev == a => continue,
            Some(_) => {
                return Err(BagError::Report {
                    path: bag.path().to_path_buf(),
                    problem: format!("{TRUTH_TOPIC}: two different messages for step {}", a.step),
                })
            }
            None => {}
        }
        // The UAVs come from their state topics.
        let obstacles = objects
            .into_iter()
            .filter(|o| o.kind != ObjectKind::Uav)
            .collect();
        truth.insert(a.step, obstacles);
        seen.insert(a.step, a);
    }
    Ok(truth)
}

/// A `ReferencePath` message as the closed path it was made from.
fn reference_path(p: &ReferencePath) -> Result<ClosedPath, String> {
    let points: Vec<Point2<f64>> = p.points.iter().map(|s| Point2::new(s.x, s.y)).collect();
    ClosedPath::from_uniform_samples(points, p.spacing).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_topics_parse() {
        assert_eq!(parse_state_topic("/uav12/state"), Some(12));
        assert_eq!(parse_state_topic("/uav/state"), None);
        assert_eq!(parse_state_topic("/uav1/state/x"), None);
        assert_eq!(parse_state_topic("/uav+1/state"), None);
    }
}
