// The intention-inference study page: plays back a drive under the trial's interface combination, takes the
// participant's take-over and goal, and posts them (served by lad.apps.web.study).
//
// Phases: "idle" → "ready" (trial loaded) → "playing" (frames arrive over a WebSocket, paced by the server) →
// "stopping" (take-over sent) → "picking" (the server said when) → "answered" → next trial, and "done" after the
// last one. The page never holds a frame past the take-over. window.study exposes the state for scripted tests.

import { createFirstPersonView } from "./view3d.js";

const token = new URLSearchParams(location.search).get("token") || "";
const $ = (id) => document.getElementById(id);
const mapCanvas = $("map");
const stickCanvas = $("stick");
const state = { phase: "idle", participant: null, trialIndex: 0, trial: null, frames: [], frame: 0, time: 0,
  takeover: null, map: null, view3dQuads: 0 };
window.study = state;
let view3d = null;

function status(text) { $("status").textContent = text; }

async function api(path, options = {}) {
  const headers = { "Content-Type": "application/json", "X-Lad-Token": token, ...(options.headers || {}) };
  const response = await fetch(`/study/api${path}`, { ...options, headers });
  if (!response.ok) {
    let detail = response.statusText;
    try { detail = (await response.json()).detail || detail; } catch (e) { /* not JSON */ }
    throw new Error(`${response.status}: ${detail}`);
  }
  return response.json();
}

// -- the map ------------------------------------------------------------------------------------------------
function transform() {
  const [w, h] = state.map.extent;
  const [ox, oy] = state.map.origin;
  const scale = Math.min(mapCanvas.width / w, mapCanvas.height / h);
  return { scale, toCanvas: (x, y) => [(x - ox) * scale, mapCanvas.height - (y - oy) * scale],
    toMap: (cx, cy) => [cx / scale + ox, (mapCanvas.height - cy) / scale + oy] };
}

function drawMap() {
  const ctx = mapCanvas.getContext("2d");
  ctx.fillStyle = "#fff";
  ctx.fillRect(0, 0, mapCanvas.width, mapCanvas.height);
  if (!state.map) return;
  const { scale, toCanvas } = transform();
  const m = state.map;
  ctx.fillStyle = "#333";
  const size = Math.max(1, m.resolution * scale);
  for (const cell of m.cells) {
    const col = cell % m.width;
    const row = Math.floor(cell / m.width);
    const [cx, cy] = toCanvas(m.origin[0] + col * m.resolution, m.origin[1] + (row + 1) * m.resolution);
    ctx.fillRect(cx, cy, size, size);
  }
  const trial = state.trial;
  if (!trial) return;
  for (const g of trial.goals) drawGoal(ctx, toCanvas, scale, g);
  const frame = state.frames.at(-1);
  if (!frame) return;
  const [x, y, yaw] = frame.pose;
  // What the robot senses now: the scan's endpoints.
  ctx.fillStyle = "rgba(220, 60, 40, 0.55)";
  const sc = trial.scan;
  frame.scan.forEach((r, k) => {
    if (r <= 0 || r > sc.range_max) return;
    const a = yaw + sc.angle_min + k * sc.angle_increment;
    const [cx, cy] = toCanvas(x + r * Math.cos(a), y + r * Math.sin(a));
    ctx.fillRect(cx - 1, cy - 1, 3, 3);
  });
  drawChair(ctx, toCanvas, scale, x, y, yaw, frame.gaze === undefined ? null : frame.gaze);
  // The goals over the chair, see-through, so that the one the chair stands on keeps its number readable.
  ctx.save();
  ctx.globalAlpha = 0.8;
  for (const g of trial.goals) drawGoal(ctx, toCanvas, scale, g);
  ctx.restore();
}

function drawGoal(ctx, toCanvas, scale, g) {
  const [cx, cy] = toCanvas(g.x, g.y);
  const radius = Math.max(9, 0.35 * scale);
  ctx.beginPath();
  ctx.arc(cx, cy, radius, 0, 2 * Math.PI);
  ctx.fillStyle = state.phase === "picking" ? "#ffd24d" : "#f1c232";
  ctx.fill();
  ctx.strokeStyle = "#222";
  ctx.lineWidth = 1.5;
  ctx.stroke();
  ctx.fillStyle = "#111";
  ctx.font = `bold ${Math.round(radius * 1.1)}px system-ui`;
  ctx.textAlign = "center";
  ctx.textBaseline = "middle";
  ctx.fillText(String(g.id), cx, cy + 1);
}

// The wheelchair (a 1.0 x 0.7 m box) and the seated human: body, and a head whose nose turns with the gaze
// when gaze is shown (a plain head without it).
function drawChair(ctx, toCanvas, scale, x, y, yaw, gaze) {
  const [cx, cy] = toCanvas(x, y);
  ctx.save();
  ctx.translate(cx, cy);
  ctx.rotate(-yaw);
  ctx.fillStyle = "#3d6fb6";
  ctx.strokeStyle = "#1d3760";
  ctx.lineWidth = 1.5;
  ctx.fillRect(-0.55 * scale, -0.35 * scale, 1.0 * scale, 0.7 * scale);
  ctx.strokeRect(-0.55 * scale, -0.35 * scale, 1.0 * scale, 0.7 * scale);
  ctx.beginPath(); // heading arrow
  ctx.moveTo(0.45 * scale, 0);
  ctx.lineTo(0.25 * scale, -0.15 * scale);
  ctx.lineTo(0.25 * scale, 0.15 * scale);
  ctx.closePath();
  ctx.fillStyle = "#fff";
  ctx.fill();
  ctx.beginPath(); // shoulders
  ctx.ellipse(-0.1 * scale, 0, 0.14 * scale, 0.24 * scale, 0, 0, 2 * Math.PI);
  ctx.fillStyle = "#e0b48f";
  ctx.fill();
  ctx.stroke();
  ctx.translate(-0.1 * scale, 0);
  if (gaze !== null) {
    ctx.rotate(-gaze);
    ctx.beginPath(); // view cone
    ctx.moveTo(0, 0);
    ctx.arc(0, 0, 1.6 * scale, -0.25, 0.25);
    ctx.closePath();
    ctx.fillStyle = "rgba(255, 170, 0, 0.25)";
    ctx.fill();
  }
  ctx.beginPath(); // head
  ctx.arc(0, 0, 0.11 * scale, 0, 2 * Math.PI);
  ctx.fillStyle = "#c68c5f";
  ctx.fill();
  ctx.stroke();
  if (gaze !== null) {
    ctx.beginPath(); // nose
    ctx.moveTo(0.16 * scale, 0);
    ctx.lineTo(0.08 * scale, -0.05 * scale);
    ctx.lineTo(0.08 * scale, 0.05 * scale);
    ctx.closePath();
    ctx.fillStyle = "#7a4b2a";
    ctx.fill();
  }
  ctx.restore();
}

// The haptic pairing's ghost: the driver's stick on the assistant's stick (forward up, left to the left).
function drawStick() {
  const ctx = stickCanvas.getContext("2d");
  const w = stickCanvas.width;
  const c = w / 2;
  ctx.clearRect(0, 0, w, w);
  ctx.strokeStyle = "#bbb";
  ctx.beginPath();
  ctx.moveTo(c, 8); ctx.lineTo(c, w - 8); ctx.moveTo(8, c); ctx.lineTo(w - 8, c);
  ctx.stroke();
  const frames = state.frames;
  const i = frames.length - 1;
  if (i < 0 || frames[i].stick === undefined) return;
  for (let k = Math.max(0, i - 5); k <= i; k++) {
    const [linear, angular] = frames[k].stick;
    ctx.beginPath();
    ctx.arc(c - angular * (c - 14), c - linear * (c - 14), k === i ? 11 : 5, 0, 2 * Math.PI);
    ctx.fillStyle = k === i ? "rgba(61, 111, 182, 0.85)" : "rgba(61, 111, 182, 0.25)";
    ctx.fill();
  }
}

function draw3d() {
  const frame = state.frames.at(-1);
  if (!view3d || $("view3d").hidden || !state.trial || !frame) return;
  const sc = state.trial.scan;
  state.view3dQuads = view3d.update({ ranges: frame.scan, angle_min: sc.angle_min,
    angle_increment: sc.angle_increment, range_max: sc.range_max, pose: frame.pose });
}

function render() { drawMap(); drawStick(); draw3d(); }

// -- playback: the server streams the frames and keeps the take-over time ---------------------------------------
let socket = null;
let drawPending = false;

function scheduleRender() {
  if (drawPending) return;
  drawPending = true;
  requestAnimationFrame(() => { drawPending = false; render(); pollGamepad(); });
}

// A gamepad button takes over when it goes down during the playback (one held since before does not).
let padHeld = true;
function pollGamepad() {
  const pads = navigator.getGamepads ? navigator.getGamepads() : [];
  const pressed = Array.from(pads).some((pad) => pad && pad.buttons.some((b) => b.pressed));
  if (pressed && !padHeld && state.phase === "playing") takeOver();
  padHeld = pressed;
}

function show(ids, visible) { for (const id of ids) $(id).hidden = !visible; }

function takeOver() {
  if (state.phase !== "playing" || !socket) return;
  state.phase = "stopping";
  socket.send(JSON.stringify({ type: "takeover" }));
  show(["takeover"], false);
}

function onMessage(event) {
  const message = JSON.parse(event.data);
  if (message.type === "frame") {
    state.frames.push(message);
    state.frame = message.i;
    state.time = message.t;
    scheduleRender();
  } else if (message.type === "takeover") {
    state.phase = "picking";
    state.takeover = message.time;
    show(["takeover", "play"], false);
    show(["goal-buttons"], true);
    status(`${message.ended ? "The driver arrived" : "Took over"} at ${message.time.toFixed(1)} s. Which goal? `
      + "Click it on the map or below.");
    render();
  }
}

async function pick(goalId) {
  if (state.phase !== "picking") return;
  state.phase = "posting";
  try {
    const reply = await api(`/participants/${state.participant.id}/trials/${state.trialIndex}/answer`, {
      method: "POST", body: JSON.stringify({ goal: goalId }) });
    state.phase = "answered";
    show(["goal-buttons"], false);
    if (reply.next === null) {
      state.phase = "done";
      status("All trials done — thank you! Your answers are recorded.");
    } else {
      state.trialIndex = reply.next;
      status(`Answer recorded (goal ${goalId}).`);
      show(["next"], true);
    }
  } catch (error) {
    state.phase = "picking";
    status(`Could not record the answer: ${error.message}`);
  }
}

const CUE_NAMES = { haptic: "haptic pairing (driver's stick)", gaze: "gaze (driver's head)" };

async function loadTrial() {
  show(["next"], false);
  const trial = await api(`/participants/${state.participant.id}/trials/${state.trialIndex}`);
  Object.assign(state, { trial, frames: [], frame: 0, time: 0, takeover: null, phase: "ready" });
  const cues = trial.cues.map((c) => `<span class="cue">${CUE_NAMES[c]}</span>`).join("");
  $("trial-info").innerHTML = `<b>Trial ${trial.index + 1} of ${trial.of}</b><br>Interfaces: <span class="cue">map</span>${cues}`;
  show(["stick-panel"], trial.cues.includes("haptic"));
  const buttons = $("goal-buttons");
  buttons.innerHTML = "";
  for (const g of trial.goals) {
    const b = document.createElement("button");
    b.textContent = String(g.id);
    b.dataset.goal = String(g.id);
    b.addEventListener("click", () => pick(g.id));
    buttons.appendChild(b);
  }
  show(["play"], true);
  status("Press Play; take over as soon as you know the goal.");
  render();
}

function play() {
  if (state.phase !== "ready") return;
  state.phase = "playing";
  show(["play"], false);
  show(["takeover"], true);
  status("Playing… take over when you know the goal.");
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const speed = Number($("speed").value) || 1;
  const url = `${scheme}://${location.host}/study/api/participants/${state.participant.id}/trials/${state.trialIndex}/play`
    + `?token=${encodeURIComponent(token)}&speed=${speed}`;
  socket = new WebSocket(url);
  socket.onmessage = onMessage;
  socket.onclose = (event) => {
    socket = null;
    if (state.phase === "playing" || state.phase === "stopping") {
      state.phase = "ready";
      state.frames = [];
      show(["takeover"], false);
      show(["play"], true);
      status(`The playback stopped (${event.reason || event.code}); press Play to watch it again.`);
    }
  };
}

// -- wiring -------------------------------------------------------------------------------------------------
const PARTICIPANT_KEY = "lad-study-participant";

// A reloaded page carries on as the same participant (sessionStorage lives as long as the tab).
async function resume() {
  const sid = sessionStorage.getItem(PARTICIPANT_KEY);
  if (!sid) return false;
  let stand;
  try { stand = await api(`/participants/${encodeURIComponent(sid)}`); } catch (error) { sessionStorage.removeItem(PARTICIPANT_KEY); return false; }
  state.participant = stand;
  show(["start"], false);
  if (stand.next === null) { state.phase = "done"; status("All trials done — thank you! Your answers are recorded."); return true; }
  state.trialIndex = stand.next;
  await loadTrial();
  const pending = stand.takeovers[String(stand.next)];
  if (pending !== undefined) onMessage({ data: JSON.stringify({ type: "takeover", time: pending, ended: false }) });
  return true;
}

$("start").addEventListener("click", async () => {
  $("start").disabled = true;
  try {
    state.participant = await api("/participants", { method: "POST", body: "{}" });
    sessionStorage.setItem(PARTICIPANT_KEY, state.participant.id);
    state.trialIndex = 0;
    show(["start"], false);
    await loadTrial();
  } catch (error) {
    $("start").disabled = false;
    status(`Could not start: ${error.message}`);
  }
});
$("play").addEventListener("click", play);
$("takeover").addEventListener("click", takeOver);
$("next").addEventListener("click", loadTrial);
document.addEventListener("keydown", (event) => {
  if (event.code === "Space" && state.phase === "playing") { event.preventDefault(); takeOver(); }
});
mapCanvas.addEventListener("click", (event) => {
  if (state.phase !== "picking") return;
  const rect = mapCanvas.getBoundingClientRect();
  const cx = ((event.clientX - rect.left) / rect.width) * mapCanvas.width;
  const cy = ((event.clientY - rect.top) / rect.height) * mapCanvas.height;
  const [x, y] = transform().toMap(cx, cy);
  let best = null;
  for (const g of state.trial.goals) {
    const d = Math.hypot(g.x - x, g.y - y);
    if (d < 1.0 && (!best || d < best.d)) best = { d, id: g.id };
  }
  if (best) pick(best.id);
});
$("show3d").addEventListener("change", (event) => {
  const canvas = $("view3d");
  canvas.hidden = !event.target.checked;
  if (event.target.checked && !view3d) {
    try { view3d = createFirstPersonView(canvas); } catch (error) { status(error.message); }
  }
  if (view3d) view3d.resize();
  draw3d();
});
window.addEventListener("resize", () => { if (view3d) view3d.resize(); });

(async () => {
  if (!token) {
    status("This page needs its access token: open the study URL the server printed when it started (the " +
           "“study:” line of lad serve, or lad study serve's), which ends in /study?token=…");
    return;
  }
  try {
    state.map = await api("/map");
    drawMap();
    if (await resume()) return;
    $("start").disabled = false;
    status("Ready. Press “Start the study”.");
  } catch (error) {
    status(`Could not load the map: ${error.message}`);
  }
})();
