//! The scene's state shared by the primitives: the look, its scale and origin (the GPU's
//! coordinates are relative to it), each vehicle's colour, size and heading, the framing box of
//! everything seen so far, the orbit camera's box of the fleet now, what flashes, and the camera
//! of the current frame.

use nalgebra::{Matrix4, Translation3, UnitQuaternion};
use shoal_core::{HullShape, Quat, Vec3};

use crate::camera::{self, Camera, Framing, Pose, View};
use crate::palette::{linear_opaque, vehicle_colour};
use crate::{Look, ObstacleLook, RenderError, Settings, Snapshot};

/// One scene, advanced snapshot by snapshot.
pub(crate) struct Scene {
    pub look: Look,
    pub settings: Settings,
    /// Each vehicle's colour (linear, opaque).
    pub colours: Vec<[f32; 4]>,
    /// Each vehicle's bounding radius, m (points: `point_radius`).
    pub sizes: Vec<f64>,
    /// The radius a point vehicle is drawn with, m.
    pub point_radius: f64,
    /// The GPU's origin: the centre of the starting scene.
    pub origin: Vec3,
    /// The starting scene's radius, m.
    pub radius0: f64,
    /// The seabed's height, m (fixed at the start).
    pub floor_z: f64,
    /// Everything seen so far (clip distances).
    pub framing: Framing,
    /// What the orbit camera frames: the fleet now, with the obstacles near it, grown at once
    /// and shrunk smoothly, so the vehicles stay large enough to see as the fleet gathers.
    pub view_box: Option<Framing>,
    /// Per vehicle and per obstacle: whether it flashes in this frame (a violation).
    pub flash_vehicles: Vec<bool>,
    /// Per obstacle, the same.
    pub flash_obstacles: Vec<bool>,
    /// The events up to this frame's time.
    pub events_so_far: usize,
    /// Each vehicle's attitude as drawn.
    pub headings: Vec<Quat>,
    /// The followed vehicle's last horizontal heading (kept while it points up or down).
    follow_heading: Vec3,
    /// The previous frame's positions (empty before the first).
    last_positions: Vec<Vec3>,
    /// The camera of the current frame.
    pub view: View,
}

impl Scene {
    pub fn new(mut look: Look, settings: Settings) -> Self {
        // A point has no attitude to show: it faces where it goes.
        for v in look.vehicles.iter_mut().filter(|v| v.hull == HullShape::Point) {
            v.face_motion = true;
        }
        // Scene scale: the starting fleet and every obstacle.
        let mut framing = Framing::empty();
        let sizes: Vec<f64> = look.vehicles.iter().map(|v| v.hull.bounding_radius()).collect();
        for (p, r) in look.start.iter().zip(&sizes) {
            framing.add(p, *r);
        }
        for o in &look.obstacles {
            framing.add(&o.centre, o.reaction_radius);
        }
        if look.start.is_empty() && look.obstacles.is_empty() {
            framing.add(&Vec3::zeros(), 1.0);
        }
        let (origin, radius0) = (framing.centre(), framing.radius());
        let point_radius = 0.012 * radius0;
        let sizes = sizes.iter().map(|&r| if r > 0.0 { r } else { point_radius }).collect();
        let view = View {
            pose: Pose { eye: origin + Vec3::new(0.0, -3.0 * radius0, radius0), target: origin },
            fov_y: settings.fov_deg.to_radians(),
            width: settings.width,
            height: settings.height,
            near: 0.01,
            far: 1e4,
        };
        let (look_n, look_m) = (look.vehicles.len(), look.obstacles.len());
        Self {
            colours: (0..look.vehicles.len()).map(|i| linear_opaque(vehicle_colour(i, look.vehicles.len()))).collect(),
            headings: look.vehicles.iter().map(|_| Quat::identity()).collect(),
            floor_z: framing.min.z - (0.1 * radius0).max(0.5),
            look,
            settings,
            sizes,
            point_radius,
            origin,
            radius0,
            framing,
            view_box: None,
            flash_vehicles: vec![false; look_n],
            flash_obstacles: vec![false; look_m],
            events_so_far: 0,
            follow_heading: Vec3::x(),
            last_positions: Vec::new(),
            view,
        }
    }

    /// Advances to `snap`: the framing, the headings and the camera.
    pub fn advance(&mut self, snap: &Snapshot) -> Result<(), RenderError> {
        self.check(snap)?;
        for (i, p) in snap.positions.iter().enumerate() {
            self.framing.add(p, self.sizes[i]);
        }
        for o in self.look.obstacles.iter().filter(|o| snap.t >= o.appear_at) {
            self.framing.add(&o.centre, o.reaction_radius);
        }
        self.frame_fleet(snap);
        self.flash(snap.t);
        self.turn(snap);
        self.place_camera(snap);
        self.last_positions.clear();
        self.last_positions.extend_from_slice(&snap.positions);
        Ok(())
    }

    /// The orbit camera's box: the vehicles now and the obstacles within reach of them, at least
    /// a few hulls across; it grows at once (nothing leaves the frame) and shrinks by a tenth of
    /// the difference a frame (the view settles on the gathered fleet without jumps).
    fn frame_fleet(&mut self, snap: &Snapshot) {
        let mut now = Framing::empty();
        for (p, r) in snap.positions.iter().zip(&self.sizes) {
            now.add(p, *r);
        }
        let (c, r) = (now.centre(), now.radius());
        for o in self.look.obstacles.iter().filter(|o| snap.t >= o.appear_at) {
            if (o.centre - c).norm() - o.reaction_radius <= 1.5 * r {
                now.add(&o.centre, o.reaction_radius);
            }
        }
        // At least six of the largest hull across, so a gathered fleet is not one blob.
        let least = 3.0 * self.sizes.iter().copied().fold(self.point_radius, f64::max);
        let (c, half) = (now.centre(), 0.5 * (now.max - now.min));
        let half = half.sup(&Vec3::repeat(least));
        now = Framing { min: c - half, max: c + half };
        self.view_box = Some(match self.view_box {
            None => now,
            Some(b) => {
                const SHRINK: f64 = 0.1;
                let min = b.min + SHRINK * (now.min - b.min);
                let max = b.max + SHRINK * (now.max - b.max);
                Framing { min: min.inf(&now.min), max: max.sup(&now.max) }
            }
        });
    }

    /// Which vehicles and obstacles flash at `t`: those of an event in the last two seconds of
    /// video, blinking three times a second.
    fn flash(&mut self, t: f64) {
        const FLASH_VIDEO_S: f64 = 2.0;
        let speed = self.settings.speed.max(1e-9);
        self.flash_vehicles.iter_mut().for_each(|f| *f = false);
        self.flash_obstacles.iter_mut().for_each(|f| *f = false);
        self.events_so_far = self.look.events.partition_point(|e| e.t <= t);
        // Only the events of the last two seconds of video can flash (events are in time order).
        let first = self.look.events.partition_point(|e| e.t < t - FLASH_VIDEO_S * speed);
        for e in &self.look.events[first.min(self.events_so_far)..self.events_so_far] {
            let since = (t - e.t) / speed;
            if since > FLASH_VIDEO_S || (since * 6.0).floor() as i64 % 2 == 1 {
                continue;
            }
            for &i in &e.vehicles {
                if let Some(f) = self.flash_vehicles.get_mut(i) {
                    *f = true;
                }
            }
            if let Some(f) = e.obstacle.and_then(|o| self.flash_obstacles.get_mut(o)) {
                *f = true;
            }
        }
    }

    /// Metres per pixel at the camera's target (the scale bar's).
    pub fn metres_per_px(&self) -> f64 {
        (self.view.pose.target - self.view.pose.eye).norm() / self.px_per_rad()
    }

    /// Why `snap` does not fit this scene, if it does not.
    fn check(&self, snap: &Snapshot) -> Result<(), RenderError> {
        let n = self.look.vehicles.len();
        if snap.positions.len() != n || snap.attitudes.len() != n {
            return Err(RenderError::Settings(format!(
                "a snapshot of {} positions and {} attitudes for a scene of {n} vehicles",
                snap.positions.len(),
                snap.attitudes.len()
            )));
        }
        if let Some(i) = (0..n).find(|&i| {
            !snap.positions[i].iter().all(|c| c.is_finite()) || !snap.attitudes[i].coords.iter().all(|c| c.is_finite())
        }) {
            return Err(RenderError::Settings(format!(
                "vehicle {} has a non-finite pose at t = {} s",
                self.look.vehicles[i].name, snap.t
            )));
        }
        Ok(())
    }

    /// Each vehicle's heading: its attitude, or (facing its motion) the way it moved.
    fn turn(&mut self, snap: &Snapshot) {
        for (i, p) in snap.positions.iter().enumerate() {
            if !self.look.vehicles[i].face_motion {
                self.headings[i] = snap.attitudes[i];
                continue;
            }
            if let Some(last) = self.last_positions.get(i) {
                let d = p - last;
                if d.norm() > 1e-9 {
                    let yaw = d.y.atan2(d.x);
                    let pitch = -(d.z / d.norm()).clamp(-1.0, 1.0).asin();
                    self.headings[i] = UnitQuaternion::from_euler_angles(0.0, pitch, yaw);
                }
            }
        }
    }

    /// The camera of this frame, with clip distances that hold the whole scene.
    fn place_camera(&mut self, snap: &Snapshot) {
        let s = &self.settings;
        let aspect = s.width as f64 / s.height as f64;
        let fov_y = s.fov_deg.to_radians();
        let follow = match s.camera {
            Camera::Follow { vehicle } => {
                let fwd = self.headings[vehicle] * Vec3::x();
                let flat = Vec3::new(fwd.x, fwd.y, 0.0);
                if flat.norm() > 0.1 {
                    self.follow_heading = flat.normalize();
                }
                Some((snap.positions[vehicle], self.follow_heading, self.sizes[vehicle]))
            }
            _ => None,
        };
        let boxed = self.view_box.unwrap_or(self.framing);
        let pose = camera::place(&s.camera, snap.t, &boxed, fov_y, aspect, follow);
        let reach = (pose.eye - self.framing.centre()).norm() + 6.0 * self.framing.radius().max(self.radius0);
        let d = (pose.target - pose.eye).norm();
        let far = reach.max(2.0 * d);
        let near = (0.01 * d).max(far * 2e-6).max(1e-4);
        self.view = View { pose, fov_y, width: s.width, height: s.height, near, far };
    }

    /// The obstacles present at `t`, in the look's order.
    pub fn present(&self, t: f64) -> impl Iterator<Item = &ObstacleLook> {
        self.look.obstacles.iter().filter(move |ob| t >= ob.appear_at)
    }

    /// Pixels per radian at the centre of the frame.
    pub fn px_per_rad(&self) -> f64 {
        0.5 * self.settings.height as f64 / (0.5 * self.view.fov_y).tan()
    }

    /// The model matrix (GPU coordinates) of a body at `p` in attitude `q`, scaled by `scale`.
    pub fn model(&self, p: &Vec3, q: &Quat, scale: f64) -> [[f32; 4]; 4] {
        let m: Matrix4<f64> =
            Translation3::from(p - self.origin).to_homogeneous() * q.to_homogeneous() * Matrix4::new_scaling(scale);
        m.cast::<f32>().into()
    }

    /// A point in GPU coordinates.
    pub fn gpu(&self, p: &Vec3) -> [f32; 3] {
        let v = p - self.origin;
        [v.x as f32, v.y as f32, v.z as f32]
    }
}
