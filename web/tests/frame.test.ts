import { describe, expect, it } from "vitest";
import {
  decodeFrame,
  decodeTopology,
  encodeFrame,
  FormatError,
  idAt,
  indexOfId,
  MAX_PARTICLES,
  springIndices,
  toXYZ,
} from "../src/frame";

/** A header written byte by byte, independently of encodeFrame. */
function header(v: DataView, n: number, dim: number, flags: number, k: number): void {
  [77, 79, 84, 70].forEach((c, i) => v.setUint8(i, c)); // "MOTF"
  v.setUint32(4, 2, true);
  v.setUint32(8, 42, true);
  v.setUint32(12, n, true);
  v.setUint32(16, dim, true);
  v.setUint32(20, flags, true);
  v.setFloat64(24, 0.75, true);
  v.setUint32(32, k, true);
}

/** 2 particles in 3-D with velocities, ids 7 and 2^40 + 5, speeds, and an
 * attribute "age" (width 1) and "color" (width 3), laid out by hand. */
function handMade(): ArrayBuffer {
  const size = 40 + 24 + 24 + 16 + 8 + (8 + 4 + 8) + (8 + 8 + 24);
  const buf = new ArrayBuffer(size);
  const v = new DataView(buf);
  header(v, 2, 3, 7, 2);
  let at = 40;
  const f32 = (x: number) => {
    v.setFloat32(at, x, true);
    at += 4;
  };
  [1, 2, 3, 4, 5, 6].forEach(f32);
  [-1, -2, -3, -4, -5, -6].forEach(f32);
  v.setUint32(at, 7, true); // id 7: low word, high word
  v.setUint32(at + 4, 0, true);
  v.setUint32(at + 8, 5, true); // id 2^40 + 5
  v.setUint32(at + 12, 256, true);
  at += 16;
  [Math.sqrt(14), Math.sqrt(77)].forEach(f32);
  v.setUint32(at, 1, true); // width
  v.setUint32(at + 4, 3, true); // name length
  "age".split("").forEach((c, i) => v.setUint8(at + 8 + i, c.charCodeAt(0)));
  at += 12;
  [0.5, 1.5].forEach(f32);
  v.setUint32(at, 3, true);
  v.setUint32(at + 4, 5, true);
  "color".split("").forEach((c, i) => v.setUint8(at + 8 + i, c.charCodeAt(0)));
  at += 16;
  [1, 0, 0, 0, 0.5, 1].forEach(f32);
  expect(at).toBe(size);
  return buf;
}

describe("frames", () => {
  it("decode the documented layout", () => {
    const f = decodeFrame(handMade());
    expect([f.index, f.time, f.n, f.dim]).toEqual([42, 0.75, 2, 3]);
    expect(Array.from(f.positions)).toEqual([1, 2, 3, 4, 5, 6]);
    expect(Array.from(f.velocities!)).toEqual([-1, -2, -3, -4, -5, -6]);
    expect([idAt(f, 0), idAt(f, 1)]).toEqual([7, 2 ** 40 + 5]);
    expect(Array.from(f.speeds!)).toEqual([Math.fround(Math.sqrt(14)), Math.fround(Math.sqrt(77))]);
    expect(f.attributes.get("age")!.width).toBe(1);
    expect(Array.from(f.attributes.get("age")!.values)).toEqual([0.5, 1.5]);
    expect(f.attributes.get("color")!.width).toBe(3);
    expect(Array.from(f.attributes.get("color")!.values)).toEqual([1, 0, 0, 0, 0.5, 1]);
  });

  it("round-trip through encodeFrame, byte for byte", () => {
    const parts = {
      index: 7,
      time: 1 / 3,
      dim: 2,
      positions: new Float32Array([0.5, 1.5, 2.5, 3.5]),
      ids: [3, 9],
      attributes: [["temperature", 1, new Float32Array([300, 310])]] as [string, number, Float32Array][],
    };
    const a = decodeFrame(encodeFrame(parts));
    expect(a.velocities).toBeNull();
    expect(a.speeds).toBeNull();
    expect(a.time).toBe(1 / 3);
    expect([idAt(a, 0), idAt(a, 1)]).toEqual([3, 9]);
    expect(Array.from(a.attributes.get("temperature")!.values)).toEqual([300, 310]);
    const again = encodeFrame({
      ...a,
      ids: [idAt(a, 0), idAt(a, 1)],
      attributes: [["temperature", 1, a.attributes.get("temperature")!.values]],
    });
    expect(new Uint8Array(again)).toEqual(new Uint8Array(encodeFrame(parts)));
  });

  it("frames without ids have ids 0..n-1, and frames of no particles decode", () => {
    const f = decodeFrame(encodeFrame({ index: 0, time: 0, dim: 3, positions: new Float32Array(9) }));
    expect(f.idWords).toBeNull();
    expect([idAt(f, 0), idAt(f, 2), indexOfId(f, 2), indexOfId(f, 3), indexOfId(f, -1)]).toEqual([0, 2, 2, -1, -1]);
    const empty = decodeFrame(encodeFrame({ index: 1, time: 0, dim: 2, positions: new Float32Array(0), ids: [] }));
    expect(empty.n).toBe(0);
  });

  it("find particles by id among ascending ids", () => {
    const ids = [2, 3, 10, 11, 2 ** 33, 2 ** 52];
    const f = decodeFrame(encodeFrame({ index: 0, time: 0, dim: 2, positions: new Float32Array(12), ids }));
    ids.forEach((id, i) => expect(indexOfId(f, id)).toBe(i));
    for (const missing of [0, 1, 4, 12, 2 ** 33 + 1, 2 ** 53]) expect(indexOfId(f, missing)).toBe(-1);
  });

  it("refuse wrong magic, version, dimension and size", () => {
    const bad = (edit: (v: DataView) => void, buf = handMade()) => {
      edit(new DataView(buf));
      return () => decodeFrame(buf);
    };
    expect(bad((v) => v.setUint8(0, 88))).toThrow(/magic/);
    expect(bad((v) => v.setUint32(4, 1, true))).toThrow(/version 1/);
    expect(bad((v) => v.setUint32(16, 4, true))).toThrow(/dim 4/);
    expect(bad((v) => v.setUint32(12, 3, true))).toThrow(FormatError);
    const plain = new Uint8Array(encodeFrame({ index: 0, time: 0, dim: 2, positions: new Float32Array(4) }));
    const longer = new Uint8Array(plain.length + 4);
    longer.set(plain);
    expect(() => decodeFrame(longer.buffer)).toThrow(/of 60 bytes, expected 56/);
    expect(bad((v) => v.setUint32(12, 1, true))).toThrow(FormatError);
    expect(() => decodeFrame(new ArrayBuffer(8))).toThrow(FormatError);
    expect(() => decodeFrame(handMade().slice(0, 100))).toThrow(/ends inside/);
  });

  it("refuse a huge n with a clear message before reading anything", () => {
    const buf = new ArrayBuffer(40);
    header(new DataView(buf), 4_000_000_000, 3, 0, 0);
    expect(() => decodeFrame(buf)).toThrow(/4,000,000,000 particles: more than this viewer draws \(16,777,216\)/);
    header(new DataView(buf), MAX_PARTICLES + 1, 3, 0, 0);
    expect(() => decodeFrame(buf)).toThrow(/more than this viewer draws/);
  });

  it("refuse ids that are not ascending, or beyond 2^53", () => {
    const make = (ids: number[]) => encodeFrame({ index: 0, time: 0, dim: 2, positions: new Float32Array(2 * ids.length), ids });
    expect(() => decodeFrame(make([1, 1]))).toThrow(/id is not above/);
    expect(() => decodeFrame(make([5, 2]))).toThrow(/id is not above/);
    const big = make([0]);
    new DataView(big).setUint32(40 + 8 + 4, 1 << 21, true); // the high word of the id
    expect(() => decodeFrame(big)).toThrow(/2\^53/);
  });

  it("refuse bad attribute blocks", () => {
    const edit = (at: number, value: number, kind: "u32" | "u8" = "u32") => {
      const buf = handMade();
      const v = new DataView(buf);
      if (kind === "u32") v.setUint32(at, value, true);
      else v.setUint8(at, value);
      return () => decodeFrame(buf);
    };
    const block = 40 + 24 + 24 + 16 + 8; // the first attribute block
    expect(edit(block, 0)).toThrow(/width 0/);
    expect(edit(block, 17)).toThrow(/width 17/);
    expect(edit(block + 4, 65)).toThrow(/name length 65/);
    expect(edit(block + 8, "A".charCodeAt(0), "u8")).toThrow(/not an attribute name/);
    expect(edit(block + 8 + 12 + 8, "a".charCodeAt(0), "u8")).not.toThrow(); // "color" -> "aolor"
    expect(edit(32, 3)).toThrow(FormatError); // a third block that is not there
    expect(edit(32, 17)).toThrow(/17 attributes/);
    expect(edit(20, 8)).toThrow(/flags 8/);
  });

  it("pad 2-D positions with z = 0, into a longer buffer", () => {
    expect(Array.from(toXYZ(new Float32Array([1, 2, 3, 4]), 2))).toEqual([1, 2, 0, 3, 4, 0]);
    const out = new Float32Array(12);
    expect(toXYZ(new Float32Array([1, 2, 3, 4, 5, 6]), 3, out)).toBe(out);
  });
});

describe("topology", () => {
  function topo(ids: number[]): ArrayBuffer {
    const buf = new ArrayBuffer(16 + 8 * ids.length);
    const v = new DataView(buf);
    [77, 79, 84, 84].forEach((c, i) => v.setUint8(i, c)); // "MOTT"
    v.setUint32(4, 2, true);
    v.setUint32(8, ids.length / 2, true);
    ids.forEach((id, i) => {
      v.setUint32(16 + 8 * i, id % 2 ** 32, true);
      v.setUint32(20 + 8 * i, Math.floor(id / 2 ** 32), true);
    });
    return buf;
  }
  it("decodes spring ends as ids", () => {
    const t = decodeTopology(topo([0, 1, 1, 2 ** 35]));
    expect(t.m).toBe(2);
    expect(Array.from(t.words)).toEqual([0, 0, 1, 0, 1, 0, 0, 8]);
  });
  it("refuses a wrong size and ids beyond 2^53", () => {
    expect(() => decodeTopology(topo([0, 1]).slice(0, 20))).toThrow(/expected 32/);
    expect(() => decodeTopology(topo([0, 2 ** 53]))).toThrow(/2\^53/);
  });
  it("maps springs to the indices of a frame and drops those whose ends died", () => {
    const t = decodeTopology(topo([0, 1, 1, 2, 2, 5, 5, 9, 9, 0]));
    // ids 0, 2, 5, 9 alive (1 died): springs 2-5 and 5-9 and 9-0 are drawn
    const f = decodeFrame(encodeFrame({ index: 0, time: 0, dim: 2, positions: new Float32Array(8), ids: [0, 2, 5, 9] }));
    const out = new Uint32Array(10);
    const count = springIndices(f, t, out);
    expect(Array.from(out.slice(0, count))).toEqual([1, 2, 2, 3, 3, 0]);
  });
});
