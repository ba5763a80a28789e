// lad serve: what every page shares — the connection, the map drawing, the sticks and the role menus.
// Plain ES module, no framework; everything ships with the package (no network at run time).

export const token = new URLSearchParams(location.search).get("token") || "";

// -- the connection ------------------------------------------------------------------------------------
// Opens /ws/<role>; calls handlers[message.type](message). Control pages send `input` messages on every
// tick received (and when a button changes), naming the newest tick seen: the server's 300 ms failsafes
// measure the input's age from that tick.
// The server refuses a page (no token, a name it does not answer to, a page of another site) by accepting its
// socket and closing it at once with 4403 and the reason; the page then says what to do, and stops retrying.
export const REFUSED = 4403;

export function connect(role, handlers) {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const query = role === "view" ? "" : `?token=${encodeURIComponent(token)}`;
  const link = { socket: null, lastTick: -1, open: false, send: () => {} };
  const status = document.getElementById("link");
  const refuse = (reason) => {
    if (status) status.textContent = `refused: ${reason || "no access token"}`;
    notice(`<b>This page cannot ${role === "driver" ? "drive" : "assist"} without its access token.</b><br>` +
      `Open the <b>${role}</b> URL that <code>lad serve</code> printed when it started — it ends in ` +
      `<code>/${role}?token=…</code>. To watch without controls, open <a href="/view">/view</a>.` +
      (reason ? `<br><small>The server said: ${escapeHtml(reason)}</small>` : ""));
  };
  if (role !== "view" && !token) { refuse(""); return link; }
  const open = () => {
    const socket = new WebSocket(`${scheme}://${location.host}/ws/${role}${query}`);
    link.socket = socket;
    let opened = false;
    socket.onopen = () => { opened = link.open = true; if (status) status.textContent = "connected"; };
    socket.onclose = (event) => {
      link.open = false;
      if (event.code === REFUSED) {
        if (event.reason.includes("token")) refuse(event.reason);
        else {
          if (status) status.textContent = `refused: ${event.reason}`;
          notice(`<b>The server refused this page.</b><br>${escapeHtml(event.reason)}`);
        }
        return;
      }
      // A handshake that never opened: the server is down or unreachable.
      if (status) status.textContent = opened ? "disconnected — retrying"
        : "unreachable: is lad serve running? Use the URL it printed — retrying";
      setTimeout(open, opened ? 1000 : 3000);
    };
    socket.onmessage = (event) => {
      const message = JSON.parse(event.data);
      if (message.type === "tick") link.lastTick = message.tick;
      const handler = handlers[message.type];
      if (handler) handler(message);
    };
  };
  link.send = (message) => {
    if (link.open && link.socket.readyState === WebSocket.OPEN) link.socket.send(JSON.stringify(message));
  };
  open();
  return link;
}

export function escapeHtml(text) {
  return String(text).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;",
                                                    "'": "&#39;" })[c]);
}

// A large message over the map saying what the person should do (markup from this file only, never the server's).
export function notice(html) {
  const stage = document.querySelector(".stage") || document.body;
  let box = document.getElementById("notice");
  if (!box) {
    box = document.createElement("div");
    box.id = "notice"; box.className = "notice"; box.setAttribute("role", "alert");
    stage.appendChild(box);
  }
  box.innerHTML = html;
  box.hidden = false;
}

// A merged scan arrives as base64 little-endian float32 (720 channels; Infinity and NaN kept).
export function decodeScan(text) {
  const bytes = Uint8Array.from(atob(text), (c) => c.charCodeAt(0));
  return new Float32Array(bytes.buffer);
}

// -- the map view --------------------------------------------------------------------------------------
// A canvas showing the course's extent [x0, y0, width, height] in metres, north up.
export class MapView {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.extent = [0, 0, 10, 10];
    this.picture = null; // {image, origin, resolution, size}
    this.resize();
    window.addEventListener("resize", () => this.resize());
  }
  resize() {
    const rect = this.canvas.getBoundingClientRect();
    const ratio = window.devicePixelRatio || 1;
    this.canvas.width = Math.max(100, Math.round(rect.width * ratio));
    this.canvas.height = Math.max(100, Math.round(rect.height * ratio));
  }
  setExtent(extent) { this.extent = extent; }
  // world [m] -> canvas [px]
  get scale() {
    const [, , w, h] = this.extent;
    return Math.min(this.canvas.width / w, this.canvas.height / h) * 0.96;
  }
  toCanvas(x, y) {
    const [x0, y0, w, h] = this.extent;
    const s = this.scale;
    const ox = (this.canvas.width - w * s) / 2, oy = (this.canvas.height - h * s) / 2;
    return [ox + (x - x0) * s, oy + (y0 + h - y) * s];
  }
  setPicture(message) {
    const image = new Image();
    image.onload = () => { this.picture = { image, origin: message.origin, resolution: message.resolution,
                                            size: message.size }; };
    image.src = `data:image/png;base64,${message.png}`;
  }
  clear() {
    const c = this.ctx;
    c.fillStyle = "#cdcdcd";
    c.fillRect(0, 0, this.canvas.width, this.canvas.height);
    if (this.picture) {
      const p = this.picture;
      const [px, py] = this.toCanvas(p.origin[0], p.origin[1] + p.size[1] * p.resolution);
      const s = this.scale * p.resolution;
      c.imageSmoothingEnabled = false;
      c.drawImage(p.image, px, py, p.size[0] * s, p.size[1] * s);
    }
  }
  // The course's extent as a white floor (the driver sees the world; the assistant's map draws its own).
  floor() {
    const [x0, y0, w, h] = this.extent;
    const [px, py] = this.toCanvas(x0, y0 + h);
    this.ctx.fillStyle = "#fff";
    this.ctx.fillRect(px, py, w * this.scale, h * this.scale);
  }
  // A dashed line from the wheelchair to the goal it drives to.
  leg(pose, goal) {
    const c = this.ctx, [ax, ay] = this.toCanvas(pose[0], pose[1]), [bx, by] = this.toCanvas(goal[0], goal[1]);
    c.strokeStyle = "rgba(30, 140, 60, 0.9)"; c.lineWidth = 2; c.setLineDash([8, 6]);
    c.beginPath(); c.moveTo(ax, ay); c.lineTo(bx, by); c.stroke(); c.setLineDash([]);
  }
  segments(segments, colour = "#222") {
    const c = this.ctx;
    c.strokeStyle = colour;
    c.lineWidth = Math.max(1, this.scale * 0.05);
    c.beginPath();
    for (const [ax, ay, bx, by] of segments) {
      const [p, q] = this.toCanvas(ax, ay), [r, t] = this.toCanvas(bx, by);
      c.moveTo(p, q); c.lineTo(r, t);
    }
    c.stroke();
  }
  scan(pose, ranges, colour = "rgba(220, 40, 40, 0.9)") {
    const c = this.ctx, n = ranges.length, size = Math.max(2, this.scale * 0.04);
    c.fillStyle = colour;
    for (let k = 0; k < n; k++) {
      const r = ranges[k];
      if (!Number.isFinite(r)) continue;
      const a = pose[2] + (2 * Math.PI * k) / n;
      const [px, py] = this.toCanvas(pose[0] + r * Math.cos(a), pose[1] + r * Math.sin(a));
      c.fillRect(px - size / 2, py - size / 2, size, size);
    }
  }
  // The wheelchair's footprint, and on it a seated person whose head turns with the driver's gaze.
  wheelchair(pose, footprint, gaze = null) {
    const c = this.ctx, [x, y, yaw] = pose, cs = Math.cos(yaw), sn = Math.sin(yaw);
    const world = (bx, by) => this.toCanvas(x + cs * bx - sn * by, y + sn * bx + cs * by);
    c.beginPath();
    footprint.forEach(([bx, by], i) => { const [px, py] = world(bx, by); i ? c.lineTo(px, py) : c.moveTo(px, py); });
    c.closePath();
    c.fillStyle = "rgba(40, 90, 200, 0.55)"; c.fill();
    c.strokeStyle = "#1a3c8c"; c.lineWidth = 2; c.stroke();
    const xs = footprint.map((p) => p[0]);
    const seat = (Math.min(...xs) + Math.max(...xs)) / 2; // the person sits mid-chair, facing forward
    const [sx, sy] = world(seat, 0);
    const s = this.scale;
    c.fillStyle = "#e0b48c"; c.strokeStyle = "#6b4a2e";
    c.beginPath(); c.ellipse(sx, sy, 0.22 * s, 0.16 * s, -yaw + Math.PI / 2, 0, 2 * Math.PI); c.fill(); c.stroke();
    if (gaze !== null) {
      const head = yaw + gaze;
      const [hx, hy] = world(seat + 0.02, 0);
      c.fillStyle = "#f2cfa8";
      c.beginPath(); c.arc(hx, hy, 0.1 * s, 0, 2 * Math.PI); c.fill(); c.stroke();
      // nose and a faint line of sight, so the head's turn reads at a glance
      const [nx, ny] = this.toCanvas(x + cs * (seat + 0.02) + 0.14 * Math.cos(head),
                                     y + sn * (seat + 0.02) + 0.14 * Math.sin(head));
      c.fillStyle = "#6b4a2e"; c.beginPath(); c.arc(nx, ny, 0.035 * s, 0, 2 * Math.PI); c.fill();
      const [lx, ly] = this.toCanvas(x + cs * seat + 2.5 * Math.cos(head), y + sn * seat + 2.5 * Math.sin(head));
      c.strokeStyle = "rgba(240, 160, 20, 0.7)"; c.setLineDash([6, 6]); c.lineWidth = 2;
      c.beginPath(); c.moveTo(hx, hy); c.lineTo(lx, ly); c.stroke(); c.setLineDash([]);
    }
  }
  goals(goals, track, current) {
    const c = this.ctx, s = this.scale;
    if (track && track.length > 1) {
      c.strokeStyle = "rgba(30, 140, 60, 0.35)"; c.lineWidth = 3; c.beginPath();
      track.forEach((g, i) => { const p = goals[g]; const [px, py] = this.toCanvas(p[0], p[1]);
        i ? c.lineTo(px, py) : c.moveTo(px, py); });
      c.stroke();
    }
    for (const [id, p] of Object.entries(goals)) {
      const [px, py] = this.toCanvas(p[0], p[1]);
      const on = Number(id) === current;
      c.fillStyle = on ? "#1e8c3c" : "rgba(255,255,255,0.85)";
      c.strokeStyle = "#1e8c3c"; c.lineWidth = on ? 3 : 1.5;
      c.beginPath(); c.arc(px, py, (on ? 0.32 : 0.24) * s, 0, 2 * Math.PI); c.fill(); c.stroke();
    }
  }
  // The goals' numbers, drawn after the wheelchair so that a goal under the chair stays readable: each on a
  // white halo.
  goalLabels(goals, current) {
    const c = this.ctx, s = this.scale;
    c.font = `bold ${Math.max(12, 0.35 * s)}px sans-serif`; c.textAlign = "center"; c.textBaseline = "middle";
    c.lineJoin = "round";
    for (const [id, p] of Object.entries(goals)) {
      const [px, py] = this.toCanvas(p[0], p[1]);
      c.strokeStyle = "rgba(255, 255, 255, 0.95)"; c.lineWidth = 4; c.strokeText(id, px, py);
      c.fillStyle = Number(id) === current ? "#0d5c24" : "#1e8c3c"; c.fillText(id, px, py);
    }
  }
}

// -- the sticks ------------------------------------------------------------------------------------------
// A stick widget: the person's own stick (filled) and a ghost (hollow: the other person's stick — haptic
// pairing). Input from the on-screen stick (drag), the keyboard (arrows / WASD) or a gamepad (left stick).
// Values are [linear, angular] in [-1, 1]: up is forward, left turns left (counter-clockwise).
export class Stick {
  constructor(canvas) {
    this.canvas = canvas;
    this.ctx = canvas.getContext("2d");
    this.value = [0, 0];
    this.ghost = null;
    this.ghostLabel = "";
    this.shown = null; // when set, drawn instead of the own stick (a simulated agent holds this seat)
    this.source = "keyboard";
    this.keys = new Set();
    this.dragging = false;
    this.gamepadIndex = null;
    const setFromPointer = (event) => {
      const rect = canvas.getBoundingClientRect();
      const r = Math.min(rect.width, rect.height) / 2 * 0.72;
      const clamp = (v) => Math.max(-1, Math.min(1, v));
      const dx = clamp((event.clientX - rect.left - rect.width / 2) / r);
      const dy = clamp((event.clientY - rect.top - rect.height / 2) / r);
      this.value = [-dy, -dx]; this.source = "screen";
    };
    canvas.addEventListener("pointerdown", (e) => { this.dragging = true; canvas.setPointerCapture(e.pointerId);
      setFromPointer(e); });
    canvas.addEventListener("pointermove", (e) => { if (this.dragging) setFromPointer(e); });
    const release = () => { this.dragging = false; if (this.source === "screen") this.value = [0, 0]; };
    canvas.addEventListener("pointerup", release);
    canvas.addEventListener("pointercancel", release);
    const keyOf = (e) => ({ ArrowUp: "up", KeyW: "up", ArrowDown: "down", KeyS: "down", ArrowLeft: "left", KeyA: "left",
                            ArrowRight: "right", KeyD: "right" })[e.code];
    window.addEventListener("keydown", (e) => { const k = keyOf(e); if (k && !isTyping(e)) { this.keys.add(k);
      this.source = "keyboard"; e.preventDefault(); } });
    window.addEventListener("keyup", (e) => { const k = keyOf(e); if (k) this.keys.delete(k); });
    window.addEventListener("blur", () => this.keys.clear());
    window.addEventListener("gamepadconnected", (e) => { this.gamepadIndex = e.gamepad.index; });
  }
  gamepad() {
    if (this.gamepadIndex === null || !navigator.getGamepads) return null;
    return navigator.getGamepads()[this.gamepadIndex] || null;
  }
  // The stick now, read from whichever device moved last; also the gamepad's first button. The pages call it
  // when they send their input, not only when they draw: a browser delays animation frames on a busy machine
  // and stops them in a hidden tab, and the stick sent must be the one held now (a key let go stops the chair).
  poll() {
    const pad = this.gamepad();
    let button = false;
    if (pad) {
      const [ax, ay] = [pad.axes[0] || 0, pad.axes[1] || 0];
      const dead = (v) => (Math.abs(v) < 0.08 ? 0 : v);
      if (dead(ax) || dead(ay)) this.source = "gamepad";
      if (this.source === "gamepad") this.value = [-dead(ay), -dead(ax)];
      button = !!(pad.buttons[0] && pad.buttons[0].pressed);
    }
    if (this.source === "keyboard") {
      const k = this.keys;
      this.value = [(k.has("up") ? 1 : 0) - (k.has("down") ? 1 : 0), (k.has("left") ? 1 : 0) - (k.has("right") ? 1 : 0)];
    }
    return { stick: this.value.map((v) => Math.max(-1, Math.min(1, v))), button };
  }
  // Haptic pairing where the gamepad can rumble: stronger the further the ghost is from the own stick.
  rumble(strength) {
    const pad = this.gamepad();
    const actuator = pad && pad.vibrationActuator;
    if (!actuator || !actuator.playEffect || strength < 0.05) return;
    actuator.playEffect("dual-rumble", { duration: 120, strongMagnitude: Math.min(1, strength),
                                         weakMagnitude: Math.min(1, strength * 0.5) }).catch(() => {});
  }
  draw() {
    const c = this.ctx, w = this.canvas.width, h = this.canvas.height, r = Math.min(w, h) / 2 * 0.72;
    const cx = w / 2, cy = h / 2;
    const at = ([lin, ang]) => [cx - ang * r, cy - lin * r];
    c.clearRect(0, 0, w, h);
    c.fillStyle = "#f4f4f4"; c.strokeStyle = "#999"; c.lineWidth = 2;
    c.beginPath(); c.arc(cx, cy, r, 0, 2 * Math.PI); c.fill(); c.stroke();
    c.strokeStyle = "#e4e4e4"; c.strokeRect(cx - r, cy - r, 2 * r, 2 * r); // the joystick square [-1, 1]²
    c.strokeStyle = "#ddd"; c.beginPath(); c.moveTo(cx - r, cy); c.lineTo(cx + r, cy); c.moveTo(cx, cy - r);
    c.lineTo(cx, cy + r); c.stroke();
    if (this.ghost) {
      const [gx, gy] = at(this.ghost);
      c.strokeStyle = "#d9822b"; c.lineWidth = 3; c.setLineDash([5, 4]);
      c.beginPath(); c.arc(gx, gy, r * 0.17, 0, 2 * Math.PI); c.stroke(); c.setLineDash([]);
      c.fillStyle = "#d9822b"; c.font = `${Math.max(10, r * 0.12)}px sans-serif`; c.textAlign = "center";
      c.fillText(this.ghostLabel, gx, gy - r * 0.22);
    }
    const [sx, sy] = at(this.shown || this.value);
    c.fillStyle = this.shown ? "#7f8fb0" : "#2f5fb3";
    c.beginPath(); c.arc(sx, sy, r * 0.15, 0, 2 * Math.PI); c.fill();
  }
}

function isTyping(event) {
  const t = event.target;
  return t && (t.tagName === "INPUT" || t.tagName === "SELECT" || t.tagName === "TEXTAREA");
}

// -- the role menus ----------------------------------------------------------------------------------------
// Fills <select id="role-driver|role-disability|role-assistant|role-help"> from the hello message's choices
// and sends a `roles` message when "apply" is pressed.
export function rolesPanel(link, hello) {
  const fill = (id, names, value) => {
    const select = document.getElementById(id);
    if (!select) return;
    select.innerHTML = "";
    for (const name of names) { const o = document.createElement("option"); o.value = o.textContent = name;
      select.appendChild(o); }
    select.value = value;
  };
  const ch = hello.choices, r = hello.roles;
  fill("role-driver", ch.drivers, r.driver);
  fill("role-disability", ch.disabilities, r.disability);
  fill("role-assistant", ch.assistants, r.assistant);
  fill("role-help", ch.help_policies, r.help_policy);
  const apply = document.getElementById("apply-roles");
  if (apply) apply.onclick = () => link.send({ type: "roles",
    driver: document.getElementById("role-driver").value, disability: document.getElementById("role-disability").value,
    assistant: document.getElementById("role-assistant").value, help_policy: document.getElementById("role-help").value });
  const restart = document.getElementById("new-run");
  if (restart) restart.onclick = () => link.send({ type: "new_run" });
}

export function showRoles(roles) {
  for (const [key, value] of Object.entries(roles)) {
    const select = document.getElementById(`role-${key === "help_policy" ? "help" : key}`);
    if (select && document.activeElement !== select) select.value = value;
  }
  const cast = document.getElementById("cast");
  if (cast) cast.textContent = `driver: ${roles.driver}${roles.driver === "person" ? ` (${roles.disability})` : ""}` +
    ` · assistant: ${roles.assistant}`;
}

export const STEERING = ["driver", "assistant", "blended"];

export function setText(id, text) { const e = document.getElementById(id); if (e) e.textContent = text; }
