"""The Python package against the command line and against finite differences.

Run by `cargo test -p etalon-python` (tests/python.rs), which builds the
extension and sets ETALON_BIN (the `etalon` binary of the same build) and
ETALON_ROOT (the checkout).
"""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import etalon

BIN = os.environ["ETALON_BIN"]
ROOT = Path(os.environ["ETALON_ROOT"])
POSITIONER = ROOT / "tests/fixtures/positioner_2axis"
PANDA_URDF = ROOT / "tests/fixtures/urdf/panda.urdf"


def cli(*args, cwd=None, ok=True):
    out = subprocess.run([BIN, *map(str, args)], cwd=cwd, capture_output=True, text=True)
    if ok:
        assert out.returncode == 0, out.stderr + out.stdout
    return out


def configurations(robot, count, seed):
    lo, hi = robot.limits.T
    return np.random.default_rng(seed).uniform(lo, hi, size=(count, len(lo)))


@pytest.mark.parametrize("name", etalon.shipped())
def test_fk_of_every_shipped_robot_is_the_command_lines(name):
    robot = etalon.Robot.shipped(name)
    assert robot.generated
    qs = configurations(robot, 3, 7)
    poses = robot.fk(qs)
    assert poses.shape == (3, 4, 4)
    for q, pose in zip(qs, poses):
        out = cli("fk", "--robot", name, "--q", ",".join(repr(float(v)) for v in q), "--json")
        expected = np.array(json.loads(out.stdout)["T"])
        np.testing.assert_array_equal(pose, expected)
        np.testing.assert_array_equal(robot.fk(q), expected)


def twist(dT, T):
    """[dp; w] of a pose derivative, with [w]x = dR R^T."""
    w = dT[:3, :3] @ T[:3, :3].T
    return np.concatenate([dT[:3, 3], [w[2, 1], w[0, 2], w[1, 0]]])


def test_jacobians_are_the_derivatives_of_fk():
    # The Stanford arm: metres and degrees, its third joint prismatic.
    robot = etalon.Robot.shipped("stanford")
    q = configurations(robot, 1, 3)[0]
    q_si = np.where(np.arange(6) == 2, q, np.deg2rad(q))
    np.testing.assert_array_equal(robot.fk(q_si, si=True), robot.fk(q))
    T, xi, h = robot.fk(q_si, si=True), robot.nominal, 1e-6
    jp = robot.param_jacobian(q)
    assert jp.shape == (6, len(xi))
    for k in range(len(xi)):
        up, down = xi.copy(), xi.copy()
        up[k] += h
        down[k] -= h
        dT = (robot.fk(q_si, xi=up, si=True) - robot.fk(q_si, xi=down, si=True)) / (2 * h)
        np.testing.assert_allclose(twist(dT, T), jp[:, k], atol=1e-7, err_msg=robot.parameter_names[k])
    jq = robot.joint_jacobian(q)
    assert jq.shape == (6, 6)
    np.testing.assert_array_equal(robot.joint_jacobian(q_si, si=True), jq)
    for k in range(6):
        up, down = q_si.copy(), q_si.copy()
        up[k] += h
        down[k] -= h
        dT = (robot.fk(up, si=True) - robot.fk(down, si=True)) / (2 * h)
        np.testing.assert_allclose(twist(dT, T), jq[:, k], atol=1e-7, err_msg=robot.names[k])
    # A batch is its rows.
    qs = configurations(robot, 4, 5)
    np.testing.assert_array_equal(robot.param_jacobian(qs)[2], robot.param_jacobian(qs[2]))


def test_arrays_of_any_real_dtype_and_layout():
    robot = etalon.Robot.shipped("puma560")
    qs = configurations(robot, 5, 1)
    expected = robot.fk(qs)
    np.testing.assert_array_equal(robot.fk(np.asfortranarray(qs)), expected)
    wide = np.zeros((5, 12))
    wide[:, ::2] = qs
    np.testing.assert_array_equal(robot.fk(wide[:, ::2]), expected)
    np.testing.assert_array_equal(robot.fk(qs.astype(np.float32)), robot.fk(qs.astype(np.float32).astype(float)))
    np.testing.assert_array_equal(robot.fk([0, 0, 0, 0, 0, 0]), robot.fk(np.zeros(6)))
    with pytest.raises(ValueError, match="shape"):
        robot.fk(np.zeros(5))
    with pytest.raises(ValueError, match="shape"):
        robot.fk(np.zeros((2, 3, 6)))
    bad = qs.copy()
    bad[2, 4] = np.nan
    with pytest.raises(ValueError, match=r"q\[2, 4\] is NaN"):
        robot.fk(bad)
    with pytest.raises(ValueError, match="not an array of numbers"):
        robot.fk(np.array(["a"] * 6))
    with pytest.raises(ValueError, match="free parameters"):
        robot.fk(qs, xi=[0.0, 1.0])


def test_the_positioner_calibrates_as_the_command_does(tmp_path):
    cli(
        "calibrate", "--robot", POSITIONER / "nominal.yaml", "--method", "pose",
        "--data", POSITIONER / "measurements.csv", "--folds", "5",
        "--out", tmp_path / "cli.yaml", "--report", tmp_path / "cli.json",
    )
    robot = etalon.Robot.load(POSITIONER / "nominal.yaml")
    result = etalon.calibrate(robot, "pose", POSITIONER / "measurements.csv", folds=5)
    assert result.accepted
    result.write(robot=tmp_path / "py.yaml", report=tmp_path / "py.json")
    assert (tmp_path / "py.yaml").read_bytes() == (tmp_path / "cli.yaml").read_bytes()
    assert (tmp_path / "py.json").read_bytes() == (tmp_path / "cli.json").read_bytes()
    assert result.report == json.loads((tmp_path / "cli.json").read_text())
    assert repr(result) == result.text
    assert "RMS" in result.text
    calibrated = result.robot
    assert calibrated.parameter_names == robot.parameter_names
    np.testing.assert_array_equal(calibrated.nominal, result.xi)


@pytest.mark.parametrize(
    "method,extra",
    [
        ("pose", ()),
        ("position", ()),
        ("ball", ("--groups", "3")),
    ],
)
def test_simulated_data_calibrates_as_the_command_does(tmp_path, method, extra):
    data = tmp_path / "data.csv"
    cli("simulate", "--robot", "puma560", "--method", method, "--poses", "45", *extra, "--out", data)
    cli("calibrate", "--robot", "puma560", "--method", method, "--data", data, "--out", tmp_path / "cli.yaml")
    result = etalon.calibrate(etalon.Robot.shipped("puma560"), method, data)
    result.write(robot=tmp_path / "py.yaml")
    assert (tmp_path / "py.yaml").read_bytes() == (tmp_path / "cli.yaml").read_bytes()
    assert result.robot_yaml().encode() == (tmp_path / "cli.yaml").read_bytes()


def test_urdf_in_and_out_as_the_command_line(tmp_path):
    tip = "panda_hand_tcp"
    cli("import", "--urdf", PANDA_URDF, "--tip", tip, "--out", tmp_path / "panda.yaml")
    robot = etalon.Robot.from_urdf(PANDA_URDF, tip=tip)
    assert not robot.generated
    assert robot.names == etalon.Robot.load(tmp_path / "panda.yaml").names
    qs = configurations(robot, 4, 2)
    np.testing.assert_array_equal(robot.fk(qs), etalon.Robot.load(tmp_path / "panda.yaml").fk(qs))
    data = tmp_path / "d.csv"
    cli("simulate", "--robot", PANDA_URDF, "--tip", tip, "--method", "pose", "--poses", "40", "--out", data)
    result = etalon.calibrate(robot, "pose", data)
    result.write(robot=tmp_path / "cal.yaml")
    cli(
        "export", "--robot", tmp_path / "cal.yaml", "--urdf", PANDA_URDF, "--tip", tip,
        "--out", tmp_path / "cli.urdf", "--side-file", tmp_path / "cli_side.yaml",
    )
    changed = etalon.Robot.load(tmp_path / "cal.yaml").export_urdf(
        PANDA_URDF, tmp_path / "py.urdf", tip=tip, side_file=tmp_path / "py_side.yaml"
    )
    assert changed
    assert (tmp_path / "py.urdf").read_bytes() == (tmp_path / "cli.urdf").read_bytes()
    assert (tmp_path / "py_side.yaml").read_bytes() == (tmp_path / "cli_side.yaml").read_bytes()


def test_errors_say_what_and_where(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: arm\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, colour: red }\n")
    with pytest.raises(etalon.RobotFileError) as e:
        etalon.Robot.load(bad)
    assert e.value.file == str(bad) and e.value.line == 3 and "colour" in e.value.key
    assert e.value.column is None or isinstance(e.value.column, int)
    bad.write_text("name: arm\njoints:\n  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: [1 }\n")
    with pytest.raises(etalon.RobotFileError) as e:
        etalon.Robot.load(bad)
    assert e.value.line == 3 and isinstance(e.value.column, int), (e.value, e.value.column)
    assert isinstance(e.value, etalon.Error)
    with pytest.raises(etalon.RobotFileError):
        etalon.Robot.from_yaml("name: x\njoints: 3\n")
    with pytest.raises(etalon.InputError, match="shipped"):
        etalon.Robot.shipped("no_such_robot")
    with pytest.raises(etalon.UrdfError) as e:
        etalon.Robot.from_urdf(PANDA_URDF, tip="no_such_link")
    assert e.value.file == str(PANDA_URDF)
    data = tmp_path / "d.csv"
    data.write_text("q1,q2,q3,q4,q5,q6,x,y,z\n0,0,0,0,0,0,1,2,3\n0,0,0,0,zero,0,1,2,3\n")
    with pytest.raises(etalon.DataError) as e:
        etalon.calibrate(etalon.Robot.shipped("puma560"), "position", data)
    assert e.value.file == str(data) and e.value.line == 3 and e.value.column == "q5" and e.value.row is None
    with pytest.raises(etalon.InputError):
        etalon.calibrate(etalon.Robot.shipped("puma560"), "telepathy", data)
    with pytest.raises(etalon.InputError):
        etalon.calibrate(etalon.Robot.shipped("puma560"), "pose", data, select="everything")


def test_the_stubs_name_every_public_call():
    import ast

    stub = ast.parse((Path(etalon.__file__).parent / "__init__.pyi").read_text())
    top = {n.name for n in stub.body if isinstance(n, (ast.ClassDef, ast.FunctionDef))}
    assert top == set(etalon.__all__)
    for cls in (n for n in stub.body if isinstance(n, ast.ClassDef) and not n.name.endswith("Error")):
        stubbed = {m.name for m in cls.body if isinstance(m, ast.FunctionDef)}
        public = {a for a in dir(getattr(etalon, cls.name)) if not a.startswith("_")}
        assert stubbed == public, cls.name
    for name in etalon.__all__:
        assert getattr(etalon, name).__doc__, name


def columns(path):
    """A CSV file's columns by name (labels as text, the rest as floats)."""
    lines = [l for l in Path(path).read_text().splitlines() if l and not l.startswith("#")]
    header = lines[0].split(",")
    rows = [l.split(",") for l in lines[1:]]
    out = {}
    for k, name in enumerate(header):
        values = [r[k] for r in rows]
        out[name] = values if name in ("ball", "plane", "pair") else np.array([float(v) for v in values])
    return out


@pytest.mark.parametrize("method,extra", [("pose", ()), ("ball", ("--groups", "3"))])
def test_arrays_calibrate_as_the_same_file(tmp_path, method, extra):
    data = tmp_path / "data.csv"
    cli("simulate", "--robot", "puma560", "--method", method, "--poses", "45", *extra, "--out", data)
    c = columns(data)
    arrays = {"q": np.column_stack([c[f"q{k}"] for k in range(1, 7)])}
    if method == "pose":
        arrays["xyz"] = np.column_stack([c["x"], c["y"], c["z"]])
        arrays["quaternion"] = np.column_stack([c["qw"], c["qx"], c["qy"], c["qz"]])
    else:
        arrays["ball"] = c["ball"]
    robot = etalon.Robot.shipped("puma560")
    from_file = etalon.calibrate(robot, method, data)
    from_arrays = etalon.calibrate(robot, method, arrays)
    np.testing.assert_array_equal(from_arrays.xi, from_file.xi)
    # The same file but for the name of the data in its header.
    strip = lambda text, name: text.replace(str(name), "DATA")  # noqa: E731
    assert strip(from_arrays.robot_yaml(), "<arrays>") == strip(from_file.robot_yaml(), data)
    file_report, array_report = from_file.report, from_arrays.report
    assert array_report.pop("data") == "<arrays>" and file_report.pop("data") == str(data)
    assert array_report == file_report
    # The analysis of the same measurements, from the file and from the arrays.
    by_file, by_arrays = etalon.identify(robot, method, data), etalon.identify(robot, method, arrays)
    assert by_arrays.identifiable == by_file.identifiable
    assert by_arrays.text == by_file.text.replace(str(data), "<arrays>")


def test_wrong_arrays_say_which(tmp_path):
    robot = etalon.Robot.shipped("puma560")
    q = np.zeros((10, 6))
    with pytest.raises(etalon.InputError, match="need `q`"):
        etalon.calibrate(robot, "position", {"xyz": np.zeros((10, 3))})
    with pytest.raises(etalon.InputError, match="no array `xzy`"):
        etalon.calibrate(robot, "position", {"q": q, "xzy": np.zeros((10, 3))})
    with pytest.raises(ValueError, match=r"xyz has shape \[10, 2\]"):
        etalon.calibrate(robot, "position", {"q": q, "xyz": np.zeros((10, 2))})
    with pytest.raises(ValueError, match="`x` has 9 rows and `q` has 10"):
        etalon.calibrate(robot, "position", {"q": q, "xyz": np.zeros((9, 3))})
    xyz = np.zeros((10, 3))
    xyz[4, 1] = np.inf
    with pytest.raises(ValueError, match=r"xyz\[4, 1\] is inf"):
        etalon.calibrate(robot, "position", {"q": q, "xyz": xyz})
    # A method's own check on the data names the arrays and the row.
    with pytest.raises(etalon.DataError) as e:
        etalon.calibrate(robot, "pose", {"q": q, "xyz": np.zeros((10, 3)), "quaternion": np.ones((10, 4))})
    assert e.value.file == "<arrays>" and e.value.row == 0


def test_identify_and_plan_as_the_command_line(tmp_path):
    robot = etalon.Robot.shipped("puma560")
    found = etalon.identify(robot, "position")
    out = cli("identify", "--robot", "puma560", "--method", "position", "--json")
    assert found.report == json.loads(out.stdout)
    assert found.text == cli("identify", "--robot", "puma560", "--method", "position").stdout
    assert set(found.identifiable).isdisjoint(found.not_identifiable)
    assert len(found.identifiable) + len(found.not_identifiable) == len(robot.parameter_names)
    plan = etalon.plan(robot, "position", 12, candidates=300, seed=3)
    cli("plan", "--robot", "puma560", "--method", "position", "--poses", "12", "--candidates", "300",
        "--seed", "3", "--out", tmp_path / "plan.csv")
    assert plan.csv() == (tmp_path / "plan.csv").read_text()
    assert plan.q.shape == (12, 6)
    lo, hi = robot.limits.T
    assert np.all(plan.q >= lo) and np.all(plan.q <= hi)
    with pytest.raises(etalon.InputError, match="criterion"):
        etalon.plan(robot, "position", 12, criterion="best")


ARM = """name: arm
units: { length: m, angle: deg }
joints:
  - { sigma: 0, alpha: 0, d: 0, theta: 0, r: 0, limits: [-160, 160] }
  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0, limits: [-225, 45] }
  - { sigma: 0, alpha: 0, d: 0.4318, theta: 0, r: 0.15005, limits: [-45, 225] }
  - { sigma: 0, alpha: -90, d: 0.0203, theta: 0, r: 0.4318, limits: [-110, 170] }
  - { sigma: 0, alpha: 90, d: 0, theta: 0, r: 0, limits: [-100, 100] }
  - { sigma: 0, alpha: -90, d: 0, theta: 0, r: 0, limits: [-266, 266] }
tool: { d: 0.05, r: 0.1 }
fixed: [j3.d]
"""


def test_vision_calibrates_as_the_command_does(tmp_path):
    (tmp_path / "arm.yaml").write_text(ARM)
    points = "".join(f"  - [{(i - 3) * 0.05}, {(j - 2) * 0.05}, 0]\n" for i in range(7) for j in range(5))
    setup = (
        "image: { width: 1280, height: 1024 }\n"
        "intrinsics: { fx: 1000, fy: 1000, cx: 640, cy: 512, k1: -0.1, k2: 0.02 }\n"
        f"mounting: fixed\npoints:\n{points}"
    )
    (tmp_path / "setup.yaml").write_text(setup)
    (tmp_path / "guess.yaml").write_text(
        setup.replace("fx: 1000, fy: 1000, cx: 640, cy: 512, k1: -0.1, k2: 0.02", "fx: 1040, fy: 970, cx: 650, cy: 500")
    )
    pixels = tmp_path / "pixels.csv"
    cli("simulate", "--robot", tmp_path / "arm.yaml", "--method", "vision", "--setup", tmp_path / "setup.yaml",
        "--poses", "20", "--out", pixels)
    cli("calibrate", "--robot", tmp_path / "arm.yaml", "--method", "vision", "--setup", tmp_path / "guess.yaml",
        "--data", pixels, "--out", tmp_path / "cli.yaml", "--setup-out", tmp_path / "cli_camera.yaml",
        "--report", tmp_path / "cli.json")
    result = etalon.calibrate(etalon.Robot.load(tmp_path / "arm.yaml"), "vision", pixels, setup=tmp_path / "guess.yaml")
    assert result.accepted
    result.write(robot=tmp_path / "py.yaml", setup=tmp_path / "py_camera.yaml", report=tmp_path / "py.json")
    for name in ("yaml", "_camera.yaml", "json"):
        sep = "" if name.startswith("_") else "."
        assert (tmp_path / f"py{sep}{name}").read_bytes() == (tmp_path / f"cli{sep}{name}").read_bytes(), name
    assert abs(result.report["intrinsics"][0]["estimate"] - 1000) < 5
    # The same pixels as arrays.
    c = columns(pixels)
    arrays = {
        "q": np.column_stack([c[f"q{k}"] for k in range(1, 7)]),
        "pose": c["pose"],
        "point": c["point"],
        "uv": np.column_stack([c["u"], c["v"]]),
    }
    from_arrays = etalon.calibrate(etalon.Robot.load(tmp_path / "arm.yaml"), "vision", arrays, setup=tmp_path / "guess.yaml")
    np.testing.assert_array_equal(from_arrays.xi, result.xi)
    assert from_arrays.setup_yaml() == result.setup_yaml().replace(str(pixels), "<arrays>")


def test_compensate_as_the_command_line(tmp_path):
    # A PUMA calibrated from simulated poses; a program taught on the nominal one.
    data = tmp_path / "d.csv"
    cli("simulate", "--robot", "puma560", "--poses", "40", "--out", data)
    etalon.calibrate(etalon.Robot.shipped("puma560"), "pose", data).write(robot=tmp_path / "cal.yaml")
    program = tmp_path / "program.csv"
    program.write_text("q1,q2,q3,q4,q5,q6\n10,-30,20,15,40,-20\n-40,-50,35,-30,60,10\n60,-20,10,45,-35,30\n")
    cli("compensate", "--robot", tmp_path / "cal.yaml", "--nominal", "puma560", "--program", program,
        "--out", tmp_path / "cli.csv")
    calibrated, nominal = etalon.Robot.load(tmp_path / "cal.yaml"), etalon.Robot.shipped("puma560")
    out = etalon.compensate(calibrated, nominal, program=program)
    out.write(tmp_path / "py.csv")
    assert (tmp_path / "py.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    assert out.ok and out.status == ["ok"] * 3 and out.q.shape == (3, 6)
    # The compensated readings put the calibrated robot where the program meant the nominal one.
    taught = np.array([[10, -30, 20, 15, 40, -20], [-40, -50, 35, -30, 60, 10], [60, -20, 10, 45, -35, 30]])
    assert np.abs(out.q - taught).max() > 1e-3
    with pytest.raises(etalon.InputError, match="one of them"):
        etalon.compensate(calibrated, nominal)


@pytest.mark.parametrize(
    "method,cli_args,py_args",
    [
        ("pose", ("--poses", "20", "--seed", "3"), dict(poses=20, seed=3)),
        ("position", ("--poses", "15", "--noise", "0.0001", "--distance", "0"), dict(poses=15, noise=1e-4, distance=0.0)),
        ("ball", ("--poses", "30", "--groups", "3"), dict(poses=30, groups=3)),
        ("ball", ("--poses", "30", "--ball", "0.5,0,0.3", "--ball", "0.4,-0.3,0.2"),
         dict(poses=30, balls=[(0.5, 0, 0.3), (0.4, -0.3, 0.2)])),
        ("self", ("--poses", "30",), dict(poses=30)),
    ],
)
def test_simulate_as_the_command_line(tmp_path, method, cli_args, py_args):
    cli("simulate", "--robot", "puma560", "--method", method, *cli_args, "--out", tmp_path / "cli.csv",
        "--truth", tmp_path / "cli_truth.yaml")
    sim = etalon.simulate(etalon.Robot.shipped("puma560"), method, **py_args)
    sim.write(tmp_path / "py.csv", truth=tmp_path / "py_truth.yaml")
    assert (tmp_path / "py.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    assert sim.csv == (tmp_path / "cli.csv").read_text()
    np.testing.assert_array_equal(
        etalon.Robot.load(tmp_path / "py_truth.yaml").nominal, etalon.Robot.load(tmp_path / "cli_truth.yaml").nominal
    )
    # In memory the truth is SI; its file holds degrees, which round.
    np.testing.assert_allclose(sim.truth.nominal, etalon.Robot.load(tmp_path / "cli_truth.yaml").nominal, rtol=1e-15, atol=1e-18)
    assert sim.measured == py_args["poses"]


def test_simulate_refuses_what_the_command_refuses():
    puma = etalon.Robot.shipped("puma560")
    with pytest.raises(etalon.InputError, match="at least 1"):
        etalon.simulate(puma, "pose", 0)
    with pytest.raises(etalon.InputError, match="finite and not negative"):
        etalon.simulate(puma, "pose", 10, noise=-1.0)
    with pytest.raises(etalon.InputError, match="needs --setup"):
        etalon.simulate(puma, "vision", 10)
