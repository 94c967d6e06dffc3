// circumnav live view: draws the frames the server sends over one websocket.
// No build step and no library: plain canvas 2D. Message types (docs/view.md):
//   hello  {mode, scene, paths, coverage_curve, t_end?}   once per (re)start
//   frame  {t, robots, markers, messages, paths, circumnavigated, coverage, ...}
//   player {t, playing, speed}                             replay only
//   end    {}                                              the live run is over
"use strict";

const OBSTACLE = "rgb(96, 104, 120)";
const BOUNDARY = "#111827";
const BITANGENT = "#38bdf8";
const MESSAGE = "#a855f7";
const MESSAGE_MS = 1500; // a message line stays this long (wall ms)

const $ = (id) => document.getElementById(id);
const world = $("world");
const ctx = world.getContext("2d");
const plot = $("plot");
const pctx = plot.getContext("2d");

const view = {
  mode: null,
  scene: null,
  next: null, // vertex -> next vertex along its polygon (boundary walking)
  paths: new Map(), // robot -> {t: [], v: []}
  coverage: [], // [[t, c], ...]
  frame: null,
  tEnd: 0,
  messages: [], // {from: [x, y], to: [[x, y]...], at: ms}
  follow: null,
  hover: null,
  playing: false,
  seeking: false,
  ended: false,
  frames: 0,
  transform: { s: 1, ox: 0, oy: 0 },
};
window.circumnavView = view; // for people poking at the page (and the browser test)

function vertexXY(v) {
  const xy = view.scene.vertices;
  return [xy[2 * v], xy[2 * v + 1]];
}

function teamColour(team, light) {
  const hue = (team * 137.508) % 360;
  return `hsl(${hue.toFixed(1)}, 72%, ${light || 45}%)`;
}

// ------------------------------------------------------------------ messages in

function onHello(msg) {
  view.mode = msg.mode;
  view.scene = msg.scene;
  view.tEnd = msg.t_end || 0;
  view.paths = new Map();
  view.coverage = msg.coverage_curve || [];
  const next = new Int32Array(msg.scene.vertices.length / 2).fill(-1);
  for (const [, ids] of msg.scene.polygons) {
    for (let i = 0; i < ids.length; i++) next[ids[i]] = ids[(i + 1) % ids.length];
  }
  view.next = next;
  addPaths(msg.paths);
  $("title").textContent = msg.title || msg.scene.title || "circumnav";
  $("mode").textContent = msg.mode === "replay" ? "replay" : "live";
  $("status").textContent = msg.mode === "replay" ? "replaying the recording" : "watching the run";
  const replay = msg.mode === "replay";
  for (const id of ["play", "seek", "speed-label"]) $(id).hidden = !replay;
  const follow = $("follow");
  follow.length = 1;
  for (let r = 0; r < msg.scene.robots; r++) follow.add(new Option(`robot ${r}`, String(r)));
  resize();
}

function addPaths(paths) {
  for (const [rid, first, flat] of paths) {
    let p = view.paths.get(rid);
    if (!p) view.paths.set(rid, (p = { t: [], v: [] }));
    p.t.length = first;
    p.v.length = first;
    for (let i = 0; i < flat.length; i += 2) {
      p.t.push(flat[i]);
      p.v.push(flat[i + 1]);
    }
  }
}

function onFrame(f) {
  if (!view.scene) return;
  view.frame = f;
  view.frames++;
  if (f.paths && f.paths.length) addPaths(f.paths);
  if (f.coverage_curve) view.coverage.push(...f.coverage_curve);
  const now = performance.now();
  const robots = f.robots;
  for (const [, sender, vertex, audience] of f.messages || []) {
    const from = robots[sender] ? [robots[sender][0], robots[sender][1]] : vertexXY(vertex);
    const to = audience.filter((r) => robots[r]).map((r) => [robots[r][0], robots[r][1]]);
    view.messages.push({ from, to, at: now });
  }
  if (view.messages.length > 600) view.messages.splice(0, view.messages.length - 600);
  updateText(f);
  if (view.mode === "replay" && !view.seeking) $("seek").value = String(sliderOf(f.t));
  draw();
}

function updateText(f) {
  $("time").textContent = `t = ${f.t.toFixed(1)}`;
  const counts = new Array(view.scene.states.length).fill(0);
  for (const r of f.robots) counts[r[2]]++;
  const S = (name) => counts[view.scene.states.indexOf(name)];
  const moving = S("boundary") + S("bitangent");
  $("robots").textContent =
    `robots ${f.robots.length} · moving ${moving} · waiting ${S("waiting")} · ` +
    `finished ${S("finished")}` + (S("crashed") ? ` · crashed ${S("crashed")}` : "");
  $("robots").dataset.finished = String(S("finished"));
  $("obstacles").textContent =
    `obstacles circumnavigated ${f.circumnavigated.length}/${view.scene.obstacles}`;
  $("coverage").textContent = `coverage ${(100 * f.coverage).toFixed(1)}%`;
  $("frames").textContent = `${view.frames} frames`;
}

// ------------------------------------------------------------------ drawing

function resize() {
  const dpr = window.devicePixelRatio || 1;
  const rect = world.getBoundingClientRect();
  world.width = Math.max(1, Math.round(rect.width * dpr));
  world.height = Math.max(1, Math.round(rect.height * dpr));
  draw();
}
window.addEventListener("resize", resize);

function fit() {
  const dpr = window.devicePixelRatio || 1;
  const [x0, y0, x1, y1] = view.scene.bounds;
  const w = world.width / dpr, h = world.height / dpr;
  const pad = 24;
  let s = Math.min((w - 2 * pad) / Math.max(x1 - x0, 1e-9), (h - 2 * pad) / Math.max(y1 - y0, 1e-9));
  let cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  const f = view.follow !== null && view.frame && view.frame.robots[view.follow];
  if (f) {
    s *= 3;
    cx = f[0];
    cy = f[1];
  }
  view.transform = { s, ox: w / 2 - cx * s, oy: h / 2 + cy * s };
}

// World coordinates to CSS pixels of the canvas (y up in the world, down on the screen).
function toScreen(x, y) {
  const t = view.transform;
  return [t.ox + x * t.s, t.oy - y * t.s];
}
view.toScreen = toScreen;

function draw() {
  if (!view.scene) return;
  const dpr = window.devicePixelRatio || 1;
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = "#fff";
  ctx.fillRect(0, 0, world.width, world.height);
  fit();
  drawPolygons();
  const f = view.frame;
  const t = f ? f.t : 0;
  drawPaths(t, f);
  if (f) {
    drawMarkers(f);
    drawMessages();
    drawRobots(f);
  }
  drawPlot(t);
}

function polygonPath(ids) {
  ctx.beginPath();
  ids.forEach((v, i) => {
    const [x, y] = toScreen(...vertexXY(v));
    if (i === 0) ctx.moveTo(x, y);
    else ctx.lineTo(x, y);
  });
  ctx.closePath();
}

function drawPolygons() {
  for (const [obstacle, ids] of view.scene.polygons) {
    polygonPath(ids);
    if (obstacle < 0) {
      ctx.strokeStyle = BOUNDARY;
      ctx.lineWidth = 1.5;
      ctx.stroke();
    } else {
      ctx.fillStyle = OBSTACLE;
      ctx.fill();
    }
  }
  const [sx, sy] = toScreen(...vertexXY(view.scene.start));
  ctx.strokeStyle = "#dc2626";
  ctx.lineWidth = 1.5;
  ctx.strokeRect(sx - 6, sy - 6, 12, 12);
}

// How many entries of a path are at or before t (binary search on arrival times).
function upTo(times, t) {
  let lo = 0, hi = times.length;
  while (lo < hi) {
    const mid = (lo + hi) >> 1;
    if (times[mid] <= t) lo = mid + 1;
    else hi = mid;
  }
  return lo;
}

function drawPaths(t, f) {
  const bitangents = new Set();
  const next = view.next;
  const n = Math.max(1, view.scene.robots);
  const lines = [];
  for (const [rid, p] of view.paths) {
    const k = upTo(p.t, t);
    if (k === 0) continue;
    for (let i = 1; i < k; i++) {
      const u = p.v[i - 1], v = p.v[i];
      if (u !== v && next[u] !== v) bitangents.add(u < v ? `${u},${v}` : `${v},${u}`);
    }
    lines.push([rid, p, k]);
  }
  ctx.strokeStyle = BITANGENT;
  ctx.lineWidth = 2.5;
  ctx.beginPath();
  for (const key of bitangents) {
    const [u, v] = key.split(",").map(Number);
    ctx.moveTo(...toScreen(...vertexXY(u)));
    ctx.lineTo(...toScreen(...vertexXY(v)));
  }
  ctx.stroke();
  view.bitangentsShown = bitangents.size;
  // Trajectories over the bitangents, each robot's shifted by a pixel or two, as final.png
  // does, so that a team walking one edge together still shows every colour.
  ctx.lineWidth = 1.4;
  ctx.globalAlpha = 0.85;
  for (const [rid, p, k] of lines) {
    const off = (rid / n - 0.5) * Math.min(6, n);
    ctx.strokeStyle = teamColour(rid, 40); // one colour per robot
    ctx.beginPath();
    for (let i = 0; i < k; i++) {
      const [x, y] = toScreen(...vertexXY(p.v[i]));
      if (i === 0) ctx.moveTo(x + off, y + off);
      else ctx.lineTo(x + off, y + off);
    }
    if (f && f.robots[rid]) {
      const [x, y] = toScreen(f.robots[rid][0], f.robots[rid][1]);
      ctx.lineTo(x + off, y + off);
    }
    ctx.stroke();
  }
  ctx.globalAlpha = 1;
}

function drawMarkers(f) {
  const seen = new Map();
  for (const [v, kind, owner] of f.markers) {
    const k = seen.get(v) || 0;
    seen.set(v, k + 1);
    const [x, y] = toScreen(...vertexXY(v));
    const dx = 5 + 4 * k; // several markers at one vertex fan out
    if (kind === 0) {
      star(x + dx, y - dx, 6, "#eab308");
    } else {
      ctx.fillStyle = "#16a34a";
      ctx.fillRect(x + dx - 3, y - dx - 3, 6, 6);
    }
  }
}

function star(x, y, r, colour) {
  ctx.beginPath();
  for (let i = 0; i < 10; i++) {
    const a = -Math.PI / 2 + (i * Math.PI) / 5;
    const rr = i % 2 ? r * 0.45 : r;
    ctx.lineTo(x + rr * Math.cos(a), y + rr * Math.sin(a));
  }
  ctx.closePath();
  ctx.fillStyle = colour;
  ctx.fill();
  ctx.strokeStyle = "#111827";
  ctx.lineWidth = 0.6;
  ctx.stroke();
}

function drawMessages() {
  const now = performance.now();
  view.messages = view.messages.filter((m) => now - m.at < MESSAGE_MS);
  for (const m of view.messages) {
    const age = (now - m.at) / MESSAGE_MS;
    ctx.globalAlpha = 1 - age;
    ctx.strokeStyle = MESSAGE;
    ctx.lineWidth = 1.5;
    const [fx, fy] = toScreen(...m.from);
    for (const to of m.to) {
      const [tx, ty] = toScreen(...to);
      ctx.beginPath();
      ctx.moveTo(fx, fy);
      ctx.lineTo(tx, ty);
      ctx.stroke();
    }
    // Point robots speak at a rendezvous, where sender and audience stand together: a ring
    // spreading from the vertex shows the message where a line would have no length.
    ctx.beginPath();
    ctx.arc(fx, fy, 6 + 14 * age, 0, 2 * Math.PI);
    ctx.stroke();
  }
  ctx.globalAlpha = 1;
  if (view.messages.length) scheduleDraw();
}

let drawScheduled = false;
function scheduleDraw() {
  if (drawScheduled) return;
  drawScheduled = true;
  requestAnimationFrame(() => {
    drawScheduled = false;
    draw();
  });
}

function robotRadius() {
  const r = view.scene.radius;
  return r ? Math.max(2, r * view.transform.s) : 4.5;
}

function drawRobots(f) {
  const S = view.scene.states;
  const R = robotRadius();
  const together = new Map(); // screen spot -> robots drawn there (a team moves as one)
  f.robots.forEach((r, rid) => {
    const [x, y] = toScreen(r[0], r[1]);
    const state = S[r[2]];
    const colour = teamColour(r[3]);
    if (state === "crashed") {
      ctx.strokeStyle = "#dc2626";
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.moveTo(x - R, y - R);
      ctx.lineTo(x + R, y + R);
      ctx.moveTo(x + R, y - R);
      ctx.lineTo(x - R, y + R);
      ctx.stroke();
      return;
    }
    ctx.beginPath();
    ctx.arc(x, y, R, 0, 2 * Math.PI);
    if (state === "waiting") {
      ctx.fillStyle = "#fff";
      ctx.fill();
      ctx.strokeStyle = colour;
      ctx.lineWidth = 2;
    } else if (state === "finished") {
      ctx.fillStyle = "#d1d5db";
      ctx.fill();
      ctx.strokeStyle = colour;
      ctx.lineWidth = 1.2;
    } else {
      ctx.fillStyle = colour;
      ctx.fill();
      ctx.strokeStyle = "#111827";
      ctx.lineWidth = 0.8;
    }
    ctx.stroke();
    const key = `${Math.round(x)},${Math.round(y)}`;
    together.set(key, (together.get(key) || 0) + 1);
    if (rid === view.hover || rid === view.follow) {
      ctx.beginPath();
      ctx.arc(x, y, R + 4, 0, 2 * Math.PI);
      ctx.strokeStyle = "#f97316";
      ctx.lineWidth = 2;
      ctx.stroke();
    }
  });
  ctx.font = "bold 11px system-ui, sans-serif";
  ctx.fillStyle = "#111827";
  for (const [key, count] of together) {
    if (count < 2) continue;
    const [x, y] = key.split(",").map(Number);
    ctx.fillText(`×${count}`, x + R + 2, y - R - 1);
  }
}

function drawPlot(t) {
  const W = plot.width, H = plot.height, L = 30, B = 18;
  pctx.fillStyle = "#fff";
  pctx.fillRect(0, 0, W, H);
  const curve = view.coverage;
  const tMax = Math.max(view.tEnd, curve.length ? curve[curve.length - 1][0] : 0, 1e-9);
  pctx.strokeStyle = "#d1d5db";
  pctx.strokeRect(L, 4, W - L - 4, H - B - 4);
  pctx.fillStyle = "#6b7280";
  pctx.font = "10px system-ui, sans-serif";
  pctx.fillText("100%", 2, 12);
  pctx.fillText("0", 18, H - B);
  pctx.fillText(`t ${tMax.toFixed(0)}`, W - 40, H - 4);
  const X = (tt) => L + ((W - L - 4) * tt) / tMax;
  const Y = (c) => 4 + (H - B - 4) * (1 - c);
  pctx.strokeStyle = "#2563eb";
  pctx.lineWidth = 1.5;
  pctx.beginPath();
  let first = true;
  for (const [tt, c] of curve) {
    if (tt > t) break;
    if (first) pctx.moveTo(X(tt), Y(c));
    else pctx.lineTo(X(tt), Y(c));
    first = false;
  }
  pctx.stroke();
  pctx.strokeStyle = "#f97316";
  pctx.beginPath();
  pctx.moveTo(X(t), 4);
  pctx.lineTo(X(t), H - B);
  pctx.stroke();
}

// ------------------------------------------------------------------ hover, controls

const tooltip = $("tooltip");
world.addEventListener("mousemove", (ev) => {
  const f = view.frame;
  if (!f) return;
  const rect = world.getBoundingClientRect();
  const mx = ev.clientX - rect.left, my = ev.clientY - rect.top;
  let best = null, bestD = Math.max(8, robotRadius() + 2);
  f.robots.forEach((r, rid) => {
    const [x, y] = toScreen(r[0], r[1]);
    const d = Math.hypot(x - mx, y - my);
    if (d < bestD) {
      best = rid;
      bestD = d;
    }
  });
  if (best !== view.hover) {
    view.hover = best;
    draw();
  }
  if (best === null) {
    tooltip.hidden = true;
    return;
  }
  const r = f.robots[best];
  tooltip.textContent =
    `robot ${best}\nstate   ${view.scene.states[r[2]]}\nteam    ${r[3]}\n` +
    `vertex  ${r[4]}\ndistance ${r[5].toFixed(1)}\nat      (${r[0].toFixed(2)}, ${r[1].toFixed(2)})`;
  tooltip.hidden = false;
  tooltip.style.left = `${mx + 14}px`;
  tooltip.style.top = `${my + 14}px`;
});
world.addEventListener("mouseleave", () => {
  tooltip.hidden = true;
  view.hover = null;
  draw();
});

let socket = null;
function send(obj) {
  if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify(obj));
}
const sliderOf = (t) => (view.tEnd > 0 ? Math.round((1000 * t) / view.tEnd) : 0);

$("play").addEventListener("click", () => send({ cmd: view.playing ? "pause" : "play" }));
$("speed").addEventListener("change", (ev) => send({ cmd: "speed", value: Number(ev.target.value) }));
const seek = $("seek");
seek.addEventListener("input", () => {
  view.seeking = true;
  send({ cmd: "seek", t: (Number(seek.value) / 1000) * view.tEnd });
});
seek.addEventListener("change", () => {
  view.seeking = false;
});
$("follow").addEventListener("change", (ev) => {
  view.follow = ev.target.value === "" ? null : Number(ev.target.value);
  draw();
});

function onPlayer(p) {
  view.playing = p.playing;
  $("play").textContent = p.playing ? "pause" : "play";
  $("speed").value = String(p.speed);
}

function connect() {
  socket = new WebSocket(`ws://${location.host}/ws`);
  socket.onmessage = (ev) => {
    const msg = JSON.parse(ev.data);
    if (msg.type === "hello") onHello(msg);
    else if (msg.type === "frame") onFrame(msg);
    else if (msg.type === "player") onPlayer(msg);
    else if (msg.type === "end") {
      view.ended = true;
      $("status").textContent = "the run is over (replay it with circumnav view RUN_DIR)";
    }
  };
  socket.onclose = () => {
    if (!view.ended) $("status").textContent = view.mode === "live" ? "the run is over" : "disconnected";
  };
}
connect();
