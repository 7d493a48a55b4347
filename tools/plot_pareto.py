#!/usr/bin/python3
"""The gamma / tracking-error front from `rcgain pareto` (its pareto.json).

    tools/plot_pareto.py PARETO.json OUT_STEM      -> OUT_STEM.png and OUT_STEM.svg

Left: every simulated candidate (feasible: grey dots; breaking a torque limit or (40): light
crosses) and the verified front (numbered as in the JSON), certified gamma against the final-period
max tracking error. Right: each point's peak |u_i| / tau_max_i per joint. Needs matplotlib for
/usr/bin/python3 (Debian python3-matplotlib).
"""
import json
import math
import sys

import matplotlib

matplotlib.use("Agg")
matplotlib.rcParams["svg.hashsalt"] = "rcgain"  # reproducible SVG ids
import matplotlib.pyplot as plt  # noqa: E402


def finite(v):
    return v is not None and math.isfinite(v)


def main(argv):
    if len(argv) != 3:
        sys.stderr.write(__doc__)
        return 2
    with open(argv[1]) as f:
        j = json.load(f)
    pts = j["points"]
    cands = [c for c in j["candidates"] if finite(c["gamma"]) and finite(c["error"]) and c["error"] > 0]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 5), dpi=120, gridspec_kw={"width_ratios": [3, 2]})
    feas = [c for c in cands if c["feasible"]]
    infeas = [c for c in cands if not c["feasible"]]
    if infeas:
        ax.scatter([c["gamma"] for c in infeas], [c["error"] for c in infeas], marker="x", s=12, color="#e8b4b4",
                   label=f"infeasible candidates ({len(infeas)})")
    if feas:
        ax.scatter([c["gamma"] for c in feas], [c["error"] for c in feas], s=10, color="#a0a0a0",
                   label=f"feasible candidates ({len(feas)})")
    g = [p["gamma"] for p in pts]
    e = [p["final_period_max_error"] for p in pts]
    ok = [p["status"] == "certified" for p in pts]
    ax.step(g, e, where="post", color="#1f5fa8", linewidth=1.0)
    ax.scatter([x for x, o in zip(g, ok) if o], [y for y, o in zip(e, ok) if o], s=40, color="#1f5fa8", zorder=3,
               label="front: certified and verified")
    if not all(ok):
        ax.scatter([x for x, o in zip(g, ok) if not o], [y for y, o in zip(e, ok) if not o], s=60, marker="s",
                   facecolors="none", edgecolors="r", zorder=3, label="failed verification")
    for k, (x, y) in enumerate(zip(g, e)):
        ax.annotate(str(k + 1), (x, y), textcoords="offset points", xytext=(5, 4), fontsize=8)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("certified L2 gain gamma (52)-(53)")
    ax.set_ylabel("final-period max |q - q_d| (rad)")
    ax.set_title("gamma against tracking error")
    if pts:  # zoomed on the front; the candidates far from it are counted in the title
        x0, x1, y0, y1 = min(g) / 1.2, max(g) * 2.5, min(e) / 2, max(e) * 3
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        outside = sum(1 for c in cands if not (x0 <= c["gamma"] <= x1 and y0 <= c["error"] <= y1))
        if outside:
            ax.text(0.01, 0.01, f"{outside} candidates outside the view", transform=ax.transAxes, fontsize=7, color="#606060")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(True, which="both", alpha=0.25)
    n = len(pts[0]["torque_fraction"]) if pts else 0
    width = 0.8 / max(1, n)
    for i in range(n):
        bx.bar([k + 1 + (i - (n - 1) / 2) * width for k in range(len(pts))], [p["torque_fraction"][i] for p in pts], width,
               label=f"joint {i + 1}")
    bx.axhline(1.0, color="r", linewidth=0.8, linestyle="--", label="tau_max")
    bx.set_xlabel("front point")
    bx.set_ylabel("peak |u_i| / tau_max_i")
    bx.set_xticks(range(1, len(pts) + 1))
    bx.set_ylim(0, 1.15)
    bx.set_title("torque use")
    bx.legend(fontsize=8, loc="lower right")
    fig.suptitle(f"rcgain pareto: {len(pts)} points, {j['simulations']} simulations, {j['seconds']:.0f} s", fontsize=10)
    fig.tight_layout()
    for ext in ("png", "svg"):
        fig.savefig(f"{argv[2]}.{ext}", metadata={"Date": None} if ext == "svg" else None)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
