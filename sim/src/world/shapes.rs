//! The colliders as they are drawn: what each is, where it is now, and its shape in its own frame.
//! Recordings draw exactly what the ray casts see, so a link shown blocked is blocked by what is shown.

use nalgebra::{Isometry3, Point3, Vector3};

use super::{ObjectId, ObjectInfo, World, isometry};

/// A collider's shape, in the collider's own frame (metres).
#[derive(Debug, Clone, PartialEq)]
pub enum ShapeView<'a> {
    /// A box centred on the frame origin.
    Cuboid {
        /// Half extents along x, y, z.
        half_extents: Vector3<f64>,
    },
    /// A cylinder centred on the origin, its axis along the frame's y (parry's convention).
    Cylinder {
        /// Half the height.
        half_height: f64,
        /// Radius.
        radius: f64,
    },
    /// A capsule: the segment a–b swept by a sphere.
    Capsule {
        /// One end of the segment.
        a: Point3<f64>,
        /// The other end.
        b: Point3<f64>,
        /// Radius.
        radius: f64,
    },
    /// A sphere centred on the origin.
    Ball {
        /// Radius.
        radius: f64,
    },
    /// A triangle mesh.
    TriMesh {
        /// Vertices.
        vertices: Vec<Point3<f64>>,
        /// Triangles as vertex indices.
        indices: &'a [[u32; 3]],
    },
}

/// One collider of the world.
#[derive(Debug, Clone, PartialEq)]
pub struct ColliderView<'a> {
    /// Its object id (index into [`World::objects`]).
    pub object: ObjectId,
    /// What it is.
    pub info: &'a ObjectInfo,
    /// world_from_collider, now.
    pub world_from_shape: Isometry3<f64>,
    /// Its shape.
    pub shape: ShapeView<'a>,
}

impl World {
    /// Every collider whose object passes `keep`, ordered by object id (stable from run to run).
    pub fn colliders_where(&self, keep: impl Fn(&ObjectInfo) -> bool) -> Vec<ColliderView<'_>> {
        let mut out: Vec<ColliderView<'_>> = self
            .colliders
            .iter()
            .map(|(_, c)| c)
            .chain(self.moving.iter().map(|m| &m.collider))
            .filter_map(|c| {
                let object = c.user_data as ObjectId;
                let info = self.objects.get(object as usize)?;
                if !keep(info) {
                    return None;
                }
                let shape = c.shape();
                let point = |v: parry3d_f64::math::Vector| Point3::new(v.x, v.y, v.z);
                let shape = if let Some(s) = shape.as_cuboid() {
                    let h = s.half_extents;
                    ShapeView::Cuboid {
                        half_extents: Vector3::new(h.x, h.y, h.z),
                    }
                } else if let Some(s) = shape.as_cylinder() {
                    ShapeView::Cylinder {
                        half_height: s.half_height,
                        radius: s.radius,
                    }
                } else if let Some(s) = shape.as_capsule() {
                    ShapeView::Capsule {
                        a: point(s.segment.a),
                        b: point(s.segment.b),
                        radius: s.radius,
                    }
                } else if let Some(s) = shape.as_ball() {
                    ShapeView::Ball { radius: s.radius }
                } else if let Some(s) = shape.as_trimesh() {
                    ShapeView::TriMesh {
                        vertices: s.vertices().iter().map(|v| point(*v)).collect(),
                        indices: s.indices(),
                    }
                } else {
                    // The world builds only the shapes above.
                    return None;
                };
                Some(ColliderView {
                    object,
                    info,
                    world_from_shape: isometry(c.position()),
                    shape,
                })
            })
            .collect();
        out.sort_by_key(|v| v.object);
        out
    }
}
