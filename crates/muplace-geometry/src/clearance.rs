//! Clearance between devices' collision bodies and obstacles, and of a device's arm from them
//! (docs/model.md#clearance).
//!
//! A [`Scene`] holds named devices (each its collision body, [`muplace_core::BodySolid`]s in its kinematic
//! frame, at a mount pose in the simulator frame) and named obstacles (a [`Shape`] at a pose, or a closed
//! mesh). Every solid is turned into a parry3d-f64 shape once, when it is added; a query then only composes
//! poses and runs parry's distance (GJK / closed forms) over the pairs that an axis-aligned bounding-box
//! bound cannot rule out, so it allocates nothing.
//!
//! [`Scene::clearance`] is the smallest distance over every pair of solids of *different* devices and every
//! device solid against every obstacle (never a device against itself, never an obstacle against an
//! obstacle). Overlapping solids have distance 0 and make the clearance `intersecting`; a solid wholly inside
//! a mesh obstacle (whose surface it does not touch) counts as overlapping too. [`Scene::arm_clearance`] puts
//! a device's links, as capsules of a given radius, at the inverse-kinematics pose of each reachable sample
//! point and reports their smallest distance to the obstacles and to the other devices' bodies (never to the
//! device's own body, which its first link starts inside); [`Scene::arm_clearance_at`] does so with the devices
//! at candidate mounts and, for a search, measures only what could fall short of a required distance
//! ([`ArmQuery`]).

use nalgebra::{Isometry3, Point3};
use parry3d_f64::bounding_volume::{Aabb, BoundingVolume};
use parry3d_f64::math::{Pose, Rot3, Vector as PVector};
use parry3d_f64::query;
use parry3d_f64::shape::{Ball, Capsule, Cuboid, Cylinder, Shape as ParryShape, SharedShape};

use muplace_core::{BodyShape, BodySolid, Device};

use crate::{GeometryError, MeshSolid, Part, Point, Shape};

/// The result of [`Scene::clearance`].
#[derive(Debug, Clone, PartialEq)]
pub struct Clearance {
    /// The smallest distance between two solids that are checked against each other, mm (0 when some
    /// overlap; `f64::INFINITY` when the scene has no such pair).
    pub smallest_mm: f64,
    /// The scene names (device or obstacle) of the pair at the smallest distance, first the device (empty
    /// strings when there is no pair).
    pub between: (String, String),
    /// The names of the two solids of that pair (a device body's solid, e.g. `base`; an obstacle's own name).
    pub solids: (String, String),
    /// Whether some pair overlaps.
    pub intersecting: bool,
    /// The deepest penetration among the overlapping pairs, mm (0 when none overlap, or when the only
    /// overlap is a solid inside a mesh obstacle, whose depth is not computed): a measure of how far an
    /// infeasible placement is from feasible.
    pub penetration_mm: f64,
}

/// The result of [`Scene::arm_clearance`].
#[derive(Debug, Clone, PartialEq)]
pub struct ArmClearance {
    /// The smallest distance from the arm's capsules to an obstacle or another device's body, mm (0 when one
    /// overlaps; `f64::INFINITY` when nothing was checked).
    pub smallest_mm: f64,
    /// The scene name of the obstacle or device it was measured to (empty when nothing was checked).
    pub against: String,
    /// The index of the sample point (in the slice given) whose pose gave it.
    pub point_index: Option<usize>,
    /// The index of the link (in [`Device::linkage`] order) that gave it.
    pub link: usize,
    /// Whether some capsule overlaps something, at some sample point.
    pub intersecting: bool,
    /// How many sample points were reachable and so checked.
    pub points_checked: usize,
    /// How many of them put the arm closer than [`ArmQuery::required_mm`] to something (or overlapping it).
    pub blocked: usize,
}

/// How [`Scene::arm_clearance_at`] measures an arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmQuery {
    /// The radius of every link's capsule, mm (> 0).
    pub radius_mm: f64,
    /// The distance the arm must keep, mm (≥ 0): a sample whose arm comes closer, or overlaps, is `blocked`.
    pub required_mm: f64,
    /// Distances beyond this are not measured (their pairs are ruled out by bounding boxes alone), so
    /// `smallest_mm` is exact only up to it and `f64::INFINITY` beyond: `f64::INFINITY` for an exact report,
    /// `required_mm` for a search's constraint, which needs only what falls short.
    pub cutoff_mm: f64,
}

impl ArmQuery {
    /// An exact query: capsules of `radius_mm`, `blocked` below `required_mm`, every distance measured.
    ///
    /// ```
    /// let q = muplace_geometry::clearance::ArmQuery::exact(8.0, 0.0);
    /// assert!(q.cutoff_mm.is_infinite());
    /// ```
    #[must_use]
    pub fn exact(radius_mm: f64, required_mm: f64) -> Self {
        Self { radius_mm, required_mm, cutoff_mm: f64::INFINITY }
    }
}

/// One solid, its parry shape built once.
#[derive(Debug, Clone)]
struct Solid {
    name: String,
    shape: SharedShape,
    /// Solid frame → owner frame (device kinematic frame, or the simulator for an obstacle).
    local: Pose,
    /// The mesh's first vertex (solid frame) for the "wholly inside" test; `None` for a convex solid, whose
    /// own origin (its centre) lies inside it.
    mesh_vertex: Option<PVector>,
}

/// A solid placed in the simulator frame, for one query.
#[derive(Clone, Copy)]
struct Placed<'a> {
    shape: &'a dyn ParryShape,
    name: &'a str,
    pose: Pose,
    aabb: Aabb,
    /// A point of the solid (simulator frame).
    inner: PVector,
    mesh: bool,
}

impl Solid {
    fn placed(&self, owner: &Pose) -> Placed<'_> {
        let pose = *owner * self.local;
        Placed {
            shape: &*self.shape,
            name: &self.name,
            aabb: self.shape.compute_aabb(&pose),
            inner: self.mesh_vertex.map_or(pose.translation, |v| pose * v),
            mesh: self.mesh_vertex.is_some(),
            pose,
        }
    }
}

#[derive(Debug, Clone)]
struct SceneDevice {
    name: String,
    mount: Pose,
    mount_iso: Isometry3<f64>,
    solids: Vec<Solid>,
}

#[derive(Debug, Clone)]
struct SceneObstacle {
    name: String,
    /// Its solid, `local` already the pose in the simulator frame.
    solid: Solid,
}

/// Devices at their mounts and obstacles, in the simulator frame (mm), with their parry shapes built once.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    devices: Vec<SceneDevice>,
    obstacles: Vec<SceneObstacle>,
}

fn pose_of(iso: &Isometry3<f64>) -> Result<Pose, GeometryError> {
    let t = iso.translation.vector;
    let q = iso.rotation.quaternion();
    if let Some(bad) = t.iter().chain(q.coords.iter()).find(|v| !v.is_finite()) {
        return Err(GeometryError::NotFinite { key: "mount", value: *bad });
    }
    Ok(Pose::from_parts(PVector::new(t.x, t.y, t.z), Rot3::from_xyzw(q.i, q.j, q.k, q.w).normalize()))
}

fn body_solid(solid: &BodySolid) -> Result<Solid, GeometryError> {
    let positive = |key: &'static str, value: f64| {
        if value.is_finite() && value > 0.0 { Ok(value) } else { Err(GeometryError::NotPositive { key, value }) }
    };
    let shape = match solid.shape {
        BodyShape::Box { size_mm: [x, y, z] } => SharedShape::new(Cuboid::new(PVector::new(
            positive("size", x)? / 2.0,
            positive("size", y)? / 2.0,
            positive("size", z)? / 2.0,
        ))),
        BodyShape::Cylinder { radius_mm, height_mm } => {
            SharedShape::new(Cylinder::new(positive("height", height_mm)? / 2.0, positive("radius", radius_mm)?))
        }
        BodyShape::Sphere { radius_mm } => SharedShape::new(Ball::new(positive("radius", radius_mm)?)),
    };
    let [x, y, z] = solid.centre_mm;
    let local = pose_of(&Isometry3::from_parts(nalgebra::Translation3::new(x, y, z), solid.rotation))?;
    Ok(Solid { name: solid.name.clone(), shape, local, mesh_vertex: None })
}

fn mesh_solid(name: &str, mesh: &MeshSolid) -> Solid {
    let trimesh = mesh.trimesh().clone();
    let mesh_vertex = trimesh.vertices().first().copied();
    Solid { name: name.to_owned(), shape: SharedShape::new(trimesh), local: Pose::IDENTITY, mesh_vertex }
}

/// The gap between two boxes (0 when they overlap): a lower bound of the distance between what they hold.
fn aabb_gap(a: &Aabb, b: &Aabb) -> f64 {
    let d = (a.mins - b.maxs).max(b.mins - a.maxs).max(PVector::ZERO);
    d.length()
}

/// The distance between two placed solids and their penetration depth (0 unless they overlap).
fn pair_distance(a: &Placed<'_>, b: &Placed<'_>) -> (f64, f64) {
    let (sa, sb) = (a.shape, b.shape);
    // Every shape a scene holds is convex or a triangle mesh, pairs parry supports; an unsupported pair would
    // be a defect, read conservatively as touching.
    let mut d = query::distance(&a.pose, sa, &b.pose, sb).map_or(0.0, |r| r.distance);
    if d > 0.0 && wholly_inside(a, b) {
        return (0.0, 0.0);
    }
    if d <= 0.0 {
        d = 0.0;
        let depth = match query::contact(&a.pose, sa, &b.pose, sb, 0.0) {
            Ok(Some(c)) => (-c.dist).max(0.0),
            _ => 0.0,
        };
        return (d, depth);
    }
    (d, 0.0)
}

/// Whether one of two disjoint-surfaced solids lies wholly inside the other: only possible with a mesh (the
/// distance to a mesh is the distance to its surface). One point of the inner solid decides.
fn wholly_inside(a: &Placed<'_>, b: &Placed<'_>) -> bool {
    let inside = |outer: &Placed<'_>, inner: &Placed<'_>| outer.shape.contains_point(&outer.pose, inner.inner);
    (a.mesh || b.mesh) && (inside(a, b) || inside(b, a))
}

impl Scene {
    /// An empty scene.
    ///
    /// ```
    /// use muplace_geometry::clearance::Scene;
    /// let scene = Scene::new();
    /// assert!(scene.clearance().smallest_mm.is_infinite());
    /// ```
    #[must_use]
    pub fn new() -> Self {
        Self::default()
    }

    fn check_name(&self, name: &str) -> Result<(), GeometryError> {
        if self.devices.iter().any(|d| d.name == name) || self.obstacles.iter().any(|o| o.name == name) {
            return Err(GeometryError::DuplicateSceneName { name: name.to_owned() });
        }
        Ok(())
    }

    /// Adds a device named `name` whose collision body is `body` (its kinematic frame), mounted at `mount`
    /// (the pose of its kinematic frame in the simulator frame, mm). Returns its index for
    /// [`Scene::set_mount`].
    ///
    /// ```
    /// use muplace_geometry::clearance::Scene;
    /// let omni = muplace_core::catalogue_device("phantom-omni")?;
    /// let mut scene = Scene::new();
    /// let left = scene.add_device("left", omni.collision_body(), &nalgebra::Isometry3::translation(-150.0, 0.0, 0.0))?;
    /// scene.add_device("right", omni.collision_body(), &nalgebra::Isometry3::translation(150.0, 0.0, 0.0))?;
    /// let c = scene.clearance();
    /// assert!((c.smallest_mm - (300.0 - 167.4)).abs() < 1e-6 && !c.intersecting);
    /// scene.set_mount(left, &nalgebra::Isometry3::translation(0.0, 0.0, 0.0))?;
    /// assert!(scene.clearance().intersecting);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// [`GeometryError::DuplicateSceneName`] when a device or obstacle already has `name`;
    /// [`GeometryError::NotFinite`] for a mount that is not finite; [`GeometryError::NotPositive`] for a solid
    /// with a size that is not positive.
    pub fn add_device(
        &mut self,
        name: &str,
        body: &[BodySolid],
        mount: &Isometry3<f64>,
    ) -> Result<usize, GeometryError> {
        self.check_name(name)?;
        let solids = body.iter().map(body_solid).collect::<Result<Vec<_>, _>>()?;
        self.devices.push(SceneDevice { name: name.to_owned(), mount: pose_of(mount)?, mount_iso: *mount, solids });
        Ok(self.devices.len() - 1)
    }

    /// Moves device `index` (as [`Scene::add_device`] returned it) to `mount`, keeping its shapes.
    ///
    /// # Errors
    /// [`GeometryError::UnknownSceneDevice`] for an index past the last device, [`GeometryError::NotFinite`]
    /// for a mount that is not finite.
    pub fn set_mount(&mut self, index: usize, mount: &Isometry3<f64>) -> Result<(), GeometryError> {
        let known = self.device_names().join(", ");
        let pose = pose_of(mount)?;
        let device = self
            .devices
            .get_mut(index)
            .ok_or_else(|| GeometryError::UnknownSceneDevice { name: format!("#{index}"), known })?;
        device.mount = pose;
        device.mount_iso = *mount;
        Ok(())
    }

    /// Adds an obstacle named `name`: `shape` with its own frame at `pose` in the simulator frame (mm).
    ///
    /// ```
    /// use muplace_geometry::{Shape, clearance::Scene};
    /// let mut scene = Scene::new();
    /// let sector = Shape::pipe_sector(40.0, 60.0, 30.0, 120.0)?;
    /// let err = scene.add_obstacle("ring", &sector, &nalgebra::Isometry3::identity()).unwrap_err();
    /// assert!(err.to_string().contains("ring"));
    /// scene.add_obstacle("table", &Shape::cuboid([800.0, 20.0, 600.0])?, &nalgebra::Isometry3::identity())?;
    /// # Ok::<(), muplace_geometry::GeometryError>(())
    /// ```
    ///
    /// # Errors
    /// [`GeometryError::ObstacleNotSolid`] for a pipe sector or a trajectory (not supported as obstacles: use
    /// a closed mesh), [`GeometryError::DuplicateSceneName`], [`GeometryError::NotFinite`] for a bad pose.
    pub fn add_obstacle(&mut self, name: &str, shape: &Shape, pose: &Isometry3<f64>) -> Result<(), GeometryError> {
        self.check_name(name)?;
        let not_solid = |kind: &'static str, reason: &str| GeometryError::ObstacleNotSolid {
            name: name.to_owned(),
            kind,
            reason: reason.to_owned(),
        };
        let convex =
            |shape: SharedShape| Solid { name: name.to_owned(), shape, local: Pose::IDENTITY, mesh_vertex: None };
        let solid = match shape {
            Shape::Box(s) => convex(SharedShape::new(*s)),
            Shape::Sphere(s) => convex(SharedShape::new(*s)),
            Shape::Cylinder(s) => convex(SharedShape::new(*s)),
            Shape::Cone(s) => convex(SharedShape::new(*s)),
            Shape::Capsule(s) => convex(SharedShape::new(*s)),
            Shape::Mesh(m) => mesh_solid(name, m),
            Shape::PipeSector { .. } => {
                return Err(not_solid(
                    "pipe-sector",
                    "a pipe sector is not supported as an obstacle (its distance queries are not implemented); give it as a closed mesh",
                ));
            }
            Shape::Trajectory(_) => {
                return Err(not_solid(
                    "trajectory",
                    "a recorded trajectory is a set of motions, not a solid; give the obstacle as a shape or a closed mesh",
                ));
            }
        };
        let solid = Solid { local: pose_of(pose)?, ..solid };
        self.obstacles.push(SceneObstacle { name: name.to_owned(), solid });
        Ok(())
    }

    /// Adds an effective-workspace part as an obstacle: its name, shape and pose (`position`, `rotation`, here
    /// in the simulator frame). Its `mode` does not matter.
    ///
    /// # Errors
    /// As [`Scene::add_obstacle`].
    pub fn add_part_obstacle(&mut self, part: &Part) -> Result<(), GeometryError> {
        let pose = Isometry3::from_parts(nalgebra::Translation3::from(part.position), part.rotation);
        self.add_obstacle(&part.name, &part.shape, &pose)
    }

    /// Adds an obstacle named `name` given as a triangle mesh (vertices in mm, simulator frame after `pose`),
    /// after checking it is a closed solid.
    ///
    /// ```
    /// use muplace_geometry::clearance::Scene;
    /// let v = vec![[0.0, 0.0, 0.0], [10.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 10.0]];
    /// let mut scene = Scene::new();
    /// let open = scene.add_obstacle_mesh("lid", &v, &[[0, 2, 1], [0, 1, 3], [0, 3, 2]], &nalgebra::Isometry3::identity());
    /// assert!(open.unwrap_err().to_string().contains("not a solid"));
    /// scene.add_obstacle_mesh("tetra", &v, &[[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], &nalgebra::Isometry3::identity())?;
    /// # Ok::<(), muplace_geometry::GeometryError>(())
    /// ```
    ///
    /// # Errors
    /// [`GeometryError::ObstacleNotSolid`] for a mesh that is open, inconsistently oriented, self-intersecting
    /// or empty (naming the failed check), and the errors of [`Scene::add_obstacle`].
    pub fn add_obstacle_mesh(
        &mut self,
        name: &str,
        vertices: &[[f64; 3]],
        triangles: &[[usize; 3]],
        pose: &Isometry3<f64>,
    ) -> Result<(), GeometryError> {
        let mesh = MeshSolid::new(vertices, triangles, name.as_ref()).map_err(|e| match e {
            GeometryError::MeshNotClosed { check, .. } => {
                GeometryError::ObstacleNotSolid { name: name.to_owned(), kind: "mesh", reason: check }
            }
            GeometryError::MeshFormat { reason, .. } => {
                GeometryError::ObstacleNotSolid { name: name.to_owned(), kind: "mesh", reason }
            }
            other => other,
        })?;
        self.add_obstacle(name, &Shape::Mesh(Box::new(mesh)), pose)
    }

    /// The devices' names, in the order added.
    #[must_use]
    pub fn device_names(&self) -> Vec<&str> {
        self.devices.iter().map(|d| d.name.as_str()).collect()
    }

    /// The obstacles' names, in the order added.
    #[must_use]
    pub fn obstacle_names(&self) -> Vec<&str> {
        self.obstacles.iter().map(|o| o.name.as_str()).collect()
    }

    /// The index of the device named `name`.
    #[must_use]
    pub fn device_index(&self, name: &str) -> Option<usize> {
        self.devices.iter().position(|d| d.name == name)
    }

    /// The mount of device `index`, if there is one.
    #[must_use]
    pub fn mount(&self, index: usize) -> Option<&Isometry3<f64>> {
        self.devices.get(index).map(|d| &d.mount_iso)
    }

    /// The clearance of the scene at the devices' current mounts (see the module's documentation).
    #[must_use]
    pub fn clearance(&self) -> Clearance {
        self.clearance_with(|k| self.devices[k].mount)
    }

    /// The clearance with device `k` at `mounts[k]` instead of its own mount (devices past the end of
    /// `mounts` keep theirs): the query an optimiser makes for each candidate, from several threads at once
    /// (a `Scene` is `Sync`; this takes `&self` and allocates nothing).
    ///
    /// ```
    /// use muplace_geometry::clearance::Scene;
    /// use nalgebra::Isometry3;
    /// let omni = muplace_core::catalogue_device("phantom-omni")?;
    /// let mut scene = Scene::new();
    /// scene.add_device("left", omni.collision_body(), &Isometry3::identity())?;
    /// scene.add_device("right", omni.collision_body(), &Isometry3::identity())?;
    /// let apart = [Isometry3::translation(-150.0, 0.0, 0.0), Isometry3::translation(150.0, 0.0, 0.0)];
    /// assert!(!scene.clearance_at(&apart)?.intersecting);
    /// assert!(scene.clearance().intersecting); // both at their own mount, the origin
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    ///
    /// # Errors
    /// [`GeometryError::NotFinite`] for a mount that is not finite.
    pub fn clearance_at(&self, mounts: &[Isometry3<f64>]) -> Result<Clearance, GeometryError> {
        let mut poses = [Pose::IDENTITY; 8];
        if mounts.len() > poses.len() {
            // Many devices: one allocation for their poses.
            let poses: Vec<Pose> = mounts.iter().map(pose_of).collect::<Result<_, _>>()?;
            return Ok(self.clearance_with(|k| poses.get(k).copied().unwrap_or(self.devices[k].mount)));
        }
        for (pose, mount) in poses.iter_mut().zip(mounts) {
            *pose = pose_of(mount)?;
        }
        Ok(self.clearance_with(|k| if k < mounts.len() { poses[k] } else { self.devices[k].mount }))
    }

    fn clearance_with(&self, mount: impl Fn(usize) -> Pose) -> Clearance {
        let mut best = Best::new();
        for (i, a) in self.devices.iter().enumerate() {
            let mount_a = mount(i);
            for sa in &a.solids {
                let pa = sa.placed(&mount_a);
                for (j, b) in self.devices.iter().enumerate().skip(i + 1) {
                    let mount_b = mount(j);
                    for sb in &b.solids {
                        best.consider(&pa, &sb.placed(&mount_b), &a.name, &b.name);
                    }
                }
                for o in &self.obstacles {
                    best.consider(&pa, &o.solid.placed(&Pose::IDENTITY), &a.name, &o.name);
                }
            }
        }
        best.into_clearance()
    }

    /// The clearance of the device named `device_name`'s arm at `samples` (simulator frame, mm): at each
    /// sample the device reaches (within its joint limits), its links ([`Device::linkage_reaching`]) become
    /// capsules of `radius_mm` and are measured against every obstacle and every other device's body.
    /// `device` is the device whose body was added under `device_name` (the scene keeps shapes, not devices).
    /// Every device stands at its own mount; [`Scene::arm_clearance_at`] takes others.
    ///
    /// # Errors
    /// [`GeometryError::UnknownSceneDevice`] when the scene has no device `device_name`;
    /// [`GeometryError::NotPositive`] (`arm_radius`) for a radius that is not a positive finite number.
    pub fn arm_clearance(
        &self,
        device_name: &str,
        device: &dyn Device,
        samples: &[Point],
        radius_mm: f64,
    ) -> Result<ArmClearance, GeometryError> {
        let own = self.device_index(device_name).ok_or_else(|| GeometryError::UnknownSceneDevice {
            name: device_name.to_owned(),
            known: self.device_names().join(", "),
        })?;
        let mounts: Vec<Isometry3<f64>> = self.devices.iter().map(|d| d.mount_iso).collect();
        self.arm_clearance_at(own, device, &mounts, samples, &ArmQuery::exact(radius_mm, 0.0))
    }

    /// The clearance of device `own`'s arm (its index, as [`Scene::add_device`] returned it) with device `k` at
    /// `mounts[k]` (devices past the end of `mounts` at their own): as [`Scene::arm_clearance`], measured as
    /// `query` says. Takes `&self`, so an optimiser calls it from several threads at once.
    ///
    /// ```
    /// use muplace_geometry::clearance::{ArmQuery, Scene};
    /// use muplace_geometry::{Point, Shape};
    /// use nalgebra::Isometry3;
    /// let omni = muplace_core::PhantomDevice::omni();
    /// let mut scene = Scene::new();
    /// let scope = scene.add_device("scope", &[], &Isometry3::identity())?;
    /// // A ball around a tip the device reaches: the rod ends inside it.
    /// scene.add_obstacle("ball", &Shape::sphere(10.0)?, &Isometry3::translation(0.0, 40.0, 180.0))?;
    /// let tip = [Point::new(0.0, 40.0, 180.0)];
    /// let query = ArmQuery::exact(5.0, 0.0);
    /// let here = scene.arm_clearance_at(scope, &omni, &[Isometry3::identity()], &tip, &query)?;
    /// assert_eq!((here.points_checked, here.blocked, here.intersecting), (1, 1, true));
    /// // Mounted 400 mm to the side, the device does not reach the tip: nothing is checked.
    /// let aside = scene.arm_clearance_at(scope, &omni, &[Isometry3::translation(400.0, 0.0, 0.0)], &tip, &query)?;
    /// assert_eq!((aside.points_checked, aside.blocked), (0, 0));
    /// # Ok::<(), muplace_geometry::GeometryError>(())
    /// ```
    ///
    /// # Errors
    /// [`GeometryError::UnknownSceneDevice`] for an index past the last device; [`GeometryError::NotPositive`]
    /// (`arm_radius`) for a radius that is not a positive finite number; [`GeometryError::NotFinite`] for a
    /// mount that is not finite.
    pub fn arm_clearance_at(
        &self,
        own: usize,
        device: &dyn Device,
        mounts: &[Isometry3<f64>],
        samples: &[Point],
        query: &ArmQuery,
    ) -> Result<ArmClearance, GeometryError> {
        let radius_mm = query.radius_mm;
        if !(radius_mm.is_finite() && radius_mm > 0.0) {
            return Err(GeometryError::NotPositive { key: "arm_radius", value: radius_mm });
        }
        if own >= self.devices.len() {
            return Err(GeometryError::UnknownSceneDevice {
                name: format!("#{own}"),
                known: self.device_names().join(", "),
            });
        }
        let mount_of = |k: usize| mounts.get(k).copied().unwrap_or(self.devices[k].mount_iso);
        let mount = mount_of(own);
        // Everything the arm is measured against, placed once: the obstacles, then the other devices' solids.
        let mut targets: Vec<(Placed<'_>, &str)> =
            self.obstacles.iter().map(|o| (o.solid.placed(&Pose::IDENTITY), o.name.as_str())).collect();
        for (j, other) in self.devices.iter().enumerate().filter(|(j, _)| *j != own) {
            let pose = pose_of(&mount_of(j))?;
            targets.extend(other.solids.iter().map(|s| (s.placed(&pose), other.name.as_str())));
        }
        pose_of(&mount)?;
        // One box around every target: a capsule farther from it than the cutoff and the requirement needs no
        // pair measured.
        let all = targets.iter().map(|(t, _)| t.aabb).reduce(|a, b| a.merged(&b));
        let mut result = ArmClearance {
            smallest_mm: f64::INFINITY,
            against: String::new(),
            point_index: None,
            link: 0,
            intersecting: false,
            points_checked: 0,
            blocked: 0,
        };
        let mut best_target: &str = "";
        for (k, sample) in samples.iter().enumerate() {
            let local: Point3<f64> = mount.inverse_transform_point(sample);
            if !device.reachable(&local) {
                continue;
            }
            result.points_checked += 1;
            let mut blocked = false;
            for (l, [a, b]) in device.linkage_reaching(&local).iter().enumerate() {
                let (a, b) = (mount * a, mount * b);
                let (a, b) = (PVector::new(a.x, a.y, a.z), PVector::new(b.x, b.y, b.z));
                let capsule = Capsule::new(a, b, radius_mm);
                let arm = Placed {
                    shape: &capsule,
                    name: "",
                    pose: Pose::IDENTITY,
                    aabb: capsule.compute_aabb(&Pose::IDENTITY),
                    inner: (a + b) / 2.0,
                    mesh: false,
                };
                // A pair is measured when it could overlap, fall short of the requirement, or beat the smallest
                // distance so far within the cutoff.
                let needed = |gap: f64, smallest: f64| {
                    gap <= 0.0 || gap < query.required_mm || gap < smallest.min(query.cutoff_mm)
                };
                if all.is_none_or(|all| !needed(aabb_gap(&arm.aabb, &all), result.smallest_mm)) {
                    continue;
                }
                for (target, name) in &targets {
                    if !needed(aabb_gap(&arm.aabb, &target.aabb), result.smallest_mm) {
                        continue;
                    }
                    let (d, _) = pair_distance(&arm, target);
                    result.intersecting |= d <= 0.0;
                    blocked |= d <= 0.0 || d < query.required_mm;
                    if d < result.smallest_mm && d <= query.cutoff_mm {
                        result.smallest_mm = d;
                        result.point_index = Some(k);
                        result.link = l;
                        best_target = *name;
                    }
                }
            }
            result.blocked += usize::from(blocked);
        }
        best_target.clone_into(&mut result.against);
        Ok(result)
    }
}

/// The running minimum of [`Scene::clearance`].
struct Best<'a> {
    smallest: f64,
    between: (&'a str, &'a str),
    solids: (&'a str, &'a str),
    intersecting: bool,
    penetration: f64,
}

impl<'a> Best<'a> {
    fn new() -> Self {
        Self { smallest: f64::INFINITY, between: ("", ""), solids: ("", ""), intersecting: false, penetration: 0.0 }
    }

    fn consider(&mut self, a: &Placed<'a>, b: &Placed<'a>, name_a: &'a str, name_b: &'a str) {
        let gap = aabb_gap(&a.aabb, &b.aabb);
        // The box gap bounds the distance from below: a pair that cannot beat the best (or overlap) is skipped.
        if gap > 0.0 && gap >= self.smallest {
            return;
        }
        let (d, depth) = pair_distance(a, b);
        if d <= 0.0 {
            self.intersecting = true;
            self.penetration = self.penetration.max(depth);
        }
        if d < self.smallest {
            self.smallest = d;
            self.between = (name_a, name_b);
            self.solids = (a.name, b.name);
        }
    }

    fn into_clearance(self) -> Clearance {
        Clearance {
            smallest_mm: self.smallest,
            between: (self.between.0.to_owned(), self.between.1.to_owned()),
            solids: (self.solids.0.to_owned(), self.solids.1.to_owned()),
            intersecting: self.intersecting,
            penetration_mm: self.penetration,
        }
    }
}
