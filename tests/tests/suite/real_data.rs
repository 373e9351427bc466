//! The real-data benchmark's defaults, held where they are
//! (`etalon_tests::real`; `cargo run --release -p etalon-tests --example
//! real_data` prints every variant beside the peer). A change that makes a
//! default predict real measurements worse fails here; one that makes it
//! better moves the bound down with it.

use etalon_tests::real::{self, Variant};

/// Today's figure, as an upper bound with 0.5 % of room for a change of
/// the arithmetic's rounding.
fn at_most(what: &str, got: f64, bound: f64) {
    assert!(
        got <= bound * 1.005,
        "{what}: {:.4} mm, held at {:.4} mm",
        got * 1e3,
        bound * 1e3
    );
}

#[test]
fn tiago_next_day_position() {
    let f = real::tiago_next_day(Variant::Default, false).unwrap();
    assert_eq!(f.per_posture.len(), 62);
    at_most("TIAGo next day, all 62 postures", f.held, 4.370e-3);
    let inside: Vec<f64> = f
        .per_posture
        .iter()
        .enumerate()
        .filter(|(i, _)| ![0, 4].contains(i))
        .map(|(_, e)| *e)
        .collect();
    let rms = (inside.iter().map(|e| e * e).sum::<f64>() / 60.0).sqrt();
    at_most("TIAGo next day, the 60 inside the fitted span", rms, 2.452e-3);
    // The fit itself is not where the error is.
    at_most("TIAGo fit", f.fit_rms, 1.301e-3);
}

#[test]
fn tiago_next_day_six_d() {
    let f = real::tiago_next_day(Variant::Default, true).unwrap();
    at_most("TIAGo next day, 6D position", f.held, 3.091e-3);
    at_most("TIAGo next day, 6D orientation", f.held_rot.unwrap(), 23.193e-3);
}

#[test]
fn talos_five_folds() {
    let f = real::talos_folds(Variant::Default).unwrap();
    at_most("TALOS 5-fold position", f.held, 1.373e-3);
    at_most("TALOS 5-fold orientation", f.held_rot.unwrap(), 11.398e-3);
}

#[test]
fn positioner_five_folds() {
    let f = real::positioner(Variant::Default).unwrap();
    at_most("positioner 5-fold mean position", f.held, 0.361e-3);
    at_most("positioner 5-fold mean orientation", f.held_rot.unwrap(), 0.758e-3);
}
