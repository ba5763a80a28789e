// The driver's page: the course as the driver sees it, the goal and the track, the help button and the
// model-assistance switch; while the assistant helps, their stick shows as a ghost on the driver's.
import { MapView, Stick, STEERING, connect, rolesPanel, setText, showRoles } from "/static/common.js";

const view = new MapView(document.getElementById("map"));
const stick = new Stick(document.getElementById("stick"));
const helpButton = document.getElementById("help");
const assistance = document.getElementById("assistance");
const state = { hello: null, tick: null, help: false, padButton: false };
window.lad = { role: "driver", lastTick: null, state };

const link = connect("driver", {
  hello(m) { state.hello = m; view.setExtent(m.extent); rolesPanel(link, m); showRoles(m.roles); },
  tick(m) {
    state.tick = m; window.lad.lastTick = m;
    sendInput();
    showRoles(m.roles);
  },
  roles(m) { showRoles(m.roles); },
  error(m) { setText("error", m.message); setTimeout(() => setText("error", ""), 4000); },
});

function sendInput() {
  link.send({ type: "input", tick: link.lastTick, stick: stick.poll().stick, help: state.help, assistance: assistance.checked });
}

function setHelp(on) {
  state.help = on;
  helpButton.setAttribute("aria-pressed", String(on));
  helpButton.textContent = on ? "Helping — release" : "Ask for help";
  sendInput();
}
helpButton.onclick = () => setHelp(!state.help);
assistance.onchange = sendInput;
window.addEventListener("keydown", (e) => {
  if (e.repeat || ["INPUT", "SELECT"].includes(e.target.tagName)) return;
  if (e.code === "KeyH" || e.code === "Space") { setHelp(!state.help); e.preventDefault(); }
  if (e.code === "KeyM") { assistance.checked = !assistance.checked; sendInput(); }
});

function frame() {
  const { button } = stick.poll();
  if (button && !state.padButton) setHelp(!state.help);
  state.padButton = button;
  const m = state.tick, hello = state.hello;
  view.clear();
  if (hello) {
    view.floor();
    view.segments(hello.segments);
    if (m && m.goal && hello.goals[m.goal]) view.leg(m.pose, hello.goals[m.goal]);
    view.goals(hello.goals, hello.track, m ? m.goal : null);
  }
  if (m && hello) {
    view.wheelchair(m.pose, hello.footprint, m.gaze);
    view.goalLabels(hello.goals, m.goal);
    const helping = m.steering !== 0;
    stick.ghost = helping ? m.arbitrated : null;
    stick.ghostLabel = "assistant";
    stick.shown = m.roles.driver === "person" ? null : m.driver_stick; // a simulated driver holds the stick
    setText("goal", m.goal ? `goal ${m.goal}` : "lap over");
    setText("steering", STEERING[m.steering] + (m.takeover ? " (took over)" : ""));
    // With lad serve --corrections: who holds the assistant's seat now, the model or the person correcting it (a
    // supervisor's late link leaves the model assisting: no banner for it).
    const supervised = document.getElementById("supervised");
    supervised.hidden = !m.supervision;
    if (m.supervision) setText("assisting", m.supervision.lead === "person" ? "a person (correcting the model)" : "the model");
    setText("command", `${m.command[0].toFixed(2)} m/s, ${m.command[1].toFixed(2)} rad/s`);
    setText("rate", `${m.rate.toFixed(1)} ticks/s`);
    setText("recording", m.recording ? `● recording ${m.recording}` : (m.recording_error ? `■ ${m.recording_error}` : ""));
    const banner = document.getElementById("banner");
    const stale = m.failsafe.driver_stale, lost = m.failsafe.assistant_stale && !m.supervision, latched = m.failsafe.driver_latched;
    banner.hidden = !(stale || lost || latched);
    banner.textContent = stale ? "your input is late: the wheelchair stops"
      : latched ? "let go of the stick once to drive again (the failsafe stopped the wheelchair)"
        : "the assistant's link is down: you drive alone";
  }
  setText("own", `${stick.value[0].toFixed(2)}, ${stick.value[1].toFixed(2)} (${stick.source})`);
  stick.draw();
  requestAnimationFrame(frame);
}
requestAnimationFrame(frame);
setInterval(sendInput, 50); // keeps the stick fresh between ticks (the server rate-limits and checks its age)
