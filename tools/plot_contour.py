#!/usr/bin/python3
"""Contour lines of gamma(alpha, lambda_min(Kd)) from `rcgain contour --json` (the paper's Fig. 1).

    tools/plot_contour.py CONTOUR.json OUT_STEM      -> OUT_STEM.png and OUT_STEM.svg

Labelled contour lines at the tool's levels, the certified region shaded, the case's design point
marked. Needs matplotlib for /usr/bin/python3 (Debian python3-matplotlib).
"""
import json
import sys

import matplotlib

matplotlib.use("Agg")
matplotlib.rcParams["svg.hashsalt"] = "rcgain"  # reproducible SVG ids
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    with open(argv[1]) as f:
        j = json.load(f)
    alpha = np.array(j["alpha"])
    kd = np.array(j["kd"])
    gamma = np.array([[np.nan if v is None else v for v in row] for row in j["gamma"]])  # [alpha][kd]
    G = gamma.T  # rows: kd, columns: alpha
    A, K = np.meshgrid(alpha, kd)
    fig, ax = plt.subplots(figsize=(7, 5), dpi=120)
    certified = np.isfinite(G)
    ax.contourf(A, K, certified.astype(float), levels=[0.5, 1.5], colors=["#dbeaf7"])
    levels = [lv for lv in j["levels"] if np.nanmin(G) < lv < np.nanmax(G)] if certified.any() else []
    if levels:
        cs = ax.contour(A, K, np.where(certified, G, np.nan), levels=levels, colors="k", linewidths=0.8)
        ax.clabel(cs, fmt=lambda v: f"{v:g}", fontsize=8)
    dp = j["design_point"]
    label = f"design point (gamma = {dp['gamma']:.4g})" if dp["gamma"] is not None else "design point (not certified)"
    ax.plot([dp["alpha"]], [dp["kd"]], "r*", markersize=12, label=label)
    ax.set_xlabel("alpha [1/s]")
    ax.set_ylabel("lambda_min(Kd) [N m s]")
    ax.set_title(f"L2 gain gamma, lambda_min(Kp) = {j['lambda_min_Kp']:g}, constants: {j['constants_source']}"
                 "\n(shaded: conditions (38)-(40) hold)")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    for ext in ("png", "svg"):
        fig.savefig(f"{argv[2]}.{ext}", metadata={"Date": None} if ext == "svg" else None)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
