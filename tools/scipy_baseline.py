#!/usr/bin/python3
"""The baseline rcgain's simulator is measured against: the paper case's closed loop
written the way a researcher would write it by hand in numpy, integrated by scipy's LSODA.

Independent of rcgain's code: the dynamics are a Newton-Euler recursion over the robot file's
standard DH frames, written here from the textbook (Craig, Introduction to Robotics, 6.5), M(q)
by unit accelerations; the controller is (11)-(13) of docs/method.md; Coulomb friction is smoothed,
tanh(qdot/eps), because LSODA cannot integrate the exact sign. It also runs `rcgain simulate`
on the same smoothed problem and prints the largest difference of q between the two over the
CSV's rows: the comparison is only meaningful if both solve the same equations.

Usage: tools/scipy_baseline.py [--case data/cases/paper.json] [--t-end 50] [--eps 1e-3]
                               [--rcgain build/rcgain] [--json OUT]
Needs Debian's python3-numpy and python3-scipy (/usr/bin/python3).
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.integrate import solve_ivp


def load(path):
    with open(path) as f:
        return json.load(f)


class Arm:
    """Standard-DH serial arm: frames, links, payload, as rcgain's robot JSON states them."""

    def __init__(self, robot):
        if robot.get("convention", "standard-dh") != "standard-dh":
            raise SystemExit("scipy_baseline.py: only standard-DH robot files")
        self.g = tuple(float(v) for v in robot.get("gravity", [0, 0, -9.81]))
        self.dh, self.m, self.c, self.I = [], [], [], []
        for j in robot["joints"]:
            d = j["dh"]
            self.dh.append((d.get("d", 0.0), d.get("a", 0.0), d.get("alpha", 0.0), d.get("offset", 0.0)))
            ln = j["link"]
            self.m.append(ln["mass"])
            self.c.append(tuple(float(v) for v in ln["com"]))
            t = ln["inertia"]
            self.I.append(((t["xx"], t["xy"], t["xz"]), (t["xy"], t["yy"], t["yz"]), (t["xz"], t["yz"], t["zz"])))
            if j.get("motor"):
                raise SystemExit("scipy_baseline.py: motor inertia is not modelled here")
        p = robot.get("payload", {})
        self.mp = p.get("mass", 0.0)
        self.cp = tuple(float(v) for v in p.get("com", [0, 0, 0]))
        self.n = len(self.dh)

    # Plain floats and tuples: for 3-vectors they are several times faster than numpy arrays,
    # which is how one writes such a loop when speed matters.
    def frames(self, q):
        """World rotation R_i (rows) and origin p_i of frames 0..n (frame 0 the base)."""
        R = [((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))]
        p = [(0.0, 0.0, 0.0)]
        for i, (d, a, al, off) in enumerate(self.dh):
            th = q[i] + off
            ct, st, ca, sa = math.cos(th), math.sin(th), math.cos(al), math.sin(al)
            Ri = ((ct, -st * ca, st * sa), (st, ct * ca, -ct * sa), (0.0, sa, ca))
            Rp = R[-1]
            R.append(tuple(tuple(sum(Rp[r][k] * Ri[k][c] for k in range(3)) for c in range(3)) for r in range(3)))
            loc = (a * ct, a * st, d)
            p.append(add(p[-1], matvec(Rp, loc)))
        return R, p

    def dynamics(self, q, qd):
        """M(q) from the bodies' Jacobians, M = sum m J_v^T J_v + J_w^T I J_w, and h = C(q, qd)qd + g(q)
        from the Newton-Euler recursion with qdd = 0, in world coordinates."""
        n = self.n
        R, p = self.frames(q)
        z = [(R[i][0][2], R[i][1][2], R[i][2][2]) for i in range(n)]
        M = [[0.0] * n for _ in range(n)]
        w = wd = (0.0, 0.0, 0.0)
        a = scale(-1.0, self.g)  # the base accelerates against gravity
        F, N = [], []
        for i in range(n):
            Ri = R[i + 1]
            rc = matvec(Ri, self.c[i])
            bodies = [(self.m[i], add(p[i + 1], rc), world_inertia(Ri, self.I[i]))]
            if i == n - 1 and self.mp:
                bodies.append((self.mp, add(p[n], matvec(Ri, self.cp)), None))
            for m, c, I in bodies:
                Jv = [cross(z[j], sub(c, p[j])) for j in range(i + 1)]
                Iz = [matvec(I, z[j]) for j in range(i + 1)] if I else None
                for j in range(i + 1):
                    for k in range(j, i + 1):
                        v = m * dot(Jv[j], Jv[k]) + (dot(z[j], Iz[k]) if I else 0.0)
                        M[j][k] += v
                        if k != j:
                            M[k][j] += v
            # Newton-Euler, forward: link velocities and accelerations (qdd = 0)
            zq = scale(qd[i], z[i])
            wd = add(wd, cross(w, zq))
            w = add(w, zq)
            r = sub(p[i + 1], p[i])
            a = add(a, add(cross(wd, r), cross(w, cross(w, r))))
            Fi = Ni = (0.0, 0.0, 0.0)
            for m, c, I in bodies:
                rb = sub(c, p[i + 1])
                ab = add(a, add(cross(wd, rb), cross(w, cross(w, rb))))
                mab = scale(m, ab)
                Fi = add(Fi, mab)
                Ni = add(Ni, cross(rb, mab))
                if I:
                    Ni = add(Ni, add(matvec(I, wd), cross(w, matvec(I, w))))
            F.append(Fi)
            N.append(Ni)  # about p_{i+1}
        h = np.zeros(n)
        f = m = (0.0, 0.0, 0.0)
        for i in reversed(range(n)):
            # moment about p_i (on joint i's axis) of everything outboard of joint i
            r = sub(p[i + 1], p[i])
            m = add(add(N[i], m), cross(r, add(F[i], f)))
            f = add(F[i], f)
            h[i] = dot(m, z[i])
        return np.array(M), h


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def scale(s, a):
    return (s * a[0], s * a[1], s * a[2])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def matvec(A, v):
    return (dot(A[0], v), dot(A[1], v), dot(A[2], v))


def world_inertia(R, I):
    """R I R^T for a rotation R (rows) and an inertia I (rows)."""
    RI = [matvec(((I[0][0], I[1][0], I[2][0]), (I[0][1], I[1][1], I[2][1]), (I[0][2], I[1][2], I[2][2])), R[r])
          for r in range(3)]  # row r of R I
    return tuple(tuple(dot(RI[r], R[c]) for c in range(3)) for r in range(3))


class Reference:
    def __init__(self, ref, n):
        self.w = ref["omega"] if "omega" in ref else 2 * math.pi / ref["period"]
        self.a0 = np.zeros(n)
        self.terms = []  # (joint, k, cos coefficient, sin coefficient)
        if "terms" in ref:
            for t in ref["terms"]:
                A, ph = t["amplitude"], t.get("phase", 0.0)
                self.terms.append((t["joint"] - 1, t["k"], A * math.sin(ph), A * math.cos(ph)))
        else:
            self.a0 = np.array(ref.get("a0", [0] * n), float)
            for h in ref["harmonics"]:
                for i in range(n):
                    self.terms.append((i, h["k"], h["a"][i], h["b"][i]))
        self.n = n

    def __call__(self, t):
        q, v, acc = self.a0.copy(), np.zeros(self.n), np.zeros(self.n)
        for i, k, a, b in self.terms:
            kw = k * self.w
            c, s = math.cos(kw * t), math.sin(kw * t)
            q[i] += a * c + b * s
            v[i] += kw * (b * c - a * s)
            acc[i] -= kw * kw * (a * c + b * s)
        return q, v, acc


def diag(v, n):
    return np.full(n, float(v)) if np.isscalar(v) else np.array(v, float)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap.add_argument("--case", default=os.path.join(root, "data/cases/paper.json"))
    ap.add_argument("--t-end", type=float, default=50.0)
    ap.add_argument("--eps", type=float, default=1e-3, help="friction smoothing tanh(qdot/eps)")
    ap.add_argument("--rcgain", default=os.path.join(root, "build/rcgain"))
    ap.add_argument("--json", help="write the measurements here")
    args = ap.parse_args()

    case = load(args.case)
    base = os.path.dirname(os.path.abspath(args.case))
    arm = Arm(load(os.path.join(base, case["robot"])))
    n = arm.n
    ref = Reference(case["reference"], n)
    g = case["gains"]
    N, alpha, kd1 = g["N"], g["alpha"], g["kD1"]
    Kp, Kd, KI = diag(g["Kp"], n), diag(g["Kd"], n), diag(g["KI"], n)
    Q = np.array([diag(g["Q"], n)] * N) if np.isscalar(g["Q"]) or not isinstance(g["Q"][0], list) \
        else np.array(g["Q"], float)
    fr = case["simulation"]["friction"]
    Fv, Fc = diag(fr["viscous"], n), diag(fr["coulomb"], n)
    kw2 = np.array([((k + 1) * ref.w) ** 2 for k in range(N)])
    rtol, atol = case["simulation"].get("rtol", 1e-6), case["simulation"].get("atol", 1e-8)

    def rhs(t, x):
        q, qd, z0 = x[:n], x[n:2 * n], x[2 * n:3 * n]
        z = x[3 * n:3 * n + N * n].reshape(N, n)
        zd = x[3 * n + N * n:].reshape(N, n)
        qr, vr, _ = ref(t)
        e, ed = q - qr, qd - vr
        u = -Kp * e - Kd * ed - kd1 * np.linalg.norm(ed) * ed - KI * z0 - (Q * zd).sum(axis=0)
        d = -Fv * qd - Fc * np.tanh(qd / args.eps)
        M, h = arm.dynamics(q, qd)
        qdd = np.linalg.solve(M, u + d - h)
        w = ed + alpha * e
        zdd = -kw2[:, None] * z + Q * w[None, :]
        return np.concatenate([qd, qdd, w, zd.ravel(), zdd.ravel()])

    q0, _, _ = ref(0.0)
    x0 = np.concatenate([q0, np.zeros(n), np.zeros(n), np.zeros(2 * N * n)])
    period = 2 * math.pi / ref.w
    t_eval = np.arange(0, args.t_end + 1e-12, period / 1000)
    start = time.perf_counter()
    sol = solve_ivp(rhs, (0, args.t_end), x0, method="LSODA", rtol=rtol, atol=atol, t_eval=t_eval)
    seconds = time.perf_counter() - start
    if sol.status != 0:
        raise SystemExit("scipy_baseline.py: LSODA failed: " + sol.message)
    out = {"case": os.path.relpath(args.case, root), "t_end": args.t_end, "friction_smoothing": args.eps,
           "method": "scipy solve_ivp LSODA", "rtol": rtol, "atol": atol, "seconds": seconds, "nfev": int(sol.nfev),
           "scipy": __import__("scipy").__version__, "numpy": np.__version__}

    # the same problem in rcgain: the smoothed friction, the same tolerances, q compared row by row
    with tempfile.TemporaryDirectory() as tmp:
        csv_path = os.path.join(tmp, "run.csv")
        start = time.perf_counter()
        subprocess.run([args.rcgain, "simulate", args.case, "--t-end", str(args.t_end), "--friction-smoothing",
                        str(args.eps), "--rate", "0", "--csv", csv_path, "--samples", "2000", "--quiet"],
                       check=True, stdout=subprocess.DEVNULL)
        out["rcgain_process_seconds_smoothed"] = time.perf_counter() - start
        with open(csv_path) as f:
            rows = list(csv.DictReader(f))
    diff = 0.0
    for row in rows:
        t = float(row["t"])
        k = int(round(t / (period / 1000)))
        if k >= len(sol.t) or abs(sol.t[k] - t) > 1e-9:
            continue
        for i in range(n):
            diff = max(diff, abs(float(row["q%d" % (i + 1)]) - sol.y[i, k]))
    out["max_q_difference_vs_rcgain"] = diff
    out["rows_compared"] = len(rows)
    text = json.dumps(out, indent=2)
    if args.json:
        with open(args.json + ".tmp", "w") as f:
            f.write(text + "\n")
        os.replace(args.json + ".tmp", args.json)
    print(text)


if __name__ == "__main__":
    sys.exit(main())
