"""A workspace map of the fast-like cabin, notebook style: solve the inverse problem on a
fine grid over the focal cap in one call, then plot the smallest cable-tension margin and
where a verdict is broken. Runs headless (MPLBACKEND=Agg) and writes workspace_map.png, or the
path given as the first argument.

    pip install ./python matplotlib && MPLBACKEND=Agg python3 python/examples/workspace_map.py
"""

import sys
import time

import matplotlib
import matplotlib.pyplot as plt
import numpy as np

import feedtrack as ft

# The cap: the feed on its focal sphere (radius R - f) up to the preset's zenith limit.
system = ft.system("fast-like")
reflector = system["reflector"]
focal_radius_m = reflector["radius_m"] * (1 - reflector["focal_ratio"])
zenith = np.radians(np.linspace(0, reflector["max_zenith_deg"], 41))
azimuth = np.radians(np.linspace(0, 360, 73))
z, a = np.meshgrid(zenith, azimuth, indexing="ij")
east, north = focal_radius_m * np.sin(z) * np.sin(a), focal_radius_m * np.sin(z) * np.cos(a)
positions = np.stack([east, north, -focal_radius_m * np.cos(z)], -1).reshape(-1, 3)

t0 = time.perf_counter()
answer = ft.inverse("fast-like", positions)
seconds = time.perf_counter() - t0
print(f"{len(positions)} poses solved in {seconds * 1e3:.0f} ms "
      f"({len(positions) / seconds / 1e3:.1f} k/s)")

# The smallest margin to either tension limit, over the six cables, kN.
lo, hi = np.array([c["tension_limits_n"] for c in system["cables"]]).T
margin = np.minimum(answer["tension_min_n"] - lo, hi - answer["tension_max_n"]).min(axis=1)
solved = np.isin(answer["status"], ["ok", "limits"])
margin = np.where(solved, margin / 1e3, np.nan).reshape(z.shape)
broken = (~answer["feasible"]).reshape(z.shape)
kinds = {k: int(answer["violations"][:, i].sum()) for i, k in enumerate(answer["violation_kinds"])}
print("poses with a verdict broken:", int(broken.sum()), kinds)

# Seen from above: azimuth from north (clockwise, east at 90°), radius the zenith angle.
fig, ax = plt.subplots(figsize=(7, 6.5), subplot_kw={"projection": "polar"})
ax.set_theta_zero_location("N")
ax.set_theta_direction(-1)
zen_deg = np.degrees(z)
mesh = ax.pcolormesh(a, zen_deg, margin, shading="nearest", cmap="RdYlBu")
ax.contour(a, zen_deg, broken.astype(float), levels=[0.5], colors="magenta", linewidths=1.5)
fig.colorbar(mesh, ax=ax, pad=0.1, label="smallest tension margin over the six cables, kN")
ax.set_title(f"fast-like: tension margin over the focal cap, radius = zenith angle (deg)\n"
             f"{len(positions)} poses in {seconds:.2f} s; magenta: where a verdict is broken",
             fontsize=10)
out = sys.argv[1] if len(sys.argv) > 1 else "workspace_map.png"
fig.savefig(out, dpi=110, bbox_inches="tight")
print("wrote", out, "with matplotlib", matplotlib.__version__)
