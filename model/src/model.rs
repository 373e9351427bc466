//! The validated model: a Khalil-Kleinfinger chain with base and tool frames,
//! offsets, gear ratios, coupling and the parameter layout.

use crate::params::{FrameRef, Param, ParamKind, ParamRef, Unit};
pub use crate::units::{AngleUnit, LengthUnit, Units};

/// Joint type (Khalil-Kleinfinger / SYMORO convention).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sigma {
    /// sigma = 0: the reading drives theta.
    Revolute,
    /// sigma = 1: the reading drives r.
    Prismatic,
    /// sigma = 2: a fixed frame, no reading.
    Fixed,
}

impl Sigma {
    /// The numeric sigma of the table.
    pub fn number(self) -> u8 {
        match self {
            Sigma::Revolute => 0,
            Sigma::Prismatic => 1,
            Sigma::Fixed => 2,
        }
    }

    /// The parameter whose value is the joint offset (the variable column).
    pub fn variable(self) -> Option<ParamKind> {
        match self {
            Sigma::Revolute => Some(ParamKind::Theta),
            Sigma::Prismatic => Some(ParamKind::R),
            Sigma::Fixed => None,
        }
    }

    /// Unit of the joint's reading.
    pub fn reading_unit(self) -> Unit {
        match self {
            Sigma::Prismatic => Unit::Length,
            _ => Unit::Angle,
        }
    }
}

/// How a base or tool frame is written: Khalil's six-tuple, or a
/// translation and URDF's roll-pitch-yaw.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum FrameForm {
    /// Rz(gamma) Tz(b) Rx(alpha) Tx(d) Rz(theta) Tz(r): singular where the
    /// frame's z is parallel to its parent's (alpha = 0 or pi), which is
    /// where gamma and theta, b and r become one motion.
    Khalil,
    /// Trans(x, y, z) Rz(yaw) Ry(pitch) Rx(roll), as URDF writes an origin:
    /// singular only where the frame's x is along its parent's z (pitch =
    /// +-pi/2), small and exact where the z axes are nearly parallel. The
    /// form of a frame the file leaves out (the identity).
    #[default]
    XyzRpy,
}

impl FrameForm {
    /// The six parameter kinds, in parameter (and file) order.
    pub fn kinds(self) -> [ParamKind; 6] {
        match self {
            FrameForm::Khalil => ParamKind::FRAME6,
            FrameForm::XyzRpy => ParamKind::XYZ_RPY,
        }
    }

    /// The six kinds in the order of their motions along the chain.
    pub fn motion_kinds(self) -> [ParamKind; 6] {
        match self {
            FrameForm::Khalil => ParamKind::FRAME6,
            FrameForm::XyzRpy => [
                ParamKind::X,
                ParamKind::Y,
                ParamKind::Z,
                ParamKind::Yaw,
                ParamKind::Pitch,
                ParamKind::Roll,
            ],
        }
    }
}

/// A base or tool frame in one of the two forms, SI.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Frame6 {
    /// The form the values are in.
    pub form: FrameForm,
    /// The six values, in the order of [`FrameForm::kinds`].
    pub values: [f64; 6],
}

impl Frame6 {
    /// A frame in Khalil's form.
    pub fn khalil(gamma: f64, b: f64, alpha: f64, d: f64, theta: f64, r: f64) -> Frame6 {
        Frame6 {
            form: FrameForm::Khalil,
            values: [gamma, b, alpha, d, theta, r],
        }
    }

    /// A frame in the `x .. yaw` form.
    pub fn xyz_rpy(xyz: [f64; 3], rpy: [f64; 3]) -> Frame6 {
        Frame6 {
            form: FrameForm::XyzRpy,
            values: [xyz[0], xyz[1], xyz[2], rpy[0], rpy[1], rpy[2]],
        }
    }

    /// Value of one of the six parameters (0 for a kind the form does not have).
    pub fn get(&self, k: ParamKind) -> f64 {
        self.form
            .kinds()
            .iter()
            .position(|&x| x == k)
            .map_or(0.0, |i| self.values[i])
    }

    pub(crate) fn set(&mut self, k: ParamKind, v: f64) {
        let i = self.form.kinds().iter().position(|&x| x == k);
        let i = i.unwrap_or_else(|| panic!("a frame in the {:?} form has no `{}`", self.form, k.key()));
        self.values[i] = v;
    }
}

/// One frame of the chain: Ry(beta) Rx(alpha) Tx(d) Rz(theta) Tz(r), SI.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Joint type.
    pub sigma: Sigma,
    /// Hayati's beta, where present.
    pub beta: Option<f64>,
    /// Rotation about x_(j-1).
    pub alpha: f64,
    /// Translation along x_(j-1).
    pub d: f64,
    /// Rotation about z_j (offset of a revolute joint).
    pub theta: f64,
    /// Translation along z_j (offset of a prismatic joint).
    pub r: f64,
    /// Gear ratio: joint variable = coupling * (gear * reading) + offset.
    pub gear: f64,
    /// Reading limits (SI), where given.
    pub limits: Option<(f64, f64)>,
    /// Index of this joint's reading, `None` for a fixed frame.
    pub reading: Option<usize>,
    /// Optional label.
    pub name: Option<String>,
}

impl Joint {
    /// Value of one parameter.
    pub fn get(&self, k: ParamKind) -> f64 {
        match k {
            ParamKind::Alpha => self.alpha,
            ParamKind::D => self.d,
            ParamKind::Theta => self.theta,
            ParamKind::R => self.r,
            ParamKind::Beta => self.beta.unwrap_or(0.0),
            ParamKind::Gear => self.gear,
            _ => 0.0,
        }
    }

    pub(crate) fn set(&mut self, k: ParamKind, v: f64) {
        match k {
            ParamKind::Alpha => self.alpha = v,
            ParamKind::D => self.d = v,
            ParamKind::Theta => self.theta = v,
            ParamKind::R => self.r = v,
            ParamKind::Beta => self.beta = Some(v),
            ParamKind::Gear => self.gear = v,
            _ => {}
        }
    }
}

/// One elementary motion of the chain (see [`Model::motions`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Motion {
    /// The parameter whose value the motion applies.
    pub at: ParamRef,
    /// The reading whose effective value adds to it (the joint variable).
    pub reading: Option<usize>,
}

/// A validated robot.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// Robot name.
    pub name: String,
    /// Free text, written back as is.
    pub description: Option<String>,
    /// Units of the file (the model itself is SI).
    pub units: Units,
    /// World (measurement) frame to frame 0.
    pub base: Frame6,
    /// Frame n to the end effector.
    pub tool: Frame6,
    /// The frames 1..n.
    pub joints: Vec<Joint>,
    /// Coupling matrix over the readings, where not the identity.
    pub coupling: Option<Vec<Vec<f64>>>,
    /// Every parameter in layout order, fixed or free.
    pub params: Vec<Param>,
    /// The URDF chain the table was imported from, where it was (`urdf:`).
    pub urdf: Option<UrdfChain>,
    /// A calibrated robot's own uncertainty (`uncertainty:`), where its
    /// calibration wrote it.
    pub uncertainty: Option<crate::uncertainty::Uncertainty>,
}

/// Where an imported table came from: the URDF's file name and the chain's
/// first and last links, so that an export finds the same chain.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UrdfChain {
    /// The URDF's file name (as imported; informative).
    pub file: String,
    /// First link of the chain.
    pub base: String,
    /// Last link of the chain.
    pub tip: String,
}

impl Model {
    /// Number of joint readings (joints that are not fixed frames).
    pub fn n_readings(&self) -> usize {
        self.joints.iter().filter(|j| j.reading.is_some()).count()
    }

    /// Holds every free parameter that none of `selectors` names (each a
    /// name such as `j2.alpha` or a kind as in the file's `fixed:` list:
    /// `base`, `tool`, `gear`, `jK`, ...): a calibrated robot re-registered
    /// to a new base or tool keeps its joints. An error names a selector
    /// that matches no free parameter.
    pub fn hold_all_but(&mut self, selectors: &[&str]) -> Result<(), String> {
        for s in selectors {
            if !self.params.iter().any(|p| !p.fixed && crate::params::selects(s, p)) {
                return Err(format!(
                    "`{s}` names no free parameter of robot {}; use a name such as `j2.alpha` or a kind: base, tool, gear, beta, alpha, d, theta, r, jK",
                    self.name
                ));
            }
        }
        for p in &mut self.params {
            if !selectors.iter().any(|s| crate::params::selects(s, p)) {
                p.fixed = true;
            }
        }
        Ok(())
    }

    /// The free parameters, in vector order.
    pub fn free_params(&self) -> impl Iterator<Item = &Param> {
        self.params.iter().filter(|p| !p.fixed)
    }

    /// Number of free parameters (the length of xi).
    pub fn n_free(&self) -> usize {
        self.free_params().count()
    }

    /// Names of the free parameters.
    pub fn free_names(&self) -> Vec<String> {
        self.free_params().map(|p| p.name.clone()).collect()
    }

    /// Current values of the free parameters (SI): the nominal vector.
    pub fn xi(&self) -> Vec<f64> {
        self.free_params().map(|p| self.value(p.at)).collect()
    }

    /// Current value of any parameter (SI).
    pub fn value(&self, at: ParamRef) -> f64 {
        match at {
            ParamRef::Base(k) => self.base.get(k),
            ParamRef::Tool(k) => self.tool.get(k),
            ParamRef::Joint(j, k) => self.joints[j].get(k),
        }
    }

    /// Sets any parameter (SI).
    pub fn set_value(&mut self, at: ParamRef, v: f64) {
        match at {
            ParamRef::Base(k) => self.base.set(k, v),
            ParamRef::Tool(k) => self.tool.set(k, v),
            ParamRef::Joint(j, k) => self.joints[j].set(k, v),
        }
    }

    /// The base frame or the tool frame.
    pub fn frame(&self, frame: FrameRef) -> &Frame6 {
        match frame {
            FrameRef::Base => &self.base,
            FrameRef::Tool => &self.tool,
        }
    }

    /// Sets the six parameters of the base or the tool frame, SI, in the
    /// order of the frame's form ([`FrameForm::kinds`]).
    pub fn set_frame(&mut self, frame: FrameRef, values: [f64; 6]) {
        let kinds = self.frame(frame).form.kinds();
        for (k, v) in kinds.iter().zip(values) {
            self.set_value(frame.param(*k), v);
        }
    }

    /// The same robot with the base or the tool frame (`frame`) written in
    /// `form` with `values` (SI, that form's order): the parameters of the
    /// frame are renamed, keep their place in the layout and their fixed
    /// flags, and take `values` as their nominal values too.
    pub fn with_frame_form(&self, frame: FrameRef, form: FrameForm, values: [f64; 6]) -> Model {
        let mut m = self.clone();
        let f = Frame6 { form, values };
        let old = self.frame(frame).form.kinds();
        match frame {
            FrameRef::Base => m.base = f,
            FrameRef::Tool => m.tool = f,
        }
        for p in &mut m.params {
            let Some(i) = old.iter().position(|&k| p.at == frame.param(k)) else {
                continue;
            };
            let k = form.kinds()[i];
            p.at = frame.param(k);
            p.name = p.at.name();
            p.nominal = values[i];
            p.nominal_in_file = self.units.value_from_si(k.unit(), values[i]);
        }
        m
    }

    /// A copy whose free parameters take the values `xi` (SI, vector order).
    /// The structure (which parameters exist, which are fixed) is unchanged.
    pub fn with_xi(&self, xi: &[f64]) -> Model {
        assert_eq!(xi.len(), self.n_free(), "xi has the wrong length");
        let mut m = self.clone();
        let refs: Vec<ParamRef> = self.free_params().map(|p| p.at).collect();
        for (at, &v) in refs.into_iter().zip(xi) {
            m.set_value(at, v);
        }
        m
    }

    /// Index of a free parameter in xi.
    pub fn free_index(&self, name: &str) -> Option<usize> {
        self.free_params().position(|p| p.name == name)
    }

    /// The coupling matrix, the identity where the file gives none.
    pub fn coupling_matrix(&self) -> Vec<Vec<f64>> {
        let n = self.n_readings();
        self.coupling.clone().unwrap_or_else(|| {
            (0..n)
                .map(|i| (0..n).map(|j| if i == j { 1.0 } else { 0.0 }).collect())
                .collect()
        })
    }

    /// The elementary motions from the world frame to the end effector, in
    /// chain order: the base six-tuple, for each frame `beta` (where present),
    /// `alpha, d, theta, r`, then the tool six-tuple. The code generator and
    /// the interpreted chain both walk this list.
    pub fn motions(&self) -> Vec<Motion> {
        let mut out = Vec::with_capacity(12 + 5 * self.joints.len());
        let fixed = |at| Motion { at, reading: None };
        out.extend(self.base.form.motion_kinds().iter().map(|&k| fixed(ParamRef::Base(k))));
        for (j, jt) in self.joints.iter().enumerate() {
            if jt.beta.is_some() {
                out.push(fixed(ParamRef::Joint(j, ParamKind::Beta)));
            }
            for k in [ParamKind::Alpha, ParamKind::D, ParamKind::Theta, ParamKind::R] {
                out.push(Motion {
                    at: ParamRef::Joint(j, k),
                    reading: jt.reading.filter(|_| jt.sigma.variable() == Some(k)),
                });
            }
        }
        out.extend(self.tool.form.motion_kinds().iter().map(|&k| fixed(ParamRef::Tool(k))));
        out
    }

    /// Indices of the joints that carry a reading, in reading order.
    pub fn moving_joints(&self) -> Vec<usize> {
        (0..self.joints.len())
            .filter(|&j| self.joints[j].reading.is_some())
            .collect()
    }

    /// Converts readings from file units to SI.
    pub fn readings_to_si(&self, q: &[f64]) -> Vec<f64> {
        self.reading_scales().iter().zip(q).map(|(s, v)| v * s).collect()
    }

    /// SI per file unit of each reading (radians per angle unit for a
    /// revolute joint, metres per length unit for a prismatic one): the
    /// factor [`Model::readings_to_si`] multiplies each reading by.
    pub fn reading_scales(&self) -> Vec<f64> {
        self.moving_joints()
            .iter()
            .map(|&j| self.units.to_si(self.joints[j].sigma.reading_unit()))
            .collect()
    }

    /// Converts readings from SI to file units.
    pub fn readings_from_si(&self, q: &[f64]) -> Vec<f64> {
        self.moving_joints()
            .iter()
            .zip(q)
            .map(|(&j, &v)| self.units.value_from_si(self.joints[j].sigma.reading_unit(), v))
            .collect()
    }

    /// Reading limits (SI) of each reading; joints without limits get a
    /// full turn for revolute and +-1 m for prismatic joints.
    pub fn reading_limits(&self) -> Vec<(f64, f64)> {
        self.moving_joints()
            .iter()
            .map(|&j| {
                let jt = &self.joints[j];
                jt.limits.unwrap_or(match jt.sigma {
                    Sigma::Prismatic => (-1.0, 1.0),
                    _ => (-std::f64::consts::PI, std::f64::consts::PI),
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::error::ModelError;

    const PLANAR: &str = "name: p\nunits: { length: mm, angle: deg }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\n  - { sigma: 0, alpha: 0, d: 500, theta: 10, r: 0, gear: 2 }\n  - { sigma: 1, alpha: 90, d: 0, theta: 0, r: 5, limits: [0, 100] }\ntool: { r: 100 }\n";

    fn err(src: &str) -> ModelError {
        Model::from_yaml_str(src, "f.yaml").unwrap_err()
    }

    #[test]
    fn converts_units_and_lays_out_parameters() {
        let m = Model::from_yaml_str(PLANAR, "p.yaml").unwrap();
        assert_eq!(m.joints[1].d, 0.5);
        assert!((m.joints[1].theta - 10f64.to_radians()).abs() < 1e-17);
        assert_eq!(m.joints[2].limits, Some((0.0, 0.1)));
        assert_eq!(m.joints[1].beta, Some(0.0));
        assert_eq!(m.joints[2].beta, None);
        let names = m.free_names();
        assert_eq!(
            &names[..7],
            [
                "base.x",
                "base.y",
                "base.z",
                "base.roll",
                "base.pitch",
                "base.yaw",
                "j1.alpha"
            ]
        );
        assert!(names.contains(&"j2.beta".to_string()));
        assert_eq!(names.len(), 6 + 5 + 6 + 5 + 6);
        assert_eq!(m.tool.get(ParamKind::R), 0.1);
    }

    #[test]
    fn fixed_names_and_kinds() {
        let src = format!("{PLANAR}fixed: [gear, base, j1.alpha, beta]\n");
        let m = Model::from_yaml_str(&src, "p.yaml").unwrap();
        let names = m.free_names();
        assert!(
            !names
                .iter()
                .any(|n| n.starts_with("base.") || n.ends_with(".gear") || n.ends_with(".beta"))
        );
        assert!(!names.contains(&"j1.alpha".to_string()));
        assert!(names.contains(&"j2.alpha".to_string()));
    }

    #[test]
    fn errors_name_key_and_position() {
        let e = err("name: x\njoints:\n  - { sigma: 3, alpha: 0, d: 0, theta: 0, r: 0 }\n");
        assert_eq!(e.key, "joints[0].sigma");
        assert_eq!(e.line, Some(3));
        assert!(e.message.contains("sigma must be 0"), "{e}");

        let e = err("name: x\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, lenght: 1 }\n");
        assert!(e.message.contains("unknown field `lenght`"), "{e}");
        assert_eq!(e.line, Some(3));

        let e = err("name: x\njoints: []\n");
        assert_eq!((e.key.as_str(), e.line), ("joints", Some(2)));

        let e = err("name: x\njoints:\n  - { sigma: 0, alpha: .nan, d: 0, theta: 0, r: 0 }\n");
        assert!(e.message.contains("finite"), "{e}");

        let e = err("name: x\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, gear: 0 }\n");
        assert!(e.message.contains("gear ratio of zero"), "{e}");

        let e = err("name: x\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, limits: [2, 1] }\n");
        assert!(e.message.contains("min 2 > max 1"), "{e}");

        let e = err("name: x\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\ncoupling: [[1, 0]]\n");
        assert_eq!((e.key.as_str(), e.line), ("coupling", Some(4)));

        let e = err(
            "name: x\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\ncoupling: [[1, 2], [2, 4]]\n",
        );
        assert!(e.message.contains("singular"), "{e}");

        let e = err("name: x\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\nfixed: [j1.alpha, j9.d]\n");
        assert_eq!((e.key.as_str(), e.line, e.column), ("fixed[1]", Some(4), Some(19)));

        let e = err("name: x\njoints:\n  - { sigma: 0, alpha: zero, d: 0, theta: 0, r: 0 }\n");
        assert_eq!(e.key, "joints[0].alpha");
        assert!(e.message.contains("invalid type"), "{e}");

        let e = err("name: x\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0\n");
        assert!(e.line.is_some(), "{e}");
    }

    #[test]
    fn validation_reports_every_mistake_in_file_order() {
        let e = err(
            "name: x\njoints:\n  - { sigma: 2, alpha: 0, d: 0, theta: 0, r: 0, gear: 2 }\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\ncoupling: [[1, 0]]\nfixed: [j7.d]\n",
        );
        let found: Vec<(&str, Option<usize>)> = e.all().map(|m| (m.key.as_str(), m.line)).collect();
        assert_eq!(
            found,
            [
                ("joints[0].gear", Some(3)),
                ("coupling", Some(5)),
                ("fixed[0]", Some(6))
            ],
            "{e}"
        );
        assert_eq!(e.to_string().lines().count(), 3, "{e}");
    }

    #[test]
    fn hold_all_but_keeps_only_the_selected_free() {
        let mut m = Model::from_yaml_str(PLANAR, "p.yaml").unwrap();
        m.hold_all_but(&["base", "tool"]).unwrap();
        assert!(
            m.free_params()
                .all(|p| p.name.starts_with("base.") || p.name.starts_with("tool."))
        );
        assert_eq!(m.free_params().count(), 12);
        let mut m = Model::from_yaml_str(PLANAR, "p.yaml").unwrap();
        assert!(m.hold_all_but(&["tol"]).unwrap_err().contains("`tol`"));
    }

    #[test]
    fn a_kind_that_matches_nothing_holds_nothing() {
        let src = "name: x\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\n  - { sigma: 0, alpha: 90, d: 0, theta: 0, r: 0 }\nfixed: [beta, gear]\n";
        let m = Model::from_yaml_str(src, "x.yaml").unwrap();
        assert!(m.params.iter().filter(|p| p.fixed).all(|p| p.name.ends_with(".gear")));
        assert_eq!(m.params.iter().filter(|p| p.fixed).count(), 2);
        let e = err("name: x\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\nfixed: [bta]\n");
        assert_eq!(e.key, "fixed[0]");
    }

    #[test]
    fn base_and_tool_take_either_form_but_not_both() {
        let src = "name: f\nunits: { length: mm, angle: deg }\nbase: { x: 10, yaw: 90 }\ntool: { alpha: 90, r: 50 }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\n";
        let m = Model::from_yaml_str(src, "f.yaml").unwrap();
        assert_eq!(m.base.form, FrameForm::XyzRpy);
        assert_eq!(m.tool.form, FrameForm::Khalil);
        assert_eq!(m.base.values, [0.01, 0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        assert_eq!(
            m.free_names()[..6],
            ["base.x", "base.y", "base.z", "base.roll", "base.pitch", "base.yaw"]
        );
        assert_eq!(m.free_names()[m.n_free() - 6..][0], "tool.gamma");
        // Motions: x, y, z, then yaw, pitch, roll.
        let kinds: Vec<ParamKind> = m.motions()[..6].iter().map(|mo| mo.at.kind()).collect();
        use ParamKind::*;
        assert_eq!(kinds, [X, Y, Z, Yaw, Pitch, Roll]);
        // Written back in the same form and units.
        let again = Model::from_yaml_str(&m.to_yaml(&[]), "again.yaml").unwrap();
        assert_eq!(again, m);
        let text = m.to_yaml(&[]);
        assert!(
            text.contains("base: { x: 10.0, y: 0.0, z: 0.0, roll: 0.0, pitch: 0.0, yaw: 90.0 }"),
            "{text}"
        );
        let e =
            err("name: f\nbase: { x: 0.1, alpha: 0.2 }\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\n");
        assert_eq!(e.key, "base.x");
        assert_eq!(e.line, Some(2));
        assert!(e.message.contains("mixes Khalil's keys (alpha)"), "{}", e.message);
    }

    #[test]
    fn with_xi_round_trips() {
        let m = Model::from_yaml_str(PLANAR, "p.yaml").unwrap();
        let mut xi = m.xi();
        xi[0] = 0.25;
        let m2 = m.with_xi(&xi);
        assert_eq!(m2.base.get(ParamKind::X), 0.25);
        assert_eq!(m2.xi(), xi);
    }
}
