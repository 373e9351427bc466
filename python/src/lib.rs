//! `etalon` for Python: the library's robots, kinematics and calibration
//! workflow over numpy arrays, built with maturin (`pip install ./python`).
//!
//! A thin shell, as the command line is: a robot is loaded as the command
//! loads it (a robot file, a shipped robot by name, a URDF chain), runs on
//! the same kinematics (the generated code of a shipped table, the
//! interpreted chain otherwise), and `calibrate` is `etalon calibrate`'s own
//! library call, so that it writes the same files byte for byte. Errors
//! become `etalon.Error` subclasses carrying the file, line and key the Rust
//! error names. Long calls release the interpreter.

use std::path::PathBuf;

use etalon::Robot as _;
use etalon::calibrate::LossKind;
use etalon::methods::Method;
use etalon::methods::constrained::BallDistance;
use etalon::model::{Model, ModelError, Unit};
use etalon::workflow::{self, Outcome, Request, Select};
use etalon_robots::{Kinematics, Shipped};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;

pyo3::create_exception!(etalon, Error, PyException, "Every error etalon raises.");
pyo3::create_exception!(
    etalon,
    RobotFileError,
    Error,
    "A robot or setup file is not valid (`file`, `line`, `column`, `key`)."
);
pyo3::create_exception!(
    etalon,
    DataError,
    Error,
    "A measurement file or array is not valid (`file`, `line`, `column`)."
);
pyo3::create_exception!(
    etalon,
    UrdfError,
    Error,
    "A URDF is not valid or has no such chain (`file`, `line`)."
);
pyo3::create_exception!(etalon, InputError, Error, "An option or argument is not valid.");
pyo3::create_exception!(
    etalon,
    CalibrationError,
    Error,
    "The data cannot determine the unknowns."
);
pyo3::create_exception!(
    etalon,
    WriteError,
    Error,
    "An output file could not be written (the old one is whole)."
);

/// An exception of class `E` with its location attributes (None where the
/// Rust error does not know them).
fn located<E: pyo3::PyTypeInfo>(
    py: Python<'_>,
    message: String,
    file: Option<String>,
    line: Option<usize>,
    column: Option<String>,
    key: Option<String>,
) -> PyErr {
    let err = PyErr::from_type(py.get_type::<E>(), message);
    let value = err.value(py);
    for (name, v) in [("file", file), ("column", column), ("key", key)] {
        // Setting an attribute on a fresh exception instance cannot fail.
        let _ = value.setattr(name, v);
    }
    let _ = value.setattr("line", line);
    err
}

fn model_error(py: Python<'_>, e: &ModelError) -> PyErr {
    let key = (!e.key.is_empty()).then(|| e.key.clone());
    let mut message = e.to_string();
    for more in e.more.iter() {
        message.push('\n');
        message.push_str(&more.to_string());
    }
    located::<RobotFileError>(
        py,
        message,
        Some(e.file.clone()),
        e.line,
        e.column.map(|c| c.to_string()),
        key,
    )
}

fn workflow_error(py: Python<'_>, e: workflow::Error) -> PyErr {
    match e {
        workflow::Error::Model(m) => model_error(py, &m),
        workflow::Error::Data(d) => {
            located::<DataError>(py, d.to_string(), Some(d.file.clone()), d.line, d.column.clone(), None)
        }
        workflow::Error::Input(m) => InputError::new_err(m),
        workflow::Error::Calibration(c) => CalibrationError::new_err(c.to_string()),
        workflow::Error::Write { path, source } => located::<WriteError>(
            py,
            format!("cannot write `{}`: {source}", path.display()),
            Some(path.display().to_string()),
            None,
            None,
            None,
        ),
    }
}

fn urdf_error(py: Python<'_>, e: &etalon::urdf::UrdfError) -> PyErr {
    located::<UrdfError>(
        py,
        e.to_string(),
        Some(e.file.clone()),
        e.line.map(|l| l as usize),
        None,
        None,
    )
}

/// A serial robot: its table and the kinematics it runs on.
#[pyclass(name = "Robot", module = "etalon", frozen)]
struct PyRobot {
    kin: Kinematics,
}

impl PyRobot {
    fn new(model: Model) -> PyRobot {
        PyRobot {
            kin: Kinematics::load(model),
        }
    }

    fn model(&self) -> &Model {
        self.kin.model()
    }

    /// Readings as SI rows, flat (row-major): `q` of shape (n,) or (N, n),
    /// any real dtype, any layout; in the file's units unless `si`. Returns
    /// (readings, N, whether `q` was one configuration).
    fn readings(&self, q: &Bound<'_, PyAny>, si: bool) -> PyResult<(Vec<f64>, usize, bool)> {
        let model = self.model();
        let n = model.n_readings();
        let np = q.py().import("numpy")?;
        // numpy converts lists, ints and strided views; a string or object
        // array fails here with numpy's own message.
        let arr = np
            .call_method1("ascontiguousarray", (q, np.getattr("float64")?))
            .map_err(|e| PyValueError::new_err(format!("q: not an array of numbers ({e})")))?;
        let arr: Bound<'_, numpy::PyArrayDyn<f64>> =
            arr.cast_into().map_err(|e| PyValueError::new_err(e.to_string()))?;
        let shape = arr.shape().to_vec();
        let (rows, single) = match shape.as_slice() {
            [k] if *k == n => (1, true),
            [m, k] if *k == n => (*m, false),
            _ => {
                return Err(PyValueError::new_err(format!(
                    "q has shape {shape:?}; robot `{}` has {n} readings: give (n,) or (N, n) with n = {n}",
                    model.name
                )));
            }
        };
        let ro = arr.readonly();
        let flat = ro.as_slice().map_err(|e| PyValueError::new_err(e.to_string()))?;
        if let Some(at) = flat.iter().position(|v| !v.is_finite()) {
            return Err(PyValueError::new_err(format!(
                "q[{}, {}] is {}: readings must be finite numbers",
                at / n,
                at % n,
                flat[at]
            )));
        }
        // The factor `Model::readings_to_si` multiplies each reading by.
        let scale: Vec<f64> = if si {
            vec![1.0; n]
        } else {
            model
                .moving_joints()
                .iter()
                .map(|&j| model.units.to_si(model.joints[j].sigma.reading_unit()))
                .collect()
        };
        let out = flat
            .chunks(n.max(1))
            .flat_map(|row| row.iter().zip(&scale).map(|(v, s)| v * s))
            .collect();
        Ok((out, rows, single))
    }

    fn xi_or_nominal(&self, xi: Option<Vec<f64>>) -> PyResult<Vec<f64>> {
        let p = self.model().n_free();
        match xi {
            None => Ok(self.model().xi()),
            Some(v) if v.len() == p && v.iter().all(|x| x.is_finite()) => Ok(v),
            Some(v) if v.len() == p => Err(PyValueError::new_err("xi holds a value that is not finite")),
            Some(v) => Err(PyValueError::new_err(format!(
                "xi has {} values; robot `{}` has {p} free parameters (see .parameter_names)",
                v.len(),
                self.model().name
            ))),
        }
    }

    /// The length scale from SI to what the caller reads.
    fn length_scale(&self, si: bool) -> f64 {
        if si {
            1.0
        } else {
            1.0 / self.model().units.to_si(Unit::Length)
        }
    }
}

/// Appends the 6 x k matrix whose columns are `jac`, row by row.
fn transpose_into(jac: &[[f64; 6]], out: &mut Vec<f64>) {
    for r in 0..6 {
        out.extend(jac.iter().map(|col| col[r]));
    }
}

/// `(N, 6, k)` (or `(6, k)` for one configuration) from row-major twists.
fn jacobians<'py>(py: Python<'py>, data: Vec<f64>, rows: usize, k: usize, single: bool) -> PyResult<Bound<'py, PyAny>> {
    let a = PyArray1::from_vec(py, data);
    Ok(if single {
        a.reshape([6, k])?.into_any()
    } else {
        a.reshape([rows, 6, k])?.into_any()
    })
}

#[pymethods]
impl PyRobot {
    /// A robot file (YAML), or a shipped robot's name when no such file exists.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyRobot> {
        let name = path.to_string_lossy().to_string();
        if !path.exists()
            && !name.ends_with(".yaml")
            && !name.ends_with(".yml")
            && let Some(m) = etalon_robots::shipped_model(&name)
        {
            return Ok(PyRobot::new(m.clone()));
        }
        let model = py.detach(|| Model::from_file(&path)).map_err(|e| model_error(py, &e))?;
        Ok(PyRobot::new(model))
    }

    /// A robot shipped with etalon, by name (see `etalon.shipped()`).
    #[staticmethod]
    fn shipped(name: &str) -> PyResult<PyRobot> {
        etalon_robots::shipped_model(name)
            .map(|m| PyRobot::new(m.clone()))
            .ok_or_else(|| {
                InputError::new_err(format!(
                    "no shipped robot `{name}` (shipped: {})",
                    shipped_names().join(", ")
                ))
            })
    }

    /// A robot file's text; `file` names it in errors.
    #[staticmethod]
    #[pyo3(signature = (text, file = "<string>"))]
    fn from_yaml(py: Python<'_>, text: &str, file: &str) -> PyResult<PyRobot> {
        Model::from_yaml_str(text, file)
            .map(PyRobot::new)
            .map_err(|e| model_error(py, &e))
    }

    /// The chain of a URDF from link `base` (default: the root) to link `tip`
    /// (default: the only leaf), as `etalon import` reads it.
    #[staticmethod]
    #[pyo3(signature = (path, base = None, tip = None))]
    fn from_urdf(py: Python<'_>, path: PathBuf, base: Option<&str>, tip: Option<&str>) -> PyResult<PyRobot> {
        let urdf = etalon::urdf::Urdf::from_file(&path).map_err(|e| urdf_error(py, &e))?;
        let imported = etalon::urdf::import(&urdf, base, tip).map_err(|e| urdf_error(py, &e))?;
        Ok(PyRobot::new(imported.model))
    }

    /// The robot's name.
    #[getter]
    fn name(&self) -> String {
        self.model().name.clone()
    }

    /// The moving joints' names, in reading order (`j1`, ... where unnamed).
    #[getter]
    fn names(&self) -> Vec<String> {
        let m = self.model();
        m.moving_joints()
            .iter()
            .map(|&j| m.joints[j].name.clone().unwrap_or_else(|| format!("j{}", j + 1)))
            .collect()
    }

    /// The free parameters' names, in the order of `nominal` and of the
    /// parameter Jacobian's columns.
    #[getter]
    fn parameter_names(&self) -> Vec<String> {
        self.model().free_names()
    }

    /// The free parameters' values (SI: metres, radians; gears as ratios).
    #[getter]
    fn nominal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.model().xi())
    }

    /// The readings' limits, shape (n, 2), in the file's units (joints
    /// without limits: a full turn, or +-1 m).
    #[getter]
    fn limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = self.model();
        let (lo, hi): (Vec<f64>, Vec<f64>) = m.reading_limits().into_iter().unzip();
        let (lo, hi) = (m.readings_from_si(&lo), m.readings_from_si(&hi));
        let rows: Vec<Vec<f64>> = lo.into_iter().zip(hi).map(|(a, b)| vec![a, b]).collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }

    /// The file's length unit (`m`, `mm`): that of `fk`'s translations.
    #[getter]
    fn length_unit(&self) -> &'static str {
        self.model().units.length_name()
    }

    /// Whether the robot runs on code generated from its table (a shipped
    /// robot) rather than on the interpreted chain. Both give the same values.
    #[getter]
    fn generated(&self) -> bool {
        self.kin.is_generated()
    }

    /// The robot file's text, as `etalon` writes it.
    fn to_yaml(&self) -> String {
        self.model().to_yaml(&[])
    }

    /// Writes this robot (a table imported from `urdf`, then calibrated)
    /// back into that URDF at `out`, as `etalon export` does; gears and
    /// coupling, which a URDF cannot hold, go to `side_file` (default:
    /// calibration.yaml beside `out`). Returns the joints whose origin changed.
    #[pyo3(signature = (urdf, out, base = None, tip = None, side_file = None, world_link = None, tool_link = None))]
    #[allow(clippy::too_many_arguments)]
    fn export_urdf(
        &self,
        py: Python<'_>,
        urdf: PathBuf,
        out: PathBuf,
        base: Option<&str>,
        tip: Option<&str>,
        side_file: Option<PathBuf>,
        world_link: Option<String>,
        tool_link: Option<String>,
    ) -> PyResult<Vec<String>> {
        let parsed = etalon::urdf::Urdf::from_file(&urdf).map_err(|e| urdf_error(py, &e))?;
        let options = etalon::urdf::ExportOptions { world_link, tool_link };
        let exported =
            etalon::urdf::export(&parsed, self.model(), base, tip, &options).map_err(|e| urdf_error(py, &e))?;
        let write = |path: &std::path::Path, text: &str| {
            etalon::io::write_atomic(path, text.as_bytes()).map_err(|source| {
                workflow_error(
                    py,
                    workflow::Error::Write {
                        path: path.to_path_buf(),
                        source,
                    },
                )
            })
        };
        // The side file first: a URDF is never written without what makes it exact.
        if let Some(text) = &exported.side_file {
            let path = side_file.unwrap_or_else(|| {
                out.parent()
                    .unwrap_or(std::path::Path::new(""))
                    .join("calibration.yaml")
            });
            write(&path, text)?;
        }
        write(&out, &exported.urdf)?;
        Ok(exported.changed)
    }

    /// Poses of the tool in the world frame: (4, 4) for `q` of shape (n,),
    /// (N, 4, 4) for (N, n). Readings and translations in the file's units,
    /// or SI with `si=True`; `xi` (SI) replaces the nominal parameters.
    #[pyo3(signature = (q, xi = None, si = false))]
    fn fk<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        xi: Option<Vec<f64>>,
        si: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (qs, rows, single) = self.readings(q, si)?;
        let xi = self.xi_or_nominal(xi)?;
        let (ls, n) = (self.length_scale(si), self.model().n_readings());
        let data = py.detach(|| {
            let prep = self.kin.prepare(&xi);
            let mut out = Vec::with_capacity(rows * 16);
            for q in qs.chunks(n.max(1)).take(rows) {
                let p = self.kin.pose(&prep, q);
                for r in 0..3 {
                    out.extend_from_slice(&[p.rot[(r, 0)], p.rot[(r, 1)], p.rot[(r, 2)], p.pos[r] * ls]);
                }
                out.extend_from_slice(&[0.0, 0.0, 0.0, 1.0]);
            }
            out
        });
        let a = PyArray1::from_vec(py, data);
        Ok(if single {
            a.reshape([4, 4])?.into_any()
        } else {
            a.reshape([rows, 4, 4])?.into_any()
        })
    }

    /// The 6 x P parameter Jacobian at each configuration, (N, 6, P) (or
    /// (6, P)): rows dx dy dz (m) then wx wy wz (rad) of the tool in the
    /// world frame, per SI parameter in `parameter_names` order.
    #[pyo3(signature = (q, xi = None, si = false))]
    fn param_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        xi: Option<Vec<f64>>,
        si: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (qs, rows, single) = self.readings(q, si)?;
        let xi = self.xi_or_nominal(xi)?;
        let (p, n) = (xi.len(), self.model().n_readings());
        let data = py.detach(|| {
            let prep = self.kin.prepare(&xi);
            let mut jac = vec![[0.0; 6]; p];
            let mut out = Vec::with_capacity(rows * 6 * p);
            for q in qs.chunks(n.max(1)).take(rows) {
                self.kin.pose_param_jacobian(&prep, q, &mut jac);
                transpose_into(&jac, &mut out);
            }
            out
        });
        jacobians(py, data, rows, p, single)
    }

    /// The 6 x n joint Jacobian at each configuration, (N, 6, n) (or
    /// (6, n)): rows dx dy dz (m) then wx wy wz (rad), per SI reading
    /// (rad, m), as `etalon fk --jacobian` gives it in SI.
    #[pyo3(signature = (q, xi = None, si = false))]
    fn joint_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        xi: Option<Vec<f64>>,
        si: bool,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (qs, rows, single) = self.readings(q, si)?;
        let xi = self.xi_or_nominal(xi)?;
        let n = self.model().n_readings();
        let data = py.detach(|| {
            let prep = self.kin.prepare(&xi);
            let mut jac = vec![[0.0; 6]; n];
            let mut out = Vec::with_capacity(rows * 6 * n);
            for q in qs.chunks(n.max(1)).take(rows) {
                self.kin.pose_joint_jacobian(&prep, q, &mut jac);
                transpose_into(&jac, &mut out);
            }
            out
        });
        jacobians(py, data, rows, n, single)
    }

    fn __repr__(&self) -> String {
        let m = self.model();
        format!(
            "Robot('{}', {} readings ({}), {} free parameters, {})",
            m.name,
            m.n_readings(),
            self.names().join(", "),
            m.n_free(),
            if self.kin.is_generated() {
                "generated code"
            } else {
                "interpreted chain"
            }
        )
    }
}

/// A calibration's result: the calibrated robot, its report and the files
/// `etalon calibrate` writes.
#[pyclass(name = "Calibration", module = "etalon", frozen)]
struct PyCalibration {
    outcome: Outcome,
}

#[pymethods]
impl PyCalibration {
    /// Whether the fit converged and its verdict is to use it (the command
    /// exits 1 otherwise; the files are still written, marked so).
    #[getter]
    fn accepted(&self) -> bool {
        self.outcome.accepted()
    }

    /// The calibrated robot.
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot::new(self.outcome.calibrated().clone())
    }

    /// The calibrated free parameters (SI), in the calibrated robot's
    /// `parameter_names` order.
    #[getter]
    fn xi<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.outcome.xi().to_vec())
    }

    /// The report as a dict (the JSON schema of `etalon calibrate --json`).
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("json")?.call_method1("loads", (self.outcome.json_text(),))
    }

    /// The report as `etalon calibrate` prints it.
    #[getter]
    fn text(&self) -> String {
        self.outcome.text()
    }

    /// The calibrated robot file's text, header and all (`--out`).
    fn robot_yaml(&self) -> String {
        self.outcome.robot_yaml()
    }

    /// The calibrated camera setup's text (method vision), else None.
    fn setup_yaml(&self) -> Option<String> {
        self.outcome.setup_yaml()
    }

    /// Writes the calibrated robot file, the camera setup (vision) and the
    /// JSON report where given, each whole or not at all.
    #[pyo3(signature = (robot = None, setup = None, report = None))]
    fn write(
        &self,
        py: Python<'_>,
        robot: Option<PathBuf>,
        setup: Option<PathBuf>,
        report: Option<PathBuf>,
    ) -> PyResult<()> {
        self.outcome
            .write(robot.as_deref(), setup.as_deref(), report.as_deref())
            .map_err(|e| workflow_error(py, e))
    }

    fn __repr__(&self) -> String {
        self.outcome.text()
    }
}

/// A ball distance `(a, b, metres)` or `(a, b, metres, sigma)`.
type Distance = (String, String, f64, Option<f64>);

/// Calibrates `robot` from measurements, as `etalon calibrate` does with
/// the same options (lengths in metres, angles in radians: SI, unlike the
/// command's unit suffixes). `data` is a CSV file as the command reads it.
#[pyfunction]
#[pyo3(signature = (
    robot, method, data, *, setup = None, select = None, holdout = 0.0, seed = 1, folds = None,
    only = None, loss = "none", loss_threshold = None, sigma_pos = None, sigma_rot = None,
    ball_distances = None, invert_poses = false, rank_tolerance = 1e-8, plots = false
))]
#[allow(clippy::too_many_arguments)]
fn calibrate(
    py: Python<'_>,
    robot: &PyRobot,
    method: &str,
    data: PathBuf,
    setup: Option<PathBuf>,
    select: Option<&str>,
    holdout: f64,
    seed: u64,
    folds: Option<usize>,
    only: Option<Vec<String>>,
    loss: &str,
    loss_threshold: Option<f64>,
    sigma_pos: Option<f64>,
    sigma_rot: Option<f64>,
    ball_distances: Option<Vec<Distance>>,
    invert_poses: bool,
    rank_tolerance: f64,
    plots: bool,
) -> PyResult<PyCalibration> {
    let method: Method = method.parse().map_err(InputError::new_err)?;
    let mut request = Request::new(method, data);
    request.setup = setup;
    request.select = select
        .map(str::parse::<Select>)
        .transpose()
        .map_err(InputError::new_err)?;
    request.holdout = holdout;
    request.seed = seed;
    request.folds = folds;
    request.only = only.unwrap_or_default();
    request.loss = loss
        .parse::<LossKind>()
        .map_err(|e| InputError::new_err(e.to_string()))?;
    request.loss_threshold = loss_threshold;
    request.sigma_pos = sigma_pos;
    request.sigma_rot = sigma_rot;
    request.ball_distances = ball_distances
        .unwrap_or_default()
        .into_iter()
        .map(|(a, b, distance, sigma)| BallDistance { a, b, distance, sigma })
        .collect();
    request.invert_poses = invert_poses;
    request.rank_tolerance = rank_tolerance;
    request.plots = plots;
    let model = robot.model().clone();
    let outcome = py
        .detach(|| workflow::calibrate(&Shipped, model, &request))
        .map_err(|e| workflow_error(py, e))?;
    Ok(PyCalibration { outcome })
}

fn shipped_names() -> Vec<&'static str> {
    etalon_robots::ROBOTS.iter().map(|(n, _)| *n).collect()
}

/// The names of the robots shipped with etalon.
#[pyfunction]
fn shipped() -> Vec<&'static str> {
    shipped_names()
}

#[pymodule]
fn _etalon(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<PyRobot>()?;
    m.add_class::<PyCalibration>()?;
    m.add_function(wrap_pyfunction!(calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(shipped, m)?)?;
    for (name, class) in [
        ("Error", py.get_type::<Error>()),
        ("RobotFileError", py.get_type::<RobotFileError>()),
        ("DataError", py.get_type::<DataError>()),
        ("UrdfError", py.get_type::<UrdfError>()),
        ("InputError", py.get_type::<InputError>()),
        ("CalibrationError", py.get_type::<CalibrationError>()),
        ("WriteError", py.get_type::<WriteError>()),
    ] {
        m.add(name, class)?;
    }
    Ok(())
}
