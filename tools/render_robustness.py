#!/usr/bin/python3
"""Renders reports/robustness.md (tools/make_robustness_report.sh): runs the hostile requests itself."""
import collections
import json
import os
import pathlib
import platform
import subprocess
import sys
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
RC = str(ROOT / "build" / "rcgain")
D = str(ROOT / "data")


def hostile(w):
    """The runaway and crash requests, each run with a 120 s guard."""
    stiff = pathlib.Path(w) / "stiff.json"
    c = json.load(open(f"{D}/cases/paper.json"))
    c["robot"] = f"{D}/robots/paper-3dof.json"
    c["gains"]["Kp"] = 1e12
    stiff.write_text(json.dumps(c))
    small = pathlib.Path(w) / "small.json"
    c["gains"].update({"Kp": 1e-9, "Kd": 1e-9, "kD1": 1e-9, "KI": 1e-9, "Q": 1e-9, "alpha": 1e-9})
    small.write_text(json.dumps(c))
    nolimit = pathlib.Path(w) / "nolimit.urdf"
    nolimit.write_text(open(f"{D}/robots/paper-3dof.urdf").read().replace("<limit ", "<nolimit "))
    cycle = pathlib.Path(w) / "cycle.urdf"
    cycle.write_text(open(f"{D}/robots/paper-3dof.urdf").read().replace(
        "</robot>", '<joint name="loop" type="revolute"><parent link="link3"/><child link="link1"/>'
        '<axis xyz="0 0 1"/></joint></robot>'))
    runs = [
        ("diverging RK4 with exact Coulomb friction, dt 0.05", ["simulate", f"{D}/cases/paper.json", "--integrator", "rk4", "--dt", "0.05", "--t-end", "0.06"]),
        ("--t-end 1e12 under RK4", ["simulate", f"{D}/cases/paper.json", "--integrator", "rk4", "--t-end", "1e12"]),
        ("--dt 1e-300 under RK4", ["simulate", f"{D}/cases/paper.json", "--integrator", "rk4", "--dt", "1e-300"]),
        ("verify on Kp = 1e12, 20 s budget per run", ["verify", str(stiff), "--no-l2", "--sim-max-seconds", "20"]),
        ("bounds --tol nan", ["bounds", "--robot", f"{D}/robots/paper-3dof.json", "--tol", "nan"]),
        ("bounds --tol 1e-300", ["bounds", "--robot", f"{D}/robots/paper-3dof.json", "--tol", "1e-300"]),
        ("bounds --threads 1000000", ["bounds", "--robot", f"{D}/robots/paper-3dof.json", "--threads", "1000000"]),
        ("URDF with a kinematic cycle", ["dynamics", "--robot", str(cycle), "--q", "0,0,0"]),
        ("contour 1e5 x 1e5", ["contour", f"{D}/cases/paper.json", "--alpha", "1:3:100000", "--kd", "700:1400:100000"]),
        ("simulate at 1 MHz for 50 s", ["simulate", f"{D}/cases/paper.json", "--rate", "1e6"]),
        ("dynamics at qd = 1e200 (C(q, qd)qd overflows)", ["dynamics", "--robot", f"{D}/robots/paper-3dof.json", "--q", "0.1,0.2,0.3", "--qd", "1e200,1e200,1e200"]),
        ("URDF whose revolute joints have no limits (urdfdom refuses it)", ["dynamics", "--robot", str(nolimit), "--q", "0,0,0"]),
        ("design --target-gamma 1e300 (every gain set meets it)", ["design", f"{D}/cases/paper.json", "--target-gamma", "1e300"]),
        ("verify of gains of 1e-9 (uncertified, allowed)", ["verify", str(small), "--allow-uncertified"]),
        ("certify -case.json (a file name taken for an option)", ["certify", "-case.json"]),
        ("unwritable output after the work", ["simulate", f"{D}/cases/paper.json", "--csv", f"{w}/a.csv", "--json", "/nonexistent/b.json"]),
    ]
    rows = []
    for name, args in runs:
        t0 = time.time()
        try:
            p = subprocess.run([RC] + args, capture_output=True, text=True, timeout=120)
            code, text = p.returncode, p.stderr + "\n" + p.stdout
        except subprocess.TimeoutExpired:
            code, text = "timeout", "did not finish in 120 s"
        lines = [l.strip() for l in text.splitlines() if l.strip() and not l.startswith("Run with")]
        keys = ("error", "diverged", "left |x|", "not checkable", "time_limit", "budget", "must", "at most", "NOT MET", "120 s",
                "verdict", "gamma <=", "read as an option")
        pick = [l for l in lines if any(k in l for k in keys)]
        shown = "; ".join(pick[:3]) or (lines[0] if lines else "")
        rows.append((name, code, time.time() - t0, shown[:300].replace("|", "\\|")))
    if os.path.exists(f"{w}/a.csv"):
        rows.append(("(the csv of the unwritable-output run was left behind)", "", 0, "PARTIAL OUTPUT"))
    return rows


def from_results(path, render):
    """render(results) for a results file a check wrote, or "not run" when it wrote none."""
    return render(json.load(open(path))) if path.exists() else ["not run", ""]


def python_family(w):
    """tests/python_bad_inputs.py's results (run now by make_robustness_report.sh)."""
    def render(r):
        out = [f"{r['passed']} of {r['total']} refused as they should be.", "",
               "| call | passed | message |", "| --- | --- | --- |"]
        for e in r["entries"]:
            out.append(f"| {e['name']} | {'yes' if e['passed'] else 'NO: ' + str(e['problem'])} | "
                       f"{e['message'][:160].replace('|', '/')} |")
        return out + [""]
    return ["### The Python family", "",
            "`tests/bad_inputs/python.json`, run by `tests/python_bad_inputs.py`: each call must raise the exception named "
            "(a wrong type: TypeError naming the argument and the type expected, never pybind11's own \"Unable to cast\"; a "
            "bad field of a dict: InputError naming `<dict>` and the JSON pointer), and a controller that refused a "
            "measurement must be exactly as a twin that never saw it.", ""] + from_results(w / "python.json", render)


def server(w):
    """tests/server_checks.py's three modes (run now by make_robustness_report.sh)."""
    def table(r):
        out = [f"`tests/bad_inputs/server.json`: {r['passed']} of {r['total']} answered as they should be; every "
               "refusal is JSON with an \"error\".", "", "| request | status | wanted | passed | note |",
               "| --- | --- | --- | --- | --- |"]
        for e in r["entries"]:
            out.append(f"| {e['name']} | {e['status']} | {e['want']} | {'yes' if e['passed'] else 'NO'} | {e['note']} |")
        return out + [""]

    def load(r):
        return [f"{r['requests']} GET /api/info from {r['clients']} clients (a new connection each) while {r['idle']} "
                f"idle connections (sending nothing) and {r['slow']} slow ones (a header line every 0.5 s) were held: "
                f"{r['ok']} answered 200; latency p50 {1e3 * r['p50']:.1f} ms, p99 {1e3 * r['p99']:.1f} ms, max "
                f"{1e3 * r['max']:.1f} ms; all {r['requests']} in {r['wall']:.2f} s. The page itself: {r['page_status']} in "
                f"{1e3 * r['page_seconds']:.1f} ms. {r['idle_held_during_load']} of the idle connections were still "
                f"open after the load; the slow clients were cut at {min(r['slow_closed_after']):.2f}–"
                f"{max(r['slow_closed_after']):.2f} s (the 5 s request deadline). SIGINT then ended the server in "
                f"{1e3 * r['stop_seconds']:.1f} ms.", ""]

    def stop(r):
        return [f"SIGINT or SIGTERM (alternately) the moment the start banner is out, 15 times: every server ended, the "
                f"slowest in {1e3 * r['at_banner_max']:.1f} ms. With 50 idle and 10 slow connections held and a save of "
                f"stiff gains still verifying, SIGINT ended it in {1e3 * r['under_load']:.0f} ms (half a second of grace "
                "for the computation, then the process ends).", ""]

    return (["## The design server (run now)", "",
             "`rcgain serve` (Boost.Beast: one I/O thread, a connection costs a file descriptor, never a thread; a request "
             "must arrive whole within 5 s; heads up to 16 KiB, bodies up to 64 KiB declared or chunked; computations on "
             "a pool) driven over loopback sockets by `tests/server_checks.py`, which ctest runs as server_table, "
             "server_load and server_stop.", "", "### The server family", ""] + from_results(w / "server_table.json", table) +
            ["### Load with idle and slow clients held", ""] + from_results(w / "server_load.json", load) +
            ["### Stopping", ""] + from_results(w / "server_stop.json", stop))


def main(w):
    w = pathlib.Path(w)
    table = json.load(open(ROOT / "tests" / "bad_inputs" / "cases.json"))
    fam = collections.Counter(e["family"] for e in table)
    # the test names tests/test_bad_inputs.cpp gives: family_name with every non-alphanumeric as _
    clean = lambda t: "".join(c if c.isalnum() else "_" for c in t)  # noqa: E731
    by_test = {clean(e["family"] + "_" + e["name"]): e["family"] for e in table}
    res = json.load(open(w / "bad.json")) if (w / "bad.json").exists() else {"testsuites": []}
    passed, failed = collections.Counter(), collections.Counter()
    for suite in res.get("testsuites", []):
        for t in suite.get("testsuite", []):
            name = t["name"].split("/")[-1]
            f = by_test.get(name, "?")
            (failed if t.get("failures") else passed)[f] += 1
    py_cases = open(ROOT / "python" / "test_rcgain.py").read().count("refused(lambda")
    out = ["# Robustness", "",
           f"Generated by `tools/make_robustness_report.sh` on {platform.node()} ({platform.machine()}, {os.cpu_count()} cores), "
           f"{time.strftime('%Y-%m-%d', time.gmtime())}; do not edit by hand.", "",
           "## Bad input", "",
           "`tests/bad_inputs/cases.json`, run by `tests/test_bad_inputs.cpp`: every case must exit 2 with a message naming "
           "the file, the field (JSON pointer, XML element path) or option and the reason, at most three lines of at most "
           "600 characters, no library exception text, and write nothing.", "",
           "| family | cases | passed | failed |", "| --- | --- | --- | --- |"]
    for f in sorted(fam):
        out.append(f"| {f} | {fam[f]} | {passed[f]} | {failed[f]} |")
    out.append(f"| total | {sum(fam.values())} | {sum(passed.values())} | {sum(failed.values())} |")
    out += ["", f"The Python module adds {py_cases} refusals of its own (python/test_rcgain.py: dicts with bad fields, "
            "bad rates, sample times, laws and sizes), each asserting the exception type and the field named.", ""]
    out += python_family(w) + server(w)
    out += ["## Runaway requests and crashes (run now)", "",
            "Every loop has a bound a user can see: sample stores and fixed-step counts are refused up front with the "
            "limit in the message; every simulation has a step limit, a wall-clock budget (600 s by default, "
            "`--max-seconds` / `--sim-max-seconds`) and stall detection (10000 consecutive steps of ~1e-10 s); a trial "
            "step beyond the divergence limit ends the run as diverged; verify's two reference runs get at most 50 times "
            "the main run's time (30 s at least).", "",
            "| request | exit | wall [s] | message |", "| --- | --- | --- | --- |"]
    for name, code, secs, msg in hostile(w):
        out.append(f"| {name} | {code} | {secs:.2f} | {msg} |")
    out += ["", "## Fuzzing", "",
            "libFuzzer with ASan and UBSan (`tools/fuzz.sh TARGET SECONDS`, clang 14), seeded from data/. Each reader "
            "target accepts only a clean result or an InputError; design_api (the design server's JSON API behind the "
            "HTTP layer, DesignSession::answer) only the statuses 200, 400 and 409 with a JSON reply.", "",
            "| target | seconds | executions | exec/s | coverage (edges) | peak RSS [MB] | artifacts (crashes) |",
            "| --- | --- | --- | --- | --- | --- | --- |"]
    for t in ("robot_json", "urdf", "case", "gainset", "design_api"):
        p = ROOT / "reports" / "fuzz" / f"{t}.txt"
        if not p.exists():
            out.append(f"| {t} | not run | | | | | |")
            continue
        kv = {}
        cov = ""
        arts = 0
        for line in p.read_text().splitlines():
            if line.startswith("stat::"):
                k, v = line[6:].split(":", 1)
                kv[k.strip()] = v.strip()
            elif " cov: " in line:
                cov = line.split(" cov: ")[1].split()[0]
            elif line.startswith("artifact:"):
                arts += 1
            elif line.startswith("seconds:"):
                kv["seconds"] = line.split(":", 1)[1].strip()
        out.append(f"| {t} | {kv.get('seconds', '')} | {kv.get('number_of_executed_units', '')} | "
                   f"{kv.get('average_exec_per_sec', '')} | {cov} | {kv.get('peak_rss_mb', '')} | {arts} |")
    out += ["", "## Sanitizers", "",
            "The whole suite under AddressSanitizer + UndefinedBehaviorSanitizer (clang, `-DRCGAIN_SANITIZE=ON`), "
            "run by `tools/run-tests-sanitized.sh`, which `.ci/run` calls after the Release suite:", ""]
    sp = ROOT / "reports" / "sanitizer.txt"
    out += (["```"] + sp.read_text().strip().splitlines() + ["```"]) if sp.exists() else ["not run"]
    print("\n".join(out))


if __name__ == "__main__":
    main(sys.argv[1])
