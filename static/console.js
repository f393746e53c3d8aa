// offroad-nav operator console: plain JS, no build step.
// Streams costmap frames over /ws/costmap, draws robot / paths / band / goal, sends goals on click and
// tunes the stack through the REST API (commanding calls carry the bearer token). A click either sends a goal
// or adds a waypoint to the mission being drafted; presets are listed, loaded and saved. The drive bar arms
// the robot, stops it (the button or Esc) and, while armed, renews the operator's deadman heartbeat.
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
const state = {
  frame: null, image: null, layer: "local", framesDrawn: 0, params: {}, mode: null, ws: null,
  click: "goal", waypoints: [], missions: [], preset: null,
  drive: null, stopsSent: 0, heartbeatsSent: 0,
};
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
  if (!res.ok) {
    // a refusal's body is {detail, field, errors}: show the one line, and the field when it does not name it
    const detail = (data && typeof data.detail === "string" && data.detail) || res.status + " " + res.statusText;
    const field = data && data.field;
    const err = new Error(field && !detail.includes(field) ? `${field}: ${detail}` : detail);
    err.field = field || null;
    err.status = res.status;
    throw err;
  }
  return data;
}

// ---- drive: arm, stop, heartbeat --------------------------------------------------------------------
// The stop carries only the bearer header: no body, no JSON, nothing the server has to parse, and it is
// sent with keepalive so it leaves even while the page is closing.
function stopRobot() {
  const token = $("token").value.trim();
  state.stopsSent += 1;
  renderDrive({ ...(state.drive || {}), armed: false, reason: "operator_stop" }, true);
  fetch("/drive/stop", { method: "POST", headers: token ? { Authorization: "Bearer " + token } : {}, keepalive: true })
    .then((res) => { if (!res.ok) message(`stop: ${res.status} ${res.statusText}`); else message("robot stopped", true); })
    .catch((e) => message("stop: " + e.message));
}

// The drive state this page just changed wins over a /status asked before the change reached the gate.
const DRIVE_SETTLE_MS = 300;

function renderDrive(d, local) {
  if (local) state.driveSetAt = performance.now();
  state.drive = d;
  const bar = $("drive-bar");
  if (!d) return;
  bar.className = "drive-bar " + (d.armed ? "armed" : "disarmed");
  $("drive-state").textContent = d.armed ? "ARMED" : "DISARMED";
  $("arm").disabled = !!d.armed;
  const parts = [];
  if (!d.armed && d.reason) parts.push(d.reason.replace(/_/g, " "));
  if (d.required === false) parts.push("arming not required on this source");
  if (d.armed && d.heartbeat_timeout_s != null) parts.push(`deadman ${d.heartbeat_timeout_s} s`);
  if (d.armed && d.heartbeat_age_s != null && d.heartbeat_timeout_s != null)
    parts.push(`heartbeat ${d.heartbeat_age_s.toFixed(2)} s ago`);
  $("drive-detail").textContent = parts.join(" · ");
}

$("stop").addEventListener("click", stopRobot);
document.addEventListener("keydown", (ev) => {
  if (ev.key === "Escape" || ev.key === "Esc") { ev.preventDefault(); stopRobot(); }
}, true);

$("arm").addEventListener("click", async () => {
  try { renderDrive(await api("POST", "/drive/arm"), true); message("armed", true); restartHeartbeat(); }
  catch (e) { message("arm: " + e.message); }
});

const savedPeriod = parseFloat(localStorage.getItem("offroadNavHeartbeat") || "");
if (savedPeriod > 0) $("heartbeat-period").value = String(savedPeriod);
$("heartbeat-period").addEventListener("change", () => {
  localStorage.setItem("offroadNavHeartbeat", $("heartbeat-period").value);
  restartHeartbeat();
});

function heartbeatPeriodS() {
  const v = parseFloat($("heartbeat-period").value);
  return v >= 0.1 && v <= 5 ? v : 0.5;
}

async function heartbeat() {
  if (!state.drive || !state.drive.armed || !$("token").value.trim()) return;
  try { await api("POST", "/drive/heartbeat"); state.heartbeatsSent += 1; }
  catch (e) { message("heartbeat: " + e.message); }
}

function restartHeartbeat() {
  if (state.heartbeatTimer) clearInterval(state.heartbeatTimer);
  state.heartbeatTimer = setInterval(heartbeat, heartbeatPeriodS() * 1000);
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

function drawWaypoints(points, colour, draft, current) {
  if (!points.length) return;
  polyline(points.map((p) => [p.x, p.y]), colour, 1.5, draft ? 0.9 : 0.5);
  ctx.save();
  ctx.font = "bold 11px system-ui, sans-serif";
  points.forEach((p, i) => {
    const [u, v] = toCanvas(p.x, p.y);
    ctx.fillStyle = colour;
    ctx.strokeStyle = colour;
    ctx.lineWidth = 2;
    if (draft) ctx.fillRect(u - 5, v - 5, 10, 10);
    else { ctx.beginPath(); ctx.arc(u, v, i === current ? 8 : 6, 0, 2 * Math.PI); ctx.stroke(); }
    ctx.fillStyle = "#fff";
    if (draft) ctx.fillText(String(i + 1), u - 3, v + 4);
  });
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
  const active = state.missions.find((m) => m.state === "active");
  if (active) drawWaypoints(active.waypoints.map(([x, y]) => ({ x, y })), "#0d9488", false, active.index);
  drawWaypoints(state.waypoints, "#0d9488", true, -1);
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

document.querySelectorAll('input[name="click"]').forEach((el) =>
  el.addEventListener("change", () => { state.click = el.value; }));

canvas.addEventListener("click", async (ev) => {
  if (!state.frame) return;
  const rect = canvas.getBoundingClientRect();
  const px = ((ev.clientX - rect.left) / rect.width) * canvas.width;
  const py = ((ev.clientY - rect.top) / rect.height) * canvas.height;
  const [x, y] = toWorld(px, py);
  if (state.click === "mission") { addWaypoint(x, y); return; }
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

// ---- mission panel (POST / GET / DELETE /missions) ---------------------------------------------------
function addWaypoint(x, y) {
  state.waypoints.push({ x, y });
  renderWaypoints();
  draw();
}

function renderWaypoints() {
  const list = $("waypoints");
  list.innerHTML = "";
  state.waypoints.forEach((w, i) => {
    const li = document.createElement("li");
    li.innerHTML = `<span>(${w.x.toFixed(1)}, ${w.y.toFixed(1)})</span>` +
      `<button type="button" class="remove" title="remove waypoint ${i + 1}">remove</button>`;
    li.querySelector("button").addEventListener("click", () => {
      state.waypoints.splice(i, 1);
      renderWaypoints();
      draw();
    });
    list.appendChild(li);
  });
  $("mission-start").disabled = state.waypoints.length === 0;
}

$("mission-start").addEventListener("click", async () => {
  if (!state.waypoints.length) return;
  const body = {
    waypoints: state.waypoints.map((w) => ({ x: w.x, y: w.y })),
    loop: $("mission-loop").checked,
    frame: state.frame && state.frame.frame === "map" ? "map" : "odom",
  };
  try {
    const r = await api("POST", "/missions", body);
    state.lastMission = r.id;
    state.waypoints = [];
    renderWaypoints();
    $("mission-error").textContent = "";
    message(`mission ${r.id} started`, true);
    refreshStatus(); // the goal block shows the mission's first waypoint without waiting for the next poll
  } catch (e) { $("mission-error").textContent = "mission: " + e.message; }
});

$("mission-clear").addEventListener("click", () => { state.waypoints = []; renderWaypoints(); draw(); });

async function cancelMission(id) {
  try {
    await api("DELETE", `/missions/${encodeURIComponent(id)}`);
    $("mission-error").textContent = "";
    message(`mission ${id} canceled`, true);
    await refreshMissions();
  } catch (e) { $("mission-error").textContent = "cancel: " + e.message; }
}

$("mission-cancel").addEventListener("click", async () => {
  const active = state.missions.filter((m) => m.state === "active");
  if (!active.length) { $("mission-error").textContent = "no active mission"; return; }
  for (const m of active) await cancelMission(m.id);
});

async function refreshMissions() {
  let data;
  try { data = await api("GET", "/missions"); } catch (e) { return; }
  state.missions = data.missions;
  const rows = data.missions.slice().reverse().map((m) => {
    const where = m.state === "active" ? ` · at ${m.index + 1}/${m.waypoints.length}` : "";
    const laps = m.loop ? ` · loop, ${m.laps} laps` : "";
    return `<tr data-id="${m.id}"><td title="${m.id}">${m.id.slice(0, 10)}</td>` +
      `<td class="num">${m.waypoints.length}</td>` +
      `<td class="${m.state}">${m.state}${where}${laps}${m.reason ? " · " + m.reason : ""}</td>` +
      `<td>${m.state === "active" ? '<button type="button" class="cancel-mission">cancel</button>' : ""}</td></tr>`;
  });
  const body = document.querySelector("#missions tbody");
  body.innerHTML = rows.join("") || '<tr><td colspan="4" class="hint">no mission yet</td></tr>';
  body.querySelectorAll("button.cancel-mission").forEach((b) =>
    b.addEventListener("click", () => cancelMission(b.closest("tr").dataset.id)));
}

// ---- presets (GET /params/presets, POST /params/preset, POST /params/preset/save) --------------------
async function loadPresets(select) {
  const names = await api("GET", "/params/presets");
  const box = $("preset-select");
  box.innerHTML = names.map((n) => `<option value="${n}">${n}</option>`).join("");
  const want = select || state.preset;
  if (want && names.includes(want)) box.value = want;
}

$("preset-load").addEventListener("click", async () => {
  const name = $("preset-select").value;
  if (!name) return;
  try {
    const r = await api("POST", "/params/preset", { name });
    state.preset = r.preset;
    $("preset-error").textContent = "";
    message(`preset ${name} loaded`, true);
    await buildSliders();
    refreshStatus();
  } catch (e) { $("preset-error").textContent = "preset: " + e.message; }
});

$("preset-save").addEventListener("click", async () => {
  const name = $("preset-name").value.trim();
  try {
    const r = await api("POST", "/params/preset/save", { name });
    state.preset = r.preset;
    $("preset-error").textContent = "";
    $("preset-name").value = "";
    await loadPresets(name);
    message(`preset ${name} saved`, true);
  } catch (e) { $("preset-error").textContent = "save: " + e.message; }
});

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
    let lo = t.ge ?? 0, hi = t.le ?? Math.max(1, 4 * value);
    const step = t.type === "int" ? 1 : Math.max((hi - lo) / 200, 0.001);
    // an exclusive bound is refused by the server: the slider stops one step inside it
    if (t.exclusive_min) lo = Math.min(lo + step, value);
    if (t.exclusive_max) hi = Math.max(hi - step, value);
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
  const asked = performance.now();
  try { s = await api("GET", "/status"); } catch (e) { $("summary").textContent = "offline"; return; }
  state.mode = s.mode;
  if (s.drive && asked > (state.driveSetAt || 0) + DRIVE_SETTLE_MS) renderDrive(s.drive);
  if (s.preset !== state.preset) {
    state.preset = s.preset;
    if (document.activeElement !== $("preset-select") && [...$("preset-select").options].some((o) => o.value === s.preset))
      $("preset-select").value = s.preset;
  }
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
      (g.recoveries ? ` · ${g.recoveries} recoveries` : "") + (g.reason ? ` · ${g.reason}` : "") + (g.waiting ? ` · waiting: ${g.waiting}` : "")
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
  const slow = h.slow && h.slow.length ? `slow: ${h.slow.join(", ")} · speed × ${h.speed_scale}` : "";
  const parts = stops.length ? ["robot stopped: " + stops.join(", ")] : slow ? [slow] : [];
  if (h.stop_reason && (stops.length || (g && g.state === "active"))) parts.push("zero command: " + h.stop_reason);
  const behind = (h.behind || []).map((n) => {
    const o = (h.overload || {})[n] || {};
    return o.achieved_hz == null ? n : `${n} ${o.achieved_hz.toFixed(1)} of ${o.expected_hz.toFixed(1)} Hz`;
  });
  if (behind.length) parts.push("behind: " + behind.join(", "));
  $("health").textContent = parts.join(" · ");
  $("health").className = stops.length ? "health failed" : "health slow";
  refreshMissions();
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
  try { await loadPresets(); } catch (e) { $("preset-error").textContent = e.message; }
  renderWaypoints();
  restartHeartbeat();
  connect();
  refreshStatus();
  setInterval(refreshStatus, 1000);
}
init();
