/**
 * What the particles are coloured and sized by, chosen in the panel:
 * the colour ramp over life (where one is set), a constant, speed,
 * normalised age (age / lifetime), the particle set,
 * a coordinate, or any attribute (one component, the magnitude of a wide
 * one, or a `color` attribute as RGB); sizes scaled by the size ramp over
 * life where one is set. Each mode says which attributes its
 * frames must carry (`includeFor`); a `Painter` writes the colours of a
 * frame and says what the legend shows. Free of three.js and the DOM.
 */

import { categorical, colorize } from "./colormap";
import { idAt, type Frame } from "./frame";
import { rampAt, rampGradient, type RampRows, type Ramps } from "./ramps";

export interface AttributeInfo {
  name: string;
  width: number;
}

export interface SetRange {
  name: string;
  /** The set is the particles whose ids are in [start, start + count). */
  start: number;
  count: number;
  particle_radius?: number | null;
}

export type ColorMode =
  | { kind: "constant" }
  | { kind: "ramp" } // the colour ramp over normalised age
  | { kind: "speed" }
  | { kind: "age" }
  | { kind: "set" }
  | { kind: "axis"; axis: number }
  | { kind: "attribute"; name: string; component: number } // component −1: the magnitude
  | { kind: "rgb"; name: string };

export type Legend =
  | { kind: "bar"; lo: number; hi: number; unit: string; label: string; gradient?: string }
  | { kind: "swatches"; items: { name: string; rgb: [number, number, number] }[] }
  | { kind: "none"; note: string };

export const CONSTANT: [number, number, number] = [0.8, 0.8, 0.8];
/** The colour, by set, of particles born after the sets were laid out. */
export const BORN_LATER: [number, number, number] = [0.95, 0.95, 0.95];
const AXES = ["x", "y", "z"];

/** The modes offered, as [option value, label], for what the source has. */
export function colorModes(velocities: boolean, dim: number, attributes: AttributeInfo[], ramps: Ramps = {}): [string, string][] {
  const has = (name: string) => attributes.some((a) => a.name === name && a.width === 1);
  const out: [string, string][] = [];
  if (ramps.color) out.push(["ramp", "color over life"]);
  if (velocities) out.push(["speed", "speed"]);
  if (has("age") && has("lifetime")) out.push(["age", "age / lifetime"]);
  out.push(["set", "particle set"]);
  for (let k = 0; k < dim; k++) out.push([AXES[k], AXES[k]]);
  for (const a of attributes) {
    if (a.width === 1) {
      out.push([`attribute:${a.name}`, a.name]);
      continue;
    }
    if (a.name === "color" && a.width === 3) out.push([`rgb:${a.name}`, `${a.name} (RGB)`]);
    out.push([`attribute:${a.name}:-1`, `|${a.name}|`]);
    for (let k = 0; k < a.width; k++) out.push([`attribute:${a.name}:${k}`, `${a.name}[${k}]`]);
  }
  out.push(["constant", "constant"]);
  return out;
}

/** The mode of an option value (unknown values: constant). */
export function parseMode(value: string): ColorMode {
  if (value === "speed" || value === "age" || value === "set" || value === "constant" || value === "ramp") return { kind: value };
  const axis = AXES.indexOf(value);
  if (axis >= 0) return { kind: "axis", axis };
  const parts = value.split(":");
  if (parts[0] === "rgb" && parts.length === 2) return { kind: "rgb", name: parts[1] };
  if (parts[0] === "attribute" && (parts.length === 2 || parts.length === 3)) {
    const component = parts.length === 3 ? Number(parts[2]) : 0;
    if (Number.isInteger(component) && component >= -1) return { kind: "attribute", name: parts[1], component };
  }
  return { kind: "constant" };
}

/** What the frames must carry for `mode`, `radius` (for sizes) where the
 * source has it, and `age` and `lifetime` where a ramp needs them. */
export function includeFor(mode: ColorMode, attributes: AttributeInfo[], ramps: Ramps = {}): { speed: boolean; attributes: string[] } {
  const names: string[] = [];
  const has = (name: string) => attributes.some((a) => a.name === name && a.width === 1);
  if (has("radius")) names.push("radius");
  const rampsNeedAge = (mode.kind === "ramp" && ramps.color) || ramps.size;
  if (mode.kind === "age" || (rampsNeedAge && has("age") && has("lifetime"))) names.push("age", "lifetime");
  const tinted = mode.kind === "ramp" && ramps.color && ramps.color_blend === "multiply";
  if (tinted && attributes.some((a) => a.name === "color" && a.width === 3)) names.push("color");
  if ((mode.kind === "attribute" || mode.kind === "rgb") && !names.includes(mode.name)) names.push(mode.name);
  return { speed: mode.kind === "speed", attributes: names };
}

/** age / lifetime of each particle, in [0, 1] (an immortal particle, of
 * infinite lifetime, is 0; a lifetime of 0 is 1). */
export function normalisedAge(age: Float32Array, lifetime: Float32Array, out?: Float32Array): Float32Array {
  const n = age.length;
  const s = out && out.length >= n ? out : new Float32Array(n);
  for (let i = 0; i < n; i++) {
    const a = age[i] / lifetime[i];
    s[i] = a > 1 ? 1 : a > 0 ? a : 0; // NaN (0/0) to 0
  }
  return s;
}

/** The normalised age of each particle of `frame` (0 where the frame has
 * no `age` and `lifetime`: an immortal or ageless particle takes a ramp's
 * value at 0). */
export function frameAges(frame: Frame, out: Float32Array): Float32Array {
  const age = frame.attributes.get("age");
  const lifetime = frame.attributes.get("lifetime");
  if (age && lifetime && age.width === 1 && lifetime.width === 1) return normalisedAge(age.values, lifetime.values, out);
  out.fill(0, 0, frame.n);
  return out;
}

/** One component of an attribute of `width` per particle (−1: the magnitude). */
export function channel(values: Float32Array, width: number, component: number, n: number, out?: Float32Array): Float32Array {
  const s = out && out.length >= n ? out : new Float32Array(n);
  for (let i = 0; i < n; i++) {
    if (component >= 0) {
      s[i] = values[i * width + component];
    } else {
      let sum = 0;
      for (let k = 0; k < width; k++) sum += values[i * width + k] ** 2;
      s[i] = Math.sqrt(sum);
    }
  }
  return s;
}

/** The set each particle is in, by its id: an index into `sets`, or −1 (born later). */
export function setOf(frame: Frame, sets: SetRange[], out: Int32Array): Int32Array {
  for (let i = 0; i < frame.n; i++) {
    const id = idAt(frame, i);
    out[i] = -1;
    for (let k = 0; k < sets.length; k++) {
      if (id >= sets[k].start && id < sets[k].start + sets[k].count) {
        out[i] = k;
        break;
      }
    }
  }
  return out;
}

/** Point sizes (m, a diameter) of each particle: twice its `radius`
 * attribute where the frame has one (and it is positive and finite), else
 * twice its set's particle_radius, else `fallback`; times the size ramp at
 * its normalised age where `sizeRamp` is given (`ages`: scratch of n). */
export function sizesOf(
  frame: Frame,
  sets: SetRange[],
  fallback: number,
  scratch: Int32Array,
  out: Float32Array,
  sizeRamp?: RampRows,
  ages?: Float32Array,
): void {
  const radius = frame.attributes.get("radius");
  const bySet = sets.some((s) => s.particle_radius);
  if (bySet) setOf(frame, sets, scratch);
  for (let i = 0; i < frame.n; i++) {
    let r = radius && radius.width === 1 ? radius.values[i] : NaN;
    if (!(r > 0 && r < Infinity) && bySet && scratch[i] >= 0) r = sets[scratch[i]].particle_radius ?? NaN;
    out[i] = r > 0 && r < Infinity ? 2 * r : fallback;
  }
  if (!sizeRamp) return;
  const a = frameAges(frame, ages && ages.length >= frame.n ? ages : new Float32Array(frame.n));
  const factor = [1];
  for (let i = 0; i < frame.n; i++) {
    rampAt(sizeRamp, a[i], factor);
    out[i] *= factor[0];
  }
}

/** Colours frames by one mode, keeping the range seen since the mode was
 * chosen (so that the legend and the colours hold still while playing). */
export class Painter {
  private lo = Infinity;
  private hi = -Infinity;
  private scratch = new Float32Array(0);
  private sets = new Int32Array(0);

  constructor(
    readonly mode: ColorMode,
    readonly setRanges: SetRange[],
    readonly ramps: Ramps = {},
  ) {}

  private values(n: number): Float32Array {
    if (this.scratch.length < n) this.scratch = new Float32Array(Math.max(n, 2 * this.scratch.length));
    return this.scratch;
  }

  private widen(v: Float32Array, n: number): void {
    for (let i = 0; i < n; i++) {
      const x = v[i];
      if (Number.isFinite(x)) {
        if (x < this.lo) this.lo = x;
        if (x > this.hi) this.hi = x;
      }
    }
  }

  private range(): [number, number] {
    if (this.lo === Infinity) return [0, 1];
    const hi = this.hi - this.lo < 1e-12 * Math.max(1, Math.abs(this.lo)) ? this.lo + 1 : this.hi;
    return [this.lo, hi];
  }

  private constant(n: number, rgb: Float32Array, c: [number, number, number]): void {
    for (let i = 0; i < n; i++) rgb.set(c, 3 * i);
  }

  /** Writes the first 3n values of `rgb` for `frame`; returns the legend. */
  paint(frame: Frame, rgb: Float32Array): Legend {
    const n = frame.n;
    const mode = this.mode;
    if (mode.kind === "constant") {
      this.constant(n, rgb, CONSTANT);
      return { kind: "none", note: "" };
    }
    if (mode.kind === "ramp") {
      const ramp = this.ramps.color;
      if (!ramp) return this.missing(n, rgb, "no colour ramp is set");
      const a = frameAges(frame, this.values(n));
      for (let i = 0; i < n; i++) rampAt(ramp, a[i], rgb, 3 * i);
      const own = frame.attributes.get("color");
      if (this.ramps.color_blend === "multiply" && own && own.width === 3) {
        // the ramp's colour times the particle's own (clamped to [0, 1])
        for (let j = 0; j < 3 * n; j++) {
          const c = own.values[j];
          rgb[j] *= c > 1 ? 1 : c > 0 ? c : 0;
        }
      }
      const hasAge = frame.attributes.has("age") && frame.attributes.has("lifetime");
      return { kind: "bar", lo: 0, hi: 1, unit: "", label: hasAge ? "color over life (age / lifetime)" : "color over life (no ages: at 0)", gradient: rampGradient(ramp) };
    }
    if (mode.kind === "set") {
      if (this.sets.length < n) this.sets = new Int32Array(Math.max(n, 2 * this.sets.length));
      setOf(frame, this.setRanges, this.sets);
      let later = false;
      for (let i = 0; i < n; i++) {
        const k = this.sets[i];
        later ||= k < 0;
        rgb.set(k < 0 ? BORN_LATER : categorical(k), 3 * i);
      }
      const items = this.setRanges.map((s, k) => ({ name: s.name, rgb: categorical(k) }));
      if (later) items.push({ name: "born later", rgb: BORN_LATER });
      return { kind: "swatches", items };
    }
    const v = this.values(n);
    let unit = "";
    let label = "";
    if (mode.kind === "speed") {
      if (!frame.speeds) return this.missing(n, rgb, "this frame carries no speeds");
      v.set(frame.speeds);
      this.widen(v, n);
      this.lo = 0;
      unit = "m/s";
      label = "speed";
    } else if (mode.kind === "age") {
      const age = frame.attributes.get("age");
      const lifetime = frame.attributes.get("lifetime");
      if (!age || !lifetime || age.width !== 1 || lifetime.width !== 1) {
        return this.missing(n, rgb, "this frame has no age and lifetime attributes");
      }
      normalisedAge(age.values, lifetime.values, v);
      colorize(v.subarray(0, n), 0, 1, rgb);
      return { kind: "bar", lo: 0, hi: 1, unit: "", label: "age / lifetime" };
    } else if (mode.kind === "axis") {
      for (let i = 0; i < n; i++) v[i] = mode.axis < frame.dim ? frame.positions[i * frame.dim + mode.axis] : 0;
      this.lo = Infinity;
      this.hi = -Infinity; // a coordinate: the range of this frame
      this.widen(v, n);
      unit = "m";
      label = AXES[mode.axis];
    } else {
      const a = frame.attributes.get(mode.name);
      if (!a) return this.missing(n, rgb, `this frame has no attribute ${mode.name}`);
      if (mode.kind === "rgb") {
        for (let i = 0; i < n; i++) {
          for (let k = 0; k < 3; k++) {
            const c = a.width >= 3 ? a.values[i * a.width + k] : 0;
            rgb[3 * i + k] = c > 1 ? 1 : c > 0 ? c : 0;
          }
        }
        return { kind: "none", note: `${mode.name} as RGB` };
      }
      if (mode.component >= a.width) return this.missing(n, rgb, `${mode.name} has ${a.width} components`);
      channel(a.values, a.width, mode.component, n, v);
      this.widen(v, n);
      label = a.width === 1 ? mode.name : mode.component < 0 ? `|${mode.name}|` : `${mode.name}[${mode.component}]`;
    }
    const [lo, hi] = this.range();
    colorize(v.subarray(0, n), lo, hi, rgb);
    return { kind: "bar", lo, hi, unit, label };
  }

  private missing(n: number, rgb: Float32Array, note: string): Legend {
    this.constant(n, rgb, CONSTANT);
    return { kind: "none", note };
  }
}
