// The assistant's page (and, read-only, the view page): only what the robot senses — the map built from
// its scans (or the localisation map), the live scan, the wheelchair with a seated driver whose head turns
// with their gaze — and the driver's stick as a ghost on the assistant's (haptic pairing: also a rumble
// where the gamepad has one). An optional first-person 3-D view comes from /static/view3d.js when present.
// With `lad serve --corrections` a learned model holds the seat and the person supervises it: moving the stick
// (or Take over) drives and is recorded as a correction, letting go hands back to the model; the page shows who
// drives and the burden so far.
import { MapView, Stick, STEERING, connect, decodeScan, rolesPanel, setText, showRoles } from "/static/common.js";

// One page for two roles: /assistant (the remote assistant) and /view (watching only, no controls).
const role = location.pathname.replace(/\/+$/, "").endsWith("/view") ? "view" : "assistant";
document.body.dataset.role = role;
if (role === "view") {
  document.title = "lad — view";
  document.querySelector("header strong").textContent = "lad · view only";
}
const control = role === "assistant";
const view = new MapView(document.getElementById("map"));
const stick = new Stick(document.getElementById("stick"));
const takeoverButton = document.getElementById("takeover");
const state = { hello: null, tick: null, scan: null, takeover: false, padButton: false, previousGhost: null,
                firstPerson: null };
window.lad = { role, lastTick: null, state };
if (!control) {
  for (const e of document.querySelectorAll(".control, #takeover")) e.hidden = true;
  document.querySelector(".hint").textContent = "View only: this page cannot drive.";
}

const link = connect(role, {
  hello(m) { state.hello = m; view.setExtent(m.extent); showRoles(m.roles);
    document.getElementById("supervision").hidden = !m.corrections;
    if (m.corrections) document.querySelector(".hint").textContent = control
      ? `You supervise ${m.corrections.model}. Move your stick to take over: you drive, and it is recorded as a ` +
        "correction. Let go and the model drives again. Take over (T) holds the lead at rest."
      : `A person supervises ${m.corrections.model}. View only: this page cannot drive.`;
    setText("mapmode", m.map_mode === "scan" ? "built from the scans" : "localisation map");
    if (control) rolesPanel(link, m); },
  map(m) { view.setPicture(m); },
  tick(m) {
    state.tick = m; state.scan = decodeScan(m.scan); window.lad.lastTick = m;
    if (control) sendInput();
    showRoles(m.roles);
    if (state.firstPerson && !document.getElementById("view3d").hidden) {
      const h = state.hello;
      state.firstPerson.update({ ranges: state.scan, angle_min: 0, angle_increment: (2 * Math.PI) / state.scan.length,
                                 range_max: h ? h.range_max : 10, pose: m.pose });
    }
  },
  roles(m) { showRoles(m.roles); },
  error(m) { setText("error", m.message); setTimeout(() => setText("error", ""), 4000); },
});

function sendInput() {
  link.send({ type: "input", tick: link.lastTick, stick: stick.poll().stick, takeover: state.takeover });
}
function setTakeover(on) {
  state.takeover = on;
  takeoverButton.setAttribute("aria-pressed", String(on));
  takeoverButton.textContent = on ? (state.hello && state.hello.corrections ? "Holding — hand back" : "Driving — hand back")
    : "Take over";
  sendInput();
}
takeoverButton.onclick = () => setTakeover(!state.takeover);
window.addEventListener("keydown", (e) => {
  if (!control || e.repeat || ["INPUT", "SELECT"].includes(e.target.tagName)) return;
  if (e.code === "KeyT") { setTakeover(!state.takeover); e.preventDefault(); }
});

// The optional 3-D panel: loaded only when asked for, and the page works without it.
document.getElementById("show3d").onchange = async (event) => {
  const canvas = document.getElementById("view3d");
  canvas.hidden = !event.target.checked;
  view.resize(); // the map gives the 3-D view the bottom of the stage (or takes it back)
  if (!event.target.checked || state.firstPerson) { if (state.firstPerson) state.firstPerson.resize(); return; }
  try {
    const module = await import("/static/view3d.js");
    state.firstPerson = module.createFirstPersonView(canvas);
    state.firstPerson.resize();
  } catch (error) {
    canvas.hidden = true; event.target.checked = false;
    setText("error", "no 3-D view in this installation");
  }
};

function frame() {
  const { button } = stick.poll();
  if (control && button && !state.padButton) setTakeover(!state.takeover);
  state.padButton = button;
  const m = state.tick, hello = state.hello;
  view.clear();
  if (m && hello) {
    if (document.getElementById("showscan").checked && state.scan) view.scan(m.pose, state.scan);
    view.wheelchair(m.pose, hello.footprint, m.gaze);
    stick.ghost = m.driver_stick; stick.ghostLabel = "driver";
    // A simulated assistant holds the seat: its stick (the driver's linear, its angular) instead of yours;
    // supervising a model, yours once you lead.
    const supervision = m.supervision || null;
    const yours = m.roles.assistant === "person" || (supervision && supervision.lead === "person");
    stick.shown = yours ? null : [m.driver_stick[0], m.assistant];
    if (control) {
      const previous = state.previousGhost || m.driver_stick;
      const pull = Math.hypot(m.driver_stick[0] - stick.value[0], m.driver_stick[1] - stick.value[1]);
      const shake = Math.hypot(m.driver_stick[0] - previous[0], m.driver_stick[1] - previous[1]);
      stick.rumble(0.5 * pull + 2 * shake);
      state.previousGhost = m.driver_stick;
    }
    if (supervision) {
      const leads = supervision.lead === "person";
      setText("request", leads ? (control ? "you drive: a correction" : "the person drives: a correction")
        : (m.help ? "the model assists" : "the driver drives"));
      setText("leader", leads ? "person (correction)" : "model");
      document.getElementById("leader").dataset.lead = supervision.lead;
      setText("burden", supervision.fraction === null ? "—" : `${(100 * supervision.fraction).toFixed(1)} % of ` +
        `${(supervision.driven_s / 60).toFixed(1)} min driven, ${supervision.per_minute.toFixed(2)} takeovers/min`);
      setText("corrected", `${supervision.corrections} recorded (round ${supervision.round})` +
        (supervision.error ? ` — ${supervision.error}` : ""));
    } else {
      setText("request", m.takeover ? "you have taken over" : (m.help ? "the driver asks for help" : "the driver drives"));
    }
    setText("steering", STEERING[m.steering]);
    setText("command", `${m.command[0].toFixed(2)} m/s, ${m.command[1].toFixed(2)} rad/s`);
    setText("driver", `${m.driver_stick[0].toFixed(2)}, ${m.driver_stick[1].toFixed(2)}`);
    setText("rate", `${m.rate.toFixed(1)} ticks/s`);
    setText("recording", m.recording ? `● recording ${m.recording}` : (m.recording_error ? `■ ${m.recording_error}` : ""));
    const banner = document.getElementById("banner");
    const mine = (m.roles.assistant === "person" || supervision) && control;
    banner.hidden = !(mine && (m.failsafe.assistant_stale || m.failsafe.assistant_latched));
    banner.textContent = m.failsafe.assistant_stale
      ? (supervision ? "your link is late: you cannot take over, the model assists"
        : "your link is late: assistance stopped, the driver keeps control")
      : "let go of your stick once to " + (supervision ? "take over again" : "assist again") +
        " (the failsafe took your say away)";
  }
  stick.draw();
  requestAnimationFrame(frame);
}
requestAnimationFrame(frame);
if (control) setInterval(sendInput, 50);
