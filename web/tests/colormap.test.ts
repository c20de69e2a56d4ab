import { describe, expect, it } from "vitest";
import { categorical, colorize, component, cssGradient, range, speeds, viridis } from "../src/colormap";

describe("viridis", () => {
  it("has matplotlib's end points and middle", () => {
    expect(viridis(0)).toEqual([0.267004, 0.004874, 0.329415]);
    expect(viridis(1)).toEqual([0.993248, 0.906157, 0.143936]);
    // matplotlib's viridis(0.5) = (0.127568, 0.566949, 0.550556)
    viridis(0.5).forEach((c, i) => expect(c).toBeCloseTo([0.127568, 0.566949, 0.550556][i], 6));
  });
  it("clamps outside [0, 1] and maps NaN to the low end", () => {
    expect(viridis(-3)).toEqual(viridis(0));
    expect(viridis(7)).toEqual(viridis(1));
    expect(viridis(NaN)).toEqual(viridis(0));
  });
  it("grows in lightness (perceptually ordered)", () => {
    const lum = (t: number) => {
      const [r, g, b] = viridis(t);
      return 0.2126 * r + 0.7152 * g + 0.0722 * b;
    };
    for (let t = 0; t < 1; t += 0.05) expect(lum(t + 0.05)).toBeGreaterThan(lum(t));
  });
});

describe("attributes", () => {
  it("speeds are |v| per particle", () => {
    expect(Array.from(speeds(new Float32Array([3, 4, 0, 0, 0, 2]), 3))).toEqual([5, 2]);
    expect(Array.from(speeds(new Float32Array([3, 4, 6, 8]), 2))).toEqual([5, 10]);
  });
  it("components pick one axis", () => {
    expect(Array.from(component(new Float32Array([1, 2, 3, 4, 5, 6]), 3, 1))).toEqual([2, 5]);
  });
  it("range skips non-finite values and widens a flat one", () => {
    expect(range(new Float32Array([3, NaN, -1, Infinity]))).toEqual([-1, 3]);
    expect(range(new Float32Array([2, 2]))).toEqual([2, 3]);
    expect(range(new Float32Array([]))).toEqual([0, 1]);
  });
  it("colorize maps lo to the first colour and hi to the last", () => {
    const rgb = colorize(new Float32Array([10, 20]), 10, 20);
    expect(Array.from(rgb.slice(0, 3))).toEqual(viridis(0).map(Math.fround));
    expect(Array.from(rgb.slice(3))).toEqual(viridis(1).map(Math.fround));
  });
  it("sets get distinct palette colours, repeating after ten", () => {
    expect(categorical(0)).not.toEqual(categorical(1));
    expect(categorical(10)).toEqual(categorical(0));
  });
  it("colorize writes into the start of a longer buffer", () => {
    const out = new Float32Array(12).fill(-1);
    expect(colorize(new Float32Array([0]), 0, 1, out)).toBe(out);
    expect(Array.from(out.slice(0, 3))).toEqual(viridis(0).map(Math.fround));
    expect(out[3]).toBe(-1);
  });
  it("the legend gradient runs through the map", () => {
    expect(cssGradient(2)).toBe(
      "linear-gradient(to right, rgb(68, 1, 84) 0%, rgb(33, 145, 140) 50%, rgb(253, 231, 37) 100%)",
    );
  });
});
