// Shared by the tree viewer and the operator console: the event stream, requests and the
// drawing of the camera image with the skeleton and the action shown. Plain modern JS, no
// build step, no dependencies. Image coordinates are pixels, x right, y down.
"use strict";

const Foldtree = (() => {
  function randomId() {
    const bytes = new Uint8Array(8);
    crypto.getRandomValues(bytes);
    return Array.from(bytes, (b) => b.toString(16).padStart(2, "0")).join("");
  }

  // Opens /events and calls handlers[kind](doc) for every event; onState(bool) on (dis)connect.
  function connect(role, clientId, handlers, onState) {
    const url = `/events?role=${encodeURIComponent(role)}&client=${encodeURIComponent(clientId)}`;
    const source = new EventSource(url);
    const kinds = Object.keys(handlers);
    for (const kind of kinds) {
      source.addEventListener(kind, (ev) => {
        try {
          handlers[kind](JSON.parse(ev.data));
        } catch (err) {
          console.error(`event ${kind}:`, err);
        }
      });
    }
    source.onopen = () => onState && onState(true);
    source.onerror = () => onState && onState(false);
    return source;
  }

  async function post(path, doc) {
    const res = await fetch(path, {
      method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify(doc),
    });
    let body = {};
    try {
      body = await res.json();
    } catch (_) {
      body = {};
    }
    return { status: res.status, ok: res.ok, body };
  }

  // The scene: camera image, skeleton (numbered nodes), the action shown and a pending pick.
  class SceneView {
    constructor(canvas) {
      this.canvas = canvas;
      this.ctx = canvas.getContext("2d");
      this.image = null;
      this.imageSize = null; // [w, h] px
      this.skeleton = null;
      this.proposal = null;
      this.path = null; // the planned gripper path of the proposal (trajectory preview)
      this.pendingPick = null; // {x, y, node}
      this.dragNode = null; // {id, x, y}
      this.scale = 1;
      this.cameraVersion = 0;
    }

    setCamera(doc) {
      this.imageSize = [doc.width, doc.height];
      if (doc.v === this.cameraVersion) return;
      this.cameraVersion = doc.v;
      const img = new Image();
      img.onload = () => {
        this.image = img;
        this.draw();
      };
      img.src = `/api/camera.jpg?v=${doc.v}`;
    }

    setImageUrl(url, size) {
      const img = new Image();
      img.onload = () => {
        this.image = img;
        this.imageSize = size || [img.naturalWidth, img.naturalHeight];
        this.draw();
      };
      img.onerror = () => {
        this.image = null;
        this.draw();
      };
      img.src = url;
    }

    setSkeleton(doc) {
      this.skeleton = doc;
      if (!this.imageSize && doc) this.imageSize = [doc.width, doc.height];
      this.draw();
    }

    setProposal(doc) {
      this.proposal = doc;
      this.draw();
    }

    setPath(doc) {
      this.path = doc;
      this.draw();
    }

    // the preview of the action shown, or null (none yet, or one of an earlier action)
    shownPath() {
      return pathOf(this.proposal, this.path);
    }

    // canvas CSS pixels <-> image pixels
    toImage(ev) {
      const r = this.canvas.getBoundingClientRect();
      const s = this.scale || 1;
      return [(ev.clientX - r.left) / s, (ev.clientY - r.top) / s];
    }

    nodeAt(xy, radiusPx = 14) {
      if (!this.skeleton) return null;
      let best = null;
      let bestD = radiusPx / (this.scale || 1);
      for (const n of this.skeleton.nodes) {
        const d = Math.hypot(n.x - xy[0], n.y - xy[1]);
        if (d <= bestD) {
          best = n;
          bestD = d;
        }
      }
      return best;
    }

    // the screen position (client px) of node `id`, for tests and keyboard users
    nodeClientXY(id) {
      const n = this.skeleton && this.skeleton.nodes.find((m) => m.id === id);
      if (!n) return null;
      const r = this.canvas.getBoundingClientRect();
      return [r.left + n.x * this.scale, r.top + n.y * this.scale];
    }

    fit() {
      const size = this.imageSize || [640, 480];
      const parent = this.canvas.parentElement;
      const box = parent.getBoundingClientRect();
      const byWidth = parent.dataset.fit === "width" || !box.height;
      const s = Math.max(0.1, Math.min(box.width / size[0], byWidth ? 1e9 : box.height / size[1]));
      this.scale = s;
      const dpr = window.devicePixelRatio || 1;
      this.canvas.style.width = `${size[0] * s}px`;
      this.canvas.style.height = `${size[1] * s}px`;
      this.canvas.width = Math.round(size[0] * s * dpr);
      this.canvas.height = Math.round(size[1] * s * dpr);
      this.ctx.setTransform(s * dpr, 0, 0, s * dpr, 0, 0);
    }

    draw() {
      this.fit();
      const ctx = this.ctx;
      const size = this.imageSize || [640, 480];
      ctx.fillStyle = "#222";
      ctx.fillRect(0, 0, size[0], size[1]);
      if (this.image) ctx.drawImage(this.image, 0, 0, size[0], size[1]);
      const px = 1 / (this.scale || 1); // one screen pixel in image px
      const sk = this.skeleton;
      if (sk) {
        ctx.strokeStyle = "#ffd400";
        ctx.lineWidth = 2.5 * px;
        for (const [u, v, path] of sk.edges) {
          ctx.beginPath();
          const pts = path && path.length >= 2 ? path : [[sk.nodes[u].x, sk.nodes[u].y], [sk.nodes[v].x, sk.nodes[v].y]];
          ctx.moveTo(sk.nodes[u].x, sk.nodes[u].y);
          for (const [x, y] of pts) ctx.lineTo(x, y);
          ctx.lineTo(sk.nodes[v].x, sk.nodes[v].y);
          ctx.stroke();
        }
        ctx.font = `${12 * px}px sans-serif`;
        ctx.textAlign = "center";
        ctx.textBaseline = "middle";
        for (const n of sk.nodes) {
          let { x, y } = n;
          if (this.dragNode && this.dragNode.id === n.id) [x, y] = [this.dragNode.x, this.dragNode.y];
          ctx.beginPath();
          ctx.arc(x, y, 9 * px, 0, 2 * Math.PI);
          ctx.fillStyle = n.id < 10 ? "#d32f2f" : "#1565c0";
          ctx.fill();
          ctx.strokeStyle = "white";
          ctx.lineWidth = 1.5 * px;
          ctx.stroke();
          ctx.fillStyle = "white";
          ctx.fillText(String(n.id), x, y + 0.5 * px);
        }
      }
      const p = this.proposal;
      if (p) this.drawAction(p.pick_xy, p.place_xy, p.source === "proposal" ? "#00e676" : "#ff9100", px);
      const path = this.shownPath();
      if (path && path.reachable && path.path_xy.length >= 2) {
        // the tool frame's planned path seen from above (the approach from where the arm is)
        ctx.save();
        ctx.setLineDash([6 * px, 4 * px]);
        ctx.strokeStyle = "#e0f7fa";
        ctx.lineWidth = 2.5 * px;
        ctx.beginPath();
        path.path_xy.forEach(([x, y], i) => (i === 0 ? ctx.moveTo(x, y) : ctx.lineTo(x, y)));
        ctx.stroke();
        ctx.restore();
      }
      if (this.pendingPick) {
        ctx.beginPath();
        ctx.arc(this.pendingPick.x, this.pendingPick.y, 13 * px, 0, 2 * Math.PI);
        ctx.strokeStyle = "#ff9100";
        ctx.lineWidth = 3 * px;
        ctx.stroke();
      }
    }

    drawAction(a, b, colour, px) {
      const ctx = this.ctx;
      ctx.strokeStyle = colour;
      ctx.fillStyle = colour;
      ctx.lineWidth = 4 * px;
      ctx.beginPath();
      ctx.moveTo(a[0], a[1]);
      ctx.lineTo(b[0], b[1]);
      ctx.stroke();
      const ang = Math.atan2(b[1] - a[1], b[0] - a[0]);
      const head = 16 * px;
      ctx.beginPath();
      ctx.moveTo(b[0], b[1]);
      ctx.lineTo(b[0] - head * Math.cos(ang - 0.4), b[1] - head * Math.sin(ang - 0.4));
      ctx.lineTo(b[0] - head * Math.cos(ang + 0.4), b[1] - head * Math.sin(ang + 0.4));
      ctx.closePath();
      ctx.fill();
      ctx.beginPath();
      ctx.arc(a[0], a[1], 7 * px, 0, 2 * Math.PI);
      ctx.fill();
    }
  }

  // Whether ``path`` (a trajectory preview) belongs to the action ``proposal`` shows.
  function pathOf(proposal, path) {
    if (!proposal || !path) return null;
    const near = (a, b) => Math.abs(a[0] - b[0]) < 0.5 && Math.abs(a[1] - b[1]) < 0.5;
    const same =
      path.garment === proposal.garment &&
      path.step === proposal.step &&
      near(path.pick_xy, proposal.pick_xy) &&
      near(path.place_xy, proposal.place_xy) &&
      Math.abs(path.lift_height_m - proposal.lift_height_m) < 1e-6;
    return same ? path : null;
  }

  // The gripper path seen from the side: the planner's path (distance along pick -> place
  // [m] from the image distance and the camera's scale, height above the table [m]), or,
  // until the planner has answered, a dashed sketch of pick, lift height and place.
  function drawSideView(canvas, proposal, metresPerPx, path) {
    const ctx = canvas.getContext("2d");
    const w = canvas.width;
    const h = canvas.height;
    ctx.clearRect(0, 0, w, h);
    ctx.fillStyle = "#f5f5f5";
    ctx.fillRect(0, 0, w, h);
    ctx.strokeStyle = "#888";
    ctx.beginPath();
    ctx.moveTo(10, h - 14);
    ctx.lineTo(w - 10, h - 14);
    ctx.stroke();
    canvas.dataset.path = "none";
    if (!proposal) return;
    const mpp = metresPerPx || 0.001;
    const ux = proposal.place_xy[0] - proposal.pick_xy[0];
    const uy = proposal.place_xy[1] - proposal.pick_xy[1];
    const dPx = Math.hypot(ux, uy) || 1;
    const dM = dPx * mpp;
    const lift = proposal.lift_height_m;
    const shown = pathOf(proposal, path);
    // points (along [m], up [m]): the planned path, or the sketch
    let pts;
    if (shown && shown.reachable) {
      // the fold from the descent to the pick on (the approach from where the arm waits is
      // drawn from above only)
      pts = shown.path_xy
        .map(([x, y], i) => [
          (((x - proposal.pick_xy[0]) * ux + (y - proposal.pick_xy[1]) * uy) / dPx) * mpp,
          shown.height_m[i],
          (shown.phases || [])[i],
        ])
        .filter((p) => p[2] !== "approach");
    } else {
      pts = Array.from({ length: 41 }, (_, i) => [(i / 40) * dM, Math.sin((Math.PI * i) / 40) * lift]);
    }
    const xs = pts.map((p) => p[0]).concat([0, dM]);
    const top = Math.max(0.05, ...pts.map((p) => p[1]));
    const xmin = Math.min(...xs);
    const span = Math.max(Math.max(...xs) - xmin, 0.05);
    const s = Math.min((w - 40) / span, (h - 34) / top);
    const x0 = 20;
    const y0 = h - 14;
    const X = (m) => x0 + (m - xmin) * s;
    const Y = (m) => y0 - Math.max(0, m) * s;
    // pick and place on the table
    ctx.fillStyle = "#333";
    for (const m of [0, dM]) {
      ctx.beginPath();
      ctx.arc(X(m), y0, 4, 0, 2 * Math.PI);
      ctx.fill();
    }
    ctx.strokeStyle = proposal.source === "proposal" ? "#00a152" : "#e65100";
    ctx.lineWidth = 3;
    ctx.setLineDash(shown && shown.reachable ? [] : [5, 4]);
    ctx.beginPath();
    pts.forEach(([a, b], i) => (i === 0 ? ctx.moveTo(X(a), Y(b)) : ctx.lineTo(X(a), Y(b))));
    ctx.stroke();
    ctx.setLineDash([]);
    ctx.font = "12px sans-serif";
    let label;
    if (shown && shown.reachable) {
      const peak = Math.max(...pts.map((p) => p[1]));
      label = `planned (${shown.arm} arm): ${(dM * 100).toFixed(0)} cm, top ${(peak * 100).toFixed(0)} cm, ${shown.duration_s.toFixed(1)} s`;
      canvas.dataset.path = "planned";
    } else if (shown) {
      ctx.fillStyle = "#c62828";
      label = `not reachable: ${shown.reason}`.slice(0, 60);
      canvas.dataset.path = "unreachable";
    } else {
      label = `sketch: ${(dM * 100).toFixed(0)} cm, lift ${(lift * 100).toFixed(0)} cm (planning\u2026)`;
      canvas.dataset.path = "sketch";
    }
    ctx.fillText(label, x0, 14);
  }

  return { randomId, connect, post, SceneView, drawSideView };
})();
