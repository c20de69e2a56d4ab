/**
 * Ramps over normalised age (age / lifetime in [0, 1]): a particle's colour
 * and size over its life, as the scene's `[ramps]`, a bake's manifest or
 * `motes.view(..., ramps=...)` give them (`/api/info`'s `ramps`). A ramp is
 * rows [position, value...], positions strictly increasing in [0, 1];
 * linear between keys, the end keys' values held outside them — the rule
 * of `motes.Ramp.at` in Python. Free of three.js and the DOM.
 */

export type RampRows = number[][];

export interface Ramps {
  /** rows [a, r, g, b], RGB in [0, 1] */
  color?: RampRows;
  /** how the colour ramp meets a particle's own `color`: in its place, or times it */
  color_blend?: "replace" | "multiply";
  /** rows [a, factor], a factor >= 0 on the drawn diameter */
  size?: RampRows;
}

const WIDTH = { color: 3, size: 1 } as const;
const MAX_KEYS = 256;

/** The ramps of `/api/info`'s `ramps` (null or absent: none), checked;
 * throws an Error saying what is wrong. */
export function parseRamps(raw: unknown): Ramps {
  if (raw === null || raw === undefined) return {};
  if (typeof raw !== "object" || Array.isArray(raw)) throw new Error("ramps: not an object");
  const out: Ramps = {};
  for (const [kind, rows] of Object.entries(raw as Record<string, unknown>)) {
    if (kind === "color_blend") {
      if (rows !== "replace" && rows !== "multiply") throw new Error(`ramps.color_blend: ${String(rows)}, not replace or multiply`);
      out.color_blend = rows;
      continue;
    }
    if (kind !== "color" && kind !== "size") throw new Error(`ramps: unknown ramp ${kind}`);
    if (rows === null || rows === undefined) continue;
    if (!Array.isArray(rows) || rows.length < 1 || rows.length > MAX_KEYS) {
      throw new Error(`ramps.${kind}: not 1 to ${MAX_KEYS} keys`);
    }
    let previous = -Infinity;
    for (const [j, row] of rows.entries()) {
      if (!Array.isArray(row) || row.length !== 1 + WIDTH[kind] || !row.every((x) => typeof x === "number" && Number.isFinite(x))) {
        throw new Error(`ramps.${kind}[${j}]: not ${1 + WIDTH[kind]} finite numbers`);
      }
      const a = row[0] as number;
      if (!(a >= 0 && a <= 1 && a > previous)) throw new Error(`ramps.${kind}[${j}]: position ${a} not in [0, 1] after ${previous}`);
      previous = a;
    }
    out[kind] = rows as RampRows;
  }
  return out;
}

/** Writes the ramp's value at normalised age `a` (NaN: 0) into
 * `out[offset ...]` (as many numbers as a key has values). */
export function rampAt(rows: RampRows, a: number, out: Float32Array | number[], offset = 0): void {
  const k = rows.length;
  const w = rows[0].length - 1;
  if (!(a > rows[0][0])) {
    // before the first key (NaN too): the first key's value
    for (let c = 0; c < w; c++) out[offset + c] = rows[0][1 + c];
    return;
  }
  if (a >= rows[k - 1][0]) {
    for (let c = 0; c < w; c++) out[offset + c] = rows[k - 1][1 + c];
    return;
  }
  // the segment [rows[lo][0], rows[lo + 1][0]) that holds a
  let lo = 0;
  let hi = k - 1;
  while (hi - lo > 1) {
    const mid = (lo + hi) >> 1;
    if (rows[mid][0] <= a) lo = mid;
    else hi = mid;
  }
  const p = rows[lo];
  const q = rows[hi];
  const f = (a - p[0]) / (q[0] - p[0]);
  for (let c = 0; c < w; c++) out[offset + c] = p[1 + c] + f * (q[1 + c] - p[1 + c]);
}

/** CSS gradient of a colour ramp over [0, 1], for the legend. */
export function rampGradient(rows: RampRows): string {
  const css = (r: number[]) => `rgb(${r.slice(1, 4).map((x) => Math.round(255 * Math.min(1, Math.max(0, x)))).join(", ")})`;
  const stops = [`${css(rows[0])} 0%`];
  for (const r of rows) stops.push(`${css(r)} ${100 * r[0]}%`);
  stops.push(`${css(rows[rows.length - 1])} 100%`);
  return `linear-gradient(to right, ${stops.join(", ")})`;
}
