//! The messages of one update, encoded straight into the sink's buffer with the writers of
//! [`super::wire`]; what never changes between updates (the anchors' mounts, the frame-locked bodies)
//! is encoded once. The protobuf bytes are those prost gives for the Foxglove types, and the JSON reads
//! back as [`super::topics`]' messages: the tests below compare them on real runs.

use foxglove::messages as fg;
use nalgebra::{Isometry3, Point3, UnitQuaternion};
use prost::Message;

use super::convert::nanos;
use super::scene::class_color;
use super::topics::frames;
use super::wire::{Json, Proto};
use crate::channel::materials::MaterialTable;
use crate::channel::{LinkClass, LinkOutcome, LinkPoses};

/// The fields of the foxglove.Timestamp { sec = 1, nsec = 2 } of a simulated time, encoded once for
/// the dozens of stamps of an update.
#[derive(Debug, Clone, Copy)]
pub struct Stamp {
    bytes: [u8; 12],
    len: usize,
}

impl Stamp {
    /// The stamp of simulated time `t_s`.
    pub fn of(t_s: f64) -> Self {
        let ns = nanos(t_s);
        let sec = u32::try_from(ns / 1_000_000_000).unwrap_or(u32::MAX);
        let nsec = (ns % 1_000_000_000) as u32;
        let mut fields = Vec::with_capacity(12);
        let p = &mut Proto(&mut fields);
        p.uint32(1, sec);
        p.uint32(2, nsec);
        let mut bytes = [0; 12];
        bytes[..fields.len()].copy_from_slice(&fields);
        Self {
            bytes,
            len: fields.len(),
        }
    }

    /// As message field `field`.
    pub(super) fn write(&self, p: &mut Proto<'_>, field: u8) {
        p.message(field, |p| p.encoded(&self.bytes[..self.len]));
    }
}

/// foxglove.Vector3 and foxglove.Point3 { x = 1, y = 2, z = 3 }.
pub(super) fn xyz(p: &mut Proto<'_>, field: u8, x: f64, y: f64, z: f64) {
    p.message(field, |p| {
        p.double(1, x);
        p.double(2, y);
        p.double(3, z);
    });
}

/// foxglove.Quaternion { x = 1, y = 2, z = 3, w = 4 }.
fn quaternion(p: &mut Proto<'_>, field: u8, q: &UnitQuaternion<f64>) {
    p.message(field, |p| {
        p.double(1, q.i);
        p.double(2, q.j);
        p.double(3, q.k);
        p.double(4, q.w);
    });
}

/// foxglove.Pose { position = 1, orientation = 2 }.
pub(super) fn pose(p: &mut Proto<'_>, field: u8, iso: &Isometry3<f64>) {
    p.message(field, |p| {
        let v = &iso.translation.vector;
        xyz(p, 1, v.x, v.y, v.z);
        quaternion(p, 2, &iso.rotation);
    });
}

/// foxglove.Color { r = 1, g = 2, b = 3, a = 4 }.
pub(super) fn color(p: &mut Proto<'_>, field: u8, c: &fg::Color) {
    p.message(field, |p| {
        p.double(1, c.r);
        p.double(2, c.g);
        p.double(3, c.b);
        p.double(4, c.a);
    });
}

/// foxglove.FrameTransform { timestamp = 1, parent_frame_id = 2, child_frame_id = 3,
/// translation = 4, rotation = 5 }.
fn frame_transform(
    p: &mut Proto<'_>,
    field: u8,
    stamp: &Stamp,
    parent: &str,
    child: &str,
    parent_from_child: &Isometry3<f64>,
) {
    p.message(field, |p| {
        stamp.write(p, 1);
        p.string(2, parent);
        p.string(3, child);
        let v = &parent_from_child.translation.vector;
        xyz(p, 4, v.x, v.y, v.z);
        quaternion(p, 5, &parent_from_child.rotation);
    });
}

/// A foxglove.PoseInFrame { timestamp = 1, frame_id = 2, pose = 3 }: a position in `frame`.
pub fn pose_in_frame(out: &mut Vec<u8>, stamp: &Stamp, frame: &str, position: &Point3<f64>) {
    let p = &mut Proto(out);
    stamp.write(p, 1);
    p.string(2, frame);
    pose(
        p,
        3,
        &Isometry3::translation(position.x, position.y, position.z),
    );
}

/// The label of a link's line: `A0 2.37 m los`, or `A0 lost`.
pub fn link_label(out: &mut String, link: &LinkOutcome) {
    out.clear();
    out.push('A');
    out.push_str(itoa::Buffer::new().format(link.anchor));
    let Some(r) = link.range_m else {
        out.push_str(" lost");
        return;
    };
    out.push(' ');
    // Centimetres as an integer: the same digits as `{:.2}` but for exact ties, at a tenth of its cost.
    let cm = (r * 100.0).round();
    if cm.abs() < 1e15 {
        if cm < 0.0 {
            out.push('-');
        }
        let cm = cm.abs() as u64;
        out.push_str(itoa::Buffer::new().format(cm / 100));
        out.push('.');
        let rest = cm % 100;
        if rest < 10 {
            out.push('0');
        }
        out.push_str(itoa::Buffer::new().format(rest));
    } else {
        out.push_str(&format!("{r:.2}"));
    }
    out.push_str(" m ");
    out.push_str(link.class.name());
}

/// The estimators of a run in the order `/metrics/error` writes them: by name, as the message's map
/// ([`super::topics::ErrorMessage::methods`]) does.
#[derive(Debug, Clone)]
pub struct MethodOrder(Vec<(usize, String)>);

impl MethodOrder {
    /// For estimates that come in the order of `methods`.
    pub fn new<S: AsRef<str>>(methods: &[S]) -> Self {
        let mut by_name: Vec<_> = methods
            .iter()
            .map(|m| m.as_ref().to_string())
            .enumerate()
            .collect();
        by_name.sort_by(|a, b| a.1.cmp(&b.1));
        Self(by_name)
    }
}

/// A `/metrics/error` message ([`super::topics::ErrorMessage`]): `estimates` in base_link, in the
/// order `methods` was made for.
pub fn errors_json(
    out: &mut Vec<u8>,
    t_s: f64,
    truth: &Point3<f64>,
    group: &str,
    methods: &MethodOrder,
    estimates: &[Option<Point3<f64>>],
) {
    let j = &mut Json(out);
    j.raw("{\"t_s\":");
    j.number(t_s);
    j.raw(",\"truth_m\":{\"x\":");
    j.number(truth.x);
    j.raw(",\"y\":");
    j.number(truth.y);
    j.raw(",\"z\":");
    j.number(truth.z);
    j.raw("},\"group\":");
    j.string(group);
    j.raw(",\"methods\":{");
    for (k, (i, name)) in methods.0.iter().enumerate() {
        let i = *i;
        if k > 0 {
            j.raw(",");
        }
        j.string(name);
        j.raw(":{");
        if let Some(e) = estimates.get(i).copied().flatten() {
            j.raw("\"error_m\":");
            j.number((e.xy() - truth.xy()).norm());
            j.raw(",\"x_m\":");
            j.number(e.x);
            j.raw(",\"y_m\":");
            j.number(e.y);
        }
        j.raw("}");
    }
    j.raw("}}");
}

/// The error components are recorded at 1 µm: far below what any part means physically (the
/// timestamp tick alone is 4.7 mm), which halves the bytes of `/uwb/ranges`. Ranges keep full
/// precision (replay reproduces a run from them).
const COMPONENT_DECIMALS: usize = 6;
/// The first-path power is recorded at 0.01 dB.
const POWER_DECIMALS: usize = 2;

/// One anchor's entry of `/uwb/ranges` ([`super::topics::AnchorRange`]).
fn anchor_json(j: &mut Json<'_>, l: &LinkOutcome, materials: &MaterialTable) {
    j.raw("{\"anchor\":");
    j.integer(l.anchor);
    j.raw(",\"t_s\":");
    j.number(l.t);
    if let Some(r) = l.range_m {
        j.raw(",\"range_m\":");
        j.number(r);
    }
    j.raw(",\"true_range_m\":");
    j.number(l.true_range_m);
    j.raw(",\"class\":");
    j.string(l.class.name());
    if let Some(r) = l.range_m {
        j.raw(",\"error_m\":");
        j.number(r - l.true_range_m);
    }
    j.raw(",\"components\":{");
    for (i, (name, v)) in l.components.fields().iter().enumerate() {
        j.raw(if i == 0 { "\"" } else { ",\"" });
        j.raw(name);
        j.raw("\":");
        j.fixed(*v, COMPONENT_DECIMALS);
    }
    j.raw("}");
    if l.first_path_power_dbm.is_finite() {
        j.raw(",\"first_path_power_dbm\":");
        j.fixed(l.first_path_power_dbm, POWER_DECIMALS);
    }
    if let Some(levels) = l.levels {
        // At full precision: the estimators correct each range by its level, and a replay must see
        // what the run saw.
        j.raw(",\"rx_level_dbm\":");
        j.number(levels.rx_dbm);
        j.raw(",\"fp_level_dbm\":");
        j.number(levels.fp_dbm);
    }
    j.raw(",\"path_length_m\":");
    j.number(l.path_length_m);
    j.raw(",\"crossed\":[");
    for (i, (m, t)) in l.crossed.iter().enumerate() {
        j.raw(if i == 0 {
            "{\"material\":"
        } else {
            ",{\"material\":"
        });
        j.string(&materials.get(*m).name);
        j.raw(",\"thickness_m\":");
        j.number(*t);
        j.raw("}");
    }
    j.raw("]}");
}

/// A `/uwb/ranges` message ([`super::topics::RangesMessage`]).
pub fn ranges_json(
    out: &mut Vec<u8>,
    t_s: f64,
    links: &[(LinkOutcome, LinkPoses)],
    materials: &MaterialTable,
) {
    let j = &mut Json(out);
    j.raw("{\"t_s\":");
    j.number(t_s);
    j.raw(",\"anchors\":[");
    for (i, (l, _)) in links.iter().enumerate() {
        if i > 0 {
            j.raw(",");
        }
        anchor_json(j, l, materials);
    }
    j.raw("]}");
}

/// foxglove.SceneEntity `link/<anchor>` { timestamp = 1, frame_id = 2, id = 3, lines = 11,
/// texts = 13 }: the line from the anchor's antenna to the tag's, and the label at its middle.
fn link_entity(
    p: &mut Proto<'_>,
    stamp: &Stamp,
    id: &str,
    label: &str,
    link: &LinkOutcome,
    poses: &LinkPoses,
) {
    let a = poses.anchor.translation.vector;
    let b = poses.tag.translation.vector;
    let c = class_color(link.class);
    p.message(2, |p| {
        stamp.write(p, 1);
        p.string(2, frames::WORLD);
        p.string(3, id);
        // foxglove.LinePrimitive { type = 1, pose = 2, thickness = 3, points = 5, color = 6 }.
        p.message(11, |p| {
            p.enumeration(1, fg::line_primitive::Type::LineList as u32);
            pose(p, 2, &Isometry3::identity());
            p.double(
                3,
                if link.class == LinkClass::Lost {
                    0.01
                } else {
                    0.03
                },
            );
            xyz(p, 5, a.x, a.y, a.z);
            xyz(p, 5, b.x, b.y, b.z);
            color(p, 6, &c);
        });
        // foxglove.TextPrimitive { pose = 1, billboard = 2, font_size = 3, scale_invariant = 4,
        // color = 5, text = 6 }.
        let middle = (a + b) / 2.0;
        p.message(13, |p| {
            pose(
                p,
                1,
                &Isometry3::translation(middle.x, middle.y, middle.z + 0.1),
            );
            p.bool(2, true);
            p.double(3, 12.0);
            p.bool(4, true);
            color(p, 5, &c);
            p.string(6, label);
        });
    });
}

/// What an update's transforms need from the world at that instant.
#[derive(Debug, Clone, Copy)]
pub struct Poses<'a> {
    /// world_from_robot.
    pub robot: Isometry3<f64>,
    /// world_from_person.
    pub person: Isometry3<f64>,
    /// world_from_tag at the update's last exchange.
    pub tag: Isometry3<f64>,
    /// world_from_pedestrian_i, for those still walking.
    pub pedestrians: &'a [(usize, Isometry3<f64>)],
}

/// Encodes every update of a run; holds what is the same in all of them.
#[derive(Debug, Clone)]
pub struct UpdateEncoder {
    /// foxglove.FrameTransform base_link→anchor_i without its timestamp (fields 2…5).
    anchor_mounts: Vec<Vec<u8>>,
    /// `pedestrian_<i>`.
    pedestrian_frames: Vec<String>,
    /// The frame-locked foxglove.SceneEntity of `/scene/dynamic` without their timestamps.
    dynamic_entities: Vec<Vec<u8>>,
    /// `link/<i>`.
    link_ids: Vec<String>,
    label: String,
}

impl UpdateEncoder {
    /// For a run whose anchors sit at `robot_from_anchors`, with `pedestrians` other walkers and the
    /// frame-locked `/scene/dynamic` entities `dynamic` (their timestamps are replaced each update).
    pub fn new(
        robot_from_anchors: &[Isometry3<f64>],
        pedestrians: usize,
        dynamic: &[fg::SceneEntity],
    ) -> Self {
        let anchor_mounts = robot_from_anchors
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let mut t =
                    super::convert::transform(0.0, frames::BASE_LINK, &frames::anchor(i), m);
                t.timestamp = None;
                t.encode_to_vec()
            })
            .collect();
        let dynamic_entities = dynamic
            .iter()
            .map(|e| {
                fg::SceneEntity {
                    timestamp: None,
                    ..e.clone()
                }
                .encode_to_vec()
            })
            .collect();
        Self {
            anchor_mounts,
            pedestrian_frames: (0..pedestrians).map(frames::pedestrian).collect(),
            dynamic_entities,
            link_ids: (0..robot_from_anchors.len())
                .map(|i| format!("link/{i}"))
                .collect(),
            label: String::new(),
        }
    }

    /// `/tf`: a foxglove.FrameTransforms { transforms = 1 } of world→base_link, base_link→anchor_i,
    /// world→person, world→tag and world→pedestrian_i.
    pub fn tf(&self, out: &mut Vec<u8>, stamp: &Stamp, poses: &Poses<'_>) {
        let p = &mut Proto(out);
        frame_transform(p, 1, stamp, frames::WORLD, frames::BASE_LINK, &poses.robot);
        for mount in &self.anchor_mounts {
            p.message(1, |p| {
                stamp.write(p, 1);
                p.encoded(mount);
            });
        }
        frame_transform(p, 1, stamp, frames::WORLD, frames::PERSON, &poses.person);
        frame_transform(p, 1, stamp, frames::WORLD, frames::TAG, &poses.tag);
        for (i, at) in poses.pedestrians {
            if let Some(frame) = self.pedestrian_frames.get(*i) {
                frame_transform(p, 1, stamp, frames::WORLD, frame, at);
            }
        }
    }

    /// `/scene/dynamic`: a foxglove.SceneUpdate { entities = 2 } of the frame-locked bodies, stamped
    /// `t_s`.
    pub fn scene_dynamic(&self, out: &mut Vec<u8>, stamp: &Stamp) {
        let p = &mut Proto(out);
        for entity in &self.dynamic_entities {
            p.message(2, |p| {
                stamp.write(p, 1);
                p.encoded(entity);
            });
        }
    }

    /// `/scene/links`: a foxglove.SceneUpdate of one line per link.
    pub fn scene_links(
        &mut self,
        out: &mut Vec<u8>,
        stamp: &Stamp,
        links: &[(LinkOutcome, LinkPoses)],
    ) {
        let p = &mut Proto(out);
        for (link, poses) in links {
            link_label(&mut self.label, link);
            let id = self
                .link_ids
                .get(link.anchor)
                .map_or("link", String::as_str);
            link_entity(p, stamp, id, &self.label, link, poses);
        }
    }
}

#[cfg(test)]
mod tests {
    //! Every message of real runs, encoded here and by prost / serde_json from the Foxglove types and
    //! `topics`' structs (what the recording wrote before these encoders): the protobuf bytes must be
    //! the same, the JSON must read back as the same values.

    use std::borrow::Cow;
    use std::collections::BTreeMap;

    use super::*;
    use crate::record::convert::{point, pose as fg_pose, timestamp as fg_timestamp, transform};
    use crate::record::scene;
    use crate::record::topics;
    use crate::run::{Observer, Simulation, UpdateResult};
    use crate::scenario::Scenario;
    use crate::world::{ObjectKind, World};

    /// An error component as recorded before: rounded to 1 µm.
    fn to_micrometres(x: f64) -> f64 {
        (x * 1e6).round() / 1e6
    }

    /// The first-path power as recorded before: absent when not finite, else at 0.01 dB.
    fn recorded_power(dbm: f64) -> Option<f64> {
        Some(dbm)
            .filter(|p| p.is_finite())
            .map(|p| (p * 100.0).round() / 100.0)
    }

    fn reference_link_entity(link: &LinkOutcome, poses: &LinkPoses, t_s: f64) -> fg::SceneEntity {
        let a = Point3::from(poses.anchor.translation.vector);
        let b = Point3::from(poses.tag.translation.vector);
        let c = class_color(link.class);
        let mut text = String::new();
        link_label(&mut text, link);
        let middle = nalgebra::center(&a, &b);
        fg::SceneEntity {
            timestamp: Some(fg_timestamp(t_s)),
            frame_id: frames::WORLD.into(),
            id: format!("link/{}", link.anchor),
            lines: vec![fg::LinePrimitive {
                r#type: fg::line_primitive::Type::LineList as i32,
                pose: Some(fg_pose(&Isometry3::identity())),
                thickness: if link.class == LinkClass::Lost {
                    0.01
                } else {
                    0.03
                },
                scale_invariant: false,
                points: vec![point(&a), point(&b)],
                color: Some(c),
                colors: Vec::new(),
                indices: Vec::new(),
            }],
            texts: vec![fg::TextPrimitive {
                pose: Some(fg_pose(&Isometry3::translation(
                    middle.x,
                    middle.y,
                    middle.z + 0.1,
                ))),
                billboard: true,
                font_size: 12.0,
                scale_invariant: true,
                color: Some(c),
                text,
            }],
            ..Default::default()
        }
    }

    fn reference_anchor_range(
        l: &LinkOutcome,
        materials: &MaterialTable,
    ) -> topics::AnchorRange<'static> {
        topics::AnchorRange {
            anchor: l.anchor,
            t_s: l.t,
            range_m: l.range_m,
            true_range_m: l.true_range_m,
            class: Cow::Borrowed(l.class.name()),
            error_m: l.range_m.map(|r| r - l.true_range_m),
            components: l.components.map(to_micrometres),
            first_path_power_dbm: recorded_power(l.first_path_power_dbm),
            rx_level_dbm: l.levels.map(|v| v.rx_dbm).filter(|p| p.is_finite()),
            fp_level_dbm: l.levels.map(|v| v.fp_dbm).filter(|p| p.is_finite()),
            path_length_m: l.path_length_m,
            crossed: l
                .crossed
                .iter()
                .map(|(m, t)| topics::Crossed {
                    material: Cow::Owned(materials.get(*m).name.clone()),
                    thickness_m: *t,
                })
                .collect(),
        }
    }

    /// Encodes each update both ways and compares.
    struct Compare {
        encoder: UpdateEncoder,
        dynamic: fg::SceneUpdate,
        mounts: Vec<Isometry3<f64>>,
        pedestrians: usize,
        materials: MaterialTable,
        links: Vec<(LinkOutcome, LinkPoses)>,
        updates: usize,
        classes_seen: Vec<LinkClass>,
        methods: Vec<String>,
    }

    impl Observer for Compare {
        fn link(&mut self, l: &LinkOutcome, p: &LinkPoses) {
            self.links.push((l.clone(), *p));
            if !self.classes_seen.contains(&l.class) {
                self.classes_seen.push(l.class);
            }
        }

        fn update(&mut self, u: &UpdateResult, world: &World) {
            let t = u.t;
            let links = std::mem::take(&mut self.links);
            let tag = links
                .last()
                .map_or(world.world_from_person(), |(_, p)| p.tag);
            let pedestrians: Vec<(usize, Isometry3<f64>)> = (0..self.pedestrians)
                .filter_map(|i| world.world_from_pedestrian(i).map(|p| (i, p)))
                .collect();
            let poses = Poses {
                robot: world.world_from_robot(),
                person: world.world_from_person(),
                tag,
                pedestrians: &pedestrians,
            };

            let stamp = Stamp::of(t);
            let mut ours = Vec::new();
            self.encoder.tf(&mut ours, &stamp, &poses);
            let mut transforms = vec![transform(t, frames::WORLD, frames::BASE_LINK, &poses.robot)];
            for (i, m) in self.mounts.iter().enumerate() {
                transforms.push(transform(t, frames::BASE_LINK, &frames::anchor(i), m));
            }
            transforms.push(transform(t, frames::WORLD, frames::PERSON, &poses.person));
            transforms.push(transform(t, frames::WORLD, frames::TAG, &tag));
            for (i, p) in &pedestrians {
                transforms.push(transform(t, frames::WORLD, &frames::pedestrian(*i), p));
            }
            assert_eq!(
                ours,
                fg::FrameTransforms { transforms }.encode_to_vec(),
                "/tf at {t}"
            );

            ours.clear();
            self.encoder.scene_dynamic(&mut ours, &stamp);
            for e in &mut self.dynamic.entities {
                e.timestamp = Some(fg_timestamp(t));
            }
            assert_eq!(ours, self.dynamic.encode_to_vec(), "/scene/dynamic at {t}");

            ours.clear();
            self.encoder.scene_links(&mut ours, &stamp, &links);
            let lines = fg::SceneUpdate {
                deletions: Vec::new(),
                entities: links
                    .iter()
                    .map(|(l, p)| reference_link_entity(l, p, t))
                    .collect(),
            };
            assert_eq!(ours, lines.encode_to_vec(), "/scene/links at {t}");

            ours.clear();
            pose_in_frame(&mut ours, &stamp, frames::BASE_LINK, &u.truth_in_robot);
            let truth = fg::PoseInFrame {
                timestamp: Some(fg_timestamp(t)),
                frame_id: frames::BASE_LINK.into(),
                pose: Some(fg_pose(&Isometry3::translation(
                    u.truth_in_robot.x,
                    u.truth_in_robot.y,
                    u.truth_in_robot.z,
                ))),
            };
            assert_eq!(ours, truth.encode_to_vec(), "/truth/tag at {t}");

            ours.clear();
            ranges_json(&mut ours, t, &links, &self.materials);
            let ranges = topics::RangesMessage {
                t_s: t,
                anchors: links
                    .iter()
                    .map(|(l, _)| reference_anchor_range(l, &self.materials))
                    .collect(),
            };
            // The same values (components and power are written in fixed point, not by serde_json's
            // float formatter): read back into the message type, unknown fields refused.
            let read: topics::RangesMessage<'_> = serde_json::from_slice(&ours).unwrap();
            assert_eq!(read, ranges, "/uwb/ranges at {t}");

            ours.clear();
            let group = crate::record::group_of(&u.classes);
            let order = MethodOrder::new(&self.methods);
            errors_json(&mut ours, t, &u.truth_in_robot, group, &order, &u.estimates);
            let errors = topics::ErrorMessage {
                t_s: t,
                truth_m: topics::Xyz {
                    x: u.truth_in_robot.x,
                    y: u.truth_in_robot.y,
                    z: u.truth_in_robot.z,
                },
                group: Cow::Borrowed(group),
                // The map puts the methods in its own order.
                methods: self
                    .methods
                    .iter()
                    .zip(&u.estimates)
                    .map(|(name, e)| {
                        let error = topics::MethodError {
                            error_m: e.map(|p| (p.xy() - u.truth_in_robot.xy()).norm()),
                            x_m: e.map(|p| p.x),
                            y_m: e.map(|p| p.y),
                        };
                        (Cow::Owned(name.clone()), error)
                    })
                    .collect::<BTreeMap<_, _>>(),
            };
            assert_eq!(
                String::from_utf8(ours).unwrap(),
                serde_json::to_string(&errors).unwrap(),
                "/metrics/error at {t}"
            );
            self.updates += 1;
        }
    }

    fn compare(world_file: &str, seconds: f64) -> Compare {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../worlds")
            .join(world_file);
        let s = Scenario::load(&path).unwrap();
        let mut sim = Simulation::new(&s, 7).unwrap();
        let world = sim.world();
        let moving = world.colliders_where(|o| !matches!(o.kind, ObjectKind::Obstacle(_)));
        let entities = scene::entities(world, &moving, 0.0, |kind| scene::EntityFrame {
            frame: scene::entity_id(kind),
            frame_from_world: Isometry3::identity(),
        });
        let pedestrians = s.config.pedestrians.len();
        let mut c = Compare {
            encoder: UpdateEncoder::new(sim.robot_from_anchors(), pedestrians, &entities),
            dynamic: fg::SceneUpdate {
                deletions: Vec::new(),
                entities,
            },
            mounts: sim.robot_from_anchors().to_vec(),
            pedestrians,
            materials: s.materials.clone(),
            links: Vec::new(),
            updates: 0,
            classes_seen: Vec::new(),
            methods: sim.method_names(),
        };
        sim.run(seconds, &mut c);
        c
    }

    #[test]
    fn every_message_of_real_runs_matches_prost_and_serde_json() {
        // The office crosses materials (soft NLOS), the crowd has pedestrians and body blocking, the
        // warehouse hard NLOS and lost links.
        let mut classes = Vec::new();
        for (world, seconds) in [
            ("office.toml", 20.0),
            ("crowd.toml", 20.0),
            ("warehouse.toml", 35.0),
        ] {
            let c = compare(world, seconds);
            assert!(c.updates > 100, "{world}: {} updates", c.updates);
            classes.extend(c.classes_seen);
        }
        for class in LinkClass::ALL {
            assert!(classes.contains(&class), "no {class:?} link was compared");
        }
    }

    #[test]
    fn a_link_label_reads_like_two_decimals() {
        let mut link = LinkOutcome {
            anchor: 2,
            t: 0.0,
            range_m: None,
            true_range_m: 1.0,
            class: LinkClass::Lost,
            components: crate::channel::ErrorComponents::default(),
            first_path_power_dbm: f64::NEG_INFINITY,
            levels: None,
            crossed: Vec::new(),
            path_length_m: 1.0,
            cir: None,
        };
        let mut s = String::new();
        link_label(&mut s, &link);
        assert_eq!(s, "A2 lost");
        for (r, text) in [
            (2.374, "2.37"),
            (0.004, "0.00"),
            (10.996, "11.00"),
            (-0.25, "-0.25"),
            (1.05, "1.05"),
        ] {
            link.range_m = Some(r);
            link.class = LinkClass::Los;
            link_label(&mut s, &link);
            assert_eq!(s, format!("A2 {text} m los"), "{r}");
            assert_eq!(text, format!("{r:.2}"));
        }
    }
}
