// brdfdiff web viewer: plain JS, no build step. Talks to the /v1 API of the same server.
"use strict";

const api = (path) => new URL(path, document.baseURI).toString();
const $ = (sel, el = document) => el.querySelector(sel);
let MODELS = [];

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

async function errorText(resp) {
  let detail = "";
  try {
    const body = await resp.json();
    detail = typeof body.detail === "string" ? body.detail : JSON.stringify(body.detail);
  } catch (_) {
    detail = resp.statusText;
  }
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
    box.append(el("p", { class: "blind-spot-summary", text: `Blind spots: ${b.reason}` }));
    return box;
  }
  const pct = (100 * b.visible_fraction).toFixed(1);
  box.append(el("p", { class: "blind-spot-summary",
    text: `This surface sees ${pct} % of the BRDF difference over ` +
          `${DOMAIN_WORDS[b.domain] || b.domain} ` +
          `(domain_error ${fmt(b.domain_error)}, ${b.measure}).` }));
  if (b.visible_fraction < WARN_VISIBLE)
    box.append(el("p", { class: "blind-spot-warning", role: "alert",
      text: "Warning: most of this difference lies where the surface does not look." }));
  if (b.unseen_regions.length) {
    const ul = el("ul", { class: "unseen-regions" });
    for (const r of b.unseen_regions) ul.append(el("li", { text: `unseen: ${r.description}` }));
    box.append(ul);
  }
  if (s.blind_spot_image)
    box.append(el("img", { src: api(s.blind_spot_image), alt: `${name} blind spots`,
      class: "blind-spot-image" }));
  return box;
}

function showResults(doc) {
  const names = Object.keys(doc.surfaces);
  const keys = [];
  for (const s of Object.values(doc.surfaces))
    for (const k of Object.keys(s.metrics)) if (!keys.includes(k)) keys.push(k);
  const table = $("#metric-table");
  const head = el("tr", {}, el("th", { text: "metric" }));
  for (const n of names) head.append(el("th", { text: n }));
  $("thead", table).replaceChildren(head);
  const body = $("tbody", table);
  body.replaceChildren();
  for (const k of keys) {
    const tr = el("tr", { "data-metric": k }, el("td", { text: k }));
    for (const n of names) tr.append(el("td", { text: fmt(doc.surfaces[n].metrics[k]) }));
    body.append(tr);
  }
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
  if (!surfaces.length) return showError("Choose at least one surface.");
  if (!metrics.length) return showError("Choose at least one metric.");
  const options = {
    surfaces, metrics, maps: checked("map"),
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
  status.textContent = "comparing…";
  try {
    const r = await fetch(api("v1/compare"), { method: "POST", headers, body });
    if (!r.ok) throw new Error(await errorText(r));
    const doc = await r.json();
    showResults(doc);
    status.textContent = `done (${doc.id})`;
  } catch (e) {
    status.textContent = "";
    showError(e.message === "Failed to fetch" ? "Cannot reach the server." : e.message);
  } finally {
    button.disabled = false;
  }
}

async function init() {
  try {
    const [models, surfaces, metrics, health] = await Promise.all([
      getJSON("v1/models"), getJSON("v1/surfaces"), getJSON("v1/metrics"), getJSON("v1/health"),
    ]);
    MODELS = models;
    const fallback = models[0] ? models[0].name : "";
    const has = (n) => models.some((m) => m.name === n);
    buildBRDFForm($("#brdf-reference"), has("ggx") ? "ggx" : fallback, { alpha_x: 0.2, alpha_y: 0.2 });
    buildBRDFForm($("#brdf-test"), has("ggx") ? "ggx" : fallback, { alpha_x: 0.35, alpha_y: 0.35 });
    const names = surfaces.map((s) => s.name);
    checkboxes($("#surfaces"), "surface", names, names.includes("surface2") ? ["surface2"] : names.slice(0, 1));
    for (const s of surfaces) {
      const label = $(`label[for="surface-${s.name}"]`);
      if (label) label.title = `${s.description} (coverage ${(100 * s.coverage_4d).toFixed(1)} %)`;
    }
    checkboxes($("#metrics"), "metric", metrics.metrics.map((m) => m.name), metrics.default_metrics);
    checkboxes($("#maps"), "map", metrics.maps, metrics.maps);
    const res = $("#resolution");
    res.replaceChildren();
    for (const [w, h] of health.resolutions) res.append(el("option", { value: `${w}x${h}`, text: `${w}×${h}` }));
    const def = health.default_resolution || [320, 240];
    const wanted = health.resolutions.some(([w, h]) => w === 320 && h === 240) && !health.default_resolution ? "320x240" : `${def[0]}x${def[1]}`;
    res.value = wanted;
    const saved = sessionStorage.getItem("brdfdiff-token");
    if (saved) $("#token").value = saved;
    $("#token").addEventListener("change", (e) => sessionStorage.setItem("brdfdiff-token", e.target.value));
    $("#compare").disabled = false;
  } catch (e) {
    showError(`Cannot load the service description: ${e.message}`);
  }
}

$("#compare-form").addEventListener("submit", submit);
init();
