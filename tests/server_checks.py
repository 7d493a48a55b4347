"""rcgain serve under hostile and heavy use, over loopback sockets (run by ctest; stdlib only).

  server_checks.py RCGAIN DATA table  [--json OUT]   the server family of the bad-input suite
                                                      (tests/bad_inputs/server.json)
  server_checks.py RCGAIN DATA load   [--json OUT]   200 requests from 20 clients while 50 idle and
                                                      10 slow connections are held; p50/p99 latency
  server_checks.py RCGAIN DATA stop   [--json OUT]   SIGINT and SIGTERM at once after the banner and
                                                      under load: the server must end within 1 s

Each mode exits 1 with the failures listed, 0 when all held; --json writes the figures
(tools/make_robustness_report.sh puts them in reports/robustness.md).
"""
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

RCGAIN, DATA, MODE = sys.argv[1], sys.argv[2], sys.argv[3]
JSON_OUT = sys.argv[sys.argv.index("--json") + 1] if "--json" in sys.argv else None
CASE = os.path.join(DATA, "cases", "paper.json")


class Server:
    """One rcgain serve on the paper case at a free port, its --out in a private directory."""

    def __init__(self):
        self.dir = tempfile.mkdtemp(prefix="rcgain_serve_")
        self.out = os.path.join(self.dir, "out")
        self.err = open(os.path.join(self.dir, "stderr.txt"), "w+")
        self.proc = subprocess.Popen([RCGAIN, "serve", CASE, "--port", "0", "--no-pareto", "--out", self.out],
                                     stdout=subprocess.PIPE, stderr=self.err, text=True)
        banner = self.proc.stdout.readline()
        if "127.0.0.1:" not in banner:
            self.err.seek(0)
            raise SystemExit("rcgain serve did not start: %r %s" % (banner, self.err.read()))
        self.port = int(banner.split("127.0.0.1:")[1].split("/")[0])
        self.host = "127.0.0.1:%d" % self.port

    def rss_kb(self):
        with open("/proc/%d/status" % self.proc.pid) as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
        return 0

    def stop(self, sig=signal.SIGINT):
        """Sends sig; the seconds until the process ended (None: not within 5 s) and its exit code."""
        t0 = time.monotonic()
        self.proc.send_signal(sig)
        try:
            code = self.proc.wait(5)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            return None, None
        return time.monotonic() - t0, code


def connect(port, timeout=120):  # a save verifies for seconds (a minute under the sanitizers)
    s = socket.create_connection(("127.0.0.1", port), timeout=timeout)
    s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return s


def read_reply(s):
    """(status, body) of one reply read until the server closes or the declared length is in."""
    data = b""
    while True:
        try:
            chunk = s.recv(65536)
        except (ConnectionResetError, socket.timeout):
            break
        if not chunk:
            break
        data += chunk
        head, sep, body = data.partition(b"\r\n\r\n")
        if sep:
            lines = head.decode("latin-1").split("\r\n")
            status = int(lines[0].split()[1])
            if status == 100:
                data = body
                continue
            length = [int(l.split(":", 1)[1]) for l in lines[1:] if l.lower().startswith("content-length:")]
            if length and len(body) >= length[0]:
                return status, body[: length[0]].decode("utf-8", "replace")
    head, _, body = data.partition(b"\r\n\r\n")
    if not head:
        return None, ""
    return int(head.split()[1]), body.decode("utf-8", "replace")


def post_head(srv, path, body, extra=()):
    lines = ["POST %s HTTP/1.1" % path, "Host: " + srv.host, "Content-Type: application/json",
             "Content-Length: %d" % len(body.encode())] + list(extra)
    return ("\r\n".join(lines) + "\r\n\r\n").encode()


def run_entry(srv, e):
    """(status, body, note) for one table entry."""
    subst = {"{host}": srv.host, "{port}": str(srv.port), "{filler20k}": "x" * 20480,
             "{nested30000}": "[" * 30000 + "]" * 30000}

    def fill(t):
        for k, v in subst.items():
            t = t.replace(k, v)
        return t

    s = connect(srv.port)
    note = ""
    if e.get("out_is_file"):
        os.makedirs(os.path.dirname(srv.out), exist_ok=True)
        if os.path.isdir(srv.out):
            os.rmdir(srv.out)
        open(srv.out, "w").write("a file where the directory was\n")
    if "chunked_mb" in e:
        # a chunked upload sent while the reply is awaited: the server must answer 413 after 64 KiB
        # without buffering the rest (its RSS must not grow by the upload's size)
        rss0 = srv.rss_kb()
        s.sendall(("POST /api/certify HTTP/1.1\r\nHost: %s\r\nContent-Type: application/json\r\n"
                   "Transfer-Encoding: chunked\r\n\r\n" % srv.host).encode())
        chunk = b"%x\r\n%s\r\n" % (1 << 20, b" " * (1 << 20))
        sent = 0
        try:
            for _ in range(e["chunked_mb"]):
                s.sendall(chunk)
                sent += 1
        except (BrokenPipeError, ConnectionResetError):
            pass
        status, body = read_reply(s)
        grown = (srv.rss_kb() - rss0) / 1024
        # the server answers after 64 KiB and then reads and discards for up to 1 s (so the client
        # sees the reply rather than a reset): a fast client may get the whole upload through
        note = "%d of %d MB sent; the server kept none of it (RSS grew %.1f MB)" % (sent, e["chunked_mb"], grown)
        if grown > 20:
            status = "RSS grew %.0f MB" % grown
    elif "post" in e:
        body = fill(e["body"])
        if e.get("expect_continue"):
            s.sendall(post_head(srv, e["post"], body, ["Expect: 100-continue"]))
            interim = s.recv(4096).decode("latin-1")
            if not interim.startswith("HTTP/1.1 100"):
                return None, interim, "no 100 Continue"
            s.sendall(body.encode())
        else:
            s.sendall(post_head(srv, e["post"], body) + body.encode())
        status, body = read_reply(s)
    else:
        s.sendall(fill(e["request"]).encode())
        status, body = read_reply(s)
    s.close()
    return status, body, note


def table():
    entries = json.load(open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "bad_inputs", "server.json")))
    srv = Server()
    results, failures = [], []
    for e in entries:
        t0 = time.monotonic()
        status, body, note = run_entry(srv, e)
        ok = status == e["status"] and all(w in body for w in e["expect"]) and not any(w in body for w in e.get("absent", []))
        if e["status"] >= 400:
            try:
                ok = ok and isinstance(json.loads(body)["error"], str)  # every refusal is JSON with an error
            except (ValueError, KeyError, TypeError):
                ok = False
        results.append({"name": e["name"], "status": status, "want": e["status"], "passed": ok,
                        "seconds": round(time.monotonic() - t0, 3), "note": note, "reply": body[:300]})
        if not ok:
            failures.append("%s: got %s %r, want %d with %s" % (e["name"], status, body[:300], e["status"], e["expect"]))
    seconds, code = srv.stop()
    if seconds is None or code != 0:
        failures.append("the server did not stop on SIGINT after the table (code %s)" % code)
    return {"entries": results, "passed": sum(r["passed"] for r in results), "total": len(results)}, failures


def percentile(xs, p):
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(p / 100 * (len(xs) - 1))))]


def hold_idle_and_slow(srv, idle, slow, stop):
    """Opens `idle` connections that send nothing and `slow` that send a header line every 0.5 s;
    returns the sockets and, per slow client, the seconds until the server closed it."""
    idle_socks = [connect(srv.port) for _ in range(idle)]
    closed_after = []

    def drip():
        s = connect(srv.port)
        t0 = time.monotonic()
        try:
            s.sendall(("GET /api/info HTTP/1.1\r\nHost: %s\r\n" % srv.host).encode())
            while not stop.is_set():
                s.sendall(b"X-Slow: 1\r\n")
                s.settimeout(0.5)
                try:
                    if s.recv(4096) == b"":
                        break
                except socket.timeout:
                    pass
        except (BrokenPipeError, ConnectionResetError):
            pass
        closed_after.append(time.monotonic() - t0)
        s.close()

    threads = [threading.Thread(target=drip, daemon=True) for _ in range(slow)]
    for t in threads:
        t.start()
    return idle_socks, threads, closed_after


def timed_get(srv, path):
    t0 = time.monotonic()
    s = connect(srv.port)
    s.sendall(("GET %s HTTP/1.1\r\nHost: %s\r\nConnection: close\r\n\r\n" % (path, srv.host)).encode())
    status, _ = read_reply(s)
    s.close()
    return status, time.monotonic() - t0


def load():
    srv = Server()
    failures = []
    stop = threading.Event()
    idle, slow_threads, slow_closed = hold_idle_and_slow(srv, 50, 10, stop)
    time.sleep(0.3)
    latencies, statuses, lock = [], [], threading.Lock()

    def client():
        for _ in range(10):
            status, dt = timed_get(srv, "/api/info")
            with lock:
                latencies.append(dt)
                statuses.append(status)

    t0 = time.monotonic()
    clients = [threading.Thread(target=client) for _ in range(20)]
    for c in clients:
        c.start()
    for c in clients:
        c.join()
    wall = time.monotonic() - t0
    page_status, page_seconds = timed_get(srv, "/")
    # the idle connections were still open while the load ran (the deadline is 5 s)
    held = sum(1 for s in idle if not _readable(s))
    for s in idle:
        s.close()
    # the slow clients: cut at the request deadline (5 s), not left to drip forever
    for t in slow_threads:
        t.join(10)
    stop.set()
    seconds, code = srv.stop()
    figures = {"requests": len(latencies), "clients": 20, "idle": 50, "slow": 10, "ok": statuses.count(200),
               "p50": percentile(latencies, 50), "p99": percentile(latencies, 99), "max": max(latencies),
               "wall": wall, "page_status": page_status, "page_seconds": page_seconds,
               "idle_held_during_load": held, "slow_closed_after": sorted(slow_closed), "stop_seconds": seconds}
    if statuses.count(200) != 200:
        failures.append("%d of 200 requests answered 200" % statuses.count(200))
    if figures["p99"] >= 1.0:
        failures.append("p99 latency %.3f s with 50 idle and 10 slow connections held (at most 1 s)" % figures["p99"])
    if page_status != 200 or page_seconds >= 1.0:
        failures.append("the page: %s in %.3f s" % (page_status, page_seconds))
    if held != 50:
        failures.append("only %d of the 50 idle connections were still held after the load" % held)
    if len(slow_closed) != 10 or max(slow_closed) > 7.0:
        failures.append("slow clients not cut at the 5 s request deadline: %s" % slow_closed)
    if seconds is None or seconds > 1.0 or code != 0:
        failures.append("SIGINT after the load: ended after %s s with code %s" % (seconds, code))
    return figures, failures


def _readable(s):
    """False while the connection is open and silent, True when the server closed it."""
    s.setblocking(False)
    try:
        return s.recv(1, socket.MSG_PEEK) == b""
    except BlockingIOError:
        return False
    except OSError:
        return True


def stop_checks():
    failures = []
    at_banner = []
    # a signal the moment the banner is out (it was sometimes lost, and then every later one too)
    for k in range(15):
        srv = Server()
        seconds, code = srv.stop(signal.SIGINT if k % 2 == 0 else signal.SIGTERM)
        at_banner.append(seconds)
        if seconds is None or seconds > 1.0 or code != 0:
            failures.append("signal %d right after the banner: ended after %s s with code %s" % (k, seconds, code))
    # under load: 50 idle, 10 slow, a client dripping a header line and a save computing
    srv = Server()
    stop = threading.Event()
    idle, slow_threads, _ = hold_idle_and_slow(srv, 50, 10, stop)
    busy = connect(srv.port)
    body = '{"alpha": 2.47, "kp": 1e7, "kd": 1e7, "kD1": 200}'  # a save that verifies for seconds
    busy.sendall(post_head(srv, "/api/save", body) + body.encode())
    time.sleep(0.5)
    seconds, code = srv.stop(signal.SIGINT)
    stop.set()
    for s in idle + [busy]:
        s.close()
    if seconds is None or seconds > 1.0 or code != 0:
        failures.append("SIGINT with 60 connections held and a save computing: ended after %s s with code %s" % (seconds, code))
    figures = {"at_banner_max": max(s or 99 for s in at_banner), "at_banner": at_banner, "under_load": seconds}
    return figures, failures


figures, failures = {"table": table, "load": load, "stop": stop_checks}[MODE]()
if JSON_OUT:
    with open(JSON_OUT, "w") as f:
        json.dump(figures, f, indent=1)
print(json.dumps({k: v for k, v in figures.items() if k != "entries"}))
for f in failures:
    print("FAILED: " + f)
sys.exit(1 if failures else 0)
