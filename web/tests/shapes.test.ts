import * as THREE from "three";
import { describe, expect, it } from "vitest";
import { axisRotation, meshGeometry, moves, outline2d, placeAt, poseAt, rotationOf, shapeObject } from "../src/shapes";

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

describe("moving colliders", () => {
  const close = (a: THREE.Vector3, b: number[]) => a.toArray().forEach((x, i) => expect(x).toBeCloseTo(b[i], 12));
  it("moves at its velocity and turns at its angular velocity about its reference point", () => {
    const c = { type: "box", center: [1, 2, 0], half_extents: [1, 0.1, 0.1], velocity: [0, 1, 0], angular_velocity: [0, 0, Math.PI] };
    expect(moves(c)).toBe(true);
    const { center, rotation } = poseAt(c, 0.5);
    close(center, [1, 2.5, 0]);
    // a quarter turn about z in 0.5 s: the box's x axis now points along y
    close(new THREE.Vector3(1, 0, 0).applyQuaternion(rotation), [0, 1, 0]);
    // the box's end at (2, 2, 0) is now at its centre + (0, 1, 0)
    const o = shapeObject(c, 3)!;
    placeAt(o, c, o.position.clone(), o.quaternion.clone(), 0.5);
    o.updateMatrixWorld(true);
    close(new THREE.Vector3(1, 0, 0).applyMatrix4(o.matrixWorld), [1, 3.5, 0]);
  });
  it("follows its keys: linear between them, held outside", () => {
    const c = {
      type: "sphere",
      center: [0, 0, 0],
      radius: 0.5,
      keys: [
        { t: 1, center: [0, 0, 0] },
        { t: 3, center: [4, 2, 0], rotation: [Math.SQRT1_2, 0, Math.SQRT1_2, 0] },
      ],
    };
    close(poseAt(c, 0).center, [0, 0, 0]);
    close(poseAt(c, 2).center, [2, 1, 0]); // mid-key: the mean
    close(poseAt(c, 9).center, [4, 2, 0]);
    // half of a quarter turn about y at mid-key
    const x = new THREE.Vector3(1, 0, 0).applyQuaternion(poseAt(c, 2).rotation);
    close(x, [Math.cos(Math.PI / 4), 0, -Math.sin(Math.PI / 4)]);
  });
  it("says a collider without a motion does not move", () => {
    expect(moves({ type: "sphere", center: [0, 0, 0], radius: 1 })).toBe(false);
    expect(moves({ type: "sphere", velocity: [0, 0, 0], angular_velocity: null, keys: null })).toBe(false);
  });
});
