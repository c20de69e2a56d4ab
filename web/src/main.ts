/**
 * The viewer page: plays a bake (scrub, speed) or shows a live simulation
 * (pause, step, reset, parameters, the mouse spring). Frames come from a
 * Web Worker that keeps only the newest; this thread draws at most one
 * frame per animation frame.
 */

import * as THREE from "three";
import { OrbitControls } from "three/examples/jsm/controls/OrbitControls.js";
import "./style.css";
import { colorBySet, colorize, component, cssGradient, categorical, range, speeds } from "./colormap";
import { decodeFrame, decodeTopology, toXYZ, type Frame } from "./frame";
import { dragTarget, pickParticle, project, type Vec3 } from "./picking";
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
  colliders: { type: string; point: number[]; normal: number[] }[];
  parameters?: Param[];
  running?: boolean;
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
  /** Pixel position (CSS px, origin top left of the canvas) of particle i. */
  screen: (_i: number): [number, number] | null => null,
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
  const topology = decodeTopology(await (await fetch(api("api/topology"))).arrayBuffer());
  hooks.mode = info.mode;
  $("title").textContent = info.title;
  document.title = `motes · ${info.title}`;
  const n = info.n;
  const dim = info.dim;

  // -- scene ---------------------------------------------------------------
  const canvas = $<HTMLCanvasElement>("view");
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  renderer.setPixelRatio(Math.min(window.devicePixelRatio, 2));
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x15171c);
  const xyz = new Float32Array(3 * n);
  const tint = new Float32Array(3 * n).fill(0.8);
  const sizes = new Float32Array(n);
  const geometry = new THREE.BufferGeometry();
  const positionAttr = new THREE.BufferAttribute(xyz, 3).setUsage(THREE.DynamicDrawUsage);
  const tintAttr = new THREE.BufferAttribute(tint, 3).setUsage(THREE.DynamicDrawUsage);
  geometry.setAttribute("position", positionAttr);
  geometry.setAttribute("tint", tintAttr);
  geometry.setAttribute("size", new THREE.BufferAttribute(sizes, 1));
  const material = new THREE.ShaderMaterial({
    vertexShader: POINT_VERTEX,
    fragmentShader: POINT_FRAGMENT,
    uniforms: { scale: { value: 1 }, ortho: { value: dim === 2 } },
  });
  const points = new THREE.Points(geometry, material);
  points.frustumCulled = false;
  scene.add(points);

  let lines: THREE.LineSegments | null = null;
  if (topology.pairs.length) {
    const lg = new THREE.BufferGeometry();
    lg.setAttribute("position", positionAttr);
    lg.setIndex(new THREE.BufferAttribute(topology.pairs, 1));
    lines = new THREE.LineSegments(lg, new THREE.LineBasicMaterial({ color: 0x8899aa, transparent: true, opacity: 0.6 }));
    lines.frustumCulled = false;
    scene.add(lines);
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

  function fit(): void {
    const box = new THREE.Box3().setFromBufferAttribute(positionAttr);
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
    // sizes: from the sets' radii, else a fraction of the scene
    const fallback = extent / 150;
    for (const s of info.sets) {
      const d = s.particle_radius ? 2 * s.particle_radius : fallback;
      sizes.fill(d, s.start, s.start + s.count);
    }
    (geometry.getAttribute("size") as THREE.BufferAttribute).needsUpdate = true;
    addColliders(center, radius);
    resize();
  }

  function addColliders(center: THREE.Vector3, radius: number): void {
    for (const c of info.colliders) {
      if (c.type !== "plane") continue;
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
      } else {
        const along = new THREE.Vector3(-nrm.y, nrm.x, 0).multiplyScalar(2 * radius);
        const g = new THREE.BufferGeometry().setFromPoints([foot.clone().sub(along), foot.clone().add(along)]);
        scene.add(new THREE.Line(g, new THREE.LineBasicMaterial({ color: 0x6fa8dc })));
      }
    }
  }

  // -- colour ----------------------------------------------------------------
  const colorBy = $<HTMLSelectElement>("colorby");
  const modes = [...(info.velocities ? ["speed"] : []), "set", "x", "y", ...(dim === 3 ? ["z"] : [])];
  for (const m of modes) colorBy.add(new Option(m === "set" ? "particle set" : m, m));
  let speedMax = 0;
  let last: Frame | null = null;
  colorBy.onchange = () => last && recolor(last);

  function legend(lo: number, hi: number, unit: string): void {
    $("bar").style.background = cssGradient();
    $("bar").hidden = false;
    $("ticks").hidden = false;
    $("lo").textContent = `${lo.toPrecision(3)} ${unit}`;
    $("hi").textContent = `${hi.toPrecision(3)} ${unit}`;
    $("swatches").innerHTML = "";
  }

  function recolor(frame: Frame): void {
    const mode = colorBy.value;
    if (mode === "set") {
      colorBySet(n, info.sets, tint);
      $("bar").hidden = true;
      $("ticks").hidden = true;
      $("swatches").innerHTML = info.sets
        .map((s, k) => {
          const [r, g, b] = categorical(k).map((x) => Math.round(255 * x));
          return `<span><i style="background: rgb(${r}, ${g}, ${b})"></i>${s.name}</span>`;
        })
        .join("");
    } else if (mode === "speed" && frame.velocities) {
      const s = speeds(frame.velocities, dim);
      speedMax = Math.max(speedMax, range(s)[1]);
      colorize(s, 0, speedMax, tint);
      legend(0, speedMax, "m/s");
    } else {
      const k = { x: 0, y: 1, z: 2 }[mode] ?? 1;
      const values = component(frame.positions, dim, k);
      const [lo, hi] = range(values);
      colorize(values, lo, hi, tint);
      legend(lo, hi, "m");
    }
    tintAttr.needsUpdate = true;
  }

  // -- frames ----------------------------------------------------------------
  const worker = new Worker(new URL("./worker.ts", import.meta.url), { type: "module" });
  const send = (m: ToWorker) => worker.postMessage(m);
  let drawnCount = 0;
  let receivedCount = 0;
  let fresh = false;

  function show(frame: Frame): void {
    if (frame.n !== n || frame.dim !== dim) {
      showError(`frame of ${frame.n} particles in ${frame.dim}-D, expected ${n} in ${dim}-D`);
      return;
    }
    toXYZ(frame.positions, dim, xyz);
    positionAttr.needsUpdate = true;
    last = frame;
    fresh = true;
    recolor(frame);
    if (!fitted) {
      fit();
      fitted = true;
    }
    hooks.frameIndex = frame.index;
    hooks.time = frame.time;
    const total = info.frames ? ` / ${info.frames - 1}` : "";
    $("readout").textContent = `frame ${frame.index}${total} · t = ${frame.time.toFixed(3)} s · ${n.toLocaleString()} particles`;
    if (info.mode === "bake") $<HTMLInputElement>("timeline").value = String(frame.index);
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
      const data = m.data as { type?: string; message?: string; running?: boolean };
      if (data.type === "error") showError(data.message ?? "error");
      if (data.type === "state" && typeof data.running === "boolean") setRunning(data.running);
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

  function request(index: number): void {
    if (index !== requested) {
      requested = index;
      send({ type: "fetch", url: api(`api/frames/${index}`) });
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
  let grabbed = -1;
  let grabPoint: Vec3 = [0, 0, 0];
  let pendingDrag: Vec3 | null = null;
  const raycaster = new THREE.Raycaster();

  function viewProj(): THREE.Matrix4 {
    camera.updateMatrixWorld();
    return new THREE.Matrix4().multiplyMatrices(camera.projectionMatrix, camera.matrixWorldInverse);
  }
  hooks.screen = (i: number) => {
    const rect = canvas.getBoundingClientRect();
    const s = project([xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]], viewProj().elements, rect.width, rect.height);
    return s ? [s[0], s[1]] : null;
  };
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

  if (info.mode === "live") {
    canvas.addEventListener("pointerdown", (event) => {
      if (event.button !== 0) return;
      const rect = canvas.getBoundingClientRect();
      const i = pickParticle(xyz, viewProj().elements, rect.width, rect.height, event.clientX - rect.left, event.clientY - rect.top, 10);
      if (i < 0) return;
      grabbed = i;
      grabPoint = [xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]];
      controls.enabled = false;
      canvas.setPointerCapture(event.pointerId);
      send({ type: "send", message: { type: "grab", particle: i, point: dimPoint(grabPoint) } });
      event.preventDefault();
    });
    canvas.addEventListener("pointermove", (event) => {
      if (grabbed < 0) return;
      const t = cursorTarget(event);
      if (t) pendingDrag = t;
    });
    const release = (event: PointerEvent) => {
      if (grabbed < 0) return;
      grabbed = -1;
      pendingDrag = null;
      mouseLine.visible = false;
      controls.enabled = true;
      if (canvas.hasPointerCapture(event.pointerId)) canvas.releasePointerCapture(event.pointerId);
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
      if (grabbed >= 0 && pendingDrag) {
        send({ type: "send", message: { type: "drag", point: dimPoint(pendingDrag) } });
        const a = mouseLine.geometry.getAttribute("position") as THREE.BufferAttribute;
        a.setXYZ(0, xyz[3 * grabbed], xyz[3 * grabbed + 1], xyz[3 * grabbed + 2]);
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
