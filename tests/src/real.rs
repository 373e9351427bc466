//! The real-data benchmark: published measurements of real robots, each
//! with the protocol its peer was judged by, calibrated through the library
//! workflow as `etalon calibrate` runs it (`fixtures/figaroh_mocap/README.md`
//! and `fixtures/positioner_2axis/` say where the data come from).
//!
//! - TIAGo, next day: fit one day (37 postures), predict another day (62)
//!   with the frames carried over; the position of marker 1, or the 6D pose
//!   of the four markers' body.
//! - TALOS, 6D: 5 folds over the 56 postures, frames refitted per fold;
//!   the pooled position RMS of the end-effector body.
//! - The two-axis positioner, 6D: in-sample and 5-fold means (the peer's
//!   measure there is the mean, not the RMS).
//!
//! Each is run with the default and with every variant a user can choose
//! (`--select cv`, `--select all`, gears held with `fixed: [gear]`), so that
//! the default is judged against etalon's own alternatives and the peer.

use std::path::{Path, PathBuf};

use etalon::data::Table;
use etalon::methods::Method;
use etalon::nalgebra::{Matrix3, Vector3};
use etalon::pose::rotation_angle;
use etalon::workflow::{self, Fit, Interpreted, Outcome, Request, Select};
use etalon::{Chain, Model, Pose, Robot};

/// How the model is chosen: the default or one of the user's alternatives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// `etalon calibrate` with no option (the gear prior).
    Default,
    /// `--select cv`.
    Cv,
    /// `--select all`: every identifiable parameter.
    All,
    /// The default with the gear ratios held at the file's values
    /// (`fixed: [gear]` in the robot file).
    GearsHeld,
}

impl Variant {
    /// Every variant, the default first.
    pub const ALL: [Variant; 4] = [Variant::Default, Variant::Cv, Variant::All, Variant::GearsHeld];

    /// As the user writes it.
    pub fn label(self) -> &'static str {
        match self {
            Variant::Default => "default",
            Variant::Cv => "--select cv",
            Variant::All => "--select all",
            Variant::GearsHeld => "gears held (fixed: [gear])",
        }
    }
}

/// Position (m) and orientation (rad) errors, one each per posture.
pub type Errors = (Vec<f64>, Vec<f64>);

/// What one protocol measured for one variant. Lengths m, angles rad.
#[derive(Clone, Debug)]
pub struct Figures {
    /// Parameters estimated (identified, not held).
    pub identified: usize,
    /// Position RMS over the fitted postures.
    pub fit_rms: f64,
    /// The protocol's held-out position figure (RMS, or the mean for the
    /// positioner).
    pub held: f64,
    /// The held-out orientation figure (6D protocols).
    pub held_rot: Option<f64>,
    /// Held-out position error of each held-out posture, in its file's order.
    pub per_posture: Vec<f64>,
}

/// The folder of a fixture set.
pub fn fixtures(set: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures").join(set)
}

const TIAGO_FIT: &str = "qualisys_2021-11-30_static_postures.csv";
const TIAGO_NEXT: &str = "qualisys_2021-11-26_static_postures.csv";
const TALOS: &str = "qualisys_2022-03-15-1354_left_static_postures.csv";

/// The robot file of a set, with the variant's edit.
fn robot(set: &str, file: &str, variant: Variant) -> Result<Model, String> {
    let path = fixtures(set).join(file);
    let mut text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    if variant == Variant::GearsHeld {
        text.push_str("fixed: [gear]\n");
    }
    Model::from_yaml_str(&text, &path.display().to_string()).map_err(|e| e.to_string())
}

fn request(method: Method, data: &Path, variant: Variant) -> Request {
    let mut r = Request::new(method, data);
    r.select = match variant {
        Variant::Cv => Some(Select::Cv),
        Variant::All => Some(Select::All),
        Variant::Default | Variant::GearsHeld => None,
    };
    r
}

/// A measured pose from the TIAGo hand's four markers: origin marker 1, x
/// towards marker 2, z = x cross (marker 4 - marker 1), y = z cross x.
fn marker_pose(m: [Vector3<f64>; 4]) -> Pose {
    let x = (m[1] - m[0]).normalize();
    let z = x.cross(&(m[3] - m[0])).normalize();
    let y = z.cross(&x);
    Pose::from_parts(Matrix3::from_columns(&[x, y, z]), m[0])
}

/// The measured poses (or positions) of a TIAGo file, in its row order.
fn tiago_poses(t: &Table) -> Result<Vec<Pose>, String> {
    let col = |name: &str| t.require(name, "a TIAGo marker coordinate").map_err(|e| e.to_string());
    let mut cols = [[0usize; 3]; 4];
    for (k, c) in cols.iter_mut().enumerate() {
        for (a, axis) in ["x", "y", "z"].iter().enumerate() {
            c[a] = col(&format!("{axis}{}", k + 1))?;
        }
    }
    (0..t.len())
        .map(|r| {
            let mut m = [Vector3::zeros(); 4];
            for (k, c) in cols.iter().enumerate() {
                for a in 0..3 {
                    m[k][a] = t.number(r, c[a]).map_err(|e| e.to_string())?;
                }
            }
            Ok(marker_pose(m))
        })
        .collect()
}

/// The end-effector body in the waist body, for each TALOS row.
fn talos_poses(t: &Table) -> Result<Vec<Pose>, String> {
    let body = |name: &str, r: usize| -> Result<Pose, String> {
        let v = |k: &str| {
            let c = t
                .require(&format!("{name}_{k}"), "a TALOS body's pose")
                .map_err(|e| e.to_string())?;
            t.number(r, c).map_err(|e| e.to_string())
        };
        let pos = Vector3::new(v("x")?, v("y")?, v("z")?);
        let (w, x, y, z) = (v("qw")?, v("qx")?, v("qy")?, v("qz")?);
        let n = (w * w + x * x + y * y + z * z).sqrt();
        Ok(Pose::from_quaternion(w / n, x / n, y / n, z / n, pos))
    };
    (0..t.len())
        .map(|r| Ok(body("waist", r)?.inverse().compose(&body("endeffector", r)?)))
        .collect()
}

/// A measurement file etalon reads: the readings by the joints' names and
/// `x,y,z` (and `qw,qx,qy,qz` where `six_d`) of `poses`.
fn write_data(model: &Model, t: &Table, poses: &[Pose], six_d: bool, path: &Path) -> Result<(), String> {
    let names: Vec<&str> = model.joints.iter().filter_map(|j| j.name.as_deref()).collect();
    let cols: Vec<usize> = names
        .iter()
        .map(|n| t.require(n, "a joint's reading").map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    let mut out = names.join(",");
    out.push_str(if six_d { ",x,y,z,qw,qx,qy,qz\n" } else { ",x,y,z\n" });
    for (r, pose) in poses.iter().enumerate() {
        for &c in &cols {
            out.push_str(t.text(r, c));
            out.push(',');
        }
        out.push_str(&format!("{:?},{:?},{:?}", pose.pos.x, pose.pos.y, pose.pos.z));
        if six_d {
            let [w, x, y, z] = pose.quaternion();
            out.push_str(&format!(",{w:?},{x:?},{y:?},{z:?}"));
        }
        out.push('\n');
    }
    std::fs::write(path, out).map_err(|e| format!("{}: {e}", path.display()))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("etalon-real-{name}-{}", std::process::id()));
    let _ = std::fs::create_dir_all(&d);
    d
}

/// Position (and orientation) errors of `model` at `t`'s readings against
/// `poses`.
fn errors(model: &Model, t: &Table, poses: &[Pose]) -> Result<Errors, String> {
    let chain = Chain::new(model.clone());
    let prep = chain.prepare(&model.xi());
    let qs = t.readings(model).map_err(|e| e.to_string())?;
    Ok(qs
        .iter()
        .zip(poses)
        .map(|(q, m)| {
            let p = chain.pose(&prep, q);
            ((p.pos - m.pos).norm(), rotation_angle(&(m.rot.transpose() * p.rot)))
        })
        .unzip())
}

/// Root mean square.
pub fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|e| e * e).sum::<f64>() / v.len() as f64).sqrt()
}

fn identified(o: &Outcome) -> usize {
    match &o.fit {
        Fit::Classical { cal, .. } => cal.identified.len(),
        _ => 0,
    }
}

fn calibrate(model: Model, request: &Request) -> Result<Outcome, String> {
    let o = workflow::calibrate(&Interpreted, model, request).map_err(|e| e.to_string())?;
    if !o.accepted() {
        return Err(format!("not accepted:\n{}", o.text()));
    }
    Ok(o)
}

/// The TIAGo split as files: the robot file (with the variant's edit), the
/// fitted day written as etalon reads it, and both days' readings and
/// measured poses.
pub struct TiagoSplit {
    /// The robot file's model.
    pub model: Model,
    /// The 2021-11-30 postures as a measurement file (position or 6D).
    pub fit_data: PathBuf,
    /// The fitted day's table and measured poses.
    pub fit: (Table, Vec<Pose>),
    /// The next day's (2021-11-26) table and measured poses.
    pub next: (Table, Vec<Pose>),
    dir: PathBuf,
}

impl TiagoSplit {
    /// Reads the split; `six_d` writes the markers' 6D pose, else marker 1.
    pub fn new(variant: Variant, six_d: bool) -> Result<TiagoSplit, String> {
        let model = robot("figaroh_mocap", "tiago_nominal.yaml", variant)?;
        let read = |f: &str| Table::read(&fixtures("figaroh_mocap").join(f)).map_err(|e| e.to_string());
        let (fit, next) = (read(TIAGO_FIT)?, read(TIAGO_NEXT)?);
        let (fit_poses, next_poses) = (tiago_poses(&fit)?, tiago_poses(&next)?);
        let dir = scratch(if six_d { "tiago6d" } else { "tiago" });
        let fit_data = dir.join("fit.csv");
        write_data(&model, &fit, &fit_poses, six_d, &fit_data)?;
        Ok(TiagoSplit {
            model,
            fit_data,
            fit: (fit, fit_poses),
            next: (next, next_poses),
            dir,
        })
    }

    /// Position and orientation errors of `calibrated` on the fitted day
    /// and on the next day.
    pub fn errors(&self, calibrated: &Model) -> Result<[Errors; 2], String> {
        Ok([
            errors(calibrated, &self.fit.0, &self.fit.1)?,
            errors(calibrated, &self.next.0, &self.next.1)?,
        ])
    }
}

impl Drop for TiagoSplit {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// TIAGo: fit the 2021-11-30 postures, predict the 2021-11-26 ones with the
/// frames carried over; marker 1's position, or the markers' 6D pose.
pub fn tiago_next_day(variant: Variant, six_d: bool) -> Result<Figures, String> {
    let split = TiagoSplit::new(variant, six_d)?;
    let method = if six_d { Method::Pose } else { Method::Position };
    let o = calibrate(split.model.clone(), &request(method, &split.fit_data, variant))?;
    let [(fit_p, _), (held_p, held_r)] = split.errors(o.calibrated())?;
    Ok(Figures {
        identified: identified(&o),
        fit_rms: rms(&fit_p),
        held: rms(&held_p),
        held_rot: six_d.then(|| rms(&held_r)),
        per_posture: held_p,
    })
}

/// TALOS: 5-fold cross-validation over the 56 postures (each fold refits
/// the frames), the end-effector body's 6D pose; the pooled position RMS.
pub fn talos_folds(variant: Variant) -> Result<Figures, String> {
    let model = robot("figaroh_mocap", "talos_nominal.yaml", variant)?;
    let t = Table::read(&fixtures("figaroh_mocap").join(TALOS)).map_err(|e| e.to_string())?;
    let poses = talos_poses(&t)?;
    let dir = scratch("talos");
    let data = dir.join("talos.csv");
    write_data(&model, &t, &poses, true, &data)?;
    let mut r = request(Method::Pose, &data, variant);
    r.folds = Some(5);
    let o = calibrate(model, &r)?;
    let (fit_p, _) = errors(o.calibrated(), &t, &poses)?;
    let _ = std::fs::remove_dir_all(&dir);
    let Fit::Classical {
        cross_validation: Some((_, cv)),
        ..
    } = &o.fit
    else {
        return Err("no cross-validation in the outcome".into());
    };
    Ok(Figures {
        identified: identified(&o),
        fit_rms: rms(&fit_p),
        held: cv.pos_rms,
        held_rot: Some(cv.rot_rms),
        per_posture: Vec::new(),
    })
}

/// The two-axis positioner (205 poses): in-sample and 5-fold means of
/// |dp| and of the angle, the peer's measure.
pub fn positioner(variant: Variant) -> Result<Figures, String> {
    let model = robot("positioner_2axis", "nominal.yaml", variant)?;
    let data = fixtures("positioner_2axis").join("measurements.csv");
    let mut r = request(Method::Pose, &data, variant);
    r.folds = Some(5);
    let o = calibrate(model, &r)?;
    let Fit::Classical {
        cal,
        cross_validation: Some((_, cv)),
        ..
    } = &o.fit
    else {
        return Err("no cross-validation in the outcome".into());
    };
    Ok(Figures {
        identified: identified(&o),
        fit_rms: cal.extra.fit.calibrated.pos_rms,
        held: cv.pos_mean,
        held_rot: Some(cv.rot_mean),
        per_posture: Vec::new(),
    })
}
