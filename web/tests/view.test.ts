import { describe, expect, it } from "vitest";
import { fitDistance, formatLength, hoverLines, keyAction, niceStep, scaleBar, sliderScale, timeTicks } from "../src/view";

describe("niceStep", () => {
  it("is the largest 1-2-5 number not above x", () => {
    for (const [x, want] of [
      [1, 1],
      [1.99, 1],
      [2, 2],
      [4.9, 2],
      [5, 5],
      [9.99, 5],
      [0.3, 0.2],
      [0.07, 0.05],
      [1234, 1000],
    ]) {
      const got = niceStep(x);
      expect(got).toBeCloseTo(want, 12);
      expect(got).toBeLessThanOrEqual(x * (1 + 1e-12));
      expect(x / got).toBeLessThan(2.5 + 1e-9); // no rounder number fits between
    }
  });
  it("takes anything", () => {
    expect(niceStep(0)).toBe(1);
    expect(niceStep(-3)).toBe(1);
    expect(niceStep(Number.NaN)).toBe(1);
  });
});

describe("fitDistance", () => {
  it("puts the sphere's tangent on the frustum's narrower edge", () => {
    // square view, 90°: the tangent from distance d touches at half-angle 45°: r = d sin 45°
    expect(fitDistance(1, 90, 1)).toBeCloseTo(Math.SQRT2, 12);
    // a tall view is limited by its horizontal half-angle: atan(tan(22.5°) · 0.5)
    const h = Math.atan(Math.tan(Math.PI / 8) * 0.5);
    expect(fitDistance(2, 45, 0.5)).toBeCloseTo(2 / Math.sin(h), 12);
    // a wide one by the vertical
    expect(fitDistance(2, 45, 3)).toBeCloseTo(2 / Math.sin(Math.PI / 8), 12);
  });
});

describe("scale bar and lengths", () => {
  it("is a round length no longer than asked", () => {
    const bar = scaleBar(1000, 120); // 1 px = 1 mm: 120 mm → 10 cm
    expect(bar.metres).toBeCloseTo(0.1, 12);
    expect(bar.px).toBeCloseTo(100, 9);
    expect(bar.label).toBe("10 cm");
    expect(scaleBar(1, 120).label).toBe("100 m");
    expect(scaleBar(0.01, 120).label).toBe("10 km");
  });
  it("writes lengths in their unit", () => {
    expect(formatLength(0.005)).toBe("5 mm");
    expect(formatLength(0.02)).toBe("2 cm");
    expect(formatLength(2)).toBe("2 m");
    expect(formatLength(5e-5)).toBe("50 µm");
  });
});

describe("timeTicks", () => {
  it("labels round times within the bake", () => {
    const ticks = timeTicks(0, 2.5, 6);
    expect(ticks.map((t) => t.t)).toEqual([0, 0.5, 1, 1.5, 2, 2.5]);
    expect(ticks[1].label).toBe("0.5 s");
    expect(ticks[0].label).toBe("0 s");
    // one more would be too many: the next round step
    expect(timeTicks(0, 3, 6).map((t) => t.t)).toEqual([0, 1, 2, 3]);
  });
  it("keeps to at most about `most` ticks, all inside", () => {
    for (const [t0, t1] of [
      [0, 1],
      [0.1, 0.9],
      [0, 10],
      [2, 2.05],
      [0, 123.4],
    ]) {
      const ticks = timeTicks(t0, t1, 6);
      expect(ticks.length).toBeGreaterThanOrEqual(2);
      expect(ticks.length).toBeLessThanOrEqual(6);
      for (const t of ticks) {
        expect(t.t).toBeGreaterThanOrEqual(t0 - 1e-9);
        expect(t.t).toBeLessThanOrEqual(t1 + 1e-9);
      }
    }
  });
  it("gives one tick for a single frame", () => {
    expect(timeTicks(0, 0)).toEqual([{ t: 0, label: "0 s" }]);
  });
});

describe("hover and keys", () => {
  it("names the particle, its speed and attributes", () => {
    const lines = hoverLines({ index: 3, id: 17, speed: 1.23456, attributes: [["age", [0.5]], ["color", [1, 0, 0.25]]], pinned: true });
    expect(lines).toEqual(["particle 3 · id 17 · pinned", "speed 1.235 m/s", "age 0.5", "color 1, 0, 0.25"]);
    expect(hoverLines({ index: 0, id: 0, speed: null, attributes: [], pinned: false })[1]).toBe("speed: …");
  });
  it("maps the keys", () => {
    expect(keyAction("f")).toBe("frame-all");
    expect(keyAction("F")).toBe("frame-all");
    expect(keyAction(" ")).toBe("play");
    expect(keyAction("ArrowLeft")).toBe("previous");
    expect(keyAction("ArrowRight")).toBe("next");
    expect(keyAction("Home")).toBe("first");
    expect(keyAction("End")).toBe("last");
    expect(keyAction("x")).toBeNull();
  });
});

describe("sliderScale", () => {
  it("is logarithmic over wide positive ranges and inverts", () => {
    const s = sliderScale(0.05, 20);
    expect(s.log).toBe(true);
    expect(s.to(0.05)).toBeCloseTo(0, 12);
    expect(s.to(20)).toBeCloseTo(1, 12);
    expect(s.from(0.5)).toBeCloseTo(Math.sqrt(0.05 * 20), 12); // the geometric mean at the middle
    for (const v of [0.07, 1, 13]) expect(s.from(s.to(v))).toBeCloseTo(v, 10);
  });
  it("is linear otherwise", () => {
    const s = sliderScale(0, 1);
    expect(s.log).toBe(false);
    expect(s.from(0.25)).toBeCloseTo(0.25, 12);
    expect(sliderScale(-5, 5).to(0)).toBeCloseTo(0.5, 12);
  });
});
