//! The library behind the `arbiter` node: the paper's Algorithm 2 ("Conflict
//! Resolution") and the DMPC-only baseline, and the intent each UAV broadcasts.
//!
//! Policy `hierarchical` (inner > middle > outer > tracking):
//! 1. inner flag → the reactive command, whatever the threat (Algorithm 2). Until
//!    2026-12-17 an Ω_i conflict with neighbour UAVs only went to the DMPC first
//!    (it resolved more at the paper's R_i = 55 m: 160 against 188 failures then);
//!    with the method's R_i at 70 m and the PLOS fix, the reactive layer first
//!    halves the UAV–UAV failures (seeds 1–40: 22 → 6 deterministic);
//! 2. middle flag (or inner, if the reactive layer had no answer) → the DMPC command;
//! 3. outer flag → for a conflict with a MOVING object (a neighbour or a dynamic
//!    obstacle) the DMPC command; otherwise, and for a replanned reference, the
//!    tracking command of the replanned path, labelled PATH;
//! 4. otherwise the tracking command, labelled TRACK.
//!
//! Rule 3's first half departs from the paper on purpose: the outer layer replans
//! around static obstacles (the closest point of an obstacle to the path), which a
//! moving object does not have; at the paper's radii a head-on pair of UAVs at
//! 19 m/s each needs ≈ 68 m to separate by R_s turning at ω_max, so a moving
//! object's conflict must be taken up as soon as it enters Ω_o, and the DMPC is the
//! layer built for it.
//!
//! Policy `dmpc_only` (the paper's baseline): any flag → the DMPC command, otherwise
//! tracking. Policy `track_only`: always tracking (no avoidance).
//!
//! A selected layer without a valid answer falls back to the next one down (the
//! tracking command is always valid) and the fallback is counted.

use hcas_core::conflict::ConflictStatus;
use hcas_core::intent::Intent;
use hcas_core::regions::Region;
use hcas_core::{Layer, LayerCommand, ObjectKind, UavState};

/// Arbitration policy (parameter `policy`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Policy {
    Hierarchical,
    DmpcOnly,
    TrackOnly,
}

impl Policy {
    /// Names as the parameter and the CLI spell them.
    pub const NAMES: [&'static str; 3] = ["hierarchical", "dmpc_only", "track_only"];

    pub fn name(self) -> &'static str {
        match self {
            Policy::Hierarchical => "hierarchical",
            Policy::DmpcOnly => "dmpc_only",
            Policy::TrackOnly => "track_only",
        }
    }
}

impl std::fmt::Display for Policy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Policy {
    type Err = String;
    /// Accepts `-` for `_` (`track-only`, `dmpc-only`) as a convenience.
    fn from_str(s: &str) -> Result<Self, String> {
        match s.replace('-', "_").as_str() {
            "hierarchical" => Ok(Policy::Hierarchical),
            "dmpc_only" => Ok(Policy::DmpcOnly),
            "track_only" => Ok(Policy::TrackOnly),
            _ => Err(format!(
                "unknown policy '{s}'; expected one of {}",
                Self::NAMES.join(", ")
            )),
        }
    }
}

/// The layers' answers at one step. `track` is always valid; it follows the current
/// reference, which is the replanned one when `replanned`.
#[derive(Debug, Clone, Copy)]
pub struct Candidates<'a> {
    pub track: &'a LayerCommand,
    pub replanned: bool,
    pub dmpc: &'a LayerCommand,
    pub reactive: &'a LayerCommand,
}

/// The arbiter's choice.
#[derive(Debug, Clone, PartialEq)]
pub struct Decision {
    /// The applied command; its `layer` says whose it is (PATH for tracking a
    /// replanned reference).
    pub command: LayerCommand,
    /// The layer the policy selected before any fallback.
    pub selected: Layer,
    /// How many layers were skipped for having no valid answer.
    pub fallbacks: u32,
}

/// Whether an outer-region conflict involves a neighbour or a dynamic obstacle.
fn moving_outer_conflict(status: &ConflictStatus) -> bool {
    status
        .conflicts
        .iter()
        .any(|c| c.region == Region::Outer && c.kind != ObjectKind::Static)
}

/// Picks the applied command.
pub fn arbitrate(policy: Policy, status: &ConflictStatus, c: &Candidates) -> Decision {
    let tracking = || {
        let mut cmd = c.track.clone();
        cmd.layer = if c.replanned {
            Layer::Path
        } else {
            Layer::Track
        };
        cmd
    };
    // The policy's order of preference for this step, best first; tracking ends every list.
    let mut order: Vec<&LayerCommand> = Vec::with_capacity(3);
    match policy {
        Policy::Hierarchical => {
            let middle =
                status.inner || status.middle || (status.outer && moving_outer_conflict(status));
            if status.inner {
                order.push(c.reactive);
            }
            if middle {
                order.push(c.dmpc);
            }
        }
        Policy::DmpcOnly => {
            if status.any() {
                order.push(c.dmpc);
            }
        }
        Policy::TrackOnly => {}
    }
    let tracked = tracking();
    let selected = order.first().map_or(tracked.layer, |cmd| cmd.layer);
    let chosen = order.iter().position(|cmd| cmd.valid);
    let (command, fallbacks) = match chosen {
        Some(i) => (order[i].clone(), i as u32),
        None => (tracked, order.len() as u32),
    };
    Decision {
        command,
        selected,
        fallbacks,
    }
}

/// The intent to broadcast at step `step`: the state now and the applied plan.
pub fn intent(
    uav_id: u32,
    step: u64,
    state: &UavState,
    speed_m_s: f64,
    period_s: f64,
    command: &LayerCommand,
) -> Intent {
    Intent {
        uav_id,
        step,
        layer: command.layer,
        dt_s: period_s,
        speed_m_s,
        state: *state,
        predicted: command.predicted.clone(),
        controls: command.controls.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(layer: Layer, u: f64, valid: bool) -> LayerCommand {
        LayerCommand {
            layer,
            heading_rate_rad_s: u,
            valid,
            predicted: vec![],
            controls: vec![],
            solve_time_s: 0.0,
        }
    }

    fn flags(inner: bool, middle: bool, outer: bool) -> ConflictStatus {
        ConflictStatus {
            inner,
            middle,
            outer,
            conflicts: vec![],
        }
    }

    fn pick(
        policy: Policy,
        status: ConflictStatus,
        dmpc_ok: bool,
        reactive_ok: bool,
        replanned: bool,
    ) -> Decision {
        let track = cmd(Layer::Track, 0.1, true);
        let dmpc = cmd(Layer::Dmpc, 0.2, dmpc_ok);
        let reactive = cmd(Layer::Reactive, 0.3, reactive_ok);
        arbitrate(
            policy,
            &status,
            &Candidates {
                track: &track,
                replanned,
                dmpc: &dmpc,
                reactive: &reactive,
            },
        )
    }

    #[test]
    fn hierarchical_follows_algorithm_2() {
        let d = pick(
            Policy::Hierarchical,
            flags(true, true, true),
            true,
            true,
            true,
        );
        assert_eq!(
            (d.command.layer, d.command.heading_rate_rad_s, d.fallbacks),
            (Layer::Reactive, 0.3, 0)
        );
        let d = pick(
            Policy::Hierarchical,
            flags(false, true, true),
            true,
            true,
            false,
        );
        assert_eq!((d.command.layer, d.fallbacks), (Layer::Dmpc, 0));
        let d = pick(
            Policy::Hierarchical,
            flags(false, false, true),
            true,
            true,
            true,
        );
        assert_eq!(
            (d.command.layer, d.command.heading_rate_rad_s),
            (Layer::Path, 0.1)
        );
        let d = pick(
            Policy::Hierarchical,
            flags(false, false, false),
            true,
            true,
            false,
        );
        assert_eq!(d.command.layer, Layer::Track);
    }

    #[test]
    fn inner_conflicts_go_to_the_reactive_layer_first_whatever_the_threat() {
        use hcas_core::conflict::Conflict;
        let conflict = |kind| Conflict {
            object_id: 1,
            kind,
            region: Region::Inner,
            distance_m: 50.0,
            predicted_min_distance_m: 20.0,
            time_to_min_s: 1.0,
            blocks_path: false,
        };
        let track = cmd(Layer::Track, 0.1, true);
        let reactive = cmd(Layer::Reactive, 0.3, true);
        let pick = |kinds: &[ObjectKind], dmpc_ok: bool| {
            let status = ConflictStatus {
                inner: true,
                middle: false,
                outer: false,
                conflicts: kinds.iter().map(|k| conflict(*k)).collect(),
            };
            let dmpc = cmd(Layer::Dmpc, 0.2, dmpc_ok);
            arbitrate(
                Policy::Hierarchical,
                &status,
                &Candidates {
                    track: &track,
                    replanned: false,
                    dmpc: &dmpc,
                    reactive: &reactive,
                },
            )
        };
        for kinds in [
            &[ObjectKind::Uav][..],
            &[ObjectKind::Uav, ObjectKind::Dynamic],
            &[ObjectKind::Static],
        ] {
            let d = pick(kinds, true);
            assert_eq!(
                (d.command.layer, d.selected, d.fallbacks),
                (Layer::Reactive, Layer::Reactive, 0),
                "{kinds:?}"
            );
        }
    }

    #[test]
    fn invalid_layers_fall_back_and_are_counted() {
        let d = pick(
            Policy::Hierarchical,
            flags(true, false, false),
            true,
            false,
            false,
        );
        assert_eq!(
            (d.command.layer, d.selected, d.fallbacks),
            (Layer::Dmpc, Layer::Reactive, 1)
        );
        let d = pick(
            Policy::Hierarchical,
            flags(true, false, false),
            false,
            false,
            false,
        );
        assert_eq!((d.command.layer, d.fallbacks), (Layer::Track, 2));
        let d = pick(
            Policy::Hierarchical,
            flags(false, true, false),
            false,
            true,
            true,
        );
        assert_eq!((d.command.layer, d.fallbacks), (Layer::Path, 1));
    }

    #[test]
    fn dmpc_only_sends_every_conflict_to_the_dmpc() {
        for status in [
            flags(true, false, false),
            flags(false, true, false),
            flags(false, false, true),
        ] {
            let d = pick(Policy::DmpcOnly, status, true, true, false);
            assert_eq!(d.command.layer, Layer::Dmpc);
        }
        assert_eq!(
            pick(
                Policy::DmpcOnly,
                flags(false, false, false),
                true,
                true,
                false
            )
            .command
            .layer,
            Layer::Track
        );
        let d = pick(
            Policy::DmpcOnly,
            flags(true, false, false),
            false,
            true,
            false,
        );
        assert_eq!((d.command.layer, d.fallbacks), (Layer::Track, 1));
    }

    #[test]
    fn track_only_ignores_conflicts() {
        let d = pick(
            Policy::TrackOnly,
            flags(true, true, true),
            true,
            true,
            false,
        );
        assert_eq!((d.command.layer, d.fallbacks), (Layer::Track, 0));
    }

    #[test]
    fn policy_names_parse() {
        for p in [Policy::Hierarchical, Policy::DmpcOnly, Policy::TrackOnly] {
            assert_eq!(p.name().parse::<Policy>().unwrap(), p);
        }
        assert_eq!("track-only".parse::<Policy>().unwrap(), Policy::TrackOnly);
        assert!("nope"
            .parse::<Policy>()
            .unwrap_err()
            .contains("hierarchical"));
    }
}
