/**
 * The binary messages of the viewer (all little-endian).
 *
 * Frame ("MOTF"), one per simulation frame:
 *
 * | offset | type            | meaning                               |
 * |--------|-----------------|---------------------------------------|
 * | 0      | 4 bytes         | magic "MOTF"                          |
 * | 4      | u32             | format version (1)                    |
 * | 8      | u32             | frame index                           |
 * | 12     | u32             | n, particles                          |
 * | 16     | u32             | dim, 2 or 3                           |
 * | 20     | u32             | flags: bit 0 = velocities follow      |
 * | 24     | f64             | simulated time (s)                    |
 * | 32     | f32 × n·dim     | positions (m), particle after particle |
 * | …      | f32 × n·dim     | velocities (m/s), if flag bit 0       |
 *
 * Topology ("MOTT"), sent once: magic, u32 version, u32 n, u32 m, then
 * u32 × 2m particle index pairs of the springs.
 */

export const FRAME_MAGIC = "MOTF";
export const TOPOLOGY_MAGIC = "MOTT";
export const VERSION = 1;
export const FRAME_HEADER_BYTES = 32;

export interface Frame {
  index: number;
  time: number;
  n: number;
  dim: number;
  /** n·dim positions (m), a view into the message. */
  positions: Float32Array;
  /** n·dim velocities (m/s), or null. */
  velocities: Float32Array | null;
}

export interface Topology {
  n: number;
  /** 2m particle indices, spring after spring. */
  pairs: Uint32Array;
}

export class FormatError extends Error {}

function magic(view: DataView): string {
  return String.fromCharCode(view.getUint8(0), view.getUint8(1), view.getUint8(2), view.getUint8(3));
}

/** Reads a frame message, checking its size and header; arrays are views, not copies. */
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
  if (dim !== 2 && dim !== 3) throw new FormatError(`dim ${dim} is neither 2 nor 3`);
  const count = n * dim;
  const hasVelocities = (flags & 1) !== 0;
  const expected = FRAME_HEADER_BYTES + 4 * count * (hasVelocities ? 2 : 1);
  if (buffer.byteLength !== expected) {
    throw new FormatError(`frame message of ${buffer.byteLength} bytes, expected ${expected} for ${n} particles`);
  }
  const positions = new Float32Array(buffer, FRAME_HEADER_BYTES, count);
  const velocities = hasVelocities ? new Float32Array(buffer, FRAME_HEADER_BYTES + 4 * count, count) : null;
  return { index, time, n, dim, positions, velocities };
}

/** Writes a frame message (the server's format; used by the tests). */
export function encodeFrame(frame: Omit<Frame, "n"> & { n?: number }): ArrayBuffer {
  const count = frame.positions.length;
  const n = frame.n ?? count / frame.dim;
  const hasVelocities = frame.velocities !== null;
  const buffer = new ArrayBuffer(FRAME_HEADER_BYTES + 4 * count * (hasVelocities ? 2 : 1));
  const view = new DataView(buffer);
  for (let i = 0; i < 4; i++) view.setUint8(i, FRAME_MAGIC.charCodeAt(i));
  view.setUint32(4, VERSION, true);
  view.setUint32(8, frame.index, true);
  view.setUint32(12, n, true);
  view.setUint32(16, frame.dim, true);
  view.setUint32(20, hasVelocities ? 1 : 0, true);
  view.setFloat64(24, frame.time, true);
  new Float32Array(buffer, FRAME_HEADER_BYTES, count).set(frame.positions);
  if (frame.velocities) new Float32Array(buffer, FRAME_HEADER_BYTES + 4 * count, count).set(frame.velocities);
  return buffer;
}

/** Reads the topology message. */
export function decodeTopology(buffer: ArrayBuffer): Topology {
  if (buffer.byteLength < 16) throw new FormatError("topology message shorter than its header");
  const view = new DataView(buffer);
  if (magic(view) !== TOPOLOGY_MAGIC) throw new FormatError("not a topology message (bad magic)");
  const version = view.getUint32(4, true);
  if (version !== VERSION) throw new FormatError(`topology format version ${version}, expected ${VERSION}`);
  const n = view.getUint32(8, true);
  const m = view.getUint32(12, true);
  if (buffer.byteLength !== 16 + 8 * m) {
    throw new FormatError(`topology message of ${buffer.byteLength} bytes, expected ${16 + 8 * m} for ${m} springs`);
  }
  const pairs = new Uint32Array(buffer, 16, 2 * m);
  for (let i = 0; i < pairs.length; i++) {
    if (pairs[i] >= n) throw new FormatError(`spring ${i >> 1} names particle ${pairs[i]} of ${n}`);
  }
  return { n, pairs };
}

/** Positions as n × 3 (2-D gets z = 0), into `out` when it fits. */
export function toXYZ(positions: Float32Array, dim: number, out?: Float32Array): Float32Array {
  const n = positions.length / dim;
  const xyz = out && out.length === 3 * n ? out : new Float32Array(3 * n);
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
