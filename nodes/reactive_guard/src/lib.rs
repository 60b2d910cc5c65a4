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

mod law;
mod params;
mod search;
mod threats;

pub use law::law;
pub use params::ReactiveParams;
pub use search::{command, neighbour_range_m, ReactiveCommand};
pub use threats::{threats, Threat};
