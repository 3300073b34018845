// The trainer page: draws the state the server pushes and sends reward/punish clicks.
"use strict";

const PLOT_RANGE = [-1, 1]; // rewards live in [-1, 1]
const ARM_LENGTH = 95; // px, the drawn link
const SCALE_TICKS = [-1, -0.5, 0, 0.5, 1]; // rad, a protractor behind the arm
const RECONNECT_MS = 1000;

const $ = (id) => document.getElementById(id);
let socket = null;

function connect() {
  const proto = location.protocol === "https:" ? "wss" : "ws";
  socket = new WebSocket(`${proto}://${location.host}/ws${location.search}`);
  socket.onopen = () => setStatus(true);
  socket.onclose = () => { setStatus(false); setTimeout(connect, RECONNECT_MS); };
  socket.onmessage = (ev) => {
    const msg = JSON.parse(ev.data);
    if (msg.type === "state") show(msg);
    else if (msg.type === "queued") $("answer").textContent = `${msg.action} sent`;
    else if (msg.type === "refused") $("answer").textContent = `refused: ${msg.reason}`;
  };
}

function setStatus(on) {
  $("status").textContent = on ? "connected" : "disconnected";
  $("status").className = on ? "on" : "off";
}

function click(action) {
  if (socket && socket.readyState === WebSocket.OPEN) socket.send(JSON.stringify({ action }));
  const button = $(action);
  button.classList.add("flash");
  setTimeout(() => button.classList.remove("flash"), 150);
}

function show(state) {
  $("task").textContent = `${state.task}${state.world_reward ? "" : " (clicks only)"}`;
  $("step").textContent = state.step === null ? "–" : state.step;
  const parts = state.world === null ? `clicks ${state.human?.toFixed(2)}` :
    `world ${state.world.toFixed(2)} + clicks ${state.human.toFixed(2)}`;
  $("reward-now").textContent = state.reward === null ? "" :
    `at step ${state.reward_step}: ${state.reward.toFixed(2)} (${parts})`;
  const list = $("clicks");
  list.replaceChildren(...state.clicks.slice().reverse().map((c) => {
    const li = document.createElement("li");
    li.className = `c-${c.action}`;
    li.dataset.step = c.step;
    li.dataset.action = c.action;
    li.textContent = `${c.action} at step ${c.step}${c.source === "script" ? " (script)" : ""}`;
    return li;
  }));
  const counts = Object.entries(state.counts).map(([k, v]) => `${k} ${v}`);
  const refused = Object.values(state.rejected).reduce((a, b) => a + b, 0);
  $("counts").textContent = `${counts.join(", ") || "no clicks yet"}; refused ${refused}`;
  $("frame").hidden = !state.frame;
  if (state.frame) $("frame").src = state.frame;
  $("robot").style.display = state.obs.angle || !state.frame ? "" : "none";
  drawRobot(state.obs);
  drawTable(state.obs);
  drawPlot(state.recent);
}

function svg(tag, attrs) {
  const el = document.createElementNS("http://www.w3.org/2000/svg", tag);
  for (const [k, v] of Object.entries(attrs)) el.setAttribute(k, v);
  return el;
}

// A one-joint arm seen from above: the link at obs.angle (rad), on a protractor. Worlds
// without an angle get their observation table only.
function drawRobot(obs) {
  const root = $("robot");
  root.replaceChildren();
  if (!obs.angle) {
    root.append(svg("text", { x: -104, y: -50, "font-size": 10 }));
    root.lastChild.textContent = "no drawing for this world: see the observation below";
    return;
  }
  const tip = (a, r) => [r * Math.sin(a), -r * Math.cos(a)];
  for (const t of SCALE_TICKS) {
    const [x1, y1] = tip(t, ARM_LENGTH + 4);
    const [x2, y2] = tip(t, ARM_LENGTH + 12);
    root.append(svg("line", { x1, y1, x2, y2, stroke: "#999", "stroke-width": 2 }));
  }
  const [x, y] = tip(obs.angle[0], ARM_LENGTH);
  root.append(svg("line", { x1: 0, y1: 0, x2: x, y2: y, stroke: "#346", "stroke-width": 10,
                            "stroke-linecap": "round" }));
  root.append(svg("circle", { cx: 0, cy: 0, r: 9, fill: "#223" }));
  if (obs.target) {
    root.append(svg("text", { x: -104, y: 14, "font-size": 10 }));
    root.lastChild.textContent = `position ${obs.position ?? "?"}, target ${obs.target}`;
  }
}

function drawTable(obs) {
  $("obs").replaceChildren(...Object.entries(obs).map(([name, value]) => {
    const row = document.createElement("tr");
    const text = Array.isArray(value) ? value.map((v) => +v.toFixed(3)).join(", ") : value;
    row.innerHTML = "<td></td><td></td>";
    row.cells[0].textContent = name;
    row.cells[1].textContent = text;
    return row;
  }));
}

function drawPlot(values) {
  const canvas = $("plot");
  const ctx = canvas.getContext("2d");
  const { width: w, height: h } = canvas;
  const yOf = (v) => h - ((v - PLOT_RANGE[0]) / (PLOT_RANGE[1] - PLOT_RANGE[0])) * h;
  ctx.clearRect(0, 0, w, h);
  ctx.strokeStyle = "#ccc";
  ctx.beginPath(); ctx.moveTo(0, yOf(0)); ctx.lineTo(w, yOf(0)); ctx.stroke();
  if (!values.length) return;
  ctx.strokeStyle = "#346";
  ctx.lineWidth = 2;
  ctx.beginPath();
  const dx = w / Math.max(values.length - 1, 1);
  values.forEach((v, i) => (i ? ctx.lineTo(i * dx, yOf(v)) : ctx.moveTo(0, yOf(v))));
  ctx.stroke();
}

document.addEventListener("keydown", (ev) => {
  if (ev.repeat) return; // a held key is not a stream of clicks
  if (ev.key === "r" || ev.key === "ArrowUp") click("reward");
  else if (ev.key === "p" || ev.key === "ArrowDown") click("punish");
});
$("reward").addEventListener("click", () => click("reward"));
$("punish").addEventListener("click", () => click("punish"));
connect();
