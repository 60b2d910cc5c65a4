//! What a node accepts from the graph: every field of an incoming hcas message
//! checked once, at the node's boundary, before any layer sees it. A message that
//! fails is rejected with the first field at fault named ([`ConvertError`]); the
//! layers then never meet a non-finite value, an unknown enum code, a coordinate or
//! rate beyond physical bounds, or an array longer than any run makes.
//!
//! The bounds are physical, not tuning: they reject what no UAV of any scenario
//! publishes, whatever its parameters.

use hcas_msgs::msg;

use crate::convert::{self, ConvertError};

/// Largest |x|, |y| of a position \[m\]: 10,000 km, beyond any scenario.
pub const MAX_ABS_COORDINATE_M: f64 = 1.0e7;
/// Largest speed of a UAV or an object \[m/s\].
pub const MAX_SPEED_M_S: f64 = 1.0e3;
/// Largest |heading rate| of a command or a state \[rad/s\] (a fixed-wing UAV turns
/// at well under 1 rad/s).
pub const MAX_ABS_HEADING_RATE_RAD_S: f64 = 100.0;
/// Largest |heading| \[rad\] (headings are not wrapped on the wire, but never grow
/// past a few turns).
pub const MAX_ABS_HEADING_RAD: f64 = 1.0e6;
/// Most elements of an array field (objects, predicted states, path points).
pub const MAX_ELEMENTS: usize = 100_000;
/// Largest time or distance of a conflict, a period or a solve time \[s\] or \[m\].
pub const MAX_ABS_SCALAR: f64 = 1.0e9;

struct Check {
    message: &'static str,
}

impl Check {
    fn fail(&self, field: impl Into<String>, problem: impl Into<String>) -> ConvertError {
        ConvertError {
            message: self.message,
            field: field.into(),
            problem: problem.into(),
        }
    }

    fn within(&self, field: &str, v: f64, max: f64) -> Result<(), ConvertError> {
        if !v.is_finite() {
            return Err(self.fail(field, format!("{v} is not finite")));
        }
        if v.abs() > max {
            return Err(self.fail(field, format!("|{v}| exceeds {max:e}")));
        }
        Ok(())
    }

    /// Not NaN, ≥ 0 and at most `max`, or +∞ (a time that never comes).
    fn non_negative_or_never(&self, field: &str, v: f64, max: f64) -> Result<(), ConvertError> {
        if v == f64::INFINITY {
            return Ok(());
        }
        if v.is_nan() || !(0.0..=max).contains(&v) {
            return Err(self.fail(field, format!("{v} is not in [0, {max:e}] or +inf")));
        }
        Ok(())
    }

    /// Not NaN: a signed value within ±`max`, or ±∞ (a clearance, negative when two
    /// discs overlap, or a minimum that never comes).
    fn signed_or_unbounded(&self, field: &str, v: f64, max: f64) -> Result<(), ConvertError> {
        if v.is_infinite() || (v.is_finite() && v.abs() <= max) {
            return Ok(());
        }
        Err(self.fail(field, format!("{v} is not in [-{max:e}, {max:e}] or ±inf")))
    }

    fn len(&self, field: &str, n: usize) -> Result<(), ConvertError> {
        if n > MAX_ELEMENTS {
            return Err(self.fail(field, format!("{n} elements, more than {MAX_ELEMENTS}")));
        }
        Ok(())
    }

    fn state2d(&self, field: &str, s: &msg::State2D) -> Result<(), ConvertError> {
        self.within(&format!("{field}.x"), s.x, MAX_ABS_COORDINATE_M)?;
        self.within(&format!("{field}.y"), s.y, MAX_ABS_COORDINATE_M)?;
        self.within(&format!("{field}.heading"), s.heading, MAX_ABS_HEADING_RAD)
    }

    fn states(&self, field: &str, s: &[msg::State2D]) -> Result<(), ConvertError> {
        self.len(field, s.len())?;
        s.iter()
            .enumerate()
            .try_for_each(|(i, p)| self.state2d(&format!("{field}[{i}]"), p))
    }

    fn rates(&self, field: &str, r: &[f64]) -> Result<(), ConvertError> {
        self.len(field, r.len())?;
        r.iter().enumerate().try_for_each(|(i, &u)| {
            self.within(&format!("{field}[{i}]"), u, MAX_ABS_HEADING_RATE_RAD_S)
        })
    }
}

/// `hcas_msgs/msg/UavState`.
pub fn uav_state(m: &msg::UavState) -> Result<(), ConvertError> {
    let c = Check {
        message: "hcas_msgs/msg/UavState",
    };
    c.state2d("pose", &m.pose)?;
    c.within("speed", m.speed, MAX_SPEED_M_S)?;
    if m.speed < 0.0 {
        return Err(c.fail("speed", format!("{} < 0", m.speed)));
    }
    c.within("heading_rate", m.heading_rate, MAX_ABS_HEADING_RATE_RAD_S)
}

/// `hcas_msgs/msg/ObstacleArray`.
pub fn obstacle_array(m: &msg::ObstacleArray) -> Result<(), ConvertError> {
    let c = Check {
        message: "hcas_msgs/msg/Obstacle",
    };
    c.len("obstacles", m.obstacles.len())?;
    for (i, o) in m.obstacles.iter().enumerate() {
        convert::obstacle(o).map_err(|e| ConvertError {
            field: format!("obstacles[{i}].{}", e.field),
            ..e
        })?;
        c.within(&format!("obstacles[{i}].x"), o.x, MAX_ABS_COORDINATE_M)?;
        c.within(&format!("obstacles[{i}].y"), o.y, MAX_ABS_COORDINATE_M)?;
        c.within(&format!("obstacles[{i}].vx"), o.vx, MAX_SPEED_M_S)?;
        c.within(&format!("obstacles[{i}].vy"), o.vy, MAX_SPEED_M_S)?;
        c.within(
            &format!("obstacles[{i}].radius"),
            o.radius,
            MAX_ABS_COORDINATE_M,
        )?;
    }
    Ok(())
}

/// `hcas_msgs/msg/HeadingRateCommand`. Of an invalid command (`valid = false`) only
/// the layer and the array lengths are read: its rate and plan are not used.
pub fn command(m: &msg::HeadingRateCommand) -> Result<(), ConvertError> {
    let c = Check {
        message: "hcas_msgs/msg/HeadingRateCommand",
    };
    convert::command(m)?;
    c.len("predicted", m.predicted.len())?;
    c.len("controls", m.controls.len())?;
    if !m.valid {
        return Ok(());
    }
    c.within("heading_rate", m.heading_rate, MAX_ABS_HEADING_RATE_RAD_S)?;
    c.states("predicted", &m.predicted)?;
    c.rates("controls", &m.controls)?;
    c.non_negative_or_never("solve_time", m.solve_time, MAX_ABS_SCALAR)
}

/// `hcas_msgs/msg/ConflictStatus`.
pub fn conflict_status(m: &msg::ConflictStatus) -> Result<(), ConvertError> {
    let c = Check {
        message: "hcas_msgs/msg/Conflict",
    };
    c.len("conflicts", m.conflicts.len())?;
    convert::conflict_status(m)?;
    for (i, x) in m.conflicts.iter().enumerate() {
        for (name, v) in [
            ("distance", x.distance),
            ("predicted_min_distance", x.predicted_min_distance),
            ("time_to_min", x.time_to_min),
        ] {
            c.signed_or_unbounded(&format!("conflicts[{i}].{name}"), v, MAX_ABS_SCALAR)?;
        }
    }
    Ok(())
}

/// `hcas_msgs/msg/ReferencePath`: the points and spacing (the path itself is built,
/// and its shape checked, where it is used).
pub fn reference_path(m: &msg::ReferencePath) -> Result<(), ConvertError> {
    let c = Check {
        message: "hcas_msgs/msg/ReferencePath",
    };
    c.states("points", &m.points)?;
    c.within("spacing", m.spacing, MAX_ABS_COORDINATE_M)?;
    if m.spacing <= 0.0 {
        return Err(c.fail("spacing", format!("{} ≤ 0", m.spacing)));
    }
    Ok(())
}

/// `hcas_msgs/msg/Intent`.
pub fn intent(m: &msg::Intent) -> Result<(), ConvertError> {
    let c = Check {
        message: "hcas_msgs/msg/Intent",
    };
    c.len("predicted", m.predicted.len())?;
    c.len("controls", m.controls.len())?;
    convert::intent(m)?;
    uav_state(&m.state)?;
    c.within("dt", m.dt, MAX_ABS_SCALAR)?;
    if m.dt <= 0.0 {
        return Err(c.fail("dt", format!("{} ≤ 0", m.dt)));
    }
    c.states("predicted", &m.predicted)?;
    c.rates("controls", &m.controls)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(e: ConvertError) -> String {
        format!("{}.{}", e.message, e.field)
    }

    #[test]
    fn what_the_nodes_publish_passes() {
        let s = msg::UavState {
            speed: 25.0,
            heading_rate: 0.2,
            ..Default::default()
        };
        uav_state(&s).unwrap();
        command(&msg::HeadingRateCommand::default()).unwrap();
        conflict_status(&msg::ConflictStatus::default()).unwrap();
        obstacle_array(&msg::ObstacleArray::default()).unwrap();
        intent(&msg::Intent {
            dt: 0.1,
            state: s,
            ..Default::default()
        })
        .unwrap();
    }

    #[test]
    fn non_finite_out_of_range_and_unknown_values_are_named() {
        let mut s = msg::UavState::default();
        s.pose.x = f64::NAN;
        assert_eq!(
            field_of(uav_state(&s).unwrap_err()),
            "hcas_msgs/msg/UavState.pose.x"
        );
        s.pose.x = 1e300;
        assert_eq!(
            field_of(uav_state(&s).unwrap_err()),
            "hcas_msgs/msg/UavState.pose.x"
        );
        s.pose.x = 0.0;
        s.speed = -1.0;
        assert_eq!(
            field_of(uav_state(&s).unwrap_err()),
            "hcas_msgs/msg/UavState.speed"
        );

        let nan = msg::HeadingRateCommand {
            heading_rate: f64::NAN,
            valid: true,
            ..Default::default()
        };
        assert!(command(&nan).unwrap_err().field.contains("heading_rate"));
        let valid_but_huge = msg::HeadingRateCommand {
            heading_rate: 1e9,
            valid: true,
            ..Default::default()
        };
        assert_eq!(command(&valid_but_huge).unwrap_err().field, "heading_rate");
        // An invalid command's rate is not read (a layer may leave it at anything).
        command(&msg::HeadingRateCommand {
            heading_rate: f64::NAN,
            ..Default::default()
        })
        .unwrap();
        let layer = msg::HeadingRateCommand {
            layer: 9,
            ..Default::default()
        };
        assert_eq!(command(&layer).unwrap_err().field, "layer");

        let mut i = msg::Intent {
            dt: 0.1,
            ..Default::default()
        };
        i.predicted.push(msg::State2D {
            x: f64::INFINITY,
            ..Default::default()
        });
        assert_eq!(intent(&i).unwrap_err().message, "hcas_msgs/msg/Intent");

        let r = msg::ReferencePath {
            spacing: 0.0,
            ..Default::default()
        };
        assert_eq!(reference_path(&r).unwrap_err().field, "spacing");

        let mut c = msg::ConflictStatus::default();
        c.conflicts.push(msg::Conflict {
            kind: 0,
            region: 1,
            distance: f64::NAN,
            ..Default::default()
        });
        assert_eq!(
            conflict_status(&c).unwrap_err().field,
            "conflicts[0].distance"
        );
        c.conflicts[0].distance = 10.0;
        c.conflicts[0].time_to_min = f64::INFINITY;
        // A clearance is negative when the discs overlap (what the detector publishes).
        c.conflicts[0].predicted_min_distance = -9.16;
        conflict_status(&c).unwrap();
        c.conflicts[0].predicted_min_distance = f64::NAN;
        assert_eq!(
            conflict_status(&c).unwrap_err().field,
            "conflicts[0].predicted_min_distance"
        );
    }
}
