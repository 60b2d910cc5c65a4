//! The sparse QP of one SCP iteration: its fixed layout (variables, rows,
//! sparsity) and the values that change between iterations.
//!
//! Variables `z` (all deviations from the nominal roll-out, or slacks):
//!
//! ```text
//! δu_j        j = 0..N−1          index j
//! δx_j        j = 1..N, (x, y, φ) index N + 3(j−1) + c
//! σ_{j,m}     j = 1..N, slot m    index 4N + (j−1)·S + m
//! ```
//!
//! Rows of `A·z + s = b` (clarabel's form):
//!
//! ```text
//! zero cone   3N rows   δx_{j+1} − A_j·δx_j − B_j·δu_j = 0         row 3j + c
//! s ≥ 0       N·S rows  −n·δp_j − σ_{j,m} ≤ n·(p̄_j − c_j) − d     row 3N + (j−1)·S + m
//! s ≥ 0       2N rows   δu_j ≤ ω − ū_j,  −δu_j ≤ ω + ū_j           row 3N + NS + 2j (+1)
//! ```

use clarabel::algebra::CscMatrix;
use clarabel::solver::SupportedConeT;
use nalgebra::Vector2;

use crate::params::DmpcParams;

/// The numbers of a linearisation that enter `A`: per step j = 0..N−1 the sine
/// and cosine of the nominal midpoint heading, and per row (j, m) the (possibly
/// zeroed) half-plane normal.
#[derive(Debug, Clone)]
pub(crate) struct Linearisation {
    pub(crate) mid_sin_cos: Vec<(f64, f64)>,
    pub(crate) normals: Vec<Vector2<f64>>,
}

/// Index arithmetic of the fixed QP layout.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Layout {
    pub(crate) steps: usize,
    pub(crate) slots: usize,
}

impl Layout {
    pub(crate) fn variables(&self) -> usize {
        self.steps * (4 + self.slots)
    }

    pub(crate) fn zero_rows(&self) -> usize {
        3 * self.steps
    }

    pub(crate) fn rows(&self) -> usize {
        self.steps * (5 + self.slots)
    }

    pub(crate) fn u(&self, j: usize) -> usize {
        j
    }

    /// δx_j, j = 1..=N, component c (0 x, 1 y, 2 φ).
    pub(crate) fn x(&self, j: usize, c: usize) -> usize {
        self.steps + 3 * (j - 1) + c
    }

    /// σ_{j,m}, j = 1..=N.
    pub(crate) fn slack(&self, j: usize, m: usize) -> usize {
        4 * self.steps + (j - 1) * self.slots + m
    }

    /// The half-plane row of step j = 1..=N, slot m.
    pub(crate) fn half_plane_row(&self, j: usize, m: usize) -> usize {
        3 * self.steps + (j - 1) * self.slots + m
    }

    /// The upper input-bound row of δu_j (the lower one follows).
    pub(crate) fn bound_row(&self, j: usize) -> usize {
        3 * self.steps + self.steps * self.slots + 2 * j
    }

    pub(crate) fn cones(&self) -> [SupportedConeT<f64>; 2] {
        [
            SupportedConeT::ZeroConeT(self.zero_rows()),
            SupportedConeT::NonnegativeConeT(self.rows() - self.zero_rows()),
        ]
    }

    /// Calls `emit(column, row, value)` for every structural entry of `A`, column
    /// by column, rows ascending: the one definition of A's sparsity and values.
    pub(crate) fn emit_a(
        &self,
        chord_m: f64,
        period_s: f64,
        lin: &Linearisation,
        mut emit: impl FnMut(usize, usize, f64),
    ) {
        let n = self.steps;
        let half = 0.5 * period_s;
        for j in 0..n {
            let (s, c) = lin.mid_sin_cos[j];
            let col = self.u(j);
            emit(col, 3 * j, chord_m * half * s);
            emit(col, 3 * j + 1, -chord_m * half * c);
            emit(col, 3 * j + 2, -period_s);
            emit(col, self.bound_row(j), 1.0);
            emit(col, self.bound_row(j) + 1, -1.0);
        }
        for j in 1..=n {
            for comp in 0..3 {
                let col = self.x(j, comp);
                emit(col, 3 * (j - 1) + comp, 1.0);
                if j < n {
                    match comp {
                        2 => {
                            let (s, c) = lin.mid_sin_cos[j];
                            emit(col, 3 * j, chord_m * s);
                            emit(col, 3 * j + 1, -chord_m * c);
                            emit(col, 3 * j + 2, -1.0);
                        }
                        _ => emit(col, 3 * j + comp, -1.0),
                    }
                }
                if comp < 2 {
                    for m in 0..self.slots {
                        let normal = lin.normals[(j - 1) * self.slots + m];
                        emit(col, self.half_plane_row(j, m), -normal[comp]);
                    }
                }
            }
        }
        for j in 1..=n {
            for m in 0..self.slots {
                emit(self.slack(j, m), self.half_plane_row(j, m), -1.0);
            }
        }
    }

    /// `A` as a CSC matrix with the values of `lin`.
    pub(crate) fn a_matrix(
        &self,
        chord_m: f64,
        period_s: f64,
        lin: &Linearisation,
    ) -> CscMatrix<f64> {
        let mut colptr = vec![0usize; self.variables() + 1];
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        self.emit_a(chord_m, period_s, lin, |col, row, value| {
            colptr[col + 1] += 1;
            rowval.push(row);
            nzval.push(value);
        });
        for c in 0..self.variables() {
            colptr[c + 1] += colptr[c];
        }
        CscMatrix::new(self.rows(), self.variables(), colptr, rowval, nzval)
    }

    /// The constant cost Hessian `P` (upper triangle) of ½zᵀPz + qᵀz.
    pub(crate) fn p_matrix(&self, params: &DmpcParams) -> CscMatrix<f64> {
        let n = self.steps;
        let r_u = params.input_weight_s2_per_rad2;
        let r_du = params.input_rate_weight_s2_per_rad2;
        // (column, row, value), columns ascending, rows ascending within one.
        let mut entries = Vec::with_capacity(self.variables() + n);
        for j in 0..n {
            if j > 0 {
                entries.push((self.u(j), self.u(j - 1), -2.0 * r_du));
            }
            let rate_terms = if j + 1 < n { 2.0 } else { 1.0 };
            entries.push((self.u(j), self.u(j), 2.0 * r_u + 2.0 * r_du * rate_terms));
        }
        for j in 1..=n {
            let w = stage_weight(params, j, n);
            for comp in 0..3 {
                let q = if comp < 2 {
                    params.position_weight_per_m2
                } else {
                    params.heading_weight_per_rad2
                };
                let col = self.x(j, comp);
                entries.push((col, col, 2.0 * w * q));
            }
        }
        for j in 1..=n {
            for m in 0..self.slots {
                let col = self.slack(j, m);
                entries.push((col, col, 2.0 * params.slack_weight_per_m2));
            }
        }
        let mut colptr = vec![0usize; self.variables() + 1];
        for &(col, _, _) in &entries {
            colptr[col + 1] += 1;
        }
        for c in 0..self.variables() {
            colptr[c + 1] += colptr[c];
        }
        let rowval = entries.iter().map(|e| e.1).collect();
        let nzval = entries.iter().map(|e| e.2).collect();
        CscMatrix::new(self.variables(), self.variables(), colptr, rowval, nzval)
    }
}

/// The factor on the stage weights at horizon step j = 1..=N.
pub(crate) fn stage_weight(params: &DmpcParams, j: usize, n: usize) -> f64 {
    if j == n {
        params.terminal_weight_factor
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clarabel::algebra::TriangularMatrixChecks;

    fn lin(layout: &Layout) -> Linearisation {
        Linearisation {
            mid_sin_cos: vec![(0.6, 0.8); layout.steps],
            normals: vec![Vector2::new(0.0, 1.0); layout.steps * layout.slots],
        }
    }

    #[test]
    fn a_is_a_valid_csc_with_the_documented_shape() {
        let layout = Layout { steps: 5, slots: 3 };
        let a = layout.a_matrix(1.9, 0.1, &lin(&layout));
        a.check_format().unwrap();
        assert_eq!((a.m, a.n), (layout.rows(), layout.variables()));
        // Per step: 5 entries in δu, 3 + 2·S identity/half-plane entries in δx
        // (+ 1 + 1 + 3 coupling to the next step), S slacks.
        let n = layout.steps;
        let s = layout.slots;
        let expected = n * 5 + n * (3 + 2 * s) + (n - 1) * 5 + n * s;
        assert_eq!(a.nzval.len(), expected);
        // The half-plane row of (j = 2, m = 1) holds −n_y on δy_2 and −1 on σ.
        let row = layout.half_plane_row(2, 1);
        let col_y = layout.x(2, 1);
        let k = (a.colptr[col_y]..a.colptr[col_y + 1])
            .find(|&k| a.rowval[k] == row)
            .unwrap();
        assert_eq!(a.nzval[k], -1.0);
    }

    #[test]
    fn p_is_upper_triangular() {
        let layout = Layout { steps: 4, slots: 2 };
        let params = DmpcParams {
            horizon_steps: 4,
            scp_iterations: 1,
            scp_tolerance_rad_s: 0.0,
            warning_time_s: 0.4,
            separation_margin_m: 5.0,
            static_separation_margin_m: 5.0,
            dynamic_separation_margin_m: 5.0,
            neighbour_normal_rotation_rad: 0.0,
            neighbour_give_way_rotation_max_rad: 0.0,
            obstacle_normal_rotation_rad: 0.0,
            static_normal_rotation_rad: 0.0,
            max_neighbours: 1,
            max_obstacles: 1,
            position_weight_per_m2: 1.0,
            heading_weight_per_rad2: 1.0,
            terminal_weight_factor: 10.0,
            input_weight_s2_per_rad2: 1.0,
            input_rate_weight_s2_per_rad2: 1.0,
            slack_weight_per_m2: 100.0,
            time_budget_s: 1.0,
        };
        let p = layout.p_matrix(&params);
        p.check_format().unwrap();
        assert!(p.is_triu());
        assert_eq!(p.nzval.len(), layout.variables() + layout.steps - 1);
    }
}
