// brdfdiff web viewer: the pixel viewer of a compare result (plain JS, no build step).
//
// Three panels in step (zoom and pan shared): reference (F flips it to the test, W wipes
// between them), test, and one difference map.  Pointing at a pixel reads its directions and
// values from arrays fetched once per table view and once per result view (array packs of
// /v1/tables/{name}/pixels, /v1/results/{id}/pixels and /v1/results/{id}/cells, see
// brdfdiff.http.routers.pixels): no request per pointer move.  Clicking a pixel marks its
// cell on the blind-spot picture; pointing at a cell of the picture lists its angles.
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

  // screen pixels per image pixel; from the cached frame size, so that a pointer move never
  // forces a layout
  function scale() {
    return (frameRects()[0].width / V.W) * V.zoom;
  }

  // ------------------------------------------------------------------ drawing
  function drawImageInto(ctx, img, dpr, s, fw, fh, sx, sy) {
    ctx.imageSmoothingEnabled = s < 1;
    ctx.setTransform(dpr * s, 0, 0, dpr * s, dpr * (fw / 2 - V.cx * s), dpr * (fh / 2 - V.cy * s));
    ctx.drawImage(img, sx, sy, V.W, V.H, 0, 0, V.W, V.H);
  }

  function draw() {
    if (!V.W) return;
    const dpr = window.devicePixelRatio || 1;
    const s = scale();
    const row = V.view * V.H;
    const rects = frameRects();
    V.frames.forEach((frame, k) => {
      const canvas = $("canvas", frame);
      const fw = rects[0].width, fh = rects[0].height; // one size: the panels in step
      const cw = Math.round(fw * dpr), ch = Math.round(fh * dpr);
      if (canvas.width !== cw || canvas.height !== ch) { canvas.width = cw; canvas.height = ch; }
      const ctx = canvas.getContext("2d");
      ctx.setTransform(1, 0, 0, 1, 0, 0);
      ctx.fillStyle = "#1d1f23";
      ctx.fillRect(0, 0, cw, ch);
      const kind = frame.dataset.panel;
      if (kind === "compare") {
        const first = V.flipped ? V.img.test : V.img.reference;
        const second = V.flipped ? V.img.reference : V.img.test;
        if (first) drawImageInto(ctx, first, dpr, s, fw, fh, 0, row);
        if (V.wipe && second) {
          ctx.save();
          ctx.setTransform(1, 0, 0, 1, 0, 0);
          ctx.beginPath();
          ctx.rect(Math.round(V.wipePos * cw), 0, cw, ch);
          ctx.clip();
          drawImageInto(ctx, second, dpr, s, fw, fh, 0, row);
          ctx.restore();
        }
      } else if (kind === "test") {
        if (V.img.test) drawImageInto(ctx, V.img.test, dpr, s, fw, fh, 0, row);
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
    $("#zoom-level").textContent =
      `zoom ${V.zoom.toFixed(V.zoom < 10 ? 2 : 1)}× · ${s.toFixed(s < 10 ? 2 : 1)} screen px per pixel`;
    placeMarkers();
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
      if (V.mapRow) setText("map_value", fmtNum(a[V.map][i]));
    }
    return angles;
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

  function resetView() {
    V.zoom = 1;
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
      fillSelect(ms, maps.length ? maps : [["delta_e2000", "delta_e2000 (grey, computed)"]]);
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
        loadImage(s.renders.reference), loadImage(s.renders.test),
        s.maps[V.map] ? loadImage(s.maps[V.map]) : null,
      ];
      const [table, result, cells, ref, test, map] = await Promise.all(jobs);
      if (token !== V.token) return;
      if (table.header.content_digest !== t.content_digest)
        throw new Error(`table ${t.name}: the server's table (${table.header.content_digest.slice(0, 12)}…) is not the result's (${t.content_digest.slice(0, 12)}…)`);
      V.table = table; V.result = result; V.cells = cells;
      V.img.reference = ref; V.img.test = test;
      V.img.map = map || greyMap(result.arrays.delta_e2000);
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
      $("#cell-info").textContent = CELL_HINT;
      delete $("#cell-info").dataset.cell;
      const legend = $("#map-legend");
      legend.hidden = !map;
      if (map) drawLegend(legend, map, result.header.map_ranges && result.header.map_ranges[V.map]);
      $("#map-caption").textContent = V.map;
      // the value of the map shown, unless it is ΔE2000 (its own row)
      V.mapRow = V.map !== "delta_e2000" && !!result.arrays[V.map];
      $("#map-row").hidden = !V.mapRow;
      $("#map-row th").textContent = V.map;
      V.ready = true;
      $("#viewer").dataset.ready = "1";
      $("#viewer-status").textContent =
        `${t.name} ${t.width}×${t.height}${views > 1 ? `, view ${view + 1}/${views}` : ""}: ` +
        "point at a pixel to read it; click to mark its blind-spot cell";
      draw();
      readout(null);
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
    const cells = $("#cell-canvas");
    cells.addEventListener("pointermove", onCellMove);
    cells.addEventListener("pointerleave", () => { $("#cell-info").textContent = CELL_HINT; });
    document.addEventListener("keydown", onKey);
    window.addEventListener("resize", () => { invalidateRects(); draw(); });
    if (window.ResizeObserver) new ResizeObserver(() => { invalidateRects(); draw(); }).observe(V.frames[0]);
    window.addEventListener("scroll", invalidateRects, { passive: true });
  }

  init();

  // for app.js and the page's tests
  window.brdfViewer = {
    show,
    state: V,
    halfDiff,
    cellOf,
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
