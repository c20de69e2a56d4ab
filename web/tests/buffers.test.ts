import { describe, expect, it } from "vitest";
import { GrowableArrays, GrowableIndices, grownCapacity } from "../src/buffers";

describe("growable buffers", () => {
  it("grow to at least twice their size, and only when a frame needs more", () => {
    expect(grownCapacity(0, 10)).toBe(1024);
    expect(grownCapacity(1024, 1024)).toBe(1024);
    expect(grownCapacity(1024, 1025)).toBe(2048);
    expect(grownCapacity(1024, 5000)).toBe(5000);
    expect(grownCapacity(5000, 100)).toBe(5000);
  });

  it("a population rising to n and falling again reallocates about log2(n) times", () => {
    const b = new GrowableArrays([3, 3, 1], 16);
    let n = 0;
    const counts: number[] = [];
    for (let frame = 0; frame < 2000; frame++) {
      // a fountain: 50 born each frame, the oldest die after 600 frames, then it stops
      n += frame < 1000 ? 50 : 0;
      if (frame >= 600) n = Math.max(0, n - 50);
      counts.push(n);
      b.ensure(n);
      expect(b.capacity).toBeGreaterThanOrEqual(n);
      expect(b.arrays.map((a) => a.length)).toEqual([3 * b.capacity, 3 * b.capacity, b.capacity]);
    }
    const peak = Math.max(...counts);
    expect(peak).toBe(30000);
    // from 16, doubling: 16 · 2^k >= 30000 after k = 11 doublings, plus the first allocation
    expect(b.reallocations).toBeLessThanOrEqual(Math.ceil(Math.log2(peak / 16)) + 1);
    expect(b.capacity).toBeLessThan(2 * peak);
  });

  it("keep their arrays while the count fits", () => {
    const b = new GrowableArrays([3], 8);
    expect(b.ensure(5)).toBe(true);
    const first = b.arrays[0];
    for (const n of [8, 0, 3, 8]) expect(b.ensure(n)).toBe(false);
    expect(b.arrays[0]).toBe(first);
    expect(b.ensure(9)).toBe(true);
    expect(b.arrays[0].length).toBe(3 * 16);
  });

  it("index buffers grow the same way", () => {
    const b = new GrowableIndices(4);
    b.ensure(3);
    expect(b.array.length).toBe(4);
    b.ensure(5);
    expect(b.array.length).toBe(8);
    expect(b.reallocations).toBe(2);
  });
});
