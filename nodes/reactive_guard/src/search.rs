//! Choosing the manoeuvre: the law's preferred command, kept while it is safe, or
//! the best of the turn-then-straight candidates (the crate doc, rules 1 to 4).

use hcas_core::conflict::{Conflict, ConflictStatus};
use hcas_core::geometry::min_distance;
use hcas_core::intent::Intent;
use hcas_core::regions::{Region, RegionParams};
use hcas_core::{ObjectKind, ObjectSnapshot, UavState, VehicleParams};
use nalgebra::Point2;

use crate::law::law;
use crate::params::ReactiveParams;
use crate::threats::{everything, threats};

/// The layer's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct ReactiveCommand {
    pub heading_rate_rad_s: f64,
    /// Own states at k+1, … of the chosen manoeuvre over the lookahead (empty when
    /// not `valid`).
    pub predicted: Vec<UavState>,
    /// Its inputs [rad/s]; `controls[0]` is `heading_rate_rad_s` (empty when not
    /// `valid`).
    pub controls: Vec<f64>,
    pub valid: bool,
    /// The threat the law was applied to.
    pub primary: Option<u32>,
}

/// A candidate manoeuvre: `u` for `turn_steps` steps, then straight (u = 0).
#[derive(Debug, Clone, Copy)]
struct Candidate {
    u: f64,
    turn_steps: usize,
}

impl Candidate {
    fn controls(self, steps: usize) -> Vec<f64> {
        (0..steps)
            .map(|j| if j < self.turn_steps { self.u } else { 0.0 })
            .collect()
    }
}

/// Candidate roll-outs are scored over this many steps of the period (at least 1).
fn lookahead_steps(params: &ReactiveParams, period_s: f64) -> usize {
    ((params.lookahead_s / period_s).round() as usize).max(1)
}

/// The farthest a neighbour can be from the UAV at step k, its position at k read
/// from its intent (`Intent::position_at(k)`), and still change [`command`]'s
/// answer \[m\]: a caller may leave farther neighbours out of `intents`.
///
/// A candidate's score is its smallest predicted distance from any object over
/// the lookahead L, and only min(score, R_s + `safe_margin_m`) decides (see the
/// crate doc). The own roll-out moves at most V·L from the UAV's position and a
/// neighbour, predicted at its intent's velocity at k (at most
/// `neighbour_speed_m_s` for an intent whose planned states are at most that speed
/// apart, as the arbiter's are), at most `neighbour_speed_m_s`·L: a neighbour
/// farther than R_s + `safe_margin_m` + (V + V_n)·L never lowers a score below the
/// safe distance. A neighbour in conflict is within the detector's range anyway.
pub fn neighbour_range_m(
    params: &ReactiveParams,
    regions: &RegionParams,
    vehicle: &VehicleParams,
    neighbour_speed_m_s: f64,
) -> f64 {
    let lookahead_s = lookahead_steps(params, vehicle.period_s) as f64 * vehicle.period_s;
    regions.radius_safe_m
        + params.safe_margin_m
        + (vehicle.speed_m_s + neighbour_speed_m_s) * lookahead_s
}

/// The inner layer's command at step `step` (see the crate doc for the rule).
/// `intents` are the neighbours' (stamped k−1), `previous_rad_s` the command the UAV
/// applied at k−1 (none at the start).
#[allow(clippy::too_many_arguments)]
pub fn command(
    step: u64,
    own: &UavState,
    previous_rad_s: Option<f64>,
    status: &ConflictStatus,
    intents: &[Intent],
    detections: &[ObjectSnapshot],
    params: &ReactiveParams,
    vehicle: &VehicleParams,
    regions: &RegionParams,
) -> ReactiveCommand {
    let steps = lookahead_steps(params, vehicle.period_s);
    let samples = steps + 1;
    let inner_conflicts: Vec<Conflict> = status
        .conflicts
        .iter()
        .filter(|c| matches!(c.region, Region::Inner | Region::Collision))
        .copied()
        .collect();
    let inner = threats(
        step,
        &inner_conflicts,
        intents,
        detections,
        samples,
        vehicle.period_s,
    );
    let Some(primary) = inner.first() else {
        // Nothing in Ω_i: no manoeuvre to propose (as the middle layer's idle answer,
        // an empty plan; every step of a run would otherwise carry a straight roll-out).
        return ReactiveCommand {
            heading_rate_rad_s: 0.0,
            predicted: Vec::new(),
            controls: Vec::new(),
            valid: false,
            primary: None,
        };
    };
    let preferred = law(
        own,
        vehicle.speed_m_s,
        &primary.track[0],
        &primary.velocity,
        params,
        vehicle,
    );
    let all = everything(step, intents, detections, samples, vehicle.period_s);
    let score = |c: Candidate| {
        let predicted = vehicle.rollout(own, &c.controls(steps));
        let path: Vec<Point2<f64>> = std::iter::once(own.position())
            .chain(predicted.iter().map(|s| s.position()))
            .collect();
        let d = all
            .iter()
            .map(|t| min_distance(&path, &t.track, t.radius_m, vehicle.period_s).0)
            .fold(f64::INFINITY, f64::min);
        (d, predicted)
    };
    let safe = regions.radius_safe_m + params.safe_margin_m;
    let law_candidate = Candidate {
        u: preferred,
        turn_steps: steps,
    };
    let (law_score, law_predicted) = score(law_candidate);
    let (chosen, predicted) = if law_score >= safe {
        (law_candidate, law_predicted)
    } else {
        let hold = ((params.hold_step_s / vehicle.period_s).round() as usize).max(1);
        let w = vehicle.max_heading_rate_rad_s;
        let last = previous_rad_s.unwrap_or(preferred);
        let mut best = (law_candidate, law_score, law_predicted);
        // Against a neighbour, the law's way round (rule 4).
        let with_law = |c: &Candidate| primary.kind == ObjectKind::Uav && c.u * preferred > 0.0;
        let key = |c: &Candidate, d: f64| {
            // Clear of R_s beats a predicted failure; then the law's way against a
            // neighbour; then safe beats unsafe, then closeness to the last command,
            // then the shorter turn; among unsafe ones the larger distance.
            (
                d.min(regions.radius_safe_m),
                with_law(c),
                d.min(safe),
                -(c.u - last).abs(),
                -(c.turn_steps as f64),
            )
        };
        // Turns of hold, 2·hold, … steps, the last one cut to the lookahead.
        let turns = || {
            (1..)
                .map(move |i| i * hold)
                .take_while(move |&t| t < steps)
                .chain(std::iter::once(steps))
        };
        for u in [w, -w, 0.5 * w, -0.5 * w] {
            for turn_steps in turns() {
                let c = Candidate { u, turn_steps };
                let (d, p) = score(c);
                if key(&c, d).partial_cmp(&key(&best.0, best.1))
                    == Some(std::cmp::Ordering::Greater)
                {
                    best = (c, d, p);
                }
            }
        }
        (best.0, best.2)
    };
    ReactiveCommand {
        heading_rate_rad_s: chosen.u,
        predicted,
        controls: chosen.controls(steps),
        valid: true,
        primary: Some(primary.id),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::tests::PARAMS;
    use hcas_core::Layer;
    use hcas_test_support::{building, intent_of, REGIONS, VEHICLE};
    use std::f64::consts::PI;

    use nalgebra::Vector2;

    /// The layer at step 0 without neighbours, with the test parameters.
    fn react(
        own: &UavState,
        previous_rad_s: Option<f64>,
        status: &ConflictStatus,
        detections: &[ObjectSnapshot],
    ) -> ReactiveCommand {
        command(
            0,
            own,
            previous_rad_s,
            status,
            &[],
            detections,
            &PARAMS,
            &VEHICLE,
            &REGIONS,
        )
    }

    /// The conflicts of a step whose one Ω_i conflict is building 1, closest in 1 s.
    fn building_1_in_inner() -> ConflictStatus {
        ConflictStatus {
            inner: true,
            conflicts: vec![conflict(1, ObjectKind::Static, Region::Inner, 1.0)],
            ..Default::default()
        }
    }

    fn conflict(id: u32, kind: ObjectKind, region: Region, t: f64) -> Conflict {
        Conflict {
            object_id: id,
            kind,
            region,
            distance_m: 45.0,
            predicted_min_distance_m: 0.0,
            time_to_min_s: t,
            blocks_path: false,
        }
    }

    #[test]
    fn neighbours_beyond_the_range_change_nothing() {
        // Primary: a building dead ahead; neighbours just beyond the range from
        // every bearing, flying at the UAV or turning hard, leave the answer as it
        // is without them.
        let range = neighbour_range_m(&PARAMS, &REGIONS, &VEHICLE, VEHICLE.speed_m_s);
        assert!(
            (range - (30.0 + 10.0 + 2.0 * 19.0 * 3.0)).abs() < 1e-9,
            "{range}"
        );
        let own = UavState::new(0.0, 0.0, 0.0);
        let detections = [building(1, 50.0, 0.0, 5.0)];
        let status = building_1_in_inner();
        let alone = react(&own, Some(0.3), &status, &detections);
        let mut far = Vec::new();
        for b in 0..24 {
            let bearing = b as f64 * PI / 12.0;
            let d = range + 2.0;
            let (x, y) = (d * bearing.cos(), d * bearing.sin());
            for (id, turn) in [(10, 0.0), (11, 0.6), (12, -0.6)] {
                // Its intent of step −1… as of step 0: at (x, y) now, heading at the UAV.
                let state = UavState::new(x, y, bearing + PI);
                let i = intent_of(id + 3 * b, 0, Layer::Track, state, vec![turn; 40]);
                assert!((i.position_at(0) - own.position()).norm() > range);
                far.push(i);
            }
        }
        let c = command(
            0,
            &own,
            Some(0.3),
            &status,
            &far,
            &detections,
            &PARAMS,
            &VEHICLE,
            &REGIONS,
        );
        assert_eq!(c, alone);
        // Inside the range a neighbour on a collision course does change it.
        let near = [intent_of(
            99,
            0,
            Layer::Track,
            UavState::new(30.0, 60.0, -0.5 * PI),
            vec![0.0; 40],
        )];
        let c = command(
            0,
            &own,
            Some(0.3),
            &status,
            &near,
            &detections,
            &PARAMS,
            &VEHICLE,
            &REGIONS,
        );
        assert_ne!(c, alone);
    }

    #[test]
    fn nothing_to_do_is_not_valid() {
        let c = react(
            &UavState::new(0.0, 0.0, 0.0),
            None,
            &ConflictStatus::default(),
            &[],
        );
        assert!(!c.valid && c.heading_rate_rad_s == 0.0 && c.primary.is_none());
        assert!(c.predicted.is_empty() && c.controls.is_empty(), "{c:?}");
    }

    #[test]
    fn never_turns_into_a_second_threat() {
        // Primary: a building dead ahead (law: turn right). A second building sits
        // ahead-right, so turning right leads into it: the rule turns left instead.
        let own = UavState::new(0.0, 0.0, 0.0);
        let detections = [building(1, 50.0, 0.0, 5.0), building(2, 45.0, -40.0, 10.0)];
        let status = ConflictStatus {
            inner: true,
            conflicts: vec![
                conflict(1, ObjectKind::Static, Region::Inner, 1.0),
                conflict(2, ObjectKind::Static, Region::Inner, 2.0),
            ],
            ..Default::default()
        };
        let c = react(&own, None, &status, &detections);
        assert!(c.valid && c.primary == Some(1));
        assert!(c.heading_rate_rad_s > 0.0, "{}", c.heading_rate_rad_s);
        // Without the second threat, the right-of-way turn right stands.
        let alone = ConflictStatus {
            inner: true,
            conflicts: vec![status.conflicts[0]],
            ..Default::default()
        };
        assert!(react(&own, None, &alone, &detections[..1]).heading_rate_rad_s < 0.0);
    }

    #[test]
    fn avoids_a_building_that_is_not_in_conflict() {
        // The same geometry, but the building ahead-right is not (yet) a conflict:
        // it is sensed, so the manoeuvre still may not turn into it.
        let own = UavState::new(0.0, 0.0, 0.0);
        let detections = [building(1, 50.0, 0.0, 5.0), building(2, 45.0, -40.0, 10.0)];
        let status = building_1_in_inner();
        let c = react(&own, None, &status, &detections);
        assert!(c.heading_rate_rad_s > 0.0, "{}", c.heading_rate_rad_s);
        // Its plan stays well clear of the second building, and is what
        // `controls` fly.
        let flown = VEHICLE.rollout(&own, &c.controls);
        assert_eq!(flown, c.predicted);
        for s in &c.predicted {
            assert!(detections[1].distance_from(&s.position()) > 40.0, "{s:?}");
        }
    }

    #[test]
    fn commits_to_the_side_it_turned_to_at_the_last_step() {
        // A building dead ahead, entering Ω_i: holding the law's right turn does
        // not keep R_s + 10 m, and no candidate does; each side is exactly as good
        // (mirror images), so the side the UAV already turned to wins, whichever
        // it was, and its plan still keeps clear of R_s.
        let own = UavState::new(0.0, 0.0, 0.0);
        let detections = [building(1, 60.0, 0.0, 5.0)];
        let status = building_1_in_inner();
        let run = |previous| react(&own, previous, &status, &detections);
        let preferred = law(
            &own,
            19.0,
            &detections[0].position,
            &Vector2::zeros(),
            &PARAMS,
            &VEHICLE,
        );
        let law_plan = VEHICLE.rollout(&own, &vec![preferred; 30]);
        assert!(law_plan
            .iter()
            .any(|s| detections[0].distance_from(&s.position()) < 40.0));
        let left = run(Some(0.6));
        let right = run(Some(-0.6));

        assert_eq!(left.heading_rate_rad_s, 0.6);
        assert_eq!(right.heading_rate_rad_s, -0.6);
        let closest = |c: &ReactiveCommand| {
            c.predicted
                .iter()
                .map(|s| detections[0].distance_from(&s.position()))
                .fold(f64::INFINITY, f64::min)
        };
        assert_eq!(closest(&left), closest(&right));
        assert!(closest(&left) > 30.0, "{}", closest(&left));
        for c in [&left, &right] {
            assert!(c.controls.iter().all(|u| u.abs() <= 0.6 && u.is_finite()));
        }
    }

    /// Two UAVs starting at `states` (step 0), each turning at `turning` under its
    /// DMPC, then both flown by this layer in closed loop for 59 steps, with
    /// intents exchanged at k−1 as the runner does. Returns the smallest centre
    /// distance and each UAV's commands.
    fn fly_reactive_pair(mut states: [UavState; 2], turning: [f64; 2]) -> (f64, [Vec<f64>; 2]) {
        let ids = [1u32, 2];
        let mut intents: Vec<Intent> = (0..2)
            .map(|i| {
                intent_of(
                    ids[i],
                    0,
                    hcas_core::Layer::Dmpc,
                    states[i],
                    vec![turning[i]; 30],
                )
            })
            .collect();
        for (s, u) in states.iter_mut().zip(turning) {
            *s = VEHICLE.step(s, u);
        }
        let mut last = turning.map(Some);
        let mut commands = [Vec::new(), Vec::new()];
        let mut min_d = f64::INFINITY;
        for k in 1..60u64 {
            let mut next = Vec::new();
            for i in 0..2 {
                let other = 1 - i;
                let status = ConflictStatus {
                    inner: true,
                    conflicts: vec![conflict(ids[other], ObjectKind::Uav, Region::Inner, 1.0)],
                    ..Default::default()
                };
                let theirs: Vec<Intent> = intents
                    .iter()
                    .filter(|n| n.uav_id != ids[i])
                    .cloned()
                    .collect();
                let c = command(
                    k,
                    &states[i],
                    last[i],
                    &status,
                    &theirs,
                    &[],
                    &PARAMS,
                    &VEHICLE,
                    &REGIONS,
                );
                assert!(c.heading_rate_rad_s.abs() <= 0.6 && c.heading_rate_rad_s.is_finite());
                next.push(intent_of(
                    ids[i],
                    k,
                    hcas_core::Layer::Reactive,
                    states[i],
                    c.controls.clone(),
                ));
                commands[i].push(c.heading_rate_rad_s);
                last[i] = Some(c.heading_rate_rad_s);
            }
            for i in 0..2 {
                states[i] = VEHICLE.step(&states[i], commands[i][commands[i].len() - 1]);
            }
            intents = next;
            min_d = min_d.min((states[0].position() - states[1].position()).norm());
        }
        (min_d, commands)
    }

    #[test]
    fn a_reactive_pair_commits_instead_of_answering_each_others_last_answer() {
        // The intents the two read are each other's reactive plans of k−1. Scored
        // along them, each answered the other's last answer: both flipped ±ω_max
        // step by step and closed to a collision. At constant velocity each commits
        // to one turn (at most one change of sign), the two turn the same way round
        // (mirror images) and the pair keeps R_s.
        let (min_d, commands) = fly_reactive_pair(
            [
                UavState::new(67.0, -22.0, PI),
                UavState::new(0.0, 0.0, -0.6),
            ],
            [0.6, -0.6],
        );
        for c in &commands {
            let flips = c.windows(2).filter(|w| w[0] * w[1] < 0.0).count();
            assert!(flips <= 1, "{flips} sign changes: {c:?}");
        }
        assert!(commands[0][0] * commands[1][0] > 0.0, "{commands:?}");
        assert!(min_d > REGIONS.radius_safe_m, "{min_d}");
    }

    #[test]
    fn against_a_neighbour_both_uavs_turn_the_laws_way_round_whatever_they_flew_before() {
        // UAV 1 at the origin heading east, UAV 2 70 m away at a bearing of 50°
        // heading −70°: θ = +5° for both (P_21 = −P_12, v_21 = −v_12), so the law
        // turns both left. UAV 1's last command was a right turn at ω_max and
        // UAV 2's a left one. The law held for the lookahead is not safe (UAV 1
        // does not answer with it); ranked by closeness to its last command, UAV 1
        // turned right (−ω_max) while UAV 2 turned left. (Alone, this pair passes
        // wider that way, 58 m against 41 m in closed loop: the rule is for the
        // fleet's encounters, where the two turning against each other grazed —
        // 100 seeds, UAV–UAV failures 12 / 12 → 2 / 6.)
        let one = UavState::new(0.0, 0.0, 0.0);
        let bearing = 50f64.to_radians();
        let two = UavState::new(
            70.0 * bearing.cos(),
            70.0 * bearing.sin(),
            -70f64.to_radians(),
        );
        let decide = |own: UavState, id: u32, other: UavState, other_id: u32, last: f64| {
            let status = ConflictStatus {
                inner: true,
                conflicts: vec![conflict(other_id, ObjectKind::Uav, Region::Inner, 1.0)],
                ..Default::default()
            };
            let theirs = intent_of(other_id, 0, hcas_core::Layer::Dmpc, other, vec![-last; 30]);
            let c = command(
                1,
                &own,
                Some(last),
                &status,
                &[theirs],
                &[],
                &PARAMS,
                &VEHICLE,
                &REGIONS,
            );
            assert!(c.valid && c.primary == Some(other_id), "UAV {id}: {c:?}");
            c
        };
        let theta = {
            let p_12 = two.position() - one.position();
            let v_12 = one.velocity(19.0) - two.velocity(19.0);
            p_12.perp(&v_12).atan2(p_12.dot(&v_12))
        };
        assert!((theta - 5f64.to_radians()).abs() < 0.01, "{theta}");
        let c1 = decide(one, 1, two, 2, -0.6);
        let c2 = decide(two, 2, one, 1, 0.6);
        assert_eq!(c1.heading_rate_rad_s, 0.6, "{c1:?}");
        assert!(c2.heading_rate_rad_s > 0.0, "{c2:?}");
        for c in [&c1, &c2] {
            assert!(c.controls.iter().all(|u| u.abs() <= 0.6 && u.is_finite()));
        }
    }

    #[test]
    fn a_neighbours_announced_turn_does_not_change_the_answer() {
        // A neighbour 60 m ahead, closing head-on, whose intent turns left or right
        // (or flies straight): the layer predicts it at its velocity now, so its
        // answer is the same whichever the neighbour announced.
        let own = UavState::new(0.0, 0.0, 0.0);
        let them = UavState::new(60.0, 3.0, PI);
        let status = ConflictStatus {
            inner: true,
            conflicts: vec![conflict(2, ObjectKind::Uav, Region::Inner, 1.0)],
            ..Default::default()
        };
        let answer = |turn: f64| {
            let intent = intent_of(2, 99, hcas_core::Layer::Reactive, them, vec![turn; 30]);
            command(
                100,
                &own,
                None,
                &status,
                &[intent],
                &[],
                &PARAMS,
                &VEHICLE,
                &REGIONS,
            )
        };
        // (Its velocity is that of the intent's first planned step, which the
        // announced turn bends by 0.06 rad: the answers agree to within that.)
        let straight = answer(0.0);
        assert!(
            straight.valid && straight.heading_rate_rad_s < 0.0,
            "{straight:?}"
        );
        for turn in [-0.6, 0.6] {
            let a = answer(turn).heading_rate_rad_s;
            assert!(
                (a - straight.heading_rate_rad_s).abs() < 0.05,
                "{turn}: {a}"
            );
        }
    }

    #[test]
    fn middle_region_conflicts_alone_do_not_activate_the_layer() {
        let status = ConflictStatus {
            middle: true,
            conflicts: vec![conflict(1, ObjectKind::Static, Region::Middle, 1.0)],
            ..Default::default()
        };
        let c = react(
            &UavState::new(0.0, 0.0, 0.0),
            None,
            &status,
            &[building(1, 65.0, 0.0, 2.0)],
        );
        assert!(!c.valid);
        assert!(c.predicted.is_empty() && c.controls.is_empty(), "{c:?}");
    }
}
