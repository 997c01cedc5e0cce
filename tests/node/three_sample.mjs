// Sample node transforms as three.js r187 plays a glTF: GLTFLoader + AnimationMixer.
//
//   node tests/node/three_sample.mjs MODEL(.glb | .gltf with embedded data) CLIP TIMES_JSON
//
// Prints JSON {"nodes": {gltfNodeIndex: [[tx,ty,tz, qx,qy,qz,qw, sx,sy,sz] per time]},
// "instances": {gltfNodeIndex: [16 numbers column-major per instance]}, "lights":
// {gltfNodeIndex: {type, color, intensity, distance, angle, penumbra}}}.  The clip plays once,
// clamped at its end (LoopOnce + clampWhenFinished, reset before each time), and each time is set
// with mixer.setTime,
// so repeated key times, STEP and CUBICSPLINE are evaluated by three's own interpolants.
import { readFileSync } from "node:fs";
import * as THREE from "three";
import { GLTFLoader } from "three/examples/jsm/loaders/GLTFLoader.js";

// FileLoader (data: URIs go through fetch) reports progress with the browser's ProgressEvent.
globalThis.ProgressEvent ??= class ProgressEvent extends Event {
  constructor(type, init = {}) { super(type); Object.assign(this, init); }
};

const [model, clipArg, timesArg] = process.argv.slice(2);
const times = JSON.parse(timesArg ?? "[]");
const bytes = readFileSync(model);
const data = model.endsWith(".glb") ? bytes.buffer.slice(bytes.byteOffset, bytes.byteOffset + bytes.byteLength)
  : bytes.toString("utf8");
const gltf = await new Promise((resolve, reject) => new GLTFLoader().parse(data, "", resolve, reject));

const byNode = new Map();
gltf.scene.traverse((obj) => {
  const mapping = gltf.parser.associations.get(obj);
  if (mapping && mapping.nodes !== undefined && !byNode.has(mapping.nodes)) byNode.set(mapping.nodes, obj);
});
const out = { nodes: {}, instances: {}, lights: {} };
const mixer = new THREE.AnimationMixer(gltf.scene);
const clip = gltf.animations[Number(clipArg ?? 0)];
const action = clip ? mixer.clipAction(clip) : null;
if (action) {
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
}
for (const [index] of byNode) out.nodes[index] = [];
for (const t of times) {
  action?.reset();  // a finished LoopOnce action stays paused otherwise
  mixer.setTime(t);
  for (const [index, obj] of byNode) {
    out.nodes[index].push([...obj.position.toArray(), ...obj.quaternion.toArray(), ...obj.scale.toArray()]);
  }
}
for (const [index, obj] of byNode) {
  obj.traverse((child) => {
    if (child.isInstancedMesh && !out.instances[index]) {
      const m = new THREE.Matrix4();
      out.instances[index] = [];
      for (let k = 0; k < child.count; k++) {
        child.getMatrixAt(k, m);
        out.instances[index].push(m.toArray());
      }
    }
    if (child.isLight && !out.lights[index]) {
      out.lights[index] = { type: child.type, color: child.color.toArray(), intensity: child.intensity,
        distance: child.distance ?? null, angle: child.angle ?? null, penumbra: child.penumbra ?? null };
    }
  });
}
process.stdout.write(JSON.stringify(out));
