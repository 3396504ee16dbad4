// brdfdiff web viewer: the pixel viewer of a compare result (plain JS, no build step).
//
// Three panels in step (zoom and pan shared): reference (F flips it to the test, W wipes
// between them), test, and one difference map.  Pointing at a pixel reads its directions and
// values from arrays fetched once per table view and once per result view (array packs of
// /v1/tables/{name}/pixels, /v1/results/{id}/pixels and /v1/results/{id}/cells, see
// brdfdiff.http.routers.pixels): no request per pointer move.  Clicking a pixel marks its
// cell on the blind-spot picture; pointing at a cell of the picture lists its angles.
//
// The renders are drawn here from the result's linear RGB (exposure and tone curve below,
// both renders always with the same setting); the readout gives f_r in 1/sr (radiance over
// the light factor cos θi · I / d²); the histogram pools the selected map over the lit pixels
// in view; zoom steps 1:1, 2:1, 4:1 are pixel-exact.
"use strict";

(function () {
  const $ = (sel, el = document) => el.querySelector(sel);
  const api = (path) => new URL(path, document.baseURI).toString();
  const DEG = 180 / Math.PI;
  const TWO_PI = 2 * Math.PI;
  const ZOOM_STEP = 1.5;
  const ZOOM_MIN = 0.25;
  const ZOOM_MAX = 96;
  const MASK_WORDS = ["background", "lit", "shadowed", "facing away from the light"];
  const dpr = () => window.devicePixelRatio || 1;

  // ------------------------------------------------------------------ tone mapping
  // The renders are tone-mapped here from the linear RGB of the result pack (radiance L, per
  // channel), the same setting for reference and test:
  //   x = L · 2^EV / Y99, where Y99 is the 99th percentile (linear interpolation, numpy's
  //       default) of the reference's Rec. 709 luminance 0.2126 R + 0.7152 G + 0.0722 B over
  //       the lit pixels of the view (1 if it is 0); EV 0 with "clip" is the server's display
  //       image (brdfdiff.display), the one the display metrics compare;
  //   y = curve(x):
  //       clip      y = clamp(x, 0, 1)
  //       aces      y = clamp(x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14), 0, 1): the ACES
  //                 filmic fit of K. Narkowicz (2015, "ACES Filmic Tone Mapping Curve"), no 0.6
  //                 pre-scale
  //       reinhard  y = min(x (1 + x / 16) / (1 + x), 1): Reinhard et al. 2002 eq. 4 with the
  //                 white point Lw = 4 (2 stops over the EV 0 white)
  //       log       y = min(log2(1 + x) / log2(17), 1): 4 stops over white reach 1
  //   V = sRGB encode(y) (IEC 61966-2-1: 12.92 y if y <= 0.0031308, else 1.055 y^(1/2.4) − 0.055)
  //   byte = round(255 V).
  const CURVES = {
    clip: (x) => (x > 1 ? 1 : x > 0 ? x : 0),
    aces: (x) => {
      if (!(x > 0)) return 0;
      const y = (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14);
      return y > 1 ? 1 : y;
    },
    reinhard: (x) => (x > 0 ? Math.min(1, (x * (1 + x / 16)) / (1 + x)) : 0),
    log: (x) => (x > 0 ? Math.min(1, Math.log2(1 + x) / Math.log2(17)) : 0),
  };
  const EV_MIN = -12, EV_MAX = 12, EV_STEP = 0.5;
  const srgbEncode = (y) => (y <= 0.0031308 ? 12.92 * y : 1.055 * Math.pow(y, 1 / 2.4) - 0.055);

  // numpy's percentile (linear interpolation) of sorted values
  function quantile(sorted, q) {
    const n = sorted.length;
    if (!n) return NaN;
    const pos = (n - 1) * q, lo = Math.floor(pos), hi = Math.min(n - 1, lo + 1);
    return sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo);
  }

  const luminance = (a, i) => 0.2126 * a[3 * i] + 0.7152 * a[3 * i + 1] + 0.0722 * a[3 * i + 2];

  // Y99 of the reference over the lit pixels (see above)
  function exposureBase(ref, mask) {
    let n = 0;
    for (let i = 0; i < mask.length; i++) if (mask[i] === 1) n++;
    const y = new Float64Array(n);
    for (let i = 0, k = 0; i < mask.length; i++) if (mask[i] === 1) y[k++] = luminance(ref, i);
    y.sort();
    const p = quantile(y, 0.99);
    return p > 0 ? p : 1;
  }

  // The tone-mapped sRGB of linear RGB `lin` into canvas `c` (W x H).
  function toneInto(c, lin, k, curve) {
    const ctx = c.getContext("2d");
    const img = ctx.createImageData(V.W, V.H);
    const px = img.data, f = CURVES[curve], n = V.W * V.H;
    for (let i = 0; i < n; i++) {
      for (let ch = 0; ch < 3; ch++) px[4 * i + ch] = Math.round(255 * srgbEncode(f(lin[3 * i + ch] * k)));
      px[4 * i + 3] = 255;
    }
    ctx.putImageData(img, 0, 0);
  }

  function canvasOf(w, h) {
    const c = document.createElement("canvas");
    c.width = w; c.height = h;
    return c;
  }

  // Tone-map both renders with the current setting and draw.
  function retone() {
    if (!V.result) return;
    const a = V.result.arrays;
    V.tone.k = Math.pow(2, V.tone.ev) / V.tone.base;
    for (const [name, arr] of [["reference", a.reference_linear], ["test", a.test_linear]]) {
      if (!V.img[name] || V.img[name].width !== V.W || V.img[name].height !== V.H) V.img[name] = canvasOf(V.W, V.H);
      toneInto(V.img[name], arr, V.tone.k, V.tone.curve);
    }
    $("#ev").value = String(V.tone.ev);
    $("#ev-value").textContent = `${V.tone.ev >= 0 ? "+" : "−"}${Math.abs(V.tone.ev).toFixed(1)}`;
    $("#tone").value = V.tone.curve;
    $("#viewer").dataset.tone = `${V.tone.curve} ${V.tone.ev}`;
    draw();
  }

  function setExposure(ev) {
    V.tone.ev = Math.min(EV_MAX, Math.max(EV_MIN, Math.round(ev / EV_STEP) * EV_STEP));
    retone();
  }
  function setCurve(curve) { if (CURVES[curve]) { V.tone.curve = curve; retone(); } }
  function nextCurve() {
    const names = Object.keys(CURVES);
    setCurve(names[(names.indexOf(V.tone.curve) + 1) % names.length]);
  }

  // ------------------------------------------------------------------ relative error
  // The map "log2_ratio": log2(Y_test / Y_ref) of the Rec. 709 luminances, on the lit pixels
  // where both are > 0 (NaN elsewhere), in stops; drawn on [−2, 2] with the 5-class RdBu of
  // ColorBrewer (−2 #0571b0, −1 #92c5de, 0 #f7f7f7, +1 #f4a582, +2 #ca0020: blue = the test
  // darker, red = brighter), linear between the stops and clamped outside; NaN black.
  const RATIO_MAP = "log2_ratio";
  const RATIO_RANGE = [-2, 2];
  const RATIO_COLOURS = [[5, 113, 176], [146, 197, 222], [247, 247, 247], [244, 165, 130], [202, 0, 32]];
  function ratioColour(v) {
    if (!Number.isFinite(v)) return [0, 0, 0];
    const t = (Math.min(RATIO_RANGE[1], Math.max(RATIO_RANGE[0], v)) - RATIO_RANGE[0]) /
      (RATIO_RANGE[1] - RATIO_RANGE[0]) * (RATIO_COLOURS.length - 1);
    const k = Math.min(RATIO_COLOURS.length - 2, Math.floor(t)), f = t - k;
    return RATIO_COLOURS[k].map((c, j) => Math.round(c + (RATIO_COLOURS[k + 1][j] - c) * f));
  }
  function ratioValues(a, mask) {
    const n = mask.length, out = new Float64Array(n);
    for (let i = 0; i < n; i++) {
      const yr = luminance(a.reference_linear, i), yt = luminance(a.test_linear, i);
      out[i] = mask[i] === 1 && yr > 0 && yt > 0 ? Math.log2(yt / yr) : NaN;
    }
    return out;
  }
  function ratioCanvas(values) {
    const c = canvasOf(V.W, V.H);
    const ctx = c.getContext("2d");
    const img = ctx.createImageData(V.W, V.H);
    for (let i = 0; i < values.length; i++) {
      const rgb = ratioColour(values[i]);
      img.data.set([rgb[0], rgb[1], rgb[2], 255], 4 * i);
    }
    ctx.putImageData(img, 0, 0);
    return c;
  }

  // ------------------------------------------------------------------ array packs
  const DTYPES = { float32: Float32Array, uint8: Uint8Array };

  // Parse an array pack: uint32 LE header length, JSON header, then little-endian arrays
  // (typed-array views on the one buffer, no copy).
  function parsePack(buf) {
    const n = new DataView(buf).getUint32(0, true);
    const header = JSON.parse(new TextDecoder().decode(new Uint8Array(buf, 4, n)));
    const base = 4 + n;
    const arrays = {};
    for (const a of header.arrays) {
      const T = DTYPES[a.dtype];
      arrays[a.name] = new T(buf, base + a.offset, a.nbytes / T.BYTES_PER_ELEMENT);
    }
    return { header, arrays };
  }

  const packs = new Map(); // url -> Promise of a parsed pack: each one is fetched once
  function loadPack(path) {
    const url = api(path);
    if (!packs.has(url)) {
      const p = fetch(url).then(async (r) => {
        if (!r.ok) {
          let detail = "";
          try {
            const body = await r.json();
            if (body && typeof body.detail === "string") detail = body.detail;
          } catch (_) { /* not JSON */ }
          throw new Error(`${path}: ${r.status} ${detail || r.statusText || "no detail"}`);
        }
        return parsePack(await r.arrayBuffer());
      });
      p.catch(() => packs.delete(url));
      packs.set(url, p);
    }
    return packs.get(url);
  }

  const images = new Map(); // url -> Promise of a decoded <img>
  function loadImage(path) {
    const url = api(path);
    if (!images.has(url)) {
      const img = new Image();
      const p = new Promise((resolve, reject) => {
        img.onload = () => resolve(img);
        img.onerror = () => reject(new Error(`cannot load ${path}`));
      });
      img.src = url;
      p.catch(() => images.delete(url));
      images.set(url, p);
    }
    return images.get(url);
  }

  // ------------------------------------------------------------------ angles
  // Rusinkiewicz (1998) half/difference angles of (theta_i, phi_i, theta_o, phi_o), radians:
  // h = normalize(wi + wo); d = Ry(-theta_h) Rz(-phi_h) wi (as the MERL lookup of
  // brdfdiff.brdf.measured.merl computes them); phi_d in [0, 2 pi).
  function halfDiff(ti, pi, to, po) {
    const sti = Math.sin(ti);
    const sto = Math.sin(to);
    const ix = sti * Math.cos(pi), iy = sti * Math.sin(pi), iz = Math.cos(ti);
    let hx = ix + sto * Math.cos(po), hy = iy + sto * Math.sin(po), hz = iz + Math.cos(to);
    const len = Math.max(Math.hypot(hx, hy, hz), 1e-30);
    hx /= len; hy /= len; hz /= len;
    const sth = Math.hypot(hx, hy);
    const thetaH = Math.atan2(sth, hz);
    const cph = sth > 1e-12 ? hx / sth : 1;
    const sph = sth > 1e-12 ? hy / sth : 0;
    const rx = cph * ix + sph * iy;
    const ry = -sph * ix + cph * iy;
    const dx = hz * rx - sth * iz;
    const dz = sth * rx + hz * iz;
    const thetaD = Math.atan2(Math.hypot(dx, ry), dz);
    let phiD = Math.atan2(ry, dx);
    if (phiD < 0) phiD += TWO_PI;
    let phiH = Math.atan2(hy, hx);
    if (phiH < 0) phiH += TWO_PI;
    return { theta_h: thetaH, theta_d: thetaD, phi_d: phiD, phi_h: phiH };
  }

  // The cell of a direction pair, as brdfdiff.precompute.coverage bins it.
  function onionBin(rad) {
    const k = Math.round((rad * DEG + 90) / 15);
    return Math.min(12, Math.max(0, k));
  }
  function toOnion(theta, phi) {
    const s = Math.sin(theta);
    const x = s * Math.cos(phi), y = s * Math.sin(phi), z = Math.cos(theta);
    return { beta: Math.asin(Math.min(1, Math.max(-1, x))), alpha: Math.atan2(y, z) };
  }
  function cellOf(domain, ti, pi, to, po) {
    if (domain === "4d") {
      const a = toOnion(ti, pi), b = toOnion(to, po);
      return [onionBin(a.beta), onionBin(a.alpha), onionBin(b.beta), onionBin(b.alpha)];
    }
    const n = 13, tw = Math.PI / 2 / n;
    const bi = Math.min(Math.floor(ti / tw), n - 1);
    const bo = Math.min(Math.floor(to / tw), n - 1);
    let d = Math.abs(pi - po) % TWO_PI;
    d = Math.min(d, TWO_PI - d);
    const bd = Math.min(Math.floor(d / (Math.PI / n)), n - 1);
    return [Math.max(Math.min(bi, bo), 0), Math.max(bi, bo), Math.max(bd, 0)];
  }

  // ------------------------------------------------------------------ state
  const V = {
    doc: null, surface: null, view: 0, map: null,
    W: 0, H: 0, views: 1,
    table: null, result: null, cells: null,
    img: { reference: null, test: null, map: null },
    zoom: 1, cx: 0, cy: 0,
    pixelZoom: null, // 1, 2 or 4: image pixel : device pixels (null: V.zoom times Fit)
    tone: { ev: 0, curve: "clip", base: 1, k: 1 },
    mapValues: null, mapRange: null,
    flipped: false, wipe: true, wipePos: 0.5,
    hover: null, pinned: null, markedCell: null,
    ready: false, token: 0,
    frames: [], rects: null,
  };
  window.__hoverTimings = [];

  function frameRects() {
    if (!V.rects) V.rects = V.frames.map((f) => f.getBoundingClientRect());
    return V.rects;
  }
  function invalidateRects() { V.rects = null; }

  // CSS pixels per image pixel at Fit
  function fitScale() { return frameRects()[0].width / V.W; }

  // screen (CSS) pixels per image pixel; from the cached frame size, so that a pointer move
  // never forces a layout.  The steps 1:1, 2:1, 4:1 count *device* pixels: 1:1 is one image
  // pixel per device pixel, so one per CSS pixel at devicePixelRatio 1, and pixel-exact on a
  // HiDPI screen too (half a CSS pixel at DPR 2).
  function scale() {
    return V.pixelZoom ? V.pixelZoom / dpr() : fitScale() * V.zoom;
  }

  // At a pixel-exact step, move the centre by under a device pixel so that image pixel edges
  // fall on device pixel edges of the canvas.
  function snapPan() {
    if (!V.pixelZoom) return;
    const d = dpr(), s = scale(), r = frameRects()[0];
    const tx = Math.round(d * (r.width / 2 - V.cx * s)), ty = Math.round(d * (r.height / 2 - V.cy * s));
    V.cx = (r.width / 2 - tx / d) / s;
    V.cy = (r.height / 2 - ty / d) / s;
  }

  // Whole CSS pixels for the panel columns (a canvas on a fractional position is resampled).
  const PANEL_GAP = 10;
  function layoutPanels() {
    const box = $("#viewer .panels");
    const w = box.clientWidth;
    if (!w) return;
    const col = Math.max(0, Math.floor((w - 2 * PANEL_GAP) / 3));
    const want = `repeat(3, ${col}px)`;
    if (box.style.gridTemplateColumns !== want) box.style.gridTemplateColumns = want;
  }

  // ------------------------------------------------------------------ drawing
  function drawImageInto(ctx, img, dpr, s, fw, fh, sx, sy) {
    ctx.imageSmoothingEnabled = s * dpr < 1; // nearest neighbour from 1 device px per pixel up
    ctx.setTransform(dpr * s, 0, 0, dpr * s, dpr * (fw / 2 - V.cx * s), dpr * (fh / 2 - V.cy * s));
    ctx.drawImage(img, sx, sy, V.W, V.H, 0, 0, V.W, V.H);
  }

  function draw() {
    if (!V.W) return;
    const dpr = window.devicePixelRatio || 1;
    snapPan();
    const s = scale();
    const row = V.view * V.H;
    const rects = frameRects();
    V.frames.forEach((frame, k) => {
      const canvas = $("canvas", frame);
      const fw = rects[0].width, fh = rects[0].height; // one size: the panels in step
      // one canvas pixel per device pixel: its CSS size is its backing size / DPR
      const cw = Math.round(fw * dpr), ch = Math.round(fh * dpr);
      if (canvas.width !== cw || canvas.height !== ch) {
        canvas.width = cw; canvas.height = ch;
        canvas.style.width = `${cw / dpr}px`; canvas.style.height = `${ch / dpr}px`;
      }
      const ctx = canvas.getContext("2d");
      ctx.setTransform(1, 0, 0, 1, 0, 0);
      ctx.fillStyle = "#1d1f23";
      ctx.fillRect(0, 0, cw, ch);
      const kind = frame.dataset.panel;
      if (kind === "compare") {
        const first = V.flipped ? V.img.test : V.img.reference;
        const second = V.flipped ? V.img.reference : V.img.test;
        if (first) drawImageInto(ctx, first, dpr, s, fw, fh, 0, 0);
        if (V.wipe && second) {
          ctx.save();
          ctx.setTransform(1, 0, 0, 1, 0, 0);
          ctx.beginPath();
          ctx.rect(Math.round(V.wipePos * cw), 0, cw, ch);
          ctx.clip();
          drawImageInto(ctx, second, dpr, s, fw, fh, 0, 0);
          ctx.restore();
        }
      } else if (kind === "test") {
        if (V.img.test) drawImageInto(ctx, V.img.test, dpr, s, fw, fh, 0, 0);
      } else if (V.img.map) {
        // a heat-map PNG: the map occupies its top-left W x (views H) pixels (the colour
        // bar is to its right); a canvas of ΔE2000 otherwise, one view tall
        drawImageInto(ctx, V.img.map, dpr, s, fw, fh, 0, V.img.map.tagName === "CANVAS" ? 0 : row);
      }
    });
    const wl = $("#wipe-line");
    wl.hidden = !V.wipe;
    wl.style.left = `${(100 * V.wipePos).toFixed(3)}%`;
    const left = V.flipped ? "test" : "reference", right = V.flipped ? "reference" : "test";
    $("#compare-caption").textContent = V.wipe
      ? `wipe: ${left} | ${right}` : `${left}${V.flipped ? " (flipped)" : ""}`;
    $("#zoom-level").textContent = V.pixelZoom ? `${V.pixelZoom}:1` :
      `${s.toFixed(s < 10 ? 2 : 1)} px/px`;
    $("#zoom-level").title = V.pixelZoom
      ? `${V.pixelZoom} device pixel${V.pixelZoom > 1 ? "s" : ""} per image pixel (devicePixelRatio ${dpr})`
      : `fit × ${V.zoom.toFixed(2)}: ${s.toFixed(3)} CSS pixels per image pixel`;
    for (const b of document.querySelectorAll(".zoom-step"))
      b.setAttribute("aria-pressed", String(Number(b.dataset.zoom) === V.pixelZoom || (b.dataset.zoom === "fit" && !V.pixelZoom && V.zoom === 1)));
    placeMarkers();
    scheduleHistogram();
  }

  function placeMarker(m, p, s, fw, fh) {
    if (!p) { m.hidden = true; return; }
    const size = Math.max(s, 4);
    const x = (p.x + 0.5 - V.cx) * s + fw / 2 - size / 2;
    const y = (p.y + 0.5 - V.cy) * s + fh / 2 - size / 2;
    m.hidden = false;
    m.style.width = m.style.height = `${size}px`;
    m.style.transform = `translate(${x}px, ${y}px)`;
  }

  function placeMarkers() {
    const s = scale();
    const rects = frameRects();
    V.frames.forEach((frame, k) => {
      const fw = rects[0].width, fh = rects[0].height; // one size: the panels in step
      placeMarker(V.markers[k].hover, V.hover, s, fw, fh);
      placeMarker(V.markers[k].pin, V.pinned, s, fw, fh);
    });
  }

  // ------------------------------------------------------------------ readout
  const out = {}; // readout cells by key
  const fmtDeg = (rad) => `${(rad * DEG).toFixed(3)}°`;
  const fmtNum = (v) => {
    if (!Number.isFinite(v)) return String(v);
    if (v === 0) return "0";
    const a = Math.abs(v);
    return a !== 0 && (a < 1e-3 || a >= 1e5) ? v.toExponential(3) : v.toPrecision(4);
  };

  function setText(key, text) {
    const cell = out[key];
    if (cell && cell.textContent !== text) cell.textContent = text;
  }

  function pixelAt(index, clientX, clientY) {
    const r = frameRects()[index];
    const s = scale();
    const x = Math.floor((clientX - r.left - r.width / 2) / s + V.cx);
    const y = Math.floor((clientY - r.top - r.height / 2) / s + V.cy);
    if (x < 0 || y < 0 || x >= V.W || y >= V.H) return null;
    return { x, y };
  }

  // The readout of pixel p: the table's angles and the result's values there.
  function readout(p) {
    if (!p || !V.table) {
      for (const k of Object.keys(out)) setText(k, "–");
      return null;
    }
    const i = p.y * V.W + p.x;
    const t = V.table.arrays;
    const m = t.mask[i];
    setText("pixel", `${p.x}, ${p.y}${V.views > 1 ? ` (view ${V.view + 1})` : ""}`);
    setText("mask", MASK_WORDS[m] || String(m));
    const ti = t.theta_i[i], pi = t.phi_i[i], to = t.theta_v[i], po = t.phi_v[i];
    let angles = null;
    if (m === 0 || Number.isNaN(ti)) {
      for (const k of ["theta_i", "phi_i", "theta_o", "phi_o", "theta_h", "theta_d", "phi_d"])
        setText(k, "–");
    } else {
      const hd = halfDiff(ti, pi, to, po);
      angles = { theta_i: ti, phi_i: pi, theta_o: to, phi_o: po, ...hd };
      for (const k of ["theta_i", "phi_i", "theta_o", "phi_o", "theta_h", "theta_d", "phi_d"])
        setText(k, fmtDeg(angles[k]));
    }
    if (V.result) {
      const a = V.result.arrays;
      const rgb = (arr) => `${fmtNum(arr[3 * i])}  ${fmtNum(arr[3 * i + 1])}  ${fmtNum(arr[3 * i + 2])}`;
      setText("reference_rgb", rgb(a.reference_linear));
      setText("test_rgb", rgb(a.test_linear));
      setText("delta_e2000", fmtNum(a.delta_e2000[i]));
      if (V.mapRow) setText("map_value", fmtNum(V.mapValues[i]));
      const b = brdfAt(i);
      if (!b) {
        for (const k of ["light", "fr_reference", "fr_test", "ratio"]) setText(k, "–");
      } else {
        setText("light", `${b.cos.toFixed(4)} × ${b.I} W/sr / (${fmtNum(b.d)} m)² = ${fmtNum(b.g)} m⁻²`);
        setText("fr_reference", b.ref.map(fmtNum).join("  "));
        setText("fr_test", b.test.map(fmtNum).join("  "));
        setText("ratio", b.ratio.map((v) => (Number.isFinite(v) ? fmtNum(v) : "–")).join("  "));
      }
    }
    return angles;
  }

  // f_r at pixel i: radiance over the light factor g = cos θi · I / d² (the table's θi and
  // light distance d, the result's light intensity I), as brdfdiff.shading.shade renders
  // L = f_r · g; and the ratio test / reference per channel.  null off the lit pixels.
  function brdfAt(i) {
    const t = V.table.arrays;
    if (t.mask[i] !== 1 || !t.light_distance) return null;
    const a = V.result.arrays;
    const I = V.result.header.light_intensity ?? 1;
    const d = t.light_distance[i], cos = Math.cos(t.theta_i[i]);
    const g = (cos * I) / (d * d);
    const ref = [0, 1, 2].map((c) => a.reference_linear[3 * i + c] / g);
    const test = [0, 1, 2].map((c) => a.test_linear[3 * i + c] / g);
    return { cos, I, d, g, ref, test, ratio: test.map((v, c) => (ref[c] > 0 ? v / ref[c] : NaN)) };
  }

  function onPointerMove(ev) {
    const index = V.frames.indexOf(ev.currentTarget);
    if (V.drag) {
      const s = scale();
      const dx = ev.clientX - V.drag.x, dy = ev.clientY - V.drag.y;
      if (Math.abs(dx) + Math.abs(dy) > 3) V.drag.moved = true;
      if (V.drag.moved) {
        V.cx = V.drag.cx - dx / s;
        V.cy = V.drag.cy - dy / s;
        clampPan();
        draw();
        return;
      }
    }
    if (!V.ready) return;
    const t0 = performance.now();
    const p = pixelAt(index, ev.clientX, ev.clientY);
    if (p && V.hover && p.x === V.hover.x && p.y === V.hover.y) return;
    V.hover = p;
    readout(p);
    placeMarkers();
    window.__hoverTimings.push(performance.now() - t0);
    if (window.__hoverTimings.length > 1000) window.__hoverTimings.splice(0, 500);
  }

  function onPointerLeave() {
    if (V.drag) return;
    V.hover = null;
    readout(V.pinned);
    placeMarkers();
  }

  function onPointerDown(ev) {
    if (ev.button !== 0) return;
    ev.currentTarget.setPointerCapture(ev.pointerId);
    V.drag = { x: ev.clientX, y: ev.clientY, cx: V.cx, cy: V.cy, moved: false };
  }

  function onPointerUp(ev) {
    const drag = V.drag;
    V.drag = null;
    if (!drag || drag.moved || !V.ready) { invalidateRects(); return; }
    const p = pixelAt(V.frames.indexOf(ev.currentTarget), ev.clientX, ev.clientY);
    if (p) pin(p);
  }

  // Click: pin the pixel and mark its cell on the blind-spot picture.
  function pin(p) {
    V.pinned = p;
    placeMarkers();
    const angles = readout(p);
    const note = $("#cell-mark");
    if (!V.cells) { note.textContent = ""; return; }
    if (!angles) {
      V.markedCell = null;
      note.textContent = `pixel ${p.x}, ${p.y}: no surface here (background)`;
      drawCells();
      return;
    }
    const h = V.cells.header;
    const idx = cellOf(h.domain, angles.theta_i, angles.phi_i, angles.theta_o, angles.phi_o);
    V.markedCell = idx;
    const flat = flatIndex(idx);
    const seen = V.cells.arrays.seen[flat] === 1;
    const lit = V.table.arrays.mask[p.y * V.W + p.x] === 1;
    note.textContent = `pixel ${p.x}, ${p.y} → cell [${idx.join(", ")}] ` +
      `(${h.axes.join(", ")}): ${seen ? "seen" : "unseen"} by this surface` +
      (lit ? "" : "; this pixel is not lit, so it does not count");
    note.dataset.cell = idx.join(",");
    drawCells();
  }

  // ------------------------------------------------------------------ view changes
  function clampPan() {
    V.cx = Math.min(V.W, Math.max(0, V.cx));
    V.cy = Math.min(V.H, Math.max(0, V.cy));
  }

  function zoomBy(factor, anchor) {
    const old = scale();
    if (V.pixelZoom) { V.zoom = old / fitScale(); V.pixelZoom = null; }
    V.zoom = Math.min(ZOOM_MAX, Math.max(ZOOM_MIN, V.zoom * factor));
    if (anchor) { // keep the image point under the anchor where it is
      const s = scale();
      const r = frameRects()[anchor.index];
      const ax = anchor.x - r.left - r.width / 2, ay = anchor.y - r.top - r.height / 2;
      V.cx += ax / old - ax / s;
      V.cy += ay / old - ay / s;
      clampPan();
    }
    draw();
  }

  // A pixel-exact step (1, 2 or 4 device pixels per image pixel) about the panel's centre.
  function pixelZoom(n) {
    V.pixelZoom = n;
    V.zoom = scale() / fitScale();
    draw();
  }

  function resetView() {
    V.zoom = 1;
    V.pixelZoom = null;
    V.cx = V.W / 2;
    V.cy = V.H / 2;
    draw();
  }

  function flip() { V.flipped = !V.flipped; draw(); }
  function toggleWipe() { V.wipe = !V.wipe; $("#wipe-on").checked = V.wipe; draw(); }

  function onKey(ev) {
    if (!V.doc || $("#viewer").hidden) return;
    const tag = (ev.target && ev.target.tagName) || "";
    if ((tag === "INPUT" && ev.target.type !== "range" && ev.target.type !== "checkbox") ||
        tag === "TEXTAREA" || tag === "SELECT") return;
    if (ev.ctrlKey || ev.metaKey || ev.altKey) return;
    const pan = 40 / scale();
    const actions = {
      f: flip, F: flip, w: toggleWipe, W: toggleWipe,
      "+": () => zoomBy(ZOOM_STEP), "=": () => zoomBy(ZOOM_STEP),
      "-": () => zoomBy(1 / ZOOM_STEP), _: () => zoomBy(1 / ZOOM_STEP),
      0: resetView,
      ArrowLeft: () => { V.cx -= pan; clampPan(); draw(); },
      ArrowRight: () => { V.cx += pan; clampPan(); draw(); },
      ArrowUp: () => { V.cy -= pan; clampPan(); draw(); },
      ArrowDown: () => { V.cy += pan; clampPan(); draw(); },
      "[": () => setWipe(V.wipePos - 0.05), "]": () => setWipe(V.wipePos + 0.05),
      v: nextView, V: nextView,
      1: () => pixelZoom(1), 2: () => pixelZoom(2), 4: () => pixelZoom(4),
      e: () => setExposure(V.tone.ev + EV_STEP), E: () => setExposure(V.tone.ev - EV_STEP),
      t: nextCurve, T: nextCurve, m: nextMap, M: nextMap,
    };
    if (ev.target.type === "range" && ev.key.startsWith("Arrow")) return; // the slider's own
    const act = actions[ev.key];
    if (act) { ev.preventDefault(); act(); }
  }

  function setWipe(pos) {
    V.wipePos = Math.min(1, Math.max(0, pos));
    V.wipe = true;
    $("#wipe-on").checked = true;
    $("#wipe").value = String(Math.round(V.wipePos * 100));
    draw();
  }

  function nextMap() {
    const sel = $("#viewer-map");
    sel.selectedIndex = (sel.selectedIndex + 1) % sel.options.length;
    load();
  }

  function nextView() {
    if (V.views > 1) {
      const sel = $("#viewer-view");
      sel.value = String((V.view + 1) % V.views);
      load();
    }
  }

  // ------------------------------------------------------------------ blind-spot picture
  function flatIndex(idx) {
    const shape = V.cells.header.shape;
    let f = 0;
    for (let k = 0; k < shape.length; k++) f = f * shape[k] + idx[k];
    return f;
  }

  // Picture geometry: rows and columns of cells (from the header), drawn with a gap between
  // the blocks of the outer axis; row 0 at the bottom.
  function pictureGeometry(h) {
    const ax = (name) => h.axes.indexOf(name);
    const pic = h.picture;
    const iso = h.domain !== "4d";
    const g = {
      rowAxes: pic.row_axes.map(ax), colAxes: pic.col_axes.map(ax),
      rows: pic.rows, cols: pic.cols, origin: pic.origin,
      cw: iso ? 4 : 3, ch: iso ? 12 : 3, gap: 2,
    };
    const inner = (axes) => (axes.length > 1 ? h.shape[axes[axes.length - 1]] : Infinity);
    g.rowBlock = inner(g.rowAxes);
    g.colBlock = inner(g.colAxes);
    const gaps = (n, block) => (Number.isFinite(block) ? Math.ceil(n / block) - 1 : 0);
    g.width = g.cols * g.cw + gaps(g.cols, g.colBlock) * g.gap;
    g.height = g.rows * g.ch + gaps(g.rows, g.rowBlock) * g.gap;
    return g;
  }

  function along(n, block, size, gap) { // pixel offset of cell n along an axis
    return n * size + (Number.isFinite(block) ? Math.floor(n / block) * gap : 0);
  }
  function cellAlong(px, count, block, size, gap) { // inverse of along (null in a gap)
    if (px < 0) return null;
    if (!Number.isFinite(block)) {
      const n = Math.floor(px / size);
      return n < count ? n : null;
    }
    const span = block * size + gap;
    const b = Math.floor(px / span), within = px - b * span;
    if (within >= block * size) return null;
    const n = b * block + Math.floor(within / size);
    return n < count ? n : null;
  }

  function rowColOf(idx, g) {
    const h = V.cells.header;
    let row = 0, col = 0;
    for (const a of g.rowAxes) row = row * h.shape[a] + idx[a];
    for (const a of g.colAxes) col = col * h.shape[a] + idx[a];
    return { row, col };
  }
  function idxOf(row, col, g) {
    const h = V.cells.header;
    const idx = new Array(h.shape.length).fill(0);
    for (const [axes, v0] of [[g.rowAxes, row], [g.colAxes, col]]) {
      let v = v0;
      for (let k = axes.length - 1; k >= 0; k--) {
        idx[axes[k]] = v % h.shape[axes[k]];
        v = Math.floor(v / h.shape[axes[k]]);
      }
    }
    return idx;
  }
  function cellRect(idx, g) {
    const { row, col } = rowColOf(idx, g);
    const r = g.origin === "lower" ? g.rows - 1 - row : row;
    return { x: along(col, g.colBlock, g.cw, g.gap), y: along(r, g.rowBlock, g.ch, g.gap),
             w: g.cw, h: g.ch };
  }

  function exists(idx) { // isotropic cells with theta_lo > theta_hi do not exist
    return V.cells.header.domain === "4d" || idx[0] <= idx[1];
  }

  function drawCells() {
    const canvas = $("#cell-canvas");
    if (!V.cells) { canvas.hidden = true; return; }
    canvas.hidden = false;
    const h = V.cells.header;
    const g = V.cellGeometry;
    canvas.width = g.width;
    canvas.height = g.height;
    canvas.style.width = `${g.width * (h.domain === "4d" ? 1 : 1.5)}px`;
    const ctx = canvas.getContext("2d");
    const d = V.cells.arrays.difference, seen = V.cells.arrays.seen;
    let top = 0;
    for (let k = 0; k < d.length; k++) if (d[k] > top) top = d[k];
    const img = ctx.createImageData(g.width, g.height);
    const px = img.data;
    px.fill(255); // white gaps between the blocks
    const total = h.shape.reduce((p, q) => p * q, 1);
    const idx = new Array(h.shape.length).fill(0);
    for (let f = 0; f < total; f++) {
      let v = f;
      for (let a = h.shape.length - 1; a >= 0; a--) { idx[a] = v % h.shape[a]; v = Math.floor(v / h.shape[a]); }
      // colours of brdfdiff.blindspot.blindspot_image: log10 D over 4 decades, seen blue,
      // unseen orange, no difference black; cells that do not exist light grey
      let rgb;
      if (!exists(idx)) rgb = [214, 214, 214];
      else {
        let b = 0;
        if (top > 0 && d[f] > 0) b = Math.max(0.08, Math.min(1, 1 + Math.log10(d[f] / top) / 4));
        const c = seen[f] ? [0.25, 0.6, 1.0] : [1.0, 0.55, 0.1];
        rgb = c.map((x) => Math.round(255 * x * b));
      }
      const r = cellRect(idx, g);
      for (let y = r.y; y < r.y + r.h; y++) {
        for (let x = r.x; x < r.x + r.w; x++) {
          const o = 4 * (y * g.width + x);
          px[o] = rgb[0]; px[o + 1] = rgb[1]; px[o + 2] = rgb[2]; px[o + 3] = 255;
        }
      }
    }
    ctx.putImageData(img, 0, 0);
    if (V.markedCell) {
      const r = cellRect(V.markedCell, g);
      ctx.lineWidth = 1;
      ctx.strokeStyle = "#00e676";
      ctx.strokeRect(r.x - 1.5, r.y - 1.5, r.w + 3, r.h + 3);
      ctx.strokeStyle = "#000";
      ctx.strokeRect(r.x - 2.5, r.y - 2.5, r.w + 5, r.h + 5);
    }
  }

  // The colour key of the picture: brightness log10 D over 4 decades below the largest cell,
  // for seen (blue) and unseen (orange) cells, and the swatches of no difference / no cell.
  function drawCellKey(d) {
    let top = 0;
    for (const v of d) if (v > top) top = v;
    for (const [id, c] of [["#cell-key-seen", [0.25, 0.6, 1.0]], ["#cell-key-unseen", [1.0, 0.55, 0.1]]]) {
      const cv = $(id), ctx = cv.getContext("2d");
      for (let x = 0; x < cv.width; x++) {
        const b = Math.max(0.08, (x + 0.5) / cv.width);
        ctx.fillStyle = `rgb(${c.map((v) => Math.round(255 * v * b)).join(",")})`;
        ctx.fillRect(x, 0, 1, cv.height);
      }
    }
    const SUP = { "-": "⁻", "+": "", 0: "⁰", 1: "¹", 2: "²", 3: "³", 4: "⁴", 5: "⁵", 6: "⁶", 7: "⁷", 8: "⁸", 9: "⁹" };
    const short = (v) => {
      if (!(v > 0)) return "0";
      const [m, e] = v.toExponential(1).split("e");
      return `${m}×10${[...e].map((ch) => SUP[ch]).join("")}`;
    };
    $("#cell-key-lo").textContent = short(top * 1e-4);
    $("#cell-key-hi").textContent = short(top);
  }

  function range(edges, k) { return [edges[k], edges[k + 1]]; }
  const fmtRange = ([a, b]) => `${fmtAngle(a)}…${fmtAngle(b)}°`;
  function fmtAngle(v) { return (Math.round(v * 10) / 10).toString().replace("-", "−"); }

  // theta range of the directions of an onion box: cos theta = cos(alpha) cos(beta)
  function thetaRange(a, b) {
    const near = (r) => (r[0] <= 0 && r[1] >= 0 ? 0 : Math.min(Math.abs(r[0]), Math.abs(r[1])));
    const far = (r) => Math.max(Math.abs(r[0]), Math.abs(r[1]));
    const t = (x, y) => Math.acos(Math.cos(x / DEG) * Math.cos(y / DEG)) * DEG;
    return [t(near(a), near(b)), t(far(a), far(b))];
  }

  const CELL_HINT = "Point at a cell to list the angles it covers; click a pixel above to mark its cell.";
  const AXIS_WORDS = { beta_i: "β_i", alpha_i: "α_i", beta_o: "β_o", alpha_o: "α_o",
                       theta_lo: "θ_lo", theta_hi: "θ_hi", dphi: "|φi − φo|" };

  // The angles of a cell, in words (and as numbers for the page's tests).
  function describeCell(idx) {
    const h = V.cells.header;
    const ranges = {};
    h.axes.forEach((a, k) => { ranges[a] = range(h.edges_deg[a], idx[k]); });
    const parts = h.axes.map((a) => `${AXIS_WORDS[a]} ${fmtRange(ranges[a])}`);
    if (h.domain === "4d") {
      ranges.theta_i = thetaRange(ranges.alpha_i, ranges.beta_i);
      ranges.theta_o = thetaRange(ranges.alpha_o, ranges.beta_o);
      parts.push(`so θi ${fmtRange(ranges.theta_i)}, θo ${fmtRange(ranges.theta_o)}`);
    } else {
      parts.push("θ_lo = min(θi, θo), θ_hi = max(θi, θo)");
    }
    return { text: parts.join(", "), ranges };
  }

  function onCellMove(ev) {
    if (!V.cells) return;
    const g = V.cellGeometry;
    const canvas = ev.currentTarget;
    const r = canvas.getBoundingClientRect();
    const k = g.width / r.width;
    const x = (ev.clientX - r.left) * k, y = (ev.clientY - r.top) * k;
    const col = cellAlong(x, g.cols, g.colBlock, g.cw, g.gap);
    let row = cellAlong(y, g.rows, g.rowBlock, g.ch, g.gap);
    const info = $("#cell-info");
    if (col === null || row === null) { info.textContent = CELL_HINT; delete info.dataset.cell; return; }
    if (g.origin === "lower") row = g.rows - 1 - row;
    const idx = idxOf(row, col, g);
    info.dataset.cell = idx.join(",");
    if (!exists(idx)) {
      info.dataset.state = "none";
      info.textContent = `no such cell (θ_lo > θ_hi): ${describeCell(idx).text}`;
      return;
    }
    const f = flatIndex(idx);
    const seen = V.cells.arrays.seen[f] === 1;
    const d = V.cells.arrays.difference[f];
    info.dataset.state = seen ? "seen" : "unseen";
    const desc = describeCell(idx);
    info.dataset.ranges = JSON.stringify(desc.ranges);
    const share = V.cellTotal > 0 ? ` (${fmtNum(100 * d / V.cellTotal)} % of the total)` : "";
    info.textContent = `${seen ? "seen" : "unseen"} cell [${idx.join(", ")}]: ${desc.text}; ` +
      `D = ${fmtNum(d)}${share}`;
  }

  // ------------------------------------------------------------------ histogram
  // The selected map pooled over the lit pixels (mask 1) of the image region in view (every
  // pixel at least partly inside the panel: the whole image at Fit), finite values only:
  // count, mean, median, p95 (numpy's linear interpolation), max, and 40 bins over the map's
  // colour range (values outside it in the end bins).
  const HIST_BINS = 40;
  function histogramRegion() {
    const s = scale(), r = frameRects()[0];
    const hw = r.width / 2 / s, hh = r.height / 2 / s;
    return { x0: Math.max(0, Math.floor(V.cx - hw)), x1: Math.min(V.W, Math.ceil(V.cx + hw)),
             y0: Math.max(0, Math.floor(V.cy - hh)), y1: Math.min(V.H, Math.ceil(V.cy + hh)) };
  }

  function updateHistogram() {
    V.histTimer = null;
    const box = $("#hist-box");
    if (!V.ready || !V.mapValues) { box.hidden = true; return null; }
    box.hidden = false;
    const reg = histogramRegion();
    const mask = V.table.arrays.mask, m = V.mapValues;
    const vals = new Float64Array(Math.max(0, (reg.x1 - reg.x0) * (reg.y1 - reg.y0)));
    let n = 0, sum = 0;
    for (let y = reg.y0; y < reg.y1; y++) {
      for (let x = reg.x0, i = y * V.W + reg.x0; x < reg.x1; x++, i++) {
        const v = m[i];
        if (mask[i] === 1 && Number.isFinite(v)) { vals[n++] = v; sum += v; }
      }
    }
    const sorted = vals.subarray(0, n).sort();
    const st = { n, mean: n ? sum / n : NaN, median: quantile(sorted, 0.5),
                 p95: quantile(sorted, 0.95), max: n ? sorted[n - 1] : NaN, ...reg, map: V.map };
    const [lo, hi] = V.mapRange;
    const bins = new Array(HIST_BINS).fill(0);
    const w = hi > lo ? (hi - lo) / HIST_BINS : 1;
    for (let k = 0; k < n; k++) bins[Math.min(HIST_BINS - 1, Math.max(0, Math.floor((sorted[k] - lo) / w)))]++;
    const c = $("#hist-canvas"), ctx = c.getContext("2d");
    ctx.clearRect(0, 0, c.width, c.height);
    const top = Math.max(1, ...bins), bw = c.width / HIST_BINS;
    ctx.fillStyle = "#4a78b5";
    bins.forEach((b, k) => {
      const h = Math.round((c.height - 1) * b / top);
      ctx.fillRect(Math.round(k * bw), c.height - h, Math.max(1, Math.round(bw) - 1), h);
    });
    const mark = (v, colour) => { // mean and p95 as lines
      if (!Number.isFinite(v)) return;
      const x = Math.round(Math.min(1, Math.max(0, (v - lo) / (hi - lo || 1))) * (c.width - 1)) + 0.5;
      ctx.strokeStyle = colour; ctx.beginPath(); ctx.moveTo(x, 0); ctx.lineTo(x, c.height); ctx.stroke();
    };
    mark(st.mean, "#e0a000");
    mark(st.p95, "#c0392b");
    const short = (v) => String(Number(v.toPrecision(3)));
    $("#hist-lo").textContent = short(lo);
    $("#hist-hi").textContent = short(hi);
    $("#hist-title").textContent = `${V.map} over ${n.toLocaleString("en")} lit pixels ` +
      (reg.x0 === 0 && reg.y0 === 0 && reg.x1 === V.W && reg.y1 === V.H ? "(whole image)"
        : `in view (x ${reg.x0}–${reg.x1 - 1}, y ${reg.y0}–${reg.y1 - 1})`);
    const out = $("#hist-stats");
    for (const k of ["mean", "median", "p95", "max"]) $(`[data-stat="${k}"]`, out).textContent = fmtNum(st[k]);
    out.dataset.stats = JSON.stringify(st);
    return st;
  }

  function scheduleHistogram() { // at most one per 80 ms while panning or zooming
    if (!V.histTimer) V.histTimer = setTimeout(updateHistogram, 80);
  }

  // ------------------------------------------------------------------ loading
  async function load() {
    const token = ++V.token;
    V.ready = false;
    $("#viewer").dataset.ready = "0";
    const doc = V.doc;
    const name = $("#viewer-surface").value;
    const s = doc.surfaces[name];
    const t = s.table;
    const views = t.views || 1;
    if (name !== V.surface) {
      V.surface = name;
      fillSelect($("#viewer-view"), Array.from({ length: views },
        (_, k) => [String(k), `view ${k + 1} of ${views}`]));
      $("#viewer-view-wrap").hidden = views < 2;
      const ms = $("#viewer-map");
      const keep = ms.value;
      const maps = Object.keys(s.maps).map((m) => [m, m]);
      fillSelect(ms, [...(maps.length ? maps : [["delta_e2000", "delta_e2000 (grey, computed)"]]),
                      [RATIO_MAP, "log2 ratio test/ref"]]);
      ms.value = [...ms.options].some((o) => o.value === keep) ? keep
        : (s.maps.delta_e2000 ? "delta_e2000" : ms.options[0].value);
    }
    const view = Number($("#viewer-view").value || 0);
    const sizeChanged = t.width !== V.W || t.height !== V.H;
    V.view = view; V.views = views; V.W = t.width; V.H = t.height;
    V.map = $("#viewer-map").value;
    for (const f of V.frames) f.style.aspectRatio = `${t.width} / ${t.height}`;
    invalidateRects();
    if (sizeChanged) { V.zoom = 1; V.cx = V.W / 2; V.cy = V.H / 2; }
    V.hover = V.pinned = null;
    V.markedCell = null;
    $("#cell-mark").textContent = "";
    $("#viewer-status").textContent = "loading pixel data…";
    try {
      const res = `${t.width}x${t.height}`;
      const jobs = [
        loadPack(`v1/tables/${encodeURIComponent(t.name)}/pixels?resolution=${res}&view=${view}`),
        loadPack(`v1/results/${encodeURIComponent(doc.id)}/pixels?surface=${encodeURIComponent(name)}&view=${view}`),
        s.blind_spot_image ? loadPack(`v1/results/${encodeURIComponent(doc.id)}/cells?surface=${encodeURIComponent(name)}`) : null,
        s.maps[V.map] ? loadImage(s.maps[V.map]) : null,
      ];
      const [table, result, cells, map] = await Promise.all(jobs);
      if (token !== V.token) return;
      if (table.header.content_digest !== t.content_digest)
        throw new Error(`table ${t.name}: the server's table (${table.header.content_digest.slice(0, 12)}…) is not the result's (${t.content_digest.slice(0, 12)}…)`);
      V.table = table; V.result = result; V.cells = cells;
      V.tone.base = exposureBase(result.arrays.reference_linear, table.arrays.mask);
      const ratio = V.map === RATIO_MAP;
      V.mapValues = ratio ? ratioValues(result.arrays, table.arrays.mask) : result.arrays[V.map] || result.arrays.delta_e2000;
      V.mapRange = ratio ? RATIO_RANGE : (result.header.map_ranges && result.header.map_ranges[V.map]) || dataRange(V.mapValues);
      V.img.map = ratio ? ratioCanvas(V.mapValues) : map || greyMap(result.arrays.delta_e2000);
      V.cellGeometry = cells ? pictureGeometry(cells.header) : null;
      V.cellTotal = 0;
      if (cells) for (const v of cells.arrays.difference) V.cellTotal += v;
      $("#cells-box").hidden = !cells;
      if (cells) {
        $("#cell-axes").textContent = cells.header.domain === "4d"
          ? "4D onion cells: columns β_i blocks (−90…90°), β_o inside; rows α_i blocks, α_o inside (−90° at the bottom)"
          : "isotropic cells: columns |φi − φo| blocks (0…180°), θ_hi inside (0…90°); rows θ_lo (0° at the bottom)";
      }
      drawCells();
      if (cells) drawCellKey(cells.arrays.difference);
      $("#cell-info").textContent = CELL_HINT;
      delete $("#cell-info").dataset.cell;
      const legend = $("#map-legend");
      legend.hidden = !map && !ratio;
      if (ratio) drawRatioLegend(legend);
      else if (map) drawLegend(legend, map, V.mapRange);
      $("#map-caption").textContent = ratio ? "log2 ratio (stops)" : V.map;
      $("#map-caption").title = ratio ? "log2(Y_test / Y_ref), Rec. 709 luminance; blue: test darker, red: brighter; black: unlit or zero" : "";
      // the value of the map shown, unless it is ΔE2000 (its own row)
      V.mapRow = V.map !== "delta_e2000" && !!V.mapValues;
      $("#map-row").hidden = !V.mapRow;
      $("#map-row th").textContent = ratio ? "log2 ratio" : V.map;
      V.ready = true;
      retone();
      $("#viewer").dataset.ready = "1";
      $("#viewer-status").textContent =
        `${t.name} ${t.width}×${t.height}${views > 1 ? `, view ${view + 1}/${views}` : ""}: ` +
        "point at a pixel to read it; click to mark its blind-spot cell";
      readout(null);
      updateHistogram();
    } catch (e) {
      if (token !== V.token) return;
      $("#viewer-status").textContent = `cannot load the pixel data: ${e.message}`;
    }
  }

  // The colour bar of a heat-map PNG (its column W + 8 .. W + 24, rows 16 .. H - 16:
  // brdfdiff.maps.heatmap_rgb) with the value range of the map.
  function drawLegend(box, img, rangeLo) {
    const c = $("canvas", box);
    const ctx = c.getContext("2d");
    const hpng = img.naturalHeight;
    ctx.clearRect(0, 0, c.width, c.height);
    ctx.imageSmoothingEnabled = true;
    ctx.save(); // the vertical bar (high values on top) laid horizontally, high on the right
    ctx.translate(c.width, 0);
    ctx.rotate(Math.PI / 2);
    ctx.drawImage(img, V.W + 10, 16, 12, hpng - 32, 0, 0, c.height, c.width);
    ctx.restore();
    const short = (v) => String(Number(v.toPrecision(4)));
    $(".hi", box).textContent = rangeLo ? short(rangeLo[1]) : "";
    $(".lo", box).textContent = rangeLo ? short(rangeLo[0]) : "";
  }

  function drawRatioLegend(box) { // the colour map of log2_ratio, −2 … +2 stops
    const c = $("canvas", box), ctx = c.getContext("2d");
    for (let x = 0; x < c.width; x++) {
      const rgb = ratioColour(RATIO_RANGE[0] + (RATIO_RANGE[1] - RATIO_RANGE[0]) * (x + 0.5) / c.width);
      ctx.fillStyle = `rgb(${rgb.join(",")})`;
      ctx.fillRect(x, 0, 1, c.height);
    }
    $(".lo", box).textContent = "−2";
    $(".hi", box).textContent = "+2";
    box.title = "test/reference luminance: −2 stops = ¼×, +2 stops = 4×";
  }

  function dataRange(values) {
    let lo = Infinity, hi = -Infinity;
    for (const v of values) if (Number.isFinite(v)) { if (v < lo) lo = v; if (v > hi) hi = v; }
    return lo <= hi ? [lo, hi] : [0, 1];
  }

  function greyMap(de) { // ΔE2000 as grey levels, 0 .. max (no map PNG in the result)
    const c = document.createElement("canvas");
    c.width = V.W; c.height = V.H;
    const ctx = c.getContext("2d");
    const img = ctx.createImageData(V.W, V.H);
    let top = 0;
    for (const v of de) if (v > top) top = v;
    for (let i = 0; i < de.length; i++) {
      const g = top > 0 ? Math.round(255 * de[i] / top) : 0;
      img.data[4 * i] = img.data[4 * i + 1] = img.data[4 * i + 2] = g;
      img.data[4 * i + 3] = 255;
    }
    ctx.putImageData(img, 0, 0);
    return c;
  }

  // ------------------------------------------------------------------ set-up
  // Forget the packs and images of other results (a 1280x960 result view holds 34 MB), and
  // all but the last few table views.
  function forget(keepResult) {
    for (const cache of [packs, images]) {
      for (const url of [...cache.keys()]) {
        const m = url.match(/\/v1\/results\/([^/?]+)/);
        if (m && decodeURIComponent(m[1]) !== keepResult) cache.delete(url);
      }
    }
    const tables = [...packs.keys()].filter((u) => u.includes("/v1/tables/"));
    for (const url of tables.slice(0, Math.max(0, tables.length - 8))) packs.delete(url);
  }

  /** Replace the options of a <select> with [value, text] pairs. */
  function fillSelect(select, options) {
    select.replaceChildren(...options.map(([value, text]) => {
      const o = document.createElement("option");
      o.value = value;
      o.textContent = text;
      return o;
    }));
  }

  function show(doc) {
    forget(doc.id);
    V.doc = doc;
    V.surface = null;
    fillSelect($("#viewer-surface"), Object.keys(doc.surfaces).map((n) => [n, n]));
    $("#viewer").hidden = false;
    layoutPanels();
    load();
  }

  function init() {
    V.frames = [...document.querySelectorAll("#viewer .frame")];
    V.markers = V.frames.map((f) => ({ hover: $(".marker.hover", f), pin: $(".marker.pin", f) }));
    for (const f of V.frames) {
      f.addEventListener("pointermove", onPointerMove);
      f.addEventListener("pointerleave", onPointerLeave);
      f.addEventListener("pointerenter", invalidateRects);
      f.addEventListener("pointerdown", onPointerDown);
      f.addEventListener("pointerup", onPointerUp);
      f.addEventListener("wheel", (ev) => {
        ev.preventDefault();
        zoomBy(Math.exp(-ev.deltaY * 0.002), { index: V.frames.indexOf(f), x: ev.clientX, y: ev.clientY });
      }, { passive: false });
    }
    for (const td of document.querySelectorAll("#readout [data-key]")) out[td.dataset.key] = td;
    $("#viewer-surface").addEventListener("change", load);
    $("#viewer-view").addEventListener("change", load);
    $("#viewer-map").addEventListener("change", load);
    $("#flip").addEventListener("click", flip);
    $("#wipe-on").addEventListener("change", (e) => { V.wipe = e.target.checked; draw(); });
    $("#wipe").addEventListener("input", (e) => setWipe(Number(e.target.value) / 100));
    $("#zoom-in").addEventListener("click", () => zoomBy(ZOOM_STEP));
    $("#zoom-out").addEventListener("click", () => zoomBy(1 / ZOOM_STEP));
    $("#zoom-reset").addEventListener("click", resetView);
    for (const b of document.querySelectorAll(".zoom-step[data-zoom]"))
      if (b.dataset.zoom !== "fit") b.addEventListener("click", () => pixelZoom(Number(b.dataset.zoom)));
    $("#ev").addEventListener("input", (e) => setExposure(Number(e.target.value)));
    $("#ev-reset").addEventListener("click", () => setExposure(0));
    $("#tone").addEventListener("change", (e) => setCurve(e.target.value));
    const cells = $("#cell-canvas");
    cells.addEventListener("pointermove", onCellMove);
    cells.addEventListener("pointerleave", () => { $("#cell-info").textContent = CELL_HINT; });
    document.addEventListener("keydown", onKey);
    const relayout = () => { layoutPanels(); invalidateRects(); draw(); };
    window.addEventListener("resize", relayout);
    if (window.ResizeObserver) new ResizeObserver(relayout).observe($("#viewer .panels"));
    window.addEventListener("scroll", invalidateRects, { passive: true });
  }

  init();

  // for app.js and the page's tests
  window.brdfViewer = {
    show,
    state: V,
    halfDiff,
    cellOf,
    setExposure,
    setCurve,
    pixelZoom,
    updateHistogram,
    brdfAt: (x, y) => brdfAt(y * V.W + x),
    // the RGBA bytes of the tone-mapped reference or test render (W x H, row-major)
    renderBytes(name) {
      const c = V.img[name];
      return Array.from(c.getContext("2d").getImageData(0, 0, c.width, c.height).data);
    },
    // client coordinates of the centre of pixel (x, y) in panel `index`
    clientPoint(index, x, y) {
      const r = V.frames[index].getBoundingClientRect();
      const s = scale();
      return { x: r.left + r.width / 2 + (x + 0.5 - V.cx) * s,
               y: r.top + r.height / 2 + (y + 0.5 - V.cy) * s };
    },
    // client coordinates of the centre of a cell of the blind-spot picture
    cellPoint(idx) {
      const c = $("#cell-canvas");
      const r = c.getBoundingClientRect();
      const rect = cellRect(idx, V.cellGeometry);
      const k = r.width / V.cellGeometry.width;
      return { x: r.left + (rect.x + rect.w / 2) * k, y: r.top + (rect.y + rect.h / 2) * k };
    },
  };
})();
