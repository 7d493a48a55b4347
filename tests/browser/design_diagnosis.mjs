// The design page where the design loop has nothing to show at first, in a real browser (Debian's
// chromium, driven by playwright-core from npm). Three cases, each served by its own rcgain serve:
//  * the paper case with λm{Kd} = 5: no point around the case's gains is certified although (39)
//    holds, so the page ranges its map to where (40) can hold (the server's least λm{Kd} over the
//    box of α) and says so, and points are certified there;
//  * the paper case controlled at 1 kHz: its gains diverge in the sampled loop, and the simulation
//    panel says the run did not complete and why, instead of showing empty plots;
//  * the UR5 in joint coordinates at 1 kHz, where no gain set meets the necessary conditions: the
//    page shows tune's diagnosis, (39) with the number it needs.
//
//   node tests/browser/design_diagnosis.mjs RCGAIN SOURCE_DIR
// Exit 0 pass, 1 fail, 77 skipped (no browser or no playwright-core: run tools/setup.sh).
import { spawnSync } from "node:child_process";
import fs from "node:fs";
import os from "node:os";
import path from "node:path";
import { checks, chromiumOrSkip, chromiumPath, serve as serveWith, stop as stopWith } from "./harness.mjs";

const [rcgain, src] = process.argv.slice(2);
if (!rcgain || !src) {
  console.error("usage: node design_diagnosis.mjs RCGAIN SOURCE_DIR");
  process.exit(2);
}
const chromium = await chromiumOrSkip(src);
const { check, failures } = checks();

const tmp = fs.mkdtempSync(path.join(os.tmpdir(), "rcgain-diagnosis-"));
const data = path.resolve(src, "data");

/// A bundled case rewritten with absolute file names and `edit` applied, written to tmp.
function caseWith(name, edit) {
  const file = path.join(data, "cases", name + ".json");
  const c = JSON.parse(fs.readFileSync(file, "utf8"));
  for (const k of ["robot", "reference", "bounds"])
    if (typeof c[k] === "string") c[k] = path.resolve(path.dirname(file), c[k]);
  edit(c);
  const out = path.join(tmp, name + "-" + Math.random().toString(36).slice(2) + ".json");
  fs.writeFileSync(out, JSON.stringify(c));
  return out;
}

const serve = (caseFile) => serveWith(rcgain, [caseFile, "--no-pareto", "--out", path.join(tmp, "saved"), "--quiet"], 120000);
const stop = (server) => stopWith(server, "SIGINT");

const browser = await chromium.launch({ executablePath: chromiumPath, args: ["--no-sandbox"] });
try {
  // 1. the map ranged to where (40) can hold
  {
    const low = caseWith("paper", (c) => { c.gains.Kd = 5; });
    const { server, url } = await serve(low);
    const page = await browser.newPage({ viewport: { width: 1400, height: 1100 } });
    await page.goto(url);
    await page.waitForFunction(() => document.getElementById("map").dataset.ready, null, { timeout: 60000 });
    const note = await page.textContent("#map-note");
    const m = note.match(/λm\{Kd\} ≥ ([0-9.e+-]+) \(at α = ([0-9.e+-]+)\)/);
    check(!!m && note.includes("the map is ranged to where (40) can hold"), "the page says it ranged the map: " + note);
    const cert = note.match(/(\d+) of (\d+) grid points certified/);
    check(!!cert && Number(cert[1]) > 0, "points are certified in the ranged map: " + (cert ? cert[0] : note));
    if (m) {
      const k0 = Number(m[1]);
      const range = await page.evaluate(() => document.getElementById("map")._fullLayout.yaxis.range);
      // the note prints k0 to 5 digits
      check(Math.abs(range[0] - 0.7 * k0) < 1e-4 * k0 && Math.abs(range[1] - 4 * k0) < 1e-4 * k0,
        `the λm{Kd} axis spans 0.7 to 4 times the least λm{Kd} of (40), ${k0}: [${range}]`);
      check(k0 > 5, `(40)'s least λm{Kd} ${k0} is above the case's 5, which is why nothing around it was certified`);
      // independently: Ipopt's least λm{Kd} for a γ every gain set meets is (40)'s alone
      const d = spawnSync(rcgain, ["design", low, "--target-gamma", "1e300", "--json", "-", "--quiet"], { encoding: "utf8" });
      const kd = d.status === 0 ? JSON.parse(d.stdout).lambda_min_Kd : NaN;
      check(Math.abs(kd - k0) <= 1e-4 * kd, `rcgain design --target-gamma 1e300 finds the same least λm{Kd}: ${kd} against the page's ${k0}`);
    }
    await page.close();
    check((await stop(server)) === 0, "rcgain serve stops on SIGINT with exit 0");
  }
  // 2. a simulation that does not complete says why
  {
    const { server, url } = await serve(caseWith("paper", (c) => { c.control = { ...(c.control || {}), rate: 1000 }; }));
    const page = await browser.newPage({ viewport: { width: 1400, height: 1100 } });
    await page.goto(url);
    await page.waitForFunction(() => {
      const s = document.getElementById("sim-status").textContent;
      return s !== "–" && !s.startsWith("simulating");
    }, null, { timeout: 60000 });
    const status = await page.textContent("#sim-status");
    check(status.startsWith("did not complete: rest diverged") && status.includes("the plots end where the run ended"),
      "the simulation panel says the run diverged: " + status);
    const err = await page.getAttribute("#sim-error", "data-value");
    const errText = await page.textContent("#sim-error");
    check(err === "" && errText.startsWith("not measured"), "no error is shown for the diverged run: " + errText);
    await page.close();
    check((await stop(server)) === 0, "rcgain serve stops on SIGINT with exit 0");
  }
  // 3. no gain set can meet the conditions: tune's diagnosis on the page
  {
    const { server, url } = await serve(caseWith("ur5", (c) => {
      delete c.coordinates;
      c.bounds = path.join(data, "bounds", "ur5.joint.json");
      c.bounds_form = "norm";
    }));
    const page = await browser.newPage({ viewport: { width: 1400, height: 1100 } });
    await page.goto(url);
    await page.waitForFunction(() => document.getElementById("map").dataset.ready, null, { timeout: 60000 });
    const note = await page.textContent("#map-note");
    const need = note.match(/\(39\) with the margin needs lambda_min\(Kp\) >= ([0-9.e+-]+) \(c1 = ([0-9.e+-]+)\)/);
    check(!!need, "the page shows tune's diagnosis: " + note.slice(0, 300));
    if (need) check(Math.abs(Number(need[1]) - 1.01 * Number(need[2])) <= 0.01 * Number(need[2]), `it needs 1.01 c1: ${need[0]}`);
    check(note.includes("a control rate of at least"), "it says which control rate the necessary conditions need");
    await page.close();
    check((await stop(server)) === 0, "rcgain serve stops on SIGINT with exit 0");
  }
} finally {
  await browser.close();
}
fs.rmSync(tmp, { recursive: true, force: true });
console.log(failures() ? `${failures()} check(s) failed` : "all checks passed");
process.exit(failures() ? 1 : 0);
