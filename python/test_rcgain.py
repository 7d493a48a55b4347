"""Tests of the Python module against known values (run by ctest with /usr/bin/python3)."""
import math
import os
import sys

import rcgain

DATA = sys.argv[1]
robot = rcgain.load_robot(os.path.join(DATA, "robots/paper-3dof.json"))
assert robot.dof == 3 and robot.name == "paper-3dof"
assert robot.coulomb == [0.0, 0.0, 0.0] and robot.viscous == [0.0, 0.0, 0.0], (robot.coulomb, robot.viscous)
d = rcgain.dynamics(robot, [0.1, 0.2, 0.3], [1.0, -1.0, 0.5])
m3, l3, m = 4.8, 0.4331, 0.5
assert abs(d["M"][2][2] - (m3 * l3 * l3 / 3 + m * l3 * l3)) < 1e-13, d["M"]
assert abs(d["g"][0]) < 1e-13
b = rcgain.bounds(robot, 1e-5, lambda_min_tol=1e-5, form="paper")
kg = 3 * 9.8 * (17.4 * 0.4318 / 2 + 5.3 * 0.4318 + 4.8 * 0.4331 / 2 + 0.5 * 0.4331)  # closed form, test_bounds.cpp
assert kg <= b["kg"]["upper"] <= kg * (1 + 1e-5), (kg, b["kg"])
assert b["kg"]["upper"] >= b["kg"]["attained"]
assert b["lambda_min_M"]["lower"] > 0
assert b["kg"]["form"] == "paper"
# the same robot in x = S^-1 q with S = 2 I: kg (two indices) is four times, kM (three) eight times
b2 = rcgain.bounds(robot, 1e-5, form="paper", scale=[2.0, 2.0, 2.0])
assert abs(b2["kg"]["upper"] - 4 * b["kg"]["upper"]) < 1e-9 * b2["kg"]["upper"], (b2["kg"], b["kg"])
assert abs(b2["kM"]["upper"] - 8 * b["kM"]["upper"]) < 1e-9 * b2["kM"]["upper"], (b2["kM"], b["kM"])
for bad_scale in ([1.0, 2.0], [1.0, -1.0, 1.0]):
    try:
        rcgain.bounds(robot, 1e-3, scale=bad_scale)
        raise SystemExit("scale %s accepted" % bad_scale)
    except ValueError as e:
        assert "scale" in str(e) or "positive" in str(e), str(e)
bn = rcgain.bounds(robot, 1e-5)  # the norm form, the default: ||dg/dq||_F, 74.66 against the paper's 214.65
assert bn["kg"]["form"] == "norm" and "Frobenius" in bn["kg"]["definition"]
assert 74.6 < bn["kg"]["attained"] <= bn["kg"]["upper"] <= bn["kg"]["attained"] * (1 + 1e-5) < 0.35 * kg, bn["kg"]
try:
    rcgain.bounds(robot, form="spectral")
    raise SystemExit("no error for form='spectral'")
except ValueError as e:
    assert "form" in str(e), str(e)
bd = rcgain.bounds(robot, 1e-5, method="dynamics", form="paper")  # the independent search agrees
assert kg <= bd["kg"]["upper"] <= kg * (1 + 1e-5), (kg, bd["kg"])
# bad options are refused at once (tol = 0 or NaN used to search forever)
for kw in ({"tol": 0.0}, {"tol": float("nan")}, {"tol": 1e-300}, {"max_seconds": float("nan")}, {"max_seconds": -1.0},
           {"lambda_min_tol": -1.0}, {"lambda_min_tol": 2.0}, {"lambda_min_tol": float("nan")}):
    try:
        rcgain.bounds(robot, **kw)
        raise SystemExit("no error for " + str(kw))
    except ValueError as e:
        assert ("tol" in str(e) or "max_seconds" in str(e)), str(e)
case = os.path.join(DATA, "cases/paper.json")
c = rcgain.certify(case, "reported")
assert c["certified"] and abs(c["gamma"] - 0.040033) < 1e-6, c["gamma"]
# a case that names its bounds file (the bundled arms') is certified from it, not by a new search
cp = rcgain.certify(os.path.join(DATA, "cases/panda.json"))
assert cp["bounds"]["file"].endswith("bounds/panda.json"), cp["bounds"]
import json
import tempfile
with open(os.path.join(DATA, "bounds/panda.json")) as f:
    assert cp["constants"]["kg"]["value"] == json.load(f)["constants"]["kg"]["upper"], cp["constants"]["kg"]
assert rcgain.certify(case)["bounds"]["file"] is None
s = rcgain.simulate(case, "pid")
assert s["status"] == "completed" and s["final_period_max_error"] > 1e-3
s5 = rcgain.simulate(case, "pid", integrator="dopri5")
assert s5["integrator"] == "dopri5" and s["integrator"] == "rosw"
assert abs(s5["final_period_max_error"] - s["final_period_max_error"]) < 1e-5, (s5["final_period_max_error"], s["final_period_max_error"])
for bad in ({"controller": "pdi"}, {"friction": "maybe"}, {"integrator": "euler"}):
    try:
        rcgain.simulate(case, **bad)
        raise SystemExit("no error for " + str(bad))
    except ValueError as e:
        assert list(bad.values())[0] in str(e), str(e)
try:
    rcgain.load_robot("/nonexistent.json")
    raise SystemExit("no error for a missing file")
except ValueError as e:
    assert "/nonexistent.json" in str(e)
# Corke's Puma560 as published: two inertias violate the triangle inequality -> UserWarning; strict=True refuses
import warnings
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    puma = rcgain.load_robot(os.path.join(DATA, "robots/puma560.json"))
assert len(caught) == 2 and all(issubclass(w.category, UserWarning) for w in caught), [str(w.message) for w in caught]
assert "/joints/2/link/inertia" in str(caught[1].message) and "0.0075" in str(caught[1].message), str(caught[1].message)
assert len(puma.warnings) == 2
try:
    rcgain.load_robot(os.path.join(DATA, "robots/puma560.json"), strict=True)
    raise SystemExit("strict=True accepted the published Puma560")
except ValueError as e:
    assert "/joints/0/link/inertia" in str(e) and "triangle inequality" in str(e), str(e)

# --- cases built in code, the controller class, verify at a rate ---
import json
with open(case) as f:
    doc = json.load(f)
doc["robot"] = os.path.join(DATA, "robots/paper-3dof.json")  # relative names resolve against the working directory
cd = rcgain.certify(doc, "reported")
assert cd["certified"] and abs(cd["gamma"] - c["gamma"]) < 1e-15, (cd["gamma"], c["gamma"])
bad = json.loads(json.dumps(doc))
bad["gains"]["alpha"] = -1.0
try:
    rcgain.certify(bad, "reported")
    raise SystemExit("a negative alpha in a dict was accepted")
except ValueError as e:
    assert "<dict>" in str(e) and "/gains/alpha" in str(e), str(e)
try:
    rcgain.certify(42)
    raise SystemExit("a number accepted as a case")
except TypeError as e:
    assert "dict" in str(e)
# the controller: u of (11) at rest on q_d(0) with zero velocity error is 0 at the first sample
ctl = rcgain.Controller(doc, sample_time=1e-3)
assert ctl.sample_time == 1e-3 and ctl.time == 0.0
u = ctl.update([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
# states at rest: u = -Kp e - Kd ed - kD1 |ed| ed (11), q_d(0), qd_d(0) from the sine terms
qd0 = [0.0] * 3
vd0 = [0.0] * 3
for t in doc["reference"]["terms"]:
    qd0[t["joint"] - 1] += t["amplitude"] * math.sin(t["phase"])
    vd0[t["joint"] - 1] += t["amplitude"] * t["k"] * math.cos(t["phase"])
g = doc["gains"]
nu = math.sqrt(sum(v * v for v in vd0))
for i in range(3):
    want = -g["Kp"] * (0 - qd0[i]) - g["Kd"] * (0 - vd0[i]) - g["kD1"] * nu * (0 - vd0[i])
    assert abs(u[i] - want) < 1e-9 * abs(want), (u, want)
assert len(u) == 3 and ctl.samples == 1 and abs(ctl.time - 1e-3) < 1e-18
# the same case in coordinates x = S^-1 q with the gains written in x: the joint-space torque is
# u_i = -(Kp_x e_i + Kd_x ed_i + kD1 |S^-1 ed| ed_i) / s_i^2 at rest (docs/coordinates.md)
scale = [0.5, 2.0, 8.0]
sdoc = dict(doc, coordinates={"scale": scale}, gains=dict(doc["gains"], frame="x"))
sctl = rcgain.Controller(sdoc, sample_time=1e-3, allow_uncertified=True)  # the law, not the certificate
su = sctl.update([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
nu_x = math.sqrt(sum((v / s) ** 2 for v, s in zip(vd0, scale)))
for i in range(3):
    want = (-g["Kp"] * (0 - qd0[i]) - g["Kd"] * (0 - vd0[i]) - g["kD1"] * nu_x * (0 - vd0[i])) / scale[i] ** 2
    assert abs(su[i] - want) < 1e-9 * abs(want), (su, want)
try:
    rcgain.Controller(doc)  # the paper case names no rate
    raise SystemExit("a controller without a rate")
except ValueError as e:
    assert "/control/rate" in str(e), str(e)
for badt in (0.0, -1.0, float("nan")):
    try:
        rcgain.Controller(doc, sample_time=badt)
        raise SystemExit("sample_time %r accepted" % badt)
    except ValueError as e:
        assert "sample_time" in str(e)
# the paper's gains diverge under a 1 kHz controller and hold at 4 kHz
s1 = rcgain.simulate(doc, rate=1000)
assert s1["status"] == "diverged" and "unstable at this rate" in s1["message"], s1["message"]
s4 = rcgain.simulate(doc, rate=4000)
assert s4["status"] == "completed" and s4["timing"] == "sampled at 4000 Hz (zero-order hold)", s4["timing"]
v = rcgain.verify(doc, rate=1000, agreement=False, l2=False)
assert not v["pass"] and v["scenarios"][0]["status"] == "diverged"
v0 = rcgain.verify(doc, rate=0, agreement=False, constants="reported")
assert v0["timing"] == "continuous"
l2 = v0["l2_gain_measured"]
assert l2["ok"] and 0 < l2["max_ratio"] < l2["gamma"] and abs(l2["gamma"] - c["gamma"]) < 1e-15, l2
# docs/library.md's sweep: alpha at fixed Kp, Kd; gamma and the verdict at 1 kHz
sweep = json.loads(json.dumps(doc))
sweep["gains"].update({"Kp": 2800, "Kd": 120, "kD1": 18})
got = []
for alpha in (0.25, 0.5, 0.75, 1.0):
    sweep["gains"]["alpha"] = alpha
    cert = rcgain.certify(sweep)
    v = rcgain.verify(sweep, rate=1000, agreement=False, l2=False)
    got.append((round(cert["gamma"], 4), cert["certified"], v["pass"]))
assert got == [(0.0265, True, False), (0.0165, True, False), (0.0149, True, True), (0.0144, True, True)], got
# bad input through the module: ValueError (or TypeError) naming the field, never a crash
def refused(fn, want, exc=ValueError):
    try:
        fn()
    except exc as e:
        assert all(w in str(e) for w in want), (want, str(e))
        return
    raise SystemExit("accepted: %s" % want)
def with_(path, value):
    d = json.loads(json.dumps(doc))
    node = d
    keys = path.strip("/").split("/")
    for k in keys[:-1]:
        node = node[int(k)] if isinstance(node, list) else node[k]
    node[int(keys[-1]) if isinstance(node, list) else keys[-1]] = value
    return d
refused(lambda: rcgain.certify(with_("/gains/Kp", -1), "reported"), ["<dict>", "/gains/Kp", "positive definite"])
refused(lambda: rcgain.certify(with_("/gains/N", 2.5), "reported"), ["/gains/N"])
refused(lambda: rcgain.certify(with_("/gains/Kx", 1), "reported"), ["/gains/Kx", "unknown"])
refused(lambda: rcgain.certify(with_("/robot", "/nonexistent.json"), "reported"), ["/robot", "/nonexistent.json"])
refused(lambda: rcgain.certify(with_("/reference/omega", 0), "reported"), ["/reference/omega"])
refused(lambda: rcgain.certify(with_("/control", {"rate": -5}), "reported"), ["/control/rate"])
refused(lambda: rcgain.certify(doc, "guessed"), ["constants"])
refused(lambda: rcgain.simulate(with_("/simulation/t_end", 1e12)), ["/simulation/t_end", "at most"])
refused(lambda: rcgain.simulate(with_("/simulation/scenarios", [])), ["/simulation/scenarios"])
refused(lambda: rcgain.simulate(doc, rate=-1), ["rate"])
refused(lambda: rcgain.simulate(doc, rate=float("nan")), ["rate"])
refused(lambda: rcgain.verify(doc, rate=2e6), ["rate"])
refused(lambda: rcgain.verify(doc, constants="maybe"), ["constants"])
refused(lambda: rcgain.Controller(doc, sample_time=1e-3, law="lqr"), ["law"])
refused(lambda: rcgain.Controller(doc, sample_time=1e-3).update([0, 0], [0, 0, 0]), ["q", "3"])
# a non-finite measurement is refused and leaves the controller as it was; reset(nan) too
nc = rcgain.Controller(doc, sample_time=1e-3)
u0 = nc.update([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
for bad in ([float("nan"), 0.0, 0.0], [0.0, float("inf"), 0.0]):
    refused(lambda: nc.update(bad, [0.0, 0.0, 0.0]), ["q[", "not finite"])
refused(lambda: nc.update([0.0] * 3, [0.0, 0.0, float("nan")]), ["qd[2]", "not finite"])
assert nc.samples == 1, nc.samples
u1 = nc.update([0.0, 0.0, 0.0], [0.0, 0.0, 0.0])
assert all(math.isfinite(x) for x in u1), u1
refused(lambda: nc.reset(float("nan")), ["t0", "finite"])
refused(lambda: rcgain.tune(doc, solver="bogus"), ["solver", "bogus"])
refused(lambda: rcgain.dynamics(robot, [0, 0]), ["q", "3"])
refused(lambda: rcgain.load_robot(os.path.join(DATA, "cases")), ["is a directory"])
refused(lambda: rcgain.tune(with_("/gains/alpha", "fast")), ["/gains/alpha", "number"])
# tune solves with Ipopt, which the library loads from its module rcgain_ipopt.so when first
# needed (the Python module, like the rcgain executable, does not link it): a certified gain set
# whose gamma is below the paper's own gains' (0.040033 above)
tuned = rcgain.tune(case)
assert tuned["solver"]["name"] == "ipopt" and tuned["solver"]["status"] == "solve succeeded", tuned["solver"]
assert tuned["certificate"]["certified"] and tuned["certificate"]["gamma"] < 0.040033, tuned["certificate"]["gamma"]
refused(lambda: rcgain.verify([1, 2]), ["dict"], TypeError)
# uncertified gains are never run without being asked: the tuned gain set with Kp lowered by hand
# below c1 (371.94), and the same gain set marked as tune's closest attempt
with tempfile.TemporaryDirectory() as tmp:
    def gain_set(name, edit):
        g = json.loads(json.dumps(tuned))
        edit(g)
        path = os.path.join(tmp, name)
        with open(path, "w") as f:
            json.dump(g, f)
        return path
    own = gain_set("own.json", lambda g: None)
    assert rcgain.Controller(own, sample_time=1e-3).sample_time == 1e-3
    low = gain_set("low.json", lambda g: g["gains"].update(Kp=[300.0] * 3))
    try:
        rcgain.Controller(low, sample_time=1e-3)
        raise SystemExit("gains below c1 were run")
    except rcgain.UncertifiedError as e:
        assert "(39) fails" in str(e), str(e)
    assert rcgain.Controller(low, sample_time=1e-3, allow_uncertified=True).sample_time == 1e-3
    vl = rcgain.verify(low, agreement=False, l2=False)
    assert not vl["pass"] and vl["simulation_pass"] and vl["certification"]["record_disagrees"], vl["certification"]
    assert vl["certification"]["failing"].startswith("(39) fails"), vl["certification"]
    failed = gain_set("failed.json", lambda g: g.update(status="failed"))
    try:
        rcgain.verify(failed, agreement=False, l2=False)
        raise SystemExit("a failed gain set was verified without allow_uncertified")
    except rcgain.UncertifiedError as e:
        assert "closest attempt" in str(e), str(e)
    vf = rcgain.verify(failed, agreement=False, l2=False, allow_uncertified=True)
    assert not vf["pass"] and vf["certification"]["recorded_status"] == "failed", vf["certification"]
    # a failed tuning raises TuneError carrying the diagnosis as text and as data
    with open(os.path.join(DATA, "robots/paper-3dof.json")) as f:
        weak = json.load(f)
    for j in weak["joints"]:
        j["torque_limit"] = 1.0
    with open(os.path.join(tmp, "weak.json"), "w") as f:
        json.dump(weak, f)
    try:
        rcgain.tune(dict(doc, robot=os.path.join(tmp, "weak.json")))
        raise SystemExit("a tuning at 1 N m succeeded")
    except rcgain.TuneError as e:
        assert isinstance(e, RuntimeError) and "tuning failed" in str(e), str(e)
        assert "necessary condition" in str(e), str(e)
        assert isinstance(e.diagnosis, dict) and "findings" in e.diagnosis, e.diagnosis
        assert e.closest_attempt is None or e.closest_attempt["status"] == "failed"
# simulate_batch: every gain set on every scenario on all cores, metrics equal to one run each
short = with_("/simulation/t_end", 4 * math.pi)  # two periods
runs = rcgain.simulate_batch(short, gains=[{"Kp": 600}, {"Kp": 2400, "alpha": 1.5}], threads=2)
assert [r["gain_set"] for r in runs] == [0, 1] and all(r["status"] == "completed" for r in runs), runs
alone = dict(short, gains=dict(doc["gains"], Kp=2400, alpha=1.5))
assert runs[1]["final_period_max_error"] == rcgain.simulate(alone)["final_period_max_error"], runs[1]
assert runs[0]["final_period_max_error"] > runs[1]["final_period_max_error"]  # Kp 600 converges slower
two = with_("/simulation/scenarios", [{"name": "rest", "initial": "rest"}, {"name": "moving", "initial": "moving"}])
two["simulation"]["t_end"] = 3.0
picked = rcgain.simulate_batch(two, scenarios=["moving"])
assert len(picked) == 1 and picked[0]["scenario"] == "moving", picked
assert len(rcgain.simulate_batch(two)) == 2
refused(lambda: rcgain.simulate_batch(doc, gains=[{"Kp": -1}]), ["<gains[0]>", "/Kp"])
refused(lambda: rcgain.simulate_batch(doc, gains={"Kp": 1}), ["list"], TypeError)
refused(lambda: rcgain.simulate_batch(doc, scenarios=["nowhere"]), ["nowhere"])
refused(lambda: rcgain.simulate_batch(doc, threads=-2), ["threads"])
# MuJoCo as the plant (when this build has it): without friction the two plants agree along the run
if "mujoco" in rcgain.verify.__doc__:
    nofric = with_("/simulation/friction", {"viscous": 0, "coulomb": 0})
    nofric["simulation"]["t_end"] = 4 * math.pi
    try:
        vm = rcgain.verify(nofric, rate=20000, agreement=False, l2=False, plant="mujoco")
    except ValueError as e:
        assert "not available" in str(e), str(e)
        vm = None
    if vm is not None:
        assert vm["plant"] == "mujoco" and vm["mujoco"]["steps_per_control_period"] == 1, vm["mujoco"]
        d = vm["scenarios"][0]["mujoco_vs_rcgain"]["max_position_difference"]
        assert d is not None and d < 1e-9, vm["scenarios"][0]
        probe = rcgain.mujoco_friction_probe(5.0, 0.1, [0.5, 1.5])
        assert probe[0]["exact_velocity"] == 0 and 0 < abs(probe[0]["final_velocity"]) < 1, probe
        assert abs(abs(probe[1]["friction_force"]) - 5.0) < 1e-6, probe
    refused(lambda: rcgain.verify(doc, plant="gazebo"), ["plant"])
print("python module: all checks passed")
