/**
 * The view's arithmetic, free of three.js and the page so it can be tested
 * alone: framing a bounding sphere, round grid and scale-bar lengths, the
 * timeline's tick labels, the text shown when hovering a particle, and the
 * keys of the page.
 */

/** The largest 1, 2 or 5 × 10^k not above `x` (> 0); 1 for anything else. */
export function niceStep(x: number): number {
  if (!(x > 0) || !Number.isFinite(x)) return 1;
  const p = Math.pow(10, Math.floor(Math.log10(x)));
  const m = x / p;
  // guard against 10^floor(log10(x)) rounding just above x
  const step = m >= 5 ? 5 * p : m >= 2 ? 2 * p : m >= 1 ? p : p / 2;
  return step;
}

/** The distance (m) from which a perspective camera of vertical field of
 * view `fovDeg` and aspect `aspect` (width / height) sees the whole of a
 * sphere of `radius` (m): the sphere touches the narrower of the two
 * half-angles of the frustum. */
export function fitDistance(radius: number, fovDeg: number, aspect: number): number {
  const half = (fovDeg * Math.PI) / 360;
  const horizontal = Math.atan(Math.tan(half) * aspect);
  return radius / Math.sin(Math.min(half, horizontal));
}

/** A length in metres as people write it: "5 mm", "2 cm", "1 m", "20 km". */
export function formatLength(m: number): string {
  const a = Math.abs(m);
  const trim = (v: number) => String(Number(v.toPrecision(3)));
  if (a >= 1000) return `${trim(m / 1000)} km`;
  if (a >= 1) return `${trim(m)} m`;
  if (a >= 0.01) return `${trim(m * 100)} cm`;
  if (a >= 1e-3) return `${trim(m * 1000)} mm`;
  return `${trim(m * 1e6)} µm`;
}

/** A scale bar no longer than `maxPx` pixels where one metre is
 * `pixelsPerMetre` pixels: its length (a round 1-2-5 number of metres),
 * its pixels and its label. */
export function scaleBar(pixelsPerMetre: number, maxPx: number): { metres: number; px: number; label: string } {
  const metres = niceStep(maxPx / pixelsPerMetre);
  return { metres, px: metres * pixelsPerMetre, label: formatLength(metres) };
}

/** Ticks for a timeline from `t0` to `t1` (s): at most `most` round times
 * (multiples of a 1-2-5 step) within [t0, t1], each with its label. */
export function timeTicks(t0: number, t1: number, most = 6): { t: number; label: string }[] {
  if (!(t1 > t0)) return [{ t: t0, label: formatTime(t0) }];
  let step = niceStep((t1 - t0) / Math.max(1, most - 1));
  while ((t1 - t0) / step + 1 > most + 1e-9) step = niceStep(step * 2.5);
  const out: { t: number; label: string }[] = [];
  const first = Math.ceil(t0 / step - 1e-9);
  for (let k = first; k * step <= t1 + 1e-9 * step; k++) {
    const t = k * step + 0; // never -0
    out.push({ t, label: formatTime(t, step) });
  }
  return out;
}

/** A time (s) with as many decimals as `step` needs: "0 s", "0.5 s", "1.25 s". */
export function formatTime(t: number, step = 0): string {
  const decimals = step > 0 ? Math.max(0, Math.min(6, -Math.floor(Math.log10(step) + 1e-9))) : 2;
  const text = Math.abs(t) < 1e-12 ? "0" : t.toFixed(decimals);
  return `${text} s`;
}

export interface Hovered {
  index: number;
  id: number;
  /** |v| (m/s), or null when the frame carries neither speeds nor velocities. */
  speed: number | null;
  /** name and value(s) of each attribute the frame carries */
  attributes: [string, number[]][];
  pinned: boolean;
}

/** The lines shown next to the cursor on a hovered particle. */
export function hoverLines(h: Hovered): string[] {
  const lines = [`particle ${h.index} · id ${h.id}${h.pinned ? " · pinned" : ""}`];
  lines.push(h.speed === null ? "speed: …" : `speed ${h.speed.toPrecision(4)} m/s`);
  for (const [name, values] of h.attributes) {
    lines.push(`${name} ${values.map((v) => (Number.isFinite(v) ? Number(v.toPrecision(4)) : String(v))).join(", ")}`);
  }
  return lines;
}

/** What a key pressed on the page does (null: nothing of the viewer's). */
export type KeyAction = "frame-all" | "play" | "previous" | "next" | "first" | "last";

export function keyAction(key: string): KeyAction | null {
  switch (key) {
    case "f":
    case "F":
      return "frame-all";
    case " ":
      return "play";
    case "ArrowLeft":
      return "previous";
    case "ArrowRight":
      return "next";
    case "Home":
      return "first";
    case "End":
      return "last";
    default:
      return null;
  }
}

/** A position of a slider in [0, 1] for `value` of a parameter ranging over
 * [lo, hi]: logarithmic where the range spans more than a factor of 100 and
 * lies above 0, linear otherwise; and back. */
export function sliderScale(lo: number, hi: number): { log: boolean; to: (v: number) => number; from: (s: number) => number } {
  const log = lo > 0 && hi / lo > 100;
  if (log) {
    const a = Math.log(lo);
    const b = Math.log(hi);
    return { log, to: (v) => (Math.log(v) - a) / (b - a), from: (s) => Math.exp(a + s * (b - a)) };
  }
  return { log, to: (v) => (v - lo) / (hi - lo), from: (s) => lo + s * (hi - lo) };
}
