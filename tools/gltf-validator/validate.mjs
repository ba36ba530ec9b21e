// Validates glTF 2.0 files with the Khronos glTF validator (npm `gltf-validator`).
// Usage: node validate.mjs FILE.glb...
// Prints one JSON line per file: {file, errors, warnings, infos, hints, messages}; exits 1
// when any file has errors (or cannot be read), 0 otherwise.
import { readFile } from "node:fs/promises";
import validator from "gltf-validator";

let failed = false;
for (const file of process.argv.slice(2)) {
  try {
    const data = new Uint8Array(await readFile(file));
    const report = await validator.validateBytes(data, {
      uri: file,
      maxIssues: 100,
      externalResourceFunction: () => Promise.reject(new Error("external resources are not allowed")),
    });
    const i = report.issues;
    console.log(JSON.stringify({
      file,
      errors: i.numErrors,
      warnings: i.numWarnings,
      infos: i.numInfos,
      hints: i.numHints,
      messages: i.messages.slice(0, 20),
    }));
    if (i.numErrors > 0) failed = true;
  } catch (e) {
    console.log(JSON.stringify({ file, errors: 1, exception: String(e) }));
    failed = true;
  }
}
process.exitCode = failed ? 1 : 0; // not process.exit: it would cut piped output
