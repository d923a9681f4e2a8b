//! Driving the robot: a following robot's base moves it to a commanded pose, unless an obstacle or a
//! person is in the way (parry shape casts of its chassis), and the world's state changes with it.

use parry3d_f64::query::{self, ShapeCastOptions};

use super::trajectory::PlanarPose;
use super::*;

/// Clearance kept to what the chassis touches, m: it stops this short of contact.
const SKIN_M: f64 = 1e-3;

/// What one step of the base achieved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// The robot's pose after the step.
    pub pose: PlanarPose,
    /// True if the chassis touched an obstacle or a person during the step (it stopped or slid).
    pub contact: bool,
}

impl World {
    /// The robot's pose now.
    pub fn robot_pose(&self) -> PlanarPose {
        self.movers[ROBOT].planar
    }

    /// Moves the robot towards `to` (where one step of its base would take it), as far as its
    /// chassis can go without entering an obstacle or a person: it turns in place if the turn is
    /// free, then translates to the first contact and slides along what it touched for the rest of
    /// the step (once). From then on the robot is driven: [`World::advance_to`] no longer moves it
    /// on its path.
    pub fn drive_robot(&mut self, to: PlanarPose) -> Drive {
        self.robot_driven = true;
        let from = self.movers[ROBOT].planar;
        let mut contact = false;
        let mut heading = from.heading;
        if to.heading.to_bits() != from.heading.to_bits() {
            if self.chassis_overlaps(from.position, to.heading) {
                contact = true;
            } else {
                heading = to.heading;
            }
        }
        let mut at = from.position;
        let mut rest = to.position - from.position;
        for _ in 0..2 {
            if rest.norm() <= 0.0 {
                break;
            }
            match self.first_contact(at, heading, rest) {
                None => {
                    at += rest;
                    break;
                }
                Some((toi, normal)) => {
                    contact = true;
                    let go = (toi - SKIN_M / rest.norm()).max(0.0);
                    at += rest * go;
                    // Slide: what is left of the step, without its part into the contact.
                    let left = rest * (1.0 - go);
                    let n = nalgebra::Vector2::new(normal.x, normal.y);
                    let n2 = n.norm_squared();
                    rest = if n2 > 0.0 {
                        left - n * (left.dot(&n).max(0.0) / n2)
                    } else {
                        nalgebra::Vector2::zeros()
                    };
                }
            }
        }
        let pose = PlanarPose {
            position: at,
            heading,
        };
        self.place_robot(pose);
        // A person may walk into a robot that stands still.
        contact |= self.chassis_overlaps_person();
        Drive { pose, contact }
    }

    fn place_robot(&mut self, pose: PlanarPose) {
        let mover = &mut self.movers[ROBOT];
        let same = [pose.position.x, pose.position.y, pose.heading].map(f64::to_bits)
            == [
                mover.planar.position.x,
                mover.planar.position.y,
                mover.planar.heading,
            ]
            .map(f64::to_bits);
        if same {
            return;
        }
        mover.planar = pose;
        mover.pose = planar_pose(pose.position.x, pose.position.y, 0.0, pose.heading);
        let world_from_robot = mover.pose;
        for m in self.moving.iter_mut().filter(|m| m.mover == ROBOT) {
            m.collider
                .set_position(world_from_robot * m.mover_from_shape);
            m.aabb = m.collider.compute_aabb().loosened(STATIC_AABB_MARGIN_M);
        }
        // A driven robot is not a function of time: its world is a new state.
        self.instance = NEXT_INSTANCE.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    }

    /// The chassis colliders at `position`, `heading`: (shape, world pose, AABB).
    fn chassis_at(
        &self,
        position: nalgebra::Point2<f64>,
        heading: f64,
    ) -> impl Iterator<Item = (&dyn Shape, Pose, Aabb)> + '_ {
        let world_from_robot = planar_pose(position.x, position.y, 0.0, heading);
        self.moving
            .iter()
            .filter(|m| m.mover == ROBOT)
            .map(move |m| {
                let pose = world_from_robot * m.mover_from_shape;
                let shape = m.collider.shape();
                (shape, pose, shape.compute_aabb(&pose))
            })
    }

    /// What the chassis may touch near `aabb`: static obstacles and the bodies of people.
    fn obstacles_near(&self, aabb: &Aabb) -> Vec<(&dyn Shape, Pose)> {
        let mut near: Vec<(&dyn Shape, Pose)> = self
            .static_bvh
            .leaves(|node| node.aabb().intersects(aabb))
            .filter_map(|leaf| self.static_at(leaf))
            .map(|c| (c.shape(), *c.position()))
            .collect();
        near.extend(
            self.moving
                .iter()
                .filter(|m| m.mover != ROBOT && m.aabb.intersects(aabb))
                .map(|m| (m.collider.shape(), *m.collider.position())),
        );
        near
    }

    fn chassis_overlaps(&self, position: nalgebra::Point2<f64>, heading: f64) -> bool {
        self.chassis_at(position, heading)
            .any(|(shape, pose, aabb)| {
                self.obstacles_near(&aabb).into_iter().any(|(other, at)| {
                    query::intersection_test(&pose, shape, &at, other).is_ok_and(|i| i.intersecting)
                })
            })
    }

    fn chassis_overlaps_person(&self) -> bool {
        let p = self.movers[ROBOT].planar;
        self.chassis_at(p.position, p.heading)
            .any(|(shape, pose, aabb)| {
                self.moving
                    .iter()
                    .filter(|m| m.mover != ROBOT && m.aabb.intersects(&aabb))
                    .any(|m| {
                        query::intersection_test(
                            &pose,
                            shape,
                            m.collider.position(),
                            m.collider.shape(),
                        )
                        .is_ok_and(|i| i.intersecting)
                    })
            })
    }

    /// The earliest contact of the chassis at `position`, `heading` translating by `delta`: the
    /// fraction of `delta` travelled and the contact normal (world frame, out of the chassis).
    fn first_contact(
        &self,
        position: nalgebra::Point2<f64>,
        heading: f64,
        delta: nalgebra::Vector2<f64>,
    ) -> Option<(f64, Vector)> {
        let velocity = Vector::new(delta.x, delta.y, 0.0);
        let mut first: Option<(f64, Vector)> = None;
        for (shape, pose, aabb) in self.chassis_at(position, heading) {
            let end = shape.compute_aabb(&Pose::new(
                pose.translation + velocity,
                pose.rotation.to_scaled_axis(),
            ));
            let swept = aabb.merged(&end);
            for (other, at) in self.obstacles_near(&swept) {
                let options = ShapeCastOptions {
                    max_time_of_impact: 1.0,
                    target_distance: 0.0,
                    stop_at_penetration: false,
                    compute_impact_geometry_on_penetration: true,
                };
                let hit =
                    query::cast_shapes(&pose, velocity, shape, &at, Vector::ZERO, other, options);
                if let Ok(Some(hit)) = hit
                    && first.is_none_or(|(t, _)| hit.time_of_impact < t)
                {
                    // normal1 is in the chassis's local frame.
                    first = Some((hit.time_of_impact, pose.rotation * hit.normal1));
                }
            }
        }
        first
    }
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;
    use crate::follow::controller::Command;
    use crate::follow::unicycle;

    fn office() -> World {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../worlds/office.toml");
        World::build(&Scenario::load(path.as_ref()).unwrap()).unwrap()
    }

    /// True if the chassis at the robot's pose overlaps a static obstacle.
    fn inside_an_obstacle(w: &World) -> bool {
        let p = w.robot_pose();
        w.chassis_at(p.position, p.heading)
            .any(|(shape, pose, aabb)| {
                w.static_bvh
                    .leaves(|node| node.aabb().intersects(&aabb))
                    .filter_map(|leaf| w.static_at(leaf))
                    .any(|c| {
                        query::intersection_test(&pose, shape, c.position(), c.shape())
                            .is_ok_and(|i| i.intersecting)
                    })
            })
    }

    proptest! {
        #![proptest_config(crate::proptest_config::seeded(24))]
        /// Driven anywhere at any speed and turn rate, among the office's walls and desks, the robot
        /// never ends a step inside an obstacle; it meets them (contacts) and goes on.
        #[test]
        fn the_robot_never_ends_a_step_inside_an_obstacle(
            commands in proptest::collection::vec((-1.0f64..3.0, -4.0f64..4.0, 1usize..40), 20..60),
        ) {
            let mut w = office();
            let dt = 0.025;
            for (v, omega, steps) in commands {
                let command = Command { v_mps: v, w_radps: omega };
                for _ in 0..steps {
                    let to = unicycle(w.robot_pose(), command, dt);
                    w.drive_robot(to);
                    prop_assert!(!inside_an_obstacle(&w), "inside at {:?}", w.robot_pose());
                }
            }
        }
    }

    /// Driven straight at a wall, the chassis stops at it (within the skin) and reports the contact;
    /// driven into it at an angle, it slides along it.
    #[test]
    fn a_wall_stops_the_robot_and_it_slides_along_it() {
        // hall_follow's south wall: its inner face at y = −3.0; the chassis is 0.6 m square.
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../worlds/hall_follow.toml");
        let mut w = World::build(&Scenario::load(path.as_ref()).unwrap()).unwrap();
        let first = w.drive_robot(PlanarPose {
            position: nalgebra::Point2::new(0.5, -2.0),
            heading: -std::f64::consts::FRAC_PI_2,
        });
        assert!(!first.contact);
        let mut last = None;
        for _ in 0..40 {
            let to = unicycle(
                w.robot_pose(),
                Command {
                    v_mps: 1.0,
                    w_radps: 0.0,
                },
                0.05,
            );
            last = Some(w.drive_robot(to));
        }
        let p = w.robot_pose();
        assert!(last.is_some_and(|d| d.contact));
        assert!(
            (p.position.y + 2.7).abs() < 2e-3,
            "stopped at y = {}",
            p.position.y
        );
        // Heading south-east into the wall: it slides east along it.
        let x0 = p.position.x;
        let back = p.position + nalgebra::Vector2::new(0.0, 0.2);
        w.drive_robot(PlanarPose {
            position: back,
            heading: p.heading,
        });
        // Turning where the turned chassis would cut into the wall is refused; here it is free.
        assert!(
            !w.drive_robot(PlanarPose {
                position: back,
                heading: -std::f64::consts::FRAC_PI_4
            })
            .contact
        );
        for _ in 0..10 {
            let to = unicycle(
                w.robot_pose(),
                Command {
                    v_mps: 1.0,
                    w_radps: 0.0,
                },
                0.05,
            );
            w.drive_robot(to);
        }
        let p = w.robot_pose();
        assert!(p.position.x > x0 + 0.2, "slid to x = {}", p.position.x);
        assert!(!inside_an_obstacle(&w));
    }
}
