import { describe, expect, it } from "vitest";
import { colorModes, includeFor, Painter, parseMode, sizesOf } from "../src/coloring";
import { decodeFrame, encodeFrame } from "../src/frame";
import { parseRamps, rampAt, rampGradient } from "../src/ramps";

function frame(ids: number[], attributes: [string, number, number[]][] = []) {
  return decodeFrame(
    encodeFrame({
      index: 0,
      time: 0,
      dim: 3,
      positions: new Float32Array(3 * ids.length),
      ids,
      attributes: attributes.map(([name, width, values]) => [name, width, new Float32Array(values)]),
    }),
  );
}

// a colour ramp: white-yellow at birth, orange at 0.5, dark red at death
const COLOR = [
  [0.0, 1.0, 1.0, 0.6],
  [0.5, 1.0, 0.5, 0.0],
  [1.0, 0.2, 0.0, 0.0],
];
// a size ramp: full size until 0.25, then shrinking to nothing at 1
const SIZE = [
  [0.25, 1.0],
  [1.0, 0.0],
];

describe("a ramp", () => {
  it("is linear between keys and holds the end keys' values outside them (worked by hand)", () => {
    const out = [0, 0, 0];
    // a = 0.25: halfway from key 0 to key 1
    rampAt(COLOR, 0.25, out);
    expect(out).toEqual([1.0, 0.75, 0.3]);
    // a = 0.75: halfway from key 1 to key 2
    rampAt(COLOR, 0.75, out);
    expect(out[0]).toBeCloseTo(0.6, 12);
    expect(out[1]).toBeCloseTo(0.25, 12);
    expect(out[2]).toBe(0);
    const s = [0];
    for (const [a, want] of [
      [0.0, 1.0], // before the first key: held
      [0.25, 1.0],
      [0.4, 0.8], // 1 - (0.4 - 0.25) / 0.75
      [1.0, 0.0],
      [1.5, 0.0], // after the last: held
      [NaN, 1.0], // NaN: the value at 0
    ]) {
      rampAt(SIZE, a, s);
      expect(s[0]).toBeCloseTo(want, 12);
    }
  });

  it("refuses rows that are not a ramp", () => {
    expect(parseRamps(null)).toEqual({});
    expect(parseRamps({ color: COLOR, size: null })).toEqual({ color: COLOR });
    expect(() => parseRamps({ colour: COLOR })).toThrow(/unknown ramp colour/);
    expect(() => parseRamps({ size: [] })).toThrow(/keys/);
    expect(() => parseRamps({ size: [[0.5, 1], [0.5, 2]] })).toThrow(/position 0.5/);
    expect(() => parseRamps({ size: [[1.5, 1]] })).toThrow(/position 1.5/);
    expect(() => parseRamps({ color: [[0, 1, 1]] })).toThrow(/4 finite numbers/);
    expect(() => parseRamps({ size: [[0, "1"]] })).toThrow(/2 finite numbers/);
  });

  it("gives the legend a gradient through its keys", () => {
    expect(rampGradient(COLOR)).toBe(
      "linear-gradient(to right, rgb(255, 255, 153) 0%, rgb(255, 255, 153) 0%, rgb(255, 128, 0) 50%, rgb(51, 0, 0) 100%, rgb(51, 0, 0) 100%)",
    );
  });
});

describe("drawing with ramps", () => {
  const f = frame(
    [0, 1, 2, 3, 4],
    [
      ["age", 1, [0, 1, 3, 4, 7]],
      ["lifetime", 1, [4, 4, 4, 4, Infinity]],
      ["radius", 1, [0.5, 0.5, 0.5, 0.5, 0.5]],
    ],
  );

  it("offers colour over life first where a colour ramp is set, and asks for ages", () => {
    const attributes = [
      { name: "age", width: 1 },
      { name: "lifetime", width: 1 },
      { name: "radius", width: 1 },
    ];
    expect(colorModes(true, 3, attributes, { color: COLOR })[0]).toEqual(["ramp", "color over life"]);
    expect(colorModes(true, 3, attributes).map((m) => m[0])).not.toContain("ramp");
    expect(parseMode("ramp")).toEqual({ kind: "ramp" });
    expect(includeFor({ kind: "ramp" }, attributes, { color: COLOR }).attributes).toEqual(["radius", "age", "lifetime"]);
    // a size ramp needs the ages whatever the colour mode
    expect(includeFor({ kind: "speed" }, attributes, { size: SIZE }).attributes).toEqual(["radius", "age", "lifetime"]);
    expect(includeFor({ kind: "speed" }, attributes, {}).attributes).toEqual(["radius"]);
  });

  it("colours each particle by the ramp at age / lifetime; an immortal one as at 0", () => {
    const rgb = new Float32Array(3 * f.n);
    const legend = new Painter({ kind: "ramp" }, [], { color: COLOR }).paint(f, rgb);
    expect(legend).toMatchObject({ kind: "bar", lo: 0, hi: 1 });
    // normalised ages 0, 0.25, 0.75, 1 and (immortal) 0
    const want = [
      [1.0, 1.0, 0.6],
      [1.0, 0.75, 0.3],
      [0.6, 0.25, 0.0],
      [0.2, 0.0, 0.0],
      [1.0, 1.0, 0.6],
    ];
    want.forEach((c, i) => c.forEach((x, k) => expect(rgb[3 * i + k]).toBeCloseTo(x, 6)));
  });

  it("a multiply blend scales each particle's own colour by the ramp", () => {
    const g = frame(
      [0, 1],
      [
        ["age", 1, [1, 3]],
        ["lifetime", 1, [4, 4]],
        ["color", 3, [1, 0.2, 0.1, 0.3, 1, 0.4]],
      ],
    );
    const ramps = { color: COLOR, color_blend: "multiply" as const };
    expect(parseRamps({ color: COLOR, color_blend: "multiply" })).toEqual(ramps);
    expect(() => parseRamps({ color: COLOR, color_blend: "add" })).toThrow(/color_blend/);
    const attributes = ["age", "lifetime"].map((name) => ({ name, width: 1 }));
    expect(includeFor({ kind: "ramp" }, [...attributes, { name: "color", width: 3 }], ramps).attributes).toEqual(["age", "lifetime", "color"]);
    const rgb = new Float32Array(6);
    new Painter({ kind: "ramp" }, [], ramps).paint(g, rgb);
    // a = 0.25: ramp (1, 0.75, 0.3) times (1, 0.2, 0.1); a = 0.75: (0.6, 0.25, 0) times (0.3, 1, 0.4)
    [1 * 1, 0.75 * 0.2, 0.3 * 0.1, 0.6 * 0.3, 0.25 * 1, 0].forEach((x, j) => expect(rgb[j]).toBeCloseTo(x, 6));
  });

  it("without ages in the frame, every particle takes the value at 0", () => {
    const g = frame([0, 1], [["radius", 1, [1, 1]]]);
    const rgb = new Float32Array(6);
    new Painter({ kind: "ramp" }, [], { color: COLOR }).paint(g, rgb);
    expect(Array.from(rgb)).toEqual([1, 1, 0.6, 1, 1, 0.6].map(Math.fround));
  });

  it("scales each drawn diameter by the size ramp at age / lifetime", () => {
    const sizes = new Float32Array(f.n);
    sizesOf(f, [], 0.01, new Int32Array(f.n), sizes, SIZE, new Float32Array(f.n));
    // diameter 1 m times 1, 1, 1/3, 0 and (immortal) 1
    [1, 1, 1 / 3, 0, 1].forEach((x, i) => expect(sizes[i]).toBeCloseTo(x, 6));
    sizesOf(f, [], 0.01, new Int32Array(f.n), sizes);
    expect(Array.from(sizes)).toEqual([1, 1, 1, 1, 1]);
  });
});
