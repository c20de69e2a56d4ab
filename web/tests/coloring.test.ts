import { describe, expect, it } from "vitest";
import { BORN_LATER, channel, colorModes, includeFor, normalisedAge, Painter, parseMode, setOf, sizesOf } from "../src/coloring";
import { categorical } from "../src/colormap";
import { decodeFrame, encodeFrame } from "../src/frame";

// matplotlib 3.11: matplotlib.colormaps["viridis"](t)[:3] at t = 0, 0.25, 0.5, 0.75, 1.0
const MATPLOTLIB: [number, [number, number, number]][] = [
  [0.0, [0.267004, 0.004874, 0.329415]],
  [0.25, [0.229739, 0.322361, 0.545706]],
  [0.5, [0.127568, 0.566949, 0.550556]],
  [0.75, [0.369214, 0.788888, 0.382914]],
  [1.0, [0.993248, 0.906157, 0.143936]],
];

function frame(ids: number[], attributes: [string, number, number[]][] = []) {
  return decodeFrame(
    encodeFrame({
      index: 0,
      time: 0,
      dim: 3,
      positions: new Float32Array(3 * ids.length).map((_, i) => i),
      ids,
      attributes: attributes.map(([name, width, values]) => [name, width, new Float32Array(values)]),
    }),
  );
}

describe("normalised age", () => {
  it("is age / lifetime, clamped to [0, 1]; immortal particles stay young", () => {
    const age = new Float32Array([0, 1, 2, 5, 3, 0]);
    const life = new Float32Array([4, 4, 4, 4, Infinity, 0]);
    expect(Array.from(normalisedAge(age, life))).toEqual([0, 0.25, 0.5, 1, 0, 0]);
  });

  it("colours by age are viridis (matplotlib's) of age / lifetime", () => {
    const lifetime = 2.0;
    const ages = MATPLOTLIB.map(([t]) => t * lifetime);
    const f = frame(
      [10, 11, 12, 13, 14],
      [
        ["age", 1, ages],
        ["lifetime", 1, ages.map(() => lifetime)],
      ],
    );
    const rgb = new Float32Array(3 * f.n);
    const legend = new Painter(parseMode("age"), []).paint(f, rgb);
    expect(legend).toMatchObject({ kind: "bar", lo: 0, hi: 1 });
    MATPLOTLIB.forEach(([, c], i) => {
      // the page's map is linear between 11 of matplotlib's samples: within 0.005
      for (let k = 0; k < 3; k++) expect(Math.abs(rgb[3 * i + k] - c[k])).toBeLessThan(0.005);
    });
  });

  it("without age and lifetime in the frame, the mode says so and paints a constant", () => {
    const f = frame([0, 1], [["age", 1, [1, 2]]]);
    const legend = new Painter(parseMode("age"), []).paint(f, new Float32Array(6));
    expect(legend).toEqual({ kind: "none", note: "this frame has no age and lifetime attributes" });
  });
});

describe("modes", () => {
  it("offer age only with both attributes, and every component of a wide one", () => {
    const values = colorModes(true, 3, [
      { name: "age", width: 1 },
      { name: "lifetime", width: 1 },
      { name: "color", width: 3 },
    ]).map((m) => m[0]);
    expect(values).toEqual([
      "speed",
      "age",
      "set",
      "x",
      "y",
      "z",
      "attribute:age",
      "attribute:lifetime",
      "rgb:color",
      "attribute:color:-1",
      "attribute:color:0",
      "attribute:color:1",
      "attribute:color:2",
      "constant",
    ]);
    expect(colorModes(false, 2, [{ name: "age", width: 1 }]).map((m) => m[0])).toEqual(["set", "x", "y", "attribute:age", "constant"]);
    for (const v of values) expect(parseMode(v).kind).not.toBe(v === "constant" ? "" : "constant");
    expect(parseMode("attribute:t:zz")).toEqual({ kind: "constant" });
  });

  it("ask the frames for what they colour by, and the radius for sizes", () => {
    const attrs = [
      { name: "radius", width: 1 },
      { name: "heat", width: 1 },
    ];
    expect(includeFor(parseMode("age"), attrs)).toEqual({ speed: false, attributes: ["radius", "age", "lifetime"] });
    expect(includeFor(parseMode("speed"), [])).toEqual({ speed: true, attributes: [] });
    expect(includeFor(parseMode("attribute:heat"), attrs)).toEqual({ speed: false, attributes: ["radius", "heat"] });
    expect(includeFor(parseMode("attribute:radius"), attrs)).toEqual({ speed: false, attributes: ["radius"] });
  });

  it("an attribute is mapped over the range seen since it was chosen", () => {
    const p = new Painter(parseMode("attribute:heat"), []);
    const rgb = new Float32Array(9);
    expect(p.paint(frame([0, 1, 2], [["heat", 1, [300, 350, 400]]]), rgb)).toMatchObject({ lo: 300, hi: 400 });
    expect(p.paint(frame([0, 1], [["heat", 1, [250, 320]]]), rgb)).toMatchObject({ lo: 250, hi: 400 });
    expect(p.paint(frame([0], [["heat", 1, [500]]]), rgb)).toMatchObject({ lo: 250, hi: 500 });
  });

  it("wide attributes give a component or the magnitude; color shows as RGB, clamped", () => {
    expect(Array.from(channel(new Float32Array([3, 4, 0, 1, 2, 2]), 3, -1, 2))).toEqual([5, 3]);
    expect(Array.from(channel(new Float32Array([3, 4, 0, 1, 2, 2]), 3, 1, 2))).toEqual([4, 2]);
    const rgb = new Float32Array(6);
    new Painter(parseMode("rgb:color"), []).paint(frame([4, 8], [["color", 3, [1, 0.5, 0, 2, -1, 0.25]]]), rgb);
    expect(Array.from(rgb)).toEqual([1, 0.5, 0, 1, 0, 0.25]);
  });
});

describe("sets and sizes by id", () => {
  const sets = [
    { name: "a", start: 0, count: 3, particle_radius: 0.1 },
    { name: "b", start: 3, count: 2, particle_radius: null },
  ];
  it("a particle's set follows its id, not its place; later ones are 'born later'", () => {
    const f = frame([1, 3, 4, 9]); // 0 and 2 died, 9 was born later
    expect(Array.from(setOf(f, sets, new Int32Array(4)))).toEqual([0, 1, 1, -1]);
    const rgb = new Float32Array(12);
    const legend = new Painter(parseMode("set"), sets).paint(f, rgb);
    expect(Array.from(rgb.slice(0, 3))).toEqual(categorical(0).map(Math.fround));
    expect(Array.from(rgb.slice(9))).toEqual(BORN_LATER.map(Math.fround));
    expect(legend.kind === "swatches" && legend.items.map((i) => i.name)).toEqual(["a", "b", "born later"]);
  });
  it("sizes are twice the radius attribute, else the set's radius, else the fallback", () => {
    const out = new Float32Array(4);
    sizesOf(frame([1, 3, 4, 9], [["radius", 1, [0.5, 0, NaN, 0.25]]]), sets, 0.01, new Int32Array(4), out);
    expect(Array.from(out)).toEqual([1, 0.01, 0.01, 0.5].map(Math.fround));
    sizesOf(frame([1, 3, 4, 9]), sets, 0.01, new Int32Array(4), out);
    expect(Array.from(out)).toEqual([0.2, 0.01, 0.01, 0.01].map(Math.fround));
  });
});
