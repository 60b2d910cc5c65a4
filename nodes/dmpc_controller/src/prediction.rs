//! Where the other objects will be over the horizon: neighbours from their
//! broadcast intents, non-cooperative obstacles at constant velocity.

use hcas_core::intent::Intent;
use hcas_core::{ObjectKind, ObjectSnapshot};
use nalgebra::{Point2, Vector2};

/// Kinds of half-plane, for the separation and the normal rotation they get.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Class {
    Neighbour,
    /// A sensed obstacle; `moving` for a dynamic one.
    Obstacle {
        moving: bool,
    },
}

/// One object's predicted centre at horizon steps 1..=N and the centre
/// distance the controller keeps from it.
#[derive(Debug, Clone)]
pub(crate) struct Track {
    pub(crate) class: Class,
    pub(crate) separation_m: f64,
    /// `centres[j − 1]` is the centre at horizon step j.
    pub(crate) centres: Vec<Point2<f64>>,
}

impl Track {
    /// A neighbour seen through its intent; `now_step` is the controller's k and
    /// `period_s` its T.
    ///
    /// Index convention (see [`hcas_core::intent`]): `state` is the neighbour at
    /// step `step`, and `predicted[i]` its planned state at step `step + i + 1`,
    /// `dt_s` apart. At step k a UAV uses the intents stamped k − 1, so
    /// `predicted[0]` is the neighbour at k and `predicted[j]` at k + j: the
    /// horizon step j (time (k + j)·T) of the receiving controller reads
    /// `predicted[j]` when `dt_s = T`.
    pub(crate) fn neighbour(
        intent: &Intent,
        now_step: u64,
        period_s: f64,
        separation_m: f64,
        horizon: usize,
    ) -> Self {
        let offset = now_step as f64 - intent.step as f64;
        let centres = (1..=horizon)
            .map(|j| intent.position_after((offset + j as f64) * period_s))
            .collect();
        Self {
            class: Class::Neighbour,
            separation_m,
            centres,
        }
    }

    /// A non-cooperative object at constant velocity from its snapshot at step k;
    /// `separation_m` is the surface clearance kept (its radius is added).
    pub(crate) fn obstacle(
        o: &ObjectSnapshot,
        period_s: f64,
        separation_m: f64,
        horizon: usize,
    ) -> Self {
        let v: Vector2<f64> = o.velocity;
        let centres = (1..=horizon)
            .map(|j| o.position + v * (j as f64 * period_s))
            .collect();
        Self {
            class: Class::Obstacle {
                moving: o.kind != ObjectKind::Static,
            },
            separation_m: separation_m + o.radius_m,
            centres,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hcas_core::kinematics::UavState;
    use hcas_core::Layer;

    fn intent() -> Intent {
        // Flies +x at 19 m/s from x = 0 at step 10, planned for 5 steps.
        Intent {
            uav_id: 7,
            step: 10,
            layer: Layer::Dmpc,
            dt_s: 0.1,
            speed_m_s: 19.0,
            state: UavState::new(0.0, 0.0, 0.0),
            predicted: (1..=5)
                .map(|i| UavState::new(1.9 * i as f64, 0.0, 0.0))
                .collect(),
            controls: vec![0.0; 5],
        }
    }

    #[test]
    fn intent_stamped_k_minus_1_predicts_k_onwards() {
        let i = intent();
        // Controller at k = 11: its horizon step j is the neighbour's predicted[j].
        let t = Track::neighbour(&i, 11, 0.1, 35.0, 3);
        for j in 1..=3 {
            assert!(
                (t.centres[j - 1] - i.predicted[j].position()).norm() < 1e-12,
                "j = {j}"
            );
        }
    }

    #[test]
    fn obstacles_move_at_constant_velocity_and_add_their_radius() {
        let o = ObjectSnapshot {
            id: 3,
            kind: hcas_core::ObjectKind::Dynamic,
            position: Point2::new(5.0, 5.0),
            velocity: Vector2::new(0.0, -2.0),
            radius_m: 4.0,
        };
        let t = Track::obstacle(&o, 0.1, 35.0, 10);
        assert_eq!(t.separation_m, 39.0);
        assert!((t.centres[9] - Point2::new(5.0, 3.0)).norm() < 1e-12);
    }
}
