//! Forward kinematics against values computed by an independent library:
//! roboticstoolbox-python 1.5.0 (P. Corke, `DHRobot` of `RevoluteMDH`
//! links), 25 random configurations each of the Franka Panda (Franka's
//! published table, flange r = 0.107 m) and the PUMA 560 (Craig's table).
//! See `fixtures/fk_reference.README.md`.

use etalon::Robot;
use etalon_robots::{Panda, Puma560};

fn fixture() -> serde_json::Value {
    serde_json::from_str(include_str!("../../fixtures/fk_reference.json")).expect("fixture is JSON")
}

fn check<R: Robot>(robot: &R, key: &str) {
    let data = fixture();
    let entry = &data["robots"][key];
    // The shipped YAML table is the fixture's table.
    let table = entry["table_deg_m"].as_array().expect("table");
    let model = robot.model();
    assert_eq!(table.len(), model.joints.len());
    for (row, j) in table.iter().zip(&model.joints) {
        let f = |k: &str| row[k].as_f64().expect("number");
        assert!((f("alpha").to_radians() - j.alpha).abs() < 1e-15);
        assert!((f("d") - j.d).abs() < 1e-15 && (f("r") - j.r).abs() < 1e-15);
    }
    assert!((entry["tool_r_m"].as_f64().unwrap() - etalon::Pose::of_frame6(&model.tool).pos.z).abs() < 1e-15);
    let prep = robot.prepare(&model.xi());
    let samples = entry["samples"].as_array().expect("samples");
    assert_eq!(samples.len(), 25);
    for (i, s) in samples.iter().enumerate() {
        let q: Vec<f64> = s["q_rad"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let t = robot.pose(&prep, &q).to_matrix4();
        for r in 0..4 {
            for c in 0..4 {
                let want = s["T"][r][c].as_f64().unwrap();
                assert!(
                    (t[(r, c)] - want).abs() < 1e-12,
                    "{key} sample {i} T[{r}][{c}] = {} want {want}",
                    t[(r, c)]
                );
            }
        }
    }
}

#[test]
fn panda_matches_robotics_toolbox() {
    check(&Panda, "panda");
}

#[test]
fn puma560_matches_robotics_toolbox() {
    check(&Puma560, "puma560");
}
