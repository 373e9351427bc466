"""etalon: geometric calibration of serial robots, from Python.

The Rust library's robots, kinematics and calibration workflow over numpy
arrays. ``calibrate`` is the library call ``etalon calibrate`` makes: the
same options (in SI), the same report, the same files byte for byte.

>>> import etalon
>>> puma = etalon.Robot.shipped("puma560")
>>> puma.fk([0, 0, 0, 0, 0, 0]).shape
(4, 4)
"""

from ._etalon import (
    Calibration,
    CalibrationError,
    Compensation,
    DataError,
    Error,
    Identification,
    InputError,
    Plan,
    Robot,
    RobotFileError,
    Simulation,
    UrdfError,
    WriteError,
    calibrate,
    compensate,
    identify,
    plan,
    shipped,
    simulate,
)

__all__ = [
    "Calibration",
    "CalibrationError",
    "Compensation",
    "DataError",
    "Error",
    "Identification",
    "InputError",
    "Plan",
    "Robot",
    "RobotFileError",
    "Simulation",
    "UrdfError",
    "WriteError",
    "calibrate",
    "compensate",
    "identify",
    "plan",
    "shipped",
    "simulate",
]
