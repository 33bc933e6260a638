/* IDSICE batch-study page: define a study over one or two scenario fields (a grid, or a random
   or Latin-hypercube Monte Carlo with distributions; an axis may set linked fields too, as
   F10.7 with F10.7a), run it through POST /api/v1/studies, watch its progress and plot the
   results (line, heat map or scatter, uPlot) in the unit chosen for the output.
   The page computes nothing itself: cases, outputs, units and unit factors come from the API. */
"use strict";

const API = "/api/v1";
const $ = (id) => document.getElementById(id);
/** Where the dashboard leaves its current design for "Study this design" (static/study-link.js). */
const BASE_KEY = "idsice.study.base";
const state = {
  catalogue: null, baseline: null, base: null, fields: [], job: null, status: null, study: null,
  results: null, resultsOf: null, chart: null, chartSpec: null, timer: null, units: {},
};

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

// --- units: an output's declared unit (the catalogue) and the unit chosen to show it in -------
function declaredUnit(name) {
  const o = state.catalogue && state.catalogue.outputs[name];
  return o && o.unit && o.unit !== "-" ? o.unit : "";
}
/** {unit: size of one unit in the declared unit} for an output (GET /studies/catalogue). */
function unitChoices(name) {
  const u = declaredUnit(name);
  return (state.catalogue && state.catalogue.display_units[u]) || (u ? { [u]: 1 } : {});
}
function chosenUnit(name) {
  const choices = unitChoices(name);
  const u = state.units[name];
  if (u && u in choices) return u;
  if ("h" in choices && declaredUnit(name) === "s") return "h"; // re-entry times read best in hours
  return declaredUnit(name);
}
/** An output's value in its chosen unit (display only: the data stay in the declared unit). */
function shown(name, v) {
  const factor = unitChoices(name)[chosenUnit(name)] || 1;
  return typeof v === "number" && Number.isFinite(v) ? v / factor : v;
}
const unitText = (name) => (chosenUnit(name) ? ` [${chosenUnit(name)}]` : "");
/** A column's CSV name with its unit: deorbit.reentry_s in hours is deorbit.reentry_h. */
function csvColumn(name) {
  const declared = declaredUnit(name), unit = chosenUnit(name);
  if (!declared) return name;
  const token = (u) => u.replace(/\^/g, "").replace(/\s+/g, "").replace(/\//g, "_per_");
  const suffix = `_${token(declared)}`;
  return name.endsWith(suffix) ? name.slice(0, -suffix.length) + `_${token(unit)}` : `${name}_${token(unit)}`;
}

/** Numeric leaves of a scenario: the fields a range axis can sweep. */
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
/** Links that a field's axis proposes: F10.7 moves with F10.7a, as on the dashboard. */
const DEFAULT_LINKS = { "environment.f107": "environment.f107a", "environment.f107a": "environment.f107" };
/** The two numbers each way of giving an axis's values takes (grid: a range; Monte Carlo: a distribution). */
const PARAMS = {
  range: ["From", "To"], uniform: ["Low", "High"], loguniform: ["Low", "High"], normal: ["Mean", "Std"], lognormal: ["Median", "Sigma (of ln x)"],
};
const mc = () => $("design-kind").value !== "grid";

function buildAxis(n) {
  const box = $(`axis${n}`);
  const id = (name) => `axis${n}-${name}`;
  const field = (name, text, input) => el("div", { className: name }, el("label", { htmlFor: id(name), id: `${id(name)}-label`, textContent: text }), input);
  const number = (name, extra = {}) => el("input", { id: id(name), type: "number", step: "any", ...extra });
  const dist = el("select", { id: id("dist") });
  setOptions(dist, [["uniform", "uniform"], ["loguniform", "log-uniform"], ["normal", "normal"], ["lognormal", "log-normal"]]);
  dist.dataset.testid = id("dist");
  const path = el("select", { id: id("path") });
  path.dataset.testid = id("path");
  const linked = el("select", { id: id("linked"), title: "another scenario field that takes this axis's value in every case" });
  linked.dataset.testid = id("linked");
  const body = el("div", { id: id("fields") },
    field("path", "Scenario field", path),
    el("div", { className: "row" },
      field("dist mc", "Distribution", dist),
      field("start", "From", number("start")),
      field("stop", "To", number("stop")),
      field("num grid", "Points", number("num", { min: 1, max: 10000, value: n === 1 ? 11 : 6, step: 1 }))),
    el("label", { className: "grid" }, el("input", { id: id("log"), type: "checkbox" }), " logarithmic spacing"),
    field("linked", "Linked field (set to the same value)", linked));
  box.append(body);
  for (const input of [$(id("start")), $(id("stop")), $(id("num"))]) input.dataset.testid = input.id;
  path.addEventListener("change", () => { prefillAxis(n); proposeLink(n); });
  dist.addEventListener("change", () => { showDesign(); prefillAxis(n); });
}

function fillAxisFields(n) {
  const fields = state.fields;
  setOptions($(`axis${n}-path`), fields.map((f) => [f.path, `${f.path} (base ${fmt(f.value)})`]));
  setOptions($(`axis${n}-linked`), [["", "none"], ...fields.map((f) => [f.path, f.path])]);
}

function baseValue(path) {
  const f = state.fields.find((x) => x.path === path);
  return f ? f.value : 1;
}

/** Sensible numbers for the axis's field and way of giving values, around the base value. */
function prefillAxis(n) {
  const v = baseValue($(`axis${n}-path`).value);
  const kind = mc() ? $(`axis${n}-dist`).value : "range";
  let a = v === 0 ? 0 : +(0.8 * v).toPrecision(4), b = v === 0 ? 1 : +(1.2 * v).toPrecision(4);
  if (kind === "normal") { a = v; b = v === 0 ? 1 : +Math.abs(0.05 * v).toPrecision(3); }
  if (kind === "lognormal") { a = v > 0 ? v : 1; b = 0.1; }
  $(`axis${n}-start`).value = a;
  $(`axis${n}-stop`).value = b;
  updateHint();
}
function proposeLink(n) {
  const link = DEFAULT_LINKS[$(`axis${n}-path`).value] || "";
  $(`axis${n}-linked`).value = link;
}

/** Show the inputs the design takes: points and spacing for a grid, distributions for Monte Carlo. */
function showDesign() {
  const isMc = mc();
  for (const node of document.querySelectorAll("#study-form .mc")) node.hidden = !isMc;
  for (const node of document.querySelectorAll("#study-form .grid")) node.hidden = isMc;
  for (const n of [1, 2]) {
    const [a, b] = PARAMS[isMc ? $(`axis${n}-dist`).value : "range"];
    $(`axis${n}-start-label`).textContent = a;
    $(`axis${n}-stop-label`).textContent = b;
  }
  updateHint();
}

function axisSpec(n) {
  const path = $(`axis${n}-path`).value;
  const a = +$(`axis${n}-start`).value, b = +$(`axis${n}-stop`).value;
  const linked = $(`axis${n}-linked`).value ? [$(`axis${n}-linked`).value] : [];
  if (!mc()) {
    return { path, range: { start: a, stop: b, num: +$(`axis${n}-num`).value, spacing: $(`axis${n}-log`).checked ? "log" : "linear" }, linked };
  }
  const kind = $(`axis${n}-dist`).value;
  const names = { uniform: ["low", "high"], loguniform: ["low", "high"], normal: ["mean", "std"], lognormal: ["median", "sigma"] }[kind];
  return { path, distribution: { kind, [names[0]]: a, [names[1]]: b }, linked };
}

function studyFromForm() {
  const axes = [axisSpec(1)];
  if ($("axis2-on").checked) axes.push(axisSpec(2));
  const outputs = [...$("outputs").selectedOptions].map((o) => o.value);
  const design = mc() ? { kind: $("design-kind").value, samples: +$("design-samples").value, seed: +$("design-seed").value } : { kind: "grid" };
  const study = { schema: "idsice-study/1", name: $("study-name").value, axes, design, outputs };
  if (state.base) study.base = state.base;
  return study;
}

/** Put a study (a loaded job's, or a file's) into the form, as far as the form can show it
 *  (its first two axes; a values axis shows its first and last value). */
function formFromStudy(study) {
  $("study-name").value = study.name || "";
  const own = study.base && JSON.stringify(study.base) !== JSON.stringify(state.baseline) ? study.base : null;
  setBase(own, own ? `the study's own (${own.name || "unnamed"})` : null);
  $("design-kind").value = study.design.kind;
  if (study.design.kind !== "grid") {
    $("design-samples").value = study.design.samples;
    $("design-seed").value = study.design.seed || 0;
  }
  $("axis2-on").checked = study.axes.length > 1;
  study.axes.slice(0, 2).forEach((axis, i) => {
    const n = i + 1;
    $(`axis${n}-path`).value = axis.path;
    $(`axis${n}-linked`).value = (axis.linked || [])[0] || "";
    if (axis.range) {
      $(`axis${n}-start`).value = axis.range.start;
      $(`axis${n}-stop`).value = axis.range.stop;
      $(`axis${n}-num`).value = axis.range.num;
      $(`axis${n}-log`).checked = axis.range.spacing === "log";
    } else if (axis.distribution) {
      const d = axis.distribution;
      $(`axis${n}-dist`).value = d.kind;
      const [a, b] = { uniform: [d.low, d.high], loguniform: [d.low, d.high], normal: [d.mean, d.std], lognormal: [d.median, d.sigma] }[d.kind];
      $(`axis${n}-start`).value = a;
      $(`axis${n}-stop`).value = b;
    } else if (axis.values) {
      $(`axis${n}-start`).value = axis.values[0];
      $(`axis${n}-stop`).value = axis.values[axis.values.length - 1];
      $(`axis${n}-num`).value = axis.values.length;
    }
  });
  for (const option of $("outputs").options) option.selected = study.outputs.includes(option.value);
  showDesign();
}

/** The settings of a study as text lines: [term, description]. */
function describeStudy(study) {
  const d = study.design;
  const lines = [["Design", d.kind === "grid" ? "grid (every combination)" : `${d.kind === "lhs" ? "Latin hypercube" : "random"}, ${d.samples} samples, seed ${d.seed}`]];
  study.axes.forEach((axis, i) => {
    let how;
    if (axis.range) how = `${axis.range.num} points ${axis.range.start} to ${axis.range.stop}${axis.range.spacing === "log" ? " (log)" : ""}`;
    else if (axis.distribution) {
      how = Object.entries(axis.distribution).filter(([, v]) => v !== null).map(([k, v]) => (k === "kind" ? v : `${k} ${v}`)).join(", ");
    } else how = `values ${JSON.stringify(axis.values)}`;
    const linked = axis.linked && axis.linked.length ? `; linked: ${axis.linked.join(", ")}` : "";
    lines.push([`Axis ${i + 1}`, `${axis.path}: ${how}${linked}`]);
  });
  lines.push(["Outputs", study.outputs.join(", ")]);
  lines.push(["Base", study.base && study.base.name ? study.base.name : "unnamed scenario"]);
  return lines;
}

function updateHint() {
  const n1 = +$("axis1-num").value || 0;
  const n2 = $("axis2-on").checked ? (+$("axis2-num").value || 0) : 1;
  const limit = state.catalogue ? state.catalogue.limits.cases_max : 0;
  const cases = mc() ? (+$("design-samples").value || 0) : n1 * n2;
  $("size-hint").textContent = `${cases} cases (at most ${limit.toLocaleString()} per study)`;
  $("axis2-fields").classList.toggle("disabled", !$("axis2-on").checked);
}

/** The scenario every case starts from: the dashboard's design, a loaded study's, or the baseline (null). */
function setBase(scenario, label) {
  state.base = scenario;
  state.fields = numericFields(scenario || state.baseline);
  const keep = [1, 2].map((n) => [$(`axis${n}-path`).value, $(`axis${n}-linked`).value]);
  for (const n of [1, 2]) fillAxisFields(n);
  [1, 2].forEach((n, i) => { $(`axis${n}-path`).value = keep[i][0]; $(`axis${n}-linked`).value = keep[i][1]; });
  $("base-line").textContent = `Base scenario: ${scenario ? label : "the paper's baseline"}`;
  $("base-reset").hidden = !scenario;
}

async function submit(event) {
  event.preventDefault();
  await startStudy(studyFromForm());
}
async function startStudy(study) {
  $("errors").textContent = "";
  try {
    const job = await getJSON(`${API}/studies`, { method: "POST", headers: { "Content-Type": "application/json" }, body: JSON.stringify(study) });
    openJob(job.id);
    refreshJobs();
  } catch (err) {
    $("errors").textContent = err.message;
  }
}
async function runFile(event) {
  const file = event.target.files[0];
  if (!file) return;
  let study;
  try { study = JSON.parse(await file.text()); } catch (err) { $("errors").textContent = `${file.name} is not JSON: ${err.message}`; return; }
  event.target.value = "";
  await startStudy(study);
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
  state.status = null;
  state.study = null;
  state.results = null;
  state.resultsOf = null;
  history.replaceState(null, "", `#job=${id}`);
  $("export-raw").href = `${API}/studies/${id}/results?format=csv`;
  $("export-json").href = `${API}/studies/${id}/results`;
  clearTimeout(state.timer);
  showSettings(id);
  poll();
}

/** A loaded job shows its settings: the study file the server keeps, in the form and as text. */
async function showSettings(id) {
  try {
    const study = await getJSON(`${API}/studies/${id}/study`);
    if (id !== state.job) return;
    state.study = study;
    formFromStudy(study);
    $("job-settings").replaceChildren(...describeStudy(study).flatMap(([term, text]) => [el("dt", { textContent: term }), el("dd", { textContent: text })]));
    $("job-settings-box").hidden = false;
    $("job-settings-box").open = true;
    document.body.dataset.settingsOf = id;
    draw();
  } catch (err) { $("errors").textContent = `settings: ${err.message}`; }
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
  $("delete").disabled = active;
  const select = $("plot-output");
  if ([...select.options].map((o) => o.value).join() !== status.outputs.join()) {
    setOptions(select, status.outputs.map((o) => [o, o]));
    fillUnits();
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

/** Delete a finished study and its files, once the user has confirmed it. */
async function deleteJob() {
  const id = state.job;
  if (!id || !state.status) return;
  const name = state.status.name || id.slice(0, 12);
  if (!window.confirm(`Delete the study "${name}" and all its results? This cannot be undone.`)) return;
  try {
    await getJSON(`${API}/studies/${id}?purge=true`, { method: "DELETE" });
  } catch (err) { $("errors").textContent = `delete: ${err.message}`; return; }
  state.job = state.status = state.study = state.results = state.resultsOf = null;
  history.replaceState(null, "", location.pathname);
  if (state.chart) { state.chart.destroy(); state.chart = null; }
  $("plot").replaceChildren();
  $("table").replaceChildren();
  $("colorbar").hidden = true;
  $("job-settings-box").hidden = true;
  $("delete").disabled = true;
  $("progress").value = 0;
  $("job-title").textContent = "Results";
  $("job-line").textContent = `deleted ${name}`;
  refreshJobs();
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

function fillUnits() {
  const out = $("plot-output").value;
  const choices = Object.keys(unitChoices(out));
  setOptions($("plot-unit"), choices.length ? choices.map((u) => [u, u]) : [["", "–"]]);
  $("plot-unit").value = chosenUnit(out);
  $("plot-unit").disabled = choices.length < 2;
}

/** An axis's label: its path, its linked fields after "=". */
function axisLabel(path) {
  const axis = state.study && state.study.axes.find((a) => a.path === path);
  return axis && axis.linked && axis.linked.length ? [path, ...axis.linked].join(" = ") : path;
}

const PLOT_HEIGHT = 420;
function draw() {
  const res = state.results, status = state.status;
  if (!res || !status) return;
  const out = $("plot-output").value || status.outputs[0];
  const cols = res.columns;
  const rows = res.rows.map((r) => Object.fromEntries(cols.map((c, i) => [c, r[i]])));
  const axes = status.axes.map((a) => a.path);
  const sampled = state.study ? state.study.design.kind !== "grid" : false;
  const width = Math.max(240, $("plot").clientWidth - 4);
  if (state.chart) { state.chart.destroy(); state.chart = null; }
  $("plot").replaceChildren();
  $("colorbar").hidden = true;
  const num = (v) => (typeof v === "number" && Number.isFinite(v) ? v : null);
  const yLabel = out + unitText(out);
  let spec;
  if (axes.length === 1) {
    const pts = rows.map((r) => [num(r[axes[0]]), num(shown(out, r[out]))]).filter((p) => p[0] !== null).sort((a, b) => a[0] - b[0]);
    const series = { label: yLabel, stroke: "#2f6fd6", width: 2, points: { show: true, size: sampled ? 5 : 6, fill: "#2f6fd6" }, spanGaps: false,
      ...(sampled ? { paths: () => null } : {}) };
    spec = {
      opts: { width, height: PLOT_HEIGHT, scales: { x: { time: false } }, series: [{ label: axisLabel(axes[0]) }, series],
        axes: [{ label: axisLabel(axes[0]) }, { label: yLabel, size: 70 }] },
      data: [pts.map((p) => p[0]), pts.map((p) => p[1])],
      legend: [{ label: yLabel, stroke: series.stroke, width: 2, points: sampled }],
    };
  } else {
    const vals = rows.map((r) => num(shown(out, r[out]))).filter((v) => v !== null);
    const lo = vals.length ? Math.min(...vals) : 0, hi = vals.length ? Math.max(...vals) : 1;
    const tOf = (v) => (hi > lo ? (v - lo) / (hi - lo) : 0.5);
    let hook, scales, data;
    if (!sampled) {
      const xs = [...new Set(rows.map((r) => num(r[axes[0]])).filter((v) => v !== null))].sort((a, b) => a - b);
      const ys = [...new Set(rows.map((r) => num(r[axes[1]])).filter((v) => v !== null))].sort((a, b) => a - b);
      const cells = rows.map((r) => ({ x: xs.indexOf(num(r[axes[0]])), y: ys.indexOf(num(r[axes[1]])), v: num(shown(out, r[out])) })).filter((c) => c.x >= 0 && c.y >= 0);
      const ex = edges(xs), ey = edges(ys);
      scales = { x: { time: false, range: [ex[0], ex[ex.length - 1]] }, y: { range: [ey[0], ey[ey.length - 1]] } };
      data = [[ex[0], ex[ex.length - 1]], [null, null]];
      hook = (u) => {
        const ctx = u.ctx;
        ctx.save();
        for (const c of cells) {
          const x0 = u.valToPos(ex[c.x], "x", true), x1 = u.valToPos(ex[c.x + 1], "x", true);
          const y0 = u.valToPos(ey[c.y], "y", true), y1 = u.valToPos(ey[c.y + 1], "y", true);
          ctx.fillStyle = c.v === null ? "#c8ccd4" : colour(tOf(c.v));
          ctx.fillRect(Math.min(x0, x1), Math.min(y0, y1), Math.abs(x1 - x0) + 0.5, Math.abs(y1 - y0) + 0.5);
        }
        ctx.restore();
      };
    } else {
      // Monte Carlo over two axes: each case a dot at its sampled values, coloured by the output
      const pts = rows.map((r) => ({ x: num(r[axes[0]]), y: num(r[axes[1]]), v: num(shown(out, r[out])) })).filter((p) => p.x !== null && p.y !== null);
      const span = (k) => { const v = pts.map((p) => p[k]); const a = Math.min(...v), b = Math.max(...v); const pad = (b - a) * 0.04 || 0.5; return [a - pad, b + pad]; };
      scales = { x: { time: false, range: pts.length ? span("x") : [0, 1] }, y: { range: pts.length ? span("y") : [0, 1] } };
      data = [scales.x.range, [null, null]];
      hook = (u) => {
        const ctx = u.ctx, r = Math.max(2, u.bbox.width / 220); // canvas pixels: the same look on the page and in the export
        ctx.save();
        for (const p of pts) {
          ctx.fillStyle = p.v === null ? "#c8ccd4" : colour(tOf(p.v));
          ctx.beginPath();
          ctx.arc(u.valToPos(p.x, "x", true), u.valToPos(p.y, "y", true), r, 0, 2 * Math.PI);
          ctx.fill();
        }
        ctx.restore();
      };
    }
    spec = {
      opts: { width, height: PLOT_HEIGHT, scales, series: [{ label: axisLabel(axes[0]) }, { label: axisLabel(axes[1]), stroke: "transparent", points: { show: false } }],
        axes: [{ label: axisLabel(axes[0]) }, { label: axisLabel(axes[1]), size: 70 }], legend: { show: false }, hooks: { draw: [hook] } },
      data,
      colorbar: { lo, hi, colour, loText: fmt(lo), hiText: fmt(hi), text: `${yLabel}; grey: failed or none` },
    };
    const cb = $("cb").getContext("2d");
    for (let i = 0; i < 240; i++) { cb.fillStyle = colour(i / 239); cb.fillRect(i, 0, 1, 12); }
    $("cb-min").textContent = fmt(lo);
    $("cb-max").textContent = `${fmt(hi)}${unitText(out)} — ${out}; grey: failed or none`;
    $("colorbar").hidden = false;
  }
  state.chartSpec = { ...spec, title: `${status.name || "study " + state.job.slice(0, 12)}: ${out}` };
  state.chart = new uPlot(spec.opts, spec.data, $("plot"));
  $("plot").dataset.drawn = `${state.job}:${out}:${chosenUnit(out)}`;
  drawTable(cols, rows);
}

function drawTable(cols, rows) {
  const shownRows = rows.slice(0, 200);
  const visible = cols.filter((c) => c !== "error");
  const outputs = new Set(state.status.outputs); // an axis may share an output's name (deorbit.mass_kg): it keeps its own unit
  const head = el("tr", {}, ...visible.map((c) => el("th", { textContent: outputs.has(c) ? `${c}${unitText(c)}` : c })));
  const body = shownRows.map((r) => el("tr", {}, ...visible.map((c) => (c === "status" && r.status !== "ok"
    ? el("td", { className: "failed", title: r.error || "", textContent: "failed" })
    : el("td", { textContent: fmt(outputs.has(c) ? shown(c, r[c]) : r[c]) })))));
  const more = rows.length > shownRows.length
    ? [el("tr", {}, el("td", { colSpan: cols.length, textContent: `… ${rows.length - shownRows.length} more rows in the export` }))] : [];
  $("table").replaceChildren(head, ...body, ...more);
}

// --- exports: as the dashboard's, for a report ---------------------------------------------------
function download(name, blob) {
  const a = el("a", { href: URL.createObjectURL(blob), download: name });
  document.body.appendChild(a);
  a.click();
  setTimeout(() => { URL.revokeObjectURL(a.href); a.remove(); }, 0);
}
const fileStem = () => `study-${(state.job || "plot").slice(0, 12)}`;

/** Every row as CSV (UTF-8), the outputs in their chosen units and named with them. */
function studyCSV() {
  const res = state.results;
  if (!res) return null;
  const outputs = new Set(state.status.outputs);
  const esc = (v) => (v === null || v === undefined ? "" : typeof v === "string" || typeof v === "object"
    ? `"${(typeof v === "string" ? v : JSON.stringify(v)).replace(/"/g, '""')}"` : String(v));
  const lines = [res.columns.map((c) => (outputs.has(c) ? csvColumn(c) : c)).join(",")];
  for (const row of res.rows) lines.push(row.map((v, i) => esc(outputs.has(res.columns[i]) ? shown(res.columns[i], v) : v)).join(","));
  return lines.join("\n") + "\n";
}
function exportCsv() {
  const text = studyCSV();
  if (text) download(`${fileStem()}.csv`, new Blob([text], { type: "text/csv;charset=utf-8" }));
}
async function exportPng() {
  const spec = state.chartSpec;
  if (!state.chart || !spec) return;
  const { canvas, ...layout } = await IdsicePlotExport.render(spec.opts, spec.data, {
    title: spec.title, cssWidth: state.chart.width, legend: spec.legend || [], colorbar: spec.colorbar || null });
  $("plot").dataset.export = JSON.stringify({ title: spec.title, colorbar: Boolean(spec.colorbar), ...layout }); // read by the browser tests
  canvas.toBlob((blob) => download(`${fileStem()}.png`, blob), "image/png");
}

// --- start -------------------------------------------------------------------------------------
/** The dashboard's current design, left by its "Study this design" link (static/study-link.js). */
function dashboardBase() {
  if (!/from=dashboard/.test(location.hash)) return null;
  try { return JSON.parse(sessionStorage.getItem(BASE_KEY) || "null"); } catch (err) { return null; }
}

async function init() {
  for (const n of [1, 2]) buildAxis(n);
  try {
    const [catalogue, baseline] = await Promise.all([getJSON(`${API}/studies/catalogue`), getJSON(`${API}/scenarios/baseline`)]);
    state.catalogue = catalogue;
    state.baseline = baseline.scenario || baseline;
  } catch (err) {
    $("errors").textContent = `cannot reach the API: ${err.message}`;
    return;
  }
  const fromDashboard = dashboardBase();
  setBase(fromDashboard, fromDashboard ? `the dashboard's design (${fromDashboard.name || "unnamed"})` : null);
  $("axis1-path").value = "deorbit.mass_kg";
  $("axis2-path").value = "environment.f107";
  prefillAxis(1);
  proposeLink(1);
  proposeLink(2);
  $("axis2-start").value = 70; $("axis2-stop").value = 250;
  setOptions($("outputs"), Object.entries(state.catalogue.outputs).map(([name, o]) =>
    [name, `${name}${o.unit && o.unit !== "-" ? " [" + o.unit + "]" : ""}`, o.description]));
  $("outputs").value = "deorbit.reentry_s";
  for (const id of ["axis1-num", "axis2-num", "axis2-on", "design-samples"]) $(id).addEventListener("input", updateHint);
  $("axis2-on").addEventListener("change", updateHint);
  $("design-kind").addEventListener("change", () => { showDesign(); prefillAxis(1); prefillAxis(2); });
  $("base-reset").addEventListener("click", () => setBase(null));
  $("study-form").addEventListener("submit", submit);
  $("study-file").addEventListener("change", runFile);
  $("cancel").addEventListener("click", cancel);
  $("delete").addEventListener("click", deleteJob);
  $("plot-output").addEventListener("change", () => { fillUnits(); draw(); });
  $("plot-unit").addEventListener("change", () => { state.units[$("plot-output").value] = $("plot-unit").value; draw(); });
  $("export-png").addEventListener("click", exportPng);
  $("export-csv").addEventListener("click", exportCsv);
  let width = $("plot").clientWidth;
  window.addEventListener("resize", () => { if ($("plot").clientWidth !== width) { width = $("plot").clientWidth; draw(); } });
  showDesign();
  refreshJobs();
  document.body.dataset.ready = "1";
  const m = location.hash.match(/job=([0-9a-f]{32})/);
  if (m) openJob(m[1]);
}

init();
