// The tree viewer: the tree coloured by status, the blackboard, the folding context and a
// timeline over the run's tree log (live or recorded), with breakpoints and forced results.
"use strict";

const COLOURS = { RUNNING: "#f6b73c", SUCCESS: "#66bb6a", FAILURE: "#ef5350", INVALID: "#e0e0e0" };
const ROW_PX = 18;
const INDENT_PX = 22;
const CHAR_PX = 6.9;

const V = {
  tree: null, // {nodes: [...]}
  records: [], // tick and ctx records, in order
  pending: [], // records that arrived before the log was loaded
  loaded: false,
  live: true, // a live run (else a recording)
  follow: true, // show the newest record
  cursor: -1, // index of the record shown when not following
  collapsed: new Set(),
  selected: null,
  debug: null,
  view: { x: 0, y: 0, k: 1 },
  playing: null,
  liveCtx: {}, // latest live context events
};

const $ = (id) => document.getElementById(id);
const scene = new Foldtree.SceneView($("scene"));
const clientId = Foldtree.randomId();

// -- state at a record -------------------------------------------------------------------
function stateAt(index) {
  const n = V.tree ? V.tree.nodes.length : 0;
  const st = { status: new Array(n).fill("INVALID"), feedback: new Array(n).fill(""), tip: null, bb: {}, ctx: {}, decisions: [], tick: 0, t: 0 };
  for (let i = 0; i <= index && i < V.records.length; i++) {
    const r = V.records[i];
    st.tick = r.tick;
    st.t = r.t;
    if (r.type === "tick") {
      if (r.s) for (const k in r.s) st.status[+k] = r.s[k];
      if (r.f) for (const k in r.f) st.feedback[+k] = r.f[k];
      st.tip = r.tip;
      if (r.bb) Object.assign(st.bb, r.bb);
    } else if (r.type === "ctx") {
      if (r.kind === "decision") st.decisions.push(r.doc);
      else st.ctx[r.kind] = r.doc;
    }
  }
  return st;
}

function shownIndex() {
  return V.follow ? V.records.length - 1 : V.cursor;
}

// -- tree layout and drawing ----------------------------------------------------------------
function visibleNodes() {
  const out = [];
  const walk = (id, depth) => {
    out.push({ id, depth });
    if (V.collapsed.has(id)) return;
    for (const c of V.tree.nodes[id].children) walk(c, depth + 1);
  };
  if (V.tree && V.tree.nodes.length) walk(0, 0);
  return out;
}

function svgEl(tag, attrs) {
  const el = document.createElementNS("http://www.w3.org/2000/svg", tag);
  for (const k in attrs) el.setAttribute(k, attrs[k]);
  return el;
}

function drawTree() {
  const root = $("tree-root");
  root.replaceChildren();
  if (!V.tree) return;
  const rows = visibleNodes();
  const pos = new Map();
  rows.forEach((r, i) => pos.set(r.id, { x: 10 + r.depth * INDENT_PX, y: 10 + i * ROW_PX }));
  for (const r of rows) {
    const node = V.tree.nodes[r.id];
    if (node.parent === null || !pos.has(node.parent)) continue;
    const p = pos.get(node.parent);
    const c = pos.get(r.id);
    root.appendChild(svgEl("path", { class: "edge", d: `M${p.x + 8},${p.y + 15} V${c.y + 7.5} H${c.x}` }));
  }
  for (const r of rows) {
    const node = V.tree.nodes[r.id];
    const { x, y } = pos.get(r.id);
    const label = (node.children.length ? (V.collapsed.has(r.id) ? "\u25b8 " : "\u25be ") : "") + kindMark(node) + node.name;
    const w = Math.max(60, label.length * CHAR_PX + 26);
    const g = svgEl("g", { class: "node", "data-id": r.id, "data-name": node.name, transform: `translate(${x},${y})` });
    g.appendChild(svgEl("rect", { width: w, height: 15, rx: node.kind === "action" || node.kind === "condition" ? 7 : 2 }));
    const text = svgEl("text", { x: 14, y: 11.5 });
    text.textContent = label;
    g.appendChild(text);
    const bp = svgEl("circle", { class: "bp", cx: 6, cy: 7.5, r: 4, visibility: "hidden" });
    g.appendChild(bp);
    const forced = svgEl("text", { class: "forced", x: w + 4, y: 11.5 });
    g.appendChild(forced);
    g.addEventListener("click", (ev) => {
      if (node.children.length && ev.offsetX !== undefined && localX(ev, g) < 28) {
        if (V.collapsed.has(r.id)) V.collapsed.delete(r.id);
        else V.collapsed.add(r.id);
        drawTree();
        render();
        return;
      }
      V.selected = r.id;
      render();
    });
    root.appendChild(g);
  }
  applyView();
}

function localX(ev, g) {
  const box = g.getBoundingClientRect();
  return (ev.clientX - box.left) / V.view.k;
}

function kindMark(node) {
  return { sequence: "\u2192 ", selector: "? ", parallel: "\u21c9 ", decorator: "\u25c7 " }[node.kind] || "";
}

function applyView() {
  const { x, y, k } = V.view;
  $("tree-root").setAttribute("transform", `translate(${x},${y}) scale(${k})`);
}

function fitTree() {
  const root = $("tree-root");
  V.view = { x: 0, y: 0, k: 1 };
  applyView();
  const bb = root.getBBox();
  const box = $("tree-svg").getBoundingClientRect();
  if (!bb.width || !box.width) return;
  // Fit the whole tree when that keeps the labels readable; else fit the width and let the
  // user pan (drag) up and down.
  const kWidth = box.width / (bb.width + 20);
  let k = Math.min(kWidth, box.height / (bb.height + 20), 1.6);
  if (k < 0.8) k = Math.min(kWidth, 0.8);
  V.view = { x: 10 - bb.x * k, y: 10 - bb.y * k, k };
  applyView();
}

// -- rendering the state ---------------------------------------------------------------------
function render() {
  if (!V.tree) return;
  const index = shownIndex();
  const st = stateAt(index);
  const dbg = V.debug || { breakpoints: [], forced: {}, held: null };
  for (const g of document.querySelectorAll("g.node")) {
    const id = +g.dataset.id;
    const status = st.status[id];
    g.dataset.status = status;
    g.querySelector("rect").setAttribute("fill", COLOURS[status] || COLOURS.INVALID);
    g.classList.toggle("tip", st.tip === id);
    g.classList.toggle("selected", V.selected === id);
    g.classList.toggle("held", V.follow && dbg.held === id);
    g.querySelector(".bp").setAttribute("visibility", dbg.breakpoints.includes(id) ? "visible" : "hidden");
    const f = dbg.forced[String(id)];
    g.querySelector(".forced").textContent = f ? `forced ${f.status}${f.always ? " (always)" : ""}` : "";
    const title = g.querySelector("title") || g.appendChild(svgEl("title", {}));
    title.textContent = `${V.tree.nodes[id].name}: ${status}${st.feedback[id] ? "\n" + st.feedback[id] : ""}`;
  }
  $("scrub").max = String(Math.max(0, V.records.length - 1));
  $("scrub").value = String(Math.max(0, index));
  $("tick-label").textContent = V.records.length ? `${st.t.toFixed(2)} s, record ${index + 1}/${V.records.length}` : "no records yet";
  if (document.activeElement !== $("tick-input")) $("tick-input").value = String(st.tick);
  $("live").disabled = !V.live || V.follow;
  renderNode(st);
  renderBlackboard(st);
  renderContext(st);
}

function renderNode(st) {
  const id = V.selected;
  const info = $("node-info");
  if (id === null || !V.tree) {
    info.textContent = "click a node";
    return;
  }
  const n = V.tree.nodes[id];
  info.replaceChildren();
  const lines = [
    ["name", n.name],
    ["kind", n.kind + (n.memory === true ? " (memory)" : n.memory === false ? " (no memory)" : "")],
    ["status", st.status[id]],
    ["feedback", st.feedback[id] || "\u2014"],
  ];
  const table = document.createElement("table");
  table.className = "kv";
  for (const [k, v] of lines) {
    const tr = table.insertRow();
    tr.insertCell().textContent = k;
    tr.insertCell().textContent = v;
  }
  info.appendChild(table);
  const dbg = V.debug;
  const usable = V.live && dbg && !dbg.protected.includes(id);
  $("toggle-bp").disabled = !usable;
  $("toggle-bp").textContent = dbg && dbg.breakpoints.includes(id) ? "Remove breakpoint" : "Breakpoint";
  for (const b of ["force-fail", "force-ok", "force-clear"]) $(b).disabled = !usable || !dbg.allow_forcing;
}

function renderBlackboard(st) {
  const table = $("blackboard");
  table.replaceChildren();
  for (const key of Object.keys(st.bb).sort()) {
    const tr = table.insertRow();
    tr.insertCell().textContent = key.replace(/^\/foldtree\//, "");
    const cell = tr.insertCell();
    cell.textContent = st.bb[key].v;
    const by = document.createElement("span");
    by.className = "by";
    by.textContent = `by ${st.bb[key].by}`;
    cell.appendChild(by);
    tr.dataset.key = key;
  }
}

function renderContext(st) {
  const live = V.follow && V.live;
  const ctx = live ? { ...st.ctx, ...V.liveCtx } : st.ctx;
  const prompt = ctx.prompt;
  $("prompt-text").textContent = prompt ? `garment ${prompt.garment}, step ${prompt.step}: ${prompt.message || prompt.waiting_for}` : "";
  if (scene.skeleton !== (ctx.skeleton || null)) scene.setSkeleton(ctx.skeleton || null);
  if (scene.proposal !== (ctx.proposal || null)) scene.setProposal(ctx.proposal || null);
  if (!live) {
    const g = ctx.skeleton ? ctx.skeleton.garment : prompt ? prompt.garment : null;
    const url = g === null || g === undefined ? null : `/api/garment?index=${g}&image=before`;
    if (url && scene.recordedUrl !== url) {
      scene.recordedUrl = url;
      scene.setImageUrl(url);
    }
  }
  const t = ctx.tally;
  $("tally").textContent = t
    ? `garments ${t.garments_done}/${t.garments_total}; representation ${t.representation_accepted}/${t.garments_done}; proposals ${t.proposals_correct}/${t.proposals_total}`
    : "";
  const list = $("decisions");
  list.replaceChildren();
  for (const d of st.decisions.slice(-30)) {
    const li = document.createElement("li");
    li.value = d.seq;
    const extra = Object.entries(d).filter(([k]) => k !== "kind" && k !== "seq").map(([k, v]) => `${k}=${JSON.stringify(v)}`);
    li.textContent = `${d.kind} ${extra.join(" ")}`;
    list.appendChild(li);
  }
}

function renderDebug() {
  const d = V.debug;
  const enabled = V.live && d;
  for (const b of ["pause", "step", "continue", "clear-bp"]) $(b).disabled = !enabled;
  $("debug-note").textContent = !V.live ? "a recorded run: scrub the timeline" : d ? d.note || (d.breakpoints.length ? `${d.breakpoints.length} breakpoint(s)` : "running") : "";
  $("mode").textContent = !V.live ? "recording" : d && d.paused ? "paused" : "live";
  $("mode").className = "badge " + (!V.live ? "" : d && d.paused ? "warn" : "ok");
  render();
}

// -- loading -----------------------------------------------------------------------------
function addRecord(r) {
  if (!V.loaded) {
    V.pending.push(r);
    return;
  }
  if (r.n !== undefined && r.n < V.records.length) return; // already in the log
  if (r.n !== undefined && r.n > V.records.length) {
    load(); // records were missed (sent between the log's snapshot and this stream): re-read
    return;
  }
  V.records.push(r);
  if (V.follow) scheduleRender();
}

let renderQueued = false;
function scheduleRender() {
  if (renderQueued) return;
  renderQueued = true;
  requestAnimationFrame(() => {
    renderQueued = false;
    render();
  });
}

// The whole log, then the records streamed meanwhile. Read again whenever the event stream
// (re)connects: records sent before it was up are in no stream, only in the log.
let loading = null;
function load() {
  if (!loading) loading = loadOnce().finally(() => (loading = null));
  return loading;
}

async function loadOnce() {
  V.loaded = false; // records arriving meanwhile wait in V.pending
  const res = await fetch("/api/log");
  const doc = await res.json();
  V.live = doc.live;
  if (doc.tree) setTree(doc.tree, false);
  V.records = doc.records || [];
  V.loaded = true;
  for (const r of V.pending) addRecord(r);
  V.pending = [];
  if (!V.live) {
    V.follow = false;
    V.cursor = V.records.length - 1;
  }
  renderDebug();
  document.body.dataset.loaded = "1";
}

function setTree(tree, clear) {
  V.tree = tree;
  if (clear) V.records = [];
  drawTree();
  fitTree();
}

// -- controls ------------------------------------------------------------------------------
function goTo(index) {
  V.follow = false;
  V.cursor = Math.max(0, Math.min(V.records.length - 1, index));
  render();
}

function goToTick(tick) {
  let idx = -1;
  for (let i = 0; i < V.records.length; i++) {
    if (V.records[i].tick <= tick) idx = i;
    else break;
  }
  goTo(Math.max(0, idx));
}

async function debug(cmd) {
  const res = await Foldtree.post("/api/debug", cmd);
  if (!res.ok) $("debug-note").textContent = res.body.error || `error ${res.status}`;
}

function setupControls() {
  $("scrub").addEventListener("input", (ev) => goTo(+ev.target.value));
  $("tick-input").addEventListener("change", (ev) => goToTick(+ev.target.value));
  $("first").onclick = () => goTo(0);
  $("back").onclick = () => goTo(shownIndex() - 1);
  $("fwd").onclick = () => goTo(shownIndex() + 1);
  $("live").onclick = () => {
    V.follow = true;
    render();
  };
  $("play").onclick = () => {
    if (V.playing) {
      clearInterval(V.playing);
      V.playing = null;
      $("play").textContent = "Play";
      return;
    }
    if (V.follow || shownIndex() >= V.records.length - 1) goTo(0);
    $("play").textContent = "Stop";
    V.playing = setInterval(() => {
      if (shownIndex() >= V.records.length - 1) $("play").click();
      else goTo(shownIndex() + 1);
    }, 80);
  };
  $("fit").onclick = fitTree;
  $("zoom-in").onclick = () => zoom(1.25);
  $("zoom-out").onclick = () => zoom(0.8);
  $("pause").onclick = () => debug({ op: "pause" });
  $("step").onclick = () => debug({ op: "step" });
  $("continue").onclick = () => debug({ op: "continue" });
  $("clear-bp").onclick = () => {
    for (const id of (V.debug && V.debug.breakpoints) || []) debug({ op: "break", node: id, on: false });
  };
  $("toggle-bp").onclick = () => {
    const on = !(V.debug && V.debug.breakpoints.includes(V.selected));
    debug({ op: "break", node: V.selected, on });
  };
  $("force-fail").onclick = () => debug({ op: "force", node: V.selected, status: "FAILURE" });
  $("force-ok").onclick = () => debug({ op: "force", node: V.selected, status: "SUCCESS" });
  $("force-clear").onclick = () => debug({ op: "force", node: V.selected, status: null });
  const svg = $("tree-svg");
  svg.addEventListener("wheel", (ev) => {
    ev.preventDefault();
    zoom(ev.deltaY < 0 ? 1.15 : 0.87, ev);
  }, { passive: false });
  let drag = null;
  svg.addEventListener("pointerdown", (ev) => {
    if (ev.target.closest("g.node")) return;
    drag = { x: ev.clientX - V.view.x, y: ev.clientY - V.view.y };
  });
  window.addEventListener("pointermove", (ev) => {
    if (!drag) return;
    V.view.x = ev.clientX - drag.x;
    V.view.y = ev.clientY - drag.y;
    applyView();
  });
  window.addEventListener("pointerup", () => (drag = null));
  window.addEventListener("keydown", (ev) => {
    if (ev.target.tagName === "INPUT") return;
    const keys = { f: fitTree, "+": () => zoom(1.25), "-": () => zoom(0.8), ",": () => $("back").click(), ".": () => $("fwd").click(), p: () => $("play").click(), l: () => $("live").click(), Home: () => goTo(0) };
    if (keys[ev.key]) {
      ev.preventDefault();
      keys[ev.key]();
    }
  });
  window.addEventListener("resize", () => scene.draw());
}

function zoom(factor, ev) {
  const box = $("tree-svg").getBoundingClientRect();
  const cx = ev ? ev.clientX - box.left : box.width / 2;
  const cy = ev ? ev.clientY - box.top : box.height / 2;
  V.view.x = cx - (cx - V.view.x) * factor;
  V.view.y = cy - (cy - V.view.y) * factor;
  V.view.k *= factor;
  applyView();
}

setupControls();
Foldtree.connect(
  "viewer",
  clientId,
  {
    tree: (doc) => {
      if (!V.loaded) return;
      setTree(doc, true);
      render();
    },
    record: addRecord,
    debug: (doc) => {
      V.debug = doc;
      renderDebug();
    },
    camera: (doc) => scene.setCamera(doc),
    prompt: (doc) => ((V.liveCtx.prompt = doc), scheduleRender()),
    skeleton: (doc) => ((V.liveCtx.skeleton = doc), scheduleRender()),
    proposal: (doc) => ((V.liveCtx.proposal = doc), scheduleRender()),
    tally: (doc) => ((V.liveCtx.tally = doc), scheduleRender()),
    run: (doc) => {
      $("run-status").textContent = doc.status;
    },
  },
  (up) => {
    if (!up && V.live) $("mode").textContent = "disconnected";
    if (up) load();
  },
);
load();
