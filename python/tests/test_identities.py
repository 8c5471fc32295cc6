"""Physical and numerical identities of the batch functions: forward ∘ inverse = identity,
the warm (pieces on every core) answers are the cold per-pose answers, every number finite."""

import numpy as np

import feedtrack as ft

FOCAL_RADIUS_M = 161.67


def cap(n_zenith, n_azimuth, max_zenith_deg):
    """Poses on the focal sphere, raster ordered (zenith rows of azimuths)."""
    zen = np.radians(np.linspace(0.5, max_zenith_deg, n_zenith))
    az = np.radians(np.linspace(0, 360, n_azimuth, endpoint=False))
    z, a = np.meshgrid(zen, az, indexing="ij")
    r = FOCAL_RADIUS_M
    return np.stack([r * np.sin(z) * np.sin(a), r * np.sin(z) * np.cos(a), -r * np.cos(z)],
                    -1).reshape(-1, 3)


def test_forward_of_inverse_is_the_pose():
    pos = cap(4, 6, 30.0)
    inv = ft.inverse("fast-like", pos)
    assert (inv["status"] != "infeasible").all()
    fwd = ft.forward("fast-like", inv["unstretched_length_m"])
    assert list(fwd["status"]) == list(inv["status"])
    np.testing.assert_allclose(fwd["position_m"], pos, atol=1e-6)
    np.testing.assert_allclose(fwd["quaternion_wxyz"], np.tile([1.0, 0, 0, 0], (len(pos), 1)),
                               atol=1e-8)
    np.testing.assert_allclose(fwd["tension_anchor_n"], inv["tension_anchor_n"], rtol=1e-7)


def test_paper_point_mass_round_trip():
    pos = np.array([[0.0, 0.0, 0.0], [10.0, 0.0, -5.0], [-20.0, 15.0, 5.0]])
    inv = ft.inverse("paper-3-cable", pos)
    assert (inv["status"] == "ok").all(), inv["errors"]
    fwd = ft.forward("paper-3-cable", inv["unstretched_length_m"])
    np.testing.assert_allclose(fwd["position_m"], pos, atol=1e-6)


def test_warm_pieces_are_the_cold_answers():
    # Scattered poses (not a path): each warm solve starts from an unrelated pose, yet must
    # find the same (taut) equilibrium that the API's cold search gives.
    rng = np.random.default_rng(7)
    pos = cap(6, 12, 36.0)[rng.permutation(72)][:48]
    warm = ft.inverse("fast-like", pos)
    cold = ft.inverse("fast-like", pos, warm=False)
    assert list(warm["status"]) == list(cold["status"])
    for k in ("unstretched_length_m", "tension_anchor_n", "tension_min_n"):
        np.testing.assert_allclose(warm[k], cold[k], rtol=1e-9, err_msg=k)
    np.testing.assert_array_equal(warm["violations"], cold["violations"])


def test_rows_are_in_order_and_independent_of_the_batch():
    pos = cap(5, 40, 35.0)
    whole = ft.inverse("fast-like", pos)
    for i in (0, 17, 199):
        one = ft.inverse("fast-like", pos[i])
        np.testing.assert_allclose(whole["unstretched_length_m"][i],
                                   one["unstretched_length_m"][0], rtol=1e-9)


def test_unjudged_rows_are_the_judged_ones():
    pos = cap(5, 30, 30.0)
    judged = ft.inverse("fast-like", pos)
    bare = ft.inverse("fast-like", pos, verdicts=False)
    assert "feasible" not in bare and "violations" not in bare
    assert (bare["status"] == "solved").all()
    for k in ("unstretched_length_m", "tension_anchor_n", "anchor_azimuth_deg", "residual_n"):
        np.testing.assert_array_equal(bare[k], judged[k], err_msg=k)


def test_every_number_is_finite():
    pos = cap(5, 24, 40.0)
    for out in (ft.inverse("fast-like", pos), ft.forward("fast-like", np.full((5, 6), 321.0))):
        for k, v in out.items():
            if isinstance(v, np.ndarray) and v.dtype.kind == "f":
                assert np.isfinite(v).all(), k
