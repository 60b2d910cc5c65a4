//! `/viz`: the fleet as `visualization_msgs/MarkerArray` for rviz2 and Foxglove
//! (fixed frame `world`, the ENU frame of every hcas message; z = 0).
//!
//! Namespaces (`Marker.ns`), ids per UAV or object:
//! - `uav`: an arrow per UAV along its heading (length V·1 s);
//! - `radius_safe`, `region_inner`, `region_middle`, `region_outer`: circles of
//!   R_s, R_i, R_m, R_o around each UAV;
//! - `obstacle`: a cylinder per static (grey) or dynamic (orange) object, its radius;
//! - `plan`: each UAV's predicted trajectory of the applied command, coloured by
//!   layer (tracking green, path blue, DMPC yellow, reactive red);
//! - `reference`: each UAV's reference path, white, magenta while replanned (sent when
//!   its revision changes and again every [`REFERENCE_REDRAW_S`] of sim time, so that a
//!   viewer that joins a run late draws every path: markers persist until replaced).

use hcas_core::regions::RegionParams;
use hcas_core::{Layer, ObjectKind, ObjectSnapshot, UavState};
use hcas_msgs::geometry_msgs::msg::{Point, Pose, Quaternion, Vector3};
use hcas_msgs::msg;
use hcas_msgs::std_msgs::msg::{ColorRGBA, Header};
use hcas_msgs::visualization_msgs::msg::{Marker, MarkerArray};

fn color(r: f32, g: f32, b: f32, a: f32) -> ColorRGBA {
    ColorRGBA { r, g, b, a }
}

/// The colour of a layer's plan.
pub fn layer_color(layer: Layer) -> ColorRGBA {
    match layer {
        Layer::Track => color(0.2, 0.8, 0.2, 1.0),
        Layer::Path => color(0.2, 0.4, 1.0, 1.0),
        Layer::Dmpc => color(1.0, 0.85, 0.1, 1.0),
        Layer::Reactive => color(1.0, 0.15, 0.15, 1.0),
        Layer::None => color(0.5, 0.5, 0.5, 1.0),
    }
}

fn point(x: f64, y: f64) -> Point {
    Point { x, y, z: 0.0 }
}

fn marker(header: &Header, ns: &str, id: u32, kind: i32) -> Marker {
    Marker {
        header: header.clone(),
        ns: ns.to_string(),
        id: id as i32,
        r#type: kind,
        action: Marker::ADD,
        pose: Pose {
            orientation: Quaternion {
                x: 0.0,
                y: 0.0,
                z: 0.0,
                w: 1.0,
            },
            ..Default::default()
        },
        ..Default::default()
    }
}

fn circle(header: &Header, ns: &str, id: u32, centre: (f64, f64), r: f64, c: ColorRGBA) -> Marker {
    let mut m = marker(header, ns, id, Marker::LINE_STRIP);
    m.scale.x = 0.8;
    m.color = c;
    m.points = (0..=48)
        .map(|j| {
            let a = j as f64 / 48.0 * std::f64::consts::TAU;
            point(centre.0 + r * a.cos(), centre.1 + r * a.sin())
        })
        .collect();
    m
}

/// One UAV as the simulator sees it at step k.
#[derive(Debug, Clone)]
pub struct UavView<'a> {
    pub id: u32,
    pub state: UavState,
    /// The command it applied at k−1 (its plan), if any.
    pub applied: Option<&'a msg::HeadingRateCommand>,
}

/// The markers of step k (`header`: stamp of k, frame `world`).
pub fn fleet_markers(
    header: &Header,
    speed_m_s: f64,
    regions: &RegionParams,
    uavs: &[UavView],
    objects: &[ObjectSnapshot],
) -> MarkerArray {
    let mut markers = Vec::new();
    for u in uavs {
        let (x, y) = (u.state.x, u.state.y);
        let mut a = marker(header, "uav", u.id, Marker::ARROW);
        a.points = vec![
            point(x, y),
            point(
                x + speed_m_s * u.state.heading.cos(),
                y + speed_m_s * u.state.heading.sin(),
            ),
        ];
        a.scale = Vector3 {
            x: 2.0,
            y: 5.0,
            z: 5.0,
        };
        a.color = color(1.0, 1.0, 1.0, 1.0);
        markers.push(a);
        for (ns, r, c) in [
            (
                "radius_safe",
                regions.radius_safe_m,
                color(1.0, 0.1, 0.1, 0.9),
            ),
            (
                "region_inner",
                regions.radius_inner_m,
                color(1.0, 0.5, 0.1, 0.5),
            ),
            (
                "region_middle",
                regions.radius_middle_m,
                color(1.0, 0.9, 0.1, 0.4),
            ),
            (
                "region_outer",
                regions.radius_outer_m,
                color(0.3, 0.6, 1.0, 0.3),
            ),
        ] {
            markers.push(circle(header, ns, u.id, (x, y), r, c));
        }
        if let Some(cmd) = u.applied {
            let mut plan = marker(header, "plan", u.id, Marker::LINE_STRIP);
            plan.scale.x = 1.0;
            plan.color = layer_color(Layer::from_code(cmd.layer).unwrap_or(Layer::None));
            plan.points = std::iter::once(point(x, y))
                .chain(cmd.predicted.iter().map(|s| point(s.x, s.y)))
                .collect();
            markers.push(plan);
        }
    }
    for o in objects {
        let mut m = marker(header, "obstacle", o.id, Marker::CYLINDER);
        m.pose.position = point(o.position.x, o.position.y);
        let d = 2.0 * o.radius_m.max(1.0);
        m.scale = Vector3 {
            x: d,
            y: d,
            z: 10.0,
        };
        m.color = match o.kind {
            ObjectKind::Static => color(0.6, 0.6, 0.6, 0.9),
            _ => color(1.0, 0.55, 0.0, 0.9),
        };
        markers.push(m);
    }
    MarkerArray { markers }
}

/// How often `/viz` sends every reference path again \[s of sim time\].
pub const REFERENCE_REDRAW_S: f64 = 10.0;

/// Whether `/viz` of step `k` (period `period_s`) sends every reference path again
/// (steps 0, ⌈10 s / T⌉, …).
pub fn references_redrawn_at(k: u64, period_s: f64) -> bool {
    let every = (REFERENCE_REDRAW_S / period_s).ceil().max(1.0);
    every.is_finite() && k.is_multiple_of(every as u64)
}

/// The marker of a UAV's reference path.
pub fn reference_marker(header: &Header, path: &msg::ReferencePath) -> Marker {
    let mut m = marker(header, "reference", path.uav_id, Marker::LINE_STRIP);
    m.scale.x = 0.6;
    m.color = if path.replanned {
        color(1.0, 0.2, 1.0, 0.9)
    } else {
        color(0.9, 0.9, 0.9, 0.6)
    };
    m.points = path
        .points
        .iter()
        .chain(path.points.first())
        .map(|p| point(p.x, p.y))
        .collect();
    m
}

#[cfg(test)]
mod tests {
    use super::*;
    use hcas_core::{Layer, LayerCommand};
    use nalgebra::{Point2, Vector2};

    #[test]
    fn reference_paths_are_redrawn_every_ten_seconds_of_sim_time() {
        let at: Vec<u64> = (0..=250)
            .filter(|&k| references_redrawn_at(k, 0.1))
            .collect();
        assert_eq!(at, [0, 100, 200]);
        // A period that does not divide 10 s: every ⌈10 / 3⌉ = 4 steps (12 s).
        assert!(references_redrawn_at(8, 3.0) && !references_redrawn_at(6, 3.0));
        // A period longer than 10 s: every step.
        assert!((0..5).all(|k| references_redrawn_at(k, 20.0)));
    }

    #[test]
    fn one_arrow_four_circles_and_a_plan_per_uav() {
        let regions = RegionParams {
            radius_safe_m: 30.0,
            radius_inner_m: 55.0,
            radius_middle_m: 70.0,
            radius_outer_m: 80.0,
            radius_detect_m: 100.0,
        };
        let cmd = hcas_stack::convert::command_msg(
            1,
            3,
            0.1,
            &LayerCommand {
                layer: Layer::Reactive,
                heading_rate_rad_s: 0.6,
                valid: true,
                predicted: vec![UavState::new(1.9, 0.0, 0.06)],
                controls: vec![0.6],
                solve_time_s: 0.0,
            },
        );
        let uavs = [UavView {
            id: 1,
            state: UavState::new(0.0, 0.0, 0.0),
            applied: Some(&cmd),
        }];
        let building = ObjectSnapshot {
            id: 9,
            kind: ObjectKind::Static,
            position: Point2::new(50.0, 0.0),
            velocity: Vector2::zeros(),
            radius_m: 10.0,
        };
        let a = fleet_markers(&Header::default(), 19.0, &regions, &uavs, &[building]);
        assert_eq!(a.markers.len(), 1 + 4 + 1 + 1);
        let arrow = &a.markers[0];
        assert_eq!((arrow.r#type, arrow.points[1].x), (Marker::ARROW, 19.0));
        let safe = &a.markers[1];
        assert_eq!(safe.ns, "radius_safe");
        assert!(safe
            .points
            .iter()
            .all(|p| ((p.x.powi(2) + p.y.powi(2)).sqrt() - 30.0).abs() < 1e-9));
        let plan = &a.markers[5];
        assert_eq!((plan.ns.as_str(), plan.points.len()), ("plan", 2));
        assert_eq!(plan.color, layer_color(Layer::Reactive));
        let obstacle = a.markers.last().unwrap();
        assert_eq!(
            (obstacle.r#type, obstacle.scale.x),
            (Marker::CYLINDER, 20.0)
        );
    }
}
