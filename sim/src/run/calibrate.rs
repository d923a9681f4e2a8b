//! The calibrations a run makes before it starts, with its own devices in an empty room: the paper's
//! initial calibration of the component-wise method, and the per-anchor range calibration walk.

use std::f64::consts::PI;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector2, Vector3};
use uwb_localize::range_calibration::FitOptions;
use uwb_localize::{
    AnchorLayout, Calibration, CalibrationPoint, LeastSquares, RangeCalibration, RangeFrame,
    RangeSample,
};

use super::{RunError, Simulation, streams};
use crate::channel::{Devices, LinkPoses};
use crate::rng::{SimRng, stream_rng};
use crate::world::trajectory::PathConfig;
use crate::world::{Contents, World};

/// What a calibration draws with: a copy of the run's devices and a random stream of its own, so
/// calibrating changes nothing the run draws; and the calibration's own clock.
struct CalibrationBench {
    devices: Devices,
    rng: SimRng,
    t: f64,
}

impl CalibrationBench {
    fn new(sim: &Simulation, seed: u64, stream: u64) -> Self {
        Self {
            devices: sim.devices.clone(),
            rng: stream_rng(seed, 0, stream),
            t: 0.0,
        }
    }

    /// `samples` cycles of exchanges in `room` with the tag antenna at `tag` (world frame).
    fn frames(
        &mut self,
        sim: &mut Simulation,
        room: &World,
        tag: Isometry3<f64>,
        samples: usize,
    ) -> Vec<RangeFrame> {
        let world_from_robot = room.world_from_robot();
        let anchors = sim.mounts.anchors.len();
        let slot = sim.scenario.config.ranging.slot_s(anchors);
        (0..samples)
            .map(|_| {
                let mut frame = RangeFrame::new(self.t, Vec::with_capacity(anchors));
                frame.levels = Vec::with_capacity(anchors);
                for i in 0..anchors {
                    self.t += slot;
                    let poses = LinkPoses {
                        anchor: world_from_robot * sim.mounts.anchors[i],
                        tag,
                    };
                    let outcome = sim.channel.exchange(
                        room,
                        i,
                        &poses,
                        self.t,
                        &mut self.devices,
                        &mut self.rng,
                    );
                    frame.ranges.push(outcome.range_m);
                    frame.levels.push(outcome.levels);
                }
                frame.t = self.t;
                frame
            })
            .collect()
    }

    /// `samples` frames with the person standing at `in_robot` (robot frame), turned by `turned`
    /// (rad) from facing away from the robot's centre and wearing the tag as in the run, in a room of
    /// their own (robot and person only), the robot at `world_from_robot`; and the tag's position in
    /// the robot frame.
    fn stand(
        &mut self,
        sim: &mut Simulation,
        world_from_robot: Isometry3<f64>,
        in_robot: Vector2<f64>,
        turned: f64,
        samples: usize,
    ) -> Result<(Vec<RangeFrame>, Point3<f64>), RunError> {
        let mut scenario = sim.scenario.clone();
        let at = world_from_robot * Point3::new(in_robot.x, in_robot.y, 0.0);
        let heading =
            in_robot.y.atan2(in_robot.x) + turned + world_from_robot.rotation.euler_angles().2;
        scenario.config.person.path = PathConfig::Static {
            position: [at.x, at.y],
            heading_deg: heading.to_degrees(),
        };
        let room = World::build_with(&scenario, Contents::RobotAndPerson)?;
        let tag = room.world_from_person() * sim.mounts.tag;
        let frames = self.frames(sim, &room, tag, samples);
        let in_robot_tag = world_from_robot.inverse() * Point3::from(tag.translation.vector);
        Ok((frames, in_robot_tag))
    }
}

impl Simulation {
    /// The initial calibration (paper Sec. 2.3.1) with this run's devices, in an empty room: the tag
    /// held still at each calibration point at its own height, facing the robot.
    pub(super) fn calibrate(
        &mut self,
        layout: &AnchorLayout,
        seed: u64,
    ) -> Result<Calibration, RunError> {
        let cal = self.scenario.config.calibration.clone();
        let mut bench = CalibrationBench::new(self, seed, streams::CALIBRATION);
        let room = World::build_with(&self.scenario, Contents::RobotOnly)?;
        let world_from_robot = room.world_from_robot();
        let mut ls = LeastSquares::planar(layout.clone(), self.tag_height)?;
        let mut points = Vec::new();
        for deg in &cal.directions_deg {
            let bearing = deg.to_radians();
            let in_robot = Vector2::new(bearing.cos(), bearing.sin()) * cal.distance_m;
            // The tag antenna facing the robot's centre, at its own height.
            let tag = world_from_robot
                * Isometry3::from_parts(
                    Translation3::new(in_robot.x, in_robot.y, self.mounts.tag.translation.z),
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), bearing + PI),
                );
            let frames = bench.frames(self, &room, tag, cal.samples);
            points.push(CalibrationPoint::collect(&mut ls, in_robot, &frames)?);
        }
        Ok(Calibration::from_points(points)?)
    }

    /// The range calibration walk (`[calibration.ranges]`) with this run's devices, fitted per anchor.
    pub(super) fn calibrate_ranges(
        &mut self,
        layout: &AnchorLayout,
        seed: u64,
    ) -> Result<RangeCalibration, RunError> {
        let walk = self.scenario.config.calibration.ranges.clone();
        let mut bench = CalibrationBench::new(self, seed, streams::RANGE_CALIBRATION);
        // The robot where the run starts (the world is at time 0 while the run is being set up).
        let robot = self.world.world_from_robot();
        // Facing away first, then each turned heading: one set of samples each.
        let mut sets: Vec<(f64, Vec<RangeSample>)> = Vec::new();
        for turned in std::iter::once(0.0).chain(walk.turned_deg.iter().copied()) {
            let mut samples = Vec::new();
            for [x, y] in walk.points() {
                let (frames, tag) = bench.stand(
                    self,
                    robot,
                    Vector2::new(x, y),
                    turned.to_radians(),
                    walk.samples,
                )?;
                for frame in frames {
                    for (anchor, r) in frame.ranges.iter().enumerate() {
                        if let Some(range) = *r {
                            samples.push(RangeSample {
                                anchor,
                                tag,
                                range,
                                levels: frame.levels_of(anchor),
                            });
                        }
                    }
                }
            }
            sets.push((turned, samples));
        }
        let (_, facing_away) = sets.remove(0);
        let on_person = self.mounts.tag.translation.vector;
        Ok(RangeCalibration::fit_turned(
            layout,
            &facing_away,
            &sets,
            [on_person.x, on_person.y],
            &FitOptions {
                level_bias: walk
                    .level_correction
                    .then(|| self.channel.params().level_bias.clone())
                    .flatten(),
                gap_bias: walk.gap_correction,
                ..FitOptions::default()
            },
            format!(
                "calibration walk: {} bearings × {} distances × {} cycles{}",
                walk.bearings,
                walk.distances_m.len(),
                walk.samples,
                if walk.turned_deg.is_empty() {
                    String::new()
                } else {
                    format!(", facing away and turned {:?}°", walk.turned_deg)
                }
            ),
        )?)
    }
}
