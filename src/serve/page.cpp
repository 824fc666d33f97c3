// The embedded page and OpenAPI description (page.hpp).
#include "serve/page.hpp"

namespace fmloc::serve {

std::string_view page_html() {
  return R"HTML(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>fmloc serve</title>
<style>
body { font-family: system-ui, sans-serif; margin: 1em; color: #222; display: flex; gap: 1.5em; flex-wrap: wrap; }
svg { border: 1px solid #ddd; background: #fff; }
#current { flex: 1 1 18em; min-width: 0; overflow-wrap: anywhere; }
#current img { max-height: 160px; display: block; margin-bottom: 0.5em; }
.muted { color: #666; }
ul { padding-left: 1.2em; margin: 0.3em 0; }
#legend span { display: inline-block; margin-right: 0.8em; }
#legend i { display: inline-block; width: 0.8em; height: 0.8em; border-radius: 50%; margin-right: 0.3em; }
#search { margin: 0.5em 0; }
#search input { width: 22em; }
circle.hit { fill: none; stroke: #000; stroke-width: 2.5; }
</style></head>
<body>
<div><h2>fmloc serve</h2><svg id="plan" width="640" height="480" viewBox="0 0 640 480"></svg>
<div id="legend"></div><p class="muted" id="status">connecting...</p>
<form id="search"><input id="q" type="search" maxlength="1000" placeholder="where is ...? (a question in words)"
aria-label="search the map in words"> <select id="by" aria-label="rank"><option value="room">rooms</option>
<option value="frame">frames</option></select> <button>search</button></form>
<p class="muted" id="searched"></p><ol id="hits"></ol></div>
<div id="current"><h3>Current frame</h3><p class="muted" id="waiting">no frame yet</p>
<img id="thumb" alt="" hidden><div>trajectory: <b id="trajectory"></b> frame <b id="frame"></b></div>
<div>room: <b id="room"></b></div><div>match: <b id="match"></b></div>
<div>objects:<ul id="objects"></ul></div><div>trajectories:<ul id="trajectories"></ul></div></div>
<script>
"use strict";
const svgNs = "http://www.w3.org/2000/svg";
const plan = document.getElementById("plan");
const palette = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];
const pathColours = ["#0050d0", "#d00070", "#00a060", "#a06000"];
let project = null;
const paths = new Map();  // trajectory id -> {line, points, item}
const found = el("g", {id: "found"});  // the rings around the frames a search found
const thumb = document.getElementById("thumb");
thumb.onerror = () => { thumb.hidden = true; };  // frames from before anyone watched have none
function el(tag, attrs) {
  const e = document.createElementNS(svgNs, tag);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
  return e;
}
function setText(id, text) { document.getElementById(id).textContent = text; }
async function loadMap() {
  const map = await (await fetch("/v1/map", {credentials: "same-origin"})).json();
  const rooms = map.rooms;
  const colour = room => room === null ? "#999" : palette[rooms.indexOf(room) % palette.length];
  const legend = document.getElementById("legend");
  for (const room of rooms) {
    const s = document.createElement("span"), dot = document.createElement("i");
    dot.style.background = colour(room);
    s.append(dot, document.createTextNode(room));
    legend.append(s);
  }
  if (!map.extent) { setText("status", "the map has no poses"); return; }
  const [x0, y0] = map.extent.min, [x1, y1] = map.extent.max, margin = 30;
  const scale = Math.min((640 - 2 * margin) / Math.max(x1 - x0, 1e-9), (480 - 2 * margin) / Math.max(y1 - y0, 1e-9));
  // The extent centred in the plot, one scale for both axes (a corridor stays a line in the middle).
  const ox = (640 - (x1 - x0) * scale) / 2, oy = (480 - (y1 - y0) * scale) / 2;
  project = t => [ox + (t[0] - x0) * scale, 480 - oy - (t[1] - y0) * scale];
  for (const f of map.frames) {
    if (!f.pose) continue;
    const [x, y] = project(f.pose.t);
    const c = el("circle", {cx: x.toFixed(1), cy: y.toFixed(1), r: 3, fill: colour(f.room), class: "ref"});
    const title = el("title", {});
    title.textContent = "reference " + f.name + (f.room === null ? "" : " (" + f.room + ")");
    c.append(title);
    plan.append(c);
  }
  plan.append(found);
}
// The frames the question finds, ringed on the plan: with by=room, each room's best frames.
async function search(event) {
  event.preventDefault();
  const q = document.getElementById("q").value, by = document.getElementById("by").value;
  const answer = await (await fetch("/v1/search?" + new URLSearchParams({q, by}), {credentials: "same-origin"})).json();
  found.replaceChildren();
  document.getElementById("hits").replaceChildren();
  if (answer.error) { setText("searched", answer.error); return; }
  const hits = by === "room" ? answer.rooms.flatMap(r => r.frames) : answer.frames;
  for (const f of hits) {
    if (!f.pose || !project) continue;
    const [x, y] = project(f.pose.t);
    const ring = el("circle", {cx: x.toFixed(1), cy: y.toFixed(1), r: 7, class: "hit"});
    ring.dataset.frame = f.name;
    const title = el("title", {});
    title.textContent = f.name + " (" + f.room + ") " + f.score.toFixed(3);
    ring.append(title);
    found.append(ring);
  }
  setText("searched", hits.length + " frames found for \u201c" + answer.text + "\u201d");
  document.getElementById("hits").replaceChildren(...(by === "room" ? answer.rooms : answer.frames).map(h => {
    const li = document.createElement("li");
    li.textContent = (by === "room" ? h.room : h.name + " (" + h.room + ")") + " " + h.score.toFixed(3);
    return li;
  }));
}
document.getElementById("search").addEventListener("submit",
    e => search(e).catch(err => setText("searched", "cannot search: " + err)));
function onFrame(e) {
  document.getElementById("waiting").hidden = true;
  setText("trajectory", e.trajectory === null ? "(single frame)" : e.trajectory);
  setText("frame", String(e.frame));
  setText("room", e.room);
  const best = e.matches.length ? e.matches[0] : null;
  setText("match", best ? best.reference + " (score " + best.score.toFixed(3) + ")" : "unknown");
  const objects = document.getElementById("objects");
  objects.replaceChildren(...e.objects.map(o => {
    const li = document.createElement("li");
    li.textContent = o.label + " " + o.score.toFixed(3);
    return li;
  }));
  if (e.trajectory !== null) {
    thumb.src = "/v1/trajectories/" + encodeURIComponent(e.trajectory) + "/thumbnail?frame=" + e.frame;
    thumb.hidden = false;
  }
  if (e.trajectory === null || !best || !best.pose || !project) return;
  let p = paths.get(e.trajectory);
  if (!p) {
    const colour = pathColours[paths.size % pathColours.length];
    p = {line: el("polyline", {fill: "none", stroke: colour, "stroke-width": 2, class: "path"}), points: [], colour,
         item: document.createElement("li")};
    p.line.dataset.trajectory = e.trajectory;
    plan.append(p.line);
    document.getElementById("trajectories").append(p.item);
    paths.set(e.trajectory, p);
  }
  const [x, y] = project(best.pose.t);
  p.points.push(x.toFixed(1) + "," + y.toFixed(1));
  p.line.setAttribute("points", p.points.join(" "));
  plan.append(el("circle", {cx: x.toFixed(1), cy: y.toFixed(1), r: 4, fill: p.colour, class: "point"}));
  p.item.textContent = e.trajectory + ": " + p.points.length + " frames, in " + e.room;
}
loadMap().then(() => {
  const events = new EventSource("/v1/events");
  events.onopen = () => setText("status", "live");
  events.onerror = () => setText("status", "disconnected, retrying...");
  events.onmessage = m => onFrame(JSON.parse(m.data));
}).catch(err => setText("status", "cannot load the map: " + err));
</script></body></html>
)HTML";
}

std::string_view openapi_json() {
  return R"JSON({
  "openapi": "3.0.3",
  "info": {"title": "fmloc serve", "version": "1", "description": "Localization of camera frames against one fmloc map (docs/serve.md). Every route but /healthz needs the token: Authorization: Bearer TOKEN, or the cookie GET /?token=TOKEN sets. Errors are {\"error\": \"one line\"}."},
  "components": {
    "securitySchemes": {"bearer": {"type": "http", "scheme": "bearer"}, "cookie": {"type": "apiKey", "in": "cookie", "name": "fmloc_token"}},
    "schemas": {
      "Error": {"type": "object", "properties": {"error": {"type": "string"}}, "required": ["error"]},
      "Pose": {"type": "object", "nullable": true, "properties": {"t": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}, "q": {"type": "array", "description": "x, y, z, w", "items": {"type": "number"}, "minItems": 4, "maxItems": 4}}},
      "Localization": {"type": "object", "properties": {
        "room": {"type": "string"},
        "objects": {"type": "array", "items": {"type": "object", "properties": {"label": {"type": "string"}, "score": {"type": "number"}}}},
        "matches": {"type": "array", "items": {"type": "object", "properties": {"reference": {"type": "string"}, "pose": {"$ref": "#/components/schemas/Pose"}, "score": {"type": "number"}, "s_obj": {"type": "number"}, "s_room": {"type": "number"}}}},
        "frame": {"type": "integer", "description": "trajectories: the frame's index"},
        "seq": {"type": "integer", "description": "trajectories: the seq given"},
        "timings_ms": {"type": "object", "additionalProperties": {"type": "number"}}}},
      "FrameHit": {"type": "object", "properties": {"name": {"type": "string"}, "pose": {"$ref": "#/components/schemas/Pose"}, "room": {"type": "string"}, "score": {"type": "number"}}},
      "SearchResult": {"type": "object", "description": "fmloc search --json's object for the text (docs/formats.md): frames with by=frame, rooms with by=room", "properties": {
        "text": {"type": "string"}, "by": {"type": "string", "enum": ["frame", "room"]},
        "frames": {"type": "array", "items": {"$ref": "#/components/schemas/FrameHit"}},
        "rooms": {"type": "array", "items": {"type": "object", "properties": {"room": {"type": "string"}, "score": {"type": "number"},
          "frames": {"type": "array", "items": {"$ref": "#/components/schemas/FrameHit"}},
          "centroid": {"type": "array", "nullable": true, "items": {"type": "number"}, "minItems": 3, "maxItems": 3}}}}}}
    },
    "responses": {
      "Error": {"description": "an error", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Error"}}}}
    }
  },
  "security": [{"bearer": []}, {"cookie": []}],
  "paths": {
    "/healthz": {"get": {"security": [], "responses": {"200": {"description": "alive"}}}},
    "/v1/localize": {"post": {
      "description": "One frame on its own.",
      "parameters": [
        {"name": "mode", "in": "query", "schema": {"type": "string", "enum": ["semantic", "local", "clip-global"]}},
        {"name": "top_n", "in": "query", "schema": {"type": "integer", "minimum": 1}},
        {"name": "min_score", "in": "query", "schema": {"type": "number"}},
        {"name": "top_k", "in": "query", "schema": {"type": "integer", "minimum": 1}},
        {"name": "theta", "in": "query", "schema": {"type": "number"}},
        {"name": "landmark_rule", "in": "query", "schema": {"type": "string", "enum": ["intersect", "restrict"]}},
        {"name": "landmark_empty", "in": "query", "schema": {"type": "string", "enum": ["fallback", "room", "unknown"]}}],
      "requestBody": {"required": true, "content": {"image/jpeg": {}, "image/png": {}}},
      "responses": {"200": {"description": "the localization", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Localization"}}}},
        "400": {"$ref": "#/components/responses/Error"}, "401": {"$ref": "#/components/responses/Error"}, "413": {"$ref": "#/components/responses/Error"},
        "415": {"$ref": "#/components/responses/Error"}, "422": {"$ref": "#/components/responses/Error"}, "503": {"$ref": "#/components/responses/Error"}}}},
    "/v1/trajectories": {"post": {
      "requestBody": {"content": {"application/json": {"schema": {"type": "object", "properties": {
        "mode": {"type": "string", "enum": ["semantic", "local", "joint", "clip-global"]},
        "filter": {"type": "string", "enum": ["none", "hmm", "hmm-smooth"]},
        "filter_motion_m": {"type": "number", "nullable": true}, "filter_temperature": {"type": "number", "nullable": true}}}}}},
      "responses": {"201": {"description": "created", "content": {"application/json": {"schema": {"type": "object", "properties": {"id": {"type": "string"}}}}}},
        "400": {"$ref": "#/components/responses/Error"}, "503": {"$ref": "#/components/responses/Error"}}}},
    "/v1/trajectories/{id}": {
      "parameters": [{"name": "id", "in": "path", "required": true, "schema": {"type": "string"}}],
      "get": {"responses": {"200": {"description": "the frames so far"}, "404": {"$ref": "#/components/responses/Error"}}},
      "delete": {"responses": {"204": {"description": "ended"}, "404": {"$ref": "#/components/responses/Error"}}}},
    "/v1/trajectories/{id}/frames": {"post": {
      "description": "The next frame, localized online as localize --filter F --online does.",
      "parameters": [{"name": "id", "in": "path", "required": true, "schema": {"type": "string"}},
        {"name": "seq", "in": "query", "schema": {"type": "integer"}, "description": "a repeated seq returns the stored answer and does not feed the frame again"}],
      "requestBody": {"required": true, "content": {"image/jpeg": {}, "image/png": {}}},
      "responses": {"200": {"description": "the localization", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/Localization"}}}},
        "400": {"$ref": "#/components/responses/Error"}, "404": {"$ref": "#/components/responses/Error"}, "413": {"$ref": "#/components/responses/Error"},
        "415": {"$ref": "#/components/responses/Error"}, "422": {"$ref": "#/components/responses/Error"}, "503": {"$ref": "#/components/responses/Error"}}}},
    "/v1/trajectories/{id}/thumbnail": {"get": {"parameters": [{"name": "id", "in": "path", "required": true, "schema": {"type": "string"}}],
      "responses": {"200": {"description": "the last frame, while a viewer watches", "content": {"image/jpeg": {}}}, "404": {"$ref": "#/components/responses/Error"}}}},
    "/v1/map": {"get": {"responses": {"200": {"description": "frames (name, pose, room), rooms and the extent of the poses"}}}},
    "/v1/search": {"get": {
      "description": "The map's frames or rooms ranked by the CLIP cosine of the text, as fmloc search ranks them.",
      "parameters": [
        {"name": "q", "in": "query", "required": true, "schema": {"type": "string", "minLength": 1, "maxLength": 1000}, "description": "the text, one line"},
        {"name": "by", "in": "query", "schema": {"type": "string", "enum": ["frame", "room"]}},
        {"name": "top", "in": "query", "schema": {"type": "integer", "minimum": 1}},
        {"name": "room_frames", "in": "query", "schema": {"type": "integer", "minimum": 1}},
        {"name": "label_scores", "in": "query", "schema": {"type": "string", "enum": ["cosine", "fused"]}}],
      "responses": {"200": {"description": "the ranking", "content": {"application/json": {"schema": {"$ref": "#/components/schemas/SearchResult"}}}},
        "400": {"$ref": "#/components/responses/Error"}, "401": {"$ref": "#/components/responses/Error"}, "503": {"$ref": "#/components/responses/Error"}}}},
    "/v1/frames/{name}/thumbnail": {"get": {"parameters": [{"name": "name", "in": "path", "required": true, "schema": {"type": "string"}}],
      "responses": {"200": {"description": "a JPEG of a reference image inside the reference folder", "content": {"image/jpeg": {}}}, "404": {"$ref": "#/components/responses/Error"}}}},
    "/v1/events": {"get": {"responses": {"200": {"description": "Server-Sent Events: each localization as a Localization with trajectory and frame", "content": {"text/event-stream": {}}},
      "503": {"$ref": "#/components/responses/Error"}}}},
    "/v1/openapi.json": {"get": {"responses": {"200": {"description": "this description"}}}},
    "/metrics": {"get": {"responses": {"200": {"description": "Prometheus text", "content": {"text/plain": {}}}}}}
  }
})JSON";
}

}  // namespace fmloc::serve
