'use strict';
// The labeling page of `keypose label serve`: one view at a time, clicks kept in image pixels
// (OpenCV's convention: the centre of the top-left pixel is 0,0), and after every change the
// server triangulates the clicks and sends each keypoint's reprojection into every view.

const COLORS = ['#ff6b6b', '#4ecdc4', '#ffd166', '#a78bfa', '#7bd88f', '#f78c6b', '#5ab0f6', '#f06292'];
const CLICK_SLOP_PX = 4;   // a press that moves less than this is a click, not a drag
const HIT_PX = 9;          // a drag that starts this close to a point moves it
const $ = id => document.getElementById(id);
const canvas = $('view');
const ctx = canvas.getContext('2d');

const st = {
  session: null, views: [], images: [],
  points: [],   // points[view][keypoint]: [u, v] or null
  skipped: [],  // skipped[view][keypoint]: marked not visible
  view: 0, kp: 0, zoom: 1, panX: 0, panY: 0, fitted: true,
  undo: [], tri: null, triSeq: 0, triDone: 0, saving: false,
  revision: 'none', dirty: false, finished: false, drawn: [],
};

// ---- server ----
async function api(path, body) {
  const init = body === undefined ? {} :
    {method: 'POST', headers: {'Content-Type': 'application/json'}, body: JSON.stringify(body)};
  const r = await fetch(path, init);
  const j = await r.json().catch(() => ({error: `${r.status} ${r.statusText}`}));
  if (!r.ok) throw new Error(j.error || `HTTP ${r.status}`);
  return j;
}

function clicksJson() {
  return {
    format: 'keypose-clicks', version: 1, keypoints: st.session.keypoints,
    views: st.views.map((v, i) => ({frame: v.frame, image: v.image, points: st.points[i]}))
      .filter(v => v.points.some(p => p)),
  };
}

async function triangulate() {
  const seq = ++st.triSeq;
  try {
    const r = await api('/api/triangulate', {clicks: clicksJson()});
    if (seq === st.triSeq) { st.tri = r; render(); }
  } catch (e) {
    if (seq === st.triSeq) setStatus('triangulation failed: ' + e.message, 'error');
  } finally {
    if (seq === st.triSeq) st.triDone = seq;
  }
}

async function save() {
  if (st.saving) return false;
  st.saving = true;
  try {
    const r = await api('/api/save', {scan_id: st.session.scan_id, revision: st.revision, clicks: clicksJson()});
    st.revision = r.revision;
    st.dirty = false;
    setStatus(`saved ${r.views} views to ${r.path} at ${new Date().toLocaleTimeString()}`, 'good');
    return true;
  } catch (e) {
    setStatus('not saved: ' + e.message, 'error');
    return false;
  } finally {
    st.saving = false;
  }
}

async function done() {
  if (!(await save())) return;
  await api('/api/done', {});
  st.finished = true;
  setStatus('done: the labeling goes on in the terminal; this page can be closed', 'good');
}

// ---- geometry ----
const toScreen = (u, v) => [(u + 0.5) * st.zoom + st.panX, (v + 0.5) * st.zoom + st.panY];
const toImage = (x, y) => [(x - st.panX) / st.zoom - 0.5, (y - st.panY) / st.zoom - 0.5];
const local = e => { const r = canvas.getBoundingClientRect(); return [e.clientX - r.left, e.clientY - r.top]; };
const view = () => st.views[st.view];
const K = () => st.session.keypoints;

function resize() {
  const dpr = window.devicePixelRatio || 1;
  canvas.width = Math.round(canvas.clientWidth * dpr);
  canvas.height = Math.round(canvas.clientHeight * dpr);
  if (st.fitted) fit();
  draw();
}

function fit() {
  const v = view(), w = canvas.clientWidth, h = canvas.clientHeight;
  st.zoom = Math.min(w / v.width, h / v.height);
  st.panX = (w - v.width * st.zoom) / 2;
  st.panY = (h - v.height * st.zoom) / 2;
  st.fitted = true;
}

// Zoomed in, a new view centres on where its keypoints are (clicked or reprojected).
function centreOnKeypoints() {
  const key = view().key, pts = [];
  for (let k = 0; k < K(); ++k) {
    const p = st.points[st.view][k] || reprojection(k, key);
    if (p) pts.push(p);
  }
  if (!pts.length) return;
  const u = pts.reduce((a, p) => a + p[0], 0) / pts.length, v = pts.reduce((a, p) => a + p[1], 0) / pts.length;
  st.panX = canvas.clientWidth / 2 - (u + 0.5) * st.zoom;
  st.panY = canvas.clientHeight / 2 - (v + 0.5) * st.zoom;
}

const reprojection = (k, key) => {
  const t = st.tri && st.tri.keypoints[k];
  return t && t.ok && t.reprojections[key] ? t.reprojections[key] : null;
};
const residual = (k, key) => {
  const t = st.tri && st.tri.keypoints[k];
  return t ? t.residuals.find(r => r.view === key) : undefined;
};

// ---- editing ----
// Undo goes back to the clicks, the view and the keypoint as they were.
const snapshot = () => JSON.stringify({points: st.points, skipped: st.skipped, view: st.view, kp: st.kp});

function changed(before) {
  st.undo.push(before);
  st.dirty = true;
  setStatus('unsaved changes', 'dirty');
  render();
  triangulate();
}

function nextOpenKeypoint(from) {
  for (let i = 1; i <= K(); ++i) {
    const k = (from + i) % K();
    if (!st.points[st.view][k] && !st.skipped[st.view][k]) return k;
  }
  return from;
}

// Sets the current keypoint in this view: a point, or none (skipped: marked not visible).
function setCurrent(point, skipped, advance, before) {
  st.points[st.view][st.kp] = point;
  st.skipped[st.view][st.kp] = skipped;
  if (advance) st.kp = nextOpenKeypoint(st.kp);
  changed(before);
}

function place(x, y, before) {
  const [u, v] = toImage(x, y), w = view();
  if (u < -0.5 || v < -0.5 || u > w.width - 0.5 || v > w.height - 0.5) return;
  setCurrent([u, v], false, true, before);
}

const skip = () => setCurrent(null, true, true, snapshot());
const removeClick = () => setCurrent(null, false, false, snapshot());

function undo() {
  if (!st.undo.length) return;
  const s = JSON.parse(st.undo.pop());
  st.points = s.points;
  st.skipped = s.skipped;
  if (s.view !== st.view) selectView(s.view);
  st.kp = s.kp;
  st.dirty = true;
  setStatus('unsaved changes', 'dirty');
  render();
  triangulate();
}

function selectView(i) {
  st.view = (i + st.views.length) % st.views.length;
  if (st.fitted) fit(); else centreOnKeypoints();
  st.kp = nextOpenKeypoint(K() - 1);  // the first keypoint still to click here, in order
  render();
}

function selectKeypoint(k) {
  st.kp = (k + K()) % K();
  render();
}

// ---- mouse and keys ----
let drag = null;

function hitPoint(x, y) {
  let best = -1, bestD = HIT_PX;
  st.points[st.view].forEach((p, k) => {
    if (!p) return;
    const [px, py] = toScreen(p[0], p[1]), d = Math.hypot(px - x, py - y);
    if (d < bestD) { best = k; bestD = d; }
  });
  return best;
}

canvas.addEventListener('pointerdown', e => {
  if (!st.session) return;
  const [x, y] = local(e);
  canvas.setPointerCapture(e.pointerId);
  drag = {x0: x, y0: y, x, y, button: e.button, point: e.button === 0 ? hitPoint(x, y) : -1, moved: false,
          before: snapshot()};
});

canvas.addEventListener('pointermove', e => {
  if (!drag) return;
  const [x, y] = local(e);
  if (!drag.moved && Math.hypot(x - drag.x0, y - drag.y0) > CLICK_SLOP_PX) drag.moved = true;
  if (drag.moved) {
    if (drag.point >= 0) {
      st.points[st.view][drag.point] = toImage(x, y);
    } else {
      st.panX += x - drag.x;
      st.panY += y - drag.y;
      st.fitted = false;
    }
    draw();
  }
  drag.x = x;
  drag.y = y;
});

canvas.addEventListener('pointerup', e => {
  if (!drag) return;
  const d = drag;
  drag = null;
  const [x, y] = local(e);
  if (d.moved && d.point >= 0) {
    st.kp = d.point;
    changed(d.before);
  } else if (!d.moved && d.button === 0) {
    place(x, y, d.before);
  }
});

canvas.addEventListener('contextmenu', e => e.preventDefault());

canvas.addEventListener('wheel', e => {
  if (!st.session) return;
  e.preventDefault();
  const [x, y] = local(e);
  const v = view(), fitZoom = Math.min(canvas.clientWidth / v.width, canvas.clientHeight / v.height);
  const zoom = Math.min(32, Math.max(fitZoom / 2, st.zoom * Math.exp(-e.deltaY * 0.0015)));
  st.panX = x - (x - st.panX) * zoom / st.zoom;  // the pixel under the cursor stays there
  st.panY = y - (y - st.panY) * zoom / st.zoom;
  st.zoom = zoom;
  st.fitted = false;
  draw();
}, {passive: false});

document.addEventListener('keydown', e => {
  if (!st.session) return;
  const key = e.key, n = st.views.length;
  if ((e.ctrlKey || e.metaKey) && key === 's') { e.preventDefault(); save(); return; }
  if ((e.ctrlKey || e.metaKey) && key === 'z') { e.preventDefault(); undo(); return; }
  if (e.ctrlKey || e.metaKey || e.altKey) return;
  if (key === 'n' || key === 'ArrowRight' || key === 'Enter') selectView(st.view + 1);
  else if (key === 'p' || key === 'ArrowLeft') selectView(st.view - 1 + n);
  else if (key === 'Tab') selectKeypoint(st.kp + (e.shiftKey ? -1 : 1));
  else if (key === 's') skip();
  else if (key === 'u') undo();
  else if (key === 'Delete' || key === 'Backspace') removeClick();
  else if (key === 'f') { fit(); draw(); }
  else if (/^[0-9]$/.test(key) && +key < K()) selectKeypoint(+key);
  else return;
  e.preventDefault();
});

$('save').addEventListener('click', () => save());
$('done').addEventListener('click', () => done());
window.addEventListener('resize', resize);
window.addEventListener('beforeunload', e => { if (st.dirty) { e.preventDefault(); e.returnValue = ''; } });

// ---- drawing ----
function setStatus(text, kind) {
  const s = $('status');
  s.textContent = text;
  s.className = kind || '';
}

function draw() {
  if (!st.session) return;
  const dpr = window.devicePixelRatio || 1, w = canvas.clientWidth, h = canvas.clientHeight;
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = '#000';
  ctx.fillRect(0, 0, w, h);
  const v = view(), im = st.images[st.view];
  ctx.imageSmoothingEnabled = st.zoom < 2;
  if (im.complete && im.naturalWidth) ctx.drawImage(im, st.panX, st.panY, v.width * st.zoom, v.height * st.zoom);
  st.drawn = [];
  for (let k = 0; k < K(); ++k) {
    const color = COLORS[k % COLORS.length], current = k === st.kp;
    const rep = reprojection(k, v.key), click = st.points[st.view][k], res = residual(k, v.key);
    const flagged = !!(res && res.flagged);
    if (rep) {
      const [x, y] = toScreen(rep[0], rep[1]);
      ctx.strokeStyle = color;
      ctx.lineWidth = current ? 2 : 1.5;
      ctx.setLineDash([4, 3]);
      ctx.beginPath();
      ctx.arc(x, y, 11, 0, 2 * Math.PI);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.beginPath();
      for (const [dx, dy] of [[1, 0], [-1, 0], [0, 1], [0, -1]]) {
        ctx.moveTo(x + 4 * dx, y + 4 * dy);
        ctx.lineTo(x + 15 * dx, y + 15 * dy);
      }
      ctx.stroke();
      st.drawn.push({keypoint: k, kind: 'reprojection', u: rep[0], v: rep[1]});
      if (click) {
        const [cx, cy] = toScreen(click[0], click[1]);
        ctx.strokeStyle = flagged ? '#ff3b3b' : color;
        ctx.beginPath();
        ctx.moveTo(cx, cy);
        ctx.lineTo(x, y);
        ctx.stroke();
      }
    }
    if (click) {
      const [x, y] = toScreen(click[0], click[1]);
      ctx.fillStyle = color;
      ctx.strokeStyle = '#000';
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      ctx.arc(x, y, current ? 5 : 4, 0, 2 * Math.PI);
      ctx.fill();
      ctx.stroke();
      ctx.font = 'bold 13px system-ui, sans-serif';
      ctx.fillText(String(k), x + 8, y - 8);
      if (flagged) {
        ctx.strokeStyle = '#ff3b3b';
        ctx.lineWidth = 2.5;
        ctx.beginPath();
        ctx.arc(x, y, 18, 0, 2 * Math.PI);
        ctx.stroke();
        ctx.fillStyle = '#ff3b3b';
        ctx.fillText(`! ${res.residual_px.toFixed(1)} px off`, x + 22, y + 5);
      }
      st.drawn.push({keypoint: k, kind: 'click', u: click[0], v: click[1], flagged});
    }
  }
  const name = st.session.names[st.kp];
  const open = st.points[st.view].some((p, k) => !p && !st.skipped[st.view][k]);
  $('hint').textContent = `view ${st.view + 1}/${st.views.length} (frame ${v.frame}) · ` +
    (open ? `click keypoint ${st.kp}: ${name}` : 'all keypoints done here: n for the next view');
}

function render() {
  draw();
  renderKeypoints();
  renderVerdict();
  renderStrip();
}

function renderKeypoints() {
  const list = $('keypoints');
  list.replaceChildren();
  for (let k = 0; k < K(); ++k) {
    const li = document.createElement('li'), t = st.tri && st.tri.keypoints[k];
    li.className = k === st.kp ? 'current' : '';
    const clicked = st.points.filter(p => p[k]).length;
    let detail = `${clicked} of ${st.views.length} views clicked`, cls = '';
    if (t && t.ok) {
      detail += ` · RMSE ${t.rmse_px.toFixed(2)} px · ±${t.sigma_max_mm.toFixed(2)} mm`;
      if (t.rmse_px > st.tri.threshold_px) cls = 'bad';
      for (const r of t.residuals.filter(r => r.flagged))
        detail += ` · ${r.view.slice(0, -2)}: ${r.residual_px.toFixed(1)} px off`;
    } else if (t) {
      detail += ' · needs 2 views';
    }
    li.innerHTML = `<span class="swatch" style="background:${COLORS[k % COLORS.length]}"></span>` +
      `${k}. <span></span><div class="detail ${cls}"></div>`;
    li.children[1].textContent = st.session.names[k];
    li.children[2].textContent = detail;
    li.addEventListener('click', () => selectKeypoint(k));
    list.appendChild(li);
  }
}

function renderVerdict() {
  const el = $('verdict'), t = st.tri;
  if (!t) { el.textContent = ''; return; }
  const flagged = t.flagged.length ? ` ${t.flagged.length} click(s) more than ${t.flag_px} px off their reprojection.` : '';
  el.className = t.accepted && !t.flagged.length ? 'good' : 'bad';
  el.textContent = t.accepted
    ? `label triangulate would accept: every keypoint within ${t.threshold_px} px RMSE.${flagged}`
    : `label triangulate would reject: ${t.rejection}.${flagged}`;
}

function renderStrip() {
  st.views.forEach((v, i) => {
    const b = $('strip').children[i], span = b.querySelector('span');
    b.className = i === st.view ? 'current' : '';
    const placed = st.points[i].filter(p => p).length;
    const flagged = st.tri && st.tri.flagged.some(f => f.view === v.key);
    span.textContent = `${v.frame} ${placed}/${K()}${flagged ? ' !' : ''}`;
    span.className = flagged ? 'flag' : '';
  });
}

function buildStrip() {
  const strip = $('strip');
  strip.replaceChildren();
  st.views.forEach((v, i) => {
    const b = document.createElement('button'), im = document.createElement('img');
    im.src = v.url;
    im.alt = v.frame;
    b.title = `frame ${v.frame} (${v.image})${v.posed ? '' : ': no pose, its clicks are not used'}`;
    b.append(im, document.createElement('span'));
    b.addEventListener('click', () => selectView(i));
    strip.appendChild(b);
  });
}

// ---- start ----
async function load() {
  const s = await api('/api/session');
  st.session = s;
  st.views = s.views;
  st.revision = s.revision;
  st.points = s.views.map(() => Array(s.keypoints).fill(null));
  st.skipped = s.views.map(() => Array(s.keypoints).fill(false));
  for (const c of s.clicks.views) {
    const i = s.views.findIndex(v => v.frame === c.frame && v.image === (c.image || 'left'));
    if (i >= 0) st.points[i] = c.points.map(p => (p ? [p[0], p[1]] : null));
  }
  document.title = `KeyPose labeling: ${s.scan}`;
  $('scan').textContent = `${s.scan} → ${s.clicks_path}`;
  st.images = s.views.map(v => { const im = new Image(); im.src = v.url; return im; });
  await Promise.all(st.images.map(im => im.decode().catch(() => {
    throw new Error(`cannot load image ${im.src}`);
  })));
  buildStrip();
  st.kp = 0;
  selectView(0);
  resize();
  await triangulate();
  setStatus(s.revision === 'none' ? 'nothing saved yet' : 'saved clicks loaded', '');
  window.kp.ready = true;
}

// What the browser tests read: the page's state and where an image pixel is on the screen.
window.kp = {
  ready: false,
  busy: () => st.triDone !== st.triSeq || st.saving,
  state: () => ({
    view: st.view, viewKey: st.views[st.view] && st.views[st.view].key, keypoint: st.kp, zoom: st.zoom,
    views: st.views.map(v => v.key), points: st.points, tri: st.tri, drawn: st.drawn, revision: st.revision,
    dirty: st.dirty, finished: st.finished, status: $('status').textContent, verdict: $('verdict').textContent,
  }),
  imageToClient: (u, v) => {
    const r = canvas.getBoundingClientRect(), [x, y] = toScreen(u, v);
    return {x: r.left + x, y: r.top + y};
  },
};

load().catch(e => setStatus('cannot load the labeling session: ' + e.message, 'error'));
