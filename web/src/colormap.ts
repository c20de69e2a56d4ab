/** Colour maps for particles: viridis for quantities, a qualitative palette for sets. */

// viridis, sampled at 9 evenly spaced points (matplotlib's values)
const VIRIDIS: [number, number, number][] = [
  [0.267004, 0.004874, 0.329415],
  [0.282623, 0.140926, 0.457517],
  [0.253935, 0.265254, 0.529983],
  [0.206756, 0.371758, 0.553117],
  [0.163625, 0.471133, 0.558148],
  [0.127568, 0.566949, 0.550556],
  [0.134692, 0.658636, 0.517649],
  [0.266941, 0.748751, 0.440573],
  [0.477504, 0.821444, 0.318195],
  [0.741388, 0.873449, 0.149561],
  [0.993248, 0.906157, 0.143936],
];

/** Colour at t in [0, 1] (clamped), linear between samples. */
export function viridis(t: number): [number, number, number] {
  if (!(t > 0)) t = 0; // NaN too
  if (t > 1) t = 1;
  const x = t * (VIRIDIS.length - 1);
  const i = Math.min(Math.floor(x), VIRIDIS.length - 2);
  const f = x - i;
  const a = VIRIDIS[i];
  const b = VIRIDIS[i + 1];
  return [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1]), a[2] + f * (b[2] - a[2])];
}

// Tableau 10: distinct hues for particle sets
const PALETTE: [number, number, number][] = [
  [0.122, 0.467, 0.706],
  [1.0, 0.498, 0.055],
  [0.173, 0.627, 0.173],
  [0.839, 0.153, 0.157],
  [0.58, 0.404, 0.741],
  [0.549, 0.337, 0.294],
  [0.89, 0.467, 0.761],
  [0.498, 0.498, 0.498],
  [0.737, 0.741, 0.133],
  [0.09, 0.745, 0.812],
];

export function categorical(k: number): [number, number, number] {
  return PALETTE[((k % PALETTE.length) + PALETTE.length) % PALETTE.length];
}

/** |v| of each particle from n·dim velocities. */
export function speeds(velocities: Float32Array, dim: number, out?: Float32Array): Float32Array {
  const n = velocities.length / dim;
  const s = out && out.length >= n ? out : new Float32Array(n);
  for (let i = 0; i < n; i++) {
    let sum = 0;
    for (let k = 0; k < dim; k++) {
      const v = velocities[i * dim + k];
      sum += v * v;
    }
    s[i] = Math.sqrt(sum);
  }
  return s;
}

/** One component (0 = x, 1 = y, 2 = z) of each particle. */
export function component(values: Float32Array, dim: number, k: number, out?: Float32Array): Float32Array {
  const n = values.length / dim;
  const s = out && out.length >= n ? out : new Float32Array(n);
  for (let i = 0; i < n; i++) s[i] = values[i * dim + k];
  return s;
}

/** The range [lo, hi] of finite values; a flat range widens to [lo, lo + 1]. */
export function range(values: Float32Array): [number, number] {
  let lo = Infinity;
  let hi = -Infinity;
  for (const v of values) {
    if (Number.isFinite(v)) {
      if (v < lo) lo = v;
      if (v > hi) hi = v;
    }
  }
  if (lo === Infinity) return [0, 1];
  if (hi - lo < 1e-12 * Math.max(1, Math.abs(lo))) return [lo, lo + 1];
  return [lo, hi];
}

/** RGB (n·3) of values mapped through viridis over [lo, hi], into the start of `out` when it is long enough. */
export function colorize(values: Float32Array, lo: number, hi: number, out?: Float32Array): Float32Array {
  const n = values.length;
  const rgb = out && out.length >= 3 * n ? out : new Float32Array(3 * n);
  const scale = hi > lo ? 1 / (hi - lo) : 0;
  for (let i = 0; i < n; i++) {
    const c = viridis((values[i] - lo) * scale);
    rgb[3 * i] = c[0];
    rgb[3 * i + 1] = c[1];
    rgb[3 * i + 2] = c[2];
  }
  return rgb;
}

/** CSS gradient of the colour map, for the legend. */
export function cssGradient(stops = 8): string {
  const parts = [];
  for (let i = 0; i <= stops; i++) {
    const [r, g, b] = viridis(i / stops);
    parts.push(`rgb(${Math.round(255 * r)}, ${Math.round(255 * g)}, ${Math.round(255 * b)}) ${(100 * i) / stops}%`);
  }
  return `linear-gradient(to right, ${parts.join(", ")})`;
}
