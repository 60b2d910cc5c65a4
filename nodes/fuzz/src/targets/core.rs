//! `geometry` and `plos`: `hcas_core`'s closest approach of two tracks
//! ([`min_distance`]), path building ([`ClosedPath::from_polygon`],
//! [`ClosedPath::rounded_polygon`], [`ClosedPath::from_uniform_samples`]) and path
//! queries (projection, point and heading at an arc length, closest sample ahead),
//! and PLOS tracking ([`track`]), on arbitrary polygons, spacings, points and states.
//!
//! Properties: no panic, no hang; a path built has finite samples and a finite
//! positive length; for realistic inputs a projection lies on the lap with a finite
//! offset and the closest approach is finite; PLOS's heading rate never exceeds
//! ω_max and is finite, whatever the state (0, straight on, where none can be
//! computed), and its roll-out has the configured length.
//! Bounds: 192 MiB a case for geometry (two paths of up to 2¹⁸ samples, about 280
//! bytes a sample with their bounding volumes), 128 MiB for PLOS (one random polygon
//! path of up to 2¹⁸ samples).

use hcas_core::geometry::min_distance;
use hcas_core::path::ClosedPath;
use hcas_core::plos::track;
use hcas_core::UavState;
use nalgebra::Point2;
use proptest::collection::vec;
use proptest::prelude::*;

use crate::gen::{num, paper, path, range, size, state, track as states, PathChoice, Range};
use crate::Target;

pub(super) const GEOMETRY: Target = Target {
    name: "geometry",
    about: "closest approach, path building and path queries on arbitrary input",
    max_case_bytes: 192 << 20,
    drive: |runner, guard| crate::drive(runner, guard, geometry_input(), check_geometry),
};

pub(super) const PLOS: Target = Target {
    name: "plos",
    about: "PLOS tracking of the paper's and random paths from arbitrary states",
    max_case_bytes: 128 << 20,
    drive: |runner, guard| crate::drive(runner, guard, plos_input(), check_plos),
};

/// The input of one geometry case.
#[derive(Debug, Clone)]
pub struct GeometryInput {
    range: Range,
    a: Vec<UavState>,
    b: Vec<UavState>,
    radius_m: f64,
    period_s: f64,
    vertices: Vec<(f64, f64)>,
    corner_radius_m: f64,
    spacing_m: f64,
    queries: Vec<(f64, f64, f64, f64)>,
}

fn geometry_input() -> impl Strategy<Value = GeometryInput> {
    range().prop_flat_map(|r| {
        (
            states(r, 30),
            states(r, 30),
            size(r, 100.0),
            prop_oneof![Just(0.1), size(r, 1.0)],
            vec((num(r, 3000.0), num(r, 3000.0)), 0..8),
            size(r, 200.0),
            prop_oneof![3 => Just(1.9), 1 => size(r, 50.0)],
            vec(
                (
                    num(r, 3000.0),
                    num(r, 3000.0),
                    num(r, 5000.0),
                    size(r, 500.0),
                ),
                1..4,
            ),
        )
            .prop_map(
                move |(a, b, radius_m, period_s, vertices, corner_radius_m, spacing_m, queries)| {
                    GeometryInput {
                        range: r,
                        a,
                        b,
                        radius_m,
                        period_s,
                        vertices,
                        corner_radius_m,
                        spacing_m,
                        queries,
                    }
                },
            )
    })
}

fn check_geometry(input: &GeometryInput) -> Result<(), String> {
    let realistic = input.range == Range::Realistic;
    let pa: Vec<Point2<f64>> = input.a.iter().map(UavState::position).collect();
    let pb: Vec<Point2<f64>> = input.b.iter().map(UavState::position).collect();
    let (d, t) = min_distance(&pa, &pb, input.radius_m, input.period_s);
    if realistic && !pa.is_empty() && !pb.is_empty() && (!d.is_finite() || !t.is_finite()) {
        return Err(format!("closest approach ({d}, {t}) is not finite"));
    }

    let vertices: Vec<Point2<f64>> = input
        .vertices
        .iter()
        .map(|&(x, y)| Point2::new(x, y))
        .collect();
    let built = [
        ClosedPath::from_polygon(&vertices, input.spacing_m),
        ClosedPath::rounded_polygon(&vertices, input.corner_radius_m, input.spacing_m),
        ClosedPath::from_uniform_samples(vertices.clone(), input.spacing_m),
    ];
    let mut paths = vec![paper().scenario.paths[0].clone()];
    for p in built.into_iter().flatten() {
        let finite = p
            .points()
            .iter()
            .all(|q| q.x.is_finite() && q.y.is_finite());
        let length = p.length_m();
        if !finite || !length.is_finite() || length <= 0.0 {
            return Err(format!(
                "a built path is not finite (length {})",
                p.length_m()
            ));
        }
        paths.push(p);
    }
    for p in &paths {
        for &(x, y, s, length) in &input.queries {
            let q = Point2::new(x, y);
            let proj = p.project(&q);
            if realistic
                && !(proj.s_m >= 0.0 && proj.s_m < p.length_m() && proj.cross_track_m.is_finite())
            {
                return Err(format!(
                    "projection {proj:?} of {q} is off the lap of {} m",
                    p.length_m()
                ));
            }
            let _ = (p.point_at(s), p.heading_at(s), p.distance(&q));
            let _ = p.closest_ahead(s, length, &q);
        }
    }
    Ok(())
}

/// The input of one PLOS case.
#[derive(Debug, Clone)]
pub struct PlosInput {
    state: UavState,
    path: PathChoice,
}

fn plos_input() -> impl Strategy<Value = PlosInput> {
    range()
        .prop_flat_map(|r| (state(r), path(r)).prop_map(|(state, path)| PlosInput { state, path }))
}

fn check_plos(input: &PlosInput) -> Result<(), String> {
    let p = &paper().uav;
    let cmd = track(&input.state, &input.path.build(), &p.plos, &p.vehicle);
    let max = p.vehicle.max_heading_rate_rad_s;
    if cmd.predicted.len() != p.plos.prediction_steps(&p.vehicle)
        || cmd.controls.len() != cmd.predicted.len()
    {
        return Err(format!("roll-out of {} states", cmd.predicted.len()));
    }
    match cmd.controls.iter().find(|u| u.is_nan() || u.abs() > max) {
        Some(u) => Err(format!(
            "heading rate {u} (ω_max {max}) from {:?}",
            input.state
        )),
        None => Ok(()),
    }
}
