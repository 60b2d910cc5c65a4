//! Scenario files (`params/scenarios/*.yaml`): the fleet and its closed reference
//! paths, the static and dynamic obstacles, the sensing mode, the run length and
//! the seed. Every quantity carries its unit in its key. Example:
//!
//! ```yaml
//! name: paper
//! seed: 1                      # test t of an experiment uses seed + t
//! steps: 5000                  # control cycles of period T
//! sensing: deterministic       # or probabilistic
//! arena_m: {x_min: -600, x_max: 600, y_min: -600, y_max: 600}
//! placement: {min_separation_m: 120, max_attempts: 10000}
//! uavs:
//!   - id: 1
//!     path: {rounded_polygon: {vertices_m: [[0, 0], [500, 0], [250, 430]], corner_radius_m: 60}}
//! static_obstacles:
//!   - {id: 101, center_m: [250, 0], radius_m: 15}
//! dynamic_obstacles:
//!   - {id: 201, radius_m: 5, motion: {constant_velocity: {position_m: [0, 300], velocity_m_s: [8, 0]}}}
//!   - {id: 202, radius_m: 2, motion: {random_walk: {position_m: [100, 100], speed_m_s: 6,
//!        heading_rad: 0.5, heading_noise_rad_per_sqrt_s: 0.4}}}
//! ```
//!
//! A UAV may have a staged start, `start_arc_m: 234.25` beside its `path`: that far
//! along the path (arc length from its first sample, in the direction of flight),
//! heading along it, instead of a drawn one (`params/scenarios/encounters/` stages
//! its encounters so).
//!
//! Dynamic obstacles reflect off the arena's border (the velocity component
//! normal to the wall flips), so they keep crossing the paths for the whole run.
//! Ids are unique across UAVs and obstacles.
//!
//! Bounds, each a named error beyond it: `steps` in [1, [`MAX_STEPS`]]; 1 to
//! [`MAX_UAVS`] UAVs; at most [`MAX_OBSTACLES`] static and as many dynamic obstacles;
//! every coordinate, radius and separation within [`MAX_ABS_COORDINATE_M`] (10,000 km);
//! obstacle speeds up to [`MAX_OBSTACLE_SPEED_M_S`]; heading noise up to
//! [`MAX_HEADING_NOISE_RAD_PER_SQRT_S`]; a path of at most
//! [`crate::path::MAX_SAMPLES`] samples.

use std::collections::BTreeSet;
use std::path::Path;

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

use crate::kinematics::VehicleParams;
use crate::path::{ClosedPath, MAX_ABS_COORDINATE_M};

/// An error in a scenario file, naming the file and the key.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {key}: {message}")]
pub struct ScenarioError {
    pub file: String,
    /// Path of the offending key, e.g. `uavs[2].path.rounded_polygon.corner_radius_m`.
    pub key: String,
    pub message: String,
}

/// How the world's objects are sensed (the paper's two conditions).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensingMode {
    /// Every object within R_d is seen every cycle.
    Deterministic,
    /// Seen each cycle with a probability that depends on the region.
    Probabilistic,
}

impl SensingMode {
    pub const NAMES: [&'static str; 2] = ["deterministic", "probabilistic"];

    pub fn name(self) -> &'static str {
        match self {
            SensingMode::Deterministic => "deterministic",
            SensingMode::Probabilistic => "probabilistic",
        }
    }
}

impl std::str::FromStr for SensingMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "deterministic" => Ok(SensingMode::Deterministic),
            "probabilistic" => Ok(SensingMode::Probabilistic),
            _ => Err(format!(
                "unknown sensing mode '{s}'; expected one of {}",
                Self::NAMES.join(", ")
            )),
        }
    }
}

/// Rectangle \[m\] that bounds the dynamic obstacles.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Arena {
    pub x_min: f64,
    pub x_max: f64,
    pub y_min: f64,
    pub y_max: f64,
}

impl Arena {
    /// Whether `p` ([x, y] m) is inside the arena or on its border.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        (self.x_min..=self.x_max).contains(&p[0]) && (self.y_min..=self.y_max).contains(&p[1])
    }
}

/// How initial positions are drawn: uniformly in arc length on each UAV's path,
/// rejecting draws closer than `min_separation_m` to a UAV already placed or to any
/// obstacle's surface (at t = 0).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Placement {
    pub min_separation_m: f64,
    pub max_attempts: u32,
}

/// A closed reference path as written in a file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum PathSpec {
    /// A polygon whose corners are circular arcs of `corner_radius_m`.
    RoundedPolygon {
        vertices_m: Vec<[f64; 2]>,
        corner_radius_m: f64,
    },
    /// A closed polyline through the points (for paths drawn elsewhere).
    Polygon { vertices_m: Vec<[f64; 2]> },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UavSpec {
    pub id: u32,
    #[serde(with = "serde_yaml_ng::with::singleton_map")]
    pub path: PathSpec,
    /// A staged start: the UAV starts this far along its path \[m\] (arc length from
    /// the path's first sample, in its direction of flight; in [0, the path's length)),
    /// heading along it. Without it the start is drawn (`placement`); a staged start
    /// is not held to `placement.min_separation_m`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start_arc_m: Option<f64>,
}

/// A static non-cooperative obstacle (a new building): a circle.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StaticObstacleSpec {
    pub id: u32,
    pub center_m: [f64; 2],
    pub radius_m: f64,
}

/// How a dynamic non-cooperative obstacle moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Motion {
    /// Constant velocity (an intruder, a balloon in steady wind).
    ConstantVelocity {
        position_m: [f64; 2],
        velocity_m_s: [f64; 2],
    },
    /// Constant speed, heading a random walk: each step the heading changes by
    /// N(0, σ²·T) with σ = `heading_noise_rad_per_sqrt_s` (a bird).
    RandomWalk {
        position_m: [f64; 2],
        speed_m_s: f64,
        heading_rad: f64,
        heading_noise_rad_per_sqrt_s: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicObstacleSpec {
    pub id: u32,
    pub radius_m: f64,
    #[serde(with = "serde_yaml_ng::with::singleton_map")]
    pub motion: Motion,
}

/// A scenario file as written.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    pub name: String,
    pub seed: u64,
    pub steps: u64,
    pub sensing: SensingMode,
    pub arena_m: Arena,
    pub placement: Placement,
    pub uavs: Vec<UavSpec>,
    #[serde(default)]
    pub static_obstacles: Vec<StaticObstacleSpec>,
    #[serde(default)]
    pub dynamic_obstacles: Vec<DynamicObstacleSpec>,
}

/// A validated scenario with its paths built.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Where it was loaded from, for messages.
    pub origin: String,
    pub spec: ScenarioFile,
    /// One closed path per UAV, in `spec.uavs` order, sampled at V·T.
    pub paths: Vec<ClosedPath>,
}

impl Scenario {
    /// Loads, validates and builds a scenario; paths are sampled at V·T of `vehicle`.
    pub fn load(path: &Path, vehicle: &VehicleParams) -> Result<Self, ScenarioError> {
        Self::build(
            ScenarioFile::load(path)?,
            &path.display().to_string(),
            vehicle,
        )
    }

    /// Parses, validates and builds a scenario from text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str, vehicle: &VehicleParams) -> Result<Self, ScenarioError> {
        Self::build(ScenarioFile::parse(text, origin)?, origin, vehicle)
    }

    /// Builds the paths of a parsed scenario, sampled at V·T of `vehicle`.
    pub fn build(
        spec: ScenarioFile,
        origin: &str,
        vehicle: &VehicleParams,
    ) -> Result<Self, ScenarioError> {
        let spacing = vehicle.step_length_m();
        let paths = spec
            .uavs
            .iter()
            .enumerate()
            .map(|(i, u)| {
                let error = |key: &str, message: String| ScenarioError {
                    file: origin.to_string(),
                    key: format!("uavs[{i}].{key}"),
                    message,
                };
                let path = build_path(&u.path, spacing).map_err(|m| error("path", m))?;
                match u.start_arc_m {
                    Some(s) if !(s.is_finite() && (0.0..path.length_m()).contains(&s)) => {
                        Err(error(
                            "start_arc_m",
                            format!(
                                "expected an arc length in [0, {:.1}) m, the path's length; got {s}",
                                path.length_m()
                            ),
                        ))
                    }
                    _ => Ok(path),
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            origin: origin.to_string(),
            spec,
            paths,
        })
    }

    /// UAV ids in file order.
    pub fn uav_ids(&self) -> Vec<u32> {
        self.spec.uav_ids()
    }
}

impl ScenarioFile {
    /// Reads and validates a scenario file (paths not built yet).
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError {
            file: origin.clone(),
            key: "(file)".into(),
            message: format!("cannot read: {e}"),
        })?;
        Self::parse(&text, &origin)
    }

    /// Parses and validates scenario text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let err = |key: String, message: String| ScenarioError {
            file: origin.to_string(),
            key,
            message,
        };
        let de = serde_yaml_ng::Deserializer::from_str(text);
        let spec: ScenarioFile = serde_path_to_error::deserialize(de).map_err(|e| {
            let key = e.path().to_string();
            let message = e.into_inner().to_string();
            // serde_yaml_ng prefixes nested errors with the same path; say it once.
            let message = message
                .strip_prefix(&format!("{key}: "))
                .map(str::to_string)
                .unwrap_or(message);
            err(
                if key == "." {
                    "(top level)".into()
                } else {
                    key
                },
                message,
            )
        })?;
        validate(&spec).map_err(|(k, m)| err(k, m))?;
        Ok(spec)
    }

    pub fn uav_ids(&self) -> Vec<u32> {
        self.uavs.iter().map(|u| u.id).collect()
    }
}

fn points(v: &[[f64; 2]]) -> Vec<Point2<f64>> {
    v.iter().map(|p| Point2::new(p[0], p[1])).collect()
}

fn build_path(spec: &PathSpec, spacing_m: f64) -> Result<ClosedPath, String> {
    match spec {
        PathSpec::RoundedPolygon {
            vertices_m,
            corner_radius_m,
        } => ClosedPath::rounded_polygon(&points(vertices_m), *corner_radius_m, spacing_m),
        PathSpec::Polygon { vertices_m } => {
            ClosedPath::from_polygon(&points(vertices_m), spacing_m)
        }
    }
    .map_err(|e| e.to_string())
}

type Invalid = (String, String);

fn finite(key: &str, values: &[f64]) -> Result<(), Invalid> {
    if values.iter().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err((key.into(), "expected finite numbers".into()))
    }
}

/// Finite coordinates within [`MAX_ABS_COORDINATE_M`] of the origin.
fn coordinates(key: &str, values: &[f64]) -> Result<(), Invalid> {
    finite(key, values)?;
    match values.iter().find(|v| v.abs() > MAX_ABS_COORDINATE_M) {
        None => Ok(()),
        Some(v) => Err((
            key.into(),
            format!("expected coordinates within ±{MAX_ABS_COORDINATE_M:e} m, found {v}"),
        )),
    }
}

fn positive(key: &str, v: f64, unit: &str) -> Result<(), Invalid> {
    positive_at_most(key, v, unit, MAX_ABS_COORDINATE_M)
}

/// A number in (0, `max`].
fn positive_at_most(key: &str, v: f64, unit: &str, max: f64) -> Result<(), Invalid> {
    if v.is_finite() && v > 0.0 && v <= max {
        Ok(())
    } else {
        Err((
            key.into(),
            format!("expected a number > 0 and ≤ {max:e} [{unit}], found {v}"),
        ))
    }
}

/// A number in [0, `max`].
fn non_negative(key: &str, v: f64, unit: &str, max: f64) -> Result<(), Invalid> {
    if v.is_finite() && v >= 0.0 && v <= max {
        Ok(())
    } else {
        Err((
            key.into(),
            format!("expected a number ≥ 0 and ≤ {max:e} [{unit}], found {v}"),
        ))
    }
}

/// Most steps of a run: 10⁶ (28 h at T = 0.1 s). A run's bag takes about 37 kB a step
/// for the paper's five UAVs (37 GB at the bound), and a report holds every frame.
pub const MAX_STEPS: u64 = 1_000_000;
/// Most UAVs of a scenario: the in-process runner's work per UAV is bounded by its
/// neighbours, not the fleet (`hcas_core::spatial`), so a fleet of 10⁴ fits in memory.
pub const MAX_UAVS: usize = 10_000;
/// Most UAVs `hcas launch` starts over DDS: each runs five nodes (500 processes at
/// the bound), and every UAV's intent reaches every other each step.
pub const MAX_LAUNCH_UAVS: usize = 100;
/// Most static, and most dynamic, obstacles: `/world/truth` carries every object in one
/// message, and a node refuses an array of more than 100,000 elements.
pub const MAX_OBSTACLES: usize = 10_000;
/// Largest speed of a dynamic obstacle \[m/s\] (a node refuses a faster object).
pub const MAX_OBSTACLE_SPEED_M_S: f64 = 1000.0;
/// Largest heading noise of a random walk \[rad/√s\]: at the bound the heading's
/// standard deviation over T = 0.1 s is 32 rad, a uniformly random heading already.
pub const MAX_HEADING_NOISE_RAD_PER_SQRT_S: f64 = 100.0;

/// Most draws per placed object: past it the placement is reported impossible (a
/// larger count only makes a hopeless placement hang).
pub const MAX_PLACEMENT_ATTEMPTS: u32 = 1_000_000;

fn validate(s: &ScenarioFile) -> Result<(), Invalid> {
    if !(1..=MAX_STEPS).contains(&s.steps) {
        return Err((
            "steps".into(),
            format!(
                "expected a step count in [1, {MAX_STEPS}], found {}",
                s.steps
            ),
        ));
    }
    if s.uavs.is_empty() || s.uavs.len() > MAX_UAVS {
        return Err((
            "uavs".into(),
            format!("expected 1 to {MAX_UAVS} UAVs, found {}", s.uavs.len()),
        ));
    }
    for (key, n) in [
        ("static_obstacles", s.static_obstacles.len()),
        ("dynamic_obstacles", s.dynamic_obstacles.len()),
    ] {
        if n > MAX_OBSTACLES {
            return Err((
                key.into(),
                format!("expected at most {MAX_OBSTACLES} obstacles, found {n}"),
            ));
        }
    }
    let a = &s.arena_m;
    coordinates("arena_m", &[a.x_min, a.x_max, a.y_min, a.y_max])?;
    if a.x_min >= a.x_max || a.y_min >= a.y_max {
        return Err((
            "arena_m".into(),
            "expected x_min < x_max and y_min < y_max".into(),
        ));
    }
    positive(
        "placement.min_separation_m",
        s.placement.min_separation_m,
        "m",
    )?;
    if !(1..=MAX_PLACEMENT_ATTEMPTS).contains(&s.placement.max_attempts) {
        return Err((
            "placement.max_attempts".into(),
            format!(
                "expected 1 to {MAX_PLACEMENT_ATTEMPTS}, found {}",
                s.placement.max_attempts
            ),
        ));
    }
    let mut ids = BTreeSet::new();
    let mut unique = |key: String, id: u32| {
        if ids.insert(id) {
            Ok(())
        } else {
            Err((
                key,
                format!("id {id} is used twice; ids are unique across UAVs and obstacles"),
            ))
        }
    };
    for (i, u) in s.uavs.iter().enumerate() {
        unique(format!("uavs[{i}].id"), u.id)?;
        match &u.path {
            PathSpec::RoundedPolygon {
                vertices_m,
                corner_radius_m,
            } => {
                coordinates(
                    &format!("uavs[{i}].path.rounded_polygon.vertices_m"),
                    &vertices_m.concat(),
                )?;
                positive(
                    &format!("uavs[{i}].path.rounded_polygon.corner_radius_m"),
                    *corner_radius_m,
                    "m",
                )?;
            }
            PathSpec::Polygon { vertices_m } => coordinates(
                &format!("uavs[{i}].path.polygon.vertices_m"),
                &vertices_m.concat(),
            )?,
        }
    }
    for (i, o) in s.static_obstacles.iter().enumerate() {
        unique(format!("static_obstacles[{i}].id"), o.id)?;
        coordinates(&format!("static_obstacles[{i}].center_m"), &o.center_m)?;
        if !a.contains(o.center_m) {
            // The world keeps every obstacle inside the arena: one outside would be
            // moved at step 1.
            return Err((
                format!("static_obstacles[{i}].center_m"),
                "expected a centre inside arena_m".into(),
            ));
        }
        positive(&format!("static_obstacles[{i}].radius_m"), o.radius_m, "m")?;
    }
    for (i, o) in s.dynamic_obstacles.iter().enumerate() {
        unique(format!("dynamic_obstacles[{i}].id"), o.id)?;
        positive(&format!("dynamic_obstacles[{i}].radius_m"), o.radius_m, "m")?;
        let key = |k: &str| format!("dynamic_obstacles[{i}].motion.{k}");
        let position = match o.motion {
            Motion::ConstantVelocity {
                position_m,
                velocity_m_s,
            } => {
                finite(&key("constant_velocity.velocity_m_s"), &velocity_m_s)?;
                let speed = velocity_m_s[0].hypot(velocity_m_s[1]);
                non_negative(
                    &key("constant_velocity.velocity_m_s"),
                    speed,
                    "m/s (the speed)",
                    MAX_OBSTACLE_SPEED_M_S,
                )?;
                position_m
            }
            Motion::RandomWalk {
                position_m,
                speed_m_s,
                heading_rad,
                heading_noise_rad_per_sqrt_s,
            } => {
                non_negative(
                    &key("random_walk.speed_m_s"),
                    speed_m_s,
                    "m/s",
                    MAX_OBSTACLE_SPEED_M_S,
                )?;
                finite(&key("random_walk.heading_rad"), &[heading_rad])?;
                non_negative(
                    &key("random_walk.heading_noise_rad_per_sqrt_s"),
                    heading_noise_rad_per_sqrt_s,
                    "rad/√s",
                    MAX_HEADING_NOISE_RAD_PER_SQRT_S,
                )?;
                position_m
            }
        };
        finite(&key("position_m"), &position)?;
        if !a.contains(position) {
            return Err((key("position_m"), "expected a start inside arena_m".into()));
        }
    }
    Ok(())
}

impl Motion {
    pub fn start(&self) -> Point2<f64> {
        match self {
            Motion::ConstantVelocity { position_m, .. } | Motion::RandomWalk { position_m, .. } => {
                Point2::new(position_m[0], position_m[1])
            }
        }
    }

    pub fn start_velocity(&self) -> Vector2<f64> {
        match self {
            Motion::ConstantVelocity { velocity_m_s, .. } => {
                Vector2::new(velocity_m_s[0], velocity_m_s[1])
            }
            Motion::RandomWalk {
                speed_m_s,
                heading_rad,
                ..
            } => Vector2::new(heading_rad.cos(), heading_rad.sin()) * *speed_m_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::kinematics::tests::VEHICLE;

    const GOOD: &str = r#"
name: t
seed: 3
steps: 100
sensing: probabilistic
arena_m: {x_min: -500, x_max: 500, y_min: -500, y_max: 500}
placement: {min_separation_m: 100, max_attempts: 100}
uavs:
  - id: 1
    path: {rounded_polygon: {vertices_m: [[0, 0], [400, 0], [200, 350]], corner_radius_m: 50}}
static_obstacles:
  - {id: 101, center_m: [200, 0], radius_m: 15}
dynamic_obstacles:
  - {id: 201, radius_m: 5, motion: {constant_velocity: {position_m: [0, 300], velocity_m_s: [8, 0]}}}
  - {id: 202, radius_m: 2, motion: {random_walk: {position_m: [10, 10], speed_m_s: 6, heading_rad: 0.5, heading_noise_rad_per_sqrt_s: 0.4}}}
"#;

    fn error(text: &str) -> String {
        Scenario::parse(text, "s.yaml", &VEHICLE)
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_staged_start_lies_on_the_path_and_is_checked_against_its_length() {
        let staged = GOOD.replace(
            "corner_radius_m: 50}}\n",
            "corner_radius_m: 50}}\n    start_arc_m: 120.5\n",
        );
        let s = Scenario::parse(&staged, "s.yaml", &VEHICLE).unwrap();
        assert_eq!(s.spec.uavs[0].start_arc_m, Some(120.5));
        let length = s.paths[0].length_m();
        for bad in ["-1.0", &format!("{length}"), ".nan", "1e300"] {
            let e = error(&staged.replace("start_arc_m: 120.5", &format!("start_arc_m: {bad}")));
            assert!(
                e.contains("s.yaml")
                    && e.contains("uavs[0].start_arc_m")
                    && e.contains("expected an arc length in [0, "),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn parses_a_good_file() {
        let s = Scenario::parse(GOOD, "s.yaml", &VEHICLE).unwrap();
        assert_eq!(s.spec.sensing, SensingMode::Probabilistic);
        assert_eq!(s.paths.len(), 1);
        assert!((s.paths[0].spacing_m() - 1.9).abs() < 0.01);
    }

    #[test]
    fn errors_name_file_key_and_expectation() {
        let e = error(&GOOD.replace("steps: 100\n", ""));
        assert!(
            e.starts_with("s.yaml:") && e.contains("missing field `steps`"),
            "{e}"
        );
        let e = error(&GOOD.replace("steps: 100", "steps: many"));
        assert!(
            e.contains("s.yaml: steps:") && e.contains("invalid type"),
            "{e}"
        );
        let e = error(&GOOD.replace("speed_m_s: 6", "speed_m_s: -6"));
        assert!(
            e.contains("dynamic_obstacles[1].motion.random_walk.speed_m_s") && e.contains("≥ 0"),
            "{e}"
        );
        let e = error(&GOOD.replace("radius_m: 15", "radius_m: 0"));
        assert!(
            e.contains("static_obstacles[0].radius_m") && e.contains("> 0"),
            "{e}"
        );
        let e = error(&GOOD.replace("id: 202", "id: 101"));
        assert!(
            e.contains("dynamic_obstacles[1].id") && e.contains("used twice"),
            "{e}"
        );
        let e = error(&GOOD.replace("corner_radius_m: 50", "corner_radius_m: 500"));
        assert!(e.contains("uavs[0].path") && e.contains("corner 0"), "{e}");
        let e = error(&GOOD.replace("sensing: probabilistic", "sensing: psychic"));
        assert!(e.contains("sensing") && e.contains("deterministic"), "{e}");
        let e = error(&GOOD.replace("placement:", "placment:"));
        assert!(e.contains("unknown field `placment`"), "{e}");
        // Outside the arena, a building would be moved inside it at step 1.
        let e = error(&GOOD.replace("center_m: [200, 0]", "center_m: [200, 501]"));
        assert!(
            e.contains("static_obstacles[0].center_m") && e.contains("inside arena_m"),
            "{e}"
        );
        let e = error(&GOOD.replace("position_m: [0, 300]", "position_m: [-500.5, 300]"));
        assert!(
            e.contains("dynamic_obstacles[0].motion.position_m") && e.contains("inside arena_m"),
            "{e}"
        );
        // On the border is inside.
        let border = GOOD.replace("center_m: [200, 0]", "center_m: [500, -500]");
        assert!(Scenario::parse(&border, "s.yaml", &VEHICLE).is_ok());
    }
}
