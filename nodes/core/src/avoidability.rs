//! The avoidability oracle: could some admissible manoeuvre have prevented a failure?
//!
//! A failure (see [`crate::metrics`]: a UAV comes within R_s of an object at sample k_f)
//! is **avoidable** when, from the step k₀ the UAV first perceived the object, some
//! heading-rate sequence with |u| ≤ ω_max, flown at V with the RK2 step of
//! [`VehicleParams::step`] and period T, keeps the distance to that object's *recorded*
//! trajectory above R_s at every sample from k₀ + 1 to k_f + `hold_s`/T (or to the run's
//! last frame, whichever comes first). Distances are measured as failures are: centre to
//! centre from a UAV, to the surface of an obstacle. Only that one object counts: the
//! question is whether this failure had an escape, not whether the fleet had a plan.
//!
//! **Perceived** means: for an obstacle, in the UAV's detections; for a neighbour UAV,
//! in its conflict detector's conflicts (its intent predicted in conflict). The start
//! k₀ is the first step of the perception episode the failure ends (an episode ends
//! after a gap of more than `perception_gap_s` without perception), and at most
//! `lookback_s` before the failure; if the UAV was then within R_s of the object (the
//! episode of the pair's last failure), from the first step after it left. A failure not
//! perceived before k_f is unavoidable for the UAV ("not perceived").
//!
//! **The search** is a branch-and-bound over escapes of at most [`MAX_SEGMENTS`]
//! segments, each a constant rate in {+ω_max, −ω_max, 0}, switching at step boundaries;
//! the last segment lasts to the window's end. The extremals of the bounded-turn-rate
//! unicycle are arcs at ±ω_max and straight lines (Dubins' CSC/CCC words), so the family
//! holds the hard turns either way, turn-then-straight and turn–straight–turn escapes at
//! the resolution of one step. Depth first: each segment is flown for as long as it stays
//! clear, then the switches are tried from the latest to the earliest; a branch stops at
//! its first sample within R_s, which disposes of every continuation of it at once.
//!
//! - **Avoidable** is exact: the verdict carries the escape, replayed with the model and
//!   checked at every sample of the window.
//! - **No escape** is relative to the family and its one-step switching resolution.
//! - **Undecided**: the search flew more than [`MAX_SEARCH_SAMPLES`] samples without an
//!   answer (reported, never counted as either).

use std::collections::{HashMap, VecDeque};

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use crate::kinematics::{UavState, VehicleParams};
use crate::metrics::{FailureEvent, TruthFrame};
use crate::object::ObjectKind;
use crate::params::{ParamError, ParamSet};

/// The most segments of an escape (two switches).
pub const MAX_SEGMENTS: usize = 3;

/// The most samples one search flies before it answers "undecided".
pub const MAX_SEARCH_SAMPLES: u64 = 20_000_000;

/// `oracle.*` of the simulator's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OracleParams {
    /// How long after the failure an escape must still be clear \[s\].
    pub hold_s: f64,
    /// The search starts at most this long before the failure \[s\].
    pub lookback_s: f64,
    /// A perception gap longer than this starts a new perception episode \[s\].
    pub perception_gap_s: f64,
}

impl OracleParams {
    /// Reads `oracle.hold_s`, `oracle.lookback_s` and `oracle.perception_gap_s`.
    pub fn from_params(p: &ParamSet) -> Result<Self, ParamError> {
        Ok(Self {
            hold_s: p.in_range("oracle.hold_s", "s", 0.0, 600.0)?,
            lookback_s: p.positive_at_most("oracle.lookback_s", "s", 600.0)?,
            perception_gap_s: p.in_range("oracle.perception_gap_s", "s", 0.0, 600.0)?,
        })
    }

    /// A duration in whole steps of `period_s`, rounded to the nearest.
    pub fn steps(duration_s: f64, period_s: f64) -> u64 {
        (duration_s / period_s).round() as u64
    }
}

/// One constant-rate piece of an escape.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// u [rad/s]: +ω_max (left), −ω_max (right) or 0.
    pub heading_rate_rad_s: f64,
    /// Steps of T it is held.
    pub steps: u64,
}

/// A manoeuvre that would have kept the UAV clear of the object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Escape {
    /// k₀: the escape's first command is applied over k₀ → k₀ + 1.
    pub start_step: u64,
    /// The UAV's recorded state at k₀.
    pub start: UavState,
    /// Flown in order, to the end of the window.
    pub segments: Vec<Segment>,
    /// Its smallest distance to the object over the window \[m\] (> R_s).
    pub min_distance_m: f64,
    /// T of the model it was flown with \[s\].
    pub period_s: f64,
}

impl Escape {
    /// The escape's states at k₀, k₀ + 1, … to the end of its window.
    pub fn states(&self, vehicle: &VehicleParams) -> Vec<UavState> {
        let mut states = vec![self.start];
        let mut s = self.start;
        for seg in &self.segments {
            for _ in 0..seg.steps {
                s = vehicle.step(&s, seg.heading_rate_rad_s);
                states.push(s);
            }
        }
        states
    }

    /// "L 3.2 s, S 1.0 s, R on": each segment and how long it is held (L left, R
    /// right, S straight; the last lasts to the window's end).
    pub fn describe(&self) -> String {
        let n = self.segments.len();
        self.segments
            .iter()
            .enumerate()
            .map(|(i, s)| {
                let turn = match s.heading_rate_rad_s {
                    u if u > 0.0 => "L",
                    u if u < 0.0 => "R",
                    _ => "S",
                };
                if i + 1 == n {
                    format!("{turn} on")
                } else {
                    format!("{turn} {:.1} s", s.steps as f64 * self.period_s)
                }
            })
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// The oracle's verdict on one failure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "verdict", rename_all = "snake_case")]
pub enum Avoidability {
    /// Some admissible manoeuvre from k₀ kept the UAV clear: this one.
    Avoidable(Escape),
    /// No escape of the searched family from k₀ keeps clear.
    NoEscape { start_step: u64 },
    /// The UAV had not perceived the object before the failure.
    NotPerceived,
    /// The search ran out of its sample budget.
    Undecided { start_step: u64 },
}

impl Avoidability {
    pub fn is_avoidable(&self) -> bool {
        matches!(self, Avoidability::Avoidable(_))
    }

    /// Whether the verdict is that no admissible manoeuvre could have prevented it.
    pub fn is_unavoidable(&self) -> bool {
        matches!(
            self,
            Avoidability::NoEscape { .. } | Avoidability::NotPerceived
        )
    }

    /// One table cell: "avoidable: L 2.1 s, S on (from step 812)", "unavoidable: no
    /// escape from step 812", "unavoidable: not perceived", "undecided from step 812".
    pub fn describe(&self) -> String {
        match self {
            Avoidability::Avoidable(e) => {
                format!("avoidable: {} (from step {})", e.describe(), e.start_step)
            }
            Avoidability::NoEscape { start_step } => {
                format!("unavoidable: no escape from step {start_step}")
            }
            Avoidability::NotPerceived => "unavoidable: not perceived".to_string(),
            Avoidability::Undecided { start_step } => {
                format!("undecided from step {start_step} (search budget)")
            }
        }
    }
}

/// One search: a UAV's state at k₀ and one object's recorded trajectory over the window.
#[derive(Debug, Clone, Copy)]
pub struct EscapeQuery<'a> {
    pub vehicle: &'a VehicleParams,
    pub radius_safe_m: f64,
    pub start_step: u64,
    /// The UAV's recorded state at k₀.
    pub start: UavState,
    /// The object's centre at k₀, k₀ + 1, … to the window's end (at least two samples
    /// for a window of one step).
    pub object: &'a [Point2<f64>],
    /// 0 for a UAV.
    pub object_radius_m: f64,
}

/// The verdict for one query (see the module docs).
pub fn search(q: &EscapeQuery) -> Avoidability {
    let rate = q.vehicle.max_heading_rate_rad_s;
    let mut s = Search {
        q,
        rates: [rate, -rate, 0.0],
        end: q.object.len().saturating_sub(1),
        flown: 0,
        segments: Vec::with_capacity(MAX_SEGMENTS),
    };
    if s.end == 0 {
        return Avoidability::NoEscape {
            start_step: q.start_step,
        };
    }
    match s.branch(q.start, 0, None) {
        Outcome::Found => {
            let escape = Escape {
                start_step: q.start_step,
                start: q.start,
                segments: s.segments.clone(),
                min_distance_m: f64::INFINITY,
                period_s: q.vehicle.period_s,
            };
            let min_distance_m = escape
                .states(q.vehicle)
                .iter()
                .zip(q.object)
                .skip(1)
                .map(|(u, o)| s.distance_m(u, o))
                .fold(f64::INFINITY, f64::min);
            Avoidability::Avoidable(Escape {
                min_distance_m,
                ..escape
            })
        }
        Outcome::Exhausted => Avoidability::NoEscape {
            start_step: q.start_step,
        },
        Outcome::OverBudget => Avoidability::Undecided {
            start_step: q.start_step,
        },
    }
}

enum Outcome {
    Found,
    Exhausted,
    OverBudget,
}

struct Search<'a> {
    q: &'a EscapeQuery<'a>,
    /// Tried in this order.
    rates: [f64; 3],
    /// Index of the window's last sample.
    end: usize,
    /// Samples flown so far (the budget).
    flown: u64,
    /// The branch being explored; the escape once found.
    segments: Vec<Segment>,
}

impl Search<'_> {
    fn distance_m(&self, uav: &UavState, object: &Point2<f64>) -> f64 {
        (uav.position() - object).norm() - self.q.object_radius_m
    }

    /// Escapes from `from`, the state at sample `at`, whose next segment is not rate
    /// `last` (that would lengthen the previous segment, already tried).
    fn branch(&mut self, from: UavState, at: usize, last: Option<usize>) -> Outcome {
        let depth = self.segments.len();
        let mut states = Vec::new();
        let rates = self.rates;
        for (i, &u) in rates.iter().enumerate() {
            if Some(i) == last {
                continue;
            }
            states.clear();
            let mut s = from;
            while at + states.len() < self.end {
                self.flown += 1;
                if self.flown > MAX_SEARCH_SAMPLES {
                    return Outcome::OverBudget;
                }
                s = self.q.vehicle.step(&s, u);
                let k = at + states.len() + 1;
                if self.distance_m(&s, &self.q.object[k]) <= self.q.radius_safe_m {
                    break;
                }
                states.push(s);
            }
            if at + states.len() == self.end {
                self.segments.push(Segment {
                    heading_rate_rad_s: u,
                    steps: states.len() as u64,
                });
                return Outcome::Found;
            }
            if depth + 1 < MAX_SEGMENTS {
                // Switch after `t` steps of u, latest first.
                let flown_here = std::mem::take(&mut states);
                for t in (1..=flown_here.len()).rev() {
                    self.segments.push(Segment {
                        heading_rate_rad_s: u,
                        steps: t as u64,
                    });
                    match self.branch(flown_here[t - 1], at + t, Some(i)) {
                        Outcome::Exhausted => {
                            self.segments.pop();
                        }
                        done => return done,
                    }
                }
                states = flown_here;
            }
        }
        Outcome::Exhausted
    }
}

/// One frame as the judge keeps it: each UAV's state and each obstacle's centre and
/// radius, in the frame's order.
#[derive(Debug, Clone, Default)]
struct Sample {
    step: u64,
    uavs: Vec<(u32, UavState)>,
    obstacles: Vec<(u32, Point2<f64>, f64)>,
}

impl Sample {
    /// The object's centre and radius at this sample.
    fn object(&self, kind: ObjectKind, id: u32) -> Option<(Point2<f64>, f64)> {
        match kind {
            ObjectKind::Uav => self
                .uavs
                .iter()
                .find(|u| u.0 == id)
                .map(|u| (u.1.position(), 0.0)),
            _ => self
                .obstacles
                .iter()
                .find(|o| o.0 == id)
                .map(|o| (o.1, o.2)),
        }
    }
}

/// A perception episode of one (UAV, object) pair: its first and last steps.
#[derive(Debug, Clone, Copy)]
struct Episode {
    first: u64,
    last: u64,
}

/// Judges the failures of a run as its frames arrive (see the module docs): keeps the
/// frames of the last `lookback_s + hold_s`, each pair's perception episode, and judges
/// a failure once its window is complete (or the run has ended).
#[derive(Debug, Clone)]
pub struct Judge {
    /// The model every UAV flies (the simulator's).
    vehicle: VehicleParams,
    radius_safe_m: f64,
    hold_steps: u64,
    lookback_steps: u64,
    gap_steps: u64,
    episodes: HashMap<(u32, u32), Episode>,
    samples: VecDeque<Sample>,
    /// Failures waiting for their window: (index in the run's failures, failure,
    /// start step or none when not perceived).
    pending: Vec<(usize, FailureEvent, Option<u64>)>,
    /// By failure index; `None` while pending.
    verdicts: Vec<Option<Avoidability>>,
}

impl Judge {
    /// `vehicle` is the model the simulator flies every UAV with.
    pub fn new(params: &OracleParams, radius_safe_m: f64, vehicle: VehicleParams) -> Self {
        let period_s = vehicle.period_s;
        Self {
            vehicle,
            radius_safe_m,
            hold_steps: OracleParams::steps(params.hold_s, period_s),
            lookback_steps: OracleParams::steps(params.lookback_s, period_s).max(1),
            gap_steps: OracleParams::steps(params.perception_gap_s, period_s),
            episodes: HashMap::new(),
            samples: VecDeque::new(),
            pending: Vec::new(),
            verdicts: Vec::new(),
        }
    }

    /// UAV `uav_id` perceived `object_id` at `step` (a detection, or a neighbour in
    /// its conflicts).
    pub fn perceived(&mut self, step: u64, uav_id: u32, object_id: u32) {
        let gap = self.gap_steps;
        self.episodes
            .entry((uav_id, object_id))
            .and_modify(|e| {
                if step > e.last + gap + 1 {
                    e.first = step;
                }
                e.last = e.last.max(step);
            })
            .or_insert(Episode {
                first: step,
                last: step,
            });
    }

    /// The next frame, then the failures that entered at it (in the run's order).
    pub fn add(&mut self, frame: &TruthFrame, failures: &[FailureEvent]) {
        let mut sample = if self.samples.len() as u64 > self.lookback_steps + self.hold_steps {
            self.samples.pop_front().unwrap_or_default()
        } else {
            Sample::default()
        };
        sample.step = frame.step;
        sample.uavs.clear();
        sample
            .uavs
            .extend(frame.uavs.iter().map(|u| (u.id, u.state)));
        sample.obstacles.clear();
        sample.obstacles.extend(
            frame
                .obstacles
                .iter()
                .map(|o| (o.id, o.position, o.radius_m)),
        );
        self.samples.push_back(sample);
        for f in failures {
            // Perceived up to the step before the failure's sample, and not long before.
            let start = self
                .episodes
                .remove(&(f.uav_id, f.object_id))
                .filter(|e| {
                    e.first < f.step && e.last + self.gap_steps + 1 >= f.step.saturating_sub(1)
                })
                .map(|e| e.first.max(f.step.saturating_sub(self.lookback_steps)));
            self.pending.push((self.verdicts.len(), *f, start));
            self.verdicts.push(None);
        }
        let now = frame.step;
        let hold = self.hold_steps;
        let (due, wait): (Vec<_>, Vec<_>) = std::mem::take(&mut self.pending)
            .into_iter()
            .partition(|p| p.1.step + hold <= now);
        self.pending = wait;
        for (i, f, start) in due {
            self.verdicts[i] = Some(self.judge(&f, start));
        }
    }

    /// The verdict of every failure added, in order (the pending ones judged on the
    /// frames so far).
    pub fn verdicts(&self) -> Vec<Avoidability> {
        let mut v = self.verdicts.clone();
        for (i, f, start) in &self.pending {
            v[*i] = Some(self.judge(f, *start));
        }
        v.into_iter().flatten().collect()
    }

    fn judge(&self, f: &FailureEvent, start: Option<u64>) -> Avoidability {
        let Some(start_step) = start else {
            return Avoidability::NotPerceived;
        };
        let end = f.step + self.hold_steps;
        let window = self
            .samples
            .iter()
            .skip_while(|s| s.step < start_step)
            .take_while(|s| s.step <= end);
        let mut object = Vec::new();
        let mut radius_m = 0.0;
        // The UAV's state at the start: the first sample of the window at which it is
        // clear of the object (an episode that began inside R_s, the pair's last
        // failure, starts once it left).
        let mut own = None;
        for s in window {
            let Some((centre, r)) = s.object(f.object_kind, f.object_id) else {
                break;
            };
            if own.is_none() {
                let Some(u) = s.uavs.iter().find(|u| u.0 == f.uav_id) else {
                    break;
                };
                if (u.1.position() - centre).norm() - r <= self.radius_safe_m {
                    continue;
                }
                own = Some((s.step, u.1));
                radius_m = r;
            }
            object.push(centre);
        }
        let Some((start_step, state)) = own.filter(|o| o.0 < f.step) else {
            return Avoidability::NotPerceived;
        };
        search(&EscapeQuery {
            vehicle: &self.vehicle,
            radius_safe_m: self.radius_safe_m,
            start_step,
            start: state,
            object: &object,
            object_radius_m: radius_m,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::tests::VEHICLE;

    const R_S: f64 = 30.0;

    /// An object starting at `(x0, y0)` moving at `(vx, vy)` [m/s], sampled every T
    /// for `samples` samples.
    fn moving(x0: f64, y0: f64, vx: f64, vy: f64, samples: usize) -> Vec<Point2<f64>> {
        let t = VEHICLE.period_s;
        (0..samples)
            .map(|k| Point2::new(x0 + vx * t * k as f64, y0 + vy * t * k as f64))
            .collect()
    }

    fn query<'a>(object: &'a [Point2<f64>], radius_m: f64) -> EscapeQuery<'a> {
        EscapeQuery {
            vehicle: &VEHICLE,
            radius_safe_m: R_S,
            start_step: 100,
            start: UavState::new(0.0, 0.0, 0.0),
            object,
            object_radius_m: radius_m,
        }
    }

    /// The escape, replayed independently of the search: admissible rates, the
    /// window's length, and clear of the object at every sample after the start.
    fn assert_escape_clears(e: &Escape, object: &[Point2<f64>], radius_m: f64) {
        let mut controls = Vec::new();
        for s in &e.segments {
            assert!(s.heading_rate_rad_s.abs() <= VEHICLE.max_heading_rate_rad_s);
            controls.extend(std::iter::repeat_n(s.heading_rate_rad_s, s.steps as usize));
        }
        assert_eq!(
            controls.len() + 1,
            object.len(),
            "the escape covers the window"
        );
        let states = VEHICLE.rollout(&e.start, &controls);
        let min = states
            .iter()
            .zip(&object[1..])
            .map(|(s, o)| (s.position() - o).norm() - radius_m)
            .fold(f64::INFINITY, f64::min);
        assert!(min > R_S, "escape comes within {min} m");
        assert!((min - e.min_distance_m).abs() < 1e-9);
        assert!(e.segments.len() <= MAX_SEGMENTS);
    }

    #[test]
    fn a_building_dead_ahead_at_the_sensor_range_is_avoidable() {
        // A 20 m building 100 m ahead (surface 80 m): a hard turn gives a circle of
        // radius ≈ V/ω = 31.7 m whose farthest point ahead is 31.7 m < 80 − 30 m.
        let object = vec![Point2::new(100.0, 0.0); 200];
        let verdict = search(&query(&object, 20.0));
        let Avoidability::Avoidable(e) = &verdict else {
            panic!("{verdict:?}");
        };
        assert_eq!(e.start_step, 100);
        assert_escape_clears(e, &object, 20.0);
    }

    #[test]
    fn a_head_on_bird_at_15_m_s_seen_at_80_m_is_unavoidable() {
        let object = moving(80.0, 0.0, -15.0, 0.0, 151);
        assert_eq!(
            search(&query(&object, 0.0)),
            Avoidability::NoEscape { start_step: 100 }
        );
    }

    #[test]
    fn a_fast_head_on_intruder_is_unavoidable_by_a_bound_on_the_turn() {
        // Hand bound, independent of the search. The UAV starts at the origin heading
        // +x; the intruder flies the x axis towards it at 30 m/s from x = 80 m. The
        // RK2 chord of step i has heading φ_i + u_i·T/2 with |·| ≤ ω(i + ½)T, so while
        // ω(k + ½)T ≤ π/2 the UAV's x_k ≥ Σ_{i<k} V·T·cos(ω(i + ½)T) and its
        // |y_k| ≤ Σ_{i<k} V·T·sin(ω(i + ½)T). Let K be the first sample at which the
        // intruder's x is at most that lower bound on x_K: by then the intruder has
        // reached or passed the UAV along x, so at the first sample k* ≤ K at which it
        // has, their along-x gap is at most what one step closes, (V + 30)·T, and the
        // distance at k* is at most √(y_max(K)² + ((V + 30)·T)²).
        let (v, w, t) = (
            VEHICLE.speed_m_s,
            VEHICLE.max_heading_rate_rad_s,
            VEHICLE.period_s,
        );
        let speed = 30.0;
        let (mut x_min, mut y_max, mut k) = (0.0, 0.0, 0usize);
        while 80.0 - speed * t * k as f64 > x_min {
            let chord = w * (k as f64 + 0.5) * t;
            assert!(chord <= std::f64::consts::FRAC_PI_2, "bound out of range");
            x_min += v * t * chord.cos();
            y_max += v * t * chord.sin();
            k += 1;
        }
        let bound = (y_max * y_max + ((v + speed) * t).powi(2)).sqrt();
        assert!(bound < R_S, "the hand bound {bound} m proves nothing");
        let object = moving(80.0, 0.0, -speed, 0.0, 101);
        assert_eq!(
            search(&query(&object, 0.0)),
            Avoidability::NoEscape { start_step: 100 }
        );
    }

    #[test]
    fn an_object_already_within_reach_of_every_move_has_no_escape() {
        // A building whose surface is 31 m away dead ahead: one step of 1.9 m in any
        // admissible direction (heading change ≤ 0.06 rad) ends within 30 m of it.
        let object = vec![Point2::new(51.0, 0.0); 20];
        assert_eq!(
            search(&query(&object, 20.0)),
            Avoidability::NoEscape { start_step: 100 }
        );
    }

    #[test]
    fn a_window_with_no_step_has_no_escape() {
        let object = vec![Point2::new(500.0, 0.0)];
        assert_eq!(
            search(&query(&object, 0.0)),
            Avoidability::NoEscape { start_step: 100 }
        );
    }

    #[test]
    fn a_head_on_bird_at_10_m_s_seen_at_80_m_is_avoidable_with_a_switch() {
        // No constant rate clears the 10 m/s head-on bird over the window (each
        // replayed here); the escape found turns one way, then the other.
        let object = moving(80.0, 0.0, -10.0, 0.0, 151);
        for u in [0.6, -0.6, 0.0] {
            let states = VEHICLE.rollout(&UavState::new(0.0, 0.0, 0.0), &[u; 150]);
            let min = states
                .iter()
                .zip(&object[1..])
                .map(|(s, o)| (s.position() - o).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(min <= R_S, "u = {u} alone clears it ({min} m)");
        }
        let verdict = search(&query(&object, 0.0));
        let Avoidability::Avoidable(e) = &verdict else {
            panic!("{verdict:?}");
        };
        assert!(e.segments.len() >= 2, "{e:?}");
        assert_escape_clears(e, &object, 0.0);
    }

    /// Frame `k` of a UAV (id 1) flying east along y = 0 from the origin at V,
    /// with `obstacles`.
    fn eastbound_frame(k: u64, obstacles: Vec<crate::object::ObjectSnapshot>) -> TruthFrame {
        TruthFrame {
            step: k,
            uavs: vec![crate::metrics::UavSample {
                id: 1,
                state: UavState::new(1.9 * k as f64, 0.0, 0.0),
                heading_rate_rad_s: 0.0,
                layer: crate::object::Layer::Track,
            }],
            obstacles,
        }
    }

    /// A static building of radius 20 m centred at (x, y).
    fn building(id: u32, x: f64, y: f64) -> crate::object::ObjectSnapshot {
        crate::object::ObjectSnapshot {
            id,
            kind: ObjectKind::Static,
            position: Point2::new(x, y),
            velocity: nalgebra::Vector2::zeros(),
            radius_m: 20.0,
        }
    }

    /// UAV 1's failure against building `object_id` at `step` (the judge takes the
    /// metrics' word for the entry: the frames need not show it).
    fn failure(step: u64, object_id: u32) -> FailureEvent {
        FailureEvent {
            step,
            uav_id: 1,
            object_id,
            object_kind: ObjectKind::Static,
            position: Point2::new(1.9 * step as f64, 0.0),
            distance_m: 29.0,
            layer: crate::object::Layer::Track,
        }
    }

    /// The eastbound UAV, a building at (200, 0) (id 9) and one it never perceives
    /// (id 8), over 81 frames; UAV 1 perceives building 9 at steps 0..=5 and from 30
    /// on. A failure against each is reported at step 60.
    fn judged(lookback_s: f64) -> Vec<Avoidability> {
        let params = OracleParams {
            hold_s: 1.0,
            lookback_s,
            perception_gap_s: 1.0,
        };
        let mut judge = Judge::new(&params, R_S, VEHICLE);
        for k in 0..=80u64 {
            if k <= 5 || (30..60).contains(&k) {
                judge.perceived(k, 1, 9);
            }
            let frame =
                eastbound_frame(k, vec![building(8, 200.0, 400.0), building(9, 200.0, 0.0)]);
            let failures = if k == 60 {
                vec![failure(60, 9), failure(60, 8)]
            } else {
                Vec::new()
            };
            judge.add(&frame, &failures);
        }
        judge.verdicts()
    }

    #[test]
    fn the_judge_starts_at_the_perception_episode_that_ends_in_the_failure() {
        // Perceived at 0..=5, then not for 24 steps (> 1 s): the episode the failure
        // ends starts at step 30.
        let v = judged(30.0);
        assert_eq!(v.len(), 2);
        let Avoidability::Avoidable(e) = &v[0] else {
            panic!("{v:?}");
        };
        assert_eq!(e.start_step, 30);
        assert_eq!(e.start, UavState::new(57.0, 0.0, 0.0));
        // 1 s of hold after the failure at 60.
        assert_eq!(e.segments.iter().map(|s| s.steps).sum::<u64>(), 40);
        assert_eq!(v[1], Avoidability::NotPerceived);
        // A lookback of 2 s starts the search at step 40.
        let v = judged(2.0);
        let Avoidability::Avoidable(e) = &v[0] else {
            panic!("{v:?}");
        };
        assert_eq!(e.start_step, 40);
    }

    #[test]
    fn a_search_starts_where_the_uav_is_clear_of_the_object() {
        // The UAV perceives a building from step 0 while within R_s of it (its surface
        // 20 m behind), flies clear of it and a failure against it is reported at 40:
        // the search starts at the first clear sample, step 6 (surface 31.4 m away).
        let params = OracleParams {
            hold_s: 0.5,
            lookback_s: 30.0,
            perception_gap_s: 1.0,
        };
        let mut judge = Judge::new(&params, R_S, VEHICLE);
        for k in 0..=50u64 {
            judge.perceived(k, 1, 9);
            let failures = if k == 40 {
                vec![failure(40, 9)]
            } else {
                Vec::new()
            };
            judge.add(
                &eastbound_frame(k, vec![building(9, -40.0, 0.0)]),
                &failures,
            );
        }
        let v = judge.verdicts();
        let Avoidability::Avoidable(e) = &v[0] else {
            panic!("{v:?}");
        };
        assert_eq!(e.start_step, 6);
    }

    #[test]
    fn verdicts_describe_themselves() {
        let e = Escape {
            start_step: 812,
            start: UavState::new(0.0, 0.0, 0.0),
            segments: vec![
                Segment {
                    heading_rate_rad_s: 0.6,
                    steps: 21,
                },
                Segment {
                    heading_rate_rad_s: 0.0,
                    steps: 50,
                },
            ],
            min_distance_m: 31.0,
            period_s: 0.1,
        };
        assert_eq!(
            Avoidability::Avoidable(e).describe(),
            "avoidable: L 2.1 s, S on (from step 812)"
        );
        assert_eq!(
            Avoidability::NoEscape { start_step: 3 }.describe(),
            "unavoidable: no escape from step 3"
        );
        assert!(Avoidability::NotPerceived.is_unavoidable());
        assert!(!Avoidability::Undecided { start_step: 1 }.is_unavoidable());
    }
}
