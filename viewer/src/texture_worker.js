// The radiosity textures' fetch and decode, off the main thread (a module worker of
// textures.js `workerLoader`): it fetches a /textures/… URL, parses the atlas or delta
// (texture_codec.js; float32 to half floats when asked) and transfers the texels back.
// Message in: {id, url, halfFloats}; out: {id, status, bytes?, parsed?, error?}.
import { buffersOf, parseTexture } from './texture_codec.js';

self.onmessage = async (event) => {
  const { id, url, halfFloats } = event.data;
  try {
    const response = await fetch(url);
    if (!response.ok) {
      self.postMessage({ id, status: response.status });
      return;
    }
    const buffer = await response.arrayBuffer();
    const parsed = parseTexture(buffer, { halfFloats });
    self.postMessage({ id, status: response.status, bytes: buffer.byteLength, parsed }, buffersOf(parsed));
  } catch (e) {
    self.postMessage({ id, status: 0, error: e.message || String(e) });
  }
};
