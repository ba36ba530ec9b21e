// Decodes OpenEXR files with three.js's EXRLoader (what the browser viewer uses), as a
// check that our EXR textures are readable there.
// Usage: node exr.mjs FILE.exr...
// Prints one JSON line per file: {file, width, height, rgb: [r, g, b, ...]} with rows in
// EXRLoader's order (bottom row first, OpenGL's convention)
// or {file, error}; exits 1 when any file fails.
import { readFileSync } from "node:fs";
import { FloatType } from "three";
import { EXRLoader } from "three/examples/jsm/loaders/EXRLoader.js";

let failed = false;
for (const file of process.argv.slice(2)) {
  try {
    const b = readFileSync(file);
    const loader = new EXRLoader();
    loader.setDataType(FloatType);
    const t = loader.parse(b.buffer.slice(b.byteOffset, b.byteOffset + b.byteLength));
    const channels = t.data.length / (t.width * t.height);
    const rgb = [];
    for (let i = 0; i < t.width * t.height; i++) {
      for (let c = 0; c < 3; c++) rgb.push(t.data[i * channels + c]);
    }
    console.log(JSON.stringify({ file, width: t.width, height: t.height, rgb }));
  } catch (e) {
    console.log(JSON.stringify({ file, error: String(e) }));
    failed = true;
  }
}
process.exitCode = failed ? 1 : 0; // not process.exit: it would cut piped output
