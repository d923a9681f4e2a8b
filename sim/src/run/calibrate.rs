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

/// The setting of a calibration: the robot alone in an empty room, with a copy of the run's devices
/// and a random stream of its own, so calibrating changes nothing the run draws.
struct CalibrationBench {
    room: World,
    devices: Devices,
    rng: SimRng,
    t: f64,
}

impl CalibrationBench {
    fn new(sim: &Simulation, seed: u64, stream: u64) -> Result<Self, RunError> {
        Ok(Self {
            room: World::build_with(&sim.scenario, Contents::RobotOnly)?,
            devices: sim.devices.clone(),
            rng: stream_rng(seed, 0, stream),
            t: 0.0,
        })
    }

    /// `samples` frames with the person standing at `in_robot` (robot frame), facing away from the
    /// robot's centre and wearing the tag as in the run, in a room of their own (robot and person
    /// only); and the tag's position in the robot frame.
    fn stand(
        &mut self,
        sim: &mut Simulation,
        in_robot: Vector2<f64>,
        samples: usize,
    ) -> Result<(Vec<RangeFrame>, Point3<f64>), RunError> {
        let world_from_robot = self.room.world_from_robot();
        let bearing = in_robot.y.atan2(in_robot.x);
        let at = world_from_robot * Point3::new(in_robot.x, in_robot.y, 0.0);
        let heading = bearing + world_from_robot.rotation.euler_angles().2;
        let mut scenario = sim.scenario.clone();
        scenario.config.person.path = PathConfig::Static {
            position: [at.x, at.y],
            heading_deg: heading.to_degrees(),
        };
        let room = World::build_with(&scenario, Contents::RobotAndPerson)?;
        let tag = room.world_from_person() * sim.mounts.tag;
        let anchors = sim.mounts.anchors.len();
        let slot = sim.scenario.config.ranging.slot_s(anchors);
        let frames = (0..samples)
            .map(|_| {
                let ranges = (0..anchors)
                    .map(|i| {
                        self.t += slot;
                        let poses = LinkPoses {
                            anchor: world_from_robot * sim.mounts.anchors[i],
                            tag,
                        };
                        sim.channel
                            .exchange(&room, i, &poses, self.t, &mut self.devices, &mut self.rng)
                            .range_m
                    })
                    .collect();
                RangeFrame::new(self.t, ranges)
            })
            .collect();
        let in_robot_tag = world_from_robot.inverse() * Point3::from(tag.translation.vector);
        Ok((frames, in_robot_tag))
    }

    /// `samples` frames with the tag held still at `in_robot` (robot frame, its own height), its
    /// antenna facing the robot's centre.
    fn hold(
        &mut self,
        sim: &mut Simulation,
        in_robot: Vector2<f64>,
        samples: usize,
    ) -> Vec<RangeFrame> {
        let world_from_robot = self.room.world_from_robot();
        let anchors = sim.mounts.anchors.len();
        let slot = sim.scenario.config.ranging.slot_s(anchors);
        let bearing = in_robot.y.atan2(in_robot.x);
        let tag = world_from_robot
            * Isometry3::from_parts(
                Translation3::new(in_robot.x, in_robot.y, sim.mounts.tag.translation.z),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), bearing + PI),
            );
        (0..samples)
            .map(|_| {
                let ranges = (0..anchors)
                    .map(|i| {
                        self.t += slot;
                        let poses = LinkPoses {
                            anchor: world_from_robot * sim.mounts.anchors[i],
                            tag,
                        };
                        sim.channel
                            .exchange(
                                &self.room,
                                i,
                                &poses,
                                self.t,
                                &mut self.devices,
                                &mut self.rng,
                            )
                            .range_m
                    })
                    .collect();
                RangeFrame::new(self.t, ranges)
            })
            .collect()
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
        let mut bench = CalibrationBench::new(self, seed, streams::CALIBRATION)?;
        let mut ls = LeastSquares::planar(layout.clone(), self.tag_height)?;
        let mut points = Vec::new();
        for deg in &cal.directions_deg {
            let bearing = deg.to_radians();
            let in_robot = Vector2::new(bearing.cos(), bearing.sin()) * cal.distance_m;
            let frames = bench.hold(self, in_robot, cal.samples);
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
        let mut bench = CalibrationBench::new(self, seed, streams::RANGE_CALIBRATION)?;
        let mut samples = Vec::new();
        for [x, y] in walk.points() {
            let (frames, tag) = bench.stand(self, Vector2::new(x, y), walk.samples)?;
            for frame in frames {
                for (anchor, r) in frame.ranges.iter().enumerate() {
                    if let Some(range) = *r {
                        samples.push(RangeSample { anchor, tag, range });
                    }
                }
            }
        }
        Ok(RangeCalibration::fit(
            layout,
            &samples,
            &FitOptions::default(),
            format!(
                "calibration walk: {} bearings × {} distances × {} cycles",
                walk.bearings,
                walk.distances_m.len(),
                walk.samples
            ),
        )?)
    }
}
