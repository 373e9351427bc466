//! `etalon fk`: poses and Jacobians in file units.

use crate::common::{etalon, text, tmp};

#[test]
fn fk_prints_the_pose_as_json_in_file_units() {
    let d = tmp("fk");
    let o = etalon(
        &["fk", "--robot", "puma560", "--q", "0,0,0,0,0,0", "--json", "--jacobian"],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!((v["T"][0][3].as_f64().unwrap() - 0.4521).abs() < 1e-12);
    assert!((v["T"][2][3].as_f64().unwrap() + 0.4318).abs() < 1e-12);
    assert_eq!(v["jacobian"].as_array().unwrap().len(), 6);
    // A millimetre robot answers in millimetres; one line per configuration.
    std::fs::write(d.join("q.csv"), "q1,q2,q3,q4,q5,q6\n0,0,0,0,0,0\n10,20,30,40,50,60\n").unwrap();
    let o = etalon(&["fk", "--robot", "meca500", "--q-file", "q.csv", "--json"], &d);
    assert!(o.status.success(), "{}", text(&o));
    let lines: Vec<&str> = std::str::from_utf8(&o.stdout).unwrap().lines().collect();
    assert_eq!(lines.len(), 2);
    let v: serde_json::Value = serde_json::from_str(lines[0]).unwrap();
    assert_eq!(v["length_unit"], "mm");
    assert!(v["T"][2][3].as_f64().unwrap() > 100.0);
}
