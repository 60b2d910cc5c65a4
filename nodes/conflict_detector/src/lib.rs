//! The library behind the `conflict_detector` node: the paper's "conflict detection
//! based on motion prediction" and Algorithm 2's three flags.
//!
//! For each object of O_aug = neighbours ∪ sensed objects:
//! - its **region** by its current surface distance d (Ω_i, Ω_m, Ω_o; see
//!   [`hcas_core::regions`]), Ω_i reaching out to the method's R_i,
//!   `inner_radius_m` (70 m = R_m in `params/paper.yaml`, the paper's 55 m being
//!   `regions.radius_inner_m`, which the sensing model's probability bands keep:
//!   handing a threat to the reactive layer 15 m earlier is a choice of the
//!   method, the sensor is the paper's);
//! - its **predicted minimum distance** over the warning time τ_w: the UAV's own
//!   predicted trajectory (the tracking roll-out, `cmd/track`) against the neighbour's
//!   communicated intent of step k−1, or a constant-velocity prediction of a sensed
//!   object, both piecewise linear between steps and compared interval by interval in
//!   closed form, so a pass between two samples is not missed.
//!
//! A **conflict** (the paper's Definition 2) is an object whose predicted minimum
//! distance within τ_w is ≤ R_s + `conflict_margin_m`, or that is already within R_s.
//!
//! Which own trajectory is predicted depends on the region (a choice of this
//! project; the paper leaves it open): for Ω_o and Ω_m it is the tracking roll-out —
//! "would resuming the reference path conflict?", so a resolution stays engaged
//! until tracking is safe again; for Ω_i it is the plan being flown (the command
//! applied at k−1, from the UAV's own intent) — "is the resolution in force
//! failing?", so the reactive guard, the last guarantee, takes over from a middle
//! layer whose plan still keeps clear only when that plan is about to fail. With
//! no plan in force (or while tracking) the two are the same trajectory.
//! An obstacle in Ω_i whose plan in force keeps clear but to which resuming
//! tracking would conflict is reported as a **middle** conflict: the middle layer
//! keeps it (without this, tracking flew every other step and the layers
//! alternated cycle by cycle). A **neighbour** UAV in that case stays an
//! **inner** conflict: the reactive layer keeps the pair to the end of the
//! encounter. Handed back to the DMPC, the two UAVs' plans, each solved against
//! the other's plan of k−1, flipped sides from step to step (±ω_max) and the
//! reactive layer took over again later and closer (100 seeds, deterministic:
//! UAV–UAV failures 14 → 8 with this alone).
//!
//! **A failing pair farther out** (a choice of this project): a neighbour UAV beyond
//! R_i but within `neighbour_inner_radius_m` whose plan in force is predicted to fail
//! (below R_s + `plan_margin_m`, the Ω_i test) is an Ω_i conflict as well. Two DMPC
//! plans, each solved against the other's plan of k−1, can take opposite sides (one
//! UAV giving way to the right, the other turning left): the predicted minimum fell
//! from 39 m to 8 m in 1.4 s, and handed over at 67–70 m the reactive layer passed at
//! 29–30 m (held-out seeds 160 and 177). Other objects keep their region by distance.
//!
//! **A neighbour resolving too** (a choice of this project): in Ω_i, whether resuming
//! tracking would conflict with a neighbour whose intent of k−1 is a resolution
//! (DMPC or reactive) is judged against that intent and against the ways the
//! neighbour could resume its own path from its state at k: flying straight on and,
//! while the pair closes, turning back left or right at ω_max (whatever its path, its
//! roll-out starts between those). It may resume tracking at the step this UAV does,
//! when its intent (turning away) no longer holds. Judged on the intent alone, the
//! two UAVs of a pair released each other the step after both turned away, tracked
//! into conflict again, and alternated between the reactive layer and tracking step
//! by step for 17 s, 240 m off their paths (seed 1, UAVs 1 and 5). Judged on straight
//! on as well, a head-on pair released each other 55 m apart, both turned back to
//! their paths, towards each other, and passed at 35.45 m
//! (`params/scenarios/encounters/head-on.yaml`); with the turns, 41.84 m.
//!
//! While a resolution is in force (the plan departs from the tracking roll-out by
//! more than `resolution_deviation_m`), tracking must clear R_s +
//! `conflict_margin_m` + `release_margin_m` to release a conflict, and +
//! `neighbour_release_margin_m` more for a neighbour UAV closing on this one (whose
//! own resolution reacts to this UAV's: releasing at the boundary made the pair's
//! conflict flicker). A pair not closing (range rate ≥ 0 on the current velocities)
//! is not held by that margin: two UAVs abreast at 39–40 m, each one's reactive law
//! answering ≈ 0 (relative velocity ⊥ line of sight), flew on side by side for 60 s,
//! 960 m off their paths (seed 75).
//! Its region sets a flag: inner (Ω_i or a collision), middle (Ω_m), outer (Ω_o).
//!
//! **Early warning of moving objects** (a choice of this project): a neighbour UAV
//! (known through its communicated intent, at any range) or a sensed dynamic
//! obstacle farther than R_o but within `early_range_m` whose predicted minimum
//! distance (tracking roll-out, `conflict_margin_m`) is a conflict is reported in
//! Ω_o too, so the layer that takes moving conflicts up (the DMPC) starts before
//! the object is inside R_o. At the paper's radii a head-on pair of UAVs closes at
//! 38 m/s: from R_o = 80 m it has 1.3 s to open 30 m, which turning at ω_max
//! cannot do. `early_range_m` ≤ R_o switches this off; sensed objects are only
//! known within R_d anyway. Other objects farther than R_o raise no flag.
//!
//! The **outer** flag also rises for a sensed static obstacle beyond R_m that blocks
//! the reference path ahead: the closest point of the path within
//! `path_check_length_m` ahead of the UAV lies within R_s + `path_margin_m` (the
//! tracking-error margin) of the obstacle's surface. That is what the path planner
//! replans around, long before the obstacle is close.

mod assess;
mod blocking;
mod detect;
mod params;

pub use detect::{detect, neighbour_range_m, DetectorInputs};
pub use params::DetectorParams;
