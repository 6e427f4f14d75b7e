// The operator console: a person answers the tree's prompts (Algorithm 1) in the browser.
// Every button sends one decision (POST /api/console/decision); the tree decides what it
// means, exactly as for the headset.
"use strict";

const $ = (id) => document.getElementById(id);
const clientId = Foldtree.randomId();
const scene = new Foldtree.SceneView($("scene"));

const C = {
  prompt: null, // {garment, step, waiting_for, message}
  youControl: false,
  controllerPresent: false,
  chosen: 0, // node chosen with the keyboard
  metresPerPx: 0.0013,
  planActions: 0, // actions added to the new plan being defined
};

// which buttons each prompt enables
const ENABLED = {
  representation: ["accept", "reject"],
  propose_request: ["propose"],
  proposal_decision: ["send", "reset"],
  operator_action: ["send", "reset"],
  new_plan: ["add", "save", "reset"],
  garment_placed: ["placed"],
  nothing: [],
};
const DEFINING = new Set(["operator_action", "new_plan"]);

function waitingFor() {
  return C.prompt ? C.prompt.waiting_for : "nothing";
}

async function send(kind, fields = {}) {
  const doc = { client: clientId, kind, ...fields };
  // a decision names the prompt it answers, when the tree numbers its prompts
  if (C.prompt && C.prompt.prompt_id !== undefined && kind !== "stop") doc.prompt_id = C.prompt.prompt_id;
  const res = await Foldtree.post("/api/console/decision", doc);
  if (!res.ok) {
    $("hint").textContent = `not sent: ${res.body.error || res.status}`;
    return false;
  }
  return true;
}

function updateButtons() {
  const allowed = new Set(C.youControl ? ENABLED[waitingFor()] || [] : []);
  for (const b of document.querySelectorAll("button[data-kind]")) {
    let on = allowed.has(b.id);
    if (b.id === "send" && waitingFor() === "operator_action") on = on && !!scene.proposal;
    if (b.id === "add") on = on && !!scene.proposal;
    b.disabled = !on;
  }
  document.body.classList.toggle("view-only", !C.youControl && C.controllerPresent);
  $("take-control").hidden = C.youControl || C.controllerPresent;
  $("control-state").textContent = C.youControl ? "you control" : C.controllerPresent ? "view only" : "nobody controls";
  $("control-state").className = "badge " + (C.youControl ? "ok" : "warn");
  document.body.dataset.waitingFor = waitingFor();
  document.body.dataset.control = C.youControl ? "yes" : "no";
}

function hintFor(w) {
  if (w === "representation") return "Accept the skeleton if a node sits on every part the plan needs; drag nodes to fix them.";
  if (w === "propose_request") return "Drag nodes if needed, then press Propose.";
  if (w === "proposal_decision") return "Send the proposed action to the robot, or Reset it to define it yourself.";
  if (w === "operator_action") return "Click the pick node (or any point), then the place node; set the lift height; Send to Robot.";
  if (w === "new_plan") return "Define each action by two clicks (pick, place) and Add to Plan; then Save Plan.";
  if (w === "garment_placed") return "Lay the garment flat on the table, step out of the camera's view, then press Garment placed.";
  return "";
}

function onPrompt(doc) {
  if (doc.waiting_for === "new_plan" && !(C.prompt && C.prompt.waiting_for === "new_plan")) C.planActions = 0;
  C.prompt = doc;
  const w = doc.waiting_for;
  document.body.dataset.prompt = `${doc.garment}:${doc.step}:${w}`;
  if (["representation", "propose_request", "operator_action", "new_plan"].includes(w)) scene.setProposal(null);
  scene.pendingPick = null;
  $("prompt").textContent = w === "nothing" ? doc.message || "the robot is busy" : `Garment ${doc.garment}, step ${doc.step + 1}: ${doc.message}`;
  $("hint").textContent = hintFor(w);
  updateButtons();
  renderAction();
}

function renderAction() {
  const p = scene.proposal;
  $("action-info").textContent = p
    ? `${p.source === "proposal" ? "proposed" : "defined"}: pick ${p.pick_node ?? "point"} \u2192 place ${p.place_node ?? "point"}, lift ${p.lift_height_m.toFixed(2)} m, confidence ${p.confidence.toFixed(2)}`
    : waitingFor() === "new_plan"
      ? `new plan: ${C.planActions} action(s) added; define the next, or Save Plan`
      : "no action shown";
  Foldtree.drawSideView($("side-view"), p, C.metresPerPx, scene.path);
  updateButtons();
}

function liftM() {
  return Math.round(parseFloat($("lift").value) * 100) / 100;
}

// -- clicks and drags on the image --------------------------------------------------------
async function definePoint(xy, node) {
  const target = node ? { node: node.id, x: node.x, y: node.y } : { node: null, x: xy[0], y: xy[1] };
  if (!scene.pendingPick) {
    scene.pendingPick = target;
    scene.draw();
    $("hint").textContent = `pick at ${target.node ?? "point"}: now click the place node`;
    return;
  }
  const pick = scene.pendingPick;
  scene.pendingPick = null;
  const fields = { lift_height_m: liftM() };
  if (pick.node !== null) fields.pick_node = pick.node;
  else fields.pick_xy = [pick.x, pick.y];
  if (target.node !== null) fields.place_node = target.node;
  else fields.place_xy = [target.x, target.y];
  scene.draw();
  if (await send("define_action", fields)) $("hint").textContent = hintFor(waitingFor());
}

function setupScene() {
  const canvas = $("scene");
  let press = null;
  canvas.addEventListener("pointerdown", (ev) => {
    if (!C.youControl) return;
    const xy = scene.toImage(ev);
    press = { xy, node: scene.nodeAt(xy), moved: false };
    canvas.setPointerCapture(ev.pointerId);
  });
  canvas.addEventListener("pointermove", (ev) => {
    if (!press || !press.node) return;
    const xy = scene.toImage(ev);
    if (Math.hypot(xy[0] - press.xy[0], xy[1] - press.xy[1]) * scene.scale > 5) press.moved = true;
    if (press.moved) {
      scene.dragNode = { id: press.node.id, x: xy[0], y: xy[1] };
      scene.draw();
    }
  });
  canvas.addEventListener("pointerup", (ev) => {
    if (!press) return;
    const p = press;
    press = null;
    const xy = scene.toImage(ev);
    if (p.moved && p.node && waitingFor() !== "nothing") {
      send("move_node", { node_id: p.node.id, xy: [Math.round(xy[0] * 10) / 10, Math.round(xy[1] * 10) / 10] });
      return; // the skeleton update redraws it
    }
    scene.dragNode = null;
    if (DEFINING.has(waitingFor())) definePoint(xy, p.node);
  });
  // the browser took the touch over (a system gesture): the drag is abandoned, nothing sent
  canvas.addEventListener("pointercancel", () => {
    press = null;
    scene.dragNode = null;
    scene.draw();
  });
}

// -- buttons and keys ----------------------------------------------------------------------
function press(id) {
  const b = $(id);
  if (!b || b.disabled) return;
  b.click();
}

async function onButton(ev) {
  const kind = ev.currentTarget.dataset.kind;
  if (await send(kind)) {
    if (kind === "add_action_to_plan") C.planActions += 1;
    if (kind === "add_action_to_plan" || (kind === "reset_action" && DEFINING.has(waitingFor()))) {
      scene.setProposal(null);
      renderAction();
    }
  }
}

function setupControls() {
  for (const b of document.querySelectorAll("button[data-kind]")) b.addEventListener("click", onButton);
  $("stop").addEventListener("click", () => send("stop"));
  $("take-control").addEventListener("click", async () => {
    const res = await Foldtree.post("/api/console/claim", { client: clientId });
    if (!res.ok) $("hint").textContent = res.body.error || "could not take control";
  });
  $("lift").addEventListener("input", () => ($("lift-value").textContent = liftM().toFixed(2)));
  $("lift").addEventListener("change", () => {
    const w = waitingFor();
    if (scene.proposal && C.youControl && ["proposal_decision", "operator_action", "new_plan"].includes(w)) send("set_lift_height", { lift_height_m: liftM() });
  });
  window.addEventListener("keydown", (ev) => {
    if (ev.key === " " || ev.code === "Space") {
      ev.preventDefault(); // never let Space press a focused button: it is STOP
      send("stop");
      return;
    }
    if (ev.target.tagName === "INPUT" && ev.key !== "Enter") return;
    const keys = {
      a: "accept", r: "reject", p: "propose", Enter: "send", x: "reset", d: "add", v: "save", g: "placed",
    };
    const k = ev.key.length === 1 ? ev.key.toLowerCase() : ev.key;
    if (keys[k]) {
      ev.preventDefault();
      press(keys[k]);
    } else if (k === "ArrowUp" || k === "ArrowDown") {
      ev.preventDefault();
      const lift = $("lift");
      lift.value = String(liftM() + (k === "ArrowUp" ? 0.01 : -0.01));
      lift.dispatchEvent(new Event("input"));
      lift.dispatchEvent(new Event("change"));
    } else if (k === "n" && scene.skeleton) {
      const n = scene.skeleton.nodes.length;
      C.chosen = (C.chosen + (ev.shiftKey ? n - 1 : 1)) % n;
      const node = scene.skeleton.nodes[C.chosen];
      scene.pendingPick = scene.pendingPick || null;
      $("hint").textContent = `node ${node.id} chosen: K to use it as the pick or place point`;
    } else if (k === "k" && scene.skeleton && DEFINING.has(waitingFor()) && C.youControl) {
      const node = scene.skeleton.nodes[C.chosen];
      definePoint([node.x, node.y], node);
    } else if (k === "Escape") {
      scene.pendingPick = null;
      scene.draw();
    } else if (k === "t") {
      $("take-control").click();
    }
  });
  window.addEventListener("resize", () => scene.draw());
}

function addDecision(d) {
  const li = document.createElement("li");
  li.value = d.seq;
  const extra = Object.entries(d).filter(([k]) => k !== "kind" && k !== "seq").map(([k, v]) => `${k}=${JSON.stringify(v)}`);
  li.textContent = `${d.kind} ${extra.join(" ")}`;
  const list = $("decisions");
  list.appendChild(li);
  while (list.children.length > 40) list.removeChild(list.firstChild);
  list.scrollTop = list.scrollHeight;
}

setupScene();
setupControls();
updateButtons();
Foldtree.connect(
  "console",
  clientId,
  {
    control: (doc) => {
      C.youControl = doc.you_control;
      C.controllerPresent = doc.controller_present;
      updateButtons();
    },
    prompt: onPrompt,
    camera: (doc) => scene.setCamera(doc),
    skeleton: (doc) => {
      scene.dragNode = null;
      scene.setSkeleton(doc);
    },
    path_preview: (doc) => {
      scene.setPath(doc);
      renderAction();
    },
    proposal: (doc) => {
      scene.setProposal(doc);
      $("lift").value = String(doc.lift_height_m);
      $("lift-value").textContent = doc.lift_height_m.toFixed(2);
      renderAction();
    },
    progress: (doc) => {
      $("progress").value = doc.fraction;
      $("progress-text").textContent = `garment ${doc.garment}, step ${doc.step + 1}: ${doc.phase} ${(doc.fraction * 100).toFixed(0)} %`;
    },
    tally: (doc) => {
      $("tally").textContent = `garments ${doc.garments_done}/${doc.garments_total}; representation accepted ${doc.representation_accepted}/${doc.garments_done}; proposals accepted ${doc.proposals_correct}/${doc.proposals_total}`;
    },
    scale: (doc) => (C.metresPerPx = doc.metres_per_px),
    decision: addDecision,
    decisions: (list) => {
      $("decisions").replaceChildren();
      list.forEach(addDecision);
    },
    run: (doc) => {
      $("prompt").textContent = `run ${doc.status}: ${doc.message}`;
      C.prompt = null;
      updateButtons();
    },
  },
  (up) => {
    $("link-state").textContent = up ? "connected" : "disconnected";
    $("link-state").className = "badge " + (up ? "ok" : "bad");
    document.body.dataset.link = up ? "up" : "down";
  },
);
window.consoleUI = { scene, state: C };
