//! World state and its step: UAVs (RK2 unicycle under a commanded heading rate)
//! and obstacles (static, constant velocity, random-walk heading), the latter
//! reflecting off the arena's border.

use hcas_core::kinematics::{UavState, VehicleParams};
use hcas_core::scenario::{Arena, Motion, Scenario};
use hcas_core::{ObjectKind, ObjectSnapshot};
use nalgebra::{Point2, Vector2};
use rand::Rng;
use rand_distr::StandardNormal;
use rand_pcg::Pcg64;

use crate::random;

/// Initial placement found no admissible point.
#[derive(Debug, thiserror::Error)]
#[error("{file}: placement: no start for UAV {uav_id} at ≥ {min_separation_m} m from the others after {attempts} draws (seed {seed}); lower placement.min_separation_m")]
pub struct PlacementError {
    pub file: String,
    pub uav_id: u32,
    pub min_separation_m: f64,
    pub attempts: u32,
    pub seed: u64,
}

/// One simulated UAV.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimUav {
    pub id: u32,
    pub state: UavState,
    /// Heading rate applied over the last step [rad/s] (0 before the first).
    pub last_heading_rate_rad_s: f64,
}

#[derive(Debug, Clone)]
struct SimObstacle {
    snapshot: ObjectSnapshot,
    /// Random-walk noise σ [rad/√s] and its generator; `None` for straight motion.
    walk: Option<(f64, Pcg64)>,
}

/// The simulated world at step `step`.
#[derive(Debug, Clone)]
pub struct World {
    vehicle: VehicleParams,
    arena: Arena,
    step: u64,
    uavs: Vec<SimUav>,
    obstacles: Vec<SimObstacle>,
}

impl World {
    /// The world at step 0 for `seed`: obstacles at their scenario starts, each UAV
    /// at its staged start (`start_arc_m`) or at a point of its path drawn uniformly
    /// in arc length, heading along the path, rejecting draws within
    /// `placement.min_separation_m` of a UAV already placed or of an obstacle's
    /// surface.
    pub fn new(
        scenario: &Scenario,
        vehicle: VehicleParams,
        seed: u64,
    ) -> Result<Self, PlacementError> {
        let spec = &scenario.spec;
        let mut obstacles: Vec<SimObstacle> = spec
            .static_obstacles
            .iter()
            .map(|o| SimObstacle {
                snapshot: ObjectSnapshot {
                    id: o.id,
                    kind: ObjectKind::Static,
                    position: Point2::new(o.center_m[0], o.center_m[1]),
                    velocity: Vector2::zeros(),
                    radius_m: o.radius_m,
                },
                walk: None,
            })
            .collect();
        obstacles.extend(spec.dynamic_obstacles.iter().map(|o| SimObstacle {
            snapshot: ObjectSnapshot {
                id: o.id,
                kind: ObjectKind::Dynamic,
                position: o.motion.start(),
                velocity: o.motion.start_velocity(),
                radius_m: o.radius_m,
            },
            walk: match o.motion {
                Motion::RandomWalk {
                    heading_noise_rad_per_sqrt_s,
                    ..
                } => Some((
                    heading_noise_rad_per_sqrt_s,
                    random::stream(seed, random::MOTION, o.id as u64),
                )),
                Motion::ConstantVelocity { .. } => None,
            },
        }));

        let mut rng = random::stream(seed, random::PLACEMENT, 0);
        let min_sep = spec.placement.min_separation_m;
        let mut uavs: Vec<SimUav> = Vec::with_capacity(spec.uavs.len());
        for (u, path) in spec.uavs.iter().zip(&scenario.paths) {
            let placed = match u.start_arc_m {
                Some(s) => {
                    let p = path.point_at(s);
                    Some(UavState::new(p.x, p.y, path.heading_at(s)))
                }
                None => (0..spec.placement.max_attempts).find_map(|_| {
                    let s = rng.random::<f64>() * path.length_m();
                    let p = path.point_at(s);
                    let clear = uavs
                        .iter()
                        .all(|o| (o.state.position() - p).norm() >= min_sep)
                        && obstacles
                            .iter()
                            .all(|o| o.snapshot.distance_from(&p) >= min_sep);
                    clear.then(|| UavState::new(p.x, p.y, path.heading_at(s)))
                }),
            };
            let state = placed.ok_or_else(|| PlacementError {
                file: scenario.origin.clone(),
                uav_id: u.id,
                min_separation_m: min_sep,
                attempts: spec.placement.max_attempts,
                seed,
            })?;
            uavs.push(SimUav {
                id: u.id,
                state,
                last_heading_rate_rad_s: 0.0,
            });
        }
        Ok(Self {
            vehicle,
            arena: spec.arena_m,
            step: 0,
            uavs,
            obstacles,
        })
    }

    pub fn step(&self) -> u64 {
        self.step
    }

    pub fn vehicle(&self) -> &VehicleParams {
        &self.vehicle
    }

    pub fn uavs(&self) -> &[SimUav] {
        &self.uavs
    }

    /// Every static and dynamic obstacle, exact (the `/world/truth` content).
    pub fn obstacles(&self) -> Vec<ObjectSnapshot> {
        self.obstacles.iter().map(|o| o.snapshot).collect()
    }

    /// Advances one period T: UAV `i` flies `heading_rates[i]` (saturated to
    /// ±ω_max, NaN → 0) and every obstacle moves.
    ///
    /// # Panics
    /// If `heading_rates.len()` differs from the number of UAVs (a programming error).
    pub fn advance(&mut self, heading_rates: &[f64]) {
        assert_eq!(
            heading_rates.len(),
            self.uavs.len(),
            "one heading rate per UAV"
        );
        for (uav, &u) in self.uavs.iter_mut().zip(heading_rates) {
            let u = self.vehicle.saturate(u);
            uav.state = self.vehicle.step(&uav.state, u);
            uav.last_heading_rate_rad_s = u;
        }
        let dt = self.vehicle.period_s;
        for o in &mut self.obstacles {
            if let Some((sigma, rng)) = &mut o.walk {
                let dpsi: f64 = rng.sample::<f64, _>(StandardNormal) * *sigma * dt.sqrt();
                let (s, c) = dpsi.sin_cos();
                let v = o.snapshot.velocity;
                o.snapshot.velocity = Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y);
            }
            let (position, velocity) = reflect(
                &self.arena,
                o.snapshot.position + o.snapshot.velocity * dt,
                o.snapshot.velocity,
            );
            o.snapshot.position = position;
            o.snapshot.velocity = velocity;
        }
        self.step += 1;
    }
}

/// Mirrors a position that left the arena back inside and flips the velocity
/// component normal to the wall it crossed.
fn reflect(a: &Arena, mut p: Point2<f64>, mut v: Vector2<f64>) -> (Point2<f64>, Vector2<f64>) {
    if p.x < a.x_min {
        p.x = 2.0 * a.x_min - p.x;
        v.x = -v.x;
    } else if p.x > a.x_max {
        p.x = 2.0 * a.x_max - p.x;
        v.x = -v.x;
    }
    if p.y < a.y_min {
        p.y = 2.0 * a.y_min - p.y;
        v.y = -v.y;
    } else if p.y > a.y_max {
        p.y = 2.0 * a.y_max - p.y;
        v.y = -v.y;
    }
    (p, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    use hcas_test_support::VEHICLE;

    fn scenario(min_sep: f64) -> Scenario {
        let text = format!(
            r#"
name: t
seed: 3
steps: 100
sensing: deterministic
arena_m: {{x_min: -100, x_max: 100, y_min: -100, y_max: 100}}
placement: {{min_separation_m: {min_sep}, max_attempts: 1000}}
uavs:
  - {{id: 1, path: {{rounded_polygon: {{vertices_m: [[-80, -80], [80, -80], [80, 80], [-80, 80]], corner_radius_m: 30}}}}}}
  - {{id: 2, path: {{rounded_polygon: {{vertices_m: [[-70, -70], [70, -70], [70, 70], [-70, 70]], corner_radius_m: 30}}}}}}
static_obstacles:
  - {{id: 101, center_m: [0, 0], radius_m: 10}}
dynamic_obstacles:
  - {{id: 201, radius_m: 1, motion: {{constant_velocity: {{position_m: [90, 0], velocity_m_s: [50, 30]}}}}}}
  - {{id: 202, radius_m: 1, motion: {{random_walk: {{position_m: [0, 50], speed_m_s: 8, heading_rad: 0, heading_noise_rad_per_sqrt_s: 0.5}}}}}}
"#
        );
        Scenario::parse(&text, "w.yaml", &VEHICLE).unwrap()
    }

    #[test]
    fn a_staged_start_is_the_point_of_its_path_at_that_arc_length() {
        let text = "name: t\nseed: 1\nsteps: 10\nsensing: deterministic
arena_m: {x_min: -500, x_max: 500, y_min: -500, y_max: 500}
placement: {min_separation_m: 1000, max_attempts: 10}
uavs:
  - id: 1
    path: {polygon: {vertices_m: [[0, 0], [300, 0], [300, 200], [0, 200]]}}
    start_arc_m: 350
static_obstacles: []
dynamic_obstacles: []
";
        let scenario = Scenario::parse(text, "t.yaml", &VEHICLE).unwrap();
        // 350 m along: past the 300 m bottom edge, 50 m up the right one, heading north;
        // no draw, so the unreachable 1,000 m separation does not matter.
        let world = World::new(&scenario, VEHICLE, 7).unwrap();
        let s = world.uavs()[0].state;
        assert!(
            (s.x - 300.0).abs() < 1e-6 && (s.y - 50.0).abs() < 1e-6,
            "{s:?}"
        );
        assert!(
            (s.heading - std::f64::consts::FRAC_PI_2).abs() < 1e-9,
            "{s:?}"
        );
    }

    #[test]
    fn placement_is_seeded_on_path_and_separated() {
        let s = scenario(40.0);
        let a = World::new(&s, VEHICLE, 9).unwrap();
        let b = World::new(&s, VEHICLE, 9).unwrap();
        let c = World::new(&s, VEHICLE, 10).unwrap();
        assert_eq!(a.uavs(), b.uavs());
        assert_ne!(a.uavs(), c.uavs());
        for (u, path) in a.uavs().iter().zip(&s.paths) {
            let proj = path.project(&u.state.position());
            assert!(proj.cross_track_m.abs() < 1e-6);
            assert!(hcas_core::angle::wrap_angle(u.state.heading - proj.heading_rad).abs() < 0.05);
        }
        assert!((a.uavs()[0].state.position() - a.uavs()[1].state.position()).norm() >= 40.0);
        let e = World::new(&scenario(500.0), VEHICLE, 9)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("w.yaml")
                && e.contains("no start for UAV")
                && e.contains("min_separation_m"),
            "{e}"
        );
    }

    #[test]
    fn obstacles_stay_in_the_arena_at_constant_speed() {
        let s = scenario(40.0);
        let mut w = World::new(&s, VEHICLE, 1).unwrap();
        for _ in 0..2000 {
            w.advance(&[0.6, -0.6]);
            for o in w.obstacles() {
                assert!(o.position.x.abs() <= 100.0 + 1e-9 && o.position.y.abs() <= 100.0 + 1e-9);
                let speed = o.velocity.norm();
                match o.id {
                    101 => assert_eq!(speed, 0.0),
                    201 => assert!((speed - (50f64.powi(2) + 30f64.powi(2)).sqrt()).abs() < 1e-9),
                    _ => assert!((speed - 8.0).abs() < 1e-9),
                }
            }
        }
        assert_eq!(w.step(), 2000);
        assert!(w
            .uavs()
            .iter()
            .all(|u| u.last_heading_rate_rad_s.abs() == 0.6));
    }

    #[test]
    fn random_walk_is_reproducible_per_seed() {
        let s = scenario(40.0);
        let run = |seed| {
            let mut w = World::new(&s, VEHICLE, seed).unwrap();
            for _ in 0..100 {
                w.advance(&[0.0, 0.0]);
            }
            w.obstacles()[2].position
        };
        assert_eq!(run(4), run(4));
        assert_ne!(run(4), run(5));
    }

    #[test]
    fn commands_are_saturated() {
        let s = scenario(40.0);
        let mut w = World::new(&s, VEHICLE, 1).unwrap();
        w.advance(&[10.0, f64::NAN]);
        assert_eq!(w.uavs()[0].last_heading_rate_rad_s, 0.6);
        assert_eq!(w.uavs()[1].last_heading_rate_rad_s, 0.0);
    }
}
