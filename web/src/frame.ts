/**
 * The binary messages of the viewer (all little-endian), checked before
 * use: a message from a broken or hostile server is refused with a
 * FormatError saying why, never read past its end.
 *
 * Frame ("MOTF"), one per simulation frame, of the particles alive in it:
 *
 * | offset | type            | meaning                                        |
 * |--------|-----------------|------------------------------------------------|
 * | 0      | 4 bytes         | magic "MOTF"                                   |
 * | 4      | u32             | format version (2)                             |
 * | 8      | u32             | frame index                                    |
 * | 12     | u32             | n, particles (at most MAX_PARTICLES)           |
 * | 16     | u32             | dim, 2 or 3                                    |
 * | 20     | u32             | flags: bit 0 velocities, bit 1 ids, bit 2 speeds |
 * | 24     | f64             | simulated time (s)                             |
 * | 32     | u32             | k, attribute blocks (at most MAX_ATTRIBUTES)   |
 * | 36     | u32             | 0                                              |
 * | 40     | f32 × n·dim     | positions (m), particle after particle         |
 * | …      | f32 × n·dim     | velocities (m/s), if flag bit 0                |
 * | …      | u64 × n         | ids, ascending, < 2^53, if flag bit 1 (else 0..n−1) |
 * | …      | f32 × n         | speeds |v| (m/s), if flag bit 2                |
 * | …      | k blocks        | u32 width w (1..16), u32 name length L (1..64), the name (ASCII, [a-z][a-z0-9_]*) padded with zeros to a multiple of 4 bytes, f32 × n·w values |
 *
 * Topology ("MOTT"), sent once: magic, u32 version (2), u32 m, u32 0, then
 * u64 × 2m: the ids of each spring's two ends. A spring is drawn in a frame
 * only where both its ends are alive.
 */

export const FRAME_MAGIC = "MOTF";
export const TOPOLOGY_MAGIC = "MOTT";
export const VERSION = 2;
export const FRAME_HEADER_BYTES = 40;
/** The most particles a frame may carry (as the server's MAX_PARTICLES). */
export const MAX_PARTICLES = 1 << 24;
export const MAX_SPRINGS = 1 << 24;
export const MAX_ATTRIBUTES = 16;
export const MAX_WIDTH = 16;
const TWO_32 = 4294967296;
/** Ids are held as doubles: exact below 2^53 (the high word below 2^21). */
const MAX_HIGH_WORD = 1 << 21;
const NAME = /^[a-z][a-z0-9_]{0,63}$/;

export interface Attribute {
  /** Values per particle (1: a scalar; 3: a colour, say). */
  width: number;
  /** n·width values, particle after particle: a view into the message. */
  values: Float32Array;
}

export interface Frame {
  index: number;
  time: number;
  n: number;
  dim: number;
  /** n·dim positions (m), a view into the message. */
  positions: Float32Array;
  /** n·dim velocities (m/s), or null. */
  velocities: Float32Array | null;
  /** 2n words, (low, high) of each id, or null when the ids are 0..n−1. */
  idWords: Uint32Array | null;
  /** n speeds |v| (m/s), or null. */
  speeds: Float32Array | null;
  attributes: Map<string, Attribute>;
}

export interface Topology {
  /** 4m words: the (low, high) words of the ids of each spring's two ends. */
  words: Uint32Array;
  m: number;
}

export class FormatError extends Error {}

function magic(view: DataView): string {
  return String.fromCharCode(view.getUint8(0), view.getUint8(1), view.getUint8(2), view.getUint8(3));
}

/** The id of particle i of the frame. */
export function idAt(frame: Frame, i: number): number {
  const w = frame.idWords;
  return w ? w[2 * i] + w[2 * i + 1] * TWO_32 : i;
}

/** The index in the frame of the particle of id `id` (ids are ascending: a binary search), or −1. */
export function indexOfId(frame: Frame, id: number): number {
  const w = frame.idWords;
  if (!w) return Number.isInteger(id) && id >= 0 && id < frame.n ? id : -1;
  let lo = 0;
  let hi = frame.n - 1;
  while (lo <= hi) {
    const mid = (lo + hi) >> 1;
    const v = w[2 * mid] + w[2 * mid + 1] * TWO_32;
    if (v === id) return mid;
    if (v < id) lo = mid + 1;
    else hi = mid - 1;
  }
  return -1;
}

/** Reads a frame message, checking its size, header, ids and attribute
 * blocks; arrays are views, not copies. */
export function decodeFrame(buffer: ArrayBuffer): Frame {
  if (buffer.byteLength < FRAME_HEADER_BYTES) {
    throw new FormatError(`frame message of ${buffer.byteLength} bytes is shorter than its header`);
  }
  const view = new DataView(buffer);
  if (magic(view) !== FRAME_MAGIC) throw new FormatError("not a frame message (bad magic)");
  const version = view.getUint32(4, true);
  if (version !== VERSION) throw new FormatError(`frame format version ${version}, expected ${VERSION}`);
  const index = view.getUint32(8, true);
  const n = view.getUint32(12, true);
  const dim = view.getUint32(16, true);
  const flags = view.getUint32(20, true);
  const time = view.getFloat64(24, true);
  const k = view.getUint32(32, true);
  if (dim !== 2 && dim !== 3) throw new FormatError(`dim ${dim} is neither 2 nor 3`);
  if (n > MAX_PARTICLES) {
    throw new FormatError(`a frame of ${n.toLocaleString("en")} particles: more than this viewer draws (${MAX_PARTICLES.toLocaleString("en")})`);
  }
  if (k > MAX_ATTRIBUTES || flags > 7) {
    throw new FormatError(`a frame of ${k} attributes and flags ${flags}: not one this viewer reads`);
  }
  let at = FRAME_HEADER_BYTES;
  const take = (words: number, what: string): number => {
    const start = at;
    if (start + 4 * words > buffer.byteLength) {
      throw new FormatError(`frame message of ${buffer.byteLength} bytes ends inside its ${what} (${n} particles)`);
    }
    at += 4 * words;
    return start;
  };
  const positions = new Float32Array(buffer, take(n * dim, "positions"), n * dim);
  const velocities = flags & 1 ? new Float32Array(buffer, take(n * dim, "velocities"), n * dim) : null;
  let idWords: Uint32Array | null = null;
  if (flags & 2) {
    idWords = new Uint32Array(buffer, take(2 * n, "ids"), 2 * n);
    let previous = -1;
    for (let i = 0; i < n; i++) {
      const hi = idWords[2 * i + 1];
      const id = idWords[2 * i] + hi * TWO_32;
      if (hi >= MAX_HIGH_WORD || id <= previous) {
        throw new FormatError(`particle ${i}'s id is not above the one before it, or not below 2^53`);
      }
      previous = id;
    }
  }
  const speeds = flags & 4 ? new Float32Array(buffer, take(n, "speeds"), n) : null;
  const attributes = new Map<string, Attribute>();
  for (let b = 0; b < k; b++) {
    const head = take(2, "attribute header");
    const width = view.getUint32(head, true);
    const length = view.getUint32(head + 4, true);
    if (width < 1 || width > MAX_WIDTH || length < 1 || length > 64) {
      throw new FormatError(`attribute block ${b}: width ${width} and name length ${length}`);
    }
    const nameAt = take(Math.ceil(length / 4), "attribute name");
    const name = String.fromCharCode(...new Uint8Array(buffer, nameAt, length));
    if (!NAME.test(name) || attributes.has(name)) {
      throw new FormatError(`attribute block ${b}: ${JSON.stringify(name)} is not an attribute name, or is named twice`);
    }
    const values = new Float32Array(buffer, take(n * width, `attribute ${name}`), n * width);
    attributes.set(name, { width, values });
  }
  if (at !== buffer.byteLength) {
    throw new FormatError(`frame message of ${buffer.byteLength} bytes, expected ${at} for ${n} particles`);
  }
  return { index, time, n, dim, positions, velocities, idWords, speeds, attributes };
}

export interface FrameParts {
  index: number;
  time: number;
  dim: number;
  positions: Float32Array;
  velocities?: Float32Array | null;
  ids?: number[] | null;
  speeds?: Float32Array | null;
  attributes?: [string, number, Float32Array][];
}

/** Writes a frame message (the server's format; used by the tests). */
export function encodeFrame(f: FrameParts): ArrayBuffer {
  const n = f.positions.length / f.dim;
  const attributes = f.attributes ?? [];
  let size = FRAME_HEADER_BYTES + 4 * f.positions.length;
  if (f.velocities) size += 4 * f.velocities.length;
  if (f.ids) size += 8 * n;
  if (f.speeds) size += 4 * n;
  for (const [name, width] of attributes) size += 8 + 4 * Math.ceil(name.length / 4) + 4 * n * width;
  const buffer = new ArrayBuffer(size);
  const view = new DataView(buffer);
  for (let i = 0; i < 4; i++) view.setUint8(i, FRAME_MAGIC.charCodeAt(i));
  view.setUint32(4, VERSION, true);
  view.setUint32(8, f.index, true);
  view.setUint32(12, n, true);
  view.setUint32(16, f.dim, true);
  view.setUint32(20, (f.velocities ? 1 : 0) | (f.ids ? 2 : 0) | (f.speeds ? 4 : 0), true);
  view.setFloat64(24, f.time, true);
  view.setUint32(32, attributes.length, true);
  let at = FRAME_HEADER_BYTES;
  const floats = (a: Float32Array) => {
    new Float32Array(buffer, at, a.length).set(a);
    at += 4 * a.length;
  };
  floats(f.positions);
  if (f.velocities) floats(f.velocities);
  if (f.ids) {
    for (const id of f.ids) {
      view.setUint32(at, id % TWO_32, true);
      view.setUint32(at + 4, Math.floor(id / TWO_32), true);
      at += 8;
    }
  }
  if (f.speeds) floats(f.speeds);
  for (const [name, width, values] of attributes) {
    view.setUint32(at, width, true);
    view.setUint32(at + 4, name.length, true);
    at += 8;
    for (let i = 0; i < name.length; i++) view.setUint8(at + i, name.charCodeAt(i));
    at += 4 * Math.ceil(name.length / 4);
    floats(values);
  }
  return buffer;
}

/** Reads the topology message. */
export function decodeTopology(buffer: ArrayBuffer): Topology {
  if (buffer.byteLength < 16) throw new FormatError("topology message shorter than its header");
  const view = new DataView(buffer);
  if (magic(view) !== TOPOLOGY_MAGIC) throw new FormatError("not a topology message (bad magic)");
  const version = view.getUint32(4, true);
  if (version !== VERSION) throw new FormatError(`topology format version ${version}, expected ${VERSION}`);
  const m = view.getUint32(8, true);
  if (m > MAX_SPRINGS) throw new FormatError(`${m} springs: more than this viewer draws (${MAX_SPRINGS})`);
  if (buffer.byteLength !== 16 + 16 * m) {
    throw new FormatError(`topology message of ${buffer.byteLength} bytes, expected ${16 + 16 * m} for ${m} springs`);
  }
  const words = new Uint32Array(buffer, 16, 4 * m);
  for (let i = 1; i < words.length; i += 2) {
    if (words[i] >= MAX_HIGH_WORD) throw new FormatError(`spring ${i >> 2} names a particle id beyond 2^53`);
  }
  return { words, m };
}

/** The index pairs, in `frame`, of the springs whose two ends are alive in
 * it, written into `out` (which must hold 2m); returns how many indices
 * were written (twice the springs drawn). */
export function springIndices(frame: Frame, topology: Topology, out: Uint32Array): number {
  const w = topology.words;
  let count = 0;
  for (let s = 0; s < topology.m; s++) {
    const a = indexOfId(frame, w[4 * s] + w[4 * s + 1] * TWO_32);
    if (a < 0) continue;
    const b = indexOfId(frame, w[4 * s + 2] + w[4 * s + 3] * TWO_32);
    if (b < 0) continue;
    out[count++] = a;
    out[count++] = b;
  }
  return count;
}

/** The first n positions as n × 3 (2-D gets z = 0), into `out` (which must hold 3n). */
export function toXYZ(positions: Float32Array, dim: number, out?: Float32Array): Float32Array {
  const n = positions.length / dim;
  const xyz = out && out.length >= 3 * n ? out : new Float32Array(3 * n);
  if (dim === 3) {
    xyz.set(positions);
  } else {
    for (let i = 0; i < n; i++) {
      xyz[3 * i] = positions[2 * i];
      xyz[3 * i + 1] = positions[2 * i + 1];
      xyz[3 * i + 2] = 0;
    }
  }
  return xyz;
}
