/* IDSICE scenario editor: every section of idsice-scenario/1 in the browser (docs/dashboard.md, "Editor").
 *
 * The panel is generated from the JSON Schema the server publishes (GET /api/v1/scenario-schema):
 * the sections and their order, each field's title, unit ("unit", read from the field's name by
 * the core), bounds, choices, default and description (its help text). Nothing about a field is
 * written here. An edit is checked against the schema in the page, then by the server
 * (POST /api/v1/scenarios/validate: the cross-field rules); only a valid value goes to the live
 * session, through the dashboard's hook (window.IDSICE.setScenarioField), so every card, plot and
 * the 3D view follow. An invalid value keeps its error next to its field and is not sent.
 *
 * Also here: the table of the 2n elements (attitude.failed_elements: each one stuck at an angle)
 * and the redundancy table (POST /api/v1/failure-table: every single and double failure, computed
 * by idsice_core.mission.compliance.evaluate_failure_table).
 */
(() => {
  "use strict";
  const H = window.IDSICE;
  if (!H) return;

  const el = H.el;
  const getPath = (obj, path) => path.reduce((o, k) => (o == null ? undefined : o[k]), obj);
  const setPath = (obj, path, value) => {
    let o = obj;
    for (const k of path.slice(0, -1)) o = o[k];
    o[path[path.length - 1]] = value;
  };
  const dotted = (path) => path.join(".");
  const UNIT_TEXT = { "m^2": "m²", "kg m^2": "kg m²", "kg/m^3": "kg/m³", "1/(N m)^2": "1/(N m)²" };
  const unitText = (u) => (u ? UNIT_TEXT[u] || u : "");

  let schema = null;
  const fields = []; // one per editable scenario field: {path, widget, read(), write(v), setError(text)}

  // ---- the schema -------------------------------------------------------------------------
  function resolve(node) {
    while (node && node.$ref) node = schema.$defs[node.$ref.split("/").pop()];
    return node;
  }
  // {node: the schema of a non-null value, nullable}
  function valueSchema(prop) {
    const options = prop.anyOf || null;
    if (!options) return { node: resolve(prop), nullable: false };
    const nonNull = options.filter((o) => o.type !== "null");
    return { node: resolve(nonNull[0]), nullable: nonNull.length < options.length };
  }
  const fmtBound = (x) => String(x);
  // The range of a number schema in interval notation: [100, 1000], (0, 60], [0, ∞)
  function rangeText(node) {
    const lo = node.minimum ?? node.exclusiveMinimum, hi = node.maximum ?? node.exclusiveMaximum;
    const left = lo == null ? "(−∞" : `${node.minimum != null ? "[" : "("}${fmtBound(lo)}`;
    const right = hi == null ? "∞)" : `${fmtBound(hi)}${node.maximum != null ? "]" : ")"}`;
    return `${left}, ${right}`;
  }
  // Why a value breaks its schema (type, bounds, choices, length), or null.
  function schemaError(node, value, unit) {
    if (node.enum && !node.enum.includes(value)) return `must be one of ${node.enum.join(", ")}`;
    if (node.type === "number" || node.type === "integer") {
      if (typeof value !== "number" || !Number.isFinite(value)) return "must be a number";
      if (node.type === "integer" && !Number.isInteger(value)) return "must be an integer";
      const out = (node.minimum != null && value < node.minimum) || (node.maximum != null && value > node.maximum)
        || (node.exclusiveMinimum != null && value <= node.exclusiveMinimum)
        || (node.exclusiveMaximum != null && value >= node.exclusiveMaximum);
      if (out) return `${value} is outside the range ${rangeText(node)}${unit ? ` ${unitText(unit)}` : ""}`;
      if (node.multipleOf && Math.abs(value / node.multipleOf - Math.round(value / node.multipleOf)) > 1e-9) {
        return `must be a multiple of ${node.multipleOf}`;
      }
    }
    if (node.type === "string" && typeof value === "string") {
      if (node.maxLength != null && value.length > node.maxLength) return `at most ${node.maxLength} characters`;
      if (node.minLength != null && value.length < node.minLength) return `at least ${node.minLength} characters`;
    }
    return null;
  }

  // ---- one field --------------------------------------------------------------------------
  // A scalar box: its text is a number (or text), empty = "not set" (null where the schema allows
  // it, else the field's default, shown).
  function scalarInput(node, { id, label }) {
    if (node.enum) {
      const select = el("select", { id });
      for (const v of node.enum) select.append(el("option", { value: JSON.stringify(v), textContent: String(v) }));
      return { input: select, read: () => JSON.parse(select.value), write: (v) => { select.value = JSON.stringify(v); } };
    }
    if (node.type === "boolean") {
      const box = el("input", { id, type: "checkbox" });
      return { input: box, read: () => box.checked, write: (v) => { box.checked = Boolean(v); } };
    }
    const numeric = node.type === "number" || node.type === "integer";
    const long = node.type === "string" && node.maxLength > 1000; // free text (the description)
    const box = long ? el("textarea", { id, rows: 2 }) : el("input", { id, type: "text", spellcheck: false });
    box.setAttribute("aria-label", label);
    if (numeric) {
      box.inputMode = "decimal";
      box.placeholder = rangeText(node);
      for (const k of ["minimum", "maximum", "exclusiveMinimum", "exclusiveMaximum"]) if (node[k] != null) box.dataset[k] = String(node[k]);
    }
    return {
      input: box,
      read: () => {
        const text = box.value.trim();
        if (text === "") return undefined; // not set
        if (!numeric) return box.value;
        return Number(text); // NaN for text that is no number: the schema check names it
      },
      write: (v) => { box.value = v == null ? "" : String(v); },
    };
  }

  function fieldRow(path, prop) {
    const { node, nullable } = valueSchema(prop);
    const id = `ed-${path.join("-")}`;
    const unit = prop.unit;
    const label = el("label", { htmlFor: id, textContent: `${path[path.length - 1]}${unit ? ` (${unitText(unit)})` : ""}` }); // the file's own name
    label.title = `${dotted(path)}${prop.description ? `: ${prop.description}` : ""}`;
    const help = el("small", { className: "ed-help", textContent: prop.description || "" });
    const error = el("div", { className: "ed-error", role: "alert" });
    error.dataset.testid = `err-${dotted(path)}`;
    const row = el("div", { className: "ed-field" });
    row.dataset.path = dotted(path);
    let widget;
    if (node.type === "array" && node.prefixItems) {
      widget = vectorInput(path, node, nullable, prop, id);
    } else {
      const one = scalarInput(node, { id, label: dotted(path) });
      widget = {
        input: one.input,
        read: () => {
          const v = one.read();
          if (v !== undefined) return { value: v, check: () => schemaError(node, v, unit) };
          if (nullable) return { value: null, check: () => null };
          return { value: structuredClone(prop.default), check: () => (prop.default === undefined ? "must be set" : null) };
        },
        write: one.write,
      };
    }
    row.append(label, widget.input, error, help);
    const field = {
      path, row, widget,
      setError(text) { error.textContent = text || ""; row.classList.toggle("invalid", Boolean(text)); row.dataset.invalid = text ? "1" : ""; },
      invalid: () => row.dataset.invalid === "1",
    };
    const commit = () => commitField(field);
    for (const input of row.querySelectorAll("input, select, textarea")) input.addEventListener("change", commit);
    fields.push(field);
    return row;
  }

  // A fixed-length vector ([roll, pitch, yaw], the inertia override, the TLE's two lines); a
  // nullable one has a "set" box (unticked: null, e.g. inertia from the geometry).
  function vectorInput(path, node, nullable, prop, id) {
    const wrap = el("div", { className: "ed-vector", id });
    const items = node.prefixItems.map((itemProp, j) => {
      const item = resolve(itemProp);
      const one = scalarInput(item, { id: `${id}-${j}`, label: `${dotted(path)}[${j}]` });
      if (item.type === "string") one.input.classList.add("ed-wide");
      wrap.append(one.input);
      return { item, one };
    });
    let setBox = null;
    if (nullable) {
      setBox = el("input", { type: "checkbox", title: `untick: null (${prop.description || "not set"})` });
      setBox.setAttribute("aria-label", `${dotted(path)} set`);
      wrap.prepend(el("label", { className: "ed-set" }, setBox, "set"));
      setBox.addEventListener("change", () => {
        if (setBox.checked && items.every(({ one }) => one.read() === undefined)) {
          const start = Array.isArray(prop.default) ? prop.default : items.map(({ item }) => (item.type === "string" ? "" : item.minimum ?? 0));
          items.forEach(({ one }, j) => one.write(start[j]));
        }
        for (const { one } of items) one.input.disabled = !setBox.checked;
      });
    }
    return {
      input: wrap,
      read: () => {
        if (setBox && !setBox.checked) return { value: null, check: () => null };
        const values = items.map(({ one }) => one.read());
        const value = values.map((v, j) => (v === undefined ? (Array.isArray(prop.default) ? prop.default[j] : v) : v));
        return {
          value,
          check: () => {
            for (let j = 0; j < items.length; j++) {
              if (value[j] === undefined) return `component ${j + 1} must be set`;
              const why = schemaError(items[j].item, value[j], prop.unit);
              if (why) return `component ${j + 1}: ${why}`;
            }
            return null;
          },
        };
      },
      write: (v) => {
        if (setBox) setBox.checked = v != null;
        items.forEach(({ one }, j) => { one.write(v == null ? null : v[j]); one.input.disabled = Boolean(setBox) && v == null; });
      },
    };
  }

  // A section (or a nested object such as attitude.lqr): its fields in the schema's order.
  function group(path, prop, depth) {
    const { node, nullable } = valueSchema(prop);
    const box = el(depth === 0 ? "details" : "fieldset", { className: depth === 0 ? "ed-section" : "ed-group" });
    box.dataset.section = dotted(path);
    const title = path[path.length - 1];
    if (depth === 0) {
      box.append(el("summary", { textContent: title, title: node.description || "" }));
    } else {
      box.append(el("legend", { textContent: `${title}${nullable ? " (null: the model's defaults)" : ""}`, title: prop.description || node.description || "" }));
    }
    if (nullable) box.append(nullableObject(path, node, box));
    for (const [name, child] of Object.entries(node.properties)) {
      const sub = valueSchema(child);
      if (sub.node.type === "object" && sub.node.properties) {
        box.append(group([...path, name], child, depth + 1));
      } else if (sub.node.type === "array" && sub.node.items && resolve(sub.node.items).type === "object") {
        box.append(el("p", { className: "ed-note", textContent: `${name}: in the element table below` }));
      } else if (!("const" in sub.node)) {
        box.append(fieldRow([...path, name], child));
      }
    }
    return box;
  }

  // A nullable object (environment.solar_cycle): ticked, its defaults are written and can be
  // edited; unticked (null), its fields are disabled.
  function nullableObject(path, node, fieldset) {
    const box = el("input", { type: "checkbox" });
    box.setAttribute("aria-label", `${dotted(path)} set`);
    const row = el("div", { className: "ed-field" }, el("label", {}, box, ` set ${path[path.length - 1]} (unticked: null)`));
    row.dataset.path = dotted(path);
    const defaults = Object.fromEntries(Object.entries(node.properties).map(([k, p]) => [k, p.default]));
    const field = {
      path, row,
      widget: { read: () => ({ value: box.checked ? (getPath(H.getScenario(), path) || defaults) : null, check: () => null }),
        write: (v) => {
          box.checked = v != null;
          for (const input of fieldset.querySelectorAll("input, select, textarea")) if (input !== box) input.disabled = v == null;
        } },
      setError(text) { row.dataset.invalid = text ? "1" : ""; row.title = text || ""; },
      invalid: () => row.dataset.invalid === "1",
    };
    box.addEventListener("change", () => commitField(field));
    fields.push(field);
    return row;
  }

  // ---- an edit: the schema, then the server, then the live session -------------------------
  async function serverCheck(candidate) {
    try {
      return { scenario: await H.postJSON("/api/v1/scenarios/validate", candidate) };
    } catch (e) {
      return { error: e.detail ? e.detail.map((d) => (d.path ? `${d.path}: ${d.msg}` : d.msg)).join("; ") : e.message };
    }
  }
  async function commitField(field) {
    const { value, check } = field.widget.read();
    const why = check();
    field.ticket = (field.ticket || 0) + 1;
    const ticket = field.ticket;
    if (why) { field.setError(`${dotted(field.path)}: ${why}`); return; } // not sent
    const candidate = H.getScenario();
    setPath(candidate, field.path, value);
    const checked = await serverCheck(candidate);
    if (ticket !== field.ticket) return; // a newer edit of this field is on its way
    if (checked.error) { field.setError(checked.error); return; } // not sent
    field.setError("");
    H.setScenarioField(field.path, getPath(checked.scenario, field.path));
    field.widget.write(getPath(checked.scenario, field.path));
  }

  function syncFields(scenario) {
    for (const f of fields) {
      if (f.invalid() || (f.row.contains(document.activeElement) && document.activeElement !== document.body)) continue;
      f.widget.write(getPath(scenario, f.path));
    }
  }

  // ---- the element table: each of the 2n elements stuck or free ------------------------------
  const FAILED = ["attitude", "failed_elements"];
  let elementsOf = -1; // the sail count the table was built for
  function elementSchema() {
    const list = schema.$defs.AttitudeSpec.properties.failed_elements;
    return resolve(list.items);
  }
  function buildElementTable(scenario) {
    const n = scenario.spacecraft.sail_count;
    if (n === elementsOf) return;
    elementsOf = n;
    const spec = elementSchema().properties;
    const body = document.querySelector("#ed-elements tbody");
    body.replaceChildren();
    for (let sail = 0; sail < n; sail++) {
      for (const element of [1, 2]) {
        const tr = el("tr");
        tr.dataset.sail = String(sail);
        tr.dataset.element = String(element);
        tr.dataset.testid = `element-s${sail}e${element}`;
        const stuck = el("input", { type: "checkbox" });
        stuck.setAttribute("aria-label", `s${sail}e${element} stuck`);
        const angle = el("input", { type: "text", value: "0", inputMode: "decimal", placeholder: rangeText(spec.stuck_deg) });
        angle.setAttribute("aria-label", `s${sail}e${element} stuck angle`);
        const error = el("span", { className: "ed-error" });
        tr.append(el("td", { textContent: `s${sail}e${element}` }), el("td", { textContent: String(sail) }),
          el("td", { textContent: element === 1 ? "1 (z = +l/2)" : "2 (z = −l/2)" }), el("td", {}, stuck), el("td", {}, angle, error));
        body.append(tr);
        stuck.addEventListener("change", commitElements);
        angle.addEventListener("change", () => { if (stuck.checked) commitElements(); });
      }
    }
  }
  function syncElements(scenario) {
    buildElementTable(scenario);
    const failed = getPath(scenario, FAILED) || [];
    for (const tr of document.querySelectorAll("#ed-elements tbody tr")) {
      const [stuck, angle] = tr.querySelectorAll("input");
      if (tr.dataset.invalid === "1" || tr.contains(document.activeElement)) continue;
      const f = failed.find((x) => x.sail === Number(tr.dataset.sail) && x.element === Number(tr.dataset.element));
      stuck.checked = Boolean(f);
      if (f) angle.value = String(f.stuck_deg);
    }
  }
  let elementsTicket = 0;
  async function commitElements() {
    const spec = elementSchema().properties;
    const failed = [];
    let bad = false;
    for (const tr of document.querySelectorAll("#ed-elements tbody tr")) {
      const [stuck, angle] = tr.querySelectorAll("input");
      const error = tr.querySelector(".ed-error");
      const deg = angle.value.trim() === "" ? 0 : Number(angle.value);
      const why = stuck.checked ? schemaError(spec.stuck_deg, deg, spec.stuck_deg.unit) : null;
      error.textContent = why ? `stuck_deg: ${why}` : "";
      tr.dataset.invalid = why ? "1" : "";
      bad = bad || Boolean(why);
      if (stuck.checked) failed.push({ sail: Number(tr.dataset.sail), element: Number(tr.dataset.element), stuck_deg: deg });
    }
    const note = document.querySelector("#ed-elements-error");
    if (bad) return; // not sent
    const ticket = ++elementsTicket;
    const candidate = H.getScenario();
    setPath(candidate, FAILED, failed);
    const checked = await serverCheck(candidate);
    if (ticket !== elementsTicket) return;
    note.textContent = checked.error || "";
    if (checked.error) return;
    H.setScenarioField(FAILED, getPath(checked.scenario, FAILED));
  }

  // ---- the redundancy table (POST /api/v1/failure-table) ------------------------------------
  let rowDocs = null; // FailureRowResults' fields: unit and description, from /openapi.json
  let redundancyFor = null; // the scenario the table was computed for (JSON)
  const COLUMNS = ["elements", "stuck_deg", "three_axis", "rank", "min_envelope_Nm", "reachable_mode", "face_on_area_m2",
    "face_on_fraction", "cd_area_m2", "lifetime_days", "rule_5y", "rule_25y"];
  async function computeRedundancy() {
    const scenario = H.getScenario();
    const status = document.querySelector("#ed-redundancy-status");
    const button = document.querySelector("#ed-redundancy-run");
    button.disabled = true;
    status.textContent = "computing on the server (every single and double failure: seconds)…";
    try {
      if (!rowDocs) {
        const api = await fetch("/openapi.json").then((r) => r.json());
        rowDocs = api.components.schemas.FailureRowResults.properties;
      }
      const answer = await H.postJSON("/api/v1/failure-table", scenario);
      redundancyFor = JSON.stringify(scenario);
      showRedundancy(answer.failure_table);
      status.textContent = `${answer.failure_table.length} failures of ${2 * scenario.spacecraft.sail_count} elements`;
      markRedundancyStale(H.getScenario());
    } catch (e) {
      status.textContent = `redundancy table: ${e.message}`;
    } finally {
      button.disabled = false;
    }
  }
  function cellText(name, v) {
    if (v == null) return "–";
    if (typeof v === "boolean") return v ? "yes" : "no";
    if (Array.isArray(v)) return v.map((x) => (typeof x === "number" ? H.fmt(x, 3) : x)).join(", ");
    if (typeof v === "number") return name === "rank" ? String(v) : H.fmt(v, 4);
    return String(v);
  }
  function showRedundancy(rows) {
    const table = document.querySelector("#ed-redundancy");
    const head = el("tr");
    for (const name of COLUMNS) {
      const doc = rowDocs[name] || {};
      const u = doc.unit && doc.unit !== "-" ? ` (${unitText(doc.unit)})` : "";
      head.append(el("th", { textContent: `${name}${u}`, title: doc.description || "" }));
    }
    const body = el("tbody");
    for (const row of rows) {
      const tr = el("tr");
      tr.dataset.elements = row.elements.join(" ");
      tr.classList.toggle("lost", !row.three_axis);
      for (const name of COLUMNS) {
        const td = el("td", { textContent: cellText(name, row[name]) });
        td.dataset.field = name;
        td.dataset.value = JSON.stringify(row[name]);
        tr.append(td);
      }
      body.append(tr);
    }
    table.replaceChildren(el("thead", {}, head), body);
  }
  function markRedundancyStale(scenario) {
    const table = document.querySelector("#ed-redundancy");
    const stale = redundancyFor != null && redundancyFor !== JSON.stringify(scenario);
    table.classList.toggle("stale", stale);
    table.dataset.stale = stale ? "1" : "";
    document.querySelector("#ed-redundancy-note").textContent = stale ? "computed for an earlier design: compute it again" : "";
  }

  // ---- the panel ------------------------------------------------------------------------------
  function build() {
    const panel = el("section", { id: "editor", className: "ed-panel" });
    panel.setAttribute("aria-label", "scenario editor");
    panel.append(el("h2", { textContent: "Scenario editor" }),
      el("p", { className: "ed-note", textContent: "Every field of idsice-scenario/1, from the server's JSON Schema: units, bounds "
        + "and help text are the schema's. An empty box is not set (null where allowed, else the default). A value the schema "
        + "or the server refuses shows its error here and is not sent." }));
    panel.append(el("div", { className: "ed-top" }, fieldRow(["name"], schema.properties.name),
      fieldRow(["description"], schema.properties.description)));
    for (const [name, prop] of Object.entries(schema.properties)) {
      if (valueSchema(prop).node.type === "object") panel.append(group([name], prop, 0));
    }
    // the elements and the redundancy table
    const elements = el("details", { className: "ed-section", open: true });
    elements.dataset.section = "elements";
    const spec = elementSchema();
    elements.append(el("summary", { textContent: "element failures (attitude.failed_elements)", title: spec.description || "" }),
      el("p", { className: "ed-note", textContent: `${spec.properties.element.description}. A stuck element holds its angle `
        + `(${spec.properties.stuck_deg.description}) in the attitude loop and the de-orbit.` }));
    const table = el("table", { id: "ed-elements", className: "ed-table" });
    table.append(el("thead", {}, el("tr", {}, ...["element", "sail", "element (z)", "stuck", `angle (${unitText(spec.properties.stuck_deg.unit)})`]
      .map((t) => el("th", { textContent: t })))), el("tbody"));
    elements.append(table, el("div", { id: "ed-elements-error", className: "ed-error" }));
    const run = el("button", { id: "ed-redundancy-run", type: "button", textContent: "Compute the redundancy table" });
    run.dataset.testid = "btn-redundancy";
    run.addEventListener("click", computeRedundancy);
    elements.append(el("h3", { textContent: "Redundancy: every single and double failure" }), run,
      el("span", { id: "ed-redundancy-status", className: "ed-note" }), el("div", { id: "ed-redundancy-note", className: "ed-error" }),
      el("div", { className: "ed-scroll" }, el("table", { id: "ed-redundancy", className: "ed-table" })));
    panel.append(elements);
    const footer = document.querySelector("body > footer");
    document.body.insertBefore(panel, footer);
  }

  async function start() {
    try {
      const res = await fetch("/api/v1/scenario-schema");
      if (!res.ok) throw new Error(`HTTP ${res.status}`);
      schema = await res.json();
    } catch (e) {
      return; // the dashboard's status line already says when the server is away
    }
    build();
    const scenario = H.getScenario();
    if (scenario) { syncFields(scenario); syncElements(scenario); }
    H.onResults((kind) => {
      if (kind !== "update") return;
      const now = H.getScenario();
      syncFields(now);
      syncElements(now);
      markRedundancyStale(now);
    });
    document.body.dataset.editorReady = "1";
  }
  start();
})();
