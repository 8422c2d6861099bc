//! `shoal._shoal`: the native half of the Python package (python/shoal/ is the other half).
//! Scenarios, whole runs and sweeps on the Rust library with the GIL released, and the stepped
//! run (`shoal_sim::Stepper`) as `Sim`. Arrays cross as NumPy arrays built from whole vectors
//! (no copy per element); errors become the package's exceptions with the Rust message.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArray1, PyArray2, PyArrayLike1, PyArrayLike2};
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString};
use shoal_core::Vec3;
use shoal_plant::Six;
use shoal_scenario::{PlantKind, Scenario, ScenarioError};
use shoal_sim::external::Command;
use shoal_sim::{RunOptions, StepOptions, Stepper, TrajectoryReader};

/// A validated scenario, with the text it came from (a sweep edits that text).
#[pyclass(name = "Scenario", module = "shoal", frozen)]
#[derive(Clone)]
struct PyScenario {
    s: Scenario,
    text: String,
    origin: PathBuf,
}

/// The package's `ScenarioError` (python/shoal/errors.py), carrying every problem.
fn scenario_error(py: Python<'_>, e: &ScenarioError) -> PyErr {
    let problems = PyList::empty(py);
    for p in &e.problems {
        let d = PyDict::new(py);
        let filled = (|| -> PyResult<()> {
            d.set_item("file", p.file.display().to_string())?;
            d.set_item("key", &p.key)?;
            d.set_item("line", p.line_col.map(|(l, _)| l))?;
            d.set_item("column", p.line_col.map(|(_, c)| c))?;
            d.set_item("reason", &p.reason)?;
            problems.append(d)
        })();
        if let Err(err) = filled {
            return err;
        }
    }
    match py
        .import("shoal.errors")
        .and_then(|m| m.getattr("ScenarioError"))
        .and_then(|c| c.call1((e.to_string(), problems)))
    {
        Ok(obj) => PyErr::from_value(obj),
        Err(err) => err,
    }
}

fn plant_kind(name: &str) -> PyResult<PlantKind> {
    match name {
        "ideal" => Ok(PlantKind::Ideal),
        "rigid" => Ok(PlantKind::Rigid),
        other => Err(PyValueError::new_err(format!("plant must be \"ideal\" or \"rigid\", not {other:?}"))),
    }
}

#[pymethods]
impl PyScenario {
    /// Short name.
    #[getter]
    fn name(&self) -> &str {
        &self.s.name
    }
    /// The file it came from (or `<string>` beside the working directory).
    #[getter]
    fn source(&self) -> String {
        self.origin.display().to_string()
    }
    /// The TOML text it was read from.
    #[getter]
    fn text(&self) -> &str {
        &self.text
    }
    /// Vehicle ids, in order.
    #[getter]
    fn vehicles(&self) -> Vec<String> {
        self.s.vehicles.iter().map(|v| v.id.to_string()).collect()
    }
    /// Obstacle ids, in order.
    #[getter]
    fn obstacles(&self) -> Vec<String> {
        self.s.obstacles.iter().map(|o| o.id.to_string()).collect()
    }
    /// "ideal" or "rigid".
    #[getter]
    fn plant(&self) -> &'static str {
        self.s.plant.name()
    }
    /// Simulated duration, s.
    #[getter]
    fn duration(&self) -> f64 {
        self.s.duration
    }
    /// The scenario's seed.
    #[getter]
    fn seed(&self) -> u64 {
        self.s.seed
    }
    /// What a controller outside needs, as plain Python values: vehicles (id, formation offset,
    /// whether the plant drives it), the graph's edges (a, b, weight), obstacles (centre, the
    /// collision radius r, the law's inflated r, the diagnostic radius R, appear time), the law's
    /// gains (w_p / w_c on the Laplacian term, 1 / (2 w_c²) on the barrier's gradient), the speed
    /// limit and the command bounds, the control rate.
    fn describe<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.s;
        let d = PyDict::new(py);
        let offsets = s.offsets();
        let vehicles = PyList::empty(py);
        for (v, o) in s.vehicles.iter().zip(&offsets) {
            let e = PyDict::new(py);
            e.set_item("id", v.id.to_string())?;
            e.set_item("offset", [o.x, o.y, o.z])?;
            e.set_item("driven", !v.model.anchored && v.model.rigid.is_some())?;
            vehicles.append(e)?;
        }
        d.set_item("vehicles", vehicles)?;
        d.set_item("edges", s.graph.edges().collect::<Vec<_>>())?;
        let obstacles = PyList::empty(py);
        for (o, l) in s.obstacles.iter().zip(s.law_obstacles()) {
            let e = PyDict::new(py);
            e.set_item("id", o.id.to_string())?;
            e.set_item("centre", [o.centre.x, o.centre.y, o.centre.z])?;
            e.set_item("collision_radius", o.collision_radius)?;
            e.set_item("law_collision_radius", l.collision_radius)?;
            e.set_item("diagnostic_radius", o.diagnostic_radius)?;
            e.set_item("appear_at", o.appear_at)?;
            obstacles.append(e)?;
        }
        d.set_item("obstacles", obstacles)?;
        d.set_item("consensus_gain", s.law.consensus_gain())?;
        d.set_item("avoidance_gain", s.law.avoidance_gain())?;
        d.set_item("speed_limit", s.rigid.speed_limit)?;
        d.set_item("max_velocity", s.bridge.max_velocity)?;
        d.set_item("max_wrench", s.bridge.max_wrench)?;
        d.set_item("control_rate_hz", s.rigid.control_rate_hz)?;
        d.set_item("consensus_tolerance", s.consensus.tolerance)?;
        Ok(d)
    }
    /// The same scenario on another plant (checked as `shoal run --plant` checks it).
    fn with_plant(&self, py: Python<'_>, plant: &str) -> PyResult<Self> {
        let s = self.s.clone().with_plant(plant_kind(plant)?).map_err(|e| scenario_error(py, &e))?;
        Ok(Self { s, ..self.clone() })
    }
    fn __repr__(&self) -> String {
        format!(
            "<shoal.Scenario {:?}: {} vehicles, {} obstacles, {} plant, {} s>",
            self.s.name,
            self.s.vehicles.len(),
            self.s.obstacles.len(),
            self.s.plant.name(),
            self.s.duration
        )
    }
}

/// Reads a scenario file, or TOML text (models then resolve against the working directory).
#[pyfunction]
fn load(py: Python<'_>, source: &str, is_text: bool) -> PyResult<PyScenario> {
    let (text, origin) = if is_text {
        (source.to_string(), std::env::current_dir().unwrap_or_default().join("<string>"))
    } else {
        let path = Path::new(source);
        let text = shoal_scenario::read::read_text(path, shoal_scenario::read::MAX_TEXT_BYTES).map_err(|e| {
            let err = ScenarioError {
                problems: vec![shoal_scenario::Problem {
                    file: path.to_path_buf(),
                    key: String::new(),
                    line_col: None,
                    reason: format!("cannot read the scenario: {e}"),
                }],
            };
            scenario_error(py, &err)
        })?;
        (text, path.to_path_buf())
    };
    let s = py.detach(|| Scenario::from_toml_str(&text, &origin)).map_err(|e| scenario_error(py, &e))?;
    Ok(PyScenario { s, text, origin })
}

/// Runs `work` with the GIL released on a thread of its own, looking for Ctrl-C every 50 ms:
/// a KeyboardInterrupt raises `interrupt`, waits for the run to stop (it writes its summary,
/// marked interrupted) and is raised again.
fn interruptible<T: Send>(py: Python<'_>, interrupt: &Arc<AtomicBool>, work: impl FnOnce() -> T + Send) -> PyResult<T> {
    std::thread::scope(|scope| {
        let (tx, mut rx) = std::sync::mpsc::channel();
        let worker = scope.spawn(move || {
            let _ = tx.send(work());
        });
        let mut signal = None;
        loop {
            // A `&mut` crosses to the detached closure: the receiver is Send, not Sync.
            let r = &mut rx;
            match py.detach(move || r.recv_timeout(Duration::from_millis(50))) {
                Ok(out) => return signal.map_or(Ok(out), Err),
                Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {
                    if signal.is_none()
                        && let Err(e) = py.check_signals()
                    {
                        interrupt.store(true, Ordering::SeqCst);
                        signal = Some(e);
                    }
                }
                Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => {
                    // Joined here, a panic of the worker is this error (not a re-panic of the scope).
                    let why = match worker.join() {
                        Err(p) => p
                            .downcast_ref::<&str>()
                            .map(|s| s.to_string())
                            .or_else(|| p.downcast_ref::<String>().cloned())
                            .unwrap_or_default(),
                        Ok(()) => String::new(),
                    };
                    return Err(signal.unwrap_or_else(|| {
                        PyRuntimeError::new_err(format!("the run stopped with an internal error (a bug): {why}"))
                    }));
                }
            }
        }
    })
}

/// A directory of its own for a run whose files nobody asked for (its trajectory is read back,
/// then it is removed).
fn scratch_dir() -> PathBuf {
    static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let k = NEXT.fetch_add(1, Ordering::Relaxed);
    std::env::temp_dir().join(format!("shoal-py-{}-{k}", std::process::id()))
}

/// trajectory.csv as columns: name → a float array, `vehicle` → a list of ids.
fn trajectory_columns<'py>(py: Python<'py>, dir: &Path) -> PyResult<Bound<'py, PyDict>> {
    let path = dir.join("trajectory.csv");
    let rows = TrajectoryReader::open(&path)
        .and_then(TrajectoryReader::read_all)
        .map_err(|e| PyRuntimeError::new_err(format!("cannot read {}: {e}", path.display())))?;
    let n = rows.len();
    let mut cols: Vec<(&str, Vec<f64>)> = shoal_sim::TRAJECTORY_COLUMNS
        .iter()
        .filter(|c| **c != "vehicle")
        .map(|c| (*c, Vec::with_capacity(n)))
        .collect();
    let mut vehicle = Vec::with_capacity(n);
    for r in rows {
        let values = [
            r.t,
            r.position.x,
            r.position.y,
            r.position.z,
            r.attitude[0],
            r.attitude[1],
            r.attitude[2],
            r.attitude[3],
            r.velocity.x,
            r.velocity.y,
            r.velocity.z,
            r.command.x,
            r.command.y,
            r.command.z,
            r.thrust,
            f64::from(u8::from(r.saturated)),
        ];
        for ((_, c), v) in cols.iter_mut().zip(values) {
            c.push(v);
        }
        vehicle.push(r.vehicle);
    }
    let d = PyDict::new(py);
    d.set_item("vehicle", vehicle)?;
    for (name, c) in cols {
        d.set_item(name, PyArray1::from_vec(py, c))?;
    }
    Ok(d)
}

/// One whole run: (summary dict, trajectory columns).
#[pyfunction]
#[pyo3(signature = (scenario, seed=None, plant=None, out=None))]
fn run<'py>(
    py: Python<'py>,
    scenario: &PyScenario,
    seed: Option<u64>,
    plant: Option<&str>,
    out: Option<PathBuf>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let s = match plant {
        Some(p) => scenario.s.clone().with_plant(plant_kind(p)?).map_err(|e| scenario_error(py, &e))?,
        None => scenario.s.clone(),
    };
    let dir = out.clone().unwrap_or_else(scratch_dir);
    let interrupt = Arc::new(AtomicBool::new(false));
    let flag = interrupt.clone();
    let ran = interruptible(py, &interrupt, || {
        let opts = RunOptions { out_dir: Some(dir.clone()), seed, interrupt: Some(flag), ..Default::default() };
        shoal_sim::run(&s, opts)
    });
    let result = ran
        .and_then(|r| r.map_err(|e| PyRuntimeError::new_err(e.to_string())))
        .and_then(|summary| Ok((as_dict(py, &summary)?, trajectory_columns(py, &dir)?)));
    if out.is_none() {
        let _ = std::fs::remove_dir_all(&dir);
    }
    result
}

/// A Python value as a TOML value (numbers, booleans, strings, lists, dicts).
fn toml_value(v: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if v.is_instance_of::<PyBool>() {
        Ok(toml::Value::Boolean(v.extract()?))
    } else if v.is_instance_of::<PyInt>() {
        Ok(toml::Value::Integer(v.extract()?))
    } else if v.is_instance_of::<PyFloat>() {
        Ok(toml::Value::Float(v.extract()?))
    } else if v.is_instance_of::<PyString>() {
        Ok(toml::Value::String(v.extract()?))
    } else if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml::Table::new();
        for (k, x) in d.iter() {
            t.insert(k.extract()?, toml_value(&x)?);
        }
        Ok(toml::Value::Table(t))
    } else if let Ok(i) = v.extract::<i64>() {
        // A NumPy integer (np.int64 and friends have __index__).
        Ok(toml::Value::Integer(i))
    } else if let Ok(f) = v.extract::<f64>() {
        Ok(toml::Value::Float(f))
    } else if let Ok(items) = v.try_iter() {
        Ok(toml::Value::Array(items.map(|x| toml_value(&x?)).collect::<PyResult<_>>()?))
    } else {
        Err(PyValueError::new_err(format!("{} cannot be a scenario value", v.repr()?)))
    }
}

/// A sweep of the scenario: (the sweep CSV's text, each run's summary as JSON or None).
#[pyfunction]
#[pyo3(signature = (scenario, axes, fixed, seeds, seed0, jobs))]
fn sweep(
    py: Python<'_>,
    scenario: &PyScenario,
    axes: Vec<(String, Vec<Bound<'_, PyAny>>)>,
    fixed: Vec<(String, Bound<'_, PyAny>)>,
    seeds: u64,
    seed0: Option<u64>,
    jobs: Option<usize>,
) -> PyResult<(String, Vec<Option<String>>)> {
    let axes = axes
        .into_iter()
        .map(|(key, values)| {
            Ok(shoal_sweep::Axis { key, values: values.iter().map(toml_value).collect::<PyResult<_>>()? })
        })
        .collect::<PyResult<Vec<_>>>()?;
    let fixed = fixed.into_iter().map(|(k, v)| Ok((k, toml_value(&v)?))).collect::<PyResult<Vec<_>>>()?;
    if seeds == 0 {
        return Err(PyValueError::new_err("seeds must be at least 1"));
    }
    let sw = shoal_sweep::Sweep {
        text: scenario.text.clone(),
        origin: scenario.origin.clone(),
        fixed,
        axes,
        seeds,
        seed0: seed0.unwrap_or(0),
    };
    let bad = |e: shoal_sweep::SweepError| PyValueError::new_err(e.to_string());
    let workers = jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1);
    let interrupt = Arc::new(AtomicBool::new(false));
    let flag = interrupt.clone();
    let rows =
        interruptible(py, &interrupt, || sw.check(Some(&flag)).map(|()| sw.run(workers, Some(flag.clone()), &|| {})))?
            .map_err(bad)?;
    let mut csv = Vec::new();
    shoal_sweep::write_csv(&mut csv, &sw.axes, &rows).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    let summaries = rows.iter().map(|r| r.outcome.as_ref().ok().and_then(|s| serde_json::to_string(s).ok())).collect();
    Ok((String::from_utf8_lossy(&csv).into_owned(), summaries))
}

/// What a vehicle holds of its neighbours: indices, fix positions, ages.
type Held<'py> = (Bound<'py, PyArray1<i64>>, Bound<'py, PyArray2<f64>>, Bound<'py, PyArray1<f64>>);

/// A summary as the dict `json.load` gives of summary.json.
fn as_dict<'py>(py: Python<'py>, s: &shoal_sim::Summary) -> PyResult<Bound<'py, PyAny>> {
    let json = serde_json::to_string(s).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (json,))
}

/// A rigid-plant run stepped one control tick at a time.
#[pyclass(name = "Sim", module = "shoal", unsendable)]
struct PySim {
    scenario: Scenario,
    out: Option<PathBuf>,
    stepper: Stepper,
    /// Reused per step: the commands handed in.
    commands: Vec<(usize, Command)>,
    /// Wall time of the last step inside Rust (benches/python_step.py subtracts it from the
    /// step's time seen from Python: the binding's overhead). Never part of a result.
    last_step: Duration,
}

fn step_error(e: shoal_sim::StepError) -> PyErr {
    match e {
        shoal_sim::StepError::Sim(_) | shoal_sim::StepError::Ended { .. } => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

fn vectors<'py>(py: Python<'py>, v: &[Vec3]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = v.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    // The shape matches the length by construction.
    Array2::from_shape_vec((v.len(), 3), flat).unwrap_or_else(|_| Array2::zeros((0, 3))).into_pyarray(py)
}

impl PySim {
    fn start(scenario: &Scenario, seed: Option<u64>, out: Option<PathBuf>) -> PyResult<Stepper> {
        Stepper::new(scenario.clone(), StepOptions { out_dir: out, seed, interrupt: None }).map_err(|e| match e {
            shoal_sim::SimError::Output { .. } => PyOSError::new_err(e.to_string()),
            _ => PyValueError::new_err(e.to_string()),
        })
    }

    /// Rows of an (k, m) array as commands of `vehicles` (or of every vehicle, in order).
    fn rows(
        &mut self,
        a: &PyArrayLike2<'_, f64, AllowTypeChange>,
        vehicles: Option<&PyArrayLike1<'_, i64, AllowTypeChange>>,
        what: &str,
        make: impl Fn(&[f64]) -> Command,
    ) -> PyResult<()> {
        let a = a.as_array();
        let m = if what == "wrench" { 6 } else { 3 };
        let n = self.scenario.vehicles.len();
        if a.ncols() != m {
            return Err(PyValueError::new_err(format!("{what} must have {m} columns, not {}", a.ncols())));
        }
        let driven = self.stepper.driven();
        let mut row = [0.0; 6];
        match vehicles {
            Some(idx) => {
                let idx = idx.as_array();
                if idx.len() != a.nrows() {
                    return Err(PyValueError::new_err(format!(
                        "{} vehicles for {} rows of {what}",
                        idx.len(),
                        a.nrows()
                    )));
                }
                for (k, &i) in idx.iter().enumerate() {
                    let i = usize::try_from(i).map_err(|_| PyValueError::new_err(format!("vehicle index {i}")))?;
                    for c in 0..m {
                        row[c] = a[(k, c)];
                    }
                    self.commands.push((i, make(&row[..m])));
                }
            }
            None => {
                if a.nrows() != n {
                    return Err(PyValueError::new_err(format!(
                        "{what} has {} rows; the scenario has {n} vehicles (or pass vehicles=)",
                        a.nrows()
                    )));
                }
                // Every driven vehicle; the rows of anchored ones are not read.
                for i in (0..n).filter(|&i| driven[i]) {
                    for c in 0..m {
                        row[c] = a[(i, c)];
                    }
                    self.commands.push((i, make(&row[..m])));
                }
            }
        }
        Ok(())
    }
}

#[pymethods]
impl PySim {
    /// `scenario`: a `shoal.Scenario`, a path or TOML text (as `shoal.load` reads them).
    #[new]
    #[pyo3(signature = (scenario, seed=None, out=None))]
    fn new(scenario: &Bound<'_, PyAny>, seed: Option<u64>, out: Option<PathBuf>) -> PyResult<Self> {
        let s = match scenario.cast::<PyScenario>() {
            Ok(s) => s.get().s.clone(),
            Err(_) => {
                let loaded = scenario.py().import("shoal")?.getattr("load")?.call1((scenario,))?;
                loaded.cast::<PyScenario>()?.get().s.clone()
            }
        };
        let stepper = Self::start(&s, seed, out.clone())?;
        Ok(Self { scenario: s, out, stepper, commands: Vec::new(), last_step: Duration::ZERO })
    }

    /// Starts the run again from t = 0 with `seed` (None: this run's seed). The run so far ends
    /// first; with `out`, the new run then writes over its files (the directory holds the
    /// current run only).
    #[pyo3(signature = (seed=None))]
    fn reset(&mut self, seed: Option<u64>) -> PyResult<()> {
        let seed = seed.unwrap_or_else(|| self.stepper.seed());
        self.stepper.finish().map_err(|e| PyOSError::new_err(e.to_string()))?;
        self.stepper = Self::start(&self.scenario, Some(seed), self.out.clone())?;
        Ok(())
    }

    /// Flies one control tick; velocity (k, 3) m/s world frame, or wrench (k, 6) N and N·m body
    /// frame, for `vehicles` (k indices) or for every vehicle (k = n); the others fly the
    /// built-in law. Returns whether the run goes on.
    #[pyo3(signature = (velocity=None, wrench=None, vehicles=None))]
    fn step(
        &mut self,
        velocity: Option<PyArrayLike2<'_, f64, AllowTypeChange>>,
        wrench: Option<PyArrayLike2<'_, f64, AllowTypeChange>>,
        vehicles: Option<PyArrayLike1<'_, i64, AllowTypeChange>>,
    ) -> PyResult<bool> {
        self.commands.clear();
        if let Some(v) = &velocity {
            self.rows(v, vehicles.as_ref(), "velocity", |r| Command::Velocity(Vec3::new(r[0], r[1], r[2])))?;
        }
        if let Some(w) = &wrench {
            self.rows(w, vehicles.as_ref(), "wrench", |r| {
                Command::Wrench(Six::new(Vec3::new(r[0], r[1], r[2]), Vec3::new(r[3], r[4], r[5])))
            })?;
        }
        let commands = std::mem::take(&mut self.commands);
        let started = std::time::Instant::now();
        let stepped = self.stepper.step(&commands).map_err(step_error);
        self.last_step = started.elapsed();
        self.commands = commands;
        stepped
    }

    /// The vehicle ids.
    #[getter]
    fn ids(&self) -> Vec<String> {
        self.stepper.ids().to_vec()
    }
    /// Which vehicles take commands (not anchored, with a rigid model).
    #[getter]
    fn driven<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        PyArray1::from_vec(py, self.stepper.driven().to_vec())
    }
    /// The seed of this run.
    #[getter]
    fn seed(&self) -> u64 {
        self.stepper.seed()
    }
    /// The control tick about to be flown.
    #[getter]
    fn tick(&self) -> u64 {
        self.stepper.state().tick
    }
    /// Simulated time, s.
    #[getter]
    fn t(&self) -> f64 {
        self.stepper.state().t
    }
    /// Physics steps per control tick.
    #[getter]
    fn steps_per_tick(&self) -> u64 {
        self.stepper.steps_per_tick()
    }
    /// Wall time the last `step` spent in the simulation (Rust), s: what a benchmark subtracts
    /// from the step's time seen from Python. Never part of a result.
    #[getter]
    fn last_step_s(&self) -> f64 {
        self.last_step.as_secs_f64()
    }
    /// Violations found so far (a verdict "fail" needs one, or a failed [assert] bound).
    #[getter]
    fn violations(&self) -> usize {
        self.stepper.violations()
    }
    /// Whether the run has ended.
    #[getter]
    fn ended(&self) -> bool {
        self.stepper.ended()
    }
    /// Positions (n, 3), m, world frame (x east, y north, z up).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors(py, self.stepper.state().position)
    }
    /// Velocities (n, 3), m/s, world frame.
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors(py, self.stepper.state().velocity)
    }
    /// The velocity each vehicle was commanded over the last tick (n, 3), m/s.
    #[getter]
    fn commanded<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        vectors(py, self.stepper.state().commanded)
    }
    /// Attitudes (n, 4): unit quaternions w, x, y, z (body to world).
    #[getter]
    fn attitudes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let q = self.stepper.state().attitude;
        let flat: Vec<f64> = q.iter().flat_map(|q| [q.w, q.i, q.j, q.k]).collect();
        Array2::from_shape_vec((q.len(), 4), flat).unwrap_or_else(|_| Array2::zeros((0, 4))).into_pyarray(py)
    }
    /// Each vehicle's clearance to the nearest collision zone now (n,), m (inf: no obstacle).
    #[getter]
    fn clearances<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.stepper.clearances())
    }
    /// What vehicle `i` holds of its neighbours: (indices (k,), positions (k, 3) m, ages (k,) s).
    fn held<'py>(&self, py: Python<'py>, i: usize) -> PyResult<Held<'py>> {
        let n = self.scenario.vehicles.len();
        if i >= n {
            return Err(PyValueError::new_err(format!("vehicle index {i}; the scenario has {n} vehicles")));
        }
        let held = self.stepper.held(i);
        let idx = held.iter().map(|h| h.0 as i64).collect();
        let pos: Vec<Vec3> = held.iter().map(|h| h.1).collect();
        let age = held.iter().map(|h| h.2).collect();
        Ok((PyArray1::from_vec(py, idx), vectors(py, &pos), PyArray1::from_vec(py, age)))
    }
    /// What summary.json says now (a dict): the final summary once the run has ended; before,
    /// the checkpoint a whole run writes (verdict "interrupted", "still running at t = … s").
    fn summary<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        as_dict(py, &self.stepper.summary())
    }
    /// Ends the run now (if it has not ended; the summary then says the caller ended it) and
    /// returns its final summary (a dict).
    fn finish<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let s = self.stepper.finish().map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        as_dict(py, &s)
    }
}

#[pymodule]
fn _shoal(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyScenario>()?;
    m.add_class::<PySim>()?;
    m.add_function(wrap_pyfunction!(load, m)?)?;
    m.add_function(wrap_pyfunction!(run, m)?)?;
    m.add_function(wrap_pyfunction!(sweep, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
