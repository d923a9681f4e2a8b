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
mod build;
#[cfg(test)]
mod cache_tests;
mod drive;
mod edge_paths;
mod edge_shortening;
pub(crate) use edge_paths::EdgePaths;
pub mod gltf_mesh;
mod motion;
mod near_faces;
mod outline;
mod planar_hull;
mod ray_slab;
pub mod recorded_path;
mod reflection_queries;
mod reflectors;
mod shapes;
mod trace;
pub mod trajectory;
mod waypoint_path;

use std::path::Path;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::*;

pub(crate) use blocker::Blocker;
pub use drive::Drive;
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
    /// Unit normal of the face where it enters (world frame; zero where the segment starts inside).
    pub entry_normal: nalgebra::Vector3<f64>,
}

impl Crossing {
    /// Length inside the collider, m.
    pub fn thickness_m(&self) -> f64 {
        self.exit_m - self.entry_m
    }

    /// |cos| of the angle between the segment's direction `dir` and the entry face's normal; 1 (head
    /// on) where no face was met (the segment starts inside).
    pub fn cos_incidence(&self, dir: &nalgebra::Vector3<f64>) -> f64 {
        match self.entry_normal.try_normalize(1e-9) {
            Some(n) => n.dot(&dir.normalize()).abs(),
            None => 1.0,
        }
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
    /// Per object, the outline of an opaque one for the paths around it (see `edge_paths`).
    outlines: Vec<Option<outline::Outline>>,
    materials: MaterialTable,
    floor: MaterialId,
    time: f64,
    /// Unique to this world's state among those built by this process (see [`World::state_id`]);
    /// renewed whenever a driven robot moves.
    instance: u64,
    /// True once the robot is driven ([`World::drive_robot`]) rather than moved on its path.
    robot_driven: bool,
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
}
