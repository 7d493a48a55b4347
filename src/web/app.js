// rcgain serve's design page. Every number shown comes from the server's JSON API (cmd_serve.cpp):
// the γ map, the certificate, the simulation, the front; this file only draws them (Plotly) and
// sends the chosen gains. Text from the server is inserted with textContent, never as HTML.
"use strict";

const state = { info: null, g: { alpha: 1, kp: 1, kd: 1, kD1: 1 }, map: null, front: [], seq: { cert: 0, sim: 0, map: 0 } };
const $ = (id) => document.getElementById(id);
const fmt = (v, p = 4) => (v === null || v === undefined || !Number.isFinite(v) ? "–" : Number(v).toPrecision(p));

async function api(path, body) {
  const init = body === undefined ? {} : { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) };
  const r = await fetch(path, init);
  const j = await r.json();
  if (!r.ok) throw new Error(j.error || r.statusText);
  return j;
}

// the sliders are logarithmic over the gain box
const keys = ["alpha", "kp", "kd", "kD1"];
function range(key) {
  const b = state.info.box;
  const r = { alpha: b.alpha, kp: [Math.max(b.kp[0], 1e-3), b.kp[1]], kd: [Math.max(b.kd[0], 1e-3), b.kd[1]], kD1: [Math.max(b.kD1[0], 1e-3), b.kD1[1]] }[key];
  return [Math.log(r[0]), Math.log(r[1])];
}
function toSlider(key, v) {
  const [lo, hi] = range(key);
  return Math.round((1000 * (Math.log(v) - lo)) / (hi - lo));
}
function fromSlider(key, s) {
  const [lo, hi] = range(key);
  return Math.exp(lo + ((hi - lo) * s) / 1000);
}
function showGains() {
  for (const k of keys) {
    $(k).value = Number(state.g[k]).toPrecision(6);
    $(k + "-range").value = toSlider(k, state.g[k]);
  }
}

let timer = null;
function changed({ remap = false } = {}) {
  showGains();
  clearTimeout(timer);
  timer = setTimeout(() => {
    certify();
    simulate();
    const m = state.map;
    const outside = m && (state.g.alpha < m.alpha[0] || state.g.alpha > m.alpha[1] || state.g.kd < m.kd[0] || state.g.kd > m.kd[1]);
    if (remap || !m || outside || m.kp !== state.g.kp || m.kD1 !== state.g.kD1) drawMap(remap || outside || !m);
    else markMap();
  }, 120);
}

async function certify() {
  const seq = ++state.seq.cert;
  try {
    const c = await api("/api/certify", state.g);
    if (seq !== state.seq.cert) return;
    const v = $("verdict");
    v.textContent = c.certified ? "CERTIFIED: global asymptotic stability and finite L2 gain" : "NOT CERTIFIED";
    v.className = "verdict " + (c.certified ? "ok" : "bad");
    // γ bounds the L2 gain only where every condition holds
    const failing = c.condition_ratios.filter((cd) => !cd.holds).map((cd) => "(" + cd.id + ")");
    const certified = c.certified && c.gamma !== null;
    $("gamma").textContent = certified ? "γ ≤ " + fmt(c.gamma, 6) : "– (not certified: " + (failing.join(", ") || "δ ≤ 0") + " fails)";
    $("gamma").dataset.value = certified ? String(c.gamma) : "";
    const tb = $("conditions").querySelector("tbody");
    tb.replaceChildren();
    for (const cd of c.condition_ratios) {
      const tr = document.createElement("tr");
      const cells = ["(" + cd.id + ")", fmt(cd.lhs, 5), cd.rhs === null ? "unbounded" : fmt(cd.rhs, 5),
        cd.rhs === null ? "–" : fmt(cd.lhs - cd.rhs, 4), fmt(cd.ratio, 4), cd.holds ? (cd.keeps_margin ? "yes" : "yes, under the margin") : "NO"];
      cells.forEach((t, i) => {
        const td = document.createElement("td");
        td.textContent = t;
        if (i === 5) td.className = cd.holds ? "ok" : "bad";
        if (i === 0) td.title = cd.statement;
        tr.appendChild(td);
      });
      tb.appendChild(tr);
    }
  } catch (e) {
    $("verdict").textContent = "error: " + e.message;
    $("verdict").className = "verdict bad";
  }
}

async function simulate() {
  const seq = ++state.seq.sim;
  $("sim-status").textContent = "simulating…";
  try {
    const s = await api("/api/simulate", state.g);
    if (seq !== state.seq.sim) return;
    const lim = state.info.torque_limits;
    // a run that did not complete says why (its plots hold only what came before)
    const why = s.scenarios.filter((x) => x.status !== "completed").map((x) => x.name + " " + x.status + (x.message ? ": " + x.message : ""));
    $("sim-status").textContent = (s.completed ? "completed" : "did not complete: " + why.join("; ") + "; the plots end where the run ended") +
      ` (${s.controller}, ${s.scenarios.length} scenario(s), ${fmt(s.seconds, 2)} s)` + (s.torques_within_limits ? "" : "; a torque limit is exceeded");
    $("sim-error").textContent = s.final_period_max_error === null ? "not measured (the run did not complete)" : fmt(s.final_period_max_error, 4) + " rad";
    $("sim-error").dataset.value = s.final_period_max_error === null ? "" : String(s.final_period_max_error);
    const frac = s.scenarios[0].torque_fraction.map((f, i) => (f === null ? "–" : f.toFixed(3)));
    $("sim-torque").textContent = frac.join(", ");
    $("sim-scenario").textContent = "(scenario " + s.series.scenario + ")";
    const t = s.series.t;
    const errTraces = s.series.abs_error.map((e, i) => ({ x: t, y: e.map((v) => Math.max(v, 1e-9)), name: "joint " + (i + 1), mode: "lines" }));
    Plotly.react("error-plot", errTraces, {
      margin: { l: 60, r: 10, t: 10, b: 40 }, xaxis: { title: { text: "t (s)" } },
      yaxis: { title: { text: "|q_i − q_d,i| (rad)" }, type: "log" }, legend: { orientation: "h" },
    }, { displayModeBar: false });
    const uTraces = s.series.u.map((u, i) => ({ x: t, y: u, name: "u" + (i + 1), mode: "lines" }));
    lim.forEach((l, i) => {
      if (l === null) return;
      for (const sgn of [1, -1]) uTraces.push({ x: [t[0], t[t.length - 1]], y: [sgn * l, sgn * l], mode: "lines", showlegend: false,
        line: { dash: "dash", width: 1, color: "#888" }, name: "±τmax " + (i + 1), hoverinfo: "name" });
    });
    Plotly.react("torque-plot", uTraces, {
      margin: { l: 60, r: 10, t: 10, b: 40 }, xaxis: { title: { text: "t (s)" } }, yaxis: { title: { text: "u_i (N m); dashed: ±τmax" } },
      legend: { orientation: "h" },
    }, { displayModeBar: false });
  } catch (e) {
    if (seq === state.seq.sim) $("sim-status").textContent = "error: " + e.message;
  }
}

async function drawMap(recentre) {
  const seq = ++state.seq.map;
  const g = state.g;
  const prev = state.map;
  let alpha = recentre || !prev ? [Math.max(1e-3, 0.2 * g.alpha), 3 * g.alpha] : prev.alpha;
  let kd = recentre || !prev ? [Math.max(1e-3, 0.3 * g.kd), 3 * g.kd] : prev.kd;
  try {
    let m = await api("/api/contour", { kp: g.kp, kD1: g.kD1, alpha, kd, n: 100 });
    if (seq !== state.seq.map) return;
    // nothing certified around the point although (39) holds: range the map to where (40) can hold
    // at this λm{Kp} (the server's least λm{Kd} over the box of α), so the certified region is in view
    let ranged = "";
    if ((recentre || !prev) && m.certified_points === 0 && m.holds39 && m.kd40_min !== null && m.alpha_at_kd40_min !== null) {
      const a0 = m.alpha_at_kd40_min, k0 = m.kd40_min;
      alpha = [Math.max(1e-3, 0.2 * a0), 5 * a0];
      kd = [0.7 * k0, 4 * k0];
      m = await api("/api/contour", { kp: g.kp, kD1: g.kD1, alpha, kd, n: 100 });
      if (seq !== state.seq.map) return;
      ranged = "No gain set near the point is certified: the map is ranged to where (40) can hold, λm{Kd} ≥ " + fmt(k0, 5) +
        " (at α = " + fmt(a0, 4) + "). ";
    }
    state.map = { alpha, kd, kp: g.kp, kD1: g.kD1 };
    const mask = m.gamma.map((row) => row.map((v) => (v === null ? 0 : 1)));
    const traces = [{
      type: "heatmap", x: m.alpha, y: m.kd, z: mask, showscale: false, zmin: 0, zmax: 1,
      colorscale: [[0, "#f1f1f1"], [1, "#d3e5f6"]], hovertemplate: "α %{x:.4g}<br>λm{Kd} %{y:.4g}<extra></extra>", name: "certified region",
    }];
    // one contour trace of log10 γ (one trace with labelled levels each took seconds to draw in a
    // software-rendered browser); the colour bar reads in γ
    const lz = m.gamma.map((row) => row.map((v) => (v === null ? null : Math.log10(v))));
    const finite = lz.flat().filter((v) => v !== null);
    if (finite.length) {
      const lo = Math.min(...finite), hi = Math.max(...finite);
      const size = Math.max((hi - lo) / 12, 1e-6);
      const ticks = [];
      for (let v = Math.ceil(lo * 4) / 4; v <= hi; v += 0.25) ticks.push(v);
      traces.push({
        type: "contour", x: m.alpha, y: m.kd, z: lz, hoverinfo: "skip", name: "γ", ncontours: 12,
        contours: { start: lo + size / 2, end: hi, size, coloring: "lines" }, line: { width: 1.3 }, colorscale: "Viridis",
        colorbar: { title: { text: "γ" }, tickvals: ticks, ticktext: ticks.map((v) => fmt(10 ** v, 2)), thickness: 12 },
      });
    }
    traces.push({ x: m.alpha, y: m.boundary40, mode: "lines", name: "(40): λm{Kd} = R40(α, λm{Kp})", line: { color: "#c0392b", dash: "dash" }, hoverinfo: "skip" });
    traces.push({ x: [m.alpha38, m.alpha38], y: [kd[0], kd[1]], mode: "lines", name: "(38): α = kD1/kc1", line: { color: "#e67e22", dash: "dot" }, hoverinfo: "skip" });
    traces.push({ x: [g.alpha], y: [g.kd], mode: "markers", name: "chosen", marker: { symbol: "star", size: 14, color: "#d62728" }, hoverinfo: "skip" });
    const layout = {
      margin: { l: 60, r: 10, t: 10, b: 45 }, xaxis: { title: { text: "α" }, range: alpha }, yaxis: { title: { text: "λm{Kd}" }, range: kd },
      legend: { orientation: "h", y: -0.18 }, hovermode: "closest",
    };
    await Plotly.react("map", traces, layout, { displayModeBar: false });
    const diag = state.info.diagnosis_text ? state.info.diagnosis_text + " " : "";
    $("map-note").textContent = diag + ranged + (m.holds39 ? "" : "(39) fails at this λm{Kp} (≤ c1 = " + fmt(m.c1, 5) + "): no point is certified. ") +
      m.certified_points + " of " + m.alpha.length * m.kd.length + " grid points certified" +
      (m.min_gamma === null ? "" : "; least γ on the grid " + fmt(m.min_gamma, 4));
    $("map").dataset.ready = String(seq);
  } catch (e) {
    $("map-note").textContent = "error: " + e.message;
  }
}

function markMap() {
  const gd = $("map");
  if (!gd.data) return;
  const i = gd.data.length - 1;
  Plotly.restyle(gd, { x: [[state.g.alpha]], y: [[state.g.kd]] }, [i]);
}

async function pollFront() {
  try {
    const p = await api("/api/pareto");
    $("pareto-status").textContent = p.status === "ready" ? p.points.length + " points: " + p.message :
      p.status === "off" ? "no front (rcgain serve --no-pareto)" : p.status + ": " + p.message;
    if (p.status === "running") {
      setTimeout(pollFront, 1500);
      return;
    }
    state.front = p.points;
    if (!p.points.length) return;
    Plotly.react("pareto", [{
      x: p.points.map((q) => q.gamma), y: p.points.map((q) => q.error), mode: "lines+markers+text", text: p.points.map((q, i) => String(i + 1)),
      textposition: "top right", customdata: p.points.map((q, i) => i), marker: { size: 10, color: "#1f5fa8" }, line: { shape: "hv", width: 1 },
      hovertemplate: "γ %{x:.4g}<br>error %{y:.3g} rad<extra>point %{text}</extra>",
    }], {
      margin: { l: 70, r: 10, t: 10, b: 45 }, xaxis: { title: { text: "certified γ" }, type: "log" },
      yaxis: { title: { text: "final-period max error (rad)" }, type: "log" }, showlegend: false, hovermode: "closest",
    }, { displayModeBar: false });
    $("pareto").on("plotly_click", (ev) => {
      const q = state.front[ev.points[0].customdata];
      state.g = { alpha: q.alpha, kp: q.kp, kd: q.kd, kD1: q.kD1 };
      changed({ remap: true });
    });
  } catch (e) {
    $("pareto-status").textContent = "error: " + e.message;
  }
}

async function save() {
  const st = $("save-status");
  st.className = "";
  st.textContent = "certifying and verifying (all scenarios, the RK4 agreement run, the L2 gain measured)…";
  st.dataset.path = "";
  try {
    const r = await api("/api/save", { ...state.g, name: $("save-name").value });
    st.textContent = r.message + " (" + fmt(r.seconds, 2) + " s)";
    st.className = r.status === "saved" ? "ok" : "bad";
    if (r.path) st.dataset.path = r.path;
  } catch (e) {
    st.textContent = "error: " + e.message;
    st.className = "bad";
  }
}

async function main() {
  state.info = await api("/api/info");
  const inf = state.info;
  $("case-line").textContent = `${inf.case}: ${inf.joints} joints; c1 = ${fmt(inf.c1, 5)}, c2 = ${fmt(inf.c2, 5)}, kc1 = ${fmt(inf.kc1, 5)}, ` +
    `λM{M} = ${fmt(inf.lambda_max_M, 5)}; τmax = ${inf.torque_limits.map((l) => fmt(l, 4)).join(", ")}; ` +
    (inf.control_rate === null ? "continuous controller" : `controller at ${inf.control_rate} Hz`);
  const cg = inf.gains;
  const least = (a) => (1 + inf.margin) * a * inf.kc1;
  const caseGains = () => ({ alpha: cg.alpha, kp: Math.min(...[].concat(cg.Kp)), kd: Math.min(...[].concat(cg.Kd)), kD1: cg.kD1 });
  state.g = caseGains();
  for (const k of keys) {
    $(k + "-range").addEventListener("input", (e) => {
      state.g[k] = fromSlider(k, Number(e.target.value));
      changed();
    });
    $(k).addEventListener("change", (e) => {
      const v = Number(e.target.value);
      if (Number.isFinite(v) && v > 0) state.g[k] = v;
      changed();
    });
  }
  $("kD1-least").addEventListener("click", () => {
    state.g.kD1 = least(state.g.alpha);
    changed();
  });
  $("case-gains").addEventListener("click", () => {
    state.g = caseGains();
    changed({ remap: true });
  });
  $("recentre").addEventListener("click", () => drawMap(true));
  $("save").addEventListener("click", save);
  await drawMap(true);
  $("map").on("plotly_click", (ev) => {
    const pt = ev.points[0];
    state.g.alpha = pt.x;
    state.g.kd = pt.y;
    changed();
  });
  changed();
  pollFront();
}

main().catch((e) => {
  $("case-line").textContent = "error: " + e.message;
});
