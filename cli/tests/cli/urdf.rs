//! `etalon import` and `etalon export`: from a URDF to a calibrated URDF.

use crate::common::{etalon, fails_with, json_pose, text, tmp};

#[test]
fn from_urdf_to_a_calibrated_urdf() {
    let d = tmp("urdf");
    let urdf = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/fixtures/urdf/panda.urdf");
    let tip = "panda_hand_tcp";
    let o = etalon(&["import", "--urdf", urdf, "--tip", tip, "--out", "panda.yaml"], &d);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("imported 7 joints from link `panda_link0` to link `panda_hand_tcp`"));
    // The URDF works directly as --robot.
    let o = etalon(
        &[
            "simulate", "--robot", urdf, "--tip", tip, "--method", "pose", "--poses", "40", "--out", "d.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "panda.yaml",
            "--method",
            "pose",
            "--data",
            "d.csv",
            "--out",
            "cal.yaml",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = etalon(
        &[
            "export",
            "--robot",
            "cal.yaml",
            "--urdf",
            urdf,
            "--tip",
            tip,
            "--out",
            "cal.urdf",
            "--world-link",
            "tracker",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    // Gears are free by default: they go to the side file, and it is said.
    assert!(
        text(&o).contains("note: wrote") && d.join("calibration.yaml").exists(),
        "{}",
        text(&o)
    );
    // At zero readings (where gears do not act) the exported URDF, from the
    // tracker's frame, is the calibrated model.
    let q = "0,0,0,0,0,0,0";
    let a = etalon(&["fk", "--robot", "cal.yaml", "--q", q, "--json"], &d);
    let b = etalon(
        &[
            "fk", "--robot", "cal.urdf", "--base", "tracker", "--tip", tip, "--q", q, "--json",
        ],
        &d,
    );
    assert!(a.status.success() && b.status.success(), "{}{}", text(&a), text(&b));
    let (ta, tb) = (json_pose(&a), json_pose(&b));
    for r in 0..3 {
        for c in 0..4 {
            assert!((ta[r][c] - tb[r][c]).abs() < 1e-12, "{ta:?} vs {tb:?}");
        }
    }
    // Mistakes: file and line, status 2.
    std::fs::write(
        d.join("bad.urdf"),
        "<robot name=\"r\">\n  <link name=\"a\"/>\n  <link name=\"b\"/>\n  <joint name=\"j\" type=\"planar\">\n    <parent link=\"a\"/>\n    <child link=\"b\"/>\n  </joint>\n</robot>\n",
    )
    .unwrap();
    fails_with(
        &["fk", "--robot", "bad.urdf", "--q", "0"],
        &d,
        2,
        "bad.urdf:4: joint `j` is planar",
    );
    fails_with(&["import", "--urdf", urdf, "--out", "x.yaml"], &d, 2, "3 leaves");
    assert!(!d.join("x.yaml").exists());
    fails_with(
        &["fk", "--robot", "panda.yaml", "--tip", tip, "--q", q],
        &d,
        2,
        "not a .urdf file",
    );
    // The robot file records its chain: export needs no --tip again, and
    // writes what it wrote with it.
    let o = etalon(
        &[
            "export",
            "--robot",
            "cal.yaml",
            "--urdf",
            urdf,
            "--out",
            "y.urdf",
            "--world-link",
            "tracker",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        std::fs::read(d.join("y.urdf")).unwrap(),
        std::fs::read(d.join("cal.urdf")).unwrap()
    );
    // A file without the record still needs it.
    let bare: String = std::fs::read_to_string(d.join("cal.yaml"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with("urdf:"))
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(d.join("bare.yaml"), bare).unwrap();
    fails_with(
        &["export", "--robot", "bare.yaml", "--urdf", urdf, "--out", "z.urdf"],
        &d,
        2,
        "choose the chain's end with --tip",
    );
}
