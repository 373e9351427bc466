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
use etalon::calibrate::Sigmas;
use etalon::methods::Method;
use etalon::methods::constrained::BallDistance;
use etalon::model::{Model, ModelError, Unit};
use etalon::workflow::{self, Identification, IdentifyRequest, Outcome, PlanRequest, Planned, Request, Select};
use etalon_robots::{Kinematics, Shipped};
use numpy::{PyArray1, PyArray2, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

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
    let err = located::<RobotFileError>(py, message, Some(e.file.clone()), e.line, None, key);
    // A robot file's column is a number (a data file's is a name).
    let _ = err.value(py).setattr("column", e.column);
    err
}

fn workflow_error(py: Python<'_>, e: workflow::Error) -> PyErr {
    match e {
        workflow::Error::Model(m) => model_error(py, &m),
        workflow::Error::Data(d) => {
            let err = located::<DataError>(py, d.to_string(), Some(d.file.clone()), d.line, d.column.clone(), None);
            // Arrays have rows, not lines: line 2 of their CSV is row 0.
            let row = (d.file == ARRAYS)
                .then_some(d.line)
                .flatten()
                .and_then(|l| l.checked_sub(2));
            let _ = err.value(py).setattr("row", row);
            err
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

/// Writes `text` to `path` whole or not at all (the library's atomic write).
fn write_file(py: Python<'_>, path: &std::path::Path, text: &str) -> PyResult<()> {
    etalon::io::write_atomic(path, text.as_bytes()).map_err(|source| {
        workflow_error(
            py,
            workflow::Error::Write {
                path: path.to_path_buf(),
                source,
            },
        )
    })
}

/// A report's JSON text as a Python dict.
fn dict<'py>(py: Python<'py>, json: String) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (json,))
}

/// `value` as a C-contiguous float64 array: numpy converts lists, ints and
/// strided views (a C-contiguous float64 array is taken as it is); a string
/// or object array fails with numpy's own message, under `name`.
fn float64_array<'py>(name: &str, value: &Bound<'py, PyAny>) -> PyResult<Bound<'py, numpy::PyArrayDyn<f64>>> {
    let np = value.py().import("numpy")?;
    let arr = np
        .call_method1("ascontiguousarray", (value, np.getattr("float64")?))
        .map_err(|e| PyValueError::new_err(format!("{name}: not an array of numbers ({e})")))?;
    arr.cast_into().map_err(|e| PyValueError::new_err(e.to_string()))
}

/// The first entry of `flat` (rows of `width`) that is not finite, as the
/// error that names it: `{name}[row, column] is {value}: {what} must be
/// finite numbers`.
fn all_finite(name: &str, flat: &[f64], width: usize, what: &str) -> PyResult<()> {
    match flat.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(at) => Err(PyValueError::new_err(format!(
            "{name}[{}, {}] is {}: {what} must be finite numbers",
            at / width.max(1),
            at % width.max(1),
            flat[at]
        ))),
    }
}

/// Results of one configuration or many: `data` row-major as `dims` (one)
/// or `(rows, dims...)` (many).
fn shaped<'py>(
    py: Python<'py>,
    data: Vec<f64>,
    rows: usize,
    dims: [usize; 2],
    single: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let a = PyArray1::from_vec(py, data);
    Ok(if single {
        a.reshape(dims)?.into_any()
    } else {
        a.reshape([rows, dims[0], dims[1]])?.into_any()
    })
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

    /// The readings `q` of shape (n,) or (N, n), any real dtype, any
    /// layout, in the file's units unless `si`: checked (shape, finite),
    /// with the factor that makes each column SI.
    fn readings<'py>(&self, q: &Bound<'py, PyAny>, si: bool) -> PyResult<Readings<'py>> {
        let model = self.model();
        let n = model.n_readings();
        let arr = float64_array("q", q)?;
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
        let array = arr.readonly();
        let flat = array.as_slice().map_err(|e| PyValueError::new_err(e.to_string()))?;
        all_finite("q", flat, n, "readings")?;
        let scale = if si { vec![1.0; n] } else { model.reading_scales() };
        Ok(Readings {
            array,
            scale,
            rows,
            single,
        })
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

/// Checked readings borrowed from their numpy array.
struct Readings<'py> {
    array: numpy::PyReadonlyArrayDyn<'py, f64>,
    /// Per column, the factor to SI.
    scale: Vec<f64>,
    rows: usize,
    single: bool,
}

impl Readings<'_> {
    /// The readings, row-major (checked contiguous when made).
    fn flat(&self) -> &[f64] {
        self.array.as_slice().unwrap_or(&[])
    }
}

/// Calls `f` with each row of `flat` in SI (`scale` per column), through
/// one buffer: no copy of the whole array.
fn each_si(flat: &[f64], scale: &[f64], mut f: impl FnMut(&[f64])) {
    let mut q = vec![0.0; scale.len()];
    for row in flat.chunks(scale.len().max(1)) {
        for ((qk, v), s) in q.iter_mut().zip(row).zip(scale) {
            *qk = v * s;
        }
        f(&q);
    }
}

/// Appends the 6 x k matrix whose columns are `jac`, row by row.
fn transpose_into(jac: &[[f64; 6]], out: &mut Vec<f64>) {
    for r in 0..6 {
        out.extend(jac.iter().map(|col| col[r]));
    }
}

#[pymethods]
impl PyRobot {
    /// A robot file (YAML), or a shipped robot's name when no such file exists.
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<PyRobot> {
        let name = path.to_string_lossy().to_string();
        if !etalon_robots::names_a_file(&name)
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
        let write = |path: &std::path::Path, text: &str| write_file(py, path, text);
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
        let readings = self.readings(q, si)?;
        let (flat, scale, rows, single) = (readings.flat(), &readings.scale, readings.rows, readings.single);
        let xi = self.xi_or_nominal(xi)?;
        let ls = self.length_scale(si);
        let data = py.detach(|| {
            let prep = self.kin.prepare(&xi);
            let mut out = Vec::with_capacity(rows * 16);
            each_si(flat, scale, |q| {
                let p = self.kin.pose(&prep, q);
                for r in 0..3 {
                    out.extend_from_slice(&[p.rot[(r, 0)], p.rot[(r, 1)], p.rot[(r, 2)], p.pos[r] * ls]);
                }
                out.extend_from_slice(&[0.0, 0.0, 0.0, 1.0]);
            });
            out
        });
        shaped(py, data, rows, [4, 4], single)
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
        let readings = self.readings(q, si)?;
        let (flat, scale, rows, single) = (readings.flat(), &readings.scale, readings.rows, readings.single);
        let xi = self.xi_or_nominal(xi)?;
        let p = xi.len();
        let data = py.detach(|| {
            let prep = self.kin.prepare(&xi);
            let mut jac = vec![[0.0; 6]; p];
            let mut out = Vec::with_capacity(rows * 6 * p);
            each_si(flat, scale, |q| {
                self.kin.pose_param_jacobian(&prep, q, &mut jac);
                transpose_into(&jac, &mut out);
            });
            out
        });
        shaped(py, data, rows, [6, p], single)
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
        let readings = self.readings(q, si)?;
        let (flat, scale, rows, single) = (readings.flat(), &readings.scale, readings.rows, readings.single);
        let xi = self.xi_or_nominal(xi)?;
        let n = self.model().n_readings();
        let data = py.detach(|| {
            let prep = self.kin.prepare(&xi);
            let mut jac = vec![[0.0; 6]; n];
            let mut out = Vec::with_capacity(rows * 6 * n);
            each_si(flat, scale, |q| {
                self.kin.pose_joint_jacobian(&prep, q, &mut jac);
                transpose_into(&jac, &mut out);
            });
            out
        });
        shaped(py, data, rows, [6, n], single)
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
        dict(py, self.outcome.json_text())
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

/// How measurements given as arrays are named in messages and reports.
const ARRAYS: &str = "<arrays>";

/// The array keys `calibrate` takes and the CSV columns each becomes.
const ARRAY_COLUMNS: [(&str, &[&str]); 8] = [
    ("xyz", &["x", "y", "z"]),
    ("quaternion", &["qw", "qx", "qy", "qz"]),
    ("ball", &["ball"]),
    ("plane", &["plane"]),
    ("pair", &["pair"]),
    ("pose", &["pose"]),
    ("point", &["point"]),
    ("uv", &["u", "v"]),
];

/// The measurement file that `arrays` (`q` and the method's keys, one row
/// per measurement) spell, in the robot file's units as a file holds them.
/// Numbers are written in Rust's shortest form that reads back to the same
/// double, so that arrays and a file of the same values calibrate alike.
fn csv_of_arrays(model: &Model, arrays: &Bound<'_, PyDict>) -> PyResult<String> {
    let n = model.n_readings();
    let mut columns: Vec<String> = (1..=n).map(|k| format!("q{k}")).collect();
    // Each column's fields, as text.
    let mut fields: Vec<Vec<String>> = Vec::new();
    let numbers = |key: &str, value: &Bound<'_, PyAny>, width: usize| -> PyResult<Vec<Vec<String>>> {
        let a = float64_array(key, value)?;
        let shape = a.shape().to_vec();
        let ok = match shape.as_slice() {
            [_] => width == 1,
            [_, w] => *w == width,
            _ => false,
        };
        if !ok {
            return Err(PyValueError::new_err(format!(
                "{key} has shape {shape:?}: give (N, {width}){}",
                if width == 1 { " or (N,)" } else { "" }
            )));
        }
        let ro = a.readonly();
        let flat = ro.as_slice().map_err(|e| PyValueError::new_err(e.to_string()))?;
        all_finite(key, flat, width, "measurements")?;
        Ok((0..width)
            .map(|c| flat.iter().skip(c).step_by(width).map(|v| format!("{v}")).collect())
            .collect())
    };
    let q = arrays
        .get_item("q")?
        .ok_or_else(|| InputError::new_err("the arrays need `q`: the readings, shape (N, n), in the file's units"))?;
    fields.extend(numbers("q", &q, n)?);
    for (key, value) in arrays.iter() {
        let key: String = key.extract()?;
        if key == "q" {
            continue;
        }
        let Some((_, names)) = ARRAY_COLUMNS.iter().find(|(k, _)| *k == key) else {
            let known: Vec<&str> = ARRAY_COLUMNS.iter().map(|(k, _)| *k).collect();
            return Err(InputError::new_err(format!(
                "no array `{key}`: the arrays are `q` and {}",
                known.join(", ")
            )));
        };
        columns.extend(names.iter().map(|c| c.to_string()));
        if matches!(key.as_str(), "ball" | "plane" | "pair") {
            // Labels: any values, named by their text.
            let labels: Vec<String> = value
                .try_iter()?
                .map(|v| v.and_then(|v| v.str().map(|s| s.to_string())))
                .collect::<PyResult<_>>()?;
            if let Some(bad) = labels.iter().find(|l| l.contains([',', '\n', '"', '#'])) {
                return Err(PyValueError::new_err(format!(
                    "{key}: label `{bad}` holds a comma, quote, # or line break"
                )));
            }
            fields.push(labels);
        } else {
            fields.extend(numbers(&key, &value, names.len())?);
        }
    }
    let rows = fields[0].len();
    if let Some((c, f)) = columns.iter().zip(&fields).find(|(_, f)| f.len() != rows) {
        return Err(PyValueError::new_err(format!(
            "column `{c}` has {} rows and `q` has {rows}: one row per measurement",
            f.len()
        )));
    }
    let mut csv = columns.join(",");
    csv.push('\n');
    for r in 0..rows {
        let row: Vec<&str> = fields.iter().map(|f| f[r].as_str()).collect();
        csv.push_str(&row.join(","));
        csv.push('\n');
    }
    Ok(csv)
}

/// Measurements as a workflow takes them: a CSV file's path, or arrays as
/// the CSV text they spell, named [`ARRAYS`].
fn measurements(model: &Model, data: &Bound<'_, PyAny>) -> PyResult<(PathBuf, Option<String>)> {
    match data.cast::<PyDict>() {
        Ok(arrays) => Ok((PathBuf::from(ARRAYS), Some(csv_of_arrays(model, arrays)?))),
        Err(_) => Ok((data.extract::<PathBuf>()?, None)),
    }
}

/// A ball distance `(a, b, metres)` or `(a, b, metres, sigma)`.
type Distance = (String, String, f64, Option<f64>);

/// Calibrates `robot` from measurements, as `etalon calibrate` does with
/// the same options (lengths in metres, angles in radians: SI, unlike the
/// command's unit suffixes). `data` is a CSV file as the command reads it,
/// or a dict of arrays, one row per measurement, in the robot file's units:
/// `q` (N, n) and the method's own, `xyz` (N, 3), `quaternion` (N, 4: qw,
/// qx, qy, qz), the labels `ball`, `plane` or `pair` (N,), for vision `pose`
/// and `point` (N,) and `uv` (N, 2); they calibrate as the same file would.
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
    data: &Bound<'_, PyAny>,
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
    let (path, text) = measurements(robot.model(), data)?;
    let mut request = Request::new(method, path);
    request.data_text = text;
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

/// The measurement noise of `identify` and `plan`: the given SI values,
/// else the command's tracker defaults.
fn noise(sigma_pos: Option<f64>, sigma_rot: Option<f64>) -> Sigmas {
    let d = etalon::defaults::tracker_noise();
    Sigmas {
        pos: sigma_pos.unwrap_or(d.pos),
        rot: sigma_rot.unwrap_or(d.rot),
    }
}

/// What a method can identify, and the accuracy to expect: `etalon identify`.
#[pyclass(name = "Identification", module = "etalon", frozen)]
struct PyIdentification {
    found: Identification,
}

#[pymethods]
impl PyIdentification {
    /// The identifiable parameters' names.
    #[getter]
    fn identifiable(&self) -> Vec<String> {
        let id = &self.found.identifiability;
        id.kept.iter().map(|&k| id.names[k].clone()).collect()
    }

    /// The parameters the method cannot identify, held at their values.
    #[getter]
    fn not_identifiable(&self) -> Vec<String> {
        let id = &self.found.identifiability;
        (0..id.names.len())
            .filter(|k| !id.kept.contains(k))
            .map(|k| id.names[k].clone())
            .collect()
    }

    /// The analysis as a dict (the JSON of `etalon identify --json`).
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        dict(py, self.found.json_text())
    }

    /// The analysis as `etalon identify` prints it.
    #[getter]
    fn text(&self) -> String {
        self.found.text()
    }

    fn __repr__(&self) -> String {
        self.found.text()
    }
}

/// Which parameters `method` can identify on `robot`: from measurements
/// (`data`, a CSV file or arrays as `calibrate` takes them) or, without them, from a design of `poses` random
/// configurations, as `etalon identify` does (noise in SI: metres, radians).
#[pyfunction]
#[pyo3(signature = (robot, method, data = None, *, poses = 100, setup = None, rank_tolerance = 1e-8, sigma_pos = None, sigma_rot = None))]
#[allow(clippy::too_many_arguments)]
fn identify(
    py: Python<'_>,
    robot: &PyRobot,
    method: &str,
    data: Option<&Bound<'_, PyAny>>,
    poses: usize,
    setup: Option<PathBuf>,
    rank_tolerance: f64,
    sigma_pos: Option<f64>,
    sigma_rot: Option<f64>,
) -> PyResult<PyIdentification> {
    let (data, data_text) = match data {
        None => (None, None),
        Some(d) => {
            let (path, text) = measurements(robot.model(), d)?;
            (Some(path), text)
        }
    };
    let request = IdentifyRequest {
        method: method.parse().map_err(InputError::new_err)?,
        data,
        data_text,
        poses,
        setup,
        rank_tolerance,
        noise: noise(sigma_pos, sigma_rot),
    };
    let model = robot.model().clone();
    let found = py
        .detach(|| workflow::identify(&Shipped, model, &request))
        .map_err(|e| workflow_error(py, e))?;
    Ok(PyIdentification { found })
}

/// A plan: which configurations to measure, and what they predict: `etalon plan`.
#[pyclass(name = "Plan", module = "etalon", frozen)]
struct PyPlan {
    planned: Planned,
}

#[pymethods]
impl PyPlan {
    /// The planned configurations, (N, n), in the robot file's units.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = &self.planned.model;
        let rows: Vec<Vec<f64>> = self
            .planned
            .plan
            .configs
            .iter()
            .map(|q| m.readings_from_si(q))
            .collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }

    /// The plan's CSV, as `etalon plan --out` writes it (ready for
    /// `etalon simulate --q-file`).
    fn csv(&self) -> String {
        self.planned.csv()
    }

    /// The plan's table, as `etalon plan` prints it.
    #[getter]
    fn text(&self) -> String {
        self.planned.text()
    }

    fn __repr__(&self) -> String {
        self.planned.text()
    }
}

/// Plans `poses` configurations to measure for `method`, as `etalon plan`
/// does (margin in radians, noise in metres and radians, `noise_px` for
/// vision; `setup` the camera and target file of a vision plan).
#[pyfunction]
#[pyo3(signature = (
    robot, method, poses, *, candidates = None, margin = None, sigma_pos = None, sigma_rot = None,
    noise_px = None, criterion = "accuracy", seed = 1, refine = true, bound = false, setup = None
))]
#[allow(clippy::too_many_arguments)]
fn plan(
    py: Python<'_>,
    robot: &PyRobot,
    method: &str,
    poses: usize,
    candidates: Option<usize>,
    margin: Option<f64>,
    sigma_pos: Option<f64>,
    sigma_rot: Option<f64>,
    noise_px: Option<f64>,
    criterion: &str,
    seed: u64,
    refine: bool,
    bound: bool,
    setup: Option<PathBuf>,
) -> PyResult<PyPlan> {
    use etalon::plan::Criterion;
    let mut request = PlanRequest::new(method.parse().map_err(InputError::new_err)?, poses);
    request.candidates = candidates;
    if let Some(m) = margin {
        request.margin = m;
    }
    request.noise = noise(sigma_pos, sigma_rot);
    if let Some(px) = noise_px {
        request.noise_px = px;
    }
    request.criterion = match criterion {
        "accuracy" => Criterion::Accuracy,
        "d" | "D" => Criterion::D,
        "o1" | "O1" => Criterion::O1,
        other => {
            return Err(InputError::new_err(format!(
                "no criterion `{other}`: accuracy, d or o1"
            )));
        }
    };
    request.seed = seed;
    request.refine = refine;
    request.bound = bound;
    request.setup = setup;
    let model = robot.model().clone();
    let planned = py
        .detach(|| workflow::plan(&Shipped, model, &request))
        .map_err(|e| workflow_error(py, e))?;
    Ok(PyPlan { planned })
}

/// Compensated targets: the readings that bring the calibrated robot where
/// the nominal controller meant to go, as `etalon compensate` writes them.
#[pyclass(name = "Compensation", module = "etalon", frozen)]
struct PyCompensation {
    out: workflow::Compensation,
    model: Model,
}

#[pymethods]
impl PyCompensation {
    /// The compensated readings, (N, n), in the robot file's units.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self
            .out
            .rows
            .iter()
            .map(|c| self.model.readings_from_si(&c.q))
            .collect();
        Ok(PyArray2::from_vec2(py, &rows)?)
    }

    /// Each row's status: `ok`, `unreachable`, `near singular` or `limit`.
    #[getter]
    fn status(&self) -> Vec<&'static str> {
        self.out.rows.iter().map(|c| c.status.as_str()).collect()
    }

    /// Each row's position residual (m) after compensation.
    #[getter]
    fn position_error<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_vec(py, self.out.rows.iter().map(|c| c.position_error).collect())
    }

    /// Whether every row is ok (the command exits 1 otherwise).
    #[getter]
    fn ok(&self) -> bool {
        self.out.count(etalon::compensate::Status::Ok) == self.out.rows.len()
    }

    /// The warnings the command prints: a calibrated tool far from the
    /// nominal one, targets beyond what the calibration measured.
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.out
            .tool_text()
            .into_iter()
            .chain(self.out.forecast_text())
            .collect()
    }

    /// The compensated CSV, as `etalon compensate --out` writes it.
    fn csv(&self) -> String {
        self.out.csv()
    }

    /// Writes the compensated CSV, whole or not at all.
    fn write(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        write_file(py, &path, &self.out.csv())
    }
}

/// Compensates targets for a controller that runs `nominal`, with the
/// calibrated robot `calibrated`, as `etalon compensate` does: Cartesian
/// `targets` (a CSV: x,y,z[, qw,qx,qy,qz][, q1..qn]) or a joint `program`
/// taught on the nominal model (a CSV: q1..qn), in the robot's frame
/// (`frame="robot"`, the calibrated model registered onto the nominal) or
/// the calibration's measurement frame (`"measurement"`).
#[pyfunction]
#[pyo3(signature = (calibrated, nominal, *, targets = None, program = None, frame = "robot", max_condition = 1e3))]
fn compensate(
    py: Python<'_>,
    calibrated: &PyRobot,
    nominal: &PyRobot,
    targets: Option<PathBuf>,
    program: Option<PathBuf>,
    frame: &str,
    max_condition: f64,
) -> PyResult<PyCompensation> {
    let file = calibrated.model().clone();
    let forecast = etalon::calibrate::Forecast::of(&file);
    // A calibrated file of a shipped robot runs on its generated code.
    let (cal, cal_xi) = Kinematics::load_calibrated(file);
    let which = match (&targets, &program) {
        (Some(f), None) => workflow::Targets::Cartesian(f),
        (None, Some(f)) => workflow::Targets::Program(f),
        _ => return Err(InputError::new_err("give targets= or program= (one of them)")),
    };
    let frame = match frame {
        "robot" => workflow::TargetFrame::Robot,
        "measurement" => workflow::TargetFrame::Measurement,
        other => return Err(InputError::new_err(format!("no frame `{other}`: robot or measurement"))),
    };
    let options = etalon::compensate::Options {
        max_condition,
        ..Default::default()
    };
    let out = py.detach(|| {
        let mut out = workflow::compensate(&cal, &cal_xi, &nominal.kin, which, frame, &options)?;
        if let (None, Some(f)) = (&out.forecast, forecast) {
            out.set_forecast(f, &cal, &cal_xi);
        }
        Ok::<_, workflow::Error>(out)
    });
    let out = out.map_err(|e| workflow_error(py, e))?;
    Ok(PyCompensation {
        out,
        model: cal.model().clone(),
    })
}

/// Simulated measurements of a true robot drawn from the nominal one:
/// `etalon simulate`.
#[pyclass(name = "Simulation", module = "etalon", frozen)]
struct PySimulation {
    sim: etalon_sim::workflow::Simulated,
}

#[pymethods]
impl PySimulation {
    /// The measurement file's text (CSV), as `etalon simulate --out` writes it.
    #[getter]
    fn csv(&self) -> String {
        self.sim.csv.clone()
    }

    /// The true robot the measurements were made of.
    #[getter]
    fn truth(&self) -> PyRobot {
        PyRobot::new(self.sim.truth.clone())
    }

    /// How many configurations were measured.
    #[getter]
    fn measured(&self) -> usize {
        self.sim.measured
    }

    /// What the command prints beside the file (a camera placed, rows left out).
    #[getter]
    fn notes(&self) -> Vec<String> {
        self.sim.notes.iter().chain(&self.sim.warnings).cloned().collect()
    }

    /// Writes the measurements to `data` and, where given, the true robot
    /// to `truth` (a robot file), each whole or not at all.
    #[pyo3(signature = (data, truth = None))]
    fn write(&self, py: Python<'_>, data: PathBuf, truth: Option<PathBuf>) -> PyResult<()> {
        write_file(py, &data, &self.sim.csv)?;
        if let Some(t) = truth {
            write_file(
                py,
                &t,
                &self.sim.truth.to_yaml(&["True robot simulated by etalon.".to_string()]),
            )?;
        }
        Ok(())
    }
}

/// Simulates `poses` measurements of `robot` by `method`, as `etalon
/// simulate` does with the same seed (SI: noise in metres and radians,
/// errors in metres, radians and a relative gear error, the instrument's
/// distance in metres; `balls` the centres touched, method ball).
#[pyfunction]
#[pyo3(signature = (
    robot, method, poses = 50, *, q_file = None, balls = None, noise = None, noise_rot = None,
    length_error = 1e-3, angle_error = None, gear_error = 1e-3, distance = 2.0, setup = None,
    noise_px = None, groups = None, seed = 1
))]
#[allow(clippy::too_many_arguments)]
fn simulate(
    py: Python<'_>,
    robot: &PyRobot,
    method: &str,
    poses: usize,
    q_file: Option<PathBuf>,
    balls: Option<Vec<[f64; 3]>>,
    noise: Option<f64>,
    noise_rot: Option<f64>,
    length_error: f64,
    angle_error: Option<f64>,
    gear_error: f64,
    distance: f64,
    setup: Option<PathBuf>,
    noise_px: Option<f64>,
    groups: Option<usize>,
    seed: u64,
) -> PyResult<PySimulation> {
    use etalon_sim::workflow::SimulateRequest;
    let mut request = SimulateRequest::new(method.parse().map_err(InputError::new_err)?, poses);
    request.q_file = q_file;
    request.sites = balls
        .unwrap_or_default()
        .into_iter()
        .enumerate()
        .map(|(i, c)| {
            (
                (i + 1).to_string(),
                etalon::plan::Site::Ball(etalon::nalgebra::Vector3::from(c)),
            )
        })
        .collect();
    request.noise = noise;
    request.noise_rot = noise_rot;
    request.levels.length = length_error;
    if let Some(a) = angle_error {
        request.levels.angle = a;
    }
    request.levels.gear = gear_error;
    request.distance = distance;
    request.setup = setup;
    if let Some(px) = noise_px {
        request.noise_px = px;
    }
    request.groups = groups;
    request.seed = seed;
    let model = robot.model().clone();
    let sim = py
        .detach(|| etalon_sim::workflow::simulate(&model, &request))
        .map_err(|e| workflow_error(py, e))?;
    Ok(PySimulation { sim })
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
    m.add_class::<PyIdentification>()?;
    m.add_class::<PyPlan>()?;
    m.add_class::<PyCompensation>()?;
    m.add_class::<PySimulation>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(compensate, m)?)?;
    m.add_function(wrap_pyfunction!(identify, m)?)?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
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
