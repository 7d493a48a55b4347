#!/usr/bin/python3
"""Plots from `rcgain simulate --csv` files (PNG and SVG).

    tools/plot_sim.py tracking RUN.csv OUT_STEM                q_i and q_d,i against t (paper Fig. 2)
    tools/plot_sim.py errors OUT_STEM TITLE LABEL=RUN.csv ...  ||q - q_d|| against t, log scale
                                                               (paper Figs. 3a, 3b, 4)
Needs matplotlib for /usr/bin/python3 (Debian python3-matplotlib).
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
matplotlib.rcParams["svg.hashsalt"] = "rcgain"  # reproducible SVG ids
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def load(path):
    with open(path) as f:
        rows = list(csv.reader(f))
    head, data = rows[0], np.array([[float(v) for v in r] for r in rows[1:]])
    return {h: data[:, k] for k, h in enumerate(head)}


def joints(d):
    return sorted(int(k[1:]) for k in d if k.startswith("q") and k[1:].isdigit())


def save(fig, stem):
    fig.tight_layout()
    for ext in ("png", "svg"):
        fig.savefig(f"{stem}.{ext}", metadata={"Date": None} if ext == "svg" else None)
    plt.close(fig)


def tracking(path, stem):
    d = load(path)
    fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    for i in joints(d):
        (line,) = ax.plot(d["t"], d[f"q{i}"], lw=1.0, label=f"q{i}")
        ax.plot(d["t"], d[f"q_ref{i}"], "--", lw=1.0, color=line.get_color(), label=f"q_d{i}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("joint angle [rad]")
    ax.set_title("Joint trajectories and reference (repetitive controller)")
    ax.legend(ncol=3, fontsize=8)
    save(fig, stem)


def errors(stem, title, runs):
    fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    for spec in runs:
        label, path = spec.rsplit("=", 1)
        d = load(path)
        e = np.sqrt(sum(d[f"e{i}"] ** 2 for i in joints(d)))
        ax.semilogy(d["t"], np.maximum(e, 1e-12), lw=0.9, label=label)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("||q - q_d|| [rad]")
    ax.set_title(title)
    ax.legend(fontsize=8)
    ax.grid(True, which="both", lw=0.3)
    save(fig, stem)


def main(argv):
    if len(argv) >= 4 and argv[1] == "tracking":
        tracking(argv[2], argv[3])
    elif len(argv) >= 5 and argv[1] == "errors":
        errors(argv[2], argv[3], argv[4:])
    else:
        sys.stderr.write(__doc__)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
