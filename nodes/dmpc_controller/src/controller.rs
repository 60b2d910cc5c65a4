//! The controller: one clarabel solver built once, its data replaced in place at
//! every SCP iteration of every step.

use std::f64::consts::{FRAC_1_SQRT_2, FRAC_PI_2};
use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus};
use hcas_core::angle::wrap_angle;
use hcas_core::intent::Intent;
use hcas_core::kinematics::{UavState, VehicleParams};
use hcas_core::path::ClosedPath;
use hcas_core::plos::{self, PlosParams};
use hcas_core::regions::RegionParams;
use hcas_core::{Layer, ObjectKind, ObjectSnapshot};
use nalgebra::{Rotation2, Vector2};

use crate::params::DmpcParams;
use crate::prediction::{Class, Track};
use crate::qp::{stage_weight, Layout, Linearisation};

/// Right-hand side of a half-plane row that cannot bind (its normal is zeroed):
/// the row reads −σ ≤ 1, inactive because σ ≥ 0 at the optimum.
const INACTIVE_RHS: f64 = 1.0;

/// Tolerance [rad/s] within which the input applied at k − 1 counts as the first
/// input of this controller's plan of k − 1 (so that plan is the warm start).
const SAME_INPUT_RAD_S: f64 = 1e-9;

/// Errors building a controller.
#[derive(Debug, thiserror::Error)]
pub enum DmpcError {
    #[error("dmpc.warning_time_s = {warning_time_s} s exceeds the horizon dmpc.horizon_steps × period_s = {horizon_s} s: conflicts it warns of would lie outside the prediction")]
    WarningTimeBeyondHorizon { warning_time_s: f64, horizon_s: f64 },
    #[error("building the clarabel solver failed: {0}")]
    Solver(String),
}

/// What one control step of one UAV sees.
#[derive(Debug, Clone, Copy)]
pub struct DmpcInputs<'a> {
    /// The current simulation step k.
    pub step: u64,
    /// The UAV's newest state, at step k.
    pub state: UavState,
    /// The heading rate applied over step k − 1 [rad/s] (the input-rate term's
    /// u_{−1}; NaN counts as 0).
    pub applied_input_rad_s: f64,
    /// The reference path the UAV follows (the path planner's, sampled at V·T).
    pub reference: &'a ClosedPath,
    /// Neighbours' intents of step k − 1 (see [`hcas_core::intent`] for the
    /// index shift). Each neighbour once; not the UAV itself.
    pub neighbours: &'a [Intent],
    /// Non-cooperative objects as sensed at step k, predicted at constant
    /// velocity.
    pub obstacles: &'a [ObjectSnapshot],
}

/// How a step ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SolveStatus {
    /// Every QP solved to full accuracy.
    Solved,
    /// Every QP solved, some to clarabel's reduced accuracy.
    AlmostSolved,
    /// A QP hit clarabel's iteration limit.
    MaxIterations,
    /// A QP hit clarabel's time limit (the step's time budget).
    MaxTime,
    /// A QP was (almost) primal or dual infeasible — slacks make this a
    /// numerical failure, never a property of the problem.
    Infeasible,
    /// clarabel stopped on a numerical error or insufficient progress.
    NumericalError,
    /// The state, or a QP solution, was not finite.
    NonFinite,
    /// The in-place data update was refused (a sparsity mismatch: a bug).
    DataUpdate,
    /// The step took longer than `time_budget_s`.
    TimeBudgetExceeded,
}

impl SolveStatus {
    fn from_clarabel(status: SolverStatus) -> Self {
        match status {
            SolverStatus::Solved => SolveStatus::Solved,
            SolverStatus::AlmostSolved => SolveStatus::AlmostSolved,
            SolverStatus::MaxIterations => SolveStatus::MaxIterations,
            SolverStatus::MaxTime => SolveStatus::MaxTime,
            SolverStatus::PrimalInfeasible
            | SolverStatus::DualInfeasible
            | SolverStatus::AlmostPrimalInfeasible
            | SolverStatus::AlmostDualInfeasible => SolveStatus::Infeasible,
            SolverStatus::Unsolved
            | SolverStatus::NumericalError
            | SolverStatus::InsufficientProgress
            | SolverStatus::CallbackTerminated => SolveStatus::NumericalError,
        }
    }

    fn usable(self) -> bool {
        matches!(self, SolveStatus::Solved | SolveStatus::AlmostSolved)
    }
}

/// The result of one step. Every number is finite and every input within ±ω_max,
/// valid or not.
#[derive(Debug, Clone, PartialEq)]
pub struct DmpcOutput {
    /// u*(k|k), the heading rate to apply now [rad/s].
    pub heading_rate_rad_s: f64,
    /// The nonlinear roll-out of `controls` from the state: steps k+1..k+N.
    pub predicted: Vec<UavState>,
    /// u*(k+j|k), j = 0..N−1 [rad/s].
    pub controls: Vec<f64>,
    /// False when a QP failed or the step overran its time budget: the arbiter
    /// falls back to another layer. The plan is then the warm start.
    pub valid: bool,
    pub status: SolveStatus,
    /// Wall-clock time of the whole step \[s\].
    pub solve_time_s: f64,
    /// Of which in clarabel: data updates and solves \[s\].
    pub qp_time_s: f64,
    /// SCP iterations (QPs) solved this step.
    pub scp_iterations: u32,
    /// Interior-point iterations, summed over the QPs.
    pub qp_iterations: u32,
    /// Largest half-plane slack of the last QP \[m\] (0 when no constraint binds).
    pub max_slack_m: f64,
    /// Neighbours and obstacles that got half-planes in the last QP.
    pub constrained_neighbours: usize,
    pub constrained_obstacles: usize,
}

impl DmpcOutput {
    /// The plan as the intent this UAV broadcasts (layer [`Layer::Dmpc`]):
    /// `state` is its state at `step` (the one the plan starts from), `dt_s` and
    /// `speed_m_s` the period T and cruise speed V of the controller's vehicle.
    pub fn intent(&self, id: u32, step: u64, state: UavState, dt_s: f64, speed_m_s: f64) -> Intent {
        Intent {
            uav_id: id,
            step,
            layer: Layer::Dmpc,
            dt_s,
            speed_m_s,
            state,
            predicted: self.predicted.clone(),
            controls: self.controls.clone(),
        }
    }
}

/// One QP as clarabel received it (recorded on request, for comparison peers
/// and tests): min ½zᵀPz + qᵀz s.t. A z + s = b, s ∈ {0}^zero_rows × ℝ₊^rest.
#[derive(Debug, Clone)]
pub struct RecordedQp {
    /// Upper triangle of the Hessian.
    pub p: CscMatrix<f64>,
    pub q: Vec<f64>,
    pub a: CscMatrix<f64>,
    pub b: Vec<f64>,
    /// The first `zero_rows` rows are equalities, the rest `≤`.
    pub zero_rows: usize,
    /// clarabel's primal solution z.
    pub solution: Vec<f64>,
    pub status: SolveStatus,
    pub iterations: u32,
    /// Time in clarabel, data update and solve \[s\].
    pub solve_time_s: f64,
}

/// A state of the reference trajectory and the path's own heading rate into it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferenceSample {
    /// Point of the path and its direction.
    pub state: UavState,
    /// The path's heading change from the previous sample over T, saturated
    /// [rad/s] (for sample 0: 0).
    pub heading_rate_rad_s: f64,
}

/// The reference trajectory of a UAV at `state`: sample j = 0..=N is the path at
/// arc length s₀ + j·V·T, s₀ the UAV's projection onto the path (sample j is where
/// the UAV should be at step k + j).
pub fn reference_trajectory(
    path: &ClosedPath,
    state: &UavState,
    vehicle: &VehicleParams,
    steps: usize,
) -> Vec<ReferenceSample> {
    let s0 = path.project(&state.position()).s_m;
    let mut previous = None;
    (0..=steps)
        .map(|j| {
            let s = s0 + j as f64 * vehicle.step_length_m();
            let p = path.point_at(s);
            let heading = path.heading_at(s);
            let rate = previous
                .map(|h: f64| vehicle.saturate(wrap_angle(heading - h) / vehicle.period_s))
                .unwrap_or(0.0);
            previous = Some(heading);
            ReferenceSample {
                state: UavState::new(p.x, p.y, heading),
                heading_rate_rad_s: rate,
            }
        })
        .collect()
}

/// The last valid plan, the warm start of the next step.
#[derive(Debug, Clone)]
struct Plan {
    step: u64,
    controls: Vec<f64>,
}

/// The DMPC layer of one UAV. Build once, call [`DmpcController::solve`] every
/// step the layer is active.
pub struct DmpcController {
    params: DmpcParams,
    vehicle: VehicleParams,
    /// R_s + margin [m]: centre distance kept from a neighbour.
    separation_m: f64,
    /// R_s + the static / dynamic margin [m]: surface distance kept from a sensed
    /// static / dynamic obstacle.
    static_separation_m: f64,
    dynamic_separation_m: f64,
    /// PLOS with its roll-out stretched to N steps: the warm start without a plan.
    tracking: PlosParams,
    layout: Layout,
    solver: DefaultSolver<f64>,
    p: CscMatrix<f64>,
    /// A's sparsity (its values are those of the first build).
    a_pattern: CscMatrix<f64>,
    q: Vec<f64>,
    a_values: Vec<f64>,
    b: Vec<f64>,
    lin: Linearisation,
    /// Work space: every track's (normal, margin) per horizon step.
    rows: Vec<(Vector2<f64>, f64)>,
    previous: Option<Plan>,
    record: bool,
    recorded: Vec<RecordedQp>,
}

impl std::fmt::Debug for DmpcController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DmpcController")
            .field("params", &self.params)
            .field("vehicle", &self.vehicle)
            .field("variables", &self.layout.variables())
            .field("rows", &self.layout.rows())
            .finish_non_exhaustive()
    }
}

impl DmpcController {
    /// Builds the QP structure and the solver. `tracking` is the PLOS law of the
    /// path planner (its roll-out length is replaced by the horizon).
    pub fn new(
        params: DmpcParams,
        vehicle: VehicleParams,
        regions: &RegionParams,
        tracking: PlosParams,
    ) -> Result<Self, DmpcError> {
        let horizon_s = params.horizon_steps as f64 * vehicle.period_s;
        if params.warning_time_s > horizon_s * (1.0 + 1e-9) {
            return Err(DmpcError::WarningTimeBeyondHorizon {
                warning_time_s: params.warning_time_s,
                horizon_s,
            });
        }
        let layout = Layout {
            steps: params.horizon_steps,
            slots: params.slots(),
        };
        // Representative values: clarabel equilibrates once, on this first data.
        let lin = Linearisation {
            mid_sin_cos: vec![(FRAC_1_SQRT_2, FRAC_1_SQRT_2); layout.steps],
            normals: vec![Vector2::new(FRAC_1_SQRT_2, FRAC_1_SQRT_2); layout.steps * layout.slots],
        };
        let a = layout.a_matrix(vehicle.step_length_m(), vehicle.period_s, &lin);
        let p = layout.p_matrix(&params);
        let q = vec![0.0; layout.variables()];
        let mut b = vec![INACTIVE_RHS; layout.rows()];
        b[..layout.zero_rows()].fill(0.0);
        for j in 0..layout.steps {
            b[layout.bound_row(j)] = vehicle.max_heading_rate_rad_s;
            b[layout.bound_row(j) + 1] = vehicle.max_heading_rate_rad_s;
        }
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .iterative_refinement_enable(false)
            .time_limit(params.time_budget_s)
            .build()
            .map_err(|e| DmpcError::Solver(e.to_string()))?;
        let solver = DefaultSolver::new(&p, &q, &a, &b, &layout.cones(), settings)
            .map_err(|e| DmpcError::Solver(e.to_string()))?;
        let tracking = PlosParams {
            prediction_horizon_s: horizon_s,
            ..tracking
        };
        Ok(Self {
            params,
            vehicle,
            separation_m: regions.radius_safe_m + params.separation_margin_m,
            static_separation_m: regions.radius_safe_m + params.static_separation_margin_m,
            dynamic_separation_m: regions.radius_safe_m + params.dynamic_separation_margin_m,
            tracking,
            layout,
            solver,
            p,
            a_values: a.nzval.clone(),
            a_pattern: a,
            q,
            b,
            lin,
            rows: Vec::new(),
            previous: None,
            record: false,
            recorded: Vec::new(),
        })
    }

    pub fn params(&self) -> &DmpcParams {
        &self.params
    }

    /// QP size: (variables, rows, non-zeros of A).
    pub fn qp_size(&self) -> (usize, usize, usize) {
        (
            self.layout.variables(),
            self.layout.rows(),
            self.a_values.len(),
        )
    }

    /// Forgets the last plan: the next step starts from the PLOS roll-out.
    pub fn reset(&mut self) {
        self.previous = None;
    }

    /// Keeps a copy of every QP of the following steps (see [`Self::recorded_qps`]).
    pub fn record_qps(&mut self, on: bool) {
        self.record = on;
        self.recorded.clear();
    }

    /// The QPs of the last step, when recording.
    pub fn recorded_qps(&self) -> &[RecordedQp] {
        &self.recorded
    }

    /// One control step.
    pub fn solve(&mut self, inputs: &DmpcInputs) -> DmpcOutput {
        let start = Instant::now();
        self.recorded.clear();
        let n = self.layout.steps;
        let state = inputs.state;
        if !state.is_finite() {
            self.previous = None;
            let mut out = self.output(&state, vec![0.0; n], false, SolveStatus::NonFinite);
            out.solve_time_s = start.elapsed().as_secs_f64();
            return out;
        }
        let warm = self.warm_start(inputs);
        let reference = reference_trajectory(inputs.reference, &state, &self.vehicle, n);
        let tracks = self.tracks(inputs);
        let mut nominal = warm.clone();
        let (mut status, mut qp_time, mut qp_iterations, mut scp) =
            (SolveStatus::Solved, 0.0, 0u32, 0u32);
        let (mut max_slack, mut used) = (0.0f64, (0, 0));
        while (scp as usize) < self.params.scp_iterations {
            let states = self.vehicle.rollout(&state, &nominal);
            used = self.linearise(
                &state,
                &states,
                &nominal,
                &reference,
                inputs.applied_input_rad_s,
                &tracks,
            );
            let (qp_status, qp_seconds) = self.solve_qp();
            scp += 1;
            qp_time += qp_seconds;
            qp_iterations += self.solver.solution.iterations;
            if !qp_status.usable() {
                status = qp_status;
                break;
            }
            if qp_status == SolveStatus::AlmostSolved {
                status = qp_status;
            }
            let x = &self.solver.solution.x;
            if x.iter().any(|v| !v.is_finite()) {
                status = SolveStatus::NonFinite;
                break;
            }
            let mut change = 0.0f64;
            for (j, u) in nominal.iter_mut().enumerate() {
                let next = self.vehicle.saturate(*u + x[self.layout.u(j)]);
                change = change.max((next - *u).abs());
                *u = next;
            }
            max_slack = (1..=n)
                .flat_map(|j| (0..self.layout.slots).map(move |m| (j, m)))
                .map(|(j, m)| x[self.layout.slack(j, m)])
                .fold(0.0, f64::max);
            if start.elapsed().as_secs_f64() > self.params.time_budget_s {
                status = SolveStatus::TimeBudgetExceeded;
                break;
            }
            if change <= self.params.scp_tolerance_rad_s {
                break;
            }
        }
        let elapsed = start.elapsed().as_secs_f64();
        if status.usable() && elapsed > self.params.time_budget_s {
            status = SolveStatus::TimeBudgetExceeded;
        }
        let valid = status.usable();
        let controls = if valid { nominal } else { warm };
        self.previous = valid.then(|| Plan {
            step: inputs.step,
            controls: controls.clone(),
        });
        let mut out = self.output(&state, controls, valid, status);
        out.qp_time_s = qp_time;
        out.scp_iterations = scp;
        out.qp_iterations = qp_iterations;
        out.max_slack_m = if valid { max_slack.max(0.0) } else { 0.0 };
        (out.constrained_neighbours, out.constrained_obstacles) = used;
        out.solve_time_s = start.elapsed().as_secs_f64();
        out
    }

    fn output(
        &self,
        state: &UavState,
        controls: Vec<f64>,
        valid: bool,
        status: SolveStatus,
    ) -> DmpcOutput {
        let predicted = if state.is_finite() {
            self.vehicle.rollout(state, &controls)
        } else {
            Vec::new()
        };
        DmpcOutput {
            heading_rate_rad_s: controls[0],
            predicted,
            controls,
            valid,
            status,
            solve_time_s: 0.0,
            qp_time_s: 0.0,
            scp_iterations: 0,
            qp_iterations: 0,
            max_slack_m: 0.0,
            constrained_neighbours: 0,
            constrained_obstacles: 0,
        }
    }

    /// The nominal inputs of the first SCP iteration: the last plan shifted by
    /// one step (its last input repeated) when it was made at k − 1 and its first
    /// input is what was applied; otherwise the PLOS roll-out.
    fn warm_start(&self, inputs: &DmpcInputs) -> Vec<f64> {
        match &self.previous {
            Some(plan)
                if plan.step + 1 == inputs.step
                    && (plan.controls[0] - inputs.applied_input_rad_s).abs()
                        <= SAME_INPUT_RAD_S =>
            {
                let mut u = plan.controls[1..].to_vec();
                u.push(*plan.controls.last().unwrap_or(&0.0));
                u
            }
            _ => {
                plos::track(
                    &inputs.state,
                    inputs.reference,
                    &self.tracking,
                    &self.vehicle,
                )
                .controls
            }
        }
    }

    fn tracks(&self, inputs: &DmpcInputs) -> Vec<Track> {
        let n = self.layout.steps;
        let t = self.vehicle.period_s;
        let neighbours = inputs
            .neighbours
            .iter()
            .filter(|i| i.is_finite())
            .map(|i| Track::neighbour(i, inputs.step, t, self.separation_m, n));
        let obstacles = inputs
            .obstacles
            .iter()
            .filter(|o| {
                o.position
                    .iter()
                    .chain(o.velocity.iter())
                    .all(|v| v.is_finite())
                    && o.radius_m.is_finite()
            })
            .map(|o| {
                let separation_m = if o.kind == ObjectKind::Static {
                    self.static_separation_m
                } else {
                    self.dynamic_separation_m
                };
                Track::obstacle(o, t, separation_m, n)
            });
        neighbours.chain(obstacles).collect()
    }

    /// Fills q, A's values and b for the nominal (`states` = roll-out of
    /// `nominal` from `state`). Returns the neighbours and obstacles that got slots.
    fn linearise(
        &mut self,
        state: &UavState,
        states: &[UavState],
        nominal: &[f64],
        reference: &[ReferenceSample],
        applied_input_rad_s: f64,
        tracks: &[Track],
    ) -> (usize, usize) {
        let p = self.params;
        let layout = self.layout;
        let n = layout.steps;
        let t = self.vehicle.period_s;
        let heading_at = |j: usize| {
            if j == 0 {
                state.heading
            } else {
                states[j - 1].heading
            }
        };
        for (j, (mid, u)) in self.lin.mid_sin_cos.iter_mut().zip(nominal).enumerate() {
            *mid = (heading_at(j) + 0.5 * t * u).sin_cos();
        }
        // Cost: inputs (effort about the path's heading rate, rate about u_{−1}).
        let previous_input = self.vehicle.saturate(applied_input_rad_s);
        let rate = |j: usize| {
            nominal[j]
                - if j == 0 {
                    previous_input
                } else {
                    nominal[j - 1]
                }
        };
        for j in 0..n {
            let mut g =
                2.0 * p.input_weight_s2_per_rad2 * (nominal[j] - reference[j].heading_rate_rad_s);
            g += 2.0 * p.input_rate_weight_s2_per_rad2 * rate(j);
            if j + 1 < n {
                g -= 2.0 * p.input_rate_weight_s2_per_rad2 * rate(j + 1);
            }
            self.q[layout.u(j)] = g;
        }
        for j in 1..=n {
            let w = 2.0 * stage_weight(&p, j, n);
            let (x, r) = (&states[j - 1], &reference[j].state);
            self.q[layout.x(j, 0)] = w * p.position_weight_per_m2 * (x.x - r.x);
            self.q[layout.x(j, 1)] = w * p.position_weight_per_m2 * (x.y - r.y);
            self.q[layout.x(j, 2)] =
                w * p.heading_weight_per_rad2 * wrap_angle(x.heading - r.heading);
        }
        let w = self.vehicle.max_heading_rate_rad_s;
        for (j, u) in nominal.iter().enumerate() {
            self.b[layout.bound_row(j)] = w - u;
            self.b[layout.bound_row(j) + 1] = w + u;
        }
        let used = self.half_planes(states, tracks);
        self.a_values.clear();
        let values = &mut self.a_values;
        layout.emit_a(self.vehicle.step_length_m(), t, &self.lin, |_, _, v| {
            values.push(v)
        });
        used
    }

    /// Computes every track's half-plane at every step, assigns the tracks to
    /// slots and writes the assigned normals and right-hand sides into the QP;
    /// rows that cannot bind this QP get a zero normal.
    fn half_planes(&mut self, states: &[UavState], tracks: &[Track]) -> (usize, usize) {
        let layout = self.layout;
        let params = self.params;
        let n = layout.steps;
        let (t, v, w) = (
            self.vehicle.period_s,
            self.vehicle.speed_m_s,
            self.vehicle.max_heading_rate_rad_s,
        );
        // How far the linearised model can move the position at step j from the
        // nominal: |δp_j| ≤ V·T·Σ|δφ_i + δu_i·T/2| ≤ V·ω_max·(jT)² (|δu| ≤ 2ω_max).
        let reach = |j: usize| {
            let tj = j as f64 * t;
            (v * w * tj * tj).min(2.0 * v * tj)
        };
        let warning_steps = warning_steps(&params, t);
        // Per track: its half-planes (normal, nominal margin) at j = 1..=N, and —
        // if one can bind within τ_w — its closest predicted approach, by which the
        // tracks compete for the slots of their class.
        self.rows.clear();
        let mut ranked: Vec<(f64, usize)> = Vec::with_capacity(tracks.len());
        for (i, track) in tracks.iter().enumerate() {
            let mut admitted = false;
            let mut closest = f64::INFINITY;
            for j in 1..=n {
                let own = &states[j - 1];
                let offset = own.position() - track.centres[j - 1];
                let (normal, margin) = half_plane(&params, track, j, own, offset, v, t);
                admitted |= j <= warning_steps && margin <= reach(j);
                closest = closest.min(offset.norm() - track.separation_m);
                self.rows.push((normal, margin));
            }
            if admitted {
                ranked.push((closest, i));
            }
        }
        ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let mut slot_of: Vec<Option<usize>> = vec![None; layout.slots];
        let (mut neighbours, mut obstacles) = (0, 0);
        for &(_, i) in &ranked {
            let slot = match tracks[i].class {
                Class::Neighbour if neighbours < params.max_neighbours => {
                    neighbours += 1;
                    neighbours - 1
                }
                Class::Obstacle { .. } if obstacles < params.max_obstacles => {
                    obstacles += 1;
                    params.max_neighbours + obstacles - 1
                }
                _ => continue,
            };
            slot_of[slot] = Some(i);
        }
        for (m, assigned) in slot_of.iter().enumerate() {
            for j in 1..=n {
                let row = layout.half_plane_row(j, m);
                let k = (j - 1) * layout.slots + m;
                self.lin.normals[k] = Vector2::zeros();
                self.b[row] = INACTIVE_RHS;
                if let Some(i) = *assigned {
                    let (normal, margin) = self.rows[i * n + j - 1];
                    if margin <= reach(j) {
                        self.lin.normals[k] = normal;
                        self.b[row] = margin;
                    }
                }
            }
        }
        (neighbours, obstacles)
    }

    /// Updates the solver's data and solves; returns the status and the time
    /// spent in clarabel, update and solve \[s\] (clarabel's own `solve_time` also
    /// counts its setup).
    fn solve_qp(&mut self) -> (SolveStatus, f64) {
        let start = Instant::now();
        let updated = self
            .solver
            .update_q(&self.q)
            .and_then(|_| self.solver.update_A(&self.a_values))
            .and_then(|_| self.solver.update_b(&self.b));
        if updated.is_err() {
            return (SolveStatus::DataUpdate, start.elapsed().as_secs_f64());
        }
        self.solver.solve();
        let seconds = start.elapsed().as_secs_f64();
        let status = SolveStatus::from_clarabel(self.solver.solution.status);
        if self.record {
            let mut a = self.a_pattern.clone();
            a.nzval.copy_from_slice(&self.a_values);
            self.recorded.push(RecordedQp {
                p: self.p.clone(),
                q: self.q.clone(),
                a,
                b: self.b.clone(),
                zero_rows: self.layout.zero_rows(),
                solution: self.solver.solution.x.clone(),
                status,
                iterations: self.solver.solution.iterations,
                solve_time_s: seconds,
            });
        }
        (status, seconds)
    }
}

/// τ_w in horizon steps: tracks get half-planes only for a conflict within them
/// (at least 1, at most N).
fn warning_steps(params: &DmpcParams, period_s: f64) -> usize {
    ((params.warning_time_s / period_s + 1e-9).floor() as usize).clamp(1, params.horizon_steps)
}

/// The farthest a neighbour can be from the UAV at step k, its position at k read
/// from its intent (`Intent::position_at(k)`), and still get a half-plane \[m\]:
/// a neighbour farther away changes nothing in the controller's answer, so a
/// caller may leave it out of [`DmpcInputs::neighbours`].
///
/// A track is admitted when, at some horizon step j ≤ W (τ_w in steps), its
/// half-plane's nominal margin |p̄_j − c_j|·cos θ − d is within the reach
/// min(V·ω_max·(jT)², 2V·jT) ≤ 2V·jT of the linearised model, θ the normal's
/// rotation (|θ| ≤ θ_max, the largest of the neighbour rotations) and
/// d = R_s + `separation_margin_m`. The own nominal moves at most V·jT from its
/// position at k and the neighbour's planned centre at most
/// `neighbour_speed_m_s`·jT (an intent whose planned states are at most that
/// speed apart, as the arbiter's are), so an admitted neighbour was at most
/// (d + 2V·WT) / cos θ_max + (V + V_n)·WT away at k.
pub fn neighbour_range_m(
    params: &DmpcParams,
    regions: &RegionParams,
    vehicle: &VehicleParams,
    neighbour_speed_m_s: f64,
) -> f64 {
    let horizon_s = warning_steps(params, vehicle.period_s) as f64 * vehicle.period_s;
    let rotation_rad = params
        .neighbour_normal_rotation_rad
        .abs()
        .max(params.neighbour_give_way_rotation_max_rad.abs());
    let separation_m = regions.radius_safe_m + params.separation_margin_m;
    let v = vehicle.speed_m_s;
    (separation_m + 2.0 * v * horizon_s) / rotation_rad.cos()
        + (v + neighbour_speed_m_s) * horizon_s
}

/// The velocity of `track`'s centre over the step into horizon step j [m/s] (over
/// the first step for j = 1).
fn centre_velocity(track: &Track, j: usize, period_s: f64) -> Vector2<f64> {
    let c = &track.centres;
    if j >= 2 {
        (c[j - 1] - c[j - 2]) / period_s
    } else {
        (c[1] - c[0]) / period_s
    }
}

/// A nominal whose relative motion passes an obstacle's centre closer than this
/// \[m\] heads for it: the obstacle's half-plane is tilted to the right, as a
/// neighbour's.
const DEAD_CENTRE_M: f64 = 1.0;

/// The half-plane n·(p − c_j) ≥ d of `track` at horizon step j, for the own
/// nominal state `own` (`offset` = p̄_j − c_j): its unit normal and the nominal
/// margin n·(p̄_j − c_j) − d (the row's right-hand side).
///
/// The normal is the line of centres rotated counter-clockwise by the class's
/// rotation θ. A converging neighbour ahead on the right gets more: the least
/// rotation in [θ, θ_give_way] whose normal pushes the UAV to its right at least
/// as much as in a head-on encounter (n·right ≥ sin θ), so the UAV passes behind
/// it — the pair circulates as in a head-on (each keeps the other on its left)
/// instead of both turning to one heading and flying on abreast.
fn half_plane(
    params: &DmpcParams,
    track: &Track,
    j: usize,
    own: &UavState,
    offset: Vector2<f64>,
    speed_m_s: f64,
    period_s: f64,
) -> (Vector2<f64>, f64) {
    let distance = offset.norm();
    let away = if distance > 1e-9 {
        offset / distance
    } else {
        // Coincident centres: leave to the right of the nominal heading.
        Vector2::new(own.heading.sin(), -own.heading.cos())
    };
    let rotation = match track.class {
        Class::Obstacle { moving } => {
            // Tilted towards the side the nominal passes on, relative to the
            // obstacle's motion (the right when it heads for the centre, within
            // DEAD_CENTRE_M): once a side is taken it is kept.
            let size = if moving {
                params.obstacle_normal_rotation_rad
            } else {
                params.static_normal_rotation_rad
            };
            let relative = own.velocity(speed_m_s) - centre_velocity(track, j, period_s);
            let norm = relative.norm();
            if norm > 1e-9 && relative.perp(&offset) / norm > DEAD_CENTRE_M {
                -size
            } else {
                size
            }
        }
        Class::Neighbour => {
            let base = params.neighbour_normal_rotation_rad;
            let relative = own.velocity(speed_m_s) - centre_velocity(track, j, period_s);
            if relative.dot(&offset) < 0.0 {
                give_way_rotation(
                    base,
                    params.neighbour_give_way_rotation_max_rad,
                    &away,
                    own.heading,
                )
            } else {
                base
            }
        }
    };
    let normal = Rotation2::new(rotation) * away;
    (normal, normal.dot(&offset) - track.separation_m)
}

/// The least counter-clockwise rotation φ ∈ [base, max] of the unit vector
/// `away` (from the other object to the UAV) with Rot(φ)·away·right ≥ sin(base),
/// `right` the UAV's right-hand direction at `heading_rad`; `base` where the base
/// rotation already satisfies it or where no CCW rotation up to π would (the
/// other lies behind the UAV).
fn give_way_rotation(base: f64, max: f64, away: &Vector2<f64>, heading_rad: f64) -> f64 {
    let window = FRAC_PI_2 - base;
    let right = heading_rad - FRAC_PI_2;
    let delta = wrap_angle(away.y.atan2(away.x) + base - right);
    if delta < -window {
        (base - window - delta).min(max)
    } else {
        base
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: f64 = 20.0 * std::f64::consts::PI / 180.0;
    const MAX: f64 = 75.0 * std::f64::consts::PI / 180.0;

    fn away(deg: f64) -> Vector2<f64> {
        let a = deg.to_radians();
        Vector2::new(a.cos(), a.sin())
    }

    #[test]
    fn give_way_rotation_follows_the_geometry() {
        // Head-on (the other dead ahead): the base rotation already turns right.
        assert!((give_way_rotation(BASE, MAX, &away(180.0), 0.0) - BASE).abs() < 1e-12);
        // 90° crossing, the other arriving from the right (at the UAV's −45°
        // bearing, so `away` points to 135°): rotate to 65°, n·right = sin 20°.
        let phi = give_way_rotation(BASE, MAX, &away(135.0), 0.0);
        assert!(
            (phi.to_degrees() - 65.0).abs() < 1e-9,
            "{}",
            phi.to_degrees()
        );
        let n = Rotation2::new(phi) * away(135.0);
        assert!((n.dot(&Vector2::new(0.0, -1.0)) - BASE.sin()).abs() < 1e-12);
        // The same crossing seen by the other UAV (heading 90°, this one on its
        // left): it stands on with the base rotation.
        assert!((give_way_rotation(BASE, MAX, &away(-45.0), FRAC_PI_2) - BASE).abs() < 1e-12);
        // The other on the right and slightly ahead: capped at the maximum.
        assert_eq!(give_way_rotation(BASE, MAX, &away(95.0), 0.0), MAX);
        // The other behind: no give-way.
        assert_eq!(give_way_rotation(BASE, MAX, &away(0.0), 0.0), BASE);
        // Invariant under a common rotation of the scene.
        let turned = give_way_rotation(BASE, MAX, &away(135.0 + 40.0), 40f64.to_radians());
        assert!((turned - phi).abs() < 1e-9);
    }
}
