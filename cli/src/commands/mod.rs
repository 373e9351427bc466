//! One module per command, each with its arguments and its `run`.

pub(crate) mod calibrate;
pub(crate) mod compensate;
pub(crate) mod demo;
pub(crate) mod fk;
pub(crate) mod identify;
pub(crate) mod plan;
pub(crate) mod simulate;
pub(crate) mod urdf;
