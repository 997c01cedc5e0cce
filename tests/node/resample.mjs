// glTF-Transform resample() with its default settings: the keyframe-reduction peer of
// benchmarks/bench_optimize.py.
//
//   node tests/node/resample.mjs IN OUT [IN OUT ...]
//
// Reads each IN (.glb or .gltf), runs resample() (default tolerance 1e-4, per component, in
// each channel's local space) and writes OUT; prints {IN: milliseconds of resample()}.
import { NodeIO } from "@gltf-transform/core";
import { ALL_EXTENSIONS } from "@gltf-transform/extensions";
import { resample } from "@gltf-transform/functions";

const io = new NodeIO().registerExtensions(ALL_EXTENSIONS);
const args = process.argv.slice(2);
const timings = {};
for (let i = 0; i + 1 < args.length; i += 2) {
  const document = await io.read(args[i]);
  const start = performance.now();
  await document.transform(resample());
  timings[args[i]] = performance.now() - start;
  await io.write(args[i + 1], document);
}
console.log(JSON.stringify(timings));
