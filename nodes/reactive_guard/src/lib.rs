//! The library behind the `reactive_guard` node: the paper's inner layer (its eq. for
//! u_i), the last guarantee of separation.
//!
//! # The law
//! ```text
//! u_i = ρ k_ψ ( ½ acos( v_ij·P_ij / (|v_ij||P_ij|) ) − π/4 ),   saturated to ±ω_max
//! ```
//! - `P_ij = p_j − p_i`: from UAV i to the threat j (the line of sight) \[m\].
//! - `v_ij = v_i − v_j`: UAV i's velocity relative to the threat [m/s]; a static
//!   obstacle has v_j = 0.
//! - `θ` = the signed angle from P_ij to v_ij (counter-clockwise positive), so the
//!   acos is |θ|: 0 on a collision course, π/2 when v_ij ⊥ P_ij (closest approach
//!   now), π when moving straight apart.
//! - `ρ = −sign(θ)`: for |θ| < π/2 the command turns v_ij away from the line of
//!   sight (u has the sign of θ), with the largest rate k_ψπ/4 on a collision course
//!   and none at closest approach; past it (|θ| > π/2) it turns back towards the
//!   path-keeping tangent. Dead ahead (|θ| < `head_on_tolerance_rad`) the tie is
//!   broken by a right-of-way: **turn right** (ρ = +1, u = −k_ψπ/4). Both UAVs of a
//!   head-on pair see the other dead ahead, so both turn right and pass port to port.
//! - `k_ψ` [1/s] turns the desired heading change into a rate; k_ψ ≤ ω_max/(π/4)
//!   ≈ 0.76 keeps the law unsaturated.
//!
//! # Choosing the manoeuvre (a rule of this project; the paper defers to IEEE 8996560)
//! 1. Threats are the conflicts in Ω_i (or already within R_s), most imminent first
//!    (earliest predicted minimum distance). The law applied to the most imminent
//!    one gives the **preferred** command.
//! 2. Every known object is checked, not only those in conflict: every neighbour
//!    and every sensed object (static, or dynamic), so a manoeuvre never turns
//!    into a building or a second UAV that is not (yet) a conflict. Moving objects
//!    are predicted at constant velocity, **neighbours included**: their position
//!    and velocity at k come from their intent, the rest of the intent is not
//!    used. A neighbour's intent is its own plan of k−1, in Ω_i its reactive plan,
//!    chosen against this UAV's plan of k−2: scoring against it made the two UAVs
//!    of a pair answer each other's last answer and both flip ±ω_max every step
//!    while closing (seed 54, probabilistic, steps 603–614, with the detector
//!    keeping neighbours in Ω_i: 1 m predicted, a collision). At constant velocity
//!    the prediction does not depend on what the other chose, as in the paper's
//!    law, which uses the current P_ij and v_ij only; both UAVs of a head-on pair
//!    then see mirror images and turn right.
//! 3. Candidates: the preferred command held for `lookahead_s`, and turns at
//!    ±ω_max and ±ω_max/2 held for j·`hold_step_s` (j = 1, 2, … up to
//!    `lookahead_s`) and then flown straight. Each is scored by its smallest
//!    predicted surface distance from every object over `lookahead_s` (the
//!    closed-form closest approach between samples).
//! 4. A candidate is **safe** when its score is at least R_s + `safe_margin_m`. The
//!    preferred command is kept while it is safe. Otherwise the candidates are
//!    ranked by: predicted clear of R_s (score ≥ R_s) first; then, when the most
//!    imminent threat is a neighbour UAV, those that turn the law's way (the sign
//!    of the preferred command), safe or not; then safe before unsafe; then the
//!    first command closest to the command applied at k−1, then the shorter turn;
//!    among candidates not clear of R_s, the higher score. θ is the same for both
//!    UAVs of a pair (P_ji = −P_ij, v_ji = −v_ij), so the law turns both the same
//!    way round; a UAV that left its law for the side of its last command undid
//!    its neighbour's manoeuvre (seeds 13 and 84, deterministic: one UAV turned
//!    with the law, the other against it, and they passed at 29.2–29.8 m). The
//!    commitment to the last command keeps an engagement on one side instead of
//!    alternating left and right as the most imminent threat changes.
//!
//! Its answer is `valid = false` when there is no inner threat (nothing to do).

use hcas_core::conflict::{Conflict, ConflictStatus};
use hcas_core::geometry::min_distance;
use hcas_core::intent::Intent;
use hcas_core::params::{ParamError, ParamSet};
use hcas_core::regions::{Region, RegionParams};
use hcas_core::{ObjectKind, ObjectSnapshot, UavState, VehicleParams};
use nalgebra::{Point2, Vector2};
use std::f64::consts::FRAC_PI_4;

/// Reactive-guard parameters (`reactive_guard.*`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReactiveParams {
    /// k_ψ [1/s] (> 0).
    pub gain_per_s: f64,
    /// |θ| below this is "dead ahead": the right-of-way applies \[rad\] (≥ 0).
    pub head_on_tolerance_rad: f64,
    /// How far ahead candidates are scored \[s\] (> 0).
    pub lookahead_s: f64,
    /// Turn durations of the candidates are multiples of this \[s\] (> 0).
    pub hold_step_s: f64,
    /// A candidate whose predicted surface distance from every object stays at least
    /// R_s + this is safe \[m\] (≥ 0).
    pub safe_margin_m: f64,
}

impl ReactiveParams {
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        Ok(Self {
            gain_per_s: p.positive("reactive_guard.gain_per_s", "1/s")?,
            head_on_tolerance_rad: p.non_negative("reactive_guard.head_on_tolerance_rad", "rad")?,
            lookahead_s: p.positive("reactive_guard.lookahead_s", "s")?,
            hold_step_s: p.positive("reactive_guard.hold_step_s", "s")?,
            safe_margin_m: p.non_negative("reactive_guard.safe_margin_m", "m")?,
        })
    }
}

/// A threat as the law sees it: where it is and how it moves now.
#[derive(Debug, Clone, PartialEq)]
pub struct Threat {
    pub id: u32,
    pub kind: ObjectKind,
    pub radius_m: f64,
    /// Predicted centre positions at k, k+1, … (at least one).
    pub track: Vec<Point2<f64>>,
    /// Velocity now [m/s].
    pub velocity: Vector2<f64>,
}

/// The layer's answer.
#[derive(Debug, Clone, PartialEq)]
pub struct ReactiveCommand {
    pub heading_rate_rad_s: f64,
    /// Own states at k+1, … of the chosen manoeuvre over the lookahead.
    pub predicted: Vec<UavState>,
    /// Its inputs [rad/s]; `controls[0]` is `heading_rate_rad_s`.
    pub controls: Vec<f64>,
    pub valid: bool,
    /// The threat the law was applied to.
    pub primary: Option<u32>,
}

/// The law for one threat: own state `own` at speed V, threat at `p_j` moving with `v_j`.
pub fn law(
    own: &UavState,
    speed_m_s: f64,
    p_j: &Point2<f64>,
    v_j: &Vector2<f64>,
    params: &ReactiveParams,
    vehicle: &VehicleParams,
) -> f64 {
    let p_ij = p_j - own.position();
    let v_ij = own.velocity(speed_m_s) - v_j;
    if p_ij.norm() == 0.0 || v_ij.norm() == 0.0 {
        return 0.0;
    }
    let theta = p_ij.perp(&v_ij).atan2(p_ij.dot(&v_ij));
    let rho = if theta.abs() < params.head_on_tolerance_rad {
        1.0
    } else {
        -theta.signum()
    };
    let cos = (v_ij.dot(&p_ij) / (v_ij.norm() * p_ij.norm())).clamp(-1.0, 1.0);
    vehicle.saturate(rho * params.gain_per_s * (0.5 * cos.acos() - FRAC_PI_4))
}

/// Centre positions `samples` steps `period_s` apart from `position`, at constant
/// `velocity`.
fn constant_velocity_track(
    position: Point2<f64>,
    velocity: Vector2<f64>,
    samples: usize,
    period_s: f64,
) -> Vec<Point2<f64>> {
    (0..samples)
        .map(|j| position + velocity * (j as f64 * period_s))
        .collect()
}

impl Threat {
    /// A neighbour at constant velocity: its position and velocity at step `step`
    /// from its intent, `samples` positions `period_s` apart (see the crate doc,
    /// rule 2, for why not along its intent).
    fn neighbour(i: &Intent, step: u64, samples: usize, period_s: f64) -> Self {
        let position = i.position_at(step);
        let velocity = i.velocity_at(step);
        Threat {
            id: i.uav_id,
            kind: ObjectKind::Uav,
            radius_m: 0.0,
            track: constant_velocity_track(position, velocity, samples, period_s),
            velocity,
        }
    }

    /// A sensed object at constant velocity, `samples` positions `period_s` apart.
    fn object(o: &ObjectSnapshot, samples: usize, period_s: f64) -> Self {
        Threat {
            id: o.id,
            kind: o.kind,
            radius_m: o.radius_m,
            track: constant_velocity_track(o.position, o.velocity, samples, period_s),
            velocity: o.velocity,
        }
    }
}

/// Builds the threats of the conflicts (in their order) from intents and detections.
pub fn threats(
    step: u64,
    conflicts: &[Conflict],
    intents: &[Intent],
    detections: &[ObjectSnapshot],
    samples: usize,
    period_s: f64,
) -> Vec<Threat> {
    conflicts
        .iter()
        .filter_map(|c| match c.kind {
            ObjectKind::Uav => intents
                .iter()
                .find(|i| i.uav_id == c.object_id)
                .map(|i| Threat::neighbour(i, step, samples, period_s)),
            _ => detections
                .iter()
                .find(|o| o.id == c.object_id)
                .map(|o| Threat::object(o, samples, period_s)),
        })
        .collect()
}

/// The threats of every known object: every neighbour intent and every detection.
fn everything(
    step: u64,
    intents: &[Intent],
    detections: &[ObjectSnapshot],
    samples: usize,
    period_s: f64,
) -> Vec<Threat> {
    let neighbours = intents
        .iter()
        .map(|i| Threat::neighbour(i, step, samples, period_s));
    let objects = detections
        .iter()
        .map(|o| Threat::object(o, samples, period_s));
    neighbours.chain(objects).collect()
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
    let steps = ((params.lookahead_s / vehicle.period_s).round() as usize).max(1);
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
        return ReactiveCommand {
            heading_rate_rad_s: 0.0,
            predicted: vehicle.rollout(own, &vec![0.0; steps]),
            controls: vec![0.0; steps],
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
    use std::f64::consts::PI;

    const VEHICLE: VehicleParams = VehicleParams {
        speed_m_s: 19.0,
        max_heading_rate_rad_s: 0.6,
        period_s: 0.1,
    };
    const PARAMS: ReactiveParams = ReactiveParams {
        gain_per_s: 0.6 / FRAC_PI_4,
        head_on_tolerance_rad: 0.02,
        lookahead_s: 3.0,
        hold_step_s: 0.5,
        safe_margin_m: 10.0,
    };
    const REGIONS: RegionParams = RegionParams {
        radius_safe_m: 30.0,
        radius_inner_m: 55.0,
        radius_middle_m: 70.0,
        radius_outer_m: 80.0,
        radius_detect_m: 100.0,
    };

    fn u(own: UavState, p: Point2<f64>, v: Vector2<f64>, params: &ReactiveParams) -> f64 {
        law(&own, 19.0, &p, &v, params, &VEHICLE)
    }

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

    #[test]
    fn zero_when_relative_velocity_is_perpendicular_to_the_line_of_sight() {
        // Threat due north, own heading east, threat still: v_ij ⊥ P_ij.
        let x = u(
            UavState::new(0.0, 0.0, 0.0),
            Point2::new(0.0, 50.0),
            Vector2::zeros(),
            &PARAMS,
        );
        assert!(x.abs() < 1e-12, "{x}");
    }

    #[test]
    fn extremes_are_k_pi_over_4() {
        let k = PARAMS.gain_per_s;
        // Dead ahead, closing: right-of-way, turn right at k·π/4.
        let dead = u(
            UavState::new(0.0, 0.0, 0.0),
            Point2::new(50.0, 0.0),
            Vector2::zeros(),
            &PARAMS,
        );
        assert!((dead + k * FRAC_PI_4).abs() < 1e-12, "{dead}");
        // Almost dead ahead but the threat lies slightly right (θ > 0 beyond the
        // tolerance): turn left, close to +k·π/4.
        let p = Point2::new(50.0 * 0.1f64.cos(), -50.0 * 0.1f64.sin());
        let left = u(UavState::new(0.0, 0.0, 0.0), p, Vector2::zeros(), &PARAMS);
        assert!((left - k * (FRAC_PI_4 - 0.05)).abs() < 1e-9, "{left}");
        // Moving straight apart: magnitude k·π/4 again.
        let apart = u(
            UavState::new(0.0, 0.0, PI),
            Point2::new(50.0, 1e-3),
            Vector2::zeros(),
            &PARAMS,
        );
        assert!((apart.abs() - k * FRAC_PI_4).abs() < 1e-4, "{apart}");
    }

    #[test]
    fn saturates_at_omega_max() {
        let strong = ReactiveParams {
            gain_per_s: 3.0,
            ..PARAMS
        };
        let x = u(
            UavState::new(0.0, 0.0, 0.0),
            Point2::new(50.0, 0.0),
            Vector2::zeros(),
            &strong,
        );
        assert_eq!(x, -0.6);
        // With k_ψ ≤ 0.76 the law never saturates.
        for i in 0..360 {
            let a = i as f64 * PI / 180.0;
            let x = u(
                UavState::new(0.0, 0.0, a),
                Point2::new(40.0, 7.0),
                Vector2::new(3.0, -1.0),
                &PARAMS,
            );
            assert!(x.abs() <= 0.6 + 1e-12 && x.is_finite());
        }
    }

    #[test]
    fn both_uavs_of_a_head_on_pair_turn_right() {
        let a = UavState::new(0.0, 0.0, 0.0);
        let b = UavState::new(50.0, 0.0, PI);
        let ua = u(a, b.position(), b.velocity(19.0), &PARAMS);
        let ub = u(b, a.position(), a.velocity(19.0), &PARAMS);
        assert!(ua < 0.0 && ub < 0.0, "{ua} {ub}");
        assert_eq!(ua, ub);
    }

    #[test]
    fn turns_away_from_the_side_the_threat_is_on() {
        // Threat ahead-left closing: v_ij points right of the line of sight, θ < 0 ⇒ turn right.
        let x = u(
            UavState::new(0.0, 0.0, 0.0),
            Point2::new(40.0, 15.0),
            Vector2::zeros(),
            &PARAMS,
        );
        assert!(x < 0.0);
        let y = u(
            UavState::new(0.0, 0.0, 0.0),
            Point2::new(40.0, -15.0),
            Vector2::zeros(),
            &PARAMS,
        );
        assert!(y > 0.0);
        assert!((x + y).abs() < 1e-12);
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

    fn obstacle(id: u32, x: f64, y: f64, r: f64) -> ObjectSnapshot {
        ObjectSnapshot {
            id,
            kind: ObjectKind::Static,
            position: Point2::new(x, y),
            velocity: Vector2::zeros(),
            radius_m: r,
        }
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
    }

    #[test]
    fn never_turns_into_a_second_threat() {
        // Primary: a building dead ahead (law: turn right). A second building sits
        // ahead-right, so turning right leads into it: the rule turns left instead.
        let own = UavState::new(0.0, 0.0, 0.0);
        let detections = [obstacle(1, 50.0, 0.0, 5.0), obstacle(2, 45.0, -40.0, 10.0)];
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
        let detections = [obstacle(1, 50.0, 0.0, 5.0), obstacle(2, 45.0, -40.0, 10.0)];
        let status = ConflictStatus {
            inner: true,
            conflicts: vec![conflict(1, ObjectKind::Static, Region::Inner, 1.0)],
            ..Default::default()
        };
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
        let detections = [obstacle(1, 60.0, 0.0, 5.0)];
        let status = ConflictStatus {
            inner: true,
            conflicts: vec![conflict(1, ObjectKind::Static, Region::Inner, 1.0)],
            ..Default::default()
        };
        let run = |previous| react(&own, previous, &status, &detections);
        let preferred = u(own, detections[0].position, Vector2::zeros(), &PARAMS);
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

    /// The intent UAV `id` sends at step k from `state`, flying `controls` (of
    /// `layer`).
    fn intent_of(
        id: u32,
        k: u64,
        layer: hcas_core::Layer,
        state: UavState,
        controls: Vec<f64>,
    ) -> Intent {
        Intent {
            uav_id: id,
            step: k,
            layer,
            dt_s: VEHICLE.period_s,
            speed_m_s: VEHICLE.speed_m_s,
            state,
            predicted: VEHICLE.rollout(&state, &controls),
            controls,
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
            &[obstacle(1, 65.0, 0.0, 2.0)],
        );
        assert!(!c.valid);
        assert_eq!(c.predicted.len(), 30);
    }
}
