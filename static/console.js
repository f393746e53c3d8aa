// offroad-nav operator console: plain JS, no build step.
// Streams costmap frames over /ws/costmap, draws robot / paths / band / goal, sends goals on click and
// tunes the stack through the REST API (commanding calls carry the bearer token).
"use strict";

const SLIDERS = [
  ["ground.csf.rigidness", "CSF rigidity"],
  ["ground.csf.cloth_resolution", "cloth resolution (m)"],
  ["perception.mono.smoothing_alpha", "mono smoothing α"],
  ["mapping.costmap.thresholds", "obstacle threshold (m)"],
  ["mapping.costmap.inflation_radius", "inflation radius (m)"],
];

const $ = (id) => document.getElementById(id);
const canvas = $("costmap");
const ctx = canvas.getContext("2d");
const state = { frame: null, image: null, layer: "local", framesDrawn: 0, params: {}, mode: null, ws: null };
window.consoleState = state; // for tests and debugging

// ---- token -----------------------------------------------------------------------------------------
const fromHash = new URLSearchParams(location.hash.slice(1)).get("token");
if (fromHash) { localStorage.setItem("offroadNavToken", fromHash); history.replaceState(null, "", location.pathname); }
$("token").value = localStorage.getItem("offroadNavToken") || "";
$("token").addEventListener("change", (e) => {
  localStorage.setItem("offroadNavToken", e.target.value.trim());
  openSession();
  if (state.ws) state.ws.close(); // reconnects with the new token
});

// The 3D view (/viewer/) and a page load cannot carry the bearer header: trade the token for the session
// cookie, which lets the 3D view command the robot.
async function openSession() {
  if (!$("token").value.trim()) return;
  try { await api("POST", "/session"); } catch (e) { message("session: " + e.message); }
}

function message(text, ok) {
  const el = $("message");
  el.textContent = text || "";
  el.className = ok ? "message ok" : "message";
}

async function api(method, path, body) {
  const headers = { "Content-Type": "application/json" };
  const token = $("token").value.trim();
  if (token) headers.Authorization = "Bearer " + token;
  const res = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const data = res.headers.get("content-type")?.includes("json") ? await res.json() : null;
  if (!res.ok) throw new Error((data && data.detail) || res.status + " " + res.statusText);
  return data;
}

// ---- drawing ---------------------------------------------------------------------------------------
function toCanvas(x, y) {
  const f = state.frame;
  const sx = canvas.width / f.width, sy = canvas.height / f.height;
  return [((x - f.origin[0]) / f.resolution) * sx, (f.height - (y - f.origin[1]) / f.resolution) * sy];
}

function toWorld(px, py) {
  const f = state.frame;
  const sx = canvas.width / f.width, sy = canvas.height / f.height;
  return [f.origin[0] + (px / sx) * f.resolution, f.origin[1] + (f.height - py / sy) * f.resolution];
}

function polyline(points, colour, width, alpha) {
  if (!points || points.length < 2) return;
  ctx.save();
  ctx.globalAlpha = alpha ?? 1;
  ctx.strokeStyle = colour;
  ctx.lineWidth = width;
  ctx.beginPath();
  points.forEach(([x, y], i) => { const [u, v] = toCanvas(x, y); i ? ctx.lineTo(u, v) : ctx.moveTo(u, v); });
  ctx.stroke();
  ctx.restore();
}

function drawRobot(r) {
  const f = state.frame, scale = canvas.width / f.width / f.resolution; // px per metre
  const [u, v] = toCanvas(r.x, r.y);
  ctx.save();
  ctx.translate(u, v);
  ctx.rotate(-r.yaw);
  ctx.fillStyle = "rgba(29,78,216,0.55)";
  ctx.strokeStyle = "#1d4ed8";
  ctx.lineWidth = 2;
  ctx.fillRect(-0.95 * scale, -0.6 * scale, 1.9 * scale, 1.2 * scale); // footprint 1.9 x 1.2 m
  ctx.strokeRect(-0.95 * scale, -0.6 * scale, 1.9 * scale, 1.2 * scale);
  ctx.beginPath(); ctx.moveTo(0.95 * scale, 0); ctx.lineTo(1.6 * scale, 0); ctx.stroke();
  ctx.restore();
}

function draw() {
  const f = state.frame;
  if (!f || !state.image) return;
  const h = Math.round((canvas.width * f.height) / f.width);
  if (canvas.height !== h) { canvas.height = h; canvas.style.aspectRatio = `${f.width} / ${f.height}`; }
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(state.image, 0, 0, canvas.width, canvas.height);
  (f.candidates || []).forEach((c) => polyline(c, "#f5b5e6", 2, 0.8));
  polyline(f.global_path, "#1e64ff", 3);
  polyline(f.band, "#e11dba", 3);
  if (f.goal) {
    const [u, v] = toCanvas(f.goal.x, f.goal.y);
    ctx.fillStyle = f.goal.state === "active" ? "#f5b800" : "#9ca3af";
    ctx.beginPath(); ctx.arc(u, v, 7, 0, 2 * Math.PI); ctx.fill();
  }
  if (f.robot) drawRobot(f.robot);
  state.framesDrawn += 1;
  canvas.dataset.frames = String(state.framesDrawn);
  $("frame-info").textContent = `${f.layer} ${f.width}×${f.height} @ ${f.resolution} m, t=${f.stamp.toFixed(1)} s`;
}

// ---- stream ----------------------------------------------------------------------------------------
function connect() {
  const proto = location.protocol === "https:" ? "wss" : "ws";
  const token = $("token").value.trim();
  const auth = token ? `&token=${encodeURIComponent(token)}` : "";
  const ws = new WebSocket(`${proto}://${location.host}/ws/costmap?layer=${state.layer}&format=png${auth}`);
  state.ws = ws;
  ws.onmessage = (ev) => {
    const f = JSON.parse(ev.data);
    if (f.type !== "costmap") return;
    const img = new Image();
    img.onload = () => { state.frame = f; state.image = img; draw(); };
    img.src = "data:image/png;base64," + f.png;
  };
  ws.onclose = () => { state.ws = null; setTimeout(connect, 1000); };
}

document.querySelectorAll('input[name="layer"]').forEach((el) =>
  el.addEventListener("change", () => {
    state.layer = el.value;
    if (state.ws && state.ws.readyState === 1) state.ws.send(JSON.stringify({ layer: state.layer }));
  }));

canvas.addEventListener("click", async (ev) => {
  if (!state.frame) return;
  const rect = canvas.getBoundingClientRect();
  const px = ((ev.clientX - rect.left) / rect.width) * canvas.width;
  const py = ((ev.clientY - rect.top) / rect.height) * canvas.height;
  const [x, y] = toWorld(px, py);
  try {
    const r = await api("POST", "/goals", { x, y, frame: state.frame.frame === "map" ? "map" : "odom" });
    state.lastGoal = { id: r.id, x, y };
    message(`goal ${r.id} sent (${x.toFixed(1)}, ${y.toFixed(1)})`, true);
  } catch (e) { message("goal: " + e.message); }
});

$("cancel").addEventListener("click", async () => {
  try { await api("DELETE", "/goals/current"); message("goal canceled", true); } catch (e) { message(e.message); }
});

document.querySelectorAll(".toggle button").forEach((b) =>
  b.addEventListener("click", async () => {
    try { await api("PUT", "/mode", { perception: b.dataset.mode }); refreshStatus(); }
    catch (e) { message("mode: " + e.message); }
  }));

// ---- sliders (bounds from /params/schema) -----------------------------------------------------------
async function buildSliders() {
  const schema = await api("GET", "/params/schema");
  const byKey = Object.fromEntries(schema.map((t) => [t.key, t]));
  const box = $("sliders");
  box.innerHTML = "";
  for (const [key, label] of SLIDERS) {
    const t = byKey[key];
    if (!t) continue;
    const isList = Array.isArray(t.value);
    const value = isList ? t.value[0] : t.value;
    const lo = t.ge ?? 0, hi = t.le ?? Math.max(1, 4 * value);
    const step = t.type === "int" ? 1 : Math.max((hi - lo) / 200, 0.001);
    const div = document.createElement("div");
    div.className = "slider";
    div.innerHTML = `<label><span>${label}</span><output></output></label>
      <input type="range" min="${lo}" max="${hi}" step="${step}" data-key="${key}" title="${t.description || key}">`;
    const input = div.querySelector("input"), out = div.querySelector("output");
    input.value = value; out.textContent = value;
    input.addEventListener("input", () => { out.textContent = input.value; });
    input.addEventListener("change", async () => {
      const v = t.type === "int" ? parseInt(input.value, 10) : parseFloat(input.value);
      try {
        await api("PATCH", "/params", { [key]: isList ? [v] : v });
        $("param-error").textContent = "";
      } catch (e) { $("param-error").textContent = e.message; }
    });
    box.appendChild(div);
  }
}

// ---- status ----------------------------------------------------------------------------------------
async function refreshStatus() {
  let s;
  try { s = await api("GET", "/status"); } catch (e) { $("summary").textContent = "offline"; return; }
  state.mode = s.mode;
  const warning = s.service && s.service.warning;
  $("transport-warning").textContent = warning ? "⚠ " + warning : "";
  $("transport-warning").hidden = !warning;
  $("summary").textContent = `${s.world} · ${s.mode} · ${s.preset}` +
    (s.robot ? ` · (${s.robot.x.toFixed(1)}, ${s.robot.y.toFixed(1)}) ${s.robot.v.toFixed(2)} m/s` : "") +
    (s.command && s.command.reason ? ` · ${s.command.reason}` : "");
  document.querySelectorAll(".toggle button").forEach((b) => b.classList.toggle("on", b.dataset.mode === s.mode));
  $("depth-model").textContent = s.mode === "mono" ? `depth model: ${s.depth_model}` : "";
  const g = s.goal;
  $("goal-state").textContent = g ? g.state : "none";
  $("goal-state").className = "goal-state " + (g ? g.state : "");
  $("goal-detail").textContent = g
    ? `(${g.x.toFixed(1)}, ${g.y.toFixed(1)})` +
      (g.distance_remaining != null ? ` · ${g.distance_remaining.toFixed(1)} m left` : "") +
      (g.eta_s != null ? ` · ETA ${g.eta_s.toFixed(0)} s` : "") +
      (g.recoveries ? ` · ${g.recoveries} recoveries` : "") + (g.reason ? ` · ${g.reason}` : "")
    : "";
  const rows = Object.entries(s.stages).map(([name, st]) =>
    `<tr><td>${name}</td><td class="num">${st.hz.toFixed(1)}</td>` +
    `<td class="num">${st.latency_ms == null ? "–" : st.latency_ms.toFixed(1)}</td>` +
    `<td class="${["failed", "stalled"].includes(st.state) ? "failed" : st.timing === "slow" ? "slow" : ""}">` +
    `${st.state}${st.timing === "slow" ? " (slow)" : ""}` +
    `${st.state === "stalled" && st.busy_s != null ? " " + st.busy_s.toFixed(1) + " s" : ""}` +
    `${st.errors ? " (" + st.errors + ")" : ""}</td></tr>`);
  document.querySelector("#stages tbody").innerHTML = rows.join("");
  const h = s.health || {};
  const stops = [...(h.failed || []).map((n) => n + " failed"), ...(h.stalled || []).map((n) => n + " stalled")];
  if (h.localization) stops.push("localization diverged: " + h.localization);
  $("health").textContent = stops.length ? "robot stopped: " + stops.join(", ")
    : (h.slow && h.slow.length ? `slow: ${h.slow.join(", ")} · speed × ${h.speed_scale}` : "");
  $("health").className = stops.length ? "health failed" : "health slow";
}

async function init() {
  await openSession();
  try {
    const info = await api("GET", "/console");
    if (info.viewer_path) $("viewer-link").href = info.viewer_path;
    else if (info.viser_port) $("viewer-link").href = `http://127.0.0.1:${info.viser_port}`; // loopback only
    else $("viewer-link").style.display = "none";
  } catch (e) { /* older server */ }
  try { await buildSliders(); } catch (e) { $("param-error").textContent = e.message; }
  connect();
  refreshStatus();
  setInterval(refreshStatus, 1000);
}
init();
