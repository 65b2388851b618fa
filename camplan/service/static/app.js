// The shared-camera page: plain JS, no build step. Text from other users is only ever put
// into the page with textContent or canvas fillText, never parsed as HTML.
"use strict";

const $ = (id) => document.getElementById(id);
const S = {
  socket: null, token: null, me: null, pano: new Image(), size: [1, 1],
  requests: [], frame: null, position: null, mine: null, drag: null,
  offset: 0, nextAt: 0, history: [], votes: null, extent: [0, 0, 320, 240],
};

function send(message) {
  if (S.socket && S.socket.readyState === WebSocket.OPEN) S.socket.send(JSON.stringify(message));
}

function status(text) { $("status").textContent = text; }

function connect() {
  const scheme = location.protocol === "https:" ? "wss" : "ws";
  const socket = new WebSocket(`${scheme}://${location.host}/ws`);
  S.socket = socket;
  socket.onopen = () => { if (S.token) send({ type: "auth", token: S.token }); };
  socket.onmessage = (event) => receive(JSON.parse(event.data));
  socket.onclose = () => { status("connection lost, reconnecting…"); setTimeout(connect, 1000); };
}

function receive(m) {
  if (m.you) showYou(m.you);
  switch (m.type) {
    case "hello":
      S.size = m.panorama; S.extent = m.vote_extent; layout(); break;
    case "state": showState(m); break;
    case "requests":
      S.requests = m.requests;
      if (S.me && !S.drag) {
        const own = m.requests.find((r) => r.user === S.me.id);
        S.mine = own ? own.rect : null;
      }
      showPeople(); draw(); break;
    case "position": S.position = m.position; draw(); break;
    case "votes": S.votes = m; drawVotes(); showVotes(); break;
    case "error":
      status(m.error);
      if (m.error.startsWith("token: unknown")) {  // a stale identity: join again
        sessionStorage.removeItem("camplan"); S.token = null; S.me = null;
        $("join").hidden = false; $("me").hidden = true;
      }
      break;
    case "ok": if (m.for !== "auth") status(""); break;
  }
}

function showYou(you) {
  if (!S.me || you.id !== S.me.id) return;
  $("satisfaction").textContent = you.satisfaction == null ? "–" : you.satisfaction.toFixed(3);
  $("weight").textContent = you.weight == null ? "–" : you.weight.toFixed(3);
}

function showState(m) {
  S.frame = m.frame; S.position = m.position; S.nextAt = m.next_at;
  S.offset = m.sent_at - Date.now() / 1000;
  document.body.dataset.cycle = m.cycle;
  $("cycle").textContent = m.cycle;
  $("frame").textContent = m.frame
    ? `${m.frame.x.toFixed(1)}, ${m.frame.y.toFixed(1)}, ${m.frame.z.toFixed(1)}` : "–";
  $("compute").textContent = m.frame ? `${m.compute_ms.toFixed(1)} ms (${m.method})` : "–";
  const fault = $("fault");
  fault.hidden = !m.fault;
  fault.textContent = m.fault ? `Camera fault: ${m.fault}` : "";
  if (S.me && m.frame && m.you && m.you.satisfaction != null) {
    if (!S.history.length || S.history[S.history.length - 1][0] !== m.cycle) {
      S.history.push([m.cycle, m.you.satisfaction]);
      S.history = S.history.slice(-60);
    }
    drawHistory();
  }
  draw();
}

function showPeople() {
  const list = $("people");
  list.replaceChildren();
  for (const r of S.requests) {
    const item = document.createElement("li");
    const swatch = document.createElement("span");
    swatch.className = "swatch"; swatch.style.background = r.colour;
    const name = document.createElement("b");
    name.textContent = r.name;
    const chat = document.createElement("span");
    chat.className = "chat"; chat.textContent = r.chat ? ` — ${r.chat}` : "";
    item.append(swatch, name, chat);
    if (S.me && r.user === S.me.id) item.className = "mine";
    list.append(item);
  }
}

// -- the panorama canvas -------------------------------------------------------------------
const pano = $("pano");
function scale() { return pano.width / S.size[0]; }

function layout() {
  const width = Math.min(pano.parentElement.clientWidth, 1600);
  pano.width = width; pano.height = Math.round(width * S.size[1] / S.size[0]);
  draw();
}

function frameRect(f) { return [f[0] - 2 * f[2], f[1] - 1.5 * f[2], f[0] + 2 * f[2], f[1] + 1.5 * f[2]]; }

function strokeRect(ctx, rect, colour, width, dash) {
  const k = scale();
  ctx.setLineDash(dash || []);
  ctx.lineWidth = width; ctx.strokeStyle = colour;
  ctx.strokeRect(rect[0] * k, rect[1] * k, (rect[2] - rect[0]) * k, (rect[3] - rect[1]) * k);
  ctx.setLineDash([]);
}

function draw() {
  const ctx = pano.getContext("2d");
  ctx.clearRect(0, 0, pano.width, pano.height);
  if (S.pano.complete && S.pano.naturalWidth) ctx.drawImage(S.pano, 0, 0, pano.width, pano.height);
  const k = scale();
  ctx.font = "12px sans-serif";
  for (const r of S.requests) {
    if (S.me && r.user === S.me.id) continue;
    strokeRect(ctx, r.rect, r.colour, 2);
    label(ctx, r.rect, `${r.name}${r.chat ? ": " + r.chat : ""}`, r.colour, k);
  }
  if (S.mine) {
    strokeRect(ctx, S.mine, S.me.colour, 4);
    label(ctx, S.mine, `${S.me.name} (you)${$("chat").value ? ": " + $("chat").value : ""}`, S.me.colour, k);
  }
  if (S.position && S.position.every(Number.isFinite)) strokeRect(ctx, frameRect(S.position), "#00e5ff", 1.5, [3, 3]);
  if (S.frame) strokeRect(ctx, frameRect([S.frame.x, S.frame.y, S.frame.z]), "#ffffff", 3, [10, 6]);
}

function label(ctx, rect, text, colour, k) {
  // the chat line under each request, as in the Co-Opticon
  const x = rect[0] * k, y = rect[3] * k + 14;
  ctx.fillStyle = "rgba(0,0,0,0.6)";
  ctx.fillRect(x, y - 12, Math.min(ctx.measureText(text).width + 6, 260), 16);
  ctx.fillStyle = colour; ctx.fillText(text.slice(0, 60), x + 3, y);
}

function panoPoint(event) {
  const box = pano.getBoundingClientRect(), k = scale();
  return [(event.clientX - box.left) * (pano.width / box.width) / k,
          (event.clientY - box.top) * (pano.height / box.height) / k];
}

pano.addEventListener("pointerdown", (event) => {
  if (!S.me) { status("join first"); return; }
  const p = panoPoint(event);
  pano.setPointerCapture(event.pointerId);
  const r = S.mine;
  if (r && p[0] > r[0] && p[0] < r[2] && p[1] > r[1] && p[1] < r[3]) {
    S.drag = { mode: "move", from: p, rect: r.slice() };
  } else {
    S.drag = { mode: "draw", from: p };
  }
  event.preventDefault();
});
pano.addEventListener("pointermove", (event) => {
  if (!S.drag) return;
  const p = panoPoint(event), d = S.drag;
  if (d.mode === "move") {
    const dx = p[0] - d.from[0], dy = p[1] - d.from[1];
    S.mine = [d.rect[0] + dx, d.rect[1] + dy, d.rect[2] + dx, d.rect[3] + dy];
  } else {
    S.mine = [Math.min(d.from[0], p[0]), Math.min(d.from[1], p[1]),
              Math.max(d.from[0], p[0]), Math.max(d.from[1], p[1])];
  }
  draw();
});
function finish() {
  if (!S.drag) return;
  S.drag = null;
  if (S.mine) sendRequest();
}
pano.addEventListener("pointerup", finish);
pano.addEventListener("pointercancel", finish);

function sendRequest() { send({ type: "request", rect: S.mine, chat: $("chat").value }); }

// -- joining, chat ---------------------------------------------------------------------------
$("join").addEventListener("submit", async (event) => {
  event.preventDefault();
  const response = await fetch("/join", { method: "POST", headers: { "Content-Type": "application/json" },
                                          body: JSON.stringify({ name: $("name").value }) });
  const body = await response.json();
  if (!response.ok) { status(body.error); return; }
  sessionStorage.setItem("camplan", JSON.stringify(body));  // a reload keeps who you are
  signIn(body);
});

function signIn(body) {
  S.token = body.token; S.me = body.user;
  $("join").hidden = true; $("me").hidden = false;
  const mine = $("my-name");
  mine.textContent = S.me.name; mine.style.borderColor = S.me.colour;
  send({ type: "auth", token: S.token });
}
$("chat-form").addEventListener("submit", (event) => {
  event.preventDefault();
  if (S.mine) sendRequest(); else status("draw a rectangle first");
});
$("withdraw").addEventListener("click", () => { S.mine = null; send({ type: "withdraw" }); draw(); });

// -- satisfaction history ------------------------------------------------------------------
function drawHistory() {
  const c = $("history"), ctx = c.getContext("2d");
  ctx.clearRect(0, 0, c.width, c.height);
  ctx.strokeStyle = "#888"; ctx.strokeRect(0, 0, c.width, c.height);
  if (!S.history.length) return;
  ctx.strokeStyle = S.me ? S.me.colour : "#fff"; ctx.lineWidth = 2; ctx.beginPath();
  S.history.forEach(([, s], i) => {
    const x = S.history.length === 1 ? c.width / 2 : (i / (S.history.length - 1)) * (c.width - 4) + 2;
    const y = c.height - 2 - s * (c.height - 4);
    if (i === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y);
  });
  ctx.stroke();
}

// -- voting ------------------------------------------------------------------------------------
const votes = $("votes");
votes.addEventListener("pointerdown", (event) => {
  if (!$("voting").checked) return;
  if (!S.me) { status("join first"); return; }
  const box = votes.getBoundingClientRect();
  const x = S.extent[0] + (event.clientX - box.left) / box.width * (S.extent[2] - S.extent[0]);
  const y = S.extent[1] + (event.clientY - box.top) / box.height * (S.extent[3] - S.extent[1]);
  send({ type: "vote", x, y });
});
$("voting").addEventListener("change", () => {
  document.body.classList.toggle("voting", $("voting").checked); drawVotes();
});

const REGION = ["rgba(255,255,0,0.25)", "rgba(0,255,255,0.25)", "rgba(255,0,255,0.25)", "rgba(0,255,0,0.25)"];
function drawVotes() {
  const ctx = votes.getContext("2d"), v = S.votes;
  ctx.clearRect(0, 0, votes.width, votes.height);
  if (!v || !$("voting").checked) return;
  const [rows, cols] = v.cells, w = votes.width / cols, h = votes.height / rows;
  for (let i = 0; i < v.labels.length; i++) {
    const label = v.labels[i];
    if (!label) continue;
    ctx.fillStyle = label - 1 === v.ensemble ? "rgba(255,60,60,0.45)" : REGION[(label - 1) % REGION.length];
    ctx.fillRect((i % cols) * w, Math.floor(i / cols) * h, w + 0.5, h + 0.5);
  }
  const kx = votes.width / (v.extent[2] - v.extent[0]), ky = votes.height / (v.extent[3] - v.extent[1]);
  for (const [x, y, , colour] of v.votels) {
    ctx.beginPath(); ctx.arc((x - v.extent[0]) * kx, (y - v.extent[1]) * ky, 4, 0, 2 * Math.PI);
    ctx.fillStyle = colour; ctx.fill(); ctx.strokeStyle = "#000"; ctx.stroke();
  }
}

function showVotes() {
  const v = S.votes;
  $("consensus").textContent = v.counts.length
    ? `${v.counts.length} (votels ${v.counts.join(", ")}; ensemble #${v.ensemble + 1}, D = ${v.ratios.map((d) => d.toFixed(2)).join(", ")})`
    : "none yet";
  document.body.dataset.regions = v.counts.length;
  $("collaboration").textContent = v.counts.length ? v.collaboration.toFixed(2) : "–";
  const mine = S.me && v.scores[String(S.me.id)];
  $("leadership").textContent = mine == null ? "–" : mine.toFixed(3);
}

// -- clock and live view -----------------------------------------------------------------------
setInterval(() => {
  const left = S.nextAt - (Date.now() / 1000 + S.offset);
  $("seconds").textContent = S.nextAt ? Math.max(0, left).toFixed(1) : "–";
}, 100);
const view = $("view");
let viewBusy = false;
view.addEventListener("load", () => { viewBusy = false; });
view.addEventListener("error", () => { viewBusy = false; });
setInterval(() => { if (!viewBusy) { viewBusy = true; view.src = `/view.jpg?t=${Date.now()}`; } }, 300);

const saved = sessionStorage.getItem("camplan");
if (saved) signIn(JSON.parse(saved));  // auth is sent again once the socket opens
S.pano.addEventListener("load", draw);
S.pano.src = "/panorama";
window.addEventListener("resize", layout);
connect();
