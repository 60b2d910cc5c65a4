//! One writer per input: which node of the fleet must publish each input topic, and
//! the check of a sample's publisher against it.
//!
//! The owner of a message on topic T about UAV j (its `uav_id`) is the node of the
//! fleet whose declared output resolves to T: one of UAV j's nodes (`/uav<j>/…`,
//! e.g. `/uav1/dmpc_controller` for `/uav1/cmd/dmpc`, `/uav3/arbiter` for UAV 3's
//! intents on `/fleet/intent`) or the simulator (`/sensing_sim`). The outputs are
//! resolved with the remap rules of the checking node, which a launch gives every
//! node alike (`hcas launch -- --ros-args -r …`), node-targeted rules applied for the
//! writer's name as rcl does. A topic that no node of the fleet publishes — a remap
//! to a replacement layer's topic (`-r arbiter:cmd/reactive:=cmd/reactive_alt`) — is
//! owned by the first node identified publishing on it, for the rest of the run.
//!
//! A sample from any other node is foreign: dropped, counted and reported. Who
//! published a sample comes from the ROS 2 graph ([`hcas_ros::WriterNames`]); a node
//! that claims another node's name is not caught here (that takes DDS-Security).

use std::collections::{BTreeMap, BTreeSet};

use hcas_ros::{NameError, Remap};

use crate::topics::uav_topic;
use crate::NodeKind;

/// Whether a sample's publisher may publish it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// The owner published it.
    Owner,
    /// The first publisher of a topic no fleet node publishes: it owns the topic now.
    Adopted,
    /// Another node than the owner (`owner`, fully qualified names joined by ", ").
    Foreign { owner: String },
}

/// The owners of a node's inputs (see the module docs).
#[derive(Debug, Clone)]
pub struct Writers {
    /// Per input: per UAV id of the message, the nodes that declare it an output
    /// (empty: none does, the first publisher owns it).
    declared: Vec<BTreeMap<u32, BTreeSet<String>>>,
    /// Owners adopted, per (input, UAV id).
    adopted: BTreeMap<(usize, u32), String>,
}

impl Writers {
    /// The owners of `inputs` (resolved topic names, by input index) in a fleet of
    /// `fleet` (UAV ids) whose nodes resolve names with `remaps`.
    pub fn new(inputs: &[String], fleet: &[u32], remaps: &[Remap]) -> Result<Self, NameError> {
        let mut outputs: Vec<(u32, String, String)> = Vec::new();
        let sim = NodeKind::SensingSim.name();
        let sim_fqn = crate::launch::node_fqn(None, NodeKind::SensingSim);
        for o in crate::sensing_sim::OUTPUTS {
            if o.topic.starts_with('/') {
                // About every UAV (uav_id 0: the world).
                let t = Remap::resolve(remaps, o.topic, "/", sim)?;
                for &j in fleet.iter().chain(&[0]) {
                    outputs.push((j, t.clone(), sim_fqn.clone()));
                }
            } else {
                // One topic per UAV, `/uav<j>/<topic>`.
                for &j in fleet {
                    let t = Remap::resolve(remaps, &uav_topic(j, o.topic), "/", sim)?;
                    outputs.push((j, t, sim_fqn.clone()));
                }
            }
        }
        for &j in fleet {
            let ns = format!("/uav{j}");
            for kind in NodeKind::PER_UAV {
                let Some(spec) = kind.spec() else { continue };
                for o in spec.outputs {
                    let t = Remap::resolve(remaps, o.topic, &ns, kind.name())?;
                    outputs.push((j, t, crate::launch::node_fqn(Some(j), kind)));
                }
            }
        }
        let declared = inputs
            .iter()
            .map(|topic| {
                let mut by_uav: BTreeMap<u32, BTreeSet<String>> = BTreeMap::new();
                for (j, t, fqn) in &outputs {
                    if t == topic {
                        by_uav.entry(*j).or_default().insert(fqn.clone());
                    }
                }
                by_uav
            })
            .collect();
        Ok(Self {
            declared,
            adopted: BTreeMap::new(),
        })
    }

    /// Checks that `writer` (a node's fully qualified name) may publish on input
    /// `input` a message about UAV `uav_id`.
    pub fn check(&mut self, input: usize, uav_id: u32, writer: &str) -> Verdict {
        let declared = self.declared.get(input).and_then(|d| d.get(&uav_id));
        if let Some(owners) = declared.filter(|o| !o.is_empty()) {
            return if owners.contains(writer) {
                Verdict::Owner
            } else {
                Verdict::Foreign {
                    owner: owners.iter().cloned().collect::<Vec<_>>().join(", "),
                }
            };
        }
        // A topic the fleet does not publish for this UAV: a topic no node of the
        // fleet declares at all is the replacement's; one declared for other UAVs
        // only (a state "about UAV 9" of a fleet without it) has no owner.
        if self.declared.get(input).is_some_and(|d| !d.is_empty()) {
            return Verdict::Foreign {
                owner: format!("no node (no UAV {uav_id} in the fleet publishes it)"),
            };
        }
        match self.adopted.get(&(input, uav_id)) {
            Some(owner) if owner == writer => Verdict::Owner,
            Some(owner) => Verdict::Foreign {
                owner: owner.clone(),
            },
            None => {
                self.adopted.insert((input, uav_id), writer.to_string());
                Verdict::Adopted
            }
        }
    }

    /// The declared owners of input `input` for UAV `uav_id` (empty when the first
    /// publisher owns it).
    pub fn owners(&self, input: usize, uav_id: u32) -> Vec<String> {
        self.declared
            .get(input)
            .and_then(|d| d.get(&uav_id))
            .map(|o| o.iter().cloned().collect())
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn writers(inputs: &[&str], remaps: &[Remap]) -> Writers {
        let inputs: Vec<String> = inputs.iter().map(|s| s.to_string()).collect();
        Writers::new(&inputs, &[1, 2, 3], remaps).unwrap()
    }

    #[test]
    fn each_input_is_owned_by_the_node_that_declares_it() {
        let w = writers(
            &[
                "/uav1/cmd/dmpc",
                "/uav1/state",
                "/fleet/intent",
                "/uav2/cmd",
            ],
            &[],
        );
        assert_eq!(w.owners(0, 1), ["/uav1/dmpc_controller"]);
        assert_eq!(w.owners(1, 1), ["/sensing_sim"]);
        assert_eq!(w.owners(2, 3), ["/uav3/arbiter"]);
        assert_eq!(w.owners(3, 2), ["/uav2/arbiter"]);
    }

    #[test]
    fn a_foreign_writer_is_refused_and_the_owner_accepted() {
        let mut w = writers(&["/uav1/cmd/dmpc", "/fleet/intent"], &[]);
        assert_eq!(w.check(0, 1, "/uav1/dmpc_controller"), Verdict::Owner);
        assert_eq!(
            w.check(0, 1, "/hostile"),
            Verdict::Foreign {
                owner: "/uav1/dmpc_controller".into()
            }
        );
        // UAV 2's arbiter may not speak for UAV 3.
        assert_eq!(w.check(1, 2, "/uav2/arbiter"), Verdict::Owner);
        assert_eq!(
            w.check(1, 3, "/uav2/arbiter"),
            Verdict::Foreign {
                owner: "/uav3/arbiter".into()
            }
        );
        // Nor may anyone for a UAV not in the fleet.
        assert!(matches!(
            w.check(1, 9, "/uav9/arbiter"),
            Verdict::Foreign { .. }
        ));
    }

    #[test]
    fn a_remapped_input_belongs_to_its_first_publisher() {
        let remaps = [Remap {
            node: Some("arbiter".into()),
            from: "cmd/reactive".into(),
            to: "cmd/reactive_alt".into(),
        }];
        let mut w = writers(&["/uav1/cmd/reactive_alt", "/uav1/cmd/reactive"], &remaps);
        // The rule targets the arbiter: the guard still publishes cmd/reactive.
        assert_eq!(w.owners(1, 1), ["/uav1/reactive_guard"]);
        assert!(w.owners(0, 1).is_empty());
        assert_eq!(w.check(0, 1, "/reactive_alt"), Verdict::Adopted);
        assert_eq!(w.check(0, 1, "/reactive_alt"), Verdict::Owner);
        assert_eq!(
            w.check(0, 1, "/uav1/reactive_guard"),
            Verdict::Foreign {
                owner: "/reactive_alt".into()
            }
        );
    }

    #[test]
    fn a_rule_for_every_node_moves_the_owner_with_the_topic() {
        let remaps = [Remap {
            node: None,
            from: "cmd/dmpc".into(),
            to: "cmd/mpc".into(),
        }];
        let w = writers(&["/uav2/cmd/mpc"], &remaps);
        assert_eq!(w.owners(0, 2), ["/uav2/dmpc_controller"]);
    }
}
