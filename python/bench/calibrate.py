"""A 1,000-pose PUMA 560 calibration from Python against the same
calibration by the `etalon calibrate` process (best of 5 each; the process
adds its start-up, the file parse and the writes to the library's time).

    python python/bench/calibrate.py path/to/etalon
"""

import subprocess
import sys
import tempfile
from pathlib import Path

import etalon
from timing import best

binary = sys.argv[1] if len(sys.argv) > 1 else "etalon"
work = Path(tempfile.mkdtemp())
data = work / "poses.csv"
subprocess.run([binary, "simulate", "--robot", "puma560", "--poses", "1000", "--out", data], check=True)
robot = etalon.Robot.shipped("puma560")



python = best(lambda: etalon.calibrate(robot, "pose", data).write(robot=work / "py.yaml"), 5)
process = best(
    lambda: subprocess.run(
        [binary, "calibrate", "--robot", "puma560", "--data", data, "--out", work / "cli.yaml"],
        check=True,
        capture_output=True,
    ),
    5,
)
same = (work / "py.yaml").read_bytes() == (work / "cli.yaml").read_bytes()
print(f"python {python * 1e3:.1f} ms, process {process * 1e3:.1f} ms, ratio {python / process:.2f}, same file: {same}")
