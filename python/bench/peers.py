"""`Robot.fk` on 100,000 PUMA 560 configurations against Pinocchio's Python
bindings and roboticstoolbox's `fkine`, same run, same kinematics (each
peer's poses are checked against etalon's first). Needs `pip install pin
roboticstoolbox-python` beside etalon; best of 5 (the peers: of 3, on a
tenth of the configurations, scaled, as they pay a Python call per pose).

    python python/bench/peers.py
"""


import numpy as np

import etalon
from timing import best

robot = etalon.Robot.shipped("puma560")
lo, hi = robot.limits.T
Q = np.random.default_rng(1).uniform(lo, hi, size=(100_000, 6))  # degrees
Qr = np.deg2rad(Q)
table = [  # alpha (deg), d, theta (deg), r: robots/puma560.yaml
    (0, 0, 0, 0),
    (-90, 0, 0, 0),
    (0, 0.4318, 0, 0.15005),
    (-90, 0.0203, 0, 0.4318),
    (90, 0, 0, 0),
    (-90, 0, 0, 0),
]



ours = best(lambda: robot.fk(Q), 5) / len(Q)
print(f"etalon Robot.fk            {ours * 1e9:8.1f} ns per pose")
expected = robot.fk(Q[:1000])

try:
    import pinocchio as pin

    model = pin.Model()
    parent, post = 0, pin.SE3.Identity()
    for k, (alpha, d, theta, r) in enumerate(table):
        # Modified DH: Rx(alpha) Tx(d) Rz(theta + q) Tz(r); Rz(theta) Tz(r) goes to the next placement.
        pre = pin.SE3(pin.utils.rotate("x", np.deg2rad(alpha)), np.array([d, 0, 0]))
        parent = model.addJoint(parent, pin.JointModelRZ(), post * pre, f"j{k + 1}")
        post = pin.SE3(pin.utils.rotate("z", np.deg2rad(theta)), np.array([0, 0, r]))
    tool = model.addFrame(pin.Frame("tool", parent, 0, post, pin.FrameType.OP_FRAME))
    data = model.createData()

    def pinocchio_fk(qs):
        out = np.empty((len(qs), 4, 4))
        for i, q in enumerate(qs):
            pin.forwardKinematics(model, data, q)
            out[i] = pin.updateFramePlacement(model, data, tool).homogeneous
        return out

    assert np.abs(pinocchio_fk(Qr[:1000]) - expected).max() < 1e-12
    t = best(lambda: pinocchio_fk(Qr[:10_000]), 3) / 10_000
    print(f"Pinocchio {pin.__version__} per pose     {t * 1e9:8.1f} ns per pose ({t / ours:.0f}x)")
except ImportError:
    print("Pinocchio: not installed (pip install pin)")

try:
    import roboticstoolbox as rtb

    links = [rtb.RevoluteMDH(alpha=np.deg2rad(a), a=d, offset=np.deg2rad(th), d=r) for a, d, th, r in table]
    arm = rtb.DHRobot(links)
    assert np.abs(np.array([arm.fkine(q).A for q in Qr[:1000]]) - expected).max() < 1e-12
    t = best(lambda: arm.fkine(Qr[:10_000]), 3) / 10_000
    print(f"roboticstoolbox fkine(Q)   {t * 1e9:8.1f} ns per pose ({t / ours:.0f}x)")
except ImportError:
    print("roboticstoolbox: not installed (pip install roboticstoolbox-python)")
