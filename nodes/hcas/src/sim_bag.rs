//! The in-process recorder of `hcas simulate`: what the DDS nodes would publish
//! during the run, written to a bag.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{anyhow, Result};
use hcas_bag::{uav_topic, BagOptions, BagSummary, BagWriter, RunInfo};
use hcas_core::regions::RegionParams;
use hcas_core::ObjectSnapshot;
use hcas_experiment::run::{RunObserver, StepRecord};
use hcas_msgs::msg;
use hcas_msgs::RosMessage;
use hcas_ros_nodes::recorder::{fleet_topics, RecordTopic};
use hcas_ros_nodes::topic_filter::TopicFilter;
use hcas_ros_nodes::topics;
use hcas_ros_nodes::viz::{fleet_markers, reference_marker, UavView};
use hcas_stack::convert;
use hcas_stack::sim::UavObservation;
use hcas_stack::FleetParams;

/// Writes what the DDS nodes would publish during an in-process run into a bag, as
/// `hcas launch`'s recorder records it: the same topics (those `filter` keeps),
/// schemas, QoS metadata and CDR bytes, log and publish time k·T, `reference_path`
/// once per revision.
pub struct SimBagRecorder {
    bag: Option<BagWriter>,
    /// The recorded topics.
    topics: BTreeMap<String, RecordTopic>,
    /// Per UAV: the revision of the last `reference_path` written.
    written_revisions: Vec<Option<u32>>,
    period_s: f64,
    speed_m_s: f64,
    regions: RegionParams,
    /// Per UAV: the cmd applied at k−1 and a new revision of its path `/viz` has not
    /// drawn yet.
    applied: Vec<Option<msg::HeadingRateCommand>>,
    pending_references: Vec<Option<msg::ReferencePath>>,
    error: Option<anyhow::Error>,
}

impl SimBagRecorder {
    /// Creates `<dir>/<scenario>-<seed>-<UTC>.mcap` and writes the run info.
    pub fn create(
        dir: &Path,
        info: &RunInfo,
        params: &FleetParams,
        filter: &TopicFilter,
        options: BagOptions,
    ) -> Result<Self> {
        // `/diagnostics` says what DDS nodes rejected; in process nothing crosses a
        // boundary.
        let list = filter.select(
            fleet_topics(&info.uav_ids)
                .into_iter()
                .filter(|t| t.per_step)
                .collect(),
        )?;
        let mut bag = BagWriter::create_in(dir, &info.scenario, info.seed, options)?;
        bag.write_run_info(info)?;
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
            written_revisions: vec![None; n],
            period_s: params.sim.vehicle.period_s,
            speed_m_s: params.sim.vehicle.speed_m_s,
            regions: params.sim.regions,
            applied: vec![None; n],
            pending_references: vec![None; n],
            error: None,
        })
    }

    fn put<M: RosMessage>(&mut self, topic: &str, step: u64, m: &M) {
        if self.error.is_some() {
            return;
        }
        let Some(qos) = self.topics.get(topic).map(|t| t.offered) else {
            return;
        };
        let t = (step as f64 * self.period_s * 1e9).round() as u64;
        let Some(bag) = self.bag.as_mut() else { return };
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

    /// `/viz` as sensing_sim draws it at k: the cmds of k−1, each path once per revision.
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
        for newest in &mut self.pending_references {
            if let Some(m) = newest.take() {
                array.markers.push(reference_marker(&header, &m));
            }
        }
        self.put(topics::VIZ, r.step, &array);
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
        if self.topics.contains_key(topics::VIZ) {
            self.viz(r);
        }
        for (i, u) in r.uavs.iter().enumerate() {
            let o = u.outputs;
            // Once per revision, as `hcas launch`'s recorder writes it (and `/viz`
            // draws a path once per revision too).
            if self.written_revisions[i] != Some(o.reference_revision) {
                let rp = convert::reference_path_msg(
                    u.id,
                    k,
                    t,
                    o.reference_revision,
                    o.replanned,
                    u.reference,
                );
                self.put(&uav_topic(u.id, topics::REFERENCE_PATH), k, &rp);
                self.written_revisions[i] = Some(rp.revision);
                self.pending_references[i] = Some(rp);
            }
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
        self.sim_outputs(step, truth, observations);
    }
}
