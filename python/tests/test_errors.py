"""Errors carry the API's code, message and field; a row the physics refuses is a status, not
an exception."""

import math

import numpy as np
import pytest

import feedtrack as ft


def raised(f, *a, **kw):
    with pytest.raises(ft.FeedtrackError) as e:
        f(*a, **kw)
    return e.value


@pytest.mark.parametrize("req", [
    {"preset": "fast-like"},
    {"preset": "fast-like", "pose": {"orientation": {}}},
    {"preset": "no-such", "pose": {"position_m": [0, 0, -160]}},
    {"preset": "fast-like", "pose": {"position_m": [0, 0, -160]}, "typo": 1},
    {"preset": "fast-like", "pose": {"position_m": [0, 0, -160],
                                     "orientation": {"quaternion_wxyz": [1, 0, 0, 0.5]}}},
])
def test_request_errors_are_the_command_lines(cli, req):
    e = raised(ft.request, "inverse", req)
    status, body = cli(["solve", "inverse"], req, ok=False)
    assert status == 1
    want = body["error"]
    assert (e.code, e.message, e.field) == (want["code"], want["message"], want.get("field"))
    assert e.detail == want
    assert str(e) == want["message"]


def test_nan_in_a_request_is_refused_by_the_parser():
    e = raised(ft.request, "inverse", {"preset": "fast-like", "pose": {"position_m": [0, 0, math.nan]}})
    assert e.code == "malformed_json"


def test_a_bad_row_is_named():
    pos = np.array([[0, 0, -161.67], [1, 0, -161.67], [2, 0, -161.67]], dtype=float)
    q = np.tile([1.0, 0, 0, 0], (3, 1))
    q[1] = [1, 0, 0, 0.5]
    e = raised(ft.inverse, "fast-like", pos, quaternions=q)
    assert (e.code, e.field) == ("invalid_input", "quaternions[1]")
    assert "unit quaternion" in e.message
    pos[2, 1] = math.inf
    e = raised(ft.inverse, "fast-like", pos)
    assert (e.code, e.field) == ("invalid_input", "positions[2]")
    v = np.zeros((3, 3))
    v[0, 2] = math.nan
    e = raised(ft.inverse, "fast-like", pos[:2], velocities=v[:2])
    assert (e.code, e.field) == ("invalid_input", "velocities[0]")


def test_shapes_and_sizes():
    e = raised(ft.inverse, "fast-like", np.zeros((4, 2)))
    assert (e.code, e.field) == ("invalid_input", "positions")
    e = raised(ft.inverse, "fast-like", np.zeros((4, 3)), velocities=np.zeros((3, 3)))
    assert e.field == "velocities"
    e = raised(ft.forward, "fast-like", np.full((2, 5), 320.0))
    assert (e.code, e.field) == ("invalid_input", "lengths")
    e = raised(ft.inverse, "fast-like", np.zeros((ft.MAX_POSES + 1, 3)))
    assert (e.code, e.field) == ("too_many_samples", "positions")
    e = raised(ft.inverse, "no-such", np.zeros((1, 3)))
    assert e.code == "not_found"
    e = raised(ft.forward, "fast-like", [[320.0] * 6], equilibria="some")
    assert e.field == "equilibria"


def test_a_system_error_names_its_field():
    s = ft.system("fast-like")
    s["cables"][2]["ea_n"] = -1.0
    e = raised(ft.inverse, s, [[0, 0, -161.67]])
    assert e.field is not None and e.field.startswith("system.cables[2]"), e.field


def test_a_refused_pose_is_a_status_with_its_message():
    pos = np.array([[0, 0, -161.67], [0, 0, 10.0], [0, 0, -150.0]])  # 10 m: above the anchors
    out = ft.inverse("fast-like", pos)
    assert out["status"][0] == "ok" and out["status"][2] in ("ok", "limits")
    assert out["status"][1] not in ("ok", "limits")
    assert set(out["errors"]) == {1}
    assert not out["feasible"][1]
    assert (out["unstretched_length_m"][1] == 0).all()
    # The message is the API's for that pose alone.
    e = raised(ft.request, "inverse", {"preset": "fast-like", "pose": {"position_m": [0, 0, 10.0]}})
    assert out["status"][1] == e.code
    assert out["errors"][1] == e.message
