//! `etalon compensate`: a program rewritten for the nominal controller.

use crate::common::{etalon, fails_with, text, tmp};

#[test]
fn compensate_a_program_and_mark_what_cannot_be_reached() {
    let d = tmp("compensate");
    let o = etalon(
        &[
            "simulate",
            "--robot",
            "puma560",
            "--poses",
            "10",
            "--out",
            "d.csv",
            "--truth",
            "real.yaml",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    std::fs::write(
        d.join("program.csv"),
        "q1,q2,q3,q4,q5,q6\n10,-30,20,15,40,-20\n-40,-50,35,-30,60,10\n60,-20,10,45,-35,30\n",
    )
    .unwrap();
    let o = etalon(
        &[
            "compensate",
            "--robot",
            "real.yaml",
            "--nominal",
            "puma560",
            "--program",
            "program.csv",
            "--out",
            "c.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    assert!(
        text(&o).contains("compensated 3 targets") && text(&o).contains("3 ok"),
        "{}",
        text(&o)
    );
    let csv = std::fs::read_to_string(d.join("c.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "row,status,q1,q2,q3,q4,q5,q6,x,y,z,qw,qx,qy,qz,error_position,error_orientation,condition,iterations"
    );
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f[1], "ok", "{l}");
        assert!(f[15].parse::<f64>().unwrap() < 1e-9, "{l}");
        // The compensated readings differ from the taught ones, by little.
        let q2: f64 = f[3].parse().unwrap();
        assert!(q2 != -30.0 && q2 != -50.0 && q2 != -20.0);
    }
    // A target out of reach: marked, written, exit 1.
    std::fs::write(d.join("t.csv"), "x,y,z\n0.4,0.1,0.3\n10,0,0\n").unwrap();
    let o = etalon(
        &[
            "compensate",
            "--robot",
            "real.yaml",
            "--nominal",
            "puma560",
            "--targets",
            "t.csv",
            "--out",
            "c2.csv",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let csv = std::fs::read_to_string(d.join("c2.csv")).unwrap();
    assert!(csv.lines().nth(1).unwrap().contains(",ok,"), "{csv}");
    assert!(csv.lines().nth(2).unwrap().contains(",unreachable,"), "{csv}");
    // Bad input: the file and line.
    std::fs::write(d.join("bad.csv"), "x,y,z,qw,qx,qy,qz\n0.4,0.1,0.3,1,1,0,0\n").unwrap();
    fails_with(
        &[
            "compensate",
            "--robot",
            "real.yaml",
            "--nominal",
            "puma560",
            "--targets",
            "bad.csv",
            "--out",
            "c3.csv",
        ],
        &d,
        2,
        "bad.csv:2: column `qw,qx,qy,qz`: the quaternion has norm",
    );
    assert!(!d.join("c3.csv").exists());
}
