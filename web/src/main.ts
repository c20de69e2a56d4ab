/**
 * The viewer page: plays a bake (scrub, speed) or shows a live simulation
 * (pause, step, reset, parameters, the mouse spring). Frames come from a
 * Web Worker that keeps only the newest; this thread draws at most one
 * frame per animation frame.
 */

import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import "./style.css";
import { GrowableArrays, GrowableIndices } from "./buffers";
import { colorModes, includeFor, Painter, parseMode, sizesOf, type AttributeInfo, type Legend } from "./coloring";
import { cssGradient } from "./colormap";
import { decodeFrame, decodeTopology, idAt, indexOfId, MAX_PARTICLES, springIndices, toXYZ, type Frame } from "./frame";
import { dragTarget, pickParticle, project, type Vec3 } from "./picking";
import { parseRamps, type Ramps } from "./ramps";
import { moves, placeAt, shapeObject, type ColliderInfo } from "./shapes";
import { socketUrl, tokenOf, withToken } from "./token";
import type { FromWorker, ToWorker } from "./worker";

interface SetInfo {
  name: string;
  start: number;
  count: number;
  particle_radius: number | null;
}

interface Param {
  key: string;
  label: string;
  unit: string;
  kind: "number" | "vector" | "choice";
  value: number | number[] | string;
  min?: number;
  max?: number;
  choices?: string[];
}

interface Info {
  mode: "bake" | "live";
  title: string;
  dim: number;
  n: number;
  fps: number;
  frames?: number;
  times?: number[];
  sets: SetInfo[];
  springs: number;
  velocities: boolean;
  attributes?: AttributeInfo[];
  /** (bake) the particles of each frame */
  particles?: number[];
  colliders: ColliderInfo[];
  parameters?: Param[];
  running?: boolean;
  /** colour and size over normalised age, where set */
  ramps?: unknown;
}

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;

/** Test and measurement hooks (read by the end-to-end tests). */
const hooks = {
  ready: false,
  mode: "",
  frameIndex: -1,
  time: NaN,
  received: 0,
  drawn: 0,
  receivedPerSecond: 0,
  drawnPerSecond: 0,
  /** Particles drawn (the draw range), the buffers' capacity and how often they grew. */
  particles: 0,
  capacity: 0,
  reallocations: 0,
  /** Springs drawn (those with both ends alive). */
  springs: 0,
  /** The colour mode (the value of the panel's menu). */
  colorBy: "",
  /** The ramps drawn with (rows [a, value...]; none: {}). */
  ramps: {} as Ramps,
  /** Pixel position (CSS px, origin top left of the canvas) of particle i. */
  screen: (_i: number): [number, number] | null => null,
  /** The id, colour (RGB in [0, 1]) and point size (m) of the particle drawn i-th. */
  id: (_i: number): number => -1,
  tint: (_i: number): number[] => [],
  size: (_i: number): number => NaN,
  /** The index drawn of the particle of id `id` (−1: not in this frame). */
  indexOf: (_id: number): number => -1,
  /** The id the mouse spring holds (−1: none). */
  grabbed: -1,
  /** The types of the colliders drawn, in the scene's order. */
  colliders: [] as string[],
  error: "",
};
(window as unknown as { __motes: typeof hooks }).__motes = hooks;

function showError(message: string, stay = false): void {
  hooks.error = message;
  const el = $("error");
  el.textContent = message;
  el.hidden = false;
  if (!stay) window.setTimeout(() => {
    if (hooks.error === message) el.hidden = true;
  }, 6000);
}

function hasWebGL2(): boolean {
  try {
    return !!document.createElement("canvas").getContext("webgl2");
  } catch {
    return false;
  }
}

const POINT_VERTEX = /* glsl */ `
  attribute float size;
  attribute vec3 tint;
  varying vec3 vTint;
  uniform float scale;
  uniform bool ortho;
  void main() {
    vTint = tint;
    vec4 mv = modelViewMatrix * vec4(position, 1.0);
    gl_Position = projectionMatrix * mv;
    float px = ortho ? size * scale : size * scale / -mv.z;
    gl_PointSize = clamp(px, 2.0, 64.0);
  }`;

const POINT_FRAGMENT = /* glsl */ `
  varying vec3 vTint;
  void main() {
    vec2 c = gl_PointCoord - 0.5;
    if (dot(c, c) > 0.25) discard;
    gl_FragColor = vec4(vTint, 1.0);
  }`;

async function main(): Promise<void> {
  if (!hasWebGL2()) {
    $("nowebgl").hidden = false;
    $("controls").hidden = true;
    $("legend").hidden = true;
    hooks.error = "no WebGL2";
    return;
  }
  const token = tokenOf(location.search);
  const api = (path: string) => withToken(path, document.baseURI, token);
  const infoResponse = await fetch(api("api/info"));
  if (!infoResponse.ok) {
    // a refused token or host: say why instead of a blank page
    showError(`the server refused the page (HTTP ${infoResponse.status}): ${(await infoResponse.text()).trim()}`, true);
    return;
  }
  const info: Info = await infoResponse.json();
  let topology = decodeTopology(await (await fetch(api("api/topology"))).arrayBuffer());
  hooks.mode = info.mode;
  $("title").textContent = info.title;
  document.title = `motes · ${info.title}`;
  const dim = info.dim;
  let attributes: AttributeInfo[] = info.attributes ?? [];
  let ramps: Ramps = {};
  try {
    ramps = parseRamps(info.ramps);
  } catch (e) {
    showError(`the ramps are not drawn: ${e}`);
  }
  hooks.ramps = ramps;

  // -- scene ---------------------------------------------------------------
  const canvas = $<HTMLCanvasElement>("view");
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x15171c);
  // positions, colours and sizes of the particles of a frame: buffers that
  // grow geometrically; the first n are drawn (drawRange)
  const buffers = new GrowableArrays([3, 3, 1]);
  let xyz = new Float32Array(0);
  let tint = new Float32Array(0);
  let sizes = new Float32Array(0);
  let setScratch = new Int32Array(0);
  let ageScratch = new Float32Array(0);
  const geometry = new THREE.BufferGeometry();
  let positionAttr = new THREE.BufferAttribute(xyz, 3);
  let tintAttr = positionAttr;
  let sizeAttr = positionAttr;
  const material = new THREE.ShaderMaterial({
    vertexShader: POINT_VERTEX,
    fragmentShader: POINT_FRAGMENT,
    uniforms: { scale: { value: 1 }, ortho: { value: dim === 2 } },
  });
  const points = new THREE.Points(geometry, material);
  points.frustumCulled = false;
  scene.add(points);

  // springs: index pairs into the particles of the frame, of those whose
  // two ends are alive in it (the topology names the ends by id)
  const springIndex = new GrowableIndices();
  const lineGeometry = new THREE.BufferGeometry();
  let lineIndex = new THREE.BufferAttribute(springIndex.array, 1);
  lineGeometry.setDrawRange(0, 0);
  let lines: THREE.LineSegments | null = null;
  let springIds: Uint32Array | null = null; // the ids the spring indices were found for
  let springN = -1;

  /** Takes the springs of `topology`: room for their indices, the lines
   * object once there are springs, and a relink at the next frame. */
  function useTopology(): void {
    if (springIndex.ensure(2 * topology.m) || !lineGeometry.getIndex()) {
      lineIndex = new THREE.BufferAttribute(springIndex.array, 1).setUsage(THREE.DynamicDrawUsage);
      lineGeometry.setIndex(lineIndex);
    }
    if (topology.m && !lines) {
      lines = new THREE.LineSegments(lineGeometry, new THREE.LineBasicMaterial({ color: 0x8899aa, transparent: true, opacity: 0.6 }));
      lines.frustumCulled = false;
      scene.add(lines);
    }
    springN = -1; // find the springs again in the next frame
  }
  useTopology();

  /** Fetches the springs again (live: user code added some). */
  async function refetchTopology(): Promise<void> {
    try {
      topology = decodeTopology(await (await fetch(api("api/topology"))).arrayBuffer());
      useTopology();
      if (last) relink(last);
    } catch (e) {
      showError(`the springs could not be read: ${e}`);
    }
  }

  function grow(n: number): void {
    if (!buffers.ensure(n)) return;
    [xyz, tint, sizes] = buffers.arrays;
    setScratch = new Int32Array(buffers.capacity);
    ageScratch = new Float32Array(buffers.capacity);
    geometry.dispose(); // the old buffers' GPU memory
    lineGeometry.dispose();
    positionAttr = new THREE.BufferAttribute(xyz, 3).setUsage(THREE.DynamicDrawUsage);
    tintAttr = new THREE.BufferAttribute(tint, 3).setUsage(THREE.DynamicDrawUsage);
    sizeAttr = new THREE.BufferAttribute(sizes, 1).setUsage(THREE.DynamicDrawUsage);
    geometry.setAttribute("position", positionAttr);
    geometry.setAttribute("tint", tintAttr);
    geometry.setAttribute("size", sizeAttr);
    lineGeometry.setAttribute("position", positionAttr);
    hooks.capacity = buffers.capacity;
    hooks.reallocations = buffers.reallocations;
  }
  grow(Math.min(Math.max(Number(info.n) || 1, 1), MAX_PARTICLES)); // the first frame's count, as the server said

  /** Marks the first `count` values of `attr` to be uploaded (not the whole capacity). */
  function upload(attr: THREE.BufferAttribute, count: number): void {
    attr.clearUpdateRanges();
    attr.addUpdateRange(0, count);
    attr.needsUpdate = true;
  }

  const mouseLine = new THREE.Line(
    new THREE.BufferGeometry().setAttribute("position", new THREE.BufferAttribute(new Float32Array(6), 3)),
    new THREE.LineBasicMaterial({ color: 0xffcc33 }),
  );
  mouseLine.visible = false;
  mouseLine.frustumCulled = false;
  scene.add(mouseLine);

  // -- cameras ---------------------------------------------------------------
  let camera: THREE.PerspectiveCamera | THREE.OrthographicCamera;
  if (dim === 3) camera = new THREE.PerspectiveCamera(45, 1, 1e-3, 1e4);
  else camera = new THREE.OrthographicCamera(-1, 1, 1, -1, -1e4, 1e4);
  const controls = new OrbitControls(camera, canvas);
  if (dim === 2) {
    controls.enableRotate = false;
    controls.screenSpacePanning = true;
    controls.mouseButtons = { LEFT: THREE.MOUSE.PAN, MIDDLE: THREE.MOUSE.DOLLY, RIGHT: THREE.MOUSE.PAN };
  }
  let fitted = false;
  let extent = 1;

  function resize(): void {
    const w = canvas.clientWidth;
    const h = canvas.clientHeight;
    renderer.setSize(w, h, false);
    if (camera instanceof THREE.PerspectiveCamera) {
      camera.aspect = w / h;
      material.uniforms.scale.value = (h * renderer.getPixelRatio()) / (2 * Math.tan((camera.fov * Math.PI) / 360));
    } else {
      const half = (camera.top - camera.bottom) / 2;
      camera.left = -half * (w / h);
      camera.right = half * (w / h);
      material.uniforms.scale.value = (h * renderer.getPixelRatio() * camera.zoom) / (camera.top - camera.bottom);
    }
    camera.updateProjectionMatrix();
  }
  window.addEventListener("resize", resize);

  // the camera frames the particles of the first frame that has some, and
  // widens as they spread (a fountain starts as a point) until the user
  // moves it
  const fittedBox = new THREE.Box3();
  let autoFit = true;
  controls.addEventListener("start", () => {
    autoFit = false;
  });

  function boxOf(n: number): THREE.Box3 {
    const box = new THREE.Box3();
    const p = new THREE.Vector3();
    for (let i = 0; i < n; i++) box.expandByPoint(p.set(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]));
    return box;
  }

  function fit(box: THREE.Box3): void {
    const center = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    extent = Math.max(size.x, size.y, size.z, 1e-3);
    const radius = 0.5 * Math.hypot(size.x, size.y, size.z) || 1;
    if (camera instanceof THREE.PerspectiveCamera) {
      camera.position.set(center.x + 0.6 * radius, center.y + 0.8 * radius, center.z + 2.6 * radius);
      camera.near = radius / 1000;
      camera.far = radius * 1000;
    } else {
      const half = 0.6 * Math.max(size.x, size.y, 1e-3);
      camera.top = half;
      camera.bottom = -half;
      camera.position.set(center.x, center.y, 10);
    }
    controls.target.copy(center);
    controls.update();
    if (!fitted) addColliders(center, radius);
    resize();
  }

  /** Frames the first `n` particles: the first time, or when they left the box framed. */
  function frameParticles(n: number): void {
    if (n === 0 || (fitted && !autoFit)) return;
    const box = boxOf(n);
    if (fitted && fittedBox.containsBox(box)) return;
    fittedBox.union(box);
    // leave room to spread into, so that a growing cloud refits only now and then
    if (fitted) fittedBox.expandByScalar(0.25 * Math.max(...fittedBox.getSize(new THREE.Vector3()).toArray()));
    fit(fittedBox);
    fitted = true;
  }

  /** The colliders that move, drawn where they are at each frame's time. */
  const moving: { object: THREE.Object3D; c: ColliderInfo; p0: THREE.Vector3; q0: THREE.Quaternion }[] = [];
  function moveColliders(t: number): void {
    for (const m of moving) placeAt(m.object, m.c, m.p0, m.q0, t);
  }

  function addColliders(center: THREE.Vector3, radius: number): void {
    for (const c of info.colliders) {
      if (c.type !== "plane") {
        const o = shapeObject(c, dim);
        if (o) {
          scene.add(o);
          hooks.colliders.push(c.type);
          if (moves(c)) moving.push({ object: o, c, p0: o.position.clone(), q0: o.quaternion.clone() });
        }
        continue;
      }
      if (!c.point || !c.normal) continue;
      hooks.colliders.push(c.type);
      const p = new THREE.Vector3(c.point[0], c.point[1], c.point[2] ?? 0);
      const nrm = new THREE.Vector3(c.normal[0], c.normal[1], c.normal[2] ?? 0).normalize();
      const foot = center.clone().sub(nrm.clone().multiplyScalar(center.clone().sub(p).dot(nrm)));
      if (dim === 3) {
        const quad = new THREE.Mesh(
          new THREE.PlaneGeometry(4 * radius, 4 * radius),
          new THREE.MeshBasicMaterial({ color: 0x6fa8dc, transparent: true, opacity: 0.18, side: THREE.DoubleSide, depthWrite: false }),
        );
        quad.position.copy(foot);
        quad.quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, 1), nrm);
        scene.add(quad);
        if (moves(c)) moving.push({ object: quad, c, p0: quad.position.clone(), q0: quad.quaternion.clone() });
      } else {
        const along = new THREE.Vector3(-nrm.y, nrm.x, 0).multiplyScalar(2 * radius);
        const g = new THREE.BufferGeometry().setFromPoints([foot.clone().sub(along), foot.clone().add(along)]);
        const line = new THREE.Line(g, new THREE.LineBasicMaterial({ color: 0x6fa8dc }));
        scene.add(line);
        if (moves(c)) moving.push({ object: line, c, p0: line.position.clone(), q0: line.quaternion.clone() });
      }
    }
  }

  // -- colour ----------------------------------------------------------------
  const colorBy = $<HTMLSelectElement>("colorby");
  let painter = new Painter({ kind: "constant" }, info.sets, ramps);
  let modeValue = "";
  let last: Frame | null = null;

  function fillModes(): void {
    const current = colorBy.value;
    colorBy.innerHTML = "";
    const modes = colorModes(info.velocities, dim, attributes, ramps);
    for (const [value, label] of modes) colorBy.add(new Option(label, value));
    const values = modes.map((m) => m[0]);
    const preferred = ["ramp", "age"].find((v) => values.includes(v)) ?? values[0];
    colorBy.value = values.includes(current) ? current : preferred;
    if (colorBy.value !== modeValue) choose();
  }
  colorBy.onchange = () => choose();

  /** Takes the mode of the menu: a new painter, and frames carrying what it needs. */
  function choose(): void {
    modeValue = colorBy.value;
    painter = new Painter(parseMode(modeValue), info.sets, ramps);
    hooks.colorBy = modeValue;
    const wanted = includeFor(painter.mode, attributes, ramps);
    include = { type: "include", velocities: false, speed: wanted.speed, attributes: wanted.attributes };
    if (info.mode === "live") send({ type: "send", message: include });
    else if (requested >= 0) request(requested, true);
    if (last) recolor(last); // with what it carries; the next frame carries the rest
  }

  function legend(l: Legend): void {
    const bar = l.kind === "bar";
    $("bar").hidden = !bar;
    $("ticks").hidden = !bar;
    $("swatches").innerHTML = "";
    $("note").textContent = l.kind === "none" ? l.note : bar && l.label ? l.label : "";
    if (l.kind === "bar") {
      $("bar").style.background = l.gradient ?? cssGradient();
      $("lo").textContent = `${l.lo.toPrecision(3)}${l.unit ? ` ${l.unit}` : ""}`;
      $("hi").textContent = `${l.hi.toPrecision(3)}${l.unit ? ` ${l.unit}` : ""}`;
    } else if (l.kind === "swatches") {
      for (const item of l.items) {
        const span = document.createElement("span");
        const swatch = document.createElement("i");
        const [r, g, b] = item.rgb.map((x) => Math.round(255 * x));
        swatch.style.background = `rgb(${r}, ${g}, ${b})`;
        span.append(swatch, item.name); // a set's name as text, never as HTML
        $("swatches").appendChild(span);
      }
    }
  }

  function recolor(frame: Frame): void {
    legend(painter.paint(frame, tint));
    upload(tintAttr, 3 * frame.n);
  }

  // -- frames ----------------------------------------------------------------
  const worker = new Worker(new URL("./worker.ts", import.meta.url), { type: "module" });
  const send = (m: ToWorker) => worker.postMessage(m);
  let include = { type: "include", velocities: false, speed: false, attributes: [] as string[] };
  let drawnCount = 0;
  let receivedCount = 0;
  let fresh = false;

  /** Finds the springs of `frame` whose ends are alive, when its ids differ from the last frame's. */
  function relink(frame: Frame): void {
    if (!topology.m) return;
    const ids = frame.idWords;
    const same =
      frame.n === springN &&
      (ids === null ? springIds === null : springIds !== null && springIds.length === ids.length && springIds.every((w, i) => w === ids[i]));
    if (same) return;
    const count = springIndices(frame, topology, springIndex.array);
    springIds = ids ? ids.slice() : null;
    springN = frame.n;
    lineIndex.clearUpdateRanges();
    lineIndex.addUpdateRange(0, count);
    lineIndex.needsUpdate = true;
    lineGeometry.setDrawRange(0, count);
    hooks.springs = count / 2;
  }

  function show(frame: Frame): void {
    if (frame.dim !== dim) {
      showError(`frame in ${frame.dim}-D, expected ${dim}-D`);
      return;
    }
    const n = frame.n;
    grow(n);
    toXYZ(frame.positions, dim, xyz);
    upload(positionAttr, 3 * n);
    frameParticles(n);
    sizesOf(frame, info.sets, extent / 150, setScratch, sizes, ramps.size, ageScratch);
    upload(sizeAttr, n);
    geometry.setDrawRange(0, n);
    relink(frame);
    moveColliders(frame.time);
    last = frame;
    fresh = true;
    recolor(frame);
    hooks.particles = n;
    hooks.frameIndex = frame.index;
    hooks.time = frame.time;
    const total = info.frames ? ` / ${info.frames - 1}` : "";
    $("readout").textContent = `frame ${frame.index}${total} · t = ${frame.time.toFixed(3)} s · ${n.toLocaleString("en")} particles`;
    canvas.dataset.particles = String(n);
    if (info.mode === "bake") $<HTMLInputElement>("timeline").value = String(frame.index);
    if (grabbedId >= 0 && indexOfId(frame, grabbedId) < 0) endGrab(); // it died
    hooks.ready = true;
  }

  worker.onmessage = (event: MessageEvent<FromWorker>) => {
    const m = event.data;
    if (m.type === "frame") {
      try {
        show(decodeFrame(m.buffer));
        receivedCount = m.received;
        hooks.received = m.received;
      } catch (e) {
        showError(String(e));
      }
    } else if (m.type === "message") {
      const data = m.data as { type?: string; message?: string; running?: boolean; id?: number; attributes?: unknown };
      if (data.type === "error") showError(String(data.message ?? "error"));
      if (data.type === "state" && typeof data.running === "boolean") setRunning(data.running);
      if (data.type === "released" && data.id === grabbedId) {
        endGrab();
        showError(String(data.message ?? "released"));
      }
      if (data.type === "topology") void refetchTopology();
      if (data.type === "attributes" && Array.isArray(data.attributes)) {
        attributes = data.attributes.filter(
          (a): a is AttributeInfo => typeof a?.name === "string" && Number.isInteger(a?.width),
        );
        fillModes();
      }
    } else if (m.type === "status" && m.connected) {
      send({ type: "send", message: include }); // what this page's frames must carry
      // springs added between the page's first fetch and this connection
      // were announced before it: fetch them again
      if (info.mode === "live") void refetchTopology();
    } else if (m.type === "status" && !m.connected) {
      showError(`disconnected from the server: ${m.reason ?? ""}`);
    }
  };

  // -- playback (bake) ---------------------------------------------------------
  const play = $<HTMLButtonElement>("play");
  const timeline = $<HTMLInputElement>("timeline");
  const speed = $<HTMLSelectElement>("speed");
  let playing = false;
  let clock = 0;
  let requested = -1;
  const times = info.times ?? [];

  function request(index: number, again = false): void {
    if (index !== requested || again) {
      requested = index;
      const url = new URL(api(`api/frames/${index}`));
      url.searchParams.set("velocities", "0");
      if (include.speed) url.searchParams.set("speed", "1");
      if (include.attributes.length) url.searchParams.set("attributes", include.attributes.join(","));
      send({ type: "fetch", url: url.href });
    }
  }
  function frameAt(t: number): number {
    let lo = 0;
    let hi = times.length - 1;
    while (lo < hi) {
      const mid = (lo + hi + 1) >> 1;
      if (times[mid] <= t) lo = mid;
      else hi = mid - 1;
    }
    return lo;
  }
  let running = false;
  function setRunning(on: boolean): void {
    running = on;
    play.textContent = on ? "pause" : "play";
  }

  if (info.mode === "bake") {
    timeline.max = String(Math.max(0, times.length - 1));
    timeline.oninput = () => {
      const i = Number(timeline.value);
      clock = times[i];
      request(i);
    };
    play.onclick = () => {
      playing = !playing;
      play.textContent = playing ? "pause" : "play";
      if (playing && clock >= times[times.length - 1]) clock = 0;
    };
    fillModes();
    request(0);
  } else {
    timeline.hidden = true;
    $("speedbox").hidden = true;
    $("step").hidden = false;
    $("reset").hidden = false;
    setRunning(info.running ?? true);
    play.onclick = () => {
      send({ type: "send", message: { type: running ? "pause" : "play" } });
      setRunning(!running);
    };
    $("step").onclick = () => send({ type: "send", message: { type: "step" } });
    $("reset").onclick = () => send({ type: "send", message: { type: "reset" } });
    buildParams(info.parameters ?? []);
    send({ type: "connect", url: socketUrl("ws", document.baseURI, token) });
    fillModes(); // its include goes out again when the socket opens
  }

  function buildParams(params: Param[]): void {
    const form = $<HTMLFormElement>("params");
    if (!params.length) return;
    form.hidden = false;
    form.onsubmit = (e) => e.preventDefault();
    for (const p of params) {
      const label = document.createElement("label");
      label.textContent = `${p.label}${p.unit ? ` (${p.unit})` : ""}`;
      let input: HTMLInputElement | HTMLSelectElement;
      if (p.kind === "choice") {
        const sel = document.createElement("select");
        for (const c of p.choices ?? []) sel.add(new Option(c, c, false, c === p.value));
        input = sel;
      } else {
        const inp = document.createElement("input");
        inp.type = "text";
        inp.value = Array.isArray(p.value) ? p.value.join(", ") : String(p.value);
        input = inp;
      }
      input.dataset.key = p.key;
      input.onchange = () => {
        let value: unknown = input.value;
        if (p.kind === "number") value = Number(input.value);
        if (p.kind === "vector") value = input.value.split(/[\s,]+/).filter(Boolean).map(Number);
        send({ type: "send", message: { type: "set", key: p.key, value } });
      };
      label.appendChild(input);
      form.appendChild(label);
    }
  }

  // -- the mouse spring (live) -------------------------------------------------
  let grabbedId = -1; // the mouse spring holds a particle by id: indices change
  let grabPoint: Vec3 = [0, 0, 0];
  let pendingDrag: Vec3 | null = null;
  let pointer = -1;
  const raycaster = new THREE.Raycaster();

  function viewProj(): THREE.Matrix4 {
    camera.updateMatrixWorld();
    return new THREE.Matrix4().multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse);
  }
  hooks.screen = (i: number) => {
    if (!last || !(i >= 0 && i < last.n)) return null;
    const rect = canvas.getBoundingClientRect();
    const s = project([xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]], viewProj().elements, rect.width, rect.height);
    return s ? [s[0], s[1]] : null;
  };
  hooks.id = (i: number) => (last && i >= 0 && i < last.n ? idAt(last, i) : -1);
  hooks.indexOf = (id: number) => (last ? indexOfId(last, id) : -1);
  hooks.tint = (i: number) => (last && i >= 0 && i < last.n ? Array.from(tint.subarray(3 * i, 3 * i + 3)) : []);
  hooks.size = (i: number) => (last && i >= 0 && i < last.n ? sizes[i] : NaN);
  const dimPoint = (p: Vec3) => (dim === 3 ? p : [p[0], p[1]]);

  function cursorTarget(event: PointerEvent): Vec3 | null {
    const rect = canvas.getBoundingClientRect();
    const ndc = new THREE.Vector2(
      ((event.clientX - rect.left) / rect.width) * 2 - 1,
      -((event.clientY - rect.top) / rect.height) * 2 + 1,
    );
    raycaster.setFromCamera(ndc, camera);
    const o = raycaster.ray.origin;
    const d = raycaster.ray.direction;
    const v = camera.getWorldDirection(new THREE.Vector3());
    const t = dragTarget([o.x, o.y, o.z], [d.x, d.y, d.z], grabPoint, [v.x, v.y, v.z]);
    return t && dim === 2 ? [t[0], t[1], 0] : t;
  }

  /** Ends a drag on this side (the server released the spring, or will). */
  function endGrab(): void {
    grabbedId = -1;
    hooks.grabbed = -1;
    pendingDrag = null;
    mouseLine.visible = false;
    controls.enabled = true;
    if (pointer >= 0 && canvas.hasPointerCapture(pointer)) canvas.releasePointerCapture(pointer);
    pointer = -1;
  }

  if (info.mode === "live") {
    canvas.addEventListener("pointerdown", (event) => {
      if (event.button !== 0 || !last) return;
      const rect = canvas.getBoundingClientRect();
      const i = pickParticle(xyz, viewProj().elements, rect.width, rect.height, event.clientX - rect.left, event.clientY - rect.top, 10, last.n);
      if (i < 0) return;
      grabbedId = idAt(last, i);
      hooks.grabbed = grabbedId;
      autoFit = false; // the view holds still under the user's hand
      grabPoint = [xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]];
      controls.enabled = false;
      pointer = event.pointerId;
      canvas.setPointerCapture(event.pointerId);
      send({ type: "send", message: { type: "grab", id: grabbedId, point: dimPoint(grabPoint) } });
      event.preventDefault();
    });
    canvas.addEventListener("pointermove", (event) => {
      if (grabbedId < 0) return;
      const t = cursorTarget(event);
      if (t) pendingDrag = t;
    });
    const release = () => {
      if (grabbedId < 0) return;
      endGrab();
      send({ type: "send", message: { type: "release" } });
    };
    canvas.addEventListener("pointerup", release);
    canvas.addEventListener("pointercancel", release);
  }

  // -- the loop ----------------------------------------------------------------
  let lastTick = performance.now();
  let rateStart = lastTick;
  let rateDrawn = 0;
  let rateReceived = 0;
  function tick(now: number): void {
    const wall = (now - lastTick) / 1000;
    lastTick = now;
    if (info.mode === "bake" && playing && times.length) {
      clock += wall * Number(speed.value);
      if (clock > times[times.length - 1]) clock = 0;
      request(frameAt(clock));
    }
    if (info.mode === "live") {
      send({ type: "want" });
      const k = last && grabbedId >= 0 ? indexOfId(last, grabbedId) : -1;
      if (k >= 0 && pendingDrag) {
        send({ type: "send", message: { type: "drag", point: dimPoint(pendingDrag) } });
        const a = mouseLine.geometry.getAttribute("position") as THREE.BufferAttribute;
        a.setXYZ(0, xyz[3 * k], xyz[3 * k + 1], xyz[3 * k + 2]);
        a.setXYZ(1, pendingDrag[0], pendingDrag[1], pendingDrag[2]);
        a.needsUpdate = true;
        mouseLine.visible = true;
        pendingDrag = null;
      }
    }
    controls.update();
    renderer.render(scene, camera);
    if (fresh) {
      drawnCount++; // a new frame reached the screen
      fresh = false;
    }
    hooks.drawn = drawnCount;
    if (now - rateStart > 1000) {
      const s = (now - rateStart) / 1000;
      hooks.drawnPerSecond = (drawnCount - rateDrawn) / s;
      hooks.receivedPerSecond = (receivedCount - rateReceived) / s;
      $("rates").textContent = `${hooks.receivedPerSecond.toFixed(1)} frames/s received · ${hooks.drawnPerSecond.toFixed(1)} drawn`;
      rateStart = now;
      rateDrawn = drawnCount;
      rateReceived = receivedCount;
    }
    requestAnimationFrame(tick);
  }
  resize();
  requestAnimationFrame(tick);
}

main().catch((e) => showError(`the viewer could not start: ${e}`));
