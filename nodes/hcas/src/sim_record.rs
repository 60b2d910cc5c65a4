//! The in-process recorder of `hcas simulate`: what the DDS nodes would publish
//! during the run, written to a bag and/or served live to Foxglove.

use std::collections::HashMap;
use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{anyhow, Result};
use hcas_bag::{uav_topic, BagOptions, BagSummary, BagWriter, ChannelId, RunInfo};
use hcas_core::regions::RegionParams;
use hcas_core::ObjectSnapshot;
use hcas_experiment::run::{RunObserver, StepRecord};
use hcas_live::{LiveChannel, LiveServer};
use hcas_msgs::msg;
use hcas_msgs::RosMessage;
use hcas_ros_nodes::recorder::{fleet_topics, RecordTopic};
use hcas_ros_nodes::topic_filter::TopicFilter;
use hcas_ros_nodes::topics;
use hcas_ros_nodes::viz::{fleet_markers, reference_marker, references_redrawn_at, UavView};
use hcas_stack::convert;
use hcas_stack::sim::UavObservation;
use hcas_stack::FleetParams;

/// Where the run goes: a bag, a Foxglove server, or both.
pub struct SimSinks<'a> {
    /// The bag's folder, topic selection and options.
    pub bag: Option<(&'a Path, &'a TopicFilter, BagOptions)>,
    /// The live server; it is given every topic the DDS nodes publish, `/viz` included.
    pub live: Option<LiveServer>,
    /// Paces the run at this many times real time (a step every T / rate), so that a
    /// live view can follow it; `None`: as fast as it runs.
    pub rate: Option<f64>,
}

/// Writes what the DDS nodes would publish during an in-process run into a bag, as
/// `hcas launch`'s recorder records it — the same topics (those the filter keeps),
/// schemas, QoS metadata and CDR bytes, log and publish time k·T, `reference_path`
/// once per revision — and serves it live, with the same times and bytes.
pub struct SimRecorder {
    bag: Option<BagWriter>,
    /// The recorded topics and their channels.
    recorded: HashMap<String, ChannelId>,
    live: Option<(LiveServer, HashMap<String, LiveChannel>)>,
    /// Start and period of the paced run.
    pace: Option<(Instant, Duration)>,
    period_s: f64,
    speed_m_s: f64,
    regions: RegionParams,
    /// Per UAV: the cmd applied at k−1, its newest reference path and the revision of
    /// it `/viz` drew last.
    applied: Vec<Option<msg::HeadingRateCommand>>,
    references: Vec<Option<msg::ReferencePath>>,
    drawn_revisions: Vec<Option<u32>>,
    error: Option<anyhow::Error>,
}

impl SimRecorder {
    /// Creates `<dir>/<scenario>-<seed>-<UTC>.mcap` with the run info (if a bag is
    /// asked for) and the live server's channels.
    pub fn create(info: &RunInfo, params: &FleetParams, sinks: SimSinks<'_>) -> Result<Self> {
        // `/diagnostics` says what DDS nodes rejected; in process nothing crosses a
        // boundary.
        let all: Vec<RecordTopic> = fleet_topics(&info.uav_ids)
            .into_iter()
            .filter(|t| t.topic != hcas_ros_nodes::diagnostics::TOPIC)
            .collect();
        let definition = |t: &RecordTopic| {
            hcas_bag::known_type(t.type_name)
                .map(|k| k.definition)
                .ok_or_else(|| anyhow!("no schema for {}", t.type_name))
        };
        let mut bag = None;
        let mut recorded = HashMap::new();
        if let Some((dir, filter, options)) = sinks.bag {
            let list = filter.select(all.clone())?;
            let mut b = BagWriter::create_in(dir, &info.scenario, info.seed, options)?;
            b.write_run_info(info)?;
            for t in &list {
                let id = b.add_channel(&t.topic, t.type_name, definition(t)?, &t.offered)?;
                recorded.insert(t.topic.clone(), id);
            }
            bag = Some(b);
        }
        let live = match sinks.live {
            Some(server) => {
                let mut channels = HashMap::new();
                for t in &all {
                    let latched = hcas_ros_nodes::messages::recorded_on_change(t.type_name);
                    let c = server.add_channel(&t.topic, t.type_name, definition(t)?, latched)?;
                    channels.insert(t.topic.clone(), c);
                }
                Some((server, channels))
            }
            None => None,
        };
        let n = info.uav_ids.len();
        let period_s = params.sim.vehicle.period_s;
        Ok(Self {
            bag,
            recorded,
            live,
            pace: sinks
                .rate
                .map(|r| (Instant::now(), Duration::from_secs_f64(period_s / r))),
            period_s,
            speed_m_s: params.sim.vehicle.speed_m_s,
            regions: params.sim.regions,
            applied: vec![None; n],
            references: vec![None; n],
            drawn_revisions: vec![None; n],
            error: None,
        })
    }

    fn put<M: RosMessage>(&mut self, topic: &str, step: u64, m: &M) {
        if self.error.is_some() {
            return;
        }
        let to_bag = self.recorded.get(topic).copied();
        let to_live = self
            .live
            .as_ref()
            .and_then(|(_, c)| c.get(topic))
            .filter(|c| c.wanted());
        if to_bag.is_none() && to_live.is_none() {
            return;
        }
        let t = self.step_ns(step);
        let cdr = match hcas_msgs::cdr::to_bytes(m) {
            Ok(cdr) => cdr,
            Err(e) => {
                self.error = Some(anyhow!("encode {} on {topic}: {e}", M::TYPE_NAME));
                return;
            }
        };
        if let (Some((server, _)), Some(c)) = (&self.live, to_live) {
            server.log(c, &cdr, t);
        }
        if let (Some(bag), Some(channel)) = (self.bag.as_mut(), to_bag) {
            if let Err(e) = bag.write_raw(channel, t, t, &cdr) {
                self.error = Some(e.into());
            }
        }
    }

    /// Whether `/viz` is drawn at this step: it is recorded, or a live client has
    /// subscribed to it.
    fn draws_viz(&self) -> bool {
        self.recorded.contains_key(topics::VIZ)
            || self
                .live
                .as_ref()
                .and_then(|(_, c)| c.get(topics::VIZ))
                .is_some_and(LiveChannel::wanted)
    }

    /// Step k's sim time k·T in ns: the log and publish time of its messages.
    fn step_ns(&self, k: u64) -> u64 {
        (k as f64 * self.period_s * 1e9).round() as u64
    }

    /// Waits for step k's time in a paced run, and gives the live clients the sim time.
    fn pace(&self, k: u64) {
        if let Some((start, period)) = self.pace {
            let due = start + period.saturating_mul(u32::try_from(k).unwrap_or(u32::MAX));
            if let Some(wait) = due.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
        }
        if let Some((server, _)) = &self.live {
            server.set_time(self.step_ns(k));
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

    /// `/viz` as sensing_sim draws it at k: the cmds of k−1, each path when its revision
    /// is new and every `REFERENCE_REDRAW_S`.
    fn viz(&mut self, r: &StepRecord) {
        let header = convert::header(r.step, self.period_s);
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
        // As sensing_sim draws them: when changed, and every REFERENCE_REDRAW_S.
        let redraw = references_redrawn_at(r.step, self.period_s);
        for (newest, drawn) in self.references.iter().zip(&mut self.drawn_revisions) {
            if let Some(m) = newest {
                if redraw || *drawn != Some(m.revision) {
                    array.markers.push(reference_marker(&header, m));
                    *drawn = Some(m.revision);
                }
            }
        }
        self.put(topics::VIZ, r.step, &array);
    }

    /// Finishes the bag, if one was written (or returns the first error of the run),
    /// and stops the live server.
    pub fn finish(mut self) -> Result<Option<BagSummary>> {
        if let Some((server, _)) = self.live.take() {
            server.stop();
        }
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        Ok(self.bag.take().map(BagWriter::finish).transpose()?)
    }
}

impl RunObserver for SimRecorder {
    fn on_step(&mut self, r: &StepRecord) {
        let (k, t) = (r.step, self.period_s);
        self.pace(k);
        let obs: Vec<UavObservation> = r.uavs.iter().map(|u| u.observation.clone()).collect();
        self.sim_outputs(k, r.truth, &obs);
        if self.draws_viz() {
            self.viz(r);
        }
        for (i, u) in r.uavs.iter().enumerate() {
            let o = u.outputs;
            // Once per revision, as `hcas launch`'s recorder writes it (and `/viz`
            // draws a path once per revision too).
            if self.references[i].as_ref().map(|m| m.revision) != Some(o.reference_revision) {
                let rp = convert::reference_path_msg(
                    u.id,
                    k,
                    t,
                    o.reference_revision,
                    o.replanned,
                    u.reference,
                );
                self.put(&uav_topic(u.id, topics::REFERENCE_PATH), k, &rp);
                self.references[i] = Some(rp);
            }
            self.put(
                &uav_topic(u.id, topics::REFERENCE_REVISION),
                k,
                &convert::reference_revision_msg(u.id, k, t, o.reference_revision),
            );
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
        }
    }

    fn on_end(&mut self, step: u64, truth: &[ObjectSnapshot], observations: &[UavObservation]) {
        self.pace(step);
        self.sim_outputs(step, truth, observations);
    }
}
