/* The disposal card: P(re-entry within 5 and 25 years), their 95 % intervals, the 90 % lifetime
 * interval (P5 / P50 / P95), its re-entry dates and the window sentence, streamed by POST /live/sessions/{id}/disposal (the compliance Monte Carlo's first
 * samples first, then refined to compliance.samples; the last estimate is POST
 * /api/v1/compliance's numbers). One stream at a time: a newer scenario aborts the older one.
 *
 * For the tests and the bench: body[data-disposal-seq] is the scenario seq of the estimate shown,
 * body[data-disposal-samples] its samples, body[data-disposal-final] "1" once it is final. */

import { F, val } from "../lib/fields.js";
import { fmtDays } from "../lib/format.js";
import { liveStream } from "./live.js";

const metric = (name) => document.querySelector(`[data-metric="${name}"]`);
let abort = null, timer = null;
// The stream starts this long after its scenario's refine answered (a drag's intermediate states
// do not each start one, and stop it, on the workers).
const SETTLE_MS = 150;

/** Writes text into the box name; its tooltip: the fields (one or a list) it shows, with their descriptions. */
function set(name, text, fields) {
  const box = metric(name);
  box.textContent = text;
  if (fields) box.title = [fields].flat().map((f) => `${f}: ${F(f).description}`).join("\n");
}
const percent = (p) => `${(100 * p).toFixed(1)} %`;
const interval = (ci) => `[${(100 * ci[0]).toFixed(1)}, ${(100 * ci[1]).toFixed(1)}] %`;
// A re-entry date (UTC ISO 8601 from the server) by its day, as the window sentence writes it.
const day = (iso) => (iso == null ? "beyond the horizon" : iso.slice(0, 10));
// The 90 % interval: P5 / P50 / P95 of the lifetimes and of the re-entry dates.
const LIFETIMES = ["disposal.p5_days", "disposal.p50_days", "disposal.p95_days"];
const DATES = ["disposal.reentry_date_p5", "disposal.reentry_date_p50", "disposal.reentry_date_p95"];
const BOXES = ["disposal_p5", "disposal_p25", "disposal_lifetimes", "disposal_dates", "disposal_window", "disposal_samples"];

/** Shows one estimate (an answer {disposal: results}). */
function show(r) {
  set("disposal_p5", `${percent(val(r, "disposal.p_5y"))} ${interval(val(r, "disposal.p_5y_ci95"))}`, "disposal.p_5y");
  set("disposal_p25", `${percent(val(r, "disposal.p_25y"))} ${interval(val(r, "disposal.p_25y_ci95"))}`, "disposal.p_25y");
  set("disposal_lifetimes", LIFETIMES.map((f) => fmtDays(val(r, f))).join(" / "), LIFETIMES);
  set("disposal_dates", DATES.map((f) => day(val(r, f))).join(" / "), DATES);
  set("disposal_window", val(r, "disposal.reentry_window"), "disposal.reentry_window");
  const final = val(r, "disposal.final");
  set("disposal_samples", `${val(r, "disposal.samples")} of ${val(r, "disposal.target_samples")}${final ? "" : ", refining…"}`,
    "disposal.samples");
  const status = metric("disposal_status");
  status.textContent = final ? "final" : "estimate";
  status.className = `badge ${final ? "pass" : ""}`;
  for (const name of BOXES) metric(name).classList.remove("pending");
}

/** The card now waits for a newer scenario's estimates: the older stream stops. */
export function disposalPending() {
  clearTimeout(timer);
  if (abort) abort.abort();
  abort = null;
  for (const name of BOXES) metric(name).classList.add("pending");
  metric("disposal_status").textContent = "updating…";
  delete document.body.dataset.disposalFinal;
}

/** Streams the estimates of scenario (its seq) into the card, SETTLE_MS from now unless a newer one comes;
 *  isCurrent(seq): still the shown scenario. */
export function startDisposal(seq, scenario, isCurrent) {
  clearTimeout(timer);
  timer = setTimeout(() => { if (isCurrent(seq)) stream(seq, scenario, isCurrent); }, SETTLE_MS);
}

async function stream(seq, scenario, isCurrent) {
  if (abort) abort.abort();
  const mine = abort = new AbortController();
  try {
    await liveStream("disposal", { seq, scenario }, mine.signal, (line) => {
      if (line.stale || !isCurrent(seq)) { mine.abort(); return; }
      if (line.error) { set("disposal_samples", line.error); metric("disposal_status").textContent = "no estimate"; return; }
      show(line);
      document.body.dataset.disposalSeq = String(seq);
      document.body.dataset.disposalSamples = String(val(line, "disposal.samples"));
      if (val(line, "disposal.final")) document.body.dataset.disposalFinal = "1";
    });
  } catch (e) {
    if (e.name !== "AbortError") set("disposal_samples", e.message);
  } finally {
    if (abort === mine) abort = null;
  }
}
