// brdfdiff web viewer: plain JS, no build step. Talks to the /v1 API of the same server.
"use strict";

const api = (path) => new URL(path, document.baseURI).toString();
const $ = (sel, el = document) => el.querySelector(sel);
let MODELS = [];
// The metric registry of GET /v1/metrics (name -> {direction, range, reference}), with each
// metric's extra values (delta_e2000_p95 ...) under their own names: the source of the
// metric table's "better" and "range" columns (the notebook's ↑/↓ come from the same registry).
const METRIC_INFO = new Map();

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === "class") e.className = v;
    else if (k === "text") e.textContent = v;
    else e.setAttribute(k, v);
  }
  for (const c of children) e.append(c);
  return e;
}

// The words of an error response.  Every field read here may be missing (a 503 of
// /v1/health has a warm-up document and no "detail"; a proxy's error page is not JSON), so
// each one has a fallback and no message ever reads "undefined".
async function errorText(resp) {
  let detail = "";
  try {
    const body = await resp.json();
    if (body && typeof body.detail === "string") detail = body.detail;
    else if (body && body.detail !== undefined && body.detail !== null) detail = JSON.stringify(body.detail);
    else if (body && body.status === "starting") detail = warmupText(body.warmup);
  } catch (_) { /* not JSON: the status line says it */ }
  if (!detail) detail = resp.statusText || `HTTP ${resp.status}`;
  const what = {
    401: "Not authorised (enter the server's token)",
    404: "Not found",
    413: "Upload too large",
    415: "Unsupported file",
    422: "Invalid input",
    503: "Server busy, try again in a moment",
  }[resp.status] || `Server error ${resp.status}`;
  return `${what}: ${detail}`;
}

const sleep = (ms) => new Promise((done) => setTimeout(done, ms));
const seconds = (v) => (typeof v === "number" && Number.isFinite(v) ? `${v.toFixed(1)} s` : "");

// The warm-up of GET /v1/health (service/warmup.py WarmupState) in words.
const WARMUP_PHASES = {
  pending: "waiting to start",
  tables: "building the direction tables",
  kernels: "compiling the kernels",
  failed: "warm-up failed",
  stopped: "stopping",
};

function warmupText(w) {
  if (!w || typeof w !== "object") return "starting";
  const parts = [WARMUP_PHASES[w.phase] || (w.phase ? String(w.phase) : "starting")];
  if (Number.isFinite(w.total) && w.total > 0) parts.push(`step ${Number.isFinite(w.done) ? w.done : 0}/${w.total}`);
  if (w.current) parts.push(String(w.current));
  const el = seconds(w.elapsed_s);
  return parts.join(", ") + (el ? ` (${el} so far)` : "");
}

function showError(msg) {
  const box = $("#error");
  box.textContent = msg;
  box.hidden = !msg;
}

async function getJSON(path) {
  const r = await fetch(api(path));
  if (!r.ok) throw new Error(await errorText(r));
  return r.json();
}

// ----------------------------------------------------------------------- BRDF forms
function paramInput(role, p) {
  const id = `${role}-${p.name}`;
  const wrap = el("label", { class: "param", title: p.doc || "" });
  wrap.append(el("span", { text: `${p.name} [${p.min}, ${p.max}]` }));
  const attrs = { type: "number", step: "any", min: p.min, max: p.max, "data-param": p.name };
  if (p.type === "color") {
    const rgb = el("span", { class: "rgb" });
    const d = Array.isArray(p.default) ? p.default : [p.default, p.default, p.default];
    ["r", "g", "b"].forEach((c, i) => {
      rgb.append(el("input", { ...attrs, id: `${id}-${c}`, "data-index": i, value: d[i],
                               "aria-label": `${role} ${p.name} ${c}` }));
    });
    wrap.append(rgb);
  } else {
    wrap.append(el("input", { ...attrs, id, value: p.default, "aria-label": `${role} ${p.name}` }));
  }
  return wrap;
}

function buildParams(fs) {
  const role = fs.dataset.role;
  const model = MODELS.find((m) => m.name === $(`#${role}-model`).value);
  const box = $(".params", fs);
  box.replaceChildren();
  if (!model) return;
  box.append(el("div", { class: "hint", text: model.description }));
  for (const p of model.params) box.append(paramInput(role, p));
}

function buildBRDFForm(fs, defaultModel, overrides) {
  const role = fs.dataset.role;
  const kind = el("div", { class: "row" });
  for (const [value, label] of [["analytic", "analytic model"], ["file", "measured file"]]) {
    const r = el("input", { type: "radio", name: `${role}-kind`, value, id: `${role}-kind-${value}` });
    if (value === "analytic") r.checked = true;
    kind.append(r, el("label", { for: r.id, text: label }));
  }
  const select = el("select", { id: `${role}-model`, "aria-label": `${role} model` });
  for (const m of MODELS) select.append(el("option", { value: m.name, text: m.name }));
  select.value = defaultModel;
  const analytic = el("div", { class: "analytic" },
    el("div", { class: "row" }, el("label", { class: "label", for: select.id, text: "Model" }), select),
    el("div", { class: "params" }));
  const file = el("div", { class: "file row", hidden: "" },
    el("input", { type: "file", id: `${role}-file`, "aria-label": `${role} file` }),
    el("span", { class: "hint", text: "MERL .binary, UTIA .bin, RGL .bsdf, brdfdiff .h5" }));
  fs.append(kind, analytic, file);
  select.addEventListener("change", () => buildParams(fs));
  kind.addEventListener("change", () => {
    const isFile = $(`#${role}-kind-file`).checked;
    analytic.hidden = isFile;
    file.hidden = !isFile;
  });
  buildParams(fs);
  for (const [name, value] of Object.entries(overrides || {})) {
    const input = $(`#${role}-${name}`);
    if (input) input.value = value;
  }
}

// Returns a spec object, or a File for uploads; throws an Error naming the field.
function readBRDF(fs) {
  const role = fs.dataset.role;
  if ($(`#${role}-kind-file`).checked) {
    const f = $(`#${role}-file`).files[0];
    if (!f) throw new Error(`${role}: choose a measured BRDF file`);
    return f;
  }
  const model = $(`#${role}-model`).value;
  const params = {};
  for (const input of fs.querySelectorAll(".params input[data-param]")) {
    const name = input.dataset.param;
    const v = Number(input.value);
    if (input.value.trim() === "" || !Number.isFinite(v)) {
      throw new Error(`${role}: parameter ${name} must be a number`);
    }
    if (input.dataset.index !== undefined) {
      (params[name] = params[name] || [])[Number(input.dataset.index)] = v;
    } else {
      params[name] = v;
    }
  }
  return { model, params };
}

// ----------------------------------------------------------------------- options
function checkboxes(container, name, items, checked) {
  container.replaceChildren();
  for (const item of items) {
    const id = `${name}-${item}`;
    const cb = el("input", { type: "checkbox", id, value: item, name });
    cb.checked = checked.includes(item);
    container.append(el("span", {}, cb, el("label", { for: id, text: ` ${item} ` })));
  }
}

const checked = (name) =>
  [...document.querySelectorAll(`input[name="${name}"]:checked`)].map((c) => c.value);

// ----------------------------------------------------------------------- results
function fmt(v) {
  if (typeof v === "string") return v;
  if (v === null || v === undefined) return "–";
  const a = Math.abs(v);
  return a !== 0 && (a < 1e-3 || a >= 1e5) ? v.toExponential(4) : v.toPrecision(5);
}

// What share of the BRDF difference over the whole domain this surface sees (blind spots).
const WARN_VISIBLE = 0.5;
// The cells a report counts (blind_spot.domain).
const DOMAIN_WORDS = {
  "4d": "the whole 4D domain (13⁴ onion cells)",
  "isotropic": "the isotropic domain (1,183 cells; both BRDFs are isotropic)",
};

function blindSpot(name, s) {
  const b = s.blind_spot;
  const box = el("div", { class: "blind-spot", "data-surface": name });
  if (b.visible_fraction === null) {
    box.append(el("p", { class: "blind-spot-summary", text: `Blind spots: ${b.reason || "not computed for this pair"}` }));
    return box;
  }
  const pct = (100 * b.visible_fraction).toFixed(1);
  box.append(el("p", { class: "blind-spot-summary",
    text: `This surface sees ${pct} % of the BRDF difference over ` +
          `${DOMAIN_WORDS[b.domain] || b.domain} ` +
          `(domain_error ${fmt(b.domain_error)}${b.measure ? `, ${b.measure}` : ""}).` }));
  if (b.visible_fraction < WARN_VISIBLE)
    box.append(el("p", { class: "blind-spot-warning", role: "alert",
      text: "Warning: most of this difference lies where the surface does not look." }));
  if (Array.isArray(b.unseen_regions) && b.unseen_regions.length) {
    const ul = el("ul", { class: "unseen-regions" });
    for (const r of b.unseen_regions) ul.append(el("li", { text: `unseen: ${r.description}` }));
    box.append(ul);
  }
  if (s.blind_spot_image)
    box.append(el("img", { src: api(s.blind_spot_image), alt: `${name} blind spots`,
      class: "blind-spot-image" }));
  return box;
}

const BETTER = { lower: "↓ lower", higher: "↑ higher" };
const bound = (v) => (v === "inf" ? "∞" : v === "-inf" ? "−∞" : String(v).replace("-", "−"));

// "[0, 1]" or "[0, ∞)" of a registry range
function rangeText(r) {
  if (!Array.isArray(r) || r.length !== 2) return "–";
  return `${r[0] === "-inf" ? "(" : "["}${bound(r[0])}, ${bound(r[1])}${r[1] === "inf" ? ")" : "]"}`;
}

function showResults(doc) {
  const names = Object.keys(doc.surfaces);
  const keys = [];
  for (const s of Object.values(doc.surfaces))
    for (const k of Object.keys(s.metrics)) if (!keys.includes(k)) keys.push(k);
  const table = $("#metric-table");
  const head = el("tr", {}, el("th", { text: "metric" }));
  for (const n of names) head.append(el("th", { text: n }));
  head.append(el("th", { text: "better", title: "which way is better (GET /v1/metrics)" }),
              el("th", { text: "range" }));
  $("thead", table).replaceChildren(head);
  const body = $("tbody", table);
  body.replaceChildren();
  for (const k of keys) {
    const info = METRIC_INFO.get(k);
    const tr = el("tr", { "data-metric": k }, el("td", { text: k, title: info ? info.reference || "" : "" }));
    for (const n of names) tr.append(el("td", { text: fmt(doc.surfaces[n].metrics[k]) }));
    tr.append(el("td", { class: `better ${info ? info.direction : ""}`, "data-direction": info ? info.direction : "",
                         text: info ? BETTER[info.direction] || info.direction : "–" }),
              el("td", { class: "range", text: info ? rangeText(info.range) : "–" }));
    body.append(tr);
  }
  showSurfaceChoice(doc);
  collapseSetup(doc);
  const images = $("#images");
  images.replaceChildren();
  for (const n of names) {
    const s = doc.surfaces[n];
    const strip = el("div", { class: "strip" });
    const figure = (label, url, cls) => {
      const img = el("img", { src: api(url), alt: `${n} ${label}`, class: cls });
      const cap = el("figcaption", { text: label },
        el("a", { href: api(url.replace(".png", ".exr")), text: "EXR" }));
      return el("figure", {}, img, cap);
    };
    strip.append(figure("reference", s.renders.reference, "render"));
    strip.append(figure("test", s.renders.test, "render"));
    for (const [m, url] of Object.entries(s.maps)) strip.append(figure(m, url, "map"));
    const block = el("div", { class: "surface-images", "data-surface": n },
      el("h3", { text: `${n} (${s.table.width}×${s.table.height})` }), strip);
    if (s.blind_spot) block.append(blindSpot(n, s));
    images.append(block);
  }
  $("#results").hidden = false;
  if (window.brdfViewer) window.brdfViewer.show(doc);
}

// The surface the service chose when none was ticked, and why (the result's
// reproducibility.surface_choice, brdfdiff.surface_choice); hidden for named surfaces.
function surfaceChoice(doc) {
  const c = doc.reproducibility && doc.reproducibility.surface_choice;
  return c && c.chosen === "default" && Array.isArray(c.surfaces) ? c : null;
}

function showSurfaceChoice(doc) {
  const box = $("#surface-choice");
  const c = surfaceChoice(doc);
  box.hidden = !c;
  box.replaceChildren();
  if (!c) return;
  box.dataset.surfaces = c.surfaces.join(",");
  box.append("Surface chosen by the service: ", el("b", { class: "chosen", text: c.surfaces.join(", ") }),
             el("span", { class: "reason", text: ` (${c.domain ? `${c.domain} pair; ` : ""}${c.reason || ""})` }));
}

// After a result, the settings fold into one line (open it to change them) so that the
// viewer and the metrics fit the screen.
function collapseSetup(doc) {
  const what = (role) => {
    const fs = $(`#brdf-${role}`);
    if ($(`#${role}-kind-file`) && $(`#${role}-kind-file`).checked) {
      const f = $(`#${role}-file`).files[0];
      return f ? f.name : "a file";
    }
    const params = [...fs.querySelectorAll(".params input[data-param]")].slice(0, 2)
      .map((i) => `${i.dataset.param} ${i.value}`);
    return `${$(`#${role}-model`).value} (${params.join(", ")})`;
  };
  const surfaces = Object.values(doc.surfaces).map((s) => `${s.table.name} ${s.table.width}×${s.table.height}`);
  const chosen = surfaceChoice(doc) ? " (chosen by the service)" : "";
  $("#setup-summary").textContent = `${what("reference")} vs ${what("test")} on ${surfaces.join(", ")}${chosen} · settings`;
  $("#setup").open = false;
}

async function submit(ev) {
  ev.preventDefault();
  showError("");
  const status = $("#status");
  let ref, test;
  try {
    ref = readBRDF($("#brdf-reference"));
    test = readBRDF($("#brdf-test"));
  } catch (e) {
    showError(e.message);
    return;
  }
  const surfaces = checked("surface");
  const metrics = checked("metric");
  if (!metrics.length) return showError("Choose at least one metric.");
  // none ticked: no "surfaces" in the request, and the service picks the surface that sees
  // most of this pair (waves-iso for an isotropic pair, waves otherwise)
  const options = {
    ...(surfaces.length ? { surfaces } : {}), metrics, maps: checked("map"),
    resolution: $("#resolution").value.split("x").map(Number),
    region: $("#region").value,
  };
  const headers = {};
  const token = $("#token").value.trim();
  if (token) headers.Authorization = `Bearer ${token}`;
  let body;
  if (ref instanceof File || test instanceof File) {
    body = new FormData();
    for (const [role, v] of [["reference", ref], ["test", test]]) {
      if (v instanceof File) body.append(role, v, v.name);
      else body.append(role, JSON.stringify(v));
    }
    body.append("options", JSON.stringify(options));
  } else {
    body = JSON.stringify({ reference: ref, test, ...options });
    headers["Content-Type"] = "application/json";
  }
  const button = $("#compare");
  button.disabled = true;
  const job = jobId();
  const progress = watchJob(job, status);
  try {
    const r = await fetch(api(`v1/compare?job=${job}`), { method: "POST", headers, body });
    if (!r.ok) throw new Error(await errorText(r));
    const doc = await r.json();
    progress.stop();
    showResults(doc);
    status.textContent = `done in ${seconds(progress.elapsed())} (${doc.id})`;
  } catch (e) {
    progress.stop();
    status.textContent = "";
    showError(e.message === "Failed to fetch" ? "Cannot reach the server." : e.message);
  } finally {
    button.disabled = false;
  }
}

// ----------------------------------------------------------------------- compare progress
// A compare names itself with ?job=ID; GET /v1/jobs/ID says what it is doing
// (service/http/progress.py).  Polled every JOB_POLL_MS while the compare runs.
const JOB_POLL_MS = 500;

function jobId() {
  const bytes = new Uint8Array(12);
  crypto.getRandomValues(bytes);
  return "v" + [...bytes].map((b) => b.toString(16).padStart(2, "0")).join("");
}

function jobText(p) {
  const of = Number.isFinite(p.steps) && p.steps > 1 && p.step > 0 ? ` (${p.step}/${p.steps})` : "";
  const surface = p.surface ? String(p.surface) : "";
  switch (p.phase) {
    case "receiving": return "sending and reading the BRDFs";
    case "queued": return "waiting for a worker";
    case "preparing": return "preparing the reference";
    case "table": return `reading or building table ${surface}${of}`;
    case "comparing": return `shading and metrics on ${surface}${of}`;
    case "publishing": return "keeping the result";
    default: return p.phase ? String(p.phase) : "";
  }
}

// Shows "comparing… <phase> (<elapsed>)" in `status` until stop(); the elapsed time is the
// page's own clock when the server has no progress for the job (another process answered).
function watchJob(job, status) {
  const t0 = performance.now();
  let stopped = false;
  let timer = null;
  const elapsed = () => (performance.now() - t0) / 1000;
  const show = (what) => {
    if (!stopped) status.textContent = `comparing… ${what ? what + " " : ""}(${seconds(elapsed())})`;
  };
  const poll = async () => {
    let what = "";
    try {
      const r = await fetch(api(`v1/jobs/${job}`), { cache: "no-store" });
      if (r.ok) what = jobText(await r.json());
    } catch (_) { /* the compare's own request reports a lost server */ }
    show(what);
    if (!stopped) timer = setTimeout(poll, JOB_POLL_MS);
  };
  show("");
  timer = setTimeout(poll, JOB_POLL_MS / 2);
  return {
    elapsed,
    stop() { stopped = true; clearTimeout(timer); },
  };
}

// ----------------------------------------------------------------------- start-up
// Until GET /v1/health says "ok" the page shows the warm-up's progress and asks again every
// STARTUP_POLL_MS; when the server cannot be reached, or answers an error, it waits longer
// each time (doubling, up to RETRY_MAX_MS).  Then it loads the service description once, and
// while tables are still being built it refreshes their states every SURFACES_POLL_MS.
const STARTUP_POLL_MS = 1000;
const RETRY_MIN_MS = 1000;
const RETRY_MAX_MS = 10000;
const SURFACES_POLL_MS = 3000;

function showStartup(text, fraction) {
  const box = $("#startup");
  box.hidden = !text;
  $("#startup-text").textContent = text || "";
  const bar = $("#startup-progress");
  if (typeof fraction === "number" && Number.isFinite(fraction)) bar.value = Math.max(0, Math.min(1, fraction));
  else bar.removeAttribute("value"); // indeterminate
}

// Resolves with the health document once the service is ready.
async function waitForService() {
  let backoff = RETRY_MIN_MS;
  for (;;) {
    let wait = backoff;
    try {
      const r = await fetch(api("v1/health"), { cache: "no-store" });
      if (r.ok) return await r.json();
      let body = null;
      try { body = await r.clone().json(); } catch (_) { /* not JSON */ }
      if (r.status === 503 && body && body.status === "starting") {
        const w = body.warmup || {};
        const frac = Number.isFinite(w.total) && w.total > 0 && Number.isFinite(w.done) ? w.done / w.total : null;
        showStartup(`The service is warming up: ${warmupText(w)}. This page goes on by itself once it is ready.`, frac);
        backoff = RETRY_MIN_MS;
        wait = STARTUP_POLL_MS;
      } else {
        showStartup(`${await errorText(r)}; asking again in ${Math.round(wait / 1000)} s.`, null);
        backoff = Math.min(2 * backoff, RETRY_MAX_MS);
      }
    } catch (_) {
      showStartup(`Cannot reach the server; asking again in ${Math.round(wait / 1000)} s.`, null);
      backoff = Math.min(2 * backoff, RETRY_MAX_MS);
    }
    await sleep(wait);
  }
}

const SURFACE_STATES = { building: "building…", pending: "not built yet", missing: "not available" };

// Labels the surface checkboxes with their tables' states; true when every one is ready.
function labelSurfaces(surfaces) {
  for (const s of surfaces) {
    const label = $(`label[for="surface-${s.name}"]`);
    if (!label) continue;
    const state = s.state || "ready";
    label.textContent = state === "ready" ? ` ${s.name} ` : ` ${s.name} (${SURFACE_STATES[state] || state}) `;
    label.dataset.state = state;
    label.title = state === "ready" && typeof s.coverage_4d === "number"
      ? `${s.description || s.name} (coverage ${(100 * s.coverage_4d).toFixed(1)} %)`
      : `${s.description || s.name}: table ${SURFACE_STATES[state] || state}` +
        (state === "missing" ? "" : "; a compare on it waits for its build");
  }
  return surfaces.every((s) => !s.state || s.state === "ready");
}

async function refreshSurfaces() {
  let done = false;
  try {
    done = labelSurfaces(await getJSON("v1/surfaces"));
  } catch (_) { /* keep the labels; try again later */ }
  if (!done) setTimeout(refreshSurfaces, SURFACES_POLL_MS);
}

async function loadDescription(health) {
  const [models, surfaces, metrics] = await Promise.all([
    getJSON("v1/models"), getJSON("v1/surfaces"), getJSON("v1/metrics"),
  ]);
  MODELS = models;
  METRIC_INFO.clear();
  for (const m of metrics.metrics) {
    METRIC_INFO.set(m.name, m);
    for (const x of m.extra || []) METRIC_INFO.set(x, m);
  }
  const fallback = models[0] ? models[0].name : "";
  const has = (n) => models.some((m) => m.name === n);
  for (const fs of [$("#brdf-reference"), $("#brdf-test")]) fs.replaceChildren(fs.querySelector("legend"));
  buildBRDFForm($("#brdf-reference"), has("ggx") ? "ggx" : fallback, { alpha_x: 0.2, alpha_y: 0.2 });
  buildBRDFForm($("#brdf-test"), has("ggx") ? "ggx" : fallback, { alpha_x: 0.35, alpha_y: 0.35 });
  const names = surfaces.map((s) => s.name);
  checkboxes($("#surfaces"), "surface", names, []);  // none: the service's choice per pair
  if (!labelSurfaces(surfaces)) setTimeout(refreshSurfaces, SURFACES_POLL_MS);
  checkboxes($("#metrics"), "metric", metrics.metrics.map((m) => m.name), metrics.default_metrics);
  checkboxes($("#maps"), "map", metrics.maps, metrics.maps);
  const res = $("#resolution");
  res.replaceChildren();
  const sizes = Array.isArray(health.resolutions) ? health.resolutions : [];
  for (const [w, h] of sizes) res.append(el("option", { value: `${w}x${h}`, text: `${w}×${h}` }));
  const def = health.default_resolution || [320, 240];
  const wanted = sizes.some(([w, h]) => w === 320 && h === 240) && !health.default_resolution ? "320x240" : `${def[0]}x${def[1]}`;
  res.value = wanted;
}

async function init() {
  const saved = sessionStorage.getItem("brdfdiff-token");
  if (saved) $("#token").value = saved;
  $("#token").addEventListener("change", (e) => sessionStorage.setItem("brdfdiff-token", e.target.value));
  let backoff = RETRY_MIN_MS;
  for (;;) {
    const health = await waitForService();
    try {
      await loadDescription(health);
      break;
    } catch (e) {
      const why = e.message === "Failed to fetch" ? "Cannot reach the server" : e.message;
      showStartup(`Cannot load the service description: ${why}; trying again in ${Math.round(backoff / 1000)} s.`, null);
      await sleep(backoff);
      backoff = Math.min(2 * backoff, RETRY_MAX_MS);
    }
  }
  showStartup("");
  $("#compare").disabled = false;
}

$("#compare-form").addEventListener("submit", submit);
init();
