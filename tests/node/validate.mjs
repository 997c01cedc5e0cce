// Validate glTF files with the Khronos glTF-Validator (npm gltf-validator), many in one process.
//
//   node tests/node/validate.mjs FILE...
//
// Prints one JSON object: {FILE: {"errors": n, "codes": [error codes], "warnings": n}}.
// External resources resolve relative to each file; the exit status is 0 when every file
// could be validated (whatever it reports), 1 otherwise.
import fs from "node:fs";
import path from "node:path";
import validator from "gltf-validator";

const results = {};
let failed = false;
for (const file of process.argv.slice(2)) {
  try {
    const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(file)), {
      uri: path.basename(file),
      maxIssues: 1000,
      externalResourceFunction: (uri) =>
        new Promise((resolve, reject) => {
          fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)), (err, data) =>
            err ? reject(err.toString()) : resolve(new Uint8Array(data)));
        }),
    });
    const errors = report.issues.messages.filter((m) => m.severity === 0);
    results[file] = {
      errors: report.issues.numErrors,
      codes: [...new Set(errors.map((m) => `${m.code} ${m.pointer ?? ""}`))],
      warnings: report.issues.numWarnings,
    };
  } catch (err) {
    results[file] = { errors: -1, codes: [String(err)], warnings: 0 };
    failed = true;
  }
}
console.log(JSON.stringify(results));
process.exit(failed ? 1 : 0);
