//! The command-line tool end to end: outputs, exit statuses, messages,
//! one module per command (`common` has what they share).

mod common;

mod calibrate;
mod compensate;
mod demo;
mod fk;
mod grouped;
mod identify;
mod inputs;
mod plan;
mod simulate;
mod urdf;
mod vision;
mod workflow;
