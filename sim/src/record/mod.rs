//! MCAP recordings for Foxglove (DESIGN §6): ground truth, ranges, link classes, the scene and every
//! estimate, with the world file and seed inside so a recording reproduces itself.
//!
//! Written with the `mcap` crate (chunked, zstd, message and chunk indexes, statistics, summary) and
//! Foxglove's well-known protobuf schemas from the `foxglove` crate. `log_time` = `publish_time` =
//! simulated time in ns. The file is written as `<out>.partial` and renamed to `<out>` only once its
//! summary is written: a file with the final name is always complete. An interrupted run finishes its
//! partial file cleanly (SIGINT); one that is killed leaves the chunks written so far, which
//! [`read::Recording::open`] reads back.

pub(crate) mod convert;
pub(crate) mod encode;
#[cfg(feature = "live")]
pub mod live;
pub mod read;
mod scene;
mod sink;
pub mod topics;
pub(crate) mod uncertainty;
mod wire;

use std::path::{Path, PathBuf};

use foxglove::messages as fg;
use nalgebra::Isometry3;

use crate::channel::materials::MaterialTable;
use crate::channel::{LinkClass, LinkOutcome, LinkPoses};
use crate::run::{Observer, RunProgress, Simulation, UpdateResult};
use crate::world::{ObjectKind, World};
use encode::{MethodOrder, Poses, Stamp, UpdateEncoder, errors_json, pose_in_frame, ranges_json};
use topics::frames;
use uncertainty::UncertaintyEncoder;

pub use sink::{McapSink, partial_path};

/// Why a recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The file could not be created, written or renamed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A Foxglove type came without its schema.
    #[error("no schema for topic {0}")]
    Schema(String),
    /// The MCAP writer refused a record.
    #[error("{path}: MCAP: {source}")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// Why.
        source: mcap::McapError,
    },
}

/// How a recording was made, stored in its `uwbsim` metadata record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingInfo {
    /// The command line that made it.
    pub command_line: String,
    /// Run seed.
    pub seed: u64,
    /// The world file's path as given.
    pub world_file: String,
    /// The world file's text.
    pub world_text: String,
    /// Simulated seconds asked for.
    pub duration_s: f64,
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingSummary {
    /// Where it is.
    pub path: PathBuf,
    /// Messages written.
    pub messages: u64,
    /// File size, bytes.
    pub bytes: u64,
}

/// Channel ids, by topic.
#[derive(Debug, Clone)]
struct Channels {
    tf: u16,
    scene_dynamic: u16,
    scene_links: u16,
    scene_uncertainty: u16,
    truth: u16,
    ranges: u16,
    errors: u16,
    odometry: u16,
    /// `/uwb/cir`, where the CIR is on.
    cir: Option<u16>,
    estimates: Vec<u16>,
    /// A following robot's topics.
    follow: Option<FollowChannels>,
}

/// Channel ids of a following robot's topics.
#[derive(Debug, Clone, Copy)]
struct FollowChannels {
    setpoint: u16,
    robot: u16,
    command: u16,
    metrics: u16,
}

/// Writes a run to MCAP as it happens. Use it as the run's [`Observer`], then [`Recorder::finish`]
/// (or [`Recorder::finish_partial`] when the run was interrupted).
pub struct Recorder {
    sink: McapSink,
    channels: Channels,
    encoder: UpdateEncoder,
    materials: MaterialTable,
    /// The latest exchange of each anchor, until the update that uses it.
    links: Vec<Option<(LinkOutcome, LinkPoses)>>,
    /// This update's exchanges, in anchor order (kept to reuse its memory).
    update_links: Vec<(LinkOutcome, LinkPoses)>,
    pedestrians: usize,
    /// world_from_pedestrian_i of this update (kept to reuse its memory).
    pedestrian_poses: Vec<(usize, Isometry3<f64>)>,
    /// `/metrics/error`'s order of the estimators.
    methods: MethodOrder,
    uncertainty: UncertaintyEncoder,
    last_t: f64,
    error: Option<RecordError>,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("sink", &self.sink)
            .finish_non_exhaustive()
    }
}

impl Recorder {
    /// Starts recording `sim` to `target` (written as `target.partial` until finished): the metadata and
    /// the static scene go in first.
    pub fn create(
        target: &Path,
        sim: &Simulation,
        info: &RecordingInfo,
    ) -> Result<Self, RecordError> {
        Self::with_sink(McapSink::create(target)?, sim, info)
    }

    /// Starts recording `sim` into `sink` (a file, or a live server with or without one).
    pub fn with_sink(
        mut sink: McapSink,
        sim: &Simulation,
        info: &RecordingInfo,
    ) -> Result<Self, RecordError> {
        let tf = sink.protobuf_channel::<fg::FrameTransforms>(topics::TF)?;
        let scene_static = sink.protobuf_channel::<fg::SceneUpdate>(topics::SCENE_STATIC)?;
        let scene_dynamic = sink.protobuf_channel::<fg::SceneUpdate>(topics::SCENE_DYNAMIC)?;
        let scene_links = sink.protobuf_channel::<fg::SceneUpdate>(topics::SCENE_LINKS)?;
        let scene_uncertainty =
            sink.protobuf_channel::<fg::SceneUpdate>(topics::SCENE_UNCERTAINTY)?;
        let truth = sink.protobuf_channel::<fg::PoseInFrame>(topics::TRUTH_TAG)?;
        let methods = sim.method_names();
        let estimates = methods
            .iter()
            .map(|m| sink.protobuf_channel::<fg::PoseInFrame>(&topics::estimate(m)))
            .collect::<Result<Vec<_>, _>>()?;
        let ranges =
            sink.json_channel(topics::RANGES, "uwbsim.Ranges", &topics::ranges_schema())?;
        let errors = sink.json_channel(
            topics::ERRORS,
            "uwbsim.Errors",
            &topics::errors_schema(&methods),
        )?;
        let odometry = sink.json_channel(
            topics::ODOMETRY,
            "uwbsim.Odometry",
            &topics::odometry_schema(),
        )?;
        let cir = match sim.scenario().config.channel.cir.filter(|c| c.enabled) {
            Some(_) => Some(sink.json_channel(topics::CIR, "uwbsim.Cir", &topics::cir_schema())?),
            None => None,
        };
        let follow = match sim.follower() {
            Some(_) => Some(FollowChannels {
                setpoint: sink.protobuf_channel::<fg::PoseInFrame>(topics::FOLLOW_SETPOINT)?,
                robot: sink.protobuf_channel::<fg::PoseInFrame>(topics::FOLLOW_ROBOT)?,
                command: sink.json_channel(
                    topics::FOLLOW_COMMAND,
                    "uwbsim.FollowCommand",
                    &topics::follow_command_schema(),
                )?,
                metrics: sink.json_channel(
                    topics::FOLLOW_METRICS,
                    "uwbsim.FollowMetrics",
                    &topics::follow_metrics_schema(),
                )?,
            }),
            None => None,
        };

        let layout_json: Vec<[f64; 3]> = sim
            .layout()
            .anchors()
            .iter()
            .map(|p| [p.x, p.y, p.z])
            .collect();
        let calibration = serde_json::to_string(sim.calibration()).unwrap_or_default();
        sink.metadata(
            topics::metadata::RUN,
            &[
                ("version", env!("CARGO_PKG_VERSION").to_string()),
                ("command_line", info.command_line.clone()),
                ("seed", info.seed.to_string()),
                ("world_file", info.world_file.clone()),
                ("world_text", info.world_text.clone()),
                ("duration_s", info.duration_s.to_string()),
            ],
        )?;
        sink.metadata(
            topics::metadata::LOCALIZER,
            &[
                ("anchors_json", serde_json::json!(layout_json).to_string()),
                ("tag_height_m", sim.assumed_tag_height().to_string()),
                ("calibration_json", calibration),
                (
                    "range_calibration_json",
                    sim.range_calibration()
                        .and_then(|c| serde_json::to_string(c).ok())
                        .unwrap_or_default(),
                ),
                ("estimators", methods.join(",")),
                (
                    "estimators_json",
                    sim.estimator_specs()
                        .and_then(|s| serde_json::to_string(s).ok())
                        .unwrap_or_default(),
                ),
            ],
        )?;

        let anchors = sim.layout().len();
        let pedestrians = sim.scenario().config.pedestrians.len();

        let world = sim.world();
        let statics = world.colliders_where(|o| matches!(o.kind, ObjectKind::Obstacle(_)));
        let static_scene = fg::SceneUpdate {
            deletions: Vec::new(),
            entities: scene::entities(world, &statics, 0.0, |_| scene::EntityFrame {
                frame: frames::WORLD.into(),
                frame_from_world: Isometry3::identity(),
            }),
        };
        sink.write_protobuf(scene_static, 0.0, &static_scene)?;
        let moving = world.colliders_where(|o| !matches!(o.kind, ObjectKind::Obstacle(_)));
        let frame_of = |kind: ObjectKind| {
            let (frame, world_from_frame) = match kind {
                ObjectKind::Robot => (frames::BASE_LINK.to_string(), world.world_from_robot()),
                ObjectKind::Pedestrian(i) => (
                    frames::pedestrian(i),
                    world
                        .world_from_pedestrian(i)
                        .unwrap_or_else(Isometry3::identity),
                ),
                ObjectKind::Person | ObjectKind::Obstacle(_) => {
                    (frames::PERSON.to_string(), world.world_from_person())
                }
            };
            scene::EntityFrame {
                frame,
                frame_from_world: world_from_frame.inverse(),
            }
        };
        // Frame-locked to frames `/tf` moves: only their stamps change from update to update.
        let dynamic = scene::entities(world, &moving, 0.0, frame_of);

        Ok(Self {
            sink,
            channels: Channels {
                tf,
                scene_dynamic,
                scene_links,
                scene_uncertainty,
                truth,
                ranges,
                errors,
                odometry,
                cir,
                estimates,
                follow,
            },
            encoder: UpdateEncoder::new(sim.robot_from_anchors(), pedestrians, &dynamic),
            materials: sim.scenario().materials.clone(),
            links: vec![None; anchors],
            update_links: Vec::with_capacity(anchors),
            pedestrians,
            pedestrian_poses: Vec::new(),
            methods: MethodOrder::new(&methods),
            uncertainty: UncertaintyEncoder::new(&methods),
            last_t: 0.0,
            error: None,
        })
    }

    fn write_update(&mut self, u: &UpdateResult, world: &World) -> Result<(), RecordError> {
        let t = u.t;
        self.last_t = t;
        self.update_links.clear();
        self.update_links
            .extend(self.links.iter_mut().filter_map(Option::take));
        let links = &self.update_links;
        self.pedestrian_poses.clear();
        self.pedestrian_poses.extend(
            (0..self.pedestrians).filter_map(|i| world.world_from_pedestrian(i).map(|p| (i, p))),
        );
        let poses = Poses {
            robot: world.world_from_robot(),
            person: world.world_from_person(),
            tag: links
                .iter()
                .max_by(|a, b| a.0.t.total_cmp(&b.0.t))
                .map_or(world.world_from_person(), |(_, p)| p.tag),
            pedestrians: &self.pedestrian_poses,
        };
        let (sink, c, encoder) = (&mut self.sink, &self.channels, &mut self.encoder);
        let stamp = &Stamp::of(t);

        sink.write_with(c.tf, t, |b| encoder.tf(b, stamp, &poses))?;
        // Scene: what moves (frame-locked, so the same bytes but for the stamps), and the links.
        sink.write_with(c.scene_dynamic, t, |b| encoder.scene_dynamic(b, stamp))?;
        sink.write_with(c.scene_links, t, |b| encoder.scene_links(b, stamp, links))?;
        let ellipses = &mut self.uncertainty;
        if ellipses.has_news(&u.covariances) {
            sink.write_with(c.scene_uncertainty, t, |b| {
                ellipses.encode(b, stamp, &u.estimates, &u.covariances);
            })?;
        }
        // Truth and estimates, in base_link.
        sink.write_with(c.truth, t, |b| {
            pose_in_frame(b, stamp, frames::BASE_LINK, &u.truth_in_robot)
        })?;
        for (estimate, &channel) in u.estimates.iter().zip(&c.estimates) {
            if let Some(p) = estimate {
                sink.write_with(channel, t, |b| {
                    pose_in_frame(b, stamp, frames::BASE_LINK, p)
                })?;
            }
        }
        // JSON series.
        sink.write_with(c.ranges, t, |b| ranges_json(b, t, links, &self.materials))?;
        let group = group_of(&u.classes);
        sink.write_with(c.errors, t, |b| {
            errors_json(b, t, &u.truth_in_robot, group, &self.methods, &u.estimates)
        })?;
        if let Some(o) = &u.odometry {
            let message = topics::OdometryMessage {
                t_s: o.t1,
                t0_s: o.t0,
                dx_m: o.dx,
                dy_m: o.dy,
                dyaw_rad: o.dyaw,
            };
            sink.write_with(c.odometry, t, |b| {
                // A struct of five finite numbers always serializes.
                let _ = serde_json::to_writer(&mut *b, &message);
            })?;
        }
        if let Some(channel) = c.cir {
            // One entry per anchor in order, so `anchors[i]` is anchor i (empty where it has no CIR).
            let message = topics::CirMessage {
                t_s: t,
                anchors: (0..self.links.len())
                    .map(|i| {
                        let link = links.iter().map(|(l, _)| l).find(|l| l.anchor == i);
                        let cir = link.and_then(|l| l.cir.as_deref());
                        let d = cir.map(|c| c.diagnostics);
                        topics::CirAnchorMessage {
                            anchor: i,
                            t_s: link.map_or(t, |l| l.t),
                            class: link.map_or("none", |l| l.class.name()).to_string(),
                            fp_index: d.map_or(0.0, |d| d.fp_index),
                            fp_ampl: d.map_or([0.0; 3], |d| d.fp_ampl),
                            cir_power: d.map_or(0.0, |d| d.cir_power),
                            rxpacc: d.map_or(0, |d| d.rxpacc),
                            std_noise: d.map_or(0.0, |d| d.std_noise),
                            rx_dbm: d.map_or(0.0, |d| d.levels.rx_dbm),
                            fp_dbm: d.map_or(0.0, |d| d.levels.fp_dbm),
                            first_tap: crate::channel::cir::WINDOW_START,
                            magnitude: cir.map_or(Vec::new(), |c| {
                                c.taps.iter().map(|[re, im]| re.hypot(*im)).collect()
                            }),
                        }
                    })
                    .collect(),
            };
            sink.write_with(channel, t, |b| {
                // Finite numbers and strings always serialize.
                let _ = serde_json::to_writer(&mut *b, &message);
            })?;
        }
        if let (Some(fc), Some(f)) = (c.follow, &u.following) {
            let setpoint = nalgebra::Point3::new(f.setpoint.x, f.setpoint.y, u.truth_in_robot.z);
            sink.write_with(fc.setpoint, t, |b| {
                pose_in_frame(b, stamp, frames::BASE_LINK, &setpoint)
            })?;
            let robot = nalgebra::Point3::from(poses.robot.translation.vector);
            sink.write_with(fc.robot, t, |b| {
                pose_in_frame(b, stamp, frames::WORLD, &robot)
            })?;
            let command = topics::FollowCommandMessage {
                t_s: t,
                v_mps: f.command.v_mps,
                w_radps: f.command.w_radps,
            };
            // Structs of finite numbers always serialize.
            sink.write_with(fc.command, t, |b| {
                let _ = serde_json::to_writer(&mut *b, &command);
            })?;
            let metrics = topics::FollowMetricsMessage {
                t_s: t,
                distance_error_m: f.distance_error_m,
                bearing_error_deg: f.bearing_error_rad.to_degrees(),
                lost: f.lost,
                contacts: f.contacts,
                path_length_m: f.path_length_m,
            };
            sink.write_with(fc.metrics, t, |b| {
                let _ = serde_json::to_writer(&mut *b, &metrics);
            })?;
        }
        Ok(())
    }

    /// True if this recorder writes a file (false: it only feeds a live server).
    pub fn writes_file(&self) -> bool {
        self.sink.writes_file()
    }

    /// The first error met while recording, if any (the run goes on without the recording).
    pub fn error(&self) -> Option<&RecordError> {
        self.error.as_ref()
    }

    fn end(mut self, progress: RunProgress) -> Result<McapSink, RecordError> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.sink.metadata(
            topics::metadata::END,
            &[
                ("complete", progress.completed().to_string()),
                ("updates", progress.updates.to_string()),
                ("planned_updates", progress.planned.to_string()),
                ("last_update_s", self.last_t.to_string()),
            ],
        )?;
        Ok(self.sink)
    }

    /// Writes the summary and gives the file its final name.
    pub fn finish(self, progress: RunProgress) -> Result<RecordingSummary, RecordError> {
        self.end(progress)?.finish()
    }

    /// For an interrupted run: writes the summary (marked incomplete) but keeps the `.partial` name.
    pub fn finish_partial(self, progress: RunProgress) -> Result<RecordingSummary, RecordError> {
        self.end(progress)?.finish_partial()
    }
}

/// The frame group of an update's link classes, as `/metrics/error` names it.
pub fn group_of(classes: &[LinkClass]) -> &'static str {
    if classes.iter().all(|c| *c == LinkClass::Los) {
        "all_los"
    } else if classes.iter().any(|c| c.is_nlos()) {
        "any_nlos"
    } else {
        "other"
    }
}

impl Observer for Recorder {
    fn link(&mut self, link: &LinkOutcome, poses: &LinkPoses) {
        if let Some(slot) = self.links.get_mut(link.anchor) {
            *slot = Some((link.clone(), *poses));
        }
    }

    fn update(&mut self, update: &UpdateResult, world: &World) {
        if self.error.is_none()
            && let Err(e) = self.write_update(update, world)
        {
            self.error = Some(e);
        }
        #[cfg(feature = "live")]
        if let Some(live) = self.sink.live_mut() {
            live.advance(update.t);
        }
    }

    fn keep_going(&self) -> bool {
        self.error.is_none()
    }
}
