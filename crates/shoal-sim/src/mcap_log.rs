//! `trajectory.mcap`: the run as Foxglove reads it — a `foxglove.FrameTransform` per vehicle per
//! recorded sample on `/tf` (world → vehicle id) and a `foxglove.SceneUpdate` per sample on
//! `/scene` (each vehicle's hull, the obstacles' collision spheres and reaction shells), JSON
//! encoded, stamped with simulated time. Open the file in Foxglove and add a 3D panel.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use serde_json::{Value, json};
use shoal_core::{HullShape, Obstacle, Quat, Vec3};

/// Topic of the per-vehicle transforms.
pub const TF_TOPIC: &str = "/tf";
/// Topic of the scene.
pub const SCENE_TOPIC: &str = "/scene";

// Reduced JSON Schemas: Foxglove recognises the messages by schema name; these describe the
// fields written here.
const FRAME_TRANSFORM_SCHEMA: &str = r#"{"title":"foxglove.FrameTransform","type":"object","properties":{"timestamp":{"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}},"parent_frame_id":{"type":"string"},"child_frame_id":{"type":"string"},"translation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"}}},"rotation":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"},"z":{"type":"number"},"w":{"type":"number"}}}}}"#;
const SCENE_UPDATE_SCHEMA: &str = r#"{"title":"foxglove.SceneUpdate","type":"object","properties":{"deletions":{"type":"array"},"entities":{"type":"array","items":{"type":"object","properties":{"timestamp":{"type":"object"},"frame_id":{"type":"string"},"id":{"type":"string"},"lifetime":{"type":"object"},"frame_locked":{"type":"boolean"},"metadata":{"type":"array"},"arrows":{"type":"array"},"cubes":{"type":"array"},"spheres":{"type":"array"},"cylinders":{"type":"array"},"lines":{"type":"array"},"triangles":{"type":"array"},"texts":{"type":"array"},"models":{"type":"array"}}}}}}"#;

pub(crate) struct McapLog {
    w: mcap::Writer<BufWriter<File>>,
    tf: u16,
    scene: u16,
    seq: u32,
    hulls: Vec<HullShape>,
    obstacles: Vec<Obstacle>,
}

fn err(e: mcap::McapError) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

fn stamp(t: f64) -> (u64, Value) {
    let ns = (t.max(0.0) * 1e9).round() as u64;
    (ns, json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000}))
}

fn pose(p: &Vec3, q: &Quat) -> Value {
    let c = q.quaternion();
    json!({"position": {"x": p.x, "y": p.y, "z": p.z}, "orientation": {"x": c.i, "y": c.j, "z": c.k, "w": c.w}})
}

/// A scene entity's primitives.
#[derive(Default)]
struct Shapes {
    cubes: Vec<Value>,
    spheres: Vec<Value>,
    cylinders: Vec<Value>,
    arrows: Vec<Value>,
}

fn entity(ts: &Value, frame: &str, id: &str, s: Shapes) -> Value {
    json!({
        "timestamp": ts, "frame_id": frame, "id": id, "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": true,
        "metadata": [], "arrows": s.arrows, "cubes": s.cubes, "spheres": s.spheres, "cylinders": s.cylinders, "lines": [],
        "triangles": [], "texts": [], "models": []
    })
}

/// Vehicle `i`'s colour in a fleet of `n`: shoal-core's palette, the figures' and the video's.
fn colour(i: usize, n: usize) -> Value {
    let [r, g, b] = shoal_core::palette::vehicle_rgb_f32(i, n);
    json!({"r": r, "g": g, "b": b, "a": 1.0})
}

/// The obstacles' colour, the figures' and the video's.
fn obstacle_colour() -> Value {
    let [r, g, b] = shoal_core::palette::OBSTACLE_RGB.map(|c| f32::from(c) / 255.0);
    json!({"r": r, "g": g, "b": b, "a": 1.0})
}

impl McapLog {
    pub fn create(path: &Path, hulls: Vec<HullShape>, obstacles: Vec<Obstacle>) -> std::io::Result<Self> {
        let file = BufWriter::new(File::create(path)?);
        let mut w =
            mcap::WriteOptions::new().compression(None).profile("").library("shoal").create(file).map_err(err)?;
        let tf_schema =
            w.add_schema("foxglove.FrameTransform", "jsonschema", FRAME_TRANSFORM_SCHEMA.as_bytes()).map_err(err)?;
        let scene_schema =
            w.add_schema("foxglove.SceneUpdate", "jsonschema", SCENE_UPDATE_SCHEMA.as_bytes()).map_err(err)?;
        let tf = w.add_channel(tf_schema, TF_TOPIC, "json", &BTreeMap::new()).map_err(err)?;
        let scene = w.add_channel(scene_schema, SCENE_TOPIC, "json", &BTreeMap::new()).map_err(err)?;
        Ok(Self { w, tf, scene, seq: 0, hulls, obstacles })
    }

    fn write(&mut self, channel: u16, ns: u64, v: &Value) -> std::io::Result<()> {
        let data = serde_json::to_vec(v).map_err(std::io::Error::other)?;
        let h =
            mcap::records::MessageHeader { channel_id: channel, sequence: self.seq, log_time: ns, publish_time: ns };
        self.seq += 1;
        self.w.write_to_known_channel(&h, &data).map_err(err)
    }

    /// One recorded sample: a transform per vehicle, then the scene.
    pub fn rows(&mut self, t: f64, ids: &[String], x: &[Vec3], q: &[Quat]) -> std::io::Result<()> {
        let (ns, ts) = stamp(t);
        for i in 0..x.len() {
            let c = q[i].quaternion();
            let tf = json!({
                "timestamp": ts, "parent_frame_id": "world", "child_frame_id": ids[i],
                "translation": {"x": x[i].x, "y": x[i].y, "z": x[i].z},
                "rotation": {"x": c.i, "y": c.j, "z": c.k, "w": c.w}
            });
            self.write(self.tf, ns, &tf)?;
        }
        let origin = pose(&Vec3::zeros(), &Quat::identity());
        let mut entities = Vec::new();
        for (i, id) in ids.iter().enumerate() {
            let col = colour(i, self.hulls.len());
            let mut shapes = match &self.hulls[i] {
                HullShape::Cuboid { half_extents: [a, b, c] } => Shapes {
                    cubes: vec![
                        json!({"pose": origin, "size": {"x": 2.0 * a, "y": 2.0 * b, "z": 2.0 * c}, "color": col}),
                    ],
                    ..Shapes::default()
                },
                // A torpedo's capsule along body x: a cylinder (Foxglove's are along their z, so
                // turned 90° about y) between two spheres.
                HullShape::Capsule { radius, length } => {
                    let along_x = Quat::from_axis_angle(&Vec3::y_axis(), std::f64::consts::FRAC_PI_2);
                    let d = 2.0 * radius;
                    let end = |x: f64| json!({"pose": pose(&Vec3::new(x, 0.0, 0.0), &Quat::identity()), "size": {"x": d, "y": d, "z": d}, "color": col});
                    Shapes {
                        cylinders: vec![
                            json!({"pose": pose(&Vec3::zeros(), &along_x), "size": {"x": d, "y": d, "z": length},
                            "bottom_scale": 1.0, "top_scale": 1.0, "color": col}),
                        ],
                        spheres: vec![end(0.5 * length), end(-0.5 * length)],
                        ..Shapes::default()
                    }
                }
                h => {
                    let d = 2.0 * h.bounding_radius().max(0.1);
                    Shapes {
                        spheres: vec![json!({"pose": origin, "size": {"x": d, "y": d, "z": d}, "color": col})],
                        ..Shapes::default()
                    }
                }
            };
            // The heading mark: an arrow along the body's x axis.
            let len = 2.0 * self.hulls[i].bounding_radius().max(0.2);
            let arrow = json!({"pose": origin, "shaft_length": 0.7 * len, "shaft_diameter": 0.05 * len,
                "head_length": 0.3 * len, "head_diameter": 0.12 * len, "color": col});
            shapes.arrows.push(arrow);
            entities.push(entity(&ts, id, id, shapes));
        }
        for o in self.obstacles.iter().filter(|o| o.is_present(t)) {
            let p = pose(&o.centre, &Quat::identity());
            let (r, big_r) = (2.0 * o.collision_radius, 2.0 * o.diagnostic_radius);
            let spheres = vec![
                json!({"pose": p, "size": {"x": r, "y": r, "z": r}, "color": obstacle_colour()}),
                json!({"pose": p, "size": {"x": big_r, "y": big_r, "z": big_r}, "color": {"r": 1.0, "g": 0.6, "b": 0.1, "a": 0.15}}),
            ];
            entities.push(entity(&ts, "world", o.id.as_str(), Shapes { spheres, ..Shapes::default() }));
        }
        self.write(self.scene, ns, &json!({"deletions": [], "entities": entities}))
    }

    pub fn finish(&mut self) -> std::io::Result<()> {
        self.w.finish().map(|_| ()).map_err(err)
    }
}
