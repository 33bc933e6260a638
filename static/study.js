/* IDSICE batch-study page: define a sweep over one or two scenario fields, run it through
   POST /api/v1/studies, watch its progress and plot the results (line or heat map, uPlot).
   The page computes nothing itself: cases, outputs and units come from the API. */
"use strict";

const API = "/api/v1";
const $ = (id) => document.getElementById(id);
const state = { catalogue: null, fields: [], job: null, status: null, results: null, resultsOf: null, chart: null, timer: null };

// --- helpers -------------------------------------------------------------------------------
async function getJSON(url, options) {
  const r = await fetch(url, options);
  const body = r.status === 204 ? null : await r.json().catch(() => null);
  if (!r.ok) {
    const detail = body && body.detail;
    const text = Array.isArray(detail) ? detail.map((d) => `${d.path || d.loc.join(".")}: ${d.msg}`).join("\n") : (detail || r.statusText);
    throw new Error(text);
  }
  return body;
}

/** An element with properties (textContent, className, value, title, dataset...) and children:
 *  the page builds its DOM this way, never from HTML text, so no name or message can inject markup. */
function el(tag, props = {}, ...children) {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(props)) {
    if (key === "dataset") Object.assign(node.dataset, value);
    else node[key] = value;
  }
  node.append(...children);
  return node;
}

/** Replace a select's options by [value, text, title?] triples. */
function setOptions(select, items) {
  select.replaceChildren(...items.map(([value, text, title]) => el("option", { value, textContent: text, ...(title ? { title } : {}) })));
}

function fmt(v) {
  if (v === null || v === undefined) return "–";
  if (typeof v === "number") return Math.abs(v) >= 1e5 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(4) : +v.toPrecision(6) + "";
  if (typeof v === "object") return JSON.stringify(v);
  return String(v);
}

function unitOf(name) {
  const o = state.catalogue && state.catalogue.outputs[name];
  return o && o.unit && o.unit !== "-" ? ` [${o.unit}]` : "";
}

/** Numeric leaves of the baseline scenario: the fields a range axis can sweep. */
function numericFields(obj, prefix = "") {
  const out = [];
  for (const [key, value] of Object.entries(obj)) {
    if (!prefix && ["schema", "name", "description"].includes(key)) continue;
    const path = prefix ? `${prefix}.${key}` : key;
    if (typeof value === "number") out.push({ path, value });
    else if (Array.isArray(value) && value.length && value.every((x) => typeof x === "number")) value.forEach((x, i) => out.push({ path: `${path}.${i}`, value: x }));
    else if (value && typeof value === "object" && !Array.isArray(value)) out.push(...numericFields(value, path));
  }
  return out;
}

// --- the form ------------------------------------------------------------------------------
function fillAxis(n, path) {
  const select = $(`axis${n}-path`);
  setOptions(select, state.fields.map((f) => [f.path, `${f.path} (baseline ${fmt(f.value)})`]));
  select.value = path;
  const prefill = () => {
    const f = state.fields.find((x) => x.path === select.value);
    const v = f ? f.value : 1;
    $(`axis${n}-start`).value = v === 0 ? 0 : +(0.8 * v).toPrecision(4);
    $(`axis${n}-stop`).value = v === 0 ? 1 : +(1.2 * v).toPrecision(4);
    updateHint();
  };
  select.addEventListener("change", prefill);
  prefill();
}

function axisSpec(n) {
  return {
    path: $(`axis${n}-path`).value,
    range: { start: +$(`axis${n}-start`).value, stop: +$(`axis${n}-stop`).value, num: +$(`axis${n}-num`).value,
             spacing: $(`axis${n}-log`).checked ? "log" : "linear" },
  };
}

function studyFromForm() {
  const axes = [axisSpec(1)];
  if ($("axis2-on").checked) axes.push(axisSpec(2));
  const outputs = [...$("outputs").selectedOptions].map((o) => o.value);
  return { schema: "idsice-study/1", name: $("study-name").value, axes, design: { kind: "grid" }, outputs };
}

function updateHint() {
  const n1 = +$("axis1-num").value || 0;
  const n2 = $("axis2-on").checked ? (+$("axis2-num").value || 0) : 1;
  const limit = state.catalogue ? state.catalogue.limits.cases_max : 0;
  $("size-hint").textContent = `${n1 * n2} cases (at most ${limit.toLocaleString()} per study)`;
  $("axis2-fields").style.opacity = $("axis2-on").checked ? 1 : 0.4;
}

async function submit(event) {
  event.preventDefault();
  $("errors").textContent = "";
  try {
    const job = await getJSON(`${API}/studies`, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(studyFromForm()) });
    openJob(job.id);
    refreshJobs();
  } catch (err) {
    $("errors").textContent = err.message;
  }
}

// --- jobs ------------------------------------------------------------------------------------
async function refreshJobs() {
  try {
    const jobs = await getJSON(`${API}/studies`);
    const items = jobs.slice(0, 12).map((j) => {
      const li = el("li", { dataset: { id: j.id }, textContent: `${j.name || j.id.slice(0, 8)} — ${j.state}, ${j.n_done}/${j.n_cases}` });
      li.addEventListener("click", () => openJob(j.id));
      return li;
    });
    $("jobs").replaceChildren(...(items.length ? items : [el("li", { textContent: "none" })]));
  } catch (err) { /* the list is a convenience */ }
}

function openJob(id) {
  state.job = id;
  state.results = null;
  state.resultsOf = null;
  history.replaceState(null, "", `#job=${id}`);
  $("export-csv").href = `${API}/studies/${id}/results?format=csv`;
  $("export-json").href = `${API}/studies/${id}/results`;
  clearTimeout(state.timer);
  poll();
}

async function poll() {
  const id = state.job;
  if (!id) return;
  let status;
  try {
    status = await getJSON(`${API}/studies/${id}`);
  } catch (err) {
    $("job-line").textContent = err.message;
    return;
  }
  if (id !== state.job) return;
  state.status = status;
  const active = status.state === "queued" || status.state === "running";
  $("job-title").textContent = `Results: ${status.name || id.slice(0, 12)}`;
  $("progress").value = status.progress || 0;
  const rate = status.cases_per_s ? `, ${status.cases_per_s.toFixed(0)} cases/s` : "";
  $("job-line").replaceChildren(el("span", { className: `state ${status.state}`, textContent: status.state }),
    ` ${status.n_done}/${status.n_cases} cases, ${status.n_failed} failed${rate}${status.error ? " — " + status.error : ""}`);
  $("cancel").disabled = !active;
  const outputs = status.outputs;
  const select = $("plot-output");
  if ([...select.options].map((o) => o.value).join() !== outputs.join()) {
    setOptions(select, outputs.map((o) => [o, `${o}${unitOf(o)}`]));
  }
  // While the job runs only its progress is polled; its rows are fetched once it has ended,
  // page by page (a 100,000-case study is not fetched again every 2 s).
  if (!active && state.resultsOf !== id) {
    try {
      state.results = await fetchRows(id);
      state.resultsOf = id;
      draw();
    } catch (err) { $("errors").textContent = `results: ${err.message}`; }
  }
  if (active) state.timer = setTimeout(poll, 1000);
  else refreshJobs();
}

/** Every finished row of a study, in pages of ROWS_PER_PAGE: {columns, rows}. */
const ROWS_PER_PAGE = 20000;
async function fetchRows(id) {
  let offset = 0, columns = null;
  const rows = [];
  while (offset !== null) {
    const page = await getJSON(`${API}/studies/${id}/results?offset=${offset}&limit=${ROWS_PER_PAGE}`);
    if (id !== state.job) throw new Error("another study was opened");
    columns = page.columns;
    for (const r of page.rows) rows.push(r);
    offset = page.next_offset;
  }
  return { columns, rows };
}

async function cancel() {
  if (!state.job) return;
  try { await getJSON(`${API}/studies/${state.job}`, { method: "DELETE" }); } catch (err) { $("errors").textContent = err.message; }
  poll();
}

// --- plots -----------------------------------------------------------------------------------
const VIRIDIS = [[68, 1, 84], [59, 82, 139], [33, 145, 140], [94, 201, 98], [253, 231, 37]];

function colour(t) {
  const x = Math.min(Math.max(t, 0), 1) * (VIRIDIS.length - 1);
  const i = Math.min(Math.floor(x), VIRIDIS.length - 2);
  const f = x - i;
  const c = VIRIDIS[i].map((a, k) => Math.round(a + f * (VIRIDIS[i + 1][k] - a)));
  return `rgb(${c[0]},${c[1]},${c[2]})`;
}

function edges(values) {
  // cell boundaries half-way between neighbours (a single value gets a unit-wide cell)
  if (values.length === 1) return [values[0] - 0.5, values[0] + 0.5];
  const e = [values[0] - (values[1] - values[0]) / 2];
  for (let i = 0; i < values.length - 1; i++) e.push((values[i] + values[i + 1]) / 2);
  e.push(values[values.length - 1] + (values[values.length - 1] - values[values.length - 2]) / 2);
  return e;
}

function draw() {
  const res = state.results, status = state.status;
  if (!res || !status) return;
  const out = $("plot-output").value || status.outputs[0];
  const cols = res.columns;
  const rows = res.rows.map((r) => Object.fromEntries(cols.map((c, i) => [c, r[i]])));
  const axes = status.axes.map((a) => a.path);
  const width = Math.max(360, $("plot").clientWidth - 4);
  if (state.chart) { state.chart.destroy(); state.chart = null; }
  $("plot").replaceChildren();
  $("colorbar").hidden = true;
  const num = (v) => (typeof v === "number" && Number.isFinite(v) ? v : null);
  if (axes.length === 1) {
    const pts = rows.map((r) => [num(r[axes[0]]), num(r[out])]).filter((p) => p[0] !== null).sort((a, b) => a[0] - b[0]);
    const data = [pts.map((p) => p[0]), pts.map((p) => p[1])];
    state.chart = new uPlot({
      width, height: 420, scales: { x: { time: false } },
      series: [{ label: axes[0] }, { label: out + unitOf(out), stroke: "#2f6fd6", width: 2, points: { show: true, size: 6 }, spanGaps: false }],
      axes: [{ label: axes[0] }, { label: out + unitOf(out), size: 70 }],
    }, data, $("plot"));
  } else {
    const xs = [...new Set(rows.map((r) => num(r[axes[0]])).filter((v) => v !== null))].sort((a, b) => a - b);
    const ys = [...new Set(rows.map((r) => num(r[axes[1]])).filter((v) => v !== null))].sort((a, b) => a - b);
    const cells = rows.map((r) => ({ x: xs.indexOf(num(r[axes[0]])), y: ys.indexOf(num(r[axes[1]])), v: num(r[out]) })).filter((c) => c.x >= 0 && c.y >= 0);
    const vals = cells.map((c) => c.v).filter((v) => v !== null);
    const lo = vals.length ? Math.min(...vals) : 0, hi = vals.length ? Math.max(...vals) : 1;
    const ex = edges(xs), ey = edges(ys);
    state.chart = new uPlot({
      width, height: 420,
      scales: { x: { time: false, range: [ex[0], ex[ex.length - 1]] }, y: { range: [ey[0], ey[ey.length - 1]] } },
      series: [{ label: axes[0] }, { label: axes[1], stroke: "transparent", points: { show: false } }],
      axes: [{ label: axes[0] }, { label: axes[1], size: 70 }],
      legend: { show: false },
      hooks: {
        draw: [(u) => {
          const ctx = u.ctx;
          ctx.save();
          for (const c of cells) {
            const x0 = u.valToPos(ex[c.x], "x", true), x1 = u.valToPos(ex[c.x + 1], "x", true);
            const y0 = u.valToPos(ey[c.y], "y", true), y1 = u.valToPos(ey[c.y + 1], "y", true);
            ctx.fillStyle = c.v === null ? "#c8ccd4" : colour(hi > lo ? (c.v - lo) / (hi - lo) : 0.5);
            ctx.fillRect(Math.min(x0, x1), Math.min(y0, y1), Math.abs(x1 - x0) + 0.5, Math.abs(y1 - y0) + 0.5);
          }
          ctx.restore();
        }],
      },
    }, [[ex[0], ex[ex.length - 1]], [null, null]], $("plot"));
    const cb = $("cb").getContext("2d");
    for (let i = 0; i < 240; i++) { cb.fillStyle = colour(i / 239); cb.fillRect(i, 0, 1, 12); }
    $("cb-min").textContent = fmt(lo);
    $("cb-max").textContent = `${fmt(hi)}${unitOf(out)} — ${out}; grey: failed or none`;
    $("colorbar").hidden = false;
  }
  drawTable(cols, rows);
}

function drawTable(cols, rows) {
  const shown = rows.slice(0, 200);
  const visible = cols.filter((c) => c !== "error");
  const head = el("tr", {}, ...visible.map((c) => el("th", { textContent: c })));
  const body = shown.map((r) => el("tr", {}, ...visible.map((c) => (c === "status" && r.status !== "ok"
    ? el("td", { className: "failed", title: r.error || "", textContent: "failed" })
    : el("td", { textContent: fmt(r[c]) })))));
  const more = rows.length > shown.length
    ? [el("tr", {}, el("td", { colSpan: cols.length, textContent: `… ${rows.length - shown.length} more rows in the export` }))] : [];
  $("table").replaceChildren(head, ...body, ...more);
}

function exportPng() {
  if (!state.chart) return;
  const a = document.createElement("a");
  a.href = state.chart.ctx.canvas.toDataURL("image/png");
  a.download = `study-${(state.job || "plot").slice(0, 12)}.png`;
  a.click();
}

// --- start -------------------------------------------------------------------------------------
async function init() {
  try {
    const [catalogue, baseline] = await Promise.all([getJSON(`${API}/studies/catalogue`), getJSON(`${API}/scenarios/baseline`)]);
    state.catalogue = catalogue;
    state.fields = numericFields(baseline);
  } catch (err) {
    $("errors").textContent = `cannot reach the API: ${err.message}`;
    return;
  }
  fillAxis(1, "deorbit.mass_kg");
  fillAxis(2, "environment.f107");
  $("axis2-start").value = 70; $("axis2-stop").value = 250;
  setOptions($("outputs"), Object.entries(state.catalogue.outputs).map(([name, o]) =>
    [name, `${name}${o.unit && o.unit !== "-" ? " [" + o.unit + "]" : ""}`, o.description]));
  $("outputs").value = "deorbit.reentry_s";
  for (const id of ["axis1-num", "axis2-num", "axis2-on"]) $(id).addEventListener("input", updateHint);
  $("axis2-on").addEventListener("change", updateHint);
  $("study-form").addEventListener("submit", submit);
  $("cancel").addEventListener("click", cancel);
  $("plot-output").addEventListener("change", draw);
  $("export-png").addEventListener("click", exportPng);
  window.addEventListener("resize", () => draw());
  updateHint();
  refreshJobs();
  const m = location.hash.match(/job=([0-9a-f]{32})/);
  if (m) openJob(m[1]);
}

init();
