import * as THREE from "three";
import { describe, expect, it } from "vitest";
import { axisRotation, meshGeometry, outline2d, rotationOf, shapeObject } from "../src/shapes";

/** The distance from (x, y) to the segment a–b (closed form). */
function toSegment([x, y]: [number, number], [ax, ay]: number[], [bx, by]: number[]): number {
  const [dx, dy] = [bx - ax, by - ay];
  const s = Math.min(1, Math.max(0, ((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy)));
  return Math.hypot(x - ax - s * dx, y - ay - s * dy);
}

describe("outline2d", () => {
  it("draws a circle of the sphere's radius about its centre", () => {
    const pts = outline2d({ type: "sphere", center: [1, -2], radius: 0.5 }, 32);
    expect(pts.length).toBe(33);
    for (const [x, y] of pts) expect(Math.hypot(x - 1, y + 2)).toBeCloseTo(0.5, 12);
  });
  it("turns a box's corners by its quaternion about z", () => {
    const th = Math.PI / 6; // 30° about z: (w, x, y, z) = (cos 15°, 0, 0, sin 15°)
    const q = [Math.cos(th / 2), 0, 0, Math.sin(th / 2)];
    const pts = outline2d({ type: "box", center: [2, 1], half_extents: [1, 0.5], rotation: q });
    const corner = (x: number, y: number) => [2 + x * Math.cos(th) - y * Math.sin(th), 1 + x * Math.sin(th) + y * Math.cos(th)];
    const expected = [corner(-1, -0.5), corner(1, -0.5), corner(1, 0.5), corner(-1, 0.5), corner(-1, -0.5)];
    expect(pts.length).toBe(5);
    pts.forEach(([x, y], i) => {
      expect(x).toBeCloseTo(expected[i][0], 12);
      expect(y).toBeCloseTo(expected[i][1], 12);
    });
  });
  it("draws a capsule as the points at its radius from its axis", () => {
    const [a, b] = [
      [0, 0],
      [3, 4],
    ];
    const pts = outline2d({ type: "capsule", a, b, radius: 0.25 }, 48);
    expect(pts.length).toBeGreaterThan(40);
    for (const p of pts) expect(toSegment(p, a, b)).toBeCloseTo(0.25, 12);
    expect(pts[0]).toEqual(pts[pts.length - 1]); // closed
  });
  it("draws a cylinder as the rectangle about its axis", () => {
    const [a, b] = [
      [1, 1],
      [1, 3],
    ];
    const pts = outline2d({ type: "cylinder", a, b, radius: 0.5 });
    expect(pts.map(([x, y]) => [x, y].map((v) => Math.round(v * 1e9) / 1e9))).toEqual([
      [1.5, 1],
      [1.5, 3],
      [0.5, 3],
      [0.5, 1],
      [1.5, 1],
    ]);
  });
  it("draws nothing of an unknown type or a degenerate axis", () => {
    expect(outline2d({ type: "teapot" })).toEqual([]);
    expect(outline2d({ type: "capsule", a: [1, 1], b: [1, 1], radius: 1 })).toEqual([]);
  });
});

describe("rotations", () => {
  it("reads quaternions as (w, x, y, z)", () => {
    // 45° about y takes x to (cos 45°, 0, −sin 45°)
    const q = rotationOf([Math.cos(Math.PI / 8), 0, Math.sin(Math.PI / 8), 0]);
    const x = new THREE.Vector3(1, 0, 0).applyQuaternion(q);
    expect(x.x).toBeCloseTo(Math.SQRT1_2, 12);
    expect(x.y).toBeCloseTo(0, 12);
    expect(x.z).toBeCloseTo(-Math.SQRT1_2, 12);
  });
  it("turns +y onto a capsule's axis", () => {
    const r = axisRotation([1, 2, 3], [1, 2, 1]);
    expect(r?.length).toBeCloseTo(2, 12);
    const y = new THREE.Vector3(0, 1, 0).applyQuaternion(r!.quaternion);
    expect([y.x, y.y, y.z].map((v) => Math.round(v * 1e9) / 1e9)).toEqual([0, 0, -1]);
    expect(axisRotation([0, 0, 0], [0, 0, 0])).toBeNull();
  });
});

describe("shapeObject", () => {
  it("places a 3-D box at its centre, turned by its rotation", () => {
    const o = shapeObject({ type: "box", center: [0, 0.5, 0], half_extents: [0.4, 0.5, 0.4], rotation: [1, 0, 0, 0] }, 3)!;
    expect(o.position.toArray()).toEqual([0, 0.5, 0]);
    const box = new THREE.Box3().setFromObject(o);
    expect(box.min.toArray().map((v) => Math.round(v * 1e6) / 1e6)).toEqual([-0.4, 0, -0.4]);
    expect(box.max.toArray().map((v) => Math.round(v * 1e6) / 1e6)).toEqual([0.4, 1, 0.4]);
  });
  it("puts a capsule's ends at a and b", () => {
    const o = shapeObject({ type: "capsule", a: [0, 0, 0], b: [2, 0, 0], radius: 0.5 }, 3)!;
    const box = new THREE.Box3().setFromObject(o);
    expect(box.min.x).toBeCloseTo(-0.5, 6);
    expect(box.max.x).toBeCloseTo(2.5, 6);
    expect(box.max.y).toBeCloseTo(0.5, 6);
  });
  it("draws no plane (its quad is drawn apart) and nothing it cannot size", () => {
    expect(shapeObject({ type: "plane", point: [0, 0, 0], normal: [0, 1, 0] }, 3)).toBeNull();
    expect(shapeObject({ type: "sphere", center: [0, 0, 0], radius: 0 }, 3)).toBeNull();
    expect(shapeObject({ type: "box", center: [0, 0, 0], half_extents: [1, 0, 1] }, 3)).toBeNull();
  });
});

describe("triangle meshes", () => {
  const square = {
    vertices: [
      [0, 0, 0],
      [1, 0, 0],
      [1, 0, 1],
      [0, 0, 1],
    ],
    triangles: [
      [0, 1, 2],
      [0, 2, 3],
    ],
  };
  it("draws a mesh's own corners and triangles", () => {
    const g = meshGeometry(square.vertices, square.triangles)!;
    expect(Array.from(g.getAttribute("position").array)).toEqual(square.vertices.flat());
    expect(Array.from(g.getIndex()!.array)).toEqual(square.triangles.flat());
    const o = shapeObject({ type: "triangle_mesh", ...square }, 3)!;
    const box = new THREE.Box3().setFromObject(o);
    expect(box.min.toArray()).toEqual([0, 0, 0]);
    expect(box.max.toArray()).toEqual([1, 0, 1]);
  });
  it("draws nothing of a mesh whose arrays do not make one", () => {
    expect(meshGeometry(square.vertices, [[0, 1, 4]])).toBeNull(); // out of range
    expect(meshGeometry([[0, 0, NaN], ...square.vertices.slice(1)], square.triangles)).toBeNull();
    expect(meshGeometry([], [])).toBeNull();
    expect(shapeObject({ type: "triangle_mesh", vertices: square.vertices, triangles: [[0, 1.5, 2]] }, 3)).toBeNull();
  });
});
