//! The compensation workflow, what `etalon compensate` runs: targets read
//! from a file (Cartesian, or a joint program taught on the nominal model),
//! brought from the nominal robot's frame into the calibrated one's by the
//! registration of docs/compensation.md, compensated, and written as a CSV
//! with a status per row.

use std::fmt::Write;
use std::path::Path;

use nalgebra::Vector3;
use rand::SeedableRng;

use crate::calibrate::Forecast;
use crate::compensate::{Compensated, Options, Status, Target, compensate_xi};
use crate::data::Table;
use crate::methods::classical::register;
use crate::model::Unit;
use crate::pose::Pose;
use crate::robot::Robot;

use super::Error;

/// What the targets are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Targets<'a> {
    /// Cartesian targets: x,y,z (file length unit), optionally qw,qx,qy,qz
    /// and q1..qn (the nominal controller's joint values: they choose the branch).
    Cartesian(&'a Path),
    /// A joint-space program q1..qn taught on the nominal model: its
    /// intended poses are the nominal FK of its rows.
    Program(&'a Path),
}

/// The frame the targets are given in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TargetFrame {
    /// The robot's own frame, the nominal controller's: the calibrated model
    /// is registered onto the nominal one (best fit over the workspace).
    #[default]
    Robot,
    /// The measurement frame of the calibration (the calibrated base as is).
    Measurement,
}

/// Compensated targets and what the command writes and prints of them.
#[derive(Clone, Debug)]
pub struct Compensation {
    /// One per target, in order.
    pub rows: Vec<Compensated>,
    /// Whether the targets have orientations.
    pub orientation: bool,
    /// Where the calibrated robot file carries its calibration's
    /// uncertainty: the predicted position deviation at each row's
    /// compensated readings (m), and the calibration's largest where it
    /// measured.
    pub forecast: Option<(Vec<f64>, Forecast)>,
    /// How far the calibrated tool frame is from the nominal one (m, rad),
    /// where past [`TOOL_APART`]: the compensated readings bring the
    /// calibrated tool to the nominal tool's poses.
    pub tool_apart: Option<(f64, f64)>,
    /// The calibrated model's units and readings, for the CSV.
    model: crate::model::Model,
}

/// A calibrated tool frame this far from the nominal's (10 mm, 5 degrees)
/// is not the same tool corrected but another one (a tracker's marker, a
/// probe): a compensated program would bring it, not the tool the robot
/// carries, to the targets.
pub const TOOL_APART: (f64, f64) = (0.01, 5.0 * std::f64::consts::PI / 180.0);

/// The rigid transform that takes the calibrated model's world onto the
/// nominal's: the best fit of three points on the tool over 500 poses
/// within the nominal's limits (docs/compensation.md).
pub fn registration<C: Robot, N: Robot>(cal: &C, cal_xi: &[f64], nom: &N) -> Option<Pose> {
    let (cp, np) = (cal.prepare(cal_xi), nom.prepare(&nom.model().xi()));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(crate::defaults::DESIGN_SEED);
    let (mut a, mut b) = (Vec::new(), Vec::new());
    for q in crate::plan::random_configurations(nom.model(), 500, &mut rng) {
        let (pc, pn) = (cal.pose(&cp, &q), nom.pose(&np, &q));
        for off in [
            Vector3::zeros(),
            Vector3::new(0.1, 0.0, 0.0),
            Vector3::new(0.0, 0.1, 0.0),
        ] {
            a.push(pc.transform_point(&off));
            b.push(pn.transform_point(&off));
        }
    }
    register(&a, &b)
}

/// Reads the targets (in the nominal robot's world), compensates them with
/// the calibrated robot `cal` at `cal_xi` for the controller running `nom`.
pub fn compensate<C: Robot, N: Robot>(
    cal: &C,
    cal_xi: &[f64],
    nom: &N,
    targets: Targets,
    frame: TargetFrame,
    options: &Options,
) -> Result<Compensation, Error>
where
    C::Prepared: Sync,
    N::Prepared: Sync,
{
    let (cm, nm) = (cal.model(), nom.model());
    if cm.n_readings() != nm.n_readings() {
        return Err(Error::Input(format!(
            "the calibrated robot has {} readings, the nominal {}: they are not the same robot",
            cm.n_readings(),
            nm.n_readings()
        )));
    }
    let ls = cm.units.to_si(Unit::Length);
    let nprep = nom.prepare(&nm.xi());
    let (Targets::Cartesian(f) | Targets::Program(f)) = targets;
    let table = Table::read(f)?;
    let mut goals: Vec<Target> = Vec::with_capacity(table.len());
    let orientation;
    if let Targets::Program(_) = targets {
        orientation = true;
        for q in table.readings(nm)? {
            goals.push(Target::pose(nom.pose(&nprep, &q), Some(q)));
        }
    } else {
        let col = |n: &str| table.require(n, "a target is x,y,z[,qw,qx,qy,qz][,q1..qn]");
        let (cx, cy, cz) = (col("x")?, col("y")?, col("z")?);
        let quat = ["qw", "qx", "qy", "qz"].map(|n| table.column(n));
        orientation = quat.iter().any(Option::is_some);
        let quat = if orientation {
            Some(
                ["qw", "qx", "qy", "qz"]
                    .map(col)
                    .into_iter()
                    .collect::<Result<Vec<_>, _>>()?,
            )
        } else {
            None
        };
        let hints = if table.column("q1").is_some() {
            Some(table.readings(nm)?)
        } else {
            None
        };
        for r in 0..table.len() {
            let p = Vector3::new(table.number(r, cx)?, table.number(r, cy)?, table.number(r, cz)?) * ls;
            let hint = hints.as_ref().map(|h| h[r].clone());
            goals.push(match &quat {
                Some(c) => {
                    let rot = table.unit_quaternion(r, [c[0], c[1], c[2], c[3]])?;
                    Target::pose(Pose::from_parts(rot, p), hint)
                }
                None => Target::position(p, hint),
            });
        }
    }
    // Targets into the calibrated model's world.
    let to_cal = match frame {
        TargetFrame::Robot => registration(cal, cal_xi, nom)
            .ok_or_else(|| Error::Input("cannot register the calibrated model onto the nominal one".into()))?
            .inverse(),
        TargetFrame::Measurement => Pose::identity(),
    };
    for t in &mut goals {
        t.pose = to_cal.compose(&t.pose);
    }
    let rows = compensate_xi(cal, cal_xi, nom, &nm.xi(), &goals, options);
    let (ct, nt) = (Pose::of_frame6(&cm.with_xi(cal_xi).tool), Pose::of_frame6(&nm.tool));
    let apart = (
        (ct.pos - nt.pos).norm(),
        crate::pose::rotation_angle(&(nt.rot.transpose() * ct.rot)),
    );
    let tool_apart = (apart.0 > TOOL_APART.0 || apart.1 > TOOL_APART.1).then_some(apart);
    let mut out = Compensation {
        rows,
        orientation,
        forecast: None,
        tool_apart,
        model: cm.clone(),
    };
    if let Some(f) = Forecast::of(cm) {
        out.set_forecast(f, cal, cal_xi);
    }
    Ok(out)
}

impl Compensation {
    /// How many rows have `status`.
    pub fn count(&self, status: Status) -> usize {
        self.rows.iter().filter(|c| c.status == status).count()
    }

    /// Gives the rows the forecast `f` (of the calibrated robot file) at
    /// their compensated readings: for kinematics whose own model is not the
    /// file's (a shipped robot's generated code run with a calibrated
    /// parameter vector `xi` has the nominal model, without the file's
    /// `uncertainty:`).
    pub fn set_forecast<R: Robot>(&mut self, f: Forecast, robot: &R, xi: &[f64]) {
        let qs: Vec<Vec<f64>> = self.rows.iter().map(|c| c.q.clone()).collect();
        self.forecast = Some((f.std(robot, xi, &qs), f));
    }

    /// How many rows lie beyond what the calibration measured (their
    /// predicted deviation past [`crate::calibrate::EXTRAPOLATION`] times
    /// its largest where it measured); 0 without a forecast.
    pub fn beyond_measured(&self) -> usize {
        self.forecast
            .as_ref()
            .map_or(0, |(std, f)| std.iter().filter(|&&s| f.beyond(s)).count())
    }

    /// What the forecast says of the rows, in a sentence (`None` without
    /// one): how many lie beyond what the calibration measured.
    pub fn forecast_text(&self) -> Option<String> {
        let (std, f) = self.forecast.as_ref()?;
        let largest = std.iter().copied().fold(0.0, f64::max);
        let k = self.beyond_measured();
        let there = crate::report::human::length(f.measured());
        Some(if k == 0 {
            format!(
                "every target lies within what the calibration measured: predicted position deviation at most {} (at most {there} where it measured)",
                crate::report::human::length(largest)
            )
        } else {
            format!(
                "{k} of {} targets lie beyond what the calibration measured (predicted position deviation over {} x the {there} it reached where it measured, up to {}): the `measured` column says which; measure near them and calibrate again",
                std.len(),
                crate::calibrate::EXTRAPOLATION,
                crate::report::human::length(largest)
            )
        })
    }

    /// A warning where the calibrated tool is not the nominal tool
    /// ([`TOOL_APART`]); `None` where they agree.
    pub fn tool_text(&self) -> Option<String> {
        let (d, a) = self.tool_apart?;
        Some(format!(
            "WARNING: the calibrated tool frame is {} and {} from the nominal one: the compensated readings bring the calibrated tool (what the calibration measured, e.g. a marker) to the nominal tool's poses; if the robot carries the nominal tool, write its frame into the calibrated file's `tool:` first",
            crate::report::human::length(d),
            crate::report::human::angle(a)
        ))
    }

    /// The largest position residual of the rows that are ok (m).
    pub fn worst_ok(&self) -> f64 {
        self.rows
            .iter()
            .filter(|c| c.status == Status::Ok)
            .map(|c| c.position_error)
            .fold(0.0f64, f64::max)
    }

    /// The CSV: readings in file units, the filtered target in the nominal
    /// frame, the residuals, a status per row; with a forecast, the
    /// predicted position deviation (length unit) and whether the row lies
    /// `inside` or `beyond` what the calibration measured.
    pub fn csv(&self) -> String {
        let cm = &self.model;
        let ls = cm.units.to_si(Unit::Length);
        let n = cm.n_readings();
        let mut s = String::new();
        let qs: Vec<String> = (1..=n).map(|k| format!("q{k}")).collect();
        let _ = write!(s, "row,status,{},x,y,z", qs.join(","));
        if self.orientation {
            s.push_str(",qw,qx,qy,qz");
        }
        s.push_str(",error_position,error_orientation,condition,iterations");
        s.push_str(if self.forecast.is_some() {
            ",predicted_std,measured\n"
        } else {
            "\n"
        });
        let au = cm.units.to_si(Unit::Angle);
        for (i, c) in self.rows.iter().enumerate() {
            let q = cm.readings_from_si(&c.q);
            let _ = write!(s, "{},{}", i + 1, c.status.as_str());
            for v in q {
                let _ = write!(s, ",{v:?}");
            }
            let p = c.filtered.pos / ls;
            let _ = write!(s, ",{:?},{:?},{:?}", p.x, p.y, p.z);
            if self.orientation {
                let [w, x, y, z] = c.filtered.quaternion();
                let _ = write!(s, ",{w:?},{x:?},{y:?},{z:?}");
            }
            let _ = write!(
                s,
                ",{:e},{:e},{:.1},{}",
                c.position_error / ls,
                c.orientation_error / au,
                c.condition,
                c.iterations
            );
            if let Some((std, f)) = &self.forecast {
                let at = if f.beyond(std[i]) { "beyond" } else { "inside" };
                let _ = write!(s, ",{:e},{at}", std[i] / ls);
            }
            s.push('\n');
        }
        s
    }
}
