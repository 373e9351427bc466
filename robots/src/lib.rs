//! The robots etalon ships, each compiled by `#[etalon::robot]` from its YAML
//! file in this folder (the file cites its source), listed once: the types,
//! [`ROBOTS`] (name and YAML of each) and [`Kinematics`], one robot type
//! over all of them and the interpreted chain.
//!
//! ```
//! use etalon::Robot;
//! use etalon_robots::{Kinematics, Puma560};
//! let pose = Puma560::prepare(&Puma560::NOMINAL).pose(&[0.0; 6]);
//! assert!((pose.pos.x - 0.4521).abs() < 1e-12);
//! // A model equal to a shipped robot runs on its generated code.
//! let k = Kinematics::load(Puma560.model().clone());
//! assert!(k.is_generated());
//! ```

use etalon::{Chain, ChainPrepared, Model, Pose, Robot};

/// Declares the shipped robots, [`ROBOTS`] and [`Kinematics`] from one list.
macro_rules! shipped {
    ($( $(#[$doc:meta])* $ty:ident $name:literal $file:tt; )*) => {
        $(
            $(#[$doc])*
            #[etalon::robot($file)]
            pub struct $ty;
        )*

        /// `(name, YAML text)` of every shipped robot, in the order of this crate.
        pub const ROBOTS: &[(&str, &str)] = &[$(($name, $ty::YAML)),*];

        /// The parsed model of a shipped robot, the one its generated type
        /// holds (parsed once per process, on first use: a command that
        /// names a shipped robot and runs its generated code parses its
        /// YAML once, not twice).
        pub fn shipped_model(name: &str) -> Option<&'static Model> {
            $(
                if name == $name {
                    return Some($ty.model());
                }
            )*
            None
        }

        /// A robot's kinematics: the generated code of a shipped robot, or the
        /// interpreted chain of any other model. Every method takes it like any
        /// [`Robot`].
        #[derive(Clone, Debug)]
        pub enum Kinematics {
            $(
                #[doc = concat!("The generated code of `", $name, "`.")]
                $ty($ty),
            )*
            /// A model that is not one of the shipped robots.
            Interpreted(Box<Chain>),
        }

        /// What [`Kinematics`] prepares.
        #[derive(Clone, Debug)]
        pub enum KinematicsPrepared {
            $(
                #[doc = concat!("Prepared for `", $name, "`.")]
                $ty(<$ty as Robot>::Prepared),
            )*
            /// Prepared for the interpreted chain.
            Interpreted(ChainPrepared),
        }

        impl Kinematics {
            /// The generated code where `model` is a shipped robot (same name,
            /// same table: only that robot's file is parsed), else the
            /// interpreted chain.
            pub fn load(model: Model) -> Kinematics {
                $(
                    if model.name == $name && $ty.model() == &model {
                        return Kinematics::$ty($ty);
                    }
                )*
                Kinematics::Interpreted(Box::new(Chain::new(model)))
            }

            /// The generated code with a parameter vector where `model` is a
            /// shipped robot with other values of its free parameters (a
            /// calibrated file: same name, same free parameters, the same
            /// fixed values, which the generated code folds); else the
            /// interpreted chain. The vector is `model.xi()` either way.
            pub fn load_calibrated(model: Model) -> (Kinematics, Vec<f64>) {
                let xi = model.xi();
                $(
                    if model.name == $name && $ty.model().free_names() == model.free_names() {
                        let shipped = $ty.model().with_xi(&xi);
                        if shipped.joints == model.joints
                            && shipped.base == model.base
                            && shipped.tool == model.tool
                            && shipped.coupling == model.coupling
                        {
                            return (Kinematics::$ty($ty), xi);
                        }
                    }
                )*
                (Kinematics::Interpreted(Box::new(Chain::new(model))), xi)
            }

            /// Whether this runs on generated code.
            pub fn is_generated(&self) -> bool {
                !matches!(self, Kinematics::Interpreted(_))
            }
        }

        impl Robot for Kinematics {
            type Prepared = KinematicsPrepared;

            fn model(&self) -> &Model {
                match self {
                    $(Kinematics::$ty(r) => r.model(),)*
                    Kinematics::Interpreted(c) => c.model(),
                }
            }

            fn prepare(&self, xi: &[f64]) -> KinematicsPrepared {
                match self {
                    $(Kinematics::$ty(r) => KinematicsPrepared::$ty(Robot::prepare(r, xi)),)*
                    Kinematics::Interpreted(c) => KinematicsPrepared::Interpreted(c.prepare(xi)),
                }
            }

            fn pose(&self, prep: &KinematicsPrepared, q: &[f64]) -> Pose {
                match (self, prep) {
                    $((Kinematics::$ty(r), KinematicsPrepared::$ty(p)) => Robot::pose(r, p, q),)*
                    (Kinematics::Interpreted(c), KinematicsPrepared::Interpreted(p)) => c.pose(p, q),
                    _ => panic!("prepared by another robot"),
                }
            }

            fn pose_param_jacobian(&self, prep: &KinematicsPrepared, q: &[f64], jac: &mut [[f64; 6]]) -> Pose {
                match (self, prep) {
                    $((Kinematics::$ty(r), KinematicsPrepared::$ty(p)) => r.pose_param_jacobian(p, q, jac),)*
                    (Kinematics::Interpreted(c), KinematicsPrepared::Interpreted(p)) => c.pose_param_jacobian(p, q, jac),
                    _ => panic!("prepared by another robot"),
                }
            }

            fn pose_joint_jacobian(&self, prep: &KinematicsPrepared, q: &[f64], jac: &mut [[f64; 6]]) -> Pose {
                match (self, prep) {
                    $((Kinematics::$ty(r), KinematicsPrepared::$ty(p)) => r.pose_joint_jacobian(p, q, jac),)*
                    (Kinematics::Interpreted(c), KinematicsPrepared::Interpreted(p)) => c.pose_joint_jacobian(p, q, jac),
                    _ => panic!("prepared by another robot"),
                }
            }

            fn n_params(&self) -> usize {
                match self {
                    $(Kinematics::$ty(_) => $ty::P,)*
                    Kinematics::Interpreted(c) => c.n_params(),
                }
            }

            fn n_readings(&self) -> usize {
                match self {
                    $(Kinematics::$ty(_) => $ty::N,)*
                    Kinematics::Interpreted(c) => c.n_readings(),
                }
            }
        }
    };
}

shipped! {
    /// Unimation PUMA 560 (Craig's table).
    Puma560 "puma560" "puma560.yaml";
    /// Staubli RX-90 (Khalil and Dombre's example).
    Rx90 "rx90" "rx90.yaml";
    /// Franka Emika Panda (Franka's published table).
    Panda "panda" "panda.yaml";
    /// KUKA LBR iiwa 7 R800.
    Iiwa7 "iiwa7" "iiwa7.yaml";
    /// ABB IRB 120.
    Irb120 "irb120" "irb120.yaml";
    /// Mecademic Meca500 (file in millimetres).
    Meca500 "meca500" "meca500.yaml";
    /// Universal Robots UR5e in modified DH form.
    Ur5e "ur5e" "ur5e.yaml";
    /// A SCARA arm with its prismatic joint (file in millimetres).
    Scara "scara" "scara.yaml";
    /// The Stanford arm, with its prismatic joint.
    Stanford "stanford" "stanford.yaml";
    /// The two-axis positioner of the bundled real data set.
    Positioner2Axis "positioner_2axis" "positioner_2axis.yaml";
}

/// Loads every model as [`Kinematics::load`] does: the generated code of a
/// shipped robot, the interpreted chain of any other model. What `etalon
/// calibrate` passes to [`etalon::workflow::calibrate`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Shipped;

impl etalon::workflow::Load for Shipped {
    type Robot = Kinematics;

    fn load(&self, model: Model) -> Kinematics {
        Kinematics::load(model)
    }

    fn is_generated(&self, robot: &Kinematics) -> bool {
        robot.is_generated()
    }
}

/// Whether a robot argument names a robot file rather than a shipped robot:
/// a path that exists, or one ending in `.yaml` or `.yml` (a misspelt file
/// is then reported as a file, not as an unknown robot).
pub fn names_a_file(arg: &str) -> bool {
    std::path::Path::new(arg).exists() || arg.ends_with(".yaml") || arg.ends_with(".yml")
}

/// The YAML of a shipped robot.
pub fn yaml(name: &str) -> Option<&'static str> {
    ROBOTS.iter().find(|(n, _)| *n == name).map(|(_, y)| *y)
}

/// The parsed model of a shipped robot (a copy of [`shipped_model`]).
pub fn model(name: &str) -> Option<Model> {
    shipped_model(name).cloned()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_robot_parses_under_its_name_and_loads_its_generated_code() {
        for (name, yaml) in ROBOTS {
            let m = model(name).unwrap();
            assert_eq!(m.name, *name);
            // The model the generated type builds is the parse of its file,
            // to the bit (PartialEq would let -0.0 pass for 0.0).
            let parsed = Model::from_yaml_str(yaml, name).unwrap();
            assert_eq!(m, parsed, "{name}");
            let bits = |m: &Model| -> Vec<u64> {
                let mut v: Vec<u64> = m
                    .params
                    .iter()
                    .flat_map(|p| [p.nominal.to_bits(), p.nominal_in_file.to_bits()])
                    .collect();
                v.extend(m.base.values.iter().chain(&m.tool.values).map(|x| x.to_bits()));
                for j in &m.joints {
                    v.extend([j.alpha, j.d, j.theta, j.r, j.gear, j.beta.unwrap_or(7.0)].map(f64::to_bits));
                    if let Some((lo, hi)) = j.limits {
                        v.extend([lo.to_bits(), hi.to_bits()]);
                    }
                }
                v
            };
            assert_eq!(bits(&m), bits(&parsed), "{name}");
            let k = Kinematics::load(m.clone());
            assert!(k.is_generated(), "{name}");
            assert_eq!(k.n_params(), m.n_free());
            let mut other = m.clone();
            other.name = format!("my_{name}");
            assert!(!Kinematics::load(other).is_generated());
        }
    }

    #[test]
    fn the_enum_computes_what_the_type_computes() {
        let k = Kinematics::load(Puma560.model().clone());
        let xi = Puma560::NOMINAL;
        let q = [0.1, -0.2, 0.3, 0.4, -0.5, 0.6];
        let a = k.pose(&k.prepare(&xi), &q);
        let b = Robot::pose(&Puma560, &Robot::prepare(&Puma560, &xi), &q);
        assert_eq!(a, b);
    }
}
