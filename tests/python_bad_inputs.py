"""The Python family of the bad-input suite (tests/bad_inputs/python.json), run by ctest with
/usr/bin/python3 and the module on PYTHONPATH:

  python_bad_inputs.py DATA [--json OUT]

Each entry runs `setup`, then `code`, which must raise `raises` with every `expect` substring in
its message (a wrong type names the argument and the type expected; a bad field in a dict names
"<dict>" and the JSON pointer); then `after`, which must hold (a controller that refused an input
is exactly as it was). A call that blocks (a FIFO) fails the entry after 20 s.
"""
import builtins
import json
import math
import os
import signal
import sys
import tempfile

import rcgain

DATA = sys.argv[1]
JSON_OUT = sys.argv[sys.argv.index("--json") + 1] if "--json" in sys.argv else None
PAPER = os.path.join(DATA, "cases", "paper.json")
TMP = tempfile.mkdtemp(prefix="rcgain_pybad_")
Q0, QD0 = [0.01, -0.02, 0.03], [0.1, 0.0, -0.1]  # one valid measurement before the bad one
Q1, QD1 = [0.02, -0.01, 0.0], [0.0, 0.05, 0.0]


def ctl():
    """The paper case's controller at 1 kHz after one valid update."""
    c = rcgain.Controller(PAPER, 1e-3)
    c.update(Q0, QD0)
    return c


def unchanged(c):
    """c is as a twin that never saw the bad input: same time and states, and the same next torque."""
    twin = ctl()
    assert (c.samples, c.time) == (twin.samples, twin.time), (c.samples, c.time)
    assert (c.z0, c.z, c.zd) == (twin.z0, twin.z, twin.zd), "states changed"
    u, v = c.update(Q1, QD1), twin.update(Q1, QD1)
    assert u == v and all(math.isfinite(x) for x in u), (u, v)


def case_dict():
    d = json.load(open(PAPER))
    for k in ("robot", "reference", "bounds"):
        if isinstance(d.get(k), str):
            d[k] = os.path.join(os.path.dirname(PAPER), d[k])
    return d


def robot():
    return rcgain.load_robot(os.path.join(DATA, "robots", "paper-3dof.json"))


def fifo():
    p = os.path.join(TMP, "fifo%d" % len(os.listdir(TMP)))
    os.mkfifo(p)
    return p


class Blocked(Exception):
    pass


def on_alarm(*_):
    raise Blocked("blocked for 20 s")


signal.signal(signal.SIGALRM, on_alarm)
entries = json.load(open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "bad_inputs", "python.json")))
results, failures = [], []
for e in entries:
    env = {"rcgain": rcgain, "PAPER": PAPER, "ctl": ctl, "unchanged": unchanged, "case_dict": case_dict,
           "robot": robot, "fifo": fifo}
    problem, message = None, ""
    signal.alarm(20)
    try:
        exec(e.get("setup", ""), env)
        try:
            exec(e["code"], env)
            problem = "no exception"
        except Blocked:
            raise
        except Exception as ex:  # the entry names the type it wants
            message = str(ex)
            want = getattr(rcgain, e["raises"], None) or getattr(builtins, e["raises"])
            if not isinstance(ex, want):
                problem = "raised %s, want %s" % (type(ex).__name__, e["raises"])
            elif not all(w in message for w in e["expect"]):
                problem = "message lacks %s" % [w for w in e["expect"] if w not in message]
            elif "Unable to cast" in message or "incompatible function arguments" in message:
                problem = "pybind11's own message"
        if problem is None and "after" in e:
            exec(e["after"], env)
    except Blocked as ex:
        problem = str(ex)
    except AssertionError as ex:
        problem = "after: %s" % ex
    finally:
        signal.alarm(0)
    results.append({"name": e["name"], "passed": problem is None, "message": message[:300], "problem": problem})
    if problem:
        failures.append("%s: %s (message: %r)" % (e["name"], problem, message[:300]))

if JSON_OUT:
    with open(JSON_OUT, "w") as f:
        json.dump({"entries": results, "passed": sum(r["passed"] for r in results), "total": len(results)}, f, indent=1)
print("%d of %d refused as they should be" % (sum(r["passed"] for r in results), len(results)))
for f in failures:
    print("FAILED: " + f)
sys.exit(1 if failures else 0)
