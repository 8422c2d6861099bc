//! `trajectory.csv`: decimated rows, one per vehicle per sample time.

use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

use shoal_core::{Quat, Vec3};

/// Column names of trajectory.csv, in order.
pub const TRAJECTORY_COLUMNS: [&str; 17] = [
    "t_s",
    "vehicle",
    "x_m",
    "y_m",
    "z_m",
    "qw",
    "qx",
    "qy",
    "qz",
    "vx_m_s",
    "vy_m_s",
    "vz_m_s",
    "ux_m_s",
    "uy_m_s",
    "uz_m_s",
    "thrust_n",
    "saturated",
];

pub(crate) struct Trajectory {
    w: csv::Writer<BufWriter<File>>,
    row: Vec<String>,
}

fn num(v: f64) -> String {
    // Rust's shortest round-trip formatting: deterministic and exact.
    format!("{v}")
}

impl Trajectory {
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let mut w = csv::Writer::from_writer(BufWriter::new(File::create(path)?));
        w.write_record(TRAJECTORY_COLUMNS).map_err(std::io::Error::other)?;
        Ok(Self { w, row: Vec::with_capacity(TRAJECTORY_COLUMNS.len()) })
    }

    pub fn rows(
        &mut self,
        t: f64,
        ids: &[String],
        x: &[Vec3],
        q: &[Quat],
        v: &[Vec3],
        u: &[Vec3],
        thrust: &[f64],
        saturated: &[bool],
    ) -> std::io::Result<()> {
        for i in 0..x.len() {
            self.row.clear();
            self.row.push(num(t));
            self.row.push(ids[i].clone());
            self.row.extend(x[i].iter().map(|c| num(*c)));
            let qi = q[i].quaternion();
            self.row.extend([qi.w, qi.i, qi.j, qi.k].map(num));
            self.row.extend(v[i].iter().map(|c| num(*c)));
            self.row.extend(u[i].iter().map(|c| num(*c)));
            self.row.push(num(thrust[i]));
            // 1 when a thruster was at its limit in the step before the sample (rigid plant).
            self.row.push(if saturated[i] { "1" } else { "0" }.to_string());
            self.w.write_record(&self.row).map_err(std::io::Error::other)?;
        }
        Ok(())
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}
