//! `uwbsim run`: a scenario simulated end to end — the world moves, every exchange goes through the
//! channel, every update feeds every estimator, and the errors are summarised.

mod calibrate;
mod cir_csv;
mod csv;
mod estimators;
mod partial_file;
pub mod report;

use nalgebra::{Isometry3, Matrix2, Point2, Point3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use uwb_localize::registry::{EstimatorSpec, Setup};
use uwb_localize::{
    AnchorLayout, Calibration, LocalizeError, Odometry, RangeCalibration, RangeFrame,
};

pub use cir_csv::CirCsv;
pub use csv::MeasurementCsv;
pub use estimators::{NamedEstimator, build_causal, select_specs};
pub use report::{ErrorSummary, FrameGroup, LinkSummary, RunReport};

use crate::channel::{Channel, Devices, LinkClass, LinkOutcome, LinkPoses};
use crate::follow::{Driver, FollowSample, Following};
use crate::rng::{SimRng, stream_rng};
use crate::scenario::Scenario;
use crate::world::{World, WorldError};

/// Random streams of a run, by purpose (DESIGN §3.5: every draw from (seed, run, stream)).
mod streams {
    pub const DEVICES: u64 = 0;
    pub const CHANNEL: u64 = 1;
    pub const CALIBRATION: u64 = 2;
    pub const DROPOUTS: u64 = 3;
    pub const ODOMETRY: u64 = 4;
    pub const RANGE_CALIBRATION: u64 = 5;
}

/// Odometry noise of the simulated robot: wheel encoders that misjudge distance by 2 % (wheel radius
/// and slip) and a MEMS gyro with 0.01 rad/s of white rate noise per update and a 1 % scale error.
mod odometry_noise {
    pub const DISTANCE_FRACTION: f64 = 0.02;
    pub const YAW_RATE_SD: f64 = 0.01;
    pub const YAW_SCALE_FRACTION: f64 = 0.01;
}

/// Why a run could not start.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The world could not be built.
    #[error(transparent)]
    World(#[from] WorldError),
    /// The anchor layout or an estimator refused the configuration.
    #[error("localizer setup: {0}")]
    Localize(#[from] LocalizeError),
}

/// One update: the frame given to the estimators, its truth, and each estimator's error.
#[derive(Debug, Clone, PartialEq)]
pub struct UpdateResult {
    /// Frame time (the last exchange), s.
    pub t: f64,
    /// Tag position in the robot frame at `t`, m.
    pub truth_in_robot: Point3<f64>,
    /// Link class of each exchange of the update.
    pub classes: Vec<LinkClass>,
    /// Each estimator's estimate in the robot frame (None when it had too few ranges).
    pub estimates: Vec<Option<Point3<f64>>>,
    /// Each estimate's horizontal covariance, m² (None from estimators that give none).
    pub covariances: Vec<Option<Matrix2<f64>>>,
    /// The robot's measured motion since the previous update, as the estimators were given it.
    pub odometry: Option<Odometry>,
    /// How the robot follows, when it follows (`[robot.follow]`).
    pub following: Option<FollowSample>,
}

/// Receives what a run produces, as it happens (so outputs stream and memory stays bounded).
pub trait Observer {
    /// One exchange, with the antenna poses it was evaluated at.
    fn link(&mut self, link: &LinkOutcome, poses: &LinkPoses);
    /// One update (after its exchanges), with the world as it is at the update's time.
    fn update(&mut self, update: &UpdateResult, world: &World);
    /// Asked before each update: `false` ends the run there (an interrupted run).
    fn keep_going(&self) -> bool {
        true
    }
}

impl Observer for RunReport {
    fn link(&mut self, link: &LinkOutcome, _: &LinkPoses) {
        self.add_link(link);
    }
    fn update(&mut self, update: &UpdateResult, _: &World) {
        self.add_update(update);
    }
}

/// How far a run got.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunProgress {
    /// Updates simulated.
    pub updates: u64,
    /// Updates the duration asked for.
    pub planned: u64,
}

impl RunProgress {
    /// True when every planned update ran.
    pub fn completed(&self) -> bool {
        self.updates == self.planned
    }
}

/// Where the anchors' and the tag's antennas are, in the frames that carry them.
#[derive(Debug, Clone)]
struct Mounts {
    /// robot_from_anchor_antenna.
    anchors: Vec<Isometry3<f64>>,
    /// person_from_tag_antenna.
    tag: Isometry3<f64>,
}

impl Mounts {
    fn of(scenario: &Scenario) -> Self {
        let robot = &scenario.config.robot;
        let anchors = robot
            .anchors
            .iter()
            .enumerate()
            .map(|(i, a)| {
                Isometry3::from_parts(
                    Translation3::new(a[0], a[1], a[2]),
                    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), robot.anchor_yaw(i)),
                )
            })
            .collect();
        let (offset, yaw, tilt) = scenario.config.person.tag_placement();
        let tag = Isometry3::from_parts(
            Translation3::new(offset[0], offset[1], offset[2]),
            UnitQuaternion::from_euler_angles(0.0, tilt, yaw),
        );
        Self { anchors, tag }
    }
}

/// A scenario ready to run: world, channel, devices and estimators.
pub struct Simulation {
    scenario: Scenario,
    world: World,
    channel: Channel,
    devices: Devices,
    mounts: Mounts,
    estimators: Vec<NamedEstimator>,
    /// The specs the estimators were built from (`None` once a user set their own).
    specs: Option<Vec<EstimatorSpec>>,
    channel_rng: SimRng,
    dropout_rng: SimRng,
    odometry_rng: SimRng,
    tag_height: f64,
    layout: AnchorLayout,
    calibration: Calibration,
    calibration_failure: Option<String>,
    range_calibration: Option<RangeCalibration>,
    range_calibration_failure: Option<String>,
    /// The following loop of a robot that follows; built at the start of each run.
    following: Option<Following>,
}

impl std::fmt::Debug for Simulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulation")
            .field("scenario", &self.scenario.name)
            .field("world", &self.world)
            .finish_non_exhaustive()
    }
}

impl Simulation {
    /// Builds everything for `scenario` with `seed` and the world's estimators (every causal built-in
    /// when it names none); calibrates the component-wise method first.
    pub fn new(scenario: &Scenario, seed: u64) -> Result<Self, RunError> {
        let specs = scenario.estimator_specs();
        Self::with_estimators(scenario, seed, &specs)
    }

    /// As [`Simulation::new`] with the estimators `specs` (built-in kinds with parameters).
    pub fn with_estimators(
        scenario: &Scenario,
        seed: u64,
        specs: &[EstimatorSpec],
    ) -> Result<Self, RunError> {
        let world = World::build(scenario)?;
        let config = &scenario.config;
        let channel = Channel::for_scenario(config);
        let devices = Devices::draw(
            channel.params(),
            config.robot.anchors.len(),
            &mut stream_rng(seed, 0, streams::DEVICES),
        );
        let mounts = Mounts::of(scenario);
        let tag_height = config
            .person
            .assumed_tag_height_m
            .unwrap_or(mounts.tag.translation.z);
        let layout = AnchorLayout::new(
            config
                .robot
                .anchors
                .iter()
                .map(|a| Point3::new(a[0], a[1], a[2]))
                .collect(),
        )?;

        let mut sim = Self {
            scenario: scenario.clone(),
            world,
            channel,
            devices,
            mounts,
            estimators: Vec::new(),
            specs: Some(specs.to_vec()),
            channel_rng: stream_rng(seed, 0, streams::CHANNEL),
            dropout_rng: stream_rng(seed, 0, streams::DROPOUTS),
            odometry_rng: stream_rng(seed, 0, streams::ODOMETRY),
            tag_height,
            layout: layout.clone(),
            calibration: Calibration::none(),
            calibration_failure: None,
            range_calibration: None,
            range_calibration_failure: None,
            following: None,
        };

        // A channel too poor to range at the calibration points (SS-TWR with loose crystals gives
        // metres of clock error at 1 m) cannot calibrate: the component-wise method then runs without
        // its bias correction, and the run says so.
        let calibration = match sim.calibrate(&layout, seed) {
            Ok(c) => c,
            Err(RunError::Localize(e)) => {
                sim.calibration_failure = Some(e.to_string());
                Calibration::none()
            }
            Err(e) => return Err(e),
        };
        if sim.scenario.config.calibration.ranges.enabled {
            match sim.calibrate_ranges(&layout, seed) {
                Ok(c) => sim.range_calibration = Some(c),
                Err(RunError::Localize(e)) => sim.range_calibration_failure = Some(e.to_string()),
                Err(e) => return Err(e),
            }
        }
        sim.estimators = build_causal(
            specs,
            &Setup {
                layout: &layout,
                tag_height,
                calibration: &calibration,
                range_calibration: sim.range_calibration.as_ref(),
            },
        )?;
        sim.calibration = calibration;
        sim.layout = layout;
        Ok(sim)
    }

    /// Runs `duration_s` of simulated time, telling `observer` of every exchange and every update.
    // `k` is the slot of the update as much as an index: it sets the exchange time too.
    #[allow(clippy::needless_range_loop)]
    pub fn run(&mut self, duration_s: f64, observer: &mut dyn Observer) -> RunProgress {
        let anchors = self.mounts.anchors.len();
        let ranging = self.scenario.config.ranging.clone();
        let period = 1.0 / ranging.update_rate_hz;
        let slot = ranging.slot_s(anchors);
        let updates = (duration_s / period).floor() as u64;
        let mut frame = RangeFrame::new(0.0, vec![None; anchors]);
        // One update record, refilled in place: the loop allocates nothing per update.
        let mut update = UpdateResult {
            t: 0.0,
            truth_in_robot: Point3::origin(),
            classes: vec![LinkClass::Lost; anchors],
            estimates: vec![None; self.estimators.len()],
            covariances: vec![None; self.estimators.len()],
            odometry: None,
            following: None,
        };
        self.following = self.following_loop();
        frame.times = vec![0.0; anchors];
        frame.levels = vec![None; anchors];
        // Odometry spans from the previous frame's last exchange to this one's.
        let mut odometry_from = (self.world.time(), self.world.world_from_robot());
        for u in 0..updates {
            if !observer.keep_going() {
                return RunProgress {
                    updates: u,
                    planned: updates,
                };
            }
            let start = u as f64 * period;
            for k in 0..anchors {
                let t = start + k as f64 * slot;
                self.world.advance_to(t);
                if let Some(f) = &mut self.following {
                    f.step(&mut self.world, t);
                }
                let world_from_robot = self.world.world_from_robot();
                let poses = LinkPoses {
                    anchor: world_from_robot * self.mounts.anchors[k],
                    tag: self.world.world_from_person() * self.mounts.tag,
                };
                let mut outcome = self.channel.exchange(
                    &self.world,
                    k,
                    &poses,
                    t,
                    &mut self.devices,
                    &mut self.channel_rng,
                );
                // Losses the channel does not model (interference, collisions); drawn for every exchange
                // so the stream does not depend on the channel's outcome.
                let drop: f64 = self.dropout_rng.random();
                if drop < ranging.dropout_probability && outcome.range_m.is_some() {
                    self.devices.forget_last_report(k);
                    outcome.range_m = None;
                    outcome.class = LinkClass::Lost;
                    outcome.components = Default::default();
                    outcome.levels = None;
                }
                frame.t = t;
                frame.times[k] = t;
                frame.ranges[k] = outcome.range_m;
                frame.levels[k] = outcome.levels;
                update.classes[k] = outcome.class;
                observer.link(&outcome, &poses);
            }
            let robot_from_world = self.world.world_from_robot().inverse();
            let tag_world = self.world.world_from_person() * self.mounts.tag;
            let truth_in_robot = robot_from_world * Point3::from(tag_world.translation.vector);
            let odometry = self.odometry(odometry_from, frame.t);
            odometry_from = (frame.t, self.world.world_from_robot());
            for ((slot, covariance), e) in update
                .estimates
                .iter_mut()
                .zip(&mut update.covariances)
                .zip(&mut self.estimators)
            {
                if let Some(o) = &odometry {
                    // A valid increment (t1 > t0, finite) is never refused.
                    let _ = e.estimator.odometry(o);
                }
                let estimate = e.estimator.estimate(&frame).ok();
                *slot = estimate.map(|est| est.position);
                *covariance = estimate.and_then(|est| est.covariance);
            }
            update.t = frame.t;
            update.truth_in_robot = truth_in_robot;
            update.odometry = odometry;
            if let Some(f) = &mut self.following {
                let truth = Point2::new(truth_in_robot.x, truth_in_robot.y);
                let target = match f.driver() {
                    Driver::Truth => Some(truth),
                    Driver::Estimator(i) => update
                        .estimates
                        .get(i)
                        .copied()
                        .flatten()
                        .map(|p| Point2::new(p.x, p.y)),
                };
                f.tick(&self.world, frame.t, target);
                update.following = Some(f.sample(truth, target.is_some()));
            }
            observer.update(&update, &self.world);
        }
        RunProgress {
            updates,
            planned: updates,
        }
    }

    /// The following loop of this run, if the robot follows: driven by the world's named estimator
    /// (or the truth), ticking at its rate from the world's present time. An estimator set in code
    /// that does not have the name drives nothing: the robot then stands (and every update is lost).
    fn following_loop(&self) -> Option<Following> {
        let config = self.scenario.config.robot.follow.as_ref()?;
        let names = self.method_names();
        let driver = Following::driver_named(&config.estimator, &names);
        let rate = config
            .rate_hz
            .unwrap_or(self.scenario.config.ranging.update_rate_hz);
        let t0 = self.world.time();
        Some(Following::new(
            config,
            driver.unwrap_or(Driver::Estimator(usize::MAX)),
            rate,
            t0,
        ))
    }

    /// The name of what drives a following robot, `None` if it does not follow.
    pub fn follower(&self) -> Option<&str> {
        self.scenario
            .config
            .robot
            .follow
            .as_ref()
            .map(|f| f.estimator.as_str())
    }

    /// The robot's measured motion from `from` (time, world_from_robot) to now (time `t`), with the
    /// noise of [`odometry_noise`]; `None` when no time passed. Draws from its own stream whatever the
    /// estimators are, so adding or removing one changes no other output.
    fn odometry(&mut self, from: (f64, Isometry3<f64>), t: f64) -> Option<Odometry> {
        let (t0, pose0) = from;
        let delta = pose0.inverse() * self.world.world_from_robot();
        let dyaw = delta.rotation.euler_angles().2;
        let n: [f64; 3] = std::array::from_fn(|_| StandardNormal.sample(&mut self.odometry_rng));
        let (dx, dy) = (delta.translation.x, delta.translation.y);
        let dt = t - t0;
        if !(dt > 0.0) {
            return None;
        }
        let scale = 1.0 + odometry_noise::DISTANCE_FRACTION * n[0];
        Some(Odometry {
            t0,
            t1: t,
            dx: dx * scale,
            dy: dy * scale,
            dyaw: dyaw * (1.0 + odometry_noise::YAW_SCALE_FRACTION * n[1])
                + odometry_noise::YAW_RATE_SD * dt * n[2],
        })
    }

    /// Replaces the estimators with `estimators` (for instance a library user's own `impl Estimator`
    /// beside built-in ones); build them on [`Simulation::layout`], [`Simulation::assumed_tag_height`]
    /// and [`Simulation::calibration`]. Names must be valid ([`uwb_localize::registry::check_name`])
    /// and unique.
    ///
    /// ```
    /// use uwb_localize::{Estimate, Estimator, LeastSquares, LocalizeError, RangeFrame};
    /// use uwb_sim::run::{NamedEstimator, RunReport, Simulation};
    /// use uwb_sim::scenario::Scenario;
    ///
    /// /// A user's estimator: LS with its fix pulled halfway towards the robot.
    /// struct Halfway(LeastSquares);
    /// impl Estimator for Halfway {
    ///     fn estimate(&mut self, frame: &RangeFrame) -> Result<Estimate, LocalizeError> {
    ///         let mut e = self.0.estimate(frame)?;
    ///         e.position.x *= 0.5;
    ///         e.position.y *= 0.5;
    ///         Ok(e)
    ///     }
    /// }
    ///
    /// let scenario = Scenario::load("../worlds/hall_follow.toml".as_ref())?;
    /// let mut sim = Simulation::new(&scenario, 1)?;
    /// let ls = LeastSquares::planar(sim.layout().clone(), sim.assumed_tag_height())?;
    /// sim.set_estimators(vec![NamedEstimator::new("halfway", Box::new(Halfway(ls)))])?;
    /// let mut report = RunReport::for_methods(sim.method_names());
    /// sim.run(5.0, &mut report);
    /// assert_eq!(report.methods(), ["halfway"]);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn set_estimators(&mut self, estimators: Vec<NamedEstimator>) -> Result<(), LocalizeError> {
        for (i, e) in estimators.iter().enumerate() {
            uwb_localize::registry::check_name(&e.name)?;
            if estimators[..i].iter().any(|o| o.name == e.name) {
                return Err(LocalizeError::InvalidParameter {
                    name: "estimators",
                    reason: format!("{:?} is named twice", e.name),
                });
            }
        }
        self.estimators = estimators;
        self.specs = None;
        Ok(())
    }

    /// The specs the estimators were built from; `None` after [`Simulation::set_estimators`].
    pub fn estimator_specs(&self) -> Option<&[EstimatorSpec]> {
        self.specs.as_deref()
    }

    /// The estimators' names, in the order of [`UpdateResult::estimates`].
    pub fn method_names(&self) -> Vec<String> {
        self.estimators.iter().map(|e| e.name.clone()).collect()
    }

    /// The world (as it is after the last update run).
    pub fn world(&self) -> &World {
        &self.world
    }

    /// robot_from_anchor_antenna of each anchor.
    pub fn robot_from_anchors(&self) -> &[Isometry3<f64>] {
        &self.mounts.anchors
    }

    /// The anchor layout the estimators use (robot frame).
    pub fn layout(&self) -> &AnchorLayout {
        &self.layout
    }

    /// Why the initial calibration failed, if it did (the component-wise method then runs without its
    /// bias correction).
    pub fn calibration_failure(&self) -> Option<&str> {
        self.calibration_failure.as_deref()
    }

    /// The component-wise method's initial calibration for this run's devices.
    pub fn calibration(&self) -> &Calibration {
        &self.calibration
    }

    /// The per-anchor range calibration of this run's devices (`None` when disabled or failed).
    pub fn range_calibration(&self) -> Option<&RangeCalibration> {
        self.range_calibration.as_ref()
    }

    /// Why the range calibration failed, if it did (the estimators then use raw ranges).
    pub fn range_calibration_failure(&self) -> Option<&str> {
        self.range_calibration_failure.as_deref()
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The tag height the 2-D estimators assume, m.
    pub fn assumed_tag_height(&self) -> f64 {
        self.tag_height
    }
}
