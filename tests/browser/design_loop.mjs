// The design loop in a real browser (Debian's chromium, driven by playwright-core from npm):
// rcgain serve on the paper case with a short front; load the page; click a point on the γ map
// with the mouse; read the certificate and the simulated error off the page and hold them to
// `rcgain certify` / `rcgain verify` run apart; click a point of the front; save the gain set
// with the page's button and check that `rcgain verify` accepts the saved file; the server's
// refusals (foreign Host, non-JSON POST, bad field). Keeps a screenshot.
//
//   node tests/browser/design_loop.mjs RCGAIN SOURCE_DIR SCREENSHOT.png [FRONT.json]
// FRONT: a front from rcgain pareto of the paper case to show (default: a short one made here).
// Exit 0 pass, 1 fail, 77 skipped (no browser or no playwright-core: run tools/setup.sh).
import { spawnSync } from "node:child_process";
import fs from "node:fs";
import http from "node:http";
import os from "node:os";
import path from "node:path";
import { checks, chromiumOrSkip, chromiumPath, serve, stop } from "./harness.mjs";

const [rcgain, src, shot, givenFront] = process.argv.slice(2);
if (!rcgain || !src || !shot) {
  console.error("usage: node design_loop.mjs RCGAIN SOURCE_DIR SCREENSHOT.png");
  process.exit(2);
}
const chromium = await chromiumOrSkip(src);
const { check, failures } = checks();
const near = (a, b, rel) => Math.abs(a - b) <= rel * Math.max(Math.abs(a), Math.abs(b));

const tmp = fs.mkdtempSync(path.join(os.tmpdir(), "rcgain-browser-"));
const caseFile = path.join(src, "data/cases/paper.json");
const run = (args) => spawnSync(rcgain, args, { encoding: "utf8", timeout: 600000 });

// a short front for the page (its full computation is tested in test_pareto.cpp), or the one given
const frontFile = givenFront ? path.resolve(givenFront) : path.join(tmp, "front/pareto.json");
if (!givenFront) {
  const front = run(["pareto", caseFile, "--out", path.join(tmp, "front"), "--points", "2", "--grid", "3", "--max-evals", "6",
    "--no-agreement", "--no-plots", "--quiet"]);
  check(front.status === 0 || front.status === 1, `rcgain pareto wrote a front (exit ${front.status})`);
}

const { server, url } = await serve(rcgain, [caseFile, "--out", path.join(tmp, "saved"), "--pareto", frontFile, "--quiet"], 60000);
console.log("serving at " + url);
const port = Number(new URL(url).port);

function request(opts, body) {
  return new Promise((resolve, reject) => {
    const r = http.request({ host: "127.0.0.1", port, ...opts }, (res) => {
      let data = "";
      res.on("data", (d) => (data += d));
      res.on("end", () => resolve({ status: res.statusCode, body: data }));
    });
    r.on("error", reject);
    if (body) r.write(body);
    r.end();
  });
}

const browser = await chromium.launch({ executablePath: chromiumPath, args: ["--no-sandbox"] });
try {
  const page = await browser.newPage({ viewport: { width: 1400, height: 1100 } });
  const errors = [];
  if (process.env.RCGAIN_DEBUG) {
    const t00 = Date.now();
    page.on("request", (r) => console.log(Date.now() - t00, "request", r.url()));
    page.on("requestfinished", (r) => console.log(Date.now() - t00, "finished", r.url()));
    page.on("console", (m) => console.log("console:", m.text()));
  }
  page.on("pageerror", (e) => errors.push(e.message));
  page.on("console", (m) => m.type() === "error" && errors.push(m.text()));
  await page.goto(url);
  // loaded: the map drawn, the case's gains certified and simulated
  await page.waitForFunction(() => document.getElementById("map").dataset.ready && document.getElementById("sim-error").dataset.value !== "",
    null, { timeout: 30000 });
  check((await page.textContent("#verdict")).startsWith("CERTIFIED"), "the case's own gains show as certified");

  // a point of the front loads its gains (the γ end: within the torque limits)
  const fj = JSON.parse(fs.readFileSync(frontFile, "utf8"));
  await page.waitForFunction(() => document.querySelectorAll("#pareto .scatterlayer .point").length > 0, null, { timeout: 30000 });
  const pt = await page.evaluate(() => {
    const r = document.querySelectorAll("#pareto .scatterlayer .point")[0].getBoundingClientRect();
    return { x: r.left + r.width / 2, y: r.top + r.height / 2 };
  });
  await page.mouse.click(pt.x, pt.y);
  const kp0 = fj.points[0].lambda_min_Kp;
  await page.waitForFunction((kp) => Math.abs(Number(document.getElementById("kp").value) - kp) <= 1e-5 * kp, kp0, { timeout: 30000 }).catch(() => {});
  check(near(Number(await page.inputValue("#kp")), kp0, 1e-5), `clicking the front's first point loads its Kp (${kp0})`);
  // the map recentres on it
  await page.waitForFunction((a) => {
    const gd = document.getElementById("map");
    return gd._fullLayout && Math.abs(gd._fullLayout.xaxis.range[1] - 3 * a) < 1e-6 * a;
  }, fj.points[0].alpha, { timeout: 30000 });
  await page.waitForFunction(() => !document.getElementById("sim-status").textContent.startsWith("simulating"), null, { timeout: 30000 });

  // click (α, λm{Kd}) slightly below the point on the map with the mouse (through Plotly's own
  // axis mapping): less damping torque, α still under (38)'s kD1/kc1
  const target = { alpha: 0.9 * fj.points[0].alpha, kd: 0.95 * fj.points[0].lambda_min_Kd };
  const xy = await page.evaluate(({ alpha, kd }) => {
    const gd = document.getElementById("map");
    const fl = gd._fullLayout, box = gd.querySelector(".nsewdrag").getBoundingClientRect();
    return { x: box.left + fl.xaxis.l2p(alpha), y: box.top + fl.yaxis.l2p(kd) };
  }, target);
  const before = await page.getAttribute("#sim-error", "data-value");
  const t0 = Date.now();
  await page.mouse.click(xy.x, xy.y);
  await page.waitForFunction((b) => {
    const e = document.getElementById("sim-error").dataset.value;
    return e !== b && e !== "" && !document.getElementById("sim-status").textContent.startsWith("simulating");
  }, before, { timeout: 30000 });
  const latency = Date.now() - t0;
  const g = {};
  for (const k of ["alpha", "kp", "kd", "kD1"]) g[k] = Number(await page.inputValue("#" + k));
  check(near(g.alpha, target.alpha, 0.02) && near(g.kd, target.kd, 0.02), `the click chose alpha ${g.alpha}, kd ${g.kd} (aimed at ${target.alpha}, ${target.kd})`);
  const gammaText = await page.textContent("#gamma");
  const gamma = Number(await page.getAttribute("#gamma", "data-value"));
  const simError = Number(await page.getAttribute("#sim-error", "data-value"));
  console.log(`page: ${gammaText}, final-period max error ${simError} rad, ${latency} ms from the click to the simulated error`);
  check((await page.textContent("#verdict")).startsWith("CERTIFIED"), "the clicked gains show as certified");
  check(gamma > 0 && Number.isFinite(gamma), "the page shows a certified gamma");
  check(simError > 0 && simError < 0.1, "the page shows a simulated error");

  // the same gains through the command line, in a case of their own
  const c = JSON.parse(fs.readFileSync(caseFile, "utf8"));
  c.robot = path.resolve(path.dirname(caseFile), c.robot);
  c.gains = { ...c.gains, alpha: g.alpha, Kp: g.kp, Kd: g.kd, kD1: g.kD1 };
  const chosen = path.join(tmp, "chosen.json");
  fs.writeFileSync(chosen, JSON.stringify(c));
  const cert = run(["certify", chosen, "--json", path.join(tmp, "cert.json"), "--quiet"]);
  const cj = JSON.parse(fs.readFileSync(path.join(tmp, "cert.json"), "utf8"));
  // the page shows the gains to 6 digits: γ agrees to what 6-digit gains allow
  check(cert.status === 0 && near(cj.gamma, gamma, 1e-4), `rcgain certify: gamma ${cj.gamma} against the page's ${gamma}`);

  // save with the page's button; rcgain verify accepts the file
  await page.fill("#save-name", "browser_choice");
  await page.click("#save");
  await page.waitForFunction(() => /ok|bad/.test(document.getElementById("save-status").className), null, { timeout: 120000 });
  const saved = await page.getAttribute("#save-status", "data-path");
  check(!!saved && fs.existsSync(saved), "the page saved " + saved + ": " + (await page.textContent("#save-status")));
  if (saved && fs.existsSync(saved)) {
    const gs = JSON.parse(fs.readFileSync(saved, "utf8"));
    check(gs.status === "certified" && gs.solver.name === "design-page", "the saved file is a certified gain set");
    check(near(gs.gains.alpha, g.alpha, 1e-5) && near(gs.certificate.gamma, gamma, 1e-12), "it holds the page's gains and gamma");
    const v = run(["verify", saved, "--json", path.join(tmp, "verify.json"), "--quiet"]);
    check(v.status === 0, `rcgain verify accepts the saved gain set (exit ${v.status})`);
    const vj = JSON.parse(fs.readFileSync(path.join(tmp, "verify.json"), "utf8"));
    // the page's simulation is the verification's main run: the same error
    check(near(vj.final_period_max_error, simError, 1e-9), `verify's error ${vj.final_period_max_error} against the page's ${simError}`);
  }
  await page.waitForTimeout(300);
  fs.mkdirSync(path.dirname(shot), { recursive: true });
  await page.screenshot({ path: shot, fullPage: true });
  console.log("screenshot: " + shot);

  // the case's own gains break the torque limits: Save refuses them and writes nothing
  await page.click("#case-gains");
  await page.waitForFunction(() => !document.getElementById("sim-status").textContent.startsWith("simulating"), null, { timeout: 30000 });
  await page.fill("#save-name", "over_the_limits");
  await page.click("#save");
  await page.waitForFunction(() => /ok|bad/.test(document.getElementById("save-status").className), null, { timeout: 120000 });
  check((await page.getAttribute("#save-status", "class")) === "bad" && !fs.existsSync(path.join(tmp, "saved/over_the_limits.json")),
    "Save refuses gains that fail verification, writing nothing: " + (await page.textContent("#save-status")));

  check(errors.length === 0, "no errors in the page's console" + (errors.length ? ": " + errors.join("; ") : ""));
} finally {
  await browser.close();
}

// the server's refusals
const foreign = await request({ path: "/api/info", headers: { Host: "rcgain.example.com" } });
check(foreign.status === 403, `a foreign Host header is refused (${foreign.status})`);
const form = await request({ method: "POST", path: "/api/save", headers: { "Content-Type": "application/x-www-form-urlencoded" } }, "alpha=1");
check(form.status === 415, `a form POST is refused (${form.status})`);
const cross = await request({ method: "POST", path: "/api/certify", headers: { "Content-Type": "application/json", Origin: "http://evil.example" } }, "{}");
check(cross.status === 403, `a cross-origin POST is refused (${cross.status})`);
const bad = await request({ method: "POST", path: "/api/certify", headers: { "Content-Type": "application/json" } },
  JSON.stringify({ alpha: -1, kp: 1, kd: 1, kD1: 1 }));
check(bad.status === 400 && JSON.parse(bad.body).error.includes("/alpha"), `a negative alpha is refused naming /alpha (${bad.status}: ${bad.body})`);
const escape = await request({ method: "POST", path: "/api/save", headers: { "Content-Type": "application/json" } },
  JSON.stringify({ alpha: 1.5, kp: 1200, kd: 600, kD1: 200, name: "../../etc/x" }));
check(escape.status === 400 && JSON.parse(escape.body).error.includes("/name"), `a file name with a path is refused (${escape.status})`);

const code = await stop(server, "SIGTERM");
check(code === 0, `rcgain serve stops on SIGTERM with exit 0 (${code})`);
fs.rmSync(tmp, { recursive: true, force: true });
console.log(failures() ? `${failures()} check(s) failed` : "all checks passed");
process.exit(failures() ? 1 : 0);
