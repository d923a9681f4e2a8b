//! The physics world: a rapier3d scene with the robot, the followed person, other pedestrians and the
//! static obstacles, moved kinematically step by step, and queried with parry ray casts.
//!
//! World frame: metres, z up, floor at z = 0. The static obstacles are rapier colliders in a BVH of
//! their own, built once. The few moving things (the robot's chassis, the people: a handful of convex colliders)
//! are kept beside it and moved to their trajectory poses at every exchange slot; a ray query tests
//! them directly. Nothing is dynamic, so no solver or collision pipeline has to run per step: a
//! pipeline step only moved these colliders and refitted the BVH for them, at ten times the cost of
//! the link it served.

mod blocker;
pub mod gltf_mesh;
mod near_faces;
mod ray_slab;
mod reflectors;
mod shapes;
mod trace;
pub mod trajectory;

use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::*;

pub use blocker::Blocker;
pub use reflectors::Reflector;
pub use shapes::{ColliderView, ShapeView};
use trajectory::{PathError, Trajectory};

use parry3d_f64::partitioning::Bvh;

use crate::channel::materials::{Material, MaterialId, MaterialTable};
use crate::scenario::obstacle::ObstacleConfig;
use crate::scenario::person::BodyConfig;
use crate::scenario::{FieldPath, Scenario};

/// Which parts of a scenario a world holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contents {
    /// Everything.
    Everything,
    /// The robot alone, in an empty room: the setting of the initial calibration (the person holds the
    /// tag at arm's length, so their body is left out too).
    RobotOnly,
    /// The robot and the followed person's body, in an empty room: the setting of the range
    /// calibration walk, where the tag is worn as it is when followed.
    RobotAndPerson,
}

/// What a collider belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObjectKind {
    /// Static obstacle `index` of the scenario's `[[obstacles]]`.
    Obstacle(usize),
    /// The robot's chassis.
    Robot,
    /// The followed person's body.
    Person,
    /// Pedestrian `index` of `[[pedestrians]]`.
    Pedestrian(usize),
}

impl ObjectKind {
    /// True for people: links through them are body-blocked, not penetrated.
    pub fn is_human(self) -> bool {
        matches!(self, Self::Person | Self::Pedestrian(_))
    }
}

/// One collider's identity: what it is, its name, its material.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectInfo {
    /// What it belongs to.
    pub kind: ObjectKind,
    /// Display name.
    pub name: String,
    /// Material (people: "human").
    pub material: MaterialId,
    /// For people: the torso radius, m (the body model needs it).
    pub body_radius_m: f64,
}

/// Index into [`World::objects`].
pub type ObjectId = u32;

/// A stretch of a segment inside one collider.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Crossing {
    /// The collider's object.
    pub object: ObjectId,
    /// Distance from the segment start where it enters, m.
    pub entry_m: f64,
    /// Distance from the segment start where it leaves, m.
    pub exit_m: f64,
}

impl Crossing {
    /// Length inside the collider, m.
    pub fn thickness_m(&self) -> f64 {
        self.exit_m - self.entry_m
    }
}

/// Why a world could not be built. Messages name the scenario field.
#[derive(Debug, thiserror::Error)]
pub enum WorldError {
    /// A path of the scenario is invalid.
    #[error("{field}: {source}")]
    Path {
        /// Field of the path.
        field: FieldPath,
        /// Why.
        source: PathError,
    },
    /// A glTF file could not be used.
    #[error("{field}: {source}")]
    Gltf {
        /// Field of the obstacle.
        field: FieldPath,
        /// Why.
        source: gltf_mesh::GltfError,
    },
    /// A mesh could not become a collider.
    #[error("{field}: mesh {mesh}: {reason}")]
    Mesh {
        /// Field of the obstacle.
        field: FieldPath,
        /// Mesh name.
        mesh: String,
        /// Why.
        reason: String,
    },
}

/// Something that moves: its trajectory and its pose now.
#[derive(Debug, Clone)]
struct Mover {
    trajectory: Trajectory,
    /// Its trajectory's pose at the current time.
    planar: trajectory::PlanarPose,
    /// world_from_mover at the current time.
    pose: Pose,
    /// False if the last step left it where it was (its colliders then keep their poses).
    moved: bool,
}

/// Margin added to the colliders' AABBs, m: the BVH and the slab tests only cull, the shape casts
/// decide, so a box a hair too large costs nothing and one a hair too tight could lose a grazing hit.
const STATIC_AABB_MARGIN_M: f64 = 1e-3;

/// Source of [`World::instance`].
static NEXT_INSTANCE: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Index into [`World::movers`] of the robot; the person is next, then the pedestrians in order.
const ROBOT: usize = 0;
/// Index into [`World::movers`] of the followed person.
const PERSON: usize = 1;
/// Index into [`World::movers`] of the first pedestrian.
const FIRST_PEDESTRIAN: usize = 2;

/// A collider carried by a mover. It is not in the broad phase: its world pose is set at every step
/// (as rapier would set an attached collider's, world_from_mover × mover_from_shape).
#[derive(Clone)]
struct MovingCollider {
    mover: usize,
    mover_from_shape: Pose,
    collider: Collider,
    /// The collider's AABB at its current pose, grown by [`STATIC_AABB_MARGIN_M`]: a ray that misses
    /// it misses the shape, so most casts are settled by one slab test (bodies and the chassis are
    /// small beside the links).
    aabb: Aabb,
}

/// The rapier scene and what uwbsim knows about its colliders.
pub struct World {
    /// The static colliders.
    colliders: ColliderSet,
    /// BVH over the static colliders' AABBs (grown by [`STATIC_AABB_MARGIN_M`]); leaf `i` is
    /// `statics[i]`.
    static_bvh: Bvh,
    statics: Vec<ColliderHandle>,
    objects: Vec<ObjectInfo>,
    /// Robot, person, pedestrians (see [`ROBOT`], [`PERSON`], [`FIRST_PEDESTRIAN`]).
    movers: Vec<Mover>,
    moving: Vec<MovingCollider>,
    reflectors: Vec<Reflector>,
    /// BVH over the bounded reflectors' AABBs (index = position in `reflectors`; the floor, index 0,
    /// is unbounded and not in it).
    reflector_bvh: parry3d_f64::partitioning::Bvh,
    /// Per link (caller's index), the faces near its last exchanges. A cache only: every answer is the
    /// one the uncached search gives (see `near_faces`). Behind a mutex so that queries take
    /// `&self`; one run's links are evaluated in order on one thread, so it is never contended.
    near_faces: std::sync::Mutex<Vec<near_faces::NearFaces>>,
    materials: MaterialTable,
    floor: MaterialId,
    time: f64,
    /// Unique to this world among those built by this process (see [`World::state_id`]).
    instance: u64,
}

impl std::fmt::Debug for World {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("World")
            .field("time", &self.time)
            .field("objects", &self.objects.len())
            .field("reflectors", &self.reflectors.len())
            .finish_non_exhaustive()
    }
}

pub(crate) fn vector(p: Vector3<f64>) -> Vector {
    Vector::new(p.x, p.y, p.z)
}

fn planar_pose(x: f64, y: f64, z: f64, yaw: f64) -> Pose {
    Pose::new(Vector::new(x, y, z), Vector::new(0.0, 0.0, yaw))
}

/// world_from_thing isometry of a kinematic pose on the floor.
fn isometry(pose: &Pose) -> Isometry3<f64> {
    let t = pose.translation;
    let q = pose.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x, t.y, t.z),
        UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q.w, q.x, q.y, q.z)),
    )
}

impl World {
    /// Builds the world of a validated scenario at time 0.
    pub fn build(scenario: &Scenario) -> Result<Self, WorldError> {
        Self::build_with(scenario, Contents::Everything)
    }

    /// Builds the world with only some of the scenario's contents.
    pub fn build_with(scenario: &Scenario, contents: Contents) -> Result<Self, WorldError> {
        let everything = contents == Contents::Everything;
        let config = &scenario.config;
        let materials = &scenario.materials;
        let mut world = Self {
            colliders: ColliderSet::new(),
            static_bvh: Bvh::new(),
            statics: Vec::new(),
            objects: Vec::new(),
            movers: Vec::new(),
            moving: Vec::new(),
            reflectors: vec![Reflector::floor()],
            reflector_bvh: parry3d_f64::partitioning::Bvh::new(),
            near_faces: std::sync::Mutex::new(Vec::new()),
            materials: materials.clone(),
            floor: materials.id("concrete").unwrap_or(MaterialId(0)),
            time: 0.0,
            instance: NEXT_INSTANCE.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
        };
        let human = materials.id("human").unwrap_or(MaterialId(0));
        let robot_path = trajectory_of(&config.robot.path, FieldPath::key("robot").then("path"))?;
        let person_path =
            trajectory_of(&config.person.path, FieldPath::key("person").then("path"))?;

        // Robot chassis, below the anchors.
        let [l, w, h] = config.robot.chassis_m;
        let robot_material = materials
            .id(&config.robot.material)
            .unwrap_or(MaterialId(0));
        let robot = world.add_mover(robot_path);
        debug_assert_eq!(robot, ROBOT);
        let chassis = ColliderBuilder::cuboid(l / 2.0, w / 2.0, h / 2.0).translation(Vector::new(
            0.0,
            0.0,
            h / 2.0,
        ));
        world.attach(
            chassis,
            ROBOT,
            ObjectInfo {
                kind: ObjectKind::Robot,
                name: "robot".into(),
                material: robot_material,
                body_radius_m: 0.0,
            },
        );

        // The followed person and the pedestrians.
        let person = world.add_mover(person_path);
        debug_assert_eq!(person, PERSON);
        if contents != Contents::RobotOnly && config.person.has_body {
            world.attach_human(
                PERSON,
                &config.person.body,
                ObjectKind::Person,
                "person",
                human,
            );
        }
        for (i, p) in config.pedestrians.iter().enumerate().filter(|_| everything) {
            let trajectory =
                trajectory_of(&p.path, FieldPath::key("pedestrians").at(i).then("path"))?;
            let mover = world.add_mover(trajectory);
            debug_assert_eq!(mover, FIRST_PEDESTRIAN + i);
            let name = p.name.clone().unwrap_or_else(|| format!("pedestrian {i}"));
            world.attach_human(mover, &p.body, ObjectKind::Pedestrian(i), &name, human);
        }

        // Static obstacles.
        for (i, o) in config.obstacles.iter().enumerate().filter(|_| everything) {
            let material = materials.id(o.material()).unwrap_or(MaterialId(0));
            let info = ObjectInfo {
                kind: ObjectKind::Obstacle(i),
                name: o.name(i),
                material,
                body_radius_m: 0.0,
            };
            world.add_obstacle(
                o,
                info,
                scenario.directory(),
                FieldPath::key("obstacles").at(i),
            )?;
        }
        let boxes: Vec<Aabb> = world.reflectors[1..].iter().map(Reflector::aabb).collect();
        world.reflector_bvh =
            parry3d_f64::partitioning::Bvh::from_leaves(Default::default(), &boxes);
        world.statics = world.colliders.iter().map(|(h, _)| h).collect();
        let boxes: Vec<Aabb> = world
            .statics
            .iter()
            .filter_map(|h| world.colliders.get(*h))
            .map(|c| c.compute_aabb().loosened(STATIC_AABB_MARGIN_M))
            .collect();
        world.static_bvh = Bvh::from_leaves(Default::default(), &boxes);
        world.step(0.0);
        Ok(world)
    }

    /// A new mover at its pose at time 0; returns its index.
    fn add_mover(&mut self, trajectory: Trajectory) -> usize {
        let p = trajectory.pose_at(0.0);
        let pose = planar_pose(p.position.x, p.position.y, 0.0, p.heading);
        self.movers.push(Mover {
            trajectory,
            planar: p,
            pose,
            moved: true,
        });
        self.movers.len() - 1
    }

    fn attach(&mut self, collider: ColliderBuilder, mover: usize, info: ObjectInfo) {
        let id = self.objects.len() as u128;
        self.objects.push(info);
        let mut collider = collider.user_data(id).build();
        let mover_from_shape = *collider.position();
        collider.set_position(self.movers[mover].pose * mover_from_shape);
        self.moving.push(MovingCollider {
            mover,
            mover_from_shape,
            aabb: collider.compute_aabb().loosened(STATIC_AABB_MARGIN_M),
            collider,
        });
    }

    fn insert_static(&mut self, collider: ColliderBuilder, info: ObjectInfo) {
        let id = self.objects.len() as u128;
        self.objects.push(info);
        self.colliders.insert(collider.user_data(id));
    }

    /// A static box of full size `size_m` at `pose`: its collider and its reflecting faces.
    fn insert_box(&mut self, pose: Pose, size_m: &[f64; 3], info: ObjectInfo) {
        let half = Vector3::new(size_m[0], size_m[1], size_m[2]) / 2.0;
        self.reflectors.extend(Reflector::box_faces(
            &isometry(&pose),
            &half,
            self.objects.len() as ObjectId,
        ));
        self.insert_static(
            ColliderBuilder::cuboid(half.x, half.y, half.z).position(pose),
            info,
        );
    }

    fn attach_human(
        &mut self,
        mover: usize,
        shape: &BodyConfig,
        kind: ObjectKind,
        name: &str,
        material: MaterialId,
    ) {
        let r = shape.torso_radius_m;
        // capsule_z's half height is that of the cylindrical part; the caps add r at each end.
        let half = ((shape.torso_top_m - shape.torso_bottom_m) / 2.0 - r).max(0.0);
        let torso = ColliderBuilder::capsule_z(half, r).translation(Vector::new(
            0.0,
            0.0,
            (shape.torso_top_m + shape.torso_bottom_m) / 2.0,
        ));
        self.attach(
            torso,
            mover,
            ObjectInfo {
                kind,
                name: format!("{name} torso"),
                material,
                body_radius_m: r,
            },
        );
        let head = ColliderBuilder::ball(shape.head_radius_m).translation(Vector::new(
            0.0,
            0.0,
            shape.head_center_m,
        ));
        self.attach(
            head,
            mover,
            ObjectInfo {
                kind,
                name: format!("{name} head"),
                material,
                body_radius_m: shape.head_radius_m,
            },
        );
    }

    fn add_obstacle(
        &mut self,
        o: &ObstacleConfig,
        info: ObjectInfo,
        dir: &Path,
        field: FieldPath,
    ) -> Result<(), WorldError> {
        match o {
            ObstacleConfig::Box {
                center,
                size_m,
                yaw_deg,
                ..
            } => {
                let pose = planar_pose(center[0], center[1], center[2], yaw_deg.to_radians());
                self.insert_box(pose, size_m, info);
            }
            ObstacleConfig::Cylinder {
                center,
                radius_m,
                height_m,
                base_z_m,
                ..
            } => {
                // parry's cylinder stands along y: turn it upright.
                let pose = Pose::new(
                    Vector::new(center[0], center[1], base_z_m + height_m / 2.0),
                    Vector::new(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
                );
                self.insert_static(
                    ColliderBuilder::cylinder(height_m / 2.0, *radius_m).position(pose),
                    info,
                );
            }
            ObstacleConfig::Scatter {
                count,
                region,
                size_m,
                seed,
                ..
            } => {
                use rand::Rng as _;
                let mut rng = crate::rng::stream_rng(*seed, 0, 0x5ca7);
                for _ in 0..*count {
                    let x = region.min[0] + rng.random::<f64>() * (region.max[0] - region.min[0]);
                    let y = region.min[1] + rng.random::<f64>() * (region.max[1] - region.min[1]);
                    let yaw = rng.random::<f64>() * std::f64::consts::PI;
                    // Every box is its own object (its own id in crossings and the scene).
                    self.insert_box(
                        planar_pose(x, y, size_m[2] / 2.0, yaw),
                        size_m,
                        info.clone(),
                    );
                }
            }
            ObstacleConfig::Gltf {
                file,
                translation,
                yaw_deg,
                scale,
                ..
            } => {
                let transform = gltf_mesh::MeshTransform {
                    translation: Vector3::from(*translation),
                    yaw_rad: yaw_deg.to_radians(),
                    scale: *scale,
                };
                let loaded =
                    gltf_mesh::load_meshes(&dir.join(file), &transform).map_err(|source| {
                        WorldError::Gltf {
                            field: field.then("file"),
                            source,
                        }
                    })?;
                for mesh in loaded.meshes {
                    let vertices: Vec<Vector> =
                        mesh.vertices.iter().map(|p| vector(p.coords)).collect();
                    let id = self.objects.len() as ObjectId;
                    self.reflectors.extend(Reflector::mesh_faces(
                        &mesh.vertices,
                        &mesh.indices,
                        id,
                    ));
                    let collider = ColliderBuilder::trimesh_with_flags(
                        vertices,
                        mesh.indices,
                        TriMeshFlags::ORIENTED | TriMeshFlags::MERGE_DUPLICATE_VERTICES,
                    )
                    .map_err(|e| WorldError::Mesh {
                        field: field.then("file"),
                        mesh: mesh.name.clone(),
                        reason: e.to_string(),
                    })?;
                    let mut info = info.clone();
                    info.name = format!("{} / {}", info.name, mesh.name);
                    self.insert_static(collider, info);
                }
            }
        }
        Ok(())
    }

    /// Moves every kinematic body to its pose at `t` (seconds, ≥ the current time) and refits the BVH.
    pub fn advance_to(&mut self, t: f64) {
        let dt = t - self.time;
        if dt > 0.0 {
            self.step(dt);
            self.time = t;
        }
    }

    fn step(&mut self, dt: f64) {
        let t = self.time + dt;
        for mover in &mut self.movers {
            let p = mover.trajectory.pose_at(t);
            // A mover that stands still (a waiting robot) keeps its pose and its colliders theirs: the
            // same bits in give the same bits out.
            let bits = |p: &trajectory::PlanarPose| {
                [p.position.x, p.position.y, p.heading].map(f64::to_bits)
            };
            mover.moved = bits(&p) != bits(&mover.planar);
            if mover.moved {
                mover.planar = p;
                mover.pose = planar_pose(p.position.x, p.position.y, 0.0, p.heading);
            }
        }
        for m in &mut self.moving {
            if !self.movers[m.mover].moved {
                continue;
            }
            m.collider
                .set_position(self.movers[m.mover].pose * m.mover_from_shape);
            m.aabb = m.collider.compute_aabb().loosened(STATIC_AABB_MARGIN_M);
        }
    }

    /// Current simulated time, s.
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Names the world's present state: equal ids, equal worlds. Everything in a world but its
    /// caches is set when it is built and by [`World::advance_to`], which places every mover at its
    /// trajectory's pose for the time, so the world and its time name the state.
    pub fn state_id(&self) -> (u64, u64) {
        (self.instance, self.time.to_bits())
    }

    fn pose_of(&self, mover: usize) -> Isometry3<f64> {
        self.movers
            .get(mover)
            .map_or_else(Isometry3::identity, |m| isometry(&m.pose))
    }

    /// world_from_robot.
    pub fn world_from_robot(&self) -> Isometry3<f64> {
        self.pose_of(ROBOT)
    }

    /// world_from_person (the person frame: x forward, z up, origin on the floor).
    pub fn world_from_person(&self) -> Isometry3<f64> {
        self.pose_of(PERSON)
    }

    /// world_from_pedestrian of pedestrian `i`.
    pub fn world_from_pedestrian(&self, i: usize) -> Option<Isometry3<f64>> {
        (FIRST_PEDESTRIAN + i < self.movers.len()).then(|| self.pose_of(FIRST_PEDESTRIAN + i))
    }

    /// What each collider is; indexed by [`Crossing::object`].
    pub fn objects(&self) -> &[ObjectInfo] {
        &self.objects
    }

    /// The material with this id.
    pub fn material(&self, id: MaterialId) -> &Material {
        self.materials.get(id)
    }

    /// The floor's material (concrete).
    pub fn floor_material(&self) -> &Material {
        self.materials.get(self.floor)
    }

    /// Planar faces that can reflect a first path (the floor, box faces, mesh triangles).
    pub fn reflectors(&self) -> &[Reflector] {
        &self.reflectors
    }

    /// The reflectors that can carry a first-order reflection from `a` to `t` with at most `max_excess_m`
    /// of extra path: the floor, and the faces whose bounds can hold a point P with |AP| + |PT| ≤ L + e
    /// (inside the ellipsoid with foci `a`, `t`) and that face both ends ([`Reflector::faces`]: the
    /// others have no reflection point). The reflector BVH is walked with that test on every
    /// node (|A − box| + |T − box| ≤ L + e bounds |AP| + |PT| from below for any P in the box), so whole
    /// subtrees off the ellipsoid are skipped and the cost grows with the faces nearby, not with the
    /// world. `out` is cleared first.
    pub fn reflectors_near(
        &self,
        a: &Point3<f64>,
        t: &Point3<f64>,
        max_excess_m: f64,
        out: &mut Vec<u32>,
    ) {
        out.clear();
        out.push(0);
        let budget = (t - a).norm() + max_excess_m.max(0.0);
        let (av, tv) = (vector(a.coords), vector(t.coords));
        let reachable = |node: &parry3d_f64::partitioning::BvhNode| {
            near_faces::reaches(&node.aabb(), av, tv, budget)
        };
        out.extend(
            self.reflector_bvh
                .leaves(reachable)
                .map(|i| i + 1)
                .filter(|&i| self.reflectors[i as usize].faces(a, t, 0.0)),
        );
    }

    /// The first-order reflection points of `a → t` no longer than `max_length_m`, on the faces
    /// [`World::reflectors_near`] lists for that excess, as `(reflector index, point)` in no particular
    /// order: each [`Reflector::reflection_point_within`]. `link` is any small index the caller keeps
    /// per link (e.g. the anchor's): the faces near its last exchanges are remembered, so few are
    /// tested while its ends move little. `out` is cleared first.
    pub fn reflection_points_near_link(
        &self,
        link: usize,
        a: &Point3<f64>,
        t: &Point3<f64>,
        max_length_m: f64,
        out: &mut Vec<(u32, Point3<f64>)>,
    ) {
        out.clear();
        let length_squared = (t - a).norm_squared();
        let max_squared = max_length_m * max_length_m;
        let mut point = |i: u32| {
            if let Some(p) = self
                .reflectors
                .get(i as usize)
                .and_then(|r| r.reflection_point_bounded(a, t, length_squared, max_squared))
            {
                out.push((i, p));
            }
        };
        point(0);
        let mut links = self
            .near_faces
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if links.len() <= link {
            links.resize_with(link + 1, Default::default);
        }
        // A face's reflection no longer than the maximum lies in its box, so the box reaches the
        // ellipsoid of that budget (see `near_faces`).
        let budget = max_length_m.max((t - a).norm());
        let faces =
            links[link].candidates(&self.reflector_bvh, &self.reflectors[1..], a, t, budget);
        for (i, plane) in faces {
            // Most remembered faces fail the plane's tests, which read nothing else of the face.
            let Some((da, dt)) = plane.screen(a, t, length_squared, max_squared) else {
                continue;
            };
            let index = i + 1;
            if let Some(p) = self
                .reflectors
                .get(index as usize)
                .and_then(|r| r.reflection_point_at(a, t, da, dt))
            {
                out.push((index, p));
            }
        }
    }
}

fn trajectory_of(
    config: &trajectory::PathConfig,
    field: FieldPath,
) -> Result<Trajectory, WorldError> {
    Trajectory::new(config).map_err(|source| WorldError::Path { field, source })
}
