"""The package answers as the command line does: every README example request through
`feedtrack.request` and the op's own function, against `feedtrack solve <op>` (same JSON)."""

import numpy as np
import pytest

import feedtrack as ft
from conftest import example

SOLVE = [
    ("cable", "cable.json"),
    ("inverse", "inverse-zenith.json"),
    ("inverse", "inverse-tilted.json"),
    ("forward", "forward.json"),
    ("forward", "forward-paper.json"),
    ("forward", "forward-all.json"),
    ("modes", "modes.json"),
    ("trajectory", "trajectory-circle.json"),
    ("trajectory", "trajectory-focal-arc.json"),
    ("trajectory", "trajectory-track.json"),
    ("simulate", "simulate.json"),
]


@pytest.mark.parametrize("op,name", SOLVE)
def test_request_is_the_command_line(cli, op, name):
    req = example(name)
    assert ft.request(op, req) == cli(["solve", op], req)


def test_plan_is_the_command_line(cli):
    req = example("plan.json")
    assert ft.plan(req) == cli(["plan"], req)


CABLE_FIELDS = [
    "unstretched_length_m", "horizontal_tension_n", "vertical_force_body_n",
    "vertical_force_anchor_n", "anchor_azimuth_deg", "tension_body_n", "tension_anchor_n",
    "tension_max_n", "tension_min_n",
]


def table(answer, field):
    return np.array([c[field] for c in answer["cables"]])


@pytest.mark.parametrize("name", ["inverse-zenith.json", "inverse-tilted.json"])
def test_inverse_arrays_are_the_command_line(cli, name):
    req = example(name)
    want = cli(["solve", "inverse"], req)
    pose = req["pose"]
    o = pose.get("orientation")
    q = None
    if o is not None:
        # The CLI's answer carries the quaternion of whatever orientation form was asked.
        q = [want["pose"]["orientation"]["quaternion_wxyz"]]
    motion = req.get("motion", {})
    v = [motion["velocity_m_s"]] if "velocity_m_s" in motion else None
    got = ft.inverse(req["preset"], [pose["position_m"]], quaternions=q, velocities=v)
    fields = CABLE_FIELDS + (["length_rate_m_s"] if v else [])
    for f in fields:
        np.testing.assert_allclose(got[f][0], table(want, f), rtol=1e-12, atol=1e-9, err_msg=f)
    assert got["feasible"][0] == want["feasible"]
    kinds = {v["kind"] for v in want["violations"]}
    assert {k for k, v in zip(got["violation_kinds"], got["violations"][0]) if v} == kinds
    assert got["status"][0] == ("ok" if want["feasible"] else "limits")


def test_inverse_with_motion_has_the_command_lines_winch_speeds(cli):
    req = {"preset": "fast-like", "pose": {"position_m": [3.0, -2.0, -161.0]},
           "motion": {"velocity_m_s": [0.01, 0.02, 0.0], "acceleration_m_s2": [0.001, 0, 0]}}
    want = cli(["solve", "inverse"], req)
    got = ft.inverse("fast-like", [[3.0, -2.0, -161.0]], velocities=[[0.01, 0.02, 0.0]],
                     accelerations=[[0.001, 0, 0]])
    np.testing.assert_allclose(got["length_rate_m_s"][0], table(want, "length_rate_m_s"),
                               rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(got["tension_anchor_n"][0], table(want, "tension_anchor_n"),
                               rtol=1e-12)


@pytest.mark.parametrize("name", ["forward.json", "forward-paper.json"])
def test_forward_arrays_are_the_command_line(cli, name):
    req = example(name)
    want = cli(["solve", "forward"], req)
    got = ft.forward(req["preset"], [req["unstretched_lengths_m"]],
                     initial_pose=req.get("initial_pose"))
    np.testing.assert_allclose(got["position_m"][0], want["pose"]["position_m"], rtol=1e-12,
                               atol=1e-12)
    np.testing.assert_allclose(got["quaternion_wxyz"][0],
                               want["pose"]["orientation"]["quaternion_wxyz"], atol=1e-12)
    for f in CABLE_FIELDS:
        np.testing.assert_allclose(got[f][0], table(want, f), rtol=1e-12, atol=1e-9, err_msg=f)
    assert got["feasible"][0] == want["feasible"]


def test_forward_all_is_the_command_line(cli):
    req = example("forward-all.json")
    got = ft.forward(req["preset"], [req["unstretched_lengths_m"]], equilibria="all")
    assert got == [cli(["solve", "forward"], req)]


def test_modes_function_is_the_command_line(cli):
    req = example("modes.json")
    want = cli(["solve", "modes"], req)
    got = ft.modes(req["preset"], req["pose"], load=req["load"])
    np.testing.assert_array_equal(got["stiffness"], np.array(want["stiffness"]))
    got["stiffness"] = want["stiffness"]
    got["mass_matrix"] = want["mass_matrix"]
    assert got == want
    q = ft.modes("fast-like", [0, 0, -161.67], cable_model="quasi_static")
    assert q == cli(["solve", "modes"], {"preset": "fast-like", "pose": {
        "position_m": [0, 0, -161.67]}, "cable_model": "quasi_static"}) | {
        "stiffness": q["stiffness"], "mass_matrix": q["mass_matrix"]}


def test_trajectory_columns_are_the_samples(cli):
    req = example("trajectory-circle.json")
    want = cli(["solve", "trajectory"], req)
    got = ft.trajectory(req["preset"], req["trajectory"],
                        **{k: v for k, v in req.items() if k not in ("preset", "trajectory")})
    cols = got.pop("columns")
    assert got == want
    n = len(want["samples"])
    assert cols["t_s"].shape == (n,)
    lengths = np.array([[c["unstretched_length_m"] for c in s["cables"]] for s in want["samples"]])
    np.testing.assert_array_equal(cols["cables.unstretched_length_m"], lengths)
    rates = np.array([[c["length_rate_m_s"] for c in s["cables"]] for s in want["samples"]])
    np.testing.assert_array_equal(cols["cables.length_rate_m_s"], rates)
    assert list(cols["status"]) == [s["status"] for s in want["samples"]]


def test_simulate_columns(cli):
    req = example("simulate.json")
    got = ft.simulate(req)
    cols = got.pop("columns")
    want = cli(["solve", "simulate"], req)
    assert got == want
    n = want["summary"]["sample_count"]
    assert cols["t_s"].shape == (n,)
    assert cols["pose.position_m"].shape == (n, 3)
    assert cols["cables.tension_body_n"].shape == (n, 6)
    np.testing.assert_array_equal(cols["pose.position_m"][-1],
                                  want["samples"][-1]["pose"]["position_m"])


def test_presets_and_catalogue(cli):
    names = [p["name"] for p in ft.presets()]
    assert names == ["paper-3-cable", "fast-like"]
    assert ft.preset("fast-like") == cli(["presets", "fast-like"], None)
    assert ft.system("fast-like") == ft.preset("fast-like")["system"]
    cat = ft.catalogue()
    assert {"name", "ra_deg", "dec_deg"} <= set(cat[0])
    assert any(c["name"] == "Crab" for c in cat) or len(cat) > 3
