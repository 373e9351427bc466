//! Bad input and interrupted output: clear errors with exit status 2, files written whole or not at all.

use crate::common::{edited, etalon, fails_with, fails_with_all, text, tmp};
use std::process::Command;

#[test]
fn bad_input_is_a_clear_error_with_status_2() {
    let d = tmp("bad");
    let o = etalon(
        &["simulate", "--robot", "puma560", "--poses", "30", "--out", "good.csv"],
        &d,
    );
    assert!(o.status.success());
    let good = std::fs::read_to_string(d.join("good.csv")).unwrap();
    // NaN on line 4, text on line 5.
    std::fs::write(d.join("nan.csv"), edited(&good, 3, 2, "NaN")).unwrap();
    fails_with(
        &["calibrate", "--robot", "puma560", "--data", "nan.csv"],
        &d,
        2,
        "nan.csv:4: column `q2`: `NaN` is not a finite number",
    );
    std::fs::write(d.join("text.csv"), edited(&good, 4, 8, "abc")).unwrap();
    fails_with(
        &["calibrate", "--robot", "puma560", "--data", "text.csv"],
        &d,
        2,
        "text.csv:5: column `y`: `abc` is not a number",
    );
    // A robot file with several mistakes: every one, each on its own error line.
    std::fs::write(
        d.join("several.yaml"),
        "name: several\njoints:\n  - { sigma: 2, alpha: 0, d: 0, theta: 0, r: 0, gear: 2 }\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0 }\nfixed: [j7.d]\n",
    )
    .unwrap();
    fails_with_all(
        &["fk", "--robot", "several.yaml", "--q", "0"],
        &d,
        2,
        &[
            "etalon: error: several.yaml:3:49: `joints[0].gear`: a fixed frame",
            "\netalon: error: several.yaml:5:9: `fixed[0]`: `j7.d` names no parameter",
        ],
    );
    // Wrong number of joint columns: a 7-axis robot on 6-axis data.
    fails_with(
        &["calibrate", "--robot", "panda", "--data", "good.csv"],
        &d,
        2,
        "column `q7`: missing column",
    );
    // Non-unit quaternion.
    std::fs::write(d.join("quat.csv"), edited(&good, 2, 10, "0.5")).unwrap();
    fails_with(
        &["calibrate", "--robot", "puma560", "--data", "quat.csv"],
        &d,
        2,
        "quat.csv:3: column `qw,qx,qy,qz`: the quaternion has norm",
    );
    // Too few poses, and identical poses.
    let few: Vec<&str> = good.lines().take(4).collect();
    std::fs::write(d.join("few.csv"), few.join("\n")).unwrap();
    fails_with(
        &["calibrate", "--robot", "puma560", "--data", "few.csv"],
        &d,
        2,
        "too few poses: 3 poses",
    );
    let same: Vec<&str> = std::iter::once(good.lines().next().unwrap())
        .chain(std::iter::repeat_n(good.lines().nth(1).unwrap(), 40))
        .collect();
    std::fs::write(d.join("same.csv"), same.join("\n")).unwrap();
    fails_with(
        &["calibrate", "--robot", "puma560", "--data", "same.csv"],
        &d,
        2,
        "40 poses with only 1 distinct configurations",
    );
    // A robot file that does not exist, or has a mistake.
    fails_with(
        &["calibrate", "--robot", "nope.yaml", "--data", "good.csv"],
        &d,
        2,
        "nope.yaml: cannot read the robot file",
    );
    std::fs::write(
        d.join("bad.yaml"),
        "name: x\njoints:\n  - { sigma: 5, alpha: 0, d: 0, theta: 0, r: 0 }\n",
    )
    .unwrap();
    fails_with(
        &["fk", "--robot", "bad.yaml", "--q", "0"],
        &d,
        2,
        "bad.yaml:3:7: `joints[0].sigma`: sigma must be 0",
    );
    fails_with(
        &["fk", "--robot", "puma560", "--q", "0,0"],
        &d,
        2,
        "--q has 2 values; robot `puma560` has 6 readings",
    );
    fails_with(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "sonar",
            "--data",
            "good.csv",
        ],
        &d,
        2,
        "unknown method `sonar`",
    );
    fails_with(&["calibrate", "--robot", "puma560"], &d, 2, "--data");
}

#[test]
fn outputs_are_written_whole_or_not_at_all() {
    let d = tmp("atomic");
    let o = etalon(
        &["simulate", "--robot", "puma560", "--poses", "30", "--out", "good.csv"],
        &d,
    );
    assert!(o.status.success());
    // An output in a folder that does not exist: error, nothing written.
    fails_with(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--data",
            "good.csv",
            "--out",
            "missing/cal.yaml",
        ],
        &d,
        2,
        "cannot write `missing/cal.yaml`",
    );
    assert!(!d.join("missing").exists());
    // A failed run leaves an existing output untouched.
    std::fs::write(d.join("keep.yaml"), "previous").unwrap();
    fails_with(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--data",
            "nope.csv",
            "--out",
            "keep.yaml",
        ],
        &d,
        2,
        "nope.csv",
    );
    assert_eq!(std::fs::read_to_string(d.join("keep.yaml")).unwrap(), "previous");
    let leftovers: Vec<_> = std::fs::read_dir(&d)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
        .collect();
    assert!(leftovers.is_empty());
}

/// Output into a closed pipe (`etalon calibrate ... | head -3`) is dropped,
/// not a panic: the command still writes its files and exits with its own
/// status (it panicked with "failed printing to stdout" before writing the
/// calibrated robot).
#[test]
fn a_closed_standard_output_is_not_a_panic() {
    let d = tmp("closed_stdout");
    let o = etalon(
        &[
            "simulate", "--robot", "puma560", "--method", "pose", "--poses", "30", "--out", "d.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    let mut child = Command::new(env!("CARGO_BIN_EXE_etalon"))
        .args([
            "calibrate",
            "--robot",
            "puma560",
            "--method",
            "pose",
            "--data",
            "d.csv",
            "--out",
            "c.yaml",
        ])
        .current_dir(&d)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("runs");
    drop(child.stdout.take());
    let o = child.wait_with_output().expect("ends");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && !err.contains("panicked"), "{:?}: {err}", o.status);
    assert!(std::fs::read_to_string(d.join("c.yaml")).unwrap().contains("joints:"));
}

/// What no robot has is refused before anything is parsed, with where: a
/// chain past the joint limit (at the first joint too many), brackets
/// nested past the depth limit (at the bracket), a file past the size
/// limit; a robot at the joint limit still loads. (Before the limits, 8,000
/// joints took 12 s and 513 MB, 100,000 nested brackets over 20 s.)
#[test]
fn hostile_robot_files_are_refused_at_once_and_say_where() {
    use etalon::model::limits::{MAX_FILE_BYTES, MAX_FLOW_DEPTH, MAX_JOINTS};
    let d = tmp("hostile");
    let chain = |n: usize| {
        let mut s = String::from("name: long\njoints:\n");
        for _ in 0..n {
            s.push_str("  - { sigma: 0, alpha: 0, d: 0.1, theta: 0, r: 0 }\n");
        }
        s
    };
    std::fs::write(d.join("longest.yaml"), chain(MAX_JOINTS)).unwrap();
    std::fs::write(d.join("too_long.yaml"), chain(4 * MAX_JOINTS)).unwrap();
    let deep = 100 * MAX_FLOW_DEPTH;
    std::fs::write(
        d.join("deep.yaml"),
        format!("name: deep\njoints: {}{}\n", "[".repeat(deep), "]".repeat(deep)),
    )
    .unwrap();
    std::fs::write(
        d.join("huge.yaml"),
        format!("name: huge\n#{}\n", "x".repeat(MAX_FILE_BYTES)),
    )
    .unwrap();
    let q = vec!["0"; MAX_JOINTS].join(",");
    let o = etalon(&["fk", "--robot", "longest.yaml", "--q", &q], &d);
    assert!(o.status.success(), "{}", text(&o));
    fails_with(
        &["fk", "--robot", "too_long.yaml", "--q", "0"],
        &d,
        2,
        &format!(
            "too_long.yaml:{}:3: `joints[{MAX_JOINTS}]`: 4000 joints; etalon takes chains of up to {MAX_JOINTS}",
            MAX_JOINTS + 3
        ),
    );
    fails_with(
        &["fk", "--robot", "deep.yaml", "--q", "0"],
        &d,
        2,
        &format!(
            "deep.yaml:2:{}: brackets nested {} deep",
            9 + MAX_FLOW_DEPTH,
            MAX_FLOW_DEPTH + 1
        ),
    );
    fails_with(
        &["fk", "--robot", "huge.yaml", "--q", "0"],
        &d,
        2,
        &format!("huge.yaml: the file is larger than {MAX_FILE_BYTES} bytes"),
    );
    // A URDF chain past the joint limit, said at the first joint too many;
    // a URDF tree of as many links with a leaf on each is read at once.
    let urdf = |n: usize, comb: bool| {
        let mut s = String::from("<robot name=\"long\">\n");
        for i in 0..=n {
            s.push_str(&format!("<link name=\"l{i}\"/>\n"));
        }
        for i in 0..n {
            let parent = if comb && i % 2 == 1 { i - 1 } else { i };
            s.push_str(&format!(
                "<joint name=\"j{i}\" type=\"revolute\"><parent link=\"l{parent}\"/><child link=\"l{}\"/><origin xyz=\"0 0 0.1\"/><axis xyz=\"0 0 1\"/><limit lower=\"-1\" upper=\"1\" effort=\"1\" velocity=\"1\"/></joint>\n",
                i + 1
            ));
        }
        s + "</robot>\n"
    };
    std::fs::write(d.join("long.urdf"), urdf(4 * MAX_JOINTS, false)).unwrap();
    fails_with(
        &["import", "--urdf", "long.urdf", "--out", "long.yaml"],
        &d,
        2,
        &format!(
            "long.urdf:{}: the chain from link `l0` to link `l4000` has 4000 joints; etalon takes chains of up to {MAX_JOINTS} (this is joint 1001)",
            4 * MAX_JOINTS + 2 + MAX_JOINTS + 1
        ),
    );
    assert!(!d.join("long.yaml").exists());
    std::fs::write(d.join("comb.urdf"), urdf(4 * MAX_JOINTS, true)).unwrap();
    fails_with(
        &["import", "--urdf", "comb.urdf", "--out", "comb.yaml"],
        &d,
        2,
        "below link `l0` the URDF has 2001 leaves",
    );
    // A setup file is held to the same limits.
    std::fs::write(
        d.join("setup.yaml"),
        format!("image: {}{}\n", "{".repeat(deep), "}".repeat(deep)),
    )
    .unwrap();
    fails_with(
        &[
            "identify",
            "--robot",
            "puma560",
            "--method",
            "vision",
            "--setup",
            "setup.yaml",
            "--data",
            "none.csv",
        ],
        &d,
        2,
        "setup.yaml:1:",
    );
}

/// A run killed at any moment (SIGKILL: no clean-up runs) leaves each output
/// either as it was or whole as a finished run writes it, never cut short.
/// `simulate` writing 100,000 poses (25 MB) and its truth, and `calibrate`
/// of 2,000 writing its robot file, JSON report and plots, each killed at 16 moments
/// spread over a finished run's duration. (A writer that truncates the file
/// and then writes it in place fails this: tried.)
#[test]
fn a_killed_run_leaves_every_output_old_or_whole() {
    let d = tmp("killed");
    killed_at_moments(
        &[
            "simulate",
            "--robot",
            "puma560",
            "--poses",
            "100000",
            "--out",
            "big.csv",
            "--truth",
            "true.yaml",
        ],
        &["big.csv", "true.yaml"],
        &d,
    );
    let o = etalon(
        &[
            "simulate",
            "--robot",
            "puma560",
            "--poses",
            "2000",
            "--out",
            "small.csv",
        ],
        &d,
    );
    assert!(o.status.success(), "{}", text(&o));
    killed_at_moments(
        &[
            "calibrate",
            "--robot",
            "puma560",
            "--data",
            "small.csv",
            "--out",
            "cal.yaml",
            "--report",
            "r.json",
            "--plot",
            "plots",
        ],
        &[
            "cal.yaml",
            "r.json",
            "plots/position_per_pose.svg",
            "plots/orientation_histogram.svg",
        ],
        &d,
    );
}

/// Runs `args` once to the end, then 16 times killed at moments spread over
/// that run's duration, each time from `outputs` holding "previous": after
/// every kill each output is "previous" or the finished run's file.
fn killed_at_moments(args: &[&str], outputs: &[&str], d: &std::path::Path) {
    let started = std::time::Instant::now();
    let o = etalon(args, d);
    let duration = started.elapsed();
    assert!(o.status.success(), "{}", text(&o));
    let whole: Vec<Vec<u8>> = outputs.iter().map(|f| std::fs::read(d.join(f)).unwrap()).collect();
    for i in 0..16u32 {
        for f in outputs {
            std::fs::write(d.join(f), "previous").unwrap();
        }
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_etalon"))
            .args(args)
            .current_dir(d)
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(duration * (i + 1) / 16);
        let _ = child.kill();
        child.wait().unwrap();
        for (f, whole) in outputs.iter().zip(&whole) {
            let now = std::fs::read(d.join(f)).unwrap();
            assert!(
                now == b"previous" || &now == whole,
                "{args:?} killed at {i}/16: `{f}` is neither the old file nor the whole new one ({} bytes of {})",
                now.len(),
                whole.len()
            );
        }
    }
}
