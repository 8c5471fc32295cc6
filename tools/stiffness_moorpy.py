#!/usr/bin/env python3
"""Generates solver/tests/data/stiffness_moorpy.json: free bodies on six catenary lines solved
with NREL MoorPy (solveEquilibrium), with MoorPy's analytic stiffness (getSystemStiffnessA) at
the equilibrium. The Rust tests solve the forward problem from the same lengths and compare the
pose and the 6x6 stiffness.

    pip install moorpy==1.3.0 && python3 tools/stiffness_moorpy.py > solver/tests/data/stiffness_moorpy.json

Lines hang in air: d_vol = 0 (no buoyancy), seabed far below (depth 2000 m), so MoorPy's
catenary is the same elastic catenary as feedtrack's. The body's reference point is its centre
of mass (rCG = 0), so the weight adds no rotational stiffness.
"""
import json
import math

import moorpy as mp
import numpy as np
from moorpy.helpers import rotationMatrix

G = 9.80665


def geometry(offset_deg=40.0, ring=6.5, anchor_z=-20.0):
    anchors, attach = [], []
    for k in range(6):
        az = math.radians(90 + 60 * k)
        s = 1 if k % 2 == 0 else -1
        azb = az + s * math.radians(offset_deg)
        anchors.append([300 * math.cos(az), 300 * math.sin(az), anchor_z])
        attach.append([ring * math.cos(azb), ring * math.sin(azb), 0.0])
    return anchors, attach


def build(mass, rho, ea, lengths, start_z):
    """A MoorPy system: the body on six lines, solved to equilibrium."""
    anchors, attach = geometry()
    ms = mp.System(depth=2000, g=G)
    ms.lineTypes["c"] = dict(name="c", d_vol=0.0, w=rho * G, m=rho, EA=ea, material="steel",
                             d_nom=0.04, MBL=1e7, Cd=1.2, CdAx=0.2, Ca=1, CaAx=0)
    ms.addBody(0, [0, 0, start_z, 0, 0, 0], m=mass, v=0)
    body = ms.bodyList[0]
    for a, b, l in zip(anchors, attach, lengths):
        ms.addPoint(1, a)
        ms.addPoint(1, [0, 0, 0])
        pid = len(ms.pointList)
        body.attachPoint(pid, b)
        ms.addLine(l, "c", pointA=pid - 1, pointB=pid)
    ms.initialize()
    ms.solveEquilibrium(tol=1e-10, maxIter=5000)
    return ms, body, anchors, attach


def case(name, mass, rho, ea, lengths, start_z):
    ms, body, anchors, attach = build(mass, rho, ea, lengths, start_z)
    r6 = body.r6
    rot = rotationMatrix(r6[3], r6[4], r6[5])
    k = ms.getSystemStiffnessA()
    return {
        "name": name, "mass_kg": mass, "gravity_m_s2": G, "weight_n_per_m": rho * G, "ea_n": ea,
        "anchors_m": anchors, "attachments_m": attach, "unstretched_lengths_m": lengths,
        "position_m": [float(x) for x in r6[:3]],
        "rotation_matrix": [[float(x) for x in row] for row in rot],
        "residual_wrench": [float(x) for x in body.getForces()],
        "stiffness": [[float(x) for x in row] for row in k],
    }


def main():
    cases = [
        case("fast-like, equal lengths", 30000.0, 9.0, 1.8e8, [320.0] * 6, -150.0),
        case("fast-like, tilted", 30000.0, 9.0, 1.8e8, [318.0, 322.0, 325.0, 321.0, 317.0, 319.0], -150.0),
        case("fast-like, off-centre", 30000.0, 9.0, 1.8e8, [300.0, 310.0, 335.0, 345.0, 335.0, 310.0], -150.0),
        case("heavy cables, light body", 690.0, 14.6 / G, 5e7, [321.0, 323.0, 320.0, 324.0, 322.0, 320.5], -150.0),
    ]
    print(json.dumps({"source": "MoorPy 1.3.0 System.solveEquilibrium + getSystemStiffnessA",
                      "cases": cases}, indent=1))


if __name__ == "__main__":
    main()
