//! A uniform grid over points of the plane (ENU, metres), built once per step, that
//! answers "which points may lie within r of c" in time proportional to the answer
//! instead of to the number of points.
//!
//! [`Grid::candidates`] returns a superset of the points within the disc, in index
//! order: callers keep their exact distance test, so an answer from the grid is
//! the same as one from scanning every point, in the same order. Points with a
//! non-finite coordinate are candidates of every query.

use nalgebra::Point2;

/// Points binned in square cells of side `cell_m`.
#[derive(Debug, Clone)]
pub struct Grid {
    cell_m: f64,
    /// (cell, point index), sorted by cell then index.
    entries: Vec<((i64, i64), u32)>,
    /// Cells in `entries` order, each with the range of its entries.
    cells: Vec<((i64, i64), std::ops::Range<usize>)>,
    /// Points with a non-finite coordinate.
    unplaced: Vec<u32>,
    len: usize,
}

impl Grid {
    /// Bins `points` (index i is `points[i]`) in cells of side `cell_m`; a query of
    /// radius ≤ `cell_m` reads at most 3 × 3 cells. A `cell_m` that is not a
    /// positive finite number is taken as 1 m.
    ///
    /// # Panics
    /// With more than `u32::MAX` points.
    pub fn new(points: impl IntoIterator<Item = Point2<f64>>, cell_m: f64) -> Self {
        let cell_m = if cell_m.is_finite() && cell_m > 0.0 {
            cell_m
        } else {
            1.0
        };
        let mut entries = Vec::new();
        let mut unplaced = Vec::new();
        let mut len = 0;
        for (i, p) in points.into_iter().enumerate() {
            let i = u32::try_from(i).expect("at most u32::MAX points");
            match cell_of(&p, cell_m) {
                Some(cell) => entries.push((cell, i)),
                None => unplaced.push(i),
            }
            len += 1;
        }
        entries.sort_unstable();
        let mut cells: Vec<((i64, i64), std::ops::Range<usize>)> = Vec::new();
        for (e, (cell, _)) in entries.iter().enumerate() {
            match cells.last_mut() {
                Some((last, range)) if last == cell => range.end = e + 1,
                _ => cells.push((*cell, e..e + 1)),
            }
        }
        Self {
            cell_m,
            entries,
            cells,
            unplaced,
            len,
        }
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.len
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Replaces `out` with the indices, ascending, of every point that may lie within
    /// `radius_m` of `centre`: at least every point at distance ≤ `radius_m`. An
    /// infinite or NaN radius or centre gives every point.
    pub fn candidates(&self, centre: &Point2<f64>, radius_m: f64, out: &mut Vec<usize>) {
        out.clear();
        if radius_m < 0.0 {
            out.extend(self.unplaced.iter().map(|&i| i as usize));
            return;
        }
        let corner = |sign: f64| {
            let p = Point2::new(centre.x + sign * radius_m, centre.y + sign * radius_m);
            cell_of(&p, self.cell_m)
        };
        let (Some(lo), Some(hi)) = (corner(-1.0), corner(1.0)) else {
            out.extend(0..self.len);
            return;
        };
        let span = |a: i64, b: i64| b as f64 - a as f64 + 1.0;
        if span(lo.0, hi.0) * span(lo.1, hi.1) > self.cells.len() as f64 {
            // Fewer occupied cells than cells in the square: read them all.
            for (cell, range) in &self.cells {
                if (lo.0..=hi.0).contains(&cell.0) && (lo.1..=hi.1).contains(&cell.1) {
                    out.extend(self.entries[range.clone()].iter().map(|e| e.1 as usize));
                }
            }
        } else {
            for x in lo.0..=hi.0 {
                // Cells (x, lo.1..=hi.1) are contiguous in the sorted list.
                let start = self.cells.partition_point(|(c, _)| *c < (x, lo.1));
                for (cell, range) in &self.cells[start..] {
                    if *cell > (x, hi.1) {
                        break;
                    }
                    out.extend(self.entries[range.clone()].iter().map(|e| e.1 as usize));
                }
            }
        }
        out.extend(self.unplaced.iter().map(|&i| i as usize));
        out.sort_unstable();
    }
}

/// The cell of `p`; `None` for a non-finite coordinate or one beyond ±2⁶² cells.
fn cell_of(p: &Point2<f64>, cell_m: f64) -> Option<(i64, i64)> {
    const LIMIT: f64 = (1u64 << 62) as f64;
    let (x, y) = ((p.x / cell_m).floor(), (p.y / cell_m).floor());
    (x.abs() < LIMIT && y.abs() < LIMIT).then_some((x as i64, y as i64))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A deterministic stream of numbers uniform in [0, 1) (xorshift64).
    pub(crate) fn uniform(seed: u64) -> impl FnMut() -> f64 {
        let mut state = seed.max(1);
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A deterministic scatter of points over ±`extent_m`.
    fn scatter(n: usize, extent_m: f64) -> Vec<Point2<f64>> {
        let mut next = uniform(0x2545_f491_4f6c_dd1d);
        (0..n)
            .map(|_| {
                Point2::new(
                    (next() * 2.0 - 1.0) * extent_m,
                    (next() * 2.0 - 1.0) * extent_m,
                )
            })
            .collect()
    }

    fn within(points: &[Point2<f64>], c: &Point2<f64>, r: f64) -> Vec<usize> {
        (0..points.len())
            .filter(|&i| (points[i] - c).norm() <= r)
            .collect()
    }

    #[test]
    fn candidates_contain_every_point_in_the_disc_in_index_order() {
        let points = scatter(2000, 3000.0);
        let mut out = Vec::new();
        for cell_m in [50.0, 400.0, 5000.0] {
            let grid = Grid::new(points.iter().copied(), cell_m);
            assert_eq!(grid.len(), 2000);
            for (c, r) in [
                (Point2::new(0.0, 0.0), 300.0),
                (Point2::new(-2900.0, 2900.0), 450.0),
                (Point2::new(10.0, -20.0), 0.0),
                (Point2::new(0.0, 0.0), 10_000.0),
                (points[17], 1e-9),
            ] {
                grid.candidates(&c, r, &mut out);
                assert!(out.windows(2).all(|w| w[0] < w[1]), "ascending, no repeat");
                let exact: Vec<usize> = out
                    .iter()
                    .copied()
                    .filter(|&i| (points[i] - c).norm() <= r)
                    .collect();
                assert_eq!(exact, within(&points, &c, r), "cell {cell_m}, {c}, r {r}");
            }
        }
    }

    #[test]
    fn a_query_of_one_cell_reads_only_nearby_points() {
        let points = scatter(10_000, 10_000.0);
        let grid = Grid::new(points.iter().copied(), 200.0);
        let mut out = Vec::new();
        grid.candidates(&Point2::new(0.0, 0.0), 200.0, &mut out);
        // 3 × 3 cells of 200 m at 10⁴ points per (20 km)²: 36 expected.
        assert!(out.len() < 100, "{}", out.len());
    }

    #[test]
    fn non_finite_points_and_queries_are_candidates_everywhere() {
        let points = vec![
            Point2::new(0.0, 0.0),
            Point2::new(f64::NAN, 0.0),
            Point2::new(1e6, 1e6),
            Point2::new(f64::INFINITY, 1.0),
        ];
        let grid = Grid::new(points, 10.0);
        let mut out = Vec::new();
        grid.candidates(&Point2::new(0.0, 0.0), 5.0, &mut out);
        assert_eq!(out, vec![0, 1, 3]);
        grid.candidates(&Point2::new(0.0, 0.0), f64::INFINITY, &mut out);
        assert_eq!(out, vec![0, 1, 2, 3]);
        grid.candidates(&Point2::new(f64::NAN, 0.0), 5.0, &mut out);
        assert_eq!(out, vec![0, 1, 2, 3]);
        grid.candidates(&Point2::new(0.0, 0.0), -1.0, &mut out);
        assert_eq!(out, vec![1, 3]);
        let empty = Grid::new(std::iter::empty(), f64::NAN);
        empty.candidates(&Point2::new(0.0, 0.0), 1.0, &mut out);
        assert!(out.is_empty() && empty.is_empty());
    }
}
