//! The map of a plot: reference paths, flown tracks coloured by the layer in command,
//! obstacles (dynamic ones with their tracks), UAV start positions and failure points.
//! World ENU metres, x east, y north.

use anyhow::Result;
use hcas_core::metrics::TruthFrame;
use hcas_core::path::ClosedPath;
use hcas_core::scenario::Arena;
use hcas_core::{Layer, ObjectKind};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::{err, legend, RunPlot};

/// The colour of the layer in command, on the map and the layer panel.
pub(super) fn layer_colour(layer: Layer) -> RGBColor {
    match layer {
        Layer::Track => RGBColor(90, 90, 90),
        Layer::Path => RGBColor(31, 119, 180),
        Layer::Dmpc => RGBColor(44, 160, 44),
        Layer::Reactive => RGBColor(214, 39, 40),
        Layer::None => RGBColor(255, 127, 14),
    }
}

/// One colour a UAV, by its index in the frames, on the map and the time panels.
pub(super) const PATH_COLOURS: [RGBColor; 6] = [
    RGBColor(141, 160, 203),
    RGBColor(252, 141, 98),
    RGBColor(102, 194, 165),
    RGBColor(231, 138, 195),
    RGBColor(166, 216, 84),
    RGBColor(229, 196, 148),
];

/// The area a run covers: every reference path and every frame's UAVs and
/// obstacles, with a 5 % margin (the arena of a run known only from its bag).
fn bounds(paths: &[(u32, &ClosedPath)], frames: &[TruthFrame]) -> Arena {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    let mut add = |x: f64, y: f64| {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    };
    for (_, p) in paths {
        for q in p.points() {
            add(q.x, q.y);
        }
    }
    for f in frames {
        for u in &f.uavs {
            add(u.state.x, u.state.y);
        }
        for o in &f.obstacles {
            add(o.position.x - o.radius_m, o.position.y - o.radius_m);
            add(o.position.x + o.radius_m, o.position.y + o.radius_m);
        }
    }
    if !(x0.is_finite() && y0.is_finite()) {
        return Arena {
            x_min: -1.0,
            x_max: 1.0,
            y_min: -1.0,
            y_max: 1.0,
        };
    }
    // Square, so that circles stay round.
    let half = ((x1 - x0).max(y1 - y0) / 2.0).max(1.0) * 1.05;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    Arena {
        x_min: cx - half,
        x_max: cx + half,
        y_min: cy - half,
        y_max: cy + half,
    }
}

/// Draws the map of `plot` on `root`.
pub(super) fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: &RunPlot,
) -> Result<()> {
    let RunPlot {
        name,
        arena,
        ref paths,
        frames,
        metrics,
        ref escapes,
        ..
    } = *plot;
    let a = arena.unwrap_or_else(|| bounds(paths, frames));
    let title = if frames.len() > 1 {
        format!(
            "{}: {} steps, {} failure{}",
            name,
            frames.len() - 1,
            metrics.failures,
            if metrics.failures == 1 { "" } else { "s" }
        )
    } else {
        format!("{}: layout", name)
    };
    let mut chart = ChartBuilder::on(root)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(48)
        .build_cartesian_2d(a.x_min..a.x_max, a.y_min..a.y_max)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("x east [m]")
        .y_desc("y north [m]")
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;

    for (i, (uav_id, path)) in paths.iter().enumerate() {
        let colour = PATH_COLOURS[i % PATH_COLOURS.len()];
        let mut pts: Vec<(f64, f64)> = path.points().iter().map(|p| (p.x, p.y)).collect();
        pts.push(pts[0]);
        chart
            .draw_series(LineSeries::new(pts, colour.stroke_width(3)))
            .map_err(err)?
            .label(format!(
                "UAV {} reference ({:.0} m)",
                uav_id,
                path.length_m()
            ))
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(3))
            });
    }

    // Flown tracks, one segment per step in the colour of the layer that flew it.
    if frames.len() > 1 {
        for w in frames.windows(2) {
            for (a0, a1) in w[0].uavs.iter().zip(&w[1].uavs) {
                let seg = vec![(a0.state.x, a0.state.y), (a1.state.x, a1.state.y)];
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        seg,
                        layer_colour(a1.layer).stroke_width(1),
                    )))
                    .map_err(err)?;
            }
        }
        for layer in [Layer::Track, Layer::Path, Layer::Dmpc, Layer::Reactive] {
            let c = layer_colour(layer);
            chart
                .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                .map_err(err)?
                .label(format!("flown: {}", layer.name()))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2))
                });
        }
        // Dynamic obstacle tracks.
        let n = frames[0].obstacles.len();
        for j in 0..n {
            if frames[0].obstacles[j].kind == ObjectKind::Dynamic {
                let pts: Vec<(f64, f64)> = frames
                    .iter()
                    .map(|f| (f.obstacles[j].position.x, f.obstacles[j].position.y))
                    .collect();
                chart
                    .draw_series(LineSeries::new(
                        pts,
                        RGBColor(148, 103, 189).mix(0.5).stroke_width(1),
                    ))
                    .map_err(err)?;
            }
        }
    }

    // Obstacles at the first frame, true size.
    if let Some(first) = frames.first() {
        for o in &first.obstacles {
            let (fill, label) = match o.kind {
                ObjectKind::Static => (RGBColor(60, 60, 60).mix(0.8), format!("{}", o.id)),
                _ => (RGBColor(148, 103, 189).mix(0.8), format!("{}", o.id)),
            };
            let pixels = chart
                .backend_coord(&(o.position.x + o.radius_m.max(4.0), o.position.y))
                .0
                - chart.backend_coord(&(o.position.x, o.position.y)).0;
            chart
                .draw_series(std::iter::once(Circle::new(
                    (o.position.x, o.position.y),
                    pixels.max(2),
                    fill.filled(),
                )))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    label,
                    (o.position.x + o.radius_m + 4.0, o.position.y + 4.0),
                    ("sans-serif", 12),
                )))
                .map_err(err)?;
        }
        for u in &first.uavs {
            let (x, y) = (u.state.x, u.state.y);
            let tip = (
                x + 25.0 * u.state.heading.cos(),
                y + 25.0 * u.state.heading.sin(),
            );
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(x, y), tip],
                    BLACK.stroke_width(2),
                )))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Circle::new((x, y), 4, BLACK.filled())))
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("UAV {}", u.id),
                    (x + 6.0, y - 6.0),
                    ("sans-serif", 12),
                )))
                .map_err(err)?;
        }
    }
    chart
        .draw_series(
            metrics
                .failure_events
                .iter()
                .map(|e| Cross::new((e.position.x, e.position.y), 4, RED.stroke_width(2))),
        )
        .map_err(err)?;
    // The oracle's escapes of the avoidable failures, from the step they start at.
    let escape_colour = RGBColor(23, 190, 207);
    for (i, states) in escapes.iter().enumerate() {
        let pts: Vec<(f64, f64)> = states.iter().map(|s| (s.x, s.y)).collect();
        let drawn = chart
            .draw_series(std::iter::once(PathElement::new(
                pts,
                escape_colour.stroke_width(2),
            )))
            .map_err(err)?;
        if i == 0 {
            drawn
                .label("escape the oracle found")
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], escape_colour.stroke_width(2))
                });
        }
    }

    legend(&mut chart)
}
