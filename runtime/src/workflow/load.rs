//! How a model becomes kinematics. A calibration estimates models that
//! differ from the robot file (a frame in another form, parameters held):
//! the generated code of a compiled robot serves where the model is its
//! own, the interpreted chain of the same table elsewhere.

use crate::chain::{Chain, ChainPrepared};
use crate::model::Model;
use crate::pose::Pose;
use crate::robot::Robot;

/// Turns a model into kinematics the methods evaluate.
pub trait Load {
    /// The kinematics it gives.
    type Robot: Robot;

    /// The kinematics of `model`.
    fn load(&self, model: Model) -> Self::Robot;

    /// Whether `robot` runs on generated code (the report says so).
    fn is_generated(&self, robot: &Self::Robot) -> bool;
}

/// Every model on the interpreted chain.
#[derive(Clone, Copy, Debug, Default)]
pub struct Interpreted;

impl Load for Interpreted {
    type Robot = Chain;

    fn load(&self, model: Model) -> Chain {
        Chain::new(model)
    }

    fn is_generated(&self, _: &Chain) -> bool {
        false
    }
}

/// A type compiled by `#[etalon::robot]` where the model is its own (the
/// same table), the interpreted chain elsewhere. Loads itself: a
/// `Compiled::Generated(MyRobot)` is the [`Load`] to pass.
#[derive(Clone, Debug)]
pub enum Compiled<T> {
    /// The generated code.
    Generated(T),
    /// A model the generated code does not compute.
    Interpreted(Box<Chain>),
}

/// What [`Compiled`] prepares.
#[derive(Clone, Debug)]
pub enum CompiledPrepared<P> {
    /// Prepared by the generated code.
    Generated(P),
    /// Prepared by the chain.
    Interpreted(ChainPrepared),
}

impl<T: Robot + Clone> Load for Compiled<T> {
    type Robot = Compiled<T>;

    fn load(&self, model: Model) -> Compiled<T> {
        match self {
            Compiled::Generated(t) if t.model() == &model => Compiled::Generated(t.clone()),
            _ => Compiled::Interpreted(Box::new(Chain::new(model))),
        }
    }

    fn is_generated(&self, robot: &Compiled<T>) -> bool {
        matches!(robot, Compiled::Generated(_))
    }
}

impl<T: Robot> Robot for Compiled<T> {
    type Prepared = CompiledPrepared<T::Prepared>;

    fn model(&self) -> &Model {
        match self {
            Compiled::Generated(t) => t.model(),
            Compiled::Interpreted(c) => c.model(),
        }
    }

    fn prepare(&self, xi: &[f64]) -> Self::Prepared {
        match self {
            Compiled::Generated(t) => CompiledPrepared::Generated(t.prepare(xi)),
            Compiled::Interpreted(c) => CompiledPrepared::Interpreted(c.prepare(xi)),
        }
    }

    fn pose(&self, prep: &Self::Prepared, q: &[f64]) -> Pose {
        match (self, prep) {
            (Compiled::Generated(t), CompiledPrepared::Generated(p)) => t.pose(p, q),
            (Compiled::Interpreted(c), CompiledPrepared::Interpreted(p)) => c.pose(p, q),
            _ => panic!("prepared by another robot"),
        }
    }

    fn pose_param_jacobian(&self, prep: &Self::Prepared, q: &[f64], jac: &mut [[f64; 6]]) -> Pose {
        match (self, prep) {
            (Compiled::Generated(t), CompiledPrepared::Generated(p)) => t.pose_param_jacobian(p, q, jac),
            (Compiled::Interpreted(c), CompiledPrepared::Interpreted(p)) => c.pose_param_jacobian(p, q, jac),
            _ => panic!("prepared by another robot"),
        }
    }

    fn pose_joint_jacobian(&self, prep: &Self::Prepared, q: &[f64], jac: &mut [[f64; 6]]) -> Pose {
        match (self, prep) {
            (Compiled::Generated(t), CompiledPrepared::Generated(p)) => t.pose_joint_jacobian(p, q, jac),
            (Compiled::Interpreted(c), CompiledPrepared::Interpreted(p)) => c.pose_joint_jacobian(p, q, jac),
            _ => panic!("prepared by another robot"),
        }
    }

    fn n_params(&self) -> usize {
        match self {
            Compiled::Generated(t) => t.n_params(),
            Compiled::Interpreted(c) => c.n_params(),
        }
    }

    fn n_readings(&self) -> usize {
        match self {
            Compiled::Generated(t) => t.n_readings(),
            Compiled::Interpreted(c) => c.n_readings(),
        }
    }
}
