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

/// A calibrated file says where it extrapolates: calibrated on 40 poses
/// within 5 degrees of one configuration, `fk` and `compensate` flag a
/// configuration far from them and not one among them; a re-registration
/// (`--only base,tool`) keeps the file's uncertainty.
#[test]
fn a_calibrated_file_flags_configurations_beyond_what_it_measured() {
    let d = tmp("forecast");
    let mut plan = String::from("q1,q2,q3,q4,q5,q6\n");
    for i in 0..40 {
        let w = |k: usize| 5.0 * (((i * 7 + k * 13) % 11) as f64 / 5.0 - 1.0);
        plan.push_str(&format!(
            "{},{},{},{},{},{}\n",
            10.0 + w(1),
            -40.0 + w(2),
            30.0 + w(3),
            20.0 + w(4),
            45.0 + w(5),
            -10.0 + w(6)
        ));
    }
    std::fs::write(d.join("plan.csv"), plan).unwrap();
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--q-file", "plan.csv", "--out", "d.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--data",
            "d.csv",
            "--out",
            "cal.yaml",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let cal = std::fs::read_to_string(d.join("cal.yaml")).unwrap();
    assert!(cal.contains("\nuncertainty:\n"), "{cal}");
    let o = etalon(&["fk", "--robot", "cal.yaml", "--q", "10,-40,30,20,45,-10"], &d);
    assert!(
        o.status.success() && text(&o).contains("predicted position deviation"),
        "{}",
        text(&o)
    );
    assert!(!text(&o).contains("BEYOND"), "{}", text(&o));
    let o = etalon(&["fk", "--robot", "cal.yaml", "--q", "-60,-120,150,-80,-30,90"], &d);
    assert!(
        text(&o).contains("BEYOND what the calibration measured"),
        "{}",
        text(&o)
    );
    let o = etalon(
        &["fk", "--robot", "cal.yaml", "--q", "-60,-120,150,-80,-30,90", "--json"],
        &d,
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["beyond_measured"], true);
    assert!(v["predicted_std"].as_f64().unwrap() > 0.0);
    // A nominal table has no forecast to give.
    let o = etalon(&["fk", "--robot", "puma560", "--q", "0,0,0,0,0,0"], &d);
    assert!(!text(&o).contains("predicted"), "{}", text(&o));
    std::fs::write(
        d.join("program.csv"),
        "q1,q2,q3,q4,q5,q6\n10,-40,30,20,45,-10\n-60,-120,150,-80,-30,90\n",
    )
    .unwrap();
    let o = etalon(
        &[
            "compensate",
            "--robot",
            "cal.yaml",
            "--nominal",
            "puma560",
            "--program",
            "program.csv",
            "--out",
            "c.csv",
        ],
        &d,
    );
    assert!(
        text(&o).contains("1 of 2 targets lie beyond what the calibration measured"),
        "{}",
        text(&o)
    );
    let c = std::fs::read_to_string(d.join("c.csv")).unwrap();
    let rows: Vec<&str> = c.lines().collect();
    assert!(rows[0].ends_with(",predicted_std,measured"), "{}", rows[0]);
    assert!(rows[1].ends_with(",inside") && rows[2].ends_with(",beyond"), "{c}");
    // Re-registered on the same poses: the joints' uncertainty stays.
    let o = etalon(
        &[
            "calibrate",
            "--robot",
            "cal.yaml",
            "--data",
            "d.csv",
            "--only",
            "base,tool",
            "--out",
            "again.yaml",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let read = |f: &str| etalon::Model::from_file(&d.join(f)).unwrap().uncertainty.unwrap();
    let (before, after) = (read("cal.yaml"), read("again.yaml"));
    assert_eq!(after.parameters, before.parameters);
    assert_eq!(after.measured, before.measured);
    // Equal to the rounding of a correlation written and read again.
    for (a, b) in after
        .covariance
        .iter()
        .flatten()
        .zip(before.covariance.iter().flatten())
    {
        assert!(
            (a - b).abs() <= 1e-14 * (before.covariance[0][0] + b.abs()),
            "{a} vs {b}"
        );
    }
}

/// A calibrated tool far from the nominal one (a marker, not the tool) is
/// said: the program would bring the marker to the targets. The same robot
/// with its tool corrected by a millimetre is not.
#[test]
fn a_calibrated_tool_that_is_not_the_nominal_tool_is_a_warning() {
    let d = tmp("tool_apart");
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
    std::fs::write(d.join("program.csv"), "q1,q2,q3,q4,q5,q6\n10,-30,20,15,40,-20\n").unwrap();
    let run = |robot: &str| {
        etalon(
            &[
                "compensate",
                "--robot",
                robot,
                "--nominal",
                "puma560",
                "--program",
                "program.csv",
                "--out",
                "c.csv",
            ],
            &d,
        )
    };
    let o = run("real.yaml");
    assert!(o.status.success() && !text(&o).contains("WARNING"), "{}", text(&o));
    // The tool's z moved by 50 mm: the marker 50 mm past the flange.
    let real = std::fs::read_to_string(d.join("real.yaml")).unwrap();
    let marker: String = real
        .lines()
        .map(|l| match l.strip_prefix("tool: {") {
            Some(rest) => {
                let fields: Vec<String> = rest
                    .trim_end_matches('}')
                    .split(',')
                    .map(|f| match f.trim().strip_prefix("z: ") {
                        Some(v) => format!(" z: {}", v.trim().parse::<f64>().unwrap() + 0.05),
                        None => f.to_string(),
                    })
                    .collect();
                format!("tool: {{{} }}\n", fields.join(","))
            }
            None => format!("{l}\n"),
        })
        .collect();
    assert_ne!(marker, real);
    std::fs::write(d.join("marker.yaml"), marker).unwrap();
    let o = run("marker.yaml");
    assert!(o.status.success(), "a warning, not a failure: {}", text(&o));
    assert!(
        text(&o).contains("WARNING: the calibrated tool frame is 49.") && text(&o).contains("mm and"),
        "{}",
        text(&o)
    );
}
