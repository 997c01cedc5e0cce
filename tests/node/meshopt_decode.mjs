// Decode an EXT_meshopt_compression file with meshoptimizer's own JS decoder (through
// glTF-Transform) and write it back uncompressed: an independent decoding for the tests.
//
//   node tests/node/meshopt_decode.mjs IN.glb OUT.glb
import { NodeIO } from "@gltf-transform/core";
import { ALL_EXTENSIONS } from "@gltf-transform/extensions";
import { MeshoptDecoder } from "meshoptimizer";

const [input, output] = process.argv.slice(2);
await MeshoptDecoder.ready;
const io = new NodeIO().registerExtensions(ALL_EXTENSIONS).registerDependencies({ "meshopt.decoder": MeshoptDecoder });
const document = await io.read(input);
for (const ext of document.getRoot().listExtensionsUsed()) {
  if (ext.extensionName === "EXT_meshopt_compression") ext.dispose();  // written uncompressed
}
await io.write(output, document);
