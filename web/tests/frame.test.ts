import { describe, expect, it } from "vitest";
import { decodeFrame, decodeTopology, encodeFrame, FormatError, toXYZ } from "../src/frame";

/** A frame written byte by byte, independently of encodeFrame. */
function handMade(): ArrayBuffer {
  const buf = new ArrayBuffer(32 + 4 * 6 * 2);
  const v = new DataView(buf);
  [77, 79, 84, 70].forEach((c, i) => v.setUint8(i, c)); // "MOTF"
  v.setUint32(4, 1, true);
  v.setUint32(8, 42, true);
  v.setUint32(12, 2, true);
  v.setUint32(16, 3, true);
  v.setUint32(20, 1, true);
  v.setFloat64(24, 0.75, true);
  [1, 2, 3, 4, 5, 6].forEach((x, i) => v.setFloat32(32 + 4 * i, x, true));
  [-1, -2, -3, -4, -5, -6].forEach((x, i) => v.setFloat32(56 + 4 * i, x, true));
  return buf;
}

describe("frames", () => {
  it("decode the documented layout", () => {
    const f = decodeFrame(handMade());
    expect(f.index).toBe(42);
    expect(f.time).toBe(0.75);
    expect(f.n).toBe(2);
    expect(f.dim).toBe(3);
    expect(Array.from(f.positions)).toEqual([1, 2, 3, 4, 5, 6]);
    expect(Array.from(f.velocities!)).toEqual([-1, -2, -3, -4, -5, -6]);
  });

  it("round-trip through encodeFrame, with and without velocities", () => {
    const positions = new Float32Array([0.5, 1.5, 2.5, 3.5]);
    const a = decodeFrame(encodeFrame({ index: 7, time: 1 / 3, dim: 2, positions, velocities: null }));
    expect(a.velocities).toBeNull();
    expect(a.time).toBe(1 / 3);
    expect(Array.from(a.positions)).toEqual([0.5, 1.5, 2.5, 3.5]);
    expect(new Uint8Array(encodeFrame({ ...a, velocities: null }))).toEqual(
      new Uint8Array(encodeFrame({ index: 7, time: 1 / 3, dim: 2, positions, velocities: null })),
    );
  });

  it("refuse wrong magic, version, dimension and size", () => {
    const bad = (edit: (v: DataView) => void, buf = handMade()) => {
      edit(new DataView(buf));
      return () => decodeFrame(buf);
    };
    expect(bad((v) => v.setUint8(0, 88))).toThrow(/magic/);
    expect(bad((v) => v.setUint32(4, 2, true))).toThrow(/version 2/);
    expect(bad((v) => v.setUint32(16, 4, true))).toThrow(/dim 4/);
    expect(bad((v) => v.setUint32(12, 3, true))).toThrow(/expected/);
    expect(() => decodeFrame(new ArrayBuffer(8))).toThrow(FormatError);
  });

  it("pad 2-D positions with z = 0", () => {
    expect(Array.from(toXYZ(new Float32Array([1, 2, 3, 4]), 2))).toEqual([1, 2, 0, 3, 4, 0]);
    const out = new Float32Array(6);
    expect(toXYZ(new Float32Array([1, 2, 3, 4, 5, 6]), 3, out)).toBe(out);
  });
});

describe("topology", () => {
  function topo(n: number, pairs: number[]): ArrayBuffer {
    const buf = new ArrayBuffer(16 + 4 * pairs.length);
    const v = new DataView(buf);
    [77, 79, 84, 84].forEach((c, i) => v.setUint8(i, c)); // "MOTT"
    v.setUint32(4, 1, true);
    v.setUint32(8, n, true);
    v.setUint32(12, pairs.length / 2, true);
    pairs.forEach((p, i) => v.setUint32(16 + 4 * i, p, true));
    return buf;
  }
  it("decodes spring pairs", () => {
    const t = decodeTopology(topo(3, [0, 1, 1, 2]));
    expect(t.n).toBe(3);
    expect(Array.from(t.pairs)).toEqual([0, 1, 1, 2]);
  });
  it("refuses a spring to a particle that does not exist", () => {
    expect(() => decodeTopology(topo(2, [0, 2]))).toThrow(/particle 2 of 2/);
  });
});
