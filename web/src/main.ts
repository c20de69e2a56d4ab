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
import { fitDistance, hoverLines, keyAction, niceStep, scaleBar, sliderScale, timeTicks } from "./view";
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
  /** (live) whether the mouse spring can pull particles (not those of a flow system) */
  grab?: boolean;
  /** the ids of the pinned particles */
  pinned?: number[];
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
  /** Times "frame all" ran (key F, the button, or follow). */
  framed: 0,
  /** Pinned particles marked in the frame drawn. */
  pinned: 0,
  /** The ground grid's cell (m), and the scale bar's length (m) and label. */
  gridCell: NaN,
  scaleMetres: NaN,
  /** The lines of the hover label ([]: none shown). */
  hover: [] as string[],
  /** The springs' opacity. */
  springOpacity: NaN,
  /** The last parameter values the server took, by key. */
  params: {} as Record<string, unknown>,
  /** Whether a recording is under way. */
  recording: false,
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

  let modeValue = ""; // the colour mode drawn (the menu's value)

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
      lines = new THREE.LineSegments(lineGeometry, new THREE.LineBasicMaterial({ color: 0x8899aa, transparent: true, opacity: 0.6, depthWrite: false }));
      lines.frustumCulled = false;
      scene.add(lines);
      styleSprings();
    }
    springN = -1; // find the springs again in the next frame
  }
  useTopology();

  /** Springs in a constant colour are lines that show the mesh; under a
   * colour map they are faint, so the particles' colours show through. */
  function styleSprings(): void {
    if (!lines) return;
    const m = lines.material as THREE.LineBasicMaterial;
    m.opacity = modeValue === "" || modeValue === "constant" ? 0.6 : 0.12;
    hooks.springOpacity = m.opacity;
  }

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

  /** Points the camera at `box`: from the direction it looks now (or, the
   * first time, from above and in front), at the distance from which the
   * box's bounding sphere fills the view. */
  function fit(box: THREE.Box3, keepDirection = false): void {
    const center = box.getCenter(new THREE.Vector3());
    const size = box.getSize(new THREE.Vector3());
    extent = Math.max(size.x, size.y, size.z, 1e-3);
    const radius = 0.5 * Math.hypot(size.x, size.y, size.z) || 1;
    if (camera instanceof THREE.PerspectiveCamera) {
      camera.aspect = canvas.clientWidth / Math.max(1, canvas.clientHeight) || 1;
      const dir = keepDirection ? camera.position.clone().sub(controls.target).normalize() : new THREE.Vector3(0.6, 0.8, 2.6).normalize();
      if (!(dir.lengthSq() > 0.5)) dir.set(0, 0, 1);
      const d = 1.1 * fitDistance(radius, camera.fov, camera.aspect);
      camera.position.copy(center).addScaledVector(dir, d);
      camera.near = radius / 1000;
      camera.far = radius * 1000 + d;
    } else {
      const aspect = canvas.clientWidth / Math.max(1, canvas.clientHeight) || 1;
      const half = 0.55 * Math.max(size.y, size.x / aspect, 1e-3);
      camera.top = half;
      camera.bottom = -half;
      camera.zoom = 1;
      camera.position.set(center.x, center.y, 10);
    }
    controls.target.copy(center);
    controls.update();
    if (!fitted) addColliders(center, radius);
    placeGrid(box);
    resize();
  }

  /** Frames the first `n` particles: the first time, when they left the box
   * framed (until the user moves the view), and with "follow" on, whenever
   * they leave it. */
  function frameParticles(n: number): void {
    if (n === 0 || (fitted && !autoFit && !follow.checked)) return;
    const box = boxOf(n);
    if (fitted && fittedBox.containsBox(box)) return;
    if (fitted && follow.checked && !autoFit) {
      // follow: the box of the particles now, with room to move into
      fittedBox.copy(box).expandByScalar(0.15 * Math.max(...box.getSize(new THREE.Vector3()).toArray(), 1e-3));
      fit(fittedBox, true);
      hooks.framed++;
      return;
    }
    fittedBox.union(box);
    // leave room to spread into, so that a growing cloud refits only now and then
    if (fitted) fittedBox.expandByScalar(0.25 * Math.max(...fittedBox.getSize(new THREE.Vector3()).toArray()));
    fit(fittedBox, fitted);
    fitted = true;
  }

  /** "Frame all": the camera frames every particle of the frame drawn, looking from where it looks. */
  function frameAll(): void {
    if (!last || last.n === 0) return;
    const box = boxOf(last.n);
    fittedBox.copy(box);
    fit(box, fitted);
    fitted = true;
    hooks.framed++;
  }
  const follow = $<HTMLInputElement>("follow");
  $("frameall").onclick = () => frameAll();

  // the ground grid (on the lowest horizontal plane, else under the
  // particles; in 2-D behind them), its axes at the origin, and a scale bar
  let grid: THREE.GridHelper | null = null;
  let axes: THREE.AxesHelper | null = null;
  const showGrid = $<HTMLInputElement>("grid");
  function placeGrid(box: THREE.Box3): void {
    const size = box.getSize(new THREE.Vector3());
    const center = box.getCenter(new THREE.Vector3());
    const span = dim === 3 ? Math.max(size.x, size.z, 0.5 * size.y, 1e-3) : Math.max(size.x, size.y, 1e-3);
    const cell = niceStep(span / 4);
    const cells = 2 * Math.ceil((0.75 * span) / cell) + 2;
    if (grid) {
      scene.remove(grid);
      grid.geometry.dispose();
    }
    grid = new THREE.GridHelper(cells * cell, cells, 0x56606e, 0x30353f);
    grid.frustumCulled = false;
    const snap = (v: number) => Math.round(v / cell) * cell;
    if (dim === 3) {
      let ground = box.min.y;
      for (const c of info.colliders) {
        if (c.type === "plane" && c.point && c.normal && Math.abs(c.normal[1]) > 0.99 * Math.hypot(...c.normal)) ground = Math.min(ground, c.point[1]);
      }
      grid.position.set(snap(center.x), Number.isFinite(ground) ? ground : 0, snap(center.z));
    } else {
      grid.rotation.x = Math.PI / 2;
      grid.position.set(snap(center.x), snap(center.y), -1);
    }
    grid.visible = showGrid.checked;
    scene.add(grid);
    if (axes) {
      scene.remove(axes);
      axes.dispose();
    }
    axes = new THREE.AxesHelper(cell);
    axes.visible = showGrid.checked;
    scene.add(axes);
    hooks.gridCell = cell;
  }
  showGrid.onchange = () => {
    if (grid) grid.visible = showGrid.checked;
    if (axes) axes.visible = showGrid.checked;
    $("scalebar").hidden = !showGrid.checked;
  };
  let barPx = -1;
  /** The scale bar: a round length as long as it shows at the orbit's centre. */
  function updateScaleBar(): void {
    const h = canvas.clientHeight;
    let ppm: number;
    if (camera instanceof THREE.PerspectiveCamera) {
      const d = camera.position.distanceTo(controls.target);
      ppm = h / (2 * d * Math.tan((camera.fov * Math.PI) / 360));
    } else {
      ppm = (h * camera.zoom) / (camera.top - camera.bottom);
    }
    if (!(ppm > 0) || !Number.isFinite(ppm)) return;
    const bar = scaleBar(ppm, 120);
    if (Math.abs(bar.px - barPx) < 0.5) return;
    barPx = bar.px;
    $("scalebar").querySelector("i")!.setAttribute("style", `width: ${bar.px.toFixed(1)}px`);
    $("scalebar").querySelector("span")!.textContent = bar.label;
    hooks.scaleMetres = bar.metres;
  }

  // the pinned particles: rings around them, drawn over everything
  const pinnedIds = (info.pinned ?? []).filter((x) => Number.isInteger(x) && x >= 0);
  const pinXYZ = new Float32Array(3 * Math.max(1, pinnedIds.length));
  const pinGeometry = new THREE.BufferGeometry().setAttribute("position", new THREE.BufferAttribute(pinXYZ, 3));
  pinGeometry.setDrawRange(0, 0);
  const pinMarks = new THREE.Points(
    pinGeometry,
    new THREE.ShaderMaterial({
      vertexShader: "void main() { gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0); gl_PointSize = 14.0; }",
      fragmentShader:
        "void main() { vec2 c = gl_PointCoord - 0.5; float r = dot(c, c); if (r > 0.25 || r < 0.12) discard; gl_FragColor = vec4(1.0, 0.55, 0.1, 1.0); }",
      depthTest: false,
      transparent: true,
    }),
  );
  pinMarks.frustumCulled = false;
  pinMarks.renderOrder = 2;
  scene.add(pinMarks);
  function markPinned(frame: Frame): void {
    let k = 0;
    for (const id of pinnedIds) {
      const j = indexOfId(frame, id);
      if (j < 0) continue;
      pinXYZ[3 * k] = xyz[3 * j];
      pinXYZ[3 * k + 1] = xyz[3 * j + 1];
      pinXYZ[3 * k + 2] = xyz[3 * j + 2];
      k++;
    }
    pinGeometry.setDrawRange(0, k);
    (pinGeometry.getAttribute("position") as THREE.BufferAttribute).needsUpdate = true;
    hooks.pinned = k;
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
    styleSprings();
    applyInclude();
    if (last) recolor(last); // with what it carries; the next frame carries the rest
  }

  /** What the frames must carry: what the colour mode needs, and while a
   * particle is hovered, its speed and every attribute (for the label). */
  function applyInclude(): void {
    const wanted = includeFor(painter.mode, attributes, ramps);
    const all = attributes.map((a) => a.name).slice(0, 16);
    include = {
      type: "include",
      velocities: false,
      speed: wanted.speed || hoverWanted,
      attributes: hoverWanted ? Array.from(new Set([...wanted.attributes, ...all])).slice(0, 16) : wanted.attributes,
    };
    if (info.mode === "live") send({ type: "send", message: include });
    else if (requested >= 0) request(requested, true);
  }
  let hoverWanted = false;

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
    markPinned(frame);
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
      const data = m.data as { type?: string; message?: string; running?: boolean; id?: number; attributes?: unknown; key?: unknown; value?: unknown };
      if (data.type === "error") showError(String(data.message ?? "error"));
      // a refused parameter goes back to the last value the server took
      if (data.type === "error" && typeof data.key === "string" && shown[data.key]) shown[data.key](hooks.params[data.key]);
      if (data.type === "param" && typeof data.key === "string" && data.key in hooks.params) {
        hooks.params[data.key] = data.value;
        shown[data.key]?.(data.value);
      }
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

  /** Shows a parameter's value in its controls, by key. */
  const shown: Record<string, (value: unknown) => void> = {};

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

  /** Shows frame `i` of the bake (the timeline follows). */
  function goTo(i: number): void {
    const k = Math.max(0, Math.min(times.length - 1, Math.round(i)));
    clock = times[k];
    timeline.value = String(k);
    request(k);
  }

  if (info.mode === "bake") {
    timeline.max = String(Math.max(0, times.length - 1));
    timeline.oninput = () => goTo(Number(timeline.value));
    // time labels under the slider, at round times
    const t0 = times[0] ?? 0;
    const t1 = times[times.length - 1] ?? 0;
    for (const tick of timeTicks(t0, t1)) {
      const span = document.createElement("span");
      span.textContent = tick.label;
      span.style.left = `${t1 > t0 ? (100 * (tick.t - t0)) / (t1 - t0) : 0}%`;
      $("timeticks").appendChild(span);
    }
    play.onclick = () => {
      playing = !playing;
      play.textContent = playing ? "pause" : "play";
      if (playing && clock >= times[times.length - 1]) clock = 0;
    };
    fillModes();
    request(0);
  } else {
    $("timebox").hidden = true;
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

  // -- keys ----------------------------------------------------------------------
  window.addEventListener("keydown", (event) => {
    if (event.ctrlKey || event.metaKey || event.altKey) return;
    const action = keyAction(event.key);
    if (!action) return;
    const target = event.target as HTMLElement | null;
    const tag = target?.tagName ?? "";
    const type = tag === "INPUT" ? (target as HTMLInputElement).type : "";
    const typing = tag === "TEXTAREA" || tag === "SELECT" || (tag === "INPUT" && type !== "checkbox" && type !== "range");
    // a control with the focus keeps its own keys: a button's or a
    // checkbox's space, a slider's arrows, Home and End
    if (typing) return;
    if ((tag === "BUTTON" || type === "checkbox") && action === "play") return;
    if (type === "range" && action !== "frame-all" && action !== "play") return;
    event.preventDefault();
    if (action === "frame-all" || (action === "first" && info.mode === "live")) frameAll();
    else if (action === "play") play.click();
    else if (info.mode === "bake" && times.length) {
      playing = false;
      play.textContent = "play";
      const now = requested >= 0 ? requested : 0;
      goTo(action === "first" ? 0 : action === "last" ? times.length - 1 : now + (action === "next" ? 1 : -1));
    } else if (info.mode === "live" && action === "next") $("step").click();
  });

  function buildParams(params: Param[]): void {
    const form = $<HTMLFormElement>("params");
    if (!params.length) return;
    form.hidden = false;
    form.onsubmit = (e) => e.preventDefault();
    for (const p of params) {
      const label = document.createElement("label");
      label.textContent = `${p.label}${p.unit ? ` (${p.unit})` : ""}`;
      hooks.params[p.key] = p.value;
      let input: HTMLInputElement | HTMLSelectElement;
      const submit = (value: unknown) => send({ type: "send", message: { type: "set", key: p.key, value } });
      if (p.kind === "choice") {
        const sel = document.createElement("select");
        for (const c of p.choices ?? []) sel.add(new Option(c, c, false, c === p.value));
        input = sel;
        shown[p.key] = (v) => (sel.value = String(v));
        sel.onchange = () => submit(sel.value);
      } else {
        const inp = document.createElement("input");
        inp.type = "text";
        input = inp;
        const lo = p.min ?? -Infinity;
        const hi = p.max ?? Infinity;
        const minOpen = !!(p as { min_exclusive?: boolean }).min_exclusive;
        const maxOpen = !!(p as { max_exclusive?: boolean }).max_exclusive;
        const ok = (v: number) => Number.isFinite(v) && (minOpen ? v > lo : v >= lo) && (maxOpen ? v < hi : v <= hi);
        let slider: HTMLInputElement | null = null;
        const scale = p.kind === "number" && Number.isFinite(lo) && Number.isFinite(hi) && hi > lo ? sliderScale(lo, hi) : null;
        const text = (v: unknown) => (Array.isArray(v) ? v.join(", ") : typeof v === "number" ? String(Number(v.toPrecision(6))) : String(v));
        shown[p.key] = (v) => {
          inp.value = text(v);
          if (slider && scale && typeof v === "number") slider.value = String(Math.round(1000 * scale.to(v)));
        };
        if (scale) {
          slider = document.createElement("input");
          slider.type = "range";
          slider.min = "0";
          slider.max = "1000";
          slider.step = "1";
          slider.dataset.slider = p.key;
          const s = slider;
          const valueAt = () => {
            let v = scale.from(Number(s.value) / 1000);
            if (minOpen && v <= lo) v = scale.from(0.001);
            if (maxOpen && v >= hi) v = scale.from(0.999);
            return Number(v.toPrecision(4));
          };
          s.oninput = () => (inp.value = text(valueAt()));
          s.onchange = () => submit(valueAt());
        }
        inp.onchange = () => {
          if (p.kind === "number") {
            const v = Number(inp.value.trim() === "" ? NaN : inp.value);
            if (!ok(v)) {
              // refused here: the last value the server took stays
              const range = `${minOpen || !Number.isFinite(lo) ? "(" : "["}${Number.isFinite(lo) ? lo : "-∞"}, ${Number.isFinite(hi) ? hi : "∞"}${maxOpen || !Number.isFinite(hi) ? ")" : "]"}`;
              showError(`${p.label} must be in ${range}, got ${inp.value}`);
              shown[p.key](hooks.params[p.key]);
              return;
            }
            submit(v);
          } else submit(inp.value.split(/[\s,]+/).filter(Boolean).map(Number));
        };
        shown[p.key](p.value);
        if (slider) label.appendChild(slider);
      }
      input.dataset.key = p.key;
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

  // a flow system's particles have no mass to pull: no grabbing there
  if (info.mode === "live" && info.grab !== false) {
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

  // -- hovering: the particle under the cursor, its index, id, speed and attributes
  const hoverBox = $("hover");
  let hoverAt: [number, number] | null = null; // CSS px from the canvas' top left
  let hoverDirty = false;
  canvas.addEventListener("pointermove", (event) => {
    const rect = canvas.getBoundingClientRect();
    hoverAt = event.buttons ? null : [event.clientX - rect.left, event.clientY - rect.top];
    hoverDirty = true;
  });
  canvas.addEventListener("pointerleave", () => {
    hoverAt = null;
    hoverDirty = true;
  });
  function updateHover(): void {
    if (!hoverDirty) return;
    hoverDirty = false;
    const rect = canvas.getBoundingClientRect();
    const i = hoverAt && last && grabbedId < 0 ? pickParticle(xyz, viewProj().elements, rect.width, rect.height, hoverAt[0], hoverAt[1], 8, last.n) : -1;
    if (i < 0 || !last || !hoverAt) {
      hoverBox.hidden = true;
      hooks.hover = [];
      return;
    }
    if (!hoverWanted) {
      hoverWanted = true; // from now on the frames carry speeds and attributes
      applyInclude();
    }
    let speed: number | null = null;
    if (last.speeds) speed = last.speeds[i];
    else if (last.velocities) {
      const v = last.velocities.subarray(dim * i, dim * i + dim);
      speed = Math.hypot(...v);
    }
    const attrs: [string, number[]][] = [];
    for (const [name, a] of last.attributes) attrs.push([name, Array.from(a.values.subarray(a.width * i, a.width * i + a.width))]);
    const id = idAt(last, i);
    const lines = hoverLines({ index: i, id, speed, attributes: attrs, pinned: pinnedIds.includes(id) });
    hoverBox.replaceChildren(
      ...lines.map((l) => {
        const d = document.createElement("div");
        d.textContent = l;
        return d;
      }),
    );
    hoverBox.style.left = `${rect.left + hoverAt[0] + 14}px`;
    hoverBox.style.top = `${rect.top + hoverAt[1] + 14}px`;
    hoverBox.hidden = false;
    hooks.hover = lines;
  }

  // -- a screenshot, a recording ------------------------------------------------
  const fileStem = (info.title || "motes").replace(/[^A-Za-z0-9_-]+/g, "-").replace(/^-+|-+$/g, "").slice(0, 60) || "motes";
  function download(blob: Blob, name: string): void {
    const a = document.createElement("a");
    a.href = URL.createObjectURL(blob);
    a.download = name;
    document.body.appendChild(a);
    a.click();
    a.remove();
    window.setTimeout(() => URL.revokeObjectURL(a.href), 60_000);
  }
  $("shot").onclick = () => {
    renderer.render(scene, camera);
    canvas.toBlob((blob) => {
      if (blob) download(blob, `${fileStem}-frame-${Math.max(0, hooks.frameIndex)}.png`);
      else showError("the screenshot could not be made");
    }, "image/png");
  };
  let recorder: MediaRecorder | null = null;
  const recordButton = $<HTMLButtonElement>("record");
  recordButton.onclick = () => {
    if (recorder) {
      recorder.stop();
      return;
    }
    const type = typeof MediaRecorder === "undefined" ? undefined : ["video/webm;codecs=vp9", "video/webm;codecs=vp8", "video/webm"].find((t) => MediaRecorder.isTypeSupported(t));
    if (!type || typeof canvas.captureStream !== "function") {
      showError("this browser cannot record the canvas as WebM");
      return;
    }
    const chunks: Blob[] = [];
    const r = new MediaRecorder(canvas.captureStream(30), { mimeType: type });
    r.ondataavailable = (e) => {
      if (e.data.size) chunks.push(e.data);
    };
    r.onstop = () => {
      download(new Blob(chunks, { type: "video/webm" }), `${fileStem}.webm`);
      recorder = null;
      hooks.recording = false;
      recordButton.textContent = "record";
    };
    r.start(250);
    recorder = r;
    hooks.recording = true;
    recordButton.textContent = "stop recording";
  };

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
    if (fresh) hoverDirty = true;
    updateHover();
    updateScaleBar();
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
