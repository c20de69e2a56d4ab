import * as THREE from "three";
import { describe, expect, it } from "vitest";
import { poseAt, type ColliderInfo } from "../src/shapes";
import fixture from "./poses.json";

// Moving colliders as the server sends them, and the poses a bake stored
// for them at each frame (the engine's, while it ran): written by
// scripts/viewer_poses.py, checked against a fresh bake by
// tests/test_bake_colliders.py.
const colliders = fixture.colliders as unknown as ColliderInfo[];

describe("poseAt against the bake's stored poses", () => {
  it("puts every collider where the bake has it at every frame", () => {
    expect(fixture.frames.length).toBeGreaterThan(5);
    for (const frame of fixture.frames) {
      colliders.forEach((c, i) => {
        const { center, rotation } = poseAt(c, frame.t);
        const [x, y, z] = frame.positions[i];
        expect(center.distanceTo(new THREE.Vector3(x, y, z))).toBeLessThan(1e-12);
        const [w, qx, qy, qz] = frame.rotations[i];
        // q and -q are one rotation
        const dot = Math.abs(rotation.dot(new THREE.Quaternion(qx, qy, qz, w)));
        expect(1 - dot).toBeLessThan(1e-12);
      });
    }
  });
});
