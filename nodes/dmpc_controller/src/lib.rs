//! The middle layer of hcas: distributed model predictive control (the paper's
//! eq. for J*ᵢ₍ₖ₎ and its Algorithm 1). Each UAV, at step k, plans its heading
//! rates over N steps from its newest state and its neighbours' plans of step
//! k − 1, applies the first and broadcasts the whole plan. The paper leaves the
//! cost and constraints open; this crate fixes them as below. A library only: the
//! node, the runner and the conflict detector call it, it talks to nobody.
//!
//! # Conventions
//! Those of [`hcas_core`]: planar ENU frame in metres, heading φ \[rad\] from +x
//! counter-clockwise in (−π, π], heading rate u [rad/s] counter-clockwise (left)
//! positive, |u| ≤ ω_max, step k is time k·T. Horizon index j: state x_j is the
//! prediction for step k + j (x₀ the measured state), input u_j is applied over
//! [k + j, k + j + 1).
//!
//! # Model
//! The RK2 (midpoint) unicycle of [`hcas_core::kinematics::VehicleParams::step`],
//! x_{j+1} = f(x_j, u_j), with its Jacobians in [`linearise`] (checked against
//! finite differences of `step`).
//!
//! # Sequential convex programming
//! Each SCP iteration linearises f around a nominal input sequence ū and its
//! **nonlinear** roll-out x̄ from the measured state (so the nominal is
//! dynamically exact and the linear model's defect is zero), and solves a QP in
//! the deviations δu, δx = x − x̄. The new inputs ū + δu, clipped to ±ω_max, are
//! the next nominal; SCP stops after `scp_iterations` QPs or once no input moved
//! by more than `scp_tolerance_rad_s`. `params/paper.yaml` sets one iteration:
//! warm-started from the shifted plan, the nominal is already close, a second QP
//! changed no closed-loop test's outcome (minimum separations within 0.5 m) and
//! doubles the time. The plan returned is always the nonlinear
//! roll-out of the final inputs, never the QP's linearised states.
//!
//! Warm start (the first nominal): the plan of step k − 1 shifted by one step,
//! its last input repeated — when that plan exists, was made at k − 1 and its
//! first input is the one applied (`applied_input_rad_s`); otherwise (first step
//! of an engagement, another layer flew the last step, the last step was invalid)
//! the PLOS tracking roll-out of [`hcas_core::plos::track`].
//!
//! # Cost
//! With e_j = x̄_j + δx_j − r_j (heading component wrapped):
//!
//! ```text
//! J = Σ_{j=1..N} w_j·(q_p·|p_j − r_j|² + q_φ·wrap(φ_j − ψ_j)²)     w_j = 1, w_N = terminal_weight_factor
//!   + Σ_{j=0..N−1} r_u·(u_j − u_ref,j)² + r_du·(u_j − u_{j−1})²     u_{−1} = applied_input_rad_s
//!   + Σ_{j,m} w_σ·σ_{j,m}²
//! ```
//!
//! - Reference trajectory (see [`reference_trajectory`]): r_j is the reference
//!   path's point at arc length s₀ + j·V·T, s₀ the UAV's projection onto it, ψ_j
//!   the path direction there — where a UAV on the path at speed V would be at
//!   step k + j.
//! - Input effort is measured from the path's own heading rate u_ref,j =
//!   sat(wrap(ψ_{j+1} − ψ_j)/T): flying the path itself costs nothing, so with
//!   no conflict the plan *is* the reference (on curves too), and effort counts
//!   only the manoeuvre. The rate term smooths the plan and ties it to the input
//!   applied last step.
//! - Weights: `position_weight_per_m2` q_p [1/m²], `heading_weight_per_rad2` q_φ
//!   [1/rad²], `input_weight_s2_per_rad2` r_u and `input_rate_weight_s2_per_rad2`
//!   r_du [s²/rad²], `slack_weight_per_m2` w_σ [1/m²]; J is dimensionless. P is
//!   constant, so only q, A and b change between QPs.
//!
//! # Separation constraints
//! For every horizon step j = 1..N and every object with a slot, one half-plane
//! linearised around the nominal position p̄_j:
//!
//! ```text
//! n_j·(p̄_j + δp_j − c_j) ≥ d − σ_{j,m},    n_j = Rot(θ)·(p̄_j − c_j)/|p̄_j − c_j|
//! ```
//!
//! - c_j: a neighbour's planned position at step k + j, read from its intent of
//!   step k − 1 (a [`hcas_core::Intent`]: index shift in [`hcas_core::intent`];
//!   [`hcas_core::Intent::position_after`] interpolates for another dt and
//!   continues at its last planned velocity beyond its plan); an obstacle's
//!   position at step k plus its velocity × j·T (constant-velocity prediction).
//! - d: R_s + `separation_margin_m` between UAV centres; for an obstacle
//!   R_s + `static_separation_margin_m` or `dynamic_separation_margin_m` plus its
//!   radius (its distance is the surface distance). Every point of the
//!   half-plane lies at least d from c_j whatever the unit normal, so the
//!   half-plane is a convex inner approximation of the safe region.
//! - θ: the deterministic symmetry breaker and right-of-way rule, a
//!   counter-clockwise rotation of the normal. In an exactly collinear head-on
//!   encounter the unrotated normal is parallel to the velocity, turning moves p
//!   only to second order, and the linearised problem has no preferred side
//!   (both UAVs fly on, symmetric to round-off, until late). Tilting the normal
//!   by θ = `neighbour_normal_rotation_rad` (`obstacle_normal_rotation_rad` for
//!   dynamic obstacles) to the UAV's right of the line of centres makes both UAVs of the
//!   pair — each rotating its own normal — turn right (the rules of the air) and
//!   pass left side to left side; four UAVs converging on one point form a
//!   counter-clockwise roundabout. A building's normal is tilted by
//!   `static_normal_rotation_rad` towards the side the nominal passes it on:
//!   one dead ahead is passed on the right, one a detour already passes on the
//!   left stays on the left (a fixed right tilt turned UAVs across buildings
//!   whose detour went left). The cost: the nominal must keep d/cos θ along the
//!   line of centres.
//! - Give way: in a crossing the same small tilt lets the UAV that has the other
//!   on its right turn *left* while the other turns right — both end up on one
//!   heading, abreast, each blocking the other's way back to its path (measured:
//!   67 m off the path after 30 s). So for a converging neighbour (relative
//!   velocity towards it) the tilt grows, up to
//!   `neighbour_give_way_rotation_max_rad`, to the least angle at which the
//!   normal pushes the UAV to its right as much as in a head-on (n·right ≥ sin θ):
//!   the UAV with the other ahead on its right passes behind it, the other stands
//!   on — both keep the other on their left, as in the head-on. Obstacles keep
//!   θ: they do not cooperate, and passing "behind" a building means nothing.
//! - Slacks σ ≥ 0 make every QP feasible. They are penalised quadratically only
//!   (w_σ·σ²): then σ ≥ 0 holds at the optimum without rows of its own (a
//!   negative σ only tightens its row and costs), which makes the QP smaller and
//!   faster; an active half-plane is violated by λ/(2w_σ) (0.1–0.6 m in the
//!   closed-loop tests), which the margin absorbs. When a conflict first enters
//!   the horizon too late to be met the slack jumps (10–11 m in the crossing and
//!   four-way tests) and shrinks as the manoeuvre builds up. `max_slack_m`
//!   reports the largest σ.
//! - Slots: the QP structure is fixed — `max_neighbours` + `max_obstacles`
//!   half-planes per step. Objects compete for the slots of their class by
//!   closest predicted approach; an object gets none if its half-plane could
//!   bind at no step within τ_w (`warning_time_s`): a conflict further ahead is
//!   not this step's business (it will enter the window, and the outer layer
//!   handles it meanwhile). τ_w ≤ N·T is checked.
//! - Rows that cannot bind are cleared: the linearised model can move p_j at
//!   most V·ω_max·(jT)² from p̄_j (|δu| ≤ 2ω_max), so a half-plane whose nominal
//!   margin exceeds that is inactive in this QP; its normal is zeroed and its
//!   right-hand side set to 1 (the row reads −σ ≤ 1). Same solution, fewer
//!   interior-point iterations. Unused slots are cleared the same way.
//!
//! # The QP and the solver
//! Sparse form (states kept as variables: faster than the condensed form here),
//! layout in the `qp` module: N + 3N + N·S variables, 3N equality rows (the linearised
//! dynamics, δx₀ = 0), N·S half-plane rows and 2N input-bound rows (ū_j + δu_j ∈
//! [−ω_max, ω_max]); at N = 20 with S = 7, 220 variables and 240 rows. One
//! clarabel solver is built at construction, equilibrated on representative
//! values, and every QP replaces q, A's values and b in place (`update_q/A/b`;
//! the sparsity never changes). Settings: presolve off and structural zeros kept
//! (both required for in-place updates), iterative refinement off (same
//! solutions, much faster), time limit = the step's time budget. clarabel has no
//! warm start; each QP starts cold.
//!
//! # Output and validity
//! [`DmpcOutput`] carries u*(k|k), the predicted states k+1..k+N and the inputs
//! (for the `Intent`), the step's wall-clock time and clarabel's share of it, the
//! status, SCP and interior-point iteration counts and the largest slack.
//! `valid = false` when a QP did not solve (status other than solved / almost
//! solved, or a non-finite solution), the state was not finite, or the step took
//! longer than `time_budget_s`; the plan is then the warm start, so every output
//! is finite and within ±ω_max regardless.
//!
//! What this crate does not do: detect conflicts (the conflict detector decides
//! when this layer is active; with no conflict its plan equals the reference
//! anyway) or arbitrate between layers.

mod controller;
pub mod linearise;
mod params;
mod prediction;
mod qp;

pub use clarabel::algebra::CscMatrix;
pub use controller::{
    neighbour_range_m, reference_trajectory, DmpcController, DmpcError, DmpcInputs, DmpcOutput,
    RecordedQp, ReferenceSample, SolveStatus,
};
pub use params::DmpcParams;
