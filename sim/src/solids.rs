//! A scene's solids as the simulator holds them, for whoever draws it: each collider's shape at its
//! world pose, tagged with what it is. No drawing here: `agent::view::render` rasterises them.

use rapier3d::prelude::{ColliderHandle, PhysicsWorld, Pose, SharedShape};

/// What a solid is, which its colour and its mask follow.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolidKind {
    /// A part of the robot: the arm's links, the fingers, the fixed body; the half-cheetah's capsules.
    Robot,
    /// The object: the block, or slide's puck.
    Object,
    /// The table.
    Table,
    /// The floor (a half-space for the half-cheetah).
    Floor,
    /// The goal marker, which nothing collides with (MuJoCo's `target0` site, a sphere of 2 cm).
    Goal,
}

impl SolidKind {
    /// Every kind, in the order of their mask values (1 + index; 0 is the background).
    pub const ALL: [SolidKind; 5] =
        [SolidKind::Robot, SolidKind::Object, SolidKind::Table, SolidKind::Floor, SolidKind::Goal];

    /// The kind's value in a mask: 1 + its index in [`SolidKind::ALL`].
    pub fn mask_value(self) -> u8 {
        1 + SolidKind::ALL.iter().position(|&k| k == self).expect("every kind is listed") as u8
    }
}

/// One solid of a scene.
#[derive(Clone)]
pub struct Solid {
    /// Stable across steps for the same solid (its collider's index), so that a renderer can keep its
    /// triangulation.
    pub id: u32,
    /// The shape, in the solid's frame.
    pub shape: SharedShape,
    /// The solid's world pose.
    pub pose: Pose,
    /// What it is.
    pub kind: SolidKind,
}

impl std::fmt::Debug for Solid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Solid")
            .field("id", &self.id)
            .field("shape", &self.shape.shape_type())
            .field("pose", &self.pose)
            .field("kind", &self.kind)
            .finish()
    }
}

/// The id of the goal marker, which has no collider.
pub const GOAL_ID: u32 = u32::MAX;

/// The radius of the goal marker (MuJoCo's `target0` site).
pub const GOAL_RADIUS: f32 = 0.02;

/// A solid's surface as triangles in its own frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SolidMesh {
    /// Vertex positions.
    pub vertices: Vec<[f32; 3]>,
    /// Vertex indices, three per triangle.
    pub triangles: Vec<[u32; 3]>,
}

/// Subdivisions of a round shape's circle when it is triangulated: a capsule's or cylinder's outline
/// stays within a quarter of a percent of its radius.
const ROUND_SUBDIVISIONS: u32 = 24;

impl Solid {
    /// The solid of `world`'s collider `handle`, at its parent body's pose: a collider's own pose
    /// follows its body only at the next step.
    pub(crate) fn of_collider(world: &PhysicsWorld, handle: ColliderHandle, kind: SolidKind) -> Solid {
        let co = &world.colliders[handle];
        let pose = match co.parent() {
            Some(body) => world.bodies[body].position() * co.position_wrt_parent().copied().unwrap_or_default(),
            None => *co.position(),
        };
        Solid { id: handle.into_raw_parts().0, shape: co.shared_shape().clone(), pose, kind }
    }

    /// The surface as triangles, in the solid's frame; `None` for a half-space (its boundary is
    /// unbounded: see [`Solid::half_space_normal`]) or a shape the scenes do not hold.
    pub fn mesh(&self) -> Option<SolidMesh> {
        let shape = self.shape.as_ref();
        let (vertices, triangles) = if let Some(s) = shape.as_cuboid() {
            s.to_trimesh()
        } else if let Some(s) = shape.as_convex_polyhedron() {
            s.to_trimesh()
        } else if let Some(s) = shape.as_capsule() {
            s.to_trimesh(ROUND_SUBDIVISIONS, ROUND_SUBDIVISIONS / 2)
        } else if let Some(s) = shape.as_cylinder() {
            s.to_trimesh(ROUND_SUBDIVISIONS)
        } else if let Some(s) = shape.as_ball() {
            s.to_trimesh(ROUND_SUBDIVISIONS, ROUND_SUBDIVISIONS / 2)
        } else {
            return None;
        };
        Some(SolidMesh { vertices: vertices.into_iter().map(|v| v.to_array()).collect(), triangles })
    }

    /// A half-space's outward normal in world coordinates, and its boundary's distance from the origin
    /// along it; `None` for any other shape.
    pub fn half_space_normal(&self) -> Option<([f32; 3], f32)> {
        let half_space = self.shape.as_halfspace()?;
        let normal = self.pose.rotation * half_space.normal;
        Some((normal.to_array(), normal.dot(self.pose.translation)))
    }

    /// The world pose as a row-major rotation matrix and a translation.
    pub fn transform(&self) -> ([[f32; 3]; 3], [f32; 3]) {
        let m = rapier3d::glamx::Mat3::from_quat(self.pose.rotation);
        let (c0, c1, c2) = (m.x_axis, m.y_axis, m.z_axis);
        ([[c0.x, c1.x, c2.x], [c0.y, c1.y, c2.y], [c0.z, c1.z, c2.z]], self.pose.translation.to_array())
    }
}
