/**
 * Picking maths for the mouse spring, free of three.js so it can be tested
 * alone. Matrices are column-major 4×4 (as three.js and WebGL store them).
 */

export type Vec3 = [number, number, number];

/** Projects a point through a view-projection matrix to pixel coordinates
 * (origin top left) and depth in [-1, 1]; null when behind the camera. */
export function project(p: Vec3, viewProj: ArrayLike<number>, width: number, height: number): [number, number, number] | null {
  const m = viewProj;
  const x = m[0] * p[0] + m[4] * p[1] + m[8] * p[2] + m[12];
  const y = m[1] * p[0] + m[5] * p[1] + m[9] * p[2] + m[13];
  const z = m[2] * p[0] + m[6] * p[1] + m[10] * p[2] + m[14];
  const w = m[3] * p[0] + m[7] * p[1] + m[11] * p[2] + m[15];
  if (!(w > 0)) return null;
  return [((x / w + 1) / 2) * width, ((1 - y / w) / 2) * height, z / w];
}

/** The particle drawn nearest to pixel (px, py), within `radius` pixels,
 * among the first `count` of `xyz` (default: all); among several, the one
 * nearest the camera. Returns -1 when none. */
export function pickParticle(
  xyz: Float32Array,
  viewProj: ArrayLike<number>,
  width: number,
  height: number,
  px: number,
  py: number,
  radius: number,
  count = xyz.length / 3,
): number {
  const n = Math.min(count, xyz.length / 3);
  let best = -1;
  let bestDepth = Infinity;
  const r2 = radius * radius;
  for (let i = 0; i < n; i++) {
    const s = project([xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]], viewProj, width, height);
    if (!s || s[2] < -1 || s[2] > 1) continue;
    const dx = s[0] - px;
    const dy = s[1] - py;
    if (dx * dx + dy * dy <= r2 && s[2] < bestDepth) {
      best = i;
      bestDepth = s[2];
    }
  }
  return best;
}

/** Where the ray origin + s·dir meets the plane through `point` with
 * `normal`; null when the ray is parallel to it or the plane is behind. */
export function rayPlane(origin: Vec3, dir: Vec3, point: Vec3, normal: Vec3): Vec3 | null {
  const denom = dir[0] * normal[0] + dir[1] * normal[1] + dir[2] * normal[2];
  if (Math.abs(denom) < 1e-12) return null;
  const s =
    ((point[0] - origin[0]) * normal[0] + (point[1] - origin[1]) * normal[1] + (point[2] - origin[2]) * normal[2]) /
    denom;
  if (s < 0) return null;
  return [origin[0] + s * dir[0], origin[1] + s * dir[1], origin[2] + s * dir[2]];
}

/** The point the dragged particle is pulled toward: the cursor's ray meets
 * the plane through the grabbed point facing the camera (`viewDir`). */
export function dragTarget(origin: Vec3, dir: Vec3, grabbed: Vec3, viewDir: Vec3): Vec3 | null {
  return rayPlane(origin, dir, grabbed, viewDir);
}
