//! Conversions between the layers' types (`hcas_core`, the layer crates) and the
//! messages of `hcas_msgs` (`msgs/msg/*.msg`), in one place for the DDS nodes, the
//! recorder and the replay tools. Every conversion is lossless for what the layers
//! read, so a lockstep DDS run computes bit for bit what the in-process run does.
//!
//! Message → layer conversions validate what the layers cannot take (unknown codes,
//! NaN positions, paths too short) and say which topic field was wrong.

use hcas_core::conflict::{Conflict, ConflictStatus};
use hcas_core::intent::Intent;
use hcas_core::path::ClosedPath;
use hcas_core::regions::Region;
use hcas_core::{Layer, LayerCommand, ObjectKind, ObjectSnapshot, UavState};
use hcas_msgs::builtin_interfaces::msg::Time;
use hcas_msgs::msg;
use hcas_msgs::std_msgs::msg::Header;
use nalgebra::{Point2, Vector2};

/// `frame_id` of every message in the fleet's local ENU frame.
pub const FRAME_ID: &str = "world";

/// A message field the layers cannot use.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message}.{field}: {problem}")]
pub struct ConvertError {
    /// The message type, e.g. `hcas_msgs/msg/Obstacle`.
    pub message: &'static str,
    pub field: String,
    pub problem: String,
}

fn bad(
    message: &'static str,
    field: impl Into<String>,
    problem: impl Into<String>,
) -> ConvertError {
    ConvertError {
        message,
        field: field.into(),
        problem: problem.into(),
    }
}

/// Sim time of step k: k·T, rounded to the nanosecond.
pub fn step_time(step: u64, period_s: f64) -> Time {
    let nanos = (step as f64 * period_s * 1e9).round() as i128;
    Time {
        sec: (nanos.div_euclid(1_000_000_000)) as i32,
        nanosec: nanos.rem_euclid(1_000_000_000) as u32,
    }
}

/// The header of a message of step k.
pub fn header(step: u64, period_s: f64) -> Header {
    Header {
        stamp: step_time(step, period_s),
        frame_id: FRAME_ID.to_string(),
    }
}

pub fn state2d(s: &UavState) -> msg::State2D {
    msg::State2D {
        x: s.x,
        y: s.y,
        heading: s.heading,
    }
}

/// The pose of a `State2D`, as is (no wrapping: the sender's value, bit for bit).
pub fn uav_state(m: &msg::State2D) -> UavState {
    UavState {
        x: m.x,
        y: m.y,
        heading: m.heading,
    }
}

/// `UavState` message of UAV `id` at step k.
pub fn uav_state_msg(
    id: u32,
    step: u64,
    period_s: f64,
    state: &UavState,
    speed_m_s: f64,
    heading_rate_rad_s: f64,
) -> msg::UavState {
    msg::UavState {
        header: header(step, period_s),
        uav_id: id,
        step,
        pose: state2d(state),
        speed: speed_m_s,
        heading_rate: heading_rate_rad_s,
    }
}

pub fn obstacle_msg(o: &ObjectSnapshot) -> msg::Obstacle {
    msg::Obstacle {
        id: o.id,
        kind: o.kind.code(),
        cooperative: o.cooperative(),
        x: o.position.x,
        y: o.position.y,
        vx: o.velocity.x,
        vy: o.velocity.y,
        radius: o.radius_m,
    }
}

pub fn obstacle(m: &msg::Obstacle) -> Result<ObjectSnapshot, ConvertError> {
    const M: &str = "hcas_msgs/msg/Obstacle";
    let kind = ObjectKind::from_code(m.kind).ok_or_else(|| {
        bad(
            M,
            "kind",
            format!("{} is not STATIC, DYNAMIC or UAV", m.kind),
        )
    })?;
    for (field, v) in [
        ("x", m.x),
        ("y", m.y),
        ("vx", m.vx),
        ("vy", m.vy),
        ("radius", m.radius),
    ] {
        if !v.is_finite() {
            return Err(bad(
                M,
                field,
                format!("{v} is not finite (object {})", m.id),
            ));
        }
    }
    if m.radius < 0.0 {
        return Err(bad(
            M,
            "radius",
            format!("{} < 0 (object {})", m.radius, m.id),
        ));
    }
    Ok(ObjectSnapshot {
        id: m.id,
        kind,
        position: Point2::new(m.x, m.y),
        velocity: Vector2::new(m.vx, m.vy),
        radius_m: m.radius,
    })
}

/// `ObstacleArray` of step k (`uav_id` 0 for `/world/truth`).
pub fn obstacle_array_msg(
    uav_id: u32,
    step: u64,
    period_s: f64,
    objects: &[ObjectSnapshot],
) -> msg::ObstacleArray {
    msg::ObstacleArray {
        header: header(step, period_s),
        uav_id,
        step,
        obstacles: objects.iter().map(obstacle_msg).collect(),
    }
}

pub fn obstacles(m: &msg::ObstacleArray) -> Result<Vec<ObjectSnapshot>, ConvertError> {
    m.obstacles.iter().map(obstacle).collect()
}

/// `ReferencePath` of step k.
pub fn reference_path_msg(
    uav_id: u32,
    step: u64,
    period_s: f64,
    revision: u32,
    replanned: bool,
    path: &ClosedPath,
) -> msg::ReferencePath {
    let n = path.points().len();
    msg::ReferencePath {
        header: header(step, period_s),
        uav_id,
        step,
        revision,
        replanned,
        points: (0..n)
            .map(|i| {
                let p = path.points()[i];
                msg::State2D {
                    x: p.x,
                    y: p.y,
                    heading: path.heading_at(i as f64 * path.spacing_m()),
                }
            })
            .collect(),
        spacing: path.spacing_m(),
    }
}

/// `ReferenceRevision` of step k: `revision` of the UAV's reference path is in force.
pub fn reference_revision_msg(
    uav_id: u32,
    step: u64,
    period_s: f64,
    revision: u32,
) -> msg::ReferenceRevision {
    msg::ReferenceRevision {
        header: header(step, period_s),
        uav_id,
        step,
        revision,
    }
}

pub fn reference_path(m: &msg::ReferencePath) -> Result<ClosedPath, ConvertError> {
    ClosedPath::from_uniform_samples(
        m.points.iter().map(|p| Point2::new(p.x, p.y)).collect(),
        m.spacing,
    )
    .map_err(|e| bad("hcas_msgs/msg/ReferencePath", "points", e.to_string()))
}

/// `HeadingRateCommand` of UAV `uav_id` for step k.
pub fn command_msg(
    uav_id: u32,
    step: u64,
    period_s: f64,
    c: &LayerCommand,
) -> msg::HeadingRateCommand {
    msg::HeadingRateCommand {
        header: header(step, period_s),
        uav_id,
        step,
        layer: c.layer.code(),
        heading_rate: c.heading_rate_rad_s,
        valid: c.valid,
        predicted: c.predicted.iter().map(state2d).collect(),
        controls: c.controls.clone(),
        solve_time: c.solve_time_s,
    }
}

pub fn command(m: &msg::HeadingRateCommand) -> Result<LayerCommand, ConvertError> {
    const M: &str = "hcas_msgs/msg/HeadingRateCommand";
    let layer = Layer::from_code(m.layer).ok_or_else(|| {
        bad(
            M,
            "layer",
            format!("{} is not TRACK, PATH, DMPC, REACTIVE or NONE", m.layer),
        )
    })?;
    if m.valid && !m.heading_rate.is_finite() {
        return Err(bad(
            M,
            "heading_rate",
            format!("{} is not finite", m.heading_rate),
        ));
    }
    Ok(LayerCommand {
        layer,
        heading_rate_rad_s: m.heading_rate,
        valid: m.valid,
        predicted: m.predicted.iter().map(uav_state).collect(),
        controls: m.controls.clone(),
        solve_time_s: m.solve_time,
    })
}

pub fn conflict_msg(c: &Conflict) -> msg::Conflict {
    msg::Conflict {
        object_id: c.object_id,
        kind: c.kind.code(),
        // Conflicts exist only inside Ω_c (collision included).
        region: c.region.conflict_code().unwrap_or(0),
        distance: c.distance_m,
        predicted_min_distance: c.predicted_min_distance_m,
        time_to_min: c.time_to_min_s,
        blocks_path: c.blocks_path,
    }
}

pub fn conflict_status_msg(
    uav_id: u32,
    step: u64,
    period_s: f64,
    s: &ConflictStatus,
) -> msg::ConflictStatus {
    msg::ConflictStatus {
        header: header(step, period_s),
        uav_id,
        step,
        outer: s.outer,
        middle: s.middle,
        inner: s.inner,
        conflicts: s.conflicts.iter().map(conflict_msg).collect(),
    }
}

pub fn conflict_status(m: &msg::ConflictStatus) -> Result<ConflictStatus, ConvertError> {
    const M: &str = "hcas_msgs/msg/Conflict";
    let conflicts = m
        .conflicts
        .iter()
        .enumerate()
        .map(|(i, c)| {
            Ok(Conflict {
                object_id: c.object_id,
                kind: ObjectKind::from_code(c.kind).ok_or_else(|| {
                    bad(
                        M,
                        format!("conflicts[{i}].kind"),
                        format!("{} is not an Obstacle kind", c.kind),
                    )
                })?,
                region: Region::from_conflict_code(c.region).ok_or_else(|| {
                    bad(
                        M,
                        format!("conflicts[{i}].region"),
                        format!("{} is not OUTER, MIDDLE, INNER or COLLISION", c.region),
                    )
                })?,
                distance_m: c.distance,
                predicted_min_distance_m: c.predicted_min_distance,
                time_to_min_s: c.time_to_min,
                blocks_path: c.blocks_path,
            })
        })
        .collect::<Result<Vec<_>, ConvertError>>()?;
    Ok(ConflictStatus {
        outer: m.outer,
        middle: m.middle,
        inner: m.inner,
        conflicts,
    })
}

/// `/fleet/intent` message; `heading_rate` of its state is the command applied at k.
pub fn intent_msg(i: &Intent, heading_rate_rad_s: f64) -> msg::Intent {
    msg::Intent {
        header: header(i.step, i.dt_s),
        uav_id: i.uav_id,
        step: i.step,
        layer: i.layer.code(),
        dt: i.dt_s,
        state: uav_state_msg(
            i.uav_id,
            i.step,
            i.dt_s,
            &i.state,
            i.speed_m_s,
            heading_rate_rad_s,
        ),
        predicted: i.predicted.iter().map(state2d).collect(),
        controls: i.controls.clone(),
    }
}

pub fn intent(m: &msg::Intent) -> Result<Intent, ConvertError> {
    const M: &str = "hcas_msgs/msg/Intent";
    let layer = Layer::from_code(m.layer).ok_or_else(|| {
        bad(
            M,
            "layer",
            format!("{} is not a HeadingRateCommand layer", m.layer),
        )
    })?;
    let i = Intent {
        uav_id: m.uav_id,
        step: m.step,
        layer,
        dt_s: m.dt,
        speed_m_s: m.state.speed,
        state: uav_state(&m.state.pose),
        predicted: m.predicted.iter().map(uav_state).collect(),
        controls: m.controls.clone(),
    };
    if !i.is_finite() {
        return Err(bad(
            M,
            "state/predicted/controls",
            format!("UAV {} step {}: a value is not finite", m.uav_id, m.step),
        ));
    }
    Ok(i)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path() -> ClosedPath {
        ClosedPath::rounded_polygon(
            &[
                Point2::new(0.0, 0.0),
                Point2::new(400.0, 0.0),
                Point2::new(200.0, 300.0),
            ],
            40.0,
            1.9,
        )
        .unwrap()
    }

    #[test]
    fn step_time_is_k_times_t() {
        assert_eq!(step_time(0, 0.1), Time { sec: 0, nanosec: 0 });
        assert_eq!(
            step_time(15, 0.1),
            Time {
                sec: 1,
                nanosec: 500_000_000
            }
        );
        assert_eq!(
            step_time(4999, 0.1),
            Time {
                sec: 499,
                nanosec: 900_000_000
            }
        );
    }

    #[test]
    fn reference_path_round_trips_exactly() {
        let p = path();
        let m = reference_path_msg(3, 12, 0.1, 2, true, &p);
        assert_eq!(m.points.len(), p.points().len());
        let back = reference_path(&m).unwrap();
        assert_eq!(back.points(), p.points());
        assert_eq!(back.spacing_m().to_bits(), p.spacing_m().to_bits());
        assert_eq!(back.length_m().to_bits(), p.length_m().to_bits());
        let q = Point2::new(150.0, 40.0);
        assert_eq!(back.project(&q), p.project(&q));
    }

    #[test]
    fn commands_conflicts_and_intents_round_trip() {
        let c = LayerCommand {
            layer: Layer::Dmpc,
            heading_rate_rad_s: -0.31,
            valid: true,
            predicted: vec![UavState::new(1.0, 2.0, 0.3), UavState::new(2.0, 2.5, 0.35)],
            controls: vec![-0.31, 0.2],
            solve_time_s: 0.004,
        };
        assert_eq!(command(&command_msg(1, 5, 0.1, &c)).unwrap(), c);
        let s = ConflictStatus {
            outer: false,
            middle: true,
            inner: true,
            conflicts: vec![
                Conflict {
                    object_id: 7,
                    kind: ObjectKind::Static,
                    region: Region::Collision,
                    distance_m: 29.0,
                    predicted_min_distance_m: 20.0,
                    time_to_min_s: 0.5,
                    blocks_path: true,
                },
                Conflict {
                    object_id: 2,
                    kind: ObjectKind::Uav,
                    region: Region::Middle,
                    distance_m: 65.0,
                    predicted_min_distance_m: 31.0,
                    time_to_min_s: 1.5,
                    blocks_path: false,
                },
            ],
        };
        assert_eq!(
            conflict_status(&conflict_status_msg(1, 5, 0.1, &s)).unwrap(),
            s
        );
        let i = Intent {
            uav_id: 4,
            step: 9,
            layer: Layer::Reactive,
            dt_s: 0.1,
            speed_m_s: 19.0,
            state: UavState::new(-3.0, 8.0, 2.0),
            predicted: c.predicted.clone(),
            controls: c.controls.clone(),
        };
        let m = intent_msg(&i, 0.6);
        assert_eq!(m.state.heading_rate, 0.6);
        assert_eq!(intent(&m).unwrap(), i);
        let o = ObjectSnapshot {
            id: 11,
            kind: ObjectKind::Dynamic,
            position: Point2::new(5.0, -6.0),
            velocity: Vector2::new(8.0, 1.0),
            radius_m: 2.0,
        };
        let a = obstacle_array_msg(2, 9, 0.1, &[o]);
        assert!(!a.obstacles[0].cooperative);
        assert_eq!(obstacles(&a).unwrap(), vec![o]);
    }

    #[test]
    fn bad_fields_are_named() {
        let mut o = obstacle_msg(&ObjectSnapshot {
            id: 1,
            kind: ObjectKind::Static,
            position: Point2::new(0.0, 0.0),
            velocity: Vector2::zeros(),
            radius_m: 5.0,
        });
        o.kind = 9;
        assert_eq!(
            obstacle(&o).unwrap_err().to_string(),
            "hcas_msgs/msg/Obstacle.kind: 9 is not STATIC, DYNAMIC or UAV"
        );
        o.kind = 0;
        o.y = f64::NAN;
        assert!(obstacle(&o).unwrap_err().to_string().contains("Obstacle.y"));
        let mut m = reference_path_msg(1, 0, 0.1, 0, false, &path());
        m.points.truncate(2);
        assert!(reference_path(&m)
            .unwrap_err()
            .to_string()
            .contains("ReferencePath.points"));
        let mut c = command_msg(1, 0, 0.1, &LayerCommand::idle(Layer::Track));
        c.layer = 7;
        assert!(command(&c)
            .unwrap_err()
            .to_string()
            .contains("HeadingRateCommand.layer"));
    }
}
