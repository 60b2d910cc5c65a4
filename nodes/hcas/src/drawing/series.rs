//! The time panels of a run's plot, one above the other, over the run's time \[s\]
//! (frame k at k·T): each UAV's distance to its nearest object with R_s and the
//! failures marked, the layer in command of each UAV, and each UAV's heading rate
//! with ±ω_max. A UAV keeps its map colour ([`PATH_COLOURS`]) on every panel.

use std::ops::Range;

use anyhow::{anyhow, Result};
use hcas_core::metrics::nearest_distances_m;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::tracks::{layer_colour, PATH_COLOURS};
use super::{err, legend, RunPlot};

/// The distance panel shows 0 to this many R_s; a UAV with nothing nearer leaves a
/// gap.
const REACH_IN_RADII: f64 = 5.0;

/// Draws the three panels of `plot` (which has at least two frames) on `area`.
pub(super) fn draw<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    plot: &RunPlot,
) -> Result<()> {
    let last = plot.frames.last().map_or(0, |f| f.step) as f64;
    let time = 0.0..(last * plot.period_s).max(plot.period_s);
    let reach_m = REACH_IN_RADII * plot.radius_safe_m;
    if !(time.end.is_finite() && time.end > 0.0 && reach_m.is_finite() && reach_m > 0.0) {
        return Err(anyhow!(
            "a run of T = {} s and R_s = {} m has no time axis or distance axis to draw",
            plot.period_s,
            plot.radius_safe_m
        ));
    }
    let panels = area.split_evenly((3, 1));
    distances(&panels[0], plot, time.clone())?;
    layers(&panels[1], plot, time.clone())?;
    heading_rates(&panels[2], plot, time)?;
    Ok(())
}

/// An axis label with `decimals` decimals, without a "-0".
fn tick(v: f64, decimals: usize) -> String {
    let text = format!("{v:.decimals$}");
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => text,
    }
}

/// Frame k's time \[s\].
fn t(plot: &RunPlot, step: u64) -> f64 {
    step as f64 * plot.period_s
}

/// Each UAV's distance to its nearest object (centre to centre to a UAV, to an
/// obstacle's surface, as failures are counted), R_s, and a cross at each failure.
fn distances<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    plot: &RunPlot,
    time: Range<f64>,
) -> Result<()> {
    let reach_m = REACH_IN_RADII * plot.radius_safe_m;
    let mut chart = ChartBuilder::on(area)
        .caption("distance to the nearest object", ("sans-serif", 16))
        .margin(8)
        .margin_right(20)
        .x_label_area_size(28)
        .y_label_area_size(52)
        .build_cartesian_2d(time, 0.0..reach_m)
        .map_err(err)?;
    chart
        .configure_mesh()
        .y_desc("[m]")
        .x_label_formatter(&|v| tick(*v, 0))
        .y_label_formatter(&|v| tick(*v, 0))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    let nearest: Vec<Vec<f64>> = plot
        .frames
        .iter()
        .map(|f| nearest_distances_m(f, reach_m))
        .collect();
    let uavs = plot.frames[0].uavs.len();
    for i in 0..uavs {
        let colour = PATH_COLOURS[i % PATH_COLOURS.len()];
        // One line for each stretch with something within reach.
        let mut stretch: Vec<(f64, f64)> = Vec::new();
        for (f, d) in plot.frames.iter().zip(&nearest) {
            match d.get(i) {
                Some(&d) if d.is_finite() => stretch.push((t(plot, f.step), d.max(0.0))),
                _ => draw_line(&mut chart, &mut stretch, colour)?,
            }
        }
        draw_line(&mut chart, &mut stretch, colour)?;
    }
    let end = chart.x_range().end;
    chart
        .draw_series(LineSeries::new(
            [(0.0, plot.radius_safe_m), (end, plot.radius_safe_m)],
            RED.mix(0.6).stroke_width(1),
        ))
        .map_err(err)?
        .label(format!("R_s = {} m", plot.radius_safe_m))
        .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], RED.stroke_width(1)));
    chart
        .draw_series(plot.metrics.failure_events.iter().map(|e| {
            Cross::new(
                (t(plot, e.step), e.distance_m.clamp(0.0, reach_m)),
                4,
                RED.stroke_width(2),
            )
        }))
        .map_err(err)?
        .label(format!("failure ({})", plot.metrics.failures))
        .legend(|(x, y)| Cross::new((x + 9, y), 4, RED.stroke_width(2)));
    legend(&mut chart)
}

/// Draws `points` as one line and empties it.
fn draw_line<DB: DrawingBackend>(
    chart: &mut ChartContext<DB, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    points: &mut Vec<(f64, f64)>,
    colour: RGBColor,
) -> Result<()> {
    if !points.is_empty() {
        chart
            .draw_series(LineSeries::new(points.drain(..), colour.stroke_width(1)))
            .map_err(err)?;
    }
    Ok(())
}

/// One row a UAV (ids on the axis), coloured over each step by the layer that
/// commanded it (frame k's layer, over the step into frame k).
fn layers<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    plot: &RunPlot,
    time: Range<f64>,
) -> Result<()> {
    let ids: Vec<u32> = plot.frames[0].uavs.iter().map(|u| u.id).collect();
    let rows = ids.len().max(1);
    let mut chart = ChartBuilder::on(area)
        .caption(
            "layer in command (colours as on the map)",
            ("sans-serif", 16),
        )
        .margin(8)
        .margin_right(20)
        .x_label_area_size(28)
        .y_label_area_size(52)
        .build_cartesian_2d(time, -0.5..rows as f64 - 0.5)
        .map_err(err)?;
    let label = |y: &f64| {
        let row = y.round();
        match ids.get(row as usize) {
            Some(id) if (y - row).abs() < 1e-6 && row >= 0.0 => format!("UAV {id}"),
            _ => String::new(),
        }
    };
    chart
        .configure_mesh()
        .disable_y_mesh()
        .y_labels(rows.min(20))
        .y_label_formatter(&label)
        .x_label_formatter(&|v| tick(*v, 0))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    for i in 0..ids.len() {
        // Runs of steps under one layer: (layer, first step's start, last step's end).
        let mut runs = Vec::new();
        for w in plot.frames.windows(2) {
            let Some(sample) = w[1].uavs.get(i) else {
                continue;
            };
            let (t0, t1) = (t(plot, w[0].step), t(plot, w[1].step));
            match runs.last_mut() {
                Some((layer, _, end)) if *layer == sample.layer => *end = t1,
                _ => runs.push((sample.layer, t0, t1)),
            }
        }
        let y = i as f64;
        chart
            .draw_series(runs.into_iter().map(|(layer, t0, t1)| {
                Rectangle::new([(t0, y - 0.4), (t1, y + 0.4)], layer_colour(layer).filled())
            }))
            .map_err(err)?;
    }
    Ok(())
}

/// Each UAV's heading rate over each step \[rad/s\], with ±ω_max where known.
fn heading_rates<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    plot: &RunPlot,
    time: Range<f64>,
) -> Result<()> {
    let largest = plot
        .frames
        .iter()
        .flat_map(|f| f.uavs.iter().map(|u| u.heading_rate_rad_s.abs()))
        .filter(|u| u.is_finite())
        .fold(0.0, f64::max);
    let bound = plot.max_heading_rate_rad_s.unwrap_or(largest);
    let half = (bound.max(largest) * 1.1).max(1e-3);
    let mut chart = ChartBuilder::on(area)
        .caption("heading rate", ("sans-serif", 16))
        .margin(8)
        .margin_right(20)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(time, -half..half)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .y_desc("[rad/s]")
        .x_label_formatter(&|v| tick(*v, 0))
        .y_label_formatter(&|v| tick(*v, 1))
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    let uavs = plot.frames[0].uavs.len();
    for i in 0..uavs {
        let colour = PATH_COLOURS[i % PATH_COLOURS.len()];
        let points = plot.frames.iter().skip(1).filter_map(|f| {
            let u = f.uavs.get(i)?.heading_rate_rad_s;
            u.is_finite().then(|| (t(plot, f.step), u))
        });
        chart
            .draw_series(LineSeries::new(points, colour.stroke_width(1)))
            .map_err(err)?;
    }
    if let Some(max) = plot.max_heading_rate_rad_s {
        let end = chart.x_range().end;
        for u in [max, -max] {
            chart
                .draw_series(LineSeries::new(
                    [(0.0, u), (end, u)],
                    BLACK.mix(0.5).stroke_width(1),
                ))
                .map_err(err)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::{draw, tracks::layer_colour, RunPlot, MAP_PX, SERIES_PX};
    use hcas_core::metrics::{MetricsAccumulator, RunMetrics, TruthFrame, UavSample};
    use hcas_core::path::ClosedPath;
    use hcas_core::{Layer, UavState};
    use nalgebra::Point2;
    use plotters::prelude::*;

    /// Columns of the layer panel's rows (the column's middle third, without its
    /// caption, axis labels and tick labels) holding a pixel of `layer`'s colour.
    fn columns_of(buffer: &[u8], layer: Layer) -> Vec<u32> {
        let (width, height) = (MAP_PX + SERIES_PX, MAP_PX);
        let RGBColor(r, g, b) = layer_colour(layer);
        (MAP_PX + 64..width)
            .filter(|&x| {
                (height / 3 + 32..2 * height / 3 - 40).any(|y| {
                    let i = 3 * (y * width + x) as usize;
                    buffer[i..i + 3] == [r, g, b]
                })
            })
            .collect()
    }

    #[test]
    fn ticks_have_no_negative_zero() {
        assert_eq!(super::tick(-0.0, 1), "0.0");
        assert_eq!(super::tick(-1e-17, 1), "0.0");
        assert_eq!(super::tick(-0.25, 1), "-0.2");
        assert_eq!(super::tick(499.6, 0), "500");
    }

    /// Two UAVs 1 km apart fly 100 steps east: tracking for steps 1–50, then the DMPC
    /// in command. Their paths, frames and metrics.
    fn two_uavs() -> ([ClosedPath; 2], Vec<TruthFrame>, RunMetrics) {
        let square = |y: f64| {
            let v = [
                (-500.0, y),
                (500.0, y),
                (500.0, y + 200.0),
                (-500.0, y + 200.0),
            ];
            ClosedPath::from_polygon(&v.map(|(x, y)| Point2::new(x, y)), 2.0).unwrap()
        };
        let paths = [square(0.0), square(1000.0)];
        let frames: Vec<TruthFrame> = (0..=100u64)
            .map(|k| TruthFrame {
                step: k,
                uavs: (0..2)
                    .map(|i| UavSample {
                        id: i + 1,
                        state: UavState::new(k as f64, 1000.0 * i as f64, 0.0),
                        heading_rate_rad_s: 0.0,
                        layer: if k > 50 { Layer::Dmpc } else { Layer::Track },
                    })
                    .collect(),
                obstacles: Vec::new(),
            })
            .collect();
        let mut acc = MetricsAccumulator::new(30.0, 0.1, paths.to_vec());
        frames.iter().for_each(|f| acc.add(f));
        let metrics = acc.finish();
        (paths, frames, metrics)
    }

    fn plot<'a>(
        paths: &'a [ClosedPath; 2],
        frames: &'a [TruthFrame],
        metrics: &'a RunMetrics,
    ) -> RunPlot<'a> {
        RunPlot {
            name: "two",
            arena: None,
            paths: vec![(1, &paths[0]), (2, &paths[1])],
            frames,
            metrics,
            period_s: 0.1,
            radius_safe_m: 30.0,
            max_heading_rate_rad_s: Some(0.6),
            escapes: Vec::new(),
        }
    }

    #[test]
    fn a_period_or_radius_with_no_axis_to_draw_is_an_error() {
        let (paths, frames, metrics) = two_uavs();
        let mut buffer = vec![0u8; 3 * ((MAP_PX + SERIES_PX) * MAP_PX) as usize];
        super::super::register_font().unwrap();
        for (period_s, radius_safe_m) in [(1e307, 30.0), (0.1, 1e308), (0.1, 0.0)] {
            let p = RunPlot {
                period_s,
                radius_safe_m,
                ..plot(&paths, &frames, &metrics)
            };
            let area = BitMapBackend::with_buffer(&mut buffer, (MAP_PX + SERIES_PX, MAP_PX))
                .into_drawing_area();
            let e = draw(area, &p).unwrap_err().to_string();
            assert!(e.contains("no time axis or distance axis"), "{e}");
        }
    }

    #[test]
    fn the_layer_panel_colours_each_step_by_the_layer_in_command() {
        let (paths, frames, metrics) = two_uavs();
        let plot = plot(&paths, &frames, &metrics);
        super::super::register_font().unwrap();
        let mut buffer = vec![0u8; 3 * ((MAP_PX + SERIES_PX) * MAP_PX) as usize];
        draw(
            BitMapBackend::with_buffer(&mut buffer, (MAP_PX + SERIES_PX, MAP_PX))
                .into_drawing_area(),
            &plot,
        )
        .unwrap();
        let track = columns_of(&buffer, Layer::Track);
        let dmpc = columns_of(&buffer, Layer::Dmpc);
        assert!(!track.is_empty() && !dmpc.is_empty(), "{track:?} {dmpc:?}");
        // Tracking on the left half of the time axis, the DMPC on the right, each
        // about half of it wide.
        assert!(track.last() < dmpc.first(), "{track:?} {dmpc:?}");
        let ratio = track.len() as f64 / dmpc.len() as f64;
        assert!((0.9..1.1).contains(&ratio), "{ratio}");
        assert!(columns_of(&buffer, Layer::Reactive).is_empty());
    }
}
