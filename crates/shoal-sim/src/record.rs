//! `trajectory.csv`: decimated rows, one per vehicle per sample time.

use std::fs::File;
use std::io::{Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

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

/// One output sample of the fleet: per vehicle, what trajectory.csv has a column for.
pub(crate) struct Sample<'a> {
    /// Positions, m.
    pub x: &'a [Vec3],
    /// Attitudes.
    pub q: &'a [Quat],
    /// Velocities, m/s.
    pub v: &'a [Vec3],
    /// Commands tracked, m/s.
    pub u: &'a [Vec3],
    /// Σ|f| over the thrusters, N.
    pub thrust: &'a [f64],
    /// A thruster at its limit in the step before.
    pub saturated: &'a [bool],
}

impl Sample<'_> {
    /// The first vehicle with a non-finite number in its row, and which quantity it is: such a
    /// row is never written (the run ends as diverged instead).
    pub fn non_finite(&self) -> Option<(usize, &'static str)> {
        let finite = |v: &Vec3| v.iter().all(|c| c.is_finite());
        (0..self.x.len()).find_map(|i| {
            let q = self.q.get(i).is_none_or(|q| q.coords.iter().all(|c| c.is_finite()));
            [
                ("position", finite(&self.x[i])),
                ("attitude", q),
                ("velocity", self.v.get(i).is_none_or(finite)),
                ("command", self.u.get(i).is_none_or(finite)),
                ("thrust", self.thrust.get(i).is_none_or(|f| f.is_finite())),
            ]
            .into_iter()
            .find(|(_, ok)| !ok)
            .map(|(what, _)| (i, what))
        })
    }
}

/// A CSV file written whole samples at a time: each sample's rows are formatted into a buffer
/// that goes to the kernel, in one write, once it holds [`WholeRows::WRITE_AT`] bytes (and at
/// every flush: each summary checkpoint, the end), so a run killed at any moment (SIGKILL)
/// leaves whole rows only, and a run makes a write per 64 KiB rather than one per sample.
struct WholeRows {
    file: File,
    buffer: Vec<u8>,
}

impl WholeRows {
    /// Bytes buffered before they are written.
    const WRITE_AT: usize = 64 * 1024;

    fn create(path: &Path, header: &[&str]) -> std::io::Result<Self> {
        let mut w = Self { file: File::create(path)?, buffer: Vec::with_capacity(2 * Self::WRITE_AT) };
        w.sample(|csv| csv.write_record(header))?;
        Ok(w)
    }

    /// Appends what `rows` formats (one sample, whole); writes the buffer once it is full.
    fn sample(&mut self, rows: impl FnOnce(&mut csv::Writer<&mut Vec<u8>>) -> csv::Result<()>) -> std::io::Result<()> {
        {
            let mut csv = csv::WriterBuilder::new().has_headers(false).from_writer(&mut self.buffer);
            rows(&mut csv).map_err(std::io::Error::other)?;
            csv.flush()?;
        }
        if self.buffer.len() >= Self::WRITE_AT {
            self.write_out()?;
        }
        Ok(())
    }

    /// Hands the buffered samples to the kernel in one write.
    fn write_out(&mut self) -> std::io::Result<()> {
        let written = self.file.write_all(&self.buffer);
        self.buffer.clear();
        written
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.write_out()?;
        self.file.flush()
    }
}

pub(crate) struct Trajectory {
    w: WholeRows,
    /// One row's fields, reused (no allocation per number after the first sample).
    row: Vec<String>,
}

/// `v` as text: Rust's shortest round-trip formatting, deterministic and exact.
fn num(v: f64) -> String {
    format!("{v}")
}

/// `v` into `cell`, formatted as [`num`] does.
fn put(cell: &mut String, v: impl std::fmt::Display) {
    use std::fmt::Write as _;
    cell.clear();
    let _ = write!(cell, "{v}");
}

impl Trajectory {
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let row = vec![String::new(); TRAJECTORY_COLUMNS.len()];
        Ok(Self { w: WholeRows::create(path, &TRAJECTORY_COLUMNS)?, row })
    }

    pub fn rows(&mut self, t: f64, ids: &[String], r: &Sample<'_>) -> std::io::Result<()> {
        let Sample { x, q, v, u, thrust, saturated } = r;
        let row = &mut self.row;
        self.w.sample(|csv| {
            for i in 0..x.len() {
                let qi = q[i].quaternion();
                let numbers = [x[i][0], x[i][1], x[i][2], qi.w, qi.i, qi.j, qi.k, v[i][0], v[i][1], v[i][2]];
                let numbers = numbers.into_iter().chain([u[i][0], u[i][1], u[i][2], thrust[i]]);
                put(&mut row[0], t);
                put(&mut row[1], &ids[i]);
                for (cell, n) in row[2..].iter_mut().zip(numbers) {
                    put(cell, n);
                }
                // 1 when a thruster was at its limit in the step before the sample (rigid plant).
                put(&mut row[16], if saturated[i] { "1" } else { "0" });
                csv.write_record(&*row)?;
            }
            Ok(())
        })
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

/// Column names of thrusters.csv, in order.
pub const THRUSTER_COLUMNS: [&str; 7] = ["t_s", "vehicle", "thruster", "name", "command_n", "thrust_n", "at_limit"];

/// One thruster at one output sample.
pub(crate) struct ThrusterSample<'a> {
    /// Its index in the vehicle's model.
    pub index: usize,
    /// Its name in the model file (empty when it has none).
    pub name: &'a str,
    /// The allocator's command, N.
    pub command: f64,
    /// The thrust it gave (after its lag), N.
    pub thrust: f64,
    /// The command was at its forward or reverse limit.
    pub at_limit: bool,
}

/// `thrusters.csv`: one row per thruster per vehicle per output sample (rigid plant, opt-in).
pub(crate) struct ThrusterLog {
    w: WholeRows,
}

impl ThrusterLog {
    pub fn create(path: &Path) -> std::io::Result<Self> {
        Ok(Self { w: WholeRows::create(path, &THRUSTER_COLUMNS)? })
    }

    /// The thrusters of vehicle `id` at `t`.
    pub fn rows<'a>(
        &mut self,
        t: f64,
        id: &str,
        thrusters: impl Iterator<Item = ThrusterSample<'a>>,
    ) -> std::io::Result<()> {
        self.w.sample(|csv| {
            for th in thrusters {
                let rec = [
                    num(t),
                    id.to_string(),
                    th.index.to_string(),
                    th.name.to_string(),
                    num(th.command),
                    num(th.thrust),
                    if th.at_limit { "1" } else { "0" }.to_string(),
                ];
                csv.write_record(&rec)?;
            }
            Ok(())
        })
    }

    pub fn flush(&mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

/// Why trajectory.csv could not be read.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    /// The file could not be opened or its header read.
    #[error("{}: {source}", path.display())]
    Open {
        /// The file.
        path: PathBuf,
        /// Why.
        source: csv::Error,
    },
    /// A column the reader needs is not in the header.
    #[error("{}: no column {column}", path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column, as [`TRAJECTORY_COLUMNS`] names it.
        column: &'static str,
    },
    /// A row could not be read.
    #[error("{}: row {row}: {source}", path.display())]
    Row {
        /// The file.
        path: PathBuf,
        /// Its line (the header is line 1).
        row: usize,
        /// Why.
        source: csv::Error,
    },
    /// A cell that must be a number is not (or, where a reader needs it, is not finite).
    #[error("{}: row {row}: {column} is not a {}number", path.display(), if *finite { "finite " } else { "" })]
    NotANumber {
        /// The file.
        path: PathBuf,
        /// Its line.
        row: usize,
        /// The column.
        column: &'static str,
        /// A finite number was required.
        finite: bool,
    },
}

/// One row of trajectory.csv: one vehicle at one sample time.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryRow {
    /// Its line in the file (the header is line 1).
    pub line: usize,
    /// Simulated time, s.
    pub t: f64,
    /// Vehicle id.
    pub vehicle: String,
    /// Position, m.
    pub position: Vec3,
    /// Attitude quaternion (w, x, y, z) as written (unit up to rounding).
    pub attitude: [f64; 4],
    /// Velocity over ground, m/s.
    pub velocity: Vec3,
    /// The command the vehicle tracked, m/s.
    pub command: Vec3,
    /// Σ|f| over its thrusters, N.
    pub thrust: f64,
    /// A thruster was at its limit in the step before the sample.
    pub saturated: bool,
}

/// Column indices of the named columns in one file's header.
struct Columns([usize; TRAJECTORY_COLUMNS.len()]);

/// Reads trajectory.csv by the writer's column names ([`TRAJECTORY_COLUMNS`]), so a reader
/// never depends on the order of the columns. Files written before the `saturated` column
/// existed read as never saturated.
pub struct TrajectoryReader {
    path: PathBuf,
    records: csv::StringRecordsIntoIter<std::io::Take<File>>,
    columns: Columns,
    has_saturated: bool,
    line: usize,
    torn_tail: bool,
}

/// The length of `file` up to the end of its last whole line (a run killed while writing can
/// leave a torn last line; shoal writes whole rows, other writers may not).
fn whole_length(file: &mut File) -> std::io::Result<u64> {
    let len = file.seek(SeekFrom::End(0))?;
    let mut end = len;
    let mut chunk = vec![0u8; 64 * 1024];
    while end > 0 {
        let start = end.saturating_sub(chunk.len() as u64);
        let part = &mut chunk[..(end - start) as usize];
        file.seek(SeekFrom::Start(start))?;
        file.read_exact(part)?;
        if end == len && part.last() == Some(&b'\n') {
            return Ok(len);
        }
        if let Some(k) = part.iter().rposition(|b| *b == b'\n') {
            return Ok(start + k as u64 + 1);
        }
        end = start;
    }
    Ok(0)
}

impl TrajectoryReader {
    /// Opens `path` and checks its header. A torn last line is left out ([`Self::torn_tail`]).
    pub fn open(path: &Path) -> Result<Self, TrajectoryError> {
        let open = |source| TrajectoryError::Open { path: path.to_path_buf(), source };
        let mut file = File::open(path).map_err(|e| open(e.into()))?;
        let whole = whole_length(&mut file).map_err(|e| open(e.into()))?;
        let torn_tail = whole < file.metadata().map_err(|e| open(e.into()))?.len();
        file.seek(SeekFrom::Start(0)).map_err(|e| open(e.into()))?;
        let mut reader = csv::Reader::from_reader(file.take(whole));
        let header = reader.headers().map_err(open)?.clone();
        let mut idx = [usize::MAX; TRAJECTORY_COLUMNS.len()];
        for (k, name) in TRAJECTORY_COLUMNS.iter().enumerate() {
            match header.iter().position(|h| h == *name) {
                Some(c) => idx[k] = c,
                None if *name == "saturated" => {}
                None => return Err(TrajectoryError::MissingColumn { path: path.to_path_buf(), column: name }),
            }
        }
        let has_saturated = idx[TRAJECTORY_COLUMNS.len() - 1] != usize::MAX;
        Ok(Self {
            path: path.to_path_buf(),
            records: reader.into_records(),
            columns: Columns(idx),
            has_saturated,
            line: 1,
            torn_tail,
        })
    }

    /// Whether the file's last line was incomplete (a run killed while writing it) and is left
    /// out.
    pub fn torn_tail(&self) -> bool {
        self.torn_tail
    }

    /// The file being read.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Every row, in file order.
    pub fn read_all(self) -> Result<Vec<TrajectoryRow>, TrajectoryError> {
        self.collect()
    }

    fn parse(&self, rec: &csv::StringRecord) -> Result<TrajectoryRow, TrajectoryError> {
        let num = |k: usize| -> Result<f64, TrajectoryError> {
            rec.get(self.columns.0[k]).and_then(|v| v.parse::<f64>().ok()).ok_or_else(|| TrajectoryError::NotANumber {
                path: self.path.clone(),
                row: self.line,
                column: TRAJECTORY_COLUMNS[k],
                finite: false,
            })
        };
        let v3 = |k: usize| -> Result<Vec3, TrajectoryError> { Ok(Vec3::new(num(k)?, num(k + 1)?, num(k + 2)?)) };
        Ok(TrajectoryRow {
            line: self.line,
            t: num(0)?,
            vehicle: rec.get(self.columns.0[1]).unwrap_or("").to_string(),
            position: v3(2)?,
            attitude: [num(5)?, num(6)?, num(7)?, num(8)?],
            velocity: v3(9)?,
            command: v3(12)?,
            thrust: num(15)?,
            saturated: self.has_saturated && num(16).is_ok_and(|s| s != 0.0),
        })
    }
}

impl Iterator for TrajectoryReader {
    type Item = Result<TrajectoryRow, TrajectoryError>;

    fn next(&mut self) -> Option<Self::Item> {
        let rec = self.records.next()?;
        self.line += 1;
        Some(
            rec.map_err(|source| TrajectoryError::Row { path: self.path.clone(), row: self.line, source })
                .and_then(|rec| self.parse(&rec)),
        )
    }
}

/// Removes the file at `path` if there is one (no file there is not an error).
pub fn remove_if_there(path: &Path) -> std::io::Result<()> {
    match std::fs::remove_file(path) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(e),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn temp(name: &str, text: &str) -> PathBuf {
        let p = std::env::temp_dir().join(format!("shoal-record-{}-{name}.csv", std::process::id()));
        std::fs::write(&p, text).expect("write");
        p
    }

    #[test]
    fn what_the_writer_writes_the_reader_reads_back_exactly() {
        let p = std::env::temp_dir().join(format!("shoal-record-{}-roundtrip.csv", std::process::id()));
        let mut w = Trajectory::create(&p).expect("create");
        let ids = vec!["a".to_string(), "b".to_string()];
        let x = [Vec3::new(1.0, -2.5, 1e-300), Vec3::new(0.1 + 0.2, 3.0, -4.0)];
        let q = [Quat::from_euler_angles(0.1, -0.2, 0.3), Quat::identity()];
        let v = [Vec3::new(0.5, 0.0, 0.0), Vec3::zeros()];
        let u = [Vec3::new(0.0, 1.0 / 3.0, 0.0), Vec3::new(7.0, 8.0, 9.0)];
        let r = Sample { x: &x, q: &q, v: &v, u: &u, thrust: &[12.5, 0.0], saturated: &[true, false] };
        w.rows(0.25, &ids, &r).expect("rows");
        w.flush().expect("flush");
        let rows = TrajectoryReader::open(&p).expect("open").read_all().expect("rows");
        assert_eq!(rows.len(), 2);
        for (i, r) in rows.iter().enumerate() {
            let qi = q[i].quaternion();
            assert_eq!((r.line, r.t, r.vehicle.as_str()), (i + 2, 0.25, ids[i].as_str()));
            assert_eq!((r.position, r.velocity, r.command), (x[i], v[i], u[i]));
            assert_eq!(r.attitude, [qi.w, qi.i, qi.j, qi.k]);
            assert_eq!((r.thrust, r.saturated), ([12.5, 0.0][i], i == 0));
        }
    }

    #[test]
    fn a_torn_last_line_is_left_out_and_said() {
        let header = TRAJECTORY_COLUMNS.join(",");
        let row = "0.5,a,1,2,3,1,0,0,0,0,0,0,0,0,0,4,0";
        let p = temp("torn", &format!("{header}\n{row}\n0.6,a,1,2"));
        let r = TrajectoryReader::open(&p).expect("open");
        assert!(r.torn_tail());
        let rows = r.read_all().expect("the whole rows");
        assert_eq!((rows.len(), rows[0].t), (1, 0.5));
        let p = temp("whole", &format!("{header}\n{row}\n"));
        let r = TrajectoryReader::open(&p).expect("open");
        assert!(!r.torn_tail());
        assert_eq!(r.read_all().expect("rows").len(), 1);
    }

    #[test]
    fn columns_are_found_by_name_and_bad_cells_named() {
        // Columns in another order, no `saturated` column (an older file).
        let header = "vehicle,t_s,x_m,y_m,z_m,qw,qx,qy,qz,vx_m_s,vy_m_s,vz_m_s,ux_m_s,uy_m_s,uz_m_s,thrust_n";
        let p = temp("reordered", &format!("{header}\nauv1,2.5,1,2,3,1,0,0,0,0,0,0,0,0,0,4\n"));
        let rows = TrajectoryReader::open(&p).expect("open").read_all().expect("rows");
        assert_eq!((rows[0].t, rows[0].vehicle.as_str(), rows[0].position.z), (2.5, "auv1", 3.0));
        assert!(!rows[0].saturated);
        let p = temp("bad-cell", &format!("{header}\nauv1,2.5,one,2,3,1,0,0,0,0,0,0,0,0,0,4\n"));
        let err = TrajectoryReader::open(&p).expect("open").read_all().expect_err("a bad cell");
        assert!(err.to_string().ends_with("row 2: x_m is not a number"), "{err}");
        let p = temp("no-x", "t_s,vehicle\n0,a\n");
        let err = TrajectoryReader::open(&p).err().expect("no x_m");
        assert!(err.to_string().ends_with("no column x_m"), "{err}");
    }
}
