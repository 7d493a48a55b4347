// What the browser tests share (design_loop.mjs, design_diagnosis.mjs): Debian's chromium driven by
// playwright-core from tools/web (tools/setup.sh installs both; without them a test exits 77,
// skipped, saying so), the check log, and an rcgain serve started on a free port.
import { spawn } from "node:child_process";
import fs from "node:fs";
import path from "node:path";
import { pathToFileURL } from "node:url";

export const chromiumPath = "/usr/bin/chromium";

/// playwright-core's chromium, or exit 77 when it or the browser is missing.
export async function chromiumOrSkip(src) {
  const pwPath = path.resolve(src, "tools/web/node_modules/playwright-core/index.mjs");
  if (!fs.existsSync(chromiumPath) || !fs.existsSync(pwPath)) {
    console.log(`SKIP: needs ${chromiumPath} (Debian chromium) and ${pwPath} (npm ci in tools/web); tools/setup.sh installs both`);
    process.exit(77);
  }
  return (await import(pathToFileURL(pwPath).href)).chromium;
}

/// check(ok, what) prints each check; failures() counts those that failed.
export function checks() {
  let failed = 0;
  return {
    check(ok, what) {
      console.log((ok ? "ok   " : "FAIL ") + what);
      if (!ok) failed++;
    },
    failures: () => failed,
  };
}

/// rcgain serve ARGS... --port 0 started; resolves to { server, url } once it prints its address.
export async function serve(rcgain, args, timeoutMs) {
  const server = spawn(rcgain, ["serve", ...args, "--port", "0"], { stdio: ["ignore", "pipe", "inherit"] });
  const url = await new Promise((resolve, reject) => {
    let out = "";
    const timer = setTimeout(() => reject(new Error(`rcgain serve printed no address in ${timeoutMs / 1000} s: ` + out)), timeoutMs);
    server.stdout.on("data", (d) => {
      out += d;
      const m = out.match(/http:\/\/127\.0\.0\.1:\d+\//);
      if (m) {
        clearTimeout(timer);
        resolve(m[0]);
      }
    });
    server.on("exit", (code) => reject(new Error("rcgain serve exited " + code + ": " + out)));
  });
  return { server, url };
}

/// Sends `signal` to the server; resolves to its exit code.
export function stop(server, signal) {
  server.kill(signal);
  return new Promise((resolve) => server.on("exit", (c) => resolve(c)));
}
