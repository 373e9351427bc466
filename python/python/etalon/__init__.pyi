"""etalon: geometric calibration of serial robots, from Python (type stubs)."""

from os import PathLike
from typing import Any, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, PathLike[str]]
_Readings = npt.ArrayLike

class Error(Exception):
    """Every error etalon raises."""

class RobotFileError(Error):
    """A robot or setup file is not valid."""

    file: Optional[str]
    line: Optional[int]
    column: Optional[int]
    key: Optional[str]

class DataError(Error):
    """Measurements (a file, or arrays: `file` is then "<arrays>") are not valid."""

    file: Optional[str]
    line: Optional[int]
    column: Optional[str]
    key: None
    row: Optional[int]
    """The row of the arrays at fault (None for a file)."""

class UrdfError(Error):
    """A URDF is not valid or has no such chain."""

    file: Optional[str]
    line: Optional[int]
    column: None
    key: None

class InputError(Error):
    """An option or argument is not valid."""

class CalibrationError(Error):
    """The data cannot determine the unknowns."""

class WriteError(Error):
    """An output file could not be written (the old one is whole)."""

    file: Optional[str]

class Robot:
    """A serial robot: its Khalil-Kleinfinger table and its kinematics."""

    @staticmethod
    def load(path: _Path) -> Robot:
        """A robot file (YAML), or a shipped robot's name when no such file exists."""
    @staticmethod
    def shipped(name: str) -> Robot:
        """A robot shipped with etalon, by name (see `shipped()`)."""
    @staticmethod
    def from_yaml(text: str, file: str = "<string>") -> Robot:
        """A robot file's text; `file` names it in errors."""
    @staticmethod
    def from_urdf(path: _Path, base: Optional[str] = None, tip: Optional[str] = None) -> Robot:
        """The chain of a URDF from link `base` to link `tip`, as `etalon import` reads it."""
    @property
    def name(self) -> str: ...
    @property
    def names(self) -> list[str]:
        """The moving joints' names, in reading order."""
    @property
    def parameter_names(self) -> list[str]:
        """The free parameters' names (order of `nominal` and of the parameter Jacobian)."""
    @property
    def nominal(self) -> npt.NDArray[np.float64]:
        """The free parameters' values, SI (metres, radians, ratios)."""
    @property
    def limits(self) -> npt.NDArray[np.float64]:
        """The readings' limits, shape (n, 2), in the file's units."""
    @property
    def length_unit(self) -> str:
        """The file's length unit: that of `fk`'s translations."""
    @property
    def generated(self) -> bool:
        """Whether the robot runs on code generated from its table (a shipped robot)."""
    def to_yaml(self) -> str:
        """The robot file's text."""
    def export_urdf(
        self,
        urdf: _Path,
        out: _Path,
        base: Optional[str] = None,
        tip: Optional[str] = None,
        side_file: Optional[_Path] = None,
        world_link: Optional[str] = None,
        tool_link: Optional[str] = None,
    ) -> list[str]:
        """Writes this calibrated robot back into `urdf` at `out` (as `etalon export`); the joints changed."""
    def fk(self, q: _Readings, xi: Optional[Sequence[float]] = None, si: bool = False) -> npt.NDArray[np.float64]:
        """(4, 4) for q of shape (n,), (N, 4, 4) for (N, n); file units unless `si`."""
    def param_jacobian(
        self, q: _Readings, xi: Optional[Sequence[float]] = None, si: bool = False
    ) -> npt.NDArray[np.float64]:
        """(6, P) or (N, 6, P): [dp (m); w (rad)] per SI parameter."""
    def joint_jacobian(
        self, q: _Readings, xi: Optional[Sequence[float]] = None, si: bool = False
    ) -> npt.NDArray[np.float64]:
        """(6, n) or (N, 6, n): [dp (m); w (rad)] per SI reading (rad, m)."""

class Calibration:
    """A calibration's result."""

    @property
    def accepted(self) -> bool:
        """Whether the fit converged and its verdict is to use it."""
    @property
    def robot(self) -> Robot:
        """The calibrated robot."""
    @property
    def xi(self) -> npt.NDArray[np.float64]:
        """The calibrated free parameters (SI)."""
    @property
    def report(self) -> dict[str, Any]:
        """The report (the JSON schema of `etalon calibrate --json`)."""
    @property
    def text(self) -> str:
        """The report as `etalon calibrate` prints it."""
    def robot_yaml(self) -> str:
        """The calibrated robot file's text (`--out`)."""
    def setup_yaml(self) -> Optional[str]:
        """The calibrated camera setup's text (method vision)."""
    def write(
        self, robot: Optional[_Path] = None, setup: Optional[_Path] = None, report: Optional[_Path] = None
    ) -> None:
        """Writes the robot file, camera setup and JSON report where given, each whole or not at all."""

def calibrate(
    robot: Robot,
    method: str,
    data: Union[_Path, Mapping[str, npt.ArrayLike]],
    *,
    setup: Optional[_Path] = None,
    select: Optional[str] = None,
    holdout: float = 0.0,
    seed: int = 1,
    folds: Optional[int] = None,
    only: Optional[Sequence[str]] = None,
    loss: str = "none",
    loss_threshold: Optional[float] = None,
    sigma_pos: Optional[float] = None,
    sigma_rot: Optional[float] = None,
    ball_distances: Optional[Sequence[Tuple[str, str, float, Optional[float]]]] = None,
    invert_poses: bool = False,
    rank_tolerance: float = 1e-8,
    plots: bool = False,
) -> Calibration:
    """Calibrates `robot` as `etalon calibrate` does (options in SI).

    `data`: a measurement CSV, or arrays in the robot file's units, one row
    per measurement: `q` (N, n) and the method's `xyz` (N, 3), `quaternion`
    (N, 4: qw, qx, qy, qz), `ball` / `plane` / `pair` labels (N,), for vision
    `pose`, `point` (N,) and `uv` (N, 2).
    """

class Identification:
    """What a method can identify, and the accuracy to expect (`etalon identify`)."""

    @property
    def identifiable(self) -> list[str]:
        """The identifiable parameters' names."""
    @property
    def not_identifiable(self) -> list[str]:
        """The parameters held at their values."""
    @property
    def report(self) -> dict[str, Any]:
        """The analysis (the JSON of `etalon identify --json`)."""
    @property
    def text(self) -> str:
        """The analysis as `etalon identify` prints it."""

def identify(
    robot: Robot,
    method: str,
    data: Union[None, _Path, Mapping[str, npt.ArrayLike]] = None,
    *,
    poses: int = 100,
    setup: Optional[_Path] = None,
    rank_tolerance: float = 1e-8,
    sigma_pos: Optional[float] = None,
    sigma_rot: Optional[float] = None,
) -> Identification:
    """Which parameters `method` identifies, from data (a file or arrays) or a random design (noise in SI)."""

class Plan:
    """Which configurations to measure, and what they predict (`etalon plan`)."""

    @property
    def q(self) -> npt.NDArray[np.float64]:
        """The planned configurations, (N, n), file units."""
    def csv(self) -> str:
        """The plan's CSV, as `etalon plan --out` writes it."""
    @property
    def text(self) -> str:
        """The plan's table, as `etalon plan` prints it."""

def plan(
    robot: Robot,
    method: str,
    poses: int,
    *,
    candidates: Optional[int] = None,
    margin: Optional[float] = None,
    sigma_pos: Optional[float] = None,
    sigma_rot: Optional[float] = None,
    noise_px: Optional[float] = None,
    criterion: str = "accuracy",
    seed: int = 1,
    refine: bool = True,
    bound: bool = False,
    setup: Optional[_Path] = None,
) -> Plan:
    """Plans `poses` configurations for `method` (margin in rad, noise in m and rad)."""

class Compensation:
    """Compensated targets (`etalon compensate`)."""

    @property
    def q(self) -> npt.NDArray[np.float64]:
        """The compensated readings, (N, n), file units."""
    @property
    def status(self) -> list[str]:
        """Each row's status: ok, unreachable, near singular or limit."""
    @property
    def position_error(self) -> npt.NDArray[np.float64]:
        """Each row's position residual (m)."""
    @property
    def ok(self) -> bool:
        """Whether every row is ok."""
    @property
    def notes(self) -> list[str]:
        """The warnings the command prints."""
    def csv(self) -> str:
        """The compensated CSV, as `etalon compensate --out` writes it."""
    def write(self, path: _Path) -> None:
        """Writes the compensated CSV, whole or not at all."""

def compensate(
    calibrated: Robot,
    nominal: Robot,
    *,
    targets: Optional[_Path] = None,
    program: Optional[_Path] = None,
    frame: str = "robot",
    max_condition: float = 1e3,
) -> Compensation:
    """Compensates Cartesian `targets` or a joint `program` for a controller running `nominal`."""

class Simulation:
    """Simulated measurements of a true robot (`etalon simulate`)."""

    @property
    def csv(self) -> str:
        """The measurement file's text, as `etalon simulate --out` writes it."""
    @property
    def truth(self) -> Robot:
        """The true robot."""
    @property
    def measured(self) -> int:
        """How many configurations were measured."""
    @property
    def notes(self) -> list[str]:
        """What the command prints beside the file."""
    def write(self, data: _Path, truth: Optional[_Path] = None) -> None:
        """Writes the measurements and, where given, the true robot, each whole or not at all."""

def simulate(
    robot: Robot,
    method: str,
    poses: int = 50,
    *,
    q_file: Optional[_Path] = None,
    balls: Optional[Sequence[Tuple[float, float, float]]] = None,
    noise: Optional[float] = None,
    noise_rot: Optional[float] = None,
    length_error: float = 1e-3,
    angle_error: Optional[float] = None,
    gear_error: float = 1e-3,
    distance: float = 2.0,
    setup: Optional[_Path] = None,
    noise_px: Optional[float] = None,
    groups: Optional[int] = None,
    seed: int = 1,
) -> Simulation:
    """Simulates measurements as `etalon simulate` does with the same seed (SI)."""

def shipped() -> list[str]:
    """The names of the robots shipped with etalon."""
