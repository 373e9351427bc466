//! The integration tests, one module per subject, in one test binary: the
//! generic numerical code they share is compiled and linked once, not once
//! per file (`cargo test -p etalon-tests -- vision::` runs one module).

mod batched;
mod board;
mod calibration;
mod compensate;
mod consistency;
mod constrained;
mod file_props;
mod forecast;
mod fuzz_corpus;
mod ik;
mod planning;
mod positioner;
mod real_data;
mod reference_fk;
mod selection;
mod transform_props;
mod urdf;
mod user_crate;
mod verdicts;
mod vision;
mod weights;
