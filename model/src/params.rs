//! The parameter vector: which geometric quantities are identified, in what
//! order, under what names.
//!
//! Order (the documented contract): the base frame's six (`base.gamma,
//! base.b, base.alpha, base.d, base.theta, base.r`, or `base.x, base.y,
//! base.z, base.roll, base.pitch, base.yaw` in that form), then for each
//! frame j = 1..n `jK.beta` (where present), `jK.alpha, jK.d, jK.theta,
//! jK.r`, `jK.gear` (joints with a reading), then the tool frame's six in
//! its form. Parameters listed in `fixed` are left out of the vector and
//! folded as constants.

/// Which elementary motion a parameter drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ParamKind {
    /// Rotation about z before the common normal (base and tool only).
    Gamma,
    /// Translation along z before the common normal (base and tool only).
    B,
    /// Rotation about x.
    Alpha,
    /// Translation along x.
    D,
    /// Rotation about z (the joint offset of a revolute joint).
    Theta,
    /// Translation along z (the joint offset of a prismatic joint).
    R,
    /// Hayati's rotation about y, for nearly parallel consecutive axes.
    Beta,
    /// Transmission ratio from reading to joint variable.
    Gear,
    /// Translation along x (base and tool in the `x .. yaw` form).
    X,
    /// Translation along y (base and tool in the `x .. yaw` form).
    Y,
    /// Translation along z (base and tool in the `x .. yaw` form).
    Z,
    /// Rotation about x, applied last (URDF's roll).
    Roll,
    /// Rotation about y, between yaw and roll (URDF's pitch).
    Pitch,
    /// Rotation about z, applied first after the translation (URDF's yaw).
    Yaw,
}

impl ParamKind {
    /// The key used in YAML and in parameter names.
    pub fn key(self) -> &'static str {
        match self {
            ParamKind::Gamma => "gamma",
            ParamKind::B => "b",
            ParamKind::Alpha => "alpha",
            ParamKind::D => "d",
            ParamKind::Theta => "theta",
            ParamKind::R => "r",
            ParamKind::Beta => "beta",
            ParamKind::Gear => "gear",
            ParamKind::X => "x",
            ParamKind::Y => "y",
            ParamKind::Z => "z",
            ParamKind::Roll => "roll",
            ParamKind::Pitch => "pitch",
            ParamKind::Yaw => "yaw",
        }
    }

    /// The physical unit of the parameter.
    pub fn unit(self) -> Unit {
        match self {
            ParamKind::Gear => Unit::Ratio,
            k if k.is_rotation() => Unit::Angle,
            _ => Unit::Length,
        }
    }

    /// Whether the motion is a rotation (gamma, alpha, theta, beta, roll,
    /// pitch, yaw) rather than a translation (b, d, r, x, y, z). A gear ratio
    /// is neither; it answers false.
    pub fn is_rotation(self) -> bool {
        matches!(
            self,
            ParamKind::Gamma
                | ParamKind::Alpha
                | ParamKind::Theta
                | ParamKind::Beta
                | ParamKind::Roll
                | ParamKind::Pitch
                | ParamKind::Yaw
        )
    }

    /// The axis of the current frame the motion acts about or along: 0 (x)
    /// for alpha, d, x and roll, 1 (y) for beta, y and pitch, 2 (z) for
    /// gamma, b, theta, r, z and yaw.
    pub fn axis(self) -> usize {
        match self {
            ParamKind::Alpha | ParamKind::D | ParamKind::X | ParamKind::Roll => 0,
            ParamKind::Beta | ParamKind::Y | ParamKind::Pitch => 1,
            _ => 2,
        }
    }

    /// The six kinds of a base or tool frame, in order.
    pub const FRAME6: [ParamKind; 6] = [
        ParamKind::Gamma,
        ParamKind::B,
        ParamKind::Alpha,
        ParamKind::D,
        ParamKind::Theta,
        ParamKind::R,
    ];

    /// The six kinds of a base or tool frame in the `x .. yaw` form, in
    /// parameter order (the motions run x, y, z, yaw, pitch, roll).
    pub const XYZ_RPY: [ParamKind; 6] = [
        ParamKind::X,
        ParamKind::Y,
        ParamKind::Z,
        ParamKind::Roll,
        ParamKind::Pitch,
        ParamKind::Yaw,
    ];
}

/// Physical unit of a parameter value (SI inside a model).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Unit {
    /// Radians inside the model.
    Angle,
    /// Metres inside the model.
    Length,
    /// Dimensionless.
    Ratio,
}

/// Where a parameter lives in the chain.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ParamRef {
    /// A parameter of the base frame (world to frame 0).
    Base(ParamKind),
    /// A parameter of frame `j` (0-based index into the joint list).
    Joint(usize, ParamKind),
    /// A parameter of the tool frame (frame n to end effector).
    Tool(ParamKind),
}

impl ParamRef {
    /// The kind of elementary motion.
    pub fn kind(self) -> ParamKind {
        match self {
            ParamRef::Base(k) | ParamRef::Tool(k) | ParamRef::Joint(_, k) => k,
        }
    }

    /// The parameter's public name, e.g. `j3.alpha` or `tool.r`.
    pub fn name(self) -> String {
        match self {
            ParamRef::Base(k) => format!("base.{}", k.key()),
            ParamRef::Tool(k) => format!("tool.{}", k.key()),
            ParamRef::Joint(j, k) => format!("j{}.{}", j + 1, k.key()),
        }
    }
}

/// One parameter of the model.
#[derive(Clone, Debug, PartialEq)]
pub struct Param {
    /// Public name, e.g. `j2.d`.
    pub name: String,
    /// Where it acts.
    pub at: ParamRef,
    /// Nominal value in SI units (radians, metres, ratio).
    pub nominal: f64,
    /// The nominal value as written in the file (file units), so that an
    /// unchanged value is written back exactly.
    pub nominal_in_file: f64,
    /// Held at its nominal value (`fixed` in the YAML): not in the vector.
    pub fixed: bool,
}

impl Param {
    /// Unit of the value.
    pub fn unit(&self) -> Unit {
        self.at.kind().unit()
    }
}

/// Whether a `fixed:` (or `--only`) entry names `p`: its name, its kind
/// (`gear`, `beta`, `alpha`, `d`, `theta`, `r`), its frame (`base`, `tool`,
/// `jK`).
pub(crate) fn selects(entry: &str, p: &Param) -> bool {
    let e = entry.trim();
    if e == p.name {
        return true;
    }
    match (e, p.at) {
        ("base", ParamRef::Base(_)) | ("tool", ParamRef::Tool(_)) => true,
        (_, ParamRef::Joint(j, k)) => {
            e == k.key()
                && matches!(
                    k,
                    ParamKind::Gear
                        | ParamKind::Beta
                        | ParamKind::Alpha
                        | ParamKind::D
                        | ParamKind::Theta
                        | ParamKind::R
                )
                || e == format!("j{}", j + 1)
        }
        _ => false,
    }
}

/// The base or the tool frame: the two six-parameter frames around the
/// chain, where a function takes either.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FrameRef {
    /// World (measurement) frame to frame 0.
    Base,
    /// Frame n to the end effector.
    Tool,
}

impl FrameRef {
    /// Its parameter of `kind`.
    pub fn param(self, kind: ParamKind) -> ParamRef {
        match self {
            FrameRef::Base => ParamRef::Base(kind),
            FrameRef::Tool => ParamRef::Tool(kind),
        }
    }

    /// Its key in a robot file.
    pub fn key(self) -> &'static str {
        match self {
            FrameRef::Base => "base",
            FrameRef::Tool => "tool",
        }
    }
}
