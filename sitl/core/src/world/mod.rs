//! The static world built from a map: rapier colliders for contact and general 3D ray casts, and the
//! same geometry as vertical prisms for the fast column-wise sensors.
//!
//! A [`World`] never changes after it is built, so one can be shared (`Arc<World>`) by any number of
//! simulators — the trainer runs several at once on one world.

use std::path::Path;

use rapier3d::parry::partitioning::{Bvh, BvhBuildStrategy};
use rapier3d::parry::query::DefaultQueryDispatcher;
use rapier3d::pipeline::{QueryFilter, QueryPipeline};
use rapier3d::prelude::{ColliderBuilder, ColliderSet, Pose, Ray, RigidBodySet, Rot3, Vector};

use crate::map::{Footprint, Map, MapError, Prism};

/// What a ray or the vehicle's body touched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    /// An obstacle, by its index in [`Map::obstacles`].
    Obstacle(usize),
    /// A boundary wall: 0 north, 1 south, 2 east, 3 west.
    BoundaryWall(usize),
    /// The floor (z = 0). Standing on it is not a collision.
    Floor,
    /// The ceiling.
    Ceiling,
}

const BOUNDARY_NAMES: [&str; 4] = ["north wall", "south wall", "east wall", "west wall"];
/// Thickness of the floor and ceiling slabs, m: only their inner faces matter.
const SLAB_THICKNESS: f32 = 0.2;

/// The static world: map, prisms, and rapier colliders.
pub struct World {
    map: Map,
    /// Obstacle prisms, then the four boundary walls.
    prisms: Vec<Prism>,
    /// The surface each prism belongs to, parallel to `prisms`.
    prism_surfaces: Vec<Surface>,
    /// One collider per prism (same order, same indices), then the floor, then the ceiling.
    colliders: ColliderSet,
    /// The surface of each collider, by collider index.
    collider_surfaces: Vec<Surface>,
    /// Rapier's scene queries need a body set; every collider here is parentless (static).
    bodies: RigidBodySet,
    /// BVH over the colliders' AABBs; leaf `i` is collider index `i`.
    bvh: Bvh,
}

impl World {
    /// Loads and validates a map file and builds its world.
    pub fn load(path: &Path) -> Result<World, MapError> {
        Ok(World::from_map(Map::load(path)?))
    }

    /// Builds the world of a validated map.
    pub fn from_map(map: Map) -> World {
        let mut prisms = Vec::new();
        let mut prism_surfaces = Vec::new();
        for (i, obstacle) in map.obstacles.iter().enumerate() {
            for prism in obstacle.shape.prisms() {
                prisms.push(prism);
                prism_surfaces.push(Surface::Obstacle(i));
            }
        }
        for (i, prism) in map.arena.boundary_prisms().into_iter().enumerate() {
            prisms.push(prism);
            prism_surfaces.push(Surface::BoundaryWall(i));
        }

        let mut colliders = ColliderSet::new();
        for prism in &prisms {
            colliders.insert(prism_collider(prism));
        }
        let (hx, hy) = (map.arena.size_x / 2.0 + 1.0, map.arena.size_y / 2.0 + 1.0);
        let slab = |z: f32| {
            ColliderBuilder::cuboid(hx, hy, SLAB_THICKNESS / 2.0)
                .position(Pose::from_translation(Vector::new(0.0, 0.0, z)))
                .build()
        };
        colliders.insert(slab(-SLAB_THICKNESS / 2.0));
        colliders.insert(slab(map.arena.ceiling + SLAB_THICKNESS / 2.0));
        let mut collider_surfaces = prism_surfaces.clone();
        collider_surfaces.extend([Surface::Floor, Surface::Ceiling]);

        let aabbs: Vec<_> = colliders.iter().map(|(_, c)| c.compute_aabb()).collect();
        let bvh = Bvh::from_leaves(BvhBuildStrategy::default(), &aabbs);
        World {
            map,
            prisms,
            prism_surfaces,
            colliders,
            collider_surfaces,
            bodies: RigidBodySet::new(),
            bvh,
        }
    }

    /// The map this world was built from.
    pub fn map(&self) -> &Map {
        &self.map
    }

    /// Obstacle prisms followed by the four boundary walls.
    pub fn prisms(&self) -> &[Prism] {
        &self.prisms
    }

    /// The surface each of [`Self::prisms`] belongs to.
    pub fn prism_surfaces(&self) -> &[Surface] {
        &self.prism_surfaces
    }

    /// A human-readable name: the obstacle's name from the map, "north wall", "ceiling"…
    pub fn surface_name(&self, surface: Surface) -> &str {
        match surface {
            Surface::Obstacle(i) => &self.map.obstacles[i].name,
            Surface::BoundaryWall(i) => BOUNDARY_NAMES[i],
            Surface::Floor => "floor",
            Surface::Ceiling => "ceiling",
        }
    }

    fn query_pipeline(&self) -> QueryPipeline<'_> {
        QueryPipeline {
            dispatcher: &DefaultQueryDispatcher,
            bvh: &self.bvh,
            bodies: &self.bodies,
            colliders: &self.colliders,
            filter: QueryFilter::default(),
        }
    }

    /// The first surface (not the floor) that a ball of `radius` m at `center` (world ENU, m)
    /// touches, if any: the vehicle's body against obstacles, walls and ceiling.
    pub fn contact(&self, center: [f32; 3], radius: f32) -> Option<Surface> {
        let ball = rapier3d::parry::shape::Ball::new(radius);
        let pose = Pose::from_translation(Vector::from(center));
        self.query_pipeline()
            .intersect_shape(pose, &ball)
            .map(|(handle, _)| self.collider_surfaces[handle.into_raw_parts().0 as usize])
            .filter(|s| *s != Surface::Floor)
            .min_by_key(|s| surface_order(*s))
    }

    /// Casts a ray through the rapier world: the general 3D path, for any sensor pose.
    /// `dir` need not be unit length; the distance returned is in units of `|dir|`.
    pub fn cast_ray(
        &self,
        origin: [f32; 3],
        dir: [f32; 3],
        max_toi: f32,
    ) -> Option<(f32, Surface)> {
        let ray = Ray::new(Vector::from(origin), Vector::from(dir));
        self.query_pipeline()
            .cast_ray(&ray, max_toi, true)
            .map(|(h, toi)| (toi, self.collider_surfaces[h.into_raw_parts().0 as usize]))
    }
}

/// Orders simultaneous contacts so the reported one does not depend on BVH traversal order.
fn surface_order(s: Surface) -> (u8, usize) {
    match s {
        Surface::Obstacle(i) => (0, i),
        Surface::BoundaryWall(i) => (1, i),
        Surface::Ceiling => (2, 0),
        Surface::Floor => (3, 0),
    }
}

fn prism_collider(prism: &Prism) -> rapier3d::geometry::Collider {
    let half_height = (prism.z_max - prism.z_min) / 2.0;
    let z = (prism.z_max + prism.z_min) / 2.0;
    match prism.footprint {
        Footprint::Circle { center, radius } => {
            // parry's cylinder axis is y: turn it upright.
            ColliderBuilder::cylinder(half_height, radius)
                .position(Pose::from_parts(
                    Vector::new(center[0], center[1], z),
                    Rot3::from_rotation_x(std::f32::consts::FRAC_PI_2),
                ))
                .build()
        }
        Footprint::Rect { center, half, yaw } => {
            ColliderBuilder::cuboid(half[0], half[1], half_height)
                .position(Pose::from_parts(
                    Vector::new(center[0], center[1], z),
                    Rot3::from_rotation_z(yaw),
                ))
                .build()
        }
    }
}
