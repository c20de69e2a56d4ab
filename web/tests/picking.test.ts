import { describe, expect, it } from "vitest";
import { dragTarget, pickParticle, project, rayPlane } from "../src/picking";

// column-major: an orthographic view of the square [-1, 1]² looking down −z
const IDENTITY = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];

/** A perspective matrix (OpenGL convention), column-major. */
function perspective(fovy: number, aspect: number, near: number, far: number): number[] {
  const f = 1 / Math.tan(fovy / 2);
  return [f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / (near - far), -1, 0, 0, (2 * far * near) / (near - far), 0];
}

describe("project", () => {
  it("maps NDC corners to pixel corners, y down", () => {
    expect(project([-1, 1, 0], IDENTITY, 200, 100)).toEqual([0, 0, 0]);
    expect(project([1, -1, 0], IDENTITY, 200, 100)).toEqual([200, 100, 0]);
    expect(project([0, 0, 0.5], IDENTITY, 200, 100)).toEqual([100, 50, 0.5]);
  });
  it("divides by depth in perspective and drops points behind the camera", () => {
    const m = perspective(Math.PI / 2, 1, 0.1, 100);
    // at distance d, x = d maps to the right edge for a 90° field of view
    const s = project([2, 0, -2], m, 100, 100)!;
    expect(s[0]).toBeCloseTo(100, 9);
    expect(s[1]).toBeCloseTo(50, 9);
    expect(project([0, 0, 1], m, 100, 100)).toBeNull();
  });
});

describe("pickParticle", () => {
  const xyz = new Float32Array([0, 0, 0, 0.5, 0.5, 0.2, 0.5, 0.5, -0.4, -0.9, -0.9, 0]);
  it("finds the particle under the cursor", () => {
    expect(pickParticle(xyz, IDENTITY, 100, 100, 50, 50, 3)).toBe(0);
    expect(pickParticle(xyz, IDENTITY, 100, 100, 5, 95, 3)).toBe(3);
  });
  it("prefers the nearer of two under the cursor", () => {
    // particles 1 and 2 project to the same pixel; 2 has the smaller depth
    expect(pickParticle(xyz, IDENTITY, 100, 100, 75, 25, 3)).toBe(2);
  });
  it("finds nothing outside the radius", () => {
    expect(pickParticle(xyz, IDENTITY, 100, 100, 30, 50, 3)).toBe(-1);
  });
});

describe("rays", () => {
  it("meet a plane where the closed form says", () => {
    // from (0, 5, 0) straight down onto y = 1
    expect(rayPlane([0, 5, 0], [0, -1, 0], [3, 1, 3], [0, 1, 0])).toEqual([0, 1, 0]);
    // a slanted ray onto x + y + z = 3
    const p = rayPlane([0, 0, 0], [1, 2, 3], [1, 1, 1], [1, 1, 1])!;
    expect(p[0] + p[1] + p[2]).toBeCloseTo(3, 12);
    expect(p[1] / p[0]).toBeCloseTo(2, 12);
  });
  it("miss a parallel plane and one behind", () => {
    expect(rayPlane([0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 1, 0])).toBeNull();
    expect(rayPlane([0, 5, 0], [0, 1, 0], [0, 1, 0], [0, 1, 0])).toBeNull();
  });
  it("drag targets stay on the plane through the grabbed point facing the camera", () => {
    const t = dragTarget([0, 0, 10], [0.1, 0.2, -1], [1, 1, 2], [0, 0, -1])!;
    expect(t[2]).toBeCloseTo(2, 12);
    expect(t[0]).toBeCloseTo(0.8, 12);
    expect(t[1]).toBeCloseTo(1.6, 12);
  });
});
