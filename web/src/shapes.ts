// The colliders' shapes, drawn: what the server sends of each collider
// (its type and geometry, in the scene's units: metres) turned into
// three.js objects. The geometry helpers are pure, for the unit tests.
import * as THREE from "three";

export type Vec = number[];

/** A collider as the server describes it (only the keys of its type are set). */
export interface ColliderInfo {
  type: string;
  name?: string;
  /** plane */
  point?: Vec;
  normal?: Vec;
  /** sphere, box */
  center?: Vec;
  radius?: number;
  inside?: boolean;
  /** box: half sides along its own axes; rotation as a unit quaternion (w, x, y, z) */
  half_extents?: Vec;
  rotation?: Vec;
  /** capsule, cylinder: the ends of the axis */
  a?: Vec;
  b?: Vec;
  /** triangle_mesh: its corners (m) and the corners of each triangle */
  vertices?: Vec[];
  triangles?: Vec[];
  /** a moving collider: linear (m/s) and angular velocity (rad/s) ... */
  velocity?: Vec | null;
  angular_velocity?: Vec | null;
  /** ... or keys: at time t (s) its reference point at center, turned by rotation (w, x, y, z) */
  keys?: { t: number; center?: Vec | null; rotation?: Vec | null }[] | null;
}

/** The point a moving collider's motion places and turns it about (m):
 * a sphere's or box's centre, the middle of a capsule's or cylinder's
 * axis, a plane's point, the origin for a mesh. */
export function referencePoint(c: ColliderInfo): THREE.Vector3 {
  switch (c.type) {
    case "sphere":
    case "box":
      return v3(c.center);
    case "capsule":
    case "cylinder":
      return v3(c.a).add(v3(c.b)).multiplyScalar(0.5);
    case "plane":
      return v3(c.point);
    default:
      return new THREE.Vector3();
  }
}

/** Whether the collider moves. */
export function moves(c: ColliderInfo): boolean {
  const nonzero = (v: Vec | null | undefined) => !!v && v.some((x) => x !== 0);
  return nonzero(c.velocity) || nonzero(c.angular_velocity) || (!!c.keys && c.keys.length > 0);
}

/** The pose of a moving collider at time `t` (s), as the engine computes it
 * (crates/motes-core/src/collide/moving.rs): where its reference point is
 * and the rotation from where it is given. With velocities, `c0 + u t` and
 * the turn by |ω| t about ω; with keys, positions linear between the keys
 * and rotations slerped (the shorter way), held before the first key and
 * after the last. */
export function poseAt(c: ColliderInfo, t: number): { center: THREE.Vector3; rotation: THREE.Quaternion } {
  const c0 = referencePoint(c);
  const keys = c.keys ?? [];
  if (keys.length > 0) {
    const at = (k: (typeof keys)[number]) => ({
      center: k.center ? v3(k.center) : c0.clone(),
      rotation: k.rotation ? rotationOf(k.rotation) : new THREE.Quaternion(),
    });
    if (t <= keys[0].t) return at(keys[0]);
    const lastKey = keys[keys.length - 1];
    if (t >= lastKey.t) return at(lastKey);
    let j = 1;
    while (keys[j].t < t) j++;
    const [a, b] = [at(keys[j - 1]), at(keys[j])];
    const s = (t - keys[j - 1].t) / (keys[j].t - keys[j - 1].t);
    return { center: a.center.lerp(b.center, s), rotation: a.rotation.slerp(b.rotation, s) };
  }
  const center = c0.clone().add(v3(c.velocity ?? undefined).multiplyScalar(t));
  const w = v3(c.angular_velocity ?? undefined);
  const angle = w.length() * t;
  const rotation = angle > 0 ? new THREE.Quaternion().setFromAxisAngle(w.normalize(), angle) : new THREE.Quaternion();
  return { center, rotation };
}

/** Puts `object`, drawn where collider `c` is given (its position `p0` and
 * quaternion `q0`), where the collider is at time `t` (s): the shape's
 * point y goes to c(t) + R(t)(y − c0). */
export function placeAt(object: THREE.Object3D, c: ColliderInfo, p0: THREE.Vector3, q0: THREE.Quaternion, t: number): void {
  const { center, rotation } = poseAt(c, t);
  object.position.copy(p0.clone().sub(referencePoint(c)).applyQuaternion(rotation).add(center));
  object.quaternion.copy(rotation.clone().multiply(q0));
}

/** A triangle mesh's geometry, or null when its arrays do not make one
 * (a corner index out of range, a coordinate that is not finite). */
export function meshGeometry(vertices: Vec[], triangles: Vec[]): THREE.BufferGeometry | null {
  const n = vertices.length;
  if (n === 0 || triangles.length === 0) return null;
  const position = new Float32Array(3 * n);
  for (let i = 0; i < n; i++) {
    const v = vertices[i];
    if (!v || v.length !== 3 || !v.every(Number.isFinite)) return null;
    position.set(v, 3 * i);
  }
  const index = new Uint32Array(3 * triangles.length);
  for (let k = 0; k < triangles.length; k++) {
    const t = triangles[k];
    if (!t || t.length !== 3 || !t.every((i) => Number.isInteger(i) && i >= 0 && i < n)) return null;
    index.set(t, 3 * k);
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.BufferAttribute(position, 3));
  g.setIndex(new THREE.BufferAttribute(index, 1));
  return g;
}

const SHAPE_COLOR = 0x6fa8dc;

const v3 = (p: Vec | undefined): THREE.Vector3 => new THREE.Vector3(p?.[0] ?? 0, p?.[1] ?? 0, p?.[2] ?? 0);

/** The rotation taking +y to the unit vector along a → b (three.js builds
 * its capsules and cylinders along +y); null when a = b. */
export function axisRotation(a: Vec, b: Vec): { quaternion: THREE.Quaternion; length: number } | null {
  const d = v3(b).sub(v3(a));
  const length = d.length();
  if (!(length > 0)) return null;
  return { quaternion: new THREE.Quaternion().setFromUnitVectors(new THREE.Vector3(0, 1, 0), d.divideScalar(length)), length };
}

/** The scene's quaternion (w, x, y, z) as three.js's (x, y, z, w), normalised. */
export function rotationOf(q: Vec | undefined): THREE.Quaternion {
  if (!q || q.length !== 4) return new THREE.Quaternion();
  return new THREE.Quaternion(q[1], q[2], q[3], q[0]).normalize();
}

/** The outline of a 2-D shape (the z = 0 slice), a closed polyline of
 * points [x, y]; empty for a type it does not know. `segments` points make
 * a full circle. */
export function outline2d(c: ColliderInfo, segments = 64): [number, number][] {
  const arc = (cx: number, cy: number, r: number, from: number, to: number, k: number): [number, number][] =>
    Array.from({ length: k + 1 }, (_, i) => {
      const t = from + ((to - from) * i) / k;
      return [cx + r * Math.cos(t), cy + r * Math.sin(t)];
    });
  switch (c.type) {
    case "sphere": {
      const [cx, cy] = [c.center?.[0] ?? 0, c.center?.[1] ?? 0];
      return arc(cx, cy, c.radius ?? 0, 0, 2 * Math.PI, segments);
    }
    case "box": {
      const [hx, hy] = [c.half_extents?.[0] ?? 0, c.half_extents?.[1] ?? 0];
      const q = rotationOf(c.rotation);
      const at = (x: number, y: number): [number, number] => {
        const p = new THREE.Vector3(x, y, 0).applyQuaternion(q);
        return [p.x + (c.center?.[0] ?? 0), p.y + (c.center?.[1] ?? 0)];
      };
      return [at(-hx, -hy), at(hx, -hy), at(hx, hy), at(-hx, hy), at(-hx, -hy)];
    }
    case "capsule":
    case "cylinder": {
      const [ax, ay, bx, by] = [c.a?.[0] ?? 0, c.a?.[1] ?? 0, c.b?.[0] ?? 0, c.b?.[1] ?? 0];
      const r = c.radius ?? 0;
      const len = Math.hypot(bx - ax, by - ay);
      if (!(len > 0)) return [];
      const th = Math.atan2(by - ay, bx - ax);
      const [nx, ny] = [-Math.sin(th) * r, Math.cos(th) * r];
      if (c.type === "cylinder") {
        return [
          [ax - nx, ay - ny],
          [bx - nx, by - ny],
          [bx + nx, by + ny],
          [ax + nx, ay + ny],
          [ax - nx, ay - ny],
        ];
      }
      // a stadium: the half circle about b, then the one about a
      const half = Math.max(2, Math.round(segments / 2));
      const around = [
        ...arc(bx, by, r, th - Math.PI / 2, th + Math.PI / 2, half),
        ...arc(ax, ay, r, th + Math.PI / 2, th + (3 * Math.PI) / 2, half),
      ];
      return [...around, around[0]];
    }
    default:
      return [];
  }
}

/** A translucent surface of the shape, with its edges drawn over it. */
function surface(geometry: THREE.BufferGeometry, inside: boolean): THREE.Object3D {
  const group = new THREE.Group();
  group.add(
    new THREE.Mesh(
      geometry,
      new THREE.MeshBasicMaterial({
        color: SHAPE_COLOR,
        transparent: true,
        opacity: inside ? 0.08 : 0.22,
        side: inside ? THREE.BackSide : THREE.FrontSide,
        depthWrite: false,
      }),
    ),
  );
  group.add(new THREE.LineSegments(new THREE.EdgesGeometry(geometry, 20), new THREE.LineBasicMaterial({ color: SHAPE_COLOR })));
  return group;
}

/** The three.js object that draws collider `c` in a scene of `dim`
 * dimensions; null for a plane (drawn apart: its quad is sized to the
 * particles) or a type or geometry it cannot draw. */
export function shapeObject(c: ColliderInfo, dim: number): THREE.Object3D | null {
  if (c.type === "plane") return null;
  if (dim === 2) {
    const points = outline2d(c);
    if (points.length < 2) return null;
    const g = new THREE.BufferGeometry().setFromPoints(points.map(([x, y]) => new THREE.Vector3(x, y, 0)));
    return new THREE.Line(g, new THREE.LineBasicMaterial({ color: SHAPE_COLOR }));
  }
  const r = c.radius ?? 0;
  switch (c.type) {
    case "sphere": {
      if (!(r > 0)) return null;
      const o = surface(new THREE.SphereGeometry(r, 32, 16), c.inside === true);
      o.position.copy(v3(c.center));
      return o;
    }
    case "box": {
      const h = c.half_extents ?? [];
      if (!(h.length === 3 && h.every((x) => x > 0))) return null;
      const o = surface(new THREE.BoxGeometry(2 * h[0], 2 * h[1], 2 * h[2]), false);
      o.position.copy(v3(c.center));
      o.quaternion.copy(rotationOf(c.rotation));
      return o;
    }
    case "capsule":
    case "cylinder": {
      const axis = axisRotation(c.a ?? [], c.b ?? []);
      if (!axis || !(r > 0)) return null;
      const g =
        c.type === "capsule"
          ? new THREE.CapsuleGeometry(r, axis.length, 8, 24)
          : new THREE.CylinderGeometry(r, r, axis.length, 32);
      const o = surface(g, false);
      o.position.copy(v3(c.a).add(v3(c.b)).multiplyScalar(0.5));
      o.quaternion.copy(axis.quaternion);
      return o;
    }
    case "triangle_mesh": {
      const g = meshGeometry(c.vertices ?? [], c.triangles ?? []);
      if (!g) return null;
      const o = surface(g, false);
      for (const child of o.children) {
        const m = (child as THREE.Mesh).material as THREE.Material;
        m.side = THREE.DoubleSide; // an open mesh (a bowl) is seen from both sides
      }
      return o;
    }
    default:
      return null;
  }
}
